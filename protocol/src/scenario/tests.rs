use super::*;

const MINIMAL: &str = r#"
[scenario]
duration = 10.0
[world]
size = [10.0, 10.0]
[[robots]]
start = [-2.0, 0.0, 0.0]
park = [2.0, 0.0, 0.0]
"#;

fn parse_str(text: &str) -> Result<ResolvedScenario, ScenarioError> {
    parse(text, "test.toml", "test", &Overrides::default())
}

fn error_of(text: &str) -> String {
    parse_str(text)
        .expect_err("scenario should be refused")
        .to_string()
}

#[test]
fn defaults_are_the_documented_ones() {
    let s = parse_str(MINIMAL).unwrap();
    assert_eq!(s.name, "test");
    assert_eq!(s.seed, 0);
    assert!(s.stop_when_done);
    assert_eq!(
        s.timing,
        Timing {
            physics_hz: 200,
            control_hz: 50,
            mode: Mode::Lockstep,
            command_timeout: 0.1,
            lockstep_timeout: 5.0,
            pipeline: false,
            physics_threads: 0,
        }
    );
    assert_eq!(s.avoidance, super::AvoidanceSettings::DEFAULT);
    assert_eq!(s.world.friction, 0.8);
    let p = s.robots[0].params;
    assert_eq!(
        (p.mass, p.footprint, p.wheel_radius, p.wheel_separation),
        (10.0, [0.40, 0.36], 0.05, 0.30)
    );
    assert_eq!((p.max_wheel_torque, p.v_max, p.omega_max), (1.5, 0.5, 1.0));
    assert_eq!((s.parking.k1, s.parking.k2, s.parking.k3), (0.5, 1.2, 0.8));
    assert_eq!(s.total_ticks(), 500);
}

#[test]
fn syntax_errors_name_file_line_and_column() {
    let msg = error_of("[scenario]\nduration = = 3\n");
    assert!(msg.starts_with("test.toml:"), "{msg}");
    assert!(msg.contains("line 2"), "{msg}");
}

#[test]
fn unknown_keys_are_refused_by_name() {
    let msg = error_of(&MINIMAL.replace("[world]", "[world]\nfrction = 0.5"));
    assert!(msg.contains("frction"), "{msg}");
}

#[test]
fn missing_required_keys_are_named() {
    let msg = error_of("[scenario]\nname = \"x\"\n[world]\nsize = [1.0, 1.0]\n");
    assert!(msg.contains("duration"), "{msg}");
}

#[test]
fn non_finite_numbers_are_refused() {
    let msg = error_of(&MINIMAL.replace("duration = 10.0", "duration = nan"));
    assert!(
        msg.contains("scenario.duration") && msg.contains("NaN"),
        "{msg}"
    );
    let msg = error_of(&MINIMAL.replace("start = [-2.0, 0.0, 0.0]", "start = [-2.0, inf, 0.0]"));
    assert!(msg.contains("robots[0].start"), "{msg}");
}

#[test]
fn values_past_f32_and_huge_angles_are_refused_naming_the_key() {
    // 1e39 is finite in f64 but infinite as the physics engine's f32 (the run then failed
    // with a summary of nulls).
    for heading in ["1e39", "1e300", "1001.0"] {
        let msg = error_of(&MINIMAL.replace(
            "start = [-2.0, 0.0, 0.0]",
            &format!("start = [-2.0, 0.0, {heading}]"),
        ));
        assert!(
            msg.contains("robots[0].start[2]") && msg.contains("±1000 rad"),
            "{msg}"
        );
    }
    let msg = error_of(&MINIMAL.replace("size = [10.0, 10.0]", "size = [1e300, 10.0]"));
    assert!(msg.contains("world.size") && msg.contains("±1e9"), "{msg}");
    let msg = error_of(&MINIMAL.replace("[world]", "[robot]\nmass = 1e39\n[world]"));
    assert!(
        msg.contains("robot.mass") && msg.contains("32-bit"),
        "{msg}"
    );
    let msg = error_of(&format!(
        "{MINIMAL}[fleet]\ncount = 1\nstart-heading = 1e39\n"
    ));
    assert!(msg.contains("fleet.start-heading"), "{msg}");
    let msg = error_of(&MINIMAL.replace(
        "[world]",
        "[world]\nobstacles = [{ box = { center = [0.0, 3.0], size = [1.0, 1.0], angle = 1e39 } }]",
    ));
    assert!(msg.contains("world.obstacles[0].box.angle"), "{msg}");
    // A heading of a few turns is an angle like any other.
    parse_str(&MINIMAL.replace("start = [-2.0, 0.0, 0.0]", "start = [-2.0, 0.0, 12.5]")).unwrap();
}

#[test]
fn a_seed_past_toml_integers_is_refused() {
    let msg = error_of(&MINIMAL.replace(
        "duration = 10.0",
        "duration = 10.0\nseed = 18446744073709551615",
    ));
    assert!(
        msg.contains("scenario.seed") && msg.contains("9223372036854775807"),
        "{msg}"
    );
    let s = parse_str(&MINIMAL.replace(
        "duration = 10.0",
        "duration = 10.0\nseed = 9223372036854775807",
    ))
    .unwrap();
    assert_eq!(s.seed, i64::MAX as u64);
}

#[test]
fn rates_must_divide() {
    let msg = error_of(&MINIMAL.replace("[world]", "[timing]\ncontrol-hz = 30\n[world]"));
    assert!(
        msg.contains("timing.control-hz") && msg.contains("divide"),
        "{msg}"
    );
}

#[test]
fn physical_values_must_be_positive() {
    let msg = error_of(&MINIMAL.replace("[world]", "[robot]\nmass = -1.0\n[world]"));
    assert!(msg.contains("robot.mass"), "{msg}");
    let msg = error_of(&MINIMAL.replace(
        "park = [2.0, 0.0, 0.0]",
        "park = [2.0, 0.0, 0.0]\nv-max = 0.0",
    ));
    assert!(msg.contains("robots[0].v-max"), "{msg}");
}

#[test]
fn starts_and_goals_must_be_in_the_arena() {
    let msg = error_of(&MINIMAL.replace("park = [2.0, 0.0, 0.0]", "park = [4.9, 0.0, 0.0]"));
    assert!(
        msg.contains("robots[0].park") && msg.contains("outside"),
        "{msg}"
    );
}

#[test]
fn a_goal_inside_an_obstacle_is_refused() {
    let text = MINIMAL.replace(
        "size = [10.0, 10.0]",
        "size = [10.0, 10.0]\nobstacles = [{ circle = { center = [2.0, 0.3], radius = 0.5 } }]",
    );
    let msg = error_of(&text);
    assert!(
        msg.contains("robots[0].park") && msg.contains("world.obstacles[0]"),
        "{msg}"
    );
}

#[test]
fn overlapping_starts_are_refused() {
    let text = format!("{MINIMAL}\n[[robots]]\nstart = [-2.1, 0.2, 0.5]\npark = [0.0, 3.0, 0.0]\n");
    let msg = error_of(&text);
    assert!(
        msg.contains("robots[1].start") && msg.contains("robots[0]"),
        "{msg}"
    );
}

#[test]
fn overlapping_goals_are_refused() {
    let text = format!("{MINIMAL}\n[[robots]]\nstart = [0.0, 3.0, 0.0]\npark = [2.1, 0.1, 0.0]\n");
    let msg = error_of(&text);
    assert!(
        msg.contains("robots[1].park") && msg.contains("goal of robots[0]"),
        "{msg}"
    );
}

#[test]
fn a_scenario_without_robots_is_refused() {
    let msg = error_of("[scenario]\nduration = 1.0\n[world]\nsize = [4.0, 4.0]\n");
    assert!(msg.contains("no robot"), "{msg}");
}

#[test]
fn generated_fleet_follows_the_explicit_robots_and_the_seed() {
    let text = format!("{MINIMAL}\n[fleet]\ncount = 12\n");
    let a = parse_str(&text).unwrap();
    let b = parse_str(&text).unwrap();
    assert_eq!(a.robots.len(), 13);
    assert_eq!(a.explicit_robots, 1);
    assert_eq!(a, b, "same seed, same fleet");
    assert!(a.robots.iter().enumerate().all(|(i, r)| r.id == i));
    let other = parse_str(&text.replace("duration = 10.0", "duration = 10.0\nseed = 9")).unwrap();
    assert_ne!(a.robots, other.robots, "another seed, another fleet");
}

#[test]
fn robots_override_sets_the_total_size() {
    let text = format!("{MINIMAL}\n[fleet]\ncount = 3\n");
    let over = Overrides {
        robots: Some(20),
        mode: Some(Mode::Realtime),
        ..Default::default()
    };
    let s = parse(&text, "t", "t", &over).unwrap();
    assert_eq!(s.robots.len(), 20);
    assert_eq!(s.timing.mode, Mode::Realtime);
    let zero = Overrides {
        robots: Some(0),
        mode: None,
        ..Default::default()
    };
    let msg = parse(&text, "t", "t", &zero).unwrap_err().to_string();
    assert!(msg.contains("--robots") && msg.contains("fewer"), "{msg}");
}

#[test]
fn a_fleet_too_large_for_the_arena_says_so() {
    let text = format!("{MINIMAL}\n[fleet]\ncount = 500\n");
    let msg = error_of(&text);
    assert!(msg.contains("fleet.count") && msg.contains("free"), "{msg}");
}

#[test]
fn avoidance_and_pipeline_keys_are_read_and_checked() {
    let s = parse_str(&format!(
        "{MINIMAL}[timing]\npipeline = true\nphysics-threads = 2\n\
         [controller.avoidance]\nenabled = true\ntime-horizon = 3.0\nneighbours = 5\n\
         radius = 0.4\nobstacle-horizon = 0.5\n"
    ))
    .unwrap();
    assert!(s.timing.pipeline);
    assert_eq!(s.timing.physics_threads, 2);
    assert_eq!(
        s.avoidance,
        super::AvoidanceSettings {
            enabled: true,
            time_horizon: 3.0,
            neighbours: 5,
            radius: Some(0.4),
            obstacle_horizon: 0.5,
        }
    );
    for (extra, key) in [
        (
            "[timing]\npipeline = true\nmode = \"realtime\"\n",
            "timing.pipeline",
        ),
        ("[timing]\nphysics-threads = 65\n", "timing.physics-threads"),
        (
            "[controller.avoidance]\ntime-horizon = 0.0\n",
            "controller.avoidance.time-horizon",
        ),
        (
            "[controller.avoidance]\nneighbours = 0\n",
            "controller.avoidance.neighbours",
        ),
        (
            "[controller.avoidance]\nradius = -1.0\n",
            "controller.avoidance.radius",
        ),
        (
            "[controller.avoidance]\nobstacle-horizon = 61.0\n",
            "controller.avoidance.obstacle-horizon",
        ),
    ] {
        let err = error_of(&format!("{MINIMAL}{extra}"));
        assert!(err.contains(&format!("`{key}`")), "{extra}: {err}");
    }
    // The mode from the command line meets the same rule.
    let overrides = Overrides {
        mode: Some(Mode::Realtime),
        ..Overrides::default()
    };
    let err = parse(
        &format!("{MINIMAL}[timing]\npipeline = true\n"),
        "test.toml",
        "test",
        &overrides,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("`timing.pipeline`"), "{err}");
}

#[test]
fn swap_pairs_trades_places_with_the_row_neighbour() {
    // Two rows of three cells (spacing 1 m): 0 ↔ 1 and 3 ↔ 4 trade places, 2 and 5 (the last
    // of a row of odd length) park where they start.
    let text = "[scenario]\nduration = 10.0\n[world]\nsize = [10.0, 10.0]\n\
                [fleet]\ncount = 6\ngoals = \"swap-pairs\"\nspacing = 1.0\n\
                start-region = [-1.5, -1.0, 1.5, 1.0]\ngoal-heading = 0.5\n";
    let s = parse_str(text).unwrap();
    let at = |p: Pose| (p.x, p.y);
    let start = |i: usize| at(s.robots[i].start);
    let goal = |i: usize| at(s.robots[i].task.final_goal());
    assert_eq!(s.robots.len(), 6);
    assert_eq!(start(0).1, start(2).1, "one row");
    assert_ne!(start(2).1, start(3).1, "the next row");
    for (a, b) in [(0, 1), (3, 4)] {
        assert_eq!((goal(a), goal(b)), (start(b), start(a)), "{a} ↔ {b}");
    }
    for lone in [2, 5] {
        assert_eq!(goal(lone), start(lone), "{lone} keeps its cell");
    }
    assert!(s.robots.iter().all(|r| r.task.final_goal().theta == 0.5));
}

#[test]
fn goals_that_follow_the_starts_need_no_goal_cells() {
    // A goal region with no free cell is not used by "offset" and "swap-pairs" (it made
    // "offset" index an empty list: a panic).
    for goals in [
        "goals = \"offset\"\ngoal-offset = [0.0, 2.0]",
        "goals = \"swap-pairs\"",
    ] {
        let text = format!(
            "[scenario]\nduration = 10.0\n[world]\nsize = [10.0, 10.0]\n\
             [fleet]\ncount = 2\n{goals}\ngoal-region = [4.9, 4.9, 5.0, 5.0]\n\
             start-region = [-5.0, -5.0, 0.0, 0.0]\n"
        );
        let s = parse_str(&text).unwrap_or_else(|e| panic!("{goals}: {e}"));
        assert_eq!(s.robots.len(), 2, "{goals}");
    }
}

use crate::scenario::{freeze, parse, ControllerProgram, Host, Overrides, ResolvedScenario};

/// Twenty generated robots (ids 0-19), then the `[[controllers]]` text.
fn fleet_with(groups: &str) -> String {
    format!(
        r#"
[scenario]
duration = 5.0
[world]
size = [40.0, 40.0]
[fleet]
count = 20
{groups}
"#
    )
}

fn parse_groups(groups: &str) -> Result<ResolvedScenario, String> {
    parse(&fleet_with(groups), "g.toml", "g", &Overrides::default()).map_err(|e| e.to_string())
}

fn refused(groups: &str) -> String {
    parse_groups(groups).expect_err("should be refused")
}

const TWO: &str = r#"
[[controllers]]
name = "baseline"
robots = "rest"

[[controllers]]
name = "candidate"
robots = [0, 1, 2, "10-12"]
command = ["python3", "park.py"]
settings = { "controller.parking.k1" = 0.8 }
"#;

#[test]
fn without_controllers_one_group_has_every_robot_and_the_run_program() {
    let s = parse_groups("").unwrap();
    assert_eq!(s.groups.len(), 1);
    let g = &s.groups[0];
    assert_eq!(g.name, "fleet");
    assert_eq!(g.robots, (0..20).collect::<Vec<_>>());
    assert_eq!(g.program, ControllerProgram::Builtin);
    assert!(!s.explicit_groups);
    // Frozen without a [[controllers]] table: today's frozen files are unchanged.
    assert!(!freeze::to_toml(&s).unwrap().contains("controllers"));
}

#[test]
fn ids_ranges_and_rest_resolve_to_disjoint_groups_covering_the_fleet() {
    let s = parse_groups(TWO).unwrap();
    assert_eq!(s.groups[1].robots, [0, 1, 2, 10, 11, 12]);
    let rest: Vec<usize> = (3..10).chain(13..20).collect();
    assert_eq!(s.groups[0].robots, rest);
    assert_eq!(s.groups[1].settings, ["controller.parking.k1=0.8"]);
    assert!(matches!(&s.groups[1].program, ControllerProgram::Command(w) if w[1] == "park.py"));
    let of = s.group_of_robots();
    assert_eq!((of[0], of[3], of[11], of[19]), (1, 0, 1, 0));
    assert_eq!(s.group_index("candidate"), Some(1));
    // The run's own settings are untouched by a group's.
    assert_eq!(s.parking.k1, 0.5);
}

#[test]
fn ids_count_in_the_final_fleet_with_robots_n() {
    let text = fleet_with(
        r#"
[[controllers]]
name = "a"
robots = ["0-29"]
[[controllers]]
name = "b"
robots = "rest"
"#,
    );
    let o = Overrides {
        robots: Some(40),
        ..Default::default()
    };
    let s = parse(&text, "g.toml", "g", &o).unwrap();
    assert_eq!(s.groups[1].robots, (30..40).collect::<Vec<_>>());
    // Without --robots the fleet has 20 and robot 29 is unknown.
    let e = parse(&text, "g.toml", "g", &Overrides::default()).unwrap_err();
    assert!(
        e.to_string().contains("robot 29 is not in the fleet"),
        "{e}"
    );
}

#[test]
fn the_frozen_form_writes_the_groups_back_and_resolves_to_the_same() {
    let s = parse_groups(TWO).unwrap();
    let text = freeze::to_toml(&s).unwrap();
    assert!(text.contains("[[controllers]]"), "{text}");
    let back = parse(&text, "frozen.toml", "g", &Overrides::default()).unwrap();
    assert_eq!(back.groups, s.groups);
    assert!(back.explicit_groups);
}

#[test]
fn every_bad_group_is_refused_naming_the_group() {
    let cases: &[(&str, &str)] = &[
        (
            "[[controllers]]\nname = \"a\"\nrobots = [0, \"0-3\"]\n[[controllers]]\nname = \"b\"\nrobots = \"rest\"",
            "robot 0 is listed twice",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = [0]\n[[controllers]]\nname = \"b\"\nrobots = [0, 1]\n[[controllers]]\nname = \"c\"\nrobots = \"rest\"",
            "`controllers[1] (\"b\").robots`: robot 0 is already in controllers[0] (\"a\")",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = [25]\n[[controllers]]\nname = \"b\"\nrobots = \"rest\"",
            "robot 25 is not in the fleet",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = [\"5-2\"]\n[[controllers]]\nname = \"b\"\nrobots = \"rest\"",
            "runs backwards",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = []\n[[controllers]]\nname = \"b\"\nrobots = \"rest\"",
            "`controllers[0] (\"a\").robots`: the group has no robot",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = \"0-19\"\n",
            "is not a robot set",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = [\"0-19\"]\n[[controllers]]\nname = \"b\"\nrobots = \"rest\"",
            "\"rest\" is empty",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = \"rest\"\n[[controllers]]\nname = \"a\"\nrobots = [0]",
            "the name is already taken by controllers[0]",
        ),
        (
            "[[controllers]]\nname = \"a b\"\nrobots = \"rest\"",
            "is not a group name",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = \"rest\"\n[[controllers]]\nname = \"b\"\nrobots = \"rest\"",
            "\"rest\" is already claimed by controllers[0] (\"a\")",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = [\"0-9\"]",
            "robots 10-19 belong to no group",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = \"rest\"\nsettings = { \"timing.mode\" = \"realtime\" }",
            "only controller.* settings",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = \"rest\"\nsettings = { \"controller.parking.k1\" = -1.0 }",
            "`controllers[0] (\"a\").settings: controller.parking.k1`: must be greater than zero",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = \"rest\"\nhost = \"remote\"\ncommand = [\"python3\", \"x.py\"]",
            "a remote group's program is the one `fleet join",
        ),
        (
            "[controller]\ncommand = [\"python3\", \"x.py\"]\n[[controllers]]\nname = \"a\"\nrobots = \"rest\"",
            "`controller.command`: with [[controllers]], each group names its own program",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = \"rest\"\n[[controllers]]\nname = \"b\"\nrobots = [0]\n[[events]]\nat = 1.0\nswap-controller = { set = { \"controller.parking.k1\" = 0.7 } }",
            "`events[0].swap-controller.group`: the run has several controller groups (\"a\", \"b\")",
        ),
        (
            "[[controllers]]\nname = \"a\"\nrobots = \"rest\"\n[[events]]\nat = 1.0\nswap-controller = { group = \"z\", set = {} }",
            "\"z\" is not a group of this run",
        ),
    ];
    for (groups, wanted) in cases {
        let e = refused(groups);
        assert!(
            e.contains(wanted),
            "{groups}\n  gave: {e}\n  wanted: {wanted}"
        );
    }
    let many: String = (0..17)
        .map(|i| format!("[[controllers]]\nname = \"g{i}\"\nrobots = [{i}]\n"))
        .collect();
    assert!(refused(&many).contains("over the limit of 16"));
}

#[test]
fn nested_settings_and_remote_hosts_and_swap_groups_resolve() {
    let s = parse_groups(
        r#"
[[controllers]]
name = "a"
robots = "rest"
settings = { controller.avoidance.enabled = true }
[[controllers]]
name = "far"
robots = [19]
host = "remote"
[[events]]
at = 1.0
swap-controller = { group = "far", set = { "controller.parking.k1" = 0.7 } }
"#,
    )
    .unwrap();
    assert_eq!(s.groups[0].settings, ["controller.avoidance.enabled=true"]);
    assert!(s.groups[0].avoidance && !s.groups[1].avoidance);
    assert_eq!(s.groups[1].host, Host::Remote);
    assert_eq!(
        s.swaps[0].group, 1,
        "a remote group's swap is its join's to start"
    );
    let back = parse(
        &freeze::to_toml(&s).unwrap(),
        "f.toml",
        "g",
        &Overrides::default(),
    )
    .unwrap();
    assert_eq!(back.swaps, s.swaps);
    assert_eq!(back.groups, s.groups);
}

#[test]
fn events_are_taken_in_time_order_whatever_their_file_order() {
    // Written per group: a's at 20 s, then b's at 5 s, then a second of b's at 20 s (a tie
    // keeps the file's order). The sim and the manager walk one list: it is in time order.
    let s = parse_groups(
        r#"
[[controllers]]
name = "a"
robots = "rest"
[[controllers]]
name = "b"
robots = [0]
[[events]]
at = 20.0
swap-controller = { group = "a", set = { "controller.parking.k1" = 0.7 } }
[[events]]
at = 5.0
swap-controller = { group = "b", set = { "controller.parking.k1" = 0.6 } }
[[events]]
at = 20.0
swap-controller = { group = "b", set = {} }
"#,
    )
    .unwrap();
    let order: Vec<(f64, usize, usize)> = s
        .swaps
        .iter()
        .map(|e| (e.at, e.group, e.set.len()))
        .collect();
    assert_eq!(order, [(5.0, 1, 1), (20.0, 0, 1), (20.0, 1, 0)]);
    // The frozen form writes them back sorted: every reader agrees on the indices.
    let back = parse(
        &freeze::to_toml(&s).unwrap(),
        "f.toml",
        "g",
        &Overrides::default(),
    )
    .unwrap();
    assert_eq!(back.swaps, s.swaps);
}

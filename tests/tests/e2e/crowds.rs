//! The crowd scenarios through the real binaries (configs/circle.toml, crossing.toml,
//! crowd.toml, crossing-10k.toml) and the fleet generator's goal assignments they use.

use std::time::Duration;

use fleet_tests::*;

#[test]
fn a_fleet_whose_goals_follow_its_starts_needs_no_goal_cells() {
    // goals = "offset" with a goal region that holds no cell indexed an empty list (a panic,
    // exit 101); the goals follow the starts, so the region is not used.
    let dir = scratch("crowds-goal-region");
    for goals in [
        "goals = \"offset\"\ngoal-offset = [0.0, 2.0]",
        "goals = \"swap-pairs\"",
    ] {
        let file = write_scenario(
            &dir,
            "s.toml",
            &format!(
                "[scenario]\nduration = 10.0\n[world]\nsize = [10.0, 10.0]\n[fleet]\ncount = 2\n\
                 {goals}\nstart-region = [-5.0, -5.0, 0.0, 0.0]\n\
                 goal-region = [4.9, 4.9, 5.0, 5.0]\n"
            ),
        );
        let mut cmd = fleet();
        cmd.arg("check").arg(&file);
        let output = run_with_watchdog(cmd, Duration::from_secs(30));
        assert_eq!(
            code(output.status),
            0,
            "{goals}: {}{}",
            text(&output.stdout),
            text(&output.stderr)
        );
        assert!(text(&output.stdout).contains("robots     2"), "{goals}");
    }
}

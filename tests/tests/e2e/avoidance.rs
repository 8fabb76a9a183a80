//! Collision avoidance in the built-in controller, through the real binaries: it keeps no state,
//! so a live swap to identical settings in the middle of an avoidance manoeuvre leaves a lockstep
//! run byte-identical. (The crowd scenarios' goals are in crowds.rs.)

use std::fmt::Write;
use std::path::Path;
use std::time::Duration;

use fleet_tests::*;

/// 12 robots on a 4 m circle sent to their antipodes with avoidance on; `swap` adds a scripted
/// identical-settings swap at t = 6 s, when they are avoiding one another in the centre.
fn circle(swap: bool) -> String {
    let mut text = String::from(
        "[scenario]\nname = \"avoid-swap\"\nduration = 60.0\n\n[world]\nsize = [12.0, 12.0]\n\n\
         [controller.avoidance]\nenabled = true\n",
    );
    for i in 0..12 {
        let a = std::f64::consts::TAU * i as f64 / 12.0;
        let inward = a + std::f64::consts::PI;
        let (x, y) = (4.0 * a.cos(), 4.0 * a.sin());
        write!(
            text,
            "\n[[robots]]\nstart = [{x:.4}, {y:.4}, {inward:.4}]\npark = [{:.4}, {:.4}, {inward:.4}]\n",
            -x, -y
        )
        .unwrap();
    }
    if swap {
        text += "\n[[events]]\nat = 6.0\nswap-controller = { set = {} }\n";
    }
    text
}

fn run(dir: &Path, name: &str, scenario: String) -> serde_json::Value {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, scenario).unwrap();
    let out = dir.join(name);
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .arg("--no-plot");
    let output = run_with_watchdog(cmd, Duration::from_secs(180));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&text(&output.stdout)));
    read_json(&out.join("summary.json"))
}

#[test]
fn an_identical_settings_swap_mid_avoidance_leaves_a_lockstep_run_byte_identical() {
    let dir = scratch("avoid-swap");
    let plain = run(&dir, "plain", circle(false));
    let swapped = run(&dir, "swapped", circle(true));
    assert_eq!(plain["all_done"], true, "{plain:#}");
    assert_eq!(plain["collisions"], 0, "{plain:#}");
    let swaps = swapped["swaps"].as_array().unwrap();
    assert_eq!(swaps.len(), 1, "{swapped:#}");
    assert_eq!(
        swaps[0]["at_tick"], 300,
        "first tick with t >= 6 s at 50 Hz"
    );
    assert_eq!(swaps[0]["missed_ticks"], 0);
    let a = std::fs::read(dir.join("plain/trajectories.csv")).unwrap();
    let b = std::fs::read(dir.join("swapped/trajectories.csv")).unwrap();
    assert!(
        a == b,
        "the swap changed the trajectories of an avoiding fleet"
    );
}

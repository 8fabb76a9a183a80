//! `fleet list`: the runs alive on this host.

use anyhow::Result;

use crate::registry;

pub fn execute() -> Result<u8> {
    let runs = registry::live_runs();
    if runs.is_empty() {
        println!("no live runs");
        return Ok(0);
    }
    println!(
        "{:<22} {:>7} {:<9} {:>5}  {:<24} out",
        "run", "robots", "mode", "epoch", "scenario"
    );
    for r in runs {
        println!(
            "{:<22} {:>7} {:<9} {:>5}  {:<24} {}",
            r.id, r.robots, r.mode, r.active_epoch, r.scenario, r.out_dir
        );
    }
    Ok(0)
}

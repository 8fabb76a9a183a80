//! `fleet list`: the runs alive on this host.

use anyhow::Result;

use crate::escape::escaped;
use crate::registry;

pub fn execute() -> Result<u8> {
    let runs = registry::live_runs()?;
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
            escaped(&r.id),
            r.robots,
            escaped(&r.mode),
            r.active_epoch,
            escaped(&r.scenario),
            escaped(&r.out_dir)
        );
    }
    Ok(0)
}

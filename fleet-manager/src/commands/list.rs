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
        "{:<22} {:>7} {:<9} {:>5}  {:<24} {:<24} controller",
        "run", "robots", "mode", "epoch", "scenario", "out"
    );
    for r in runs {
        println!(
            "{:<22} {:>7} {:<9} {:>5}  {:<24} {:<24} {}",
            escaped(&r.id),
            r.robots,
            escaped(&r.mode),
            r.active_epoch,
            escaped(&r.scenario),
            escaped(&r.out_dir),
            escaped(r.active_program.as_deref().unwrap_or("-"))
        );
    }
    Ok(0)
}

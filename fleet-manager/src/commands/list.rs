//! `fleet list`: the runs alive on this host, and each run's controller groups (robots,
//! program, epoch in charge) when it has several.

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
        if r.groups.len() > 1 {
            for g in &r.groups {
                let host = if g.host == "local" { "" } else { " (remote)" };
                println!(
                    "  group {:<16} robots {:<20} epoch {:>3}  {}{host}",
                    escaped(&g.name),
                    escaped(&g.robots),
                    g.epoch,
                    escaped(&g.program),
                );
            }
        }
    }
    Ok(0)
}

//! `fleet check SCENARIO`: validate and print what the scenario resolves to, its controller
//! groups included (`--json`: the fleet description the sim publishes). A section's line is
//! its own `summary()` (`fleet_protocol::scenario::section`).

use anyhow::Result;
use fleet_protocol::scenario::{self, groups, Group, Overrides};

use super::BadInput;
use crate::cli::CheckArgs;
use crate::escape::{escaped, shown};

pub fn execute(args: &CheckArgs) -> Result<u8> {
    let overrides = Overrides {
        robots: args.robots,
        mode: None,
        ..Default::default()
    };
    let mut s = scenario::load(&args.scenario, &overrides)?;
    // What `fleet run` checks before it starts anything: every program can be started.
    super::run::choose_program_from(None, None, &mut s)?;
    fleet_protocol::reference::check_all(&s)
        .map_err(|e| BadInput(format!("{}: {e}", args.scenario.display())))?;
    if args.json {
        let description = fleet_protocol::description::describe(&s);
        println!("{}", serde_json::to_string_pretty(&description)?);
        return Ok(0);
    }
    let t = &s.timing;
    println!("{}: ok", shown(&args.scenario));
    println!(
        "  scenario   {} (seed {}), {} s{}",
        escaped(&s.name),
        s.seed,
        s.duration,
        if s.stop_when_done {
            ", stops when every task is done"
        } else {
            ""
        }
    );
    println!(
        "  robots     {} ({} listed, {} generated)",
        s.robots.len(),
        s.explicit_robots,
        s.robots.len() - s.explicit_robots
    );
    println!("  timing     {}", t.summary(s.total_ticks()));
    if t.physics_threads > 0 {
        let ignored = if fleet_sim::physics_threads::HAS_WORKERS {
            ""
        } else {
            " (ignored: this build has no worker threads; build with --features fleet-manager/parallel)"
        };
        println!("  physics    {} worker threads{ignored}", t.physics_threads);
    }
    println!("  avoidance  {}", s.avoidance.summary());
    let drops = s.noise.is_some_and(|n| n.drop_probability > 0.0);
    println!(
        "  watchdogs  {}{}",
        t.watchdogs(),
        if drops {
            " (command-timeout also for [noise]'s dropped commands, simulated time)"
        } else {
            ""
        }
    );
    println!(
        "  world      {} × {} m, friction {}, {} obstacles",
        s.world.size[0],
        s.world.size[1],
        s.world.friction,
        s.world.obstacles.len()
    );
    println!("  parking    {}", s.parking.summary());
    if let Some(noise) = &s.noise {
        println!("  noise      {}", noise.summary());
    }
    if let Some(sensors) = &s.sensors {
        println!("  sensors    {}", sensors.summary());
    }
    let mut kinds: Vec<(&str, usize)> = Vec::new();
    for r in &s.robots {
        match kinds.iter_mut().find(|(k, _)| *k == r.task.kind()) {
            Some((_, n)) => *n += 1,
            None => kinds.push((r.task.kind(), 1)),
        }
    }
    let tasks: Vec<String> = kinds.iter().map(|(k, n)| format!("{n} {k}")).collect();
    println!("  tasks      {}", tasks.join(", "));
    print_groups(&s);
    Ok(0)
}

/// The controller groups: one line each with its robots, program, host, avoidance and
/// settings.
fn print_groups(s: &scenario::ResolvedScenario) {
    let implicit = if s.explicit_groups {
        ""
    } else {
        " (no [[controllers]]: one group with every robot)"
    };
    println!("  groups     {}{implicit}", s.groups.len());
    let width = s.groups.iter().map(|g| g.name.len()).max().unwrap_or(0);
    for g in &s.groups {
        println!("    {:width$}  {}", g.name, group_line(g));
    }
}

/// `robots 0-9,12 (11), program builtin, host local, avoidance off[, settings K=V …]`.
fn group_line(g: &Group) -> String {
    let mut line = format!(
        "robots {} ({}), program {}, host {}, avoidance {}",
        groups::list_ids(&g.robots),
        g.robots.len(),
        if g.host.is_local() {
            escaped(&g.program.to_string()).into_owned()
        } else {
            "the one `fleet join` runs".to_owned()
        },
        g.host.as_str(),
        if g.avoidance { "on" } else { "off" }
    );
    if !g.settings.is_empty() {
        line.push_str(&format!(", settings {}", escaped(&g.settings.join(" "))));
    }
    line
}

//! The generated part of a fleet (`[fleet]`): start cells on a grid, goals on another grid,
//! headings and the goal permutation drawn from the scenario's seed.

use std::f64::consts::PI;

use super::raw::{FleetSection, GoalAssignment, Heading, Layout};
use super::validate::Checker;
use super::{geometry, Pose, RobotParams, RobotSpec, ScenarioError, Task, World};
use crate::rng::SplitMix64;

pub(super) struct FleetRequest<'a> {
    pub count: usize,
    pub section: &'a FleetSection,
    pub params: RobotParams,
    pub world: &'a World,
    pub seed: u64,
    pub first_id: usize,
}

pub(super) fn generate(
    c: &Checker,
    req: &FleetRequest,
    explicit: &[RobotSpec],
) -> Result<Vec<RobotSpec>, ScenarioError> {
    let Layout::Grid = req.section.layout;
    let radius = req.params.bounding_radius();
    let spacing = req.section.spacing.unwrap_or(4.0 * radius);
    c.positive("fleet.spacing", &[spacing])?;
    if spacing < 2.0 * radius {
        return Err(c.fail(
            "fleet.spacing",
            format!(
                "{spacing} m is less than the robot's diagonal ({:.3} m)",
                2.0 * radius
            ),
        ));
    }
    let arena = [
        -req.world.size[0] / 2.0,
        -req.world.size[1] / 2.0,
        req.world.size[0] / 2.0,
        req.world.size[1] / 2.0,
    ];
    let start_region = region(c, "fleet.start-region", req.section.start_region, arena)?;
    let goal_region = region(c, "fleet.goal-region", req.section.goal_region, arena)?;

    let explicit_starts: Vec<_> = explicit
        .iter()
        .map(|r| geometry::robot(&r.params, r.start))
        .collect();
    let explicit_goals: Vec<_> = explicit
        .iter()
        .map(|r| geometry::robot(&r.params, r.task.final_goal()))
        .collect();
    // Goal cells sit between the start cells where the two regions overlap, so that no goal
    // lies on another robot's start; apart, the two grids have the same shape.
    let overlap = start_region[0] < goal_region[2]
        && goal_region[0] < start_region[2]
        && start_region[1] < goal_region[3]
        && goal_region[1] < start_region[3];
    let goal_offset = if overlap { 0.5 * spacing } else { 0.0 };
    let shapes = req.world.obstacles.len() + explicit.len();
    super::limits::check_grid(c, "fleet.start-region", start_region, spacing, shapes)?;
    super::limits::check_grid(c, "fleet.goal-region", goal_region, spacing, shapes)?;
    let starts = free_cells(req, start_region, spacing, 0.0, &explicit_starts);
    let goals = free_cells(req, goal_region, spacing, goal_offset, &explicit_goals);
    let key = "fleet.count";
    let goals_follow_starts = matches!(
        req.section.goals,
        GoalAssignment::Offset | GoalAssignment::SwapPairs
    );
    for (what, cells) in [("start", &starts), ("goal", &goals)] {
        if what == "goal" && goals_follow_starts {
            continue; // goals follow the starts; the placement check tests them
        }
        if cells.len() < req.count {
            return Err(c.fail(
                key,
                format!(
                    "{} robots need {} free {what} cells, but the {what} region holds only {} at \
                     spacing {spacing} m: enlarge world.size or the region, or lower the spacing",
                    req.count,
                    req.count,
                    cells.len()
                ),
            ));
        }
    }
    for (key, h) in [
        ("fleet.start-heading", req.section.start_heading),
        ("fleet.goal-heading", req.section.goal_heading),
    ] {
        if let Heading::Fixed(theta) = h {
            c.angle(key, theta)?;
        }
    }
    let mut starts = spread(&starts, req.count);
    // Goals that follow the starts are made from them below (the goal grid may be empty).
    let mut goals = if goals_follow_starts {
        Vec::new()
    } else {
        spread(&goals, req.count)
    };
    let mut rng = SplitMix64::new(req.seed);
    match req.section.goals {
        GoalAssignment::Shuffle => rng.shuffle(&mut goals),
        GoalAssignment::Ordered => {}
        GoalAssignment::Offset => {
            let Some(d) = req.section.goal_offset else {
                return Err(c.fail(
                    "fleet.goal-offset",
                    "goals = \"offset\" needs goal-offset = [dx, dy]",
                ));
            };
            c.finite("fleet.goal-offset", &d)?;
            goals = starts.iter().map(|s| (s.0 + d[0], s.1 + d[1])).collect();
        }
        GoalAssignment::SwapPairs => goals = swap_pairs(&starts),
    }
    Ok(starts
        .drain(..)
        .zip(goals.drain(..))
        .enumerate()
        .map(|(i, (s, g))| RobotSpec {
            id: req.first_id + i,
            params: req.params,
            start: Pose::new(s.0, s.1, heading(req.section.start_heading, &mut rng)),
            task: Task::Park {
                goal: Pose::new(g.0, g.1, heading(req.section.goal_heading, &mut rng)),
            },
        })
        .collect())
}

fn heading(h: Heading, rng: &mut SplitMix64) -> f64 {
    // Draw even for a fixed heading, so that fixing one heading leaves the other's draws alone.
    let drawn = rng.uniform(-PI, PI);
    match h {
        Heading::Fixed(theta) => theta,
        Heading::Random => drawn,
    }
}

fn region(
    c: &Checker,
    key: &str,
    given: Option<[f64; 4]>,
    arena: [f64; 4],
) -> Result<[f64; 4], ScenarioError> {
    let Some(r) = given else { return Ok(arena) };
    c.finite(key, &r)?;
    if r[0] >= r[2] || r[1] >= r[3] {
        return Err(c.fail(key, "must be [x-min, y-min, x-max, y-max] with min < max"));
    }
    Ok([
        r[0].max(arena[0]),
        r[1].max(arena[1]),
        r[2].min(arena[2]),
        r[3].min(arena[3]),
    ])
}

/// Grid cells inside `region` (offset by `offset`) where a robot in any heading fits, clear of
/// the walls, the obstacles and the explicit robots.
fn free_cells(
    req: &FleetRequest,
    region: [f64; 4],
    spacing: f64,
    offset: f64,
    explicit: &[geometry::Placed],
) -> Vec<(f64, f64)> {
    let radius = req.params.bounding_radius();
    let margin = radius + 0.05;
    let obstacles: Vec<_> = req.world.obstacles.iter().map(geometry::obstacle).collect();
    let (x0, y0) = (region[0] + margin + offset, region[1] + margin + offset);
    let (x1, y1) = (region[2] - margin, region[3] - margin);
    let half = [
        req.world.size[0] / 2.0 - margin,
        req.world.size[1] / 2.0 - margin,
    ];
    let mut cells = Vec::new();
    let mut y = y0;
    while y <= y1 + 1e-9 {
        let mut x = x0;
        while x <= x1 + 1e-9 {
            let disc = geometry::disc(x, y, radius + 0.05);
            let clear = x.abs() <= half[0]
                && y.abs() <= half[1]
                && !obstacles.iter().any(|o| disc.intersects(o))
                && !explicit.iter().any(|e| disc.intersects(e));
            if clear {
                cells.push((x, y));
            }
            x += spacing;
        }
        y += spacing;
    }
    cells
}

/// `n` of `cells`, spread evenly over the list.
fn spread(cells: &[(f64, f64)], n: usize) -> Vec<(f64, f64)> {
    (0..n).map(|i| cells[i * cells.len() / n]).collect()
}

/// Each start's neighbour in its row, pairwise (1st ↔ 2nd, 3rd ↔ 4th, … of each row, the cells
/// being in row order); the last of a row of odd length keeps its own cell.
fn swap_pairs(starts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut goals = starts.to_vec();
    let mut i = 0;
    while i < starts.len() {
        let row = starts[i..]
            .iter()
            .take_while(|s| s.1 == starts[i].1)
            .count();
        for pair in (i..i + row - row % 2).step_by(2) {
            goals.swap(pair, pair + 1);
        }
        i += row;
    }
    goals
}

//! trajectories.png: the arena, its obstacles, and every robot's path from start to final
//! pose, with its goal, its reference when it tracked one, the robots not done in red, and a
//! dark triangle at the final pose of each robot that collided with another. With several
//! controller groups, a colour per group (and the legend lists the groups).

use std::path::Path;

use anyhow::Result;
use fleet_protocol::results::Summary;
use fleet_protocol::scenario::groups::list_ids;
use plotters::prelude::*;

use super::axes;
use super::font::{self, Anchor};
use super::legend::{self, Entry, Key};
use super::lines;
use super::palette;
use super::png_file;
use super::run_data::{RunData, Track};
use super::view::{bounds, draw_world, equal_aspect, map_builder, map_plot_size};

pub const SIZE: (u32, u32) = (1200, 1000);
/// Pixels clear on the map's right.
const MARGIN_RIGHT: u32 = 24;
const LEGEND_W: u32 = 260;
const TITLE_H: u32 = 46;
/// Fleets up to this size get an id beside each start and a legend line per robot.
const NAMED: usize = 12;

/// Marker sizes and line widths for the fleet's size: a 2,000-robot fleet must not be a blot.
struct Sizes {
    path: u32,
    marker: i32,
    heading_ticks: bool,
    failed_path: u32,
    ring: i32,
}

impl Sizes {
    fn for_fleet(n: usize) -> Self {
        let (path, marker, heading_ticks, failed_path, ring) = match n {
            0..=50 => (2, 6, true, 3, 9),
            51..=500 => (1, 3, true, 2, 6),
            501..=2000 => (1, 1, false, 2, 4),
            _ => (1, 1, false, 1, 3),
        };
        Self {
            path,
            marker,
            heading_ticks,
            failed_path,
            ring,
        }
    }
}

/// More robots not done than this, and their red paths say it without rings.
const RINGS_UP_TO: usize = 100;
/// More robots that collided than this, and the legend counts them without marks.
const COLLIDED_MARKS_UP_TO: usize = 200;

pub fn draw(run: &RunData, out: &Path) -> Result<()> {
    let mut pixels = png_file::canvas(SIZE);
    paint(run, &mut pixels)?;
    png_file::write(out, SIZE, &pixels)
}

fn paint(run: &RunData, pixels: &mut [u8]) -> Result<()> {
    let s = &run.summary;
    let root = BitMapBackend::with_buffer(pixels, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let centre = (SIZE.0 / 2) as i32;
    font::draw(
        &root,
        &super::title(s),
        (centre, 12),
        Anchor::TopCentre,
        axes::TITLE,
    )?;
    let (_, body) = root.split_vertically(TITLE_H);
    let (chart_area, legend_area) = body.split_horizontally(SIZE.0 - LEGEND_W);

    let (x, y) = equal_aspect(bounds(run), map_plot_size(&chart_area, MARGIN_RIGHT)?);
    // The same step along both axes: a square grid.
    let step = axes::round_step((x.end - x.start).max(y.end - y.start), 10);
    let (x_ticks, y_ticks) = (axes::ticks_every(&x, step), axes::ticks_every(&y, step));
    let mut chart =
        map_builder(&chart_area, MARGIN_RIGHT).build_cartesian_2d(x.clone(), y.clone())?;
    let frame = axes::Frame::new(
        chart.plotting_area().get_pixel_range(),
        &x_ticks,
        &y_ticks,
        |x, y| chart.backend_coord(&(x, y)),
    );
    frame.draw_grid(&root, palette::GRID)?;
    let span = (x.end - x.start).max(y.end - y.start);

    if let Some(world) = &s.world {
        draw_world(&mut chart, world)?;
    }

    let n = s.per_robot.len();
    let colours = robot_colours(s);
    let sizes = Sizes::for_fleet(n);
    let point = |p: &[f64; 2]| (p[0], p[1]);
    // Paths, then references dashed over them; a path that has a reference is drawn wide and
    // light, so that the reference shows on it (a good tracker's path lies on its reference)
    // and where they part. Then the robots not done over everything.
    let robots = || s.per_robot.iter().zip(&run.tracks).enumerate();
    let tracked = |t: &Track| t.reference.len() > 1;
    for (i, (_, track)) in robots().filter(|(_, (r, _))| r.done) {
        let style = if tracked(track) {
            tracked_path_colour(colours[i]).stroke_width(sizes.path + 3)
        } else {
            colours[i].stroke_width(sizes.path)
        };
        lines::draw(&mut chart, track.path.iter().map(point), style)?;
    }
    for (i, (_, track)) in robots().filter(|(_, (_, t))| tracked(t)) {
        chart.draw_series(DashedLineSeries::new(
            track.reference.iter().map(point),
            8,
            5,
            colours[i].stroke_width(sizes.path),
        ))?;
    }
    for (_, (_, track)) in robots().filter(|(_, (r, _))| !r.done) {
        let style = palette::FAILED.stroke_width(sizes.failed_path);
        lines::draw(&mut chart, track.path.iter().map(point), style)?;
    }
    // Goals with their heading, starts, and a ring at the final pose of each robot not done.
    let (tick, tick_width) = if n <= 50 {
        (0.03 * span, 2)
    } else {
        (0.015 * span, 1)
    };
    for (i, r) in s.per_robot.iter().enumerate() {
        let colour = colours[i];
        let [gx, gy, gth] = r.goal;
        if sizes.heading_ticks {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(gx, gy), (gx + tick * gth.cos(), gy + tick * gth.sin())],
                palette::darker(colour, 0.5).stroke_width(tick_width),
            )))?;
        }
        chart.draw_series(std::iter::once(Cross::new(
            (gx, gy),
            sizes.marker,
            colour.stroke_width(2),
        )))?;
        let start = (r.start[0], r.start[1]);
        chart.draw_series(std::iter::once(Circle::new(
            start,
            sizes.marker,
            colour.filled(),
        )))?;
        if sizes.marker > 1 {
            chart.draw_series(std::iter::once(Circle::new(
                start,
                sizes.marker,
                BLACK.stroke_width(1),
            )))?;
        }
        if n <= NAMED {
            let (px, py) = chart.backend_coord(&start);
            let at = (px + 6, py - 20);
            font::draw(
                &root,
                &r.id.to_string(),
                at,
                Anchor::TopLeft,
                axes::TICK_LABEL,
            )?;
        }
    }
    if run.not_done().len() <= RINGS_UP_TO {
        let ends = s.per_robot.iter().filter(|r| !r.done);
        let ring = palette::FAILED.stroke_width(2);
        chart.draw_series(
            ends.map(|r| Circle::new((r.final_pose[0], r.final_pose[1]), sizes.ring, ring)),
        )?;
    }
    let collided: Vec<_> = s.per_robot.iter().filter(|r| r.collisions > 0).collect();
    if collided.len() <= COLLIDED_MARKS_UP_TO {
        let mark = palette::COLLIDED.filled();
        let size = sizes.marker + 3;
        chart.draw_series(
            collided
                .iter()
                .map(|r| TriangleMarker::new((r.final_pose[0], r.final_pose[1]), size, mark)),
        )?;
    }

    frame.draw_axes(&root, ("x (m)", "y (m)"))?;
    legend::draw(&legend_area, 10, &entries(run)?)?;
    root.present()?;
    Ok(())
}

fn entries(run: &RunData) -> Result<Vec<Entry>> {
    let s = &run.summary;
    let n = s.per_robot.len();
    let colours = robot_colours(s);
    let first = colours.first().copied().unwrap_or(palette::robot(0, n));
    let by_group = s.groups.len() > 1;
    let mut e = vec![
        Entry::new(Key::Heading, "Key"),
        Entry::new(
            Key::Line(first, 2),
            if by_group {
                "path (a colour per group)"
            } else if n > 1 {
                "path (a colour per robot)"
            } else {
                "path"
            },
        ),
    ];
    if run.tracks.iter().any(|t| t.reference.len() > 1) {
        e.push(Entry::new(Key::Dashed(first), "reference"));
        e.push(Entry::new(
            Key::Line(tracked_path_colour(first), 5),
            "path of a tracking task",
        ));
    }
    e.push(Entry::new(Key::Dot(first), "start"));
    e.push(Entry::new(Key::Goal(first), "goal, heading"));
    if s.world.as_ref().is_some_and(|w| !w.obstacles.is_empty()) {
        e.push(Entry::new(
            Key::Fill(palette::OBSTACLE.to_rgba()),
            "obstacle",
        ));
    }
    let failed = run.not_done();
    if !failed.is_empty() {
        e.push(Entry::new(Key::Line(palette::FAILED, 3), "path, not done"));
        if failed.len() <= RINGS_UP_TO {
            e.push(Entry::new(
                Key::Ring(palette::FAILED),
                "final pose, not done",
            ));
        }
    }
    let collided = s.per_robot.iter().filter(|r| r.collisions > 0).count();
    if collided > 0 {
        let text = if collided <= COLLIDED_MARKS_UP_TO {
            format!("collided ({collided} of {n})")
        } else {
            format!("collided: {collided} of {n}, not marked")
        };
        e.push(Entry::new(Key::Triangle(palette::COLLIDED), text));
    }
    if by_group {
        e.push(Entry::new(Key::Note, ""));
        e.push(Entry::new(Key::Heading, "Groups"));
        for (g, group) in s.groups.iter().enumerate() {
            e.push(Entry::new(
                Key::Line(palette::robot(g, s.groups.len()), 3),
                format!(
                    "{}: robots {}",
                    crate::escape::escaped(&group.name),
                    list_ids(&group.robots)
                ),
            ));
        }
    }
    if n <= NAMED {
        e.push(Entry::new(Key::Note, ""));
        e.push(Entry::new(Key::Heading, "Robots"));
        for (i, r) in s.per_robot.iter().enumerate() {
            let colour = if r.done { colours[i] } else { palette::FAILED };
            let outcome = if r.done { "done" } else { "NOT DONE" };
            let group = if by_group {
                format!(" [{}]", crate::escape::escaped(&r.group))
            } else {
                String::new()
            };
            e.push(Entry::new(
                Key::Line(colour, 3),
                format!(
                    "{} {}{group}: {outcome}, {:.3} m",
                    r.id, r.task, r.position_error_m
                ),
            ));
        }
    }
    if !failed.is_empty() {
        e.extend(legend::not_done(&failed, n, LEGEND_W, 10)?);
    }
    Ok(e)
}

fn tracked_path_colour(colour: RGBColor) -> RGBColor {
    palette::lighter(colour, 0.6)
}

/// Each robot's colour (by `per_robot` index): one per robot, or with several controller
/// groups one per group (each robot's group read from summary.json).
fn robot_colours(s: &Summary) -> Vec<RGBColor> {
    let n = s.per_robot.len();
    let groups = s.groups.len();
    if groups < 2 {
        return (0..n).map(|i| palette::robot(i, n)).collect();
    }
    s.per_robot
        .iter()
        .map(|r| {
            let g = s.groups.iter().position(|g| g.name == r.group).unwrap_or(0);
            palette::robot(g, groups)
        })
        .collect()
}

//! The 3D scene of a run in Foxglove's schemas: the arena and obstacles and the goals (once),
//! and the robots at each recorded tick. The world is the x-y plane, z up, frame "world".

use fleet_protocol::scenario::{Obstacle, ResolvedScenario};
use fleet_protocol::wire::RobotStatus;
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, KeyValuePair, LinePrimitive, Point3,
    Pose, PosesInFrame, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive,
    Timestamp, Vector3,
};

use super::frame::Frame;

pub const FRAME_ID: &str = "world";
/// Fleets up to this size get an entity per robot, labelled with its id.
const ENTITY_PER_ROBOT_UP_TO: usize = 64;
const OBSTACLE_HEIGHT: f64 = 0.4;
const ROBOT_HEIGHT: f64 = 0.15;

const FLOOR: Color = rgba(0.93, 0.93, 0.90, 1.0);
const WALL: Color = rgba(0.25, 0.25, 0.28, 1.0);
const OBSTACLE: Color = rgba(0.55, 0.55, 0.58, 1.0);
const GOAL: Color = rgba(0.15, 0.65, 0.25, 0.6);
const ACTIVE: Color = rgba(0.16, 0.45, 0.85, 1.0);
const DONE: Color = rgba(0.15, 0.65, 0.25, 1.0);
const TROUBLE: Color = rgba(0.85, 0.2, 0.15, 1.0);
const HEADING: Color = rgba(1.0, 1.0, 1.0, 1.0);
const REFERENCE: Color = rgba(0.95, 0.55, 0.1, 1.0);

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

pub fn stamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// A pose in the plane: at (x, y, z), turned by `theta` about z.
fn pose(x: f64, y: f64, z: f64, theta: f64) -> Pose {
    let half = 0.5 * theta;
    Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: half.sin(),
            w: half.cos(),
        }),
    }
}

fn entity(id: &str, ns: u64) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp(ns)),
        frame_id: FRAME_ID.into(),
        id: id.into(),
        ..Default::default()
    }
}

/// `/arena`: the floor, the walls' outline and the obstacles.
pub fn arena(s: &ResolvedScenario) -> SceneUpdate {
    let [w, h] = s.world.size;
    let mut e = entity("arena", 0);
    e.cubes.push(CubePrimitive {
        pose: Some(pose(0.0, 0.0, -0.01, 0.0)),
        size: Some(Vector3 {
            x: w,
            y: h,
            z: 0.02,
        }),
        color: Some(FLOOR),
    });
    let corner = |x: f64, y: f64| Point3 { x, y, z: 0.0 };
    let (hw, hh) = (0.5 * w, 0.5 * h);
    e.lines.push(LinePrimitive {
        r#type: foxglove::messages::line_primitive::Type::LineLoop as i32,
        // Just above the floor's top face (z = 0), so the two do not flicker.
        pose: Some(pose(0.0, 0.0, 0.005, 0.0)),
        thickness: 0.08,
        points: vec![
            corner(-hw, -hh),
            corner(hw, -hh),
            corner(hw, hh),
            corner(-hw, hh),
        ],
        color: Some(WALL),
        ..Default::default()
    });
    for o in &s.world.obstacles {
        match *o {
            Obstacle::Box {
                center,
                size,
                angle,
            } => e.cubes.push(CubePrimitive {
                pose: Some(pose(center[0], center[1], 0.5 * OBSTACLE_HEIGHT, angle)),
                size: Some(Vector3 {
                    x: size[0],
                    y: size[1],
                    z: OBSTACLE_HEIGHT,
                }),
                color: Some(OBSTACLE),
            }),
            Obstacle::Circle { center, radius } => e.cylinders.push(CylinderPrimitive {
                pose: Some(pose(center[0], center[1], 0.5 * OBSTACLE_HEIGHT, 0.0)),
                size: Some(Vector3 {
                    x: 2.0 * radius,
                    y: 2.0 * radius,
                    z: OBSTACLE_HEIGHT,
                }),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Some(OBSTACLE),
            }),
        }
    }
    SceneUpdate {
        entities: vec![e],
        ..Default::default()
    }
}

/// `/goals`: an arrow at each robot's final goal, pointing along the goal heading.
pub fn goals(s: &ResolvedScenario) -> SceneUpdate {
    let mut e = entity("goals", 0);
    for spec in &s.robots {
        let g = spec.task.final_goal();
        let l = spec.params.footprint[0];
        e.arrows.push(ArrowPrimitive {
            pose: Some(pose(g.x, g.y, 0.01, g.theta)),
            shaft_length: 0.6 * l,
            shaft_diameter: 0.08 * l,
            head_length: 0.3 * l,
            head_diameter: 0.25 * l,
            color: Some(GOAL),
        });
    }
    SceneUpdate {
        entities: vec![e],
        ..Default::default()
    }
}

/// `/robots/goals`: the goals as poses (for plots and for tools that take poses).
pub fn goal_poses(s: &ResolvedScenario) -> PosesInFrame {
    PosesInFrame {
        timestamp: Some(stamp(0)),
        frame_id: FRAME_ID.into(),
        poses: s
            .robots
            .iter()
            .map(|spec| {
                let g = spec.task.final_goal();
                pose(g.x, g.y, 0.0, g.theta)
            })
            .collect(),
    }
}

/// `/robots/poses`: every robot's pose at the frame's tick.
pub fn poses(f: &Frame) -> PosesInFrame {
    PosesInFrame {
        timestamp: Some(stamp(f.time_ns())),
        frame_id: FRAME_ID.into(),
        poses: f
            .states
            .iter()
            .map(|r| pose(r.x, r.y, 0.0, r.theta))
            .collect(),
    }
}

/// `/robots`: each robot's footprint (blue driving, green done, red stalled or stopped by the
/// watchdog), a heading arrow, its reference point while it tracks one, and its id in small
/// fleets. Small fleets get an entity per robot (`robot-<id>`, selectable in Foxglove, with its
/// task, state and controller group as metadata; with several groups its label names its
/// group); large ones one entity for all (`robots`), or with several groups one per group
/// (`robots-<group>`, its name as metadata), which is cheaper to encode.
pub fn robots(s: &ResolvedScenario, f: &Frame) -> SceneUpdate {
    let ns = f.time_ns();
    let n = f.states.len();
    let entities = if n <= ENTITY_PER_ROBOT_UP_TO {
        (0..n)
            .map(|i| {
                let mut e = entity(&format!("robot-{i}"), ns);
                add_robot(&mut e, s, f, i, true);
                e.metadata = robot_metadata(s, f, i);
                e
            })
            .collect()
    } else if s.groups.len() > 1 {
        s.groups
            .iter()
            .map(|group| {
                let mut e = entity(&format!("robots-{}", group.name), ns);
                e.cubes.reserve(group.robots.len());
                e.arrows.reserve(group.robots.len());
                for &i in group.robots.iter().filter(|&&i| i < n) {
                    add_robot(&mut e, s, f, i, false);
                }
                e.metadata = vec![KeyValuePair {
                    key: "group".into(),
                    value: group.name.clone(),
                }];
                e
            })
            .collect()
    } else {
        let mut e = entity("robots", ns);
        e.cubes.reserve(n);
        e.arrows.reserve(n);
        for i in 0..n {
            add_robot(&mut e, s, f, i, false);
        }
        vec![e]
    };
    SceneUpdate {
        entities,
        ..Default::default()
    }
}

fn robot_metadata(s: &ResolvedScenario, f: &Frame, i: usize) -> Vec<KeyValuePair> {
    let body = RobotStatus::from_wire(f.states[i].status).map_or("unknown", RobotStatus::as_str);
    let pair = |key: &str, value: &str| KeyValuePair {
        key: key.into(),
        value: value.into(),
    };
    vec![
        pair("task", s.robots[i].task.kind()),
        pair("done", if f.done[i] { "yes" } else { "no" }),
        pair("body", body),
        pair(
            "collisions",
            &f.collisions.get(i).copied().unwrap_or(0).to_string(),
        ),
        pair("group", group_of(s, i)),
    ]
}

/// The name of robot `i`'s controller group.
fn group_of(s: &ResolvedScenario, i: usize) -> &str {
    s.groups
        .iter()
        .find(|g| g.robots.binary_search(&i).is_ok())
        .map_or("", |g| g.name.as_str())
}

/// Robot `i`'s primitives, added to `e`; `labelled`: with its id above it.
fn add_robot(e: &mut SceneEntity, s: &ResolvedScenario, f: &Frame, i: usize, labelled: bool) {
    let (r, spec) = (&f.states[i], &s.robots[i]);
    let [l, w] = spec.params.footprint;
    let trouble = matches!(
        RobotStatus::from_wire(r.status),
        Some(RobotStatus::Stalled | RobotStatus::WatchdogStopped)
    );
    let color = if trouble {
        TROUBLE
    } else if f.done[i] {
        DONE
    } else {
        ACTIVE
    };
    e.cubes.push(CubePrimitive {
        pose: Some(pose(r.x, r.y, 0.5 * ROBOT_HEIGHT, r.theta)),
        size: Some(Vector3 {
            x: l,
            y: w,
            z: ROBOT_HEIGHT,
        }),
        color: Some(color),
    });
    e.arrows.push(ArrowPrimitive {
        pose: Some(pose(r.x, r.y, ROBOT_HEIGHT + 0.01, r.theta)),
        shaft_length: 0.3 * l,
        shaft_diameter: 0.1 * w,
        head_length: 0.2 * l,
        head_diameter: 0.3 * w,
        color: Some(HEADING),
    });
    if let Some([ref_x, ref_y]) = f.applied[i].reference {
        let d = 0.3 * w;
        e.spheres.push(SpherePrimitive {
            pose: Some(pose(ref_x, ref_y, 0.5 * ROBOT_HEIGHT, 0.0)),
            size: Some(Vector3 { x: d, y: d, z: d }),
            color: Some(REFERENCE),
        });
    }
    if labelled {
        e.texts.push(TextPrimitive {
            pose: Some(pose(r.x, r.y, ROBOT_HEIGHT + 0.3, 0.0)),
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: Some(rgba(0.1, 0.1, 0.1, 1.0)),
            text: if s.groups.len() > 1 {
                format!("{i} {}", group_of(s, i))
            } else {
                i.to_string()
            },
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{Applied, Reported};
    use fleet_protocol::scenario::{self, Overrides};
    use fleet_protocol::wire::RobotState;

    fn fleet(n: usize) -> (ResolvedScenario, Frame) {
        let text = format!(
            "[scenario]\nduration = 10.0\n[world]\nsize = [80.0, 80.0]\n[fleet]\ncount = {n}\n"
        );
        let s = scenario::parse(&text, "test", "test", &Overrides::default()).unwrap();
        let mut f = Frame {
            tick: 3,
            t: 0.06,
            states: vec![RobotState::default(); n],
            applied: vec![Applied::STOP; n],
            reported: vec![Reported::default(); n],
            done: vec![false; n],
            ..Default::default()
        };
        f.states[1].status = RobotStatus::Stalled as u32;
        f.done[0] = true;
        f.applied[2].reference = Some([1.0, 2.0]);
        (s, f)
    }

    #[test]
    fn small_fleets_get_an_entity_per_robot_coloured_by_state() {
        let (s, f) = fleet(4);
        let scene = robots(&s, &f);
        assert_eq!(scene.entities.len(), 4);
        let colour = |i: usize| scene.entities[i].cubes[0].color.unwrap();
        assert_eq!((colour(0), colour(1), colour(3)), (DONE, TROUBLE, ACTIVE));
        assert_eq!(scene.entities[2].spheres.len(), 1, "its reference point");
        assert!(scene.entities[3].spheres.is_empty());
        let stamp = scene.entities[0].timestamp.unwrap();
        assert_eq!(
            (stamp.sec(), stamp.nsec()),
            (0, 60_000_000),
            "simulated time"
        );
    }

    #[test]
    fn large_fleets_share_one_entity_without_labels() {
        let (s, f) = fleet(ENTITY_PER_ROBOT_UP_TO + 1);
        let scene = robots(&s, &f);
        assert_eq!(scene.entities.len(), 1);
        let e = &scene.entities[0];
        assert_eq!(
            (
                e.cubes.len(),
                e.arrows.len(),
                e.texts.len(),
                e.spheres.len()
            ),
            (ENTITY_PER_ROBOT_UP_TO + 1, ENTITY_PER_ROBOT_UP_TO + 1, 0, 1)
        );
    }

    /// Ten robots in two groups (`left`: 0-5, `right`: the rest), or more.
    fn two_groups(n: usize) -> (ResolvedScenario, Frame) {
        let text = format!(
            "[scenario]\nduration = 10.0\n[world]\nsize = [80.0, 80.0]\n[fleet]\ncount = {n}\n\
             [[controllers]]\nname = \"left\"\nrobots = [\"0-5\"]\n\
             [[controllers]]\nname = \"right\"\nrobots = \"rest\"\n"
        );
        let s = scenario::parse(&text, "test", "test", &Overrides::default()).unwrap();
        let f = Frame {
            states: vec![RobotState::default(); n],
            applied: vec![Applied::STOP; n],
            reported: vec![Reported::default(); n],
            done: vec![false; n],
            ..Default::default()
        };
        (s, f)
    }

    #[test]
    fn each_robot_carries_its_group() {
        let (s, f) = two_groups(10);
        let scene = robots(&s, &f);
        let group = |i: usize| {
            let e = &scene.entities[i];
            let pair = e.metadata.iter().find(|p| p.key == "group").unwrap();
            (pair.value.clone(), e.texts[0].text.clone())
        };
        assert_eq!(group(5), ("left".into(), "5 left".into()));
        assert_eq!(group(6), ("right".into(), "6 right".into()));
        // One group: the label stays the id alone, the metadata names the group.
        let (s, f) = fleet(3);
        let scene = robots(&s, &f);
        assert_eq!(scene.entities[1].texts[0].text, "1");
        assert!(scene.entities[1]
            .metadata
            .iter()
            .any(|p| p.key == "group" && p.value == "fleet"));
        // A large fleet of two groups: an entity per group.
        let (s, f) = two_groups(ENTITY_PER_ROBOT_UP_TO + 10);
        let scene = robots(&s, &f);
        let names: Vec<_> = scene.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(names, ["robots-left", "robots-right"]);
        assert_eq!(scene.entities[0].cubes.len(), 6);
        assert_eq!(scene.entities[1].cubes.len(), ENTITY_PER_ROBOT_UP_TO + 4);
    }

    #[test]
    fn headings_are_rotations_about_z() {
        let p = pose(1.0, 2.0, 0.0, std::f64::consts::PI);
        let q = p.orientation.unwrap();
        assert!((q.z - 1.0).abs() < 1e-12 && q.w.abs() < 1e-12 && q.x == 0.0 && q.y == 0.0);
    }
}

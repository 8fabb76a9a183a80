//! The wheel–ground model of a differential-drive robot: per physics step, per wheel, a motor
//! with a torque limit and a contact patch whose traction and lateral forces are bounded by μN.
//!
//! The tyre is solved implicitly at velocity level (an explicit spring-like tyre is unstable
//! at 200 Hz for stiff tyres): the forces are the ones that would remove the patch's slip
//! within the step, given the body's and the wheels' inertia, then clipped to the friction
//! circle. The two drive wheels are solved together,
//! because each one's force also moves the other's patch through the body's rotation.

use fleet_protocol::scenario::GRAVITY;

/// Mass of one wheel as a fraction of the robot's (for the wheel's spin inertia ½ m r²).
pub const WHEEL_MASS_FRACTION: f32 = 0.03;

/// Constants of one robot's drive, derived once from its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    pub mass: f32,
    /// Yaw inertia of the chassis (kg m²).
    pub inertia: f32,
    pub wheel_radius: f32,
    pub wheel_separation: f32,
    pub max_torque: f32,
    /// Spin inertia of one wheel (kg m²).
    pub wheel_inertia: f32,
    /// μ·N of one wheel: the friction circle's radius (N).
    pub max_patch_force: f32,
}

impl Drive {
    /// `footprint` is chassis length × width; the weight rests on the two drive wheels
    /// (casters carry none and add no friction).
    pub fn new(
        mass: f32,
        footprint: [f32; 2],
        wheel_radius: f32,
        wheel_separation: f32,
        max_torque: f32,
        friction: f32,
    ) -> Self {
        let inertia = mass * (footprint[0].powi(2) + footprint[1].powi(2)) / 12.0;
        let wheel_inertia = 0.5 * WHEEL_MASS_FRACTION * mass * wheel_radius.powi(2);
        Self {
            mass,
            inertia,
            wheel_radius,
            wheel_separation,
            max_torque,
            wheel_inertia,
            max_patch_force: friction * 0.5 * mass * GRAVITY as f32,
        }
    }

    /// Wheel speed set-points (rad/s) for a command: ω_L = (V − ω b/2)/r, ω_R = (V + ω b/2)/r.
    pub fn wheel_setpoints(&self, v: f32, omega: f32) -> [f32; 2] {
        let half = 0.5 * omega * self.wheel_separation;
        [
            (v - half) / self.wheel_radius,
            (v + half) / self.wheel_radius,
        ]
    }
}

/// The robot's motion in its own frame at the start of a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyMotion {
    /// Forward and sideways (to the left) velocity of the chassis centre (m/s).
    pub forward: f32,
    pub lateral: f32,
    /// Yaw rate (rad/s).
    pub yaw_rate: f32,
}

/// Forces of one step in the robot's frame, and the wheels' new spin.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelForces {
    /// Longitudinal (forward) force at the left and right patch (N).
    pub longitudinal: [f32; 2],
    /// Lateral (leftward) force at the left and right patch (N).
    pub lateral: [f32; 2],
    /// Motor torque applied to each wheel (N m).
    pub torque: [f32; 2],
    /// Wheel spin after the step (rad/s).
    pub spin: [f32; 2],
}

/// How each wheel's motor and tyre behave within the step (the active set of the solve).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Motor {
    /// The motor reaches its set-point within the step, under its torque limit.
    Servo,
    /// The motor gives its full torque, with this sign.
    Saturated(f32),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Tyre {
    /// The patch rolls without slip.
    Grip,
    /// The patch slides: the force is the friction bound, with this sign.
    Slide(f32),
}

/// One step of both wheels. `spin` is the wheels' spin now, `setpoint` the motors' targets.
///
/// An implicit solve over an active set: each wheel's motor either reaches its set-point or
/// saturates at ±τ_max, and each tyre either grips (rim speed = patch speed at the end of the
/// step) or slides at the friction bound. Start from servo + grip, solve the linear system for
/// the two longitudinal forces, switch whichever assumption the solution violates, repeat. The
/// wheel's own inertia is small, so an explicit motor loop would be unstable while slipping;
/// solved this way it is stable for any inertia.
pub fn solve(
    d: &Drive,
    motion: BodyMotion,
    spin: [f32; 2],
    setpoint: [f32; 2],
    dt: f32,
) -> WheelForces {
    let half_b = 0.5 * d.wheel_separation;
    let (r, j) = (d.wheel_radius, d.wheel_inertia);
    let patch = [
        motion.forward - motion.yaw_rate * half_b,
        motion.forward + motion.yaw_rate * half_b,
    ];
    // Sideways grip first: each patch removes half of the chassis's lateral velocity, within
    // the friction bound; the longitudinal force gets what remains of the friction circle.
    let lateral_demand = -0.5 * d.mass * motion.lateral / dt;
    let lateral = lateral_demand.clamp(-d.max_patch_force, d.max_patch_force);
    let capacity = (d.max_patch_force.powi(2) - lateral.powi(2))
        .max(0.0)
        .sqrt();
    // Patch speed change per unit force: Δu = dt·M·F, M = [[p, q], [q, p]].
    let p = 1.0 / d.mass + half_b * half_b / d.inertia;
    let q = 1.0 / d.mass - half_b * half_b / d.inertia;

    let mut motor = [Motor::Servo; 2];
    let mut tyre = [Tyre::Grip; 2];
    let mut force = [0.0f32; 2];
    let mut torque = [0.0f32; 2];
    let mut new_spin = spin;
    for _ in 0..8 {
        // Each wheel gives one linear equation a_i·F = c_i, or a fixed force.
        let mut rows = [[0.0f32; 3]; 2];
        for i in 0..2 {
            let mut row = if i == 0 { [p, q, 0.0] } else { [q, p, 0.0] };
            match (motor[i], tyre[i]) {
                (_, Tyre::Slide(sign)) => row = fixed(i, sign * capacity),
                (Motor::Servo, Tyre::Grip) => row[2] = (setpoint[i] * r - patch[i]) / dt,
                (Motor::Saturated(sign), Tyre::Grip) => {
                    row[i] += r * r / j;
                    row[2] = (r * spin[i] - patch[i]) / dt + r * sign * d.max_torque / j;
                }
            }
            rows[i] = row;
        }
        force = solve2(rows);
        let mut changed = false;
        for i in 0..2 {
            let patch_new = patch[i] + dt * (rows_m(p, q, i, force));
            match motor[i] {
                Motor::Servo => {
                    new_spin[i] = setpoint[i];
                    torque[i] = j * (new_spin[i] - spin[i]) / dt + force[i] * r;
                    if torque[i].abs() > d.max_torque {
                        motor[i] = Motor::Saturated(torque[i].signum());
                        changed = true;
                    }
                }
                Motor::Saturated(sign) => {
                    torque[i] = sign * d.max_torque;
                    new_spin[i] = spin[i] + dt * (torque[i] - force[i] * r) / j;
                    if (new_spin[i] - setpoint[i]) * sign > 0.0 {
                        motor[i] = Motor::Servo; // it would overshoot: the limit is not needed
                        changed = true;
                    }
                }
            }
            match tyre[i] {
                Tyre::Grip => {
                    if force[i].abs() > capacity * 1.000_01 {
                        tyre[i] = Tyre::Slide(force[i].signum());
                        changed = true;
                    }
                }
                Tyre::Slide(sign) => {
                    // Sliding forward (sign > 0) needs the rim to outrun the ground.
                    if (new_spin[i] * r - patch_new) * sign < 0.0 {
                        tyre[i] = Tyre::Grip;
                        changed = true;
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
    WheelForces {
        longitudinal: force,
        lateral: [lateral; 2],
        torque,
        spin: new_spin,
    }
}

/// Row `i` of M·F.
fn rows_m(p: f32, q: f32, i: usize, f: [f32; 2]) -> f32 {
    if i == 0 {
        p * f[0] + q * f[1]
    } else {
        q * f[0] + p * f[1]
    }
}

/// The equation F_i = value.
fn fixed(i: usize, value: f32) -> [f32; 3] {
    if i == 0 {
        [1.0, 0.0, value]
    } else {
        [0.0, 1.0, value]
    }
}

/// Solves [[a, b], [c, d]]·F = [e, f] given as rows [a, b, e], [c, d, f] (Cramer's rule; the
/// systems built above are never singular: M is positive definite).
fn solve2(rows: [[f32; 3]; 2]) -> [f32; 2] {
    let [[a, b, e], [c, d, f]] = rows;
    let det = a * d - b * c;
    [(e * d - b * f) / det, (a * f - e * c) / det]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive() -> Drive {
        Drive::new(10.0, [0.4, 0.36], 0.05, 0.3, 1.5, 0.8)
    }

    #[test]
    fn setpoints_follow_the_diff_drive_kinematics() {
        let d = drive();
        let [l, r] = d.wheel_setpoints(0.5, 1.0);
        assert!((l - (0.5 - 0.15) / 0.05).abs() < 1e-5 && (r - (0.5 + 0.15) / 0.05).abs() < 1e-5);
        // Inverse: V = r(ωR + ωL)/2, ω = r(ωR − ωL)/b.
        assert!((0.05 * (r + l) / 2.0 - 0.5).abs() < 1e-6);
        assert!((0.05 * (r - l) / 0.3 - 1.0).abs() < 1e-5);
    }

    #[test]
    fn forces_stay_inside_the_friction_circle_and_torque_inside_its_limit() {
        let d = drive();
        let motions = [
            BodyMotion {
                forward: 0.0,
                lateral: 2.0,
                yaw_rate: 0.0,
            },
            BodyMotion {
                forward: -1.0,
                lateral: 0.5,
                yaw_rate: 3.0,
            },
            BodyMotion::default(),
        ];
        for m in motions {
            for sp in [[100.0, -100.0], [0.0, 0.0], [10.0, 10.0]] {
                let f = solve(&d, m, [0.0, 5.0], sp, 1.0 / 200.0);
                for i in 0..2 {
                    assert!(f.longitudinal[i].hypot(f.lateral[i]) <= d.max_patch_force * 1.0001);
                    assert!(f.torque[i].abs() <= d.max_torque);
                    assert!(f.spin[i].is_finite());
                }
            }
        }
    }

    #[test]
    fn a_rolling_wheel_at_its_setpoint_needs_no_force() {
        let d = drive();
        let sp = d.wheel_setpoints(0.5, 0.0);
        let m = BodyMotion {
            forward: 0.5,
            lateral: 0.0,
            yaw_rate: 0.0,
        };
        let f = solve(&d, m, sp, sp, 1.0 / 200.0);
        assert!(
            f.longitudinal
                .iter()
                .chain(&f.lateral)
                .all(|x| x.abs() < 1e-3),
            "{f:?}"
        );
    }
}

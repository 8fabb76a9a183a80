//! The ideal unicycle ẋ = V cos θ, ẏ = V sin θ, θ̇ = ω: the model the laws are designed on,
//! used by their tests and by anyone checking a law without the physics.

use fleet_protocol::angle::{sinc, wrap};
use fleet_protocol::scenario::Pose;

use super::Command;

/// Advances the pose by `dt` under a constant command (exact integration of the arc).
pub fn step(pose: Pose, cmd: Command, dt: f64) -> Pose {
    let dtheta = cmd.omega * dt;
    // Chord of the arc: length V·dt·sinc(ω dt / 2), direction θ + ω dt / 2.
    let chord = cmd.v * dt * sinc(0.5 * dtheta);
    let mid = pose.theta + 0.5 * dtheta;
    Pose::new(
        pose.x + chord * mid.cos(),
        pose.y + chord * mid.sin(),
        wrap(pose.theta + dtheta),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_and_circle_are_exact() {
        let p = step(Pose::default(), Command::new(1.0, 0.0), 2.0);
        assert!((p.x - 2.0).abs() < 1e-12 && p.y.abs() < 1e-12);
        // Half a circle of radius 1: ends at (0, 2), heading π.
        let mut q = Pose::default();
        for _ in 0..1000 {
            q = step(q, Command::new(1.0, 1.0), std::f64::consts::PI / 1000.0);
        }
        assert!(q.x.abs() < 1e-9 && (q.y - 2.0).abs() < 1e-9, "{q:?}");
    }
}

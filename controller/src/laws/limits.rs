//! Saturation of commands to the robot's limits ([`Limits`], the protocol crate's: time scaling
//! retimes references to the same limits).
//!
//! The fleet clips V and ω each to its own limit, as the course does, rather than scaling
//! them together (curvature-preserving). Scaling keeps the unsaturated law's path, and that
//! path is scale-invariant: the parking law's angles α, δ evolve independently of ρ, so from
//! 10 m away a robot swings arcs ten times as wide as from 1 m, through its neighbours' lanes.
//! Clipping turns the robot toward its goal at up to ω_max first, in arcs of radius about
//! v_max/ω_max, whatever the distance. Scaling would keep the Lyapunov decrease exactly (it
//! is a change of time); with clipping the decrease holds wherever nothing saturates, and the
//! tests check that every saturated run from a spread of starts still parks. Where nothing
//! saturates both are the same law.

pub use fleet_protocol::reference::Limits;

use super::Command;

/// Clips V to ±v_max and ω to ±omega_max. A non-finite command becomes zero.
pub fn saturate(limits: &Limits, cmd: Command) -> Command {
    if !cmd.is_finite() {
        return Command::ZERO;
    }
    Command::new(
        cmd.v.clamp(-limits.v_max, limits.v_max),
        cmd.omega.clamp(-limits.omega_max, limits.omega_max),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: Limits = Limits {
        v_max: 0.5,
        omega_max: 1.0,
    };

    #[test]
    fn within_limits_is_unchanged() {
        let c = Command::new(0.3, -0.7);
        assert_eq!(saturate(&L, c), c);
    }

    #[test]
    fn each_component_is_clipped_to_its_own_limit() {
        assert_eq!(saturate(&L, Command::new(2.0, 0.5)), Command::new(0.5, 0.5));
        assert_eq!(
            saturate(&L, Command::new(-0.2, 4.0)),
            Command::new(-0.2, 1.0)
        );
        assert_eq!(
            saturate(&L, Command::new(-1.0, -3.0)),
            Command::new(-0.5, -1.0)
        );
    }

    #[test]
    fn non_finite_becomes_zero() {
        assert_eq!(saturate(&L, Command::new(f64::NAN, 0.1)), Command::ZERO);
        assert_eq!(
            saturate(&L, Command::new(0.1, f64::INFINITY)),
            Command::ZERO
        );
    }
}

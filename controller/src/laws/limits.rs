//! Saturation of commands to the robot's limits.
//!
//! The fleet scales V and ω together (curvature-preserving) rather than clipping each: a
//! positive scaling of a state-feedback law is a change of time along the same closed-loop
//! path, so the parking law's Lyapunov function still decreases (dL/dt is multiplied by the
//! scale factor); clipping each component bends the path and gives no such guarantee. Where
//! nothing saturates both are the same law.

use super::Command;

/// Speed limits of a robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    pub v_max: f64,
    pub omega_max: f64,
}

impl Limits {
    /// Scales `cmd` so that |V| ≤ v_max and |ω| ≤ omega_max, keeping ω/V. A non-finite
    /// command becomes zero.
    pub fn saturate(&self, cmd: Command) -> Command {
        if !cmd.is_finite() {
            return Command::ZERO;
        }
        let scale = (cmd.v.abs() / self.v_max)
            .max(cmd.omega.abs() / self.omega_max)
            .max(1.0);
        Command::new(cmd.v / scale, cmd.omega / scale)
    }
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
        assert_eq!(L.saturate(c), c);
    }

    #[test]
    fn saturation_keeps_curvature_and_meets_both_limits() {
        for c in [
            Command::new(2.0, 0.5),
            Command::new(-0.2, 4.0),
            Command::new(1.0, -3.0),
        ] {
            let s = L.saturate(c);
            assert!(s.v.abs() <= 0.5 + 1e-12 && s.omega.abs() <= 1.0 + 1e-12, "{s:?}");
            assert!((s.omega * c.v - s.v * c.omega).abs() < 1e-12, "curvature kept");
            assert!(s.v.abs() > 0.499 || s.omega.abs() > 0.999, "one limit is reached");
        }
    }

    #[test]
    fn non_finite_becomes_zero() {
        assert_eq!(L.saturate(Command::new(f64::NAN, 0.1)), Command::ZERO);
        assert_eq!(L.saturate(Command::new(0.1, f64::INFINITY)), Command::ZERO);
    }
}

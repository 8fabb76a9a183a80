//! `[noise]`'s start jitter: each robot's start position (σ `start-position-sd` per axis) and
//! heading (σ `start-heading-sd`) moved by a normal draw of its own, from the run's seed and the
//! robot's id ([`crate::rng::draws`], stream [`stream::START`]). Applied once, where the
//! scenario is resolved, so the sim, the controller and the description all start from the
//! same poses; the frozen form writes the poses before the jitter (and the table), so
//! resolving it again draws the same jitter once, not twice.

use super::section::noise_stream as stream;
use super::{Noise, Pose};
use crate::rng::draws;

/// The start of robot `id` (nominally at `nominal`) after the jitter of `noise`.
pub fn jittered(noise: &Noise, seed: u64, id: usize, nominal: Pose) -> Pose {
    let mut rng = draws(seed, stream::START, id as u64, 0);
    // Drawn in a fixed order whatever is on: one key on never moves the other's draws.
    let dx = rng.normal(noise.start_position_sd);
    let dy = rng.normal(noise.start_position_sd);
    let dtheta = rng.normal(noise.start_heading_sd);
    Pose::new(nominal.x + dx, nominal.y + dy, nominal.theta + dtheta)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(position: f64, heading: f64) -> Noise {
        Noise {
            start_position_sd: position,
            start_heading_sd: heading,
            ..Noise::default()
        }
    }

    #[test]
    fn the_jitter_is_a_function_of_seed_and_robot() {
        let n = noise(0.1, 0.1);
        let at = Pose::new(1.0, 2.0, 0.5);
        assert_eq!(jittered(&n, 7, 3, at), jittered(&n, 7, 3, at));
        assert_ne!(jittered(&n, 7, 3, at), jittered(&n, 8, 3, at));
        assert_ne!(jittered(&n, 7, 3, at), jittered(&n, 7, 4, at));
        assert_ne!(jittered(&n, 7, 3, at), at);
    }

    #[test]
    fn each_key_moves_only_its_own_coordinates_and_not_the_others_draws() {
        let at = Pose::new(1.0, 2.0, 0.5);
        let both = jittered(&noise(0.1, 0.2), 7, 3, at);
        let position = jittered(&noise(0.1, 0.0), 7, 3, at);
        let heading = jittered(&noise(0.0, 0.2), 7, 3, at);
        assert_eq!(position.theta, at.theta);
        assert_eq!((heading.x, heading.y), (at.x, at.y));
        assert_eq!((both.x, both.y), (position.x, position.y));
        assert_eq!(both.theta, heading.theta);
        assert_eq!(jittered(&noise(0.0, 0.0), 7, 3, at), at);
    }

    #[test]
    fn the_jitter_has_the_spread_asked_for() {
        let n = noise(0.05, 0.0);
        let dx: Vec<f64> = (0..4000)
            .map(|id| jittered(&n, 1, id, Pose::default()).x)
            .collect();
        let sd = (dx.iter().map(|x| x * x).sum::<f64>() / dx.len() as f64).sqrt();
        assert!((sd - 0.05).abs() < 0.003, "{sd}");
    }
}

//! Actuation noise: a normal draw of σ `wheel-speed-sd` (rad/s) added to each wheel's commanded
//! speed, fresh at every control tick (held over the tick's physics steps), for every robot
//! whose applied command is not exactly (0, 0): a robot held stopped (before its first
//! command, by the watchdog, or told to stand) stands still.

use fleet_protocol::rng::draws;

use super::stream;

/// The offsets (rad/s) of robot `robot`'s left and right wheel set-points at `tick`.
pub fn wheel_offsets(sd: f64, seed: u64, robot: usize, tick: u64) -> [f32; 2] {
    let mut rng = draws(seed, stream::ACTUATION, robot as u64, tick);
    [rng.normal(sd) as f32, rng.normal(sd) as f32]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_are_per_robot_per_tick_and_reproducible() {
        let a = wheel_offsets(0.2, 7, 1, 10);
        assert_eq!(a, wheel_offsets(0.2, 7, 1, 10));
        assert_ne!(a, wheel_offsets(0.2, 7, 1, 11));
        assert_ne!(a, wheel_offsets(0.2, 7, 2, 10));
        assert_ne!(a, wheel_offsets(0.2, 8, 1, 10));
        assert_ne!(a[0], a[1]);
        assert_eq!(wheel_offsets(0.0, 7, 1, 10), [0.0, 0.0]);
        let n = 5000;
        let sd = ((0..n)
            .map(|t| f64::from(wheel_offsets(0.2, 1, 0, t)[0]).powi(2))
            .sum::<f64>()
            / n as f64)
            .sqrt();
        assert!((sd - 0.2).abs() < 0.01, "{sd}");
    }
}

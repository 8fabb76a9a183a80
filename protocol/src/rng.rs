//! A small seeded generator (SplitMix64): the same seed gives the same fleet on every host;
//! and counter-based draws from it ([`draws`]) for the run's noise, each a pure function of
//! (seed, purpose, robot, tick), so that no draw depends on the order of the others.

/// SplitMix64 (Steele, Lea & Flood 2014). Not cryptographic; fast, and stable across builds.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }

    /// Uniform in 0..n (n > 0), without modulo bias worth mentioning for fleet sizes.
    pub fn below(&mut self, n: usize) -> usize {
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }

    /// Fisher–Yates shuffle.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = self.below(i + 1);
            items.swap(i, j);
        }
    }
}

/// SplitMix64's output function: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A generator of its own for one (run seed, purpose, robot, tick): the seed, a constant per
/// purpose (`stream`), the robot's index and the tick are mixed through SplitMix64 one after
/// the other. A draw is then the same whatever else is drawn, in whatever order: turning one
/// kind of noise on never moves another's draws, and neither threads nor the pipelined
/// lockstep can change a run.
pub fn draws(seed: u64, stream: u64, robot: u64, tick: u64) -> SplitMix64 {
    let golden = 0x9E37_79B9_7F4A_7C15u64;
    let mut z = mix(seed.wrapping_add(golden));
    z = mix(z ^ stream.wrapping_mul(golden));
    z = mix(z ^ robot.wrapping_add(1).wrapping_mul(0xD1B5_4A32_D192_ED03));
    z = mix(z ^ tick.wrapping_add(1).wrapping_mul(0x8CB9_2BA7_2F3D_8DD7));
    SplitMix64::new(z)
}

impl SplitMix64 {
    /// A standard normal draw (Box–Muller from two uniforms; the first kept in (0, 1] so that
    /// its logarithm is finite).
    pub fn gaussian(&mut self) -> f64 {
        let u1 = 1.0 - self.next_f64();
        let u2 = self.next_f64();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// A normal draw of standard deviation `sd`: 0 when `sd` is 0, but drawn all the same, so
    /// that the draws after it are where they are with `sd` on.
    pub fn normal(&mut self, sd: f64) -> f64 {
        sd * self.gaussian()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counter_based_draws_depend_on_every_coordinate_and_nothing_else() {
        let first = |s, p, r, t| draws(s, p, r, t).next_u64();
        let base = first(1, 2, 3, 4);
        assert_eq!(base, first(1, 2, 3, 4));
        for other in [
            first(9, 2, 3, 4),
            first(1, 9, 3, 4),
            first(1, 2, 9, 4),
            first(1, 2, 3, 9),
        ] {
            assert_ne!(base, other);
        }
        // Robot and tick are not interchangeable.
        assert_ne!(first(1, 2, 3, 4), first(1, 2, 4, 3));
    }

    #[test]
    fn gaussian_draws_have_mean_zero_and_unit_spread() {
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|t| draws(5, 1, 0, t).gaussian()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
        assert!(xs.iter().all(|x| x.is_finite()));
        assert_eq!(draws(5, 1, 0, 0).normal(0.0), 0.0);
    }

    #[test]
    fn same_seed_same_sequence_other_seed_other_sequence() {
        let a: Vec<u64> = (0..8)
            .scan(SplitMix64::new(7), |r, _| Some(r.next_u64()))
            .collect();
        let b: Vec<u64> = (0..8)
            .scan(SplitMix64::new(7), |r, _| Some(r.next_u64()))
            .collect();
        let c: Vec<u64> = (0..8)
            .scan(SplitMix64::new(8), |r, _| Some(r.next_u64()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn shuffle_is_a_permutation() {
        let mut v: Vec<usize> = (0..100).collect();
        SplitMix64::new(1).shuffle(&mut v);
        assert_ne!(v, (0..100).collect::<Vec<_>>());
        v.sort();
        assert_eq!(v, (0..100).collect::<Vec<_>>());
    }

    #[test]
    fn floats_stay_in_range() {
        let mut r = SplitMix64::new(3);
        for _ in 0..1000 {
            let x = r.uniform(-2.0, 5.0);
            assert!((-2.0..5.0).contains(&x));
        }
    }
}

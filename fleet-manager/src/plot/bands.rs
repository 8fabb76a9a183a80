//! The spread of the fleet's error at one time: percentiles over robots.

/// Nearest-rank percentiles over the robots at one time (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    pub t: f64,
    pub p10: f64,
    pub median: f64,
    pub p90: f64,
    pub max: f64,
}

/// The band of `errors` (reordered in place; NaNs ignored); `None` when there is no number.
/// O(n): three selections, no sort — it runs once per recorded tick over the whole fleet.
pub fn band(t: f64, errors: &mut Vec<f64>) -> Option<Band> {
    errors.retain(|e| !e.is_nan());
    let n = errors.len();
    if n == 0 {
        return None;
    }
    // Nearest rank: the smallest value with at least q·n values at or below it.
    let rank = |q: f64| ((q * n as f64).ceil() as usize).clamp(1, n) - 1;
    let (k10, k50, k90) = (rank(0.10), rank(0.50), rank(0.90));
    let (below, median, above) = errors.select_nth_unstable_by(k50, f64::total_cmp);
    let median = *median;
    let p10 = if k10 < k50 {
        *below.select_nth_unstable_by(k10, f64::total_cmp).1
    } else {
        median
    };
    let p90 = if k90 > k50 {
        *above
            .select_nth_unstable_by(k90 - k50 - 1, f64::total_cmp)
            .1
    } else {
        median
    };
    let max = above.iter().copied().fold(median, f64::max);
    Some(Band {
        t,
        p10,
        median,
        p90,
        max,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same percentiles by sorting.
    fn by_sorting(errors: &[f64]) -> (f64, f64, f64, f64) {
        let mut s = errors.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let at = |q: f64| s[((q * n as f64).ceil() as usize).clamp(1, n) - 1];
        (at(0.10), at(0.50), at(0.90), s[n - 1])
    }

    #[test]
    fn matches_sorting_for_every_size() {
        let mut seed = 12345u64;
        for n in 1..200 {
            let errors: Vec<f64> = (0..n)
                .map(|_| {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (seed >> 11) as f64 / (1u64 << 53) as f64 * 10.0
                })
                .collect();
            let b = band(1.5, &mut errors.clone()).unwrap();
            assert_eq!(
                (b.p10, b.median, b.p90, b.max),
                by_sorting(&errors),
                "n {n}"
            );
            assert_eq!(b.t, 1.5);
        }
    }

    #[test]
    fn nearest_rank_on_known_values() {
        let mut v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        let b = band(0.0, &mut v).unwrap();
        assert_eq!((b.p10, b.median, b.p90, b.max), (10.0, 50.0, 90.0, 100.0));
        let b = band(0.0, &mut vec![7.0]).unwrap();
        assert_eq!((b.p10, b.median, b.p90, b.max), (7.0, 7.0, 7.0, 7.0));
    }

    #[test]
    fn nan_is_ignored_and_nothing_gives_none() {
        let b = band(0.0, &mut vec![f64::NAN, 2.0, 1.0]).unwrap();
        assert_eq!((b.median, b.max), (1.0, 2.0));
        assert_eq!(band(0.0, &mut vec![]), None);
        assert_eq!(band(0.0, &mut vec![f64::NAN]), None);
    }
}

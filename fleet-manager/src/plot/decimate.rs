//! Keeping a bounded number of points from a stream of unknown length.

/// Keeps every `stride`-th point of a stream, doubling the stride (and dropping every other
/// kept point) whenever the kept points reach the cap, so a series never holds more than `cap`
/// points however long the run, the kept points stay evenly spaced, and the last point of the
/// stream is always kept (a path must end at the robot's final pose).
#[derive(Debug, Clone)]
pub struct Decimator<T> {
    kept: Vec<T>,
    /// The newest point, when it was not kept.
    last: Option<T>,
    stride: u64,
    seen: u64,
    /// The index of the next point to keep: the next multiple of `stride` (no division per
    /// point: this runs for every row of the CSV).
    next: u64,
    cap: usize,
}

impl<T: Copy> Decimator<T> {
    /// `cap` ≥ 3: room for the first point, the last, and one between.
    pub fn new(cap: usize) -> Self {
        Self {
            kept: Vec::new(),
            last: None,
            stride: 1,
            seen: 0,
            next: 0,
            cap: cap.max(3),
        }
    }

    pub fn push(&mut self, point: T) {
        if self.seen == self.next {
            self.kept.push(point);
            self.next += self.stride;
            self.last = None;
            // Leave a place for the last point.
            if self.kept.len() >= self.cap {
                // The newest point, at an odd position, goes: keep it as the last.
                if self.kept.len().is_multiple_of(2) {
                    self.last = Some(point);
                }
                self.halve();
            }
        } else {
            self.last = Some(point);
        }
        self.seen += 1;
    }

    /// The kept points, the stream's last point included.
    pub fn finish(mut self) -> Vec<T> {
        self.kept.extend(self.last);
        self.kept
    }

    /// Keeps the points at even positions: those whose index is a multiple of twice the stride.
    fn halve(&mut self) {
        let mut i = 0;
        self.kept.retain(|_| {
            i += 1;
            i % 2 == 1
        });
        self.stride *= 2;
        self.next = (self.seen / self.stride + 1) * self.stride;
    }
}

impl<T: Copy> Extend<T> for Decimator<T> {
    fn extend<I: IntoIterator<Item = T>>(&mut self, points: I) {
        points.into_iter().for_each(|p| self.push(p));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decimate(n: u64, cap: usize) -> Vec<u64> {
        let mut d = Decimator::new(cap);
        for i in 0..n {
            d.push(i);
        }
        d.finish()
    }

    #[test]
    fn short_streams_are_kept_whole() {
        assert_eq!(decimate(0, 10), Vec::<u64>::new());
        assert_eq!(decimate(1, 10), vec![0]);
        assert_eq!(decimate(9, 10), (0..9).collect::<Vec<_>>());
    }

    #[test]
    fn long_streams_stay_under_the_cap_evenly_spaced_first_and_last_kept() {
        for n in [10, 11, 100, 1_499, 1_500, 1_501, 15_000, 1_000_003] {
            for cap in [3, 10, 1_500] {
                let kept = decimate(n, cap);
                assert!(kept.len() <= cap, "n {n} cap {cap}: {} kept", kept.len());
                assert_eq!(kept[0], 0);
                assert_eq!(*kept.last().unwrap(), n - 1, "n {n} cap {cap}");
                // All but the last point are one stride apart.
                let body = &kept[..kept.len() - 1];
                let stride = body.get(1).map_or(1, |b| b - body[0]);
                assert!(stride.is_power_of_two());
                assert!(
                    body.windows(2).all(|w| w[1] - w[0] == stride),
                    "n {n} cap {cap}"
                );
                // And the stride is as small as the cap allows: at least half the cap is used.
                if n as usize >= cap {
                    assert!(
                        kept.len() >= cap / 2,
                        "n {n} cap {cap}: {} kept",
                        kept.len()
                    );
                }
            }
        }
    }
}

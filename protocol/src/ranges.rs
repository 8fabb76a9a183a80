//! The allowed ranges of the durations, counts and rates a user gives (scenario keys and
//! command-line flags), checked where they are read so that no later conversion can fail
//! (`Duration::from_secs_f64` panics on huge values, a deadline past the clock's end
//! overflows). Documented in configs/README.md.

use std::time::Duration;

/// Timeouts (`timing.*-timeout`, `--startup-timeout`): more than 0, at most a day.
pub const MAX_TIMEOUT_S: f64 = 86_400.0;
/// Simulated durations (`scenario.duration`, `events[i].at`, `fleet stress --seconds`): a day.
pub const MAX_DURATION_S: f64 = 86_400.0;
/// `supervision.backoff`, and the doubled backoff of later restarts: at most an hour.
pub const MAX_BACKOFF_S: f64 = 3_600.0;
/// `supervision.max-restarts`.
pub const MAX_RESTARTS: u32 = 1_000;
/// `timing.physics-hz`.
pub const MAX_PHYSICS_HZ: u32 = 10_000;
/// `timing.control-hz`.
pub const MAX_CONTROL_HZ: u32 = 1_000;

/// Whether zero is allowed at the bottom of a range.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Zero {
    Allowed,
    Refused,
}

/// Checks a number of seconds against `[0, max]` or `(0, max]`; the error says the range.
pub fn seconds(value: f64, zero: Zero, max: f64) -> Result<Duration, String> {
    let low_ok = match zero {
        Zero::Allowed => value >= 0.0,
        Zero::Refused => value > 0.0,
    };
    if value.is_finite() && low_ok && value <= max {
        return Ok(Duration::from_secs_f64(value));
    }
    let open = if zero == Zero::Allowed { '[' } else { '(' };
    Err(format!(
        "must be a number of seconds in {open}0, {max}]{}, got {value:?}",
        describe(max)
    ))
}

/// A count or rate in `[min, max]`; the error says the range.
pub fn count(value: u64, min: u64, max: u64) -> Result<u64, String> {
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(format!("must be in [{min}, {max}], got {value}"))
    }
}

/// " (a day)" for the limits that have a name.
fn describe(max: f64) -> &'static str {
    if max == 86_400.0 {
        " (one day)"
    } else if max == 3_600.0 {
        " (one hour)"
    } else {
        ""
    }
}

/// A clap value parser for a timeout flag in seconds: `(0, MAX_TIMEOUT_S]`.
pub fn timeout_flag(text: &str) -> Result<f64, String> {
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number of seconds"))?;
    seconds(value, Zero::Refused, MAX_TIMEOUT_S)?;
    Ok(value)
}

/// A clap value parser for a simulated duration flag in seconds: `(0, MAX_DURATION_S]`.
pub fn duration_flag(text: &str) -> Result<f64, String> {
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number of seconds"))?;
    seconds(value, Zero::Refused, MAX_DURATION_S)?;
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_in_range_pass_and_the_rest_name_the_range() {
        assert_eq!(
            seconds(1.5, Zero::Refused, MAX_TIMEOUT_S),
            Ok(Duration::from_millis(1500))
        );
        assert!(seconds(0.0, Zero::Allowed, MAX_BACKOFF_S).is_ok());
        for bad in [0.0, -1.0, 1e300, f64::NAN, f64::INFINITY, 86_400.5] {
            let e = seconds(bad, Zero::Refused, MAX_TIMEOUT_S).unwrap_err();
            assert!(e.contains("(0, 86400] (one day)"), "{e}");
        }
        assert!(seconds(1e300, Zero::Allowed, MAX_BACKOFF_S)
            .unwrap_err()
            .contains("[0, 3600] (one hour), got 1e300"));
    }

    #[test]
    fn flags_parse_and_check() {
        assert_eq!(timeout_flag("30"), Ok(30.0));
        assert!(timeout_flag("1e300").unwrap_err().contains("(0, 86400]"));
        assert!(timeout_flag("soon").unwrap_err().contains("not a number"));
        assert!(duration_flag("-1").is_err());
        assert_eq!(count(3, 0, MAX_RESTARTS as u64), Ok(3));
        assert!(count(5000, 0, 1000).unwrap_err().contains("[0, 1000]"));
    }
}

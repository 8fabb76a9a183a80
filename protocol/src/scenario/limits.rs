//! What a scenario may ask of the machine, in one place. Each limit is checked before the work
//! it bounds starts (a file is read at most this far; a fleet is refused before any robot is
//! generated), and each error names its limit. configs/README.md lists them.

/// Bytes of a file a user gives: a scenario (`fleet run/check/stress`, `fleet-sim` and
/// `fleet-controller --scenario` by hand) or a swap's settings file (`fleet swap --scenario`).
pub const MAX_USER_FILE_BYTES: u64 = 4 << 20;

/// Bytes of a frozen scenario, the copy `fleet run` writes for its own processes (every robot
/// written out: 12 MB for [`MAX_ROBOTS`] parking robots; explicit robots with long paths add
/// at most a few times a user's file).
pub const MAX_FROZEN_FILE_BYTES: u64 = 64 << 20;

/// Bytes of a run's `summary.json` read back (by `fleet run`, `fleet plot`, `fleet stress`):
/// about 1 KB a robot, so 100 MB for [`MAX_ROBOTS`]; a file far over that is not a summary.
pub const MAX_SUMMARY_BYTES: u64 = 1 << 30;

/// Bytes of a small file of the project's own or a user's that is not a scenario: a Zenoh
/// config (`--zenoh-config`), a run's secret or users file, a registry record.
pub const MAX_SMALL_FILE_BYTES: u64 = 1 << 20;

/// The largest magnitude of a number that reaches the physics engine's 32-bit floats
/// (lengths, positions, masses, torques, friction, speeds, gains): an `f32` holds up to
/// 3.4e38, and anything past it becomes infinite in the first step.
pub const MAX_MAGNITUDE: f64 = 1e9;

/// The largest magnitude of an angle (rad): headings and obstacle angles, a few hundred turns.
pub const MAX_ANGLE_RAD: f64 = 1e3;

/// The largest `scenario.seed`: TOML's integers are signed 64-bit, and every process reads
/// the seed back from the frozen scenario's TOML.
pub const MAX_SEED: u64 = i64::MAX as u64;

/// Robots in one fleet, explicit and generated together.
pub const MAX_ROBOTS: usize = 100_000;

/// Grid cells the fleet generator may enumerate in one region (start or goal): the region's
/// width / spacing × height / spacing.
pub const MAX_GRID_CELLS: f64 = 4_000_000.0;

/// Cell tests the fleet generator may make against the scene's shapes in one region: cells ×
/// (obstacles + explicit robots). Each test is a shape intersection of a microsecond or so.
pub const MAX_GRID_TESTS: f64 = 200_000_000.0;

/// A fleet of `total` robots, asked for by `key`, must fit [`MAX_ROBOTS`].
pub(super) fn check_fleet_size(
    c: &super::validate::Checker,
    key: &str,
    total: usize,
) -> Result<(), super::ScenarioError> {
    if total > MAX_ROBOTS {
        return Err(c.fail(
            key,
            format!(
                "a fleet of {} robots is over the limit of {} robots per run",
                count(total),
                count(MAX_ROBOTS)
            ),
        ));
    }
    Ok(())
}

/// A region of the fleet generator's grid: at most [`MAX_GRID_CELLS`] cells, and at most
/// [`MAX_GRID_TESTS`] tests of a cell against `shapes` obstacles and explicit robots.
pub(super) fn check_grid(
    c: &super::validate::Checker,
    key: &str,
    region: [f64; 4],
    spacing: f64,
    shapes: usize,
) -> Result<(), super::ScenarioError> {
    let cells = ((region[2] - region[0]) / spacing)
        .max(0.0)
        .floor()
        .max(0.0)
        + 1.0;
    let cells = cells * (((region[3] - region[1]) / spacing).max(0.0).floor() + 1.0);
    if cells > MAX_GRID_CELLS {
        return Err(c.fail(
            key,
            format!(
                "{:.0} × {:.0} m at spacing {spacing} m is {cells:.3e} grid cells, over the \
                 generator's limit of {} cells: shrink the region (by default the whole arena) or widen fleet.spacing",
                region[2] - region[0],
                region[3] - region[1],
                count(MAX_GRID_CELLS as usize)
            ),
        ));
    }
    let tests = cells * shapes as f64;
    if tests > MAX_GRID_TESTS {
        return Err(c.fail(
            key,
            format!(
                "{cells:.0} grid cells against {shapes} obstacles and explicit robots are \
                 {tests:.3e} placement tests, over the generator's limit of {}",
                count(MAX_GRID_TESTS as usize)
            ),
        ));
    }
    Ok(())
}

/// `N` bytes for humans: "4 MiB".
pub fn bytes(n: u64) -> String {
    if n >= 1 << 20 && n.is_multiple_of(1 << 20) {
        format!("{} MiB", n >> 20)
    } else if n >= 1 << 10 && n.is_multiple_of(1 << 10) {
        format!("{} KiB", n >> 10)
    } else {
        format!("{n} bytes")
    }
}

/// A count with thousands separators: "100,000".
pub fn count(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_read_well() {
        assert_eq!(bytes(MAX_USER_FILE_BYTES), "4 MiB");
        assert_eq!(bytes(2048), "2 KiB");
        assert_eq!(bytes(1000), "1000 bytes");
        assert_eq!(count(MAX_ROBOTS), "100,000");
        assert_eq!(count(10_000_000), "10,000,000");
        assert_eq!(count(999), "999");
    }
}

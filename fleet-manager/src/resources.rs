//! What the run's processes use, sampled from /proc while they run: CPU time, peak resident
//! memory, and the run's shared memory in /dev/shm.

use std::collections::HashMap;
use std::time::Instant;

use fleet_protocol::domain::domain_prefix;
use fleet_protocol::results::Resources;

use crate::cleanup::SHM_DIR;

/// CPU ticks (utime + stime) and peak RSS (VmHWM, kB) of a process, if it is there.
fn sample(pid: u32) -> Option<(u64, u64)> {
    let fields = crate::process_info::stat_fields(pid)?;
    // Field 3 is index 0, so utime (14) and stime (15) are 11 and 12.
    let cpu = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let hwm = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0);
    Some((cpu, hwm))
}

/// Bytes of the domain's /dev/shm files that are backed by pages (touched).
fn shm_bytes(prefix: &str) -> u64 {
    use std::os::unix::fs::MetadataExt;
    std::fs::read_dir(SHM_DIR)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
        .filter_map(|e| e.metadata().ok())
        .map(|m| m.blocks() * 512)
        .sum()
}

#[derive(Debug, Default, Clone, Copy)]
struct Seen {
    cpu_ticks: u64,
    hwm_kb: u64,
}

pub struct Monitor {
    started: Instant,
    last: Instant,
    prefix: String,
    sim: Seen,
    controllers: HashMap<u32, Seen>,
    shm_peak: u64,
}

impl Monitor {
    pub fn new(domain: &str) -> Self {
        Self {
            started: Instant::now(),
            last: Instant::now(),
            prefix: domain_prefix(domain),
            sim: Seen::default(),
            controllers: HashMap::new(),
            shm_peak: 0,
        }
    }

    /// Takes a sample of the sim and every controller process now alive.
    pub fn sample(&mut self, sim: u32, controllers: &[u32]) {
        if let Some((cpu, hwm)) = sample(sim) {
            self.sim = Seen {
                cpu_ticks: cpu,
                hwm_kb: hwm,
            };
            self.last = Instant::now();
        }
        for &pid in controllers {
            if let Some((cpu, hwm)) = sample(pid) {
                self.controllers.insert(
                    pid,
                    Seen {
                        cpu_ticks: cpu,
                        hwm_kb: hwm,
                    },
                );
            }
        }
        self.shm_peak = self.shm_peak.max(shm_bytes(&self.prefix));
    }

    pub fn finish(&self) -> Resources {
        let hz = clock_ticks_per_second();
        let wall = self
            .last
            .duration_since(self.started)
            .as_secs_f64()
            .max(1e-3);
        let percent = |ticks: u64| 100.0 * ticks as f64 / hz / wall;
        let own = sample(std::process::id()).map_or(0, |(_, hwm)| hwm);
        let mb = |kb: u64| kb as f64 / 1024.0;
        Resources {
            cpu_percent_sim: percent(self.sim.cpu_ticks),
            cpu_percent_controller: percent(self.controllers.values().map(|s| s.cpu_ticks).sum()),
            peak_rss_mb_sim: mb(self.sim.hwm_kb),
            peak_rss_mb_controller: mb(self
                .controllers
                .values()
                .map(|s| s.hwm_kb)
                .max()
                .unwrap_or(0)),
            peak_rss_mb_manager: mb(own),
            shm_mb: self.shm_peak as f64 / (1024.0 * 1024.0),
        }
    }
}

fn clock_ticks_per_second() -> f64 {
    // SAFETY: sysconf reads a constant.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if hz > 0 {
        hz as f64
    } else {
        100.0
    }
}

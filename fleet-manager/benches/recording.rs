//! What recording and the live view cost the sim: the same lockstep run with nothing, with
//! the live view and no client, and with an MCAP file (every tick and every 10th), rounds
//! interleaved; medians of the sim loop's wall time (summary.json) and ratios to "off".
//!
//! Build the binaries first, then run it:
//!     cargo build --release && cargo bench -p fleet-manager --bench recording
//! FLEET_BENCH_ROBOTS (default 1000), FLEET_BENCH_ROUNDS (5), FLEET_BENCH_SECONDS (10),
//! FLEET_BENCH_PIN (none | same | split; default none).

use std::path::{Path, PathBuf};
use std::process::Command;

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One run; returns the sim loop's wall time (s) and the recording's size (bytes).
fn run(fleet: &Path, out: &Path, cfg: &Bench, extra: &[String]) -> (f64, u64) {
    let _ = std::fs::remove_dir_all(out);
    let status = Command::new(fleet)
        .arg("run")
        .arg(repo().join("configs/stress.toml"))
        .args(["--mode", "lockstep", "--no-plot"])
        .args(["--pin", &cfg.pin])
        .args(["--robots", &cfg.robots.to_string()])
        .args(["--set", &format!("scenario.duration={}", cfg.seconds)])
        .args(["--record-every", "0"])
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .expect("fleet runs");
    assert!(status.success(), "fleet run {extra:?} failed");
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    let size = extra
        .iter()
        .position(|a| a == "--record")
        .and_then(|i| std::fs::metadata(&extra[i + 1]).ok())
        .map_or(0, |m| m.len());
    (summary["wall_time_s"].as_f64().unwrap(), size)
}

struct Bench {
    robots: usize,
    seconds: f64,
    pin: String,
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .into()
}

fn main() {
    // fleet runs the sim and the controller from its own executable: it is all that is needed.
    let fleet = PathBuf::from(env!("CARGO_BIN_EXE_fleet"));
    let cfg = Bench {
        robots: env_or("FLEET_BENCH_ROBOTS", 1000usize),
        seconds: env_or("FLEET_BENCH_SECONDS", 10.0f64),
        pin: env_or("FLEET_BENCH_PIN", "none".to_owned()),
    };
    let rounds = env_or("FLEET_BENCH_ROUNDS", 5usize);
    let scratch =
        std::env::temp_dir().join(format!("fleet-bench-recording-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();
    let mcap = scratch.join("run.mcap").display().to_string();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let variants: Vec<(&str, Vec<String>)> = vec![
        ("off", vec![]),
        (
            "live, no client",
            vec![
                "--live".into(),
                "--live-addr".into(),
                format!("127.0.0.1:{port}"),
            ],
        ),
        ("mcap every tick", vec!["--record".into(), mcap.clone()]),
        (
            "mcap every 10th",
            vec![
                "--record".into(),
                mcap.clone(),
                "--mcap-every".into(),
                "10".into(),
            ],
        ),
    ];
    let mut times = vec![Vec::new(); variants.len()];
    let mut sizes = vec![0u64; variants.len()];
    for round in 0..rounds {
        for (i, (name, extra)) in variants.iter().enumerate() {
            let _ = std::fs::remove_file(&mcap);
            let (t, size) = run(&fleet, &scratch.join("run"), &cfg, extra);
            eprintln!("round {round}: {name}: {t:.3} s");
            times[i].push(t);
            sizes[i] = size;
        }
    }
    println!(
        "{} robots, {} s simulated, lockstep, --pin {}, {rounds} rounds (sim loop wall time)",
        cfg.robots, cfg.seconds, cfg.pin
    );
    println!(
        "{:<18} {:>10} {:>9} {:>12}",
        "variant", "median s", "× off", "file MB"
    );
    let base = median(&mut times[0].clone());
    for (i, (name, _)) in variants.iter().enumerate() {
        let m = median(&mut times[i]);
        println!(
            "{name:<18} {m:>10.3} {:>9.3} {:>12.1}",
            m / base,
            sizes[i] as f64 / 1e6
        );
    }
    let _ = std::fs::remove_dir_all(&scratch);
}

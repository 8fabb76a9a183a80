//! The sim's command line, defined once: `fleet-sim` and `fleet __sim` parse it (the sim's
//! `Args` flattens [`SimArgs`]), and the manager renders it into the argv it starts the sim
//! with ([`SimArgs::to_args`]), so the flags the manager passes and the flags the sim knows
//! cannot drift apart (a test parses what is rendered).

use std::ffi::OsString;
use std::path::PathBuf;

use crate::cli::RunTarget;
use crate::scenario::Mode;

#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct SimArgs {
    #[command(flatten)]
    pub target: RunTarget,
    /// Timing mode (default: the scenario's).
    #[arg(long, value_enum)]
    pub mode: Option<Mode>,
    /// Folder for trajectories.csv and summary.json (created if missing).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Record every K-th control tick in trajectories.csv; 0 turns it off.
    #[arg(long, default_value_t = 1)]
    pub record_every: u64,
    /// Record the run as an MCAP file for Foxglove (refused if the file exists).
    #[arg(long, value_name = "FILE.mcap")]
    pub mcap: Option<PathBuf>,
    /// Record every K-th control tick in the MCAP file and the live view.
    #[arg(long, default_value_t = 1, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub mcap_every: u64,
    /// Serve the run live over the Foxglove WebSocket protocol on this address.
    #[arg(long, value_name = "HOST:PORT")]
    pub live: Option<std::net::SocketAddr>,
    /// Seconds to wait for a controller to connect and answer the first tick (more than 0, at
    /// most 86400).
    #[arg(long, default_value_t = 60.0, value_name = "SECONDS",
          value_parser = crate::ranges::timeout_flag)]
    pub startup_timeout: f64,
    /// Controller epoch whose commands are applied (1 or more; 0 means "none" on the wire).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub epoch: u32,
    /// Wait at each scripted swap of the scenario ([[events]]) until a manager brings in the
    /// new controller (`fleet run` passes this; without it the sim ignores [[events]]).
    #[arg(long)]
    pub await_swaps: bool,
}

impl SimArgs {
    /// The arguments that [`SimArgs`] parses back to `self` (floats written in their
    /// shortest round-trip form).
    pub fn to_args(&self) -> Vec<OsString> {
        let t = &self.target;
        let mut v: Vec<OsString> = vec![
            "--scenario".into(),
            t.scenario.as_os_str().into(),
            "--domain".into(),
            t.domain.as_str().into(),
        ];
        if let Some(sha256) = &t.scenario_sha256 {
            v.extend(["--scenario-sha256".into(), sha256.into()]);
        }
        if let Some(robots) = t.robots {
            v.extend(["--robots".into(), robots.to_string().into()]);
        }
        for set in &t.sets {
            v.extend(["--set".into(), set.into()]);
        }
        if let Some(mode) = self.mode {
            v.extend(["--mode".into(), mode.as_str().into()]);
        }
        if let Some(out) = &self.out {
            v.extend(["--out".into(), out.into()]);
        }
        v.extend([
            "--record-every".into(),
            self.record_every.to_string().into(),
        ]);
        if let Some(file) = &self.mcap {
            v.extend(["--mcap".into(), file.into()]);
        }
        v.extend(["--mcap-every".into(), self.mcap_every.to_string().into()]);
        if let Some(addr) = self.live {
            v.extend(["--live".into(), addr.to_string().into()]);
        }
        v.extend([
            "--startup-timeout".into(),
            self.startup_timeout.to_string().into(),
            "--epoch".into(),
            self.epoch.to_string().into(),
        ]);
        if self.await_swaps {
            v.push("--await-swaps".into());
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Debug, Parser)]
    struct Wrapper {
        #[command(flatten)]
        args: SimArgs,
    }

    fn round_trip(args: &SimArgs) {
        let argv = std::iter::once(OsString::from("fleet-sim")).chain(args.to_args());
        let back = Wrapper::try_parse_from(argv).unwrap().args;
        assert_eq!(&back, args);
    }

    #[test]
    fn what_is_rendered_parses_back_the_same() {
        let mut args = SimArgs {
            target: RunTarget {
                scenario: "/out/scenario.toml".into(),
                domain: "20261212-184812-3f2a".into(),
                robots: None,
                sets: Vec::new(),
                scenario_sha256: Some("ab".repeat(32)),
            },
            mode: None,
            out: Some("/out".into()),
            record_every: 0,
            mcap: None,
            mcap_every: 3,
            live: None,
            startup_timeout: 0.30000000000000004,
            epoch: 1,
            await_swaps: true,
        };
        round_trip(&args);
        args.target.robots = Some(40);
        args.target.sets = vec![
            "controller.parking.k1=0.8".into(),
            "timing.mode=realtime".into(),
        ];
        args.mode = Some(Mode::Realtime);
        args.mcap = Some("/out/run.mcap".into());
        args.live = Some("127.0.0.1:8765".parse().unwrap());
        args.startup_timeout = 86400.0;
        args.epoch = 7;
        args.await_swaps = false;
        round_trip(&args);
    }
}

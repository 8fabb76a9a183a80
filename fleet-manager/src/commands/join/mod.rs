//! `fleet join`: a remote group of a run, on this host. Connects to the run's bridge (Zenoh,
//! the run's secret), mirrors the fleet in a local iceoryx2 domain of its own (the fleet
//! description, then every state), and runs the group's controller there with the standard
//! launch, unchanged, under the epochs the run's manager grants; the controller's command
//! samples go back to the run.

mod serve;
mod side;

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use fleet_protocol::scenario::ControllerProgram;
use fleet_protocol::shutdown;
use fleet_remote::join::{JoinError, JoinLink, JoinSetup};
use fleet_remote::secret::{Secret, SecretFiles};

use super::{BadInput, EXIT_FAILED};
use crate::cleanup::clean_domain;
use crate::cli::JoinArgs;
use crate::join_domains::join_domain;
use serve::{serve, Place};

pub fn execute(args: &JoinArgs) -> Result<u8> {
    let (secret, program, out) = checked(args)?;
    let pid = std::process::id();
    let mut setup = JoinSetup {
        connect: args.connect.clone(),
        group: args.group.clone(),
        secret,
        zenoh_config: args.zenoh_config.clone(),
        timeout: Duration::from_secs_f64(args.timeout),
        program: program.to_string(),
        host_name: host_name(),
    };
    let link = match JoinLink::connect(&setup) {
        Ok(link) => link,
        Err(JoinError::Config(e)) => return Err(BadInput(e.to_string()).into()),
        Err(e) => {
            eprintln!("fleet: error: {e}");
            return Ok(EXIT_FAILED);
        }
    };
    let domain = join_domain(&args.group, pid);
    crate::join_domains::clean_dead_joins_of(&args.group);
    println!(
        "fleet: joined run {} as group {:?} ({} robots); its domain here: {domain}, files in {}",
        link.run_id(),
        args.group,
        link.welcome().robots.len(),
        out.display()
    );
    // What the controllers start and leave behind is this join's to stop (crate::strays).
    crate::strays::become_subreaper();
    let place = Place {
        domain: &domain,
        out: &out,
        group: &args.group,
    };
    let give_up = Duration::from_secs_f64(args.give_up);
    Ok(serve_and_rejoin(link, &mut setup, &place, program, give_up))
}

/// The join's flags checked (bad input otherwise): the run's secret, the program it runs, and
/// its folder (made).
fn checked(args: &JoinArgs) -> Result<(Secret, ControllerProgram, PathBuf)> {
    fleet_remote::zconfig::check_endpoint(&args.connect)
        .map_err(|e| BadInput(format!("--connect: {e}")))?;
    if !fleet_protocol::services::is_group_name(&args.group) {
        return Err(BadInput(format!("--group {:?} is not a group name", args.group)).into());
    }
    if let Some(file) = &args.zenoh_config {
        fleet_remote::zconfig::check_user_file(file).map_err(|e| BadInput(e.to_string()))?;
    }
    let secret = match &args.secret_file {
        Some(file) => Secret::read_file(file).map_err(|e| BadInput(e.to_string()))?,
        None => find_secret(&args.connect, Duration::from_secs_f64(args.timeout))?,
    };
    let program = match &args.controller {
        Some(text) => super::controller_arg::from_flag(text)?,
        None => ControllerProgram::Builtin,
    };
    super::controller_arg::check_runnable(&program, "--controller")?;
    let pid = std::process::id();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("join-{}-{pid}", args.group)));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    // The rules of a run's folder: the join writes its controllers' logs and scenarios here.
    crate::out_dir::check_folder(&out)?;
    Ok((secret, program, out))
}

/// Serves the run over `link`, and after a lost link joins again (for up to `give_up`) and
/// serves on; the join's exit code.
fn serve_and_rejoin(
    mut link: JoinLink,
    setup: &mut JoinSetup,
    place: &Place,
    mut program: ControllerProgram,
    give_up: Duration,
) -> u8 {
    loop {
        let result = serve(&mut link, place, &mut program);
        // serve's controllers have ended: whatever they left is stopped, and named.
        crate::strays::stop_and_tell(&[]);
        link.close();
        clean_domain(place.domain);
        match result {
            Ok(Served::Exit(code)) => return code,
            Ok(Served::Lost) => {}
            Err(e) => {
                eprintln!("fleet: error: {e:#}");
                return EXIT_FAILED;
            }
        }
        eprintln!(
            "fleet: the link to the run is lost: its controller is stopped; joining again \
             (for up to {:.0} s, --give-up)",
            give_up.as_secs_f64()
        );
        // The hello names what this join runs now (a swap may have changed it), for the
        // run's results.
        setup.program = program.to_string();
        link = match rejoin(setup, give_up) {
            Ok(link) => link,
            Err(Rejoin::Signal(signal)) => return shutdown::exit_code_for(signal),
            Err(Rejoin::Failed(why)) => {
                eprintln!("fleet: error: {why}");
                return EXIT_FAILED;
            }
        };
        println!(
            "fleet: joined run {} again as group {:?}",
            link.run_id(),
            place.group
        );
    }
}

/// How [`serve`] ended.
pub(super) enum Served {
    /// The join is done: exit with this code.
    Exit(u8),
    /// The link to the run was lost (the controller is stopped): join again.
    Lost,
}

enum Rejoin {
    Signal(i32),
    Failed(String),
}

/// Joins the run again after a lost link, trying until `give_up` has passed (Zenoh cannot
/// connect while the link is down; the bridge may still hold the group for its lease).
fn rejoin(setup: &JoinSetup, give_up: Duration) -> Result<JoinLink, Rejoin> {
    let until = std::time::Instant::now() + give_up;
    let mut last = String::new();
    loop {
        if let Some(signal) = shutdown::requested() {
            return Err(Rejoin::Signal(signal));
        }
        let left = until.saturating_duration_since(std::time::Instant::now());
        if left.is_zero() {
            return Err(Rejoin::Failed(format!(
                "the link to the run at {} did not come back within {:.0} s (--give-up): {last}",
                setup.connect,
                give_up.as_secs_f64()
            )));
        }
        let mut attempt = setup.clone();
        attempt.timeout = left.clamp(Duration::from_millis(100), Duration::from_secs(5));
        match JoinLink::connect(&attempt) {
            Ok(link) => return Ok(link),
            Err(JoinError::Refused { reason, .. }) if !reason.contains("already joined") => {
                return Err(Rejoin::Failed(format!(
                    "the run at {} refused this join again: {reason}",
                    setup.connect
                )))
            }
            Err(e) => last = e.to_string(),
        }
        std::thread::sleep(Duration::from_millis(250));
    }
}

/// The secret of the run on this host whose bridge listens on `endpoint`, waiting up to
/// `timeout` for that run to start.
fn find_secret(endpoint: &str, timeout: Duration) -> Result<Secret> {
    let dir = crate::registry::private_dir()?;
    let until = std::time::Instant::now() + timeout;
    loop {
        if let Some(secret) = SecretFiles::find(&dir, endpoint) {
            return Ok(secret);
        }
        if std::time::Instant::now() >= until || shutdown::requested().is_some() {
            return Err(BadInput(format!(
                "no run on this host listens on {endpoint} (waited {:.0} s): give the run's \
                 secret with --secret-file",
                timeout.as_secs_f64()
            ))
            .into());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_owned())
        .unwrap_or_else(|_| "?".into())
}

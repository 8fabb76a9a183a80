//! `fleet join`: a remote group of a run, on this host. Connects to the run's bridge (Zenoh,
//! the run's secret), mirrors the fleet in a local iceoryx2 domain of its own (the fleet
//! description, then every state), and runs the group's controller there with the standard
//! launch, unchanged, under the epochs the run's manager grants; the controller's command
//! samples go back to the run.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use fleet_protocol::scenario::{freeze, ControllerProgram};
use fleet_protocol::shutdown;
use fleet_remote::join::{JoinError, JoinLink, JoinSetup, LinkEvent};
use fleet_remote::messages::{Order, Report};
use fleet_remote::secret::{Secret, SecretFiles};

use super::{BadInput, EXIT_FAILED};
use crate::cleanup::clean_domain;
use crate::cli::JoinArgs;
use crate::join_domains::join_domain;
use crate::launch::{describe, ChildProcess, Program};
use crate::supervise::controller_launch::{standard_args, EpochLaunch, Takeover};

use crate::supervise::timing::{HUNG_AFTER, STOP_GRACE, STRAY_SWEEP_EVERY};

pub fn execute(args: &JoinArgs) -> Result<u8> {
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
    let mut setup = JoinSetup {
        connect: args.connect.clone(),
        group: args.group.clone(),
        secret,
        zenoh_config: args.zenoh_config.clone(),
        timeout: Duration::from_secs_f64(args.timeout),
        program: program.to_string(),
        host_name: host_name(),
    };
    let mut link = match JoinLink::connect(&setup) {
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
    let mut program = program;
    let give_up = Duration::from_secs_f64(args.give_up);
    // What the controllers start and leave behind is this join's to stop (crate::strays).
    crate::strays::become_subreaper();
    loop {
        let result = serve(&mut link, &domain, &out, &args.group, &mut program);
        // serve's controllers have ended: whatever they left is stopped, and named.
        crate::strays::stop_and_tell(&[]);
        link.close();
        clean_domain(&domain);
        match result {
            Ok(Served::Exit(code)) => return Ok(code),
            Ok(Served::Lost) => {}
            Err(e) => {
                eprintln!("fleet: error: {e:#}");
                return Ok(EXIT_FAILED);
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
        link = match rejoin(&setup, give_up) {
            Ok(link) => link,
            Err(Rejoin::Signal(signal)) => return Ok(shutdown::exit_code_for(signal)),
            Err(Rejoin::Failed(why)) => {
                eprintln!("fleet: error: {why}");
                return Ok(EXIT_FAILED);
            }
        };
        println!(
            "fleet: joined run {} again as group {:?}",
            link.run_id(),
            args.group
        );
    }
}

/// How [`serve`] ended.
enum Served {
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

/// Runs the orders until the run ends (0) or the join cannot go on (1).
fn serve(
    link: &mut JoinLink,
    domain: &str,
    out: &Path,
    group: &str,
    program: &mut ControllerProgram,
) -> Result<Served> {
    link.start(domain)?;
    let mut child: Option<(u32, ChildProcess)> = None;
    // A swap's standby, beside `child` until the old one hands over (and exits 0).
    let mut standby: Option<(u32, ChildProcess)> = None;
    // `program`: the one a swap named last (`--controller` of `fleet swap`) runs later epochs,
    // from the moment its standby took over (`standby_runs` until then).
    let mut standby_runs: Option<ControllerProgram> = None;
    let mut hang = HangWatch::default();
    // The epoch killed as hung (its exit is reported so).
    let mut hung: Option<u32> = None;
    let end_seen = |link: &JoinLink| {
        link.state
            .end_seen
            .load(std::sync::atomic::Ordering::Acquire)
    };
    let mut last_stray_sweep = Instant::now();
    loop {
        if last_stray_sweep.elapsed() >= STRAY_SWEEP_EVERY {
            last_stray_sweep = Instant::now();
            let known: Vec<u32> = child.iter().chain(&standby).map(|(_, c)| c.pid()).collect();
            crate::strays::stop_and_tell(&known);
        }
        if let Some(signal) = shutdown::requested() {
            for (_, c) in child.iter_mut().chain(standby.iter_mut()) {
                c.stop(STOP_GRACE);
            }
            return Ok(Served::Exit(shutdown::exit_code_for(signal)));
        }
        if link.state.failed.load(std::sync::atomic::Ordering::Acquire) {
            let why = link
                .state
                .failure
                .lock()
                .map(|s| s.clone())
                .unwrap_or_default();
            anyhow::bail!("{why}");
        }
        if let Some((epoch, c)) = standby.as_mut() {
            if let Some(status) = c.try_exit() {
                link.report(&Report::Exited {
                    epoch: *epoch,
                    status: describe(status),
                    log_tail: c.log_tail(8),
                    waiting: child.is_none(),
                });
                eprintln!("fleet: the standby (epoch {epoch}) {}", describe(status));
                standby = None;
                standby_runs = None;
            }
        }
        if let Some((epoch, c)) = child.as_mut() {
            let (states, commands) = relayed(link);
            if standby.is_none() && hang.hung(*epoch, states, commands) {
                eprintln!(
                    "fleet: epoch {epoch}: the controller sent no command for {:?} while \
                     states arrived: killed as hung",
                    HUNG_AFTER
                );
                c.signal(libc::SIGKILL);
                hung = Some(*epoch);
            }
            if let Some(status) = c.try_exit() {
                if status.success() && end_seen(link) {
                    println!("fleet: the run ended; the controller (epoch {epoch}) exited 0");
                    if let Some((_, sb)) = standby.as_mut() {
                        sb.wait_or_kill(STOP_GRACE);
                    }
                    return Ok(Served::Exit(0));
                }
                if status.success() && standby.is_some() {
                    // It handed over to the standby (a swap): the standby is in charge.
                    let (next, c) = standby.take().expect("checked");
                    if let Some(p) = standby_runs.take() {
                        *program = p;
                    }
                    println!("fleet: epoch {epoch} handed over to epoch {next}");
                    child = Some((next, c));
                    continue;
                }
                if let Some((_, mut sb)) = standby.take() {
                    sb.stop(STOP_GRACE); // it cannot get a handover now
                }
                let status = match hung.take() {
                    Some(e) if e == *epoch => format!(
                        "stopped answering (no command for {HUNG_AFTER:?} while states \
                         arrived): killed by its join ({})",
                        describe(status)
                    ),
                    _ => describe(status),
                };
                link.report(&Report::Exited {
                    epoch: *epoch,
                    status: status.clone(),
                    log_tail: c.log_tail(8),
                    waiting: true,
                });
                eprintln!("fleet: the controller (epoch {epoch}) {status}");
                child = None;
            }
        }
        match link.next(Duration::from_millis(50)) {
            None | Some(LinkEvent::BridgeBack) => {}
            Some(LinkEvent::Order(Order::Start {
                epoch,
                takeover,
                scenario,
                sha256,
            })) => {
                for (_, mut old) in child.take().into_iter().chain(standby.take()) {
                    old.stop(STOP_GRACE);
                }
                let c = start_controller(
                    domain, out, group, program, epoch, &scenario, &sha256, takeover,
                )?;
                println!("fleet: epoch {epoch}: controller started (pid {})", c.pid());
                child = Some((epoch, c));
            }
            Some(LinkEvent::Order(Order::Standby {
                epoch,
                scenario,
                sha256,
                program: named,
            })) => {
                if let Some((_, mut old)) = standby.take() {
                    old.stop(STOP_GRACE);
                }
                let started = standby_program(named.as_deref(), program).and_then(|p| {
                    let c = start_controller(
                        domain,
                        out,
                        group,
                        &p,
                        epoch,
                        &scenario,
                        &sha256,
                        Takeover::Handover,
                    )?;
                    Ok((p, c))
                });
                match started {
                    Ok((p, c)) => {
                        println!("fleet: epoch {epoch}: standby started (pid {})", c.pid());
                        standby_runs = Some(p);
                        standby = Some((epoch, c));
                    }
                    Err(e) => {
                        eprintln!("fleet: epoch {epoch}: the standby could not start: {e:#}");
                        link.report(&Report::Exited {
                            epoch,
                            status: format!("could not start: {e:#}"),
                            log_tail: String::new(),
                            waiting: child.is_none(),
                        });
                    }
                }
            }
            Some(LinkEvent::Order(Order::Kill { epoch })) => {
                let both = child.iter_mut().chain(standby.iter_mut());
                if let Some((e, c)) = both.into_iter().find(|(e, _)| *e == epoch) {
                    eprintln!("fleet: epoch {e}: killed on the run's order");
                    c.stop(Duration::ZERO);
                }
            }
            Some(LinkEvent::Order(Order::Stop { reason })) => {
                let ended = end_seen(link);
                for (_, c) in child.iter_mut().chain(standby.iter_mut()) {
                    if ended {
                        c.wait_or_kill(STOP_GRACE);
                    } else {
                        c.stop(STOP_GRACE);
                    }
                }
                println!("fleet: the run stopped this join: {reason}");
                return Ok(Served::Exit(if ended { 0 } else { EXIT_FAILED }));
            }
            Some(LinkEvent::BridgeGone) => {
                let ended = end_seen(link);
                for (_, c) in child.iter_mut().chain(standby.iter_mut()) {
                    if ended {
                        c.wait_or_kill(STOP_GRACE);
                    } else {
                        c.stop(STOP_GRACE);
                    }
                }
                if ended {
                    return Ok(Served::Exit(0));
                }
                // Never two controllers of one group: this one is stopped before the run's
                // manager, which sees the link go too, restarts the group under a new epoch.
                return Ok(Served::Lost);
            }
        }
    }
}

/// States and command samples relayed so far.
fn relayed(link: &JoinLink) -> (u64, u64) {
    use std::sync::atomic::Ordering::Acquire;
    (
        link.state.states_relayed.load(Acquire),
        link.state.commands_relayed.load(Acquire),
    )
}

/// Watches the controller in charge for a hang: once it has answered, no command sample for
/// [`HUNG_AFTER`] while states keep arriving. The join decides, not the run's manager: over a
/// slow link the sim's watchdog cannot tell a hung controller from a late one.
#[derive(Default)]
struct HangWatch {
    epoch: u32,
    commands: u64,
    /// States relayed when the last command came (or the epoch was first seen).
    states: u64,
    since: Option<std::time::Instant>,
    /// The controller has sent a command since it started.
    answered: bool,
}

impl HangWatch {
    fn hung(&mut self, epoch: u32, states: u64, commands: u64) -> bool {
        if epoch != self.epoch {
            *self = Self {
                epoch,
                commands,
                states,
                since: Some(std::time::Instant::now()),
                answered: false,
            };
            return false;
        }
        if commands != self.commands {
            self.commands = commands;
            self.states = states;
            self.since = Some(std::time::Instant::now());
            self.answered = true;
            return false;
        }
        let quiet = self.since.is_some_and(|t| t.elapsed() > HUNG_AFTER);
        // Two states at least: one may be the one it is still answering.
        if self.answered && quiet && states >= self.states + 2 {
            self.since = None; // once per epoch
            self.answered = false;
            return true;
        }
        false
    }
}

/// The program of a swap's standby: the one the swap names (`"builtin"` or its words as
/// JSON, resolved against this host's cwd and PATH), else the join's own.
fn standby_program(named: Option<&str>, own: &ControllerProgram) -> Result<ControllerProgram> {
    let Some(text) = named else {
        return Ok(own.clone());
    };
    let here = std::env::current_dir().context("no current folder")?;
    let program = ControllerProgram::from_json(text)
        .map_err(|e| anyhow::anyhow!("the swap's program: {e}"))?
        .resolved_in(&here);
    super::controller_arg::check_runnable(&program, "the swap's --controller")?;
    Ok(program)
}

/// Writes the epoch's frozen scenario here (its fingerprint checked) and starts the
/// controller with the standard arguments in the join's domain.
#[allow(clippy::too_many_arguments)]
fn start_controller(
    domain: &str,
    out: &Path,
    group: &str,
    program: &ControllerProgram,
    epoch: u32,
    scenario: &str,
    sha256: &str,
    takeover: Takeover,
) -> Result<ChildProcess> {
    let path = out.join(format!("scenario-e{epoch}.toml"));
    let written = freeze::write(&path, scenario)
        .with_context(|| format!("cannot write {}", path.display()))?;
    if written != sha256 {
        anyhow::bail!("the scenario of epoch {epoch} arrived altered (its SHA-256 differs)");
    }
    let launch = EpochLaunch {
        group: 0,
        path,
        sha256: written,
        program: program.clone(),
    };
    let (args, env) = standard_args(domain, epoch, group, &launch, takeover);
    let log = out.join(format!("controller-e{epoch}.log"));
    let bin = Program::controller(program)?;
    ChildProcess::spawn("fleet-controller", &bin, &args, &env, &log, None)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_controller_that_answered_then_went_quiet_while_states_came_is_hung() {
        let mut w = HangWatch::default();
        assert!(!w.hung(2, 10, 0), "a new epoch starts the watch");
        std::thread::sleep(HUNG_AFTER + Duration::from_millis(50));
        assert!(!w.hung(2, 50, 0), "it never answered: still starting up");
        assert!(!w.hung(2, 51, 1), "it answered");
        assert!(!w.hung(2, 60, 1), "quiet, but not for long yet");
        std::thread::sleep(HUNG_AFTER + Duration::from_millis(50));
        assert!(w.hung(2, 70, 1), "quiet for a second while states came");
        assert!(!w.hung(2, 90, 1), "reported once");
        assert!(!w.hung(3, 90, 1), "the next epoch is watched anew");
    }

    #[test]
    fn a_quiet_controller_is_not_hung_when_no_state_comes() {
        let mut w = HangWatch::default();
        w.hung(2, 10, 0);
        w.hung(2, 11, 1);
        std::thread::sleep(HUNG_AFTER + Duration::from_millis(50));
        assert!(
            !w.hung(2, 12, 1),
            "one state more may be the one it answers"
        );
    }
}

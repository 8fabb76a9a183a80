//! The join's side of a remote group's supervision: it runs the controllers the run's
//! manager orders (the one in charge, a swap's standby beside it), reports their exits, and
//! kills one that hangs by the join's hung rule ([`HangWatch`]). The epochs, restarts and
//! swaps are the manager's decisions; the join's are only what needs to be seen on this host.

use std::path::Path;
use std::process::ExitStatus;
use std::sync::atomic::Ordering::Acquire;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use fleet_protocol::scenario::{freeze, ControllerProgram};
use fleet_protocol::shutdown;
use fleet_remote::join::{JoinLink, LinkEvent};
use fleet_remote::messages::{Order, Report};

use super::side::{ActiveExit, JoinSide};
use super::Served;
use crate::commands::EXIT_FAILED;
use crate::launch::{describe, ChildProcess, Program};
use crate::supervise::controller_launch::{standard_args, EpochLaunch, Takeover};
use crate::supervise::timing::{HUNG_AFTER, STOP_GRACE, STRAY_SWEEP_EVERY};

/// Where the join runs its controllers, and what it runs.
pub(super) struct Place<'a> {
    pub domain: &'a str,
    pub out: &'a Path,
    pub group: &'a str,
}

/// The join's controllers while it serves one link.
struct Serving<'a> {
    place: &'a Place<'a>,
    link: &'a mut JoinLink,
    /// The program later epochs run: a swap's (`fleet swap --controller`) from the moment
    /// its standby took over (`standby_runs` until then).
    program: &'a mut ControllerProgram,
    /// The controller in charge (its epoch: `side.active`).
    child: Option<ChildProcess>,
    /// A swap's standby, beside `child` until the old one hands over and exits 0 (its epoch:
    /// `side.standby`).
    standby: Option<ChildProcess>,
    standby_runs: Option<ControllerProgram>,
    /// What the exits mean, and the hung rule (side.rs).
    side: JoinSide,
    last_stray_sweep: Instant,
}

/// Runs the orders until the run ends (0) or the join cannot go on (1), or the link is lost.
pub(super) fn serve(
    link: &mut JoinLink,
    place: &Place,
    program: &mut ControllerProgram,
) -> Result<Served> {
    link.start(place.domain)?;
    let mut s = Serving {
        place,
        link,
        program,
        child: None,
        standby: None,
        standby_runs: None,
        side: JoinSide::default(),
        last_stray_sweep: Instant::now(),
    };
    loop {
        s.sweep_strays();
        if let Some(signal) = shutdown::requested() {
            s.stop_all(false);
            return Ok(Served::Exit(shutdown::exit_code_for(signal)));
        }
        if s.link.state.failed.load(Acquire) {
            let failure = s.link.state.failure.lock();
            anyhow::bail!("{}", failure.map(|f| f.clone()).unwrap_or_default());
        }
        s.watch_standby();
        if let Some(served) = s.watch_child() {
            return Ok(served);
        }
        let event = s.link.next(Duration::from_millis(50));
        if let Some(served) = s.take(event)? {
            return Ok(served);
        }
    }
}

impl Serving<'_> {
    fn sweep_strays(&mut self) {
        if self.last_stray_sweep.elapsed() >= STRAY_SWEEP_EVERY {
            self.last_stray_sweep = Instant::now();
            let both = self.child.iter().chain(&self.standby);
            let known: Vec<u32> = both.map(ChildProcess::pid).collect();
            crate::strays::stop_and_tell(&known);
        }
    }

    fn end_seen(&self) -> bool {
        self.link.state.end_seen.load(Acquire)
    }

    /// Stops both controllers: waited for (they exit at the end of the run) if `ended`.
    fn stop_all(&mut self, ended: bool) {
        for c in self.child.iter_mut().chain(self.standby.iter_mut()) {
            if ended {
                c.wait_or_kill(STOP_GRACE);
            } else {
                c.stop(STOP_GRACE);
            }
        }
    }

    /// A standby that exited is reported (the manager drops it).
    fn watch_standby(&mut self) {
        let Some(status) = self.standby.as_mut().and_then(ChildProcess::try_exit) else {
            return;
        };
        let c = self.standby.take().expect("checked");
        let Some((epoch, waiting)) = self.side.standby_exited() else {
            return;
        };
        self.link.report(&Report::Exited {
            epoch,
            status: describe(status),
            log_tail: c.log_tail(8),
            waiting,
        });
        eprintln!("fleet: the standby (epoch {epoch}) {}", describe(status));
        self.standby_runs = None;
    }

    /// The controller in charge: killed if hung; its exit is the end of the run, a handover
    /// to the standby, or a failure reported to the manager.
    fn watch_child(&mut self) -> Option<Served> {
        let (states, commands) = relayed(self.link);
        let c = self.child.as_mut()?;
        if let Some(epoch) = self.side.hung(Instant::now(), states, commands) {
            eprintln!(
                "fleet: epoch {epoch}: the controller sent no command for {HUNG_AFTER:?} while \
                 states arrived: killed as hung"
            );
            c.signal(libc::SIGKILL);
        }
        let status = c.try_exit()?;
        match self.side.active_exited(status.success(), self.end_seen())? {
            ActiveExit::RunOver => {
                let epoch = self.side.active.unwrap_or_default();
                println!("fleet: the run ended; the controller (epoch {epoch}) exited 0");
                if let Some(sb) = self.standby.as_mut() {
                    sb.wait_or_kill(STOP_GRACE);
                }
                return Some(Served::Exit(0));
            }
            ActiveExit::HandedOver { from, to } => {
                // A swap: the standby is in charge, and its program runs later epochs.
                self.child = self.standby.take();
                if let Some(p) = self.standby_runs.take() {
                    *self.program = p;
                }
                println!("fleet: epoch {from} handed over to epoch {to}");
            }
            ActiveExit::Failed {
                epoch,
                hung,
                stop_standby,
            } => self.failed(epoch, status, hung, stop_standby),
        }
        None
    }

    /// The controller in charge (`epoch`) failed: reported, the join waits for an epoch.
    fn failed(&mut self, epoch: u32, status: ExitStatus, hung: bool, stop_standby: bool) {
        if let (true, Some(mut sb)) = (stop_standby, self.standby.take()) {
            sb.stop(STOP_GRACE); // it cannot get a handover now
        }
        let status = match hung {
            true => format!(
                "stopped answering (no command for {HUNG_AFTER:?} while states arrived): \
                 killed by its join ({})",
                describe(status)
            ),
            false => describe(status),
        };
        let c = self.child.take().expect("the controller that exited");
        self.link.report(&Report::Exited {
            epoch,
            status: status.clone(),
            log_tail: c.log_tail(8),
            waiting: true,
        });
        eprintln!("fleet: the controller (epoch {epoch}) {status}");
    }

    /// What came over the link: an order of the run's manager, or the bridge gone.
    fn take(&mut self, event: Option<LinkEvent>) -> Result<Option<Served>> {
        match event {
            None | Some(LinkEvent::BridgeBack) => {}
            Some(LinkEvent::Order(Order::Start {
                epoch,
                takeover,
                scenario,
                sha256,
            })) => {
                for mut old in self.child.take().into_iter().chain(self.standby.take()) {
                    old.stop(STOP_GRACE);
                }
                self.standby_runs = None;
                let program = self.program.clone();
                let c = self.start(&program, epoch, &scenario, &sha256, takeover)?;
                println!("fleet: epoch {epoch}: controller started (pid {})", c.pid());
                self.child = Some(c);
                self.side.started(epoch);
            }
            Some(LinkEvent::Order(Order::Standby {
                epoch,
                scenario,
                sha256,
                program,
            })) => self.start_standby(epoch, &scenario, &sha256, program.as_deref()),
            Some(LinkEvent::Order(Order::Kill { epoch })) => {
                let active = self
                    .child
                    .as_mut()
                    .filter(|_| self.side.active == Some(epoch));
                let standby = self
                    .standby
                    .as_mut()
                    .filter(|_| self.side.standby == Some(epoch));
                if let Some(c) = active.or(standby) {
                    eprintln!("fleet: epoch {epoch}: killed on the run's order");
                    c.stop(Duration::ZERO);
                }
            }
            Some(LinkEvent::Order(Order::Stop { reason })) => {
                let ended = self.end_seen();
                self.stop_all(ended);
                println!("fleet: the run stopped this join: {reason}");
                return Ok(Some(Served::Exit(if ended { 0 } else { EXIT_FAILED })));
            }
            Some(LinkEvent::BridgeGone) => {
                let ended = self.end_seen();
                self.stop_all(ended);
                // Never two controllers of one group: this one is stopped before the run's
                // manager, which sees the link go too, restarts the group under a new epoch.
                return Ok(Some(if ended { Served::Exit(0) } else { Served::Lost }));
            }
        }
        Ok(None)
    }

    /// A swap's standby under `epoch`, beside the controller in charge; one that cannot
    /// start is reported as exited.
    fn start_standby(&mut self, epoch: u32, scenario: &str, sha256: &str, named: Option<&str>) {
        if let Some(mut old) = self.standby.take() {
            old.stop(STOP_GRACE);
        }
        self.side.standby = None;
        let started = standby_program(named, self.program).and_then(|p| {
            let c = self.start(&p, epoch, scenario, sha256, Takeover::Handover)?;
            Ok((p, c))
        });
        match started {
            Ok((p, c)) => {
                println!("fleet: epoch {epoch}: standby started (pid {})", c.pid());
                self.standby_runs = Some(p);
                self.standby = Some(c);
                self.side.standby = Some(epoch);
            }
            Err(e) => {
                eprintln!("fleet: epoch {epoch}: the standby could not start: {e:#}");
                self.link.report(&Report::Exited {
                    epoch,
                    status: format!("could not start: {e:#}"),
                    log_tail: String::new(),
                    waiting: self.side.active.is_none(),
                });
            }
        }
    }

    /// Writes the epoch's frozen scenario here (its fingerprint checked) and starts the
    /// controller with the standard arguments in the join's domain.
    fn start(
        &self,
        program: &ControllerProgram,
        epoch: u32,
        scenario: &str,
        sha256: &str,
        takeover: Takeover,
    ) -> Result<ChildProcess> {
        let Place { domain, out, group } = *self.place;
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
}

/// States and command samples relayed so far.
fn relayed(link: &JoinLink) -> (u64, u64) {
    (
        link.state.states_relayed.load(Acquire),
        link.state.commands_relayed.load(Acquire),
    )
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
    crate::commands::controller_arg::check_runnable(&program, "the swap's --controller")?;
    Ok(program)
}

//! Starting and stopping the run's child processes.

use std::ffi::OsString;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use fleet_protocol::scenario::ControllerProgram;

use crate::child_log::{self, LogCopy};
use crate::registry::ChildRecord;
use crate::strays;

/// A program to start: an executable, the name it is shown under (`argv[0]`), and the
/// arguments that come before the run's own.
#[derive(Debug, Clone)]
pub struct Program {
    pub path: PathBuf,
    pub arg0: OsString,
    pub leading: Vec<OsString>,
}

impl Program {
    /// The sim: this executable's hidden `__sim` subcommand (see [`crate::embedded`]).
    pub fn sim() -> Result<Self> {
        Self::embedded(crate::embedded::SIM)
    }

    /// The built-in controller: this executable's hidden `__controller` subcommand.
    pub fn builtin_controller() -> Result<Self> {
        Self::embedded(crate::embedded::CONTROLLER)
    }

    /// The program of a controller epoch: the built-in one, or a command's first word (a
    /// path, or a bare name that the exec looks up in `PATH`) with its other words before the
    /// standard arguments.
    pub fn controller(program: &ControllerProgram) -> Result<Self> {
        match program.words() {
            None => Self::builtin_controller(),
            Some(words) => Ok(Self {
                path: PathBuf::from(&words[0]),
                arg0: OsString::from(&words[0]),
                leading: words[1..].iter().map(OsString::from).collect(),
            }),
        }
    }

    /// Through `/proc/self/exe`, which the forked child resolves to the very file the manager
    /// runs from, even if it was rebuilt or deleted since: every process of a run is one build.
    fn embedded(subcommand: &str) -> Result<Self> {
        let exe = std::env::current_exe().context("cannot find the running fleet executable")?;
        Ok(Self {
            path: PathBuf::from("/proc/self/exe"),
            arg0: exe.into_os_string(),
            leading: vec![subcommand.into()],
        })
    }
}

/// A child process of the run, killed if it is still running when this is dropped.
pub struct ChildProcess {
    /// The role, as the registry records it (`fleet-sim`, `fleet-controller`).
    pub name: &'static str,
    /// How messages name it: the role, or the program it runs (`the controller `python3
    /// park.py` (epoch 2)`).
    pub label: String,
    child: Child,
    pub log: PathBuf,
    log_copy: LogCopy,
    exit: Option<ExitStatus>,
}

impl ChildProcess {
    /// Starts `program` (its leading arguments, then `args`; `env` added to the manager's
    /// environment), its output going to `log` (through a pipe, bounded: see
    /// [`crate::child_log`]). The child leads its own process group (a Ctrl-C at the terminal
    /// reaches only the manager, which stops the children in order; the child is stopped with
    /// everything it started, see [`crate::strays`]) and gets SIGTERM from the kernel if the
    /// manager dies.
    /// With `cpu`, the process is pinned to that core.
    pub fn spawn(
        name: &'static str,
        program: &Program,
        args: &[OsString],
        env: &[(&str, OsString)],
        log: &Path,
        cpu: Option<usize>,
    ) -> Result<Self> {
        let file = fleet_protocol::results_file::create_result_file(log)
            .with_context(|| format!("cannot create {}", log.display()))?;
        let (from_child, out) =
            child_log::pipe().context("cannot make a pipe for a child's log")?;
        let err = out.try_clone()?;
        let mut cmd = Command::new(&program.path);
        cmd.arg0(&program.arg0)
            .args(&program.leading)
            .args(args)
            .envs(env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .process_group(0);
        // SAFETY: prctl and sched_setaffinity are async-signal-safe system calls; nothing else
        // runs between fork and exec.
        unsafe {
            cmd.pre_exec(move || {
                fleet_protocol::shutdown::die_with_parent()?;
                if let Some(cpu) = cpu {
                    let mut set: libc::cpu_set_t = std::mem::zeroed();
                    libc::CPU_SET(cpu, &mut set);
                    if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0
                    {
                        return Err(std::io::Error::last_os_error());
                    }
                }
                Ok(())
            });
        }
        let child = cmd
            .spawn()
            .with_context(|| format!("cannot start {}", Path::new(&program.arg0).display()))?;
        // The child's ends of the pipe go with the command: the copy ends when the child (and
        // whatever it started) has closed them.
        drop(cmd);
        let log_copy = LogCopy::start(from_child, file, log, child_log::LOG_LIMIT_BYTES)?;
        Ok(Self {
            name,
            label: name.to_owned(),
            child,
            log: log.to_owned(),
            log_copy,
            exit: None,
        })
    }

    /// The same process, named `label` in messages.
    pub fn labelled(mut self, label: String) -> Self {
        self.label = label;
        self
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    pub fn record(&self) -> ChildRecord {
        ChildRecord::of(self.name, self.pid())
    }

    /// The exit status, if the process has ended. When it has, what is left in its process
    /// group is killed first, while the ended process is not yet reaped (its group's id can
    /// then not have been reused).
    pub fn try_exit(&mut self) -> Option<ExitStatus> {
        if self.exit.is_some() {
            return self.exit;
        }
        match self.ended_unreaped() {
            Some(false) => {}
            Some(true) => {
                strays::stop_group_leftovers(self.pid(), &self.label);
                self.exit = self.child.try_wait().ok().flatten();
            }
            // Reaped by no one we know of (it cannot be waited for): ended, status unknown.
            None => {
                self.exit = Some(
                    self.child
                        .try_wait()
                        .ok()
                        .flatten()
                        .unwrap_or_else(|| ExitStatus::from_raw(1 << 8)),
                )
            }
        }
        self.exit
    }

    /// Whether the process has ended, leaving it unreaped (`waitid` with `WNOWAIT`); `None` if
    /// it cannot be waited for at all.
    fn ended_unreaped(&self) -> Option<bool> {
        // SAFETY: waitid fills the zeroed siginfo we pass; WNOWAIT leaves the child as it is.
        unsafe {
            let mut info: libc::siginfo_t = std::mem::zeroed();
            let flags = libc::WEXITED | libc::WNOHANG | libc::WNOWAIT;
            match libc::waitid(libc::P_PID, self.pid(), &mut info, flags) {
                0 => Some(info.si_pid() != 0),
                _ => None,
            }
        }
    }

    /// Sends `signal` to the process and everything in its process group (and to the
    /// process itself if it moved to another group).
    pub fn signal(&mut self, signal: i32) {
        if self.try_exit().is_none() {
            let pid = self.pid() as i32;
            // SAFETY: kill and getpgid take plain integers; the group is led by our unreaped
            // child, and the pid is that child's.
            unsafe {
                libc::kill(-pid, signal);
                if libc::getpgid(pid) != pid {
                    libc::kill(pid, signal);
                }
            }
        }
    }

    /// Waits up to `grace` for the process to end, then kills it.
    pub fn wait_or_kill(&mut self, grace: Duration) -> ExitStatus {
        let deadline = Instant::now() + grace;
        while Instant::now() < deadline {
            if let Some(status) = self.try_exit() {
                return status;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        self.kill_and_reap()
    }

    /// Kills the process and its group, and waits until it has ended.
    fn kill_and_reap(&mut self) -> ExitStatus {
        self.signal(libc::SIGKILL);
        loop {
            if let Some(status) = self.try_exit() {
                return status;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Asks the process and its group to stop (SIGTERM), then kills them after `grace`.
    pub fn stop(&mut self, grace: Duration) -> ExitStatus {
        self.signal(libc::SIGTERM);
        self.wait_or_kill(grace)
    }

    /// The last `lines` lines of the process's log (bounded, see [`child_log::tail`]); once
    /// it has ended, after its last output reached the file (waiting a moment at most).
    pub fn log_tail(&self, lines: usize) -> String {
        if self.exit.is_some() {
            self.log_copy.drained(LOG_DRAIN_WAIT);
        }
        child_log::tail(&self.log, lines)
    }
}

/// How long a tail of an ended process's log waits for its last output to be copied (a
/// process it left behind may hold the pipe open).
const LOG_DRAIN_WAIT: Duration = Duration::from_millis(500);

impl Drop for ChildProcess {
    /// Kills the process if it still runs, and lets its last output reach the log.
    fn drop(&mut self) {
        if self.try_exit().is_none() {
            self.kill_and_reap();
        }
        self.log_copy.drained(LOG_DRAIN_WAIT);
    }
}

/// "exited with code 3" or "was killed by signal 9 (SIGKILL)".
pub fn describe(status: ExitStatus) -> String {
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exited with code {code}"),
        (None, Some(sig)) => format!("was killed by signal {sig} ({})", signal_name(sig)),
        _ => "ended".to_owned(),
    }
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        _ => "signal",
    }
}

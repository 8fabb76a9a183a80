//! Starting and stopping the run's child processes.

use std::ffi::OsString;
use std::fs::File;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use fleet_protocol::scenario::ControllerProgram;

use crate::registry::ChildRecord;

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
    exit: Option<ExitStatus>,
}

impl ChildProcess {
    /// Starts `program` (its leading arguments, then `args`; `env` added to the manager's
    /// environment), its output going to `log`. The child gets its own process
    /// group (a Ctrl-C at the terminal reaches only the manager, which stops the children in
    /// order) and SIGTERM from the kernel if the manager dies.
    /// With `cpu`, the process is pinned to that core.
    pub fn spawn(
        name: &'static str,
        program: &Program,
        args: &[OsString],
        env: &[(&str, OsString)],
        log: &Path,
        cpu: Option<usize>,
    ) -> Result<Self> {
        let out = File::create(log).with_context(|| format!("cannot create {}", log.display()))?;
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
        Ok(Self {
            name,
            label: name.to_owned(),
            child,
            log: log.to_owned(),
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

    /// The exit status, if the process has ended.
    pub fn try_exit(&mut self) -> Option<ExitStatus> {
        if self.exit.is_none() {
            self.exit = self.child.try_wait().ok().flatten();
        }
        self.exit
    }

    pub fn signal(&mut self, signal: i32) {
        if self.try_exit().is_none() {
            // SAFETY: kill takes plain integers; the pid is our unreaped child.
            unsafe { libc::kill(self.pid() as i32, signal) };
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
        self.signal(libc::SIGKILL);
        let status = self
            .child
            .wait()
            .unwrap_or_else(|_| ExitStatus::from_raw(9));
        self.exit = Some(status);
        status
    }

    /// Asks the process to stop (SIGTERM), then kills it after `grace`.
    pub fn stop(&mut self, grace: Duration) -> ExitStatus {
        self.signal(libc::SIGTERM);
        self.wait_or_kill(grace)
    }

    /// The last `lines` lines of the process's log.
    pub fn log_tail(&self, lines: usize) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let all: Vec<&str> = text.lines().collect();
        all[all.len().saturating_sub(lines)..].join("\n")
    }
}

impl Drop for ChildProcess {
    fn drop(&mut self) {
        if self.try_exit().is_none() {
            self.signal(libc::SIGKILL);
            let _ = self.child.wait();
        }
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

//! Runs a study's `fleet run`s as child processes, `jobs` at a time, with a progress line over
//! the runs (finished, failed, running, ETA). Ctrl-C (or SIGTERM) stops starting runs and
//! passes the signal on to the runs alive, which stop and clean up as `fleet run` does; every
//! run that had finished stays whole.

use std::ffi::OsString;
use std::io::{IsTerminal, Write};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use fleet_protocol::shutdown;

/// One child to run: its name (for the progress line), its arguments and its log file.
pub struct Job {
    pub name: String,
    pub args: Vec<OsString>,
    pub log: PathBuf,
    /// Its results folder, whose summary says whether it finished.
    pub dir: PathBuf,
}

/// How the jobs went.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Tally {
    pub finished: usize,
    pub failed: usize,
    /// Not started (the sweep was interrupted).
    pub not_started: usize,
}

const POLL: Duration = Duration::from_millis(5);
const BAR_WIDTH: usize = 20;

/// Runs every job with `program`, at most `jobs` at once; `skipped` runs were done before and
/// count in the progress line as done.
pub fn run_all(program: &Path, list: Vec<Job>, jobs: usize, skipped: usize) -> Result<Tally> {
    let total = list.len() + skipped;
    let mut line = Line::new(total, skipped, jobs);
    let mut waiting = list.into_iter();
    let mut alive: Vec<(Job, Child, Instant)> = Vec::new();
    let mut tally = Tally::default();
    let mut forwarded = false;
    loop {
        let stopping = shutdown::requested();
        while stopping.is_none() && alive.len() < jobs {
            let Some(job) = waiting.next() else { break };
            let child = start(program, &job)?;
            alive.push((job, child, Instant::now()));
        }
        if let (Some(signal), false) = (stopping, forwarded) {
            // A Ctrl-C at a terminal reached the runs already; a signal sent to the sweep alone
            // is passed on, so that they stop as they would.
            for (_, child, _) in &alive {
                // SAFETY: kill takes a pid of our own child and a signal number.
                unsafe { libc::kill(child.id() as libc::pid_t, signal) };
            }
            forwarded = true;
        }
        if alive.is_empty() {
            break;
        }
        let mut i = 0;
        while i < alive.len() {
            if let Some(_status) = alive[i].1.try_wait()? {
                let (job, _, started) = alive.swap_remove(i);
                let ok = super::run_folder::read(&job.dir).summary().is_some();
                if ok {
                    tally.finished += 1;
                } else {
                    tally.failed += 1;
                }
                line.ended(&job.name, ok, started.elapsed(), alive.len());
            } else {
                i += 1;
            }
        }
        line.draw(alive.len());
        std::thread::sleep(POLL);
    }
    tally.not_started = waiting.count();
    line.finish();
    Ok(tally)
}

fn start(program: &Path, job: &Job) -> Result<Child> {
    let log = fleet_protocol::results_file::create_result_file(&job.log)
        .with_context(|| format!("cannot create {}", job.log.display()))?;
    let mut command = Command::new(program);
    command
        .args(&job.args)
        .stdin(Stdio::null())
        .stdout(log.try_clone()?)
        .stderr(log);
    // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        command.pre_exec(shutdown::die_with_parent);
    }
    command
        .spawn()
        .with_context(|| format!("cannot start {}", program.display()))
}

/// The progress line: rewritten in place on a terminal, a line per run that ends otherwise.
struct Line {
    terminal: bool,
    total: usize,
    done: usize,
    failed: usize,
    jobs: usize,
    /// Seconds of the runs run here, for the ETA.
    run_seconds: f64,
    ran: usize,
}

impl Line {
    fn new(total: usize, skipped: usize, jobs: usize) -> Self {
        if skipped > 0 {
            eprintln!(
                "fleet sweep: {skipped} of {total} runs done already (same scenario): skipped"
            );
        }
        Self {
            terminal: std::io::stderr().is_terminal(),
            total,
            done: skipped,
            failed: 0,
            jobs,
            run_seconds: 0.0,
            ran: 0,
        }
    }

    fn ended(&mut self, name: &str, ok: bool, took: Duration, running: usize) {
        self.done += 1;
        self.ran += 1;
        self.run_seconds += took.as_secs_f64();
        if !ok {
            self.failed += 1;
        }
        if !self.terminal {
            let word = if ok { "finished" } else { "FAILED" };
            eprintln!(
                "fleet sweep: {} {name} {word} in {:.1} s",
                self.text(running),
                took.as_secs_f64()
            );
        } else if !ok {
            let _ = write!(std::io::stderr(), "\r\x1b[2K");
            eprintln!("fleet sweep: {name} FAILED (its log: logs/{name}.log)");
        }
    }

    fn text(&self, running: usize) -> String {
        let fraction = self.done as f64 / self.total.max(1) as f64;
        let filled = (fraction * BAR_WIDTH as f64).round() as usize;
        let left = self.total - self.done - running;
        let eta = if self.ran > 0 {
            let per_run = self.run_seconds / self.ran as f64;
            let parallel = self.jobs.min(left + running).max(1) as f64;
            format!("ETA {:.0} s", per_run * (left + running) as f64 / parallel)
        } else {
            "ETA …".to_owned()
        };
        format!(
            "[{}{}] {}/{} runs  failed {}  running {}  {eta}",
            "#".repeat(filled),
            "-".repeat(BAR_WIDTH - filled),
            self.done,
            self.total,
            self.failed,
            running
        )
    }

    fn draw(&self, running: usize) {
        if self.terminal {
            let mut err = std::io::stderr();
            let _ = write!(err, "\r\x1b[2K{}", self.text(running));
            let _ = err.flush();
        }
    }

    fn finish(&self) {
        if self.terminal {
            eprintln!();
        }
    }
}

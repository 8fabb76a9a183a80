//! A small harness for the end-to-end tests: the real binaries, each run bounded by a
//! watchdog, and checks that a run left nothing behind.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use std::os::unix::process::CommandExt;

/// Where cargo put the binaries of this build (beside the test executable's `deps/`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe.parent().expect("deps dir");
    let dir = if dir.ends_with("deps") {
        dir.parent().unwrap()
    } else {
        dir
    };
    dir.to_path_buf()
}

pub fn bin(name: &str) -> PathBuf {
    let path = bin_dir().join(name);
    assert!(
        path.is_file(),
        "{} is not built (run the tests through cargo)",
        path.display()
    );
    path
}

/// The repository root (for the shipped configs).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

pub fn config(name: &str) -> PathBuf {
    repo_root().join("configs").join(name)
}

/// A fresh scratch folder for one test. The folders of earlier test processes that have ended
/// are removed first (once per process), so repeated runs do not fill /tmp; a failed test's
/// folder stays until the next run, to be looked at.
pub fn scratch(test: &str) -> PathBuf {
    static N: AtomicU32 = AtomicU32::new(0);
    static SWEPT: std::sync::Once = std::sync::Once::new();
    SWEPT.call_once(remove_scratch_of_ended_runs);
    let dir = std::env::temp_dir().join(format!(
        "fleet-test-{test}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// Removes `fleet-test-…-PID-N` folders whose test process PID is gone.
fn remove_scratch_of_ended_runs() {
    let Ok(entries) = fs::read_dir(std::env::temp_dir()) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !name.starts_with("fleet-test-") {
            continue;
        }
        let mut fields = name.rsplit('-');
        let (Some(_n), Some(pid)) = (fields.next(), fields.next()) else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            // A mount left by a failed full-disk test is not removed (remove_dir_all stops).
            let _ = fs::remove_dir_all(entry.path());
        }
    }
}

/// Writes a scenario file into `dir`.
pub fn write_scenario(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    fs::write(&path, text).unwrap();
    path
}

/// A `fleet` command with the repository as working directory.
pub fn fleet() -> Command {
    let mut cmd = Command::new(bin("fleet"));
    cmd.current_dir(repo_root()).stdin(Stdio::null());
    cmd
}

/// Runs a command to completion, killing it (and its process group) if it outlives `limit`.
pub fn run_with_watchdog(mut cmd: Command, limit: Duration) -> Output {
    cmd.stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    let child = cmd.spawn().expect("spawn");
    wait_with_watchdog(child, limit)
}

pub fn wait_with_watchdog(mut child: Child, limit: Duration) -> Output {
    let deadline = Instant::now() + limit;
    loop {
        if child.try_wait().expect("try_wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if Instant::now() > deadline {
            // SAFETY: kill takes plain integers.
            unsafe { libc::kill(-(child.id() as i32), libc::SIGKILL) };
            let out = child.wait_with_output().expect("output");
            panic!(
                "watchdog: command ran longer than {limit:?}\nstdout:\n{}\nstderr:\n{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs a `fleet run …` command under the watchdog to its end: it must exit 0 and leave nothing
/// of its run behind. Returns its stdout (`name` labels a failure).
pub fn run_to_success(cmd: Command, name: &str, limit: Duration) -> String {
    let output = run_with_watchdog(cmd, limit);
    let stdout = text(&output.stdout);
    assert_eq!(
        code(output.status),
        0,
        "{name}: stdout:\n{stdout}\nstderr:\n{}",
        text(&output.stderr)
    );
    assert_nothing_left(&run_id(&stdout));
    stdout
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The run id `fleet run` printed ("fleet: run ID: …").
pub fn run_id(stdout: &str) -> String {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("fleet: run "))
        .and_then(|rest| rest.split(':').next())
        .unwrap_or_else(|| panic!("no run id in output:\n{stdout}"))
        .to_owned()
}

/// Files of `domain` still in /dev/shm or iceoryx2's folders.
pub fn leftover_files(domain: &str) -> Vec<String> {
    fleet_protocol::domain::DomainFiles::of(domain)
        .existing()
        .iter()
        .map(|p| p.display().to_string())
        .collect()
}

/// The live processes (not zombies) whose arguments (`/proc/PID/cmdline`'s words) satisfy
/// `wanted`.
fn live_processes(wanted: impl Fn(&[&[u8]]) -> bool) -> Vec<u32> {
    let mut pids = Vec::new();
    for e in fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmdline) = fs::read(format!("/proc/{pid}/cmdline")) else {
            continue;
        };
        let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
        let zombie = fs::read_to_string(format!("/proc/{pid}/stat"))
            .map(|s| {
                s.rsplit(')')
                    .next()
                    .unwrap_or("")
                    .trim_start()
                    .starts_with('Z')
            })
            .unwrap_or(true);
        if !zombie && wanted(&args) {
            pids.push(pid);
        }
    }
    pids
}

/// Processes whose command line names `domain` (children of a run).
pub fn processes_of(domain: &str) -> Vec<u32> {
    live_processes(|args| {
        args.windows(2)
            .any(|w| w[0] == b"--domain" && w[1] == domain.as_bytes())
    })
}

/// Live processes one of whose arguments is `arg` (e.g. a `sleep`'s unusual duration, to find
/// what a test's controller started).
pub fn processes_with_arg(arg: &str) -> Vec<u32> {
    live_processes(|args| args.contains(&arg.as_bytes()))
}

/// Asserts that a run left no process and no file behind.
pub fn assert_nothing_left(domain: &str) {
    let files = leftover_files(domain);
    assert!(files.is_empty(), "run {domain} left files: {files:#?}");
    let procs = processes_of(domain);
    assert!(procs.is_empty(), "run {domain} left processes: {procs:?}");
}

pub fn read_json(path: &Path) -> serde_json::Value {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// Exit code, or 128 + signal.
pub fn code(status: ExitStatus) -> i32 {
    use std::os::unix::process::ExitStatusExt;
    status
        .code()
        .unwrap_or_else(|| 128 + status.signal().unwrap_or(0))
}

/// Waits until `path` exists or `limit` passes.
pub fn wait_for_file(path: &Path, limit: Duration) -> bool {
    let deadline = Instant::now() + limit;
    while Instant::now() < deadline {
        if path.exists() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    false
}

/// Starts `fleet run SCENARIO --out OUT ARGS…` in its own process group and waits until the
/// sim and a controller are running and the sim has written its first rows. Returns the
/// `fleet` child and the run's domain.
#[allow(clippy::zombie_processes)] // the caller waits for the child it gets back
pub fn start_run(scenario: &Path, out: &Path, args: &[&str]) -> (Child, String) {
    start_run_with_env(scenario, out, args, &[])
}

/// [`start_run`] with extra environment variables for `fleet` (and so for its children).
#[allow(clippy::zombie_processes)] // the caller waits for the child it gets back
pub fn start_run_with_env(
    scenario: &Path,
    out: &Path,
    args: &[&str],
    env: &[(&str, &str)],
) -> (Child, String) {
    let mut cmd = fleet();
    cmd.envs(env.iter().copied());
    cmd.arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    let child = cmd.spawn().unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        if let Some(domain) = domain_of(out) {
            if processes_of(&domain).len() >= 2 && out.join("trajectories.csv").exists() {
                std::thread::sleep(Duration::from_millis(500));
                return (child, domain);
            }
        }
        assert!(Instant::now() < deadline, "the run did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The registry record of the live run writing to `out` (the registry found as `fleet` finds
/// it: `$FLEET_REGISTRY`, else the user's own folder).
pub fn record_of(out: &Path) -> Option<serde_json::Value> {
    let dir = fleet_protocol::registry::registry_dir();
    for e in fs::read_dir(dir).ok()?.flatten() {
        let Ok(text) = fs::read_to_string(e.path()) else {
            continue;
        };
        let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
            continue;
        };
        if v["out_dir"].as_str() == Some(&out.display().to_string()) {
            return Some(v);
        }
    }
    None
}

/// The domain of the live run writing to `out`, from the host's run registry.
pub fn domain_of(out: &Path) -> Option<String> {
    record_of(out).and_then(|v| v["domain"].as_str().map(str::to_owned))
}

/// The pid of the run's process named `name` (the kernel keeps 15 characters of a name),
/// waiting up to 10 s for it: the sim and the controller are `fleet` itself, which names
/// itself first thing after exec, so for a moment a child has the run's arguments and not yet
/// its name.
pub fn child_pid(domain: &str, name: &str) -> u32 {
    let short = &name[..name.len().min(15)];
    let find = || {
        processes_of(domain).into_iter().find(|pid| {
            fs::read_to_string(format!("/proc/{pid}/comm")).is_ok_and(|c| c.trim() == short)
        })
    };
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if let Some(pid) = find() {
            return pid;
        }
        assert!(Instant::now() < deadline, "no {name} in run {domain}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until `ready` holds, or panics after `limit` with `what`.
pub fn wait_until(limit: Duration, what: &str, mut ready: impl FnMut() -> bool) {
    let deadline = Instant::now() + limit;
    while !ready() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Waits until the sim of `domain` reports a tick ≥ `tick` on its status service (or panics
/// after `limit`). The test's own iceoryx2 node is gone when this returns.
pub fn wait_for_tick(domain: &str, tick: u64, limit: Duration) {
    let node =
        fleet_protocol::node::create_node(domain, &format!("test-{}", std::process::id())).unwrap();
    let status = fleet_protocol::services::status_service(&node).unwrap();
    let sub = status.subscriber_builder().create().unwrap();
    wait_until(limit, &format!("tick {tick} of run {domain}"), || {
        let mut reached = false;
        while let Ok(Some(sample)) = sub.receive() {
            reached |= sample.payload().tick >= tick;
        }
        reached
    });
}

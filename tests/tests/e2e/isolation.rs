//! Nobody else's process, nobody else's run: the run registry is the user's own and its records
//! are checked before a pid is signalled or a domain swept; a results folder belongs to one
//! run at a time; a scenario's text reaches the terminal escaped; a full disk is a clear exit 1.

use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use fleet_tests::*;

const LIMIT: Duration = Duration::from_secs(120);

fn fleet_with_registry(registry: &Path) -> Command {
    let mut cmd = fleet();
    cmd.env("FLEET_REGISTRY", registry);
    cmd
}

/// A private registry folder for one test (mode 700), so that planted records meet only
/// this test's commands.
fn private_registry(dir: &Path) -> PathBuf {
    let registry = dir.join("registry");
    fs::create_dir(&registry).unwrap();
    fs::set_permissions(&registry, fs::Permissions::from_mode(0o700)).unwrap();
    registry
}

fn start_time(pid: u32) -> u64 {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    let after = &stat[stat.rfind(')').unwrap() + 2..];
    after.split_whitespace().nth(19).unwrap().parse().unwrap()
}

fn exe(pid: u32) -> String {
    fs::read_link(format!("/proc/{pid}/exe"))
        .unwrap()
        .display()
        .to_string()
}

/// The run's domain from `fleet run`'s output, if it got as far as starting one.
fn started_domain(out: &Output) -> Option<String> {
    let stdout = text(&out.stdout);
    stdout
        .lines()
        .any(|l| l.starts_with("fleet: run "))
        .then(|| run_id(&stdout))
}

fn all_output(out: &Output) -> String {
    format!("{}{}", text(&out.stdout), text(&out.stderr))
}

#[test]
fn a_planted_record_naming_a_live_process_and_a_live_domain_kills_and_sweeps_nothing() {
    let dir = scratch("planted");
    let registry = private_registry(&dir);
    // A process of the test's own, and a live iceoryx2 domain with files.
    let mut victim = Command::new("sleep")
        .arg("120")
        .stdin(Stdio::null())
        .spawn()
        .unwrap();
    let fake_domain = format!("planted-{}", std::process::id());
    let node = fleet_protocol::node::create_node(&fake_domain, "planted").unwrap();
    let service = fleet_protocol::services::status_service(&node).unwrap();
    let files_before = leftover_files(&fake_domain);
    assert!(!files_before.is_empty(), "the live domain has files");
    // A manager that is gone, so the record looks like a dead run's.
    let mut gone = Command::new("true").spawn().unwrap();
    let gone_pid = gone.id();
    gone.wait().unwrap();
    // The record is as convincing as it gets: the victim's real start time and executable.
    let record = serde_json::json!({
        "id": "20200101-000000-beef",
        "domain": fake_domain,
        "pid": gone_pid,
        "start_time": 1,
        "exe": "/bin/true",
        "scenario": "planted.toml",
        "robots": 1,
        "mode": "lockstep",
        "out_dir": "/nowhere",
        "started_unix": 0,
        "active_epoch": 1,
        "children": [{
            "name": "fleet-sim",
            "pid": victim.id(),
            "start_time": start_time(victim.id()),
            "exe": exe(victim.id()),
        }],
    });
    let planted = registry.join("20200101-000000-beef.json");
    fs::write(&planted, serde_json::to_string(&record).unwrap()).unwrap();

    let mut clean = fleet_with_registry(&registry);
    clean.arg("clean");
    let out = run_with_watchdog(clean, LIMIT);
    assert_eq!(code(out.status), 0, "{}", all_output(&out));
    assert!(
        text(&out.stdout).contains("left it alone"),
        "fleet clean says it left the live domain alone:\n{}",
        all_output(&out)
    );

    let mut run = fleet_with_registry(&registry);
    run.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(dir.join("run"))
        .arg("--no-plot");
    let out = run_with_watchdog(run, LIMIT);
    assert_eq!(code(out.status), 0, "{}", all_output(&out));
    let domain = run_id(&text(&out.stdout));
    assert_nothing_left(&domain);

    assert!(
        victim.try_wait().unwrap().is_none(),
        "fleet killed a process that only a planted record named"
    );
    assert_eq!(
        leftover_files(&fake_domain),
        files_before,
        "fleet swept a live domain"
    );
    assert!(planted.exists(), "the record stays while its domain lives");

    // Once the domain's process is really gone, the record is reaped.
    drop(service);
    drop(node);
    victim.kill().unwrap();
    victim.wait().unwrap();
    let mut clean = fleet_with_registry(&registry);
    clean.arg("clean");
    let out = run_with_watchdog(clean, LIMIT);
    assert_eq!(code(out.status), 0, "{}", all_output(&out));
    assert!(
        text(&out.stdout).contains("cleaned up after dead run 20200101-000000-beef"),
        "{}",
        all_output(&out)
    );
    assert!(!planted.exists());
    assert_nothing_left(&fake_domain);
}

#[test]
fn a_registry_others_can_write_or_own_is_refused_by_every_command() {
    let dir = scratch("registry-mode");
    let registry = private_registry(&dir);
    let refused = |registry: &Path, why: &str| {
        for args in [
            vec!["run", "configs/tests/park-small.toml", "--no-plot", "--out"],
            vec!["list"],
            vec!["clean"],
        ] {
            let mut cmd = fleet_with_registry(registry);
            cmd.args(&args);
            if args[0] == "run" {
                cmd.arg(dir.join("never"));
            }
            let out = run_with_watchdog(cmd, LIMIT);
            assert_eq!(code(out.status), 2, "fleet {args:?}: {}", all_output(&out));
            let stderr = text(&out.stderr);
            assert!(
                stderr.contains("the run registry") && stderr.contains(why),
                "fleet {args:?} names the problem ({why}):\n{stderr}"
            );
            assert!(started_domain(&out).is_none(), "nothing started");
        }
        assert!(!dir.join("never").exists(), "no results folder was made");
    };

    fs::set_permissions(&registry, fs::Permissions::from_mode(0o777)).unwrap();
    refused(&registry, "can be written by others (mode 777)");

    fs::set_permissions(&registry, fs::Permissions::from_mode(0o700)).unwrap();
    let path = std::ffi::CString::new(registry.display().to_string()).unwrap();
    // SAFETY: chown takes a NUL-terminated path and plain ids.
    let changed = unsafe { libc::chown(path.as_ptr(), 65534, 65534) };
    assert_eq!(
        changed,
        0,
        "cannot give the folder to another user: this test needs root, as CI has ({})",
        std::io::Error::last_os_error()
    );
    refused(&registry, "is owned by uid 65534");

    let link = dir.join("link");
    std::os::unix::fs::symlink(&registry, &link).unwrap();
    refused(&link, "is not a folder");
}

#[test]
fn a_second_run_on_a_busy_results_folder_is_refused_naming_the_first() {
    let dir = scratch("busy-out");
    let out = dir.join("run");
    let (first, domain) = start_run(
        &config("tests/long-realtime.toml"),
        &out,
        &["--set", "scenario.duration=6", "--no-plot"],
    );
    let first_pid = first.id();
    let lock = out.join(".fleet.lock");
    assert!(lock.exists(), "the live run holds its folder's lock file");
    let mut second = fleet();
    second
        .arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--no-plot");
    let second = run_with_watchdog(second, LIMIT);
    assert_eq!(code(second.status), 2, "{}", all_output(&second));
    let stderr = text(&second.stderr);
    assert!(
        stderr.contains("in use by another run")
            && stderr.contains(&domain)
            && stderr.contains(&format!("pid {first_pid}")),
        "the refusal names the holder (run {domain}, pid {first_pid}):\n{stderr}"
    );
    if let Some(second_domain) = started_domain(&second) {
        assert_nothing_left(&second_domain);
    }

    let first = wait_with_watchdog(first, LIMIT);
    assert_eq!(code(first.status), 0, "{}", all_output(&first));
    assert!(
        !lock.exists(),
        "a finished run's folder keeps no .fleet.lock (the refused second run left none)"
    );
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(
        summary["scenario"], "long-realtime",
        "the first run's own summary"
    );
    assert_eq!(summary["robots"], 8);
    assert_nothing_left(&domain);
}

#[test]
fn a_finished_results_folder_is_reused_only_with_overwrite() {
    let dir = scratch("reuse-out");
    let out = dir.join("run");
    let run = |scenario: &str, extra: &[&str]| {
        let mut cmd = fleet();
        cmd.arg("run")
            .arg(config(scenario))
            .arg("--out")
            .arg(&out)
            .arg("--no-plot")
            .args(extra);
        let output = run_with_watchdog(cmd, LIMIT);
        if let Some(domain) = started_domain(&output) {
            assert_nothing_left(&domain);
        }
        output
    };
    let lock = out.join(".fleet.lock");
    let first = run("tests/park-small.toml", &[]);
    assert_eq!(code(first.status), 0, "{}", all_output(&first));
    assert!(!lock.exists(), "a completed run removes its lock file");

    let again = run(
        "tests/long-lockstep.toml",
        &["--set", "scenario.duration=2"],
    );
    assert_eq!(code(again.status), 2, "{}", all_output(&again));
    let stderr = text(&again.stderr);
    assert!(
        stderr.contains("finished run's results") && stderr.contains("--overwrite"),
        "{stderr}"
    );
    assert!(!lock.exists(), "a refused run leaves no lock file behind");
    assert_eq!(
        read_json(&out.join("summary.json"))["scenario"],
        "park-small"
    );

    let overwritten = run(
        "tests/long-lockstep.toml",
        &["--set", "scenario.duration=2", "--overwrite"],
    );
    assert_eq!(code(overwritten.status), 0, "{}", all_output(&overwritten));
    assert_eq!(
        read_json(&out.join("summary.json"))["scenario"],
        "long-lockstep"
    );
    assert!(!lock.exists());

    // A failed run (its controller exits at once and is never restarted) removes it too.
    let failed = run(
        "tests/never-restart.toml",
        &["--controller", "false", "--overwrite"],
    );
    assert_eq!(code(failed.status), 1, "{}", all_output(&failed));
    assert!(!lock.exists(), "a failed run removes its lock file");
}

/// What a terminal must never get raw from a scenario: ESC, BEL, CR, CSI (U+009B).
fn assert_no_raw_controls(what: &str, out: &Output) {
    for (stream, bytes) in [("stdout", &out.stdout), ("stderr", &out.stderr)] {
        let raw = bytes.iter().any(|b| matches!(b, 0x1b | 0x07 | b'\r'))
            || bytes.windows(2).any(|w| w == [0xc2, 0x9b]);
        assert!(
            !raw,
            "{what}: raw control characters on {stream}:\n{}",
            text(bytes)
        );
        assert!(
            !text(bytes).lines().any(|l| l.starts_with("fleet: fake")),
            "{what}: a faked fleet line on {stream}:\n{}",
            text(bytes)
        );
    }
}

#[test]
fn control_characters_from_a_scenario_reach_the_terminal_escaped() {
    let dir = scratch("controls");
    let park = fs::read_to_string(config("tests/park-small.toml")).unwrap();
    let evil = park.replace(
        "name = \"park-small\"",
        "name = \"evil\\u001b]0;pwned\\u0007\\u001b[2J\\rfleet: fake ok\\nfleet: fake line\\u009b\"",
    );
    assert_ne!(evil, park);
    let scenario = write_scenario(&dir, "evil.toml", &evil);

    let mut check = fleet();
    check.arg("check").arg(&scenario);
    let out = run_with_watchdog(check, LIMIT);
    assert_eq!(code(out.status), 0, "{}", all_output(&out));
    assert_no_raw_controls("fleet check", &out);
    assert!(
        text(&out.stdout).contains("evil\\x1b]0;pwned\\x07"),
        "{}",
        all_output(&out)
    );

    let mut run = fleet();
    run.arg("run")
        .arg(&scenario)
        .arg("--out")
        .arg(dir.join("run"))
        .arg("--no-plot");
    let out = run_with_watchdog(run, LIMIT);
    assert_eq!(code(out.status), 0, "{}", all_output(&out));
    assert_no_raw_controls("fleet run", &out);
    assert!(
        text(&out.stdout).contains("evil\\x1b]0;pwned\\x07"),
        "{}",
        all_output(&out)
    );
    assert_nothing_left(&run_id(&text(&out.stdout)));

    // A path with ESC in an error message.
    let bad = write_scenario(&dir, "bad\x1b]0;x\x07.toml", "[scenario\n");
    let mut check = fleet();
    check.arg("check").arg(&bad);
    let out = run_with_watchdog(check, LIMIT);
    assert_eq!(code(out.status), 2, "{}", all_output(&out));
    assert_no_raw_controls("fleet check of a bad file", &out);
    assert!(
        text(&out.stderr).contains("bad\\x1b]0;x\\x07.toml"),
        "{}",
        all_output(&out)
    );
}

#[test]
fn a_name_too_long_for_a_folder_is_refused_by_check_and_run_alike_and_a_long_one_runs() {
    let dir = scratch("long-name");
    let park = fs::read_to_string(config("tests/park-small.toml")).unwrap();
    let named = |name: &str| park.replace("name = \"park-small\"", &format!("name = \"{name}\""));
    let too_long = write_scenario(&dir, "too-long.toml", &named(&"n".repeat(300)));
    for args in [vec!["check"], vec!["run"]] {
        let mut cmd = fleet();
        cmd.args(&args).arg(&too_long);
        let out = run_with_watchdog(cmd, LIMIT);
        assert_eq!(code(out.status), 2, "fleet {args:?}: {}", all_output(&out));
        let stderr = text(&out.stderr);
        assert!(
            stderr.contains("scenario.name") && stderr.contains("over the limit of 128"),
            "fleet {args:?}: {stderr}"
        );
        assert!(started_domain(&out).is_none());
    }

    // The longest name allowed, of two-byte characters, makes a folder of its own under runs/.
    let longest = write_scenario(&dir, "longest.toml", &named(&"é".repeat(128)));
    let mut run = fleet();
    run.arg("run").arg(&longest).arg("--no-plot");
    let out = run_with_watchdog(run, LIMIT);
    assert_eq!(code(out.status), 0, "{}", all_output(&out));
    let stdout = text(&out.stdout);
    let folder = stdout
        .lines()
        .find_map(|l| l.split("results in ").nth(1))
        .map(|f| repo_root().join(f.trim()))
        .unwrap_or_else(|| panic!("no results folder in:\n{stdout}"));
    assert!(
        folder.join("summary.json").is_file(),
        "{}",
        folder.display()
    );
    fs::remove_dir_all(&folder).unwrap();
    assert_nothing_left(&run_id(&stdout));
}

/// A tmpfs of `kib` KiB mounted on `dir` for the test's life.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(dir: PathBuf, kib: u32) -> Self {
        fs::create_dir_all(&dir).unwrap();
        let status = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs"])
            .arg(&dir)
            .status()
            .expect("run mount");
        assert!(
            status.success(),
            "cannot mount a {kib} KiB tmpfs on {}: this test needs root, as CI has",
            dir.display()
        );
        SmallDisk(dir)
    }

    /// Fills the disk, leaving about `leave` bytes free.
    fn fill(&self, leave: u64) {
        let total = 64 * 1024u64;
        let mut size = total;
        let path = self.0.join("filler");
        // The largest file that still fits with `leave` to spare.
        while size > 0 {
            if fs::write(&path, vec![0u8; (size.saturating_sub(leave)) as usize]).is_ok() {
                return;
            }
            size -= 4096;
        }
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

fn run_on_small_disk(disk: &SmallDisk, name: &str) -> Output {
    let mut run = fleet();
    run.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(disk.0.join(name))
        .arg("--no-plot");
    let out = run_with_watchdog(run, LIMIT);
    let all = all_output(&out);
    assert_eq!(code(out.status), 1, "{name}: exit 1 on a full disk:\n{all}");
    assert!(
        !all.contains("panicked") && !all.contains("code 101"),
        "{name}: {all}"
    );
    for log in fs::read_dir(disk.0.join(name))
        .into_iter()
        .flatten()
        .flatten()
    {
        let text = fs::read_to_string(log.path()).unwrap_or_default();
        assert!(
            !text.contains("panicked"),
            "{}: {text}",
            log.path().display()
        );
    }
    if let Some(domain) = started_domain(&out) {
        assert_nothing_left(&domain);
    }
    out
}

#[test]
fn a_full_disk_is_a_clear_exit_1_with_nothing_left() {
    let dir = scratch("full-disk");
    // Room to start, not to finish: the CSV fills it mid-run.
    {
        let disk = SmallDisk::mount(dir.join("small"), 64);
        let out = run_on_small_disk(&disk, "run");
        let stderr = text(&out.stderr);
        assert!(
            stderr.contains("No space left on device") && stderr.contains("is out of space"),
            "{stderr}"
        );
    }
    // Nearly full from the start: a few KiB for the logs and little else.
    {
        let disk = SmallDisk::mount(dir.join("nearly"), 64);
        disk.fill(20 * 1024);
        let out = run_on_small_disk(&disk, "run");
        assert!(
            text(&out.stderr).contains("is out of space"),
            "{}",
            all_output(&out)
        );
    }
    // Full from the start.
    {
        let disk = SmallDisk::mount(dir.join("full"), 64);
        disk.fill(0);
        let out = run_on_small_disk(&disk, "run");
        let stderr = text(&out.stderr);
        assert!(
            stderr.contains("cannot write to the output folder")
                && stderr.contains("No space left on device"),
            "{stderr}"
        );
    }
}

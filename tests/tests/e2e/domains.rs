//! A domain's files cannot be taken for another's: `fleet clean --domain P` cleans P and
//! leaves a live run in domain `P_x` whole (and a results folder named with P's prefix), and
//! plain `fleet clean` finds the domain of a join killed with `kill -9`.

use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use fleet_tests::*;

const LIMIT: Duration = Duration::from_secs(120);

/// A process of `domain` that made services, killed with SIGKILL: its files stay.
fn killed_in(domain: &str) {
    let mut rogue = Command::new(bin("rogue-publisher"))
        .args([domain, "4"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_until(Duration::from_secs(20), "the publisher's files", || {
        leftover_files(domain).len() >= 4
    });
    std::thread::sleep(Duration::from_millis(300));
    rogue.kill().unwrap();
    rogue.wait().unwrap();
    assert!(!leftover_files(domain).is_empty());
}

fn by_hand(program: &str, args: &[&str]) -> Child {
    Command::new(bin(program))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .process_group(0)
        .spawn()
        .unwrap()
}

fn clean(args: &[&str], registry: &Path) -> (i32, String) {
    let mut cmd = fleet();
    cmd.env("FLEET_REGISTRY", registry).arg("clean").args(args);
    let out = run_with_watchdog(cmd, LIMIT);
    let all = format!("{}{}", text(&out.stdout), text(&out.stderr));
    (code(out.status), all)
}

fn private_registry(dir: &Path) -> std::path::PathBuf {
    let registry = dir.join("registry");
    fs::create_dir(&registry).unwrap();
    fs::set_permissions(&registry, fs::Permissions::from_mode(0o700)).unwrap();
    registry
}

#[test]
fn cleaning_domain_p_leaves_a_live_run_in_domain_p_x_and_a_folder_named_like_p_whole() {
    let dir = scratch("domain-prefix");
    let registry = private_registry(&dir);
    let p = format!("clean-p-{}", std::process::id());
    let p_x = format!("{p}_x");
    // A live run in P_x (sim and controller by hand), long enough to outlive the cleanup.
    let long = fs::read_to_string(config("tests/long-realtime.toml")).unwrap();
    let scenario = write_scenario(
        &dir,
        "s.toml",
        &long.replace("duration = 60.0", "duration = 8.0"),
    );
    let scenario = scenario.display().to_string();
    let out = dir.join("out").display().to_string();
    let sim = by_hand(
        "fleet-sim",
        &["--scenario", &scenario, "--domain", &p_x, "--out", &out],
    );
    let ctl = by_hand("fleet-controller", &["--domain", &p_x]);
    wait_for_tick(&p_x, 10, LIMIT);
    // Dead P, and a results folder whose name carries P's prefix.
    killed_in(&p);
    let results = Path::new("/dev/shm").join(format!("fleet_{p}.results"));
    fs::create_dir_all(&results).unwrap();
    fs::write(results.join("summary.json"), "{}").unwrap();
    let live_files = leftover_files(&p_x);
    assert!(live_files.len() >= 10, "{live_files:#?}");

    let (status, said) = clean(&["--domain", &p], &registry);
    assert_eq!(status, 0, "{said}");
    assert!(said.contains(&format!("cleaned domain {p} ")), "{said}");
    let kept = leftover_files(&p_x);
    let lost: Vec<_> = live_files.iter().filter(|f| !kept.contains(f)).collect();
    assert!(
        lost.is_empty(),
        "cleaning {p} removed {p_x}'s files: {lost:#?}"
    );
    assert!(leftover_files(&p).is_empty(), "{p} is clean");
    assert!(
        results.join("summary.json").is_file(),
        "a folder named with {p}'s prefix is not iceoryx2's: it stays"
    );
    fs::remove_dir_all(&results).unwrap();

    // The live run never noticed: it ends as usual and cleans up after itself.
    let sim = wait_with_watchdog(sim, LIMIT);
    let ctl = wait_with_watchdog(ctl, LIMIT);
    assert_eq!(code(sim.status), 0, "{}", text(&sim.stderr));
    assert_eq!(code(ctl.status), 0, "{}", text(&ctl.stderr));
    assert_nothing_left(&p_x);
    assert_nothing_left(&p);
}

#[test]
fn plain_fleet_clean_cleans_the_domain_of_a_join_killed_with_sigkill() {
    let dir = scratch("dead-join");
    let registry = private_registry(&dir);
    // A join's domain is `j<pid>-<group>`; its pid is gone.
    let mut gone = Command::new("true").spawn().unwrap();
    let pid = gone.id();
    gone.wait().unwrap();
    let domain = format!("j{pid}-away-{}", std::process::id());
    killed_in(&domain);

    let (status, said) = clean(&[], &registry);
    assert_eq!(status, 0, "{said}");
    assert!(
        said.contains(&format!("cleaned up after dead join {domain} ")),
        "{said}"
    );
    assert_nothing_left(&domain);
}

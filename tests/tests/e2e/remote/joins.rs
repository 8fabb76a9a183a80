//! Joining a run: a remote group byte-identical to a local one, the secret, refused and
//! missing joins, a join killed and started again, two runs side by side.

use std::time::Duration;

use fleet_tests::*;

use super::*;

/// A remote group drives its robots exactly as the same group run locally: lockstep through
/// the bridge is byte-identical; the run and the join leave nothing behind.
#[test]
fn a_remote_group_drives_byte_identical_to_the_same_group_run_locally() {
    let dir = scratch("remote-identical");
    let local_out = dir.join("local");
    let mut local = fleet();
    local
        .arg("run")
        .arg(scenario(&dir, "local"))
        .arg("--out")
        .arg(&local_out)
        .arg("--no-plot");
    run_to_success(local, "the local run", LIMIT);

    let endpoint = free_endpoint();
    let remote_out = dir.join("remote");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .args(["--out"])
        .arg(&remote_out)
        .args(["--no-plot", "--listen", &endpoint]);
    let run = start(run);
    let joined = run_with_watchdog(join(&endpoint, &dir.join("join"), &[]), LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let (run_out, join_out) = (text(&run.stdout), text(&joined.stdout));
    assert_eq!(
        code(run.status),
        0,
        "run:\n{run_out}\n{}",
        text(&run.stderr)
    );
    assert_eq!(
        code(joined.status),
        0,
        "join:\n{join_out}\n{}",
        text(&joined.stderr)
    );
    assert!(
        run_out.contains(&format!("listen on {endpoint}")),
        "{run_out}"
    );
    let a = std::fs::read(local_out.join("trajectories.csv")).unwrap();
    let b = std::fs::read(remote_out.join("trajectories.csv")).unwrap();
    assert!(
        a == b,
        "the remote group's trajectories differ from the local group's"
    );
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&join_out));
    assert_secret_gone(&id);
}

/// A secret file that others may read is refused (exit 2) before anything connects.
#[test]
fn a_secret_file_others_may_read_is_refused_before_connecting() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("remote-secret-mode");
    let secret = dir.join("secret");
    std::fs::write(&secret, "ab".repeat(32)).unwrap();
    std::fs::set_permissions(&secret, std::fs::Permissions::from_mode(0o644)).unwrap();
    let out = run_with_watchdog(
        join(
            &free_endpoint(),
            &dir.join("join"),
            &["--secret-file", secret.to_str().unwrap()],
        ),
        LIMIT,
    );
    let err = text(&out.stderr);
    assert_eq!(code(out.status), 2, "{err}");
    assert!(
        err.contains("may be read by others") && err.contains("chmod 600"),
        "{err}"
    );
}

/// No join within the startup timeout: the run fails (exit 1) naming the remote group, and
/// leaves nothing behind (its secret files neither).
#[test]
fn a_remote_group_that_never_joins_fails_the_run_naming_it() {
    let dir = scratch("remote-nobody");
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(dir.join("out"))
        .args([
            "--no-plot",
            "--startup-timeout",
            "3",
            "--listen",
            &free_endpoint(),
        ]);
    let out = run_with_watchdog(run, LIMIT);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(code(out.status), 1, "{stdout}\n{stderr}");
    assert!(stderr.contains("\"away\""), "the group is named:\n{stderr}");
    let id = run_id(&stdout);
    assert_nothing_left(&id);
    assert_secret_gone(&id);
}

/// A join with a wrong secret is refused (exit 1) and gets nothing; the run goes on and
/// completes with the right join.
#[test]
fn a_join_with_a_wrong_secret_is_refused_and_the_run_completes_with_the_right_one() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("remote-wrong-secret");
    let wrong = dir.join("wrong");
    std::fs::write(&wrong, "cd".repeat(32)).unwrap();
    std::fs::set_permissions(&wrong, std::fs::Permissions::from_mode(0o600)).unwrap();
    let endpoint = free_endpoint();
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(dir.join("out"))
        .args(["--no-plot", "--listen", &endpoint]);
    let run = start(run);
    let secret = wrong.to_str().unwrap();
    let bad = join(
        &endpoint,
        &dir.join("bad"),
        &["--secret-file", secret, "--timeout", "3"],
    );
    let refused = run_with_watchdog(bad, LIMIT);
    let err = text(&refused.stderr);
    assert_eq!(code(refused.status), 1, "{err}");
    assert!(err.contains("refused"), "{err}");
    let joined = run_with_watchdog(join(&endpoint, &dir.join("good"), &[]), LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let run_out = text(&run.stdout);
    assert_eq!(code(run.status), 0, "{run_out}\n{}", text(&run.stderr));
    assert_eq!(code(joined.status), 0, "{}", text(&joined.stderr));
    let summary = read_json(&dir.join("out").join("summary.json"));
    let away = summary["groups"]
        .as_array()
        .and_then(|g| g.iter().find(|g| g["name"] == "away"))
        .cloned()
        .unwrap_or_default();
    assert_eq!(away["restarts"], 0, "the refused join got no epoch: {away}");
    assert_eq!(
        away["epochs"],
        serde_json::json!([2]),
        "no epoch for the refused join: {away}"
    );
    let events = std::fs::read_to_string(dir.join("out").join("events.jsonl")).unwrap();
    let refused = events
        .lines()
        .filter(|l| l.contains("\"join-refused\""))
        .count();
    // One join is one attempt: refused once, not once per Zenoh retry.
    assert_eq!(
        refused, 1,
        "the refusal is counted once in events.jsonl:\n{events}"
    );
    assert!(
        events.contains("UsrPwd"),
        "Zenoh's reason is kept:\n{events}"
    );
    // The run's results count it too; the right join is the group's only one.
    let counted = summary["joins_refused"].as_u64().unwrap_or_default();
    assert_eq!(
        counted, 1,
        "summary.json counts the refusal once: {summary}"
    );
    assert_eq!(
        (&away["remote"]["joins"], &away["remote"]["links_lost"]),
        (&serde_json::json!(1), &serde_json::json!(0)),
        "{away}"
    );
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&join_domain(&text(&joined.stdout)));
    assert_secret_gone(&id);
}

/// `fleet join` killed (SIGKILL) mid-run and started again: the group resumes under a new
/// epoch, counted as a restart; the other group kept driving; the run completes and nothing
/// is left (the killed join's domain is cleaned by the next join).
#[test]
fn a_killed_join_started_again_resumes_the_group_under_a_new_epoch() {
    let dir = scratch("remote-rejoin");
    let endpoint = free_endpoint();
    let out = dir.join("out");
    let run = start(realtime_run(&dir, &out, &endpoint, 8));
    let first = start(join(&endpoint, &dir.join("first"), &[]));
    wait_until(Duration::from_secs(30), "the run's record", || {
        domain_of(&out).is_some()
    });
    let domain = domain_of(&out).unwrap();
    wait_for_tick(&domain, 50, Duration::from_secs(30));
    // SAFETY: kill takes plain integers; the pid is our own child's.
    unsafe { libc::kill(first.id() as i32, libc::SIGKILL) };
    let first = wait_with_watchdog(first, LIMIT);
    let first_domain = join_domain(&text(&first.stdout));
    let second = run_with_watchdog(join(&endpoint, &dir.join("second"), &[]), LIMIT);
    let run = wait_with_watchdog(run, LIMIT);
    let run_out = text(&run.stdout);
    assert_eq!(code(run.status), 0, "{run_out}\n{}", text(&run.stderr));
    assert_eq!(code(second.status), 0, "{}", text(&second.stderr));
    let summary = read_json(&out.join("summary.json"));
    let groups = summary["groups"].as_array().unwrap();
    let away = groups.iter().find(|g| g["name"] == "away").unwrap();
    let home = groups.iter().find(|g| g["name"] == "home").unwrap();
    assert_eq!(away["restarts"], 1, "{away}");
    assert_eq!(home["restarts"], 0, "{home}");
    let epochs = away["epochs"].as_array().cloned().unwrap_or_default();
    assert!(epochs.len() >= 2, "a new epoch for the group: {away}");
    // The results say so: two joins, one lost link, each join's host.
    assert_eq!(away["remote"]["joins"], 2, "{away}");
    assert_eq!(away["remote"]["links_lost"], 1, "{away}");
    assert_eq!(
        away["remote"]["hosts"].as_array().map(Vec::len),
        Some(2),
        "{away}"
    );
    assert!(
        home.get("remote").is_none(),
        "a local group has none: {home}"
    );
    let id = run_id(&run_out);
    assert_nothing_left(&id);
    assert_nothing_left(&first_domain);
    assert_nothing_left(&join_domain(&text(&second.stdout)));
    assert_secret_gone(&id);
}

/// Two runs with remote groups side by side: each listens on its own port with its own
/// secret; a join with run A's secret at run B's endpoint is refused; each run completes with
/// its own join, and neither leaves anything behind.
#[test]
fn two_runs_side_by_side_keep_their_joins_apart() {
    let dir = scratch("remote-two-runs");
    let (a_end, b_end) = (free_endpoint(), free_endpoint());
    let start_run = |name: &str, endpoint: &str| {
        let mut run = fleet();
        run.arg("run")
            .arg(scenario(&dir, "remote"))
            .arg("--out")
            .arg(dir.join(name))
            .args(["--no-plot", "--listen", endpoint]);
        start(run)
    };
    let (a, b) = (start_run("a", &a_end), start_run("b", &b_end));
    wait_until(Duration::from_secs(30), "both runs' records", || {
        domain_of(&dir.join("a")).is_some() && domain_of(&dir.join("b")).is_some()
    });
    let a_id = domain_of(&dir.join("a")).unwrap();
    let a_secret = fleet_protocol::registry::registry_dir().join(format!("{a_id}.secret"));
    assert!(
        wait_for_file(&a_secret, Duration::from_secs(30)),
        "no secret of run A"
    );
    let secret = a_secret.to_str().unwrap();
    let crossed = run_with_watchdog(
        join(
            &b_end,
            &dir.join("crossed"),
            &["--secret-file", secret, "--timeout", "3"],
        ),
        LIMIT,
    );
    assert_eq!(code(crossed.status), 1, "{}", text(&crossed.stderr));
    let join_a = start(join(&a_end, &dir.join("join-a"), &[]));
    let join_b = run_with_watchdog(join(&b_end, &dir.join("join-b"), &[]), LIMIT);
    let join_a = wait_with_watchdog(join_a, LIMIT);
    for (run, name) in [(a, "A"), (b, "B")] {
        let out = wait_with_watchdog(run, LIMIT);
        let stdout = text(&out.stdout);
        assert_eq!(
            code(out.status),
            0,
            "run {name}:\n{stdout}\n{}",
            text(&out.stderr)
        );
        let id = run_id(&stdout);
        assert_nothing_left(&id);
        assert_secret_gone(&id);
    }
    for joined in [join_a, join_b] {
        let stdout = text(&joined.stdout);
        assert_eq!(code(joined.status), 0, "{stdout}\n{}", text(&joined.stderr));
        assert_nothing_left(&join_domain(&stdout));
    }
}

/// What a join's controller starts (in its process group, or out of it with `setsid`) is
/// stopped with it and named on the join's terminal: nothing outlives the join.
#[test]
fn what_a_joins_controller_starts_is_stopped_with_it_and_named() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("remote-join-strays");
    let (stays, leaves) = (
        format!("98767.{}", std::process::id()),
        format!("98768.{}", std::process::id()),
    );
    let controller = write_scenario(
        &dir,
        "controller.sh",
        &format!(
            "#!/bin/sh\nsleep {stays} &\nsetsid sleep {leaves} &\nexec {} \"$@\"\n",
            bin("fleet-controller").display()
        ),
    );
    std::fs::set_permissions(&controller, std::fs::Permissions::from_mode(0o755)).unwrap();
    let endpoint = free_endpoint();
    let mut run = fleet();
    run.arg("run")
        .arg(scenario(&dir, "remote"))
        .arg("--out")
        .arg(dir.join("run"))
        .args(["--no-plot", "--listen", &endpoint]);
    let run = start(run);
    let joined = run_with_watchdog(
        join(
            &endpoint,
            &dir.join("join"),
            &["--controller", controller.to_str().unwrap()],
        ),
        LIMIT,
    );
    let run = wait_with_watchdog(run, LIMIT);
    assert_eq!(code(run.status), 0, "{}", text(&run.stderr));
    let said = text(&joined.stderr);
    assert_eq!(code(joined.status), 0, "{said}");
    for arg in [&stays, &leaves] {
        assert!(
            processes_with_arg(arg).is_empty(),
            "`sleep {arg}` outlived the join"
        );
        assert!(
            said.lines()
                .any(|l| l.contains("stopped process") && l.contains(arg.as_str())),
            "the join names `sleep {arg}`: {said}"
        );
    }
}

//! `fleet run --record FILE.mcap`: the file is read back with the `mcap` crate: its topics,
//! schemas, message counts and clock; an interrupted run still leaves a complete file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use fleet_tests::*;
use foxglove::messages::SceneUpdate;
use foxglove::Decode;

/// Topic → (schema name, message encoding, log times in order).
type Topics = BTreeMap<String, (String, String, Vec<u64>)>;

fn read_topics(file: &Path) -> Topics {
    let bytes = std::fs::read(file).unwrap();
    let mut topics = Topics::new();
    for m in mcap::MessageStream::new(&bytes).expect("a valid MCAP file") {
        let m = m.expect("every message readable");
        let schema = m.channel.schema.as_ref().map_or("", |s| &s.name).to_owned();
        topics
            .entry(m.channel.topic.clone())
            .or_insert_with(|| (schema, m.channel.message_encoding.clone(), Vec::new()))
            .2
            .push(m.log_time);
    }
    topics
}

fn first_scene(file: &Path, topic: &str) -> SceneUpdate {
    let bytes = std::fs::read(file).unwrap();
    let m = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == topic)
        .unwrap_or_else(|| panic!("no {topic} message"));
    SceneUpdate::decode(&m.data[..]).unwrap()
}

fn run_recorded(test: &str, extra: &[&str]) -> (PathBuf, PathBuf) {
    let dir = scratch(test);
    let out = dir.join("run");
    let file = dir.join("run.mcap");
    let mut cmd = fleet();
    cmd.arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--record")
        .arg(&file)
        .arg("--no-plot")
        .args(extra);
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&text(&output.stdout)));
    (out, file)
}

#[test]
fn a_recording_has_the_scene_poses_commands_and_status_in_simulated_time() {
    let (out, file) = run_recorded("mcap", &[]);
    let summary = read_json(&out.join("summary.json"));
    let ticks = summary["ticks"].as_u64().unwrap();
    let rec = &summary["recording"];
    let recorded = rec["ticks_recorded"].as_u64().unwrap();
    assert_eq!(
        recorded + rec["ticks_dropped"].as_u64().unwrap(),
        ticks + 1,
        "every tick and the final state are due"
    );
    let recorded = recorded as usize;

    let topics = read_topics(&file);
    let expect = [
        ("/arena", "foxglove.SceneUpdate"),
        ("/goals", "foxglove.SceneUpdate"),
        ("/robots", "foxglove.SceneUpdate"),
        ("/robots/goals", "foxglove.PosesInFrame"),
        ("/robots/poses", "foxglove.PosesInFrame"),
        ("/log", "foxglove.Log"),
    ];
    for (topic, schema) in expect {
        let (name, encoding, _) = &topics[topic];
        assert_eq!(
            (name.as_str(), encoding.as_str()),
            (schema, "protobuf"),
            "{topic}"
        );
    }
    for (topic, schema) in [
        ("/robots/commands", "FleetCommands"),
        ("/robots/status", "FleetStatus"),
    ] {
        let (name, encoding, _) = &topics[topic];
        assert_eq!(encoding, "protobuf", "{topic}");
        assert!(name.ends_with(schema), "{topic}: schema {name}");
    }
    assert_eq!(topics.len(), 8, "{:?}", topics.keys());
    for topic in ["/arena", "/goals", "/robots/goals"] {
        assert_eq!(topics[topic].2, vec![0], "{topic}: once, at t = 0");
    }
    let dt_ns = 1_000_000_000 / summary["control_hz"].as_u64().unwrap();
    for topic in [
        "/robots",
        "/robots/poses",
        "/robots/commands",
        "/robots/status",
    ] {
        let times = &topics[topic].2;
        assert_eq!(
            times.len(),
            recorded,
            "{topic}: one message per recorded tick"
        );
        assert!(
            times.windows(2).all(|w| w[0] < w[1]),
            "{topic}: time increases"
        );
        assert_eq!(times[0], 0, "{topic}: simulated time starts at 0");
        assert!(
            times.iter().all(|t| t % dt_ns == 0),
            "{topic}: on control ticks"
        );
        assert_eq!(
            *times.last().unwrap(),
            ticks * dt_ns,
            "{topic}: to the final state"
        );
    }
    assert!(!topics["/log"].2.is_empty());

    let robots = first_scene(&file, "/robots");
    let ids: Vec<&str> = robots.entities.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(
        ids,
        ["robot-0", "robot-1", "robot-2", "robot-3"],
        "an entity per robot"
    );
    for e in &robots.entities {
        assert_eq!(
            (e.cubes.len(), e.arrows.len(), e.texts.len()),
            (1, 1, 1),
            "{}",
            e.id
        );
        assert_eq!(e.frame_id, "world");
        let task = e.metadata.iter().find(|kv| kv.key == "task").unwrap();
        assert_eq!(task.value, "park");
    }
    let arena = first_scene(&file, "/arena");
    assert!(!arena.entities[0].cubes.is_empty(), "the floor");
    assert_eq!(arena.entities[0].lines.len(), 1, "the walls' outline");

    let bytes = std::fs::read(&file).unwrap();
    let mcap_summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a closed file has a summary");
    assert!(!mcap_summary.chunk_indexes.is_empty());
    std::fs::remove_dir_all(file.parent().unwrap()).ok();
}

#[test]
fn mcap_every_thins_the_recording_but_not_the_csv() {
    let (out, file) = run_recorded("mcap-every", &["--mcap-every", "5"]);
    let summary = read_json(&out.join("summary.json"));
    let ticks = summary["ticks"].as_u64().unwrap();
    let topics = read_topics(&file);
    let rec = &summary["recording"];
    assert_eq!(rec["every"], 5);
    let due = ticks.div_ceil(5) + 1; // every 5th tick of 0..ticks, and the final state
    assert_eq!(
        rec["ticks_recorded"].as_u64().unwrap() + rec["ticks_dropped"].as_u64().unwrap(),
        due
    );
    assert_eq!(
        topics["/robots"].2.len() as u64,
        rec["ticks_recorded"].as_u64().unwrap()
    );
    let dt_ns = 1_000_000_000 / summary["control_hz"].as_u64().unwrap();
    let (last, every_fifth) = topics["/robots"].2.split_last().unwrap();
    assert!(every_fifth.iter().all(|t| t % (5 * dt_ns) == 0));
    assert_eq!(*last, ticks * dt_ns, "and the final state");
    let rows = std::fs::read_to_string(out.join("trajectories.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows as u64, 1 + ticks * 4, "the CSV keeps every tick");
    std::fs::remove_dir_all(file.parent().unwrap()).ok();
}

/// Starts a minute-long realtime run recording to DIR/run.mcap: (DIR, the file, `fleet`, domain).
fn start_recorded_realtime(test: &str) -> (PathBuf, PathBuf, std::process::Child, String) {
    let dir = scratch(test);
    let file = dir.join("run.mcap");
    let file_arg = file.display().to_string();
    let (child, domain) = start_run(
        &config("tests/long-realtime.toml"),
        &dir.join("run"),
        &["--record", &file_arg, "--no-plot"],
    );
    (dir, file, child, domain)
}

#[test]
fn an_interrupted_run_leaves_a_complete_recording() {
    let (dir, file, child, domain) = start_recorded_realtime("mcap-sigterm");
    wait_for_tick(&domain, 50, Duration::from_secs(30));
    // SAFETY: kill takes plain integers.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let topics = read_topics(&file);
    assert!(
        topics["/robots"].2.len() >= 50,
        "{}",
        topics["/robots"].2.len()
    );
    let bytes = std::fs::read(&file).unwrap();
    assert!(
        mcap::Summary::read(&bytes).unwrap().is_some(),
        "closed properly: summary and footer written"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_recording_arguments_are_refused_before_anything_starts() {
    let dir = scratch("mcap-bad");
    let existing = dir.join("old.mcap");
    std::fs::write(&existing, b"precious").unwrap();
    // A port in use: this test holds it.
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let taken = taken.local_addr().unwrap().to_string();
    let cases: [(&[&str], &str); 8] = [
        (&["--record", existing.to_str().unwrap()], "exists"),
        (
            &["--record", "/nonexistent-folder/x.mcap"],
            "cannot create it",
        ),
        (&["--record", "/proc/x.mcap"], "cannot create it"),
        (&["--mcap-every", "0", "--live"], "--mcap-every"),
        (&["--mcap-every", "5"], "--record"),
        (&["--live-addr", "127.0.0.1:9"], "--live"),
        (&["--live", "--live-addr", "127.0.0.1:0"], "--live-addr"),
        (&["--live", "--live-addr", &taken], "cannot listen"),
    ];
    for (args, says) in cases {
        let mut cmd = fleet();
        cmd.arg("run")
            .arg(config("tests/park-small.toml"))
            .arg("--out")
            .arg(dir.join("run"))
            .args(args);
        let output = run_with_watchdog(cmd, Duration::from_secs(30));
        let stderr = text(&output.stderr);
        assert_eq!(code(output.status), 2, "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
    assert_eq!(
        std::fs::read(&existing).unwrap(),
        b"precious",
        "nothing overwritten"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_killed_sim_leaves_a_recording_readable_up_to_its_last_second() {
    let (dir, file, child, domain) = start_recorded_realtime("mcap-kill");
    // Realtime at 50 Hz: tick 150 is 3 s in, so at least two of the recorder's
    // once-a-second flushes are on disk.
    wait_for_tick(&domain, 150, Duration::from_secs(30));
    let sim = child_pid(&domain, "fleet-sim");
    // SAFETY: kill takes plain integers.
    unsafe { libc::kill(sim as i32, libc::SIGKILL) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 1, "{}", text(&output.stderr));
    assert_nothing_left(&domain);

    let bytes = std::fs::read(&file).unwrap();
    assert!(
        mcap::Summary::read(&bytes).is_err() || mcap::Summary::read(&bytes).unwrap().is_none(),
        "no footer after kill -9"
    );
    let options = enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic);
    let mut robots = 0;
    // The kill can land while a chunk is being written: the file is readable up to there.
    for m in mcap::MessageStream::new_with_options(&bytes, options).unwrap() {
        match m {
            Ok(m) if m.channel.topic == "/robots" => robots += 1,
            Ok(_) => {}
            Err(_) => break,
        }
    }
    assert!(robots >= 50, "only {robots} ticks readable");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_recorder_that_falls_behind_thins_the_recording_and_says_so() {
    let dir = scratch("mcap-behind");
    let out = dir.join("run");
    let file = dir.join("run.mcap");
    let mut cmd = fleet();
    // The recorder sleeps 20 ms a tick; the lockstep sim does not wait for it.
    cmd.env("FLEET_TEST_RECORDER_DELAY_MS", "20")
        .arg("run")
        .arg(config("tests/park-small.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--record")
        .arg(&file)
        .arg("--no-plot");
    let output = run_with_watchdog(cmd, Duration::from_secs(120));
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&stdout));
    let summary = read_json(&out.join("summary.json"));
    let (ticks, rec) = (summary["ticks"].as_u64().unwrap(), &summary["recording"]);
    let (recorded, dropped) = (
        rec["ticks_recorded"].as_u64().unwrap(),
        rec["ticks_dropped"].as_u64().unwrap(),
    );
    assert!(dropped > 0, "{rec}");
    assert_eq!(recorded + dropped, ticks + 1, "{rec}");
    assert!(
        stdout.contains("not recorded (the recorder fell behind)"),
        "{stdout}"
    );

    let topics = read_topics(&file);
    assert_eq!(topics["/robots"].2.len() as u64, recorded);
    let bytes = std::fs::read(&file).unwrap();
    let warnings = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/log")
        .filter(|m| {
            let log = foxglove::messages::Log::decode(&m.data[..]).unwrap();
            log.message.contains("recorder fell behind")
        })
        .count();
    assert!(warnings > 0, "the recording says where it thinned");
    std::fs::remove_dir_all(&dir).ok();
}

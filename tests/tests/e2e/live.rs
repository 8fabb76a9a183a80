//! `fleet run --live`: a Foxglove WebSocket client on loopback subscribes to the scene and
//! receives the arena (sent on subscription) and the robots at every tick.

use std::collections::HashMap;
use std::net::{TcpListener, TcpStream};
use std::time::{Duration, Instant};

use fleet_tests::*;
use foxglove::messages::SceneUpdate;
use foxglove::Decode;
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// The Foxglove WebSocket protocol's binary opcode for a message on a subscription.
const MESSAGE_DATA: u8 = 0x01;
/// ... and for the server's time.
const TIME: u8 = 0x02;

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn connect(addr: &str) -> WebSocket<MaybeTlsStream<TcpStream>> {
    let mut req = format!("ws://{addr}").into_client_request().unwrap();
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, response) = tungstenite::connect(req).expect("the live view accepts clients");
    assert_eq!(
        response.headers()["Sec-WebSocket-Protocol"],
        "foxglove.sdk.v1"
    );
    if let MaybeTlsStream::Plain(s) = ws.get_mut() {
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    }
    ws
}

/// Reads until the server has advertised `topics`; returns topic → channel id.
fn advertised(
    ws: &mut WebSocket<MaybeTlsStream<TcpStream>>,
    topics: &[&str],
) -> HashMap<String, u64> {
    let mut ids = HashMap::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    while !topics.iter().all(|t| ids.contains_key(*t)) {
        assert!(Instant::now() < deadline, "advertised so far: {ids:?}");
        if let Message::Text(t) = ws.read().unwrap() {
            let v: serde_json::Value = serde_json::from_str(&t).unwrap();
            if v["op"] == "advertise" {
                for c in v["channels"].as_array().unwrap() {
                    ids.insert(
                        c["topic"].as_str().unwrap().to_owned(),
                        c["id"].as_u64().unwrap(),
                    );
                }
            }
        }
    }
    ids
}

#[test]
fn a_live_client_receives_the_arena_and_the_moving_robots() {
    let dir = scratch("live");
    let out = dir.join("run");
    let addr = format!("127.0.0.1:{}", free_port());
    let (child, domain) = start_run(
        &config("tests/long-realtime.toml"),
        &out,
        &["--live", "--live-addr", &addr, "--no-plot"],
    );
    let mut ws = connect(&addr);
    let ids = advertised(&mut ws, &["/arena", "/robots"]);
    let subscribe = serde_json::json!({
        "op": "subscribe",
        "subscriptions": [
            {"id": 1, "channelId": ids["/robots"]},
            {"id": 2, "channelId": ids["/arena"]},
        ]
    });
    ws.send(Message::Text(subscribe.to_string().into()))
        .unwrap();

    let mut robot_times = Vec::new();
    let mut clock = Vec::new();
    let mut arena = None;
    let deadline = Instant::now() + Duration::from_secs(30);
    while robot_times.len() < 10 || arena.is_none() || clock.is_empty() {
        assert!(
            Instant::now() < deadline,
            "got {} robot scenes",
            robot_times.len()
        );
        let Message::Binary(b) = ws.read().unwrap() else {
            continue;
        };
        if b[0] == TIME {
            clock.push(u64::from_le_bytes(b[1..9].try_into().unwrap()));
            continue;
        }
        if b[0] != MESSAGE_DATA {
            continue;
        }
        let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
        let time = u64::from_le_bytes(b[5..13].try_into().unwrap());
        let scene = SceneUpdate::decode(&b[13..]).unwrap();
        match sub {
            1 => {
                assert_eq!(scene.entities.len(), 8, "an entity per robot");
                assert!(scene.entities.iter().all(|e| e.cubes.len() == 1));
                robot_times.push(time);
            }
            2 => arena = Some(scene),
            other => panic!("message on subscription {other}"),
        }
    }
    assert!(
        robot_times.windows(2).all(|w| w[0] < w[1]),
        "simulated time goes on: {robot_times:?}"
    );
    assert_eq!(arena.unwrap().entities[0].id, "arena");
    let dt_ns = 20_000_000; // 50 Hz control
    assert!(
        clock.iter().all(|t| t % dt_ns == 0) && clock.windows(2).all(|w| w[0] <= w[1]),
        "the server's clock is simulated time, on ticks: {clock:?}"
    );
    drop(ws);

    // SAFETY: kill takes plain integers.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let output = wait_with_watchdog(child, Duration::from_secs(60));
    assert_eq!(code(output.status), 143, "{}", text(&output.stderr));
    assert_nothing_left(&domain);
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["recording"]["live"], addr.as_str());
    assert!(summary["recording"]["ticks_recorded"].as_u64().unwrap() >= 10);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_client_that_stops_reading_does_not_hold_up_the_end_of_the_run() {
    let dir = scratch("live-stalled");
    let out = dir.join("run");
    let file = dir.join("run.mcap");
    let addr = format!("127.0.0.1:{}", free_port());
    let mut cmd = fleet();
    // 300 driving robots for 4 s: far more than the socket buffers hold.
    cmd.arg("run")
        .arg(config("stress.toml"))
        .args(["--robots", "300", "--set", "scenario.duration=4"])
        .args([
            "--record-every",
            "0",
            "--no-plot",
            "--live",
            "--live-addr",
            &addr,
        ])
        .arg("--record")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    let child = cmd.spawn().unwrap();
    let mut ws = {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            if TcpStream::connect(&addr).is_ok() {
                break connect(&addr);
            }
            assert!(Instant::now() < deadline, "the live view never came up");
            std::thread::sleep(Duration::from_millis(20));
        }
    };
    let ids = advertised(&mut ws, &["/robots", "/robots/status", "/robots/commands"]);
    let subscriptions: Vec<_> = ids
        .values()
        .enumerate()
        .map(|(i, id)| serde_json::json!({"id": i, "channelId": id}))
        .collect();
    let subscribe = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
    ws.send(Message::Text(subscribe.to_string().into()))
        .unwrap();
    // From here on the client reads nothing, and keeps its connection open until the run ends.
    let output = wait_with_watchdog(child, Duration::from_secs(120));
    drop(ws);
    let stdout = text(&output.stdout);
    assert_eq!(code(output.status), 0, "{}", text(&output.stderr));
    assert_nothing_left(&run_id(&stdout));
    let summary = read_json(&out.join("summary.json"));
    assert!(summary["recording"]["error"].is_null(), "{summary:#}");
    let bytes = std::fs::read(&file).unwrap();
    assert!(
        mcap::Summary::read(&bytes).unwrap().is_some(),
        "the file is closed although the client hung"
    );
    std::fs::remove_dir_all(&dir).ok();
}

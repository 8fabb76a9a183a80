//! Zenoh on loopback, two sessions in this process: the bridge's configuration accepts a join
//! that presents the run's secret and refuses one that does not; frames cross reliably, in
//! order, under blocking congestion control.

use std::path::PathBuf;
use std::time::Duration;

use fleet_protocol::wire::{CommandHeader, RobotCommand};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

use crate::frame::{self, SeqCheck, SeqVerdict};
use crate::keys::Keys;
use crate::secret::{Secret, SecretFiles};
use crate::zconfig::{bridge_config, join_config, DEFAULT_LISTEN};

struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn bridge(name: &str) -> (Scratch, Secret, zenoh::Session, String) {
    let dir = std::env::temp_dir().join(format!("fleet-loop-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let files = SecretFiles::of(&dir, "run");
    let secret = Secret::generate().unwrap();
    files.write(&secret).unwrap();
    let config = bridge_config(None, DEFAULT_LISTEN, &files.users).unwrap();
    let session = zenoh::open(config).wait().unwrap();
    let locators = session.info().locators().wait();
    let locator = locators
        .iter()
        .map(|l| l.to_string())
        .find(|l| l.starts_with("tcp/127.0.0.1:"))
        .unwrap_or_else(|| panic!("no loopback locator in {locators:?}"));
    assert!(
        !locator.ends_with(":0"),
        "the bound port is read back: {locator}"
    );
    (Scratch(dir), secret, session, locator)
}

#[test]
fn a_join_with_the_secret_gets_every_frame_in_order() {
    let (_dir, secret, bridge, locator) = bridge("ok");
    let keys = Keys::new("run").unwrap();
    let inbox = bridge
        .declare_subscriber(keys.commands("g"))
        .wait()
        .unwrap();
    let join = zenoh::open(join_config(None, &locator, secret.hex(), 5000).unwrap())
        .wait()
        .expect("the right secret is accepted");
    let publisher = join
        .declare_publisher(keys.commands("g"))
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .unwrap();
    // The subscription reaches the join's session with the connection; wait until it matches.
    for _ in 0..100 {
        if publisher.matching_status().wait().unwrap().matching() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let command = RobotCommand {
        ref_x: 1.5,
        ref_y: -2.0,
        tracking_error: 0.125,
        ..RobotCommand::parking(0.25, 0.5, false)
    };
    let commands = vec![command; 1000];
    for seq in 0..200u64 {
        let header = CommandHeader::new(3, seq, commands.len() as u32, seq);
        publisher
            .put(frame::encode(seq, &header, &commands))
            .wait()
            .unwrap();
    }
    let mut check = SeqCheck::default();
    for seq in 0..200u64 {
        let sample = inbox
            .recv_timeout(Duration::from_secs(10))
            .unwrap()
            .unwrap_or_else(|| panic!("frame {seq} did not arrive"));
        let bytes = sample.payload().to_bytes();
        let d = frame::decode::<CommandHeader>(&bytes).unwrap();
        assert_eq!(check.accept(d.seq), SeqVerdict::Next);
        assert_eq!((d.seq, d.header.tick, d.len()), (seq, seq, 1000));
        assert_eq!(d.item(999), commands[999]);
    }
    assert_eq!(check.out_of_order, 0);
    join.close().wait().unwrap();
    bridge.close().wait().unwrap();
}

#[test]
fn a_join_with_a_wrong_secret_or_none_is_refused() {
    let (_dir, _secret, bridge, locator) = bridge("wrong");
    let wrong = Secret::generate().unwrap();
    let refused = zenoh::open(join_config(None, &locator, wrong.hex(), 1500).unwrap()).wait();
    assert!(refused.is_err(), "a wrong secret must not open a session");
    let mut none = zenoh::Config::default();
    for (key, value) in [
        ("mode", r#""client""#.to_owned()),
        ("connect/endpoints", format!("[\"{locator}\"]")),
        ("connect/timeout_ms", "1500".to_owned()),
        ("scouting/multicast/enabled", "false".to_owned()),
    ] {
        none.insert_json5(key, &value).unwrap();
    }
    assert!(
        zenoh::open(none).wait().is_err(),
        "no secret must not open a session"
    );
    bridge.close().wait().unwrap();
}

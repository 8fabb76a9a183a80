//! The relays end to end inside one process: a stand-in sim in a "run" domain, the bridge, a
//! join with its own domain and a stand-in controller there. A state published before the join
//! came reaches the controller (the bridge re-sends the newest on the grant); its commands come
//! back into the run's domain with this host's clock; the end of the run goes through.

use std::time::{Duration, Instant};

use fleet_protocol::node::create_node;
use fleet_protocol::services;
use fleet_protocol::wire::{
    CommandHeader, DescriptionHeader, RobotCommand, RobotState, StateHeader, LAYOUT_FINGERPRINT,
    SCHEMA_VERSION, STATE_FLAG_END_OF_RUN,
};
use iceoryx2::port::update_connections::UpdateConnections;

use crate::bridge::{Bridge, BridgeEvent, BridgeGroup, BridgeSetup};
use crate::join::{JoinLink, JoinSetup, LinkEvent};
use crate::messages::Order;

fn until<T>(what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let end = Instant::now() + Duration::from_secs(20);
    while Instant::now() < end {
        if let Some(v) = f() {
            return v;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("timed out waiting for {what}");
}

#[test]
fn states_go_out_and_commands_come_back_through_bridge_and_join() {
    let pid = std::process::id();
    let (run_domain, join_domain) = (format!("rt-run-{pid}"), format!("rt-join-{pid}"));
    let dir = std::env::temp_dir().join(format!("fleet-relay-{pid}"));
    std::fs::create_dir_all(&dir).unwrap();
    {
        // The stand-in sim: description, one state before anyone joined, commands back.
        let sim = create_node(&run_domain, "sim").unwrap();
        let text = br#"{"stand-in": true}"#;
        let description = services::description_service(&sim)
            .unwrap()
            .publisher_builder()
            .initial_max_slice_len(text.len())
            .create()
            .unwrap();
        let mut d = description
            .loan_slice_uninit(text.len())
            .unwrap()
            .write_from_slice(text);
        *d.user_header_mut() = DescriptionHeader {
            schema_version: SCHEMA_VERSION,
            robot_count: 3,
            layout_fingerprint: LAYOUT_FINGERPRINT,
            text_len: text.len() as u64,
        };
        d.send().unwrap();
        let states = services::state_service(&sim, 1)
            .unwrap()
            .publisher_builder()
            .initial_max_slice_len(3)
            .create()
            .unwrap();
        let ready = services::state_ready_event(&sim, 1)
            .unwrap()
            .notifier_builder()
            .create()
            .unwrap();
        let commands = services::command_service(&sim, "far")
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        let publish = |tick: u64, flags: u32| {
            let mut s = states
                .loan_slice_uninit(3)
                .unwrap()
                .write_from_fn(|i| RobotState {
                    x: i as f64 + tick as f64,
                    ..Default::default()
                });
            *s.user_header_mut() = StateHeader::new(flags, tick, tick as f64 * 0.1, 3, &[1]);
            s.send().unwrap();
            ready.notify().unwrap();
        };
        // Tick 0 goes out before the bridge exists: the bridge's subscriber gets it from history.
        publish(0, 0);
        let pump = || {
            let _ = description.update_connections();
            let _ = states.update_connections();
        };

        let bridge = Bridge::start(BridgeSetup {
            domain: run_domain.clone(),
            run_id: format!("t{pid}"),
            group_count: 1,
            robot_count: 3,
            groups: vec![BridgeGroup {
                name: "far".into(),
                index: 0,
                robots: vec![0, 1, 2],
            }],
            listen: crate::zconfig::DEFAULT_LISTEN.into(),
            zenoh_config: None,
            secret_dir: dir.clone(),
        })
        .unwrap();
        assert!(bridge.secret_file().exists());
        let pumping = std::sync::atomic::AtomicBool::new(true);
        let (locator, secret) = (bridge.locator().to_owned(), bridge.secret().clone());
        let connect = || {
            JoinLink::connect(&JoinSetup {
                connect: locator.clone(),
                group: "far".into(),
                secret: secret.clone(),
                zenoh_config: None,
                timeout: Duration::from_secs(10),
                program: "builtin".into(),
                host_name: "here".into(),
            })
        };
        // The hello waits for the description, which the stand-in sim's publisher delivers to
        // the bridge's late subscriber when it updates its connections.
        let mut link = std::thread::scope(|s| {
            let joining = s.spawn(|| {
                let link = connect();
                pumping.store(false, std::sync::atomic::Ordering::Release);
                link
            });
            while pumping.load(std::sync::atomic::Ordering::Acquire) {
                pump();
                std::thread::sleep(Duration::from_millis(10));
            }
            joining.join().unwrap()
        })
        .unwrap();
        assert_eq!(link.welcome().robots, vec![0, 1, 2]);
        assert_eq!(link.welcome().description, r#"{"stand-in": true}"#);
        assert_eq!(link.run_id(), format!("t{pid}"));
        link.start(&join_domain).unwrap();
        let joined = until("Joined", || {
            pump();
            bridge.poll().into_iter().next()
        });
        assert!(
            matches!(joined, BridgeEvent::Joined { group: 0, .. }),
            "{joined:?}"
        );
        let start = Order::Start {
            epoch: 1,
            takeover: fleet_protocol::takeover::Takeover::Rebuild,
            scenario: "s".into(),
            sha256: "h".into(),
        };
        bridge.order(0, &start).unwrap();
        // The bridge's presence and the order, in either order.
        let mut seen = Vec::new();
        while !seen.contains(&LinkEvent::Order(start.clone()))
            || !seen.contains(&LinkEvent::BridgeBack)
        {
            let event = link.next(Duration::from_secs(10)).expect("the order");
            seen.push(event);
        }

        // The stand-in controller in the join's domain.
        let ctl = create_node(&join_domain, "controller").unwrap();
        let state_in = services::state_service(&ctl, 1)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        let out = services::command_service(&ctl, "far")
            .unwrap()
            .publisher_builder()
            .initial_max_slice_len(3)
            .create()
            .unwrap();
        let notify = services::commands_ready_event(&ctl, 1)
            .unwrap()
            .notifier_builder()
            .create()
            .unwrap();
        let mut answered = 0;
        for tick in 0..3u64 {
            if tick > 0 {
                publish(tick, if tick == 2 { STATE_FLAG_END_OF_RUN } else { 0 });
            }
            let s = until("a state in the join's domain", || {
                state_in.receive().unwrap()
            });
            assert_eq!(s.user_header().tick, tick);
            assert_eq!(s.payload()[2].x, 2.0 + tick as f64);
            let mut c = out
                .loan_slice_uninit(3)
                .unwrap()
                .write_from_fn(|i| RobotCommand::parking(i as f64, 0.0, false));
            *c.user_header_mut() = CommandHeader::new(1, tick, 3, 7);
            c.send().unwrap();
            notify.notify().unwrap();
            let back = until("commands in the run's domain", || {
                commands.receive().unwrap()
            });
            let h = back.user_header();
            assert_eq!((h.epoch, h.tick, back.payload()[2].v), (1, tick, 2.0));
            assert_ne!(h.sent_at_ns, 7, "rewritten with this host's clock");
            answered += 1;
        }
        assert_eq!(answered, 3);
        until("the end seen", || {
            link.state
                .end_seen
                .load(std::sync::atomic::Ordering::Acquire)
                .then_some(())
        });
        assert_eq!(
            link.state
                .out_of_order
                .load(std::sync::atomic::Ordering::Acquire),
            0
        );
        let secret_file = bridge.secret_file().to_owned();
        bridge.stop("done");
        assert!(matches!(
            link.next(Duration::from_secs(10)),
            Some(LinkEvent::Order(Order::Stop { .. }))
        ));
        link.close();
        assert!(!secret_file.exists(), "the secret goes with the bridge");
    }
    for domain in [&run_domain, &join_domain] {
        fleet_protocol::node::release_domain_if_unused(domain);
        let left = fleet_protocol::domain::DomainFiles::of(domain).existing();
        assert!(left.is_empty(), "{domain}: {left:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

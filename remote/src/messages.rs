//! The JSON messages between a join and the bridge (the samples themselves travel as frames,
//! [`crate::frame`]).

use fleet_protocol::takeover::Takeover;
use serde::{Deserialize, Serialize};

/// A join's hello, the payload of its query on `fleet/R/join/<g>` (the join may not know R:
/// it asks `fleet/*/join/<g>` and learns R from the welcome).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct JoinHello {
    pub fleet_version: String,
    pub schema_version: u32,
    /// `0x` and 16 hex digits.
    pub layout_fingerprint: String,
    pub group: String,
    /// Random, per join process: tells a restarted join from the one before.
    pub join_id: String,
    pub host_name: String,
    /// The controller the join runs (`builtin` or its command), for the results.
    pub program: String,
}

/// The bridge's answer to an accepted hello.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JoinWelcome {
    pub run_id: String,
    pub group_index: usize,
    /// The group's robots (ascending ids): its command samples hold one command each.
    pub robots: Vec<usize>,
    /// Groups in the run (the services' settings depend on it).
    pub group_count: usize,
    /// Robots in the fleet (every state sample's length).
    pub robot_count: usize,
    /// The fleet description's JSON text, as the sim published it.
    pub description: String,
}

/// Bridge → join, on `fleet/R/g/<g>/order`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "order", rename_all = "kebab-case")]
pub enum Order {
    /// Start the group's controller under `epoch` with this frozen scenario.
    Start {
        epoch: u32,
        takeover: Takeover,
        scenario: String,
        sha256: String,
    },
    /// Start a standby of the group under `epoch` with this frozen scenario, beside the
    /// controller in charge, which hands over to it in the join's domain (a swap: the
    /// handover never crosses the link). `program`: the standby's program as JSON
    /// (`"builtin"` or its words), resolved on the join's host; `None`: the join's own.
    Standby {
        epoch: u32,
        scenario: String,
        sha256: String,
        #[serde(default)]
        program: Option<String>,
    },
    /// Kill the controller of `epoch` (hung, or replaced).
    Kill { epoch: u32 },
    /// The run is over or gave up: stop everything.
    Stop { reason: String },
}

/// Join → bridge, on `fleet/R/g/<g>/report`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "report", rename_all = "kebab-case")]
pub enum Report {
    /// The controller of `epoch` exited (not after the end of the run).
    Exited {
        epoch: u32,
        status: String,
        log_tail: String,
        /// The join has no controller now and waits for an epoch (false: a standby that
        /// exited while the controller in charge goes on).
        #[serde(default = "yes")]
        waiting: bool,
    },
    /// A frame arrived out of order (a link fault: over TCP it never should).
    OutOfOrder { count: u64 },
}

fn yes() -> bool {
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_and_reports_read_back() {
        let o = Order::Start {
            epoch: 3,
            takeover: Takeover::Rebuild,
            scenario: "x".into(),
            sha256: "ab".into(),
        };
        let text = serde_json::to_string(&o).unwrap();
        assert!(text.contains(r#""order":"start""#), "{text}");
        assert_eq!(serde_json::from_str::<Order>(&text).unwrap(), o);
        let r = Report::Exited {
            epoch: 3,
            status: "exit status: 1".into(),
            log_tail: "boom".into(),
            waiting: true,
        };
        let text = serde_json::to_string(&r).unwrap();
        assert_eq!(serde_json::from_str::<Report>(&text).unwrap(), r);
        assert!(serde_json::from_str::<Order>(r#"{"order":"dance"}"#).is_err());
    }
}

//! The fleet from the wire: the description the sim publishes once before tick 0 (history 1,
//! so a controller started at any time receives it), checked and resolved with this epoch's
//! settings into the controller's view ([`Fleet`]).

use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use fleet_protocol::description::{self, DescriptionError, RunFacts};
use fleet_protocol::scenario::{Overrides, ResolvedScenario};
use fleet_protocol::services::{self, Ipc, DESCRIPTION_SERVICE};
use fleet_protocol::shutdown;
use fleet_protocol::wire::check_wire;
use iceoryx2::node::Node;
use tracing::info;

use crate::fleet::Fleet;

/// How often the wait looks for the description (and for a stop signal).
const POLL: Duration = Duration::from_millis(5);
/// After this long without a description, say what the controller waits for.
const SAY_AFTER: Duration = Duration::from_secs(1);

/// Waits for the description and resolves it with `overrides`; `Err(signal)` inside `Ok` if
/// SIGINT or SIGTERM came first.
pub fn receive(node: &Node<Ipc>, overrides: &Overrides) -> Result<Result<Fleet, i32>> {
    let service = services::description_service(node)?;
    let subscriber = service
        .subscriber_builder()
        .create()
        .with_context(|| format!("{DESCRIPTION_SERVICE}: cannot create a subscriber"))?;
    let started = Instant::now();
    let mut said = false;
    loop {
        if let Some(signal) = shutdown::requested() {
            return Ok(Err(signal));
        }
        let sample = subscriber
            .receive()
            .with_context(|| format!("{DESCRIPTION_SERVICE}: receive failed"))?;
        if let Some(sample) = sample {
            let h = *sample.user_header();
            check_wire(h.schema_version, h.layout_fingerprint)?;
            let text = sample.payload();
            let text = &text[..(h.text_len as usize).min(text.len())];
            let fleet = match description::resolve(text, overrides) {
                Ok(fleet) => fleet,
                // This epoch's settings do not fit: bad input.
                Err(DescriptionError::Scenario(e)) => return Err(e.into()),
                Err(e) => return Err(e.into()),
            };
            let fleet = as_described(&fleet, description::run_facts(text)?)?;
            if fleet.robots.len() != h.robot_count as usize {
                bail!(
                    "the fleet description lists {} robots but its header says {}",
                    fleet.robots.len(),
                    h.robot_count
                );
            }
            return Ok(Ok(fleet));
        }
        if !said && started.elapsed() >= SAY_AFTER {
            info!("waiting for the sim's fleet description (is fleet-sim running in this domain?)");
            said = true;
        }
        std::thread::sleep(POLL);
    }
}

/// The controller's view of `fleet` (resolved with this epoch's settings), with what is the
/// run's rather than this epoch's as the sim described it (`described`, read from the
/// description's own fields): the referee's tolerances, and every group's `avoidance` — resolving
/// with this epoch's settings recomputes each over this controller's `[controller]` table,
/// which is wrong for the others: theirs are what their controllers ran at the start. Its
/// own group's is this epoch's ([`own_group_avoidance`], once the group is known).
fn as_described(fleet: &ResolvedScenario, described: RunFacts) -> Result<Fleet> {
    let same = described.groups.len() == fleet.groups.len()
        && described
            .groups
            .iter()
            .zip(&fleet.groups)
            .all(|(d, g)| d.name == g.name && d.robots == g.robots);
    if !same {
        bail!("the fleet description's groups are not the ones its scenario resolves to");
    }
    let mut view = Fleet::of(fleet);
    view.referee = described.referee;
    for (g, d) in view.groups.iter_mut().zip(&described.groups) {
        g.avoidance = d.avoidance;
    }
    Ok(view)
}

/// This controller's own group (index `own`) avoids as its resolved settings say (this
/// epoch's, a swap's included): the description's flag is the group's at the start of the run.
/// The other groups keep the description's (it is published once).
pub fn own_group_avoidance(fleet: &mut Fleet, own: usize) {
    if let Some(g) = fleet.groups.get_mut(own) {
        g.avoidance = fleet.avoidance.enabled;
    }
}

#[cfg(test)]
mod tests {
    use fleet_protocol::referee::Referee;
    use fleet_protocol::scenario;

    use super::*;

    /// The demo fleet in two groups: "careful" (robots 0-3) runs avoidance through its own
    /// settings, "careless" (the rest) does not.
    fn described() -> String {
        let demo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/demo.toml");
        let text = std::fs::read_to_string(demo).unwrap()
            + "\n[[controllers]]\nname = \"careful\"\nrobots = [\"0-3\"]\n\
               settings = { \"controller.avoidance.enabled\" = true }\n\
               [[controllers]]\nname = \"careless\"\nrobots = \"rest\"\n";
        let s = scenario::parse(&text, "test", "demo", &Overrides::default()).unwrap();
        assert_eq!(
            s.groups.iter().map(|g| g.avoidance).collect::<Vec<_>>(),
            [true, false]
        );
        description::to_json(&s)
    }

    /// The view of `text` a controller with the one setting `set` gets.
    fn view(text: &str, set: &str) -> Fleet {
        let own = Overrides {
            sets: vec![set.into()],
            ..Default::default()
        };
        let fleet = description::resolve(text.as_bytes(), &own).unwrap();
        let described = description::run_facts(text.as_bytes()).unwrap();
        as_described(&fleet, described).unwrap()
    }

    /// The careful group's controller resolves the description with its own settings (the
    /// avoidance on in its `[controller]`); the careless group still does not avoid, as the
    /// description says, so its robots are non-cooperative neighbours.
    #[test]
    fn other_groups_avoidance_is_the_descriptions_not_this_epochs_settings() {
        let fleet = view(&described(), "controller.avoidance.enabled=true");
        assert!(fleet.avoidance.enabled);
        let avoidance: Vec<_> = fleet.groups.iter().map(|g| g.avoidance).collect();
        assert_eq!(avoidance, [true, false]);
    }

    /// A swap turns the careless group's avoidance on, and another the careful one's off: each
    /// controller's own group avoids as its settings say, the other group as described.
    #[test]
    fn the_own_groups_avoidance_is_this_epochs_settings() {
        let text = described();
        let resolve = |set: &str, own: usize| {
            let mut fleet = view(&text, set);
            own_group_avoidance(&mut fleet, own);
            fleet.groups.iter().map(|g| g.avoidance).collect::<Vec<_>>()
        };
        assert_eq!(
            resolve("controller.avoidance.enabled=true", 1),
            [true, true],
            "careless swapped to avoidance: its own robots are cooperative to it"
        );
        assert_eq!(
            resolve("controller.avoidance.enabled=false", 0),
            [false, false],
            "careful swapped to no avoidance"
        );
    }

    /// A controller parks to its own tolerance, but the referee's is the run's: a swap's
    /// settings change how a controller drives, never how it is judged.
    #[test]
    fn the_referee_is_the_descriptions_whatever_this_epochs_tolerances() {
        let text = described();
        let fleet = view(&text, "controller.parking.position-tolerance=0.5");
        let described = description::resolve(text.as_bytes(), &Overrides::default()).unwrap();
        assert_eq!(fleet.parking.position_tolerance, 0.5);
        assert_eq!(fleet.referee, Referee::of(&described));
        assert_ne!(fleet.referee.position_tolerance, 0.5);
    }
}

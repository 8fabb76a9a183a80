//! This epoch's settings: the `[controller]` table of `--scenario FILE` (the epoch's frozen
//! copy under `fleet run`) and `--set controller.*`, laid over the fleet description.

use fleet_protocol::scenario::settings::check_swap_setting;
use fleet_protocol::scenario::{self, Overrides};

use crate::args::StandardArgs;
use crate::BadInput;

/// The overrides for [`fleet_protocol::description::resolve`]. The file is read and checked
/// whole first (its SHA-256 too, when given), before any node exists: a bad or edited file is
/// refused at once, with nothing started.
pub fn overrides(args: &StandardArgs) -> anyhow::Result<Overrides> {
    for set in &args.sets {
        if let Err(why) = check_swap_setting(set) {
            return Err(BadInput(format!(
                "--set {set}: a controller takes the fleet from the sim: {why}"
            ))
            .into());
        }
    }
    let Some(file) = &args.scenario else {
        return Ok(Overrides {
            sets: args.sets.clone(),
            ..Default::default()
        });
    };
    let check = Overrides {
        sets: args.sets.clone(),
        ..Default::default()
    };
    match &args.scenario_sha256 {
        Some(sha256) => scenario::load_fingerprinted(file, sha256, &check)?,
        None => scenario::load(file, &check)?,
    };
    Ok(Overrides {
        controller_from: Some(file.clone()),
        sets: args.sets.clone(),
        ..Default::default()
    })
}

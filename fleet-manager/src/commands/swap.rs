//! `fleet swap RUN`: hand a live run's control to a new controller process.

use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use fleet_protocol::node::create_node;
use fleet_protocol::services;
use fleet_protocol::wire::{get_text, put_text, SwapRequest, SCHEMA_VERSION, SWAP_TEXT_LEN};

use super::{BadInput, EXIT_FAILED};
use crate::cli::SwapArgs;
use crate::registry;

/// How long `fleet swap` waits for the manager's answer (it answers once the new controller
/// is in charge or has failed; the manager's own limit is the run's startup timeout).
const ANSWER_TIMEOUT: Duration = Duration::from_secs(120);

pub fn execute(args: &SwapArgs) -> Result<u8> {
    let runs = registry::live_runs();
    let Some(run) = runs.iter().find(|r| r.id == args.run) else {
        let known: Vec<&str> = runs.iter().map(|r| r.id.as_str()).collect();
        return Err(BadInput(format!(
            "no live run '{}' on this host (live runs: {}; `fleet list` shows them)",
            args.run,
            if known.is_empty() {
                "none".to_owned()
            } else {
                known.join(", ")
            }
        ))
        .into());
    };
    for set in &args.sets {
        if !set.contains('=') {
            return Err(BadInput(format!(
                "--set {set}: expected KEY=VALUE, e.g. controller.parking.k1=0.8"
            ))
            .into());
        }
    }
    let settings = match &args.scenario {
        Some(path) => Some(
            std::fs::canonicalize(path)
                .map_err(|e| BadInput(format!("--scenario {}: {e}", path.display())))?
                .display()
                .to_string(),
        ),
        None => None,
    };
    let mut request = SwapRequest {
        schema_version: SCHEMA_VERSION,
        settings_file_len: 0,
        sets_len: 0,
        _reserved: 0,
        settings_file: [0; SWAP_TEXT_LEN],
        sets: [0; SWAP_TEXT_LEN],
    };
    request.settings_file_len = put_text(
        &mut request.settings_file,
        settings.as_deref().unwrap_or(""),
    );
    request.sets_len = put_text(&mut request.sets, &args.sets.join("\n"));

    let node = create_node(&run.domain, &format!("fleet-swap-{}", std::process::id()))?;
    let client = services::swap_service(&node)?
        .client_builder()
        .create()
        .map_err(|e| anyhow!("{}: cannot create client: {e:?}", services::SWAP_SERVICE))?;
    let pending = client
        .send_copy(request)
        .map_err(|e| anyhow!("cannot send the swap request to run {}: {e:?}", run.id))?;
    let deadline = Instant::now() + ANSWER_TIMEOUT;
    loop {
        if let Some(reply) = pending
            .receive()
            .map_err(|e| anyhow!("waiting for the manager's answer: {e:?}"))?
        {
            let message = get_text(&reply.message, reply.message_len);
            if reply.ok == 1 {
                println!(
                    "run {}: controller epoch {} is in charge (was {}), from tick {}",
                    run.id, reply.to_epoch, reply.from_epoch, reply.at_tick
                );
                return Ok(0);
            }
            eprintln!(
                "fleet swap: the swap failed, epoch {} stays in charge: {message}",
                reply.from_epoch
            );
            return Ok(EXIT_FAILED);
        }
        if Instant::now() > deadline || fleet_protocol::shutdown::requested().is_some() {
            return Err(anyhow!(
                "no answer from run {} within {ANSWER_TIMEOUT:?}",
                run.id
            ));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

//! The manager's end of `fleet swap`: requests come over iceoryx2 request-response in the
//! run's domain; each is answered when the swap is done or has failed.

use anyhow::{Context, Result};
use fleet_protocol::scenario::ControllerProgram;
use fleet_protocol::services::{self, Ipc, SWAP_SERVICE};
use fleet_protocol::swap_verdict::SwapVerdict;
use fleet_protocol::wire::{
    get_text, put_message, SwapReply, SwapRequest, SCHEMA_VERSION, SWAP_TEXT_LEN,
};
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::node::Node;
use iceoryx2::port::server::Server;

pub type PendingReply = ActiveRequest<Ipc, SwapRequest, (), SwapReply, ()>;

pub struct SwapServer {
    server: Server<Ipc, SwapRequest, (), SwapReply, ()>,
}

/// A swap asked for on the command line.
pub struct SwapAsk {
    /// TOML text of a `[controller]` table to replace the run's (the client read the file).
    pub controller: Option<String>,
    pub sets: Vec<String>,
    /// The group to swap (`None`: the request names none, which only a one-group run takes).
    pub group: Option<String>,
    /// The program to swap to (`None`: the program of the epoch in charge), or why the
    /// request's `command` is not one (a refusal: bad input).
    pub program: Result<Option<ControllerProgram>, String>,
    pub reply: PendingReply,
}

impl SwapServer {
    pub fn open(node: &Node<Ipc>) -> Result<Self> {
        let server = services::swap_service(node, services::SwapEnd::Server)?
            .server_builder()
            .create()
            .with_context(|| format!("{SWAP_SERVICE}: cannot create server"))?;
        Ok(Self { server })
    }

    pub fn next(&self) -> Result<Option<SwapAsk>> {
        let Some(request) = self
            .server
            .receive()
            .with_context(|| format!("{SWAP_SERVICE}: receive failed"))?
        else {
            return Ok(None);
        };
        let r = *request.payload();
        let controller = get_text(&r.controller, r.controller_len);
        let sets = get_text(&r.sets, r.sets_len);
        let program = match r.command_len {
            0 => Ok(None),
            _ => ControllerProgram::from_json(&get_text(&r.command, r.command_len))
                .map(Some)
                .map_err(|e| format!("the swap's command: {e}")),
        };
        Ok(Some(SwapAsk {
            program,
            controller: (!controller.is_empty()).then_some(controller),
            sets: sets
                .lines()
                .filter(|l| !l.trim().is_empty())
                .map(str::to_owned)
                .collect(),
            group: r.group_name(),
            reply: request,
        }))
    }
}

/// Answers a swap request: the new controller is in charge (`ok`), or the swap failed.
pub fn answer(reply: PendingReply, ok: bool, from: u32, to: u32, at_tick: u64, message: &str) {
    let verdict = if ok {
        SwapVerdict::InCharge
    } else {
        SwapVerdict::Failed
    };
    send(reply, verdict, from, to, at_tick, message);
}

/// Refuses a swap request whose settings are bad (nothing was started).
pub fn refuse(reply: PendingReply, active: u32, why: &str) {
    send(reply, SwapVerdict::Refused, active, 0, 0, why);
}

fn send(
    reply: PendingReply,
    verdict: SwapVerdict,
    from: u32,
    to: u32,
    at_tick: u64,
    message: &str,
) {
    let mut r = SwapReply {
        schema_version: SCHEMA_VERSION,
        verdict: verdict.to_wire(),
        from_epoch: from,
        to_epoch: to,
        at_tick,
        message_len: 0,
        _reserved: 0,
        message: [0; SWAP_TEXT_LEN],
    };
    r.message_len = put_message(&mut r.message, message);
    let _ = reply.send_copy(r);
}

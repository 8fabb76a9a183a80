//! `[noise]` in the sim, as pure functions of the run's seed (each draw from its own
//! counter-based stream, [`fleet_protocol::rng::draws`]: one per purpose, robot and tick, so a
//! lockstep run is byte-identical run to run and one kind of noise never moves another's
//! draws). Where each is applied:
//!
//! - [`measurement`]: the state the controller receives (the state service); the sim keeps the
//!   true state for the referee, the CSV, the recording and the summary (`run_loop/parts.rs`);
//! - [`actuation`]: the commanded wheel speeds, fresh each control tick (`world.rs`);
//! - [`params`]: each robot's mass, wheel radius, grip and motor torque, once at world build
//!   (`world.rs`);
//! - [`link`]: the command latency and the dropped samples (`run_loop/apply.rs`).
//!
//! The start jitter is the scenario's (`fleet_protocol::scenario::jitter`).

pub mod actuation;
pub mod link;
pub mod measurement;
pub mod params;

pub use fleet_protocol::scenario::section::noise_stream as stream;

//! The contract between the fleet's processes.
//!
//! * [`wire`] — the `#[repr(C)]` payloads and headers that cross shared memory; [`layout`]
//!   the same as data, and the layout fingerprint that the headers carry.
//! * [`description`] — the fleet description the sim publishes for controllers (JSON).
//! * [`referee`] — when a robot's task is done, judged from the measured state.
//! * [`reference`] — the references of tracking tasks (cubic, spline, time scaling) and the
//!   check that they stay clear of walls and obstacles, before any controller starts.
//! * [`services`] — service names and the one function per service that opens it, so every
//!   process opens it with identical settings.
//! * [`domain`] — the iceoryx2 configuration that keeps one run's files apart from another's.
//! * [`scenario`] — the scenario file: its schema, validation and the resolved fleet.
//! * [`results`] — what a run writes (`summary.json`); [`results_file`] creates each file a
//!   run writes, never through a link.
//! * [`ranges`] — the allowed ranges of durations, counts and rates a user gives.
//! * [`registry`] — where the host's run registry lives.
//!
//! Nothing here runs: no threads, no loops, no physics ([`angle`] and [`reference`] are the
//! geometry every process agrees on).

pub mod angle;
pub mod atomic_file;
pub mod cli;
pub mod clock;
pub mod description;
pub mod domain;
pub mod event_kind;
pub mod group_set;
pub mod layout;
pub mod node;
pub mod process;
pub mod ranges;
pub mod referee;
pub mod reference;
pub mod registry;
pub mod results;
pub mod results_file;
pub mod rng;
pub mod scenario;
pub mod services;
pub mod shutdown;
pub mod sim_args;
pub mod swap_verdict;
pub mod takeover;
pub mod wire;

pub use scenario::{ResolvedScenario, ScenarioError};

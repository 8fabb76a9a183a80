//! The fleet's built-in controller, one implementation of `fleet-api`'s [`Controller`]
//! trait ([`builtin`]): control laws as pure library code ([`laws`]), the per-robot task
//! runner ([`task`]), collision avoidance ([`avoidance`]), and the process's command line
//! ([`cli`]). The API a controller implements and the runtime around it are the `fleet-api`
//! crate's; [`api`] names it as it was named before it moved there.
//!
//! [`Controller`]: fleet_api::Controller

/// The controller API, re-exported for controllers written against `fleet_controller::api`:
/// new ones depend on `fleet-api` alone.
pub use fleet_api as api;

pub mod avoidance;
pub mod builtin;
pub mod cli;
pub mod laws;
pub mod task;

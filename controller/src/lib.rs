//! The fleet's controller: the public API a controller implements ([`api`]: the
//! [`api::Controller`] trait and [`api::run`]), the runtime that does everything else a
//! controller process must (arguments, node, ports, epochs, handover, cleanup: [`runtime`]),
//! and the built-in controller behind that trait ([`builtin`]): control laws as pure library
//! code ([`laws`]) and the per-robot task runner ([`task`]).

pub mod api;
pub mod avoidance;
pub mod builtin;
pub mod cli;
pub mod laws;
pub mod runtime;
pub mod task;

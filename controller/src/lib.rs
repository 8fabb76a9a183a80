//! The fleet's controller: control laws as pure library code ([`laws`]), the per-robot task
//! runner ([`task`]) and, apart from them, the process's IPC loop ([`node`]).

pub mod cli;
pub mod laws;
pub mod node;
pub mod task;

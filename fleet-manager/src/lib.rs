//! The fleet manager: reads a scenario, gives the run its own iceoryx2 domain, starts the sim
//! and the controller as child processes, supervises them, and writes the run's results.

pub mod child_log;
pub mod cleanup;
pub mod cli;
pub mod commands;
pub mod embedded;
pub mod escape;
pub mod join_domains;
pub mod launch;
pub mod out_dir;
pub mod plot;
pub mod process_info;
pub mod progress;
pub mod registry;
pub mod report;
pub mod resources;
pub mod strays;
pub mod study;
pub mod supervise;

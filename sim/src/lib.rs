//! The fleet's physics process: a top-down rapier2d world ([`world`]) whose robots move only
//! through the forces of their wheels' contact patches ([`wheel`]), stepped at a fixed rate and
//! exchanging state and commands with a controller over iceoryx2 ([`exchange`], [`run_loop`]).

pub mod answer;
pub mod cli;
pub mod exchange;
pub mod guard;
pub mod heartbeat;
pub mod intake;
pub mod judge;
pub mod late;
pub mod noise;
pub mod physics_threads;
pub mod record;
pub mod reference;
pub mod run_loop;
pub mod summary;
pub mod timings;
pub mod view;
pub mod watchdog;
pub mod wheel;
pub mod world;

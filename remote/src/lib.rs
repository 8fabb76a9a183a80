//! A controller group on another host, over Zenoh: the frame of a relayed sample, the keys, the
//! Zenoh configurations of the bridge (inside `fleet run`) and of `fleet join`, the per-run
//! secret, and the relay threads of both sides.

pub mod bridge;
pub mod errors;
pub mod frame;
pub mod join;
pub mod keys;
pub mod messages;
pub mod relay_error;
pub mod secret;
pub mod zconfig;

#[cfg(test)]
mod loopback_tests;
#[cfg(test)]
mod relay_tests;

//! A controller group on another host, over Zenoh: the frame of a relayed sample, the keys, the
//! Zenoh configurations of the bridge (inside `fleet run`) and of `fleet join`, the per-run
//! secret, and the relay threads of both sides.

pub mod frame;
pub mod keys;
pub mod secret;
pub mod zconfig;

#[cfg(test)]
mod loopback_tests;

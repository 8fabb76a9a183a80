//! `fleet` through its binary, in one test binary (one link, not one per file): its command
//! line (`help`, `stress`'s flags) and `fleet plot` end to end (`plot`). Having an integration
//! test also makes cargo build `fleet` for the end-to-end tests in tests/.

mod help;
mod plot;
mod stress;

//! Studies: many lockstep runs of one scenario over settings and seeds (`fleet sweep`), and
//! the tables and pictures that compare them (`fleet sweep --collect`, `fleet compare`).

pub mod compare;
pub mod compare_studies;
pub mod metrics;
pub mod run_folder;
pub mod run_names;

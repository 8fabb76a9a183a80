//! Studies: many lockstep runs of one scenario over settings and seeds (`fleet sweep`), and
//! the tables and pictures that compare them (`fleet sweep --collect`, `fleet compare`).
//!
//! `file.rs` reads a study file (with `values.rs`: lists, ranges, seeds), `runs.rs` turns it
//! into runs (each resolved as `fleet run` will), `plan_file.rs` writes them as a plan,
//! `pool.rs` runs them, `run_folder.rs` reads what each left, `metrics.rs` names what is
//! measured, `table.rs` and `collect.rs` write the tables, and `plot/study_chart.rs` the
//! picture. `compare.rs` (runs) and `compare_studies.rs` (studies, cell by cell) are `fleet
//! compare`'s tables, `run_names.rs` its short unique names for runs.

pub mod collect;
pub mod compare;
pub mod compare_studies;
pub mod file;
pub mod metrics;
pub mod plan_file;
pub mod pool;
pub mod run_folder;
pub mod run_names;
pub mod runs;
pub mod table;
pub mod values;

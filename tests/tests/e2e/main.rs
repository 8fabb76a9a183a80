//! End-to-end tests through the real binaries, in one test binary (one link instead of one per
//! file: on 2 cores each extra binary linking iceoryx2 and foxglove costs build time).

mod avoidance;
mod bad_input;
mod bounded_files;
mod contacts;
mod controller_api;
mod controller_groups;
mod crowd_inputs;
mod crowds;
mod description;
mod determinism;
mod escapes;
mod f32_values;
mod failures;
mod faults;
mod groups;
mod half_made;
mod input_files;
mod isolation;
mod live;
mod one_binary;
mod out_links;
mod park;
mod pipeline;
mod programs;
mod ranges;
mod recording;
mod referee;
mod refusals;
mod remote;
mod stress;
mod summary_fields;
mod supervision;
mod supervision_fooled;
mod swap;
mod tracking;

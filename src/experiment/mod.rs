//! Stage 6, the experiment: what to run and running it.
//!
//! * [`scenario`]: scenario files, raw TOML validated once into typed `Scenario`s.
//! * [`toml_text`]: a scenario file's text: TOML errors as one line with their key, and floats
//!   TOML would read as another number.
//! * [`plan`]: the plan at work: commanded configurations, and the measurement set the
//!   measurement system makes of them (shared by the runner, synth and design).
//! * [`visible`]: plans the instrument can see: visible poses plans and visible ranges.
//! * [`expect`]: expectations (`[[expect]]`) and the summary figures they may name.
//! * [`external`]: a user's identifier behind a command line, run once per trial.
//! * [`program`]: a robot program from an identified model: target points through its
//!   inverse (`rig compensate`).
//! * [`runner`]: the Monte-Carlo trials of a scenario (truth, physics, measurement,
//!   identification, scores, the accuracy test), in parallel and in a fixed order.
//! * [`synth`]: purely kinematic synthetic problems that keep their ground truth.
//! * [`design`]: plan design from the Cramér–Rao bound.
//! * [`init`]: `rig init`: a scenario for a new robot (target, offset, instrument, plan),
//!   every choice commented in the file.
//! * [`render`]: what the camera sees in one trial, for `rig render`.
//! * [`seeds`]: per-trial seeds, the runner's random streams and the physics cache key.
//! * [`shard`]: which trials shard K of N of a run takes (`rig scenario --shard`).

pub mod configurations;
pub mod design;
pub mod expect;
pub mod external;
pub mod init;
pub mod payload_design;
pub mod plan;
pub mod program;
pub mod render;
pub mod runner;
pub mod scenario;
pub mod seeds;
pub mod select;
pub mod shard;
pub mod synth;
pub mod toml_text;
pub mod visible;

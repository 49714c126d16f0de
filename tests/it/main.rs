//! The rig's integration tests, gathered into one test binary so that the crate is linked once.
//! Each module tests one stage or command; `common` holds the helpers they share.

mod common;

mod accuracy;
mod any_robot;
mod approach;
mod bad_input;
mod camera;
mod cli;
mod compensate;
mod compensated;
mod deploy;
mod design;
mod docs;
mod expect;
mod external;
mod fuzz;
mod harden_cli;
mod harden_data;
mod harden_inputs;
mod harden_urdf;
mod held;
mod identify;
mod init;
mod line_numbers;
mod list_plan;
mod meshes;
mod nothing_lost;
mod payload;
mod payload_design;
mod payload_identify;
mod physics;
mod pose;
mod poses;
mod refine;
mod regression;
mod render;
mod report;
mod round_trip;
mod scenario;
mod select;
mod shard;
mod tracker_export;
mod undetermined;
mod upstream;
mod visible;

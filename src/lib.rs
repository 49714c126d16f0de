//! The rig: a virtual test rig for robot kinematic calibration.
//!
//! A nominal robot ([`robot::Robot`], read from URDF by [`urdf`]) is perturbed into a "true"
//! robot ([`perturb`]); measurements of its calibration points ([`measurement`], made by
//! [`synth`] or read from a user's CSV file) are given to the identifier ([`identify`], built on
//! the closed-form fits of [`fit`]), which recovers a CPC model ([`cpc`]); the result is scored
//! against the truth ([`score`]). `ARCHITECTURE.md` maps the modules and the data flow.
//!
//! Units are SI throughout (m, rad); millimetres and degrees appear only at the edges (the
//! command line in [`cli`], file formats that name their units).

pub mod camera;
pub mod check;
pub mod cli;
pub mod cpc;
pub mod design;
pub mod fit;
pub mod identify;
pub mod measurement;
pub mod nongeometric;
pub mod observe;
pub mod output;
pub mod perturb;
pub mod physics;
pub mod plate;
pub mod pose;
pub mod random;
pub mod refine;
pub mod report;
pub mod robot;
pub mod runner;
pub mod scenario;
pub mod scene;
pub mod score;
pub mod synth;
pub mod urdf;

pub use nalgebra;

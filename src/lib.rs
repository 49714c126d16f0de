//! The rig: a virtual test rig for robot kinematic calibration.
//!
//! The folders of `src/` are the stages of the pipeline, in the order data flows through them:
//!
//! 0. [`model`]: the robot ([`model::robot::Robot`], read from URDF by [`model::urdf`]) and the
//!    identifier's CPC model ([`model::cpc`]).
//! 1. [`truth`]: the nominal robot perturbed into the "true" one ([`truth::perturb`]) and its
//!    non-geometric error ([`truth::nongeometric`]), from seeded streams ([`truth::random`]).
//! 2. [`physics`]: the true robot simulated in Rapier, with backlash and compliance.
//! 3. [`measure`]: the virtual stereo camera measuring the calibration plates, and the
//!    measurement set ([`measure::measurement`]) made here or read from a user's CSV file.
//! 4. [`identify`]: the identifiers: the closed-form point method (Method-I) built on the fits
//!    of [`identify::fit`], the pose-based methods ([`identify::pose`]), the maximum-likelihood
//!    refinement ([`identify::refine`]) and the Cramér–Rao bound ([`identify::bound`]).
//! 5. [`score`]: the identified model scored against the truth.
//! 6. [`experiment`]: scenarios, the Monte-Carlo runner, synthetic problems, plan design.
//! 7. [`report`]: summaries, tables, plots and the report folder, written through
//!    [`report::output`] so that no file is lost.
//!
//! [`check`] holds what every boundary refuses: the sane range of every number read and the
//! bound on every count and file size; [`input`] is the one door through which every file a
//! user names is read (regular files only, their size and line lengths bounded); [`stop`] what a
//! stop (Ctrl-C, SIGTERM) undoes, and the lock that keeps it from tearing a commit; [`clock`]
//! what a piece of work costs in wall and CPU time (the commands it ran included).
//! `ARCHITECTURE.md` maps the modules and the data flow; `docs/MATH.md`
//! states the mathematics as implemented.
//!
//! Units are SI throughout (m, rad, s, kg); millimetres, degrees and pixels appear only at the
//! edges (the command line, file formats that name their units). The command line itself is the
//! `rig` binary's (`src/bin/rig/`); no library module parses flags.

pub mod check;
pub mod clock;
pub mod experiment;
pub mod identify;
pub mod input;
pub mod measure;
pub mod model;
pub mod physics;
pub mod report;
pub mod score;
pub mod stop;
pub mod truth;

pub use nalgebra;

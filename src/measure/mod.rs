//! Stage 3, measurement: the virtual stereo camera looking at the calibration plates, the laser
//! tracker measuring reflectors, and the
//! measurement set every identifier reads (made here or read from a user's CSV file).
//!
//! * [`camera`]: pinhole cameras and the stereo pair: projection, disk images, triangulation.
//! * [`plate`]: the nine-disk plate model and the rigid fit of a plate pose.
//! * [`scene`]: the robot's collision geometry for ray casts, the only place that sees parry.
//! * [`paper`]: the paper's measurement system, the defaults every camera, plate and noise
//!   starts from.
//! * [`tracker`]: the laser tracker: reflector centres in spherical coordinates, with covariance.
//! * [`instrument`]: the camera and the tracker behind one face, and what kind of target each
//!   measures.
//! * [`observe`]: the measurement system at work: visibility, observation models, plate poses.
//! * [`placement`]: where the robot stands in the measurement frame (given, or facing the
//!   instrument).
//! * [`picture`]: whole camera images of the posed robot, for people (`rig render`).
//! * [`render`]: the renderer of the `render` observation model and its settings: disk patches
//!   and their centroids.
//! * [`view`]: what an instrument makes of one target (its point, or why the view was lost),
//!   and the tallies of the views of each end.
//! * [`measurement`]: the measurement set and its CSV format.

pub mod camera;
pub mod instrument;
pub mod measurement;
pub mod observe;
pub mod paper;
pub mod picture;
pub mod placement;
pub mod plate;
pub mod render;
pub mod scene;
pub mod tracker;
pub mod view;

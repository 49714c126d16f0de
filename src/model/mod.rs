//! Stage 0, the model: what a robot is, in the rig's own types.
//!
//! * [`robot`]: the validated kinematic tree ([`robot::Robot`]) every stage reads.
//! * [`urdf`]: the URDF boundary, the only place that sees `urdf-rs` and `quick-xml`.
//! * [`base_frame`]: a calibrated robot in its own base frame, and its corrections to the nominal.
//! * [`coupling`]: joint couplings, the controller's joint values as the URDF's (and back).
//! * [`cpc`]: the identifier's CPC model, its forward kinematics and the exact conversion from
//!   and to a `Robot` (docs/MATH.md §1).
//! * [`geometry`]: the geometry helpers every stage shares (`R(b)`, a perpendicular basis,
//!   angles, lines).
//! * [`inverse`]: the inverse of a CPC model's geometry: the joint values that send targets to points.
//! * [`loads`]: static gravity loads on joints and links from the URDF inertials.
//! * [`mesh`]: mesh files (STL, OBJ, COLLADA) found (`package://`, `[packages]`,
//!   `ROS_PACKAGE_PATH`) and read into the robot's mesh shapes; the only place that sees
//!   `mesh-loader`.
//! * [`target`]: what is measured on a robot (targets as end links) and the default ends.

pub mod base_frame;
pub mod coupling;
pub mod cpc;
pub mod geometry;
pub mod inverse;
pub mod loads;
pub mod mesh;
pub mod payload;
pub mod robot;
pub mod target;
pub mod urdf;

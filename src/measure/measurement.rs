//! Measurements of calibration points, and the CSV file format that carries them.
//!
//! One row per measured point:
//!
//! ```text
//! group,sample,end,<one column per movable joint>,x,y,z[,qw,qx,qy,qz]
//! ```
//!
//! * `group`: the movable joint being calibrated by the row (it moves; joints after it stay
//!   fixed), or `test` for held-out rows.
//! * `sample`: a whole number naming the configuration within its group; rows of one
//!   configuration share it (and must share their joint values).
//! * `end`: the URDF link carrying the point.
//! * joint columns: joint values in URDF units (m, rad), named as in the URDF.
//! * `x,y,z`: the point in the measurement frame, metres.
//! * `qw,qx,qy,qz` (optional, all four or none): the plate's orientation in the measurement frame
//!   as a unit quaternion, for the pose-based methods.
//! * `cov_xx_m2,cov_xy_m2,cov_xz_m2,cov_yy_m2,cov_yz_m2,cov_zz_m2` (optional, all six or none): the
//!   point's covariance in m², for the weighted refinement.
//! * `gravity_x_mps2,gravity_y_mps2,gravity_z_mps2` (optional, all three or none, the same on
//!   every row): gravity in the measurement frame, m/s² (`0,0,-9.81` for a levelled
//!   instrument), its magnitude within [[`MIN_GRAVITY_MPS2`], [`MAX_GRAVITY_MPS2`]]. The
//!   compensated method takes its loads with it; without it, along −z of the robot's root.
//! * `approach_<joint>` (optional, one per movable joint, all or none): the sign of the final
//!   move of that joint into the sample's configuration, `-1`, `0` (not known, or never moved) or
//!   `1` (`+1` reads too), as a robot's motion log or the rig's physics knows it; rows of one
//!   sample must share it.
//!
//! Columns may come in any order; unknown columns are an error (so a misspelt joint is caught).
//! Every error names the file and the line (and the column or joint at fault).
//!
//! What a file must satisfy to be read (each refusal is a [`DataError`] naming file and line):
//!
//! * every number is finite and representable ([`crate::check::parse_f64`]: no `nan`, `inf`,
//!   `1e400`, nor `1e-400`, which would silently read as 0);
//! * `x`, `y`, `z` lie within ±[`crate::check::MAX_LENGTH_M`];
//! * every joint value lies within the joint's URDF limits widened on each side by
//!   [`JOINT_MARGIN`] (5 %) of the joint's range, so that encoder readings just past a limit
//!   still read; a continuous joint's value lies within ±[`crate::check::MAX_REVOLUTE_LIMIT_RAD`];
//! * the orientation is a unit quaternion (norm within 1e-6 of 1);
//! * the covariance is positive definite with every eigenvalue within
//!   [[`MIN_COVARIANCE_M2`], [`MAX_COVARIANCE_M2`]] = [1e-24, 1e2] m², that is a standard
//!   deviation from 1e-12 m to 10 m along every direction;
//! * there are at most [`crate::check::MAX_CSV_ROWS`] rows, no line is longer than
//!   [`crate::check::MAX_CSV_LINE_BYTES`] and a file is at most [`crate::check::MAX_CSV_BYTES`]
//!   (a file is opened by [`crate::input::open`]: a regular file only).
//!
//! The checks of the values are functions of their own ([`check_coordinate`],
//! [`check_joint_value`], [`check_orientation`], [`check_covariance`]), which
//! [`MeasurementSet::check_values`] applies to measurements made elsewhere (a shard's stored
//! ones), so that those are held to what a file is.
//!
//! Here: the set's types and the format's column names. In the submodules: reading a file
//! (`read`: the header, the rows, their gathering into samples), writing one (`write`), and the
//! checks of one value (`values`).

use nalgebra::{Matrix3, Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::check::escape;
use crate::input::InputError;
use crate::model::payload::Payload;
use crate::model::robot::names::{
    COVARIANCE_COLUMNS, FIXED_COLUMNS, GRAVITY_COLUMNS, ORIENTATION_COLUMNS,
};
use crate::model::robot::{ApproachSide, LinkIndex, Robot};

mod columns;
mod read;
pub mod units;
mod values;
mod write;

pub use read::ReadOptions;
pub use write::{COUPLING_COMMENT, FileFormat, Layout};

pub use values::{
    CovarianceError, JOINT_MARGIN, MAX_COVARIANCE_M2, MIN_COVARIANCE_M2, SampleValueError,
    ValueError, accepted_range, check_coordinate, check_covariance, check_gravity,
    check_joint_value, check_orientation,
};

/// Which calibration group a sample belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Group {
    /// Calibration of the movable joint with this configuration index.
    Joint(usize),
    /// Held out for testing.
    Test,
    /// Calibration at an arbitrary configuration (group `pose`): any joints may differ from
    /// the other samples'. Only the refining methods use these rows.
    Pose,
}

impl Group {
    /// The group's name in measurement files: the joint's name, `test` or `pose` (`#m` for a
    /// joint index `robot` does not have).
    pub fn name(self, robot: &Robot) -> String {
        match self {
            Group::Joint(m) if m < robot.dof() => robot.movable(m).name.clone(),
            Group::Joint(m) => format!("#{m}"),
            Group::Test => "test".to_string(),
            Group::Pose => "pose".to_string(),
        }
    }

    /// The group a measurement file names `name`: `test`, `pose` or a movable joint of `robot`.
    pub fn parse(name: &str, robot: &Robot) -> Option<Group> {
        match name {
            "test" => Some(Group::Test),
            "pose" => Some(Group::Pose),
            _ => robot.movable_index_by_name(name).map(Group::Joint),
        }
    }
}

/// One measured calibration point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointMeasurement {
    /// Link index (in the robot) of the end carrying the point.
    pub end: LinkIndex,
    /// The point in the measurement frame, metres.
    pub point_in_world: Point3<f64>,
    /// The plate's orientation in the measurement frame, when measured.
    pub world_from_plate_rotation: Option<UnitQuaternion<f64>>,
    /// The point's 3×3 covariance, m², when known (for weighted refinement).
    pub covariance_m2: Option<Matrix3<f64>>,
    /// Line of the file it came from (0 when made in memory).
    pub line: u64,
}

/// The true points of `ends` (link indices) at their poses `world_from_link`, plus N(0, σ²) per
/// coordinate with σ = `noise_m` drawn from `rng` (none drawn without it), each carrying the
/// covariance σ²·I (none when σ = 0). Three draws per end, in order.
pub fn point_measurements(
    ends: &[LinkIndex],
    world_from_link: &[nalgebra::Isometry3<f64>],
    noise_m: f64,
    mut rng: Option<&mut crate::truth::random::Rng>,
) -> Vec<PointMeasurement> {
    ends.iter()
        .map(|&e| {
            let n = match rng.as_deref_mut() {
                Some(r) => nalgebra::Vector3::from_fn(|_, _| crate::truth::random::normal(r)),
                None => nalgebra::Vector3::zeros(),
            };
            PointMeasurement {
                end: e,
                point_in_world: Point3::from(world_from_link[e].translation.vector + n * noise_m),
                world_from_plate_rotation: None,
                covariance_m2: point_covariance(noise_m),
                line: 0,
            }
        })
        .collect()
}

/// The covariance of a point measured with N(0, σ²) noise per coordinate, σ = `noise_m`: σ²·I,
/// none when σ = 0 (it would weigh nothing).
pub fn point_covariance(noise_m: f64) -> Option<Matrix3<f64>> {
    (noise_m > 0.0).then(|| Matrix3::identity() * noise_m.powi(2))
}

/// One configuration of the robot and the points measured there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub group: Group,
    /// The sample number within its group.
    pub id: u64,
    /// Joint values, one per movable joint, in configuration order.
    pub q: Vec<f64>,
    pub points: Vec<PointMeasurement>,
    /// Per movable joint, the side of its final move into `q`, when known.
    pub approach: Option<Vec<ApproachSide>>,
    /// The payload the robot carried when the sample was measured (none: unloaded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub payload: Option<Payload>,
}

impl Sample {
    /// The measurement of end `end` (a link index), if present.
    pub fn point_of(&self, end: LinkIndex) -> Option<&PointMeasurement> {
        self.points.iter().find(|p| p.end == end)
    }
}

/// A set of measurements for one robot.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MeasurementSet {
    pub samples: Vec<Sample>,
    /// Gravity in the measurement frame, m/s², when known (a levelled instrument's `−z`, or the
    /// rig's physics): the compensated method takes its loads with it.
    #[serde(default)]
    pub gravity_in_world: Option<Vector3<f64>>,
    /// The URDF joints whose values the file gave through a coupling (`--couple`): the
    /// identifiers' advice on a joint that moves with another takes them as stated.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub coupled_joints: Vec<String>,
}

/// Smallest magnitude of a stated gravity, m/s² (1: a unit vector is refused as a direction
/// given for the vector).
pub const MIN_GRAVITY_MPS2: f64 = 1.0 + 1e-6;
/// Largest magnitude of a stated gravity, m/s² (the physics's own bound).
pub const MAX_GRAVITY_MPS2: f64 = 100.0;

/// Why a measurement file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// The file could not be read ([`crate::input`]: not a regular file, too large, a line
    /// too long, or an I/O error; its text is in the message, not also exposed as a source).
    #[error(transparent)]
    Input(#[from] InputError),
    #[error("{}: header: {}", escape(source_name), escape(message))]
    Header {
        source_name: String,
        message: String,
    },
    #[error("{} line {line}: {}", escape(source_name), escape(message))]
    Row {
        source_name: String,
        line: u64,
        message: String,
    },
    #[error("{}: no measurement rows", escape(source_name))]
    Empty { source_name: String },
    #[error(
        "{} line {line}: more than {limit} rows: a measurement file may hold at most {limit} rows",
        escape(source_name)
    )]
    TooManyRows {
        source_name: String,
        line: u64,
        limit: usize,
    },
    #[error("cannot write measurements: {}", escape(.0))]
    Write(String),
}

impl MeasurementSet {
    /// Whether every point carries an orientation.
    pub fn has_orientation(&self) -> bool {
        self.samples
            .iter()
            .flat_map(|s| &s.points)
            .all(|p| p.world_from_plate_rotation.is_some())
    }

    /// Samples of one group.
    pub fn group(&self, group: Group) -> impl Iterator<Item = &Sample> {
        self.samples.iter().filter(move |s| s.group == group)
    }

    /// The set without its held-out (`test`) samples: what an identifier other than the rig's
    /// own is given, so that it cannot fit the rows it is scored on.
    pub fn calibration_only(&self) -> MeasurementSet {
        MeasurementSet {
            samples: (self.samples.iter())
                .filter(|s| s.group != Group::Test)
                .cloned()
                .collect(),
            gravity_in_world: self.gravity_in_world,
            coupled_joints: self.coupled_joints.clone(),
        }
    }

    /// Whether every sample carries its approach directions.
    pub fn has_approach(&self) -> bool {
        self.samples.iter().all(|s| s.approach.is_some())
    }

    /// Gives every point the covariance `covariance` says of it (m², from its position and
    /// orientation in the measurement frame: an instrument's noise model, or why it has none),
    /// each checked by [`check_covariance`]. Refused when a point has one already (the file's
    /// own `cov_*_m2`), has none, or a computed one is out of range, naming the row
    /// (`source_name`, its line).
    pub fn assign_covariances(
        &mut self,
        source_name: &str,
        covariance: impl Fn(&PointMeasurement) -> Result<Matrix3<f64>, String>,
    ) -> Result<(), DataError> {
        for p in self.samples.iter_mut().flat_map(|s| s.points.iter_mut()) {
            let err = |message: String| DataError::Row {
                source_name: source_name.to_string(),
                line: p.line,
                message,
            };
            if p.covariance_m2.is_some() {
                return Err(err("the file states its own covariances (cov_*_m2): give them or an instrument's noise, not both".to_string()));
            }
            let c = covariance(p).map_err(err)?;
            check_covariance(&c).map_err(|e| {
                err(format!(
                    "the instrument's noise gives this point a covariance that cannot be used: {e}"
                ))
            })?;
            p.covariance_m2 = Some(c);
        }
        Ok(())
    }

    /// Whether every point carries a covariance.
    pub fn has_covariance(&self) -> bool {
        self.samples
            .iter()
            .flat_map(|s| &s.points)
            .all(|p| p.covariance_m2.is_some())
    }
}

/// The name of movable joint `joint`'s approach column.
fn approach_column(joint: &str) -> String {
    format!("approach_{joint}")
}

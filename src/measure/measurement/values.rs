//! The range of every value of a measurement, checked once: by the reader of a measurement file
//! for each row (which adds the file and the line to the refusal), and by
//! [`MeasurementSet::check_values`] for measurements made elsewhere (a shard's stored ones,
//! which the refusal names by group, sample and end).
//!
//! * `x`, `y`, `z` within ±[`crate::check::MAX_LENGTH_M`] ([`check_coordinate`]);
//! * a joint value within its [`accepted_range`] ([`check_joint_value`]);
//! * a plate orientation a unit quaternion ([`check_orientation`]);
//! * a covariance symmetric positive definite, its eigenvalues within
//!   [[`MIN_COVARIANCE_M2`], [`MAX_COVARIANCE_M2`]] ([`check_covariance`]);
//! * a stated gravity finite, of magnitude within [[`MIN_GRAVITY_MPS2`], [`MAX_GRAVITY_MPS2`]]
//!   m/s² ([`check_gravity`]);
//! * (made elsewhere) approach signs −1, 0 or 1, and no number too small to be written in a file
//!   and read back (subnormal), which the file's reader refuses as it parses.

use nalgebra::{Matrix3, Quaternion, Vector3};

use super::{
    MAX_GRAVITY_MPS2, MIN_GRAVITY_MPS2, MeasurementSet, ORIENTATION_COLUMNS, PointMeasurement,
};
use crate::check::{self, given, show};
use crate::model::robot::{JointRange, LinkIndex, Robot};

/// How far past its URDF limits a joint value may read, as a fraction of the joint's range on
/// each side (encoders and commanded values may overshoot a limit slightly; a value further out
/// is a wrong column or unit).
pub const JOINT_MARGIN: f64 = 0.05;
/// Smallest eigenvalue of a point covariance, m² (a standard deviation of 1e-12 m).
pub const MIN_COVARIANCE_M2: f64 = 1e-24;
/// Largest eigenvalue of a point covariance, m² (a standard deviation of 10 m).
pub const MAX_COVARIANCE_M2: f64 = 1e2;

/// The range a measured value of movable joint `joint` must lie in: its limits widened by
/// [`JOINT_MARGIN`] of its range each side, or ±[`check::MAX_REVOLUTE_LIMIT_RAD`] for a
/// continuous joint.
pub fn accepted_range(joint: &crate::model::robot::Joint) -> JointRange {
    match joint.kind.limits() {
        None => JointRange::new(
            -check::MAX_REVOLUTE_LIMIT_RAD,
            check::MAX_REVOLUTE_LIMIT_RAD,
        ),
        Some(l) => {
            let margin = JOINT_MARGIN * l.range.span();
            JointRange::new(l.range.lower - margin, l.range.upper + margin)
        }
    }
}

/// A point covariance that cannot be used (eigenvalues in m²).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CovarianceError {
    #[error("covariance (cov_*_m2) is not finite")]
    NotFinite,
    #[error("covariance (cov_*_m2) is not symmetric")]
    NotSymmetric,
    #[error(
        "covariance (cov_*_m2) is not positive definite (eigenvalues {} .. {} m²)",
        show(*.lowest),
        show(*.highest)
    )]
    NotPositiveDefinite { lowest: f64, highest: f64 },
    #[error(
        "covariance (cov_*_m2) has eigenvalues {} .. {} m², outside [{}, {}] m² (a standard deviation from 1e-12 m to 10 m)",
        show(*.lowest),
        show(*.highest),
        show(MIN_COVARIANCE_M2),
        show(MAX_COVARIANCE_M2)
    )]
    OutOfRange { lowest: f64, highest: f64 },
}

/// Checks a point covariance (m²): finite, symmetric, positive definite, every eigenvalue
/// within [[`MIN_COVARIANCE_M2`], [`MAX_COVARIANCE_M2`]]. Returns its smallest and largest
/// eigenvalues; the error says what is wrong.
pub fn check_covariance(cov: &Matrix3<f64>) -> Result<(f64, f64), CovarianceError> {
    if cov.iter().any(|v| !v.is_finite()) {
        return Err(CovarianceError::NotFinite);
    }
    let scale = cov.amax();
    if (cov - cov.transpose()).amax() > 1e-12 * scale {
        return Err(CovarianceError::NotSymmetric);
    }
    let eigen = cov.symmetric_eigenvalues();
    let (lowest, highest) = (eigen.min(), eigen.max());
    if lowest <= 0.0 {
        return Err(CovarianceError::NotPositiveDefinite { lowest, highest });
    }
    if lowest < MIN_COVARIANCE_M2 || highest > MAX_COVARIANCE_M2 {
        return Err(CovarianceError::OutOfRange { lowest, highest });
    }
    Ok((lowest, highest))
}

/// A measured value out of the range the rig reads: what a measurement file's reader refuses of
/// a row's numbers (it adds the file and the line), and what [`MeasurementSet::check_values`]
/// refuses of measurements made elsewhere (a shard's stored ones).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValueError {
    #[error(
        "column '{column}' = {} m is outside ±{} m, the largest coordinate the rig reads (check::MAX_LENGTH_M)",
        given(*.value),
        show(check::MAX_LENGTH_M)
    )]
    Coordinate { column: &'static str, value: f64 },
    #[error("joint '{joint}' = {} {unit} is outside the joint's range ({rule})", given(*.value))]
    Joint {
        joint: String,
        value: f64,
        unit: &'static str,
        /// The joint's limits and the range accepted.
        rule: String,
    },
    #[error(
        "orientation (qw, qx, qy, qz) is not a unit quaternion (norm {})",
        show(*.norm)
    )]
    Orientation { norm: f64 },
    #[error(transparent)]
    Covariance(#[from] CovarianceError),
    #[error(
        "gravity (gravity_*_mps2) has magnitude {} m/s², outside [1, {}] m/s²{}",
        given(*.magnitude),
        show(MAX_GRAVITY_MPS2),
        if (*.magnitude - 1.0).abs() <= 1e-3 {
            ": a unit vector is a direction, and the columns take gravity in m/s² (0,0,-9.81 for a levelled instrument)"
        } else {
            ""
        }
    )]
    Gravity { magnitude: f64 },
    /// A value no measurement file can hold: a non-zero number below the smallest normal
    /// double, which [`check::parse_f64`] refuses to read.
    #[error(
        "{what} = {value:e} is too small to write in a measurement file (it would not read back)"
    )]
    Subnormal { what: String, value: f64 },
}

/// Refuses a value of `what` (a column or joint) that is finite but too small to read back
/// from a measurement file (subnormal).
fn check_representable(what: impl Fn() -> String, value: f64) -> Result<(), ValueError> {
    if value.is_subnormal() {
        return Err(ValueError::Subnormal {
            what: what(),
            value,
        });
    }
    Ok(())
}

/// The names of the point's coordinates, as the file's columns.
pub(super) const POINT_COLUMNS: [&str; 3] = ["x", "y", "z"];

/// Checks coordinate `axis` (0, 1, 2: `x`, `y`, `z`) of a point, metres: finite and within
/// ±[`check::MAX_LENGTH_M`].
pub fn check_coordinate(axis: usize, value: f64) -> Result<(), ValueError> {
    if check::within(value, -check::MAX_LENGTH_M, check::MAX_LENGTH_M) {
        return Ok(());
    }
    Err(ValueError::Coordinate {
        column: POINT_COLUMNS[axis.min(2)],
        value,
    })
}

/// Checks a value of movable joint `m` of `robot` (URDF units): finite and within its
/// [`accepted_range`].
pub fn check_joint_value(robot: &Robot, m: usize, value: f64) -> Result<(), ValueError> {
    let joint = robot.movable(m);
    let JointRange {
        lower: lo,
        upper: hi,
    } = accepted_range(joint);
    if check::within(value, lo, hi) {
        return Ok(());
    }
    let unit = if joint.kind.is_rotary() { "rad" } else { "m" };
    // A value far outside that fits once read as degrees or millimetres was likely given in them.
    let (factor, suffix, unit_name) = match joint.kind.is_rotary() {
        true => (1f64.to_radians(), "deg", "degrees"),
        false => (1e-3, "mm", "millimetres"),
    };
    let far = value.abs() > 3.0 * lo.abs().max(hi.abs());
    let fits_as = if far && check::within(value * factor, lo, hi) {
        format!(
            "; in {unit_name} it would fit: name the column '{}_{suffix}'",
            joint.name
        )
    } else {
        String::new()
    };
    let rule = match joint.kind.limits() {
        None => format!(
            "continuous: a value within ±{} {unit} (check::MAX_REVOLUTE_LIMIT_RAD)",
            show(hi)
        ),
        Some(l) => format!(
            "limits [{}, {}] {unit}, widened by 5 % of the range: [{}, {}] {unit}",
            show(l.range.lower),
            show(l.range.upper),
            show(lo),
            show(hi)
        ),
    } + &fits_as;
    Err(ValueError::Joint {
        joint: joint.name.clone(),
        value,
        unit,
        rule,
    })
}

/// Checks a plate orientation: a unit quaternion (norm within 1e-6 of 1).
pub fn check_orientation(quaternion: &Quaternion<f64>) -> Result<(), ValueError> {
    let norm = quaternion.norm();
    if (norm - 1.0).abs() > 1e-6 || !norm.is_finite() {
        return Err(ValueError::Orientation { norm });
    }
    Ok(())
}

/// Checks a stated gravity (m/s², in the measurement frame): finite, its magnitude within
/// [[`MIN_GRAVITY_MPS2`], [`MAX_GRAVITY_MPS2`]].
pub fn check_gravity(gravity: &Vector3<f64>) -> Result<(), ValueError> {
    let magnitude = gravity.norm();
    if check::within(magnitude, MIN_GRAVITY_MPS2, MAX_GRAVITY_MPS2) {
        return Ok(());
    }
    Err(ValueError::Gravity { magnitude })
}

/// Checks the values of a point made elsewhere as a file's row is read: its coordinates
/// ([`check_coordinate`]), orientation ([`check_orientation`]) and covariance
/// ([`check_covariance`]), and that none is too small to read back.
fn check_point(p: &PointMeasurement) -> Result<(), ValueError> {
    for (k, column) in POINT_COLUMNS.iter().enumerate() {
        check_coordinate(k, p.point_in_world[k])?;
        check_representable(|| format!("column '{column}'"), p.point_in_world[k])?;
    }
    if let Some(r) = &p.world_from_plate_rotation {
        check_orientation(r.quaternion())?;
        for (v, column) in [r.w, r.i, r.j, r.k].into_iter().zip(ORIENTATION_COLUMNS) {
            check_representable(|| format!("column '{column}'"), v)?;
        }
    }
    if let Some(c) = &p.covariance_m2 {
        check_covariance(c)?;
        for &v in c.iter() {
            check_representable(|| "a covariance (cov_*_m2)".to_string(), v)?;
        }
    }
    Ok(())
}

/// A sample's value out of range ([`MeasurementSet::check_values`]), named by its group, its
/// number and the end whose point holds it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("sample {sample} of group '{group}'{}: {error}", .end.as_ref().map(|e| format!(", end '{e}'")).unwrap_or_default())]
pub struct SampleValueError {
    pub group: String,
    pub sample: u64,
    pub end: Option<String>,
    pub error: ValueError,
}

impl MeasurementSet {
    /// Checks every value as the reader of a file checks a row's (for measurements made
    /// elsewhere: a shard's stored ones): joint values ([`check_joint_value`]), points
    /// ([`check_coordinate`]), orientations ([`check_orientation`]), covariances
    /// ([`check_covariance`]) and approach signs (−1, 0, 1), and no number too small to read
    /// back from a file (subnormal). Every sample must have one value per movable joint of
    /// `robot` and its points ends that are links of `robot`
    /// ([`crate::identify::checks::check_rows`] says so of any set).
    pub fn check_values(&self, robot: &Robot) -> Result<(), Box<SampleValueError>> {
        if let (Some(g), Some(s)) = (&self.gravity_in_world, self.samples.first()) {
            let error = check_gravity(g)
                .and_then(|()| {
                    (g.iter()).try_for_each(|&v| check_representable(|| "gravity".into(), v))
                })
                .map_err(|error| SampleValueError {
                    group: s.group.name(robot),
                    sample: s.id,
                    end: None,
                    error,
                });
            error.map_err(Box::new)?;
        }
        for s in &self.samples {
            let at = |end: Option<LinkIndex>, error: ValueError| {
                Box::new(SampleValueError {
                    group: s.group.name(robot),
                    sample: s.id,
                    end: end.map(|e| {
                        robot
                            .try_link(e)
                            .map_or(format!("#{e}"), |l| l.name.clone())
                    }),
                    error,
                })
            };
            let names = robot.movable_names();
            for (m, &v) in s.q.iter().enumerate().take(robot.dof()) {
                check_joint_value(robot, m, v)
                    .and_then(|()| check_representable(|| format!("joint '{}'", names[m]), v))
                    .map_err(|e| at(None, e))?;
            }
            for p in &s.points {
                check_point(p).map_err(|e| at(Some(p.end), e))?;
            }
        }
        Ok(())
    }
}

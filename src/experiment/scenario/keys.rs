//! The errors of one scenario file's keys and the checks every section shares: a number's
//! range, a noise, a pose in user units, a movable joint's name ([`Keys`]).

use nalgebra::Isometry3;

use super::error::ScenarioError;
use crate::check::{self, given, show};
use crate::model::robot::Robot;

/// Makes the errors of one scenario file's keys.
pub(super) struct Keys<'a> {
    pub(super) file: &'a str,
}

impl Keys<'_> {
    pub(super) fn error(&self, key: &str, message: String) -> ScenarioError {
        ScenarioError::Key {
            file: self.file.to_string(),
            key: key.to_string(),
            message,
        }
    }

    pub(super) fn non_negative(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.error(
                key,
                format!("must be a finite, non-negative number (got {})", given(v)),
            ))
        }
    }

    pub(super) fn positive(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.error(key, format!("must be a positive number (got {})", given(v))))
        }
    }

    pub(super) fn bounded(
        &self,
        key: &str,
        v: f64,
        lo: f64,
        hi: f64,
    ) -> Result<f64, ScenarioError> {
        if check::within(v, lo, hi) {
            Ok(v)
        } else {
            Err(self.error(
                key,
                format!(
                    "must be a number from {} to {} (got {})",
                    show(lo),
                    show(hi),
                    given(v)
                ),
            ))
        }
    }

    /// A noise is 0 (none) or large enough that its covariance is representable.
    pub(super) fn noise(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ScenarioError> {
        if v == 0.0 {
            return Ok(0.0);
        }
        if check::within(v, lo, hi) {
            return Ok(v);
        }
        Err(self.error(
            key,
            format!(
                "must be 0 or a number from {} to {} (got {})",
                show(lo),
                show(hi),
                given(v)
            ),
        ))
    }

    /// A pose given as a URDF origin in user units (`xyz` mm, `rpy` degrees, each with its key),
    /// every value within ±10 km or ±360°.
    pub(super) fn pose(
        &self,
        (xyz_key, xyz): (&str, [f64; 3]),
        (rpy_key, rpy): (&str, [f64; 3]),
    ) -> Result<Isometry3<f64>, ScenarioError> {
        let max_mm = check::MAX_LENGTH_M * 1e3;
        for v in xyz {
            self.bounded(xyz_key, v, -max_mm, max_mm)?;
        }
        for v in rpy {
            self.bounded(rpy_key, v, -360.0, 360.0)?;
        }
        Ok(crate::model::geometry::pose_from_xyz_rpy(
            xyz.map(|v| v * 1e-3),
            rpy.map(f64::to_radians),
        ))
    }

    /// Refuses a name under `prefix` (`plan.joints`) that is not a movable joint of `robot`.
    pub(super) fn movable_names<'n>(
        &self,
        prefix: &str,
        names: impl IntoIterator<Item = &'n String>,
        robot: &Robot,
    ) -> Result<(), ScenarioError> {
        for name in names {
            if robot.movable_index_by_name(name).is_none() {
                return Err(self.error(
                    &format!("{prefix}.{name}"),
                    format!(
                        "'{name}' is not a movable joint of '{}' ({})",
                        robot.name(),
                        robot.movable_names().join(", ")
                    ),
                ));
            }
        }
        Ok(())
    }
}

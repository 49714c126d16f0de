//! Writing a measurement set in the format of [`crate::measure::measurement`]: the header, then
//! one row per measured point, with the orientation, covariance and approach columns when every
//! point (sample) has them, and the gravity columns when the set states it. A value that is not finite is refused rather than written.

use std::io::Write;

use super::{
    COVARIANCE_COLUMNS, DataError, GRAVITY_COLUMNS, MeasurementSet, ORIENTATION_COLUMNS,
    PointMeasurement, Sample, approach_column,
};
use crate::model::robot::Robot;

/// The optional column groups a written file has.
#[derive(Debug, Clone, Copy)]
struct Optional {
    orientation: bool,
    covariance: bool,
    approach: bool,
    /// Gravity in the measurement frame, m/s², on every row.
    gravity: Option<nalgebra::Vector3<f64>>,
}

impl MeasurementSet {
    /// Writes the set in the CSV format (orientation and covariance columns when every point
    /// has them, approach columns when every sample has them). Refuses a non-finite value
    /// rather than write it.
    pub fn write_csv(&self, writer: impl Write, robot: &Robot) -> Result<(), DataError> {
        let err = |e: csv::Error| DataError::Write(e.to_string());
        let any = !self.samples.is_empty();
        let optional = Optional {
            orientation: any && self.has_orientation(),
            covariance: any && self.has_covariance(),
            approach: any && self.has_approach(),
            gravity: self.gravity_in_world,
        };
        let mut w = csv::Writer::from_writer(writer);
        w.write_record(header(robot, optional)).map_err(err)?;
        for s in &self.samples {
            let group = s.group.name(robot);
            for p in &s.points {
                w.write_record(row(robot, s, &group, p, optional)?)
                    .map_err(err)?;
            }
        }
        w.flush().map_err(|e| DataError::Write(e.to_string()))?;
        Ok(())
    }
}

/// The header: the fixed columns, the joints of `robot`, the point, and the optional groups.
fn header(robot: &Robot, optional: Optional) -> Vec<String> {
    let mut header: Vec<String> = vec!["group".into(), "sample".into(), "end".into()];
    header.extend(robot.movable_names().iter().map(|s| s.to_string()));
    header.extend(["x", "y", "z"].map(String::from));
    if optional.orientation {
        header.extend(ORIENTATION_COLUMNS.map(String::from));
    }
    if optional.covariance {
        header.extend(COVARIANCE_COLUMNS.map(String::from));
    }
    if optional.gravity.is_some() {
        header.extend(GRAVITY_COLUMNS.map(String::from));
    }
    if optional.approach {
        header.extend(robot.movable_names().iter().map(|n| approach_column(n)));
    }
    header
}

/// The row of point `p` of sample `s` (of the group named `group`), or the refusal of a value
/// that is not finite.
fn row(
    robot: &Robot,
    s: &Sample,
    group: &str,
    p: &PointMeasurement,
    optional: Optional,
) -> Result<Vec<String>, DataError> {
    let end = &robot.link(p.end).name;
    let finite = s.q.iter().all(|v| v.is_finite())
        && p.point_in_world.iter().all(|v| v.is_finite())
        && p.world_from_plate_rotation
            .is_none_or(|r| r.coords.iter().all(|v| v.is_finite()))
        && p.covariance_m2
            .is_none_or(|c| c.iter().all(|v| v.is_finite()))
        && optional
            .gravity
            .is_none_or(|g| g.iter().all(|v| v.is_finite()));
    if !finite {
        return Err(DataError::Write(format!(
            "sample {} of group '{group}', end '{end}': a value is not finite",
            s.id
        )));
    }
    let mut row = vec![group.to_string(), s.id.to_string(), end.clone()];
    row.extend(s.q.iter().map(|v| v.to_string()));
    row.extend(p.point_in_world.coords.iter().map(|v| v.to_string()));
    if let (true, Some(r)) = (optional.orientation, p.world_from_plate_rotation) {
        row.extend([r.w, r.i, r.j, r.k].iter().map(|v| v.to_string()));
    }
    if let (true, Some(c)) = (optional.covariance, p.covariance_m2) {
        let upper = [
            c[(0, 0)],
            c[(0, 1)],
            c[(0, 2)],
            c[(1, 1)],
            c[(1, 2)],
            c[(2, 2)],
        ];
        row.extend(upper.iter().map(|v| v.to_string()));
    }
    if let Some(g) = optional.gravity {
        row.extend(g.iter().map(|v| v.to_string()));
    }
    if let (true, Some(a)) = (optional.approach, &s.approach) {
        row.extend(a.iter().map(|side| side.as_i8().to_string()));
    }
    Ok(row)
}

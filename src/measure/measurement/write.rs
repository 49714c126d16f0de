//! Writing a measurement set in the format of [`crate::measure::measurement`]: the header, then
//! one row per measured point, with the orientation, covariance and approach columns when every
//! point (sample) has them, the gravity columns when the set states it, and the payload columns
//! when a sample carries one; or, in a
//! [`FileFormat`] of the user's, the wide layout (one row per sample, positions only), points in
//! mm and joints in degrees (mm), the joint values the controller's through the couplings (each
//! stated in a comment line first). A value that is not finite is refused rather than written.

use std::io::Write;

use super::{
    COVARIANCE_COLUMNS, DataError, GRAVITY_COLUMNS, MeasurementSet, ORIENTATION_COLUMNS,
    PointMeasurement, Sample, approach_column,
};
use crate::model::coupling::Couplings;
use crate::model::robot::{LinkIndex, Motion, Robot};

/// The start of the comment line that states one of a written file's couplings.
pub const COUPLING_COMMENT: &str = "# coupling:";

/// How the points of a file are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layout {
    /// One row per measured point (`end`, `x`, `y`, `z`).
    #[default]
    Long,
    /// One row per sample, `END_x`, `END_y`, `END_z` per end, as tracker software exports:
    /// positions only (a set with orientations is refused; covariances are not written).
    Wide,
}

/// The form a written file takes: layout, units and the controller's joint values.
#[derive(Debug, Clone, Default)]
pub struct FileFormat {
    pub layout: Layout,
    /// Points in millimetres (`x_mm`), revolute joints in degrees and prismatic ones in
    /// millimetres (`NAME_deg`, `NAME_mm`); otherwise SI.
    pub millimetres_degrees: bool,
    /// The joint values written are the file's (the controller's) of these couplings.
    pub couplings: Couplings,
}

/// The optional column groups a written file has.
#[derive(Debug, Clone, Copy)]
struct Optional {
    orientation: bool,
    covariance: bool,
    approach: bool,
    /// Gravity in the measurement frame, m/s², on every row.
    gravity: Option<nalgebra::Vector3<f64>>,
    /// Whether some sample carries a payload (then every row states its own, 0 kg unloaded).
    payload: bool,
}

impl MeasurementSet {
    /// Writes the set in the CSV format (orientation and covariance columns when every point
    /// has them, approach columns when every sample has them). Refuses a non-finite value
    /// rather than write it.
    pub fn write_csv(&self, writer: impl Write, robot: &Robot) -> Result<(), DataError> {
        self.write_csv_as(writer, robot, &FileFormat::default())
    }

    /// Writes the set in `format`. Through couplings, the file starts with one comment line per
    /// coupling, `# coupling: joint_3 = joint_3 + joint_2` (what `--couple` reads back), so
    /// that whoever reads the file knows its joint values are the controller's.
    pub fn write_csv_as(
        &self,
        mut writer: impl Write,
        robot: &Robot,
        format: &FileFormat,
    ) -> Result<(), DataError> {
        if self
            .gravity_in_world
            .is_some_and(|g| g.iter().any(|v| !v.is_finite()))
        {
            return Err(DataError::Write(
                "the stated gravity is not finite".to_string(),
            ));
        }
        for text in format.couplings.texts() {
            writeln!(writer, "{COUPLING_COMMENT} {text}")
                .map_err(|e| DataError::Write(e.to_string()))?;
        }
        if format.layout == Layout::Wide {
            return self.write_wide(writer, robot, format);
        }
        let err = |e: csv::Error| DataError::Write(e.to_string());
        let any = !self.samples.is_empty();
        let optional = Optional {
            orientation: any && self.has_orientation(),
            covariance: any && self.has_covariance(),
            approach: any && self.has_approach(),
            gravity: self.gravity_in_world,
            payload: self.samples.iter().any(|s| s.payload.is_some()),
        };
        let mut w = csv::Writer::from_writer(writer);
        w.write_record(header(robot, optional, format))
            .map_err(err)?;
        for s in &self.samples {
            let group = s.group.name(robot);
            for p in &s.points {
                w.write_record(row(robot, s, &group, p, optional, format)?)
                    .map_err(err)?;
            }
        }
        w.flush().map_err(|e| DataError::Write(e.to_string()))?;
        Ok(())
    }
}

impl MeasurementSet {
    /// Writes the set in the wide layout: one row per sample, an end's three columns empty
    /// where the sample does not measure it.
    fn write_wide(
        &self,
        writer: impl Write,
        robot: &Robot,
        format: &FileFormat,
    ) -> Result<(), DataError> {
        if self
            .samples
            .iter()
            .flat_map(|s| &s.points)
            .any(|p| p.world_from_plate_rotation.is_some())
        {
            return Err(DataError::Write("the wide layout carries positions only: measurements with orientations (plates) need the long layout".to_string()));
        }
        let mut ends: Vec<LinkIndex> = Vec::new();
        for p in self.samples.iter().flat_map(|s| &s.points) {
            if !ends.contains(&p.end) {
                ends.push(p.end);
            }
        }
        let approach = !self.samples.is_empty() && self.has_approach();
        let payload = self.samples.iter().any(|s| s.payload.is_some());
        let mut header: Vec<String> = vec!["group".into(), "sample".into()];
        header.extend(joint_headers(robot, format));
        let unit = if format.millimetres_degrees {
            "_mm"
        } else {
            ""
        };
        for &e in &ends {
            let name = &robot.link(e).name;
            header.extend(["x", "y", "z"].map(|c| format!("{name}_{c}{unit}")));
        }
        if self.gravity_in_world.is_some() {
            header.extend(GRAVITY_COLUMNS.map(String::from));
        }
        if payload {
            header.extend(PAYLOAD_HEADER.map(String::from));
        }
        if approach {
            header.extend(robot.movable_names().iter().map(|n| approach_column(n)));
        }
        let err = |e: csv::Error| DataError::Write(e.to_string());
        let mut w = csv::Writer::from_writer(writer);
        w.write_record(&header).map_err(err)?;
        for s in &self.samples {
            let group = s.group.name(robot);
            let mut row = vec![group.clone(), s.id.to_string()];
            row.extend(joint_fields(robot, s, &group, format)?);
            for &e in &ends {
                match s.point_of(e) {
                    None => row.extend(["", "", ""].map(String::from)),
                    Some(p) => row.extend(point_fields(p, s, &group, robot, format)?),
                }
            }
            if let Some(g) = self.gravity_in_world {
                row.extend(g.iter().map(|v| v.to_string()));
            }
            if payload {
                row.extend(payload_fields(s, &group)?);
            }
            if let (true, Some(a)) = (approach, &s.approach) {
                row.extend(a.iter().map(|side| side.as_i8().to_string()));
            }
            w.write_record(&row).map_err(err)?;
        }
        w.flush().map_err(|e| DataError::Write(e.to_string()))?;
        Ok(())
    }
}

/// The joint columns' headers in `format`.
fn joint_headers(robot: &Robot, format: &FileFormat) -> Vec<String> {
    let names = robot.movable_names();
    names
        .iter()
        .enumerate()
        .map(
            |(m, n)| match (format.millimetres_degrees, robot.movable_motion(m)) {
                (false, _) => n.to_string(),
                (true, Motion::Rotary) => format!("{n}_deg"),
                (true, Motion::Linear) => format!("{n}_mm"),
            },
        )
        .collect()
}

/// Sample `s`'s joint values as the file holds them (the couplings' file values, in the
/// format's units), refused when not finite.
fn joint_fields(
    robot: &Robot,
    s: &Sample,
    group: &str,
    format: &FileFormat,
) -> Result<Vec<String>, DataError> {
    let q = format.couplings.file_from_urdf(&s.q);
    if q.iter().any(|v| !v.is_finite()) {
        return Err(DataError::Write(format!(
            "sample {} of group '{group}': a joint value is not finite",
            s.id
        )));
    }
    Ok(q.iter()
        .enumerate()
        .map(
            |(m, v)| match (format.millimetres_degrees, robot.movable_motion(m)) {
                (false, _) => v.to_string(),
                (true, Motion::Rotary) => v.to_degrees().to_string(),
                (true, Motion::Linear) => (v * 1e3).to_string(),
            },
        )
        .collect())
}

/// Point `p`'s coordinates in the format's unit, refused when not finite.
fn point_fields(
    p: &PointMeasurement,
    s: &Sample,
    group: &str,
    robot: &Robot,
    format: &FileFormat,
) -> Result<Vec<String>, DataError> {
    if p.point_in_world.iter().any(|v| !v.is_finite()) {
        return Err(DataError::Write(format!(
            "sample {} of group '{group}', end '{}': a coordinate is not finite",
            s.id,
            robot.link(p.end).name
        )));
    }
    let scale = if format.millimetres_degrees { 1e3 } else { 1.0 };
    Ok(p.point_in_world
        .iter()
        .map(|v| (v * scale).to_string())
        .collect())
}

/// The payload columns as written: the offset in metres.
const PAYLOAD_HEADER: [&str; 5] = [
    "payload_kg",
    "payload_link",
    "payload_x_m",
    "payload_y_m",
    "payload_z_m",
];

/// Sample `s`'s payload fields (`0` kg and an empty link when unloaded), refused when not
/// finite.
fn payload_fields(s: &Sample, group: &str) -> Result<Vec<String>, DataError> {
    let Some(p) = &s.payload else {
        return Ok(["0", "", "0", "0", "0"].map(String::from).to_vec());
    };
    if !p.mass_kg.is_finite() || p.link_from_mass.iter().any(|v| !v.is_finite()) {
        return Err(DataError::Write(format!(
            "sample {} of group '{group}': the payload is not finite",
            s.id
        )));
    }
    let mut fields = vec![p.mass_kg.to_string(), p.link.clone()];
    fields.extend(p.link_from_mass.iter().map(|v| v.to_string()));
    Ok(fields)
}

/// The header: the fixed columns, the joints of `robot`, the point, and the optional groups.
fn header(robot: &Robot, optional: Optional, format: &FileFormat) -> Vec<String> {
    let mut header: Vec<String> = vec!["group".into(), "sample".into(), "end".into()];
    header.extend(joint_headers(robot, format));
    match format.millimetres_degrees {
        true => header.extend(["x_mm", "y_mm", "z_mm"].map(String::from)),
        false => header.extend(["x", "y", "z"].map(String::from)),
    }
    if optional.orientation {
        header.extend(ORIENTATION_COLUMNS.map(String::from));
    }
    if optional.covariance {
        header.extend(COVARIANCE_COLUMNS.map(String::from));
    }
    if optional.gravity.is_some() {
        header.extend(GRAVITY_COLUMNS.map(String::from));
    }
    if optional.payload {
        header.extend(PAYLOAD_HEADER.map(String::from));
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
    format: &FileFormat,
) -> Result<Vec<String>, DataError> {
    let end = &robot.link(p.end).name;
    // The joints and the point are checked where they are formatted, the gravity once per set.
    let finite = p
        .world_from_plate_rotation
        .is_none_or(|r| r.coords.iter().all(|v| v.is_finite()))
        && p.covariance_m2
            .is_none_or(|c| c.iter().all(|v| v.is_finite()));
    if !finite {
        return Err(DataError::Write(format!(
            "sample {} of group '{group}', end '{end}': a value is not finite",
            s.id
        )));
    }
    let mut row = vec![group.to_string(), s.id.to_string(), end.clone()];
    row.extend(joint_fields(robot, s, group, format)?);
    row.extend(point_fields(p, s, group, robot, format)?);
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
    if optional.payload {
        row.extend(payload_fields(s, group)?);
    }
    if let (true, Some(a)) = (optional.approach, &s.approach) {
        row.extend(a.iter().map(|side| side.as_i8().to_string()));
    }
    Ok(row)
}

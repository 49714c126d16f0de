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

use std::collections::HashMap;
use std::io::{Read, Write};
use std::path::Path;

use nalgebra::{Matrix3, Point3, Quaternion, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::check::{self, NumberError, escape, given};
use crate::input::{Bounded, InputError, Kind};
use crate::model::robot::Robot;
use crate::model::robot::names::{COVARIANCE_COLUMNS, FIXED_COLUMNS, ORIENTATION_COLUMNS};

mod values;

use values::POINT_COLUMNS;
pub use values::{
    CovarianceError, JOINT_MARGIN, MAX_COVARIANCE_M2, MIN_COVARIANCE_M2, SampleValueError,
    ValueError, accepted_range, check_coordinate, check_covariance, check_joint_value,
    check_orientation,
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
}

/// One measured calibration point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointMeasurement {
    /// Link index (in the robot) of the end carrying the point.
    pub end: usize,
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
    ends: &[usize],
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
    /// Per movable joint, the sign (−1, 0, +1) of its final move into `q`, when known.
    pub approach: Option<Vec<i8>>,
}

impl Sample {
    /// The measurement of end `end` (a link index), if present.
    pub fn point_of(&self, end: usize) -> Option<&PointMeasurement> {
        self.points.iter().find(|p| p.end == end)
    }
}

/// A set of measurements for one robot.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MeasurementSet {
    pub samples: Vec<Sample>,
}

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
    /// Reads a measurement file for `robot` (opened by [`crate::input::open`]: a regular file of
    /// at most [`check::MAX_CSV_BYTES`]).
    pub fn read_csv(path: &Path, robot: &Robot) -> Result<MeasurementSet, DataError> {
        let file = crate::input::open(path, Kind::Measurements)?;
        Self::from_reader(file, &path.display().to_string(), robot)
    }

    /// Reads measurements from any reader; `source_name` prefixes every error. The reader is
    /// read through [`Bounded`]: at most [`check::MAX_CSV_BYTES`], each line at most
    /// [`check::MAX_CSV_LINE_BYTES`], refused naming the line.
    pub fn from_reader(
        reader: impl Read,
        source_name: &str,
        robot: &Robot,
    ) -> Result<MeasurementSet, DataError> {
        Self::from_reader_with_limit(reader, source_name, robot, check::MAX_CSV_ROWS)
    }

    /// [`MeasurementSet::from_reader`] with at most `max_rows` rows instead of
    /// [`check::MAX_CSV_ROWS`] (a tighter budget; and what the tests of the bound use).
    pub fn from_reader_with_limit(
        reader: impl Read,
        source_name: &str,
        robot: &Robot,
        max_rows: usize,
    ) -> Result<MeasurementSet, DataError> {
        let max_rows = max_rows.min(check::MAX_CSV_ROWS);
        let mut csv = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(Bounded::new(reader, Kind::Measurements));
        let headers = csv
            .headers()
            .map_err(|e| {
                overrun(source_name, &e).unwrap_or_else(|| DataError::Header {
                    source_name: source_name.to_string(),
                    message: e.to_string(),
                })
            })?
            .clone();
        let columns = Columns::of(&headers, robot).map_err(|message| DataError::Header {
            source_name: source_name.to_string(),
            message,
        })?;
        let rows = RowReader {
            robot,
            columns: &columns,
            joint_names: robot.movable_names(),
            source_name,
        };
        let mut set = SampleIndex::default();
        for (n_rows, record) in csv.records().enumerate() {
            let record = record.map_err(|e| {
                overrun(source_name, &e).unwrap_or_else(|| DataError::Row {
                    source_name: source_name.to_string(),
                    line: e.position().map_or(0, |p| p.line()),
                    message: e.to_string(),
                })
            })?;
            let line = record.position().map_or(0, |p| p.line());
            if n_rows >= max_rows {
                return Err(DataError::TooManyRows {
                    source_name: source_name.to_string(),
                    line,
                    limit: max_rows,
                });
            }
            let row = Row {
                reader: &rows,
                record: &record,
                line,
            };
            set.add(&row, row.parse()?)?;
        }
        if set.samples.is_empty() {
            return Err(DataError::Empty {
                source_name: source_name.to_string(),
            });
        }
        Ok(MeasurementSet {
            samples: set.samples,
        })
    }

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

    /// Whether every sample carries its approach directions.
    pub fn has_approach(&self) -> bool {
        self.samples.iter().all(|s| s.approach.is_some())
    }

    /// Whether every point carries a covariance.
    pub fn has_covariance(&self) -> bool {
        self.samples
            .iter()
            .flat_map(|s| &s.points)
            .all(|p| p.covariance_m2.is_some())
    }

    /// Writes the set in the CSV format above (orientation and covariance columns when every
    /// point has them). Refuses a non-finite value rather than write it.
    pub fn write_csv(&self, writer: impl Write, robot: &Robot) -> Result<(), DataError> {
        let err = |e: csv::Error| DataError::Write(e.to_string());
        let orient = !self.samples.is_empty() && self.has_orientation();
        let cov = !self.samples.is_empty() && self.has_covariance();
        let approach = !self.samples.is_empty() && self.has_approach();
        let mut w = csv::Writer::from_writer(writer);
        let mut header: Vec<String> = vec!["group".into(), "sample".into(), "end".into()];
        header.extend(robot.movable_names().iter().map(|s| s.to_string()));
        header.extend(["x", "y", "z"].map(String::from));
        if orient {
            header.extend(ORIENTATION_COLUMNS.map(String::from));
        }
        if cov {
            header.extend(COVARIANCE_COLUMNS.map(String::from));
        }
        if approach {
            header.extend(robot.movable_names().iter().map(|n| approach_column(n)));
        }
        w.write_record(&header).map_err(err)?;
        for s in &self.samples {
            let group = s.group.name(robot);
            let finite = s.q.iter().all(|v| v.is_finite());
            for p in &s.points {
                let numbers_finite = finite
                    && p.point_in_world.iter().all(|v| v.is_finite())
                    && p.world_from_plate_rotation
                        .is_none_or(|r| r.coords.iter().all(|v| v.is_finite()))
                    && p.covariance_m2
                        .is_none_or(|c| c.iter().all(|v| v.is_finite()));
                if !numbers_finite {
                    return Err(DataError::Write(format!(
                        "sample {} of group '{group}', end '{}': a value is not finite",
                        s.id,
                        robot.links()[p.end].name
                    )));
                }
                let mut row = vec![
                    group.clone(),
                    s.id.to_string(),
                    robot.links()[p.end].name.clone(),
                ];
                row.extend(s.q.iter().map(|v| v.to_string()));
                row.extend(p.point_in_world.coords.iter().map(|v| v.to_string()));
                if let (true, Some(r)) = (orient, p.world_from_plate_rotation) {
                    row.extend([r.w, r.i, r.j, r.k].iter().map(|v| v.to_string()));
                }
                if let (true, Some(c)) = (cov, p.covariance_m2) {
                    row.extend(
                        [
                            c[(0, 0)],
                            c[(0, 1)],
                            c[(0, 2)],
                            c[(1, 1)],
                            c[(1, 2)],
                            c[(2, 2)],
                        ]
                        .iter()
                        .map(|v| v.to_string()),
                    );
                }
                if let (true, Some(a)) = (approach, &s.approach) {
                    row.extend(a.iter().map(|v| v.to_string()));
                }
                w.write_record(&row).map_err(err)?;
            }
        }
        w.flush().map_err(|e| DataError::Write(e.to_string()))?;
        Ok(())
    }
}

/// The error of a bound of [`Bounded`] the file overran, if `e` is one (it reaches the `csv`
/// reader as an I/O error).
fn overrun(source_name: &str, e: &csv::Error) -> Option<DataError> {
    match e.kind() {
        csv::ErrorKind::Io(io) => crate::input::overrun(io)
            .map(|o| InputError::from_overrun(Path::new(source_name), o).into()),
        _ => None,
    }
}

/// Where each column of a measurement file is, from its header.
struct Columns {
    group: usize,
    sample: usize,
    end: usize,
    /// `x`, `y`, `z`.
    point: [usize; 3],
    /// One per movable joint, in configuration order.
    joints: Vec<usize>,
    /// `qw`, `qx`, `qy`, `qz`, when the file has them.
    orientation: Option<[usize; 4]>,
    /// The six `cov_*_m2` columns, when the file has them.
    covariance: Option<[usize; 6]>,
    /// The `approach_<joint>` columns, one per movable joint, when the file has them.
    approach: Option<Vec<usize>>,
}

/// The name of movable joint `joint`'s approach column.
fn approach_column(joint: &str) -> String {
    format!("approach_{joint}")
}

impl Columns {
    /// Checks the header against `robot`: every column known and named once, every fixed column
    /// and joint present, orientation and covariance columns all or none. The error is the
    /// header message.
    fn of(headers: &csv::StringRecord, robot: &Robot) -> Result<Columns, String> {
        let mut column: HashMap<&str, usize> = HashMap::new();
        let joint_names = robot.movable_names();
        let approach_names: Vec<String> = joint_names.iter().map(|n| approach_column(n)).collect();
        for (i, name) in headers.iter().enumerate() {
            let known = FIXED_COLUMNS.contains(&name)
                || ORIENTATION_COLUMNS.contains(&name)
                || COVARIANCE_COLUMNS.contains(&name)
                || joint_names.contains(&name)
                || approach_names.iter().any(|a| a == name);
            if !known {
                return Err(format!(
                    "unknown column '{name}' (expected group, sample, end, x, y, z, optional qw, qx, qy, qz, cov_xx_m2 ... cov_zz_m2 and approach_<joint>, and the movable joints of '{}': {})",
                    robot.name(),
                    joint_names.join(", ")
                ));
            }
            if column.insert(name, i).is_some() {
                return Err(format!("column '{name}' appears twice"));
            }
        }
        for name in FIXED_COLUMNS.iter().chain(joint_names.iter()) {
            if !column.contains_key(name) {
                return Err(format!("missing column '{name}'"));
            }
        }
        let orientation = all_or_none(&column, ORIENTATION_COLUMNS).ok_or_else(|| {
            "orientation needs all four columns qw, qx, qy, qz, or none".to_string()
        })?;
        let covariance = all_or_none(&column, COVARIANCE_COLUMNS).ok_or_else(|| {
            "covariance needs all six columns cov_xx_m2, cov_xy_m2, cov_xz_m2, cov_yy_m2, cov_yz_m2, cov_zz_m2, or none".to_string()
        })?;
        let approach_present = approach_names
            .iter()
            .filter(|a| column.contains_key(a.as_str()))
            .count();
        let approach = match approach_present {
            0 => None,
            n if n == approach_names.len() => {
                Some(approach_names.iter().map(|a| column[a.as_str()]).collect())
            }
            _ => {
                return Err(format!(
                    "approach needs a column for every movable joint ({}), or none",
                    approach_names.join(", ")
                ));
            }
        };
        Ok(Columns {
            approach,
            group: column["group"],
            sample: column["sample"],
            end: column["end"],
            point: [column["x"], column["y"], column["z"]],
            joints: joint_names.iter().map(|n| column[n]).collect(),
            orientation,
            covariance,
        })
    }
}

/// The columns of an optional group (`names`): `Some(Some(..))` when all are present,
/// `Some(None)` when none is, `None` when only some are.
fn all_or_none<const N: usize>(
    column: &HashMap<&str, usize>,
    names: [&str; N],
) -> Option<Option<[usize; N]>> {
    let present = names.iter().filter(|c| column.contains_key(*c)).count();
    match present {
        0 => Some(None),
        n if n == N => Some(Some(names.map(|c| column[c]))),
        _ => None,
    }
}

/// What every row of one file is read against.
struct RowReader<'a> {
    robot: &'a Robot,
    columns: &'a Columns,
    joint_names: Vec<&'a str>,
    source_name: &'a str,
}

/// One row of a measurement file, being read.
struct Row<'a> {
    reader: &'a RowReader<'a>,
    record: &'a csv::StringRecord,
    line: u64,
}

/// A row read: its sample's key and joint values, and its point.
struct RowData {
    group: Group,
    id: u64,
    q: Vec<f64>,
    point: PointMeasurement,
    approach: Option<Vec<i8>>,
}

impl Row<'_> {
    /// The error of this row.
    fn err(&self, message: String) -> DataError {
        DataError::Row {
            source_name: self.reader.source_name.to_string(),
            line: self.line,
            message,
        }
    }

    fn field(&self, col: usize) -> &str {
        self.record.get(col).unwrap_or("")
    }

    /// The number in column `col` (named `name`).
    fn number(&self, name: &str, col: usize) -> Result<f64, DataError> {
        let text = self.field(col);
        check::parse_f64(text).map_err(|e| {
            self.err(match e {
                NumberError::NotANumber(_) => {
                    format!("column '{name}' is not a number ('{text}')")
                }
                NumberError::NotFinite(_) => format!("column '{name}' is not finite ('{text}')"),
                NumberError::Underflow(_) => {
                    format!("column '{name}' is too small to represent ('{text}' would read as 0)")
                }
            })
        })
    }

    /// Coordinate `axis` of the point (0, 1, 2: `x`, `y`, `z`), checked by [`check_coordinate`].
    fn coordinate(&self, axis: usize, col: usize) -> Result<f64, DataError> {
        let v = self.number(POINT_COLUMNS[axis], col)?;
        check_coordinate(axis, v).map_err(|e| self.err(e.to_string()))?;
        Ok(v)
    }

    /// Reads and checks every field of the row, in column-group order: group, sample, end,
    /// joints, point, orientation, covariance.
    fn parse(&self) -> Result<RowData, DataError> {
        let robot = self.reader.robot;
        let columns = self.reader.columns;
        let group_text = self.field(columns.group);
        let group = if group_text == "test" {
            Group::Test
        } else if group_text == "pose" {
            Group::Pose
        } else {
            match robot.movable_index_by_name(group_text) {
                Some(m) => Group::Joint(m),
                None => {
                    return Err(self.err(format!(
                        "group '{group_text}' is neither 'test', 'pose' nor a movable joint of '{}' ({})",
                        robot.name(),
                        self.reader.joint_names.join(", ")
                    )));
                }
            }
        };
        let id_text = self.field(columns.sample);
        let id: u64 = id_text.parse().map_err(|_| {
            self.err(format!(
                "column 'sample' is not a whole number ('{id_text}')"
            ))
        })?;
        let end_text = self.field(columns.end);
        let end = robot.link_index(end_text).ok_or_else(|| {
            self.err(format!(
                "end '{end_text}' is not a link of '{}'",
                robot.name()
            ))
        })?;
        let q = self.joint_values()?;
        let [x, y, z] = columns.point;
        let point_in_world = Point3::new(
            self.coordinate(0, x)?,
            self.coordinate(1, y)?,
            self.coordinate(2, z)?,
        );
        let point = PointMeasurement {
            end,
            point_in_world,
            world_from_plate_rotation: self.orientation()?,
            covariance_m2: self.covariance()?,
            line: self.line,
        };
        Ok(RowData {
            group,
            id,
            q,
            point,
            approach: self.approach()?,
        })
    }

    /// The approach directions (−1, 0, +1 per movable joint), when the file has their columns.
    fn approach(&self) -> Result<Option<Vec<i8>>, DataError> {
        let Some(cols) = &self.reader.columns.approach else {
            return Ok(None);
        };
        let mut out = Vec::with_capacity(cols.len());
        for (name, &c) in self.reader.joint_names.iter().zip(cols) {
            let text = self.field(c);
            let v = match text {
                "-1" => -1,
                "0" => 0,
                "1" | "+1" => 1,
                _ => {
                    return Err(self.err(format!(
                        "column '{}' must be -1, 0 or 1 (got '{text}')",
                        approach_column(name)
                    )));
                }
            };
            out.push(v);
        }
        Ok(Some(out))
    }

    /// The joint values, each checked by [`check_joint_value`].
    fn joint_values(&self) -> Result<Vec<f64>, DataError> {
        let robot = self.reader.robot;
        let mut q = Vec::with_capacity(self.reader.columns.joints.len());
        for (m, name) in self.reader.joint_names.iter().enumerate() {
            let v = self.number(name, self.reader.columns.joints[m])?;
            check_joint_value(robot, m, v).map_err(|e| self.err(e.to_string()))?;
            q.push(v);
        }
        Ok(q)
    }

    /// The plate orientation, a unit quaternion, when the file has its columns.
    fn orientation(&self) -> Result<Option<UnitQuaternion<f64>>, DataError> {
        let Some([w, i, j, k]) = self.reader.columns.orientation else {
            return Ok(None);
        };
        let w = self.number("qw", w)?;
        let quat = Quaternion::new(
            w,
            self.number("qx", i)?,
            self.number("qy", j)?,
            self.number("qz", k)?,
        );
        check_orientation(&quat).map_err(|e| self.err(e.to_string()))?;
        Ok(Some(UnitQuaternion::from_quaternion(quat)))
    }

    /// The point covariance, checked by [`check_covariance`], when the file has its columns.
    fn covariance(&self) -> Result<Option<Matrix3<f64>>, DataError> {
        let Some(cols) = self.reader.columns.covariance else {
            return Ok(None);
        };
        let v: Vec<f64> = COVARIANCE_COLUMNS
            .iter()
            .zip(cols)
            .map(|(name, c)| self.number(name, c))
            .collect::<Result<_, _>>()?;
        let cov = Matrix3::new(v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5]);
        check_covariance(&cov).map_err(|e| self.err(e.to_string()))?;
        Ok(Some(cov))
    }
}

/// The samples read so far, with the index of each `(group, sample)` key.
#[derive(Default)]
struct SampleIndex {
    samples: Vec<Sample>,
    index: HashMap<(Group, u64), usize>,
}

impl SampleIndex {
    /// Adds a row's point to its sample (new or not): rows of one sample must share their joint
    /// values and measure each end once.
    fn add(&mut self, row: &Row<'_>, data: RowData) -> Result<(), DataError> {
        let RowData {
            group,
            id,
            q,
            point,
            approach,
        } = data;
        let Some(&s) = self.index.get(&(group, id)) else {
            self.index.insert((group, id), self.samples.len());
            self.samples.push(Sample {
                group,
                id,
                q,
                points: vec![point],
                approach,
            });
            return Ok(());
        };
        let group_text = row.field(row.reader.columns.group);
        let sample = &mut self.samples[s];
        if sample.approach != approach {
            let first = sample.points[0].line;
            return Err(row.err(format!(
                "sample {id} of group '{group_text}' has other approach_* values than on line {first}: rows of one sample must share them"
            )));
        }
        if let Some((k, _)) = sample
            .q
            .iter()
            .zip(&q)
            .enumerate()
            .find(|(_, (a, b))| a != b)
        {
            let first = sample.points[0].line;
            return Err(row.err(format!(
                "sample {id} of group '{group_text}' has {} = {} here but {} on line {first}: rows of one sample must share their joint values",
                row.reader.joint_names[k],
                given(q[k]),
                given(sample.q[k])
            )));
        }
        if let Some(other) = sample.point_of(point.end) {
            return Err(row.err(format!(
                "end '{}' is measured twice in sample {id} of group '{group_text}' (also on line {})",
                row.field(row.reader.columns.end),
                other.line
            )));
        }
        // Exactly: a sample holds one row per end, and the default growth would reserve four.
        sample.points.reserve_exact(1);
        sample.points.push(point);
        Ok(())
    }
}

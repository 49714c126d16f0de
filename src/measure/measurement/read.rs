//! Reading a measurement file in the format of [`crate::measure::measurement`]: the header
//! checked against the robot (every column known and named once, the optional groups all or
//! none), each row's fields read and checked (the values by [`super::values`]), and the rows
//! gathered into samples (rows of one sample share its joint values and approach, and measure
//! each end once; every row states the same gravity). Every refusal is a [`DataError`] naming the file and the line.

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use nalgebra::{Matrix3, Point3, Quaternion, UnitQuaternion, Vector3};

use super::units::unit_of;
use super::{
    COVARIANCE_COLUMNS, DataError, FIXED_COLUMNS, GRAVITY_COLUMNS, Group, MeasurementSet,
    ORIENTATION_COLUMNS, PointMeasurement, Sample, approach_column, check_coordinate,
    check_covariance, check_gravity, check_joint_value, check_orientation,
};
use crate::check::{self, NumberError, given};
use crate::input::{Bounded, InputError, Kind};
use crate::model::robot::{ApproachSide, Robot};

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
        let mut gravity: Option<(Vector3<f64>, u64)> = None;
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
            if let Some(g) = row.gravity()? {
                match gravity {
                    None => gravity = Some((g, line)),
                    Some((first, first_line)) if first != g => {
                        return Err(row.err(format!(
                            "gravity_*_mps2 differ from line {first_line}: the file states one gravity, the same on every row"
                        )));
                    }
                    Some(_) => {}
                }
            }
        }
        if set.samples.is_empty() {
            return Err(DataError::Empty {
                source_name: source_name.to_string(),
            });
        }
        Ok(MeasurementSet {
            samples: set.samples,
            gravity_in_world: gravity.map(|(g, _)| g),
        })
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
    /// The three `gravity_*_mps2` columns, when the file has them.
    gravity: Option<[usize; 3]>,
    /// Per coordinate and per movable joint: its column's header and the factor to SI.
    point_units: [(String, f64); 3],
    joint_units: Vec<(String, f64)>,
}

/// The header and factor to SI of the column giving `name`: its unit suffix's, or `name` in SI.
fn unit_or_si(units: &HashMap<String, (String, f64)>, name: &str) -> (String, f64) {
    units
        .get(name)
        .cloned()
        .unwrap_or_else(|| (name.to_string(), 1.0))
}

impl Columns {
    /// Checks the header against `robot`: every column known and named once, every fixed column
    /// and joint present, orientation and covariance columns all or none. The error is the
    /// header message.
    fn of(headers: &csv::StringRecord, robot: &Robot) -> Result<Columns, String> {
        let mut column: HashMap<String, usize> = HashMap::new();
        // Per column with a unit suffix: its header and the factor to SI.
        let mut units: HashMap<String, (String, f64)> = HashMap::new();
        let joint_names = robot.movable_names();
        let approach_names: Vec<String> = joint_names.iter().map(|n| approach_column(n)).collect();
        for (i, header) in headers.iter().enumerate() {
            let unit = unit_of(header, robot)?;
            let name = unit.as_ref().map_or(header, |u| u.column.as_str());
            let known = FIXED_COLUMNS.contains(&name)
                || ORIENTATION_COLUMNS.contains(&name)
                || COVARIANCE_COLUMNS.contains(&name)
                || GRAVITY_COLUMNS.contains(&name)
                || joint_names.contains(&name)
                || approach_names.iter().any(|a| a == name);
            if !known {
                return Err(format!(
                    "unknown column '{name}' (expected group, sample, end, x, y, z (or x_mm ...), optional qw, qx, qy, qz, cov_xx_m2 ... cov_zz_m2, gravity_x_mps2, gravity_y_mps2, gravity_z_mps2 and approach_<joint>, and the movable joints of '{}' (NAME in rad or m, or NAME_deg, NAME_mm ...): {})",
                    robot.name(),
                    joint_names.join(", ")
                ));
            }
            if let Some(&first) = column.get(name) {
                let earlier = headers.get(first).unwrap_or(name);
                return Err(match earlier == header {
                    true => format!("column '{name}' appears twice"),
                    false => format!("columns '{earlier}' and '{header}' both give '{name}'"),
                });
            }
            column.insert(name.to_string(), i);
            if let Some(u) = unit {
                units.insert(u.column, (header.to_string(), u.to_si));
            }
        }
        for name in FIXED_COLUMNS.iter().chain(joint_names.iter()) {
            if !column.contains_key(*name) {
                return Err(format!("missing column '{name}'"));
            }
        }
        let orientation = all_or_none(&column, ORIENTATION_COLUMNS).ok_or_else(|| {
            "orientation needs all four columns qw, qx, qy, qz, or none".to_string()
        })?;
        let covariance = all_or_none(&column, COVARIANCE_COLUMNS).ok_or_else(|| {
            "covariance needs all six columns cov_xx_m2, cov_xy_m2, cov_xz_m2, cov_yy_m2, cov_yz_m2, cov_zz_m2, or none".to_string()
        })?;
        let gravity = all_or_none(&column, GRAVITY_COLUMNS).ok_or_else(|| {
            "gravity needs all three columns gravity_x_mps2, gravity_y_mps2, gravity_z_mps2, or none"
                .to_string()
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
            joints: joint_names.iter().map(|n| column[*n]).collect(),
            point_units: ["x", "y", "z"].map(|c| unit_or_si(&units, c)),
            joint_units: joint_names.iter().map(|n| unit_or_si(&units, n)).collect(),
            orientation,
            covariance,
            gravity,
        })
    }
}

/// The columns of an optional group (`names`): `Some(Some(..))` when all are present,
/// `Some(None)` when none is, `None` when only some are.
fn all_or_none<const N: usize>(
    column: &HashMap<String, usize>,
    names: [&str; N],
) -> Option<Option<[usize; N]>> {
    let present = names.iter().filter(|c| column.contains_key(**c)).count();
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
    approach: Option<Vec<ApproachSide>>,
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
        let (header, to_si) = &self.reader.columns.point_units[axis.min(2)];
        let v = self.number(header, col)? * to_si;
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
                "end '{end_text}' is not a link of '{}': a target the URDF lacks (a reflector, a plate) is given to rig identify as --target {end_text}=LINK[,X,Y,Z] (the link carrying it, its offset in mm), or added to the URDF as a link",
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

    /// The approach sides (−1, 0, +1 per movable joint), when the file has their columns.
    fn approach(&self) -> Result<Option<Vec<ApproachSide>>, DataError> {
        let Some(cols) = &self.reader.columns.approach else {
            return Ok(None);
        };
        let mut out = Vec::with_capacity(cols.len());
        for (name, &c) in self.reader.joint_names.iter().zip(cols) {
            let text = self.field(c);
            let v = match text {
                "-1" => ApproachSide::FromAbove,
                "0" => ApproachSide::Unknown,
                "1" | "+1" => ApproachSide::FromBelow,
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
        for (m, (header, to_si)) in self.reader.columns.joint_units.iter().enumerate() {
            let v = self.number(header, self.reader.columns.joints[m])? * to_si;
            check_joint_value(robot, m, v).map_err(|e| self.err(e.to_string()))?;
            q.push(v);
        }
        Ok(q)
    }

    /// The gravity the row states (m/s², checked by [`check_gravity`]), when the file has its
    /// columns.
    fn gravity(&self) -> Result<Option<Vector3<f64>>, DataError> {
        let Some(cols) = self.reader.columns.gravity else {
            return Ok(None);
        };
        let mut g = Vector3::zeros();
        for (k, (name, c)) in GRAVITY_COLUMNS.iter().zip(cols).enumerate() {
            g[k] = self.number(name, c)?;
        }
        check_gravity(&g).map_err(|e| self.err(e.to_string()))?;
        Ok(Some(g))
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

//! Reading a measurement file in the format of [`crate::measure::measurement`]: the header
//! checked against the robot ([`super::columns`]: every column known and named once, the
//! layout, the optional groups all or none), each row's fields read and checked (the values by
//! [`super::values`], the joint values after the file's couplings, [`Couplings`]), and the rows
//! gathered into samples (rows of one sample share its joint values and approach, and measure
//! each end once; every row states the same gravity; rows of one sample share its payload). Every refusal is a [`DataError`] naming
//! the file and the line.

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use nalgebra::{Matrix3, Point3, Quaternion, UnitQuaternion, Vector3};

use super::columns::{Column, Columns, PointColumns};
use super::{
    COVARIANCE_COLUMNS, DataError, GRAVITY_COLUMNS, Group, MeasurementSet, PointMeasurement,
    Sample, ValueError, approach_column, check_coordinate, check_covariance, check_gravity,
    check_joint_value, check_orientation,
};
use crate::check::{self, NumberError, given};
use crate::input::{Bounded, InputError, Kind};
use crate::model::coupling::Couplings;
use crate::model::payload::Payload;
use crate::model::robot::{ApproachSide, LinkIndex, Robot};

/// How a file is read beyond its own header: the couplings its joint values need, and a row
/// budget tighter than [`check::MAX_CSV_ROWS`].
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// The URDF's joint values as combinations of the file's (`--couple`, `[couplings]`).
    pub couplings: Couplings,
    /// At most this many rows (capped at [`check::MAX_CSV_ROWS`]).
    pub max_rows: Option<usize>,
}

impl MeasurementSet {
    /// Reads a measurement file for `robot` (opened by [`crate::input::open`]: a regular file of
    /// at most [`check::MAX_CSV_BYTES`]).
    pub fn read_csv(path: &Path, robot: &Robot) -> Result<MeasurementSet, DataError> {
        Self::read_csv_with(path, robot, &ReadOptions::default())
    }

    /// [`MeasurementSet::read_csv`] with `options` (the file's couplings).
    pub fn read_csv_with(
        path: &Path,
        robot: &Robot,
        options: &ReadOptions,
    ) -> Result<MeasurementSet, DataError> {
        let file = crate::input::open(path, Kind::Measurements)?;
        Self::from_reader_with(file, &path.display().to_string(), robot, options)
    }

    /// Reads measurements from any reader; `source_name` prefixes every error. The reader is
    /// read through [`Bounded`]: at most [`check::MAX_CSV_BYTES`], each line at most
    /// [`check::MAX_CSV_LINE_BYTES`], refused naming the line.
    pub fn from_reader(
        reader: impl Read,
        source_name: &str,
        robot: &Robot,
    ) -> Result<MeasurementSet, DataError> {
        Self::from_reader_with(reader, source_name, robot, &ReadOptions::default())
    }

    /// [`MeasurementSet::from_reader`] with at most `max_rows` rows instead of
    /// [`check::MAX_CSV_ROWS`] (a tighter budget; and what the tests of the bound use).
    pub fn from_reader_with_limit(
        reader: impl Read,
        source_name: &str,
        robot: &Robot,
        max_rows: usize,
    ) -> Result<MeasurementSet, DataError> {
        let options = ReadOptions {
            max_rows: Some(max_rows),
            ..ReadOptions::default()
        };
        Self::from_reader_with(reader, source_name, robot, &options)
    }

    /// Reads measurements from any reader with `options`.
    pub fn from_reader_with(
        reader: impl Read,
        source_name: &str,
        robot: &Robot,
        options: &ReadOptions,
    ) -> Result<MeasurementSet, DataError> {
        let max_rows = options
            .max_rows
            .unwrap_or(check::MAX_CSV_ROWS)
            .min(check::MAX_CSV_ROWS);
        let lines = crate::input::CsvLines::new(Bounded::new(reader, Kind::Measurements));
        let skipped = lines.skipped();
        let leading = lines.leading_comments();
        let mut csv = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(lines);
        let columns = read_header(&mut csv, source_name, robot)?;
        check_stated_couplings(&leading.lines(), source_name, robot, &options.couplings)?;
        let rows = RowReader {
            robot,
            columns: &columns,
            joint_names: robot.movable_names(),
            source_name,
            couplings: &options.couplings,
        };
        let mut set = SampleIndex::default();
        let mut gravity: Option<(Vector3<f64>, u64)> = None;
        for (n_rows, record) in csv.records().enumerate() {
            let record = record.map_err(|e| {
                overrun(source_name, &e).unwrap_or_else(|| DataError::Row {
                    source_name: source_name.to_string(),
                    line: e.position().map_or(0, |p| skipped.line(p.line())),
                    message: e.to_string(),
                })
            })?;
            let line = record.position().map_or(0, |p| skipped.line(p.line()));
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
                ordinal: n_rows as u64 + 1,
            };
            set.add(&row, row.parse()?)?;
            if let Some(g) = row.gravity()? {
                same_gravity(&mut gravity, g, &row)?;
            }
        }
        if set.samples.is_empty() {
            return Err(DataError::Empty {
                source_name: source_name.to_string(),
            });
        }
        let names = robot.movable_names();
        Ok(MeasurementSet {
            samples: set.samples,
            gravity_in_world: gravity.map(|(g, _)| g),
            coupled_joints: (0..robot.dof())
                .filter(|&m| options.couplings.of_joint(m).is_some())
                .map(|m| names[m].to_string())
                .collect(),
        })
    }
}

/// Keeps the first row's gravity (with its line) and refuses a row stating another.
fn same_gravity(
    first: &mut Option<(Vector3<f64>, u64)>,
    g: Vector3<f64>,
    row: &Row<'_>,
) -> Result<(), DataError> {
    match *first {
        None => *first = Some((g, row.line)),
        Some((stated, line)) if stated != g => {
            return Err(row.err(format!(
                "gravity_*_mps2 differ from line {line}: the file states one gravity, the same on every row"
            )));
        }
        Some(_) => {}
    }
    Ok(())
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

/// What every row of one file is read against.
struct RowReader<'a> {
    robot: &'a Robot,
    columns: &'a Columns,
    joint_names: Vec<&'a str>,
    source_name: &'a str,
    couplings: &'a Couplings,
}

/// One row of a measurement file, being read.
struct Row<'a> {
    reader: &'a RowReader<'a>,
    record: &'a csv::StringRecord,
    line: u64,
    /// The row's place among the file's rows, from 1: a wide file's sample number when it has
    /// no `sample` column.
    ordinal: u64,
}

/// A row read: its sample's key and joint values, and its points (one in the long layout, one
/// per end measured in the wide one).
struct RowData {
    group: Group,
    id: u64,
    q: Vec<f64>,
    points: Vec<PointMeasurement>,
    approach: Option<Vec<ApproachSide>>,
    payload: Option<Payload>,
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

    /// The point of columns `xyz` in SI, each coordinate checked by [`check_coordinate`]
    /// (`end`: the wide layout's end, named in the error).
    fn point(&self, xyz: &[Column; 3], end: Option<&str>) -> Result<Point3<f64>, DataError> {
        let mut p = Point3::origin();
        for (axis, c) in xyz.iter().enumerate() {
            p[axis] = self.number(&c.header, c.index)? * c.to_si;
            check_coordinate(axis, p[axis]).map_err(|e| {
                self.err(match (end, c.to_si != 1.0 || end.is_some()) {
                    (None, false) => e.to_string(),
                    // The column as written, its value in its own unit.
                    (end, _) => format!(
                        "{}column '{}' = {} ({}): outside ±{} km, the largest coordinate the rig reads",
                        end.map_or(String::new(), |e| format!("end '{e}': ")),
                        c.header,
                        crate::check::given(p[axis] / c.to_si),
                        if c.to_si == 1.0 { "m" } else { "mm" },
                        crate::check::show(crate::check::MAX_LENGTH_M * 1e-3)
                    ),
                })
            })?;
        }
        Ok(p)
    }

    /// The row's points: its one point (long layout), or every end whose three columns are
    /// filled (wide; an end left empty was not measured).
    fn points(&self) -> Result<Vec<PointMeasurement>, DataError> {
        let robot = self.reader.robot;
        let point = |end: LinkIndex, point_in_world: Point3<f64>| PointMeasurement {
            end,
            point_in_world,
            world_from_plate_rotation: None,
            covariance_m2: None,
            line: self.line,
        };
        let ends = match &self.reader.columns.points {
            PointColumns::Long { end, xyz } => {
                let end_text = self.field(*end);
                let end = robot.link_index(end_text).ok_or_else(|| {
                    self.err(format!(
                        "end '{end_text}' is not a link of '{}': a target the URDF lacks (a reflector, a plate) is given to rig identify as --target {end_text}=LINK[,X,Y,Z] (the link carrying it, its offset in mm), or added to the URDF as a link",
                        robot.name()
                    ))
                })?;
                let mut p = point(end, self.point(xyz, None)?);
                p.world_from_plate_rotation = self.orientation()?;
                p.covariance_m2 = self.covariance()?;
                return Ok(vec![p]);
            }
            PointColumns::Wide(ends) => ends,
        };
        let mut points = Vec::with_capacity(ends.len());
        for (end, xyz) in ends {
            let filled = xyz
                .iter()
                .filter(|c| !self.field(c.index).is_empty())
                .count();
            let name = &robot.link(*end).name;
            match filled {
                0 => continue,
                3 => points.push(point(*end, self.point(xyz, Some(name))?)),
                _ => {
                    return Err(self.err(format!(
                        "end '{name}' has {filled} of its three coordinates: give all three, or leave all empty where it was not measured"
                    )));
                }
            }
        }
        if points.is_empty() {
            return Err(self.err(
                "no end is measured on this row (every END_x, END_y, END_z is empty)".to_string(),
            ));
        }
        Ok(points)
    }

    /// Reads and checks every field of the row, in column-group order: group, sample, joints,
    /// points (with orientation and covariance), approach.
    fn parse(&self) -> Result<RowData, DataError> {
        let robot = self.reader.robot;
        let columns = self.reader.columns;
        let group_text = columns.group.map_or("pose", |c| self.field(c));
        let Some(group) = Group::parse(group_text, robot) else {
            return Err(self.err(format!(
                "group '{group_text}' is neither 'test', 'pose' nor a movable joint of '{}' ({})",
                robot.name(),
                self.reader.joint_names.join(", ")
            )));
        };
        let id = match columns.sample {
            None => self.ordinal,
            Some(c) => {
                let id_text = self.field(c);
                id_text.parse().map_err(|_| {
                    self.err(format!(
                        "column 'sample' is not a whole number ('{id_text}')"
                    ))
                })?
            }
        };
        Ok(RowData {
            group,
            id,
            q: self.joint_values()?,
            points: self.points()?,
            approach: self.approach()?,
            payload: self.payload()?,
        })
    }

    /// The payload the row was measured under, when the file has its columns and the mass is
    /// not 0: a mass within [0, [`check::MAX_MASS_KG`]] kg, a link of the robot, an offset
    /// within ±[`check::MAX_LENGTH_M`] (0 without its columns).
    fn payload(&self) -> Result<Option<Payload>, DataError> {
        let Some(cols) = &self.reader.columns.payload else {
            return Ok(None);
        };
        let mass_kg = self.number("payload_kg", cols.kg)?;
        if !check::within(mass_kg, 0.0, check::MAX_MASS_KG) {
            return Err(self.err(format!(
                "column 'payload_kg' must be within 0 and {} kg (got {})",
                check::show(check::MAX_MASS_KG),
                given(mass_kg)
            )));
        }
        if mass_kg == 0.0 {
            return Ok(None);
        }
        let robot = self.reader.robot;
        let link = self.field(cols.link);
        if robot.link_index(link).is_none() {
            let links: Vec<&str> = robot.links().iter().map(|l| l.name.as_str()).collect();
            return Err(self.err(format!(
                "column 'payload_link': '{}' is not a link of '{}' ({})",
                check::escape(link),
                robot.name(),
                links.join(", ")
            )));
        }
        let mut link_from_mass = Vector3::zeros();
        for (k, c) in cols.offset.iter().flatten().enumerate() {
            let v = self.number(&c.header, c.index)? * c.to_si;
            let extent = crate::model::payload::MAX_PAYLOAD_EXTENT_M;
            if !check::within(v, -extent, extent) {
                return Err(self.err(format!(
                    "column '{}' must be within ±{} m of the link's origin (got {})",
                    c.header,
                    check::show(extent),
                    given(v / c.to_si)
                )));
            }
            link_from_mass[k] = v;
        }
        Ok(Some(Payload {
            link: link.to_string(),
            mass_kg,
            link_from_mass,
            box_m: None,
        }))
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

    /// The joint values in the URDF's terms (the file's through its couplings), each checked by
    /// [`check_joint_value`].
    fn joint_values(&self) -> Result<Vec<f64>, DataError> {
        let robot = self.reader.robot;
        let couplings = self.reader.couplings;
        let columns = &self.reader.columns.joints;
        let file_q = (columns.iter())
            .map(|c| Ok(self.number(&c.header, c.index)? * c.to_si))
            .collect::<Result<Vec<f64>, DataError>>()?;
        let q = couplings.urdf_from_file(&file_q);
        for (m, &v) in q.iter().enumerate() {
            // A column that names its unit needs no hint at one.
            let named = columns[m].header != self.reader.joint_names[m];
            check_joint_value(robot, m, v).map_err(|e| {
                let e = match (named, e) {
                    (true, ValueError::Joint { joint, value, unit, rule }) => ValueError::Joint {
                        rule: rule.split("; in ").next().unwrap_or(&rule).to_string()
                            + &format!("; the column '{}' holds {}", columns[m].header, given(file_q[m] / columns[m].to_si)),
                        joint,
                        value,
                        unit,
                    },
                    (_, e) => e,
                };
                self.err(match couplings.of_joint(m) {
                    Some(c) => format!("{e}, its value by the coupling {c}"),
                    // A controller's coupled joint (J3 from the horizontal) reads so, unless
                    // another unit would fit (the likelier mistake, named already).
                    None if robot.movable_parent(m).is_some() && !e.to_string().contains("would fit") => format!(
                        "{e}; if the controller measures '{}' from another joint's link, give rig identify the coupling (--couple, e.g. '{0}={0}+{}')",
                        self.reader.joint_names[m],
                        robot.movable_parent(m).map_or("", |p| self.reader.joint_names[p])
                    ),
                    None => e.to_string(),
                })
            })?;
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
            points,
            approach,
            payload,
        } = data;
        let Some(&s) = self.index.get(&(group, id)) else {
            self.index.insert((group, id), self.samples.len());
            self.samples.push(Sample {
                group,
                id,
                q,
                points,
                approach,
                payload,
            });
            return Ok(());
        };
        let group_text = group.name(row.reader.robot);
        let sample = &mut self.samples[s];
        if sample.approach != approach {
            let first = sample.points[0].line;
            return Err(row.err(format!(
                "sample {id} of group '{group_text}' has other approach_* values than on line {first}: rows of one sample must share them"
            )));
        }
        if sample.payload != payload {
            let first = sample.points[0].line;
            let (a, b) = (sample.payload.as_ref(), payload.as_ref());
            let what = match (a.map(|p| p.mass_kg), b.map(|p| p.mass_kg)) {
                (x, y) if x != y => "payload_kg",
                _ if a.map(|p| &p.link) != b.map(|p| &p.link) => "payload_link",
                _ => "payload offset (payload_x, payload_y, payload_z)",
            };
            return Err(row.err(format!(
                "sample {id} of group '{group_text}' has another {what} than on line {first}: rows of one sample share its payload (a configuration measured under another payload is a sample of its own number)"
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
        for point in points {
            if let Some(other) = sample.point_of(point.end) {
                return Err(row.err(format!(
                    "end '{}' is measured twice in sample {id} of group '{group_text}' (also on line {})",
                    row.reader.robot.link(point.end).name,
                    other.line
                )));
            }
            // Exactly: a sample holds one row per end, and the default growth would reserve four.
            sample.points.reserve_exact(1);
            sample.points.push(point);
        }
        Ok(())
    }
}

/// The columns of the file's header line, or the refusal naming the file.
fn read_header<R: Read>(
    csv: &mut csv::Reader<R>,
    source_name: &str,
    robot: &Robot,
) -> Result<Columns, DataError> {
    let headers = csv.headers().map_err(|e| {
        overrun(source_name, &e).unwrap_or_else(|| DataError::Header {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })
    })?;
    Columns::of(headers, robot).map_err(|message| DataError::Header {
        source_name: source_name.to_string(),
        message,
    })
}

/// Refuses a file whose leading `# coupling:` lines (as the rig writes them through couplings,
/// [`super::COUPLING_COMMENT`]) state other couplings than those it is read with: its joint
/// values would be read as the URDF's, or through the wrong map. Names the first such line.
fn check_stated_couplings(
    leading: &[(u64, String)],
    source_name: &str,
    robot: &Robot,
    read_with: &Couplings,
) -> Result<(), DataError> {
    let stated: Vec<(u64, &str)> = (leading.iter())
        .filter_map(|(line, text)| {
            Some((*line, text.strip_prefix(super::COUPLING_COMMENT)?.trim()))
        })
        .collect();
    let Some(&(line, _)) = stated.first() else {
        return Ok(());
    };
    let err = |message: String| DataError::Row {
        source_name: source_name.to_string(),
        line,
        message,
    };
    let texts: Vec<&str> = stated.iter().map(|(_, t)| *t).collect();
    let stated = Couplings::parse(&texts, robot)
        .map_err(|e| err(format!("states a coupling the robot cannot have: {e}")))?;
    if stated.same_map(read_with) {
        return Ok(());
    }
    let flags = (stated.flag_texts().iter())
        .map(|t| format!("--couple '{t}'"))
        .collect::<Vec<_>>()
        .join(" ");
    Err(err(match read_with.is_empty() {
        true => format!(
            "the file states the couplings {stated}: its joint values are the controller's; give rig identify the coupling, {flags}"
        ),
        false => format!(
            "the file states the couplings {stated}, but they were given as {read_with}: {flags}"
        ),
    }))
}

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
//!
//! Columns may come in any order; unknown columns are an error (so a misspelt joint is caught).
//! Every error names the file and the line.

use std::collections::HashMap;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Point3, Quaternion, UnitQuaternion};

use crate::robot::Robot;

/// Which calibration group a sample belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Group {
    /// Calibration of the movable joint with this configuration index.
    Joint(usize),
    /// Held out for testing.
    Test,
}

/// One measured calibration point.
#[derive(Debug, Clone, PartialEq)]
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
    mut rng: Option<&mut crate::random::Rng>,
) -> Vec<PointMeasurement> {
    ends.iter()
        .map(|&e| {
            let n = match rng.as_deref_mut() {
                Some(r) => nalgebra::Vector3::from_fn(|_, _| crate::random::normal(r)),
                None => nalgebra::Vector3::zeros(),
            };
            PointMeasurement {
                end: e,
                point_in_world: Point3::from(world_from_link[e].translation.vector + n * noise_m),
                world_from_plate_rotation: None,
                covariance_m2: (noise_m > 0.0).then(|| Matrix3::identity() * noise_m.powi(2)),
                line: 0,
            }
        })
        .collect()
}

/// One configuration of the robot and the points measured there.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub group: Group,
    /// The sample number within its group.
    pub id: u64,
    /// Joint values, one per movable joint, in configuration order.
    pub q: Vec<f64>,
    pub points: Vec<PointMeasurement>,
}

impl Sample {
    /// The measurement of end `end` (a link index), if present.
    pub fn point_of(&self, end: usize) -> Option<&PointMeasurement> {
        self.points.iter().find(|p| p.end == end)
    }
}

/// A set of measurements for one robot.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeasurementSet {
    pub samples: Vec<Sample>,
}

/// Why a measurement file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{source_name}: header: {message}")]
    Header {
        source_name: String,
        message: String,
    },
    #[error("{source_name} line {line}: {message}")]
    Row {
        source_name: String,
        line: u64,
        message: String,
    },
    #[error("{source_name}: no measurement rows")]
    Empty { source_name: String },
    #[error("cannot write measurements: {0}")]
    Write(String),
}

const FIXED_COLUMNS: [&str; 6] = ["group", "sample", "end", "x", "y", "z"];
const ORIENTATION_COLUMNS: [&str; 4] = ["qw", "qx", "qy", "qz"];
const COVARIANCE_COLUMNS: [&str; 6] = [
    "cov_xx_m2",
    "cov_xy_m2",
    "cov_xz_m2",
    "cov_yy_m2",
    "cov_yz_m2",
    "cov_zz_m2",
];

/// Whether `name` is one of the file format's own columns (or the `test` group), so that a joint
/// of that name could not be told from it: such joint names are refused where URDFs are read.
pub fn is_reserved_name(name: &str) -> bool {
    name == "test"
        || FIXED_COLUMNS.contains(&name)
        || ORIENTATION_COLUMNS.contains(&name)
        || COVARIANCE_COLUMNS.contains(&name)
}

impl MeasurementSet {
    /// Reads a measurement file for `robot`.
    pub fn read_csv(path: &Path, robot: &Robot) -> Result<MeasurementSet, DataError> {
        let file = std::fs::File::open(path).map_err(|source| DataError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_reader(file, &path.display().to_string(), robot)
    }

    /// Reads measurements from any reader; `source_name` prefixes every error.
    pub fn from_reader(
        reader: impl Read,
        source_name: &str,
        robot: &Robot,
    ) -> Result<MeasurementSet, DataError> {
        let header_err = |message: String| DataError::Header {
            source_name: source_name.to_string(),
            message,
        };
        let mut csv = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(reader);
        let headers = csv
            .headers()
            .map_err(|e| header_err(e.to_string()))?
            .clone();
        let mut column: HashMap<&str, usize> = HashMap::new();
        let joint_names = robot.movable_names();
        for (i, name) in headers.iter().enumerate() {
            let known = FIXED_COLUMNS.contains(&name)
                || ORIENTATION_COLUMNS.contains(&name)
                || COVARIANCE_COLUMNS.contains(&name)
                || joint_names.contains(&name);
            if !known {
                return Err(header_err(format!(
                    "unknown column '{name}' (expected group, sample, end, x, y, z, optional qw, qx, qy, qz and cov_xx_m2 ... cov_zz_m2, and the movable joints of '{}': {})",
                    robot.name(),
                    joint_names.join(", ")
                )));
            }
            if column.insert(name, i).is_some() {
                return Err(header_err(format!("column '{name}' appears twice")));
            }
        }
        for name in FIXED_COLUMNS.iter().chain(joint_names.iter()) {
            if !column.contains_key(name) {
                return Err(header_err(format!("missing column '{name}'")));
            }
        }
        let n_orient = ORIENTATION_COLUMNS
            .iter()
            .filter(|c| column.contains_key(*c))
            .count();
        if n_orient != 0 && n_orient != 4 {
            return Err(header_err(
                "orientation needs all four columns qw, qx, qy, qz, or none".to_string(),
            ));
        }
        let n_cov = COVARIANCE_COLUMNS
            .iter()
            .filter(|c| column.contains_key(*c))
            .count();
        if n_cov != 0 && n_cov != 6 {
            return Err(header_err(
                "covariance needs all six columns cov_xx_m2, cov_xy_m2, cov_xz_m2, cov_yy_m2, cov_yz_m2, cov_zz_m2, or none".to_string(),
            ));
        }
        let joint_cols: Vec<usize> = joint_names.iter().map(|n| column[n]).collect();
        let mut samples: Vec<Sample> = Vec::new();
        let mut index: HashMap<(Group, u64), usize> = HashMap::new();
        for record in csv.records() {
            let record = record.map_err(|e| DataError::Row {
                source_name: source_name.to_string(),
                line: e.position().map_or(0, |p| p.line()),
                message: e.to_string(),
            })?;
            let line = record.position().map_or(0, |p| p.line());
            let row_err = |message: String| DataError::Row {
                source_name: source_name.to_string(),
                line,
                message,
            };
            let field = |name: &str| record.get(column[name]).unwrap_or("");
            let number = |name: &str| -> Result<f64, DataError> {
                let text = field(name);
                match text.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    Ok(_) => Err(row_err(format!("column '{name}' is not finite ('{text}')"))),
                    Err(_) => Err(row_err(format!(
                        "column '{name}' is not a number ('{text}')"
                    ))),
                }
            };
            let group_text = field("group");
            let group = if group_text == "test" {
                Group::Test
            } else {
                match robot.movable_index_by_name(group_text) {
                    Some(m) => Group::Joint(m),
                    None => {
                        return Err(row_err(format!(
                            "group '{group_text}' is neither 'test' nor a movable joint of '{}' ({})",
                            robot.name(),
                            joint_names.join(", ")
                        )));
                    }
                }
            };
            let id_text = field("sample");
            let id: u64 = id_text.parse().map_err(|_| {
                row_err(format!(
                    "column 'sample' is not a whole number ('{id_text}')"
                ))
            })?;
            let end_text = field("end");
            let end = robot.link_index(end_text).ok_or_else(|| {
                row_err(format!(
                    "end '{end_text}' is not a link of '{}'",
                    robot.name()
                ))
            })?;
            let mut q = Vec::with_capacity(joint_cols.len());
            for name in &joint_names {
                q.push(number(name)?);
            }
            let point_in_world = Point3::new(number("x")?, number("y")?, number("z")?);
            let world_from_plate_rotation = if n_orient == 4 {
                let w = number("qw")?;
                let quat = Quaternion::new(w, number("qx")?, number("qy")?, number("qz")?);
                let norm = quat.norm();
                if (norm - 1.0).abs() > 1e-6 {
                    return Err(row_err(format!(
                        "orientation (qw, qx, qy, qz) is not a unit quaternion (norm {norm})"
                    )));
                }
                Some(UnitQuaternion::from_quaternion(quat))
            } else {
                None
            };
            let covariance_m2 = if n_cov == 6 {
                let v: Vec<f64> = COVARIANCE_COLUMNS
                    .iter()
                    .map(|c| number(c))
                    .collect::<Result<_, _>>()?;
                let cov = Matrix3::new(v[0], v[1], v[2], v[1], v[3], v[4], v[2], v[4], v[5]);
                if cov.cholesky().is_none() {
                    return Err(row_err(
                        "covariance (cov_*_m2) is not positive definite".to_string(),
                    ));
                }
                Some(cov)
            } else {
                None
            };
            let measurement = PointMeasurement {
                end,
                point_in_world,
                world_from_plate_rotation,
                covariance_m2,
                line,
            };
            match index.get(&(group, id)) {
                Some(&s) => {
                    let sample = &mut samples[s];
                    if let Some((k, _)) = sample
                        .q
                        .iter()
                        .zip(&q)
                        .enumerate()
                        .find(|(_, (a, b))| a != b)
                    {
                        let first = sample.points[0].line;
                        return Err(row_err(format!(
                            "sample {id} of group '{group_text}' has {} = {} here but {} on line {first}: rows of one sample must share their joint values",
                            joint_names[k], q[k], sample.q[k]
                        )));
                    }
                    if let Some(other) = sample.point_of(end) {
                        return Err(row_err(format!(
                            "end '{end_text}' is measured twice in sample {id} of group '{group_text}' (also on line {})",
                            other.line
                        )));
                    }
                    sample.points.push(measurement);
                }
                None => {
                    index.insert((group, id), samples.len());
                    samples.push(Sample {
                        group,
                        id,
                        q,
                        points: vec![measurement],
                    });
                }
            }
        }
        if samples.is_empty() {
            return Err(DataError::Empty {
                source_name: source_name.to_string(),
            });
        }
        Ok(MeasurementSet { samples })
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

    /// Whether every point carries a covariance.
    pub fn has_covariance(&self) -> bool {
        self.samples
            .iter()
            .flat_map(|s| &s.points)
            .all(|p| p.covariance_m2.is_some())
    }

    /// Writes the set in the CSV format above (orientation and covariance columns when every
    /// point has them).
    pub fn write_csv(&self, writer: impl Write, robot: &Robot) -> Result<(), DataError> {
        let err = |e: csv::Error| DataError::Write(e.to_string());
        let orient = !self.samples.is_empty() && self.has_orientation();
        let cov = !self.samples.is_empty() && self.has_covariance();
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
        w.write_record(&header).map_err(err)?;
        for s in &self.samples {
            let group = match s.group {
                Group::Joint(m) => robot.movable(m).name.clone(),
                Group::Test => "test".to_string(),
            };
            for p in &s.points {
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
                w.write_record(&row).map_err(err)?;
            }
        }
        w.flush().map_err(|e| DataError::Write(e.to_string()))?;
        Ok(())
    }
}

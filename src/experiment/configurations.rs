//! Configuration files: joint configurations a user lists in a CSV file, one per row, as a list
//! plan (`plan.kind = "list"`, docs/guide/design.md) and `rig design --candidates` read them,
//! and the joint columns `rig compensate`'s targets file shares with them.
//!
//! Every movable joint has one column, in the controller's values as a measurement file names
//! them (`NAME`, SI; `NAME_deg`, `NAME_rad`, `NAME_mm`, `NAME_m`), through the scenario's
//! couplings; each value is within the joint's limits. Optional columns: `group` (a movable
//! joint's name, `pose` or `test`; `pose` when absent), `sample` (the sample number within its
//! group; by default the rows of the group so far), and `kind`, the column of the program
//! `rig design` writes (`sample`, or `waypoint` for a row the robot only passes through, which
//! is skipped: a plan's waypoints come from its approach). `#` starts a comment line.

use std::collections::HashMap;
use std::path::Path;

use crate::check;
use crate::input::{InputError, Kind};
use crate::measure::measurement::Group;
use crate::measure::measurement::units::unit_of;
use crate::model::coupling::Couplings;
use crate::model::robot::Robot;

/// Most configurations a file may list.
pub const MAX_CONFIGURATIONS: usize = 100_000;

/// One configuration of a file.
#[derive(Debug, Clone, PartialEq)]
pub struct Listed {
    pub group: Group,
    /// The sample number within its group.
    pub id: u64,
    /// Every movable joint's value (URDF values after the couplings), configuration order.
    pub q: Vec<f64>,
    /// The file's line that gives it.
    pub line: u64,
}

/// Why a configuration file cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigurationsError {
    #[error("{0}")]
    Input(String),
    #[error("{file}: {message}")]
    File { file: String, message: String },
    #[error("{file} line {line}: {message}")]
    Row {
        file: String,
        line: u64,
        message: String,
    },
}

impl From<InputError> for ConfigurationsError {
    fn from(e: InputError) -> Self {
        ConfigurationsError::Input(e.to_string())
    }
}

/// Every movable joint's column and its factor to SI.
#[derive(Debug, Clone, PartialEq)]
pub struct JointColumns(Vec<(usize, f64)>);

impl JointColumns {
    /// The joints' columns of `header`, when it names the joints (all of them, or none: `None`);
    /// an error when it names some but not all, or one twice.
    pub fn of(header: &csv::StringRecord, robot: &Robot) -> Result<Option<JointColumns>, String> {
        let mut found: Vec<Option<(usize, f64)>> = vec![None; robot.dof()];
        for (c, h) in header.iter().enumerate() {
            let (name, to_si) = match unit_of(h, robot)? {
                Some(unit) => (unit.column, unit.to_si),
                None => (h.to_string(), 1.0),
            };
            if let Some(m) = robot.movable_index_by_name(&name) {
                if found[m].is_some() {
                    return Err(format!("joint '{name}' has two columns"));
                }
                found[m] = Some((c, to_si));
            }
        }
        if found.iter().all(Option::is_none) {
            return Ok(None);
        }
        let missing: Vec<&str> = (found.iter().enumerate())
            .filter(|(_, f)| f.is_none())
            .map(|(m, _)| robot.movable(m).name.as_str())
            .collect();
        if !missing.is_empty() {
            return Err(format!(
                "the header gives some joints' values but not {}: give every joint's or none",
                missing.join(", ")
            ));
        }
        Ok(Some(JointColumns(found.into_iter().flatten().collect())))
    }

    /// Whether column `c` is a joint's.
    pub fn has(&self, c: usize) -> bool {
        self.0.iter().any(|(j, _)| *j == c)
    }

    /// A row's configuration (the controller's values, through `couplings`) as URDF values,
    /// each within its joint's limits.
    pub fn configuration(
        &self,
        record: &csv::StringRecord,
        robot: &Robot,
        couplings: &Couplings,
    ) -> Result<Vec<f64>, String> {
        let mut file_q = Vec::with_capacity(self.0.len());
        for (m, &(c, to_si)) in self.0.iter().enumerate() {
            let name = &robot.movable(m).name;
            let cell = record.get(c).unwrap_or_default();
            let v = check::parse_f64(cell).map_err(|e| format!("{name}: {e}"))? * to_si;
            file_q.push(v);
        }
        let q = couplings.urdf_from_file(&file_q);
        for (m, v) in q.iter().enumerate() {
            let r = robot.movable(m).range();
            if !(r.lower..=r.upper).contains(v) {
                let motion = robot.movable_motion(m);
                let scale = motion.user_scale();
                let unit = motion.user_unit_suffix();
                // A value too large to show in degrees is shown as given, in SI.
                let at = match (v / scale).is_finite() {
                    true => format!("{}{unit}", check::show(v / scale)),
                    false => format!("{} (SI)", check::show(*v)),
                };
                return Err(format!(
                    "joint '{}' at {at} is outside its limits [{}{unit}, {}{unit}]",
                    robot.movable(m).name,
                    check::show(r.lower / scale),
                    check::show(r.upper / scale),
                ));
            }
        }
        Ok(q)
    }
}

/// The optional columns of a configuration file.
const OTHER_COLUMNS: [&str; 3] = ["group", "sample", "kind"];

/// The configurations `path` lists (see the module docs), in its order, for `robot` whose
/// controller's values pass through `couplings`; every row checked, (group, sample) pairs once.
pub fn read(
    path: &Path,
    robot: &Robot,
    couplings: &Couplings,
) -> Result<Vec<Listed>, ConfigurationsError> {
    let file = check::escape(&path.display().to_string()).to_string();
    let (mut reader, skipped) = crate::input::csv_records(path, Kind::Measurements)?;
    let file_error = |message: String| ConfigurationsError::File {
        file: file.clone(),
        message,
    };
    let header = reader.headers().map_err(|e| file_error(e.to_string()))?;
    let header = Header::of(header, robot).map_err(&file_error)?;
    let mut out: Vec<Listed> = Vec::new();
    let mut seen = Seen::default();
    for record in reader.records() {
        let record = record.map_err(|e| file_error(e.to_string()))?;
        let line = record.position().map_or(0, |p| skipped.line(p.line()));
        let row_error = |message: String| ConfigurationsError::Row {
            file: file.clone(),
            line,
            message,
        };
        if out.len() == MAX_CONFIGURATIONS {
            return Err(row_error(format!(
                "more than {MAX_CONFIGURATIONS} configurations"
            )));
        }
        if let Some(listed) = header.row(&record, robot, couplings, &mut seen, line) {
            out.push(listed.map_err(row_error)?);
        }
    }
    if out.is_empty() {
        return Err(file_error("no configuration rows".into()));
    }
    Ok(out)
}

/// The rows read so far: each group's count, and the line of each (group, sample).
#[derive(Default)]
struct Seen {
    per_group: HashMap<Group, u64>,
    lines: HashMap<(Group, u64), u64>,
}

/// Where a configuration file's columns are.
struct Header {
    joints: JointColumns,
    group: Option<usize>,
    sample: Option<usize>,
    kind: Option<usize>,
}

impl Header {
    fn of(header: &csv::StringRecord, robot: &Robot) -> Result<Header, String> {
        let joints = JointColumns::of(header, robot)?.ok_or_else(|| {
            format!(
                "the header names no joint: give every movable joint's value ({})",
                robot.movable_names().join(", ")
            )
        })?;
        let at = |name: &str| header.iter().position(|h| h == name);
        for (c, h) in header.iter().enumerate() {
            if header.iter().filter(|o| *o == h).count() > 1 {
                return Err(format!("column '{}' is given twice", check::escape(h)));
            }
            if !joints.has(c) && !OTHER_COLUMNS.contains(&h) {
                return Err(format!(
                    "column '{}' is not one of a configuration file (every joint's value, as {}; group, sample, kind)",
                    check::escape(h),
                    robot.movable_names().join(", ")
                ));
            }
        }
        Ok(Header {
            joints,
            group: at("group"),
            sample: at("sample"),
            kind: at("kind"),
        })
    }

    /// The configuration of one row (`line`), `None` for a waypoint; `seen` the rows so far.
    fn row(
        &self,
        record: &csv::StringRecord,
        robot: &Robot,
        couplings: &Couplings,
        seen: &mut Seen,
        line: u64,
    ) -> Option<Result<Listed, String>> {
        let cell = |c: Option<usize>| c.map(|c| record.get(c).unwrap_or_default());
        match cell(self.kind) {
            None | Some("sample") => {}
            Some("waypoint") => return None,
            Some(other) => {
                return Some(Err(format!(
                    "kind '{}' is neither 'sample' nor 'waypoint'",
                    check::escape(other)
                )));
            }
        }
        let mut listed = || -> Result<Listed, String> {
            let group = match cell(self.group) {
                None => Group::Pose,
                Some(name) => Group::parse(name, robot).ok_or_else(|| {
                    format!(
                        "group '{}' is neither 'test', 'pose' nor a movable joint ({})",
                        check::escape(name),
                        robot.movable_names().join(", ")
                    )
                })?,
            };
            let count = seen.per_group.entry(group).or_insert(0);
            let id = match cell(self.sample) {
                None => *count,
                Some(text) => text.parse::<u64>().map_err(|_| {
                    format!("sample '{}' is not a whole number", check::escape(text))
                })?,
            };
            *count += 1;
            if let Some(twin) = seen.lines.insert((group, id), line) {
                return Err(format!(
                    "group '{}' sample {id} is listed twice (line {twin} too)",
                    group.name(robot)
                ));
            }
            let q = self.joints.configuration(record, robot, couplings)?;
            Ok(Listed { group, id, q, line })
        };
        Some(listed())
    }
}

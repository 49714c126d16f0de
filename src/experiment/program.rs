//! A robot program from an identified model (`rig compensate`, docs/guide/deploy.md): the
//! target points of a CSV file ([`read_targets`]), each sent through the model's inverse in the
//! file's order ([`program`]): the geometric inverse of its CPC model, or for the compensated
//! method its whole model's (the sag under the load, the backlash on the side each joint
//! arrives from), with a waypoint before each target where the joints approach
//! unidirectionally.
//!
//! A target is solved from the joint values the file gives with it (the configuration taught
//! for it), else from the target before (the first from the robot's home), so that a redundant
//! robot moves as little as the targets let it.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::check;
use crate::experiment::configurations::JointColumns;
use crate::experiment::plan::{self, Approach, Command};
use crate::identify::Identification;
use crate::identify::compensated::CompensatedInverseError;
use crate::input::{InputError, Kind};
use crate::measure::measurement::Group;
use crate::model::coupling::Couplings;
use crate::model::cpc::CpcModel;
use crate::model::inverse::{InverseError, PointTarget, inverse};
use crate::model::robot::Robot;

/// Most targets of a program.
pub const MAX_PROGRAM_TARGETS: usize = 100_000;

/// One target of a program: an end of the model sent to a point.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgramTarget {
    /// The end's index in the model.
    pub end: usize,
    pub point_in_world: Point3<f64>,
    /// The point as the file gives it (in its frame), mm.
    pub point_given_mm: [f64; 3],
    /// The joint values the file gives with it (the configuration taught for it, URDF values
    /// after the couplings): where its inverse starts, and with a held orientation the
    /// orientation it holds.
    pub start: Option<Vec<f64>>,
    /// The line of the targets file that gives it.
    pub line: u64,
}

/// One step of a program: a waypoint (passed through) or a target's commands.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The target reached (an index into the targets), or `None` for a waypoint.
    pub target: Option<usize>,
    /// Every movable joint's command, URDF values in configuration order.
    pub q: Vec<f64>,
}

/// Why there is no program.
#[derive(Debug, thiserror::Error)]
pub enum ProgramError {
    #[error(transparent)]
    Input(#[from] InputError),
    #[error("{file} line {line}: {message}")]
    Row {
        file: String,
        line: u64,
        message: String,
    },
    #[error("{file}: {message}")]
    File { file: String, message: String },
    #[error("{file} line {line}: {source}{hint}")]
    Inverse {
        file: String,
        line: u64,
        source: InverseError,
        /// What narrowed the limits, when a joint stopped at one.
        hint: &'static str,
    },
    #[error("{file} line {line}: {source}")]
    Compensated {
        file: String,
        line: u64,
        source: CompensatedInverseError,
    },
}

/// The targets of `path`: a header with `x_mm, y_mm, z_mm` (or `x_m, y_m, z_m`), unless
/// `model` has one end `target` (an end's name), and optionally every movable joint of `robot`
/// (as a measurement file names them, `NAME`, `NAME_deg`, `NAME_mm`: the controller's values,
/// through `couplings`), each column once and no other; one row per target, `#` comments. The
/// points are given in the frame `world_from_given` places in the measurement frame.
pub fn read_targets(
    path: &std::path::Path,
    model: &CpcModel,
    robot: &Robot,
    couplings: &Couplings,
    world_from_given: &Isometry3<f64>,
) -> Result<Vec<ProgramTarget>, ProgramError> {
    let file = check::escape(&path.display().to_string()).to_string();
    let (mut reader, skipped) = crate::input::csv_records(path, Kind::Measurements)?;
    let file_error = |message: String| ProgramError::File {
        file: file.clone(),
        message,
    };
    let header = reader
        .headers()
        .map_err(|e| file_error(e.to_string()))?
        .clone();
    let header = Header::of(&header, model, robot).map_err(&file_error)?;
    let mut out = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| file_error(e.to_string()))?;
        let line = record.position().map_or(0, |p| skipped.line(p.line()));
        if out.len() == MAX_PROGRAM_TARGETS {
            return Err(ProgramError::Row {
                file: file.clone(),
                line,
                message: format!("more than {MAX_PROGRAM_TARGETS} targets"),
            });
        }
        let target = header.target(&record, model, robot, couplings, line);
        let target = target.map_err(|message| ProgramError::Row {
            file: file.clone(),
            line,
            message,
        })?;
        out.push(ProgramTarget {
            point_in_world: world_from_given * target.point_in_world,
            ..target
        });
    }
    if out.is_empty() {
        return Err(file_error("no target rows".into()));
    }
    Ok(out)
}

/// What a targets file's header gives: the coordinates' columns and their unit, the target's
/// column, every joint's column and its factor to SI.
struct Header {
    xyz: [usize; 3],
    /// The coordinates' unit, m.
    scale: f64,
    unit: &'static str,
    target: Option<usize>,
    joints: Option<JointColumns>,
}

impl Header {
    fn of(header: &csv::StringRecord, model: &CpcModel, robot: &Robot) -> Result<Header, String> {
        let (xyz, scale, unit) = coordinate_columns(header)?;
        let target = header.iter().position(|h| h == "target");
        let joints = JointColumns::of(header, robot)?;
        let mut known: Vec<usize> = xyz.to_vec();
        known.extend(target);
        for (c, h) in header.iter().enumerate() {
            if header.iter().filter(|o| *o == h).count() > 1 {
                return Err(format!("column '{}' is given twice", check::escape(h)));
            }
            if !known.contains(&c) && !joints.as_ref().is_some_and(|j| j.has(c)) {
                return Err(format!(
                    "column '{}' is not one of a targets file (x{unit}, y{unit}, z{unit}, target, and every joint's value, as {})",
                    check::escape(h),
                    robot.movable_names().join(", ")
                ));
            }
        }
        if target.is_none() && model.ends.len() > 1 {
            let ends: Vec<&str> = model.ends.iter().map(|e| e.name.as_str()).collect();
            return Err(format!(
                "no 'target' column, and the model has {} ends ({}): name each row's",
                ends.len(),
                ends.join(", ")
            ));
        }
        Ok(Header {
            xyz,
            scale,
            unit,
            target,
            joints,
        })
    }

    /// The target of one row (`line`), its point in the file's frame.
    fn target(
        &self,
        record: &csv::StringRecord,
        model: &CpcModel,
        robot: &Robot,
        couplings: &Couplings,
        line: u64,
    ) -> Result<ProgramTarget, String> {
        let end = match self.target.map(|c| record.get(c).unwrap_or_default()) {
            None => 0,
            Some(name) => model.end_index(name).ok_or_else(|| {
                let ends: Vec<&str> = model.ends.iter().map(|e| e.name.as_str()).collect();
                format!(
                    "target '{}' is not an end of the model ({})",
                    check::escape(name),
                    ends.join(", ")
                )
            })?,
        };
        let mut given = [0.0; 3];
        for (v, (&c, axis)) in given.iter_mut().zip(self.xyz.iter().zip(["x", "y", "z"])) {
            let column = format!("{axis}{}", self.unit);
            let cell = record.get(c).unwrap_or_default();
            *v = check::parse_f64(cell).map_err(|e| format!("{column}: {e}"))?;
            if !check::within(*v * self.scale, -check::MAX_LENGTH_M, check::MAX_LENGTH_M) {
                return Err(format!(
                    "{column}: {} is farther than 10 km",
                    check::given(*v)
                ));
            }
        }
        let start = match &self.joints {
            None => None,
            Some(columns) => Some(columns.configuration(record, robot, couplings)?),
        };
        Ok(ProgramTarget {
            end,
            point_in_world: Point3::from(Vector3::from(given) * self.scale),
            point_given_mm: given.map(|v| v * self.scale * 1e3),
            start,
            line,
        })
    }
}

/// The columns of x, y and z, their unit (m per value) and its suffix: `_mm` or `_m`, all three
/// alike.
fn coordinate_columns(
    header: &csv::StringRecord,
) -> Result<([usize; 3], f64, &'static str), String> {
    for (suffix, scale) in [("_mm", 1e-3), ("_m", 1.0)] {
        let found: Vec<Option<usize>> = ["x", "y", "z"]
            .iter()
            .map(|a| header.iter().position(|h| h == format!("{a}{suffix}")))
            .collect();
        if let [Some(x), Some(y), Some(z)] = found[..] {
            return Ok(([x, y, z], scale, suffix));
        }
    }
    Err(format!(
        "the header ({}) has no x_mm, y_mm, z_mm (or x_m, y_m, z_m) columns",
        check::escape(&header.iter().collect::<Vec<_>>().join(","))
    ))
}

/// The program for `targets` (from `file`, named in errors) under the identified model `id` of
/// `nominal`, every joint approaching as `approach` says (one per movable joint) and kept
/// within its limits (less its pre-travel); with `hold_orientation`, each end frame keeps the
/// orientation the model gives it at its target's joint values.
pub fn program(
    id: &Identification,
    nominal: &Robot,
    targets: &[ProgramTarget],
    approach: &[Approach],
    hold_orientation: bool,
    file: &str,
) -> Result<Vec<Step>, ProgramError> {
    let model = &id.model;
    let ranges = plan::approach_ranges(nominal, approach);
    let wanted = |t: &ProgramTarget| {
        let orientation = (t.start.as_ref())
            .filter(|_| hold_orientation)
            .zip(model.ends[t.end].joint)
            .map(|(q, k)| model.world_from_moved(q)[k].rotation);
        vec![PointTarget {
            orientation,
            ..PointTarget::at(t.end, t.point_in_world)
        }]
    };
    if let Some(t) = targets
        .iter()
        .find(|t| hold_orientation && t.start.is_none())
    {
        return Err(ProgramError::Row {
            file: file.to_string(),
            line: t.line,
            message: "a held orientation is the one at the target's joint values, which the file does not give".into(),
        });
    }
    // Each target from its own joint values, or from the one before: the geometric solutions
    // chain, and start the compensated model's.
    let mut geometric: Vec<Vec<f64>> = Vec::with_capacity(targets.len());
    for t in targets {
        let start = (t.start.clone())
            .or_else(|| geometric.last().cloned())
            .unwrap_or_else(|| nominal.home());
        let q = inverse(model, &ranges, &wanted(t), &start).map_err(|source| {
            let at_limit = matches!(&source, InverseError::Unreachable { at_limits, .. } if !at_limits.is_empty());
            let narrowed = approach.iter().any(|a| a.pre_travel() > 0.0);
            ProgramError::Inverse {
                file: file.to_string(),
                line: t.line,
                source,
                hint: match at_limit && narrowed {
                    true => " (each joint's limits less its pre-travel, so that the waypoint before the target stays within them)",
                    false => "",
                },
            }
        })?;
        geometric.push(q);
    }
    let q = match &id.compensation {
        None => geometric,
        Some(c) => {
            let all: Vec<Vec<PointTarget>> = targets.iter().map(wanted).collect();
            // The side of every joint's last move into each target, from the home on.
            let arrivals = |q: &[Vec<f64>]| plan::approach_of(nominal, &commands(q, approach));
            (c.inverse_sequence(model, nominal, &ranges, &all, &geometric, arrivals)).map_err(
                |(k, source)| ProgramError::Compensated {
                    file: file.to_string(),
                    line: targets[k].line,
                    source,
                },
            )?
        }
    };
    Ok(steps(&q, approach))
}

/// The commands of `q` (one per target, in order) with their approach waypoints.
fn commands(q: &[Vec<f64>], approach: &[Approach]) -> Vec<Command> {
    (q.iter().enumerate())
        .map(|(k, q)| Command::approached(Group::Pose, k as u64, q, approach))
        .collect()
}

/// The program's steps: each target's waypoints, then the target.
fn steps(q: &[Vec<f64>], approach: &[Approach]) -> Vec<Step> {
    let mut out = Vec::with_capacity(2 * q.len());
    for (k, c) in commands(q, approach).into_iter().enumerate() {
        for w in c.waypoints {
            out.push(Step { target: None, q: w });
        }
        out.push(Step {
            target: Some(k),
            q: c.q,
        });
    }
    out
}

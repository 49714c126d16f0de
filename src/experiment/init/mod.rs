//! `rig init`: a scenario for a robot the rig has not seen, every choice made from the robot
//! and commented in the file it writes.
//!
//! * [`end`]: where the arm ends (the target's link when none is given), and which joints are
//!   the hand's.
//! * `place`: where the target sits on its link (off every joint's axis, facing out along the
//!   last joint's axis), checked to be measured at home by the scenario's own instrument, and
//!   the instrument's working distance.
//! * [`packages`]: where a URDF's `package://` meshes are, when nothing says.
//! * `text`: the scenario file itself, a TOML comment beside every choice.
//!
//! [`set_up`] makes the choices ([`Setup`]) or refuses the robot with the reason
//! ([`InitError`]); [`scenario_text`] writes them; [`check_loads`] reads the text back through the
//! scenario loader, so what `rig init` writes is a scenario that loads.

pub mod end;
pub mod packages;
mod place;
mod text;

use std::path::Path;

use crate::measure::view::ViewLoss;
use crate::model::robot::{LinkIndex, Robot};

pub use place::{ACROSS_M, MIN_AXIS_DISTANCE_M, MIN_SWEEP_RAD, Placed, STANDOFF_M};
pub use text::{Invocation, MASSLESS, scenario_text};

/// Joint plans for at most this many calibrated joints; above it, a poses plan.
pub const MAX_JOINT_PLAN_JOINTS: usize = 4;

/// The instrument `rig init` sets up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InitInstrument {
    /// A laser tracker and a reflector (`--tracker`, the default).
    Tracker,
    /// The stereo camera and a nine-disk plate (`--camera`).
    Camera,
}

impl InitInstrument {
    /// Its name in file names and flags.
    pub fn name(self) -> &'static str {
        match self {
            InitInstrument::Tracker => "tracker",
            InitInstrument::Camera => "camera",
        }
    }
}

/// Why `rig init` cannot set a robot up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InitError {
    #[error("robot '{robot}' has no movable joint: there is nothing to calibrate")]
    NoMovableJoint { robot: String },
    #[error(
        "robot '{robot}': every movable joint is a gripper's or a tool's (a mimic joint, a finger), so no link ends the arm: give --target LINK"
    )]
    NoArm { robot: String },
    #[error("the robot has no link '{link}'; the links a joint moves are: {known}")]
    UnknownLink { link: String, known: String },
    #[error(
        "no joint moves link '{link}', so a target on it tells nothing about the joints; the links a joint moves are: {known}"
    )]
    Unmoved { link: String, known: String },
    #[error(
        "link '{link}' is moved by joint '{joint}', which mimics '{leader}': the rig moves every joint on its own and cannot keep the two together, so put the target on a link no mimic joint moves (--target), or make '{joint}' fixed"
    )]
    MovedByMimic {
        link: String,
        joint: String,
        leader: String,
    },
    #[error(
        "no place on link '{link}' within {across_mm} mm of the last joint's axis lies {min_mm} mm from every joint's axis at home (the best is {best_mm} mm from '{joint}''s): give --target a link farther out"
    )]
    OnAxes {
        link: String,
        across_mm: String,
        min_mm: String,
        best_mm: String,
        joint: String,
    },
    #[error(
        "the {kind} on link '{link}' is not measured at home wherever it sits ({cause} at the last place tried: {xyz_mm} mm on the link): give --target another link, or write the scenario's [[targets]] and [placement] by hand"
    )]
    NotSeen {
        kind: &'static str,
        link: String,
        cause: String,
        xyz_mm: String,
    },
    #[error(
        "the robot is too big for the stereo camera's view: {why} from home, either way; the view, less the plate, reaches {view_mm} mm from its centre at {distance_mm} mm. Use --tracker, or a link nearer the joints' axes (--target)"
    )]
    TooBigForCamera {
        why: String,
        view_mm: String,
        distance_mm: String,
    },
    #[error(
        "the robot reaches {reach_mm} mm, so the tracker would stand {distance_mm} mm away and the target could leave its {max_mm} mm range: the rig cannot set this robot up for the tracker"
    )]
    TooBigForTracker {
        reach_mm: String,
        distance_mm: String,
        max_mm: String,
    },
}

/// The plan `rig init` chooses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanChoice {
    /// Joint by joint, each calibrated joint over its visible range (`range = "visible"`).
    VisibleJoints,
    /// Configurations drawn where the target is measurable (`kind = "poses"`).
    VisiblePoses,
}

/// How a plate's motion fits the camera's view, at the working distance.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraView {
    /// Half the view's smaller extent, less the plate's half size, m.
    pub half_view_m: f64,
    /// The joint whose smallest useful sweep ([`MIN_SWEEP_RAD`]) moves the plate farthest.
    pub joint: String,
    /// How far that sweep (joint plans), or every joint's at once (poses plans), moves it, m.
    pub moved_m: f64,
}

/// Every choice `rig init` makes for one robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Setup {
    pub instrument: InitInstrument,
    /// The link that carries the target.
    pub link: String,
    /// Whether the link was the user's (`--target`) rather than where the arm ends.
    pub link_given: bool,
    /// Where the target sits and faces, and the working distance.
    pub placed: Placed,
    /// The joints that move the target (calibrated), and the others (held).
    pub calibrated: Vec<String>,
    pub held: Vec<String>,
    pub plan: PlanChoice,
    /// Whether no link of the robot has an `<inertial>` (the derived physics then has no mass
    /// to take from the URDF).
    pub massless: bool,
}

impl Setup {
    /// The methods the scenario runs: the point method only with joint groups.
    pub fn methods(&self) -> &'static [&'static str] {
        match self.plan {
            PlanChoice::VisibleJoints => &["point", "refined", "compensated"],
            PlanChoice::VisiblePoses => &["refined", "compensated"],
        }
    }
}

/// The choices for `robot` (its meshes read, as the scenario will read them) with the target on
/// `target` (or where the arm ends) measured by `instrument`, or why the robot cannot be set up.
pub fn set_up(
    robot: &Robot,
    target: Option<&str>,
    instrument: InitInstrument,
) -> Result<Setup, InitError> {
    if robot.dof() == 0 {
        return Err(InitError::NoMovableJoint {
            robot: robot.name().to_string(),
        });
    }
    let (link, link_given) = match target {
        Some(name) => (given_link(robot, name)?, true),
        None => (
            end::arm_end(robot).ok_or_else(|| InitError::NoArm {
                robot: robot.name().to_string(),
            })?,
            false,
        ),
    };
    let calibrated: Vec<usize> = (0..robot.dof())
        .filter(|&m| robot.link_moves_with(link, m))
        .collect();
    let names = |keep: bool| -> Vec<String> {
        (0..robot.dof())
            .filter(|m| calibrated.contains(m) == keep)
            .map(|m| robot.movable(m).name.clone())
            .collect()
    };
    let plan = if calibrated.len() > MAX_JOINT_PLAN_JOINTS {
        PlanChoice::VisiblePoses
    } else {
        PlanChoice::VisibleJoints
    };
    let placed = place::place(robot, link, &calibrated, instrument, plan)?;
    Ok(Setup {
        instrument,
        link: robot.link(link).name.clone(),
        link_given,
        placed,
        calibrated: names(true),
        held: names(false),
        plan,
        massless: robot.links().iter().all(|l| l.inertial.is_none()),
    })
}

/// The link `name` of `robot`: one that a joint moves and no mimic joint moves.
fn given_link(robot: &Robot, name: &str) -> Result<LinkIndex, InitError> {
    let known = || moved_links(robot);
    let Some(link) = robot.link_index(name) else {
        return Err(InitError::UnknownLink {
            link: name.to_string(),
            known: known(),
        });
    };
    if robot.last_movable_of_link(link).is_none() {
        return Err(InitError::Unmoved {
            link: name.to_string(),
            known: known(),
        });
    }
    if let Some(j) = crate::model::target::mimic_above(robot, link) {
        return Err(InitError::MovedByMimic {
            link: name.to_string(),
            joint: j.name.clone(),
            leader: j.mimic.as_ref().map_or(String::new(), |m| m.joint.clone()),
        });
    }
    Ok(link)
}

/// Most link names an error lists.
const MAX_LISTED: usize = 40;

/// The names of the links some joint moves and no mimic joint moves, comma-separated (the
/// first [`MAX_LISTED`]).
pub(super) fn moved_links(robot: &Robot) -> String {
    let names: Vec<&str> = (robot.indexed_links())
        .filter(|(l, _)| {
            robot.last_movable_of_link(*l).is_some()
                && crate::model::target::mimic_above(robot, *l).is_none()
        })
        .map(|(_, link)| link.name.as_str())
        .collect();
    let mut text = names
        .iter()
        .take(MAX_LISTED)
        .map(|n| format!("'{n}'"))
        .collect::<Vec<_>>()
        .join(", ");
    if names.is_empty() {
        text = "none".into();
    } else if names.len() > MAX_LISTED {
        text.push_str(&format!(" and {} more", names.len() - MAX_LISTED));
    }
    text
}

/// Reads `text` back as the scenario file `path` would be read (its robot found relative to
/// `path`'s folder), so that what `rig init` writes is known to load.
pub fn check_loads(
    text: &str,
    path: &Path,
) -> Result<crate::experiment::scenario::ScenarioSet, crate::experiment::scenario::ScenarioError> {
    crate::experiment::scenario::parse(text, path)
}

/// The path of `file` relative to the folder `dir` (both absolute and free of `..`, as
/// [`std::fs::canonicalize`] gives them), with `/` between components: what a scenario in `dir`
/// writes to name `file`. `None` when they share no root (two Windows drives).
pub fn relative_path(dir: &Path, file: &Path) -> Option<String> {
    use std::path::Component;
    let d: Vec<Component> = dir.components().collect();
    let f: Vec<Component> = file.components().collect();
    let common = d.iter().zip(&f).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return None;
    }
    let mut parts: Vec<String> = vec!["..".to_string(); d.len() - common];
    for c in &f[common..] {
        parts.push(c.as_os_str().to_str()?.to_string());
    }
    Some(parts.join("/"))
}

/// `stem` made a plain word ([`crate::check::plain_name`]): characters a scenario's name may
/// not have become `_`, and a name not starting with a letter or digit gets `robot_` before it.
pub fn plain_name_from(stem: &str) -> String {
    let mut name: String = (stem.chars())
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.') {
                c
            } else {
                '_'
            }
        })
        .take(80)
        .collect();
    if !name.starts_with(|c: char| c.is_ascii_alphanumeric()) {
        name.insert_str(0, "robot_");
    }
    name
}

/// A view loss's text, for [`InitError::NotSeen`].
fn loss_text(loss: &ViewLoss) -> String {
    loss.to_string()
}

#[cfg(test)]
mod tests;

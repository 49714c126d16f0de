//! The URDF boundary: reading URDF files into a [`Robot`] and writing a `Robot` back as URDF.
//!
//! This is the only module that sees `urdf-rs` types. It maps URDF elements one to one onto the
//! rig's own types and rejects what the rig cannot model, naming the joint at fault:
//! floating, planar and spherical joints, a movable joint's zero axis, and (through
//! [`Robot::new`]) closed loops, a missing or ambiguous root, and every number out of its sane
//! range (see [`crate::check`] and the `robot` module).
//!
//! A file is read through [`crate::input`] (a regular file of at most
//! [`crate::check::MAX_URDF_BYTES`], lines of at most [`crate::check::MAX_URDF_LINE_BYTES`],
//! UTF-8). Reading then has three stages, so that no bad file gets past it and every error
//! names the file, the line and column, the link or joint and the element or attribute at fault:
//! 1. [quick-xml](quick_xml) checks that the text is well-formed XML with exactly one root element,
//!    `<robot>`, and nothing but comments, processing instructions, a declaration and a
//!    document type outside it, and valid XML names (quick-xml does not check them); then that
//!    the elements `urdf-rs` reads have the structure it expects (required attributes and
//!    children present, no element given twice, one shape per `<geometry>`, a known joint
//!    `type`, no text inside URDF elements) and that every number they hold is a finite `f64`
//!    ([`crate::check::parse_f64`]), with the right count of numbers (`xyz` has three). It also
//!    counts the links and movable joints, so that a huge file is refused
//!    ([`crate::check::MAX_LINKS`], [`crate::check::MAX_MOVABLE_JOINTS`]) before `urdf-rs`
//!    reads it. `urdf-rs` alone would silently skip a malformed number inside `xyz` and report
//!    positions in its own rewritten copy of the text. Entities other than XML's own are not
//!    expanded (an undefined one is an error).
//! 2. `urdf-rs` reads the checked text; its remaining complaints (e.g. the URDF 1.2 rules, an
//!    unbound namespace prefix) are passed on in plain words, with the line and column or the
//!    joint when it gives them.
//! 3. [`Robot::new`] validates the values; its error is placed at the element of the link or
//!    joint it names. Values that the conversion drops (the mass of a link given as zero or
//!    negative) are checked here before they go; so are a continuous joint's effort and
//!    velocity, at the place they were checked when the rig dropped them. A fixed joint's
//!    `<axis>` and `<limit>` and a continuous joint's position limits are dropped once their
//!    numbers have been checked in stage 1: the rig's types have no place for them.
//!
//! Upstream forms with one meaning are read as they mean (docs/guide/robots.md lists them): a
//! `<mimic>` is kept on its joint ([`crate::model::robot::Mimic`]), a fixed joint's axis and
//! mimic are dropped, and point-sized placeholder shapes (a box of sides 0 0 0, a sphere of
//! radius 0) are dropped.
//!
//! # Limitations
//! * `calibration` and `safety_controller` elements are dropped (their numbers must still read).
//! * Mesh geometry is kept for round trips; mesh files are not read here (a missing one is not
//!   an error), but afterwards by [`crate::model::mesh::load`] where a scenario asks for it.
//!   [`Robot::mesh_count`] tells a front end whether to say so.
//! * A link without `<inertial>` has no mass (urdf-rs reads it as mass 0; the rig treats a zero
//!   mass as "none given", and then ignores its inertia once it has checked it).
//! * Elements `urdf-rs` ignores (`<gazebo>`, `<transmission>`, unknown children) are not checked.
//! * Numbers are written with Rust's shortest round-trip formatting, so a written file reads back
//!   to the same `f64` values ([`to_string`] checks that the text it returns reads back).

mod outline;
mod precheck;
mod to_robot;
mod to_urdf;

#[cfg(test)]
mod tests;

use std::path::Path;

use crate::check::escape;
use crate::input::{InputError, Kind};
use crate::model::robot::{Robot, RobotError};

pub use crate::input::Location;
pub use to_urdf::rpy_from_rotation;

/// Why a URDF could not be read or written. Each message is complete in itself: no variant
/// exposes an inner error as its `source`, so a printed cause chain never repeats. Each is one
/// line: text from the file (names, attribute values) is shown escaped ([`escape`]).
#[derive(Debug, thiserror::Error)]
pub enum UrdfError {
    /// The file could not be read ([`crate::input`]: not a regular file, too large, a line
    /// too long, not UTF-8, or an I/O error).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The text is not well-formed XML, or not one `<robot>` element.
    #[error("{at}: not a well-formed URDF document: {}", escape(message))]
    Xml { at: Location, message: String },
    /// An element or attribute that `urdf-rs` reads is missing, repeated or malformed.
    #[error("{at}: {}", escape(message))]
    Element { at: Location, message: String },
    /// `urdf-rs` refused the (well-formed) document.
    #[error("{}: not valid URDF: {}", escape(source_name), escape(message))]
    Parse {
        source_name: String,
        message: String,
    },
    #[error(
        "{at}: joint '{}' is {}, which the rig does not model",
        escape(joint),
        escape(what)
    )]
    Unsupported {
        at: Location,
        joint: String,
        what: String,
    },
    /// The robot the URDF describes is not one the rig can use.
    #[error("{at}: {}", escape(&error.to_string()))]
    Robot {
        at: Location,
        error: Box<RobotError>,
    },
    #[error("cannot write URDF: {}", escape(.0))]
    Write(String),
}

impl UrdfError {
    /// The robot-level error, if this is one.
    pub fn robot_error(&self) -> Option<&RobotError> {
        match self {
            UrdfError::Robot { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// Reads and validates a URDF file.
pub fn load(path: &Path) -> Result<Robot, UrdfError> {
    let text = crate::input::read_to_string(path, Kind::Urdf)?;
    parse(&text, &path.display().to_string())
}

/// Parses and validates URDF text; `source_name` (usually the file name) prefixes every error.
pub fn parse(text: &str, source_name: &str) -> Result<Robot, UrdfError> {
    let outline = precheck::check_xml(text, source_name)?;
    let parsed = urdf_rs::read_from_string(text).map_err(|e| {
        let raw = e.to_string();
        // urdf-rs's XML parser gives a position in the original text.
        if let Some((line, column, reason)) = rusty_xml_position(&raw) {
            return UrdfError::Xml {
                at: Location {
                    source_name: source_name.to_string(),
                    line_column: Some((line, column)),
                },
                message: reason,
            };
        }
        let message = plain_urdf_rs_message(&raw);
        match outline.joint_named_in(&message) {
            Some(offset) => UrdfError::Element {
                at: outline.at(offset),
                message: format!("not valid URDF: {message}"),
            },
            None => UrdfError::Parse {
                source_name: source_name.to_string(),
                message,
            },
        }
    })?;
    to_robot::from_urdf(parsed, &outline)
}

/// Writes a robot as URDF text. The text is read back before it is returned, so that the rig
/// never writes a URDF it could not read.
pub fn to_string(robot: &Robot) -> Result<String, UrdfError> {
    let urdf = to_urdf::to_urdf(robot);
    let body = urdf_rs::write_to_string(&urdf).map_err(|e| UrdfError::Write(e.to_string()))?;
    let text = format!("<?xml version=\"1.0\"?>\n{body}\n");
    if let Err(e) = parse(&text, "the written URDF") {
        return Err(UrdfError::Write(format!(
            "robot '{}' would not read back: {e}",
            robot.name()
        )));
    }
    Ok(text)
}

/// Line, column and reason of an error of urdf-rs's XML parser (RustyXML), which reads
/// `Parse error; Line: 62, Column: 34, Reason: Unbound namespace prefix in tag name`.
fn rusty_xml_position(message: &str) -> Option<(usize, usize, String)> {
    let rest = &message[message.find("Line: ")? + "Line: ".len()..];
    let (line, rest) = rest.split_once(", Column: ")?;
    let (column, reason) = rest.split_once(", Reason: ")?;
    Some((
        line.trim().parse().ok()?,
        column.trim().parse().ok()?,
        reason.trim().to_string(),
    ))
}

/// A message of `urdf-rs` without parser internals: its own checks (URDF 1.2 limits and
/// shapes, `quat_xyzw`) speak plainly; the deserialiser's complaints about the document's shape
/// (token names, event types) do not, and are replaced by a plain sentence.
fn plain_urdf_rs_message(message: &str) -> String {
    const INTERNAL: [&str; 6] = ["XmlEvent", "Token", "token", "::", "&", "{"];
    let first_line = message.lines().next().unwrap_or("").trim();
    if first_line.is_empty() || INTERNAL.iter().any(|i| first_line.contains(i)) {
        "the elements do not have the structure URDF requires (urdf-rs could not read them)"
            .to_string()
    } else {
        first_line.to_string()
    }
}

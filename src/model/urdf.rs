//! The URDF boundary: reading URDF files into a [`Robot`] and writing a `Robot` back as URDF.
//!
//! This is the only module that sees `urdf-rs` types. It maps URDF elements one to one onto the
//! rig's own types and rejects what the rig cannot model, naming the joint at fault:
//! floating, planar and spherical joints, `mimic` joints, zero axes, and (through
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
//! # Limitations
//! * `calibration` and `safety_controller` elements are dropped (their numbers must still read).
//! * Mesh geometry is kept for round trips but no stage of the rig reads mesh files; a missing
//!   mesh file is not an error. [`Robot::mesh_count`] tells a front end whether to say so.
//! * A link without `<inertial>` has no mass (urdf-rs reads it as mass 0; the rig treats a zero
//!   mass as "none given", and then ignores its inertia once it has checked it).
//! * Elements `urdf-rs` ignores (`<gazebo>`, `<transmission>`, unknown children) are not checked.
//! * Numbers are written with Rust's shortest round-trip formatting, so a written file reads back
//!   to the same `f64` values ([`to_string`] checks that the text it returns reads back).

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Unit, UnitQuaternion, Vector3};
use quick_xml::events::{BytesStart, Event};

use crate::check::escape;
use crate::input::{InputError, Kind, line_column};
use crate::model::robot::{
    Dynamics, Geometry, Inertial, Joint, JointKind, JointRange, Limits, Link, Material, NameKind,
    Robot, RobotError, Shape,
};

pub use crate::input::Location;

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
    let outline = check_xml(text, source_name)?;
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
    from_urdf(parsed, &outline)
}

/// Writes a robot as URDF text. The text is read back before it is returned, so that the rig
/// never writes a URDF it could not read.
pub fn to_string(robot: &Robot) -> Result<String, UrdfError> {
    let urdf = to_urdf(robot);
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

/// What the XML check learnt: where each link and joint element starts, to place later errors.
struct Outline<'a> {
    text: &'a str,
    source_name: &'a str,
    /// Byte offsets of the `<link>` elements of each name, in document order.
    links: HashMap<String, Vec<usize>>,
    /// Byte offsets of the `<joint>` elements of each name, in document order.
    joints: HashMap<String, Vec<usize>>,
}

impl Outline<'_> {
    fn at(&self, offset: usize) -> Location {
        Location {
            source_name: self.source_name.to_string(),
            line_column: Some(line_column(self.text, offset)),
        }
    }

    fn file(&self) -> Location {
        Location {
            source_name: self.source_name.to_string(),
            line_column: None,
        }
    }

    fn element_of(&self, kind: NameKind, name: &str, occurrence: usize) -> Location {
        let map = match kind {
            NameKind::Link => &self.links,
            NameKind::Joint => &self.joints,
        };
        match map.get(name).and_then(|v| v.get(occurrence).or(v.last())) {
            Some(&offset) => self.at(offset),
            None => self.file(),
        }
    }

    fn joint(&self, name: &str) -> Location {
        self.element_of(NameKind::Joint, name, 0)
    }

    /// The offset of the joint an `urdf-rs` message names as `joint [NAME]`.
    fn joint_named_in(&self, message: &str) -> Option<usize> {
        let rest = &message[message.find("joint [")? + "joint [".len()..];
        let name = &rest[..rest.find(']')?];
        self.joints.get(name).and_then(|v| v.first().copied())
    }

    fn robot_error(&self, error: RobotError) -> UrdfError {
        let at = match error.culprit() {
            Some(c) => self.element_of(c.kind, c.name, c.occurrence),
            None => self.file(),
        };
        UrdfError::Robot {
            at,
            error: Box::new(error),
        }
    }
}

/// The URDF elements `urdf-rs` reads, by their place in the document.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Node {
    Robot,
    Link,
    Joint,
    Inertial,
    Visual,
    Collision,
    Geometry,
    Shape,
    Origin,
    Mass,
    Inertia,
    Material,
    Color,
    Texture,
    Axis,
    Limit,
    Dynamics,
    LinkRef,
    Mimic,
    Calibration,
    SafetyController,
    /// An element `urdf-rs` ignores (extensions such as `<gazebo>`), and all inside it.
    Unknown,
}

/// Children a node may have at most once.
const UNIQUE_CHILDREN: &[(Node, &[&str])] = &[
    (Node::Link, &["inertial"]),
    (Node::Inertial, &["origin", "mass", "inertia"]),
    (Node::Visual, &["origin", "geometry", "material"]),
    (Node::Collision, &["origin", "geometry"]),
    (Node::Material, &["color", "texture"]),
    (
        Node::Joint,
        &[
            "origin",
            "parent",
            "child",
            "axis",
            "limit",
            "dynamics",
            "mimic",
            "calibration",
            "safety_controller",
        ],
    ),
];

/// Children a node must have.
const REQUIRED_CHILDREN: &[(Node, &[&str])] = &[
    (Node::Joint, &["parent", "child"]),
    (Node::Inertial, &["mass", "inertia"]),
    (Node::Visual, &["geometry"]),
    (Node::Collision, &["geometry"]),
];

const SHAPES: [&str; 5] = ["box", "cylinder", "capsule", "sphere", "mesh"];
const JOINT_TYPES: [&str; 7] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// The node of element `name` inside `parent`.
fn child_node(parent: Node, name: &str) -> Node {
    use Node as N;
    match (parent, name) {
        (N::Robot, "link") => N::Link,
        (N::Robot, "joint") => N::Joint,
        (N::Robot, "material") | (N::Visual, "material") => N::Material,
        (N::Link, "inertial") => N::Inertial,
        (N::Link, "visual") => N::Visual,
        (N::Link, "collision") => N::Collision,
        (N::Inertial | N::Visual | N::Collision | N::Joint, "origin") => N::Origin,
        (N::Inertial, "mass") => N::Mass,
        (N::Inertial, "inertia") => N::Inertia,
        (N::Visual | N::Collision, "geometry") => N::Geometry,
        (N::Geometry, _) => N::Shape,
        (N::Material, "color") => N::Color,
        (N::Material, "texture") => N::Texture,
        (N::Joint, "parent" | "child") => N::LinkRef,
        (N::Joint, "axis") => N::Axis,
        (N::Joint, "limit") => N::Limit,
        (N::Joint, "dynamics") => N::Dynamics,
        (N::Joint, "mimic") => N::Mimic,
        (N::Joint, "calibration") => N::Calibration,
        (N::Joint, "safety_controller") => N::SafetyController,
        _ => N::Unknown,
    }
}

/// Required attributes of an element (`urdf-rs` has no default for them), and its numeric
/// attributes with their count of numbers.
fn attribute_rules(
    node: Node,
    element: &str,
    version: (u32, u32),
) -> (&'static [&'static str], Vec<(&'static str, usize)>) {
    use Node as N;
    let one = |names: &[&'static str]| names.iter().map(|n| (*n, 1)).collect::<Vec<_>>();
    match (node, element) {
        (N::Link, _) => (&["name"], vec![]),
        (N::Joint, _) => (&["name", "type"], vec![]),
        (N::Material, _) => (&["name"], vec![]),
        (N::LinkRef, _) => (&["link"], vec![]),
        (N::Origin, _) => {
            let mut numbers = vec![("xyz", 3), ("rpy", 3)];
            if version >= (1, 1) {
                numbers.push(("quat_xyzw", 4));
            }
            (&[], numbers)
        }
        (N::Axis, _) => (&["xyz"], vec![("xyz", 3)]),
        (N::Mass, _) => (&["value"], vec![("value", 1)]),
        (N::Inertia, _) => {
            const SIX: [&str; 6] = ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"];
            (&SIX, one(&SIX))
        }
        (N::Limit, _) => {
            let mut numbers = one(&["lower", "upper", "effort", "velocity"]);
            if version >= (1, 2) {
                // URDF 1.2 reads a velocity not given as "no limit".
                numbers.extend(one(&["acceleration", "deceleration", "jerk"]));
                (&[], numbers)
            } else {
                // Before 1.2, urdf-rs needs the velocity, whatever the joint's type.
                (&["velocity"], numbers)
            }
        }
        (N::Dynamics, _) => (&[], one(&["damping", "friction"])),
        (N::Mimic, _) => (&["joint"], one(&["multiplier", "offset"])),
        (N::Calibration, _) => (&[], one(&["rising", "falling"])),
        (N::SafetyController, _) => (
            &["k_velocity"],
            one(&[
                "soft_lower_limit",
                "soft_upper_limit",
                "k_position",
                "k_velocity",
            ]),
        ),
        (N::Color, _) => (&["rgba"], vec![("rgba", 4)]),
        (N::Texture, _) => (&["filename"], vec![]),
        (N::Shape, "box") => (&["size"], vec![("size", 3)]),
        (N::Shape, "cylinder" | "capsule") => (&["radius", "length"], one(&["radius", "length"])),
        (N::Shape, "sphere") => (&["radius"], one(&["radius"])),
        (N::Shape, "mesh") => (&["filename"], vec![("scale", 3)]),
        _ => (&[], vec![]),
    }
}

/// One open element during the XML check.
struct Open {
    node: Node,
    name: String,
    offset: usize,
    /// Names of the URDF children seen so far.
    children: Vec<String>,
}

impl Open {
    /// What is wrong with a child element `<name>` (local name `local`, node `node`) here, if
    /// anything: a non-shape in `<geometry>`, a second shape, or a second of a unique child.
    fn child_problem(&self, node: Node, name: &str, local: &str) -> Option<String> {
        if self.node == Node::Geometry && !SHAPES.contains(&local) {
            return Some(format!(
                "<{name}> is not a shape: <geometry> holds one of <{}>",
                SHAPES.join(">, <")
            ));
        }
        // <robot>'s children need no count (and counting them would cost time quadratic in
        // the number of links).
        if node == Node::Unknown || self.node == Node::Robot {
            return None;
        }
        let unique = UNIQUE_CHILDREN
            .iter()
            .any(|(n, c)| *n == self.node && c.contains(&local));
        let seen = self.children.iter().any(|c| c == local);
        let twice = (seen && unique) || (self.node == Node::Geometry && !self.children.is_empty());
        twice.then(|| {
            if self.node == Node::Geometry {
                "a second shape in <geometry>".to_string()
            } else {
                format!("<{name}> given twice in <{}>", self.name)
            }
        })
    }
}

/// Stage 1's walk through the document (see the module documentation): what it has seen so
/// far, and the context that its messages name.
struct XmlCheck<'a> {
    outline: Outline<'a>,
    stack: Vec<Open>,
    root_seen: bool,
    anything_seen: bool,
    version: (u32, u32),
    /// The link, joint or material being read (`link 'a'`), and which of its parts.
    owner: String,
    part: String,
    visuals: usize,
    collisions: usize,
    /// Counted here so that a huge file is refused before urdf-rs reads it all; with the
    /// offset of the first link and movable joint beyond the limits.
    link_count: usize,
    first_excess_link: usize,
    movable_count: usize,
    first_excess_joint: usize,
}

/// Stage 1 of reading (see the module documentation).
fn check_xml<'a>(text: &'a str, source_name: &'a str) -> Result<Outline<'a>, UrdfError> {
    let mut check = XmlCheck::new(text, source_name);
    let mut reader = quick_xml::Reader::from_str(text);
    reader.config_mut().check_comments = true;
    loop {
        let offset = reader.buffer_position() as usize;
        let event = reader.read_event().map_err(|e| {
            check.xml_error(reader.error_position() as usize, plain_xml_message(&e))
        })?;
        match event {
            Event::Start(e) => check.element(&e, offset, false, &reader)?,
            Event::Empty(e) => check.element(&e, offset, true, &reader)?,
            Event::End(_) => check.end_element()?,
            Event::Text(t) => check.text(&t, offset)?,
            Event::CData(_) | Event::GeneralRef(_) => check.text_at(offset)?,
            Event::Decl(_) => check.declaration(offset)?,
            Event::DocType(_) => check.document_type(offset)?,
            Event::Comment(_) | Event::PI(_) => check.anything_seen = true,
            Event::Eof => {
                check.end_of_document()?;
                break;
            }
        }
    }
    check.finish()
}

impl<'a> XmlCheck<'a> {
    fn new(text: &'a str, source_name: &'a str) -> XmlCheck<'a> {
        XmlCheck {
            outline: Outline {
                text,
                source_name,
                links: HashMap::new(),
                joints: HashMap::new(),
            },
            stack: Vec::new(),
            root_seen: false,
            anything_seen: false,
            version: (1, 0),
            owner: String::new(),
            part: String::new(),
            visuals: 0,
            collisions: 0,
            link_count: 0,
            first_excess_link: 0,
            movable_count: 0,
            first_excess_joint: 0,
        }
    }

    fn xml_error(&self, offset: usize, message: String) -> UrdfError {
        UrdfError::Xml {
            at: self.outline.at(offset),
            message,
        }
    }

    fn element_error(&self, offset: usize, message: String) -> UrdfError {
        UrdfError::Element {
            at: self.outline.at(offset),
            message,
        }
    }

    /// The context of a message: `link 'a', collision 2`, `joint 'j'` or `<robot>`.
    fn here(&self) -> String {
        context(&self.owner, &self.part)
    }

    /// A start tag `<name ...>` (or an empty element `<name .../>`) at `offset`.
    fn element(
        &mut self,
        e: &BytesStart<'_>,
        offset: usize,
        is_empty: bool,
        reader: &quick_xml::Reader<&[u8]>,
    ) -> Result<(), UrdfError> {
        self.anything_seen = true;
        let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        if !is_xml_name(&name) {
            return Err(self.xml_error(
                offset,
                format!("<{name}>: '{name}' is not an XML element name"),
            ));
        }
        // urdf-rs knows elements by their local name (without a namespace prefix).
        let local = String::from_utf8_lossy(e.local_name().as_ref()).into_owned();
        let node = self.node_of(&name, &local, offset)?;
        let attributes =
            read_attributes(e, reader, self.outline.text, offset).map_err(|(at, message)| {
                self.xml_error(at, format!("{}: <{name}>: {message}", self.here()))
            })?;
        self.enter(node, &attributes, offset);
        if node != Node::Unknown {
            self.check_attributes(node, &name, &local, &attributes, offset)?;
        }
        let open = Open {
            node,
            name,
            offset,
            children: Vec::new(),
        };
        if is_empty {
            self.close_element(&open)
        } else {
            self.stack.push(open);
            Ok(())
        }
    }

    /// The node of a new element, checked against its parent (or as the root element).
    fn node_of(&mut self, name: &str, local: &str, offset: usize) -> Result<Node, UrdfError> {
        let Some(parent) = self.stack.last_mut() else {
            if self.root_seen {
                return Err(self.xml_error(
                    offset,
                    format!(
                        "a second root element <{name}> after </robot>: a URDF holds one <robot>"
                    ),
                ));
            }
            if local != "robot" {
                return Err(
                    self.xml_error(offset, format!("the root element is <{name}>, not <robot>"))
                );
            }
            self.root_seen = true;
            return Ok(Node::Robot);
        };
        let node = child_node(parent.node, local);
        match parent.child_problem(node, name, local) {
            Some(what) => Err(self.element_error(offset, format!("{}: {what}", self.here()))),
            None => {
                if node != Node::Unknown && parent.node != Node::Robot {
                    parent.children.push(local.to_string());
                }
                Ok(node)
            }
        }
    }

    /// Notes what a new element starts: the URDF version, a link or joint (its place in the
    /// outline, the counts), and the context of later messages.
    fn enter(&mut self, node: Node, attributes: &[Attribute], offset: usize) {
        let get = |key: &str| attributes.iter().find(|a| a.key == key);
        let name = || get("name").map_or(String::new(), |a| a.value.clone());
        match node {
            Node::Robot => {
                if let Some(a) = get("version") {
                    self.version = urdf_version(&a.value);
                }
            }
            Node::Link => {
                let n = name();
                if n != crate::model::robot::MEASUREMENT_FRAME_LINK {
                    self.link_count += 1;
                    if self.link_count == crate::check::MAX_LINKS + 1 {
                        self.first_excess_link = offset;
                    }
                }
                self.outline
                    .links
                    .entry(n.clone())
                    .or_default()
                    .push(offset);
                self.owner = format!("link '{n}'");
                (self.visuals, self.collisions) = (0, 0);
            }
            Node::Joint => {
                let n = name();
                self.outline
                    .joints
                    .entry(n.clone())
                    .or_default()
                    .push(offset);
                let t = get("type").map_or("", |a| a.value.as_str());
                if matches!(t, "revolute" | "continuous" | "prismatic") {
                    self.movable_count += 1;
                    if self.movable_count == crate::check::MAX_MOVABLE_JOINTS + 1 {
                        self.first_excess_joint = offset;
                    }
                }
                self.owner = format!("joint '{n}'");
            }
            Node::Material if self.stack.len() == 1 => {
                self.owner = format!("material '{}'", name());
            }
            Node::Visual => {
                self.visuals += 1;
                self.part = format!("visual {}", self.visuals);
            }
            Node::Collision => {
                self.collisions += 1;
                self.part = format!("collision {}", self.collisions);
            }
            Node::Inertial => self.part = "<inertial>".to_string(),
            _ => {}
        }
    }

    /// The attributes of a URDF element: those required present, every number readable, a
    /// joint's type a URDF one.
    fn check_attributes(
        &self,
        node: Node,
        name: &str,
        local: &str,
        attributes: &[Attribute],
        offset: usize,
    ) -> Result<(), UrdfError> {
        let get = |key: &str| attributes.iter().find(|a| a.key == key);
        let (required, numbers) = attribute_rules(node, local, self.version);
        let here = self.here();
        for key in required {
            if get(key).is_none() {
                return Err(self
                    .element_error(offset, format!("{here}: <{name}> has no '{key}' attribute")));
            }
        }
        for (key, count) in numbers {
            if let Some(a) = get(key) {
                check_numbers(&a.value, count).map_err(|problem| {
                    self.element_error(a.offset, format!("{here}: <{name}> {key}: {problem}"))
                })?;
            }
        }
        if node == Node::Joint
            && let Some(a) = get("type")
            && !JOINT_TYPES.contains(&a.value.as_str())
        {
            let t = &a.value;
            return Err(self.element_error(
                a.offset,
                format!(
                    "{here}: type '{t}' is not a URDF joint type ({})",
                    JOINT_TYPES.join(", ")
                ),
            ));
        }
        Ok(())
    }

    /// An element ends: its required children must have been seen; its context ends.
    fn close_element(&mut self, open: &Open) -> Result<(), UrdfError> {
        close(open, &self.owner, &self.part).map_err(|m| self.element_error(open.offset, m))?;
        end_part(open.node, &mut self.owner, &mut self.part);
        Ok(())
    }

    fn end_element(&mut self) -> Result<(), UrdfError> {
        match self.stack.pop() {
            Some(open) => self.close_element(&open),
            None => Ok(()),
        }
    }

    /// Text at `offset`: an error unless it is only white space.
    fn text(&self, bytes: &[u8], offset: usize) -> Result<(), UrdfError> {
        let is_space = |b: &u8| matches!(b, b' ' | b'\t' | b'\r' | b'\n');
        match bytes.iter().position(|b| !is_space(b)) {
            Some(first) => self.text_at(offset + first),
            None => Ok(()),
        }
    }

    /// Text (or CDATA, or an entity reference) at `offset`, allowed only where urdf-rs ignores it.
    fn text_at(&self, offset: usize) -> Result<(), UrdfError> {
        text_error(&self.stack, &self.owner, &self.part, self.root_seen)
            .map_err(|m| self.xml_error(offset, m))
    }

    fn declaration(&mut self, offset: usize) -> Result<(), UrdfError> {
        let before = self.outline.text.get(..offset).unwrap_or("");
        if self.anything_seen || !before.trim_start_matches('\u{feff}').is_empty() {
            return Err(self.xml_error(
                offset,
                "the XML declaration <?xml ...?> must come first".to_string(),
            ));
        }
        self.anything_seen = true;
        Ok(())
    }

    fn document_type(&mut self, offset: usize) -> Result<(), UrdfError> {
        if self.root_seen || !self.stack.is_empty() {
            return Err(self.xml_error(
                offset,
                "a document type declaration after the root element".to_string(),
            ));
        }
        self.anything_seen = true;
        Ok(())
    }

    /// The end of the text: every element closed, and a `<robot>` seen.
    fn end_of_document(&self) -> Result<(), UrdfError> {
        let text = self.outline.text;
        if let Some(open) = self.stack.last() {
            return Err(self.xml_error(
                text.len(),
                format!(
                    "the document ends inside <{}> (opened at line {}, column {})",
                    open.name,
                    line_column(text, open.offset).0,
                    line_column(text, open.offset).1
                ),
            ));
        }
        if !self.root_seen {
            return Err(self.xml_error(
                text.len(),
                "no <robot> element: the document is empty".to_string(),
            ));
        }
        Ok(())
    }

    /// The outline, unless the document has too many links or movable joints.
    fn finish(self) -> Result<Outline<'a>, UrdfError> {
        let too_many = |offset: usize, error: RobotError| UrdfError::Robot {
            at: self.outline.at(offset),
            error: Box::new(error),
        };
        if self.link_count > crate::check::MAX_LINKS {
            return Err(too_many(
                self.first_excess_link,
                RobotError::TooManyLinks {
                    count: self.link_count,
                    max: crate::check::MAX_LINKS,
                },
            ));
        }
        if self.movable_count > crate::check::MAX_MOVABLE_JOINTS {
            return Err(too_many(
                self.first_excess_joint,
                RobotError::TooManyMovableJoints {
                    count: self.movable_count,
                    max: crate::check::MAX_MOVABLE_JOINTS,
                },
            ));
        }
        Ok(self.outline)
    }
}

/// `link 'a', collision 2` or `joint 'j'`, for messages.
fn context(owner: &str, part: &str) -> String {
    match (owner.is_empty(), part.is_empty()) {
        (true, _) => "<robot>".to_string(),
        (false, true) => owner.to_string(),
        (false, false) => format!("{owner}, {part}"),
    }
}

/// Leaves the message context of a link, joint, material or part when its element closes.
fn end_part(node: Node, owner: &mut String, part: &mut String) {
    match node {
        Node::Link | Node::Joint => {
            owner.clear();
            part.clear();
        }
        Node::Material if part.is_empty() => owner.clear(),
        Node::Visual | Node::Collision | Node::Inertial => part.clear(),
        _ => {}
    }
}

/// Checks the children an element must have, when it closes.
fn close(open: &Open, owner: &str, part: &str) -> Result<(), String> {
    let here = context(owner, part);
    for (n, required) in REQUIRED_CHILDREN {
        if *n == open.node {
            for r in *required {
                if !open.children.iter().any(|c| c == r) {
                    return Err(format!("{here}: <{}> has no <{r}>", open.name));
                }
            }
        }
    }
    if open.node == Node::Geometry && open.children.is_empty() {
        return Err(format!(
            "{here}: <geometry> has no shape (one of <{}>)",
            SHAPES.join(">, <")
        ));
    }
    Ok(())
}

/// Text is allowed only inside elements `urdf-rs` ignores.
fn text_error(stack: &[Open], owner: &str, part: &str, root_seen: bool) -> Result<(), String> {
    match stack.last() {
        None if root_seen => Err("text after the </robot> element".to_string()),
        None => Err("text before the <robot> element".to_string()),
        Some(open) if open.node != Node::Unknown => Err(format!(
            "{}: text inside <{}>, which holds only elements and attributes",
            context(owner, part),
            open.name
        )),
        Some(_) => Ok(()),
    }
}

/// One attribute of an element: its name, its unescaped value and its byte offset in the text.
struct Attribute {
    key: String,
    value: String,
    offset: usize,
}

/// The attributes of an element, or the byte offset and text of what is wrong with them.
fn read_attributes(
    e: &BytesStart<'_>,
    reader: &quick_xml::Reader<&[u8]>,
    text: &str,
    element_offset: usize,
) -> Result<Vec<Attribute>, (usize, String)> {
    use quick_xml::events::attributes::AttrError;
    let base = text.as_ptr() as usize;
    let offset_of = |bytes: &[u8], fallback: usize| {
        let p = bytes.as_ptr() as usize;
        if (base..base + text.len()).contains(&p) {
            p - base
        } else {
            fallback
        }
    };
    // quick-xml counts attribute positions from the byte after '<'.
    let tag = offset_of(e, element_offset + 1);
    let mut out = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|err| match err {
            AttrError::ExpectedEq(p) => (
                tag + p,
                "an attribute name must be followed by '='".to_string(),
            ),
            AttrError::ExpectedValue(p) => (tag + p, "'=' must be followed by a value".to_string()),
            AttrError::UnquotedValue(p) => {
                (tag + p, "an attribute value must be in quotes".to_string())
            }
            AttrError::ExpectedQuote(p, q) => (
                tag + p,
                format!("the attribute value has no closing {}", q as char),
            ),
            AttrError::Duplicated(p, first) => {
                let (l, c) = line_column(text, tag + first);
                (
                    tag + p,
                    format!("an attribute given twice (first at line {l}, column {c})"),
                )
            }
        })?;
        let offset = offset_of(a.key.as_ref(), element_offset);
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        if !is_xml_name(&key) {
            return Err((offset, format!("'{key}' is not an XML attribute name")));
        }
        let value = a
            .decode_and_unescape_value(reader.decoder())
            .map_err(|err| {
                // quick-xml prefixes a byte range ("at 5..6: ") that means nothing to a reader.
                let m = err.to_string();
                let m = match m.split_once(": ") {
                    Some((range, rest)) if range.starts_with("at ") => rest.to_string(),
                    _ => m,
                };
                (offset, format!("{key}: {m}"))
            })?
            .into_owned();
        out.push(Attribute { key, value, offset });
    }
    Ok(out)
}

/// Whether `name` is an XML name (a letter, `_` or `:`, then also digits, `-` and `.`; any
/// non-ASCII letter counts as a letter). quick-xml does not check names; urdf-rs's parser does.
fn is_xml_name(name: &str) -> bool {
    let mut chars = name.chars();
    let start = |c: char| c.is_alphabetic() || c == '_' || c == ':';
    chars.next().is_some_and(start)
        && chars.all(|c| start(c) || c.is_alphanumeric() || c == '-' || c == '.')
}

/// A quick-xml message without its category prefix (the variant already says it is XML).
fn plain_xml_message(e: &quick_xml::Error) -> String {
    let m = e.to_string();
    ["ill-formed document: ", "syntax error: "]
        .iter()
        .find_map(|p| m.strip_prefix(p))
        .unwrap_or(&m)
        .to_string()
}

/// Checks that `value` holds exactly `count` finite numbers.
fn check_numbers(value: &str, count: usize) -> Result<(), String> {
    let tokens: Vec<&str> = value.split_whitespace().collect();
    if tokens.len() != count {
        return Err(match count {
            1 => format!("'{value}' is not one number"),
            n => format!("'{value}' is not {n} numbers separated by spaces"),
        });
    }
    for t in tokens {
        crate::check::parse_f64(t).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The URDF version of the `version` attribute, as `urdf-rs` reads it (1.0 unless it reads).
fn urdf_version(v: &str) -> (u32, u32) {
    v.trim()
        .split_once('.')
        .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
        .unwrap_or((1, 0))
}

fn from_urdf(urdf: urdf_rs::Robot, outline: &Outline<'_>) -> Result<Robot, UrdfError> {
    let mut joints = Vec::with_capacity(urdf.joints.len());
    for j in &urdf.joints {
        joints.push(joint_from_urdf(j, outline)?);
    }
    let mut links = Vec::with_capacity(urdf.links.len());
    for l in &urdf.links {
        links.push(link_from_urdf(l).map_err(|e| outline.robot_error(e))?);
    }
    let materials = urdf.materials.iter().map(material_from_urdf).collect();
    Robot::new(urdf.name, links, joints, materials).map_err(|e| outline.robot_error(e))
}

/// One joint in the rig's types; refuses the joint types and `mimic` the rig does not model
/// and a movable joint's zero axis. A fixed joint's axis and limits, and a continuous joint's
/// position limits, are dropped (their numbers have been checked in stage 1).
fn joint_from_urdf(j: &urdf_rs::Joint, outline: &Outline<'_>) -> Result<Joint, UrdfError> {
    type Movable = fn(Unit<Vector3<f64>>, Limits) -> JointKind;
    let unsupported = |what: &str| UrdfError::Unsupported {
        at: outline.joint(&j.name),
        joint: j.name.clone(),
        what: what.to_string(),
    };
    let movable: Option<Movable> = match j.joint_type {
        urdf_rs::JointType::Revolute => Some(|axis, limits| JointKind::Revolute { axis, limits }),
        urdf_rs::JointType::Continuous => Some(|axis, limits| JointKind::Continuous {
            axis,
            effort: limits.effort,
            velocity: limits.velocity,
        }),
        urdf_rs::JointType::Prismatic => Some(|axis, limits| JointKind::Prismatic { axis, limits }),
        urdf_rs::JointType::Fixed => None,
        urdf_rs::JointType::Floating => return Err(unsupported("a floating joint")),
        urdf_rs::JointType::Planar => return Err(unsupported("a planar joint")),
        urdf_rs::JointType::Spherical => return Err(unsupported("a spherical joint")),
    };
    if let Some(m) = &j.mimic {
        return Err(unsupported(&format!("a mimic joint (of '{}')", m.joint)));
    }
    let kind = match movable {
        None => JointKind::Fixed,
        Some(make) => {
            let raw_axis = Vector3::from(j.axis.xyz.0);
            if !raw_axis.iter().all(|v| v.is_finite()) || raw_axis.norm() <= 1e-12 {
                return Err(outline.robot_error(RobotError::BadAxis(j.name.clone())));
            }
            // Scaled first, so that an axis of huge components does not overflow its norm.
            let axis = Unit::new_normalize(raw_axis / raw_axis.amax().max(f64::MIN_POSITIVE));
            let kind = make(axis, limits_from_urdf(&j.limit));
            if let JointKind::Continuous {
                effort, velocity, ..
            } = kind
            {
                // Checked here, before the links, as when the rig dropped these values, so
                // that a file with several faults reports the same one first.
                crate::model::robot::check_effort_velocity(&j.name, kind, effort, velocity)
                    .map_err(|e| outline.robot_error(e))?;
            }
            kind
        }
    };
    Ok(Joint {
        name: j.name.clone(),
        kind,
        parent: j.parent.link.clone(),
        child: j.child.link.clone(),
        parent_from_joint: pose_from_urdf(&j.origin),
        dynamics: j.dynamics.as_ref().map(|d| Dynamics {
            damping: d.damping,
            friction: d.friction,
        }),
    })
}

/// A `<limit>` as the rig keeps it. URDF 1.2 reads an effort or velocity not given as
/// infinite: the rig's "not given" is 0.
fn limits_from_urdf(l: &urdf_rs::JointLimit) -> Limits {
    let given = |v: f64| if v.is_infinite() && v > 0.0 { 0.0 } else { v };
    Limits {
        range: JointRange::new(l.lower, l.upper),
        effort: given(l.effort),
        velocity: given(l.velocity),
    }
}

/// URDF `origin` (xyz, then fixed-axis roll-pitch-yaw) as an isometry.
fn pose_from_urdf(p: &urdf_rs::Pose) -> Isometry3<f64> {
    crate::model::geometry::pose_from_xyz_rpy(p.xyz.0, p.rpy.0)
}

/// URDF roll-pitch-yaw of a rotation (`R = Rz(yaw)·Ry(pitch)·Rx(roll)`), accurate to rounding
/// everywhere, including at and near pitch = ±90° (where `asin`-based formulas lose half the
/// digits). Yaw is taken first from the first column; with it removed, the rest is
/// `Ry(pitch)·Rx(roll)`, whose entries give pitch and roll by `atan2` of well-scaled numbers.
pub fn rpy_from_rotation(rotation: &UnitQuaternion<f64>) -> (f64, f64, f64) {
    let r = rotation.to_rotation_matrix().into_inner();
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    let rest = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw).into_inner() * r;
    let pitch = (-rest[(2, 0)]).atan2(rest[(0, 0)]);
    let roll = (-rest[(1, 2)]).atan2(rest[(1, 1)]);
    (roll, pitch, yaw)
}

fn pose_to_urdf(p: &Isometry3<f64>) -> urdf_rs::Pose {
    let (roll, pitch, yaw) = rpy_from_rotation(&p.rotation);
    let t = p.translation.vector;
    urdf_rs::Pose {
        xyz: clean3(&t),
        rpy: urdf_rs::Vec3([clean(roll), clean(pitch), clean(yaw)]),
    }
}

/// Writes `-0` as `0` and a subnormal number (which the reader refuses, as it would read a
/// `1e-400`: too small to represent) as `0`, so files read cleanly.
fn clean(v: f64) -> f64 {
    if v == 0.0 || v.is_subnormal() { 0.0 } else { v }
}

fn clean3(v: &Vector3<f64>) -> urdf_rs::Vec3 {
    urdf_rs::Vec3([clean(v.x), clean(v.y), clean(v.z)])
}

fn material_from_urdf(m: &urdf_rs::Material) -> Material {
    Material {
        name: m.name.clone(),
        rgba: m.color.as_ref().map(|c| c.rgba.0),
    }
}

fn material_to_urdf(m: &Material) -> urdf_rs::Material {
    urdf_rs::Material {
        name: m.name.clone(),
        color: m.rgba.map(|rgba| urdf_rs::Color {
            rgba: urdf_rs::Vec4(rgba.map(clean)),
        }),
        texture: None,
    }
}

fn shape_from_urdf(g: &urdf_rs::Geometry) -> Shape {
    match g {
        urdf_rs::Geometry::Box { size } => Shape::Box {
            size: Vector3::from(size.0),
        },
        urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
            radius: *radius,
            length: *length,
        },
        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere { radius: *radius },
        urdf_rs::Geometry::Mesh { filename, scale } => Shape::Mesh {
            filename: filename.clone(),
            scale: scale.map(|s| Vector3::from(s.0)),
        },
    }
}

fn shape_to_urdf(s: &Shape) -> urdf_rs::Geometry {
    match s {
        Shape::Box { size } => urdf_rs::Geometry::Box { size: clean3(size) },
        Shape::Cylinder { radius, length } => urdf_rs::Geometry::Cylinder {
            radius: clean(*radius),
            length: clean(*length),
        },
        Shape::Capsule { radius, length } => urdf_rs::Geometry::Capsule {
            radius: clean(*radius),
            length: clean(*length),
        },
        Shape::Sphere { radius } => urdf_rs::Geometry::Sphere {
            radius: clean(*radius),
        },
        Shape::Mesh { filename, scale } => urdf_rs::Geometry::Mesh {
            filename: filename.clone(),
            scale: scale.as_ref().map(clean3),
        },
    }
}

fn link_from_urdf(l: &urdf_rs::Link) -> Result<Link, RobotError> {
    let i = &l.inertial.inertia;
    let mass = l.inertial.mass.value;
    let inertia = Matrix3::new(
        i.ixx, i.ixy, i.ixz, //
        i.ixy, i.iyy, i.iyz, //
        i.ixz, i.iyz, i.izz,
    );
    // Checked even when the mass is zero and the inertial is dropped.
    if let Some(problem) = crate::model::robot::bad_mass_properties(mass, &inertia) {
        return Err(RobotError::BadLink {
            link: l.name.clone(),
            element: "<inertial>".to_string(),
            problem,
        });
    }
    let inertial = (mass > 0.0).then(|| Inertial {
        link_from_inertial: pose_from_urdf(&l.inertial.origin),
        mass,
        inertia,
    });
    Ok(Link {
        name: l.name.clone(),
        inertial,
        visuals: l
            .visual
            .iter()
            .map(|v| Geometry {
                name: v.name.clone(),
                link_from_shape: pose_from_urdf(&v.origin),
                shape: shape_from_urdf(&v.geometry),
                material: v.material.as_ref().map(material_from_urdf),
            })
            .collect(),
        collisions: l
            .collision
            .iter()
            .map(|c| Geometry {
                name: c.name.clone(),
                link_from_shape: pose_from_urdf(&c.origin),
                shape: shape_from_urdf(&c.geometry),
                material: None,
            })
            .collect(),
    })
}

fn link_to_urdf(l: &Link) -> urdf_rs::Link {
    let inertial = match &l.inertial {
        Some(i) => urdf_rs::Inertial {
            origin: pose_to_urdf(&i.link_from_inertial),
            mass: urdf_rs::Mass {
                value: clean(i.mass),
            },
            inertia: urdf_rs::Inertia {
                ixx: clean(i.inertia[(0, 0)]),
                ixy: clean(i.inertia[(0, 1)]),
                ixz: clean(i.inertia[(0, 2)]),
                iyy: clean(i.inertia[(1, 1)]),
                iyz: clean(i.inertia[(1, 2)]),
                izz: clean(i.inertia[(2, 2)]),
            },
        },
        None => urdf_rs::Inertial::default(),
    };
    urdf_rs::Link {
        name: l.name.clone(),
        inertial,
        visual: l
            .visuals
            .iter()
            .map(|v| urdf_rs::Visual {
                name: v.name.clone(),
                origin: pose_to_urdf(&v.link_from_shape),
                geometry: shape_to_urdf(&v.shape),
                material: v.material.as_ref().map(material_to_urdf),
            })
            .collect(),
        collision: l
            .collisions
            .iter()
            .map(|c| urdf_rs::Collision {
                name: c.name.clone(),
                origin: pose_to_urdf(&c.link_from_shape),
                geometry: shape_to_urdf(&c.shape),
            })
            .collect(),
    }
}

fn to_urdf(robot: &Robot) -> urdf_rs::Robot {
    urdf_rs::Robot {
        name: robot.name().to_string(),
        version: None,
        links: robot.links().iter().map(link_to_urdf).collect(),
        joints: robot.joints().iter().map(joint_to_urdf).collect(),
        materials: robot.materials().iter().map(material_to_urdf).collect(),
    }
}

/// One joint as URDF. A fixed joint is written with urdf-rs's default axis (1 0 0) and limit
/// (all 0), which the reader drops; a continuous joint's `<limit>` holds only its effort and
/// velocity (urdf-rs leaves out the infinite position limits).
fn joint_to_urdf(j: &Joint) -> urdf_rs::Joint {
    let limit = |range: JointRange, effort: f64, velocity: f64| urdf_rs::JointLimit {
        lower: clean(range.lower),
        upper: clean(range.upper),
        effort: clean(effort),
        velocity: clean(velocity),
        ..Default::default()
    };
    let (joint_type, limit) = match j.kind {
        JointKind::Revolute { limits: l, .. } => (
            urdf_rs::JointType::Revolute,
            limit(l.range, l.effort, l.velocity),
        ),
        JointKind::Continuous {
            effort, velocity, ..
        } => (
            urdf_rs::JointType::Continuous,
            limit(
                JointRange::new(f64::NEG_INFINITY, f64::INFINITY),
                effort,
                velocity,
            ),
        ),
        JointKind::Prismatic { limits: l, .. } => (
            urdf_rs::JointType::Prismatic,
            limit(l.range, l.effort, l.velocity),
        ),
        JointKind::Fixed => (urdf_rs::JointType::Fixed, urdf_rs::JointLimit::default()),
    };
    urdf_rs::Joint {
        name: j.name.clone(),
        joint_type,
        origin: pose_to_urdf(&j.parent_from_joint),
        parent: urdf_rs::LinkName {
            link: j.parent.clone(),
        },
        child: urdf_rs::LinkName {
            link: j.child.clone(),
        },
        axis: match j.kind.axis() {
            Some(a) => urdf_rs::Axis {
                xyz: clean3(&a.into_inner()),
            },
            None => urdf_rs::Axis::default(),
        },
        limit,
        calibration: None,
        dynamics: j.dynamics.map(|d| urdf_rs::Dynamics {
            damping: clean(d.damping),
            friction: clean(d.friction),
        }),
        mimic: None,
        safety_controller: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_LINK: &str = r#"<robot name="t">
      <link name="a"/>
      <link name="b"><inertial><origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><mass value="1.5"/>
        <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>
        <visual><geometry><box size="0.1 0.2 0.3"/></geometry></visual>
        <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.02" length="0.1"/></geometry></collision>
      </link>
      <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0.1 0.2 0.3" rpy="0.3 -0.2 1.1"/><axis xyz="0 0 2"/>
        <limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
    </robot>"#;

    #[test]
    fn reads_and_round_trips() {
        let r = parse(TWO_LINK, "two.urdf").unwrap();
        assert_eq!(r.dof(), 1);
        let j = &r.joints()[0];
        assert!(
            (j.kind.axis().unwrap().z - 1.0).abs() < 1e-15,
            "axis normalised"
        );
        assert_eq!(j.kind.limits().unwrap().effort, 5.0);
        assert_eq!(r.links()[1].inertial.as_ref().unwrap().mass, 1.5);
        let text = to_string(&r).unwrap();
        let back = parse(&text, "back.urdf").unwrap();
        let d = back.joints()[0].parent_from_joint.inverse() * j.parent_from_joint;
        assert!(d.translation.vector.norm() < 1e-15);
        // rpy -> quaternion -> rpy is exact to rounding, not bit for bit.
        assert!(d.rotation.imag().norm() < 1e-15);
        let (a, b) = (&back.links()[1], &r.links()[1]);
        assert_eq!((&a.visuals, &a.collisions), (&b.visuals, &b.collisions));
        let (ia, ib) = (a.inertial.as_ref().unwrap(), b.inertial.as_ref().unwrap());
        assert_eq!((ia.mass, ia.inertia), (ib.mass, ib.inertia));
        let di = ia.link_from_inertial.inverse() * ib.link_from_inertial;
        assert!(di.translation.vector.norm() < 1e-15 && di.rotation.imag().norm() < 1e-15);
    }

    #[test]
    fn rpy_is_exact_near_gimbal_lock() {
        let half_pi = std::f64::consts::FRAC_PI_2;
        for (roll, pitch, yaw) in [
            (0.0, half_pi, 0.0),
            (0.3, half_pi, -1.2),
            (0.3, -half_pi, 0.7),
            (0.1, half_pi - 1e-9, 0.2),
            (-2.0, half_pi - 1e-5, 3.0),
            (1.0, -0.4, 2.5),
            (3.1, 0.0, -3.1),
        ] {
            let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
            let (r, p, y) = rpy_from_rotation(&q);
            let back = UnitQuaternion::from_euler_angles(r, p, y);
            let err = (q.inverse() * back).imag().norm() * 2.0;
            assert!(err < 1e-15, "rpy ({roll}, {pitch}, {yaw}): error {err} rad");
        }
    }

    #[test]
    fn rejects_what_it_cannot_model() {
        let floating = TWO_LINK.replace("type=\"revolute\"", "type=\"floating\"");
        let e = parse(&floating, "f.urdf").unwrap_err().to_string();
        assert!(
            e.contains("f.urdf") && e.contains("'j'") && e.contains("floating"),
            "{e}"
        );
        let planar = TWO_LINK.replace("type=\"revolute\"", "type=\"planar\"");
        assert!(
            parse(&planar, "p.urdf")
                .unwrap_err()
                .to_string()
                .contains("planar")
        );
        let mimic = TWO_LINK.replace("<axis", "<mimic joint=\"k\"/><axis");
        let e = parse(&mimic, "m.urdf").unwrap_err().to_string();
        assert!(e.contains("mimic") && e.contains("'j'"), "{e}");
        let zero = TWO_LINK.replace("0 0 2", "0 0 0");
        let e = parse(&zero, "z.urdf").unwrap_err().to_string();
        assert!(e.contains("'j'") && e.contains("axis"), "{e}");
        let no_limit = TWO_LINK.replace(
            "<limit lower=\"-1\" upper=\"1\" effort=\"5\" velocity=\"2\"/>",
            "",
        );
        let e = parse(&no_limit, "n.urdf").unwrap_err().to_string();
        assert!(
            e.starts_with("n.urdf:8:7: joint 'j' has an empty or inverted range"),
            "{e}"
        );
        let unknown = TWO_LINK.replace("<child link=\"b\"/>", "<child link=\"c\"/>");
        let e = parse(&unknown, "u.urdf").unwrap_err().to_string();
        assert!(e.contains("unknown link 'c'"), "{e}");
        assert!(
            parse("<robot", "bad.urdf")
                .unwrap_err()
                .to_string()
                .contains("bad.urdf")
        );
    }
}

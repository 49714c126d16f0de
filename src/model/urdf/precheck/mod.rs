//! Stage 1 of reading a URDF (see the module documentation of [`crate::model::urdf`]): a walk
//! through the document with quick-xml that checks it is well-formed XML with one `<robot>`
//! root, that the elements `urdf-rs` reads have the structure it expects and that their
//! numbers read, and that the robot is within the rig's size bounds, before `urdf-rs` sees it.

mod attributes;
mod rules;

use std::collections::HashMap;

use quick_xml::events::{BytesStart, Event};

use super::UrdfError;
use super::outline::Outline;
use crate::input::line_column;
use crate::model::robot::RobotError;
use attributes::{
    Attribute, check_numbers, is_xml_name, plain_xml_message, read_attributes, urdf_version,
};
use rules::{
    JOINT_TYPES, Node, Open, attribute_rules, child_node, close, context, end_part, text_error,
};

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
pub(super) fn check_xml<'a>(text: &'a str, source_name: &'a str) -> Result<Outline<'a>, UrdfError> {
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

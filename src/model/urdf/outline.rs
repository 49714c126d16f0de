//! Where each link and joint element of a URDF starts ([`Outline`], which the XML pre-check
//! builds), so that an error found later, by `urdf-rs` or by
//! [`Robot::new`](crate::model::robot::Robot::new), is placed at the element of the link or
//! joint it names.

use std::collections::HashMap;

use super::{Location, UrdfError};
use crate::input::line_column;
use crate::model::robot::{NameKind, RobotError};

/// What the XML check learnt: where each link and joint element starts, to place later errors.
pub(super) struct Outline<'a> {
    pub(super) text: &'a str,
    pub(super) source_name: &'a str,
    /// Byte offsets of the `<link>` elements of each name, in document order.
    pub(super) links: HashMap<String, Vec<usize>>,
    /// Byte offsets of the `<joint>` elements of each name, in document order.
    pub(super) joints: HashMap<String, Vec<usize>>,
}

impl Outline<'_> {
    pub(super) fn at(&self, offset: usize) -> Location {
        Location {
            source_name: self.source_name.to_string(),
            line_column: Some(line_column(self.text, offset)),
        }
    }

    pub(super) fn file(&self) -> Location {
        Location {
            source_name: self.source_name.to_string(),
            line_column: None,
        }
    }

    pub(super) fn element_of(&self, kind: NameKind, name: &str, occurrence: usize) -> Location {
        let map = match kind {
            NameKind::Link => &self.links,
            NameKind::Joint => &self.joints,
        };
        match map.get(name).and_then(|v| v.get(occurrence).or(v.last())) {
            Some(&offset) => self.at(offset),
            None => self.file(),
        }
    }

    pub(super) fn joint(&self, name: &str) -> Location {
        self.element_of(NameKind::Joint, name, 0)
    }

    /// The offset of the joint an `urdf-rs` message names as `joint [NAME]`.
    pub(super) fn joint_named_in(&self, message: &str) -> Option<usize> {
        let rest = &message[message.find("joint [")? + "joint [".len()..];
        let name = &rest[..rest.find(']')?];
        self.joints.get(name).and_then(|v| v.first().copied())
    }

    pub(super) fn robot_error(&self, error: RobotError) -> UrdfError {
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

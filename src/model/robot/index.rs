//! The index spaces of a robot: [`LinkIndex`] (a link, in [`Robot::links`](super::Robot::links)
//! order) and [`JointIndex`] (a joint, in [`Robot::joints`](super::Robot::joints) order), so that
//! a link index passed where a joint index is meant does not compile. The robot hands them out;
//! per-link vectors (the poses of [`Robot::root_from_links`](super::Robot::root_from_links), for
//! one) are indexed by a `LinkIndex` directly, and lists of [`Joint`]s by a `JointIndex`.

use std::ops::{Index, IndexMut};

use serde::{Deserialize, Serialize};

use super::joint::Joint;

/// The index of a link of a robot: its position in [`Robot::links`](super::Robot::links)
/// (declaration order), and in every per-link vector such as the poses of
/// [`Robot::root_from_links`](super::Robot::root_from_links). Stored as the bare number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct LinkIndex(pub(super) usize);

/// The index of a joint of a robot, movable or fixed: its position in
/// [`Robot::joints`](super::Robot::joints) (declaration order). Not the position of a movable
/// joint in a configuration (see [`Robot::movable_index`](super::Robot::movable_index)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct JointIndex(pub(super) usize);

impl LinkIndex {
    /// The link at `index` of some robot, for indices made elsewhere (a measurement set built in
    /// memory): a [`Robot`](super::Robot) method handed an index it has no link at panics, and
    /// [`Robot::try_link`](super::Robot::try_link) checks. Robots hand out their own indices.
    pub fn new(index: usize) -> LinkIndex {
        LinkIndex(index)
    }

    /// The bare position in [`Robot::links`](super::Robot::links).
    pub fn get(self) -> usize {
        self.0
    }
}

impl JointIndex {
    /// The bare position in [`Robot::joints`](super::Robot::joints).
    pub fn get(self) -> usize {
        self.0
    }
}

impl std::fmt::Display for LinkIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::fmt::Display for JointIndex {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// Per-link vectors (one entry per link, in link order) are indexed by a [`LinkIndex`].
impl<T> Index<LinkIndex> for [T] {
    type Output = T;
    fn index(&self, link: LinkIndex) -> &T {
        &self[link.0]
    }
}

impl<T> IndexMut<LinkIndex> for [T] {
    fn index_mut(&mut self, link: LinkIndex) -> &mut T {
        &mut self[link.0]
    }
}

/// A list of joints in declaration order (a robot's, or a copy being edited) is indexed by a
/// [`JointIndex`].
impl Index<JointIndex> for [Joint] {
    type Output = Joint;
    fn index(&self, joint: JointIndex) -> &Joint {
        &self[joint.0]
    }
}

impl IndexMut<JointIndex> for [Joint] {
    fn index_mut(&mut self, joint: JointIndex) -> &mut Joint {
        &mut self[joint.0]
    }
}

impl Index<JointIndex> for Vec<Joint> {
    type Output = Joint;
    fn index(&self, joint: JointIndex) -> &Joint {
        &self[joint.0]
    }
}

impl IndexMut<JointIndex> for Vec<Joint> {
    fn index_mut(&mut self, joint: JointIndex) -> &mut Joint {
        &mut self[joint.0]
    }
}

impl<T> Index<LinkIndex> for Vec<T> {
    type Output = T;
    fn index(&self, link: LinkIndex) -> &T {
        &self[link.0]
    }
}

impl<T> IndexMut<LinkIndex> for Vec<T> {
    fn index_mut(&mut self, link: LinkIndex) -> &mut T {
        &mut self[link.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_index_is_stored_as_its_bare_number() {
        assert_eq!(serde_json::to_string(&LinkIndex(3)).unwrap(), "3");
        assert_eq!(serde_json::to_string(&JointIndex(7)).unwrap(), "7");
        let back: LinkIndex = serde_json::from_str("3").unwrap();
        assert_eq!(back, LinkIndex(3));
        let poses = vec![10, 11, 12, 13];
        assert_eq!(poses[LinkIndex(2)], 12);
        assert_eq!(poses.as_slice()[LinkIndex(3)], 13);
    }
}

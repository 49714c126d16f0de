//! The tree topology of a robot being built: joints linked to their links by name, the one
//! root, the depth-first joint order, the reach of every link from the root, and the chains of
//! the movable joints (the configuration order).

use std::collections::HashMap;

use super::error::RobotError;
use super::joint::{Joint, JointKind};
use super::link::Link;
use super::validate::check_joint;

/// The links and joints of a robot being built, joined into a tree by [`Tree::connect`].
pub(super) struct Tree<'a> {
    links: &'a [Link],
    joints: &'a [Joint],
    /// Per link: the joint whose child it is (`None` for the root).
    pub(super) parent_joint: Vec<Option<usize>>,
    /// Per joint: parent and child link indices.
    pub(super) joint_links: Vec<(usize, usize)>,
}

/// The configuration order and the chains of the movable joints (see the fields of
/// [`Robot`](super::Robot)).
pub(super) struct MovableChains {
    pub(super) movable: Vec<usize>,
    pub(super) movable_index: Vec<Option<usize>>,
    pub(super) link_last_movable: Vec<Option<usize>>,
    pub(super) movable_parent: Vec<Option<usize>>,
}

impl<'a> Tree<'a> {
    /// Links every joint to its parent and child link by name, joint by joint in declaration
    /// order, checking each joint's values as it goes: unique link and joint names, known
    /// links, no joint from a link to itself, at most one parent joint per link.
    pub(super) fn connect(links: &'a [Link], joints: &'a [Joint]) -> Result<Tree<'a>, RobotError> {
        let mut link_index = HashMap::new();
        for (i, link) in links.iter().enumerate() {
            if link_index.insert(link.name.clone(), i).is_some() {
                return Err(RobotError::DuplicateLink(link.name.clone()));
            }
        }
        let mut joint_names = HashMap::new();
        let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
        let mut joint_links = Vec::with_capacity(joints.len());
        for (j, joint) in joints.iter().enumerate() {
            if joint_names.insert(joint.name.clone(), j).is_some() {
                return Err(RobotError::DuplicateJoint(joint.name.clone()));
            }
            let find = |link: &str| {
                link_index
                    .get(link)
                    .copied()
                    .ok_or_else(|| RobotError::UnknownLink {
                        joint: joint.name.clone(),
                        link: link.to_string(),
                    })
            };
            let parent = find(&joint.parent)?;
            let child = find(&joint.child)?;
            if parent == child {
                return Err(RobotError::SelfLoop {
                    joint: joint.name.clone(),
                    link: joint.child.clone(),
                });
            }
            if let Some(other) = parent_joint[child] {
                return Err(RobotError::ClosedLoop {
                    joint: joint.name.clone(),
                    link: joint.child.clone(),
                    other: joints[other].name.clone(),
                });
            }
            parent_joint[child] = Some(j);
            joint_links.push((parent, child));
            check_joint(joint)?;
        }
        Ok(Tree {
            links,
            joints,
            parent_joint,
            joint_links,
        })
    }

    /// The one link that is the child of no joint; without one, an error naming the joints of
    /// the loop found by walking up from the first link.
    pub(super) fn root(&self) -> Result<usize, RobotError> {
        let (links, joints) = (self.links, self.joints);
        let roots: Vec<usize> = (0..links.len())
            .filter(|&i| self.parent_joint[i].is_none())
            .collect();
        match roots.as_slice() {
            [] => {
                // Walk up from any link until a link repeats: the joints walked form a loop.
                let mut seen = vec![false; links.len()];
                let mut link = 0;
                let mut walked = Vec::new();
                while !seen[link] {
                    seen[link] = true;
                    // This arm is reached only when no link lacks a parent joint (`roots` is
                    // empty), so every link has one.
                    let j = self.parent_joint[link].expect("every link has a parent joint");
                    walked.push((link, j));
                    link = self.joint_links[j].0;
                }
                let start = walked.iter().position(|&(l, _)| l == link).unwrap_or(0);
                let names: Vec<String> = walked[start..]
                    .iter()
                    .rev()
                    .map(|&(_, j)| format!("'{}'", joints[j].name))
                    .collect();
                Err(RobotError::NoRoot(names.join(", ")))
            }
            [r] => Ok(*r),
            many => Err(RobotError::SeveralRoots(
                many.iter()
                    .map(|&i| format!("'{}'", links[i].name))
                    .collect::<Vec<_>>()
                    .join(", "),
            )),
        }
    }

    /// All joints, parents before children (depth first from `root`, in declaration order);
    /// an error naming the joints not reached (a loop apart from the root's tree).
    pub(super) fn depth_first(&self, root: usize) -> Result<Vec<usize>, RobotError> {
        let joints = self.joints;
        // Children of each link, in declaration order.
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); self.links.len()];
        for (j, &(p, _)) in self.joint_links.iter().enumerate() {
            children[p].push(j);
        }
        let mut joint_order = Vec::with_capacity(joints.len());
        let mut stack: Vec<usize> = children[root].iter().rev().copied().collect();
        while let Some(j) = stack.pop() {
            joint_order.push(j);
            let child = self.joint_links[j].1;
            stack.extend(children[child].iter().rev().copied());
        }
        if joint_order.len() != joints.len() {
            let mut seen = vec![false; joints.len()];
            for &j in &joint_order {
                seen[j] = true;
            }
            let lost: Vec<String> = (0..joints.len())
                .filter(|&j| !seen[j])
                .map(|j| format!("'{}'", joints[j].name))
                .collect();
            return Err(RobotError::Unreachable(lost.join(", ")));
        }
        Ok(joint_order)
    }

    /// Every link within [`crate::check::MAX_LENGTH_M`] of the root at any configuration, so
    /// that no point of the robot (or measured on it) leaves the range the rig reads.
    pub(super) fn check_reach(&self, joint_order: &[usize], root: usize) -> Result<(), RobotError> {
        let links = self.links;
        let mut reach = vec![0.0_f64; links.len()];
        for &j in joint_order {
            let joint = &self.joints[j];
            let (p, c) = self.joint_links[j];
            let travel = match joint.kind {
                JointKind::Prismatic { limits, .. } => {
                    limits.range.lower.abs().max(limits.range.upper.abs())
                }
                _ => 0.0,
            };
            reach[c] = reach[p] + joint.parent_from_joint.translation.vector.norm() + travel;
            if reach[c] > crate::check::MAX_LENGTH_M {
                return Err(RobotError::TooFar {
                    joint: joint.name.clone(),
                    link: links[c].name.clone(),
                    root: links[root].name.clone(),
                    reach_m: reach[c],
                });
            }
        }
        Ok(())
    }

    /// The movable joints in configuration order and the chains they form.
    pub(super) fn movable_chains(&self, joint_order: &[usize]) -> MovableChains {
        let movable: Vec<usize> = joint_order
            .iter()
            .copied()
            .filter(|&j| self.joints[j].kind.is_movable())
            .collect();
        let mut movable_index = vec![None; self.joints.len()];
        for (m, &j) in movable.iter().enumerate() {
            movable_index[j] = Some(m);
        }
        let mut link_last_movable = vec![None; self.links.len()];
        let mut movable_parent = vec![None; movable.len()];
        for &j in joint_order {
            let (p, c) = self.joint_links[j];
            let above = link_last_movable[p];
            if let Some(m) = movable_index[j] {
                movable_parent[m] = above;
                link_last_movable[c] = Some(m);
            } else {
                link_last_movable[c] = above;
            }
        }
        MovableChains {
            movable,
            movable_index,
            link_last_movable,
            movable_parent,
        }
    }
}

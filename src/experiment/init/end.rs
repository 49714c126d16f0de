//! Where the arm ends: the link `rig init` puts the target on when none is given.
//!
//! The rule. A movable joint belongs to the **hand** (a gripper, a tool's own axis), not the
//! arm, when it has a `<mimic>` or another joint mimics it, when its parent link starts two or
//! more movable joints none of which leads more than [`MAX_HAND_DEPTH`] movable joints deep (a
//! gripper's palm with its fingers; the IIS head's two vergence joints count so too), or when it is a prismatic joint of
//! less than [`FINGER_TRAVEL_M`] travel with no movable joint below it (a finger, a needle);
//! every joint below a hand joint is the hand's too. The arm's last joint is the arm joint with
//! the most arm joints on its chain (the first in configuration order among equals); from its
//! child link the end follows fixed joints down while one child leads furthest (the longest
//! chain of fixed joints below it), and stops at a link whose fixed children tie or where only
//! hand joints go on. So the Franka Panda with its hand ends at `panda_hand` (not a finger),
//! the UR5 of ROS-Industrial at `ee_link` (or `tool0`), an xArm 7 with its gripper at
//! `link_tcp`, and a Kinova Gen3, whose end-effector link carries a camera module's frames
//! beside its tool frame, at `end_effector_link`.

use crate::model::robot::{JointIndex, JointKind, LinkIndex, Robot};

/// A branch of movable joints is a gripper when none goes more than this many movable joints
/// deep (a finger and its knuckle); two arms from one torso go deeper.
pub const MAX_HAND_DEPTH: usize = 2;

/// A prismatic joint with less travel than this and nothing movable below it is a finger or a
/// tool's own axis, m (a gripper's fingers travel some centimetres; an arm's linear axis, a
/// SCARA's quill, tens of centimetres or more).
pub const FINGER_TRAVEL_M: f64 = 0.1;

/// Per joint (by [`JointIndex::get`]): whether it is a hand joint (the module's rule).
pub fn hand_joints(robot: &Robot) -> Vec<bool> {
    let n = robot.joints().len();
    let mut hand = vec![false; n];
    let mimicked: Vec<&str> = (robot.joints().iter())
        .filter_map(|j| j.mimic.as_ref().map(|m| m.joint.as_str()))
        .collect();
    // Movable joints starting at each link, and how deep the deepest of them leads.
    let mut starts = vec![0usize; robot.links().len()];
    let mut deepest = vec![0usize; robot.links().len()];
    for (j, joint) in robot.indexed_joints() {
        if joint.kind.is_movable() {
            let (parent, child) = robot.joint_links(j);
            starts[parent.get()] += 1;
            deepest[parent.get()] = deepest[parent.get()].max(1 + movable_depth(robot, child));
        }
    }
    for (j, joint) in robot.indexed_joints() {
        if !joint.kind.is_movable() {
            continue;
        }
        let (parent, child) = robot.joint_links(j);
        let finger = match joint.kind {
            JointKind::Prismatic { limits, .. } => {
                limits.range.span() < FINGER_TRAVEL_M && !moves_below(robot, child)
            }
            _ => false,
        };
        hand[j.get()] = joint.mimic.is_some()
            || mimicked.contains(&joint.name.as_str())
            || (starts[parent.get()] >= 2 && deepest[parent.get()] <= MAX_HAND_DEPTH)
            || finger;
    }
    // Below a hand joint, every joint is the hand's (joint_order has parents first).
    for &j in robot.joint_order() {
        let parent = robot.joint_links(j).0;
        if let Some(above) = robot.parent_joint(parent)
            && hand[above.get()]
        {
            hand[j.get()] = true;
        }
    }
    hand
}

/// The longest chain of movable joints below `link`.
fn movable_depth(robot: &Robot, link: LinkIndex) -> usize {
    (robot.indexed_joints())
        .filter(|(j, _)| robot.joint_links(*j).0 == link)
        .map(|(j, joint)| {
            usize::from(joint.kind.is_movable()) + movable_depth(robot, robot.joint_links(j).1)
        })
        .max()
        .unwrap_or(0)
}

/// Whether some movable joint lies below `link`.
fn moves_below(robot: &Robot, link: LinkIndex) -> bool {
    (robot.indexed_joints())
        .any(|(j, joint)| joint.kind.is_movable() && is_below(robot, robot.joint_links(j).0, link))
}

/// Whether `link` is `ancestor` or lies below it.
fn is_below(robot: &Robot, link: LinkIndex, ancestor: LinkIndex) -> bool {
    let mut at = link;
    loop {
        if at == ancestor {
            return true;
        }
        match robot.parent_joint(at) {
            Some(j) => at = robot.joint_links(j).0,
            None => return false,
        }
    }
}

/// The link where the arm ends (the module's rule), or `None` when every movable joint is the
/// hand's or the robot has none.
pub fn arm_end(robot: &Robot) -> Option<LinkIndex> {
    let hand = hand_joints(robot);
    let arm: Vec<usize> = (0..robot.dof())
        .filter(|&m| !hand[robot.movable_joint(m).get()])
        .collect();
    let depth = |m: usize| {
        let mut d = 1;
        let mut at = robot.movable_parent(m);
        while let Some(p) = at {
            d += 1;
            at = robot.movable_parent(p);
        }
        d
    };
    // The first of the deepest: max_by_key would take the last.
    let mut last: Option<(usize, usize)> = None;
    for &m in &arm {
        let d = depth(m);
        if last.is_none_or(|(_, best)| d > best) {
            last = Some((m, d));
        }
    }
    let (m, _) = last?;
    let mut at = robot.joint_links(robot.movable_joint(m)).1;
    while let Some(next) = furthest_fixed_child(robot, at) {
        at = next;
    }
    Some(at)
}

/// The child of `link` on a fixed joint with the longest chain of fixed joints below it, when
/// exactly one child leads that far.
fn furthest_fixed_child(robot: &Robot, link: LinkIndex) -> Option<LinkIndex> {
    let children = fixed_children(robot, link);
    let reach: Vec<usize> = children.iter().map(|&c| fixed_depth(robot, c)).collect();
    let best = *reach.iter().max()?;
    let mut leading = children.iter().zip(&reach).filter(|(_, r)| **r == best);
    let first = leading.next()?;
    match leading.next() {
        Some(_) => None,
        None => Some(*first.0),
    }
}

/// The children of `link` on fixed joints.
fn fixed_children(robot: &Robot, link: LinkIndex) -> Vec<LinkIndex> {
    let fixed = |j: JointIndex| !robot.joint(j).kind.is_movable();
    (robot.indexed_joints())
        .map(|(j, _)| j)
        .filter(|&j| fixed(j) && robot.joint_links(j).0 == link)
        .map(|j| robot.joint_links(j).1)
        .collect()
}

/// The longest chain of fixed joints below `link`.
fn fixed_depth(robot: &Robot, link: LinkIndex) -> usize {
    (fixed_children(robot, link).into_iter())
        .map(|c| 1 + fixed_depth(robot, c))
        .max()
        .unwrap_or(0)
}

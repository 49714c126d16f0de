//! Targets: the frames on a robot that the measurement system measures (a nine-disk plate's
//! centre for the camera, a reflector's centre for the tracker), and the robot's ends.
//!
//! A target names the link that carries it and, optionally, where it sits on that link. A target
//! without an offset (and without a name of its own) is the link's own frame. A target with an
//! offset becomes a new massless link, named after the target, on a fixed joint
//! `NAME_mount` from its carrying link: the rest of the rig (physics, the CPC model, the
//! measurement file, the written URDFs) then sees an end link like any other, and the true robot's
//! perturbation moves the target's mount as it moves every other joint origin.
//!
//! Without targets, the ends are the robot's leaf links that some joint moves (a leaf fixed to
//! the root, such as a `base` frame, measures nothing about the joints) and no mimic joint
//! moves. A target that a mimic joint moves is refused: the rig moves every joint on its own, so
//! it cannot keep a mimic joint with the joint it follows.

use nalgebra::Isometry3;

use crate::model::robot::{Joint, JointKind, Link, LinkIndex, Robot, RobotError};

/// Most targets on one robot.
pub const MAX_TARGETS: usize = 64;

/// One target as the user gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Its own link's name; `None`: the carrying link's name when there is no offset, else
    /// `LINK_target` (`LINK_target_2`, ... for the next ones on that link).
    pub name: Option<String>,
    /// The link that carries it.
    pub link: String,
    /// Where it sits on the carrying link; `None`: at the link's frame.
    pub link_from_target: Option<Isometry3<f64>>,
}

/// A set of targets that does not fit the robot.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TargetError {
    #[error("target {index}: the robot has no link '{link}'")]
    UnknownLink { index: usize, link: String },
    #[error("target {index} ('{name}') is given twice")]
    Duplicate { index: usize, name: String },
    #[error(
        "target {index} on link '{link}': no joint moves that link, so its measurements tell nothing about the joints"
    )]
    Unmoved { index: usize, link: String },
    #[error(
        "target {index} on link '{link}': joint '{joint}' moves that link and mimics joint '{leader}' in the URDF; the rig moves every joint on its own and cannot keep the two together: put the target on a link no mimic joint moves, or make '{joint}' fixed, or delete its <mimic> if it is driven on its own"
    )]
    MovedByMimic {
        index: usize,
        link: String,
        joint: String,
        leader: String,
    },
    #[error("{count} targets; the rig handles at most {MAX_TARGETS}")]
    TooMany { count: usize },
    #[error("no target: give at least one")]
    None,
    #[error("target {index} ('{name}'): {source}")]
    Robot {
        index: usize,
        name: String,
        source: RobotError,
    },
}

impl Target {
    /// The name of the target's end link, before [`attach`] tells apart unnamed targets with
    /// offsets on one link.
    pub fn end_name(&self) -> String {
        match (&self.name, &self.link_from_target) {
            (Some(n), _) => n.clone(),
            (None, None) => self.link.clone(),
            (None, Some(_)) => format!("{}_target", self.link),
        }
    }
}

/// The ends of `robot` when no target is given: its leaf links that some joint moves and no
/// mimic joint moves, in link order.
pub fn default_ends(robot: &Robot) -> Vec<LinkIndex> {
    robot
        .leaf_links()
        .into_iter()
        .filter(|&l| robot.last_movable_of_link(l).is_some() && mimic_above(robot, l).is_none())
        .collect()
}

/// The first joint with a `<mimic>` on the chain from `link` up to the root, if any.
pub fn mimic_above(robot: &Robot, link: LinkIndex) -> Option<&Joint> {
    let mut at = link;
    while let Some(j) = robot.parent_joint(at) {
        let joint = robot.joint(j);
        if joint.mimic.is_some() {
            return Some(joint);
        }
        at = robot.joint_links(j).0;
    }
    None
}

/// Target `index`'s link: a link of `robot` that some joint moves and no mimic joint moves.
fn check_carrier(robot: &Robot, index: usize, t: &Target) -> Result<(), TargetError> {
    let Some(carrier) = robot.link_index(&t.link) else {
        return Err(TargetError::UnknownLink {
            index,
            link: t.link.clone(),
        });
    };
    if robot.last_movable_of_link(carrier).is_none() {
        return Err(TargetError::Unmoved {
            index,
            link: t.link.clone(),
        });
    }
    if let Some(j) = mimic_above(robot, carrier) {
        return Err(TargetError::MovedByMimic {
            index,
            link: t.link.clone(),
            joint: j.name.clone(),
            leader: j.mimic.as_ref().map_or(String::new(), |m| m.joint.clone()),
        });
    }
    Ok(())
}

/// `robot` with a link for every target that needs one, and the link indices of the targets (the
/// ends), in the targets' order.
pub fn attach(robot: &Robot, targets: &[Target]) -> Result<(Robot, Vec<LinkIndex>), TargetError> {
    if targets.is_empty() {
        return Err(TargetError::None);
    }
    if targets.len() > MAX_TARGETS {
        return Err(TargetError::TooMany {
            count: targets.len(),
        });
    }
    let mut links: Vec<Link> = robot.links().to_vec();
    let mut joints: Vec<Joint> = robot.joints().to_vec();
    let mut names: Vec<String> = Vec::with_capacity(targets.len());
    for (index, t) in targets.iter().enumerate() {
        check_carrier(robot, index, t)?;
        let mut name = t.end_name();
        // A second unnamed target with an offset on one link: LINK_target_2, _3, ...
        if t.name.is_none() && t.link_from_target.is_some() {
            let base = name.clone();
            let mut k = 1;
            while names.contains(&name) || robot.link_index(&name).is_some() {
                k += 1;
                name = format!("{base}_{k}");
            }
        }
        if names.contains(&name) {
            return Err(TargetError::Duplicate { index, name });
        }
        names.push(name.clone());
        if name == t.link && t.link_from_target.is_none() {
            continue;
        }
        links.push(Link {
            name: name.clone(),
            inertial: None,
            visuals: vec![],
            collisions: vec![],
        });
        joints.push(Joint {
            name: format!("{name}_mount"),
            kind: JointKind::Fixed,
            parent: t.link.clone(),
            child: name.clone(),
            parent_from_joint: t.link_from_target.unwrap_or_else(Isometry3::identity),
            dynamics: None,
            mimic: None,
        });
    }
    let with =
        Robot::new(robot.name(), links, joints, robot.materials().to_vec()).map_err(|source| {
            // The only new names are the targets' links and mounts.
            let index = targets.len() - 1;
            TargetError::Robot {
                index,
                name: names[index].clone(),
                source,
            }
        })?;
    // Every name is a link of `with`: the carrying link itself, or the link pushed for it above.
    let ends = names
        .iter()
        .map(|n| with.link_index(n).expect("every target has its link"))
        .collect();
    Ok((with, ends))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> Robot {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/arm6.urdf");
        crate::model::urdf::load(&path).unwrap()
    }

    #[test]
    fn a_target_is_its_link_or_a_new_fixed_link_at_its_offset() {
        let robot = arm();
        let offset = Isometry3::translation(0.0, 0.0, 0.03);
        let targets = [
            Target {
                name: None,
                link: "tool0".into(),
                link_from_target: None,
            },
            Target {
                name: Some("smr".into()),
                link: "wrist_3_link".into(),
                link_from_target: Some(offset),
            },
        ];
        let (with, ends) = attach(&robot, &targets).unwrap();
        assert_eq!(with.links().len(), robot.links().len() + 1);
        assert_eq!(with.link(ends[0]).name, "tool0");
        assert_eq!(with.link(ends[1]).name, "smr");
        assert_eq!(with.dof(), robot.dof());
        let q: Vec<f64> = (0..robot.dof()).map(|k| 0.1 * k as f64 - 0.2).collect();
        let poses = with.root_from_links(&q);
        let carrier = with.link_index("wrist_3_link").unwrap();
        let expected = poses[carrier] * offset;
        assert!((poses[ends[1]].translation.vector - expected.translation.vector).norm() < 1e-15);
        // The leaf `tool0` stays a leaf; the default ends skip nothing on this arm.
        assert_eq!(
            default_ends(&robot),
            vec![robot.link_index("tool0").unwrap()]
        );
    }

    #[test]
    fn a_leaf_fixed_to_the_root_is_no_default_end() {
        // As a UR5's `base` frame: a leaf on a fixed joint from the root.
        let text = r#"<robot name="r">
          <link name="base_link"/><link name="base"/><link name="arm"/>
          <joint name="base_frame" type="fixed"><parent link="base_link"/><child link="base"/></joint>
          <joint name="j" type="continuous"><parent link="base_link"/><child link="arm"/>
            <axis xyz="0 0 1"/></joint>
        </robot>"#;
        let robot = crate::model::urdf::parse(text, "r.urdf").unwrap();
        assert_eq!(robot.leaf_links().len(), 2);
        assert_eq!(default_ends(&robot), vec![robot.link_index("arm").unwrap()]);
    }

    #[test]
    fn targets_that_cannot_be_measured_or_named_are_refused() {
        let robot = arm();
        let at = |link: &str| Target {
            name: None,
            link: link.into(),
            link_from_target: None,
        };
        assert!(matches!(
            attach(&robot, &[at("nowhere")]),
            Err(TargetError::UnknownLink { index: 0, .. })
        ));
        assert!(matches!(
            attach(&robot, &[at("base_link")]),
            Err(TargetError::Unmoved { index: 0, .. })
        ));
        assert!(matches!(
            attach(&robot, &[at("tool0"), at("tool0")]),
            Err(TargetError::Duplicate { index: 1, .. })
        ));
        assert_eq!(attach(&robot, &[]), Err(TargetError::None));
        let clash = Target {
            name: Some("forearm_link".into()),
            link: "tool0".into(),
            link_from_target: Some(Isometry3::identity()),
        };
        let err = attach(&robot, &[clash]).unwrap_err().to_string();
        assert!(err.contains("forearm_link"), "{err}");
    }
}

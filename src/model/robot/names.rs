//! The names of links and joints: what a name may contain, the names the model reserves
//! (the rig's measurement frame, [`MEASUREMENT_FRAME_LINK`] and [`MEASUREMENT_FRAME_JOINT`]),
//! and the column names of the measurement file that no joint may take
//! ([`is_reserved_name`]). The column lists live here, in the model, so that the model checks
//! names without reading a later stage; [`crate::measure::measurement`] reads and writes the
//! file with them.

use super::error::{NameKind, RobotError};
use super::joint::{Joint, JointKind};
use super::link::Link;

/// Name of the root link that [`Robot::in_measurement_frame`](super::Robot::in_measurement_frame) adds; reserved.
pub const MEASUREMENT_FRAME_LINK: &str = "measurement_frame";
/// Name of the fixed joint that [`Robot::in_measurement_frame`](super::Robot::in_measurement_frame) adds; reserved.
pub const MEASUREMENT_FRAME_JOINT: &str = "measurement_frame_mount";

/// Characters a link or joint name may not contain: the measurement file's separator and
/// quote, and the `=` of `--q NAME=VALUE`.
const NAME_FORBIDDEN: [char; 3] = [',', '"', '='];

/// The measurement file's columns every row has.
pub const FIXED_COLUMNS: [&str; 6] = ["group", "sample", "end", "x", "y", "z"];
/// The measurement file's orientation columns (a unit quaternion), all or none.
pub const ORIENTATION_COLUMNS: [&str; 4] = ["qw", "qx", "qy", "qz"];
/// The measurement file's covariance columns (the upper triangle, m²), all or none.
pub const COVARIANCE_COLUMNS: [&str; 6] = [
    "cov_xx_m2",
    "cov_xy_m2",
    "cov_xz_m2",
    "cov_yy_m2",
    "cov_yz_m2",
    "cov_zz_m2",
];

/// Whether `name` is one of the measurement file's own columns (or the `test` group), so that a
/// joint of that name could not be told from it: such joint names are refused where URDFs are
/// read.
pub fn is_reserved_name(name: &str) -> bool {
    name == "test"
        || name == "pose"
        || FIXED_COLUMNS.contains(&name)
        || ORIENTATION_COLUMNS.contains(&name)
        || COVARIANCE_COLUMNS.contains(&name)
}

/// What is wrong with a name, or `None`: names are non-empty, have no whitespace at either end
/// and no control characters (the measurement file trims its fields), and none of `,` `"` `=`.
fn bad_name(name: &str) -> Option<String> {
    if name.trim() != name {
        return Some("has whitespace at its start or end".to_string());
    }
    if name.chars().any(char::is_control) {
        return Some("contains a control character".to_string());
    }
    if name.starts_with('#') {
        return Some("starts with '#', which starts a comment in the measurement file".to_string());
    }
    NAME_FORBIDDEN
        .iter()
        .find(|c| name.contains(**c))
        .map(|c| format!("contains '{c}', which the measurement file and --q use as a separator"))
}

/// The reserved names appear only as the rig's own measurement frame: an empty root link
/// [`MEASUREMENT_FRAME_LINK`] whose one joint is the fixed joint [`MEASUREMENT_FRAME_JOINT`]
/// (as [`Robot::in_measurement_frame`](super::Robot::in_measurement_frame) builds it and the rig writes it in `*_true.urdf`).
pub(super) fn check_measurement_frame(
    links: &[Link],
    joints: &[Joint],
    root: usize,
    joint_links: &[(usize, usize)],
) -> Result<(), RobotError> {
    let reserved = |kind, name: &str| RobotError::ReservedFrameName {
        kind,
        name: name.to_string(),
    };
    for (i, link) in links.iter().enumerate() {
        if link.name == MEASUREMENT_FRAME_JOINT {
            return Err(reserved(NameKind::Link, &link.name));
        }
        if link.name == MEASUREMENT_FRAME_LINK {
            let children: Vec<usize> = (0..joints.len())
                .filter(|&j| joint_links[j].0 == i)
                .collect();
            let is_mount = |j: usize| {
                joints[j].name == MEASUREMENT_FRAME_JOINT && joints[j].kind == JointKind::Fixed
            };
            let empty =
                link.inertial.is_none() && link.visuals.is_empty() && link.collisions.is_empty();
            if i != root || !empty || children.len() != 1 || !is_mount(children[0]) {
                return Err(reserved(NameKind::Link, &link.name));
            }
        }
    }
    for (j, joint) in joints.iter().enumerate() {
        let parent = &links[joint_links[j].0].name;
        if joint.name == MEASUREMENT_FRAME_LINK
            || (joint.name == MEASUREMENT_FRAME_JOINT
                && (parent != MEASUREMENT_FRAME_LINK || joint.kind != JointKind::Fixed))
        {
            return Err(reserved(NameKind::Joint, &joint.name));
        }
    }
    Ok(())
}

/// Every link and joint name is non-empty and well formed ([`bad_name`]), and no joint takes a
/// column name of the measurement file.
pub(super) fn check_names(links: &[Link], joints: &[Joint]) -> Result<(), RobotError> {
    for (kind, names) in [
        (
            NameKind::Link,
            links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(),
        ),
        (
            NameKind::Joint,
            joints.iter().map(|j| j.name.as_str()).collect(),
        ),
    ] {
        for (i, n) in names.iter().enumerate() {
            if n.is_empty() {
                return Err(RobotError::EmptyName {
                    kind,
                    number: i + 1,
                });
            }
            if let Some(problem) = bad_name(n) {
                return Err(RobotError::BadName {
                    kind,
                    name: n.to_string(),
                    problem,
                });
            }
        }
    }
    for joint in joints {
        if is_reserved_name(&joint.name) {
            return Err(RobotError::ReservedJointName(joint.name.clone()));
        }
    }
    Ok(())
}

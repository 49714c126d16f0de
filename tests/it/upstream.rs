//! What robot descriptions as their makers publish them carry (issue 25): each quirk is either
//! read as it means, with the loaded values asserted, or refused with the exact message, which
//! names the file, line, joint or link and says what to change. And the shipped public arm,
//! `urdf/ur5/ur5.urdf`, loads as it is.

// Upstream files round π (3.14159, 1.5708): these tests give those values on purpose.
#![allow(clippy::approx_constant)]

use nalgebra::Vector3;
use rig::model::robot::{JointKind, JointRange, Mimic, Robot, Shape};
use rig::model::target::{Target, TargetError, attach, default_ends};
use rig::model::urdf::parse;
use rig::truth::nongeometric::{NonGeometric, RATED_DEFLECTION_RAD};

use crate::common;

/// A `world` root, a fixed joint to `base_link`, joint `j1` (its type and children given), a
/// revolute `j2` to `tool0` and `extra` elements inside `<robot>`: the shape of an upstream arm.
fn arm(j1_type: &str, j1_children: &str, extra: &str) -> String {
    let inertial = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;
    format!(
        r#"<?xml version="1.0"?>
<robot name="up">
  <link name="world"/>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/></joint>
  <link name="base_link">{inertial}</link>
  <joint name="j1" type="{j1_type}"><parent link="base_link"/><child link="l1"/><origin xyz="0 0 0.1"/>{j1_children}</joint>
  <link name="l1">{inertial}</link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="tool0"/><origin xyz="0.2 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <link name="tool0">{inertial}</link>
  {extra}
</robot>
"#
    )
}

/// [`arm`] with a revolute `j1` turning about z within ±1 rad, and `extra` after it.
fn revolute_arm(extra: &str) -> String {
    arm(
        "revolute",
        r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/>"#,
        extra,
    )
}

fn load(text: &str) -> Robot {
    match parse(text, "up.urdf") {
        Ok(r) => r,
        Err(e) => panic!("refused: {e}"),
    }
}

fn refusal(text: &str) -> String {
    match parse(text, "up.urdf") {
        Ok(_) => panic!("accepted"),
        Err(e) => e.to_string(),
    }
}

/// `line:column` (from 1) of the first `needle` in `text`.
fn at(text: &str, needle: &str) -> String {
    let before = &text[..text.find(needle).expect("needle")];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    format!("{line}:{column}")
}

fn joint<'a>(robot: &'a Robot, name: &str) -> &'a rig::model::robot::Joint {
    robot.joint(robot.joint_index(name).expect("joint"))
}

#[test]
fn a_continuous_joint_without_limits_reads_as_continuous() {
    let robot = load(&arm("continuous", r#"<axis xyz="0 0 1"/>"#, ""));
    assert_eq!(
        joint(&robot, "j1").kind,
        JointKind::Continuous {
            axis: Vector3::z_axis(),
            effort: 0.0,
            velocity: 0.0,
        }
    );
    // Commanded within ±π, as every continuous joint.
    assert_eq!(
        joint(&robot, "j1").range(),
        JointRange::new(-std::f64::consts::PI, std::f64::consts::PI)
    );
    // Effort and velocity alone (Kinova Gen3's form), and position limits (dropped).
    for limit in [
        r#"<limit effort="39" velocity="0.8727"/>"#,
        r#"<limit lower="-3.14159" upper="3.14159" effort="39" velocity="0.8727"/>"#,
    ] {
        let robot = load(&arm(
            "continuous",
            &format!(r#"<axis xyz="0 0 1"/>{limit}"#),
            "",
        ));
        assert_eq!(
            joint(&robot, "j1").kind,
            JointKind::Continuous {
                axis: Vector3::z_axis(),
                effort: 39.0,
                velocity: 0.8727,
            },
            "{limit}"
        );
    }
}

#[test]
fn a_zero_axis_on_a_fixed_joint_is_irrelevant_and_on_a_movable_one_refused() {
    let with = revolute_arm("");
    let zero = with.replace(
        r#"<child link="base_link"/>"#,
        r#"<child link="base_link"/><axis xyz="0 0 0"/>"#,
    );
    assert_ne!(zero, with);
    assert_eq!(load(&zero), load(&with));
    assert_eq!(joint(&load(&zero), "world_joint").kind, JointKind::Fixed);
    let movable = with.replacen(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 0"/>"#, 1);
    assert_eq!(
        refusal(&movable),
        "up.urdf:6:3: joint 'j1' has a zero or non-finite axis: give <axis xyz> the direction it moves along or about, or make the joint fixed"
    );
}

#[test]
fn rounded_pi_is_read_as_written() {
    let robot = load(&arm(
        "revolute",
        r#"<axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="10" velocity="1"/>"#,
        "",
    ));
    let text = arm(
        "revolute",
        r#"<axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="10" velocity="1"/>"#,
        "",
    )
    .replace(
        r#"<origin xyz="0 0 0.1"/>"#,
        r#"<origin xyz="0 0 0.1" rpy="1.5708 0 0"/>"#,
    );
    let rotated = load(&text);
    assert_eq!(
        joint(&robot, "j1").range(),
        JointRange::new(-3.14159, 3.14159)
    );
    // Not snapped to π/2: the maker's rounded value, to the last bit of the rotation.
    let r = joint(&rotated, "j1").parent_from_joint.rotation;
    let (angle, axis) = (r.angle(), r.axis().unwrap());
    assert!((angle - 1.5708).abs() < 1e-15, "angle {angle}");
    assert!((axis.into_inner() - Vector3::x()).norm() < 1e-15);
    assert!((angle - std::f64::consts::FRAC_PI_2).abs() > 3e-6);
}

#[test]
fn effort_zero_means_not_given() {
    // ROS-Industrial's files give effort="0" on every joint; here on j1, with j2 driven.
    let robot = load(&arm(
        "revolute",
        r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0" velocity="0"/>"#,
        "",
    ));
    let limits = joint(&robot, "j1").kind.limits().unwrap();
    assert_eq!((limits.effort, limits.velocity), (0.0, 0.0));
    // The derived physics drives a joint without an effort like its nearest ancestor with one;
    // j1 has none, so it gets the stated fallback, and j2 its own effort's stiffness.
    let derived = NonGeometric::derived(&robot);
    let j2 = robot.movable_index_by_name("j2").unwrap();
    assert_eq!(
        derived.joint(&robot, j2).stiffness,
        10.0 / RATED_DEFLECTION_RAD
    );
    let j1 = robot.movable_index_by_name("j1").unwrap();
    assert!(derived.joint(&robot, j1).stiffness > 0.0);
    assert_ne!(
        derived.joint(&robot, j1).stiffness,
        derived.joint(&robot, j2).stiffness
    );
}

#[test]
fn travel_beyond_a_full_turn_is_legal_up_to_two_turns() {
    // ±450° (UR files give ±2π, some ±4π).
    let robot = load(&arm(
        "revolute",
        r#"<axis xyz="0 0 1"/><limit lower="-7.853981633974483" upper="7.853981633974483" effort="10" velocity="1"/>"#,
        "",
    ));
    assert_eq!(
        joint(&robot, "j1").range(),
        JointRange::new(-7.853981633974483, 7.853981633974483)
    );
    let beyond = arm(
        "revolute",
        r#"<axis xyz="0 0 1"/><limit lower="-13" upper="13" effort="10" velocity="1"/>"#,
        "",
    );
    assert_eq!(
        refusal(&beyond),
        "up.urdf:6:3: joint 'j1': <limit> lower is -13 rad; it must be finite, ≥ -12.5664 and at most 12.5664 rad (two turns each way): a joint that turns without end is continuous"
    );
}

#[test]
fn a_revolute_joint_without_limits_is_refused_saying_what_to_change() {
    let text = arm("revolute", r#"<axis xyz="0 0 1"/>"#, "");
    assert_eq!(
        refusal(&text),
        "up.urdf:6:3: joint 'j1' has an empty or inverted range (lower limit 0, upper limit 0; URDF reads a <limit>, or its lower or upper, not given as 0): a revolute or prismatic joint needs <limit> with lower < upper; make a joint that cannot move fixed, and one that turns without end continuous"
    );
    // A "limit" of ±999999 rad (a mobile base's turning joint) is no limit.
    let endless = arm(
        "revolute",
        r#"<axis xyz="0 0 1"/><limit lower="-999999" upper="999999" effort="10" velocity="1"/>"#,
        "",
    );
    assert!(
        refusal(&endless).ends_with("a joint that turns without end is continuous"),
        "{}",
        refusal(&endless)
    );
}

#[test]
fn a_material_inside_a_collision_is_ignored() {
    let text = revolute_arm("")
    .replace(
        r#"<link name="l1"><inertial>"#,
        r#"<link name="l1"><collision><geometry><box size="0.1 0.1 0.1"/></geometry><material name="grey"><color rgba="0.5 0.5 0.5 1"/></material></collision><visual><geometry><box size="0.1 0.1 0.1"/></geometry><material name="grey"><color rgba="0.5 0.5 0.5 1"/></material></visual><inertial>"#,
    );
    let robot = load(&text);
    let l1 = robot.link(robot.link_index("l1").unwrap());
    assert_eq!(l1.collisions.len(), 1);
    assert_eq!(l1.collisions[0].material, None);
    assert_eq!(
        l1.collisions[0].shape,
        Shape::Box {
            size: Vector3::new(0.1, 0.1, 0.1)
        }
    );
    // The visual keeps its colour.
    assert_eq!(
        l1.visuals[0].material.as_ref().unwrap().rgba,
        Some([0.5, 0.5, 0.5, 1.0])
    );
}

#[test]
fn mimic_joints_are_read_kept_and_written_back() {
    // A gripper: `finger_r` mimics `finger_l` (URDF's default multiplier 1 and offset 0), and
    // `finger_x` with its own multiplier and offset.
    let finger = |name: &str, mimic: &str| {
        format!(
            r#"<joint name="{name}" type="prismatic"><parent link="tool0"/><child link="{name}_link"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/>{mimic}</joint><link name="{name}_link"/>"#
        )
    };
    let gripper = [
        finger("finger_l", ""),
        finger("finger_r", r#"<mimic joint="finger_l"/>"#),
        finger(
            "finger_x",
            r#"<mimic joint="finger_l" multiplier="-2" offset="0.01"/>"#,
        ),
    ]
    .concat();
    let text = revolute_arm(&gripper);
    let robot = load(&text);
    assert_eq!(robot.dof(), 5, "every mimic joint is a joint of its own");
    assert_eq!(joint(&robot, "finger_l").mimic, None);
    assert_eq!(
        joint(&robot, "finger_r").mimic,
        Some(Mimic {
            joint: "finger_l".into(),
            multiplier: 1.0,
            offset: 0.0
        })
    );
    assert_eq!(
        joint(&robot, "finger_x").mimic,
        Some(Mimic {
            joint: "finger_l".into(),
            multiplier: -2.0,
            offset: 0.01
        })
    );
    // Written back, and read back to the same robot.
    let written = rig::model::urdf::to_string(&robot).unwrap();
    assert!(
        written.contains(r#"<mimic joint="finger_l" multiplier="1" offset="0"/>"#),
        "{written}"
    );
    assert_eq!(parse(&written, "w.urdf").unwrap(), robot);

    // The default ends leave out the links a mimic joint moves.
    let names = |ends: &[rig::model::robot::LinkIndex]| -> Vec<String> {
        let r = &robot;
        ends.iter().map(|&l| r.link(l).name.clone()).collect()
    };
    assert_eq!(names(&default_ends(&robot)), ["finger_l_link"]);
    // A target a mimic joint moves is refused, naming both joints and what to change.
    let target = |link: &str| Target {
        name: None,
        link: link.into(),
        link_from_target: None,
    };
    assert!(attach(&robot, &[target("tool0"), target("finger_l_link")]).is_ok());
    let e = attach(&robot, &[target("tool0"), target("finger_r_link")]).unwrap_err();
    assert!(matches!(e, TargetError::MovedByMimic { index: 1, .. }));
    assert_eq!(
        e.to_string(),
        "target 1 on link 'finger_r_link': joint 'finger_r' moves that link and mimics joint 'finger_l' in the URDF; the rig moves every joint on its own and cannot keep the two together: put the target on a link no mimic joint moves, or make 'finger_r' fixed, or delete its <mimic> if it is driven on its own"
    );

    // A mimic of no movable joint is refused at the joint; a fixed joint's mimic is dropped.
    let unknown = text.replace(r#"<mimic joint="finger_l"/>"#, r#"<mimic joint="finger"/>"#);
    let place = at(&unknown, r#"<joint name="finger_r""#);
    assert_eq!(
        refusal(&unknown),
        format!(
            "up.urdf:{place}: joint 'finger_r': <mimic> names joint 'finger', which is not another movable joint of the robot: name the joint it follows, or delete <mimic>"
        )
    );
    let of_fixed = text.replace(
        r#"<mimic joint="finger_l"/>"#,
        r#"<mimic joint="world_joint"/>"#,
    );
    assert!(
        refusal(&of_fixed)
            .contains("names joint 'world_joint', which is not another movable joint")
    );
    let fixed = text.replacen(
        r#"<child link="base_link"/>"#,
        r#"<child link="base_link"/><mimic joint="j1"/>"#,
        1,
    );
    assert_eq!(joint(&load(&fixed), "world_joint").mimic, None);
    let huge = text.replace(r#"multiplier="-2""#, r#"multiplier="1e6""#);
    assert!(
        refusal(&huge)
            .contains("joint 'finger_x': <mimic> multiplier is 1000000; it must be finite"),
        "{}",
        refusal(&huge)
    );
}

#[test]
fn a_world_root_and_base_frames_are_read_as_they_are() {
    let text = revolute_arm(
        // ROS-Industrial's `base` frame: fixed to base_link, turned by π (rounded).
        r#"<joint name="base_link-base" type="fixed"><origin rpy="0 0 3.14159"/><parent link="base_link"/><child link="base"/></joint><link name="base"/>"#,
    );
    let robot = load(&text);
    assert_eq!(robot.link(robot.root()).name, "world");
    assert_eq!(joint(&robot, "world_joint").kind, JointKind::Fixed);
    assert_eq!(robot.movable_names(), ["j1", "j2"]);
    // The `base` frame is no end: no joint moves it.
    let ends: Vec<_> = (default_ends(&robot).iter())
        .map(|&l| robot.link(l).name.clone())
        .collect();
    assert_eq!(ends, ["tool0"]);
    // A `base` frame above base_link, as the root: read as the root.
    let above = text
        .replace(
            r#"<link name="world"/>"#,
            r#"<link name="world"/><link name="top"/>"#,
        )
        .replace(
            r#"<parent link="world"/><child link="base_link"/>"#,
            r#"<parent link="world"/><child link="top"/></joint><joint name="top_joint" type="fixed"><parent link="top"/><child link="base_link"/>"#,
        );
    let above = load(&above);
    assert_eq!(above.link(above.root()).name, "world");
    assert_eq!(above.dof(), 2);
}

#[test]
fn point_sized_placeholder_shapes_are_dropped_and_flat_ones_refused() {
    // Kinova's and Rethink's files give `<box size="0 0 0"/>` visuals, Drake's Atlas spheres of
    // radius 0.
    let text = revolute_arm("")
    .replace(
        r#"<link name="l1"><inertial>"#,
        r#"<link name="l1"><visual><geometry><box size="0 0 0"/></geometry></visual><collision><geometry><sphere radius="0"/></geometry></collision><collision><geometry><cylinder radius="0" length="0"/></geometry></collision><collision><geometry><sphere radius="0.05"/></geometry></collision><inertial>"#,
    );
    let robot = load(&text);
    let l1 = robot.link(robot.link_index("l1").unwrap());
    assert!(l1.visuals.is_empty());
    assert_eq!(l1.collisions.len(), 1);
    assert_eq!(l1.collisions[0].shape, Shape::Sphere { radius: 0.05 });
    let flat = text.replace(r#"<box size="0 0 0"/>"#, r#"<box size="0.1 0 0.1"/>"#);
    assert_eq!(
        refusal(&flat),
        "up.urdf:7:3: link 'l1': visual 1 <box> size (y) is 0 m; it must be finite, > 0 and at most 10000 m"
    );
}

#[test]
fn elements_given_twice_or_misplaced_are_refused_saying_what_to_change() {
    // A hand-edited xArm file gives a joint two origins, and a table link a material inside its
    // geometry.
    let text = revolute_arm("");
    let twice = text.replace(
        r#"<origin xyz="0 0 0.1"/>"#,
        r#"<origin xyz="0 0 0.1"/><origin xyz="0 0 0.2"/>"#,
    );
    let column = twice
        .lines()
        .nth(5)
        .unwrap()
        .find(r#"<origin xyz="0 0 0.2""#)
        .unwrap()
        + 1;
    assert_eq!(
        refusal(&twice),
        format!(
            "up.urdf:6:{column}: joint 'j1': <origin> given twice in <joint>: delete the one you do not mean (ROS's parser reads the first; the rig does not guess)"
        )
    );
    let inside = text.replace(
        r#"<link name="l1"><inertial>"#,
        r#"<link name="l1"><visual><geometry><box size="0.1 0.1 0.1"/><material name="wood"/></geometry></visual><inertial>"#,
    );
    let column = inside.lines().nth(6).unwrap().find(r#"<material"#).unwrap() + 1;
    assert_eq!(
        refusal(&inside),
        format!(
            "up.urdf:7:{column}: link 'l1', visual 1: <material> is not a shape: <geometry> holds one of <box>, <cylinder>, <capsule>, <sphere>, <mesh>: move it out of <geometry>, beside it in its <visual> or <collision>"
        )
    );
}

#[test]
fn the_shipped_ur5_loads_as_published() {
    let path = common::crate_path("urdf/ur5/ur5.urdf");
    let robot = rig::model::urdf::load(&path).unwrap();
    assert_eq!(robot.name(), "ur5");
    assert_eq!(robot.link(robot.root()).name, "world");
    assert_eq!(
        robot.movable_names(),
        [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint"
        ]
    );
    for m in 0..robot.dof() {
        assert_eq!(
            robot.movable(m).range(),
            JointRange::new(-6.2831853, 6.2831853)
        );
    }
    let ends: Vec<_> = (default_ends(&robot).iter())
        .map(|&l| robot.link(l).name.clone())
        .collect();
    assert_eq!(ends, ["ee_link"]);
    // Seven collision meshes, each shipped beside it under the package's own layout.
    let mut meshes = 0;
    for link in robot.links() {
        for g in &link.collisions {
            if let Shape::Mesh { filename, .. } = &g.shape {
                let rel = filename
                    .strip_prefix("package://ur_description/")
                    .expect("a ur_description mesh");
                assert!(
                    common::crate_path(&format!("urdf/ur5/{rel}")).is_file(),
                    "{rel}"
                );
                meshes += 1;
            }
        }
    }
    assert_eq!(meshes, 7);
    assert_eq!(robot.mesh_count(), 14);
    // Every shipped byte is the upstream file's: the licence travels with it.
    assert!(common::crate_path("urdf/ur5/LICENSE").is_file());
}

#[test]
fn derived_physics_without_efforts_or_masses_is_refused_naming_the_cause() {
    // The iiwa as published: effort="0" on every joint and no <inertial> anywhere. The derived
    // physics has nothing to derive a servo from, and without this check the simulation crept
    // for 20 000 steps ("did not settle ... still moves 1.1e-7 per step").
    let urdf = std::fs::read_to_string(common::crate_path("urdf/arm6.urdf")).unwrap();
    let mut bare = String::new();
    let mut rest = urdf.as_str();
    while let Some(a) = rest.find("<inertial>") {
        let b = a + rest[a..].find("</inertial>").unwrap() + "</inertial>".len();
        bare.push_str(&rest[..a]);
        rest = &rest[b..];
    }
    bare.push_str(rest);
    let bare = bare.replace("effort=\"150\"", "effort=\"0\"");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bare.urdf"), &bare).unwrap();
    let scenario = "robot = \"bare.urdf\"\ntrials = 1\nmethods = [\"refined\"]\n\n[nongeometric]\npreset = \"derived\"\n\n[tracker]\n\n[[targets]]\nlink = \"tool0\"\nkind = \"reflector\"\nxyz_mm = [0.0, 20.0, 20.0]\n";
    let path = dir.path().join("bare.toml");
    std::fs::write(&path, scenario).unwrap();
    let e = rig::experiment::scenario::load(&path)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("nongeometric: nothing gives joint 'shoulder_pan''s servo a stiffness")
            && e.contains("no effort limit")
            && e.contains("'shoulder_link'")
            && e.contains("without <inertial>"),
        "{e}"
    );
    // Given the efforts back, the masses are not needed: the rated deflection gives the servo.
    let efforts = bare.replace("effort=\"0\"", "effort=\"150\"");
    std::fs::write(dir.path().join("bare.urdf"), efforts).unwrap();
    rig::experiment::scenario::load(&path).unwrap();
}

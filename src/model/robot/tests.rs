//! Unit tests of the robot: joint ranges and kinds, the configuration order and the tree checks.

use super::*;

fn link(name: &str) -> Link {
    Link {
        name: name.into(),
        inertial: None,
        visuals: vec![],
        collisions: vec![],
    }
}

fn turning() -> JointKind {
    JointKind::Continuous {
        axis: Vector3::z_axis(),
        effort: 0.0,
        velocity: 0.0,
    }
}

fn joint(name: &str, kind: JointKind, parent: &str, child: &str) -> Joint {
    Joint {
        name: name.into(),
        kind,
        parent: parent.into(),
        child: child.into(),
        parent_from_joint: Isometry3::translation(0.0, 0.0, 0.1),
        dynamics: None,
        mimic: None,
    }
}

#[test]
fn joint_range_arithmetic() {
    let r = JointRange::new(-0.5, 1.5);
    assert_eq!((r.span(), r.mid()), (2.0, 0.5));
    assert!(r.contains(-0.5) && r.contains(1.5) && r.contains(0.0));
    assert!(!r.contains(-0.500001) && !r.contains(1.6) && !r.contains(f64::NAN));
    assert_eq!(
        (r.clamp(-3.0), r.clamp(0.25), r.clamp(9.0)),
        (-0.5, 0.25, 1.5)
    );
    // The range of each kind: its limits, ±π when continuous, the one value 0 when fixed.
    let limited = Joint {
        kind: JointKind::Prismatic {
            axis: Vector3::x_axis(),
            limits: Limits {
                range: r,
                effort: 1.0,
                velocity: 2.0,
            },
        },
        ..joint("p", JointKind::Fixed, "a", "b")
    };
    assert_eq!(limited.range(), r);
    let pi = std::f64::consts::PI;
    assert_eq!(
        joint("c", turning(), "a", "b").range(),
        JointRange::new(-pi, pi)
    );
    assert_eq!(
        joint("f", JointKind::Fixed, "a", "b").range(),
        JointRange::new(0.0, 0.0)
    );
}

#[test]
fn a_fixed_joint_has_no_axis_to_set() {
    let mut fixed = JointKind::Fixed;
    fixed.set_axis(Vector3::y_axis());
    assert_eq!(
        (fixed, fixed.axis(), fixed.limits()),
        (JointKind::Fixed, None, None)
    );
    let mut turning = turning();
    turning.set_axis(Vector3::y_axis());
    assert_eq!(turning.axis(), Some(Vector3::y_axis()));
    assert_eq!(turning.to_string(), "continuous");
    assert!(turning.limits().is_none() && turning.is_rotary() && turning.is_movable());
}

#[test]
fn order_and_chains() {
    let links = ["a", "b", "c", "d", "e"].map(link).to_vec();
    let joints = vec![
        joint("j1", turning(), "a", "b"),
        joint("f", JointKind::Fixed, "b", "c"),
        joint("j2", turning(), "c", "d"),
        joint("j3", turning(), "b", "e"),
    ];
    let r = Robot::new("t", links, joints, vec![]).unwrap();
    assert_eq!(r.movable_names(), vec!["j1", "j2", "j3"]);
    assert_eq!(r.movable_parent(1), Some(0));
    assert_eq!(r.movable_parent(2), Some(0));
    assert!(r.is_movable_ancestor(0, 2));
    assert!(!r.is_movable_ancestor(1, 2));
    assert_eq!(r.last_movable_of_link(r.link_index("c").unwrap()), Some(0));
    let (d, e) = (r.link_index("d").unwrap(), r.link_index("e").unwrap());
    assert_eq!(r.leaf_links(), vec![d, e]);
    let poses = r.root_from_links(&[0.0, 0.0, 0.0]);
    assert!((poses[d].translation.z - 0.3).abs() < 1e-15);
}

#[test]
fn rejects_loops_and_roots() {
    let links = ["a", "b", "c"].map(link).to_vec();
    let loop_joints = vec![
        joint("j1", JointKind::Fixed, "a", "b"),
        joint("j2", JointKind::Fixed, "a", "c"),
        joint("j3", JointKind::Fixed, "b", "c"),
    ];
    let e = Robot::new("t", links.clone(), loop_joints, vec![]).unwrap_err();
    assert!(e.to_string().contains("'j3'"), "{e}");
    let two_roots = vec![joint("j1", JointKind::Fixed, "a", "b")];
    let e = Robot::new("t", links.clone(), two_roots, vec![]).unwrap_err();
    assert!(e.to_string().contains("'a', 'c'"), "{e}");
    let cycle = vec![
        joint("j1", JointKind::Fixed, "a", "b"),
        joint("j2", JointKind::Fixed, "b", "a"),
        joint("j3", JointKind::Fixed, "b", "c"),
    ];
    let e = Robot::new("t", links, cycle, vec![]).unwrap_err();
    assert_eq!(e, RobotError::NoRoot("'j1', 'j2'".into()));
}

//! Unit tests of the URDF boundary: a round trip, gimbal-safe rpy and what it refuses.

use nalgebra::UnitQuaternion;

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
    assert_eq!(
        e,
        "m.urdf:8:7: joint 'j': <mimic> names joint 'k', which is not another movable joint of the robot: name the joint it follows, or delete <mimic>"
    );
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

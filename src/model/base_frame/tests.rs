use super::*;
use crate::model::cpc::CpcModel;

fn load(name: &str) -> Robot {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(name);
    crate::model::urdf::load(&path).unwrap()
}

fn arm() -> Robot {
    load("arm6.urdf")
}

#[test]
fn the_base_frame_keeps_the_kinematics_and_the_nominal_base() {
    let nominal = arm();
    // An industrial arm's errors: 1 mm and 0.1° per origin, 0.1° of axis tilt and encoder.
    let spec = crate::truth::perturb::PerturbationSpec {
        origin_mm: 1.0,
        origin_deg: 0.1,
        axis_deg: 0.1,
        encoder_deg: 0.1,
    };
    let truth = crate::truth::perturb::perturb(&nominal, &spec, 7);
    let tool = nominal.link_index("tool0").unwrap();
    let world_from_root =
        Isometry3::new(Vector3::new(0.4, -1.2, 2.0), Vector3::new(0.3, -0.2, 1.1));
    let model = CpcModel::from_robot(&truth, &world_from_root, &[tool]).unwrap();
    let calibrated = model.to_robot(&nominal).unwrap();
    let InBaseFrame {
        robot,
        measurement_from_base,
    } = in_base_frame(&calibrated, &nominal).unwrap();
    // Joint 1's origin is the nominal's; the kinematics are the model's.
    let first = robot.joint(robot.movable_joint(0));
    let drawn = nominal.joint(nominal.movable_joint(0));
    assert!(
        (first.parent_from_joint.translation.vector - drawn.parent_from_joint.translation.vector)
            .norm()
            < 1e-12
    );
    assert!(
        first
            .parent_from_joint
            .rotation
            .angle_to(&drawn.parent_from_joint.rotation)
            < 1e-12
    );
    for q in [[0.0; 6], [0.3, -0.7, 1.1, 0.2, -0.4, 2.0]] {
        let in_base = robot.root_from_links(&q)[tool];
        let p = measurement_from_base * nalgebra::Point3::from(in_base.translation.vector);
        let expected = model.end_points(&q)[0];
        assert!((p - expected).norm() < 1e-12, "{}", (p - expected).norm());
    }
    // Every correction is the perturbation's size: within 5 mm and 0.5°.
    let c = corrections(&robot, &nominal);
    assert!(!c.is_empty());
    assert!(c.iter().all(|c| c.joint != drawn.name), "{c:?}");
    for j in &c {
        let d = Vector3::from(j.dxyz_mm).norm();
        assert!(d < 5.0, "{j:?}");
        assert!(j.drpy_deg.iter().all(|a| a.abs() < 0.5), "{j:?}");
    }
}

#[test]
fn a_robot_on_prismatic_joints_stands_where_it_was_placed() {
    // The head: table_x and table_y prismatic, then pan. A prismatic frame's place is no
    // measured fact; the base must still stand where the robot does (1.5 m from the camera),
    // and pan's origin stay the nominal's, not take that distance.
    let nominal = load("iis_head.urdf");
    let spec = crate::truth::perturb::PerturbationSpec::default();
    let truth = crate::truth::perturb::perturb(&nominal, &spec, 3);
    let ends: Vec<_> = ["plate_left", "plate_right"]
        .iter()
        .map(|n| nominal.link_index(n).unwrap())
        .collect();
    let world_from_root =
        Isometry3::new(Vector3::new(0.0, 0.3, 1.55), Vector3::new(1.2, -0.1, 0.2));
    let model = CpcModel::from_robot(&truth, &world_from_root, &ends).unwrap();
    let calibrated = model.to_robot(&nominal).unwrap();
    let InBaseFrame {
        robot,
        measurement_from_base,
    } = in_base_frame(&calibrated, &nominal).unwrap();
    let off =
        (measurement_from_base.translation.vector - world_from_root.translation.vector).norm();
    assert!(off < 0.01, "the base {off} m from where the robot stands");
    let q = [0.02, -0.03, 0.3, -0.2, 0.1, -0.1];
    for (e, &end) in ends.iter().enumerate() {
        let in_base = robot.root_from_links(&q)[end];
        let p = measurement_from_base * nalgebra::Point3::from(in_base.translation.vector);
        assert!((p - model.end_points(&q)[e]).norm() < 1e-12);
    }
    // The perturbation's size (1 mm and 0.5° per origin, 1° of encoder) and no more.
    for j in &corrections(&robot, &nominal) {
        let d = Vector3::from(j.dxyz_mm).norm();
        assert!(d < 10.0, "{j:?}");
    }
}

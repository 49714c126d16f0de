use super::*;
use crate::model::cpc::CpcModel;

fn arm() -> Robot {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/arm6.urdf");
    crate::model::urdf::load(&path).unwrap()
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

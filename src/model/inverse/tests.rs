use super::*;
use crate::model::robot::Robot;
use crate::model::target::{Target, attach};
use nalgebra::Isometry3;
use rand::RngExt;

fn load(name: &str) -> Robot {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("urdf")
        .join(name);
    crate::model::urdf::load(&path).unwrap()
}

/// `robot` with targets `at` (link, offset m), its model and its joints' ranges.
fn model_of(robot: &Robot, at: &[(&str, [f64; 3])]) -> (CpcModel, Vec<JointRange>) {
    let targets: Vec<Target> = (at.iter().enumerate())
        .map(|(i, (link, [x, y, z]))| Target {
            name: Some(format!("t{i}")),
            link: link.to_string(),
            link_from_target: Some(Isometry3::translation(*x, *y, *z)),
        })
        .collect();
    let (robot, ends) = attach(robot, &targets).unwrap();
    let world_from_root = Isometry3::new(Vector3::new(0.2, -0.1, 1.5), Vector3::new(0.1, 0.2, 0.3));
    let model = CpcModel::from_robot(&robot, &world_from_root, &ends).unwrap();
    let ranges = (0..robot.dof()).map(|m| robot.movable(m).range()).collect();
    (model, ranges)
}

/// Random reachable targets (the model's points at random configurations within 80 % of the
/// ranges), each inverted from a start 0.05 rad (or 5 mm) per joint away: the worst distance
/// of a target from its point, m.
fn worst_round_trip(model: &CpcModel, ranges: &[JointRange], trials: usize) -> f64 {
    let mut rng = crate::truth::random::rng(11, 3);
    let mut worst = 0.0f64;
    for _ in 0..trials {
        let q: Vec<f64> = (ranges.iter())
            .map(|r| {
                let (mid, half) = ((r.lower + r.upper) / 2.0, 0.4 * (r.upper - r.lower));
                mid + half * rng.random_range(-1.0..1.0)
            })
            .collect();
        let points = model.end_points(&q);
        let targets: Vec<PointTarget> = (0..model.ends.len())
            .map(|end| PointTarget::at(end, points[end]))
            .collect();
        let start: Vec<f64> = (q.iter().zip(model.joints.iter()))
            .map(|(v, j)| match j.kind {
                AxisKind::Revolute => v + 0.05 * rng.random_range(-1.0..1.0),
                AxisKind::Prismatic => v + 0.005 * rng.random_range(-1.0..1.0),
            })
            .collect();
        let solved = inverse(model, ranges, &targets, &start).unwrap();
        let reached = model.end_points(&solved);
        for t in &targets {
            worst = worst.max((reached[t.end] - t.point).norm());
        }
    }
    worst
}

#[test]
fn forward_of_the_inverse_is_the_target_on_the_arm_the_scara_and_the_head() {
    let arm = load("arm6.urdf");
    let reflectors = [
        ("tool0", [0.06, 0.0, 0.02]),
        ("tool0", [-0.03, 0.052, 0.02]),
        ("tool0", [-0.03, -0.052, 0.02]),
    ];
    let (model, ranges) = model_of(&arm, &reflectors);
    assert!(worst_round_trip(&model, &ranges, 200) < REACHED_M);
    let head = load("iis_head.urdf");
    let (model, ranges) = model_of(
        &head,
        &[
            ("plate_left", [0.0, 0.03, 0.0]),
            ("plate_right", [0.0, 0.03, 0.0]),
        ],
    );
    assert!(worst_round_trip(&model, &ranges, 200) < REACHED_M);
    let scara = load("scara.urdf");
    let (model, ranges) = model_of(
        &scara,
        &[
            ("flange", [0.04, 0.0, -0.01]),
            ("flange", [0.0, 0.04, -0.01]),
        ],
    );
    assert!(worst_round_trip(&model, &ranges, 200) < REACHED_M);
}

#[test]
fn an_unreachable_target_is_refused_naming_the_miss_and_a_singular_one_the_lost_direction() {
    let arm = load("arm6.urdf");
    let (model, ranges) = model_of(&arm, &[("tool0", [0.0, 0.0, 0.05])]);
    let home = vec![0.0; 6];
    let far = PointTarget::at(0, model.end_points(&home)[0] + Vector3::new(0.0, 0.0, 5.0));
    let e = inverse(&model, &ranges, &[far], &home).unwrap_err();
    assert!(
        matches!(e, InverseError::Unreachable { miss_mm, .. } if miss_mm > 3000.0),
        "{e}"
    );
    assert!(
        e.to_string().starts_with("unreachable: end 't0' stays"),
        "{e}"
    );
    // The SCARA stretched straight, its target on the roll axis: both arm joints move the
    // target the same way, and the radial direction is lost.
    let scara = load("scara.urdf");
    let (scara, scara_ranges) = model_of(&scara, &[("flange", [0.0, 0.0, -0.01])]);
    let straight = vec![0.3, 0.0, 0.05, 0.0];
    let at = PointTarget::at(0, scara.end_points(&straight)[0]);
    let e = inverse(&scara, &scara_ranges, &[at], &straight).unwrap_err();
    assert!(
        matches!(
            e,
            InverseError::Singular {
                rank: 2,
                wanted: 3,
                ..
            }
        ),
        "{e}"
    );
    let e = inverse(
        &model,
        &ranges,
        &[PointTarget::at(3, Point3::origin())],
        &home,
    )
    .unwrap_err();
    assert_eq!(e, InverseError::NoSuchEnd(3));
}

#[test]
fn a_held_orientation_is_met_with_the_point_on_the_arm() {
    let arm = load("arm6.urdf");
    let (model, ranges) = model_of(&arm, &[("tool0", [0.0, 0.01, 0.0])]);
    let mut rng = crate::truth::random::rng(5, 3);
    let k = model.ends[0].joint.unwrap();
    for _ in 0..100 {
        let q: Vec<f64> = (0..model.dof())
            // Away from the elbow's and the wrist's singularities (elbow or wrist_2 at 0).
            .map(|m| [0.0, 0.5, -1.0, 0.5, 0.8, 0.0][m] + rng.random_range(-0.3..0.3))
            .collect();
        let target = PointTarget {
            end: 0,
            point: model.end_points(&q)[0],
            orientation: Some(model.world_from_moved(&q)[k].rotation),
        };
        let start: Vec<f64> = q
            .iter()
            .map(|v| v + 0.1 * rng.random_range(-1.0..1.0))
            .collect();
        let solved = inverse(&model, &ranges, &[target], &start).unwrap();
        let miss = (model.end_points(&solved)[0] - target.point).norm();
        let turned =
            (model.world_from_moved(&solved)[k].rotation).angle_to(&target.orientation.unwrap());
        assert!(miss < REACHED_M && turned < 1e-11, "{miss} m, {turned} rad");
        // Six constraints on six joints: the configuration itself, to the descent's precision.
        let moved = (solved.iter().zip(&q))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(moved < 1e-9, "{moved} rad");
    }
}

#[test]
fn the_jacobian_is_the_residuals_derivative_with_a_held_orientation_far_from_its_target() {
    let arm = load("arm6.urdf");
    let (model, _) = model_of(&arm, &[("tool0", [0.0, 0.01, 0.0])]);
    let k = model.ends[0].joint.unwrap();
    let q = [0.3, 0.6, -1.2, 0.4, 0.7, -0.2];
    let other = [0.1, 0.8, -1.0, 0.2, 0.9, 0.3];
    // The target 0.1 m and some 20° from where the arm is.
    let target = PointTarget {
        end: 0,
        point: model.end_points(&other)[0],
        orientation: Some(model.world_from_moved(&other)[k].rotation),
    };
    let j = jacobian(&model, &[target], &q);
    let r = residuals(&model, &[target], &q);
    for m in 0..q.len() {
        let h = 1e-6;
        let (mut up, mut down) = (q.to_vec(), q.to_vec());
        up[m] += h;
        down[m] -= h;
        // The residual decreases by J dq.
        let numeric =
            (residuals(&model, &[target], &down) - residuals(&model, &[target], &up)) / (2.0 * h);
        let e = (numeric - j.column(m)).norm();
        assert!(e < 1e-8, "joint {m}: {e} (residual {})", r.norm());
    }
}

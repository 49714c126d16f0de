//! Round trips between the URDF tree, the CPC model and the calibrated URDF: every conversion is
//! exact, so forward kinematics agree to 1e-12 m everywhere.

use crate::common;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rig::experiment::plan::swept_range;
use rig::experiment::synth::{SynthSpec, synthesize};
use rig::identify::point_method;
use rig::model::cpc::CpcModel;
use rig::model::robot::{JointKind, JointRange, LinkIndex, Robot};
use rig::truth::perturb::{PerturbationSpec, perturb};
use rig::truth::random::{self, uniform};

const ROBOTS: [&str; 3] = ["iis_head", "scara", "arm6"];

fn random_configs(robot: &Robot, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = random::rng(seed, 99);
    (0..n)
        .map(|_| {
            (0..robot.dof())
                .map(|m| {
                    let range = swept_range(robot, m, 1.0);
                    let (lo, hi) = (range.lower, range.upper);
                    uniform(&mut rng, lo, hi)
                })
                .collect()
        })
        .collect()
}

/// URDF -> CPC -> URDF text -> URDF: every link of the exported robot is where the original's is.
fn assert_round_trip(robot: &Robot, world_from_root: &Isometry3<f64>, label: &str) {
    let ends = robot.leaf_links();
    let model = CpcModel::from_robot(robot, world_from_root, &ends).unwrap();
    let exported = model.to_robot(robot).unwrap();
    let text = rig::model::urdf::to_string(&exported).unwrap();
    let reread = rig::model::urdf::parse(&text, "exported.urdf").unwrap();
    assert_eq!(reread.movable_names(), robot.movable_names());
    let mut worst_cpc: f64 = 0.0;
    let mut worst_urdf: f64 = 0.0;
    for q in random_configs(robot, 20, 5) {
        let original = robot.root_from_links(&q);
        let cpc_points = model.end_points(&q);
        let back = reread.root_from_links(&q);
        for (i, &e) in ends.iter().enumerate() {
            let truth = (world_from_root * Point3::from(original[e].translation.vector)).coords;
            worst_cpc = worst_cpc.max((cpc_points[i].coords - truth).norm());
            worst_urdf = worst_urdf.max((back[e].translation.vector - truth).norm());
        }
        if *world_from_root == Isometry3::identity() {
            // Same frame: every link, not only the ends, comes back in place.
            for (a, b) in original.iter().zip(&back) {
                worst_urdf = worst_urdf.max((a.translation.vector - b.translation.vector).norm());
                assert!(
                    (a.rotation.inverse() * b.rotation).imag().norm() < 1e-12,
                    "{label}"
                );
            }
        }
    }
    assert!(
        worst_cpc < 1e-12,
        "{label}: CPC vs URDF forward kinematics {worst_cpc} m"
    );
    assert!(worst_urdf < 1e-12, "{label}: exported URDF {worst_urdf} m");
}

#[test]
fn nominal_robots_round_trip_exactly() {
    for name in ROBOTS {
        assert_round_trip(&common::robot(name), &Isometry3::identity(), name);
    }
}

#[test]
fn perturbed_robots_round_trip_exactly_in_any_measurement_frame() {
    let camera_from_root = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 1.5),
        UnitQuaternion::from_euler_angles(0.4, -2.0, 1.0),
    );
    for name in ROBOTS {
        let nominal = common::robot(name);
        for seed in 0..5 {
            let truth = perturb(&nominal, &PerturbationSpec::default(), seed);
            assert_round_trip(&truth, &Isometry3::identity(), name);
            assert_round_trip(&truth, &camera_from_root, name);
        }
    }
}

#[test]
fn calibrated_urdf_reproduces_the_identified_model() {
    for name in ROBOTS {
        let nominal = common::robot(name);
        let spec = SynthSpec {
            noise_m: 0.2e-3,
            ..SynthSpec::default()
        };
        let problem = synthesize(&nominal, &spec).unwrap();
        let id = point_method(&nominal, &problem.data).unwrap();
        let text = rig::model::urdf::to_string(&id.model.to_robot(&nominal).unwrap()).unwrap();
        let calibrated = rig::model::urdf::parse(&text, "calibrated.urdf").unwrap();
        let ends: Vec<LinkIndex> = id
            .model
            .ends
            .iter()
            .map(|e| calibrated.link_index(&e.name).unwrap())
            .collect();
        for q in random_configs(&nominal, 20, 8) {
            let model_points = id.model.end_points(&q);
            let poses = calibrated.root_from_links(&q);
            for (p, &e) in model_points.iter().zip(&ends) {
                let err = (p.coords - poses[e].translation.vector).norm();
                assert!(err < 1e-12, "{name}: calibrated URDF off by {err} m");
            }
        }
        // The calibrated URDF, read back as a robot, converts to the same model.
        let again = CpcModel::from_robot(&calibrated, &Isometry3::identity(), &ends).unwrap();
        for (a, b) in again.joints.iter().zip(&id.model.joints) {
            assert_eq!(a.sign, b.sign, "{name} {}", a.name);
            assert!((a.axis - b.axis).norm() < 1e-12, "{name} {}", a.name);
            assert!(
                (a.offset_m - b.offset_m).norm() < 1e-12,
                "{name} {}",
                a.name
            );
        }
    }
}

/// arm6 with a `<limit>` on its continuous joint `wrist_3` (`attrs`, which may hold position
/// limits too: URDF allows them, and the rig drops them for a continuous joint).
fn arm6_with_wrist_limit(attrs: &str) -> String {
    let text = std::fs::read_to_string(common::crate_path("urdf/arm6.urdf")).unwrap();
    let anchor = "<joint name=\"wrist_3\" type=\"continuous\">";
    assert!(text.contains(anchor), "arm6's wrist_3 is continuous");
    let at = text.find(anchor).unwrap();
    let axis = at + text[at..].find("<axis").unwrap();
    format!("{}<limit {attrs}/>{}", &text[..axis], &text[axis..])
}

/// The continuous joint `wrist_3` of `robot`: its axis, effort and velocity.
fn wrist_3(robot: &Robot) -> (Vector3<f64>, f64, f64) {
    let j = &robot.joint(robot.joint_index("wrist_3").unwrap());
    match j.kind {
        JointKind::Continuous {
            axis,
            effort,
            velocity,
        } => (axis.into_inner(), effort, velocity),
        other => panic!("wrist_3 read back as {other}"),
    }
}

#[test]
fn a_continuous_joint_stays_continuous_with_its_effort_and_velocity() {
    let text = arm6_with_wrist_limit("lower=\"-1\" upper=\"1\" effort=\"12.5\" velocity=\"3.25\"");
    let robot = rig::model::urdf::parse(&text, "arm6.urdf").unwrap();
    let (axis, effort, velocity) = wrist_3(&robot);
    assert_eq!((axis, effort, velocity), (Vector3::y(), 12.5, 3.25));
    let m = robot.movable_index_by_name("wrist_3").unwrap();
    let joint = robot.movable(m);
    // Printed as what it is, wherever the library prints a joint's kind.
    assert_eq!(joint.kind.as_str(), "continuous");
    assert_eq!(joint.kind.to_string(), "continuous");
    // No position limits: its range is ±π, as the sampler and the physics have always used,
    // whatever lower and upper the file gave.
    assert!(joint.kind.limits().is_none());
    assert_eq!(
        joint.range(),
        JointRange::new(-std::f64::consts::PI, std::f64::consts::PI)
    );
    assert_eq!(robot.home()[m], 0.0);
    let range = swept_range(&robot, m, 0.5);
    let (lo, hi) = (range.lower, range.upper);
    assert!(
        (lo + 0.5 * std::f64::consts::PI).abs() < 1e-15
            && (hi - 0.5 * std::f64::consts::PI).abs() < 1e-15
    );

    // Written back as continuous with a <limit> of effort and velocity only, and read back the same.
    let written = rig::model::urdf::to_string(&robot).unwrap();
    let at = written.find("<joint name=\"wrist_3\"").unwrap();
    let element = &written[at..at + written[at..].find("</joint>").unwrap()];
    assert!(element.contains("type=\"continuous\""), "{element}");
    assert!(
        element.contains("<limit effort=\"12.5\" velocity=\"3.25\"/>"),
        "{element}"
    );
    assert!(
        !element.contains("lower") && !element.contains("upper"),
        "{element}"
    );
    let again = rig::model::urdf::parse(&written, "again.urdf").unwrap();
    assert_eq!(wrist_3(&again), (Vector3::y(), 12.5, 3.25));
    assert_eq!(again.joints(), robot.joints());
}

#[test]
fn a_continuous_joint_survives_perturbation_and_calibration_export() {
    let nominal = rig::model::urdf::parse(
        &arm6_with_wrist_limit("effort=\"7\" velocity=\"0.5\""),
        "arm6.urdf",
    )
    .unwrap();
    let truth = perturb(&nominal, &PerturbationSpec::default(), 3);
    let (_, effort, velocity) = wrist_3(&truth);
    assert_eq!((effort, velocity), (7.0, 0.5));
    // The URDF the rig writes after calibration (CPC model -> robot -> text) keeps it too.
    let ends = truth.leaf_links();
    let model = CpcModel::from_robot(&truth, &Isometry3::identity(), &ends).unwrap();
    let text = rig::model::urdf::to_string(&model.to_robot(&nominal).unwrap()).unwrap();
    let calibrated = rig::model::urdf::parse(&text, "calibrated.urdf").unwrap();
    let (_, effort, velocity) = wrist_3(&calibrated);
    assert_eq!((effort, velocity), (7.0, 0.5));
    // Its axis is the true one (which the perturbation tilted), seen from the root at home.
    let root_from_axis = |r: &Robot| {
        let j = r.joint_index("wrist_3").unwrap();
        let (parent, _) = r.joint_links(j);
        let home = r.root_from_links(&vec![0.0; r.dof()]);
        (home[parent] * r.joint(j).parent_from_joint).rotation * wrist_3(r).0
    };
    let (exported, true_axis) = (root_from_axis(&calibrated), root_from_axis(&truth));
    assert!(
        (exported - true_axis).norm() < 1e-12,
        "{exported} vs {true_axis}"
    );
    assert!(
        (true_axis - root_from_axis(&nominal)).norm() > 1e-6,
        "the axis was perturbed"
    );
    // A continuous joint with no <limit> (arm6 as shipped) reads with effort and velocity 0
    // ("not given") and writes <limit effort="0" velocity="0"/>.
    let shipped = common::robot("arm6");
    assert_eq!(wrist_3(&shipped).1, 0.0);
    assert_eq!(wrist_3(&shipped).2, 0.0);
    let written = rig::model::urdf::to_string(&shipped).unwrap();
    let at = written.find("<joint name=\"wrist_3\"").unwrap();
    let element = &written[at..at + written[at..].find("</joint>").unwrap()];
    assert!(
        element.contains("<limit effort=\"0\" velocity=\"0\"/>"),
        "{element}"
    );
}

#[test]
fn the_model_mismatch_message_names_a_continuous_joint_as_continuous() {
    let scara = common::robot("scara");
    let model = CpcModel::from_robot(&scara, &Isometry3::identity(), &scara.leaf_links()).unwrap();
    let e = model
        .to_robot(&common::robot("arm6"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("wrist_3 (continuous)"), "{e}");
}

//! Round trips between the URDF tree, the CPC model and the calibrated URDF: every conversion is
//! exact, so forward kinematics agree to 1e-12 m everywhere.

use crate::common;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use rig::experiment::synth::{SynthSpec, swept_range, synthesize};
use rig::identify::point_method;
use rig::model::cpc::CpcModel;
use rig::model::robot::Robot;
use rig::truth::perturb::{PerturbationSpec, perturb};
use rig::truth::random::{self, uniform};

const ROBOTS: [&str; 3] = ["iis_head", "scara", "arm6"];

fn random_configs(robot: &Robot, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = random::rng(seed, 99);
    (0..n)
        .map(|_| {
            (0..robot.dof())
                .map(|m| {
                    let (lo, hi) = swept_range(robot, m, 1.0);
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
        let ends: Vec<usize> = id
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

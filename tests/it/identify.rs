//! Method-I against ground truth: exact recovery from noise-free data on every shipped robot,
//! accuracy under point noise, the sign rule, and the calibrated-URDF round trip.

use crate::common;

use rig::experiment::synth::{SynthSpec, synthesize};
use rig::identify::point_method;

fn noise_free_recovery(name: &str, move_earlier_joints: bool) {
    let nominal = common::robot(name);
    for seed in 1..=5 {
        let spec = SynthSpec {
            seed,
            move_earlier_joints,
            ..SynthSpec::default()
        };
        let common::PointFit { problem, id, score } = common::point_fit(&nominal, &spec);
        assert_eq!(score.position.count, 19 * problem.ends.len());
        common::assert_exact(&score, &format!("{name} seed {seed}"));
        for f in &id.fits {
            assert!(
                f.residual_rms_m < 1e-9,
                "{name}: {} residual {}",
                f.joint,
                f.residual_rms_m
            );
        }
    }
}

#[test]
fn noise_free_head_is_recovered_exactly() {
    noise_free_recovery("iis_head", false);
}

#[test]
fn noise_free_head_is_recovered_when_earlier_joints_move_within_groups() {
    noise_free_recovery("iis_head", true);
}

#[test]
fn noise_free_scara_is_recovered_exactly() {
    noise_free_recovery("scara", true);
}

#[test]
fn noise_free_six_joint_arm_is_recovered_exactly() {
    noise_free_recovery("arm6", true);
}

#[test]
fn downward_axes_get_sign_minus_one_and_still_fit() {
    // The SCARA's quill and roll axes point down (-z): both the exact conversion and the
    // identifier must choose s = -1 with b_z >= 0.
    let nominal = common::robot("scara");
    let problem = synthesize(&nominal, &SynthSpec::default()).unwrap();
    let id = point_method(&nominal, &problem.data).unwrap();
    for name in ["quill", "roll"] {
        let k = nominal.movable_index_by_name(name).unwrap();
        assert_eq!(problem.truth_model.joints[k].sign, -1.0, "truth {name}");
        assert_eq!(id.model.joints[k].sign, -1.0, "identified {name}");
        assert!(id.model.joints[k].axis.z >= 0.0);
        assert!(id.fits[k].residual_rms_m < 1e-12, "{name} fits");
    }
    for name in ["joint1", "joint2"] {
        let k = nominal.movable_index_by_name(name).unwrap();
        assert_eq!(id.model.joints[k].sign, 1.0, "{name}");
    }
}

#[test]
fn head_with_point_noise_stays_below_half_a_millimetre_over_50_seeds() {
    // 0.1 mm Gaussian noise per coordinate, 20 samples per joint, 19 held-out configurations.
    let nominal = common::robot("iis_head");
    let mut means = Vec::new();
    for seed in 0..50 {
        let spec = SynthSpec {
            seed,
            noise_m: 0.1e-3,
            ..SynthSpec::default()
        };
        let score = common::point_fit(&nominal, &spec).score;
        assert!(
            score.position.mean_m < 0.5e-3,
            "seed {seed}: mean held-out error {} mm",
            score.position.mean_m * 1e3
        );
        means.push(score.position.mean_m);
    }
    let overall = means.iter().sum::<f64>() / means.len() as f64;
    let worst = means.iter().copied().fold(0.0, f64::max);
    println!(
        "head, 0.1 mm noise, M = 20, 50 seeds: mean held-out position error {:.4} mm (worst seed {:.4} mm)",
        overall * 1e3,
        worst * 1e3
    );
    // The noise-free error is zero, so the error must be of the order of the noise: neither
    // far below it (which would mean the noise was not applied) nor near the limit.
    assert!(
        overall > 0.01e-3 && overall < 0.3e-3,
        "mean {} mm",
        overall * 1e3
    );
}

#[test]
fn one_dispatch_runs_every_method_as_its_own_function() {
    use rig::identify::{Method, run};
    let head = common::robot("iis_head");
    let spec = SynthSpec {
        instrument: Some(rig::measure::instrument::Instrument::from(
            rig::measure::observe::MeasurementSystem::paper(
                rig::measure::observe::ObservationModel::Gaussian { sigma_px: 0.1 },
            ),
        )),
        ..SynthSpec::default()
    };
    let problem = synthesize(&head, &spec).unwrap();
    let data = &problem.data;
    for method in Method::ALL {
        let (id, report) = run(method, &head, data).unwrap();
        // The same model, to the bit, as the method's own function; a report only when refined.
        let (direct, direct_report) = match method {
            Method::Point => (point_method(&head, data).unwrap(), None),
            Method::PoseJoint => (
                rig::identify::pose::pose_joint_method(&head, data).unwrap(),
                None,
            ),
            Method::PoseAll => (
                rig::identify::pose::pose_all_method(&head, data).unwrap(),
                None,
            ),
            Method::Refined => {
                let (id, r) = rig::identify::refine::refined_method(&head, data).unwrap();
                (id, Some(r))
            }
            Method::Compensated => {
                let (id, r) = rig::identify::compensated::compensated_method(&head, data).unwrap();
                (id, Some(r))
            }
        };
        assert_eq!(id, direct, "{}", method.name());
        assert_eq!(report, direct_report, "{}", method.name());
        assert_eq!(Method::from_name(method.name()), Some(method));
        // The refinement from Method-I at 0.1 px converges, and says so in today's words.
        if let Some(r) = report {
            assert!(r.termination.converged(), "{}", r.termination);
            assert!(r.termination.to_string().starts_with("converged: "));
        }
    }
    // The scenario files' `Method` is the same type.
    let scenario_method: rig::experiment::scenario::Method = Method::Refined;
    assert_eq!(
        scenario_method.description(),
        "maximum likelihood from Method-I"
    );
}

/// Nearly parallel axes are compared at the robot: the arm's elbow axis tilted 1.9° towards the
/// shoulder's (the two then meet far away, so their common normal is 0 where the nominal's is
/// 425 mm) reads within 2 mm of 425 mm at the robot, the foot nearest the link they join (the
/// tilt moves that foot by about 1 mm); perpendicular axes keep their common normal.
#[test]
fn nearly_parallel_axes_are_compared_at_the_robot() {
    let arm = common::robot("arm6");
    let mut tilted = arm.clone();
    let j = tilted.joint_index("elbow").unwrap();
    let origin = tilted.joint(j).parent_from_joint;
    let axis = nalgebra::Unit::new_normalize(nalgebra::Vector3::new(
        0.0,
        1.9f64.to_radians().cos(),
        1.9f64.to_radians().sin(),
    ));
    tilted.set_joint_frame(j, origin, Some(axis));
    let w = nalgebra::Isometry3::identity();
    let ends = arm.leaf_links();
    let nominal = rig::model::cpc::CpcModel::from_robot(&arm, &w, &ends).unwrap();
    let model = rig::model::cpc::CpcModel::from_robot(&tilted, &w, &ends).unwrap();
    let pair = (model.axis_pairs().into_iter())
        .find(|p| p.joint == "elbow")
        .unwrap();
    assert!(pair.common_normal_m.unwrap() < 1e-6, "{pair:?}");
    let inv = rig::score::compare_invariants(&nominal, &model);
    let elbow = inv.iter().find(|c| c.joint == "elbow").unwrap();
    assert!(elbow.at_robot);
    assert!(
        (elbow.nominal_distance_m.unwrap() - 0.425).abs() < 1e-9,
        "{elbow:?}"
    );
    let d = elbow.identified_distance_m.unwrap();
    assert!((d - 0.425).abs() < 2e-3, "{elbow:?}");
    let lift = inv.iter().find(|c| c.joint == "shoulder_lift").unwrap();
    assert!(!lift.at_robot);
    assert!(lift.nominal_distance_m.unwrap() < 1e-9, "{lift:?}");
}

//! Identifying what the data determine: a target on the last joint's axis leaves that joint's
//! axis undetermined; the refinement identifies everything else, names what it left, and
//! reproduces the truth at the target.

use crate::common;

use rig::experiment::synth::{SynthSpec, synthesize};
use rig::identify::refine::refined_method;
use rig::model::robot::Robot;

/// The shipped arm without its tool: the leaf link, and so the target, is wrist_3's own frame,
/// whose origin lies on wrist_3's axis in the nominal robot and in every perturbed truth.
fn arm_with_the_target_on_the_last_axis() -> Robot {
    let text = std::fs::read_to_string(common::crate_path("urdf/arm6.urdf")).unwrap();
    let (from, to) = (
        text.find(r#"  <joint name="tool_mount""#),
        text.find("</robot>"),
    );
    let tool = &text[from.expect("arm6 has its tool_mount")..to.expect("arm6 ends")];
    let text = common::edited(&text, &[(tool, "")]);
    rig::model::urdf::parse(&text, "arm6_without_tool.urdf").unwrap()
}

#[test]
fn a_target_on_the_last_axis_is_refined_within_what_the_data_determine() {
    let robot = arm_with_the_target_on_the_last_axis();
    let problem = synthesize(&robot, &SynthSpec::default()).unwrap();
    // The point method needs every joint's circle, and wrist_3's is a point.
    let e = rig::identify::point_method(&robot, &problem.data).unwrap_err();
    assert!(e.sweep_cannot_help(), "{e}");
    assert!(e.to_string().starts_with("group 'wrist_3'"), "{e}");
    assert!(
        e.to_string().contains(
            "lies on the joint's axis, where no sweep helps (give it an offset across the axis"
        ),
        "{e}"
    );
    assert!(!e.to_string().contains("wider"), "{e}");
    let (id, report) = refined_method(&robot, &problem.data).unwrap();
    assert!(report.termination.converged(), "{report:?}");
    // What is left: wrist_3's axis (direction and location) with the tool point it carries.
    assert!(!report.undetermined.is_empty() && report.undetermined.len() <= 4);
    for d in &report.undetermined {
        assert!(d.parameters.contains("joint 'wrist_3' axis"), "{d:?}");
        assert!(d.relative_singular_value < 1e-6, "{d:?}");
    }
    assert!(report.chi2 < 1e-20, "noise-free: χ² {}", report.chi2);
    let printed = rig::report::identify::refinement_line(&report);
    assert!(
        printed.contains(
            "undetermined by the data, kept at the start (nominal or Method-I):\n  joint '"
        ),
        "{printed}"
    );
    assert_eq!(
        printed.matches(" (relative singular value ").count(),
        report.undetermined.len()
    );
    // Noise-free and rigid: the truth at the target, at held-out configurations, to 1e-9 mm.
    let score = problem.score(&id.model);
    println!(
        "target on wrist_3's axis: {} iterations, χ² {:.3e}, held-out max {:.3e} m; undetermined: {:?}",
        report.iterations, report.chi2, score.position.max_m, report.undetermined
    );
    assert!(
        score.position.max_m < 1e-12,
        "held-out position error {} m",
        score.position.max_m
    );
    // Every other joint's axis is the truth's.
    for j in score.joints.iter().filter(|j| j.joint != "wrist_3") {
        assert!(
            j.direction_rad < common::EXACT,
            "{}: {} rad",
            j.joint,
            j.direction_rad
        );
    }
}

#[test]
fn with_noise_the_refinement_meets_the_identifiable_models_bound() {
    // 0.1 mm of noise, 100 truths and noise draws: the RMS held-out error of the refinement
    // against the Cramér–Rao bound of the identifiable model (the directions the target on
    // wrist_3's axis leaves undetermined kept fixed).
    let robot = arm_with_the_target_on_the_last_axis();
    let (mut error2, mut bound2) = (0.0, 0.0);
    for seed in 1..=100 {
        let spec = SynthSpec {
            seed,
            noise_m: 0.1e-3,
            ..SynthSpec::default()
        };
        let problem = synthesize(&robot, &spec).unwrap();
        let (id, report) = refined_method(&robot, &problem.data).unwrap();
        assert!(!report.undetermined.is_empty(), "seed {seed}");
        error2 += problem.score(&id.model).position.rms_m.powi(2);
        let tests = problem.test_configurations();
        let bound =
            rig::identify::bound::bound_rms(&problem.truth_model, &robot, &problem.data, &tests);
        bound2 += bound.unwrap().powi(2);
    }
    let ratio = (error2 / bound2).sqrt();
    println!(
        "target on wrist_3's axis, 0.1 mm, 100 trials: RMS {:.4} mm, bound {:.4} mm, ratio {ratio:.3}",
        (error2 / 100.0).sqrt() * 1e3,
        (bound2 / 100.0).sqrt() * 1e3
    );
    assert!((ratio - 1.0).abs() < 0.10, "RMS / bound {ratio}");
}

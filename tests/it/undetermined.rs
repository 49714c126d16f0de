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
    // Which end to move, how far it is from the axis, and by how much to move it.
    assert!(
        e.to_string().starts_with(
            "group 'wrist_3': wrist_3_link lies 0.0 mm from wrist_3's axis (the fitted radius"
        ),
        "{e}"
    );
    assert!(
        e.to_string().contains(
            "), where no sweep helps: give end 'wrist_3_link' an offset of at least 20 mm across it, or use the refined method"
        ),
        "{e}"
    );
    assert!(!e.to_string().contains("sweep help") || !e.to_string().contains("wider"));
    assert!(!e.to_string().contains("wider"), "{e}");
    let (id, report) = refined_method(&robot, &problem.data).unwrap();
    assert!(report.termination.converged(), "{report:?}");
    // What is left: wrist_3's and wrist_2's axes (direction and location) with the point.
    assert!(!report.undetermined.is_empty() && report.undetermined.len() <= 4);
    for d in &report.undetermined {
        // The directions are combined to move few parameters each (determined::canonical), so
        // one may move wrist_2's axis alone (the target lies on it too, at wrist_3's home).
        assert!(
            d.parameters.contains("joint 'wrist_3' axis")
                || d.parameters.contains("joint 'wrist_2' axis"),
            "{d:?}"
        );
        for other in ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1"] {
            assert!(!d.parameters.contains(&format!("'{other}'")), "{d:?}");
        }
        assert!(d.relative_singular_value < 1e-6, "{d:?}");
        // In words, with the cause: the target (wrist_3's origin) lies on wrist_3's axis, and
        // in the nominal start on wrist_2's axis too, as wrist_3's origin does.
        for joint in ["wrist_2", "wrist_3"] {
            let cause = format!(
                "end 'wrist_3_link' lies 0.0 mm from joint '{joint}''s axis in its calibration rows, so turning the joint does not move it"
            );
            assert_eq!(
                d.description.contains(&format!("of joint '{joint}'")),
                d.cause.as_deref().is_some_and(|c| c.contains(&cause)),
                "{d:?}"
            );
        }
        assert!(d.cause.is_some(), "{d:?}");
    }
    assert!(
        report
            .undetermined
            .iter()
            .any(|d| d.words().contains("from joint 'wrist_3''s axis")),
        "{:?}",
        report.undetermined
    );
    assert!(report.chi2 < 1e-20, "noise-free: χ² {}", report.chi2);
    let printed = rig::report::identify::refinement_line(&report);
    assert!(
        printed.contains(
            "undetermined by the data, kept at the start (nominal or Method-I):\n  axis direction and location of joint '"
        ),
        "{printed}"
    );
    assert_eq!(
        printed.matches("; relative singular value ").count(),
        report.undetermined.len()
    );
    assert_eq!(
        printed.matches(" lies 0.0 mm from joint '").count(),
        report
            .undetermined
            .iter()
            .map(|d| d.words().matches(" lies ").count())
            .sum::<usize>()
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

/// The shipped arm, true to its nominal, with its tool point moved to `xyz` (metres, in
/// wrist_3's link).
fn arm_with_the_tool_at(xyz: &str) -> Robot {
    let text = std::fs::read_to_string(common::crate_path("urdf/arm6.urdf")).unwrap();
    let text = common::edited(
        &text,
        &[(
            r#"<origin xyz="0.05 0.082 0.02""#,
            &format!(r#"<origin xyz="{xyz}""#),
        )],
    );
    rig::model::urdf::parse(&text, "arm6_tool_moved.urdf").unwrap()
}

#[test]
fn a_target_on_an_intermediate_axis_is_named_with_its_cause() {
    // The tool point 50 mm out along wrist_3's link z: at wrist_3's home it lies on wrist_2's
    // axis (the truth is the nominal robot, so exactly), and wrist_2's sweep, wrist_3 at home,
    // does not move it; the other groups keep wrist_2 at home.
    let robot = arm_with_the_tool_at("0 0 0.05");
    let spec = SynthSpec {
        perturbation: rig::truth::perturb::PerturbationSpec::none(),
        ..SynthSpec::default()
    };
    let problem = synthesize(&robot, &spec).unwrap();
    let e = rig::identify::point_method(&robot, &problem.data).unwrap_err();
    assert!(e.sweep_cannot_help(), "{e}");
    assert!(e.to_string().starts_with("group 'wrist_2'"), "{e}");
    let (id, report) = refined_method(&robot, &problem.data).unwrap();
    assert!(!report.undetermined.is_empty(), "{report:?}");
    for d in &report.undetermined {
        assert!(d.description.contains("of joint 'wrist_2'"), "{d:?}");
        assert_eq!(
            d.cause.as_deref(),
            Some(
                "end 'tool0' lies 0.0 mm from joint 'wrist_2''s axis in its calibration rows, so turning the joint does not move it"
            ),
            "{d:?}"
        );
    }
    println!("{}", rig::report::identify::refinement_line(&report));
    let score = problem.score(&id.model);
    assert!(score.position.max_m < 1e-12, "{} m", score.position.max_m);
    // The shipped tool point, 50 mm off wrist_2's axis and 82 mm off wrist_3's: nothing
    // undetermined, though shoulder_lift, elbow and wrist_1 are parallel (no degeneracy of the
    // CPC model).
    let robot = arm_with_the_tool_at("0.05 0.082 0.02");
    let problem = synthesize(&robot, &spec).unwrap();
    let (_, report) = refined_method(&robot, &problem.data).unwrap();
    assert!(report.undetermined.is_empty(), "{report:?}");
}

#[test]
fn the_compensated_method_identifies_what_the_data_determine() {
    // Noise-free and rigid: the compensated method steps within the determined geometric
    // directions too, names what it left, and reproduces the truth at held-out configurations.
    let robot = arm_with_the_target_on_the_last_axis();
    let problem = synthesize(&robot, &SynthSpec::default()).unwrap();
    let (id, report) =
        rig::identify::compensated::compensated_method(&robot, &problem.data).unwrap();
    assert!(report.termination.converged(), "{report:?}");
    assert!(!report.undetermined.is_empty(), "{report:?}");
    for d in &report.undetermined {
        assert!(d.relative_singular_value < 1e-6, "{d:?}");
        assert!(
            d.cause
                .as_deref()
                .is_some_and(|c| c.starts_with("end 'wrist_3_link' lies 0.0 mm from joint '")),
            "{d:?}"
        );
    }
    let score = problem.score(&id.model);
    assert!(
        score.position.max_m < common::EXACT,
        "held-out position error {} m",
        score.position.max_m
    );
    // With 0.1 mm of noise, its RMS against its extended bound of the identifiable model.
    let (mut error2, mut bound2) = (0.0, 0.0);
    let trials = 100;
    for seed in 1..=trials {
        let spec = SynthSpec {
            seed,
            noise_m: 0.1e-3,
            ..SynthSpec::default()
        };
        let problem = synthesize(&robot, &spec).unwrap();
        let (id, report) =
            rig::identify::compensated::compensated_method(&robot, &problem.data).unwrap();
        assert!(!report.undetermined.is_empty(), "seed {seed}");
        error2 += problem.score(&id.model).position.rms_m.powi(2);
        let tests = problem.test_configurations();
        let bound = rig::identify::compensated::bound_rms(
            &problem.truth_model,
            &robot,
            &problem.data,
            &tests,
        );
        bound2 += bound.unwrap().powi(2);
    }
    let ratio = (error2 / bound2).sqrt();
    println!(
        "compensated, target on wrist_3's axis, 0.1 mm, {trials} trials: RMS {:.4} mm, extended bound {:.4} mm, ratio {ratio:.3}",
        (error2 / trials as f64).sqrt() * 1e3,
        (bound2 / trials as f64).sqrt() * 1e3
    );
    assert!((ratio - 1.0).abs() < 0.10, "RMS / bound {ratio}");
}

#[test]
fn a_reflector_on_the_flanges_axis_in_a_scenario() {
    // The issue's case: the tracker's reflector on the last joint's axis (at wrist_3's origin,
    // which every truth keeps on the axis when the joint origins keep their positions), in a
    // scenario with derived physics. The point method says which target to
    // move and by how much; the refining methods run every trial and count what they left.
    let text = std::fs::read_to_string(common::crate_path("scenarios/arm6_tracker.toml")).unwrap();
    let text = common::edited(
        &text,
        &[
            ("trials = 20", "trials = 3"),
            ("[tracker]", "[truth]\norigin_mm = 0.0\n\n[tracker]"),
            (r#"link = "tool0""#, r#"link = "wrist_3_link""#),
            ("xyz_mm = [0.0, 10.0, 0.0]\n", ""),
        ],
    );
    let set = common::scenario(&text, "scenarios/on_axis.toml");
    let (_, summary) = common::run_and_summarise(&set, 2);
    let method = |name: &str| {
        (summary.points[0].methods.iter())
            .find(|m| m.method == name)
            .unwrap()
    };
    let point = method("point");
    assert_eq!(point.trials_ok, 0);
    for (reason, _) in &point.failures {
        assert!(
            reason.starts_with("group 'wrist_3': smr lies 0.0 mm from wrist_3's axis"),
            "{reason}"
        );
        assert!(
            reason.contains(
                "where no sweep helps: give targets[0] an offset of at least 20 mm across it"
            ),
            "{reason}"
        );
    }
    for name in ["refined", "compensated"] {
        let m = method(name);
        assert_eq!(m.trials_ok, 3, "{name}: {:?}", m.failures);
        assert!(!m.undetermined.is_empty(), "{name}");
        // wrist_3's origin lies on wrist_2's axis too in the nominal robot the methods start from.
        assert!(
            (m.undetermined.iter())
                .any(|(w, _)| w.contains("end 'smr' lies 0.0 mm from joint 'wrist_3''s axis")),
            "{name}: {:?}",
            m.undetermined
        );
        for (words, trials) in &m.undetermined {
            assert!(
                words.contains("(end 'smr' lies 0.0 mm from joint 'wrist_"),
                "{name}: {words}"
            );
            assert!(*trials >= 1 && *trials <= 3, "{name}: {words}: {trials}");
        }
    }
    // The compensated method leaves out the terms that move no point (wrist_2's and wrist_3's,
    // the mount's bending about its root, where the reflector sits) and meets its extended
    // bound of the identifiable model (1.01 of it on these 3 trials).
    let compensated = method("compensated");
    let ratio = compensated.rms_over_bound.unwrap();
    assert!(ratio < 1.5, "compensated RMS / extended bound {ratio}");
    let printed = rig::report::tables(&summary);
    println!("{printed}");
    assert!(
        printed.contains("wrist_3 backlash: it moves no measured point: every point it could move lies on its joint's axis"),
        "{printed}"
    );
    assert!(
        printed.contains("undetermined by the data in "),
        "{printed}"
    );
}

#[test]
fn errors_advise_a_sweep_only_where_one_helps() {
    // A target 2 mm off wrist_3's axis, swept over a small arc with 0.25 mm of noise: a wider
    // sweep helps, and so does a larger offset, which the error says with the figures.
    let robot = arm_with_the_tool_at("0 0.082 0.002");
    let spec = SynthSpec {
        noise_m: 0.25e-3,
        range_fraction: 0.05,
        perturbation: rig::truth::perturb::PerturbationSpec::none(),
        ..SynthSpec::default()
    };
    let problem = synthesize(&robot, &spec).unwrap();
    let e = rig::identify::point_method(&robot, &problem.data).unwrap_err();
    println!("{e}");
    assert!(!e.sweep_cannot_help(), "{e}");
    assert!(
        e.to_string().starts_with("group 'wrist_3': the sweep of "),
        "{e}"
    );
    let text = e.to_string();
    let (_, lies) = text
        .split_once("sweep a wider range or take more samples; or give end 'tool0' an offset of at least 20 mm across the axis (it lies ")
        .unwrap_or_else(|| panic!("{text}"));
    // The fitted radius: 2 mm out, give or take the noise (0.44 mm RMS residual).
    let radius: f64 = lies.strip_suffix(" mm from it)").unwrap().parse().unwrap();
    assert!((radius - 2.0).abs() < 1.5, "{text}");
    // An undetermined direction whose cause is a target on an axis advises no sweep.
    let e = rig::identify::IdentifyError::RankDeficient {
        parameters: "joint 'wrist_3' axis direction".into(),
        relative_singular_value: 1e-9,
        threshold: 1e-6,
        cause: Some("end 'smr' lies 0.0 mm from joint 'wrist_3''s axis in its calibration rows, so turning the joint does not move it".into()),
    };
    assert_eq!(
        e.to_string(),
        "the data cannot determine joint 'wrist_3' axis direction: the refinement's weighted Jacobian has relative singular value 1e-9 (below 1e-6) along that direction; end 'smr' lies 0.0 mm from joint 'wrist_3''s axis in its calibration rows, so turning the joint does not move it, where no sweep helps: give that end an offset of at least 20 mm across the axis"
    );
}

#[test]
fn rig_identify_prints_and_writes_what_the_data_leave_undetermined() {
    // End to end: rig synth on the arm without its tool, then rig identify. The point method
    // names the end to move; the refined method prints the directions in words and writes them
    // to model.json.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::crate_path("urdf/arm6.urdf")).unwrap();
    let tool =
        &text[text.find(r#"  <joint name="tool_mount""#).unwrap()..text.find("</robot>").unwrap()];
    std::fs::write(
        dir.path().join("arm.urdf"),
        common::edited(&text, &[(tool, "")]),
    )
    .unwrap();
    let synth = [
        "synth", "--urdf", "arm.urdf", "--out", "arm.csv", "--seed", "7",
    ];
    let (ok, _, stderr) = common::run_rig(dir.path(), &synth);
    assert!(ok, "{stderr}");
    let identify = ["identify", "--urdf", "arm.urdf", "--data", "arm.csv"];
    let (ok, _, stderr) = common::run_rig(dir.path(), &identify);
    assert!(!ok);
    assert!(
        stderr.contains("group 'wrist_3': wrist_3_link lies 0.0 mm from wrist_3's axis")
            && stderr.contains("give end 'wrist_3_link' an offset of at least 20 mm across it"),
        "{stderr}"
    );
    let mut refined = identify.to_vec();
    refined.extend(["--method", "refined", "--out", "out"]);
    let (ok, stdout, stderr) = common::run_rig(dir.path(), &refined);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("undetermined by the data, kept at the start (nominal or Method-I):\n  axis direction and location of joint 'wrist_")
            && stdout.contains("(end 'wrist_3_link' lies 0.0 mm from joint 'wrist_3''s axis in its calibration rows"),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/model.json")).unwrap())
            .unwrap();
    let listed = json["undetermined"]
        .as_array()
        .expect("model.json lists them");
    assert_eq!(
        listed.len(),
        json["refinement"]["undetermined"].as_array().unwrap().len()
    );
    assert!(!listed.is_empty());
    for d in listed {
        assert!(
            d["description"]
                .as_str()
                .unwrap()
                .contains("of joint 'wrist_"),
            "{d}"
        );
        assert!(
            d["cause"]
                .as_str()
                .unwrap()
                .starts_with("end 'wrist_3_link' lies 0.0 mm from joint 'wrist_"),
            "{d}"
        );
    }
}

//! Plan design from the Cramér–Rao bound.

use crate::common;

use rig::experiment::design::study;

fn fig16_at_m20() -> rig::experiment::scenario::Scenario {
    let text = std::fs::read_to_string(common::crate_path("scenarios/fig16.toml")).unwrap();
    let set = common::scenario(&text, "scenarios/fig16.toml");
    let mut s = set.points.last().unwrap().clone();
    assert_eq!(s.plan.samples_per_joint, 20);
    s.methods = vec![
        rig::experiment::scenario::Method::Point.into(),
        rig::experiment::scenario::Method::Refined.into(),
    ];
    s
}

#[test]
fn predicted_error_falls_with_range_and_samples() {
    let s = fig16_at_m20();
    let fractions = [0.1, 0.2, 0.4, 0.6, 0.8];
    let d = study(&s, &fractions, &[4, 10, 20, 40], None);
    let verge = d.joints.iter().find(|t| t.joint == "verge_left").unwrap();
    let bounds: Vec<f64> = verge
        .rows
        .iter()
        .map(|r| r.prediction.bound_rms_m.unwrap())
        .collect();
    println!(
        "verge_left range 10..80 %: bound {:.4?} mm",
        bounds.iter().map(|b| b * 1e3).collect::<Vec<_>>()
    );
    for w in bounds.windows(2) {
        assert!(
            w[1] < w[0],
            "the bound must fall as the range grows: {bounds:?}"
        );
    }
    assert!(
        bounds[0] > 3.0 * bounds[4],
        "a short arc is much worse: {bounds:?}"
    );
    let by_m: Vec<f64> = d
        .samples
        .iter()
        .map(|(_, p)| p.bound_rms_m.unwrap())
        .collect();
    for w in by_m.windows(2) {
        assert!(w[1] < w[0], "{by_m:?}");
    }
    // Averaging: from M = 10 to 40 the bound halves (1/√M).
    assert!((by_m[3] / by_m[1] - 0.5).abs() < 0.05, "{by_m:?}");
    // Pan beyond about ±50° loses a plate: flagged, not offered.
    let pan = d.joints.iter().find(|t| t.joint == "pan").unwrap();
    assert!(pan.rows.iter().any(|r| !r.prediction.all_visible));
}

#[test]
fn the_bound_predicts_the_monte_carlo_and_a_target_gets_a_plan() {
    let s = fig16_at_m20();
    let d = study(&s, &[0.2, 0.4, 0.6, 0.8], &[6, 10, 20, 30], Some(0.05e-3));
    let r = d.recommendation.unwrap();
    assert!(r.reached, "0.05 mm is reachable");
    assert!(r.prediction.bound_rms_m.unwrap() <= 0.05e-3);
    // Confirm by Monte Carlo: the refined method's RMS error meets the predicted bound.
    let mut confirm = s.clone();
    confirm.plan = r.plan.clone();
    confirm.trials = 40;
    let set = rig::experiment::scenario::ScenarioSet {
        name: "confirm".into(),
        source: common::crate_path("scenarios/fig16.toml"),
        sweep: None,
        points: vec![confirm],
        expectations: Vec::new(),
    };
    let (_, summary) = common::run_and_summarise(&set, 2);
    let refined = &summary.points[0].methods[1];
    let mc = refined.truth_position_mm.unwrap().rms * 1e-3;
    let bound = r.prediction.bound_rms_m.unwrap();
    println!(
        "recommended M = {}: bound {:.4} mm, Monte Carlo (refined) {:.4} mm",
        r.samples_per_joint,
        bound * 1e3,
        mc * 1e3
    );
    assert!((mc / bound - 1.0).abs() < 0.15, "MC {mc} vs bound {bound}");
    // An unreachable target says so and gives the best plan found.
    let d = study(&s, &[0.4, 0.8], &[10, 20], Some(1e-6));
    assert!(!d.recommendation.unwrap().reached);
}

/// A visible poses plan's variants are drawn measurable anew for their own counts and ranges,
/// as the scenario's loading draws its own: more configurations than the scenario drew no longer
/// run off its list (a panic), every variant is measured whole, the bound falls as 1/√M (within
/// 10 % from M = 10 to 40), and the planned plan's bound is that of the plan the scenario runs
/// (the same draw), within 0.1 % (the run's covariances come from noisy images).
#[test]
fn a_visible_poses_plan_is_designed_on_configurations_drawn_for_each_variant() {
    let text = std::fs::read_to_string(common::crate_path("scenarios/noisy.toml"))
        .unwrap()
        .replacen(
            "test_configurations = 19",
            "test_configurations = 19\nkind = \"poses\"\nposes = 60",
            1,
        )
        .replacen("trials = 50", "trials = 1", 1)
        .replacen(
            "methods = [\"point\", \"refined\", \"compensated\"]",
            "methods = [\"refined\"]",
            1,
        );
    let set = common::scenario(&text, "scenarios/noisy_poses.toml");
    let s = &set.points[0];
    assert_eq!(s.plan.drawn.as_ref().unwrap().poses.len(), 60);
    let d = study(s, &[0.8], &[4, 10, 20, 40], None);
    let by_m: Vec<f64> = (d.samples.iter())
        .map(|(n, p)| {
            assert!(p.all_visible, "M = {n}: a view lost");
            p.bound_rms_m.unwrap()
        })
        .collect();
    for w in by_m.windows(2) {
        assert!(w[1] < w[0], "{by_m:?}");
    }
    assert!((by_m[3] / by_m[1] - 0.5).abs() < 0.05, "{by_m:?}");
    let planned = d.planned.bound_rms_m.unwrap();
    let (result, _) = common::run_and_summarise(&set, 1);
    let run = result.trials[0].bound_rms_m.unwrap();
    println!("planned {planned:e} m, the run's {run:e} m");
    assert!((run - planned).abs() <= 1e-3 * planned, "{planned} {run}");
    assert!(d.planned.all_visible);
}

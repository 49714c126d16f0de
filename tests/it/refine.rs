//! Maximum-likelihood refinement and the Cramér–Rao bound against Monte Carlo.

use crate::common;

use rig::experiment::scenario::Method;

/// The summary of scenario `text` (as if it were `scenarios/refine.toml`) run on two threads.
fn summary(text: &str) -> rig::report::Summary {
    common::run_and_summarise(&common::scenario(text, "scenarios/refine.toml"), 2).1
}

#[test]
fn refined_error_meets_the_cramer_rao_bound() {
    // ideal.toml at 0.1 px: no non-geometric error, so the refined (maximum-likelihood) estimate
    // should be efficient, and the bound should predict its Monte-Carlo RMS.
    let text = std::fs::read_to_string(common::crate_path("scenarios/ideal.toml")).unwrap();
    let text = common::edited(
        &text,
        &[
            ("trials = 3", "trials = 100"),
            ("noise_px = 0.0", "noise_px = 0.1"),
            (
                "methods = [\"point\"]",
                "methods = [\"point\", \"pose-joint\", \"pose-all\", \"refined\"]",
            ),
        ],
    );
    let s = summary(&text);
    let p = &s.points[0];
    let bound = p.bound_rms_mm.unwrap();
    let ratio = |name: &str| {
        p.methods
            .iter()
            .find(|m| m.method == name)
            .unwrap()
            .rms_over_bound
            .unwrap()
    };
    println!(
        "0.1 px, M = 20, 100 trials: bound {bound:.4} mm; RMS/bound: refined {:.3}, point {:.3}, pose-joint {:.3}, pose-all {:.3}",
        ratio("refined"),
        ratio("point"),
        ratio("pose-joint"),
        ratio("pose-all")
    );
    assert!(
        (ratio("refined") - 1.0).abs() < 0.10,
        "refined RMS/bound {}",
        ratio("refined")
    );
    // Every other estimator is bounded by it too.
    for m in ["point", "pose-joint", "pose-all"] {
        assert!(ratio(m) > 1.0, "{m}: RMS/bound {}", ratio(m));
    }
    let refined = p.methods.iter().find(|m| m.method == "refined").unwrap();
    assert_eq!(
        refined.model_mismatch_trials,
        Some(0),
        "no mismatch without non-geometric error"
    );
    let chi2 = refined.mean_chi2_per_dof.unwrap();
    assert!((chi2 - 1.0).abs() < 0.05, "χ²/dof {chi2}");
}

#[test]
fn refinement_helps_on_noisy_and_reports_the_non_geometric_error() {
    let text = std::fs::read_to_string(common::crate_path("scenarios/noisy.toml")).unwrap();
    let text = common::edited(
        &text,
        &[
            ("trials = 50", "trials = 10"),
            (
                "methods = [\"point\", \"refined\", \"compensated\"]",
                "methods = [\"point\", \"refined\"]",
            ),
        ],
    );
    let s = summary(&text);
    let m = &s.points[0].methods;
    let (point, refined) = (&m[0], &m[1]);
    let (a, b) = (
        point.truth_position_mm.unwrap().mean,
        refined.truth_position_mm.unwrap().mean,
    );
    println!(
        "noisy: point {a:.4} mm, refined {b:.4} mm; χ²/dof {:.2}, mismatch in {:?} of 10 trials",
        refined.mean_chi2_per_dof.unwrap(),
        refined.model_mismatch_trials
    );
    assert!(b <= a, "refined {b} mm is worse than Method-I's {a} mm");
    assert_eq!(
        refined.model_mismatch_trials,
        Some(10),
        "the non-geometric error must show"
    );
}

#[test]
fn the_refined_method_is_available_by_name() {
    assert_eq!(Method::from_name("refined"), Some(Method::Refined));
}

//! What a scenario's accuracy test (`[accuracy]`) reports: the printed section of every model
//! (the nominal, before calibration, and each method's; aggregated in
//! [`crate::report::summary::accuracy`], as `summary.json` holds them), `accuracy.csv` (every
//! arrival of every trial) and `accuracy.svg` (each model's AP per pose).

use std::fmt::Write as _;

use super::ReportError;
use super::plots::plot_categories_log;
use super::summary::PointSummary;
use super::summary::accuracy::AccuracySummary;
use crate::experiment::runner::RunResult;
use crate::experiment::scenario::ScenarioSet;
use crate::score::accuracy::AccuracyScore;

/// The report's file of every arrival.
pub const ACCURACY_CSV: &str = "accuracy.csv";
/// The report's plot of each model's AP per pose.
pub const ACCURACY_SVG: &str = "accuracy.svg";

/// Every model's figures at sweep point `point`: the nominal's, then each method's that ran the
/// test (none without a test).
fn models(point: &PointSummary) -> impl Iterator<Item = (&str, &AccuracySummary)> {
    let nominal = (point.accuracy.iter()).map(|a| ("nominal", &a.nominal));
    let methods =
        (point.methods.iter()).filter_map(|m| m.accuracy.as_ref().map(|a| (m.method.as_str(), a)));
    nominal.chain(methods)
}

/// The printed section of a sweep point's accuracy tests (empty without a test).
pub fn table(point: &PointSummary) -> String {
    let Some(accuracy) = &point.accuracy else {
        return String::new();
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\nISO 9283 accuracy test (mm; mean over trials; AP and RP of the worst pose): {}; the commands from each model's inverse, the true robot moved by the physics, its positions measured with the instrument's noise",
        accuracy.test
    );
    let _ = writeln!(
        out,
        "    {:<12} {:>7} {:>9} {:>9} {:>9} {:>9} {:>9} {:>6}   AP per pose",
        "model", "ok", "AP", "RP", "AD", "RD", "RP deg", "lost"
    );
    let cell = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    for (name, a) in models(point) {
        let per_pose: Vec<String> = a.poses.iter().map(|p| cell(p.ap_mm)).collect();
        let tried = a.trials_ok + a.failures.iter().map(|f| f.1).sum::<usize>();
        let _ = writeln!(
            out,
            "    {:<12} {:>7} {:>9} {:>9} {:>9} {:>9} {:>9} {:>6}   {}",
            name,
            format!("{}/{tried}", a.trials_ok),
            cell(a.ap_mm),
            cell(a.rp_mm),
            cell(a.ad_mm),
            cell(a.rd_mm),
            cell(a.rp_deg),
            a.views_lost,
            per_pose.join(" ")
        );
        for (why, n) in &a.failures {
            let _ = writeln!(out, "        {n} trials: {why}");
        }
    }
    out
}

/// `accuracy.csv`: one row per trial, model, cycle and pose measured, commanded and measured
/// positions in the robot's base frame, mm, and the measured orientation there (a quaternion,
/// empty where the instrument measures none).
pub fn csv(set: &ScenarioSet, run: &RunResult) -> Result<Vec<u8>, ReportError> {
    let mut out = String::from(
        "point,trial,model,cycle,pose,commanded_x_mm,commanded_y_mm,commanded_z_mm,measured_x_mm,measured_y_mm,measured_z_mm,measured_qw,measured_qx,measured_qy,measured_qz\n",
    );
    for t in &run.trials {
        let s = &set.points[t.point];
        let Some(test) = &s.accuracy else { continue };
        let mut rows = |model: &str, score: &Result<AccuracyScore, String>| {
            let Ok(score) = score else { return };
            for a in &score.attained {
                let pose = &test.poses[a.pose];
                let c = pose.commanded_in_base.coords * 1e3;
                let m = (s.world_from_root.inverse() * a.measured_in_world).coords * 1e3;
                // The orientation in the base frame too, where it was measured.
                let q = (a.orientation_in_world)
                    .map(|q| s.world_from_root.rotation.inverse() * q)
                    .map_or(",,,".to_string(), |q| {
                        let q = q.quaternion();
                        format!("{},{},{},{}", q.w, q.i, q.j, q.k)
                    });
                let _ = writeln!(
                    out,
                    "{},{},{model},{},{},{},{},{},{},{},{},{q}",
                    t.point, t.trial, a.cycle, pose.name, c.x, c.y, c.z, m.x, m.y, m.z
                );
            }
        };
        if let Some(r) = &t.accuracy_nominal {
            rows("nominal", r);
        }
        for m in &t.methods {
            if let Some(r) = m.result.as_ref().ok().and_then(|s| s.accuracy.as_ref()) {
                rows(m.method.name(), r);
            }
        }
    }
    Ok(out.into_bytes())
}

/// `accuracy.svg`: each model's mean AP at each pose, of scenario `scenario`'s sweep point
/// `point` (empty without a test).
pub fn plot(scenario: &str, point: &PointSummary) -> Result<String, ReportError> {
    let Some(accuracy) = &point.accuracy else {
        return Ok(String::new());
    };
    let series: Vec<(String, Vec<(f64, f64)>)> = models(point)
        .map(|(name, a)| {
            let points = (a.poses.iter().enumerate())
                .filter_map(|(k, p)| Some(((k + 1) as f64, p.ap_mm?)))
                .collect();
            (name.to_string(), points)
        })
        .collect();
    let names: Vec<String> = (accuracy.nominal.poses.iter())
        .map(|p| p.pose.clone())
        .collect();
    plot_categories_log(
        &format!("{scenario}: ISO 9283 pose accuracy AP, per pose and model"),
        "pose",
        "AP (mm, log scale)",
        &names,
        &series,
    )
}

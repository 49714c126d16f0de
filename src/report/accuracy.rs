//! What a scenario's accuracy test (`[accuracy]`) reports: per model (the nominal, before
//! calibration, and each method's) ISO 9283's figures over the trials ([`AccuracySummary`], in
//! `summary.json` and the printed section), `accuracy.csv` (every arrival of every trial) and
//! `accuracy.svg` (each model's AP per pose).
//!
//! Per pose, AP and RP are means over the trials that ran the test; a model's overall AP and
//! RP are its worst pose's; AD and RD (between the test's two distance poses) are means.

use std::fmt::Write as _;

use serde::Serialize;

use super::ReportError;
use super::plots::plot_categories_log;
use super::summary::PointSummary;
use crate::experiment::runner::{RunResult, TrialOutcome};
use crate::experiment::scenario::{AccuracyTest, Scenario, ScenarioSet};
use crate::score::accuracy::AccuracyScore;

/// The report's file of every arrival.
pub const ACCURACY_CSV: &str = "accuracy.csv";
/// The report's plot of each model's AP per pose.
pub const ACCURACY_SVG: &str = "accuracy.svg";

/// One model's accuracy test over a sweep point's trials, mm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccuracySummary {
    /// Trials whose test ran.
    pub trials_ok: usize,
    /// Why the others' did not, with their counts.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub failures: Vec<(String, usize)>,
    /// The worst pose's mean AP.
    pub ap_mm: Option<f64>,
    /// The worst pose's mean RP.
    pub rp_mm: Option<f64>,
    /// Mean distance accuracy between the test's two distance poses.
    pub ad_mm: Option<f64>,
    /// Mean distance repeatability.
    pub rd_mm: Option<f64>,
    /// Arrivals at which the instrument lost the target, over the trials.
    pub views_lost: usize,
    pub poses: Vec<PoseSummary>,
}

/// One pose's figures over the trials, mm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseSummary {
    pub pose: String,
    pub ap_mm: Option<f64>,
    pub rp_mm: Option<f64>,
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

impl AccuracySummary {
    /// The summary of `results` (one per trial that has the test) of `test`.
    pub fn of<'a>(
        test: &AccuracyTest,
        results: impl Iterator<Item = &'a Result<AccuracyScore, String>>,
    ) -> AccuracySummary {
        let n = test.poses.len();
        let (mut ap, mut rp) = (vec![Vec::new(); n], vec![Vec::new(); n]);
        let (mut ad, mut rd) = (Vec::new(), Vec::new());
        let mut failures: Vec<(String, usize)> = Vec::new();
        let (mut ok, mut views_lost) = (0, 0);
        for r in results {
            let score = match r {
                Ok(score) => score,
                Err(why) => {
                    match failures.iter_mut().find(|(w, _)| w == why) {
                        Some((_, c)) => *c += 1,
                        None => failures.push((why.clone(), 1)),
                    }
                    continue;
                }
            };
            ok += 1;
            views_lost += score.views_lost;
            for (k, p) in score.poses.iter().enumerate().take(n) {
                if let Some(p) = p {
                    ap[k].push(p.ap_m * 1e3);
                    rp[k].push(p.rp_m * 1e3);
                }
            }
            if let Some(d) = &score.distance {
                ad.push(d.ad_m * 1e3);
                rd.push(d.rd_m * 1e3);
            }
        }
        let poses: Vec<PoseSummary> = (test.poses.iter().enumerate())
            .map(|(k, p)| PoseSummary {
                pose: p.name.clone(),
                ap_mm: mean(&ap[k]),
                rp_mm: mean(&rp[k]),
            })
            .collect();
        let worst =
            |f: fn(&PoseSummary) -> Option<f64>| poses.iter().filter_map(f).reduce(f64::max);
        AccuracySummary {
            trials_ok: ok,
            failures,
            ap_mm: worst(|p| p.ap_mm),
            rp_mm: worst(|p| p.rp_mm),
            ad_mm: mean(&ad),
            rd_mm: mean(&rd),
            views_lost,
            poses,
        }
    }
}

/// A sweep point's accuracy test: what it is, and the nominal model's figures (before
/// calibration).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointAccuracy {
    /// The test in words (its poses, target, cycles and distance poses).
    pub test: String,
    pub nominal: AccuracySummary,
}

/// The test of `s` over its sweep point's `trials`, with the nominal model's figures (when the
/// scenario has a test).
pub fn point_accuracy(s: &Scenario, trials: &[&TrialOutcome]) -> Option<PointAccuracy> {
    let test = s.accuracy.as_ref()?;
    let results = trials.iter().filter_map(|t| t.accuracy_nominal.as_ref());
    Some(PointAccuracy {
        test: described(s, test),
        nominal: AccuracySummary::of(test, results),
    })
}

/// Method `mi`'s summary over `trials` (when the scenario has a test).
pub fn method_summary(
    s: &Scenario,
    trials: &[&TrialOutcome],
    mi: usize,
) -> Option<AccuracySummary> {
    let test = s.accuracy.as_ref()?;
    let results = (trials.iter())
        .filter_map(|t| t.methods[mi].result.as_ref().ok())
        .filter_map(|score| score.accuracy.as_ref());
    Some(AccuracySummary::of(test, results))
}

/// What the test is, in one line.
fn described(s: &Scenario, test: &AccuracyTest) -> String {
    let target = &s.robot.link(s.ends[test.end]).name;
    let poses = match test.cube_edge_m {
        Some(edge) => {
            let c = test.poses[0].commanded_in_base.coords * 1e3;
            format!(
                "P1–P5 of a {} mm cube about ({:.1}, {:.1}, {:.1}) mm in the base frame",
                crate::check::show(edge * 1e3),
                c.x,
                c.y,
                c.z
            )
        }
        None => format!("{} points", test.poses.len()),
    };
    let between = test.distance_between.map(|k| test.poses[k].name.as_str());
    format!(
        "{poses}, target '{target}', {} cycles; distance between {} and {}",
        test.cycles, between[0], between[1]
    )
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
        "    {:<12} {:>7} {:>9} {:>9} {:>9} {:>9} {:>6}   AP per pose",
        "model", "ok", "AP", "RP", "AD", "RD", "lost"
    );
    let cell = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
    let rows = std::iter::once(("nominal", &accuracy.nominal)).chain(
        (point.methods.iter()).filter_map(|m| m.accuracy.as_ref().map(|a| (m.method.as_str(), a))),
    );
    for (name, a) in rows {
        let per_pose: Vec<String> = a.poses.iter().map(|p| cell(p.ap_mm)).collect();
        let tried = a.trials_ok + a.failures.iter().map(|f| f.1).sum::<usize>();
        let _ = writeln!(
            out,
            "    {:<12} {:>7} {:>9} {:>9} {:>9} {:>9} {:>6}   {}",
            name,
            format!("{}/{tried}", a.trials_ok),
            cell(a.ap_mm),
            cell(a.rp_mm),
            cell(a.ad_mm),
            cell(a.rd_mm),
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
/// positions in the robot's base frame, mm.
pub fn csv(set: &ScenarioSet, run: &RunResult) -> Result<Vec<u8>, ReportError> {
    let mut out = String::from(
        "point,trial,model,cycle,pose,commanded_x_mm,commanded_y_mm,commanded_z_mm,measured_x_mm,measured_y_mm,measured_z_mm\n",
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
                let _ = writeln!(
                    out,
                    "{},{},{model},{},{},{},{},{},{},{},{}",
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
    let rows = std::iter::once(("nominal", &accuracy.nominal)).chain(
        (point.methods.iter()).filter_map(|m| m.accuracy.as_ref().map(|a| (m.method.as_str(), a))),
    );
    let series: Vec<(String, Vec<(f64, f64)>)> = rows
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

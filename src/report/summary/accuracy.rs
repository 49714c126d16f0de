//! A scenario's accuracy test aggregated over a sweep point's trials (`[accuracy]`, see
//! [`crate::report::accuracy`]): per model ISO 9283's figures ([`AccuracySummary`]; the
//! nominal model's, before calibration, in [`PointAccuracy`]), as `summary.json` holds them.
//!
//! Per pose, AP and RP are means over the trials that ran the test; a model's overall AP and
//! RP are its worst pose's; AD and RD (between the test's two distance poses) are means.

use serde::Serialize;

use crate::experiment::runner::TrialOutcome;
use crate::experiment::scenario::{AccuracyTest, Scenario};
use crate::score::accuracy::AccuracyScore;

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
    /// The worst pose's mean orientation repeatability, where the instrument measures
    /// orientation (the camera's plates).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rp_deg: Option<f64>,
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
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rp_deg: Option<f64>,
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
        let mut rp_deg = vec![Vec::new(); n];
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
                    rp_deg[k].extend(p.rp_rad.map(f64::to_degrees));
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
                rp_deg: mean(&rp_deg[k]),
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
            rp_deg: worst(|p| p.rp_deg),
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

//! What `rig design --select` prints and writes, from a [`Selection`]: the choice and what it
//! predicts against random choices of the same number, the bound against the number of
//! configurations, and the selection directory: `plan.csv` (the robot program, waypoints
//! included: [`super::design::program_csv`]), `plan.toml` (the `[plan]` table of a list plan
//! of it), `bound_vs_n.csv` and `bound_vs_n.svg` (the bound against the number, selected and
//! random), `selection.json` (every figure).

use std::fmt::Write as _;

use serde::Serialize;

use super::output::ReportDir;
use super::plots::plot_series_log_y;
use super::{ReportError, format_err};
use crate::experiment::plan::Approach;
use crate::experiment::scenario::Scenario;
use crate::experiment::select::{
    Criterion, CurvePoint, Predicted, RandomChoices, Recommended, Selection,
};
use crate::model::robot::Motion;

/// The figures of `selection.json`.
#[derive(Debug, Serialize)]
struct Figures<'a> {
    scenario: &'a str,
    criterion: Criterion,
    #[serde(skip_serializing_if = "<[String]>::is_empty")]
    terms: &'a [String],
    n: usize,
    candidates: usize,
    candidates_considered: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    candidates_left_out: Option<&'a str>,
    directions: usize,
    predicted: Predicted,
    random: RandomChoices,
    curve: &'a [CurvePoint],
    #[serde(skip_serializing_if = "Option::is_none")]
    recommendation: Option<Recommended>,
    path_s: f64,
    sweeps: usize,
    exchanges: usize,
}

fn mm(m: f64) -> String {
    if m.is_finite() {
        format!("{:.4} mm", m * 1e3)
    } else {
        "none".into()
    }
}

/// The printed selection.
pub fn text(s: &Scenario, sel: &Selection) -> String {
    let n = sel.chosen.len();
    let c = &sel.candidates;
    let mut out = format!(
        "{}: {n} of {} candidates selected by the {} criterion ({} directions of the model; {} exchange sweeps, {} exchanges, {:.3} s)\n",
        s.name,
        c.configurations.len(),
        criterion_words(sel.criterion),
        sel.directions,
        sel.sweeps,
        sel.exchanges,
        sel.choice_s
    );
    if !sel.terms.is_empty() {
        let _ = writeln!(
            out,
            "  for the compensated method, weighing its terms: {}",
            sel.terms.join(", ")
        );
    }
    if c.considered > c.configurations.len() {
        let _ = writeln!(
            out,
            "  candidates: {} of {} considered are measurable{}",
            c.configurations.len(),
            c.considered,
            c.left_out
                .as_ref()
                .map_or(String::new(), |w| format!(" (the commonest cause: {w})"))
        );
    }
    let p = &sel.predicted;
    let _ = writeln!(
        out,
        "  predicted RMS held-out error: {} over the evaluation configurations, {} over as many drawn apart, {} over the scenario's tests",
        mm(p.evaluation_m),
        mm(p.check_m),
        mm(p.tests_m)
    );
    let r = &sel.random;
    let _ = writeln!(
        out,
        "  {n} random candidates: median {} ({}–{} over {} draws)",
        mm(r.median_m),
        mm(r.least_m),
        mm(r.largest_m),
        r.draws
    );
    let _ = writeln!(
        out,
        "  the program visits them in {:.1} s at the joints' velocity limits",
        sel.path_s
    );
    out += "\n  configurations   selected    random (median)\n";
    for k in &sel.curve {
        let _ = writeln!(
            out,
            "  {:>14}   {:>10}  {:>10}",
            k.n,
            mm(k.selected_m),
            mm(k.random.median_m)
        );
    }
    if let Some(rec) = &sel.recommendation {
        let _ = writeln!(
            out,
            "\n{} {} selected configurations for {} (predicted {})",
            if rec.reached {
                "recommended:"
            } else {
                "target not reached; all"
            },
            rec.n,
            mm(rec.target_m),
            mm(rec.check_m)
        );
    }
    out
}

fn criterion_words(c: Criterion) -> &'static str {
    match c {
        Criterion::Heldout => "held-out error",
        Criterion::D => "D-optimal",
        Criterion::A => "A-optimal",
    }
}

/// Writes the selection directory and swaps it in; the names of the files written.
pub fn write(
    report: ReportDir,
    s: &Scenario,
    sel: &Selection,
) -> Result<Vec<&'static str>, ReportError> {
    let mut plan_s = s.clone();
    plan_s.plan = sel.plan.clone();
    let cmds = crate::experiment::runner::commands(&plan_s);
    report.write("plan.csv", &super::design::program_csv(s, &cmds)?)?;
    report.write("plan.toml", plan_toml(s, sel)?.as_bytes())?;
    report.write("bound_vs_n.csv", curve_csv(&sel.curve)?.as_bytes())?;
    report.write("bound_vs_n.svg", curve_plot(s, sel)?.as_bytes())?;
    let figures = Figures {
        scenario: &s.name,
        criterion: sel.criterion,
        terms: &sel.terms,
        n: sel.chosen.len(),
        candidates: sel.candidates.configurations.len(),
        candidates_considered: sel.candidates.considered,
        candidates_left_out: sel.candidates.left_out.as_deref(),
        directions: sel.directions,
        predicted: sel.predicted,
        random: sel.random,
        curve: &sel.curve,
        recommendation: sel.recommendation,
        path_s: sel.path_s,
        sweeps: sel.sweeps,
        exchanges: sel.exchanges,
    };
    let json =
        serde_json::to_string_pretty(&figures).map_err(|e| format_err("selection.json")(&e))?;
    report.write("selection.json", (json + "\n").as_bytes())?;
    report.commit()?;
    Ok(vec![
        "plan.csv, plan.toml",
        "bound_vs_n.csv, bound_vs_n.svg",
        "selection.json",
    ])
}

/// The `[plan]` table of a list plan of `plan.csv`, with every joint's approach that is not
/// direct and every held joint's hold.
fn plan_toml(s: &Scenario, sel: &Selection) -> Result<String, ReportError> {
    let plan = &sel.plan;
    let mut joints = toml::Table::new();
    for m in 0..s.robot.dof() {
        let motion = s.robot.movable_motion(m);
        let (unit, scale) = match motion {
            Motion::Rotary => ("deg", 1f64.to_degrees()),
            Motion::Linear => ("mm", 1e3),
        };
        let mut joint = toml::Table::new();
        if plan.is_held(m) {
            joint.insert(format!("hold_{unit}"), (plan.home[m] * scale).into());
        } else if let Some(&a) = plan.approach.get(m)
            && a != Approach::Direct
        {
            joint.insert("approach".into(), a.name().into());
            joint.insert(
                format!("pre_travel_{unit}"),
                (a.pre_travel() * scale).into(),
            );
        }
        if !joint.is_empty() {
            joints.insert(s.robot.movable(m).name.clone(), joint.into());
        }
    }
    let mut table = toml::Table::new();
    table.insert("kind".into(), "list".into());
    table.insert("file".into(), "plan.csv".into());
    if !joints.is_empty() {
        table.insert("joints".into(), joints.into());
    }
    let mut root = toml::Table::new();
    root.insert("plan".into(), table.into());
    let text = toml::to_string(&root).map_err(|e| format_err("plan.toml")(&e))?;
    Ok(format!(
        "# rig design --select {} --criterion {}: {} of {} candidates, then the scenario's {} test configurations;\n# predicted RMS held-out error {} (over configurations drawn apart). plan.csv beside the scenario.\n{text}",
        sel.chosen.len(),
        sel.criterion.name(),
        sel.chosen.len(),
        sel.candidates.configurations.len(),
        plan.test_configurations,
        mm(sel.predicted.check_m)
    ))
}

/// The bound against the number of configurations, mm.
fn curve_csv(curve: &[CurvePoint]) -> Result<String, ReportError> {
    let e = format_err("bound_vs_n.csv");
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "configurations",
        "selected_mm",
        "random_median_mm",
        "random_least_mm",
        "random_largest_mm",
        "random_draws",
    ])
    .map_err(|x| e(&x))?;
    for k in curve {
        let r = &k.random;
        let row = [k.selected_m, r.median_m, r.least_m, r.largest_m].map(|v| (v * 1e3).to_string());
        let mut row = vec![k.n.to_string()]
            .into_iter()
            .chain(row)
            .collect::<Vec<_>>();
        row.push(r.draws.to_string());
        w.write_record(&row).map_err(|x| e(&x))?;
    }
    let bytes = w.into_inner().map_err(|x| e(&x))?;
    String::from_utf8(bytes).map_err(|x| e(&x))
}

/// The plot of the bound against the number, selected and random.
fn curve_plot(s: &Scenario, sel: &Selection) -> Result<String, ReportError> {
    let finite = |f: fn(&CurvePoint) -> f64| -> Vec<(f64, f64)> {
        (sel.curve.iter())
            .filter(|k| f(k).is_finite())
            .map(|k| (k.n as f64, f(k) * 1e3))
            .collect()
    };
    let series = vec![
        (
            format!("selected ({})", criterion_words(sel.criterion)),
            finite(|k| k.selected_m),
        ),
        ("random (median)".to_string(), finite(|k| k.random.median_m)),
        (
            "random (largest)".to_string(),
            finite(|k| k.random.largest_m),
        ),
    ];
    plot_series_log_y(
        &format!(
            "{}: predicted RMS held-out error against configurations",
            s.name
        ),
        "calibration configurations",
        "Cramér–Rao bound (mm)",
        &series,
    )
}

//! Expectations of a scenario file (`[[expect]]`, [`Expectation`]) checked against the summary
//! of its run (the figures an expectation may name are listed in [`crate::experiment::expect`],
//! and a unit test here holds them to the summary's own fields): the check ([`check`]) into typed results
//! ([`ExpectationResult`]), the section `rig scenario` prints ([`section`]) and the JUnit XML
//! file of `--junit` ([`junit`]).
//!
//! A figure is found by its dotted path in the summary's own serialisation (`summary.json`), so
//! a metric means exactly the number that file holds under that name. A figure the summary
//! lacks (the method failed every trial at that point, or the figure does not apply) fails its
//! expectation, with the reason.

use quick_xml::Writer;
use quick_xml::events::{BytesEnd, BytesStart, BytesText, Event};

use super::{MethodSummary, PointSummary, ReportError, Summary, format_err};
use crate::check::show;
use crate::experiment::expect::{Expectation, nongeometric_metric};
#[cfg(test)]
use crate::experiment::expect::{METHOD_METRICS, POINT_METRICS, check_metric};
#[cfg(test)]
use crate::identify::Method;

/// The exit code of `rig scenario` when the run completed and its report was written, but an
/// expectation failed.
pub const EXIT_EXPECTATION_FAILED: u8 = 3;

/// The exit code of `rig scenario` when the run completed and its report was written, every
/// expectation held, but some method succeeded in no trial (it is in the report as failed, with
/// its reasons).
pub const EXIT_METHOD_FAILED: u8 = 4;

/// The figure at the dotted `path` of `value` (a summary serialised), if it is a number there.
fn lookup(value: &serde_json::Value, path: &str) -> Option<f64> {
    path.split('.')
        .try_fold(value, |v, part| v.get(part))
        .and_then(serde_json::Value::as_f64)
}

/// The figure `metric` of a method's summary: by its dotted path, or, for
/// `nongeometric.NAME.QUANTITY.FIELD`, the field of that quantity.
pub fn method_figure(m: &MethodSummary, metric: &str) -> Option<f64> {
    if let Some((name, quantity, field)) = nongeometric_metric(metric) {
        let q = m
            .nongeometric
            .iter()
            .find(|q| q.name == name && q.quantity == quantity)?;
        return match field {
            "mean_relative_error" => q.mean_relative_error,
            "identified_trials" => Some(q.identified_trials as f64),
            "not_identifiable_trials" => Some(q.not_identifiable_trials as f64),
            _ => None,
        };
    }
    serde_json::to_value(m)
        .ok()
        .and_then(|v| lookup(&v, metric))
}

/// The figure `metric` of a sweep point's summary.
pub fn point_figure(p: &PointSummary, metric: &str) -> Option<f64> {
    serde_json::to_value(p)
        .ok()
        .and_then(|v| lookup(&v, metric))
}

/// One expectation checked at one sweep point.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpectationResult {
    /// The expectation's index in the file (`expect[i]`).
    pub index: usize,
    pub expectation: Expectation,
    /// The sweep point's index, and the swept key's value there (with a sweep).
    pub point: usize,
    pub value: Option<f64>,
    /// The measured figure, or why the summary has none.
    pub measured: Result<f64, String>,
    pub passed: bool,
}

/// Checks every expectation at every sweep point it applies to (its `at`, or all), in file
/// order, then point order.
pub fn check(expectations: &[Expectation], summary: &Summary) -> Vec<ExpectationResult> {
    let mut out = Vec::new();
    for (index, e) in expectations.iter().enumerate() {
        for (p, point) in summary.points.iter().enumerate() {
            if e.at.is_some() && point.value != e.at {
                continue;
            }
            let measured = measure(e, point);
            let passed = measured
                .as_ref()
                .is_ok_and(|&v| e.min.is_none_or(|lo| v >= lo) && e.max.is_none_or(|hi| v <= hi));
            out.push(ExpectationResult {
                index,
                expectation: e.clone(),
                point: p,
                value: point.value,
                measured,
                passed,
            });
        }
    }
    out
}

/// The figure an expectation names at one point, or why there is none.
fn measure(e: &Expectation, point: &PointSummary) -> Result<f64, String> {
    let Some(method) = &e.method else {
        return point_figure(point, &e.metric)
            .ok_or_else(|| format!("this point has no {}", e.metric));
    };
    let Some(m) = point.methods.iter().find(|m| m.method == method.name()) else {
        return Err(format!("method '{}' was not run", method.name()));
    };
    if m.trials_ok == 0 && e.metric != "trials_ok" {
        let why = m.failures.first().map_or("", |(r, _)| r.as_str());
        return Err(format!(
            "method '{}' failed every trial at this point, so it has no {} ({why})",
            m.method, e.metric
        ));
    }
    let figure = method_figure(m, &e.metric);
    figure.ok_or_else(|| format!("method '{}' has no {} here", m.method, e.metric))
}

impl ExpectationResult {
    /// What is expected, e.g. `point truth_position_mm.mean <= 0.25 at plan.samples_per_joint =
    /// 5`; `sweep_key` names the swept key.
    pub fn name(&self, sweep_key: Option<&str>) -> String {
        let e = &self.expectation;
        let whose = e
            .method
            .as_ref()
            .map_or(String::new(), |m| format!("{} ", m.name()));
        let bounds = match (e.min, e.max) {
            (Some(lo), Some(hi)) => format!("in [{}, {}]", show(lo), show(hi)),
            (Some(lo), None) => format!(">= {}", show(lo)),
            (None, Some(hi)) => format!("<= {}", show(hi)),
            (None, None) => "(no bound)".into(),
        };
        let at = match (sweep_key, self.value) {
            (Some(k), Some(v)) => format!(" at {k} = {}", show(v)),
            _ => String::new(),
        };
        format!("{whose}{} {bounds}{at}", e.metric)
    }

    /// The measured value, or why there is none.
    pub fn measured_text(&self) -> String {
        match &self.measured {
            Ok(v) => show(*v),
            Err(why) => format!("none: {why}"),
        }
    }
}

/// The printed section: `expectations: N passed, M failed`, then one line per result.
pub fn section(results: &[ExpectationResult], sweep_key: Option<&str>) -> String {
    let failed = results.iter().filter(|r| !r.passed).count();
    let mut text = format!(
        "\nexpectations: {} passed, {failed} failed\n",
        results.len() - failed
    );
    for r in results {
        let verdict = if r.passed { "passed" } else { "FAILED" };
        text.push_str(&format!(
            "  {verdict}  expect[{}]: {} (measured {})\n",
            r.index,
            r.name(sweep_key),
            r.measured_text()
        ));
    }
    text
}

/// The JUnit XML of the results: one `<testsuite>` named after the scenario, one `<testcase>`
/// per result, a `<failure>` in each failed one.
pub fn junit(
    scenario: &str,
    results: &[ExpectationResult],
    sweep_key: Option<&str>,
) -> Result<Vec<u8>, ReportError> {
    let err = format_err("the JUnit file");
    let failed = results.iter().filter(|r| !r.passed).count();
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    w.write_event(Event::Decl(quick_xml::events::BytesDecl::new(
        "1.0",
        Some("UTF-8"),
        None,
    )))
    .map_err(|e| err(&e))?;
    // The mark by which a later run knows the file is the rig's to replace.
    let mark = crate::report::output::JUNIT_MARK;
    let mark = mark
        .strip_prefix("<!--")
        .and_then(|m| m.strip_suffix("-->"))
        .unwrap_or(mark);
    w.write_event(Event::Comment(BytesText::from_escaped(mark)))
        .map_err(|e| err(&e))?;
    let (tests, failures) = (results.len().to_string(), failed.to_string());
    let suite = BytesStart::new("testsuite").with_attributes([
        ("name", scenario),
        ("tests", tests.as_str()),
        ("failures", failures.as_str()),
        ("errors", "0"),
    ]);
    w.write_event(Event::Start(suite)).map_err(|e| err(&e))?;
    for r in results {
        let name = format!("expect[{}]: {}", r.index, r.name(sweep_key));
        let case = BytesStart::new("testcase")
            .with_attributes([("name", name.as_str()), ("classname", scenario)]);
        if r.passed {
            w.write_event(Event::Empty(case)).map_err(|e| err(&e))?;
            continue;
        }
        w.write_event(Event::Start(case)).map_err(|e| err(&e))?;
        let message = format!("measured {}", r.measured_text());
        let failure = BytesStart::new("failure").with_attributes([("message", message.as_str())]);
        w.write_event(Event::Start(failure)).map_err(|e| err(&e))?;
        w.write_event(Event::Text(BytesText::new(&format!("{name}: {message}"))))
            .map_err(|e| err(&e))?;
        w.write_event(Event::End(BytesEnd::new("failure")))
            .map_err(|e| err(&e))?;
        w.write_event(Event::End(BytesEnd::new("testcase")))
            .map_err(|e| err(&e))?;
    }
    w.write_event(Event::End(BytesEnd::new("testsuite")))
        .map_err(|e| err(&e))?;
    let mut bytes = w.into_inner();
    bytes.push(b'\n');
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Figure;

    /// A method summary with every optional figure present.
    fn full_method() -> MethodSummary {
        let f = Figure {
            mean: 1.0,
            rms: 2.0,
            max: 3.0,
        };
        MethodSummary {
            method: "refined".into(),
            trials_ok: 1,
            failures: vec![],
            truth_position_mm: Some(f),
            test_position_mm: Some(f),
            last_axis_deg: Some(0.5),
            last_axes: vec![],
            joints: vec![],
            rms_over_bound: Some(1.1),
            model_mismatch_trials: Some(0),
            mean_chi2_per_dof: Some(1.0),
            undetermined: vec![],
            nongeometric: vec![],
            accuracy: Some(full_accuracy()),
        }
    }

    fn full_accuracy() -> crate::report::summary::accuracy::AccuracySummary {
        crate::report::summary::accuracy::AccuracySummary {
            trials_ok: 1,
            failures: vec![],
            ap_mm: Some(0.1),
            rp_mm: Some(0.01),
            ad_mm: Some(0.05),
            rd_mm: Some(0.02),
            rp_deg: Some(0.003),
            views_lost: 0,
            poses: vec![],
        }
    }

    /// The numeric leaves of a JSON value, as dotted paths (arrays are not figures).
    fn numeric_leaves(v: &serde_json::Value, prefix: &str, out: &mut Vec<String>) {
        match v {
            serde_json::Value::Number(_) => out.push(prefix.to_string()),
            serde_json::Value::Object(map) => {
                for (k, v) in map {
                    let p = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    numeric_leaves(v, &p, out);
                }
            }
            _ => {}
        }
    }

    #[test]
    fn the_metric_tables_are_the_summarys_numeric_figures() {
        let mut leaves = Vec::new();
        numeric_leaves(
            &serde_json::to_value(full_method()).unwrap(),
            "",
            &mut leaves,
        );
        let mut listed: Vec<String> = METHOD_METRICS.iter().map(|s| s.to_string()).collect();
        leaves.sort();
        listed.sort();
        assert_eq!(leaves, listed);
        let point = PointSummary {
            held: Vec::new(),
            visible_plan: None,
            value: None, // the sweep value is where, not what: not a metric
            trials: 1,
            views_measured: 2,
            views_commanded: 3,
            lost_views: Vec::new(),
            bound_rms_mm: Some(0.1),
            bound_compensated_rms_mm: Some(0.2),
            accuracy: Some(crate::report::summary::accuracy::PointAccuracy {
                test: "a test".into(),
                nominal: full_accuracy(),
            }),
            methods: vec![full_method()],
        };
        let mut leaves = Vec::new();
        numeric_leaves(&serde_json::to_value(&point).unwrap(), "", &mut leaves);
        let mut listed: Vec<String> = POINT_METRICS.iter().map(|s| s.to_string()).collect();
        leaves.sort();
        listed.sort();
        assert_eq!(leaves, listed);
        for m in METHOD_METRICS {
            assert!(method_figure(&full_method(), m).is_some(), "{m}");
        }
        assert_eq!(
            method_figure(&full_method(), "test_position_mm.max"),
            Some(3.0)
        );
        assert_eq!(point_figure(&point, "views_commanded"), Some(3.0));
        let (point, refined) = (Method::Point.into(), Method::Refined.into());
        let (p, r) = (Some(&point), Some(&refined));
        assert!(check_metric("truth_position_mm.mean", p).is_ok());
        assert!(check_metric("truth_position_mm.mean", None).is_err());
        assert!(check_metric("truth_position_mm", p).is_err());
        assert!(check_metric("mean_chi2_per_dof", r).is_ok());
        assert!(check_metric("mean_chi2_per_dof", p).is_err());
        assert!(check_metric("bound_rms_mm", None).is_ok());
    }
}

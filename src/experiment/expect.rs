//! Expectations of a scenario file (`[[expect]]`): a figure of the run's summary that must lie
//! within bounds, and the names of the figures an expectation may use. The names are the dotted
//! paths of the summary's numeric fields as `summary.json` holds them (`report::summary`); a
//! unit test in `report::expect`, which checks expectations after the run, holds the two
//! together. Validated when the scenario file is read (`experiment::scenario`), before the run.

use serde::Serialize;

use crate::identify::Method;

/// Why an expectation's `metric` names no figure it could check.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MetricError {
    #[error("'{metric}' is a figure of the refined method only, not of '{method}'")]
    RefinedOnly {
        metric: String,
        method: &'static str,
    },
    #[error("unknown metric '{metric}' for {whose} figures (known: {known})")]
    Unknown {
        metric: String,
        whose: &'static str,
        known: String,
    },
}

/// An expectation of a scenario file (`[[expect]]`): a figure of the summary that must lie
/// within `[min, max]` after the run. Checked by `report::expect::check`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Expectation {
    /// The dotted path of the figure (`truth_position_mm.mean`): one of [`METHOD_METRICS`]
    /// with a method, of [`POINT_METRICS`] without.
    pub metric: String,
    /// The method whose figure it is; `None`: a figure of the sweep point itself.
    pub method: Option<Method>,
    /// The smallest value that passes (inclusive), in the figure's unit.
    pub min: Option<f64>,
    /// The largest value that passes (inclusive), in the figure's unit.
    pub max: Option<f64>,
    /// The sweep value it applies to; `None`: every sweep point (or the only point).
    pub at: Option<f64>,
}

/// The figures of a method ([`MethodSummary`]) an expectation with a `method` may name.
pub const METHOD_METRICS: &[&str] = &[
    "trials_ok",
    "truth_position_mm.mean",
    "truth_position_mm.rms",
    "truth_position_mm.max",
    "test_position_mm.mean",
    "test_position_mm.rms",
    "test_position_mm.max",
    "last_axis_deg",
    "rms_over_bound",
    "model_mismatch_trials",
    "mean_chi2_per_dof",
];

/// The figures of a sweep point ([`PointSummary`]) an expectation without a `method` may name.
pub const POINT_METRICS: &[&str] = &[
    "trials",
    "views_measured",
    "views_commanded",
    "bound_rms_mm",
];

/// The figures of [`METHOD_METRICS`] only the refined method has (the χ² test of its residuals).
pub const REFINED_METRICS: &[&str] = &["model_mismatch_trials", "mean_chi2_per_dof"];

/// Checks that `metric` names a figure `method` has (`None`: a point's figure); the error lists
/// the valid names.
pub fn check_metric(metric: &str, method: Option<Method>) -> Result<(), MetricError> {
    if let Some(m) = method
        && !m.refines()
        && REFINED_METRICS.contains(&metric)
    {
        return Err(MetricError::RefinedOnly {
            metric: metric.to_string(),
            method: m.name(),
        });
    }
    let for_method = method.is_some();
    let (valid, whose) = if for_method {
        (METHOD_METRICS, "a method's")
    } else {
        (
            POINT_METRICS,
            "a sweep point's (give a method for a method's figures)",
        )
    };
    if valid.contains(&metric) {
        Ok(())
    } else {
        Err(MetricError::Unknown {
            metric: metric.to_string(),
            whose,
            known: valid.join(", "),
        })
    }
}

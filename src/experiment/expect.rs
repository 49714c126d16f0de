//! Expectations of a scenario file (`[[expect]]`): a figure of the run's summary that must lie
//! within bounds, and the names of the figures an expectation may use. The names are the dotted
//! paths of the summary's numeric fields as `summary.json` holds them (`report::summary`); a
//! unit test in `report::expect`, which checks expectations after the run, holds the two
//! together. Validated when the scenario file is read (`experiment::scenario`), before the run.

use serde::Serialize;

use crate::identify::Method;
use crate::identify::identifier::MethodSpec;

/// Why an expectation's `metric` names no figure it could check.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MetricError {
    #[error(
        "'{metric}' is a figure of the refining methods (refined, compensated) only, not of '{method}'"
    )]
    RefinedOnly { metric: String, method: String },
    #[error("'{metric}' is a figure of the compensated method only: give method = \"compensated\"")]
    CompensatedOnly { metric: String },
    #[error(
        "'{metric}' is a figure of the compensated method's bound, which a scenario without the compensated method does not compute (its methods: {methods}): add \"compensated\" to methods or check another figure"
    )]
    WithoutCompensated { metric: String, methods: String },
    #[error(
        "'{metric}' is a figure of the accuracy test, which this scenario does not run: add an [accuracy] table or check another figure"
    )]
    WithoutAccuracy { metric: String },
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
    pub method: Option<MethodSpec>,
    /// The smallest value that passes (inclusive), in the figure's unit.
    pub min: Option<f64>,
    /// The largest value that passes (inclusive), in the figure's unit.
    pub max: Option<f64>,
    /// The sweep value it applies to; `None`: every sweep point (or the only point).
    pub at: Option<f64>,
}

/// The figures of a method ([`MethodSummary`](crate::report::MethodSummary)) an expectation with a `method` may name.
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
    "accuracy.trials_ok",
    "accuracy.ap_mm",
    "accuracy.rp_mm",
    "accuracy.ad_mm",
    "accuracy.rd_mm",
    "accuracy.rp_deg",
    "accuracy.views_lost",
];

/// The figures of a sweep point ([`PointSummary`](crate::report::PointSummary)) an expectation without a `method` may name.
pub const POINT_METRICS: &[&str] = &[
    "trials",
    "views_measured",
    "views_commanded",
    "bound_rms_mm",
    "bound_compensated_rms_mm",
    "accuracy.nominal.trials_ok",
    "accuracy.nominal.ap_mm",
    "accuracy.nominal.rp_mm",
    "accuracy.nominal.ad_mm",
    "accuracy.nominal.rd_mm",
    "accuracy.nominal.rp_deg",
    "accuracy.nominal.views_lost",
];

/// The figures of [`POINT_METRICS`] that exist only where the compensated method runs (its
/// extended Cramér–Rao bound).
pub const COMPENSATED_POINT_METRICS: &[&str] = &["bound_compensated_rms_mm"];

/// The figures of one non-geometric quantity the compensated method identifies, named
/// `nongeometric.NAME.QUANTITY.FIELD` (`NAME` a joint, or `LINK about x|y|z`; `QUANTITY`
/// `stiffness` or `backlash`): the mean over the identifying trials of the relative error
/// against the truth, and the counts of trials that identified it and that could not.
pub const NONGEOMETRIC_FIELDS: &[&str] = &[
    "mean_relative_error",
    "identified_trials",
    "not_identifiable_trials",
];

/// The quantities [`NONGEOMETRIC_FIELDS`] are given for.
pub const NONGEOMETRIC_QUANTITIES: &[&str] = &["stiffness", "backlash"];

/// Splits a non-geometric metric `nongeometric.NAME.QUANTITY.FIELD` into its name, quantity
/// and field (`None`: not of that form).
pub fn nongeometric_metric(metric: &str) -> Option<(&str, &str, &str)> {
    let rest = metric.strip_prefix("nongeometric.")?;
    let mut parts = rest.rsplitn(3, '.');
    let field = parts.next()?;
    let quantity = parts.next()?;
    let name = parts.next().filter(|n| !n.is_empty())?;
    Some((name, quantity, field))
}

/// The figures of [`METHOD_METRICS`] only the refining methods have (the χ² test of their
/// residuals).
pub const REFINED_METRICS: &[&str] = &["model_mismatch_trials", "mean_chi2_per_dof"];

/// Checks that `metric` names a figure `method` has (`None`: a point's figure); the error lists
/// the valid names.
pub fn check_metric(metric: &str, method: Option<&MethodSpec>) -> Result<(), MetricError> {
    if metric.starts_with("nongeometric.") {
        if method.and_then(MethodSpec::builtin) != Some(Method::Compensated) {
            return Err(MetricError::CompensatedOnly {
                metric: metric.to_string(),
            });
        }
        return match nongeometric_metric(metric) {
            Some((_, quantity, field))
                if NONGEOMETRIC_QUANTITIES.contains(&quantity)
                    && NONGEOMETRIC_FIELDS.contains(&field) =>
            {
                Ok(())
            }
            _ => Err(MetricError::Unknown {
                metric: metric.to_string(),
                whose: "the compensated method's non-geometric",
                known: format!(
                    "nongeometric.NAME.QUANTITY.FIELD with QUANTITY {} and FIELD {}",
                    NONGEOMETRIC_QUANTITIES.join(" or "),
                    NONGEOMETRIC_FIELDS.join(", ")
                ),
            }),
        };
    }
    if let Some(m) = method
        && !m.refines()
        && REFINED_METRICS.contains(&metric)
    {
        return Err(MetricError::RefinedOnly {
            metric: metric.to_string(),
            method: m.name().to_string(),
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

/// Checks that `metric` is a figure a run of `methods` has: one of
/// [`COMPENSATED_POINT_METRICS`] needs the compensated method among them, an `accuracy.` one
/// the scenario's accuracy test (`accuracy`: it has one); a method's own figures are checked
/// against it by [`check_metric`].
pub fn check_computed(
    metric: &str,
    methods: &[MethodSpec],
    accuracy: bool,
) -> Result<(), MetricError> {
    if metric.starts_with("accuracy.") && !accuracy {
        return Err(MetricError::WithoutAccuracy {
            metric: metric.to_string(),
        });
    }
    if COMPENSATED_POINT_METRICS.contains(&metric)
        && !methods
            .iter()
            .any(|m| m.builtin() == Some(Method::Compensated))
    {
        return Err(MetricError::WithoutCompensated {
            metric: metric.to_string(),
            methods: (methods.iter().map(MethodSpec::name))
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    Ok(())
}

//! `[[expect]]`: each table's metric, method, bounds and sweep value, checked against the
//! scenario into an [`Expectation`].

use super::error::ScenarioError;
use super::keys::Keys;
use super::raw::RawExpect;
use crate::check::show;
use crate::experiment::expect::Expectation;
use crate::identify::identifier::MethodSpec;
use crate::model::robot::Robot;

/// `[[expect]]`: each table's metric known (for a method's figures or a point's), its method
/// one of the scenario's `methods`, at least one finite bound with `min <= max`, and its `at`
/// one of the sweep's `values` (refused without a sweep); the accuracy test's figures only where
/// the scenario runs it (`accuracy`).
pub(super) fn validate_expectations(
    raw: &[RawExpect],
    file: &str,
    robot: &Robot,
    methods: &[MethodSpec],
    sweep_values: Option<&[f64]>,
    accuracy: bool,
) -> Result<Vec<Expectation>, ScenarioError> {
    let keys = Keys { file };
    let mut out = Vec::with_capacity(raw.len());
    for (i, e) in raw.iter().enumerate() {
        let key = |k: &str| format!("expect[{i}].{k}");
        let method = match &e.method {
            None => None,
            Some(name) => Some(
                methods
                    .iter()
                    .find(|m| m.name() == name)
                    .cloned()
                    .ok_or_else(|| {
                        keys.error(
                            &key("method"),
                            format!(
                                "'{name}' is not one of the scenario's methods ({})",
                                methods
                                    .iter()
                                    .map(|m| m.name())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                    })?,
            ),
        };
        let Some(metric) = &e.metric else {
            return Err(keys.error(
                &key("metric"),
                "is missing: name the figure to check".into(),
            ));
        };
        crate::experiment::expect::check_metric(metric, method.as_ref())
            .and_then(|()| crate::experiment::expect::check_computed(metric, methods, accuracy))
            .map_err(|e| keys.error(&key("metric"), e.to_string()))?;
        if let Some((name, _, _)) = crate::experiment::expect::nongeometric_metric(metric) {
            check_nongeometric_name(robot, name).map_err(|why| keys.error(&key("metric"), why))?;
        }
        for (k, v) in [("min", e.min), ("max", e.max), ("at", e.at)] {
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Err(keys.error(&key(k), format!("must be finite (got {v})")));
            }
        }
        match (e.min, e.max) {
            (None, None) => {
                return Err(keys.error(&key("max"), "give min, max or both".into()));
            }
            (Some(lo), Some(hi)) if lo > hi => {
                return Err(keys.error(
                    &key("min"),
                    format!("{} is above max {}", show(lo), show(hi)),
                ));
            }
            _ => {}
        }
        check_at(&keys, &key("at"), e.at, sweep_values)?;
        out.push(Expectation {
            metric: metric.clone(),
            method,
            min: e.min,
            max: e.max,
            at: e.at,
        });
    }
    Ok(out)
}

/// The `NAME` of a non-geometric metric: a movable joint of `robot`, or `LINK about x|y|z` for
/// one of its links.
pub(super) fn check_nongeometric_name(robot: &Robot, name: &str) -> Result<(), String> {
    if robot.movable_index_by_name(name).is_some() {
        return Ok(());
    }
    if let Some((link, axis)) = name.rsplit_once(" about ")
        && robot.link_index(link).is_some()
        && ["x", "y", "z"].contains(&axis)
    {
        return Ok(());
    }
    Err(format!(
        "'{name}' is neither a movable joint of robot '{}' nor 'LINK about x|y|z' for one of its links",
        robot.name()
    ))
}

/// An expectation's `at`: one of the sweep's values; refused without a sweep.
pub(super) fn check_at(
    keys: &Keys,
    key: &str,
    at: Option<f64>,
    sweep_values: Option<&[f64]>,
) -> Result<(), ScenarioError> {
    match (at, sweep_values) {
        (None, _) => Ok(()),
        (Some(_), None) => Err(keys.error(
            key,
            "the scenario has no [sweep], so there is no sweep value to be at".into(),
        )),
        (Some(a), Some(values)) if values.contains(&a) => Ok(()),
        (Some(a), Some(values)) => Err(keys.error(
            key,
            format!(
                "{} is not one of the sweep's values ({})",
                show(a),
                values
                    .iter()
                    .map(|v| show(*v))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        )),
    }
}

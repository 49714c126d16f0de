//! `[sweep]`: its values, and each value's scenario (the file's table with the swept dotted key
//! set to the value).

use super::error::ScenarioError;
use super::raw::RawScenario;
use crate::check::{self, given};
use crate::experiment::toml_text;

/// The points of a sweep of `key` over `values` in the scenario file `file` (its `text`; with
/// a `[tracker]` when `tracker`): each value's scenario, made by `point`.
pub(super) fn points<T>(
    text: &str,
    file: &str,
    (key, values): (&str, &[f64]),
    tracker: bool,
    mut point: impl FnMut(RawScenario) -> Result<T, ScenarioError>,
) -> Result<Vec<T>, ScenarioError> {
    check_sweep_values(values, file)?;
    // A sweep of the instrument the scenario does not use would make one it did not ask for.
    let absent = match key.split('.').next() {
        Some("tracker") if !tracker => Some("[tracker]"),
        Some("camera") if tracker => Some("[camera] (it measures with the tracker)"),
        _ => None,
    };
    if let Some(section) = absent {
        return Err(ScenarioError::Key {
            file: file.to_string(),
            key: "sweep.key".into(),
            message: format!("'{key}' is a key of {section}, which this scenario does not have"),
        });
    }
    let mut doc: toml::Table = text.parse().map_err(|e| toml_text::error(file, text, &e))?;
    doc.remove("sweep");
    (values.iter())
        .map(|&value| sweep_variant(&doc, key, value, file))
        .map(|raw| raw.and_then(&mut point))
        .collect()
}

/// `sweep.values`: from 1 to [`check::MAX_SWEEP_VALUES`] finite values.
fn check_sweep_values(values: &[f64], file: &str) -> Result<(), ScenarioError> {
    let error = |message: String| ScenarioError::Key {
        file: file.to_string(),
        key: "sweep.values".into(),
        message,
    };
    if values.is_empty() || values.len() > check::MAX_SWEEP_VALUES {
        return Err(error(format!(
            "give from 1 to {} values (got {})",
            check::MAX_SWEEP_VALUES,
            values.len()
        )));
    }
    if let Some(v) = values.iter().find(|v| !v.is_finite()) {
        return Err(error(format!("every value must be finite (got {v})")));
    }
    Ok(())
}

/// The scenario `doc` (without its sweep) with the swept `key` set to `value`.
fn sweep_variant(
    doc: &toml::Table,
    key: &str,
    value: f64,
    file: &str,
) -> Result<RawScenario, ScenarioError> {
    let mut variant = doc.clone();
    set_key(&mut variant, key, value).map_err(|message| ScenarioError::Key {
        file: file.to_string(),
        key: "sweep.key".into(),
        message,
    })?;
    toml::Value::Table(variant)
        .try_into()
        .map_err(|e: toml::de::Error| ScenarioError::Key {
            file: file.to_string(),
            key: format!("sweep ({key} = {})", given(value)),
            message: check::shorten_numbers(e.message().trim_end()),
        })
}

/// Sets the dotted `key` of a TOML table to a number (an integer when it is whole and the key
/// held an integer or nothing), creating tables on the way.
fn set_key(table: &mut toml::Table, key: &str, value: f64) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    let Some((&last, path)) = parts
        .split_last()
        .filter(|_| parts.iter().all(|p| !p.is_empty()))
    else {
        return Err(format!("'{key}' is not a dotted key"));
    };
    let mut cur = table;
    for part in path {
        let entry = cur
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry
            .as_table_mut()
            .ok_or_else(|| format!("'{part}' in '{key}' is not a table"))?;
    }
    let integer = match cur.get(last) {
        Some(toml::Value::Float(_)) => false,
        Some(toml::Value::Integer(_)) | None => value.fract() == 0.0 && value.abs() < 9e15,
        Some(other) => {
            return Err(format!(
                "'{key}' holds {}, not a number, so it cannot be swept",
                other.type_str()
            ));
        }
    };
    let v = if integer {
        toml::Value::Integer(value as i64)
    } else {
        toml::Value::Float(value)
    };
    cur.insert(last.to_string(), v);
    Ok(())
}

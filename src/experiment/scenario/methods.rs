//! `methods`: built-in methods by name, and external methods (a table with a name, a command
//! and a timeout, see [`crate::experiment::external`]).

use std::path::Path;

use super::error::ScenarioError;
use super::keys::Keys;
use super::raw::{RawMethod, RawMethodTable};
use crate::check::{self, given, show};
use crate::identify::Method;
use crate::identify::identifier::MethodSpec;

/// `methods`: each a built-in method's name, or a table: `name` (a built-in's, or the name of
/// an external method with its `command` and optional `timeout_s`, see
/// [`crate::experiment::external`]); each name once, at least one. `dir`: the scenario file's
/// directory, against which an argument naming a file there is made absolute.
pub(super) fn validate_methods(
    keys: &Keys,
    raw: &[RawMethod],
    dir: &Path,
    couplings: &crate::model::coupling::Couplings,
) -> Result<Vec<MethodSpec>, ScenarioError> {
    let mut methods: Vec<MethodSpec> = Vec::new();
    for (i, entry) in raw.iter().enumerate() {
        let key = |k: &str| format!("methods[{i}]{k}");
        let method = match entry {
            RawMethod::Name(name) => builtin(keys, name)?,
            // A TOML date is a table to serde: it is no method table.
            RawMethod::Table(t) if t.unknown.contains_key(TOML_DATETIME) => {
                return Err(not_a_method(keys, &key(""), "datetime"));
            }
            RawMethod::Table(t) => method_table(keys, &key, t, dir, couplings)?,
            RawMethod::Other(other) => {
                return Err(not_a_method(keys, &key(""), other.type_str()));
            }
        };
        if methods.contains(&method) {
            return Err(keys.error(
                &key(""),
                format!("method '{}' is named twice", method.name()),
            ));
        }
        methods.push(method);
    }
    if methods.is_empty() {
        return Err(keys.error("methods", "name at least one method".into()));
    }
    Ok(methods)
}

/// The key the toml crate gives a date read as a table.
const TOML_DATETIME: &str = "$__toml_private_datetime";

/// The error of a `methods` entry (`key`) of TOML type `type_str`, neither a name nor a table.
fn not_a_method(keys: &Keys, key: &str, type_str: &str) -> ScenarioError {
    keys.error(
        key,
        format!("must be a method's name or a table with a name and a command (got a {type_str})"),
    )
}

/// A built-in method named in `methods`.
fn builtin(keys: &Keys, name: &str) -> Result<MethodSpec, ScenarioError> {
    let known = || Method::ALL.map(|m| m.name()).join(", ");
    Method::from_name(name).map(MethodSpec::Builtin).ok_or_else(|| {
        keys.error(
            "methods",
            format!(
                "unknown method '{name}' (known: {}; an external method is a table with a name and a command)",
                known()
            ),
        )
    })
}

/// One `methods` table: a built-in method by `name`, or an external one with its `command`.
fn method_table(
    keys: &Keys,
    key: &dyn Fn(&str) -> String,
    t: &RawMethodTable,
    dir: &Path,
    couplings: &crate::model::coupling::Couplings,
) -> Result<MethodSpec, ScenarioError> {
    use crate::experiment::external::ExternalCommand;
    if let Some(k) = t.unknown.keys().next() {
        return Err(keys.error(
            &key(&format!(".{k}")),
            "unknown key (known: name, command, timeout_s, keep_output)".into(),
        ));
    }
    let Some(name) = t.name.as_ref().and_then(toml::Value::as_str) else {
        return Err(keys.error(&key(".name"), "is missing: give the method's name".into()));
    };
    let builtin = Method::from_name(name);
    let Some(command) = &t.command else {
        return match builtin {
            Some(m) if t.timeout_s.is_none() && t.keep_output.is_none() => {
                Ok(MethodSpec::Builtin(m))
            }
            Some(_) => Err(keys.error(
                &key(if t.timeout_s.is_some() { ".timeout_s" } else { ".keep_output" }),
                format!("'{name}' is a built-in method: it runs no command, so it has no timeout and no output"),
            )),
            None => Err(keys.error(
                &key(".command"),
                format!("is missing: '{name}' is not a built-in method, so it needs a command"),
            )),
        };
    };
    if builtin.is_some() {
        return Err(keys.error(
            &key(".name"),
            format!("'{name}' is a built-in method's name: give the external method another"),
        ));
    }
    check_external_name(keys, &key(".name"), name)?;
    let args = external_command(keys, &key(".command"), command)?;
    let timeout_s = external_timeout(keys, &key(".timeout_s"), t.timeout_s.as_ref())?;
    let keep_output = match &t.keep_output {
        None => false,
        Some(toml::Value::Boolean(b)) => *b,
        Some(other) => {
            return Err(keys.error(
                &key(".keep_output"),
                format!("must be true or false (got {other})"),
            ));
        }
    };
    Ok(MethodSpec::Custom(std::sync::Arc::new(ExternalCommand {
        name: name.to_string(),
        command: external_args(args, dir),
        timeout: std::time::Duration::from_secs_f64(timeout_s),
        couplings: couplings.clone(),
        keep_output,
    })))
}

/// An external method's `name` (`key`): 1 to 64 letters, digits, `-` or `_`.
fn check_external_name(keys: &Keys, key: &str, name: &str) -> Result<(), ScenarioError> {
    let valid = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if valid {
        return Ok(());
    }
    Err(keys.error(
        key,
        format!("'{name}' must be 1 to 64 letters, digits, '-' or '_' (it names report files)"),
    ))
}

/// An external method's `command` (`key`): a non-empty array of non-empty strings.
fn external_command(
    keys: &Keys,
    key: &str,
    command: &toml::Value,
) -> Result<Vec<String>, ScenarioError> {
    match command.as_array() {
        Some(a) if !a.is_empty() => (a.iter())
            .map(|v| v.as_str().filter(|s| !s.is_empty()).map(String::from))
            .collect::<Option<Vec<String>>>()
            .ok_or_else(|| keys.error(key, "every argument must be a non-empty string".into())),
        _ => Err(keys.error(
            key,
            "must be a non-empty array of strings: the program and its arguments".into(),
        )),
    }
}

/// An external command's arguments as it runs them, in a fresh directory: an argument naming a
/// file beside the scenario file (in `dir`: a script, say) made absolute, and so the program
/// when it is written with a `/`; a program without one is found on `PATH` (a file named `sh`
/// beside the scenario is not `sh`).
fn external_args(args: Vec<String>, dir: &Path) -> Vec<String> {
    (args.into_iter().enumerate())
        .map(|(i, a)| {
            let beside = dir.join(&a);
            let relative = !a.contains('{') && Path::new(&a).is_relative();
            let file = if i == 0 {
                a.contains('/')
            } else {
                beside.is_file()
            };
            if relative && file {
                beside.to_string_lossy().into_owned()
            } else {
                a
            }
        })
        .collect()
}

/// An external method's `timeout_s` (`key`), seconds: from
/// [`MIN_TIMEOUT_S`](crate::experiment::external::MIN_TIMEOUT_S) to
/// [`MAX_TIMEOUT_S`](crate::experiment::external::MAX_TIMEOUT_S), by default
/// [`DEFAULT_TIMEOUT_S`](crate::experiment::external::DEFAULT_TIMEOUT_S).
fn external_timeout(
    keys: &Keys,
    key: &str,
    value: Option<&toml::Value>,
) -> Result<f64, ScenarioError> {
    use crate::experiment::external::{DEFAULT_TIMEOUT_S, MAX_TIMEOUT_S, MIN_TIMEOUT_S};
    let Some(v) = value else {
        return Ok(DEFAULT_TIMEOUT_S);
    };
    let s = v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    let got = s.map_or_else(|| format!("a {}", v.type_str()), given);
    s.filter(|s| check::within(*s, MIN_TIMEOUT_S, MAX_TIMEOUT_S))
        .ok_or_else(|| {
            keys.error(
                key,
                format!(
                    "must be a number of seconds from {} to {} (got {got})",
                    show(MIN_TIMEOUT_S),
                    show(MAX_TIMEOUT_S)
                ),
            )
        })
}

//! A scenario file's text as TOML, for what its typed reading cannot say: a TOML error as one
//! line naming its place and key (`file:line:column: key: message`; the toml crate's own text is
//! a block quoting the line, which echoes a value's line breaks and control characters raw), and
//! a float TOML reads as another number (`1e-400` as 0). Both walk the document with the spans
//! of its keys and values ([`toml::de::DeTable`]).

use std::ops::Range;

use toml::de::{DeTable, DeValue};

use crate::check;
use crate::experiment::scenario::error::ScenarioError;
use crate::input::{Location, line_column};

/// What [`walk_document`] calls on every key: its dotted name, its value (`None`: the span is
/// the key's name) and the span.
type Visit<'v> = dyn FnMut(&str, Option<&DeValue<'_>>, Range<usize>) + 'v;

/// Calls `visit` on every key of `text` (dotted, with array indices: `methods[0].timeout_s`),
/// parents first, with the span of its name (`None`) and of its value (`Some`). `false` when
/// the text is not TOML.
fn walk_document(text: &str, visit: &mut Visit<'_>) -> bool {
    fn walk(value: &DeValue<'_>, key: &str, span: Range<usize>, visit: &mut Visit<'_>) {
        visit(key, Some(value), span);
        match value {
            DeValue::Array(items) => {
                for (i, item) in items.iter().enumerate() {
                    walk(item.get_ref(), &format!("{key}[{i}]"), item.span(), visit);
                }
            }
            DeValue::Table(t) => {
                for (k, v) in t.iter() {
                    let name = format!("{key}.{}", k.get_ref());
                    visit(&name, None, k.span());
                    walk(v.get_ref(), &name, v.span(), visit);
                }
            }
            _ => {}
        }
    }
    let Ok(doc) = DeTable::parse(text) else {
        return false;
    };
    for (k, v) in doc.get_ref().iter() {
        visit(k.get_ref(), None, k.span());
        walk(v.get_ref(), k.get_ref(), v.span(), visit);
    }
    true
}

/// The innermost key of `text` whose name or value holds all of `span` (none for an empty
/// span: it points between keys).
fn key_at(text: &str, span: &Range<usize>) -> Option<String> {
    let mut best: Option<(String, usize)> = None;
    if span.is_empty() {
        return None;
    }
    walk_document(text, &mut |key, _, s| {
        let holds = s.start <= span.start && span.end <= s.end;
        if holds && best.as_ref().is_none_or(|(_, len)| s.len() <= *len) {
            best = Some((key.to_string(), s.len()));
        }
    });
    best.map(|(key, _)| key)
}

/// A TOML error of the scenario file `file` (its `text`) as one line: at its line and column,
/// naming the key at fault when the error points into one (and does not name it already).
pub(crate) fn error(file: &str, text: &str, e: &toml::de::Error) -> ScenarioError {
    let span = e.span();
    let message = check::shorten_numbers(e.message().trim_end());
    ScenarioError::Parse {
        at: Location {
            source_name: file.to_string(),
            line_column: span.as_ref().map(|s| line_column(text, s.start)),
        },
        key: (span.and_then(|s| key_at(text, &s)))
            .filter(|key| !message.contains(&format!("`{key}`"))),
        message,
    }
}

/// Refuses a float that TOML reads as 0 although it is not (`1e-400`), or as a subnormal
/// number, naming its key and line: such a number is silently a different one. (A text that is
/// not TOML passes: its typed reading has refused it already.)
pub(crate) fn check_floats(text: &str, file: &str) -> Result<(), ScenarioError> {
    let mut found: Option<(String, String, usize)> = None;
    walk_document(text, &mut |key, value, span| {
        if let (None, Some(DeValue::Float(f))) = (&found, value)
            && let Err(check::NumberError::Underflow(t)) = check::parse_f64(f.as_str())
        {
            found = Some((key.to_string(), t, span.start));
        }
    });
    match found {
        None => Ok(()),
        Some((key, literal, start)) => {
            let (line, _) = line_column(text, start);
            Err(ScenarioError::Key {
                file: file.to_string(),
                key,
                message: format!(
                    "line {line}: {literal} is too small to represent (it would read as 0)"
                ),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_key_at_a_place_is_the_innermost_holding_it() {
        let text = "trials = \"many\"\n[camera]\nnoise_px = [1, 2]\n[[expect]]\nmax = 1\n";
        let at = |needle: &str| {
            let start = text.find(needle).unwrap();
            key_at(text, &(start..start + needle.len()))
        };
        assert_eq!(at("\"many\"").as_deref(), Some("trials"));
        assert_eq!(at("noise_px").as_deref(), Some("camera.noise_px"));
        assert_eq!(at("2").as_deref(), Some("camera.noise_px[1]"));
        let one = text.rfind("1\n").unwrap();
        assert_eq!(
            key_at(text, &(one..one + 1)).as_deref(),
            Some("expect[0].max")
        );
        assert_eq!(key_at(text, &(0..0)), None);
    }

    #[test]
    fn floats_that_read_as_zero_are_named() {
        let e = check_floats("a = 1.0\n[b]\nc = [0.0, 1e-400]\n", "f.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "f.toml: b.c[1]: line 3: 1e-400 is too small to represent (it would read as 0)"
        );
        assert!(check_floats("a = 0.0e-500\nb = 1e-300\n", "f.toml").is_ok());
    }
}

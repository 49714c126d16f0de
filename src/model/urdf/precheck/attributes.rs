//! The attributes of an element as the pre-check reads them: their values unescaped and their
//! offsets in the text, XML names, the numbers an attribute holds and the URDF version.

use quick_xml::events::BytesStart;

use crate::input::line_column;

/// One attribute of an element: its name, its unescaped value and its byte offset in the text.
pub(super) struct Attribute {
    pub(super) key: String,
    pub(super) value: String,
    pub(super) offset: usize,
}

/// The attributes of an element, or the byte offset and text of what is wrong with them.
pub(super) fn read_attributes(
    e: &BytesStart<'_>,
    reader: &quick_xml::Reader<&[u8]>,
    text: &str,
    element_offset: usize,
) -> Result<Vec<Attribute>, (usize, String)> {
    use quick_xml::events::attributes::AttrError;
    let base = text.as_ptr() as usize;
    let offset_of = |bytes: &[u8], fallback: usize| {
        let p = bytes.as_ptr() as usize;
        if (base..base + text.len()).contains(&p) {
            p - base
        } else {
            fallback
        }
    };
    // quick-xml counts attribute positions from the byte after '<'.
    let tag = offset_of(e, element_offset + 1);
    let mut out = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|err| match err {
            AttrError::ExpectedEq(p) => (
                tag + p,
                "an attribute name must be followed by '='".to_string(),
            ),
            AttrError::ExpectedValue(p) => (tag + p, "'=' must be followed by a value".to_string()),
            AttrError::UnquotedValue(p) => {
                (tag + p, "an attribute value must be in quotes".to_string())
            }
            AttrError::ExpectedQuote(p, q) => (
                tag + p,
                format!("the attribute value has no closing {}", q as char),
            ),
            AttrError::Duplicated(p, first) => {
                let (l, c) = line_column(text, tag + first);
                (
                    tag + p,
                    format!("an attribute given twice (first at line {l}, column {c})"),
                )
            }
        })?;
        let offset = offset_of(a.key.as_ref(), element_offset);
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        if !is_xml_name(&key) {
            return Err((offset, format!("'{key}' is not an XML attribute name")));
        }
        let value = a
            .decode_and_unescape_value(reader.decoder())
            .map_err(|err| {
                // quick-xml prefixes a byte range ("at 5..6: ") that means nothing to a reader.
                let m = err.to_string();
                let m = match m.split_once(": ") {
                    Some((range, rest)) if range.starts_with("at ") => rest.to_string(),
                    _ => m,
                };
                (offset, format!("{key}: {m}"))
            })?
            .into_owned();
        out.push(Attribute { key, value, offset });
    }
    Ok(out)
}

/// Whether `name` is an XML name (a letter, `_` or `:`, then also digits, `-` and `.`; any
/// non-ASCII letter counts as a letter). quick-xml does not check names; urdf-rs's parser does.
pub(super) fn is_xml_name(name: &str) -> bool {
    let mut chars = name.chars();
    let start = |c: char| c.is_alphabetic() || c == '_' || c == ':';
    chars.next().is_some_and(start)
        && chars.all(|c| start(c) || c.is_alphanumeric() || c == '-' || c == '.')
}

/// A quick-xml message without its category prefix (the variant already says it is XML).
pub(super) fn plain_xml_message(e: &quick_xml::Error) -> String {
    let m = e.to_string();
    ["ill-formed document: ", "syntax error: "]
        .iter()
        .find_map(|p| m.strip_prefix(p))
        .unwrap_or(&m)
        .to_string()
}

/// Checks that `value` holds exactly `count` finite numbers.
pub(super) fn check_numbers(value: &str, count: usize) -> Result<(), String> {
    let tokens: Vec<&str> = value.split_whitespace().collect();
    if tokens.len() != count {
        return Err(match count {
            1 => format!("'{value}' is not one number"),
            n => format!("'{value}' is not {n} numbers separated by spaces"),
        });
    }
    for t in tokens {
        crate::check::parse_f64(t).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The URDF version of the `version` attribute, as `urdf-rs` reads it (1.0 unless it reads).
pub(super) fn urdf_version(v: &str) -> (u32, u32) {
    v.trim()
        .split_once('.')
        .and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?)))
        .unwrap_or((1, 0))
}

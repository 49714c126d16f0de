//! Seeded mutations of the rig's text inputs: byte flips, dropped, duplicated, swapped and
//! moved lines, truncation, garbage and repeated documents, numbers swapped for special values
//! (NaN, ±inf, 1e308, -0, 1e-400, huge integers, negatives, empty strings), names swapped for
//! reserved or hostile words, CSV columns and fields rewritten, and TOML keys set to values of
//! the wrong size or type. Every mutation is recorded as a line of text for the reproducer.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The generator of one case.
pub type Rng = ChaCha8Rng;

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The generator of case `index` of `target` under the suite's `seed`: each case can be
/// regenerated on its own.
pub fn case_rng(seed: u64, target: &str, index: u64) -> Rng {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in target.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    ChaCha8Rng::seed_from_u64(splitmix(seed ^ splitmix(h ^ splitmix(index))))
}

/// One element of `items`, uniformly.
pub fn pick<'a, T>(rng: &mut Rng, items: &'a [T]) -> &'a T {
    &items[rng.random_range(0..items.len())]
}

/// True with probability `p`.
pub fn chance(rng: &mut Rng, p: f64) -> bool {
    rng.random_range(0.0..1.0) < p
}

/// Numbers that break naive readers: non-finite, overflowing, underflowing, negative zero,
/// huge integers, tiny and negative values, and things that are not numbers at all.
pub const SPECIAL_NUMBERS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "+inf",
    "infinity",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e309",
    "-0",
    "-0.0",
    "0",
    "1e-400",
    "4e-320",
    "1e-300",
    "18446744073709551615",
    "9223372036854775807",
    "1000000000000",
    "1e12",
    "1e9",
    "1e6",
    "1e-9",
    "3e-6",
    "-1",
    "-1e-3",
    "",
    " ",
    "abc",
    "1e",
    "0x10",
];

/// Names and strings that break naive readers: empty, reserved column names of the measurement
/// format, path tricks, names of other things, very long and non-ASCII.
pub const SPECIAL_STRINGS: &[&str] = &[
    "",
    " ",
    "x",
    "group",
    "test",
    "sample",
    "end",
    "qw",
    "cov_xx_m2",
    "measurement_frame",
    "base_link",
    "plate_left",
    "tilt",
    "nope",
    "../../x",
    "/",
    ".",
    "..",
    "a/b",
    "points",
    "render",
    "gaussian",
    "kinematic",
    "ideal",
    "realistic",
    "refined",
    "pose-all",
    "revolute",
    "fixed",
    "floating",
    "continuous",
    "prismatic",
    "état",
    "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa",
];

/// A special number for `original`: usually one of [`SPECIAL_NUMBERS`], sometimes the original
/// negated, scaled up or down a millionfold, or with digits added.
pub fn special_number(rng: &mut Rng, original: &str) -> String {
    match rng.random_range(0..12) {
        0..=7 => pick(rng, SPECIAL_NUMBERS).to_string(),
        8 => match original.strip_prefix('-') {
            Some(rest) => rest.to_string(),
            None => format!("-{original}"),
        },
        9 => format!("{original}e6"),
        10 => format!("{original}e-6"),
        _ => format!("{original}{}", rng.random_range(0..1000)),
    }
}

/// What kind of file a text is, for the mutations that know its syntax.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Urdf,
    Csv,
    Toml,
}

/// A mutated input and what was done to it.
#[derive(Debug, Clone)]
pub struct Mutated {
    pub bytes: Vec<u8>,
    pub ops: Vec<String>,
    /// The base as re-written by a structured edit (TOML), to diff against.
    pub rewritten_base: Option<Vec<u8>>,
}

/// Byte ranges of the decimal numbers in `text` (`-1.5e-3`, `42`, `.5`).
pub fn number_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let start = i;
        let prev_ident =
            start > 0 && (text[start - 1].is_ascii_alphabetic() || text[start - 1] == b'_');
        let mut j = i;
        if j < text.len() && (text[j] == b'-' || text[j] == b'+') {
            j += 1;
        }
        let digits_start = j;
        while j < text.len() && text[j].is_ascii_digit() {
            j += 1;
        }
        if j < text.len() && text[j] == b'.' {
            j += 1;
            while j < text.len() && text[j].is_ascii_digit() {
                j += 1;
            }
        }
        let mantissa = &text[digits_start..j];
        if mantissa.iter().any(u8::is_ascii_digit) && !prev_ident {
            if j < text.len() && (text[j] == b'e' || text[j] == b'E') {
                let mut k = j + 1;
                if k < text.len() && (text[k] == b'-' || text[k] == b'+') {
                    k += 1;
                }
                if k < text.len() && text[k].is_ascii_digit() {
                    while k < text.len() && text[k].is_ascii_digit() {
                        k += 1;
                    }
                    j = k;
                }
            }
            spans.push((start, j));
            i = j;
        } else {
            i = start + 1;
        }
    }
    spans
}

/// Byte ranges of the contents of double-quoted strings in `text`.
pub fn quoted_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut open = None;
    for (i, &b) in text.iter().enumerate() {
        if b == b'\n' {
            open = None;
        } else if b == b'"' {
            match open {
                None => open = Some(i + 1),
                Some(s) => {
                    spans.push((s, i));
                    open = None;
                }
            }
        }
    }
    spans
}

/// Byte ranges of the lines of `text`, each with its newline.
pub fn line_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut start = 0;
    for (i, &b) in text.iter().enumerate() {
        if b == b'\n' {
            spans.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < text.len() {
        spans.push((start, text.len()));
    }
    spans
}

/// The 1-based line of byte `pos`.
fn line_of(text: &[u8], pos: usize) -> usize {
    1 + text[..pos.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

fn show(bytes: &[u8]) -> String {
    let s = String::from_utf8_lossy(bytes);
    let s = s.trim_end_matches('\n');
    if s.chars().count() > 60 {
        format!("{}…", s.chars().take(60).collect::<String>())
    } else {
        s.to_string()
    }
}

fn splice(text: &mut Vec<u8>, span: (usize, usize), with: &[u8]) {
    text.splice(span.0..span.1, with.iter().copied());
}

/// Applies one to three random mutations to `base`.
pub fn mutate(rng: &mut Rng, base: &[u8], format: Format) -> Mutated {
    let n = match rng.random_range(0..20) {
        0..=12 => 1,
        13..=17 => 2,
        _ => 3,
    };
    let mut text = base.to_vec();
    let mut ops = Vec::new();
    for _ in 0..n {
        if let Some(op) = mutate_once(rng, &mut text, format) {
            ops.push(op);
        }
    }
    if ops.is_empty() {
        // Always change something.
        let op = flip_bytes(rng, &mut text);
        ops.push(op);
    }
    Mutated {
        bytes: text,
        ops,
        rewritten_base: None,
    }
}

fn mutate_once(rng: &mut Rng, text: &mut Vec<u8>, format: Format) -> Option<String> {
    // Half of the mutations know the format, half are blind.
    let roll = rng.random_range(0..100);
    if roll < 50 {
        return match (format, roll) {
            (Format::Urdf, 0..=24) | (Format::Csv, 0..=29) | (Format::Toml, 0..=34) => {
                swap_number(rng, text)
            }
            (Format::Urdf, 25..=34) | (Format::Toml, _) => swap_string(rng, text),
            (Format::Urdf, _) => urdf_edit(rng, text),
            (Format::Csv, _) => csv_edit(rng, text),
        };
    }
    match roll {
        50..=59 => Some(flip_bytes(rng, text)),
        60..=69 => drop_line(rng, text),
        70..=79 => dup_line(rng, text),
        80..=85 => swap_lines(rng, text),
        86..=89 => move_line(rng, text),
        90..=92 => truncate(rng, text),
        93..=95 => Some(garbage(rng, text, format)),
        _ => Some(repeat_document(rng, text)),
    }
}

/// Replaces one number with a special value.
pub fn swap_number(rng: &mut Rng, text: &mut Vec<u8>) -> Option<String> {
    let spans = number_spans(text);
    if spans.is_empty() {
        return None;
    }
    let span = *pick(rng, &spans);
    let original = String::from_utf8_lossy(&text[span.0..span.1]).to_string();
    let value = special_number(rng, &original);
    let line = line_of(text, span.0);
    splice(text, span, value.as_bytes());
    Some(format!("line {line}: number '{original}' -> '{value}'"))
}

/// Replaces the contents of one quoted string with a special string.
fn swap_string(rng: &mut Rng, text: &mut Vec<u8>) -> Option<String> {
    let spans = quoted_spans(text);
    if spans.is_empty() {
        return None;
    }
    let span = *pick(rng, &spans);
    let original = show(&text[span.0..span.1]);
    let value = if chance(rng, 0.2) {
        // Another string of the same file: a duplicate name, a wrong reference.
        let other = *pick(rng, &spans);
        String::from_utf8_lossy(&text[other.0..other.1]).to_string()
    } else {
        pick(rng, SPECIAL_STRINGS).to_string()
    };
    let line = line_of(text, span.0);
    splice(text, span, value.as_bytes());
    Some(format!(
        "line {line}: string \"{original}\" -> \"{}\"",
        show(value.as_bytes())
    ))
}

/// Flips, replaces or deletes one to four bytes.
pub fn flip_bytes(rng: &mut Rng, text: &mut Vec<u8>) -> String {
    let mut done = Vec::new();
    for _ in 0..rng.random_range(1..=4) {
        if text.is_empty() {
            text.push(b'x');
            done.push("inserted 'x' into the empty file".to_string());
            continue;
        }
        let pos = rng.random_range(0..text.len());
        let old = text[pos];
        let line = line_of(text, pos);
        match rng.random_range(0..4) {
            0 => {
                text[pos] ^= 1 << rng.random_range(0..8);
                done.push(format!(
                    "line {line}: byte {pos} {old:#04x} -> {:#04x}",
                    text[pos]
                ));
            }
            1 => {
                text[pos] = rng.random_range(0x20..0x7f);
                done.push(format!(
                    "line {line}: byte {pos} {old:#04x} -> {:?}",
                    text[pos] as char
                ));
            }
            2 => {
                text[pos] = rng.random_range(0..=255);
                done.push(format!(
                    "line {line}: byte {pos} {old:#04x} -> {:#04x}",
                    text[pos]
                ));
            }
            _ => {
                text.remove(pos);
                done.push(format!("line {line}: byte {pos} ({old:#04x}) deleted"));
            }
        }
    }
    done.join("; ")
}

fn random_line(rng: &mut Rng, text: &[u8]) -> Option<(usize, (usize, usize))> {
    let lines = line_spans(text);
    if lines.is_empty() {
        return None;
    }
    let i = rng.random_range(0..lines.len());
    Some((i, lines[i]))
}

fn drop_line(rng: &mut Rng, text: &mut Vec<u8>) -> Option<String> {
    let (i, span) = random_line(rng, text)?;
    let shown = show(&text[span.0..span.1]);
    splice(text, span, b"");
    Some(format!("line {}: dropped `{shown}`", i + 1))
}

fn dup_line(rng: &mut Rng, text: &mut Vec<u8>) -> Option<String> {
    let (i, span) = random_line(rng, text)?;
    let mut line = text[span.0..span.1].to_vec();
    if !line.ends_with(b"\n") {
        line.insert(0, b'\n');
    }
    let times = if chance(rng, 0.1) { 50 } else { 1 };
    let shown = show(&line);
    for _ in 0..times {
        text.splice(span.1..span.1, line.iter().copied());
    }
    Some(format!("line {}: duplicated `{shown}` ({times}x)", i + 1))
}

fn swap_lines(rng: &mut Rng, text: &mut Vec<u8>) -> Option<String> {
    let lines = line_spans(text);
    if lines.len() < 2 {
        return None;
    }
    let i = rng.random_range(0..lines.len() - 1);
    let (a, b) = (lines[i], lines[i + 1]);
    let mut first = text[a.0..a.1].to_vec();
    let mut second = text[b.0..b.1].to_vec();
    if !second.ends_with(b"\n") {
        second.push(b'\n');
        first.pop();
    }
    let mut swapped = second;
    swapped.extend_from_slice(&first);
    splice(text, (a.0, b.1), &swapped);
    Some(format!("lines {} and {} swapped", i + 1, i + 2))
}

fn move_line(rng: &mut Rng, text: &mut Vec<u8>) -> Option<String> {
    let (i, span) = random_line(rng, text)?;
    let mut line = text[span.0..span.1].to_vec();
    if !line.ends_with(b"\n") {
        line.push(b'\n');
    }
    splice(text, span, b"");
    let lines = line_spans(text);
    let j = rng.random_range(0..=lines.len());
    let at = if j == lines.len() {
        text.len()
    } else {
        lines[j].0
    };
    if at == text.len() && !text.is_empty() && !text.ends_with(b"\n") {
        text.push(b'\n');
    }
    let at = at.min(text.len());
    text.splice(at..at, line.iter().copied());
    Some(format!("line {} moved to line {}", i + 1, j + 1))
}

fn truncate(rng: &mut Rng, text: &mut Vec<u8>) -> Option<String> {
    if text.is_empty() {
        return None;
    }
    let at = rng.random_range(0..text.len());
    let line = line_of(text, at);
    text.truncate(at);
    Some(format!("truncated at byte {at} (line {line})"))
}

fn garbage(rng: &mut Rng, text: &mut Vec<u8>, format: Format) -> String {
    let junk: &[&str] = match format {
        Format::Urdf => &[
            "garbage",
            "<robot name=\"second\"><link name=\"a\"/></robot>\n",
            "<?xml version=\"1.0\"?>\n",
            "<!-- -->",
            "\u{feff}",
            "<",
            "&amp;",
        ],
        Format::Csv => &["#", "\u{feff}", ",,,\n", "garbage\n", "\"", "\n\n"],
        Format::Toml => &["[[", "= 1\n", "\u{feff}", "x = 1\n", "[plan]\n", "\"\n"],
    };
    let what = *pick(rng, junk);
    if chance(rng, 0.5) {
        text.splice(0..0, what.bytes());
        format!("prefixed {what:?}")
    } else {
        text.extend_from_slice(what.as_bytes());
        format!("appended {what:?}")
    }
}

fn repeat_document(rng: &mut Rng, text: &mut Vec<u8>) -> String {
    let copy = text.clone();
    let times = if chance(rng, 0.2) { 20 } else { 1 };
    for _ in 0..times {
        text.extend_from_slice(&copy);
    }
    format!("the whole document repeated ({times}x more)")
}

/// URDF-aware edits: a physical attribute (a shape's size, a limit, a mass, an inertia, an
/// origin) set to a special value, an attribute removed, or a whole element block duplicated (a
/// second joint or link of the same name).
fn urdf_edit(rng: &mut Rng, text: &mut Vec<u8>) -> Option<String> {
    let s = String::from_utf8_lossy(text).to_string();
    match rng.random_range(0..6) {
        2..=5 => urdf_attribute(rng, text),
        0 => {
            // Remove one attribute `name="..."` entirely.
            let spans = quoted_spans(text);
            let span = *pick(rng, &spans);
            let mut start = span.0.checked_sub(2)?;
            while start > 0 && (text[start - 1].is_ascii_alphanumeric() || text[start - 1] == b'_')
            {
                start -= 1;
            }
            let attr = show(&text[start..span.1 + 1]);
            let line = line_of(text, start);
            splice(text, (start, span.1 + 1), b"");
            Some(format!("line {line}: attribute `{attr}` removed"))
        }
        _ => {
            // Duplicate a <joint ...>...</joint> or <link ...>...</link> block.
            let tag = if chance(rng, 0.5) { "joint" } else { "link" };
            let open = format!("<{tag} ");
            let close = format!("</{tag}>");
            let starts: Vec<usize> = s.match_indices(&open).map(|(i, _)| i).collect();
            if starts.is_empty() {
                return None;
            }
            let start = *pick(rng, &starts);
            let end = s[start..].find(&close).map(|e| start + e + close.len())?;
            let block = s[start..end].to_string();
            let line = line_of(text, start);
            let at = end;
            text.splice(at..at, format!("\n{block}").bytes());
            Some(format!(
                "line {line}: <{tag}> block duplicated (`{}`)",
                show(block.lines().next().unwrap_or("").as_bytes())
            ))
        }
    }
}

/// The attributes of a URDF that carry physical numbers.
const URDF_ATTRIBUTES: &[&str] = &[
    "radius", "length", "size", "velocity", "effort", "lower", "upper", "value", "ixx", "iyy",
    "izz", "ixy", "ixz", "iyz", "damping", "friction", "xyz", "rpy", "scale",
];

/// Values for a physical URDF attribute: negative, zero, non-finite, tiny, huge.
const URDF_VALUES: &[&str] = &[
    "-0.04", "-1", "0", "-0", "NaN", "inf", "-inf", "1e308", "1e-9", "1e-400", "1e6", "-1e6", "",
    "abc", "1e-300", "1e9",
];

/// Sets one component (or the whole value) of a physical attribute to a special value.
fn urdf_attribute(rng: &mut Rng, text: &mut Vec<u8>) -> Option<String> {
    let s = String::from_utf8_lossy(text).to_string();
    let attr = *pick(rng, URDF_ATTRIBUTES);
    let pat = format!(" {attr}=\"");
    let starts: Vec<usize> = s.match_indices(&pat).map(|(i, _)| i + pat.len()).collect();
    if starts.is_empty() {
        return None;
    }
    let start = *pick(rng, &starts);
    let end = start + s[start..].find('"')?;
    let old = s[start..end].to_string();
    let parts: Vec<&str> = old.split_whitespace().collect();
    let value = *pick(rng, URDF_VALUES);
    let new = if parts.len() > 1 && chance(rng, 0.7) {
        let k = rng.random_range(0..parts.len());
        let mut p: Vec<String> = parts.iter().map(|x| x.to_string()).collect();
        p[k] = value.to_string();
        p.join(" ")
    } else {
        value.to_string()
    };
    let line = line_of(text, start);
    splice(text, (start, end), new.as_bytes());
    Some(format!("line {line}: {attr}=\"{old}\" -> {attr}=\"{new}\""))
}

/// CSV-aware edits: one field, a whole column (in every row or in one group's rows), or the
/// header.
fn csv_edit(rng: &mut Rng, text: &mut Vec<u8>) -> Option<String> {
    let s = String::from_utf8_lossy(text).to_string();
    let mut lines: Vec<String> = s.lines().map(String::from).collect();
    let header: Vec<String> = lines
        .first()
        .map(|h| h.split(',').map(String::from).collect())
        .unwrap_or_default();
    // A header of one column (left by an earlier mutation) has no value column to edit.
    if lines.len() < 2 || header.len() < 2 {
        return None;
    }
    let op = match rng.random_range(0..10) {
        0..=3 => {
            // One field.
            let row = rng.random_range(1..lines.len());
            let mut fields: Vec<String> = lines[row].split(',').map(String::from).collect();
            let col = rng.random_range(0..fields.len());
            let old = fields[col].clone();
            let new = if col < 3 {
                pick(rng, SPECIAL_STRINGS).to_string()
            } else {
                special_number(rng, &old)
            };
            fields[col] = new.clone();
            lines[row] = fields.join(",");
            format!(
                "line {}: column '{}' '{old}' -> '{new}'",
                row + 1,
                header.get(col).map_or("?", |h| h.as_str())
            )
        }
        4..=6 => {
            // A column in every row of one group, or in all rows.
            let col = rng.random_range(1..header.len());
            let groups: Vec<String> = lines[1..]
                .iter()
                .filter_map(|l| l.split(',').next().map(String::from))
                .collect();
            let group = if chance(rng, 0.7) {
                Some(pick(rng, &groups).clone())
            } else {
                None
            };
            let new = if col < 3 {
                pick(rng, SPECIAL_STRINGS).to_string()
            } else {
                special_number(rng, "0")
            };
            for line in lines.iter_mut().skip(1) {
                let mut fields: Vec<String> = line.split(',').map(String::from).collect();
                if col < fields.len() && group.as_ref().is_none_or(|g| fields[0] == *g) {
                    fields[col] = new.clone();
                    *line = fields.join(",");
                }
            }
            format!(
                "column '{}' set to '{new}' in {}",
                header[col],
                group.map_or("every row".to_string(), |g| format!(
                    "the rows of group '{g}'"
                ))
            )
        }
        7 => {
            // Drop a column everywhere.
            let col = rng.random_range(0..header.len());
            for line in lines.iter_mut() {
                let mut fields: Vec<&str> = line.split(',').collect();
                if col < fields.len() {
                    fields.remove(col);
                }
                *line = fields.join(",");
            }
            format!("column '{}' removed", header[col])
        }
        8 => {
            // Duplicate a column everywhere.
            let col = rng.random_range(0..header.len());
            for line in lines.iter_mut() {
                let mut fields: Vec<String> = line.split(',').map(String::from).collect();
                if col < fields.len() {
                    let f = fields[col].clone();
                    fields.push(f);
                }
                *line = fields.join(",");
            }
            format!("column '{}' duplicated at the end", header[col])
        }
        _ => {
            // Rename a header column.
            let col = rng.random_range(0..header.len());
            let new = pick(rng, SPECIAL_STRINGS).to_string();
            let mut h = header.clone();
            h[col] = new.clone();
            lines[0] = h.join(",");
            format!("header column '{}' renamed '{new}'", header[col])
        }
    };
    let mut out = lines.join("\n");
    out.push('\n');
    *text = out.into_bytes();
    Some(op)
}

// ---------------------------------------------------------------------------------------------
// Scenario files: structured edits of the TOML table.

/// What a scenario key holds.
#[derive(Debug, Clone, Copy)]
enum KeyKind {
    Int,
    Float,
    Str,
    Bool,
    Methods,
    Pair,
    Range,
    Stiffness,
    Values,
}

/// The scenario keys (scenarios/README.md), with `{J}` for a movable joint of the head.
const SCENARIO_KEYS: &[(&str, KeyKind)] = &[
    ("name", KeyKind::Str),
    ("description", KeyKind::Str),
    ("robot", KeyKind::Str),
    ("seed", KeyKind::Int),
    ("trials", KeyKind::Int),
    ("methods", KeyKind::Methods),
    ("truth.origin_mm", KeyKind::Float),
    ("truth.origin_deg", KeyKind::Float),
    ("truth.axis_deg", KeyKind::Float),
    ("truth.encoder_deg", KeyKind::Float),
    ("truth.per_trial", KeyKind::Bool),
    ("nongeometric.preset", KeyKind::Str),
    ("nongeometric.backlash_deg", KeyKind::Float),
    ("nongeometric.backlash_mm", KeyKind::Float),
    ("nongeometric.stiffness_nm_per_rad", KeyKind::Float),
    ("nongeometric.stiffness_n_per_m", KeyKind::Float),
    ("nongeometric.friction_nm", KeyKind::Float),
    ("nongeometric.friction_n", KeyKind::Float),
    ("nongeometric.gravity_m_per_s2", KeyKind::Float),
    ("nongeometric.joints.{J}.backlash_deg", KeyKind::Float),
    ("nongeometric.joints.{J}.backlash_mm", KeyKind::Float),
    (
        "nongeometric.joints.{J}.stiffness_nm_per_rad",
        KeyKind::Float,
    ),
    ("nongeometric.joints.{J}.stiffness_n_per_m", KeyKind::Float),
    ("nongeometric.joints.{J}.friction_nm", KeyKind::Float),
    ("nongeometric.links", KeyKind::Stiffness),
    ("camera.model", KeyKind::Str),
    ("camera.noise_px", KeyKind::Float),
    ("camera.point_noise_mm", KeyKind::Float),
    ("camera.baseline_mm", KeyKind::Float),
    ("camera.focal_mm", KeyKind::Float),
    ("camera.pixel_um", KeyKind::Float),
    ("camera.image_px", KeyKind::Pair),
    ("camera.distance_mm", KeyKind::Float),
    ("camera.max_angle_deg", KeyKind::Float),
    ("camera.min_disks", KeyKind::Int),
    ("camera.eccentricity_correction", KeyKind::Bool),
    ("camera.plate.rows", KeyKind::Int),
    ("camera.plate.cols", KeyKind::Int),
    ("camera.plate.pitch_mm", KeyKind::Float),
    ("camera.plate.disk_diameter_mm", KeyKind::Float),
    ("plan.samples_per_joint", KeyKind::Int),
    ("plan.test_configurations", KeyKind::Int),
    ("plan.range_fraction", KeyKind::Float),
    ("plan.test_range_fraction", KeyKind::Float),
    ("plan.move_earlier_joints", KeyKind::Bool),
    ("plan.joints.{J}.range_deg", KeyKind::Range),
    ("plan.joints.{J}.range_mm", KeyKind::Range),
    ("plan.joints.{J}.home_deg", KeyKind::Float),
    ("plan.joints.{J}.home_mm", KeyKind::Float),
    ("sweep.key", KeyKind::Str),
    ("sweep.values", KeyKind::Values),
];

const HEAD_JOINTS: &[&str] = &[
    "table_x",
    "table_y",
    "pan",
    "tilt",
    "verge_left",
    "verge_right",
];

fn special_int(rng: &mut Rng) -> toml::Value {
    use toml::Value;
    match rng.random_range(0..16) {
        0 => Value::Integer(0),
        1 => Value::Integer(1),
        2 => Value::Integer(2),
        3 => Value::Integer(3),
        4 => Value::Integer(-1),
        5 => Value::Integer(1000),
        6 => Value::Integer(100_000),
        7 => Value::Integer(1_000_000_000),
        8 => Value::Integer(1_000_000_000_000),
        9 => Value::Integer(i64::MAX),
        10 => Value::Integer(4_294_967_296),
        11 => Value::Float(1e12),
        12 => Value::Float(3.5),
        13 => Value::String("3".into()),
        14 => Value::Integer(1001),
        _ => Value::Integer(100_001),
    }
}

fn special_float(rng: &mut Rng) -> toml::Value {
    use toml::Value;
    let v = *pick(
        rng,
        &[
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            1e308,
            -1e308,
            -0.0,
            0.0,
            5e-324,
            1e-300,
            -1.0,
            1e12,
            1e9,
            1e-9,
            3e-6,
            180.0,
            90.0,
            1e6,
            0.5,
            2.0,
        ],
    );
    match rng.random_range(0..10) {
        0 => Value::Integer(if v.is_finite() { v as i64 } else { 7 }),
        1 => Value::String(format!("{v}")),
        _ => Value::Float(v),
    }
}

fn special_value(rng: &mut Rng, kind: KeyKind) -> toml::Value {
    use toml::Value;
    if chance(rng, 0.08) {
        // The wrong type.
        return match rng.random_range(0..4) {
            0 => Value::Boolean(true),
            1 => Value::String(String::new()),
            2 => Value::Array(vec![]),
            _ => Value::Table(toml::Table::new()),
        };
    }
    match kind {
        KeyKind::Int => special_int(rng),
        KeyKind::Float => special_float(rng),
        KeyKind::Str => {
            let extra = [
                "../urdf/scara.urdf",
                "../urdf/arm6.urdf",
                "../urdf/iis_head.urdf",
                "../urdf/missing.urdf",
                "plan.samples_per_joint",
                "camera.noise_px",
                "nongeometric.backlash_deg",
                "plan.joints.pan.range_deg",
                "trials",
                "plan",
                "name",
            ];
            if chance(rng, 0.3) {
                Value::String(pick(rng, &extra).to_string())
            } else {
                Value::String(pick(rng, SPECIAL_STRINGS).to_string())
            }
        }
        KeyKind::Bool => {
            if chance(rng, 0.8) {
                Value::Boolean(chance(rng, 0.5))
            } else {
                Value::String("yes".into())
            }
        }
        KeyKind::Methods => {
            let all = ["point", "pose-joint", "pose-all", "refined", "", "bogus"];
            let n = rng.random_range(0..4);
            Value::Array(
                (0..n)
                    .map(|_| Value::String(pick(rng, &all).to_string()))
                    .collect(),
            )
        }
        KeyKind::Pair => match rng.random_range(0..5) {
            0 => Value::Array(vec![Value::Integer(0), Value::Integer(0)]),
            1 => Value::Array(vec![Value::Integer(1), Value::Integer(1)]),
            2 => Value::Array(vec![Value::Integer(4_294_967_295), Value::Integer(576)]),
            3 => Value::Array(vec![Value::Integer(100_000), Value::Integer(100_000)]),
            _ => Value::Array(vec![Value::Integer(768)]),
        },
        KeyKind::Range => {
            if chance(rng, 0.5) {
                special_float(rng)
            } else {
                Value::Array(vec![special_float(rng), special_float(rng)])
            }
        }
        KeyKind::Stiffness => {
            let mut t = toml::Table::new();
            t.insert(
                "link".into(),
                Value::String(
                    pick(
                        rng,
                        &[
                            "tilt_link",
                            "verge_left_link",
                            "plate_left",
                            "base_link",
                            "nope",
                            "",
                        ],
                    )
                    .to_string(),
                ),
            );
            let k = if chance(rng, 0.5) {
                special_float(rng)
            } else {
                Value::Array(vec![
                    special_float(rng),
                    special_float(rng),
                    special_float(rng),
                ])
            };
            t.insert("stiffness_nm_per_rad".into(), k);
            Value::Array(vec![Value::Table(t)])
        }
        KeyKind::Values => {
            let n = match rng.random_range(0..10) {
                0 => 0,
                1 => 1500,
                _ => rng.random_range(1..4),
            };
            Value::Array((0..n).map(|_| special_float(rng)).collect())
        }
    }
}

/// Sets dotted `key` in `table` to `value`, creating tables on the way (or replacing a
/// non-table in the way).
fn set_dotted(table: &mut toml::Table, key: &str, value: toml::Value) {
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = table;
    for part in &parts[..parts.len() - 1] {
        let entry = cur
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if !entry.is_table() {
            *entry = toml::Value::Table(toml::Table::new());
        }
        cur = entry.as_table_mut().expect("a table");
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
}

fn remove_dotted(table: &mut toml::Table, key: &str) -> bool {
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = table;
    for part in &parts[..parts.len() - 1] {
        match cur.get_mut(*part).and_then(|v| v.as_table_mut()) {
            Some(t) => cur = t,
            None => return false,
        }
    }
    cur.remove(parts[parts.len() - 1]).is_some()
}

/// Mutates a scenario: structured key edits of its TOML table (a known key set to a special
/// value, removed, or an unknown key added), then, half of the time, text mutations.
pub fn mutate_scenario(rng: &mut Rng, base: &str) -> Mutated {
    let mut ops = Vec::new();
    let mut text = base.as_bytes().to_vec();
    let mut rewritten_base = None;
    if chance(rng, 0.55)
        && let Ok(mut table) = base.parse::<toml::Table>()
    {
        for _ in 0..rng.random_range(1..=2) {
            let (key, kind) = *pick(rng, SCENARIO_KEYS);
            let joint = if chance(rng, 0.9) {
                *pick(rng, HEAD_JOINTS)
            } else {
                *pick(rng, &["nope", "plate_left", "", "tilt_link"])
            };
            let key = key.replace("{J}", joint);
            match rng.random_range(0..10) {
                0 => {
                    if remove_dotted(&mut table, &key) {
                        ops.push(format!("key {key} removed"));
                    }
                }
                1 => {
                    set_dotted(&mut table, &format!("{key}_typo"), toml::Value::Integer(1));
                    ops.push(format!("unknown key {key}_typo = 1 added"));
                }
                _ => {
                    let value = special_value(rng, kind);
                    let shown = value.to_string();
                    set_dotted(&mut table, &key, value);
                    ops.push(format!("key {key} = {}", show(shown.as_bytes())));
                }
            }
        }
        if let Ok(t) = toml::to_string(&table) {
            text = t.into_bytes();
            rewritten_base = base
                .parse::<toml::Table>()
                .ok()
                .and_then(|b| toml::to_string(&b).ok())
                .map(String::into_bytes);
        }
    }
    if ops.is_empty() || chance(rng, 0.5) {
        let m = mutate(rng, &text, Format::Toml);
        text = m.bytes;
        ops.extend(m.ops);
    }
    Mutated {
        bytes: text,
        ops,
        rewritten_base,
    }
}

/// A short line diff of `base` against `mutated` (a longest common subsequence of lines):
/// the removed and added lines with their line numbers, capped.
pub fn diff(base: &[u8], mutated: &[u8]) -> String {
    let a: Vec<&[u8]> = base.split(|&b| b == b'\n').collect();
    let b: Vec<&[u8]> = mutated.split(|&b| b == b'\n').collect();
    // Common head and tail first, so the table stays small.
    let mut p = 0;
    while p < a.len() && p < b.len() && a[p] == b[p] {
        p += 1;
    }
    let mut s = 0;
    while s < a.len() - p && s < b.len() - p && a[a.len() - 1 - s] == b[b.len() - 1 - s] {
        s += 1;
    }
    let (ma, mb) = (&a[p..a.len() - s], &b[p..b.len() - s]);
    if ma.is_empty() && mb.is_empty() {
        return "  (no line changed)\n".to_string();
    }
    let mut lines = Vec::new();
    if ma.len() * mb.len() > 4_000_000 {
        lines.extend(ma.iter().enumerate().map(|(k, l)| (p + k + 1, '-', *l)));
        lines.extend(mb.iter().enumerate().map(|(k, l)| (p + k + 1, '+', *l)));
    } else {
        // lcs[i][j]: longest common subsequence of ma[i..] and mb[j..].
        let (n, m) = (ma.len(), mb.len());
        let mut lcs = vec![0u32; (n + 1) * (m + 1)];
        for i in (0..n).rev() {
            for j in (0..m).rev() {
                lcs[i * (m + 1) + j] = if ma[i] == mb[j] {
                    lcs[(i + 1) * (m + 1) + j + 1] + 1
                } else {
                    lcs[(i + 1) * (m + 1) + j].max(lcs[i * (m + 1) + j + 1])
                };
            }
        }
        let (mut i, mut j) = (0, 0);
        while i < n || j < m {
            if i < n && j < m && ma[i] == mb[j] {
                i += 1;
                j += 1;
            } else if i < n && (j == m || lcs[(i + 1) * (m + 1) + j] >= lcs[i * (m + 1) + j + 1]) {
                lines.push((p + i + 1, '-', ma[i]));
                i += 1;
            } else {
                lines.push((p + j + 1, '+', mb[j]));
                j += 1;
            }
        }
    }
    let cap = 12;
    let mut out = String::new();
    for (n, sign, l) in lines.iter().take(cap) {
        out.push_str(&format!("  line {n:>4} {sign} {}\n", show_line(l)));
    }
    if lines.len() > cap {
        out.push_str(&format!("  ... {} more changed lines\n", lines.len() - cap));
    }
    out
}

fn show_line(l: &[u8]) -> String {
    let s = String::from_utf8_lossy(l);
    if s.chars().count() > 160 {
        format!("{}…", s.chars().take(160).collect::<String>())
    } else {
        s.to_string()
    }
}

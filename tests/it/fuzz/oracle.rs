//! What a case ended in, and the checks that decide it: non-finite numbers in values (their
//! `Debug` text) and in written text, messages, and panics caught with their location and the
//! top frames of their backtrace.

use std::collections::HashSet;
use std::fmt::Debug;
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

/// How a case ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Kind {
    /// The entry point refused the input with an error (library: `Err`; binary: a non-zero
    /// exit with an `error: ...` message, nothing written).
    CleanError,
    /// The entry point accepted the input and everything it returned or wrote is finite and
    /// reads back.
    Success,
    Panic,
    Hang,
    /// Killed by a signal or aborted (e.g. an allocation failure).
    Crash,
    /// A success that returned or wrote a non-finite number.
    NonFinite,
    /// Anything else the rig promises not to do: output that does not read back, files written
    /// or deleted on error, user files replaced, an exit without a clean message.
    Violation,
}

impl Kind {
    pub fn is_failure(self) -> bool {
        !matches!(self, Kind::CleanError | Kind::Success)
    }

    pub fn label(self) -> &'static str {
        match self {
            Kind::CleanError => "clean error",
            Kind::Success => "success",
            Kind::Panic => "panic",
            Kind::Hang => "hang",
            Kind::Crash => "crash",
            Kind::NonFinite => "non-finite",
            Kind::Violation => "violation",
        }
    }
}

/// The end of one case.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Outcome {
    pub kind: Kind,
    /// Failures with the same class are one finding (e.g. `panic at src/x.rs:12: ...`).
    pub class: String,
    pub detail: String,
    pub backtrace: Option<String>,
    /// Non-failing observations (message quality, implausible results), as `class: detail`.
    pub notes: Vec<String>,
    /// Which stages ran and how they ended, e.g. `parse=ok`, `synth=err`.
    pub stages: Vec<String>,
}

impl Outcome {
    pub fn new(kind: Kind, class: impl Into<String>, detail: impl Into<String>) -> Outcome {
        Outcome {
            kind,
            class: class.into(),
            detail: detail.into(),
            backtrace: None,
            notes: Vec::new(),
            stages: Vec::new(),
        }
    }
}

/// A failure found by a check: the kind, its class and the detail.
#[derive(Debug, Clone)]
pub struct Failure {
    pub kind: Kind,
    pub class: String,
    pub detail: String,
}

pub fn fail(kind: Kind, class: impl Into<String>, detail: impl Into<String>) -> Failure {
    Failure {
        kind,
        class: class.into(),
        detail: detail.into(),
    }
}

fn context(text: &str, at: usize, len: usize) -> String {
    let mut lo = at.saturating_sub(50);
    while !text.is_char_boundary(lo) {
        lo -= 1;
    }
    let mut hi = (at + len + 30).min(text.len());
    while !text.is_char_boundary(hi) {
        hi += 1;
    }
    text[lo..hi].replace('\n', "⏎")
}

const UNITS: &[&str] = &[
    "", "mm", "m", "deg", "rad", "um", "urad", "px", "s", "ms", "e",
];

/// The first non-finite number written in `text` (`NaN`, `nan`, `inf`, `-inf`, `Infinity`,
/// possibly followed by a unit), with its context; `None` if there is none. Hits inside a word
/// of `names` (names taken from the input, which may themselves contain such letters) are not
/// counted.
pub fn non_finite_in_text(text: &str, names: &[String]) -> Option<String> {
    let bytes = text.as_bytes();
    for pat in ["NaN", "nan", "inf", "Inf"] {
        for (at, _) in text.match_indices(pat) {
            let before = if at == 0 { b' ' } else { bytes[at - 1] };
            if before.is_ascii_alphanumeric() || before == b'_' {
                continue;
            }
            let mut end = at + pat.len();
            if text[end..].starts_with("inity") {
                end += "inity".len();
            }
            let word_end = text[end..]
                .find(|c: char| !c.is_ascii_alphabetic())
                .map_or(text.len(), |e| end + e);
            let unit = &text[end..word_end];
            if !UNITS.contains(&unit) {
                continue;
            }
            if word_end < text.len()
                && (bytes[word_end] == b'_' || bytes[word_end].is_ascii_digit())
            {
                continue;
            }
            // The identifier around the hit, if it is a name of the input, is not a number.
            let mut id_start = at;
            while id_start > 0 && {
                let c = bytes[id_start - 1];
                c.is_ascii_alphanumeric() || c == b'_' || c == b'-'
            } {
                id_start -= 1;
            }
            let ident = &text[id_start..word_end];
            if names
                .iter()
                .any(|n| !n.is_empty() && n.contains(ident.trim_start_matches('-')))
            {
                continue;
            }
            return Some(context(text, at, word_end - at));
        }
    }
    None
}

/// `Debug` text with the contents of string literals blanked, so that names cannot look like
/// numbers.
fn blank_strings(debug: &str) -> String {
    let mut out = String::with_capacity(debug.len());
    let mut in_str = false;
    let mut escaped = false;
    for c in debug.chars() {
        if in_str {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_str = false;
                out.push('"');
            }
            continue;
        }
        if c == '"' {
            in_str = true;
        }
        out.push(c);
    }
    out
}

/// Checks that every number in `value` (read through its `Debug` text) is finite.
pub fn finite_value(what: &str, value: &impl Debug) -> Result<(), Failure> {
    let text = blank_strings(&format!("{value:?}"));
    match non_finite_in_text(&text, &[]) {
        None => Ok(()),
        Some(ctx) => Err(fail(
            Kind::NonFinite,
            format!(
                "non-finite number in {what} (field `{}`)",
                field_of(&text, &ctx)
            ),
            format!("{what}: …{ctx}…"),
        )),
    }
}

/// The name of the `Debug` field whose value holds the first non-finite number of `text` (whose
/// context is `ctx`): the last `name:` before it.
fn field_of(text: &str, ctx: &str) -> String {
    let probe = ctx.replace('⏎', "\n");
    let at = text
        .find(&probe)
        .map_or(text.len(), |i| i + probe.len().min(50));
    let before = &text[..at.min(text.len())];
    let mut field = "?";
    for (i, _) in before.match_indices(": ") {
        let head = &before[..i];
        let start = head
            .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .map_or(0, |s| s + 1);
        let name = &head[start..];
        if !name.is_empty() && name.chars().next().is_some_and(|c| c.is_ascii_lowercase()) {
            field = name;
        }
    }
    field.to_string()
}

/// The values of the numeric attributes of URDF text (all but names, references, types and
/// file names).
pub fn urdf_numeric_attributes(text: &str) -> String {
    let mut out = String::new();
    let bytes = text.as_bytes();
    let mut i = 0;
    while let Some(off) = text[i..].find("=\"") {
        let eq = i + off;
        let mut s = eq;
        while s > 0 && (bytes[s - 1].is_ascii_alphanumeric() || bytes[s - 1] == b'_') {
            s -= 1;
        }
        let attr = &text[s..eq];
        let Some(close) = text[eq + 2..].find('"') else {
            break;
        };
        let value = &text[eq + 2..eq + 2 + close];
        if !matches!(
            attr,
            "name" | "link" | "parent" | "child" | "type" | "filename" | "joint" | "version"
        ) {
            out.push_str(attr);
            out.push_str("=\"");
            out.push_str(value);
            out.push_str("\" ");
        }
        i = eq + 2 + close + 1;
    }
    out
}

/// Checks URDF text written by the rig: its numeric attributes are finite, and it reads back.
pub fn check_written_urdf(what: &str, text: &str) -> Result<rig::model::robot::Robot, Failure> {
    if let Some(ctx) = non_finite_in_text(&urdf_numeric_attributes(text), &[]) {
        return Err(fail(
            Kind::NonFinite,
            format!("non-finite number in {what}"),
            format!("{what}: …{ctx}…"),
        ));
    }
    rig::model::urdf::parse(text, what).map_err(|e| {
        fail(
            Kind::Violation,
            format!("{what} does not read back"),
            format!("{what} does not read back: {e}"),
        )
    })
}

/// Notes on an error message: numbers printed with too many digits, text repeated in one
/// cause chain.
pub fn message_notes(message: &str, input: &str) -> Vec<String> {
    let mut notes = Vec::new();
    let mut run = 0usize;
    let mut longest = 0usize;
    let mut longest_at = 0usize;
    for (i, c) in message.char_indices() {
        if c.is_ascii_digit() {
            run += 1;
            if run > longest {
                longest = run;
                longest_at = i + 1 - run;
            }
        } else {
            run = 0;
        }
    }
    if longest > 24 {
        let digits = &message[longest_at..longest_at + longest];
        if !input.contains(digits) {
            notes.push(format!(
                "message prints a {longest}-digit number: {}",
                short(message, 200)
            ));
        }
    }
    let parts: Vec<&str> = message.split(": ").map(str::trim).collect();
    let mut seen = HashSet::new();
    for p in &parts {
        if p.len() >= 16 && !seen.insert(*p) {
            notes.push(format!("message repeats itself: {}", short(message, 200)));
            break;
        }
    }
    notes
}

pub fn short(s: &str, n: usize) -> String {
    let s = s.replace('\n', "⏎");
    if s.chars().count() > n {
        format!("{}…", s.chars().take(n).collect::<String>())
    } else {
        s
    }
}

// ---------------------------------------------------------------------------------------------
// Panics in the worker process.

/// A panic caught in the current case.
#[derive(Debug, Clone)]
pub struct PanicRecord {
    pub message: String,
    pub location: String,
    pub backtrace: Option<String>,
}

static PANIC: Mutex<Option<PanicRecord>> = Mutex::new(None);
static SEEN_LOCATIONS: Mutex<Option<HashSet<String>>> = Mutex::new(None);

/// Installs a panic hook that records the first panic of a case (message, location and, the
/// first time a location is seen, the top frames of the backtrace) instead of printing it.
/// Only for the worker process, which runs nothing else.
pub fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let message = if let Some(s) = info.payload().downcast_ref::<&str>() {
            s.to_string()
        } else if let Some(s) = info.payload().downcast_ref::<String>() {
            s.clone()
        } else {
            "(non-string payload)".to_string()
        };
        let location = info.location().map_or("?".to_string(), |l| {
            short_location(&format!("{}:{}", l.file(), l.line()))
        });
        let mut slot = PANIC.lock().unwrap_or_else(|e| e.into_inner());
        if slot.is_some() {
            return;
        }
        let first = SEEN_LOCATIONS
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get_or_insert_with(HashSet::new)
            .insert(location.clone());
        let backtrace =
            first.then(|| top_frames(&std::backtrace::Backtrace::force_capture().to_string()));
        *slot = Some(PanicRecord {
            message,
            location,
            backtrace,
        });
    }));
}

/// Takes the panic recorded since the last call.
pub fn take_panic() -> Option<PanicRecord> {
    PANIC.lock().unwrap_or_else(|e| e.into_inner()).take()
}

/// The frames of a backtrace below the panic machinery and above the fuzz harness: the
/// function names and their `at file:line` lines.
pub fn top_frames(backtrace: &str) -> String {
    let lines: Vec<&str> = backtrace.lines().collect();
    // Frames are `N: name` followed by an optional `at path:line:col`.
    let mut frames: Vec<(String, Option<String>)> = Vec::new();
    for l in &lines {
        let t = l.trim();
        if let Some(at) = t.strip_prefix("at ") {
            if let Some(last) = frames.last_mut() {
                last.1 = Some(at.to_string());
            }
        } else if let Some((n, name)) = t.split_once(": ")
            && n.chars().all(|c| c.is_ascii_digit())
        {
            frames.push((name.to_string(), None));
        }
    }
    let machinery = |name: &str| {
        name.starts_with("std::")
            || name.starts_with("core::")
            || name.starts_with("alloc::")
            || name.starts_with("rust_begin_unwind")
            || name.starts_with("__rust")
            || name.starts_with("<alloc::")
            || name.starts_with("<core::")
            || name.starts_with("<std::")
            || name.contains("panic_hook")
            || name.contains("install_panic_hook")
    };
    let harness = |name: &str| name.starts_with("it::fuzz::") || name.starts_with("it::");
    let mut out = Vec::new();
    let mut leading = true;
    for (name, at) in &frames {
        if leading && (machinery(name) || name.contains("it::fuzz::oracle")) {
            continue;
        }
        leading = false;
        if harness(name) {
            out.push(format!("    {name}"));
            break;
        }
        let at = at
            .as_deref()
            .map(|a| {
                // Paths relative to the crate or the registry.
                let a = a.rsplit_once("/src/").map_or(a.to_string(), |(pre, post)| {
                    let krate = pre.rsplit('/').next().unwrap_or("");
                    format!("{krate}/src/{post}")
                });
                format!(" at {a}")
            })
            .unwrap_or_default();
        out.push(format!("    {name}{at}"));
        if out.len() >= 12 {
            break;
        }
    }
    out.join("\n")
}

/// A source location made short: the crate's own `src/...`, a dependency's
/// `name-version/src/...`, the standard library's `std/src/...`.
pub fn short_location(location: &str) -> String {
    if let Some(i) = location.find("/library/") {
        return location[i + "/library/".len()..].to_string();
    }
    if let Some(i) = location.find("/registry/src/") {
        let rest = &location[i + "/registry/src/".len()..];
        return rest.split_once('/').map_or(rest, |(_, r)| r).to_string();
    }
    location.to_string()
}

/// A panic's message with numbers replaced by `#`, for grouping.
pub fn normalise(message: &str) -> String {
    let mut out = String::new();
    let mut in_num = false;
    for c in message.chars() {
        if c.is_ascii_digit() {
            if !in_num {
                out.push('#');
            }
            in_num = true;
        } else {
            in_num = in_num && (c == '.' || c == 'e' || c == '-');
            if !in_num {
                out.push(c);
            }
        }
    }
    short(&out, 90)
}

// ---------------------------------------------------------------------------------------------
// Files written by the rig.

/// Checks one file the rig wrote: measurement CSVs (known by their header, whatever the file's
/// name) read back with the rig's reader (for
/// `robot`), URDFs read back, JSON parses (a CPC model reads back into its type), every text
/// is free of non-finite numbers. Returns notes (JSON `null`s, which serde writes for NaN but
/// also for absent values).
pub fn check_file(
    path: &std::path::Path,
    robot: Option<&rig::model::robot::Robot>,
    names: &[String],
) -> Result<Vec<String>, Failure> {
    let shown = path.file_name().map_or(path.display().to_string(), |f| {
        f.to_string_lossy().to_string()
    });
    let bytes = std::fs::read(path).map_err(|e| {
        fail(
            Kind::Violation,
            format!("written file {shown} cannot be read"),
            format!("{}: {e}", path.display()),
        )
    })?;
    let text = String::from_utf8_lossy(&bytes).to_string();
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let notes = Vec::new();
    let class_name = generic_name(&shown);
    match ext {
        // rig identify's residuals: rows of a measurement file's keys and numbers, every one finite.
        _ if shown == "residuals.csv" => {
            let bad = (text.lines().skip(1))
                .flat_map(|l| l.split(',').skip(3))
                .find(|v| v.parse::<f64>().is_ok_and(|x| !x.is_finite()) || v.contains("NaN"));
            if let Some(v) = bad {
                return Err(fail(
                    Kind::NonFinite,
                    format!("written {class_name} holds a non-finite number"),
                    format!("{shown}: {v}"),
                ));
            }
        }
        _ if text.starts_with("group,sample,end") && robot.is_some() => {
            let robot = robot.expect("checked");
            let read = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                rig::measure::measurement::MeasurementSet::from_reader(
                    bytes.as_slice(),
                    &shown,
                    robot,
                )
            }));
            match read {
                Ok(Ok(set)) => finite_value(&format!("written {class_name}"), &set)?,
                Ok(Err(e)) => {
                    let message = e.to_string();
                    let (kind, what) = if message.contains("not finite") {
                        (Kind::NonFinite, "holds a non-finite number")
                    } else {
                        (Kind::Violation, "does not read back")
                    };
                    return Err(fail(
                        kind,
                        format!("written {class_name} {what}"),
                        format!("{shown} does not read back: {message}"),
                    ));
                }
                Err(_) => {
                    return Err(fail(
                        Kind::Panic,
                        format!("reading back written {class_name} panics"),
                        format!("{shown}: MeasurementSet::from_reader panicked"),
                    ));
                }
            }
        }
        _ if text.starts_with("group,sample,end") => {}
        "urdf" => {
            check_written_urdf(&format!("written {class_name}"), &text)?;
        }
        "json" => {
            let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
                fail(
                    Kind::Violation,
                    format!("written {class_name} is not JSON"),
                    format!("{shown}: {e}"),
                )
            })?;
            if let Some(model) = value.get("model")
                && shown == "model.json"
                && serde_json::from_value::<rig::model::cpc::CpcModel>(model.clone()).is_err()
            {
                return Err(fail(
                    Kind::NonFinite,
                    "model.json: the model does not read back (null for a NaN?)",
                    format!("{shown}: 'model' does not deserialize into CpcModel"),
                ));
            }
            // serde writes NaN as `null`, as it writes absent values: nulls are not told
            // apart here; the library cases check the same values before they are written.
        }
        "toml" => {
            let value: toml::Table = text.parse().map_err(|e| {
                fail(
                    Kind::Violation,
                    format!("written {class_name} is not TOML"),
                    format!("{shown}: {e}"),
                )
            })?;
            finite_value(&format!("written {class_name}"), &value)?;
        }
        _ => {}
    }
    if (ext != "urdf" || text.starts_with("group,sample,end"))
        && let Some(ctx) = non_finite_in_text(&text, names)
    {
        return Err(fail(
            Kind::NonFinite,
            format!("non-finite number in written {class_name}"),
            format!("{shown}: …{ctx}…"),
        ));
    }
    Ok(notes)
}

/// A file name with digits replaced, for grouping (`trial003.csv` -> `trial#.csv`).
pub fn generic_name(name: &str) -> String {
    // Temporary names end in random characters.
    for prefix in [".rig-report-", ".rig-old-", ".tmp"] {
        if let Some(i) = name.find(prefix) {
            let rest = &name[i + prefix.len()..];
            let end = rest.find('/').unwrap_or(rest.len());
            return format!("{}{prefix}*{}", &name[..i], &rest[end..]);
        }
    }
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_digit() {
            if !out.ends_with('#') {
                out.push('#');
            }
        } else {
            out.push(c);
        }
    }
    out
}

/// Visits every entry under `dir` (not `dir` itself), descending into each directory, with
/// whether it is a directory (`None`: its type could not be read). Folders that cannot be read
/// are passed over.
pub fn walk(dir: &std::path::Path, mut visit: impl FnMut(&std::path::Path, Option<bool>)) {
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            let is_dir = e.file_type().ok().map(|t| t.is_dir());
            visit(&p, is_dir);
            if is_dir == Some(true) {
                stack.push(p);
            }
        }
    }
}

/// Every file under `dir`, recursively, sorted.
pub fn files_under(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    walk(dir, |p, is_dir| {
        if is_dir == Some(false) {
            out.push(p.to_path_buf());
        }
    });
    out.sort();
    out
}

/// The names an input file gives (which may contain letters like `nan` or `inf` without being
/// numbers): URDF name and reference attributes, TOML strings, the group and end columns of a
/// CSV.
pub fn input_names(file_name: &str, bytes: &[u8]) -> Vec<String> {
    let text = String::from_utf8_lossy(bytes);
    if file_name.ends_with(".urdf") {
        let mut out = Vec::new();
        for attr in ["name=\"", "link=\"", "parent=\"", "child=\"", "joint=\""] {
            for (i, _) in text.match_indices(attr) {
                let rest = &text[i + attr.len()..];
                if let Some(end) = rest.find('"') {
                    out.push(rest[..end].to_string());
                }
            }
        }
        out
    } else if file_name.ends_with(".csv") {
        text.lines()
            .flat_map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                [f.first(), f.get(2)]
                    .into_iter()
                    .flatten()
                    .map(|s| s.trim().to_string())
                    .collect::<Vec<_>>()
            })
            .collect()
    } else {
        crate::fuzz::mutate::quoted_spans(text.as_bytes())
            .into_iter()
            .map(|(a, b)| text[a..b].to_string())
            .collect()
    }
}

/// The joint and link names in flag values (`--q NAME=V,...`, `--compliance LINK=K`).
pub fn arg_names(args: &[String]) -> Vec<String> {
    args.iter()
        .filter(|a| a.contains('='))
        .flat_map(|a| {
            a.split(',')
                .filter_map(|i| i.split_once('=').map(|(n, _)| n.trim().to_string()))
        })
        .collect()
}

//! The documentation against the files it names.
//!
//! * Every relative link (`[text](target)`, outside code) in README.md, scenarios/, docs/ and
//!   examples/ resolves to a file or folder of the crate, and a `#anchor` to a heading of that
//!   file (its GitHub slug: lower case, punctuation dropped, spaces as `-`, `-1`, `-2` for
//!   repeats).
//! * Every code name docs/MATH.md and ARCHITECTURE.md cite resolves to src/. A code name is a
//!   token inside a code span or a fenced block that is a path of two or more identifiers joined
//!   by `::` (an optional `rig::` or `crate::` in front), or a `src/` path. A path starting in
//!   lower case is `module::...::item::member`: the longest leading part that is the tail of a
//!   module's path (`identify::fit` or just `fit`; src/a/b.rs, src/a/b/mod.rs or the modules of
//!   src/bin/rig/), then an item defined in that module's files (its file and the files of its
//!   folder: `fn`, `struct`, `enum`, `const`, `static`, `type`, `trait`, `mod`, `union`, or a name
//!   a `pub use` brings in), then members of that item as below. A path starting in upper case is
//!   `Type::member...`: each member is a `fn`, `const` or `type`, a field or an enum variant in a
//!   file that defines or implements the type. A `src/` path names an existing file or folder.
//!   Each unresolved name is reported with its file and line, so that a module that moved shows
//!   every stale citation at once.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use crate::common::{self, crate_path};

// ---- Markdown ---------------------------------------------------------------------------------

/// Whether a line opens or closes a fenced code block (``` or ~~~, indented or not).
fn is_fence(line: &str) -> bool {
    let t = line.trim_start();
    t.starts_with("```") || t.starts_with("~~~")
}

/// A Markdown text taken apart: the prose with its code spans blanked (so that links in code are
/// not links), the code spans and the lines of fenced blocks with their line numbers (1-based),
/// and the headings.
struct Markdown {
    prose: String,
    spans: Vec<(usize, String)>,
    fenced: Vec<(usize, String)>,
    headings: Vec<String>,
}

impl Markdown {
    fn parse(text: &str) -> Markdown {
        let mut prose_lines = Vec::new();
        let mut fenced = Vec::new();
        let mut headings = Vec::new();
        let mut in_fence = false;
        for (i, line) in text.lines().enumerate() {
            if is_fence(line) {
                in_fence = !in_fence;
                prose_lines.push(String::new());
            } else if in_fence {
                fenced.push((i + 1, line.to_string()));
                prose_lines.push(String::new());
            } else {
                if let Some(h) = heading(line) {
                    headings.push(h);
                }
                prose_lines.push(line.to_string());
            }
        }
        let (prose, spans) = blank_code_spans(&prose_lines);
        Markdown {
            prose,
            spans,
            fenced,
            headings,
        }
    }

    /// The anchors of the headings, as GitHub makes them.
    fn anchors(&self) -> BTreeSet<String> {
        let mut seen = BTreeMap::<String, usize>::new();
        let mut anchors = BTreeSet::new();
        for h in &self.headings {
            let base = slug(h);
            let n = seen.entry(base.clone()).or_insert(0);
            anchors.insert(if *n == 0 { base } else { format!("{base}-{n}") });
            *n += 1;
        }
        anchors
    }

    /// Every link target in the prose, with its line.
    fn links(&self) -> Vec<(usize, String)> {
        let mut links = Vec::new();
        for (i, line) in self.prose.lines().enumerate() {
            let mut rest = line;
            while let Some(at) = rest.find("](") {
                let after = &rest[at + 2..];
                let Some(end) = after.find(')') else { break };
                let target = after[..end].split_whitespace().next().unwrap_or("");
                links.push((i + 1, target.to_string()));
                rest = &after[end..];
            }
        }
        links
    }
}

/// The text of an ATX heading (`## Text`), without its marks.
fn heading(line: &str) -> Option<String> {
    let hashes = line.len() - line.trim_start_matches('#').len();
    let rest = &line[hashes..];
    if !(1..=6).contains(&hashes) || !(rest.starts_with(' ') || rest.is_empty()) {
        return None;
    }
    Some(rest.trim().trim_end_matches('#').trim().to_string())
}

/// GitHub's anchor of a heading: lower case, every character but letters, digits, spaces, `-`
/// and `_` dropped, spaces as `-`.
fn slug(heading: &str) -> String {
    // A link in a heading counts by its text only.
    let mut text = String::new();
    let mut rest = heading;
    while let Some(open) = rest.find('[') {
        let Some(mid) = rest[open..].find("](") else {
            break;
        };
        let Some(close) = rest[open + mid..].find(')') else {
            break;
        };
        text.push_str(&rest[..open]);
        text.push_str(&rest[open + 1..open + mid]);
        rest = &rest[open + mid + close + 1..];
    }
    text.push_str(rest);
    text.to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The prose with every code span's text (and backticks) replaced by spaces, line breaks kept,
/// and the spans' texts with the line each starts on. A span closes at the next run of as many
/// backticks within its paragraph; an unmatched run is text.
fn blank_code_spans(lines: &[String]) -> (String, Vec<(usize, String)>) {
    let mut out = String::new();
    let mut spans = Vec::new();
    let mut start = 0;
    while start < lines.len() {
        // One paragraph: lines up to the next blank one.
        let mut end = start;
        while end < lines.len() && !lines[end].trim().is_empty() {
            end += 1;
        }
        let end = end.max(start + 1);
        let paragraph = lines[start..end].join("\n");
        out.push_str(&blank_paragraph(&paragraph, start + 1, &mut spans));
        out.push('\n');
        start = end;
    }
    (out, spans)
}

fn blank_paragraph(text: &str, first_line: usize, spans: &mut Vec<(usize, String)>) -> String {
    let chars: Vec<char> = text.chars().collect();
    let run_at = |i: usize| chars[i..].iter().take_while(|&&c| c == '`').count();
    let blank = |c: char| if c == '\n' { '\n' } else { ' ' };
    let mut out = String::new();
    let mut i = 0;
    while i < chars.len() {
        if chars[i] != '`' {
            out.push(chars[i]);
            i += 1;
            continue;
        }
        let n = run_at(i);
        let mut j = i + n;
        let close = loop {
            if j >= chars.len() {
                break None;
            }
            if chars[j] == '`' {
                let m = run_at(j);
                if m == n {
                    break Some(j);
                }
                j += m;
            } else {
                j += 1;
            }
        };
        match close {
            Some(j) => {
                let line = first_line + chars[..i].iter().filter(|&&c| c == '\n').count();
                spans.push((line, chars[i + n..j].iter().collect()));
                out.extend(chars[i..j + n].iter().map(|&c| blank(c)));
                i = j + n;
            }
            None => {
                out.extend(&chars[i..i + n]);
                i += n;
            }
        }
    }
    out
}

// ---- Links --------------------------------------------------------------------------------------

/// The broken links of `text`, the Markdown file `file` (relative to the crate), each as
/// `file:line: target: why`.
fn broken_links(file: &str, text: &str) -> Vec<String> {
    let doc = Markdown::parse(text);
    let here = Path::new(file).parent().unwrap_or(Path::new(""));
    let mut broken = Vec::new();
    for (line, target) in doc.links() {
        if target.contains("://") || target.starts_with("mailto:") {
            continue;
        }
        let (path, anchor) = target.split_once('#').unwrap_or((&target, ""));
        let resolved = if path.is_empty() {
            PathBuf::from(file)
        } else {
            common::normalise_path(&here.join(path))
        };
        let on_disk = crate_path(&resolved.to_string_lossy());
        let why = if target.is_empty() {
            Some("an empty link".to_string())
        } else if !path.is_empty() && !on_disk.exists() {
            Some(format!("no file {}", resolved.display()))
        } else if anchor.is_empty() {
            None
        } else if on_disk.is_dir() {
            Some(format!(
                "{} is a folder, it has no heading",
                resolved.display()
            ))
        } else {
            let heads = if path.is_empty() {
                doc.anchors()
            } else {
                Markdown::parse(&std::fs::read_to_string(&on_disk).unwrap()).anchors()
            };
            (!heads.contains(anchor))
                .then(|| format!("no heading '#{anchor}' in {}", resolved.display()))
        };
        if let Some(why) = why {
            broken.push(format!("{file}:{line}: ({target}): {why}"));
        }
    }
    broken
}

/// The Markdown files of the user documentation, relative to the crate.
fn documentation() -> Vec<String> {
    fn walk(dir: &Path, rel: &str, out: &mut Vec<String>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let entry = entry.unwrap();
            let name = format!("{rel}/{}", entry.file_name().to_string_lossy());
            if entry.file_type().unwrap().is_dir() {
                walk(&entry.path(), &name, out);
            } else if name.ends_with(".md") {
                out.push(name);
            }
        }
    }
    let mut files = vec!["README.md".to_string(), "ARCHITECTURE.md".to_string()];
    walk(&crate_path("docs"), "docs", &mut files);
    walk(&crate_path("scenarios"), "scenarios", &mut files);
    walk(&crate_path("examples"), "examples", &mut files);
    files.sort();
    files
}

#[test]
fn every_relative_link_in_the_documentation_resolves() {
    let files = documentation();
    assert!(
        files.iter().any(|f| f.starts_with("docs/guide/")),
        "{files:?}"
    );
    let mut checked = 0;
    let mut broken = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(crate_path(file)).unwrap();
        checked += Markdown::parse(&text).links().len();
        broken.extend(broken_links(file, &text));
    }
    // The README and the guide link to each other throughout: far fewer links found means the
    // links are no longer being found, not that they are all fine.
    assert!(checked > 100, "only {checked} links found in {files:?}");
    assert!(
        broken.is_empty(),
        "{} broken links:\n{}",
        broken.len(),
        broken.join("\n")
    );
}

#[test]
fn a_broken_link_or_anchor_is_reported_and_links_in_code_are_not_links() {
    let sample = "\
# The sample

[a page](scenario.md), [a heading](refusals.md#a-stop-is-clean), [here](#the-sample),
[a folder](../../src/), [the web](https://example.com/x.md), [`code` in
the text](design.md)
[missing](nowhere.md) and [a wrong heading](scenario.md#no-such-heading) and
[a heading of a folder](../guide#x) but not `[in code](gone.md)` nor ``[`in` code](gone.md)``

```text
[fenced](gone.md)
```
";
    let broken = broken_links("docs/guide/sample.md", sample);
    assert_eq!(broken.len(), 3, "{broken:#?}");
    assert!(
        broken[0]
            .starts_with("docs/guide/sample.md:6: (nowhere.md): no file docs/guide/nowhere.md"),
        "{}",
        broken[0]
    );
    assert!(
        broken[1].contains("no heading '#no-such-heading' in docs/guide/scenario.md"),
        "{}",
        broken[1]
    );
    assert!(
        broken[2].starts_with("docs/guide/sample.md:7: (../guide#x): docs/guide is a folder"),
        "{}",
        broken[2]
    );
}

#[test]
fn anchors_are_githubs() {
    assert_eq!(
        slug("`rig scenario`: the whole rig"),
        "rig-scenario-the-whole-rig"
    );
    assert_eq!(
        slug("8. The Cramér–Rao bound of a plan"),
        "8-the-cramérrao-bound-of-a-plan"
    );
    assert_eq!(
        slug("`[[expect]]`: expectations (regression tests)"),
        "expect-expectations-regression-tests"
    );
    assert_eq!(slug("A [linked](x.md) heading_1"), "a-linked-heading_1");
    let doc = Markdown::parse("# Twice\n## Twice\n```\n# not a heading\n```\n#nor this\n### Twice");
    let expected: BTreeSet<String> = ["twice", "twice-1", "twice-2"].map(String::from).into();
    assert_eq!(doc.anchors(), expected);
}

// ---- Code names ---------------------------------------------------------------------------------

/// Placeholders that describe the naming convention (docs/MATH.md's preamble), not code.
const PLACEHOLDERS: &[&str] = &["module::function", "module::Type::method"];

fn is_ident(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// The code names in a piece of code (a span's text or a fenced line): `a::b...` paths of
/// identifiers and `src/` paths.
fn names_in(code: &str) -> Vec<String> {
    let mut names = Vec::new();
    let token_char = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == ':';
    for token in code.split(|c: char| !token_char(c)) {
        let token = token.trim_matches(':');
        let path = token
            .strip_prefix("rig::")
            .or(token.strip_prefix("crate::"));
        let path = path.unwrap_or(token);
        if path.contains("::") && path.split("::").all(is_ident) {
            names.push(path.to_string());
        }
    }
    let path_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '.' | '-');
    for token in code.split(|c: char| !path_char(c)) {
        if token.starts_with("src/") {
            names.push(token.trim_end_matches('.').to_string());
        }
    }
    names
}

/// The code names a Markdown file cites, with their lines.
fn cited_names(text: &str) -> Vec<(usize, String)> {
    let doc = Markdown::parse(text);
    let mut names = Vec::new();
    for (line, code) in doc.spans.iter().chain(&doc.fenced) {
        // A span may run over lines: count the line its name is on.
        for (k, part) in code.split('\n').enumerate() {
            names.extend(names_in(part).into_iter().map(|n| (line + k, n)));
        }
    }
    names.retain(|(_, n)| !PLACEHOLDERS.contains(&n.as_str()));
    names.sort();
    names.dedup();
    names
}

/// The crate's source, read once: every module's path and text.
struct Source {
    /// Module path (`["identify", "fit"]`; the binary's `["(bin)", "scenario"]`) → the text of
    /// its file.
    modules: BTreeMap<Vec<String>, String>,
    /// Every source file's text.
    files: Vec<String>,
    /// Crates the code uses from outside.
    external: BTreeSet<String>,
}

impl Source {
    fn read() -> Source {
        fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
            for entry in std::fs::read_dir(dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    walk(&path, out);
                } else if path.extension().is_some_and(|e| e == "rs") {
                    out.push(path);
                }
            }
        }
        let src = crate_path("src");
        let mut paths = Vec::new();
        walk(&src, &mut paths);
        paths.sort();
        let mut modules = BTreeMap::new();
        let mut files = Vec::new();
        for path in &paths {
            // The binary's modules under a root of their own, which no citation can name.
            let rel = path.strip_prefix(&src).unwrap();
            let (root, rel) = match rel.strip_prefix("bin/rig") {
                Ok(rel) => (vec!["(bin)".to_string()], rel),
                Err(_) => (vec![], rel),
            };
            let mut segments: Vec<String> = root;
            segments.extend(
                rel.with_extension("")
                    .iter()
                    .map(|s| s.to_string_lossy().into_owned()),
            );
            if matches!(
                segments.last().map(String::as_str),
                Some("mod" | "lib" | "main")
            ) {
                segments.pop();
            }
            let text = std::fs::read_to_string(path).unwrap();
            files.push(text.clone());
            modules.insert(segments, text);
        }
        let mut external: BTreeSet<String> = ["std", "core", "alloc"].map(String::from).into();
        let manifest = std::fs::read_to_string(crate_path("Cargo.toml")).unwrap();
        let mut in_dependencies = false;
        for line in manifest.lines() {
            if line.starts_with('[') {
                in_dependencies = line.contains("dependencies]");
            } else if in_dependencies && let Some((name, _)) = line.split_once('=') {
                external.insert(name.trim().replace('-', "_"));
            }
        }
        Source {
            modules,
            files,
            external,
        }
    }

    /// Why `name` does not resolve, or `None` when it does.
    fn unresolved(&self, name: &str) -> Option<String> {
        if let Some(rel) = name.strip_prefix("src/") {
            let exists = crate_path("src").join(rel).exists();
            return (!exists).then(|| "no such file or folder".to_string());
        }
        let segments: Vec<&str> = name.split("::").collect();
        if segments[0].starts_with(|c: char| c.is_ascii_uppercase()) {
            return (!self.type_has(segments[0], &segments[1..]))
                .then(|| format!("no type `{}` with these members", segments[0]));
        }
        let mut module_found = false;
        for k in (1..=segments.len()).rev() {
            let head: Vec<String> = segments[..k].iter().map(|s| s.to_string()).collect();
            for path in self.modules.keys().filter(|p| p.ends_with(&head)) {
                module_found = true;
                if k == segments.len() {
                    return None; // the name is the module's
                }
                let (item, members) = (segments[k], &segments[k + 1..]);
                if self.module_has(path, item, 0)
                    && (members.is_empty() || self.type_has(item, members))
                {
                    return None;
                }
            }
        }
        if !module_found && self.external.contains(segments[0]) {
            return None;
        }
        Some(if module_found {
            "its module has no such item".to_string()
        } else {
            format!("no module `{}`", segments[0])
        })
    }

    /// Whether the module at `path` defines `item`, brings it in by name with a `pub use`, or
    /// through a `pub use sub::*` of a module of the crate that has it.
    fn module_has(&self, path: &[String], item: &str, depth: usize) -> bool {
        let Some(text) = self.modules.get(path) else {
            return false;
        };
        if defines(text, item) {
            return true;
        }
        depth < 4
            && glob_imports(text).iter().any(|glob| {
                let mut from: Vec<String> = glob.split("::").map(String::from).collect();
                match from[0].as_str() {
                    "crate" => {
                        from.remove(0);
                    }
                    "self" => {
                        from.splice(0..1, path.iter().cloned());
                    }
                    "super" => {
                        from.splice(0..1, path[..path.len().saturating_sub(1)].iter().cloned());
                    }
                    _ => from.splice(0..0, path.iter().cloned()).for_each(drop),
                }
                self.module_has(&from, item, depth + 1)
            })
    }

    /// Whether the type `ty` has the chain of `members` (each looked up in the files that define
    /// or implement `ty`).
    fn type_has(&self, ty: &str, members: &[&str]) -> bool {
        let files: Vec<&String> = (self.files.iter())
            .filter(|t| defines(t, ty) || implements(t, ty))
            .collect();
        !files.is_empty()
            && members
                .iter()
                .all(|m| files.iter().any(|t| has_member(t, m)))
    }
}

/// The `pub use` statements of `text`, each as its text up to the `;`.
fn pub_uses(text: &str) -> Vec<&str> {
    let mut uses = Vec::new();
    for (at, _) in text.match_indices("pub") {
        // `pub use` or `pub(crate) use`.
        let rest = &text[at + 3..];
        let rest = if rest.starts_with('(') {
            &rest[rest.find(')').map_or(0, |e| e + 1)..]
        } else {
            rest
        };
        if let Some(statement) = rest.trim_start().strip_prefix("use ") {
            uses.push(&statement[..statement.find(';').unwrap_or(statement.len())]);
        }
    }
    uses
}

/// The modules `text` re-exports whole (`pub use sub::*;`).
fn glob_imports(text: &str) -> Vec<String> {
    (pub_uses(text).into_iter())
        .filter_map(|u| u.trim().strip_suffix("::*"))
        .map(String::from)
        .collect()
}

/// The identifiers of a source text, in order.
fn words(text: &str) -> impl Iterator<Item = &str> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '!'))
        .filter(|w| !w.is_empty())
}

/// Whether `text` defines the item `name`, or brings it in with a `pub use`.
fn defines(text: &str, name: &str) -> bool {
    const KEYWORDS: &[&str] = &[
        "fn",
        "struct",
        "enum",
        "const",
        "static",
        "type",
        "trait",
        "mod",
        "union",
        "macro_rules!",
    ];
    let mut previous = "";
    for w in words(text) {
        if w == name && KEYWORDS.contains(&previous) {
            return true;
        }
        previous = w;
    }
    pub_uses(text)
        .into_iter()
        .any(|u| words(u).any(|w| w == name))
}

/// Whether `text` has an `impl` block for the type `ty` (`impl Ty`, `impl<T> Trait for Ty<T>`).
fn implements(text: &str, ty: &str) -> bool {
    text.match_indices("impl").any(|(at, _)| {
        let before = text[..at].chars().next_back();
        let header = &text[at + 4..];
        let header = &header[..header.find(['{', ';']).unwrap_or(header.len())];
        !before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_')
            && header.starts_with([' ', '<'])
            && words(header).any(|w| w == ty)
    })
}

/// Whether `text` has `name` as a member: a `fn`, `const` or `type`, or a field (`name:`) or
/// an enum variant (`Name,`, `Name(`, `Name {`) opening a line.
fn has_member(text: &str, name: &str) -> bool {
    let mut previous = "";
    for w in words(text) {
        if w == name && matches!(previous, "fn" | "const" | "type") {
            return true;
        }
        previous = w;
    }
    text.lines().any(|line| {
        let line = line.trim_start();
        let line = line
            .strip_prefix("pub(crate) ")
            .or(line.strip_prefix("pub "))
            .unwrap_or(line);
        let Some(after) = line.strip_prefix(name) else {
            return false;
        };
        let after = after.trim_start();
        (after.starts_with(':') && !after.starts_with("::"))
            || after.is_empty()
            || after.starts_with([',', '(', '{', '='])
    })
}

#[test]
fn every_code_name_math_and_architecture_cite_is_in_the_source() {
    let source = Source::read();
    let mut cited = 0;
    let mut stale = Vec::new();
    for file in ["docs/MATH.md", "ARCHITECTURE.md"] {
        let text = std::fs::read_to_string(crate_path(file)).unwrap();
        for (line, name) in cited_names(&text) {
            cited += 1;
            if let Some(why) = source.unresolved(&name) {
                stale.push(format!("{file}:{line}: `{name}`: {why}"));
            }
        }
    }
    assert!(
        cited > 150,
        "only {cited} code names found: are they still being found?"
    );
    assert!(
        stale.is_empty(),
        "{} code names cited that are not in src/ (moved or renamed? cite the new name):\n{}",
        stale.len(),
        stale.join("\n")
    );
}

#[test]
fn a_stale_code_name_is_reported() {
    let source = Source::read();
    // Resolved: a module, an item by its module's full path or the tail of it, a method, a
    // variant, a field, a re-export, a `src/` path, a name from outside the crate.
    for name in [
        "measure::placement",
        "measure::placement::facing",
        "fit::fit_circle",
        "identify::fit::fit_circle",
        "cpc::CpcModel::to_robot",
        "physics::PhysicsError::BacklashUnresolved",
        "SimSettings::warm_start",
        "src/identify/fit.rs",
        "src/bin/rig/",
        "std::f64::consts::PI",
    ] {
        assert_eq!(source.unresolved(name), None, "{name}");
    }
    // Not resolved: a renamed item, a module that does not exist, a method the type lacks, a
    // missing file.
    for name in [
        "observe::facing_the_rig",
        "measure::facing",
        "nowhere::fit_circle",
        "cpc::CpcModel::to_nothing",
        "CpcModel::to_nothing",
        "src/identify/nowhere.rs",
    ] {
        assert!(source.unresolved(name).is_some(), "{name} resolves");
    }
    let cited = cited_names(
        "see `observe::facing_the_rig` and\n```\nx = f(q)   (fit::fit_line)\n```\nbut not fit::fit_circle, and `module::function`\n",
    );
    assert_eq!(
        cited,
        [
            (1, "observe::facing_the_rig".to_string()),
            (3, "fit::fit_line".to_string())
        ]
    );
}

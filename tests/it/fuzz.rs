//! The fuzz suite: seeded mutations of the shipped inputs, fed to the library's entry points
//! and to the `rig` binary, each case bounded in time. Every case must end in a clean error or
//! in a success whose outputs are all finite and read back; a panic, a hang, a crash, a
//! non-finite output or a broken promise (files written on error, user files replaced, output
//! that does not read back) fails the test.
//!
//! What is mutated (`fuzz::mutate`): the shipped URDFs (`urdf/*.urdf`), measurement CSVs made
//! in-test with `rig::experiment::synth::synthesize` and `MeasurementSet::write_csv` (kinematic and camera
//! data of the head, the SCARA and the arm), and the scenario files (`scenarios/*.toml`, plus
//! three that use the keys the shipped ones leave out): byte flips, dropped, duplicated, swapped
//! and moved lines, truncation, garbage and repeated documents, numbers swapped for `NaN`, `inf`,
//! `-inf`, `1e308`, `-0`, `1e-400`, huge integers (`18446744073709551615`, `1e12`), negatives and
//! empty strings, names swapped for reserved and hostile words, CSV columns and header rewritten,
//! TOML keys set to special values or the wrong type; the binary's flag values; and real shard
//! reports' `shard.json` and `outcomes.json`, edited as JSON (numbers set to special values,
//! strings, arrays and keys changed) with the hash of the outcomes updated so that the edit
//! gets past it.
//!
//! Targets:
//! * `urdf`, `csv`, `scenario`: the library (`fuzz::library` says which calls), run in worker
//!   processes (`fuzz::worker`) so that a hang (more than [`LIB_TIMEOUT`] for one case) or an
//!   abort ends only the worker;
//! * `bin`: the binary (`fuzz::binary`), `identify`, `synth`, `sim`, `scenario` and `design`, each
//!   with one mutated file or flag (or stdout on `/dev/full` or a closed pipe), run in a fresh
//!   sandbox holding files of the user that must survive, killed after [`BIN_TIMEOUT`];
//! * `shard`: `rig merge` of two edited shards (`fuzz::shard`), in the same sandbox under the
//!   same oracle, and its error one line.
//!
//! Every case is generated from the seed, its target and its index alone, so any case can be
//! rerun by itself. The test prints a tally per target (cases, clean errors, successes, panics,
//! hangs, crashes, non-finite outputs, violations, notes, time; `cargo test fuzz -- --nocapture`)
//! and, when a case fails, one block per class of failure with its first reproducer; the inputs
//! of failing cases are written under `target/fuzz-failures/` with a `REPORT.md`.
//!
//! Environment variables:
//! * `RIG_FUZZ_SCALE=N`: N times as many cases (default 1: about 3 000 library, 200 binary and
//!   200 shard cases, well under a minute on two cores); `RIG_FUZZ_SCALE=100` for a long run.
//! * `RIG_FUZZ_SEED=S`: another seed (default [`DEFAULT_SEED`]).
//! * `RIG_FUZZ_CASE=TARGET:INDEX` (e.g. `urdf:17`, `bin:42`, `shard:7`): run that one case and print its
//!   input, what was changed, its outcome and backtrace (a binary case keeps its sandbox).
//! * `RIG_FUZZ_TARGETS=urdf,csv,scenario,bin,shard`: run only these targets.
//! * `RIG_FUZZ_LIB_TIMEOUT_S`, `RIG_FUZZ_BIN_TIMEOUT_S`: the time bounds, seconds.
//! * `RIG_FUZZ_JOBS=N`: parallel lanes (default 2).
//!
//! Two more cases, each its own test: `fuzz::stops` stops `rig scenario --junit`, `identify`,
//! `synth` and `merge` at random moments (`RIG_STOP_COUNT=N` stops per command, default 25;
//! `RIG_STOP_SEED`), and `fuzz::external` runs misbehaving external identifiers.
//!
//! Non-failing notes are tallied too: messages that print very long numbers or repeat
//! themselves, non-physical values `urdf::parse` accepts (negative sizes, masses), successes with
//! an implausible held-out error, runs in which no trial succeeded.

mod binary;
mod external;
mod inputs;
mod library;
mod mutate;
mod oracle;
mod shard;
#[cfg(unix)]
mod stops;
mod worker;

use std::collections::{BTreeMap, VecDeque};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use inputs::Bases;
use library::Target;
use oracle::{Kind, Outcome};

/// The suite's seed unless `RIG_FUZZ_SEED` says otherwise.
pub const DEFAULT_SEED: u64 = 20_240_610;
/// Time bound of one library case.
pub const LIB_TIMEOUT: Duration = Duration::from_secs(10);
/// Time bound of one run of the binary.
pub const BIN_TIMEOUT: Duration = Duration::from_secs(30);

/// Cases per target at scale 1.
const URDF_CASES: u64 = 1200;
const CSV_CASES: u64 = 900;
const SCENARIO_CASES: u64 = 900;
const BIN_CASES: u64 = 200;
const SHARD_CASES: u64 = 200;

/// Library cases per worker process (restarted after a hang or a crash anyway).
const LIB_BATCH: u64 = 150;
/// Binary cases per batch of a lane.
const BIN_BATCH: u64 = 10;
/// Shard cases per batch of a lane.
const SHARD_BATCH: u64 = 20;

struct Config {
    seed: u64,
    scale: u64,
    lib_timeout: Duration,
    bin_timeout: Duration,
    only: Option<(String, u64)>,
    targets: Vec<String>,
    jobs: usize,
}

fn env_u64(name: &str) -> Option<u64> {
    let v = std::env::var(name).ok()?;
    let v = v.trim();
    let parsed = match v.strip_prefix("0x") {
        Some(hex) => u64::from_str_radix(hex, 16),
        None => v.parse(),
    };
    Some(parsed.unwrap_or_else(|_| panic!("{name}: '{v}' is not a whole number")))
}

impl Config {
    fn from_env() -> Config {
        let only = std::env::var("RIG_FUZZ_CASE").ok().map(|v| {
            let (t, i) = v
                .split_once(':')
                .unwrap_or_else(|| panic!("RIG_FUZZ_CASE: expected TARGET:INDEX, got '{v}'"));
            (
                t.to_string(),
                i.parse()
                    .unwrap_or_else(|_| panic!("RIG_FUZZ_CASE: '{i}' is not an index")),
            )
        });
        let targets = std::env::var("RIG_FUZZ_TARGETS")
            .map(|v| v.split(',').map(|s| s.trim().to_string()).collect())
            .unwrap_or_else(|_| {
                ["urdf", "csv", "scenario", "bin", "shard"]
                    .map(String::from)
                    .to_vec()
            });
        Config {
            seed: env_u64("RIG_FUZZ_SEED").unwrap_or(DEFAULT_SEED),
            scale: env_u64("RIG_FUZZ_SCALE").unwrap_or(1).max(1),
            lib_timeout: env_u64("RIG_FUZZ_LIB_TIMEOUT_S").map_or(LIB_TIMEOUT, Duration::from_secs),
            bin_timeout: env_u64("RIG_FUZZ_BIN_TIMEOUT_S").map_or(BIN_TIMEOUT, Duration::from_secs),
            only,
            targets,
            jobs: env_u64("RIG_FUZZ_JOBS").unwrap_or(2).max(1) as usize,
        }
    }
}

/// One unit of work of a lane.
enum Batch {
    Library(Target, std::ops::Range<u64>),
    Binary(std::ops::Range<u64>),
    Shard(std::ops::Range<u64>),
}

/// One case's result.
struct CaseResult {
    /// `urdf`, `csv`, `scenario`, `bin identify`, ...
    label: String,
    /// `urdf`, `csv`, `scenario`, `bin` or `shard`: with `index`, what `RIG_FUZZ_CASE` takes.
    target: String,
    index: u64,
    outcome: Outcome,
    time: Duration,
}

/// The directory the rig's build writes to (`target/`), from this test binary's path.
fn target_dir() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|exe| Some(exe.parent()?.parent()?.parent()?.to_path_buf()))
        .filter(|t| t.join("debug").exists() || t.join("release").exists())
        .unwrap_or_else(|| crate::common::crate_path("target"))
}

/// The worker process of the library cases: does nothing unless started as one by
/// `mutated_inputs_end_cleanly` (see `fuzz::worker`).
#[test]
#[ignore = "the fuzz suite's worker process; `mutated_inputs_end_cleanly` starts it"]
fn library_worker() {
    if let Ok(spec) = std::env::var(worker::WORKER_ENV) {
        worker::serve(&spec);
    }
}

#[test]
fn mutated_inputs_end_cleanly() {
    let config = Config::from_env();
    let bases = Bases::load();
    if let Some((target, index)) = &config.only {
        run_one(&config, &bases, target, *index);
        return;
    }
    let started = Instant::now();
    let mut queue = VecDeque::new();
    let mut lib = Vec::new();
    for (target, n) in [
        (Target::Urdf, URDF_CASES),
        (Target::Csv, CSV_CASES),
        (Target::Scenario, SCENARIO_CASES),
    ] {
        if !config.targets.iter().any(|t| t == target.name()) {
            continue;
        }
        let n = n * config.scale;
        let batch = LIB_BATCH * config.scale.min(10);
        let mut s = 0;
        while s < n {
            lib.push(Batch::Library(target, s..(s + batch).min(n)));
            s += batch;
        }
    }
    let mut bin = Vec::new();
    if config.targets.iter().any(|t| t == "bin") {
        let n = BIN_CASES * config.scale;
        let mut s = 0;
        while s < n {
            bin.push(Batch::Binary(s..(s + BIN_BATCH).min(n)));
            s += BIN_BATCH;
        }
    }
    let mut shards = Vec::new();
    if config.targets.iter().any(|t| t == "shard") {
        let n = SHARD_CASES * config.scale;
        let mut s = 0;
        while s < n {
            shards.push(Batch::Shard(s..(s + SHARD_BATCH).min(n)));
            s += SHARD_BATCH;
        }
    }
    // Interleave, so that both lanes share the slow binary cases.
    let (mut li, mut bi, mut si) = (lib.into_iter(), bin.into_iter(), shards.into_iter());
    loop {
        let l = li.next();
        let b1 = bi.next();
        let b2 = bi.next();
        let s = si.next();
        if l.is_none() && b1.is_none() && s.is_none() {
            break;
        }
        queue.extend(l);
        queue.extend(b1);
        queue.extend(s);
        queue.extend(b2);
    }
    let queue = Mutex::new(queue);
    let results: Mutex<Vec<CaseResult>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..config.jobs {
            scope.spawn(|| {
                loop {
                    let Some(batch) = queue.lock().expect("queue").pop_front() else {
                        break;
                    };
                    let done = run_batch(&config, &bases, batch);
                    results.lock().expect("results").extend(done);
                }
            });
        }
    });
    let mut results = results.into_inner().expect("results");
    results.sort_by(|a, b| (&a.target, a.index).cmp(&(&b.target, b.index)));
    let elapsed = started.elapsed();
    let tally = tally(&config, &results, elapsed);
    println!("{tally}");
    let failures: Vec<&CaseResult> = results
        .iter()
        .filter(|r| r.outcome.kind.is_failure())
        .collect();
    if failures.is_empty() {
        return;
    }
    let report = failure_report(&config, &bases, &failures);
    println!("{report}");
    panic!(
        "{} of {} fuzz cases failed ({} classes); the blocks above give a reproducer for each, target/fuzz-failures/ holds the inputs",
        failures.len(),
        results.len(),
        classes(&failures).len()
    );
}

fn run_batch(config: &Config, bases: &Bases, batch: Batch) -> Vec<CaseResult> {
    match batch {
        Batch::Library(target, range) => {
            worker::run_cases(target, range, config.seed, config.lib_timeout)
                .into_iter()
                .map(|(index, outcome, time)| CaseResult {
                    label: target.name().to_string(),
                    target: target.name().to_string(),
                    index,
                    outcome,
                    time,
                })
                .collect()
        }
        Batch::Binary(range) => range
            .map(|index| {
                let case = binary::generate(config.seed, index, bases);
                let sb = binary::sandbox(&case);
                let t0 = Instant::now();
                let outcome = binary::run(&case, bases, &sb, config.bin_timeout);
                CaseResult {
                    label: case.label(),
                    target: "bin".to_string(),
                    index,
                    outcome,
                    time: t0.elapsed(),
                }
            })
            .collect(),
        Batch::Shard(range) => range
            .map(|index| {
                let case = shard::generate(config.seed, index);
                let sb = binary::sandbox(&case);
                let t0 = Instant::now();
                let outcome = binary::run(&case, bases, &sb, config.bin_timeout);
                CaseResult {
                    label: "shard merge".to_string(),
                    target: "shard".to_string(),
                    index,
                    outcome,
                    time: t0.elapsed(),
                }
            })
            .collect(),
    }
}

#[derive(Default)]
struct Row {
    cases: usize,
    by_kind: BTreeMap<Kind, usize>,
    notes: usize,
    time: Duration,
}

fn tally(config: &Config, results: &[CaseResult], elapsed: Duration) -> String {
    let mut rows: BTreeMap<String, Row> = BTreeMap::new();
    let mut stages: BTreeMap<String, BTreeMap<String, (usize, usize)>> = BTreeMap::new();
    let mut notes: BTreeMap<String, (usize, String)> = BTreeMap::new();
    for r in results {
        for key in [r.label.clone(), "total".to_string()] {
            let row = rows.entry(key).or_default();
            row.cases += 1;
            *row.by_kind.entry(r.outcome.kind).or_default() += 1;
            row.notes += r.outcome.notes.len();
            row.time += r.time;
        }
        for s in &r.outcome.stages {
            let (name, ok) = s.rsplit_once('=').unwrap_or((s, "ok"));
            let e = stages
                .entry(r.label.clone())
                .or_default()
                .entry(name.to_string())
                .or_default();
            if ok == "ok" {
                e.0 += 1;
            } else {
                e.1 += 1;
            }
        }
        for n in &r.outcome.notes {
            let class = note_class(n);
            let e = notes.entry(class).or_insert((0, String::new()));
            e.0 += 1;
            if e.1.is_empty() {
                e.1 = format!("{}:{}: {}", r.target, r.index, oracle::short(n, 220));
            }
        }
    }
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\nfuzz tally (seed {}, scale {}, {} lanes, {:.1} s wall; time = summed case time)",
        config.seed,
        config.scale,
        config.jobs,
        elapsed.as_secs_f64()
    );
    let _ = writeln!(
        out,
        "{:<14} {:>6} {:>10} {:>8} {:>6} {:>5} {:>6} {:>10} {:>10} {:>6} {:>8}",
        "target",
        "cases",
        "clean-err",
        "success",
        "panic",
        "hang",
        "crash",
        "non-finite",
        "violation",
        "notes",
        "time"
    );
    let order = |k: &String| if k == "total" { 1 } else { 0 };
    let mut keys: Vec<&String> = rows.keys().collect();
    keys.sort_by_key(|k| (order(k), (*k).clone()));
    for k in keys {
        let r = &rows[k];
        let n = |kind| r.by_kind.get(&kind).copied().unwrap_or(0);
        let _ = writeln!(
            out,
            "{:<14} {:>6} {:>10} {:>8} {:>6} {:>5} {:>6} {:>10} {:>10} {:>6} {:>7.1}s",
            k,
            r.cases,
            n(Kind::CleanError),
            n(Kind::Success),
            n(Kind::Panic),
            n(Kind::Hang),
            n(Kind::Crash),
            n(Kind::NonFinite),
            n(Kind::Violation),
            r.notes,
            r.time.as_secs_f64()
        );
    }
    let _ = writeln!(out, "\nstages reached (ok / err):");
    for (label, st) in &stages {
        let parts: Vec<String> = st
            .iter()
            .map(|(name, (ok, err))| format!("{name} {ok}/{err}"))
            .collect();
        let _ = writeln!(out, "  {label}: {}", parts.join("; "));
    }
    let mut slow: Vec<&CaseResult> = results.iter().collect();
    slow.sort_by_key(|r| std::cmp::Reverse(r.time));
    let _ = writeln!(
        out,
        "\nslowest cases: {}",
        slow.iter()
            .take(12)
            .map(|r| format!(
                "{}:{} ({}) {:.1} s",
                r.target,
                r.index,
                r.label,
                r.time.as_secs_f64()
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if !notes.is_empty() {
        let _ = writeln!(out, "\nnotes (not failures), by class:");
        for (class, (n, first)) in &notes {
            let _ = writeln!(out, "  {n:>5}  {class}\n         first: {first}");
        }
    }
    out
}

/// The class of a note: its text up to the detail.
fn note_class(note: &str) -> String {
    let cut = [
        "message prints",
        "message repeats",
        "null in",
        "implausible success",
        "no method succeeded",
        "non-physical value",
    ]
    .iter()
    .find_map(|k| note.find(k).map(|i| i + k.len()));
    let head = match cut {
        Some(i) => &note[..i],
        None => note,
    };
    oracle::normalise(head)
}

fn classes<'a>(
    failures: &[&'a CaseResult],
) -> BTreeMap<(String, Kind, String), Vec<&'a CaseResult>> {
    let mut map: BTreeMap<(String, Kind, String), Vec<&CaseResult>> = BTreeMap::new();
    for f in failures {
        map.entry((f.target.clone(), f.outcome.kind, f.outcome.class.clone()))
            .or_default()
            .push(f);
    }
    map
}

/// Case `index` of a target run by the binary: `shard`'s, else `bin`'s.
fn binary_case(config: &Config, bases: &Bases, target: &str, index: u64) -> binary::BinCase {
    if target == "shard" {
        shard::generate(config.seed, index)
    } else {
        binary::generate(config.seed, index, bases)
    }
}

/// Files saved for case `target:index`, with a short description.
fn save_inputs(
    config: &Config,
    bases: &Bases,
    dir: &std::path::Path,
    target: &str,
    index: u64,
) -> (Vec<String>, String) {
    let mut saved = Vec::new();
    let mut description = String::new();
    match Target::from_name(target) {
        Some(t) => {
            let case = library::generate(t, config.seed, index, bases);
            let path = dir.join(case.file_name());
            let _ = std::fs::write(&path, &case.input);
            saved.push(path.display().to_string());
            let _ = writeln!(description, "  base: {}", case.base_name);
            for op in &case.ops {
                let _ = writeln!(description, "  change: {op}");
            }
            description.push_str(&mutate::diff(&case.base, &case.input));
            if let Some((base_name, base, robot)) = &case.robot {
                let p = dir.join(format!("{}-mutated.urdf", case.file_name()));
                let _ = std::fs::write(&p, robot);
                saved.push(p.display().to_string());
                let _ = writeln!(description, "  mutated.urdf (from {base_name}):");
                description.push_str(&mutate::diff(base, robot));
            }
        }
        None => {
            let case = binary_case(config, bases, target, index);
            let d = dir.join(format!("{target}-{:05}-{}", index, case.sub));
            let _ = std::fs::create_dir_all(&d);
            for (name, bytes, base) in &case.files {
                let path = d.join(name);
                let _ = path.parent().map(std::fs::create_dir_all);
                let _ = std::fs::write(&path, bytes);
                if let Some((base_name, base)) = base {
                    let _ = writeln!(description, "  {name} (from {base_name}):");
                    // A shard's JSON is one long line: its changes say where it was edited.
                    if !name.ends_with(".json") {
                        description.push_str(&mutate::diff(base, bytes));
                    }
                }
            }
            let _ = std::fs::write(d.join("cmd.txt"), format!("{}\n", case.command_line()));
            saved.push(d.display().to_string());
            let _ = writeln!(description, "  command: {}", case.command_line());
            for op in &case.ops {
                let _ = writeln!(description, "  change: {op}");
            }
        }
    }
    (saved, description)
}

fn failure_report(config: &Config, bases: &Bases, failures: &[&CaseResult]) -> String {
    let dir = target_dir().join("fuzz-failures");
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::create_dir_all(&dir);
    let classes = classes(failures);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# fuzz failures: {} cases in {} classes (seed {})\n",
        failures.len(),
        classes.len(),
        config.seed
    );
    for ((target, kind, class), cases) in &classes {
        let first = cases[0];
        let _ = writeln!(
            out,
            "## [{}] {class}: {} case(s)",
            kind.label(),
            cases.len()
        );
        let ids: Vec<String> = cases
            .iter()
            .take(8)
            .map(|c| format!("{target}:{}", c.index))
            .collect();
        let _ = writeln!(
            out,
            "  cases: {}{}",
            ids.join(" "),
            if cases.len() > 8 { " …" } else { "" }
        );
        let _ = writeln!(
            out,
            "  detail: {}",
            oracle::short(&first.outcome.detail, 500)
        );
        // Save the inputs of the cases of the class (the first 20).
        let mut saved_first = None;
        for c in cases.iter().take(20) {
            let (saved, description) = save_inputs(config, bases, &dir, target, c.index);
            if saved_first.is_none() {
                saved_first = Some((saved, description));
            }
        }
        if let Some((saved, description)) = saved_first {
            let _ = writeln!(out, "  input: {}", saved.join(", "));
            out.push_str(&description);
        }
        if let Some(bt) = cases.iter().find_map(|c| c.outcome.backtrace.as_ref()) {
            let _ = writeln!(out, "  backtrace (top frames):\n{bt}");
        }
        let _ = writeln!(
            out,
            "  reproduce: RIG_FUZZ_SEED={} RIG_FUZZ_CASE={target}:{} cargo test fuzz -- --nocapture\n",
            config.seed, first.index
        );
    }
    // Every failing case, one line each, in the file only.
    let mut all = String::from("\n## every failing case\n");
    for c in failures {
        let _ = writeln!(
            all,
            "  RIG_FUZZ_SEED={} RIG_FUZZ_CASE={}:{}  [{}] {}",
            config.seed,
            c.target,
            c.index,
            c.outcome.kind.label(),
            c.outcome.class
        );
    }
    let _ = std::fs::write(dir.join("REPORT.md"), format!("{out}{all}"));
    let _ = writeln!(
        out,
        "(every failing case with its reproducer: {})",
        dir.join("REPORT.md").display()
    );
    out
}

/// Runs one case and prints everything about it.
fn run_one(config: &Config, bases: &Bases, target: &str, index: u64) {
    let dir = target_dir().join("fuzz-failures");
    let _ = std::fs::create_dir_all(&dir);
    let (saved, description) = save_inputs(config, bases, &dir, target, index);
    println!(
        "fuzz case {target}:{index} (seed {})\n  input: {}",
        config.seed,
        saved.join(", ")
    );
    println!("{description}");
    let outcome = match Target::from_name(target) {
        Some(t) => {
            let mut r = worker::run_cases(t, index..index + 1, config.seed, config.lib_timeout);
            r.pop().expect("one result").1
        }
        None => {
            assert!(
                target == "bin" || target == "shard",
                "RIG_FUZZ_CASE: unknown target '{target}' (urdf, csv, scenario, bin or shard)"
            );
            let case = binary_case(config, bases, target, index);
            let sb = binary::sandbox(&case);
            let o = binary::run(&case, bases, &sb, config.bin_timeout);
            let kept = sb.root.keep();
            println!(
                "  sandbox kept: {} (the command ran in a/b/cwd)",
                kept.display()
            );
            o
        }
    };
    println!("  outcome: {} {}", outcome.kind.label(), outcome.class);
    println!("  detail: {}", outcome.detail);
    println!("  stages: {}", outcome.stages.join(", "));
    for n in &outcome.notes {
        println!("  note: {n}");
    }
    if let Some(bt) = &outcome.backtrace {
        println!("  backtrace:\n{bt}");
    }
    assert!(
        !outcome.kind.is_failure(),
        "fuzz case {target}:{index} failed: {}",
        outcome.class
    );
}

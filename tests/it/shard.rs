//! Sharded runs: `rig scenario FILE --shard K/N` run as separate processes and joined by
//! `rig merge` give the single run's report byte for byte (a noise sweep, and a physics sweep
//! whose trials share one true robot); a missing, duplicated or foreign shard, a changed
//! scenario and a shard of another version are refused, naming the directory at fault.

use std::path::{Path, PathBuf};

use crate::common::{self, crate_path, head_urdf, rig_exit, run_rig};

pub mod tamper;

/// A copy, in `dir`, of the shipped scenario `name` (a path under `scenarios/`) with its robot
/// named by absolute path and each `(from, to)` of `edits` applied once.
fn shipped_copy(dir: &Path, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let source = crate_path(&format!("scenarios/{name}"));
    let mut text = std::fs::read_to_string(&source).unwrap();
    let line = (text.lines())
        .find(|l| l.starts_with("robot = "))
        .unwrap()
        .to_string();
    let rel = line.trim_start_matches("robot = ").trim_matches('"');
    let robot = source.parent().unwrap().join(rel).canonicalize().unwrap();
    text = text.replacen(&line, &format!("robot = \"{}\"", robot.display()), 1);
    let text = common::edited(&text, edits);
    let path = dir.join(Path::new(name).file_name().unwrap());
    std::fs::write(&path, text).unwrap();
    path
}

/// The printed report without its last line (the elapsed time) and the methods' times.
fn tables(stdout: &str) -> String {
    let text = stdout.trim_end().rsplit_once('\n').map_or("", |(t, _)| t);
    (text.lines())
        .filter(|l| !l.starts_with("identification time per trial"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The files of a report that depend on the machine, not on the scenario and its seed.
const TIMINGS: [&str; 2] = ["timings.csv", "timings.json"];

/// Runs `scenario` once, then as `n` shard processes merged, for each `n` of `counts`: each
/// merge's report directory must equal the single run's file for file, byte for byte, and its
/// printed tables the single run's.
fn shards_merge_to_the_single_run(dir: &Path, scenario: &Path, counts: &[usize]) {
    let file = scenario.to_str().unwrap();
    let (ok, single_out, stderr) = run_rig(dir, &["scenario", file, "--out", "single"]);
    assert!(ok, "{stderr}");
    let single = common::snapshot(&dir.join("single"));
    assert!(
        single.keys().any(|f| f.starts_with("data/")),
        "{:?}",
        single.keys()
    );
    for &n in counts {
        let mut shards = Vec::new();
        for k in 0..n {
            let out = format!("shards{n}/{k}");
            let shard = format!("{k}/{n}");
            let (ok, stdout, stderr) =
                run_rig(dir, &["scenario", file, "--shard", &shard, "--out", &out]);
            assert!(ok, "shard {shard}: {stderr}");
            assert!(stdout.contains(&format!("shard {shard}: ")), "{stdout}");
            // Not a terminal: the progress is a few log lines, the last one with every trial.
            // stdout: `NAME shard K/N: T of J trials in S s`.
            let t = stdout.split(": ").nth(1).and_then(|t| t.split(' ').next());
            let last = stderr.lines().last().unwrap_or_default();
            assert!(
                t.is_some_and(|t| last.contains(&format!("shard {shard}: {t}/{t} trials"))),
                "shard {shard}'s log: {stderr}"
            );
            assert!(stderr.lines().count() <= 11, "{stderr}");
            shards.push(out);
        }
        // Given in another order than K's.
        shards.reverse();
        let merged = format!("merged{n}");
        let mut args = vec!["merge"];
        args.extend(shards.iter().map(String::as_str));
        args.extend(["--out", &merged]);
        let (ok, stdout, stderr) = run_rig(dir, &args);
        assert!(ok, "merge of {n}: {stderr}");
        assert_eq!(tables(&stdout), tables(&single_out), "merge of {n} shards");
        let got = common::snapshot(&dir.join(&merged));
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            single.keys().collect::<Vec<_>>(),
            "merge of {n} shards"
        );
        for (name, bytes) in &single {
            if TIMINGS.contains(&name.as_str()) {
                // The shards' own times: a row per trial and method, as in the single run.
                let rows = |b: &[u8]| b.iter().filter(|&&c| c == b'\n').count();
                if name == "timings.csv" {
                    assert_eq!(rows(&got[name]), rows(bytes), "merge of {n} shards: {name}");
                }
                continue;
            }
            assert!(got[name] == *bytes, "merge of {n} shards: {name} differs");
        }
    }
}

#[test]
fn shards_of_a_noise_sweep_merge_to_the_single_runs_report() {
    // Figure 17 (11 noise levels, 3 methods) with 4 trials instead of 50: 44 trials, cut
    // unevenly by 3 and 7.
    let dir = tempfile::tempdir().unwrap();
    let file = shipped_copy(dir.path(), "fig17.toml", &[("trials = 50", "trials = 4")]);
    shards_merge_to_the_single_run(dir.path(), &file, &[1, 2, 3, 7]);
}

#[test]
fn shards_of_a_physics_sweep_merge_to_the_single_runs_report() {
    // The realistic head's backlash swept over 3 values, 5 trials (of 10) of one true robot
    // each: 15 trials, whose physics the shards share by sweep point.
    let dir = tempfile::tempdir().unwrap();
    let file = shipped_copy(
        dir.path(),
        "regression/backlash_grows.toml",
        &[("trials = 10", "trials = 5")],
    );
    shards_merge_to_the_single_run(dir.path(), &file, &[1, 2, 3, 7]);
}

#[test]
fn shards_of_an_accuracy_test_merge_to_the_single_runs_report() {
    // The arm's ISO 9283 test (issue 27) through every model, 4 trials cut by 3: the stored
    // arrivals give the single run's accuracy.csv, accuracy.svg and figures.
    let dir = tempfile::tempdir().unwrap();
    let file = shipped_copy(
        dir.path(),
        "arm6_tracker.toml",
        &[("trials = 20", "trials = 4")],
    );
    shards_merge_to_the_single_run(dir.path(), &file, &[3]);
    let csv = std::fs::read_to_string(dir.path().join("merged3/accuracy.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 4 * 4 * 150);
}

/// A quick scenario: the head, pure kinematics, point noise, `trials` trials, seed `seed`.
fn quick(trials: usize, seed: u64) -> String {
    format!(
        "name = \"quick\"\nrobot = \"{}\"\nseed = {seed}\ntrials = {trials}\nmethods = [\"point\"]\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"points\"\npoint_noise_mm = 0.05\n[plan]\nsamples_per_joint = 6\ntest_configurations = 5\n",
        head_urdf()
    )
}

/// Runs shard `k` of `n` of `file` into `out`; panics if it fails.
fn shard(dir: &Path, file: &str, k: usize, n: usize, out: &str) {
    let spec = format!("{k}/{n}");
    let (ok, _, stderr) = run_rig(dir, &["scenario", file, "--shard", &spec, "--out", out]);
    assert!(ok, "{file} shard {spec}: {stderr}");
}

/// Asserts that a command's (exit code, stderr) is an error (exit 1) whose message says `says`.
fn fails_with((code, stderr): (Option<i32>, String), says: &str) {
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains(says), "'{says}' not in: {stderr}");
}

/// `rig merge DIRS --out merged`: its exit code and stderr.
fn merge(dir: &Path, dirs: &[&str], extra: &[&str]) -> (Option<i32>, String) {
    merge_to(dir, dirs, "merged", extra)
}

#[test]
fn missing_duplicated_and_foreign_shards_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("a.toml"), quick(3, 1)).unwrap();
    std::fs::write(d.join("b.toml"), quick(3, 2)).unwrap();
    for k in 0..3 {
        shard(d, "a.toml", k, 3, &format!("a{k}"));
    }
    shard(d, "b.toml", 1, 3, "b1");
    shard(d, "a.toml", 0, 2, "a0of2");
    let refused = |dirs: &[&str], says: &[&str]| {
        let (code, stderr) = merge(d, dirs, &[]);
        assert_eq!(code, Some(1), "{dirs:?}: {stderr}");
        for s in says {
            assert!(stderr.contains(s), "{dirs:?}: '{s}' not in: {stderr}");
        }
        assert!(!d.join("merged").exists(), "{dirs:?}");
    };
    refused(
        &["a0", "a2"],
        &["shard 1 of 3 is missing", "hold shards 0, 2", "--shard K/3"],
    );
    std::fs::create_dir(d.join("copy")).unwrap();
    for f in ["rig-report.json", "shard.json", "outcomes.json"] {
        std::fs::copy(d.join("a0").join(f), d.join("copy").join(f)).unwrap();
    }
    refused(
        &["a0", "a1", "a2", "copy"],
        &["a0 and copy are both shard 0/3"],
    );
    refused(
        &["a0", "b1", "a2"],
        &["b1: a shard of another run than a0", "b.toml", "a.toml"],
    );
    refused(&["a0", "a1", "a0of2"], &["a0of2: shard 0/2", "one N"]);
    // Byte-identical files of two names are two scenarios (named after their files).
    let unnamed = quick(3, 1).replace("name = \"quick\"\n", "");
    std::fs::write(d.join("p.toml"), &unnamed).unwrap();
    std::fs::write(d.join("r.toml"), &unnamed).unwrap();
    shard(d, "p.toml", 0, 2, "p0");
    shard(d, "r.toml", 1, 2, "r1");
    refused(
        &["p0", "r1"],
        &["r1: a shard of another run than p0", "'r'", "'p'"],
    );
    refused(
        &["a0", "a1", "a2", "nowhere"],
        &["nowhere: no such directory"],
    );
    // The three shards of a.toml merge; its single run's report is not a shard.
    let (code, stderr) = merge(d, &["a2", "a0", "a1"], &[]);
    assert_eq!(code, Some(0), "{stderr}");
    fails_with(
        rig_exit(d, &["merge", "merged", "--out", "again"]),
        "merged: holds a report of rig scenario, not a shard",
    );
    // A merge does not replace a shard, nor a shard a scenario's report.
    fails_with(
        rig_exit(d, &["merge", "a0", "a1", "a2", "--out", "b1"]),
        "b1: holds a report of rig shard",
    );
    assert!(d.join("b1/outcomes.json").is_file());
    fails_with(
        rig_exit(
            d,
            &["scenario", "a.toml", "--shard", "0/3", "--out", "merged"],
        ),
        "merged: holds a report of rig scenario",
    );
}

/// A temporary directory holding `a.toml` (a quick scenario of 2 trials, also returned) and its
/// two shards `s0` and `s1`.
fn two_shards() -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let text = quick(2, 1);
    std::fs::write(dir.path().join("a.toml"), &text).unwrap();
    shard(dir.path(), "a.toml", 0, 2, "s0");
    shard(dir.path(), "a.toml", 1, 2, "s1");
    (dir, text)
}

#[test]
fn a_changed_scenario_another_version_or_altered_outcomes_are_refused() {
    let (dir, text) = two_shards();
    let d = dir.path();
    // The scenario changed since the shards ran.
    std::fs::write(d.join("a.toml"), format!("{text}# edited\n")).unwrap();
    fails_with(
        merge(d, &["s0", "s1"], &[]),
        "a.toml: not the scenario file the shards ran",
    );
    // Moved: the merge says how to name it; named, the unchanged file is taken.
    std::fs::remove_file(d.join("a.toml")).unwrap();
    fails_with(merge(d, &["s0", "s1"], &[]), "--scenario");
    std::fs::write(d.join("moved.toml"), &text).unwrap();
    let (code, stderr) = merge(d, &["s0", "s1"], &["--scenario", "moved.toml"]);
    assert_eq!(code, Some(0), "{stderr}");
    // A shard of another version of the rig, or of a build of other source with the same
    // version number (`rig --version` shows its fingerprint).
    let manifest = d.join("s1/shard.json");
    let original = std::fs::read_to_string(&manifest).unwrap();
    let (ok, stdout, _) = crate::common::run_rig(d, &["--version"]);
    let source = stdout
        .split("(source ")
        .nth(1)
        .and_then(|s| s.strip_suffix(")\n"));
    assert!(ok && source.is_some(), "{stdout}");
    for (field, value, says) in [
        (
            "rig_version",
            env!("CARGO_PKG_VERSION"),
            "s1: written by rig 0.0.1",
        ),
        (
            "rig_source",
            source.unwrap_or_default(),
            "s1: written by a rig built from other source (fingerprint 0.0.1",
        ),
    ] {
        let ours = format!("\"{field}\": \"{value}\"");
        assert!(original.contains(&ours), "{original}");
        let theirs = original.replace(&ours, &format!("\"{field}\": \"0.0.1\""));
        std::fs::write(&manifest, theirs).unwrap();
        fails_with(merge(d, &["s0", "s1"], &["--scenario", "moved.toml"]), says);
    }
    std::fs::write(&manifest, &original).unwrap();
    // Outcomes damaged since the shard ran: their hash is not the manifest's.
    let outcomes = d.join("s0/outcomes.json");
    let good = std::fs::read(&outcomes).unwrap();
    std::fs::write(&outcomes, &good[..good.len() / 2]).unwrap();
    fails_with(
        merge(d, &["s0", "s1"], &["--scenario", "moved.toml"]),
        "s0: outcomes.json: its sha256 is",
    );
    // Outcomes altered with their hash (or written by another build): other trials, or
    // indices the robot does not have, are refused rather than read out of range.
    type Alter = fn(&mut serde_json::Value);
    let altered: [(&str, Alter); 4] = [
        ("holds other trials (0 of them) than the 1", |v| {
            *v = serde_json::json!([])
        }),
        ("the end is not a link of the robot", |v| {
            v[0]["data"]["samples"][0]["points"][0]["end"] = 999.into()
        }),
        ("1 joint values for a robot of 6 movable joints", |v| {
            v[0]["data"]["samples"][0]["q"] = serde_json::json!([0.0])
        }),
        (
            "method 'point': the identified model's joints or ends",
            |v| v[0]["methods"][0][1]["Ok"]["model"]["joints"][2]["parent"] = 99.into(),
        ),
    ];
    for (says, alter) in altered {
        let mut value: serde_json::Value = serde_json::from_slice(&good).unwrap();
        alter(&mut value);
        let bytes = serde_json::to_vec(&value).unwrap();
        std::fs::write(&outcomes, &bytes).unwrap();
        let manifest_path = d.join("s0/shard.json");
        let mut manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&manifest_path).unwrap()).unwrap();
        let sha: String = (sha2::Digest::finalize(sha2::Digest::chain_update(
            <sha2::Sha256 as sha2::Digest>::new(),
            &bytes,
        )))
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
        manifest["outcomes_sha256"] = sha.into();
        std::fs::write(&manifest_path, manifest.to_string()).unwrap();
        let (code, stderr) = merge(d, &["s0", "s1"], &["--scenario", "moved.toml"]);
        fails_with((code, stderr.clone()), says);
        assert!(stderr.contains("error: s0: outcomes.json: "), "{stderr}");
    }
}

#[test]
fn shard_flags_out_of_range_are_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("a.toml"), quick(3, 1)).unwrap();
    for (spec, code, says) in [
        ("3/3", 2, "K must be below N"),
        ("0/0", 2, "N must be from 1"),
        ("1", 2, "expected K/N"),
        ("0/4", 1, "can be cut into at most 3 shards"),
    ] {
        let (got, stderr) = rig_exit(d, &["scenario", "a.toml", "--shard", spec, "--out", "o"]);
        assert_eq!(got, Some(code), "--shard {spec}: {stderr}");
        assert!(stderr.contains(says), "--shard {spec}: {stderr}");
        assert!(!d.join("o").exists());
    }
    let (got, stderr) = rig_exit(
        d,
        &["scenario", "a.toml", "--shard", "0/3", "--junit", "j.xml"],
    );
    assert_eq!(got, Some(2), "{stderr}");
    assert!(stderr.contains("--junit"), "{stderr}");
}

#[test]
fn a_merge_checks_the_expectations_as_the_single_run_does() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = format!(
        "{}[[expect]]\nmethod = \"point\"\nmetric = \"truth_position_mm.mean\"\nmax = 1e-9\n",
        quick(3, 1)
    );
    std::fs::write(d.join("a.toml"), text).unwrap();
    let (code, stderr) = rig_exit(
        d,
        &[
            "scenario",
            "a.toml",
            "--out",
            "single",
            "--junit",
            "single.xml",
        ],
    );
    assert_eq!(code, Some(3), "{stderr}");
    for k in 0..2 {
        shard(d, "a.toml", k, 2, &format!("s{k}"));
    }
    let (code, merged_stderr) = merge(d, &["s0", "s1"], &["--junit", "merged.xml"]);
    assert_eq!(code, Some(3), "{merged_stderr}");
    assert_eq!(merged_stderr, stderr);
    assert_eq!(
        std::fs::read(d.join("merged.xml")).unwrap(),
        std::fs::read(d.join("single.xml")).unwrap()
    );
}

/// Every shard's jobs of `set`, for `n` shards; each job of the set exactly once among them.
fn cut(set: &rig::experiment::scenario::ScenarioSet, n: usize) -> Vec<Vec<(usize, usize)>> {
    use rig::experiment::shard::Shard;
    let shards: Vec<Vec<(usize, usize)>> = (0..n)
        .map(|index| Shard { index, count: n }.jobs(set).unwrap())
        .collect();
    let mut all: Vec<(usize, usize)> = shards.concat();
    all.sort_unstable();
    let expected: Vec<(usize, usize)> = (set.points.iter().enumerate())
        .flat_map(|(p, s)| (0..s.trials).map(move |t| (p, t)))
        .collect();
    assert_eq!(all, expected, "{n} shards");
    shards
}

/// The number of distinct values of `key` among `jobs`.
fn distinct(jobs: &[(usize, usize)], key: impl Fn(&(usize, usize)) -> usize) -> usize {
    jobs.iter()
        .map(key)
        .collect::<std::collections::BTreeSet<_>>()
        .len()
}

#[test]
fn shards_repeat_as_little_of_each_others_physics_as_they_can() {
    let head = |tables: &str| {
        format!(
            "robot = \"../urdf/iis_head.urdf\"\ntrials = 7\nmethods = [\"point\"]\n[nongeometric]\npreset = \"realistic\"\n[camera]\nmodel = \"gaussian\"\n{tables}"
        )
    };
    // One true robot for every trial (the default) and the plan swept: a sweep point's trials
    // share one physics run, so the shards run 3 + N - 1 of them at most, not 3 N.
    let text = head("[sweep]\nkey = \"plan.samples_per_joint\"\nvalues = [4, 6, 8]\n");
    let set = crate::common::scenario(&text, "scenarios/shard_plan.toml");
    for n in 1..=21 {
        let runs: usize = cut(&set, n).iter().map(|j| distinct(j, |&(p, _)| p)).sum();
        assert!(runs < 3 + n, "{n} shards run {runs} physics runs");
    }
    // A true robot per trial and only the noise swept: a trial's sweep points share one run.
    let text = head(
        "[truth]\nper_trial = true\n[sweep]\nkey = \"camera.noise_px\"\nvalues = [0.1, 0.2, 0.3]\n",
    );
    let set = crate::common::scenario(&text, "scenarios/shard_noise.toml");
    for n in 1..=21 {
        let runs: usize = cut(&set, n).iter().map(|j| distinct(j, |&(_, t)| t)).sum();
        assert!(runs < 7 + n, "{n} shards run {runs} physics runs");
    }
}

#[test]
fn outputs_never_replace_the_commands_inputs() {
    let (dir, text) = two_shards();
    let d = dir.path();
    std::fs::write(d.join("afile"), "mine").unwrap();
    // A JUnit file does not replace the scenario or a user's file, is not written into the
    // report, and its folder must be one; all refused before anything is written.
    // The merge knows the scenario it joins once it has read the shards, and the scenario
    // knows its file at once: what each says first of the scenario as --junit differs.
    for (junit, merge_says, scenario_says) in [
        (
            "a.toml",
            "a.toml: holds a file that is not a JUnit report",
            "a.toml: is, holds or lies inside a.toml",
        ),
        (
            "s0/shard.json",
            "s0/shard.json: is, holds or lies inside s0",
            "shard.json: holds a file that is not a JUnit report",
        ),
        (
            "mx",
            "mx: is, holds or lies inside mx",
            "mx: is, holds or lies inside mx",
        ),
        (
            "mx/j.xml",
            "mx/j.xml: is, holds or lies inside mx",
            "mx/j.xml: is, holds or lies inside mx",
        ),
        (
            "afile/j.xml",
            "afile is not a directory",
            "afile is not a directory",
        ),
    ] {
        fails_with(
            merge_to(d, &["s0", "s1"], "mx", &["--junit", junit]),
            merge_says,
        );
        assert!(!d.join("mx").exists(), "--junit {junit}");
        fails_with(
            rig_exit(d, &["scenario", "a.toml", "--out", "mx", "--junit", junit]),
            scenario_says,
        );
        assert!(!d.join("mx").exists(), "--junit {junit}");
    }
    assert_eq!(std::fs::read_to_string(d.join("a.toml")).unwrap(), text);
    // A previous JUnit report is replaced.
    let (code, stderr) = merge_to(d, &["s0", "s1"], "mx", &["--junit", "j.xml"]);
    assert_eq!(code, Some(0), "{stderr}");
    let (code, stderr) = merge_to(d, &["s0", "s1"], "mx", &["--junit", "j.xml"]);
    assert_eq!(code, Some(0), "{stderr}");
    // Shards kept inside a previous report are not lost by replacing it with their merge.
    std::fs::create_dir(d.join("mx/shards")).unwrap();
    for s in ["s0", "s1"] {
        std::fs::rename(d.join(s), d.join("mx/shards").join(s)).unwrap();
    }
    fails_with(
        merge_to(d, &["mx/shards/s0", "mx/shards/s1"], "mx", &[]),
        "mx: is, holds or lies inside mx/shards/s0",
    );
    assert!(d.join("mx/shards/s1/outcomes.json").is_file());
    // Nor is a scenario kept inside the report it writes.
    std::fs::write(d.join("mx/b.toml"), &text).unwrap();
    fails_with(
        rig_exit(d, &["scenario", "mx/b.toml", "--out", "mx"]),
        "mx: is, holds or lies inside mx/b.toml",
    );
    assert!(d.join("mx/b.toml").is_file());
}

/// `rig merge DIRS --out OUT EXTRA`: its exit code and stderr.
fn merge_to(dir: &Path, dirs: &[&str], out: &str, extra: &[&str]) -> (Option<i32>, String) {
    let mut args = vec!["merge"];
    args.extend_from_slice(dirs);
    args.extend_from_slice(&["--out", out]);
    args.extend_from_slice(extra);
    rig_exit(dir, &args)
}

#[test]
fn shards_that_ran_an_external_identifiers_script_of_another_content_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // An identifier that returns the nominal robot.
    let script = d.join("calib.sh");
    std::fs::write(&script, "cp \"$1\" \"$2/calibrated.urdf\"\n").unwrap();
    let text = quick(2, 1).replace(
        "methods = [\"point\"]",
        "methods = [\"point\", { name = \"mine\", command = [\"sh\", \"calib.sh\", \"{urdf}\", \"{out}\"] }]",
    );
    std::fs::write(d.join("x.toml"), &text).unwrap();
    // A bare file name finds the script beside it, as `./x.toml` does.
    shard(d, "x.toml", 0, 2, "s0");
    std::fs::write(&script, "# edited\ncp \"$1\" \"$2/calibrated.urdf\"\n").unwrap();
    shard(d, "x.toml", 1, 2, "s1");
    fails_with(
        merge(d, &["s0", "s1"], &[]),
        "s1: a shard of another run than s0",
    );
    // Both shards from the first script, which changed since.
    shard(d, "x.toml", 0, 2, "s0");
    let (code, stderr) = merge(d, &["s0", "s1"], &[]);
    assert_eq!(code, Some(0), "{stderr}");
    std::fs::write(&script, "cp \"$1\" \"$2/calibrated.urdf\"\n").unwrap();
    fails_with(
        merge(d, &["s0", "s1"], &[]),
        "calib.sh: not the file the shards ran",
    );
}

/// Stopped by SIGTERM (a batch scheduler's time limit) while it writes its report, a shard
/// exits with 130 and leaves neither its report nor a half-built one beside it.
#[cfg(unix)]
#[test]
fn a_shard_stopped_while_writing_leaves_nothing_behind() {
    use std::io::BufRead as _;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("a.toml"),
        quick(600, 1).replace("samples_per_joint = 6", "samples_per_joint = 40"),
    )
    .unwrap();
    let mut child = crate::common::rig_command(
        d,
        &["scenario", "a.toml", "--shard", "0/1", "--out", "out/s"],
    )
    .stdout(std::process::Stdio::null())
    .stderr(std::process::Stdio::piped())
    .spawn()
    .unwrap();
    // The last progress line comes when every trial has run; the shard then builds its
    // report beside `out/s`: stop it once that has begun.
    let stderr = child.stderr.take().unwrap();
    let mut lines = Vec::new();
    for line in std::io::BufReader::new(stderr).lines() {
        let line = line.unwrap();
        let done = line.contains("600/600 trials");
        lines.push(line);
        if done {
            break;
        }
    }
    let building = |d: &Path| {
        std::fs::read_dir(d.join("out")).is_ok_and(|mut entries| {
            entries.any(|e| e.is_ok_and(|e| e.file_name().to_string_lossy().starts_with(".rig-")))
        })
    };
    while !building(d) && child.try_wait().unwrap().is_none() {
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    // The shell's own `kill`, which every POSIX system has.
    let killed = std::process::Command::new("sh")
        .args(["-c", &format!("kill -TERM {}", child.id())])
        .status()
        .unwrap();
    assert!(killed.success() || child.try_wait().unwrap().is_some());
    let status = child.wait().unwrap();
    let left: Vec<String> = std::fs::read_dir(d.join("out"))
        .map(|entries| {
            (entries.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())).collect()
        })
        .unwrap_or_default();
    match status.code() {
        // Stopped: nothing is left, neither the report nor its temporary directory.
        Some(130) => assert!(left.is_empty(), "{left:?}"),
        // Done before the signal came: the report alone.
        Some(0) => assert_eq!(left, ["s"]),
        other => panic!("exit {other:?}: {lines:?}"),
    }
}

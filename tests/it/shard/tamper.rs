//! Shards edited consistently, as a hash cannot tell: `outcomes.json` altered with its
//! `outcomes_sha256` in `shard.json` updated, or `shard.json`'s counts edited. Every such shard
//! is refused cleanly (exit 1, one line on stderr naming the shard directory, the file and what
//! is wrong, nothing written), never merged into a report, and never a panic or an abort.

use std::path::Path;

use serde_json::{Value, json};

use super::{merge_to, quick, shard, shipped_copy};

/// The SHA-256 of `bytes`, in lower-case hexadecimal (as `shard.json` holds it).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest as _;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Writes `outcomes` as the `outcomes.json` of the shard in `dir`, and its hash into the shard's
/// `shard.json`, so that the edit gets past the hash.
pub fn write_outcomes(dir: &Path, outcomes: &[u8]) {
    std::fs::write(dir.join("outcomes.json"), outcomes).unwrap();
    let path = dir.join("shard.json");
    let mut manifest: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    manifest["outcomes_sha256"] = sha256_hex(outcomes).into();
    std::fs::write(&path, manifest.to_string()).unwrap();
}

/// Edits the `outcomes.json` of the shard in `dir` with `alter`, updating its hash.
pub fn alter_outcomes(dir: &Path, alter: impl FnOnce(&mut Value)) {
    let mut value: Value =
        serde_json::from_slice(&std::fs::read(dir.join("outcomes.json")).unwrap()).unwrap();
    alter(&mut value);
    write_outcomes(dir, &serde_json::to_vec(&value).unwrap());
}

/// Edits the `shard.json` of the shard in `dir` with `alter`.
fn alter_manifest(dir: &Path, alter: impl FnOnce(&mut Value)) {
    let path = dir.join("shard.json");
    let mut manifest: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    alter(&mut manifest);
    std::fs::write(&path, manifest.to_string()).unwrap();
}

/// Asserts that `rig merge DIRS --out out` in `d` is refused cleanly: exit 1, one line on
/// stderr that starts `error: ` and says each of `says`, and no `out`.
fn refused_cleanly(d: &Path, dirs: &[&str], says: &[&str]) {
    let (code, stderr) = merge_to(d, dirs, "out", &[]);
    assert_eq!(code, Some(1), "{says:?}: {stderr}");
    assert_eq!(stderr.lines().count(), 1, "{says:?}: {stderr}");
    assert!(stderr.starts_with("error: "), "{says:?}: {stderr}");
    for s in says {
        assert!(stderr.contains(s), "'{s}' not in: {stderr}");
    }
    assert!(!d.join("out").exists(), "{says:?}: a report was written");
}

/// The score of method `m` (which succeeded) in the stored trial `t`.
fn method(t: &mut Value, m: usize) -> &mut Value {
    &mut t["methods"][m][1]["Ok"]
}

/// An edit of a stored trial (the first of a shard), and what its refusal must say.
type Edit = (&'static str, fn(&mut Value));

/// For each edit, a fresh copy of the shards `s0`, `s1` under `d` with `s0`'s first trial
/// edited: the merge must refuse it cleanly, naming `s0`, `outcomes.json`, `prefix` (the trial)
/// and what the edit says.
fn each_refused(d: &Path, prefix: &str, edits: &[Edit]) {
    let good = std::fs::read(d.join("s0/outcomes.json")).unwrap();
    for (says, edit) in edits {
        alter_outcomes(&d.join("s0"), |v| edit(&mut v[0]));
        refused_cleanly(
            d,
            &["s0", "s1"],
            &[&format!("error: s0: outcomes.json: {prefix}"), says],
        );
        write_outcomes(&d.join("s0"), &good);
    }
    // Unedited, the shards merge.
    let (code, stderr) = merge_to(d, &["s0", "s1"], "out", &[]);
    assert_eq!(code, Some(0), "{stderr}");
}

#[test]
fn stored_measurements_counts_and_scores_no_run_gives_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("a.toml"), quick(2, 1)).unwrap();
    shard(d, "a.toml", 0, 2, "s0");
    shard(d, "a.toml", 1, 2, "s1");
    let edits: &[Edit] = &[
        // Issue 23, finding 10: each of what went into the merged report and data/.
        (
            "method 'point': its score against the truth (mean -1249.8 mm)",
            |t| method(t, 0)["truth"]["position"]["mean_m"] = json!(-1.2498),
        ),
        ("views_measured 1198 of views_commanded 82", |t| {
            t["views_measured"] = json!(1198)
        }),
        ("views_measured 18446744073709551615", |t| {
            t["views_measured"] = json!(u64::MAX)
        }),
        (
            "sample 0 of group 'table_x': joint 'table_x' = 50 m is outside the joint's range",
            |t| t["data"]["samples"][0]["q"][0] = json!(50.0),
        ),
        (
            "sample 0 of group 'pan', end 'plate_left': column 'y' = 1e300 m is outside ±10000 m",
            |t| t["data"]["samples"][12]["points"][0]["point_in_world"][1] = json!(1e300),
        ),
        // A huge count, and counts that do not add up.
        (
            "lost_by_group: 1000000000000 views of group 'pan' lost for 'too oblique'",
            |t| {
                t["lost_by_group"] =
                    json!([{"group": "pan", "cause": "too oblique", "views": 1_000_000_000_000u64}])
            },
        ),
        (
            "views of 'plate_left': 41 measured and 1 lost of 41 commanded",
            |t| t["views"][0]["lost"] = json!([["too oblique", 1]]),
        ),
        (
            "views of 'plate_right': 4000 measured and 0 lost of 4000 commanded, where the plan commands 41",
            |t| {
                t["views"][1]["commanded"] = json!(4000);
                t["views"][1]["measured"] = json!(4000);
            },
        ),
        // Measurements the plan does not make, or that a file could not hold.
        (
            "sample 99 of group 'pan': not a configuration the plan commands",
            |t| t["data"]["samples"][12]["id"] = json!(99),
        ),
        (
            "sample 0 of group 'table_x': joint values other than those the plan commands",
            |t| t["data"]["samples"][0]["q"][0] = json!(-0.1),
        ),
        ("covariance (cov_*_m2) is not positive definite", |t| {
            t["data"]["samples"][0]["points"][0]["covariance_m2"][0] = json!(-1e-8)
        }),
        (
            "end 'plate_left': a covariance (cov_*_m2) = 1e-320 is too small to write in a measurement file",
            |t| t["data"]["samples"][0]["points"][0]["covariance_m2"][3] = json!(1e-320),
        ),
        // Of a held-out row, which no recomputed figure depends on: the instrument's own.
        (
            "sample 0 of group 'test', end 'plate_left': a line number, orientation or covariance other than its instrument gives",
            |t| t["data"]["samples"][36]["points"][0]["covariance_m2"][4] = json!(1.0),
        ),
        (
            "end 'plate_right': a line number, orientation or covariance other than its instrument gives",
            |t| t["data"]["samples"][3]["points"][1]["line"] = json!(12),
        ),
        // Figures no model or measurement of the trial gives.
        ("bound_rms_m is 1e300 m", |t| {
            t["bound_rms_m"] = json!(1e300)
        }),
        ("bound_rms_m is none", |t| t["bound_rms_m"] = Value::Null),
        (
            "method 'point': its score against the measured test points (mean 0.01 mm)",
            |t| method(t, 0)["test"]["position"]["mean_m"] = json!(1e-5),
        ),
        ("method 'point': its score against the truth (mean", |t| {
            method(t, 0)["truth"]["joints"][0]["direction_rad"] = json!(0.3)
        }),
        (
            "method 'point': the identified model is not usable: joint 'table_x' has axis (0, 0, 2)",
            |t| method(t, 0)["model"]["joints"][0]["axis"] = json!([0.0, 0.0, 2.0]),
        ),
        // Times no identification takes, or one where none ran.
        ("method 'point': a wall time of -1 s", |t| {
            t["timings"][0]["wall_s"] = json!(-1.0)
        }),
        ("method 'point': a CPU time of 1e300 s", |t| {
            t["timings"][0]["cpu_s"] = json!(1e300)
        }),
        ("method 'point' ran untimed", |t| {
            t["timings"][0] = Value::Null
        }),
        ("1 methods and 0 timings", |t| t["timings"] = json!([])),
        ("method 'point' keeps no output, and one is stored", |t| {
            t["outputs"] = json!([{"stdout": "made up", "stderr": ""}])
        }),
        (
            "method 'point': a refinement report",
            |t| method(t, 0)["refine"] = json!({"termination": "no_descent", "iterations": 1, "initial_chi2": 1.0, "chi2": 1.0, "dof": 1, "model_mismatch": false, "weighted": true, "relative_singular_value": 1.0}),
        ),
    ];
    // A cause of a lost view no instrument gives is refused as the file is read.
    let good = std::fs::read(d.join("s0/outcomes.json")).unwrap();
    alter_outcomes(&d.join("s0"), |v| {
        v[0]["views"][0]["lost"] = json!([["lost in the fog", 1]])
    });
    refused_cleanly(
        d,
        &["s0", "s1"],
        &[
            "error: s0: outcomes.json: ",
            "'lost in the fog' is not a cause of a lost view",
        ],
    );
    write_outcomes(&d.join("s0"), &good);
    each_refused(d, "trial 0: ", edits);
}

#[test]
fn stored_tracker_points_refinements_and_compensations_no_run_gives_are_refused() {
    // The arm and the tracker, with the refined and compensated methods: 2 trials.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = shipped_copy(d, "arm6_tracker.toml", &[("trials = 20", "trials = 2")]);
    let file = file.to_str().unwrap();
    shard(d, file, 0, 2, "s0");
    shard(d, file, 1, 2, "s1");
    let edits: &[Edit] = &[
        (
            "end 'smr': the point is 25 m from the tracker, outside its range widened by its noise",
            |t| t["data"]["samples"][0]["points"][0]["point_in_world"] = json!([0.0, 0.0, 25.0]),
        ),
        (
            "sample 6 of group 'shoulder_pan': approach signs other than those of the plan's moves",
            |t| t["data"]["samples"][6]["approach"][3] = json!(1),
        ),
        (
            "method 'refined': its refinement report (χ² -1 over",
            |t| method(t, 1)["refine"]["chi2"] = json!(-1.0),
        ),
        (
            "method 'refined': its refinement report (χ² 15098.1 over 333 degrees of freedom, no model mismatch",
            |t| method(t, 1)["refine"]["model_mismatch"] = json!(false),
        ),
        ("method 'refined': no refinement report", |t| {
            method(t, 1)["refine"] = Value::Null
        }),
        (
            "method 'compensated': its score against the measured test points (mean -1 mm)",
            |t| method(t, 2)["test"]["position"]["mean_m"] = json!(-1e-3),
        ),
        (
            "method 'compensated': its score against the measured test points (mean 1e104 mm)",
            |t| {
                let p = &mut method(t, 2)["test"]["position"];
                for k in ["mean_m", "rms_m", "max_m"] {
                    p[k] = json!(1e101);
                }
            },
        ),
        (
            "method 'compensated': the stiffness of 'shoulder_lift': its true value",
            |t| method(t, 2)["nongeometric"][2]["truth"] = json!(1.0),
        ),
        (
            "method 'compensated': the stiffness of 'shoulder_lift': its true value",
            |t| method(t, 2)["nongeometric"][2]["relative_error"] = json!(0.5),
        ),
        (
            "method 'compensated': 'elbow' torque: not a stiffness or backlash",
            |t| {
                method(t, 2)["nongeometric"][2]["name"] = json!("elbow");
                method(t, 2)["nongeometric"][2]["quantity"] = json!("torque");
            },
        ),
        ("bound_compensated_rms_m is none", |t| {
            t["bound_compensated_rms_m"] = Value::Null
        }),
        ("method 'point': stiffness and backlash scores", |t| {
            let q = method(t, 2)["nongeometric"][2].clone();
            method(t, 0)["nongeometric"] = json!([q]);
        }),
        // The accuracy test (issue 27): its figures are those of its arrivals, one per cycle
        // and pose.
        (
            "the nominal model's accuracy test: figures its measured positions do not give",
            |t| t["accuracy_nominal"]["Ok"]["poses"][0]["ap_m"] = json!(0.5e-3),
        ),
        (
            "method 'refined': accuracy test: 149 arrivals measured and 0 lost, where the test has 150",
            |t| {
                let a = &mut method(t, 1)["accuracy"]["Ok"]["attained"];
                a.as_array_mut().unwrap().pop();
            },
        ),
        (
            "method 'point': accuracy test: pose 4 measured twice in cycle 0",
            |t| {
                let a = &mut method(t, 0)["accuracy"]["Ok"]["attained"];
                a[1]["pose"] = a[0]["pose"].clone();
            },
        ),
        (
            "method 'point': accuracy test: an arrival (cycle 0, pose 4) outside the test or the sane lengths",
            |t| {
                method(t, 0)["accuracy"]["Ok"]["attained"][0]["measured_in_world"] =
                    json!([0.0, 0.0, 2e4])
            },
        ),
        (
            "method 'compensated': no accuracy test, and the scenario has one",
            |t| method(t, 2)["accuracy"] = Value::Null,
        ),
    ];
    each_refused(d, "trial 0: ", edits);
}

#[test]
fn edited_job_counts_are_refused_before_anything_is_sized_by_them() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("a.toml"), quick(2, 1)).unwrap();
    shard(d, "a.toml", 0, 2, "s0");
    shard(d, "a.toml", 1, 2, "s1");
    // Issue 23, finding 4: an allocation failure (abort) and a capacity overflow (panic).
    for (jobs, says) in [
        (
            json!(1_000_000_000_000u64),
            "s0: shard.json: jobs is 1000000000000, more than the 100000000 trials a run may have",
        ),
        (
            json!(u64::MAX),
            "s0: shard.json: jobs is 18446744073709551615, more than the 100000000",
        ),
        (
            json!(3),
            "s0: shard.json: jobs is 3, and the scenario has 2 trials (sweep points × trials)",
        ),
    ] {
        for s in ["s0", "s1"] {
            alter_manifest(&d.join(s), |m| m["jobs"] = jobs.clone());
        }
        refused_cleanly(d, &["s0", "s1"], &[says]);
    }
    for s in ["s0", "s1"] {
        alter_manifest(&d.join(s), |m| m["jobs"] = json!(2));
    }
    // A trial list of another shard's trials.
    alter_manifest(&d.join("s0"), |m| m["trials"] = json!([[0, 1]]));
    refused_cleanly(
        d,
        &["s0", "s1"],
        &["s0: shard.json: its trials are not those of shard 0/2"],
    );
    alter_manifest(&d.join("s0"), |m| m["trials"] = json!([[0, 0]]));
    let (code, stderr) = merge_to(d, &["s0", "s1"], "out", &[]);
    assert_eq!(code, Some(0), "{stderr}");
}

#[test]
fn a_kept_output_taken_out_of_a_shard_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = quick(2, 1).replace(
        "methods = [\"point\"]",
        "methods = [\"point\", { name = \"talks\", command = [\"sh\", \"-c\", \"echo hello; exit 1\"], keep_output = true }]",
    );
    assert!(text.contains("keep_output"), "{text}");
    std::fs::write(d.join("a.toml"), text).unwrap();
    shard(d, "a.toml", 0, 2, "s0");
    shard(d, "a.toml", 1, 2, "s1");
    // Unedited, the merge writes the outputs (exit 4: the command fails every trial).
    let (code, stderr) = merge_to(d, &["s0", "s1"], "out", &[]);
    assert_eq!(code, Some(4), "{stderr}");
    let kept = std::fs::read_to_string(d.join("out/outputs/talks/trial001.stdout.txt")).unwrap();
    assert_eq!(kept, "hello\n");
    std::fs::remove_dir_all(d.join("out")).unwrap();
    alter_outcomes(&d.join("s0"), |v| v[0]["outputs"][1] = Value::Null);
    refused_cleanly(
        d,
        &["s0", "s1"],
        &[
            "error: s0: outcomes.json: trial 0: ",
            "method 'talks' keeps its output, and none is stored",
        ],
    );
}

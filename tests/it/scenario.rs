//! Whole-rig regression tests: small scenarios through truth → physics → camera → identification
//! → scoring, asserting on the scores; determinism across thread counts; bad scenario files.

use crate::common;

use rig::experiment::runner::{RunOptions, RunResult, run};
use rig::experiment::scenario::{ScenarioSet, parse};
use rig::report::{Summary, summarize};

/// Parses scenario text as if it lived in `scenarios/` (so `../urdf/...` finds the robots).
fn scenario(text: &str) -> ScenarioSet {
    common::scenario(text, "scenarios/test.toml")
}

/// Scenario `text` run on `threads` threads, and its summary.
fn summary_of(text: &str, threads: usize) -> (RunResult, Summary) {
    common::run_and_summarise(&scenario(text), threads)
}

const HEAD: &str = r#"
robot = "../urdf/iis_head.urdf"
seed = 5
[plan.joints.pan]
range_deg = 45
"#;

fn truth_mean_mm(s: &Summary, point: usize) -> f64 {
    s.points[point].methods[0].truth_position_mm.unwrap().mean
}

#[test]
fn ideal_pipeline_adds_no_error_of_its_own() {
    // Rigid physics, noise-free camera: every error below 1e-6 mm.
    let text = std::fs::read_to_string(common::crate_path("scenarios/ideal.toml")).unwrap();
    let text = common::edited(&text, &[("trials = 3", "trials = 2")]);
    let (_, s) = summary_of(&text, 2);
    let m = &s.points[0].methods[0];
    assert_eq!(m.trials_ok, 2);
    let truth = m.truth_position_mm.unwrap();
    let test = m.test_position_mm.unwrap();
    println!(
        "ideal: max held-out error {:e} mm (truth), {:e} mm (measured)",
        truth.max, test.max
    );
    assert!(truth.max < 1e-6, "{} mm", truth.max);
    assert!(test.max < 1e-6, "{} mm", test.max);
    assert!(m.last_axis_deg.unwrap() < 1e-6);
}

#[test]
fn realistic_head_stays_below_a_millimetre() {
    // The paper's real head: with backlash and compliance, the point method's held-out error
    // against the measured test points stays below 1 mm.
    let text = format!("trials = 8\n{HEAD}\n[nongeometric]\npreset = \"realistic\"\n");
    let (_, s) = summary_of(&text, 2);
    let m = &s.points[0].methods[0];
    assert_eq!(m.trials_ok, 8);
    let test = m.test_position_mm.unwrap();
    let truth = m.truth_position_mm.unwrap();
    println!(
        "realistic head: mean {:.3} mm vs measured, {:.3} mm vs truth",
        test.mean, truth.mean
    );
    assert!(test.mean < 1.0 && test.max < 2.0, "{test:?}");
    // And non-geometric error is visible: well above the geometric-only error at this noise.
    assert!(truth.mean > 0.1, "{truth:?}");
}

#[test]
fn error_falls_with_m_without_non_geometric_error_and_levels_off_with_it() {
    let sweep = "[sweep]\nkey = \"plan.samples_per_joint\"\nvalues = [5, 20]\n";
    let geometric = format!("trials = 24\n{HEAD}\n[nongeometric]\npreset = \"kinematic\"\n{sweep}");
    let physical = format!("trials = 24\n{HEAD}\n[nongeometric]\npreset = \"realistic\"\n{sweep}");
    let (_, g) = summary_of(&geometric, 2);
    let (_, p) = summary_of(&physical, 2);
    let g_ratio = truth_mean_mm(&g, 1) / truth_mean_mm(&g, 0);
    let p_ratio = truth_mean_mm(&p, 1) / truth_mean_mm(&p, 0);
    println!(
        "M 5 -> 20: geometric only {:.4} -> {:.4} mm (x{g_ratio:.2}); with non-geometric error {:.4} -> {:.4} mm (x{p_ratio:.2})",
        truth_mean_mm(&g, 0),
        truth_mean_mm(&g, 1),
        truth_mean_mm(&p, 0),
        truth_mean_mm(&p, 1)
    );
    // Noise averages out as 1/√M (×0.5 from 5 to 20) when the model is complete...
    assert!(
        g_ratio < 0.7,
        "geometric-only error fell only by x{g_ratio}"
    );
    // ...but the non-geometric error does not average out.
    assert!(
        p_ratio > 0.8,
        "error with non-geometric error fell by x{p_ratio}"
    );
}

#[test]
fn error_grows_with_backlash() {
    let text = format!(
        "trials = 6\n{HEAD}\n[nongeometric]\npreset = \"realistic\"\n[camera]\nnoise_px = 0.02\n[sweep]\nkey = \"nongeometric.backlash_deg\"\nvalues = [0.0, 0.1, 0.3]\n"
    );
    let (_, s) = summary_of(&text, 2);
    let e: Vec<f64> = (0..3).map(|i| truth_mean_mm(&s, i)).collect();
    println!("backlash 0, 0.1, 0.3 deg: mean held-out error {e:.4?} mm");
    assert!(e[0] < e[1] && e[1] < e[2], "{e:?}");
    assert!(e[2] > 2.0 * e[0], "{e:?}");
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let text = format!(
        "trials = 4\n{HEAD}\n[truth]\nper_trial = true\n[nongeometric]\npreset = \"realistic\"\n[sweep]\nkey = \"camera.noise_px\"\nvalues = [0.1, 0.3]\n"
    );
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = Vec::new();
    for threads in [1, 2] {
        let set = scenario(&text);
        let (result, summary) = common::run_and_summarise(&set, threads);
        let out = dir.path().join(format!("t{threads}"));
        rig::report::write(&set, &result, &summary, &out).unwrap();
        bytes.push((
            std::fs::read(out.join("summary.json")).unwrap(),
            std::fs::read(out.join("trials.csv")).unwrap(),
            std::fs::read(out.join("data/point01_trial003.csv")).unwrap(),
        ));
    }
    assert!(bytes[0] == bytes[1], "1 and 2 threads differ");
}

#[test]
fn the_report_directory_holds_every_output_and_reidentifies() {
    let text = format!(
        "trials = 2\n{HEAD}\n[nongeometric]\npreset = \"kinematic\"\n[sweep]\nkey = \"camera.noise_px\"\nvalues = [0.0, 0.2]\n"
    );
    let set = scenario(&text);
    let result = run(&set, RunOptions::default()).unwrap();
    let summary = summarize(&set, &result);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("stale.txt"), "old").unwrap();
    // A folder of someone else's files is never replaced, and is left as it was.
    let e = rig::report::write(&set, &result, &summary, &out)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("report") && e.contains("not a report of the rig"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("stale.txt")).unwrap(),
        "old"
    );
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // A previous report of the rig (marked by its manifest) is.
    std::fs::write(
        out.join(rig::report::output::MANIFEST),
        "{\"rig_report\": \"scenario\"}",
    )
    .unwrap();
    rig::report::write(&set, &result, &summary, &out).unwrap();
    for f in [
        "summary.json",
        "trials.csv",
        rig::report::output::MANIFEST,
        "nominal.urdf",
        "truth.urdf",
        "calibrated_point.urdf",
        "truth_position_mm.svg",
        "last_axis_deg.svg",
        "data/point00_trial000.csv",
        "data/point01_trial001.csv",
    ] {
        assert!(out.join(f).exists(), "missing {f}");
    }
    assert!(
        !out.join("stale.txt").exists(),
        "the old report is replaced whole"
    );
    let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(leftovers.len(), 1, "no temporary directories left behind");
    // A trial's measurements identify again to exactly the same model.
    let head = common::robot("iis_head");
    let data = rig::measure::measurement::MeasurementSet::read_csv(
        &out.join("data/point01_trial001.csv"),
        &head,
    )
    .unwrap();
    let again = rig::identify::point_method(&head, &data).unwrap();
    let original = result
        .trials
        .iter()
        .find(|t| t.point == 1 && t.trial == 1)
        .unwrap();
    let model = &original.methods[0].result.as_ref().unwrap().model;
    for (a, b) in again.model.joints.iter().zip(&model.joints) {
        assert!((a.axis - b.axis).norm() < 1e-12 && (a.offset_m - b.offset_m).norm() < 1e-12);
    }
    // The true URDF stands in the measurement frame: it scores the model like the run did.
    let truth = rig::model::urdf::load(&out.join("truth.urdf")).unwrap();
    assert_eq!(truth.movable_names(), head.movable_names());
    let svg = std::fs::read_to_string(out.join("truth_position_mm.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("point"));
}

fn error_of(text: &str) -> String {
    parse(text, &common::crate_path("scenarios/bad.toml"))
        .unwrap_err()
        .to_string()
}

#[test]
fn bad_scenario_files_name_the_key() {
    let base = "robot = \"../urdf/iis_head.urdf\"\n";
    for (extra, expected) in [
        ("trails = 3\n", "unknown field `trails`"),
        ("[camera]\nnoize_px = 0.1\n", "unknown field `noize_px`"),
        (
            "trials = \"many\"\n",
            "bad.toml:2:10: trials: invalid type: string \"many\", expected usize",
        ),
        (
            "[camera]\nnoise_px = -0.1\n",
            "bad.toml: camera.noise_px: must be 0 or a number from 1e-6 to 100 (got -0.1)",
        ),
        (
            "[plan]\nsamples_per_joint = 2\n",
            "bad.toml: plan.samples_per_joint: must be from 3 to 1000 (got 2)",
        ),
        (
            "[plan.joints.pan]\nrange_deg = [-100, 100]\n",
            "bad.toml: plan.joints.pan.range_deg: [-100, 100] leaves the joint's limits [-90, 90]",
        ),
        (
            "[plan.joints.pann]\nrange_deg = 10\n",
            "bad.toml: plan.joints.pann: 'pann' is not a movable joint of 'iis_head'",
        ),
        (
            "[nongeometric.joints.tlit]\nbacklash_deg = 0.1\n",
            "bad.toml: nongeometric.joints.tlit: 'tlit' is not a movable joint",
        ),
        (
            "[nongeometric.joints.pan]\nbacklash_mm = 0.1\n",
            "bad.toml: nongeometric.joints.pan.backlash_mm: 'pan' is revolute",
        ),
        (
            "[nongeometric]\nbacklash_deg = -1\n",
            "bad.toml: nongeometric.backlash_deg: must be a finite number from 0 to 5.72958 (got -1)",
        ),
        (
            "[nongeometric]\npreset = \"kinematic\"\nbacklash_deg = 0.1\n",
            "bad.toml: nongeometric: the kinematic preset simulates no physics",
        ),
        (
            "[plan.joints.table_x]\nrange_deg = 10\n",
            "bad.toml: plan.joints.table_x: unexpected range_deg (a prismatic joint takes range_mm)",
        ),
        (
            "methods = [\"magic\"]\n",
            "bad.toml: methods: unknown method 'magic'",
        ),
        (
            "[camera]\nmodel = \"lidar\"\n",
            "bad.toml: camera.model: unknown model 'lidar'",
        ),
        (
            "[sweep]\nkey = \"plan.samples_per_joint\"\nvalues = [10, 2]\n",
            "bad.toml: plan.samples_per_joint: must be from 3 to 1000 (got 2)",
        ),
        (
            "[camera]\nmodel = \"gaussian\"\n[sweep]\nkey = \"camera.model\"\nvalues = [1]\n",
            "bad.toml: sweep.key: 'camera.model' holds string, not a number",
        ),
        (
            "[sweep]\nkey = \"camera.model\"\nvalues = [1]\n",
            "sweep (camera.model = 1): invalid type: integer `1`, expected a string",
        ),
        (
            "[sweep]\nkey = \"camera.noize_px\"\nvalues = [0.1]\n",
            "unknown field `noize_px`",
        ),
    ] {
        let e = error_of(&format!("{base}{extra}"));
        assert!(e.contains(expected), "for {extra:?}: got {e}");
        assert!(
            e.starts_with("bad.toml") || e.contains("bad.toml"),
            "names the file: {e}"
        );
    }
    let e = error_of("robot = \"../urdf/missing.urdf\"\n");
    assert!(
        e.contains("bad.toml: robot:") && e.contains("missing.urdf"),
        "{e}"
    );
}

/// A [`rig::experiment::runner::Progress`] that records what the runner told it.
#[derive(Default)]
struct Recorded {
    /// Each `start`'s label and total.
    starts: std::sync::Mutex<Vec<(String, usize)>>,
    advances: std::sync::atomic::AtomicUsize,
    finishes: std::sync::atomic::AtomicUsize,
}

impl rig::experiment::runner::Progress for Recorded {
    fn start(&self, label: &str, total: usize) {
        self.starts.lock().unwrap().push((label.to_string(), total));
    }
    fn advance(&self) {
        self.advances
            .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    }
    fn finish(&self) {
        self.finishes
            .fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    }
}

#[test]
fn a_run_tells_its_observer_of_every_trial_once() {
    use std::sync::atomic::Ordering::SeqCst;
    let text = format!(
        "trials = 3\n{HEAD}\n[nongeometric]\npreset = \"kinematic\"\n[sweep]\nkey = \"camera.noise_px\"\nvalues = [0.0, 0.2]\n"
    );
    let set = scenario(&text);
    for (shard, label, total) in [
        (None, "test", 6),
        (
            Some(rig::experiment::shard::Shard { index: 1, count: 2 }),
            "test shard 1/2",
            3,
        ),
    ] {
        let seen = Recorded::default();
        let options = RunOptions {
            threads: Some(2),
            progress: &seen,
            shard,
        };
        let result = run(&set, options).unwrap();
        assert_eq!(result.trials.len(), total);
        assert_eq!(*seen.starts.lock().unwrap(), [(label.to_string(), total)]);
        assert_eq!(seen.advances.load(SeqCst), total, "{label}");
        assert_eq!(seen.finishes.load(SeqCst), 1, "{label}");
    }
}

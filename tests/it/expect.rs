//! Expectations in scenario files (`[[expect]]`): refused before the run when they cannot be
//! checked, checked after it (exit code 3 when one fails, the report still written), printed with
//! their measured values, and written as JUnit XML (`--junit`); the check itself on a hand-made
//! summary.

use std::path::Path;

use quick_xml::events::Event;

use crate::common::{self, head_urdf, rig_command};
use rig::experiment::scenario::{Expectation, Method};
use rig::report::expect::{EXIT_EXPECTATION_FAILED, check};
use rig::report::{Figure, MethodSummary, PointSummary, Summary};

/// A quick scenario: the head, pure kinematics, 0.05 mm point noise, two trials, the point and
/// refined methods; `tables` follow (a `[sweep]`, `[[expect]]` tables).
fn quick(tables: &str) -> String {
    format!(
        "robot = \"{}\"\ntrials = 2\nmethods = [\"point\", \"refined\"]\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"points\"\npoint_noise_mm = 0.05\n{tables}",
        head_urdf()
    )
}

/// Runs `rig scenario s.toml` with `text` as `s.toml` in `dir`, and `extra` arguments; returns
/// (exit code, stdout, stderr).
fn scenario_run(dir: &Path, text: &str, extra: &[&str]) -> (Option<i32>, String, String) {
    std::fs::write(dir.join("s.toml"), text).unwrap();
    let mut args = vec!["scenario", "s.toml", "--out", "out", "--threads", "2"];
    args.extend_from_slice(extra);
    let out = rig_command(dir, &args).output().expect("rig runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

const HOLDS: &str = "[[expect]]\nmethod = \"point\"\nmetric = \"truth_position_mm.mean\"\nmax = 10\nmin = 1e-6\n[[expect]]\nmetric = \"trials\"\nmin = 2\nmax = 2\n";
const CANNOT_HOLD: &str =
    "[[expect]]\nmethod = \"refined\"\nmetric = \"truth_position_mm.mean\"\nmax = 1e-9\n";

#[test]
fn expectations_that_hold_pass_and_exit_0_with_their_values() {
    let dir = tempfile::tempdir().unwrap();
    let (code, stdout, stderr) = scenario_run(dir.path(), &quick(HOLDS), &[]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stdout.contains("expectations: 2 passed, 0 failed"),
        "{stdout}"
    );
    let line = (stdout.lines())
        .find(|l| l.contains("expect[0]"))
        .expect("expect[0] listed");
    assert!(
        line.contains("passed")
            && line.contains("point truth_position_mm.mean in [1e-6, 10]")
            && line.contains("measured 0."),
        "{line}"
    );
    assert!(
        stdout.contains("passed  expect[1]: trials in [2, 2] (measured 2)"),
        "{stdout}"
    );
    assert!(dir.path().join("out/summary.json").is_file());
}

#[test]
fn an_expectation_that_cannot_hold_exits_3_naming_it_and_the_report_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let text = quick(&format!("{HOLDS}{CANNOT_HOLD}"));
    let (code, stdout, stderr) = scenario_run(dir.path(), &text, &[]);
    assert_eq!(code, Some(i32::from(EXIT_EXPECTATION_FAILED)), "{stderr}");
    assert_eq!(EXIT_EXPECTATION_FAILED, 3);
    assert!(
        stdout.contains("expectations: 2 passed, 1 failed"),
        "{stdout}"
    );
    for out in [&stdout, &stderr] {
        let line = (out.lines())
            .find(|l| l.contains("expect[2]"))
            .unwrap_or_else(|| panic!("expect[2] named in {out}"));
        assert!(
            line.contains("refined truth_position_mm.mean <= 1e-9") && line.contains("measured 0."),
            "{line}"
        );
    }
    assert!(stdout.contains("FAILED  expect[2]"), "{stdout}");
    assert!(
        stderr.contains("1 of 3 expectations failed (exit code 3)"),
        "{stderr}"
    );
    assert!(!stderr.contains("error:"), "{stderr}");
    // With stdout a pipe whose reader has gone, the exit code still says so.
    let mut child = rig_command(dir.path(), &["scenario", "s.toml", "--out", "out"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let closed = child.wait_with_output().unwrap();
    let closed_err = String::from_utf8_lossy(&closed.stderr);
    assert_eq!(closed.status.code(), Some(3), "{closed_err}");
    assert!(closed_err.contains("expect[2]"), "{closed_err}");
    // The report is written whole, as for a run without expectations.
    let summary = std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&summary).unwrap();
    let mean = json["points"][0]["methods"][1]["truth_position_mm"]["mean"]
        .as_f64()
        .unwrap();
    assert!(mean > 1e-9, "{mean}");
    assert!(dir.path().join("out/trials.csv").is_file());
}

/// The `<testcase>` names in a JUnit file, each with whether it holds a `<failure>`, and the
/// suite's (name, tests, failures) attributes.
fn parse_junit(xml: &str) -> (Vec<(String, bool)>, [String; 3]) {
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut cases: Vec<(String, bool)> = Vec::new();
    let mut suite = [String::new(), String::new(), String::new()];
    let attr = |e: &quick_xml::events::BytesStart, name: &str| -> String {
        let a = e.try_get_attribute(name).unwrap().expect("attribute");
        a.unescape_value().unwrap().into_owned()
    };
    loop {
        match reader
            .read_event()
            .expect("the JUnit file is well-formed XML")
        {
            Event::Start(e) | Event::Empty(e) => match e.name().as_ref() {
                b"testsuite" => {
                    suite = [attr(&e, "name"), attr(&e, "tests"), attr(&e, "failures")];
                }
                b"testcase" => cases.push((attr(&e, "name"), false)),
                b"failure" => {
                    assert!(attr(&e, "message").starts_with("measured "));
                    cases.last_mut().expect("a failure inside a testcase").1 = true;
                }
                _ => {}
            },
            Event::Eof => break,
            _ => {}
        }
    }
    (cases, suite)
}

#[test]
fn the_junit_file_parses_with_one_case_per_expectation_and_sweep_point() {
    let dir = tempfile::tempdir().unwrap();
    // Two sweep points: the expectation without `at` gives two cases, those with `at` one each.
    let tables = format!(
        "[sweep]\nkey = \"camera.point_noise_mm\"\nvalues = [0.05, 0.1]\n{HOLDS}{CANNOT_HOLD}[[expect]]\nmethod = \"point\"\nmetric = \"test_position_mm.rms\"\nmin = 0\nat = 0.1\n"
    );
    let text = quick(&tables).replace("point_noise_mm = 0.05\n", "");
    let (code, stdout, stderr) = scenario_run(dir.path(), &text, &["--junit", "ci/junit.xml"]);
    assert_eq!(code, Some(3), "{stderr}");
    assert!(
        stdout.contains("expectations: 5 passed, 2 failed") && stdout.contains("ci/junit.xml"),
        "{stdout}"
    );
    let xml = std::fs::read_to_string(dir.path().join("ci/junit.xml")).unwrap();
    let (cases, suite) = parse_junit(&xml);
    assert_eq!(suite, ["s".to_string(), "7".into(), "2".into()], "{xml}");
    assert_eq!(cases.len(), 7, "{xml}");
    let failed: Vec<&str> = (cases.iter().filter(|c| c.1))
        .map(|c| c.0.as_str())
        .collect();
    assert_eq!(
        failed,
        [
            "expect[2]: refined truth_position_mm.mean <= 1e-9 at camera.point_noise_mm = 0.05",
            "expect[2]: refined truth_position_mm.mean <= 1e-9 at camera.point_noise_mm = 0.1",
        ]
    );
    assert_eq!(
        cases.last().unwrap().0,
        "expect[3]: point test_position_mm.rms >= 0 at camera.point_noise_mm = 0.1"
    );
    // A --junit destination that is a directory is refused before the run.
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("d")).unwrap();
    let (code, _, stderr) = scenario_run(dir.path(), &quick(HOLDS), &["--junit", "d"]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("d: is a directory"), "{stderr}");
    assert!(!dir.path().join("out").exists(), "nothing run or written");
}

#[test]
fn bad_expectations_are_refused_before_the_run_naming_the_key() {
    let sweep = "[sweep]\nkey = \"camera.point_noise_mm\"\nvalues = [0.05, 0.1]\n";
    let cases: [(&str, &str, &[&str]); 10] = [
        (
            "method = \"point\"\nmetric = \"truth_position_mm.median\"\nmax = 1\n",
            "expect[0].metric",
            &[
                "unknown metric 'truth_position_mm.median'",
                "truth_position_mm.mean",
                "mean_chi2_per_dof",
            ],
        ),
        (
            "metric = \"truth_position_mm.mean\"\nmax = 1\n",
            "expect[0].metric",
            &["unknown metric", "bound_rms_mm", "give a method"],
        ),
        (
            "method = \"pose-all\"\nmetric = \"trials_ok\"\nmin = 1\n",
            "expect[0].method",
            &["'pose-all' is not one of the scenario's methods (point, refined)"],
        ),
        (
            "method = \"point\"\nmetric = \"mean_chi2_per_dof\"\nmax = 2\n",
            "expect[0].metric",
            &["refining methods (refined, compensated) only, not of 'point'"],
        ),
        (
            "method = \"point\"\nmax = 1\n",
            "expect[0].metric",
            &["is missing"],
        ),
        (
            "method = \"point\"\nmetric = \"trials_ok\"\n",
            "expect[0].max",
            &["give min, max or both"],
        ),
        (
            "method = \"point\"\nmetric = \"trials_ok\"\nmin = 2\nmax = 1\n",
            "expect[0].min",
            &["2 is above max 1"],
        ),
        (
            "method = \"point\"\nmetric = \"trials_ok\"\nmax = nan\n",
            "expect[0].max",
            &["must be finite"],
        ),
        (
            "method = \"point\"\nmetric = \"trials_ok\"\nmin = 1\nat = 0.05\n",
            "expect[0].at",
            &["no [sweep]"],
        ),
        (
            "method = \"point\"\nmetric = \"trials_ok\"\nmin = 1\nat = 0.2\n",
            "expect[0].at",
            &["0.2 is not one of the sweep's values (0.05, 0.1)"],
        ),
    ];
    for (i, (table, key, words)) in cases.iter().enumerate() {
        let swept = if i == 9 { sweep } else { "" };
        // A good expectation first, so that the bad one is the second: its index is named.
        let text = quick(&format!(
            "{swept}[[expect]]\nmethod = \"point\"\nmetric = \"trials_ok\"\nmin = 1\n[[expect]]\n{table}"
        ));
        let text = if i == 9 {
            text.replace("point_noise_mm = 0.05\n", "")
        } else {
            text
        };
        let key = key.replace("expect[0]", "expect[1]");
        let e = rig::experiment::scenario::parse(&text, &common::crate_path("scenarios/s.toml"))
            .expect_err(&format!("case {i} refused"))
            .to_string();
        assert!(
            e.contains("s.toml") && e.contains(&format!("{key}: ")),
            "case {i}: {e}"
        );
        for w in *words {
            assert!(e.contains(w), "case {i}: '{w}' not in {e}");
        }
    }
    // An unknown key in an [[expect]] table is refused by name; so is the binary's run, before
    // anything is written.
    let dir = tempfile::tempdir().unwrap();
    let text =
        quick("[[expect]]\nmethod = \"point\"\nmetric = \"trials_ok\"\nmin = 1\nmaximum = 3\n");
    let (code, _, stderr) = scenario_run(dir.path(), &text, &[]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("s.toml") && stderr.contains("maximum"),
        "{stderr}"
    );
    assert!(!dir.path().join("out").exists());
    let text = quick("[[expect]]\nmethod = \"point\"\nmetric = \"bogus\"\nmin = 1\n");
    let (code, _, stderr) = scenario_run(dir.path(), &text, &[]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(
        stderr.contains("expect[0].metric: unknown metric 'bogus'"),
        "{stderr}"
    );
    assert!(!dir.path().join("out").exists());
}

#[test]
fn non_geometric_expectations_name_a_quantity_of_the_robot_and_the_compensated_method() {
    let parse = |method: &str, metric: &str| {
        let text = quick(&format!(
            "[[expect]]\nmethod = \"{method}\"\nmetric = \"{metric}\"\nmax = 0.2\n"
        ))
        .replace(
            "methods = [\"point\", \"refined\"]",
            "methods = [\"point\", \"compensated\"]",
        );
        rig::experiment::scenario::parse(&text, &common::crate_path("scenarios/s.toml"))
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    // A joint's quantity, and a link's about one of its axes.
    parse(
        "compensated",
        "nongeometric.pan.backlash.mean_relative_error",
    )
    .unwrap();
    parse(
        "compensated",
        "nongeometric.verge_left_link about y.stiffness.identified_trials",
    )
    .unwrap();
    let cases = [
        (
            "point",
            "nongeometric.pan.backlash.mean_relative_error",
            "figure of the compensated method only",
        ),
        (
            "compensated",
            "nongeometric.pan2.backlash.mean_relative_error",
            "'pan2' is neither a movable joint of robot 'iis_head'",
        ),
        (
            "compensated",
            "nongeometric.verge_left_link about w.stiffness.identified_trials",
            "'verge_left_link about w' is neither",
        ),
        (
            "compensated",
            "nongeometric.pan.damping.mean_relative_error",
            "QUANTITY stiffness or backlash",
        ),
        (
            "compensated",
            "nongeometric.pan.backlash.mean_identified",
            "FIELD mean_relative_error, identified_trials, not_identifiable_trials",
        ),
    ];
    for (method, metric, words) in cases {
        let e = parse(method, metric).expect_err(metric);
        assert!(
            e.contains("s.toml") && e.contains("expect[0].metric: ") && e.contains(words),
            "{metric}: {e}"
        );
    }
}

#[test]
fn a_non_geometric_expectation_is_checked_against_its_quantity_in_the_summary() {
    let mut m = method("compensated", 3, Some(0.04));
    m.nongeometric = vec![rig::report::summary::QuantitySummary {
        name: "pan".into(),
        quantity: "backlash".into(),
        unit: "rad",
        truth: Some(8.7e-4),
        identified_trials: 3,
        not_identifiable_trials: 0,
        mean_identified: Some(9e-4),
        mean_relative_error: Some(0.034),
        reason: None,
        by_payloads_trials: 0,
    }];
    let summary = Summary {
        scenario: "s".into(),
        description: None,
        robot: "head".into(),
        seed: 1,
        sweep_key: None,
        points: vec![PointSummary {
            held: Vec::new(),
            visible_plan: None,
            value: None,
            trials: 3,
            views_measured: 30,
            views_commanded: 30,
            lost_views: Vec::new(),
            bound_rms_mm: None,
            bound_compensated_rms_mm: None,
            accuracy: None,
            methods: vec![m],
        }],
    };
    let e = |metric: &str, max: f64| Expectation {
        metric: metric.into(),
        method: Some(Method::Compensated.into()),
        min: None,
        max: Some(max),
        at: None,
    };
    let results = check(
        &[
            e("nongeometric.pan.backlash.mean_relative_error", 0.05),
            e("nongeometric.pan.backlash.mean_relative_error", 0.03),
            e("nongeometric.pan.backlash.identified_trials", 3.0),
            e("nongeometric.tilt.backlash.mean_relative_error", 0.05),
        ],
        &summary,
    );
    let measured: Vec<_> = results
        .iter()
        .map(|r| (r.passed, r.measured.clone()))
        .collect();
    assert_eq!(measured[0], (true, Ok(0.034)));
    assert_eq!(measured[1], (false, Ok(0.034)));
    assert_eq!(measured[2], (true, Ok(3.0)));
    // A quantity the summary does not hold fails, with the reason.
    assert!(!measured[3].0);
    assert!(
        measured[3]
            .1
            .as_ref()
            .is_err_and(|why| why.contains("has no nongeometric.tilt"))
    );
}

/// A method's summary with the given trials and mean held-out error against the truth.
fn method(name: &str, trials_ok: usize, truth_mean_mm: Option<f64>) -> MethodSummary {
    MethodSummary {
        method: name.into(),
        trials_ok,
        failures: if trials_ok == 0 {
            vec![("too few views".into(), 3)]
        } else {
            vec![]
        },
        truth_position_mm: truth_mean_mm.map(|mean| Figure {
            mean,
            rms: mean * 1.2,
            max: mean * 3.0,
        }),
        test_position_mm: None,
        last_axis_deg: None,
        last_axes: vec![],
        joints: vec![],
        rms_over_bound: None,
        model_mismatch_trials: None,
        mean_chi2_per_dof: None,
        undetermined: vec![],
        nongeometric: vec![],
        accuracy: None,
    }
}

fn expectation(
    metric: &str,
    method: Option<Method>,
    min: Option<f64>,
    max: Option<f64>,
    at: Option<f64>,
) -> Expectation {
    Expectation {
        metric: metric.into(),
        method: method.map(Into::into),
        min,
        max,
        at,
    }
}

#[test]
fn the_check_of_a_hand_made_summary_gives_the_exact_verdicts() {
    let point = |value: f64, methods: Vec<MethodSummary>| PointSummary {
        held: Vec::new(),
        visible_plan: None,
        value: Some(value),
        trials: 3,
        views_measured: 30,
        views_commanded: 36,
        lost_views: Vec::new(),
        bound_rms_mm: None,
        bound_compensated_rms_mm: None,
        accuracy: None,
        methods,
    };
    let summary = Summary {
        scenario: "s".into(),
        description: None,
        robot: "head".into(),
        seed: 1,
        sweep_key: Some("nongeometric.backlash_deg".into()),
        points: vec![
            point(
                0.0,
                vec![
                    method("point", 3, Some(0.25)),
                    method("refined", 3, Some(0.1)),
                ],
            ),
            point(
                0.3,
                vec![method("point", 0, None), method("refined", 3, Some(0.4))],
            ),
        ],
    };
    let p = Some(Method::Point);
    let r = Some(Method::Refined);
    let expectations = [
        // 0: bounds are inclusive: 0.25 <= 0.25 passes at 0; at 0.3 the point method failed
        // every trial, so the figure is absent: failed, with the reason.
        expectation("truth_position_mm.mean", p, None, Some(0.25), None),
        // 1: only at 0.3: 0.4 > 0.35 fails.
        expectation("truth_position_mm.mean", r, None, Some(0.35), Some(0.3)),
        // 2: a minimum: 0.12 >= 0.12 at 0 (rms = 1.2 mean), 0.48 at 0.3.
        expectation("truth_position_mm.rms", r, Some(0.12), None, None),
        // 3: a point figure: 30 in [30, 30].
        expectation("views_measured", None, Some(30.0), Some(30.0), None),
        // 4: a figure the method does not have (no test rows): failed, with the reason.
        expectation("test_position_mm.mean", r, None, Some(1.0), Some(0.0)),
        // 5: trials_ok is there even when every trial failed: 0 < 1 fails.
        expectation("trials_ok", p, Some(1.0), None, Some(0.3)),
        // 6: a point figure the point lacks (no covariances).
        expectation("bound_rms_mm", None, None, Some(1.0), Some(0.0)),
    ];
    let results = check(&expectations, &summary);
    let got: Vec<(usize, usize, Result<f64, String>, bool)> = (results.iter())
        .map(|r| (r.index, r.point, r.measured.clone(), r.passed))
        .collect();
    let absent = |s: &str| Err::<f64, String>(s.to_string());
    assert_eq!(
        got,
        vec![
            (0, 0, Ok(0.25), true),
            (
                0,
                1,
                absent(
                    "method 'point' failed every trial at this point, so it has no truth_position_mm.mean (too few views)"
                ),
                false
            ),
            (1, 1, Ok(0.4), false),
            (2, 0, Ok(0.1 * 1.2), true),
            (2, 1, Ok(0.4 * 1.2), true),
            (3, 0, Ok(30.0), true),
            (3, 1, Ok(30.0), true),
            (
                4,
                0,
                absent("method 'refined' has no test_position_mm.mean here"),
                false
            ),
            (5, 1, Ok(0.0), false),
            (6, 0, absent("this point has no bound_rms_mm"), false),
        ]
    );
    let text = rig::report::expect::section(&results, summary.sweep_key.as_deref());
    assert!(text.contains("expectations: 5 passed, 5 failed"), "{text}");
    assert!(
        text.contains("FAILED  expect[1]: refined truth_position_mm.mean <= 0.35 at nongeometric.backlash_deg = 0.3 (measured 0.4)"),
        "{text}"
    );
}

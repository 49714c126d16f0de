//! External methods in scenarios (`methods = [{ name, command, timeout_s }]`): the rig's own
//! `rig identify` as the external command scores exactly as the built-in method does, and a
//! command that fails, hangs, writes nothing or writes garbage is a failed trial with its reason,
//! never a failed run; bad method tables are refused naming the key.

use rig::experiment::runner::RunResult;

use crate::common::{self, head_urdf};

/// The head, pure kinematics, 0.05 mm point noise, `trials` trials, with `methods` (TOML).
fn scenario_text(trials: usize, methods: &str) -> String {
    format!(
        "robot = \"{}\"\ntrials = {trials}\nmethods = {methods}\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"points\"\npoint_noise_mm = 0.05\n",
        head_urdf()
    )
}

/// An external method running `rig identify` with `extra` arguments (`--method refined`),
/// handing back its calibrated robot in the measurement frame as `{out}/calibrated.urdf`.
fn rig_identify(name: &str, extra: &str) -> String {
    format!(
        "{{ name = \"{name}\", command = [\"sh\", \"-c\", \"'{}' identify --urdf '{{urdf}}' --data '{{data}}' --out '{{out}}/rig' {extra} > /dev/null && mv '{{out}}/rig/calibrated_measurement_frame.urdf' '{{out}}/calibrated.urdf'\"], timeout_s = 60 }}",
        env!("CARGO_BIN_EXE_rig")
    )
}

fn run(text: &str) -> RunResult {
    common::run(&common::scenario(text, "scenarios/external.toml"), 2)
}

#[test]
fn rig_identify_as_an_external_method_scores_as_the_built_in_method() {
    let methods = format!(
        "[\"point\", \"refined\", {}, {}]",
        rig_identify("ext-point", ""),
        rig_identify("ext-refined", "--method refined")
    );
    let result = run(&scenario_text(4, &methods));
    assert_eq!(result.trials.len(), 4);
    for t in &result.trials {
        let score = |k: usize| {
            let m = &t.methods[k];
            m.result
                .as_ref()
                .unwrap_or_else(|e| panic!("trial {} {}: {e}", t.trial, m.method.name()))
        };
        for (builtin, external) in [(0, 2), (1, 3)] {
            let (b, e) = (score(builtin), score(external));
            let (bp, ep) = (&b.truth.position, &e.truth.position);
            for (x, y) in [
                (bp.mean_m, ep.mean_m),
                (bp.rms_m, ep.rms_m),
                (bp.max_m, ep.max_m),
            ] {
                // 1e-9 mm.
                assert!((x - y).abs() <= 1e-12, "trial {}: {x} against {y}", t.trial);
            }
            let (bt, et) = (b.test.as_ref().unwrap(), e.test.as_ref().unwrap());
            assert!((bt.position.mean_m - et.position.mean_m).abs() <= 1e-12);
        }
    }
}

/// The failure reason of the only method in every trial of `text`.
fn reasons(text: &str) -> Vec<String> {
    run(text)
        .trials
        .iter()
        .map(|t| match &t.methods[0].result {
            Ok(_) => panic!("trial {} succeeded", t.trial),
            Err(e) => e.to_string(),
        })
        .collect()
}

fn shell(name: &str, script: &str, timeout_s: f64) -> String {
    format!(
        "[{{ name = \"{name}\", command = [\"sh\", \"-c\", \"{script}\", \"sh\", \"{{out}}\"], timeout_s = {timeout_s} }}]"
    )
}

#[test]
fn a_failing_hanging_or_garbage_writing_command_is_a_failed_trial_with_its_reason() {
    let cases = [
        (
            shell(
                "fails",
                "echo first >&2; echo the real cause >&2; exit 3",
                10.0,
            ),
            vec![
                "command 'fails'",
                "exit status: 3",
                "first | the real cause",
            ],
        ),
        (
            shell("hangs", "echo waiting >&2; sleep 30", 0.3),
            vec!["command 'hangs'", "timed out after 0.3 s", "waiting"],
        ),
        (
            shell("silent", "true", 10.0),
            vec!["command 'silent'", "wrote no {out}/calibrated.urdf"],
        ),
        (
            shell("garbage", "echo not a robot > $1/calibrated.urdf", 10.0),
            vec!["command 'garbage'", "{out}/calibrated.urdf"],
        ),
        (
            "[{ name = \"missing\", command = [\"/no/such/program\"] }]".to_string(),
            vec!["command 'missing'", "cannot start '/no/such/program'"],
        ),
    ];
    for (methods, words) in cases {
        let reasons = reasons(&scenario_text(2, &methods));
        assert_eq!(reasons.len(), 2);
        // The same words in every trial: the temporary directory is not named.
        assert_eq!(reasons[0], reasons[1]);
        assert!(!reasons[0].contains("rig-external-"), "{}", reasons[0]);
        for r in &reasons {
            for w in &words {
                assert!(r.contains(w), "'{w}' not in: {r}");
            }
        }
    }
}

#[test]
fn a_calibrated_urdf_that_is_not_the_nominal_robot_is_refused_naming_the_difference() {
    // A URDF of another robot (the arm), and the head with a non-finite origin.
    let arm = common::crate_path("urdf/arm6.urdf");
    let head = std::fs::read_to_string(common::crate_path("urdf/iis_head.urdf")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let nan_head = dir.path().join("nan_head.urdf");
    std::fs::write(
        &nan_head,
        common::edited(
            &head,
            &[("<origin xyz=\"0 0.125 0.03\"", "<origin xyz=\"0 nan 0.03\"")],
        ),
    )
    .unwrap();
    for (file, words) in [
        (arm, vec!["movable joint 0"]),
        (nan_head, vec!["calibrated.urdf", "finite"]),
    ] {
        let script = format!("cp {} $1/calibrated.urdf", file.display());
        let reasons = reasons(&scenario_text(1, &shell("other", &script, 10.0)));
        for w in &words {
            assert!(reasons[0].contains(w), "'{w}' not in: {}", reasons[0]);
        }
    }
}

#[test]
fn bad_method_tables_are_refused_naming_the_key() {
    let cases = [
        ("[{ name = \"x\" }]", "methods[0].command", "is missing"),
        (
            "[{ name = \"point\", command = [\"true\"] }]",
            "methods[0].name",
            "built-in method's name",
        ),
        (
            "[{ name = \"a b\", command = [\"true\"] }]",
            "methods[0].name",
            "letters, digits",
        ),
        (
            "[{ name = \"x\", command = [] }]",
            "methods[0].command",
            "non-empty array",
        ),
        (
            "[{ name = \"x\", command = [\"\"] }]",
            "methods[0].command",
            "non-empty string",
        ),
        (
            "[{ name = \"x\", command = [\"true\"], timeout_s = -1 }]",
            "methods[0].timeout_s",
            "from 0.001 to 86400 (got -1)",
        ),
        (
            "[{ name = \"x\", command = [\"true\"], timout_s = 1 }]",
            "methods[0].timout_s",
            "unknown key",
        ),
        (
            "[{ name = \"x\", command = [\"true\"] }, { name = \"x\", command = [\"true\"] }]",
            "methods[1]",
            "named twice",
        ),
        ("[3]", "methods[0]", "a method's name or a table"),
        ("[\"pointy\"]", "methods", "unknown method 'pointy'"),
    ];
    for (methods, key, words) in cases {
        let text = scenario_text(1, methods);
        let e = rig::experiment::scenario::parse(&text, &common::crate_path("scenarios/s.toml"))
            .expect_err(methods)
            .to_string();
        assert!(
            e.contains("s.toml") && e.contains(&format!("{key}: ")) && e.contains(words),
            "{methods}: {e}"
        );
    }
    // A built-in method may be written as a table too.
    let text = scenario_text(1, "[{ name = \"refined\" }]");
    let set =
        rig::experiment::scenario::parse(&text, &common::crate_path("scenarios/s.toml")).unwrap();
    assert_eq!(set.points[0].methods[0].name(), "refined");
}

/// A Rust identifier, as `examples/custom_identifier.rs` has it: Method-I refined.
#[derive(Debug)]
struct Refined;

impl rig::identify::identifier::Identifier for Refined {
    fn name(&self) -> &str {
        "mine"
    }

    fn identify(
        &self,
        nominal: &rig::model::robot::Robot,
        data: &rig::measure::measurement::MeasurementSet,
    ) -> Result<rig::identify::identifier::Identified, rig::identify::identifier::IdentifierError>
    {
        let start = rig::identify::point_method(nominal, data)?;
        let (model, report) = rig::identify::refine::refine(nominal, data, &start.model)?;
        Ok(rig::identify::identifier::Identified {
            identification: rig::identify::Identification {
                model,
                fits: start.fits,
                compensation: None,
                held: Vec::new(),
            },
            refine: Some(report),
        })
    }
}

/// A Rust identifier that refuses every data set.
#[derive(Debug)]
struct Refuses;

impl rig::identify::identifier::Identifier for Refuses {
    fn name(&self) -> &str {
        "refuses"
    }

    fn identify(
        &self,
        _: &rig::model::robot::Robot,
        _: &rig::measure::measurement::MeasurementSet,
    ) -> Result<rig::identify::identifier::Identified, rig::identify::identifier::IdentifierError>
    {
        Err(rig::identify::identifier::IdentifierError::Failed(
            "not today".into(),
        ))
    }
}

#[test]
fn a_rust_identifier_runs_through_the_scenario_like_a_built_in_one() {
    use rig::experiment::scenario::MethodSpec;
    let mut set = common::scenario(&scenario_text(3, "[\"refined\"]"), "scenarios/rust.toml");
    set.points[0]
        .methods
        .push(MethodSpec::Custom(std::sync::Arc::new(Refined)));
    set.points[0]
        .methods
        .push(MethodSpec::Custom(std::sync::Arc::new(Refuses)));
    // The same on one thread as on two.
    let one = common::run(&set, 1);
    let two = common::run(&set, 2);
    for (a, b) in one.trials.iter().zip(&two.trials) {
        let score = |t: &rig::experiment::runner::TrialOutcome, k: usize| {
            t.methods[k].result.as_ref().unwrap().truth.position.mean_m
        };
        assert_eq!(score(a, 0), score(a, 1), "trial {}", a.trial);
        assert_eq!(score(a, 1), score(b, 1));
        assert_eq!(a.methods[1].method.name(), "mine");
        match &a.methods[2].result {
            Err(e) => assert_eq!(e.to_string(), "not today"),
            Ok(_) => panic!("refused"),
        }
    }
    // Its χ² is summarised like the built-in refinement's.
    let summary = rig::report::summarize(&set, &one);
    let methods = &summary.points[0].methods;
    assert_eq!(methods[1].method, "mine");
    assert_eq!(methods[1].truth_position_mm, methods[0].truth_position_mm);
    assert_eq!(methods[2].trials_ok, 0);
}

#[test]
fn the_example_external_identifier_runs_from_its_scenario_file() {
    example_external_scores_as_the_point_method("");
}

#[test]
fn the_example_external_identifier_reads_a_scenarios_couplings_from_its_data() {
    // {data} holds the controller's tilt values and states the coupling on its first line; the
    // script hands it to rig identify, which scores as the point method (the values round-trip
    // through the coupling and their 17 digits). Without it, rig identify refuses the pan
    // sweep, whose file moves the tilt.
    example_external_scores_as_the_point_method("\n[couplings]\ntilt = \"tilt + 0.5*pan\"\n");
}

/// examples/external.toml with `extra` appended, at 2 trials, its script beside it; the
/// script is told where the rig binary is through `RIG`, set for the command alone. Its
/// held-out error is the point method's in every trial.
fn example_external_scores_as_the_point_method(extra: &str) {
    let text =
        std::fs::read_to_string(common::crate_path("examples/external.toml")).unwrap() + extra;
    let command = format!(
        "command = [\"env\", \"RIG={}\", \"sh\",",
        env!("CARGO_BIN_EXE_rig")
    );
    let text = common::edited(
        &text,
        &[
            ("trials = 10", "trials = 2"),
            ("command = [\"sh\",", &command),
        ],
    );
    assert!(
        text.contains("RIG="),
        "the example's command changed: {text}"
    );
    let set = common::scenario(&text, "examples/external.toml");
    let result = common::run(&set, 2);
    for t in &result.trials {
        let mean = |k: usize| {
            let m = &t.methods[k];
            m.result
                .as_ref()
                .unwrap_or_else(|e| panic!("{}: {e}", m.method.name()))
                .truth
                .position
                .mean_m
        };
        assert!((mean(0) - mean(1)).abs() <= 1e-12, "trial {}", t.trial);
    }
}

/// A Rust identifier that counts the held-out samples it is given, then identifies by the point
/// method.
#[derive(Debug, Default)]
struct Peeks(std::sync::atomic::AtomicUsize);

impl rig::identify::identifier::Identifier for Peeks {
    fn name(&self) -> &str {
        "peeks"
    }

    fn identify(
        &self,
        nominal: &rig::model::robot::Robot,
        data: &rig::measure::measurement::MeasurementSet,
    ) -> Result<rig::identify::identifier::Identified, rig::identify::identifier::IdentifierError>
    {
        let test = data.group(rig::measure::measurement::Group::Test).count();
        self.0.fetch_add(test, std::sync::atomic::Ordering::Relaxed);
        let identification = rig::identify::point_method(nominal, data)?;
        Ok(rig::identify::identifier::Identified {
            identification,
            refine: None,
        })
    }
}

#[test]
fn the_held_out_rows_are_withheld_from_every_identifier_but_the_rigs_own() {
    use rig::experiment::scenario::MethodSpec;
    // An external command that fails when its data hold a `test` row, else runs rig identify.
    let external = rig_identify("ext-point", "").replacen(
        "\"sh\", \"-c\", \"",
        "\"sh\", \"-c\", \"if grep -q '^test,' '{data}'; then echo saw test rows >&2; exit 9; fi; ",
        1,
    );
    assert!(external.contains("grep -q"), "{external}");
    let mut set = common::scenario(
        &scenario_text(3, &format!("[\"point\", {external}]")),
        "scenarios/withheld.toml",
    );
    let peeks = std::sync::Arc::new(Peeks::default());
    set.points[0]
        .methods
        .push(MethodSpec::Custom(peeks.clone()));
    let result = common::run(&set, 2);
    assert_eq!(peeks.0.load(std::sync::atomic::Ordering::Relaxed), 0);
    for t in &result.trials {
        let test_rows = (t.data.samples.iter())
            .filter(|s| s.group == rig::measure::measurement::Group::Test)
            .count();
        assert!(
            test_rows >= 10,
            "trial {}: {test_rows} test samples",
            t.trial
        );
        let point = t.methods[0].result.as_ref().expect("point");
        for k in [1, 2] {
            let m = &t.methods[k];
            let score = (m.result.as_ref()).unwrap_or_else(|e| panic!("{}: {e}", m.method.name()));
            // The rig still scores them on the rows it kept: as the built-in method, 1e-9 mm.
            let (a, b) = (&point.test.as_ref().unwrap(), &score.test.as_ref().unwrap());
            assert!((a.position.mean_m - b.position.mean_m).abs() <= 1e-12);
            assert_eq!(a.position.count, b.position.count);
        }
    }
}

#[test]
fn a_method_that_fails_every_trial_is_reported_as_failed_beside_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let methods = "[\"point\", { name = \"never\", command = [\"sh\", \"-c\", \"echo no luck >&2; exit 1\"] }]";
    let text = scenario_text(2, methods);
    std::fs::write(d.join("s.toml"), &text).unwrap();
    let (code, stderr) = common::rig_exit(d, &["scenario", "s.toml", "--out", "r"]);
    assert_eq!(code, Some(4), "{stderr}");
    assert!(
        stderr.contains("method 'never' succeeded in no trial (2 of 2: command 'never': failed (exit status: 1); its standard error ends: no luck): in the report as failed, beside the others' results (exit code 4)"),
        "{stderr}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("r/summary.json")).unwrap()).unwrap();
    let methods = &summary["points"][0]["methods"];
    assert_eq!(methods[0]["method"], "point");
    assert_eq!(methods[0]["trials_ok"], 2);
    let mean = methods[0]["truth_position_mm"]["mean"].as_f64().unwrap();
    assert!(mean > 0.0 && mean < 0.5, "point's held-out error {mean} mm");
    assert_eq!(methods[1]["trials_ok"], 0);
    assert_eq!(methods[1]["failures"][0][1], 2);
    assert!(methods[1]["truth_position_mm"].is_null());
    let rows = std::fs::read_to_string(d.join("r/trials.csv")).unwrap();
    assert_eq!(
        rows.lines()
            .filter(|l| l.contains(",never,failed: command 'never'"))
            .count(),
        2,
        "{rows}"
    );
    assert!(d.join("r/calibrated_point.urdf").is_file());
    assert!(!d.join("r/calibrated_never.urdf").exists());
    // A failed expectation outranks it: exit 3, and the note names both.
    let expect =
        "\n[[expect]]\nmethod = \"point\"\nmetric = \"truth_position_mm.mean\"\nmax = 0.0001\n";
    std::fs::write(d.join("s.toml"), text + expect).unwrap();
    let (code, stderr) = common::rig_exit(d, &["scenario", "s.toml", "--out", "r"]);
    assert_eq!(code, Some(3), "{stderr}");
    assert!(
        stderr.contains("1 of 1 expectations failed")
            && stderr.contains("method 'never' succeeded in no trial"),
        "{stderr}"
    );
    assert!(!stderr.contains("(exit code 4)"), "{stderr}");
}

/// A Rust identifier that sleeps `0` seconds, then identifies by the point method.
#[derive(Debug)]
struct Sleeps(f64);

impl rig::identify::identifier::Identifier for Sleeps {
    fn name(&self) -> &str {
        "sleeps"
    }

    fn identify(
        &self,
        nominal: &rig::model::robot::Robot,
        data: &rig::measure::measurement::MeasurementSet,
    ) -> Result<rig::identify::identifier::Identified, rig::identify::identifier::IdentifierError>
    {
        std::thread::sleep(std::time::Duration::from_secs_f64(self.0));
        Ok(rig::identify::identifier::Identified {
            identification: rig::identify::point_method(nominal, data)?,
            refine: None,
        })
    }
}

#[test]
fn every_method_is_timed_per_trial_in_wall_and_cpu_time_apart_from_the_results() {
    use rig::experiment::scenario::MethodSpec;
    // An external command that spins for a while (its CPU time, not the rig's), then runs rig
    // identify; a Rust identifier that sleeps 50 ms (wall time, no CPU time).
    let busy = rig_identify("busy", "").replacen(
        "\"sh\", \"-c\", \"",
        "\"sh\", \"-c\", \"i=0; while [ $i -lt 100000 ]; do i=$((i+1)); done; ",
        1,
    );
    let mut set = common::scenario(
        &scenario_text(3, &format!("[\"point\", {busy}]")),
        "scenarios/timed.toml",
    );
    set.points[0]
        .methods
        .push(MethodSpec::Custom(std::sync::Arc::new(Sleeps(0.05))));
    let result = common::run(&set, 2);
    let dir = tempfile::tempdir().unwrap();
    let summary = rig::report::summarize(&set, &result);
    rig::report::files::write(&set, &result, &summary, &dir.path().join("r")).unwrap();
    let csv = std::fs::read_to_string(dir.path().join("r/timings.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("trial,method,status,wall_s,cpu_s"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 9, "{csv}");
    for row in &rows {
        let (wall, cpu): (f64, f64) = (row[3].parse().unwrap(), row[4].parse().unwrap());
        assert_eq!(row[2], "ok", "{row:?}");
        assert!(wall > 0.0 && cpu >= 0.0, "{row:?}");
        match row[1] {
            // The shell's loop takes well over 50 ms of CPU on any machine, and its CPU time
            // is at most its wall time (10 ms for the kernel's tick).
            "busy" => assert!(cpu > 0.05 && cpu <= wall + 0.01, "{row:?}"),
            "sleeps" => assert!(wall >= 0.05 && cpu < 0.03, "{row:?}"),
            "point" => assert!(wall < 0.5 && cpu <= wall + 1e-3, "{row:?}"),
            other => panic!("method {other}"),
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r/timings.json")).unwrap())
            .unwrap();
    let sleeps = &json["methods"][2];
    assert_eq!(
        (&sleeps["method"], &sleeps["trials"]),
        (&serde_json::json!("sleeps"), &serde_json::json!(3))
    );
    assert!(sleeps["median_wall_s"].as_f64().unwrap() >= 0.05);
    // The results hold no time: the summary and trials.csv are the same from run to run.
    let again = common::run(&set, 1);
    let other = tempfile::tempdir().unwrap();
    let summary_again = rig::report::summarize(&set, &again);
    rig::report::files::write(&set, &again, &summary_again, &other.path().join("r")).unwrap();
    for file in ["summary.json", "trials.csv"] {
        assert_eq!(
            std::fs::read(dir.path().join("r").join(file)).unwrap(),
            std::fs::read(other.path().join("r").join(file)).unwrap(),
            "{file}"
        );
    }
}

#[test]
fn a_calibrated_urdf_left_in_another_frame_than_the_measurement_frame_is_refused() {
    // rig identify's calibrated.urdf is in the robot's base frame; its
    // calibrated_measurement_frame.urdf is in the measurement frame, and stays so with its root
    // renamed (any root link at the instrument's origin is accepted).
    let form = |name: &str, file: &str, rename: &str| {
        rig_identify(name, "").replace(
            "mv '{out}/rig/calibrated_measurement_frame.urdf' '{out}/calibrated.urdf'",
            &format!("sed {rename} '{{out}}/rig/{file}' > '{{out}}/calibrated.urdf'"),
        )
    };
    let methods = format!(
        "[\"point\", {}, {}]",
        form("base", "calibrated.urdf", "-e ''"),
        form(
            "renamed",
            "calibrated_measurement_frame.urdf",
            "-e 's/measurement_frame/instrument/g'"
        ),
    );
    assert!(
        methods.contains("s/measurement_frame/instrument/g"),
        "{methods}"
    );
    let result = run(&scenario_text(2, &methods));
    for t in &result.trials {
        let point = t.methods[0].result.as_ref().expect("point");
        match &t.methods[1].result {
            Err(e) => {
                let e = e.to_string();
                assert!(
                    e.contains("{out}/calibrated.urdf misses its calibration points by")
                        && e.contains("is its root the measurement frame, with where the robot stands identified?"),
                    "{e}"
                );
            }
            Ok(_) => panic!("trial {}: a URDF in the base frame was scored", t.trial),
        }
        let renamed = t.methods[2].result.as_ref().expect("the renamed root");
        let (a, b) = (&point.truth.position, &renamed.truth.position);
        assert!(
            (a.mean_m - b.mean_m).abs() <= 1e-12,
            "{} against {}",
            a.mean_m,
            b.mean_m
        );
    }
}

#[test]
fn a_command_with_keep_output_has_its_output_in_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let kept = rig_identify("kept", "")
        .replacen(
            "\"sh\", \"-c\", \"",
            "\"sh\", \"-c\", \"echo rows $(wc -l < '{data}'); echo a warning >&2; ",
            1,
        )
        .replace("timeout_s = 60 }", "timeout_s = 60, keep_output = true }");
    assert!(kept.contains("keep_output = true"), "{kept}");
    let failing = "{ name = \"failing\", command = [\"sh\", \"-c\", \"echo tried; echo gave up >&2; exit 3\"], keep_output = true }";
    let methods = format!("[\"point\", {kept}, {failing}]");
    std::fs::write(d.join("s.toml"), scenario_text(2, &methods)).unwrap();
    let (code, stderr) = common::rig_exit(d, &["scenario", "s.toml", "--out", "r"]);
    assert_eq!(code, Some(4), "{stderr}");
    for trial in ["trial000", "trial001"] {
        let read = |m: &str, stream: &str| {
            std::fs::read_to_string(d.join(format!("r/outputs/{m}/{trial}.{stream}.txt")))
                .unwrap_or_else(|e| panic!("{m} {trial} {stream}: {e}"))
        };
        // The calibration rows alone: the data file's lines, header included.
        let rows = std::fs::read_to_string(d.join(format!("r/data/{trial}.csv")))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with("test,"))
            .count();
        assert_eq!(read("kept", "stdout"), format!("rows {rows}\n"));
        assert_eq!(read("kept", "stderr"), "a warning\n");
        // A failed trial's output is kept too.
        assert_eq!(read("failing", "stdout"), "tried\n");
        assert_eq!(read("failing", "stderr"), "gave up\n");
    }
    assert!(!d.join("r/outputs/point").exists());
    // Refused: not a boolean, or on a built-in method.
    for (methods, says) in [
        (
            "[{ name = \"x\", command = [\"true\"], keep_output = \"yes\" }]",
            "methods[0].keep_output: must be true or false (got \"yes\")",
        ),
        (
            "[{ name = \"point\", keep_output = true }]",
            "methods[0].keep_output: 'point' is a built-in method: it runs no command",
        ),
    ] {
        std::fs::write(d.join("bad.toml"), scenario_text(2, methods)).unwrap();
        let (code, stderr) = common::rig_exit(d, &["scenario", "bad.toml", "--out", "b"]);
        assert_eq!(code, Some(1), "{stderr}");
        assert!(stderr.contains(says), "{says}: {stderr}");
    }
}

#[test]
fn a_commands_folder_is_named_by_its_placeholder_also_through_a_linked_tmpdir() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("real")).unwrap();
    std::os::unix::fs::symlink(d.join("real"), d.join("tmp")).unwrap();
    let methods = "[\"point\", { name = \"where\", command = [\"sh\", \"-c\", \"echo in $PWD >&2; exit 1\"] }]";
    std::fs::write(d.join("s.toml"), scenario_text(2, methods)).unwrap();
    let args = ["scenario", "s.toml", "--out", "r"];
    let (code, stderr) = common::rig_exit_in_tmpdir(d, &args, &d.join("tmp"));
    assert_eq!(code, Some(4), "{stderr}");
    // One reason for both trials, the folder by its placeholder (the shell sees the real path).
    assert!(
        stderr.contains(
            "(2 of 2: command 'where': failed (exit status: 1); its standard error ends: in {dir})"
        ),
        "{stderr}"
    );
    // And no TMPDIR at all is one reason, not one per folder name.
    let (_, stderr) = common::rig_exit_in_tmpdir(d, &args, &d.join("nowhere"));
    assert!(
        stderr.contains("(2 of 2: command 'where': cannot make its directory in ")
            && stderr.contains("(TMPDIR): No such file or directory"),
        "{stderr}"
    );
}

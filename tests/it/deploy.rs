//! What `rig identify` gives a controller and `rig predict` applies (issue 26): the calibrated
//! robot in its base frame, and the compensated method's model, whose URDF is geometry only.

use std::path::Path;

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

use crate::common::{self, run_rig};

/// One trial of the shipped arm with the tracker and realistic (servo-compliant) physics, its
/// report in `dir/out`; `truth`, a `[truth]` table, or none for the scenario's; `ideal`: rigid
/// physics instead.
pub(crate) fn arm_trial(dir: &Path, truth: &str, ideal: bool) {
    let text = std::fs::read_to_string(common::crate_path("scenarios/arm6_tracker.toml")).unwrap();
    let urdf = common::crate_path("urdf/arm6.urdf");
    let text = text.replace("trials = 20", "trials = 1").replace(
        "\"../urdf/arm6.urdf\"",
        &format!("{:?}", urdf.display().to_string()),
    ) + truth;
    let text = match ideal {
        true => text.replace("preset = \"realistic\"", "preset = \"ideal\""),
        false => text,
    };
    std::fs::write(dir.join("arm.toml"), text).unwrap();
    let (ok, _, stderr) = run_rig(dir, &["scenario", "arm.toml", "--out", "out"]);
    assert!(ok, "{stderr}");
}

/// `rig identify` with `flags` on the trial of [`arm_trial`] into `d/m`: its stdout.
pub(crate) fn identify_trial(d: &Path, flags: &[&str]) -> String {
    let mut identify = vec![
        "identify",
        "--urdf",
        "out/nominal.urdf",
        "--data",
        "out/data/trial000.csv",
        "--out",
        "m",
    ];
    identify.extend_from_slice(flags);
    let (ok, stdout, stderr) = run_rig(d, &identify);
    assert!(ok, "{stderr}");
    stdout
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The RMS of column `error_mm` over the test rows of a predicted.csv.
fn test_rms_mm(path: &Path) -> f64 {
    let mut r = csv::Reader::from_path(path).unwrap();
    let errors: Vec<f64> = r
        .records()
        .map(|r| r.unwrap())
        .filter(|r| &r[0] == "test")
        .map(|r| r[10].parse::<f64>().unwrap())
        .collect();
    assert!(!errors.is_empty());
    (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt()
}

#[test]
fn predict_reproduces_the_compensated_models_held_out_error_and_its_urdf_alone_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    arm_trial(d, "", false);
    let stdout = identify_trial(d, &["--method", "compensated"]);
    assert!(
        stdout.contains("the URDFs carry the identified geometry only"),
        "{stdout}"
    );
    assert!(d.join("m/compensation.json").exists());
    let reported_mm = json(&d.join("m/model.json"))["test"]["position"]["rms_m"]
        .as_f64()
        .unwrap()
        * 1e3;
    let predict = [
        "predict",
        "--model",
        "m",
        "--data",
        "out/data/trial000.csv",
        "--out",
        "p.csv",
    ];
    let (ok, stdout, stderr) = run_rig(d, &predict);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("compensated method's model"), "{stdout}");
    let predicted_mm = test_rms_mm(&d.join("p.csv"));
    assert!(
        (predicted_mm - reported_mm).abs() < 1e-9,
        "rig predict {predicted_mm} mm against rig identify's {reported_mm} mm"
    );
    // A file of the test rows alone: the masses' placement is the model's, not the rows'.
    let text = std::fs::read_to_string(d.join("out/data/trial000.csv")).unwrap();
    let test_only: String = (text.lines())
        .enumerate()
        .filter(|(i, l)| *i == 0 || l.starts_with("test,"))
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    std::fs::write(d.join("test.csv"), test_only).unwrap();
    let (ok, _, stderr) = run_rig(
        d,
        &[
            "predict", "--model", "m", "--data", "test.csv", "--out", "t.csv",
        ],
    );
    assert!(ok, "{stderr}");
    let alone_mm = test_rms_mm(&d.join("t.csv"));
    assert!(
        (alone_mm - reported_mm).abs() < 1e-9,
        "{alone_mm} mm on the test rows alone"
    );
    // The URDF alone (geometry only) at the same test configurations.
    let urdf = rig::model::urdf::load(&d.join("m/calibrated_measurement_frame.urdf")).unwrap();
    let nominal = rig::model::urdf::load(&d.join("out/nominal.urdf")).unwrap();
    let data = rig::measure::measurement::MeasurementSet::read_csv(
        &d.join("out/data/trial000.csv"),
        &nominal,
    )
    .unwrap();
    let (mut sum, mut n) = (0.0, 0);
    for s in data.group(rig::measure::measurement::Group::Test) {
        let poses = urdf.root_from_links(&s.q);
        for p in &s.points {
            let link = urdf.link_index(&nominal.link(p.end).name).unwrap();
            sum += (Point3::from(poses[link].translation.vector) - p.point_in_world).norm_squared();
            n += 1;
        }
    }
    let geometry_only_mm = (sum / n as f64).sqrt() * 1e3;
    assert!(
        geometry_only_mm > 1.5 * reported_mm,
        "the URDF alone {geometry_only_mm} mm, the whole model {reported_mm} mm"
    );
}

#[test]
fn the_calibrated_urdf_is_in_the_base_frame_near_the_nominal_with_the_models_kinematics() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // An industrial arm's errors: 1 mm and 0.1° per joint origin, 0.1° of axis tilt and of
    // encoder offset (the default's 0.5° tilts alone move the wrist 9 mm over the arm's
    // length), rigid (servo sag would show as encoder offsets in a geometric model).
    let truth = "\n[truth]\norigin_mm = 1.0\norigin_deg = 0.1\naxis_deg = 0.1\nencoder_deg = 0.1\n";
    arm_trial(d, truth, true);
    let stdout = identify_trial(d, &["--method", "refined"]);
    assert!(
        stdout.contains("calibrated URDF in the robot's base frame"),
        "{stdout}"
    );
    let nominal = rig::model::urdf::load(&d.join("out/nominal.urdf")).unwrap();
    let calibrated = rig::model::urdf::load(&d.join("m/calibrated.urdf")).unwrap();
    // Every joint origin within 5 mm and 0.5° of the nominal's.
    for j in nominal.joints() {
        let c = calibrated.joint(calibrated.joint_index(&j.name).unwrap());
        let d_mm = (c.parent_from_joint.translation.vector
            - j.parent_from_joint.translation.vector)
            .norm()
            * 1e3;
        let d_deg = c
            .parent_from_joint
            .rotation
            .angle_to(&j.parent_from_joint.rotation)
            .to_degrees();
        assert!(
            d_mm < 5.0 && d_deg < 0.5,
            "{}: {d_mm} mm, {d_deg} deg",
            j.name
        );
    }
    // Its kinematics, placed by measurement_from_base, are the identified model's.
    let saved = json(&d.join("m/model.json"));
    let pose = &saved["measurement_from_base"];
    let xyz: Vec<f64> = serde_json::from_value(pose["xyz_m"].clone()).unwrap();
    let q: Vec<f64> = serde_json::from_value(pose["quaternion_wxyz"].clone()).unwrap();
    let measurement_from_base = Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
    );
    let model: rig::model::cpc::CpcModel = serde_json::from_value(saved["model"].clone()).unwrap();
    let mut worst = 0.0f64;
    for config in [
        vec![0.0; 6],
        vec![0.2, -0.5, 0.9, -0.3, 0.4, 1.2],
        vec![-0.4, 0.3, -0.8, 0.6, -0.2, -2.0],
    ] {
        let poses = calibrated.root_from_links(&config);
        for (e, p) in model.ends.iter().zip(model.end_points(&config)) {
            let link = calibrated.link_index(&e.name).unwrap();
            let at = measurement_from_base * Point3::from(poses[link].translation.vector);
            worst = worst.max((at - p).norm());
        }
    }
    assert!(worst < 1e-12, "{worst} m");
}

#[test]
fn a_scenarios_couplings_write_the_controllers_values_and_identify_reads_them_back() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    arm_trial(
        d,
        "\n[couplings]\nelbow = \"elbow + shoulder_lift\"\n",
        true,
    );
    let nominal = rig::model::urdf::load(&d.join("out/nominal.urdf")).unwrap();
    let couplings =
        rig::model::coupling::Couplings::parse(&["elbow=elbow+shoulder_lift"], &nominal).unwrap();
    let plain = rig::measure::measurement::MeasurementSet::read_csv(
        &d.join("out/data/trial000.csv"),
        &nominal,
    );
    let options = rig::measure::measurement::ReadOptions {
        couplings: couplings.clone(),
        ..Default::default()
    };
    let coupled = rig::measure::measurement::MeasurementSet::read_csv_with(
        &d.join("out/data/trial000.csv"),
        &nominal,
        &options,
    )
    .unwrap();
    // The file holds the controller's elbow: elbow − shoulder_lift of the URDF's.
    let s = coupled.samples.iter().find(|s| s.q[1] != 0.0).unwrap();
    match plain {
        Ok(plain) => {
            let p = (plain.samples.iter())
                .find(|p| p.group == s.group && p.id == s.id)
                .unwrap();
            assert!((p.q[2] - (s.q[2] - s.q[1])).abs() < 1e-12);
        }
        Err(e) => assert!(
            e.to_string().contains("give rig identify the coupling"),
            "{e}"
        ),
    }
    // rig identify --couple scores as the scenario's refined method did (the file's values
    // round to their digits through the coupling: to 1e-6 mm).
    let stdout = identify_trial(
        d,
        &[
            "--method",
            "refined",
            "--couple",
            "elbow=elbow+shoulder_lift",
        ],
    );
    assert!(
        stdout.contains("couplings: elbow = elbow + shoulder_lift"),
        "{stdout}"
    );
    let trials = std::fs::read_to_string(d.join("out/trials.csv")).unwrap();
    let refined: Vec<&str> = (trials.lines())
        .find(|l| l.starts_with("0,refined,ok,"))
        .unwrap()
        .split(',')
        .collect();
    let scenario_mm: f64 = refined[7].parse().unwrap();
    let identify_mm = json(&d.join("m/model.json"))["test"]["position"]["rms_m"]
        .as_f64()
        .unwrap()
        * 1e3;
    assert!(
        (scenario_mm - identify_mm).abs() < 1e-6,
        "{scenario_mm} mm in the scenario, {identify_mm} mm by rig identify"
    );
}

/// `v` as the `&str`s `run_rig` takes.
fn args(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// `dir/ex.csv`, a wide tracker export of the shipped arm (three reflectors, coupled elbow), its
/// refined model in `dir/cal`; returns the identify arguments.
fn export_and_model(d: &Path) -> Vec<String> {
    let urdf = common::crate_path("urdf/arm6.urdf").display().to_string();
    let synth = crate::tracker_export::synth_export_flags(&urdf, "ex.csv");
    let mut identify: Vec<String> = [
        "identify",
        "--urdf",
        &urdf,
        "--data",
        "ex.csv",
        "--noise-mm",
        "0.01",
        "--couple",
        "elbow=elbow+shoulder_lift",
    ]
    .map(String::from)
    .to_vec();
    for name in ["smr1", "smr2", "smr3"] {
        identify.extend(["--target".into(), format!("{name}=tool0")]);
    }
    let (ok, _, stderr) = run_rig(d, &args(&synth));
    assert!(ok, "{stderr}");
    let mut first = identify.clone();
    first.extend(["--method", "compensated", "--out", "cal"].map(String::from));
    let (ok, _, stderr) = run_rig(d, &args(&first));
    assert!(ok, "{stderr}");
    identify
}

#[test]
fn the_model_folder_is_whole_and_predict_refuses_what_it_cannot_predict() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let identify = export_and_model(d);
    let run = |extra: &[&str]| {
        let mut args: Vec<&str> = identify.iter().map(String::as_str).collect();
        args.extend_from_slice(extra);
        run_rig(d, &args)
    };
    // A refined run into the same folder leaves no compensated run's compensation.
    let (ok, _, stderr) = run(&["--method", "refined", "--out", "cal"]);
    assert!(ok, "{stderr}");
    let c = json(&d.join("cal/compensation.json"));
    assert!(
        c["compensation"].is_null() && c["method"] == "refined",
        "{c}"
    );
    // A target the data never measure.
    let (ok, _, stderr) = run(&["--target", "smr4=tool0,5,5,5"]);
    assert!(
        !ok && stderr.contains("--target smr4=tool0,5,5,5: ex.csv measures no end 'smr4'"),
        "{stderr}"
    );
    // predict: nothing of the model's folder is replaced, an end it does not predict is named.
    let (ok, _, stderr) = run_rig(
        d,
        &[
            "predict",
            "--model",
            "cal",
            "--data",
            "ex.csv",
            "--out",
            "cal/calibrated.urdf",
        ],
    );
    assert!(!ok && stderr.contains("cal"), "{stderr}");
    assert!(
        std::fs::read_to_string(d.join("cal/calibrated.urdf"))
            .unwrap()
            .contains("<robot")
    );
    let text = std::fs::read_to_string(d.join("ex.csv")).unwrap();
    // Line 1 states the coupling, line 2 is the header.
    let header = text.lines().nth(1).unwrap();
    let first = header.replace("smr3_", "tool0_");
    std::fs::write(d.join("tool.csv"), text.replacen(header, &first, 1)).unwrap();
    let (ok, _, stderr) = run_rig(d, &["predict", "--model", "cal", "--data", "tool.csv"]);
    assert!(
        !ok && stderr.contains("tool.csv line 3: end 'tool0' is not one the model predicts"),
        "{stderr}"
    );
    // An edited model.json: its method against its compensation, another robot.
    let saved = std::fs::read_to_string(d.join("cal/model.json")).unwrap();
    for (from, to, says) in [
        (
            "\"method\": \"refined\"",
            "\"method\": \"compensated\"",
            "the compensated method's model has no compensation",
        ),
        (
            "\"method\": \"refined\"",
            "\"method\": \"bogus\"",
            "method 'bogus' is not one of the rig's",
        ),
        (
            "\"robot\": \"arm6\"",
            "\"robot\": \"other\"",
            "the model is of robot 'other'",
        ),
    ] {
        assert!(saved.contains(from));
        std::fs::write(d.join("cal/model.json"), saved.replacen(from, to, 1)).unwrap();
        let (ok, _, stderr) = run_rig(d, &["predict", "--model", "cal", "--data", "ex.csv"]);
        assert!(!ok && stderr.contains(says), "{stderr}");
    }
    std::fs::write(d.join("cal/model.json"), &saved).unwrap();
    // A value far past its limits in a column that names its unit: no unit hint, the value as
    // written.
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<&str> = lines[2].split(',').collect();
    cells[4] = "9000";
    lines[2] = cells.join(",");
    std::fs::write(d.join("far.csv"), lines.join("\n") + "\n").unwrap();
    let (ok, _, stderr) = run_rig(d, &["predict", "--model", "cal", "--data", "far.csv"]);
    assert!(
        !ok && stderr.contains("far.csv line 3: joint 'elbow'")
            && stderr.contains("the column 'elbow_deg' holds 9000")
            && !stderr.contains("would fit"),
        "{stderr}"
    );
}

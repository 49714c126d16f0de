//! `rig compensate` (issue 27): a model folder `rig identify` wrote turned into a robot program
//! whose commands bring the targets where they are sent: on the model it inverts to 1e-9 mm
//! (the compensated method's sag and backlash included), on a rigid noise-free robot the true
//! one; waypoints for a unidirectional approach; the refusals, naming the file and line.

use std::path::Path;

use nalgebra::Point3;

use crate::common::{self, run_rig};
use crate::deploy::{arm_trial, identify_trial};
use rig::experiment::plan::{self, Approach, Command};
use rig::experiment::program;
use rig::measure::measurement::{Group, MeasurementSet, PointMeasurement, Sample};
use rig::model::coupling::Couplings;
use rig::report::predict::SavedModel;

/// Targets in `d/targets.csv`: the reflector's accuracy-test poses (base frame, mm) of the
/// shipped arm's scenario, as the first trial's report gives them.
fn targets_from_the_accuracy_test(d: &Path) -> Vec<[f64; 3]> {
    let mut r = csv::Reader::from_path(d.join("out/accuracy.csv")).unwrap();
    let mut poses: Vec<(String, [f64; 3])> = Vec::new();
    for row in r.records().map(Result::unwrap) {
        let xyz = [5, 6, 7].map(|c| row[c].parse::<f64>().unwrap());
        if !poses.iter().any(|(p, _)| *p == row[4]) {
            poses.push((row[4].to_string(), xyz));
        }
    }
    let mut text = String::from("x_mm,y_mm,z_mm\n");
    for (_, [x, y, z]) in &poses {
        text.push_str(&format!("{x},{y},{z}\n"));
    }
    std::fs::write(d.join("targets.csv"), text).unwrap();
    poses.into_iter().map(|(_, p)| p).collect()
}

/// The program's rows: kind and joint values (degrees).
fn program_rows(path: &Path) -> Vec<(String, Vec<f64>)> {
    let mut r = csv::Reader::from_path(path).unwrap();
    (r.records().map(Result::unwrap))
        .map(|row| {
            let q = (7..row.len())
                .map(|c| row[c].parse::<f64>().unwrap())
                .collect();
            (row[1].to_string(), q)
        })
        .collect()
}

#[test]
fn on_a_rigid_noise_free_arm_the_refined_models_program_reaches_the_true_points() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let noise_free = "\n";
    arm_trial(d, noise_free, true);
    // Noise-free: the tracker's noise off too.
    let text = std::fs::read_to_string(d.join("arm.toml")).unwrap();
    let text = common::edited(
        &text,
        &[
            ("range_noise_um = 5.0", "range_noise_um = 0.0"),
            ("range_noise_ppm = 1.0", "range_noise_ppm = 0.0"),
            ("angle_noise_urad = 3.0", "angle_noise_urad = 0.0"),
        ],
    );
    std::fs::write(d.join("arm.toml"), text).unwrap();
    let (ok, _, stderr) = run_rig(d, &["scenario", "arm.toml", "--out", "out"]);
    assert!(ok, "{stderr}");
    identify_trial(d, &["--method", "refined"]);
    let targets = targets_from_the_accuracy_test(d);
    let (ok, stdout, stderr) = run_rig(
        d,
        &[
            "compensate",
            "--model",
            "m",
            "--targets",
            "targets.csv",
            "--out",
            "program.csv",
        ],
    );
    assert!(ok, "{stderr}");
    assert!(stdout.contains("5 in the robot's base frame"), "{stdout}");
    // One reflector on six joints, no taught joint values: the posture is the inverse's.
    assert!(
        stdout.contains("no taught joint values") && stdout.contains(", and --hold-orientation)"),
        "{stdout}"
    );
    let rows = program_rows(&d.join("program.csv"));
    assert_eq!(rows.len(), 5);
    // The true robot (truth.urdf, in the measurement frame) at the commands.
    let truth = rig::model::urdf::load(&d.join("out/truth.urdf")).unwrap();
    let saved = SavedModel::read(&d.join("m")).unwrap();
    let base = saved.measurement_from_base.unwrap();
    let smr = truth.link_index("smr").unwrap();
    for ((_, q_deg), target) in rows.iter().zip(&targets) {
        let q: Vec<f64> = q_deg.iter().map(|v| v.to_radians()).collect();
        let reached = truth.root_from_links(&q)[smr.get()].translation.vector;
        let wanted = base * Point3::from(nalgebra::Vector3::from(*target) * 1e-3);
        let miss = (Point3::from(reached) - wanted).norm();
        assert!(miss < 1e-9, "{miss} m from {target:?} mm");
    }
}

#[test]
fn the_compensated_models_program_meets_every_target_under_that_model() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    arm_trial(d, "", false);
    identify_trial(d, &["--method", "compensated"]);
    targets_from_the_accuracy_test(d);
    let saved = SavedModel::read(&d.join("m")).unwrap();
    let nominal = &saved.nominal;
    let base = saved.measurement_from_base.unwrap();
    let id = &saved.identification;
    let couplings = Couplings::parse(&saved.couplings, nominal).unwrap();
    let targets = program::read_targets(
        &d.join("targets.csv"),
        &id.model,
        nominal,
        &couplings,
        &base,
    )
    .unwrap();
    let pre_travel = 1f64.to_radians();
    let approach = vec![Approach::Unidirectional { pre_travel }; nominal.dof()];
    let steps = program::program(id, nominal, &targets, &approach, false, "targets.csv").unwrap();
    // A waypoint 1° below every joint before each target.
    assert_eq!(steps.len(), 2 * targets.len());
    for pair in steps.chunks(2) {
        assert!(pair[0].target.is_none() && pair[1].target.is_some());
        for (w, q) in pair[0].q.iter().zip(&pair[1].q) {
            assert!((q - w - pre_travel).abs() < 1e-12);
        }
    }
    // The compensated prediction at the commands, each joint on the side of its final move.
    let cmds: Vec<Command> = (steps.chunks(2).enumerate())
        .map(|(k, pair)| Command {
            group: Group::Pose,
            id: k as u64,
            q: pair[1].q.clone(),
            waypoints: vec![pair[0].q.clone()],
            payload: None,
        })
        .collect();
    let sides = plan::approach_of(nominal, &cmds);
    let smr = nominal.link_index("smr").unwrap();
    let data = MeasurementSet {
        samples: (cmds.iter().zip(sides))
            .map(|(c, side)| Sample {
                group: Group::Pose,
                id: c.id,
                q: c.q.clone(),
                points: vec![PointMeasurement {
                    end: smr,
                    point_in_world: Point3::origin(),
                    world_from_plate_rotation: None,
                    covariance_m2: None,
                    line: 0,
                }],
                approach: Some(side),
                payload: None,
            })
            .collect(),
        gravity_in_world: id.compensation.as_ref().unwrap().gravity_in_world_mps2,
        coupled_joints: Vec::new(),
    };
    let c = id.compensation.as_ref().unwrap();
    let predicted = c.predict(&id.model, nominal, &data).unwrap();
    let mut geometric_miss = 0.0f64;
    for ((p, t), c) in predicted.iter().zip(&targets).zip(&cmds) {
        let miss = (p[0] - t.point_in_world).norm();
        assert!(miss < 1e-12, "{miss} m");
        geometric_miss =
            geometric_miss.max((id.model.end_points(&c.q)[0] - t.point_in_world).norm());
    }
    // What the compensation does: the geometry alone would miss by the sag.
    assert!(geometric_miss > 10e-6, "{geometric_miss} m");
}

#[test]
fn targets_the_model_cannot_meet_or_a_file_it_cannot_read_are_refused_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    arm_trial(d, "", true);
    identify_trial(d, &["--method", "refined"]);
    let refused = |name: &str, text: &str, extra: &[&str]| {
        std::fs::write(d.join(name), text).unwrap();
        let mut args = vec!["compensate", "--model", "m", "--targets", name];
        args.extend_from_slice(extra);
        let (code, stderr) = common::rig_exit(d, &args);
        assert_eq!(code, Some(1), "{name}: {stderr}");
        stderr
    };
    let e = refused("far.csv", "x_mm,y_mm,z_mm\n200,210,750\n5000,0,0\n", &[]);
    assert!(
        e.contains("far.csv line 3: unreachable: end 'smr' stays"),
        "{e}"
    );
    let e = refused("noxyz.csv", "x,y,z\n0.2,0.2,0.7\n", &[]);
    assert!(
        e.contains("noxyz.csv: the header (x,y,z) has no x_mm, y_mm, z_mm"),
        "{e}"
    );
    let e = refused(
        "end.csv",
        "target,x_mm,y_mm,z_mm\nflange,200,210,750\n",
        &[],
    );
    assert!(
        e.contains("end.csv line 2: target 'flange' is not an end of the model (smr)"),
        "{e}"
    );
    let e = refused("nan.csv", "x_mm,y_mm,z_mm\n200,nan,750\n", &[]);
    assert!(
        e.contains("nan.csv line 2: y_mm: 'nan' is not finite"),
        "{e}"
    );
    let e = refused(
        "some.csv",
        "x_mm,y_mm,z_mm,elbow_deg\n200,210,750,10\n",
        &[],
    );
    assert!(
        e.contains("some.csv: the header gives some joints' values but not shoulder_pan"),
        "{e}"
    );
    let e = refused(
        "held.csv",
        "x_mm,y_mm,z_mm\n200,210,750\n",
        &["--hold-orientation"],
    );
    assert!(
        e.contains("held.csv line 2: a held orientation is the one at the target's joint values"),
        "{e}"
    );
    let e = refused(
        "deg.csv",
        "x_mm,y_mm,z_mm\n200,210,750\n",
        &["--approach", "unidirectional", "--pre-travel-deg", "0"],
    );
    assert!(
        e.contains("--pre-travel-deg must be from 1e-6 to 90"),
        "{e}"
    );
    let e = refused(
        "same.csv",
        "x_mm,y_mm,z_mm\n200,210,750\n",
        &["--out", "same.csv"],
    );
    assert!(e.contains("same.csv"), "{e}");
    assert_eq!(
        std::fs::read_to_string(d.join("same.csv")).unwrap(),
        "x_mm,y_mm,z_mm\n200,210,750\n"
    );
}

/// An edit of model.json.
type Edit = fn(&mut serde_json::Value);

#[test]
fn a_model_json_of_another_structure_is_refused_not_indexed_past() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    arm_trial(d, "", true);
    identify_trial(d, &["--method", "compensated"]);
    std::fs::write(d.join("t.csv"), "x_mm,y_mm,z_mm\n200,210,750\n").unwrap();
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("m/model.json")).unwrap()).unwrap();
    let edits: [(&str, Edit); 6] = [
        ("an end's joint past the model", |m| {
            m["model"]["ends"][0]["joint"] = serde_json::json!(99)
        }),
        ("no ends", |m| m["model"]["ends"] = serde_json::json!([])),
        ("a joint its own parent", |m| {
            m["model"]["joints"][1]["parent"] = serde_json::json!(1)
        }),
        ("a parent later than its child", |m| {
            m["model"]["joints"][0]["parent"] = serde_json::json!(5)
        }),
        ("a revolute joint made prismatic", |m| {
            m["model"]["joints"][2]["kind"] = serde_json::json!("Prismatic")
        }),
        ("a placement that is no rotation", |m| {
            m["compensation"]["nominal_placement"]["rotation"] =
                serde_json::json!([2.0, 0.0, 0.0, 0.0])
        }),
    ];
    for (what, edit) in edits {
        let mut m = good.clone();
        edit(&mut m);
        std::fs::write(d.join("m/model.json"), m.to_string()).unwrap();
        for command in ["compensate", "predict"] {
            let (flag, file) = match command {
                "compensate" => ("--targets", "t.csv"),
                _ => ("--data", "out/data/trial000.csv"),
            };
            let (code, e) = common::rig_exit(d, &[command, "--model", "m", flag, file]);
            assert_eq!(code, Some(1), "{what}, {command}: {e}");
            assert!(
                e.starts_with("error: ") && e.contains("model.json"),
                "{what}, {command}: {e}"
            );
            assert!(!e.contains("panicked"), "{what}: {e}");
        }
    }
}

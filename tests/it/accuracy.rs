//! ISO 9283's accuracy test in scenarios (`[accuracy]`): what calibration buys the shipped arm
//! and head (AP before and after, RP unchanged), exactness on rigid noise-free physics, the
//! user's own points, the test's files and expectations, and the refusals when the file is read.

use rig::experiment::scenario::ScenarioSet;
use rig::report::summary::accuracy::AccuracySummary;
use rig::report::{MethodSummary, PointSummary};

use crate::common;

/// The shipped scenario `name` with each `(from, to)` of `edits` applied once.
fn shipped(name: &str, edits: &[(&str, &str)]) -> ScenarioSet {
    let path = format!("scenarios/{name}.toml");
    let text = std::fs::read_to_string(common::crate_path(&path)).unwrap();
    common::scenario(&common::edited(&text, edits), &path)
}

/// The error of parsing the shipped scenario `name` with `edits`.
fn refused(name: &str, edits: &[(&str, &str)]) -> String {
    let path = format!("scenarios/{name}.toml");
    let text = std::fs::read_to_string(common::crate_path(&path)).unwrap();
    let text = common::edited(&text, edits);
    match rig::experiment::scenario::parse(&text, &common::crate_path(&path)) {
        Ok(_) => panic!("{name} with {edits:?} was accepted"),
        Err(e) => e.to_string(),
    }
}

fn method<'a>(p: &'a PointSummary, name: &str) -> &'a MethodSummary {
    p.methods.iter().find(|m| m.method == name).unwrap()
}

fn accuracy<'a>(p: &'a PointSummary, name: &str) -> &'a AccuracySummary {
    method(p, name).accuracy.as_ref().unwrap()
}

/// Every pose's RP of `a` within `tolerance` (relative) of `before`'s.
fn assert_same_rp(a: &AccuracySummary, before: &AccuracySummary, tolerance: f64, what: &str) {
    for (p, q) in a.poses.iter().zip(&before.poses) {
        let (rp, rp0) = (p.rp_mm.unwrap(), q.rp_mm.unwrap());
        assert!(
            (rp - rp0).abs() <= tolerance * rp0,
            "{what} {}: RP {rp} mm, before calibration {rp0} mm",
            p.pose
        );
    }
}

#[test]
fn calibration_buys_the_arm_its_accuracy_and_leaves_its_repeatability() {
    let set = shipped("arm6_tracker", &[("trials = 20", "trials = 8")]);
    let (_, s) = common::run_and_summarise(&set, 2);
    let p = &s.points[0];
    let nominal = &p.accuracy.as_ref().unwrap().nominal;
    assert_eq!((nominal.trials_ok, nominal.views_lost), (8, 0));
    let ap0 = nominal.ap_mm.unwrap();
    assert!(ap0 >= 1.0, "AP before calibration {ap0} mm");
    let compensated = accuracy(p, "compensated");
    let ap_c = compensated.ap_mm.unwrap();
    let rms_c = method(p, "compensated").truth_position_mm.unwrap().rms;
    assert!(
        ap_c <= 1.5 * rms_c,
        "compensated AP {ap_c} mm, held-out RMS {rms_c} mm"
    );
    let ap_r = accuracy(p, "refined").ap_mm.unwrap();
    assert!(ap_c < ap_r && ap_r < ap0, "AP {ap_c} < {ap_r} < {ap0} mm");
    // The cycle approaches every pose the same way and the physics is deterministic, so RP is
    // what the tracker's noise and the physics' hysteresis give: no model changes it (the
    // instrument's draws are the same for every model of a trial).
    for m in ["point", "refined", "compensated"] {
        let a = accuracy(p, m);
        assert_eq!((a.trials_ok, a.views_lost), (8, 0), "{m}");
        assert_same_rp(a, nominal, 0.02, m);
    }
    // RP is the noise's: 3 m from a tracker of 5 µm + 1 ppm and 3 µrad, some 9 µm per axis.
    let rp = nominal.rp_mm.unwrap();
    assert!((0.015..0.06).contains(&rp), "RP {rp} mm");
    assert!(
        nominal.rp_deg.is_none(),
        "a tracker measures no orientation"
    );
}

#[test]
fn on_rigid_noise_free_physics_the_exact_methods_reach_every_pose() {
    let noise_free = [
        ("preset = \"realistic\"", "preset = \"ideal\""),
        ("range_noise_um = 5.0", "range_noise_um = 0.0"),
        ("range_noise_ppm = 1.0", "range_noise_ppm = 0.0"),
        ("angle_noise_urad = 3.0", "angle_noise_urad = 0.0"),
        ("trials = 20", "trials = 2"),
    ];
    let set = shipped("arm6_tracker", &noise_free);
    let (_, s) = common::run_and_summarise(&set, 2);
    let p = &s.points[0];
    // The nominal robot misses by its geometric error, the same every cycle.
    let nominal = &p.accuracy.as_ref().unwrap().nominal;
    assert!(nominal.ap_mm.unwrap() > 1.0, "{nominal:?}");
    assert!(nominal.rp_mm.unwrap() < 1e-9, "{nominal:?}");
    for m in ["point", "refined", "compensated"] {
        let a = accuracy(p, m);
        assert_eq!(a.trials_ok, 2, "{m}: {:?}", a.failures);
        let (ap, rp) = (a.ap_mm.unwrap(), a.rp_mm.unwrap());
        assert!(ap < 1e-6, "{m}: AP {ap} mm");
        assert!(rp < 1e-9, "{m}: RP {rp} mm");
        assert!(a.ad_mm.unwrap() < 1e-6, "{m}: AD {:?} mm", a.ad_mm);
    }
}

#[test]
fn the_head_sends_a_plate_through_each_model_and_the_compensated_one_is_best() {
    let set = shipped("head_accuracy", &[("trials = 20", "trials = 4")]);
    let (_, s) = common::run_and_summarise(&set, 2);
    let p = &s.points[0];
    let nominal = &p.accuracy.as_ref().unwrap().nominal;
    let ap0 = nominal.ap_mm.unwrap();
    let ap = |m| accuracy(p, m).ap_mm.unwrap();
    assert!(ap0 > 1.0, "AP before calibration {ap0} mm");
    for m in ["point", "refined"] {
        assert!(
            ap("compensated") < ap(m) && ap(m) < ap0 / 5.0,
            "{m}: {}",
            ap(m)
        );
    }
    // The camera measures the plates' orientation: its repeatability, the noise's through the
    // plate fit (each disk's depth 0.4 mm at 1.5 m over the plate's ±20 mm: about 0.5° per
    // axis), is every model's too; the tracker measures none.
    let rp_deg = nominal.rp_deg.unwrap();
    assert!((0.5..3.0).contains(&rp_deg), "orientation RP {rp_deg} deg");
    for m in ["point", "refined", "compensated"] {
        assert_same_rp(accuracy(p, m), nominal, 0.02, m);
        let rp = accuracy(p, m).rp_deg.unwrap();
        assert!(
            (rp - rp_deg).abs() <= 0.02 * rp_deg,
            "{m}: {rp} deg against {rp_deg}"
        );
    }
}

#[test]
fn the_same_trials_give_the_same_test_whatever_the_threads() {
    let set = shipped("arm6_tracker", &[("trials = 20", "trials = 3")]);
    let one = common::run(&set, 1);
    let two = common::run(&set, 2);
    for (a, b) in one.trials.iter().zip(&two.trials) {
        assert_eq!(a.accuracy_nominal, b.accuracy_nominal);
        for (m, n) in a.methods.iter().zip(&b.methods) {
            let (m, n) = (m.result.as_ref().unwrap(), n.result.as_ref().unwrap());
            assert!(m.accuracy.is_some());
            assert_eq!(m.accuracy, n.accuracy);
        }
    }
}

#[test]
fn the_users_own_points_are_visited_in_order_and_written_with_every_arrival() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::crate_path("scenarios/head_accuracy.toml"))
        .unwrap()
        .replace("../urdf/", &format!("{}/urdf/", env!("CARGO_MANIFEST_DIR")));
    let text = common::edited(
        &text,
        &[
            ("trials = 20", "trials = 2"),
            (
                "edge_mm = 50",
                "points_mm = [[60.0, 125.0, 310.0], [80.0, 100.0, 300.0], [40.0, 140.0, 320.0]]\ncycles = 5",
            ),
        ],
    );
    let file = dir.path().join("points.toml");
    std::fs::write(&file, text).unwrap();
    let (ok, stdout, stderr) = common::run_rig(
        dir.path(),
        &["scenario", file.to_str().unwrap(), "--out", "out"],
    );
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("3 points, target 'plate_left', 5 cycles; distance between points_mm[0] and points_mm[2]"),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(dir.path().join("out/accuracy.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    // 2 trials, 4 models (nominal, point, refined, compensated), 5 cycles, 3 points.
    assert_eq!(rows.len(), 2 * 4 * 5 * 3, "{}", &csv[..csv.len().min(400)]);
    let first: Vec<&str> = rows[0].split(',').collect();
    assert_eq!(&first[..5], &["0", "0", "nominal", "0", "points_mm[0]"]);
    // The commanded point as given, in the base frame, mm.
    assert_eq!(&first[5..8], &["60", "125", "310"]);
    let measured: Vec<f64> = first[8..11].iter().map(|v| v.parse().unwrap()).collect();
    assert!((measured[0] - 60.0).abs() < 20.0, "{measured:?}");
    let svg = std::fs::read_to_string(dir.path().join("out/accuracy.svg")).unwrap();
    assert!(svg.contains("points_mm[2]") && svg.contains("compensated"));
    let json = std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap();
    assert!(json.contains("\"ap_mm\"") && json.contains("\"nominal\""));
}

#[test]
fn expectations_may_hold_the_tests_figures() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(common::crate_path("scenarios/arm6_tracker.toml"))
        .unwrap()
        .replace("../urdf/", &format!("{}/urdf/", env!("CARGO_MANIFEST_DIR")))
        .replace("trials = 20", "trials = 2");
    let with = |expect: &str| {
        let file = dir.path().join("expect.toml");
        std::fs::write(&file, format!("{base}\n{expect}")).unwrap();
        common::rig_exit(
            dir.path(),
            &["scenario", file.to_str().unwrap(), "--out", "out"],
        )
    };
    let pass = "[[expect]]\nmetric = \"accuracy.nominal.ap_mm\"\nmin = 1.0\n[[expect]]\nmethod = \"compensated\"\nmetric = \"accuracy.ap_mm\"\nmax = 0.5\n";
    let (code, out) = with(pass);
    assert_eq!(code, Some(0), "{out}");
    let fail = "[[expect]]\nmethod = \"refined\"\nmetric = \"accuracy.ap_mm\"\nmax = 0.001\n";
    let (code, out) = with(fail);
    assert_eq!(code, Some(3), "{out}");
    assert!(out.contains("accuracy.ap_mm"), "{out}");
}

#[test]
fn a_test_the_robot_or_the_instrument_cannot_do_is_refused_naming_the_pose() {
    let e = refused("arm6_tracker", &[("edge_mm = 100", "edge_mm = 300")]);
    assert!(
        e.contains("accuracy.edge_mm: P4 at (")
            && e.contains("for the nominal robot: unreachable: end 'smr' stays"),
        "{e}"
    );
    let e = refused("arm6_tracker", &[("wrist_2 = 15.0", "wrist_2 = 45.0")]);
    assert!(
        e.contains("accuracy.edge_mm: P1 at (")
            && e.contains("the instrument would not measure target 'smr' there on the nominal robot (too oblique)"),
        "{e}"
    );
    let e = refused(
        "head_accuracy",
        &[(
            "edge_mm = 50",
            "edge_mm = 50\npoints_mm = [[0.0, 0.0, 0.3], [0.0, 0.0, 0.31]]",
        )],
    );
    assert!(
        e.contains("accuracy: give edge_mm (ISO 9283's cube) or points_mm"),
        "{e}"
    );
    let e = refused(
        "head_accuracy",
        &[("edge_mm = 50", "edge_mm = 50\ncycles = 1")],
    );
    assert!(
        e.contains("accuracy.cycles: must be from 2 to 1000 (got 1)"),
        "{e}"
    );
    let e = refused(
        "head_accuracy",
        &[("target = \"plate_left\"", "target = \"plate\"")],
    );
    assert!(
        e.contains(
            "accuracy.target: 'plate' is not a target of the scenario (plate_left, plate_right)"
        ),
        "{e}"
    );
    let e = refused(
        "head_accuracy",
        &[(
            "edge_mm = 50",
            "edge_mm = 50\ncentre_joints_deg = { table_x = 10.0 }",
        )],
    );
    assert!(
        e.contains("accuracy.centre_joints_deg.table_x: 'table_x' is not a joint of this unit: give it in centre_joints_mm"),
        "{e}"
    );
    let e = refused(
        "head_accuracy",
        &[("edge_mm = 50", "points_mm = [[0.0, 0.0, 0.3]]")],
    );
    assert!(
        e.contains("accuracy.points_mm: must give from 2 to 100 points (got 1)"),
        "{e}"
    );
    let e = refused(
        "head_accuracy",
        &[("edge_mm = 50", "edge_mm = 50\nhold_orientation = true")],
    );
    assert!(
        e.contains("accuracy.hold_orientation: target 'plate_left' is moved by 5 joints: holding its orientation as well as its position takes six"),
        "{e}"
    );
    let e = refused(
        "head_accuracy",
        &[(
            "edge_mm = 50",
            "points_mm = [[60.0, 125.0, 310.0], [70.0, 125.0, 310.0], [60.0, 125.0, 310.0]]",
        )],
    );
    assert!(
        e.contains("accuracy.points_mm[2]: is points_mm[0] again"),
        "{e}"
    );
    let eleven: Vec<String> = (0..11)
        .map(|i| format!("[{}.0, 125.0, 310.0]", 50 + i))
        .collect();
    let many = format!("points_mm = [{}]\ncycles = 1000", eleven.join(", "));
    let e = refused("head_accuracy", &[("edge_mm = 50", &many)]);
    assert!(
        e.contains("accuracy.cycles: 1000 cycles of 11 poses are 11000 moves per model and trial, more than 10000"),
        "{e}"
    );
    let e = refused("head_accuracy", &[("edge_mm = 50", "edge_mm = 0.0001")]);
    assert!(
        e.contains("accuracy.edge_mm: must be a number from 0.001"),
        "{e}"
    );
    let e = refused(
        "noisy",
        &[(
            "[plan]",
            "[[expect]]\nmethod = \"point\"\nmetric = \"accuracy.ap_mm\"\nmax = 1.0\n\n[plan]",
        )],
    );
    assert!(
        e.contains(
            "'accuracy.ap_mm' is a figure of the accuracy test, which this scenario does not run"
        ),
        "{e}"
    );
}

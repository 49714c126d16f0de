//! Any robot through the whole rig: the laser tracker against its first-order covariance and the
//! bound, the shipped arm (tracker) and SCARA (camera) scenarios end to end, exact recovery
//! without noise, targets and placement, and what the rig refuses about them.

use crate::common;

use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Translation3, UnitQuaternion, Vector3};
use rig::experiment::scenario::ScenarioSet;
use rig::measure::tracker::Tracker;
use rig::measure::view::ViewLoss;
use rig::model::robot::Robot;
use rig::report::Summary;
use rig::truth::random;

/// A robot with a reflector frame `smr` on a bar (joint `j`), and a box `shield` (joint `s`)
/// that swings in front of it at `s` = 90°.
fn bar() -> Robot {
    let text = r#"<robot name="bar">
      <link name="base"/>
      <link name="bar"><inertial><mass value="1"/>
        <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
      <link name="smr"/>
      <link name="shield"><collision><origin xyz="0 0.4 0"/>
        <geometry><box size="0.3 0.3 0.3"/></geometry></collision></link>
      <joint name="j" type="revolute"><parent link="base"/><child link="bar"/>
        <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
      <joint name="smr_mount" type="fixed"><parent link="bar"/><child link="smr"/>
        <origin xyz="0.1 0 0"/></joint>
      <joint name="s" type="revolute"><parent link="base"/><child link="shield"/>
        <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
    </robot>"#;
    rig::model::urdf::parse(text, "bar.urdf").unwrap()
}

/// Every link of `robot` at `q`, with its root `distance_m` ahead of the station and turned so
/// that the root's `+z` faces the station.
fn in_front(robot: &Robot, q: &[f64], distance_m: f64) -> Vec<Isometry3<f64>> {
    let world_from_root = Isometry3::from_parts(
        Translation3::new(0.05, -0.1, distance_m),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    );
    robot
        .root_from_links(q)
        .iter()
        .map(|p| world_from_root * p)
        .collect()
}

#[test]
fn tracker_points_scatter_as_their_first_order_covariance_over_1000_draws() {
    let robot = bar();
    let smr = robot.link_index("smr").unwrap();
    let tracker = Tracker::default();
    for distance_m in [1.5, 6.0] {
        let poses = in_front(&robot, &[0.2, 0.0], distance_m);
        let truth = poses[smr].translation.vector;
        let predicted = tracker.covariance(&truth);
        let mut rng = random::rng(7, 7);
        let mut scatter = Matrix3::zeros();
        let n = 1000;
        for _ in 0..n {
            let view = tracker.observe(&robot, &poses, &[smr], Some(&mut rng));
            let p = view[0].as_ref().unwrap();
            let e = p.point_in_world.coords - truth;
            scatter += e * e.transpose() / n as f64;
            assert_eq!(
                p.covariance_m2,
                Some(tracker.covariance(&p.point_in_world.coords))
            );
        }
        // Along each principal direction of the prediction (range, and the two angles at this
        // distance), the measured RMS within 10 % of the predicted.
        let eig = SymmetricEigen::new(predicted);
        for k in 0..3 {
            let d = eig.eigenvectors.column(k);
            let measured = (d.transpose() * scatter * d)[0].sqrt();
            let expected = eig.eigenvalues[k].sqrt();
            println!(
                "tracker at {distance_m} m, direction {k}: measured RMS {:.3} µm, predicted {:.3} µm",
                measured * 1e6,
                expected * 1e6
            );
            assert!(
                (measured / expected - 1.0).abs() < 0.1,
                "{distance_m} m, direction {k}: {measured:e} against {expected:e}"
            );
        }
        let total = scatter.trace().sqrt() / predicted.trace().sqrt();
        assert!((total - 1.0).abs() < 0.1, "total RMS ratio {total}");
    }
}

#[test]
fn a_clearance_hides_a_reflector_before_its_line_of_sight_is_crossed() {
    // The shield swinging up towards the line of sight: with a plan's 20 mm clearance it hides
    // the reflector at a smaller angle than without, and never where it does not without.
    let robot = bar();
    let smr = robot.link_index("smr").unwrap();
    let plain = Tracker::default();
    let clear = Tracker {
        clearance_m: 0.02,
        ..plain
    };
    let first_hidden = |t: &Tracker| {
        (0..=200).find(|&k| {
            let a = std::f64::consts::FRAC_PI_2 * k as f64 / 200.0;
            let poses = in_front(&robot, &[0.0, a], 2.0);
            matches!(
                t.observe(&robot, &poses, &[smr], None)[0],
                Err(ViewLoss::HiddenBy { .. })
            )
        })
    };
    let (with, without) = (first_hidden(&clear).unwrap(), first_hidden(&plain).unwrap());
    println!("shield hides from step {with} with a 20 mm clearance, {without} without");
    assert!(with < without, "{with} {without}");
}

#[test]
fn tracker_views_are_lost_out_of_range_too_oblique_or_hidden_by_a_link() {
    let robot = bar();
    let smr = robot.link_index("smr").unwrap();
    let tracker = Tracker::default();
    let view = |q: [f64; 2], distance_m: f64| {
        let poses = in_front(&robot, &q, distance_m);
        tracker.observe(&robot, &poses, &[smr], None).remove(0)
    };
    assert!(view([0.0, 0.0], 2.0).is_ok());
    assert!(matches!(view([0.0, 0.0], 0.5), Err(ViewLoss::OutOfRange)));
    assert!(matches!(view([0.0, 0.0], 25.0), Err(ViewLoss::OutOfRange)));
    // The bar turned by 40° turns the reflector beyond its 30° acceptance.
    assert!(matches!(view([0.7, 0.0], 2.0), Err(ViewLoss::TooOblique)));
    // The shield swung up between the station and the reflector.
    let hidden = view([0.0, std::f64::consts::FRAC_PI_2], 2.0);
    assert!(matches!(hidden, Err(ViewLoss::HiddenBy { link }) if link == "shield"));
}

/// `scenarios/NAME.toml` with `edits` (text replacements) applied, parsed as if shipped.
fn shipped(name: &str, edits: &[(&str, &str)]) -> ScenarioSet {
    let path = format!("scenarios/{name}.toml");
    let text = std::fs::read_to_string(common::crate_path(&path)).unwrap();
    common::scenario(&common::edited(&text, edits), &path)
}

/// Every trial of every method succeeded, at least 95 % of the views were measured, and the
/// held-out error and the bound are reported.
fn assert_complete(name: &str, s: &Summary) {
    let p = &s.points[0];
    for m in &p.methods {
        assert_eq!(
            m.trials_ok, p.trials,
            "{name} {}: {:?}",
            m.method, m.failures
        );
        assert!(m.truth_position_mm.is_some() && m.test_position_mm.is_some());
    }
    let share = p.views_measured as f64 / p.views_commanded as f64;
    println!(
        "{name}: {} of {} views measured ({:.1} %), bound {:?} mm",
        p.views_measured,
        p.views_commanded,
        share * 100.0,
        p.bound_rms_mm
    );
    assert!(share >= 0.95, "{name}: {share}");
    assert!(p.bound_rms_mm.is_some_and(|b| b > 0.0), "{name}");
}

/// The shipped scenario `name` run as shipped, and checked complete ([`assert_complete`]).
fn run_complete(name: &str) -> Summary {
    let (_, s) = common::run_and_summarise(&shipped(name, &[]), 2);
    assert_complete(name, &s);
    s
}

/// The figures of method `name` at the first point.
fn method<'a>(s: &'a Summary, name: &str) -> &'a rig::report::MethodSummary {
    s.points[0]
        .methods
        .iter()
        .find(|m| m.method == name)
        .unwrap()
}

#[test]
fn the_arm_measured_by_a_tracker_runs_end_to_end_and_the_compensated_method_meets_the_bound() {
    let s = run_complete("arm6_tracker");
    let compensated = method(&s, "compensated");
    // The servo sag (0.25 mm on average) is modelled: the residuals are the tracker's noise.
    let chi2 = compensated.mean_chi2_per_dof.unwrap();
    assert!((chi2 - 1.0).abs() < 0.1, "χ²/dof {chi2}");
    let mean = compensated.truth_position_mm.unwrap().mean;
    assert!(mean < 0.15, "compensated mean {mean} mm");
}

#[test]
fn the_scara_seen_by_the_camera_runs_end_to_end() {
    let s = run_complete("scara_camera");
    let refined = method(&s, "refined");
    let ratio = refined.rms_over_bound.unwrap();
    assert!(ratio > 0.7 && ratio < 1.3, "RMS/bound {ratio}");
}

#[test]
fn both_new_scenarios_recover_the_truth_exactly_without_noise_and_with_rigid_physics() {
    let rigid = ("preset = \"realistic\"", "preset = \"ideal\"");
    let few = ("trials = 20", "trials = 2");
    for (name, quiet) in [
        (
            "arm6_tracker",
            vec![
                ("range_noise_um = 5.0", "range_noise_um = 0.0"),
                ("range_noise_ppm = 1.0", "range_noise_ppm = 0.0"),
                ("angle_noise_urad = 3.0", "angle_noise_urad = 0.0"),
            ],
        ),
        ("scara_camera", vec![("noise_px = 0.1", "noise_px = 0.0")]),
    ] {
        let mut edits = vec![rigid, few];
        edits.extend(quiet);
        let (_, s) = common::run_and_summarise(&shipped(name, &edits), 2);
        for m in &s.points[0].methods {
            assert_eq!(m.trials_ok, 2, "{name} {}", m.method);
            let max = m.truth_position_mm.unwrap().max;
            println!("{name} noise-free, rigid: {} max {max:e} mm", m.method);
            assert!(max < 1e-9, "{name} {}: {max:e} mm", m.method);
        }
    }
}

#[test]
fn the_refinement_is_efficient_on_tracker_data() {
    // Kinematics only, so that the tracker's noise is the only error: the spread of the
    // refined model's held-out error is the Cramér–Rao bound's.
    let set = shipped(
        "arm6_tracker",
        &[
            ("preset = \"realistic\"", "preset = \"kinematic\""),
            ("trials = 20", "trials = 100"),
            (
                "methods = [\"point\", \"refined\", \"compensated\"]",
                "methods = [\"refined\"]",
            ),
        ],
    );
    let (_, s) = common::run_and_summarise(&set, 2);
    let ratio = s.points[0].methods[0].rms_over_bound.unwrap();
    println!("arm6 tracker, kinematic: refined RMS/bound {ratio:.3}");
    assert!((ratio - 1.0).abs() < 0.1, "RMS/bound {ratio}");
}

#[test]
fn automatic_placement_faces_the_targets_to_the_instrument() {
    // The arm's reflector faces the tool's y axis at home; the placement turns that normal back
    // at the tracker and puts the reflector 3 m ahead.
    let set = shipped("arm6_tracker", &[]);
    let s = &set.points[0];
    let smr = s.robot.link_index("smr").unwrap();
    assert_eq!(s.ends, vec![smr]);
    let at_home = s.world_from_root * s.robot.root_from_links(&s.robot.home())[smr];
    assert!((at_home.translation.vector - Vector3::new(0.0, 0.0, 3.0)).norm() < 1e-12);
    let normal = at_home.rotation * Vector3::z();
    assert!((normal + Vector3::z()).norm() < 1e-12, "{normal}");
    // An explicit base pose is taken as given (without the accuracy test, whose cube the
    // tracker would not see from there: refused, naming the pose).
    let text = std::fs::read_to_string(common::crate_path("scenarios/arm6_tracker.toml")).unwrap();
    let placed = "\n[placement]\nbase_xyz_mm = [100, -200, 2500]\nbase_rpy_deg = [90, 0, 0]\n";
    let e = rig::experiment::scenario::parse(
        &(text.clone() + placed),
        &common::crate_path("scenarios/arm6_tracker.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("accuracy.edge_mm: P1 at (") && e.contains("would not measure"),
        "{e}"
    );
    let without_test = text.split("\n[accuracy]").next().unwrap().to_string();
    let text = without_test + placed;
    let set = common::scenario(&text, "scenarios/arm6_tracker.toml");
    let p = set.points[0].world_from_root;
    assert!((p.translation.vector - Vector3::new(0.1, -0.2, 2.5)).norm() < 1e-15);
    assert!((p.rotation.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
}

#[test]
fn bad_targets_tracker_keys_and_placements_are_refused_naming_the_key() {
    let base = std::fs::read_to_string(common::crate_path("scenarios/arm6_tracker.toml")).unwrap();
    for (from, to, key, words) in [
        (
            "link = \"tool0\"",
            "link = \"nowhere\"",
            "targets[0].link",
            "no link 'nowhere'",
        ),
        (
            "link = \"tool0\"",
            "link = \"base_link\"",
            "targets[0].link",
            "no joint moves",
        ),
        (
            "kind = \"reflector\"",
            "kind = \"plate\"",
            "targets[0].kind",
            "measures reflectors",
        ),
        (
            "kind = \"reflector\"",
            "kind = \"ball\"",
            "targets[0].kind",
            "unknown kind 'ball'",
        ),
        (
            "name = \"smr\"",
            "name = \"forearm_link\"",
            "targets[0].name",
            "forearm_link",
        ),
        (
            "distance_mm = 3000.0",
            "distance_mm = 30000.0",
            "tracker.distance_mm",
            "outside the tracker's range",
        ),
        (
            "angle_noise_urad = 3.0",
            "angle_noise_urad = 0.0",
            "tracker.angle_noise_urad",
            "both",
        ),
        (
            "angle_noise_urad = 3.0",
            "angle_noise_urad = 1e-9",
            "tracker.angle_noise_urad",
            "must be 0 or a number from 0.001",
        ),
        ("[tracker]", "[camera]\n[tracker]", "tracker", "not both"),
        (
            "methods = [\"point\", \"refined\", \"compensated\"]",
            "methods = [\"pose-all\"]",
            "methods",
            "the tracker does not measure",
        ),
        (
            "[plan]",
            "[placement]\nbase_rpy_deg = [0, 0, 0]\n[plan]",
            "placement.base_xyz_mm",
            "is required",
        ),
    ] {
        let text = common::edited(&base, &[(from, to)]);
        let err = rig::experiment::scenario::parse(
            &text,
            &common::crate_path("scenarios/arm6_tracker.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            err.contains(&format!(": {key}: ")) && err.contains(words),
            "{to}: {err}"
        );
    }
    // A fixed-length array with more values than it takes is refused, not cut short.
    let long = common::edited(
        &base,
        &[(
            "xyz_mm = [0.0, 10.0, 0.0]",
            "xyz_mm = [0.0, 10.0, 0.0, 5.0]",
        )],
    );
    let err =
        rig::experiment::scenario::parse(&long, &common::crate_path("scenarios/arm6_tracker.toml"))
            .unwrap_err()
            .to_string();
    let line = long[..long.find("xyz_mm = [0.0, 10.0, 0.0, 5.0]").unwrap()]
        .matches('\n')
        .count()
        + 1;
    assert!(
        err.contains(&format!("arm6_tracker.toml:{line}:10: targets[0].xyz_mm: "))
            && err.contains("expected an array of length 3"),
        "{err}"
    );
    // Targets at home that face opposite ways cannot be placed automatically.
    let opposed = common::edited(
        &base,
        &[(
            "rpy_deg = [-90.0, 0.0, 0.0]",
            "rpy_deg = [-90.0, 0.0, 0.0]\n\n[[targets]]\nname = \"back\"\nlink = \"tool0\"\nrpy_deg = [90.0, 0.0, 0.0]",
        )],
    );
    let err = rig::experiment::scenario::parse(
        &opposed,
        &common::crate_path("scenarios/arm6_tracker.toml"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("placement") && err.contains("face opposite ways"),
        "{err}"
    );
}

#[test]
fn a_reports_data_identifies_again_with_its_nominal_urdf_which_holds_the_targets() {
    // The reflector is a link the arm's URDF lacks; the report's nominal.urdf has it, so
    // `rig identify` reads the report's data with it.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::crate_path("scenarios/arm6_tracker.toml")).unwrap();
    let arm = common::crate_path("urdf/arm6.urdf").display().to_string();
    let text = common::edited(
        &text,
        &[("trials = 20", "trials = 1"), ("../urdf/arm6.urdf", &arm)],
    );
    std::fs::write(dir.path().join("arm.toml"), text).unwrap();
    let (ok, _, stderr) = common::run_rig(dir.path(), &["scenario", "arm.toml", "--out", "report"]);
    assert!(ok, "{stderr}");
    let (ok, stdout, stderr) = common::run_rig(
        dir.path(),
        &[
            "identify",
            "--urdf",
            "report/nominal.urdf",
            "--data",
            "report/data/trial000.csv",
            "--truth",
            "report/truth.urdf",
            "--method",
            "refined",
        ],
    );
    assert!(ok, "{stderr}");
    assert!(stdout.contains("smr"), "{stdout}");
    // The URDF without the target cannot read it, and says which end it lacks.
    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &[
            "identify",
            "--urdf",
            &common::crate_path("urdf/arm6.urdf").display().to_string(),
            "--data",
            "report/data/trial000.csv",
        ],
    );
    assert!(!ok);
    assert!(stderr.contains("smr"), "{stderr}");
}

#[test]
fn synth_measures_named_targets_with_the_tracker_and_writes_the_nominal_that_holds_them() {
    let dir = tempfile::tempdir().unwrap();
    let arm = common::crate_path("urdf/arm6.urdf").display().to_string();
    let (ok, stdout, stderr) = common::run_rig(
        dir.path(),
        &[
            "synth",
            "--urdf",
            &arm,
            "--out",
            "arm.csv",
            "--camera",
            "tracker",
            "--target",
            "tool0,0,10,0,-90,0,0",
            "--samples-per-joint",
            "10",
            "--range-fraction",
            "0.15",
        ],
    );
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("ends tool0_target, laser tracker"),
        "{stdout}"
    );
    let nominal = rig::model::urdf::load(&dir.path().join("arm_nominal.urdf")).unwrap();
    let target = nominal.link_index("tool0_target").unwrap();
    let tool = nominal.link_index("tool0").unwrap();
    let home = nominal.root_from_links(&nominal.home());
    let offset = home[tool].inverse() * home[target];
    assert!((offset.translation.vector - Vector3::new(0.0, 0.01, 0.0)).norm() < 1e-12);
    // `rig identify` reads them with that nominal, and the refinement weighs them by the
    // tracker's covariances.
    let (ok, stdout, stderr) = common::run_rig(
        dir.path(),
        &[
            "identify",
            "--urdf",
            "arm_nominal.urdf",
            "--data",
            "arm.csv",
            "--method",
            "refined",
        ],
    );
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("weighted by the point covariances"),
        "{stdout}"
    );
    // Two unnamed targets on one link are told apart; a named one keeps its name.
    let (ok, stdout, stderr) = common::run_rig(
        dir.path(),
        &[
            "synth",
            "--urdf",
            &arm,
            "--out",
            "two.csv",
            "--camera",
            "tracker",
            "--target",
            "tool0,0,10,0,-90,0,0",
            "--target",
            "tool0,0,10,10,-90,0,0",
            "--target",
            "smr=tool0,10,10,0,-90,0,0",
            "--range-fraction",
            "0.1",
        ],
    );
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("ends tool0_target, tool0_target_2, smr"),
        "{stdout}"
    );
    assert!(stdout.contains("two_nominal.urdf"), "{stdout}");
    // A malformed target is refused with the syntax.
    let (ok, _, stderr) = common::run_rig(
        dir.path(),
        &[
            "synth",
            "--urdf",
            &arm,
            "--out",
            "b.csv",
            "--target",
            "tool0,1,2",
        ],
    );
    assert!(!ok);
    assert!(stderr.contains("LINK,X,Y,Z"), "{stderr}");
    assert!(!dir.path().join("b.csv").exists());
    // A noise flag the measurement does not use is refused, not ignored.
    for (camera, flag, words) in [
        ("tracker", "--noise-px", "--camera tracker does not use it"),
        ("gaussian", "--noise-mm", "--camera gaussian has its own"),
    ] {
        let (ok, _, stderr) = common::run_rig(
            dir.path(),
            &[
                "synth", "--urdf", &arm, "--out", "b.csv", "--camera", camera, flag, "0.2",
            ],
        );
        assert!(!ok);
        assert!(stderr.contains(words), "{stderr}");
    }
    assert!(!dir.path().join("b.csv").exists());
}

#[test]
fn a_group_starved_by_lost_views_says_which_views_were_lost_and_why() {
    // The arm seen by the camera without targets or ranges of its own: the shoulder's sweep
    // takes the tool out of view, and the failure says so rather than blaming the plan.
    let text = format!(
        "robot = \"{}\"\ntrials = 2\n[camera]\n[plan]\nsamples_per_joint = 6\n",
        common::crate_path("urdf/arm6.urdf").display()
    );
    let (_, s) = common::run_and_summarise(&common::scenario(&text, "arm.toml"), 1);
    let point = &s.points[0].methods[0];
    assert_eq!(point.trials_ok, 0);
    let (reason, trials) = &point.failures[0];
    assert_eq!(*trials, 2);
    assert!(
        reason.contains("group 'shoulder_lift'")
            && reason.contains("because views were lost in that group")
            && reason.contains("outside the image"),
        "{reason}"
    );
    // A sweep of the tracker's keys in a camera scenario is refused, naming the sweep.
    let sweep = format!("{text}[sweep]\nkey = \"tracker.distance_mm\"\nvalues = [1000]\n");
    let err = rig::experiment::scenario::parse(&sweep, std::path::Path::new("arm.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("sweep.key") && err.contains("[tracker]"),
        "{err}"
    );
}

//! `rig init`: on robots the tests do not ship (variants written here), the scenario it writes
//! loads and runs (every trial ok, at least 95 % of the views measured, the compensated
//! method's held-out RMS within 1.5 times its extended bound); its target sits off every
//! joint's axis and is measured at home; what it cannot set up it refuses with the reason and a
//! non-zero exit; it never writes over a file it was not asked to replace.

use std::path::Path;

use rig::experiment::init::MIN_AXIS_DISTANCE_M;
use rig::experiment::scenario::{self, ScenarioSet};

use crate::common::{crate_path, edited, run_and_summarise, run_rig, snapshot};

/// A two-finger gripper on the arm's tool flange: a palm on a fixed joint, a prismatic finger
/// and a second that mimics it (as the Franka Panda's hand is described).
const GRIPPER: &str = r#"  <joint name="hand_mount" type="fixed">
    <parent link="tool0"/>
    <child link="hand"/>
    <origin xyz="0 0.02 0" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <link name="hand"/>
  <joint name="finger_1" type="prismatic">
    <parent link="hand"/>
    <child link="finger_1_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>
  <link name="finger_1_link"/>
  <joint name="finger_2" type="prismatic">
    <parent link="hand"/>
    <child link="finger_2_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
    <mimic joint="finger_1"/>
  </joint>
  <link name="finger_2_link"/>
"#;

/// The shipped arm, renamed, with the gripper on its flange.
fn gripper_arm() -> String {
    let text = std::fs::read_to_string(crate_path("urdf/arm6.urdf")).unwrap();
    edited(
        &text,
        &[
            ("<robot name=\"arm6\"", "<robot name=\"gripper_arm\""),
            ("</robot>", &format!("{GRIPPER}</robot>")),
        ],
    )
}

/// The shipped SCARA, renamed, its second link 50 mm longer.
fn long_scara() -> String {
    let text = std::fs::read_to_string(crate_path("urdf/scara.urdf")).unwrap();
    edited(
        &text,
        &[
            ("<robot name=\"scara\"", "<robot name=\"long_scara\""),
            ("<origin xyz=\"0.25 0 0\"", "<origin xyz=\"0.3 0 0\""),
        ],
    )
}

/// Writes `urdf` as `dir/robots/NAME.urdf`.
fn write_robot(dir: &Path, name: &str, urdf: &str) {
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::write(dir.join("robots").join(format!("{name}.urdf")), urdf).unwrap();
}

/// `rig init` in `dir` with `args`, which must succeed; its stdout.
fn init(dir: &Path, args: &[&str]) -> String {
    let mut all = vec!["init"];
    all.extend_from_slice(args);
    let (ok, out, err) = run_rig(dir, &all);
    assert!(ok, "rig init {args:?}: {err}");
    out
}

/// `rig init` in `dir` with `args`, which must fail; its stderr.
fn init_fails(dir: &Path, args: &[&str]) -> String {
    let mut all = vec!["init"];
    all.extend_from_slice(args);
    let (ok, _, err) = run_rig(dir, &all);
    assert!(!ok, "rig init {args:?} succeeded");
    err
}

/// The target's place at home, in the robot's root frame, against every calibrated joint's
/// axis: the smallest distance.
fn nearest_axis_m(set: &ScenarioSet) -> f64 {
    let s = &set.points[0];
    let r = &s.robot;
    let poses = r.root_from_links(&r.home());
    let p = poses[s.ends[0]].translation.vector;
    let mut nearest = f64::INFINITY;
    for m in 0..r.dof() {
        if s.plan.is_held(m) || !r.movable(m).kind.is_rotary() {
            continue;
        }
        let j = r.movable_joint(m);
        let frame = poses[r.joint_links(j).0] * r.joint(j).parent_from_joint;
        let a = frame.rotation * r.movable_axis(m).into_inner();
        let o = frame.translation.vector;
        let foot = o + a * a.dot(&(p - o));
        nearest = nearest.min((p - foot).norm());
    }
    nearest
}

/// Runs the scenario and checks what the issue asks: every trial ok, at least 95 % of views
/// measured, the compensated method within 1.5 times its extended bound.
fn runs_well(set: &ScenarioSet, what: &str) {
    let (_, summary) = run_and_summarise(set, 2);
    let p = &summary.points[0];
    let trials = set.points[0].trials;
    for m in &p.methods {
        assert_eq!(
            m.trials_ok, trials,
            "{what}: {}: {:?}",
            m.method, m.failures
        );
    }
    let measured = p.views_measured as f64 / p.views_commanded as f64;
    assert!(measured >= 0.95, "{what}: {measured}");
    let c = p
        .methods
        .iter()
        .find(|m| m.method == "compensated")
        .unwrap();
    let rms = c.truth_position_mm.as_ref().unwrap().rms;
    let bound = p.bound_compensated_rms_mm.unwrap();
    assert!(rms <= 1.5 * bound, "{what}: {rms} mm against {bound} mm");
}

/// The shipped UR5's folder copied into `dir/ur5` (its meshes beside it), with the gripper on
/// its flange as `ur5/gripper_ur5.urdf`.
fn gripper_ur5(dir: &Path) {
    copy_dir(&crate_path("urdf/ur5"), &dir.join("ur5"));
    let text = std::fs::read_to_string(crate_path("urdf/ur5/ur5.urdf")).unwrap();
    let gripper = GRIPPER.replacen("<parent link=\"tool0\"/>", "<parent link=\"ee_link\"/>", 1);
    let urdf = edited(&text, &[("</robot>", &format!("{gripper}</robot>"))]);
    std::fs::write(dir.join("ur5/gripper_ur5.urdf"), urdf).unwrap();
}

#[test]
fn a_ur5_with_a_gripper_runs_from_rig_init_with_the_tracker() {
    let dir = tempfile::tempdir().unwrap();
    gripper_ur5(dir.path());
    let out = init(dir.path(), &["ur5/gripper_ur5.urdf", "--trials", "3"]);
    assert!(out.contains("smr on hand (where the arm ends)"), "{out}");
    let file = dir.path().join("gripper_ur5_tracker.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    let toml: toml::Table = text.parse().unwrap();
    assert_eq!(toml["robot"].as_str(), Some("ur5/gripper_ur5.urdf"));
    // Its meshes' package is the folder they ship in.
    assert_eq!(toml["packages"]["ur_description"].as_str(), Some("ur5"));
    assert_eq!(toml["plan"]["kind"].as_str(), Some("poses"));
    assert_eq!(toml["nongeometric"]["preset"].as_str(), Some("derived"));
    let set = scenario::load(&file).unwrap();
    let s = &set.points[0];
    assert_eq!(s.mesh_files.len(), 7);
    // The fingers move no target: held, the arm's six joints calibrated.
    let held: Vec<&str> = (s.plan.held.iter())
        .map(|&m| s.robot.movable(m).name.as_str())
        .collect();
    assert_eq!(held, ["finger_1", "finger_2"]);
    assert!(nearest_axis_m(&set) >= MIN_AXIS_DISTANCE_M - 1e-9);
    runs_well(&set, "UR5 with a gripper, tracker");
}

#[test]
fn the_gripper_arm_holds_its_fingers_and_keeps_off_every_axis() {
    let dir = tempfile::tempdir().unwrap();
    write_robot(dir.path(), "gripper_arm", &gripper_arm());
    let out = init(dir.path(), &["robots/gripper_arm.urdf", "--tracker"]);
    assert!(out.contains("smr on hand (where the arm ends)"), "{out}");
    let set = scenario::load(&dir.path().join("gripper_arm_tracker.toml")).unwrap();
    let s = &set.points[0];
    assert_eq!(s.plan.held.len(), 2);
    assert!(nearest_axis_m(&set) >= MIN_AXIS_DISTANCE_M - 1e-9);
}

#[test]
fn a_longer_scara_runs_from_rig_init_with_the_camera_and_the_tracker() {
    let dir = tempfile::tempdir().unwrap();
    write_robot(dir.path(), "long_scara", &long_scara());
    for instrument in ["--camera", "--tracker"] {
        init(
            dir.path(),
            &["robots/long_scara.urdf", instrument, "--trials", "3"],
        );
        let file = dir
            .path()
            .join(format!("long_scara_{}.toml", &instrument[2..]));
        let toml: toml::Table = std::fs::read_to_string(&file).unwrap().parse().unwrap();
        // Four calibrated joints: a joint plan over the visible ranges, with the point method.
        assert_eq!(toml["plan"]["range"].as_str(), Some("visible"));
        let methods = toml["methods"].as_array().unwrap();
        assert_eq!(methods[0].as_str(), Some("point"));
        let set = scenario::load(&file).unwrap();
        assert!(nearest_axis_m(&set) >= MIN_AXIS_DISTANCE_M - 1e-9);
        runs_well(&set, instrument);
    }
}

#[test]
fn the_shipped_ur5_scenario_is_what_rig_init_writes() {
    let dir = tempfile::tempdir().unwrap();
    let scenarios = dir.path().join("scenarios");
    std::fs::create_dir_all(&scenarios).unwrap();
    let urdf = dir.path().join("urdf");
    copy_dir(&crate_path("urdf/ur5"), &urdf.join("ur5"));
    init(
        dir.path(),
        &[
            "urdf/ur5/ur5.urdf",
            "--tracker",
            "--out",
            "scenarios/ur5_tracker.toml",
        ],
    );
    let written = std::fs::read_to_string(scenarios.join("ur5_tracker.toml")).unwrap();
    let shipped = std::fs::read_to_string(crate_path("scenarios/ur5_tracker.toml")).unwrap();
    assert_eq!(written, shipped);
}

/// Copies the files of `from` into `to`, recursively.
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        let dest = to.join(path.file_name().unwrap());
        if path.is_dir() {
            copy_dir(&path, &dest);
        } else {
            std::fs::copy(&path, &dest).unwrap();
        }
    }
}

#[test]
fn rig_init_refuses_what_it_cannot_set_up_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    write_robot(dir.path(), "gripper_arm", &gripper_arm());
    let arm = "robots/gripper_arm.urdf";
    let err = init_fails(dir.path(), &[arm, "--target", "nowhere"]);
    assert!(
        err.contains(
            "the robot has no link 'nowhere'; the links a joint moves are: 'shoulder_link'"
        ),
        "{err}"
    );
    let err = init_fails(dir.path(), &[arm, "--target", "base_link"]);
    assert!(err.contains("no joint moves link 'base_link'"), "{err}");
    let err = init_fails(dir.path(), &[arm, "--target", "finger_2_link"]);
    assert!(
        err.contains("link 'finger_2_link' is moved by joint 'finger_2', which mimics 'finger_1'"),
        "{err}"
    );
    // Six joints at once sweep the plate out of the camera's view.
    let err = init_fails(dir.path(), &[arm, "--camera"]);
    assert!(
        err.contains("the robot is too big for the stereo camera's view"),
        "{err}"
    );
    // A robot with nothing movable.
    let text = std::fs::read_to_string(crate_path("urdf/arm6.urdf")).unwrap();
    let rigid = text
        .replace("type=\"revolute\"", "type=\"fixed\"")
        .replace("type=\"continuous\"", "type=\"fixed\"");
    write_robot(dir.path(), "rigid", &rigid);
    let err = init_fails(dir.path(), &["robots/rigid.urdf"]);
    assert!(err.contains("robot 'arm6' has no movable joint"), "{err}");
    // Nothing was written.
    assert!(!dir.path().join("gripper_arm_tracker.toml").exists());
    assert!(!dir.path().join("rigid_tracker.toml").exists());
}

#[test]
fn rig_init_never_replaces_a_file_unasked_nor_the_urdf() {
    let dir = tempfile::tempdir().unwrap();
    write_robot(dir.path(), "gripper_arm", &gripper_arm());
    let arm = "robots/gripper_arm.urdf";
    std::fs::write(dir.path().join("gripper_arm_tracker.toml"), "mine").unwrap();
    let before = snapshot(dir.path());
    let err = init_fails(dir.path(), &[arm]);
    assert!(err.contains("exists; give --force to replace it"), "{err}");
    let err = init_fails(dir.path(), &[arm, "--out", arm, "--force"]);
    assert!(err.contains("gripper_arm.urdf"), "{err}");
    let err = init_fails(dir.path(), &[arm, "--out", "missing/s.toml"]);
    assert!(err.contains("the scenario's folder must exist"), "{err}");
    assert_eq!(snapshot(dir.path()), before);
    init(dir.path(), &[arm, "--force"]);
    let text = std::fs::read_to_string(dir.path().join("gripper_arm_tracker.toml")).unwrap();
    assert!(text.starts_with("# Made by `rig init robots/gripper_arm.urdf --tracker`"));
    // A scenario in a folder of its own names the robot relative to that folder.
    std::fs::create_dir_all(dir.path().join("runs/a")).unwrap();
    init(dir.path(), &[arm, "--out", "runs/a/arm.toml"]);
    let toml: toml::Table = std::fs::read_to_string(dir.path().join("runs/a/arm.toml"))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(
        toml["robot"].as_str(),
        Some("../../robots/gripper_arm.urdf")
    );
    assert_eq!(toml["name"].as_str(), Some("arm"));
}

//! Held joints: a joint that moves no target (a finger beside the tracker's reflector) is held
//! at one value in every command, has no calibration group, is listed in the report, and
//! changes nothing in what every method identifies of the other joints; its keys are checked.

use std::path::{Path, PathBuf};

use rig::experiment::runner::RunResult;
use rig::experiment::scenario::{self, ScenarioSet};
use rig::identify::IdentifyError;
use rig::identify::held::{HeldJoint, NotHeld};
use rig::measure::measurement::Group;
use rig::model::cpc::CpcModel;
use rig::model::robot::Motion;

use crate::common::{crate_path, edited, run_and_summarise, run_rig};

/// The arm's reflector as a link of its own in the URDF (where `arm6_tracker.toml`'s target
/// sits), so that the robot with a finger differs from the one without by the finger alone.
const SMR: &str = r#"  <joint name="smr_mount" type="fixed">
    <parent link="tool0"/>
    <child link="smr"/>
    <origin xyz="0 0.01 0" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <link name="smr"/>
"#;

/// A prismatic finger on the last link, beside the tool: massless and without collision
/// geometry, so that it changes nothing but the configuration.
const FINGER: &str = r#"  <joint name="finger" type="prismatic">
    <parent link="wrist_3_link"/>
    <child link="finger_link"/>
    <origin xyz="-0.03 0.02 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>
  <link name="finger_link"/>
"#;

/// The arm with its reflector link, with the finger or without.
fn arm_text(finger: bool) -> String {
    let text = std::fs::read_to_string(crate_path("urdf/arm6.urdf")).unwrap();
    let tail = if finger {
        format!("{SMR}{FINGER}</robot>")
    } else {
        format!("{SMR}</robot>")
    };
    edited(&text, &[("</robot>", &tail)])
}

/// A tracker scenario on the arm (the plan of `arm6_tracker.toml`) with the physics `preset`,
/// `plan_extra` appended to its `[plan]`.
fn scenario_text(urdf: &str, methods: &str, preset: &str, plan_extra: &str) -> String {
    format!(
        r#"name = "held"
robot = "{urdf}"
seed = 5
trials = 3
methods = {methods}

[nongeometric]
preset = "{preset}"

[tracker]
range_noise_um = 5.0
range_noise_ppm = 1.0
angle_noise_urad = 3.0
distance_mm = 3000.0

[[targets]]
link = "smr"
kind = "reflector"

[plan]
samples_per_joint = 20
test_configurations = 19
range_fraction = 0.5
{plan_extra}
[plan.joints.shoulder_pan]
range_deg = 15

[plan.joints.wrist_2]
range_deg = 15
"#
    )
}

/// Both arms and a kinematic scenario file for each in `dir`: (with the finger, without).
fn write_pair(dir: &Path, methods: &str, plan_extra: &str) -> (PathBuf, PathBuf) {
    write_pair_with(dir, methods, "kinematic", plan_extra)
}

/// As [`write_pair`], with the physics `preset`.
fn write_pair_with(
    dir: &Path,
    methods: &str,
    preset: &str,
    plan_extra: &str,
) -> (PathBuf, PathBuf) {
    let mut files = Vec::new();
    for (finger, stem) in [(true, "finger"), (false, "plain")] {
        std::fs::write(dir.join(format!("{stem}.urdf")), arm_text(finger)).unwrap();
        let path = dir.join(format!("{stem}.toml"));
        let text = scenario_text(&format!("{stem}.urdf"), methods, preset, plan_extra);
        std::fs::write(&path, text).unwrap();
        files.push(path);
    }
    (files[0].clone(), files[1].clone())
}

fn load(path: &Path) -> ScenarioSet {
    scenario::load(path).expect("scenario loads")
}

/// Every method of every trial of `finger` identified the arm's joints and its reflector as in
/// `plain`, bit for bit, and scored alike; the finger kept the nominal model's parameters.
fn assert_same_identification(set: &ScenarioSet, finger: &RunResult, plain: &RunResult) {
    let s = &set.points[0];
    for (tf, tp) in finger.trials.iter().zip(&plain.trials) {
        assert_eq!(tf.world_from_root, tp.world_from_root);
        assert_eq!(tf.data.samples.len(), tp.data.samples.len());
        for (a, b) in tf.data.samples.iter().zip(&tp.data.samples) {
            assert_eq!(
                a.points, b.points,
                "trial {} {:?} {}",
                tf.trial, a.group, a.id
            );
        }
        assert_eq!(tf.bound_rms_m, tp.bound_rms_m, "trial {}", tf.trial);
        assert!(tf.bound_rms_m.is_some());
        assert_eq!(tf.data.samples.len(), tp.data.samples.len());
        for (mf, mp) in tf.methods.iter().zip(&tp.methods) {
            let what = format!("trial {} method {}", tf.trial, mf.method.name());
            let (a, b) = match (&mf.result, &mp.result) {
                (Ok(a), Ok(b)) => (a, b),
                (a, b) => panic!("{what}: {:?} / {:?}", a.as_ref().err(), b.as_ref().err()),
            };
            for j in &b.model.joints {
                let k = a.model.joint_index(&j.name).unwrap();
                assert_eq!(a.model.joints[k], *j, "{what}: joint {}", j.name);
            }
            assert_eq!(a.model.ends, b.model.ends, "{what}");
            assert_finger_nominal_on_its_link(&a.model, &b.model, s, &what);
            assert_eq!(a.truth, b.truth, "{what}");
            assert_eq!(a.test, b.test, "{what}");
            assert_eq!(a.refine, b.refine, "{what}");
        }
    }
}

/// The calibrated robot of `finger` (a model of the arm with the finger) has every joint of
/// `plain`'s calibrated robot as it has them, and the finger where the nominal has it on its
/// link (origin and axis to 1e-12).
fn assert_finger_nominal_on_its_link(
    finger: &CpcModel,
    plain: &CpcModel,
    s: &rig::experiment::scenario::Scenario,
    what: &str,
) {
    let with = finger.to_robot(&s.robot).unwrap();
    let plain_robot = rig::model::urdf::parse(&arm_text(false), "plain.urdf").unwrap();
    let without = plain.to_robot(&plain_robot).unwrap();
    for j in without.joints() {
        let k = with.joint_index(&j.name).unwrap();
        assert_eq!(with.joint(k), j, "{what}: joint {}", j.name);
    }
    let k = with.joint_index("finger").unwrap();
    let (got, nominal) = (with.joint(k), s.robot.joint(k));
    let d = got.parent_from_joint.inverse() * nominal.parent_from_joint;
    assert!(d.translation.vector.norm() < 1e-12, "{what}: {d}");
    assert!(d.rotation.imag().norm() < 1e-12, "{what}: {d}");
    let (a, b) = (got.kind.axis().unwrap(), nominal.kind.axis().unwrap());
    assert!((a.into_inner() - b.into_inner()).norm() < 1e-12, "{what}");
}

#[test]
fn no_shipped_scenario_holds_a_joint() {
    let mut files: Vec<PathBuf> = Vec::new();
    for dir in ["scenarios", "scenarios/regression"] {
        for entry in std::fs::read_dir(crate_path(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                files.push(path);
            }
        }
    }
    assert!(files.len() >= 12, "{files:?}");
    for path in files {
        for s in load(&path).points {
            assert!(
                s.plan.held.is_empty(),
                "{}: {:?}",
                path.display(),
                s.plan.held
            );
        }
    }
}

#[test]
fn a_finger_that_moves_no_target_is_held_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let methods = r#"["point", "refined", "compensated"]"#;
    let (finger_file, plain_file) = write_pair(dir.path(), methods, "");
    let (finger_set, plain_set) = (load(&finger_file), load(&plain_file));
    let s = &finger_set.points[0];
    let f = s.robot.movable_index_by_name("finger").unwrap();
    assert_eq!(s.plan.held, vec![f]);
    let (finger, summary) = run_and_summarise(&finger_set, 2);
    let (plain, _) = run_and_summarise(&plain_set, 2);
    for m in &summary.points[0].methods {
        assert_eq!(m.trials_ok, 3, "{}: {:?}", m.method, m.failures);
        assert!(m.joints.iter().all(|j| j.joint != "finger"), "{}", m.method);
        assert_eq!(m.joints.len(), 6);
    }
    let json = serde_json::to_value(&summary).unwrap();
    assert_eq!(
        json["points"][0]["held"],
        serde_json::json!([{"joint": "finger", "value_mm": 0.0, "reason": "moves no target"}])
    );
    let printed = rig::report::tables(&summary);
    assert!(
        printed.contains("\n    finger         held at 0 mm: moves no target\n"),
        "{printed}"
    );
    // No command moves the finger; no group is the finger's.
    let cmds = rig::experiment::runner::commands(s);
    assert!(
        cmds.iter()
            .all(|c| c.q[f] == 0.0 && c.group != Group::Joint(f))
    );
    assert_eq!(cmds.len(), 6 * 20 + 19);
    assert_same_identification(&finger_set, &finger, &plain);
}

#[test]
fn a_poses_plan_holds_the_finger_and_changes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let (finger_file, plain_file) = write_pair(dir.path(), r#"["refined"]"#, "kind = \"poses\"\n");
    let (finger_set, plain_set) = (load(&finger_file), load(&plain_file));
    // As many poses as the plan without the finger: 20 per calibrated joint.
    assert_eq!(finger_set.points[0].plan.poses, Some(120));
    let (finger, summary) = run_and_summarise(&finger_set, 2);
    let (plain, _) = run_and_summarise(&plain_set, 2);
    assert_eq!(summary.points[0].methods[0].trials_ok, 3);
    assert_same_identification(&finger_set, &finger, &plain);
}

#[test]
fn hold_mm_puts_the_finger_at_its_value_in_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let extra = "approach = \"unidirectional\"\n\n[plan.joints.finger]\nhold_mm = 25\n";
    let (finger_file, _) = write_pair(dir.path(), r#"["point"]"#, extra);
    let set = load(&finger_file);
    let s = &set.points[0];
    let f = s.robot.movable_index_by_name("finger").unwrap();
    let cmds = rig::experiment::runner::commands(s);
    assert_eq!(cmds.len(), 6 * 20 + 19);
    for c in &cmds {
        assert_eq!(c.q[f], 0.025, "{:?} {}", c.group, c.id);
        assert!(c.group != Group::Joint(f));
        // The other joints back off before each command; the finger does not.
        assert_eq!(c.waypoints.len(), 1);
        assert_eq!(c.waypoints[0][f], 0.025);
    }
    let (result, summary) = run_and_summarise(&set, 2);
    assert_eq!(summary.points[0].methods[0].trials_ok, 3);
    assert_eq!(summary.points[0].held[0].value_mm, Some(25.0));
    let printed = rig::report::tables(&summary);
    assert!(printed.contains("finger         held at 25 mm: moves no target"));
    // Every sample has the finger where it was held.
    assert!(
        result.trials[0]
            .data
            .samples
            .iter()
            .all(|x| x.q[f] == 0.025)
    );
}

/// The scenario error of the finger arm's scenario with `joints` as its `[plan.joints.*]`
/// tables.
fn plan_error(joints: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let (finger_file, _) = write_pair(dir.path(), r#"["point"]"#, joints);
    let e = scenario::load(&finger_file)
        .expect_err("refused")
        .to_string();
    let file = finger_file.display().to_string();
    e.strip_prefix(&format!("{file}: "))
        .unwrap_or_else(|| panic!("{e}"))
        .to_string()
}

#[test]
fn bad_hold_keys_are_refused_naming_the_key() {
    let cases = [
        (
            "[plan.joints.finger]\nhold_deg = 1\n",
            "plan.joints.finger: unexpected hold_deg (a prismatic joint takes hold_mm)",
        ),
        (
            "[plan.joints.finger]\nhold_mm = 50\n",
            "plan.joints.finger.hold_mm: 50 leaves the joint's limits [0, 40]",
        ),
        (
            "[plan.joints.finger]\nhold_mm = -1\n",
            "plan.joints.finger.hold_mm: -1 leaves the joint's limits [0, 40]",
        ),
        (
            "[plan.joints.finger]\nhold_mm = 10\nhome_mm = 10\n",
            "plan.joints.finger: give hold_mm or home_mm, not both: a held joint stays at its home",
        ),
        (
            "[plan.joints.finger]\nrange_mm = 10\n",
            "plan.joints.finger.range_mm: joint 'finger' moves no target, so it is held (at its home, or at hold_mm), not swept",
        ),
        (
            "[plan.joints.finger]\napproach = \"unidirectional\"\n",
            "plan.joints.finger.approach: joint 'finger' moves no target, so it is held (at its home, or at hold_mm), not moved",
        ),
        (
            "[plan.joints.wrist_3]\nhold_deg = 10\n",
            "plan.joints.wrist_3.hold_deg: joint 'wrist_3' moves target 'smr', so it is calibrated, not held (only a joint that moves no target is held)",
        ),
        (
            "[plan.joints.elbow]\nhold_mm = 10\n",
            "plan.joints.elbow.hold_mm: joint 'elbow' moves target 'smr', so it is calibrated, not held (only a joint that moves no target is held)",
        ),
    ];
    for (joints, expected) in cases {
        assert_eq!(plan_error(joints), expected, "{joints}");
    }
}

#[test]
fn home_mm_holds_the_finger_there() {
    let dir = tempfile::tempdir().unwrap();
    let (finger_file, _) = write_pair(
        dir.path(),
        r#"["point"]"#,
        "[plan.joints.finger]\nhome_mm = 5\n",
    );
    let s = &load(&finger_file).points[0];
    let f = s.robot.movable_index_by_name("finger").unwrap();
    let cmds = rig::experiment::runner::commands(s);
    assert!(cmds.iter().all(|c| c.q[f] == 0.005));
}

#[test]
fn rig_identify_holds_a_joint_the_data_keep_still_and_refuses_one_that_moves() {
    let dir = tempfile::tempdir().unwrap();
    let (finger_file, _) = write_pair(dir.path(), r#"["point"]"#, "");
    let out = dir.path().join("out");
    let file = finger_file.display().to_string();
    let (ok, _, stderr) = run_rig(dir.path(), &["scenario", &file, "--out", "out"]);
    assert!(ok, "{stderr}");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"reason\": \"moves no target\""),
        "{summary}"
    );
    let args = [
        "identify",
        "--urdf",
        "out/nominal.urdf",
        "--data",
        "out/data/trial000.csv",
        "--method",
        "refined",
        "--out",
        "id",
    ];
    let (ok, stdout, stderr) = run_rig(dir.path(), &args);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains(
            "    finger         held at 0 mm: moves no measured end, one value in every row\n"
        ),
        "{stdout}"
    );
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("id/model.json")).unwrap())
            .unwrap();
    assert_eq!(
        model["held"],
        serde_json::json!([{"joint": "finger", "rotary": false, "value": 0.0}])
    );
    // The calibrated URDF has the finger where the nominal has it on its link.
    let calibrated = rig::model::urdf::load(&dir.path().join("id/calibrated.urdf")).unwrap();
    assert!(calibrated.movable_index_by_name("finger").is_some());

    // The same data with the finger moved in one row: neither calibrated nor held.
    let nominal = rig::model::urdf::load(&out.join("nominal.urdf")).unwrap();
    let mut data = rig::measure::measurement::MeasurementSet::read_csv(
        &out.join("data/trial000.csv"),
        &nominal,
    )
    .unwrap();
    let f = nominal.movable_index_by_name("finger").unwrap();
    data.samples[4].q[f] = 0.01;
    let (group, id) = (data.samples[4].group.name(&nominal), data.samples[4].id);
    for method in rig::identify::Method::ALL
        .into_iter()
        .filter(|m| !m.needs_orientation())
    {
        let e = rig::identify::run(method, &nominal, &data).unwrap_err();
        assert_eq!(
            e,
            IdentifyError::NotHeld(Box::new(NotHeld {
                joint: "finger".into(),
                ends: "smr".into(),
                group_a: data.samples[0].group.name(&nominal),
                sample_a: data.samples[0].id,
                value_a: 0.0,
                group_b: group.clone(),
                sample_b: id,
                value_b: 0.01,
            }))
        );
    }
    let e = rig::identify::run(rig::identify::Method::Point, &nominal, &data).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "joint 'finger' moves no measured end (ends in the data: smr), so it cannot be calibrated, and it is not held at one value either: group 'shoulder_pan' sample 0 has it at 0, group '{group}' sample {id} at 0.01. Keep it at one value in every row (it is then held: left at its nominal), or measure an end it moves"
        )
    );
}

#[test]
fn the_held_joint_is_reported_by_the_identification() {
    let dir = tempfile::tempdir().unwrap();
    let (finger_file, _) = write_pair(dir.path(), r#"["point"]"#, "");
    let set = load(&finger_file);
    let s = &set.points[0];
    let (result, _) = run_and_summarise(&set, 2);
    let data = &result.trials[0].data;
    let (id, _) = rig::identify::run(rig::identify::Method::Point, &s.robot, data).unwrap();
    assert_eq!(
        id.held,
        vec![HeldJoint {
            joint: "finger".into(),
            motion: Motion::Linear,
            value: 0.0
        }]
    );
    assert_eq!(id.fits.len(), 6);
    assert!(id.fits.iter().all(|f| f.joint != "finger"));
    // The exported robot keeps the finger.
    let robot = id.model.to_robot(&s.robot).unwrap();
    assert_eq!(robot.dof(), 7);
}

#[test]
fn with_derived_physics_every_trial_runs_and_the_finger_is_held() {
    let dir = tempfile::tempdir().unwrap();
    let methods = r#"["point", "refined", "compensated"]"#;
    let (finger_file, _) = write_pair_with(dir.path(), methods, "derived", "");
    let set = load(&finger_file);
    let (result, summary) = run_and_summarise(&set, 2);
    assert_eq!(summary.points[0].held.len(), 1);
    for m in &summary.points[0].methods {
        assert_eq!(m.trials_ok, 3, "{}: {:?}", m.method, m.failures);
    }
    let f = set.points[0].robot.movable_index_by_name("finger").unwrap();
    // The physics holds the finger at home: every sample records its commanded value.
    assert!(
        result
            .trials
            .iter()
            .all(|t| t.data.samples.iter().all(|x| x.q[f] == 0.0))
    );
    assert!(summary.points[0].bound_rms_mm.is_some());
    assert!(summary.points[0].bound_compensated_rms_mm.is_some());
}

#[test]
fn rig_design_studies_the_calibrated_joints_only() {
    let dir = tempfile::tempdir().unwrap();
    let (finger_file, plain_file) = write_pair(dir.path(), r#"["refined"]"#, "");
    let (finger_set, plain_set) = (load(&finger_file), load(&plain_file));
    let study = |set: &ScenarioSet| {
        rig::experiment::design::study(&set.points[0], &[0.25, 0.5], &[10, 20], Some(1e-3))
    };
    let (with, without) = (study(&finger_set), study(&plain_set));
    let names = |d: &rig::experiment::design::Design| -> Vec<String> {
        d.joints.iter().map(|t| t.joint.clone()).collect()
    };
    assert_eq!(names(&with), names(&without));
    assert_eq!(with.joints.len(), 6);
    assert!(with.planned.bound_rms_m.is_some());
    assert_eq!(with.planned.bound_rms_m, without.planned.bound_rms_m);
    let recommended = with.recommendation.as_ref().unwrap();
    assert!(recommended.ranges.iter().all(|r| r.0 != "finger"));
    assert_eq!(recommended.plan.held, finger_set.points[0].plan.held);
    assert_eq!(recommended.held, vec![("finger".to_string(), "mm", 0.0)]);
    // The plan to paste holds the finger and sweeps the others.
    let toml = rig::report::design::plan_toml(recommended).unwrap();
    let table: toml::Table = toml.parse().unwrap();
    let joints = table["plan"]["joints"].as_table().unwrap();
    assert_eq!(joints.len(), 7);
    assert_eq!(joints["finger"].to_string(), "{ hold_mm = 0.0 }");
    assert!(joints["wrist_3"].get("range_deg").is_some());
}

#[test]
fn a_held_joint_on_a_held_joint_is_held_at_its_hold_and_kept_nominal() {
    let tip = r#"  <joint name="finger_tip" type="revolute">
    <parent link="finger_link"/>
    <child link="finger_tip_link"/>
    <origin xyz="0.01 0 0.02" rpy="0.3 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/>
  </joint>
  <link name="finger_tip_link"/>
</robot>"#;
    let dir = tempfile::tempdir().unwrap();
    let urdf = edited(&arm_text(true), &[("</robot>", tip)]);
    std::fs::write(dir.path().join("tip.urdf"), urdf).unwrap();
    let extra = "[plan.joints.finger]\nhold_mm = 30\n\n[plan.joints.finger_tip]\nhold_deg = 40\n";
    let text = scenario_text("tip.urdf", r#"["point", "refined"]"#, "kinematic", extra);
    let path = dir.path().join("tip.toml");
    std::fs::write(&path, text).unwrap();
    let set = load(&path);
    let s = &set.points[0];
    let (f, t) = (
        s.robot.movable_index_by_name("finger").unwrap(),
        s.robot.movable_index_by_name("finger_tip").unwrap(),
    );
    assert_eq!(s.plan.held, vec![f, t]);
    let (result, summary) = run_and_summarise(&set, 2);
    let printed = rig::report::tables(&summary);
    assert!(printed.contains("    finger         held at 30 mm: moves no target\n"));
    assert!(printed.contains("    finger_tip     held at 40 deg: moves no target\n"));
    for m in &summary.points[0].methods {
        assert_eq!(m.trials_ok, 3, "{}: {:?}", m.method, m.failures);
    }
    for trial in &result.trials {
        assert!(trial.data.samples.iter().all(|x| x.q[f] == 0.03));
        assert!((trial.data.samples.iter()).all(|x| x.q[t] == 40f64.to_radians()));
        for m in &trial.methods {
            let calibrated = m.result.as_ref().unwrap().model.to_robot(&s.robot).unwrap();
            for name in ["finger", "finger_tip"] {
                let k = s.robot.joint_index(name).unwrap();
                let d = calibrated.joint(k).parent_from_joint.inverse()
                    * s.robot.joint(k).parent_from_joint;
                // CpcModel::to_robot turns each link onto its axis by nalgebra's
                // `rotation_between`, whose acos is good to about 1.5e-8 rad near parallel.
                assert!(d.translation.vector.norm() < 1e-9, "{name}: {d}");
                assert!(d.rotation.imag().norm() < 1e-7, "{name}: {:?}", d.rotation);
            }
        }
    }
}

/// A fan on the head's base, declared first (so it is movable joint 0, before the table), on a
/// branch that carries no plate.
const FAN: &str = r#"  <joint name="fan" type="revolute">
    <parent link="base_link"/>
    <child link="fan_link"/>
    <origin xyz="-0.1 0 0.05" rpy="0 0.4 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="2" velocity="1"/>
  </joint>
  <link name="fan_link"/>
  <joint name="table_x" type="prismatic">"#;

#[test]
fn a_held_first_joint_on_the_heads_base_changes_no_method_of_the_head() {
    let dir = tempfile::tempdir().unwrap();
    let head = std::fs::read_to_string(crate_path("urdf/iis_head.urdf")).unwrap();
    let with_fan = edited(
        &head,
        &[(r#"  <joint name="table_x" type="prismatic">"#, FAN)],
    );
    let mut sets = Vec::new();
    for (stem, urdf) in [("fan", with_fan), ("head", head)] {
        std::fs::write(dir.path().join(format!("{stem}.urdf")), urdf).unwrap();
        // No spread of the truth: the fan's draws, which come first, then move nothing.
        let text = format!(
            r#"robot = "{stem}.urdf"
seed = 2
trials = 2
methods = ["point", "pose-joint", "pose-all", "refined", "compensated"]

[truth]
origin_mm = 0.0
origin_deg = 0.0
axis_deg = 0.0
encoder_deg = 0.0

[nongeometric]
preset = "kinematic"

[camera]
model = "gaussian"
noise_px = 0.1

[[targets]]
link = "plate_left"

[[targets]]
link = "plate_right"

[plan]
samples_per_joint = 12
test_configurations = 10

[plan.joints.pan]
range_deg = 45

[plan.joints.fan]
hold_deg = 30
"#
        );
        // The head without the fan has no table for it.
        let text = if stem == "head" {
            text.replace("\n[plan.joints.fan]\nhold_deg = 30\n", "")
        } else {
            text
        };
        let path = dir.path().join(format!("{stem}.toml"));
        std::fs::write(&path, text).unwrap();
        sets.push(load(&path));
    }
    let s = &sets[0].points[0];
    assert_eq!(s.robot.movable_index_by_name("fan"), Some(0));
    assert_eq!(s.plan.held, vec![0]);
    let (fan, summary) = run_and_summarise(&sets[0], 2);
    let (head, _) = run_and_summarise(&sets[1], 2);
    assert!(
        rig::report::tables(&summary)
            .contains("    fan            held at 30 deg: moves no target\n")
    );
    for m in &summary.points[0].methods {
        assert_eq!(m.trials_ok, 2, "{}: {:?}", m.method, m.failures);
    }
    let calibrated_fan = |model: &CpcModel| {
        let robot = model.to_robot(&s.robot).unwrap();
        robot.joint(robot.joint_index("fan").unwrap()).clone()
    };
    let nominal_fan = s.robot.joint(s.robot.joint_index("fan").unwrap());
    for (tf, th) in fan.trials.iter().zip(&head.trials) {
        assert!(tf.data.samples.iter().all(|x| x.q[0] == 30f64.to_radians()));
        assert_eq!(tf.bound_rms_m, th.bound_rms_m);
        for (mf, mh) in tf.methods.iter().zip(&th.methods) {
            let what = format!("trial {} {}", tf.trial, mf.method.name());
            let (a, b) = (mf.result.as_ref().unwrap(), mh.result.as_ref().unwrap());
            assert_eq!(
                &a.model.joints[1..],
                &shifted(&b.model).joints[..],
                "{what}"
            );
            assert_eq!(a.model.ends, shifted(&b.model).ends, "{what}");
            assert_eq!(a.truth, b.truth, "{what}");
            assert_eq!(a.test, b.test, "{what}");
            // The fan, on the measurement frame's root, where the nominal has it.
            let got = calibrated_fan(&a.model);
            let d = got.parent_from_joint.inverse() * nominal_fan.parent_from_joint;
            assert!(d.translation.vector.norm() < 1e-9, "{what}: {d}");
            assert!(d.rotation.imag().norm() < 1e-7, "{what}: {d}");
        }
    }
}

/// The head's model with every joint index one later (the fan's robot has it first).
fn shifted(model: &CpcModel) -> CpcModel {
    let mut m = model.clone();
    for j in &mut m.joints {
        j.parent = j.parent.map(|p| p + 1);
    }
    for e in &mut m.ends {
        e.joint = e.joint.map(|k| k + 1);
    }
    m
}

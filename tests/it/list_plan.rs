//! List plans (`plan.kind = "list"`, `plan.file`): a file's configurations run exactly, in its
//! order; a joint plan's own configurations reproduce its results bit for bit; and the file's
//! faults refused naming the file, the line and the joint.

use std::path::Path;

use rig::experiment::plan::commands;
use rig::experiment::scenario::ScenarioSet;
use rig::measure::measurement::Group;

use crate::common;

/// The shipped scenario `name` with `edits`, its text.
fn shipped_text(name: &str, edits: &[(&str, &str)]) -> String {
    let path = format!("scenarios/{name}.toml");
    let text = std::fs::read_to_string(common::crate_path(&path)).unwrap();
    common::edited(&text, edits)
}

/// A configuration file of `set`'s plan, SI values (exact in decimal), `with_tests` or without
/// the test rows; `group` and `sample` columns.
fn configuration_file(set: &ScenarioSet, with_tests: bool) -> String {
    let s = &set.points[0];
    let robot = &s.robot;
    let mut text = String::from("group,sample");
    for m in 0..robot.dof() {
        let unit = match robot.movable_motion(m) {
            rig::model::robot::Motion::Rotary => "rad",
            rig::model::robot::Motion::Linear => "m",
        };
        text += &format!(",{}_{unit}", robot.movable(m).name);
    }
    text.push('\n');
    for c in commands(robot, &s.plan, s.seed) {
        if c.group == Group::Test && !with_tests {
            continue;
        }
        text += &format!("{},{}", c.group.name(robot), c.id);
        for v in &c.q {
            text += &format!(",{v}");
        }
        text.push('\n');
    }
    text
}

#[test]
fn a_list_of_a_joint_plans_configurations_reproduces_it_exactly() {
    // The main job's physics (backlash, compliance), 3 trials.
    let text = shipped_text("noisy", &[("trials = 50", "trials = 3")]);
    let set = common::scenario(&text, "scenarios/noisy.toml");
    let (_, joint) = common::run_and_summarise(&set, 2);
    let dir = tempfile::tempdir().unwrap();
    for with_tests in [true, false] {
        let file = dir.path().join(format!("list_{with_tests}.csv"));
        std::fs::write(&file, configuration_file(&set, with_tests)).unwrap();
        let listed = common::scenario(&list_text(&text, &file), "scenarios/noisy.toml");
        let (a, b) = (&listed.points[0], &set.points[0]);
        let same = commands(&a.robot, &a.plan, a.seed) == commands(&b.robot, &b.plan, b.seed);
        assert!(same, "the commands differ (tests listed: {with_tests})");
        let (_, list) = common::run_and_summarise(&listed, 2);
        assert_eq!(
            list.points[0], joint.points[0],
            "with tests listed: {with_tests}"
        );
    }
}

/// `text` (a shipped scenario's) with its plan's keys but the counts replaced by a list of
/// `file`.
fn list_text(text: &str, file: &Path) -> String {
    let text = text
        .replace("samples_per_joint = 20\n", "")
        .replace("test_configurations = 19\n", "");
    let plan = format!("[plan]\nkind = \"list\"\nfile = \"{}\"\n", file.display());
    text.replacen("[plan]\n", &plan, 1)
}

/// The error of the main job's scenario as a list plan of a file holding `csv`, with `edits`.
fn refused(csv: &str, edits: &[(&str, &str)]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("list.csv");
    std::fs::write(&file, csv).unwrap();
    let text = common::edited(&list_text(&shipped_text("noisy", &[]), &file), edits);
    match rig::experiment::scenario::parse(&text, &common::crate_path("scenarios/noisy.toml")) {
        Ok(_) => panic!("a list plan of {csv:?} was accepted"),
        Err(e) => e
            .to_string()
            .replace(&file.display().to_string(), "list.csv"),
    }
}

/// A file's text, the scenario's edits, and what the error must say.
type Case<'a> = (String, &'a [(&'a str, &'a str)], Vec<&'a str>);

const HEADER: &str = "group,table_x_mm,table_y_mm,pan_deg,tilt_deg,verge_left_deg,verge_right_deg";

#[test]
fn a_list_plans_faults_are_refused_naming_the_file_the_line_and_the_joint() {
    let refined = &[(
        "methods = [\"point\", \"refined\", \"compensated\"]",
        "methods = [\"refined\"]",
    )];
    let tests_too = [
        ("[plan]\n", "[plan]\ntest_configurations = 5\n"),
        refined[0],
    ];
    let cases: Vec<Case> = vec![
        (
            format!("{HEADER}\npose,0,0,0,0,0,0\n# a comment\n\npose,0,0,95,0,0,0\n"),
            refined,
            vec![
                "plan.file",
                "list.csv line 5",
                "joint 'pan' at 95°",
                "outside its limits",
            ],
        ),
        (
            format!("{HEADER},speed\npose,0,0,0,0,0,0,1\n"),
            refined,
            vec![
                "plan.file",
                "column 'speed' is not one of a configuration file",
            ],
        ),
        (
            "group,table_x_mm\npose,0\n".to_string(),
            refined,
            vec![
                "plan.file",
                "not table_y, pan, tilt, verge_left, verge_right",
            ],
        ),
        (
            format!("{HEADER},sample\npose,0,0,0,0,0,0,3\npose,0,0,1,0,0,0,3\n"),
            refined,
            vec![
                "list.csv line 3",
                "group 'pose' sample 3 is listed twice (line 2 too)",
            ],
        ),
        (
            format!("{HEADER}\nelbow,0,0,0,0,0,0\n"),
            refined,
            vec![
                "list.csv line 2",
                "group 'elbow' is neither 'test', 'pose' nor a movable joint",
            ],
        ),
        (
            format!("{HEADER}\npose,0,0,0,0,0,0\n"),
            &[],
            vec![
                "methods",
                "method 'point' needs every joint's own calibration group",
                "none for joint 'table_x'",
            ],
        ),
        (
            format!("{HEADER}\ntest,0,0,0,0,0,0\n"),
            refined,
            vec!["lists only test configurations"],
        ),
        (
            format!("{HEADER}\npose,0,0,0,0,0,0\ntest,0,0,1,0,0,0\n"),
            &tests_too,
            vec![
                "plan.test_configurations",
                "lists its own 1 test configurations",
            ],
        ),
        (
            format!("{HEADER}\npose,0,0,x,0,0,0\n"),
            refined,
            vec!["list.csv line 2", "pan"],
        ),
        (
            format!("kind,{HEADER}\nhop,pose,0,0,0,0,0,0\n"),
            refined,
            vec!["line 2", "kind 'hop' is neither 'sample' nor 'waypoint'"],
        ),
        (
            format!("{HEADER}\n"),
            refined,
            vec!["no configuration rows"],
        ),
    ];
    for (csv, edits, wanted) in &cases {
        let e = refused(csv, edits);
        for w in wanted {
            assert!(e.contains(w), "{csv:?}: {e}\n(wanted {w:?})");
        }
    }
    // A missing file and a list without a file, and a file for another kind.
    let text = list_text(
        &shipped_text("noisy", &[]),
        Path::new("/nonexistent/list.csv"),
    );
    let e = rig::experiment::scenario::parse(&text, &common::crate_path("scenarios/noisy.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("plan.file") && e.contains("/nonexistent/list.csv"),
        "{e}"
    );
    for (from, to, wanted) in [
        (
            "file = \"",
            "# file = \"",
            "a list plan names its configuration file",
        ),
        (
            "kind = \"list\"",
            "kind = \"joints\"",
            "is for plan.kind = \"list\"",
        ),
    ] {
        let e = refused(&format!("{HEADER}\npose,0,0,0,0,0,0\n"), &[(from, to)]);
        assert!(e.contains(wanted), "{e}");
    }
}

#[test]
fn a_list_plan_runs_its_rows_in_order_with_the_approach_its_plan_gives() {
    // The program rig design writes: waypoint rows are skipped, the plan's approach makes its own.
    let csv = format!(
        "kind,{HEADER}\nwaypoint,pose,0,0,-1,0,0,0\nsample,pose,0,0,0,0,0,0\nsample,pose,10,-5,20,10,5,-5\nsample,test,-10,5,-20,-10,-5,5\n"
    );
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("program.csv");
    std::fs::write(&file, csv).unwrap();
    let text = list_text(
        &shipped_text(
            "noisy",
            &[(
                "methods = [\"point\", \"refined\", \"compensated\"]",
                "methods = [\"refined\"]",
            )],
        ),
        &file,
    );
    let text = text.replacen(
        "[plan]\n",
        "[plan]\napproach = \"unidirectional\"\npre_travel_deg = 2\npre_travel_mm = 1\n",
        1,
    );
    let set = common::scenario(&text, "scenarios/noisy.toml");
    let s = &set.points[0];
    let cmds = commands(&s.robot, &s.plan, s.seed);
    assert_eq!(cmds.len(), 3);
    let groups: Vec<(Group, u64)> = cmds.iter().map(|c| (c.group, c.id)).collect();
    assert_eq!(
        groups,
        [(Group::Pose, 0), (Group::Pose, 1), (Group::Test, 0)]
    );
    assert_eq!(s.plan.test_configurations, 1);
    let c = &cmds[1];
    assert!((c.q[0] - 0.010).abs() < 1e-15 && (c.q[2] - 20f64.to_radians()).abs() < 1e-15);
    // One waypoint, every joint its pre-travel below.
    assert_eq!(c.waypoints.len(), 1);
    assert!((c.waypoints[0][0] - 0.009).abs() < 1e-15);
    assert!((c.waypoints[0][2] - 18f64.to_radians()).abs() < 1e-15);
}

#[test]
fn a_list_plan_lists_a_held_joint_at_its_hold() {
    // The arm measured on its forearm: the wrist joints move no target and are held at home.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("list.csv");
    let names = "shoulder_pan,shoulder_lift,elbow,wrist_1,wrist_2,wrist_3";
    let text = |file: &Path| {
        format!(
            "robot = \"{}\"\nmethods = [\"refined\"]\n[camera]\nmodel = \"points\"\n[[targets]]\nlink = \"forearm_link\"\nkind = \"reflector\"\nxyz_mm = [0.0, 0.0, 100.0]\n[plan]\nkind = \"list\"\nfile = \"{}\"\n",
            common::crate_path("urdf/arm6.urdf").display(),
            file.display()
        )
    };
    let scenario = common::crate_path("scenarios/s.toml");
    std::fs::write(
        &file,
        format!("{names}\n0.1,-1,1,0,0,0\n0.2,-1.2,1.1,0,0,0.5\n"),
    )
    .unwrap();
    let e = rig::experiment::scenario::parse(&text(&file), &scenario)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 3: joint 'wrist_3' moves no target, so it is held at 0°, and the line has it at 28.6479°"),
        "{e}"
    );
    // At its hold, accepted.
    std::fs::write(
        &file,
        format!("{names}\n0.1,-1,1,0,0,0\n0.2,-1.2,1.1,0,0,0\n"),
    )
    .unwrap();
    let set = rig::experiment::scenario::parse(&text(&file), &scenario).unwrap();
    assert_eq!(set.points[0].plan.held, [3, 4, 5]);
}

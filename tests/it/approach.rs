//! Unidirectional plans (issue 12, part 1): the approach keys, the waypoints of the commands and
//! what approaching every target from below does to the point method's error.

use crate::common;

use rig::experiment::plan::Approach;
use rig::experiment::runner::commands;
use rig::experiment::scenario::{ScenarioSet, parse};
use rig::model::robot::ApproachSide;

fn scenario(text: &str) -> ScenarioSet {
    common::scenario(text, "scenarios/test.toml")
}

/// `noisy.toml`'s set-up (the realistic head, 0.1 px, M = 20) with few trials.
const NOISY: &str = r#"
robot = "../urdf/iis_head.urdf"
seed = 1
trials = 8
methods = ["point"]
[truth]
origin_mm = 1.0
origin_deg = 0.5
axis_deg = 0.5
encoder_deg = 1.0
[nongeometric]
preset = "realistic"
[camera]
noise_px = 0.1
[plan]
samples_per_joint = 20
test_configurations = 19
"#;

#[test]
fn unidirectional_commands_are_preceded_by_a_waypoint_below_each_target() {
    let text = "robot = \"../urdf/iis_head.urdf\"\n[plan]\nsamples_per_joint = 4\n\
                test_configurations = 3\napproach = \"unidirectional\"\npre_travel_deg = 0.5\n\
                pre_travel_mm = 0.2\n[plan.joints.tilt]\napproach = \"direct\"\n\
                [plan.joints.pan]\npre_travel_deg = 1.0\n";
    let set = scenario(text);
    let s = &set.points[0];
    let names = s.robot.movable_names();
    let expected_pre_travel: Vec<f64> = names
        .iter()
        .map(|n| match &**n {
            "table_x" | "table_y" => 0.2e-3,
            "pan" => 1f64.to_radians(),
            "tilt" => 0.0,
            _ => 0.5f64.to_radians(),
        })
        .collect();
    for (a, &p) in s.plan.approach.iter().zip(&expected_pre_travel) {
        assert_eq!(a.pre_travel(), p);
        assert_eq!(*a == Approach::Direct, p == 0.0);
    }
    let cmds = commands(s);
    assert_eq!(cmds.len(), 4 * names.len() + 3);
    for c in &cmds {
        assert_eq!(c.waypoints.len(), 1);
        for (m, (w, q)) in c.waypoints[0].iter().zip(&c.q).enumerate() {
            // Exactly the target less the pre-travel (the same subtraction, so bit for bit).
            assert_eq!(*w, q - expected_pre_travel[m], "joint {}", names[m]);
        }
    }
    // The same commands as a direct plan, less the waypoints: the random draws are unchanged.
    let direct = scenario(
        "robot = \"../urdf/iis_head.urdf\"\n[plan]\nsamples_per_joint = 4\n\
                           test_configurations = 3\n",
    );
    let direct_cmds = commands(&direct.points[0]);
    assert!(direct_cmds.iter().all(|c| c.waypoints.is_empty()));
    let qs =
        |c: &[rig::experiment::plan::Command]| c.iter().map(|c| c.q.clone()).collect::<Vec<_>>();
    assert_eq!(qs(&cmds), qs(&direct_cmds));
}

#[test]
fn the_default_pre_travel_is_three_backlashes_at_least_a_tenth() {
    let set = scenario(&format!("{NOISY}approach = \"unidirectional\"\n"));
    let s = &set.points[0];
    for (m, a) in s.plan.approach.iter().enumerate() {
        let joint = s.robot.movable(m);
        // The realistic head: 0.05° on every rotary joint (3 × = 0.15°), 10 µm on the table
        // (3 × = 0.03 mm, raised to 0.1 mm).
        let expected = if joint.kind.is_rotary() {
            0.15f64.to_radians()
        } else {
            1e-4
        };
        assert!((a.pre_travel() - expected).abs() < 1e-15, "{}", joint.name);
    }
}

#[test]
fn bad_approach_keys_are_named() {
    let bad = |extra: &str| {
        parse(
            &format!("robot = \"../urdf/iis_head.urdf\"\n{extra}"),
            &common::crate_path("scenarios/bad.toml"),
        )
        .unwrap_err()
        .to_string()
    };
    let e = bad("[plan]\napproach = \"sideways\"\n");
    assert!(
        e.contains("plan.approach: unknown approach 'sideways'"),
        "{e}"
    );
    let e = bad("[plan.joints.pan]\napproach = \"up\"\n");
    assert!(
        e.contains("plan.joints.pan.approach: unknown approach 'up'"),
        "{e}"
    );
    let e = bad("[plan]\napproach = \"unidirectional\"\npre_travel_deg = -1\n");
    assert!(
        e.contains("plan.pre_travel_deg: must be a positive number"),
        "{e}"
    );
    let e = bad("[plan.joints.table_x]\napproach = \"unidirectional\"\npre_travel_deg = 1\n");
    assert!(
        e.contains("plan.joints.table_x: unexpected pre_travel_deg"),
        "{e}"
    );
    // Pan swept over ±45° of its ±90° limits: a 50° pre-travel leaves the lower limit.
    let e = bad(
        "[plan.joints.pan]\nrange_deg = 45\napproach = \"unidirectional\"\n\
                 pre_travel_deg = 50\n",
    );
    assert!(
        e.contains("plan.joints.pan.approach: joint 'pan' is approached from below")
            && e.contains("-45° − pre-travel 50° = -95° leaves its lower limit -90°"),
        "{e}"
    );
}

#[test]
fn unidirectional_approach_lowers_the_measured_held_out_error() {
    // (mean against the measured test points, mean against the geometric truth), point method.
    let means_mm = |text: &str| {
        let (_, s) = common::run_and_summarise(&scenario(text), 2);
        let m = &s.points[0].methods[0];
        assert_eq!(m.trials_ok, 8);
        (
            m.test_position_mm.unwrap().mean,
            m.truth_position_mm.unwrap().mean,
        )
    };
    let direct = means_mm(NOISY);
    let unidirectional = means_mm(&format!("{NOISY}approach = \"unidirectional\"\n"));
    println!(
        "point method, 8 trials, (measured, truth) mm: direct {direct:.4?}, unidirectional {unidirectional:.4?}"
    );
    // Measured (seed 1, 8 trials): direct 0.2330 mm against the measured test points, 0.1883
    // against the truth; unidirectional 0.1703 and 0.2095. The test points are reached the same
    // way, so the plan's backlash now shows as a constant offset the fit absorbs: the measured
    // error falls. Against the geometric truth (a robot without play) it does not: every
    // unloaded joint rests a half-play below its drive, an offset the truth lacks (see
    // STATUS-i12-approach.md).
    assert!(
        unidirectional.0 < 0.8 * direct.0,
        "{unidirectional:?} vs {direct:?}"
    );
}

#[test]
fn the_design_plan_csv_lists_each_waypoint_before_its_sample() {
    let set = scenario(
        "robot = \"../urdf/iis_head.urdf\"\n[plan]\nsamples_per_joint = 3\n\
         test_configurations = 2\n[plan.joints.pan]\napproach = \"unidirectional\"\n\
         pre_travel_deg = 2\n",
    );
    let s = &set.points[0];
    let r = rig::experiment::design::Recommendation {
        target_m: 1e-4,
        reached: true,
        samples_per_joint: 3,
        ranges: Vec::new(),
        held: Vec::new(),
        prediction: rig::experiment::design::Prediction {
            bound_rms_m: None,
            compensated_rms_m: None,
            all_visible: true,
        },
        nongeometric: Vec::new(),
        plan: s.plan.clone(),
    };
    let csv = String::from_utf8(rig::report::design::plan_csv(s, &r).unwrap()).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows[0],
        [
            "group",
            "sample",
            "table_x",
            "table_y",
            "pan",
            "tilt",
            "verge_left",
            "verge_right",
            "kind"
        ]
    );
    let cmds = commands(s);
    // A waypoint row then a sample row per command.
    assert_eq!(rows.len(), 1 + 2 * cmds.len());
    for (c, pair) in cmds.iter().zip(rows[1..].chunks(2)) {
        assert_eq!((pair[0][8], pair[1][8]), ("waypoint", "sample"));
        assert_eq!(pair[0][1], c.id.to_string());
        let pan = |row: &[&str]| row[4].parse::<f64>().unwrap();
        assert_eq!(pan(&pair[1]), c.q[2]);
        assert!((pan(&pair[0]) - (c.q[2] - 2f64.to_radians())).abs() < 1e-15);
        // Every other joint goes straight to its target.
        assert_eq!(pair[0][3], pair[1][3]);
        assert_eq!(pair[0][5], pair[1][5]);
    }
    // The recommended [plan] keeps pan's approach and pre-travel, and reads back.
    let r = rig::experiment::design::Recommendation {
        ranges: (0..s.robot.dof())
            .map(|m| {
                let j = s.robot.movable(m);
                let (k, unit) = if j.kind.is_rotary() {
                    (180.0 / std::f64::consts::PI, "deg")
                } else {
                    (1e3, "mm")
                };
                (
                    j.name.clone(),
                    unit,
                    s.plan.ranges[m].lower * k,
                    s.plan.ranges[m].upper * k,
                )
            })
            .collect(),
        ..r
    };
    let toml = rig::report::design::plan_toml(&r).unwrap();
    assert!(toml.contains("[plan.joints.pan]\n"), "{toml}");
    assert!(
        toml.contains("approach = \"unidirectional\"\npre_travel_deg = 2"),
        "{toml}"
    );
    let again = scenario(&format!("robot = \"../urdf/iis_head.urdf\"\n{toml}"));
    assert_eq!(again.points[0].plan.approach[2], s.plan.approach[2]);
}

#[test]
fn the_physics_approach_directions_reach_the_measurement_file_and_read_back() {
    use rig::measure::measurement::MeasurementSet;
    let set = scenario(
        "robot = \"../urdf/iis_head.urdf\"\ntrials = 1\n[nongeometric]\npreset = \"realistic\"\n\
         [plan]\nsamples_per_joint = 3\ntest_configurations = 2\n[plan.joints.pan]\n\
         range_deg = 45\napproach = \"unidirectional\"\n",
    );
    let s = &set.points[0];
    let result = common::run(&set, 2);
    let data = &result.trials[0].data;
    let pan = 2;
    assert_eq!(s.robot.movable_names()[pan], "pan");
    for sample in &data.samples {
        let a = sample.approach.as_ref().unwrap();
        // Pan's final move is always up; every joint has moved by the first test configuration.
        assert_eq!(
            a[pan],
            ApproachSide::FromBelow,
            "{:?} {}",
            sample.group,
            sample.id
        );
        if sample.group == rig::measure::measurement::Group::Test {
            assert!(a.iter().all(|side| side.is_known()), "{a:?}");
        }
    }
    let mut csv = Vec::new();
    data.write_csv(&mut csv, &s.robot).unwrap();
    let text = String::from_utf8(csv).unwrap();
    assert!(text.lines().next().unwrap().ends_with(
        "approach_table_x,approach_table_y,approach_pan,approach_tilt,approach_verge_left,approach_verge_right"
    ));
    let back = MeasurementSet::from_reader(text.as_bytes(), "m.csv", &s.robot).unwrap();
    let approaches = |d: &MeasurementSet| {
        d.samples
            .iter()
            .map(|s| s.approach.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(approaches(&back), approaches(data));
    // Bad values and a partial set of columns are named.
    let header_end = text.find('\n').unwrap();
    let bad = format!("{}{}", &text[..header_end + 1], {
        let row = text[header_end + 1..].lines().next().unwrap();
        let (head, _) = row.rsplit_once(',').unwrap();
        format!("{head},2\n")
    });
    let e = MeasurementSet::from_reader(bad.as_bytes(), "m.csv", &s.robot)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "m.csv line 2: column 'approach_verge_right' must be -1, 0 or 1 (got '2')"
    );
    let partial = text.replace(",approach_verge_right", "");
    let e = MeasurementSet::from_reader(partial.as_bytes(), "m.csv", &s.robot)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("m.csv: header: approach needs a column for every movable joint"),
        "{e}"
    );
    // A direct plan without physics records no approach and writes no columns.
    let kinematic = scenario(
        "robot = \"../urdf/iis_head.urdf\"\ntrials = 1\n[nongeometric]\npreset = \"kinematic\"\n\
         [plan]\nsamples_per_joint = 3\ntest_configurations = 2\n",
    );
    let result = common::run(&kinematic, 2);
    let mut csv = Vec::new();
    result.trials[0]
        .data
        .write_csv(&mut csv, &kinematic.points[0].robot)
        .unwrap();
    assert!(!String::from_utf8(csv).unwrap().contains("approach_"));
}

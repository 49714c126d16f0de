//! Bad measurement files and data that cannot identify a robot: each gets an error naming the
//! file, line, column, group or joint at fault.

use crate::common::{self, column, edit_rows as edit, with_field};

use rig::experiment::synth::{SynthSpec, synthesize};
use rig::identify::{IdentifyError, point_method};
use rig::measure::measurement::MeasurementSet;
use rig::model::robot::Robot;

/// A valid head data set as CSV text (header, then one row per line).
fn head_csv() -> (Robot, Vec<String>) {
    common::head_csv_lines(&SynthSpec::default())
}

fn read(robot: &Robot, lines: &[String]) -> Result<MeasurementSet, String> {
    common::read_lines(robot, lines).map_err(|e| e.to_string())
}

fn identify(robot: &Robot, lines: &[String]) -> Result<(), IdentifyError> {
    let data = read(robot, lines).expect("file reads");
    point_method(robot, &data).map(|_| ())
}

#[test]
fn the_unedited_file_identifies() {
    let (robot, lines) = head_csv();
    identify(&robot, &lines).unwrap();
}

#[test]
fn unknown_joint_column_is_named() {
    let (robot, mut lines) = head_csv();
    lines[0] = lines[0].replace(",pan,", ",pann,");
    let e = read(&robot, &lines).unwrap_err();
    assert!(
        e.starts_with("data.csv: header: unknown column 'pann'"),
        "{e}"
    );
    assert!(
        e.contains("table_x, table_y, pan, tilt"),
        "lists the joints: {e}"
    );
}

#[test]
fn missing_column_is_named() {
    let (robot, mut lines) = head_csv();
    let z = column(&lines, "z");
    for line in &mut lines {
        let mut f: Vec<&str> = line.split(',').collect();
        f.remove(z);
        *line = f.join(",");
    }
    let e = read(&robot, &lines).unwrap_err();
    assert_eq!(e, "data.csv: header: missing column 'z'");
}

#[test]
fn unknown_end_link_and_group_are_named_with_their_line() {
    let (robot, mut lines) = head_csv();
    let mut bad = lines.clone();
    bad[3] = bad[3].replacen("plate_left", "plate_middle", 1);
    let e = read(&robot, &bad).unwrap_err();
    assert!(
        e.starts_with("data.csv line 4: end 'plate_middle' is not a link"),
        "{e}"
    );
    let group = column(&lines, "group");
    edit(&mut lines, group, "panx", |f| f[0] == "tilt");
    let e = read(&robot, &lines).unwrap_err();
    assert!(
        e.contains("group 'panx' is neither 'test', 'pose' nor a movable joint"),
        "{e}"
    );
}

#[test]
fn nan_and_non_numeric_values_are_named() {
    let (robot, lines) = head_csv();
    let x = column(&lines, "x");
    let tilt = column(&lines, "tilt");
    for (col, value, what) in [
        (x, "NaN", "column 'x' is not finite ('NaN')"),
        (x, "inf", "column 'x' is not finite ('inf')"),
        (tilt, "abc", "column 'tilt' is not a number ('abc')"),
        (tilt, "", "column 'tilt' is not a number ('')"),
    ] {
        let mut bad = lines.clone();
        bad[7] = with_field(&bad[7], col, value);
        let e = read(&robot, &bad).unwrap_err();
        assert_eq!(e, format!("data.csv line 8: {what}"));
    }
    let mut bad = lines.clone();
    bad[3] = bad[3].replacen(",1,", ",1.5,", 1);
    let e = read(&robot, &bad).unwrap_err();
    assert!(
        e.contains("line 4: column 'sample' is not a whole number ('1.5')"),
        "{e}"
    );
}

#[test]
fn rows_of_one_sample_must_agree() {
    let (robot, lines) = head_csv();
    // Rows 2 and 3 are the two plates of sample 0 of group table_x.
    let mut bad = lines.clone();
    let pan = column(&bad, "pan");
    bad[2] = with_field(&bad[2], pan, "0.5");
    let e = read(&robot, &bad).unwrap_err();
    assert!(
        e.starts_with(
            "data.csv line 3: sample 0 of group 'table_x' has pan = 0.5 here but 0 on line 2"
        ),
        "{e}"
    );
    let mut dup = lines.clone();
    dup[2] = dup[2].replacen("plate_right", "plate_left", 1);
    let e = read(&robot, &dup).unwrap_err();
    assert!(
        e.contains("end 'plate_left' is measured twice in sample 0"),
        "{e}"
    );
}

#[test]
fn fewer_than_three_samples_in_a_group() {
    let (robot, lines) = head_csv();
    let kept: Vec<String> = lines
        .iter()
        .enumerate()
        .filter(|(i, l)| {
            *i == 0
                || !l.starts_with("tilt,")
                || l.starts_with("tilt,0,")
                || l.starts_with("tilt,1,")
        })
        .map(|(_, l)| l.clone())
        .collect();
    let e = identify(&robot, &kept).unwrap_err();
    assert!(
        matches!(e, IdentifyError::TooFewSamples { usable: 2, .. }),
        "{e}"
    );
    assert!(
        e.to_string()
            .starts_with("group 'tilt': 2 usable samples, at least 3"),
        "{e}"
    );
    let none: Vec<String> = lines
        .iter()
        .filter(|l| !l.starts_with("tilt,"))
        .cloned()
        .collect();
    let e = identify(&robot, &none).unwrap_err();
    assert_eq!(
        e.to_string(),
        "no samples in group 'tilt': every movable joint needs its own calibration group"
    );
}

#[test]
fn a_group_whose_joint_never_moves() {
    let (robot, mut lines) = head_csv();
    let pan = column(&lines, "pan");
    edit(&mut lines, pan, "0.25", |f| f[0] == "pan");
    let e = identify(&robot, &lines).unwrap_err();
    assert_eq!(
        e.to_string(),
        "group 'pan': the joint never moves (it stays at 0.25 in every sample)"
    );
}

#[test]
fn a_group_in_which_a_later_joint_moves() {
    let (robot, mut lines) = head_csv();
    let verge = column(&lines, "verge_left");
    edit(&mut lines, verge, "0.1", |f| f[0] == "pan" && f[1] == "7");
    let e = identify(&robot, &lines).unwrap_err();
    assert!(
        matches!(&e, IdentifyError::LaterJointMoves { group, joint, .. } if group == "pan" && joint == "verge_left"),
        "{e}"
    );
    assert!(e.to_string().contains("sample 7: 0.1"), "{e}");
    // A joint *before* the calibrated one may move: that is not an error.
    let (robot, mut lines) = head_csv();
    let table_x = column(&lines, "table_x");
    edit(&mut lines, table_x, "0.05", |f| {
        f[0] == "pan" && f[1] == "7"
    });
    let data = read(&robot, &lines).unwrap();
    // (The identification itself then reads the moved joint; the points no longer match the
    // moved configuration, so only the absence of a LaterJointMoves error is checked.)
    assert!(!matches!(
        point_method(&robot, &data),
        Err(IdentifyError::LaterJointMoves { .. })
    ));
}

#[test]
fn a_calibration_point_on_the_joints_own_axis() {
    // Put the left plate on the left vergence axis.
    let robot = common::head_edited(
        "<origin xyz=\"0.06 0 0.02\" rpy=\"0 1.5707963267948966 0\"/>",
        "<origin xyz=\"0 0 0.02\" rpy=\"0 1.5707963267948966 0\"/>",
        "on_axis.urdf",
    );
    let spec = SynthSpec {
        perturbation: rig::truth::perturb::PerturbationSpec::none(),
        noise_m: 0.05e-3,
        ..SynthSpec::default()
    };
    let problem = synthesize(&robot, &spec).unwrap();
    let e = point_method(&robot, &problem.data).unwrap_err();
    assert!(
        matches!(&e, IdentifyError::PointOnAxis { joint, ends, .. } if joint == "verge_left" && ends == "plate_left"),
        "{e}"
    );
}

//! Issue 10, the measurement file and the identifiers: bad numbers, covariances, unusable rows,
//! undetermined fits, outliers, non-finite models, robots with nothing to calibrate, and the
//! size of the refinement. Every refusal must name the file, line, column, group or joint; every
//! fit that succeeds must still be as accurate as before.

// The shared measurement-file helpers, under this file's short names.
use crate::common::{self, column as col, head_csv_lines as head_lines, read_lines as read};

use nalgebra::{Matrix3, Vector2, Vector3};
use rig::experiment::scenario::Method;
use rig::experiment::synth::{SynthSpec, synthesize};
use rig::identify::bound::BoundError;
use rig::identify::{IdentifyError, check_model, point_method};
use rig::measure::measurement::{DataError, Group, MeasurementSet};
use rig::model::cpc::{AxisKind, CpcModel};
use rig::model::robot::{LinkIndex, Robot};

const METHODS: [Method; 4] = [
    Method::Point,
    Method::PoseJoint,
    Method::PoseAll,
    Method::Refined,
];

fn noisy() -> SynthSpec {
    SynthSpec {
        noise_m: 0.1e-3,
        ..SynthSpec::default()
    }
}

/// `lines` with field `c` of line `i` (0 = header) set to `value`.
fn set(lines: &[String], i: usize, c: usize, value: &str) -> Vec<String> {
    let mut out = lines.to_vec();
    out[i] = common::with_field(&lines[i], c, value);
    out
}

fn read_err(robot: &Robot, lines: &[String]) -> String {
    read(robot, lines).unwrap_err().to_string()
}

// ---- 1. Numbers, sane ranges, the row bound -------------------------------------------------

#[test]
fn numbers_that_overflow_underflow_or_leave_the_sane_range_are_refused_by_line_and_column() {
    let (robot, lines) = head_lines(&noisy());
    let (x, z) = (col(&lines, "x"), col(&lines, "z"));
    // Line 5 of the file is lines[4].
    for (c, value, want) in [
        (
            x,
            "1e308",
            "data.csv line 5: column 'x' = 1e308 m is outside ±10000 m",
        ),
        (x, "-10000.5", "data.csv line 5: column 'x' = -10000.5 m"),
        (
            z,
            "1e400",
            "data.csv line 5: column 'z' is not finite ('1e400')",
        ),
        (
            z,
            "1e-400",
            "data.csv line 5: column 'z' is too small to represent ('1e-400' would read as 0)",
        ),
        (
            x,
            "-inf",
            "data.csv line 5: column 'x' is not finite ('-inf')",
        ),
    ] {
        let e = read_err(&robot, &set(&lines, 4, c, value));
        assert!(e.starts_with(want), "{value}: {e}");
    }
    // The largest coordinate is still read, and 1e-300 is a number, not an underflow.
    read(&robot, &set(&lines, 4, x, "10000")).unwrap();
    read(&robot, &set(&lines, 4, x, "1e-300")).unwrap();
}

#[test]
fn joint_values_must_lie_within_the_limits_widened_by_five_percent() {
    let (robot, lines) = head_lines(&noisy());
    let pan = col(&lines, "pan");
    // Pan's limits are ±90° = ±1.5708 rad; 5 % of the range widens them to ±1.72788.
    let e = read_err(&robot, &set(&lines, 7, pan, "1.75"));
    assert!(
        e.starts_with("data.csv line 8: joint 'pan' = 1.75 rad is outside the joint's range (limits [-1.5708, 1.5708] rad, widened by 5 % of the range: [-1.72788, 1.72788] rad)"),
        "{e}"
    );
    let table_x = col(&lines, "table_x");
    let e = read_err(&robot, &set(&lines, 2, table_x, "1e6"));
    assert!(
        e.starts_with("data.csv line 3: joint 'table_x' = 1000000 m is outside the joint's range (limits [-0.15, 0.15] m, widened by 5 % of the range: [-0.165, 0.165] m)"),
        "{e}"
    );
    // Within the margin: read (the rows of one sample must agree, so edit both plates).
    let edited = set(&set(&lines, 1, pan, "1.7"), 2, pan, "1.7");
    read(&robot, &edited).unwrap();
}

#[test]
fn continuous_joints_are_bounded_by_two_turns_each_way() {
    let robot = common::head_edited(
        "<joint name=\"pan\" type=\"revolute\">",
        "<joint name=\"pan\" type=\"continuous\">",
        "continuous.urdf",
    );
    let (_, lines) = head_lines(&noisy());
    let pan = col(&lines, "pan");
    let e = read_err(&robot, &set(&lines, 7, pan, "13"));
    assert!(
        e.starts_with("data.csv line 8: joint 'pan' = 13 rad is outside the joint's range (continuous: a value within ±12.5664 rad"),
        "{e}"
    );
    let edited = set(&set(&lines, 1, pan, "12.5"), 2, pan, "12.5");
    read(&robot, &edited).unwrap();
}

#[test]
fn more_rows_than_the_bound_is_an_error_naming_the_limit() {
    let (robot, lines) = head_lines(&noisy());
    let text = lines.join("\n");
    let e = MeasurementSet::from_reader_with_limit(text.as_bytes(), "data.csv", &robot, 10)
        .unwrap_err();
    assert!(
        matches!(
            e,
            DataError::TooManyRows {
                limit: 10,
                line: 12,
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "data.csv line 12: more than 10 rows: a measurement file may hold at most 10 rows"
    );
    // A limit above the file's size reads it, and no limit exceeds check::MAX_CSV_ROWS.
    let n_rows = lines.len() - 1;
    MeasurementSet::from_reader_with_limit(text.as_bytes(), "data.csv", &robot, n_rows).unwrap();
    // (A million-row file, the size measured for issue 10, fits the bound.)
    const { assert!(rig::check::MAX_CSV_ROWS >= 1_000_000) };
}

#[test]
fn a_missing_file_states_its_cause_once() {
    let robot = common::robot("iis_head");
    let e =
        MeasurementSet::read_csv(std::path::Path::new("/nonexistent/x.csv"), &robot).unwrap_err();
    assert!(std::error::Error::source(&e).is_none(), "no repeated cause");
    let text = e.to_string();
    assert!(
        text.starts_with("/nonexistent/x.csv: cannot read: "),
        "{text}"
    );
    assert_eq!(text.matches("No such file").count(), 1, "{text}");
}

// ---- 2. Covariances -------------------------------------------------------------------------

#[test]
fn covariances_must_be_positive_definite_and_within_sane_sizes() {
    let (robot, lines) = head_lines(&noisy());
    let (xx, xy, yy, zz) = (
        col(&lines, "cov_xx_m2"),
        col(&lines, "cov_xy_m2"),
        col(&lines, "cov_yy_m2"),
        col(&lines, "cov_zz_m2"),
    );
    let all = |v: &str| set(&set(&set(&lines, 6, xx, v), 6, yy, v), 6, zz, v);
    let e = read_err(&robot, &all("1e-300"));
    assert!(
        e.starts_with("data.csv line 7: covariance (cov_*_m2) has eigenvalues 1e-300 .. 1e-300 m², outside [1e-24, 100] m²"),
        "{e}"
    );
    let e = read_err(&robot, &all("1000"));
    assert!(
        e.starts_with("data.csv line 7: covariance (cov_*_m2) has eigenvalues 1000 .. 1000 m²"),
        "{e}"
    );
    let e = read_err(&robot, &set(&lines, 6, xy, "1"));
    assert!(
        e.starts_with("data.csv line 7: covariance (cov_*_m2) is not positive definite"),
        "{e}"
    );
    // A small but valid covariance (σ = 1e-8 m among 1e-4 m) is read and weighted like any
    // other: the refinement uses every row.
    let tiny = all("1e-16");
    let data = read(&robot, &tiny).unwrap();
    let (_, report) = rig::identify::refine::refined_method(&robot, &data).unwrap();
    let rows: usize = data
        .samples
        .iter()
        .filter(|s| s.group != Group::Test)
        .map(|s| s.points.len())
        .sum();
    let parameters =
        rig::identify::likelihood::Layout::of(&point_method(&robot, &data).unwrap().model).len;
    assert_eq!(report.dof, 3 * rows - parameters);
    // σ = 1e-12 m is the smallest the file may state; among rows of 1e-4 m it would swamp the
    // others in rounding, so the refinement names it rather than give a number.
    let data = read(&robot, &all("1e-24")).unwrap();
    let e = rig::identify::refine::refined_method(&robot, &data).unwrap_err();
    assert!(
        matches!(&e, IdentifyError::UnusableRow { line: 7, .. }),
        "{e}"
    );
    assert!(
        e.to_string().contains("(line 7): end 'plate_right': its covariance (1e-24 m² along its narrowest direction) is more than 1e8 times smaller than the median row's (1e-8 m²)"),
        "{e}"
    );
}

#[test]
fn the_refinement_never_leaves_a_row_out() {
    // Before: a row whose covariance could not be factorised (1e-300) was silently dropped.
    // Data made in memory bypass the reader's checks, so the refinement checks every row.
    let nominal = common::robot("iis_head");
    let mut problem = synthesize(&nominal, &noisy()).unwrap();
    let s = problem
        .data
        .samples
        .iter_mut()
        .find(|s| s.group != Group::Test && s.id == 3)
        .unwrap();
    s.points[1].covariance_m2 = Some(Matrix3::identity() * 1e-300);
    let e = rig::identify::refine::refined_method(&nominal, &problem.data).unwrap_err();
    assert!(
        matches!(&e, IdentifyError::UnusableRow { group, sample: 3, end, .. } if group == "table_x" && end == "plate_right"),
        "{e}"
    );
    assert!(
        e.to_string().starts_with("group 'table_x', sample 3: end 'plate_right': covariance (cov_*_m2) has eigenvalues 1e-300"),
        "{e}"
    );
    // Without covariances the bound has nothing to say, and with a bad row it says nothing.
    let tests = problem.test_configurations();
    let bound =
        rig::identify::bound::bound_rms(&problem.truth_model, &nominal, &problem.data, &tests);
    assert!(
        matches!(
            &bound,
            Err(BoundError::Rows(IdentifyError::UnusableRow {
                sample: 3,
                ..
            }))
        ),
        "{bound:?}"
    );
}

// ---- 3. Rows that could not be used ---------------------------------------------------------

#[test]
fn a_test_row_of_an_uncalibrated_end_is_an_error_naming_line_and_end() {
    let (robot, lines) = head_lines(&noisy());
    let end = col(&lines, "end");
    let last = lines.len() - 1;
    assert!(lines[last].starts_with("test,"));
    let bad = set(&lines, last, end, "base_link");
    let data = read(&robot, &bad).unwrap();
    for method in METHODS {
        let e = method.identify(&robot, &data).unwrap_err();
        assert!(
            matches!(&e, IdentifyError::TestEndNotCalibrated { end, line, .. } if end == "base_link" && *line == last as u64 + 1),
            "{}: {e}",
            method.name()
        );
        let text = e.to_string();
        assert!(
            text.contains(&format!("(line {})", last + 1))
                && text.contains(
                    "end 'base_link' is measured in a held-out row but in no calibration row"
                )
                && text.contains("calibrated ends: plate_left, plate_right"),
            "{text}"
        );
    }
}

// ---- 4. Determinacy -------------------------------------------------------------------------

#[test]
fn a_tilt_sweep_of_three_microradians_cannot_determine_the_axis() {
    // Before: identified with a 12 km held-out error and exit 0.
    let (robot, lines) = head_lines(&noisy());
    let tilt = col(&lines, "tilt");
    let values: Vec<f64> = lines
        .iter()
        .filter(|l| l.starts_with("tilt,"))
        .map(|l| l.split(',').nth(tilt).unwrap().parse().unwrap())
        .collect();
    let (lo, hi) = values
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    let squeezed: Vec<String> = lines
        .iter()
        .map(|l| {
            if !l.starts_with("tilt,") {
                return l.clone();
            }
            let mut f: Vec<String> = l.split(',').map(String::from).collect();
            let v: f64 = f[tilt].parse().unwrap();
            f[tilt] = format!("{}", (v - lo) / (hi - lo) * 3e-6);
            f.join(",")
        })
        .collect();
    let data = read(&robot, &squeezed).unwrap();
    for method in [Method::Point, Method::Refined] {
        let e = method.identify(&robot, &data).unwrap_err();
        assert!(
            matches!(&e, IdentifyError::Undetermined { joint, quantity: "direction", .. } if joint == "tilt"),
            "{e}"
        );
        assert!(
            e.to_string().starts_with(
                "group 'tilt': the sweep of 0.000171887° over 20 samples cannot determine the axis"
            ),
            "{e}"
        );
    }
}

#[test]
fn a_sweep_of_1e_5_of_the_range_is_refused_with_or_without_noise() {
    // Before: with 0.1 mm noise, axes 60–170° off and locations metres off, without a word.
    let nominal = common::robot("iis_head");
    for (noise_m, group) in [(0.1e-3, "table_x"), (0.0, "pan")] {
        let spec = SynthSpec {
            range_fraction: 1e-5,
            noise_m,
            ..SynthSpec::default()
        };
        let problem = synthesize(&nominal, &spec).unwrap();
        for method in [Method::Point, Method::Refined] {
            let e = method.identify(&nominal, &problem.data).unwrap_err();
            assert!(
                matches!(&e, IdentifyError::Undetermined { joint, .. } if joint == group),
                "noise {noise_m}: {e}"
            );
            let text = e.to_string();
            assert!(
                text.starts_with(&format!("group '{group}': the sweep of "))
                    && text.contains("cannot determine the axis")
                    && text.contains("sweep a wider range"),
                "{text}"
            );
        }
    }
    // The pose methods' orientation step judges itself too (camera data carry orientations).
    let spec = SynthSpec {
        range_fraction: 1e-5,
        ..common::camera_spec(0.1)
    };
    let problem = synthesize(&nominal, &spec).unwrap();
    for method in [Method::PoseJoint, Method::PoseAll] {
        let e = method.identify(&nominal, &problem.data).unwrap_err();
        assert!(
            matches!(&e, IdentifyError::Undetermined { joint, .. } if joint == "table_x"),
            "{e}"
        );
    }
    // Past the prismatic joints (wide sweeps there), the revolute ones are judged by the
    // orientation step against its orientation residual.
    let mut data = problem.data.clone();
    let wide = synthesize(
        &nominal,
        &SynthSpec {
            instrument: spec.instrument.clone(),
            ..SynthSpec::default()
        },
    )
    .unwrap();
    for k in 0..2 {
        data.samples.retain(|s| s.group != Group::Joint(k));
        data.samples.extend(
            wide.data
                .samples
                .iter()
                .filter(|s| s.group == Group::Joint(k))
                .cloned(),
        );
    }
    let e = Method::PoseJoint.identify(&nominal, &data).unwrap_err();
    assert!(
        matches!(&e, IdentifyError::Undetermined { joint, quantity: "direction", .. } if joint == "pan"),
        "{e}"
    );
    assert!(
        e.to_string().contains("against an orientation residual of"),
        "{e}"
    );
}

#[test]
fn joint_values_in_the_wrong_unit_are_named_as_such() {
    // A gear ratio of two: the plates turn half as far as the joint values say.
    let nominal = common::robot("iis_head");
    let spec = common::camera_spec(0.1);
    let problem = synthesize(&nominal, &spec).unwrap();
    let tilt = nominal.movable_index_by_name("tilt").unwrap();
    let edit = |f: &dyn Fn(f64) -> f64| {
        let mut data = problem.data.clone();
        for s in data.samples.iter_mut() {
            if s.group == Group::Joint(tilt) {
                s.q[tilt] = f(s.q[tilt]);
            }
        }
        data
    };
    let doubled = edit(&|q| 2.0 * q);
    for method in [Method::PoseJoint, Method::PoseAll] {
        let e = method.identify(&nominal, &doubled).unwrap_err();
        assert!(
            matches!(&e, IdentifyError::ScaleMismatch { joint, scale, .. } if joint == "tilt" && (scale - 0.5).abs() < 0.01),
            "{e}"
        );
        assert!(
            e.to_string()
                .starts_with("group 'tilt': the plates turn 0.49")
                && e.to_string().contains(
                    " rad per rad of the joint's value, where the joint turns them 1 rad per rad"
                ),
            "{e}"
        );
    }
    // Degrees for radians: no two values are close enough to compare orientations.
    let degrees = edit(&f64::to_degrees);
    let e = Method::PoseJoint.identify(&nominal, &degrees).unwrap_err();
    assert!(
        matches!(&e, IdentifyError::Undetermined { joint, .. } if joint == "tilt"),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("no two samples' joint values differ by between 1e-9 rad and 0.9π rad"),
        "{e}"
    );
    // Millimetres for metres on a prismatic joint (all methods fit it with the line).
    let table_y = nominal.movable_index_by_name("table_y").unwrap();
    let mut millimetres = problem.data.clone();
    for s in millimetres.samples.iter_mut() {
        if s.group == Group::Joint(table_y) {
            s.q[table_y] *= 1e3;
        }
    }
    for method in METHODS {
        let e = method.identify(&nominal, &millimetres).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("group 'table_y': the points move 0.001")
                && e.to_string().contains(
                    " m per m of the joint's value, where the joint moves them 1 m per m"
                ),
            "{}: {e}",
            method.name()
        );
    }
}

#[test]
fn normal_sweeps_still_identify_to_their_usual_accuracy_within_their_predicted_errors() {
    // 0.1 mm isotropic noise, the default 80 % sweeps: every fit passes, its predicted standard
    // errors are small, and the actual errors are within four of them.
    let nominal = common::robot("iis_head");
    for seed in 0..10 {
        let spec = SynthSpec {
            seed,
            noise_m: 0.1e-3,
            ..SynthSpec::default()
        };
        let common::PointFit { id, score, .. } = common::point_fit(&nominal, &spec);
        assert!(
            score.position.mean_m < 0.5e-3,
            "seed {seed}: {} m",
            score.position.mean_m
        );
        for (f, j) in id.fits.iter().zip(&score.joints) {
            assert!(
                f.direction_sd_rad < 0.5f64.to_radians(),
                "{}: {}",
                f.joint,
                f.direction_sd_rad
            );
            // The first joint has no earlier joint whose error adds to its own.
            if f.joint == "table_x" {
                assert!(
                    j.direction_rad < 4.0 * f.direction_sd_rad,
                    "seed {seed}: {} off by {} rad, predicted ±{}",
                    f.joint,
                    j.direction_rad,
                    f.direction_sd_rad
                );
            }
            if let Some(loc) = f.location_sd_m {
                assert!(loc < 1e-3, "{}: location ±{loc} m", f.joint);
            }
        }
    }
}

#[test]
fn the_shipped_small_range_pose_experiment_still_identifies() {
    // scenarios/range.toml at 5 % of the range: the pose methods keep working; the point method
    // (whose axes were up to 180° off there) is refused.
    let text = std::fs::read_to_string(common::crate_path("scenarios/range.toml")).unwrap();
    let text = common::edited(
        &text,
        &[
            ("trials = 30", "trials = 2"),
            (
                "values = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5]",
                "values = [0.05, 0.15]",
            ),
        ],
    );
    let result = common::run(&common::scenario(&text, "scenarios/range.toml"), 2);
    for t in &result.trials {
        for m in &t.methods {
            match (t.point, m.method.builtin(), &m.result) {
                (0, Some(Method::Point), Err(e)) => {
                    assert!(e.to_string().contains("cannot determine the axis"), "{e}")
                }
                (0, Some(Method::Point), Ok(_)) => {
                    panic!("the point method at 5 % must be refused")
                }
                (_, _, Err(e)) => panic!("point {} {}: {e}", t.point, m.method.name()),
                (_, _, Ok(s)) => assert!(s.truth.position.rms_m < 1e-3),
            }
        }
    }
}

#[test]
fn an_outlier_is_named_as_such_with_its_sample_and_line() {
    // Before: a gross outlier in a group was reported as "lies on the joint's axis".
    let (robot, lines) = head_lines(&noisy());
    let x = col(&lines, "x");
    let i = lines
        .iter()
        .position(|l| l.starts_with("verge_left,7,plate_left,"))
        .unwrap();
    let v: f64 = lines[i].split(',').nth(x).unwrap().parse().unwrap();
    for offset in [0.05, 1.0] {
        let bad = set(&lines, i, x, &format!("{}", v + offset));
        let data = read(&robot, &bad).unwrap();
        let e = point_method(&robot, &data).unwrap_err();
        assert!(
            matches!(&e, IdentifyError::Outlier { joint, sample: 7, lines, .. } if joint == "verge_left" && lines == &vec![i as u64 + 1]),
            "{offset} m: {e}"
        );
        let text = e.to_string();
        assert!(
            text.starts_with(&format!(
                "group 'verge_left': sample 7 (line {}) is an outlier: its point lies ",
                i + 1
            )) && text.contains("from the circle fitted to the other 19 samples"),
            "{text}"
        );
        assert!(!text.contains("axis"), "{text}");
    }
    // With few samples the outlier cannot be told from a bad design and the fit is refused
    // anyway; the message then says the points do not trace a circle.
    let few: Vec<String> = lines
        .iter()
        .enumerate()
        .filter(|(_, l)| {
            !l.starts_with("verge_left,")
                || ["0", "7", "14"].contains(&l.split(',').nth(1).unwrap())
        })
        .map(|(_, l)| l.clone())
        .collect();
    let j = few
        .iter()
        .position(|l| l.starts_with("verge_left,7,plate_left,"))
        .unwrap();
    let data = read(&robot, &set(&few, j, x, &format!("{}", v + 1.0))).unwrap();
    let e = point_method(&robot, &data).unwrap_err();
    assert!(
        matches!(&e, IdentifyError::PointOnAxis { joint, .. } | IdentifyError::Undetermined { joint, .. } if joint == "verge_left"),
        "{e}"
    );
}

#[test]
fn the_refinement_names_the_parameters_its_data_cannot_determine() {
    // Without its group, the tilt joint never moves: its axis is undetermined by the rows. The
    // refinement (started from the truth) identifies the rest and names it; the bound, whose
    // test points move with tilt, says so instead of giving a number.
    let nominal = common::robot("iis_head");
    let spec = common::camera_spec(0.1);
    let problem = synthesize(&nominal, &spec).unwrap();
    let tests = problem.test_configurations();
    let bound =
        rig::identify::bound::bound_rms(&problem.truth_model, &nominal, &problem.data, &tests);
    assert!(
        bound.as_ref().is_ok_and(|b| *b > 0.0 && *b < 1e-3),
        "{bound:?}"
    );
    let k = nominal.movable_index_by_name("tilt").unwrap();
    let mut data = problem.data.clone();
    data.samples.retain(|s| s.group != Group::Joint(k));
    // The refinement identifies the rest and names what it left: tilt's axis.
    let (_, report) = rig::identify::refine::refine(&nominal, &data, &problem.truth_model).unwrap();
    assert!(
        !report.undetermined.is_empty()
            && (report.undetermined.iter()).all(|d| d.parameters.contains("joint 'tilt' axis")),
        "{:?}",
        report.undetermined
    );
    // The test points move with tilt, so no bound holds for them.
    let bound = rig::identify::bound::bound_rms(&problem.truth_model, &nominal, &data, &tests);
    assert!(
        matches!(
            &bound,
            Err(BoundError::Rows(IdentifyError::RankDeficient { parameters, .. })) if parameters.contains("joint 'tilt' axis")
        ),
        "{bound:?}"
    );
}

// ---- 5. Finite models -----------------------------------------------------------------------

#[test]
fn identified_models_must_be_finite() {
    let nominal = common::robot("iis_head");
    let problem = synthesize(&nominal, &SynthSpec::default()).unwrap();
    let good = point_method(&nominal, &problem.data).unwrap().model;
    check_model(&good).unwrap();
    let mut bad: CpcModel = good.clone();
    bad.joints[3].axis = Vector3::new(f64::NAN, 0.0, 1.0);
    let e = check_model(&bad).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("the identified model is not usable: joint 'tilt' has axis (NaN, 0, 1)"),
        "{e}"
    );
    let mut bad = good.clone();
    bad.joints[2].offset_m = Vector2::new(1e300, 0.0);
    assert!(
        check_model(&bad)
            .unwrap_err()
            .to_string()
            .contains("joint 'pan' has axis offset (1e300, 0) m")
    );
    let mut bad = good.clone();
    bad.ends[0].point_m.z = f64::INFINITY;
    assert!(
        check_model(&bad)
            .unwrap_err()
            .to_string()
            .contains("end 'plate_left' has point")
    );
    // Every method's result and score on clean data is finite.
    let camera = common::camera_spec(0.1);
    let problem = synthesize(&nominal, &camera).unwrap();
    for method in METHODS {
        let id = method.identify(&nominal, &problem.data).unwrap();
        check_model(&id.model).unwrap();
        let s = problem.score(&id.model);
        assert!(s.position.max_m.is_finite() && s.position.max_m < 5e-3);
        let t = rig::score::against_test_points(&id.model, &nominal, &problem.data).unwrap();
        let measured: usize = problem
            .data
            .group(Group::Test)
            .map(|s| s.points.len())
            .sum();
        assert!(t.position.rms_m.is_finite() && t.position.rms_m < 5e-3);
        assert_eq!(t.position.count, measured, "every test point is scored");
    }
}

#[test]
fn data_made_in_memory_are_checked_not_trusted() {
    let nominal = common::robot("iis_head");
    let problem = synthesize(&nominal, &noisy()).unwrap();
    let mut nan = problem.data.clone();
    nan.samples[5].points[0].point_in_world.y = f64::NAN;
    let mut short = problem.data.clone();
    short.samples[9].q.pop();
    let mut no_link = problem.data.clone();
    no_link.samples[2].points[1].end = LinkIndex::new(999);
    for (data, want) in [
        (
            &nan,
            "group 'table_x', sample 5: end 'plate_left': a joint value or coordinate is not finite",
        ),
        (
            &short,
            "group 'table_x', sample 9: end 'plate_left': 5 joint values for a robot of 6 movable joints",
        ),
        (
            &no_link,
            "group 'table_x', sample 2: end '#999': the end is not a link of the robot",
        ),
    ] {
        for method in METHODS {
            let e = method.identify(&nominal, data).unwrap_err();
            assert_eq!(e.to_string(), want, "{}", method.name());
        }
    }
}

// ---- 6. Nothing to calibrate ----------------------------------------------------------------

#[test]
fn a_robot_without_movable_joints_is_refused_by_every_identifier() {
    let urdf = r#"<robot name="x">
        <link name="base"/><link name="tool"/>
        <joint name="weld" type="fixed"><parent link="base"/><child link="tool"/>
          <origin xyz="0 0 0.1"/></joint>
    </robot>"#;
    let robot = rig::model::urdf::parse(urdf, "x.urdf").unwrap();
    let csv = "group,sample,end,x,y,z\ntest,0,tool,0,0,0.1\n";
    let data = MeasurementSet::from_reader(csv.as_bytes(), "x.csv", &robot).unwrap();
    for method in METHODS {
        let e = method.identify(&robot, &data).unwrap_err();
        assert_eq!(
            e.to_string(),
            "robot 'x' has no movable joint: nothing to calibrate",
            "{}",
            method.name()
        );
    }
}

// ---- 7. Messages ----------------------------------------------------------------------------

#[test]
fn the_export_error_names_both_joint_sets() {
    let scara = common::robot("scara");
    let head = common::robot("iis_head");
    let problem = synthesize(&scara, &SynthSpec::default()).unwrap();
    let model = point_method(&scara, &problem.data).unwrap().model;
    let e = model.to_robot(&head).unwrap_err().to_string();
    assert!(
        e.starts_with("the model's movable joints (joint1 (revolute), joint2 (revolute), quill (prismatic), roll (revolute)) do not match the movable joints of robot 'iis_head' (table_x (prismatic), table_y (prismatic), pan (revolute)"),
        "{e}"
    );
    let empty = CpcModel {
        joints: Vec::new(),
        ends: Vec::new(),
    };
    let e = empty.to_robot(&head).unwrap_err().to_string();
    assert!(
        e.starts_with("the model's movable joints (none) do not match"),
        "{e}"
    );
    // The kind counts too.
    let mut wrong_kind = point_method(
        &head,
        &synthesize(&head, &SynthSpec::default()).unwrap().data,
    )
    .unwrap()
    .model;
    wrong_kind.joints[0].kind = AxisKind::Revolute;
    let e = wrong_kind.to_robot(&head).unwrap_err().to_string();
    assert!(
        e.contains("(table_x (revolute), table_y (prismatic)"),
        "{e}"
    );
}

#[test]
fn numbers_in_identification_messages_are_short() {
    let (robot, lines) = head_lines(&noisy());
    let pan = col(&lines, "pan");
    let mut edited = lines.clone();
    common::edit_rows(&mut edited, pan, "0.1234567890123456789", |f| f[0] == "pan");
    let e = point_method(&robot, &read(&robot, &edited).unwrap())
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "group 'pan': the joint never moves (it stays at 0.123457 in every sample)"
    );
}

/// Gravity in the measurement frame, as a file states it: written and read back exactly, the
/// same on every row; a unit vector (a direction given for m/s²), rows that differ and a
/// partial set of columns refused, naming the line and the columns.
#[test]
fn the_gravity_a_file_states_reads_back_and_is_checked() {
    let head = common::robot("iis_head");
    let mut data = synthesize(&head, &noisy()).unwrap().data;
    let g = Vector3::new(0.1, -0.2, -9.8);
    data.gravity_in_world = Some(g);
    let mut text = Vec::new();
    data.write_csv(&mut text, &head).unwrap();
    let text = String::from_utf8(text).unwrap();
    let back = MeasurementSet::from_reader(text.as_bytes(), "g.csv", &head).unwrap();
    assert_eq!(back.gravity_in_world, Some(g));
    let lines: Vec<String> = text.lines().map(String::from).collect();
    let z = col(&lines, "gravity_z_mps2");
    let e = read_err(&head, &set(&lines, 2, z, "-9.7"));
    assert_eq!(
        e,
        "data.csv line 3: gravity_*_mps2 differ from line 2: the file states one gravity, the same on every row"
    );
    let unit: Vec<String> = (lines.iter().enumerate())
        .map(|(i, l)| match i {
            0 => l.clone(),
            _ => {
                let l = common::with_field(l, col(&lines, "gravity_x_mps2"), "0");
                let l = common::with_field(&l, col(&lines, "gravity_y_mps2"), "0");
                common::with_field(&l, z, "-1")
            }
        })
        .collect();
    let e = read_err(&head, &unit);
    assert!(
        e.starts_with("data.csv line 2: gravity (gravity_*_mps2) has magnitude 1 m/s², outside [1, 100] m/s²: a unit vector is a direction"),
        "{e}"
    );
    let partial = text.replace(",gravity_z_mps2", "");
    let e = MeasurementSet::from_reader(partial.as_bytes(), "g.csv", &head)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("g.csv: header: gravity needs all three columns"),
        "{e}"
    );
}

/// Units named in the header: the head's file with its points in mm and its revolute joints in
/// degrees (prismatic in mm) reads to the SI file's values within 1e-15 relative (a mm or a degree
/// times its factor rounds once); a unit that does not fit the joint, and a quantity given twice,
/// are refused naming the columns.
#[test]
fn units_named_in_the_header_read_into_si() {
    let head = common::robot("iis_head");
    let data = synthesize(&head, &noisy()).unwrap().data;
    let mut si = Vec::new();
    data.write_csv(&mut si, &head).unwrap();
    let si = String::from_utf8(si).unwrap();
    let lines: Vec<String> = si.lines().map(String::from).collect();
    let names: Vec<String> = lines[0].split(',').map(String::from).collect();
    let scale_of = |name: &str| -> Option<(String, f64)> {
        match name {
            "x" | "y" | "z" => Some((format!("{name}_mm"), 1e3)),
            "table_x" | "table_y" => Some((format!("{name}_mm"), 1e3)),
            "pan" | "tilt" | "verge_left" | "verge_right" => {
                Some((format!("{name}_deg"), 1f64.to_degrees()))
            }
            _ => None,
        }
    };
    let mut edge = vec![
        (names.iter())
            .map(|n| scale_of(n).map_or(n.clone(), |(h, _)| h))
            .collect::<Vec<_>>()
            .join(","),
    ];
    for l in &lines[1..] {
        let fields: Vec<String> = (l.split(',').zip(&names))
            .map(|(v, n)| match scale_of(n) {
                Some((_, k)) => (v.parse::<f64>().unwrap() * k).to_string(),
                None => v.to_string(),
            })
            .collect();
        edge.push(fields.join(","));
    }
    let back = read(&head, &edge).unwrap();
    for (a, b) in back.samples.iter().zip(&data.samples) {
        for (x, y) in a.q.iter().zip(&b.q) {
            assert!((x - y).abs() <= 1e-15 * y.abs().max(1.0), "{x} {y}");
        }
        for (p, q) in a.points.iter().zip(&b.points) {
            let d = (p.point_in_world - q.point_in_world).norm();
            assert!(d <= 1e-15 * q.point_in_world.coords.norm(), "{d}");
        }
    }
    let with = |from: &str, to: &str| -> Vec<String> {
        let mut out = lines.clone();
        out[0] = out[0].replacen(from, to, 1);
        out
    };
    assert_eq!(
        read_err(&head, &with(",table_x,", ",table_x_deg,")),
        "data.csv: header: column 'table_x_deg': joint 'table_x' is prismatic: give its values in millimetres ('table_x_mm') or metres ('table_x_m', or 'table_x')"
    );
    assert_eq!(
        read_err(&head, &with(",tilt,", ",tilt_mm,")),
        "data.csv: header: column 'tilt_mm': joint 'tilt' is revolute: give its values in degrees ('tilt_deg') or radians ('tilt_rad', or 'tilt')"
    );
    let twice: Vec<String> = (lines.iter().enumerate())
        .map(|(i, l)| match i {
            0 => format!("{l},x_mm"),
            _ => format!("{l},0"),
        })
        .collect();
    assert_eq!(
        read_err(&head, &twice),
        "data.csv: header: columns 'x' and 'x_mm' both give 'x'"
    );
}

/// A unit mistake is named with its fix: points left in millimetres (1000 times the nominal
/// robot's spread) are refused by every method, naming millimetres and the `x_mm` columns, where
/// a sweep's fit would otherwise blame the sweep; a joint value in degrees is refused naming the
/// `_deg` column that would take it; five times the spread is still read (a true robot is off by a
/// few per cent, not a factor).
#[test]
fn a_unit_mistake_names_the_unit() {
    let head = common::robot("iis_head");
    let data = synthesize(&head, &noisy()).unwrap().data;
    let mut mm = data.clone();
    for s in &mut mm.samples {
        for p in &mut s.points {
            p.point_in_world.coords *= 1e3;
        }
    }
    for method in [Method::Point, Method::Refined, Method::Compensated] {
        let e = rig::identify::run(method, &head, &mm)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(
                "times as much; the points look like millimetres: name the columns x_mm, y_mm, z_mm"
            ),
            "{method:?}: {e}"
        );
    }
    let mut scaled = data.clone();
    for s in &mut scaled.samples {
        for p in &mut s.points {
            p.point_in_world.coords *= 5.0;
        }
    }
    let e = rig::identify::run(Method::Point, &head, &scaled).map(|_| ());
    assert!(
        !matches!(e, Err(IdentifyError::UnitMismatch { .. })),
        "{e:?}"
    );
    let (_, lines) = head_lines(&noisy());
    let tilt = col(&lines, "tilt");
    let degrees: f64 = 30.0;
    let e = read_err(&head, &set(&lines, 1, tilt, &degrees.to_string()));
    assert!(
        e.ends_with("in degrees it would fit: name the column 'tilt_deg')"),
        "{e}"
    );
}

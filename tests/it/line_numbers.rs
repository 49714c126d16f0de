//! Line numbers in messages are the file's whatever its line endings and the lines the CSV
//! reader skips: CRLF files (the `csv` crate counts a CRLF record one line short, csv#395),
//! empty and `#` comment lines before a bad row (csv numbers the row by them). Measurement
//! files and `rig compensate`'s targets files alike.

use rig::measure::measurement::MeasurementSet;

use crate::common::{self, head_csv_lines};

/// The error of reading the measurement file `text`.
fn measurement_error(robot: &rig::model::robot::Robot, text: &str) -> String {
    MeasurementSet::from_reader(text.as_bytes(), "data.csv", robot)
        .unwrap_err()
        .to_string()
}

#[test]
fn a_bad_rows_line_is_its_own_with_crlf_empty_and_comment_lines_before_it() {
    let (robot, lines) = head_csv_lines(&rig::experiment::synth::SynthSpec::default());
    let x = common::column(&lines, "x");
    // The bad value on the file's third data row (lines[3]).
    let mut bad = lines[..6].to_vec();
    bad[3] = common::with_field(&lines[3], x, "nan");
    let lf = bad.join("\n");
    assert!(
        measurement_error(&robot, &lf).contains("data.csv line 4: "),
        "{}",
        measurement_error(&robot, &lf)
    );
    let crlf = bad.join("\r\n");
    let e = measurement_error(&robot, &crlf);
    assert!(e.contains("data.csv line 4: "), "CRLF: {e}");
    // An empty line, a comment, an empty CRLF line, right before the bad row: it is on line 7.
    let mut skipped = bad[..3].to_vec();
    skipped.extend(["".to_string(), "# a note".to_string(), "\r".to_string()]);
    skipped.extend(bad[3..].iter().cloned());
    let e = measurement_error(&robot, &skipped.join("\n"));
    assert!(e.contains("data.csv line 7: "), "skipped lines: {e}");
    // Read as a whole, a CRLF file is the LF file's data.
    let good = lines.join("\r\n");
    let a = MeasurementSet::from_reader(good.as_bytes(), "data.csv", &robot).unwrap();
    let b = MeasurementSet::from_reader(lines.join("\n").as_bytes(), "data.csv", &robot).unwrap();
    assert_eq!(a.samples.len(), b.samples.len());
    for (s, t) in a.samples.iter().zip(&b.samples) {
        assert_eq!((s.q.clone(), s.points.len()), (t.q.clone(), t.points.len()));
        for (p, q) in s.points.iter().zip(&t.points) {
            assert_eq!(p.point_in_world, q.point_in_world);
            assert_eq!(p.line, q.line);
        }
    }
}

#[test]
fn a_targets_files_lines_are_its_own_too() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    crate::deploy::arm_trial(d, "", true);
    crate::deploy::identify_trial(d, &["--method", "refined"]);
    for (name, text, line) in [
        (
            "crlf.csv",
            "x_mm,y_mm,z_mm\r\n200,210,750\r\nnan,210,750\r\n",
            3,
        ),
        (
            "blank.csv",
            "x_mm,y_mm,z_mm\n200,210,750\n\nnan,210,750\n",
            4,
        ),
        (
            "comment.csv",
            "x_mm,y_mm,z_mm\n# taught 2026-12-24\n\n200,nan,750\n",
            4,
        ),
    ] {
        std::fs::write(d.join(name), text).unwrap();
        let (code, e) = common::rig_exit(d, &["compensate", "--model", "m", "--targets", name]);
        assert_eq!(code, Some(1), "{e}");
        assert!(e.contains(&format!("{name} line {line}: ")), "{e}");
    }
}

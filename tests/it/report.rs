//! The report's printed tables against golden text, with a check that every table's header and
//! rows agree column by column; and the plots' series styles (each series its own colour and
//! marker).

use rig::report::{EndAxis, Figure, JointSummary, MethodSummary, PointSummary, Summary};

fn figure(mean: f64, rms: f64, max: f64) -> Option<Figure> {
    Some(Figure { mean, rms, max })
}

/// The point method: two of three trials succeeded, one failed.
fn point_method(scale: f64) -> MethodSummary {
    MethodSummary {
        method: "point".into(),
        trials_ok: 2,
        failures: vec![("joint 'pan': only 2 samples, at least 3 needed".into(), 1)],
        truth_position_mm: figure(0.1234 * scale, 0.15 * scale, 0.4 * scale),
        test_position_mm: figure(0.2 * scale, 0.25 * scale, 0.61 * scale),
        last_axis_deg: Some(0.05 * scale),
        last_axes: vec![EndAxis {
            end: "plate_left".into(),
            joint: "verge_left".into(),
            error_deg: 0.05 * scale,
        }],
        joints: vec![
            JointSummary {
                joint: "table_x".into(),
                direction_deg: 0.004 * scale,
                location_mm: None,
            },
            JointSummary {
                joint: "a_rather_long_joint_name".into(),
                direction_deg: 0.0125 * scale,
                location_mm: Some(0.0682 * scale),
            },
        ],
        rms_over_bound: Some(3.0),
        model_mismatch_trials: None,
        mean_chi2_per_dof: None,
        undetermined: vec![],
        nongeometric: vec![],
        accuracy: None,
    }
}

/// The refined method: every trial succeeded, no test rows, one beyond its noise.
fn refined_method(scale: f64) -> MethodSummary {
    MethodSummary {
        method: "refined".into(),
        trials_ok: 3,
        failures: vec![],
        truth_position_mm: figure(0.05 * scale, 0.06 * scale, 0.2 * scale),
        test_position_mm: None,
        last_axis_deg: Some(0.02 * scale),
        last_axes: vec![],
        joints: vec![JointSummary {
            joint: "table_x".into(),
            direction_deg: 0.002 * scale,
            location_mm: None,
        }],
        rms_over_bound: Some(1.2),
        model_mismatch_trials: Some(1),
        mean_chi2_per_dof: Some(1.5),
        undetermined: vec![],
        nongeometric: vec![],
        accuracy: None,
    }
}

fn point(value: Option<f64>, scale: f64) -> PointSummary {
    PointSummary {
        held: Vec::new(),
        visible_plan: None,
        value,
        trials: 3,
        views_measured: 300,
        views_commanded: 312,
        lost_views: Vec::new(),
        bound_rms_mm: Some(0.05 * scale),
        bound_compensated_rms_mm: None,
        accuracy: None,
        methods: vec![point_method(scale), refined_method(scale)],
    }
}

/// A fixed run: a sweep of the samples per joint over two points.
fn swept() -> Summary {
    Summary {
        scenario: "golden".into(),
        description: Some("A fixed summary for the table layout".into()),
        robot: "iis_head".into(),
        seed: 7,
        sweep_key: Some("plan.samples_per_joint".into()),
        points: vec![point(Some(4.0), 2.0), point(Some(20.0), 1.0)],
    }
}

/// A fixed run without a sweep.
fn single() -> Summary {
    Summary {
        scenario: "golden".into(),
        description: None,
        robot: "iis_head".into(),
        seed: 7,
        sweep_key: None,
        points: vec![point(None, 1.0)],
    }
}

/// The golden text of [`swept`]'s tables.
const SWEPT: &str = r#"scenario 'golden' (robot 'iis_head', seed 7)
A fixed summary for the table layout

held-out position error (mm) against the true points and against the measured test points; last-axis orientation error (deg)
plan.samples_per_joint method         ok  true mean       RMS       max  meas mean       RMS       max   axis deg  RMS/bound        views
                     4 point         2/3     0.2468    0.3000    0.8000     0.4000    0.5000    1.2200     0.1000      3.000      300/312
                                  1 trial(s) failed: joint 'pan': only 2 samples, at least 3 needed
                     4 refined       3/3     0.1000    0.1200    0.4000          -         -         -     0.0400      1.200      300/312
                                  χ²/dof 1.50 on average; 1 of 3 trials have residuals beyond what the stated noise explains (non-geometric error, or noise underestimated)
                    20 point         2/3     0.1234    0.1500    0.4000     0.2000    0.2500    0.6100     0.0500      3.000      300/312
                                  1 trial(s) failed: joint 'pan': only 2 samples, at least 3 needed
                    20 refined       3/3     0.0500    0.0600    0.2000          -         -         -     0.0200      1.200      300/312
                                  χ²/dof 1.50 on average; 1 of 3 trials have residuals beyond what the stated noise explains (non-geometric error, or noise underestimated)

Cramér–Rao bound on the RMS held-out position error (mm):
             4 0.1000
            20 0.0500

per-joint axis errors against the truth at plan.samples_per_joint = 20 (mean over trials)
  point:
    joint                     direction (deg)    location (mm)
    table_x                           0.00400                -
    a_rather_long_joint_name          0.01250           0.0682
    last axis of plate_left (verge_left): 0.05000 deg
  refined:
    joint           direction (deg)    location (mm)
    table_x                 0.00200                -
"#;

/// The golden text of [`single`]'s tables.
const SINGLE: &str = r#"scenario 'golden' (robot 'iis_head', seed 7)

held-out position error (mm) against the true points and against the measured test points; last-axis orientation error (deg)
               method         ok  true mean       RMS       max  meas mean       RMS       max   axis deg  RMS/bound        views
               point         2/3     0.1234    0.1500    0.4000     0.2000    0.2500    0.6100     0.0500      3.000      300/312
                          1 trial(s) failed: joint 'pan': only 2 samples, at least 3 needed
               refined       3/3     0.0500    0.0600    0.2000          -         -         -     0.0200      1.200      300/312
                          χ²/dof 1.50 on average; 1 of 3 trials have residuals beyond what the stated noise explains (non-geometric error, or noise underestimated)

Cramér–Rao bound on the RMS held-out position error (mm):
               0.0500

per-joint axis errors against the truth (mean over trials)
  point:
    joint                     direction (deg)    location (mm)
    table_x                           0.00400                -
    a_rather_long_joint_name          0.01250           0.0682
    last axis of plate_left (verge_left): 0.05000 deg
  refined:
    joint           direction (deg)    location (mm)
    table_x                 0.00200                -
"#;

/// The labels of the held-out error table after its first (the swept key's) column.
const ERROR_LABELS: [&str; 11] = [
    "method",
    "ok",
    "true mean",
    "RMS",
    "max",
    "meas mean",
    "RMS",
    "max",
    "axis deg",
    "RMS/bound",
    "views",
];

/// Why the rows of a table disagree with its header, if they do: each row must have one cell
/// per label (cells are single words, labels may not be), and each cell must end where its label
/// ends (right-aligned columns) or start where it starts (the `left` labels).
fn columns_disagree(header: &str, labels: &[&str], left: &[&str], rows: &[&str]) -> Option<String> {
    let mut spans = Vec::new();
    let mut from = 0;
    for label in labels {
        let Some(at) = header[from..].find(label) else {
            return Some(format!("no label '{label}' in the header '{header}'"));
        };
        spans.push((from + at, from + at + label.len(), left.contains(label)));
        from += at + label.len();
    }
    for row in rows {
        let cells = row.split_whitespace().count();
        if cells != labels.len() {
            return Some(format!(
                "{} labels but {cells} cells:\n{header}\n{row}",
                labels.len()
            ));
        }
        let b = row.as_bytes();
        let blank = |i: usize| i >= b.len() || b[i] == b' ';
        for (&(start, end, is_left), label) in spans.iter().zip(labels) {
            let aligned = if is_left {
                !blank(start) && (start == 0 || blank(start - 1))
            } else {
                !blank(end - 1) && blank(end)
            };
            if !aligned {
                return Some(format!("'{label}' misaligned:\n{header}\n{row}"));
            }
        }
        if row.trim_end().len() > header.trim_end().len() {
            return Some(format!("row beyond the header:\n{header}\n{row}"));
        }
    }
    None
}

/// The header line starting with `first` and the rows under it up to the next blank line,
/// notes (indented text under a row) left out.
fn table<'a>(text: &'a str, first: &str) -> (&'a str, Vec<&'a str>) {
    let mut lines = text
        .lines()
        .skip_while(|l| !l.trim_start().starts_with(first));
    let header = lines
        .next()
        .unwrap_or_else(|| panic!("no table '{first}':\n{text}"));
    let rows = lines
        .take_while(|l| !l.trim().is_empty() && !l.trim_start().starts_with("last axis"))
        .filter(|l| !l.contains("χ²") && !l.contains("failed:"))
        .collect();
    (header, rows)
}

#[test]
fn printed_tables_match_the_golden_text() {
    for (name, summary, expected) in [("swept", swept(), SWEPT), ("single", single(), SINGLE)] {
        let text = rig::report::tables(&summary);
        assert_eq!(text, expected, "{name}: the printed tables changed");
    }
}

#[test]
fn the_directions_the_data_left_undetermined_are_printed_with_their_trials() {
    let mut summary = single();
    let refined = &mut summary.points[0].methods[1];
    refined.undetermined = vec![(
        "joint 'wrist_3' axis direction together with end 'smr' z".into(),
        3,
    )];
    let text = rig::report::tables(&summary);
    assert!(
        text.contains("undetermined by the data in 3 of 3 trials, kept at the start: joint 'wrist_3' axis direction together with end 'smr' z"),
        "{text}"
    );
    assert!(!rig::report::tables(&single()).contains("undetermined"));
}

#[test]
fn every_printed_table_has_a_label_per_column() {
    for (summary, key) in [(swept(), Some("plan.samples_per_joint")), (single(), None)] {
        let text = rig::report::tables(&summary);
        let mut labels: Vec<&str> = key.into_iter().collect();
        labels.extend(ERROR_LABELS);
        let (header, rows) = table(&text, labels[0]);
        assert_eq!(rows.len(), 2 * summary.points.len(), "{text}");
        assert_eq!(columns_disagree(header, &labels, &["method"], &rows), None);
        let joint_labels = ["joint", "direction (deg)", "location (mm)"];
        for method in ["  point:", "  refined:"] {
            let part = text.split(method).nth(1).unwrap();
            let (header, rows) = table(part, "joint");
            assert!(!rows.is_empty(), "{part}");
            assert_eq!(
                columns_disagree(header, &joint_labels, &["joint"], &rows),
                None
            );
        }
    }
    // The check fails on the header of old, which had no label for the RMS/bound column.
    let old_header = "plan.samples_per_joint method       ok  true mean       RMS       max  meas mean       RMS       max   axis deg        views";
    let old_row = "             4 point       20/20     0.2179    0.2386    0.5705     0.2422    0.2742    0.8243     0.1643      3.711    1620/1720";
    let mut labels = vec!["plan.samples_per_joint"];
    labels.extend(ERROR_LABELS.iter().filter(|l| **l != "RMS/bound"));
    let why = columns_disagree(old_header, &labels, &["method"], &[old_row]);
    assert!(why.is_some_and(|w| w.starts_with("11 labels but 12 cells")));
}

/// The value of attribute `name` in an SVG tag.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let at = tag.find(&format!(" {name}=\""))? + name.len() + 3;
    tag[at..].split('"').next()
}

/// Every filled marker of an SVG (circles and polygons): its fill colour and its shape, the
/// shape as the circle's radius or the polygon's points relative to its corner.
fn markers(svg: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for tag in svg
        .split('<')
        .filter(|t| t.starts_with("circle") || t.starts_with("polygon"))
    {
        let fill = attr(tag, "fill").unwrap_or("none").to_string();
        if fill == "none" {
            continue;
        }
        let shape = match attr(tag, "points") {
            None => format!("circle r={}", attr(tag, "r").unwrap_or("?")),
            Some(points) => {
                let xy: Vec<(i64, i64)> = points
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p.split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect();
                let x0 = xy.iter().map(|p| p.0).min().unwrap();
                let y0 = xy.iter().map(|p| p.1).min().unwrap();
                format!(
                    "{:?}",
                    xy.iter().map(|p| (p.0 - x0, p.1 - y0)).collect::<Vec<_>>()
                )
            }
        };
        out.push((fill, shape));
    }
    out
}

#[test]
fn every_plotted_series_has_its_own_colour_and_marker() {
    const SERIES: usize = 8;
    const POINTS: usize = 3;
    let series: Vec<(String, Vec<(f64, f64)>)> = (0..SERIES)
        .map(|i| {
            let pts = (0..POINTS)
                .map(|k| (k as f64, 1.0 + i as f64 + 0.5 * k as f64))
                .collect();
            (format!("series {i}"), pts)
        })
        .collect();
    let svg = rig::report::plot_series("eight series", "x", "y", &series).unwrap();
    let marks = markers(&svg);
    // Each series' points and its legend entry: one marker each.
    assert_eq!(marks.len(), SERIES * (POINTS + 1), "{marks:?}");
    let pairs: std::collections::BTreeSet<_> = marks.iter().cloned().collect();
    let colours: std::collections::BTreeSet<_> = marks.iter().map(|m| &m.0).collect();
    let shapes: std::collections::BTreeSet<_> = marks.iter().map(|m| &m.1).collect();
    assert_eq!(pairs.len(), SERIES, "{pairs:#?}");
    assert_eq!(colours.len(), SERIES, "{pairs:#?}");
    // Seven marker shapes: the eighth series repeats the first shape in its own colour.
    assert_eq!(shapes.len(), 7, "{pairs:#?}");
    // Each series' line is drawn in its colour.
    for c in &colours {
        assert!(svg.contains(&format!("stroke=\"{c}\"")), "no line in {c}");
    }
}

#[test]
fn series_styles_differ_for_the_first_56_series() {
    use rig::report::plots::series_style;
    let styles: Vec<_> = (0..56)
        .map(|i| {
            let (c, m) = series_style(i);
            ((c.0, c.1, c.2), format!("{m:?}"))
        })
        .collect();
    let distinct: std::collections::BTreeSet<_> = styles.iter().collect();
    assert_eq!(distinct.len(), 56);
    // The first seven differ in colour and in marker.
    let first: std::collections::BTreeSet<_> = styles[..7].iter().map(|s| &s.1).collect();
    assert_eq!(first.len(), 7);
    assert_eq!(series_style(56), series_style(0));
}

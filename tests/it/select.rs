//! Measurement design by selection (`rig design --select`): the arm anchor against random
//! choices and the figures the issue states for FIGAROH, the held-out criterion against the
//! D-optimal one, the selected plan run as a list plan (its Monte Carlo against its bound, and
//! against the random plan's), candidates from a grid and a file, and the refusals.

use rig::experiment::plan::commands;
use rig::experiment::scenario::{Scenario, ScenarioSet};
use rig::experiment::select::candidates::Source;
use rig::experiment::select::{Criterion, SelectSpec, Selection, select};

use crate::common;

fn arm() -> ScenarioSet {
    let text = std::fs::read_to_string(common::crate_path("scenarios/arm6_design.toml")).unwrap();
    common::scenario(&text, "scenarios/arm6_design.toml")
}

/// A selection judged against random choices and the number.
fn spec(n: usize, criterion: Criterion, source: Source) -> SelectSpec {
    SelectSpec {
        n,
        criterion,
        model: rig::experiment::select::ModelFor::Geometric,
        source,
        evaluation: 1000,
        target_m: None,
        compare: true,
    }
}

/// A selection alone, not judged against random choices.
fn alone(n: usize, criterion: Criterion, source: Source) -> SelectSpec {
    SelectSpec {
        compare: false,
        ..spec(n, criterion, source)
    }
}

fn selected(s: &Scenario, n: usize, criterion: Criterion) -> Selection {
    select(s, &spec(n, criterion, Source::Random(1000))).unwrap()
}

/// [`selected`] without the comparison.
fn chosen_alone(s: &Scenario, n: usize, criterion: Criterion) -> Selection {
    select(s, &alone(n, criterion, Source::Random(1000))).unwrap()
}

#[test]
fn the_arms_selection_predicts_less_than_random_choices_and_figaroh_s_best() {
    let set = arm();
    let s = &set.points[0];
    let sel = selected(s, 20, Criterion::Heldout);
    let (p, r) = (sel.predicted, sel.random);
    println!(
        "selected 20 of 1000: {:.2} µm (evaluation {:.2}, tests {:.2}); random median {:.2} ({:.2}–{:.2})",
        p.check_m * 1e6,
        p.evaluation_m * 1e6,
        p.tests_m * 1e6,
        r.median_m * 1e6,
        r.least_m * 1e6,
        r.largest_m * 1e6
    );
    // FIGAROH 1.0.2's exchange (Detmax) with 20 predicts 12.3 µm; its random 20, 15.7 µm
    // (14.7–17.7 over draws), 60 random 7.2 µm.
    assert!(p.check_m <= 12.3e-6, "{} µm", p.check_m * 1e6);
    assert!(p.check_m < r.least_m, "below every random choice of 20");
    assert!((14.0e-6..18.0e-6).contains(&r.median_m), "{}", r.median_m);
    let at_60 = sel.curve.iter().find(|k| k.n == 60).unwrap();
    assert!(
        (at_60.random.median_m / 7.2e-6 - 1.0).abs() < 0.1,
        "{}",
        at_60.random.median_m
    );
    // Each set predicts what it was chosen for and what it was not alike (1000 configurations).
    assert!((p.evaluation_m / p.check_m - 1.0).abs() < 0.05);
    // The bound falls with the number selected, and the selection stays below random.
    for w in sel.curve.windows(2) {
        assert!(w[1].selected_m < w[0].selected_m, "{:?}", sel.curve);
    }
    assert!(sel.curve.iter().all(|k| k.selected_m < k.random.median_m));
    // The held-out criterion against the D-optimal one, over the configurations drawn apart.
    let d = chosen_alone(s, 20, Criterion::D);
    println!("D-optimal 20: {:.2} µm", d.predicted.check_m * 1e6);
    assert!(sel.predicted.check_m < d.predicted.check_m);
    // The same selection for the same scenario.
    assert_eq!(chosen_alone(s, 20, Criterion::Heldout).chosen, sel.chosen);
}

/// The scenario `set` with its plan the list `plan.toml` and `plan.csv` of `sel` in `dir`.
fn as_written(set: &ScenarioSet, sel: &Selection, dir: &std::path::Path) -> ScenarioSet {
    let s = &set.points[0];
    let report = rig::report::output::ReportDir::create(&dir.join("sel"), "selection").unwrap();
    rig::report::select::write(report, s, sel).unwrap();
    let table = std::fs::read_to_string(dir.join("sel/plan.toml")).unwrap();
    let table = table.replace(
        "file = \"plan.csv\"",
        &format!("file = \"{}\"", dir.join("sel/plan.csv").display()),
    );
    let text = std::fs::read_to_string(&set.source).unwrap();
    let plan_at = text.find("[plan]").unwrap();
    common::scenario(
        &format!("{}{table}", &text[..plan_at]),
        "scenarios/arm6_design.toml",
    )
}

#[test]
fn the_selected_plan_runs_as_written_and_its_monte_carlo_meets_its_bound() {
    let set = arm();
    let s = &set.points[0];
    let sel = chosen_alone(s, 20, Criterion::Heldout);
    let dir = tempfile::tempdir().unwrap();
    let listed = as_written(&set, &sel, dir.path());
    let l = &listed.points[0];
    // The plan as written commands exactly what the selection chose, then the scenario's tests.
    let mut chosen = s.clone();
    chosen.plan = sel.plan.clone();
    assert!(
        commands(&l.robot, &l.plan, l.seed) == commands(&chosen.robot, &chosen.plan, chosen.seed)
    );
    let tests = rig::experiment::plan::test_configurations(&commands(&s.robot, &s.plan, s.seed));
    assert_eq!(
        rig::experiment::plan::test_configurations(&commands(&l.robot, &l.plan, l.seed)),
        tests
    );
    // 50 trials: the refined model's RMS held-out error within 10 % of the bound, and below the
    // random plan's (the shipped scenario's 20 random configurations).
    let (_, selected) = common::run_and_summarise(&listed, 2);
    let (_, random) = common::run_and_summarise(&set, 2);
    let rms = |sum: &rig::report::Summary| {
        let p = &sum.points[0];
        (
            p.methods[0].truth_position_mm.unwrap().rms,
            p.bound_rms_mm.unwrap(),
        )
    };
    let ((rms_s, bound_s), (rms_r, bound_r)) = (rms(&selected), rms(&random));
    println!(
        "selected: RMS {rms_s:.5} mm, bound {bound_s:.5}; random: RMS {rms_r:.5}, bound {bound_r:.5}"
    );
    assert!(
        (rms_s / bound_s - 1.0).abs() <= 0.1,
        "RMS/bound {}",
        rms_s / bound_s
    );
    assert!(rms_s < rms_r);
    // The scenario's bound is the selection's over its tests.
    assert!((bound_s / (sel.predicted.tests_m * 1e3) - 1.0).abs() < 1e-6);
}

#[test]
fn candidates_come_from_a_grid_or_a_file_and_bad_requests_are_refused() {
    let set = arm();
    let s = &set.points[0];
    // A grid of 3 values per joint: 729 candidates.
    let grid = select(s, &spec(20, Criterion::Heldout, Source::Grid(3))).unwrap();
    assert_eq!(grid.candidates.configurations.len(), 729);
    assert!(grid.predicted.check_m < grid.random.median_m);
    // A file: the selection's own program, read back (waypoint rows and tests included).
    let sel = chosen_alone(s, 20, Criterion::Heldout);
    let dir = tempfile::tempdir().unwrap();
    as_written(&set, &sel, dir.path());
    let file = dir.path().join("sel/plan.csv");
    let again = select(
        s,
        &alone(20, Criterion::Heldout, Source::File(file.clone())),
    )
    .unwrap();
    // 20 calibration and 19 test rows; choosing 20 of them picks the calibration ones back.
    assert_eq!(again.candidates.configurations.len(), 39);
    // Too few to determine the model's 27 directions at 3 rows each.
    let e = select(s, &spec(5, Criterion::Heldout, Source::Random(1000)))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("fewer than the 27 directions") && e.contains("choose at least 9"),
        "{e}"
    );
    let e = select(s, &spec(40, Criterion::Heldout, Source::File(file.clone())))
        .unwrap_err()
        .to_string();
    assert!(e.contains("40 of 39 candidates"), "{e}");
    let e = select(s, &spec(20, Criterion::D, Source::Grid(6)))
        .unwrap_err()
        .to_string();
    assert!(e.contains("at most 20000"), "{e}");
    // Fewer candidates than asked for: said before any information is formed.
    let names = "shoulder_pan,shoulder_lift,elbow,wrist_1,wrist_2,wrist_3";
    std::fs::write(&file, format!("{names}\n0,-1,1,0,1,0\n")).unwrap();
    let e = select(s, &alone(20, Criterion::D, Source::File(file.clone())))
        .unwrap_err()
        .to_string();
    assert!(e.contains("20 of 1 candidates cannot be chosen"), "{e}");
    // A value too large to show in degrees, shown as given.
    std::fs::write(&file, format!("{names}\n1e308,0,0,0,0,0\n")).unwrap();
    let e = select(s, &alone(20, Criterion::D, Source::File(file.clone())))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("line 2: joint 'shoulder_pan' at 1e308 (SI) is outside its limits"),
        "{e}"
    );
    std::fs::write(&file, "group,shoulder_pan\npose,0\n").unwrap();
    let e = select(s, &spec(20, Criterion::D, Source::File(file.clone())))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("plan.csv") && e.contains("not shoulder_lift"),
        "{e}"
    );
}

#[test]
fn rig_design_select_writes_the_program_and_refuses_what_it_cannot_do() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = common::crate_path("scenarios/arm6_design.toml");
    let scenario = scenario.to_str().unwrap();
    // rig design on the scenario with `args` after it.
    let design = |args: &[&str]| {
        let mut all = vec!["design", scenario];
        all.extend_from_slice(args);
        common::run_rig(dir.path(), &all)
    };
    let select = ["--select", "20", "--candidates-random", "300"];
    let (ok, out, err) = design(&[&select[..], &["--target-mm", "0.01", "--out", "sel"]].concat());
    assert!(ok, "{err}");
    assert!(
        out.contains("20 of 300 candidates selected by the held-out error criterion"),
        "{out}"
    );
    assert!(out.contains("recommended:"), "{out}");
    for f in [
        "plan.csv",
        "plan.toml",
        "bound_vs_n.csv",
        "bound_vs_n.svg",
        "selection.json",
        "rig-report.json",
    ] {
        assert!(dir.path().join("sel").join(f).is_file(), "{f}");
    }
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("sel/selection.json")).unwrap(),
    )
    .unwrap();
    let rec = &json["recommendation"];
    assert!(
        rec["reached"].as_bool().unwrap() && rec["check_m"].as_f64().unwrap() <= 1e-5,
        "{rec}"
    );
    // A second run replaces the selection; a design report is not replaced by it.
    let (ok, _, err) = design(&[&select[..], &["--out", "sel"]].concat());
    assert!(ok, "{err}");
    for (args, wanted) in [
        (vec!["--confirm", "3"], "--confirm needs --target-mm"),
        (
            vec![
                "--select",
                "20",
                "--candidates-grid",
                "3",
                "--candidates-random",
                "9",
            ],
            "cannot be used with",
        ),
        (vec!["--criterion", "d"], "--select"),
        (vec!["--select", "5", "--out", "five"], "choose at least 9"),
    ] {
        let (ok, _, err) = design(&args);
        assert!(!ok && err.contains(wanted), "{args:?}: {err}");
    }
    assert!(!dir.path().join("five").exists());
}

#[test]
fn a_selection_for_the_compensated_method_weighs_its_terms() {
    let text = std::fs::read_to_string(common::crate_path("scenarios/noisy.toml")).unwrap();
    let set = common::scenario(&text, "scenarios/noisy.toml");
    let s = &set.points[0];
    let named = vec![
        rig::identify::compensated::NamedTerm::Stiffness(3),
        rig::identify::compensated::NamedTerm::Backlash(3),
    ];
    let for_compensated = SelectSpec {
        model: rig::experiment::select::ModelFor::Compensated { named: Some(named) },
        ..spec(40, Criterion::Heldout, Source::Random(400))
    };
    let sel = select(s, &for_compensated).unwrap();
    assert_eq!(sel.terms, ["tilt stiffness", "tilt backlash"]);
    // The head's plates at 0.1 px: the choice predicts less than the median random choice, and
    // the geometric model's choice predicts less than the compensated method's.
    println!(
        "compensated: {:?} against random {:?}",
        sel.predicted, sel.random
    );
    assert!(sel.predicted.check_m < sel.random.median_m);
    let geometric = select(s, &alone(40, Criterion::Heldout, Source::Random(400))).unwrap();
    assert!(geometric.terms.is_empty());
    assert!(geometric.predicted.check_m < sel.predicted.check_m);
}

#[test]
fn where_the_robot_works_in_part_of_its_range_the_held_out_criterion_beats_the_determinant() {
    // The arm calibrated from candidates within 80 % of its limits, used within the central 40 %.
    let text = std::fs::read_to_string(common::crate_path("scenarios/arm6_design.toml")).unwrap();
    let text = common::edited(
        &text,
        &[("poses = 20\n", "poses = 20\ntest_range_fraction = 0.4\n")],
    );
    let set = common::scenario(&text, "scenarios/arm6_design.toml");
    let s = &set.points[0];
    let heldout = chosen_alone(s, 20, Criterion::Heldout).predicted.check_m;
    let d = chosen_alone(s, 20, Criterion::D).predicted.check_m;
    println!(
        "working space 40 %: held-out {:.2} µm, D-optimal {:.2} µm",
        heldout * 1e6,
        d * 1e6
    );
    assert!(heldout < 0.9 * d, "held-out {heldout}, D-optimal {d}");
}

#[test]
fn file_candidates_beyond_the_reach_of_their_approach_are_left_out_and_said() {
    // The head approached unidirectionally: a candidate at pan's lower limit has its waypoint
    // below the limit.
    let path = "scenarios/regression/unidirectional_lowers_measured.toml";
    let text = std::fs::read_to_string(common::crate_path(path)).unwrap();
    let set = common::scenario(&text, path);
    let s = &set.points[0];
    let drawn = rig::experiment::select::candidates::candidates(s, &Source::Random(30)).unwrap();
    let robot = &s.robot;
    let mut csv = robot.movable_names().join(",") + "\n";
    let mut rows = drawn.configurations.clone();
    let mut at_limit = rows[0].clone();
    at_limit[2] = robot.movable(2).range().lower;
    rows.push(at_limit);
    for q in &rows {
        csv += &(q
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(",")
            + "\n");
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("candidates.csv");
    std::fs::write(&file, csv).unwrap();
    let read = rig::experiment::select::candidates::candidates(s, &Source::File(file)).unwrap();
    assert_eq!((read.considered, read.configurations.len()), (31, 30));
    assert_eq!(read.configurations, drawn.configurations);
    let why = read.left_out.unwrap();
    assert!(
        why.contains("1 within a pre-travel of a joint's limit"),
        "{why}"
    );
}

//! The compensated method against data whose non-geometric error is exactly its model: servo
//! compliance on the nominal gravity loads and backlash on the load's or the trailing side.

use crate::common;
use rig::experiment::synth::{SynthSpec, synthesize};
use rig::identify::compensated::{self, Term, TermBound, Unidentifiable, compensated_method};
use rig::identify::refine::refined_method;
use rig::measure::measurement::{Group, MeasurementSet};
use rig::model::loads::{STANDARD_GRAVITY, static_loads};
use rig::model::robot::ApproachSide;
use rig::score::against_truth;

use crate::common::robot;

/// True compliance (rad/N·m, m/N) and backlash (rad, m) per joint of the head, and the friction
/// below which a joint trails its last move.
pub(crate) const COMPLIANCE: [f64; 6] = [0.0, 0.0, 0.0, 1.0 / 600.0, 1.0 / 150.0, 1.0 / 150.0];
const BACKLASH: [f64; 6] = [1e-5, 1e-5, 8.7e-4, 8.7e-4, 8.7e-4, 8.7e-4];
const FRICTION: f64 = 0.03;

/// A head data set (0.1 µm noise, earlier joints moving) whose points are moved as the joints'
/// compliance and backlash move them; every sample approached alternately from below and above.
fn compliant_data(with_approach: bool) -> (rig::experiment::synth::SynthProblem, MeasurementSet) {
    compliant_data_with(with_approach, 1e-7)
}

/// [`compliant_data`] at `noise_m` per coordinate.
fn compliant_data_with(
    with_approach: bool,
    noise_m: f64,
) -> (rig::experiment::synth::SynthProblem, MeasurementSet) {
    let head = robot("iis_head");
    let spec = SynthSpec {
        noise_m,
        move_earlier_joints: true,
        ..SynthSpec::default()
    };
    let problem = synthesize(&head, &spec).unwrap();
    let mut data = problem.data.clone();
    for s in &mut data.samples {
        let loads = static_loads(&head, &s.q, STANDARD_GRAVITY);
        let approach = deflect(&problem, &head, s, &loads);
        s.approach = with_approach.then_some(approach);
    }
    (problem, data)
}

/// Moves sample `s`'s points as the joints' compliance ([`COMPLIANCE`], under `loads`) and
/// backlash ([`BACKLASH`], on the load's side above [`FRICTION`], else trailing the approach)
/// move them on `problem`'s truth, each joint approached from below at even sample numbers and
/// from above at odd ones; the approach.
pub(crate) fn deflect(
    problem: &rig::experiment::synth::SynthProblem,
    head: &rig::model::robot::Robot,
    s: &mut rig::measure::measurement::Sample,
    loads: &[f64],
) -> Vec<ApproachSide> {
    let side = if s.id.is_multiple_of(2) {
        ApproachSide::FromBelow
    } else {
        ApproachSide::FromAbove
    };
    let approach = vec![side; head.dof()];
    let link_side: Vec<f64> = (0..head.dof())
        .map(|m| {
            let side = if loads[m].abs() > FRICTION {
                loads[m].signum()
            } else {
                -approach[m].sign()
            };
            s.q[m] + COMPLIANCE[m] * loads[m] + BACKLASH[m] * side
        })
        .collect();
    let at_q = problem.truth_model.end_points(&s.q);
    let moved = problem.truth_model.end_points(&link_side);
    for p in &mut s.points {
        let e = (problem.truth_model)
            .end_index(&head.link(p.end).name)
            .unwrap();
        p.point_in_world += moved[e] - at_q[e];
    }
    approach
}

fn test_configs(data: &MeasurementSet) -> Vec<Vec<f64>> {
    data.group(Group::Test).map(|s| s.q.clone()).collect()
}

#[test]
fn the_compensated_method_recovers_injected_compliance_and_backlash() {
    let head = robot("iis_head");
    let (problem, data) = compliant_data(true);
    let (id, report) = compensated_method(&head, &data).unwrap();
    let c = id.compensation.as_ref().unwrap();
    for (m, j) in c.joints.iter().enumerate() {
        // Backlash: every joint is seen on both sides; within 2 % of the truth.
        let b = j
            .backlash
            .value()
            .unwrap_or_else(|| panic!("{}: {:?}", j.joint, j.backlash));
        assert!(
            (b - BACKLASH[m]).abs() <= 0.02 * BACKLASH[m],
            "{} backlash {b} vs {}",
            j.joint,
            BACKLASH[m]
        );
        if m == 3 {
            // The tilt's stiffness within 2 % of the truth.
            let k = j.stiffness().unwrap();
            assert!(
                (k - 600.0).abs() <= 0.02 * 600.0,
                "tilt stiffness {k} vs 600"
            );
        } else if COMPLIANCE[m] > 0.0 {
            // The vergence compliance is nearly one with the mounts' bending about their x axes
            // in this plan (its standard error is a quarter of it even at 0.1 µm noise): the
            // error is within three of the standard errors the method reports.
            let Term::Identified {
                value,
                standard_error,
            } = j.compliance
            else {
                panic!("{}: {:?}", j.joint, j.compliance)
            };
            assert!(
                (value - COMPLIANCE[m]).abs() <= 3.0 * standard_error,
                "{} compliance {value} ± {standard_error} vs {}",
                j.joint,
                COMPLIANCE[m]
            );
        } else {
            // The table and pan carry no gravity load about their axes: never fitted.
            assert!(
                matches!(
                    &j.compliance,
                    Term::NotIdentifiable {
                        reason: Unidentifiable::NoLoad
                    }
                ),
                "{}: {:?}",
                j.joint,
                j.compliance
            );
        }
    }
    // The model explains the data to its noise, and the geometry is the truth's to a few µm.
    assert!(report.chi2 / report.dof as f64 <= 1.5, "{report:?}");
    let configs = test_configs(&data);
    let compensated = against_truth(&id.model, &problem.truth_model, &configs);
    assert!(
        compensated.position.max_m <= 5e-6,
        "{:?}",
        compensated.position
    );
    // The plain refinement cannot hold the same error: it is left with a hundred times more.
    let (plain, _) = refined_method(&head, &data).unwrap();
    let refined = against_truth(&plain.model, &problem.truth_model, &configs);
    assert!(
        refined.position.mean_m >= 100.0 * compensated.position.mean_m,
        "refined {:?} vs compensated {:?}",
        refined.position,
        compensated.position
    );
    // The test points are predicted with the compensation: to the noise.
    let test = rig::score::identification_against_test_points(&id, &head, &data).unwrap();
    assert!(test.position.max_m <= 5e-6, "{:?}", test.position);
}

#[test]
fn a_backlash_no_sample_puts_on_a_known_side_is_reported_not_fitted() {
    // Without approach directions, the unloaded table and pan never show a side of their play.
    let head = robot("iis_head");
    let (_, data) = compliant_data(false);
    let (id, _) = compensated_method(&head, &data).unwrap();
    let c = id.compensation.unwrap();
    for j in &c.joints[..3] {
        match &j.backlash {
            Term::NotIdentifiable {
                reason: Unidentifiable::NoKnownSide,
            } => {}
            other => panic!("{}: fitted without a side: {other:?}", j.joint),
        }
    }
}

#[test]
fn the_compensated_estimates_scatter_as_the_extended_bound_predicts() {
    // 100 data sets at 20 µm noise: the spread of the identified compliance and backlash of
    // the tilt, and of the pan's backlash, against the standard errors the extended bound
    // predicts from the plan and the truth alone (the method is efficient). With 100 trials a
    // standard deviation is known to ±7 % (one sigma): the ratio must lie within [0.8, 1.25].
    let head = robot("iis_head");
    let noise_m = 2e-5;
    let (problem, noisy) = compliant_data_with(true, noise_m);
    // The same points without noise (and the same truth and plan): every trial draws its own.
    let (_, exact) = compliant_data_with(true, 0.0);
    let mut data = noisy.clone();
    let bound = compensated::bound(&problem.truth_model, &head, &noisy, &test_configs(&noisy))
        .expect("the plan determines the extended model");
    let se = |term: &TermBound| match term {
        TermBound::StandardError(se) => *se,
        other => panic!("predicted not identifiable: {other:?}"),
    };
    let predicted = [
        se(&bound.terms.joints[3].compliance),
        se(&bound.terms.joints[3].backlash),
        se(&bound.terms.joints[2].backlash),
    ];
    let truth = [COMPLIANCE[3], BACKLASH[3], BACKLASH[2]];
    let trials = 100;
    let mut estimates = vec![Vec::new(); 3];
    let mut rng = rig::truth::random::rng(7, rig::truth::random::stream::POINT_NOISE);
    for trial in 1..=trials {
        for (s, e) in data.samples.iter_mut().zip(&exact.samples) {
            for (p, q) in s.points.iter_mut().zip(&e.points) {
                p.point_in_world = q.point_in_world
                    + noise_m
                        * nalgebra::Vector3::from_fn(|_, _| rig::truth::random::normal(&mut rng));
            }
        }
        let (id, _) = compensated_method(&head, &data).unwrap();
        let c = id.compensation.unwrap();
        for (k, term) in [
            &c.joints[3].compliance,
            &c.joints[3].backlash,
            &c.joints[2].backlash,
        ]
        .into_iter()
        .enumerate()
        {
            estimates[k].push(
                term.value()
                    .unwrap_or_else(|| panic!("trial {trial}: {term:?}")),
            );
        }
    }
    for k in 0..3 {
        let n = estimates[k].len() as f64;
        let mean = estimates[k].iter().sum::<f64>() / n;
        let sd = (estimates[k].iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let ratio = sd / predicted[k];
        assert!(
            (0.8..=1.25).contains(&ratio),
            "quantity {k}: spread {sd:.3e} against the bound's {:.3e} (ratio {ratio:.2})",
            predicted[k]
        );
        // Unbiased: the mean within four standard errors of the mean of the truth.
        assert!(
            (mean - truth[k]).abs() <= 4.0 * sd / n.sqrt(),
            "quantity {k}: mean {mean:.4e} against the truth {:.4e} (spread {sd:.3e})",
            truth[k]
        );
    }
}

/// A short run of the realistic head with the compensated method on a bidirectional plan.
const SHORT_COMPENSATED: &str = "robot = \"ROBOT\"\nseed = 13\ntrials = 2\n\
    methods = [\"refined\", \"compensated\"]\n[nongeometric]\npreset = \"realistic\"\n\
    [camera]\nmodel = \"gaussian\"\nnoise_px = 0.1\n[plan]\nsamples_per_joint = 20\n\
    test_configurations = 19\napproach = \"bidirectional\"\nmove_earlier_joints = true\n\
    [plan.joints.pan]\nrange_deg = 45\n";

#[test]
fn the_scenario_report_lists_every_identified_stiffness_and_backlash_against_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let text = SHORT_COMPENSATED.replace("ROBOT", &crate::common::head_urdf());
    std::fs::write(dir.path().join("short.toml"), text).unwrap();
    let (ok, stdout, stderr) =
        crate::common::run_rig(dir.path(), &["scenario", "short.toml", "--out", "out"]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(stdout.contains("nongeometric.csv"), "{stdout}");
    let mut reader = csv::Reader::from_path(dir.path().join("out/nongeometric.csv")).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        header,
        [
            "trial",
            "method",
            "joint_or_link",
            "quantity",
            "unit",
            "true",
            "identified",
            "standard_error",
            "relative_error",
            "not_identifiable_because"
        ]
    );
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    // 2 trials × (6 joints × 2 quantities + 2 mounts × 3 axes), the compensated method only.
    assert_eq!(rows.len(), 2 * 18, "{rows:?}");
    for r in &rows {
        assert_eq!(&r[1], "compensated");
        let number = |i: usize| r[i].parse::<f64>().ok().filter(|v| v.is_finite());
        // Identified (value, standard error and relative error) or a reason, never both.
        match number(6) {
            Some(value) => {
                assert!(number(7).is_some_and(|se| se > 0.0), "{r:?}");
                let truth = number(5).unwrap();
                let relative = number(8).unwrap();
                assert!(
                    (relative - ((value - truth) / truth).abs()).abs() <= 1e-9 * relative.max(1.0),
                    "{r:?}"
                );
                assert!(r[9].is_empty(), "{r:?}");
            }
            None => assert!(!r[9].is_empty() && r[7].is_empty(), "{r:?}"),
        }
    }
    // The preset's truth, in the units the rows name; the pan's play seen on both sides is
    // identified to within 20 % in both trials.
    let pan: Vec<_> = rows
        .iter()
        .filter(|r| &r[2] == "pan" && &r[3] == "backlash")
        .collect();
    assert_eq!(pan.len(), 2);
    for r in pan {
        assert_eq!((&r[4], &r[5]), ("deg", "0.05"), "{r:?}");
        assert!(r[8].parse::<f64>().unwrap() <= 0.2, "{r:?}");
    }
    let tilt = rows
        .iter()
        .find(|r| &r[2] == "tilt" && &r[3] == "stiffness")
        .unwrap();
    assert_eq!((&tilt[4], &tilt[5]), ("N·m/rad", "600"), "{tilt:?}");
}

#[test]
fn a_rigid_truth_is_scored_as_rigid_not_as_a_stiffness_missed_by_100_percent() {
    // The ideal preset keeps every joint rigid (1e15 N·m/rad in the simulation): the
    // compensated method's stiffnesses have no true value to be a relative error of; the
    // backlash has one (0), without a relative error either.
    let text = SHORT_COMPENSATED
        .replace("ROBOT", "../urdf/iis_head.urdf")
        .replace("preset = \"realistic\"", "preset = \"ideal\"");
    let set = crate::common::scenario(&text, "scenarios/short.toml");
    let (_, summary) = crate::common::run_and_summarise(&set, 2);
    let compensated = &summary.points[0].methods[1];
    assert_eq!(compensated.method, "compensated");
    let stiffnesses: Vec<_> = (compensated.nongeometric.iter())
        .filter(|q| q.quantity == "stiffness")
        .collect();
    assert_eq!(stiffnesses.len(), 6 + 2 * 3, "{stiffnesses:?}");
    for q in stiffnesses {
        assert_eq!((q.truth, q.mean_relative_error), (None, None), "{q:?}");
    }
    for q in compensated
        .nongeometric
        .iter()
        .filter(|q| q.quantity == "backlash")
    {
        assert_eq!((q.truth, q.mean_relative_error), (Some(0.0), None), "{q:?}");
    }
}

#[test]
fn rig_design_predicts_what_a_plan_tells_of_each_stiffness_and_backlash() {
    let text = SHORT_COMPENSATED.replace("ROBOT", "../urdf/iis_head.urdf");
    let set = crate::common::scenario(&text, "scenarios/short.toml");
    let s = &set.points[0];
    let rows = rig::experiment::design::predict_nongeometric(s, &s.plan);
    assert_eq!(rows.len(), 18, "{rows:?}");
    let find = |name: &str, quantity: &str| {
        rows.iter()
            .find(|q| q.name == name && q.quantity == quantity)
            .unwrap_or_else(|| panic!("{name} {quantity}: {rows:?}"))
    };
    // No gravity load about the pan's vertical axis: its stiffness is never identifiable.
    let pan = find("pan", "stiffness");
    assert!(
        pan.standard_error.is_none()
            && pan
                .reason
                .as_deref()
                .is_some_and(|r| r.contains("no gravity load")),
        "{pan:?}"
    );
    // The pan's play, seen on both sides of it, is well determined: a relative standard
    // error of a few per cent (0.1 px, M = 20).
    let play = find("pan", "backlash");
    assert_eq!(play.truth, Some(0.05f64.to_radians()));
    let relative = play.relative_standard_error.unwrap();
    assert!((0.01..0.1).contains(&relative), "{play:?}");
    // The plan's prediction matches what one of its trials reports as its standard error
    // (the fit's covariance at the estimate): within 20 %.
    let run = crate::common::run(&set, 1);
    let reported = run.trials[0].methods[1]
        .result
        .as_ref()
        .unwrap()
        .nongeometric
        .iter()
        .find(|q| q.name == "pan" && q.quantity == "backlash")
        .and_then(|q| q.standard_error)
        .unwrap();
    let ratio = reported / play.standard_error.unwrap();
    assert!(
        (0.8..1.25).contains(&ratio),
        "reported {reported:e}, predicted {play:?}"
    );
    // Without the compensated method, the design predicts nothing of them.
    let mut plain = s.clone();
    plain.methods.retain(|m| m.name() != "compensated");
    assert!(rig::experiment::design::predict_nongeometric(&plain, &plain.plan).is_empty());
    assert_eq!(
        rig::experiment::design::predict(&plain, &plain.plan).compensated_rms_m,
        None
    );
}

/// A first axis the true robot leans: the shipped UR5 (`scenarios/ur5_tracker.toml`, 4 trials)
/// with every joint origin turned by 1.5° and no other geometric error, servo sag from the
/// derived physics. The trial's data state gravity in the measurement frame (the scenario's
/// placement), and the compensated method takes its loads on the identified geometry under it,
/// so the lean's load on the vertical first axis is modelled: its held-out RMS within 1.5 times
/// its extended bound. With the loads on the nominal robot, gravity along its root's −z, it
/// was 1.88 times.
#[test]
fn a_leaning_first_axis_is_loaded_as_the_true_robot_is() {
    let path = crate::common::crate_path("scenarios/ur5_tracker.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replacen("trials = 20", "trials = 4", 1)
        + "\n[truth]\norigin_mm = 0.0\norigin_deg = 1.5\naxis_deg = 0.0\nencoder_deg = 0.0\n";
    let set = rig::experiment::scenario::parse(&text, &path).unwrap();
    let (result, summary) = crate::common::run_and_summarise(&set, 2);
    let s = &set.points[0];
    let down = s.world_from_root.rotation * nalgebra::Vector3::new(0.0, 0.0, -9.81);
    for t in &result.trials {
        let stated = t.data.gravity_in_world.unwrap();
        assert!((stated - down).norm() < 1e-12, "{stated} {down}");
    }
    let (id, _) = compensated_method(&s.robot, &result.trials[0].data).unwrap();
    let compensation = id.compensation.unwrap();
    assert_eq!(
        compensation.gravity_in_world_mps2,
        result.trials[0].data.gravity_in_world
    );
    let p = &summary.points[0];
    let c = p
        .methods
        .iter()
        .find(|m| m.method == "compensated")
        .unwrap();
    assert_eq!(c.trials_ok, 4, "{:?}", c.failures);
    let rms = c.truth_position_mm.as_ref().unwrap().rms;
    let bound = p.bound_compensated_rms_mm.unwrap();
    assert!(rms <= 1.5 * bound, "{rms} mm against {bound} mm");
}

#[test]
fn the_compensated_inverse_meets_its_targets_under_the_sag_and_differs_from_the_geometrys() {
    // One trial of arm6_tracker.toml (realistic servo sag): the compensated model's inverse
    // brings its own prediction to the targets within 1e-12 m (1e-9 mm), with commands that
    // differ from the geometric inverse's by the sag.
    let text = std::fs::read_to_string(common::crate_path("scenarios/arm6_tracker.toml"))
        .unwrap()
        .replace("trials = 20", "trials = 1");
    let set = common::scenario(&text, "scenarios/arm6_tracker.toml");
    let run = common::run(&set, 1);
    let (data, robot) = (&run.trials[0].data, &set.points[0].robot);
    let (id, _) = rig::identify::compensated::compensated_method(robot, data).unwrap();
    let compensation = id.compensation.as_ref().unwrap();
    let ranges: Vec<_> = (0..robot.dof()).map(|m| robot.movable(m).range()).collect();
    let at = |q: &[f64], s: &rig::measure::measurement::Sample| {
        let one = MeasurementSet {
            samples: vec![rig::measure::measurement::Sample {
                q: q.to_vec(),
                ..s.clone()
            }],
            gravity_in_world: data.gravity_in_world,
            coupled_joints: Vec::new(),
        };
        compensation
            .predict(&id.model, robot, &one)
            .unwrap()
            .remove(0)
    };
    let (mut worst, mut moved) = (0.0f64, 0.0f64);
    for s in data.group(Group::Test).take(5) {
        let targets: Vec<rig::model::inverse::PointTarget> = (at(&s.q, s).into_iter().enumerate())
            .map(|(end, point)| rig::model::inverse::PointTarget::at(end, point))
            .collect();
        let start: Vec<f64> = s.q.iter().map(|v| v + 0.05).collect();
        let q = compensation
            .inverse(
                &id.model,
                robot,
                &ranges,
                &targets,
                &start,
                s.approach.as_deref(),
            )
            .unwrap();
        for (t, p) in targets.iter().zip(at(&q, s)) {
            worst = worst.max((p - t.point).norm());
        }
        // The geometry's commands for the same points miss them under the sag.
        let geometric = rig::model::inverse::inverse(&id.model, &ranges, &targets, &start).unwrap();
        for (t, p) in targets.iter().zip(at(&geometric, s)) {
            moved = moved.max((p - t.point).norm());
        }
    }
    assert!(worst < 1e-12, "the compensated inverse misses by {worst} m");
    assert!(
        moved > 1e-5,
        "the geometry's commands miss by {moved} m under the sag"
    );
}

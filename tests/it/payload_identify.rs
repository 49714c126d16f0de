//! Payloads in identification (`plan.payloads_kg`, the `payload_*` columns): the compensated
//! method takes each sample's payload into its loads, so that the same configurations measured
//! under several known masses tell a servo's compliance from the geometry it mimics.

use nalgebra::Vector3;

use rig::experiment::synth::{SynthSpec, synthesize};
use rig::identify::compensated::{self, Term, TermBound, compensated_method};
use rig::measure::measurement::{Group, MeasurementSet};
use rig::model::loads::{STANDARD_GRAVITY, static_loads};
use rig::model::payload::{Payload, attach};

use crate::common;

/// The payloads: on the left plate, 30 mm out along its normal.
fn payload(mass_kg: f64) -> Option<Payload> {
    (mass_kg > 0.0).then(|| Payload {
        link: "plate_left".into(),
        mass_kg,
        link_from_mass: Vector3::new(0.0, 0.0, 0.03),
        box_m: None,
    })
}

/// A head data set (`noise_m` per coordinate, 10 samples per joint, earlier joints moving,
/// alternate approach sides)
/// whose every calibration configuration is measured under each of `masses_kg`, the points
/// moved as the joints' compliance (under the load with the payload) and backlash move them;
/// the test configurations unloaded.
fn loaded_head(
    masses_kg: &[f64],
    noise_m: f64,
) -> (rig::experiment::synth::SynthProblem, MeasurementSet) {
    let head = common::robot("iis_head");
    let spec = SynthSpec {
        noise_m,
        move_earlier_joints: true,
        samples_per_joint: 10,
        ..SynthSpec::default()
    };
    let problem = synthesize(&head, &spec).unwrap();
    let stride = problem.data.samples.iter().map(|s| s.id + 1).max().unwrap();
    let mut data = MeasurementSet {
        samples: Vec::new(),
        ..problem.data.clone()
    };
    for (k, &mass) in masses_kg.iter().enumerate() {
        for s in problem
            .data
            .samples
            .iter()
            .filter(|s| s.group != Group::Test)
        {
            let mut s = s.clone();
            s.id += k as u64 * stride;
            s.payload = payload(mass);
            data.samples.push(s);
        }
    }
    data.samples
        .extend(problem.data.group(Group::Test).cloned());
    for s in &mut data.samples {
        let loads = match &s.payload {
            Some(p) => static_loads(&attach(&head, p).unwrap().0, &s.q, STANDARD_GRAVITY),
            None => static_loads(&head, &s.q, STANDARD_GRAVITY),
        };
        s.approach = Some(crate::compensated::deflect(&problem, &head, s, &loads));
    }
    (problem, data)
}

fn tilt_stiffness(data: &MeasurementSet) -> Term {
    let head = common::robot("iis_head");
    let (id, _) = compensated_method(&head, data).unwrap();
    id.compensation.unwrap().joints[3].compliance.clone()
}

#[test]
fn noise_free_payloads_give_the_tilts_stiffness_exactly() {
    let (_, data) = loaded_head(&[0.0, 1.0, 2.0], 0.0);
    let Term::Identified { value, .. } = tilt_stiffness(&data) else {
        panic!("the tilt's compliance is not identified with payloads")
    };
    let relative = (1.0 / value - 600.0).abs() / 600.0;
    assert!(
        relative <= 1e-6,
        "tilt stiffness {} N·m/rad against 600 ({relative:.1e})",
        1.0 / value
    );
}

/// The extended bound's standard error of the tilt's compliance for `data` (rad/N·m).
fn predicted_tilt_se(problem: &rig::experiment::synth::SynthProblem, data: &MeasurementSet) -> f64 {
    let head = common::robot("iis_head");
    let tests: Vec<Vec<f64>> = data.group(Group::Test).map(|s| s.q.clone()).collect();
    let bound = compensated::bound(&problem.truth_model, &head, data, &tests)
        .expect("the plan determines the extended model");
    match bound.terms.joints[3].compliance {
        TermBound::StandardError(se) => se,
        ref other => panic!("predicted not identifiable: {other:?}"),
    }
}

#[test]
fn with_payloads_the_tilts_stiffness_scatters_as_the_extended_bound_predicts() {
    // 100 data sets at 20 µm noise under 0, 1 and 2 kg: the spread of the tilt's identified
    // compliance against the standard error the extended bound predicts from the plan and the
    // truth alone. With 100 trials a standard deviation is known to ±7 % (one sigma): the ratio
    // must lie within [0.8, 1.25]. The payloads shrink the predicted error several-fold
    // against the same configurations measured unloaded three times over.
    let noise_m = 2e-5;
    let masses = [0.0, 1.0, 2.0];
    let (problem, noisy) = loaded_head(&masses, noise_m);
    let (_, exact) = loaded_head(&masses, 0.0);
    let predicted = predicted_tilt_se(&problem, &noisy);
    let (_, unloaded) = loaded_head(&[0.0; 3], noise_m);
    let unloaded_se = predicted_tilt_se(&problem, &unloaded);
    println!(
        "tilt compliance: predicted standard error {:.2} % with payloads, {:.2} % unloaded",
        100.0 * predicted / crate::compensated::COMPLIANCE[3],
        100.0 * unloaded_se / crate::compensated::COMPLIANCE[3]
    );
    assert!(
        predicted <= 0.25 * unloaded_se,
        "{predicted:.3e} vs {unloaded_se:.3e}"
    );
    let mut data = noisy.clone();
    let mut rng = rig::truth::random::rng(11, rig::truth::random::stream::POINT_NOISE);
    let mut estimates = Vec::new();
    for trial in 1..=100 {
        for (s, e) in data.samples.iter_mut().zip(&exact.samples) {
            for (p, q) in s.points.iter_mut().zip(&e.points) {
                p.point_in_world = q.point_in_world
                    + noise_m * Vector3::from_fn(|_, _| rig::truth::random::normal(&mut rng));
            }
        }
        let term = tilt_stiffness(&data);
        estimates.push(
            term.value()
                .unwrap_or_else(|| panic!("trial {trial}: {term:?}")),
        );
    }
    let n = estimates.len() as f64;
    let mean = estimates.iter().sum::<f64>() / n;
    let sd = (estimates.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let ratio = sd / predicted;
    println!("spread {sd:.3e} against the bound's {predicted:.3e} (ratio {ratio:.3})");
    assert!((0.8..=1.25).contains(&ratio), "ratio {ratio:.3}");
    assert!(
        (mean - crate::compensated::COMPLIANCE[3]).abs() <= 4.0 * sd / n.sqrt(),
        "mean {mean:.4e} against the truth {:.4e}",
        crate::compensated::COMPLIANCE[3]
    );
}

/// A one-row head file with `extra_header` and `extra_row` after the point columns.
fn head_file(extra_header: &str, rows: &[&str]) -> String {
    let mut text = format!(
        "group,sample,end,table_x,table_y,pan,tilt,verge_left,verge_right,x,y,z{extra_header}\n"
    );
    for (k, extra) in rows.iter().enumerate() {
        let end = ["plate_left", "plate_right"][k % 2];
        text += &format!("pose,0,{end},0,0,0,0,0,0,0.1,0.2,1.0{extra}\n");
    }
    text
}

#[test]
fn a_measurement_file_carries_each_samples_payload_and_refuses_a_bad_one() {
    let head = common::robot("iis_head");
    let (_, data) = loaded_head(&[0.0, 1.5], 1e-6);
    let mut written = Vec::new();
    data.write_csv(&mut written, &head).unwrap();
    let text = String::from_utf8(written).unwrap();
    assert!(
        (text.lines().next().unwrap())
            .contains(",payload_kg,payload_link,payload_x_m,payload_y_m,payload_z_m"),
        "{}",
        text.lines().next().unwrap()
    );
    let back = MeasurementSet::from_reader(text.as_bytes(), "loaded.csv", &head).unwrap();
    assert_eq!(back.samples.len(), data.samples.len());
    for (a, b) in back.samples.iter().zip(&data.samples) {
        assert_eq!(a.payload, b.payload, "sample {} of {:?}", b.id, b.group);
    }
    assert_eq!(
        (back.samples.iter())
            .filter(|s| s.payload.as_ref().is_some_and(|p| p.mass_kg == 1.5))
            .count(),
        data.samples
            .iter()
            .filter(|s| s.group != Group::Test)
            .count()
            / 2
    );
    // The offset in mm, and 0 kg as unloaded whatever the link cell holds.
    let read = |text: &str| MeasurementSet::from_reader(text.as_bytes(), "p.csv", &head);
    let set = read(&head_file(
        ",payload_kg,payload_link,payload_x_mm,payload_y_mm,payload_z_mm",
        &[",2,plate_left,0,0,30", ",2,plate_left,0,0,30"],
    ))
    .unwrap();
    let p = set.samples[0].payload.as_ref().unwrap();
    assert_eq!((p.link.as_str(), p.mass_kg), ("plate_left", 2.0));
    assert!((p.link_from_mass - Vector3::new(0.0, 0.0, 0.03)).norm() < 1e-15);
    let set = read(&head_file(",payload_kg,payload_link", &[",0,"])).unwrap();
    assert!(set.samples[0].payload.is_none());
    for (header, rows, wanted) in [
        (
            ",payload_kg",
            vec![",2"],
            "header: column 'payload_kg' needs 'payload_link'",
        ),
        (",payload_link", vec![",tilt_link"], "need 'payload_kg'"),
        (
            ",payload_kg,payload_link,payload_x_mm",
            vec![",2,plate_left,1"],
            "needs all three columns payload_x, payload_y, payload_z",
        ),
        (
            ",payload_kg,payload_link",
            vec![",2,nope"],
            "line 2: column 'payload_link': 'nope' is not a link of 'iis_head'",
        ),
        (
            ",payload_kg,payload_link",
            vec![",-1,plate_left"],
            "line 2: column 'payload_kg' must be within 0 and",
        ),
        (
            ",payload_kg,payload_link",
            vec![",inf,plate_left"],
            "line 2: column 'payload_kg' is not finite",
        ),
        (
            ",payload_kg,payload_link",
            vec![",2,plate_left", ",3,plate_left"],
            "line 3: sample 0 of group 'pose' has another payload_kg than on line 2",
        ),
    ] {
        let e = read(&head_file(header, &rows)).unwrap_err().to_string();
        assert!(e.contains(wanted), "{header}: {e}");
    }
}

/// The realistic head measured under `payloads` (TOML), `trials` trials, the compensated method.
fn head_scenario(payloads: &str, trials: usize) -> String {
    format!(
        "robot = \"../urdf/iis_head.urdf\"\nseed = 3\ntrials = {trials}\n\
         methods = [\"refined\", \"compensated\"]\n[nongeometric]\npreset = \"realistic\"\n\
         [camera]\nmodel = \"gaussian\"\nnoise_px = 0.1\n[plan]\nsamples_per_joint = 20\n\
         test_configurations = 19\n{payloads}\n[plan.joints.pan]\nrange_deg = 45\n"
    )
}

#[test]
fn a_plan_measures_every_configuration_under_each_payload_and_identifies_the_tilts_stiffness() {
    let set = common::scenario(
        &head_scenario("payloads_kg = [0, 1, 2]", 2),
        "scenarios/payloads.toml",
    );
    let s = &set.points[0];
    let cmds = rig::experiment::runner::commands(s);
    // 6 joints × 20 samples under each of 3 masses, and 19 tests with the unloaded block.
    assert_eq!(cmds.len(), 3 * 120 + 19);
    let blocks = rig::experiment::plan::payload_blocks(&cmds);
    assert_eq!(blocks, vec![0..139, 139..259, 259..379]);
    assert!(cmds[..139].iter().all(|c| c.payload.is_none()));
    let p = cmds[200].payload.as_ref().unwrap();
    assert_eq!((p.link.as_str(), p.mass_kg), ("plate_left", 1.0));
    let (result, _) = common::run_and_summarise(&set, 2);
    let truth = 600.0;
    for t in &result.trials {
        let loaded = t
            .data
            .samples
            .iter()
            .filter(|s| s.payload.is_some())
            .count();
        assert!(loaded >= 230, "trial {}: {loaded} loaded samples", t.trial);
        let compensated = t.methods[1].result.as_ref().unwrap();
        let tilt = (compensated.nongeometric.iter())
            .find(|q| q.name == "tilt" && q.quantity == "stiffness")
            .unwrap();
        let k = tilt.identified.expect("the tilt's stiffness is identified");
        assert_eq!(tilt.truth, Some(truth));
        assert!(
            (k - truth).abs() <= 0.1 * truth,
            "trial {}: tilt stiffness {k} against {truth}",
            t.trial
        );
    }
}

#[test]
fn a_plans_payloads_are_refused_naming_the_key_and_beyond_the_effort_limit_the_joint() {
    let parse = |payloads: &str| {
        rig::experiment::scenario::parse(
            &head_scenario(payloads, 1),
            &common::crate_path("scenarios/payloads.toml"),
        )
        .map(|_| ())
        .unwrap_err()
        .to_string()
    };
    for (payloads, wanted) in [
        (
            "payloads_kg = [0, 40]",
            "plan.payloads_kg: a payload of 40 kg on 'plate_left' loads joint 'tilt' with",
        ),
        ("payloads_kg = [0, 1, 1]", "lists 1 kg twice"),
        ("payloads_kg = [0]", "lists no mass above 0 kg"),
        (
            "payloads_kg = [0, 1]\npayload_link = \"base_link\"",
            "plan.payload_link: a payload on 'base_link' loads no joint at any planned configuration",
        ),
        ("payloads_kg = []", "must list from 1 to 16 masses"),
        ("payloads_kg = [-2]", "masses must be within 0 and"),
        (
            "payloads_kg = [0, 1]\npayload_link = \"nope\"",
            "plan.payload_link: 'nope' is not a link of 'iis_head'",
        ),
        (
            "payload_link = \"plate_left\"",
            "plan.payload_link: places the payloads of plan.payloads_kg",
        ),
        (
            "payloads_kg = [0, 1]\npayload_box_mm = [0.5, 50, 50]",
            "plan.payload_box_mm: each edge must be from 1 to 10000 mm (got 0.5)",
        ),
        (
            "payloads_kg = [0, 1]\npayload_offset_mm = [0, 0, 1e9]",
            "plan.payload_offset_mm: must be within ±10000 mm",
        ),
    ] {
        let e = parse(payloads);
        assert!(e.contains(wanted), "{payloads}: {e}");
    }
    assert!(parse("payloads_kg = [0, 40]").contains("beyond its effort limit of 20 N·m"));
}

#[test]
fn rig_identify_reads_a_trials_payloads_and_says_what_only_they_made_identifiable() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = common::crate_path("urdf/iis_head.urdf");
    let text = head_scenario("payloads_kg = [0, 1, 2]", 1)
        .replace("../urdf/iis_head.urdf", urdf.to_str().unwrap());
    std::fs::write(dir.path().join("loaded.toml"), text).unwrap();
    let (ok, out, err) = common::run_rig(dir.path(), &["scenario", "loaded.toml", "--out", "out"]);
    assert!(ok, "{out}\n{err}");
    // The terms only the payloads made identifiable in the one trial, as the summary lists them.
    let listed =
        "identifiable only with the payloads (the unloaded samples alone leave them out): ";
    let line = (out.lines())
        .find_map(|l| l.trim().strip_prefix(listed))
        .unwrap_or_else(|| panic!("{out}"));
    let terms: Vec<&str> = (line.split(", "))
        .map(|t| t.strip_suffix(" (1/1 trials)").unwrap())
        .collect();
    assert!(!terms.is_empty());
    let summary = std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap();
    assert!(summary.contains("\"by_payloads_trials\": 1"), "{summary}");
    let identify = |data: &str| {
        let urdf = urdf.to_str().unwrap();
        let args = [
            "identify",
            "--urdf",
            urdf,
            "--data",
            data,
            "--method",
            "compensated",
        ];
        common::run_rig(dir.path(), &args)
    };
    let (ok, out, err) = identify("out/data/trial000.csv");
    assert!(ok, "{out}\n{err}");
    // The same terms from the trial's file.
    let said = format!(
        "measured under payloads of 0, 1, 2 kg on 'plate_left'; identifiable only with them (the unloaded samples alone leave them out): {}\n",
        terms.join(", ")
    );
    assert!(out.contains(&said), "{said}\n{out}");
    // The 0 and 2 kg labels swapped, as a user might: the fit turns the tilt's compliance
    // negative, and the report says that no compliance is, naming the likely causes.
    let text = std::fs::read_to_string(dir.path().join("out/data/trial000.csv")).unwrap();
    let swapped: String = (text.lines())
        .map(|l| {
            if l.contains(",0,,0,0,0,") {
                l.replacen(",0,,0,0,0,", ",2,plate_left,0,0,0,", 1)
            } else {
                l.replacen(",2,plate_left,0,0,0,", ",0,,0,0,0,", 1)
            }
        })
        .map(|l| l + "\n")
        .collect();
    std::fs::write(dir.path().join("swapped.csv"), swapped).unwrap();
    let (ok, out, err) = identify("swapped.csv");
    assert!(ok, "{out}\n{err}");
    let tilt = (out.lines())
        .find(|l| l.trim_start().starts_with("tilt stiffness"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(
        tilt.contains("standard errors below zero, which no compliance is")
            && tilt.contains("a payload_kg label"),
        "{tilt}"
    );
}

#[test]
fn a_payload_the_physics_cannot_carry_is_refused_where_no_effort_limit_bounds_it() {
    // The tilt without an effort limit: its 600 N·m/rad servo would sag past the 0.1 rad the
    // rig simulates under 1000 kg, which is said naming the key, the joint and the mass it
    // carries at most.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(common::crate_path("urdf/iis_head.urdf")).unwrap();
    let urdf = common::edited(
        &text,
        &[(
            "<limit lower=\"-0.7853981633974483\" upper=\"0.7853981633974483\" effort=\"20\"",
            "<limit lower=\"-0.7853981633974483\" upper=\"0.7853981633974483\" effort=\"0\"",
        )],
    );
    std::fs::write(dir.path().join("head.urdf"), urdf).unwrap();
    let scenario = head_scenario("payloads_kg = [0, 1000]", 1).replace(
        "../urdf/iis_head.urdf",
        dir.path().join("head.urdf").to_str().unwrap(),
    );
    let e = rig::experiment::scenario::parse(&scenario, &dir.path().join("s.toml"))
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("plan.payloads_kg: 1000 kg on 'plate_left' is too heavy: at a planned configuration joint 'tilt' reaches the largest deflection the rig simulates (a load of 60 N·m on its servo) at"),
        "{e}"
    );
}

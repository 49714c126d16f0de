//! A tracker export as tracker software writes it: the wide layout (one row per configuration,
//! every reflector's x, y, z), millimetres and degrees, the controller's coupled J3; read with
//! nothing but a header line and the couplings (issue 26).

use nalgebra::{Isometry3, Vector3};
use rig::experiment::synth::{SynthProblem, SynthSpec, synthesize};
use rig::measure::instrument::Instrument;
use rig::measure::measurement::{FileFormat, Group, Layout, MeasurementSet, ReadOptions};
use rig::measure::tracker::Tracker;
use rig::model::coupling::Couplings;
use rig::model::target::Target;

use crate::common;

/// The FANUC convention on the shipped arm: the controller's elbow is measured from the
/// horizontal.
pub const ELBOW_COUPLING: &str = "elbow=elbow+shoulder_lift";

/// Three reflectors on the flange, off its axis.
pub fn three_reflectors() -> Vec<Target> {
    [
        (0.06, 0.0, 0.02),
        (-0.03, 0.052, 0.02),
        (-0.03, -0.052, 0.02),
    ]
    .iter()
    .enumerate()
    .map(|(i, &(x, y, z))| Target {
        name: Some(format!("smr{}", i + 1)),
        link: "tool0".into(),
        link_from_target: Some(Isometry3::translation(x, y, z)),
    })
    .collect()
}

/// The shipped arm measured by the tracker at three reflectors (`seed`, the tracker's noise
/// when `noisy`).
pub fn arm_with_reflectors(seed: u64, noisy: bool) -> SynthProblem {
    // Reflectors seen from every configuration of the sweeps (85° acceptance).
    let mut tracker = Tracker {
        acceptance_rad: 85f64.to_radians(),
        ..Tracker::default()
    };
    if !noisy {
        tracker.range_noise_m = 0.0;
        tracker.range_noise_per_m = 0.0;
        tracker.angle_noise_rad = 0.0;
    }
    let spec = SynthSpec {
        seed,
        instrument: Some(Instrument::Tracker(tracker)),
        targets: three_reflectors(),
        samples_per_joint: 8,
        test_samples: 12,
        range_fraction: 0.5,
        ..SynthSpec::default()
    };
    synthesize(&common::robot("arm6"), &spec).unwrap()
}

/// `rig synth`'s flags for a tracker export of the shipped arm (`urdf`) into `out`: wide, mm
/// and degrees, the coupled elbow, 0.01 mm of point noise, the three reflectors of
/// [`three_reflectors`].
pub fn synth_export_flags(urdf: &str, out: &str) -> Vec<String> {
    let mut flags: Vec<String> = [
        "synth",
        "--urdf",
        urdf,
        "--out",
        out,
        "--camera",
        "none",
        "--noise-mm",
        "0.01",
        "--layout",
        "wide",
        "--units",
        "mm-deg",
        "--couple",
        ELBOW_COUPLING,
        "--meshes",
        "ignore",
    ]
    .map(String::from)
    .to_vec();
    for r in [
        "smr1=tool0,60,0,20",
        "smr2=tool0,-30,52,20",
        "smr3=tool0,-30,-52,20",
    ] {
        flags.extend(["--target".to_string(), r.to_string()]);
    }
    flags
}

/// `data` written as a tracker export (wide, mm and degrees, the controller's values).
pub fn export(problem: &SynthProblem, couplings: &Couplings) -> Vec<u8> {
    let format = FileFormat {
        layout: Layout::Wide,
        millimetres_degrees: true,
        couplings: couplings.clone(),
    };
    let mut out = Vec::new();
    problem
        .data
        .write_csv_as(&mut out, &problem.nominal, &format)
        .unwrap();
    out
}

#[test]
fn a_wide_export_in_mm_and_degrees_with_a_coupled_elbow_reads_back_exactly() {
    let problem = arm_with_reflectors(3, false);
    let couplings = Couplings::parse(&[ELBOW_COUPLING], &problem.nominal).unwrap();
    let text = export(&problem, &couplings);
    let text = String::from_utf8(text).unwrap();
    // The coupling first, as --couple reads it back, so a reader knows the values are the
    // controller's.
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("# coupling: elbow = elbow + shoulder_lift")
    );
    let header = lines.next().unwrap();
    assert!(header.starts_with("group,sample,shoulder_pan_deg,shoulder_lift_deg,elbow_deg"));
    assert!(
        header.contains("smr1_x_mm,smr1_y_mm,smr1_z_mm,smr2_x_mm"),
        "{header}"
    );
    // One row per configuration.
    assert_eq!(text.lines().count(), problem.data.samples.len() + 2);
    let options = ReadOptions {
        couplings,
        ..ReadOptions::default()
    };
    let back =
        MeasurementSet::from_reader_with(text.as_bytes(), "export.csv", &problem.nominal, &options)
            .unwrap();
    assert_eq!(back.samples.len(), problem.data.samples.len());
    let mut worst_point_mm = 0.0f64;
    let mut worst_joint = 0.0f64;
    for (a, b) in back.samples.iter().zip(&problem.data.samples) {
        assert_eq!((a.group, a.id), (b.group, b.id));
        for (qa, qb) in a.q.iter().zip(&b.q) {
            worst_joint = worst_joint.max((qa - qb).abs());
        }
        assert_eq!(a.points.len(), b.points.len());
        for (pa, pb) in a.points.iter().zip(&b.points) {
            assert_eq!(pa.end, pb.end);
            worst_point_mm =
                worst_point_mm.max((pa.point_in_world - pb.point_in_world).norm() * 1e3);
        }
    }
    assert!(
        worst_point_mm < 1e-9,
        "points back within {worst_point_mm} mm"
    );
    assert!(worst_joint < 1e-12, "joints back within {worst_joint} rad");
}

#[test]
fn the_controllers_elbow_differs_from_the_urdfs_by_the_shoulder() {
    let problem = arm_with_reflectors(3, false);
    let couplings = Couplings::parse(&[ELBOW_COUPLING], &problem.nominal).unwrap();
    let s = &problem.data.samples[5];
    let file_q = couplings.file_from_urdf(&s.q);
    assert!((file_q[2] - (s.q[2] - s.q[1])).abs() < 1e-15);
    assert_eq!(file_q[1], s.q[1]);
}

#[test]
fn a_wide_file_without_group_and_sample_is_pose_rows_and_an_empty_end_is_unmeasured() {
    let robot = rig::model::target::attach(&common::robot("arm6"), &three_reflectors())
        .unwrap()
        .0;
    let text = "shoulder_pan,shoulder_lift,elbow,wrist_1,wrist_2,wrist_3,smr1_x_mm,smr1_y_mm,smr1_z_mm,smr2_x,smr2_y,smr2_z\n\
                0,0,0,0,0,0,100,200,300,0.1,0.2,0.3\n\
                0.1,0,0,0,0,0,101,201,301,,,\n";
    let set = MeasurementSet::from_reader(text.as_bytes(), "w.csv", &robot).unwrap();
    assert_eq!(set.samples.len(), 2);
    assert!(
        set.samples
            .iter()
            .all(|s| s.group == rig::measure::measurement::Group::Pose)
    );
    assert_eq!((set.samples[0].id, set.samples[1].id), (1, 2));
    assert_eq!(set.samples[0].points.len(), 2);
    assert_eq!(set.samples[1].points.len(), 1);
    let p = set.samples[0].points[0].point_in_world;
    assert!((p.coords - Vector3::new(0.1, 0.2, 0.3)).norm() < 1e-15);
    let err = |t: &str| {
        MeasurementSet::from_reader(t.as_bytes(), "w.csv", &robot)
            .unwrap_err()
            .to_string()
    };
    let partial = text.replace("101,201,301,,,", "101,201,301,0.1,,");
    assert!(err(&partial).contains("w.csv line 3: end 'smr2' has 1 of its three coordinates"));
    let unknown = text.replace("smr2_x,", "smr9_x,");
    let e = err(&unknown);
    assert!(
        e.contains("'smr9' is neither a link of 'arm6'") && e.contains("--target smr9=LINK"),
        "{e}"
    );
    let missing = text.replace("smr2_z", "smr2_q");
    assert!(err(&missing).contains("unknown column 'smr2_q'"));
    let half = text.replace(",smr2_x,smr2_y,smr2_z", ",smr2_x,smr2_y,smr3_z");
    let e = err(&half);
    assert!(
        e.contains("end 'smr2' needs all three columns smr2_x, smr2_y, smr2_z"),
        "{e}"
    );
    let mixed = text.replace("smr2_x,smr2_y,smr2_z", "x,y,z");
    assert!(
        err(&mixed).contains("mixes the long layout"),
        "{}",
        err(&mixed)
    );
    let cov = text.replace("smr2_z\n", "smr2_z,qw,qx,qy,qz\n");
    assert!(err(&cov).contains("positions only"), "{}", err(&cov));
}

/// The problem's data as a controller sweeping its own joints one by one would give them: in
/// each joint's group the controller's other values stay at home, so the URDF's coupled joints
/// move with the swept one; every point the true robot's, noise-free.
pub fn controller_sweeps(problem: &SynthProblem, couplings: &Couplings) -> MeasurementSet {
    let mut data = problem.data.clone();
    for s in data.samples.iter_mut().filter(|s| s.group != Group::Test) {
        // The plan's values taken as the controller's.
        s.q = couplings.urdf_from_file(&s.q);
        let points = problem.truth_model.end_points(&s.q);
        for p in &mut s.points {
            let name = &problem.nominal.link(p.end).name;
            let e = problem.truth_model.end_index(name).unwrap();
            p.point_in_world = points[e];
        }
    }
    data
}

#[test]
fn controller_sweeps_of_a_coupled_arm_with_reflectors_given_without_offsets_identify_exactly() {
    let problem = arm_with_reflectors(4, false);
    let couplings = Couplings::parse(&[ELBOW_COUPLING], &problem.nominal).unwrap();
    let data = controller_sweeps(&problem, &couplings);
    // The export a user has, read as rig identify reads it: the reflectors at the flange's
    // frame (offsets unknown), the coupling stated.
    let exported = SynthProblem {
        data,
        ..problem.clone()
    };
    let text = export(&exported, &couplings);
    let targets: Vec<Target> = (three_reflectors().into_iter())
        .map(|t| Target {
            link_from_target: None,
            ..t
        })
        .collect();
    let nominal = rig::model::target::attach(&common::robot("arm6"), &targets)
        .unwrap()
        .0;
    let options = ReadOptions {
        couplings,
        ..ReadOptions::default()
    };
    let data =
        MeasurementSet::from_reader_with(&text[..], "export.csv", &nominal, &options).unwrap();
    let point = rig::identify::point_method(&nominal, &data)
        .unwrap_err()
        .to_string();
    assert!(
        point.contains("with its coupling, the controller's sweep of 'shoulder_lift' moves the URDF's 'elbow' too"),
        "{point}"
    );
    let (id, report) = rig::identify::refine::refined_method(&nominal, &data).unwrap();
    assert!(report.undetermined.is_empty(), "{:?}", report.undetermined);
    let score = problem.score(&id.model);
    assert!(
        score.position.max_m * 1e3 < 1e-9,
        "{} mm",
        score.position.max_m * 1e3
    );
}

/// The point and the refined method's refusals of the export `text` read without couplings.
fn uncoupled_refusals(problem: &SynthProblem, text: &[u8]) -> [String; 2] {
    // A tracker's own export, without the line stating the coupling the rig writes.
    let text = String::from_utf8_lossy(text);
    let text: String = (text.lines())
        .filter(|l| !l.starts_with("# coupling:"))
        .map(|l| format!("{l}\n"))
        .collect();
    let data =
        MeasurementSet::from_reader(text.as_bytes(), "export.csv", &problem.nominal).unwrap();
    [
        rig::identify::point_method(&problem.nominal, &data)
            .unwrap_err()
            .to_string(),
        rig::identify::refine::refined_method(&problem.nominal, &data)
            .unwrap_err()
            .to_string(),
    ]
}

#[test]
fn a_file_stating_its_couplings_is_read_with_them_or_refused_naming_them() {
    let problem = arm_with_reflectors(3, false);
    let couplings = Couplings::parse(&[ELBOW_COUPLING], &problem.nominal).unwrap();
    let text = export(&problem, &couplings);
    let read = |given: &[&str]| {
        let options = ReadOptions {
            couplings: Couplings::parse(given, &problem.nominal).unwrap(),
            ..ReadOptions::default()
        };
        MeasurementSet::from_reader_with(&text[..], "export.csv", &problem.nominal, &options)
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    // The same map, however spelt, reads.
    assert_eq!(read(&[ELBOW_COUPLING]), Ok(()));
    assert_eq!(read(&["elbow = shoulder_lift + elbow"]), Ok(()));
    // None, or another, is refused naming line 1 and the flag that reads the file.
    let none = read(&[]).unwrap_err();
    assert!(
        none.contains("export.csv line 1")
            && none.contains("its joint values are the controller's")
            && none.contains("--couple 'elbow=elbow+shoulder_lift'"),
        "{none}"
    );
    let other = read(&["elbow=elbow-shoulder_lift"]).unwrap_err();
    assert!(
        other.contains("but they were given as elbow = elbow - shoulder_lift"),
        "{other}"
    );
}

#[test]
fn controller_values_read_without_their_coupling_name_the_coupling() {
    let problem = arm_with_reflectors(5, false);
    let couplings = Couplings::parse(&[ELBOW_COUPLING], &problem.nominal).unwrap();
    // The plan's sweeps of the URDF's joints, exported in the controller's values, read as if
    // they were the URDF's.
    for e in uncoupled_refusals(&problem, &export(&problem, &couplings)) {
        assert!(
            e.contains("joint 'elbow' comes after 'shoulder_lift' but moves")
                && e.contains(
                    "it follows 'shoulder_lift' exactly (-1 per unit of 'shoulder_lift')"
                )
                && e.contains("--couple 'elbow=elbow+shoulder_lift'"),
            "{e}"
        );
    }
    // The controller's own sweeps read uncoupled: each group is clean, but no model fits.
    let sweeps = controller_sweeps(&problem, &couplings);
    let exported = SynthProblem {
        data: sweeps,
        ..problem.clone()
    };
    for e in uncoupled_refusals(&problem, &export(&exported, &couplings)) {
        assert!(
            e.starts_with("group 'shoulder_lift': the sweep of")
                && e.contains("the points follow no one joint's motion")
                && e.contains("--couple 'elbow=elbow+shoulder_lift'")
                && !e.contains("sweep a wider range"),
            "{e}"
        );
    }
}

#[test]
fn with_the_trackers_noise_the_refined_export_meets_the_bound() {
    // 50 data sets, each a tracker export (wide, mm and degrees, the controller's coupled
    // elbow) read back as rig identify --couple --tracker reads it: the refined method's RMS
    // held-out error against the truth within 10 % of the Cramér–Rao bound.
    let (mut error2, mut bound2) = (0.0, 0.0);
    let trials = 50;
    for seed in 1..=trials {
        let problem = arm_with_reflectors(seed, true);
        let couplings = Couplings::parse(&[ELBOW_COUPLING], &problem.nominal).unwrap();
        let text = export(&problem, &couplings);
        let options = ReadOptions {
            couplings,
            ..ReadOptions::default()
        };
        let mut data =
            MeasurementSet::from_reader_with(&text[..], "export.csv", &problem.nominal, &options)
                .unwrap();
        assert!(!data.has_covariance());
        let tracker = Tracker::default();
        data.assign_covariances("export.csv", |p| {
            Ok(tracker.covariance(&p.point_in_world.coords))
        })
        .unwrap();
        let (id, _) = rig::identify::refine::refined_method(&problem.nominal, &data).unwrap();
        error2 += problem.score(&id.model).position.rms_m.powi(2);
        let tests = problem.test_configurations();
        let bound =
            rig::identify::bound::bound_rms(&problem.truth_model, &problem.nominal, &data, &tests);
        bound2 += bound.unwrap().powi(2);
    }
    let ratio = (error2 / bound2).sqrt();
    println!(
        "tracker export, coupled elbow, three reflectors, {trials} data sets: RMS {:.5} mm, bound {:.5} mm, ratio {ratio:.3}",
        (error2 / trials as f64).sqrt() * 1e3,
        (bound2 / trials as f64).sqrt() * 1e3
    );
    assert!((ratio - 1.0).abs() < 0.10, "RMS / bound {ratio}");
}

#[test]
fn a_tracker_export_is_identified_with_rig_identifys_options_and_each_mistake_names_its_fix() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let urdf = common::crate_path("urdf/arm6.urdf");
    let urdf = urdf.to_str().unwrap();
    let synth = synth_export_flags(urdf, "export.csv");
    let synth: Vec<&str> = synth.iter().map(String::as_str).collect();
    let (ok, stdout, stderr) = common::run_rig(d, &synth);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("read them with --couple 'elbow=elbow+shoulder_lift'"),
        "{stdout}"
    );
    let header = std::fs::read_to_string(d.join("export.csv")).unwrap();
    assert!(
        header.starts_with(
            "# coupling: elbow = elbow + shoulder_lift\ngroup,sample,shoulder_pan_deg,"
        ),
        "{header}"
    );
    let mut identify = vec![
        "identify",
        "--urdf",
        urdf,
        "--data",
        "export.csv",
        "--truth",
        "export_true.urdf",
        "--method",
        "refined",
        "--noise-mm",
        "0.01",
    ];
    // The reflectors at the flange's frame: their offsets are a starting guess.
    for r in ["smr1=tool0", "smr2=tool0", "smr3=tool0"] {
        identify.extend(["--target", r]);
    }
    let with = |extra: &[&'static str]| {
        let mut args = identify.clone();
        args.extend_from_slice(extra);
        common::run_rig(d, &args)
    };
    let (ok, stdout, stderr) = with(&["--couple", ELBOW_COUPLING]);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("couplings: elbow = elbow + shoulder_lift"),
        "{stdout}"
    );
    // The controller's elbow read as the URDF's: a value past the URDF's limits (here a test
    // row's) or, within them, the sweeps (tracker_export's library tests) name the coupling.
    let (ok, _, stderr) = with(&[]);
    assert!(
        !ok && stderr.contains("give rig identify the coupling")
            && stderr.contains("'elbow=elbow+shoulder_lift'"),
        "{stderr}"
    );
    // A reflector the URDF lacks.
    let mut missing = identify.clone();
    missing.truncate(identify.len() - 2);
    let (ok, _, stderr) = common::run_rig(d, &missing);
    assert!(
        !ok && stderr.contains("'smr3' is neither a link") && stderr.contains("--target smr3=LINK"),
        "{stderr}"
    );
    // Millimetres read as metres.
    let text = std::fs::read_to_string(d.join("export.csv")).unwrap();
    std::fs::write(
        d.join("metres.csv"),
        text.replacen("_x_mm", "_x", 3)
            .replacen("_y_mm", "_y", 3)
            .replacen("_z_mm", "_z", 3),
    )
    .unwrap();
    let mut metres = identify.clone();
    metres[4] = "metres.csv";
    metres.extend(["--couple", ELBOW_COUPLING]);
    let (ok, _, stderr) = common::run_rig(d, &metres);
    assert!(
        !ok && stderr.contains("millimetres")
            && stderr.contains("x_mm")
            && !stderr.contains("only end"),
        "{stderr}"
    );
    // One reflector's columns only: it is named.
    std::fs::write(
        d.join("metres.csv"),
        text.replace("smr1_x_mm", "smr1_x")
            .replace("smr1_y_mm", "smr1_y")
            .replace("smr1_z_mm", "smr1_z"),
    )
    .unwrap();
    let (ok, _, stderr) = common::run_rig(d, &metres);
    assert!(
        !ok && stderr.contains("(only end 'smr1': its columns)"),
        "{stderr}"
    );
}

#[test]
fn a_reflector_given_at_the_flanges_frame_starts_where_the_data_put_it() {
    // The shipped arm measured at arbitrary configurations (a poses plan, rigid physics), its
    // reflector 60 mm off the flange's axis; identified with the reflector given at the last
    // link's frame, on wrist_3's axis, the start takes the reflector from the data: nothing
    // left undetermined, the same model as from the true offset.
    let text = std::fs::read_to_string(common::crate_path("scenarios/arm6_tracker.toml"))
        .unwrap()
        .replace("trials = 20", "trials = 1")
        .replace("xyz_mm = [0.0, 10.0, 0.0]", "xyz_mm = [0.0, 60.0, 0.0]")
        .replace("preset = \"realistic\"", "preset = \"ideal\"")
        .replace("samples_per_joint = 20", "kind = \"poses\"\nposes = 60")
        .replace(
            "methods = [\"point\", \"refined\", \"compensated\"]",
            "methods = [\"refined\"]",
        );
    let set = common::scenario(&text, "scenarios/arm6_tracker.toml");
    let run = common::run(&set, 1);
    let data = &run.trials[0].data;
    let robot = &set.points[0].robot;
    let (given, _) = rig::identify::refine::refined_method(robot, data).unwrap();
    // At wrist_3_link's frame, which lies on wrist_3's axis.
    let bare = Target {
        name: Some("smr".into()),
        link: "wrist_3_link".into(),
        link_from_target: None,
    };
    let at_flange = rig::model::target::attach(&common::robot("arm6"), &[bare])
        .unwrap()
        .0;
    let (found, report) = rig::identify::refine::refined_method(&at_flange, data).unwrap();
    assert!(report.undetermined.is_empty(), "{:?}", report.undetermined);
    let q = [0.3, -0.4, 0.5, 0.2, -0.6, 1.0];
    let (a, b) = (given.model.end_points(&q)[0], found.model.end_points(&q)[0]);
    assert!((a - b).norm() < 1e-9, "{} m apart", (a - b).norm());
}

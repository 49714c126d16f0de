//! `rig design --payloads / --target-se` (`rig::experiment::payload_design`): the rating the
//! effort limits allow, each servo stiffness's predicted standard error under a payload set,
//! and the smallest set that meets a target.

use rig::experiment::payload_design::{StiffnessTarget, predict_set, study};
use rig::model::payload::{Payload, attach, check_effort};

use crate::common;

/// The realistic head of noisy.toml at 0.1 px, 10 samples per joint, the compensated method.
const HEAD: &str = "robot = \"../urdf/iis_head.urdf\"\nseed = 1\ntrials = 1\n\
    methods = [\"compensated\"]\n[nongeometric]\npreset = \"realistic\"\n[camera]\n\
    model = \"gaussian\"\nnoise_px = 0.1\n[plan]\nsamples_per_joint = 10\n\
    test_configurations = 19\n[plan.joints.pan]\nrange_deg = 45\n";

#[test]
fn the_smallest_payload_set_meets_the_target_and_the_rating_is_the_effort_limits() {
    let set = common::scenario(HEAD, "scenarios/payload_design.toml");
    let s = &set.points[0];
    let target = StiffnessTarget {
        joint: Some("tilt".into()),
        relative_se: 0.05,
    };
    let p = study(s, &[vec![0.0, 1.0, 2.0]], &[target]).unwrap();
    // The rating: the heaviest mass on the left plate every planned configuration holds, the
    // tilt's 20 N·m limit reached at one of them.
    let r = p.rating.as_ref().unwrap();
    assert_eq!((r.joint.as_str(), r.limit), ("tilt", 20.0));
    let cmds = rig::experiment::runner::commands(s);
    let holds = |mass_kg: f64| {
        let payload = Payload {
            link: "plate_left".into(),
            mass_kg,
            link_from_mass: nalgebra::Vector3::zeros(),
            box_m: None,
        };
        let (with, _) = attach(&s.robot, &payload).unwrap();
        let g = s.physics.as_ref().unwrap().gravity;
        (cmds
            .iter()
            .filter(|c| c.group != rig::measure::measurement::Group::Test))
        .all(|c| check_effort(&with, &payload, &c.q, g).is_ok())
    };
    assert!(
        holds(r.mass_kg * 0.999) && !holds(r.mass_kg * 1.001),
        "{r:?}"
    );
    // Unloaded the tilt's stiffness is not identifiable; under 0, 1 and 2 kg it is.
    assert!(p.unloaded.relative_se("tilt").is_none(), "{:?}", p.unloaded);
    let asked = p.asked[0].relative_se("tilt").unwrap();
    assert!(asked < 0.1, "{asked}");
    // The recommendation: two masses, 0 and the lightest that meets 5 %; 2 % lighter misses.
    let best = p.recommended.unwrap().unwrap();
    assert_eq!(best.masses_kg.len(), 2);
    assert_eq!(best.masses_kg[0], 0.0);
    let se = best.relative_se("tilt").unwrap();
    assert!((0.0499..=0.05).contains(&se), "{se}");
    let lighter = predict_set(s, &[0.0, 0.98 * best.masses_kg[1]]);
    assert!(lighter.relative_se("tilt").unwrap() > 0.05);
}

#[test]
fn rig_design_refuses_a_payload_beyond_the_rating_and_a_target_no_payload_can_reach() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = common::crate_path("urdf/iis_head.urdf");
    let text = HEAD.replace("../urdf/iis_head.urdf", urdf.to_str().unwrap());
    std::fs::write(dir.path().join("head.toml"), text).unwrap();
    let design = |extra: &[&str]| {
        let mut args = vec!["design", "head.toml", "--out", "out"];
        args.extend_from_slice(extra);
        common::run_rig(dir.path(), &args)
    };
    let (ok, _, err) = design(&["--payloads", "0,100"]);
    assert!(!ok);
    assert!(
        err.contains("--payloads: 100 kg on 'plate_left' is too heavy: at a planned configuration joint 'tilt' reaches its effort limit of 20 N·m"),
        "{err}"
    );
    let (ok, out, err) = design(&["--target-se", "pan=5%"]);
    assert!(ok, "{err}");
    assert!(
        out.contains(
            "no payload set reaches pan at 5 %: the stiffness of joint 'pan' stays unidentifiable"
        ) && out.contains("no gravity load"),
        "{out}"
    );
    let (ok, out, err) = design(&["--payloads", "0,2"]);
    assert!(ok, "{err}");
    assert!(out.contains("0, 2 kg"), "{out}");
    let json = std::fs::read_to_string(dir.path().join("out/payloads.json")).unwrap();
    assert!(json.contains("\"masses_kg\""), "{json}");
    let (ok, _, err) = design(&["--target-se", "tilt=5%", "--target-se", "tilt=10%"]);
    assert!(
        !ok && err.contains("--target-se is given twice for joint 'tilt'"),
        "{err}"
    );
    for (flag, wanted) in [
        ("10", "give a percentage"),
        ("150%", "at most 100"),
        ("nope=5%", "'nope', which is not a movable joint"),
    ] {
        let (ok, _, err) = design(&["--target-se", flag]);
        assert!(!ok && err.contains(wanted), "{flag}: {err}");
    }
}

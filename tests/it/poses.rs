//! Identification from arbitrary configurations: `pose` rows, random-pose plans
//! (`plan.kind = "poses"`), and the refinement started from the nominal robot placed in the
//! measurement frame when the data have no joint-by-joint groups.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rig::experiment::plan::{self, Observer, Plan};
use rig::identify::refine::refined_method;
use rig::model::cpc::CpcModel;
use rig::score::against_truth;
use rig::truth::perturb::{PerturbationSpec, perturb};

use crate::common::{self, head_urdf, robot};

/// `n` random configurations of `name`'s true robot (the default perturbation, seed 3), seen
/// from a measurement frame far from its root, measured exactly; the refined model's error
/// against the truth at 19 held-out configurations, metres (max).
fn noise_free_recovery(name: &str, n: usize) -> f64 {
    let nominal = robot(name);
    let truth = perturb(&nominal, &PerturbationSpec::default(), 3);
    let ends = nominal.leaf_links();
    let world_from_root = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 1.4),
        UnitQuaternion::from_euler_angles(0.4, -0.3, 2.0),
    );
    let mut p = Plan::swept(&nominal, 20, 19, 0.8, false);
    p.poses = Some(n);
    let cmds = plan::commands(&nominal, &p, 3);
    assert!(
        cmds.iter()
            .all(|c| c.group != rig::measure::measurement::Group::Joint(0))
    );
    let world_from_links = cmds.iter().map(|c| {
        truth
            .root_from_links(&c.q)
            .into_iter()
            .map(|l| world_from_root * l)
            .collect::<Vec<_>>()
    });
    let measured = plan::measure(
        &truth,
        &ends,
        &cmds,
        world_from_links,
        Observer::Points {
            noise_m: 1e-6,
            rng: None,
        },
    );
    let truth_model = CpcModel::from_robot(&truth, &world_from_root, &ends).unwrap();
    let (id, report) = refined_method(&nominal, &measured.data).unwrap();
    assert!(report.chi2 < 1e-6, "{report:?}");
    against_truth(&id.model, &truth_model, &plan::test_configurations(&cmds))
        .position
        .max_m
}

#[test]
fn random_poses_alone_recover_the_head_and_the_arm_exactly() {
    for (name, n) in [("iis_head", 120), ("arm6", 120)] {
        let max = noise_free_recovery(name, n);
        assert!(max < 1e-9, "{name}: {max:e} m");
    }
}

#[test]
fn from_random_poses_the_refinement_reaches_the_bound() {
    // 0.05 mm point noise, 30 trials, 60 random configurations: the RMS held-out error
    // against the truth within 10 % of the plan's Cramér–Rao bound.
    let text = format!(
        "robot = \"{}\"\ntrials = 30\nmethods = [\"refined\"]\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"points\"\npoint_noise_mm = 0.05\n[plan]\nkind = \"poses\"\nposes = 60\n",
        head_urdf()
    );
    let set = common::scenario(&text, "scenarios/poses.toml");
    let (_, summary) = common::run_and_summarise(&set, 2);
    let m = &summary.points[0].methods[0];
    let ratio = m.rms_over_bound.unwrap();
    assert!((0.9..=1.1).contains(&ratio), "RMS over bound {ratio}");
    assert_eq!(m.trials_ok, 30);
}

#[test]
fn pose_plans_are_validated_naming_the_key() {
    let cases = [
        (
            "kind = \"random\"\n",
            "plan.kind",
            "\"joints\", \"poses\" or \"list\"",
        ),
        ("poses = 10\n", "plan.poses", "plan.kind = \"poses\""),
        (
            "kind = \"poses\"\nposes = 2\n",
            "plan.poses",
            "must be from 18 to 6000, 3 to 1000 per movable joint of the 6 (got 2)",
        ),
        (
            "kind = \"poses\"\nmove_earlier_joints = true\n",
            "plan.move_earlier_joints",
            "every joint moves",
        ),
    ];
    for (plan, key, words) in cases {
        let text = format!(
            "robot = \"{}\"\nmethods = [\"refined\"]\n[plan]\n{plan}",
            head_urdf()
        );
        let e = rig::experiment::scenario::parse(&text, &common::crate_path("scenarios/s.toml"))
            .expect_err(plan)
            .to_string();
        assert!(
            e.contains(&format!("{key}: ")) && e.contains(words),
            "{plan}: {e}"
        );
    }
    // Method-I needs the joint-by-joint groups.
    let text = format!(
        "robot = \"{}\"\nmethods = [\"point\", \"refined\"]\n[plan]\nkind = \"poses\"\n",
        head_urdf()
    );
    let e = rig::experiment::scenario::parse(&text, &common::crate_path("scenarios/s.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("methods: ")
            && e.contains("method 'point' needs every joint's own calibration group"),
        "{e}"
    );
    // By default as many configurations as the joint-by-joint plan measures.
    let text = format!(
        "robot = \"{}\"\nmethods = [\"refined\"]\n[plan]\nkind = \"poses\"\nsamples_per_joint = 7\n",
        head_urdf()
    );
    let set =
        rig::experiment::scenario::parse(&text, &common::crate_path("scenarios/s.toml")).unwrap();
    assert_eq!(set.points[0].plan.poses, Some(42));
}

#[test]
fn rig_design_compares_a_poses_plan_with_the_joint_by_joint_one() {
    let text = format!(
        "robot = \"{}\"\nmethods = [\"refined\"]\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"points\"\npoint_noise_mm = 0.05\n[plan]\nkind = \"poses\"\nsamples_per_joint = 20\n",
        head_urdf()
    );
    let set = common::scenario(&text, "scenarios/poses.toml");
    let s = &set.points[0];
    let d = rig::experiment::design::study(s, &[0.5, 1.0], &[5, 10, 20, 40], None);
    let bound = |p: &rig::experiment::design::Prediction| p.bound_rms_m.unwrap();
    // More configurations, a lower bound: the samples study scales the poses too.
    let b: Vec<f64> = d.samples.iter().map(|(_, p)| bound(p)).collect();
    assert!(b.windows(2).all(|w| w[1] < w[0]), "{b:?}");
    // At 20 per joint the study's plan is the planned one.
    assert_eq!(bound(&d.samples[2].1), bound(&d.planned));
    // The same 120 configurations joint by joint determine the head less well.
    assert_eq!(d.other_kind.0, "joints");
    assert!(
        bound(&d.other_kind.1) > bound(&d.planned),
        "{:?} {:?}",
        d.other_kind,
        d.planned
    );
}

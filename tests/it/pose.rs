//! The paper's pose-based baselines against ground truth and against Method-I.

use crate::common;

use rig::experiment::scenario::Method;
use rig::experiment::synth::{SynthSpec, synthesize};

#[test]
fn noise_free_pose_data_recover_the_robot_exactly() {
    let head = common::robot("iis_head");
    for seed in 1..=3 {
        let spec = SynthSpec {
            seed,
            move_earlier_joints: seed == 3,
            ..common::camera_spec(0.0)
        };
        let problem = synthesize(&head, &spec).unwrap();
        for method in [Method::PoseJoint, Method::PoseAll] {
            let id = method.identify(&head, &problem.data).unwrap();
            let score = problem.score(&id.model);
            common::assert_exact(&score, &format!("{} seed {seed}", method.name()));
        }
    }
}

#[test]
fn pose_methods_need_orientations() {
    let head = common::robot("iis_head");
    let problem = synthesize(&head, &SynthSpec::default()).unwrap();
    let e = Method::PoseJoint
        .identify(&head, &problem.data)
        .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("group 'pan': the pose methods need plate orientations"),
        "{e}"
    );
}

#[test]
fn point_method_is_at_least_twice_as_accurate_and_pose_methods_share_orientation() {
    // The paper's comparison at 0.1 px and M = 20 (fig16/fig17 settings), on fewer trials.
    let text = r#"
        robot = "../urdf/iis_head.urdf"
        seed = 16
        trials = 20
        methods = ["point", "pose-joint", "pose-all"]
        [nongeometric]
        preset = "kinematic"
        [camera]
        noise_px = 0.1
        [plan]
        samples_per_joint = 20
        [plan.joints.pan]
        range_deg = 45
    "#;
    let set = common::scenario(text, "scenarios/compare.toml");
    let (result, summary) = common::run_and_summarise(&set, 2);
    let m = &summary.points[0].methods;
    let mean = |i: usize| m[i].truth_position_mm.unwrap().mean;
    println!(
        "0.1 px, M = 20: mean held-out error point {:.4} mm, pose-joint {:.4} mm, pose-all {:.4} mm; vergence axes {:.4}°, {:.4}°, {:.4}°",
        mean(0),
        mean(1),
        mean(2),
        m[0].last_axis_deg.unwrap(),
        m[1].last_axis_deg.unwrap(),
        m[2].last_axis_deg.unwrap()
    );
    assert!(m.iter().all(|x| x.trials_ok == 20));
    assert!(
        2.0 * mean(0) <= mean(1),
        "point {} vs pose-joint {}",
        mean(0),
        mean(1)
    );
    assert!(
        2.0 * mean(0) <= mean(2),
        "point {} vs pose-all {}",
        mean(0),
        mean(2)
    );
    // Method-II and Method-III share the orientation step: identical last-axis errors, trial by
    // trial.
    for t in &result.trials {
        let axes = |i: usize| {
            t.methods[i]
                .result
                .as_ref()
                .unwrap()
                .truth
                .last_axes
                .clone()
        };
        for (a, b) in axes(1).iter().zip(&axes(2)) {
            assert_eq!(a.angle_rad, b.angle_rad, "trial {}: {}", t.trial, a.end);
        }
    }
}

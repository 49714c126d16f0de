//! The virtual stereo camera against ground truth and first-order predictions: exact without
//! noise, the paper's Figures 13 and 14, rendered centroids, and occlusion by a link.

use crate::common;

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3};
use rig::measure::observe::{DiskStatus, MeasurementSystem, ObservationModel};
use rig::measure::placement::facing;
use rig::measure::plate::rigid_fit_covariance;
use rig::measure::render::RenderSettings;
use rig::measure::view::ViewLoss;
use rig::model::robot::Robot;
use rig::truth::random::{self, uniform};

/// The head (or the head with a visor) placed with its two plates facing the rig.
fn head_in_front(robot: &Robot) -> Isometry3<f64> {
    let plates = ["plate_left", "plate_right"].map(|p| robot.link_index(p).unwrap());
    facing(robot, &plates, 1.5).unwrap()
}

fn world_poses(robot: &Robot, world_from_root: &Isometry3<f64>, q: &[f64]) -> Vec<Isometry3<f64>> {
    robot
        .root_from_links(q)
        .into_iter()
        .map(|p| world_from_root * p)
        .collect()
}

fn rotation_error(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    (a.inverse() * b).imag().norm() * 2.0
}

#[test]
fn noise_free_disks_and_plate_poses_are_exact() {
    let head = common::robot("iis_head");
    let truth = rig::truth::perturb::perturb(&head, &Default::default(), 3);
    let place = head_in_front(&truth);
    let system = MeasurementSystem::paper(ObservationModel::Gaussian { sigma_px: 0.0 });
    let mut rng = random::rng(1, 10);
    let mut measured = 0;
    let mut worst_disk: f64 = 0.0;
    let (mut worst_pos, mut worst_rot): (f64, f64) = (0.0, 0.0);
    for _ in 0..20 {
        let q: Vec<f64> = (0..truth.dof())
            .map(|m| {
                let range = truth.movable(m).range();
                uniform(&mut rng, 0.6 * range.lower, 0.6 * range.upper)
            })
            .collect();
        let poses = world_poses(&truth, &place, &q);
        for obs in system.observe(&truth, &poses, &truth.leaf_links(), &mut rng) {
            let Ok(pose) = &obs.pose else { continue };
            measured += 1;
            let true_pose = poses[obs.end];
            for (d, disk) in obs.disks.iter().zip(&system.plate.disks) {
                if let Some(t) = d.triangulated {
                    worst_disk = worst_disk.max((t.point_in_world - true_pose * disk).norm());
                }
            }
            worst_pos = worst_pos.max(
                (pose.world_from_plate.translation.vector - true_pose.translation.vector).norm(),
            );
            worst_rot = worst_rot.max(rotation_error(
                &pose.world_from_plate.rotation,
                &true_pose.rotation,
            ));
        }
    }
    println!(
        "noise-free: {measured} plates measured; disks within {worst_disk:e} m, poses within {worst_pos:e} m and {worst_rot:e} rad"
    );
    assert!(measured >= 30, "only {measured} of 40 plates measured");
    assert!(worst_disk < 1e-9 && worst_pos < 1e-9 && worst_rot < 1e-9);
}

/// A plate facing the rig 1.5 m ahead, slightly off the axis.
fn frontal_plate() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.013, -0.007, 1.5),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
    )
}

/// A one-link "robot" that is just a plate (box collision shape behind its front face).
fn plate_robot() -> Robot {
    rig::model::urdf::parse(
        r#"<robot name="plate"><link name="plate"><collision><origin xyz="0 0 -0.002"/>
           <geometry><box size="0.08 0.08 0.004"/></geometry></collision></link></robot>"#,
        "plate.urdf",
    )
    .unwrap()
}

#[test]
fn figure_13_disk_error_matches_the_first_order_prediction() {
    let robot = plate_robot();
    let plate = frontal_plate();
    println!("Figure 13: per-axis RMS error of a disk at 1.5 m, 1000 trials (mm)");
    println!("sigma_px   x (MC / 1st order)   y (MC / 1st order)   z (MC / 1st order)");
    for step in 1..=10 {
        let sigma = 0.1 * step as f64;
        let system = MeasurementSystem::paper(ObservationModel::Gaussian { sigma_px: sigma });
        let centre = plate * system.plate.disks[4];
        let predicted = system.rig.predicted_covariance(&centre, sigma).unwrap();
        let mut rng = random::rng(13, step);
        let mut sq = Vector3::zeros();
        let trials = 1000;
        for _ in 0..trials {
            let obs = &system.observe(&robot, &[plate], &[robot.root()], &mut rng)[0];
            let e = obs.disks[4].triangulated.unwrap().point_in_world - centre;
            sq += e.component_mul(&e);
        }
        let rms = (sq / trials as f64).map(f64::sqrt);
        let first =
            Vector3::new(predicted[(0, 0)], predicted[(1, 1)], predicted[(2, 2)]).map(f64::sqrt);
        println!(
            "{sigma:8.1}   {:7.4} / {:7.4}      {:7.4} / {:7.4}      {:7.4} / {:7.4}",
            rms.x * 1e3,
            first.x * 1e3,
            rms.y * 1e3,
            first.y * 1e3,
            rms.z * 1e3,
            first.z * 1e3
        );
        for axis in 0..3 {
            let ratio = rms[axis] / first[axis];
            assert!(
                (ratio - 1.0).abs() < 0.10,
                "σ = {sigma} px, axis {axis}: MC/prediction {ratio}"
            );
        }
        if step == 1 {
            // The paper: about 0.4 mm in depth and 0.2 mm laterally at 0.1 px.
            assert!((first.z - 0.4e-3).abs() < 0.05e-3, "depth {}", first.z);
        }
    }
}

#[test]
fn figure_14_plate_orientation_error_matches_the_first_order_prediction() {
    let robot = plate_robot();
    let plate = frontal_plate();
    println!("Figure 14: RMS plate orientation error, 1000 trials (deg)");
    println!("sigma_px   Monte Carlo   first order");
    for step in 1..=10 {
        let sigma = 0.1 * step as f64;
        let system = MeasurementSystem::paper(ObservationModel::Gaussian { sigma_px: sigma });
        let model = &system.plate.disks;
        let covariances: Vec<Matrix3<f64>> = model
            .iter()
            .map(|d| {
                system
                    .rig
                    .predicted_covariance(&(plate * d), sigma)
                    .unwrap()
            })
            .collect();
        let cov = rigid_fit_covariance(&plate, model, &covariances);
        let predicted = (cov[(0, 0)] + cov[(1, 1)] + cov[(2, 2)]).sqrt();
        let mut rng = random::rng(14, step);
        let trials = 1000;
        let mut sq = 0.0;
        for _ in 0..trials {
            let obs = &system.observe(&robot, &[plate], &[robot.root()], &mut rng)[0];
            let pose = obs.pose.as_ref().unwrap();
            sq += rotation_error(&pose.world_from_plate.rotation, &plate.rotation).powi(2);
        }
        let rms = (sq / trials as f64).sqrt();
        println!(
            "{sigma:8.1}   {:11.4}   {:11.4}",
            rms.to_degrees(),
            predicted.to_degrees()
        );
        let ratio = rms / predicted;
        assert!(
            (ratio - 1.0).abs() < 0.15,
            "σ = {sigma} px: MC/prediction {ratio}"
        );
        if step == 1 {
            println!(
                "default plate (3×3 disks, 20 mm pitch) at 0.1 px: {:.3}° (the paper: about 0.25°)",
                rms.to_degrees()
            );
        }
    }
}

#[test]
fn rendered_centroids_are_unbiased_with_stated_noise() {
    let robot = plate_robot();
    let settings = RenderSettings::default();
    let render = MeasurementSystem::paper(ObservationModel::Render(settings));
    let exact = MeasurementSystem::paper(ObservationModel::Gaussian { sigma_px: 0.0 });
    // Several sub-pixel phases: move the plate by fractions of a pixel (1 px ≈ 1 mm at 1.5 m).
    let mut worst_bias: f64 = 0.0;
    let mut sq = 0.0;
    let mut n = 0.0;
    for (i, shift) in [0.0, 0.25e-3, 0.5e-3, 0.33e-3].iter().enumerate() {
        let plate = Translation3::new(*shift, 0.6 * shift, 0.0) * frontal_plate();
        let truth = &exact.observe(&robot, &[plate], &[robot.root()], &mut random::rng(0, 0))[0];
        let mut rng = random::rng(15, i as u64);
        let trials = 30;
        let mut sum = vec![nalgebra::Vector2::zeros(); truth.disks.len()];
        for _ in 0..trials {
            let obs = &render.observe(&robot, &[plate], &[robot.root()], &mut rng)[0];
            for (k, (d, t)) in obs.disks.iter().zip(&truth.disks).enumerate() {
                assert_eq!(d.status, DiskStatus::Measured);
                let e = d.left_px.unwrap() - t.left_px.unwrap();
                sum[k] += e;
                sq += e.norm_squared();
                n += 2.0;
            }
        }
        for s in &sum {
            worst_bias = worst_bias.max((s / trials as f64).norm());
        }
    }
    let noise = (sq / n).sqrt();
    println!(
        "render mode, default exposure: centroid noise {noise:.4} px per coordinate (includes the sampling error), largest mean offset from the exact ellipse centre {worst_bias:.4} px"
    );
    assert!(worst_bias < 0.02, "bias {worst_bias} px");
    // The covariance the render mode reports must be honest about its noise.
    let stated = settings.centroid_sigma_px;
    assert!(
        (noise / stated - 1.0).abs() < 0.3,
        "measured {noise} px, stated {stated} px"
    );
}

/// The head with a visor: a thin bar on the left camera mount, 40 mm in front of the plate's top
/// row of disks.
fn head_with_visor() -> Robot {
    let visor = r#"<link name="visor"><inertial><mass value="0.01"/>
        <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
        <collision><geometry><box size="0.004 0.08 0.012"/></geometry></collision></link>
      <joint name="visor_mount" type="fixed"><parent link="verge_left_link"/><child link="visor"/>
        <origin xyz="0.10 0 0.04"/></joint>
    </robot>"#;
    common::head_edited("</robot>", visor, "visor.urdf")
}

#[test]
fn an_occluding_link_removes_exactly_the_disks_it_covers() {
    let robot = head_with_visor();
    let place = head_in_front(&robot);
    let poses = world_poses(&robot, &place, &robot.home());
    let left = robot.link_index("plate_left").unwrap();
    let right = robot.link_index("plate_right").unwrap();
    // Top row of the left plate: plate x = -20 mm is up on the mount (disks 0, 3, 6).
    let hidden = [0, 3, 6];
    for model in [
        ObservationModel::Gaussian { sigma_px: 0.0 },
        ObservationModel::Render(RenderSettings::default()),
    ] {
        let system = MeasurementSystem::paper(model);
        let obs = system.observe(&robot, &poses, &[left, right], &mut random::rng(2, 2));
        for (k, d) in obs[0].disks.iter().enumerate() {
            if hidden.contains(&k) {
                assert!(
                    matches!(&d.status, DiskStatus::Occluded { link, .. } if link == "visor"),
                    "{model:?}: disk {k} should be hidden by the visor: {:?}",
                    d.status
                );
            } else {
                assert_eq!(d.status, DiskStatus::Measured, "{model:?}: disk {k}");
            }
        }
        assert!(
            obs[1]
                .disks
                .iter()
                .all(|d| d.status == DiskStatus::Measured)
        );
        // The six visible disks still give the plate's centre without bias.
        let pose = obs[0].pose.as_ref().unwrap();
        assert_eq!(pose.disks_used, 6);
        let err =
            (pose.world_from_plate.translation.vector - poses[left].translation.vector).norm();
        let tol = if matches!(model, ObservationModel::Gaussian { .. }) {
            1e-9
        } else {
            0.2e-3
        };
        assert!(err < tol, "{model:?}: centre off by {err} m");
    }
}

#[test]
fn a_plate_with_too_few_disks_is_not_measured_and_says_why() {
    let robot = plate_robot();
    // Turned 80° away from the rig: every disk is too oblique.
    let plate = frontal_plate() * Isometry3::rotation(Vector3::y() * 80f64.to_radians());
    let system = MeasurementSystem::paper(ObservationModel::Gaussian { sigma_px: 0.1 });
    let obs = &system.observe(&robot, &[plate], &[robot.root()], &mut random::rng(3, 3))[0];
    let reason = obs.pose.as_ref().unwrap_err().to_string();
    assert!(
        reason.starts_with("only 0 of 9 disks visible, 4 needed (9 too oblique to the left camera"),
        "{reason}"
    );
    assert!(obs.to_point().is_none());
    // Facing the rig, the measurement carries the pose for the identifier's file format.
    let obs = &system.observe(
        &robot,
        &[frontal_plate()],
        &[robot.root()],
        &mut random::rng(3, 3),
    )[0];
    let point = obs.to_point().unwrap();
    assert!((point.point_in_world - Point3::new(0.013, -0.007, 1.5)).norm() < 2e-3);
    assert!(point.world_from_plate_rotation.is_some());
}

#[test]
fn camera_measurements_go_through_the_file_format_and_identify_exactly() {
    use rig::experiment::synth::synthesize;
    use rig::identify::point_method;
    use rig::measure::measurement::MeasurementSet;
    let head = common::robot("iis_head");
    let problem = synthesize(&head, &common::camera_spec(0.0)).unwrap();
    let mut csv = Vec::new();
    problem.data.write_csv(&mut csv, &head).unwrap();
    let text = String::from_utf8(csv).unwrap();
    assert!(text.starts_with(
        "group,sample,end,table_x,table_y,pan,tilt,verge_left,verge_right,x,y,z,qw,qx,qy,qz\n"
    ));
    let data = MeasurementSet::from_reader(text.as_bytes(), "camera.csv", &head).unwrap();
    assert!(data.has_orientation());
    // Orientations are the plates' true ones.
    for s in &data.samples {
        let poses = problem.truth.root_from_links(&s.q);
        for p in &s.points {
            let truth = problem.world_from_root * poses[p.end];
            let err = rotation_error(&p.world_from_plate_rotation.unwrap(), &truth.rotation);
            assert!(err < 1e-9, "orientation off by {err} rad");
        }
    }
    let id = point_method(&head, &data).unwrap();
    let score = problem.score(&id.model);
    common::assert_exact_positions_and_directions(&score, "camera data through the file");
}

/// The relative difference (Frobenius norm) between `jacobian` and the central-difference
/// Jacobian of `camera`'s projection at `point_in_world`.
fn jacobian_error(
    camera: &rig::measure::camera::Camera,
    point_in_world: &Point3<f64>,
    jacobian: &nalgebra::Matrix2x3<f64>,
) -> f64 {
    // Central differences err by O(h²) (truncation) plus O(ε/h) (rounding): h = ε^(1/3) at the
    // point's scale (about 6e-6 m here) balances the two, far below the tolerance used.
    let h = f64::EPSILON.cbrt() * point_in_world.coords.norm().max(1.0);
    let mut numeric = nalgebra::Matrix2x3::zeros();
    for c in 0..3 {
        let mut step = Vector3::zeros();
        step[c] = h;
        let plus = camera.project(&(point_in_world + step)).expect("in front");
        let minus = camera.project(&(point_in_world - step)).expect("in front");
        numeric.set_column(c, &((plus - minus) / (2.0 * h)));
    }
    (numeric - jacobian).norm() / jacobian.norm()
}

#[test]
fn the_projection_jacobian_matches_central_differences() {
    use rig::measure::camera::{Camera, Intrinsics, StereoRig};
    // Both cameras of the paper's rig, and one turned about every axis so that no entry of its
    // rotation is zero or one.
    let rig = StereoRig::paper();
    let tilted = Camera {
        name: "tilted".to_string(),
        intrinsics: Intrinsics::paper(),
        world_from_camera: Isometry3::from_parts(
            Translation3::new(0.1, -0.05, 0.02),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
        ),
    };
    let tolerance = 1e-6;
    let mut rng = random::rng(21, 0);
    let mut worst: f64 = 0.0;
    for camera in [&rig.left, &rig.right, &tilted] {
        for k in 0..50 {
            // Points in the working volume, 0.8 to 2.5 m in front of the rig.
            let point = Point3::new(
                uniform(&mut rng, -0.3, 0.3),
                uniform(&mut rng, -0.3, 0.3),
                uniform(&mut rng, 0.8, 2.5),
            );
            let (px, jacobian) = camera.project_with_jacobian(&point).expect("in front");
            assert_eq!(Some(px), camera.project(&point), "{}", camera.name);
            let err = jacobian_error(camera, &point, &jacobian);
            assert!(
                err < tolerance,
                "{} camera at {point}: relative error {err:e} (analytic {jacobian})",
                camera.name
            );
            worst = worst.max(err);
            // The check can fail: one entry off by 1e-4 of the Jacobian's size is caught.
            let mut wrong = jacobian;
            wrong[(k % 2, k % 3)] += 1e-4 * jacobian.norm();
            assert!(jacobian_error(camera, &point, &wrong) > tolerance);
        }
    }
    println!("projection Jacobian against central differences: worst relative error {worst:e}");
}

#[test]
fn synth_counts_the_views_of_configurations_that_leave_no_sample() {
    use rig::experiment::synth::{SynthSpec, synthesize};
    let slider = rig::model::urdf::parse(common::SLIDER_URDF, "slider.urdf").unwrap();
    let spec = SynthSpec {
        samples_per_joint: 5,
        test_samples: 0,
        range_fraction: 1.0,
        instrument: Some(rig::measure::instrument::Instrument::from(
            MeasurementSystem::paper(ObservationModel::Gaussian { sigma_px: 0.1 }),
        )),
        ..SynthSpec::default()
    };
    let problem = synthesize(&slider, &spec).unwrap();
    // Commanded at -1, -0.5, 0, 0.5 and 1 m: the plate is seen only at 0, so one row is
    // written, but all five views were commanded (counting rows would say "1 of 1").
    assert_eq!(problem.data.samples.len(), 1);
    assert_eq!(problem.data.samples[0].q, vec![0.0]);
    assert_eq!(problem.views_commanded(), 5);
    assert_eq!(problem.views_measured(), 1);
    assert_eq!(problem.views.len(), 1);
    assert_eq!(problem.views[0].lost, vec![(ViewLoss::OutsideImage, 4)]);
}

#[test]
fn lost_plate_views_are_counted_by_group_and_cause() {
    // Pan swung to ±80°: the cameras see the plates too obliquely at the ends of its sweep.
    let text = "robot = \"../urdf/iis_head.urdf\"\ntrials = 2\n[nongeometric]\npreset = \"kinematic\"\n[camera]\nmodel = \"gaussian\"\nnoise_px = 0.1\n[plan]\nsamples_per_joint = 8\ntest_configurations = 5\n[plan.joints.pan]\nrange_deg = 80\n";
    let set = common::scenario(text, "scenarios/lost.toml");
    let (_, summary) = common::run_and_summarise(&set, 2);
    let p = &summary.points[0];
    let lost: usize = p.lost_views.iter().map(|l| l.views).sum();
    assert!(lost > 0, "{:?}", p.lost_views);
    assert_eq!(
        lost,
        p.views_commanded - p.views_measured,
        "{:?}",
        p.lost_views
    );
    assert!(
        p.lost_views
            .iter()
            .any(|l| l.group == "pan" && l.cause == ViewLoss::TooOblique),
        "{:?}",
        p.lost_views
    );
    // Every group named is one of the plan's.
    let robot = &set.points[0].robot;
    for l in &p.lost_views {
        assert!(
            l.group == "test" || robot.movable_index_by_name(&l.group).is_some(),
            "{l:?}"
        );
    }
    // And summary.json holds them.
    let json = serde_json::to_value(&summary).unwrap();
    assert!(
        json["points"][0]["lost_views"]
            .as_array()
            .is_some_and(|a| !a.is_empty())
    );
    // In a sweep, every point that lost views has its own table.
    let sweep = format!("{text}[sweep]\nkey = \"plan.joints.pan.range_deg\"\nvalues = [75, 80]\n");
    let set = common::scenario(&sweep, "scenarios/lost.toml");
    let (_, summary) = common::run_and_summarise(&set, 2);
    let printed = rig::report::tables(&summary);
    for (k, p) in summary.points.iter().enumerate() {
        assert!(!p.lost_views.is_empty(), "point {k}");
        let v = [75, 80][k];
        let header = format!(", at plan.joints.pan.range_deg = {v}), by group and cause:");
        assert!(printed.contains(&header), "{printed}");
    }
}

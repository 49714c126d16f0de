//! The physical robot against analytic expectations: rigid physics equals kinematics, a loaded
//! joint deflects by load/stiffness, backlash puts the link on the load's side or the side it was
//! driven from, a compliant link bends by the lumped-model amount, and runs are deterministic.

use crate::common;

use nalgebra::{Isometry3, Vector3};
use rig::model::robot::{LinkIndex, Robot};
use rig::physics::{PhysicalRobot, PhysicsError, SimSettings};
use rig::truth::nongeometric::{JointPhysics, LinkCompliance, NonGeometric};
use rig::truth::random::{self, uniform};

/// A one-joint robot: a 1 kg point-like mass at `arm` from a joint with `axis`.
fn pendulum(kind: &str, axis: &str, arm: [f64; 3]) -> Robot {
    let text = format!(
        r#"<robot name="pendulum">
          <link name="base"/>
          <link name="arm">
            <inertial><origin xyz="{} {} {}"/><mass value="1"/>
              <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
          </link>
          <link name="tip"/>
          <joint name="j" type="{kind}"><parent link="base"/><child link="arm"/>
            <axis xyz="{axis}"/><limit lower="-1" upper="1" effort="100" velocity="1"/></joint>
          <joint name="tip_mount" type="fixed"><parent link="arm"/><child link="tip"/>
            <origin xyz="{} {} {}"/></joint>
        </robot>"#,
        arm[0], arm[1], arm[2], arm[0], arm[1], arm[2]
    );
    rig::model::urdf::parse(&text, "pendulum.urdf").unwrap()
}

fn params_with(joint: JointPhysics) -> NonGeometric {
    let mut p = NonGeometric::ideal();
    p.default_revolute = joint;
    p.default_prismatic = joint;
    p
}

fn random_head_configs(robot: &Robot, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = random::rng(seed, 77);
    (0..n)
        .map(|_| {
            (0..robot.dof())
                .map(|m| {
                    let range = robot.movable(m).range();
                    uniform(&mut rng, 0.9 * range.lower, 0.9 * range.upper)
                })
                .collect()
        })
        .collect()
}

fn rotation_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    (a.rotation.inverse() * b.rotation).imag().norm() * 2.0
}

#[test]
fn rigid_physics_equals_kinematics_over_20_configurations() {
    // A perturbed head, so that no axis is exactly aligned with gravity.
    let nominal = common::robot("iis_head");
    let truth = rig::truth::perturb::perturb(&nominal, &Default::default(), 4);
    let mut phys =
        PhysicalRobot::new(&truth, &NonGeometric::ideal(), SimSettings::default()).unwrap();
    let mut worst_pos: f64 = 0.0;
    let mut worst_rot: f64 = 0.0;
    for q in random_head_configs(&truth, 20, 1) {
        let r = phys.move_to(&q).unwrap();
        assert_eq!(r.encoder, q);
        let fk = truth.root_from_links(&q);
        for (i, (a, b)) in truth.link_indices().zip(r.root_from_link.iter().zip(&fk)) {
            let d = (a.translation.vector - b.translation.vector).norm();
            let rot = rotation_error(a, b);
            if truth.leaf_links().contains(&i) {
                worst_pos = worst_pos.max(d);
                worst_rot = worst_rot.max(rot);
            }
            assert!(
                d < 1e-6 && rot < 10e-6,
                "link {}: {d} m, {rot} rad",
                truth.link(i).name
            );
        }
    }
    println!(
        "rigid head: plates within {:.3e} m and {:.3e} rad of kinematics",
        worst_pos, worst_rot
    );
    assert!(worst_pos < 1e-6 && worst_rot < 10e-6);
}

/// The static angle of a horizontal pendulum arm `l` (1 kg) on a spring `k`, commanded to 0,
/// with the link resting `offset` from the drive: `k (θ − offset) = m g l cos θ`.
fn pendulum_equilibrium(k: f64, l: f64, offset: f64) -> f64 {
    let mut theta = offset;
    for _ in 0..100 {
        theta = offset + 9.81 * l * theta.cos() / k;
    }
    theta
}

#[test]
fn a_loaded_joint_deflects_by_load_over_stiffness() {
    // Revolute: an arm along +x on a joint about +y; gravity turns it positively (tip down).
    let k = 200.0;
    let robot = pendulum("revolute", "0 1 0", [0.3, 0.0, 0.0]);
    let joint = JointPhysics {
        stiffness: k,
        backlash: 0.0,
        friction: 0.0,
    };
    let mut phys = PhysicalRobot::new(&robot, &params_with(joint), SimSettings::default()).unwrap();
    let r = phys.move_to(&[0.0]).unwrap();
    let expected = pendulum_equilibrium(k, 0.3, 0.0);
    let got = r.link_side[0];
    println!("revolute deflection {got} rad, analytic {expected} rad");
    assert!(
        (got - expected).abs() < 0.01 * expected,
        "{got} vs {expected}"
    );
    // Prismatic: a vertical slide carrying 1 kg sinks by m g / k.
    let k = 5e4;
    let robot = pendulum("prismatic", "0 0 1", [0.0, 0.0, 0.1]);
    let joint = JointPhysics {
        stiffness: k,
        backlash: 0.0,
        friction: 0.0,
    };
    let mut phys = PhysicalRobot::new(&robot, &params_with(joint), SimSettings::default()).unwrap();
    let r = phys.move_to(&[0.05]).unwrap();
    let sag = 0.05 - r.link_side[0];
    let expected = 9.81 / k;
    assert!(
        (sag - expected).abs() < 0.01 * expected,
        "sag {sag} vs {expected}"
    );
    let tip = r.root_from_link[robot.link_index("tip").unwrap()]
        .translation
        .z;
    assert!(
        (tip - (0.15 - expected)).abs() < 1e-3 * expected,
        "tip z {tip}"
    );
}

#[test]
fn a_loaded_joint_rests_on_the_loads_side_of_its_play() {
    let (k, delta) = (200.0, 0.01);
    let robot = pendulum("revolute", "0 1 0", [0.3, 0.0, 0.0]);
    let joint = JointPhysics {
        stiffness: k,
        backlash: delta,
        friction: 0.05,
    };
    let mut phys = PhysicalRobot::new(&robot, &params_with(joint), SimSettings::default()).unwrap();
    let expected = pendulum_equilibrium(k, 0.3, delta);
    for from in [-0.2, 0.2] {
        phys.move_to(&[from]).unwrap();
        let r = phys.move_to(&[0.0]).unwrap();
        let got = r.link_side[0];
        assert!(
            (got - expected).abs() < 1e-3 * delta,
            "approached from {from}: link at {got}, expected {expected}"
        );
        assert_eq!(r.encoder, vec![0.0], "the encoder reads the drive");
    }
    // Turned over, the load pushes the other way: an arm along -x rests at -δ.
    let robot = pendulum("revolute", "0 1 0", [-0.3, 0.0, 0.0]);
    let mut phys = PhysicalRobot::new(&robot, &params_with(joint), SimSettings::default()).unwrap();
    let r = phys.move_to(&[0.0]).unwrap();
    let expected = -pendulum_equilibrium(k, 0.3, delta);
    assert!(
        (r.link_side[0] - expected).abs() < 1e-3 * delta,
        "{}",
        r.link_side[0]
    );
}

#[test]
fn a_load_beyond_friction_on_the_trailing_side_keeps_the_link_on_its_side_where_it_is_below() {
    // A 0.3 m arm at 0.95 rad approached from below: its gravity load, 2.943·cos θ N·m, is
    // 1.83 N·m at the trailing side (0.90 rad), above the 1.71 N·m friction, and 1.59 N·m at the
    // load's side (1.00 rad), below it. The load pushes the link over, and nothing pushes it
    // back: it rests on the load's side (this ran out of backlash passes before).
    let delta = 0.05;
    let robot = pendulum("revolute", "0 1 0", [0.3, 0.0, 0.0]);
    let joint = JointPhysics {
        stiffness: 1e5,
        backlash: delta,
        friction: 0.58 * 9.81 * 0.3,
    };
    let mut params = NonGeometric::ideal();
    params.set_joint("j", joint);
    let mut phys = PhysicalRobot::new(&robot, &params, SimSettings::default()).unwrap();
    phys.move_to(&[0.5]).unwrap();
    let r = phys.move_to(&[0.95]).unwrap();
    let load = 9.81 * 0.3 * (0.95f64 + delta).cos();
    let expected = 0.95 + delta + load / 1e5;
    assert!(
        (r.link_side[0] - expected).abs() < 1e-6,
        "link at {}, expected {expected}",
        r.link_side[0]
    );
}

#[test]
fn an_unloaded_joint_rests_on_the_side_it_approached_from() {
    // A vertical axis: gravity gives no torque, so the link trails the drive.
    let (l, delta) = (0.3, 0.01);
    let robot = pendulum("revolute", "0 0 1", [l, 0.0, 0.0]);
    let joint = JointPhysics {
        stiffness: 200.0,
        backlash: delta,
        friction: 0.05,
    };
    let mut phys = PhysicalRobot::new(&robot, &params_with(joint), SimSettings::default()).unwrap();
    let tip = robot.link_index("tip").unwrap();
    phys.move_to(&[-0.2]).unwrap();
    let from_below = phys.move_to(&[0.0]).unwrap();
    phys.move_to(&[0.2]).unwrap();
    let from_above = phys.move_to(&[0.0]).unwrap();
    // Settled means every link moves less than 1e-10 per 1 ms step, which on this joint
    // (ω ≈ 47 rad/s) leaves up to about 2e-9 rad to go: well inside 1e-3·δ.
    assert!(
        (from_below.link_side[0] + delta).abs() < 1e-3 * delta,
        "{}",
        from_below.link_side[0]
    );
    assert!(
        (from_above.link_side[0] - delta).abs() < 1e-3 * delta,
        "{}",
        from_above.link_side[0]
    );
    let moved = (from_below.root_from_link[tip].translation.vector
        - from_above.root_from_link[tip].translation.vector)
        .norm();
    let expected = 2.0 * l * delta.sin();
    assert!(
        (moved - expected).abs() < 0.01 * expected,
        "{moved} vs {expected}"
    );

    // The same on the head's left vergence joint (realistic play, tilt level): the plate, 60 mm
    // from the axis, moves by 2·δ·r between the two approaches.
    let head = common::robot("iis_head");
    let params = NonGeometric::realistic_head();
    let delta = params
        .joint(&head, head.movable_index_by_name("verge_left").unwrap())
        .backlash;
    let mut phys = PhysicalRobot::new(&head, &params, SimSettings::default()).unwrap();
    let m = head.movable_index_by_name("verge_left").unwrap();
    let plate = head.link_index("plate_left").unwrap();
    let at = |value: f64, phys: &mut PhysicalRobot| {
        let mut q = head.home();
        q[m] = value;
        phys.move_to(&q).unwrap()
    };
    at(-0.3, &mut phys);
    let below = at(0.0, &mut phys);
    at(0.3, &mut phys);
    let above = at(0.0, &mut phys);
    let moved = (below.root_from_link[plate].translation.vector
        - above.root_from_link[plate].translation.vector)
        .norm();
    let expected = 2.0 * 0.06 * delta;
    println!(
        "vergence play: plate moves {:.2} µm, expected {:.2} µm",
        moved * 1e6,
        expected * 1e6
    );
    assert!(
        (moved - expected).abs() < 0.01 * expected,
        "{moved} vs {expected}"
    );
}

#[test]
fn a_compliant_link_bends_by_the_lumped_model_amount() {
    // The left camera mount bends about its root under its own weight and the plate's.
    let head = common::robot("iis_head");
    let link = head.link_index("verge_left_link").unwrap();
    let plate = head.link_index("plate_left").unwrap();
    let k = 300.0;
    let plate_at = |stiffness: f64| {
        let mut params = NonGeometric::ideal();
        params.links.push(LinkCompliance {
            link: "verge_left_link".into(),
            stiffness: [stiffness, stiffness, 4.0 * stiffness],
        });
        let mut phys = PhysicalRobot::new(&head, &params, SimSettings::default()).unwrap();
        let r = phys.move_to(&head.home()).unwrap();
        r.root_from_link[plate].translation.vector
    };
    let stiff = plate_at(k);
    let soft = plate_at(k / 2.0);
    // Lumped model: gravity moment about the link root, in the link frame, over the stiffness.
    let q = head.home();
    let poses = head.root_from_links(&q);
    let root = poses[link];
    let mut torque = Vector3::zeros();
    for i in [link, plate] {
        let inertial = head.link(i).inertial.as_ref().unwrap();
        let com = (poses[i] * inertial.link_from_inertial).translation.vector;
        torque +=
            (com - root.translation.vector).cross(&Vector3::new(0.0, 0.0, -9.81 * inertial.mass));
    }
    let torque_in_link = root.rotation.inverse() * torque;
    let theta_in_link = Vector3::new(
        torque_in_link.x / k,
        torque_in_link.y / k,
        torque_in_link.z / (4.0 * k),
    );
    let theta = root.rotation * theta_in_link;
    let lever = poses[plate].translation.vector - root.translation.vector;
    // Halving the stiffness adds one more θ(k) of bending.
    let predicted = theta.cross(&lever);
    let measured = soft - stiff;
    println!(
        "camera mount: halving k moves the plate by {:.3} µm, lumped model {:.3} µm",
        measured.norm() * 1e6,
        predicted.norm() * 1e6
    );
    assert!(
        (measured - predicted).norm() < 0.05 * predicted.norm(),
        "measured {measured:?}, predicted {predicted:?}"
    );
}

#[test]
fn the_same_commands_give_bit_identical_poses() {
    let head = common::robot("iis_head");
    let truth = rig::truth::perturb::perturb(&head, &Default::default(), 2);
    let run = || {
        let mut phys = PhysicalRobot::new(
            &truth,
            &NonGeometric::realistic_head(),
            SimSettings::default(),
        )
        .unwrap();
        random_head_configs(&truth, 5, 9)
            .iter()
            .map(|q| phys.move_to(q).unwrap().root_from_link)
            .collect::<Vec<_>>()
    };
    let a = run();
    let b = run();
    assert_eq!(a, b);
}

/// The mean and the largest distance of the links `ends` from where kinematics puts them, over
/// `configs`, with physics `params`, metres.
fn deviation_from_kinematics(
    robot: &Robot,
    params: &NonGeometric,
    configs: &[Vec<f64>],
    ends: &[LinkIndex],
) -> (f64, f64) {
    let mut phys = PhysicalRobot::new(robot, params, SimSettings::default()).unwrap();
    let mut worst: f64 = 0.0;
    let mut sum = 0.0;
    let mut n = 0.0;
    for q in configs {
        let r = phys.move_to(q).unwrap();
        let fk = robot.root_from_links(q);
        for &p in ends {
            let d = (r.root_from_link[p].translation.vector - fk[p].translation.vector).norm();
            worst = worst.max(d);
            sum += d;
            n += 1.0;
        }
    }
    (sum / n, worst)
}

#[test]
fn realistic_head_deviates_from_kinematics_by_tenths_of_a_millimetre() {
    let head = common::robot("iis_head");
    let configs = random_head_configs(&head, 20, 3);
    let params = NonGeometric::realistic_head();
    let (mean, worst) = deviation_from_kinematics(&head, &params, &configs, &head.leaf_links());
    println!(
        "realistic head: plate deviation from kinematics mean {:.1} µm, max {:.1} µm",
        mean * 1e6,
        worst * 1e6
    );
    assert!(worst < 0.5e-3, "max deviation {} mm", worst * 1e3);
    assert!(
        mean > 0.02e-3,
        "mean deviation {} mm: no non-geometric error?",
        mean * 1e3
    );
}

#[test]
fn the_derived_preset_deflects_an_arm_by_tens_to_hundreds_of_micrometres() {
    // Servo stiffness from the effort limits (0.1° at the limit): the six-joint arm's tool
    // deflects as a real arm's does, not by the 100 mm the head's 500 N·m/rad would give.
    let arm = common::robot("arm6");
    let params = NonGeometric::realistic(&arm);
    assert_eq!(params, NonGeometric::derived(&arm));
    let configs = random_head_configs(&arm, 30, 4);
    let tool = [arm.link_index("tool0").unwrap()];
    let (mean, worst) = deviation_from_kinematics(&arm, &params, &configs, &tool);
    println!(
        "arm6, derived preset: tool deviation from kinematics mean {:.1} µm, max {:.1} µm over 30 random configurations",
        mean * 1e6,
        worst * 1e6
    );
    assert!(mean > 20e-6 && mean < 500e-6, "mean {} µm", mean * 1e6);
    assert!(worst < 1.5e-3, "max {} µm", worst * 1e6);
    // Each joint's stiffness is its effort limit over 0.1°; the continuous wrist without an
    // effort limit is driven like the wrist before it.
    let k = |name: &str| {
        let m = arm.movable_index_by_name(name).unwrap();
        params.joint(&arm, m).stiffness
    };
    let rated = 0.1f64.to_radians();
    assert!((k("shoulder_lift") - 150.0 / rated).abs() < 1e-6);
    assert!((k("wrist_3") - 28.0 / rated).abs() < 1e-6);
}

#[test]
fn bad_parameters_and_unsettled_runs_are_errors_naming_the_culprit() {
    let head = common::robot("iis_head");
    let mut params = NonGeometric::ideal();
    params.set_joint(
        "tilt",
        JointPhysics {
            stiffness: -1.0,
            backlash: 0.0,
            friction: 0.0,
        },
    );
    let e = PhysicalRobot::new(&head, &params, SimSettings::default())
        .err()
        .unwrap();
    assert_eq!(
        e.to_string(),
        "joint 'tilt' stiffness must be from 1e-3 to 1e15 N·m/rad (got -1)"
    );
    let mut params = NonGeometric::ideal();
    params.set_joint("tlit", JointPhysics::rigid());
    let e = PhysicalRobot::new(&head, &params, SimSettings::default())
        .err()
        .unwrap();
    assert!(e.to_string().contains("joint 'tlit'"), "{e}");
    let mut params = NonGeometric::ideal();
    params.links.push(LinkCompliance {
        link: "bracket".into(),
        stiffness: [1.0; 3],
    });
    let e = PhysicalRobot::new(&head, &params, SimSettings::default())
        .err()
        .unwrap();
    assert!(e.to_string().contains("link 'bracket'"), "{e}");

    let settings = SimSettings {
        max_settle_steps: 3,
        ..SimSettings::default()
    };
    let e = PhysicalRobot::new(&head, &NonGeometric::realistic_head(), settings)
        .err()
        .unwrap();
    match &e {
        PhysicsError::NotSettled {
            joint,
            configuration,
            ..
        } => {
            assert!(
                head.movable_index_by_name(joint).is_some(),
                "names a joint: {e}"
            );
            assert!(
                configuration.contains("pan=0"),
                "names the configuration: {e}"
            );
        }
        other => panic!("expected NotSettled, got {other}"),
    }
    let mut phys =
        PhysicalRobot::new(&head, &NonGeometric::ideal(), SimSettings::default()).unwrap();
    let e = phys.move_to(&[0.0; 3]).unwrap_err();
    assert_eq!(e.to_string(), "a configuration needs 6 joint values, got 3");
    let mut q = head.home();
    q[2] = f64::NAN;
    let e = phys.move_to(&q).unwrap_err();
    assert_eq!(
        e.to_string(),
        "joint 'pan': commanded value NaN is not finite"
    );
}

#[test]
fn backlash_passes_that_run_out_are_an_error_naming_the_joint() {
    // A horizontal arm whose gravity load (9.81 × 0.3 = 2.943 N·m) lies 1 % above the friction:
    // inside the ±2 % band where the kinematic prediction is not trusted, so the first pass
    // guesses the trailing side (0 before any move) and the second puts the link on +δ.
    let robot = pendulum("revolute", "0 1 0", [0.3, 0.0, 0.0]);
    let joint = JointPhysics {
        stiffness: 200.0,
        backlash: 0.01,
        friction: 9.81 * 0.3 / 1.01,
    };
    let params = params_with(joint);
    let mut phys = PhysicalRobot::new(&robot, &params, SimSettings::default()).unwrap();
    let r = phys.move_to(&[0.0]).unwrap();
    let expected = pendulum_equilibrium(200.0, 0.3, 0.01);
    assert!(
        (r.link_side[0] - expected).abs() < 1e-3 * 0.01,
        "{} vs {expected}",
        r.link_side[0]
    );
    // The first move (to home, from the zero configuration) needed two passes.
    let fresh_passes = |max_backlash_passes| {
        let settings = SimSettings {
            max_backlash_passes,
            ..SimSettings::default()
        };
        PhysicalRobot::new(&robot, &params, settings)
    };
    assert!(fresh_passes(2).is_ok());
    let e = fresh_passes(1).err().unwrap();
    match &e {
        PhysicsError::BacklashUnresolved {
            joint,
            configuration,
            passes,
        } => {
            assert_eq!(joint, "j");
            assert_eq!(configuration, "j=0");
            assert_eq!(*passes, 1);
        }
        other => panic!("expected BacklashUnresolved, got {other}"),
    }
    assert_eq!(
        e.to_string(),
        "the backlash of joint 'j' did not come to rest on one side at (j=0) within 1 settling passes"
    );
    // No passes at all is not a setting.
    let e = fresh_passes(0).err().unwrap();
    assert_eq!(
        e.to_string(),
        "simulation settings: max_backlash_passes must be at least 1"
    );
}

#[test]
fn settling_from_the_predicted_equilibrium_agrees_with_simulating_the_moves() {
    // The head with realistic backlash and compliance at 100 random configurations: placed at
    // its predicted equilibrium and settled (the default), against the moves simulated and
    // settled (as before issue 15). The same poses within 1e-8 m, in a fraction of the steps.
    let head = common::robot("iis_head");
    let params = NonGeometric::realistic_head();
    let configs = random_head_configs(&head, 100, 11);
    let run = |warm_start: bool| {
        let settings = SimSettings {
            warm_start,
            ..SimSettings::default()
        };
        let mut phys = PhysicalRobot::new(&head, &params, settings).unwrap();
        let mut steps = 0;
        let poses: Vec<Vec<Isometry3<f64>>> = configs
            .iter()
            .map(|q| {
                let r = phys.move_to(q).unwrap();
                steps += r.move_steps + r.settle_steps;
                r.root_from_link
            })
            .collect();
        (poses, steps)
    };
    let (warm, warm_steps) = run(true);
    let (moved, moved_steps) = run(false);
    let worst = warm
        .iter()
        .zip(&moved)
        .flat_map(|(a, b)| a.iter().zip(b))
        .map(|(a, b)| (a.translation.vector - b.translation.vector).norm())
        .fold(0.0, f64::max);
    println!(
        "100 random configurations: largest pose difference {worst:e} m; {} steps per configuration from the predicted equilibrium, {} simulating the moves",
        warm_steps / 100,
        moved_steps / 100
    );
    assert!(worst < 1e-8, "{worst:e} m");
    assert!(
        warm_steps * 3 < moved_steps,
        "{warm_steps} against {moved_steps}"
    );
}

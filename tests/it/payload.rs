//! Payloads (`rig sim --payload`, `rig::model::payload`): the deflection a payload causes in the
//! physics is its static load over each servo's stiffness, and a payload beyond a joint's effort
//! limit is refused naming the joint and the load.

use nalgebra::Vector3;

use rig::model::loads::static_loads;
use rig::model::payload::{Payload, attach, check_effort};
use rig::physics::{PhysicalRobot, SimSettings};
use rig::truth::nongeometric::NonGeometric;

use crate::common;

#[test]
fn a_payloads_deflection_is_its_load_over_each_servos_stiffness() {
    let robot = common::robot("arm6");
    let params = NonGeometric::derived(&robot);
    let payload = Payload {
        link: "tool0".into(),
        mass_kg: 2.0,
        link_from_mass: Vector3::new(0.02, 0.0, 0.05),
        box_m: None,
    };
    let (loaded, _) = attach(&robot, &payload).unwrap();
    let q = vec![0.3, -0.5, 0.7, 0.2, 0.4, -0.3];
    let mut without = PhysicalRobot::new(&robot, &params, SimSettings::default()).unwrap();
    let mut with = PhysicalRobot::new(&loaded, &params, SimSettings::default()).unwrap();
    let (a, b) = (with.move_to(&q).unwrap(), without.move_to(&q).unwrap());
    let g = params.gravity;
    let extra: Vec<f64> = (static_loads(&loaded, &q, g).iter())
        .zip(static_loads(&robot, &q, g))
        .map(|(l, l0)| l - l0)
        .collect();
    for (m, load) in extra.iter().enumerate() {
        let k = params.joint(&robot, m).stiffness;
        let deflection = a.link_side[m] - b.link_side[m];
        let expected = load / k;
        println!(
            "{}: {:.3} µrad, load/k {:.3} µrad",
            robot.movable(m).name,
            deflection * 1e6,
            expected * 1e6
        );
        assert!(
            (deflection - expected).abs() <= 0.01 * expected.abs() + 1e-8,
            "joint {m}: {deflection} rad against {expected} rad"
        );
    }
    assert!(
        extra.iter().any(|l| l.abs() > 1.0),
        "the payload loads the arm: {extra:?}"
    );
}

#[test]
fn rig_sim_shows_a_payloads_deflection_and_refuses_one_beyond_the_effort_limits() {
    let dir = tempfile::tempdir().unwrap();
    let urdf = common::crate_path("urdf/arm6.urdf");
    let urdf = urdf.to_str().unwrap();
    let sim = |payload: &str| {
        common::run_rig(
            dir.path(),
            &[
                "sim",
                "--urdf",
                urdf,
                "--preset",
                "derived",
                "--q",
                "shoulder_lift=-0.5,elbow=0.7",
                "--payload",
                payload,
            ],
        )
    };
    let (ok, out, err) = sim("tool0=2,0,0,50");
    assert!(ok, "{err}");
    assert!(
        out.contains("the deflection a payload of 2 kg on 'tool0' causes"),
        "{out}"
    );
    assert!(out.contains("the payload's point moves"), "{out}");
    let (ok, _, err) = sim("tool0=500");
    assert!(!ok);
    assert!(
        err.contains("loads joint 'shoulder_lift' with")
            && err.contains("beyond its effort limit of 150 N·m"),
        "{err}"
    );
    for (bad, wanted) in [
        ("nope=2", "'nope' is not a link of robot 'arm6'"),
        ("tool0=-1", "payload mass must be more than 0"),
        ("tool0=2,1", "give LINK=KG or LINK=KG,X,Y,Z"),
        ("tool0", "give LINK=KG"),
        ("tool0=x", "--payload 'tool0=x'"),
    ] {
        let (ok, _, err) = sim(bad);
        assert!(!ok && err.contains(wanted), "{bad}: {err}");
    }
    // The library refuses it the same way.
    let robot = common::robot("arm6");
    let heavy = Payload {
        link: "tool0".into(),
        mass_kg: 500.0,
        link_from_mass: Vector3::zeros(),
        box_m: None,
    };
    let (loaded, _) = attach(&robot, &heavy).unwrap();
    assert!(check_effort(&loaded, &heavy, &[0.0, -0.5, 0.7, 0.0, 0.0, 0.0], 9.81).is_err());
}

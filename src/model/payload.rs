//! Payloads: a known mass carried rigidly by a link, as elastostatic calibration loads a robot
//! (docs/guide/sim.md, `rig sim --payload`). A payload is a link of its own on a fixed joint
//! to its carrier, its mass a point at its offset (the inertia of a 1 mm sphere of that mass,
//! [`POINT_RADIUS_M`], so that the physics has a body to move, or a given box's), added to a copy of the robot
//! ([`attach`]); everything that reads the robot's masses (the physics, the static loads)
//! then carries it. A payload the robot cannot hold is refused, naming the joint whose static
//! load would exceed its URDF effort limit ([`check_effort`]).

use nalgebra::{Isometry3, Matrix3, Translation3, Vector3};

use crate::check;
use crate::model::loads::static_loads;
use crate::model::robot::{Inertial, Joint, JointKind, Link, LinkIndex, Robot, RobotError};

/// The radius of the sphere whose inertia a point payload takes, m.
pub const POINT_RADIUS_M: f64 = 1e-3;
/// The farthest a payload's centre of mass may sit from its link's origin along each axis, and
/// the largest edge of a payload box, m.
pub const MAX_PAYLOAD_EXTENT_M: f64 = 10.0;

/// A payload: `mass_kg` at `link_from_mass` (m, in the carrier's frame) on the link `link`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Payload {
    pub link: String,
    pub mass_kg: f64,
    pub link_from_mass: Vector3<f64>,
    /// A box's edges along the carrier's axes, m, for its inertia (none: a point mass, the
    /// inertia of a [`POINT_RADIUS_M`] sphere). Only the physics's motion feels it: the static
    /// loads are the mass's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub box_m: Option<Vector3<f64>>,
}

/// Why a payload cannot be carried.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PayloadError {
    #[error("payload link '{link}' is not a link of robot '{robot}' ({links})")]
    UnknownLink {
        link: String,
        robot: String,
        links: String,
    },
    #[error("payload mass must be more than 0 and at most {} kg (got {})", check::show(check::MAX_MASS_KG), check::given(*.mass_kg))]
    Mass { mass_kg: f64 },
    #[error("payload offset must be within ±10 m (got {} m)", check::given(*.offset_m))]
    Offset { offset_m: f64 },
    #[error("a payload box's edges must be from 1 mm to 10 m (got {} m)", check::given(*.edge_m))]
    Box { edge_m: f64 },
    #[error(
        "a payload box of {} kg with these edges has a moment of inertia of {} kg·m², beyond the {} kg·m² the rig accepts",
        check::show(*.mass_kg), check::show(*.inertia), check::show(check::MAX_INERTIA_KG_M2)
    )]
    Inertia { mass_kg: f64, inertia: f64 },
    #[error("the robot with the payload: {0}")]
    Robot(#[from] RobotError),
    #[error(
        "a payload of {} kg on '{link}' loads joint '{joint}' with {} {unit} at {at}, beyond its effort limit of {} {unit}",
        check::show(*.mass_kg),
        check::show(*.load),
        check::show(*.limit)
    )]
    Effort {
        mass_kg: f64,
        link: String,
        joint: String,
        /// Its static load, N·m or N.
        load: f64,
        limit: f64,
        unit: &'static str,
        /// The configuration, in words.
        at: String,
    },
}

/// `robot` with `payload` as a link of its own (named `payload`, or `payload_2`, … where the
/// robot has one), and that link's index.
pub fn attach(robot: &Robot, payload: &Payload) -> Result<(Robot, LinkIndex), PayloadError> {
    check_payload(robot, payload)?;
    let mut name = "payload".to_string();
    let mut k = 1;
    while robot.link_index(&name).is_some() {
        k += 1;
        name = format!("payload_{k}");
    }
    let m = payload.mass_kg;
    let inertia = inertia_of(payload)?;
    let mut links: Vec<Link> = robot.links().to_vec();
    links.push(Link {
        name: name.clone(),
        inertial: Some(Inertial {
            link_from_inertial: Isometry3::identity(),
            mass: m,
            inertia,
        }),
        visuals: vec![],
        collisions: vec![],
    });
    let mut joints: Vec<Joint> = robot.joints().to_vec();
    joints.push(Joint {
        name: format!("{name}_mount"),
        kind: JointKind::Fixed,
        parent: payload.link.clone(),
        child: name.clone(),
        parent_from_joint: Isometry3::from_parts(
            Translation3::from(payload.link_from_mass),
            Default::default(),
        ),
        dynamics: None,
        mimic: None,
    });
    let with = Robot::new(robot.name(), links, joints, robot.materials().to_vec())?;
    let index = with
        .link_index(&name)
        .ok_or_else(|| PayloadError::UnknownLink {
            link: name.clone(),
            robot: robot.name().to_string(),
            links: String::new(),
        })?;
    Ok((with, index))
}

/// Refuses a payload on no link of `robot`, of a mass out of range, or placed or shaped beyond
/// [`MAX_PAYLOAD_EXTENT_M`].
fn check_payload(robot: &Robot, payload: &Payload) -> Result<(), PayloadError> {
    if robot.link_index(&payload.link).is_none() {
        let links: Vec<&str> = robot.links().iter().map(|l| l.name.as_str()).collect();
        return Err(PayloadError::UnknownLink {
            link: payload.link.clone(),
            robot: robot.name().to_string(),
            links: links.join(", "),
        });
    }
    if !check::within(payload.mass_kg, f64::MIN_POSITIVE, check::MAX_MASS_KG) {
        return Err(PayloadError::Mass {
            mass_kg: payload.mass_kg,
        });
    }
    if let Some(&v) = (payload.link_from_mass.iter())
        .find(|v| !check::within(**v, -MAX_PAYLOAD_EXTENT_M, MAX_PAYLOAD_EXTENT_M))
    {
        return Err(PayloadError::Offset { offset_m: v });
    }
    if let Some(&v) = (payload.box_m.iter().flatten())
        .find(|v| !check::within(**v, POINT_RADIUS_M, MAX_PAYLOAD_EXTENT_M))
    {
        return Err(PayloadError::Box { edge_m: v });
    }
    Ok(())
}

/// The inertia of `payload` about its centre of mass: a solid box's, `m (b² + c²) / 12` about
/// its first edge and so on, or a [`POINT_RADIUS_M`] sphere's; refused beyond
/// [`check::MAX_INERTIA_KG_M2`].
fn inertia_of(payload: &Payload) -> Result<Matrix3<f64>, PayloadError> {
    let m = payload.mass_kg;
    let inertia = match payload.box_m {
        Some(e) => {
            Matrix3::from_diagonal(&Vector3::new(
                e.y * e.y + e.z * e.z,
                e.x * e.x + e.z * e.z,
                e.x * e.x + e.y * e.y,
            )) * (m / 12.0)
        }
        None => Matrix3::identity() * (0.4 * m * POINT_RADIUS_M * POINT_RADIUS_M),
    };
    let largest = inertia.diagonal().max();
    if largest > check::MAX_INERTIA_KG_M2 {
        return Err(PayloadError::Inertia {
            mass_kg: m,
            inertia: largest,
        });
    }
    Ok(inertia)
}

/// Refuses `payload` (attached in `with`) when at configuration `q` some joint's static load
/// under gravity `gravity` (m/s², along the root's −z) exceeds its URDF effort limit (joints
/// without one are not checked).
pub fn check_effort(
    with: &Robot,
    payload: &Payload,
    q: &[f64],
    gravity: f64,
) -> Result<(), PayloadError> {
    let loads = static_loads(with, q, gravity);
    for (m, load) in loads.iter().enumerate() {
        let joint = with.movable(m);
        let limit = joint.kind.limits().map_or(0.0, |l| l.effort);
        if limit > 0.0 && load.abs() > limit {
            let motion = with.movable_motion(m);
            let at: Vec<String> = (0..with.dof())
                .map(|j| {
                    let mj = with.movable_motion(j);
                    format!(
                        "{} = {}{}",
                        with.movable(j).name,
                        check::show(q[j] / mj.user_scale()),
                        mj.user_unit_suffix()
                    )
                })
                .collect();
            return Err(PayloadError::Effort {
                mass_kg: payload.mass_kg,
                link: payload.link.clone(),
                joint: joint.name.clone(),
                load: load.abs(),
                limit,
                unit: load_unit(motion),
                at: at.join(", "),
            });
        }
    }
    Ok(())
}

/// The unit of a joint's load: N·m about a revolute axis, N along a prismatic one.
fn load_unit(motion: crate::model::robot::Motion) -> &'static str {
    match motion {
        crate::model::robot::Motion::Rotary => "N·m",
        crate::model::robot::Motion::Linear => "N",
    }
}

/// What bounds the load a payload may put on a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum LoadLimit {
    /// The joint's URDF effort limit.
    Effort,
    /// The largest static load the physics simulates: the servo's stiffness times the largest
    /// deflection ([`crate::physics::MAX_DEFLECTION_RAD`], `_M`).
    Deflection,
}

/// The heaviest payload a robot can carry at a place, and what bounds it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Rating {
    /// kg.
    pub mass_kg: f64,
    /// The joint whose limit it reaches.
    pub joint: String,
    /// That limit on the joint's load, in `unit`.
    pub limit: f64,
    /// `N·m` (a revolute joint) or `N`.
    pub unit: &'static str,
    /// Which limit it is.
    pub bound: LoadLimit,
    /// The configuration (index into those given) where it reaches it.
    pub at: usize,
}

impl Rating {
    /// The refusal of a payload `what` (`40 kg on 'plate_left'`) heavier than the rating, which
    /// it reaches `at` (`a planned configuration`): `… is too heavy: at … joint 'tilt' reaches
    /// its effort limit of 20 N·m at 25.4 kg`.
    pub fn too_heavy(&self, what: &str, at: &str) -> String {
        format!(
            "{what} is too heavy: at {at} {} at {} kg",
            self.reached(),
            check::show(self.mass_kg)
        )
    }

    /// What it reaches, in words: `joint 'tilt' reaches its effort limit of 20 N·m`.
    pub fn reached(&self) -> String {
        match self.bound {
            LoadLimit::Effort => format!(
                "joint '{}' reaches its effort limit of {} {}",
                self.joint,
                check::show(self.limit),
                self.unit
            ),
            LoadLimit::Deflection => format!(
                "joint '{}' reaches the largest deflection the rig simulates (a load of {} {} on its servo)",
                self.joint,
                check::show(self.limit),
                self.unit
            ),
        }
    }
}

/// What the limits make of a payload at a place.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub enum Rated {
    /// At most this heavy.
    Bound(Rating),
    /// The payload loads a joint, but no limit bounds it.
    Unbounded,
    /// The payload loads no joint at any configuration given (a link no joint moves, or a
    /// weight along every axis it hangs from).
    LoadsNoJoint,
}

/// Every movable joint's URDF effort limit as a [`LoadLimit::Effort`] (0: none).
pub fn effort_limits(robot: &Robot) -> Vec<(f64, LoadLimit)> {
    (0..robot.dof())
        .map(|m| {
            let effort = robot.movable(m).kind.limits().map_or(0.0, |l| l.effort);
            (effort, LoadLimit::Effort)
        })
        .collect()
}

/// The heaviest mass `robot` can carry at `link_from_mass` on `link` at every configuration of
/// `configurations` without a joint's static load (under `gravity`, m/s²) passing its limit in
/// `limits` (per movable joint, the largest |load| and what it is; 0 for none): a joint's load
/// is affine in the mass. A rating of 0 where the robot's own weight already passes a limit.
pub fn rating(
    robot: &Robot,
    (link, link_from_mass): (&str, &Vector3<f64>),
    configurations: &[Vec<f64>],
    gravity: f64,
    limits: &[(f64, LoadLimit)],
) -> Result<Rated, PayloadError> {
    let unit = Payload {
        link: link.to_string(),
        mass_kg: 1.0,
        link_from_mass: *link_from_mass,
        box_m: None,
    };
    let (with, _) = attach(robot, &unit)?;
    let (mut best, mut loads_a_joint): (Option<Rating>, bool) = (None, false);
    for (at, q) in configurations.iter().enumerate() {
        let own = static_loads(robot, q, gravity);
        let loaded = static_loads(&with, q, gravity);
        for (m, &(limit, bound)) in limits.iter().enumerate().take(robot.dof()) {
            let per_kg = loaded[m] - own[m];
            if per_kg.abs() < 1e-12 {
                continue;
            }
            loads_a_joint = true;
            if !(limit > 0.0 && limit.is_finite()) {
                continue;
            }
            // |own + per_kg·mass| ≤ limit, the mass growing the load in per_kg's direction.
            let mass_kg = ((limit - own[m] * per_kg.signum()) / per_kg.abs()).max(0.0);
            if best.as_ref().is_none_or(|b| mass_kg < b.mass_kg) {
                best = Some(Rating {
                    mass_kg,
                    joint: robot.movable(m).name.clone(),
                    limit,
                    unit: load_unit(robot.movable_motion(m)),
                    bound,
                    at,
                });
            }
        }
    }
    Ok(match (best, loads_a_joint) {
        (Some(r), _) => Rated::Bound(r),
        (None, true) => Rated::Unbounded,
        (None, false) => Rated::LoadsNoJoint,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_payload_adds_its_weight_times_its_lever_to_every_joint_that_carries_it() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/arm6.urdf");
        let robot = crate::model::urdf::load(&path).unwrap();
        let q = vec![0.0, -0.5, 0.7, 0.2, 0.4, 0.0];
        let payload = Payload {
            link: "tool0".into(),
            mass_kg: 2.0,
            link_from_mass: Vector3::new(0.0, 0.0, 0.05),
            box_m: None,
        };
        let (with, index) = attach(&robot, &payload).unwrap();
        assert_eq!(with.link(index).name, "payload");
        let (before, after) = (
            static_loads(&robot, &q, 9.81),
            static_loads(&with, &q, 9.81),
        );
        // The payload's own load: its weight about each axis, through the rigid kinematics.
        let poses = with.root_from_links(&q);
        let at = poses[index.get()].translation.vector;
        let weight = Vector3::new(0.0, 0.0, -9.81 * 2.0);
        for m in 0..robot.dof() {
            let (axis, origin) = crate::model::loads::axis_in_root(&with, &poses, m);
            let expected = axis.dot(&(at - origin).cross(&weight));
            assert!((after[m] - before[m] - expected).abs() < 1e-9, "joint {m}");
        }
        // Beyond the effort limits: refused naming the joint.
        let heavy = Payload {
            mass_kg: 1e4,
            ..payload.clone()
        };
        let (with, _) = attach(&robot, &heavy).unwrap();
        let e = check_effort(&with, &heavy, &q, 9.81)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("loads joint 'shoulder_lift'") && e.contains("effort limit"),
            "{e}"
        );
        // A box's inertia: m (b² + c²) / 12 about its first edge, and so on.
        let boxed = Payload {
            box_m: Some(Vector3::new(0.1, 0.2, 0.3)),
            ..payload.clone()
        };
        let (with, index) = attach(&robot, &boxed).unwrap();
        let inertia = with.link(index).inertial.as_ref().unwrap().inertia;
        let expected = Vector3::new(0.13, 0.10, 0.05) * (2.0 / 12.0);
        assert!((inertia.diagonal() - expected).norm() < 1e-15, "{inertia}");
        let e = attach(
            &robot,
            &Payload {
                link: "nope".into(),
                ..payload
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("'nope' is not a link"));
    }
}

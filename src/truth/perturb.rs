//! The perturbation that turns a nominal robot into the "true" one, known only to the rig.
//!
//! Every joint's origin is moved and turned by small Gaussian errors, every movable joint's axis
//! is tilted, and every revolute joint gets an encoder zero offset (its origin turned about its
//! own axis). The specification holds standard deviations, in millimetres and degrees at this
//! edge; draws come from the seeded [`crate::truth::random`] stream `TRUTH` in joint declaration order,
//! nine per joint whatever its type, so one joint's draws never shift another's.

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::model::geometry::perpendicular_basis;
use crate::model::robot::Robot;
use crate::truth::random::{self, normal};

/// Standard deviations of the geometric errors of the true robot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerturbationSpec {
    /// Per axis, of every joint origin's position, mm.
    pub origin_mm: f64,
    /// Per axis, of every joint origin's orientation (a small rotation vector), degrees.
    pub origin_deg: f64,
    /// Per perpendicular direction, of every movable joint's axis tilt, degrees.
    pub axis_deg: f64,
    /// Of every revolute joint's encoder zero, degrees.
    pub encoder_deg: f64,
}

impl Default for PerturbationSpec {
    /// Errors of a carefully machined small head: 1 mm, 0.5°, 0.5°, 1°.
    fn default() -> Self {
        PerturbationSpec {
            origin_mm: 1.0,
            origin_deg: 0.5,
            axis_deg: 0.5,
            encoder_deg: 1.0,
        }
    }
}

impl PerturbationSpec {
    /// No error at all: the true robot is the nominal one.
    pub fn none() -> Self {
        PerturbationSpec {
            origin_mm: 0.0,
            origin_deg: 0.0,
            axis_deg: 0.0,
            encoder_deg: 0.0,
        }
    }

    /// Checks that every deviation is finite, non-negative and at most its bound
    /// ([`PerturbationSpec::MAX`]); gives the field at fault and what is wrong with it.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let max = Self::MAX;
        for (name, v, hi) in [
            ("origin_mm", self.origin_mm, max.origin_mm),
            ("origin_deg", self.origin_deg, max.origin_deg),
            ("axis_deg", self.axis_deg, max.axis_deg),
            ("encoder_deg", self.encoder_deg, max.encoder_deg),
        ] {
            if !crate::check::within(v, 0.0, hi) {
                return Err((
                    name,
                    format!(
                        "must be a number from 0 to {} (got {})",
                        crate::check::show(hi),
                        crate::check::given(v)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The largest deviations accepted: a metre, and angles that keep the axes in the same
    /// half-space.
    pub const MAX: PerturbationSpec = PerturbationSpec {
        origin_mm: 1000.0,
        origin_deg: 90.0,
        axis_deg: 45.0,
        encoder_deg: 180.0,
    };
}

/// The true robot: `nominal` with errors drawn from `spec` and `seed`.
pub fn perturb(nominal: &Robot, spec: &PerturbationSpec, seed: u64) -> Robot {
    let mut rng = random::rng(seed, random::stream::TRUTH);
    let mut truth = nominal.clone();
    let pos = spec.origin_mm * 1e-3;
    let rot = spec.origin_deg.to_radians();
    let tilt = spec.axis_deg.to_radians();
    let enc = spec.encoder_deg.to_radians();
    for (j, joint) in nominal.indexed_joints() {
        let mut d = [0.0; 9];
        for v in &mut d {
            *v = normal(&mut rng);
        }
        let offset = Translation3::new(d[0] * pos, d[1] * pos, d[2] * pos);
        let turn = UnitQuaternion::from_scaled_axis(Vector3::new(d[3], d[4], d[5]) * rot);
        let mut origin = joint.parent_from_joint * Isometry3::from_parts(offset, turn);
        let mut axis = joint.kind.axis();
        if let Some(a) = axis.map(Unit::into_inner) {
            let (e1, e2) = perpendicular_basis(&a);
            let tilt_rot = UnitQuaternion::from_scaled_axis((e1 * d[6] + e2 * d[7]) * tilt);
            axis = Some(Unit::new_normalize(tilt_rot * a));
        }
        if let Some(axis) = axis.filter(|_| joint.kind.is_rotary()) {
            origin *= UnitQuaternion::from_axis_angle(&axis, d[8] * enc);
        }
        truth.set_joint_frame(j, origin, axis);
    }
    truth
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_spec_is_identity_and_seed_is_deterministic() {
        let robot = crate::model::urdf::load(std::path::Path::new("urdf/iis_head.urdf")).unwrap();
        let same = perturb(&robot, &PerturbationSpec::none(), 7);
        for (a, b) in same.joints().iter().zip(robot.joints()) {
            let d = a.parent_from_joint.inverse() * b.parent_from_joint;
            assert!(d.translation.vector.norm() < 1e-15 && d.rotation.imag().norm() < 1e-15);
            assert_eq!(a.kind.is_movable(), b.kind.is_movable());
            if let (Some(x), Some(y)) = (a.kind.axis(), b.kind.axis()) {
                assert!((x.into_inner() - y.into_inner()).norm() < 1e-15);
            }
        }
        let spec = PerturbationSpec::default();
        assert_eq!(perturb(&robot, &spec, 3), perturb(&robot, &spec, 3));
        assert_ne!(perturb(&robot, &spec, 3), perturb(&robot, &spec, 4));
        // Axis tilts have the requested size on average (0.5° per direction).
        let mut sum = 0.0;
        let mut n = 0.0;
        for seed in 0..200 {
            let t = perturb(&robot, &spec, seed);
            for &j in t.movable_joints() {
                let a = t.joint(j).kind.axis().unwrap().into_inner();
                let b = robot.joint(j).kind.axis().unwrap().into_inner();
                sum += crate::model::geometry::angle_between(&a, &b).powi(2);
                n += 1.0;
            }
        }
        let rms_deg = (sum / n).sqrt().to_degrees();
        // Two perpendicular directions of 0.5° each: RMS tilt 0.707°.
        assert!(
            (rms_deg - 0.5 * 2f64.sqrt()).abs() < 0.05,
            "rms tilt {rms_deg}°"
        );
    }
}

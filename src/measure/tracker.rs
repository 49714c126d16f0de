//! The laser tracker: one station measuring the centres of reflectors (spherically mounted
//! retroreflectors) on the robot, the usual instrument for calibrating arms.
//!
//! The station stands at the origin of the measurement frame, its working direction `+z` and its
//! vertical `−y` (the camera rig's axes, so that placement is the same for both). It measures a
//! reflector's centre in spherical coordinates: the range `r` (interferometer or absolute
//! distance meter) with noise `σ_r = a + b·r` (µm plus ppm of the distance), and the horizontal
//! and vertical angles with noise `σ_θ` each (its encoders). A point is
//!
//! ```text
//! p(r, az, el) = r · (cos el · sin az, −sin el, cos el · cos az)
//! ```
//!
//! and its covariance, to first order, `J · diag(σ_r², σ_θ², σ_θ²) · Jᵀ` with `J = ∂p/∂(r, az,
//! el)` at the measured coordinates (docs/MATH.md §5i). A reflector is measured when it is
//! within the station's range, its normal (the target frame's `+z`) points at the station
//! within the reflector's acceptance angle, and no link lies on the line of sight to the front of
//! the reflector's ball.

use nalgebra::{Matrix3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::measure::measurement::PointMeasurement;
use crate::measure::scene::{SURFACE_EPS, Scene};
use crate::measure::view::{View, ViewLoss};
use crate::model::robot::{LinkIndex, Robot};
use crate::truth::random::{Rng, normal};
use nalgebra::Isometry3;

/// A tracker station and its reflectors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tracker {
    /// The constant part of the range noise, m (one standard deviation).
    pub range_noise_m: f64,
    /// The part of the range noise proportional to the distance, per unit (1e-6 for 1 ppm).
    pub range_noise_per_m: f64,
    /// The noise of each angle, rad.
    pub angle_noise_rad: f64,
    /// The shortest and longest distance the station measures, m.
    pub min_range_m: f64,
    pub max_range_m: f64,
    /// Largest angle between a reflector's normal and its direction to the station, rad.
    pub acceptance_rad: f64,
    /// The radius of a reflector's ball, m: the line of sight ends at its front.
    pub reflector_radius_m: f64,
    /// How far every link must keep from the line of sight, m, at the reflector (0: the line
    /// itself must be clear). Only plans ask for more ([`crate::measure::instrument`]'s
    /// planning margins): four more lines, to points this far from the reflector across the
    /// line of sight, must be clear too.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub clearance_m: f64,
}

/// Whether `v` is zero (a clearance left out of a stored tracker).
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for Tracker {
    /// A current tracker: a maximum permissible error of about ±(15 µm + 6 µm/m), taken as two
    /// standard deviations (5 µm + 1 ppm in range, 3 µrad per angle); 0.8 to 20 m; 1.5-inch
    /// reflectors that accept ±30°.
    fn default() -> Self {
        Tracker {
            range_noise_m: 5e-6,
            range_noise_per_m: 1e-6,
            angle_noise_rad: 3e-6,
            min_range_m: 0.8,
            max_range_m: 20.0,
            acceptance_rad: 30f64.to_radians(),
            reflector_radius_m: 0.01905,
            clearance_m: 0.0,
        }
    }
}

/// Where a robot's targets stand from the station unless told otherwise, m.
pub const DEFAULT_DISTANCE_M: f64 = 2.0;

/// Spherical coordinates (range, horizontal angle, vertical angle) of a point seen from the
/// station.
fn spherical(p: &Vector3<f64>) -> [f64; 3] {
    let r = p.norm();
    let az = p.x.atan2(p.z);
    let el = (-p.y).atan2(p.x.hypot(p.z));
    [r, az, el]
}

/// The point at spherical coordinates `s`, and `∂p/∂(r, az, el)`.
fn cartesian(s: [f64; 3]) -> (Vector3<f64>, Matrix3<f64>) {
    let [r, az, el] = s;
    let (sa, ca) = az.sin_cos();
    let (se, ce) = el.sin_cos();
    let u = Vector3::new(ce * sa, -se, ce * ca);
    let d_az = Vector3::new(r * ce * ca, 0.0, -r * ce * sa);
    let d_el = Vector3::new(-r * se * sa, -r * ce, -r * se * ca);
    (u * r, Matrix3::from_columns(&[u, d_az, d_el]))
}

impl Tracker {
    /// The standard deviations of (range, angle, angle) at distance `r`.
    fn sigmas(&self, r: f64) -> [f64; 3] {
        let s_r = self.range_noise_m + self.range_noise_per_m * r;
        [s_r, self.angle_noise_rad, self.angle_noise_rad]
    }

    /// The distances from the station a measured point can lie at, m: the range, widened on
    /// each side by ten standard deviations of the range noise there (a reflector just inside
    /// the range reads a little beyond it with its noise; ten deviations, never).
    pub fn measured_range_m(&self) -> (f64, f64) {
        let widen = |r: f64| 10.0 * self.sigmas(r)[0];
        (
            (self.min_range_m - widen(self.min_range_m)).max(0.0),
            self.max_range_m + widen(self.max_range_m),
        )
    }

    /// The covariance a point measured at `point_in_world` carries, m²: its first-order
    /// [`Tracker::covariance`], none where that is not positive definite (a noise-free
    /// tracker's is 0, which weighs nothing).
    pub fn measured_covariance(&self, point_in_world: &Vector3<f64>) -> Option<Matrix3<f64>> {
        Some(self.covariance(point_in_world)).filter(|c| c.cholesky().is_some())
    }

    /// The first-order covariance of a point measured at `point_in_world`, m².
    pub fn covariance(&self, point_in_world: &Vector3<f64>) -> Matrix3<f64> {
        let s = spherical(point_in_world);
        let (_, j) = cartesian(s);
        let sig = self.sigmas(s[0]);
        let d = Matrix3::from_diagonal(&Vector3::new(
            sig[0].powi(2),
            sig[1].powi(2),
            sig[2].powi(2),
        ));
        j * d * j.transpose()
    }

    /// Why a reflector at `world_from_target` is out of range or turned away, if it is: the
    /// checks that need no line of sight.
    pub fn lost_unhidden(&self, world_from_target: &Isometry3<f64>) -> Option<ViewLoss> {
        let p = world_from_target.translation.vector;
        let r = p.norm();
        if !(r >= self.min_range_m && r <= self.max_range_m) {
            return Some(ViewLoss::OutOfRange);
        }
        let normal = world_from_target.rotation * Vector3::z();
        if crate::model::geometry::angle_between(&normal, &-p) > self.acceptance_rad {
            return Some(ViewLoss::TooOblique);
        }
        None
    }

    /// Why the reflector of `end` at `world_from_target` is not measured, if it is not.
    fn lost(
        &self,
        robot: &Robot,
        scene: &Scene,
        world_from_target: &Isometry3<f64>,
    ) -> Option<ViewLoss> {
        if let Some(why) = self.lost_unhidden(world_from_target) {
            return Some(why);
        }
        let p = world_from_target.translation.vector;
        let r = p.norm();
        let dir = p / r;
        let reach = r - self.reflector_radius_m - SURFACE_EPS;
        if reach <= 0.0 {
            return None;
        }
        // The line to `to` (the reflector's centre, or a point beside it), up to `reach`.
        let hidden = |to: &Vector3<f64>, reach: f64| {
            (scene.first_hit(&Point3::origin(), &(to / to.norm()), reach)).map(|hit| {
                ViewLoss::HiddenBy {
                    link: robot.link(hit.link).name.clone(),
                }
            })
        };
        if let Some(why) = hidden(&p, reach) {
            return Some(why);
        }
        if self.clearance_m > 0.0 {
            let (a, b) = crate::model::geometry::perpendicular_basis(&dir);
            let c = self.clearance_m;
            for off in [a * c, -a * c, b * c, -b * c] {
                let beside = p + off;
                if let Some(why) = hidden(&beside, beside.norm() - (r - reach)) {
                    return Some(why);
                }
            }
        }
        None
    }

    /// Measures the reflectors on the links `ends` of `robot` (links at `world_from_link`):
    /// per end, the point with its covariance, or why it was lost. Noise comes from `rng`
    /// (three draws per end, whatever happens); without it, the exact points carry the
    /// covariances the noise would give.
    pub fn observe(
        &self,
        robot: &Robot,
        world_from_link: &[Isometry3<f64>],
        ends: &[LinkIndex],
        mut rng: Option<&mut Rng>,
    ) -> Vec<View> {
        let scene = Scene::new(robot, world_from_link);
        ends.iter()
            .map(|&end| {
                let noise = match rng.as_deref_mut() {
                    Some(rng) => [normal(rng), normal(rng), normal(rng)],
                    None => [0.0; 3],
                };
                let at = &world_from_link[end];
                if let Some(why) = self.lost(robot, &scene, at) {
                    return Err(why);
                }
                let mut s = spherical(&at.translation.vector);
                let sig = self.sigmas(s[0]);
                for k in 0..3 {
                    s[k] += sig[k] * noise[k];
                }
                let (p, _) = cartesian(s);
                Ok(PointMeasurement {
                    end,
                    point_in_world: Point3::from(p),
                    world_from_plate_rotation: None,
                    covariance_m2: self.measured_covariance(&p),
                    line: 0,
                })
            })
            .collect()
    }

    /// Checks every value; the message names the quantity.
    pub fn validate(&self) -> Result<(), String> {
        let finite = [
            self.range_noise_m,
            self.range_noise_per_m,
            self.angle_noise_rad,
            self.min_range_m,
            self.max_range_m,
            self.acceptance_rad,
            self.reflector_radius_m,
        ];
        if finite.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err("every tracker value must be finite and not negative".into());
        }
        if self.min_range_m >= self.max_range_m {
            return Err(format!(
                "the shortest range ({} m) must be less than the longest ({} m)",
                crate::check::show(self.min_range_m),
                crate::check::show(self.max_range_m)
            ));
        }
        if !(self.acceptance_rad > 0.0 && self.acceptance_rad < std::f64::consts::FRAC_PI_2) {
            return Err("the reflectors' acceptance angle must be in (0°, 90°)".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spherical_and_cartesian_invert_each_other_and_the_jacobian_is_right() {
        let p = Vector3::new(0.3, -0.4, 2.1);
        let s = spherical(&p);
        let (back, j) = cartesian(s);
        assert!((back - p).norm() < 1e-15);
        let h = 1e-7;
        for k in 0..3 {
            let mut a = s;
            let mut b = s;
            a[k] += h;
            b[k] -= h;
            let fd = (cartesian(a).0 - cartesian(b).0) / (2.0 * h);
            assert!((fd - j.column(k)).norm() < 1e-7, "column {k}");
        }
    }
}

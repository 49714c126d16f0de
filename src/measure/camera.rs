//! Pinhole cameras and the stereo pair: projection, the image of a disk, triangulation.
//!
//! Frames. A camera frame has `z` along the optical axis (forward), `x` to the right of the
//! image and `y` down; pixel coordinates `(u, v) = (f·x/z + c_u, f·y/z + c_v)` with pixel
//! centres at whole numbers, `(0, 0)` the top-left pixel. The measurement frame ("world") of the
//! default rig is the stereo rig's own: origin midway between the optical centres, `x` along the
//! baseline from the left camera to the right one, `y` down, `z` forward.
//!
//! The image of a disk is an ellipse whose centre is not the image of the disk's centre;
//! [`Camera::disk_image_centre`] gives it exactly (the pole of the line at infinity with respect
//! to the image conic). Triangulation is optimal for Gaussian pixel noise: Gauss–Newton on the
//! reprojection error from the midpoint of the two rays, with the first-order covariance
//! `σ²(JᵀJ)⁻¹`.
//!
//! The mathematics: docs/MATH.md §5a–§5d.

use nalgebra::{
    Isometry3, Matrix2x3, Matrix3, Matrix4x3, Point2, Point3, Translation3, UnitQuaternion,
    Vector3, Vector4,
};
use serde::{Deserialize, Serialize};

use crate::model::geometry::perpendicular_basis;

/// Camera intrinsics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Focal length, mm.
    pub focal_mm: f64,
    /// Pixel pitch, µm.
    pub pixel_um: f64,
    /// Principal point, pixels.
    pub principal_px: [f64; 2],
    /// Image width and height, pixels.
    pub size_px: [u32; 2],
}

impl Intrinsics {
    /// The paper's cameras: 15 mm lenses on 10 µm pixels (f = 1500 px), 768 × 576 images.
    pub fn paper() -> Self {
        use crate::measure::paper;
        Intrinsics {
            focal_mm: paper::FOCAL_LENGTH_M * 1e3,
            pixel_um: paper::PIXEL_PITCH_M * 1e6,
            principal_px: paper::centred_principal_point_px(paper::IMAGE_SIZE_PX),
            size_px: paper::IMAGE_SIZE_PX,
        }
    }

    /// Focal length in pixels.
    pub fn focal_px(&self) -> f64 {
        self.focal_mm * 1e-3 / (self.pixel_um * 1e-6)
    }

    /// Checks every value; the error names the one at fault.
    pub fn validate(&self) -> Result<(), IntrinsicsError> {
        if !(self.focal_mm.is_finite() && self.focal_mm > 0.0) {
            return Err(IntrinsicsError::Focal {
                focal_mm: self.focal_mm,
            });
        }
        if !(self.pixel_um.is_finite() && self.pixel_um > 0.0) {
            return Err(IntrinsicsError::PixelSize {
                pixel_um: self.pixel_um,
            });
        }
        if self.size_px[0] == 0 || self.size_px[1] == 0 {
            return Err(IntrinsicsError::ImageSize);
        }
        if !self.principal_px.iter().all(|v| v.is_finite()) {
            return Err(IntrinsicsError::PrincipalPoint);
        }
        Ok(())
    }
}

/// Camera intrinsics that cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IntrinsicsError {
    #[error("focal length must be positive (got {focal_mm} mm)")]
    Focal { focal_mm: f64 },
    #[error("pixel size must be positive (got {pixel_um} µm)")]
    PixelSize { pixel_um: f64 },
    #[error("image size must be at least 1 × 1 pixel")]
    ImageSize,
    #[error("principal point must be finite")]
    PrincipalPoint,
}

/// A pinhole camera placed in the measurement frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub name: String,
    pub intrinsics: Intrinsics,
    pub world_from_camera: Isometry3<f64>,
}

impl Camera {
    /// Optical centre in the measurement frame.
    pub fn centre(&self) -> Point3<f64> {
        Point3::from(self.world_from_camera.translation.vector)
    }

    /// Pixel coordinates of a point given in the camera frame; `None` behind the camera.
    fn project_camera(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        if p.z <= 0.0 {
            return None;
        }
        let f = self.intrinsics.focal_px();
        let [cu, cv] = self.intrinsics.principal_px;
        Some(Point2::new(f * p.x / p.z + cu, f * p.y / p.z + cv))
    }

    /// Pixel coordinates of a point in the measurement frame; `None` if not in front.
    pub fn project(&self, point_in_world: &Point3<f64>) -> Option<Point2<f64>> {
        self.project_camera(&(self.world_from_camera.inverse() * point_in_world))
    }

    /// The projection and its Jacobian with respect to the point in the measurement frame.
    pub fn project_with_jacobian(
        &self,
        point_in_world: &Point3<f64>,
    ) -> Option<(Point2<f64>, Matrix2x3<f64>)> {
        let p = self.world_from_camera.inverse() * point_in_world;
        let px = self.project_camera(&p)?;
        let f = self.intrinsics.focal_px();
        let jc = Matrix2x3::new(
            f / p.z,
            0.0,
            -f * p.x / (p.z * p.z),
            0.0,
            f / p.z,
            -f * p.y / (p.z * p.z),
        );
        let r = self
            .world_from_camera
            .rotation
            .inverse()
            .to_rotation_matrix()
            .into_inner();
        Some((px, jc * r))
    }

    /// Whether a pixel position lies at least `margin` pixels inside the image.
    pub fn in_image(&self, px: &Point2<f64>, margin: f64) -> bool {
        let [w, h] = self.intrinsics.size_px;
        px.x >= -0.5 + margin
            && px.y >= -0.5 + margin
            && px.x <= w as f64 - 0.5 - margin
            && px.y <= h as f64 - 0.5 - margin
    }

    /// The ray through a pixel position: origin (the optical centre) and unit direction, in
    /// the measurement frame.
    pub fn ray(&self, px: &Point2<f64>) -> (Point3<f64>, Vector3<f64>) {
        let f = self.intrinsics.focal_px();
        let [cu, cv] = self.intrinsics.principal_px;
        let d = Vector3::new((px.x - cu) / f, (px.y - cv) / f, 1.0).normalize();
        (self.centre(), self.world_from_camera.rotation * d)
    }

    /// The centre of the ellipse that a disk (centre, unit normal, radius) projects to: the
    /// centroid of its image. `None` if the disk is not wholly in front of the camera.
    pub fn disk_image_centre(
        &self,
        centre_in_world: &Point3<f64>,
        normal_in_world: &Vector3<f64>,
        radius: f64,
    ) -> Option<Point2<f64>> {
        let inv = self.world_from_camera.inverse();
        let c = inv * centre_in_world;
        let n = inv.rotation * normal_in_world;
        // Every point of the rim must be in front: the lowest z on the rim is c.z − r·|n × z|.
        if c.z - radius * n.cross(&Vector3::z()).norm() <= 0.0 {
            return None;
        }
        let (a, b) = perpendicular_basis(&n);
        let f = self.intrinsics.focal_px();
        let [cu, cv] = self.intrinsics.principal_px;
        let k = Matrix3::new(f, 0.0, cu, 0.0, f, cv, 0.0, 0.0, 1.0);
        let h = k * Matrix3::from_columns(&[a, b, c.coords]);
        let q_inv = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0 / (radius * radius)));
        let centre = h * q_inv * h.transpose() * Vector3::z();
        Some(Point2::new(centre.x / centre.z, centre.y / centre.z))
    }
}

/// Two cameras measuring together.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StereoRig {
    pub left: Camera,
    pub right: Camera,
}

/// A triangulated point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangulated {
    pub point_in_world: Point3<f64>,
    /// First-order covariance for the given pixel noise, m².
    pub covariance: Matrix3<f64>,
    /// RMS reprojection residual, pixels.
    pub residual_px: f64,
}

impl StereoRig {
    /// The paper's measurement system: baseline 524 mm, both cameras turned in to look at a
    /// point 1.5 m ahead, with [`Intrinsics::paper`].
    pub fn paper() -> Self {
        use crate::measure::paper;
        StereoRig::converging(
            paper::BASELINE_M,
            paper::FIXATION_DISTANCE_M,
            Intrinsics::paper(),
        )
    }

    /// Two cameras `baseline_m` apart on the measurement frame's x axis, both looking at the
    /// point `distance_m` ahead on its z axis, image rows along x.
    pub fn converging(baseline_m: f64, distance_m: f64, intrinsics: Intrinsics) -> Self {
        let camera = |name: &str, x: f64| {
            let centre = Vector3::new(x, 0.0, 0.0);
            let forward = (Vector3::new(0.0, 0.0, distance_m) - centre).normalize();
            let down = Vector3::y();
            let right = down.cross(&forward).normalize();
            let down = forward.cross(&right);
            let r = nalgebra::Rotation3::from_basis_unchecked(&[right, down, forward]);
            Camera {
                name: name.to_string(),
                intrinsics,
                world_from_camera: Isometry3::from_parts(
                    Translation3::from(centre),
                    UnitQuaternion::from_rotation_matrix(&r),
                ),
            }
        };
        StereoRig {
            left: camera("left", -0.5 * baseline_m),
            right: camera("right", 0.5 * baseline_m),
        }
    }

    /// The point whose projections best match `left_px` and `right_px` (least squares in the
    /// image), with its covariance for independent pixel noise of `sigma_px` per coordinate.
    pub fn triangulate(
        &self,
        left_px: &Point2<f64>,
        right_px: &Point2<f64>,
        sigma_px: f64,
    ) -> Option<Triangulated> {
        // Midpoint of the two rays.
        let (o1, d1) = self.left.ray(left_px);
        let (o2, d2) = self.right.ray(right_px);
        let w = o1 - o2;
        let b = d1.dot(&d2);
        let denom = 1.0 - b * b;
        if denom < 1e-12 {
            return None;
        }
        let s = (b * d2.dot(&w) - d1.dot(&w)) / denom;
        let t = (d2.dot(&w) - b * d1.dot(&w)) / denom;
        let mut x = Point3::from(((o1 + d1 * s).coords + (o2 + d2 * t).coords) * 0.5);
        let observed = Vector4::new(left_px.x, left_px.y, right_px.x, right_px.y);
        let mut jac = Matrix4x3::zeros();
        for _ in 0..10 {
            let (pl, jl) = self.left.project_with_jacobian(&x)?;
            let (pr, jr) = self.right.project_with_jacobian(&x)?;
            let residual = observed - Vector4::new(pl.x, pl.y, pr.x, pr.y);
            jac.fixed_view_mut::<2, 3>(0, 0).copy_from(&jl);
            jac.fixed_view_mut::<2, 3>(2, 0).copy_from(&jr);
            let jtj = jac.transpose() * jac;
            let step = jtj.try_inverse()? * jac.transpose() * residual;
            x += step;
            if step.norm() < 1e-15 {
                break;
            }
        }
        let (pl, jl) = self.left.project_with_jacobian(&x)?;
        let (pr, jr) = self.right.project_with_jacobian(&x)?;
        let residual = observed - Vector4::new(pl.x, pl.y, pr.x, pr.y);
        jac.fixed_view_mut::<2, 3>(0, 0).copy_from(&jl);
        jac.fixed_view_mut::<2, 3>(2, 0).copy_from(&jr);
        let covariance = (jac.transpose() * jac).try_inverse()? * (sigma_px * sigma_px);
        // A degenerate rig (cameras a hair apart) gives no usable point.
        if !(x.coords.iter().all(|v| v.is_finite()) && covariance.iter().all(|v| v.is_finite())) {
            return None;
        }
        Some(Triangulated {
            point_in_world: x,
            covariance,
            residual_px: (residual.norm_squared() / 4.0).sqrt(),
        })
    }

    /// The first-order covariance of a point triangulated at `point_in_world` with pixel noise
    /// `sigma_px`: the prediction Monte Carlo is checked against.
    pub fn predicted_covariance(
        &self,
        point_in_world: &Point3<f64>,
        sigma_px: f64,
    ) -> Option<Matrix3<f64>> {
        let (_, jl) = self.left.project_with_jacobian(point_in_world)?;
        let (_, jr) = self.right.project_with_jacobian(point_in_world)?;
        let mut jac = Matrix4x3::zeros();
        jac.fixed_view_mut::<2, 3>(0, 0).copy_from(&jl);
        jac.fixed_view_mut::<2, 3>(2, 0).copy_from(&jr);
        Some((jac.transpose() * jac).try_inverse()? * (sigma_px * sigma_px))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_rig_geometry() {
        let rig = StereoRig::paper();
        assert!((rig.left.intrinsics.focal_px() - 1500.0).abs() < 1e-9);
        assert!(((rig.right.centre() - rig.left.centre()).norm() - 0.524).abs() < 1e-15);
        // The fixation point projects to the principal point of both cameras.
        let target = Point3::new(0.0, 0.0, 1.5);
        for cam in [&rig.left, &rig.right] {
            let px = cam.project(&target).unwrap();
            assert!((px - Point2::new(383.5, 287.5)).norm() < 1e-9, "{px}");
        }
        // Depth error at 1.5 m and 0.1 px: about 0.4 mm (the paper's figure).
        let cov = rig.predicted_covariance(&target, 0.1).unwrap();
        let depth = cov[(2, 2)].sqrt();
        assert!(
            (depth - 0.4e-3).abs() < 0.02e-3,
            "depth std {} mm",
            depth * 1e3
        );
    }

    #[test]
    fn triangulation_is_exact_without_noise() {
        let rig = StereoRig::paper();
        for p in [Point3::new(0.1, -0.05, 1.4), Point3::new(-0.2, 0.1, 1.7)] {
            let l = rig.left.project(&p).unwrap();
            let r = rig.right.project(&p).unwrap();
            let t = rig.triangulate(&l, &r, 0.1).unwrap();
            assert!((t.point_in_world - p).norm() < 1e-12);
            assert!(t.residual_px < 1e-9);
        }
    }

    #[test]
    fn a_frontal_disk_images_to_its_projected_centre_and_a_tilted_one_does_not() {
        let rig = StereoRig::paper();
        let cam = &rig.left;
        let centre = Point3::new(0.05, 0.02, 1.5);
        // Parallel to the image plane: the image is a circle centred on the projected centre.
        let normal = cam.world_from_camera.rotation * -Vector3::z();
        let e = cam.disk_image_centre(&centre, &normal, 0.004).unwrap();
        assert!((e - cam.project(&centre).unwrap()).norm() < 1e-9);
        // Tilted by 40°: the centre of the image ellipse moves away from the projected centre.
        let tilted =
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 40f64.to_radians()) * normal;
        let e = cam.disk_image_centre(&centre, &tilted, 0.004).unwrap();
        let offset = (e - cam.project(&centre).unwrap()).norm();
        assert!(offset > 1e-4 && offset < 0.05, "offset {offset} px");
        // Check against a brute-force centroid of points sampled over the disk's area.
        let helper = Vector3::x();
        let a = tilted.cross(&helper).normalize();
        let b = tilted.cross(&a);
        let mut sum = nalgebra::Vector2::zeros();
        let mut area = 0.0;
        let n = 400;
        for i in 0..n {
            for j in 0..n {
                let u = (i as f64 + 0.5) / n as f64 * 2.0 - 1.0;
                let v = (j as f64 + 0.5) / n as f64 * 2.0 - 1.0;
                if u * u + v * v > 1.0 {
                    continue;
                }
                // Weight each plate-plane sample by the image area it covers (the Jacobian of
                // the plane-to-image map), estimated by finite differences.
                let p = |du: f64, dv: f64| {
                    cam.project(&(centre + a * (0.004 * (u + du)) + b * (0.004 * (v + dv))))
                        .unwrap()
                        .coords
                };
                let h = 1e-4;
                let pu = (p(h, 0.0) - p(-h, 0.0)) / (2.0 * h);
                let pv = (p(0.0, h) - p(0.0, -h)) / (2.0 * h);
                let w = (pu.x * pv.y - pu.y * pv.x).abs();
                sum += p(0.0, 0.0) * w;
                area += w;
            }
        }
        let brute = sum / area;
        let err = (brute - e.coords).norm();
        // The exact centre agrees with the brute-force centroid to 2 % of the perspective shift.
        assert!(
            err < 0.02 * offset,
            "brute force {brute}, exact {e}, shift {offset} px"
        );
    }
}

//! Calibration plates and the rigid fit of a plate model to measured disk centres.
//!
//! A plate carries white disks on its front face, the plane `z = 0` of the plate frame, facing
//! `+z`; the plate's centre is the frame's origin (the calibration point of the end link that
//! carries it). The default is the paper's: a 3×3 grid at 20 mm pitch, disks 8 mm across.
//!
//! The pose fit is the least-squares rigid fit of Arun, Huang and Blostein (1987): SVD of the
//! cross-covariance of the centred point sets, with the determinant fix. Its first-order
//! covariance, given each measured point's 3×3 covariance, is [`rigid_fit_covariance`].
//!
//! The mathematics: docs/MATH.md §5e.

use nalgebra::{
    Isometry3, Matrix3, Matrix6, Point3, Rotation3, SMatrix, Translation3, UnitQuaternion, Vector3,
};
use serde::{Deserialize, Serialize};

/// The disk layout of a plate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlateModel {
    /// Disk centres in the plate frame (all on `z = 0`), metres.
    pub disks: Vec<Point3<f64>>,
    /// Disk diameter, metres.
    pub disk_diameter_m: f64,
}

impl Default for PlateModel {
    fn default() -> Self {
        use crate::measure::paper;
        PlateModel::grid(
            paper::PLATE_ROWS,
            paper::PLATE_COLS,
            paper::PLATE_PITCH_M,
            paper::DISK_DIAMETER_M,
        )
    }
}

impl PlateModel {
    /// A `rows × cols` grid centred on the origin; `pitch` between neighbouring disk centres.
    pub fn grid(rows: usize, cols: usize, pitch_m: f64, disk_diameter_m: f64) -> PlateModel {
        let mut disks = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                let x = (c as f64 - (cols as f64 - 1.0) / 2.0) * pitch_m;
                let y = (r as f64 - (rows as f64 - 1.0) / 2.0) * pitch_m;
                disks.push(Point3::new(x, y, 0.0));
            }
        }
        PlateModel {
            disks,
            disk_diameter_m,
        }
    }

    /// Disk radius, metres.
    pub fn radius(&self) -> f64 {
        0.5 * self.disk_diameter_m
    }

    /// Checks the layout: at least three disks, positive size, disks not overlapping.
    pub fn validate(&self) -> Result<(), PlateError> {
        if self.disks.len() < 3 {
            return Err(PlateError::TooFewDisks {
                disks: self.disks.len(),
            });
        }
        if !(self.disk_diameter_m.is_finite() && self.disk_diameter_m > 0.0) {
            return Err(PlateError::Diameter {
                diameter_mm: self.disk_diameter_m * 1e3,
            });
        }
        for (i, a) in self.disks.iter().enumerate() {
            for b in &self.disks[i + 1..] {
                if (a - b).norm() < self.disk_diameter_m {
                    return Err(PlateError::Overlap {
                        distance_mm: (a - b).norm() * 1e3,
                        diameter_mm: self.disk_diameter_m * 1e3,
                    });
                }
            }
        }
        Ok(())
    }
}

/// A plate layout that cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PlateError {
    #[error("a plate needs at least 3 disks (got {disks})")]
    TooFewDisks { disks: usize },
    #[error("disk diameter must be positive (got {diameter_mm} mm)")]
    Diameter { diameter_mm: f64 },
    /// Two disks closer than a diameter: centre distance and diameter, mm.
    #[error("disks overlap: centres {distance_mm:.1} mm apart, diameter {diameter_mm:.1} mm")]
    Overlap { distance_mm: f64, diameter_mm: f64 },
}

/// The rigid motion `T` minimising `Σ |T·model_i − measured_i|²` (Arun et al.). `None` when the
/// points are fewer than three or collinear.
pub fn rigid_fit(model: &[Point3<f64>], measured: &[Point3<f64>]) -> Option<Isometry3<f64>> {
    assert_eq!(model.len(), measured.len());
    let n = model.len();
    if n < 3 {
        return None;
    }
    let cm = model.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n as f64;
    let cp = measured.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n as f64;
    let mut h = Matrix3::zeros();
    for (m, p) in model.iter().zip(measured) {
        h += (m.coords - cm) * (p.coords - cp).transpose();
    }
    let svd = h.svd(true, true);
    // Collinear points leave two singular values at zero: the rotation about the line is free.
    if svd.singular_values[1] <= 1e-12 * svd.singular_values[0].max(1e-300) {
        return None;
    }
    let u = svd.u?;
    let v = svd.v_t?.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = cp - rotation * cm;
    Some(Isometry3::from_parts(Translation3::from(t), rotation))
}

/// First-order covariance of the rigid fit's error, as `(δω, δt)`: a small rotation vector in
/// the measurement frame (`R_est = exp(δω)·R`) and the translation error, given the fitted pose
/// and each measured point's covariance. The fit is unweighted least squares, so this is the
/// sandwich `(AᵀA)⁻¹ AᵀΣA (AᵀA)⁻¹`.
pub fn rigid_fit_covariance(
    world_from_plate: &Isometry3<f64>,
    model: &[Point3<f64>],
    covariances: &[Matrix3<f64>],
) -> Matrix6<f64> {
    let mut ata = Matrix6::zeros();
    let mut atsa = Matrix6::zeros();
    for (m, cov) in model.iter().zip(covariances) {
        let rm = world_from_plate.rotation * m.coords;
        // d(point)/d(δω, δt) = [ -[R m]_x | I ].
        let mut a = SMatrix::<f64, 3, 6>::zeros();
        a.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(-rm.cross_matrix()));
        a.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&Matrix3::identity());
        ata += a.transpose() * a;
        atsa += a.transpose() * cov * a;
    }
    let inv = ata.try_inverse().unwrap_or_else(Matrix6::zeros);
    inv * atsa * inv
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_pose_exactly() {
        let plate = PlateModel::default();
        let truth = Isometry3::from_parts(
            Translation3::new(0.1, -0.2, 1.5),
            UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0),
        );
        let measured: Vec<Point3<f64>> = plate.disks.iter().map(|d| truth * d).collect();
        let fit = rigid_fit(&plate.disks, &measured).unwrap();
        let d = fit.inverse() * truth;
        assert!(d.translation.vector.norm() < 1e-14);
        assert!(d.rotation.imag().norm() < 1e-14);
        // Three disks of one row are collinear: no unique rotation.
        let row: Vec<Point3<f64>> = plate.disks[..3].to_vec();
        let row_measured: Vec<Point3<f64>> = row.iter().map(|d| truth * d).collect();
        assert!(rigid_fit(&row, &row_measured).is_none());
        assert!(plate.validate().is_ok());
        assert!(PlateModel::grid(3, 3, 0.005, 0.008).validate().is_err());
    }
}

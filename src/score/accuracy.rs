//! ISO 9283's pose characteristics of a robot sent to commanded positions (docs/MATH.md §6,
//! "ISO 9283"): the test cube's five poses, and from the positions attained over the cycles the
//! position accuracy AP (the distance from the commanded position to the barycentre of the
//! attained ones) and the position repeatability RP (the mean distance from the barycentre plus
//! three standard deviations of it).

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// The five poses of ISO 9283's test: P1 at the centre of the cube of edge `edge_m` centred at
/// `centre`, P2–P5 on the diagonals of its diagonal plane (the plane through two opposite edges
/// parallel to `edge_direction`, here the cube's x), each 10 % of its diagonal from a corner.
/// `axes` are the cube's edge directions (orthonormal).
pub fn iso_poses(centre: &Point3<f64>, edge_m: f64, axes: [Vector3<f64>; 3]) -> [Point3<f64>; 5] {
    let [ex, ey, ez] = axes;
    let h = edge_m / 2.0;
    // The diagonal plane through the edges at (−y, −z) and (+y, +z), parallel to x: its four
    // corners C1, C2 (x ∓, low) and C7, C8 (x ±, high).
    let corner = |sx: f64, s: f64| centre + ex * (sx * h) + (ey + ez) * (s * h);
    let towards_centre = |c: Point3<f64>| c + (centre - c) * 0.2;
    [
        *centre,
        towards_centre(corner(1.0, 1.0)),
        towards_centre(corner(-1.0, 1.0)),
        towards_centre(corner(-1.0, -1.0)),
        towards_centre(corner(1.0, -1.0)),
    ]
}

/// AP and RP of one pose: `commanded`, and the positions `attained` over the cycles (at least
/// two).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseAccuracy {
    /// Distance from the commanded position to the barycentre of the attained ones, m.
    pub ap_m: f64,
    /// Mean distance of the attained positions from their barycentre plus three standard
    /// deviations of those distances, m.
    pub rp_m: f64,
    /// How many cycles.
    pub cycles: usize,
}

/// ISO 9283's AP and RP of one pose; `None` with fewer than two attained positions.
pub fn pose_accuracy(commanded: &Point3<f64>, attained: &[Point3<f64>]) -> Option<PoseAccuracy> {
    let n = attained.len();
    if n < 2 {
        return None;
    }
    let barycentre =
        Point3::from(attained.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n as f64);
    let l: Vec<f64> = attained.iter().map(|p| (p - barycentre).norm()).collect();
    let mean = l.iter().sum::<f64>() / n as f64;
    let s = (l.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    Some(PoseAccuracy {
        ap_m: (barycentre - commanded).norm(),
        rp_m: mean + 3.0 * s,
        cycles: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_five_poses_lie_on_the_diagonal_plane_a_tenth_of_the_diagonal_from_its_corners() {
        let centre = Point3::new(0.5, -0.2, 1.0);
        let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
        let p = iso_poses(&centre, 0.4, axes);
        assert_eq!(p[0], centre);
        // The plane's diagonal: the cube's space diagonal, 0.4·√3.
        let diagonal = 0.4 * 3f64.sqrt();
        for q in &p[1..] {
            let d = q - centre;
            // On the diagonal plane (y = z about the centre), 0.4 of the half-diagonal in.
            assert!((d.y - d.z).abs() < 1e-15, "{d}");
            assert!((d.norm() - 0.4 * diagonal).abs() < 1e-12, "{}", d.norm());
        }
        // P2 and P4, P3 and P5 opposite.
        assert!((p[1].coords + p[3].coords - 2.0 * centre.coords).norm() < 1e-15);
        assert!((p[2].coords + p[4].coords - 2.0 * centre.coords).norm() < 1e-15);
    }

    #[test]
    fn ap_and_rp_are_the_standards_formulas() {
        let commanded = Point3::origin();
        // Four cycles on a square of side 2 mm about (1, 0, 0) mm: barycentre 1 mm off, every
        // attained position √2 mm from it with no spread.
        let attained: Vec<Point3<f64>> = [(2.0, 1.0), (2.0, -1.0), (0.0, 1.0), (0.0, -1.0)]
            .iter()
            .map(|&(x, y)| Point3::new(x * 1e-3, y * 1e-3, 0.0))
            .collect();
        let a = pose_accuracy(&commanded, &attained).unwrap();
        assert!((a.ap_m - 1e-3).abs() < 1e-15);
        assert!((a.rp_m - 2f64.sqrt() * 1e-3).abs() < 1e-15);
        // Distances 1, 3, 3, 1 from the barycentre: mean 2, s = √(4/3), RP = 2 + 3·√(4/3).
        let spread = [
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(-3.0, 0.0, 0.0),
            Point3::new(3.0, 0.0, 0.0),
            Point3::new(-1.0, 0.0, 0.0),
        ];
        let b = pose_accuracy(&Point3::origin(), &spread).unwrap();
        assert!((b.ap_m).abs() < 1e-15);
        assert!(
            (b.rp_m - (2.0 + 3.0 * (4.0f64 / 3.0).sqrt())).abs() < 1e-12,
            "{}",
            b.rp_m
        );
        assert!(pose_accuracy(&commanded, &attained[..1]).is_none());
    }
}

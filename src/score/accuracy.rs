//! ISO 9283's pose characteristics of a robot sent to commanded positions (docs/MATH.md §6,
//! "ISO 9283"): the test cube's five poses, and from the positions attained over the cycles the
//! position accuracy AP (the distance from the commanded position to the barycentre of the
//! attained ones) and the position repeatability RP (the mean distance from the barycentre plus
//! three standard deviations of it); between two poses the distance accuracy AD (the mean
//! attained distance against the commanded one) and repeatability RD (three standard
//! deviations of the attained distances); and a whole test's figures ([`AccuracyScore`]).

use nalgebra::{Point3, UnitQuaternion, Vector3};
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
    /// Where the instrument measures orientation (the camera's plates): the orientation
    /// repeatability, the mean angle of the attained orientations from their mean plus three
    /// standard deviations of those angles (the position formula on rotations), rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rp_rad: Option<f64>,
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
        rp_rad: None,
    })
}

/// The orientation repeatability of `attained` orientations (at least two): the mean angle from
/// their mean (the normalised sum of the quaternions, each on the first's side) plus three
/// standard deviations of those angles, rad.
pub fn orientation_repeatability(attained: &[UnitQuaternion<f64>]) -> Option<f64> {
    let n = attained.len();
    let first = attained.first()?;
    if n < 2 {
        return None;
    }
    let sum = (attained.iter()).fold(nalgebra::Quaternion::identity() * 0.0, |acc, q| {
        let q = q.into_inner();
        acc + if q.dot(&first.into_inner()) < 0.0 {
            -q
        } else {
            q
        }
    });
    let mean = UnitQuaternion::try_new(sum, 1e-12)?;
    let l: Vec<f64> = attained.iter().map(|q| q.angle_to(&mean)).collect();
    let m = l.iter().sum::<f64>() / n as f64;
    let s = (l.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    Some(m + 3.0 * s)
}

/// ISO 9283's distance accuracy and repeatability between two poses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DistanceAccuracy {
    /// The two poses, indices into the test's poses.
    pub between: [usize; 2],
    /// The mean attained distance minus the commanded one, in magnitude, m.
    pub ad_m: f64,
    /// Three standard deviations of the attained distances, m.
    pub rd_m: f64,
}

/// AD and RD between two poses commanded at `commanded`, attained at the pairs `attained` (one
/// per cycle that measured both); `None` with fewer than two pairs.
pub fn distance_accuracy(
    between: [usize; 2],
    commanded: [&Point3<f64>; 2],
    attained: &[(Point3<f64>, Point3<f64>)],
) -> Option<DistanceAccuracy> {
    let n = attained.len();
    if n < 2 {
        return None;
    }
    let d: Vec<f64> = attained.iter().map(|(a, b)| (a - b).norm()).collect();
    let mean = d.iter().sum::<f64>() / n as f64;
    let s = (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    Some(DistanceAccuracy {
        between,
        ad_m: (mean - (commanded[0] - commanded[1]).norm()).abs(),
        rd_m: 3.0 * s,
    })
}

/// Where a target went at one arrival of an accuracy test, as the instrument measured it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Attained {
    pub cycle: usize,
    /// The pose's index in the test's poses.
    pub pose: usize,
    pub measured_in_world: Point3<f64>,
    /// The orientation measured, where the instrument measures one (the camera's plates).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation_in_world: Option<UnitQuaternion<f64>>,
}

/// A whole accuracy test of one model on one true robot: each pose's AP and RP, the distance
/// figures, and every measured arrival.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AccuracyScore {
    /// Per pose, in the test's order (`None`: fewer than two cycles measured it).
    pub poses: Vec<Option<PoseAccuracy>>,
    pub distance: Option<DistanceAccuracy>,
    /// Arrivals at which the instrument lost the target's view.
    pub views_lost: usize,
    pub attained: Vec<Attained>,
}

impl AccuracyScore {
    /// The test's figures from the commanded positions (`commanded[pose]`), the arrivals
    /// measured (`attained`), the views lost and the pair of poses the distance is taken
    /// between.
    pub fn new(
        commanded: &[Point3<f64>],
        attained: Vec<Attained>,
        views_lost: usize,
        between: [usize; 2],
    ) -> AccuracyScore {
        let at = |pose: usize| -> Vec<Point3<f64>> {
            (attained.iter())
                .filter(|a| a.pose == pose)
                .map(|a| a.measured_in_world)
                .collect()
        };
        let turned = |pose: usize| -> Option<Vec<UnitQuaternion<f64>>> {
            (attained.iter())
                .filter(|a| a.pose == pose)
                .map(|a| a.orientation_in_world)
                .collect()
        };
        let poses = (commanded.iter().enumerate())
            .map(|(i, c)| {
                pose_accuracy(c, &at(i)).map(|p| PoseAccuracy {
                    rp_rad: turned(i).and_then(|q| orientation_repeatability(&q)),
                    ..p
                })
            })
            .collect();
        let pairs: Vec<(Point3<f64>, Point3<f64>)> = (attained.iter())
            .filter(|a| a.pose == between[0])
            .filter_map(|a| {
                (attained.iter())
                    .find(|b| b.pose == between[1] && b.cycle == a.cycle)
                    .map(|b| (a.measured_in_world, b.measured_in_world))
            })
            .collect();
        let distance = (between.iter().all(|&i| i < commanded.len()))
            .then(|| {
                let c = [&commanded[between[0]], &commanded[between[1]]];
                distance_accuracy(between, c, &pairs)
            })
            .flatten();
        AccuracyScore {
            poses,
            distance,
            views_lost,
            attained,
        }
    }

    /// The worst pose's AP, m (`None`: no pose measured twice).
    pub fn ap_m(&self) -> Option<f64> {
        self.poses.iter().flatten().map(|p| p.ap_m).reduce(f64::max)
    }

    /// The worst pose's RP, m.
    pub fn rp_m(&self) -> Option<f64> {
        self.poses.iter().flatten().map(|p| p.rp_m).reduce(f64::max)
    }

    /// The worst pose's orientation RP, rad (where the instrument measures orientation).
    pub fn rp_rad(&self) -> Option<f64> {
        self.poses
            .iter()
            .flatten()
            .filter_map(|p| p.rp_rad)
            .reduce(f64::max)
    }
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

    #[test]
    fn ad_and_rd_compare_the_attained_distances_with_the_commanded_one() {
        let c = [Point3::origin(), Point3::new(0.1, 0.0, 0.0)];
        // Attained distances 100.2, 100.4, 100.6 mm: mean 100.4, s = 0.2 mm.
        let pairs: Vec<_> = [0.2e-3, 0.4e-3, 0.6e-3]
            .iter()
            .map(|&e| (Point3::new(0.0, 0.5, 0.0), Point3::new(0.1 + e, 0.5, 0.0)))
            .collect();
        let d = distance_accuracy([0, 1], [&c[0], &c[1]], &pairs).unwrap();
        assert!((d.ad_m - 0.4e-3).abs() < 1e-15, "{}", d.ad_m);
        assert!((d.rd_m - 0.6e-3).abs() < 1e-15, "{}", d.rd_m);
        assert!(distance_accuracy([0, 1], [&c[0], &c[1]], &pairs[..1]).is_none());
    }

    #[test]
    fn a_test_takes_each_poses_arrivals_and_pairs_the_distance_by_cycle() {
        let commanded = [Point3::origin(), Point3::new(1.0, 0.0, 0.0)];
        let arrival = |cycle, pose, x: f64| Attained {
            cycle,
            pose,
            measured_in_world: Point3::new(x, 0.0, 0.0),
            orientation_in_world: None,
        };
        // Pose 1 lost in cycle 2: the distance pairs cycles 0 and 1 only.
        let attained = vec![
            arrival(0, 0, 0.001),
            arrival(0, 1, 1.001),
            arrival(1, 0, 0.003),
            arrival(1, 1, 1.005),
            arrival(2, 0, 0.002),
        ];
        let s = AccuracyScore::new(&commanded, attained, 1, [0, 1]);
        let p0 = s.poses[0].unwrap();
        assert_eq!(p0.cycles, 3);
        assert!((p0.ap_m - 0.002).abs() < 1e-15);
        let p1 = s.poses[1].unwrap();
        assert!((p1.ap_m - 0.003).abs() < 1e-12);
        assert!((s.ap_m().unwrap() - 0.003).abs() < 1e-12);
        let d = s.distance.unwrap();
        // Distances 1.000 and 1.002: mean 1.001, s = √2·0.001.
        assert!((d.ad_m - 0.001).abs() < 1e-12, "{}", d.ad_m);
        assert!(
            (d.rd_m - 3.0 * 2f64.sqrt() * 0.001).abs() < 1e-12,
            "{}",
            d.rd_m
        );
        assert_eq!(s.views_lost, 1);
        assert!(s.rp_rad().is_none());
    }

    #[test]
    fn orientation_rp_is_the_position_formula_on_the_angles_from_the_mean() {
        // Four orientations 1 mrad about ±x and ±y of a common one: each 1 mrad from the mean,
        // no spread.
        let base = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0);
        let turns = [Vector3::x(), -Vector3::x(), Vector3::y(), -Vector3::y()];
        let q: Vec<_> = turns
            .iter()
            .map(|a| base * UnitQuaternion::from_scaled_axis(a * 1e-3))
            .collect();
        let rp = orientation_repeatability(&q).unwrap();
        assert!((rp - 1e-3).abs() < 1e-12, "{rp}");
        // The sign of a quaternion does not matter.
        let flipped: Vec<_> = (q.iter().enumerate())
            .map(|(i, q)| match i % 2 {
                0 => *q,
                _ => UnitQuaternion::new_unchecked(-q.into_inner()),
            })
            .collect();
        assert!((orientation_repeatability(&flipped).unwrap() - rp).abs() < 1e-12);
        assert!(orientation_repeatability(&q[..1]).is_none());
    }
}

//! Whole camera images of the posed robot, for people to look at (`rig render`): one ray per
//! pixel against every link's collision shapes and the plates' faces and disks, with the grey
//! levels of the `render` observation model (white disks, a dark plate, grey links, a black
//! background) and no sensor noise. Each link is shaded a little differently so that
//! neighbouring links can be told apart.
//!
//! A plate is drawn where its target is, whether or not its link has a collision shape: its face
//! is the square that holds its disks with a disk's diameter to spare.

use nalgebra::{Isometry3, Point2};
use rayon::prelude::*;

use crate::measure::camera::Camera;
use crate::measure::plate::PlateModel;
use crate::measure::render::RenderSettings;
use crate::measure::scene::Scene;
use crate::model::robot::LinkIndex;

/// How far behind a link's surface a plate face may lie and still be drawn in front of it, m.
const FLUSH_M: f64 = 1e-6;

/// An 8-bit grey image, row by row.
#[derive(Debug, Clone, PartialEq)]
pub struct Picture {
    pub width: u32,
    pub height: u32,
    pub grey: Vec<u8>,
}

/// What one pixel's ray meets first.
enum Seen {
    Disk,
    Plate,
    Link(LinkIndex),
    Nothing,
}

/// Renders what camera `cam` sees of `scene` and the plates at `world_from_plates` (disks of
/// `plate`).
pub fn picture(
    cam: &Camera,
    scene: &Scene,
    world_from_plates: &[Isometry3<f64>],
    plate: &PlateModel,
    settings: &RenderSettings,
) -> Picture {
    let [width, height] = cam.intrinsics.size_px;
    let half_side = plate
        .disks
        .iter()
        .map(|d| d.x.abs().max(d.y.abs()))
        .fold(0.0, f64::max)
        + 2.0 * plate.radius();
    let r2 = plate.radius().powi(2);
    let inverses: Vec<Isometry3<f64>> = world_from_plates.iter().map(|p| p.inverse()).collect();
    let seen = |u: u32, v: u32| -> Seen {
        let (origin, dir) = cam.ray(&Point2::new(u as f64, v as f64));
        let hit = scene.first_hit(&origin, &dir, f64::INFINITY);
        let mut best = hit.map(|h| (h.distance, Seen::Link(h.link)));
        for plate_from_world in &inverses {
            let o = plate_from_world * origin;
            let d = plate_from_world.rotation * dir;
            // The plate's front face, seen from the front.
            if !(d.z < 0.0 && o.z > 0.0) {
                continue;
            }
            let t = -o.z / d.z;
            // A link's face flush with the plate's (its own body) does not hide it.
            if best.as_ref().is_some_and(|(b, _)| *b < t - FLUSH_M) {
                continue;
            }
            let p = o + d * t;
            if p.x.abs() > half_side || p.y.abs() > half_side {
                continue;
            }
            let on_disk = plate
                .disks
                .iter()
                .any(|c| (p.x - c.x).powi(2) + (p.y - c.y).powi(2) <= r2);
            best = Some((t, if on_disk { Seen::Disk } else { Seen::Plate }));
        }
        best.map_or(Seen::Nothing, |(_, s)| s)
    };
    let level = |s: Seen| -> u8 {
        let v = match s {
            Seen::Disk => settings.disk_level,
            Seen::Plate => settings.plate_level,
            Seen::Link(l) => settings.link_level + ((l.get() * 37) % 60) as f64 - 30.0,
            Seen::Nothing => settings.background_level,
        };
        v.round().clamp(0.0, 255.0) as u8
    };
    let grey: Vec<u8> = (0..height)
        .into_par_iter()
        .flat_map_iter(|v| (0..width).map(move |u| (u, v)))
        .map(|(u, v)| level(seen(u, v)))
        .collect();
    Picture {
        width,
        height,
        grey,
    }
}

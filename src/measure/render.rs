//! The renderer of the `render` observation model and its settings ([`RenderSettings`]): the
//! image patch around one disk's predicted image, made by casting rays against the plate's
//! disks, the plate and every link, and the centroid of the disk's blob in it.
//!
//! * Rays: five per pixel (its corners and centre); a pixel whose five rays disagree (an edge)
//!   is sampled `samples × samples` instead ([`RenderSettings::samples`]).
//! * Grey levels: each surface's level of [`RenderSettings`] averaged over the pixel's rays,
//!   plus Gaussian sensor noise, rounded and clamped to 8 bits. One noise draw per pixel, row by
//!   row, from the caller's stream.
//! * The blob: the pixels brighter than the plate by three noise deviations (and half a grey
//!   level), connected to the patch centre; its centroid, weighted by the grey level above the
//!   plate's, is the disk's image position.
//! * Occlusion: a link in front of any part of the disk being measured, a blob pixel that shows
//!   another link, or a blob that reaches the patch border (or is empty) hides the disk; the
//!   renderer then names the link ([`HiddenBy`]).
//!
//! The mathematics: docs/MATH.md §5g.

use nalgebra::{Isometry3, Point2, Vector2};
use serde::{Deserialize, Serialize};

use crate::measure::camera::Camera;
use crate::measure::plate::PlateModel;
use crate::measure::scene::{SURFACE_EPS, Scene};
use crate::model::robot::LinkIndex;
use crate::truth::random::{Rng, normal};

/// Rendering of disk patches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RenderSettings {
    /// Samples per pixel along each axis (`samples²` rays per pixel).
    pub samples: usize,
    /// Grey levels (0..255) of a white disk, the plate, another link, and the background.
    pub disk_level: f64,
    pub plate_level: f64,
    pub link_level: f64,
    pub background_level: f64,
    /// Standard deviation of the sensor noise, grey levels.
    pub noise_level: f64,
    /// The centroid noise these settings give, pixels: used for the triangulation covariance
    /// (measured by `tests/camera.rs`).
    pub centroid_sigma_px: f64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            samples: 8,
            disk_level: 200.0,
            plate_level: 30.0,
            link_level: 80.0,
            background_level: 10.0,
            noise_level: 2.0,
            centroid_sigma_px: 0.007,
        }
    }
}

/// The disk cannot be measured: the link (robot link index) hides it, or, for the plate's own
/// link, its blob cannot be told from its surroundings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HiddenBy(pub LinkIndex);

/// One disk to render: where its plate is, which camera looks, and where its image should be.
#[derive(Clone, Copy)]
pub struct DiskRender<'a> {
    /// The robot's collision geometry, in the measurement frame.
    pub scene: &'a Scene,
    pub cam: &'a Camera,
    pub plate: &'a PlateModel,
    /// Robot link index of the link carrying the plate.
    pub plate_link: LinkIndex,
    pub world_from_plate: &'a Isometry3<f64>,
    /// The predicted image centre of the disk, pixels: the patch is centred on it, and the disk
    /// whose image centre lies nearest it is the one measured.
    pub predicted_px: Point2<f64>,
    /// The disk's image radius, pixels: sets the patch's size.
    pub radius_px: f64,
    pub settings: RenderSettings,
}

/// What one ray sees.
#[derive(Clone, Copy, PartialEq)]
enum Seen {
    /// A disk of the plate.
    Disk,
    /// A link of the robot (the plate's own link shows the plate).
    Link(LinkIndex),
    Nothing,
}

/// The rendered patch: a square of `side × side` pixels centred on `centre_px`.
struct Patch {
    half: i64,
    side: usize,
    /// Pixel of the patch centre, whole pixel coordinates.
    centre_px: (i64, i64),
    /// Per pixel, row by row: its 8-bit grey level, and a link other than the plate it shows.
    grey: Vec<f64>,
    foreign: Vec<Option<LinkIndex>>,
}

impl DiskRender<'_> {
    /// Renders the patch around the disk's image and returns the centroid of its blob, or the
    /// link that hides the disk. Draws one normal deviate per pixel from `rng` (fewer when the
    /// disk turns out hidden).
    pub fn centroid(&self, rng: &mut Rng) -> Result<Point2<f64>, HiddenBy> {
        let tracer = Tracer {
            disk: self,
            plate_from_world: self.world_from_plate.inverse(),
            r2: self.plate.radius().powi(2),
            this_disk: nearest_disk(
                self.plate,
                self.world_from_plate,
                self.cam,
                &self.predicted_px,
            ),
        };
        let patch = self.render_patch(&tracer, rng)?;
        let s = &self.settings;
        let threshold = s.plate_level + 3.0 * s.noise_level + 0.5;
        patch.blob_centroid(threshold, s.plate_level, self.plate_link)
    }

    /// Renders every pixel of the patch, row by row, with its noise.
    fn render_patch(&self, tracer: &Tracer<'_>, rng: &mut Rng) -> Result<Patch, HiddenBy> {
        let s = &self.settings;
        let half = (1.3 * self.radius_px + 2.0).ceil() as i64;
        let (u0, v0) = (
            self.predicted_px.x.round() as i64,
            self.predicted_px.y.round() as i64,
        );
        let side = (2 * half + 1) as usize;
        let mut grey = vec![0.0; side * side];
        let mut foreign: Vec<Option<LinkIndex>> = vec![None; side * side];
        for (iv, v) in ((v0 - half)..=(v0 + half)).enumerate() {
            for (iu, u) in ((u0 - half)..=(u0 + half)).enumerate() {
                let (radiance, other) = tracer.pixel(u as f64, v as f64)?;
                let i = iv * side + iu;
                grey[i] = (radiance + s.noise_level * normal(rng))
                    .round()
                    .clamp(0.0, 255.0);
                foreign[i] = other;
            }
        }
        Ok(Patch {
            half,
            side,
            centre_px: (u0, v0),
            grey,
            foreign,
        })
    }
}

/// Casts the rays of one disk's patch.
struct Tracer<'a> {
    disk: &'a DiskRender<'a>,
    plate_from_world: Isometry3<f64>,
    /// The disks' squared radius, m².
    r2: f64,
    /// Index of the disk being measured.
    this_disk: usize,
}

impl Tracer<'_> {
    /// What the ray through pixel position `px` sees; `Err` when a link hides part of the disk
    /// being measured.
    fn trace(&self, px: &Point2<f64>) -> Result<Seen, HiddenBy> {
        let d = self.disk;
        let (origin, dir) = d.cam.ray(px);
        let scene_hit = d.scene.first_hit(&origin, &dir, f64::INFINITY);
        // The plate's front face, seen from the front.
        let o = self.plate_from_world * origin;
        let dp = self.plate_from_world.rotation * dir;
        let face = (dp.z < 0.0 && o.z > 0.0).then(|| -o.z / dp.z);
        let disk = face.and_then(|t| {
            let p = o + dp * t;
            d.plate
                .disks
                .iter()
                .position(|c| (p.x - c.x).powi(2) + (p.y - c.y).powi(2) <= self.r2)
                .map(|k| (t, k))
        });
        Ok(match (disk, scene_hit) {
            (Some((t, k)), Some(h)) if h.distance < t - SURFACE_EPS => {
                if k == self.this_disk {
                    return Err(HiddenBy(h.link));
                }
                Seen::Link(h.link)
            }
            (Some(_), _) => Seen::Disk,
            (None, Some(h)) => Seen::Link(h.link),
            (None, None) => Seen::Nothing,
        })
    }

    /// The grey level (before noise) of what a ray sees.
    fn level(&self, seen: Seen) -> f64 {
        let s = &self.disk.settings;
        match seen {
            Seen::Disk => s.disk_level,
            Seen::Link(l) if l == self.disk.plate_link => s.plate_level,
            Seen::Link(_) => s.link_level,
            Seen::Nothing => s.background_level,
        }
    }

    /// A link other than the plate's that a ray sees.
    fn other_link(&self, seen: Seen) -> Option<LinkIndex> {
        match seen {
            Seen::Link(l) if l != self.disk.plate_link => Some(l),
            _ => None,
        }
    }

    /// The mean grey level of pixel `(u, v)` and a link other than the plate it shows (the
    /// last one sampled). Adaptive supersampling: a pixel whose corners and centre all see the
    /// same surface is uniform; only the others are sampled n × n.
    fn pixel(&self, uf: f64, vf: f64) -> Result<(f64, Option<LinkIndex>), HiddenBy> {
        let probes = [
            self.trace(&Point2::new(uf, vf))?,
            self.trace(&Point2::new(uf - 0.5, vf - 0.5))?,
            self.trace(&Point2::new(uf + 0.5, vf - 0.5))?,
            self.trace(&Point2::new(uf - 0.5, vf + 0.5))?,
            self.trace(&Point2::new(uf + 0.5, vf + 0.5))?,
        ];
        let mut other = probes.iter().find_map(|&p| self.other_link(p));
        if probes.iter().all(|p| *p == probes[0]) {
            return Ok((self.level(probes[0]), other));
        }
        let n = self.disk.settings.samples.max(1);
        let mut total = 0.0;
        for sv in 0..n {
            for su in 0..n {
                let seen = self.trace(&Point2::new(
                    uf - 0.5 + (su as f64 + 0.5) / n as f64,
                    vf - 0.5 + (sv as f64 + 0.5) / n as f64,
                ))?;
                if let Some(l) = self.other_link(seen) {
                    other = Some(l);
                }
                total += self.level(seen);
            }
        }
        Ok((total / (n * n) as f64, other))
    }
}

impl Patch {
    /// The centroid of the disk's blob: pixels above `threshold` connected to the patch centre,
    /// weighted by their grey level above `plate_level`. A blob that touches another link or the
    /// patch border (or is empty) cannot be told from its surroundings.
    fn blob_centroid(
        &self,
        threshold: f64,
        plate_level: f64,
        plate_link: LinkIndex,
    ) -> Result<Point2<f64>, HiddenBy> {
        let (side, half) = (self.side, self.half);
        let (u0, v0) = self.centre_px;
        let centre = half as usize * side + half as usize;
        let mut in_blob = vec![false; side * side];
        let mut stack = vec![centre];
        let mut sum = Vector2::zeros();
        let mut weight = 0.0;
        while let Some(i) = stack.pop() {
            if in_blob[i] || self.grey[i] <= threshold {
                continue;
            }
            in_blob[i] = true;
            let (iu, iv) = (i % side, i / side);
            if let Some(l) = self.foreign[i] {
                return Err(HiddenBy(l));
            }
            if iu == 0 || iv == 0 || iu == side - 1 || iv == side - 1 {
                return Err(HiddenBy(plate_link));
            }
            let w = self.grey[i] - plate_level;
            sum += Vector2::new(
                (u0 - half + iu as i64) as f64,
                (v0 - half + iv as i64) as f64,
            ) * w;
            weight += w;
            stack.extend([i - 1, i + 1, i - side, i + side]);
        }
        if weight <= 0.0 {
            return Err(HiddenBy(plate_link));
        }
        Ok(Point2::from(sum / weight))
    }
}

/// The disk of `plate` (at `world_from_plate`) whose image centre lies nearest `px` in `cam`.
fn nearest_disk(
    plate: &PlateModel,
    world_from_plate: &Isometry3<f64>,
    cam: &Camera,
    px: &Point2<f64>,
) -> usize {
    let mut best = (f64::INFINITY, 0);
    for (i, d) in plate.disks.iter().enumerate() {
        if let Some(p) = cam.project(&(world_from_plate * d)) {
            let dist = (p - px).norm();
            if dist < best.0 {
                best = (dist, i);
            }
        }
    }
    best.1
}

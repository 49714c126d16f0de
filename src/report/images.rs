//! What `rig render` writes: each camera's picture of the posed robot as a PNG, with what the
//! measurement system made of every disk marked on it, and a CSV of every disk.
//!
//! Marks (colours also in the legend drawn at the bottom of every image):
//! * a green `+` at a measured disk's detected image position in this camera;
//! * an orange `x` on a disk lost as too oblique, a red `x` on one hidden by a link, a magenta
//!   `x` on one that did not triangulate, each at the disk's exact image centre;
//! * beside each plate, its name, how many disks were measured, and why the others were lost
//!   (also the disks outside the image or behind the camera, which cannot be drawn);
//! * at the top, the command (its number, group and sample) and the camera.
//!
//! Text is drawn with the public-domain 8 × 8 bitmap font of `font8x8`.

use font8x8::UnicodeFonts;
use nalgebra::{Point2, Vector3};

use crate::measure::camera::Camera;
use crate::measure::observe::{DiskStatus, MeasurementSystem, PlateLoss, PlateObservation};
use crate::measure::picture::Picture;
use crate::model::robot::Robot;
use crate::report::ReportError;

type Rgb = [u8; 3];

const GREEN: Rgb = [40, 220, 40];
const ORANGE: Rgb = [255, 160, 0];
const RED: Rgb = [255, 50, 50];
const MAGENTA: Rgb = [230, 60, 230];
const WHITE: Rgb = [255, 255, 255];
const BLACK: Rgb = [0, 0, 0];

/// An RGB canvas over a picture.
struct Canvas {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Canvas {
    fn from_picture(p: &Picture) -> Canvas {
        Canvas {
            width: p.width,
            height: p.height,
            rgb: p.grey.iter().flat_map(|&g| [g, g, g]).collect(),
        }
    }

    fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x < 0 || y < 0 || x >= self.width as i64 || y >= self.height as i64 {
            return;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        self.rgb[i..i + 3].copy_from_slice(&c);
    }

    fn plus(&mut self, at: &Point2<f64>, arm: i64, c: Rgb) {
        let (x, y) = (at.x.round() as i64, at.y.round() as i64);
        for d in -arm..=arm {
            self.set(x + d, y, c);
            self.set(x, y + d, c);
        }
    }

    fn cross(&mut self, at: &Point2<f64>, arm: i64, c: Rgb) {
        let (x, y) = (at.x.round() as i64, at.y.round() as i64);
        for d in -arm..=arm {
            self.set(x + d, y + d, c);
            self.set(x + d, y - d, c);
        }
    }

    /// Text with its top-left corner at `(x, y)`, on a black shadow so that it reads on any
    /// background; characters the font lacks are drawn as `?`.
    fn text(&mut self, x: i64, y: i64, s: &str, c: Rgb) {
        for (k, ch) in s.chars().enumerate() {
            let glyph = font8x8::BASIC_FONTS
                .get(ch)
                .or_else(|| font8x8::BASIC_FONTS.get('?'))
                .unwrap_or([0; 8]);
            let x0 = x + 8 * k as i64;
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        let (px, py) = (x0 + col, y + row as i64);
                        self.set(px + 1, py + 1, BLACK);
                        self.set(px, py, c);
                    }
                }
            }
        }
    }

    fn png(&self) -> Result<Vec<u8>, ReportError> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let failed = |e: png::EncodingError| ReportError::Format {
            file: "a rendered image".into(),
            message: e.to_string(),
        };
        let mut writer = encoder.write_header().map_err(failed)?;
        writer.write_image_data(&self.rgb).map_err(failed)?;
        writer.finish().map_err(failed)?;
        Ok(out)
    }
}

/// The colour of a lost disk's mark, if it can be drawn where it is.
fn colour(status: &DiskStatus) -> Option<Rgb> {
    match status {
        DiskStatus::Measured => Some(GREEN),
        DiskStatus::TooOblique { .. } => Some(ORANGE),
        DiskStatus::Occluded { .. } => Some(RED),
        DiskStatus::NotTriangulated => Some(MAGENTA),
        DiskStatus::Behind { .. } | DiskStatus::OutsideImage { .. } => None,
    }
}

/// What one command's image shows: which command, and what the camera made of each plate.
pub struct Frame<'a> {
    /// The caption's first line, e.g. "command 12: group pan, sample 3".
    pub title: String,
    pub robot: &'a Robot,
    pub system: &'a MeasurementSystem,
    /// The plate observations at this command, in the order of the ends.
    pub observed: &'a [PlateObservation],
    /// Each plate's pose, in the same order.
    pub world_from_plates: Vec<nalgebra::Isometry3<f64>>,
}

impl Frame<'_> {
    /// The PNG of camera `slot` (0 left, 1 right) over its `picture`.
    pub fn png(&self, slot: usize, picture: &Picture) -> Result<Vec<u8>, ReportError> {
        let cam = if slot == 0 {
            &self.system.rig.left
        } else {
            &self.system.rig.right
        };
        let mut canvas = Canvas::from_picture(picture);
        canvas.text(4, 4, &format!("{}, {} camera", self.title, cam.name), WHITE);
        let mut labels = Vec::new();
        for (o, world_from_plate) in self.observed.iter().zip(&self.world_from_plates) {
            self.mark_plate(&mut canvas, cam, slot, o, world_from_plate, &mut labels);
        }
        let legend: [(&str, Rgb); 4] = [
            ("+ measured", GREEN),
            ("x too oblique", ORANGE),
            ("x hidden by a link", RED),
            ("x not triangulated", MAGENTA),
        ];
        let y = picture.height as i64 - 12;
        let mut x = 4;
        for (words, c) in legend {
            canvas.text(x, y, words, c);
            x += 8 * (words.len() as i64 + 2);
        }
        canvas.png()
    }

    fn mark_plate(
        &self,
        canvas: &mut Canvas,
        cam: &Camera,
        slot: usize,
        o: &PlateObservation,
        world_from_plate: &nalgebra::Isometry3<f64>,
        labels: &mut Vec<[i64; 4]>,
    ) {
        let plate = &self.system.plate;
        let normal = world_from_plate.rotation * Vector3::z();
        let arm = 4;
        for (k, d) in o.disks.iter().enumerate() {
            let centre = world_from_plate * plate.disks[k];
            let detected = if slot == 0 { d.left_px } else { d.right_px };
            match (&d.status, detected) {
                (DiskStatus::Measured, Some(px)) => canvas.plus(&px, arm, GREEN),
                (status, _) => {
                    if let (Some(c), Some(px)) = (
                        colour(status),
                        cam.disk_image_centre(&centre, &normal, plate.radius()),
                    ) {
                        canvas.cross(&px, arm, c);
                    }
                }
            }
        }
        let Some(at) = cam.project(&world_from_plate.translation.vector.into()) else {
            return;
        };
        let name = &self.robot.link(o.end).name;
        let measured = o
            .disks
            .iter()
            .filter(|d| d.status == DiskStatus::Measured)
            .count();
        let first = format!("{name}: {measured}/{} disks", o.disks.len());
        let why = o.pose.as_ref().err().map(|loss| match loss {
            PlateLoss::TooFewDisks { causes, .. } => {
                format!("lost: {}", crate::measure::observe::causes_text(causes))
            }
            PlateLoss::Collinear { .. } => "lost: the disks seen lie on a line".to_string(),
        });
        let width = 8 * first.len().max(why.as_ref().map_or(0, String::len)) as i64;
        // Below the plate's image, centred on it.
        let below = (plate.disks.iter())
            .filter_map(|d| cam.project(&(world_from_plate * d)))
            .map(|p| p.y - at.y)
            .fold(0.0, f64::max);
        let right_edge = cam.intrinsics.size_px[0] as i64 - width - 4;
        let x = ((at.x - 4.0 * first.len() as f64) as i64)
            .min(right_edge)
            .max(4);
        let mut y = (at.y + below + 14.0).max(16.0) as i64;
        // Below any label already drawn that it would overlap.
        while let Some(l) = labels
            .iter()
            .find(|l| x < l[2] && l[0] < x + width && y < l[3] && l[1] < y + 20)
        {
            y = l[3] + 2;
        }
        labels.push([x, y, x + width, y + 20]);
        canvas.text(x, y, &first, WHITE);
        if let Some(why) = why {
            canvas.text(x, y + 10, &why, RED);
        }
    }
}

/// The header of `disks.csv`.
pub const DISKS_HEADER: &str =
    "command,group,sample,target,disk,status,left_u_px,left_v_px,right_u_px,right_v_px";

/// The rows of `disks.csv` for one command's plate observations: every disk's status (the
/// cause, with its camera and link, for a lost one) and its image positions.
pub fn disk_rows(
    command: usize,
    group: &str,
    sample: u64,
    robot: &Robot,
    observed: &[PlateObservation],
) -> Vec<String> {
    let px = |p: Option<Point2<f64>>| match p {
        Some(p) => (format!("{:.4}", p.x), format!("{:.4}", p.y)),
        None => (String::new(), String::new()),
    };
    let mut rows = Vec::new();
    for o in observed {
        for (k, d) in o.disks.iter().enumerate() {
            let status = match (&d.status, d.status.cause()) {
                (DiskStatus::TooOblique { angle_rad, .. }, Some(why)) => {
                    format!("{why} ({:.1} deg)", angle_rad.to_degrees())
                }
                (_, Some(why)) => why,
                (_, None) => "measured".to_string(),
            };
            let (lu, lv) = px(d.left_px);
            let (ru, rv) = px(d.right_px);
            rows.push(format!(
                "{command},{group},{sample},{},{k},{status},{lu},{lv},{ru},{rv}",
                robot.link(o.end).name
            ));
        }
    }
    rows
}

/// Writes `rendering` into the report directory `dest` (`cmdNNN_left.png`, `cmdNNN_right.png`
/// per command, and `disks.csv`), all or nothing; returns what to print: how many images, and
/// the plate views measured and lost.
pub fn write(
    rendering: &crate::experiment::render::Rendering<'_>,
    dest: &std::path::Path,
) -> Result<String, ReportError> {
    use rayon::prelude::*;
    let robot = &rendering.truth;
    let s = rendering.scenario;
    let images: Vec<[Vec<u8>; 2]> = rendering
        .frames
        .par_iter()
        .map(|f| {
            let pictures = rendering.pictures(f);
            let c = &f.command;
            let frame = Frame {
                title: format!(
                    "command {}: group {}, sample {}",
                    f.index,
                    c.group.name(robot),
                    c.id
                ),
                robot,
                system: rendering.system,
                observed: &f.observed,
                world_from_plates: s.ends.iter().map(|&e| f.world_from_link[e]).collect(),
            };
            Ok([frame.png(0, &pictures[0])?, frame.png(1, &pictures[1])?])
        })
        .collect::<Result<_, ReportError>>()?;
    let report = crate::report::output::ReportDir::create(dest, "render")?;
    let mut csv = String::from(DISKS_HEADER);
    csv.push('\n');
    let (mut measured, mut views) = (0, 0);
    let mut lost: Vec<(crate::measure::view::ViewLoss, usize)> = Vec::new();
    for (f, [left, right]) in rendering.frames.iter().zip(&images) {
        report.write(&format!("cmd{:03}_left.png", f.index), left)?;
        report.write(&format!("cmd{:03}_right.png", f.index), right)?;
        let group = f.command.group.name(robot);
        for row in disk_rows(f.index, &group, f.command.id, robot, &f.observed) {
            csv.push_str(&row);
            csv.push('\n');
        }
        for o in &f.observed {
            views += 1;
            match o.loss_cause() {
                None => measured += 1,
                Some(why) => crate::measure::view::tally(&mut lost, why),
            }
        }
    }
    report.write("disks.csv", csv.as_bytes())?;
    report.commit()?;
    let mut text = format!(
        "{} commanded configurations, {} images: {measured} of {views} plate views measured",
        rendering.frames.len(),
        2 * rendering.frames.len()
    );
    if !lost.is_empty() {
        let parts: Vec<String> = lost.iter().map(|(w, n)| format!("{n} {w}")).collect();
        text.push_str(&format!("; lost: {}", parts.join(", ")));
    }
    text.push('\n');
    Ok(text)
}

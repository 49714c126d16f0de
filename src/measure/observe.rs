//! The virtual measurement system at work: which disks of which plates the stereo pair sees,
//! where their images are (two observation models), the triangulated disk centres and the
//! plate poses fitted to them, ready for the identifier's measurement format.
//!
//! * Visibility: a disk is measured when, for both cameras, it is wholly in front, its image lies
//!   inside the image (with a margin), it is seen at less than `max_angle_rad` from its normal,
//!   and no link of the robot lies between the camera and the disk (rays to the disk's centre and
//!   eight rim points, or, when rendering, every sample that would land on the disk).
//! * `gaussian`: the image of a disk is the centre of its projected ellipse plus N(0, σ²) per
//!   pixel coordinate.
//! * `render`: each disk's image patch is rendered by casting rays against the plate's disks,
//!   the plate and every link: five per pixel (corners and centre), and `samples²` in pixels
//!   where those five disagree (edges); grey levels get Gaussian sensor noise and are
//!   quantised to 8 bits; the disk's image position is the centroid of the grey levels above
//!   the plate's over the disk's blob (the pixels more than three noise deviations above the
//!   plate, connected to the predicted centre). A blob that touches another link is rejected as
//!   occluded by it.
//! * Each disk is triangulated; the plate pose is the rigid fit of the plate model to the
//!   measured disks (so a hidden disk does not bias it), and the calibration point is the pose's
//!   translation. The perspective shift of each disk's image centre is then predicted from the
//!   fitted pose and removed (eccentricity correction), and the fit repeated, so that noise-free
//!   observations give the exact pose.
//!
//! The mathematics: docs/MATH.md §5f–§5h.

use nalgebra::{Isometry3, Matrix3, Matrix6, Point2, Point3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::measure::camera::{Camera, StereoRig, Triangulated};
use crate::measure::measurement::PointMeasurement;
use crate::measure::plate::{PlateModel, rigid_fit, rigid_fit_covariance};
use crate::measure::render::{DiskRender, RenderSettings};
use crate::measure::scene::{SURFACE_EPS, Scene};
use crate::measure::view::{View, ViewLoss, tally};
use crate::model::geometry::perpendicular_basis;
use crate::model::robot::{LinkIndex, Robot};
use crate::truth::random::{Rng, normal};

/// How disk images are made.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ObservationModel {
    /// Ellipse centres plus Gaussian pixel noise (σ in pixels).
    Gaussian { sigma_px: f64 },
    /// Rendered patches and their centroids.
    Render(RenderSettings),
}

/// What counts as a visible disk and a measured plate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Visibility {
    /// Largest angle between a disk's normal and its direction to a camera, rad.
    pub max_angle_rad: f64,
    /// Smallest distance of a disk's image from the image border, pixels.
    pub margin_px: f64,
    /// Fewest disks for a plate pose (at least 3, not all on one line).
    pub min_disks: usize,
}

impl Visibility {
    /// Whether a disk (or plate) of normal `normal` is turned beyond the largest view angle from
    /// a camera in the direction `to_camera`; with the angle, rad.
    pub fn too_oblique(&self, normal: &Vector3<f64>, to_camera: &Vector3<f64>) -> (bool, f64) {
        let angle = crate::model::geometry::angle_between(normal, to_camera);
        (angle > self.max_angle_rad, angle)
    }
}

impl Default for Visibility {
    fn default() -> Self {
        use crate::measure::paper;
        Visibility {
            max_angle_rad: paper::MAX_VIEW_ANGLE_RAD,
            margin_px: paper::IMAGE_MARGIN_PX,
            min_disks: paper::MIN_DISKS,
        }
    }
}

/// The measurement system: the stereo pair, the plate model, how disks are imaged and seen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasurementSystem {
    pub rig: StereoRig,
    pub plate: PlateModel,
    pub model: ObservationModel,
    pub visibility: Visibility,
    /// Remove the predicted perspective shift of each disk's image centre.
    pub eccentricity_correction: bool,
    /// The pixel noise the covariances assume, when it differs from the model's own (set by
    /// [`MeasurementSystem::observe_expected`]).
    #[serde(skip)]
    pub covariance_sigma_px: Option<f64>,
}

impl MeasurementSystem {
    /// The paper's system with the given observation model.
    pub fn paper(model: ObservationModel) -> Self {
        MeasurementSystem {
            rig: StereoRig::paper(),
            plate: PlateModel::default(),
            model,
            visibility: Visibility::default(),
            eccentricity_correction: crate::measure::paper::ECCENTRICITY_CORRECTION,
            covariance_sigma_px: None,
        }
    }

    /// The pixel noise per coordinate of this system's disk images.
    pub fn sigma_px(&self) -> f64 {
        if let Some(s) = self.covariance_sigma_px {
            return s;
        }
        match self.model {
            ObservationModel::Gaussian { sigma_px } => sigma_px,
            ObservationModel::Render(r) => r.centroid_sigma_px,
        }
    }
}

/// Why a disk was not measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum DiskStatus {
    Measured,
    Behind {
        camera: String,
    },
    OutsideImage {
        camera: String,
    },
    TooOblique {
        camera: String,
        angle_rad: f64,
    },
    Occluded {
        camera: String,
        link: String,
    },
    /// The two image positions did not triangulate.
    NotTriangulated,
}

impl DiskStatus {
    /// Why the disk was lost, naming the camera and the link ("too oblique to the left camera",
    /// "hidden from the right camera by pan_link"); `None` for a measured disk.
    pub fn cause(&self) -> Option<String> {
        Some(match self {
            DiskStatus::Measured => return None,
            DiskStatus::Behind { camera } => format!("behind the {camera} camera"),
            DiskStatus::OutsideImage { camera } => format!("outside the {camera} image"),
            DiskStatus::TooOblique { camera, .. } => format!("too oblique to the {camera} camera"),
            DiskStatus::Occluded { camera, link } => {
                format!("hidden from the {camera} camera by {link}")
            }
            DiskStatus::NotTriangulated => "not triangulated".to_string(),
        })
    }
}

/// One disk as the measurement system saw it.
#[derive(Debug, Clone, PartialEq)]
pub struct DiskObservation {
    pub status: DiskStatus,
    /// Image positions (before any eccentricity correction).
    pub left_px: Option<Point2<f64>>,
    pub right_px: Option<Point2<f64>>,
    /// The triangulated centre (after correction), with its covariance.
    pub triangulated: Option<Triangulated>,
}

/// A measured plate pose.
#[derive(Debug, Clone, PartialEq)]
pub struct PlatePose {
    pub world_from_plate: Isometry3<f64>,
    /// First-order covariance of (rotation vector, translation), from the disks' covariances.
    pub covariance: Matrix6<f64>,
    pub disks_used: usize,
    /// RMS distance between the measured disks and the fitted model, metres.
    pub residual_m: f64,
}

/// One plate as the measurement system saw it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlateObservation {
    /// Link index of the end carrying the plate.
    pub end: LinkIndex,
    pub disks: Vec<DiskObservation>,
    /// The pose, or why the plate was not measured.
    pub pose: Result<PlatePose, PlateLoss>,
}

/// Why a plate's pose was not measured.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlateLoss {
    /// Fewer disks measured than a pose needs.
    #[error("only {measured} of {disks} disks visible, {needed} needed ({})", causes_text(.causes))]
    TooFewDisks {
        measured: usize,
        disks: usize,
        needed: usize,
        /// Why the other disks were lost ("behind the left camera", "hidden from the right
        /// camera by LINK", ...), with how many, in the order the causes first appear.
        causes: Vec<(String, usize)>,
    },
    /// The measured disks lie on one line, which leaves the rotation about it free.
    #[error("the {measured} visible disks lie on one line: no orientation")]
    Collinear { measured: usize },
}

/// `3 too oblique to the left camera, 2 outside the right image`.
pub(crate) fn causes_text(causes: &[(String, usize)]) -> String {
    let parts: Vec<String> = causes.iter().map(|(w, n)| format!("{n} {w}")).collect();
    parts.join(", ")
}

/// A plate in front of the rig, as the disk observations need it.
struct PlateInView<'a> {
    robot: &'a Robot,
    scene: &'a Scene,
    /// Link index of the end carrying the plate.
    end: LinkIndex,
    world_from_plate: &'a Isometry3<f64>,
    /// The plate's normal (its `+z`) in the measurement frame.
    normal: Vector3<f64>,
}

impl PlateObservation {
    /// The calibration point measurement (plate centre and orientation), if measured.
    pub fn to_point(&self) -> Option<PointMeasurement> {
        let pose = self.pose.as_ref().ok()?;
        Some(PointMeasurement {
            end: self.end,
            point_in_world: Point3::from(pose.world_from_plate.translation.vector),
            world_from_plate_rotation: Some(pose.world_from_plate.rotation),
            covariance_m2: self.point_covariance().filter(|c| c.cholesky().is_some()),
            line: 0,
        })
    }

    /// The calibration point measurement, or why the plate was not measured.
    pub fn view(&self) -> View {
        self.to_point().ok_or_else(|| self.cause_of_loss())
    }

    /// Why the plate was not measured (the most common reason among its lost disks: "outside
    /// the image", "too oblique", "hidden by LINK", "behind the camera", "not triangulated"), or
    /// `None` when it was measured.
    pub fn loss_cause(&self) -> Option<ViewLoss> {
        self.pose.is_err().then(|| self.cause_of_loss())
    }

    /// The most common reason among the lost disks, the first of them on a tie (counts keep
    /// the disks' order); "disks in a line" when no disk was lost.
    fn cause_of_loss(&self) -> ViewLoss {
        let mut counts: Vec<(ViewLoss, usize)> = Vec::new();
        for d in &self.disks {
            let why = match &d.status {
                DiskStatus::Measured => continue,
                DiskStatus::Behind { .. } => ViewLoss::BehindCamera,
                DiskStatus::OutsideImage { .. } => ViewLoss::OutsideImage,
                DiskStatus::TooOblique { .. } => ViewLoss::TooOblique,
                DiskStatus::Occluded { link, .. } => ViewLoss::HiddenBy { link: link.clone() },
                DiskStatus::NotTriangulated => ViewLoss::NotTriangulated,
            };
            tally(&mut counts, why);
        }
        let best = counts.iter().map(|(_, n)| *n).max();
        counts
            .into_iter()
            .find(|(_, n)| Some(*n) == best)
            .map_or(ViewLoss::DisksInLine, |(w, _)| w)
    }

    /// The point's 3×3 covariance (the translation block of the pose covariance), m².
    pub fn point_covariance(&self) -> Option<Matrix3<f64>> {
        let pose = self.pose.as_ref().ok()?;
        Some(pose.covariance.fixed_view::<3, 3>(3, 3).into_owned())
    }
}

/// The eight rim directions used for occlusion tests.
fn rim_points(centre: &Point3<f64>, normal: &Vector3<f64>, radius: f64) -> Vec<Point3<f64>> {
    let (a, b) = perpendicular_basis(normal);
    let mut pts = vec![*centre];
    for k in 0..8 {
        let phi = k as f64 * std::f64::consts::FRAC_PI_4;
        pts.push(centre + (a * phi.cos() + b * phi.sin()) * radius);
    }
    pts
}

impl MeasurementSystem {
    /// Observes the plates carried by the end links `ends` of `robot`, whose links are at
    /// `world_from_link` (the plate frame is the end link's frame). Noise comes from `rng`.
    pub fn observe(
        &self,
        robot: &Robot,
        world_from_link: &[Isometry3<f64>],
        ends: &[LinkIndex],
        rng: &mut Rng,
    ) -> Vec<PlateObservation> {
        let scene = Scene::new(robot, world_from_link);
        ends.iter()
            .map(|&end| self.observe_plate(robot, &scene, end, &world_from_link[end], rng))
            .collect()
    }

    /// The first-order covariance of the origin of a plate at `world_from_plate` measured with
    /// pixel noise `sigma_px` on every disk (the translation block of the plate pose's
    /// covariance, every disk used): what the system states of such a point. `None` where a disk
    /// projects into neither camera.
    pub fn plate_point_covariance(
        &self,
        world_from_plate: &Isometry3<f64>,
        sigma_px: f64,
    ) -> Option<Matrix3<f64>> {
        let covariances: Vec<Matrix3<f64>> = (self.plate.disks.iter())
            .map(|d| {
                self.rig
                    .predicted_covariance(&(world_from_plate * d), sigma_px)
            })
            .collect::<Option<_>>()?;
        let pose = rigid_fit_covariance(world_from_plate, &self.plate.disks, &covariances);
        Some(pose.fixed_view::<3, 3>(3, 3).into_owned())
    }

    /// What the system measures on average: the exact disk image centres (no noise, no
    /// rendering), with the covariances of this system's noise. For predictions.
    pub fn observe_expected(
        &self,
        robot: &Robot,
        world_from_link: &[Isometry3<f64>],
        ends: &[LinkIndex],
    ) -> Vec<PlateObservation> {
        let sigma_px = self.sigma_px();
        let mut exact = self.clone();
        exact.model = ObservationModel::Gaussian { sigma_px: 0.0 };
        exact.covariance_sigma_px = Some(sigma_px);
        let mut rng = crate::truth::random::rng(0, 0);
        exact.observe(robot, world_from_link, ends, &mut rng)
    }

    fn observe_plate(
        &self,
        robot: &Robot,
        scene: &Scene,
        end: LinkIndex,
        world_from_plate: &Isometry3<f64>,
        rng: &mut Rng,
    ) -> PlateObservation {
        let at = PlateInView {
            robot,
            scene,
            end,
            world_from_plate,
            normal: world_from_plate.rotation * Vector3::z(),
        };
        let centres: Vec<Point3<f64>> = self
            .plate
            .disks
            .iter()
            .map(|d| world_from_plate * d)
            .collect();
        let mut disks: Vec<DiskObservation> = centres
            .iter()
            .map(|c| self.observe_disk(&at, c, rng))
            .collect();
        let pose = self.fit_pose(&mut disks);
        PlateObservation { end, disks, pose }
    }

    /// One disk (centre `c`) in both cameras, triangulated when both see it.
    fn observe_disk(
        &self,
        at: &PlateInView<'_>,
        c: &Point3<f64>,
        rng: &mut Rng,
    ) -> DiskObservation {
        let mut status = DiskStatus::Measured;
        let mut images = [None, None];
        for (slot, cam) in [&self.rig.left, &self.rig.right].into_iter().enumerate() {
            // Draw the noise whatever happens, so that one disk's visibility never shifts
            // another's noise.
            let noise = Vector2::new(normal(rng), normal(rng));
            if status != DiskStatus::Measured {
                continue;
            }
            match self.image_of(at, cam, c, noise, rng) {
                Ok(px) => images[slot] = Some(px),
                Err(s) => status = s,
            }
        }
        let triangulated = match (status == DiskStatus::Measured, images) {
            (true, [Some(l), Some(r)]) => {
                let t = self.rig.triangulate(&l, &r, self.sigma_px());
                if t.is_none() {
                    status = DiskStatus::NotTriangulated;
                }
                t
            }
            _ => None,
        };
        DiskObservation {
            status,
            left_px: images[0],
            right_px: images[1],
            triangulated,
        }
    }

    /// The image position of one disk (centre `centre`) in one camera, or why there is none.
    fn image_of(
        &self,
        at: &PlateInView<'_>,
        cam: &Camera,
        centre: &Point3<f64>,
        noise: Vector2<f64>,
        rng: &mut Rng,
    ) -> Result<Point2<f64>, DiskStatus> {
        let radius = self.plate.radius();
        let normal = &at.normal;
        let camera = || cam.name.clone();
        let Some(ellipse) = cam.disk_image_centre(centre, normal, radius) else {
            return Err(DiskStatus::Behind { camera: camera() });
        };
        let to_camera = cam.centre() - centre;
        let (oblique, angle) = self.visibility.too_oblique(normal, &to_camera);
        if oblique {
            return Err(DiskStatus::TooOblique {
                camera: camera(),
                angle_rad: angle,
            });
        }
        let depth = (cam.world_from_camera.inverse() * centre).z;
        let r_px = cam.intrinsics.focal_px() * radius / depth;
        if !cam.in_image(&ellipse, r_px + self.visibility.margin_px) {
            return Err(DiskStatus::OutsideImage { camera: camera() });
        }
        let hidden_by = |link: LinkIndex| DiskStatus::Occluded {
            camera: camera(),
            link: at.robot.link(link).name.clone(),
        };
        match self.model {
            ObservationModel::Gaussian { sigma_px } => {
                for p in rim_points(centre, normal, radius) {
                    let (dir, dist) = unit(p - cam.centre());
                    if let Some(hit) = at.scene.first_hit(&cam.centre(), &dir, dist - SURFACE_EPS) {
                        return Err(hidden_by(hit.link));
                    }
                }
                Ok(ellipse + noise * sigma_px)
            }
            ObservationModel::Render(settings) => DiskRender {
                scene: at.scene,
                cam,
                plate: &self.plate,
                plate_link: at.end,
                world_from_plate: at.world_from_plate,
                predicted_px: ellipse,
                radius_px: r_px,
                settings,
            }
            .centroid(rng)
            .map_err(|hidden| hidden_by(hidden.0)),
        }
    }

    /// Fits the plate pose to the measured disks, with eccentricity correction.
    fn fit_pose(&self, disks: &mut [DiskObservation]) -> Result<PlatePose, PlateLoss> {
        let used: Vec<usize> = (0..disks.len())
            .filter(|&i| disks[i].status == DiskStatus::Measured)
            .collect();
        if used.len() < self.visibility.min_disks.max(3) {
            return Err(self.too_few_disks(disks, used.len()));
        }
        let model: Vec<Point3<f64>> = used.iter().map(|&i| self.plate.disks[i]).collect();
        let fit_once = |disks: &[DiskObservation]| -> Option<Isometry3<f64>> {
            let measured: Vec<Point3<f64>> = used
                .iter()
                .map(|&i| triangulated(&disks[i]).point_in_world)
                .collect();
            rigid_fit(&model, &measured)
        };
        let Some(mut pose) = fit_once(disks) else {
            return Err(PlateLoss::Collinear {
                measured: used.len(),
            });
        };
        if self.eccentricity_correction {
            for _ in 0..3 {
                self.correct_eccentricity(&pose, &used, disks);
                match fit_once(disks) {
                    Some(p) => pose = p,
                    None => break,
                }
            }
        }
        let covariances: Vec<Matrix3<f64>> = used
            .iter()
            .map(|&i| triangulated(&disks[i]).covariance)
            .collect();
        let residual_m = (used
            .iter()
            .zip(&model)
            .map(|(&i, m)| (pose * m - triangulated(&disks[i]).point_in_world).norm_squared())
            .sum::<f64>()
            / used.len() as f64)
            .sqrt();
        Ok(PlatePose {
            world_from_plate: pose,
            covariance: rigid_fit_covariance(&pose, &model, &covariances),
            disks_used: used.len(),
            residual_m,
        })
    }

    /// Re-triangulates the measured disks `used` with the perspective shift of their image
    /// centres, predicted from the fitted `pose`, removed.
    fn correct_eccentricity(
        &self,
        pose: &Isometry3<f64>,
        used: &[usize],
        disks: &mut [DiskObservation],
    ) {
        let radius = self.plate.radius();
        let normal = pose.rotation * Vector3::z();
        for &i in used {
            let c = pose * self.plate.disks[i];
            let shift = |cam: &Camera| -> Option<Vector2<f64>> {
                Some(cam.disk_image_centre(&c, &normal, radius)? - cam.project(&c)?)
            };
            let (Some(sl), Some(sr)) = (shift(&self.rig.left), shift(&self.rig.right)) else {
                continue;
            };
            let d = &mut disks[i];
            // A measured disk has both images (see `observe_disk`).
            let (Some(left), Some(right)) = (d.left_px, d.right_px) else {
                continue;
            };
            if let Some(t) = self
                .rig
                .triangulate(&(left - sl), &(right - sr), self.sigma_px())
            {
                d.triangulated = Some(t);
            }
        }
    }

    /// The loss of a plate with only `measured` disks measured, with why the others were lost.
    fn too_few_disks(&self, disks: &[DiskObservation], measured: usize) -> PlateLoss {
        let mut causes: Vec<(String, usize)> = Vec::new();
        for why in disks.iter().filter_map(|d| d.status.cause()) {
            tally(&mut causes, why);
        }
        PlateLoss::TooFewDisks {
            measured,
            disks: disks.len(),
            needed: self.visibility.min_disks.max(3),
            causes,
        }
    }
}

/// The triangulated centre of a measured disk.
fn triangulated(disk: &DiskObservation) -> Triangulated {
    // A disk is `Measured` only once triangulated (see `observe_disk`), and `fit_pose` reads
    // only measured disks.
    disk.triangulated.expect("a measured disk is triangulated")
}

fn unit(v: Vector3<f64>) -> (Vector3<f64>, f64) {
    let n = v.norm();
    (v / n, n)
}

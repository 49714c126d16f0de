//! What `rig identify` gives a controller (docs/guide/deploy.md): the calibrated robot in its
//! own base frame (`calibrated.urdf`) and in the measurement frame
//! (`calibrated_measurement_frame.urdf`), the measurement frame's pose, the corrections per
//! joint against the nominal (`corrections.csv`, printed), and for the compensated method its
//! terms (`compensation.json`), which the URDF does not carry.

use std::fmt::Write as _;

use nalgebra::Isometry3;
use serde::Serialize;

use super::{ReportError, format_err};
use crate::check::show;
use crate::identify::compensated::Compensation;
use crate::model::base_frame::{InBaseFrame, JointCorrection, corrections, in_base_frame};
use crate::model::robot::{Robot, RobotError};

/// The calibrated robot as it is deployed.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// In the robot's base frame, with the measurement frame's pose.
    pub base: InBaseFrame,
    /// The same robot under a `measurement_frame` root (its mount the pose).
    pub in_measurement_frame: Robot,
    /// Each joint's origin against the nominal's, in the base frame.
    pub corrections: Vec<JointCorrection>,
}

impl Calibrated {
    /// From `calibrated`, the identified robot rooted at the measurement frame as
    /// `CpcModel::to_robot` makes it from `nominal`.
    pub fn new(calibrated: &Robot, nominal: &Robot) -> Result<Calibrated, RobotError> {
        let base = in_base_frame(calibrated, nominal)?;
        let in_measurement_frame = base
            .robot
            .in_measurement_frame(&base.measurement_from_base)?;
        let corrections = corrections(&base.robot, nominal);
        Ok(Calibrated {
            base,
            in_measurement_frame,
            corrections,
        })
    }
}

/// A pose as model.json gives it: translation, URDF roll–pitch–yaw and the quaternion.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct PoseJson {
    pub xyz_m: [f64; 3],
    pub rpy_deg: [f64; 3],
    pub quaternion_wxyz: [f64; 4],
}

impl PoseJson {
    /// The pose read back: from its translation and quaternion (the rpy are for people), or
    /// why it is not a pose (a coordinate beyond ±10 km, a quaternion not of unit length to
    /// 1e-9).
    pub fn pose(&self) -> Result<Isometry3<f64>, String> {
        if !(self.xyz_m.iter()).all(|v| {
            crate::check::within(*v, -crate::check::MAX_LENGTH_M, crate::check::MAX_LENGTH_M)
        }) {
            return Err("its xyz_m are not coordinates within 10 km".into());
        }
        let [w, i, j, k] = self.quaternion_wxyz;
        let q = nalgebra::Quaternion::new(w, i, j, k);
        let unit = (q.norm() - 1.0).abs() < 1e-9;
        if !unit {
            return Err("its quaternion_wxyz is not of unit length".into());
        }
        let pose = Isometry3::from_parts(
            nalgebra::Translation3::from(nalgebra::Vector3::from(self.xyz_m)),
            nalgebra::UnitQuaternion::from_quaternion(q),
        );
        let rpy = crate::model::geometry::pose_from_xyz_rpy(
            self.xyz_m,
            self.rpy_deg.map(f64::to_radians),
        );
        let same = rpy.rotation.angle_to(&pose.rotation) < 1e-6;
        if !same {
            return Err("its rpy_deg and quaternion_wxyz are not the same rotation".into());
        }
        Ok(pose)
    }

    pub fn of(pose: &Isometry3<f64>) -> PoseJson {
        let (r, p, y) = crate::model::urdf::rpy_from_rotation(&pose.rotation);
        let q = pose.rotation.quaternion();
        PoseJson {
            xyz_m: pose.translation.vector.into(),
            rpy_deg: [r, p, y].map(f64::to_degrees),
            quaternion_wxyz: [q.w, q.i, q.j, q.k],
        }
    }
}

/// `corrections.csv`: one row per corrected joint, mm and degrees.
pub fn corrections_csv(rows: &[JointCorrection]) -> Result<String, ReportError> {
    let err = format_err("corrections.csv");
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "joint",
        "dx_mm",
        "dy_mm",
        "dz_mm",
        "droll_deg",
        "dpitch_deg",
        "dyaw_deg",
        "about_axis_deg",
        "axis_tilt_deg",
    ])
    .map_err(|e| err(&e))?;
    for c in rows {
        let mut row = vec![c.joint.clone()];
        row.extend(c.dxyz_mm.iter().chain(&c.drpy_deg).map(|v| v.to_string()));
        row.extend(
            [c.about_axis_deg, c.axis_tilt_deg].map(|v| v.map_or(String::new(), |v| v.to_string())),
        );
        w.write_record(&row).map_err(|e| err(&e))?;
    }
    let bytes = w.into_inner().map_err(|e| err(&e))?;
    String::from_utf8(bytes).map_err(|e| err(&e))
}

/// The printed corrections: the measurement frame's pose, then one line per joint.
pub fn corrections_text(calibrated: &Calibrated) -> String {
    let pose = PoseJson::of(&calibrated.base.measurement_from_base);
    let mm = pose.xyz_m.map(|v| show(v * 1e3));
    let deg = pose.rpy_deg.map(show);
    let mut out = format!(
        "calibrated URDF in the robot's base frame (joint '{}' as drawn); the base in the measurement frame: xyz ({}, {}, {}) mm, rpy ({}, {}, {}) deg\n",
        first_joint(&calibrated.base.robot),
        mm[0],
        mm[1],
        mm[2],
        deg[0],
        deg[1],
        deg[2]
    );
    if calibrated.corrections.is_empty() {
        out.push_str("no joint origin differs from the nominal's\n\n");
        return out;
    }
    let _ = writeln!(
        out,
        "{:<16} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>10}",
        "joint", "dx_mm", "dy_mm", "dz_mm", "droll", "dpitch", "dyaw", "about_axis", "axis_tilt"
    );
    for c in &calibrated.corrections {
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
        let _ = writeln!(
            out,
            "{:<16} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>9.4} {:>10} {:>10}",
            c.joint,
            c.dxyz_mm[0],
            c.dxyz_mm[1],
            c.dxyz_mm[2],
            c.drpy_deg[0],
            c.drpy_deg[1],
            c.drpy_deg[2],
            opt(c.about_axis_deg),
            opt(c.axis_tilt_deg)
        );
    }
    out.push_str("(mm and degrees, in each joint's parent link frame; about_axis: the turn about the joint's own axis, an encoder offset)\n\n");
    out
}

fn first_joint(robot: &Robot) -> String {
    match robot.dof() {
        0 => "-".to_string(),
        _ => robot.movable(0).name.clone(),
    }
}

/// What `compensation.json` holds.
#[derive(Debug, Serialize)]
struct CompensationFile<'a> {
    /// The method that wrote it.
    method: &'static str,
    /// What the file is to the URDF beside it.
    applies_to: &'static str,
    compensation: Option<&'a Compensation>,
}

/// `compensation.json`: the compensated method's terms, with what they act on and their
/// standard errors, beside the geometry-only URDF; `null` for a method that identifies the
/// geometry only.
pub fn compensation_json(
    c: Option<&Compensation>,
    method: crate::experiment::scenario::Method,
) -> Result<String, ReportError> {
    let file = CompensationFile {
        method: method.name(),
        applies_to: match c {
            Some(_) => {
                "calibrated.urdf carries the identified geometry only; these servo compliances (rad/(N·m) or m/N), backlashes (half-play, rad or m), frictions (N·m or N) and link compliances act on top of it under the gravity loads of the robot's inertials. rig predict --model DIR applies both."
            }
            None => "this method identifies the geometry only: calibrated.urdf is the whole model.",
        },
        compensation: c,
    };
    serde_json::to_string_pretty(&file)
        .map(|s| s + "\n")
        .map_err(|e| format_err("compensation.json")(&e))
}

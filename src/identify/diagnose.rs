//! What a refused group's data tell of the cause, for the refusals' advice: a later joint that
//! follows the swept one exactly (a controller's coupled joint read as the URDF's,
//! [`later_joint_advice`]), points that follow no one joint's motion (joint values that do not
//! match the points, which no wider sweep mends, [`sweep_advice`]).

use nalgebra::Vector3;

use super::fit::JointFitResult;
use crate::check::show;
use crate::measure::measurement::Sample;
use crate::model::robot::Robot;

/// The change of joint `m` per change of joint `k` when `m` follows `k` exactly over `all`
/// (a straight line through every sample's values within `tolerance`, m or rad: the checks'
/// `STILL_TOLERANCE`).
pub(super) fn follows(all: &[&Sample], k: usize, m: usize, tolerance: f64) -> Option<f64> {
    let n = all.len() as f64;
    let mean = |j: usize| all.iter().map(|s| s.q[j]).sum::<f64>() / n;
    let (mk, mm) = (mean(k), mean(m));
    let skk: f64 = all.iter().map(|s| (s.q[k] - mk).powi(2)).sum();
    let skm: f64 = all.iter().map(|s| (s.q[k] - mk) * (s.q[m] - mm)).sum();
    if all.len() < 3 || skk <= tolerance.powi(2) {
        return None;
    }
    let r = skm / skk;
    let exact = all
        .iter()
        .all(|s| ((s.q[m] - mm) - r * (s.q[k] - mk)).abs() <= tolerance);
    (exact && r.is_finite()).then_some(r)
}

/// The fit residual, as a share of the points' spread, above which a group's points follow no
/// one joint's motion (a measurement's noise and a robot's non-geometric error leave well under
/// 1 %).
const NOT_ONE_MOTION: f64 = 0.05;

/// What helps an undetermined fit of joint `k` to `points`: a wider or denser sweep (with
/// `offset_advice`, an offset the point would need),
/// unless the points follow no one joint's motion ([`NOT_ONE_MOTION`]), where no sweep helps and
/// the joint values do not match the points.
pub(super) fn sweep_advice(
    robot: &Robot,
    k: usize,
    points: &[Vector3<f64>],
    offset_advice: String,
    fit: &JointFitResult,
) -> String {
    let n = points.len() as f64;
    let mean = points.iter().sum::<Vector3<f64>>() / n;
    let spread = (points
        .iter()
        .map(|p| (p - mean).norm_squared())
        .sum::<f64>()
        / n)
        .sqrt();
    if !(fit.residual_rms_m > NOT_ONE_MOTION * spread && fit.residual_rms_m > 1e-3) {
        return format!("sweep a wider range or take more samples{}", offset_advice);
    }
    let name = &robot.movable(k).name;
    let coupling = (0..robot.dof())
        .find(|&m| robot.movable_parent(m) == Some(k))
        .map(|m| {
            let next = &robot.movable(m).name;
            format!(" (e.g. --couple '{next}={next}+{name}' for a J3 measured from the horizontal, as on FANUC and ABB arms)")
        })
        .unwrap_or_default();
    format!(
        "but the points follow no one joint's motion: the fit residual is {} % of their spread ({} mm RMS), far beyond any measurement's noise, and no sweep helps: the joint values do not match the points. A controller that measures a joint from another gives its values through a coupling{coupling}; else check the joint columns and their units, and that the points are this robot's",
        show((100.0 * fit.residual_rms_m / spread).round()),
        show(spread * 1e3)
    )
}

/// The advice of [`IdentifyError::LaterJointMoves`]: the coupling a joint that follows the
/// swept one exactly asks for, or what the methods need.
pub(super) fn later_joint_advice(
    group: &str,
    joint: &str,
    moves_with: Option<f64>,
    coupled: bool,
) -> String {
    match (moves_with, coupled) {
        (Some(_), true) => format!(
            "with its coupling, the controller's sweep of '{group}' moves the URDF's '{joint}' too: the point method needs sweeps of one URDF joint; the refined and compensated methods take any configurations"
        ),
        (Some(r), false) => {
            let c = -r;
            let term = match c {
                c if (c - 1.0).abs() < 1e-6 => format!("+{group}"),
                c if (c + 1.0).abs() < 1e-6 => format!("-{group}"),
                c => format!("{:+}*{group}", crate::check::show(c).parse::<f64>().unwrap_or(c)),
            };
            format!(
                "it follows '{group}' exactly ({} per unit of '{group}'): if the controller measures '{joint}' from another link (J3 from the horizontal, as on FANUC and ABB arms), the file holds the controller's values: give rig identify the coupling, --couple '{joint}={joint}{term}'; if both joints really moved, only the refined and compensated methods can use the rows",
                show(r)
            )
        }
        (None, _) => "joints after the calibrated one must stay fixed (rows where several joints move are group 'pose', for the refined and compensated methods)".to_string(),
    }
}

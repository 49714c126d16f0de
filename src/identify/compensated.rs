//! The compensated method: maximum likelihood over the CPC parameters together with the
//! non-geometric error a kinematic model cannot hold (docs/MATH.md §10).
//!
//! The link side of movable joint `m` at a sample is modelled as
//! `q_m + c_m·τ_m(q) + b_m·s_m`: `c_m` the servo compliance (rad per N·m, or m per N), `τ_m`
//! the static gravity load on the joint computed from the *nominal* robot's inertials at the
//! commanded configuration ([`crate::model::loads`]), `b_m` the backlash (half-play) and
//! `s_m ∈ {−1, 0, +1}` the side of the play the link rests on: the load's sign where the load
//! exceeds the joint's friction, else the side trailing the last move (−approach; 0 before any
//! move, or when the data carry no approach). The friction starts as the nominal URDF's
//! `<dynamics friction>` and is revised per joint where a load threshold clearly explains the
//! data better (see [`estimate_friction`]).
//!
//! A compliant link (by default the link of each end's last movable joint: the mounts that
//! carry the measured plates) bends at its root by `θ = diag(c_x, c_y, c_z)·T(q)` about its own
//! axes, `T` the gravity torque of the link and everything below it about the link's origin, so
//! every point it carries moves by `R θ × (p − o)` (`R`, `o` the link's frame in the measurement
//! frame, carried by the identified model through a frame of the joint that does not depend on
//! how the model represents it: see [`joint_frame`]).
//!
//! Identifiability is decided from the data. A term whose column vanishes or is constant over
//! the calibration rows (no load, the same load everywhere, always the same side of the play)
//! cannot be told from an encoder offset; a term whose column the columns already in the fit
//! nearly explain (its [`independence`] below [`IDENTIFIABLE_INDEPENDENCE`]) cannot be told from
//! the other parameters. Terms are taken in order: joint compliances, backlashes, link
//! compliances. Both are left out of the fit and reported as not identifiable, with the
//! reason; they are never given a value.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn, Isometry3, Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::identify::likelihood::{
    JointTerms, Layout, Rows, accumulate, apply, check_rank, parameter_names, point_and_columns,
    scaled_conditioning,
};
use crate::identify::refine::{Descent, MAX_ITERATIONS, Problem, RefineReport, Termination};
use crate::identify::{Identification, IdentifyError, check_model};
use crate::measure::measurement::{Group, MeasurementSet, Sample};
use crate::model::cpc::{AxisKind, CpcModel};
use crate::model::loads::{STANDARD_GRAVITY, link_is_below, link_load, static_loads_at};
use crate::model::robot::Robot;

/// A load (N·m or N) at most this large counts as no load: a joint whose axis is parallel to
/// gravity carries rounding, not load.
pub const LOAD_FLOOR: f64 = 1e-9;
/// Smallest independence of a non-geometric term's column from the columns already in the fit
/// (see [`independence`]) for the term to count as identifiable from the plan. Below it the
/// others explain all but 5 % of the term's column: its standard error is more than 20 times
/// what it would be alone, and fitting it passes that uncertainty on to the geometry. On the
/// realistic head (noisy.toml, 50 trials) leaving such terms out (the camera mounts' bending
/// about their pitch axes, entangled with the tilt) brought the compensated method from
/// 0.067 to 0.042 mm on a bidirectional plan, and from 0.114 to 0.066 mm on the direct one.
pub const IDENTIFIABLE_INDEPENDENCE: f64 = 0.05;
/// Most rounds of friction estimation and refit.
pub const MAX_ROUNDS: usize = 4;

/// One identified non-geometric quantity, or why the data cannot determine it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Term {
    /// The value (SI) and its standard error from the fit's covariance.
    Identified { value: f64, standard_error: f64 },
    /// Left out of the fit: the reason.
    NotIdentifiable { reason: String },
}

impl Term {
    /// The identified value, if any.
    pub fn value(&self) -> Option<f64> {
        match self {
            Term::Identified { value, .. } => Some(*value),
            Term::NotIdentifiable { .. } => None,
        }
    }
}

/// What the Cramér–Rao bound predicts of one non-geometric quantity.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TermBound {
    /// The smallest standard error (SI) an unbiased identification from such data can have.
    StandardError(f64),
    /// The compensated method would leave it out: the reason.
    NotIdentifiable { reason: String },
}

/// A joint's identified servo compliance and backlash (`T` = [`Term`]), or what the bound
/// predicts of them (`T` = [`TermBound`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointCompensation<T = Term> {
    pub joint: String,
    /// Revolute (rad, N·m) or prismatic (m, N).
    pub rotary: bool,
    /// Compliance, rad/(N·m) or m/N.
    pub compliance: T,
    /// Half-play, rad or m.
    pub backlash: T,
    /// The estimated friction, N·m or N: a load above it holds the joint on the load's side.
    /// `None` when no calibration sample tells it (then every load counts as holding).
    pub friction: Option<f64>,
}

impl JointCompensation {
    /// The identified stiffness (1 / compliance), when the compliance is identified and positive.
    pub fn stiffness(&self) -> Option<f64> {
        self.compliance
            .value()
            .filter(|c| *c > 0.0)
            .map(|c| 1.0 / c)
    }
}

/// A link's identified compliance about its own x, y and z axes, rad/(N·m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinkCompensation<T = Term> {
    pub link: String,
    pub compliance: [T; 3],
}

/// The identified non-geometric model that goes with a CPC model (`T` = [`Term`]), or what
/// the bound predicts of it (`T` = [`TermBound`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Compensation<T = Term> {
    /// Gravity along −z of the robot's root frame, m/s², that the loads were computed with.
    pub gravity: f64,
    /// Per movable joint, in configuration order.
    pub joints: Vec<JointCompensation<T>>,
    pub links: Vec<LinkCompensation<T>>,
}

/// A non-geometric parameter of the extended model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Extra {
    /// Compliance of movable joint `m`.
    Compliance(usize),
    /// Backlash of movable joint `m`.
    Backlash(usize),
    /// Compliance of compensated link `l` about its axis `a`.
    Link(usize, usize),
}

/// A compliant link as the model carries it.
#[derive(Debug, Clone)]
struct BendingLink {
    /// Robot link index.
    link: usize,
    /// The model joint whose moved frame carries the link.
    joint: usize,
    /// The model end, carried by that joint's moved frame, that fixes the link's
    /// [`joint_frame`].
    reference: usize,
    /// The link's frame in that joint frame (from the nominal robot).
    joint_frame_from_link: Isometry3<f64>,
    /// Per model end: whether it hangs below the link.
    carries: Vec<bool>,
}

impl BendingLink {
    /// The link's frame in the measurement frame, given `model`'s moved frames at a sample.
    fn world_from_link(&self, model: &CpcModel, moved: &[Isometry3<f64>]) -> Isometry3<f64> {
        let point = moved[self.joint] * Point3::from(model.ends[self.reference].point_m);
        joint_frame(model, self.joint, moved, &point) * self.joint_frame_from_link
    }
}

/// A frame on the moving side of joint `m` that does not depend on how the model represents
/// the joint (which way its axis points, how its moved frame is turned about the axis): z the
/// direction of positive motion, x from the axis towards `point` (a point the joint carries),
/// at right angles to the axis; the origin the foot of `point` on the axis of a revolute joint,
/// the moved frame's origin for a prismatic one. `moved`: the model's moved frames.
fn joint_frame(
    model: &CpcModel,
    m: usize,
    moved: &[Isometry3<f64>],
    point: &Point3<f64>,
) -> Isometry3<f64> {
    let j = &model.joints[m];
    let z = moved[m].rotation * Vector3::z() * j.sign;
    let o = Point3::from(moved[m].translation.vector);
    let r = point - o;
    let along = r.dot(&z);
    // A point on the axis gives no direction: any square to the axis will do.
    let x = (r - z * along)
        .try_normalize(1e-9)
        .or_else(|| z.cross(&Vector3::x()).try_normalize(1e-6))
        .unwrap_or_else(|| z.cross(&Vector3::y()).normalize());
    let rotation = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
        x,
        z.cross(&x),
        z,
    ]));
    let origin = match j.kind {
        AxisKind::Revolute => o + z * along,
        AxisKind::Prismatic => o,
    };
    Isometry3::from_parts(
        nalgebra::Translation3::from(origin.coords),
        UnitQuaternion::from_rotation_matrix(&rotation),
    )
}

/// What the extended model knows of a data set, independent of the parameters: per sample the
/// nominal loads, the links' torques and the approach, and the compliant links.
struct Loads<'a> {
    robot: &'a Robot,
    gravity: f64,
    /// Per sample (of the data set), per movable joint.
    joint: Vec<Vec<f64>>,
    /// Per sample, per bending link: torque in the link frame.
    link: Vec<Vec<Vector3<f64>>>,
    approach: Vec<Option<Vec<i8>>>,
    links: Vec<BendingLink>,
}

impl<'a> Loads<'a> {
    /// The loads of every sample of `samples` on the nominal `robot`, for `model`'s ends, with
    /// `bending` (robot link indices) as the compliant links.
    fn new(
        robot: &'a Robot,
        model: &CpcModel,
        samples: &[Sample],
        bending: &[usize],
        gravity: f64,
    ) -> Result<Loads<'a>, IdentifyError> {
        for (k, j) in model.joints.iter().enumerate() {
            if k >= robot.dof() || robot.movable(k).name != j.name {
                return Err(IdentifyError::BadModel {
                    what: format!(
                        "model joint '{}' is not movable joint {k} of the robot: the compensated method needs the model's joints in the robot's order",
                        j.name
                    ),
                });
            }
        }
        let nominal = CpcModel::from_robot(robot, &Isometry3::identity(), &robot.leaf_links())
            .map_err(|e| IdentifyError::BadModel {
                what: e.to_string(),
            })?;
        let zero = vec![0.0; robot.dof()];
        let moved = nominal.world_from_moved(&zero);
        let poses = robot.root_from_links(&zero);
        let mut links = Vec::new();
        for &link in bending {
            let Some(joint) = robot.last_movable_of_link(link) else {
                continue;
            };
            let carries: Vec<bool> = model
                .ends
                .iter()
                .map(|e| {
                    robot
                        .link_index(&e.name)
                        .is_some_and(|i| link_is_below(robot, i, link))
                })
                .collect();
            // An end on the link's own joint, in the nominal model too, fixes the joint frame.
            let Some((reference, nominal_end)) = (0..model.ends.len()).find_map(|e| {
                let name = &model.ends[e].name;
                (carries[e] && model.ends[e].joint == Some(joint))
                    .then(|| nominal.ends.iter().find(|n| &n.name == name))
                    .flatten()
                    .map(|n| (e, n))
            }) else {
                continue;
            };
            let point = moved[joint] * Point3::from(nominal_end.point_m);
            links.push(BendingLink {
                link,
                joint,
                reference,
                joint_frame_from_link: joint_frame(&nominal, joint, &moved, &point).inverse()
                    * poses[link],
                carries,
            });
        }
        let mut joint = Vec::with_capacity(samples.len());
        let mut link = Vec::with_capacity(samples.len());
        for s in samples {
            if s.q.len() != robot.dof() {
                joint.push(vec![0.0; robot.dof()]);
                link.push(vec![Vector3::zeros(); links.len()]);
                continue;
            }
            let poses = robot.root_from_links(&s.q);
            joint.push(static_loads_at(robot, &poses, gravity));
            link.push(
                links
                    .iter()
                    .map(|b| link_load(robot, &poses, gravity, b.link))
                    .collect(),
            );
        }
        Ok(Loads {
            robot,
            gravity,
            joint,
            link,
            approach: samples.iter().map(|s| s.approach.clone()).collect(),
            links,
        })
    }

    /// The side of joint `m`'s play at sample `i` under friction `friction`.
    fn side(&self, i: usize, m: usize, friction: f64) -> f64 {
        let load = self.joint[i][m];
        if load.abs() > friction.max(LOAD_FLOOR) {
            load.signum()
        } else {
            self.trailing(i, m)
        }
    }

    /// The side of every joint's play at every sample under the frictions `friction` (one per
    /// movable joint; `None`: every load holds the joint).
    fn sides(&self, friction: &[Option<f64>]) -> Vec<Vec<f64>> {
        (0..self.joint.len())
            .map(|i| {
                (0..friction.len())
                    .map(|m| self.side(i, m, friction[m].unwrap_or(0.0)))
                    .collect()
            })
            .collect()
    }

    /// The side trailing joint `m`'s last move at sample `i` (0 when unknown or unmoved).
    fn trailing(&self, i: usize, m: usize) -> f64 {
        self.approach[i]
            .as_ref()
            .and_then(|a| a.get(m))
            .map_or(0.0, |&a| -f64::from(a))
    }
}

/// The parameters of the extended model: the CPC model and the values of the active terms.
#[derive(Debug, Clone)]
struct State {
    model: CpcModel,
    values: Vec<f64>,
}

/// The extended model over a data set's samples: the loads, the CPC layout, the active terms
/// and the side of every joint's play at every sample. It predicts; [`Extended`] fits.
struct Extension<'a> {
    loads: &'a Loads<'a>,
    layout: Layout,
    extras: Vec<Extra>,
    /// Per sample, per movable joint: the side of the play.
    sides: Vec<Vec<f64>>,
}

impl Extension<'_> {
    fn len(&self) -> usize {
        self.layout.len + self.extras.len()
    }

    /// The link-side configuration of sample `i` under `values`.
    fn effective(&self, values: &[f64], i: usize, q: &[f64]) -> Vec<f64> {
        let mut q = q.to_vec();
        for (e, v) in self.extras.iter().zip(values) {
            match *e {
                Extra::Compliance(m) => q[m] += v * self.loads.joint[i][m],
                Extra::Backlash(m) => q[m] += v * self.sides[i][m],
                Extra::Link(..) => {}
            }
        }
        q
    }

    /// End `end`'s modelled point at sample `i`, the frames those of the effective
    /// configuration; when `columns` is given, its Jacobian columns too.
    fn point(
        &self,
        state: &State,
        terms: Option<&JointTerms>,
        i: usize,
        end: usize,
        moved: &[Isometry3<f64>],
        columns: Option<&mut [Vector3<f64>]>,
    ) -> Point3<f64> {
        let model = &state.model;
        let mut columns = columns;
        let p = match (terms, columns.as_deref_mut()) {
            (Some(t), Some(c)) => point_and_columns(model, &self.layout, t, end, moved, c),
            _ => {
                let e = &model.ends[end];
                e.joint.map_or(Isometry3::identity(), |k| moved[k]) * Point3::from(e.point_m)
            }
        };
        let mut bent = p;
        for (x, (extra, v)) in self.extras.iter().zip(&state.values).enumerate() {
            let col = match *extra {
                // A joint term moves the point through the configuration (`frames`): only its
                // column is wanted here.
                Extra::Compliance(_) | Extra::Backlash(_) if columns.is_none() => continue,
                Extra::Compliance(m) => {
                    joint_column(model, end, m, moved, &p) * self.loads.joint[i][m]
                }
                Extra::Backlash(m) => joint_column(model, end, m, moved, &p) * self.sides[i][m],
                Extra::Link(l, a) => {
                    let b = &self.loads.links[l];
                    if !b.carries[end] {
                        Vector3::zeros()
                    } else {
                        let world_from_link = b.world_from_link(model, moved);
                        let theta = world_from_link.rotation
                            * (Vector3::ith(a, 1.0) * self.loads.link[i][l][a]);
                        let col =
                            theta.cross(&(p - Point3::from(world_from_link.translation.vector)));
                        bent += col * *v;
                        col
                    }
                }
            };
            if let Some(c) = columns.as_deref_mut() {
                c[self.layout.len + x] = col;
            }
        }
        bent
    }

    /// The frames of sample `i` at `state`.
    fn frames(&self, state: &State, i: usize, s: &Sample) -> Vec<Isometry3<f64>> {
        state
            .model
            .world_from_moved(&self.effective(&state.values, i, &s.q))
    }

    /// Names of the parameter columns.
    fn names(&self, model: &CpcModel) -> Vec<String> {
        let mut names = parameter_names(model, &self.layout);
        names.extend(self.extras.iter().map(|e| self.loads.name(*e)));
        names
    }
}

/// What the extended problem is built on, whatever its terms: the rows and loads of a data set
/// for a model's layout and ends, and the calibration samples' indices.
struct Fixed<'a> {
    rows: Rows<'a>,
    loads: Loads<'a>,
    calibration: Vec<usize>,
}

impl<'a> Fixed<'a> {
    /// The rows and loads of `data` for `model` (the default bending links).
    fn new(
        robot: &'a Robot,
        data: &'a MeasurementSet,
        model: &CpcModel,
    ) -> Result<Fixed<'a>, IdentifyError> {
        let bending = default_bending_links(robot, model);
        Ok(Fixed {
            rows: Rows::new(model, robot, data)?,
            loads: Loads::new(robot, model, &data.samples, &bending, STANDARD_GRAVITY)?,
            calibration: (0..data.samples.len())
                .filter(|&i| data.samples[i].group != Group::Test)
                .collect(),
        })
    }

    /// The extended problem over these rows for `model`'s layout, no term yet, every joint's
    /// side of its play under `friction`.
    fn problem(&self, model: &CpcModel, friction: &[Option<f64>]) -> Extended<'_> {
        Extended {
            rows: &self.rows,
            ext: Extension {
                loads: &self.loads,
                layout: Layout::of(model),
                extras: Vec::new(),
                sides: self.loads.sides(friction),
            },
        }
    }
}

/// The extended least-squares problem: the extended model over the calibration rows.
struct Extended<'a> {
    rows: &'a Rows<'a>,
    ext: Extension<'a>,
}

impl Extended<'_> {
    /// The weighted normal equations at `state`.
    fn normal_equations(&self, state: &State) -> (DMatrix<f64>, DVector<f64>, f64) {
        let terms = JointTerms::of(&state.model);
        accumulate(
            self.ext.len(),
            self.rows,
            |i, s| self.ext.frames(state, i, s),
            |i, end, moved, columns| {
                self.ext
                    .point(state, Some(&terms), i, end, moved, Some(columns))
            },
        )
    }

    /// How sample `i` at `state` bears on joint `m`'s backlash: `(wᵀe, wᵀw)`, `w` the whitened
    /// column of the link-side angle of joint `m` over the sample's points, `e` the whitened
    /// residual with the joint's current backlash taken out (to first order), so that the
    /// sample's cost with the joint on side `s` and a backlash `b` is `|e − b·s·w|²`.
    fn backlash_projection(&self, state: &State, i: usize, m: usize, current: f64) -> (f64, f64) {
        let s = &self.rows.data().samples[i];
        let q = self.ext.effective(&state.values, i, &s.q);
        let moved = state.model.world_from_moved(&q);
        let side = self.ext.sides[i][m];
        let (mut we, mut ww) = (0.0, 0.0);
        self.rows.for_sample(i, |end, point, l_inv| {
            let p = self.ext.point(state, None, i, end, &moved, None);
            let w = l_inv * joint_column(&state.model, end, m, &moved, &p);
            let e = l_inv * (point - p) + w * (current * side);
            we += w.dot(&e);
            ww += w.norm_squared();
        });
        (we, ww)
    }
}

impl Problem for Extended<'_> {
    type State = State;

    fn cost(&self, state: &State) -> f64 {
        let mut sum = 0.0;
        self.rows.for_each_at(
            |i, s| self.ext.frames(state, i, s),
            |i, end, point, l_inv, moved| {
                let p = self.ext.point(state, None, i, end, moved, None);
                sum += (l_inv * (point - p)).norm_squared();
            },
        );
        sum
    }

    fn apply(&self, state: &State, delta: &DVector<f64>) -> State {
        let n = self.ext.layout.len;
        State {
            model: apply(
                &state.model,
                &self.ext.layout,
                &delta.rows(0, n).into_owned(),
            ),
            values: state
                .values
                .iter()
                .zip(delta.iter().skip(n))
                .map(|(v, d)| v + d)
                .collect(),
        }
    }
}

/// `∂p/∂q_m` of end `end`'s point `p` at the frames `moved`: zero unless joint `m` carries it.
fn joint_column(
    model: &CpcModel,
    end: usize,
    m: usize,
    moved: &[Isometry3<f64>],
    p: &Point3<f64>,
) -> Vector3<f64> {
    let mut cur = model.ends[end].joint;
    while let Some(k) = cur {
        if k == m {
            let j = &model.joints[m];
            let axis = moved[m].rotation * Vector3::z() * j.sign;
            return match j.kind {
                AxisKind::Revolute => axis.cross(&(p - Point3::from(moved[m].translation.vector))),
                AxisKind::Prismatic => axis,
            };
        }
        cur = model.joints[k].parent;
    }
    Vector3::zeros()
}

impl Loads<'_> {
    /// A term's name in reports.
    fn name(&self, e: Extra) -> String {
        match e {
            Extra::Compliance(m) => format!("joint '{}' compliance", self.robot.movable(m).name),
            Extra::Backlash(m) => format!("joint '{}' backlash", self.robot.movable(m).name),
            Extra::Link(l, a) => format!(
                "link '{}' compliance about {}",
                self.robot.links()[self.links[l].link].name,
                ["x", "y", "z"][a]
            ),
        }
    }

    /// Why term `e` cannot be identified from the calibration samples (`calibration`) under
    /// `sides`, when that shows in its own values alone.
    fn constant_reason(
        &self,
        e: Extra,
        calibration: &[usize],
        sides: &[Vec<f64>],
    ) -> Option<String> {
        let values: Vec<f64> = calibration
            .iter()
            .map(|&i| match e {
                Extra::Compliance(m) => self.joint[i][m],
                Extra::Backlash(m) => sides[i][m],
                Extra::Link(l, a) => self.link[i][l][a],
            })
            .collect();
        let largest = values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        match e {
            Extra::Backlash(_) if largest == 0.0 => Some(
                "no calibration sample puts the joint on a known side of its play (no approach direction, no load above friction)"
                    .to_string(),
            ),
            Extra::Backlash(_) if hi == lo => Some(format!(
                "the joint rests on the same side of its play ({}) in every calibration sample: the backlash cannot be told from an encoder offset",
                if hi > 0.0 { "+" } else { "−" }
            )),
            _ if largest <= LOAD_FLOOR => {
                Some("no gravity load in any calibration sample".to_string())
            }
            _ if hi - lo <= 1e-6 * largest => Some(
                "the same load in every calibration sample: the compliance cannot be told from an encoder offset"
                    .to_string(),
            ),
            _ => None,
        }
    }
}

/// The compliant links the compensated method models by default: the link of each end's last
/// movable joint (the mount that carries it).
pub fn default_bending_links(robot: &Robot, model: &CpcModel) -> Vec<usize> {
    let mut out = Vec::new();
    for e in &model.ends {
        let Some(k) = e.joint else { continue };
        let link = robot.joint_links(robot.movable_joints()[k]).1;
        if !out.contains(&link) {
            out.push(link);
        }
    }
    out
}

/// Per movable joint of `robot`, the friction its URDF declares (`<dynamics friction>`, when
/// positive): the first guess of the load that holds the joint on its load's side. `None`:
/// every load holds it until the data say otherwise.
fn nominal_friction(robot: &Robot) -> Vec<Option<f64>> {
    (0..robot.dof())
        .map(|m| {
            robot
                .movable(m)
                .dynamics
                .map(|d| d.friction)
                .filter(|f| *f > 0.0 && f.is_finite())
        })
        .collect()
}

/// The friction of every joint with a backlash term at `state`, as the load threshold that,
/// with the backlash refitted for it, explains the calibration samples best: the samples whose
/// load side and trailing side differ are sorted by load; for each split (below it they trail,
/// from it on the load holds them) the backlash that fits the samples best, the rest of the
/// model fixed, is a one-dimensional least-squares solution, and the split with the smallest cost
/// gives the friction, halfway across it. Refitting the backlash per split (its profile, rather
/// than the current value) keeps a backlash the previous sides got wrong from deciding the
/// sides.
fn estimate_friction(
    problem: &Extended<'_>,
    state: &State,
    calibration: &[usize],
    current: &[Option<f64>],
) -> Vec<Option<f64>> {
    let loads = problem.ext.loads;
    // The gains in χ² units: unweighted rows are scaled by their residual variance.
    let scale = if problem.rows.weighted {
        1.0
    } else {
        let observations = 3 * problem.rows.count;
        let parameters = problem.ext.len();
        (Problem::cost(problem, state) / observations.saturating_sub(parameters).max(1) as f64)
            .max(f64::MIN_POSITIVE)
    };
    (0..loads.robot.dof())
        .map(|m| {
            let Some(x) = problem
                .ext
                .extras
                .iter()
                .position(|e| *e == Extra::Backlash(m))
            else {
                return current[m];
            };
            let backlash = state.values[x];
            // Samples whose side is the same whatever the friction, and the telling ones:
            // (|load|, trailing side, load side, wᵀe, wᵀw).
            let (mut fixed_we, mut fixed_ww) = (0.0, 0.0);
            let mut telling: Vec<(f64, f64, f64, f64, f64)> = Vec::new();
            for &i in calibration {
                let load = loads.joint[i][m];
                let trailing = loads.trailing(i, m);
                let (we, ww) = problem.backlash_projection(state, i, m, backlash);
                if load.abs() > LOAD_FLOOR && load.signum() != trailing {
                    telling.push((load.abs(), trailing, load.signum(), we, ww));
                } else {
                    let side = if load.abs() > LOAD_FLOOR {
                        load.signum()
                    } else {
                        trailing
                    };
                    fixed_we += side * we;
                    fixed_ww += side * side * ww;
                }
            }
            if telling.is_empty() {
                return current[m];
            }
            telling.sort_by(|a, b| a.0.total_cmp(&b.0));
            // The split the current friction makes.
            let now = current[m].unwrap_or(0.0);
            let now_split = telling
                .iter()
                .filter(|t| t.0 <= now.max(LOAD_FLOOR))
                .count();
            let mut now_gain = 0.0;
            // Split j: samples below j trail, from j on the load holds them. The cost is
            // Σ|e|² − (Σ s·wᵀe)² / Σ s²·wᵀw at the best (non-negative) backlash.
            let (mut a, mut d) = (fixed_we, fixed_ww);
            for t in &telling {
                a += t.2 * t.3;
                d += t.2 * t.2 * t.4;
            }
            let gain = |a: f64, d: f64| {
                if a > 0.0 && d > 0.0 {
                    a * a / d / scale
                } else {
                    0.0
                }
            };
            let mut best = (0, gain(a, d));
            if now_split == 0 {
                now_gain = best.1;
            }
            for (j, t) in telling.iter().enumerate() {
                a += t.1 * t.3 - t.2 * t.3;
                d += t.1 * t.1 * t.4 - t.2 * t.2 * t.4;
                let g = gain(a, d);
                if j + 1 == now_split {
                    now_gain = g;
                }
                if g > best.1 {
                    best = (j + 1, g);
                }
            }
            // A split found among many fits some of the noise: it replaces the current one only
            // when it lowers the χ² by more than a change point's penalty, 2·ln(candidates).
            if best.1 - now_gain <= 2.0 * ((telling.len() + 1) as f64).ln() {
                return current[m];
            }
            let j = best.0;
            Some(if j == 0 {
                0.0
            } else if j == telling.len() {
                telling[j - 1].0
            } else {
                0.5 * (telling[j - 1].0 + telling[j].0)
            })
        })
        .collect()
}

/// Every term the robot could have: compliance and backlash of every joint, three compliances
/// of every bending link.
fn all_terms(robot: &Robot, links: usize) -> Vec<Extra> {
    let mut all: Vec<Extra> = (0..robot.dof()).map(Extra::Compliance).collect();
    all.extend((0..robot.dof()).map(Extra::Backlash));
    for l in 0..links {
        all.extend((0..3).map(|a| Extra::Link(l, a)));
    }
    all
}

/// Chooses the identifiable terms at `state` (values of the previously active terms carried
/// over), recording why each other one is not.
fn select_terms(
    problem: &mut Extended<'_>,
    state: &State,
    calibration: &[usize],
    reasons: &mut Vec<(Extra, String)>,
) -> Result<Selection, IdentifyError> {
    let loads = problem.ext.loads;
    let previous: Vec<(Extra, f64)> = problem
        .ext
        .extras
        .iter()
        .copied()
        .zip(state.values.iter().copied())
        .collect();
    reasons.clear();
    let candidates: Vec<Extra> = all_terms(loads.robot, loads.links.len())
        .into_iter()
        .filter(
            |e| match loads.constant_reason(*e, calibration, &problem.ext.sides) {
                Some(reason) => {
                    reasons.push((*e, reason));
                    false
                }
                None => true,
            },
        )
        .collect();
    let value_of = |e: &Extra| {
        previous
            .iter()
            .find(|(p, _)| p == e)
            .map_or(0.0, |(_, v)| *v)
    };
    problem.ext.extras = candidates.clone();
    let full = State {
        model: state.model.clone(),
        values: candidates.iter().map(value_of).collect(),
    };
    let (h, g, _) = problem.normal_equations(&full);
    let n = problem.ext.layout.len;
    let names = problem.ext.names(&state.model);
    check_rank(&h.view((0, 0), (n, n)).into_owned(), &names[..n])?;
    let mut kept: Vec<usize> = (0..n).collect();
    let mut active = Vec::new();
    for (x, e) in candidates.iter().enumerate() {
        kept.push(n + x);
        let sub = DMatrix::from_fn(kept.len(), kept.len(), |a, b| h[(kept[a], kept[b])]);
        let independence = independence(&sub);
        if independence >= IDENTIFIABLE_INDEPENDENCE {
            active.push(*e);
            continue;
        }
        let columns: Vec<String> = kept.iter().map(|&c| names[c].clone()).collect();
        kept.pop();
        let others = entangled_with(&sub, &columns);
        reasons.push((
            *e,
            format!(
                "cannot be told apart from {others} in these calibration samples (independence {:.1e} < {:.0e})",
                independence,
                IDENTIFIABLE_INDEPENDENCE
            ),
        ));
    }
    problem.ext.extras = active.clone();
    // Dropped terms at zero leave the active ones' normal equations a block of these.
    let dropped_at_zero = candidates
        .iter()
        .zip(&full.values)
        .all(|(e, v)| active.contains(e) || *v == 0.0);
    let normal_equations = dropped_at_zero.then(|| {
        let index: Vec<usize> = (0..n)
            .chain(
                candidates
                    .iter()
                    .enumerate()
                    .filter(|(_, e)| active.contains(e))
                    .map(|(x, _)| n + x),
            )
            .collect();
        (
            DMatrix::from_fn(index.len(), index.len(), |a, b| h[(index[a], index[b])]),
            DVector::from_fn(index.len(), |a, _| g[index[a]]),
        )
    });
    Ok(Selection {
        state: State {
            model: state.model.clone(),
            values: active.iter().map(value_of).collect(),
        },
        normal_equations,
    })
}

/// The identifiable terms chosen at a state: the state with only them, and, when known
/// already, the normal equations there.
struct Selection {
    state: State,
    normal_equations: Option<(DMatrix<f64>, DVector<f64>)>,
}

/// The compensated method: Method-I, then the extended refinement (see the module docs).
pub fn compensated_method(
    robot: &Robot,
    data: &MeasurementSet,
) -> Result<(Identification, RefineReport), IdentifyError> {
    let mut id = crate::identify::refine::start(robot, data)?;
    let (model, report, compensation) = compensate(robot, data, &id.model)?;
    id.model = model;
    id.compensation = Some(compensation);
    Ok((id, report))
}

/// The extended refinement from `start`, with the default bending links.
pub fn compensate(
    robot: &Robot,
    data: &MeasurementSet,
    start: &CpcModel,
) -> Result<(CpcModel, RefineReport, Compensation), IdentifyError> {
    let fixed = Fixed::new(robot, data, start)?;
    let calibration = &fixed.calibration;
    let loads = &fixed.loads;
    let mut friction = nominal_friction(robot);
    let mut problem = fixed.problem(start, &friction);
    let mut state = State {
        model: start.clone(),
        values: Vec::new(),
    };
    let mut reasons = Vec::new();
    let mut iterations = 0;
    let mut termination = Termination::MaxIterations(MAX_ITERATIONS);
    let mut relative_singular_value = 1.0;
    let mut initial = None;
    // The normal matrix of the last iteration: at the final state but for its last, converged
    // step, it gives the standard errors.
    let mut last_h = None;
    for round in 0..MAX_ROUNDS {
        let selection = select_terms(&mut problem, &state, calibration, &mut reasons)?;
        let mut known = selection.normal_equations;
        let mut descent = Descent::new(&problem, selection.state);
        initial.get_or_insert(descent.cost);
        termination = Termination::MaxIterations(MAX_ITERATIONS);
        for it in 1..=MAX_ITERATIONS {
            iterations += 1;
            let (h, g) = match known.take() {
                Some(hg) => hg,
                None => {
                    let (h, g, _) = problem.normal_equations(&descent.state);
                    (h, g)
                }
            };
            if it == 1 && round == 0 {
                relative_singular_value = check_rank(&h, &problem.ext.names(&descent.state.model))?;
            }
            let end = descent.iterate(&h, &g);
            last_h = Some(h);
            if let Some(end) = end {
                termination = end;
                break;
            }
        }
        state = descent.state;
        let estimated = estimate_friction(&problem, &state, calibration, &friction);
        if estimated == friction {
            break;
        }
        friction = estimated;
        problem.ext.sides = loads.sides(&friction);
    }
    check_model(&state.model)?;
    let chi2 = Problem::cost(&problem, &state);
    let report = RefineReport::of(
        termination,
        iterations,
        (initial.unwrap_or(chi2), chi2),
        (3 * fixed.rows.count, problem.ext.len()),
        fixed.rows.weighted,
        relative_singular_value,
    )?;
    let compensation = describe(&problem, &state, last_h, &reasons, &friction);
    Ok((state.model, report, compensation))
}

/// The standard errors of the parameters at `state` (geometry first, then the terms), from
/// the inverse of the normal matrix `h` there, scaled by the residual variance when the rows
/// carry no covariances; `None` when the normal matrix is singular.
fn standard_errors(problem: &Extended<'_>, state: &State, h: DMatrix<f64>) -> Option<Vec<f64>> {
    let n = h.nrows();
    let observations = 3 * problem.rows.count;
    let scale = if problem.rows.weighted || observations <= n {
        1.0
    } else {
        Problem::cost(problem, state) / (observations - n) as f64
    };
    let covariance = Cholesky::<f64, Dyn>::new(h)?.inverse();
    Some(
        (0..n)
            .map(|i| (covariance[(i, i)] * scale).max(0.0).sqrt())
            .collect(),
    )
}

/// The identified terms with their standard errors, and the reasons of the others.
fn describe(
    problem: &Extended<'_>,
    state: &State,
    h: Option<DMatrix<f64>>,
    reasons: &[(Extra, String)],
    friction: &[Option<f64>],
) -> Compensation {
    let n = problem.ext.layout.len;
    let h = h.unwrap_or_else(|| problem.normal_equations(state).0);
    let errors = standard_errors(problem, state, h);
    let term = |e: Extra| -> Term {
        if let Some(x) = problem.ext.extras.iter().position(|a| *a == e) {
            return Term::Identified {
                value: state.values[x],
                standard_error: errors.as_ref().map_or(f64::NAN, |se| se[n + x]),
            };
        }
        Term::NotIdentifiable {
            reason: reason_of(reasons, e),
        }
    };
    per_term(problem.ext.loads, friction, term)
}

/// Why `e` was left out of the fit.
fn reason_of(reasons: &[(Extra, String)], e: Extra) -> String {
    reasons
        .iter()
        .find(|(r, _)| *r == e)
        .map_or_else(|| "not modelled".to_string(), |(_, r)| r.clone())
}

/// The non-geometric model of `loads`, each quantity given by `term`.
fn per_term<T>(
    loads: &Loads<'_>,
    friction: &[Option<f64>],
    term: impl Fn(Extra) -> T,
) -> Compensation<T> {
    Compensation {
        gravity: loads.gravity,
        joints: (0..loads.robot.dof())
            .map(|m| JointCompensation {
                joint: loads.robot.movable(m).name.clone(),
                rotary: loads.robot.movable(m).kind.is_rotary(),
                compliance: term(Extra::Compliance(m)),
                backlash: term(Extra::Backlash(m)),
                friction: friction[m],
            })
            .collect(),
        links: loads
            .links
            .iter()
            .enumerate()
            .map(|(l, b)| LinkCompensation {
                link: loads.robot.links()[b.link].name.clone(),
                compliance: [0, 1, 2].map(|a| term(Extra::Link(l, a))),
            })
            .collect(),
    }
}

/// The Cramér–Rao bound of the compensated method (docs/MATH.md §10).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExtendedBound {
    /// Predicted RMS held-out position error, metres (`None`: the geometric block cannot be
    /// inverted).
    pub rms_m: Option<f64>,
    /// Per non-geometric quantity, the smallest standard error, or why the method would leave it
    /// out.
    pub terms: Compensation<TermBound>,
}

/// The Cramér–Rao bound of the compensated method for a set of calibration rows and the true
/// model `truth`: the extended information with the terms the rows identify (chosen as the
/// method chooses them, every friction taken as zero), its inverse's non-geometric diagonal as
/// the terms' standard errors, and through its geometric block the predicted RMS held-out
/// position error over `test_configs`, metres. `None` when the rows carry no covariances,
/// cannot be used, or cannot determine the geometry.
pub fn bound(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    test_configs: &[Vec<f64>],
) -> Option<ExtendedBound> {
    if !data.has_covariance() {
        return None;
    }
    let fixed = Fixed::new(robot, data, truth).ok()?;
    let (calibration, loads) = (&fixed.calibration, &fixed.loads);
    let friction = nominal_friction(robot);
    let mut problem = fixed.problem(truth, &friction);
    let start = State {
        model: truth.clone(),
        values: Vec::new(),
    };
    let mut reasons = Vec::new();
    let selection = select_terms(&mut problem, &start, calibration, &mut reasons).ok()?;
    // Every term starts at zero: the selection knows the normal equations.
    let info = match selection.normal_equations {
        Some((h, _)) => h,
        None => problem.normal_equations(&selection.state).0,
    };
    let cov = Cholesky::new(info)?.inverse();
    let n = problem.ext.layout.len;
    let terms = per_term(loads, &friction, |e| {
        match problem.ext.extras.iter().position(|a| *a == e) {
            Some(x) => TermBound::StandardError(cov[(n + x, n + x)].max(0.0).sqrt()),
            None => TermBound::NotIdentifiable {
                reason: reason_of(&reasons, e),
            },
        }
    });
    Some(ExtendedBound {
        rms_m: crate::identify::bound::held_out_rms(truth, &problem.ext.layout, &cov, test_configs),
        terms,
    })
}

/// The predicted RMS held-out position error of the compensated method ([`bound`]), metres.
pub fn bound_rms(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    test_configs: &[Vec<f64>],
) -> Option<f64> {
    bound(truth, robot, data, test_configs)?.rms_m
}

/// The parameters the last column of the normal matrix `h` (named by `columns`) is entangled
/// with: those whose estimates its estimate would correlate with most (|correlation| ≥ 0.5,
/// at most three, the correlation given), or, where `h` is singular, those of the direction it
/// leaves undetermined.
fn entangled_with(h: &DMatrix<f64>, columns: &[String]) -> String {
    let last = h.nrows() - 1;
    let named: Vec<String> = match Cholesky::new(h.clone()) {
        Some(c) => {
            let cov = c.inverse();
            let mut correlated: Vec<(f64, &String)> = (0..last)
                .map(|j| {
                    let r = cov[(last, j)] / (cov[(last, last)] * cov[(j, j)]).sqrt();
                    (r, &columns[j])
                })
                .filter(|(r, _)| r.abs() >= 0.5)
                .collect();
            correlated.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()));
            let mut named: Vec<String> = Vec::new();
            for (r, name) in correlated {
                // A joint's two axis-direction (or location) parameters share one name.
                if named.len() < 3 && !named.iter().any(|n| n.starts_with(name.as_str())) {
                    named.push(format!("{name} (correlation {r:+.2})"));
                }
            }
            named
        }
        None => {
            let (_, v) = scaled_conditioning(h);
            crate::identify::pose::weak_parameters(&v, columns)
                .split(", ")
                .filter(|w| *w != columns[last])
                .map(String::from)
                .collect()
        }
    };
    if named.is_empty() {
        "the other parameters".to_string()
    } else {
        named.join(", ")
    }
}

/// How far the last column of the column-scaled normal matrix `h` stands from the span of the
/// others: `1/sqrt((H⁻¹)ₙₙ)` of the scaled matrix, 1 for a column orthogonal to them, 0 for one
/// they explain.
fn independence(h: &DMatrix<f64>) -> f64 {
    let n = h.nrows();
    let d: Vec<f64> = (0..n).map(|i| h[(i, i)]).collect();
    let scaled = DMatrix::from_fn(n, n, |i, j| h[(i, j)] / (d[i] * d[j]).sqrt());
    match Cholesky::new(scaled) {
        Some(c) => {
            let mut e = DVector::zeros(n);
            e[n - 1] = 1.0;
            let x = c.solve(&e);
            1.0 / x[n - 1].max(1e-300).sqrt()
        }
        None => 0.0,
    }
}

impl Compensation {
    /// Every end's point of `model` with this compensation at every sample of `data`
    /// (`robot`, the nominal robot, gives the loads): the link side of every joint from its
    /// load and its side of the play (the approach and the estimated friction), and every
    /// modelled link bent. Indexed like `data.samples`.
    pub fn end_points(
        &self,
        model: &CpcModel,
        robot: &Robot,
        data: &MeasurementSet,
    ) -> Result<Vec<Vec<Point3<f64>>>, IdentifyError> {
        let bending: Vec<usize> = self
            .links
            .iter()
            .filter_map(|l| robot.link_index(&l.link))
            .collect();
        let loads = Loads::new(robot, model, &data.samples, &bending, self.gravity)?;
        let mut extras = Vec::new();
        let mut values = Vec::new();
        for (m, j) in self.joints.iter().enumerate() {
            for (term, extra) in [
                (&j.compliance, Extra::Compliance(m)),
                (&j.backlash, Extra::Backlash(m)),
            ] {
                if let Some(v) = term.value() {
                    extras.push(extra);
                    values.push(v);
                }
            }
        }
        for (l, link) in self.links.iter().enumerate() {
            for (a, term) in link.compliance.iter().enumerate() {
                if let Some(v) = term.value() {
                    extras.push(Extra::Link(l, a));
                    values.push(v);
                }
            }
        }
        let friction: Vec<Option<f64>> = (0..robot.dof())
            .map(|m| self.joints.get(m).and_then(|j| j.friction))
            .collect();
        let ext = Extension {
            sides: loads.sides(&friction),
            loads: &loads,
            layout: Layout::of(model),
            extras,
        };
        let state = State {
            model: model.clone(),
            values,
        };
        Ok(data
            .samples
            .iter()
            .enumerate()
            .map(|(i, s)| {
                if s.q.len() != model.dof() {
                    return Vec::new();
                }
                let moved = ext.frames(&state, i, s);
                (0..model.ends.len())
                    .map(|e| ext.point(&state, None, i, e, &moved, None))
                    .collect()
            })
            .collect())
    }
}

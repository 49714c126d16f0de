//! The extended model and its least-squares problem (docs/MATH.md §10): the CPC model with the
//! active non-geometric terms ([`ExtendedParameters`]), what it predicts of each sample's end
//! points with its Jacobian columns ([`ExtendedModel`]), and the weighted problem over the
//! calibration rows that the Levenberg–Marquardt driver descends ([`ExtendedProblem`]).

use nalgebra::{DMatrix, DVector, Isometry3, Point3, Vector3};

use super::loads::{Loads, default_bending_links};
use super::terms::NonGeometricTerm;
use crate::identify::IdentifyError;
use crate::identify::likelihood::{
    JointTerms, Layout, Rows, accumulate, apply, parameter_names, point_and_columns,
};
use crate::identify::lm::Problem;
use crate::measure::measurement::{Group, MeasurementSet, Sample};
use crate::model::cpc::{AxisKind, CpcModel};
use crate::model::robot::Robot;

/// The parameters of the extended model: the CPC model and the values of the active terms.
#[derive(Debug, Clone)]
pub(super) struct ExtendedParameters {
    pub(super) model: CpcModel,
    pub(super) values: Vec<f64>,
}

/// The extended model over a data set's samples: the loads, the CPC layout, the active terms
/// and the side of every joint's play at every sample. It predicts; [`ExtendedProblem`] fits.
pub(super) struct ExtendedModel<'a> {
    pub(super) loads: &'a Loads<'a>,
    pub(super) layout: Layout,
    pub(super) terms: Vec<NonGeometricTerm>,
    /// Per sample, per movable joint: the side of the play.
    pub(super) sides: Vec<Vec<f64>>,
}

impl ExtendedModel<'_> {
    pub(super) fn len(&self) -> usize {
        self.layout.len + self.terms.len()
    }

    /// The link-side configuration of sample `i` under `values`.
    pub(super) fn effective(&self, values: &[f64], i: usize, q: &[f64]) -> Vec<f64> {
        let mut q = q.to_vec();
        for (e, v) in self.terms.iter().zip(values) {
            match *e {
                NonGeometricTerm::JointCompliance(m) => q[m] += v * self.loads.joint[i][m],
                NonGeometricTerm::Backlash(m) => q[m] += v * self.sides[i][m],
                NonGeometricTerm::LinkCompliance(..) => {}
            }
        }
        q
    }

    /// End `end`'s modelled point at sample `i`, the frames those of the effective
    /// configuration; when `columns` is given, its Jacobian columns too.
    pub(super) fn point(
        &self,
        state: &ExtendedParameters,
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
        for (x, (extra, v)) in self.terms.iter().zip(&state.values).enumerate() {
            let col = match *extra {
                // A joint term moves the point through the configuration (`frames`): only its
                // column is wanted here.
                NonGeometricTerm::JointCompliance(_) | NonGeometricTerm::Backlash(_)
                    if columns.is_none() =>
                {
                    continue;
                }
                NonGeometricTerm::JointCompliance(m) => {
                    joint_column(model, end, m, moved, &p) * self.loads.joint[i][m]
                }
                NonGeometricTerm::Backlash(m) => {
                    joint_column(model, end, m, moved, &p) * self.sides[i][m]
                }
                NonGeometricTerm::LinkCompliance(l, a) => {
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
    pub(super) fn frames(
        &self,
        state: &ExtendedParameters,
        i: usize,
        s: &Sample,
    ) -> Vec<Isometry3<f64>> {
        state
            .model
            .world_from_moved(&self.effective(&state.values, i, &s.q))
    }

    /// Names of the parameter columns.
    pub(super) fn names(&self, model: &CpcModel) -> Vec<String> {
        let mut names = parameter_names(model, &self.layout);
        names.extend(self.terms.iter().map(|e| self.loads.name(*e)));
        names
    }
}

/// What the extended problem is built on, whatever its terms: the rows and loads of a data set
/// for a model's layout and ends, and the calibration samples' indices.
pub(super) struct RowsAndLoads<'a> {
    pub(super) rows: Rows<'a>,
    pub(super) loads: Loads<'a>,
    pub(super) calibration: Vec<usize>,
}

impl<'a> RowsAndLoads<'a> {
    /// The rows and loads of `data` for `model` (the default bending links).
    pub(super) fn new(
        robot: &'a Robot,
        data: &'a MeasurementSet,
        model: &CpcModel,
    ) -> Result<RowsAndLoads<'a>, IdentifyError> {
        Self::with_loads_on(robot, data, model, model)
    }

    /// [`RowsAndLoads::new`] with the loads taken on `loads_on`, a model of `model`'s layout
    /// and ends (under a stated gravity the loads depend on its geometry).
    pub(super) fn with_loads_on(
        robot: &'a Robot,
        data: &'a MeasurementSet,
        model: &CpcModel,
        loads_on: &CpcModel,
    ) -> Result<RowsAndLoads<'a>, IdentifyError> {
        let bending = default_bending_links(robot, model);
        let gravity = data.gravity_in_world;
        Ok(RowsAndLoads {
            rows: Rows::new(model, robot, data)?,
            loads: Loads::new(robot, loads_on, &data.samples, &bending, gravity, None)?,
            calibration: (0..data.samples.len())
                .filter(|&i| data.samples[i].group != Group::Test)
                .collect(),
        })
    }

    /// The extended problem over these rows for `model`'s layout, no term yet, every joint's
    /// side of its play under `friction`.
    pub(super) fn problem(
        &self,
        model: &CpcModel,
        friction: &[Option<f64>],
    ) -> ExtendedProblem<'_> {
        ExtendedProblem {
            rows: &self.rows,
            extended: ExtendedModel {
                loads: &self.loads,
                layout: Layout::of(model),
                terms: Vec::new(),
                sides: self.loads.sides(friction),
            },
        }
    }
}

/// The extended least-squares problem: the extended model over the calibration rows.
pub(super) struct ExtendedProblem<'a> {
    pub(super) rows: &'a Rows<'a>,
    pub(super) extended: ExtendedModel<'a>,
}

impl ExtendedProblem<'_> {
    /// The weighted normal equations at `state`.
    pub(super) fn normal_equations(
        &self,
        state: &ExtendedParameters,
    ) -> (DMatrix<f64>, DVector<f64>, f64) {
        let terms = JointTerms::of(&state.model);
        accumulate(
            self.extended.len(),
            self.rows,
            |i, s| self.extended.frames(state, i, s),
            |i, end, moved, columns| {
                self.extended
                    .point(state, Some(&terms), i, end, moved, Some(columns))
            },
        )
    }

    /// How sample `i` at `state` bears on joint `m`'s backlash: `(wᵀe, wᵀw)`, `w` the whitened
    /// column of the link-side angle of joint `m` over the sample's points, `e` the whitened
    /// residual with the joint's current backlash taken out (to first order), so that the
    /// sample's cost with the joint on side `s` and a backlash `b` is `|e − b·s·w|²`.
    pub(super) fn backlash_projection(
        &self,
        state: &ExtendedParameters,
        i: usize,
        m: usize,
        current: f64,
    ) -> (f64, f64) {
        let s = &self.rows.data().samples[i];
        let q = self.extended.effective(&state.values, i, &s.q);
        let moved = state.model.world_from_moved(&q);
        let side = self.extended.sides[i][m];
        let (mut we, mut ww) = (0.0, 0.0);
        self.rows.for_sample(i, |end, point, l_inv| {
            let p = self.extended.point(state, None, i, end, &moved, None);
            let w = l_inv * joint_column(&state.model, end, m, &moved, &p);
            let e = l_inv * (point - p) + w * (current * side);
            we += w.dot(&e);
            ww += w.norm_squared();
        });
        (we, ww)
    }
}

impl Problem for ExtendedProblem<'_> {
    type State = ExtendedParameters;

    fn cost(&self, state: &ExtendedParameters) -> f64 {
        let mut sum = 0.0;
        self.rows.for_each_at(
            |i, s| self.extended.frames(state, i, s),
            |i, end, point, l_inv, moved| {
                let p = self.extended.point(state, None, i, end, moved, None);
                sum += (l_inv * (point - p)).norm_squared();
            },
        );
        sum
    }

    fn apply(&self, state: &ExtendedParameters, delta: &DVector<f64>) -> ExtendedParameters {
        let n = self.extended.layout.len;
        ExtendedParameters {
            model: apply(
                &state.model,
                &self.extended.layout,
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
pub(super) fn joint_column(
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

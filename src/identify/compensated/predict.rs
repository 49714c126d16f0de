//! What a [`Compensation`] predicts: every end's point at every sample of a data set, from the
//! identified model with its identified terms (docs/MATH.md §10).

use nalgebra::Point3;

use super::loads::Loads;
use super::model::{ExtendedModel, ExtendedParameters};
use super::terms::{Compensation, NonGeometricTerm};
use crate::identify::IdentifyError;
use crate::identify::likelihood::Layout;
use crate::measure::measurement::MeasurementSet;
use crate::model::cpc::CpcModel;
use crate::model::robot::{LinkIndex, Robot};

impl Compensation {
    /// [`Compensation::end_points`] of `model` (the full robot's), the joints `data` holds
    /// left out as the identification left them ([`crate::identify::held`]): the compensation
    /// is of the calibrated joints.
    pub fn predict(
        &self,
        model: &CpcModel,
        robot: &Robot,
        data: &MeasurementSet,
    ) -> Result<Vec<Vec<Point3<f64>>>, IdentifyError> {
        match crate::identify::held::Hold::of(robot, data) {
            Ok(Some(hold)) => self.end_points(&hold.model(model), &hold.robot, &hold.data(data)),
            _ => self.end_points(model, robot, data),
        }
    }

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
        if self.joints.len() > model.dof() {
            return Err(IdentifyError::BadModel {
                what: format!(
                    "a compensation of {} joints for a model of {} (the data hold joints the identification did not)",
                    self.joints.len(),
                    model.dof()
                ),
            });
        }
        let bending: Vec<LinkIndex> = self
            .links
            .iter()
            .filter_map(|l| robot.link_index(&l.link))
            .collect();
        let loads = Loads::new(
            robot,
            model,
            &data.samples,
            &bending,
            self.gravity_in_world_mps2,
            self.nominal_placement,
        )?;
        let mut terms = Vec::new();
        let mut values = Vec::new();
        for (m, j) in self.joints.iter().enumerate() {
            for (term, extra) in [
                (&j.compliance, NonGeometricTerm::JointCompliance(m)),
                (&j.backlash, NonGeometricTerm::Backlash(m)),
            ] {
                if let Some(v) = term.value() {
                    terms.push(extra);
                    values.push(v);
                }
            }
        }
        for (l, link) in self.links.iter().enumerate() {
            for (a, term) in link.compliance.iter().enumerate() {
                if let Some(v) = term.value() {
                    terms.push(NonGeometricTerm::LinkCompliance(l, a));
                    values.push(v);
                }
            }
        }
        let friction: Vec<Option<f64>> = (0..robot.dof())
            .map(|m| self.joints.get(m).and_then(|j| j.friction))
            .collect();
        let extended = ExtendedModel {
            sides: loads.sides(&friction),
            loads: &loads,
            layout: Layout::of(model),
            terms,
        };
        let state = ExtendedParameters {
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
                let moved = extended.frames(&state, i, s);
                (0..model.ends.len())
                    .map(|e| extended.point(&state, None, i, e, &moved, None))
                    .collect()
            })
            .collect())
    }
}

//! What choosing calibration rows for the compensated method needs (docs/MATH.md §8, §10):
//! [`crate::identify::bound::DesignInformation`] of the extended model, its non-geometric terms
//! those the method identifies from all the candidates together, or those of them a user names
//! ([`NamedTerm`]), so that a choice weighs how each term's column mixes with the geometry's.
//! The held-out error is the geometry's: the terms enter only through their covariance with it.

use nalgebra::DMatrix;

use super::bound::choose_terms;
use super::friction::nominal_friction;
use super::model::{ExtendedParameters, RowsAndLoads};
use super::terms::NonGeometricTerm;
use crate::identify::bound::{
    BoundError, DesignInformation, identifiable_covariance, test_information,
};
use crate::identify::determined::extended_basis;
use crate::identify::held;
use crate::identify::likelihood::{JointTerms, sample_blocks};
use crate::measure::measurement::MeasurementSet;
use crate::model::cpc::CpcModel;
use crate::model::robot::Robot;

/// A term of the extended model: a joint's stiffness or backlash (`JOINT.stiffness`,
/// `JOINT.backlash`, by movable joint), or a bending link's compliance about one of its axes
/// (by the method's bending links).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NamedTerm {
    Stiffness(usize),
    Backlash(usize),
    Link(usize, usize),
}

impl NamedTerm {
    fn term(self) -> NonGeometricTerm {
        match self {
            NamedTerm::Stiffness(m) => NonGeometricTerm::JointCompliance(m),
            NamedTerm::Backlash(m) => NonGeometricTerm::Backlash(m),
            NamedTerm::Link(l, a) => NonGeometricTerm::LinkCompliance(l, a),
        }
    }

    fn of(term: NonGeometricTerm) -> NamedTerm {
        match term {
            NonGeometricTerm::JointCompliance(m) => NamedTerm::Stiffness(m),
            NonGeometricTerm::Backlash(m) => NamedTerm::Backlash(m),
            NonGeometricTerm::LinkCompliance(l, a) => NamedTerm::Link(l, a),
        }
    }

    /// The term in words: `JOINT stiffness`, `JOINT backlash`, `bending link L about axis A`.
    pub fn name(self, robot: &Robot) -> String {
        match self {
            NamedTerm::Stiffness(m) => format!("{} stiffness", robot.movable(m).name),
            NamedTerm::Backlash(m) => format!("{} backlash", robot.movable(m).name),
            NamedTerm::Link(l, a) => format!("bending link {l} about axis {a}"),
        }
    }
}

/// The extended model's [`DesignInformation`] of the calibration rows of `data` (the
/// candidates) for `truth`, over `evaluation`, with the terms the compensated method identifies
/// from them, or exactly those of `named` when given; and the terms.
pub fn design_information(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    evaluation: &[Vec<f64>],
    named: Option<&[NamedTerm]>,
) -> Result<(DesignInformation, Vec<NamedTerm>), BoundError> {
    if !data.has_covariance() {
        return Err(BoundError::NoCovariance);
    }
    if let Some(names) = named
        && held::Hold::of(robot, data)?.is_some()
        && !names.is_empty()
    {
        // The held joints change the configuration indices the names refer to.
        return Err(BoundError::Terms(
            "terms cannot be named for a robot with held joints".into(),
        ));
    }
    held::without_held(truth, robot, data, evaluation, |t, r, d, e| {
        every_joint_information(t, r, d, e, named)
    })
}

/// [`design_information`] with every movable joint a parameter.
fn every_joint_information(
    truth: &CpcModel,
    robot: &Robot,
    data: &MeasurementSet,
    evaluation: &[Vec<f64>],
    named: Option<&[NamedTerm]>,
) -> Result<(DesignInformation, Vec<NamedTerm>), BoundError> {
    let prepared = RowsAndLoads::new(robot, data, truth)?;
    let friction = nominal_friction(robot);
    let chosen = choose_terms(&prepared, truth, &friction)?;
    let (mut problem, selection, subspace) =
        (chosen.problem, chosen.selection, chosen.undetermined);
    let layout = problem.extended.layout.clone();
    if let Some(named) = named {
        problem.extended.terms = named.iter().map(|n| n.term()).collect();
    }
    let state = ExtendedParameters {
        values: vec![0.0; problem.extended.terms.len()],
        ..selection.state
    };
    let terms = JointTerms::of(truth);
    let n = problem.extended.len();
    let blocks = sample_blocks(
        n,
        &prepared.rows,
        |i, s| problem.extended.frames(&state, i, s),
        |i, end, moved, columns| {
            problem
                .extended
                .point(&state, Some(&terms), i, end, moved, Some(columns))
        },
    );
    let extra = problem.extended.terms.len();
    let p = match &subspace {
        Some(s) => {
            // Refused as the bound refuses it: a test point along an undetermined direction.
            let info = problem.normal_equations(&state).0;
            let p = extended_basis(&s.basis, extra);
            identifiable_covariance(truth, &layout, &info, (s, &p), (data, evaluation))?;
            p
        }
        None => DMatrix::identity(n, n),
    };
    let mut tests = DMatrix::zeros(n, n);
    tests
        .view_mut((0, 0), (layout.len, layout.len))
        .copy_from(&test_information(truth, &layout, evaluation)?);
    let points = evaluation.len() * truth.ends.len();
    let information = DesignInformation::in_coordinates(blocks, &p, &tests, points);
    let terms = problem
        .extended
        .terms
        .iter()
        .map(|&t| NamedTerm::of(t))
        .collect();
    Ok((information, terms))
}

//! Unit tests of the compensated method's model.

use nalgebra::{DVector, Isometry3, Vector3};

use super::friction::nominal_friction;
use super::model::{ExtendedParameters, RowsAndLoads};
use super::select::all_terms;
use super::terms::NonGeometricTerm;
use crate::identify::likelihood::JointTerms;
use crate::identify::lm::Problem;
use crate::measure::measurement::Group;
use crate::model::cpc::CpcModel;

/// Central differences of the extended model's end points against its analytic Jacobian
/// columns (the geometric ones and every term's), at a perturbed head and its synthesized
/// calibration samples, every joint compliance and backlash non-zero. Tolerance: 1e-7 of
/// (1 + the column's size), with a step of 1e-6 in every local parameter (the central
/// difference's truncation and rounding are far below it); a wrong sign, scale, load, side or
/// lever arm in a column is off by the column's whole size.
///
/// The link compliances are zero in the state whose every column is checked: the analytic
/// geometric and joint columns leave out how the links' bending moves with them (first order in
/// the bending, as the Gauss–Newton step allows); a second state with bent links checks the
/// link columns, which are exact there too (the bending is linear in them).
#[test]
fn extended_jacobian_columns_match_central_differences() {
    let head = crate::model::urdf::load(std::path::Path::new("urdf/iis_head.urdf")).unwrap();
    let spec = crate::experiment::synth::SynthSpec {
        noise_m: 0.1e-3,
        ..Default::default()
    };
    let synthesized = crate::experiment::synth::synthesize(&head, &spec).unwrap();
    let data = &synthesized.data;
    let truth = crate::truth::perturb::perturb(&head, &Default::default(), 1);
    let model = CpcModel::from_robot(&truth, &Isometry3::identity(), &head.leaf_links()).unwrap();
    let prepared = RowsAndLoads::new(&head, data, &model).unwrap();
    let mut problem = prepared.problem(&model, &nominal_friction(&head));
    let terms = all_terms(&head, prepared.loads.links.len());
    assert!(
        terms
            .iter()
            .any(|t| matches!(t, NonGeometricTerm::LinkCompliance(..)))
    );
    problem.extended.terms = terms.clone();
    let value = |t: &NonGeometricTerm, bent: bool| match t {
        NonGeometricTerm::JointCompliance(m) => 2e-4 * (*m as f64 + 1.0),
        NonGeometricTerm::Backlash(m) => 1e-3 * (-1f64).powi(*m as i32),
        NonGeometricTerm::LinkCompliance(l, a) if bent => 1e-4 * (*l + *a + 1) as f64,
        NonGeometricTerm::LinkCompliance(..) => 0.0,
    };
    let len = problem.extended.len();
    let geometric = problem.extended.layout.len;
    let h = 1e-6;
    let mut checked = 0;
    for bent in [false, true] {
        let state = ExtendedParameters {
            model: model.clone(),
            values: terms.iter().map(|t| value(t, bent)).collect(),
        };
        let joint_terms = JointTerms::of(&state.model);
        for (i, s) in data.samples.iter().enumerate() {
            if s.group == Group::Test || !i.is_multiple_of(7) {
                continue;
            }
            let moved = problem.extended.frames(&state, i, s);
            for e in 0..model.ends.len() {
                let mut columns = vec![Vector3::zeros(); len];
                problem.extended.point(
                    &state,
                    Some(&joint_terms),
                    i,
                    e,
                    &moved,
                    Some(&mut columns),
                );
                let at = |delta: &DVector<f64>| {
                    let moved_state = problem.apply(&state, delta);
                    let frames = problem.extended.frames(&moved_state, i, s);
                    problem
                        .extended
                        .point(&moved_state, None, i, e, &frames, None)
                };
                // Bent links: only the link columns are exact (see the docs above).
                let checked_here = |c: usize| {
                    !bent
                        || (c >= geometric
                            && matches!(terms[c - geometric], NonGeometricTerm::LinkCompliance(..)))
                };
                for c in (0..len).filter(|&c| checked_here(c)) {
                    let mut d = DVector::zeros(len);
                    d[c] = h;
                    let plus = at(&d);
                    d[c] = -h;
                    let minus = at(&d);
                    let numeric = (plus - minus) / (2.0 * h);
                    let err = (numeric - columns[c]).norm();
                    assert!(
                        err < 1e-7 * (1.0 + numeric.norm()),
                        "bent {bent}, sample {i}, end {e}, column {c}: {err} ({numeric} vs {})",
                        columns[c]
                    );
                    checked += usize::from(numeric.norm() > 1e-3);
                }
            }
        }
    }
    // The columns checked are not all zero: loads, sides and bending reach the ends.
    assert!(checked > 100, "{checked} non-zero columns checked");
}

/// The causes' texts are the reports' (user-facing: the identify report, nongeometric.csv,
/// design.json), byte for byte, and JSON files hold them so.
#[test]
fn causes_read_as_the_reports_give_them() {
    use super::terms::Unidentifiable;
    for (cause, text) in [
        (
            Unidentifiable::NoKnownSide,
            "no calibration sample puts the joint on a known side of its play (no approach direction, no load above friction)",
        ),
        (
            Unidentifiable::SameSide { positive: true },
            "the joint rests on the same side of its play (+) in every calibration sample: the backlash cannot be told from an encoder offset",
        ),
        (
            Unidentifiable::SameSide { positive: false },
            "the joint rests on the same side of its play (−) in every calibration sample: the backlash cannot be told from an encoder offset",
        ),
        (
            Unidentifiable::NoLoad,
            "no gravity load in any calibration sample",
        ),
        (
            Unidentifiable::SameLoad,
            "the same load in every calibration sample: the compliance cannot be told from an encoder offset",
        ),
        (
            Unidentifiable::Entangled {
                entangled_with: vec![
                    "joint 'tilt' location (correlation -0.97)".to_string(),
                    "end 'plate' point (correlation +0.51)".to_string(),
                ],
                independence: 0.0123,
            },
            "cannot be told apart from joint 'tilt' location (correlation -0.97), end 'plate' point (correlation +0.51) in these calibration samples (independence 1.2e-2 < 5e-2)",
        ),
        (
            Unidentifiable::Entangled {
                entangled_with: Vec::new(),
                independence: 0.0,
            },
            "cannot be told apart from the other parameters in these calibration samples (independence 0.0e0 < 5e-2)",
        ),
        (Unidentifiable::NotModelled, "not modelled"),
    ] {
        assert_eq!(cause.to_string(), text);
        assert_eq!(
            serde_json::to_string(&cause).unwrap(),
            serde_json::to_string(text).unwrap()
        );
    }
}

/// The masses on a model give its robot's gravity loads: on the nominal arm's own model, placed
/// anywhere in the measurement frame with gravity along its root's −z, the nominal loads to
/// 1e-9 N·m (the anchored frames and the placement agree); on a perturbed arm's model (origins
/// 1 mm and 0.5°, axes 0.5°, encoders 1°), the true arm's loads, where the nominal robot's are
/// off by the lean and the links' turns. Tolerance: the largest error at most a fifth of the
/// nominal loads' largest error, and the first joint's (vertical, loaded only by the lean) at
/// most a tenth of its true load's largest value.
#[test]
fn masses_on_a_model_give_its_robots_loads() {
    let arm = crate::model::urdf::load(std::path::Path::new("urdf/arm6.urdf")).unwrap();
    let ends = arm.leaf_links();
    let w = Isometry3::from_parts(
        nalgebra::Translation3::new(0.3, -0.2, 1.4),
        nalgebra::UnitQuaternion::from_euler_angles(0.4, -0.3, 2.0),
    );
    let data = crate::experiment::synth::synthesize(&arm, &Default::default())
        .unwrap()
        .data;
    let down = w.rotation * Vector3::new(0.0, 0.0, -9.81);
    let nominal = CpcModel::from_robot(&arm, &w, &ends).unwrap();
    let masses = super::masses::Masses::new(&arm, &nominal, &data.samples, down, None).unwrap();
    for s in data.samples.iter().take(20) {
        let expected = crate::model::loads::static_loads(&arm, &s.q, 9.81);
        let got = masses.joint_loads(&arm, &nominal, &nominal.world_from_moved(&s.q));
        for (e, g) in expected.iter().zip(&got) {
            assert!((e - g).abs() < 1e-9, "{expected:?} {got:?}");
        }
    }
    let truth = crate::truth::perturb::perturb(&arm, &Default::default(), 3);
    let model = CpcModel::from_robot(&truth, &w, &ends).unwrap();
    let masses = super::masses::Masses::new(&arm, &model, &data.samples, down, None).unwrap();
    let (mut new, mut old, mut first, mut first_true) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for s in &data.samples {
        let truth_loads = crate::model::loads::static_loads(&truth, &s.q, 9.81);
        let nominal_loads = crate::model::loads::static_loads(&arm, &s.q, 9.81);
        let got = masses.joint_loads(&arm, &model, &model.world_from_moved(&s.q));
        for m in 0..arm.dof() {
            new = new.max((got[m] - truth_loads[m]).abs());
            old = old.max((nominal_loads[m] - truth_loads[m]).abs());
        }
        first = first.max((got[0] - truth_loads[0]).abs());
        first_true = first_true.max(truth_loads[0].abs());
    }
    assert!(new <= old / 5.0, "largest error {new} N·m, nominal's {old}");
    assert!(
        first <= first_true / 10.0,
        "first joint {first} of {first_true} N·m"
    );
}

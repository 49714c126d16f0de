//! Choosing a calibration plan's configurations among candidates (`rig design --select`,
//! docs/guide/design.md): the `n` candidates that minimise the predicted held-out RMS position
//! error over the working space (the bound of the identifiable model, docs/MATH.md §8,
//! integrated over evaluation configurations drawn apart from the run's tests), or the D- or
//! A-optimal criterion, by the exchange algorithm of [`exchange`]; ordered into a short path
//! ([`order`]); then judged against random choices of the same number, and against the number.
//!
//! The choice is made on the nominal robot, as a user must make it: its candidates measured by
//! the instrument without noise but with the covariances its noise gives. What a choice
//! predicts is the bound at the scenario's first true robot, as every other figure of
//! `rig design`: over the configurations it was chosen for, over as many drawn apart
//! ([`stream::DESIGN_CHECK`]), and over the scenario's test configurations.

pub mod candidates;
pub mod exchange;
pub mod order;

use std::time::Instant;

use nalgebra::DMatrix;
use serde::Serialize;

use crate::experiment::plan::{self, Command, ListPlan, ListedCommand, Plan, test_configurations};
use crate::experiment::scenario::Scenario;
use crate::identify::bound::{BoundError, bound_rms, design_information};
use crate::identify::compensated::{self, NamedTerm};
use crate::measure::measurement::{Group, MeasurementSet};
use crate::model::cpc::CpcModel;
use crate::model::robot::Robot;
use crate::truth::perturb::perturb;
use crate::truth::random::{self, stream};
use candidates::{Candidates, CandidatesError, Source};
use exchange::{ExchangeError, Objective};

/// Random choices a selection is compared with.
pub const RANDOM_DRAWS: usize = 20;

/// The most times a choice for the compensated method is made again for the terms the method
/// would identify on it.
pub const TERM_ROUNDS: usize = 3;

/// What a selection minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Criterion {
    /// The predicted mean squared held-out position error (I-optimal).
    Heldout,
    /// `−log det` of the information (D-optimal).
    D,
    /// The sum of the local parameters' variances (A-optimal; m and rad alike).
    A,
}

impl Criterion {
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Heldout => "heldout",
            Criterion::D => "d",
            Criterion::A => "a",
        }
    }
}

/// The model a selection is made for.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelFor {
    /// The CPC model (the point, refined methods).
    Geometric,
    /// The compensated method's extended model, with the terms it identifies from all the
    /// candidates, or only those named.
    Compensated { named: Option<Vec<NamedTerm>> },
}

/// What to select.
#[derive(Debug, Clone, PartialEq)]
pub struct SelectSpec {
    pub n: usize,
    pub criterion: Criterion,
    pub model: ModelFor,
    pub source: Source,
    /// Evaluation configurations (and as many to check on).
    pub evaluation: usize,
    /// A target RMS held-out error, m: the smallest number of selected configurations that
    /// reaches it.
    pub target_m: Option<f64>,
    /// Whether to judge the choice against random choices and against the number (the curve);
    /// without, `Selection::random` and `curve` are empty.
    pub compare: bool,
}

/// Why there is no selection.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SelectError {
    #[error(transparent)]
    Candidates(#[from] CandidatesError),
    #[error("the candidates: {0}")]
    Bound(#[from] BoundError),
    #[error("{0}")]
    Exchange(#[from] ExchangeError),
    #[error("{0}")]
    Scenario(String),
}

/// The bound a choice predicts, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Predicted {
    /// Over the configurations it was chosen for.
    pub evaluation_m: f64,
    /// Over as many configurations drawn apart.
    pub check_m: f64,
    /// Over the scenario's test configurations.
    pub tests_m: f64,
}

/// Random choices of the same number: the median, least and largest of their bounds over the
/// check configurations, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RandomChoices {
    pub draws: usize,
    pub median_m: f64,
    pub least_m: f64,
    pub largest_m: f64,
}

impl RandomChoices {
    /// No draws: what a selection that was not compared has.
    pub fn none() -> RandomChoices {
        RandomChoices {
            draws: 0,
            median_m: f64::INFINITY,
            least_m: f64::INFINITY,
            largest_m: f64::INFINITY,
        }
    }
}

/// One point of the bound against the number of configurations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CurvePoint {
    pub n: usize,
    /// The selection's bound over the check configurations, m.
    pub selected_m: f64,
    pub random: RandomChoices,
}

/// The smallest selection that reaches a target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Recommended {
    pub target_m: f64,
    /// Whether some number of candidates reaches it.
    pub reached: bool,
    pub n: usize,
    /// Its bound over the check configurations, m.
    pub check_m: f64,
}

/// A selection.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    pub criterion: Criterion,
    /// The compensated method's terms the choice weighed (empty for the geometric model).
    pub terms: Vec<String>,
    pub candidates: Candidates,
    /// The directions of the model the candidates determine.
    pub directions: usize,
    /// The candidates chosen (indices into the candidates), in the program's order.
    pub chosen: Vec<usize>,
    /// The time the program's path takes at the joints' velocity limits, s.
    pub path_s: f64,
    pub predicted: Predicted,
    pub random: RandomChoices,
    pub curve: Vec<CurvePoint>,
    pub recommendation: Option<Recommended>,
    /// Exchange sweeps and exchanges of the choice.
    pub sweeps: usize,
    pub exchanges: usize,
    /// The time the choice took (its information and exchange), s.
    pub choice_s: f64,
    /// The list plan of the choice, then the scenario's test configurations.
    pub plan: Plan,
}

/// What every choice of one scenario shares.
struct Context<'a> {
    s: &'a Scenario,
    nominal: CpcModel,
    compensated: bool,
    found: Candidates,
    /// The candidates measured on the nominal robot.
    data: MeasurementSet,
    /// Per block of the information: its candidate.
    of_block: Vec<usize>,
    blocks: Vec<DMatrix<f64>>,
    held_out: DMatrix<f64>,
    parameters: DMatrix<f64>,
    truth: Robot,
    truth_model: CpcModel,
    evaluation: Vec<Vec<f64>>,
    check: Vec<Vec<f64>>,
    tests: Vec<Vec<f64>>,
}

/// `count` configurations within `plan`'s test ranges from `seed`'s `stream`.
fn drawn(plan: &Plan, count: usize, seed: u64, stream: u64) -> Vec<Vec<f64>> {
    let mut rng = random::rng(seed, stream);
    (0..count)
        .map(|_| {
            (plan.test_ranges.iter().enumerate())
                .map(|(m, r)| plan.draw(&mut rng, m, r))
                .collect()
        })
        .collect()
}

/// The measurement of `robot` at `qs` as a design takes it
/// ([`crate::experiment::design::measure_expected`]), every sample in the pose group numbered
/// by its index.
fn measured(s: &Scenario, robot: &Robot, qs: &[Vec<f64>]) -> MeasurementSet {
    let cmds: Vec<Command> = (qs.iter().enumerate())
        .map(|(i, q)| Command::approached(Group::Pose, i as u64, q, &[]))
        .collect();
    crate::experiment::design::measure_expected(s, robot, &cmds).data
}

impl<'a> Context<'a> {
    /// The context of `spec` for `s`, its information formed for `spec`'s model, and the
    /// compensated method's terms it weighs.
    fn new(
        s: &'a Scenario,
        spec: &SelectSpec,
    ) -> Result<(Context<'a>, Vec<NamedTerm>), SelectError> {
        let found = candidates::candidates(s, &spec.source)?;
        if spec.n > found.configurations.len() {
            return Err(ExchangeError::TooMany {
                n: spec.n,
                candidates: found.configurations.len(),
            }
            .into());
        }
        let model = |robot: &Robot| {
            CpcModel::from_robot(robot, &s.world_from_root, &s.ends)
                .map_err(|e| SelectError::Scenario(e.to_string()))
        };
        let truth = perturb(&s.robot, &s.truth, s.seed);
        let mut context = Context {
            s,
            nominal: model(&s.robot)?,
            compensated: spec.model != ModelFor::Geometric,
            data: measured(s, &s.robot, &found.configurations),
            found,
            of_block: Vec::new(),
            blocks: Vec::new(),
            held_out: DMatrix::zeros(0, 0),
            parameters: DMatrix::zeros(0, 0),
            truth_model: model(&truth)?,
            truth,
            evaluation: drawn(&s.plan, spec.evaluation, s.seed, stream::DESIGN_EVALUATION),
            check: drawn(&s.plan, spec.evaluation, s.seed, stream::DESIGN_CHECK),
            tests: test_configurations(&plan::commands(&s.robot, &s.plan, s.seed)),
        };
        let terms = context.inform(&spec.model, None)?;
        Ok((context, terms))
    }

    /// Forms the candidates' information for `model` (with `terms` in place of the terms it
    /// names, when given); the compensated method's terms it weighs.
    fn inform(
        &mut self,
        model: &ModelFor,
        terms: Option<&[NamedTerm]>,
    ) -> Result<Vec<NamedTerm>, SelectError> {
        let (s, data) = (self.s, &self.data);
        let (info, terms) = match model {
            ModelFor::Geometric => (
                design_information(&self.nominal, &s.robot, data, &self.evaluation)?,
                Vec::new(),
            ),
            ModelFor::Compensated { named } => {
                let named = terms.or(named.as_deref());
                let at = &self.evaluation;
                compensated::design_information(&self.nominal, &s.robot, data, at, named)?
            }
        };
        (self.of_block, self.blocks) = (info.blocks.into_iter())
            .map(|(i, f)| (data.samples[i].id as usize, f))
            .unzip();
        (self.held_out, self.parameters) = (info.held_out, info.parameters);
        Ok(terms)
    }

    fn directions(&self) -> usize {
        self.held_out.nrows()
    }

    /// The fewest configurations that can determine the directions (at least 1).
    fn least(&self) -> usize {
        let rows = self.blocks.iter().map(DMatrix::nrows).max().unwrap_or(3);
        self.directions().div_ceil(rows.max(1)).max(1)
    }

    /// The `n` candidates `criterion` chooses (indices into the candidates), with the sweeps
    /// and exchanges it took.
    fn choose(&self, criterion: Criterion, n: usize) -> Result<exchange::Chosen, SelectError> {
        let objective = match criterion {
            Criterion::Heldout => Objective::Trace(&self.held_out),
            Criterion::A => Objective::Trace(&self.parameters),
            Criterion::D => Objective::LogDet,
        };
        let mut chosen = exchange::choose(&self.blocks, self.directions(), objective, n)?;
        chosen.chosen = chosen.chosen.iter().map(|&b| self.of_block[b]).collect();
        Ok(chosen)
    }

    /// The bound of the truth measured at candidates `chosen` over `at`, m.
    fn bound(&self, chosen: &[usize], at: &[Vec<f64>]) -> Result<f64, SelectError> {
        let qs: Vec<Vec<f64>> = chosen
            .iter()
            .map(|&i| self.found.configurations[i].clone())
            .collect();
        let data = measured(self.s, &self.truth, &qs);
        Ok(match self.compensated {
            true => compensated::bound_rms(&self.truth_model, &self.s.robot, &data, at)?,
            false => bound_rms(&self.truth_model, &self.s.robot, &data, at)?,
        })
    }

    /// The terms the compensated method identifies from the candidates `chosen`, measured on
    /// the nominal robot.
    fn terms_on(&self, chosen: &[usize]) -> Result<Vec<NamedTerm>, SelectError> {
        let qs: Vec<Vec<f64>> = chosen
            .iter()
            .map(|&i| self.found.configurations[i].clone())
            .collect();
        let data = measured(self.s, &self.s.robot, &qs);
        let robot = &self.s.robot;
        Ok(compensated::design_information(&self.nominal, robot, &data, &self.evaluation, None)?.1)
    }

    /// `RANDOM_DRAWS` random choices of `n` candidates, each judged over the check set.
    fn random(&self, n: usize) -> Result<RandomChoices, SelectError> {
        let mut rng = random::rng(self.s.seed ^ n as u64, stream::DESIGN_RANDOM);
        let mut bounds = Vec::with_capacity(RANDOM_DRAWS);
        for _ in 0..RANDOM_DRAWS {
            let mut order: Vec<usize> = (0..self.found.configurations.len()).collect();
            for k in 0..n {
                let j = k
                    + (random::uniform(&mut rng, 0.0, (order.len() - k) as f64) as usize)
                        .min(order.len() - k - 1);
                order.swap(k, j);
            }
            // A draw the truth cannot be identified from counts as no bound.
            if let Ok(b) = self.bound(&order[..n], &self.check) {
                bounds.push(b);
            }
        }
        bounds.sort_by(f64::total_cmp);
        let median = match bounds.len() {
            0 => f64::INFINITY,
            k if k % 2 == 1 => bounds[k / 2],
            k => 0.5 * (bounds[k / 2 - 1] + bounds[k / 2]),
        };
        Ok(RandomChoices {
            draws: bounds.len(),
            median_m: median,
            least_m: bounds.first().copied().unwrap_or(f64::INFINITY),
            largest_m: bounds.last().copied().unwrap_or(f64::INFINITY),
        })
    }
}

/// Selects `spec.n` configurations for scenario `s` (see the module docs).
pub fn select(s: &Scenario, spec: &SelectSpec) -> Result<Selection, SelectError> {
    let started = Instant::now();
    let (mut context, mut terms) = Context::new(s, spec)?;
    let mut chosen = context.choose(spec.criterion, spec.n)?;
    // The compensated method chooses its terms on the data it is given: where it would choose
    // others on the configurations chosen than on all the candidates, the choice is made again
    // for those.
    let automatic = spec.model == (ModelFor::Compensated { named: None });
    for _ in 0..TERM_ROUNDS {
        if !automatic || !s.plan.held.is_empty() {
            break;
        }
        let on_chosen = context.terms_on(&chosen.chosen)?;
        if on_chosen == terms {
            break;
        }
        terms = context.inform(&spec.model, Some(&on_chosen))?;
        chosen = context.choose(spec.criterion, spec.n)?;
    }
    let choice_s = started.elapsed().as_secs_f64();
    let qs: Vec<Vec<f64>> = (chosen.chosen.iter())
        .map(|&i| context.found.configurations[i].clone())
        .collect();
    let (path, path_s) = order::short_path(&s.robot, &s.plan.home, &qs);
    let ordered: Vec<usize> = path.iter().map(|&k| chosen.chosen[k]).collect();
    let predicted = Predicted {
        evaluation_m: context.bound(&ordered, &context.evaluation)?,
        check_m: context.bound(&ordered, &context.check)?,
        tests_m: context.bound(&ordered, &context.tests)?,
    };
    let (curve, random) = match spec.compare {
        true => (curve(&context, spec)?, context.random(spec.n)?),
        false => (Vec::new(), RandomChoices::none()),
    };
    let recommendation = match spec.target_m {
        Some(t) => Some(recommend(&context, spec.criterion, t)?),
        None => None,
    };
    let plan = list_plan(s, &context.found.configurations, &ordered, &context.tests);
    Ok(Selection {
        criterion: spec.criterion,
        terms: terms.iter().map(|t| t.name(&s.robot)).collect(),
        directions: context.directions(),
        chosen: ordered,
        path_s,
        predicted,
        random,
        curve,
        recommendation,
        sweeps: chosen.sweeps,
        exchanges: chosen.exchanges,
        choice_s,
        plan,
        candidates: context.found,
    })
}

/// The numbers of configurations the curve shows: the least that can determine the model, and
/// ½, 1, 2, 3 and 5 times the number selected, within the candidates.
fn curve_counts(least: usize, n: usize, candidates: usize) -> Vec<usize> {
    let mut counts: Vec<usize> = [least, n / 2, n, 2 * n, 3 * n, 5 * n]
        .into_iter()
        .filter(|&k| k >= least && k <= candidates)
        .collect();
    counts.sort_unstable();
    counts.dedup();
    counts
}

/// The selection's and random choices' bounds against the number of configurations.
fn curve(context: &Context<'_>, spec: &SelectSpec) -> Result<Vec<CurvePoint>, SelectError> {
    let least = context.least();
    let mut out = Vec::new();
    for k in curve_counts(least, spec.n, context.found.configurations.len()) {
        let chosen = match context.choose(spec.criterion, k) {
            Ok(c) => c.chosen,
            Err(_) => continue, // too few to determine the model
        };
        let Ok(selected_m) = context.bound(&chosen, &context.check) else {
            continue;
        };
        out.push(CurvePoint {
            n: k,
            selected_m,
            random: context.random(k)?,
        });
    }
    Ok(out)
}

/// The smallest number of selected configurations whose bound over the check configurations is
/// at most `target_m`: doubling from the least, then bisection.
fn recommend(
    context: &Context<'_>,
    criterion: Criterion,
    target_m: f64,
) -> Result<Recommended, SelectError> {
    let k_max = context.found.configurations.len();
    let least = context.least();
    let reaches = |k: usize| -> Option<f64> {
        let chosen = context.choose(criterion, k).ok()?.chosen;
        context.bound(&chosen, &context.check).ok()
    };
    let (mut lo, mut hi) = (least - 1, least);
    let mut at_hi = reaches(hi);
    while at_hi.is_none_or(|b| b > target_m) {
        if hi == k_max {
            return Ok(Recommended {
                target_m,
                reached: false,
                n: k_max,
                check_m: at_hi.unwrap_or(f64::INFINITY),
            });
        }
        lo = hi;
        hi = (2 * hi).min(k_max);
        at_hi = reaches(hi);
    }
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        match reaches(mid) {
            Some(b) if b <= target_m => (hi, at_hi) = (mid, Some(b)),
            _ => lo = mid,
        }
    }
    Ok(Recommended {
        target_m,
        reached: true,
        n: hi,
        check_m: at_hi.unwrap_or(f64::INFINITY),
    })
}

/// The scenario's plan as a list of the candidates `chosen` (in order, the pose group), then
/// its test configurations `tests`.
fn list_plan(s: &Scenario, candidates: &[Vec<f64>], chosen: &[usize], tests: &[Vec<f64>]) -> Plan {
    let calibration = chosen.iter().enumerate().map(|(i, &c)| ListedCommand {
        group: Group::Pose,
        id: i as u64,
        q: candidates[c].clone(),
    });
    let test = tests.iter().enumerate().map(|(i, q)| ListedCommand {
        group: Group::Test,
        id: i as u64,
        q: q.clone(),
    });
    Plan {
        poses: None,
        drawn: None,
        visible: Vec::new(),
        test_configurations: tests.len(),
        list: Some(ListPlan {
            file: "plan.csv".into(),
            configurations: calibration.chain(test).collect(),
        }),
        ..s.plan.clone()
    }
}

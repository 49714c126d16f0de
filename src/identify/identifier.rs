//! The identifier interface: anything that turns the nominal robot and a measurement set into
//! an identified model. The built-in methods ([`Method`]) implement it, and so may a user's
//! own identifier, in Rust ([`Identifier`]) or behind a command line
//! ([`crate::experiment::external`]); the scenario runner puts any of them through the same
//! physics, camera, trials and scores ([`MethodSpec`]).

use std::sync::Arc;

use crate::identify::refine::RefineReport;
use crate::identify::{Identification, IdentifyError, Method, run};
use crate::measure::measurement::MeasurementSet;
use crate::model::robot::Robot;

/// What an identifier gives: the identified model, and the report of its maximum-likelihood
/// refinement when it ends in one.
#[derive(Debug, Clone)]
pub struct Identified {
    pub identification: Identification,
    pub refine: Option<RefineReport>,
}

/// Why an identifier gave no model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifierError {
    /// A built-in identification refused the data.
    #[error(transparent)]
    Identify(#[from] IdentifyError),
    /// Any other identifier's reason.
    #[error("{0}")]
    Failed(String),
}

/// An identifier: the nominal robot (its structure, joint names and inertials) and a
/// measurement set (`data`: in a scenario, the calibration rows alone; the rig keeps the `test`
/// rows and scores the model on them) in, the identified model out. The model's joints are the
/// robot's movable joints in configuration order and its ends the measured end links, in the
/// measurement frame (see [`crate::model::cpc::CpcModel`]).
///
/// It is called from the runner's worker threads, one trial at a time per thread: it must be
/// `Send + Sync`, and for results that do not depend on the thread count it must give the same
/// model for the same input.
pub trait Identifier: Send + Sync + std::fmt::Debug {
    /// The name in scenario files and reports: letters, digits, `-` and `_`.
    fn name(&self) -> &str;
    /// Identifies the robot from `data`.
    fn identify(
        &self,
        nominal: &Robot,
        data: &MeasurementSet,
    ) -> Result<Identified, IdentifierError>;
    /// The files besides the robot and the data that the identification depends on (an
    /// external command's script, say): a sharded run checks that every shard saw them alike.
    fn input_files(&self) -> Vec<std::path::PathBuf> {
        Vec::new()
    }
    /// The command line it runs, if it runs another program (shown to the user before a run:
    /// a scenario's commands run with the user's rights).
    fn command_line(&self) -> Option<Vec<String>> {
        None
    }
    /// Whether the output of the command it runs is kept for the report (an external
    /// method's `keep_output`).
    fn keeps_output(&self) -> bool {
        false
    }
}

impl Identifier for Method {
    fn name(&self) -> &str {
        Method::name(*self)
    }

    fn identify(
        &self,
        nominal: &Robot,
        data: &MeasurementSet,
    ) -> Result<Identified, IdentifierError> {
        let (identification, refine) = run(*self, nominal, data)?;
        Ok(Identified {
            identification,
            refine,
        })
    }
}

/// A method of a scenario: a built-in one, or any other [`Identifier`].
#[derive(Debug, Clone)]
pub enum MethodSpec {
    Builtin(Method),
    Custom(Arc<dyn Identifier>),
}

impl MethodSpec {
    /// The method's name.
    pub fn name(&self) -> &str {
        match self {
            MethodSpec::Builtin(m) => m.name(),
            MethodSpec::Custom(c) => c.name(),
        }
    }

    /// The built-in method, if it is one.
    pub fn builtin(&self) -> Option<Method> {
        match self {
            MethodSpec::Builtin(m) => Some(*m),
            MethodSpec::Custom(_) => None,
        }
    }

    /// The files besides the robot and the data that its identification depends on
    /// ([`Identifier::input_files`]).
    pub fn input_files(&self) -> Vec<std::path::PathBuf> {
        match self {
            MethodSpec::Builtin(_) => Vec::new(),
            MethodSpec::Custom(c) => c.input_files(),
        }
    }

    /// The command line it runs, if it runs another program ([`Identifier::command_line`]).
    pub fn command_line(&self) -> Option<Vec<String>> {
        match self {
            MethodSpec::Builtin(_) => None,
            MethodSpec::Custom(c) => c.command_line(),
        }
    }

    /// Whether the output of the command it runs is kept for the report
    /// ([`Identifier::keeps_output`]).
    pub fn keeps_output(&self) -> bool {
        match self {
            MethodSpec::Builtin(_) => false,
            MethodSpec::Custom(c) => c.keeps_output(),
        }
    }

    /// Whether it is a built-in method that ends in a maximum-likelihood refinement (and so
    /// reports its χ²).
    pub fn refines(&self) -> bool {
        self.builtin().is_some_and(Method::refines)
    }

    /// Whether it is a built-in method that needs plate orientations.
    pub fn needs_orientation(&self) -> bool {
        self.builtin().is_some_and(Method::needs_orientation)
    }

    /// Identifies the robot from `data` with this method. Any identifier but the rig's own is
    /// given the calibration samples alone ([`MeasurementSet::calibration_only`]): the held-out
    /// `test` rows, which score it, are withheld. The built-in methods never use them (each
    /// skips `Group::Test`), and are given `data` as it is, so that their fits keep the samples'
    /// indices.
    pub fn identify(
        &self,
        nominal: &Robot,
        data: &MeasurementSet,
    ) -> Result<Identified, IdentifierError> {
        match self {
            MethodSpec::Builtin(m) => Identifier::identify(m, nominal, data),
            MethodSpec::Custom(c) => c.identify(nominal, &data.calibration_only()),
        }
    }
}

/// Methods are the same when their names are (a scenario's names are unique).
impl PartialEq for MethodSpec {
    fn eq(&self, other: &Self) -> bool {
        self.name() == other.name()
    }
}

/// A method is written as its name.
impl serde::Serialize for MethodSpec {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl From<Method> for MethodSpec {
    fn from(m: Method) -> Self {
        MethodSpec::Builtin(m)
    }
}

impl PartialEq<Method> for MethodSpec {
    fn eq(&self, other: &Method) -> bool {
        self.builtin() == Some(*other)
    }
}

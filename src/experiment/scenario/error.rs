//! Why a scenario file cannot be used: [`ScenarioError`], shared by the validators and by
//! [`crate::experiment::toml_text`], which reads the file's text.

use crate::check::escape;
use crate::input::{InputError, Location};

/// A scenario file that cannot be used. Each message is one line: text from the file is shown
/// escaped ([`crate::check::escape`]).
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read ([`crate::input`]).
    #[error(transparent)]
    Input(#[from] InputError),
    /// Not TOML, or not a scenario's keys and types: at the file's line and column, and the
    /// key there when the error points into one ([`crate::experiment::toml_text`]).
    #[error("{at}: {}{}", key.as_ref().map_or(String::new(), |k| format!("{}: ", escape(k))), escape(message))]
    Parse {
        at: Location,
        key: Option<String>,
        message: String,
    },
    #[error("{}: {}: {}", escape(file), escape(key), escape(message))]
    Key {
        file: String,
        key: String,
        message: String,
    },
}

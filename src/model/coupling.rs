//! Joint couplings: how a controller's joint values give the URDF's (docs/guide/couplings.md).
//!
//! Controllers do not always report the URDF's joint values: a FANUC or ABB arm's J3 is measured
//! from the horizontal, so the URDF's `joint_3` is the controller's J3 plus J2. A coupling states
//! one URDF joint value as a linear combination of the file's (the controller's) values, e.g.
//! `joint_3 = joint_3 + joint_2` or `joint_6 = joint_6 - 0.0123*joint_5`; a joint with no
//! coupling is the file's value itself. [`Couplings`] owns the parsing, the checks (names exist
//! and are movable, one coupling per joint, rotary with rotary and linear with linear, the whole
//! map invertible) and both directions of the map: `urdf_from_file` when a file is read,
//! `file_from_urdf` when plans and data are written.

use std::fmt;

use nalgebra::DMatrix;

use crate::model::robot::{Motion, Robot};

/// Largest magnitude of a coupling's coefficient.
pub const MAX_COEFFICIENT: f64 = 1e3;
/// Smallest magnitude of a coupling's coefficient (a gear's cross-coupling is 1e-2 or so).
pub const MIN_COEFFICIENT: f64 = 1e-6;
/// Longest coupling text, bytes.
const MAX_TEXT_BYTES: usize = 1000;
/// Largest condition number (1-norm) of the whole map: beyond it the file's values would be
/// recovered from the URDF's with a loss of more than nine digits.
const MAX_CONDITION: f64 = 1e9;

/// One URDF joint's value as a combination of the file's values.
#[derive(Debug, Clone, PartialEq)]
struct Coupling {
    /// The URDF joint (movable index) the coupling gives.
    joint: usize,
    /// (movable index of a file column, coefficient), each column once, in the order written.
    terms: Vec<(usize, f64)>,
}

/// The couplings of one robot's files: the map from the file's joint values to the URDF's and
/// back. [`Couplings::default`] is none (the file holds the URDF's values).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Couplings {
    couplings: Vec<Coupling>,
    /// The movable joints' names, for printing.
    names: Vec<String>,
    /// `q_urdf = urdf_from_file · q_file` (empty when there are no couplings).
    urdf_from_file: DMatrix<f64>,
    file_from_urdf: DMatrix<f64>,
}

/// Why a coupling was refused; its text names the coupling.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("coupling '{}': {message}", crate::check::escape(.text))]
pub struct CouplingError {
    /// The coupling as given (`NAME=EXPR`).
    pub text: String,
    pub message: String,
}

impl Couplings {
    /// Parses `texts` (each `NAME=EXPR`) for `robot` and checks the whole map.
    pub fn parse<S: AsRef<str>>(texts: &[S], robot: &Robot) -> Result<Couplings, CouplingError> {
        let names: Vec<String> = robot
            .movable_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let mut couplings: Vec<Coupling> = Vec::new();
        for text in texts {
            let text = text.as_ref();
            let err = |message: String| CouplingError {
                text: shortened(text),
                message,
            };
            let c = parse_one(text, robot).map_err(err)?;
            if couplings.iter().any(|o| o.joint == c.joint) {
                return Err(err(format!(
                    "joint '{}' is coupled twice: give one expression per joint",
                    names[c.joint]
                )));
            }
            couplings.push(c);
        }
        couplings.sort_by_key(|c| c.joint);
        Self::from_couplings(couplings, names, texts)
    }

    /// The map of `couplings`, checked invertible.
    fn from_couplings<S: AsRef<str>>(
        couplings: Vec<Coupling>,
        names: Vec<String>,
        texts: &[S],
    ) -> Result<Couplings, CouplingError> {
        if couplings.is_empty() {
            return Ok(Couplings {
                names,
                ..Couplings::default()
            });
        }
        let dof = names.len();
        let mut a = DMatrix::<f64>::identity(dof, dof);
        for c in &couplings {
            a.row_mut(c.joint).fill(0.0);
            for &(k, coef) in &c.terms {
                a[(c.joint, k)] = coef;
            }
        }
        let all = shortened(
            &texts
                .iter()
                .map(|t| t.as_ref())
                .collect::<Vec<_>>()
                .join(", "),
        );
        let singular = |why: &str| CouplingError {
            text: all.clone(),
            message: format!(
                "{why}: the file's joint values could not be recovered from the URDF's (nor the URDF's told apart from them)"
            ),
        };
        let inverse = a
            .clone()
            .try_inverse()
            .filter(|inv| inv.iter().all(|v| v.is_finite()))
            .ok_or_else(|| singular("the couplings are not invertible"))?;
        let norm1 = |m: &DMatrix<f64>| {
            m.column_iter()
                .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        if norm1(&a) * norm1(&inverse) > MAX_CONDITION {
            return Err(singular("the couplings are nearly singular"));
        }
        Ok(Couplings {
            couplings,
            names,
            urdf_from_file: a,
            file_from_urdf: inverse,
        })
    }

    /// Whether there are no couplings (the file holds the URDF's values).
    pub fn is_empty(&self) -> bool {
        self.couplings.is_empty()
    }

    /// Whether `other` maps a file's joint values to the URDF's as these do (whatever the order
    /// or spelling of their terms), to 1e-12.
    pub fn same_map(&self, other: &Couplings) -> bool {
        match (self.is_empty(), other.is_empty()) {
            (true, true) => true,
            (false, false) => {
                let (a, b) = (&self.urdf_from_file, &other.urdf_from_file);
                a.shape() == b.shape() && (a - b).amax() <= 1e-12
            }
            _ => false,
        }
    }

    /// Every coupling as `--couple` takes it, without spaces (`joint_3=joint_3+joint_2`).
    pub fn flag_texts(&self) -> Vec<String> {
        self.texts().iter().map(|t| t.replace(' ', "")).collect()
    }

    /// The URDF's joint values of the file's `file_q` (configuration order).
    pub fn urdf_from_file(&self, file_q: &[f64]) -> Vec<f64> {
        self.apply(&self.urdf_from_file, file_q)
    }

    /// The file's joint values of the URDF's `urdf_q` (configuration order).
    pub fn file_from_urdf(&self, urdf_q: &[f64]) -> Vec<f64> {
        self.apply(&self.file_from_urdf, urdf_q)
    }

    fn apply(&self, m: &DMatrix<f64>, q: &[f64]) -> Vec<f64> {
        if self.is_empty() || q.len() != m.ncols() {
            return q.to_vec();
        }
        (0..m.nrows())
            .map(|r| m.row(r).iter().zip(q).map(|(a, b)| a * b).sum())
            .collect()
    }

    /// The coupling of movable joint `m` written out (`joint_3 = joint_3 + joint_2`), if any.
    pub fn of_joint(&self, m: usize) -> Option<String> {
        self.couplings
            .iter()
            .find(|c| c.joint == m)
            .map(|c| self.text_of(c))
    }

    /// Every coupling written out, in configuration order, each parsing back to itself.
    pub fn texts(&self) -> Vec<String> {
        self.couplings.iter().map(|c| self.text_of(c)).collect()
    }

    fn text_of(&self, c: &Coupling) -> String {
        let mut out = format!("{} = ", self.names[c.joint]);
        for (i, &(k, coef)) in c.terms.iter().enumerate() {
            let name = &self.names[k];
            let (sign, magnitude) = if coef < 0.0 {
                ("-", -coef)
            } else {
                ("+", coef)
            };
            match (i, sign) {
                (0, "+") => {}
                (0, _) => out.push('-'),
                _ => out.push_str(&format!(" {sign} ")),
            }
            if magnitude == 1.0 {
                out.push_str(name);
            } else {
                out.push_str(&format!("{magnitude}*{name}"));
            }
        }
        out
    }
}

impl fmt::Display for Couplings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.is_empty() {
            true => write!(f, "none"),
            false => write!(f, "{}", self.texts().join("; ")),
        }
    }
}

/// One `NAME=EXPR`, its names checked against `robot`.
fn parse_one(text: &str, robot: &Robot) -> Result<Coupling, String> {
    if text.len() > MAX_TEXT_BYTES {
        return Err(format!("longer than {MAX_TEXT_BYTES} bytes"));
    }
    let Some((name, expr)) = text.split_once('=') else {
        return Err("expected NAME=EXPR, e.g. joint_3=joint_3+joint_2".to_string());
    };
    let names = robot.movable_names();
    let joint = movable(robot, name.trim())?;
    let terms = Expression {
        text: expr,
        at: 0,
        names: &names,
    }
    .terms()?;
    let motion = robot.movable_motion(joint);
    let mut seen: Vec<usize> = Vec::new();
    for &(k, _) in &terms {
        if seen.contains(&k) {
            return Err(format!(
                "joint '{}' appears twice in the expression",
                names[k]
            ));
        }
        seen.push(k);
        if robot.movable_motion(k) != motion {
            return Err(format!(
                "joint '{}' is {} and '{}' is {}: a coupling combines joints of one kind (its coefficients have no unit)",
                names[joint],
                motion_name(motion),
                names[k],
                motion_name(robot.movable_motion(k))
            ));
        }
    }
    if terms == [(joint, 1.0)] {
        return Err(format!(
            "'{}' is given as itself: that is no coupling; leave it out",
            names[joint]
        ));
    }
    Ok(Coupling { joint, terms })
}

/// `text` for a message: at most 80 characters.
fn shortened(text: &str) -> String {
    match text.char_indices().nth(80) {
        Some((at, _)) => format!("{}…", &text[..at]),
        None => text.to_string(),
    }
}

fn motion_name(m: Motion) -> &'static str {
    match m {
        Motion::Rotary => "revolute",
        Motion::Linear => "prismatic",
    }
}

/// The movable index of joint `name`, or why there is none.
fn movable(robot: &Robot, name: &str) -> Result<usize, String> {
    robot.movable_index_by_name(name).ok_or_else(|| {
        format!(
            "'{name}' is not a movable joint of '{}' ({})",
            robot.name(),
            robot.movable_names().join(", ")
        )
    })
}

/// A linear expression being read: terms `[+|-] [COEF*] NAME [*COEF]`, names matched longest
/// first (a joint's name may hold `-` or `+`).
struct Expression<'a> {
    text: &'a str,
    at: usize,
    names: &'a [&'a str],
}

impl Expression<'_> {
    fn rest(&self) -> &str {
        &self.text[self.at..]
    }

    fn skip_space(&mut self) {
        let rest = self.rest();
        self.at += rest.len() - rest.trim_start().len();
    }

    /// `c` next (after spaces), consumed.
    fn eat(&mut self, c: char) -> bool {
        self.skip_space();
        let found = self.rest().starts_with(c);
        if found {
            self.at += c.len_utf8();
        }
        found
    }

    fn terms(mut self) -> Result<Vec<(usize, f64)>, String> {
        let mut terms = Vec::new();
        let mut first = true;
        loop {
            self.skip_space();
            if self.rest().is_empty() {
                return match terms.is_empty() {
                    true => Err("the expression is empty".to_string()),
                    false => Ok(terms),
                };
            }
            let sign = if self.eat('+') {
                1.0
            } else if self.eat('-') {
                -1.0
            } else if first {
                1.0
            } else {
                return Err(format!(
                    "expected '+' or '-' before '{}'",
                    shortened(self.rest())
                ));
            };
            first = false;
            terms.push(self.term(sign)?);
        }
    }

    /// One term after its sign.
    fn term(&mut self, sign: f64) -> Result<(usize, f64), String> {
        self.skip_space();
        let mut coef = sign;
        if let Some(n) = self.name() {
            if self.eat('*') {
                coef *= self.number()?;
            }
            return Ok((n, checked(coef)?));
        }
        coef *= self.number()?;
        if !self.eat('*') {
            return Err(format!(
                "expected '*' and a joint after the number (a coupling has no constant term) at '{}'",
                shortened(self.rest())
            ));
        }
        self.skip_space();
        let n = self.name().ok_or_else(|| {
            format!(
                "expected a movable joint ({}) at '{}'",
                self.names.join(", "),
                shortened(self.rest())
            )
        })?;
        Ok((n, checked(coef)?))
    }

    /// The longest movable joint name at the cursor, consumed.
    fn name(&mut self) -> Option<usize> {
        let rest = self.rest();
        let (n, len) = self
            .names
            .iter()
            .enumerate()
            .filter(|(_, name)| rest.starts_with(**name))
            .map(|(n, name)| (n, name.len()))
            .max_by_key(|&(_, len)| len)?;
        self.at += len;
        Some(n)
    }

    /// A number at the cursor, consumed.
    fn number(&mut self) -> Result<f64, String> {
        self.skip_space();
        let rest = self.rest();
        let len = rest
            .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E')))
            .unwrap_or(rest.len());
        // An exponent's sign: `1e-3`.
        let len = match rest[..len].ends_with(['e', 'E']) && rest[len..].starts_with(['+', '-']) {
            true => {
                len + 1
                    + rest[len + 1..]
                        .find(|c: char| !c.is_ascii_digit())
                        .unwrap_or(rest.len() - len - 1)
            }
            false => len,
        };
        let text = &rest[..len];
        let v = crate::check::parse_f64(text).map_err(|e| match e {
            crate::check::NumberError::NotANumber(_) => format!(
                "expected a number or a movable joint ({}) at '{}'",
                self.names.join(", "),
                shortened(rest)
            ),
            other => format!("coefficient '{text}': {other}"),
        })?;
        self.at += len;
        Ok(v)
    }
}

/// `coef` when usable as a coefficient: its magnitude within [[`MIN_COEFFICIENT`],
/// [`MAX_COEFFICIENT`]].
fn checked(coef: f64) -> Result<f64, String> {
    if !(MIN_COEFFICIENT..=MAX_COEFFICIENT).contains(&coef.abs()) {
        return Err(format!(
            "coefficient {} is outside ±[{MIN_COEFFICIENT:e}, {MAX_COEFFICIENT}] (zero or too small to couple, or too large)",
            crate::check::given(coef)
        ));
    }
    Ok(coef)
}

#[cfg(test)]
mod tests;

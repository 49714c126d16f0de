//! What the rig refuses, in one place: the sane range of every kind of number it reads, the bound
//! on every count a user can set, and the helpers that check numbers and show them in messages.
//!
//! Every number read from a user (URDF, CSV, scenario TOML, flags) must be finite and within the
//! range stated here; every count is bounded, so that no input can exhaust memory or run for
//! ever. docs/guide/refusals.md ("What the rig refuses") lists these limits; keep the two in step.
//!
//! Numbers in error messages go through [`show`] (computed values, six significant digits) or
//! [`given`] (a value as the user gave it, every digit that matters), so that `1e300` prints as
//! `1e300`, not as 301 digits; text a user gave goes through [`escape`], so that a message stays
//! one line.
//!
//! The files a user names are bounded too (their size and the length of their lines, per kind
//! of file: the constants `MAX_*_BYTES` here), and read only through [`crate::input`].

/// Largest length or coordinate the rig reads anywhere (URDF origins, shape sizes, measured
/// points, plan ranges), metres: 10 km, far beyond any robot or instrument.
pub const MAX_LENGTH_M: f64 = 1e4;
/// Largest magnitude of a revolute joint's limit, rad (two turns each way).
pub const MAX_REVOLUTE_LIMIT_RAD: f64 = 4.0 * std::f64::consts::PI;
/// Largest magnitude of a prismatic joint's limit, m.
pub const MAX_PRISMATIC_LIMIT_M: f64 = 100.0;
/// Largest link mass, kg.
pub const MAX_MASS_KG: f64 = 1e6;
/// Largest principal moment of inertia, kg·m².
pub const MAX_INERTIA_KG_M2: f64 = 1e6;
/// Largest joint effort (N·m or N), velocity (rad/s or m/s), damping and friction in a URDF.
pub const MAX_JOINT_DYNAMICS: f64 = 1e9;

/// Largest standard deviation of simulated point noise, m.
pub const MAX_POINT_NOISE_M: f64 = 0.1;
/// Smallest non-zero standard deviation of simulated point noise, m (1 nm: its covariance stays
/// well inside what the measurement file accepts).
pub const MIN_POINT_NOISE_M: f64 = 1e-9;
/// Largest standard deviation of simulated image noise, pixels.
pub const MAX_IMAGE_NOISE_PX: f64 = 100.0;
/// Smallest non-zero standard deviation of simulated image noise, pixels.
pub const MIN_IMAGE_NOISE_PX: f64 = 1e-6;

/// Most links a robot may have.
pub const MAX_LINKS: usize = 256;
/// Most movable joints a robot may have.
pub const MAX_MOVABLE_JOINTS: usize = 64;

/// Most Monte-Carlo trials of one scenario (or one `rig design --confirm`).
pub const MAX_TRIALS: usize = 100_000;
/// Most poses of a scenario's accuracy test (`[accuracy]`).
pub const MAX_ACCURACY_POSES: usize = 100;
/// Most cycles of a scenario's accuracy test.
pub const MAX_ACCURACY_CYCLES: usize = 1_000;
/// Most moves of an accuracy test per model and trial (cycles × poses).
pub const MAX_ACCURACY_ARRIVALS: usize = 10_000;
/// Most calibration samples per joint of a plan.
pub const MAX_SAMPLES_PER_JOINT: usize = 1_000;
/// Most held-out test configurations of a plan.
pub const MAX_TEST_CONFIGURATIONS: usize = 10_000;
/// Most values of a scenario's sweep.
pub const MAX_SWEEP_VALUES: usize = 1_000;
/// Most worker threads.
pub const MAX_THREADS: usize = 256;
/// Most rows or columns of disks on a calibration plate.
pub const MAX_PLATE_GRID: usize = 20;
/// Most rows of a measurement file.
pub const MAX_CSV_ROWS: usize = 2_000_000;

/// Largest URDF the rig reads, bytes: 16 MiB (a robot of the most links the rig takes, 256, needs
/// a few hundred kB).
pub const MAX_URDF_BYTES: u64 = 16 << 20;
/// Longest line of a URDF, bytes: 1 MiB, so that a URDF written on one line (as some tools write
/// them) still reads.
pub const MAX_URDF_LINE_BYTES: u64 = 1 << 20;
/// Largest scenario file, bytes: 1 MiB.
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;
/// Longest line of a scenario file, bytes: 64 KiB (a sweep of the most values, 1000, on one line
/// takes about 26 kB).
pub const MAX_SCENARIO_LINE_BYTES: u64 = 64 << 10;
/// Largest measurement file, bytes: 8 GiB, room for [`MAX_CSV_ROWS`] rows of 4 KiB (a row of a
/// robot of the most movable joints, 64, with every optional column takes about 2 kB).
pub const MAX_CSV_BYTES: u64 = 8 << 30;
/// Longest line of a measurement file, bytes: 64 KiB.
pub const MAX_CSV_LINE_BYTES: u64 = 64 << 10;
/// Largest file the rig reads only to hash it for a shard's manifest (an external identifier's
/// script or program), bytes: 1 GiB.
pub const MAX_HASHED_BYTES: u64 = 1 << 30;
/// Largest mesh file (STL, OBJ, COLLADA) the rig reads, bytes: 32 MiB (a binary STL of
/// 600 000 triangles; robot collision meshes are a few hundred kB).
pub const MAX_MESH_BYTES: u64 = 32 << 20;
/// Most triangles of one mesh file.
pub const MAX_MESH_TRIANGLES: usize = 1_000_000;
/// Most vertices of one mesh file (an STL repeats each triangle's three).
pub const MAX_MESH_VERTICES: usize = 3 * MAX_MESH_TRIANGLES;
/// Most triangles of all the meshes of one robot.
pub const MAX_ROBOT_MESH_TRIANGLES: usize = 4_000_000;

/// Why a number could not be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NumberError {
    #[error("'{}' is not a number", escape(.0))]
    NotANumber(String),
    #[error("'{}' is not finite", escape(.0))]
    NotFinite(String),
    #[error("'{}' is too small to represent (it would read as 0)", escape(.0))]
    Underflow(String),
}

/// Reads a decimal number that must be finite: `nan`, `inf` and numbers too large for `f64`
/// (`1e400`) are refused, and so is a non-zero number too small for a normal `f64` (`1e-400`,
/// which would silently read as 0).
pub fn parse_f64(text: &str) -> Result<f64, NumberError> {
    let t = text.trim();
    let v: f64 = t
        .parse()
        .map_err(|_| NumberError::NotANumber(t.to_string()))?;
    if !v.is_finite() {
        return Err(NumberError::NotFinite(t.to_string()));
    }
    if v == 0.0 || v.is_subnormal() {
        let mantissa = t.split(['e', 'E']).next().unwrap_or("");
        if v.is_subnormal() || mantissa.chars().any(|c| ('1'..='9').contains(&c)) {
            return Err(NumberError::Underflow(t.to_string()));
        }
        return Ok(0.0);
    }
    Ok(v)
}

/// Whether `v` is finite and within `[lo, hi]`.
pub fn within(v: f64, lo: f64, hi: f64) -> bool {
    v.is_finite() && v >= lo && v <= hi
}

/// A number for a message: at most six significant digits, in exponent form when very large or
/// small, so that no message prints hundreds of digits.
pub fn show(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".to_string();
    }
    let a = v.abs();
    let s = if (1e-4..1e7).contains(&a) {
        // Six significant digits, trailing zeros trimmed.
        let decimals = (5 - a.log10().floor() as i32).max(0) as usize;
        trim_zeros(&format!("{v:.decimals$}"))
    } else {
        let e = format!("{v:.5e}");
        match e.split_once('e') {
            Some((m, exp)) => format!("{}e{exp}", trim_zeros(m)),
            None => e,
        }
    };
    if s == "-0" { "0".to_string() } else { s }
}

/// A number a user gave, for a message: the shortest form that reads back as the same `f64`
/// (every digit that matters: `360.0001`, not `360`), in exponent form where [`show`] uses it,
/// below 1e-4 and from 1e7 in magnitude (`1e300`, `1e-300`, `2e9`), so that it is at most 24
/// characters long and survives [`shorten_numbers`]. Computed values go through [`show`].
pub fn given(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() || v == 0.0 || (1e-4..1e7).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Text a user gave (a value, a name, a path), for a message: every control character (line
/// breaks, tabs, ESC, DEL, C1) and every character that breaks or reorders a line (U+2028,
/// U+2029, the bidirectional marks, embeddings, overrides and isolates) as an escape: `\n`,
/// `\r`, `\t`, `\u{1b}`. So a message stays one line and shows what was given; nothing else
/// changes (not even `\`), so escaping twice changes nothing more.
pub fn escape(text: &str) -> std::borrow::Cow<'_, str> {
    let special = |c: char| {
        c.is_control()
            || matches!(
                c,
                '\u{2028}' | '\u{2029}' | '\u{200e}' | '\u{200f}' | '\u{61c}'
            )
            || ('\u{202a}'..='\u{202e}').contains(&c)
            || ('\u{2066}'..='\u{2069}').contains(&c)
    };
    if !text.chars().any(special) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        match c {
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if special(c) => out.push_str(&format!("\\u{{{:x}}}", c as u32)),
            c => out.push(c),
        }
    }
    std::borrow::Cow::Owned(out)
}

/// `text` with every decimal number longer than 24 characters (as some parsers print `1e300`)
/// replaced by its [`show`] form, so that messages passed on from other crates stay short.
pub fn shorten_numbers(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        let start = i;
        let mut j = i;
        if b[j] == b'-' && j + 1 < b.len() && b[j + 1].is_ascii_digit() {
            j += 1;
        }
        if j < b.len()
            && b[j].is_ascii_digit()
            && (start == 0 || !b[start - 1].is_ascii_alphanumeric())
        {
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
            if j + 1 < b.len() && b[j] == b'.' && b[j + 1].is_ascii_digit() {
                j += 1;
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
            }
            if j + 1 < b.len() && (b[j] == b'e' || b[j] == b'E') {
                let mut k = j + 1;
                if k < b.len() && (b[k] == b'-' || b[k] == b'+') {
                    k += 1;
                }
                if k < b.len() && b[k].is_ascii_digit() {
                    while k < b.len() && b[k].is_ascii_digit() {
                        k += 1;
                    }
                    j = k;
                }
            }
            let run = &text[start..j];
            match run.parse::<f64>() {
                Ok(v) if run.len() > 24 => out.push_str(&show(v)),
                _ => out.push_str(run),
            }
            i = j;
        } else {
            let c = text[i..].chars().next().unwrap_or(' ');
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// Why a name cannot name a file or folder ([`plain_name`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NameError {
    #[error("is empty")]
    Empty,
    #[error("is {0} characters long (at most 100)")]
    TooLong(usize),
    #[error(
        "'{}' is not a plain word: use letters, digits, '_', '-' and '.', starting with a letter or digit",
        escape(.0)
    )]
    NotPlain(String),
}

/// Checks that `name` is a plain word that can name a file or folder: 1 to 100 characters from
/// `A-Z a-z 0-9 _ - .`, starting with a letter or digit (so not `.`, `..`, empty, absolute or
/// containing a separator).
pub fn plain_name(name: &str) -> Result<(), NameError> {
    let ok_char = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    if name.is_empty() {
        return Err(NameError::Empty);
    }
    if name.len() > 100 {
        return Err(NameError::TooLong(name.len()));
    }
    if !name
        .chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphanumeric())
        || !name.chars().all(ok_char)
    {
        return Err(NameError::NotPlain(name.to_string()));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_read_finite_and_representable() {
        assert_eq!(parse_f64(" 1.5 "), Ok(1.5));
        assert_eq!(parse_f64("-0"), Ok(0.0));
        assert_eq!(parse_f64("0.000e-500"), Ok(0.0));
        assert_eq!(parse_f64("1e-300"), Ok(1e-300));
        for bad in ["nan", "NaN", "inf", "-inf", "1e400", "-1e309"] {
            assert!(
                matches!(parse_f64(bad), Err(NumberError::NotFinite(_))),
                "{bad}"
            );
        }
        for tiny in ["1e-400", "-2.5e-330", "1e-310"] {
            assert!(
                matches!(parse_f64(tiny), Err(NumberError::Underflow(_))),
                "{tiny}"
            );
        }
        assert!(matches!(parse_f64("x"), Err(NumberError::NotANumber(_))));
        assert!(matches!(parse_f64(""), Err(NumberError::NotANumber(_))));
    }

    #[test]
    fn shown_numbers_are_short() {
        assert_eq!(show(0.1), "0.1");
        assert_eq!(show(-0.0), "0");
        assert_eq!(show(1.0 / 3.0), "0.333333");
        assert_eq!(show(123456.789), "123457");
        assert_eq!(show(1e300), "1e300");
        assert_eq!(show(-1.234567e-12), "-1.23457e-12");
        assert_eq!(show(f64::MAX).len(), "1.79769e308".len());
        assert_eq!(show(f64::NAN), "NaN");
        assert_eq!(show(2.0), "2");
    }

    #[test]
    fn given_numbers_keep_their_digits_and_stay_short() {
        assert_eq!(given(360.0001), "360.0001");
        assert_eq!(given(0.1 + 0.2), "0.30000000000000004");
        assert_eq!(given(1e300), "1e300");
        assert_eq!(given(1e-300), "1e-300");
        assert_eq!(given(-2.5e-7), "-2.5e-7");
        assert_eq!(given(1e12), "1e12");
        assert_eq!(given(1234567.25), "1234567.25");
        assert_eq!(given(0.001), "0.001");
        assert_eq!(given(12.0), "12");
        assert_eq!(given(0.0), "0");
        for v in [
            -1.2345678901234567e-300,
            -1.2345678901234567e-4,
            -9.876543210987654e6,
            f64::MAX,
            f64::MIN_POSITIVE,
        ] {
            let text = given(v);
            assert!(text.len() <= 24, "{text}");
            assert_eq!(text.parse::<f64>(), Ok(v), "reads back");
            assert_eq!(
                shorten_numbers(&format!("(got {text})")),
                format!("(got {text})")
            );
        }
    }

    #[test]
    fn control_characters_are_escaped_once() {
        assert_eq!(escape("plain 'é' \\ text"), "plain 'é' \\ text");
        assert_eq!(escape("a\nb\tc\u{1b}[31m\r"), "a\\nb\\tc\\u{1b}[31m\\r");
        assert_eq!(
            escape("x\u{7f}\u{85}\u{2028}\u{202e}"),
            "x\\u{7f}\\u{85}\\u{2028}\\u{202e}"
        );
        let once = escape("a\nb\u{1b}").into_owned();
        assert_eq!(escape(&once), once);
    }

    #[test]
    fn long_numbers_in_messages_are_shortened() {
        let long = format!("got {} and 0.1 and x1e5 at line 12", 1e300_f64);
        assert!(long.len() > 300);
        assert_eq!(
            shorten_numbers(&long),
            "got 1e300 and 0.1 and x1e5 at line 12"
        );
        let tiny = format!("value {:.330} here", 1e-320_f64);
        assert_eq!(shorten_numbers(&tiny), "value 9.99989e-321 here");
        assert_eq!(
            shorten_numbers("é 12345678901234567890123456789"),
            "é 1.23457e28"
        );
    }

    #[test]
    fn names_must_be_plain_words() {
        for ok in ["noisy", "fig16_m20", "a.b-c"] {
            assert!(plain_name(ok).is_ok(), "{ok}");
        }
        for bad in [
            "", ".", "..", "../../x", "/etc", "a/b", ".hidden", "a b", "é",
        ] {
            assert!(plain_name(bad).is_err(), "{bad:?}");
        }
    }
}

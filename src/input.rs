//! The one door through which the rig reads a file a user names: every URDF (`--urdf`,
//! `--truth`, a scenario's `robot`, an external identifier's `calibrated.urdf`), every scenario
//! file, every measurement file, every mesh a URDF names and every file hashed for a shard's
//! manifest is opened here.
//!
//! A file is checked like any other user input, before and while it is read:
//!
//! * it must be a regular file (a symbolic link to one is fine). Its type is looked up before it
//!   is opened, so that a FIFO, a device (`/dev/zero`), a socket or a directory is refused
//!   without opening it; it is then opened non-blocking and looked up again through the open
//!   handle, so that a file swapped for a FIFO in between cannot block the rig either;
//! * its size is bounded per [`Kind`] ([`Kind::max_bytes`]; the bounds are in [`crate::check`]),
//!   both as the file system states it and as it is read (a file may grow);
//! * the length of its lines is bounded per kind ([`Kind::max_line_bytes`]), counted as the
//!   bytes are read ([`Bounded`]), so that a 3 GB file without a line break is refused after
//!   reading one line's bound, naming the file and the line, instead of being read whole;
//! * text must be UTF-8 ([`read_to_string`]), refused naming the line.
//!
//! Errors ([`InputError`]) name the file (and the line), one line each, with any control
//! character of the path escaped ([`crate::check::escape`]). [`Location`] and [`line_column`]
//! place an error at a line and column of a text read here.

use std::fs::File;
use std::io::{self, Read};
use std::path::{Path, PathBuf};

use crate::check::{self, escape};

/// The kinds of file the rig reads from a user's path, each with its bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A robot description (URDF).
    Urdf,
    /// A scenario file (TOML).
    Scenario,
    /// A measurement file (CSV).
    Measurements,
    /// A file read only to hash it for a shard's manifest (an external identifier's script or
    /// program): any bytes, no line bound.
    Hashed,
    /// A mesh a URDF names (STL, OBJ, COLLADA): any bytes, no line bound.
    Mesh,
    /// A model `rig identify` wrote (`model.json`): as large as a URDF, no line bound (it is
    /// pretty-printed JSON).
    Model,
}

impl Kind {
    /// The largest file of this kind the rig reads, bytes.
    pub fn max_bytes(self) -> u64 {
        match self {
            Kind::Urdf => check::MAX_URDF_BYTES,
            Kind::Scenario => check::MAX_SCENARIO_BYTES,
            Kind::Measurements => check::MAX_CSV_BYTES,
            Kind::Hashed => check::MAX_HASHED_BYTES,
            Kind::Mesh => check::MAX_MESH_BYTES,
            Kind::Model => check::MAX_URDF_BYTES,
        }
    }

    /// The longest line of a file of this kind, bytes (without its line break); `None`: lines
    /// are not bounded (the file is not text).
    pub fn max_line_bytes(self) -> Option<u64> {
        match self {
            Kind::Urdf => Some(check::MAX_URDF_LINE_BYTES),
            Kind::Scenario => Some(check::MAX_SCENARIO_LINE_BYTES),
            Kind::Measurements => Some(check::MAX_CSV_LINE_BYTES),
            Kind::Hashed | Kind::Mesh | Kind::Model => None,
        }
    }
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Kind::Urdf => "a URDF",
            Kind::Scenario => "a scenario file",
            Kind::Measurements => "a measurement file",
            Kind::Hashed => "a file the rig hashes",
            Kind::Mesh => "a mesh file",
            Kind::Model => "a model file",
        })
    }
}

/// A number of bytes for a message: `16777216 bytes (16 MiB)`.
fn bytes(n: u64) -> String {
    let unit = [(1u64 << 30, "GiB"), (1 << 20, "MiB"), (1 << 10, "KiB")]
        .into_iter()
        .find(|(size, _)| n >= *size && n.is_multiple_of(*size));
    match unit {
        Some((size, name)) => format!("{n} bytes ({} {name})", n / size),
        None => format!("{n} bytes"),
    }
}

/// Why a file a user named could not be read. Each message is one line naming the file.
#[derive(Debug)]
pub enum InputError {
    Io {
        path: PathBuf,
        error: io::Error,
    },
    /// Not a regular file: a FIFO, a device, a socket or a directory (`what`).
    NotRegular {
        path: PathBuf,
        what: &'static str,
    },
    /// Larger than its kind's bound (`size`: as the file system states it, when it did).
    TooLarge {
        path: PathBuf,
        size: Option<u64>,
        kind: Kind,
    },
    /// Line `line` (from 1) is longer than its kind's bound.
    LongLine {
        path: PathBuf,
        line: u64,
        kind: Kind,
    },
    /// Line `line` (from 1) is not UTF-8 text.
    NotUtf8 {
        path: PathBuf,
        line: u64,
    },
}

impl InputError {
    /// The error of reading `path` that failed with `error`: an [`Overrun`] of a [`Bounded`]
    /// reader as what it is, any other error as [`InputError::Io`].
    pub fn from_io(path: &Path, error: io::Error) -> InputError {
        match overrun(&error) {
            Some(o) => InputError::from_overrun(path, o),
            None => InputError::Io {
                path: path.to_path_buf(),
                error,
            },
        }
    }

    /// The error of reading `path` whose [`Bounded`] reader overran a bound.
    pub fn from_overrun(path: &Path, overrun: Overrun) -> InputError {
        let path = path.to_path_buf();
        match overrun {
            Overrun::Line { line, kind } => InputError::LongLine { path, line, kind },
            Overrun::Size { kind } => InputError::TooLarge {
                path,
                size: None,
                kind,
            },
        }
    }

    /// The file at fault.
    pub fn path(&self) -> &Path {
        match self {
            InputError::Io { path, .. }
            | InputError::NotRegular { path, .. }
            | InputError::TooLarge { path, .. }
            | InputError::LongLine { path, .. }
            | InputError::NotUtf8 { path, .. } => path,
        }
    }

    /// The line at fault, when the error has one.
    pub fn line(&self) -> Option<u64> {
        match self {
            InputError::LongLine { line, .. } | InputError::NotUtf8 { line, .. } => Some(*line),
            _ => None,
        }
    }

    /// What is wrong, without the file and line.
    pub fn reason(&self) -> String {
        match self {
            InputError::Io { error, .. } => format!("cannot read: {error}"),
            InputError::NotRegular { what, .. } => {
                format!("cannot read: it is {what}, not a regular file")
            }
            InputError::TooLarge { size, kind, .. } => format!(
                "cannot read: {}, more than the {} {kind} may have",
                size.map_or("more bytes".to_string(), bytes),
                bytes(kind.max_bytes())
            ),
            InputError::LongLine { kind, .. } => format!(
                "longer than {}, the longest line {kind} may have",
                bytes(kind.max_line_bytes().unwrap_or(0))
            ),
            InputError::NotUtf8 { .. } => "not UTF-8 text".to_string(),
        }
    }
}

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let path = self.path().display().to_string();
        let path = escape(&path);
        match self.line() {
            Some(line) => write!(f, "{path} line {line}: {}", self.reason()),
            None => write!(f, "{path}: {}", self.reason()),
        }
    }
}

impl std::error::Error for InputError {}

/// An error for a function that returns `std::io::Result` and names the file itself: the I/O
/// error as it was, or the reason (with the line, if any) as `InvalidData`.
impl From<InputError> for io::Error {
    fn from(e: InputError) -> io::Error {
        let reason = match e.line() {
            Some(line) => format!("line {line}: {}", e.reason()),
            None => e.reason(),
        };
        match e {
            InputError::Io { error, .. } => error,
            _ => io::Error::new(
                io::ErrorKind::InvalidData,
                reason
                    .strip_prefix("cannot read: ")
                    .unwrap_or(&reason)
                    .to_string(),
            ),
        }
    }
}

/// A bound a [`Bounded`] reader would have crossed; carried inside the `io::Error` it returns
/// (see [`overrun`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Overrun {
    #[error(
        "line {line} is longer than {}, the longest line {kind} may have",
        bytes(kind.max_line_bytes().unwrap_or(0))
    )]
    Line { line: u64, kind: Kind },
    #[error("more than {}, the most {kind} may have", bytes(kind.max_bytes()))]
    Size { kind: Kind },
}

/// The [`Overrun`] an I/O error carries, if it came from a [`Bounded`] reader (also through a
/// reader that passes errors on, as the `csv` crate's does).
pub fn overrun(error: &io::Error) -> Option<Overrun> {
    error.get_ref()?.downcast_ref::<Overrun>().copied()
}

/// What a file of `file_type` is, when it is not a regular file (`a FIFO (named pipe)`).
pub fn not_regular(file_type: std::fs::FileType) -> Option<&'static str> {
    if file_type.is_file() {
        return None;
    }
    if file_type.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if file_type.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if file_type.is_char_device() {
            return Some("a character device");
        }
        if file_type.is_block_device() {
            return Some("a block device");
        }
        if file_type.is_socket() {
            return Some("a socket");
        }
    }
    Some("a special file")
}

/// Opens the file at `path` for reading as a file of `kind`: a regular file (or a link to
/// one), opened without blocking, no larger than [`Kind::max_bytes`]. Read it through
/// [`Bounded`] to bound its lines and its growth.
pub fn open(path: &Path, kind: Kind) -> Result<File, InputError> {
    let io_error = |error: io::Error| InputError::Io {
        path: path.to_path_buf(),
        error,
    };
    let check = |meta: &std::fs::Metadata| match not_regular(meta.file_type()) {
        Some(what) => Err(InputError::NotRegular {
            path: path.to_path_buf(),
            what,
        }),
        None if meta.len() > kind.max_bytes() => Err(InputError::TooLarge {
            path: path.to_path_buf(),
            size: Some(meta.len()),
            kind,
        }),
        None => Ok(()),
    };
    // Before opening: opening a FIFO would block, and opening a device may act on it.
    check(&std::fs::metadata(path).map_err(io_error)?)?;
    let file = open_non_blocking(path).map_err(io_error)?;
    // The same file, through the handle: the path may have been replaced meanwhile.
    check(&file.metadata().map_err(io_error)?)?;
    Ok(file)
}

#[cfg(unix)]
fn open_non_blocking(path: &Path) -> io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt as _;
    std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK)
        .open(path)
}

#[cfg(not(unix))]
fn open_non_blocking(path: &Path) -> io::Result<File> {
    File::open(path)
}

/// The bytes of the file of `kind` at `path` ([`open`], read through [`Bounded`]).
pub fn read(path: &Path, kind: Kind) -> Result<Vec<u8>, InputError> {
    let mut reader = Bounded::new(open(path, kind)?, kind);
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| InputError::from_io(path, e))?;
    Ok(bytes)
}

/// The text of the file of `kind` at `path` ([`read`]), which must be UTF-8.
pub fn read_to_string(path: &Path, kind: Kind) -> Result<String, InputError> {
    let bytes = read(path, kind)?;
    String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..valid]
            .iter()
            .filter(|&&b| b == b'\n')
            .count() as u64
            + 1;
        InputError::NotUtf8 {
            path: path.to_path_buf(),
            line,
        }
    })
}

/// A reader that refuses to read past its [`Kind`]'s bounds: more than [`Kind::max_bytes`] in
/// all, or a line longer than [`Kind::max_line_bytes`]. It reads at most one byte past a bound
/// before it fails, with an `io::Error` of kind `InvalidData` carrying the [`Overrun`] (see
/// [`overrun`]). Lines are counted from 1, as `\n` ends them.
#[derive(Debug)]
pub struct Bounded<R> {
    inner: R,
    kind: Kind,
    /// Bytes read so far.
    total: u64,
    /// The line being read, from 1.
    line: u64,
    /// Bytes of that line read so far.
    in_line: u64,
}

impl<R: Read> Bounded<R> {
    pub fn new(inner: R, kind: Kind) -> Bounded<R> {
        Bounded {
            inner,
            kind,
            total: 0,
            line: 1,
            in_line: 0,
        }
    }

    fn overrun(&self, o: Overrun) -> io::Error {
        io::Error::new(io::ErrorKind::InvalidData, o)
    }

    /// Counts `bytes`, just read, against the bounds.
    fn count(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.total += bytes.len() as u64;
        if let Some(limit) = self.kind.max_line_bytes() {
            let line_error = |line| Overrun::Line {
                line,
                kind: self.kind,
            };
            let mut rest = bytes;
            while let Some(i) = rest.iter().position(|&b| b == b'\n') {
                if self.in_line + i as u64 > limit {
                    return Err(self.overrun(line_error(self.line)));
                }
                self.line += 1;
                self.in_line = 0;
                rest = &rest[i + 1..];
            }
            self.in_line += rest.len() as u64;
            if self.in_line > limit {
                return Err(self.overrun(line_error(self.line)));
            }
        }
        if self.total > self.kind.max_bytes() {
            return Err(self.overrun(Overrun::Size { kind: self.kind }));
        }
        Ok(())
    }
}

impl<R: Read> Read for Bounded<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        // Never more than one byte past either bound, so that an endless line is refused
        // after its bound, not after the buffer the caller offers.
        let mut room = self.kind.max_bytes().saturating_sub(self.total) + 1;
        if let Some(limit) = self.kind.max_line_bytes() {
            room = room.min(limit.saturating_sub(self.in_line) + 1);
        }
        let take = buf.len().min(usize::try_from(room).unwrap_or(usize::MAX));
        let n = self.inner.read(&mut buf[..take])?;
        self.count(&buf[..n])?;
        Ok(n)
    }
}

/// The records of a CSV file read whole ([`csv_records`]).
pub type CsvRecords = csv::Reader<CsvLines<io::Cursor<Vec<u8>>>>;

/// A CSV file a user names (a targets or a configuration file), read here as text of `kind`:
/// a reader of its records (`#` comment lines, fields trimmed) through [`CsvLines`], and the
/// handle that corrects its line numbers.
pub fn csv_records(path: &Path, kind: Kind) -> Result<(CsvRecords, SkippedLines), InputError> {
    let text = read_to_string(path, kind)?;
    let lines = CsvLines::new(io::Cursor::new(text.into_bytes()));
    let skipped = lines.skipped();
    let reader = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(lines);
    Ok((reader, skipped))
}

/// What the CSV readers read a file through, so that their line numbers are the file's: a CR
/// before an LF is dropped (the `csv` crate counts a CRLF record's line one short, csv#395),
/// and the lines csv skips (empty, or a `#` comment) are noted, because csv numbers the record
/// after them by the first of them ([`SkippedLines::line`] corrects it). The comment lines before
/// the first other line are kept ([`LeadingComments`]). Nothing else changes.
#[derive(Debug)]
pub struct CsvLines<R> {
    inner: R,
    /// The last byte read was a CR, not yet given out (its LF may follow).
    pending_cr: bool,
    /// The line being read, from 1, and whether any of its bytes was read yet.
    line: u64,
    line_started: bool,
    skipped: SkippedLines,
    leading: LeadingComments,
    /// The comment line being read while every line before it was a comment: its bytes.
    comment: Option<Vec<u8>>,
    /// A line that is not a comment was read: later comments are not leading.
    past_leading: bool,
    /// Bytes read from `inner`, transformed; those from `given` on not yet given out.
    out: Vec<u8>,
    given: usize,
    done: bool,
}

/// The lines of a file the `csv` crate skips (empty, or starting with `#`), ascending; shared
/// with the [`CsvLines`] that notes them.
#[derive(Debug, Clone, Default)]
pub struct SkippedLines(std::rc::Rc<std::cell::RefCell<Vec<u64>>>);

impl SkippedLines {
    /// The line a record csv numbers `reported` starts at: past the skipped lines from there.
    pub fn line(&self, reported: u64) -> u64 {
        let skipped = self.0.borrow();
        let mut line = reported;
        while skipped.binary_search(&line).is_ok() {
            line += 1;
        }
        line
    }
}

/// The comment lines at the start of a file, before its first other line (the header): each
/// line's number and text (from its `#`, lossy UTF-8, the line end dropped), at most
/// [`LeadingComments::MAX`] of them; shared with the [`CsvLines`] that reads them.
#[derive(Debug, Clone, Default)]
pub struct LeadingComments(std::rc::Rc<std::cell::RefCell<Vec<(u64, String)>>>);

/// The bytes of a leading comment line kept; the rest of a longer line is dropped.
const MAX_KEPT_COMMENT: usize = 4096;

impl LeadingComments {
    /// The most leading comment lines kept; later ones are skipped unread.
    pub const MAX: usize = 1000;

    /// The lines kept so far (all of them once the header is read).
    pub fn lines(&self) -> Vec<(u64, String)> {
        self.0.borrow().clone()
    }
}

impl<R: Read> CsvLines<R> {
    pub fn new(inner: R) -> CsvLines<R> {
        CsvLines {
            inner,
            pending_cr: false,
            line: 1,
            line_started: false,
            skipped: SkippedLines::default(),
            leading: LeadingComments::default(),
            comment: None,
            past_leading: false,
            out: Vec::new(),
            given: 0,
            done: false,
        }
    }

    /// The handle on the lines skipped, to correct the reader's line numbers with.
    pub fn skipped(&self) -> SkippedLines {
        self.skipped.clone()
    }

    /// The handle on the file's leading comment lines.
    pub fn leading_comments(&self) -> LeadingComments {
        self.leading.clone()
    }

    /// One byte of the file, given out (`b`) after its line's start is judged.
    fn give(&mut self, b: u8) {
        if !self.line_started {
            self.line_started = true;
            if b == b'\n' || b == b'#' {
                self.skipped.0.borrow_mut().push(self.line);
            }
            let keep = self.leading.0.borrow().len() < LeadingComments::MAX;
            match b {
                b'#' if !self.past_leading && keep => self.comment = Some(Vec::new()),
                b'#' | b'\n' => {}
                _ => self.past_leading = true,
            }
        }
        self.out.push(b);
        if b == b'\n' {
            if let Some(text) = self.comment.take() {
                let text = String::from_utf8_lossy(&text).into_owned();
                self.leading.0.borrow_mut().push((self.line, text));
            }
            self.line += 1;
            self.line_started = false;
        } else if let Some(text) = self.comment.as_mut().filter(|t| t.len() < MAX_KEPT_COMMENT) {
            text.push(b);
        }
    }

    /// Reads one chunk of `inner` into `out`, transformed.
    fn fill(&mut self) -> io::Result<()> {
        let mut chunk = [0u8; 8192];
        let n = self.inner.read(&mut chunk)?;
        self.out.clear();
        self.given = 0;
        if n == 0 {
            self.done = true;
            if std::mem::take(&mut self.pending_cr) {
                self.give(b'\r');
            }
            return Ok(());
        }
        for &b in &chunk[..n] {
            if std::mem::take(&mut self.pending_cr) && b != b'\n' {
                self.give(b'\r');
            }
            match b {
                b'\r' => self.pending_cr = true,
                _ => self.give(b),
            }
        }
        Ok(())
    }
}

impl<R: Read> Read for CsvLines<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        while self.given == self.out.len() && !self.done {
            self.fill()?;
        }
        let rest = &self.out[self.given..];
        let n = buf.len().min(rest.len());
        buf[..n].copy_from_slice(&rest[..n]);
        self.given += n;
        Ok(n)
    }
}

/// Where in a text a message is: the file (or other source name) and, when known, the 1-based
/// line and column (in characters). Shown as `file:line:column` or `file`, with control
/// characters of the name escaped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    pub source_name: String,
    pub line_column: Option<(usize, usize)>,
}

impl Location {
    /// Byte `offset` of `text`, read from `source_name`.
    pub fn in_text(source_name: &str, text: &str, offset: usize) -> Location {
        Location {
            source_name: source_name.to_string(),
            line_column: Some(line_column(text, offset)),
        }
    }
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = escape(&self.source_name);
        match self.line_column {
            Some((line, column)) => write!(f, "{name}:{line}:{column}"),
            None => f.write_str(&name),
        }
    }
}

/// 1-based line and column (in characters) of byte `offset` of `text`.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (
        before.matches('\n').count() + 1,
        before[line_start..].chars().count() + 1,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(bytes: &[u8], kind: Kind, chunk: usize) -> Result<Vec<u8>, Overrun> {
        let mut r = Bounded::new(bytes, kind);
        let mut out = Vec::new();
        let mut buf = vec![0; chunk];
        loop {
            match r.read(&mut buf) {
                Ok(0) => return Ok(out),
                Ok(n) => out.extend_from_slice(&buf[..n]),
                Err(e) => return Err(overrun(&e).expect("an overrun")),
            }
        }
    }

    #[test]
    fn lines_are_bounded_and_named_whatever_the_reads() {
        let limit = check::MAX_SCENARIO_LINE_BYTES as usize;
        let mut text = b"a = 1\n\n".to_vec();
        text.extend(std::iter::repeat_n(b'x', limit));
        text.push(b'\n');
        for chunk in [1, 7, 4096, 1 << 20] {
            assert_eq!(
                read_all(&text, Kind::Scenario, chunk).map(|b| b.len()),
                Ok(text.len()),
                "a line of exactly the bound reads ({chunk})"
            );
        }
        text.insert(10, b'x');
        for chunk in [1, 7, 4096, 1 << 20] {
            assert_eq!(
                read_all(&text, Kind::Scenario, chunk),
                Err(Overrun::Line {
                    line: 3,
                    kind: Kind::Scenario
                }),
                "{chunk}"
            );
        }
    }

    #[test]
    fn an_endless_line_is_refused_after_its_bound() {
        // An endless reader of zeros, counted.
        struct Zeros(u64);
        impl Read for Zeros {
            fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
                buf.fill(0);
                self.0 += buf.len() as u64;
                Ok(buf.len())
            }
        }
        let mut r = Bounded::new(Zeros(0), Kind::Measurements);
        let mut sink = Vec::new();
        let e = r.read_to_end(&mut sink).unwrap_err();
        assert_eq!(
            overrun(&e),
            Some(Overrun::Line {
                line: 1,
                kind: Kind::Measurements
            })
        );
        assert_eq!(
            r.inner.0,
            check::MAX_CSV_LINE_BYTES + 1,
            "read one byte past"
        );
    }

    #[test]
    fn bytes_are_shown_with_their_unit() {
        assert_eq!(bytes(16 << 20), "16777216 bytes (16 MiB)");
        assert_eq!(bytes(1000), "1000 bytes");
        assert_eq!(bytes(8 << 30), "8589934592 bytes (8 GiB)");
    }

    #[test]
    fn positions_are_lines_and_characters() {
        assert_eq!(line_column("ab\ncé\nd", 0), (1, 1));
        assert_eq!(line_column("ab\ncé\nd", 3), (2, 1));
        assert_eq!(line_column("ab\ncé\nd", 6), (2, 3));
        assert_eq!(line_column("ab", 99), (1, 3));
    }
}

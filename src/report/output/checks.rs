//! The checks made on a command's destinations before any work is done ([`check_destinations`]),
//! and again just before its outputs are committed: every destination can take its output (a
//! file where a file is wanted, a report directory that is absent, empty or a previous report of
//! the same kind that can be removed, a JUnit file the rig wrote), its folder exists or can be
//! made and is writable, its names are not too long for the file system, and no output is, holds
//! or lies inside one of the command's inputs or another of its outputs.

use std::io::Read as _;
use std::path::{Path, PathBuf};

use super::{KINDS, OutputError, io, refused};

/// The comment every JUnit file of the rig carries on its second line; only a file with it is
/// replaced ([`check_junit_destination`]).
pub const JUNIT_MARK: &str =
    "<!-- written by rig: rig replaces only JUnit files with this line -->";

/// The longest file or folder name accepted, bytes (`NAME_MAX` of the usual file systems).
pub const MAX_NAME_BYTES: usize = 255;
/// The longest path accepted, bytes (`PATH_MAX` on Linux, less room for the staged names).
pub const MAX_PATH_BYTES: usize = 4000;
/// The most folders of a previous report looked at to see that it can be removed.
const MAX_REPORT_FOLDERS: usize = 10_000;

/// One output of a command, as its destination checks see it.
#[derive(Debug, Clone, Copy)]
pub enum Destination<'a> {
    /// A report directory of a kind (`scenario`, `shard`, `design`, `render`).
    Report { dir: &'a Path, kind: &'a str },
    /// A file, replacing any file there.
    File(&'a Path),
    /// A JUnit file, replacing only one the rig wrote.
    Junit(&'a Path),
}

impl Destination<'_> {
    fn path(&self) -> &Path {
        match self {
            Destination::Report { dir, .. } => dir,
            Destination::File(p) | Destination::Junit(p) => p,
        }
    }
}

/// Checks, before any work is done, every output of a command: each can be written
/// ([`check_report_destination`], [`check_file_destination`], [`check_junit_destination`]) and
/// none is, holds or lies inside one of `inputs` or another output ([`check_apart`]).
pub fn check_destinations(outputs: &[Destination], inputs: &[PathBuf]) -> Result<(), OutputError> {
    for (i, out) in outputs.iter().enumerate() {
        // Meeting an input is said first (after a report directory that is the working
        // directory or `.`): it is what would be lost.
        if let Destination::Report { dir, .. } = out {
            check_not_here(dir)?;
        }
        check_apart(out.path(), inputs)?;
        let others: Vec<PathBuf> = (outputs[..i].iter())
            .map(|o| o.path().to_path_buf())
            .collect();
        check_apart_outputs(out.path(), &others)?;
        match *out {
            Destination::Report { dir, kind } => check_report_destination(dir, kind)?,
            Destination::File(p) => check_file_destination(p)?,
            Destination::Junit(p) => check_junit_destination(p)?,
        }
    }
    Ok(())
}

/// Refuses an output `dest` that is, holds or lies inside another output of the same command.
fn check_apart_outputs(dest: &Path, others: &[PathBuf]) -> Result<(), OutputError> {
    let out = resolved(dest);
    for other in others {
        let o = resolved(other);
        if out.starts_with(&o) || o.starts_with(&out) {
            return Err(refused(
                dest,
                format!(
                    "is, holds or lies inside {}, another output of the same command: choose another destination",
                    other.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Checks, before any work is done, that a file may be written at `dest`: it names a file, is
/// absent or a regular file (not a directory, FIFO, device or socket, which a staged file
/// renamed over it would replace), its names are not too long, and its folder exists and is
/// writable or can be made (the nearest folder that exists is a writable folder).
pub fn check_file_destination(dest: &Path) -> Result<(), OutputError> {
    check_file_at(dest, "another destination")
}

/// [`check_file_destination`], naming `choose` (`another destination`, `another --junit`) as
/// the way out of a refusal.
fn check_file_at(dest: &Path, choose: &str) -> Result<(), OutputError> {
    if dest.file_name().is_none() {
        return Err(refused(dest, "names no file"));
    }
    // A path that cannot be looked at is left to the folder checks below, which name why.
    if let Ok(meta) = std::fs::metadata(dest)
        && let Some(what) = crate::input::not_regular(meta.file_type())
    {
        return Err(refused(
            dest,
            format!("is {what}, not a file the rig can write: choose {choose}"),
        ));
    }
    check_names(dest)?;
    check_folder_writable(dest)
}

/// Refuses a path with a name longer than [`MAX_NAME_BYTES`] or longer than
/// [`MAX_PATH_BYTES`] in all: the file system would refuse it after the work.
fn check_names(dest: &Path) -> Result<(), OutputError> {
    let total = std::path::absolute(dest)
        .map(|p| p.as_os_str().len())
        .unwrap_or(dest.as_os_str().len());
    if total > MAX_PATH_BYTES {
        return Err(refused(
            dest,
            format!("is a path of {total} bytes, more than the {MAX_PATH_BYTES} the rig writes"),
        ));
    }
    if let Some(long) = dest
        .components()
        .map(|c| c.as_os_str())
        .find(|c| c.len() > MAX_NAME_BYTES)
    {
        return Err(refused(
            dest,
            format!(
                "has a name of {} bytes ('{}…'), more than the {MAX_NAME_BYTES} a file system takes",
                long.len(),
                long.to_string_lossy().chars().take(24).collect::<String>()
            ),
        ));
    }
    Ok(())
}

/// Refuses `dest` when the folder it goes in cannot take it: the nearest of its ancestors that
/// exists must be a folder the rig may write in (the folders below it are made).
fn check_folder_writable(dest: &Path) -> Result<(), OutputError> {
    let absolute = std::path::absolute(dest).unwrap_or_else(|_| dest.to_path_buf());
    let Some(existing) = absolute
        .ancestors()
        .skip(1)
        .find(|a| std::fs::symlink_metadata(a).is_ok())
    else {
        return Ok(());
    };
    if !existing.is_dir() {
        return Err(refused(
            dest,
            format!("{} is not a directory", existing.display()),
        ));
    }
    if !writable(existing) {
        return Err(refused(
            dest,
            format!(
                "the folder {} is not writable: choose another destination",
                existing.display()
            ),
        ));
    }
    Ok(())
}

/// Whether this process may make and remove entries in the folder `dir` (write and search
/// permission, not on a read-only file system, not immutable).
fn writable(dir: &Path) -> bool {
    #[cfg(unix)]
    {
        use rustix::fs::Access;
        rustix::fs::access(dir, Access::WRITE_OK | Access::EXEC_OK).is_ok()
    }
    #[cfg(not(unix))]
    {
        std::fs::metadata(dir).is_ok_and(|m| !m.permissions().readonly())
    }
}

/// Checks, before any work is done, that a JUnit report may be written at `dest`: a file
/// destination ([`check_file_destination`]) that is absent or holds a JUnit report the rig
/// wrote (marked by [`JUNIT_MARK`]); any other file there is the user's, and is not replaced.
pub fn check_junit_destination(dest: &Path) -> Result<(), OutputError> {
    check_file_at(dest, "another --junit")?;
    if !dest.exists() {
        return Ok(());
    }
    let mut head = Vec::new();
    std::fs::File::open(dest)
        .and_then(|f| f.take(4096).read_to_end(&mut head))
        .map_err(io(dest))?;
    let text = String::from_utf8_lossy(&head);
    let mut lines = text.lines();
    if lines.next().is_some_and(|l| l.starts_with("<?xml")) && lines.next() == Some(JUNIT_MARK) {
        return Ok(());
    }
    Err(refused(
        dest,
        "holds a file that is not a JUnit report of the rig, which the rig does not replace: choose another --junit",
    ))
}

/// Refuses an output `dest` (a file or a report directory to be written) that is one of the
/// command's `inputs` (files or directories it reads), lies inside one, or contains one: writing
/// it would replace them. Paths are compared as resolved (symbolic links and `..` followed as
/// far as the path exists), and an existing file also by identity, so that a hard link or a
/// bind mount of an input is refused too.
pub fn check_apart(dest: &Path, inputs: &[PathBuf]) -> Result<(), OutputError> {
    let out = resolved(dest);
    for input in inputs {
        let other = resolved(input);
        if out.starts_with(&other) || other.starts_with(&out) || same_file(dest, input) {
            return Err(refused(
                dest,
                format!(
                    "is, holds or lies inside {}, which the command reads: choose another destination",
                    input.display()
                ),
            ));
        }
    }
    Ok(())
}

/// Whether `a` and `b` both exist and are the same file (the same device and inode).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(a), std::fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = (a, b);
        false
    }
}

/// `path` made absolute with its longest existing ancestor canonicalized (symbolic links and
/// `..` resolved) and the rest appended, `.` and `..` in it applied by name.
pub(super) fn resolved(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut rest = Vec::new();
    let mut base = absolute.as_path();
    let mut resolved = loop {
        if let Ok(c) = base.canonicalize() {
            break c;
        }
        match (base.parent(), base.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                base = parent;
            }
            _ => break base.to_path_buf(),
        }
    };
    for name in rest.iter().rev() {
        if name == ".." {
            resolved.pop();
        } else if name != "." {
            resolved.push(name);
        }
    }
    resolved
}

/// What a report directory may replace, as refusals say it.
const REPLACES_ONLY: &str = "the rig replaces only a directory that is empty or holds a previous report of the rig (with its rig-report.json): choose another --out";

/// Refuses a report directory `dest` that names no folder (`.`, `/`, `..`) or is the working
/// directory or one of its ancestors: said before anything else, it is what the user meant.
fn check_not_here(dest: &Path) -> Result<(), OutputError> {
    if dest.file_name().is_none() || dest.as_os_str().is_empty() {
        return Err(refused(
            dest,
            format!("is not a directory the rig can replace; {REPLACES_ONLY}"),
        ));
    }
    if let (Ok(here), Ok(there)) = (std::env::current_dir(), dest.canonicalize())
        && here.starts_with(&there)
    {
        return Err(refused(
            dest,
            format!("is the working directory or contains it; {REPLACES_ONLY}"),
        ));
    }
    Ok(())
}

/// Checks that a report of `kind` may be written at `dest`: nothing is there, or an empty
/// directory, or a previous report of the rig of the same kind (a directory holding
/// [`super::MANIFEST`] naming the kind) whose folders can be removed; the folder it goes in is
/// writable. Refuses anything else (a report of another command too: a scenario's report does
/// not replace a shard's or a design's), and a `dest` that is the working directory or one of
/// its ancestors.
pub fn check_report_destination(dest: &Path, kind: &str) -> Result<(), OutputError> {
    check_not_here(dest)?;
    check_names(dest)?;
    let meta = match std::fs::symlink_metadata(dest) {
        Ok(m) => m,
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) =>
        {
            return check_folder_writable(dest);
        }
        Err(e) => return Err(io(dest)(e)),
    };
    if meta.file_type().is_symlink() {
        return Err(refused(
            dest,
            format!("is a symbolic link; {REPLACES_ONLY}"),
        ));
    }
    if !meta.is_dir() {
        return Err(refused(
            dest,
            format!("exists and is not a directory; {REPLACES_ONLY}"),
        ));
    }
    check_folder_writable(dest)?;
    let mut entries = std::fs::read_dir(dest).map_err(io(dest))?;
    if entries.next().is_none() {
        return Ok(());
    }
    let Some(manifest) = super::manifest_of(dest) else {
        return Err(refused(
            dest,
            format!("holds files that are not a report of the rig; {REPLACES_ONLY}"),
        ));
    };
    let other = super::kind_of(&manifest).unwrap_or_default();
    if other != kind {
        return Err(refused(
            dest,
            format!(
                "holds a report of rig {other}, which a report of rig {kind} does not replace: choose another --out"
            ),
        ));
    }
    check_removable(dest)
}

/// Refuses a previous report that could not be removed once replaced: a folder of it that is
/// not writable (made read-only, or on a read-only file system).
fn check_removable(dest: &Path) -> Result<(), OutputError> {
    let mut folders = vec![dest.to_path_buf()];
    let mut seen = 0;
    while let Some(dir) = folders.pop() {
        seen += 1;
        if seen > MAX_REPORT_FOLDERS {
            return Err(refused(
                dest,
                format!("holds more than {MAX_REPORT_FOLDERS} folders: not a report of the rig"),
            ));
        }
        if !writable(&dir) {
            return Err(refused(
                dest,
                format!(
                    "holds a previous report the rig could not remove once replaced ({} is not writable): make it writable or choose another --out",
                    dir.display()
                ),
            ));
        }
        for entry in std::fs::read_dir(&dir).map_err(io(&dir))? {
            let entry = entry.map_err(io(&dir))?;
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                folders.push(entry.path());
            }
        }
    }
    Ok(())
}

/// Whether `kind` is a kind of report the rig writes.
pub(super) fn is_kind(kind: &str) -> bool {
    KINDS.contains(&kind)
}

//! Output files and report directories, written so that a user never loses a file and never
//! sees half an output.
//!
//! * `checks`: before any work, every destination of a command is checked
//!   ([`check_destinations`]): it can take its output, its folder is writable, and it is not one
//!   of the command's inputs nor holds one.
//! * [`ReportDir`]: a report directory (`rig scenario`, `rig design`, `rig render`, a shard) is
//!   built beside its destination and swapped in as a whole. It replaces only a directory that
//!   is empty or holds a previous report of the rig of the same kind, which every report marks
//!   with a small manifest, [`MANIFEST`].
//! * [`Outputs`]: all the outputs of one command (`rig identify`'s `calibrated.urdf` and
//!   `model.json`; a scenario's report and its JUnit file) are staged beside their destinations
//!   and committed together: every rename happens under the stop lock ([`crate::stop`]), so a
//!   stop leaves the previous outputs or the new ones, never a mixture; if one rename fails,
//!   those done are undone.
//! * Everything staged, and every folder made for it, is registered with [`crate::stop`], so a
//!   stop (or a failure) leaves nothing beside the destinations.
//! * Names taken from user input that become path components (a scenario's `name`) must be
//!   plain words ([`crate::check::plain_name`]), so that they stay inside `results/`.
//!
//! Files are created with the usual permissions (`0666` less the umask), directories with
//! `0777` less the umask.

mod checks;
mod report_dir;

use std::io::Write;
use std::path::{Path, PathBuf};

pub use checks::{
    Destination, JUNIT_MARK, MAX_NAME_BYTES, check_apart, check_destinations,
    check_file_destination, check_junit_destination, check_report_destination,
};
pub use report_dir::ReportDir;

use crate::stop::{self, Held, Registration};

/// The manifest file that marks a directory as a report of the rig.
pub const MANIFEST: &str = "rig-report.json";
/// The kinds of report the rig writes, as their manifests name them.
pub const KINDS: [&str; 5] = ["scenario", "shard", "design", "selection", "render"];

/// Why an output could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{}: {message}", path.display())]
    Refused { path: PathBuf, message: String },
    #[error("cannot write {}: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |error| OutputError::Io {
        path: path.to_path_buf(),
        error,
    }
}

fn refused(path: &Path, message: impl Into<String>) -> OutputError {
    OutputError::Refused {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The folders made for an output (its missing ancestors), each registered with the stop so
/// that a stop removes it if it is still empty; removed the same way when the output is not
/// committed.
#[derive(Debug, Default)]
struct MadeDirs(Vec<(PathBuf, Registration)>);

impl MadeDirs {
    /// Makes `dir` and its missing ancestors, registering each as it is made.
    fn make(held: &mut Held, dir: &Path) -> Result<MadeDirs, OutputError> {
        let mut missing: Vec<&Path> = (dir.ancestors())
            .take_while(|d| !d.as_os_str().is_empty() && std::fs::symlink_metadata(d).is_err())
            .collect();
        missing.reverse();
        let mut made = MadeDirs::default();
        for d in missing {
            match std::fs::create_dir(d) {
                Ok(()) => {
                    let registration = held.remove_if_empty_on_stop(d);
                    made.0.push((d.to_path_buf(), registration));
                }
                // Made meanwhile by someone else: theirs, not ours to remove.
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && d.is_dir() => {}
                Err(e) => {
                    made.remove_empty(held);
                    return Err(io(d)(e));
                }
            }
        }
        Ok(made)
    }

    /// Removes the folders that are still empty, deepest first, and gives them up.
    fn remove_empty(&mut self, held: &mut Held) {
        for (d, registration) in self.0.drain(..).rev() {
            let _ = std::fs::remove_dir(&d);
            held.release(registration);
        }
    }

    /// Keeps the folders (they hold a committed output) and gives them up.
    fn keep(&mut self, held: &mut Held) {
        for (_, registration) in self.0.drain(..) {
            held.release(registration);
        }
    }
}

/// Makes, in one hold of the stop lock, the folders `dir` lacks and a fresh entry in it (by
/// `make`, with a builder naming it `prefix` and a random suffix, permissions `mode` less the
/// umask), each registered so that a stop removes it.
fn stage_in<T: AsRef<Path>>(
    dir: &Path,
    prefix: &str,
    mode: u32,
    make: impl FnOnce(&tempfile::Builder, &Path) -> std::io::Result<T>,
) -> Result<(T, Registration, MadeDirs), OutputError> {
    let mut builder = tempfile::Builder::new();
    builder.prefix(prefix);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(mode));
    }
    #[cfg(not(unix))]
    let _ = mode;
    let mut held = stop::hold();
    let mut made = MadeDirs::make(&mut held, dir)?;
    match make(&builder, dir) {
        Ok(entry) => {
            let registration = held.remove_on_stop(entry.as_ref());
            Ok((entry, registration, made))
        }
        Err(e) => {
            made.remove_empty(&mut held);
            Err(io(dir)(e))
        }
    }
}

/// A file staged beside its destination: written, not yet renamed into place.
#[derive(Debug)]
struct StagedFile {
    dest: PathBuf,
    // Dropped before its registration: a staged file is never left unregistered.
    tmp: Option<tempfile::NamedTempFile>,
    registration: Option<Registration>,
    made: MadeDirs,
    /// Put in place only where no file is (atomically: never over one made meanwhile).
    new_only: bool,
}

impl StagedFile {
    fn stage(dest: &Path, contents: &[u8]) -> Result<StagedFile, OutputError> {
        check_file_destination(dest)?;
        let dir = parent_of(dest);
        let (tmp, registration, made) = stage_in(&dir, ".rig-", 0o666, |b, d| b.tempfile_in(d))
            .map_err(|e| match e {
                OutputError::Io { error, .. } => io(dest)(error),
                other => other,
            })?;
        let mut staged = StagedFile {
            dest: dest.to_path_buf(),
            tmp: Some(tmp),
            registration: Some(registration),
            made,
            new_only: false,
        };
        let file = staged.tmp.as_mut().map(|t| t.as_file_mut());
        if let Some(f) = file {
            f.write_all(contents)
                .and_then(|()| f.sync_all())
                .map_err(io(dest))?;
        }
        Ok(staged)
    }

    /// Removes the staged file and the folders made for it, with the stop lock held.
    fn discard(&mut self, held: &mut Held) {
        if let Some(tmp) = self.tmp.take() {
            let _ = tmp.close();
        }
        self.made.remove_empty(held);
        if let Some(r) = self.registration.take() {
            held.release(r);
        }
    }
}

impl Drop for StagedFile {
    fn drop(&mut self) {
        if self.tmp.is_some() || self.registration.is_some() || !self.made.0.is_empty() {
            let mut held = stop::hold();
            self.discard(&mut held);
        }
    }
}

/// One staged output of [`Outputs`].
#[derive(Debug)]
enum Staged {
    File(StagedFile),
    Report(ReportDir),
}

/// How to undo one output renamed into place, and what it left to remove once all are.
#[derive(Debug)]
enum Done {
    /// A file: the previous file's backup (a hard link or copy beside it), if there was one.
    File {
        dest: PathBuf,
        backup: Option<PathBuf>,
    },
    /// A report directory swapped in ([`report_dir::Swap`]).
    Report(report_dir::Swap),
}

impl Done {
    fn undo(&self) {
        match self {
            Done::File {
                dest,
                backup: Some(b),
            } => {
                let _ = std::fs::rename(b, dest);
            }
            Done::File { dest, backup: None } => {
                let _ = std::fs::remove_file(dest);
            }
            Done::Report(swap) => swap.undo(),
        }
    }

    /// What is left to remove once every output is in place: the previous file or report.
    fn leftover(&self) -> Option<&Path> {
        match self {
            Done::File { backup, .. } => backup.as_deref(),
            Done::Report(swap) => swap.previous(),
        }
    }
}

/// The outputs of one command (files and report directories), committed together or not at
/// all.
#[derive(Debug, Default)]
pub struct Outputs {
    staged: Vec<Staged>,
}

impl Outputs {
    pub fn new() -> Self {
        Self::default()
    }

    fn dests(&self) -> impl Iterator<Item = &Path> {
        self.staged.iter().map(|s| match s {
            Staged::File(f) => f.dest.as_path(),
            Staged::Report(r) => r.dest(),
        })
    }

    fn refuse_twice(&self, dest: &Path) -> Result<(), OutputError> {
        if self.dests().any(|d| d == dest) {
            return Err(refused(dest, "would be written twice by one command"));
        }
        Ok(())
    }

    /// Stages `contents` for the file `dest` (its folders are made as needed). Refuses a
    /// destination that is a directory (or has no file name), or one staged already.
    pub fn add(&mut self, dest: &Path, contents: &[u8]) -> Result<(), OutputError> {
        self.refuse_twice(dest)?;
        self.staged
            .push(Staged::File(StagedFile::stage(dest, contents)?));
        Ok(())
    }

    /// As [`Outputs::add`], for a file that must not exist: the commit refuses it if one is
    /// there, or appears before it (the file is linked into place, never renamed over another).
    pub fn add_new(&mut self, dest: &Path, contents: &[u8]) -> Result<(), OutputError> {
        self.refuse_twice(dest)?;
        let mut staged = StagedFile::stage(dest, contents)?;
        staged.new_only = true;
        self.staged.push(Staged::File(staged));
        Ok(())
    }

    /// Adds a report directory built with [`ReportDir`], committed with the files.
    pub fn add_report(&mut self, report: ReportDir) -> Result<(), OutputError> {
        self.refuse_twice(report.dest())?;
        self.staged.push(Staged::Report(report));
        Ok(())
    }

    /// Puts every output in place, under the stop lock: each file renamed over its destination,
    /// each report swapped in. If one cannot be, the outputs already in place are put back as
    /// they were (or removed, where there was none) and the error is returned. The previous
    /// files and reports are removed afterwards.
    pub fn commit(mut self) -> Result<(), OutputError> {
        for s in &mut self.staged {
            if let Staged::Report(r) = s {
                r.seal()?;
            }
        }
        let mut held = stop::hold();
        let mut done: Vec<Done> = Vec::with_capacity(self.staged.len());
        let mut staged = std::mem::take(&mut self.staged).into_iter();
        let mut failure = None;
        for item in staged.by_ref() {
            match put_in_place(item, &mut held) {
                Ok(d) => done.push(d),
                Err(e) => {
                    failure = Some(e);
                    break;
                }
            }
        }
        if let Some(e) = failure {
            for d in done.iter().rev() {
                d.undo();
            }
            for mut item in staged {
                match &mut item {
                    Staged::File(f) => f.discard(&mut held),
                    Staged::Report(r) => r.discard(&mut held),
                }
            }
            return Err(e);
        }
        // The previous outputs go once all the new ones are in place; a stop meanwhile removes
        // them too.
        let leftovers: Vec<(PathBuf, Registration)> = (done.iter())
            .filter_map(Done::leftover)
            .map(|p| (p.to_path_buf(), held.remove_on_stop(p)))
            .collect();
        drop(held);
        let mut stuck = Vec::new();
        for (path, _) in &leftovers {
            if remove_all(path).is_err() {
                stuck.push(path.clone());
            }
        }
        let mut held = stop::hold();
        for (_, registration) in leftovers {
            held.release(registration);
        }
        drop(held);
        match stuck.first() {
            Some(p) => Err(refused(
                p,
                "the previous output was replaced but could not be removed: remove it by hand",
            )),
            None => Ok(()),
        }
    }
}

/// Renames one staged output into place (the stop lock held by the caller) and gives up its
/// registrations; returns how to undo it.
fn put_in_place(item: Staged, held: &mut Held) -> Result<Done, OutputError> {
    match item {
        Staged::Report(r) => r.swap_in(held).map(Done::Report),
        Staged::File(mut f) => {
            let dest = f.dest.clone();
            let backup = match std::fs::symlink_metadata(&dest) {
                Ok(meta) if meta.is_dir() => {
                    f.discard(held);
                    return Err(refused(
                        &dest,
                        "is a directory, not a file the rig can write",
                    ));
                }
                Ok(_) if f.new_only => {
                    f.discard(held);
                    return Err(refused(&dest, "exists (and is kept)"));
                }
                Ok(_) => match backup_of(&dest) {
                    Ok(b) => Some(b),
                    Err(e) => {
                        f.discard(held);
                        return Err(e);
                    }
                },
                Err(_) => None,
            };
            let tmp = f
                .tmp
                .take()
                .expect("a staged file is staged until put in place");
            let persisted = match f.new_only {
                true => tmp.persist_noclobber(&dest),
                false => tmp.persist(&dest),
            };
            if let Err(e) = persisted {
                let _ = e.file.close();
                if let Some(b) = &backup {
                    let _ = std::fs::remove_file(b);
                }
                f.discard(held);
                return Err(OutputError::Io {
                    path: dest,
                    error: e.error,
                });
            }
            f.made.keep(held);
            if let Some(r) = f.registration.take() {
                held.release(r);
            }
            Ok(Done::File { dest, backup })
        }
    }
}

/// Removes a file, or a folder with what is in it (a previous output the rig replaced).
fn remove_all(path: &Path) -> std::io::Result<()> {
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
    };
    if !meta.is_dir() {
        return std::fs::remove_file(path);
    }
    std::fs::remove_dir_all(path)
}

/// A hard link (or else a copy) of `dest` under a fresh name beside it.
fn backup_of(dest: &Path) -> Result<PathBuf, OutputError> {
    let dir = parent_of(dest);
    let mut builder = tempfile::Builder::new();
    builder.prefix(".rig-bak-");
    let linked = builder.make_in(&dir, |p| std::fs::hard_link(dest, p));
    let made = match linked {
        Ok(t) => t.keep().map(|(_, p)| p).map_err(|e| e.error),
        Err(_) => builder
            .make_in(&dir, |p| {
                let mut to = std::fs::OpenOptions::new()
                    .write(true)
                    .create_new(true)
                    .open(p)?;
                let copied = std::fs::File::open(dest)
                    .and_then(|mut from| std::io::copy(&mut from, &mut to));
                if copied.is_err() {
                    let _ = std::fs::remove_file(p);
                }
                copied.map(|_| ())
            })
            .and_then(|t| t.keep().map(|(_, p)| p).map_err(|e| e.error)),
    };
    made.map_err(io(dest))
}

/// Writes one file atomically (an [`Outputs`] of one).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), OutputError> {
    let mut set = Outputs::new();
    set.add(path, contents)?;
    set.commit()
}

/// The kind of rig report `dir` holds (`scenario`, `shard`, `design`, `render`), if it holds
/// one.
pub fn report_kind(dir: &Path) -> Option<String> {
    kind_of(&manifest_of(dir)?).map(str::to_string)
}

/// The kind a report's manifest names.
fn kind_of(manifest: &serde_json::Value) -> Option<&str> {
    manifest.get("rig_report")?.as_str()
}

/// The manifest of the report of the rig in `dir`, if `dir` holds one: a small regular file
/// [`MANIFEST`] naming one of the kinds of report the rig writes ([`KINDS`]).
fn manifest_of(dir: &Path) -> Option<serde_json::Value> {
    let path = dir.join(MANIFEST);
    let meta = std::fs::symlink_metadata(&path).ok()?;
    if !meta.is_file() || meta.len() > 4096 {
        return None;
    }
    std::fs::read(&path)
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .filter(|v| kind_of(v).is_some_and(checks::is_kind))
}

#[cfg(test)]
mod tests;

//! Output files and report directories, written so that a user never loses a file and never
//! sees half an output.
//!
//! * [`FileSet`]: the files of one command (e.g. `rig identify`'s `calibrated.urdf` and
//!   `model.json`) are staged as temporary files beside their destinations and renamed into place
//!   together; if any of them cannot be, those already renamed are put back as they were. A
//!   destination that is a directory is refused.
//! * [`ReportDir`]: a report directory (`rig scenario`, `rig design`) is built beside its
//!   destination and swapped in as a whole. It replaces only a directory that is empty or holds a
//!   previous report of the rig, which every report marks with a small manifest,
//!   [`MANIFEST`]; anything else (a regular file, a directory of other files, the working
//!   directory or one above it, `/`) is refused before any work is done and again at the swap.
//! * Names taken from user input that become path components (a scenario's `name`) must be
//!   plain words ([`crate::check::plain_name`]), so that they stay inside `results/`.
//!
//! Files are created with the usual permissions (`0666` less the umask), directories with
//! `0777` less the umask.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The manifest file that marks a directory as a report of the rig.
pub const MANIFEST: &str = "rig-report.json";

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

fn file_permissions() -> Option<std::fs::Permissions> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        Some(std::fs::Permissions::from_mode(0o666))
    }
    #[cfg(not(unix))]
    {
        None
    }
}

fn dir_permissions() -> Option<std::fs::Permissions> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        Some(std::fs::Permissions::from_mode(0o777))
    }
    #[cfg(not(unix))]
    {
        None
    }
}

fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Creates `dir` and its missing ancestors; returns those it created, deepest first.
fn create_dirs(dir: &Path) -> Result<Vec<PathBuf>, OutputError> {
    let mut missing = Vec::new();
    let mut cur = Some(dir);
    while let Some(d) = cur {
        if d.as_os_str().is_empty() || d.exists() {
            break;
        }
        missing.push(d.to_path_buf());
        cur = d.parent();
    }
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    Ok(missing)
}

fn remove_empty_dirs(dirs: &[PathBuf]) {
    for d in dirs {
        let _ = std::fs::remove_dir(d);
    }
}

/// The files of one command, written together or not at all.
#[derive(Debug, Default)]
pub struct FileSet {
    /// Each destination, its staged file, and the staged file's place among the outputs a stop
    /// removes ([`remove_unfinished`]).
    staged: Vec<(PathBuf, tempfile::NamedTempFile, Unfinished)>,
    created_dirs: Vec<PathBuf>,
}

impl FileSet {
    pub fn new() -> Self {
        Self::default()
    }

    /// Stages `contents` for `dest`. Refuses a destination that is a directory (or has no file
    /// name), or one staged already.
    pub fn add(&mut self, dest: &Path, contents: &[u8]) -> Result<(), OutputError> {
        check_file_destination(dest)?;
        if self.staged.iter().any(|(d, _, _)| d == dest) {
            return Err(refused(dest, "would be written twice by one command"));
        }
        let dir = parent_of(dest);
        let created = create_dirs(&dir)?;
        self.created_dirs.splice(0..0, created);
        let mut builder = tempfile::Builder::new();
        builder.prefix(".rig-");
        if let Some(p) = file_permissions() {
            builder.permissions(p);
        }
        // Made and listed at once, so that a stop removes it.
        let mut list = unfinished_list();
        let mut tmp = builder.tempfile_in(&dir).map_err(io(dest))?;
        let unfinished = Unfinished::new(tmp.path(), &mut list);
        drop(list);
        tmp.write_all(contents).map_err(io(dest))?;
        tmp.as_file().sync_all().map_err(io(dest))?;
        self.staged.push((dest.to_path_buf(), tmp, unfinished));
        Ok(())
    }

    /// Renames every staged file into place. If one cannot be, the files already renamed are
    /// restored (or removed, where there was none) and the error is returned.
    pub fn commit(mut self) -> Result<(), OutputError> {
        // No stop between here and the last rename: the handler waits for the list.
        let mut list = unfinished_list();
        let staged: Vec<(PathBuf, tempfile::NamedTempFile)> = std::mem::take(&mut self.staged)
            .into_iter()
            .map(|(dest, tmp, unfinished)| {
                unfinished.release(&mut list);
                (dest, tmp)
            })
            .collect();
        let dests: Vec<PathBuf> = staged.iter().map(|(d, _)| d.clone()).collect();
        if let Some(d) = dests.iter().find(|d| d.is_dir()) {
            return Err(refused(d, "is a directory, not a file the rig can write"));
        }
        // Keep what is there now, to put it back if a later file fails.
        let mut backups: Vec<Option<PathBuf>> = Vec::with_capacity(staged.len());
        for dest in &dests {
            let backup = if dest.exists() {
                match backup_of(dest) {
                    Ok(b) => Some(b),
                    Err(e) => {
                        remove_backups(&backups);
                        return Err(e);
                    }
                }
            } else {
                None
            };
            backups.push(backup);
        }
        for (i, (dest, tmp)) in staged.into_iter().enumerate() {
            if let Err(e) = tmp.persist(&dest) {
                for (done, backup) in dests.iter().zip(&backups).take(i) {
                    let _ = match backup {
                        Some(b) => std::fs::rename(b, done),
                        None => std::fs::remove_file(done),
                    };
                }
                remove_backups(&backups[i..]);
                return Err(OutputError::Io {
                    path: dest,
                    error: e.error,
                });
            }
        }
        remove_backups(&backups);
        Ok(())
    }
}

fn remove_backups(backups: &[Option<PathBuf>]) {
    for b in backups.iter().flatten() {
        let _ = std::fs::remove_file(b);
    }
}

impl Drop for FileSet {
    /// Whatever happened, folders this set created and left empty (nothing was committed into
    /// them) are removed; staged files not committed are deleted first.
    fn drop(&mut self) {
        self.staged.clear();
        remove_empty_dirs(&self.created_dirs);
    }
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

/// Checks, before any work is done, that a file may be written at `dest` (as [`FileSet::add`]
/// will): it names a file, and is not a directory.
pub fn check_file_destination(dest: &Path) -> Result<(), OutputError> {
    if dest.file_name().is_none() {
        return Err(refused(dest, "names no file"));
    }
    if dest.is_dir() {
        return Err(refused(
            dest,
            "is a directory, not a file the rig can write",
        ));
    }
    // The folders to create must be creatable: the nearest one that exists is a folder.
    if let Some(existing) = (dest.ancestors().skip(1))
        .filter(|a| !a.as_os_str().is_empty())
        .find(|a| std::fs::symlink_metadata(a).is_ok())
        && !existing.is_dir()
    {
        return Err(refused(
            dest,
            format!("{} is not a directory", existing.display()),
        ));
    }
    Ok(())
}

/// Checks, before any work is done, that a JUnit report may be written at `dest`: a file
/// destination ([`check_file_destination`]) that is absent or holds a previous JUnit report
/// (any other file there is the user's, and is not replaced).
pub fn check_junit_destination(dest: &Path) -> Result<(), OutputError> {
    use std::io::Read as _;
    check_file_destination(dest)?;
    // Opened as user input: a FIFO there must not block the command (crate::input).
    let file = match crate::input::open(dest, crate::input::Kind::Hashed) {
        Ok(file) => file,
        Err(crate::input::InputError::Io { .. }) => return Ok(()),
        Err(e) => {
            return Err(refused(
                dest,
                format!("{}: choose another --junit", e.reason()),
            ));
        }
    };
    let mut head = Vec::new();
    file.take(4096).read_to_end(&mut head).map_err(io(dest))?;
    let text = String::from_utf8_lossy(&head);
    if text.trim_start().starts_with("<?xml") && text.contains("<testsuite") {
        return Ok(());
    }
    Err(refused(
        dest,
        "holds a file that is not a JUnit report, which the rig does not replace: choose another --junit",
    ))
}

/// Refuses an output `dest` (a file or a report directory to be written) that is one of the
/// command's `inputs` (files or directories it reads or writes besides), lies inside one, or
/// contains one: writing it would replace them. Paths are compared as resolved (symbolic links
/// and `..` followed as far as the path exists).
pub fn check_apart(dest: &Path, inputs: &[PathBuf]) -> Result<(), OutputError> {
    let out = resolved(dest);
    for input in inputs {
        let other = resolved(input);
        if out.starts_with(&other) || other.starts_with(&out) {
            return Err(refused(
                dest,
                format!(
                    "is, holds or lies inside {}, which the command reads or writes: choose another destination",
                    input.display()
                ),
            ));
        }
    }
    Ok(())
}

/// `path` made absolute with its longest existing ancestor canonicalized (symbolic links and
/// `..` resolved) and the rest appended, `.` and `..` in it applied by name.
fn resolved(path: &Path) -> PathBuf {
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

/// Writes one file atomically (a [`FileSet`] of one).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), OutputError> {
    let mut set = FileSet::new();
    set.add(path, contents)?;
    set.commit()
}

/// Checks that a report of `kind` may be written at `dest`: nothing is there, or an empty
/// directory, or a previous report of the rig of the same kind (a directory holding
/// [`MANIFEST`]). Refuses anything else (a report of another command too: a scenario's report
/// does not replace a shard's or a design's), and a `dest` that is the working directory or one
/// of its ancestors.
pub fn check_report_destination(dest: &Path, kind: &str) -> Result<(), OutputError> {
    let why = "the rig replaces only a directory that is empty or holds a previous report of the rig (with its rig-report.json): choose another --out";
    if dest.file_name().is_none() || dest.as_os_str().is_empty() {
        return Err(refused(
            dest,
            format!("is not a directory the rig can replace; {why}"),
        ));
    }
    let meta = match std::fs::symlink_metadata(dest) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io(dest)(e)),
    };
    if meta.file_type().is_symlink() {
        return Err(refused(dest, format!("is a symbolic link; {why}")));
    }
    if !meta.is_dir() {
        return Err(refused(
            dest,
            format!("exists and is not a directory; {why}"),
        ));
    }
    if let (Ok(here), Ok(there)) = (std::env::current_dir(), dest.canonicalize())
        && here.starts_with(&there)
    {
        return Err(refused(
            dest,
            format!("is the working directory or contains it; {why}"),
        ));
    }
    let mut entries = std::fs::read_dir(dest).map_err(io(dest))?;
    if entries.next().is_none() {
        return Ok(());
    }
    if let Some(manifest) = manifest_of(dest) {
        return match kind_of(&manifest).filter(|k| *k != kind) {
            Some(other) => Err(refused(
                dest,
                format!(
                    "holds a report of rig {other}, which a report of rig {kind} does not replace: choose another --out"
                ),
            )),
            None => Ok(()),
        };
    }
    Err(refused(
        dest,
        format!("holds files that are not a report of the rig; {why}"),
    ))
}

/// The kind of rig report `dir` holds (`scenario`, `shard`, `design`, `render`), if it holds
/// one.
pub fn report_kind(dir: &Path) -> Option<String> {
    kind_of(&manifest_of(dir)?).map(str::to_string)
}

/// The kind a report's manifest names, when it names one.
fn kind_of(manifest: &serde_json::Value) -> Option<&str> {
    manifest.get("rig_report")?.as_str()
}

/// The manifest of the report of the rig in `dir`, if `dir` holds one (a small regular file
/// [`MANIFEST`] naming itself a report).
fn manifest_of(dir: &Path) -> Option<serde_json::Value> {
    let path = dir.join(MANIFEST);
    let meta = std::fs::symlink_metadata(&path).ok()?;
    if !meta.is_file() || meta.len() > 4096 {
        return None;
    }
    std::fs::read(&path)
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .filter(|v| v.get("rig_report").is_some())
}

/// The outputs under construction (the temporary paths of report directories and of staged
/// files), which [`remove_unfinished`] removes when the process is stopped. Held while outputs
/// are renamed into place, so that a stop never comes between the renames of one command.
static UNFINISHED: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

fn unfinished_list() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // The list stays whole whatever a panicking holder was doing (a push or a retain).
    UNFINISHED
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Removes every output still under construction (report directories, staged files): for a
/// signal handler, just before the process exits (a batch scheduler's SIGTERM at its time
/// limit, Ctrl-C), so that nothing half-built is left beside its destination. Renames in
/// progress complete first.
pub fn remove_unfinished() {
    let mut list = unfinished_list();
    for path in list.drain(..) {
        let _ = match std::fs::symlink_metadata(&path) {
            Ok(meta) if meta.is_dir() => std::fs::remove_dir_all(&path),
            _ => std::fs::remove_file(&path),
        };
    }
}

/// A temporary output's place (a report directory's, a staged file's) in [`UNFINISHED`], given
/// up when it is dropped or released.
#[derive(Debug)]
struct Unfinished(Option<PathBuf>);

impl Unfinished {
    /// Lists `path` in `list` (the locked [`UNFINISHED`]).
    fn new(path: &Path, list: &mut Vec<PathBuf>) -> Unfinished {
        list.push(path.to_path_buf());
        Unfinished(Some(path.to_path_buf()))
    }

    /// Gives up the place in `list` (the locked [`UNFINISHED`]).
    fn release(mut self, list: &mut Vec<PathBuf>) {
        if let Some(path) = self.0.take() {
            list.retain(|p| *p != path);
        }
    }
}

impl Drop for Unfinished {
    fn drop(&mut self) {
        if let Some(path) = self.0.take() {
            unfinished_list().retain(|p| *p != path);
        }
    }
}

/// A report directory under construction: files are written into a fresh directory beside the
/// destination, which [`ReportDir::commit`] swaps in as a whole. Dropped without a commit, or
/// with the process stopped by a signal ([`remove_unfinished`]), it leaves nothing behind.
#[derive(Debug)]
pub struct ReportDir {
    tmp: tempfile::TempDir,
    dest: PathBuf,
    kind: &'static str,
    unfinished: Unfinished,
}

impl ReportDir {
    /// Starts a report of `kind` (e.g. `scenario`, `design`) for `dest`, after checking that
    /// `dest` may be replaced.
    pub fn create(dest: &Path, kind: &'static str) -> Result<ReportDir, OutputError> {
        // `out/./` is `out` (a rename onto `out/.` would fail after all the work).
        let dest: &Path = &dest.components().collect::<PathBuf>();
        check_report_destination(dest, kind)?;
        let parent = parent_of(dest);
        std::fs::create_dir_all(&parent).map_err(io(&parent))?;
        let mut builder = tempfile::Builder::new();
        builder.prefix(".rig-report-");
        if let Some(p) = dir_permissions() {
            builder.permissions(p);
        }
        // Made and listed at once, so that a stop removes it.
        let mut list = unfinished_list();
        let tmp = builder.tempdir_in(&parent).map_err(io(&parent))?;
        let unfinished = Unfinished::new(tmp.path(), &mut list);
        drop(list);
        Ok(ReportDir {
            tmp,
            dest: dest.to_path_buf(),
            kind,
            unfinished,
        })
    }

    /// Where the report is being built (for writers that need a path, e.g. plots).
    pub fn path(&self) -> &Path {
        self.tmp.path()
    }

    /// The final destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Writes `contents` to `rel` (a relative path of plain names) inside the report.
    pub fn write(&self, rel: &str, contents: &[u8]) -> Result<(), OutputError> {
        let path = self.tmp.path().join(rel);
        // Not into a directory a stop has removed (its folders would be made anew).
        let list = unfinished_list();
        if !list.iter().any(|p| p == self.tmp.path()) {
            return Err(refused(&self.dest, "the command is being stopped"));
        }
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io(&self.dest.join(rel)))?;
        }
        std::fs::write(&path, contents).map_err(io(&self.dest.join(rel)))
    }

    /// Marks the report with its manifest and swaps it in for `dest`: an old report there is
    /// replaced as a whole; if the swap fails, the old report is put back.
    pub fn commit(self) -> Result<(), OutputError> {
        let manifest = serde_json::json!({
            "rig_report": self.kind,
            "rig_version": env!("CARGO_PKG_VERSION"),
        });
        self.write(MANIFEST, format!("{manifest:#}\n").as_bytes())?;
        check_report_destination(&self.dest, self.kind)?;
        let ReportDir {
            tmp,
            dest,
            unfinished,
            ..
        } = self;
        // No stop between here and the end of the swap: the handler waits for the list.
        let mut list = unfinished_list();
        unfinished.release(&mut list);
        let fresh = tmp.keep();
        let undo = |e: std::io::Error| {
            let _ = std::fs::remove_dir_all(&fresh);
            io(&dest)(e)
        };
        if std::fs::symlink_metadata(&dest).is_ok() {
            let parent = parent_of(&dest);
            let old = tempfile::Builder::new()
                .prefix(".rig-old-")
                .make_in(&parent, |p| std::fs::rename(&dest, p))
                .and_then(|t| t.keep().map(|(_, p)| p).map_err(|e| e.error));
            let old = old.map_err(|e| match e.kind() {
                // Another command swapped its own report in between.
                std::io::ErrorKind::NotFound => {
                    let _ = std::fs::remove_dir_all(&fresh);
                    refused(
                        &dest,
                        "was moved away while this report was being put in its place: is another rig command writing it at the same time?",
                    )
                }
                _ => undo(e),
            })?;
            if let Err(e) = std::fs::rename(&fresh, &dest) {
                let _ = std::fs::rename(&old, &dest);
                return Err(undo(e));
            }
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&fresh, &dest).map_err(undo)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces_files_with_the_usual_permissions() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub").join("a.txt");
        write_atomic(&path, b"one").unwrap();
        write_atomic(&path, b"two").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "two");
        assert_eq!(
            std::fs::read_dir(path.parent().unwrap()).unwrap().count(),
            1
        );
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            assert_eq!(mode & 0o644, 0o644, "mode {mode:o}");
        }
    }

    #[test]
    fn a_file_set_is_written_whole_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.txt");
        std::fs::write(&a, "old").unwrap();
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        let mut set = FileSet::new();
        set.add(&a, b"new").unwrap();
        set.add(&sub.join("b.txt"), b"b").unwrap();
        // Make the second rename fail: its staged file's folder moves away.
        std::fs::rename(&sub, dir.path().join("moved")).unwrap();
        assert!(set.commit().is_err());
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "old", "a restored");
        let names = |d: &Path| {
            let mut n: Vec<String> = std::fs::read_dir(d)
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
            n.sort();
            n
        };
        assert_eq!(names(dir.path()), ["a.txt", "moved"], "no backup left");
        // A destination that is a directory is refused, at staging and at the commit.
        let mut set = FileSet::new();
        assert!(set.add(dir.path(), b"b").is_err());
        let c = dir.path().join("c");
        set.add(&c, b"c").unwrap();
        set.add(&a, b"newer").unwrap();
        std::fs::create_dir(&c).unwrap();
        assert!(set.commit().is_err());
        assert_eq!(std::fs::read_to_string(&a).unwrap(), "old");
        assert_eq!(names(dir.path()), ["a.txt", "c", "moved"]);
        // A set dropped without a commit leaves neither its files nor the folders it made.
        let mut set = FileSet::new();
        set.add(&dir.path().join("new").join("deep").join("d.txt"), b"d")
            .unwrap();
        drop(set);
        assert_eq!(names(dir.path()), ["a.txt", "c", "moved"]);
    }

    #[test]
    fn report_directories_replace_only_reports() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("r");
        let r = ReportDir::create(&dest, "test").unwrap();
        r.write("data/one.csv", b"1").unwrap();
        r.commit().unwrap();
        assert!(dest.join(MANIFEST).is_file() && dest.join("data/one.csv").is_file());
        // A previous report is replaced whole.
        let r = ReportDir::create(&dest, "test").unwrap();
        r.write("two.csv", b"2").unwrap();
        r.commit().unwrap();
        assert!(!dest.join("data").exists() && dest.join("two.csv").is_file());
        // A directory of other files, a regular file, and `/` are refused.
        let other = dir.path().join("mine");
        std::fs::create_dir(&other).unwrap();
        std::fs::write(other.join("thesis.tex"), "x").unwrap();
        let e = ReportDir::create(&other, "test").unwrap_err().to_string();
        assert!(e.contains("mine") && e.contains("not a report"), "{e}");
        let file = dir.path().join("file.txt");
        std::fs::write(&file, "x").unwrap();
        let e = ReportDir::create(&file, "test").unwrap_err().to_string();
        assert!(e.contains("not a directory"), "{e}");
        assert!(ReportDir::create(Path::new("/"), "test").is_err());
        // A report of another kind is not replaced.
        let e = ReportDir::create(&dest, "other").unwrap_err().to_string();
        assert!(
            e.contains("report of rig test") && e.contains("rig other"),
            "{e}"
        );
        assert!(dest.join("two.csv").is_file());
        assert!(ReportDir::create(Path::new("."), "test").is_err());
        // Nothing but the two outputs and the refused inputs is left behind.
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["file.txt", "mine", "r"]);
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    }
}

//! A report directory under construction ([`ReportDir`]): built in a fresh folder beside its
//! destination, registered with the stop, and swapped in whole by [`super::Outputs::commit`]
//! (on Linux by one atomic exchange of the two folders, so that the destination always holds
//! the previous report or the new one).

use std::path::{Path, PathBuf};

use super::{
    MANIFEST, MadeDirs, OutputError, check_report_destination, io, parent_of, refused, stage_in,
};
use crate::stop::{self, Held, Registration};

/// A report directory under construction: files are written into a fresh directory beside the
/// destination, which a commit swaps in as a whole. Dropped without a commit, or with the
/// process stopped by a signal, it leaves nothing behind, not even the folders made for it.
#[derive(Debug)]
pub struct ReportDir {
    // Removed before its registration is given up: it is never left unregistered.
    tmp: Option<tempfile::TempDir>,
    dest: PathBuf,
    kind: &'static str,
    registration: Option<Registration>,
    made: MadeDirs,
}

impl ReportDir {
    /// Starts a report of `kind` (e.g. `scenario`, `design`) for `dest`, after checking that
    /// `dest` may be replaced.
    pub fn create(dest: &Path, kind: &'static str) -> Result<ReportDir, OutputError> {
        // Unreachable from input: `kind` is a `&'static str` literal at every caller, never a
        // user's text. A kind missing from KINDS would make a report the rig could never replace
        // (a defect of the rig, caught by every test that writes one).
        assert!(
            super::checks::is_kind(kind),
            "report kind '{kind}' is not in KINDS"
        );
        // `out/./` is `out` (a rename onto `out/.` would fail after all the work).
        let dest: PathBuf = dest.components().collect();
        check_report_destination(&dest, kind)?;
        let parent = parent_of(&dest);
        let (tmp, registration, made) =
            stage_in(&parent, ".rig-report-", 0o777, |b, d| b.tempdir_in(d))?;
        Ok(ReportDir {
            tmp: Some(tmp),
            dest,
            kind,
            registration: Some(registration),
            made,
        })
    }

    /// The final destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Writes `contents` to `rel` (a relative path of plain names) inside the report.
    pub fn write(&self, rel: &str, contents: &[u8]) -> Result<(), OutputError> {
        let Some(tmp) = &self.tmp else {
            return Err(refused(&self.dest, "the report was put in place already"));
        };
        let path = tmp.path().join(rel);
        let target = self.dest.join(rel);
        // Under the stop lock: never into a directory a stop has removed.
        let _held = stop::hold();
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io(&target))?;
        }
        std::fs::write(&path, contents).map_err(io(&target))
    }

    /// Marks the report with its manifest and checks its destination once more, just before
    /// it is swapped in.
    pub(super) fn seal(&mut self) -> Result<(), OutputError> {
        let manifest = serde_json::json!({
            "rig_report": self.kind,
            "rig_version": env!("CARGO_PKG_VERSION"),
        });
        self.write(MANIFEST, format!("{manifest:#}\n").as_bytes())?;
        check_report_destination(&self.dest, self.kind)
    }

    /// Swaps the report in for its destination (any previous report set aside, see [`Swap`]),
    /// with the stop lock held; gives up its registrations.
    pub(super) fn swap_in(mut self, held: &mut Held) -> Result<Swap, OutputError> {
        let Some(tmp) = self.tmp.take() else {
            // Given up here: dropping a registration would wait for the lock held.
            self.discard(held);
            return Err(refused(&self.dest, "the report was put in place already"));
        };
        // Still registered: a stop would remove it.
        let fresh = tmp.keep();
        let swapped = swap(&fresh, &self.dest);
        match &swapped {
            Ok(_) => self.made.keep(held),
            Err(_) => {
                let _ = std::fs::remove_dir_all(&fresh);
                self.made.remove_empty(held);
            }
        }
        if let Some(r) = self.registration.take() {
            held.release(r);
        }
        swapped
    }

    /// Removes the report being built and the folders made for it, with the stop lock held.
    pub(super) fn discard(&mut self, held: &mut Held) {
        if let Some(tmp) = self.tmp.take() {
            let _ = tmp.close();
        }
        self.made.remove_empty(held);
        if let Some(r) = self.registration.take() {
            held.release(r);
        }
    }

    /// Marks the report with its manifest and swaps it in for `dest`: an old report there is
    /// replaced as a whole; if the swap fails, the old report is put back.
    pub fn commit(self) -> Result<(), OutputError> {
        let mut outputs = super::Outputs::new();
        outputs.add_report(self)?;
        outputs.commit()
    }
}

impl Drop for ReportDir {
    fn drop(&mut self) {
        if self.tmp.is_some() || self.registration.is_some() || !self.made.0.is_empty() {
            let mut held = stop::hold();
            self.discard(&mut held);
        }
    }
}

/// A report swapped in, and how to undo it.
#[derive(Debug)]
pub(super) enum Swap {
    /// Nothing was at `dest`.
    Placed { dest: PathBuf },
    /// Exchanged atomically: the previous report is at `aside`.
    Exchanged { dest: PathBuf, aside: PathBuf },
    /// Renamed away and in (where an exchange is not possible): the previous report is at
    /// `old`, and `fresh` is where the new one was built.
    Renamed {
        dest: PathBuf,
        old: PathBuf,
        fresh: PathBuf,
    },
}

impl Swap {
    /// Puts the previous report back (or none) and removes the new one.
    pub(super) fn undo(&self) {
        match self {
            Swap::Placed { dest } => {
                let _ = std::fs::remove_dir_all(dest);
            }
            Swap::Exchanged { dest, aside } => {
                if exchange(aside, dest).is_ok() {
                    let _ = std::fs::remove_dir_all(aside);
                }
            }
            Swap::Renamed { dest, old, fresh } => {
                if std::fs::rename(dest, fresh).is_ok() && std::fs::rename(old, dest).is_ok() {
                    let _ = std::fs::remove_dir_all(fresh);
                }
            }
        }
    }

    /// Where the previous report is, to be removed.
    pub(super) fn previous(&self) -> Option<&Path> {
        match self {
            Swap::Placed { .. } => None,
            Swap::Exchanged { aside, .. } => Some(aside),
            Swap::Renamed { old, .. } => Some(old),
        }
    }
}

/// Puts the folder `fresh` at `dest`: exchanged with what is there (atomically), or renamed
/// into place when nothing is.
fn swap(fresh: &Path, dest: &Path) -> Result<Swap, OutputError> {
    let moved_away = || {
        refused(
            dest,
            "was moved away while this report was being put in its place: is another rig command writing it at the same time?",
        )
    };
    if std::fs::symlink_metadata(dest).is_err() {
        std::fs::rename(fresh, dest).map_err(io(dest))?;
        return Ok(Swap::Placed {
            dest: dest.to_path_buf(),
        });
    }
    match exchange(fresh, dest) {
        Ok(()) => {
            return Ok(Swap::Exchanged {
                dest: dest.to_path_buf(),
                aside: fresh.to_path_buf(),
            });
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(moved_away()),
        Err(e) if e.kind() != std::io::ErrorKind::Unsupported => return Err(io(dest)(e)),
        Err(_) => {}
    }
    // Two renames: the destination is absent between them (the stop lock keeps a stop out).
    let parent = parent_of(dest);
    let old = tempfile::Builder::new()
        .prefix(".rig-old-")
        .make_in(&parent, |p| std::fs::rename(dest, p))
        .and_then(|t| t.keep().map(|(_, p)| p).map_err(|e| e.error))
        .map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => moved_away(),
            _ => io(dest)(e),
        })?;
    if let Err(e) = std::fs::rename(fresh, dest) {
        let _ = std::fs::rename(&old, dest);
        return Err(io(dest)(e));
    }
    Ok(Swap::Renamed {
        dest: dest.to_path_buf(),
        old,
        fresh: fresh.to_path_buf(),
    })
}

/// Exchanges the folders `a` and `b` in one step (Linux's `renameat2` with `RENAME_EXCHANGE`);
/// `Unsupported` where the system or the file system cannot.
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags};
        use rustix::io::Errno;
        match rustix::fs::renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE) {
            Ok(()) => Ok(()),
            Err(e) if [Errno::INVAL, Errno::NOSYS, Errno::OPNOTSUPP].contains(&e) => {
                Err(std::io::ErrorKind::Unsupported.into())
            }
            Err(e) => Err(e.into()),
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (a, b);
        Err(std::io::ErrorKind::Unsupported.into())
    }
}

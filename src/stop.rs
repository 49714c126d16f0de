//! A stop of the process (Ctrl-C, a batch scheduler's SIGTERM, SIGHUP): what it undoes, and the
//! one lock that keeps it from tearing anything.
//!
//! While a command works, it registers here what a stop must undo: the temporary outputs it is
//! building (a report directory, a staged file), the folders it made for them, the external
//! commands it runs (each in a process group of its own, [`spawn`]) and their temporary folders.
//! The binary's signal handler takes the register's lock ([`hold`]), undoes everything
//! registered ([`Held::undo_all`]: kills every process group, then removes every path) and exits
//! *still holding the lock*. Every step that must not be torn takes the same lock: a commit
//! renames all of a command's outputs into place under it ([`crate::report::output`]), a file is
//! written into a report under it, an external command is started and registered under it, and
//! the binary exits under it. So a stop comes before such a step, which then never starts, or
//! after it, never in its middle; and nothing can be made after a stop has cleaned up.
//!
//! A registration ([`Registration`]) is given up when it is dropped (which takes the lock) or
//! released with the lock held ([`Held::release`]); never drop one while holding the lock.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::Duration;

/// What a stop undoes, in the order it was registered.
#[derive(Debug)]
pub struct Register {
    entries: Vec<(u64, Undo)>,
    next: u64,
}

/// One thing a stop undoes.
#[derive(Debug)]
enum Undo {
    /// A file, or a folder with everything in it.
    Remove(PathBuf),
    /// A folder made for an output, removed if nothing else is in it.
    RemoveIfEmpty(PathBuf),
    /// The process group of an external command (its id, the leader's pid).
    Kill(u32),
}

static REGISTER: Mutex<Register> = Mutex::new(Register {
    entries: Vec::new(),
    next: 0,
});

/// The register's lock, held: while it is held no stop can begin, and once a stop holds it
/// nothing else ever runs under it again.
#[derive(Debug)]
pub struct Held(MutexGuard<'static, Register>);

/// Takes the register's lock, waiting for a step that holds it (a commit, a stop) to end. A
/// stop never ends: the process exits under it, so a caller that comes after a stop waits until
/// the exit.
pub fn hold() -> Held {
    // The register stays whole whatever a panicking holder was doing (a push or a retain).
    Held(REGISTER.lock().unwrap_or_else(PoisonError::into_inner))
}

/// A registered thing a stop undoes; given up when dropped or [`Held::release`]d.
#[must_use = "a registration dropped at once gives up what it registered"]
#[derive(Debug)]
pub struct Registration(Option<u64>);

impl Drop for Registration {
    fn drop(&mut self) {
        if let Some(id) = self.0.take() {
            hold().forget(id);
        }
    }
}

impl Held {
    fn register(&mut self, undo: Undo) -> Registration {
        let id = self.0.next;
        self.0.next += 1;
        self.0.entries.push((id, undo));
        Registration(Some(id))
    }

    fn forget(&mut self, id: u64) {
        self.0.entries.retain(|(i, _)| *i != id);
    }

    /// Registers `path` (a file, or a folder and all in it) to be removed by a stop. Register a
    /// path in the same hold as the call that makes it, so that no stop comes between.
    pub fn remove_on_stop(&mut self, path: &Path) -> Registration {
        self.register(Undo::Remove(path.to_path_buf()))
    }

    /// Registers the folder `dir`, made for an output, to be removed by a stop if it is empty
    /// by then (after what was registered later is removed).
    pub fn remove_if_empty_on_stop(&mut self, dir: &Path) -> Registration {
        self.register(Undo::RemoveIfEmpty(dir.to_path_buf()))
    }

    /// Gives up a registration (what it registered is no longer a stop's to undo: committed, or
    /// removed already).
    pub fn release(&mut self, mut registration: Registration) {
        if let Some(id) = registration.0.take() {
            self.forget(id);
        }
    }

    /// Undoes everything registered, newest first: kills every external command's process group,
    /// then removes the registered paths. For a signal handler, which then exits holding the
    /// lock.
    pub fn undo_all(&mut self) {
        undo(std::mem::take(&mut self.0.entries));
    }
}

/// Undoes `entries` (in registration order): kills the process groups, then removes the paths,
/// newest first, so that a folder made for an output goes after what was built in it.
fn undo(entries: Vec<(u64, Undo)>) {
    let mut killed = false;
    for (_, undo) in &entries {
        if let Undo::Kill(group) = undo {
            kill_group(*group);
            killed = true;
        }
    }
    for pass in 0..3 {
        if killed {
            // A killed process may finish the call it is in (a file being created) first.
            std::thread::sleep(Duration::from_millis(20 << pass));
        }
        for (_, undo) in entries.iter().rev() {
            match undo {
                Undo::Remove(path) => remove(path),
                Undo::RemoveIfEmpty(dir) => {
                    let _ = std::fs::remove_dir(dir);
                }
                Undo::Kill(_) => {}
            }
        }
        let left = |u: &Undo| matches!(u, Undo::Remove(p) if std::fs::symlink_metadata(p).is_ok());
        if !killed || !entries.iter().any(|(_, u)| left(u)) {
            break;
        }
    }
}

/// Removes a file or a folder with what is in it, whichever `path` is; a symbolic link itself,
/// never what it points to.
fn remove(path: &Path) {
    let _ = match std::fs::symlink_metadata(path) {
        Ok(meta) if meta.is_dir() => std::fs::remove_dir_all(path),
        Ok(_) => std::fs::remove_file(path),
        Err(_) => Ok(()),
    };
}

/// A temporary folder in the system's temporary directory (an external command's), registered
/// so that a stop removes it; removed when dropped.
#[derive(Debug)]
pub struct TempFolder {
    // Removed before its registration is given up: it is never left unregistered.
    dir: Option<tempfile::TempDir>,
    registration: Option<Registration>,
}

/// Makes a [`TempFolder`] named `prefix` and a random suffix.
pub fn temp_folder(prefix: &str) -> std::io::Result<TempFolder> {
    let mut held = hold();
    let dir = tempfile::Builder::new().prefix(prefix).tempdir()?;
    let registration = held.remove_on_stop(dir.path());
    Ok(TempFolder {
        dir: Some(dir),
        registration: Some(registration),
    })
}

impl TempFolder {
    pub fn path(&self) -> &Path {
        self.dir.as_ref().map_or(Path::new(""), |d| d.path())
    }
}

impl Drop for TempFolder {
    fn drop(&mut self) {
        if let Some(dir) = self.dir.take() {
            let _ = dir.close();
        }
        drop(self.registration.take());
    }
}

/// An external command started by [`spawn`]: the child and its process group's registration.
#[derive(Debug)]
pub struct Spawned {
    pub child: std::process::Child,
    group: Option<Registration>,
}

/// Starts `command` in a process group of its own (on Unix), registered so that a stop kills
/// the whole group: the program and everything it started that stayed in its group.
pub fn spawn(command: &mut std::process::Command) -> std::io::Result<Spawned> {
    #[cfg(unix)]
    std::os::unix::process::CommandExt::process_group(command, 0);
    let mut held = hold();
    let child = command.spawn()?;
    let group = held.register(Undo::Kill(child.id()));
    drop(held);
    Ok(Spawned {
        child,
        group: Some(group),
    })
}

impl Spawned {
    /// Waits until the child has exited, without reaping it (so that its process group's id
    /// cannot be taken by another process meanwhile), or until `deadline`; whether it exited.
    pub fn wait_exit_until(&mut self, deadline: std::time::Instant) -> std::io::Result<bool> {
        let mut pause = Duration::from_millis(2);
        loop {
            if self.has_exited()? {
                return Ok(true);
            }
            let now = std::time::Instant::now();
            if now >= deadline {
                return Ok(false);
            }
            std::thread::sleep(pause.min(deadline - now));
            pause = (pause * 2).min(Duration::from_millis(50));
        }
    }

    #[cfg(unix)]
    fn has_exited(&mut self) -> std::io::Result<bool> {
        use rustix::process::{Pid, WaitId, WaitIdOptions};
        let Some(pid) = Pid::from_raw(self.child.id() as i32) else {
            return Ok(true);
        };
        let options = WaitIdOptions::EXITED | WaitIdOptions::NOHANG | WaitIdOptions::NOWAIT;
        Ok(rustix::process::waitid(WaitId::Pid(pid), options)?.is_some())
    }

    #[cfg(not(unix))]
    fn has_exited(&mut self) -> std::io::Result<bool> {
        Ok(self.child.try_wait()?.is_some())
    }

    /// Kills the command's whole process group (whatever of it still runs), reaps the child and
    /// gives up the registration: returns the child's exit status. Its CPU time is counted to
    /// this thread first ([`crate::clock`]).
    pub fn finish(mut self) -> std::io::Result<std::process::ExitStatus> {
        crate::clock::command_ending(self.child.id());
        kill_group(self.child.id());
        #[cfg(not(unix))]
        let _ = self.child.kill();
        let status = self.child.wait();
        if let Some(group) = self.group.take() {
            hold().release(group);
        }
        status
    }
}

impl Drop for Spawned {
    /// A command given up (an error while waiting) is killed with its group and reaped.
    fn drop(&mut self) {
        if let Some(group) = self.group.take() {
            crate::clock::command_ending(self.child.id());
            kill_group(self.child.id());
            let _ = self.child.kill();
            let _ = self.child.wait();
            hold().release(group);
        }
    }
}

/// Sends SIGKILL to the process group `group` (best effort: it may be gone).
fn kill_group(group: u32) {
    #[cfg(unix)]
    {
        use rustix::process::{Pid, Signal};
        // Never 1 or less: kill(-1) would signal every process.
        if let Some(pid) = i32::try_from(group)
            .ok()
            .filter(|&g| g > 1)
            .and_then(Pid::from_raw)
        {
            let _ = rustix::process::kill_process_group(pid, Signal::KILL);
        }
    }
    #[cfg(not(unix))]
    let _ = group;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stop_removes_what_is_registered_and_nothing_released() {
        let dir = tempfile::tempdir().unwrap();
        let made = dir.path().join("made");
        let tmp = made.join(".tmp");
        let kept = dir.path().join("kept.txt");
        std::fs::create_dir_all(&tmp).unwrap();
        std::fs::write(tmp.join("a"), "a").unwrap();
        std::fs::write(&kept, "k").unwrap();
        let mut held = hold();
        let r1 = held.remove_if_empty_on_stop(&made);
        let r2 = held.remove_on_stop(&tmp);
        let r3 = held.remove_on_stop(&kept);
        held.release(r3);
        // Only this test's entries are undone (other tests register theirs meanwhile).
        let ids = [r1.0.unwrap(), r2.0.unwrap()];
        let (mine, others) = std::mem::take(&mut held.0.entries)
            .into_iter()
            .partition(|(i, _)| ids.contains(i));
        held.0.entries = others;
        drop(held);
        undo(mine);
        assert!(
            !made.exists(),
            "the folder made for the output went once empty"
        );
        assert!(kept.is_file(), "a released path stays");
        // Dropping a registration whose entry is gone is harmless.
        drop((r1, r2));
    }
}

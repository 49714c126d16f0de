//! What a piece of work costs: its wall time and its CPU time, the calling thread's own and that
//! of the external commands it ran ([`timed`]). The runner times every method of every trial
//! with it; the times go to the report's `timings.csv`, apart from the results, which do not
//! depend on them.
//!
//! A thread's CPU time is its clock (`CLOCK_THREAD_CPUTIME_ID`). A command's is read from
//! `/proc` just before it is reaped ([`command_ending`], called by [`crate::stop`]): its user and
//! system time and that of the children it waited for, added to a count kept per thread, so that
//! parallel trials do not see each other's commands. Where the system does not tell (not Linux,
//! or a thread clock missing), the CPU time is `None`.

use std::cell::Cell;
use std::time::Instant;

/// The cost of a piece of work, s.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Timing {
    /// Wall time, from start to end (an external command's process start included).
    pub wall_s: f64,
    /// CPU time, user and system, of the thread and of the commands it ran and waited for.
    pub cpu_s: Option<f64>,
}

thread_local! {
    /// CPU time of the commands this thread ran and reaped, s.
    static COMMANDS_CPU_S: Cell<f64> = const { Cell::new(0.0) };
}

/// Runs `work` and measures it.
pub fn timed<T>(work: impl FnOnce() -> T) -> (T, Timing) {
    let (wall, thread, commands) = (Instant::now(), thread_cpu_s(), commands_cpu_s());
    let value = work();
    let wall_s = wall.elapsed().as_secs_f64();
    let cpu_s = thread
        .zip(thread_cpu_s())
        .map(|(a, b)| (b - a).max(0.0) + (commands_cpu_s() - commands));
    (value, Timing { wall_s, cpu_s })
}

/// CPU time of the commands this thread ran, s.
fn commands_cpu_s() -> f64 {
    COMMANDS_CPU_S.with(Cell::get)
}

/// Counts the CPU time of the command with process id `pid`, ended (or about to be killed) and
/// not yet reaped, to this thread.
pub fn command_ending(pid: u32) {
    if let Some(cpu) = process_cpu_s(pid) {
        COMMANDS_CPU_S.with(|c| c.set(c.get() + cpu));
    }
}

/// This thread's CPU time, s.
#[cfg(unix)]
fn thread_cpu_s() -> Option<f64> {
    let t = rustix::time::clock_gettime(rustix::time::ClockId::ThreadCPUTime);
    Some(t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9)
}

#[cfg(not(unix))]
fn thread_cpu_s() -> Option<f64> {
    None
}

/// The CPU time of process `pid` and of the children it waited for, s.
#[cfg(target_os = "linux")]
fn process_cpu_s(pid: u32) -> Option<f64> {
    let stat = procfs::process::Process::new(i32::try_from(pid).ok()?)
        .ok()?
        .stat()
        .ok()?;
    let ticks = stat.utime as f64
        + stat.stime as f64
        + stat.cutime.max(0) as f64
        + stat.cstime.max(0) as f64;
    Some(ticks / procfs::ticks_per_second() as f64)
}

#[cfg(not(target_os = "linux"))]
fn process_cpu_s(_pid: u32) -> Option<f64> {
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_busy_thread_is_timed_in_wall_and_cpu_time() {
        let (sum, t) = timed(|| (0..20_000_000u64).fold(0u64, |a, b| a.wrapping_add(b * b)));
        assert!(sum > 0);
        let cpu = t.cpu_s.expect("a thread clock on this system");
        assert!(t.wall_s > 0.0 && cpu > 0.0, "{t:?}");
        // The CPU time of one busy thread is at most its wall time (1 ms for the clocks' grain).
        assert!(cpu <= t.wall_s + 1e-3, "{t:?}");
    }

    #[test]
    fn a_command_run_and_reaped_counts_its_cpu_time_to_the_thread() {
        let ((), t) = timed(|| {
            let mut command = std::process::Command::new("sh");
            command.args(["-c", "i=0; while [ $i -lt 200000 ]; do i=$((i+1)); done"]);
            let mut spawned = crate::stop::spawn(&mut command).unwrap();
            let deadline = Instant::now() + std::time::Duration::from_secs(60);
            assert!(spawned.wait_exit_until(deadline).unwrap());
            assert!(spawned.finish().unwrap().success());
        });
        let cpu = t.cpu_s.unwrap();
        // The shell's loop takes about 0.3 s of CPU here, whatever the machine's load, while
        // this thread sleeps waiting for it: the CPU time counted is the shell's. It is at most
        // the wall time (and the kernel's tick of 10 ms).
        assert!(cpu > 0.05 && cpu <= t.wall_s + 0.02, "{t:?}");
    }
}

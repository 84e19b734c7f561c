//! CPU time spent by this process or by its waited-for children (user + system), for the runs' compute records.

/// Whose CPU time: this process's, or that of its children that have ended and been waited for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Who {
    Process,
    Children,
}

/// User plus system CPU seconds of `who` so far.
pub fn cpu_seconds(who: Who) -> f64 {
    let which = match who {
        Who::Process => libc::RUSAGE_SELF,
        Who::Children => libc::RUSAGE_CHILDREN,
    };
    // SAFETY: rusage is plain old data, for which all zero bytes are a valid value.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage writes only into the struct it is given, which lives across the call.
    if unsafe { libc::getrusage(which, &mut u) } != 0 {
        return f64::NAN;
    }
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    secs(u.ru_utime) + secs(u.ru_stime)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_busy_loop_costs_this_process_cpu_and_a_waited_child_counts_for_its_parent() {
        // Spin until the process's CPU clock has advanced 0.1 s: on a loaded machine that takes longer
        // than 0.1 s of wall time, but it must come within 20 s if the clock counts this thread.
        let before = cpu_seconds(Who::Process);
        let start = std::time::Instant::now();
        let mut x = 0u64;
        while cpu_seconds(Who::Process) - before < 0.1 {
            for _ in 0..100_000 {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(std::hint::black_box(1));
            }
            assert!(start.elapsed().as_secs() < 20, "spinning for 20 s moved the process's CPU clock by under 0.1 s");
        }
        std::hint::black_box(x);
        let children = cpu_seconds(Who::Children);
        let status = std::process::Command::new("sh").args(["-c", "i=0; while [ $i -lt 200000 ]; do i=$((i+1)); done"]).status().unwrap();
        assert!(status.success());
        assert!(cpu_seconds(Who::Children) > children, "the child's CPU is counted once it was waited for");
    }
}

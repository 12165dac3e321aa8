//! How busy the machine was during the run: this process (server and client), every other
//! process, and the time the hypervisor took (steal), in cores on average. On a shared
//! machine the other processes' share says whether a run's latencies can be trusted. Linux
//! only (`/proc/stat`, `/proc/self/stat`); elsewhere nothing is reported.

use std::time::Instant;

use serde::Serialize;

/// Clock ticks per second of `/proc/stat` and `/proc/self/stat` (USER_HZ, 100 on Linux).
const TICKS_PER_SECOND: f64 = 100.0;

/// The counters at one instant.
pub struct Sample {
    at: Instant,
    /// Every core's busy ticks (user, nice, system, irq, softirq).
    busy: u64,
    steal: u64,
    /// This process's ticks (user and system, all threads).
    ours: u64,
}

/// Average cores busy between two samples.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Busy {
    pub this_process_cores: f64,
    pub other_processes_cores: f64,
    pub steal_cores: f64,
}

/// The counters now, if the system has them.
pub fn sample() -> Option<Sample> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let cpu: Vec<u64> = stat
        .lines()
        .next()?
        .strip_prefix("cpu ")?
        .split_whitespace()
        .map(|v| v.parse().ok())
        .collect::<Option<_>>()?;
    // user nice system idle iowait irq softirq steal ...
    let field = |k: usize| cpu.get(k).copied().unwrap_or(0);
    let ours = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The fields after the command's closing parenthesis; utime and stime are 14th and 15th
    // of the whole line, so 12th and 13th here (from 1).
    let after = ours.get(ours.rfind(')')? + 2..)?;
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks = |k: usize| fields.get(k).and_then(|v| v.parse::<u64>().ok());
    Some(Sample {
        at: Instant::now(),
        busy: field(0) + field(1) + field(2) + field(5) + field(6),
        steal: field(7),
        ours: ticks(11)? + ticks(12)?,
    })
}

/// What was busy from `a` to `b`.
pub fn between(a: &Sample, b: &Sample) -> Busy {
    let seconds = b.at.duration_since(a.at).as_secs_f64().max(1e-9);
    let cores = |ticks: u64| ticks as f64 / TICKS_PER_SECOND / seconds;
    let ours = b.ours.saturating_sub(a.ours);
    let busy = b.busy.saturating_sub(a.busy);
    Busy {
        this_process_cores: cores(ours),
        other_processes_cores: cores(busy.saturating_sub(ours)),
        steal_cores: cores(b.steal.saturating_sub(a.steal)),
    }
}

//! What the paced 1 kHz loop asks of the operating system, and how late it wakes up.
//!
//! A tick is due every millisecond. The loop sleeps most of the way to the next deadline and
//! spins the last stretch; how late it then starts its tick (its *lateness*) is what the
//! scheduler costs it. Three things shorten it where the system permits them, each refused
//! with a logged warning, never an error, where it does not:
//! - `SCHED_FIFO` priority for the loop's thread, so that a busy machine (an evaluation on the
//!   other cores, the browser) does not preempt it;
//! - locking the memory already mapped when the loop starts (`mlockall(MCL_CURRENT)`): the
//!   tick does not allocate, so what it touches is mapped by then and never paged out. Future
//!   mappings are not locked: with `MCL_FUTURE` an allocation past `RLIMIT_MEMLOCK` fails;
//! - a timer slack of 1 ns for the thread (Linux lets a sleep end up to 50 µs late by default).
//!
//! `studio bench pacing` measures the lateness with [`LatenessHistogram`], with and without
//! these measures, idle and under load.

use std::sync::atomic::{AtomicU64, Ordering};

use serde::{Deserialize, Serialize};

/// How the paced loop waits and what it asks of the operating system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RealTimeOptions {
    /// The last stretch before a deadline is spun instead of slept, µs.
    pub spin_us: u64,
    /// Run the loop's thread under `SCHED_FIFO` at this priority (1–99); `None`: the normal
    /// scheduler.
    pub fifo_priority: Option<i32>,
    /// Lock the memory mapped when the loop starts.
    pub lock_memory: bool,
    /// Set the thread's timer slack to 1 ns.
    pub tight_timer_slack: bool,
}

impl RealTimeOptions {
    /// The loop as it was before these measures: a 150 µs spin, nothing asked of the system.
    pub const PLAIN: RealTimeOptions = RealTimeOptions {
        spin_us: 150,
        fifo_priority: None,
        lock_memory: false,
        tight_timer_slack: false,
    };

    /// The studio's loop: `SCHED_FIFO` 80 (above the kernel's threaded interrupt handlers at
    /// 50; the tick takes ~40 µs of each millisecond and sleeps at least 400 µs of it, so it
    /// cannot starve them), memory locked, 1 ns timer slack, a 500 µs spin — half a core, so
    /// that the CPU it runs on does not go idle between ticks: on a virtual machine a vCPU
    /// that idles is given back to the host and comes back late (`studio bench pacing`
    /// measures each choice).
    pub const STUDIO: RealTimeOptions = RealTimeOptions {
        spin_us: 500,
        fifo_priority: Some(80),
        lock_memory: true,
        tight_timer_slack: true,
    };
}

impl Default for RealTimeOptions {
    fn default() -> Self {
        RealTimeOptions::STUDIO
    }
}

/// What the system granted of [`RealTimeOptions`]: each measure asked for, and why it was
/// refused where it was.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct RealTimeGrant {
    /// The `SCHED_FIFO` priority the thread runs at (None: the normal scheduler).
    pub fifo_priority: Option<i32>,
    /// The memory mapped at the loop's start is locked.
    pub memory_locked: bool,
    /// The thread's timer slack is 1 ns.
    pub tight_timer_slack: bool,
    /// One line per measure that was asked for and refused.
    pub refused: Vec<String>,
}

/// Applies `opts` to the calling thread (and, for the memory lock, the process). What the
/// system refuses is logged as a warning and listed in the grant; the loop runs either way.
pub fn prepare_thread(opts: &RealTimeOptions) -> RealTimeGrant {
    let mut grant = RealTimeGrant::default();
    if let Some(p) = opts.fifo_priority {
        match set_fifo(p) {
            Ok(()) => grant.fifo_priority = Some(p),
            Err(e) => grant.refused.push(format!("SCHED_FIFO priority {p}: {e}")),
        }
    }
    if opts.lock_memory {
        match lock_memory() {
            Ok(()) => grant.memory_locked = true,
            Err(e) => grant.refused.push(format!("locking memory: {e}")),
        }
    }
    if opts.tight_timer_slack {
        match set_timer_slack_ns(1) {
            Ok(()) => grant.tight_timer_slack = true,
            Err(e) => grant.refused.push(format!("timer slack: {e}")),
        }
    }
    for r in &grant.refused {
        tracing::warn!("control loop: {r}; running without it");
    }
    grant
}

#[cfg(target_os = "linux")]
fn set_fifo(priority: i32) -> Result<(), String> {
    if !(1..=99).contains(&priority) {
        return Err(format!("{priority} is outside 1–99"));
    }
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: `param` is a valid sched_param that outlives the call; pid 0 is this thread.
    let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error().to_string())
    }
}

#[cfg(target_os = "linux")]
fn lock_memory() -> Result<(), String> {
    // SAFETY: mlockall takes flags only and touches no memory of ours.
    let r = unsafe { libc::mlockall(libc::MCL_CURRENT) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error().to_string())
    }
}

/// Unlocks what [`prepare_thread`] locked (for benchmarks that compare with and without).
#[cfg(target_os = "linux")]
pub fn unlock_memory() {
    // SAFETY: munlockall takes no arguments.
    unsafe {
        libc::munlockall();
    }
}

#[cfg(target_os = "linux")]
fn set_timer_slack_ns(ns: u64) -> Result<(), String> {
    // SAFETY: PR_SET_TIMERSLACK takes its value by integer; the unused arguments are 0.
    let r = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error().to_string())
    }
}

#[cfg(not(target_os = "linux"))]
fn set_fifo(_priority: i32) -> Result<(), String> {
    Err("not supported on this system".into())
}

#[cfg(not(target_os = "linux"))]
fn lock_memory() -> Result<(), String> {
    Err("not supported on this system".into())
}

#[cfg(not(target_os = "linux"))]
pub fn unlock_memory() {}

#[cfg(not(target_os = "linux"))]
fn set_timer_slack_ns(_ns: u64) -> Result<(), String> {
    Err("not supported on this system".into())
}

/// Lateness resolution: one bucket per µs up to this, one bucket beyond.
const HISTOGRAM_US: usize = 5000;

/// How late the paced loop started its ticks: a histogram with 1 µs buckets up to 5 ms and one
/// beyond, written by the tick (lock-free, allocated once), read from any thread.
#[derive(Debug)]
pub struct LatenessHistogram {
    buckets: Box<[AtomicU64]>,
    max_ns: AtomicU64,
    count: AtomicU64,
}

impl Default for LatenessHistogram {
    fn default() -> Self {
        LatenessHistogram {
            buckets: (0..=HISTOGRAM_US).map(|_| AtomicU64::new(0)).collect(),
            max_ns: AtomicU64::new(0),
            count: AtomicU64::new(0),
        }
    }
}

/// Order statistics of a [`LatenessHistogram`], µs (each the upper edge of its bucket).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LatenessSummary {
    /// Ticks counted.
    pub ticks: u64,
    /// Median lateness.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// 99.9th percentile.
    pub p999_us: f64,
    /// The latest a tick started (exact, not bucketed).
    pub max_us: f64,
}

impl LatenessHistogram {
    /// Counts one tick that started `ns` after it was due.
    pub fn record(&self, ns: u64) {
        let us = (ns / 1000) as usize;
        self.buckets[us.min(HISTOGRAM_US)].fetch_add(1, Ordering::Relaxed);
        self.max_ns.fetch_max(ns, Ordering::Relaxed);
        self.count.fetch_add(1, Ordering::Relaxed);
    }

    /// The percentiles so far (a tick beyond 5 ms counts as the maximum seen).
    pub fn summary(&self) -> LatenessSummary {
        let counts: Vec<u64> = self
            .buckets
            .iter()
            .map(|b| b.load(Ordering::Relaxed))
            .collect();
        let total: u64 = counts.iter().sum();
        let max_us = self.max_ns.load(Ordering::Relaxed) as f64 / 1000.0;
        let quantile = |q: f64| -> f64 {
            if total == 0 {
                return 0.0;
            }
            let rank = ((total as f64) * q).ceil().max(1.0) as u64;
            let mut seen = 0;
            for (us, c) in counts.iter().enumerate() {
                seen += c;
                if seen >= rank {
                    return if us == HISTOGRAM_US {
                        max_us
                    } else {
                        ((us + 1) as f64).min(max_us.max(1.0))
                    };
                }
            }
            max_us
        };
        LatenessSummary {
            ticks: total,
            p50_us: quantile(0.5),
            p99_us: quantile(0.99),
            p999_us: quantile(0.999),
            max_us,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_histogram_reports_the_quantiles_of_what_it_counted() {
        let h = LatenessHistogram::default();
        // 990 ticks 10.x µs late, 9 at 300 µs, one at 7 ms (beyond the buckets).
        for k in 0..990 {
            h.record(10_000 + k);
        }
        for _ in 0..9 {
            h.record(300_500);
        }
        h.record(7_000_000);
        let s = h.summary();
        assert_eq!(s.ticks, 1000);
        assert_eq!(s.p50_us, 11.0);
        assert_eq!(s.p99_us, 11.0);
        assert_eq!(s.p999_us, 301.0);
        assert_eq!(s.max_us, 7000.0);
        assert_eq!(LatenessHistogram::default().summary().ticks, 0);
    }

    #[test]
    fn a_refused_measure_is_listed_and_the_rest_still_applies() {
        // Priority 0 is not a SCHED_FIFO priority: refused, whatever the privileges.
        let g = prepare_thread(&RealTimeOptions {
            spin_us: 100,
            fifo_priority: Some(0),
            lock_memory: false,
            tight_timer_slack: true,
        });
        assert_eq!(g.fifo_priority, None);
        assert!(
            g.refused
                .iter()
                .any(|r| r.contains("SCHED_FIFO priority 0")),
            "{g:?}"
        );
        assert!(!g.memory_locked);
        #[cfg(target_os = "linux")]
        assert!(g.tight_timer_slack, "{g:?}");
    }
}

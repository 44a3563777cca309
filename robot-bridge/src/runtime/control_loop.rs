//! The 1 kHz control loop: one robot tick per millisecond, commands in, telemetry out.
//!
//! Each tick: drain the lock-free command queue (external producers: the browser's e-stop,
//! teleop), poll the in-loop [`SetpointSource`] at the supervisory rate, tick the robot, push a
//! telemetry sample into the bounded ring, account the tick's compute time against its
//! deadline, and (when paced) wait for the next millisecond. Nothing in the tick allocates,
//! locks or blocks; a slow reader only loses its oldest samples.
//!
//! Headless runs call the same loop without pacing: deterministic, faster than real time.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use super::commands::CommandConsumer;
use super::realtime::{LatenessHistogram, RealTimeOptions};
use super::telemetry::{Sample, TelemetryRing};
use crate::error::Result;
use crate::robot::{Command, Robot, RobotState};

/// Whether the loop keeps to the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pacing {
    /// One tick per wall-clock millisecond (a person is watching, or real hardware).
    RealTime,
    /// As fast as the machine allows (headless evaluation, tests).
    FreeRun,
    /// Paced like `RealTime`, `factor` ticks per wall-clock millisecond (a live cell watched
    /// in fast-forward; tests of the live studio that must not take minutes).
    Accelerated { factor: u32 },
}

impl Pacing {
    /// Whether the loop keeps to a wall-clock period.
    pub fn is_paced(self) -> bool {
        !matches!(self, Pacing::FreeRun)
    }

    /// The wall-clock period of one tick when paced.
    pub fn period(self) -> Duration {
        match self {
            Pacing::Accelerated { factor } => {
                Duration::from_nanos(1_000_000 / u64::from(factor.max(1)))
            }
            _ => Duration::from_millis(1),
        }
    }
}

/// What a setpoint source asks of the loop after a poll.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Keep running.
    Continue,
    /// The source is done; the loop ends after this tick.
    Finished,
}

/// A producer of commands that runs inside the loop, in lockstep with the robot: the policy
/// executor, a scripted demonstrator, an experiment.
pub trait SetpointSource {
    /// Called every `supervisory_period_ticks` ticks with the latest state. Commands go out
    /// through `send`, which rejects invalid ones.
    fn poll(&mut self, state: &RobotState, send: &mut dyn FnMut(Command) -> Result<()>) -> Flow;

    /// Called after every tick (1 kHz) with the state it produced, for what must be read at
    /// the control rate (the force record). Must not block or allocate.
    fn observe(&mut self, _state: &RobotState) {}

    /// Whether the source waits for a wrist-camera frame. The loop asks right after a poll
    /// and gives it before the next tick: off the tick's own work (simulated time does not
    /// advance while it renders; a paced loop's tick runs late by the frame's time).
    fn wants_frame(&self) -> bool {
        false
    }

    /// The frame it asked for, or why there is none.
    fn give_frame(&mut self, _frame: Result<crate::CameraFrame>) {}
}

/// How the loop runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoopConfig {
    /// Wall-clock pacing or free-running.
    pub pacing: Pacing,
    /// The in-loop source is polled every this many ticks (10 → 100 Hz).
    pub supervisory_period_ticks: u32,
    /// End after this many ticks (None: until the source finishes or shutdown).
    pub max_ticks: Option<u64>,
    /// How a paced loop waits and what its thread asks of the system (paced only; the thread
    /// that runs the loop applies it, see [`super::prepare_thread`]).
    pub realtime: RealTimeOptions,
}

impl Default for LoopConfig {
    fn default() -> Self {
        LoopConfig {
            pacing: Pacing::FreeRun,
            supervisory_period_ticks: 10,
            max_ticks: None,
            realtime: RealTimeOptions::default(),
        }
    }
}

/// Deadline accounting, readable from any thread while the loop runs.
#[derive(Debug, Default)]
pub struct LoopStats {
    /// Ticks run.
    pub ticks: AtomicU64,
    /// Ticks whose work ended after their deadline (paced only).
    pub overruns: AtomicU64,
    /// Compute time of the last tick, ns.
    pub last_compute_ns: AtomicU64,
    /// Longest tick compute time so far, ns.
    pub max_compute_ns: AtomicU64,
    /// Sum of tick compute times, ns (mean = sum / ticks).
    pub total_compute_ns: AtomicU64,
    /// Commands the in-loop source sent that the robot rejected.
    pub rejected_commands: AtomicU64,
}

/// A snapshot of [`LoopStats`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoopReport {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks whose work ended after their deadline (paced only).
    pub overruns: u64,
    /// The longest tick's own work, ns.
    pub max_compute_ns: u64,
    /// The mean tick's own work, ns.
    pub mean_compute_ns: u64,
    /// Commands from the in-loop source or the queue that the robot rejected.
    pub rejected_commands: u64,
}

impl LoopStats {
    /// The numbers so far.
    pub fn report(&self) -> LoopReport {
        let ticks = self.ticks.load(Ordering::Relaxed);
        LoopReport {
            ticks,
            overruns: self.overruns.load(Ordering::Relaxed),
            max_compute_ns: self.max_compute_ns.load(Ordering::Relaxed),
            mean_compute_ns: self.total_compute_ns.load(Ordering::Relaxed) / ticks.max(1),
            rejected_commands: self.rejected_commands.load(Ordering::Relaxed),
        }
    }
}

/// Everything the loop reads from and writes to besides the robot.
#[derive(Debug, Default)]
pub struct LoopIo<'a> {
    /// External commands (lock-free SPSC), drained every tick.
    pub commands: Option<&'a mut CommandConsumer>,
    /// Telemetry ring; one sample per tick.
    pub telemetry: Option<&'a TelemetryRing>,
    /// Deadline accounting.
    pub stats: Option<&'a LoopStats>,
    /// Set from another thread to end the loop.
    pub shutdown: Option<&'a AtomicBool>,
    /// How late each paced tick started (paced only).
    pub lateness: Option<&'a LatenessHistogram>,
}

/// Runs the loop on the calling thread until the source finishes, `max_ticks` pass, or
/// shutdown is requested. Returns the deadline accounting.
pub fn run<R: Robot + ?Sized, S: SetpointSource + ?Sized>(
    robot: &mut R,
    mut source: Option<&mut S>,
    cfg: &LoopConfig,
    io: LoopIo<'_>,
) -> LoopReport {
    let local_stats = LoopStats::default();
    let stats = io.stats.unwrap_or(&local_stats);
    let mut commands = io.commands;
    let period = cfg.pacing.period();
    let paced = cfg.pacing.is_paced();
    let start = Instant::now();
    let mut deadline = start + period;
    // Tick numbers continue across runs that share `stats` (headless runs in stretches).
    let first_tick = stats.ticks.load(Ordering::Relaxed);
    let mut tick = first_tick;
    let supervisory = u64::from(cfg.supervisory_period_ticks.max(1));
    loop {
        if io.shutdown.is_some_and(|s| s.load(Ordering::Relaxed)) {
            break;
        }
        if cfg.max_ticks.is_some_and(|m| tick - first_tick >= m) {
            break;
        }
        let t0 = Instant::now();
        if paced && let Some(h) = io.lateness {
            // This tick was due one period before the deadline it must finish by.
            h.record(t0.saturating_duration_since(deadline - period).as_nanos() as u64);
        }
        if let Some(q) = commands.as_deref_mut() {
            while let Ok(cmd) = q.pop() {
                // Commands were validated when queued (CellHandle::send).
                if robot.command(&cmd).is_err() {
                    stats.rejected_commands.fetch_add(1, Ordering::Relaxed);
                }
            }
        }
        let mut finished = false;
        if let Some(src) = source.as_deref_mut()
            && tick.is_multiple_of(supervisory)
        {
            let state = *robot.state();
            let mut send = |c: Command| robot.command(&c);
            if src.poll(&state, &mut send) == Flow::Finished {
                finished = true;
            }
            if !finished && src.wants_frame() {
                src.give_frame(robot.camera_frame());
            }
        }
        robot.tick();
        if let Some(src) = source.as_deref_mut() {
            src.observe(robot.state());
        }
        let compute_ns = t0.elapsed().as_nanos() as u64;
        let overrun = paced && Instant::now() > deadline;
        if let Some(ring) = io.telemetry {
            ring.push(Sample {
                tick,
                state: *robot.state(),
                compute_ns,
                overrun,
            });
        }
        stats.ticks.fetch_add(1, Ordering::Relaxed);
        stats.last_compute_ns.store(compute_ns, Ordering::Relaxed);
        stats
            .max_compute_ns
            .fetch_max(compute_ns, Ordering::Relaxed);
        stats
            .total_compute_ns
            .fetch_add(compute_ns, Ordering::Relaxed);
        if overrun {
            stats.overruns.fetch_add(1, Ordering::Relaxed);
        }
        tick += 1;
        if finished {
            break;
        }
        if paced {
            // The spin never takes more than a tenth of a fast-forward period.
            let spin = match cfg.pacing {
                Pacing::RealTime => Duration::from_micros(cfg.realtime.spin_us),
                _ => Duration::from_micros(cfg.realtime.spin_us).min(period / 10),
            };
            wait_until(deadline, spin);
            deadline += period;
            let now = Instant::now();
            if now > deadline + 10 * period {
                // Far behind (the machine was suspended): resynchronise instead of racing.
                deadline = now + period;
            }
        }
    }
    stats.report()
}

/// Sleeps most of the way, then spins the last `spin`: a thread sleep wakes up late by the
/// timer slack and the scheduler's latency, which would cost the deadline.
fn wait_until(deadline: Instant, spin: Duration) {
    loop {
        let now = Instant::now();
        if now >= deadline {
            return;
        }
        let left = deadline - now;
        if left > spin {
            std::thread::sleep(left - spin);
        } else {
            std::hint::spin_loop();
        }
    }
}

//! The live session: one loop on its own thread, paced, for the session's whole life; a
//! monitor thread drains it; robot jobs swap its in-loop source.
//!
//! HTTP handlers never touch the tick: commands go in through the lock-free queue, sources
//! through the loop's [`SourceSwitch`](robot_bridge::SourceSwitch), state comes out through
//! the bounded ring. A source swap does not pause the loop. Only *cell surgery* does — loading
//! another task variant, moving a fixture, reading ground truth for a success check
//! ([`Session::with_cell`]): the loop hands the cell back between two ticks, the work is done,
//! and a new loop starts on the same cell; it is refused while a job drives the robot.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use crossbeam_queue::ArrayQueue;
use robot_bridge::{
    CellConfig, CellEvent, CellHandle, Command, LoopConfig, LoopReport, Pacing, SimCell,
    SourceControl,
};

use super::common::{Session, lock};
use super::jobs::{JobEnd, JobError, JobInfo, JobSpec, Jobs};
use super::taps::{LoopStatus, Taps};

/// Capacity of the telemetry ring between the loop and the monitor, samples.
const TELEMETRY_CAPACITY: usize = 8192;

/// The loop now running and the ends of its queues (replaced by cell surgery).
#[derive(Debug)]
pub(super) struct LiveLoop {
    handle: CellHandle,
    control: SourceControl,
    events: Arc<ArrayQueue<CellEvent>>,
    cfg: LoopConfig,
    /// Ticks of the loops this session ran before the current one.
    earlier_ticks: u64,
    earlier_overruns: u64,
}

impl LiveLoop {
    fn spawn(cell: SimCell, cfg: LoopConfig) -> robot_bridge::Result<Self> {
        let events = cell.events();
        let (handle, control) = CellHandle::spawn_live(cell, cfg, TELEMETRY_CAPACITY)?;
        Ok(LiveLoop {
            handle,
            control,
            events,
            cfg,
            earlier_ticks: 0,
            earlier_overruns: 0,
        })
    }

    /// Stops the loop, gives `f` the cell, and starts a new loop on what `f` returns.
    fn surgery<T>(&mut self, f: impl FnOnce(SimCell) -> (SimCell, T)) -> Result<T, JobError> {
        if let Some(id) = self.control.active() {
            return Err(JobError::Busy(id));
        }
        let before = self.handle.stats.report();
        let cell = self
            .handle
            .stop_and_take::<SimCell>()
            .ok_or(JobError::LoopStopped)?;
        let (cell, out) = f(cell);
        let mut next = LiveLoop::spawn(cell, self.cfg).map_err(|_| JobError::LoopStopped)?;
        next.earlier_ticks = self.earlier_ticks + before.ticks;
        next.earlier_overruns = self.earlier_overruns + before.overruns;
        *self = next;
        Ok(out)
    }

    fn report(&self) -> LoopReport {
        let mut r = self.handle.stats.report();
        r.ticks += self.earlier_ticks;
        r.overruns += self.earlier_overruns;
        r
    }
}

/// A session whose cell runs on a loop thread of its own.
#[derive(Debug)]
pub struct Live {
    pub(super) inner: Arc<Mutex<LiveLoop>>,
    pub(super) jobs: Arc<Mutex<Jobs>>,
    stop_monitor: Arc<AtomicBool>,
    monitor: Mutex<Option<JoinHandle<()>>>,
}

impl Session<Live> {
    /// Builds the cell (errors name the scene or parameter) and starts its loop and monitor.
    pub fn live(config: CellConfig, pacing: Pacing) -> robot_bridge::Result<Self> {
        Self::live_on(SimCell::new(config)?, pacing)
    }

    /// Starts the loop and the monitor on a cell already staged (a task variant's episode).
    pub fn live_on(cell: SimCell, pacing: Pacing) -> robot_bridge::Result<Self> {
        let scene = cell.config().scene.clone();
        let cfg = LoopConfig {
            pacing,
            ..LoopConfig::default()
        };
        let inner = Arc::new(Mutex::new(LiveLoop::spawn(cell, cfg)?));
        let taps = Arc::new(Mutex::new(Taps::default()));
        let jobs = Arc::new(Mutex::new(Jobs::default()));
        let stop_monitor = Arc::new(AtomicBool::new(false));
        let monitor = {
            let (inner, taps, jobs, stop) = (
                Arc::clone(&inner),
                Arc::clone(&taps),
                Arc::clone(&jobs),
                Arc::clone(&stop_monitor),
            );
            std::thread::Builder::new()
                .name("cell-monitor".into())
                .spawn(move || monitor(&inner, &taps, &jobs, &stop))
                .map_err(|_| robot_bridge::Error::LoopStopped)?
        };
        Ok(Session {
            mode: Live {
                inner,
                jobs,
                stop_monitor,
                monitor: Mutex::new(Some(monitor)),
            },
            taps,
            scene: Mutex::new(scene),
        })
    }

    /// Validates and queues a command.
    pub fn send(&self, command: Command) -> robot_bridge::Result<()> {
        lock(&self.mode.inner).handle.send(command)
    }

    /// Deadline accounting and telemetry counters.
    pub fn loop_status(&self) -> LoopStatus {
        let l = lock(&self.mode.inner);
        LoopStatus {
            running: l.handle.is_running(),
            report: l.report(),
            telemetry_pushed: l.handle.telemetry.pushed(),
            telemetry_dropped: l.handle.telemetry.dropped(),
        }
    }

    /// Does `f` to the cell between two ticks (see the module documentation): refused with
    /// [`JobError::Busy`] while a job drives the robot.
    pub fn with_cell<T>(&self, f: impl FnOnce(&mut SimCell) -> T) -> Result<T, JobError> {
        self.refuse_while_a_job_runs()?;
        lock(&self.mode.inner).surgery(|mut cell| {
            let out = f(&mut cell);
            (cell, out)
        })
    }

    /// Replaces the cell with `cell` (another task variant, a new episode): the old one's
    /// loop ends and a new loop starts on it. Refused while a job runs.
    pub fn replace_cell(&self, cell: SimCell) -> Result<(), JobError> {
        self.refuse_while_a_job_runs()?;
        let scene = cell.config().scene.clone();
        lock(&self.mode.inner).surgery(|_old| (cell, ()))?;
        *lock(&self.scene) = scene;
        Ok(())
    }

    fn refuse_while_a_job_runs(&self) -> Result<(), JobError> {
        match lock(&self.mode.jobs).running() {
            Some(id) => Err(JobError::Busy(id)),
            None => Ok(()),
        }
    }

    /// Starts a robot job: its source replaces whatever drives the robot at the next
    /// supervisory poll. One at a time ([`JobError::Busy`] names the running one).
    pub fn start_job(&self, spec: JobSpec) -> Result<JobInfo, JobError> {
        let mut jobs = lock(&self.mode.jobs);
        if let Some(id) = jobs.running() {
            return Err(JobError::Busy(id));
        }
        let (id, source) = jobs.add(spec);
        if lock(&self.mode.inner).control.start(id, source).is_err() {
            jobs.forget(id);
            return Err(JobError::LoopStopped);
        }
        Ok(jobs.info(id).expect("just added"))
    }

    /// Asks the running job to stop: the robot holds, the job ends `cancelled`.
    pub fn cancel_job(&self, id: u64) -> Result<JobInfo, JobError> {
        let jobs = lock(&self.mode.jobs);
        let info = jobs.info(id).ok_or(JobError::NoSuchJob(id))?;
        if jobs.running() != Some(id) {
            return Err(JobError::NotRunning(id));
        }
        if !lock(&self.mode.inner).control.stop() {
            return Err(JobError::LoopStopped);
        }
        Ok(info)
    }

    /// A job's state.
    pub fn job(&self, id: u64) -> Option<JobInfo> {
        lock(&self.mode.jobs).info(id)
    }

    /// Every job's id, state and progress, oldest first, without its result or log.
    pub fn job_marks(&self) -> Vec<super::jobs::JobMark> {
        lock(&self.mode.jobs).marks()
    }

    /// Every job of this session, oldest first.
    pub fn jobs(&self) -> Vec<JobInfo> {
        lock(&self.mode.jobs).all()
    }

    /// Blocks until job `id` has ended (or `timeout` passed); its final state.
    pub fn wait_job(&self, id: u64, timeout: Duration) -> Option<JobInfo> {
        let t0 = std::time::Instant::now();
        loop {
            let info = self.job(id)?;
            if info.state.is_final() || t0.elapsed() > timeout {
                return Some(info);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Stops the loop and the monitor (and closes a running recording).
    pub fn shutdown(&self) {
        lock(&self.mode.inner).handle.shutdown();
        self.mode.stop_monitor.store(true, Ordering::Relaxed);
        if let Some(m) = lock(&self.mode.monitor).take() {
            let _ = m.join();
        }
        if let Err(e) = self.stop_recording() {
            tracing::warn!("closing the recording at shutdown: {e}");
        }
    }
}

impl super::jobs::JobContext {
    /// Does `f` to the cell between two ticks (the job that ends has left the loop).
    pub fn with_cell<T>(&self, f: impl FnOnce(&mut SimCell) -> T) -> Result<T, JobError> {
        lock(&self.inner).surgery(|mut cell| {
            let out = f(&mut cell);
            (cell, out)
        })
    }
}

/// Drains telemetry and events into the taps; takes retired sources back and ends their jobs
/// (each job's end runs on a thread of its own: it may judge, write files, segment).
fn monitor(
    inner: &Arc<Mutex<LiveLoop>>,
    taps: &Arc<Mutex<Taps>>,
    jobs: &Arc<Mutex<Jobs>>,
    stop: &AtomicBool,
) {
    while !stop.load(Ordering::Relaxed) {
        let mut any = false;
        let (telemetry, events, retired) = {
            let mut l = lock(inner);
            let retired = l.control.retired();
            (
                Arc::clone(&l.handle.telemetry),
                Arc::clone(&l.events),
                retired,
            )
        };
        {
            let mut t = lock(taps);
            while let Some(sample) = telemetry.pop() {
                any = true;
                if let Err(e) = t.sample(&sample) {
                    t.note_recording_error(e);
                }
            }
            while let Some(e) = events.pop() {
                any = true;
                if let Err(err) = t.event(&e) {
                    t.note_recording_error(err);
                }
            }
        }
        if let Some(r) = retired {
            any = true;
            let end = lock(jobs).take_end(r.id);
            if let Some(on_end) = end {
                let ctx = super::jobs::JobContext {
                    inner: Arc::clone(inner),
                    taps: Arc::clone(taps),
                };
                let jobs = Arc::clone(jobs);
                let id = r.id;
                let why = r.why;
                let source = r.source.into_any();
                let _ = std::thread::Builder::new()
                    .name(format!("job-{id}-end"))
                    .spawn(move || {
                        let result = on_end(JobEnd { why, source }, &ctx);
                        lock(&jobs).finish(id, why, result);
                    });
            }
        }
        if !any {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        // The session's shutdown ran when it was asked for; a session dropped without it
        // still stops its threads.
        lock(&self.inner).handle.shutdown();
        self.stop_monitor.store(true, Ordering::Relaxed);
        if let Some(m) = lock(&self.monitor).take() {
            let _ = m.join();
        }
    }
}

//! Robot jobs on the live cell: a source that drives the robot (a scripted demonstration, the
//! executor, augmentation), its progress while it runs, and what it gives when it ends.
//!
//! One robot job at a time. A job is `running` from its start until its source leaves the
//! loop, `finishing` while its end runs (stopping its recording, judging, storing), then
//! `succeeded`, `failed` (its end said why) or `cancelled` (stopped from outside; the robot
//! holds). Progress is two atomics the source updates in the loop — no lock in the tick — and
//! a log of what it did (augmentation's probes and their verdicts, the executor's events),
//! appended by the job's monitor thread, never by the tick.

use std::any::Any;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};

use robot_bridge::{Command, Flow, LiveSource, Retirement, RobotState, SetpointSource};
use serde::Serialize;

use super::common::lock;
use super::live::LiveLoop;
use super::taps::{self, FinishedRecording, Taps};
use crate::recording::RecordingError;

/// Why a job could not be started, stopped or found.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum JobError {
    /// One job drives the robot at a time.
    #[error("job {0} is running: wait for it or cancel it first")]
    Busy(u64),
    #[error("no job {0}")]
    NoSuchJob(u64),
    #[error("job {0} is not running")]
    NotRunning(u64),
    #[error("the cell's loop has stopped")]
    LoopStopped,
}

/// How far a job is: `done` of `total` steps (nodes, program steps), updated in the loop.
#[derive(Debug, Default)]
pub struct JobProgress {
    done: AtomicU32,
    total: AtomicU32,
    log: Mutex<JobLog>,
}

/// The most log entries a job keeps (its first ones are dropped past it, and counted).
pub const JOB_LOG_MAX: usize = 400;

#[derive(Debug, Default)]
struct JobLog {
    entries: std::collections::VecDeque<serde_json::Value>,
    dropped: usize,
}

impl JobProgress {
    /// Sets the progress (lock-free; callable from the tick).
    pub fn set(&self, done: usize, total: usize) {
        self.done
            .store(done.min(u32::MAX as usize) as u32, Ordering::Relaxed);
        self.total
            .store(total.min(u32::MAX as usize) as u32, Ordering::Relaxed);
    }

    /// Appends log entries (from the job's monitor thread, not the tick: it locks).
    pub fn extend_log(&self, entries: Vec<serde_json::Value>) {
        let mut log = lock(&self.log);
        for e in entries {
            if log.entries.len() == JOB_LOG_MAX {
                log.entries.pop_front();
                log.dropped += 1;
            }
            log.entries.push_back(e);
        }
    }

    /// The log kept, and how many entries came before it.
    pub fn log(&self) -> (Vec<serde_json::Value>, usize) {
        let log = lock(&self.log);
        (log.entries.iter().cloned().collect(), log.dropped)
    }

    /// How many entries were ever logged.
    pub fn logged(&self) -> usize {
        let log = lock(&self.log);
        log.entries.len() + log.dropped
    }

    /// (done, total).
    pub fn get(&self) -> (u32, u32) {
        (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        )
    }
}

/// A source whose progress is read after each poll by `read` and published to `progress`,
/// ended after `max_secs` of robot time.
/// Reads a source's log entries from an index on.
pub type LogReader<S> = fn(&S, usize) -> Vec<serde_json::Value>;

pub struct Tracked<S> {
    /// The source that drives the robot.
    pub inner: S,
    progress: Arc<JobProgress>,
    read: fn(&S) -> (usize, usize),
    /// The source's log entries from the given index on (none when there are no new ones).
    read_log: Option<LogReader<S>>,
    logged: usize,
    max_secs: f64,
    started_secs: Option<f64>,
    /// Whether it was ended by `max_secs`.
    pub timed_out: bool,
}

impl<S> std::fmt::Debug for Tracked<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Tracked")
            .field("progress", &self.progress.get())
            .finish_non_exhaustive()
    }
}

impl<S> Tracked<S> {
    /// `inner`, its progress read by `read` (done, total), ended after `max_secs`.
    pub fn new(
        inner: S,
        progress: Arc<JobProgress>,
        read: fn(&S) -> (usize, usize),
        max_secs: f64,
    ) -> Self {
        Tracked {
            inner,
            progress,
            read,
            read_log: None,
            logged: 0,
            max_secs,
            started_secs: None,
            timed_out: false,
        }
    }

    /// With a log: `read` gives the source's entries from an index on, published to the job
    /// after each poll.
    pub fn with_log(mut self, read: LogReader<S>) -> Self {
        self.read_log = Some(read);
        self
    }
}

impl<S: SetpointSource> SetpointSource for Tracked<S> {
    fn poll(
        &mut self,
        state: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        let started = *self.started_secs.get_or_insert(state.time_secs);
        if state.time_secs - started > self.max_secs {
            self.timed_out = true;
            let _ = send(Command::Hold);
            return Flow::Finished;
        }
        let flow = self.inner.poll(state, send);
        let (done, total) = (self.read)(&self.inner);
        self.progress.set(done, total);
        if let Some(read) = self.read_log {
            let new = read(&self.inner, self.logged);
            if !new.is_empty() {
                self.logged += new.len();
                self.progress.extend_log(new);
            }
        }
        flow
    }

    fn observe(&mut self, state: &RobotState) {
        self.inner.observe(state);
    }

    fn wants_frame(&self) -> bool {
        self.inner.wants_frame()
    }

    fn give_frame(&mut self, frame: robot_bridge::Result<robot_bridge::CameraFrame>) {
        self.inner.give_frame(frame);
    }
}

/// What a job's end is given: why its source left, and the source (downcast it to read what
/// it learnt).
#[derive(Debug)]
pub struct JobEnd {
    pub why: Retirement,
    pub source: Box<dyn Any + Send>,
}

/// The session's side for a job's end: the cell between ticks, and the recording.
#[derive(Debug, Clone)]
pub struct JobContext {
    pub(super) inner: Arc<std::sync::Mutex<LiveLoop>>,
    pub(super) taps: Arc<std::sync::Mutex<Taps>>,
}

impl JobContext {
    /// Writes a log line into the running recording at robot time `time_secs`.
    pub fn write_log(
        &self,
        time_secs: f64,
        name: &str,
        message: String,
    ) -> Result<(), RecordingError> {
        lock(&self.taps).write_log(time_secs, name, message)
    }

    /// Stops the session's recording and closes the file.
    pub fn stop_recording(&self) -> Result<Option<FinishedRecording>, RecordingError> {
        let taken = lock(&self.taps).take_recording();
        taps::finish(taken)
    }
}

/// Why a job failed, with what it did all the same (an execution that failed is still
/// listed, with the correction it asked for).
#[derive(Debug, Clone)]
pub struct JobFailure {
    pub message: String,
    pub result: Option<serde_json::Value>,
}

impl JobFailure {
    /// A failure that still gave `result`.
    pub fn with_result(message: impl Into<String>, result: serde_json::Value) -> Self {
        JobFailure {
            message: message.into(),
            result: Some(result),
        }
    }
}

impl From<String> for JobFailure {
    fn from(message: String) -> Self {
        JobFailure {
            message,
            result: None,
        }
    }
}

impl From<&str> for JobFailure {
    fn from(message: &str) -> Self {
        message.to_string().into()
    }
}

/// What runs when a job's source has left the loop: its result (JSON) or why it failed.
pub type OnEnd =
    Box<dyn FnOnce(JobEnd, &JobContext) -> Result<serde_json::Value, JobFailure> + Send>;

/// A job to start.
pub struct JobSpec {
    /// What it is: `demonstration`, `execution`, `augmentation`.
    pub kind: &'static str,
    /// What it drives the robot with.
    pub source: Box<dyn LiveSource>,
    /// Where its source publishes its progress.
    pub progress: Arc<JobProgress>,
    pub on_end: OnEnd,
}

impl std::fmt::Debug for JobSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("JobSpec")
            .field("kind", &self.kind)
            .finish_non_exhaustive()
    }
}

/// Where a job stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobState {
    Running,
    Finishing,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobState {
    /// Whether it has ended.
    pub fn is_final(self) -> bool {
        matches!(
            self,
            JobState::Succeeded | JobState::Failed | JobState::Cancelled
        )
    }
}

/// What changes about a job as it runs (see [`Jobs::marks`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JobMark {
    pub id: u64,
    pub state: JobState,
    pub done: u32,
    pub logged: usize,
}

/// A job as the API shows it.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct JobInfo {
    pub id: u64,
    /// `demonstration`, `execution`, `augmentation`.
    #[schema(value_type = String)]
    pub kind: &'static str,
    pub state: JobState,
    /// Steps done of `total` (program steps, policy nodes).
    pub done: u32,
    pub total: u32,
    /// What it gave, once ended.
    #[schema(value_type = Option<Object>)]
    pub result: Option<serde_json::Value>,
    /// Why it failed.
    pub error: Option<String>,
    /// What it did so far, oldest first (augmentation: each probe and its verdict; execution:
    /// the executor's events), the last [`JOB_LOG_MAX`].
    #[schema(value_type = Vec<Object>)]
    pub log: Vec<serde_json::Value>,
    /// Log entries dropped before `log` (a long job).
    pub log_dropped: usize,
}

struct Entry {
    id: u64,
    kind: &'static str,
    state: JobState,
    progress: Arc<JobProgress>,
    on_end: Option<OnEnd>,
    result: Option<serde_json::Value>,
    error: Option<String>,
}

/// The session's jobs.
#[derive(Default)]
pub struct Jobs {
    entries: Vec<Entry>,
}

impl std::fmt::Debug for Jobs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Jobs")
            .field("count", &self.entries.len())
            .field("running", &self.running())
            .finish()
    }
}

impl Jobs {
    /// The job that drives the robot or is finishing, if any.
    pub fn running(&self) -> Option<u64> {
        self.entries
            .iter()
            .find(|e| !e.state.is_final())
            .map(|e| e.id)
    }

    pub(super) fn add(&mut self, spec: JobSpec) -> (u64, Box<dyn LiveSource>) {
        let id = self.entries.last().map_or(1, |e| e.id + 1);
        self.entries.push(Entry {
            id,
            kind: spec.kind,
            state: JobState::Running,
            progress: spec.progress,
            on_end: Some(spec.on_end),
            result: None,
            error: None,
        });
        (id, spec.source)
    }

    pub(super) fn forget(&mut self, id: u64) {
        self.entries.retain(|e| e.id != id);
    }

    /// Marks job `id` finishing and takes its end.
    pub(super) fn take_end(&mut self, id: u64) -> Option<OnEnd> {
        let e = self.entries.iter_mut().find(|e| e.id == id)?;
        e.state = JobState::Finishing;
        e.on_end.take()
    }

    pub(super) fn finish(
        &mut self,
        id: u64,
        why: Retirement,
        result: Result<serde_json::Value, JobFailure>,
    ) {
        if let Some(e) = self.entries.iter_mut().find(|e| e.id == id) {
            match result {
                Ok(v) => {
                    e.state = if why == Retirement::Stopped {
                        JobState::Cancelled
                    } else {
                        JobState::Succeeded
                    };
                    e.result = Some(v);
                }
                Err(f) => {
                    e.state = if why == Retirement::Stopped {
                        JobState::Cancelled
                    } else {
                        JobState::Failed
                    };
                    e.error = Some(f.message);
                    e.result = f.result;
                }
            }
        }
    }

    pub(super) fn info(&self, id: u64) -> Option<JobInfo> {
        self.entries.iter().find(|e| e.id == id).map(|e| {
            let (done, total) = e.progress.get();
            let (log, log_dropped) = e.progress.log();
            JobInfo {
                id: e.id,
                kind: e.kind,
                state: e.state,
                done,
                total,
                result: e.result.clone(),
                error: e.error.clone(),
                log,
                log_dropped,
            }
        })
    }

    /// Each job's id, state, steps done and entries logged — what changes as it runs —
    /// without copying its result or log (the stream's feeders ask this many times a second).
    pub(super) fn marks(&self) -> Vec<JobMark> {
        self.entries
            .iter()
            .map(|e| JobMark {
                id: e.id,
                state: e.state,
                done: e.progress.get().0,
                logged: e.progress.logged(),
            })
            .collect()
    }

    pub(super) fn all(&self) -> Vec<JobInfo> {
        self.entries
            .iter()
            .filter_map(|e| self.info(e.id))
            .collect()
    }
}

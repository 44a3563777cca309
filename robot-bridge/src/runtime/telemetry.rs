//! Telemetry out of the 1 kHz tick: one fixed-size sample per tick into a bounded lock-free
//! ring that drops the oldest sample when its reader is slow, so no reader can delay the robot.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use crossbeam_queue::ArrayQueue;

use crate::robot::RobotState;

/// One tick's telemetry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Index of the tick since the loop started.
    pub tick: u64,
    /// The robot's state after sensing in this tick.
    pub state: RobotState,
    /// Time the tick's own work took (command intake, source, sense, control, physics), ns.
    pub compute_ns: u64,
    /// Whether this tick finished after its 1 ms deadline (real-time pacing only).
    pub overrun: bool,
}

/// A bounded ring of telemetry samples (single producer: the tick; any number of readers).
#[derive(Debug)]
pub struct TelemetryRing {
    queue: ArrayQueue<Sample>,
    dropped: AtomicU64,
    pushed: AtomicU64,
}

impl TelemetryRing {
    /// A ring that holds `capacity` samples.
    pub fn new(capacity: usize) -> Arc<Self> {
        Arc::new(TelemetryRing {
            queue: ArrayQueue::new(capacity.max(1)),
            dropped: AtomicU64::new(0),
            pushed: AtomicU64::new(0),
        })
    }

    /// Adds a sample; when full, the oldest is dropped. Never blocks, never allocates.
    pub fn push(&self, sample: Sample) {
        self.pushed.fetch_add(1, Ordering::Relaxed);
        if self.queue.force_push(sample).is_some() {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Takes the oldest sample, if any.
    pub fn pop(&self) -> Option<Sample> {
        self.queue.pop()
    }

    /// Samples dropped because the reader was slow.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Samples ever pushed.
    pub fn pushed(&self) -> u64 {
        self.pushed.load(Ordering::Relaxed)
    }

    /// Samples waiting.
    pub fn len(&self) -> usize {
        self.queue.len()
    }

    /// Whether no sample waits.
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }

    /// Capacity in samples.
    pub fn capacity(&self) -> usize {
        self.queue.capacity()
    }
}

//! A control loop on a thread of its own, and the ends of its queues: commands in through a
//! lock-free single-producer queue, telemetry out through the drop-oldest ring.

use std::any::Any;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use super::commands::{CommandProducer, command_queue};
use super::control_loop::{LoopConfig, LoopIo, LoopStats, Pacing, SetpointSource, run};
use super::realtime::prepare_thread;
use super::switch::{SourceControl, source_switch};
use super::telemetry::TelemetryRing;
use crate::error::{Error, Result};
use crate::robot::{Command, Robot};

/// A control loop running on its own thread, and the ends of its queues.
#[derive(Debug)]
pub struct CellHandle {
    commands: CommandProducer,
    /// Telemetry out of the loop.
    pub telemetry: Arc<TelemetryRing>,
    /// Deadline accounting.
    pub stats: Arc<LoopStats>,
    shutdown: Arc<AtomicBool>,
    /// The loop's thread; it hands the robot back when it ends.
    thread: Option<JoinHandle<Box<dyn Any + Send>>>,
}

impl CellHandle {
    /// Moves `robot` onto a new thread and runs the loop there.
    pub fn spawn<R: Robot + Send + 'static>(
        mut robot: R,
        mut source: Option<Box<dyn SetpointSource + Send>>,
        cfg: LoopConfig,
        telemetry_capacity: usize,
    ) -> Result<Self> {
        let (producer, mut consumer) = command_queue();
        let telemetry = TelemetryRing::new(telemetry_capacity);
        let stats = Arc::new(LoopStats::default());
        let shutdown = Arc::new(AtomicBool::new(false));
        let (t, s, d) = (
            Arc::clone(&telemetry),
            Arc::clone(&stats),
            Arc::clone(&shutdown),
        );
        let thread = std::thread::Builder::new()
            .name("control-1khz".into())
            .spawn(move || {
                // Real time only: a fast-forward loop (a demo watched at ×N, tests) must not
                // take a core at real-time priority from everything else.
                if cfg.pacing == Pacing::RealTime {
                    let grant = prepare_thread(&cfg.realtime);
                    tracing::info!(?grant, "control loop: real-time measures");
                }
                let io = LoopIo {
                    commands: Some(&mut consumer),
                    telemetry: Some(&t),
                    stats: Some(&s),
                    shutdown: Some(&d),
                    ..LoopIo::default()
                };
                run(&mut robot, source.as_deref_mut(), &cfg, io);
                drop(source);
                Box::new(robot) as Box<dyn Any + Send>
            })
            .map_err(|_| Error::LoopStopped)?;
        Ok(CellHandle {
            commands: producer,
            telemetry,
            stats,
            shutdown,
            thread: Some(thread),
        })
    }

    /// Moves `robot` onto a new thread and runs the loop there for as long as the handle
    /// lives, its in-loop source swapped through the returned [`SourceControl`] (see
    /// [`super::switch`]): a live cell.
    pub fn spawn_live<R: Robot + Send + 'static>(
        robot: R,
        cfg: LoopConfig,
        telemetry_capacity: usize,
    ) -> Result<(Self, SourceControl)> {
        let (switch, control) = source_switch(cfg.supervisory_period_ticks);
        let handle = Self::spawn(robot, Some(Box::new(switch)), cfg, telemetry_capacity)?;
        Ok((handle, control))
    }

    /// Validates and queues a command for the next tick.
    pub fn send(&mut self, command: Command) -> Result<()> {
        command.validate()?;
        if self.thread.as_ref().is_none_or(|t| t.is_finished()) {
            return Err(Error::LoopStopped);
        }
        self.commands.push(command).map_err(|_| Error::QueueFull)
    }

    /// Whether the loop thread still runs.
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Ends the loop and hands the robot back, as it was at its last tick (None when the
    /// loop already ended, or `R` is not the robot's type). For what must be done to a
    /// simulated cell between ticks — staging another episode, moving a fixture, reading
    /// ground truth for a success check — after which a new loop is spawned on it.
    pub fn stop_and_take<R: 'static>(&mut self) -> Option<R> {
        self.shutdown.store(true, Ordering::Relaxed);
        let robot = self.thread.take()?.join().ok()?;
        robot.downcast::<R>().ok().map(|r| *r)
    }

    /// Asks the loop to end and waits for it.
    pub fn shutdown(&mut self) {
        self.shutdown.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for CellHandle {
    fn drop(&mut self) {
        self.shutdown();
    }
}

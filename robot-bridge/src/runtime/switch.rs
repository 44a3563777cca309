//! The live loop's in-loop source, swapped while the 1 kHz loop keeps running.
//!
//! A live cell runs one loop for its whole life; what drives it changes: nothing (hold), the
//! technician's guiding, a scripted demonstration, augmentation, the executor. The loop owns a
//! [`SourceSwitch`] as its source; the controller side ([`SourceControl`]) hands sources in and
//! gets them back — finished, replaced or stopped — through two lock-free SPSC queues, so a
//! swap neither locks, allocates nor frees on the loop's thread: a source's memory is freed by
//! whoever takes it back, outside the tick. A source that ends (finished or stopped) leaves the
//! robot in a hold.

use std::any::Any;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use rtrb::{Consumer, Producer, PushError, RingBuffer};

use super::control_loop::{Flow, SetpointSource};
use crate::error::Result;
use crate::robot::{Command, RobotState};

/// How many swaps may wait for the loop, and how many retired sources for their taker.
const QUEUE: usize = 8;

/// A source the live loop can run: any `SetpointSource` that can move to the loop's thread.
/// `into_any` lets whoever takes it back read its result (downcast to its own type).
pub trait LiveSource: SetpointSource + Send + 'static {
    /// The source as `Any`, to downcast to its type.
    fn into_any(self: Box<Self>) -> Box<dyn Any + Send>;
}

impl<T: SetpointSource + Send + 'static> LiveSource for T {
    fn into_any(self: Box<Self>) -> Box<dyn Any + Send> {
        self
    }
}

/// Why a source left the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Retirement {
    /// It said it was finished.
    Finished,
    /// Another source was started in its place.
    Replaced,
    /// It was stopped ([`SourceControl::stop`]); the robot holds.
    Stopped,
}

/// A source back from the loop.
pub struct Retired {
    /// The id it was started with.
    pub id: u64,
    /// Why it left.
    pub why: Retirement,
    /// The loop's tick count when it left.
    pub at_tick: u64,
    /// The source itself, with whatever it learnt.
    pub source: Box<dyn LiveSource>,
}

impl std::fmt::Debug for Retired {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Retired")
            .field("id", &self.id)
            .field("why", &self.why)
            .field("at_tick", &self.at_tick)
            .finish_non_exhaustive()
    }
}

enum Swap {
    Start(u64, Box<dyn LiveSource>),
    Stop,
}

/// The loop's side: the source the loop polls.
pub struct SourceSwitch {
    incoming: Consumer<Swap>,
    outgoing: Producer<Retired>,
    current: Option<(u64, Box<dyn LiveSource>)>,
    /// A retired source the taker's queue had no room for: handed back at the next poll.
    pending: Option<Retired>,
    active: Arc<AtomicU64>,
    polls: u64,
    period_ticks: u64,
}

impl std::fmt::Debug for SourceSwitch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SourceSwitch")
            .field("current", &self.current.as_ref().map(|c| c.0))
            .field("pending", &self.pending)
            .finish_non_exhaustive()
    }
}

/// The controller's side: start and stop sources, take them back.
pub struct SourceControl {
    incoming: Producer<Swap>,
    outgoing: Consumer<Retired>,
    active: Arc<AtomicU64>,
}

impl std::fmt::Debug for SourceControl {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SourceControl")
            .field("active", &self.active())
            .finish_non_exhaustive()
    }
}

/// A switch for a loop polled every `supervisory_period_ticks`, and its control.
pub fn source_switch(supervisory_period_ticks: u32) -> (SourceSwitch, SourceControl) {
    let (in_p, in_c) = RingBuffer::new(QUEUE);
    let (out_p, out_c) = RingBuffer::new(QUEUE);
    let active = Arc::new(AtomicU64::new(0));
    (
        SourceSwitch {
            incoming: in_c,
            outgoing: out_p,
            current: None,
            pending: None,
            active: Arc::clone(&active),
            polls: 0,
            period_ticks: u64::from(supervisory_period_ticks.max(1)),
        },
        SourceControl {
            incoming: in_p,
            outgoing: out_c,
            active,
        },
    )
}

impl SourceControl {
    /// Hands `source` to the loop under `id` (not 0); it replaces the running one at the
    /// loop's next poll (≤ 10 ms). Gives the source back when the queue is full.
    pub fn start(
        &mut self,
        id: u64,
        source: Box<dyn LiveSource>,
    ) -> Result<(), Box<dyn LiveSource>> {
        debug_assert!(id != 0, "id 0 means no source");
        self.incoming
            .push(Swap::Start(id, source))
            .map_err(|PushError::Full(s)| match s {
                Swap::Start(_, s) => s,
                Swap::Stop => unreachable!("pushed a start"),
            })
    }

    /// Asks the loop to stop the running source and hold. False when the queue is full.
    pub fn stop(&mut self) -> bool {
        self.incoming.push(Swap::Stop).is_ok()
    }

    /// The id of the source the loop runs now (None: it holds).
    pub fn active(&self) -> Option<u64> {
        match self.active.load(Ordering::Acquire) {
            0 => None,
            id => Some(id),
        }
    }

    /// A source that left the loop, if any (its memory is freed here, outside the tick).
    pub fn retired(&mut self) -> Option<Retired> {
        self.outgoing.pop().ok()
    }
}

impl SourceSwitch {
    fn retire(&mut self, id: u64, source: Box<dyn LiveSource>, why: Retirement) {
        let r = Retired {
            id,
            why,
            at_tick: self.polls * self.period_ticks,
            source,
        };
        if let Err(PushError::Full(r)) = self.outgoing.push(r) {
            self.pending = Some(r);
        }
    }
}

impl SetpointSource for SourceSwitch {
    fn poll(&mut self, state: &RobotState, send: &mut dyn FnMut(Command) -> Result<()>) -> Flow {
        self.polls += 1;
        if let Some(r) = self.pending.take()
            && let Err(PushError::Full(r)) = self.outgoing.push(r)
        {
            // The taker is behind: keep it, swap nothing and run nothing until it catches up
            // (the robot keeps its last setpoint or holds).
            self.pending = Some(r);
            return Flow::Continue;
        }
        if let Ok(swap) = self.incoming.pop() {
            let old = self.current.take();
            match swap {
                Swap::Start(id, source) => {
                    self.current = Some((id, source));
                    self.active.store(id, Ordering::Release);
                    if let Some((old_id, old)) = old {
                        self.retire(old_id, old, Retirement::Replaced);
                    }
                }
                Swap::Stop => {
                    self.active.store(0, Ordering::Release);
                    let _ = send(Command::Hold);
                    if let Some((old_id, old)) = old {
                        self.retire(old_id, old, Retirement::Stopped);
                    }
                }
            }
            if self.pending.is_some() {
                return Flow::Continue;
            }
        }
        if let Some((_, source)) = self.current.as_mut()
            && source.poll(state, send) == Flow::Finished
            && let Some((id, source)) = self.current.take()
        {
            self.active.store(0, Ordering::Release);
            let _ = send(Command::Hold);
            self.retire(id, source, Retirement::Finished);
        }
        // The live loop runs on whatever its sources do.
        Flow::Continue
    }

    fn observe(&mut self, state: &RobotState) {
        if let Some((_, source)) = self.current.as_mut() {
            source.observe(state);
        }
    }

    fn wants_frame(&self) -> bool {
        self.current.as_ref().is_some_and(|(_, s)| s.wants_frame())
    }

    fn give_frame(&mut self, frame: crate::Result<crate::CameraFrame>) {
        if let Some((_, source)) = self.current.as_mut() {
            source.give_frame(frame);
        }
    }
}

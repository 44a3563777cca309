//! A session: one simulated cell and the loop that runs it, the same type for the headless CLI
//! and for the live server.
//!
//! - [`Session<Headless>`](Headless): free-running on the caller's thread, in lockstep with an
//!   in-loop source, deterministic and faster than real time. The loop runs in stretches and
//!   its telemetry is drained between them, so nothing is dropped: simulated time advances
//!   only as fast as the recording keeps up. Between runs the cell is the caller's, for
//!   staging an episode and for the success check.
//! - [`Session<Live>`](Live): the loop on a thread of its own, paced to the wall clock, and a
//!   monitor thread that drains its drop-oldest telemetry ring. Commands go in through the
//!   loop's lock-free queue; a slow reader never delays the robot. Robot jobs (`jobs.rs`: a
//!   scripted demonstration, the executor) swap the loop's in-loop source while it runs.
//!
//! Both keep the same taps on the cell — the latest sample, the recent events, the recording
//! in progress — so that what a headless run records is what the live cell records.

mod common;
mod headless;
mod jobs;
mod live;
mod taps;

pub use common::Session;
pub use headless::Headless;
pub use jobs::{
    JobContext, JobEnd, JobError, JobFailure, JobInfo, JobMark, JobProgress, JobSpec, JobState,
    OnEnd, Tracked,
};
pub use live::Live;
pub use taps::{FinishedRecording, LoopStatus};

//! The 1 kHz loop that runs a robot: in-loop setpoint sources polled at the supervisory rate,
//! commands in through a lock-free queue, telemetry and events out through bounded rings,
//! pacing to the wall clock or free-running headless.

mod cell_handle;
mod commands;
mod control_loop;
mod events;
mod realtime;
mod switch;
mod telemetry;

pub use cell_handle::CellHandle;
pub use commands::{COMMAND_QUEUE_CAPACITY, CommandConsumer, CommandProducer, command_queue};
pub use control_loop::{
    Flow, LoopConfig, LoopIo, LoopReport, LoopStats, Pacing, SetpointSource, run,
};
pub use events::{CellEvent, CellEventKind};
pub use realtime::{
    LatenessHistogram, LatenessSummary, RealTimeGrant, RealTimeOptions, prepare_thread,
    unlock_memory,
};
pub use switch::{LiveSource, Retired, Retirement, SourceControl, SourceSwitch, source_switch};
pub use telemetry::{Sample, TelemetryRing};

//! Teaching from one demonstration, with the I/O around the teaching core: a task's scripted
//! demonstration recorded (`demonstrate`), a recording segmented into the report people and
//! programs read (`segment`), and the policy augmented by the robot in the cell (`augment`).

mod augment;
mod demonstrate;
mod segment;

pub use augment::{MAX_AUGMENT_SECS, TeachReport, load_demonstration, read_demonstration, teach};
pub use demonstrate::{DemoOptions, DemoSummary, MAX_DEMO_SECS, record_demo};
pub use segment::{SegmentReport, segment_recording};

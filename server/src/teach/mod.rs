//! Teaching from one demonstration, with the I/O around the teaching core: a task's scripted
//! demonstration recorded (`demonstrate`), a recording segmented into the report people and
//! programs read (`segment`), the policy augmented by the robot in the cell (`augment`), and a
//! technician's correction folded in with the reference image of its scene (`correct`).

mod augment;
mod correct;
mod demonstrate;
mod segment;

pub use augment::{MAX_AUGMENT_SECS, TeachReport, load_demonstration, read_demonstration, teach};
pub use correct::{CorrectError, Corrected, correct_in_scene, failed_scene};
pub use demonstrate::{DemoOptions, DemoSummary, MAX_DEMO_SECS, record_demo};
pub use segment::{SegmentReport, segment_recording};

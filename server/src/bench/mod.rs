//! `studio bench`: timings measured side by side in one run, medians reported (never asserted
//! in tests).

mod align;
mod control;
mod pacing;
mod render;
mod stats;
mod stream;
mod tvd;

pub use align::{AlignBench, align_bench};
pub use control::{ControlBench, control};
pub use pacing::{PacingBench, PacingRun, pacing};
pub use render::{RenderBench, render};
pub use stream::{StreamBench, StreamPhase, WINDOW_SECS as STREAM_WINDOW_SECS, stream};
pub use tvd::{TvdBench, demonstration_60s, tvd};

//! `studio bench`: timings measured side by side in one run, medians reported (never asserted
//! in tests).

mod control;
mod stats;
mod tvd;

pub use control::{ControlBench, control};
pub use tvd::{TvdBench, demonstration_60s, tvd};

//! The paper's parameter tables, written once: Table I (the compliant controller's gains and
//! limits, the primitives' event thresholds) and the profiles of Table V.
//!
//! Both `lfd` (whose primitives ask for a stiffness profile and a wrench limit) and
//! `robot-bridge` (whose controller applies them) read these; neither depends on the other, so
//! the numbers live in this crate of plain data. Nothing here does I/O.

mod error;
mod gains;
mod profile;
mod thresholds;
mod workspace;

pub use error::{Error, Result};
pub use gains::{AXES, Gains};
pub use profile::{PROFILES, Profile, profile};
pub use thresholds::Thresholds;
pub use workspace::{REACH_MAX_M, REACH_MIN_M, outside_reach};

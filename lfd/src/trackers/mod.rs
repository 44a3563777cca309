//! The online trackers of the primitives' constraint models (paper Sec. V-B): a particle
//! filter over a prismatic joint's direction, an EKF over a revolute joint's screw
//! parameters. Configuration apart from state; seeded, no clock, no I/O.

mod prismatic;
mod revolute;

pub use prismatic::{PrismaticConfig, PrismaticTracker};
pub use revolute::{RevoluteConfig, RevoluteTracker};

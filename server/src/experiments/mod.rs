//! Experiments of the paper reproduced in the simulated cell; each is a library function (the
//! tests assert on it) with a CLI front (`studio experiment …`) that also plots it.

pub mod alignment;
pub mod contact_force;

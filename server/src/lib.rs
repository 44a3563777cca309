//! EC Studio's server side, by layer: the command line (`cli`), the HTTP app (`http`), the
//! cell and its loop (`session`), the in-loop sources (`drive`), tasks as data (`tasks`),
//! teaching (`teach`), evaluation (`eval`), recordings (`recording`), and the benchmarks,
//! experiments and plots people look at.

pub mod bench;
pub mod cli;
pub mod drive;
pub mod eval;
pub mod experiments;
pub mod http;
pub mod paths;
pub mod plot;
pub mod recording;
pub mod session;
pub mod snapshot;
pub mod store;
pub mod stream;
pub mod studio;
pub mod tasks;
pub mod teach;
pub mod vision;

//! EC Studio's server side: the HTTP app, recordings, benchmarks and experiments.

pub mod api_error;
pub mod app;
pub mod bench;
pub mod cell_service;
pub mod demo;
pub mod eval;
pub mod execution;
pub mod experiments;
pub mod paths;
pub mod plot;
pub mod primitive_source;
pub mod record;
pub mod recording;
pub mod runner;
pub mod segment;
pub mod sources;
pub mod tasks;
pub mod teach;

//! Tasks as data (`assets/tasks/<task>/task.toml`): the scene of each variant, the initial
//! conditions and their perturbations, the parameter profile, the success predicate evaluated
//! on simulator ground truth (never shown to the policy), and a scripted demonstration.
//!
//! Tasks load from `assets/tasks` by default or any folder given with `--tasks-dir`; a new task
//! or variant is a new folder or table, no code. Errors name the file, line and field.

pub mod demonstrator;
pub mod file;
pub mod success;

pub use file::{Task, TaskError, Variant, load_task, load_tasks};

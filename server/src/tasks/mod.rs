//! Tasks as data (`assets/tasks/<task>/task.toml`): the scene of each variant, the initial
//! conditions and their perturbations, the parameter profile, the success predicate evaluated
//! on simulator ground truth (never shown to the policy), and a scripted demonstration.
//!
//! Tasks load from `assets/tasks` by default or any folder given with `--tasks-dir`; a new task
//! or variant is a new folder or table, no code. Errors name the file, line and field.
//!
//! - `file`: the format and its loader; `script`: the scripted demonstration's steps;
//!   `style`: how a person plays them (rests, speeds, ramps, hesitations, overshoots, tremor);
//! - `success`: the ground-truth success stages; `generate`: the task families' scenes;
//! - `episode`: a variant's cell staged for an episode, with the seeded perturbations.

pub mod coffee;
mod episode;
mod file;
pub mod fmb;
pub mod generate;
pub mod latch;
pub mod lock;
pub mod one_leg;
mod script;
pub mod stickers;
mod style;
mod success;

pub use episode::{
    START_DRAWS, Sensor, TARE_WINDOW_SECS, perturb_fixtures, perturbed_start, perturbed_task_cell,
    rest_joints, shift_fixtures, task_cell, task_cell_at,
};
pub use file::{
    Demo, FixtureOffset, Grasped, Initial, JointRest, ScriptedCorrection, StartPose, Task,
    TaskError, TaskFile, Variant, find_task, load_task, load_tasks,
};
pub use script::{Step, TurnAxis, resolve_fixture_moves};
pub use style::{Hesitation, STYLE_PRESETS, Span, Style, StyleRanges, parse_span};
pub use success::{Axis, SuccessStage};

//! The simulated cell: a Panda in MuJoCo behind the [`Robot`](crate::Robot) trait — built
//! from a scene (`cell`, `scene`), staged for an episode (`staging`), sensing like the real
//! arm (`sensing`, its F/T sensor's noise, offset, drift and tare in `ft_sensor`), ticked at 1 kHz (`tick`), with ground truth for success checks only
//! (`ground_truth`) and the simulated person's hand for kinesthetic teaching
//! (`teaching_hand`). Only this module touches MuJoCo.

mod camera;
mod cell;
mod ft_sensor;
mod ground_truth;
mod scene;
mod sensing;
mod staging;
mod teaching_hand;
mod tick;

pub use camera::{PoseTap, Viewer, WRIST_CAMERA};
pub use cell::{CellConfig, EVENT_QUEUE_CAPACITY, HOME_Q, SimCell, SimFault};
pub(crate) use ft_sensor::check_tare_window;
pub use ft_sensor::{MAX_TARE_WINDOW_SECS, SensorModel};
pub use scene::{CellLayout, SceneNames, inspect_scene, load_scene};
pub use teaching_hand::HandSpring;

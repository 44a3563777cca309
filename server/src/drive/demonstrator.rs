//! Scripted demonstrations: a small program per task, executed through the simulated
//! kinesthetic teaching hand, behaving like a skilled person — smooth moves, no more force than
//! the task needs, and a slight seeded hand tremor. The result is an ordinary recording.
//!
//! The person's hand pose is the *nominal* pose the program moves, plus a pressing offset
//! along `press_dir` (force / hand stiffness, so the spring presses with that force), plus
//! tremor. The person feels what the robot feels: the wrench at the wrist and where the hand
//! went — never the simulator's ground truth.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robot_bridge::{Command, Flow, RobotState, SetpointSource};

use crate::tasks::{Step, TurnAxis};

fn smooth(a: f64) -> f64 {
    let a = a.clamp(0.0, 1.0);
    a * a * a * (10.0 + a * (-15.0 + 6.0 * a)) // minimum-jerk profile
}

fn turn(axis: TurnAxis, pose: &Isometry3<f64>, rad: f64) -> Isometry3<f64> {
    let (r, local) = match axis {
        TurnAxis::ToolZ => (Vector3::z(), true),
        TurnAxis::BaseX => (Vector3::x(), false),
        TurnAxis::BaseY => (Vector3::y(), false),
        TurnAxis::BaseZ => (Vector3::z(), false),
    };
    let q = UnitQuaternion::from_scaled_axis(r * rad);
    let rotation = if local {
        pose.rotation * q
    } else {
        q * pose.rotation
    };
    Isometry3::from_parts(pose.translation, rotation)
}

/// Where a running step is.
#[derive(Debug, Clone, Copy)]
struct Running {
    started_secs: f64,
    from: Isometry3<f64>,
    /// For contact steps: the TCP position when the step began.
    tcp_start: Vector3<f64>,
}

/// Runs a program as a [`SetpointSource`] of `Guide` commands.
#[derive(Debug)]
pub struct Demonstrator {
    steps: Vec<Step>,
    index: usize,
    running: Option<Running>,
    nominal: Option<Isometry3<f64>>,
    press_dir: Vector3<f64>,
    press_n: f64,
    release_from_n: f64,
    /// Leaning force, N (base frame, or the hand's frame when `lean_in_tool`).
    lean: Vector3<f64>,
    lean_in_tool: bool,
    /// The leaning force when a `Lean` step began.
    lean_from: Vector3<f64>,
    hand_stiffness_n_per_m: f64,
    jitter_m: f64,
    tremor: Vector3<f64>,
    rng: ChaCha8Rng,
    last_time: f64,
    /// Why the program ended early, if it did (a contact never found, …).
    pub problem: Option<String>,
}

impl Demonstrator {
    /// A person executing `steps`, pulling the arm through a spring of `hand_stiffness_n_per_m`,
    /// with tremor of σ `jitter_m` drawn from `seed`.
    pub fn new(steps: Vec<Step>, hand_stiffness_n_per_m: f64, jitter_m: f64, seed: u64) -> Self {
        Demonstrator {
            steps,
            index: 0,
            running: None,
            nominal: None,
            press_dir: Vector3::zeros(),
            press_n: 0.0,
            release_from_n: 0.0,
            lean: Vector3::zeros(),
            lean_in_tool: false,
            lean_from: Vector3::zeros(),
            hand_stiffness_n_per_m,
            jitter_m,
            tremor: Vector3::zeros(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            last_time: 0.0,
            problem: None,
        }
    }

    fn hand(&self, nominal: &Isometry3<f64>) -> Isometry3<f64> {
        let lean = if self.lean_in_tool {
            nominal.rotation * self.lean
        } else {
            self.lean
        };
        let offset =
            (self.press_dir * self.press_n + lean) / self.hand_stiffness_n_per_m + self.tremor;
        Translation3::from(offset) * nominal
    }

    /// The force the environment pushes back with, along `dir` (N, positive = resisting).
    fn resisting_n(state: &RobotState, dir: &Vector3<f64>) -> f64 {
        let f = Vector3::new(
            state.wrench_base[0],
            state.wrench_base[1],
            state.wrench_base[2],
        );
        -f.dot(dir)
    }

    fn tcp(state: &RobotState) -> Vector3<f64> {
        state.base_from_ee.translation.vector
    }

    /// Whether the hand gave way along the press direction by `free_m` since `run` began; if so
    /// the nominal pose stops where the arm is (the person stops the motion).
    fn gave_way(
        &self,
        state: &RobotState,
        run: &Running,
        free_m: f64,
        nominal: &mut Isometry3<f64>,
    ) -> bool {
        let moved = (Self::tcp(state) - run.tcp_start).dot(&self.press_dir);
        let free = self.press_dir.norm() > 0.0 && moved >= free_m;
        if free {
            *nominal =
                Isometry3::from_parts(Translation3::from(Self::tcp(state)), nominal.rotation);
        }
        free
    }

    /// Advances the program; returns false when it has ended.
    fn advance(
        &mut self,
        state: &RobotState,
        nominal: &mut Isometry3<f64>,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> bool {
        let now = state.time_secs;
        let Some(step) = self.steps.get(self.index).cloned() else {
            return false;
        };
        let run = *self.running.get_or_insert(Running {
            started_secs: now,
            from: *nominal,
            tcp_start: Self::tcp(state),
        });
        let t = now - run.started_secs;
        let done = match step {
            Step::Move { by_m, secs } => {
                let d = Vector3::from(by_m) * smooth(t / secs);
                *nominal = Translation3::from(d) * run.from;
                t >= secs
            }
            Step::Turn { axis, deg, secs } => {
                *nominal = turn(axis, &run.from, deg.to_radians() * smooth(t / secs));
                t >= secs
            }
            Step::Gripper { g, secs } => {
                if t == 0.0 {
                    let _ = send(Command::Gripper { g });
                }
                t >= secs
            }
            Step::Wait { secs } => t >= secs,
            Step::PushUntilContact {
                dir,
                speed_m_s,
                force_n,
                max_m,
            } => {
                let dir = Vector3::from(dir).normalize();
                if t == 0.0 {
                    // Move from where the arm is, without pressing ahead: the person presses
                    // once the contact is felt.
                    self.press_n = 0.0;
                    let from = Isometry3::from_parts(
                        Translation3::from(Self::tcp(state)),
                        run.from.rotation,
                    );
                    if let Some(r) = self.running.as_mut() {
                        r.from = from;
                    }
                }
                let from = self.running.map_or(run.from, |r| r.from);
                let travelled = (speed_m_s * t).min(max_m);
                *nominal = Translation3::from(dir * travelled) * from;
                if Self::resisting_n(state, &dir) >= force_n {
                    // Contact: from here on, hold the arm where it is and press with force_n.
                    *nominal = Isometry3::from_parts(
                        Translation3::from(Self::tcp(state)),
                        nominal.rotation,
                    );
                    self.press_dir = dir;
                    self.press_n = force_n;
                    true
                } else if travelled >= max_m && t > max_m / speed_m_s + 1.0 {
                    self.problem = Some(format!("no contact along {dir:?} within {max_m} m"));
                    true
                } else {
                    false
                }
            }
            Step::TurnUntilFree {
                axis,
                speed_deg_s,
                max_deg,
                free_m,
            } => {
                let angle = (speed_deg_s * t).min(max_deg).to_radians();
                *nominal = turn(axis, &run.from, angle);
                if self.gave_way(state, &run, free_m, nominal) {
                    true
                } else if angle >= max_deg.to_radians() && t > max_deg / speed_deg_s + 1.0 {
                    self.problem = Some(format!("still blocked after turning {max_deg}°"));
                    true
                } else {
                    false
                }
            }
            Step::MoveUntilFree {
                by_m,
                speed_m_s,
                free_m,
            } => {
                let total = Vector3::from(by_m);
                let len = total.norm();
                let travelled = (speed_m_s * t).min(len);
                *nominal = Translation3::from(total * (travelled / len)) * run.from;
                if self.gave_way(state, &run, free_m, nominal) {
                    true
                } else if travelled >= len && t > len / speed_m_s + 1.0 {
                    self.problem = Some(format!("did not give way within {len} m"));
                    true
                } else {
                    false
                }
            }
            Step::Lean {
                dir,
                force_n,
                secs,
                in_tool_frame,
            } => {
                if t == 0.0 {
                    self.lean_from = if in_tool_frame == self.lean_in_tool {
                        self.lean
                    } else if in_tool_frame {
                        nominal.rotation.inverse() * self.lean
                    } else {
                        nominal.rotation * self.lean
                    };
                    self.lean_in_tool = in_tool_frame;
                }
                let to = Vector3::from(dir).normalize() * force_n;
                self.lean = self.lean_from.lerp(&to, smooth(t / secs));
                t >= secs
            }
            Step::Release { secs } => {
                if t == 0.0 {
                    self.release_from_n = self.press_n;
                }
                self.press_n = self.release_from_n * (1.0 - smooth(t / secs));
                t >= secs
            }
        };
        if done {
            self.index += 1;
            self.running = None;
        }
        true
    }
}

impl SetpointSource for Demonstrator {
    fn poll(
        &mut self,
        state: &RobotState,
        send: &mut dyn FnMut(Command) -> robot_bridge::Result<()>,
    ) -> Flow {
        let mut nominal = *self.nominal.get_or_insert(state.base_from_ee);
        // Tremor: a slow random walk pulled back to zero (a person's hand drifts a little).
        let dt = (state.time_secs - self.last_time).clamp(0.0, 0.1);
        self.last_time = state.time_secs;
        if self.jitter_m > 0.0 && dt > 0.0 {
            let tau = 0.3;
            let k = (dt / tau).min(1.0);
            let kick = Vector3::new(
                self.rng.random::<f64>() - 0.5,
                self.rng.random::<f64>() - 0.5,
                self.rng.random::<f64>() - 0.5,
            );
            self.tremor = self.tremor * (1.0 - k) + kick * (self.jitter_m * (24.0 * k).sqrt());
        }
        let more = self.problem.is_none() && self.advance(state, &mut nominal, send);
        self.nominal = Some(nominal);
        if !more {
            let _ = send(Command::Hold);
            return Flow::Finished;
        }
        match send(Command::Guide {
            base_from_hand: self.hand(&nominal),
        }) {
            Ok(()) => Flow::Continue,
            Err(e) => {
                self.problem = Some(e.to_string());
                Flow::Finished
            }
        }
    }
}

//! Scripted demonstrations: a small program per task, executed through the simulated
//! kinesthetic teaching hand, behaving like a skilled person — smooth moves, no more force than
//! the task needs, and a slight seeded hand tremor. The result is an ordinary recording.
//!
//! The person's hand pose is the *nominal* pose the program moves, plus a pressing offset
//! along `press_dir` (force / hand stiffness, so the spring presses with that force), plus
//! tremor. The person feels what the robot feels: the wrench at the wrist (the sensor's
//! estimate) and where the hand went — never the simulator's ground truth.
//!
//! How the program is played is the person's [`Style`]: the waits become their rests, every
//! speed is scaled, and each motion runs on its own clock `τ` that advances at a rate rising
//! from 0 to 1 over the ramp (a minimum-jerk speed profile) and dipping to a tenth during a
//! hesitation; a free move may overshoot its end and come back.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robot_bridge::{Command, Flow, RobotState, SetpointSource};

use crate::tasks::{Hesitation, Step, Style, StyleRanges, TurnAxis};

/// How long the hand settles into a press before a give-way is felt, s.
const GIVE_WAY_SETTLE_SECS: f64 = 0.3;
/// How long an overshoot takes to come back, s.
const OVERSHOOT_RETURN_SECS: f64 = 0.3;
/// The speed left during a hesitation, as a fraction.
const HESITATION_SPEED: f64 = 0.1;

fn smooth(a: f64) -> f64 {
    let a = a.clamp(0.0, 1.0);
    a * a * a * (10.0 + a * (-15.0 + 6.0 * a)) // minimum-jerk profile
}

/// `pose` turned by `rad` about `axis` through `about` (a point in the pose's own frame; the
/// TCP when None).
fn turn_about(
    axis: TurnAxis,
    pose: &Isometry3<f64>,
    rad: f64,
    about: Option<[f64; 3]>,
) -> Isometry3<f64> {
    let turned = turn(axis, pose, rad);
    let Some(p) = about else {
        return turned;
    };
    // The pivot stays where it is: the hand swings round it.
    let pivot = pose * nalgebra::Point3::from(Vector3::from(p));
    let swung = turned * nalgebra::Point3::from(Vector3::from(p));
    Isometry3::from_parts(
        (turned.translation.vector + (pivot - swung)).into(),
        turned.rotation,
    )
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
    /// The step's own clock (ramps and hesitations slow it), s.
    tau: f64,
    /// Robot time of the last poll in this step, s.
    last_secs: f64,
    hesitation: Option<Hesitation>,
    /// A free move's overshoot, m; a wait's rest, s.
    extra: f64,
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
    style: Style,
    /// Why the program ended early, if it did (a contact never found, …).
    pub problem: Option<String>,
}

impl Demonstrator {
    /// A person executing `steps` as written, pulling the arm through a spring of
    /// `hand_stiffness_n_per_m`, with tremor of σ `jitter_m` drawn from `seed`.
    pub fn new(steps: Vec<Step>, hand_stiffness_n_per_m: f64, jitter_m: f64, seed: u64) -> Self {
        Self::with_style(
            steps,
            hand_stiffness_n_per_m,
            jitter_m,
            StyleRanges::SCRIPTED.draw(seed),
            seed,
        )
    }

    /// Steps begun of the program's steps (for a job's progress).
    pub fn progress(&self) -> (usize, usize) {
        (self.index.min(self.steps.len()), self.steps.len())
    }

    /// A person executing `steps` in `style` (its tremor replaces `jitter_m` when it has one).
    pub fn with_style(
        steps: Vec<Step>,
        hand_stiffness_n_per_m: f64,
        jitter_m: f64,
        style: Style,
        seed: u64,
    ) -> Self {
        let jitter_m = style.tremor_m.unwrap_or(jitter_m);
        Demonstrator {
            style,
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

    /// Whether the hand gave way along the press direction by `free_m` since it settled in
    /// this step; if so the nominal pose stops where the arm is (the person stops the motion).
    /// For the first [`GIVE_WAY_SETTLE_SECS`] the reference follows the hand: a press that has
    /// only just begun (no rest after the push) still sinks the hand into its compliance, and
    /// that is not the part giving way.
    fn gave_way(
        &mut self,
        state: &RobotState,
        run: &Running,
        free_m: f64,
        nominal: &mut Isometry3<f64>,
    ) -> bool {
        if state.time_secs - run.started_secs < GIVE_WAY_SETTLE_SECS {
            if let Some(r) = self.running.as_mut() {
                r.tcp_start = Self::tcp(state);
            }
            return false;
        }
        let tcp_start = self.running.map_or(run.tcp_start, |r| r.tcp_start);
        let moved = (Self::tcp(state) - tcp_start).dot(&self.press_dir);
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
        if self.running.is_none() {
            let (hesitation, extra) = match &step {
                Step::Wait { secs } if self.index > 0 => (None, self.style.rest(*secs)),
                Step::Wait { secs } => (None, *secs),
                Step::Move { secs, .. } => (
                    self.style.hesitation(secs / self.style.speed_scale),
                    self.style.overshoot(),
                ),
                Step::Turn { secs, .. } => {
                    (self.style.hesitation(secs / self.style.speed_scale), 0.0)
                }
                Step::PushUntilContact { .. }
                | Step::TurnUntilFree { .. }
                | Step::WiggleUntilFree { .. }
                | Step::MoveUntilFree { .. } => (self.style.hesitation(1.0), 0.0),
                _ => (None, 0.0),
            };
            self.running = Some(Running {
                started_secs: now,
                from: *nominal,
                tcp_start: Self::tcp(state),
                tau: 0.0,
                last_secs: now,
                hesitation,
                extra,
            });
        }
        let scale = self.style.speed_scale;
        let ramp = self.style.ramp_secs;
        let Some(r) = self.running.as_mut() else {
            return false;
        };
        let t = now - r.started_secs;
        // The step's clock: ramping up (motions that start from rest at a speed), slowed in a
        // hesitation.
        let dt = (now - r.last_secs).clamp(0.0, 0.1);
        r.last_secs = now;
        let ramps = matches!(
            step,
            Step::PushUntilContact { .. } | Step::TurnUntilFree { .. } | Step::MoveUntilFree { .. }
        );
        let mut rate = if ramps && ramp > 0.0 {
            smooth(t / ramp).max(0.02)
        } else {
            1.0
        };
        if let Some(h) = r.hesitation
            && r.tau >= h.at_secs
            && r.tau < h.at_secs + h.secs * HESITATION_SPEED
        {
            rate *= HESITATION_SPEED;
        }
        r.tau += dt * rate;
        let run = *r;
        // The timeouts of until-steps read `τ` too.
        let tau = run.tau;
        let done = match step {
            Step::Move { by_m, secs } => {
                let secs = secs / scale;
                let by = Vector3::from(by_m);
                let over = if by.norm() > 0.0 {
                    run.extra / by.norm()
                } else {
                    0.0
                };
                let a = if tau < secs {
                    (1.0 + over) * smooth(tau / secs)
                } else {
                    1.0 + over - over * smooth((tau - secs) / OVERSHOOT_RETURN_SECS)
                };
                *nominal = Translation3::from(by * a) * run.from;
                tau >= secs
                    + if over > 0.0 {
                        OVERSHOOT_RETURN_SECS
                    } else {
                        0.0
                    }
            }
            Step::MoveToFixture { .. } | Step::SlideToFixture { .. } => {
                // Resolved against the scene before a program runs; never here.
                self.problem = Some(
                    "a fixture move (move_to_fixture, slide_to_fixture) was not resolved \
                     against the scene"
                        .to_string(),
                );
                true
            }
            Step::Turn {
                axis,
                deg,
                secs,
                about_m,
            } => {
                let secs = secs / scale;
                *nominal = turn_about(
                    axis,
                    &run.from,
                    deg.to_radians() * smooth(tau / secs),
                    about_m,
                );
                tau >= secs
            }
            Step::Gripper { g, secs } => {
                if t == 0.0 {
                    let _ = send(Command::Gripper { g });
                }
                t >= secs
            }
            Step::Wait { .. } => t >= run.extra,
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
                let speed_m_s = speed_m_s * scale;
                let travelled = (speed_m_s * tau).min(max_m);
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
                } else if travelled >= max_m && tau > max_m / speed_m_s + 1.0 {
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
                let speed_deg_s = speed_deg_s * scale;
                let angle = (speed_deg_s * tau).min(max_deg).to_radians();
                *nominal = turn(axis, &run.from, angle);
                if self.gave_way(state, &run, free_m, nominal) {
                    true
                } else if angle >= max_deg.to_radians() && tau > max_deg / speed_deg_s + 1.0 {
                    self.problem = Some(format!("still blocked after turning {max_deg}°"));
                    true
                } else {
                    false
                }
            }
            Step::WiggleUntilFree {
                axis,
                deg,
                hz,
                free_m,
                max_secs,
            } => {
                // Rising to its amplitude over the first period, so that it starts from rest.
                let amplitude = deg.to_radians() * smooth(tau * hz);
                let angle = amplitude * (std::f64::consts::TAU * hz * tau).sin();
                *nominal = turn(axis, &run.from, angle);
                // A person wiggles for a while, then goes on either way (what follows finds out
                // whether the part went in).
                if self.gave_way(state, &run, free_m, nominal) {
                    // In: the hand stays where the part let it go, turned as it was then.
                    true
                } else if tau > max_secs {
                    *nominal = Isometry3::from_parts(run.from.translation, nominal.rotation);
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
                let speed_m_s = speed_m_s * scale;
                let travelled = (speed_m_s * tau).min(len);
                *nominal = Translation3::from(total * (travelled / len)) * run.from;
                if self.gave_way(state, &run, free_m, nominal) {
                    true
                } else if travelled >= len && tau > len / speed_m_s + 1.0 {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turn_about_a_point_swings_the_hand_round_it() {
        // The hand pointing along −y, a portafilter's basket 6.5 cm ahead of the TCP and
        // 2.6 cm above it (the hand's y is up): turned 45° about the vertical through it.
        let hand = Isometry3::from_parts(
            nalgebra::Translation3::new(0.5, -0.06, 0.37),
            UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
        );
        let about = [0.0, 0.026, 0.065];
        let pivot = hand * nalgebra::Point3::from(Vector3::from(about));
        assert!((pivot.coords - Vector3::new(0.5, -0.125, 0.396)).norm() < 1e-9);
        let q = std::f64::consts::FRAC_PI_4;
        let turned = turn_about(TurnAxis::BaseZ, &hand, q, Some(about));
        // The pivot stays; the TCP swings on a 6.5 cm circle round it; the hand turns 45°.
        let after = turned * nalgebra::Point3::from(Vector3::from(about));
        assert!((after - pivot).norm() < 1e-9);
        let r = |p: &Vector3<f64>| ((p.x - pivot.x).powi(2) + (p.y - pivot.y).powi(2)).sqrt();
        assert!((r(&turned.translation.vector) - 0.065).abs() < 1e-9);
        assert!((turned.translation.z - 0.37).abs() < 1e-9);
        assert!((turned.rotation.angle_to(&hand.rotation) - q).abs() < 1e-9);
        // Without a point, the TCP stays.
        let in_place = turn_about(TurnAxis::BaseZ, &hand, q, None);
        assert_eq!(in_place.translation, hand.translation);
    }
}

//! The scripted demonstration of a task file: a small program of moves, turns, pushes until
//! contact, leans and gripper actions, that the demonstrator (`drive::Demonstrator`) plays
//! through the teaching hand like a person. Distances in m (base frame), angles in degrees,
//! forces in N, times in s.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// An axis to turn about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TurnAxis {
    /// The hand's own approach axis (the TCP z axis), about the TCP.
    ToolZ,
    BaseX,
    BaseY,
    BaseZ,
}

/// One step of a demonstration program. Distances in m (base frame), angles in degrees,
/// forces in N, times in s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "do", rename_all = "snake_case", deny_unknown_fields)]
pub enum Step {
    /// Move the hand by `by_m` over `secs`, smoothly.
    Move { by_m: [f64; 3], secs: f64 },
    /// Move the hand's TCP to `offset_m` in the frame of fixture `body` over `secs`: a person
    /// taking the part to where they see the fixture. Only in a scripted correction (the
    /// person sees the scene the run failed in), where it is resolved against the scene into a
    /// `move` before the program runs ([`resolve_fixture_moves`]); it must come before any
    /// step whose end is not known in advance.
    MoveToFixture {
        body: String,
        offset_m: [f64; 3],
        secs: f64,
    },
    /// While pressing (after a `push_until_contact`), slide the hand on the surface towards
    /// `offset_m` in the frame of fixture `body` — its part across the push's direction — at
    /// `speed_m_s`, until the hand gives way along the push by `free_m`, going on up to
    /// `past_m` beyond the target (friction holds the part behind the hand, which a person
    /// follows by pushing on until it drops): a person sliding a key that missed the keyhole
    /// back to it. With `part` (a free body of the scene held in the hand), it is the part's
    /// origin that is aimed at the target, not the TCP: a person aims what they hold, seeing
    /// where it sits in their hand. Only in a scripted correction, resolved
    /// against the scene into a `move_until_free` ([`resolve_fixture_moves`]); only moves the
    /// scene does not decide may come before it, and pushes (which decide only how far the
    /// hand goes along their own direction).
    SlideToFixture {
        body: String,
        offset_m: [f64; 3],
        speed_m_s: f64,
        free_m: f64,
        #[serde(default)]
        past_m: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        part: Option<String>,
    },
    /// Turn the hand by `deg` about `axis` over `secs`; with `about_m`, about the axis through
    /// that point of the hand's frame (m: a portafilter's basket beside the hand on its handle)
    /// instead of through the TCP.
    Turn {
        axis: TurnAxis,
        deg: f64,
        secs: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        about_m: Option<[f64; 3]>,
    },
    /// Open or close the gripper to g and wait `secs` for it.
    Gripper { g: f64, secs: f64 },
    /// Keep still for `secs`.
    Wait { secs: f64 },
    /// Move along `dir` at `speed_m_s` (not pressing meanwhile) until the environment pushes
    /// back with `force_n` (or `max_m` is covered); then keep pressing with `force_n` along `dir`.
    PushUntilContact {
        dir: [f64; 3],
        speed_m_s: f64,
        force_n: f64,
        max_m: f64,
    },
    /// While pressing, turn about `axis` at `speed_deg_s` until the hand gives way along the
    /// press direction by `free_m` (or `max_deg` is reached).
    TurnUntilFree {
        axis: TurnAxis,
        speed_deg_s: f64,
        max_deg: f64,
        free_m: f64,
    },
    /// While pressing, wiggle: turn to and fro about `axis` by up to ±`deg` at `hz` until the
    /// hand gives way along the press direction by `free_m`, or for `max_secs` (then it goes
    /// on: what follows finds out whether the part went in) — a person working a key that
    /// caught in the keyhole's mouth into it.
    WiggleUntilFree {
        axis: TurnAxis,
        deg: f64,
        hz: f64,
        free_m: f64,
        max_secs: f64,
    },
    /// Stop pressing (the spring relaxes) over `secs`.
    Release { secs: f64 },
    /// While pressing, move by up to `by_m` at `speed_m_s` until the hand gives way along the
    /// press direction by `free_m` (a part sliding on a surface drops into a hole).
    MoveUntilFree {
        by_m: [f64; 3],
        speed_m_s: f64,
        free_m: f64,
    },
    /// Lean on the part with `force_n` along `dir` (ramped over `secs`), on top of any
    /// pressing: a person keeping a part against the side of a hole while pushing it down.
    /// `dir` is in the base frame, or with `in_tool_frame` in the hand's frame (it then turns
    /// with the hand). Force 0 stops leaning.
    Lean {
        dir: [f64; 3],
        force_n: f64,
        secs: f64,
        #[serde(default)]
        in_tool_frame: bool,
    },
}

impl Step {
    /// Checks the numbers, saying which is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a positive number, not {v}"))
            }
        };
        let dir_ok = |d: &[f64; 3]| {
            let n = Vector3::from(*d).norm();
            if n.is_finite() && n > 1e-9 {
                Ok(())
            } else {
                Err("dir must be a non-zero vector".to_string())
            }
        };
        match self {
            Step::Move { by_m, secs } => {
                if !by_m.iter().all(|x| x.is_finite()) {
                    return Err("by_m must be finite".into());
                }
                pos("secs", *secs)
            }
            Step::MoveToFixture {
                body,
                offset_m,
                secs,
            } => {
                fixture_target_ok(body, offset_m)?;
                pos("secs", *secs)
            }
            Step::SlideToFixture {
                body,
                offset_m,
                speed_m_s,
                free_m,
                past_m,
                part,
            } => {
                if !(past_m.is_finite() && *past_m >= 0.0) {
                    return Err("past_m must be 0 or more".into());
                }
                if part.as_deref().is_some_and(|p| p.trim().is_empty()) {
                    return Err("part must name a body of the scene".into());
                }
                fixture_target_ok(body, offset_m)?;
                pos("speed_m_s", *speed_m_s)?;
                pos("free_m", *free_m)
            }
            Step::Turn {
                deg, secs, about_m, ..
            } => {
                if !deg.is_finite() {
                    return Err("deg must be finite".into());
                }
                if let Some(p) = about_m
                    && !(p.iter().all(|x| x.is_finite()) && Vector3::from(*p).norm() <= 0.5)
                {
                    return Err("about_m must be a point within 0.5 m of the TCP".into());
                }
                pos("secs", *secs)
            }
            Step::Gripper { g, secs } => {
                if !(0.0..=1.0).contains(g) {
                    return Err(format!("g = {g} is outside [0, 1]"));
                }
                pos("secs", *secs)
            }
            Step::Wait { secs } | Step::Release { secs } => pos("secs", *secs),
            Step::PushUntilContact {
                dir,
                speed_m_s,
                force_n,
                max_m,
            } => {
                dir_ok(dir)?;
                pos("speed_m_s", *speed_m_s)?;
                pos("force_n", *force_n)?;
                pos("max_m", *max_m)
            }
            Step::TurnUntilFree {
                speed_deg_s,
                max_deg,
                free_m,
                ..
            } => {
                pos("speed_deg_s", *speed_deg_s)?;
                pos("max_deg", *max_deg)?;
                pos("free_m", *free_m)
            }
            Step::WiggleUntilFree {
                deg,
                hz,
                free_m,
                max_secs,
                ..
            } => {
                pos("deg", *deg)?;
                pos("hz", *hz)?;
                pos("free_m", *free_m)?;
                pos("max_secs", *max_secs)
            }
            Step::MoveUntilFree {
                by_m,
                speed_m_s,
                free_m,
            } => {
                dir_ok(by_m)?;
                pos("speed_m_s", *speed_m_s)?;
                pos("free_m", *free_m)
            }
            Step::Lean {
                dir, force_n, secs, ..
            } => {
                dir_ok(dir)?;
                pos("secs", *secs)?;
                if force_n.is_finite() && *force_n >= 0.0 {
                    Ok(())
                } else {
                    Err(format!("force_n must be ≥ 0, not {force_n}"))
                }
            }
        }
    }
}

/// A fixture step's target is named and finite.
fn fixture_target_ok(body: &str, offset_m: &[f64; 3]) -> Result<(), String> {
    if body.is_empty() {
        return Err("body must name a fixture".into());
    }
    if !offset_m.iter().all(|x| x.is_finite()) {
        return Err("offset_m must be finite".into());
    }
    Ok(())
}

/// Where step `i`'s target is in the base frame: `offset_m` in the frame of fixture `body`.
fn fixture_point(
    i: usize,
    body: &str,
    offset_m: &[f64; 3],
    fixture_pose: &impl Fn(&str) -> Option<nalgebra::Isometry3<f64>>,
) -> Result<Vector3<f64>, String> {
    let pose = fixture_pose(body).ok_or_else(|| format!("steps[{i}]: no fixture body '{body}'"))?;
    Ok((pose * nalgebra::Point3::from(Vector3::from(*offset_m))).coords)
}

/// `steps` with each `move_to_fixture` turned into the `move` that takes the TCP from where
/// the program has it by then (starting at `tcp_m`, moved by the `move`s before) to its
/// target, `fixture_pose(body)` giving a fixture's pose in the base frame. Refused, naming the
/// step, when a fixture is unknown or a step before it ends where the scene decides (a push
/// until contact, a move until free).
pub fn resolve_fixture_moves(
    steps: &[Step],
    tcp_m: Vector3<f64>,
    fixture_pose: impl Fn(&str) -> Option<nalgebra::Isometry3<f64>>,
) -> Result<Vec<Step>, String> {
    let mut at = Some(tcp_m);
    // After a push, where the hand is is known but for how far it went along the push.
    let mut along: Option<Vector3<f64>> = None;
    let mut out = Vec::with_capacity(steps.len());
    for (i, s) in steps.iter().enumerate() {
        match s {
            Step::MoveToFixture {
                body,
                offset_m,
                secs,
            } => {
                let from = at.filter(|_| along.is_none()).ok_or_else(|| {
                    format!(
                        "steps[{i}]: move_to_fixture after a step that ends where the scene \
                         decides: put it first"
                    )
                })?;
                let to = fixture_point(i, body, offset_m, &fixture_pose)?;
                let by = to - from;
                at = Some(to);
                out.push(Step::Move {
                    by_m: by.into(),
                    secs: *secs,
                });
                continue;
            }
            Step::SlideToFixture {
                body,
                offset_m,
                speed_m_s,
                free_m,
                past_m,
                part,
            } => {
                let from = at.ok_or_else(|| {
                    format!(
                        "steps[{i}]: slide_to_fixture after a step that ends where the scene \
                         decides (other than a push): put it first"
                    )
                })?;
                let mut to = fixture_point(i, body, offset_m, &fixture_pose)?;
                if let Some(part) = part {
                    // The part moves with the hand: aim it, the TCP as far off as it is now.
                    let held = fixture_pose(part)
                        .ok_or_else(|| format!("steps[{i}]: no part body '{part}'"))?
                        .translation
                        .vector;
                    to -= held - tcp_m;
                }
                let mut by = to - from;
                if let Some(d) = along {
                    by -= d * by.dot(&d);
                }
                if let Some(u) = by.try_normalize(1e-9) {
                    by += u * *past_m;
                }
                at = None;
                out.push(Step::MoveUntilFree {
                    by_m: by.into(),
                    speed_m_s: *speed_m_s,
                    free_m: *free_m,
                });
                continue;
            }
            Step::Move { by_m, .. } => at = at.map(|p| p + Vector3::from(*by_m)),
            Step::Turn { axis, .. } if *axis != TurnAxis::ToolZ => at = None,
            Step::PushUntilContact { dir, .. } => {
                // Known but along the push; after a second push (another direction), not at all.
                match along {
                    None => along = Vector3::from(*dir).try_normalize(1e-9),
                    Some(_) => at = None,
                }
            }
            Step::MoveUntilFree { .. }
            | Step::TurnUntilFree { .. }
            | Step::WiggleUntilFree { .. } => at = None,
            _ => {}
        }
        out.push(s.clone());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixture_moves_become_moves_from_where_the_program_has_the_hand() {
        let board = nalgebra::Isometry3::new(
            Vector3::new(0.5, 0.1, 0.1),
            Vector3::z() * std::f64::consts::FRAC_PI_2,
        );
        let pose = |b: &str| (b == "board").then_some(board);
        let steps = vec![
            Step::Move {
                by_m: [0.0, 0.0, 0.05],
                secs: 1.0,
            },
            Step::MoveToFixture {
                body: "board".into(),
                offset_m: [0.02, 0.0, 0.1],
                secs: 2.0,
            },
        ];
        let out = resolve_fixture_moves(&steps, Vector3::new(0.4, 0.0, 0.2), pose).unwrap();
        // The board turned 90°: its x is the base's y. From (0.4, 0, 0.25) to (0.5, 0.12, 0.2).
        let Step::Move { by_m, secs } = &out[1] else {
            panic!("{out:?}")
        };
        assert!((Vector3::from(*by_m) - Vector3::new(0.1, 0.12, -0.05)).norm() < 1e-12);
        assert_eq!(*secs, 2.0);
        assert_eq!(out[0], steps[0]);
        let unknown = vec![Step::MoveToFixture {
            body: "table".into(),
            offset_m: [0.0; 3],
            secs: 1.0,
        }];
        let e = resolve_fixture_moves(&unknown, Vector3::zeros(), pose).unwrap_err();
        assert!(e.contains("no fixture body 'table'"), "{e}");
        let after_push = vec![
            Step::PushUntilContact {
                dir: [0.0, 0.0, -1.0],
                speed_m_s: 0.02,
                force_n: 5.0,
                max_m: 0.05,
            },
            steps[1].clone(),
        ];
        let e = resolve_fixture_moves(&after_push, Vector3::zeros(), pose).unwrap_err();
        assert!(e.contains("steps[1]") && e.contains("put it first"), "{e}");
    }

    #[test]
    fn a_slide_to_a_fixture_after_a_push_goes_across_the_push_and_on_past_the_target() {
        let board = nalgebra::Isometry3::translation(0.5, 0.1, 0.1);
        let pose = |b: &str| (b == "board").then_some(board);
        let push = Step::PushUntilContact {
            dir: [0.0, 0.0, -2.0],
            speed_m_s: 0.01,
            force_n: 6.0,
            max_m: 0.02,
        };
        let slide = Step::SlideToFixture {
            body: "board".into(),
            offset_m: [0.0, 0.0, 0.045],
            speed_m_s: 0.01,
            free_m: 0.006,
            past_m: 0.01,
            part: None,
        };
        // The hand 3 cm along x and 4 cm along y from over the board's origin, pressing down.
        let from = Vector3::new(0.47, 0.06, 0.15);
        let out = resolve_fixture_moves(&[push.clone(), slide.clone()], from, pose).unwrap();
        assert_eq!(out[0], push);
        let Step::MoveUntilFree {
            by_m,
            speed_m_s,
            free_m,
        } = out[1]
        else {
            panic!("{out:?}")
        };
        // Across the push only (the push decides the height), 5 cm to the target, 1 cm past.
        let want = Vector3::new(0.03, 0.04, 0.0) * (0.06 / 0.05);
        assert!((Vector3::from(by_m) - want).norm() < 1e-12, "{by_m:?}");
        assert_eq!((speed_m_s, free_m), (0.01, 0.006));
        // After a step that ends where the scene decides (not a push), it cannot be resolved.
        let after_free = vec![
            Step::MoveUntilFree {
                by_m: [0.0, 0.01, 0.0],
                speed_m_s: 0.01,
                free_m: 0.005,
            },
            slide.clone(),
        ];
        let e = resolve_fixture_moves(&after_free, from, pose).unwrap_err();
        assert!(e.contains("steps[1]: slide_to_fixture"), "{e}");
        // A negative past_m is named.
        let bad = Step::SlideToFixture {
            body: "board".into(),
            offset_m: [0.0; 3],
            speed_m_s: 0.01,
            free_m: 0.006,
            past_m: -0.01,
            part: None,
        };
        assert!(bad.validate().unwrap_err().contains("past_m"));
    }

    #[test]
    fn a_slide_that_aims_the_part_puts_the_part_on_the_target_not_the_tcp() {
        // The part hangs 4.5 cm below the TCP and 3 mm behind it along y (it sat off-centre in
        // the fixture it was regrasped from): the slide aims the part's origin at the slot.
        let slot = nalgebra::Isometry3::translation(0.52, 0.135, 0.055);
        let tcp = Vector3::new(0.52, 0.06, 0.1);
        let part = nalgebra::Isometry3::translation(0.52, 0.057, 0.055);
        let pose = |b: &str| match b {
            "slot" => Some(slot),
            "object" => Some(part),
            _ => None,
        };
        let push = Step::PushUntilContact {
            dir: [0.0, 0.0, -1.0],
            speed_m_s: 0.01,
            force_n: 4.0,
            max_m: 0.02,
        };
        let slide = |part: Option<&str>| Step::SlideToFixture {
            body: "slot".into(),
            offset_m: [0.0; 3],
            speed_m_s: 0.01,
            free_m: 0.01,
            past_m: 0.0,
            part: part.map(str::to_string),
        };
        let by = |steps: &[Step]| match resolve_fixture_moves(steps, tcp, pose).unwrap()[1] {
            Step::MoveUntilFree { by_m, .. } => Vector3::from(by_m),
            ref other => panic!("{other:?}"),
        };
        // Aiming the TCP: 7.5 cm; aiming the part: 3 mm further, so that the part ends there.
        assert!((by(&[push.clone(), slide(None)]) - Vector3::new(0.0, 0.075, 0.0)).norm() < 1e-12);
        assert!(
            (by(&[push.clone(), slide(Some("object"))]) - Vector3::new(0.0, 0.078, 0.0)).norm()
                < 1e-12
        );
        // A part the scene does not have is named, and an empty name refused.
        let e = resolve_fixture_moves(&[push.clone(), slide(Some("key"))], tcp, pose).unwrap_err();
        assert!(e.contains("no part body 'key'"), "{e}");
        assert!(slide(Some(" ")).validate().unwrap_err().contains("part"));
    }
}

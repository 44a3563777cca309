//! The latch family (paper Sec. VI-F, Fig. 13, Table IV): a knob on a bolt that runs in a
//! stepped slot. Opening a latch is five motions — grasp the knob, slide it until its pin meets
//! the end of the lower channel, lift it until the pin is at the top of the step, slide it to
//! the end of the upper channel, and lower it into the end notch — each ending where the slot
//! stops the pin, never at a distance: the four latches' steps are of other lengths and
//! heights, their knobs of other heights and shapes, and each looks different.
//!
//! The mechanism: the knob's body slides on two joints, `latch_slide` along the latch's y (the
//! bolt's) and `latch_lift` along its z (the knob's, on the bolt), against friction; a pin on an arm from the knob runs in the slot of
//! a guide plate 7 cm from the knob (so the fingers, open or closed, stay clear of it). The
//! pin and the guide's walls touch only each other; the knob touches the hand.
//!
//! The latch's frame (a mocap body, `latch`, so that a task can perturb where the latch is
//! mounted): origin where the pin's centre rests at the start, its x towards the guide plate,
//! y along the slide, z up. Every scene is written by [`latch_scene`] (`studio generate latches
//! --repo`); a test keeps the committed ones equal to it.

use super::generate::{Includes, indent};
use super::stickers::sticker_assets;

/// A latch's slot, knob and look.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatchParams {
    pub name: &'static str,
    /// The lower channel's length: the pin meets the step after this much slide, m.
    pub slide1_m: f64,
    /// The step's height: the lift, m.
    pub lift_m: f64,
    /// The upper channel's length, from the step to the end notch, m.
    pub slide2_m: f64,
    /// The knob's height above the pin's centre, m, and its half width.
    pub knob_height_m: f64,
    pub knob_half_m: f64,
    /// A round knob (a cylinder) or a square one (a box).
    pub round: bool,
    pub base_rgba: &'static str,
    pub guide_rgba: &'static str,
    pub knob_rgba: &'static str,
    /// The two stickers on the latch's base plate.
    pub stickers: [usize; 2],
    pub description: &'static str,
}

/// The pin's half size in the slot's plane, m, and its clearance in the channels on each side.
pub const PIN_HALF_M: f64 = 0.003;
pub const CLEARANCE_M: f64 = 0.0005;
/// The slot's walls' thickness around it, m.
const WALL_M: f64 = 0.006;
/// The guide plate's place (its mid-plane on the latch's x) and half thickness, m.
const GUIDE_X_M: f64 = 0.07;
const GUIDE_HALF_M: f64 = 0.005;
/// The pin's centre above the latch base's surface at the start, m.
const PIN_Z_M: f64 = 0.03;
/// Where Latch 1's frame is mounted (base frame, m): 50 cm in front of the robot, 3.5 cm to its
/// right, so that the knob's travel is centred.
pub const MOUNT_M: [f64; 3] = [0.50, -0.035, 0.0];

pub const LATCHES: [LatchParams; 4] = [
    LatchParams {
        name: "latch1",
        slide1_m: 0.030,
        lift_m: 0.030,
        slide2_m: 0.035,
        knob_height_m: 0.065,
        knob_half_m: 0.007,
        round: true,
        base_rgba: "0.55 0.6 0.65 1",
        guide_rgba: "0.7 0.7 0.72 1",
        knob_rgba: "0.15 0.15 0.15 1",
        stickers: [0, 1],
        description: "a round knob; 3 cm slide, 3 cm step, 3.5 cm to the end",
    },
    LatchParams {
        name: "latch2",
        slide1_m: 0.025,
        lift_m: 0.036,
        slide2_m: 0.045,
        knob_height_m: 0.075,
        knob_half_m: 0.006,
        round: false,
        base_rgba: "0.35 0.25 0.2 1",
        guide_rgba: "0.8 0.7 0.3 1",
        knob_rgba: "0.75 0.2 0.15 1",
        stickers: [2, 3],
        description: "a square knob 1 cm taller; 2.5 cm slide, 3.6 cm step, 4.5 cm to the end",
    },
    LatchParams {
        name: "latch3",
        slide1_m: 0.038,
        lift_m: 0.032,
        slide2_m: 0.034,
        knob_height_m: 0.058,
        knob_half_m: 0.009,
        round: true,
        base_rgba: "0.25 0.35 0.3 1",
        guide_rgba: "0.35 0.35 0.4 1",
        knob_rgba: "0.85 0.85 0.8 1",
        stickers: [4, 5],
        description: "a thick round knob, lower; 3.8 cm slide, 3.2 cm step, 3.4 cm to the end",
    },
    LatchParams {
        name: "latch4",
        slide1_m: 0.028,
        lift_m: 0.034,
        slide2_m: 0.040,
        knob_height_m: 0.070,
        knob_half_m: 0.0065,
        round: false,
        base_rgba: "0.8 0.82 0.85 1",
        guide_rgba: "0.9 0.9 0.92 1",
        knob_rgba: "0.6 0.62 0.65 1",
        stickers: [5, 2],
        description: "polished steel, a square knob; 2.8 cm slide, 3.4 cm step, 4 cm to the end",
    },
];

impl LatchParams {
    /// Where the pin's centre ends, along the slide from its start, m.
    pub fn end_m(&self) -> f64 {
        self.slide1_m + self.slide2_m
    }
}

fn bx(class: &str, pos: [f64; 3], half: [f64; 3], rgba: &str) -> String {
    format!(
        "<geom class=\"{class}\" type=\"box\" size=\"{:.5} {:.5} {:.5}\" pos=\"{:.5} {:.5} {:.5}\" rgba=\"{rgba}\"/>",
        half[0], half[1], half[2], pos[0], pos[1], pos[2]
    )
}

/// A wall of the slot spanning `y0..y1`, `z0..z1` of the guide's plane (pin-centre coordinates
/// from its start, m).
fn wall(y: [f64; 2], z: [f64; 2], rgba: &str) -> String {
    bx(
        "slot",
        [
            GUIDE_X_M,
            (y[0] + y[1]) / 2.0,
            PIN_Z_M + (z[0] + z[1]) / 2.0,
        ],
        [GUIDE_HALF_M, (y[1] - y[0]) / 2.0, (z[1] - z[0]) / 2.0],
        rgba,
    )
}

/// The guide plate's walls: everything around the pin's path — the lower channel from the
/// start to the step, the step up, the upper channel to the end, the end notch down — that
/// the path does not cross.
pub fn slot_walls(p: &LatchParams) -> Vec<String> {
    let g = PIN_HALF_M + CLEARANCE_M;
    let (a, h, b) = (p.slide1_m, p.lift_m, p.end_m());
    let t = WALL_M;
    let c = p.guide_rgba;
    vec![
        // Below and above everything, and the two ends.
        wall([-g - t, b + g + t], [-g - t, -g], c),
        wall([-g - t, b + g + t], [h + g, h + g + t], c),
        wall([-g - t, -g], [-g, h + g], c),
        wall([b + g, b + g + t], [-g, h + g], c),
        // Above the lower channel, before the step.
        wall([-g, a - g], [g, h + g], c),
        // Below the upper channel, between the step and the end notch.
        wall([a + g, b - g], [-g, h - g], c),
    ]
}

/// The MJCF scene of latch `p`.
pub fn latch_scene(p: &LatchParams, inc: &Includes) -> String {
    let b = p.end_m();
    let mut base = Vec::new();
    // The base plate on the table, with the two stickers on the robot's side of the knob.
    base.push(bx(
        "world",
        [-0.035, b / 2.0, 0.002],
        [0.11, 0.075, 0.002],
        p.base_rgba,
    ));
    for (k, y) in [-0.015, 0.05].into_iter().enumerate() {
        base.push(format!(
            "<geom class=\"sticker\" type=\"box\" size=\"0.028 0.028 0.0004\" pos=\"-0.07 {y:.3} 0.0044\" material=\"sticker_{}\"/>",
            p.stickers[k]
        ));
    }
    // The guide plate's foot.
    base.push(bx(
        "world",
        [
            GUIDE_X_M,
            b / 2.0,
            (PIN_Z_M - PIN_HALF_M - WALL_M) / 2.0 + 0.002,
        ],
        [
            GUIDE_HALF_M,
            b / 2.0 + 0.012,
            (PIN_Z_M - PIN_HALF_M - WALL_M) / 2.0 - 0.002,
        ],
        p.guide_rgba,
    ));
    base.extend(slot_walls(p));
    let knob_geom = if p.round {
        format!(
            "<geom name=\"knob\" class=\"knob\" type=\"cylinder\" size=\"{:.4} {:.4}\" pos=\"0 0 {:.4}\" rgba=\"{}\"/>",
            p.knob_half_m,
            (p.knob_height_m - 0.006) / 2.0,
            (p.knob_height_m + 0.006) / 2.0,
            p.knob_rgba
        )
    } else {
        format!(
            "<geom name=\"knob\" class=\"knob\" type=\"box\" size=\"{:.4} {:.4} {:.4}\" pos=\"0 0 {:.4}\" rgba=\"{}\"/>",
            p.knob_half_m,
            p.knob_half_m,
            (p.knob_height_m - 0.006) / 2.0,
            (p.knob_height_m + 0.006) / 2.0,
            p.knob_rgba
        )
    };
    let [mx, my, mz] = MOUNT_M;
    format!(
        r#"<!-- Latch {name}: generated by `studio generate latches` (edit the generator,
     server/src/tasks/latch.rs, not this). {description}. -->
<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <include file="{robot}"/>
  <asset>
{stickers}
  </asset>
  <default>
    <!-- The pin and the slot's walls touch only each other, hard and smooth (a greased
         slot: the pin pressed on a wall still moves along it). -->
    <default class="slot">
      <geom contype="4" conaffinity="4" condim="3" friction="0.08 0.005 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005"/>
    </default>
    <!-- The knob touches the hand, with a grip's friction. -->
    <default class="knob">
      <geom contype="1" conaffinity="2" condim="4" friction="1.2 0.01 0.0005" solref="0.002 1"/>
    </default>
    <default class="sticker">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>
  <worldbody>
    <light pos="0.5 -0.8 2.0" dir="-0.2 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" class="world" type="box" size="0.8 0.6 0.02" pos="0.3 0 -0.02"/>
    <body name="latch" pos="{mx} {my} {mz}" mocap="true">
{base}      <!-- The knob, on its two slides; its pin runs in the guide's slot. The slides' friction
           (1.5 N along, 0.8 N up, the knob 60 g) is under the 3 N the policy holds along the
           next channel while it expects the contact to break, so that channel's opening is
           felt at once. -->
      <body name="bolt" pos="0 0 {pin_z}">
        <joint name="latch_slide" type="slide" axis="0 1 0" range="-0.004 {slide_max:.4}" damping="3" frictionloss="1.5" armature="0.05"/>
        <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
        <!-- A body of its own for the lift: MuJoCo does not collide a body with its parent,
             and the pin must meet the walls of the latch's body. -->
        <body name="knob_body">
          <joint name="latch_lift" type="slide" axis="0 0 1" range="-0.004 {lift_max:.4}" damping="3" frictionloss="0.8" armature="0.05"/>
          <inertial pos="0 0 0.02" mass="0.06" diaginertia="1e-4 1e-4 1e-4"/>
          {knob}
          <geom class="sticker" type="box" size="{arm:.4} 0.003 0.003" pos="{arm:.4} 0 0" rgba="{knob_rgba}"/>
          <geom name="pin" class="slot" type="box" size="0.008 {pin:.4} {pin:.4}" pos="{guide_x:.4} 0 0" rgba="0.2 0.2 0.2 1"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"#,
        name = p.name,
        description = p.description,
        robot = inc.robot,
        stickers = sticker_assets(&inc.textures),
        base = indent(&base, 6),
        pin_z = PIN_Z_M,
        slide_max = b + 0.004,
        lift_max = p.lift_m + 0.004,
        knob = knob_geom,
        knob_rgba = p.knob_rgba,
        arm = GUIDE_X_M / 2.0,
        pin = PIN_HALF_M,
        guide_x = GUIDE_X_M,
    )
}

/// The family's scene files: (file name, MJCF text) per latch.
pub fn latch_scenes(inc: &Includes) -> Vec<(String, String)> {
    LATCHES
        .iter()
        .map(|p| (format!("scene_{}.xml", p.name), latch_scene(p, inc)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_scenes_are_the_generators_output() {
        super::super::generate::assert_committed(
            "latches",
            &latch_scenes(&Includes::repo()),
            "studio generate latches --repo",
        );
    }

    #[test]
    fn the_latches_differ_in_every_step_and_look_and_their_slots_leave_the_pin_a_path() {
        for (i, p) in LATCHES.iter().enumerate() {
            let g = PIN_HALF_M + CLEARANCE_M;
            // The walls between the channels are solid: the step higher than the pin, the
            // upper channel longer than the pin's width, so the pin can neither slip over the
            // step nor drop short of the end.
            assert!(p.lift_m > 2.0 * g + 0.004, "{}: step {}", p.name, p.lift_m);
            assert!(p.slide2_m > 2.0 * g + 0.004, "{}", p.name);
            for q in &LATCHES[i + 1..] {
                assert!(p.slide1_m != q.slide1_m && p.lift_m != q.lift_m);
                assert!(p.slide2_m != q.slide2_m && p.knob_height_m != q.knob_height_m);
                assert!(
                    p.stickers.iter().all(|s| !q.stickers.contains(s))
                        || (p.name != "latch1" && q.name != "latch1"),
                    "{} and {} share a sticker with Latch 1",
                    p.name,
                    q.name
                );
                assert_ne!(p.base_rgba, q.base_rgba);
            }
        }
    }

    /// The task file's numbers are the generator's: each latch's success boxes start where its
    /// slot puts the step's far face and the end notch, and its grasp demonstration takes the
    /// hand to 3.5 cm below the knob's top, as Latch 1's demonstration does.
    #[test]
    fn the_task_file_judges_and_grasps_each_latch_where_its_slot_and_knob_are() {
        let t = crate::tasks::load_task(&crate::paths::tasks_dir().join("latches")).unwrap();
        let g = PIN_HALF_M + CLEARANCE_M;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-6;
        for p in &LATCHES {
            let v = t.variant(p.name).unwrap();
            let over = &v.success[0];
            let opened = &v.success[1];
            assert!(
                close(over.min_m.unwrap()[1], p.slide1_m + g + 0.001),
                "{}",
                p.name
            );
            assert!(
                close(opened.min_m.unwrap()[1], p.end_m() - 0.003),
                "{}",
                p.name
            );
            // Opened is lowered: the pin's centre within 4 mm above where it started.
            let [lo, hi] = [opened.min_m.unwrap()[2], opened.max_m.unwrap()[2]];
            assert!(lo < PIN_Z_M && close(hi, PIN_Z_M + 0.004), "{}", p.name);
            if p.name == "latch1" {
                continue;
            }
            let c = t.correction(&format!("grasp_{}", p.name)).unwrap();
            let (over_knob, down) = match (&c.steps[0], &c.steps[2]) {
                (
                    crate::tasks::Step::MoveToFixture { offset_m, .. },
                    crate::tasks::Step::Move { by_m, .. },
                ) => (offset_m[2], by_m[2]),
                other => panic!("{}: {other:?}", p.name),
            };
            assert!(
                close(over_knob + down, p.knob_height_m - 0.035),
                "{}: the grasp at {} m above the pin",
                p.name,
                over_knob + down
            );
        }
    }
}

//! The Functional Manipulation Benchmark's single-object insertion (paper Sec. VI-H, Fig. 14a,
//! Table VII): an object standing in a deep tray, a plate with a shallow regrasp fixture and an
//! insertion board. The robot grasps the object by its top (all the tray leaves it), puts it in
//! the fixture, regrasps it low — held by its top 1.4 cm it would tilt in the fingers as it is
//! slid on the board; held along 3.4 cm it does not — carries it to the board, slides it on the
//! board until it drops into its hole, and pushes it home, 4 cm deep.
//!
//! Two objects, a scene each: the square-circle (a 24 mm square peg with a round boss on top),
//! which the demonstration is given on, and the oval (a 44 × 34 mm stadium, its length along y
//! across the fingers, 2.1 cm shorter, no boss). The oval does not fit the square hole: longer
//! and wider than its chamfered mouth, it rests on the face round it, never in it; and the grasp
//! from the tray, taught on the square-circle with the fingertips 6.4 cm above the object's
//! bottom, holds the oval by its top 6 mm.
//! The board has both holes: the square hole (1 mm a side round the peg) and 7.5 cm beside
//! it along y the oval's slot (a 36 × 46 mm rectangle), both chamfered as the door lock's keyhole is
//! ([`super::lock::chamfered_socket`]).
//!
//! Frames: the tray is fixed on the table; the plate (a mocap body: the fixture and the board,
//! moved and tilted together when a task perturbs them) has its origin at the square hole's
//! centre on the board's face, z up; the holes are bodies of their own (`square_hole`,
//! `oval_hole`, origin at the mouth's centre), the frames the success boxes are in. The object
//! (`object`, a free body) has its origin at its bottom's centre. The scenes are written by
//! [`fmb_scenes`] (`studio generate fmb --repo`); a test keeps the committed ones equal to it.

use super::generate::{Includes, indent};
use super::lock::{Socket, bx, chamfered_socket, wall_ring};
use super::stickers::sticker_assets;

/// Where the tray holds the object (base frame, m): its floor's centre.
pub const TRAY_M: [f64; 3] = [0.42, -0.24, 0.0];
/// Where the plate's origin is (base frame, m): the square hole's centre on the board's face.
pub const PLATE_M: [f64; 3] = [0.52, 0.06, 0.055];
/// The oval's slot and the fixture's floor centre in the plate's frame, m.
pub const OVAL_HOLE_M: [f64; 2] = [0.0, 0.075];
pub const FIXTURE_M: [f64; 2] = [-0.08, -0.06];
/// The tray's and the fixture's floor thickness, m.
pub const FLOOR_M: f64 = 0.004;
/// The square-circle: its square peg's half side and height, and the round boss on it.
pub const SQUARE_HALF_M: f64 = 0.012;
pub const SQUARE_H_M: f64 = 0.078;
pub const BOSS_R_M: f64 = 0.009;
pub const BOSS_H_M: f64 = 0.008;
/// The oval: a stadium, its half sizes along x (the fingers' closing: its thickness) and y (its
/// length), and its height.
pub const OVAL_HALF_M: [f64; 2] = [0.017, 0.022];
pub const OVAL_H_M: f64 = 0.065;
/// The holes: 1 mm a side round the square peg, the oval's slot 1 mm round its stadium's
/// bounding box; 40 and 34 mm deep (the oval stands 5 mm higher in the fixture, and the
/// fingertips must stay above the board), the mouths chamfered 1.5 mm (the oval bridges the square
/// hole's mouth both ways: it rests on the face round it, never in it). Each is cut in a
/// block of the board, the two blocks side by side along y; the faces step down, 0.3 mm from
/// the board onto the square hole's block and 0.3 mm more onto the slot's, so that a part slid
/// from the board to the square hole, or from there on to the slot, never meets a seam that
/// stands up (two coplanar boxes catch a sliding part's edge).
pub const SQUARE_HOLE: Socket = Socket {
    half_m: [0.013, 0.013],
    depth_m: 0.040,
    chamfer_m: 0.0015,
    recess_m: 0.0003,
    outer_half_m: 0.0375,
};
pub const OVAL_HOLE: Socket = Socket {
    half_m: [0.018, 0.023],
    depth_m: 0.034,
    recess_m: 0.0006,
    ..SQUARE_HOLE
};
/// The tray's and the fixture's inner half sizes (x along the fingers' closing, y across) and
/// wall heights above their floors, m: the tray is deep (the object is grasped by its top), the
/// fixture shallow, holding either object upright with room for the fingers round them. In
/// both floors a pocket 2.5 mm a side round the square peg holds the square-circle where it
/// was put, to a few millimetres, every time (each grasp then holds it much as the
/// demonstration did); the oval stands on the pocket's rim, 5 mm higher.
pub const TRAY_IN_M: [f64; 2] = [0.0205, 0.0245];
pub const TRAY_WALL_M: f64 = 0.058;
pub const FIXTURE_IN_M: [f64; 2] = [0.0205, 0.0245];
pub const FIXTURE_WALL_M: f64 = 0.012;
pub const POCKET_HALF_M: f64 = 0.0145;
pub const POCKET_WALL_M: f64 = 0.005;

// Both objects fit the tray, the fixture and their own holes; the oval is wider and longer than
// the square hole's chamfered mouth: it cannot drop into it either way.
const _: () = assert!(SQUARE_HALF_M < FIXTURE_IN_M[0] && OVAL_HALF_M[0] < FIXTURE_IN_M[0]);
const _: () = assert!(OVAL_HALF_M[1] < FIXTURE_IN_M[1]);
// The pocket fits in the fixture, round the square peg; the oval is too big for it.
const _: () = assert!(POCKET_HALF_M + 0.005 < FIXTURE_IN_M[0] && SQUARE_HALF_M < POCKET_HALF_M);
const _: () = assert!(OVAL_HALF_M[1] > POCKET_HALF_M + 0.005);
const _: () = assert!(OVAL_HALF_M[0] < TRAY_IN_M[0] && OVAL_HALF_M[1] < TRAY_IN_M[1]);
const _: () = assert!(SQUARE_HALF_M < SQUARE_HOLE.half_m[0]);
const _: () = assert!(OVAL_HALF_M[0] < OVAL_HOLE.half_m[0] && OVAL_HALF_M[1] < OVAL_HOLE.half_m[1]);
const _: () = assert!(OVAL_HALF_M[0] > SQUARE_HOLE.half_m[0] + SQUARE_HOLE.chamfer_m);
const _: () = assert!(OVAL_HALF_M[1] > SQUARE_HOLE.half_m[1] + SQUARE_HOLE.chamfer_m);
// Each face steps down from the last the parts slide across: board, square hole, slot.
const _: () = assert!(OVAL_HOLE.recess_m > SQUARE_HOLE.recess_m && SQUARE_HOLE.recess_m > 0.0);

/// The two objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Object {
    SquareCircle,
    Oval,
}

impl Object {
    pub const ALL: [Object; 2] = [Object::SquareCircle, Object::Oval];

    pub fn name(self) -> &'static str {
        match self {
            Object::SquareCircle => "square_circle",
            Object::Oval => "oval",
        }
    }

    /// The object's top above its bottom, m.
    pub fn height_m(self) -> f64 {
        match self {
            Object::SquareCircle => SQUARE_H_M + BOSS_H_M,
            Object::Oval => OVAL_H_M,
        }
    }

    /// How far above a cup's floor the object stands: in the pocket, or on its rim.
    pub fn rest_m(self) -> f64 {
        match self {
            Object::SquareCircle => 0.0,
            Object::Oval => POCKET_WALL_M,
        }
    }

    /// The object's geoms, its origin at its bottom's centre.
    fn geoms(self) -> Vec<String> {
        // Smooth plastic: it slides on the board; the finger pads' 1.2 grips it (MuJoCo takes
        // the larger friction of a pair).
        let part = "class=\"object\" density=\"700\" friction=\"0.2 0.005 0.0001\" condim=\"4\" \
                    solref=\"0.002 1\" solimp=\"0.95 0.99 0.0005\"";
        match self {
            Object::SquareCircle => vec![
                format!(
                    "<geom name=\"peg\" type=\"box\" size=\"{s} {s} {h:.4}\" pos=\"0 0 {h:.4}\" rgba=\"0.85 0.3 0.25 1\" {part}/>",
                    s = SQUARE_HALF_M,
                    h = SQUARE_H_M / 2.0
                ),
                format!(
                    "<geom name=\"boss\" type=\"cylinder\" size=\"{r} {h:.4}\" pos=\"0 0 {z:.4}\" rgba=\"0.95 0.85 0.3 1\" {part}/>",
                    r = BOSS_R_M,
                    h = BOSS_H_M / 2.0,
                    z = SQUARE_H_M + BOSS_H_M / 2.0
                ),
            ],
            Object::Oval => {
                // Its length along y: a box between two half-round ends.
                let [a, b] = OVAL_HALF_M;
                let h = OVAL_H_M / 2.0;
                let rgba = "0.25 0.45 0.85 1";
                vec![
                    format!(
                        "<geom name=\"oval_mid\" type=\"box\" size=\"{a} {:.4} {h:.4}\" pos=\"0 0 {h:.4}\" rgba=\"{rgba}\" {part}/>",
                        b - a
                    ),
                    format!(
                        "<geom name=\"oval_end1\" type=\"cylinder\" size=\"{a} {h:.4}\" pos=\"0 {:.4} {h:.4}\" rgba=\"{rgba}\" {part}/>",
                        b - a
                    ),
                    format!(
                        "<geom name=\"oval_end2\" type=\"cylinder\" size=\"{a} {h:.4}\" pos=\"0 {:.4} {h:.4}\" rgba=\"{rgba}\" {part}/>",
                        a - b
                    ),
                ]
            }
        }
    }
}

/// A square cup: its floor (half size `floor_half`) and four walls round the inner half size
/// `inner`, `wall` above the floor, 5 mm thick.
fn cup(inner: [f64; 2], wall: f64, floor_half: [f64; 2], rgba: &str) -> Vec<String> {
    let mut v = vec![bx(
        "board",
        [0.0, 0.0, FLOOR_M / 2.0],
        [floor_half[0], floor_half[1], FLOOR_M / 2.0],
        rgba,
    )];
    v.extend(wall_ring(
        "board",
        inner,
        FLOOR_M + wall / 2.0,
        wall / 2.0,
        rgba,
    ));
    v
}

/// The square peg's pocket in a cup's floor: four walls `POCKET_WALL_M` high, 5 mm thick.
fn pocket(rgba: &str) -> Vec<String> {
    let h = POCKET_WALL_M / 2.0;
    wall_ring("board", [POCKET_HALF_M; 2], FLOOR_M + h, h, rgba)
}

fn sticker(k: usize, half: f64, x: f64, y: f64, z: f64) -> String {
    format!(
        "<geom class=\"sticker\" type=\"box\" size=\"{half} {half} 0.0004\" pos=\"{x:.3} {y:.3} {z:.4}\" material=\"sticker_{k}\"/>"
    )
}

/// The MJCF scene with `object` in the tray.
pub fn fmb_scene(object: Object, inc: &Includes) -> String {
    let board_rgba = "0.93 0.93 0.9 1";
    let steel = "0.55 0.56 0.6 1";
    let [px, py, pz] = PLATE_M;
    let [tx, ty, tz] = TRAY_M;
    // The board: the plate's top round the two socket blocks (each `outer` a side, at the
    // origin and, touching it, at the oval's slot along y), from x −0.13 to 0.125 and y −0.10
    // to 0.125, 5.5 cm thick.
    let o = SQUARE_HOLE.outer_half_m;
    let [ox, oy] = OVAL_HOLE_M;
    let (x0, x1, y0, y1) = (-0.13, 0.125, -0.10, 0.125);
    let thick = pz / 2.0;
    let slab = |xa: f64, xb: f64, ya: f64, yb: f64| {
        bx(
            "board",
            [(xa + xb) / 2.0, (ya + yb) / 2.0, -thick],
            [(xb - xa) / 2.0, (yb - ya) / 2.0, thick],
            board_rgba,
        )
    };
    let mut plate = vec![
        slab(x0, -o, y0, y1),
        slab(o, x1, y0, y1),
        slab(-o, o, y0, -o),
        slab(-o, o, oy + o, y1),
    ];
    // The fixture on the plate, and stickers round it and the holes for the wrist camera.
    let [fx, fy] = FIXTURE_M;
    let mut fixture = cup(FIXTURE_IN_M, FIXTURE_WALL_M, [0.03, 0.035], steel);
    fixture.extend(pocket(steel));
    for (k, (x, y)) in [
        (-0.105, -0.035),
        (-0.035, -0.075),
        (0.04, -0.07),
        (0.105, -0.07),
    ]
    .into_iter()
    .enumerate()
    {
        plate.push(sticker(k, 0.02, x, y, 0.0004));
    }
    // The tray, with two stickers beyond it (the wrist camera, over the tray, looks 5 cm
    // along +y; the plate is out of its view, so that the tray's pose is all it aligns to).
    let mut tray = cup(TRAY_IN_M, TRAY_WALL_M, [0.03, 0.035], steel);
    tray.extend(pocket(steel));
    for (k, x) in [(4, -0.055), (5, 0.055)] {
        tray.push(sticker(k, 0.025, x, 0.055, 0.0004));
    }
    let square = chamfered_socket(&SQUARE_HOLE, "board", steel);
    let oval = chamfered_socket(&OVAL_HOLE, "board", steel);
    let object_geoms = object.geoms();
    let object_z = tz + FLOOR_M + object.rest_m();
    format!(
        r#"<!-- FMB single-object insertion ({name}): generated by `studio generate fmb` (edit the
     generator, server/src/tasks/fmb.rs, not this). The object stands in the tray; the plate
     carries the regrasp fixture and the board with the square hole and the oval's slot. -->
<mujoco model="fmb_{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <include file="{robot}"/>
  <asset>
{stickers}
  </asset>
  <default>
    <!-- The plate and its parts are printed plastic and aluminium: stiff, a little friction. -->
    <default class="board">
      <geom contype="1" conaffinity="2" condim="3" friction="0.2 0.005 0.0001" solref="0.004 1" solimp="0.9 0.95 0.001"/>
    </default>
    <default class="sticker">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>
  <worldbody>
    <light pos="0.5 -0.8 2.0" dir="-0.2 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" class="world" type="box" size="0.8 0.6 0.02" pos="0.3 0 -0.02"/>
    <body name="tray" pos="{tx} {ty} {tz}" mocap="true">
{tray}    </body>
    <!-- The plate: a mocap body, moved and tilted when a task perturbs it. -->
    <body name="plate" pos="{px} {py} {pz}" mocap="true">
{plate}      <body name="fixture" pos="{fx} {fy} 0">
{fixture}      </body>
      <body name="square_hole" pos="0 0 0">
{square}      </body>
      <body name="oval_hole" pos="{ox} {oy} 0">
{oval}      </body>
    </body>
    <!-- The {name} (origin: its bottom's centre). -->
    <body name="object" pos="{tx} {ty} {object_z}">
      <freejoint name="object_free"/>
{object}    </body>
  </worldbody>
</mujoco>
"#,
        name = object.name(),
        robot = inc.robot,
        stickers = sticker_assets(&inc.textures),
        tray = indent(&tray, 6),
        plate = indent(&plate, 6),
        fixture = indent(&fixture, 8),
        square = indent(&square, 8),
        oval = indent(&oval, 8),
        object = indent(&object_geoms, 6),
    )
}

/// The family's scene files, one per object.
pub fn fmb_scenes(inc: &Includes) -> Vec<(String, String)> {
    Object::ALL
        .iter()
        .map(|&o| (format!("scene_{}.xml", o.name()), fmb_scene(o, inc)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_scenes_are_the_generators_output() {
        super::super::generate::assert_committed(
            "fmb",
            &fmb_scenes(&Includes::repo()),
            "studio generate fmb --repo",
        );
    }

    #[test]
    fn the_oval_is_shorter_and_fits_only_its_own_slot() {
        // The grasp from the tray (the fingertips 6.4 cm above the object's bottom, 6 mm above
        // the tray's walls) holds the square peg by 14 mm, the oval by its top 6 mm.
        let fingertips = 0.064;
        assert!(fingertips - TRAY_WALL_M >= 0.006 - 1e-9);
        assert!(SQUARE_H_M - fingertips > 0.013);
        let oval_overlap = Object::Oval.rest_m() + OVAL_H_M - fingertips;
        assert!(
            (0.004..0.008).contains(&oval_overlap),
            "{oval_overlap} m of the oval in the fingers"
        );
        // The slot's block sits beside the square hole's along y, touching it (the oval slides
        // from one onto the other, stepping down; the module's asserts keep the sizes).
        assert_eq!(OVAL_HOLE_M[0], 0.0);
        assert_eq!(
            OVAL_HOLE_M[1],
            SQUARE_HOLE.outer_half_m + OVAL_HOLE.outer_half_m
        );
    }

    #[test]
    fn the_regrasp_clears_the_palm_and_the_board() {
        // Regrasped with the fingertips 4.4 cm above its bottom, the palm (4.6 cm above the
        // fingertips) clears the square-circle's boss, and pushed home the fingertips stay
        // above the board's face; the fixture's walls stay below the fingers.
        let fingertips = 0.044;
        assert!(fingertips + 0.046 - Object::SquareCircle.height_m() >= 0.003);
        assert!(fingertips - SQUARE_HOLE.depth_m - SQUARE_HOLE.recess_m >= 0.003);
        let oval_fingertips = fingertips - Object::Oval.rest_m();
        assert!(oval_fingertips - OVAL_HOLE.depth_m - OVAL_HOLE.recess_m >= 0.003);
        assert!(fingertips - FIXTURE_WALL_M >= 0.02);
    }
}

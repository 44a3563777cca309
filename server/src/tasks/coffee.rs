//! The coffee machine (paper Sec. VI-E, Fig. 10): a portafilter in the hand is inserted into
//! the machine's group head from below and turned ≈ 45° to lock it, the machine standing high
//! and far out, where the arm works near its joints' limits.
//!
//! The group head is a bayonet: a lip plate (the head's underside, 4 mm thick) with a
//! rectangular opening the portafilter's lug passes through only square to it, and above the
//! lip a ring that turns in the head (`group_ring`, a hinge about the head's axis, its stop at
//! [`RING_STOP_RAD`]) with a socket the lug enters. The portafilter's lug stands on a round neck
//! a little taller than the lip is thick: seated (the basket's top against the lip), the lug is
//! above the lip and turns the ring with it, and once turned its ends are over the lip — the
//! portafilter cannot fall out, as a real one cannot. The ring turns stiffly (friction and
//! damping, no spring: a gasket holds it where it was turned).
//!
//! The hand holds the handle 6.5 cm from the basket's axis (its fingertips; the pads along
//! 4.6 cm of the handle), pointing at the machine: the turn is about an axis the hand is not
//! on, the rotation primitive's model as the paper's Fig. 10 draws it.
//!
//! Frames: the machine (a mocap body a task moves and turns) has its origin at the centre of
//! the lip's underside on the head's axis, z up, x pointing into the machine; the group head
//! (`group`) is the same point turned over (z up into the head), the frame of the success box.
//! The portafilter (`portafilter`, a free body) has its origin at the centre of its basket's
//! top, z up, its handle along −x. The scenes are written by [`coffee_scenes`] (`studio
//! generate coffee --repo`); a test keeps the committed ones equal to it.

use super::generate::{Includes, indent};
use super::lock::{Socket, bx, chamfered_socket};
use super::stickers::sticker_assets;

/// Where a machine stands: the lip's centre on the head's axis (base frame, m) and its turn
/// about the vertical, degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MachinePose {
    pub pos_m: [f64; 3],
    pub yaw_deg: f64,
}

/// The two poses: to the arm's right, its front facing +y (the hand reaches along −y, pointing
/// at it), high; and 6 cm further right, 2 cm nearer, 3 cm higher, turned 10° away —
/// both where the arm reaches with little room in its joints.
pub const POSES: [MachinePose; 2] = [
    MachinePose {
        pos_m: [0.50, -0.15, 0.46],
        yaw_deg: -90.0,
    },
    MachinePose {
        pos_m: [0.48, -0.21, 0.49],
        yaw_deg: -100.0,
    },
];

/// The lug: its half sizes (x across, y along; the basket's axis is z) and the round neck it
/// stands on (radius, height), m. Pushed up through the lip, the lug clears the lip's top
/// (and can turn) once it has risen 6 mm, before breaking-contact ([`BCE_M`]) ends the slide
/// that found the opening; the basket meets the lip at 10 mm, after it.
pub const LUG_HALF_M: [f64; 3] = [0.0065, 0.019, 0.002];
pub const NECK_R_M: f64 = 0.0065;
pub const NECK_H_M: f64 = 0.006;
/// The coffee-machine profile's breaking-contact distance (Table V), m.
pub const BCE_M: f64 = 0.008;
/// The basket: radius and height, m.
pub const BASKET_R_M: f64 = 0.028;
pub const BASKET_H_M: f64 = 0.025;
/// The handle: from the basket's side out along −x, this long; its half width (y) and half
/// thickness (z, between the fingers: they close vertically, so that the press up the
/// basket's axis, 6.5 cm ahead of them, is held by the pads' faces, not by friction turning
/// in them); its centre this far below the basket's top (the upper finger stays below the
/// lip as it swings round under the head), m. It ends where the fingers' pads do, 4 cm short
/// of the palm.
pub const HANDLE_LENGTH_M: f64 = 0.08;
pub const HANDLE_HALF_M: [f64; 2] = [0.011, 0.008];
pub const HANDLE_DROP_M: f64 = 0.026;
/// Where the fingertips (the TCP) hold the handle: this far from the basket's axis, m.
pub const GRIP_R_M: f64 = 0.065;
/// The fingers' pads' half width (the robot's model), m.
pub const PAD_HALF_WIDTH_M: f64 = 0.01;
/// The grip's ribs: half size (square section) and clearance to the pads, m.
pub const RIB_HALF_M: f64 = 0.001;
pub const RIB_CLEARANCE_M: f64 = 0.0005;
/// The lip's thickness, m (steel); its opening is the lug with 0.7 mm a side, chamfered 1 mm;
/// the ring's socket the same, 9 mm deep.
pub const LIP_M: f64 = 0.002;
pub const OPENING: Socket = Socket {
    half_m: [0.0072, 0.0197],
    depth_m: LIP_M,
    chamfer_m: 0.001,
    recess_m: 0.0,
    outer_half_m: HEAD_HALF_M,
};
pub const RING_SOCKET: Socket = Socket {
    half_m: [0.0072, 0.0197],
    depth_m: 0.009,
    chamfer_m: 0.001,
    recess_m: 0.0,
    outer_half_m: RING_HALF_M,
};
/// The ring's face stands this far above the lip's top (they do not touch), m.
pub const RING_GAP_M: f64 = 0.0003;
/// The ring's half size (square, for boxes) and the head's round it, m.
pub const RING_HALF_M: f64 = 0.03;
pub const HEAD_HALF_M: f64 = 0.05;
/// The ring turns from 0 to its stop, rad (47°), anticlockwise seen from above; the stop
/// gives as a gasket does (a soft joint limit).
pub const RING_STOP_RAD: f64 = 0.82;

// The lug fits the opening and the socket, and the neck turns in the opening. Risen by the
// lug's height and the lip's (and 1.5 mm to spare), before breaking-contact, the lug is above
// the lip; the basket meets the lip 1.5 mm or more after breaking-contact; seated, the lug's
// top stays below the ring socket's bottom.
const _: () = assert!(LUG_HALF_M[0] < OPENING.half_m[0] && LUG_HALF_M[1] < OPENING.half_m[1]);
const _: () = assert!(NECK_R_M < OPENING.half_m[0]);
const _: () = assert!(2.0 * LUG_HALF_M[2] + LIP_M + 0.0015 <= BCE_M);
const _: () = assert!(NECK_H_M + 2.0 * LUG_HALF_M[2] >= BCE_M + 0.0015);
const _: () = assert!(NECK_H_M > LIP_M + RING_GAP_M);
const _: () =
    assert!(NECK_H_M + 2.0 * LUG_HALF_M[2] < LIP_M + RING_GAP_M + RING_SOCKET.depth_m - 0.0005);
// The fingertips clear the basket and the head (the head's corner at 45° is the farthest).
const _: () = assert!(GRIP_R_M - BASKET_R_M > 0.03);

/// The machine's look: its body's colour and the stickers on its front.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Look {
    pub body_rgba: &'static str,
    pub stickers: [usize; 4],
}

pub const LOOK: Look = Look {
    body_rgba: "0.2 0.2 0.22 1",
    stickers: [0, 1, 2, 3],
};

/// The portafilter's geoms, its origin at the basket's top centre.
fn portafilter() -> Vec<String> {
    let part = "class=\"object\" density=\"800\" friction=\"0.3 0.005 0.0001\" \
                solref=\"0.002 1\" solimp=\"0.95 0.99 0.0005\"";
    let steel = "0.75 0.75 0.78 1";
    let [lx, ly, lz] = LUG_HALF_M;
    let [hy, hz] = HANDLE_HALF_M;
    let hx = HANDLE_LENGTH_M / 2.0;
    vec![
        format!(
            "<geom name=\"basket\" type=\"cylinder\" size=\"{BASKET_R_M} {:.4}\" pos=\"0 0 {:.4}\" rgba=\"{steel}\" {part}/>",
            BASKET_H_M / 2.0,
            -BASKET_H_M / 2.0
        ),
        format!(
            "<geom name=\"neck\" type=\"cylinder\" size=\"{NECK_R_M} {:.5}\" pos=\"0 0 {:.5}\" rgba=\"{steel}\" {part}/>",
            NECK_H_M / 2.0,
            NECK_H_M / 2.0
        ),
        format!(
            "<geom name=\"lug\" type=\"box\" size=\"{lx} {ly} {lz}\" pos=\"0 0 {:.5}\" rgba=\"0.6 0.6 0.62 1\" {part}/>",
            NECK_H_M + lz
        ),
        // The handle: black plastic, 4 mm thicker than the fingers' target opening (they
        // squeeze it, as the door lock's key bow).
        format!(
            "<geom name=\"handle\" type=\"box\" size=\"{hx:.4} {hy} {hz}\" pos=\"{:.4} 0 {:.4}\" rgba=\"0.1 0.1 0.1 1\" {part}/>",
            -(BASKET_R_M - 0.002 + hx),
            -HANDLE_DROP_M
        ),
    ]
    .into_iter()
    .chain(grip_ribs(part))
    .collect()
}

/// The handle's grip: a rib either side of each finger's pad, above and below the handle, so
/// that the hand cannot turn about the fingers' closing axis without the pad's ends meeting
/// a rib (a moulded grip; friction alone, a few newtons' squeeze on a pad, holds a tenth of a
/// newton-metre there, and a turn about a model still wrong asks for more).
fn grip_ribs(part: &str) -> Vec<String> {
    let [_, hz] = HANDLE_HALF_M;
    // Along the pads, from the handle's end (short of the palm) to past the fingertips.
    let (x0, x1) = (-(BASKET_R_M - 0.002 + HANDLE_LENGTH_M), -GRIP_R_M + 0.003);
    let y = PAD_HALF_WIDTH_M + RIB_CLEARANCE_M + RIB_HALF_M;
    let mut v = Vec::new();
    for z in [
        -HANDLE_DROP_M + hz + RIB_HALF_M,
        -HANDLE_DROP_M - hz - RIB_HALF_M,
    ] {
        for side in [1.0, -1.0] {
            v.push(format!(
                "<geom type=\"box\" size=\"{:.4} {RIB_HALF_M} {RIB_HALF_M}\" pos=\"{:.4} {:.4} {z:.4}\" rgba=\"0.15 0.15 0.15 1\" {part}/>",
                (x1 - x0) / 2.0,
                (x0 + x1) / 2.0,
                side * y
            ));
        }
    }
    v
}

/// The MJCF scene of the machine at `pose`.
pub fn coffee_scene(name: &str, pose: &MachinePose, look: &Look, inc: &Includes) -> String {
    let [px, py, pz] = pose.pos_m;
    let yaw = pose.yaw_deg.to_radians();
    let steel = "0.7 0.7 0.72 1";
    // The head: the lip (the opening, its socket's bottom left off: the lug passes through),
    // and above it the walls round the ring and the head's top.
    let mut head = chamfered_socket(&OPENING, "head", steel);
    head.pop();
    let above = LIP_M + 0.025;
    let wall = (HEAD_HALF_M - RING_HALF_M) / 2.0 - 0.001;
    let mid = HEAD_HALF_M - wall;
    let wz = -(LIP_M + 0.0125);
    head.extend([
        bx("head", [mid, 0.0, wz], [wall, HEAD_HALF_M, 0.0125], steel),
        bx("head", [-mid, 0.0, wz], [wall, HEAD_HALF_M, 0.0125], steel),
        bx(
            "head",
            [0.0, mid, wz],
            [HEAD_HALF_M - 2.0 * wall, wall, 0.0125],
            steel,
        ),
        bx(
            "head",
            [0.0, -mid, wz],
            [HEAD_HALF_M - 2.0 * wall, wall, 0.0125],
            steel,
        ),
        bx(
            "head",
            [0.0, 0.0, -above - 0.005],
            [HEAD_HALF_M, HEAD_HALF_M, 0.005],
            steel,
        ),
    ]);
    let ring = chamfered_socket(&RING_SOCKET, "ring", "0.5 0.5 0.52 1");
    // The machine's body behind the head (from the table to above it) and its front face with
    // the stickers the wrist camera aligns by, below the head.
    let (front, back) = (HEAD_HALF_M, HEAD_HALF_M + 0.2);
    let top = 0.06;
    let mut body = vec![bx(
        "head",
        [(front + back) / 2.0, 0.0, (top - pz) / 2.0],
        [(back - front) / 2.0, 0.13, (top + pz) / 2.0],
        look.body_rgba,
    )];
    for (k, (y, z)) in [
        (-0.075, -0.07),
        (0.075, -0.07),
        (-0.075, -0.17),
        (0.075, -0.17),
    ]
    .into_iter()
    .enumerate()
    {
        body.push(format!(
            "<geom class=\"sticker\" type=\"box\" size=\"0.0004 0.035 0.035\" pos=\"{:.4} {y:.3} {z:.3}\" material=\"sticker_{}\"/>",
            front - 0.0004,
            look.stickers[k]
        ));
    }
    // A drip tray on the table below the head.
    body.push(bx(
        "head",
        [0.0, 0.0, 0.01 - pz],
        [0.08, 0.1, 0.01],
        "0.3 0.3 0.32 1",
    ));
    format!(
        r#"<!-- Coffee machine {name}: generated by `studio generate coffee` (edit the generator,
     server/src/tasks/coffee.rs, not this). The group head's lip at ({px}, {py}, {pz}) m, the
     machine turned {yd}° about the vertical; the portafilter in the hand at the start. -->
<mujoco model="coffee_machine_{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <include file="{robot}"/>
  <asset>
{stickers}
  </asset>
  <default>
    <!-- Hard contacts (a soft one lets the 0.7 mm fit turn through its walls). The head and the
         ring do not touch each other, only the portafilter. The ring's stop is the gasket's:
         it gives (30 ms), so the turn is not ended by a knock. -->
    <default class="head">
      <geom contype="1" conaffinity="2" condim="3" friction="0.3 0.005 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005"/>
    </default>
    <default class="ring">
      <geom contype="4" conaffinity="2" condim="3" friction="0.2 0.005 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005"/>
    </default>
    <default class="sticker">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>
  <worldbody>
    <light pos="0.5 -0.8 2.0" dir="-0.2 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" class="world" type="box" size="0.8 0.6 0.02" pos="0.3 0 -0.02"/>
    <!-- The machine: a mocap body, so that a task can perturb where it stands. -->
    <body name="machine" pos="{px} {py} {pz}" euler="0 0 {yaw:.6}" mocap="true">
{body}      <!-- The group head, turned over: z up into the head, the lip's underside at 0. -->
      <body name="group" euler="3.14159265 0 0">
{head}        <!-- The ring turns in the head above the lip (it touches only the portafilter). -->
        <body name="ring" pos="0 0 {ring_z:.5}">
          <joint name="group_ring" type="hinge" axis="0 0 -1" range="0 {stop}" damping="0.05" frictionloss="0.08" armature="0.002" solreflimit="0.03 1"/>
{ring}        </body>
      </body>
    </body>
    <!-- The portafilter, in the hand at the start (origin: the basket's top centre, z up, the
         handle along -x). -->
    <body name="portafilter" pos="0.3 0.3 0.05">
      <freejoint name="portafilter_free"/>
{pf}    </body>
  </worldbody>
</mujoco>
"#,
        yd = pose.yaw_deg,
        robot = inc.robot,
        stickers = sticker_assets(&inc.textures),
        body = indent(&body, 6),
        head = indent(&head, 8),
        ring = indent(&ring, 10),
        ring_z = -(LIP_M + RING_GAP_M),
        stop = RING_STOP_RAD,
        pf = indent(&portafilter(), 6),
    )
}

/// The family's scene files, one per pose.
pub fn coffee_scenes(inc: &Includes) -> Vec<(String, String)> {
    POSES
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let name = format!("pose{}", k + 1);
            (
                format!("scene_{name}.xml"),
                coffee_scene(&name, p, &LOOK, inc),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_scenes_are_the_generators_output() {
        super::super::generate::assert_committed(
            "coffee_machine",
            &coffee_scenes(&Includes::repo()),
            "studio generate coffee --repo",
        );
    }

    #[test]
    fn breaking_contact_is_the_profiles() {
        let bce = robot_bridge::profile("coffee_machine")
            .unwrap()
            .thresholds
            .bce_m;
        assert_eq!(bce, BCE_M);
    }

    #[test]
    fn the_lug_is_held_by_the_lip_once_turned() {
        // Turned to the ring's stop, the lug's ends lie beyond the opening: over the lip.
        let [ox, oy] = OPENING.half_m;
        let (s, c) = RING_STOP_RAD.sin_cos();
        // The farthest the opening reaches along the lug's turned long axis.
        let reach = (ox / s).min(oy / c);
        assert!(
            LUG_HALF_M[1] - reach > 0.006,
            "the lug's ends over the lip by only {:.1} mm",
            (LUG_HALF_M[1] - reach) * 1e3
        );
    }
}

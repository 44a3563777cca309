//! The FurnitureBench one-leg family (paper Sec. VI-G, Fig. 14b): a table leg standing in a
//! stand, a tabletop board with the leg's threaded socket. The robot grasps the leg, carries it
//! to the board, slides its tip on the board into the socket, regrasps it (the hand turned
//! back, for room to turn), and screws it in.
//!
//! The thread is modelled in the scene: the socket is cut into a plug that turns in the board
//! (`thread_turn`) and sinks as it turns (`thread_sink`, coupled to the turn by an equality
//! constraint: 1.75 mm a turn, an M12 leg bolt's pitch), to a stop at 120° — the leg tight. The leg's square tip fits the
//! socket with 1 mm a side; its mouth is chamfered, as the door lock's keyhole is (the same
//! geometry, [`super::lock::chamfered_socket`]).
//!
//! Frames: the stand's and the board's (mocap bodies a task moves together: the leg is put in
//! the stand where the stand is, and the board is fixed beside it); the socket's plug has its
//! origin at the centre of its face, z up. The scene is written by [`one_leg_scene`] (`studio
//! generate one-leg --repo`); a test keeps the committed one equal to it.

use super::generate::Includes;
use super::lock::{Socket, bx, chamfered_socket};
use super::stickers::sticker_assets;

/// Where the stand holds the leg (base frame, m): its floor's centre.
pub const STAND_M: [f64; 3] = [0.42, -0.15, 0.0];
/// Where the board's socket is (base frame, m): the centre of the plug's face.
pub const SOCKET_M: [f64; 3] = [0.52, 0.06, 0.03];
/// The leg's body and tip half sizes (square), m, and their lengths.
pub const LEG_HALF_M: f64 = 0.011;
pub const LEG_LENGTH_M: f64 = 0.11;
pub const TIP_HALF_M: f64 = 0.006;
pub const TIP_LENGTH_M: f64 = 0.02;
/// The socket: 1 mm a side round the tip, 12 mm deep, its mouth chamfered 3 mm.
pub const SOCKET: Socket = Socket {
    half_m: [0.007, 0.007],
    depth_m: 0.012,
    chamfer_m: 0.003,
    recess_m: 0.0003,
    outer_half_m: 0.02,
};
/// The thread: the plug sinks this far per radian it turns (an M12 leg bolt's 1.75 mm a turn),
/// to its stop, rad.
pub const PITCH_M_PER_RAD: f64 = 0.00175 / std::f64::consts::TAU;
pub const THREAD_STOP_RAD: f64 = 2.094;
/// The stand's floor top above the table, m, and its cup's inner half size and height.
const STAND_FLOOR_M: f64 = 0.004;
const CUP_IN_M: f64 = 0.0125;
const CUP_H_M: f64 = 0.03;

// The leg stands in its cup with room to come out, and its tip's diagonal turns within the
// board's opening (the plug's outer edge).
const _: () = assert!(LEG_HALF_M < CUP_IN_M);
const _: () = assert!(TIP_HALF_M * std::f64::consts::SQRT_2 < SOCKET.outer_half_m);

fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// The MJCF scene.
pub fn one_leg_scene(inc: &Includes) -> String {
    let board_rgba = "0.8 0.7 0.55 1";
    let steel = "0.6 0.6 0.62 1";
    let [sx, sy, sz] = SOCKET_M;
    let [tx, ty, tz] = STAND_M;
    // The board, its top at the socket's face, a square opening round the plug.
    let o = SOCKET.outer_half_m;
    let (bh, thick) = (0.12, sz / 2.0);
    let mut board = Vec::new();
    for (pos, half) in [
        ([(bh + o) / 2.0, 0.0], [(bh - o) / 2.0, bh]),
        ([-(bh + o) / 2.0, 0.0], [(bh - o) / 2.0, bh]),
        ([0.0, (bh + o) / 2.0], [o, (bh - o) / 2.0]),
        ([0.0, -(bh + o) / 2.0], [o, (bh - o) / 2.0]),
    ] {
        board.push(bx(
            "board",
            [pos[0], pos[1], -thick],
            [half[0], half[1], thick],
            board_rgba,
        ));
    }
    // Stickers on the board, round the socket, for the wrist camera.
    for (k, (x, y)) in [(-0.07, 0.07), (-0.07, -0.07), (0.07, -0.07), (0.07, 0.07)]
        .into_iter()
        .enumerate()
    {
        board.push(format!(
            "<geom class=\"sticker\" type=\"box\" size=\"0.03 0.03 0.0004\" pos=\"{x:.3} {y:.3} 0.0004\" material=\"sticker_{}\"/>",
            [0, 1, 2, 3][k]
        ));
    }
    // The stand: a floor and a square cup round the leg's foot, with two stickers beside it.
    let mut stand = vec![bx(
        "board",
        [0.0, 0.0, STAND_FLOOR_M / 2.0],
        [0.04, 0.04, STAND_FLOOR_M / 2.0],
        steel,
    )];
    let (a, t) = (CUP_IN_M, 0.005);
    for (pos, half) in [
        ([a + t / 2.0, 0.0], [t / 2.0, a + t]),
        ([-(a + t / 2.0), 0.0], [t / 2.0, a + t]),
        ([0.0, a + t / 2.0], [a, t / 2.0]),
        ([0.0, -(a + t / 2.0)], [a, t / 2.0]),
    ] {
        stand.push(bx(
            "board",
            [pos[0], pos[1], STAND_FLOOR_M + CUP_H_M / 2.0],
            [half[0], half[1], CUP_H_M / 2.0],
            steel,
        ));
    }
    for (k, y) in [-0.065, 0.065].into_iter().enumerate() {
        stand.push(format!(
            "<geom class=\"sticker\" type=\"box\" size=\"0.025 0.025 0.0004\" pos=\"-0.06 {y:.3} 0.0004\" material=\"sticker_{}\"/>",
            [4, 5][k]
        ));
    }
    let plug = chamfered_socket(&SOCKET, "plug", steel);
    let indent = |v: &[String], n: usize| {
        v.iter()
            .map(|g| format!("{}{g}\n", " ".repeat(n)))
            .collect::<String>()
    };
    let leg_z = round6(tz + STAND_FLOOR_M);
    format!(
        r#"<!-- FurnitureBench one-leg: generated by `studio generate one-leg` (edit the generator,
     server/src/tasks/one_leg.rs, not this). The leg stands in its stand; the board's socket
     ({sk:.0} mm square, {sd:.0} mm deep) turns and sinks as a thread does, 1.75 mm a turn, to a
     stop at {stop:.0}°. -->
<mujoco model="one_leg">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <include file="{robot}"/>
  <asset>
{stickers}
  </asset>
  <default>
    <!-- The board is wood: a touch softer than the steel plug. -->
    <default class="board">
      <geom contype="1" conaffinity="2" condim="3" friction="0.15 0.005 0.0001" solref="0.01 1" solimp="0.9 0.95 0.001"/>
    </default>
    <default class="plug">
      <geom contype="4" conaffinity="2" condim="3" friction="0.2 0.005 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005"/>
    </default>
    <default class="sticker">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>
  <worldbody>
    <light pos="0.5 -0.8 2.0" dir="-0.2 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" class="world" type="box" size="0.8 0.6 0.02" pos="0.3 0 -0.02"/>
    <!-- The stand and the board: mocap bodies, moved together when a task perturbs them. -->
    <body name="stand" pos="{tx} {ty} {tz}" mocap="true">
{stand}    </body>
    <body name="board" pos="{sx} {sy} {sz}" mocap="true">
{board}      <!-- The thread: the plug turns (clockwise seen from above) and sinks with it. -->
      <body name="thread">
        <joint name="thread_turn" type="hinge" axis="0 0 -1" range="0 {stop_rad:.4}" damping="0.05" frictionloss="0.05" armature="0.001"/>
        <joint name="thread_sink" type="slide" axis="0 0 1" range="-0.01 0.001" armature="0.01"/>
{plug}      </body>
    </body>
    <!-- The leg (origin: its tip's bottom, z along it): the square tip, the body above. -->
    <body name="leg" pos="{tx} {ty} {leg_z}">
      <freejoint name="leg_free"/>
      <geom name="leg_tip" class="object" type="box" size="{th} {th} {tl2:.4}" pos="0 0 {tl2:.4}" density="600" rgba="0.5 0.5 0.52 1" friction="0.2 0.005 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005"/>
      <geom name="leg_body" class="object" type="box" size="{lh} {lh} {ll2:.4}" pos="0 0 {lz:.4}" density="500" rgba="0.9 0.88 0.82 1" condim="4" friction="1.2 0.05 0.0005" solref="0.002 1"/>
    </body>
  </worldbody>
  <equality>
    <!-- The thread: thread_sink = −pitch · thread_turn. -->
    <joint joint1="thread_sink" joint2="thread_turn" polycoef="0 {pitch:.7} 0 0 0" solref="0.002 1"/>
  </equality>
</mujoco>
"#,
        sk = 2000.0 * SOCKET.half_m[0],
        sd = SOCKET.depth_m * 1000.0,
        stop = THREAD_STOP_RAD.to_degrees(),
        robot = inc.robot,
        stickers = sticker_assets(&inc.textures),
        stand = indent(&stand, 6),
        board = indent(&board, 6),
        plug = indent(&plug, 8),
        stop_rad = THREAD_STOP_RAD,
        th = TIP_HALF_M,
        tl2 = TIP_LENGTH_M / 2.0,
        lh = LEG_HALF_M,
        ll2 = LEG_LENGTH_M / 2.0,
        lz = TIP_LENGTH_M + LEG_LENGTH_M / 2.0,
        pitch = -PITCH_M_PER_RAD,
    )
}

/// The family's scene files.
pub fn one_leg_scenes(inc: &Includes) -> Vec<(String, String)> {
    vec![("scene.xml".to_string(), one_leg_scene(inc))]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_scene_is_the_generators_output() {
        super::super::generate::assert_committed(
            "one_leg",
            &one_leg_scenes(&Includes::repo()),
            "studio generate one-leg --repo",
        );
    }

    #[test]
    fn the_tip_fits_the_socket_and_the_leg_stays_clear_of_the_board_as_it_sinks() {
        let clearance = SOCKET.half_m[0] - TIP_HALF_M;
        assert!(
            clearance > 0.0 && clearance <= 0.001,
            "{clearance} m a side"
        );
        // Screwed home, the leg's shoulder (the tip's top) stays above the board's face.
        let sunk = PITCH_M_PER_RAD * THREAD_STOP_RAD;
        assert!(TIP_LENGTH_M - SOCKET.depth_m - sunk > 0.003);
    }
}

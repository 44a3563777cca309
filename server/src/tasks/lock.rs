//! The door-lock family (paper Sec. VI-D, Fig. 12): a lock cylinder with a keyhole on a
//! mounting plate tilted away from the table plane, the key in the hand at the start. The
//! key's blade (8.2 × 2.2 mm) fits the keyhole
//! (8.6 × 2.6 mm, 12 mm deep) with 0.2 mm a side; once in, turning the key 120° turns the plug
//! to its stop, which toggles the lock (the success predicate: the plug past 100°).
//!
//! Lock 1 and Lock 2 differ as the paper's do: Lock 2 stands taller from its plate (its face
//! 25 mm proud of it instead of 10 mm) and looks different (another colour, other stickers).
//! Each is mounted in two poses. Every scene is written by [`lock_scene`] (`studio generate
//! locks --repo`); a test keeps the committed ones equal to it.
//!
//! The mount's frame: origin at the keyhole's centre on the plug's face, z out of the face,
//! the keyhole's long side along x. The keyhole's mouth is chamfered ([`CHAMFER_M`]): a blade
//! that lands within 1.5 mm of it slides in.

use super::generate::{Includes, indent};
use super::stickers::sticker_assets;

/// A lock: how far its face stands from the plate, and how it looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LockParams {
    /// The plug's face above the plate's surface, m.
    pub proud_m: f64,
    pub plate_rgba: &'static str,
    pub housing_rgba: &'static str,
    /// The stickers on the plate (indices into the sticker set).
    pub stickers: [usize; 4],
}

/// Where a lock is mounted: Lock 1's keyhole centre (base frame, m; a taller lock's stands out
/// further along the face's normal, its plate in the same place) and the mount's orientation
/// (MuJoCo `euler`, x-y-z, degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MountPose {
    pub pos_m: [f64; 3],
    pub euler_deg: [f64; 3],
}

pub const LOCK_1: LockParams = LockParams {
    proud_m: 0.010,
    plate_rgba: "0.55 0.6 0.65 1",
    housing_rgba: "0.8 0.7 0.3 1",
    stickers: [0, 1, 2, 3],
};

pub const LOCK_2: LockParams = LockParams {
    proud_m: 0.025,
    plate_rgba: "0.35 0.25 0.2 1",
    housing_rgba: "0.7 0.72 0.75 1",
    stickers: [4, 5, 2, 0],
};

/// The two mounting poses: the plate tilted 20° towards the robot; and 4 cm to the side,
/// tilted 20° towards the robot and 10° sideways, turned 10°.
pub const POSES: [MountPose; 2] = [
    MountPose {
        pos_m: [0.47, 0.0, 0.16],
        euler_deg: [0.0, -20.0, 0.0],
    },
    MountPose {
        pos_m: [0.46, 0.04, 0.16],
        euler_deg: [10.0, -20.0, 10.0],
    },
];

/// The four variants: (name, lock, pose).
pub const LOCK_VARIANTS: [(&str, LockParams, usize); 4] = [
    ("lock1_pose1", LOCK_1, 0),
    ("lock1_pose2", LOCK_1, 1),
    ("lock2_pose1", LOCK_2, 0),
    ("lock2_pose2", LOCK_2, 1),
];

/// Keyhole half sizes (x, y) and depth, m: deep enough to turn the plug by, shallow enough that
/// a key pushed on to its bottom after it dropped in (by breaking-contact's 7 mm) moves less
/// along the turn's axis than breaking-contact again.
pub const KEYHOLE: (f64, f64, f64) = (0.0043, 0.0013, 0.012);
/// The keyhole's mouth is chamfered 45° this deep (and this much wider on each side), m.
pub const CHAMFER_M: f64 = 0.0015;
/// The plug's face lies this far below the housing's, m: a key sliding from the housing onto
/// the plug steps down instead of catching on the seam of two coplanar faces.
pub const PLUG_RECESS_M: f64 = 0.0003;
/// The plug's half size (a square cylinder, for boxes), m.
const PLUG: f64 = 0.015;
/// The housing around the plug: its inner half size and outer. The plug and the housing do not
/// touch each other (collision bits), so the housing meets the plug without a gap that a key
/// sliding across the face would catch in.
const HOUSING_IN: f64 = PLUG;
const HOUSING_OUT: f64 = 0.026;
/// The plug turns from 0 to its stop, rad (122°), clockwise seen from the front (about the
/// mount's −z): the way the hand turns with joint 7 room to spare from the task's start.
pub const PLUG_STOP_RAD: f64 = 2.129;

fn round6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

pub(super) fn bx(class: &str, pos: [f64; 3], half: [f64; 3], rgba: &str) -> String {
    format!(
        "<geom class=\"{class}\" type=\"box\" size=\"{:.5} {:.5} {:.5}\" pos=\"{:.5} {:.5} {:.5}\" rgba=\"{rgba}\"/>",
        half[0], half[1], half[2], pos[0], pos[1], pos[2]
    )
}

/// Four 5 mm walls (class `class`) round the rectangle of half sizes `inner` about the origin,
/// their middles at height `z`, `half_h` half high: a cup's or a pocket's sides.
pub(super) fn wall_ring(
    class: &str,
    inner: [f64; 2],
    z: f64,
    half_h: f64,
    rgba: &str,
) -> Vec<String> {
    let ([a, b], t) = (inner, 0.005);
    [
        ([a + t / 2.0, 0.0], [t / 2.0, b + t]),
        ([-(a + t / 2.0), 0.0], [t / 2.0, b + t]),
        ([0.0, b + t / 2.0], [a, t / 2.0]),
        ([0.0, -(b + t / 2.0)], [a, t / 2.0]),
    ]
    .into_iter()
    .map(|(pos, half)| bx(class, [pos[0], pos[1], z], [half[0], half[1], half_h], rgba))
    .collect()
}

/// A rectangular socket cut into a square block's face (the face at z = −`recess_m`, the
/// socket along −z): its half sizes, depth, the 45° chamfer of its mouth, and the block's half
/// size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Socket {
    pub half_m: [f64; 2],
    pub depth_m: f64,
    pub chamfer_m: f64,
    pub recess_m: f64,
    pub outer_half_m: f64,
}

/// The geoms of `socket` (class `class`): four walls around it below its mouth, the face
/// around the mouth, the mouth chamfered 45° (a part within the chamfer of the socket slides
/// in), and the bottom — the lock's keyhole in its plug, the one-leg board's threaded socket.
pub fn chamfered_socket(socket: &Socket, class: &str, rgba: &str) -> Vec<String> {
    let [sx, sy] = socket.half_m;
    let (depth, c, recess, outer) = (
        socket.depth_m,
        socket.chamfer_m,
        socket.recess_m,
        socket.outer_half_m,
    );
    let w = |pos: [f64; 3], half: [f64; 3]| bx(class, pos, half, rgba);
    let wall_h = (depth - c) / 2.0;
    let wall_z = -recess - c - wall_h;
    let face_z = -recess - c / 2.0;
    let (mx, my) = (sx + c, sy + c);
    let e = 0.001;
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let slope = |pos: [f64; 3], half: [f64; 3], euler: [f64; 3]| {
        format!(
            "<geom class=\"{class}\" type=\"box\" size=\"{:.5} {:.5} {:.5}\" pos=\"{:.5} {:.5} {:.5}\" euler=\"{:.5} {:.5} {:.5}\" rgba=\"{rgba}\"/>",
            half[0], half[1], half[2], pos[0], pos[1], pos[2], euler[0], euler[1], euler[2],
        )
    };
    let q = std::f64::consts::FRAC_PI_4;
    vec![
        // Walls of the socket.
        w(
            [(outer + sx) / 2.0, 0.0, wall_z],
            [(outer - sx) / 2.0, outer, wall_h],
        ),
        w(
            [-(outer + sx) / 2.0, 0.0, wall_z],
            [(outer - sx) / 2.0, outer, wall_h],
        ),
        w(
            [0.0, (outer + sy) / 2.0, wall_z],
            [sx, (outer - sy) / 2.0, wall_h],
        ),
        w(
            [0.0, -(outer + sy) / 2.0, wall_z],
            [sx, (outer - sy) / 2.0, wall_h],
        ),
        // The face around the mouth.
        w(
            [(outer + mx) / 2.0, 0.0, face_z],
            [(outer - mx) / 2.0, outer, c / 2.0],
        ),
        w(
            [-(outer + mx) / 2.0, 0.0, face_z],
            [(outer - mx) / 2.0, outer, c / 2.0],
        ),
        w(
            [0.0, (outer + my) / 2.0, face_z],
            [mx, (outer - my) / 2.0, c / 2.0],
        ),
        w(
            [0.0, -(outer + my) / 2.0, face_z],
            [mx, (outer - my) / 2.0, c / 2.0],
        ),
        // The chamfer: a box per edge whose face is the 45° slope from the socket's edge at
        // depth c to the mouth's edge on the face.
        slope(
            [0.0, sy + c / 2.0 + r * e, -recess - c / 2.0 - r * e],
            [mx, c * r, e],
            [q, 0.0, 0.0],
        ),
        slope(
            [0.0, -(sy + c / 2.0 + r * e), -recess - c / 2.0 - r * e],
            [mx, c * r, e],
            [-q, 0.0, 0.0],
        ),
        slope(
            [sx + c / 2.0 + r * e, 0.0, -recess - c / 2.0 - r * e],
            [c * r, my, e],
            [0.0, -q, 0.0],
        ),
        slope(
            [-(sx + c / 2.0 + r * e), 0.0, -recess - c / 2.0 - r * e],
            [c * r, my, e],
            [0.0, q, 0.0],
        ),
        w([0.0, 0.0, -recess - depth - 0.0025], [outer, outer, 0.0025]),
    ]
}

/// The MJCF scene of lock `p` mounted at `pose`.
pub fn lock_scene(name: &str, p: &LockParams, pose: &MountPose, inc: &Includes) -> String {
    let h = p.proud_m;
    let (sx, sy, depth) = KEYHOLE;
    let mut mount = Vec::new();
    // The plate, its surface `h` below the face.
    mount.push(bx(
        "lock",
        [0.0, 0.0, -h - 0.005],
        [0.07, 0.07, 0.005],
        p.plate_rgba,
    ));
    // The housing: a square frame around the plug from the plate up to the face.
    let (a, b) = (HOUSING_IN, HOUSING_OUT);
    let mid = (a + b) / 2.0;
    let half = (b - a) / 2.0;
    for (pos, hs) in [
        ([mid, 0.0], [half, b]),
        ([-mid, 0.0], [half, b]),
        ([0.0, mid], [a, half]),
        ([0.0, -mid], [a, half]),
    ] {
        mount.push(bx(
            "lock",
            [pos[0], pos[1], -h / 2.0],
            [hs[0], hs[1], h / 2.0],
            p.housing_rgba,
        ));
    }
    // The stickers on the plate, clear of the housing.
    let d = 0.048;
    for (k, (x, y)) in [(d, d), (-d, d), (-d, -d), (d, -d)].into_iter().enumerate() {
        mount.push(format!(
            "<geom class=\"sticker\" type=\"box\" size=\"0.02 0.02 0.0004\" pos=\"{x:.3} {y:.3} {:.5}\" material=\"sticker_{}\"/>",
            -h + 0.0004,
            p.stickers[k]
        ));
    }
    // The plug, turning about z: the keyhole chamfered into its face, and a mark on the face,
    // so that a picture shows the plug's turn.
    let mut plug = chamfered_socket(
        &Socket {
            half_m: [sx, sy],
            depth_m: depth,
            chamfer_m: CHAMFER_M,
            recess_m: PLUG_RECESS_M,
            outer_half_m: PLUG,
        },
        "plug",
        p.housing_rgba,
    );
    plug.push("<geom class=\"sticker\" type=\"box\" size=\"0.0015 0.004 0.0003\" pos=\"0 0.0105 0.0003\" rgba=\"0.8 0.1 0.1 1\"/>".to_string());
    let [ex, ey, ez] = pose.euler_deg.map(f64::to_radians);
    // The plate stays where the pose puts Lock 1's; a taller lock's face (and keyhole) stands
    // out from it by the difference, along the face's normal.
    let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), ex)
        * nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::y_axis(), ey)
        * nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), ez);
    let out = r * nalgebra::Vector3::z() * (h - LOCK_1.proud_m);
    let [px, py, pz] = [
        round6(pose.pos_m[0] + out.x),
        round6(pose.pos_m[1] + out.y),
        round6(pose.pos_m[2] + out.z),
    ];
    format!(
        r#"<!-- Door lock {name}: generated by `studio generate locks` (edit the generator,
     server/src/tasks/lock.rs, not this). The plug's face {proud:.0} mm proud of the plate;
     the keyhole {kx:.1} x {ky:.1} mm, {kd:.0} mm deep; the mount at ({px}, {py}, {pz}) m,
     turned ({e0}, {e1}, {e2})° (x-y-z). -->
<mujoco model="door_lock_{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <include file="{robot}"/>
  <asset>
{stickers}
  </asset>
  <default>
    <!-- Hard contacts: a soft one lets a 0.2 mm fit turn through its walls. -->
    <default class="lock">
      <geom contype="1" conaffinity="2" condim="3" friction="0.3 0.005 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005"/>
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
    <!-- A post from the table to the plate's back. -->
    <geom class="world" type="cylinder" size="0.02 {post:.4}" pos="{px} {py} {post:.4}" rgba="0.3 0.3 0.3 1"/>
    <!-- The mount: a mocap body, so that a task can perturb where the lock stands. -->
    <body name="mount" pos="{px} {py} {pz}" euler="{ex:.6} {ey:.6} {ez:.6}" mocap="true">
{mount}      <!-- The plug turns in the housing (it touches only the key); its stop at 122°. -->
      <body name="plug">
        <joint name="lock_plug" type="hinge" axis="0 0 -1" range="0 {stop:.3}" damping="0.02" frictionloss="0.02" armature="0.001"/>
{plug}      </body>
    </body>
    <!-- The key, in the hand at the start: the blade, and the bow for the fingers. Origin: the
         blade's tip; the blade along +z, its long side along x. -->
    <body name="key" pos="0.3 0.3 0.05">
      <freejoint name="key_free"/>
      <!-- The tip: narrower for its last 1.5 mm, as a key's is bevelled, so that a blade which
           finds the keyhole's mouth a fraction of a millimetre off is led in by it. -->
      <geom name="key_tip" class="object" type="box" size="0.0031 0.0007 0.00075" pos="0 0 -0.00075" density="800" rgba="0.85 0.75 0.35 1" friction="0.2 0.005 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005"/>
      <geom name="key_blade" class="object" type="box" size="0.0041 0.0011 0.0242" pos="0 0 0.0242" density="800" rgba="0.85 0.75 0.35 1" friction="0.2 0.005 0.0001" solref="0.002 1" solimp="0.95 0.99 0.0005"/>
      <!-- The bow is 4 mm thicker than the fingers' target opening: they squeeze it (some 6 N),
           so the key does not slide between the pads as its tip is dragged across the face. -->
      <geom name="key_bow" class="object" type="box" size="0.008 0.012 0.02" pos="0 0 0.0684" density="800" rgba="0.7 0.6 0.25 1" solref="0.002 1"/>
    </body>
  </worldbody>
</mujoco>
"#,
        proud = h * 1000.0,
        kx = 2000.0 * sx,
        ky = 2000.0 * sy,
        kd = depth * 1000.0,
        e0 = pose.euler_deg[0],
        e1 = pose.euler_deg[1],
        e2 = pose.euler_deg[2],
        robot = inc.robot,
        stickers = sticker_assets(&inc.textures),
        post = (pz - 0.03).max(0.01) / 2.0,
        mount = indent(&mount, 6),
        plug = indent(&plug, 8),
        stop = PLUG_STOP_RAD,
    )
}

/// The family's scene files: (file name, MJCF text) per variant.
pub fn lock_scenes(inc: &Includes) -> Vec<(String, String)> {
    LOCK_VARIANTS
        .iter()
        .map(|(name, lock, pose)| {
            (
                format!("scene_{name}.xml"),
                lock_scene(name, lock, &POSES[*pose], inc),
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
            "door_locks",
            &lock_scenes(&Includes::repo()),
            "studio generate locks --repo",
        );
    }

    #[test]
    fn the_key_fits_the_keyhole_with_well_under_a_millimetre_and_lock_2_stands_taller() {
        let scene = lock_scene("t", &LOCK_1, &POSES[0], &Includes::repo());
        // The blade's half sizes as the scene gives them.
        let blade = scene
            .lines()
            .find(|l| l.contains("name=\"key_blade\""))
            .and_then(|l| l.split("size=\"").nth(1))
            .and_then(|s| s.split('"').next())
            .unwrap();
        let half: Vec<f64> = blade.split(' ').map(|x| x.parse().unwrap()).collect();
        let (sx, sy, depth) = KEYHOLE;
        for (hole, key) in [(sx, half[0]), (sy, half[1])] {
            let clearance = hole - key;
            assert!(
                clearance > 0.0 && 2.0 * clearance < 0.001,
                "{clearance} m a side"
            );
        }
        // Deeper than the door-locks profile's breaking-contact distance, so a key that drops
        // in is felt to.
        let bce = robot_bridge::profile("door_locks")
            .unwrap()
            .thresholds
            .bce_m;
        assert!(depth > bce, "{depth} m deep, breaking-contact at {bce} m");
        let scene2 = lock_scene("t", &LOCK_2, &POSES[0], &Includes::repo());
        assert!(scene2.contains("25 mm proud") && scene.contains("10 mm proud"));
        assert_ne!(LOCK_1.stickers, LOCK_2.stickers, "another appearance");
        assert_ne!(LOCK_1.plate_rgba, LOCK_2.plate_rgba);
    }
}

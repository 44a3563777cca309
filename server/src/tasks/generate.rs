//! Task families: the scenes of the insertion puzzle and of the drawer, generated from a few
//! numbers, so that a policy can be tried on variants nobody tuned on (`studio generate`).
//!
//! **Puzzle.** A board with a keyed entry hole in its top plate and a square bore below,
//! crossed by two ledges (rings of short boxes) that each leave one gap. The grasped part is a
//! shaft with a lug at its bottom: it slides on the board into the entry hole (lug at the key,
//! 0°), drops until the lug lands on the first ledge, turns until the lug finds the gap, drops
//! to the second ledge, turns again and drops to the bottom. A variant is the two gaps' angles
//! and the ledges' depths; the contact sequence is the same for every valid one. The repository's
//! orange, green and blue scenes are this generator's output (`studio generate puzzle --repo`;
//! a test keeps them equal).
//!
//! **Drawer.** The cabinet (`cabinet.xml`) with the catch its handle's bolt hooks behind: the
//! latch angle is how far the handle must be pushed down before the bolt clears the catch.
//!
//! **Stickers.** Both carry the stickers of `stickers` for the wrist camera's SIFT: four on
//! the board's top plate around the entry hole, and a mat fixed to the cabinet's base in front
//! of it (what the camera sees from above the handle). They are plates that touch nothing.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::stickers::sticker_assets;
use super::style::Span;

/// What a generated scene refers to, as the scene file gives the paths: the robot, the
/// cabinet (drawers) and the folder of the stickers' images.
#[derive(Debug, Clone)]
pub struct Includes {
    pub robot: String,
    pub cabinet: String,
    pub textures: String,
}

impl Includes {
    /// The paths of the repository's own scenes (relative to `assets/tasks/<task>/`).
    pub fn repo() -> Self {
        Includes {
            robot: "../../robot/panda.xml".into(),
            cabinet: "cabinet.xml".into(),
            textures: "../../textures".into(),
        }
    }

    /// Absolute paths, for a scene written outside the repository.
    pub fn absolute() -> anyhow::Result<Self> {
        let assets = crate::paths::assets_dir();
        Ok(Includes {
            robot: include_path(&assets.join("robot/panda.xml"))?,
            cabinet: include_path(&assets.join("tasks/drawer/cabinet.xml"))?,
            textures: include_path(&assets.join("textures"))?,
        })
    }
}

/// Where the board stands (base frame, m) and its yaw, degrees: the lug points along the
/// hand's y axis and the fingers close along the slide.
const BOARD_XY: (f64, f64) = (0.45, 0.0);
const BOARD_TOP_Z: f64 = 0.12;
const BOARD_YAW_DEG: f64 = 170.0;
/// The entry opening in the board frame: x from, x to, |y|, m.
const HOLE: (f64, f64, f64) = (-0.0095, 0.021, 0.0095);
/// Half width of the square bore, m.
const BORE: f64 = 0.022;
/// Top of the bottom plate below the board top, m.
pub const PUZZLE_DEPTH_M: f64 = 0.095;
const RING_IN: f64 = 0.0105;
const RING_OUT: f64 = 0.022;
const RING_SEGMENTS: usize = 24;
/// Half the angular width of a ledge's gap, degrees.
pub const GAP_HALF_DEG: f64 = 50.0;
/// How far joint 7 can turn the part from the entry key, degrees (the start pose leaves it
/// this much room).
pub const MAX_TURN_DEG: f64 = 270.0;
/// The least turn between two stops of the lug, degrees: less, and the lug, landing inside the
/// next gap's window, drops straight through it (a different task).
pub const MIN_TURN_DEG: f64 = GAP_HALF_DEG + 10.0;
/// Room the lug needs below the last ledge to count as past it, m.
const BELOW_LAST_LEDGE_M: f64 = 0.02;

/// One puzzle variant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PuzzleParams {
    /// Angle of ledge 1's gap from the entry key, degrees.
    pub gap1_deg: f64,
    /// Angle of ledge 2's gap, degrees (beyond the first, turning the same way).
    pub gap2_deg: f64,
    /// Depth of ledge 1's top below the board top, m.
    pub ledge1_depth_m: f64,
    /// From ledge 1's top to ledge 2's, m.
    pub ledge_spacing_m: f64,
}

/// The repository's puzzle variants: name, parameters.
pub const PUZZLE_VARIANTS: [(&str, PuzzleParams); 3] = [
    (
        "orange",
        PuzzleParams {
            gap1_deg: 90.0,
            gap2_deg: 180.0,
            ledge1_depth_m: 0.035,
            ledge_spacing_m: 0.030,
        },
    ),
    (
        "green",
        PuzzleParams {
            gap1_deg: 135.0,
            gap2_deg: 270.0,
            ledge1_depth_m: 0.030,
            ledge_spacing_m: 0.035,
        },
    ),
    (
        "blue",
        PuzzleParams {
            gap1_deg: 180.0,
            gap2_deg: 270.0,
            ledge1_depth_m: 0.040,
            ledge_spacing_m: 0.025,
        },
    ),
];

impl PuzzleParams {
    /// Depth of the last ledge's top, m.
    pub fn last_ledge_m(&self) -> f64 {
        self.ledge1_depth_m + self.ledge_spacing_m
    }

    /// Refuses a variant that is not this task (the lug would fall straight through a ledge,
    /// the arm cannot turn that far, a ledge has no room), naming the field.
    pub fn validate(&self) -> Result<(), String> {
        let all = [
            ("gap1_deg", self.gap1_deg),
            ("gap2_deg", self.gap2_deg),
            ("ledge1_depth_m", self.ledge1_depth_m),
            ("ledge_spacing_m", self.ledge_spacing_m),
        ];
        if let Some((n, v)) = all.iter().find(|(_, v)| !v.is_finite()) {
            return Err(format!("{n}: {v} is not a number"));
        }
        if self.gap1_deg < MIN_TURN_DEG {
            return Err(format!(
                "gap1_deg: {}° is within {MIN_TURN_DEG}° of the entry key: the lug would drop \
                 straight through ledge 1 (its gap is {}° wide)",
                self.gap1_deg,
                2.0 * GAP_HALF_DEG
            ));
        }
        if self.gap2_deg - self.gap1_deg < MIN_TURN_DEG {
            return Err(format!(
                "gap2_deg: {}° is less than {MIN_TURN_DEG}° past gap 1 ({}°): the lug would drop \
                 straight through ledge 2",
                self.gap2_deg, self.gap1_deg
            ));
        }
        if self.gap2_deg > MAX_TURN_DEG {
            return Err(format!(
                "gap2_deg: {}° is past the {MAX_TURN_DEG}° joint 7 can turn from the start",
                self.gap2_deg
            ));
        }
        if !(0.015..=0.05).contains(&self.ledge1_depth_m) {
            return Err(format!(
                "ledge1_depth_m: {} m is outside [0.015, 0.05] m (the part's drop into the hole \
                 needs 1.5 cm)",
                self.ledge1_depth_m
            ));
        }
        if !(0.02..=0.05).contains(&self.ledge_spacing_m) {
            return Err(format!(
                "ledge_spacing_m: {} m is outside [0.02, 0.05] m",
                self.ledge_spacing_m
            ));
        }
        if self.last_ledge_m() + BELOW_LAST_LEDGE_M > PUZZLE_DEPTH_M {
            return Err(format!(
                "ledge_spacing_m: the last ledge at {:.3} m leaves less than {BELOW_LAST_LEDGE_M} \
                 m above the bottom ({PUZZLE_DEPTH_M} m)",
                self.last_ledge_m()
            ));
        }
        Ok(())
    }
}

/// The ranges a generated puzzle is drawn from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PuzzleFamily {
    pub gap1_deg: Span,
    /// Turn from gap 1 to gap 2, degrees.
    pub second_turn_deg: Span,
    pub ledge1_depth_m: Span,
    pub ledge_spacing_m: Span,
}

impl Default for PuzzleFamily {
    fn default() -> Self {
        PuzzleFamily {
            gap1_deg: Span::new(MIN_TURN_DEG, MAX_TURN_DEG - MIN_TURN_DEG),
            second_turn_deg: Span::new(MIN_TURN_DEG, MAX_TURN_DEG - MIN_TURN_DEG),
            ledge1_depth_m: Span::new(0.025, 0.045),
            ledge_spacing_m: Span::new(0.025, 0.035),
        }
    }
}

impl PuzzleFamily {
    /// The variant drawn from `seed`: uniform in the ranges, redrawn while it is not valid
    /// (the second turn past joint 7's reach). Refuses ranges that give no valid variant.
    pub fn draw(&self, seed: u64) -> Result<PuzzleParams, String> {
        for (name, s) in [
            ("gap1_deg", self.gap1_deg),
            ("second_turn_deg", self.second_turn_deg),
            ("ledge1_depth_m", self.ledge1_depth_m),
            ("ledge_spacing_m", self.ledge_spacing_m),
        ] {
            if !(s.lo.is_finite() && s.hi.is_finite() && s.lo <= s.hi && s.lo >= 0.0) {
                return Err(format!(
                    "{name}: {s} is not a range of numbers ≥ 0 (low..high)"
                ));
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x9a22_1e00);
        let mut draw = |s: Span| {
            if s.hi > s.lo {
                rng.random_range(s.lo..=s.hi)
            } else {
                s.lo
            }
        };
        let mut last = String::new();
        for _ in 0..1000 {
            let gap1 = draw(self.gap1_deg).round();
            let p = PuzzleParams {
                gap1_deg: gap1,
                gap2_deg: gap1 + draw(self.second_turn_deg).round(),
                ledge1_depth_m: (draw(self.ledge1_depth_m) * 1000.0).round() / 1000.0,
                ledge_spacing_m: (draw(self.ledge_spacing_m) * 1000.0).round() / 1000.0,
            };
            match p.validate() {
                Ok(()) => return Ok(p),
                Err(e) => last = e,
            }
        }
        Err(format!(
            "the ranges give no valid puzzle in 1000 draws (the last: {last})"
        ))
    }
}

/// MJCF lines (geoms) each indented by `n` spaces and ended with a newline, as the family
/// generators put them inside a body.
pub(super) fn indent(lines: &[String], n: usize) -> String {
    lines
        .iter()
        .map(|g| format!("{}{g}\n", " ".repeat(n)))
        .collect()
}

fn board_box(name: Option<&str>, c: [f64; 3], h: [f64; 3], rgba: &str) -> String {
    let n = name.map_or(String::new(), |n| format!(" name=\"{n}\""));
    format!(
        "      <geom{n} class=\"board\" type=\"box\" size=\"{:.5} {:.5} {:.5}\" pos=\"{:.5} {:.5} \
         {:.5}\" rgba=\"{rgba}\"/>",
        h[0], h[1], h[2], c[0], c[1], c[2]
    )
}

fn ledge(k: usize, depth: f64, gap_deg: f64) -> Vec<String> {
    let mut out = vec![format!(
        "      <!-- ledge {k}: top {depth:.3} m below the board top, gap at {gap_deg:.0}° -->"
    )];
    let (rc, hr) = ((RING_IN + RING_OUT) / 2.0, (RING_OUT - RING_IN) / 2.0);
    for s in 0..RING_SEGMENTS {
        let a = 360.0 * s as f64 / RING_SEGMENTS as f64;
        let d = (a - gap_deg + 180.0).rem_euclid(360.0) - 180.0;
        if d.abs() < GAP_HALF_DEG {
            continue;
        }
        let t = a.to_radians();
        out.push(format!(
            "      <geom class=\"board\" type=\"box\" size=\"{hr:.5} 0.0025 0.0025\" pos=\"{:.5} \
             {:.5} {:.5}\" euler=\"0 0 {t:.5}\" rgba=\"0.7 0.4 0.15 1\"/>",
            rc * t.cos(),
            rc * t.sin(),
            -depth - 0.0025
        ));
    }
    out
}

/// The MJCF scene of puzzle variant `name`, including the robot and stickers as `inc` says.
pub fn puzzle_scene(name: &str, p: &PuzzleParams, inc: &Includes) -> String {
    let (x0, x1, hy) = HOLE;
    let wood = "0.85 0.55 0.2 1";
    let mut geoms = vec![
        board_box(
            Some("board_top"),
            [(-0.08 + x0) / 2.0, 0.0, -0.005],
            [(x0 + 0.08) / 2.0, 0.08, 0.005],
            wood,
        ),
        board_box(
            None,
            [(x1 + 0.08) / 2.0, 0.0, -0.005],
            [(0.08 - x1) / 2.0, 0.08, 0.005],
            wood,
        ),
        board_box(
            None,
            [(x0 + x1) / 2.0, (hy + 0.08) / 2.0, -0.005],
            [(x1 - x0) / 2.0, (0.08 - hy) / 2.0, 0.005],
            wood,
        ),
        board_box(
            None,
            [(x0 + x1) / 2.0, -(hy + 0.08) / 2.0, -0.005],
            [(x1 - x0) / 2.0, (0.08 - hy) / 2.0, 0.005],
            wood,
        ),
    ];
    let wall_h = (PUZZLE_DEPTH_M - 0.01) / 2.0;
    let wall_z = -0.01 - wall_h;
    let pedestal = BOARD_TOP_Z - PUZZLE_DEPTH_M - 0.01;
    geoms.extend([
        board_box(
            None,
            [BORE + 0.005, 0.0, wall_z],
            [0.005, BORE + 0.01, wall_h],
            wood,
        ),
        board_box(
            None,
            [-BORE - 0.005, 0.0, wall_z],
            [0.005, BORE + 0.01, wall_h],
            wood,
        ),
        board_box(
            None,
            [0.0, BORE + 0.005, wall_z],
            [BORE, 0.005, wall_h],
            wood,
        ),
        board_box(
            None,
            [0.0, -BORE - 0.005, wall_z],
            [BORE, 0.005, wall_h],
            wood,
        ),
        board_box(
            Some("board_bottom"),
            [0.0, 0.0, -PUZZLE_DEPTH_M - 0.005],
            [BORE + 0.01, BORE + 0.01, 0.005],
            wood,
        ),
        board_box(
            None,
            [0.0, 0.0, -pedestal / 2.0 - PUZZLE_DEPTH_M - 0.01],
            [0.06, 0.06, pedestal / 2.0],
            "0.5 0.5 0.5 1",
        ),
    ]);
    geoms.extend(ledge(1, p.ledge1_depth_m, p.gap1_deg));
    geoms.extend(ledge(2, p.last_ledge_m(), p.gap2_deg));
    geoms.push(
        "      <!-- Stickers for the wrist camera: plates on the top that touch nothing. -->"
            .into(),
    );
    for (k, (x, y)) in [
        (0.052, 0.052),
        (-0.052, 0.052),
        (-0.052, -0.052),
        (0.052, -0.052),
    ]
    .into_iter()
    .enumerate()
    {
        geoms.push(format!(
            "      <geom class=\"sticker\" type=\"box\" size=\"0.025 0.025 0.0004\" \
             pos=\"{x:.3} {y:.3} 0.0004\" material=\"sticker_{k}\"/>"
        ));
    }
    let yaw = BOARD_YAW_DEG.to_radians();
    format!(
        r#"<!-- Insertion puzzle, {name} variant: generated by `studio generate puzzle` (edit the
     generator, server/src/tasks/generate.rs, not this). Gaps at {g1:.0}° and {g2:.0}° from the
     entry key; ledges {d1:.3} m and {d2:.3} m below the top; the bottom {depth:.3} m below. -->
<mujoco model="insertion_puzzle_{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <include file="{robot}"/>
  <asset>
{stickers}
  </asset>
  <default>
    <default class="board">
      <geom contype="1" conaffinity="2" condim="3" friction="0.3 0.005 0.0001"/>
    </default>
    <default class="sticker">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>
  <worldbody>
    <light pos="0.5 -0.8 2.0" dir="-0.2 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" class="world" type="box" size="0.8 0.6 0.02" pos="0.3 0 -0.02"/>
    <!-- A mocap body, so that a task can perturb where the board stands. -->
    <body name="board" pos="{bx} {by} {bz}" euler="0 0 {yaw:.6}" mocap="true">
{geoms}
    </body>
    <!-- The part, grasped at the start (the task places it in the hand): a shaft with a lug
         along its +x at the bottom and a grip for the fingers at the top. Origin: the bottom. -->
    <body name="part" pos="0.3 0.3 0.05">
      <freejoint name="part_free"/>
      <geom name="part_shaft" class="object" type="cylinder" size="0.008 0.07" pos="0 0 0.07"
            density="800" rgba="0.2 0.45 0.85 1" friction="0.3 0.005 0.0001"/>
      <geom name="part_lug" class="object" type="box" size="0.0045 0.004 0.004" pos="0.0115 0 0.004"
            density="800" rgba="0.2 0.45 0.85 1" friction="0.3 0.005 0.0001"/>
      <geom name="part_grip" class="object" type="box" size="0.008 0.01 0.02" pos="0 0 0.12"
            density="800" rgba="0.15 0.3 0.6 1" solref="0.002 1"/>
    </body>
  </worldbody>
</mujoco>
"#,
        g1 = p.gap1_deg,
        g2 = p.gap2_deg,
        d1 = p.ledge1_depth_m,
        d2 = p.last_ledge_m(),
        depth = PUZZLE_DEPTH_M,
        bx = BOARD_XY.0,
        by = BOARD_XY.1,
        bz = BOARD_TOP_Z,
        geoms = geoms.join("\n"),
        robot = inc.robot,
        stickers = sticker_assets(&inc.textures),
    )
}

/// The task file's `[[variants]]` entry of a puzzle variant: its scene and its success stages
/// (the part in the bore's footprint; inserted 2 cm below the top, completed below the last
/// ledge's 5 mm).
pub fn puzzle_variant_toml(name: &str, p: &PuzzleParams) -> String {
    let completed = -(p.last_ledge_m() + 0.005);
    let bottom = -(PUZZLE_DEPTH_M + 0.001);
    format!(
        "[[variants]]\nname = \"{name}\"\nscene = \"scene_{name}.xml\"\ndescription = \"gaps at \
         {:.0}° and {:.0}°, ledges {:.3} m and {:.3} m deep\"\nsuccess = [\n    {{ stage = \
         \"inserted\", body = \"part\", frame = \"board\", min_m = [-{BORE}, -{BORE}, {bottom:.3}], \
         max_m = [{BORE}, {BORE}, -0.02] }},\n    {{ stage = \"completed\", body = \"part\", frame \
         = \"board\", min_m = [-{BORE}, -{BORE}, {bottom:.3}], max_m = [{BORE}, {BORE}, \
         {completed:.3}] }},\n]\n",
        p.gap1_deg,
        p.gap2_deg,
        p.ledge1_depth_m,
        p.last_ledge_m()
    )
}

/// The drawer's bolt: its distance from the handle's hinge along the lever, its half height,
/// and the hinge's height (closed), m. The catch's bottom is fixed.
const BOLT_LEVER_M: f64 = 0.055;
const BOLT_HALF_M: f64 = 0.005;
const HINGE_Z_M: f64 = 0.31;
const CATCH_BOTTOM_Z_M: f64 = 0.29;
/// The handle's travel, degrees (its hinge's range, 0.7 rad).
pub const HANDLE_TRAVEL_DEG: f64 = 40.1;

/// The repository's drawer variants: name, latch angle (degrees), handle colour.
pub const DRAWER_VARIANTS: [(&str, f64); 2] = [("silver", 10.0), ("black", 25.0)];

/// The handle's lever in `cabinet.xml`: from its hinge to the bar's axis, m.
pub const LEVER_M: f64 = 0.14;

/// The repository's drawer with a longer handle: name, latch angle (degrees), lever (m). Its
/// bar stands 7 cm further out than the demonstration's, which the camera (it sees the mat in
/// front of the cabinet) cannot tell: a hand sent where the bar was closes on nothing.
pub const LONG_HANDLE: (&str, f64, f64) = ("long", 10.0, 0.21);

/// The cabinet file of a handle with a `lever_m` lever: `cabinet.xml` for the repository's.
pub fn cabinet_file(lever_m: f64) -> String {
    if lever_m == LEVER_M {
        "cabinet.xml".into()
    } else {
        format!("cabinet_lever{:.0}.xml", lever_m * 1000.0)
    }
}

/// `cabinet.xml` with the handle's lever `lever_m` long: the bar, the arms that carry it and
/// the handle's centre of mass move with it; the hinge, the bolt and the spring stay.
pub fn cabinet_with_lever(lever_m: f64) -> String {
    let mut s = include_str!("../../../assets/tasks/drawer/cabinet.xml").to_string();
    if lever_m == LEVER_M {
        return s;
    }
    let (l, half) = (lever_m, lever_m / 2.0);
    let mass_x = 0.08 * lever_m / LEVER_M;
    for (from, to) in [
        (
            "lever 14 cm long".to_string(),
            format!("lever {:.0} cm long", l * 100.0),
        ),
        (
            "<inertial pos=\"-0.08 0 0\"".to_string(),
            format!("<inertial pos=\"-{mass_x:.3} 0 0\""),
        ),
        (
            "size=\"0.07 0.006 0.006\" pos=\"-0.07 0.09 0\"".to_string(),
            format!("size=\"{half:.3} 0.006 0.006\" pos=\"-{half:.3} 0.09 0\""),
        ),
        (
            "size=\"0.07 0.006 0.006\" pos=\"-0.07 -0.09 0\"".to_string(),
            format!("size=\"{half:.3} 0.006 0.006\" pos=\"-{half:.3} -0.09 0\""),
        ),
        (
            "fromto=\"-0.14 -0.1 0 -0.14 0.1 0\"".to_string(),
            format!("fromto=\"-{l:.3} -0.1 0 -{l:.3} 0.1 0\""),
        ),
    ] {
        assert_eq!(s.matches(&from).count(), 1, "cabinet.xml: {from}");
        s = s.replace(&from, &to);
    }
    format!(
        "<!-- Generated by `studio generate drawer --repo` from cabinet.xml, the handle's lever {:.0} cm \
         long (edit the generator, server/src/tasks/generate.rs, or cabinet.xml, not this). -->\n{s}",
        l * 100.0
    )
}

/// The repository's drawer scenes and the cabinets they include: (file name, text) for every
/// variant of `DRAWER_VARIANTS` and `LONG_HANDLE`, and the long handle's cabinet.
pub fn drawer_repo_files() -> Vec<(String, String)> {
    let inc = Includes::repo();
    let mut files: Vec<(String, String)> = DRAWER_VARIANTS
        .iter()
        .map(|(n, a)| (format!("scene_{n}.xml"), drawer_scene(n, *a, &inc)))
        .collect();
    let (n, a, lever) = LONG_HANDLE;
    let long = Includes {
        cabinet: cabinet_file(lever),
        ..inc
    };
    files.push((format!("scene_{n}.xml"), drawer_scene(n, a, &long)));
    files.push((cabinet_file(lever), cabinet_with_lever(lever)));
    files
}

/// Refuses a latch angle the handle cannot reach with room to spare, or one so small that the
/// bolt never holds.
pub fn check_latch(latch_deg: f64) -> Result<(), String> {
    if !(latch_deg.is_finite() && (3.0..=HANDLE_TRAVEL_DEG - 5.0).contains(&latch_deg)) {
        return Err(format!(
            "latch_deg: {latch_deg}° is outside [3, {}]° (the handle travels {HANDLE_TRAVEL_DEG}°)",
            HANDLE_TRAVEL_DEG - 5.0
        ));
    }
    Ok(())
}

/// The MJCF scene of a drawer whose latch clears at `latch_deg` of handle travel.
pub fn drawer_scene(name: &str, latch_deg: f64, inc: &Includes) -> String {
    let top = HINGE_Z_M + BOLT_LEVER_M * latch_deg.to_radians().sin() - BOLT_HALF_M;
    let half = (top - CATCH_BOTTOM_Z_M) / 2.0;
    format!(
        r#"<!-- Drawer with the {name} handle: it unlatches once the handle is pushed down about {latch_deg:.0}°
     (the catch's top is {above:.5} m above the bolt's pivot height, {HINGE_Z_M} m). Generated by
     `studio generate drawer`. -->
<mujoco model="drawer_{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <include file="{robot}"/>
  <asset>
{stickers}
  </asset>
  <include file="{cabinet}"/>
  <worldbody>
    <light pos="0.5 -0.8 2.0" dir="-0.2 0.5 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="table" class="world" type="box" size="0.8 0.6 0.02" pos="0.3 0 -0.02"/>
    <!-- The catch: the bolt (at x 0.735–0.745 when closed) hooks behind it. -->
    <!-- On a mocap body of its own, moved with the cabinet when the task perturbs it. -->
    <body name="catch_mount" pos="0.85 0 0" mocap="true">
      <geom name="catch" class="latch" type="box" size="0.004 0.015 {half:.5}" pos="-0.124 0.17 {centre:.5}"/>
    </body>
  </worldbody>
</mujoco>
"#,
        above = top - HINGE_Z_M,
        centre = CATCH_BOTTOM_Z_M + half,
        robot = inc.robot,
        cabinet = inc.cabinet,
        stickers = sticker_assets(&inc.textures),
    )
}

/// The task file's `[[variants]]` entry of a drawer variant.
pub fn drawer_variant_toml(name: &str, latch_deg: f64) -> String {
    format!(
        "[[variants]]\nname = \"{name}\"\nscene = \"scene_{name}.xml\"\ndescription = \"unlatches at \
         about {latch_deg:.0}° of handle travel\"\nsuccess = [\n    {{ stage = \"unlatched\", joint \
         = \"drawer_slide\", max = -0.01 }},\n    {{ stage = \"opened\", joint = \"drawer_slide\", \
         max = -0.10 }},\n    {{ stage = \"let go\", let_go_of = \"handle\" }},\n]\n"
    )
}

/// A task file with its `[[variants]]` replaced by `variants` (TOML text): the first
/// `[[variants]]` table up to the next other table or the end.
pub fn with_variants(task_toml: &str, variants: &[String]) -> Result<String, String> {
    let start = task_toml
        .find("[[variants]]")
        .ok_or("the task file has no [[variants]]")?;
    let rest = &task_toml[start..];
    // The end: the first line that opens a table other than [[variants]], with the comment
    // lines right above it.
    let mut end = rest.len();
    let mut offset = 0;
    let mut comment_from = None;
    for line in rest.split_inclusive('\n') {
        let l = line.trim_start();
        if l.starts_with('#') {
            comment_from.get_or_insert(offset);
        } else if l.starts_with('[') && !l.starts_with("[[variants]]") {
            end = comment_from.unwrap_or(offset);
            break;
        } else if !l.is_empty() {
            comment_from = None;
        }
        offset += line.len();
    }
    Ok(format!(
        "{}{}\n{}",
        &task_toml[..start],
        variants.join("\n"),
        &rest[end..]
    ))
}

/// Writes `files` (name, text) into `dir`, creating it; nothing is written when a name is not
/// a plain file name.
pub fn write_files(dir: &Path, files: &[(String, String)]) -> anyhow::Result<Vec<PathBuf>> {
    for (name, _) in files {
        if name.contains(['/', '\\']) || name.is_empty() || name.starts_with('.') {
            anyhow::bail!("'{name}' is not a file name");
        }
    }
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    for (name, text) in files {
        let p = dir.join(name);
        std::fs::write(&p, text)?;
        out.push(p);
    }
    Ok(out)
}

/// A generated puzzle variant: its name and numbers.
pub type NamedPuzzle = (String, PuzzleParams);

/// Checks that the repository's task folder `task` holds `files` as written, naming the file
/// that differs and the command that rewrites it (the generators' committed-scene tests).
#[cfg(test)]
pub(crate) fn assert_committed(task: &str, files: &[(String, String)], command: &str) {
    let dir = crate::paths::tasks_dir().join(task);
    for (name, text) in files {
        let path = dir.join(name);
        let committed =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            &committed == text,
            "{} differs: run `{command}`",
            path.display()
        );
    }
}

/// An include path for a scene written outside the repository: the file's absolute path.
fn include_path(p: &Path) -> anyhow::Result<String> {
    let abs = p
        .canonicalize()
        .map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
    abs.to_str()
        .map(str::to_string)
        .ok_or_else(|| anyhow::anyhow!("{}: not a UTF-8 path", abs.display()))
}

/// Writes a puzzle task folder at `out`: `count` variants drawn from `family` from `seed` on
/// (named `gen<seed>`), and orange for the demonstration, with the repository's task file
/// around them. Everything is drawn and checked before anything is written. Returns the
/// variants drawn and the files written.
pub fn write_puzzle_family(
    out: &Path,
    family: &PuzzleFamily,
    seed: u64,
    count: usize,
) -> anyhow::Result<(Vec<NamedPuzzle>, Vec<PathBuf>)> {
    if count == 0 || count > 1000 {
        anyhow::bail!("--count: {count} is outside 1..=1000");
    }
    let mut drawn: Vec<NamedPuzzle> = Vec::new();
    for k in 0..count as u64 {
        let s = seed
            .checked_add(k)
            .ok_or_else(|| anyhow::anyhow!("--seed: {seed} + {count} overflows"))?;
        let p = family.draw(s).map_err(|e| anyhow::anyhow!("--{e}"))?;
        drawn.push((format!("gen{s}"), p));
    }
    let inc = Includes::absolute()?;
    let (mut files, mut variants) = (Vec::new(), Vec::new());
    let orange = PUZZLE_VARIANTS[0];
    for (n, p) in std::iter::once((orange.0.to_string(), orange.1)).chain(drawn.clone()) {
        files.push((format!("scene_{n}.xml"), puzzle_scene(&n, &p, &inc)));
        variants.push(puzzle_variant_toml(&n, &p));
    }
    let toml =
        std::fs::read_to_string(crate::paths::tasks_dir().join("insertion_puzzle/task.toml"))?;
    files.push((
        "task.toml".into(),
        with_variants(&toml, &variants).map_err(anyhow::Error::msg)?,
    ));
    Ok((drawn, write_files(out, &files)?))
}

/// Writes a drawer task folder at `out`: a variant that unlatches at `latch_deg` (named
/// `latch<deg>`) and silver for the demonstration. Returns the variant's name and the files.
pub fn write_drawer(out: &Path, latch_deg: f64) -> anyhow::Result<(String, Vec<PathBuf>)> {
    check_latch(latch_deg).map_err(|e| anyhow::anyhow!("--{e}"))?;
    let task_dir = crate::paths::tasks_dir().join("drawer");
    let inc = Includes::absolute()?;
    let name = format!("latch{}", latch_deg.round());
    let silver = DRAWER_VARIANTS[0];
    let (mut files, mut variants) = (Vec::new(), Vec::new());
    for (n, a) in [(silver.0.to_string(), silver.1), (name.clone(), latch_deg)] {
        files.push((format!("scene_{n}.xml"), drawer_scene(&n, a, &inc)));
        variants.push(drawer_variant_toml(&n, a));
    }
    let toml = std::fs::read_to_string(task_dir.join("task.toml"))?;
    files.push((
        "task.toml".into(),
        with_variants(&toml, &variants).map_err(anyhow::Error::msg)?,
    ));
    Ok((name, write_files(out, &files)?))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_that_are_another_task_are_refused_by_name() {
        let ok = PUZZLE_VARIANTS[0].1;
        for (p, field) in [
            (
                PuzzleParams {
                    gap1_deg: 30.0,
                    ..ok
                },
                "gap1_deg",
            ),
            (
                PuzzleParams {
                    gap2_deg: 120.0,
                    ..ok
                },
                "gap2_deg",
            ),
            (
                PuzzleParams {
                    gap2_deg: 300.0,
                    ..ok
                },
                "gap2_deg",
            ),
            (
                PuzzleParams {
                    ledge1_depth_m: 0.005,
                    ..ok
                },
                "ledge1_depth_m",
            ),
            (
                PuzzleParams {
                    ledge_spacing_m: 0.049,
                    ledge1_depth_m: 0.045,
                    ..ok
                },
                "ledge_spacing_m",
            ),
            (
                PuzzleParams {
                    gap1_deg: f64::NAN,
                    ..ok
                },
                "gap1_deg",
            ),
        ] {
            let e = p.validate().unwrap_err();
            assert!(e.starts_with(field), "{p:?}: {e}");
        }
        for (_, p) in PUZZLE_VARIANTS {
            p.validate().unwrap();
        }
        assert!(check_latch(50.0).unwrap_err().contains("latch_deg"));
        assert!(check_latch(17.0).is_ok());
    }

    #[test]
    fn the_family_draws_valid_variants_across_its_ranges_and_refuses_empty_ones() {
        let f = PuzzleFamily::default();
        let ps: Vec<_> = (0..200).map(|s| f.draw(s).unwrap()).collect();
        assert!(ps.iter().all(|p| p.validate().is_ok()));
        let g1 = ps
            .iter()
            .map(|p| p.gap1_deg)
            .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
        assert!(g1.0 < 80.0 && g1.1 > 180.0, "{g1:?}");
        assert_eq!(f.draw(7), f.draw(7));
        let bad = PuzzleFamily {
            gap1_deg: Span::new(250.0, 260.0),
            ..f
        };
        assert!(bad.draw(0).unwrap_err().contains("no valid puzzle"));
        let empty = PuzzleFamily {
            ledge1_depth_m: Span::new(0.04, 0.03),
            ..f
        };
        assert!(empty.draw(0).unwrap_err().starts_with("ledge1_depth_m"));
    }

    #[test]
    fn the_drawer_catch_matches_the_latch_angle() {
        let s = drawer_scene("silver", 10.0, &Includes::repo());
        assert!(
            s.contains("size=\"0.004 0.015 0.01228\" pos=\"-0.124 0.17 0.30228\""),
            "{s}"
        );
        let b = drawer_scene("black", 25.0, &Includes::repo());
        assert!(
            b.contains("size=\"0.004 0.015 0.01912\" pos=\"-0.124 0.17 0.30912\""),
            "{b}"
        );
    }

    #[test]
    fn the_committed_scenes_are_the_generators_output() {
        let dir = crate::paths::tasks_dir();
        let puzzles: Vec<_> = PUZZLE_VARIANTS
            .iter()
            .map(|(n, p)| {
                (
                    format!("scene_{n}.xml"),
                    puzzle_scene(n, p, &Includes::repo()),
                )
            })
            .collect();
        assert_committed(
            "insertion_puzzle",
            &puzzles,
            "studio generate puzzle --repo",
        );
        assert_committed(
            "drawer",
            &drawer_repo_files(),
            "studio generate drawer --repo",
        );
        // The repository's cabinet is the template itself.
        assert_eq!(
            cabinet_with_lever(LEVER_M),
            std::fs::read_to_string(dir.join("drawer/cabinet.xml")).unwrap()
        );
        let long = cabinet_with_lever(LONG_HANDLE.2);
        assert!(
            long.contains("fromto=\"-0.210 -0.1 0 -0.210 0.1 0\""),
            "{long}"
        );
    }

    #[test]
    fn generated_task_folders_load_and_bad_ranges_write_nothing() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("insertion_puzzle");
        let (drawn, _) = write_puzzle_family(&out, &PuzzleFamily::default(), 5000, 2).unwrap();
        let t = crate::tasks::load_task(&out).unwrap();
        let names: Vec<_> = t.file.variants.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(names, ["orange", "gen5000", "gen5001"]);
        assert_eq!(drawn.len(), 2);
        let d = tmp.path().join("drawer");
        write_drawer(&d, 17.0).unwrap();
        let t = crate::tasks::load_task(&d).unwrap();
        assert!(t.variant("latch17").is_ok());
        // Ranges that give no valid puzzle, a latch the handle cannot reach: nothing written.
        let none = tmp.path().join("none");
        let bad = PuzzleFamily {
            gap1_deg: Span::new(250.0, 260.0),
            ..PuzzleFamily::default()
        };
        assert!(write_puzzle_family(&none, &bad, 0, 2).is_err());
        assert!(
            write_drawer(&none, 60.0)
                .unwrap_err()
                .to_string()
                .contains("latch_deg")
        );
        assert!(!none.exists());
    }

    #[test]
    fn variants_are_replaced_and_the_rest_kept() {
        let toml = "name = \"x\"\n\n[[variants]]\nname = \"a\"\n\n[[variants]]\nname = \"b\"\n\n# the demo\n[demo]\nvariant = \"a\"\n";
        let out = with_variants(toml, &["[[variants]]\nname = \"c\"\n".into()]).unwrap();
        assert_eq!(
            out,
            "name = \"x\"\n\n[[variants]]\nname = \"c\"\n\n# the demo\n[demo]\nvariant = \"a\"\n"
        );
    }
}

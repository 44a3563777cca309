//! The renderer's pictures: the asset scenes drawn from the scene camera and the wrist camera
//! compared with committed reference images, and the depth image checked against MuJoCo's own
//! ray caster (the scene's geometry) within 2 mm. The PNGs go to `target/figures` for people
//! to look at; `UPDATE_SNAPSHOTS=1` rewrites the references.

use robot_bridge::render::CameraView;
use robot_bridge::{CellConfig, Robot, SimCell};

use studio_server::snapshot::{
    color_png, depth_png, depth_preview_png, read_rgb_png, scene_camera,
};

fn cell(scene: &str) -> SimCell {
    SimCell::new(CellConfig::new(studio_tests::repo_root().join(scene))).expect("the scene loads")
}

/// A task variant's episode staged as a trial starts it: the hand at the start pose with the
/// part (or over the handle), the ideal sensor.
fn staged(task: &str, variant: &str) -> SimCell {
    let t = studio_server::tasks::find_task(&studio_tests::repo_root().join("assets/tasks"), task)
        .expect("the task loads");
    let v = t.variant(variant).expect("the variant").clone();
    studio_server::tasks::task_cell_at(&t, &v, None, robot_bridge::SensorModel::IDEAL)
        .expect("staged")
}

/// Depth differences over a grid of pixels where the true depth is smooth around the pixel
/// (a silhouette edge falls between pixels differently in a rasteriser and a ray caster).
fn depth_errors(cell: &SimCell, view: &CameraView, depth: &[f32]) -> (usize, f64, usize) {
    let (w, h) = view.size_px;
    let (mut n, mut worst, mut misses) = (0, 0.0f64, 0);
    for v in (8..h - 8).step_by(12) {
        for u in (8..w - 8).step_by(12) {
            let truth = cell.true_depth(view, u, v);
            let around: Vec<Option<f64>> = [(u - 3, v), (u + 3, v), (u, v - 3), (u, v + 3)]
                .iter()
                .map(|&(a, b)| cell.true_depth(view, a, b))
                .collect();
            let smooth = truth.is_some_and(|t| {
                around
                    .iter()
                    .all(|a| a.is_some_and(|a| (a - t).abs() < 0.01))
            });
            let got = f64::from(depth[(v * w + u) as usize]);
            match truth {
                Some(t) if smooth => {
                    n += 1;
                    worst = worst.max((got - t).abs());
                }
                None if around.iter().all(Option::is_none) && got != 0.0 => misses += 1,
                _ => {}
            }
        }
    }
    (n, worst, misses)
}

/// Mean absolute difference per channel (0–255) and the share of pixels off by more than 32.
fn compare(a: &[u8], b: &[u8]) -> (f64, f64) {
    let mean = a
        .iter()
        .zip(b)
        .map(|(x, y)| f64::from(x.abs_diff(*y)))
        .sum::<f64>()
        / a.len() as f64;
    let far = a
        .chunks(3)
        .zip(b.chunks(3))
        .filter(|(p, q)| p.iter().zip(*q).any(|(x, y)| x.abs_diff(*y) > 32))
        .count() as f64
        / (a.len() / 3) as f64;
    (mean, far)
}

fn check_against_reference(name: &str, png: &[u8]) {
    let figures = studio_tests::figures_dir();
    std::fs::write(figures.join(format!("snapshot_{name}.png")), png).expect("writes");
    let reference = studio_tests::repo_root().join(format!("tests/fixtures/snapshots/{name}.png"));
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::write(&reference, png).expect("writes the reference");
    }
    let want = std::fs::read(&reference).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (UPDATE_SNAPSHOTS=1 writes it)",
            reference.display()
        )
    });
    let (size_a, a) = read_rgb_png(png).expect("ours reads back");
    let (size_b, b) = read_rgb_png(&want).expect("the reference reads");
    assert_eq!(size_a, size_b, "{name}: size");
    let (mean, far) = compare(&a, &b);
    eprintln!(
        "{name}: mean difference {mean:.2}/255, {:.2} % of pixels off by > 32",
        far * 100.0
    );
    assert!(
        mean < 3.0 && far < 0.01,
        "{name} differs from its reference: mean {mean:.2}/255, {:.2} % far off",
        far * 100.0
    );
}

#[test]
fn the_scenes_are_drawn_as_their_geometry_is() {
    for (name, task, variant) in [
        ("puzzle_orange", "insertion_puzzle", "orange"),
        ("drawer_silver", "drawer", "silver"),
    ] {
        let mut c = staged(task, variant);
        let view = scene_camera((640, 480)).expect("a camera");
        let frame = c.render(&view).expect("renders");
        eprintln!("{name}: drawn with {}", c.render_adapter().unwrap_or("?"));
        let (n, worst, misses) = depth_errors(&c, &view, &frame.depth_m);
        assert!(n > 300, "{name}: {n} pixels checked");
        assert!(
            worst < 0.002,
            "{name}: depth off by {:.2} mm at worst over {n} pixels",
            worst * 1e3
        );
        assert_eq!(misses, 0, "{name}: depth where nothing is");
        check_against_reference(&format!("{name}_scene"), &color_png(&frame).expect("PNG"));
        let figures = studio_tests::figures_dir();
        std::fs::write(
            figures.join(format!("snapshot_{name}_scene_depth_mm.png")),
            depth_png(&frame).expect("PNG"),
        )
        .expect("writes");
        std::fs::write(
            figures.join(format!("snapshot_{name}_scene_depth.png")),
            depth_preview_png(&frame).expect("PNG"),
        )
        .expect("writes");

        // The wrist camera, through the Robot trait.
        let frame = c.camera_frame().expect("the wrist camera renders");
        assert_eq!(frame.size_px, (640, 480));
        let view = c
            .named_camera(robot_bridge::sim::WRIST_CAMERA, (640, 480))
            .expect("the wrist camera");
        let (n, worst, _) = depth_errors(&c, &view, &frame.depth_m);
        assert!(n > 300, "{name} wrist: {n} pixels checked");
        assert!(
            worst < 0.002,
            "{name} wrist: depth off by {:.2} mm",
            worst * 1e3
        );
        check_against_reference(&format!("{name}_wrist"), &color_png(&frame).expect("PNG"));
    }
}

#[test]
fn an_unknown_camera_is_named_with_the_ones_there_are() {
    let mut c = cell("assets/scenes/cell.xml");
    let e = c
        .named_camera("ceiling", (64, 48))
        .expect_err("no such camera");
    let text = e.to_string();
    assert!(
        text.contains("'ceiling'") && text.contains("wrist_rgbd"),
        "{text}"
    );
    let e = CameraView::looking_at(
        nalgebra::Point3::new(1.0, 0.0, 1.0),
        nalgebra::Point3::new(1.0, 0.0, 1.0),
        45.0,
        (64, 48),
    )
    .expect_err("eye at the target");
    assert!(e.to_string().contains("apart"), "{e}");
    let e = scene_camera((0, 48)).expect_err("no pixels");
    assert!(e.to_string().contains("size"), "{e}");
}

/// A sticker whose image is missing or not an image: the cell refuses the scene (or the
/// renderer refuses to draw it) with the texture's file named, and nothing is drawn blindly.
#[test]
fn a_texture_that_does_not_load_is_named() {
    let dir = tempfile::tempdir().expect("temp dir");
    let robot = studio_tests::repo_root().join("assets/robot/panda.xml");
    std::fs::write(dir.path().join("not_a_png.png"), b"hello").expect("write");
    for file in ["missing_sticker.png", "not_a_png.png"] {
        let scene = dir.path().join("scene.xml");
        std::fs::write(
            &scene,
            format!(
                r#"<mujoco><compiler angle="radian" autolimits="true"/>
  <option timestep="0.001"/>
  <include file="{}"/>
  <asset><texture name="label" type="2d" file="{file}"/>
    <material name="label" texture="label"/></asset>
  <worldbody><geom type="box" size="0.05 0.05 0.001" pos="0.5 0 0.01" material="label"
    contype="0" conaffinity="0"/></worldbody></mujoco>"#,
                robot.display()
            ),
        )
        .expect("write");
        let text = match SimCell::new(CellConfig::new(&scene)) {
            Err(e) => e.to_string(),
            Ok(mut c) => c
                .camera_frame()
                .expect_err("a texture that does not load is not drawn")
                .to_string(),
        };
        assert!(text.contains(file), "{file}: {text}");
    }
}

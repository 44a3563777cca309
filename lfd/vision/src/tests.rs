use super::*;
use crate::synthetic::Scene;

/// The wrist camera's 640×480 stream (its 58° vertical field of view in the cell's model:
/// f = 240 / tan(29°)).
fn d435() -> Intrinsics {
    let f = 240.0 / 29f64.to_radians().tan();
    Intrinsics {
        width: 640,
        height: 480,
        fx: f,
        fy: f,
        cx: 320.0,
        cy: 240.0,
    }
}

fn image<'a>(k: &Intrinsics, rgb: &'a [u8]) -> Image<'a> {
    Image {
        width: k.width,
        height: k.height,
        rgb,
    }
}

fn reference(scene: &Scene, k: &Intrinsics) -> Reference {
    let f = scene.draw(&Isometry3::identity(), k);
    let feats = extract(&image(k, &f.rgb), &AlignConfig::default()).expect("SIFT runs");
    let depth = Depth {
        width: k.width,
        height: k.height,
        metres: &f.depth_m,
    };
    lift(feats, &depth, k, &AlignConfig::default()).expect("the reference lifts")
}

#[test]
fn recovers_a_known_camera_motion_to_a_millimetre_and_a_tenth_of_a_degree() {
    let (k, scene) = (d435(), Scene::new(7));
    let r = reference(&scene, &k);
    assert!(
        r.points.len() > 300,
        "{} reference features",
        r.points.len()
    );
    assert_eq!(r.holes, 0);
    for (i, (t, axis, deg)) in [
        (
            Vector3::new(0.012, -0.008, 0.010),
            Vector3::new(0.3, 1.0, 0.2),
            4.0f64,
        ),
        (
            Vector3::new(-0.02, 0.015, -0.03),
            Vector3::new(1.0, 0.0, 0.5),
            8.0,
        ),
        (Vector3::new(0.0, 0.0, 0.0), Vector3::z(), 15.0),
    ]
    .into_iter()
    .enumerate()
    {
        let world_from_cur = Isometry3::from_parts(
            Translation3::from(t),
            UnitQuaternion::from_scaled_axis(axis.normalize() * deg.to_radians()),
        );
        let f = scene.draw(&world_from_cur, &k);
        let a = align(&r, &image(&k, &f.rgb), &k, &AlignConfig::default()).expect("aligns");
        let truth = world_from_cur.inverse();
        let err = truth.inverse() * a.cam_from_ref;
        let (mm, ang) = (
            err.translation.vector.norm() * 1e3,
            err.rotation.angle().to_degrees(),
        );
        eprintln!(
            "motion {i}: {} features, {} matches, {} inliers, rms {:.2} px, error {mm:.3} mm {ang:.3}°",
            a.features, a.matches, a.inliers, a.rms_px
        );
        assert!(a.inliers >= 50, "motion {i}: {} inliers", a.inliers);
        assert!(mm < 1.0 && ang < 0.1, "motion {i}: {mm:.3} mm, {ang:.3}°");
    }
}

#[test]
fn a_frame_without_texture_or_depth_gives_no_alignment_and_says_why() {
    let k = d435();
    let r = reference(&Scene::new(7), &k);
    let grey = vec![128u8; 640 * 480 * 3];
    let e = align(&r, &image(&k, &grey), &k, &AlignConfig::default()).unwrap_err();
    assert!(
        matches!(e, AlignError::TooFewFeatures { found: 0, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("SIFT features"), "{e}");

    // A view of another scene: features, but none that match.
    let other = Scene::new(8).draw(&Isometry3::identity(), &k);
    let e = align(&r, &image(&k, &other.rgb), &k, &AlignConfig::default()).unwrap_err();
    assert!(
        matches!(
            e,
            AlignError::TooFewMatches { .. } | AlignError::NoPose { .. }
        ),
        "{e}"
    );

    // Depth holes under every feature of the reference.
    let f = Scene::new(7).draw(&Isometry3::identity(), &k);
    let feats = extract(&image(&k, &f.rgb), &AlignConfig::default()).expect("SIFT runs");
    let n = feats.len();
    let holes = vec![0f32; 640 * 480];
    let depth = Depth {
        width: 640,
        height: 480,
        metres: &holes,
    };
    let e = lift(feats, &depth, &k, &AlignConfig::default()).unwrap_err();
    assert_eq!(
        e,
        AlignError::TooFewLifted {
            features: n,
            lifted: 0,
            holes: n,
            need: 20
        }
    );
}

#[test]
fn images_of_the_wrong_size_are_refused_by_name() {
    let k = d435();
    let e = extract(
        &Image {
            width: 640,
            height: 480,
            rgb: &[0u8; 100],
        },
        &AlignConfig::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("640×480 RGB needs 921600"), "{e}");
    let e = lift(
        Features::default(),
        &Depth {
            width: 640,
            height: 480,
            metres: &[1.0; 10],
        },
        &k,
        &AlignConfig::default(),
    )
    .unwrap_err();
    assert!(matches!(e, AlignError::BadDepth { got: 10, .. }), "{e}");
}

#[test]
fn a_pose_that_only_a_small_part_of_the_reference_agrees_with_is_refused() {
    let k = d435();
    // Close to the plate (12 cm), so that it fills a good part of the view.
    let cam = Isometry3::translation(0.0, 0.0, 0.16);
    let f = Scene::new(7).draw(&cam, &k);
    let feats = extract(&image(&k, &f.rgb), &AlignConfig::default()).expect("SIFT runs");
    let depth = Depth {
        width: k.width,
        height: k.height,
        metres: &f.depth_m,
    };
    let r = lift(feats, &depth, &k, &AlignConfig::default()).expect("the reference lifts");
    // Another scene with the same plate on another floor: the plate's features alone agree
    // on a pose, the floor's match nothing.
    let lookalike = Scene::of(8, 7 ^ 0x5eed).draw(&cam, &k);
    let c = AlignConfig::default();
    let a = align(&r, &image(&k, &lookalike.rgb), &k, &c).expect("the plate gives a pose");
    assert!(a.inliers >= c.min_inliers);
    match explains_enough(a.inliers, &r, 1.0 / 3.0) {
        Err(AlignError::Unlike {
            inliers,
            reference,
            need,
        }) => {
            eprintln!("{inliers} of {reference} reference features agree, {need} needed");
            assert!(inliers < need);
            assert_eq!(reference, r.points.len());
        }
        other => panic!("expected a refusal for an unlike scene, got {other:?}"),
    }
    // The scene itself explains enough.
    let same = align(&r, &image(&k, &f.rgb), &k, &c).expect("the scene aligns");
    explains_enough(same.inliers, &r, 1.0 / 3.0).expect("the scene is like its reference");
}

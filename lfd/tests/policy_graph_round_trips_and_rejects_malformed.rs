//! A policy graph round-trips through JSON unchanged; malformed ones are rejected with the path
//! to the field; versions are immutable; the committed JSON Schema matches the types.

use lfd::policy::{
    Edge, Node, PolicyGraph, PrimitiveKind, PrimitiveParams, SCHEMA_VERSION, SourceSegment,
    TrajectoryPoint, TransitionEvent, policy_graph_schema,
};

fn sample() -> PolicyGraph {
    let node = |id: &str, kind, params, ev| Node {
        id: id.into(),
        kind,
        params,
        source_segment: Some(SourceSegment {
            index: 0,
            start_secs: 0.0,
            end_secs: 1.5,
        }),
        expected_event: ev,
        evidence: Vec::new(),
        recovery: Vec::new(),
        corrected_by: None,
    };
    PolicyGraph {
        schema_version: SCHEMA_VERSION,
        version: 3,
        parent_version: Some(2),
        task: Some("insertion_puzzle".into()),
        taught_from: None,
        start: "approach".into(),
        nodes: vec![
            node(
                "approach",
                PrimitiveKind::FreeSpace,
                PrimitiveParams::FreeSpace {
                    waypoints: [0, 1500],
                    trajectory: vec![TrajectoryPoint {
                        time_secs: 0.0,
                        position_m: [0.5, 0.0, 0.3],
                        quaternion_xyzw: [1.0, 0.0, 0.0, 0.0],
                        gripper_g: 1.0,
                        force_n: [0.0; 3],
                    }],
                    visual_reference: None,
                },
                TransitionEvent::MakingContact,
            ),
            node(
                "slide",
                PrimitiveKind::Plane,
                PrimitiveParams::Plane {
                    normal: [0.0, 0.0, 1.0],
                    residual_m: 0.0004,
                    trajectory: Vec::new(),
                    visual_reference: None,
                },
                TransitionEvent::BreakingContact,
            ),
            node(
                "push",
                PrimitiveKind::Translation,
                PrimitiveParams::Translation {
                    direction: [0.0, 0.0, -1.0],
                    residual_m: 0.001,
                },
                TransitionEvent::MakingContact,
            ),
            node(
                "turn",
                PrimitiveKind::Rotation,
                PrimitiveParams::Rotation {
                    axis: [0.0, 0.0, 1.0],
                    point_m: [0.5, 0.0, 0.1],
                    angle_rad: 1.57,
                    residual_m: 0.002,
                    hand_start: None,
                    about_tool_axis: false,
                },
                TransitionEvent::Done,
            ),
        ],
        edges: vec![
            Edge {
                from: "approach".into(),
                to: "slide".into(),
                on: TransitionEvent::MakingContact,
            },
            Edge {
                from: "slide".into(),
                to: "push".into(),
                on: TransitionEvent::BreakingContact,
            },
            Edge {
                from: "push".into(),
                to: "turn".into(),
                on: TransitionEvent::MakingContact,
            },
        ],
        release_at_end: true,
    }
}

#[test]
fn round_trips_through_json_unchanged() {
    let g = sample();
    g.validate().expect("the sample is valid");
    let text = g.to_json();
    let back = PolicyGraph::from_json(&text).expect("loads");
    assert_eq!(back, g);
    assert_eq!(back.to_json(), text, "serialisation is stable");
}

#[test]
fn demonstrated_trajectories_round_trip_to_the_last_bit() {
    // A policy saved and loaded must run exactly like the one taught in memory: contact
    // simulations amplify a one-ulp difference in a waypoint into another outcome.
    let mut g = sample();
    let mut x = 0.123_456_789_f64;
    let mut traj = Vec::new();
    for k in 0..2000 {
        x = (x * 3.987_654_321 + 0.1).fract();
        let q = nalgebra::UnitQuaternion::from_euler_angles(x, 1.0 - x, x * x);
        let pose = nalgebra::Isometry3::from_parts(
            // Anywhere in the arm's reach, with every bit of the mantissa used.
            nalgebra::Translation3::new(x, x / 3.0, 0.3 + 0.2 * (x * 7.0).sin()),
            q,
        );
        traj.push(TrajectoryPoint::new(k as f64 * 0.01, &pose, x).with_force([x, -x, x / 7.0]));
    }
    if let PrimitiveParams::FreeSpace { trajectory, .. } = &mut g.nodes[0].params {
        *trajectory = traj;
    }
    let back = PolicyGraph::from_json(&g.to_json()).expect("loads");
    assert!(back == g, "a float changed on the way through JSON");
}

fn reject(mutate: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(&sample().to_json()).expect("json");
    mutate(&mut v);
    PolicyGraph::from_json(&v.to_string())
        .expect_err("must be rejected")
        .to_string()
}

#[test]
fn malformed_graphs_are_rejected_with_the_path_to_the_field() {
    let e = reject(|v| v["nodes"][2]["kind"] = "spring".into());
    assert!(e.contains("nodes[2].kind") && e.contains("spring"), "{e}");
    let e = reject(|v| v["edges"][1]["to"] = "nowhere".into());
    assert!(e.contains("edges[1].to") && e.contains("nowhere"), "{e}");
    let e = reject(|v| v["start"] = "missing".into());
    assert!(e.contains("start") && e.contains("missing"), "{e}");
    let e = reject(|v| {
        v.as_object_mut().expect("object").remove("start");
    });
    assert!(e.contains("start"), "{e}");
    let e = reject(|v| v["nodes"][1]["params"]["normal"] = serde_json::json!([0.0, 0.0, 2.0]));
    assert!(
        e.contains("nodes[1].params.normal") && e.contains("unit"),
        "{e}"
    );
    // A plane's reference image with two pixels but one point and one descriptor.
    let e = reject(|v| {
        v["nodes"][1]["params"]["visual_reference"] = serde_json::json!({
            "base_from_ee": v["nodes"][0]["params"]["trajectory"][0].clone(),
            "size_px": [640, 480],
            "pixels": [[1.0, 2.0], [3.0, 4.0]],
            "points_m": [[0.0, 0.0, 0.3]],
            "descriptors": vec![0u8; 128],
        })
    });
    assert!(
        e.contains("nodes[1].params.visual_reference") && e.contains("2 pixels, 1 points"),
        "{e}"
    );
    let e = reject(|v| v["nodes"][3]["params"]["model"] = "translation".into());
    assert!(e.contains("nodes[3]"), "{e}");
    let e = reject(|v| v["nodes"][0]["colour"] = "red".into());
    assert!(e.contains("nodes[0]") && e.contains("colour"), "{e}");
    let e = reject(|v| v["schema_version"] = 99.into());
    assert!(e.contains("schema_version") && e.contains("99"), "{e}");
    let e = reject(|v| v["nodes"][1]["id"] = "approach".into());
    assert!(e.contains("nodes[1].id") && e.contains("twice"), "{e}");
    let e = reject(|v| {
        v["nodes"][0]["params"]["trajectory"][0]["position_m"] =
            serde_json::json!([1e300, 0.0, 0.3])
    });
    assert!(
        e.contains("nodes[0].params.trajectory[0].position_m") && e.contains("reach"),
        "{e}"
    );
    let e = PolicyGraph::from_json("{ not json")
        .expect_err("syntax")
        .to_string();
    assert!(e.contains("policy graph"), "{e}");
}

#[test]
fn each_change_makes_a_new_version_and_leaves_the_old_one() {
    let g = sample();
    let next = g
        .revise(|n| n.nodes[2].kind = PrimitiveKind::Translation)
        .expect("valid change");
    assert_eq!((next.version, next.parent_version), (4, Some(3)));
    assert_eq!(g.version, 3);
    let bad = g.revise(|n| n.start = "gone".into());
    assert!(bad.is_err());
}

#[test]
fn exports_graphviz_dot() {
    let dot = sample().to_dot();
    assert!(dot.starts_with("digraph policy"));
    assert!(
        dot.contains("\"slide\" -> \"push\" [label=\"BreakingContact\"]"),
        "{dot}"
    );
    assert!(dot.contains("__start -> \"approach\""));
}

#[test]
fn the_committed_schema_matches_the_types() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/schema/policy_graph.schema.json"
    );
    let generated = policy_graph_schema();
    if std::env::var_os("EC_STUDIO_WRITE_SCHEMA").is_some() {
        std::fs::write(path, &generated).expect("writable");
    }
    let committed = std::fs::read_to_string(path).expect("the schema file is committed");
    assert_eq!(
        committed, generated,
        "regenerate with EC_STUDIO_WRITE_SCHEMA=1 cargo test -p lfd"
    );
}

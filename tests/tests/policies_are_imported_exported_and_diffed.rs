//! Policy versions over the API: imported (checked as `studio policy check` checks, up to an
//! upload limit far above the request limit), exported as a file, and two versions diffed —
//! and a refused import stores nothing.

use axum::http::{StatusCode, header};
use lfd::synthetic::{demonstration, phase};
use studio_server::http::router;

const TOKEN: &str = "policies-test-token";

async fn call(
    app: &axum::Router,
    method: &str,
    uri: &str,
    body: Option<String>,
) -> (StatusCode, serde_json::Value, axum::http::HeaderMap) {
    let a = studio_tests::http::call(app, TOKEN, method, uri, body.as_deref()).await;
    let v = serde_json::from_slice(&a.body)
        .unwrap_or_else(|_| serde_json::Value::String(String::from_utf8_lossy(&a.body).into()));
    (a.status, v, a.headers)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn versions_are_imported_exported_and_diffed_and_bad_imports_change_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (state, cell) = studio_tests::app_state(dir.path(), "cell.xml", TOKEN, "127.0.0.1:8080");
    let app = router(state);
    let demo = demonstration(
        &[
            phase(1.0, [0.05, 0.0, 0.0], 0.0, 0.0, 1.0),
            phase(1.0, [0.0, 0.05, 0.0], 0.0, 0.0, 1.0),
        ],
        100.0,
        0.0,
        1,
    );
    let graph: serde_json::Value = serde_json::from_str(
        &studio_server::eval::baseline_policy(&demo, "insertion_puzzle").to_json(),
    )
    .expect("JSON");
    let body = |name: &str, policy: &serde_json::Value, extra: &str| {
        format!(r#"{{"name":"{name}","policy":{policy}{extra}}}"#)
    };

    // Bigger than the 64 KiB request limit, within the upload limit: a long reason.
    let reason = "r".repeat(100 * 1024);
    let (code, v1, _) = call(
        &app,
        "POST",
        "/api/v1/policies",
        Some(body("p", &graph, &format!(r#","reason":"{reason}""#))),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{v1}");
    assert_eq!(
        (v1["version"].as_i64(), v1["reason"].as_str().map(str::len)),
        (Some(1), Some(reason.len()))
    );

    // A second version, a node's trajectory moved.
    let mut moved = graph.clone();
    let first = &mut moved["nodes"][0]["params"]["trajectory"][0]["position_m"][0];
    *first = serde_json::json!(first.as_f64().expect("a coordinate") + 0.001);
    let v1_id = v1["id"].as_i64().expect("id");
    let (code, v2, _) = call(
        &app,
        "POST",
        "/api/v1/policies",
        Some(body(
            "p",
            &moved,
            &format!(r#","parent_id":{v1_id},"author":"alice""#),
        )),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{v2}");
    assert_eq!(
        (v2["version"].as_i64(), v2["parent_id"].as_i64()),
        (Some(2), Some(v1_id))
    );
    let v2_id = v2["id"].as_i64().expect("id");

    let (code, d, _) = call(
        &app,
        "GET",
        &format!("/api/v1/policies/{v1_id}/diff/{v2_id}"),
        None,
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{d}");
    assert_eq!(
        d["nodes_changed"],
        serde_json::json!({ "trajectory": ["params"] }),
        "{d}"
    );
    assert_eq!(d["nodes_added"], serde_json::json!([]));
    assert_eq!(d["edges_added"], serde_json::json!([]));
    let (code, same, _) = call(
        &app,
        "GET",
        &format!("/api/v1/policies/{v1_id}/diff/{v1_id}"),
        None,
    )
    .await;
    assert_eq!(code, StatusCode::OK);
    assert_eq!(same["nodes_changed"], serde_json::json!({}));

    let (code, exported, headers) = call(
        &app,
        "GET",
        &format!("/api/v1/policies/{v2_id}/export"),
        None,
    )
    .await;
    assert_eq!(code, StatusCode::OK);
    assert!(
        headers[header::CONTENT_DISPOSITION]
            .to_str()
            .is_ok_and(|d| d.contains("attachment") && d.contains("p-v2.json")),
        "{headers:?}"
    );
    let (_, shown, _) = call(&app, "GET", &format!("/api/v1/policies/{v2_id}"), None).await;
    assert_eq!(exported, shown);
    assert_eq!(exported["version"], 2, "the file says which version it is");

    // Refused imports, each naming what is wrong; nothing is stored.
    let mut bad = graph.clone();
    bad["nodes"][0]["bogus"] = serde_json::json!(1);
    let oversize = format!(r#","reason":"{}""#, "x".repeat(9 * 1024 * 1024));
    for (b, want, says) in [
        (body("p", &bad, ""), StatusCode::BAD_REQUEST, "bogus"),
        (
            body("p", &graph, r#","parent_id":99"#),
            StatusCode::NOT_FOUND,
            "99",
        ),
        (body("../p", &graph, ""), StatusCode::BAD_REQUEST, "'../p'"),
        (
            r#"{"name":"p"}"#.to_string(),
            StatusCode::BAD_REQUEST,
            "policy",
        ),
        (
            body("p", &graph, &oversize),
            StatusCode::PAYLOAD_TOO_LARGE,
            "larger than",
        ),
    ] {
        let (code, e, _) = call(&app, "POST", "/api/v1/policies", Some(b)).await;
        assert_eq!(code, want, "{e}");
        assert!(
            e["error"].as_str().unwrap_or("").contains(says),
            "{says}: {e}"
        );
    }
    let (_, list, _) = call(&app, "GET", "/api/v1/policies", None).await;
    assert_eq!(list.as_array().map(Vec::len), Some(2), "{list}");
    let (code, _, _) = call(&app, "GET", "/api/v1/policies/99/export", None).await;
    assert_eq!(code, StatusCode::NOT_FOUND);
    cell.shutdown();
}

//! Who may call the server: every route wants the token; a browser gets it as a cookie from
//! the URL printed at start; a state-changing request must be JSON from this server's own
//! origin and host — so a page on another site cannot undo an e-stop with a form.

use std::time::Duration;

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use http_body_util::BodyExt;
use studio_server::http::{BODY_LIMIT_BYTES, ROUTES, TOKEN_COOKIE, router};
use tower::ServiceExt;

const TOKEN: &str = "0123456789abcdef0123456789abcdef";
const HOST: &str = "127.0.0.1:8080";

async fn send(
    app: &axum::Router,
    req: Request<Body>,
) -> (StatusCode, axum::http::HeaderMap, String) {
    let resp = app.clone().oneshot(req).await.expect("the router answers");
    let (status, headers) = (resp.status(), resp.headers().clone());
    let bytes = resp.into_body().collect().await.expect("body").to_bytes();
    (
        status,
        headers,
        String::from_utf8_lossy(&bytes).into_owned(),
    )
}

fn request(method: &str, uri: &str) -> axum::http::request::Builder {
    Request::builder()
        .method(method)
        .uri(uri)
        .header(header::HOST, HOST)
}

async fn mode(app: &axum::Router) -> String {
    let (_, _, body) = send(
        app,
        request("GET", "/api/v1/status")
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    let v: serde_json::Value = serde_json::from_str(&body).expect("status is JSON");
    v["mode"].as_str().unwrap_or("").to_string()
}

async fn wait_mode(app: &axum::Router, want: &str) {
    for _ in 0..300 {
        if mode(app).await == want {
            return;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    panic!(
        "the cell never reached mode {want} (now {})",
        mode(app).await
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_route_wants_the_token_and_a_cross_site_form_cannot_recover() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (state, cell) = studio_tests::app_state(dir.path(), "cell.xml", TOKEN, HOST);
    let app = router(state);

    // Without the token, or with a wrong one, every route answers 401 and names what to do.
    for (method, path) in ROUTES {
        for auth in [
            None,
            Some("Bearer nope"),
            Some("Bearer 0123456789abcdef0123456789abcdeg"),
        ] {
            let mut r = request(method, path).header(header::CONTENT_TYPE, "application/json");
            if let Some(a) = auth {
                r = r.header(header::AUTHORIZATION, a);
            }
            let (code, headers, body) = send(&app, r.body(Body::empty()).expect("request")).await;
            assert_eq!(
                code,
                StatusCode::UNAUTHORIZED,
                "{method} {path} {auth:?}: {body}"
            );
            assert!(body.contains("token"), "{body}");
            assert_eq!(headers[header::WWW_AUTHENTICATE], "Bearer");
        }
    }

    // The OpenAPI document lists every route of the router (and only those), and every path
    // and method in it refuses a request without the token.
    let (code, _, doc) = send(
        &app,
        request("GET", "/api/openapi.json")
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{doc}");
    let doc: serde_json::Value = serde_json::from_str(&doc).expect("JSON");
    assert!(
        doc["openapi"]
            .as_str()
            .is_some_and(|v| v.starts_with("3.1")),
        "{}",
        doc["openapi"]
    );
    let mut documented: Vec<(String, String)> = Vec::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for method in item.as_object().expect("methods").keys() {
            documented.push((method.to_uppercase(), path.clone()));
        }
    }
    documented.sort();
    let mut routed: Vec<(String, String)> = ROUTES
        .iter()
        // The app's page and its built files are not API: not in the document.
        .filter(|(_, p)| p.starts_with("/api"))
        .map(|(m, p)| (m.to_string(), p.to_string()))
        .collect();
    routed.sort();
    assert_eq!(documented, routed, "the document and the router disagree");
    for (method, path) in &documented {
        let concrete = path
            .replace("{name}", "x")
            .replace("{id}", "1")
            .replace("{other}", "2");
        let (code, _, body) = send(
            &app,
            request(method, &concrete)
                .header(header::CONTENT_TYPE, "application/json")
                .body(Body::empty())
                .expect("request"),
        )
        .await;
        assert_eq!(
            code,
            StatusCode::UNAUTHORIZED,
            "{method} {concrete}: {body}"
        );
    }

    // A browser without the token gets a page that says what to do.
    let (code, headers, page) = send(
        &app,
        request("GET", "/")
            .header(header::ACCEPT, "text/html,application/xhtml+xml")
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::UNAUTHORIZED);
    assert!(
        headers[header::CONTENT_TYPE]
            .to_str()
            .is_ok_and(|c| c.starts_with("text/html"))
    );
    assert!(
        page.contains("/?token=") && page.contains("studio serve"),
        "{page}"
    );

    // The first visit: the token in the URL becomes a cookie and leaves the address bar.
    let (code, headers, _) = send(
        &app,
        request("GET", &format!("/?token={TOKEN}"))
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::SEE_OTHER);
    assert_eq!(headers[header::LOCATION], "/");
    let set = headers[header::SET_COOKIE].to_str().expect("ascii");
    assert!(
        set.starts_with(&format!("{TOKEN_COOKIE}={TOKEN};")),
        "{set}"
    );
    assert!(
        set.contains("HttpOnly") && set.contains("SameSite=Strict"),
        "{set}"
    );
    let cookie = format!("{TOKEN_COOKIE}={TOKEN}");
    let (code, _, page) = send(
        &app,
        request("GET", "/")
            .header(header::COOKIE, &cookie)
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(
        code,
        StatusCode::OK,
        "the browser app (web/dist, built by server/scripts/setup.sh): {page}"
    );
    assert!(page.contains(r#"<div id="app""#), "{page}");
    // The app's bundle, named in its page, is served with its type; nothing else under
    // /assets is (no other file, no way out of the folder).
    let script = page
        .split("src=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .expect("the page names its script");
    assert!(script.starts_with("/assets/"), "{script}");
    let (code, headers, js) = send(
        &app,
        request("GET", script)
            .header(header::COOKIE, &cookie)
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{script}");
    assert!(
        headers[header::CONTENT_TYPE]
            .to_str()
            .is_ok_and(|c| c.starts_with("text/javascript")),
        "{headers:?}"
    );
    assert!(js.len() > 10_000, "the bundle: {} bytes", js.len());
    for bad in [
        "/assets/nosuch.js",
        "/assets/..%2F..%2FCargo.toml",
        "/assets/.hidden.js",
    ] {
        let (code, _, _) = send(
            &app,
            request("GET", bad)
                .header(header::COOKIE, &cookie)
                .body(Body::empty())
                .expect("request"),
        )
        .await;
        assert_eq!(code, StatusCode::NOT_FOUND, "{bad}");
    }
    // A wrong token in the URL is no way in.
    let (code, _, _) = send(
        &app,
        request("GET", "/?token=wrong")
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::UNAUTHORIZED);

    // The page's own e-stop (JSON, same origin, the cookie) stops the robot.
    wait_mode(&app, "hold").await;
    let (code, _, body) = send(
        &app,
        request("POST", "/api/v1/cell/estop")
            .header(header::COOKIE, &cookie)
            .header(header::CONTENT_TYPE, "application/json")
            .header(header::ORIGIN, format!("http://{HOST}"))
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{body}");
    wait_mode(&app, "stopped").await;

    // A form on another site, in a browser that holds the cookie, cannot press recover: a form
    // cannot send JSON (415), and a script there that sends JSON has the other origin (403).
    let (code, _, body) = send(
        &app,
        request("POST", "/api/v1/cell/recover")
            .header(header::COOKIE, &cookie)
            .header(header::CONTENT_TYPE, "application/x-www-form-urlencoded")
            .header(header::ORIGIN, "http://evil.example")
            .body(Body::from("x=1"))
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::UNSUPPORTED_MEDIA_TYPE, "{body}");
    assert!(body.contains("application/json"), "{body}");
    let (code, _, body) = send(
        &app,
        request("POST", "/api/v1/cell/recover")
            .header(header::COOKIE, &cookie)
            .header(header::CONTENT_TYPE, "application/json")
            .header(header::ORIGIN, "http://evil.example")
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::FORBIDDEN, "{body}");
    assert!(body.contains("evil.example"), "{body}");
    // A page that rebinds its own name to 127.0.0.1 sends its own Host.
    let (code, _, body) = send(
        &app,
        Request::builder()
            .method("POST")
            .uri("/api/v1/cell/recover")
            .header(header::HOST, "evil.example:8080")
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .header(header::CONTENT_TYPE, "application/json")
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::FORBIDDEN, "{body}");
    assert!(body.contains("evil.example:8080"), "{body}");
    tokio::time::sleep(Duration::from_millis(50)).await;
    assert_eq!(
        mode(&app).await,
        "stopped",
        "a refused request changed nothing"
    );

    // A body past the limit is refused before it is parsed; the cell is still stopped.
    let big = format!(
        r#"{{"type":"gripper","g":0.5,"pad":"{}"}}"#,
        "x".repeat(BODY_LIMIT_BYTES)
    );
    let (code, _, _) = send(
        &app,
        request("POST", "/api/v1/cell/command")
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .header(header::CONTENT_TYPE, "application/json")
            .body(Body::from(big))
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::PAYLOAD_TOO_LARGE);

    // The API client with the bearer token recovers.
    let (code, _, body) = send(
        &app,
        request("POST", "/api/v1/cell/recover")
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .header(header::CONTENT_TYPE, "application/json")
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::OK, "{body}");
    wait_mode(&app, "hold").await;
    cell.shutdown();
}

/// A POST with the server's token, as this server's page sends it, and `X-Control-Token`
/// when given; (status, JSON body).
async fn post(
    app: &axum::Router,
    path: &str,
    body: &str,
    control: Option<&str>,
) -> (StatusCode, serde_json::Value) {
    let mut r = request("POST", path)
        .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
        .header(header::CONTENT_TYPE, "application/json")
        .header(header::ORIGIN, format!("http://{HOST}"));
    if let Some(c) = control {
        r = r.header(studio_server::http::CONTROL_HEADER, c);
    }
    let (code, _, text) = send(app, r.body(Body::from(body.to_string())).expect("request")).await;
    (
        code,
        serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text)),
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_client_controls_the_robot_others_watch_and_anyone_can_stop_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (state, cell) = studio_tests::app_state(dir.path(), "cell.xml", TOKEN, HOST);
    let app = router(state);
    let gripper = r#"{"type":"gripper","g":0.5}"#;

    // Nobody holds control: a lone technician commands without taking it.
    let (code, e) = post(&app, "/api/v1/cell/command", gripper, None).await;
    assert_eq!(code, StatusCode::OK, "{e}");

    // The bench takes control; a second controller is refused, naming who has it.
    let (code, granted) = post(&app, "/api/v1/control", r#"{"client":"bench"}"#, None).await;
    assert_eq!(code, StatusCode::OK, "{granted}");
    let mine = granted["control_token"]
        .as_str()
        .expect("a control token")
        .to_string();
    let (code, e) = post(&app, "/api/v1/control", r#"{"client":"laptop"}"#, None).await;
    assert_eq!(code, StatusCode::CONFLICT, "{e}");
    assert!(e["error"].as_str().unwrap_or("").contains("'bench'"), "{e}");
    let (code, e) = post(&app, "/api/v1/control", r#"{"client":""}"#, None).await;
    assert_eq!(code, StatusCode::BAD_REQUEST, "{e}");

    // A viewer: 403 on a command, a recording, a load, a job; its e-stop stops the robot.
    for (path, body) in [
        ("/api/v1/cell/command", gripper),
        ("/api/v1/recordings", r#"{"name":"v1"}"#),
        ("/api/v1/cell/load", r#"{"task":"drawer"}"#),
        ("/api/v1/demonstrations", r#"{"name":"v2"}"#),
        ("/api/v1/cell/recover", ""),
    ] {
        let (code, e) = post(&app, path, body, Some("not-the-token")).await;
        assert_eq!(code, StatusCode::FORBIDDEN, "{path}: {e}");
        assert!(
            e["error"]
                .as_str()
                .unwrap_or("")
                .contains("'bench' has control"),
            "{e}"
        );
    }
    let (code, _, list) = send(
        &app,
        request("GET", "/api/v1/recordings")
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(
        (code, list.as_str()),
        (StatusCode::OK, "[]"),
        "watching is allowed; nothing was stored"
    );
    let (code, e) = post(&app, "/api/v1/cell/estop", "", None).await;
    assert_eq!(code, StatusCode::OK, "{e}");
    wait_mode(&app, "stopped").await;
    // Only the holder recovers, and releases.
    let (code, e) = post(&app, "/api/v1/control/release", "", Some("not-the-token")).await;
    assert_eq!(code, StatusCode::FORBIDDEN, "{e}");
    let (code, e) = post(&app, "/api/v1/cell/recover", "", Some(&mine)).await;
    assert_eq!(code, StatusCode::OK, "{e}");
    wait_mode(&app, "hold").await;
    let (code, e) = post(&app, "/api/v1/cell/command", gripper, Some(&mine)).await;
    assert_eq!(code, StatusCode::OK, "{e}");
    let (code, e) = post(&app, "/api/v1/control/release", "", Some(&mine)).await;
    assert_eq!(code, StatusCode::OK, "{e}");
    assert!(e["holder"].is_null(), "{e}");
    // Released: the laptop takes it now, and the bench's old token no longer commands.
    let (code, granted) = post(&app, "/api/v1/control", r#"{"client":"laptop"}"#, None).await;
    assert_eq!(code, StatusCode::OK, "{granted}");
    let laptop = granted["control_token"]
        .as_str()
        .expect("token")
        .to_string();
    let (code, e) = post(&app, "/api/v1/cell/command", gripper, Some(&mine)).await;
    assert_eq!(code, StatusCode::FORBIDDEN, "{e}");

    // Hand-over: the bench asks; its token is not valid until the laptop hands over.
    let (code, e) = post(&app, "/api/v1/control/hand-over", "", Some(&laptop)).await;
    assert_eq!(code, StatusCode::CONFLICT, "nobody asked yet: {e}");
    let (code, asked) = post(
        &app,
        "/api/v1/control/request",
        r#"{"client":"bench"}"#,
        None,
    )
    .await;
    assert_eq!(code, StatusCode::ACCEPTED, "{asked}");
    let bench = asked["control_token"].as_str().expect("token").to_string();
    let (code, e) = post(
        &app,
        "/api/v1/control/request",
        r#"{"client":"cart"}"#,
        None,
    )
    .await;
    assert_eq!(
        code,
        StatusCode::CONFLICT,
        "one request waits at a time: {e}"
    );
    let (code, e) = post(&app, "/api/v1/cell/command", gripper, Some(&bench)).await;
    assert_eq!(code, StatusCode::FORBIDDEN, "not handed over yet: {e}");
    let (code, _, st) = send(
        &app,
        request("GET", "/api/v1/control")
            .header(header::AUTHORIZATION, format!("Bearer {TOKEN}"))
            .body(Body::empty())
            .expect("request"),
    )
    .await;
    assert_eq!(code, StatusCode::OK);
    assert!(st.contains(r#""requested_by":"bench""#), "{st}");
    // Only the holder answers.
    let (code, e) = post(&app, "/api/v1/control/hand-over", "", Some(&bench)).await;
    assert_eq!(code, StatusCode::FORBIDDEN, "{e}");
    let (code, e) = post(&app, "/api/v1/control/decline", "", Some(&laptop)).await;
    assert_eq!(code, StatusCode::OK, "{e}");
    assert!(e["requested_by"].is_null(), "{e}");
    let (code, e) = post(&app, "/api/v1/control/hand-over", "", Some(&laptop)).await;
    assert_eq!(code, StatusCode::CONFLICT, "declined, nothing waits: {e}");
    // Asked again and handed over: the bench commands, the laptop watches.
    let (code, asked) = post(
        &app,
        "/api/v1/control/request",
        r#"{"client":"bench"}"#,
        None,
    )
    .await;
    assert_eq!(code, StatusCode::ACCEPTED, "{asked}");
    let bench = asked["control_token"].as_str().expect("token").to_string();
    let (code, e) = post(&app, "/api/v1/control/hand-over", "", Some(&laptop)).await;
    assert_eq!(code, StatusCode::OK, "{e}");
    assert_eq!(e["holder"], "bench", "{e}");
    let (code, e) = post(&app, "/api/v1/cell/command", gripper, Some(&bench)).await;
    assert_eq!(code, StatusCode::OK, "{e}");
    let (code, e) = post(&app, "/api/v1/cell/command", gripper, Some(&laptop)).await;
    assert_eq!(code, StatusCode::FORBIDDEN, "{e}");
    cell.shutdown();
}

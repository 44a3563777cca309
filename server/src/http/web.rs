//! The studio's browser app: the single-page app that Vite builds from `web/` into
//! `web/dist` (the set-up runs `npm ci` and the build), read from disk on each request, so a
//! rebuilt app is served without restarting the studio. Behind the access guard like every
//! route: the first visit's `/?token=…` sets the cookie the app's requests carry.

use axum::extract::Path;
use axum::http::{StatusCode, header};
use axum::response::{Html, IntoResponse, Response};

/// `/`: the app's page (503 with what to run when the app is not built).
pub(super) async fn index() -> Response {
    let file = crate::paths::web_dir().join("index.html");
    match tokio::fs::read(&file).await {
        Ok(bytes) => (
            [
                (header::CONTENT_TYPE, "text/html; charset=utf-8"),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            bytes,
        )
            .into_response(),
        Err(e) => (
            StatusCode::SERVICE_UNAVAILABLE,
            Html(format!(
                "<!doctype html><meta charset=utf-8><title>EC Studio: the app is not built</title>\
                 <body style=\"font-family:sans-serif;margin:3em\"><h1>EC Studio</h1>\
                 <p>The browser app is not built ({}: {e}). Run <code>bash \
                 server/scripts/setup.sh</code> (it runs <code>npm ci</code> and \
                 <code>npm run build</code> in <code>web/</code>), then reload this page. \
                 The API under <code>/api</code> works meanwhile.</p>",
                html_escape(&file.display().to_string())
            )),
        )
            .into_response(),
    }
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The content type of a built file, by its extension.
fn content_type(name: &str) -> Option<&'static str> {
    let ext = name.rsplit_once('.')?.1;
    Some(match ext {
        "js" | "mjs" => "text/javascript; charset=utf-8",
        "css" => "text/css; charset=utf-8",
        "svg" => "image/svg+xml",
        "png" => "image/png",
        "woff2" => "font/woff2",
        "json" | "map" => "application/json",
        "wasm" => "application/wasm",
        _ => return None,
    })
}

/// `/assets/{file}`: a built file (its name carries its hash, so it is cached for good).
pub(super) async fn asset(Path(file): Path<String>) -> Response {
    let plain = !file.is_empty()
        && !file.starts_with('.')
        && file
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_'));
    let Some(kind) = content_type(&file).filter(|_| plain) else {
        return (StatusCode::NOT_FOUND, format!("no asset '{file}'")).into_response();
    };
    match tokio::fs::read(crate::paths::web_dir().join("assets").join(&file)).await {
        Ok(bytes) => (
            [
                (header::CONTENT_TYPE, kind),
                (header::CACHE_CONTROL, "public, max-age=31536000, immutable"),
            ],
            bytes,
        )
            .into_response(),
        Err(_) => (StatusCode::NOT_FOUND, format!("no asset '{file}'")).into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_files_have_their_types_and_nothing_else_is_served() {
        assert_eq!(
            content_type("index-3f2a.js"),
            Some("text/javascript; charset=utf-8")
        );
        assert_eq!(
            content_type("index-3f2a.css"),
            Some("text/css; charset=utf-8")
        );
        assert_eq!(content_type("passwd"), None);
        assert_eq!(content_type("x.sh"), None);
    }
}

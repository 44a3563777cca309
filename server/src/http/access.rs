//! Who may use the server, and from where.
//!
//! Every request must carry the server's token: `Authorization: Bearer <token>` (API clients),
//! or the cookie set when a browser first opens the URL printed at start (`/?token=<token>`,
//! answered with the cookie and a redirect to the same page without the token, as Jupyter
//! does). A request that changes state (anything but GET, HEAD and OPTIONS) must also say
//! `Content-Type: application/json`, and its `Origin`, when the browser sends one, must be this
//! server — so a page on another site cannot press *recover* through a form, even in a browser
//! that holds the cookie. The `Host` header must name this server (a DNS-rebinding page names
//! its own). Bodies are limited to [`BODY_LIMIT_BYTES`].

use std::net::SocketAddr;

use axum::body::Body;
use axum::extract::{Request, State};
use axum::http::{HeaderMap, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use rand::RngCore;

use super::state::AppState;

/// The largest request body a route reads, bytes.
pub const BODY_LIMIT_BYTES: usize = 64 * 1024;

/// The cookie that carries the token for a browser.
pub const TOKEN_COOKIE: &str = "ec_studio_token";

/// The token and the host names this server answers to.
#[derive(Clone)]
pub struct Access {
    token: String,
    hosts: Vec<String>,
    /// Listening on every interface: any IP address with this port is this server too (a
    /// DNS-rebinding page names a host, not an address).
    any_address_port: Option<u16>,
}

impl std::fmt::Debug for Access {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Access")
            .field("token", &"…")
            .field("hosts", &self.hosts)
            .field("any_address_port", &self.any_address_port)
            .finish()
    }
}

impl Access {
    /// Access with `token`, for a server listening on `addr`: the `Host` it accepts is the
    /// address itself, and `localhost` / `127.0.0.1` / `[::1]` with its port when it listens on
    /// a loopback or unspecified address; on an unspecified address (`0.0.0.0`), also any IP
    /// address with its port (the machine's LAN address).
    pub fn new(token: impl Into<String>, addr: SocketAddr) -> Self {
        let port = addr.port();
        let mut hosts = vec![addr.to_string()];
        if addr.ip().is_loopback() || addr.ip().is_unspecified() {
            for h in ["localhost", "127.0.0.1", "[::1]"] {
                hosts.push(format!("{h}:{port}"));
            }
        }
        Access {
            token: token.into(),
            hosts,
            any_address_port: addr.ip().is_unspecified().then_some(port),
        }
    }

    /// Access with a fresh random token (128 bits, hex).
    pub fn random(addr: SocketAddr) -> Self {
        Access::new(random_hex(16), addr)
    }

    /// The URL to open, with the one-time token: `http://<addr>/?token=…`.
    pub fn url(&self, addr: SocketAddr) -> String {
        format!("http://{addr}/?token={}", self.token)
    }

    fn is_this_host(&self, host: &str) -> bool {
        self.hosts.iter().any(|a| a.eq_ignore_ascii_case(host))
            || self
                .any_address_port
                .is_some_and(|port| host.parse::<SocketAddr>().is_ok_and(|a| a.port() == port))
    }

    fn is_token(&self, candidate: &str) -> bool {
        // Compared in time independent of where they differ.
        let (a, b) = (self.token.as_bytes(), candidate.as_bytes());
        a.len() == b.len() && a.iter().zip(b).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
    }
}

/// `n` random bytes from the OS-seeded generator, as hex.
pub(super) fn random_hex(n: usize) -> String {
    let mut bytes = vec![0u8; n];
    rand::rng().fill_bytes(&mut bytes);
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn refuse(status: StatusCode, message: String) -> Response {
    (status, axum::Json(serde_json::json!({ "error": message }))).into_response()
}

/// A 401: `body` with the challenge that names the scheme.
fn unauthorized(body: impl IntoResponse) -> Response {
    let mut r = (StatusCode::UNAUTHORIZED, body).into_response();
    r.headers_mut().insert(
        header::WWW_AUTHENTICATE,
        header::HeaderValue::from_static("Bearer"),
    );
    r
}

fn header_str(headers: &HeaderMap, name: header::HeaderName) -> Option<&str> {
    headers.get(name).and_then(|v| v.to_str().ok())
}

fn bearer(headers: &HeaderMap) -> Option<&str> {
    header_str(headers, header::AUTHORIZATION).and_then(|v| v.strip_prefix("Bearer "))
}

fn cookie(headers: &HeaderMap) -> Option<&str> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|kv| kv.trim().split_once('='))
        .find(|(k, _)| *k == TOKEN_COOKIE)
        .map(|(_, v)| v)
}

fn query_token(query: Option<&str>) -> Option<&str> {
    query?
        .split('&')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| *k == "token")
        .map(|(_, v)| v)
}

/// The middleware: checks the host, the token, and for state-changing requests the content
/// type and the origin; answers 403, 401 or 415 with `{"error": …}` naming what is wrong.
pub(super) async fn guard(State(s): State<AppState>, req: Request, next: Next) -> Response {
    let access = &s.access;
    let headers = req.headers();
    let host = header_str(headers, header::HOST);
    if let Some(h) = host
        && !access.is_this_host(h)
    {
        return refuse(
            StatusCode::FORBIDDEN,
            format!(
                "Host '{h}' is not this server ({})",
                access.hosts.join(", ")
            ),
        );
    }
    let authenticated = bearer(headers).is_some_and(|t| access.is_token(t))
        || cookie(headers).is_some_and(|t| access.is_token(t));
    if !authenticated {
        // The first visit: the token in the query becomes a cookie, and the address bar loses
        // it (the redirect), so it is not left in the history or in a shared screenshot.
        if req.method() == Method::GET
            && query_token(req.uri().query()).is_some_and(|t| access.is_token(t))
        {
            let path = req.uri().path().to_string();
            return Response::builder()
                .status(StatusCode::SEE_OTHER)
                .header(header::LOCATION, path)
                .header(
                    header::SET_COOKIE,
                    format!(
                        "{TOKEN_COOKIE}={}; HttpOnly; SameSite=Strict; Path=/",
                        access.token
                    ),
                )
                .body(Body::empty())
                .unwrap_or_else(|_| StatusCode::INTERNAL_SERVER_ERROR.into_response());
        }
        let wants_page =
            header_str(headers, header::ACCEPT).is_some_and(|a| a.contains("text/html"));
        return if wants_page {
            // A person at a browser (a bookmark, or a token from an earlier start): a page
            // that says what to do, not JSON.
            unauthorized(axum::response::Html(
                "<!doctype html><meta charset=utf-8><title>EC Studio: token needed</title>\
                 <body style=\"font-family:sans-serif;margin:3em\"><h1>EC Studio</h1>\
                 <p>This server needs its token: open the URL that <code>studio serve</code> \
                 printed when it started (it ends in <code>/?token=…</code>). A token from an \
                 earlier start no longer works. API clients send <code>Authorization: Bearer \
                 &lt;token&gt;</code>.</p>\
                 <form method=get action=\"/\"><label>Token <input name=token \
                 autocomplete=off size=34></label> <button>Sign in</button></form>",
            ))
        } else {
            unauthorized(axum::Json(serde_json::json!({
                "error": "this server needs its token: open the URL it printed at start, or \
                          send 'Authorization: Bearer <token>'"
            })))
        };
    }
    let safe = matches!(*req.method(), Method::GET | Method::HEAD | Method::OPTIONS);
    if !safe {
        let json = header_str(headers, header::CONTENT_TYPE).is_some_and(|c| {
            c.split(';')
                .next()
                .is_some_and(|m| m.trim().eq_ignore_ascii_case("application/json"))
        });
        if !json {
            return refuse(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                format!(
                    "{} {}: a request that changes state must be 'Content-Type: application/json'",
                    req.method(),
                    req.uri().path()
                ),
            );
        }
    }
    // A WebSocket is opened by a GET that any page's script can make (with the cookie): its
    // Origin is checked as a state-changing request's is.
    let upgrade =
        header_str(headers, header::UPGRADE).is_some_and(|u| u.eq_ignore_ascii_case("websocket"));
    if (!safe || upgrade)
        && let Some(origin) = header_str(headers, header::ORIGIN)
    {
        let own = host.is_some_and(|h| origin.eq_ignore_ascii_case(&format!("http://{h}")));
        if !own {
            return refuse(
                StatusCode::FORBIDDEN,
                format!("Origin '{origin}' is not this server: refused"),
            );
        }
    }
    next.run(req).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hosts_a_server_answers_to_follow_the_address_it_listens_on() {
        let local = Access::new("t", "127.0.0.1:8080".parse().expect("addr"));
        for h in [
            "127.0.0.1:8080",
            "localhost:8080",
            "LOCALHOST:8080",
            "[::1]:8080",
        ] {
            assert!(local.is_this_host(h), "{h}");
        }
        for h in [
            "evil.example:8080",
            "127.0.0.1:9090",
            "192.168.1.5:8080",
            "localhost",
        ] {
            assert!(!local.is_this_host(h), "{h}");
        }
        let every = Access::new("t", "0.0.0.0:8080".parse().expect("addr"));
        assert!(every.is_this_host("192.168.1.5:8080") && every.is_this_host("localhost:8080"));
        assert!(!every.is_this_host("evil.example:8080") && !every.is_this_host("192.168.1.5:81"));
        let lan = Access::new("t", "192.168.1.5:8080".parse().expect("addr"));
        assert!(lan.is_this_host("192.168.1.5:8080") && !lan.is_this_host("localhost:8080"));
        assert!(local.is_token("t") && !local.is_token("T") && !local.is_token("tt"));
    }
}

//! The live report page over HTTP for `stylfab watch --serve`: the page's files from memory
//! (nothing else: no file system access, so no path traversal and no listing) and
//! `/events`, a server-sent event stream that says the number of each new page.
//!
//! Bound to loopback (the default), it answers only requests whose `Host` names loopback
//! (`127.0.0.1`, `localhost`, `[::1]`), so a web page elsewhere cannot read the report
//! through DNS rebinding.
//!
//! With an [`Editor`], and only on loopback, it also takes the page's edits under `/edit/`
//! (see [`crate::edit`]): `POST /edit/paint?target=NODE.PARAM` (a PNG, or raw RGB rows as
//! `application/octet-stream`),
//! `POST /edit/param`, `POST /edit/parts` and `POST /edit/region` (JSON), and `GET /edit/file?target=...` (the
//! painted file as it is). Each needs the session's token in `X-Stylfab-Token`, a loopback
//! `Origin` when one is sent, and a body within its size limit; a write is told to every
//! page as an `edited` event on `/events`.

use std::io::Write;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex, RwLock};
use std::time::Duration;

use crate::edit::{EditError, Editor};
use crate::page::{Page, INDEX};

/// How often idle event streams get a comment line, so dead clients are noticed.
const HEARTBEAT: Duration = Duration::from_secs(15);

struct Shared {
    page: RwLock<(u64, Page)>,
    editor: Option<Arc<Editor>>,
    clients: Mutex<Vec<Box<dyn Write + Send>>>,
}

/// A running server; it stops with the process.
#[derive(Clone)]
pub struct Server {
    shared: Arc<Shared>,
    pub addr: SocketAddr,
}

impl Server {
    /// Listens on `addr` (`127.0.0.1:0` picks a free port) and serves in the background.
    pub fn start(addr: &str, editor: Option<Arc<Editor>>) -> Result<Server, String> {
        let http = tiny_http::Server::http(addr).map_err(|e| format!("cannot listen on {addr}: {e}"))?;
        let addr = http
            .server_addr()
            .to_ip()
            .ok_or_else(|| format!("{addr} is not an IP address"))?;
        let shared = Arc::new(Shared {
            page: RwLock::new((0, Page::default())),
            editor,
            clients: Mutex::new(Vec::new()),
        });
        let s = shared.clone();
        let loopback = addr.ip().is_loopback();
        std::thread::Builder::new()
            .name("serve".into())
            .spawn(move || {
                for request in http.incoming_requests() {
                    handle(&s, request, loopback);
                }
            })
            .map_err(|e| e.to_string())?;
        let s = shared.clone();
        std::thread::Builder::new()
            .name("heartbeat".into())
            .spawn(move || loop {
                std::thread::sleep(HEARTBEAT);
                broadcast(&s, ": still here\n\n");
            })
            .map_err(|e| e.to_string())?;
        Ok(Server { shared, addr })
    }

    /// Replaces the page and tells every open browser its number.
    pub fn publish(&self, seq: u64, page: Page) {
        *self.shared.page.write().unwrap() = (seq, page);
        broadcast(&self.shared, &format!("data: {seq}\n\n"));
    }
}

impl Server {
    /// Shows a new output before its run ends: serves its picture as `live/<node>.<port>.png`
    /// beside the current page and tells every page (an `output` event with its address), so
    /// the editor's overlays and the node's figure change while later nodes still run.
    pub fn push_output(&self, node: &str, port: &str, hash: &str, value: &stylfab_nodes::api::Value) {
        let bytes = std::sync::Arc::new(crate::export::encode_file(value));
        let name = format!("live/{node}.{port}.png");
        let src = crate::page::src(&name, hash, true);
        self.shared.page.write().unwrap().1.files.insert(name, bytes);
        let event = serde_json::json!({"node": node, "port": port, "src": src});
        broadcast(&self.shared, &format!("event: output\ndata: {event}\n\n"));
    }
}

fn broadcast(shared: &Shared, message: &str) {
    let mut clients = shared.clients.lock().unwrap();
    clients.retain_mut(|c| c.write_all(message.as_bytes()).and_then(|_| c.flush()).is_ok());
}

fn content_type(name: &str) -> &'static str {
    match name.rsplit('.').next() {
        Some("html") => "text/html; charset=utf-8",
        Some("png") => "image/png",
        Some("svg") => "image/svg+xml",
        Some("json") => "application/json",
        _ => "application/octet-stream",
    }
}

fn header(name: &str, value: &str) -> tiny_http::Header {
    tiny_http::Header::from_bytes(name.as_bytes(), value.as_bytes()).expect("a valid header")
}

/// Whether a `Host` header names this machine's loopback (any port).
fn loopback_host(host: &str) -> bool {
    let name = match host.strip_prefix('[') {
        Some(rest) => rest.split(']').next().unwrap_or(""),
        None => host.rsplit_once(':').map_or(host, |(h, _)| h),
    };
    name.eq_ignore_ascii_case("localhost")
        || name.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

fn handle(shared: &Shared, request: tiny_http::Request, loopback: bool) {
    use tiny_http::{Method, Response};
    if loopback {
        let host = request
            .headers()
            .iter()
            .find(|h| h.field.equiv("Host"))
            .map(|h| h.value.as_str().to_string());
        // HTTP/1.0 clients may send none; browsers always do
        if host.is_some_and(|h| !loopback_host(&h)) {
            let _ = request.respond(Response::from_string("wrong host\n").with_status_code(403));
            return;
        }
    }
    let get = matches!(request.method(), Method::Get | Method::Head);
    if request.url().starts_with("/edit/") {
        edit(shared, request, loopback);
        return;
    }
    if !get {
        let _ = request.respond(Response::from_string("only GET\n").with_status_code(405));
        return;
    }
    let path = request.url().split(['?', '#']).next().unwrap_or("/").to_string();
    if path == "/events" {
        let seq = shared.page.read().unwrap().0;
        let mut w = request.into_writer();
        let head = format!(
            "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nConnection: keep-alive\r\n\r\nretry: 500\ndata: {seq}\n\n"
        );
        // under the clients' lock, so no event broadcast between the head and the joining
        // is missed: a client that has the head hears every event after it
        let mut clients = shared.clients.lock().unwrap();
        if w.write_all(head.as_bytes()).and_then(|_| w.flush()).is_ok() {
            clients.push(w);
        }
        return;
    }
    // the page's own file names only: exact matches, nothing else exists
    let name = match path.as_str() {
        "/" => INDEX,
        p => p.strip_prefix('/').unwrap_or(p),
    };
    let file = shared.page.read().unwrap().1.files.get(name).cloned();
    let response = match file {
        Some(bytes) => Response::from_data(bytes.as_slice().to_vec())
            .with_header(header("Content-Type", content_type(name)))
            .with_header(header("Cache-Control", "no-cache")),
        None => Response::from_string("not found\n")
            .with_status_code(404)
            .with_header(header("Content-Type", "text/plain; charset=utf-8")),
    };
    let _ = request.respond(response);
}

fn header_value(request: &tiny_http::Request, name: &'static str) -> Option<String> {
    request
        .headers()
        .iter()
        .find(|h| h.field.equiv(name))
        .map(|h| h.value.as_str().to_string())
}

/// The value of `key` in a URL's query (no escapes: the values asked for need none).
fn query<'u>(url: &'u str, key: &str) -> Option<&'u str> {
    let q = url.split_once('?')?.1;
    q.split('&')
        .find_map(|kv| kv.strip_prefix(key)?.strip_prefix('='))
}

fn json_response(status: u16, body: &serde_json::Value) -> tiny_http::Response<std::io::Cursor<Vec<u8>>> {
    tiny_http::Response::from_data(body.to_string().into_bytes())
        .with_status_code(status)
        .with_header(header("Content-Type", "application/json"))
        .with_header(header("Cache-Control", "no-store"))
}

/// The body of a request, refused when longer than `limit` bytes.
fn read_body(request: &mut tiny_http::Request, limit: usize) -> Result<Vec<u8>, EditError> {
    use std::io::Read;
    let too_large = || EditError::TooLarge(format!("the request is larger than {limit} bytes"));
    if request.body_length().is_some_and(|n| n > limit) {
        return Err(too_large());
    }
    let mut body = Vec::new();
    request
        .as_reader()
        .take(limit as u64 + 1)
        .read_to_end(&mut body)
        .map_err(|e| EditError::Invalid(format!("cannot read the request: {e}")))?;
    if body.len() > limit {
        return Err(too_large());
    }
    Ok(body)
}

/// What an edit request is answered with.
enum Answer {
    Json(serde_json::Value),
    Png(Vec<u8>),
}

/// Answers a request under `/edit/`.
fn edit(shared: &Shared, mut request: tiny_http::Request, loopback: bool) {
    let result = edit_answer(shared, &mut request, loopback);
    let _ = match result {
        Ok(Answer::Json(body)) => request.respond(json_response(200, &body)),
        Ok(Answer::Png(bytes)) => request.respond(
            tiny_http::Response::from_data(bytes)
                .with_header(header("Content-Type", "image/png"))
                .with_header(header("Cache-Control", "no-store")),
        ),
        Err(e) => {
            let body = serde_json::json!({"ok": false, "error": e.to_string()});
            request.respond(json_response(e.status(), &body))
        }
    };
}

fn edit_answer(
    shared: &Shared,
    request: &mut tiny_http::Request,
    loopback: bool,
) -> Result<Answer, EditError> {
    use tiny_http::Method;
    let url = request.url().to_string();
    let path = url.split(['?', '#']).next().unwrap_or("").to_string();
    let post = *request.method() == Method::Post;
    {
        if !loopback {
            return Err(EditError::Forbidden(
                "editing is served on loopback only (serve on 127.0.0.1)".into(),
            ));
        }
        let editor = shared
            .editor
            .as_ref()
            .ok_or_else(|| EditError::NotFound("this page is not editable".into()))?;
        if let Some(origin) = header_value(request, "Origin") {
            let host = origin.strip_prefix("http://").unwrap_or("");
            if !loopback_host(host) {
                return Err(EditError::Forbidden(format!("edits from {origin} are refused")));
            }
        }
        editor.check_token(header_value(request, "X-Stylfab-Token").as_deref())?;
        let target = || {
            query(&url, "target")
                .map(str::to_string)
                .ok_or_else(|| EditError::Invalid("no ?target=NODE.PARAM".into()))
        };
        let reply = match (path.as_str(), post) {
            ("/edit/file", false) => return Ok(Answer::Png(editor.read_painting(&target()?)?)),
            ("/edit/paint", true) => {
                let body = read_body(request, crate::edit::MAX_PNG_BYTES)?;
                let raw = header_value(request, "Content-Type")
                    .is_some_and(|t| t.starts_with("application/octet-stream"));
                editor.paint(&target()?, &body, raw)?
            }
            ("/edit/param", true) => editor.param(&read_body(request, crate::edit::MAX_JSON_BYTES)?)?,
            ("/edit/parts", true) => editor.parts(&read_body(request, crate::edit::MAX_JSON_BYTES)?)?,
            ("/edit/region", true) => editor.region(&read_body(request, crate::edit::MAX_JSON_BYTES)?)?,
            _ => return Err(EditError::NotFound(format!("no edit {path}"))),
        };
        let tab: String = header_value(request, "X-Stylfab-Tab")
            .unwrap_or_default()
            .chars()
            .filter(char::is_ascii_alphanumeric)
            .take(32)
            .collect();
        let mut event = reply.event;
        event["tab"] = serde_json::json!(tab);
        broadcast(shared, &format!("event: edited\ndata: {event}\n\n"));
        Ok(Answer::Json(reply.body))
    }
}

#[cfg(test)]
mod tests {
    use super::loopback_host;

    #[test]
    fn only_loopback_host_names_pass() {
        for ok in [
            "127.0.0.1:8080",
            "localhost",
            "LOCALHOST:1",
            "[::1]:99",
            "127.0.0.1",
            "[::1]",
        ] {
            assert!(loopback_host(ok), "{ok}");
        }
        for bad in [
            "evil.example",
            "evil.example:8080",
            "10.0.0.1:80",
            "localhost.evil.example",
            "[::2]:1",
            "",
        ] {
            assert!(!loopback_host(bad), "{bad}");
        }
    }
}

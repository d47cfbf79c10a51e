//! Helpers shared by the integration tests and the benches (`mod common;`, or from a bench
//! `#[path = "../tests/common/mod.rs"] mod common;`): the `stylfab` binary run as a process,
//! its reports read, copies of the demo recipe saved the way editors do, a running
//! `stylfab watch [--serve]`, raw HTTP requests to the page it serves, headless Chromium,
//! and node kinds run in process. Each file uses only some of them.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc::{self, Receiver};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::Value;
use stylfab_nodes::api::{Context, FileInput, Inputs, ParamValue, Params, PrintSize};

// ---------------------------------------------------------------------------------------
// the repository and its files

/// The repository's root folder.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `recipes/demo.toml`.
pub fn demo() -> PathBuf {
    repo().join("recipes/demo.toml")
}

/// The files directly in `dir` whose extension is `ext`, sorted.
pub fn files_with_extension(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    out.sort();
    out
}

/// The demo recipe and its photo in a fresh directory, to be edited.
pub fn demo_copy(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir.join("assets")).unwrap();
    std::fs::copy(
        repo().join("recipes/assets/skimage_chelsea_cat.png"),
        dir.join("assets/skimage_chelsea_cat.png"),
    )
    .unwrap();
    let recipe = dir.join("demo.toml");
    std::fs::copy(demo(), &recipe).unwrap();
    recipe
}

/// Saves like an editor: a temp file beside, then a rename over the original.
pub fn save(path: &Path, text: &str) {
    let tmp = path.with_file_name(format!(".{}.swp", path.file_name().unwrap().to_string_lossy()));
    std::fs::write(&tmp, text).unwrap();
    std::fs::rename(&tmp, path).unwrap();
}

/// Replaces the first `from` in the file with `to` (which must be there), saved like an editor.
pub fn edit(path: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{from:?} is not in {}", path.display());
    save(path, &text.replacen(from, to, 1));
}

// ---------------------------------------------------------------------------------------
// the binary as a process

/// The `stylfab` binary cargo built for this test or bench.
pub fn bin() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_stylfab"))
}

/// A private copy of the binary: the shared target folder may be rebuilt under a long test.
/// Its folder is `private_bin().parent()`, for the test to remove at its end.
pub fn private_bin() -> PathBuf {
    static BIN: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BIN.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("stylfab-bin-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let copy = dir.join("stylfab");
        std::fs::copy(bin(), &copy).unwrap();
        copy
    })
    .clone()
}

/// `<bin> --cache <cache>`, for the caller to add arguments to.
pub fn command(bin: &Path, cache: &Path) -> Command {
    let mut c = Command::new(bin);
    c.arg("--cache").arg(cache);
    c
}

/// Runs `stylfab --cache <cache> <args>` to its end.
pub fn stylfab(cache: &Path, args: &[&str]) -> Output {
    command(bin(), cache).args(args).output().expect("stylfab runs")
}

/// [`stylfab`] with the [`private_bin`] copy.
pub fn stylfab_private(cache: &Path, args: &[&str]) -> Output {
    command(&private_bin(), cache)
        .args(args)
        .output()
        .expect("stylfab runs")
}

/// What a process printed, stdout then stderr.
pub fn output_text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Runs `<bin> --cache <cache> run <recipe> --report <report> <extra>`, which must succeed,
/// and returns the report.
pub fn run_recipe(bin: &Path, cache: &Path, recipe: &Path, report: &Path, extra: &[&str]) -> Value {
    let out = command(bin, cache)
        .args([
            "run",
            recipe.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ])
        .args(extra)
        .output()
        .expect("stylfab runs");
    assert!(
        out.status.success(),
        "{}: {}",
        recipe.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    read_json(report)
}

// ---------------------------------------------------------------------------------------
// reports

/// A JSON file (a report, a manifest) read and parsed.
pub fn read_json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// Node name -> output hashes of a report, `None` when it has no list of nodes.
pub fn try_node_outputs(report: &Value) -> Option<BTreeMap<String, Value>> {
    let nodes = report["nodes"].as_array()?;
    Some(
        nodes
            .iter()
            .map(|n| {
                (
                    n["name"].as_str().expect("a node name").to_string(),
                    n["outputs"].clone(),
                )
            })
            .collect(),
    )
}

/// Node name -> output hashes of a report.
pub fn node_outputs(report: &Value) -> BTreeMap<String, Value> {
    try_node_outputs(report).expect("a report with nodes")
}

/// The element of the JSON array `list` whose `field` is `value`.
pub fn find<'a>(list: &'a Value, field: &str, value: &str) -> &'a Value {
    list.as_array()
        .unwrap_or_else(|| panic!("not a list: {list}"))
        .iter()
        .find(|e| e[field] == value)
        .unwrap_or_else(|| panic!("no {field} = {value:?} in the list"))
}

/// The node named `name` in a report.
pub fn report_node<'a>(report: &'a Value, name: &str) -> &'a Value {
    find(&report["nodes"], "name", name)
}

// ---------------------------------------------------------------------------------------
// `stylfab watch`

/// A running `stylfab watch`, killed when dropped; what it prints on stderr is read line by
/// line (and kept in `log`).
pub struct Watch {
    child: Child,
    lines: Receiver<String>,
    pub log: Vec<String>,
}

impl Watch {
    pub fn start(cache: &Path, recipe: &Path, extra: &[&str]) -> Watch {
        let mut child = command(bin(), cache)
            .arg("watch")
            .arg(recipe)
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("stylfab starts");
        let stderr = child.stderr.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Watch {
            child,
            lines,
            log: Vec::new(),
        }
    }

    /// The next line that satisfies `want`, within a generous time.
    pub fn wait_for(&mut self, what: &str, want: impl Fn(&str) -> bool) -> String {
        let deadline = Instant::now() + Duration::from_secs(60);
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    self.log.push(line.clone());
                    if want(&line) {
                        return line;
                    }
                }
                Err(_) => break,
            }
        }
        panic!("no {what} from watch; it printed:\n{}", self.log.join("\n"));
    }

    /// The line of run `n`.
    pub fn run_line(&mut self, n: u32) -> String {
        let prefix = format!("[watch] run {n}:");
        self.wait_for(&prefix.clone(), move |l| l.starts_with(&prefix))
    }

    /// Every line printed during `d`.
    pub fn lines_during(&mut self, d: Duration) -> Vec<String> {
        let end = Instant::now() + d;
        let mut got = Vec::new();
        while let Some(left) = end.checked_duration_since(Instant::now()) {
            if let Ok(line) = self.lines.recv_timeout(left) {
                self.log.push(line.clone());
                got.push(line);
            }
        }
        got
    }

    pub fn assert_alive(&mut self) {
        assert!(
            self.child.try_wait().unwrap().is_none(),
            "watch exited; it printed:\n{}",
            self.log.join("\n")
        );
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A copy of the demo recipe watched and served by `stylfab watch --serve[=ADDR]`.
pub struct Served {
    pub watch: Watch,
    /// The page's `host:port`.
    pub addr: String,
    /// The watched copy of the demo, to edit.
    pub recipe: PathBuf,
    /// The session's editing token, when watch printed one (serving on loopback).
    pub token: Option<String>,
}

impl Served {
    /// Copies the demo into `dir` (its store in `dir/cache`) and watches it with `serve`
    /// (`--serve` or `--serve=ADDR`) and `extra`; returns once the first run is done.
    pub fn demo(dir: &Path, serve: &str, extra: &[&str]) -> Served {
        let recipe = demo_copy(dir);
        Served::start(dir, &recipe, serve, extra)
    }

    /// Watches `recipe` (its store in `dir/cache`) with `serve` and `extra`; returns once the
    /// first run is done.
    pub fn start(dir: &Path, recipe: &Path, serve: &str, extra: &[&str]) -> Served {
        let mut args = vec![serve];
        args.extend_from_slice(extra);
        let mut watch = Watch::start(&dir.join("cache"), recipe, &args);
        let line = watch.wait_for("the page's address", |l| l.contains("http://"));
        let addr = line[line.find("http://").unwrap() + 7..]
            .trim_end_matches('/')
            .to_string();
        let line = watch.wait_for("the editing line", |l| l.starts_with("[serve]"));
        let token = line.split("#token=").nth(1).map(|t| {
            t.chars()
                .take_while(|c| c.is_ascii_hexdigit())
                .collect::<String>()
        });
        watch.run_line(1);
        Served {
            watch,
            addr,
            recipe: recipe.to_path_buf(),
            token,
        }
    }
}

/// The recipe the editor tests watch: the cat, its scribbles, the semantic map and the
/// water map (a part of `recipes/watercolor-cat.toml`), with comments to keep.
pub const EDIT_RECIPE: &str = "# editing test: the cat, its scribbles, the semantic and water maps
[print]
width_mm = 200.0

[nodes.photo]
kind = \"load-image\"
path = \"assets/skimage_chelsea_cat.png\"

[nodes.scribbles]
kind = \"scribbles\"
image = \"photo\"
path = \"assets/cat-scribbles.png\"

# the colours of the scribbles
[nodes.scribbles.regions]
fur = \"#c8965a\"
eyes = \"#a0c828\"
nose = \"#e65a50\"
background = \"#ebe1d7\"

[nodes.semantic]
kind = \"crf\"
image = \"photo\"
scribbles = \"scribbles\"

[nodes.smoothness]
kind = \"smoothness\"
image = \"photo\"

# the water map: eyes and nose stay dry
[nodes.water]
kind = \"water-map\"
smoothness = \"smoothness\"
regions = \"semantic\"
dry = [\"eyes\", \"nose\"] # small and dark
";

/// [`EDIT_RECIPE`] with the cat and its scribbles in `dir` (as `dir/edit.toml`).
pub fn edit_copy(dir: &Path) -> PathBuf {
    std::fs::create_dir_all(dir.join("assets")).unwrap();
    for f in ["skimage_chelsea_cat.png", "cat-scribbles.png"] {
        std::fs::copy(repo().join("recipes/assets").join(f), dir.join("assets").join(f)).unwrap();
    }
    let recipe = dir.join("edit.toml");
    std::fs::write(&recipe, EDIT_RECIPE).unwrap();
    recipe
}

/// A small tactile recipe: the demo chair, its master camera, layout and sheet, with
/// comments to keep.
pub const TACTILE_RECIPE: &str = "# editing test: the chair's master camera, layout and sheet
[print]
width_mm = 279.4
height_mm = 292.1

[nodes.mesh]
kind = \"load-mesh\"
path = \"chair.obj\"

[nodes.graph]
kind = \"parts\"
mesh = \"mesh\"

[nodes.skeleton]
kind = \"skeleton\"
mesh = \"mesh\"

# few candidates, small rasters: quick
[nodes.cameras]
kind = \"cameras\"
mesh = \"mesh\"
graph = \"graph\"
skeleton = \"skeleton\"
candidates = 8 # every 45 degrees
resolution = 64

[nodes.layout]
kind = \"layout\"
mesh = \"mesh\"
graph = \"graph\"
cameras = \"cameras\"
paper = \"braille\"

[nodes.sheet]
kind = \"composite\"
mesh = \"mesh\"
cameras = \"cameras\"
layout = \"layout\"
resolution = 2.0 # px/mm
";

/// [`TACTILE_RECIPE`] with the demo chair in `dir` (as `dir/tactile.toml`).
pub fn tactile_copy(dir: &Path) -> PathBuf {
    std::fs::copy(repo().join("recipes/objects/chair.obj"), dir.join("chair.obj")).unwrap();
    let recipe = dir.join("tactile.toml");
    std::fs::write(&recipe, TACTILE_RECIPE).unwrap();
    recipe
}

// ---------------------------------------------------------------------------------------
// HTTP

/// A raw HTTP/1.1 request with the given request target and `Host`, on a connection the
/// server closes: status, headers and body (none for HEAD; by Content-Length when given, as
/// Chromium's DevTools endpoint keeps the connection open; else up to the end).
pub fn request_with_host(addr: &str, method: &str, target: &str, host: &str) -> (u16, String, Vec<u8>) {
    let s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    (&s).write_all(
        format!("{method} {target} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n").as_bytes(),
    )
    .unwrap();
    let mut r = BufReader::new(s);
    let mut head = String::new();
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).unwrap() == 0 || line == "\r\n" {
            break;
        }
        head.push_str(&line);
    }
    let status = head.split(' ').nth(1).expect("a status line").parse().unwrap();
    let length = head.lines().find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.eq_ignore_ascii_case("content-length")
            .then(|| v.trim().parse::<usize>().ok())?
    });
    let mut body = Vec::new();
    match length {
        _ if method == "HEAD" => {}
        Some(n) => {
            body.resize(n, 0);
            r.read_exact(&mut body).unwrap();
        }
        None => {
            r.read_to_end(&mut body).unwrap();
            let chunked = head.lines().any(|l| {
                l.split_once(':').is_some_and(|(k, v)| {
                    k.eq_ignore_ascii_case("transfer-encoding") && v.trim().eq_ignore_ascii_case("chunked")
                })
            });
            if chunked {
                body = dechunk(&body);
            }
        }
    }
    (status, head, body)
}

/// The payload of a `Transfer-Encoding: chunked` body (hex size line, data, CRLF, ..., 0).
fn dechunk(raw: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(end) = raw[at..].windows(2).position(|w| w == b"\r\n") {
        let line = std::str::from_utf8(&raw[at..at + end]).expect("a chunk size line");
        let size =
            usize::from_str_radix(line.split(';').next().unwrap().trim(), 16).expect("a hex chunk size");
        at += end + 2;
        if size == 0 {
            break;
        }
        out.extend_from_slice(&raw[at..at + size]);
        at += size + 2;
    }
    out
}

/// A raw HTTP/1.1 request with the given headers (`Host` first) and body: status, headers,
/// body.
pub fn send(
    addr: &str,
    method: &str,
    target: &str,
    headers: &[(&str, &str)],
    body: &[u8],
) -> (u16, String, Vec<u8>) {
    let s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    let mut head = format!(
        "{method} {target} HTTP/1.1\r\nConnection: close\r\nContent-Length: {}\r\n",
        body.len()
    );
    if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
        head += &format!("Host: {addr}\r\n");
    }
    for (k, v) in headers {
        head += &format!("{k}: {v}\r\n");
    }
    head += "\r\n";
    (&s).write_all(head.as_bytes()).unwrap();
    // a server may answer (413) before reading a large body and close
    let _ = (&s).write_all(body);
    let mut r = BufReader::new(s);
    let mut head = String::new();
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).unwrap() == 0 || line == "\r\n" {
            break;
        }
        head.push_str(&line);
    }
    let status = head.split(' ').nth(1).expect("a status line").parse().unwrap();
    let mut body = Vec::new();
    let _ = r.read_to_end(&mut body);
    (status, head, body)
}

/// [`request_with_host`] with the address as the `Host`.
pub fn request(addr: &str, method: &str, target: &str) -> (u16, String, Vec<u8>) {
    request_with_host(addr, method, target, addr)
}

/// The body of a GET that must answer 200, as text.
pub fn get_text(addr: &str, path: &str) -> String {
    let (status, _, body) = request(addr, "GET", path);
    assert_eq!(status, 200, "{path}");
    String::from_utf8(body).unwrap()
}

/// An open `/events` stream of the served page.
pub struct Events(BufReader<TcpStream>);

impl Events {
    pub fn open(addr: &str) -> Events {
        let mut s = TcpStream::connect(addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        write!(s, "GET /events HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
        // the response's head: the server has joined this stream to its clients by then, so
        // no event sent after this returns is missed
        let mut r = BufReader::new(s);
        loop {
            let mut line = String::new();
            assert!(r.read_line(&mut line).unwrap() > 0, "the event stream closed");
            if line.trim().is_empty() {
                break;
            }
        }
        Events(r)
    }

    /// The next event: its name (`message` when unnamed) and data.
    pub fn next_event(&mut self) -> (String, String) {
        let mut name = "message".to_string();
        loop {
            let mut line = String::new();
            assert!(
                self.0.read_line(&mut line).unwrap() > 0,
                "the event stream closed"
            );
            if let Some(n) = line.strip_prefix("event: ") {
                name = n.trim().to_string();
            } else if let Some(d) = line.strip_prefix("data: ") {
                return (name, d.trim().to_string());
            }
        }
    }

    /// The next page number (`edited` events are passed over).
    pub fn next(&mut self) -> u64 {
        loop {
            let (name, data) = self.next_event();
            if name == "message" {
                return data.parse().unwrap();
            }
        }
    }

    /// The next `edited` event's data (page numbers are passed over).
    pub fn next_edit(&mut self) -> Value {
        loop {
            let (name, data) = self.next_event();
            if name == "edited" {
                return serde_json::from_str(&data).unwrap();
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// headless Chromium

/// Chromium from Debian's package (or `STYLFAB_CHROMIUM`), if installed.
pub fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("STYLFAB_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser"] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Headless Chromium with a profile of its own in `profile`, for the caller to add to.
pub fn chromium_command(bin: &Path, profile: &Path) -> Command {
    let mut c = Command::new(bin);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1280,12000",
    ])
    .arg(format!("--user-data-dir={}", profile.display()))
    .stdin(Stdio::null());
    c
}

/// A headless Chromium with the DevTools HTTP endpoint, killed when dropped.
pub struct Browser {
    child: Child,
    /// The DevTools endpoint's `host:port`.
    pub devtools: String,
}

impl Browser {
    pub fn open(bin: &Path, profile: &Path, url: &str) -> Browser {
        let mut child = chromium_command(bin, profile)
            .arg("--remote-debugging-port=0")
            .arg(url)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut stderr = BufReader::new(child.stderr.take().unwrap());
        let mut devtools = None;
        let mut seen = Vec::new();
        let mut line = String::new();
        while stderr.read_line(&mut line).unwrap_or(0) > 0 {
            if let Some(at) = line.find("ws://") {
                let rest = &line[at + 5..];
                devtools = Some(rest[..rest.find('/').unwrap()].to_string());
                break;
            }
            seen.push(std::mem::take(&mut line));
        }
        // keep draining its log so it never blocks on a full pipe
        std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
        let devtools =
            devtools.unwrap_or_else(|| panic!("no DevTools address from chromium:\n{}", seen.concat()));
        Browser { child, devtools }
    }

    /// The title of the open page, read from the DevTools target list.
    pub fn title(&self) -> Option<String> {
        let (status, _, body) = request(&self.devtools, "GET", "/json/list");
        if status != 200 {
            return None;
        }
        let targets: Value = serde_json::from_slice(&body).ok()?;
        targets
            .as_array()?
            .iter()
            .find(|t| t["type"] == "page")
            .and_then(|t| t["title"].as_str().map(str::to_string))
    }

    /// The first title that satisfies `want` (within 30 s) and when it was seen.
    pub fn wait_title(&self, want: impl Fn(&str) -> bool) -> (String, Instant) {
        let deadline = Instant::now() + Duration::from_secs(30);
        let mut last = None;
        while Instant::now() < deadline {
            if let Some(t) = self.title() {
                if want(&t) {
                    return (t, Instant::now());
                }
                last = Some(t);
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!("the page title never changed as awaited; it is {last:?}");
    }
}

/// A DevTools protocol session with the first page of a [`Browser`], over its WebSocket.
pub struct Devtools {
    ws: tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>,
    id: u64,
}

impl Devtools {
    pub fn connect(browser: &Browser) -> Devtools {
        let deadline = Instant::now() + Duration::from_secs(30);
        let url = loop {
            let (_, _, body) = request(&browser.devtools, "GET", "/json/list");
            let targets: Value = serde_json::from_slice(&body).unwrap_or(Value::Null);
            let page = targets.as_array().and_then(|t| {
                t.iter()
                    .find(|t| t["type"] == "page")
                    .and_then(|t| t["webSocketDebuggerUrl"].as_str().map(str::to_string))
            });
            if let Some(url) = page {
                break url;
            }
            assert!(Instant::now() < deadline, "no page target in {targets}");
            std::thread::sleep(Duration::from_millis(20));
        };
        let (ws, _) = tungstenite::connect(url.as_str()).expect("the DevTools WebSocket opens");
        Devtools { ws, id: 0 }
    }

    /// Calls a protocol method and returns its result (events in between are dropped).
    pub fn call(&mut self, method: &str, params: Value) -> Value {
        self.id += 1;
        let msg = serde_json::json!({"id": self.id, "method": method, "params": params});
        self.ws.send(tungstenite::Message::text(msg.to_string())).unwrap();
        loop {
            let m = self.ws.read().expect("a DevTools message");
            let Ok(text) = m.to_text() else { continue };
            let v: Value = serde_json::from_str(text).unwrap_or(Value::Null);
            if v["id"] == self.id {
                assert!(v["error"].is_null(), "{method}: {}", v["error"]);
                return v["result"].clone();
            }
        }
    }

    /// Evaluates JavaScript in the page (promises awaited) and returns its value.
    pub fn eval(&mut self, expression: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            serde_json::json!({"expression": expression, "returnByValue": true, "awaitPromise": true}),
        );
        assert!(
            r["exceptionDetails"].is_null(),
            "{expression}: {}",
            r["exceptionDetails"]
        );
        r["result"]["value"].clone()
    }

    /// Waits (up to 30 s) until `expression` is true in the page; when it became so.
    pub fn wait(&mut self, what: &str, expression: &str) -> Instant {
        let deadline = Instant::now() + Duration::from_secs(30);
        while Instant::now() < deadline {
            // an exception (the page not there yet) is a no
            let r = self.call(
                "Runtime.evaluate",
                serde_json::json!({"expression": expression, "returnByValue": true}),
            );
            if r["result"]["value"] == Value::Bool(true) {
                return Instant::now();
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!("the page never showed {what} ({expression})");
    }

    /// A mouse event at page coordinates (`mousePressed`, `mouseMoved`, `mouseReleased`).
    pub fn mouse(&mut self, kind: &str, x: f64, y: f64) {
        let buttons = if kind == "mouseReleased" { 0 } else { 1 };
        self.call(
            "Input.dispatchMouseEvent",
            serde_json::json!({"type": kind, "x": x, "y": y, "button": "left", "buttons": buttons, "clickCount": 1}),
        );
    }

    /// A PNG screenshot of the viewport.
    pub fn screenshot(&mut self, clip: Option<Value>) -> Vec<u8> {
        let mut params = serde_json::json!({"format": "png"});
        if let Some(c) = clip {
            params["clip"] = c;
        }
        let r = self.call("Page.captureScreenshot", params);
        let data = r["data"].as_str().expect("screenshot data");
        use base64::Engine as _;
        base64::engine::general_purpose::STANDARD
            .decode(data)
            .expect("base64 screenshot")
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

// ---------------------------------------------------------------------------------------
// node kinds in process

/// A node kind's default parameters with `set` over them.
pub fn params_with(kind: &str, set: &[(&str, ParamValue)]) -> Params {
    let k = stylfab_nodes::find(kind).unwrap_or_else(|| panic!("no node kind {kind}"));
    let mut values = k.default_params();
    for (name, v) in set {
        values.insert(name.to_string(), v.clone());
    }
    Params::new(values)
}

/// A file parameter holding `bytes` as if read from `name`.
pub fn file_param(bytes: &[u8], name: &str) -> ParamValue {
    ParamValue::File(FileInput {
        path: name.into(),
        bytes: Arc::new(bytes.to_vec()),
        hash: blake3::hash(bytes).to_hex().to_string(),
    })
}

/// A node's context for a print `width_mm` wide (its height from the image's aspect).
pub fn print_width(width_mm: f64, seed: u64) -> Context<'static> {
    Context {
        print: Some(PrintSize {
            width_mm: Some(width_mm),
            height_mm: None,
        }),
        seed,
        ..Context::default()
    }
}

/// Runs a node kind on `inputs` with its default parameters and `set` over them, in `ctx`,
/// panicking with its error; its outputs.
pub fn run_kind(
    kind: &str,
    inputs: &[(&'static str, &Arc<stylfab_nodes::api::Value>)],
    set: &[(&str, ParamValue)],
    ctx: &Context,
) -> BTreeMap<&'static str, Arc<stylfab_nodes::api::Value>> {
    let k = stylfab_nodes::find(kind).unwrap_or_else(|| panic!("no node kind {kind}"));
    let ins = Inputs::new(inputs.iter().map(|(n, v)| (*n, (*v).clone())).collect());
    let out = (k.run)(&ins, &params_with(kind, set), ctx).unwrap_or_else(|e| panic!("{kind}: {e}"));
    out.into_iter().map(|(n, v)| (n, Arc::new(v))).collect()
}

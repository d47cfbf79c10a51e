//! `stylfab watch`: run a recipe, then run it again whenever the recipe, a recipe it
//! extends, a file it reads or a file that one names (a `.gltf`'s buffers) really changes,
//! re-running only the nodes whose keys changed.
//!
//! The parent directories of the watched files are watched (so editors' rename-saves are
//! seen) and events are filtered by path; a burst of events waits for a quiet period, then
//! the files are hashed and nothing happens unless a content hash moved. A change during a
//! run cancels it (nodes already computing finish and are stored under the keys they were
//! computed for; exec fails a node whose file changed since planning), then the new state
//! runs. An invalid edit prints the diagnostics `check` gives and keeps watching, leaving
//! the last good outputs in place.

use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context as _, Result};
use notify::event::{AccessKind, AccessMode, EventKind};
use notify::Watcher as _;
use stylfab_nodes::api::ParamType;

use crate::diag::Diagnostics;
use crate::edit::{Editor, Targets};
use crate::exec::{self, Event, RunResult, Status};
use crate::filehash::{hash_file, FileHasher};
use crate::graph::{self, Graph};
use crate::page::{self, Encoder, PageInput};
use crate::recipe::{self, Override, Raw};
use crate::serve::Server;
use crate::store::Store;

/// How long the files must stay quiet after an event before they are read.
pub const QUIET: Duration = Duration::from_millis(60);
/// A steady stream of events is read after this long anyway.
pub const MAX_DELAY: Duration = Duration::from_millis(1000);

/// What `stylfab watch` was asked to do.
#[derive(Clone, Debug)]
pub struct WatchArgs {
    pub recipe: PathBuf,
    pub set: Vec<Override>,
    pub cache: PathBuf,
    pub out: Option<PathBuf>,
    pub report: Option<PathBuf>,
    pub jobs: Option<usize>,
    /// Serve the live report page on this address.
    pub serve: Option<String>,
}

/// The first event of a burst.
#[derive(Clone, Copy, Debug)]
struct Change {
    at: Instant,
    wall: SystemTime,
}

/// Every file a recipe depends on as far as its text tells, valid or not: the recipe, the
/// recipes it extends and the files its nodes' file parameters name.
pub fn watch_list(path: &Path, overrides: &[Override]) -> Vec<PathBuf> {
    let mut diags = Vec::new();
    let recipe = recipe::load(path, overrides, &mut diags);
    let mut files = recipe.files.clone();
    if files.is_empty() {
        files.push(path.to_path_buf());
    }
    for node in recipe.nodes.values() {
        let Some(kind) = node.kind.as_ref().and_then(|(k, _)| stylfab_nodes::find(k)) else {
            continue;
        };
        for (key, (_, item)) in &node.entries {
            let (Some(spec), Raw::Str(s)) = (kind.param(key), &item.value) else {
                continue;
            };
            if !matches!(
                spec.ty,
                ParamType::File | ParamType::Files { .. } | ParamType::Painting { .. }
            ) || s.is_empty()
            {
                continue;
            }
            // as graph::load resolves them: relative to the file that says it
            let file = item.loc.file.as_path();
            let dir = if recipe.files.iter().any(|f| f == file) {
                file.parent()
            } else {
                recipe.path.parent()
            };
            let path = dir.unwrap_or(Path::new("")).join(s);
            let ParamType::Files {
                in_folder,
                companions,
            } = spec.ty
            else {
                files.push(path);
                continue;
            };
            // and the files it names, as far as it can be read now
            let path = graph::file_in(&path, in_folder);
            if let Ok(bytes) = std::fs::read(&path) {
                if let Ok(named) = graph::companions_of(&path, &bytes, companions) {
                    files.extend(named.into_iter().map(|(_, p)| p));
                }
            }
            files.push(path);
        }
    }
    files.sort();
    files.dedup();
    files
}

/// A watched file as notify reports it: its canonical directory joined with its name.
fn resolve(path: &Path) -> Option<(PathBuf, PathBuf)> {
    let abs = std::path::absolute(path).ok()?;
    let dir = abs.parent()?.canonicalize().ok()?;
    let name = abs.file_name()?;
    Some((dir.clone(), dir.join(name)))
}

/// Whether an event may be a change of content (reads and opens are not).
fn may_change(kind: &EventKind) -> bool {
    match kind {
        EventKind::Access(AccessKind::Close(AccessMode::Write)) => true,
        EventKind::Access(_) => false,
        _ => true,
    }
}

/// The directories watched and the files whose events count.
struct Watching {
    watcher: notify::RecommendedWatcher,
    dirs: BTreeSet<PathBuf>,
    targets: Arc<RwLock<HashSet<PathBuf>>>,
}

impl Watching {
    fn set(&mut self, files: &[PathBuf]) {
        let mut dirs = BTreeSet::new();
        let mut targets = HashSet::new();
        for f in files {
            match resolve(f) {
                Some((dir, target)) => {
                    dirs.insert(dir);
                    targets.insert(target);
                }
                None => eprintln!(
                    "warning: cannot watch {}: its directory does not exist",
                    f.display()
                ),
            }
        }
        *self.targets.write().unwrap() = targets;
        for gone in self.dirs.difference(&dirs) {
            let _ = self.watcher.unwatch(gone);
        }
        for new in dirs.difference(&self.dirs) {
            if let Err(e) = self.watcher.watch(new, notify::RecursiveMode::NonRecursive) {
                eprintln!("warning: cannot watch {}: {e}", new.display());
            }
        }
        self.dirs = dirs;
    }
}

/// Content hashes of the watched files (`None`: missing or unreadable).
fn snapshot(files: &[PathBuf]) -> BTreeMap<PathBuf, Option<String>> {
    files.iter().map(|f| (f.clone(), hash_file(f).ok())).collect()
}

fn unix_ms(t: SystemTime) -> f64 {
    t.duration_since(UNIX_EPOCH).unwrap_or_default().as_secs_f64() * 1000.0
}

struct Session {
    args: WatchArgs,
    store: Store,
    hasher: FileHasher,
    cancel: Arc<AtomicBool>,
    watching: Watching,
    snapshot: BTreeMap<PathBuf, Option<String>>,
    /// The last run was cancelled: run again even if the files are as they were.
    incomplete: bool,
    runs: u64,
    last: Option<(Graph, RunResult)>,
    problems: Option<Diagnostics>,
    error: Option<String>,
    server: Option<Server>,
    /// What the served page may edit, with the session's token.
    editor: Option<Arc<Editor>>,
    targets: Option<Targets>,
    encoder: Encoder,
    pages: u64,
}

impl Session {
    /// Reacts to a change (or starts): re-reads the files, validates and runs.
    fn cycle(&mut self, change: Option<Change>) {
        let files = watch_list(&self.args.recipe, &self.args.set);
        let snapshot = snapshot(&files);
        if change.is_some() && snapshot == self.snapshot && !self.incomplete {
            return;
        }
        self.snapshot = snapshot;
        self.watching.set(&files);
        let graph = match graph::load(&self.args.recipe, &self.args.set, &self.hasher) {
            Ok(g) => g,
            Err(d) => {
                eprintln!("{d}");
                eprintln!(
                    "{} problem{} found; still watching (the last good outputs stay)",
                    d.0.len(),
                    if d.0.len() == 1 { "" } else { "s" }
                );
                self.problems = Some(d);
                self.publish();
                return;
            }
        };
        self.problems = None;
        self.cancel.store(false, Ordering::SeqCst);
        let first_start: Mutex<Option<(Instant, SystemTime)>> = Mutex::new(None);
        // the editor's overlays are shown as soon as they are computed, not at the run's end
        let live = self
            .targets
            .as_ref()
            .map(Targets::overlay_outputs)
            .unwrap_or_default();
        let server = self.server.clone();
        let observer = |e: Event<'_>| match e {
            Event::Started { .. } => {
                first_start
                    .lock()
                    .unwrap()
                    .get_or_insert_with(|| (Instant::now(), SystemTime::now()));
            }
            Event::Finished {
                node,
                values: Some(values),
                ..
            } if node.status == Status::Ran => {
                let Some(server) = &server else { return };
                for (port, value) in values.iter() {
                    let hash = node.outputs.get(*port);
                    if let (true, Some(hash)) = (live.contains(&(node.name.clone(), port.to_string())), hash)
                    {
                        server.push_output(&node.name, port, hash, value);
                    }
                }
            }
            _ => {}
        };
        let opts = exec::Options {
            jobs: self.args.jobs,
            force: exec::Force::Nothing,
            keep_values: self.args.out.is_some() || self.server.is_some(),
            cancel: Some(self.cancel.clone()),
            ..Default::default()
        };
        let result = match exec::run(&graph, &self.store, &opts, Some(&observer)) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("error: {e}");
                self.error = Some(e.to_string());
                self.publish();
                return;
            }
        };
        if result.cancelled {
            eprintln!("[watch] run cancelled: a watched file changed; running the new state");
            self.incomplete = true;
            return;
        }
        self.incomplete = false;
        self.runs += 1;
        for line in result.problems() {
            eprintln!("{line}");
        }
        self.error = None;
        if let Some(dir) = &self.args.out {
            if let Err(e) = crate::export::write_all(dir, &graph, &result, Some(&self.store)) {
                eprintln!("error: {e}");
                self.error = Some(e.to_string());
            }
        }
        let first_start = first_start.into_inner().unwrap();
        let latency = match (change, first_start) {
            (Some(c), Some((at, _))) => Some(at.duration_since(c.at).as_secs_f64() * 1000.0),
            _ => None,
        };
        if let Some(path) = &self.args.report {
            let mut json = serde_json::to_value(crate::report::Report::new(&self.args.recipe, &result))
                .expect("reports serialize");
            json["watch"] = serde_json::json!({
                "run": self.runs,
                "change_unix_ms": change.map(|c| unix_ms(c.wall)),
                "first_start_unix_ms": first_start.map(|(_, w)| unix_ms(w)),
                "latency_ms": latency,
            });
            let text = serde_json::to_string_pretty(&json).expect("json serializes") + "\n";
            if let Err(e) = crate::store::write_atomic(path, text.as_bytes()) {
                eprintln!("error: cannot write the report {}: {e}", path.display());
            }
        }
        let line = run_line(self.runs, &result, latency);
        if let Some(editor) = &self.editor {
            let targets = Targets::of(&graph, Some(&result));
            editor.set_targets(targets.clone());
            self.targets = Some(targets);
        }
        self.last = Some((graph, result));
        self.publish();
        eprintln!("{line}");
    }

    /// Renders and serves the page, when serving.
    fn publish(&mut self) {
        let Some(server) = &self.server else { return };
        self.pages += 1;
        let input = PageInput {
            recipe: &self.args.recipe,
            run: self.last.as_ref().map(|(g, r)| (g, r)),
            problems: self.problems.as_ref(),
            error: self.error.clone(),
            seq: self.pages,
            run_number: self.runs,
            live: true,
            edit: self.targets.as_ref(),
        };
        let page = page::render(&input, &mut self.encoder);
        server.publish(self.pages, page);
    }
}

/// The one line a run prints: `[watch] run 2: 2 ran [closed, carve], 4 cached, 0 failed,
/// 0 skipped in 38 ms; first node started 71 ms after the change`.
pub fn run_line(run: u64, result: &RunResult, latency_ms: Option<f64>) -> String {
    let ran: Vec<&str> = result
        .nodes
        .iter()
        .filter(|n| n.status == Status::Ran)
        .map(|n| n.name.as_str())
        .collect();
    let mut line = format!(
        "[watch] run {run}: {} ran [{}], {} cached, {} failed, {} skipped in {:.0} ms",
        ran.len(),
        ran.join(", "),
        result.count(Status::Cached),
        result.count(Status::Failed),
        result.count(Status::Skipped),
        result.total_ms
    );
    if let Some(l) = latency_ms {
        line += &format!("; first node started {l:.0} ms after the change");
    }
    line
}

/// Whether `host:port` names loopback (editing is offered only there).
fn addr_is_loopback(addr: &str) -> bool {
    use std::net::ToSocketAddrs;
    addr.to_socket_addrs()
        .map(|mut a| a.all(|a| a.ip().is_loopback()))
        .unwrap_or(false)
}

/// Runs `stylfab watch` until the process is stopped.
pub fn watch(args: WatchArgs) -> Result<()> {
    let store = Store::open(&args.cache)
        .with_context(|| format!("cannot open the store at {}", args.cache.display()))?;
    let hasher = FileHasher::new(Some(store.memo_dir()));
    let (tx, rx) = mpsc::channel::<Change>();
    let targets: Arc<RwLock<HashSet<PathBuf>>> = Arc::default();
    let cancel = Arc::new(AtomicBool::new(false));
    let watcher = {
        let targets = targets.clone();
        let cancel = cancel.clone();
        notify::recommended_watcher(move |res: notify::Result<notify::Event>| {
            let Ok(event) = res else { return };
            if !may_change(&event.kind) {
                return;
            }
            let hit = {
                let targets = targets.read().unwrap();
                event.paths.iter().any(|p| targets.contains(p))
            };
            if hit {
                cancel.store(true, Ordering::SeqCst);
                let _ = tx.send(Change {
                    at: Instant::now(),
                    wall: SystemTime::now(),
                });
            }
        })
        .context("cannot watch files")?
    };
    let (server, editor) = match &args.serve {
        Some(addr) => {
            let addr = if addr.contains(':') {
                addr.clone()
            } else {
                format!("127.0.0.1:{addr}")
            };
            let loopback = addr_is_loopback(&addr);
            let editor = loopback.then(|| Arc::new(Editor::new(crate::edit::new_token())));
            let server = Server::start(&addr, editor.clone()).map_err(anyhow::Error::msg)?;
            eprintln!("serving the report page at http://{}/", server.addr);
            match &editor {
                Some(e) => eprintln!(
                    "[serve] to edit scribbles and parameters, open http://{}/#token={} (the token is this session's; the page may write only the painted files and parameters of {})",
                    server.addr,
                    e.token,
                    args.recipe.display()
                ),
                None => eprintln!("[serve] not on loopback: the page is read only"),
            }
            (Some(server), editor)
        }
        None => (None, None),
    };
    let mut session = Session {
        args,
        store,
        hasher,
        cancel,
        watching: Watching {
            watcher,
            dirs: BTreeSet::new(),
            targets,
        },
        snapshot: BTreeMap::new(),
        incomplete: false,
        runs: 0,
        last: None,
        problems: None,
        error: None,
        server,
        // an editing page from the first, with nothing to edit until the first run
        targets: editor.as_ref().map(|_| Targets::default()),
        editor,
        encoder: Encoder::default(),
        pages: 0,
    };
    // a page from the start, until the first run is done
    session.publish();
    session.cycle(None);
    eprintln!(
        "[watch] watching {} file{}; Ctrl-C stops",
        session.snapshot.len(),
        if session.snapshot.len() == 1 { "" } else { "s" }
    );
    loop {
        let first = rx.recv().context("the file watcher stopped")?;
        let cap = first.at + MAX_DELAY;
        loop {
            let now = Instant::now();
            if now >= cap {
                break;
            }
            match rx.recv_timeout(QUIET.min(cap - now)) {
                Ok(_) => continue,
                Err(RecvTimeoutError::Timeout) => break,
                Err(RecvTimeoutError::Disconnected) => anyhow::bail!("the file watcher stopped"),
            }
        }
        session.cycle(Some(first));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_do_not_count_as_changes() {
        assert!(!may_change(&EventKind::Access(AccessKind::Open(
            notify::event::AccessMode::Read
        ))));
        assert!(!may_change(&EventKind::Access(AccessKind::Close(
            AccessMode::Read
        ))));
        assert!(may_change(&EventKind::Access(AccessKind::Close(
            AccessMode::Write
        ))));
        assert!(may_change(&EventKind::Create(notify::event::CreateKind::File)));
    }

    #[test]
    fn the_watch_list_follows_extends_and_file_parameters_even_when_invalid() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("base");
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(
            sub.join("base.toml"),
            "[nodes.photo]\nkind = \"load-image\"\npath = \"cat.png\"\n",
        )
        .unwrap();
        let top = dir.path().join("top.toml");
        // invalid: an unknown parameter; the files are still known
        std::fs::write(
            &top,
            "extends = \"base/base.toml\"\n[nodes.photo]\nbogus = 1\n[nodes.other]\nkind = \"load-image\"\npath = \"dog.png\"\n",
        )
        .unwrap();
        let files = watch_list(&top, &[]);
        let want: BTreeSet<PathBuf> = [
            top.clone(),
            dir.path().join("base/base.toml"),
            dir.path().join("base/cat.png"),
            dir.path().join("dog.png"),
        ]
        .into_iter()
        .collect();
        assert_eq!(files.into_iter().collect::<BTreeSet<_>>(), want);
    }
}

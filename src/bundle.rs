//! Result bundles: a folder holding a run's final outputs with everything needed to re-make
//! them (the recipe chain's text, the input files, every node's key, parameters and output
//! hashes) in `manifest.json`, and a page saying what each file is. `verify` re-runs a bundle
//! in a temporary folder and names every output whose hash differs. Both take each output's
//! files from the store's exports when it has them (a warm bundle encodes nothing), else
//! encode its stored value and keep the files there.
//!
//! Layout: `outputs/` (as `--out` writes them), `inputs/` (the recipe files and the files
//! they read, at their paths relative to the deepest folder holding all of them, so
//! `stylfab run DIR/inputs/<recipe>` works), `manifest.json`, `index.html`.
//! Invariant: `verify` writes only inside the temporary folder it creates, and refuses any
//! manifest path that is absolute or steps out (`..`).

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

use anyhow::{bail, Context as _, Result};
use serde::{Deserialize, Serialize};

use crate::exec::{self, RunResult, Status};
use crate::export;
use crate::filehash::FileHasher;
use crate::graph::{self, Graph};
use crate::recipe::Override;
use crate::store::{write_atomic, Export, Store};

pub const MANIFEST: &str = "manifest.json";
pub const INDEX: &str = "index.html";
pub const INPUTS: &str = "inputs";
pub const OUTPUTS: &str = "outputs";

/// A file of the bundle: its path (relative to `inputs/` or to the bundle) and blake3 hash.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileEntry {
    pub path: String,
    pub blake3: String,
}

/// A recipe file of the `extends` chain with its text.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RecipeFile {
    pub path: String,
    pub blake3: String,
    pub text: String,
}

/// One node of the run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct NodeEntry {
    pub name: String,
    pub kind: String,
    pub version: u32,
    pub key: String,
    /// Parameters after defaults, in the canonical form keys are made of.
    pub params: serde_json::Value,
    /// Port -> content hash.
    pub outputs: BTreeMap<String, String>,
    /// Whether its outputs are in the bundle.
    pub bundled: bool,
}

/// One output written to the bundle.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct OutputEntry {
    pub node: String,
    pub port: String,
    /// The value's content hash (as in the store and `--report`).
    pub hash: String,
    /// The files it was written as, relative to the bundle, with their hashes.
    pub files: Vec<FileEntry>,
}

/// `manifest.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    pub stylfab: String,
    /// The recipe that was run, relative to `inputs/`.
    pub recipe: String,
    /// The `--set` overrides, `node.param=value`.
    pub set: Vec<String>,
    /// Every node's outputs (`--all`) or only those of nodes without dependents.
    pub all: bool,
    /// The recipe and every file it extends, nearest first.
    pub recipes: Vec<RecipeFile>,
    /// The files the nodes read, relative to `inputs/`.
    pub inputs: Vec<FileEntry>,
    pub nodes: Vec<NodeEntry>,
    pub outputs: Vec<OutputEntry>,
}

/// A bundled output's file: `outputs/<name>`, or `outputs/<name>/<rel>` for a folder's file.
fn output_path(name: &str, rel: &str) -> String {
    if rel.is_empty() {
        format!("{OUTPUTS}/{name}")
    } else {
        format!("{OUTPUTS}/{name}/{rel}")
    }
}

fn hex(bytes: &[u8]) -> String {
    blake3::hash(bytes).to_hex().to_string()
}

fn set_string(o: &Override) -> String {
    format!("{}.{}={}", o.node, o.key, o.value)
}

/// The deepest folder holding every path.
fn common_root(paths: &[PathBuf]) -> PathBuf {
    let mut root: Option<PathBuf> = None;
    for p in paths {
        let dir = p.parent().unwrap_or(Path::new("/")).to_path_buf();
        root = Some(match root {
            None => dir,
            Some(r) => {
                let mut c = PathBuf::new();
                for (a, b) in r.components().zip(dir.components()) {
                    if a != b {
                        break;
                    }
                    c.push(a.as_os_str());
                }
                c
            }
        });
    }
    root.unwrap_or_default()
}

/// A relative path with `/` separators.
fn rel_string(path: &Path, root: &Path) -> Result<String> {
    let rel = path
        .strip_prefix(root)
        .with_context(|| format!("{} is not under {}", path.display(), root.display()))?;
    let parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    Ok(parts.join("/"))
}

/// A manifest path as a safe relative path: no root, drive, `..` or `.`, not empty.
pub fn safe_path(p: &str) -> Result<PathBuf> {
    let path = Path::new(p);
    let ok =
        !p.is_empty() && !p.contains('\\') && path.components().all(|c| matches!(c, Component::Normal(_)));
    if !ok {
        bail!("manifest path {p:?} is absolute or leaves the bundle; refusing it");
    }
    Ok(path.to_path_buf())
}

/// What `bundle` wrote.
#[derive(Debug)]
pub struct Bundled {
    pub manifest: Manifest,
    pub ran: usize,
    pub cached: usize,
}

/// Runs a recipe and writes its bundle to `out`.
pub fn bundle(
    recipe: &Path,
    set: &[Override],
    out: &Path,
    all: bool,
    jobs: Option<usize>,
    store: &Store,
) -> Result<Bundled> {
    let hasher = FileHasher::new(Some(store.memo_dir()));
    let graph = graph::load(recipe, set, &hasher)?;
    // no value stays in memory (a study's 16 sheets of layers would not fit): the bundled
    // outputs' files come from the store's exports, or from their stored values
    let dependents = graph.dependents();
    let opts = exec::Options {
        jobs,
        ..Default::default()
    };
    let result = exec::run(&graph, store, &opts, None)?;
    if let Some(n) = result
        .nodes
        .iter()
        .find(|n| matches!(n.status, Status::Failed | Status::Skipped))
    {
        bail!(
            "node {:?} did not succeed ({}); no bundle written",
            n.name,
            n.error.as_deref().unwrap_or("")
        );
    }
    // recipe files and inputs, relative to the deepest folder holding all of them
    let canon = |p: &Path| {
        p.canonicalize()
            .with_context(|| format!("cannot resolve {}", p.display()))
    };
    let mut recipes = Vec::new();
    for (path, text) in &graph.recipe.texts {
        recipes.push((canon(path)?, text.clone()));
    }
    let mut input_files: BTreeMap<PathBuf, String> = BTreeMap::new();
    for n in &graph.nodes {
        for f in &n.files {
            input_files.insert(canon(&f.path)?, f.hash.clone());
        }
    }
    let mut all_paths: Vec<PathBuf> = recipes.iter().map(|(p, _)| p.clone()).collect();
    all_paths.extend(input_files.keys().cloned());
    let root = common_root(&all_paths);
    let main = rel_string(&canon(recipe)?, &root)?;
    let mut manifest = Manifest {
        stylfab: env!("CARGO_PKG_VERSION").to_string(),
        recipe: main,
        set: set.iter().map(set_string).collect(),
        all,
        recipes: Vec::new(),
        inputs: Vec::new(),
        nodes: Vec::new(),
        outputs: Vec::new(),
    };
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let put = |rel: &str, bytes: &[u8]| -> Result<()> {
        let path = out.join(rel);
        write_atomic(&path, bytes).with_context(|| format!("cannot write {}", path.display()))
    };
    for (path, text) in &recipes {
        let rel = rel_string(path, &root)?;
        put(&format!("{INPUTS}/{rel}"), text.as_bytes())?;
        manifest.recipes.push(RecipeFile {
            path: rel,
            blake3: hex(text.as_bytes()),
            text: text.clone(),
        });
    }
    for (path, planned) in &input_files {
        let rel = rel_string(path, &root)?;
        let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let hash = hex(&bytes);
        if hash != *planned {
            bail!("{} changed during the run; bundle again", path.display());
        }
        put(&format!("{INPUTS}/{rel}"), &bytes)?;
        manifest.inputs.push(FileEntry {
            path: rel,
            blake3: hash,
        });
    }
    // the bundled outputs, in graph and port order
    let mut todo = Vec::new();
    for (i, (node, run)) in graph.nodes.iter().zip(&result.nodes).enumerate() {
        let bundled = all || dependents[i].is_empty();
        manifest.nodes.push(NodeEntry {
            name: node.name.clone(),
            kind: node.kind.name.to_string(),
            version: node.kind.version,
            key: run.key.clone().unwrap_or_default(),
            params: serde_json::to_value(crate::key::canonical_params(&node.params))?,
            outputs: run.outputs.clone(),
            bundled,
        });
        if !bundled {
            continue;
        }
        for spec in node.kind.outputs {
            if run.outputs.contains_key(spec.name) {
                todo.push((i, spec.name));
            }
        }
    }
    // in parallel, one at a time each: the files written, with their hashes for the manifest
    manifest.outputs = each_export(&graph, &result, &todo, store, jobs, |k, name, e| {
        let (i, port) = todo[k];
        let node = &graph.nodes[i];
        let mut files = Vec::new();
        for f in e.files {
            let path = output_path(&name, &f.name);
            put(&path, &f.bytes)?;
            files.push(FileEntry {
                path,
                blake3: f.blake3,
            });
        }
        Ok(OutputEntry {
            node: node.name.clone(),
            port: port.to_string(),
            hash: result.nodes[i].outputs[port].clone(),
            files,
        })
    })?;
    put(MANIFEST, serde_json::to_string_pretty(&manifest)?.as_bytes())?;
    put(INDEX, index_html(&manifest).as_bytes())?;
    Ok(Bundled {
        manifest,
        ran: result.count(Status::Ran),
        cached: result.count(Status::Cached),
    })
}

/// Applies `f` to each output `wanted[k]` (node index, port) of a finished `result`, given
/// its file name ([`export::file_name_ext`]) and its export, in parallel, and returns what
/// it gives in order. The export is the store's,
/// else encoded from the value (still in memory if the node just ran, else read from the
/// store). An output whose stored value is gone (removed or damaged since the run) is made
/// again by running the graph once more with its node's values kept; it must come back with
/// the same hash.
fn each_export<T: Send>(
    graph: &Graph,
    result: &RunResult,
    wanted: &[(usize, &str)],
    store: &Store,
    jobs: Option<usize>,
    f: impl Fn(usize, String, Export) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    use rayon::prelude::*;
    let f = |k: usize, e: Export| {
        let (i, port) = wanted[k];
        let node = &graph.nodes[i];
        f(
            k,
            export::file_name_ext(&node.name, port, node.kind.outputs[0].name == port, &e.ext),
            e,
        )
    };
    let hash = |(i, port): (usize, &str)| -> Result<&String> {
        result.nodes[i]
            .outputs
            .get(port)
            .with_context(|| format!("output {}.{port} was not computed", graph.nodes[i].name))
    };
    let done: Vec<Option<T>> = wanted
        .par_iter()
        .enumerate()
        .map(|(k, &(i, port))| {
            let want = hash((i, port))?;
            let export = match result.values[i].as_ref().and_then(|v| v.get(port)) {
                Some(v) => Some(export::memoized(store, want, v)?),
                None => export::from_store(store, want)?,
            };
            export.map(|e| f(k, e)).transpose()
        })
        .collect::<Result<_>>()?;
    if done.iter().all(Option::is_some) {
        return Ok(done.into_iter().flatten().collect());
    }
    let mut lost = vec![false; graph.nodes.len()];
    for (&(i, _), d) in wanted.iter().zip(&done) {
        lost[i] |= d.is_none();
    }
    let opts = exec::Options {
        jobs,
        keep_nodes: Some(lost),
        ..Default::default()
    };
    let again = exec::run(graph, store, &opts, None)?;
    done.into_iter()
        .enumerate()
        .map(|(k, d)| match d {
            Some(t) => Ok(t),
            None => {
                let (i, port) = wanted[k];
                let want = hash(wanted[k])?;
                let value = again.values[i]
                    .as_ref()
                    .and_then(|v| v.get(port))
                    .filter(|_| again.nodes[i].outputs.get(port) == Some(want))
                    .with_context(|| {
                        format!(
                            "output {}.{port}: its value {want} left the store and running again did \
                             not make it ({})",
                            graph.nodes[i].name,
                            again.nodes[i].error.as_deref().unwrap_or("a different value")
                        )
                    })?;
                f(k, export::memoized(store, want, value)?)
            }
        })
        .collect()
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The bundle's page: what each file is and every node's parameters.
pub fn index_html(m: &Manifest) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>bundle of {r}</title>\n\
         <style>body{{font-family:sans-serif;margin:1em}}td,th{{border:1px solid #ccc;padding:2px 6px;\
         text-align:left;vertical-align:top}}table{{border-collapse:collapse}}code{{font-size:12px}}\
         img{{max-width:240px}}</style></head><body>\n<h1>bundle of {r}</h1>\n<p>Made by stylfab {v}. \
         <code>stylfab verify &lt;this folder&gt;</code> re-runs it and compares every output. \
         <code>manifest.json</code> holds what is shown here; <code>inputs/</code> holds the recipe \
         files and the files they read, so <code>stylfab run inputs/{r}</code> runs it again.</p>\n",
        r = escape(&m.recipe),
        v = escape(&m.stylfab),
    );
    if !m.set.is_empty() {
        let _ = writeln!(h, "<h2>overrides</h2><ul>");
        for s in &m.set {
            let _ = writeln!(h, "<li><code>--set {}</code></li>", escape(s));
        }
        h.push_str("</ul>\n");
    }
    h.push_str("<h2>outputs</h2>\n<table><tr><th>file</th><th>node.port</th><th>content hash</th></tr>\n");
    for o in &m.outputs {
        for f in &o.files {
            let pic = if f.path.ends_with(".png") {
                format!("<br><img src=\"{}\" alt=\"\">", escape(&f.path))
            } else {
                String::new()
            };
            let _ = writeln!(
                h,
                "<tr><td><a href=\"{p}\">{p}</a>{pic}</td><td>{}.{}</td><td><code>{}</code></td></tr>",
                escape(&o.node),
                escape(&o.port),
                escape(&o.hash),
                p = escape(&f.path),
            );
        }
    }
    let recipes = m.recipes.iter().map(|r| (&r.path, &r.blake3));
    let inputs = m.inputs.iter().map(|f| (&f.path, &f.blake3));
    for (title, files) in [
        ("recipe files", recipes.collect::<Vec<_>>()),
        ("input files", inputs.collect()),
    ] {
        let _ = writeln!(
            h,
            "</table>\n<h2>{title}</h2>\n<table><tr><th>file</th><th>blake3</th></tr>"
        );
        for (path, blake3) in files {
            let _ = writeln!(
                h,
                "<tr><td><a href=\"{INPUTS}/{p}\">{p}</a></td><td><code>{}</code></td></tr>",
                escape(blake3),
                p = escape(path)
            );
        }
    }
    h.push_str(
        "</table>\n<h2>nodes</h2>\n<table><tr><th>node</th><th>kind</th><th>parameters</th><th>key</th></tr>\n",
    );
    for n in &m.nodes {
        let params = match &n.params {
            serde_json::Value::Object(o) => o
                .iter()
                .map(|(k, v)| format!("{} = {}", escape(k), escape(&v.to_string())))
                .collect::<Vec<_>>()
                .join("<br>"),
            other => escape(&other.to_string()),
        };
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{} v{}</td><td><code>{params}</code></td><td><code>{}</code></td></tr>",
            escape(&n.name),
            escape(&n.kind),
            n.version,
            escape(&n.key)
        );
    }
    h.push_str("</table>\n</body></html>\n");
    h
}

/// What `verify` found.
#[derive(Debug, Default)]
pub struct Verified {
    /// Outputs compared.
    pub outputs: usize,
    /// Every difference, in words, naming the file or output.
    pub problems: Vec<String>,
}

/// A temporary folder of our own, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Result<TempDir> {
        let base = std::env::temp_dir();
        for n in 0..100u32 {
            let nanos = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.subsec_nanos())
                .unwrap_or(0);
            let dir = base.join(format!("stylfab-verify-{}-{nanos}-{n}", std::process::id()));
            match std::fs::create_dir(&dir) {
                Ok(()) => return Ok(TempDir(dir)),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e).with_context(|| format!("cannot create {}", dir.display())),
            }
        }
        bail!("cannot create a temporary folder in {}", base.display())
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Reads and checks a bundle's manifest: every path must be relative and stay inside.
pub fn read_manifest(dir: &Path) -> Result<Manifest> {
    let path = dir.join(MANIFEST);
    let bytes = std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let m: Manifest = serde_json::from_slice(&bytes)
        .with_context(|| format!("{} is not a bundle manifest", path.display()))?;
    safe_path(&m.recipe)?;
    for p in m
        .recipes
        .iter()
        .map(|r| &r.path)
        .chain(m.inputs.iter().map(|f| &f.path))
        .chain(m.outputs.iter().flat_map(|o| o.files.iter().map(|f| &f.path)))
    {
        safe_path(p)?;
    }
    if !m.recipes.iter().any(|r| r.path == m.recipe) {
        bail!(
            "manifest names recipe {:?} but holds no such recipe file",
            m.recipe
        );
    }
    Ok(m)
}

/// Re-creates a bundle's recipe files and inputs in a temporary folder, runs them (against
/// `cache` if given, else a temporary store) and compares every output with the manifest.
pub fn verify(dir: &Path, cache: Option<&Path>, jobs: Option<usize>) -> Result<Verified> {
    let m = read_manifest(dir)?;
    let mut report = Verified::default();
    let tmp = TempDir::new()?;
    let tree = tmp.0.join("tree");
    let mut seen = BTreeSet::new();
    for r in &m.recipes {
        if hex(r.text.as_bytes()) != r.blake3 {
            report.problems.push(format!(
                "recipe file {}: its text in the manifest does not match its hash",
                r.path
            ));
        }
        match std::fs::read(dir.join(INPUTS).join(safe_path(&r.path)?)) {
            Ok(b) if hex(&b) == r.blake3 => {}
            Ok(_) => report
                .problems
                .push(format!("{INPUTS}/{}: differs from the manifest", r.path)),
            Err(_) => report.problems.push(format!("{INPUTS}/{}: missing", r.path)),
        }
        write_atomic(&tree.join(safe_path(&r.path)?), r.text.as_bytes())?;
        seen.insert(r.path.clone());
    }
    for f in &m.inputs {
        if seen.contains(&f.path) {
            continue;
        }
        let src = dir.join(INPUTS).join(safe_path(&f.path)?);
        let bytes = std::fs::read(&src).with_context(|| format!("cannot read {}", src.display()))?;
        if hex(&bytes) != f.blake3 {
            report
                .problems
                .push(format!("input {INPUTS}/{}: differs from the manifest", f.path));
        }
        write_atomic(&tree.join(safe_path(&f.path)?), &bytes)?;
    }
    let store_dir = match cache {
        Some(c) => c.to_path_buf(),
        None => tmp.0.join("store"),
    };
    let store = Store::open(&store_dir)
        .with_context(|| format!("cannot open the store at {}", store_dir.display()))?;
    let set: Vec<Override> = m
        .set
        .iter()
        .map(|s| s.parse().map_err(anyhow::Error::msg))
        .collect::<Result<_>>()?;
    let recipe = tree.join(safe_path(&m.recipe)?);
    let graph = graph::load(&recipe, &set, &FileHasher::new(None))?;
    let opts = exec::Options {
        jobs,
        ..Default::default()
    };
    let result = exec::run(&graph, &store, &opts, None)?;
    // the re-made files of every output the run has, as a bundle makes them: path -> hash
    let mut todo = Vec::new();
    for o in &m.outputs {
        if let Some(i) = graph.index(&o.node) {
            let ok = matches!(result.nodes[i].status, Status::Ran | Status::Cached);
            if ok && result.nodes[i].outputs.contains_key(&o.port) && !todo.contains(&(i, o.port.as_str())) {
                todo.push((i, o.port.as_str()));
            }
        }
    }
    let made = each_export(&graph, &result, &todo, &store, jobs, |_, name, e| {
        Ok(e.files
            .into_iter()
            .map(|f| (output_path(&name, &f.name), f.blake3))
            .collect::<BTreeMap<String, String>>())
    })?;
    let fresh_files: BTreeMap<(usize, &str), BTreeMap<String, String>> =
        todo.iter().copied().zip(made).collect();
    for o in &m.outputs {
        report.outputs += 1;
        let label = format!("{}.{}", o.node, o.port);
        let Some(i) = graph.index(&o.node) else {
            report
                .problems
                .push(format!("output {label}: the recipe has no such node"));
            continue;
        };
        let run = &result.nodes[i];
        if !matches!(run.status, Status::Ran | Status::Cached) {
            report.problems.push(format!(
                "output {label}: node did not succeed: {}",
                run.error.as_deref().unwrap_or("")
            ));
            continue;
        }
        if run.outputs.get(&o.port) != Some(&o.hash) {
            report.problems.push(format!(
                "output {label}: the re-computed content hash differs from the manifest"
            ));
        }
        let fresh = fresh_files
            .get(&(i, o.port.as_str()))
            .cloned()
            .unwrap_or_default();
        for f in &o.files {
            match std::fs::read(dir.join(safe_path(&f.path)?)) {
                Ok(b) if hex(&b) == f.blake3 => {}
                Ok(_) => report.problems.push(format!(
                    "{} ({label}): the file in the bundle differs from the manifest",
                    f.path
                )),
                Err(_) => report
                    .problems
                    .push(format!("{} ({label}): missing from the bundle", f.path)),
            }
            if fresh.get(&f.path) != Some(&f.blake3) {
                report.problems.push(format!(
                    "{} ({label}): the re-computed file differs from the manifest",
                    f.path
                ));
            }
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unsafe_manifest_paths_are_refused() {
        for bad in ["../x", "a/../../x", "/etc/passwd", "", ".", "a\\..\\x", "./a"] {
            assert!(safe_path(bad).is_err(), "{bad:?}");
        }
        assert_eq!(
            safe_path("assets/cat.png").unwrap(),
            PathBuf::from("assets/cat.png")
        );
    }

    #[test]
    fn the_root_is_the_deepest_common_folder() {
        let r = common_root(&[
            PathBuf::from("/a/b/r.toml"),
            PathBuf::from("/a/b/assets/x.png"),
            PathBuf::from("/a/base.toml"),
        ]);
        assert_eq!(r, PathBuf::from("/a"));
        assert_eq!(
            rel_string(Path::new("/a/b/assets/x.png"), &r).unwrap(),
            "b/assets/x.png"
        );
    }
}

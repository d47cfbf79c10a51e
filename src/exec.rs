//! The executor: runs a validated graph in dependency order, independent nodes in parallel,
//! reusing every stored result whose key still matches and storing every new one.
//!
//! Invariants: a node's outputs enter the store only after it succeeded, object by object,
//! each atomically, and its record last; a value read from the store is verified against its
//! hash first; outputs do not depend on the thread count.

use std::collections::BTreeMap;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use serde::Serialize;
use stylfab_nodes::api::{Context, FileInput, Inputs, ParamValue, Params, Progress, Value};
use stylfab_nodes::codec;

use crate::graph::Graph;
use crate::key::KeyMaterial;
use crate::store::{Fetch, Record, Store, StoreError};

/// The error of a node that a cancelled run did not start.
pub const CANCELLED: &str = "cancelled: the run was stopped before this node started";

/// Which nodes to run even when a stored result exists.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Force {
    #[default]
    Nothing,
    All,
    Node(String),
}

/// How a run goes.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Worker threads (default: all cores).
    pub jobs: Option<usize>,
    pub force: Force,
    /// Keep every node's values in memory for the caller (for `--out` and golden tests).
    pub keep_values: bool,
    /// Without `keep_values`: keep the values of the nodes marked here (by index; a bundle's
    /// outputs, a test's checks), read back from the store when cached; the others are
    /// dropped once their dependents have them.
    pub keep_nodes: Option<Vec<bool>>,
    /// Once set, no further node is computed: nodes not yet started are skipped as
    /// cancelled (stored results are still looked up), nodes already computing finish.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// What happened to one node.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Ran,
    Cached,
    Failed,
    Skipped,
}

/// The result of one node in a run.
#[derive(Clone, Debug, Serialize)]
pub struct NodeRun {
    pub name: String,
    pub kind: String,
    /// Names of the upstream nodes.
    pub inputs: Vec<String>,
    pub status: Status,
    pub ms: f64,
    pub key: Option<String>,
    /// Output port -> content hash.
    pub outputs: BTreeMap<String, String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// What the key was computed from, for `plan`'s explanations.
    #[serde(skip)]
    pub material: Option<serde_json::Value>,
}

/// A node's output values.
pub type Values = BTreeMap<&'static str, Arc<Value>>;

/// A progress event, for displays.
#[derive(Debug)]
pub enum Event<'a> {
    Started {
        name: &'a str,
        running: usize,
    },
    /// A computing node reports how far it is (`fraction` in [0, 1], rising, in steps of at
    /// least 1%); only nodes that take long report.
    Progress {
        name: &'a str,
        fraction: f64,
    },
    Finished {
        node: &'a NodeRun,
        done: usize,
        total: usize,
        /// Its values, when it succeeded and they are kept (`keep_values`, or dependents
        /// still to run).
        values: Option<Arc<Values>>,
    },
}

/// Receives progress events from worker threads.
pub type Observer<'a> = &'a (dyn Fn(Event<'_>) + Sync);

/// The outcome of a run.
#[derive(Debug)]
pub struct RunResult {
    pub nodes: Vec<NodeRun>,
    pub total_ms: f64,
    /// Per node, its values if `keep_values` was set and it succeeded.
    pub values: Vec<Option<Arc<Values>>>,
    /// Whether the cancel flag stopped a node from running.
    pub cancelled: bool,
}

impl RunResult {
    pub fn failed(&self) -> bool {
        self.nodes
            .iter()
            .any(|n| matches!(n.status, Status::Failed | Status::Skipped))
    }
    /// One line per warning and per failed node, as the CLI prints them.
    pub fn problems(&self) -> Vec<String> {
        let mut lines = Vec::new();
        for n in &self.nodes {
            lines.extend(
                n.warnings
                    .iter()
                    .map(|w| format!("warning: node {:?}: {w}", n.name)),
            );
            if n.status == Status::Failed {
                let why = n.error.as_deref().unwrap_or("");
                lines.push(format!("error: node {:?} ({}) failed: {why}", n.name, n.kind));
            }
        }
        lines
    }
    pub fn count(&self, status: Status) -> usize {
        self.nodes.iter().filter(|n| n.status == status).count()
    }
}

#[derive(Default)]
struct Slot {
    run: Mutex<Option<NodeRun>>,
    values: Mutex<Option<Arc<Values>>>,
    /// Dependents that have not finished yet; values are dropped when it reaches zero.
    pending_dependents: AtomicUsize,
}

struct Exec<'a> {
    graph: &'a Graph,
    store: &'a Store,
    opts: &'a Options,
    observer: Option<Observer<'a>>,
    slots: Vec<Slot>,
    dependents: Vec<Vec<usize>>,
    remaining_inputs: Vec<AtomicUsize>,
    done: AtomicUsize,
    running: AtomicUsize,
    cancelled: AtomicBool,
}

thread_local! {
    /// Key locks this thread holds (a node computing further up its stack).
    static HOLDING: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn seed_from_key(key: &str) -> u64 {
    u64::from_str_radix(&key[..16], 16).unwrap_or(0)
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// Runs a graph against a store.
pub fn run(
    graph: &Graph,
    store: &Store,
    opts: &Options,
    observer: Option<Observer<'_>>,
) -> Result<RunResult, StoreError> {
    let start = Instant::now();
    // while it lives, `cache gc` spares what this run writes (a store that cannot hold a
    // lease still runs; gc then protects only by age)
    let _lease = store.lease().ok();
    let n = graph.nodes.len();
    let dependents = graph.dependents();
    let exec = Exec {
        graph,
        store,
        opts,
        observer,
        slots: (0..n).map(|_| Slot::default()).collect(),
        remaining_inputs: graph
            .nodes
            .iter()
            .map(|node| {
                let mut ups: Vec<usize> = node.inputs.iter().map(|w| w.node).collect();
                ups.sort();
                ups.dedup();
                AtomicUsize::new(ups.len())
            })
            .collect(),
        dependents,
        done: AtomicUsize::new(0),
        running: AtomicUsize::new(0),
        cancelled: AtomicBool::new(false),
    };
    for (i, d) in exec.dependents.iter().enumerate() {
        exec.slots[i].pending_dependents.store(d.len(), Ordering::SeqCst);
    }
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(j) = opts.jobs {
        builder = builder.num_threads(j.max(1));
    }
    let pool = builder.build().expect("a thread pool");
    let store_error: Mutex<Option<StoreError>> = Mutex::new(None);
    pool.install(|| {
        rayon::scope(|s| {
            for i in 0..n {
                if exec.remaining_inputs[i].load(Ordering::SeqCst) == 0 {
                    let exec = &exec;
                    let store_error = &store_error;
                    s.spawn(move |s| exec.visit(s, i, store_error));
                }
            }
        })
    });
    if let Some(e) = store_error.into_inner().unwrap() {
        return Err(e);
    }
    let nodes: Vec<NodeRun> = exec
        .slots
        .iter()
        .map(|s| s.run.lock().unwrap().clone().expect("every node visited"))
        .collect();
    let materials: BTreeMap<String, serde_json::Value> = nodes
        .iter()
        .filter_map(|n| Some((n.name.clone(), n.material.clone()?)))
        .collect();
    store.save_run(&graph.recipe.path, &materials)?;
    let values = exec
        .slots
        .iter()
        .map(|s| s.values.lock().unwrap().clone())
        .collect();
    Ok(RunResult {
        nodes,
        total_ms: start.elapsed().as_secs_f64() * 1000.0,
        values,
        cancelled: exec.cancelled.load(Ordering::SeqCst),
    })
}

impl<'a> Exec<'a> {
    fn visit<'s>(&'s self, scope: &rayon::Scope<'s>, i: usize, store_error: &'s Mutex<Option<StoreError>>) {
        let result = self.process(i).unwrap_or_else(|e| {
            let msg = e.to_string();
            store_error.lock().unwrap().get_or_insert(e);
            self.failed_run(i, Status::Failed, msg)
        });
        let done = self.done.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some(obs) = self.observer {
            obs(Event::Finished {
                node: &result,
                done,
                total: self.graph.nodes.len(),
                values: self.slots[i].values.lock().unwrap().clone(),
            });
        }
        *self.slots[i].run.lock().unwrap() = Some(result);
        // release inputs that no one else needs
        if !self.opts.keep_values {
            let mut ups: Vec<usize> = self.graph.nodes[i].inputs.iter().map(|w| w.node).collect();
            ups.sort();
            ups.dedup();
            for u in ups {
                if self.slots[u].pending_dependents.fetch_sub(1, Ordering::SeqCst) == 1 && !self.marked(u) {
                    *self.slots[u].values.lock().unwrap() = None;
                }
            }
        }
        for &d in &self.dependents[i] {
            if self.remaining_inputs[d].fetch_sub(1, Ordering::SeqCst) == 1 {
                scope.spawn(move |s| self.visit(s, d, store_error));
            }
        }
    }

    fn failed_run(&self, i: usize, status: Status, error: String) -> NodeRun {
        let node = &self.graph.nodes[i];
        NodeRun {
            name: node.name.clone(),
            kind: node.kind.name.to_string(),
            inputs: self.upstream_names(i),
            status,
            ms: 0.0,
            key: None,
            outputs: BTreeMap::new(),
            error: Some(error),
            warnings: Vec::new(),
            material: None,
        }
    }

    fn upstream_names(&self, i: usize) -> Vec<String> {
        let mut names: Vec<String> = self.graph.nodes[i]
            .inputs
            .iter()
            .map(|w| self.graph.nodes[w.node].name.clone())
            .collect();
        names.dedup();
        names
    }

    fn forced(&self, i: usize) -> bool {
        match &self.opts.force {
            Force::Nothing => false,
            Force::All => true,
            Force::Node(name) => self.graph.nodes[i].name == *name,
        }
    }

    /// The key material of node `i`, once its inputs have finished.
    fn material(&self, i: usize) -> Result<KeyMaterial, String> {
        let node = &self.graph.nodes[i];
        let mut inputs = BTreeMap::new();
        for w in &node.inputs {
            let guard = self.slots[w.node].run.lock().unwrap();
            let up = guard.as_ref().expect("inputs finish first");
            match up.status {
                Status::Ran | Status::Cached => {
                    inputs.insert(w.port.to_string(), up.outputs[w.output].clone());
                }
                _ => return Err(up.name.clone()),
            }
        }
        Ok(KeyMaterial::new(node, inputs, self.graph.print))
    }

    /// Whether the caller asked for node `i`'s values in `keep_nodes`.
    fn marked(&self, i: usize) -> bool {
        self.opts
            .keep_nodes
            .as_ref()
            .is_some_and(|k| k.get(i) == Some(&true))
    }

    /// Node `i`'s `run` (status cached) with the outputs of a stored `record`, its values
    /// read back when the caller keeps values.
    fn reuse(&self, i: usize, mut run: NodeRun, record: Record, key: &str) -> NodeRun {
        run.outputs = record.outputs;
        if self.opts.keep_values || self.marked(i) {
            self.materialize(i, &run.outputs, key)
                .map_err(|e| e.into_store_error())
                .ok();
        }
        run
    }

    fn process(&self, i: usize) -> Result<NodeRun, StoreError> {
        let node = &self.graph.nodes[i];
        let material = match self.material(i) {
            Ok(m) => m,
            Err(upstream) => {
                return Ok(self.failed_run(
                    i,
                    Status::Skipped,
                    format!("skipped: input node {upstream:?} did not succeed"),
                ));
            }
        };
        let key = material.key();
        let mut run = NodeRun {
            name: node.name.clone(),
            kind: node.kind.name.to_string(),
            inputs: self.upstream_names(i),
            status: Status::Cached,
            ms: 0.0,
            key: Some(key.clone()),
            outputs: BTreeMap::new(),
            error: None,
            warnings: Vec::new(),
            material: Some(material.to_json()),
        };
        if !self.forced(i) {
            match self.store.get_record(&key)? {
                Ok(Some(record)) => return Ok(self.reuse(i, run, record, &key)),
                Ok(None) => {}
                Err(path) => run.warnings.push(format!(
                    "damaged store entry {} removed; recomputing",
                    path.display()
                )),
            }
        }
        if self
            .opts
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::SeqCst))
        {
            self.cancelled.store(true, Ordering::SeqCst);
            return Ok(self.failed_run(i, Status::Skipped, CANCELLED.to_string()));
        }
        // one process computes a key at a time; the others wait and read its result. A
        // thread that already holds a key lock (rayon may run this node inside another
        // node's computation) never waits, so waits cannot form a cycle.
        let lock = self.store.lock_key(&key, HOLDING.with(|h| h.get()) == 0)?;
        if lock.is_some() && !self.forced(i) {
            if let Ok(Some(record)) = self.store.get_record(&key)? {
                return Ok(self.reuse(i, run, record, &key));
            }
        }
        let running = self.running.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some(obs) = self.observer {
            obs(Event::Started {
                name: &node.name,
                running,
            });
        }
        HOLDING.with(|h| h.set(h.get() + 1));
        let outcome = self.compute(i, &key);
        HOLDING.with(|h| h.set(h.get() - 1));
        drop(lock);
        self.running.fetch_sub(1, Ordering::SeqCst);
        match outcome {
            Ok((values, outputs, ms)) => {
                run.status = Status::Ran;
                run.ms = ms;
                run.outputs = outputs;
                *self.slots[i].values.lock().unwrap() = Some(values);
            }
            Err(Failure::Store(e)) => return Err(e),
            Err(Failure::Node(msg)) => {
                run.status = Status::Failed;
                run.error = Some(msg);
                run.outputs.clear();
            }
        }
        Ok(run)
    }

    /// Runs node `i`'s function on its inputs and stores the outputs.
    fn compute(&self, i: usize, key: &str) -> Result<Computed, Failure> {
        let node = &self.graph.nodes[i];
        let mut inputs = BTreeMap::new();
        for w in &node.inputs {
            let (outputs, up_key) = {
                let guard = self.slots[w.node].run.lock().unwrap();
                let up = guard.as_ref().expect("inputs finish first");
                (up.outputs.clone(), up.key.clone().unwrap_or_default())
            };
            let values = self.materialize(w.node, &outputs, &up_key)?;
            inputs.insert(w.port, values[w.output].clone());
        }
        let params = self.load_files(i)?;
        // the node's progress, passed on to the observer in steps of at least 1%
        let reported = AtomicU32::new(0);
        let sink = |fraction: f64| {
            let Some(obs) = self.observer else {
                return;
            };
            let permille = (fraction.clamp(0.0, 1.0) * 1000.0).round() as u32;
            let last = reported.load(Ordering::Relaxed);
            if (permille >= last + 10 || (permille == 1000 && last < 1000))
                && reported
                    .compare_exchange(last, permille, Ordering::Relaxed, Ordering::Relaxed)
                    .is_ok()
            {
                obs(Event::Progress {
                    name: &node.name,
                    fraction: f64::from(permille) / 1000.0,
                });
            }
        };
        let ctx = Context {
            print: self.graph.print,
            seed: seed_from_key(key),
            limits: self.graph.limits,
            progress: Progress::new(&sink),
        };
        let start = Instant::now();
        let result = std::panic::catch_unwind(AssertUnwindSafe(|| {
            (node.kind.run)(&Inputs::new(inputs), &params, &ctx)
        }));
        let ms = start.elapsed().as_secs_f64() * 1000.0;
        let outputs = match result {
            Ok(Ok(o)) => o,
            Ok(Err(e)) => return Err(Failure::Node(e.message)),
            Err(p) => return Err(Failure::Node(format!("panicked: {}", panic_message(p.as_ref())))),
        };
        for (name, v) in &outputs {
            let limits = &self.graph.limits;
            limits
                .check_value(&format!("output {name:?}"), v)
                .map_err(|e| Failure::Node(e.message))?;
        }
        let mut values = Values::new();
        let mut hashes = BTreeMap::new();
        let mut sizes = BTreeMap::new();
        for spec in node.kind.outputs {
            let Some(v) = outputs.get(spec.name) else {
                return Err(Failure::Node(format!(
                    "produced no {:?} output (a bug in {})",
                    spec.name, node.kind.name
                )));
            };
            if v.port_type() != spec.ty {
                return Err(Failure::Node(format!(
                    "output {:?} is {} instead of {} (a bug in {})",
                    spec.name,
                    v.port_type(),
                    spec.ty,
                    node.kind.name
                )));
            }
            let bytes = codec::encode(v);
            let hash = self.store.put_object(&bytes).map_err(Failure::Store)?;
            sizes.insert(spec.name.to_string(), bytes.len() as u64);
            hashes.insert(spec.name.to_string(), hash);
        }
        for (name, v) in outputs {
            if node.kind.output(name).is_some() {
                values.insert(name, Arc::new(v));
            }
        }
        let record = Record {
            kind: node.kind.name.to_string(),
            version: node.kind.version,
            outputs: hashes.clone(),
            sizes,
            ms,
        };
        self.store.put_record(key, &record).map_err(Failure::Store)?;
        // a gc that looked at a re-used object just before this run touched it may have
        // removed it: the record must not outlive its objects
        for (port, hash) in &record.outputs {
            if !self.store.has_object(hash, record.sizes[port]) {
                let v = &values[port.as_str()];
                self.store.put_object(&codec::encode(v)).map_err(Failure::Store)?;
            }
        }
        Ok((Arc::new(values), hashes, ms))
    }

    /// Reads the files a node's parameters name (and the files those name), checking they
    /// still hash as planned, so a result is never stored under a key computed from a
    /// different file.
    fn load_files(&self, i: usize) -> Result<Params, Failure> {
        let node = &self.graph.nodes[i];
        let mut params = node.params.clone();
        for f in &node.files {
            let bytes = std::fs::read(&f.path).map_err(|e| {
                Failure::Node(format!(
                    "cannot read {}: {}",
                    f.path.display(),
                    e.to_string().to_lowercase()
                ))
            })?;
            let hash = blake3::hash(&bytes).to_hex().to_string();
            if hash != f.hash {
                return Err(Failure::Node(format!(
                    "{} changed during the run; run again",
                    f.path.display()
                )));
            }
            let planned = match &f.companion {
                None => params.file(&f.param).ok(),
                Some(rel) => params.companion(&f.param, rel),
            };
            let Some(planned) = planned else { continue };
            let input = FileInput {
                path: planned.path.clone(),
                bytes: Arc::new(bytes),
                hash,
            };
            match &f.companion {
                None => params.set(&f.param, ParamValue::File(input)),
                Some(rel) => params.set_companion(&f.param, rel, input),
            }
        }
        Ok(params)
    }

    /// Node `j`'s values: in memory, else read (and verified) from the store, else
    /// recomputed when the store lost or damaged them.
    fn materialize(
        &self,
        j: usize,
        outputs: &BTreeMap<String, String>,
        key: &str,
    ) -> Result<Arc<Values>, Failure> {
        let mut slot = self.slots[j].values.lock().unwrap();
        if let Some(v) = slot.as_ref() {
            return Ok(v.clone());
        }
        let kind = self.graph.nodes[j].kind;
        let mut values = Values::new();
        let mut intact = true;
        for spec in kind.outputs {
            let Some(hash) = outputs.get(spec.name) else {
                intact = false;
                break;
            };
            match self.store.get_object(hash).map_err(Failure::Store)? {
                Fetch::Found(bytes) => match codec::decode(&bytes) {
                    Ok(v) => {
                        values.insert(spec.name, Arc::new(v));
                    }
                    Err(_) => {
                        intact = false;
                        break;
                    }
                },
                Fetch::Missing | Fetch::Corrupt(_) => {
                    intact = false;
                    break;
                }
            }
        }
        let values = if intact {
            Arc::new(values)
        } else {
            self.store.remove_record(key);
            let (values, hashes, _) = self.compute(j, key)?;
            if &hashes != outputs {
                return Err(Failure::Node(format!(
                    "node {:?} gave different outputs when recomputed; its kind {} is not deterministic",
                    self.graph.nodes[j].name, kind.name
                )));
            }
            values
        };
        if self.opts.keep_values
            || self.marked(j)
            || self.slots[j].pending_dependents.load(Ordering::SeqCst) > 0
        {
            *slot = Some(values.clone());
        }
        Ok(values)
    }
}

/// A node's fresh values, their hashes by port and the time it took.
type Computed = (Arc<Values>, BTreeMap<String, String>, f64);

enum Failure {
    Node(String),
    Store(StoreError),
}

impl Failure {
    fn into_store_error(self) -> Option<StoreError> {
        match self {
            Failure::Store(e) => Some(e),
            Failure::Node(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::Loc;
    use crate::graph::{Node, Wire};
    use crate::recipe::Recipe;
    use stylfab_nodes::api::{NodeError, NodeKind, Outputs, PortSpec, PortType, RunFn};

    fn source(_: &Inputs, _: &Params, _: &Context) -> Result<Outputs, NodeError> {
        Ok(Outputs::from([("out", Value::Data(serde_json::json!(1)))]))
    }
    fn explode(_: &Inputs, _: &Params, _: &Context) -> Result<Outputs, NodeError> {
        panic!("the press broke")
    }
    const OUT: &[PortSpec] = &[PortSpec::new("out", PortType::Data, "a number")];
    const IN: &[PortSpec] = &[PortSpec::new("in", PortType::Data, "a number")];
    /// A test kind of one `out` port, no parameters.
    const fn kind(name: &'static str, inputs: &'static [PortSpec], run: RunFn) -> NodeKind {
        NodeKind {
            name,
            version: 1,
            doc: "d",
            inputs,
            outputs: OUT,
            params: &[],
            run,
        }
    }
    /// A node that reports its progress in tenths from two threads.
    fn slow(_: &Inputs, _: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
        rayon::join(|| ctx.progress.part(0.0, 0.5).steps(5, 5), || ());
        for i in 5..=10 {
            ctx.progress.steps(i, 10);
        }
        Ok(Outputs::from([("out", Value::Data(serde_json::json!(2)))]))
    }
    static SOURCE: NodeKind = kind("source", &[], source);
    static SLOW: NodeKind = kind("slow", &[], slow);
    static EXPLODE: NodeKind = kind("explode", &[], explode);
    static PASS: NodeKind = kind("pass", IN, source);

    fn node(name: &str, kind: &'static NodeKind, inputs: Vec<Wire>) -> Node {
        let loc = Loc {
            file: Arc::new("t.toml".into()),
            line: 1,
            col: 1,
        };
        Node {
            name: name.into(),
            kind,
            params: Params::default(),
            explicit: Default::default(),
            inputs,
            files: vec![],
            loc,
        }
    }

    /// The wire from node `node`'s `out` to the `in` port.
    fn wire(node: usize) -> Vec<Wire> {
        vec![Wire {
            port: "in",
            node,
            output: "out",
        }]
    }

    fn graph(nodes: Vec<Node>) -> Graph {
        Graph {
            recipe: Recipe::default(),
            print: None,
            limits: Default::default(),
            nodes,
        }
    }

    #[test]
    fn a_panicking_node_fails_alone() {
        let graph = graph(vec![
            node("boom", &EXPLODE, vec![]),
            node("fine", &SOURCE, vec![]),
            node("after-boom", &PASS, wire(0)),
            node("after-fine", &PASS, wire(1)),
        ]);
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let result = run(&graph, &store, &Options::default(), None).unwrap();
        let status: Vec<_> = result.nodes.iter().map(|n| n.status.clone()).collect();
        assert_eq!(
            status,
            vec![Status::Failed, Status::Ran, Status::Skipped, Status::Ran]
        );
        assert_eq!(
            result.nodes[0].error.as_deref(),
            Some("panicked: the press broke")
        );
        // the failure left nothing in the store; the healthy branch is cached
        let again = run(&graph, &store, &Options::default(), None).unwrap();
        assert_eq!(again.nodes[0].status, Status::Failed);
        assert_eq!(
            (&again.nodes[1].status, &again.nodes[3].status),
            (&Status::Cached, &Status::Cached)
        );
    }

    #[test]
    fn progress_reaches_the_observer_and_changes_no_output() {
        let graph = graph(vec![node("slow", &SLOW, vec![]), node("after", &PASS, wire(0))]);
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let quiet = run(&graph, &store, &Options::default(), None).unwrap();
        let seen: Mutex<Vec<(String, f64)>> = Mutex::new(Vec::new());
        let observer = |e: Event<'_>| {
            if let Event::Progress { name, fraction } = e {
                seen.lock().unwrap().push((name.to_string(), fraction));
            }
        };
        let forced = Options {
            force: Force::All,
            ..Default::default()
        };
        let watched = run(&graph, &store, &forced, Some(&observer)).unwrap();
        let seen = seen.into_inner().unwrap();
        let fractions: Vec<f64> = seen.iter().map(|(_, f)| *f).collect();
        assert!(seen.iter().all(|(n, _)| n == "slow"), "{seen:?}");
        assert_eq!(fractions, [0.5, 0.6, 0.7, 0.8, 0.9, 1.0]);
        // the same keys and outputs, reported or not
        for (a, b) in quiet.nodes.iter().zip(&watched.nodes) {
            assert_eq!((&a.key, &a.outputs), (&b.key, &b.outputs));
        }
        assert_eq!(watched.count(Status::Ran), 2);
    }

    #[test]
    fn a_cancelled_run_computes_nothing_new_and_caches_nothing_wrong() {
        let graph = graph(vec![node("a", &SOURCE, vec![]), node("b", &PASS, wire(0))]);
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let cancel = Arc::new(AtomicBool::new(true));
        let opts = Options {
            cancel: Some(cancel.clone()),
            ..Default::default()
        };
        let stopped = run(&graph, &store, &opts, None).unwrap();
        assert!(stopped.cancelled);
        assert_eq!(stopped.nodes[0].status, Status::Skipped);
        assert_eq!(stopped.nodes[0].error.as_deref(), Some(CANCELLED));
        assert_eq!(stopped.nodes[1].status, Status::Skipped);
        // without the flag both run; cancelled again, stored results are still used
        let full = run(&graph, &store, &Options::default(), None).unwrap();
        assert!(!full.cancelled);
        assert_eq!(full.count(Status::Ran), 2);
        let cached = run(&graph, &store, &opts, None).unwrap();
        assert!(!cached.cancelled);
        assert_eq!(cached.count(Status::Cached), 2);
    }

    #[test]
    fn only_the_marked_nodes_keep_their_values() {
        // a -> b -> c, and d beside them: b and d marked
        let graph = graph(vec![
            node("a", &SOURCE, vec![]),
            node("b", &PASS, wire(0)),
            node("c", &PASS, wire(1)),
            node("d", &SLOW, vec![]),
        ]);
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let opts = Options {
            keep_nodes: Some(vec![false, true, false, true]),
            ..Default::default()
        };
        let kept = |r: &RunResult| r.values.iter().map(Option::is_some).collect::<Vec<_>>();
        let fresh = run(&graph, &store, &opts, None).unwrap();
        // a is dropped once b has it; b is kept though c has it too
        assert_eq!(&kept(&fresh)[..2], [false, true]);
        assert!(kept(&fresh)[3]);
        // cached: only the marked ones are read back
        let cached = run(&graph, &store, &opts, None).unwrap();
        assert_eq!(cached.count(Status::Cached), 4);
        assert_eq!(kept(&cached), [false, true, false, true]);
        assert_eq!(fresh.values[1], cached.values[1]);
    }
}

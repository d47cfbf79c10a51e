//! `plan` and `graph`: what a run would do and why, without running anything; the graph as
//! Graphviz DOT; node kinds described for people and for scripts.

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::Serialize;
use serde_json::json;
use stylfab_nodes::api::{Default as ParamDefault, NodeKind, ParamType};

use crate::exec::Force;
use crate::graph::Graph;
use crate::key::{explain_change, KeyMaterial};
use crate::store::{Store, StoreError};

/// What a run would do with one node.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Action {
    /// A stored result matches its key.
    Cached,
    /// It will run.
    Run,
    /// It will run unless an upstream node re-runs to the same output (early cutoff).
    RunUnlessCutoff,
}

/// One line of a plan.
#[derive(Clone, Debug, Serialize)]
pub struct Step {
    pub name: String,
    pub kind: String,
    pub action: Action,
    pub why: Vec<String>,
    pub key: Option<String>,
}

/// Plans a run: for each node, cached or will run, and why.
pub fn plan(graph: &Graph, store: &Store, force: &Force) -> Result<Vec<Step>, StoreError> {
    let last = store.last_run(&graph.recipe.path);
    let mut outputs: Vec<Option<BTreeMap<String, String>>> = Vec::with_capacity(graph.nodes.len());
    let mut steps: Vec<Step> = Vec::with_capacity(graph.nodes.len());
    for node in &graph.nodes {
        let forced = match force {
            Force::Nothing => false,
            Force::All => true,
            Force::Node(n) => *n == node.name,
        };
        let mut inputs = BTreeMap::new();
        let mut unknown = Vec::new();
        let mut sources = BTreeMap::new();
        for w in &node.inputs {
            let up = &graph.nodes[w.node];
            sources.insert(w.port.to_string(), up.name.clone());
            match &outputs[w.node] {
                Some(o) => {
                    inputs.insert(w.port.to_string(), o[w.output].clone());
                }
                None => unknown.push(up.name.clone()),
            }
        }
        let (step, out) = if !unknown.is_empty() {
            unknown.dedup();
            let why = vec![format!("upstream {} will run", unknown.join(", "))];
            (
                Step {
                    name: node.name.clone(),
                    kind: node.kind.name.into(),
                    action: Action::RunUnlessCutoff,
                    why,
                    key: None,
                },
                None,
            )
        } else {
            let material = KeyMaterial::new(node, inputs, graph.print);
            let key = material.key();
            let record = store.get_record(&key)?.ok().flatten();
            match record {
                Some(r) if !forced => (
                    Step {
                        name: node.name.clone(),
                        kind: node.kind.name.into(),
                        action: Action::Cached,
                        why: vec![],
                        key: Some(key),
                    },
                    Some(r.outputs),
                ),
                _ => {
                    let why = if forced {
                        vec!["forced".to_string()]
                    } else if let Some(old) = last.get(&node.name) {
                        explain_change(old, &material.to_json(), &sources)
                    } else {
                        vec!["never run".to_string()]
                    };
                    (
                        Step {
                            name: node.name.clone(),
                            kind: node.kind.name.into(),
                            action: Action::Run,
                            why,
                            key: Some(key),
                        },
                        None,
                    )
                }
            }
        };
        steps.push(step);
        outputs.push(out);
    }
    Ok(steps)
}

/// The graph in Graphviz DOT: one box per node (name and kind), one edge per wire.
pub fn dot(graph: &Graph) -> String {
    let mut s =
        String::from("digraph recipe {\n  rankdir=LR;\n  node [shape=box, fontname=\"Helvetica\"];\n");
    for n in &graph.nodes {
        let _ = writeln!(s, "  \"{}\" [label=\"{}\\n{}\"];", n.name, n.name, n.kind.name);
    }
    for n in &graph.nodes {
        for w in &n.inputs {
            let up = &graph.nodes[w.node];
            let label = if w.output == up.kind.outputs[0].name {
                w.port.to_string()
            } else {
                format!("{}->{}", w.output, w.port)
            };
            let _ = writeln!(s, "  \"{}\" -> \"{}\" [label=\"{}\"];", up.name, n.name, label);
        }
    }
    s.push_str("}\n");
    s
}

fn default_json(d: &ParamDefault) -> serde_json::Value {
    match d {
        ParamDefault::Required => serde_json::Value::Null,
        ParamDefault::Int(v) => json!(v),
        ParamDefault::Float(v) => json!(v),
        ParamDefault::Bool(v) => json!(v),
        ParamDefault::Choice(v) => json!(v),
        ParamDefault::Length(l) => json!(l.to_string()),
        ParamDefault::Color([r, g, b]) => json!(format!("#{r:02x}{g:02x}{b:02x}")),
        ParamDefault::Empty => json!([]),
        ParamDefault::Auto => json!("auto"),
    }
}

fn type_json(t: &ParamType) -> serde_json::Value {
    match t {
        ParamType::Int { min, max } => json!({"type": "integer", "min": min, "max": max}),
        ParamType::Float { min, max } => json!({"type": "float", "min": min, "max": max}),
        ParamType::Turn { min, max, .. } => json!({"type": "angle", "min": min, "max": max}),
        ParamType::Length { min, max } => json!({"type": "length", "min": min, "max": max}),
        ParamType::Choice(c) => json!({"type": "choice", "choices": c}),
        other => json!({"type": other.name()}),
    }
}

/// A node kind as JSON: ports, parameters with types, ranges, defaults, units and docs.
pub fn kind_json(k: &NodeKind) -> serde_json::Value {
    let port = |p: &stylfab_nodes::api::PortSpec| json!({"name": p.name, "type": p.ty, "optional": p.optional, "doc": p.doc});
    json!({
        "kind": k.name,
        "version": k.version,
        "doc": k.doc,
        "inputs": k.inputs.iter().map(port).collect::<Vec<_>>(),
        "outputs": k.outputs.iter().map(port).collect::<Vec<_>>(),
        "params": k.params.iter().map(|p| {
            let mut v = type_json(&p.ty);
            v["name"] = json!(p.name);
            v["default"] = default_json(&p.default);
            v["required"] = json!(matches!(p.default, ParamDefault::Required));
            v["unit"] = json!(p.unit);
            v["doc"] = json!(p.doc);
            v
        }).collect::<Vec<_>>(),
    })
}

/// A node kind for people.
pub fn kind_text(k: &NodeKind) -> String {
    let mut s = format!("{} (version {}): {}\n", k.name, k.version, k.doc);
    s.push_str("  inputs:\n");
    if k.inputs.is_empty() {
        s.push_str("    (none)\n");
    }
    for p in k.inputs {
        let opt = if p.optional { ", optional" } else { "" };
        let _ = writeln!(s, "    {:<14} {}{opt}: {}", p.name, p.ty, p.doc);
    }
    s.push_str("  outputs:\n");
    for (i, p) in k.outputs.iter().enumerate() {
        let def = if i == 0 { ", default" } else { "" };
        let _ = writeln!(s, "    {:<14} {}{def}: {}", p.name, p.ty, p.doc);
    }
    s.push_str("  parameters:\n");
    if k.params.is_empty() {
        s.push_str("    (none)\n");
    }
    for p in k.params {
        let default = match default_json(&p.default) {
            serde_json::Value::Null => "required".to_string(),
            v => format!("default {v}"),
        };
        let range = match p.ty {
            ParamType::Int { min, max } => format!(" {min}..={max}"),
            ParamType::Float { min, max }
            | ParamType::Length { min, max }
            | ParamType::Turn { min, max, .. } => {
                format!(" {min}..={max}")
            }
            ParamType::Choice(c) => format!(" {}", c.join("|")),
            _ => String::new(),
        };
        let unit = if p.unit.is_empty() {
            String::new()
        } else {
            format!(" [{}]", p.unit)
        };
        let _ = writeln!(
            s,
            "    {:<14} {}{range}{unit}, {default}: {}",
            p.name,
            p.ty.name(),
            p.doc
        );
    }
    s
}

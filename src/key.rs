//! Cache keys: blake3 over a canonical encoding of what a node's output depends on.
//! The material is kept so `plan` can say which parameter, input or version changed.

use std::collections::BTreeMap;

use serde::Serialize;
use serde_json::{json, Value as Json};
use stylfab_nodes::api::{ParamValue, Params, PrintSize};

use crate::graph::Node;

/// Everything a node's output depends on.
#[derive(Clone, Debug, Serialize)]
pub struct KeyMaterial {
    pub kind: String,
    pub version: u32,
    /// Parameters after defaults; files by content hash.
    pub params: BTreeMap<String, Json>,
    /// Input port -> content hash of the value wired into it.
    pub inputs: BTreeMap<String, String>,
    /// The print size, for kinds that convert millimetres to pixels.
    pub print: Option<PrintSize>,
}

fn canonical_param(v: &ParamValue) -> Json {
    match v {
        ParamValue::Int(i) => json!(i),
        ParamValue::Float(f) => json!(f),
        ParamValue::Bool(b) => json!(b),
        ParamValue::Choice(s) => json!(s),
        ParamValue::Length(l) => json!({"value": l.value, "unit": l.unit}),
        ParamValue::Color([r, g, b]) => json!(format!("#{r:02x}{g:02x}{b:02x}")),
        ParamValue::File(f) => json!({"file": f.hash}),
        ParamValue::Names(n) => json!(n),
        ParamValue::ColorTable(t) => json!(t
            .iter()
            .map(|(k, [r, g, b])| (k.clone(), format!("#{r:02x}{g:02x}{b:02x}")))
            .collect::<BTreeMap<_, _>>()),
    }
}

/// The canonical form of a node's parameters. A file that names other files
/// (`ParamType::Files`) carries their hashes too, by relative path; a file naming none
/// keeps the plain `{"file": hash}` form, so keys of other files do not move.
pub fn canonical_params(params: &Params) -> BTreeMap<String, Json> {
    params
        .iter()
        .map(|(k, v)| {
            let mut json = canonical_param(v);
            let named: BTreeMap<&String, &str> = params
                .companions(k)
                .map(|(rel, f)| (rel, f.hash.as_str()))
                .collect();
            if !named.is_empty() {
                json["names"] = json!(named);
            }
            (k.clone(), json)
        })
        .collect()
}

impl KeyMaterial {
    pub fn new(node: &Node, inputs: BTreeMap<String, String>, print: Option<PrintSize>) -> Self {
        KeyMaterial {
            kind: node.kind.name.to_string(),
            version: node.kind.version,
            params: canonical_params(&node.params),
            inputs,
            print: if node.kind.uses_print_size() { print } else { None },
        }
    }

    pub fn to_json(&self) -> Json {
        serde_json::to_value(self).expect("key material serializes")
    }

    /// The cache key: blake3 of the domain tag and the canonical JSON, hex.
    pub fn key(&self) -> String {
        let mut h = blake3::Hasher::new();
        h.update(b"stylfab node key v1\0");
        h.update(&serde_json::to_vec(&self.to_json()).expect("json serializes"));
        h.finalize().to_hex().to_string()
    }
}

/// What differs between a node's previous key material and the current one, in words.
pub fn explain_change(old: &Json, new: &Json, input_sources: &BTreeMap<String, String>) -> Vec<String> {
    let mut why = Vec::new();
    if old["kind"] != new["kind"] {
        why.push(format!("kind changed from {} to {}", old["kind"], new["kind"]));
        return why;
    }
    if old["version"] != new["version"] {
        why.push(format!(
            "{} version {} -> {}",
            new["kind"].as_str().unwrap_or(""),
            old["version"],
            new["version"]
        ));
    }
    let empty = serde_json::Map::new();
    let (op, np) = (
        old["params"].as_object().unwrap_or(&empty),
        new["params"].as_object().unwrap_or(&empty),
    );
    for (k, v) in np {
        match op.get(k) {
            Some(o) if o == v => {}
            Some(o) if o.get("file").is_some() && o["file"] != v["file"] => {
                why.push(format!("file {k} changed"))
            }
            Some(o) if o.get("file").is_some() => {
                let (on, nn) = (
                    o["names"].as_object().unwrap_or(&empty),
                    v["names"].as_object().unwrap_or(&empty),
                );
                let mut moved: Vec<&str> = nn
                    .iter()
                    .filter(|(rel, h)| on.get(*rel) != Some(h))
                    .map(|(rel, _)| rel.as_str())
                    .collect();
                moved.extend(on.keys().filter(|rel| !nn.contains_key(*rel)).map(String::as_str));
                why.push(format!(
                    "a file that file {k} names changed ({})",
                    moved.join(", ")
                ));
            }
            Some(o) => why.push(format!("{k} {} -> {}", short(o), short(v))),
            None => why.push(format!("{k} = {} is new", short(v))),
        }
    }
    for k in op.keys().filter(|k| !np.contains_key(*k)) {
        why.push(format!("{k} was removed"));
    }
    let (oi, ni) = (
        old["inputs"].as_object().unwrap_or(&empty),
        new["inputs"].as_object().unwrap_or(&empty),
    );
    for (port, h) in ni {
        if oi.get(port) != Some(h) {
            let from = input_sources
                .get(port)
                .map_or(String::new(), |s| format!(" (from {s})"));
            why.push(format!("input {port} changed{from}"));
        }
    }
    if old["print"] != new["print"] {
        why.push("print size changed".to_string());
    }
    if why.is_empty() {
        why.push("no stored result".to_string());
    }
    why
}

fn short(v: &Json) -> String {
    match v {
        Json::Object(o) if o.contains_key("unit") => {
            format!(
                "{} {}",
                o["value"].as_f64().unwrap_or(f64::NAN),
                o["unit"].as_str().unwrap_or("")
            )
        }
        Json::Number(n) => n.as_f64().map_or(n.to_string(), |f| f.to_string()),
        other => other.to_string(),
    }
}

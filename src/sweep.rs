//! Parameter sweeps: one recipe run once per combination of parameter values, every variant
//! against the same store, so nodes whose keys several variants share run once. Writes
//! `sweep.csv`, `sweep.json` and a contact sheet (`contact.png`, `contact.html`).
//!
//! Axes come from a `[sweep]` table (`"node.param" = [values]`) in the recipe or any file it
//! extends (the nearest file wins per axis) and from `--set node.param=v1,v2` (which
//! replaces a `[sweep]` axis of the same name). Variants are the product of the axes, the
//! last axis varying fastest, or with `zip` their element-wise pairing.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Serialize;
use stylfab_nodes::api::{PortSpec, PortType, Value};
use stylfab_nodes::codec;

use crate::diag::Loc;
use crate::exec::{self, Status};
use crate::filehash::FileHasher;
use crate::graph::{self, Graph};
use crate::recipe::{Item, Override, Raw};
use crate::store::{write_atomic, Fetch, Store};

/// One swept parameter and its values, each written as TOML (as `--set` takes it).
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub node: String,
    pub key: String,
    pub values: Vec<String>,
}

impl Axis {
    /// `node.param`.
    pub fn name(&self) -> String {
        format!("{}.{}", self.node, self.key)
    }
}

impl std::str::FromStr for Axis {
    type Err = String;
    /// `node.param=v1,v2,...`; commas inside quotes or brackets do not split.
    fn from_str(s: &str) -> Result<Self, String> {
        let o: Override = s.parse()?;
        let values = split_list(&o.value)?;
        Ok(Axis {
            node: o.node,
            key: o.key,
            values,
        })
    }
}

/// Splits a comma-separated list of values, keeping commas inside `"..."`, `'...'` and
/// brackets; every value is trimmed and none may be empty.
pub fn split_list(s: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quote: Option<char> = None;
    let mut depth = 0usize;
    let mut escaped = false;
    for c in s.chars() {
        match quote {
            Some(q) => {
                cur.push(c);
                if escaped {
                    escaped = false;
                } else if c == '\\' && q == '"' {
                    escaped = true;
                } else if c == q {
                    quote = None;
                }
            }
            None => match c {
                '"' | '\'' => {
                    quote = Some(c);
                    cur.push(c);
                }
                '[' | '{' => {
                    depth += 1;
                    cur.push(c);
                }
                ']' | '}' => {
                    depth = depth.saturating_sub(1);
                    cur.push(c);
                }
                ',' if depth == 0 => out.push(std::mem::take(&mut cur)),
                _ => cur.push(c),
            },
        }
    }
    if quote.is_some() {
        return Err(format!("unclosed quote in {s:?}"));
    }
    out.push(cur);
    let out: Vec<String> = out.into_iter().map(|v| v.trim().to_string()).collect();
    if out.iter().any(String::is_empty) {
        return Err(format!("empty value in the list {s:?}"));
    }
    Ok(out)
}

/// A problem with what a sweep is told to show or measure, or with a `[sweep]` entry: named
/// by where it was written (`file:line:col: [sweep] key`) or by its command-line option.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{origin}: {message}")]
pub struct SweepError {
    pub origin: String,
    pub message: String,
}

impl SweepError {
    /// A problem with the `[sweep]` entry `key` written at `loc`.
    fn at(loc: &Loc, key: &str, message: impl Into<String>) -> SweepError {
        SweepError {
            origin: format!("{loc}: [sweep] {key}"),
            message: message.into(),
        }
    }

    /// A problem with the command-line option `option` (`--show`, `--measure`).
    fn option(option: &str, message: impl Into<String>) -> SweepError {
        SweepError {
            origin: option.to_string(),
            message: message.into(),
        }
    }
}

/// A Data output whose scalar fields a sweep tabulates: `node[.port][:path]`, where `path`
/// (keys joined by dots) picks a field inside the JSON, as `check.report:total`.
#[derive(Clone, Debug, PartialEq)]
pub struct Measure {
    pub node: String,
    /// The output; unset: the node's first Data output.
    pub port: Option<String>,
    /// The keys leading to the part measured; empty: the whole output.
    pub path: Vec<String>,
}

impl std::str::FromStr for Measure {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = |why: &str| format!("{s:?} is not node[.port][:path] ({why})");
        let (reference, path) = match s.split_once(':') {
            Some((r, p)) => (r, Some(p)),
            None => (s, None),
        };
        let (node, port) = match reference.split_once('.') {
            Some((n, p)) => (n, Some(p)),
            None => (reference, None),
        };
        if node.is_empty() || port.is_some_and(|p| p.is_empty() || p.contains('.')) {
            return Err(bad("a node name, then at most one output after a dot"));
        }
        let path: Vec<String> = match path {
            None => Vec::new(),
            Some(p) => p.split('.').map(str::to_string).collect(),
        };
        if path.iter().any(|k| k.is_empty() || k.contains(':')) {
            return Err(bad("the path after ':' is keys joined by dots"));
        }
        Ok(Measure {
            node: node.to_string(),
            port: port.map(str::to_string),
            path,
        })
    }
}

impl std::fmt::Display for Measure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.node)?;
        if let Some(p) = &self.port {
            write!(f, ".{p}")?;
        }
        if !self.path.is_empty() {
            write!(f, ":{}", self.path.join("."))?;
        }
        Ok(())
    }
}

/// What the `[sweep]` tables of a recipe and the files it extends say (key by key, the
/// nearest file wins): the axes, the picture the contact sheet shows and the Data outputs
/// measured, each of the last two with where it was written.
#[derive(Clone, Debug, Default)]
pub struct SweepTable {
    pub axes: Vec<Axis>,
    /// `show = "node[.port]"`.
    pub show: Option<(String, Loc)>,
    /// `measure = "node.port[:path]"` or a list of them (an empty list measures nothing).
    pub measure: Vec<(Measure, Loc)>,
}

/// The `[sweep]` keys that are not axes.
const SWEEP_KEYS: [&str; 2] = ["measure", "show"];

/// The `[sweep]` table of a recipe and the files it extends. A recipe that does not load is
/// left to the variants to report.
pub fn recipe_sweep(recipe: &Path) -> Result<SweepTable, SweepError> {
    let mut diags = Vec::new();
    let raw = crate::recipe::load(recipe, &[], &mut diags);
    let mut table = SweepTable::default();
    for (name, (loc, item)) in &raw.sweep {
        match name.as_str() {
            "show" => match &item.value {
                Raw::Str(s) => table.show = Some((s.clone(), loc.clone())),
                other => {
                    return Err(SweepError::at(
                        loc,
                        "show",
                        format!("must be \"node\" or \"node.port\", not {}", other.type_name()),
                    ))
                }
            },
            "measure" => {
                let one = |item: &Item| -> Result<(Measure, Loc), SweepError> {
                    match &item.value {
                        Raw::Str(s) => Ok((
                            s.parse().map_err(|e| SweepError::at(&item.loc, "measure", e))?,
                            item.loc.clone(),
                        )),
                        other => Err(SweepError::at(
                            &item.loc,
                            "measure",
                            format!(
                                "must be \"node.port[:path]\" or a list of them, not {}",
                                other.type_name()
                            ),
                        )),
                    }
                };
                table.measure = match &item.value {
                    Raw::Array(items) => items.iter().map(one).collect::<Result<_, _>>()?,
                    _ => vec![one(item)?],
                };
            }
            _ => {
                let Some((node, key)) = name
                    .split_once('.')
                    .filter(|(n, k)| !n.is_empty() && !k.is_empty())
                else {
                    let hint = crate::diag::did_you_mean(name, SWEEP_KEYS);
                    return Err(SweepError::at(
                        loc,
                        &format!("{name:?}"),
                        format!("neither show, measure nor an axis \"node.param\" = [values]{hint}"),
                    ));
                };
                let Raw::Array(values) = &item.value else {
                    return Err(SweepError::at(
                        loc,
                        &format!("{name:?}"),
                        "must be an array of values",
                    ));
                };
                if values.is_empty() {
                    return Err(SweepError::at(loc, &format!("{name:?}"), "has no values"));
                }
                table.axes.push(Axis {
                    node: node.to_string(),
                    key: key.to_string(),
                    values: values.iter().map(toml_text).collect(),
                });
            }
        }
    }
    Ok(table)
}

/// A recipe value written back as TOML (as `--set` takes it).
fn toml_text(item: &Item) -> String {
    match &item.value {
        Raw::Str(s) => toml::Value::String(s.clone()).to_string(),
        Raw::Int(i) => i.to_string(),
        Raw::Float(x) => toml::Value::Float(*x).to_string(),
        Raw::Bool(b) => b.to_string(),
        Raw::Datetime(d) => d.clone(),
        Raw::Array(items) => format!("[{}]", items.iter().map(toml_text).collect::<Vec<_>>().join(", ")),
        Raw::Table(t) => format!(
            "{{ {} }}",
            t.iter()
                .map(|(k, v)| format!("{} = {}", toml::Value::String(k.clone()), toml_text(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// `[sweep]` axes, then `--set` axes (replacing a `[sweep]` axis of the same name).
pub fn merge_axes(from_recipe: Vec<Axis>, from_cli: Vec<Axis>) -> Vec<Axis> {
    let mut axes = from_recipe;
    for a in from_cli {
        match axes.iter_mut().find(|b| b.name() == a.name()) {
            Some(b) => *b = a,
            None => axes.push(a),
        }
    }
    axes
}

/// The variants: per variant, one override per axis.
pub fn variants(axes: &[Axis], zip: bool) -> Result<Vec<Vec<Override>>, String> {
    let pick = |a: &Axis, i: usize| Override {
        node: a.node.clone(),
        key: a.key.clone(),
        value: a.values[i].clone(),
    };
    if zip {
        let lens: Vec<usize> = axes.iter().map(|a| a.values.len()).filter(|&n| n > 1).collect();
        let n = lens.first().copied().unwrap_or(1);
        if lens.iter().any(|&l| l != n) {
            let sizes: Vec<String> = axes
                .iter()
                .map(|a| format!("{} has {}", a.name(), a.values.len()))
                .collect();
            return Err(format!(
                "--zip needs lists of the same length (or a single value): {}",
                sizes.join(", ")
            ));
        }
        return Ok((0..n)
            .map(|i| {
                axes.iter()
                    .map(|a| pick(a, if a.values.len() == 1 { 0 } else { i }))
                    .collect()
            })
            .collect());
    }
    let mut out: Vec<Vec<Override>> = vec![Vec::new()];
    for a in axes {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                (0..a.values.len()).map(move |i| {
                    let mut v = prefix.clone();
                    v.push(pick(a, i));
                    v
                })
            })
            .collect();
    }
    Ok(out)
}

/// `--shard I/N`: this process runs the variants whose index % N == I - 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub fn includes(&self, variant: usize) -> bool {
        variant % self.count == self.index - 1
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("{s:?} is not a shard I/N with 1 <= I <= N");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || count == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// How a sweep goes.
#[derive(Clone, Debug, Default)]
pub struct Options {
    pub zip: bool,
    pub shard: Option<Shard>,
    pub jobs: Option<usize>,
    /// `--show`: `node[.port]` shown in the contact sheet, over the recipe's `[sweep] show`.
    pub show: Option<String>,
    /// `--measure`: the Data outputs tabulated, in place of the recipe's `[sweep] measure`.
    pub measure: Vec<Measure>,
    /// The recipe's `[sweep]` show and measure.
    pub table: SweepTable,
}

/// What happened to one variant.
#[derive(Clone, Debug, Serialize)]
pub struct VariantRun {
    pub index: usize,
    /// `node.param` -> value, in axis order.
    pub params: Vec<(String, String)>,
    /// `ok`, `failed` (a node failed or was skipped) or `invalid` (the recipe did not validate).
    pub status: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    pub ms: f64,
    pub ran: usize,
    pub cached: usize,
    pub failed: usize,
    pub skipped: usize,
    /// The nodes that ran in this variant.
    pub ran_nodes: Vec<String>,
    /// Node -> port -> content hash.
    pub outputs: BTreeMap<String, BTreeMap<String, String>>,
    /// The contact sheet cell's picture, relative to the sweep folder.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub image: Option<String>,
    /// The measured fields: column name -> number or boolean (none for an output not made).
    pub measures: BTreeMap<String, serde_json::Value>,
    /// Measured outputs whose fields could not be read.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// The outcome of a sweep.
#[derive(Debug, Serialize)]
pub struct SweepResult {
    pub recipe: String,
    pub axes: Vec<String>,
    /// All variants, before sharding.
    pub total_variants: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shard: Option<String>,
    /// `node.port` in the contact sheet.
    pub show: Option<String>,
    /// The outputs measured, `node.port[:path]`.
    pub measure: Vec<String>,
    /// The measured columns in `sweep.csv` order: per measured output (in the order
    /// given) its fields, sorted by name.
    pub columns: Vec<String>,
    pub total_ms: f64,
    pub variants: Vec<VariantRun>,
}

impl VariantRun {
    /// Variant `index` with its `params`, `ok` and nothing run yet.
    fn new(index: usize, params: Vec<(String, String)>) -> VariantRun {
        VariantRun {
            index,
            params,
            status: "ok",
            error: None,
            ms: 0.0,
            ran: 0,
            cached: 0,
            failed: 0,
            skipped: 0,
            ran_nodes: Vec::new(),
            outputs: BTreeMap::new(),
            image: None,
            measures: BTreeMap::new(),
            warnings: Vec::new(),
        }
    }
}

impl SweepResult {
    /// Exit code: 0 all ok, 1 a node failed, 2 a variant was invalid.
    pub fn exit_code(&self) -> u8 {
        if self.variants.iter().any(|v| v.status == "invalid") {
            2
        } else if self.variants.iter().any(|v| v.status == "failed") {
            1
        } else {
            0
        }
    }
}

fn is_raster(t: PortType) -> bool {
    matches!(
        t,
        PortType::Image | PortType::Map | PortType::Mask | PortType::Labels
    )
}

/// The node and port a contact sheet shows: `--show`, else the recipe's `[sweep] show`
/// (`node` or `node.port`, raster), else the last node in order with a raster output, its
/// first such output.
pub fn pick_show(
    graph: &Graph,
    cli: Option<&str>,
    recipe: Option<&(String, Loc)>,
) -> Result<Option<(String, String)>, SweepError> {
    let (show, origin) = match (cli, recipe) {
        (Some(s), _) => (s, SweepError::option("--show", "")),
        (None, Some((s, loc))) => (s.as_str(), SweepError::at(loc, "show", "")),
        (None, None) => {
            return Ok(graph.nodes.iter().rev().find_map(|n| {
                let spec = n.kind.outputs.iter().find(|s| is_raster(s.ty))?;
                Some((n.name.clone(), spec.name.to_string()))
            }))
        }
    };
    let fail = |message: String| SweepError {
        message,
        ..origin.clone()
    };
    let (name, port) = match show.split_once('.') {
        Some((n, p)) => (n, Some(p)),
        None => (show, None),
    };
    let node = find_node(graph, name).map_err(fail)?;
    let spec = match port {
        Some(p) => find_output(node, p).map_err(fail)?,
        None => node
            .kind
            .outputs
            .iter()
            .find(|s| is_raster(s.ty))
            .ok_or_else(|| fail(format!("node {name:?} has no image, map, mask or label output")))?,
    };
    if !is_raster(spec.ty) {
        return Err(fail(format!(
            "{name}.{} is {}, not an image, map, mask or label map",
            spec.name, spec.ty
        )));
    }
    Ok(Some((node.name.clone(), spec.name.to_string())))
}

fn find_node<'g>(graph: &'g Graph, name: &str) -> Result<&'g graph::Node, String> {
    graph.index(name).map(|i| &graph.nodes[i]).ok_or_else(|| {
        let hint = crate::diag::did_you_mean(name, graph.nodes.iter().map(|n| n.name.as_str()));
        format!("no node named {name:?}{hint}")
    })
}

fn find_output<'n>(node: &'n graph::Node, port: &str) -> Result<&'n PortSpec, String> {
    node.kind.outputs.iter().find(|s| s.name == port).ok_or_else(|| {
        let names: Vec<&str> = node.kind.outputs.iter().map(|s| s.name).collect();
        format!(
            "node {:?} has no output {port:?}; its outputs are {}",
            node.name,
            names.join(", ")
        )
    })
}

/// A measured output found in the graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    pub node: String,
    pub port: String,
    pub path: Vec<String>,
}

impl std::fmt::Display for Measured {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}", self.node, self.port)?;
        if !self.path.is_empty() {
            write!(f, ":{}", self.path.join("."))?;
        }
        Ok(())
    }
}

impl Measured {
    /// The name its columns start with: `node.port`, then the path's keys.
    pub fn prefix(&self) -> String {
        let mut p = format!("{}.{}", self.node, self.port);
        for k in &self.path {
            p.push('.');
            p.push_str(k);
        }
        p
    }
}

/// The outputs measured: `--measure` (if given, in place of the recipe's), else the
/// recipe's `[sweep] measure`; each a Data output of a node in the graph.
pub fn pick_measures(
    graph: &Graph,
    cli: &[Measure],
    recipe: &[(Measure, Loc)],
) -> Result<Vec<Measured>, SweepError> {
    let written: Vec<(&Measure, SweepError)> = if cli.is_empty() {
        recipe
            .iter()
            .map(|(m, loc)| (m, SweepError::at(loc, "measure", "")))
            .collect()
    } else {
        cli.iter()
            .map(|m| (m, SweepError::option("--measure", "")))
            .collect()
    };
    let mut out = Vec::new();
    for (m, origin) in written {
        let fail = |message: String| SweepError {
            message,
            ..origin.clone()
        };
        let node = find_node(graph, &m.node).map_err(fail)?;
        let spec = match &m.port {
            Some(p) => find_output(node, p).map_err(fail)?,
            None => node
                .kind
                .outputs
                .iter()
                .find(|s| s.ty == PortType::Data)
                .ok_or_else(|| fail(format!("node {:?} has no data output", m.node)))?,
        };
        if spec.ty != PortType::Data {
            return Err(fail(format!(
                "{}.{} is {}, not data: only a data output has fields to measure",
                m.node, spec.name, spec.ty
            )));
        }
        out.push(Measured {
            node: node.name.clone(),
            port: spec.name.to_string(),
            path: m.path.clone(),
        });
    }
    Ok(out)
}

/// The numeric and boolean leaves of `value` under the name `prefix`, nested objects'
/// keys joined by dots, sorted by name; strings, nulls and arrays are left out.
pub fn flatten(prefix: &str, value: &serde_json::Value) -> BTreeMap<String, serde_json::Value> {
    fn walk(name: String, v: &serde_json::Value, out: &mut BTreeMap<String, serde_json::Value>) {
        match v {
            serde_json::Value::Number(_) | serde_json::Value::Bool(_) => {
                out.insert(name, v.clone());
            }
            serde_json::Value::Object(o) => {
                for (k, x) in o {
                    walk(format!("{name}.{k}"), x, out);
                }
            }
            serde_json::Value::Null | serde_json::Value::String(_) | serde_json::Value::Array(_) => {}
        }
    }
    let mut out = BTreeMap::new();
    walk(prefix.to_string(), value, &mut out);
    out
}

/// A measured output's fields in one variant (nothing when the output was not made), or
/// why they could not be read.
fn measure_variant(
    store: &Store,
    outputs: &BTreeMap<String, BTreeMap<String, String>>,
    m: &Measured,
) -> Result<BTreeMap<String, serde_json::Value>, String> {
    let Some(hash) = outputs.get(&m.node).and_then(|o| o.get(&m.port)) else {
        return Ok(BTreeMap::new());
    };
    let name = format!("{}.{}", m.node, m.port);
    let bytes = match store.get_object(hash) {
        Ok(Fetch::Found(bytes)) => bytes,
        _ => return Err(format!("{name}: its stored value cannot be read")),
    };
    let json = match codec::decode(&bytes) {
        Ok(Value::Data(json)) => json,
        _ => return Err(format!("{name}: its stored value is not data")),
    };
    let mut at = &json;
    for (i, key) in m.path.iter().enumerate() {
        at = at.get(key).ok_or_else(|| {
            let whole = std::iter::once(name.clone())
                .chain(m.path[..i].iter().cloned())
                .collect::<Vec<_>>()
                .join(".");
            format!(
                "measure {name}:{}: {whole} has no field {key:?}",
                m.path.join(".")
            )
        })?;
    }
    Ok(flatten(&m.prefix(), at))
}

/// A stored raster output as 8-bit RGB, as `--out` would write it.
fn stored_rgb(store: &Store, hash: &str) -> Option<image::RgbImage> {
    let Ok(Fetch::Found(bytes)) = store.get_object(hash) else {
        return None;
    };
    let value = codec::decode(&bytes).ok()?;
    let png = crate::export::encode_file(&value);
    let rgba = image::load_from_memory(&png).ok()?.to_rgba8();
    // flatten any alpha onto white paper
    Some(image::RgbImage::from_fn(rgba.width(), rgba.height(), |x, y| {
        let p = rgba.get_pixel(x, y).0;
        let a = p[3] as u32;
        let mix = |c: u8| ((c as u32 * a + 255 * (255 - a) + 127) / 255) as u8;
        image::Rgb([mix(p[0]), mix(p[1]), mix(p[2])])
    }))
}

/// Runs a sweep: every variant of `axes` (this shard's) in index order against `store`,
/// then writes `sweep.csv`, `sweep.json`, `contact.png`, `contact.html` and `contact/` to `out`.
pub fn run(
    recipe: &Path,
    base: &[Override],
    axes: &[Axis],
    opts: &Options,
    store: &Store,
    out: &Path,
) -> anyhow::Result<SweepResult> {
    let start = std::time::Instant::now();
    let all = variants(axes, opts.zip).map_err(anyhow::Error::msg)?;
    let hasher = FileHasher::new(Some(store.memo_dir()));
    let exec_opts = exec::Options {
        jobs: opts.jobs,
        ..Default::default()
    };
    let mut show: Option<Option<(String, String)>> = None;
    let mut measured: Option<Vec<Measured>> = None;
    // per measured output, the columns it gave in any variant
    let mut columns: Vec<std::collections::BTreeSet<String>> = Vec::new();
    let mut runs = Vec::new();
    let mut images: Vec<Option<image::RgbImage>> = Vec::new();
    for (index, overrides) in all.iter().enumerate() {
        if opts.shard.is_some_and(|s| !s.includes(index)) {
            continue;
        }
        let params: Vec<(String, String)> = overrides
            .iter()
            .map(|o| (format!("{}.{}", o.node, o.key), o.value.clone()))
            .collect();
        let mut set = base.to_vec();
        set.extend(overrides.iter().cloned());
        let mut v = VariantRun::new(index, params);
        let graph = match graph::load(recipe, &set, &hasher) {
            Ok(g) => g,
            Err(d) => {
                v.status = "invalid";
                v.error = Some(d.to_string());
                runs.push(v);
                images.push(None);
                continue;
            }
        };
        if show.is_none() {
            show = Some(pick_show(&graph, opts.show.as_deref(), opts.table.show.as_ref())?);
        }
        if measured.is_none() {
            let m = pick_measures(&graph, &opts.measure, &opts.table.measure)?;
            columns = vec![Default::default(); m.len()];
            measured = Some(m);
        }
        let result = exec::run(&graph, store, &exec_opts, None)?;
        v.ms = result.total_ms;
        v.ran = result.count(Status::Ran);
        v.cached = result.count(Status::Cached);
        v.failed = result.count(Status::Failed);
        v.skipped = result.count(Status::Skipped);
        if result.failed() {
            v.status = "failed";
            v.error = result
                .nodes
                .iter()
                .find(|n| n.status == Status::Failed)
                .map(|n| format!("node {:?} failed: {}", n.name, n.error.as_deref().unwrap_or("")));
        }
        for n in &result.nodes {
            if n.status == Status::Ran {
                v.ran_nodes.push(n.name.clone());
            }
            v.outputs.insert(n.name.clone(), n.outputs.clone());
        }
        for (m, cols) in measured.iter().flatten().zip(&mut columns) {
            match measure_variant(store, &v.outputs, m) {
                Ok(fields) => {
                    cols.extend(fields.keys().cloned());
                    v.measures.extend(fields);
                }
                Err(e) => v.warnings.push(e),
            }
        }
        let picture = show
            .as_ref()
            .and_then(|s| s.as_ref())
            .and_then(|(node, port)| v.outputs.get(node)?.get(port))
            .and_then(|hash| stored_rgb(store, hash));
        if picture.is_some() {
            v.image = Some(format!("contact/{index}.png"));
        }
        images.push(picture);
        runs.push(v);
    }
    let result = SweepResult {
        recipe: recipe.display().to_string(),
        axes: axes.iter().map(Axis::name).collect(),
        total_variants: all.len(),
        shard: opts.shard.map(|s| format!("{}/{}", s.index, s.count)),
        show: show.flatten().map(|(n, p)| format!("{n}.{p}")),
        measure: measured.iter().flatten().map(Measured::to_string).collect(),
        columns: {
            let mut all: Vec<String> = Vec::new();
            for c in columns.into_iter().flatten() {
                if !all.contains(&c) {
                    all.push(c);
                }
            }
            all
        },
        total_ms: start.elapsed().as_secs_f64() * 1000.0,
        variants: runs,
    };
    write_results(out, &result, &images)?;
    Ok(result)
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `sweep.csv`: one row per variant; columns index, the axes, status, ms, ran, cached,
/// failed, skipped, error, the measured fields ([`SweepResult::columns`], empty where the
/// output was not made), then one `node.port` column per output with its content hash.
pub fn csv(result: &SweepResult) -> String {
    let mut ports: Vec<String> = Vec::new();
    for v in &result.variants {
        for (node, outs) in &v.outputs {
            for port in outs.keys() {
                let col = format!("{node}.{port}");
                if !ports.contains(&col) {
                    ports.push(col);
                }
            }
        }
    }
    let mut header = vec!["index".to_string()];
    header.extend(result.axes.iter().cloned());
    header.extend(
        ["status", "ms", "ran", "cached", "failed", "skipped", "error"]
            .iter()
            .map(|s| s.to_string()),
    );
    header.extend(result.columns.iter().cloned());
    header.extend(ports.iter().cloned());
    let mut text = header.iter().map(|h| csv_field(h)).collect::<Vec<_>>().join(",");
    text.push('\n');
    for v in &result.variants {
        let mut row = vec![v.index.to_string()];
        for a in &result.axes {
            row.push(
                v.params
                    .iter()
                    .find(|(k, _)| k == a)
                    .map(|(_, x)| x.clone())
                    .unwrap_or_default(),
            );
        }
        row.push(v.status.to_string());
        row.push(format!("{:.1}", v.ms));
        for n in [v.ran, v.cached, v.failed, v.skipped] {
            row.push(n.to_string());
        }
        row.push(v.error.clone().unwrap_or_default());
        for col in &result.columns {
            row.push(v.measures.get(col).map(scalar_text).unwrap_or_default());
        }
        for col in &ports {
            let (node, port) = col.split_once('.').unwrap_or((col, ""));
            row.push(
                v.outputs
                    .get(node)
                    .and_then(|o| o.get(port))
                    .cloned()
                    .unwrap_or_default(),
            );
        }
        text.push_str(&row.iter().map(|f| csv_field(f)).collect::<Vec<_>>().join(","));
        text.push('\n');
    }
    text
}

/// A measured number or boolean as a table cell: JSON's own spelling.
fn scalar_text(v: &serde_json::Value) -> String {
    v.to_string()
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn label(v: &VariantRun) -> String {
    let params: Vec<String> = v.params.iter().map(|(k, x)| format!("{k}={x}")).collect();
    format!("#{} {}", v.index, params.join(" "))
}

/// Cells of the contact sheet: at most this wide, in pixels.
const CELL_MAX: u32 = 320;
const GAP: u32 = 8;

/// A 3x5 pixel font (upper case, digits and the punctuation of parameter values), one row
/// of three bits per entry, the left pixel the high bit; drawn at [`FONT_SCALE`].
const FONT: [(char, [u8; 5]); 52] = [
    ('0', [7, 5, 5, 5, 7]),
    ('1', [2, 6, 2, 2, 7]),
    ('2', [7, 1, 7, 4, 7]),
    ('3', [7, 1, 7, 1, 7]),
    ('4', [5, 5, 7, 1, 1]),
    ('5', [7, 4, 7, 1, 7]),
    ('6', [7, 4, 7, 5, 7]),
    ('7', [7, 1, 1, 1, 1]),
    ('8', [7, 5, 7, 5, 7]),
    ('9', [7, 5, 7, 1, 7]),
    ('A', [2, 5, 7, 5, 5]),
    ('B', [6, 5, 6, 5, 6]),
    ('C', [3, 4, 4, 4, 3]),
    ('D', [6, 5, 5, 5, 6]),
    ('E', [7, 4, 6, 4, 7]),
    ('F', [7, 4, 6, 4, 4]),
    ('G', [3, 4, 5, 5, 3]),
    ('H', [5, 5, 7, 5, 5]),
    ('I', [7, 2, 2, 2, 7]),
    ('J', [1, 1, 1, 5, 2]),
    ('K', [5, 5, 6, 5, 5]),
    ('L', [4, 4, 4, 4, 7]),
    ('M', [5, 7, 7, 5, 5]),
    ('N', [6, 5, 5, 5, 5]),
    ('O', [2, 5, 5, 5, 2]),
    ('P', [6, 5, 6, 4, 4]),
    ('Q', [2, 5, 5, 6, 3]),
    ('R', [6, 5, 6, 5, 5]),
    ('S', [3, 4, 2, 1, 6]),
    ('T', [7, 2, 2, 2, 2]),
    ('U', [5, 5, 5, 5, 7]),
    ('V', [5, 5, 5, 5, 2]),
    ('W', [5, 5, 7, 7, 5]),
    ('X', [5, 5, 2, 5, 5]),
    ('Y', [5, 5, 2, 2, 2]),
    ('Z', [7, 1, 2, 4, 7]),
    ('.', [0, 0, 0, 0, 2]),
    (',', [0, 0, 0, 2, 4]),
    ('=', [0, 7, 0, 7, 0]),
    ('-', [0, 0, 7, 0, 0]),
    ('_', [0, 0, 0, 0, 7]),
    ('"', [5, 5, 0, 0, 0]),
    ('\'', [2, 2, 0, 0, 0]),
    ('#', [5, 7, 5, 7, 5]),
    (':', [0, 2, 0, 2, 0]),
    ('/', [1, 1, 2, 4, 4]),
    ('[', [6, 4, 4, 4, 6]),
    (']', [3, 1, 1, 1, 3]),
    ('(', [2, 4, 4, 4, 2]),
    (')', [2, 1, 1, 1, 2]),
    ('+', [0, 2, 7, 2, 0]),
    ('?', [7, 1, 2, 0, 2]),
];
const FONT_SCALE: u32 = 2;
/// Pixels per character and per line, spacing included.
const CHAR_W: u32 = 4 * FONT_SCALE;
const LINE_H: u32 = 6 * FONT_SCALE;

fn glyph(c: char) -> [u8; 5] {
    if c == ' ' {
        return [0; 5];
    }
    let c = c.to_ascii_uppercase();
    FONT.iter()
        .find(|(g, _)| *g == c)
        .or_else(|| FONT.iter().find(|(g, _)| *g == '?'))
        .map(|(_, rows)| *rows)
        .unwrap_or([0; 5])
}

/// Draws one line of text with its top left at (x, y), clipped to the image.
fn draw_text(img: &mut image::RgbImage, x: u32, y: u32, text: &str) {
    for (i, c) in text.chars().enumerate() {
        let rows = glyph(c);
        for (r, bits) in rows.iter().enumerate() {
            for col in 0..3u32 {
                if bits & (4 >> col) == 0 {
                    continue;
                }
                for dy in 0..FONT_SCALE {
                    for dx in 0..FONT_SCALE {
                        let px = x + i as u32 * CHAR_W + col * FONT_SCALE + dx;
                        let py = y + r as u32 * FONT_SCALE + dy;
                        if px < img.width() && py < img.height() {
                            img.put_pixel(px, py, image::Rgb([0, 0, 0]));
                        }
                    }
                }
            }
        }
    }
}

/// A cell's caption: `variant <index>` and one `node.param=value` per line, cut to `width` pixels.
fn caption_lines(v: &VariantRun, width: u32) -> Vec<String> {
    let max = (width / CHAR_W).max(1) as usize;
    let mut head = format!("variant {}", v.index);
    if v.status != "ok" {
        head = format!("{head} {}", v.status);
    }
    let mut lines = vec![head];
    lines.extend(v.params.iter().map(|(k, x)| format!("{k}={x}")));
    lines
        .into_iter()
        .map(|l| {
            if l.chars().count() > max {
                let cut: String = l.chars().take(max.saturating_sub(1)).collect();
                format!("{cut}-")
            } else {
                l
            }
        })
        .collect()
}

/// The contact sheet: the cells in variant order, row by row, on white, each captioned with
/// its index and parameters; variants without a picture keep only their caption.
fn contact_png(variants: &[VariantRun], images: &[Option<image::RgbImage>]) -> Option<image::RgbImage> {
    let first = images.iter().flatten().next()?;
    let cw = first.width().min(CELL_MAX);
    let ch = ((first.height() as u64 * cw as u64) / first.width().max(1) as u64).max(1) as u32;
    let captions: Vec<Vec<String>> = variants.iter().map(|v| caption_lines(v, cw)).collect();
    let lines = captions.iter().map(Vec::len).max().unwrap_or(0) as u32;
    let band = lines * LINE_H + FONT_SCALE;
    let cols = (images.len() as f64).sqrt().ceil().max(1.0) as u32;
    let rows = (images.len() as u32).div_ceil(cols);
    let mut sheet = image::RgbImage::from_pixel(
        cols * (cw + GAP) + GAP,
        rows * (ch + band + GAP) + GAP,
        image::Rgb([255, 255, 255]),
    );
    for (i, (img, caption)) in images.iter().zip(&captions).enumerate() {
        let (c, r) = (i as u32 % cols, i as u32 / cols);
        let (x0, y0) = (GAP + c * (cw + GAP), GAP + r * (ch + band + GAP));
        for (l, line) in caption.iter().enumerate() {
            draw_text(&mut sheet, x0, y0 + ch + FONT_SCALE + l as u32 * LINE_H, line);
        }
        let Some(img) = img else { continue };
        // fit inside the cell, keeping the aspect ratio
        let s = (cw as f64 / img.width() as f64).min(ch as f64 / img.height() as f64);
        let w = ((img.width() as f64 * s).round() as u32).clamp(1, cw);
        let h = ((img.height() as f64 * s).round() as u32).clamp(1, ch);
        let thumb = image::imageops::resize(img, w, h, image::imageops::FilterType::Triangle);
        image::imageops::replace(&mut sheet, &thumb, x0 as i64, y0 as i64);
    }
    Some(sheet)
}

fn contact_html(result: &SweepResult) -> String {
    let mut h = String::new();
    let title = format!("sweep of {}", result.recipe);
    let _ = write!(
        h,
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>{}</title>\n<style>\
         body{{font-family:sans-serif;margin:1em}}.grid{{display:flex;flex-wrap:wrap;gap:8px}}\
         figure{{margin:0;width:320px}}img{{max-width:320px;display:block;border:1px solid #ccc}}\
         figcaption{{font-size:12px;font-family:monospace}}.failed,.invalid{{color:#b00}}</style>\
         </head><body>\n<h1>{}</h1>\n<p>{} variant(s){}; showing {}. contact.png holds the same \
         cells row by row.</p>\n<div class=\"grid\">\n",
        escape(&title),
        escape(&title),
        result.variants.len(),
        result
            .shard
            .as_ref()
            .map(|s| format!(" (shard {s} of {})", result.total_variants))
            .unwrap_or_default(),
        escape(result.show.as_deref().unwrap_or("nothing")),
    );
    for v in &result.variants {
        let _ = write!(h, "<figure>");
        if let Some(img) = &v.image {
            let _ = write!(h, "<a href=\"{0}\"><img src=\"{0}\" alt=\"\"></a>", escape(img));
        }
        let _ = writeln!(
            h,
            "<figcaption class=\"{}\">{} &mdash; {}, {} ran, {} cached, {:.0} ms{}{}</figcaption></figure>",
            v.status,
            escape(&label(v)),
            v.status,
            v.ran,
            v.cached,
            v.ms,
            v.error
                .as_ref()
                .map(|e| format!("<br>{}", escape(e)))
                .unwrap_or_default(),
            result
                .columns
                .iter()
                .filter_map(|c| Some(format!(
                    "<br>{}={}",
                    escape(c),
                    escape(&scalar_text(v.measures.get(c)?))
                )))
                .collect::<String>()
        );
    }
    h.push_str("</div>\n</body></html>\n");
    h
}

fn write_results(out: &Path, result: &SweepResult, images: &[Option<image::RgbImage>]) -> anyhow::Result<()> {
    use anyhow::Context as _;
    let put = |name: &str, bytes: &[u8]| -> anyhow::Result<PathBuf> {
        let path = out.join(name);
        write_atomic(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
        Ok(path)
    };
    put("sweep.csv", csv(result).as_bytes())?;
    put("sweep.json", serde_json::to_string_pretty(result)?.as_bytes())?;
    let png = |img: &image::RgbImage| -> anyhow::Result<Vec<u8>> {
        let mut buf = std::io::Cursor::new(Vec::new());
        img.write_to(&mut buf, image::ImageFormat::Png)?;
        Ok(buf.into_inner())
    };
    for (v, img) in result.variants.iter().zip(images) {
        if let (Some(name), Some(img)) = (&v.image, img) {
            put(name, &png(img)?)?;
        }
    }
    if let Some(sheet) = contact_png(&result.variants, images) {
        put("contact.png", &png(&sheet)?)?;
    }
    put("contact.html", contact_html(result).as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(s: &str) -> Axis {
        s.parse().unwrap()
    }

    #[test]
    fn lists_split_outside_quotes_and_brackets() {
        assert_eq!(split_list("3, 4,5").unwrap(), vec!["3", "4", "5"]);
        assert_eq!(
            split_list(r#""3 px","a,b""#).unwrap(),
            vec![r#""3 px""#, r#""a,b""#]
        );
        assert_eq!(split_list("[1,2],'x,y'").unwrap(), vec!["[1,2]", "'x,y'"]);
        assert!(split_list("1,,2").is_err());
        assert!(split_list("\"open").is_err());
        assert_eq!(axis("a.b=1").values, vec!["1"]);
    }

    #[test]
    fn product_varies_the_last_axis_fastest_and_zip_pairs() {
        let axes = [axis("a.x=1,2"), axis("b.y=p,q,r")];
        let v = variants(&axes, false).unwrap();
        assert_eq!(v.len(), 6);
        let flat: Vec<String> = v[1].iter().map(|o| o.value.clone()).collect();
        assert_eq!(flat, vec!["1", "q"]);
        assert!(variants(&axes, true).unwrap_err().contains("same length"));
        let zipped = variants(&[axis("a.x=1,2,3"), axis("b.y=p,q,r"), axis("c.z=9")], true).unwrap();
        assert_eq!(zipped.len(), 3);
        assert_eq!(zipped[2][1].value, "r");
        assert_eq!(zipped[2][2].value, "9", "a single value applies to every variant");
        assert_eq!(variants(&[], false).unwrap().len(), 1);
    }

    #[test]
    fn shards_partition_the_variants() {
        let shards: Vec<Shard> = ["1/3", "2/3", "3/3"].iter().map(|s| s.parse().unwrap()).collect();
        for i in 0..10 {
            assert_eq!(shards.iter().filter(|s| s.includes(i)).count(), 1);
        }
        for bad in ["0/2", "3/2", "1", "a/b", "1/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn every_caption_character_has_a_glyph_and_text_draws() {
        for c in "#0123456789 abcdefghijklmnopqrstuvwxyz.,=-_\"':/[]()+".chars() {
            assert!(c == ' ' || glyph(c) != [0; 5], "{c:?}");
        }
        assert_eq!(glyph('~'), glyph('?'));
        let mut img = image::RgbImage::from_pixel(40, 12, image::Rgb([255, 255, 255]));
        draw_text(&mut img, 0, 0, "1=");
        let black = |x: u32, y: u32| img.get_pixel(x, y).0 == [0, 0, 0];
        // '1' is 010 on top: its middle column, scaled by 2
        assert!(!black(0, 0) && black(2, 0) && black(3, 1) && !black(4, 0));
        // '=' starts at x = 8 with an empty top row and a full second row
        assert!(!black(8, 0) && black(8, 2) && black(13, 3) && !black(14, 2));
    }

    #[test]
    fn captions_are_cut_to_the_cell() {
        let v = VariantRun::new(
            7,
            vec![("a.b".into(), "0.5".into()), ("long.name".into(), "x".repeat(80))],
        );
        let lines = caption_lines(&v, 80);
        assert_eq!(lines[0], "variant 7");
        assert_eq!(lines[1], "a.b=0.5");
        assert_eq!(lines[2].chars().count(), 10);
        assert!(lines[2].ends_with('-'));
    }

    #[test]
    fn measures_parse_and_print_back() {
        let m: Measure = "check.report:total".parse().unwrap();
        assert_eq!(
            m,
            Measure {
                node: "check".into(),
                port: Some("report".into()),
                path: vec!["total".into()],
            }
        );
        for s in ["check", "check.report", "check.report:total.sub", "a-b.c_d:x y"] {
            assert_eq!(s.parse::<Measure>().unwrap().to_string(), s);
        }
        for bad in [
            "",
            ".report",
            "check.",
            "a.b.c",
            "check.report:",
            "check.report:total..x",
            "a:b:c",
        ] {
            assert!(bad.parse::<Measure>().is_err(), "{bad:?}");
        }
    }

    #[test]
    fn flattening_keeps_numbers_and_booleans_under_dotted_names() {
        let report = serde_json::json!({
            "total": {"ssim": 0.91, "blotches": 3, "pass": false, "worst": null, "nested": {"de": 2.5}},
            "notes": ["a", "b"],
            "kind": "text",
            "blocks": [{"pieces": 1}],
            "pass": true,
        });
        let flat = flatten("check.report", &report);
        let names: Vec<&str> = flat.keys().map(String::as_str).collect();
        assert_eq!(
            names,
            vec![
                "check.report.pass",
                "check.report.total.blotches",
                "check.report.total.nested.de",
                "check.report.total.pass",
                "check.report.total.ssim",
            ]
        );
        assert_eq!(scalar_text(&flat["check.report.total.ssim"]), "0.91");
        assert_eq!(scalar_text(&flat["check.report.total.blotches"]), "3");
        assert_eq!(scalar_text(&flat["check.report.total.pass"]), "false");
        let m = Measured {
            node: "check".into(),
            port: "report".into(),
            path: vec!["total".into()],
        };
        assert_eq!(m.prefix(), "check.report.total");
        assert_eq!(flatten(&m.prefix(), &report["total"]).len(), 4);
        // a path to a number is one column
        assert_eq!(
            flatten("a.b.x", &serde_json::json!(7)).keys().collect::<Vec<_>>(),
            ["a.b.x"]
        );
    }

    #[test]
    fn measured_columns_sit_after_the_error_and_are_empty_where_missing() {
        let mut ok = VariantRun::new(0, vec![("p.k".into(), "3".into())]);
        ok.measures = flatten(
            "p.palette",
            &serde_json::json!({"iterations": 4, "converged": true}),
        );
        let mut failed = VariantRun::new(1, vec![("p.k".into(), "4".into())]);
        failed.status = "failed";
        let result = SweepResult {
            recipe: "r.toml".into(),
            axes: vec!["p.k".into()],
            total_variants: 2,
            shard: None,
            show: None,
            measure: vec!["p.palette".into()],
            columns: vec!["p.palette.iterations".into(), "p.palette.converged".into()],
            total_ms: 0.0,
            variants: vec![ok, failed],
        };
        let text = csv(&result);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "index,p.k,status,ms,ran,cached,failed,skipped,error,p.palette.iterations,p.palette.converged"
        );
        assert_eq!(lines[1], "0,3,ok,0.0,0,0,0,0,,4,true");
        assert_eq!(lines[2], "1,4,failed,0.0,0,0,0,0,,,");
    }

    #[test]
    fn csv_quotes_what_needs_it() {
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("\"3 px\""), "\"\"\"3 px\"\"\"");
        assert_eq!(csv_field("0.5"), "0.5");
    }
}

//! Validation: a recipe checked against the node kinds and turned into a typed graph.
//! Every problem is reported at once; nothing runs until the graph is sound.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use petgraph::graph::{DiGraph, NodeIndex};
use stylfab_nodes::api::{
    CompanionsFn, FileInput, Length, LengthUnit, Limits, NodeKind, ParamType, ParamValue, Params, PrintSize,
};

use crate::diag::{did_you_mean, Diagnostic, Diagnostics, Loc};
use crate::filehash::FileHasher;
use crate::recipe::{self, Item, Override, Raw, Recipe};

/// A wire into one input port: which node and which of its outputs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Wire {
    pub port: &'static str,
    pub node: usize,
    pub output: &'static str,
}

/// A file a node reads, resolved and hashed.
#[derive(Clone, Debug)]
pub struct FileParam {
    pub param: String,
    pub path: PathBuf,
    pub hash: String,
    /// For a file that the parameter's file names ([`ParamType::Files`]), its path
    /// relative to that file's folder, as the node asks for it.
    pub companion: Option<String>,
}

/// Where a file parameter's file is: `path`, or the file `in_folder` inside it when `path`
/// is a folder (a [`ParamType::Files`] parameter reading a dataset's folder).
pub fn file_in(path: &Path, in_folder: Option<&str>) -> PathBuf {
    match in_folder {
        Some(name) if path.is_dir() => path.join(name),
        _ => path.to_path_buf(),
    }
}

/// The files that the file at `path` (with these bytes) names through `list`, each with its
/// relative path and where it is: paths that leave the file's folder (absolute, through
/// `..` or a symbolic link) are refused. Missing files are kept, for hashing to report.
pub fn companions_of(
    path: &Path,
    bytes: &[u8],
    list: CompanionsFn,
) -> Result<Vec<(String, PathBuf)>, String> {
    let folder = path.parent().unwrap_or(Path::new(""));
    let mut out: Vec<(String, PathBuf)> = Vec::new();
    for rel in list(bytes)? {
        let leaves = || format!("it names {rel:?}, which is not a path inside its folder");
        let p = Path::new(&rel);
        if rel.is_empty()
            || rel.contains('\\')
            || !p
                .components()
                .all(|c| matches!(c, std::path::Component::Normal(_) | std::path::Component::CurDir))
        {
            return Err(leaves());
        }
        let full = folder.join(p);
        if let (Ok(real), Ok(base)) = (full.canonicalize(), folder.canonicalize()) {
            if !real.starts_with(&base) {
                return Err(format!(
                    "it names {rel:?}, a symbolic link to {}, outside its folder",
                    real.display()
                ));
            }
        }
        if !out.iter().any(|(r, _)| *r == rel) {
            out.push((rel, full));
        }
    }
    Ok(out)
}

/// One node of a validated graph.
#[derive(Clone, Debug)]
pub struct Node {
    pub name: String,
    pub kind: &'static NodeKind,
    /// Parameters after defaults; file parameters carry their hash but not yet their bytes.
    pub params: Params,
    /// Parameters the recipe set, as opposed to defaults.
    pub explicit: BTreeSet<String>,
    pub inputs: Vec<Wire>,
    pub files: Vec<FileParam>,
    pub loc: Loc,
}

/// A validated recipe: nodes in dependency order.
#[derive(Clone, Debug)]
pub struct Graph {
    pub recipe: Recipe,
    pub print: Option<PrintSize>,
    /// The run's resource limits (`[limits]`, else the defaults); not part of any key.
    pub limits: Limits,
    /// Nodes sorted so that every node comes after its inputs (ties by name).
    pub nodes: Vec<Node>,
}

impl Graph {
    pub fn index(&self, name: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.name == name)
    }
    /// Every file the graph depends on: recipe files and file parameters.
    pub fn watched_files(&self) -> Vec<PathBuf> {
        let mut files = self.recipe.files.clone();
        files.extend(
            self.nodes
                .iter()
                .flat_map(|n| n.files.iter().map(|f| f.path.clone())),
        );
        files.sort();
        files.dedup();
        files
    }
    /// The dependents of each node.
    pub fn dependents(&self) -> Vec<Vec<usize>> {
        let mut out = vec![Vec::new(); self.nodes.len()];
        for (i, n) in self.nodes.iter().enumerate() {
            for w in &n.inputs {
                if !out[w.node].contains(&i) {
                    out[w.node].push(i);
                }
            }
        }
        out
    }
}

/// Loads, merges and validates a recipe.
pub fn load(path: &Path, overrides: &[Override], hasher: &FileHasher) -> Result<Graph, Diagnostics> {
    let mut diags = Vec::new();
    let recipe = recipe::load(path, overrides, &mut diags);
    if recipe.nodes.is_empty() && diags.is_empty() {
        let loc = crate::diag::SourceMap::new(path, "").loc(0);
        diags.push(Diagnostic::new(
            Some(loc),
            None,
            "the recipe has no [nodes.<name>] tables",
        ));
    }
    let graph = build(recipe, hasher, &mut diags);
    if diags.is_empty() {
        Ok(graph.expect("a graph without diagnostics"))
    } else {
        diags.sort_by(|a, b| a.loc.cmp(&b.loc));
        diags.dedup();
        Err(Diagnostics(diags))
    }
}

fn print_size(recipe: &Recipe, diags: &mut Vec<Diagnostic>) -> Option<PrintSize> {
    recipe.print_loc.as_ref()?;
    let mut size = PrintSize {
        width_mm: None,
        height_mm: None,
    };
    for (key, (loc, item)) in &recipe.print {
        let slot = match key.as_str() {
            "width_mm" => &mut size.width_mm,
            "height_mm" => &mut size.height_mm,
            _ => {
                let hint = did_you_mean(key, ["width_mm", "height_mm"]);
                diags.push(Diagnostic::new(
                    Some(loc.clone()),
                    None,
                    format!("unknown print setting {key:?}{hint}"),
                ));
                continue;
            }
        };
        match item.value {
            Raw::Int(v) if v > 0 => *slot = Some(v as f64),
            Raw::Float(v) if v.is_finite() && v > 0.0 => *slot = Some(v),
            _ => diags.push(Diagnostic::new(
                Some(loc.clone()),
                None,
                format!("print.{key} must be a positive number of millimetres"),
            )),
        }
    }
    if size.width_mm.is_none() && size.height_mm.is_none() {
        if recipe.print.contains_key("width_mm") || recipe.print.contains_key("height_mm") {
            return None;
        }
        diags.push(Diagnostic::new(
            recipe.print_loc.clone(),
            None,
            "[print] needs width_mm or height_mm",
        ));
        return None;
    }
    Some(size)
}

/// The `[limits]` settings: name, doc, and where each lives in [`Limits`].
pub const LIMIT_SETTINGS: [(&str, &str); 5] = [
    (
        "max_image_pixels",
        "the most pixels (width x height) of any raster a node reads, makes or outputs",
    ),
    ("max_mesh_faces", "the most triangles of a mesh"),
    ("max_mesh_vertices", "the most vertices of a mesh"),
    (
        "max_parts",
        "the most parts of a mesh (objects or groups in a mesh file)",
    ),
    (
        "max_node_memory_mb",
        "the most memory in MiB a node may allocate for its large buffers, estimated before allocating",
    ),
];

fn limit_slot<'a>(limits: &'a mut Limits, key: &str) -> Option<&'a mut u64> {
    Some(match key {
        "max_image_pixels" => &mut limits.max_image_pixels,
        "max_mesh_faces" => &mut limits.max_mesh_faces,
        "max_mesh_vertices" => &mut limits.max_mesh_vertices,
        "max_parts" => &mut limits.max_parts,
        "max_node_memory_mb" => &mut limits.max_node_memory_mb,
        _ => return None,
    })
}

/// The recipe's `[limits]` over the defaults; every entry a positive integer.
fn limits(recipe: &Recipe, diags: &mut Vec<Diagnostic>) -> Limits {
    let mut limits = Limits::default();
    for (key, (loc, item)) in &recipe.limits {
        let Some(slot) = limit_slot(&mut limits, key) else {
            let hint = did_you_mean(key, LIMIT_SETTINGS.iter().map(|(n, _)| *n));
            diags.push(Diagnostic::new(
                Some(loc.clone()),
                None,
                format!(
                    "unknown limit {key:?}{hint}; the limits are {}",
                    LIMIT_SETTINGS.map(|(n, _)| n).join(", ")
                ),
            ));
            continue;
        };
        match item.value {
            Raw::Int(v) if v > 0 => *slot = v as u64,
            _ => diags.push(Diagnostic::new(
                Some(loc.clone()),
                None,
                format!(
                    "limits.{key} must be a positive integer, not {}",
                    describe(&item.value)
                ),
            )),
        }
    }
    limits
}

/// A raw value as a reader would name it in a message.
fn describe(v: &Raw) -> String {
    match v {
        Raw::Int(i) => i.to_string(),
        Raw::Float(f) => f.to_string(),
        other => other.type_name().to_string(),
    }
}

/// A reference `"node"` or `"node.output"`.
fn split_ref(s: &str) -> (&str, Option<&str>) {
    match s.split_once('.') {
        Some((n, o)) => (n, Some(o)),
        None => (s, None),
    }
}

fn build(recipe: Recipe, hasher: &FileHasher, diags: &mut Vec<Diagnostic>) -> Option<Graph> {
    let print = print_size(&recipe, diags);
    let limits = limits(&recipe, diags);
    let names: Vec<&String> = recipe.nodes.keys().collect();
    let mut kinds: BTreeMap<&str, &'static NodeKind> = BTreeMap::new();
    for node in recipe.nodes.values() {
        match &node.kind {
            None if node.kind_invalid => {}
            None => diags.push(Diagnostic::new(
                Some(node.loc.clone()),
                Some(&node.name),
                "missing kind",
            )),
            Some((kind, loc)) => match stylfab_nodes::find(kind) {
                Some(k) => {
                    kinds.insert(&node.name, k);
                }
                None => {
                    let hint = did_you_mean(kind, stylfab_nodes::ALL.iter().map(|k| k.name));
                    diags.push(Diagnostic::new(
                        Some(loc.clone()),
                        Some(&node.name),
                        format!("unknown kind {kind:?}{hint}; `stylfab nodes` lists the kinds"),
                    ));
                }
            },
        }
    }
    if !is_valid_names(&recipe, diags) {
        return None;
    }
    let mut nodes = Vec::new();
    for raw in recipe.nodes.values() {
        let Some(kind) = kinds.get(raw.name.as_str()).copied() else {
            continue;
        };
        let base_dir = |loc: &Loc| -> PathBuf {
            let file = loc.file.as_path();
            let dir = if recipe.files.iter().any(|f| f == file) {
                file.parent()
            } else {
                recipe.path.parent()
            };
            dir.unwrap_or(Path::new("")).to_path_buf()
        };
        let mut params = BTreeMap::new();
        let mut explicit = BTreeSet::new();
        let mut inputs = Vec::new();
        let mut files = Vec::new();
        for (key, (loc, item)) in &raw.entries {
            let node = Some(raw.name.as_str());
            if let Some(port) = kind.input(key) {
                let Raw::Str(reference) = &item.value else {
                    diags.push(Diagnostic::new(
                        Some(loc.clone()),
                        node,
                        format!(
                            "input {key:?} must name a node output like \"photo\" or \"crf.labels\", not {}",
                            item.value.type_name()
                        ),
                    ));
                    continue;
                };
                let (target, output) = split_ref(reference);
                let Some(target_kind) = kinds.get(target).copied() else {
                    if !recipe.nodes.contains_key(target) {
                        let hint = did_you_mean(target, names.iter().map(|s| s.as_str()));
                        diags.push(Diagnostic::new(
                            Some(loc.clone()),
                            node,
                            format!("input {key:?} refers to a missing node {target:?}{hint}"),
                        ));
                    }
                    continue;
                };
                let out = match output {
                    None => Some(&target_kind.outputs[0]),
                    Some(o) => target_kind.output(o),
                };
                let Some(out) = out else {
                    let hint = did_you_mean(output.unwrap_or(""), target_kind.outputs.iter().map(|p| p.name));
                    let list: Vec<_> = target_kind.outputs.iter().map(|p| p.name).collect();
                    diags.push(Diagnostic::new(
                        Some(loc.clone()),
                        node,
                        format!(
                            "input {key:?}: node {target:?} ({}) has no output {:?}{hint}; its outputs are {}",
                            target_kind.name,
                            output.unwrap_or(""),
                            list.join(", ")
                        ),
                    ));
                    continue;
                };
                if out.ty != port.ty {
                    diags.push(Diagnostic::new(
                        Some(loc.clone()),
                        node,
                        format!(
                            "input {key:?} takes {}, but {reference:?} is {}",
                            article(port.ty.name()),
                            article(out.ty.name())
                        ),
                    ));
                    continue;
                }
                // the target's index is resolved after sorting
                inputs.push((port.name, target.to_string(), out.name));
            } else if let Some(spec) = kind.param(key) {
                // a parameter the node chooses when unset takes the word "auto" for unset,
                // so a recipe can give the choice back to the node over an extended value
                if matches!(spec.default, stylfab_nodes::api::Default::Auto)
                    && matches!(&item.value, Raw::Str(s) if s == "auto")
                {
                    explicit.insert(key.clone());
                    continue;
                }
                match convert_param(&spec.ty, item) {
                    Ok(ParamValue::File(f)) if matches!(spec.ty, ParamType::Files { .. }) => {
                        let ParamType::Files {
                            in_folder,
                            companions: list,
                        } = spec.ty
                        else {
                            unreachable!("matched above")
                        };
                        match read_files_param(key, &base_dir(&item.loc), &f.path, in_folder, list, hasher) {
                            Ok((input, read)) => {
                                params.insert(key.clone(), ParamValue::File(input));
                                files.extend(read);
                            }
                            Err(why) => {
                                diags.push(Diagnostic::new(Some(loc.clone()), node, format!("{key}: {why}")))
                            }
                        }
                        explicit.insert(key.clone());
                    }
                    Ok(ParamValue::File(f)) => {
                        let path = base_dir(&item.loc).join(&f.path);
                        match hasher.hash(&path) {
                            Ok(hash) => {
                                files.push(FileParam {
                                    param: key.clone(),
                                    path: path.clone(),
                                    hash: hash.clone(),
                                    companion: None,
                                });
                                let input = FileInput {
                                    path: f.path,
                                    bytes: Default::default(),
                                    hash,
                                };
                                params.insert(key.clone(), ParamValue::File(input));
                            }
                            Err(e) => diags.push(Diagnostic::new(
                                Some(loc.clone()),
                                node,
                                format!("{key}: cannot read input file {}: {e}", path.display()),
                            )),
                        }
                        explicit.insert(key.clone());
                    }
                    Ok(v) => {
                        params.insert(key.clone(), v);
                        explicit.insert(key.clone());
                    }
                    Err(msg) => diags.push(Diagnostic::new(Some(loc.clone()), node, format!("{key}: {msg}"))),
                }
            } else {
                let candidates = kind
                    .params
                    .iter()
                    .map(|p| p.name)
                    .chain(kind.inputs.iter().map(|p| p.name));
                let hint = did_you_mean(key, candidates);
                diags.push(Diagnostic::new(
                    Some(loc.clone()),
                    node,
                    format!("{} has no parameter or input {key:?}{hint}", kind.name),
                ));
            }
        }
        for spec in kind.params {
            if raw.entries.contains_key(spec.name)
                || matches!(spec.default, stylfab_nodes::api::Default::Auto)
            {
                continue;
            }
            match spec.default_value() {
                Some(v) => {
                    params.insert(spec.name.to_string(), v);
                }
                None => diags.push(Diagnostic::new(
                    Some(raw.loc.clone()),
                    Some(&raw.name),
                    format!(
                        "missing parameter {:?} ({}: {})",
                        spec.name,
                        spec.ty.name(),
                        spec.doc
                    ),
                )),
            }
        }
        for port in kind.inputs {
            if !port.optional && !raw.entries.contains_key(port.name) {
                diags.push(Diagnostic::new(
                    Some(raw.loc.clone()),
                    Some(&raw.name),
                    format!("missing input {:?} ({}: {})", port.name, port.ty, port.doc),
                ));
            }
        }
        let mut params = Params::new(params);
        for f in &files {
            let Some(rel) = &f.companion else { continue };
            let shown = match params.get(&f.param) {
                Some(ParamValue::File(main)) => companion_shown(&main.path, rel),
                _ => rel.clone(),
            };
            let input = FileInput {
                path: shown,
                bytes: Default::default(),
                hash: f.hash.clone(),
            };
            params.set_companion(&f.param, rel, input);
        }
        nodes.push((raw, kind, params, explicit, inputs, files));
    }
    // dependency order, with cycles named
    let mut g: DiGraph<usize, ()> = DiGraph::new();
    let idx: BTreeMap<&str, NodeIndex> = nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.0.name.as_str(), g.add_node(i)))
        .collect();
    for (i, n) in nodes.iter().enumerate() {
        for (_, target, _) in &n.4 {
            g.add_edge(idx[target.as_str()], NodeIndex::new(i), ());
        }
    }
    let mut cyclic = false;
    // Kosaraju's algorithm: petgraph's Tarjan recurses once per node of a chain, and a
    // chain of some 10,000 nodes overflowed the stack
    for scc in petgraph::algo::kosaraju_scc(&g) {
        let self_loop = scc.len() == 1 && g.contains_edge(scc[0], scc[0]);
        if scc.len() > 1 || self_loop {
            cyclic = true;
            let mut members: Vec<&str> = scc.iter().map(|&i| nodes[g[i]].0.name.as_str()).collect();
            members.sort();
            let first = nodes.iter().find(|n| n.0.name == members[0]).unwrap();
            diags.push(Diagnostic::new(
                Some(first.0.loc.clone()),
                None,
                format!("cycle between nodes {}", members.join(" -> ")),
            ));
        }
    }
    if cyclic || !diags.is_empty() {
        return None;
    }
    // Kahn's algorithm, always taking the smallest name first, so the order is stable
    let mut indegree: Vec<usize> = nodes.iter().map(|n| n.4.len()).collect();
    let mut ready: BTreeSet<(String, usize)> = BTreeSet::new();
    for (i, n) in nodes.iter().enumerate() {
        if indegree[i] == 0 {
            ready.insert((n.0.name.clone(), i));
        }
    }
    let mut order = Vec::with_capacity(nodes.len());
    while let Some(first) = ready.iter().next().cloned() {
        ready.remove(&first);
        let i = first.1;
        order.push(i);
        for e in g.edges_directed(idx[nodes[i].0.name.as_str()], petgraph::Direction::Outgoing) {
            use petgraph::visit::EdgeRef;
            let j = g[e.target()];
            indegree[j] -= 1;
            if indegree[j] == 0 {
                ready.insert((nodes[j].0.name.clone(), j));
            }
        }
    }
    let position: BTreeMap<&str, usize> = order
        .iter()
        .enumerate()
        .map(|(pos, &i)| (nodes[i].0.name.as_str(), pos))
        .collect();
    let sorted = order
        .iter()
        .map(|&i| {
            let (raw, kind, params, explicit, inputs, files) = &nodes[i];
            Node {
                name: raw.name.clone(),
                kind,
                params: params.clone(),
                explicit: explicit.clone(),
                inputs: inputs
                    .iter()
                    .map(|(port, target, output)| Wire {
                        port,
                        node: position[target.as_str()],
                        output,
                    })
                    .collect(),
                files: files.clone(),
                loc: raw.loc.clone(),
            }
        })
        .collect();
    Some(Graph {
        print,
        limits,
        nodes: sorted,
        recipe: recipe.clone(),
    })
}

/// A companion's path for messages: the recipe's path of the file that names it, with its
/// last component replaced by `rel`.
fn companion_shown(main: &str, rel: &str) -> String {
    match Path::new(main).parent() {
        Some(dir) if !dir.as_os_str().is_empty() => format!("{}/{rel}", dir.display()),
        _ => rel.to_string(),
    }
}

/// Reads a [`ParamType::Files`] parameter written `written` (relative to `dir`): its file,
/// hashed from the bytes read, and the files those bytes name, hashed. Returns the
/// parameter's value (hash, no bytes yet) and every file it reads.
fn read_files_param(
    key: &str,
    dir: &Path,
    written: &str,
    in_folder: Option<&str>,
    list: CompanionsFn,
    hasher: &FileHasher,
) -> Result<(FileInput, Vec<FileParam>), String> {
    let given = dir.join(written);
    let path = file_in(&given, in_folder);
    let shown = match in_folder {
        Some(name) if path != given => format!("{}/{name}", written.trim_end_matches('/')),
        _ => written.to_string(),
    };
    let bytes = std::fs::read(&path).map_err(|e| match (in_folder, e.kind()) {
        (Some(name), std::io::ErrorKind::NotFound) if path != given => {
            format!("{} is a folder without a {name} in it", given.display())
        }
        _ => format!(
            "cannot read input file {}: {}",
            path.display(),
            e.to_string().to_lowercase()
        ),
    })?;
    let hash = blake3::hash(&bytes).to_hex().to_string();
    let named = companions_of(&path, &bytes, list).map_err(|why| format!("{}: {why}", path.display()))?;
    let mut files = vec![FileParam {
        param: key.to_string(),
        path: path.clone(),
        hash: hash.clone(),
        companion: None,
    }];
    for (rel, full) in named {
        let hash = hasher.hash(&full).map_err(|e| {
            format!(
                "cannot read input file {}, which {} names: {e}",
                full.display(),
                path.display()
            )
        })?;
        files.push(FileParam {
            param: key.to_string(),
            path: full,
            hash,
            companion: Some(rel),
        });
    }
    let input = FileInput {
        path: shown,
        bytes: Default::default(),
        hash,
    };
    Ok((input, files))
}

fn is_valid_names(recipe: &Recipe, diags: &mut Vec<Diagnostic>) -> bool {
    let mut ok = true;
    for node in recipe.nodes.values() {
        let valid = !node.name.is_empty()
            && node
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !valid {
            ok = false;
            diags.push(Diagnostic::new(
                Some(node.loc.clone()),
                Some(&node.name),
                "a node name may hold only letters, digits, '-' and '_'",
            ));
        }
    }
    ok
}

fn article(word: &str) -> String {
    let vowel = word.starts_with(['a', 'e', 'i', 'o', 'u']);
    format!("{} {word}", if vowel { "an" } else { "a" })
}

/// Converts a recipe value to a parameter of the declared type, or says why it cannot.
pub fn convert_param(ty: &ParamType, item: &Item) -> Result<ParamValue, String> {
    let got = item.value.type_name();
    match (ty, &item.value) {
        (ParamType::Int { min, max }, Raw::Int(v)) => {
            if v < min || v > max {
                Err(format!("{v} is out of range {min}..={max}"))
            } else {
                Ok(ParamValue::Int(*v))
            }
        }
        (ParamType::Int { .. }, _) => Err(format!("expected an integer, found {got}")),
        (ParamType::Float { min, max } | ParamType::Turn { min, max, .. }, Raw::Int(_) | Raw::Float(_)) => {
            let v = match item.value {
                Raw::Int(i) => i as f64,
                Raw::Float(f) => f,
                _ => unreachable!(),
            };
            if !v.is_finite() {
                Err(format!("{v} is not a finite number"))
            } else if v < *min || v > *max {
                Err(format!("{v} is out of range {min}..={max}"))
            } else {
                Ok(ParamValue::Float(v))
            }
        }
        (ParamType::Float { .. } | ParamType::Turn { .. }, _) => {
            Err(format!("expected a number, found {got}"))
        }
        (ParamType::Bool, Raw::Bool(b)) => Ok(ParamValue::Bool(*b)),
        (ParamType::Bool, _) => Err(format!("expected true or false, found {got}")),
        (ParamType::Choice(options), Raw::Str(s)) => {
            if options.contains(&s.as_str()) {
                Ok(ParamValue::Choice(s.clone()))
            } else {
                let hint = did_you_mean(s, options.iter().copied());
                Err(format!("{s:?} is not one of {}{hint}", options.join(", ")))
            }
        }
        (ParamType::Choice(options), _) => {
            Err(format!("expected one of {}, found {got}", options.join(", ")))
        }
        (ParamType::Length { min, max }, _) => {
            let length = match &item.value {
                Raw::Int(i) => Length::mm(*i as f64),
                Raw::Float(f) => Length::mm(*f),
                Raw::Str(s) => parse_length(s)?,
                _ => {
                    return Err(format!(
                        "expected a length like 0.5 (mm) or \"3 px\", found {got}"
                    ))
                }
            };
            if !length.value.is_finite() {
                return Err(format!("{} is not a finite length", length.value));
            }
            let unit = match length.unit {
                LengthUnit::Mm => "mm",
                LengthUnit::Px => "px",
            };
            if length.value < *min || length.value > *max {
                return Err(format!("{length} is out of range {min}..={max} {unit}"));
            }
            Ok(ParamValue::Length(length))
        }
        (ParamType::Color, Raw::Str(s)) => parse_color(s).map(ParamValue::Color),
        (ParamType::Color, _) => Err(format!("expected a colour like \"#e0a080\", found {got}")),
        (ParamType::File | ParamType::Files { .. } | ParamType::Painting { .. }, Raw::Str(s))
            if !s.is_empty() =>
        {
            Ok(ParamValue::File(FileInput {
                path: s.clone(),
                bytes: Default::default(),
                hash: String::new(),
            }))
        }
        (ParamType::File | ParamType::Files { .. } | ParamType::Painting { .. }, _) => {
            Err(format!("expected a file path, found {got}"))
        }
        (ParamType::Names | ParamType::Parts(_), Raw::Array(items)) => {
            let mut names = Vec::new();
            for i in items {
                match &i.value {
                    Raw::Str(s) if !s.is_empty() => names.push(s.clone()),
                    other => {
                        return Err(format!(
                            "expected a list of names, found {} in it",
                            other.type_name()
                        ))
                    }
                }
            }
            Ok(ParamValue::Names(names))
        }
        (ParamType::Names | ParamType::Parts(_), Raw::Str(s)) => Ok(ParamValue::Names(vec![s.clone()])),
        (ParamType::Names | ParamType::Parts(_), _) => {
            Err(format!("expected a list of names like [\"sky\"], found {got}"))
        }
        (ParamType::ColorTable, Raw::Table(t)) => {
            let mut table = BTreeMap::new();
            for (name, v) in t {
                match &v.value {
                    Raw::Str(s) => {
                        table.insert(name.clone(), parse_color(s).map_err(|e| format!("{name}: {e}"))?);
                    }
                    other => {
                        return Err(format!(
                            "{name}: expected a colour like \"#e0a080\", found {}",
                            other.type_name()
                        ))
                    }
                }
            }
            Ok(ParamValue::ColorTable(table))
        }
        (ParamType::ColorTable, _) => Err(format!(
            "expected a table of colours like {{ skin = \"#e0a080\" }}, found {got}"
        )),
    }
}

fn parse_length(s: &str) -> Result<Length, String> {
    let t = s.trim();
    let (num, unit) = if let Some(n) = t.strip_suffix("px") {
        (n, LengthUnit::Px)
    } else if let Some(n) = t.strip_suffix("mm") {
        (n, LengthUnit::Mm)
    } else {
        (t, LengthUnit::Mm)
    };
    let value: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a length like 0.5 (mm), \"0.5 mm\" or \"3 px\""))?;
    Ok(Length { value, unit })
}

/// Parses `"#rrggbb"`.
pub fn parse_color(s: &str) -> Result<[u8; 3], String> {
    let hex = s.strip_prefix('#').unwrap_or(s);
    if hex.len() != 6 || !hex.chars().all(|c| c.is_ascii_hexdigit()) {
        return Err(format!("{s:?} is not a colour like \"#e0a080\""));
    }
    let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).unwrap();
    Ok([byte(0), byte(2), byte(4)])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn listed(_: &[u8]) -> Result<Vec<String>, String> {
        Ok(vec!["plain.bin".into(), "./sub/a.bin".into(), "plain.bin".into()])
    }

    #[test]
    fn companions_stay_in_the_file_folder() {
        let dir = tempfile::tempdir().unwrap();
        let main = dir.path().join("model.gltf");
        // listed once each, in order, missing files kept for hashing to report
        let got = companions_of(&main, b"", listed).unwrap();
        let rels: Vec<&str> = got.iter().map(|(r, _)| r.as_str()).collect();
        assert_eq!(rels, ["plain.bin", "./sub/a.bin"]);
        assert_eq!(got[0].1, dir.path().join("plain.bin"));
        for bad in ["../x.bin", "a/../../x.bin", "/etc/passwd", "", "a\\b.bin"] {
            let list = |bytes: &[u8]| Ok(vec![String::from_utf8(bytes.to_vec()).unwrap()]);
            let e = companions_of(&main, bad.as_bytes(), list).unwrap_err();
            assert!(
                e.contains(&format!("{bad:?}")) && e.contains("not a path inside its folder"),
                "{e}"
            );
        }
        let e = companions_of(&main, b"", |_| Err("buffer 0 is broken".into())).unwrap_err();
        assert_eq!(e, "buffer 0 is broken");
        // a folder names its index file
        assert_eq!(
            file_in(dir.path(), Some("result.json")),
            dir.path().join("result.json")
        );
        assert_eq!(file_in(&main, Some("result.json")), main);
        assert_eq!(file_in(dir.path(), None), dir.path());
    }
}

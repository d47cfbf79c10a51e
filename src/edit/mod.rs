//! Editing from the live page (`stylfab watch --serve`): the scribble-like files the recipe's
//! painting parameters name and the recipe's numeric, boolean and choice parameters, written
//! on the page's request and nothing else.
//!
//! The engine knows no node kind here: a parameter of type [`ParamType::Painting`] says which
//! input it is painted over and which parameters name its colours and its paper. Every write
//! needs the session's token (printed on the terminal), is checked against the registry's
//! specs and the current graph, is done under one lock (two tabs: last write wins, the other
//! tab is told through the page's event stream) and is atomic (a temp file renamed over).
//! Parameters are written into the recipe itself with `toml_edit`, keeping its comments and
//! layout; a painted file keeps its previous version beside it (`<stem>.bak.png`).

pub mod ui;

use std::collections::{BTreeMap, BTreeSet};
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, RwLock};

use image::{ImageDecoder, ImageFormat, ImageReader};
use serde::Serialize;
use serde_json::{json, Value as Json};
use stylfab_nodes::api::{Default as ParamDefault, ParamType, ParamValue, PartsEdit, PixelScale, Value};

use crate::diag::Loc;
use crate::exec::RunResult;
use crate::graph::Graph;
use crate::recipe::{Item, Raw};

/// The largest painted PNG the page may send.
pub const MAX_PNG_BYTES: usize = 32 << 20;
/// The largest parameter or region request.
pub const MAX_JSON_BYTES: usize = 64 << 10;
/// The largest painted raster accepted, in pixels (before any is decoded).
pub const MAX_PIXELS: u64 = 64 << 20;
/// How many overlays a painted file offers at most.
pub const MAX_OVERLAYS: usize = 4;
/// At most this many colours of a painted file that no region names are kept as regions.
const MAX_EXTRA_COLORS: usize = 64;

/// Why an edit was refused; each maps to an HTTP status.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EditError {
    #[error("{0}")]
    Forbidden(String),
    #[error("{0}")]
    NotFound(String),
    #[error("{0}")]
    TooLarge(String),
    #[error("{0}")]
    Invalid(String),
    #[error("{0}")]
    Io(String),
}

impl EditError {
    pub fn status(&self) -> u16 {
        match self {
            EditError::Forbidden(_) => 403,
            EditError::NotFound(_) => 404,
            EditError::TooLarge(_) => 413,
            EditError::Invalid(_) => 400,
            EditError::Io(_) => 500,
        }
    }
}

/// A painted file the page may write.
#[derive(Clone, Debug, Serialize)]
pub struct PaintTarget {
    /// `node.param`.
    pub id: String,
    pub node: String,
    pub param: String,
    /// The path as the recipe wrote it.
    pub file: String,
    #[serde(skip)]
    pub path: PathBuf,
    /// The file's raster (the canvas): the current file's size, else the photo's.
    pub width: usize,
    pub height: usize,
    /// The raster of the image it is painted over.
    pub photo: (usize, usize),
    /// The file's pixels per mm of the print.
    pub px_per_mm: f64,
    pub blank: String,
    /// Named colours, by name.
    pub regions: BTreeMap<String, String>,
    /// The parameter naming the colours (where a new region is written).
    pub colors_param: String,
    /// Opaque colours in the file that no region names (kept as regions of their own).
    pub extra: Vec<String>,
    /// Why the page may not write it, when it may not.
    pub refused: Option<String>,
    /// The outputs laid over it (node, port), shown as soon as they are computed.
    #[serde(skip)]
    pub overlays: Vec<(String, String)>,
}

/// What the page may edit in the current graph.
#[derive(Clone, Debug, Default)]
pub struct Targets {
    /// The recipe the user named, where parameters are written.
    pub recipe: PathBuf,
    pub paints: Vec<PaintTarget>,
    /// (node, param) -> the parameter's type and default, for every editable parameter.
    pub params: BTreeMap<(String, String), (ParamType, ParamDefault)>,
    /// The part lists the page edits by clicking a part on a picture.
    pub parts: Vec<PartsTarget>,
}

/// A list of parts ([`ParamType::Parts`]) the page edits by clicking a part.
#[derive(Clone, Debug)]
pub struct PartsTarget {
    pub node: String,
    pub param: String,
    pub edit: PartsEdit,
    /// The list as the recipe (or the kind's default) sets it.
    pub current: Vec<String>,
    /// Every part, in the order the picture's layers name them (its painting order).
    pub all: Vec<String>,
    /// Where the parts are picked.
    pub picker: Arc<Picker>,
}

/// A picture of layers naming parts, coarsened to a grid: per cell, the part drawn topmost
/// there (the last layer naming one), else the nearest within a few cells.
#[derive(Debug, Serialize)]
pub struct Picker {
    /// The node and output of the layers.
    pub node: String,
    pub port: String,
    /// The node's raster outputs of the layers' size, where a click picks a part too.
    pub figures: Vec<String>,
    /// The raster's size and the cell's side, in pixels.
    pub width: usize,
    pub height: usize,
    pub cell: usize,
    /// The parts, in the order the layers first name them.
    pub parts: Vec<String>,
    /// Per row of cells, runs of (part index or -1, length).
    pub rows: Vec<Vec<i64>>,
}

/// At most this many cells on a picker's longer side.
const PICKER_CELLS: usize = 200;
/// A cell no part is drawn in picks the nearest part within this many cells.
const PICKER_REACH: usize = 6;

/// The picker of a layers value whose layers name parts, or `None` when none does.
pub fn picker(node: &str, port: &str, layers: &[stylfab_nodes::api::Layer]) -> Option<Picker> {
    let mut parts: Vec<String> = Vec::new();
    for l in layers {
        if let Some(p) = l.part() {
            if !parts.iter().any(|q| q == p) {
                parts.push(p.to_string());
            }
        }
    }
    let first = layers.first()?;
    if parts.is_empty() {
        return None;
    }
    let (h, w) = first.mask.dim();
    let cell = w.max(h).div_ceil(PICKER_CELLS).max(1);
    let (cols, rows) = (w.div_ceil(cell), h.div_ceil(cell));
    let mut grid = vec![-1i64; cols * rows];
    for l in layers {
        let Some(p) = l.part().and_then(|p| parts.iter().position(|q| q == p)) else {
            continue;
        };
        if l.mask.dim() != (h, w) {
            continue;
        }
        for (r, row) in l.mask.rows().into_iter().enumerate() {
            let base = (r / cell) * cols;
            for (c, &on) in row.iter().enumerate() {
                if on {
                    grid[base + c / cell] = p as i64;
                }
            }
        }
    }
    // the empty cells near a part pick it: breadth first from every drawn cell
    let mut dist = vec![usize::MAX; grid.len()];
    let mut queue = std::collections::VecDeque::new();
    for (i, &g) in grid.iter().enumerate() {
        if g >= 0 {
            dist[i] = 0;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        if dist[i] >= PICKER_REACH {
            continue;
        }
        let (r, c) = (i / cols, i % cols);
        let near = [
            (r > 0).then(|| i - cols),
            (r + 1 < rows).then(|| i + cols),
            (c > 0).then(|| i - 1),
            (c + 1 < cols).then(|| i + 1),
        ];
        for j in near.into_iter().flatten() {
            if dist[j] == usize::MAX {
                dist[j] = dist[i] + 1;
                grid[j] = grid[i];
                queue.push_back(j);
            }
        }
    }
    let rows = grid
        .chunks(cols)
        .map(|row| {
            let mut runs: Vec<i64> = Vec::new();
            for &g in row {
                match runs.len() {
                    n if n >= 2 && runs[n - 2] == g => runs[n - 1] += 1,
                    _ => runs.extend([g, 1]),
                }
            }
            runs
        })
        .collect();
    Some(Picker {
        node: node.to_string(),
        port: port.to_string(),
        figures: Vec::new(),
        width: w,
        height: h,
        cell,
        parts,
        rows,
    })
}

/// The nodes downstream of `node` (not itself), nearest in graph order first, with their
/// values where the run kept them.
fn descendants_with_values<'a>(
    graph: &Graph,
    result: &'a RunResult,
    node: usize,
) -> Vec<(usize, &'a crate::exec::Values)> {
    let dependents = graph.dependents();
    let mut below = vec![false; graph.nodes.len()];
    below[node] = true;
    let mut out = Vec::new();
    // nodes come after their inputs, so one pass marks every descendant
    for i in node..graph.nodes.len() {
        if !below[i] {
            continue;
        }
        for &d in &dependents[i] {
            below[d] = true;
        }
        if i == node {
            continue;
        }
        if let Some(values) = result.values.get(i).and_then(|v| v.as_ref()) {
            out.push((i, &**values));
        }
    }
    out
}

/// The nearest layers output downstream of node `i` whose layers name parts, as a picker.
fn picker_below(graph: &Graph, result: &RunResult, node: usize) -> Option<Picker> {
    for (i, values) in descendants_with_values(graph, result, node) {
        for spec in graph.nodes[i].kind.outputs {
            let Some(Value::Layers(layers)) = values.get(spec.name).map(|v| &**v) else {
                continue;
            };
            let Some(mut p) = picker(&graph.nodes[i].name, spec.name, layers) else {
                continue;
            };
            p.figures = graph.nodes[i]
                .kind
                .outputs
                .iter()
                .filter(|o| {
                    values
                        .get(o.name)
                        .and_then(|v| v.raster_size())
                        .is_some_and(|s| s == (p.width, p.height))
                })
                .map(|o| o.name.to_string())
                .collect();
            return Some(p);
        }
    }
    None
}

/// Whether the page offers a control for parameters of this type.
pub fn editable_type(ty: &ParamType) -> bool {
    matches!(
        ty,
        ParamType::Int { .. }
            | ParamType::Float { .. }
            | ParamType::Bool
            | ParamType::Choice(_)
            | ParamType::Length { .. }
            | ParamType::Turn { .. }
    )
}

fn hex([r, g, b]: [u8; 3]) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// `path` lies inside `dir` (both resolved through symbolic links; `path` need not exist).
fn inside(path: &Path, dir: &Path) -> bool {
    let (Some(parent), Some(name)) = (path.parent(), path.file_name()) else {
        return false;
    };
    let (Ok(parent), Ok(dir)) = (parent.canonicalize(), dir.canonicalize()) else {
        return false;
    };
    let full = parent.join(name);
    full.starts_with(&dir) && !full.is_symlink()
}

/// The distinct opaque colours of a PNG file not in `known`, at most [`MAX_EXTRA_COLORS`].
fn extra_colors(path: &Path, known: &BTreeSet<[u8; 3]>) -> Vec<String> {
    let Ok(img) = image::open(path) else {
        return Vec::new();
    };
    let mut seen = BTreeSet::new();
    for p in img.to_rgba8().pixels() {
        let c = [p.0[0], p.0[1], p.0[2]];
        if p.0[3] >= 128 && !known.contains(&c) && seen.insert(c) && seen.len() >= MAX_EXTRA_COLORS {
            break;
        }
    }
    seen.into_iter().map(hex).collect()
}

impl Targets {
    /// The targets of a graph and its run (the photo's size comes from the run's values).
    pub fn of(graph: &Graph, result: Option<&RunResult>) -> Targets {
        let recipe = graph.recipe.path.clone();
        let recipe_dir = std::path::absolute(&recipe)
            .ok()
            .and_then(|p| p.parent().map(Path::to_path_buf))
            .unwrap_or_default();
        let mut params = BTreeMap::new();
        let mut paints = Vec::new();
        let mut parts = Vec::new();
        for (i, node) in graph.nodes.iter().enumerate() {
            let mut picked: Option<Option<Arc<Picker>>> = None;
            for spec in node.kind.params {
                if let (ParamType::Parts(edit), Some(result)) = (spec.ty, result) {
                    let picker = picked
                        .get_or_insert_with(|| picker_below(graph, result, i).map(Arc::new))
                        .clone();
                    if let Some(picker) = picker {
                        let current = match node.params.get(spec.name) {
                            Some(ParamValue::Names(n)) => n.clone(),
                            _ => Vec::new(),
                        };
                        parts.push(PartsTarget {
                            node: node.name.clone(),
                            param: spec.name.to_string(),
                            edit,
                            current,
                            all: picker.parts.clone(),
                            picker,
                        });
                    }
                }
                if editable_type(&spec.ty) {
                    params.insert(
                        (node.name.clone(), spec.name.to_string()),
                        (spec.ty, spec.default),
                    );
                }
                let ParamType::Painting { over, colors, blank } = spec.ty else {
                    continue;
                };
                let Some(file) = node.files.iter().find(|f| f.param == spec.name) else {
                    continue;
                };
                let written = match node.params.get(spec.name) {
                    Some(ParamValue::File(f)) => f.path.clone(),
                    _ => file.path.display().to_string(),
                };
                // the photo: the value on the `over` input, from the last run
                let photo = node.inputs.iter().find(|w| w.port == over).and_then(|w| {
                    let values = result?.values.get(w.node)?.as_ref()?;
                    values.get(w.output)?.raster_size()
                });
                let Some(photo) = photo else { continue };
                let layers = match result {
                    Some(r) => overlays(graph, r, i, MAX_OVERLAYS),
                    None => Vec::new(),
                };
                let size = image::image_dimensions(&file.path)
                    .map(|(w, h)| (w as usize, h as usize))
                    .unwrap_or(photo);
                let scale = PixelScale::for_raster(graph.print, photo.0, photo.1);
                let px_per_mm = scale.px_per_mm * size.0 as f64 / photo.0.max(1) as f64;
                let regions: BTreeMap<String, [u8; 3]> = match node.params.get(colors) {
                    Some(ParamValue::ColorTable(t)) => t.clone(),
                    _ => BTreeMap::new(),
                };
                let blank = match node.params.get(blank) {
                    Some(ParamValue::Color(c)) => *c,
                    _ => [255, 255, 255],
                };
                let mut known: BTreeSet<[u8; 3]> = regions.values().copied().collect();
                known.insert(blank);
                let refused = if !file
                    .path
                    .extension()
                    .is_some_and(|e| e.eq_ignore_ascii_case("png"))
                {
                    Some(format!("{written} is not a .png file"))
                } else if !inside(&file.path, &recipe_dir) {
                    Some(format!(
                        "{written} is outside the recipe's folder {}: the page writes only files beside the recipe",
                        recipe_dir.display()
                    ))
                } else {
                    None
                };
                paints.push(PaintTarget {
                    id: format!("{}.{}", node.name, spec.name),
                    node: node.name.clone(),
                    param: spec.name.to_string(),
                    file: written,
                    path: file.path.clone(),
                    width: size.0,
                    height: size.1,
                    photo,
                    px_per_mm,
                    blank: hex(blank),
                    regions: regions.iter().map(|(k, v)| (k.clone(), hex(*v))).collect(),
                    colors_param: colors.to_string(),
                    extra: extra_colors(&file.path, &known),
                    refused,
                    overlays: layers
                        .into_iter()
                        .map(|(j, port)| (graph.nodes[j].name.clone(), port.to_string()))
                        .collect(),
                });
            }
        }
        Targets {
            recipe,
            paints,
            params,
            parts,
        }
    }

    /// Every (node, port) laid over a painted file.
    pub fn overlay_outputs(&self) -> BTreeSet<(String, String)> {
        self.paints
            .iter()
            .flat_map(|p| p.overlays.iter().cloned())
            .collect()
    }

    fn paint(&self, id: &str) -> Result<&PaintTarget, EditError> {
        self.paints
            .iter()
            .find(|p| p.id == id)
            .ok_or_else(|| EditError::NotFound(format!("no painted file {id:?} in the recipe")))
    }
}

/// The session's editing state, shared by the server's threads.
pub struct Editor {
    pub token: String,
    targets: RwLock<Targets>,
    /// Held for every write: one at a time, each whole.
    write: Mutex<()>,
}

/// The answer to an edit: the JSON to send back and the event to tell every page.
pub struct Reply {
    pub body: Json,
    pub event: Json,
}

/// A fresh token: 128 bits from the system's random source (else from the clock and the
/// process).
pub fn new_token() -> String {
    let mut seed = [0u8; 16];
    let random = std::fs::File::open("/dev/urandom")
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut seed))
        .is_ok();
    let mut h = blake3::Hasher::new();
    h.update(&seed);
    if !random {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        h.update(&now.as_nanos().to_le_bytes());
        h.update(&std::process::id().to_le_bytes());
        h.update(&(&seed as *const _ as usize).to_le_bytes());
    }
    h.finalize().to_hex()[..32].to_string()
}

/// Compares without stopping at the first difference.
fn same_secret(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

impl Editor {
    pub fn new(token: String) -> Editor {
        Editor {
            token,
            targets: RwLock::new(Targets::default()),
            write: Mutex::new(()),
        }
    }

    /// Replaces the targets (after each valid load and run).
    pub fn set_targets(&self, targets: Targets) {
        *self.targets.write().unwrap() = targets;
    }

    pub fn targets(&self) -> Targets {
        self.targets.read().unwrap().clone()
    }

    /// Checks a request's token.
    pub fn check_token(&self, given: Option<&str>) -> Result<(), EditError> {
        match given {
            Some(t) if same_secret(t, &self.token) => Ok(()),
            Some(_) => Err(EditError::Forbidden("wrong editing token".into())),
            None => Err(EditError::Forbidden(
                "no editing token: open the page with the #token=... address watch printed".into(),
            )),
        }
    }

    /// The current bytes of a painted file.
    pub fn read_painting(&self, id: &str) -> Result<Vec<u8>, EditError> {
        let path = self.targets.read().unwrap().paint(id)?.path.clone();
        std::fs::read(&path).map_err(|e| EditError::Io(format!("cannot read {}: {e}", path.display())))
    }

    /// Writes a painted file: `bytes` must be a PNG (or, `raw`, 8-bit RGB rows: what the
    /// page sends, as browsers encode PNGs slowly) of the target's size in its colours.
    pub fn paint(&self, id: &str, bytes: &[u8], raw: bool) -> Result<Reply, EditError> {
        let target = self.targets.read().unwrap().paint(id)?.clone();
        if let Some(why) = &target.refused {
            return Err(EditError::Forbidden(why.clone()));
        }
        let png = if raw {
            clean_rgb(bytes, &target)?
        } else {
            clean_png(bytes, &target)?
        };
        let _lock = self.write.lock().unwrap();
        write_with_backup(&target.path, &png)?;
        let hash = blake3::hash(&png).to_hex().to_string();
        Ok(Reply {
            body: json!({"ok": true, "file": target.file, "hash": hash, "bytes": png.len()}),
            event: json!({"what": "paint", "target": id, "hash": hash}),
        })
    }

    /// Sets (`value` given) or resets (`null`) a parameter in the recipe.
    pub fn param(&self, request: &[u8]) -> Result<Reply, EditError> {
        let req: Json = serde_json::from_slice(request)
            .map_err(|e| EditError::Invalid(format!("not a JSON request: {e}")))?;
        let (Some(node), Some(param)) = (req["node"].as_str(), req["param"].as_str()) else {
            return Err(EditError::Invalid(
                "the request needs \"node\" and \"param\"".into(),
            ));
        };
        let targets = self.targets();
        let Some((ty, _)) = targets.params.get(&(node.to_string(), param.to_string())) else {
            return Err(EditError::NotFound(format!(
                "{node}.{param} is not a numeric, boolean or choice parameter of a node in the recipe"
            )));
        };
        let value = match &req["value"] {
            Json::Null => None,
            v => Some(toml_value(ty, v).map_err(|e| EditError::Invalid(format!("{node}.{param}: {e}")))?),
        };
        let _lock = self.write.lock().unwrap();
        let text = read_recipe(&targets.recipe)?;
        let new = set_param(&text, node, param, value.clone())?;
        crate::store::write_atomic(&targets.recipe, new.as_bytes())
            .map_err(|e| EditError::Io(format!("cannot write {}: {e}", targets.recipe.display())))?;
        let shown = value.map(|v| v.to_string().trim().to_string());
        Ok(Reply {
            body: json!({"ok": true, "node": node, "param": param, "value": shown}),
            event: json!({"what": "param", "target": format!("{node}.{param}"), "value": shown}),
        })
    }

    /// Edits a list of parts in the recipe for a part clicked on the page: `"do"` is `front`
    /// or `back` (a painting order: the part painted last or first, every part named) or
    /// `toggle` (a set of parts: the part added or taken away; an empty set is unset).
    pub fn parts(&self, request: &[u8]) -> Result<Reply, EditError> {
        let req: Json = serde_json::from_slice(request)
            .map_err(|e| EditError::Invalid(format!("not a JSON request: {e}")))?;
        let (Some(node), Some(param), Some(part), Some(what)) = (
            req["node"].as_str(),
            req["param"].as_str(),
            req["part"].as_str(),
            req["do"].as_str(),
        ) else {
            return Err(EditError::Invalid(
                "the request needs \"node\", \"param\", \"part\" and \"do\"".into(),
            ));
        };
        let targets = self.targets();
        let Some(t) = targets.parts.iter().find(|t| t.node == node && t.param == param) else {
            return Err(EditError::NotFound(format!(
                "{node}.{param} is not a list of parts the page edits"
            )));
        };
        let list = parts_edited(t, part, what)?;
        let value = (!list.is_empty()).then(|| {
            let mut a = toml_edit::Array::new();
            a.extend(list.iter().map(String::as_str));
            toml_edit::Value::Array(a)
        });
        let _lock = self.write.lock().unwrap();
        let text = read_recipe(&targets.recipe)?;
        let new = set_param(&text, node, param, value.clone())?;
        crate::store::write_atomic(&targets.recipe, new.as_bytes())
            .map_err(|e| EditError::Io(format!("cannot write {}: {e}", targets.recipe.display())))?;
        let shown = value.map(|v| v.to_string().trim().to_string());
        Ok(Reply {
            body: json!({"ok": true, "node": node, "param": param, "value": shown, "parts": list}),
            event: json!({"what": "param", "target": format!("{node}.{param}"), "value": shown}),
        })
    }

    /// Adds a named colour to a painted file's colour table, in the recipe.
    pub fn region(&self, request: &[u8]) -> Result<Reply, EditError> {
        let req: Json = serde_json::from_slice(request)
            .map_err(|e| EditError::Invalid(format!("not a JSON request: {e}")))?;
        let (Some(id), Some(name), Some(color)) = (
            req["target"].as_str(),
            req["name"].as_str(),
            req["color"].as_str(),
        ) else {
            return Err(EditError::Invalid(
                "the request needs \"target\", \"name\" and \"color\"".into(),
            ));
        };
        let targets = self.targets();
        let target = targets.paint(id)?.clone();
        let valid_name = !name.is_empty()
            && name.len() <= 64
            && name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid_name {
            return Err(EditError::Invalid(format!(
                "{name:?} is not a region name (letters, digits, '-' and '_')"
            )));
        }
        let rgb = crate::graph::parse_color(color).map_err(EditError::Invalid)?;
        let color = hex(rgb);
        if target.regions.contains_key(name) {
            return Err(EditError::Invalid(format!("{id} already has a region {name}")));
        }
        if color == target.blank {
            return Err(EditError::Invalid(format!(
                "{color} is the paper's colour (blank)"
            )));
        }
        if let Some((other, _)) = target.regions.iter().find(|(_, c)| **c == color) {
            return Err(EditError::Invalid(format!("{color} is already region {other}")));
        }
        let _lock = self.write.lock().unwrap();
        let text = read_recipe(&targets.recipe)?;
        let new = add_region(
            &text,
            &target.node,
            &target.colors_param,
            &target.regions,
            name,
            &color,
        )?;
        crate::store::write_atomic(&targets.recipe, new.as_bytes())
            .map_err(|e| EditError::Io(format!("cannot write {}: {e}", targets.recipe.display())))?;
        Ok(Reply {
            body: json!({"ok": true, "target": id, "name": name, "color": color}),
            event: json!({"what": "region", "target": id, "name": name, "color": color}),
        })
    }
}

/// The list of a parts target after doing `what` to `part`.
pub fn parts_edited(t: &PartsTarget, part: &str, what: &str) -> Result<Vec<String>, EditError> {
    if !t.all.iter().any(|p| p == part) {
        return Err(EditError::Invalid(format!(
            "{part:?} is not a part of {}.{}",
            t.node, t.param
        )));
    }
    let mut list = t.current.clone();
    match (t.edit, what) {
        (PartsEdit::Order, "front" | "back") => {
            if list.is_empty() {
                list = t.all.clone();
            }
            list.retain(|p| p != part);
            if what == "front" {
                list.push(part.to_string());
            } else {
                list.insert(0, part.to_string());
            }
        }
        (PartsEdit::Set { .. }, "toggle") => {
            if list.iter().any(|p| p == part) {
                list.retain(|p| p != part);
            } else {
                list.push(part.to_string());
            }
        }
        _ => {
            return Err(EditError::Invalid(format!(
                "{}.{} cannot do {what:?} (an order: front or back; a set: toggle)",
                t.node, t.param
            )))
        }
    }
    Ok(list)
}

fn read_recipe(path: &Path) -> Result<String, EditError> {
    std::fs::read_to_string(path).map_err(|e| EditError::Io(format!("cannot read {}: {e}", path.display())))
}

/// A JSON value as the TOML value of a parameter of type `ty`, checked as `stylfab check`
/// checks the recipe (type and range).
pub fn toml_value(ty: &ParamType, v: &Json) -> Result<toml_edit::Value, String> {
    let raw = match v {
        Json::Bool(b) => Raw::Bool(*b),
        Json::Number(n) if n.is_i64() => Raw::Int(n.as_i64().unwrap_or_default()),
        Json::Number(n) => Raw::Float(n.as_f64().unwrap_or(f64::NAN)),
        Json::String(s) => Raw::Str(s.clone()),
        other => return Err(format!("{other} is not a parameter value")),
    };
    let item = Item {
        loc: Loc {
            file: Default::default(),
            line: 0,
            col: 0,
        },
        value: raw.clone(),
    };
    crate::graph::convert_param(ty, &item)?;
    Ok(match (ty, raw) {
        (_, Raw::Bool(b)) => b.into(),
        // a float parameter given a whole number stays a float in the recipe
        (ParamType::Float { .. } | ParamType::Length { .. } | ParamType::Turn { .. }, Raw::Int(i)) => {
            (i as f64).into()
        }
        (_, Raw::Int(i)) => i.into(),
        (_, Raw::Float(f)) => f.into(),
        (_, Raw::Str(s)) => s.into(),
        _ => unreachable!("only scalars are converted"),
    })
}

/// The node's table in the recipe document, made (as `[nodes.<node>]`) when missing.
fn node_table<'d>(
    doc: &'d mut toml_edit::DocumentMut,
    node: &str,
) -> Result<&'d mut dyn toml_edit::TableLike, EditError> {
    let root = doc.as_table_mut();
    if !root.contains_key("nodes") {
        let mut t = toml_edit::Table::new();
        t.set_implicit(true);
        root.insert("nodes", toml_edit::Item::Table(t));
    }
    let nodes = root["nodes"]
        .as_table_like_mut()
        .ok_or_else(|| EditError::Invalid("the recipe's `nodes` is not a table".into()))?;
    if !nodes.contains_key(node) {
        nodes.insert(node, toml_edit::Item::Table(toml_edit::Table::new()));
    }
    nodes
        .get_mut(node)
        .and_then(|n| n.as_table_like_mut())
        .ok_or_else(|| EditError::Invalid(format!("nodes.{node} in the recipe is not a table")))
}

fn parse_doc(text: &str) -> Result<toml_edit::DocumentMut, EditError> {
    text.parse().map_err(|e| {
        EditError::Invalid(format!(
            "the recipe is not valid TOML now, so it is not edited: {e}"
        ))
    })
}

/// The recipe text with `nodes.<node>.<param>` set to `value` (its comments, layout and the
/// value's own trailing comment kept), or removed when `value` is `None`.
pub fn set_param(
    text: &str,
    node: &str,
    param: &str,
    value: Option<toml_edit::Value>,
) -> Result<String, EditError> {
    let mut doc = parse_doc(text)?;
    let table = node_table(&mut doc, node)?;
    match value {
        Some(mut v) => match table.get_mut(param).and_then(|i| i.as_value_mut()) {
            // replaced in place: the key, the comments above it and the value's own stay
            Some(old) => {
                *v.decor_mut() = old.decor().clone();
                *old = v;
            }
            None => {
                table.insert(param, toml_edit::Item::Value(v));
            }
        },
        None => {
            table.remove(param);
        }
    }
    Ok(doc.to_string())
}

/// The recipe text with region `name` = `color` added to `nodes.<node>.<param>`: into the
/// table there when the recipe writes one, else as a table of every current region and the
/// new one (over what a recipe it extends says).
pub fn add_region(
    text: &str,
    node: &str,
    param: &str,
    current: &BTreeMap<String, String>,
    name: &str,
    color: &str,
) -> Result<String, EditError> {
    let mut doc = parse_doc(text)?;
    let table = node_table(&mut doc, node)?;
    match table.get_mut(param).and_then(|i| i.as_table_like_mut()) {
        Some(t) => {
            t.insert(name, toml_edit::value(color));
        }
        None => {
            let mut t = toml_edit::InlineTable::new();
            for (k, v) in current {
                t.insert(k, v.as_str().into());
            }
            t.insert(name, color.into());
            table.insert(param, toml_edit::Item::Value(toml_edit::Value::InlineTable(t)));
        }
    }
    Ok(doc.to_string())
}

/// Checks a painted PNG against its target (size, exact colours, no partial transparency)
/// and returns it re-encoded plainly (8-bit RGB, or RGBA when some pixel is transparent).
pub fn clean_png(bytes: &[u8], target: &PaintTarget) -> Result<Vec<u8>, EditError> {
    if bytes.len() > MAX_PNG_BYTES {
        return Err(EditError::TooLarge(format!(
            "the PNG is {} bytes, more than {MAX_PNG_BYTES}",
            bytes.len()
        )));
    }
    let bad = |why: String| EditError::Invalid(format!("{}: {why}", target.file));
    let mut reader = ImageReader::with_format(Cursor::new(bytes), ImageFormat::Png);
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(MAX_PIXELS * 8);
    reader.limits(limits);
    let decoder = reader
        .into_decoder()
        .map_err(|e| bad(format!("not a PNG: {e}")))?;
    let (w, h) = decoder.dimensions();
    if (w as usize, h as usize) != (target.width, target.height) {
        return Err(bad(format!(
            "the PNG is {w}x{h} px; it must be {}x{} px, over the photo",
            target.width, target.height
        )));
    }
    let img = image::DynamicImage::from_decoder(decoder).map_err(|e| bad(format!("not a PNG: {e}")))?;
    clean(img.to_rgba8(), target)
}

/// Checks raw 8-bit RGB rows against the target (size, exact colours) and encodes them.
pub fn clean_rgb(bytes: &[u8], target: &PaintTarget) -> Result<Vec<u8>, EditError> {
    let want = target.width * target.height * 3;
    if bytes.len() != want {
        return Err(EditError::Invalid(format!(
            "{}: {} bytes of RGB; {}x{} px take {want}",
            target.file,
            bytes.len(),
            target.width,
            target.height
        )));
    }
    let rgba: Vec<u8> = bytes
        .chunks_exact(3)
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    let img = image::RgbaImage::from_raw(target.width as u32, target.height as u32, rgba)
        .expect("the length was checked");
    clean(img, target)
}

/// Checks pixels against the target's colours (no partial transparency) and encodes them
/// plainly: 8-bit RGB, or RGBA when some pixel is transparent.
fn clean(rgba: image::RgbaImage, target: &PaintTarget) -> Result<Vec<u8>, EditError> {
    let bad = |why: String| EditError::Invalid(format!("{}: {why}", target.file));
    let parse = |h: &String| crate::graph::parse_color(h).ok();
    let mut allowed: Vec<[u8; 3]> = target.regions.values().filter_map(parse).collect();
    allowed.extend(target.extra.iter().filter_map(parse));
    allowed.extend(parse(&target.blank));
    allowed.sort_unstable();
    let mut transparent = false;
    // the last colour found allowed: strokes are runs of one colour
    let mut last = None;
    for (i, p) in rgba.as_raw().chunks_exact(4).enumerate() {
        let (x, y) = (i % target.width, i / target.width);
        let c = [p[0], p[1], p[2]];
        match p[3] {
            0 => transparent = true,
            255 if last == Some(c) => {}
            255 if allowed.binary_search(&c).is_ok() => last = Some(c),
            255 => {
                return Err(bad(format!(
                    "pixel ({x}, {y}) is {}, which is neither a region's colour nor the paper's \
                     (a soft, anti-aliased brush?)",
                    hex(c)
                )));
            }
            a => {
                return Err(bad(format!(
                    "pixel ({x}, {y}) is partly transparent (alpha {a}): paint with a hard brush"
                )))
            }
        }
    }
    let mut out = Cursor::new(Vec::new());
    let encoded = if transparent {
        image::DynamicImage::ImageRgba8(rgba).write_to(&mut out, ImageFormat::Png)
    } else {
        image::DynamicImage::ImageRgba8(rgba)
            .to_rgb8()
            .write_to(&mut out, ImageFormat::Png)
    };
    encoded.map_err(|e| EditError::Io(format!("cannot encode the PNG: {e}")))?;
    Ok(out.into_inner())
}

/// The backup of a painted file beside it: `scribbles.png` keeps `scribbles.bak.png` (still
/// a PNG, so any viewer opens it).
pub fn backup_path(path: &Path) -> PathBuf {
    let mut name = path.file_stem().unwrap_or_default().to_os_string();
    name.push(".bak");
    if let Some(ext) = path.extension() {
        name.push(".");
        name.push(ext);
    }
    path.with_file_name(name)
}

/// Writes `bytes` over `path` atomically, first keeping what was there as its backup.
fn write_with_backup(path: &Path, bytes: &[u8]) -> Result<(), EditError> {
    let io = |e: std::io::Error| EditError::Io(format!("cannot write {}: {e}", path.display()));
    match std::fs::read(path) {
        Ok(old) if old != bytes => crate::store::write_atomic(&backup_path(path), &old).map_err(io)?,
        Ok(_) => return Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => return Err(io(e)),
    }
    crate::store::write_atomic(path, bytes).map_err(io)
}

/// The value a page's control shows for a parameter, as JSON (lengths as written).
pub fn control_value(v: &ParamValue) -> Json {
    match v {
        ParamValue::Int(i) => json!(i),
        ParamValue::Float(f) => json!(f),
        ParamValue::Bool(b) => json!(b),
        ParamValue::Choice(c) => json!(c),
        ParamValue::Length(l) => match l.unit {
            stylfab_nodes::api::LengthUnit::Mm => json!(l.value),
            stylfab_nodes::api::LengthUnit::Px => json!(l.to_string()),
        },
        other => json!(other.to_string()),
    }
}

/// Raster outputs downstream of a node worth laying over its painting: label maps and masks
/// of the photo's aspect, nearest first, at most `n`.
pub fn overlays(graph: &Graph, result: &RunResult, node: usize, n: usize) -> Vec<(usize, &'static str)> {
    let mut out = Vec::new();
    for (i, values) in descendants_with_values(graph, result, node) {
        for spec in graph.nodes[i].kind.outputs {
            if let Some(Value::Labels(_) | Value::Mask(_)) = values.get(spec.name).map(|v| &**v) {
                out.push((i, spec.name));
            }
        }
    }
    out.truncate(n);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const RECIPE: &str = "# the demo\n[nodes.dark]\nkind = \"threshold\"\n# the level\nlevel = 0.45 # half-way\n\n[nodes.soft]\nkind = \"gaussian-blur\"\n";

    #[test]
    fn setting_a_parameter_keeps_comments_and_layout() {
        let out = set_param(RECIPE, "dark", "level", Some(0.5.into())).unwrap();
        assert_eq!(
            out,
            RECIPE.replace("level = 0.45 # half-way", "level = 0.5 # half-way")
        );
        // a parameter not yet written goes into its node's table
        let out = set_param(RECIPE, "soft", "sigma", Some(2.0.into())).unwrap();
        assert!(
            out.ends_with("[nodes.soft]\nkind = \"gaussian-blur\"\nsigma = 2.0\n"),
            "{out}"
        );
        assert!(out.starts_with("# the demo\n[nodes.dark]"));
        // a node the recipe does not write (it extends another): a table of its own
        let out = set_param(RECIPE, "gray", "method", Some("luma".into())).unwrap();
        assert!(out.ends_with("[nodes.gray]\nmethod = \"luma\"\n"), "{out}");
        // reset: the entry goes, the rest stays
        let out = set_param(RECIPE, "dark", "level", None).unwrap();
        assert_eq!(out, RECIPE.replace("# the level\nlevel = 0.45 # half-way\n", ""));
        assert!(matches!(
            set_param("[nodes\n", "a", "b", None),
            Err(EditError::Invalid(_))
        ));
    }

    #[test]
    fn values_are_checked_against_the_spec() {
        let ty = ParamType::Float { min: 0.0, max: 1.0 };
        assert_eq!(toml_value(&ty, &json!(0.25)).unwrap().to_string(), "0.25");
        assert_eq!(toml_value(&ty, &json!(1)).unwrap().to_string(), "1.0");
        assert!(toml_value(&ty, &json!(1.5)).unwrap_err().contains("out of range"));
        assert!(toml_value(&ty, &json!("x")).is_err());
        assert!(toml_value(&ty, &json!([1])).is_err());
        let int = ParamType::Int { min: 1, max: 9 };
        assert!(toml_value(&int, &json!(2.5)).is_err());
        assert_eq!(toml_value(&int, &json!(3)).unwrap().to_string(), "3");
        let choice = ParamType::Choice(&["a", "b"]);
        assert!(toml_value(&choice, &json!("c")).is_err());
        let len = ParamType::Length { min: 0.0, max: 10.0 };
        assert_eq!(toml_value(&len, &json!("3 px")).unwrap().to_string(), "\"3 px\"");
        assert!(toml_value(&ParamType::Bool, &json!(1)).is_err());
    }

    #[test]
    fn a_region_goes_into_the_table_the_recipe_writes_or_a_new_whole_one() {
        let text = "[nodes.s]\nkind = \"k\"\n\n[nodes.s.regions]\n# fur\nfur = \"#c8965a\"\n";
        let current = BTreeMap::from([("fur".to_string(), "#c8965a".to_string())]);
        let out = add_region(text, "s", "regions", &current, "sky", "#80c0ff").unwrap();
        assert_eq!(out, format!("{text}sky = \"#80c0ff\"\n"));
        let out = add_region(
            "[nodes.s]\nkind = \"k\"\n",
            "s",
            "regions",
            &current,
            "sky",
            "#80c0ff",
        )
        .unwrap();
        assert!(
            out.contains("regions = { fur = \"#c8965a\", sky = \"#80c0ff\" }"),
            "{out}"
        );
    }

    fn target(dir: &Path) -> PaintTarget {
        PaintTarget {
            id: "s.path".into(),
            node: "s".into(),
            param: "path".into(),
            file: "s.png".into(),
            path: dir.join("s.png"),
            width: 4,
            height: 3,
            photo: (4, 3),
            px_per_mm: 1.0,
            blank: "#ffffff".into(),
            regions: BTreeMap::from([("sky".to_string(), "#80c0ff".to_string())]),
            colors_param: "regions".into(),
            extra: vec!["#102030".into()],
            refused: None,
            overlays: Vec::new(),
        }
    }

    fn png(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 4]) -> Vec<u8> {
        let img = image::RgbaImage::from_fn(w, h, |x, y| image::Rgba(f(x, y)));
        let mut out = Cursor::new(Vec::new());
        img.write_to(&mut out, ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[test]
    fn painted_pngs_must_fit_the_photo_and_the_regions() {
        let dir = tempfile::tempdir().unwrap();
        let t = target(dir.path());
        let ok = png(4, 3, |x, _| match x {
            0 => [0x80, 0xc0, 0xff, 255],
            1 => [0x10, 0x20, 0x30, 255],
            _ => [255, 255, 255, 255],
        });
        let clean = clean_png(&ok, &t).unwrap();
        let img = image::load_from_memory(&clean).unwrap();
        assert!(matches!(img, image::DynamicImage::ImageRgb8(_)));
        assert_eq!(img.to_rgb8().get_pixel(0, 2).0, [0x80, 0xc0, 0xff]);
        let refused = |bytes: Vec<u8>, want: &str| {
            let e = clean_png(&bytes, &t).unwrap_err();
            assert!(e.to_string().contains(want), "{e}");
        };
        refused(png(5, 3, |_, _| [255; 4]), "5x3 px; it must be 4x3");
        refused(
            png(4, 3, |x, _| [255, 255, 255 - x as u8, 255]),
            "pixel (1, 0) is #fffffe",
        );
        refused(
            png(4, 3, |_, y| [255, 255, 255, 255 - y as u8]),
            "partly transparent",
        );
        refused(b"\x89PNG\r\n\x1a\nnonsense".to_vec(), "not a PNG");
        refused(vec![0; MAX_PNG_BYTES + 1], "more than");
        // raw RGB, as the page sends it: the same checks
        let raw: Vec<u8> = (0..12)
            .flat_map(|i| if i == 5 { [0x80, 0xc0, 0xff] } else { [255; 3] })
            .collect();
        let img = image::load_from_memory(&clean_rgb(&raw, &t).unwrap())
            .unwrap()
            .to_rgb8();
        assert_eq!(img.get_pixel(1, 1).0, [0x80, 0xc0, 0xff]);
        assert!(clean_rgb(&raw[3..], &t)
            .unwrap_err()
            .to_string()
            .contains("33 bytes of RGB"));
        let mut soft = raw.clone();
        soft[0] = 254;
        assert!(clean_rgb(&soft, &t)
            .unwrap_err()
            .to_string()
            .contains("pixel (0, 0) is #feffff"));
        // transparent pixels are kept (not drawn), so the file stays RGBA
        let clear = clean_png(&png(4, 3, |_, _| [0, 0, 0, 0]), &t).unwrap();
        assert!(matches!(
            image::load_from_memory(&clear).unwrap(),
            image::DynamicImage::ImageRgba8(_)
        ));
    }

    #[test]
    fn a_write_keeps_the_previous_version() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.png");
        write_with_backup(&path, b"one").unwrap();
        assert!(!backup_path(&path).exists());
        assert_eq!(backup_path(&path), dir.path().join("s.bak.png"));
        write_with_backup(&path, b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert_eq!(std::fs::read(backup_path(&path)).unwrap(), b"one");
    }

    #[test]
    fn tokens_are_fresh_and_checked() {
        let a = new_token();
        assert_eq!(a.len(), 32);
        assert_ne!(a, new_token());
        let e = Editor::new(a.clone());
        assert!(e.check_token(Some(&a)).is_ok());
        assert!(e.check_token(Some("x")).is_err());
        assert!(e.check_token(None).is_err());
    }
}

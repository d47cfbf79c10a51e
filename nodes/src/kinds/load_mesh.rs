//! `load-mesh`: read an OBJ, glTF/GLB or PartNet folder into a z-up triangle mesh split into
//! named parts.
//!
//! OBJ (via `tobj`): a part per `o`/`g` name (faces of the same name are one part, in order of
//! first appearance); polygons are fan-triangulated; `mtllib`/`usemtl` are ignored, so no
//! `.mtl` file is needed. glTF 2.0 (via `gltf`), binary `.glb` or `.gltf` JSON, its buffers
//! in the GLB's BIN chunk, in base64 `data:` URIs or in files beside it (relative URIs,
//! percent-decoded, that stay in the file's folder: no absolute paths, no `..`, no scheme
//! but `data:`; the engine reads them, keys the node on them and watches them; images are
//! not read): a part per mesh-carrying node of the default scene, the node's world matrix
//! (the product of the transforms down the hierarchy) applied, the part named after the
//! node, else its mesh, else `Object_<node index>`; repeated names get `.2`, `.3`, ...
//! Triangle lists, strips and fans are read, points and lines skipped.
//!
//! PartNet's layout (`path` names the folder): `result.json`, a list of nested nodes (`text`
//! or `name`, `id`, optional `objs`, the names of files `objs/<name>.obj`, and `children`),
//! gives a part per node `partnet_level` levels below the root (1: the root's children, the
//! chair's back, seat and base; a branch that ends sooner gives its last node), named after
//! its `text` (else `name`, else `part_<id>`) with repeats numbered as above, holding the
//! triangles of every obj file in its subtree. PartNet's meshes are y-up like other OBJs.
//!
//! Then, in this order: `split` breaks the listed parts into connected components (triangles
//! sharing a vertex position), named `<part>-1`, `<part>-2`, ... in the order of their first
//! triangle; `merge` entries `"new=a+b+c"` join parts into one named `new` (at the place of
//! the first); the y-up to z-up turn `(x, y, z) -> (x, -z, y)` (a rotation, so the frame
//! stays right-handed); centring of the bounding box on the origin; uniform scaling.
//!
//! Hostile files fail with the file named: non-finite coordinates (also after the
//! transforms), vertex indices out of range, no faces, buffer URIs or obj names that leave
//! the folder. Faces with a repeated vertex or zero area are dropped. The run's limits
//! (`max_mesh_faces`, `max_mesh_vertices`, `max_parts`) are checked while reading, before
//! the large buffers are built, and again after `split`.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

use glam::{Mat4, Vec3};
use serde_json::json;

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "load-mesh",
    version: 3,
    doc: "read an OBJ, glTF/GLB or PartNet folder into a z-up triangle mesh split into named parts",
    inputs: &[],
    outputs: &[
        PortSpec::new(
            "mesh",
            PortType::Mesh,
            "the triangle mesh, z up, with its named parts",
        ),
        PortSpec::new(
            "parts",
            PortType::Data,
            "per part: name, triangle and vertex counts, bounding box (after all transforms)",
        ),
    ],
    params: &[
        ParamSpec {
            name: "path",
            ty: ParamType::Files {
                in_folder: Some("result.json"),
                companions: named_files,
            },
            default: Default::Required,
            unit: "",
            doc: "the mesh, relative to the recipe: OBJ, GLB, glTF (its .bin buffers beside it), \
                  or a PartNet folder (result.json and objs/)",
        },
        ParamSpec {
            name: "format",
            ty: ParamType::Choice(&["auto", "obj", "gltf", "partnet"]),
            default: Default::Choice("auto"),
            unit: "",
            doc: "file format; auto: GLB magic or a JSON object means glTF, a JSON list PartNet's \
                  result.json, else OBJ",
        },
        ParamSpec {
            name: "partnet_level",
            ty: ParamType::Int { min: 0, max: 64 },
            default: Default::Int(1),
            unit: "",
            doc: "PartNet: the hierarchy level that makes the parts (0 the whole object, 1 the root's \
                  children, ...; a branch ending sooner gives its last node; 64 the leaves)",
        },
        ParamSpec {
            name: "up",
            ty: ParamType::Choice(&["y", "z"]),
            default: Default::Choice("y"),
            unit: "",
            doc: "the file's up axis; y-up is turned to z-up as (x, y, z) -> (x, -z, y)",
        },
        ParamSpec {
            name: "center",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "move the bounding-box centre to the origin",
        },
        ParamSpec {
            name: "scale",
            ty: ParamType::Float { min: 1e-9, max: 1e9 },
            default: Default::Float(1.0),
            unit: "",
            doc: "uniform scale applied last (after centring)",
        },
        ParamSpec {
            name: "split",
            ty: ParamType::Names,
            default: Default::Empty,
            unit: "",
            doc: "parts to split into connected components, named <part>-1, <part>-2, ...",
        },
        ParamSpec {
            name: "merge",
            ty: ParamType::Names,
            default: Default::Empty,
            unit: "",
            doc: "parts to join, each entry \"new=a+b\" (applied after split)",
        },
    ],
    run,
};

/// One part while loading: its own vertices and triangles indexing them.
#[derive(Clone, Debug, Default)]
struct Part {
    name: String,
    vertices: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
}

fn run(_inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let limits = &ctx.limits;
    let file = params.file("path")?;
    let bytes: &[u8] = &file.bytes;
    if bytes.is_empty() {
        return Err(NodeError::new(format!(
            "cannot read {:?}: the file is empty",
            file.path
        )));
    }
    let format = match params.choice("format")? {
        "obj" => Format::Obj,
        "gltf" => Format::Gltf,
        "partnet" => Format::PartNet,
        _ => detect(bytes),
    };
    let named = |rel: &str| params.companion("path", rel).map(|f| f.bytes.clone());
    let parts = match format {
        Format::Gltf => read_gltf(bytes, limits, &named),
        Format::Obj => read_obj(bytes, limits),
        Format::PartNet => read_partnet(bytes, params.int("partnet_level")?, limits, &named),
    }
    .map_err(|why| NodeError::new(format!("cannot read {:?}: {why}", file.path)))?;
    let mut parts = check(parts).map_err(|why| NodeError::new(format!("{:?}: {why}", file.path)))?;
    let split = params.names("split")?;
    if !split.is_empty() {
        parts = split_parts(parts, split)?;
        limits
            .check_mesh("after split the mesh", 0, 0, parts.len() as u64)
            .map_err(|e| NodeError::new(format!("{:?}: {e}", file.path)))?;
    }
    let merge = params.names("merge")?;
    if !merge.is_empty() {
        parts = merge_parts(parts, merge)?;
    }
    let mut mesh = assemble(&parts);
    if params.choice("up")? == "y" {
        for v in &mut mesh.vertices {
            *v = [v[0], -v[2], v[1]];
        }
    }
    if params.bool("center")? {
        let (lo, hi) = bounds(&mesh.vertices);
        let c = [
            (lo[0] + hi[0]) / 2.0,
            (lo[1] + hi[1]) / 2.0,
            (lo[2] + hi[2]) / 2.0,
        ];
        for v in &mut mesh.vertices {
            for k in 0..3 {
                v[k] -= c[k];
            }
        }
    }
    let scale = params.float("scale")? as f32;
    if scale != 1.0 {
        for v in &mut mesh.vertices {
            for x in v.iter_mut() {
                *x *= scale;
            }
        }
    }
    if let Some(i) = mesh
        .vertices
        .iter()
        .position(|v| v.iter().any(|x| !x.is_finite()))
    {
        return Err(NodeError::new(format!(
            "{:?}: vertex {i} is not finite after centring and scaling; the coordinates are too large",
            file.path
        )));
    }
    let info = summary(&mesh);
    Ok(Outputs::from([
        ("mesh", Value::Mesh(mesh)),
        ("parts", Value::Data(info)),
    ]))
}

/// What a mesh file holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Obj,
    Gltf,
    PartNet,
}

/// A GLB (magic "glTF") or a glTF JSON document (first non-blank '{'), PartNet's
/// `result.json` (first non-blank '['), else OBJ.
fn detect(bytes: &[u8]) -> Format {
    if bytes.starts_with(b"glTF") {
        return Format::Gltf;
    }
    let body = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    match body.iter().find(|b| !b.is_ascii_whitespace()) {
        Some(b'{') => Format::Gltf,
        Some(b'[') => Format::PartNet,
        _ => Format::Obj,
    }
}

/// The files a mesh file names (the engine reads them): a glTF's external buffers,
/// PartNet's obj files. A glTF too broken to list its buffers names none: reading it then
/// says what is wrong.
fn named_files(bytes: &[u8]) -> Result<Vec<String>, String> {
    match detect(bytes) {
        Format::Obj => Ok(Vec::new()),
        Format::PartNet => {
            let tree = partnet_tree(bytes)?;
            let mut files = Vec::new();
            for node in &tree {
                node.obj_files(&mut files);
            }
            Ok(files)
        }
        Format::Gltf => {
            let Some(doc) =
                gltf_json(bytes).and_then(|j| serde_json::from_slice::<serde_json::Value>(j).ok())
            else {
                return Ok(Vec::new());
            };
            let mut files = Vec::new();
            for (i, buffer) in doc["buffers"].as_array().into_iter().flatten().enumerate() {
                if let Some(uri) = buffer["uri"].as_str() {
                    files.extend(buffer_file(uri).map_err(|why| uri_error(i, uri, &why))?);
                }
            }
            Ok(files)
        }
    }
}

fn uri_error(buffer: usize, uri: &str, why: &str) -> String {
    let shown: String = uri.chars().take(60).collect();
    format!("buffer {buffer}'s URI {shown:?} {why}")
}

/// The file a glTF buffer URI names, relative to the glTF's folder and percent-decoded;
/// `None` for a `data:` URI. Errors say why the URI is refused.
fn buffer_file(uri: &str) -> Result<Option<String>, String> {
    if uri.starts_with("data:") {
        return Ok(None);
    }
    let colon = uri.find(':');
    let first_special = uri.find(['/', '?', '#']);
    if let Some(c) = colon.filter(|&c| first_special.is_none_or(|s| c < s)) {
        let scheme = &uri[..c];
        let is_scheme = scheme.starts_with(|ch: char| ch.is_ascii_alphabetic())
            && scheme
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || matches!(ch, '+' | '-' | '.'));
        if is_scheme && scheme.len() == 1 {
            return Err("is an absolute path; load-mesh reads buffers beside the file only".into());
        }
        if is_scheme {
            return Err(format!(
                "has the scheme {scheme}:; load-mesh reads data: URIs and relative paths to files beside \
                 the file only"
            ));
        }
    }
    let path = uri.split(['?', '#']).next().unwrap_or("");
    let path = percent_decode(path).ok_or("has a broken percent escape or is not UTF-8 once decoded")?;
    if path.is_empty() {
        return Err("names no file".into());
    }
    if path.starts_with('/') {
        return Err("is an absolute path; load-mesh reads buffers beside the file only".into());
    }
    if path.contains('\\') {
        return Err("has a backslash; a URI separates folders with /".into());
    }
    if path.split('/').any(|seg| seg == "..") {
        return Err(
            "leaves the file's folder through \"..\"; load-mesh reads buffers beside the file only".into(),
        );
    }
    Ok(Some(path))
}

/// Decodes `%XX` escapes (RFC 3986); `None` for a broken escape or bytes that are not UTF-8.
fn percent_decode(text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes.get(i + 1..i + 3)?;
            if !hex.iter().all(u8::is_ascii_hexdigit) {
                return None;
            }
            out.push(u8::from_str_radix(std::str::from_utf8(hex).ok()?, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Checks the totals read so far against the limits, as "the file has ...".
fn check_totals(limits: &Limits, faces: usize, vertices: usize, parts: usize) -> Result<(), String> {
    limits
        .check_mesh("the file", faces as u64, vertices as u64, parts as u64)
        .map_err(|e| e.message)
}

fn read_obj(bytes: &[u8], limits: &Limits) -> Result<Vec<Part>, String> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ..std::default::Default::default()
    };
    let mut reader = std::io::BufReader::new(bytes);
    // materials are not needed: every mtllib resolves to an empty library
    let (models, _materials) =
        tobj::load_obj_buf(&mut reader, &options, |_| Ok(std::default::Default::default()))
            .map_err(|e| format!("not a valid OBJ file ({e})"))?;
    let faces: usize = models.iter().map(|m| m.mesh.indices.len() / 3).sum();
    let vertices: usize = models.iter().map(|m| m.mesh.positions.len() / 3).sum();
    check_totals(limits, faces, vertices, 0)?;
    let mut parts: Vec<Part> = Vec::new();
    let mut by_name: HashMap<String, usize> = HashMap::new();
    for (index, model) in models.into_iter().enumerate() {
        let m = model.mesh;
        if m.indices.is_empty() {
            continue;
        }
        let name = match model.name.trim() {
            "" | "unnamed_object" => format!("Object_{index}"),
            n => n.to_string(),
        };
        let slot = *by_name.entry(name.clone()).or_insert_with(|| {
            parts.push(Part {
                name,
                ..std::default::Default::default()
            });
            parts.len() - 1
        });
        if parts.len() as u64 > limits.max_parts {
            return Err(format!(
                "the file has more than {} parts (objects and groups), more than limits.max_parts",
                limits.max_parts
            ));
        }
        let part = &mut parts[slot];
        let base = part.vertices.len() as u32;
        let n = (m.positions.len() / 3) as u32;
        part.vertices
            .extend(m.positions.chunks_exact(3).map(|p| [p[0], p[1], p[2]]));
        for t in m.indices.chunks_exact(3) {
            if t.iter().any(|&i| i >= n) {
                return Err(format!(
                    "a face of {:?} has a vertex index out of range",
                    part.name
                ));
            }
            part.triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    Ok(parts)
}

/// A node of PartNet's `result.json` hierarchy.
#[derive(Debug, Default)]
struct PartNetNode {
    /// `text`, else `name`, else `part_<id>`.
    name: String,
    /// Its own obj files, by name (`objs/<name>.obj`).
    objs: Vec<String>,
    children: Vec<PartNetNode>,
}

impl PartNetNode {
    /// The obj files of this node's subtree, as paths relative to the folder, each once.
    fn obj_files(&self, out: &mut Vec<String>) {
        for name in &self.objs {
            let file = format!("objs/{name}.obj");
            if !out.contains(&file) {
                out.push(file);
            }
        }
        for c in &self.children {
            c.obj_files(out);
        }
    }

    /// The nodes that make parts: those `level` levels down, or the last node of a branch
    /// that ends sooner.
    fn parts_at<'a>(&'a self, level: i64, out: &mut Vec<&'a PartNetNode>) {
        if level <= 0 || self.children.is_empty() {
            out.push(self);
        } else {
            for c in &self.children {
                c.parts_at(level - 1, out);
            }
        }
    }
}

/// Parses PartNet's `result.json`: a list of root nodes. Obj names must be plain file names
/// (no `/`, `\`, `.` or `..`), since they become paths in `objs/`.
fn partnet_tree(bytes: &[u8]) -> Result<Vec<PartNetNode>, String> {
    let doc: serde_json::Value =
        serde_json::from_slice(bytes).map_err(|e| format!("not a PartNet result.json: not JSON ({e})"))?;
    let roots = doc
        .as_array()
        .ok_or("not a PartNet result.json: not a list of nodes")?;
    fn node(v: &serde_json::Value, at: &str) -> Result<PartNetNode, String> {
        let obj = v
            .as_object()
            .ok_or_else(|| format!("not a PartNet result.json: {at} is not an object"))?;
        let text = |k: &str| {
            obj.get(k)
                .and_then(|t| t.as_str())
                .map(str::trim)
                .filter(|t| !t.is_empty())
        };
        let id = obj.get("id").map_or_else(|| "?".to_string(), |i| i.to_string());
        let name = text("text")
            .or(text("name"))
            .map_or_else(|| format!("part_{id}"), str::to_string);
        let mut objs = Vec::new();
        for o in obj.get("objs").and_then(|o| o.as_array()).into_iter().flatten() {
            let file = o.as_str().unwrap_or("");
            if file.is_empty() || file.contains(['/', '\\']) || file == "." || file == ".." {
                return Err(format!(
                    "node {id} ({name:?}) lists objs entry {o}, which is not a file name in objs/"
                ));
            }
            objs.push(file.to_string());
        }
        let mut children = Vec::new();
        for (k, c) in obj
            .get("children")
            .and_then(|c| c.as_array())
            .into_iter()
            .flatten()
            .enumerate()
        {
            children.push(node(c, &format!("child {k} of node {id}"))?);
        }
        Ok(PartNetNode { name, objs, children })
    }
    roots
        .iter()
        .enumerate()
        .map(|(k, r)| node(r, &format!("root {k}")))
        .collect()
}

/// Reads PartNet's layout: a part per node `level` levels below the root (see the module
/// doc), the triangles of its subtree's obj files concatenated.
fn read_partnet(bytes: &[u8], level: i64, limits: &Limits, named: &Named) -> Result<Vec<Part>, String> {
    let tree = partnet_tree(bytes)?;
    let mut chosen = Vec::new();
    for root in &tree {
        root.parts_at(level, &mut chosen);
    }
    let mut parts: Vec<Part> = Vec::new();
    let mut names: HashMap<String, usize> = HashMap::new();
    let (mut faces, mut vertices) = (0usize, 0usize);
    for node in chosen {
        let mut files = Vec::new();
        node.obj_files(&mut files);
        let mut part = Part::default();
        for file in files {
            let data = named(&file).ok_or_else(|| {
                format!("{file} was not read (the engine reads the obj files result.json names)")
            })?;
            for p in read_obj(&data, limits).map_err(|why| format!("{file}: {why}"))? {
                let base = part.vertices.len() as u32;
                faces += p.triangles.len();
                vertices += p.vertices.len();
                check_totals(limits, faces, vertices, parts.len() + 1)?;
                part.vertices.extend(p.vertices);
                part.triangles
                    .extend(p.triangles.iter().map(|t| t.map(|v| v + base)));
            }
        }
        if part.triangles.is_empty() {
            continue;
        }
        let count = names.entry(node.name.clone()).or_insert(0);
        *count += 1;
        part.name = if *count == 1 {
            node.name.clone()
        } else {
            format!("{}.{count}", node.name)
        };
        parts.push(part);
    }
    Ok(parts)
}

/// The bytes of a `data:` URI with base64 content.
fn data_uri(uri: &str) -> Option<Vec<u8>> {
    let rest = uri.strip_prefix("data:")?;
    let (head, body) = rest.split_once(',')?;
    if !head.ends_with(";base64") {
        return None;
    }
    base64_decode(body)
}

/// Standard base64 (RFC 4648), padding optional; `None` on any other character.
fn base64_decode(text: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(text.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in text.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            b'=' => break,
            _ => return None,
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// The JSON document of a glTF: the first chunk of a GLB, else the whole file.
fn gltf_json(bytes: &[u8]) -> Option<&[u8]> {
    if !bytes.starts_with(b"glTF") {
        return Some(bytes);
    }
    let len = u32::from_le_bytes(bytes.get(12..16)?.try_into().ok()?) as usize;
    if bytes.get(16..20)? != b"JSON" {
        return None;
    }
    bytes.get(20..20usize.checked_add(len)?)
}

/// Checks what the `gltf` crate's validation indexes without checking (found by fuzzing:
/// a primitive's POSITION accessor index beyond the accessors panicked inside `gltf-json`).
fn precheck_gltf(bytes: &[u8]) -> Result<(), String> {
    let Some(doc) = gltf_json(bytes).and_then(|j| serde_json::from_slice::<serde_json::Value>(j).ok()) else {
        return Ok(()); // not JSON: the gltf crate says why
    };
    let accessors = doc["accessors"].as_array().map_or(0, Vec::len) as u64;
    for (m, mesh) in doc["meshes"].as_array().into_iter().flatten().enumerate() {
        for (k, p) in mesh["primitives"].as_array().into_iter().flatten().enumerate() {
            let attributes = p["attributes"].as_object().into_iter().flatten();
            let named = attributes.map(|(n, i)| (n.as_str(), i));
            for (name, index) in named.chain(p.get("indices").map(|i| ("indices", i))) {
                if index.as_u64().is_some_and(|i| i >= accessors) {
                    return Err(format!(
                        "not a valid glTF file (primitive {k} of mesh {m}: {name} names accessor {index}, \
                         but there are {accessors})"
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Reads a glTF/GLB file. The `gltf` crate still panics on some malformed documents that
/// the pre-check does not see (one fuzz finding, `fuzz/regressions/gltf/`), so its panics
/// are turned into a clear error about the file instead of a node failing with a panic.
fn read_gltf(bytes: &[u8], limits: &Limits, named: &Named) -> Result<Vec<Part>, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| read_gltf_checked(bytes, limits, named))).unwrap_or_else(
        |_| Err("not a valid glTF file (the glTF reader rejected its structure: an index, accessor or reference is inconsistent)".to_string()),
    )
}

/// The bytes of a file the mesh file names, by its path relative to the mesh file's folder
/// (as [`named_files`] lists it), if the engine read it.
type Named<'a> = dyn Fn(&str) -> Option<Arc<Vec<u8>>> + 'a;

fn read_gltf_checked(bytes: &[u8], limits: &Limits, named: &Named) -> Result<Vec<Part>, String> {
    precheck_gltf(bytes)?;
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| format!("not a valid glTF file ({e})"))?;
    let mut buffers: Vec<Arc<Vec<u8>>> = Vec::new();
    for buffer in gltf.document.buffers() {
        let i = buffer.index();
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => Arc::new(
                gltf.blob
                    .clone()
                    .ok_or_else(|| format!("buffer {i} refers to a missing BIN chunk"))?,
            ),
            gltf::buffer::Source::Uri(uri) => {
                match buffer_file(uri).map_err(|why| uri_error(i, uri, &why))? {
                    None => Arc::new(
                        data_uri(uri)
                            .ok_or_else(|| uri_error(i, uri, "is a data: URI without base64 content"))?,
                    ),
                    Some(rel) => named(&rel).ok_or_else(|| {
                        format!(
                        "buffer {i}'s file {rel:?} was not read (the engine reads the files a glTF names)"
                    )
                    })?,
                }
            }
        };
        if data.len() < buffer.length() {
            return Err(format!(
                "buffer {} holds {} bytes where {} are declared",
                buffer.index(),
                data.len(),
                buffer.length()
            ));
        }
        buffers.push(data);
    }
    let scene = gltf
        .document
        .default_scene()
        .or_else(|| gltf.document.scenes().next())
        .ok_or("the file has no scene")?;
    let mut parts = Vec::new();
    let mut names: HashMap<String, usize> = HashMap::new();
    let mut stack: Vec<(gltf::Node, Mat4)> = scene
        .nodes()
        .map(|n| (n, Mat4::IDENTITY))
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    let mut depth_guard = 0usize;
    let (mut faces, mut vertices) = (0usize, 0usize);
    while let Some((node, parent)) = stack.pop() {
        depth_guard += 1;
        if depth_guard > 1_000_000 {
            return Err("the node hierarchy is too large or cyclic".into());
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            let base = node
                .name()
                .filter(|n| !n.trim().is_empty())
                .or(mesh.name().filter(|n| !n.trim().is_empty()))
                .map_or_else(|| format!("Object_{}", node.index()), |n| n.trim().to_string());
            let count = names.entry(base.clone()).or_insert(0);
            *count += 1;
            let name = if *count == 1 {
                base
            } else {
                format!("{base}.{count}")
            };
            // accessor counts bound what the part will hold: check before reading it
            for p in mesh.primitives() {
                let count = |a: Option<gltf::Accessor>| a.map_or(0, |a| a.count());
                vertices = vertices.saturating_add(count(p.get(&gltf::Semantic::Positions)));
                faces = faces
                    .saturating_add(count(p.indices()).max(count(p.get(&gltf::Semantic::Positions))) / 3);
            }
            check_totals(limits, faces, vertices, parts.len() + 1)?;
            let part = read_gltf_mesh(&mesh, world, &buffers, &name)?;
            if !part.triangles.is_empty() {
                parts.push(Part { name, ..part });
            }
        }
        let children: Vec<_> = node.children().collect();
        for child in children.into_iter().rev() {
            stack.push((child, world));
        }
    }
    Ok(parts)
}

fn read_gltf_mesh(
    mesh: &gltf::Mesh,
    world: Mat4,
    buffers: &[Arc<Vec<u8>>],
    name: &str,
) -> Result<Part, String> {
    let flip = world.determinant() < 0.0;
    let mut part = Part::default();
    for (k, primitive) in mesh.primitives().enumerate() {
        use gltf::mesh::Mode;
        let mode = primitive.mode();
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            continue;
        }
        // the gltf crate's reader panics on other types (found by fuzzing): check them first
        use gltf::accessor::{DataType, Dimensions};
        if let Some(a) = primitive.indices() {
            if !matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32)
                || a.dimensions() != Dimensions::Scalar
            {
                return Err(format!(
                    "primitive {k} of {name:?} has indices of type {:?} {:?}; glTF allows unsigned scalars",
                    a.data_type(),
                    a.dimensions()
                ));
            }
        }
        if let Some(a) = primitive.get(&gltf::Semantic::Positions) {
            if a.data_type() != DataType::F32 || a.dimensions() != Dimensions::Vec3 {
                return Err(format!(
                    "primitive {k} of {name:?} has positions of type {:?} {:?}; glTF allows float VEC3",
                    a.data_type(),
                    a.dimensions()
                ));
            }
        }
        let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| d.as_slice()));
        let positions: Vec<[f32; 3]> = reader
            .read_positions()
            .ok_or_else(|| format!("primitive {k} of {name:?} has no positions"))?
            .collect();
        let n = positions.len() as u32;
        let indices: Vec<u32> = match reader.read_indices() {
            Some(ix) => ix.into_u32().collect(),
            None => (0..n).collect(),
        };
        if let Some(&bad) = indices.iter().find(|&&i| i >= n) {
            return Err(format!(
                "primitive {k} of {name:?} has vertex index {bad}, out of range for {n} vertices"
            ));
        }
        let tris: Vec<[u32; 3]> = match mode {
            Mode::Triangles => indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
            Mode::TriangleStrip => (2..indices.len())
                .map(|i| {
                    let (a, b, c) = (indices[i - 2], indices[i - 1], indices[i]);
                    if i % 2 == 0 {
                        [a, b, c]
                    } else {
                        [b, a, c]
                    }
                })
                .collect(),
            _ => (2..indices.len())
                .map(|i| [indices[0], indices[i - 1], indices[i]])
                .collect(),
        };
        let base = part.vertices.len() as u32;
        for p in positions {
            let w = world.transform_point3(Vec3::from_array(p));
            part.vertices.push(w.to_array());
        }
        for t in tris {
            let t = if flip { [t[0], t[2], t[1]] } else { t };
            part.triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    Ok(part)
}

/// Whether a triangle has area: three distinct vertices, not all on one line.
fn has_area(v: &[[f32; 3]], t: [u32; 3]) -> bool {
    if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
        return false;
    }
    let [a, b, c] = t.map(|i| v[i as usize].map(f64::from));
    let (u, w) = ([0, 1, 2].map(|k| b[k] - a[k]), [0, 1, 2].map(|k| c[k] - a[k]));
    let n = [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ];
    n != [0.0; 3]
}

/// Drops faces without area, rejects non-finite coordinates and meshes left with no faces.
fn check(parts: Vec<Part>) -> Result<Vec<Part>, String> {
    let mut out = Vec::with_capacity(parts.len());
    let mut dropped = 0;
    for mut p in parts {
        if let Some(i) = p.vertices.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
            return Err(format!(
                "part {:?} has a non-finite vertex coordinate (vertex {i})",
                p.name
            ));
        }
        let before = p.triangles.len();
        p.triangles.retain(|&t| has_area(&p.vertices, t));
        dropped += before - p.triangles.len();
        if !p.triangles.is_empty() {
            out.push(p);
        }
    }
    if out.is_empty() {
        return Err(if dropped > 0 {
            format!("the mesh has no faces with area (all {dropped} are degenerate)")
        } else {
            "the mesh has no faces".into()
        });
    }
    Ok(out)
}

fn unknown_part(what: &str, name: &str, parts: &[Part]) -> NodeError {
    let names: Vec<&str> = parts.iter().map(|p| p.name.as_str()).collect();
    NodeError::new(format!(
        "{what} names part {name:?}, which the mesh lacks; its parts are: {}",
        names.join(", ")
    ))
}

/// Splits the named parts into connected components (triangles sharing a vertex position).
fn split_parts(parts: Vec<Part>, names: &[String]) -> Result<Vec<Part>, NodeError> {
    for n in names {
        if !parts.iter().any(|p| &p.name == n) {
            return Err(unknown_part("split", n, &parts));
        }
    }
    let mut out = Vec::new();
    for p in parts {
        if !names.contains(&p.name) {
            out.push(p);
            continue;
        }
        for (k, comp) in components(&p).into_iter().enumerate() {
            out.push(sub_part(&p, &comp, format!("{}-{}", p.name, k + 1)));
        }
    }
    let mut seen = std::collections::HashSet::new();
    for p in &out {
        if !seen.insert(p.name.as_str()) {
            return Err(NodeError::new(format!(
                "splitting gives part {:?}, a name the mesh already has",
                p.name
            )));
        }
    }
    Ok(out)
}

/// Triangle indices of each connected component, components in order of first triangle.
fn components(p: &Part) -> Vec<Vec<usize>> {
    // weld vertices by exact position, then union-find over triangles' vertices
    let mut ids: HashMap<[u32; 3], usize> = HashMap::new();
    let weld: Vec<usize> = p
        .vertices
        .iter()
        .map(|v| {
            let key = v.map(|x| if x == 0.0 { 0 } else { x.to_bits() });
            let next = ids.len();
            *ids.entry(key).or_insert(next)
        })
        .collect();
    let mut parent: Vec<usize> = (0..ids.len()).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for t in &p.triangles {
        for &v in &t[1..] {
            let a = find(&mut parent, weld[t[0] as usize]);
            let b = find(&mut parent, weld[v as usize]);
            if a != b {
                let (lo, hi) = (a.min(b), a.max(b));
                parent[hi] = lo;
            }
        }
    }
    let mut slot: HashMap<usize, usize> = HashMap::new();
    let mut comps: Vec<Vec<usize>> = Vec::new();
    for (i, t) in p.triangles.iter().enumerate() {
        let root = find(&mut parent, weld[t[0] as usize]);
        let s = *slot.entry(root).or_insert_with(|| {
            comps.push(Vec::new());
            comps.len() - 1
        });
        comps[s].push(i);
    }
    comps
}

/// The part made of some triangles of `p`, with only the vertices they use.
fn sub_part(p: &Part, tris: &[usize], name: String) -> Part {
    let mut remap: HashMap<u32, u32> = HashMap::new();
    let mut part = Part {
        name,
        ..std::default::Default::default()
    };
    for &i in tris {
        let t = p.triangles[i].map(|v| {
            *remap.entry(v).or_insert_with(|| {
                part.vertices.push(p.vertices[v as usize]);
                part.vertices.len() as u32 - 1
            })
        });
        part.triangles.push(t);
    }
    part
}

/// Joins parts per `"new=a+b"` entries; the joined part takes the place of its first member.
fn merge_parts(mut parts: Vec<Part>, entries: &[String]) -> Result<Vec<Part>, NodeError> {
    for entry in entries {
        let (new, members) = entry
            .split_once('=')
            .ok_or_else(|| NodeError::new(format!("merge entry {entry:?} is not of the form \"new=a+b\"")))?;
        let new = new.trim();
        let members: Vec<&str> = members.split('+').map(str::trim).collect();
        if new.is_empty() || members.iter().any(|m| m.is_empty()) {
            return Err(NodeError::new(format!(
                "merge entry {entry:?} is not of the form \"new=a+b\""
            )));
        }
        for m in &members {
            if !parts.iter().any(|p| p.name == *m) {
                return Err(unknown_part("merge", m, &parts));
            }
        }
        if parts
            .iter()
            .any(|p| p.name == new && !members.contains(&p.name.as_str()))
        {
            return Err(NodeError::new(format!(
                "merge entry {entry:?} names a new part {new:?} the mesh already has"
            )));
        }
        let first = parts
            .iter()
            .position(|p| members.contains(&p.name.as_str()))
            .unwrap_or(0);
        let mut joined = Part {
            name: new.to_string(),
            ..std::default::Default::default()
        };
        let mut rest = Vec::new();
        for (i, p) in parts.into_iter().enumerate() {
            if members.contains(&p.name.as_str()) {
                let base = joined.vertices.len() as u32;
                joined.vertices.extend(p.vertices);
                joined
                    .triangles
                    .extend(p.triangles.iter().map(|t| t.map(|v| v + base)));
            } else {
                rest.push((i, p));
            }
        }
        let mut out: Vec<Part> = Vec::new();
        let mut joined = Some(joined);
        for (i, p) in rest {
            if i > first {
                if let Some(j) = joined.take() {
                    out.push(j);
                }
            }
            out.push(p);
        }
        out.extend(joined);
        parts = out;
    }
    Ok(parts)
}

fn assemble(parts: &[Part]) -> Mesh {
    let mut mesh = Mesh {
        vertices: Vec::new(),
        triangles: Vec::new(),
        triangle_parts: Vec::new(),
        part_names: Vec::new(),
    };
    for (k, p) in parts.iter().enumerate() {
        let base = mesh.vertices.len() as u32;
        mesh.vertices.extend_from_slice(&p.vertices);
        mesh.triangles
            .extend(p.triangles.iter().map(|t| t.map(|v| v + base)));
        mesh.triangle_parts
            .extend(std::iter::repeat_n(k as u32, p.triangles.len()));
        mesh.part_names.push(p.name.clone());
    }
    mesh
}

fn bounds<'a>(vertices: impl IntoIterator<Item = &'a [f32; 3]>) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for v in vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    (lo, hi)
}

/// Rounds to 6 significant digits for the JSON summary.
fn r6(x: f32) -> f64 {
    let x = x as f64;
    if x == 0.0 {
        return 0.0;
    }
    let mag = 10f64.powi(5 - x.abs().log10().floor() as i32);
    (x * mag).round() / mag
}

fn summary(mesh: &Mesh) -> serde_json::Value {
    let mut per: BTreeMap<u32, (usize, std::collections::BTreeSet<u32>)> = BTreeMap::new();
    for (t, &p) in mesh.triangles.iter().zip(&mesh.triangle_parts) {
        let e = per.entry(p).or_default();
        e.0 += 1;
        e.1.extend(t.iter().copied());
    }
    let parts: Vec<serde_json::Value> = mesh
        .part_names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let (tris, verts) = per.remove(&(k as u32)).unwrap_or_default();
            let (lo, hi) = bounds(verts.iter().map(|&v| &mesh.vertices[v as usize]));
            json!({
                "name": name,
                "triangles": tris,
                "vertices": verts.len(),
                "min": lo.map(r6),
                "max": hi.map(r6),
            })
        })
        .collect();
    let (lo, hi) = bounds(&mesh.vertices);
    json!({
        "triangles": mesh.triangles.len(),
        "vertices": mesh.vertices.len(),
        "min": lo.map(r6),
        "max": hi.map(r6),
        "parts": parts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(bytes: &[u8], extra: &[(&str, ParamValue)]) -> Params {
        let mut values = KIND.default_params();
        values.insert(
            "path".into(),
            ParamValue::File(FileInput {
                path: "test".into(),
                bytes: Arc::new(bytes.to_vec()),
                hash: String::new(),
            }),
        );
        for (k, v) in extra {
            values.insert(k.to_string(), v.clone());
        }
        Params::new(values)
    }

    fn load(bytes: &[u8], extra: &[(&str, ParamValue)]) -> Result<Mesh, NodeError> {
        load_with(bytes, &[], extra)
    }

    /// Loads `bytes` with the files it names given as the engine gives them.
    fn load_with(
        bytes: &[u8],
        named: &[(&str, &[u8])],
        extra: &[(&str, ParamValue)],
    ) -> Result<Mesh, NodeError> {
        let ctx = Context::default();
        let mut params = params(bytes, extra);
        for (rel, data) in named {
            let file = FileInput {
                path: rel.to_string(),
                bytes: Arc::new(data.to_vec()),
                hash: String::new(),
            };
            params.set_companion("path", rel, file);
        }
        let mut out = run(&Inputs::default(), &params, &ctx)?;
        match out.remove("mesh") {
            Some(Value::Mesh(m)) => Ok(m),
            _ => panic!("no mesh output"),
        }
    }

    fn names(v: &[&str]) -> ParamValue {
        ParamValue::Names(v.iter().map(|s| s.to_string()).collect())
    }

    /// Two separate quads in part "a", one triangle in "b", y-up.
    const OBJ: &str = "o a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 0 0\nv 6 0 0\nv 6 1 0\nv 5 1 0\n\
f 1 2 3 4\nf 5 6 7 8\no b\nv 0 0 2\nv 1 0 2\nv 0 2 2\nf 9 10 11\n";

    #[test]
    fn obj_parts_up_axis_and_centring() {
        let m = load(OBJ.as_bytes(), &[("center", ParamValue::Bool(false))]).unwrap();
        assert_eq!(m.part_names, ["a", "b"]);
        assert_eq!(m.triangles.len(), 5);
        assert_eq!(m.triangle_parts, [0, 0, 0, 0, 1]);
        // y-up (0, 2, 2) becomes z-up (0, -2, 2)
        assert!(m.vertices.contains(&[0.0, -2.0, 2.0]));
        let m = load(OBJ.as_bytes(), &[("up", ParamValue::Choice("z".into()))]).unwrap();
        let (lo, hi) = bounds(&m.vertices);
        assert_eq!(lo, [-3.0, -1.0, -1.0]);
        assert_eq!(hi, [3.0, 1.0, 1.0]);
        let m = load(OBJ.as_bytes(), &[("scale", ParamValue::Float(2.0))]).unwrap();
        let (lo, hi) = bounds(&m.vertices);
        assert_eq!((lo[0], hi[0]), (-6.0, 6.0));
    }

    #[test]
    fn rotation_keeps_orientation() {
        // a y-up triangle facing +y (its normal by the right-hand rule) faces +z after the turn
        let obj = "o t\nv 0 0 0\nv 1 0 0\nv 0 0 -1\nf 1 2 3\n";
        let m = load(obj.as_bytes(), &[("center", ParamValue::Bool(false))]).unwrap();
        let [a, b, c] = m.triangles[0].map(|i| Vec3::from_array(m.vertices[i as usize]));
        let n = (b - a).cross(c - a).normalize();
        assert!((n - Vec3::Z).length() < 1e-6, "{n:?}");
    }

    #[test]
    fn split_and_merge() {
        let m = load(OBJ.as_bytes(), &[("split", names(&["a"]))]).unwrap();
        assert_eq!(m.part_names, ["a-1", "a-2", "b"]);
        assert_eq!(m.triangle_parts, [0, 0, 1, 1, 2]);
        let m = load(
            OBJ.as_bytes(),
            &[("split", names(&["a"])), ("merge", names(&["two=a-2+b"]))],
        )
        .unwrap();
        assert_eq!(m.part_names, ["a-1", "two"]);
        assert_eq!(m.triangle_parts, [0, 0, 1, 1, 1]);
        let e = load(OBJ.as_bytes(), &[("split", names(&["c"]))]).unwrap_err();
        assert!(
            e.message.contains("\"c\"") && e.message.contains("a, b"),
            "{}",
            e.message
        );
        let e = load(OBJ.as_bytes(), &[("merge", names(&["x=a+z"]))]).unwrap_err();
        assert!(e.message.contains("\"z\""), "{}", e.message);
        let e = load(OBJ.as_bytes(), &[("merge", names(&["a b"]))]).unwrap_err();
        assert!(e.message.contains("form"), "{}", e.message);
    }

    #[test]
    fn bad_files() {
        let e = load(b"v 0 0 0\nv 1 0 0\n", &[]).unwrap_err();
        assert!(e.message.contains("no faces"), "{}", e.message);
        let e = load(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n", &[]).unwrap_err();
        assert!(e.message.contains("out of"), "{}", e.message);
        let e = load(b"v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", &[]).unwrap_err();
        assert!(e.message.contains("non-finite"), "{}", e.message);
        let e = load(b"{ \"asset\": 3 }", &[]).unwrap_err();
        assert!(e.message.contains("glTF"), "{}", e.message);
        let e = load(b"", &[]).unwrap_err();
        assert!(e.message.contains("empty"), "{}", e.message);
    }

    /// One triangle's positions, as a glTF buffer.
    fn triangle_bin() -> Vec<u8> {
        let mut bin = Vec::new();
        for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        bin
    }

    fn base64(bin: &[u8]) -> String {
        const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut s = String::new();
        for c in bin.chunks(3) {
            let n =
                (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
            for k in 0..=c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            }
        }
        s
    }

    /// A glTF of one triangle, translated by (10, 0, 0) in a child node under a parent
    /// scaled by 2, its buffer at `uri`.
    fn triangle_gltf(uri: &str) -> String {
        format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{{"name":"root","scale":[2,2,2],"children":[1]}},{{"mesh":0,"translation":[10,0,0]}}],
            "meshes":[{{"name":"tri","primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}}],
            "buffers":[{{"byteLength":36,"uri":"{uri}"}}]}}"#
        )
    }

    fn as_is() -> [(&'static str, ParamValue); 2] {
        [
            ("center", ParamValue::Bool(false)),
            ("up", ParamValue::Choice("z".into())),
        ]
    }

    #[test]
    fn gltf_with_data_uri_and_node_transform() {
        let bin = triangle_bin();
        let b64 = base64(&bin);
        assert_eq!(base64_decode(&b64).unwrap(), bin);
        let doc = triangle_gltf(&format!("data:application/octet-stream;base64,{b64}"));
        assert_eq!(named_files(doc.as_bytes()).unwrap(), Vec::<String>::new());
        let m = load(doc.as_bytes(), &as_is()).unwrap();
        assert_eq!(m.part_names, ["tri"]);
        assert_eq!(m.vertices, [[20.0, 0.0, 0.0], [22.0, 0.0, 0.0], [20.0, 2.0, 0.0]]);
    }

    #[test]
    fn gltf_with_an_external_buffer_reads_as_embedded() {
        let bin = triangle_bin();
        let embedded = triangle_gltf(&format!("data:application/octet-stream;base64,{}", base64(&bin)));
        let external = triangle_gltf("sub%20dir/tri%C3%A9.bin");
        assert_eq!(named_files(external.as_bytes()).unwrap(), ["sub dir/trié.bin"]);
        let want = load(embedded.as_bytes(), &[]).unwrap();
        let got = load_with(external.as_bytes(), &[("sub dir/trié.bin", &bin)], &[]).unwrap();
        assert_eq!(got, want);
        // a file the engine did not give, or too short for its declared length
        let e = load(external.as_bytes(), &[]).unwrap_err();
        assert!(
            e.message.contains("\"sub dir/trié.bin\" was not read"),
            "{}",
            e.message
        );
        let e = load_with(external.as_bytes(), &[("sub dir/trié.bin", &bin[..20])], &[]).unwrap_err();
        assert!(e.message.contains("holds 20 bytes where 36"), "{}", e.message);
    }

    #[test]
    fn buffer_uris_that_leave_the_folder_are_refused() {
        assert_eq!(buffer_file("data:,x").unwrap(), None);
        assert_eq!(buffer_file("a.bin").unwrap().as_deref(), Some("a.bin"));
        assert_eq!(
            buffer_file("bufs/a%23b.bin?v=2").unwrap().as_deref(),
            Some("bufs/a#b.bin")
        );
        assert_eq!(buffer_file("./a..b.bin").unwrap().as_deref(), Some("./a..b.bin"));
        for (uri, why) in [
            ("../outside.bin", "leaves the file's folder"),
            ("bufs/../../outside.bin", "leaves the file's folder"),
            ("%2E%2E/outside.bin", "leaves the file's folder"),
            ("/etc/passwd", "absolute path"),
            ("%2Fetc/passwd", "absolute path"),
            ("C:/model.bin", "absolute path"),
            ("a\\b.bin", "backslash"),
            ("http://example.com/a.bin", "scheme http:"),
            ("file:///etc/passwd", "scheme file:"),
            ("a%zz.bin", "percent escape"),
            ("a%ff.bin", "percent escape"),
            ("", "names no file"),
        ] {
            let e = buffer_file(uri).unwrap_err();
            assert!(e.contains(why), "{uri}: {e}");
            let doc = triangle_gltf(&uri.replace('\\', "\\\\"));
            let e = named_files(doc.as_bytes()).unwrap_err();
            assert!(e.starts_with("buffer 0's URI ") && e.contains(why), "{uri}: {e}");
            // the node says the same when run without the engine's check
            let e = load(doc.as_bytes(), &[]).unwrap_err();
            assert!(
                e.message.contains("buffer 0's URI") && e.message.contains(why),
                "{uri}: {}",
                e.message
            );
        }
        // a file too broken to list its buffers names none, and reading it says why
        assert_eq!(named_files(b"{ \"buffers\": ").unwrap(), Vec::<String>::new());
    }

    /// A PartNet hierarchy: a chair whose back has one obj, whose seat has two sub-parts
    /// (one obj each), and whose two legs (one obj each) share a name.
    const PARTNET: &str = r#"[{"text": "Chair", "name": "chair", "id": 0, "children": [
        {"text": "Chair Back", "name": "chair_back", "id": 1, "objs": ["original-1"]},
        {"text": "Chair Seat", "name": "chair_seat", "id": 2, "children": [
            {"text": "Seat Surface", "id": 3, "objs": ["original-2"]},
            {"name": "seat_frame", "id": 4, "objs": ["new-3", "original-2"]}]},
        {"text": "Leg", "id": 5, "objs": ["leg-a"]},
        {"text": "Leg", "id": 6, "objs": ["leg-b"]},
        {"text": "Empty", "id": 7, "objs": []}]}]"#;

    /// A unit right triangle in the y = 0 plane at height `x` along x, as an OBJ.
    fn tri_obj(x: f32) -> Vec<u8> {
        format!("o piece\nv {x} 0 0\nv {} 0 0\nv {x} 0 1\nf 1 2 3\n", x + 1.0).into_bytes()
    }

    fn partnet_files() -> Vec<(&'static str, Vec<u8>)> {
        vec![
            ("objs/original-1.obj", tri_obj(0.0)),
            ("objs/original-2.obj", tri_obj(1.0)),
            (
                "objs/new-3.obj",
                [
                    tri_obj(2.0),
                    b"o other\nv 0 5 0\nv 1 5 0\nv 0 5 1\nf 4 5 6\n".to_vec(),
                ]
                .concat(),
            ),
            ("objs/leg-a.obj", tri_obj(3.0)),
            ("objs/leg-b.obj", tri_obj(4.0)),
        ]
    }

    fn load_partnet(level: i64) -> Result<Mesh, NodeError> {
        let files = partnet_files();
        let named: Vec<(&str, &[u8])> = files.iter().map(|(r, b)| (*r, b.as_slice())).collect();
        load_with(
            PARTNET.as_bytes(),
            &named,
            &[("partnet_level", ParamValue::Int(level))],
        )
    }

    #[test]
    fn partnet_folder_parts_by_level() {
        let mut listed = named_files(PARTNET.as_bytes()).unwrap();
        listed.sort();
        let mut want: Vec<&str> = partnet_files().iter().map(|(r, _)| *r).collect();
        want.sort();
        assert_eq!(listed, want);
        let m = load_partnet(1).unwrap();
        assert_eq!(m.part_names, ["Chair Back", "Chair Seat", "Leg", "Leg.2"]);
        // the seat holds original-2 once (named twice in its subtree) and both of new-3's objects
        assert_eq!(m.triangle_parts, [0, 1, 1, 1, 2, 3]);
        let m = load_partnet(0).unwrap();
        assert_eq!(m.part_names, ["Chair"]);
        assert_eq!(m.triangles.len(), 6);
        let m = load_partnet(64).unwrap();
        assert_eq!(
            m.part_names,
            ["Chair Back", "Seat Surface", "seat_frame", "Leg", "Leg.2"]
        );
        assert_eq!(m.triangle_parts, [0, 1, 2, 2, 2, 3, 4]);
        // y-up like other OBJs: the back's triangle, in the y = 0 plane, stands upright
        let m = load_with(
            PARTNET.as_bytes(),
            &partnet_files()
                .iter()
                .map(|(r, b)| (*r, b.as_slice()))
                .collect::<Vec<_>>(),
            &[("center", ParamValue::Bool(false))],
        )
        .unwrap();
        assert!(m.vertices.contains(&[0.0, -1.0, 0.0]), "{:?}", m.vertices);
    }

    #[test]
    fn partnet_errors_name_what_is_wrong() {
        let e = load(PARTNET.as_bytes(), &[]).unwrap_err();
        assert!(
            e.message.contains("objs/original-1.obj was not read"),
            "{}",
            e.message
        );
        let bad = PARTNET.replace("\"leg-a\"", "\"../leg-a\"");
        let e = named_files(bad.as_bytes()).unwrap_err();
        assert!(
            e.contains("node 5") && e.contains("\"../leg-a\"") && e.contains("objs/"),
            "{e}"
        );
        for name in ["..", "a/b", "", "a\\\\b"] {
            let bad = PARTNET.replace("\"leg-a\"", &format!("\"{name}\""));
            assert!(named_files(bad.as_bytes()).is_err(), "{name}");
        }
        let e = named_files(b"[1]").unwrap_err();
        assert!(e.contains("root 0 is not an object"), "{e}");
        let e = named_files(b"[{\"children\": ").unwrap_err();
        assert!(e.contains("not JSON"), "{e}");
        let files = partnet_files();
        let mut named: Vec<(&str, &[u8])> = files.iter().map(|(r, b)| (*r, b.as_slice())).collect();
        named[3].1 = b"v 0 0 0\nf 1 2 3\n".as_slice();
        let e = load_with(PARTNET.as_bytes(), &named, &[]).unwrap_err();
        assert!(e.message.contains("objs/leg-a.obj: "), "{}", e.message);
    }

    fn real(name: &str) -> Option<Vec<u8>> {
        let path = std::path::Path::new("/work/shared/data/meshes").join(name);
        match std::fs::read(&path) {
            Ok(b) => Some(b),
            Err(_) => {
                eprintln!("skipping: {} is absent", path.display());
                None
            }
        }
    }

    #[test]
    fn real_meshes_part_counts() {
        for (file, parts) in [
            ("kenney_kitchenBlender.obj", 3),
            ("polyhaven_tea_set_01.glb", 10),
            ("sketchfab_low_poly_glass_table.glb", 5),
            ("khronos_SunglassesKhronos.glb", 8),
        ] {
            let Some(bytes) = real(file) else { continue };
            let m = load(&bytes, &[]).unwrap();
            assert_eq!(m.part_names.len(), parts, "{file}: {:?}", m.part_names);
            let (lo, hi) = bounds(&m.vertices);
            for k in 0..3 {
                assert!(
                    (lo[k] + hi[k]).abs() < 1e-3 * (hi[k] - lo[k]).max(1e-3),
                    "{file} not centred"
                );
            }
            let n = m.vertices.len() as u32;
            assert!(m.triangles.iter().flatten().all(|&i| i < n));
        }
    }

    #[test]
    fn real_mesh_is_upright() {
        // the tea set stands on its plates: after the y-to-z turn it is much wider than tall
        let Some(bytes) = real("polyhaven_tea_set_01.glb") else {
            return;
        };
        let m = load(&bytes, &[]).unwrap();
        let (lo, hi) = bounds(&m.vertices);
        assert!(
            hi[2] - lo[2] < 0.6 * (hi[0] - lo[0]).max(hi[1] - lo[1]),
            "{lo:?} {hi:?}"
        );
    }
}

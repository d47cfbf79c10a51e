//! `layout`: places each part's layer (its rendering from its own camera) on the paper
//! (thesis sec 4.3.6): depth order from the master camera, translations that make the
//! connection points of adjacent parts meet, least squares where the part graph has cycles,
//! an optional exploded view (fig 5.2), and one uniform scale fitting everything inside the
//! paper's margins.
//!
//! - A part's depth is the master camera's depth of the farthest vertex of the part's
//!   bounding box in the master camera frame (= its largest vertex depth); painting order is
//!   farthest first (ties by part order) unless `order` lists the parts.
//! - Each layer j is translated by an offset o_j in the view plane (mesh units): a point p of
//!   part j lands at o_j + proj_j(p). A connection a_ij asks o_i + proj_i(a_ij) =
//!   o_j + proj_j(a_ij). On a tree this is the thesis' traversal from the farthest part
//!   (translation t = proj_j(a_ij) - proj_i(a_ij) across each edge j -> i); a component with a
//!   cycle cannot meet every connection, and the offsets minimise the sum of squared misses
//!   over all its connections (which on a tree is the traversal, with no miss).
//! - Disconnected components keep the master view's arrangement (`components = "master"`:
//!   the mean of each component's part centres sits where the master camera sees it), or are
//!   put side by side, left to right in the master view's order.
//! - `explode` pushes every part, with the parts hanging from it, away from its parent (in a
//!   breadth-first tree from the farthest part) along the direction from the connection point
//!   to the part's centre, by that share of the drawing's diagonal.
//! - `overlap = "separate"` (the default; `"keep"` is the thesis' placement): a part drawn
//!   across its parent, their silhouettes overlapping by more than `overlap_limit` of the
//!   smaller one (a drawer or table top its camera sees from above, over the body seen from
//!   the front), moves with the parts hanging from it away from the parent, the way
//!   `explode` moves it, until they overlap no more than that. Parts that meet only at their
//!   connection overlap little and stay, and so do parts their cameras see alike (within 10°
//!   in direction and up: doors and drawer fronts on a cabinet's front, cushions on a
//!   frame), which overlap as the object shows them. Such pairs are painted back to front as
//!   a render from their common view shows them (the one nearer in most shared pixels
//!   after the other), which the farthest-vertex order can get wrong (a cushion whose box
//!   reaches behind the frame it lies on went under it). A listed `order` is kept as given.
//! - The union of the layers' extents is fitted inside the paper minus margins, centred.

use std::collections::{BTreeMap, VecDeque};
use std::fmt::Write;

use glam::{DVec2, DVec3};
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::ortho::{self, View};
use crate::sheet::{
    r6, xml_escape as escape, Canvas, Paper, Window, MARGIN_PARAM, ORIENTATION_PARAM, PAPER_PARAM,
};
use crate::sheet::{KEY_SPACE_PARAM, TITLE_SPACE_PARAM};

pub const KIND: NodeKind = NodeKind {
    name: "layout",
    version: 4,
    doc: "places the part layers on the paper: depth order, connection points meeting, fitted in the margins",
    inputs: &[
        PortSpec::new("mesh", PortType::Mesh, "the mesh with its named parts"),
        PortSpec::new(
            "graph",
            PortType::Data,
            "the part graph (parts node): connection points and part centres",
        ),
        PortSpec::new(
            "cameras",
            PortType::Data,
            "the master and part cameras (cameras node)",
        ),
    ],
    outputs: &[
        PortSpec::new(
            "layout",
            PortType::Data,
            "paper, scale (mm per mesh unit), painting order and each layer's origin on the paper",
        ),
        PortSpec::new(
            "picture",
            PortType::Vector,
            "the layers' outlines and extents on the paper, with names and connection points",
        ),
    ],
    params: &[
        PAPER_PARAM,
        ORIENTATION_PARAM,
        MARGIN_PARAM,
        TITLE_SPACE_PARAM,
        KEY_SPACE_PARAM,
        ParamSpec {
            name: "order",
            ty: ParamType::Parts(PartsEdit::Order),
            default: Default::Empty,
            unit: "",
            doc: "painting order, farthest first, naming every part (empty: by depth from the master camera)",
        },
        ParamSpec {
            name: "explode",
            ty: ParamType::Float { min: 0.0, max: 2.0 },
            default: Default::Float(0.0),
            unit: "",
            doc: "exploded view: push each part away from its parent by this share of the drawing's diagonal",
        },
        ParamSpec {
            name: "explode_parts",
            ty: ParamType::Parts(PartsEdit::Set { action: "explode" }),
            default: Default::Empty,
            unit: "",
            doc: "explode only these parts, each by `explode` (0: by 0.2) away from its parent (a farthest part: its children away from it); empty: every part by `explode`",
        },
        ParamSpec {
            name: "components",
            ty: ParamType::Choice(&["master", "side-by-side"]),
            default: Default::Choice("master"),
            unit: "",
            doc: "unconnected groups of parts: where the master camera sees them, or side by side",
        },
        ParamSpec {
            name: "overlap",
            ty: ParamType::Choice(&["join", "separate", "keep"]),
            default: Default::Choice("join"),
            unit: "",
            doc: "join: every part at its joint along the part tree (exact; connections closing a cycle report their residual), a part its own view lays across its parent (overlapping by more than overlap_limit of the smaller) drawn in the parent's view, or, where that hides over half of it, moved by the least distance that clears the overlap, each move reported; separate: a part drawn across its parent (overlapping it by more than overlap_limit of the smaller) moves away from it along their connection until it does not, unless the two are seen alike (a door on a cabinet's front), which stay and are painted in the order a render from their view shows; keep places every part where its connection puts it, in the farthest-vertex order (the thesis)",
        },
        ParamSpec {
            name: "root",
            ty: ParamType::Choice(&["largest", "farthest"]),
            default: Default::Choice("largest"),
            unit: "",
            doc: "with overlap = join, where each group of connected parts starts: its largest part by surface (the body the others hang on), or its farthest from the master camera (the thesis' traversal)",
        },
        ParamSpec {
            name: "overlap_limit",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.3),
            unit: "",
            doc: "the share of the smaller of a part and its parent that may lie under the other",
        },
    ],
    run,
};

/// The share of the drawing's diagonal a part `explode_parts` names moves when `explode` is 0.
pub const PART_EXPLODE: f64 = 0.2;

mod join;

/// One connection between parts i and j at the 3D point a.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Connection {
    pub i: usize,
    pub j: usize,
    pub point: DVec3,
}

/// Everything the placement needs, read and checked from the inputs.
#[derive(Clone)]
pub(crate) struct Scene {
    pub names: Vec<String>,
    pub master: View,
    pub views: Vec<View>,
    /// Per part, the distinct vertex indices of its triangles.
    pub vertices: Vec<Vec<u32>>,
    pub centers: Vec<DVec3>,
    pub connections: Vec<Connection>,
}

/// The result of the placement, before and after fitting.
#[derive(Clone, Debug)]
pub(crate) struct Placement {
    pub order: Vec<usize>,
    pub depth: Vec<f64>,
    /// Per part, its layer's offset in the view plane (mesh units, y up).
    pub offset: Vec<DVec2>,
    /// Per part, its layer's extent [xmin, ymin, xmax, ymax] in its own view plane.
    pub extent: Vec<[f64; 4]>,
    /// Per component, its parts (the first is its farthest).
    pub components: Vec<Vec<usize>>,
    /// Per part, the view it is drawn in (its camera's, or its parent's when joined so).
    pub views: Vec<View>,
    /// Per part, how joining placed it (`overlap = "join"`), else `None`.
    pub how: Vec<Option<join::How>>,
    /// Per part, its parent in the part tree.
    pub parent: Vec<Option<usize>>,
    /// Per connection, whether it is an edge of the part tree (with `join`; else every
    /// connection counts as one).
    pub tree_edge: Vec<bool>,
}

/// How parts drawn across their parent are resolved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Overlap {
    /// At the joints along the tree, in the parent's view or moved the least (ours).
    Join { limit: f64, largest_root: bool },
    /// Moved along the connection until they overlap no more than the limit.
    Separate(f64),
    /// Where the connections put them (the thesis).
    Keep,
}

impl Scene {
    pub(crate) fn read(mesh: &Mesh, graph: &Json, cameras: &Json) -> Result<Scene, NodeError> {
        let names = mesh.part_names.clone();
        if names.is_empty() {
            return Err(NodeError::new("the mesh has no parts"));
        }
        let index: BTreeMap<&str, usize> = names.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
        let nv = mesh.vertices.len() as u32;
        if mesh.triangles.iter().flatten().any(|&v| v >= nv) {
            return Err(NodeError::new(
                "a triangle of the mesh has a vertex index out of range",
            ));
        }
        let tris = ortho::part_triangles(mesh);
        let mut vertices = Vec::with_capacity(names.len());
        for (p, list) in tris.iter().enumerate() {
            if list.is_empty() {
                return Err(NodeError::new(format!("part {:?} has no triangles", names[p])));
            }
            let mut vs: Vec<u32> = list.iter().flat_map(|&t| mesh.triangles[t as usize]).collect();
            vs.sort_unstable();
            vs.dedup();
            vertices.push(vs);
        }
        // cameras
        let master = cameras
            .get("master")
            .ok_or_else(|| NodeError::new("the cameras input has no \"master\" camera"))
            .and_then(|m| View::from_json(m).map_err(|e| NodeError::new(format!("master {e}"))))?;
        let list = cameras
            .get("parts")
            .and_then(Json::as_array)
            .ok_or_else(|| NodeError::new("the cameras input has no \"parts\" list"))?;
        let mut views: Vec<Option<View>> = vec![None; names.len()];
        for c in list {
            let name = c
                .get("name")
                .and_then(Json::as_str)
                .ok_or_else(|| NodeError::new("a part camera has no \"name\""))?;
            let Some(&p) = index.get(name) else {
                return Err(NodeError::new(format!(
                    "the cameras name a part {name:?} the mesh does not have"
                )));
            };
            let v = View::from_json(c).map_err(|e| NodeError::new(format!("part {name:?}: {e}")))?;
            views[p] = Some(v);
        }
        let views = views
            .into_iter()
            .enumerate()
            .map(|(p, v)| v.ok_or_else(|| NodeError::new(format!("part {:?} has no camera", names[p]))))
            .collect::<Result<Vec<_>, _>>()?;
        // graph: centres and connections
        let graph = crate::part_graph::read(graph, &names, |n| index.get(n).copied())?;
        let centers = graph.centers;
        let connections = graph
            .edges
            .into_iter()
            .filter(|&(i, j, _)| i != j)
            .map(|(i, j, point)| Connection { i, j, point })
            .collect();
        Ok(Scene {
            names,
            master,
            views,
            vertices,
            centers,
            connections,
        })
    }

    fn proj(&self, p: usize, x: DVec3) -> DVec2 {
        self.views[p].project(x).truncate()
    }
}

/// Solves the symmetric positive definite system `a x = b` (dense Cholesky), two right-hand
/// sides at once.
fn solve_spd(mut a: Vec<Vec<f64>>, mut b: Vec<DVec2>) -> Result<Vec<DVec2>, NodeError> {
    let n = b.len();
    for k in 0..n {
        let d = a[k][k] - (0..k).map(|m| a[k][m] * a[k][m]).sum::<f64>();
        if d <= 1e-12 {
            return Err(NodeError::new("the connection equations are singular"));
        }
        let d = d.sqrt();
        a[k][k] = d;
        for i in k + 1..n {
            let s = a[i][k] - (0..k).map(|m| a[i][m] * a[k][m]).sum::<f64>();
            a[i][k] = s / d;
        }
    }
    for i in 0..n {
        let s = b[i] - (0..i).fold(DVec2::ZERO, |acc, m| acc + b[m] * a[i][m]);
        b[i] = s / a[i][i];
    }
    for i in (0..n).rev() {
        let s = b[i] - (i + 1..n).fold(DVec2::ZERO, |acc, m| acc + b[m] * a[m][i]);
        b[i] = s / a[i][i];
    }
    Ok(b)
}

/// The painting order: by depth, farthest first, or as `order` names them.
fn painting_order(names: &[String], depth: &[f64], order: &[String]) -> Result<Vec<usize>, NodeError> {
    if order.is_empty() {
        let mut o: Vec<usize> = (0..names.len()).collect();
        o.sort_by(|&a, &b| depth[b].total_cmp(&depth[a]).then(a.cmp(&b)));
        return Ok(o);
    }
    let mut seen = vec![false; names.len()];
    let mut out = Vec::new();
    for n in order {
        let p = names
            .iter()
            .position(|m| m == n)
            .ok_or_else(|| NodeError::new(format!("order names a part {n:?} the mesh does not have")))?;
        if seen[p] {
            return Err(NodeError::new(format!("order names part {n:?} twice")));
        }
        seen[p] = true;
        out.push(p);
    }
    let missing: Vec<&str> = (0..names.len())
        .filter(|&p| !seen[p])
        .map(|p| names[p].as_str())
        .collect();
    if !missing.is_empty() {
        return Err(NodeError::new(format!(
            "order must name every part; it leaves out {}",
            missing.join(", ")
        )));
    }
    Ok(out)
}

/// Offsets of one component by the thesis' traversal (breadth first from `root`); exact on a
/// tree. Returns also the parent of each visited part.
fn traverse(
    s: &Scene,
    comp: &[usize],
    root: usize,
    adj: &[Vec<(usize, usize)>],
) -> (Vec<DVec2>, Vec<Option<usize>>) {
    let n = s.names.len();
    let mut off = vec![DVec2::ZERO; n];
    let mut parent = vec![None; n];
    let mut seen = vec![false; n];
    seen[root] = true;
    let mut queue = VecDeque::from([root]);
    while let Some(j) = queue.pop_front() {
        for &(i, e) in &adj[j] {
            if seen[i] {
                continue;
            }
            seen[i] = true;
            parent[i] = Some(j);
            let a = s.connections[e].point;
            off[i] = off[j] + s.proj(j, a) - s.proj(i, a);
            queue.push_back(i);
        }
    }
    debug_assert!(comp.iter().all(|&p| seen[p]));
    (off, parent)
}

/// Offsets of one component minimising the squared misses over all its connections, the
/// root fixed at zero.
pub(crate) fn least_squares(s: &Scene, comp: &[usize], root: usize) -> Result<Vec<DVec2>, NodeError> {
    let n = s.names.len();
    let mut slot = vec![usize::MAX; n];
    let unknowns: Vec<usize> = comp.iter().copied().filter(|&p| p != root).collect();
    for (k, &p) in unknowns.iter().enumerate() {
        slot[p] = k;
    }
    let m = unknowns.len();
    let mut a = vec![vec![0.0; m]; m];
    let mut b = vec![DVec2::ZERO; m];
    // miss of connection (i, j): o_i - o_j - (proj_j(a) - proj_i(a)) =: o_i - o_j - t
    for c in &s.connections {
        if (slot[c.i] == usize::MAX && c.i != root) || (slot[c.j] == usize::MAX && c.j != root) {
            continue; // not in this component
        }
        let t = s.proj(c.j, c.point) - s.proj(c.i, c.point);
        let (si, sj) = (slot[c.i], slot[c.j]);
        if si != usize::MAX {
            a[si][si] += 1.0;
            b[si] += t;
        }
        if sj != usize::MAX {
            a[sj][sj] += 1.0;
            b[sj] -= t;
        }
        if si != usize::MAX && sj != usize::MAX {
            a[si][sj] -= 1.0;
            a[sj][si] -= 1.0;
        }
    }
    let x = solve_spd(a, b)?;
    let mut off = vec![DVec2::ZERO; n];
    for (k, &p) in unknowns.iter().enumerate() {
        off[p] = x[k];
    }
    Ok(off)
}

pub(crate) fn place(
    s: &Scene,
    mesh: &Mesh,
    order: &[String],
    explode: f64,
    explode_parts: &[String],
    side_by_side: bool,
    overlap: Overlap,
) -> Result<Placement, NodeError> {
    let separate = match overlap {
        Overlap::Separate(limit) => Some(limit),
        _ => None,
    };
    let n = s.names.len();
    let vertex = |v: u32| ortho::vertex(mesh, v);
    let depth: Vec<f64> = (0..n)
        .map(|p| {
            s.vertices[p]
                .iter()
                .map(|&v| s.master.project(vertex(v)).z)
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    let user_order = !order.is_empty();
    let order = painting_order(&s.names, &depth, order)?;
    let rank: Vec<usize> = {
        let mut r = vec![0; n];
        for (k, &p) in order.iter().enumerate() {
            r[p] = k;
        }
        r
    };
    // adjacency, neighbours in painting order
    let mut adj: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
    for (e, c) in s.connections.iter().enumerate() {
        adj[c.i].push((c.j, e));
        adj[c.j].push((c.i, e));
    }
    for a in &mut adj {
        a.sort_by_key(|&(p, e)| (rank[p], e));
    }
    // components, each rooted at its farthest part, in painting order of their roots
    let mut comp_of = vec![usize::MAX; n];
    let mut components: Vec<Vec<usize>> = Vec::new();
    for &root in &order {
        if comp_of[root] != usize::MAX {
            continue;
        }
        let id = components.len();
        let mut comp = vec![root];
        comp_of[root] = id;
        let mut k = 0;
        while k < comp.len() {
            for &(q, _) in &adj[comp[k]] {
                if comp_of[q] == usize::MAX {
                    comp_of[q] = id;
                    comp.push(q);
                }
            }
            k += 1;
        }
        components.push(comp);
    }
    let mut offset = vec![DVec2::ZERO; n];
    let mut parent = vec![None; n];
    for comp in &components {
        let root = comp[0];
        let (off, par) = traverse(s, comp, root, &adj);
        let edges = s
            .connections
            .iter()
            .filter(|c| comp_of[c.i] == comp_of[root])
            .count();
        let off = if edges >= comp.len() && !matches!(overlap, Overlap::Join { .. }) {
            least_squares(s, comp, root)?
        } else {
            off
        };
        for &p in comp {
            offset[p] = off[p];
            parent[p] = par[p];
        }
    }
    let extent_in = |views: &[View]| -> Vec<[f64; 4]> {
        (0..n)
            .map(|p| {
                let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
                for &v in &s.vertices[p] {
                    let q = views[p].project(vertex(v));
                    b = [b[0].min(q.x), b[1].min(q.y), b[2].max(q.x), b[3].max(q.y)];
                }
                b
            })
            .collect()
    };
    let mut extent = extent_in(&s.views);
    let union = |extent: &[[f64; 4]], offset: &[DVec2], parts: &mut dyn Iterator<Item = usize>| {
        let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        for p in parts {
            let (e, o) = (extent[p], offset[p]);
            b = [
                b[0].min(e[0] + o.x),
                b[1].min(e[1] + o.y),
                b[2].max(e[2] + o.x),
                b[3].max(e[3] + o.y),
            ];
        }
        b
    };
    // joining: exact along the tree from each component's root, a part drawn across its
    // parent in the parent's view or moved the least
    let mut how = vec![None; n];
    let mut tree_edge = vec![true; s.connections.len()];
    let joined_scene;
    let s = if let Overlap::Join { limit, largest_root } = overlap {
        let b = union(&extent, &offset, &mut (0..n));
        let diag = ((b[2] - b[0]).powi(2) + (b[3] - b[1]).powi(2)).sqrt();
        let area = surface_areas(mesh, n);
        let roots: Vec<usize> = components
            .iter()
            .map(|c| {
                if largest_root {
                    // the largest, ties by painting order
                    c.iter()
                        .copied()
                        .max_by(|&a, &b| area[a].total_cmp(&area[b]).then(rank[b].cmp(&rank[a])))
                        .unwrap_or(c[0])
                } else {
                    c[0]
                }
            })
            .collect();
        let cell = if diag.is_finite() && diag > 0.0 {
            diag / 400.0
        } else {
            1.0
        };
        let j = join::join(s, mesh, &components, &roots, &adj, limit, cell, 0.5 * diag);
        offset = j.offset;
        parent = j.parent;
        tree_edge = j.tree_edge;
        how = j.how.into_iter().map(Some).collect();
        joined_scene = Scene {
            views: j.views,
            ..s.clone()
        };
        extent = extent_in(&joined_scene.views);
        &joined_scene
    } else {
        s
    };
    let union = |offset: &[DVec2], parts: &mut dyn Iterator<Item = usize>| union(&extent, offset, parts);
    // explode: each part and the parts hanging from it move away from its parent
    let mut listed = vec![explode_parts.is_empty(); n];
    for name in explode_parts {
        let p = s.names.iter().position(|m| m == name).ok_or_else(|| {
            NodeError::new(format!(
                "explode_parts names a part {name:?} the mesh does not have"
            ))
        })?;
        listed[p] = true;
    }
    let explode = if explode == 0.0 && !explode_parts.is_empty() {
        PART_EXPLODE
    } else {
        explode
    };
    if explode > 0.0 {
        let b = union(&offset, &mut (0..n));
        let diag = ((b[2] - b[0]).powi(2) + (b[3] - b[1]).powi(2)).sqrt();
        let mut shift = vec![DVec2::ZERO; n];
        // parents come before children in each component's breadth-first list
        for comp in &components {
            for &p in comp {
                let Some(q) = parent[p] else { continue };
                if !(listed[p] || (listed[q] && parent[q].is_none())) {
                    shift[p] = shift[q];
                    continue;
                }
                let eps = 1e-9 * diag.max(1e-300);
                let step =
                    away_from_parent(s, &adj, &offset, p, q, eps).map_or(DVec2::ZERO, |d| d * explode * diag);
                shift[p] = shift[q] + step;
            }
        }
        for p in 0..n {
            offset[p] += shift[p];
        }
    }
    // parts drawn across their parent: each, with the parts hanging from it, moves away from
    // its parent until the two overlap no more than the limit
    if let Some(limit) = separate {
        let b = union(&offset, &mut (0..n));
        let diag = ((b[2] - b[0]).powi(2) + (b[3] - b[1]).powi(2)).sqrt();
        separate_overlaps(s, mesh, &components, &parent, &adj, &mut offset, limit, diag);
    }
    // parts seen alike stay overlapping as in the object: the one in front there is painted
    // after the one behind (a listed order is the user's and stays)
    let order = if overlap != Overlap::Keep && !user_order {
        front_after_back(s, mesh, order)
    } else {
        order
    };
    // where the unconnected components go
    if components.len() > 1 {
        let m2 = |p: usize| s.master.project(s.centers[p]).truncate();
        if side_by_side {
            let mut comps: Vec<usize> = (0..components.len()).collect();
            let mean_x =
                |c: usize| components[c].iter().map(|&p| m2(p).x).sum::<f64>() / components[c].len() as f64;
            comps.sort_by(|&a, &b| mean_x(a).total_cmp(&mean_x(b)).then(a.cmp(&b)));
            let boxes: Vec<[f64; 4]> = components
                .iter()
                .map(|c| union(&offset, &mut c.iter().copied()))
                .collect();
            let gap = 0.1
                * boxes
                    .iter()
                    .map(|b| (b[2] - b[0]).max(b[3] - b[1]))
                    .fold(0.0, f64::max);
            let mut x = 0.0;
            for c in comps {
                let b = boxes[c];
                let t = DVec2::new(x - b[0], -0.5 * (b[1] + b[3]));
                for &p in &components[c] {
                    offset[p] += t;
                }
                x += b[2] - b[0] + gap;
            }
        } else {
            for comp in &components {
                let k = comp.len() as f64;
                let want = comp.iter().map(|&p| m2(p)).sum::<DVec2>() / k;
                let have = comp
                    .iter()
                    .map(|&p| offset[p] + s.proj(p, s.centers[p]))
                    .sum::<DVec2>()
                    / k;
                for &p in comp {
                    offset[p] += want - have;
                }
            }
        }
    }
    Ok(Placement {
        order,
        depth,
        offset,
        extent,
        components,
        views: s.views.clone(),
        how,
        parent,
        tree_edge,
    })
}

/// Per part, the area of its surface (mesh units squared).
fn surface_areas(mesh: &Mesh, n: usize) -> Vec<f64> {
    let mut area = vec![0.0; n];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let p = mesh.triangle_parts.get(t).map_or(0, |&p| p as usize);
        if p < n {
            let [a, b, c] = tri.map(|v| ortho::vertex(mesh, v));
            area[p] += 0.5 * (b - a).cross(c - a).length();
        }
    }
    area
}

/// The direction in the view plane in which part `p` moves away from its parent `q`: from
/// their connection point to `p`'s centre, else (the centre on the connection) from `q`'s
/// centre to the connection; `None` when both are shorter than `eps`.
fn away_from_parent(
    s: &Scene,
    adj: &[Vec<(usize, usize)>],
    offset: &[DVec2],
    p: usize,
    q: usize,
    eps: f64,
) -> Option<DVec2> {
    let e = adj[p].iter().find(|&&(r, _)| r == q).map(|&(_, e)| e);
    let a = e.map_or(s.centers[p], |e| s.connections[e].point);
    let mut dir = s.proj(p, s.centers[p]) - s.proj(p, a);
    if dir.length() < eps {
        dir = (offset[p] + s.proj(p, a)) - (offset[q] + s.proj(q, s.centers[q]));
    }
    (dir.length() > eps).then(|| dir.normalize())
}

/// Views within this angle of each other, in direction and in up, draw their parts as one
/// picture of the object would.
const SAME_VIEW_DEG: f64 = 10.0;

/// Whether two part cameras see alike ([`SAME_VIEW_DEG`]): a door and the cabinet it hangs
/// on, both from the front, overlap where the door covers the cabinet in the object too.
fn same_view(a: &View, b: &View) -> bool {
    let c = SAME_VIEW_DEG.to_radians().cos();
    a.direction.dot(b.direction) >= c && a.up.dot(b.up) >= c
}

/// The cells across the larger side of the frame in which [`front_after_back`] renders two
/// parts to see which is in front.
const OCCLUSION_PX: usize = 128;

/// The painting order with each pair of parts seen alike ([`same_view`]) whose pictures
/// overlap painted back to front as the object shows them: both are rendered from the
/// first one's camera, and where they cover the same pixels, the part nearer in most of them
/// is in front. The master's farthest-vertex order (4.3.6) can put a cushion under the frame
/// it lies on, whose box reaches nearer the master; such a part moves to just after the one
/// it covers. Pairs are taken in painting order; a move that a later pair undoes is left.
fn front_after_back(s: &Scene, mesh: &Mesh, mut order: Vec<usize>) -> Vec<usize> {
    let n = order.len();
    let tris = ortho::part_triangles(mesh);
    let mut moves = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            let (p, q) = (order[a], order[b]);
            if !same_view(&s.views[p], &s.views[q]) {
                continue;
            }
            let view = &s.views[p];
            let (bp, bq) = (
                ortho::bounds(mesh, &tris[p], view),
                ortho::bounds(mesh, &tris[q], view),
            );
            if bp[0] >= bq[2] || bq[0] >= bp[2] || bp[1] >= bq[3] || bq[1] >= bp[3] {
                continue;
            }
            let frame = ortho::Frame::fit(
                [
                    bp[0].min(bq[0]),
                    bp[1].min(bq[1]),
                    bp[2].max(bq[2]),
                    bp[3].max(bq[3]),
                ],
                OCCLUSION_PX,
                0,
            );
            let (rp, rq) = (
                ortho::rasterize(mesh, &tris[p], view, &frame),
                ortho::rasterize(mesh, &tris[q], view, &frame),
            );
            let (mut p_front, mut q_front) = (0usize, 0usize);
            for (&dp, &dq) in rp.depth.iter().zip(rq.depth.iter()) {
                if dp.is_finite() && dq.is_finite() {
                    if dp < dq {
                        p_front += 1;
                    } else if dq < dp {
                        q_front += 1;
                    }
                }
            }
            // p is painted first: it belongs in front where it covers q more than q covers it
            if p_front > q_front {
                moves.push((p, q));
            }
        }
    }
    for (front, back) in moves {
        let (f, b) = (
            order.iter().position(|&x| x == front).unwrap_or(0),
            order.iter().position(|&x| x == back).unwrap_or(0),
        );
        if f < b {
            order.remove(f);
            order.insert(b, front);
        }
    }
    order
}

/// Resolves parts drawn across their parent (a table top seen from above over its legs, a
/// drawer drawn over its cabinet): every part's silhouette is rasterised on a coarse grid (a
/// 400th of the drawing's diagonal per cell) in its own view; walking each component's tree
/// from its root, a part whose silhouette and its parent's overlap by more than `limit` of
/// the smaller of the two moves, with the parts hanging from it, away from the parent along
/// its connection (as `explode` moves it), in steps of a cell, until they overlap no more
/// than that or it has moved half the diagonal. Parts that only meet at their connection
/// (legs under a seat, a handle on a mug) overlap little and stay where they are; a part seen
/// as its parent is ([`same_view`]: a door or a drawer front on a cabinet's front) overlaps
/// it as in the object, and stays.
#[allow(clippy::too_many_arguments)]
fn separate_overlaps(
    s: &Scene,
    mesh: &Mesh,
    components: &[Vec<usize>],
    parent: &[Option<usize>],
    adj: &[Vec<(usize, usize)>],
    offset: &mut [DVec2],
    limit: f64,
    diag: f64,
) {
    let n = s.names.len();
    let tris = ortho::part_triangles(mesh);
    let local: Vec<Vec<[f64; 2]>> = (0..n)
        .map(|p| {
            s.vertices[p]
                .iter()
                .map(|&v| {
                    let q = s.proj(p, ortho::vertex(mesh, v));
                    [q.x, q.y]
                })
                .collect()
        })
        .collect();
    if !(diag.is_finite() && diag > 0.0) {
        return;
    }
    let cell = diag / 400.0;
    // each part's silhouette in its own view plane, on a grid of `cell` anchored at 0
    let shapes: Vec<Canvas> = (0..n)
        .map(|p| {
            let slot: BTreeMap<u32, usize> = s.vertices[p].iter().enumerate().map(|(i, &v)| (v, i)).collect();
            let pts = &local[p];
            let mut e = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
            for q in pts {
                e = [e[0].min(q[0]), e[1].min(q[1]), e[2].max(q[0]), e[3].max(q[1])];
            }
            if !e[0].is_finite() {
                return Canvas::new(1.0 / cell, Window::covering(1.0 / cell, [0.0; 4], 0));
            }
            let mut c = Canvas::covering(1.0 / cell, e, 1);
            for &t in &tris[p] {
                let tri = mesh.triangles[t as usize].map(|v| pts[slot[&v]]);
                c.fill_triangle(tri, true);
            }
            c
        })
        .collect();
    let area: Vec<usize> = shapes.iter().map(Canvas::count).collect();
    let placed = |p: usize, offset: &[DVec2]| {
        let mut c = shapes[p].clone();
        c.col0 += (offset[p].x / cell).round() as i64;
        c.row0 += (offset[p].y / cell).round() as i64;
        c
    };
    let overlap = |a: &Canvas, b: &Canvas| {
        let mut x = a.clone();
        x.keep_within(b);
        x.count()
    };
    // the parts hanging from each part (itself included), children after parents
    let mut children = vec![Vec::new(); n];
    for (p, q) in parent.iter().enumerate() {
        if let Some(q) = *q {
            children[q].push(p);
        }
    }
    let subtree = |p: usize| {
        let mut out = vec![p];
        let mut k = 0;
        while k < out.len() {
            out.extend(children[out[k]].iter().copied());
            k += 1;
        }
        out
    };
    for comp in components {
        for &p in comp {
            let Some(q) = parent[p] else { continue };
            let smaller = area[p].min(area[q]);
            if smaller == 0 || same_view(&s.views[p], &s.views[q]) {
                continue;
            }
            let too_much = |offset: &[DVec2]| {
                overlap(&placed(p, offset), &placed(q, offset)) as f64 > limit * smaller as f64
            };
            if !too_much(offset) {
                continue;
            }
            let dir = away_from_parent(s, adj, offset, p, q, 1e-9).unwrap_or(DVec2::Y);
            let moved = subtree(p);
            let mut total = 0.0;
            while total < 0.5 * diag && too_much(offset) {
                for &r in &moved {
                    offset[r] += dir * cell;
                }
                total += cell;
            }
        }
    }
}

impl Placement {
    /// The union of the layers' extents in the common plane.
    pub(crate) fn bounds(&self) -> [f64; 4] {
        let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        for (e, o) in self.extent.iter().zip(&self.offset) {
            b = [
                b[0].min(e[0] + o.x),
                b[1].min(e[1] + o.y),
                b[2].max(e[2] + o.x),
                b[3].max(e[3] + o.y),
            ];
        }
        b
    }
}

fn run(inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let mesh = inputs.mesh("mesh")?;
    let scene = Scene::read(mesh, inputs.data("graph")?, inputs.data("cameras")?)?;
    let paper = Paper::from_params(params)?;
    let placement = place(
        &scene,
        mesh,
        params.names("order")?,
        params.float("explode")?,
        params.names("explode_parts")?,
        params.choice("components")? == "side-by-side",
        match params.choice("overlap")? {
            "join" => Overlap::Join {
                limit: params.float("overlap_limit")?,
                largest_root: params.choice("root")? == "largest",
            },
            "separate" => Overlap::Separate(params.float("overlap_limit")?),
            _ => Overlap::Keep,
        },
    )?;
    // every part is drawn in the view the placement chose for it
    let scene = Scene {
        views: placement.views.clone(),
        ..scene
    };
    let fit = paper.fit(placement.bounds())?;
    let n = scene.names.len();
    let origin: Vec<[f64; 2]> = (0..n)
        .map(|p| fit.apply(placement.offset[p].x, placement.offset[p].y))
        .collect();
    let sheet = |p: usize, x: DVec3| {
        let q = scene.proj(p, x);
        [origin[p][0] + fit.scale * q.x, origin[p][1] - fit.scale * q.y]
    };
    let parts: Vec<Json> = (0..n)
        .map(|p| {
            let e = placement.extent[p];
            let (a, b) = (
                [origin[p][0] + fit.scale * e[0], origin[p][1] - fit.scale * e[3]],
                [origin[p][0] + fit.scale * e[2], origin[p][1] - fit.scale * e[1]],
            );
            let mut j = json!({
                "name": scene.names[p],
                "origin_mm": origin[p].map(r6),
                "depth": r6(placement.depth[p]),
                "bounds_mm": ([a[0], a[1], b[0], b[1]].map(r6)),
                "view": scene.views[p].to_json(),
            });
            if let Some(q) = placement.parent[p] {
                j["parent"] = json!(scene.names[q]);
            }
            if let Some(how) = &placement.how[p] {
                let parent = placement.parent[p].map_or("", |q| scene.names[q].as_str());
                j["placed"] = json!(match how {
                    join::How::Root => "the root of its group".to_string(),
                    join::How::AtJoint => format!("at its joint with {parent:?}"),
                    join::How::ParentView { overlap } => format!(
                        "at its joint with {parent:?}, in {parent:?}'s view: its own laid it across {parent:?} ({:.0}% of the smaller)",
                        100.0 * overlap
                    ),
                    join::How::Inside { overlap } => format!(
                        "at its joint with {parent:?}, in {parent:?}'s view, inside {parent:?}'s box, which hides most of it as the object does: its own view laid it across {parent:?} ({:.0}% of the smaller)",
                        100.0 * overlap
                    ),
                    join::How::Moved { by, overlap } => format!(
                        "moved {:.1} mm off {parent:?}: its own view laid it across {parent:?} ({:.0}% of the smaller) and {parent:?}'s would hide over half of it",
                        fit.scale * by.length(),
                        100.0 * overlap
                    ),
                });
                if let join::How::Moved { by, .. } = how {
                    j["moved_mm"] = json!(r6(fit.scale * by.length()));
                }
            }
            j
        })
        .collect();
    let connections: Vec<Json> = scene
        .connections
        .iter()
        .map(|c| {
            let (u, v) = (sheet(c.i, c.point), sheet(c.j, c.point));
            let miss = ((u[0] - v[0]).powi(2) + (u[1] - v[1]).powi(2)).sqrt();
            json!({
                "parts": [scene.names[c.i], scene.names[c.j]],
                "at_mm": ([0.5 * (u[0] + v[0]), 0.5 * (u[1] + v[1])].map(r6)),
                "miss_mm": r6(miss),
            })
        })
        .collect();
    // what each miss is: a tree edge's child moved off (the move), or a cycle's residual
    let mut connections = connections;
    for (e, (c, j)) in scene.connections.iter().zip(connections.iter_mut()).enumerate() {
        if placement.how.iter().all(Option::is_none) {
            break;
        }
        j["tree"] = json!(placement.tree_edge[e]);
        if !placement.tree_edge[e] {
            j["closes_cycle"] = json!(true);
            continue;
        }
        let child = if placement.parent[c.i] == Some(c.j) {
            c.i
        } else {
            c.j
        };
        if let Some(join::How::Moved { .. }) = placement.how[child] {
            j["moved"] = json!(scene.names[child]);
        }
    }
    let layout = json!({
        "paper": paper.to_json(),
        "scale": r6(fit.scale),
        "order": placement.order.iter().map(|&p| scene.names[p].clone()).collect::<Vec<_>>(),
        "parts": parts,
        "connections": connections,
        "components": placement
            .components
            .iter()
            .map(|c| c.iter().map(|&p| scene.names[p].clone()).collect::<Vec<_>>())
            .collect::<Vec<_>>(),
    });
    // picture
    let mut svg = String::new();
    let (w, h) = (paper.width_mm, paper.height_mm);
    let _ = writeln!(
        svg,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}mm\" height=\"{h}mm\" viewBox=\"0 0 {w} {h}\">"
    );
    let _ = writeln!(
        svg,
        "<rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" fill=\"#ffffff\" stroke=\"#000000\" stroke-width=\"0.3\"/>"
    );
    let [ix0, iy0, ix1, iy1] = paper.inner();
    let _ = writeln!(
        svg,
        "<rect x=\"{ix0:.2}\" y=\"{iy0:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"none\" stroke=\"#999999\" stroke-width=\"0.2\" stroke-dasharray=\"2 1\"/>",
        ix1 - ix0,
        iy1 - iy0
    );
    for &p in &placement.order {
        let pts: Vec<DVec2> = scene.vertices[p]
            .iter()
            .map(|&v| {
                let q = sheet(p, ortho::vertex(mesh, v));
                DVec2::new(q[0], q[1])
            })
            .collect();
        let hl = crate::geom::convex_hull(pts);
        let mut path = String::new();
        for q in &hl {
            let _ = write!(path, "{:.2},{:.2} ", q.x, q.y);
        }
        let _ = writeln!(
            svg,
            "<polygon points=\"{}\" fill=\"#d8d8d8\" fill-opacity=\"0.85\" stroke=\"#000000\" stroke-width=\"0.4\"/>",
            path.trim_end()
        );
        let b = parts[p]["bounds_mm"]
            .as_array()
            .map(|a| a.iter().filter_map(Json::as_f64).collect::<Vec<_>>());
        if let Some(b) = b.filter(|b| b.len() == 4) {
            let _ = writeln!(
                svg,
                "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"none\" stroke=\"#3060c0\" stroke-width=\"0.2\" stroke-dasharray=\"1 1\"/>",
                b[0],
                b[1],
                b[2] - b[0],
                b[3] - b[1]
            );
        }
    }
    for c in &scene.connections {
        for q in [sheet(c.i, c.point), sheet(c.j, c.point)] {
            let _ = writeln!(
                svg,
                "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"1\" fill=\"#c03030\"/>",
                q[0], q[1]
            );
        }
    }
    for &p in &placement.order {
        let c = sheet(p, scene.centers[p]);
        let _ = writeln!(
            svg,
            "<text x=\"{:.2}\" y=\"{:.2}\" font-family=\"sans-serif\" font-size=\"4\" text-anchor=\"middle\">{}</text>",
            c[0],
            c[1],
            escape(&scene.names[p])
        );
    }
    svg.push_str("</svg>\n");
    Ok(Outputs::from([
        ("layout", Value::Data(layout)),
        ("picture", Value::Vector(svg)),
    ]))
}

#[cfg(test)]
pub(crate) mod tests;

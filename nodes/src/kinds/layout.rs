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
    version: 3,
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
            ty: ParamType::Choice(&["separate", "keep"]),
            default: Default::Choice("separate"),
            unit: "",
            doc: "a part drawn across its parent (overlapping it by more than overlap_limit of the smaller) moves away from it along their connection until it does not, unless the two are seen alike (a door on a cabinet's front), which stay and are painted in the order a render from their view shows; keep places every part where its connection puts it, in the farthest-vertex order (the thesis)",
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

/// One connection between parts i and j at the 3D point a.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Connection {
    pub i: usize,
    pub j: usize,
    pub point: DVec3,
}

/// Everything the placement needs, read and checked from the inputs.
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
    /// Per component, its parts (the first is its root, the farthest).
    pub components: Vec<Vec<usize>>,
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
    separate: Option<f64>,
) -> Result<Placement, NodeError> {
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
        let off = if edges >= comp.len() {
            least_squares(s, comp, root)?
        } else {
            off
        };
        for &p in comp {
            offset[p] = off[p];
            parent[p] = par[p];
        }
    }
    let extent: Vec<[f64; 4]> = (0..n)
        .map(|p| {
            let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
            for &v in &s.vertices[p] {
                let q = s.views[p].project(vertex(v));
                b = [b[0].min(q.x), b[1].min(q.y), b[2].max(q.x), b[3].max(q.y)];
            }
            b
        })
        .collect();
    let union = |offset: &[DVec2], parts: &mut dyn Iterator<Item = usize>| {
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
    let order = if separate.is_some() && !user_order {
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
    })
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
            "separate" => Some(params.float("overlap_limit")?),
            _ => None,
        },
    )?;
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
            json!({
                "name": scene.names[p],
                "origin_mm": origin[p].map(r6),
                "depth": r6(placement.depth[p]),
                "bounds_mm": ([a[0], a[1], b[0], b[1]].map(r6)),
            })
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
pub(crate) mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    /// The 12 outward triangles of a box whose corners are numbered as [`box_corners`] does.
    pub(crate) const BOX_TRIANGLES: [[u32; 3]; 12] = [
        [0, 3, 2],
        [0, 2, 1],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [2, 3, 7],
        [2, 7, 6],
        [1, 2, 6],
        [1, 6, 5],
        [0, 4, 7],
        [0, 7, 3],
    ];

    /// The 8 corners of the axis-aligned box `lo`..`hi`: the bottom face counter-clockwise
    /// seen from above from `lo`, then the top face likewise.
    pub(crate) fn box_corners<T: Copy>(lo: [T; 3], hi: [T; 3]) -> [[T; 3]; 8] {
        std::array::from_fn(|k| {
            [
                if [1, 2, 5, 6].contains(&k) { hi[0] } else { lo[0] },
                if [2, 3, 6, 7].contains(&k) { hi[1] } else { lo[1] },
                if k >= 4 { hi[2] } else { lo[2] },
            ]
        })
    }

    /// Axis-aligned boxes, 12 outward triangles each, box k in part `list[k].0` of `names`.
    pub(crate) fn boxes_in_parts(list: &[(usize, [f64; 3], [f64; 3])], names: &[&str]) -> Mesh {
        let mut m = Mesh {
            vertices: vec![],
            triangles: vec![],
            triangle_parts: vec![],
            part_names: names.iter().map(|s| s.to_string()).collect(),
        };
        for &(p, lo, hi) in list {
            let base = m.vertices.len() as u32;
            m.vertices
                .extend(box_corners(lo, hi).map(|c| c.map(|x| x as f32)));
            for t in BOX_TRIANGLES {
                m.triangles.push(t.map(|i| base + i));
                m.triangle_parts.push(p as u32);
            }
        }
        m
    }

    /// Axis-aligned boxes, each its own part, 12 outward triangles each.
    pub(crate) fn boxes(list: &[(&str, [f32; 3], [f32; 3])]) -> Mesh {
        let boxes: Vec<_> = list
            .iter()
            .enumerate()
            .map(|(p, (_, lo, hi))| (p, lo.map(f64::from), hi.map(f64::from)))
            .collect();
        let names: Vec<&str> = list.iter().map(|b| b.0).collect();
        boxes_in_parts(&boxes, &names)
    }

    pub(crate) fn cam(d: [f64; 3], up: [f64; 3], c: [f64; 3]) -> Json {
        View::new(DVec3::from_array(d), DVec3::from_array(up), DVec3::from_array(c)).to_json()
    }

    /// A graph (parts-node JSON) with the given centres and connections.
    pub(crate) fn graph(names: &[&str], centers: &[[f64; 3]], edges: &[(usize, usize, [f64; 3])]) -> Json {
        json!({
            "parts": names.iter().zip(centers).map(|(n, c)| json!({"name": n, "center": c})).collect::<Vec<_>>(),
            "edges": edges.iter().map(|(i, j, a)| json!({"parts": [names[*i], names[*j]], "point": a})).collect::<Vec<_>>(),
        })
    }

    /// Cameras JSON: master from -y, part cameras from the given (direction, up) list.
    pub(crate) fn cameras(names: &[&str], centers: &[[f64; 3]], dirs: &[([f64; 3], [f64; 3])]) -> Json {
        let mut parts = Vec::new();
        for ((n, c), (d, u)) in names.iter().zip(centers).zip(dirs) {
            let mut j = cam(*d, *u, *c);
            j["name"] = json!(n);
            parts.push(j);
        }
        json!({ "master": cam([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0; 3]), "parts": parts })
    }

    pub(crate) fn run_layout(
        mesh: &Mesh,
        g: &Json,
        c: &Json,
        extra: &[(&str, ParamValue)],
    ) -> Result<Outputs, NodeError> {
        let mut p = KIND.default_params();
        for (k, v) in extra {
            p.insert(k.to_string(), v.clone());
        }
        let inputs = Inputs::new(BTreeMap::from([
            ("mesh", Arc::new(Value::Mesh(mesh.clone()))),
            ("graph", Arc::new(Value::Data(g.clone()))),
            ("cameras", Arc::new(Value::Data(c.clone()))),
        ]));
        (KIND.run)(&inputs, &Params::new(p), &Context::default())
    }

    /// A little table: a top, four legs under its corners, each leg seen from its own side.
    pub(crate) fn table() -> (Mesh, Json, Json) {
        let m = boxes(&[
            ("top", [-2.0, -1.0, 2.0], [2.0, 1.0, 2.3]),
            ("leg-a", [-2.0, -1.0, 0.0], [-1.7, -0.7, 2.0]),
            ("leg-b", [1.7, -1.0, 0.0], [2.0, -0.7, 2.0]),
            ("leg-c", [-2.0, 0.7, 0.0], [-1.7, 1.0, 2.0]),
            ("leg-d", [1.7, 0.7, 0.0], [2.0, 1.0, 2.0]),
        ]);
        let names = ["top", "leg-a", "leg-b", "leg-c", "leg-d"];
        let centers = [
            [0.0, 0.0, 2.15],
            [-1.85, -0.85, 1.0],
            [1.85, -0.85, 1.0],
            [-1.85, 0.85, 1.0],
            [1.85, 0.85, 1.0],
        ];
        let edges: Vec<(usize, usize, [f64; 3])> = (1..5)
            .map(|k| (0, k, [centers[k][0], centers[k][1], 2.0]))
            .collect();
        let g = graph(&names, &centers, &edges);
        // the top from above (tilted), legs from the front or the side
        let dirs = [
            ([0.0, 0.6, -0.8], [0.0, 0.8, 0.6]),
            ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
            ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
            ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
            ([1.0, 0.3, 0.0], [0.0, 0.0, 1.0]),
        ];
        let c = cameras(&names, &centers, &dirs);
        (m, g, c)
    }

    fn layout_of(o: &Outputs) -> &Json {
        match &o["layout"] {
            Value::Data(d) => d,
            _ => panic!("layout is not data"),
        }
    }

    /// The entry named `name` of `doc["parts"]`.
    pub(crate) fn part_named<'a>(doc: &'a Json, name: &str) -> &'a Json {
        doc["parts"]
            .as_array()
            .unwrap()
            .iter()
            .find(|q| q["name"] == name)
            .unwrap()
    }

    /// A JSON array of numbers.
    pub(crate) fn floats(v: &Json) -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    }

    /// A JSON array of strings.
    pub(crate) fn strs(v: &Json) -> Vec<&str> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap())
            .collect()
    }

    /// Sheet position of a 3D point of part `name` by the interfaces' formula.
    pub(crate) fn on_sheet(layout: &Json, cams: &Json, name: &str, p: [f64; 3]) -> [f64; 2] {
        let part = part_named(layout, name);
        let v = View::from_json(part_named(cams, name)).unwrap();
        let q = v.project(DVec3::from_array(p));
        let s = layout["scale"].as_f64().unwrap();
        let o = [
            part["origin_mm"][0].as_f64().unwrap(),
            part["origin_mm"][1].as_f64().unwrap(),
        ];
        [o[0] + s * q.x, o[1] - s * q.y]
    }

    #[test]
    fn tree_connection_points_meet_on_the_sheet() {
        let (m, g, c) = table();
        // the thesis' placement (the top, seen from above, lies over the legs' tops, so the
        // default moves legs off it)
        let keep = ("overlap", ParamValue::Choice("keep".into()));
        let out = run_layout(&m, &g, &c, &[keep]).unwrap();
        let l = layout_of(&out);
        for e in g["edges"].as_array().unwrap() {
            let a = floats(&e["point"]);
            let (i, j) = (e["parts"][0].as_str().unwrap(), e["parts"][1].as_str().unwrap());
            let (u, v) = (
                on_sheet(l, &c, i, [a[0], a[1], a[2]]),
                on_sheet(l, &c, j, [a[0], a[1], a[2]]),
            );
            let d = ((u[0] - v[0]).powi(2) + (u[1] - v[1]).powi(2)).sqrt();
            // within a pixel at 10 px/mm
            assert!(d < 0.1, "{i}-{j}: {d} mm apart");
        }
        assert!(l["connections"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["miss_mm"].as_f64().unwrap() < 1e-3));
        // the master looks along +y: the far legs (y = 0.7..1) come first, the top (y up to 1) too
        let order = strs(&l["order"]);
        assert_eq!(order, ["top", "leg-c", "leg-d", "leg-a", "leg-b"]);
        assert!(matches!(&out["picture"], Value::Vector(s) if s.contains(">leg-a</text>")));
    }

    #[test]
    fn paper_fit_respects_margins_and_centres() {
        let (m, g, c) = table();
        for (paper, margin) in [("braille", 12.7), ("a4", 30.0), ("tabloid", 5.0)] {
            let out = run_layout(
                &m,
                &g,
                &c,
                &[
                    ("paper", ParamValue::Choice(paper.into())),
                    ("margin", ParamValue::Float(margin)),
                    ("title_space", ParamValue::Float(0.0)),
                    ("key_space", ParamValue::Float(0.0)),
                ],
            )
            .unwrap();
            let l = layout_of(&out);
            let (w, h) = (
                l["paper"]["width_mm"].as_f64().unwrap(),
                l["paper"]["height_mm"].as_f64().unwrap(),
            );
            // every vertex of every part inside the margins; the extent touches two opposite margins
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for (t, &part) in m.triangles.iter().zip(&m.triangle_parts) {
                for &v in t {
                    let p = m.vertices[v as usize].map(|x| x as f64);
                    let q = on_sheet(l, &c, &m.part_names[part as usize], p);
                    for k in 0..2 {
                        lo[k] = lo[k].min(q[k]);
                        hi[k] = hi[k].max(q[k]);
                    }
                }
            }
            let tol = 1e-3;
            assert!(lo[0] >= margin - tol && lo[1] >= margin - tol, "{paper}: {lo:?}");
            assert!(
                hi[0] <= w - margin + tol && hi[1] <= h - margin + tol,
                "{paper}: {hi:?}"
            );
            let touches_x = (lo[0] - margin).abs() < tol && (hi[0] - (w - margin)).abs() < tol;
            let touches_y = (lo[1] - margin).abs() < tol && (hi[1] - (h - margin)).abs() < tol;
            assert!(touches_x || touches_y, "{paper}: not as large as fits");
            assert!(
                ((lo[0] + hi[0]) / 2.0 - w / 2.0).abs() < tol
                    && ((lo[1] + hi[1]) / 2.0 - h / 2.0).abs() < tol
            );
        }
    }

    #[test]
    fn order_override_and_its_errors() {
        let (m, g, c) = table();
        let want = ["leg-a", "leg-b", "leg-c", "leg-d", "top"];
        let names = ParamValue::Names(want.iter().map(|s| s.to_string()).collect());
        let out = run_layout(&m, &g, &c, &[("order", names)]).unwrap();
        let order = strs(&layout_of(&out)["order"]);
        assert_eq!(order, want);
        let e = run_layout(
            &m,
            &g,
            &c,
            &[("order", ParamValue::Names(vec!["top".into(), "leg-a".into()]))],
        )
        .unwrap_err();
        assert!(
            e.message.contains("leaves out leg-b, leg-c, leg-d"),
            "{}",
            e.message
        );
        let e = run_layout(&m, &g, &c, &[("order", ParamValue::Names(vec!["seat".into()]))]).unwrap_err();
        assert!(e.message.contains("\"seat\""), "{}", e.message);
    }

    #[test]
    fn least_squares_equals_traversal_on_a_tree_and_spreads_a_cycle() {
        let (m, g, c) = table();
        let s = Scene::read(&m, &g, &c).unwrap();
        let comp: Vec<usize> = (0..5).collect();
        let n = s.names.len();
        let mut adj = vec![Vec::new(); n];
        for (e, k) in s.connections.iter().enumerate() {
            adj[k.i].push((k.j, e));
            adj[k.j].push((k.i, e));
        }
        for root in 0..5 {
            let (t, _) = traverse(&s, &comp, root, &adj);
            let l = least_squares(&s, &comp, root).unwrap();
            for p in 0..5 {
                assert!(
                    (t[p] - l[p]).length() < 1e-9,
                    "root {root}, part {p}: {:?} vs {:?}",
                    t[p],
                    l[p]
                );
            }
        }
        // close a cycle: leg-a and leg-b joined by a rail at a point their cameras disagree on
        let mut g2 = g.clone();
        g2["edges"]
            .as_array_mut()
            .unwrap()
            .push(json!({"parts": ["leg-a", "leg-b"], "point": [0.0, -0.85, 0.5]}));
        let s2 = Scene::read(&m, &g2, &c).unwrap();
        let l = least_squares(&s2, &comp, 0).unwrap();
        let miss = |off: &[DVec2], k: &Connection| {
            (off[k.i] + s2.proj(k.i, k.point)) - (off[k.j] + s2.proj(k.j, k.point))
        };
        let total = |off: &[DVec2]| {
            s2.connections
                .iter()
                .map(|k| miss(off, k).length_squared())
                .sum::<f64>()
        };
        let mut adj2 = vec![Vec::new(); n];
        for (e, k) in s2.connections.iter().enumerate() {
            adj2[k.i].push((k.j, e));
            adj2[k.j].push((k.i, e));
        }
        let (t, _) = traverse(&s2, &comp, 0, &adj2);
        // the traversal leaves the whole miss on the closing edge; least squares does better
        assert!(total(&l) < total(&t) - 1e-6, "{} vs {}", total(&l), total(&t));
        // and is a minimum: any small change of one offset makes it worse
        for p in 1..5 {
            for d in [DVec2::X, DVec2::Y, -DVec2::X, -DVec2::Y] {
                let mut o = l.clone();
                o[p] += d * 1e-3;
                assert!(total(&o) > total(&l));
            }
        }
        // the node runs on it and reports the misses
        let out = run_layout(&m, &g2, &c, &[]).unwrap();
        let miss: f64 = layout_of(&out)["connections"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["miss_mm"].as_f64().unwrap())
            .sum();
        assert!(miss > 0.0);
    }

    /// A cabinet seen from the front with a drawer seen from above (as the part camera's
    /// larger-face rule drew the furniture meshes' drawers): the drawer's layer lands on the
    /// cabinet's. Returns the overlap of their bounds as a share of the drawer's.
    fn drawer_overlap(extra: &[(&str, ParamValue)]) -> f64 {
        let m = boxes(&[
            ("cabinet", [0.0, 0.0, 0.0], [4.0, 1.0, 4.0]),
            ("drawer", [1.0, -0.5, 0.5], [3.0, 0.5, 1.5]),
        ]);
        let names = ["cabinet", "drawer"];
        let centers = [[2.0, 0.5, 2.0], [2.0, 0.0, 1.0]];
        let g = graph(&names, &centers, &[(0, 1, [2.0, 0.0, 1.0])]);
        let front = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        let above = ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0]);
        let c = cameras(&names, &centers, &[front, above]);
        let out = run_layout(&m, &g, &c, extra).unwrap();
        let l = layout_of(&out);
        let a = floats(&part_named(l, "cabinet")["bounds_mm"]);
        let b = floats(&part_named(l, "drawer")["bounds_mm"]);
        let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
        let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
        w * h / ((b[2] - b[0]) * (b[3] - b[1]))
    }

    #[test]
    fn a_part_drawn_across_its_parent_moves_off_it_unless_kept() {
        let kept = drawer_overlap(&[("overlap", ParamValue::Choice("keep".into()))]);
        assert!(
            kept > 0.9,
            "the thesis' placement: the drawer lies on the cabinet ({kept})"
        );
        let moved = drawer_overlap(&[]);
        // boxes are their own silhouettes: at most the limit (0.3) and a grid cell's worth
        assert!(moved <= 0.32, "the drawer still lies {moved} on the cabinet");
        assert!(moved > 0.2, "moved farther than needed: {moved}");
        let looser = drawer_overlap(&[("overlap_limit", ParamValue::Float(0.6))]);
        assert!(looser > moved + 0.2 && looser <= 0.62, "{looser} against {moved}");
    }

    /// A low frame and a cushion on it, both seen from the front (the master's view): the
    /// cushion covers the frame's front, yet its box reaches farther back than the frame's.
    fn cushion_on_frame(extra: &[(&str, ParamValue)]) -> (Vec<String>, f64, f64) {
        let m = boxes(&[
            ("frame", [0.0, 0.0, 0.0], [4.0, 1.0, 1.0]),
            ("cushion", [0.5, -0.5, 0.5], [3.5, 1.5, 2.0]),
        ]);
        let names = ["frame", "cushion"];
        let centers = [[2.0, 0.5, 0.5], [2.0, 0.5, 1.25]];
        let g = graph(&names, &centers, &[(0, 1, [2.0, 0.5, 0.75])]);
        let front = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        let c = cameras(&names, &centers, &[front, front]);
        let out = run_layout(&m, &g, &c, extra).unwrap();
        let l = layout_of(&out);
        let order = strs(&l["order"]).into_iter().map(String::from).collect();
        let a = floats(&part_named(l, "frame")["bounds_mm"]);
        let b = floats(&part_named(l, "cushion")["bounds_mm"]);
        let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
        let miss = l["connections"][0]["miss_mm"].as_f64().unwrap();
        (order, h / (a[3] - a[1]), miss)
    }

    #[test]
    fn parts_seen_alike_overlap_as_in_the_object_the_front_one_painted_last() {
        // the thesis: farthest box vertex first, so the cushion goes under the frame
        let (order, _, _) = cushion_on_frame(&[("overlap", ParamValue::Choice("keep".into()))]);
        assert_eq!(order, ["cushion", "frame"]);
        // by default the cushion, in front where the two cover the same place, is painted
        // after the frame, and neither moves: they overlap as the object shows them
        let (order, overlap, miss) = cushion_on_frame(&[]);
        assert_eq!(order, ["frame", "cushion"]);
        assert!(
            overlap > 0.4,
            "the cushion still covers half the frame's height: {overlap}"
        );
        assert!(miss < 1e-6, "the connection still meets: {miss} mm");
        // a listed order is the user's
        let listed = ParamValue::Names(vec!["cushion".into(), "frame".into()]);
        let (order, _, _) = cushion_on_frame(&[("order", listed)]);
        assert_eq!(order, ["cushion", "frame"]);
    }

    #[test]
    fn components_and_explode() {
        let (m, mut g, c) = table();
        // cut leg-d loose: it keeps its master-view place
        g["edges"].as_array_mut().unwrap().pop();
        let out = run_layout(&m, &g, &c, &[]).unwrap();
        let l = layout_of(&out);
        assert_eq!(l["components"].as_array().unwrap().len(), 2);
        let d = on_sheet(l, &c, "leg-d", [1.85, 0.85, 1.0]);
        let a = on_sheet(l, &c, "leg-a", [-1.85, -0.85, 1.0]);
        assert!(d[0] > a[0], "leg-d right of leg-a as the master sees them");
        let side = run_layout(
            &m,
            &g,
            &c,
            &[("components", ParamValue::Choice("side-by-side".into()))],
        )
        .unwrap();
        let ls = layout_of(&side);
        let top = ls["parts"][0]["bounds_mm"].as_array().unwrap()[2]
            .as_f64()
            .unwrap();
        let leg = ls["parts"][4]["bounds_mm"].as_array().unwrap()[0]
            .as_f64()
            .unwrap();
        assert!(leg > top, "side by side: leg-d right of the table");
        // explode: connected points come apart, by about the share asked
        let (m, g, c) = table();
        let out = run_layout(&m, &g, &c, &[("explode", ParamValue::Float(0.1))]).unwrap();
        let l = layout_of(&out);
        for k in l["connections"].as_array().unwrap() {
            assert!(k["miss_mm"].as_f64().unwrap() > 5.0, "{k}");
        }
    }

    #[test]
    fn explode_parts_moves_only_the_parts_named() {
        let (m, g, c) = table();
        // (parts kept where their connections put them, so only the explosion moves them)
        let miss = |over: &[(&str, ParamValue)]| -> BTreeMap<String, f64> {
            let mut over = over.to_vec();
            over.push(("overlap", ParamValue::Choice("keep".into())));
            let out = run_layout(&m, &g, &c, &over).unwrap();
            layout_of(&out)["connections"]
                .as_array()
                .unwrap()
                .iter()
                .map(|k| (strs(&k["parts"])[1].to_string(), k["miss_mm"].as_f64().unwrap()))
                .collect()
        };
        let names = |n: &[&str]| ParamValue::Names(n.iter().map(|s| s.to_string()).collect());
        // one leg: it alone comes off the top, by the default share when explode is 0
        let one = miss(&[("explode_parts", names(&["leg-b"]))]);
        assert!(one["leg-b"] > 5.0, "{one:?}");
        for leg in ["leg-a", "leg-c", "leg-d"] {
            assert!(one[leg] < 1e-6, "{leg}: {one:?}");
        }
        // a farther share moves it farther
        let far = miss(&[
            ("explode_parts", names(&["leg-b"])),
            ("explode", ParamValue::Float(0.4)),
        ]);
        assert!(far["leg-b"] > 1.5 * one["leg-b"], "{far:?} {one:?}");
        // the top has no parent: naming it pushes every leg off it
        let top = miss(&[("explode_parts", names(&["top"]))]);
        assert!(top.values().all(|&d| d > 5.0), "{top:?}");
        let e = run_layout(&m, &g, &c, &[("explode_parts", names(&["seat"]))]).unwrap_err();
        assert!(e.message.contains("\"seat\""), "{}", e.message);
    }

    #[test]
    fn clear_errors() {
        let (m, g, c) = table();
        let mut c2 = c.clone();
        c2["parts"].as_array_mut().unwrap().remove(2);
        let e = run_layout(&m, &g, &c2, &[]).unwrap_err();
        assert!(e.message.contains("\"leg-b\" has no camera"), "{}", e.message);
        let e = run_layout(&m, &json!({}), &c, &[]).unwrap_err();
        assert!(e.message.contains("graph"), "{}", e.message);
    }
}

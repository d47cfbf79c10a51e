//! `skeleton`: a 1D curve skeleton per part (thesis sec 4.1.1, 4.3.3), from the level sets of
//! the geodesic distance (a Reeb graph, after Verroust & Lazarus 2000) instead of CGAL's mean
//! curvature skeleton.
//!
//! Per part: vertices closer than `weld` (a share of the part's bounding-box diagonal) are
//! made one, so meshes split per face normal hold together; triangles that collapse are
//! dropped. Each connected component (triangles sharing a welded vertex) no smaller than
//! `min_component` of the part's diagonal gets its own skeleton: the source is the end of a
//! double sweep (the vertex farthest along the edge graph from the vertex farthest from the
//! component's centre), the function f is the Dijkstra distance from it over the edges. The
//! range of f is cut into slabs `spacing` x the component's diagonal wide; every triangle is
//! clipped exactly to each slab it spans, and the clipped pieces of one slab that share a
//! vertex or an edge segment inside the slab form one node at their area-weighted centroid.
//! Pieces of one triangle in consecutive slabs join their nodes. The resulting graph (splits
//! and merges of the level sets: branches and loops) is cut into branches between nodes of
//! degree other than 2; end branches shorter than `prune` x the diagonal (shortest first) and
//! loops of less than twice that are removed, branches meeting at what becomes a degree-2 node
//! are joined, then each branch is smoothed with `smoothing` passes of a (1, 2, 1)/4 filter,
//! its ends fixed. A closed loop is written as a polyline whose last point equals its first.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap, HashSet};
use std::fmt::Write;

use glam::DVec2;
use rayon::prelude::*;
use serde_json::json;

use crate::api::*;
use crate::geom::{convex_hull, cross, dist, dot, lerp, sub, V3};
use crate::sheet::{r6, xml_escape as escape};

pub const KIND: NodeKind = NodeKind {
    name: "skeleton",
    version: 3,
    doc: "a curve skeleton per part: level sets of the geodesic distance from an end (Reeb graph), pruned and smoothed",
    inputs: &[PortSpec::new(
        "mesh",
        PortType::Mesh,
        "the mesh with its named parts",
    )],
    outputs: &[
        PortSpec::new(
            "skeleton",
            PortType::Data,
            "per part: polylines (branches; a loop ends where it starts) and their total length",
        ),
        PortSpec::new(
            "picture",
            PortType::Vector,
            "the parts in light grey and their skeletons, front view (x right, z up)",
        ),
    ],
    params: &[
        ParamSpec {
            name: "spacing",
            ty: ParamType::Float { min: 0.002, max: 0.5 },
            default: Default::Float(0.02),
            unit: "",
            doc: "level-set spacing as a share of each connected component's bounding-box diagonal",
        },
        ParamSpec {
            name: "prune",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.1),
            unit: "",
            doc: "end branches shorter than this share of the component's diagonal are removed, loops shorter than twice it too",
        },
        ParamSpec {
            name: "smoothing",
            ty: ParamType::Int { min: 0, max: 100 },
            default: Default::Int(4),
            unit: "",
            doc: "passes of (1, 2, 1)/4 smoothing along each branch, its ends fixed",
        },
        ParamSpec {
            name: "weld",
            ty: ParamType::Float { min: 0.0, max: 0.05 },
            default: Default::Float(0.001),
            unit: "",
            doc: "vertices closer than this share of the part's bounding-box diagonal are welded into one",
        },
        ParamSpec {
            name: "compact",
            ty: ParamType::Choice(&["principal-axis", "geodesic"]),
            default: Default::Choice("principal-axis"),
            unit: "",
            doc: "level sets on compact components (boxes, plates, straight rods, balls: each projection along their frame covers 70% of its rectangle): across their long axis, a straight centre line, or of the geodesic distance like bent parts (a plate's runs corner to corner)",
        },
        ParamSpec {
            name: "min_component",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.05),
            unit: "",
            doc: "connected components smaller than this share of the part's diagonal get no skeleton (the largest always does)",
        },
    ],
    run,
};

/// The skeleton's parameters, shares of the sizes they name.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Settings {
    pub spacing: f64,
    pub prune: f64,
    pub smoothing: usize,
    pub weld: f64,
    pub min_component: f64,
    /// Compact components take the height along their long axis as f.
    pub compact_axis: bool,
}

impl std::default::Default for Settings {
    fn default() -> Self {
        Settings {
            spacing: 0.02,
            prune: 0.1,
            smoothing: 4,
            weld: 0.001,
            min_component: 0.05,
            compact_axis: true,
        }
    }
}

/// The skeleton of one part: its branches (a loop's last point is its first) and total length.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PartSkeleton {
    pub polylines: Vec<Vec<V3>>,
    pub length: f64,
}

fn bbox(points: impl IntoIterator<Item = V3>) -> (V3, V3) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

fn polyline_length(line: &[V3]) -> f64 {
    line.windows(2).map(|w| dist(w[0], w[1])).sum()
}

struct UnionFind(Vec<u32>);

impl UnionFind {
    fn new(n: usize) -> Self {
        UnionFind((0..n as u32).collect())
    }
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let up = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = up;
            x = up;
        }
        x
    }
    /// Joins the sets of a and b; the smaller root becomes the root (deterministic).
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        match ra.cmp(&rb) {
            Ordering::Less => self.0[rb as usize] = ra,
            Ordering::Greater => self.0[ra as usize] = rb,
            Ordering::Equal => {}
        }
    }
}

/// Welds points closer than `tol` (greedy in index order: a point joins the lowest-numbered
/// earlier representative within `tol`, else becomes one). Returns per point its
/// representative's number (0.. in order of first appearance) and the representatives.
fn weld(points: &[V3], tol: f64) -> (Vec<u32>, Vec<V3>) {
    let mut map = Vec::with_capacity(points.len());
    let mut reps: Vec<V3> = Vec::new();
    if tol <= 0.0 {
        let mut seen: HashMap<[u64; 3], u32> = HashMap::new();
        for p in points {
            let key = p.map(|x| (x + 0.0).to_bits());
            let id = *seen.entry(key).or_insert_with(|| {
                reps.push(*p);
                reps.len() as u32 - 1
            });
            map.push(id);
        }
        return (map, reps);
    }
    // cells twice the tolerance wide: a point within tol lies in the point's cell or in the
    // neighbour on the nearer side along each axis (8 cells)
    let cell = 2.0 * tol;
    let mut grid: HashMap<[i64; 3], Vec<u32>> = HashMap::new();
    for p in points {
        let f = p.map(|x| x / cell);
        let base = f.map(|x| x.floor() as i64);
        let side = [0, 1, 2].map(|k| if f[k] - (base[k] as f64) < 0.5 { -1 } else { 1 });
        let mut best = u32::MAX;
        for m in 0..8 {
            let key = [0, 1, 2].map(|k| base[k] + if m >> k & 1 == 1 { side[k] } else { 0 });
            if let Some(list) = grid.get(&key) {
                for &r in list {
                    if r < best && dist(reps[r as usize], *p) <= tol {
                        best = r;
                    }
                }
            }
        }
        if best == u32::MAX {
            best = reps.len() as u32;
            reps.push(*p);
            grid.entry(base).or_default().push(best);
        }
        map.push(best);
    }
    (map, reps)
}

#[derive(Clone, Copy, PartialEq)]
struct Item(f64, u32);
impl Eq for Item {}
impl PartialOrd for Item {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Item {
    // a min-heap on (distance, vertex)
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

/// Edge-graph distances from `source` over a CSR adjacency (neighbour, length).
fn dijkstra(start: &[usize], adj: &[(u32, f64)], source: usize) -> Vec<f64> {
    let n = start.len() - 1;
    let mut d = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    d[source] = 0.0;
    heap.push(Item(0.0, source as u32));
    while let Some(Item(du, u)) = heap.pop() {
        let u = u as usize;
        if du > d[u] {
            continue;
        }
        for &(v, w) in &adj[start[u]..start[u + 1]] {
            let dv = du + w;
            if dv < d[v as usize] {
                d[v as usize] = dv;
                heap.push(Item(dv, v));
            }
        }
    }
    d
}

/// The index of the largest value (the first of equals).
fn argmax(values: impl IntoIterator<Item = f64>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (i, v) in values.into_iter().enumerate() {
        if v > best.1 {
            best = (i, v);
        }
    }
    best.0
}

/// A convex polygon of at most 5 corners (a triangle cut by two parallel planes), each corner
/// with its function value.
#[derive(Clone, Copy)]
struct Poly {
    n: usize,
    p: [V3; 5],
    f: [f64; 5],
}

impl Poly {
    /// Keeps the side where `sign * (f - level) >= 0`.
    fn clip(&self, level: f64, sign: f64) -> Poly {
        let mut out = Poly {
            n: 0,
            p: [[0.0; 3]; 5],
            f: [0.0; 5],
        };
        let mut push = |p: V3, f: f64| {
            if out.n < 5 {
                out.p[out.n] = p;
                out.f[out.n] = f;
                out.n += 1;
            }
        };
        for i in 0..self.n {
            let j = (i + 1) % self.n;
            let (si, sj) = (sign * (self.f[i] - level), sign * (self.f[j] - level));
            if si >= 0.0 {
                push(self.p[i], self.f[i]);
            }
            if (si >= 0.0) != (sj >= 0.0) {
                let t = si / (si - sj);
                push(lerp(self.p[i], self.p[j], t), level);
            }
        }
        out
    }
    /// Area and area-weighted centroid sum (fan from the first corner), and the corner mean.
    fn moments(&self) -> (f64, V3, V3) {
        let (mut area, mut sum) = (0.0, [0.0; 3]);
        for i in 1..self.n.saturating_sub(1) {
            let (a, b, c) = (self.p[0], self.p[i], self.p[i + 1]);
            let w = 0.5 * dot(cross(sub(b, a), sub(c, a)), cross(sub(b, a), sub(c, a))).sqrt();
            area += w;
            for k in 0..3 {
                sum[k] += w * (a[k] + b[k] + c[k]) / 3.0;
            }
        }
        let mut mean = [0.0; 3];
        for i in 0..self.n {
            for (m, x) in mean.iter_mut().zip(self.p[i]) {
                *m += x / self.n as f64;
            }
        }
        (area, sum, mean)
    }
}

/// A branch of the skeleton graph: node indices from end `a` to end `b`.
#[derive(Clone, Debug)]
struct Branch {
    nodes: Vec<usize>,
    length: f64,
    /// A loop through no junction.
    cycle: bool,
}

impl Branch {
    fn a(&self) -> usize {
        self.nodes[0]
    }
    fn b(&self) -> usize {
        self.nodes[self.nodes.len() - 1]
    }
}

/// The skeleton of one connected component given as triangles over `points` (all used).
fn component_skeleton(points: &[V3], tris: &[[u32; 3]], s: &Settings) -> Vec<Vec<V3>> {
    let n = points.len();
    let (lo, hi) = bbox(points.iter().copied());
    let diag = dist(lo, hi);
    let centre = lerp(lo, hi, 0.5);
    // edges (a < b) with their triangles, sorted
    let mut edges: Vec<(u32, u32, u32)> = Vec::with_capacity(3 * tris.len());
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.push((a.min(b), a.max(b), t as u32));
        }
    }
    edges.sort_unstable();
    // CSR adjacency with lengths
    let mut start = vec![0usize; n + 1];
    let mut uniq: Vec<(u32, u32)> = Vec::new();
    for e in &edges {
        if uniq.last() != Some(&(e.0, e.1)) {
            uniq.push((e.0, e.1));
            start[e.0 as usize + 1] += 1;
            start[e.1 as usize + 1] += 1;
        }
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut adj = vec![(0u32, 0.0f64); start[n]];
    for &(a, b) in &uniq {
        let w = dist(points[a as usize], points[b as usize]);
        adj[fill[a as usize]] = (b, w);
        fill[a as usize] += 1;
        adj[fill[b as usize]] = (a, w);
        fill[b as usize] += 1;
    }
    // double sweep for the source
    let first = argmax(points.iter().map(|&p| dist(p, centre)));
    let d0 = dijkstra(&start, &adj, first);
    let source = argmax(d0.iter().map(|&d| if d.is_finite() { d } else { -1.0 }));
    let f = match s.compact_axis.then(|| compact_axis(points, tris)).flatten() {
        // the height along the long axis, rising away from the sweep's end
        Some(axis) => {
            let along = |p: V3| dot(p, axis);
            let mean = points.iter().map(|&p| along(p)).sum::<f64>() / n as f64;
            let sign = if along(points[source]) > mean { -1.0 } else { 1.0 };
            let low = points
                .iter()
                .map(|&p| sign * along(p))
                .fold(f64::INFINITY, f64::min);
            points.iter().map(|&p| sign * along(p) - low).collect()
        }
        None => dijkstra(&start, &adj, source),
    };
    let fmax = f.iter().copied().filter(|d| d.is_finite()).fold(0.0, f64::max);
    if diag.partial_cmp(&0.0) != Some(Ordering::Greater) || fmax.partial_cmp(&0.0) != Some(Ordering::Greater)
    {
        return Vec::new();
    }
    let h = (s.spacing * diag).max(fmax / 4096.0);
    let nslab = (fmax / h).floor() as usize + 1;
    let slab = |x: f64| ((x / h).floor().max(0.0) as usize).min(nslab - 1);
    let fv = |v: u32| {
        let x = f[v as usize];
        if x.is_finite() {
            x
        } else {
            fmax
        }
    };

    // pieces: triangle t in slabs range[t].0 ..= range[t].1, numbered from offset[t]
    let mut offset = Vec::with_capacity(tris.len() + 1);
    let mut range = Vec::with_capacity(tris.len());
    let mut total = 0usize;
    for tri in tris {
        let fs = tri.map(fv);
        let (b0, b1) = (
            slab(fs[0].min(fs[1]).min(fs[2])),
            slab(fs[0].max(fs[1]).max(fs[2])),
        );
        offset.push(total);
        range.push((b0, b1));
        total += b1 - b0 + 1;
    }
    offset.push(total);
    let piece = |t: usize, b: usize| (offset[t] + b - range[t].0) as u32;
    // geometry of each piece
    let mut moments: Vec<(f64, V3, V3)> = Vec::with_capacity(total);
    for (t, tri) in tris.iter().enumerate() {
        let whole = Poly {
            n: 3,
            p: [
                points[tri[0] as usize],
                points[tri[1] as usize],
                points[tri[2] as usize],
                [0.0; 3],
                [0.0; 3],
            ],
            f: [fv(tri[0]), fv(tri[1]), fv(tri[2]), 0.0, 0.0],
        };
        let (b0, b1) = range[t];
        for b in b0..=b1 {
            let mut p = whole;
            if b > b0 {
                p = p.clip(b as f64 * h, 1.0);
            }
            if b < b1 {
                p = p.clip((b + 1) as f64 * h, -1.0);
            }
            moments.push(p.moments());
        }
    }
    // connectivity of the pieces inside each slab: through shared vertices ...
    let mut uf = UnionFind::new(total);
    let mut vertex_piece = vec![u32::MAX; n];
    for (t, tri) in tris.iter().enumerate() {
        for &v in tri {
            let p = piece(t, slab(fv(v)));
            match vertex_piece[v as usize] {
                u32::MAX => vertex_piece[v as usize] = p,
                q => uf.union(q, p),
            }
        }
    }
    // ... and through shared edges in the slabs strictly between their ends
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && (edges[j].0, edges[j].1) == (edges[i].0, edges[i].1) {
            j += 1;
        }
        let (fa, fb) = (fv(edges[i].0), fv(edges[i].1));
        let (ba, bb) = (slab(fa.min(fb)), slab(fa.max(fb)));
        if j - i > 1 && bb > ba + 1 {
            for b in ba + 1..bb {
                let p0 = piece(edges[i].2 as usize, b);
                for e in &edges[i + 1..j] {
                    uf.union(p0, piece(e.2 as usize, b));
                }
            }
        }
        i = j;
    }
    // nodes: one per connected set of pieces, numbered by their smallest piece
    let mut node_of = vec![u32::MAX; total];
    let mut acc: Vec<(f64, V3, V3, usize)> = Vec::new();
    for p in 0..total {
        let r = uf.find(p as u32) as usize;
        if node_of[r] == u32::MAX {
            node_of[r] = acc.len() as u32;
            acc.push((0.0, [0.0; 3], [0.0; 3], 0));
        }
        let id = node_of[r] as usize;
        node_of[p] = id as u32;
        let (a, sum, mean) = moments[p];
        let e = &mut acc[id];
        e.0 += a;
        e.3 += 1;
        for k in 0..3 {
            e.1[k] += sum[k];
            e.2[k] += mean[k];
        }
    }
    let pos: Vec<V3> = acc
        .iter()
        .map(|&(a, sum, mean, c)| {
            if a > 0.0 {
                sum.map(|x| x / a)
            } else {
                mean.map(|x| x / c as f64)
            }
        })
        .collect();
    let nn = pos.len();
    // graph edges: pieces of one triangle in consecutive slabs
    let mut links: Vec<(u32, u32)> = Vec::new();
    for (t, &(b0, b1)) in range.iter().enumerate() {
        for b in b0..b1 {
            let (x, y) = (node_of[piece(t, b) as usize], node_of[piece(t, b + 1) as usize]);
            if x != y {
                links.push((x.min(y), x.max(y)));
            }
        }
    }
    links.sort_unstable();
    links.dedup();
    let mut nbrs: Vec<Vec<usize>> = vec![Vec::new(); nn];
    for &(x, y) in &links {
        nbrs[x as usize].push(y as usize);
        nbrs[y as usize].push(x as usize);
    }
    if nn < 2 || links.is_empty() {
        return Vec::new();
    }
    let branches = extract_branches(&nbrs, &pos);
    let branches = prune(branches, &pos, s.prune * diag);
    // each node's radius: the area-weighted mean distance of its pieces from its centroid
    let mut radius = vec![0.0; nn];
    for (p, &(a, sum, _)) in moments.iter().enumerate() {
        if a > 0.0 {
            let id = node_of[p] as usize;
            radius[id] += a * dist(sum.map(|x| x / a), pos[id]);
        }
    }
    for (r, e) in radius.iter_mut().zip(&acc) {
        *r = if e.0 > 0.0 { *r / e.0 } else { 0.0 };
    }
    let mut ends: HashMap<usize, usize> = HashMap::new();
    for b in branches.iter().filter(|b| !b.cycle) {
        *ends.entry(b.a()).or_default() += 1;
        *ends.entry(b.b()).or_default() += 1;
    }
    branches
        .into_iter()
        .map(|b| {
            let mut line: Vec<V3> = b.nodes.iter().map(|&i| pos[i]).collect();
            if !b.cycle {
                let mut r: Vec<f64> = b.nodes.iter().map(|&i| radius[i]).collect();
                r.sort_by(f64::total_cmp);
                let rho = r[r.len() / 2];
                if ends[&b.a()] == 1 {
                    straighten_end(&mut line, rho, (lo, hi));
                }
                if ends[&b.b()] == 1 {
                    line.reverse();
                    straighten_end(&mut line, rho, (lo, hi));
                    line.reverse();
                }
            }
            smooth(&mut line, s.smoothing, b.cycle);
            line
        })
        .collect()
}

/// A component is compact (a box, a plate, a straight rod, a ball, an open box like a drawer)
/// when its projection along each of the three axes of its frame covers at least this share of
/// the rectangle around it; a bent rod or strip (a handle, a headband, a spout) covers much
/// less of the rectangle in its bending plane, a ring little of its square.
const COMPACT_COVER: f64 = 0.7;
/// Cells along each side of the rectangles the coverage is counted on.
const COVER_CELLS: usize = 32;

/// For a compact component, the unit direction its level sets should run along: the long side
/// of the narrowest rectangle around its outline in its principal plane (the plane of the two
/// largest spreads; the long axis of a rectangle, a side of a square, where the principal axes
/// are not defined). The frame is that side, the rectangle's other side and the minor
/// principal axis. `None` for any other shape.
fn compact_axis(points: &[V3], tris: &[[u32; 3]]) -> Option<V3> {
    // area-weighted second moments of the surface
    let (mut area, mut m1, mut m2) = (0.0, [0.0; 3], [[0.0; 3]; 3]);
    for t in tris {
        let [a, b, c] = t.map(|v| points[v as usize]);
        let w = 0.5 * dot(cross(sub(b, a), sub(c, a)), cross(sub(b, a), sub(c, a))).sqrt();
        let sum = [0, 1, 2].map(|k| a[k] + b[k] + c[k]);
        area += w;
        for i in 0..3 {
            m1[i] += w * sum[i] / 3.0;
            for j in 0..3 {
                // the exact second moment of a triangle: (Σ vᵢvᵢᵀ + (Σ vᵢ)(Σ vᵢ)ᵀ) / 12
                m2[i][j] += w * (a[i] * a[j] + b[i] * b[j] + c[i] * c[j] + sum[i] * sum[j]) / 12.0;
            }
        }
    }
    if area.partial_cmp(&0.0) != Some(Ordering::Greater) {
        return None;
    }
    let mean = m1.map(|x| x / area);
    let cov: [[f64; 3]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|j| m2[i][j] / area - mean[i] * mean[j]));
    let (_, axes) = crate::ortho::eigen_symmetric(cov);
    let [e1, e2, e3] = axes.map(|e| e.to_array());
    let flat: Vec<DVec2> = points
        .iter()
        .map(|&p| DVec2::new(dot(p, e1), dot(p, e2)))
        .collect();
    let hull = convex_hull(flat);
    if hull.len() < 3 {
        return None;
    }
    // the narrowest enclosing rectangle has a side on a hull edge: (width, length, direction)
    let mut best: Option<(f64, f64, DVec2)> = None;
    for (i, &p) in hull.iter().enumerate() {
        let e = hull[(i + 1) % hull.len()] - p;
        let l = e.length();
        if l <= 0.0 {
            continue;
        }
        let d = e / l;
        let (mut width, mut lo, mut hi) = (0.0f64, f64::INFINITY, f64::NEG_INFINITY);
        for &r in &hull {
            let v = r - p;
            width = width.max((v.x * d.y - v.y * d.x).abs());
            let along = v.x * d.x + v.y * d.y;
            lo = lo.min(along);
            hi = hi.max(along);
        }
        if best.is_none_or(|b| width < b.0 * (1.0 - 1e-9)) {
            best = Some((width, hi - lo, d));
        }
    }
    let (width, length, d) = best?;
    // the rectangle's longer side, its shorter side, the minor axis
    let d = if length >= width { d } else { d.perp() };
    let along: V3 = [0, 1, 2].map(|k| d.x * e1[k] + d.y * e2[k]);
    let across: V3 = [0, 1, 2].map(|k| -d.y * e1[k] + d.x * e2[k]);
    let frame = [along, across, e3];
    let ranges = frame.map(|e| {
        points
            .iter()
            .map(|&p| dot(p, e))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                (l.min(x), h.max(x))
            })
    });
    let size = ranges.iter().map(|r| r.1 - r.0).fold(0.0, f64::max);
    // a flat axis (an open sheet has no thickness) is one cell across
    let cells = |a: usize| {
        if ranges[a].1 - ranges[a].0 > 1e-9 * size {
            COVER_CELLS
        } else {
            1
        }
    };
    let compact = [(0, 1), (0, 2), (1, 2)].iter().all(|&(i, j)| {
        let (cols, rows) = (cells(i), cells(j));
        let at = |p: V3, a: usize, n: usize| {
            let (lo, hi) = ranges[a];
            if n == 1 {
                0.5
            } else {
                (dot(p, frame[a]) - lo) / (hi - lo) * n as f64
            }
        };
        let mut grid = vec![false; cols * rows];
        for t in tris {
            let q = t.map(|v| {
                let p = points[v as usize];
                (at(p, i, cols), at(p, j, rows))
            });
            cover_triangle(&mut grid, cols, rows, q);
        }
        grid.iter().filter(|&&c| c).count() as f64 >= COMPACT_COVER * (cols * rows) as f64
    });
    compact.then_some(along)
}

/// The point at arc length `at` along a polyline (its last point beyond its length).
fn point_at(line: &[V3], at: f64) -> V3 {
    let mut run = 0.0;
    for w in line.windows(2) {
        let l = dist(w[0], w[1]);
        if run + l >= at && l > 0.0 {
            return lerp(w[0], w[1], (at - run) / l);
        }
        run += l;
    }
    line[line.len() - 1]
}

/// A level set near the source (or the last point) is a cap on the surface, not a ring, so
/// the first nodes of an end branch bend out to the surface. The points within two radii of
/// the start are projected onto the line the branch follows from two to three radii in (and
/// kept inside the component's bounding box).
fn straighten_end(line: &mut [V3], rho: f64, (lo, hi): (V3, V3)) {
    if rho.is_nan() || rho <= 0.0 || polyline_length(line) < 5.0 * rho {
        return;
    }
    let q = point_at(line, 2.0 * rho);
    let u = sub(point_at(line, 3.0 * rho), q);
    let lu = dot(u, u).sqrt();
    if lu.is_nan() || lu <= 0.0 {
        return;
    }
    let u = u.map(|x| x / lu);
    let mut run = 0.0;
    for i in 0..line.len() {
        if i > 0 {
            run += dist(line[i - 1], line[i]);
        }
        if run >= 2.0 * rho {
            break;
        }
        let t = dot(sub(line[i], q), u);
        line[i] = [0, 1, 2].map(|k| (q[k] + t * u[k]).clamp(lo[k], hi[k]));
    }
}

fn branch_length(nodes: &[usize], pos: &[V3]) -> f64 {
    nodes.windows(2).map(|w| dist(pos[w[0]], pos[w[1]])).sum()
}

/// Splits the graph into branches between nodes of degree other than 2, and loops.
fn extract_branches(nbrs: &[Vec<usize>], pos: &[V3]) -> Vec<Branch> {
    let nn = nbrs.len();
    let key = |i: usize| nbrs[i].len() != 2;
    let mut used: HashSet<(usize, usize)> = HashSet::new();
    let ekey = |a: usize, b: usize| (a.min(b), a.max(b));
    // follows degree-2 nodes from i through j to the next key node (or back to i)
    let walk = |i: usize, j: usize, used: &mut HashSet<(usize, usize)>| {
        let mut nodes = vec![i];
        let (mut prev, mut cur) = (i, j);
        used.insert(ekey(prev, cur));
        while !key(cur) && cur != i {
            nodes.push(cur);
            let next = if nbrs[cur][0] == prev {
                nbrs[cur][1]
            } else {
                nbrs[cur][0]
            };
            if !used.insert(ekey(cur, next)) {
                break;
            }
            prev = cur;
            cur = next;
        }
        nodes.push(cur);
        nodes
    };
    let mut out = Vec::new();
    for i in (0..nn).filter(|&i| key(i)) {
        for &j in &nbrs[i] {
            if used.contains(&ekey(i, j)) {
                continue;
            }
            let nodes = walk(i, j, &mut used);
            out.push(Branch {
                length: branch_length(&nodes, pos),
                nodes,
                cycle: false,
            });
        }
    }
    // what is left are loops through degree-2 nodes only
    for i in (0..nn).filter(|&i| !key(i)) {
        if used.contains(&ekey(i, nbrs[i][0])) {
            continue;
        }
        let nodes = walk(i, nbrs[i][0], &mut used);
        out.push(Branch {
            length: branch_length(&nodes, pos),
            nodes,
            cycle: true,
        });
    }
    out
}

/// Removes short end branches (shortest first) and short loops, joining branches that meet
/// at a node left with two of them, until nothing changes; never removes the last branch.
fn prune(mut branches: Vec<Branch>, pos: &[V3], min_len: f64) -> Vec<Branch> {
    loop {
        let mut degree: HashMap<usize, usize> = HashMap::new();
        for b in branches.iter().filter(|b| !b.cycle) {
            *degree.entry(b.a()).or_default() += 1;
            *degree.entry(b.b()).or_default() += 1;
        }
        if branches.len() <= 1 {
            break;
        }
        let deg = |i: usize| degree.get(&i).copied().unwrap_or(0);
        let mut remove: Option<usize> = None;
        // end branches
        let mut best = f64::INFINITY;
        for (k, b) in branches.iter().enumerate() {
            if b.cycle || b.a() == b.b() {
                continue;
            }
            let (da, db) = (deg(b.a()), deg(b.b()));
            if (da == 1) != (db == 1) && b.length < min_len && b.length < best {
                best = b.length;
                remove = Some(k);
            }
        }
        // small loops: a loop at one node, or two branches between the same two nodes
        if remove.is_none() {
            for (k, b) in branches.iter().enumerate() {
                if !b.cycle && b.a() == b.b() && b.length < 2.0 * min_len {
                    remove = Some(k);
                    break;
                }
            }
        }
        if remove.is_none() {
            'pairs: for k in 0..branches.len() {
                for m in k + 1..branches.len() {
                    let (x, y) = (&branches[k], &branches[m]);
                    if x.cycle || y.cycle || x.a() == x.b() {
                        continue;
                    }
                    let same = (x.a(), x.b()) == (y.a(), y.b()) || (x.a(), x.b()) == (y.b(), y.a());
                    if same && x.length + y.length < 2.0 * min_len {
                        remove = Some(if y.length >= x.length { m } else { k });
                        break 'pairs;
                    }
                }
            }
        }
        let Some(k) = remove else { break };
        branches.remove(k);
        join_at_degree_two(&mut branches, pos);
    }
    branches
}

/// Joins the two branches meeting at each node that has exactly two branch ends.
fn join_at_degree_two(branches: &mut Vec<Branch>, pos: &[V3]) {
    loop {
        let mut ends: HashMap<usize, Vec<usize>> = HashMap::new();
        for (k, b) in branches.iter().enumerate().filter(|(_, b)| !b.cycle) {
            ends.entry(b.a()).or_default().push(k);
            ends.entry(b.b()).or_default().push(k);
        }
        let mut nodes: Vec<_> = ends.into_iter().filter(|(_, v)| v.len() == 2).collect();
        nodes.sort_unstable();
        let Some((x, pair)) = nodes.into_iter().next() else {
            return;
        };
        let (k, m) = (pair[0], pair[1]);
        if k == m {
            // a loop at x with nothing else: a cycle
            branches[k].cycle = true;
            continue;
        }
        let mut first = branches[k].nodes.clone();
        if first[first.len() - 1] != x {
            first.reverse();
        }
        let mut second = branches[m].nodes.clone();
        if second[0] != x {
            second.reverse();
        }
        first.extend_from_slice(&second[1..]);
        // a loop back to a junction stays a branch there (it is a cycle only once nothing
        // else meets it, see above)
        branches[k] = Branch {
            length: branch_length(&first, pos),
            nodes: first,
            cycle: false,
        };
        branches.remove(m);
    }
}

/// (1, 2, 1)/4 smoothing passes, ends fixed unless the line is a cycle (last = first).
fn smooth(line: &mut [V3], passes: usize, cycle: bool) {
    let n = line.len();
    if n < 3 {
        return;
    }
    for _ in 0..passes {
        let old = line.to_vec();
        if cycle {
            // the last point repeats the first
            let m = n - 1;
            for i in 0..m {
                let (a, b) = (old[(i + m - 1) % m], old[(i + 1) % m]);
                line[i] = [0, 1, 2].map(|k| 0.25 * a[k] + 0.5 * old[i][k] + 0.25 * b[k]);
            }
            line[m] = line[0];
        } else {
            for i in 1..n - 1 {
                line[i] = [0, 1, 2].map(|k| 0.25 * old[i - 1][k] + 0.5 * old[i][k] + 0.25 * old[i + 1][k]);
            }
        }
    }
}

/// The skeleton of one part given as triangles over the mesh's vertices.
pub(crate) fn part_skeleton(vertices: &[[f32; 3]], triangles: &[[u32; 3]], s: &Settings) -> PartSkeleton {
    // the part's own vertices, in order of first use
    let mut local: HashMap<u32, u32> = HashMap::new();
    let mut points: Vec<V3> = Vec::new();
    let tris: Vec<[u32; 3]> = triangles
        .iter()
        .map(|t| {
            t.map(|v| {
                *local.entry(v).or_insert_with(|| {
                    points.push(vertices[v as usize].map(|x| x as f64));
                    points.len() as u32 - 1
                })
            })
        })
        .collect();
    let (lo, hi) = bbox(points.iter().copied());
    let diag = if points.is_empty() { 0.0 } else { dist(lo, hi) };
    let (map, reps) = weld(&points, s.weld * diag);
    let tris: Vec<[u32; 3]> = tris
        .iter()
        .map(|t| t.map(|v| map[v as usize]))
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
        .collect();
    // connected components, in order of their first triangle
    let mut uf = UnionFind::new(reps.len());
    for t in &tris {
        uf.union(t[0], t[1]);
        uf.union(t[0], t[2]);
    }
    let mut comp_of_root: HashMap<u32, usize> = HashMap::new();
    let mut comps: Vec<Vec<usize>> = Vec::new();
    for (k, t) in tris.iter().enumerate() {
        let r = uf.find(t[0]);
        let c = *comp_of_root.entry(r).or_insert_with(|| {
            comps.push(Vec::new());
            comps.len() - 1
        });
        comps[c].push(k);
    }
    // each component with its own vertex numbering
    let mut index = vec![u32::MAX; reps.len()];
    let pieces: Vec<(Vec<V3>, Vec<[u32; 3]>, f64)> = comps
        .iter()
        .map(|ts| {
            let mut pts = Vec::new();
            let ct: Vec<[u32; 3]> = ts
                .iter()
                .map(|&k| {
                    tris[k].map(|v| {
                        if index[v as usize] == u32::MAX {
                            index[v as usize] = pts.len() as u32;
                            pts.push(reps[v as usize]);
                        }
                        index[v as usize]
                    })
                })
                .collect();
            let (l, h) = bbox(pts.iter().copied());
            (pts, ct, dist(l, h))
        })
        .collect();
    let largest = argmax(pieces.iter().map(|p| p.2));
    let lines: Vec<Vec<Vec<V3>>> = pieces
        .par_iter()
        .enumerate()
        .map(|(c, (pts, ct, size))| {
            if c != largest && *size < s.min_component * diag {
                return Vec::new();
            }
            let mut lines = component_skeleton(pts, ct, s);
            if lines.is_empty() && *size > 0.0 {
                lines.push(fallback(pts));
            }
            lines
        })
        .collect();
    let polylines: Vec<Vec<V3>> = lines.into_iter().flatten().collect();
    let length = polylines.iter().map(|l| polyline_length(l)).sum();
    PartSkeleton { polylines, length }
}

/// A segment through the centre of a component's bounding box along its longest side.
fn fallback(pts: &[V3]) -> Vec<V3> {
    let (lo, hi) = bbox(pts.iter().copied());
    let k = argmax((0..3).map(|k| hi[k] - lo[k]));
    let c = lerp(lo, hi, 0.5);
    let (mut a, mut b) = (c, c);
    a[k] = lo[k];
    b[k] = hi[k];
    vec![a, b]
}

fn check(mesh: &Mesh) -> Result<(), NodeError> {
    crate::ortho::check_indices(mesh)?;
    if let Some(v) = mesh.vertices.iter().find(|v| v.iter().any(|x| !x.is_finite())) {
        return Err(NodeError::new(format!("the mesh has a non-finite vertex {v:?}")));
    }
    Ok(())
}

/// Every part's skeleton, in `part_names` order.
pub(crate) fn skeletons(mesh: &Mesh, s: &Settings) -> Result<Vec<PartSkeleton>, NodeError> {
    check(mesh)?;
    let mut per_part: Vec<Vec<[u32; 3]>> = vec![Vec::new(); mesh.part_names.len()];
    for (t, &p) in mesh.triangles.iter().zip(&mesh.triangle_parts) {
        per_part[p as usize].push(*t);
    }
    Ok(per_part
        .par_iter()
        .map(|tris| part_skeleton(&mesh.vertices, tris, s))
        .collect())
}

fn run(inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let mesh = inputs.mesh("mesh")?;
    let s = Settings {
        spacing: params.float("spacing")?,
        prune: params.float("prune")?,
        smoothing: params.int("smoothing")?.max(0) as usize,
        weld: params.float("weld")?,
        min_component: params.float("min_component")?,
        compact_axis: params.choice("compact")? == "principal-axis",
    };
    if mesh.triangles.is_empty() {
        return Err(NodeError::new("the mesh has no triangles"));
    }
    let sk = skeletons(mesh, &s)?;
    let parts: Vec<_> = mesh
        .part_names
        .iter()
        .zip(&sk)
        .map(|(name, p)| {
            let lines: Vec<Vec<[f64; 3]>> = p
                .polylines
                .iter()
                .map(|l| l.iter().map(|q| q.map(r6)).collect())
                .collect();
            json!({ "name": name, "polylines": lines, "length": r6(p.length) })
        })
        .collect();
    let svg = picture(mesh, &sk);
    Ok(Outputs::from([
        ("skeleton", Value::Data(json!({ "parts": parts }))),
        ("picture", Value::Vector(svg)),
    ]))
}

/// The front view (x right, z up): each part's coverage (0.5 mm cells, light grey, drawn
/// translucent so overlaps read darker) and its skeleton over it; the mesh's extent fitted in
/// 120 mm.
fn picture(mesh: &Mesh, sk: &[PartSkeleton]) -> String {
    let (lo3, hi3) = bbox(mesh.vertices.iter().map(|v| v.map(|x| x as f64)));
    let (lo, hi) = ([lo3[0], lo3[2]], [hi3[0], hi3[2]]);
    let (margin, size, cellmm) = (10.0, 120.0, 0.5);
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12);
    let s = size / span;
    let (w, h) = (
        (hi[0] - lo[0]) * s + 2.0 * margin,
        (hi[1] - lo[1]) * s + 2.0 * margin,
    );
    let at = |p: V3| (margin + (p[0] - lo[0]) * s, margin + (hi[1] - p[2]) * s);
    let (cols, rows) = ((w / cellmm).ceil() as usize, (h / cellmm).ceil() as usize);
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.2}mm\" height=\"{h:.2}mm\" viewBox=\"0 0 {w:.2} {h:.2}\">\n"
    );
    let mut per_part: Vec<Vec<usize>> = vec![Vec::new(); mesh.part_names.len()];
    for (t, &p) in mesh.triangle_parts.iter().enumerate() {
        per_part[p as usize].push(t);
    }
    let mut grid = vec![false; cols * rows];
    for (name, tris) in mesh.part_names.iter().zip(&per_part) {
        grid.iter_mut().for_each(|g| *g = false);
        for &t in tris {
            let q = mesh.triangles[t].map(|i| {
                let (x, y) = at(mesh.vertices[i as usize].map(|x| x as f64));
                (x / cellmm, y / cellmm)
            });
            cover_triangle(&mut grid, cols, rows, q);
        }
        let _ = writeln!(
            out,
            "<g fill=\"#b8b8b8\" fill-opacity=\"0.45\" shape-rendering=\"crispEdges\"><title>{}</title>",
            escape(name)
        );
        for r in 0..rows {
            let mut c = 0;
            while c < cols {
                if !grid[r * cols + c] {
                    c += 1;
                    continue;
                }
                let c0 = c;
                while c < cols && grid[r * cols + c] {
                    c += 1;
                }
                let _ = writeln!(
                    out,
                    "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\"/>",
                    c0 as f64 * cellmm,
                    r as f64 * cellmm,
                    (c - c0) as f64 * cellmm,
                    cellmm
                );
            }
        }
        out.push_str("</g>\n");
    }
    for (name, p) in mesh.part_names.iter().zip(sk) {
        let _ = writeln!(out, "<g fill=\"none\" stroke=\"#c03030\" stroke-width=\"0.5\" stroke-linejoin=\"round\"><title>{}</title>", escape(name));
        for line in &p.polylines {
            let pts: Vec<String> = line
                .iter()
                .map(|&q| {
                    let (x, y) = at(q);
                    format!("{x:.2},{y:.2}")
                })
                .collect();
            let _ = writeln!(out, "<polyline points=\"{}\"/>", pts.join(" "));
        }
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    out
}

/// Marks the cells (column, row) of a `cols` x `rows` grid whose centres a triangle (in cell
/// units) covers, and the cell of its centroid (so slivers leave a trace).
fn cover_triangle(grid: &mut [bool], cols: usize, rows: usize, q: [(f64, f64); 3]) {
    let mut set = |c: f64, r: f64| {
        if c >= 0.0 && r >= 0.0 && (c as usize) < cols && (r as usize) < rows {
            grid[r as usize * cols + c as usize] = true;
        }
    };
    set((q[0].0 + q[1].0 + q[2].0) / 3.0, (q[0].1 + q[1].1 + q[2].1) / 3.0);
    let lo = (q[0].0.min(q[1].0).min(q[2].0), q[0].1.min(q[1].1).min(q[2].1));
    let hi = (q[0].0.max(q[1].0).max(q[2].0), q[0].1.max(q[1].1).max(q[2].1));
    if hi.0 < 0.0 || hi.1 < 0.0 {
        return;
    }
    let cells =
        |a: f64, b: f64, n: usize| (a.floor().max(0.0) as usize)..=(b.floor().max(0.0) as usize).min(n - 1);
    for r in cells(lo.1, hi.1, rows) {
        for c in cells(lo.0, hi.0, cols) {
            let (x, y) = (c as f64 + 0.5, r as f64 + 0.5);
            let e = |a: (f64, f64), b: (f64, f64)| (b.0 - a.0) * (y - a.1) - (b.1 - a.1) * (x - a.0);
            let (e0, e1, e2) = (e(q[0], q[1]), e(q[1], q[2]), e(q[2], q[0]));
            if (e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0) || (e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0) {
                set(x, y);
            }
        }
    }
}

#[cfg(test)]
mod tests;

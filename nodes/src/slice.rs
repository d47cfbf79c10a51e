//! Plane-mesh intersection: the closed loops where a plane cuts a set of triangles.
//!
//! Robustness rules, in order:
//! - **Welding** ([`weld`]): vertices closer than a tolerance become one (duplicated vertices
//!   at hard edges or UV seams), so the cut's connectivity is the surface's, not the file's.
//!   Triangles that repeat a welded vertex (zero area by construction) are dropped.
//! - **Sign rule**: a vertex is above the plane iff its signed distance is `> 0`; a vertex
//!   exactly on the plane counts as below (a consistent symbolic perturbation). So every
//!   triangle has 0 or 2 crossing edges, an edge crosses iff its two ends differ, and a
//!   crossing is a node keyed by its (welded) mesh edge: the assembly is exact graph
//!   connectivity, never a match of floating-point positions. A cut through a vertex gives
//!   zero-length segments that are removed from the finished loops (consecutive points closer
//!   than the tolerance are merged), never duplicate or missing ones.
//! - **Assembly**: nodes of degree 2 chain into loops; chains start at odd-degree nodes (holes
//!   in an open mesh, non-manifold edges) and then at any unused segment. Open chains whose
//!   ends lie within a gap of each other are joined (cracks between unwelded patches); what
//!   stays open is returned with `closed: false` for the caller to close or drop.
//!
//! Speed: a [`Slicer`] holds a set of triangles sorted along a Morton curve in chunks of 16
//! with their bounding boxes; a cut tests the chunks' boxes against the plane and visits only
//! the triangles of straddling chunks.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use glam::DVec3;

use crate::api::Mesh;

/// A small multiplicative hasher for integer keys (cells, edges): much cheaper than SipHash,
/// and the maps are only looked up, never iterated, so their order never reaches an output.
#[derive(Default)]
struct Mix(u64);

impl Hasher for Mix {
    fn finish(&self) -> u64 {
        let x = (self.0 ^ (self.0 >> 32)).wrapping_mul(0x94_d0_49_bb_13_31_11_eb);
        x ^ (x >> 29)
    }
    fn write(&mut self, bytes: &[u8]) {
        let mut words = bytes.chunks_exact(8);
        for w in &mut words {
            self.write_u64(u64::from_le_bytes([
                w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7],
            ]));
        }
        for &b in words.remainder() {
            self.write_u64(b as u64);
        }
    }
    fn write_u32(&mut self, x: u32) {
        self.write_u64(x as u64);
    }
    fn write_i64(&mut self, x: i64) {
        self.write_u64(x as u64);
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }
}

type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<Mix>>;

/// Canonical vertex per vertex of `mesh`: the earliest canonical vertex within `tolerance` of
/// it, else itself (a grid of cells twice the tolerance wide, 8 cells looked in per vertex;
/// `tolerance` 0 welds bit-identical positions). Deterministic.
pub fn weld(mesh: &Mesh, tolerance: f64) -> Vec<u32> {
    let tol = tolerance.max(0.0);
    if tol == 0.0 {
        let mut seen: FastMap<[u32; 3], u32> = FastMap::default();
        return (0..mesh.vertices.len())
            .map(|i| *seen.entry(mesh.vertices[i].map(f32::to_bits)).or_insert(i as u32))
            .collect();
    }
    let pos = |i: usize| DVec3::from(mesh.vertices[i].map(|x| x as f64));
    // cells of side 2 `tol` hold a linked list (head in the map, `next` per vertex) of their
    // canonical vertices; a point within `tol` of p lies in p's cell or, per axis, the
    // neighbour on the side of the cell p is nearer to: 8 cells to look in
    let mut heads: FastMap<[i64; 3], u32> = FastMap::default();
    let mut next = vec![u32::MAX; mesh.vertices.len()];
    let mut canon = Vec::with_capacity(mesh.vertices.len());
    for i in 0..mesh.vertices.len() {
        let p = pos(i);
        let f = [p.x, p.y, p.z].map(|x| x / (2.0 * tol));
        let k = f.map(|x| x.floor() as i64);
        let side = [0, 1, 2].map(|a| if f[a] - k[a] as f64 >= 0.5 { 1 } else { -1 });
        let mut found: Option<u32> = None;
        for corner in 0..8 {
            let key = [0, 1, 2].map(|a| k[a] + if corner >> a & 1 == 1 { side[a] } else { 0 });
            let mut c = heads.get(&key).copied().unwrap_or(u32::MAX);
            while c != u32::MAX {
                if pos(c as usize).distance_squared(p) <= tol * tol && found.is_none_or(|f| c < f) {
                    found = Some(c);
                }
                c = next[c as usize];
            }
        }
        match found {
            Some(c) => canon.push(c),
            None => {
                if let Some(h) = heads.insert(k, i as u32) {
                    next[i] = h;
                }
                canon.push(i as u32);
            }
        }
    }
    canon
}

/// One piece of a cut: points in order (the closing segment from last to first is implied
/// when `closed`); no two consecutive points closer than the tolerance.
#[derive(Clone, Debug, PartialEq)]
pub struct Loop {
    pub points: Vec<DVec3>,
    /// Whether the surface closed it (or a joined crack did); false for a chain that ends at
    /// a hole of an open mesh.
    pub closed: bool,
}

impl Loop {
    /// Length of the polyline, with its closing segment when closed.
    pub fn length(&self) -> f64 {
        let n = self.points.len();
        let open: f64 = self.points.windows(2).map(|w| w[0].distance(w[1])).sum();
        if self.closed && n > 2 {
            open + self.points[n - 1].distance(self.points[0])
        } else {
            open
        }
    }
}

const CHUNK: usize = 16;

/// A set of triangles prepared for many plane cuts.
pub struct Slicer<'a> {
    positions: &'a [DVec3],
    triangles: Vec<[u32; 3]>,
    /// Per chunk of `CHUNK` consecutive triangles: box centre and half extent.
    chunks: Vec<(DVec3, DVec3)>,
    tolerance: f64,
}

impl<'a> Slicer<'a> {
    /// `positions` are the welded vertex positions, `triangles` index them (already mapped to
    /// canonical vertices); triangles repeating a vertex are dropped. `tolerance` is the
    /// distance under which consecutive loop points merge.
    pub fn new(
        positions: &'a [DVec3],
        triangles: impl IntoIterator<Item = [u32; 3]>,
        tolerance: f64,
    ) -> Self {
        let mut tris: Vec<[u32; 3]> = triangles
            .into_iter()
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for t in &tris {
            for &v in t {
                lo = lo.min(positions[v as usize]);
                hi = hi.max(positions[v as usize]);
            }
        }
        let span = (hi - lo).max(DVec3::splat(1e-300));
        let morton = |t: &[u32; 3]| -> u64 {
            let c = (positions[t[0] as usize] + positions[t[1] as usize] + positions[t[2] as usize]) / 3.0;
            let q = ((c - lo) / span * 1023.0).clamp(DVec3::ZERO, DVec3::splat(1023.0));
            let mut code = 0u64;
            for (axis, x) in [q.x, q.y, q.z].into_iter().enumerate() {
                let x = x as u64;
                for bit in 0..10 {
                    code |= ((x >> bit) & 1) << (3 * bit + axis);
                }
            }
            code
        };
        let mut keyed: Vec<(u64, usize)> = tris.iter().enumerate().map(|(i, t)| (morton(t), i)).collect();
        keyed.sort_unstable();
        tris = keyed.into_iter().map(|(_, i)| tris[i]).collect();
        let chunks = tris
            .chunks(CHUNK)
            .map(|c| {
                let (mut l, mut h) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
                for t in c {
                    for &v in t {
                        l = l.min(positions[v as usize]);
                        h = h.max(positions[v as usize]);
                    }
                }
                ((l + h) / 2.0, (h - l) / 2.0)
            })
            .collect();
        Slicer {
            positions,
            triangles: tris,
            chunks,
            tolerance: tolerance.max(0.0),
        }
    }

    /// The number of (non-degenerate) triangles held.
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The loops where the plane through `point` with normal `normal` cuts the triangles.
    /// Open chains whose ends are within `gap` are joined (a chain whose own ends are within
    /// `gap` is closed). Loops with fewer than 3 points are dropped. Deterministic order: by
    /// the first triangle (in the slicer's order) that contributes to each loop.
    pub fn cut(&self, point: DVec3, normal: DVec3, gap: f64) -> Vec<Loop> {
        let n = normal.normalize_or_zero();
        if n == DVec3::ZERO {
            return Vec::new();
        }
        let dist = |v: u32| n.dot(self.positions[v as usize] - point);
        // nodes keyed by mesh edge (lo, hi); segments between two nodes
        let mut node_of: FastMap<(u32, u32), u32> = FastMap::default();
        let mut node_pos: Vec<DVec3> = Vec::new();
        let mut segments: Vec<[u32; 2]> = Vec::new();
        let mut node = |a: u32, da: f64, b: u32, db: f64, node_pos: &mut Vec<DVec3>| -> u32 {
            let (a, da, b, db) = if a < b { (a, da, b, db) } else { (b, db, a, da) };
            *node_of.entry((a, b)).or_insert_with(|| {
                let t = da / (da - db);
                let (pa, pb) = (self.positions[a as usize], self.positions[b as usize]);
                node_pos.push(pa + (pb - pa) * t);
                (node_pos.len() - 1) as u32
            })
        };
        let scale = n.abs();
        for (c, &(centre, half)) in self.chunks.iter().enumerate() {
            let dc = n.dot(centre - point);
            let r = scale.dot(half);
            let slack = 1e-9 * (dc.abs() + r) + 1e-300;
            if dc - r > slack || dc + r < -slack {
                continue;
            }
            let end = ((c + 1) * CHUNK).min(self.triangles.len());
            for t in &self.triangles[c * CHUNK..end] {
                let d = [dist(t[0]), dist(t[1]), dist(t[2])];
                let above = d.map(|x| x > 0.0);
                if above[0] == above[1] && above[1] == above[2] {
                    continue;
                }
                let mut ends = [0u32; 2];
                let mut k = 0;
                for e in 0..3 {
                    let f = (e + 1) % 3;
                    if above[e] != above[f] {
                        ends[k] = node(t[e], d[e], t[f], d[f], &mut node_pos);
                        k += 1;
                    }
                }
                segments.push(ends);
            }
        }
        let chains = assemble(node_pos.len(), &segments);
        let mut loops: Vec<Loop> = Vec::new();
        let mut open: Vec<Vec<DVec3>> = Vec::new();
        for (nodes, closed) in chains {
            let pts: Vec<DVec3> = nodes.iter().map(|&i| node_pos[i as usize]).collect();
            if closed {
                loops.push(Loop {
                    points: pts,
                    closed: true,
                });
            } else {
                open.push(pts);
            }
        }
        loops.extend(join_chains(open, gap));
        let tol2 = self.tolerance * self.tolerance;
        loops
            .into_iter()
            .filter_map(|mut l| {
                let mut pts: Vec<DVec3> = Vec::with_capacity(l.points.len());
                for p in l.points {
                    if pts.last().is_none_or(|q: &DVec3| q.distance_squared(p) > tol2) {
                        pts.push(p);
                    }
                }
                while l.closed && pts.len() > 1 && pts[0].distance_squared(pts[pts.len() - 1]) <= tol2 {
                    pts.pop();
                }
                l.points = pts;
                (l.points.len() >= 3).then_some(l)
            })
            .collect()
    }
}

/// Chains of node indices from segments: (nodes, closed). Open chains first start at
/// odd-degree nodes (in node order), then cycles start at the first unused segment.
fn assemble(nnodes: usize, segments: &[[u32; 2]]) -> Vec<(Vec<u32>, bool)> {
    let mut start = vec![0u32; nnodes + 1];
    for s in segments {
        start[s[0] as usize + 1] += 1;
        start[s[1] as usize + 1] += 1;
    }
    for i in 0..nnodes {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut adj = vec![0u32; 2 * segments.len()];
    for (k, s) in segments.iter().enumerate() {
        for &v in s {
            adj[fill[v as usize] as usize] = k as u32;
            fill[v as usize] += 1;
        }
    }
    let mut used = vec![false; segments.len()];
    let mut cursor = start.clone();
    let mut next_unused = |v: u32, used: &mut [bool]| -> Option<u32> {
        let v = v as usize;
        while cursor[v] < start[v + 1] {
            let s = adj[cursor[v] as usize];
            if !used[s as usize] {
                return Some(s);
            }
            cursor[v] += 1;
        }
        None
    };
    let mut walk = |from: u32, used: &mut [bool]| -> Vec<u32> {
        let mut chain = vec![from];
        let mut v = from;
        while let Some(s) = next_unused(v, used) {
            used[s as usize] = true;
            let [a, b] = segments[s as usize];
            v = if a == v { b } else { a };
            chain.push(v);
        }
        chain
    };
    let mut out = Vec::new();
    for v in 0..nnodes as u32 {
        let degree = start[v as usize + 1] - start[v as usize];
        if degree % 2 == 1 {
            let chain = walk(v, &mut used);
            if chain.len() > 1 {
                out.push((chain, false));
            }
        }
    }
    for s in 0..segments.len() {
        if !used[s] {
            let mut chain = walk(segments[s][0], &mut used);
            let closed = chain.len() > 2 && chain[0] == chain[chain.len() - 1];
            if closed {
                chain.pop();
            }
            out.push((chain, closed));
        }
    }
    out
}

/// Joins open chains whose ends are within `gap`, nearest pair first; a chain whose own ends
/// come within `gap` (and that has at least 3 points) closes.
fn join_chains(mut open: Vec<Vec<DVec3>>, gap: f64) -> Vec<Loop> {
    let mut done = Vec::new();
    loop {
        // best (distance, i, end_i, j, end_j); end 0 = start, 1 = end
        let mut best: Option<(f64, usize, usize, usize, usize)> = None;
        let end = |c: &Vec<DVec3>, e: usize| if e == 0 { c[0] } else { c[c.len() - 1] };
        for i in 0..open.len() {
            if open[i].len() >= 3 {
                let d = end(&open[i], 0).distance(end(&open[i], 1));
                if d <= gap && best.is_none_or(|b| d < b.0) {
                    best = Some((d, i, 1, i, 0));
                }
            }
            for j in i + 1..open.len() {
                for ei in 0..2 {
                    for ej in 0..2 {
                        let d = end(&open[i], ei).distance(end(&open[j], ej));
                        if d <= gap && best.is_none_or(|b| d < b.0) {
                            best = Some((d, i, ei, j, ej));
                        }
                    }
                }
            }
        }
        let Some((_, i, ei, j, ej)) = best else { break };
        if i == j {
            let c = open.remove(i);
            done.push(Loop {
                points: c,
                closed: true,
            });
            continue;
        }
        let b = open.remove(j);
        let a = &mut open[i];
        // make a end at its joining end, b start at its joining end
        if ei == 0 {
            a.reverse();
        }
        let b: Vec<DVec3> = if ej == 0 { b } else { b.into_iter().rev().collect() };
        a.extend(b);
    }
    done.extend(open.into_iter().map(|c| Loop {
        points: c,
        closed: false,
    }));
    done
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh(vertices: Vec<[f32; 3]>, triangles: Vec<[u32; 3]>) -> Mesh {
        let n = triangles.len();
        Mesh {
            vertices,
            triangles,
            triangle_parts: vec![0; n],
            part_names: vec!["p".into()],
        }
    }

    /// A unit cube [0,1]^3 with 8 shared vertices and 12 outward triangles.
    fn cube() -> Mesh {
        let mut v = Vec::new();
        for k in 0..8u32 {
            v.push([(k & 1) as f32, ((k >> 1) & 1) as f32, ((k >> 2) & 1) as f32]);
        }
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut t = Vec::new();
        for q in quads {
            t.push([q[0], q[1], q[2]]);
            t.push([q[0], q[2], q[3]]);
        }
        mesh(v, t)
    }

    /// The same cube with every face's 4 vertices its own copies (hard-edge duplicates).
    fn cube_split() -> Mesh {
        let c = cube();
        let mut v = Vec::new();
        let mut t = Vec::new();
        for pair in c.triangles.chunks(2) {
            let quad = [pair[0][0], pair[0][1], pair[0][2], pair[1][2]];
            let base = v.len() as u32;
            for q in quad {
                v.push(c.vertices[q as usize]);
            }
            t.push([base, base + 1, base + 2]);
            t.push([base, base + 2, base + 3]);
        }
        mesh(v, t)
    }

    /// A torus around z: major radius `big`, minor `small`, `nu` x `nv` quads.
    fn torus(big: f32, small: f32, nu: u32, nv: u32) -> Mesh {
        let mut v = Vec::new();
        for i in 0..nu {
            let u = i as f32 / nu as f32 * std::f32::consts::TAU;
            for j in 0..nv {
                let w = j as f32 / nv as f32 * std::f32::consts::TAU;
                let r = big + small * w.cos();
                v.push([r * u.cos(), r * u.sin(), small * w.sin()]);
            }
        }
        let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
        let mut t = Vec::new();
        for i in 0..nu {
            for j in 0..nv {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        mesh(v, t)
    }

    /// An open cylinder (no caps) along z, radius r, from z0 to z1, n sides, `rings` rings.
    pub(crate) fn tube(r: f32, z0: f32, z1: f32, n: u32, rings: u32) -> Mesh {
        let mut v = Vec::new();
        for k in 0..=rings {
            let z = z0 + (z1 - z0) * k as f32 / rings as f32;
            for i in 0..n {
                let a = i as f32 / n as f32 * std::f32::consts::TAU;
                v.push([r * a.cos(), r * a.sin(), z]);
            }
        }
        let id = |k: u32, i: u32| k * n + i % n;
        let mut t = Vec::new();
        for k in 0..rings {
            for i in 0..n {
                t.push([id(k, i), id(k, i + 1), id(k + 1, i + 1)]);
                t.push([id(k, i), id(k + 1, i + 1), id(k + 1, i)]);
            }
        }
        mesh(v, t)
    }

    /// Cuts `m` (welded with `weld_tol`, unwelded when `None`).
    fn cut(m: &Mesh, weld_tol: Option<f64>, point: DVec3, normal: DVec3) -> Vec<Loop> {
        let canon = match weld_tol {
            Some(t) => weld(m, t),
            None => (0..m.vertices.len() as u32).collect(),
        };
        let pos: Vec<DVec3> = m
            .vertices
            .iter()
            .map(|v| DVec3::from(v.map(|x| x as f64)))
            .collect();
        let tris = m.triangles.iter().map(|t| t.map(|i| canon[i as usize]));
        let s = Slicer::new(&pos, tris, 1e-9);
        s.cut(point, normal, 1e-6)
    }

    fn extent(l: &Loop) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for &p in &l.points {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        (lo, hi)
    }

    #[test]
    fn cube_cut_by_axis_plane_is_one_unit_square() {
        let l = cut(&cube(), Some(0.0), DVec3::new(0.3, 0.3, 0.3), DVec3::X);
        assert_eq!(l.len(), 1, "{l:?}");
        assert!(l[0].closed);
        assert!((l[0].length() - 4.0).abs() < 1e-9, "{}", l[0].length());
        let (lo, hi) = extent(&l[0]);
        assert!(lo.abs_diff_eq(DVec3::new(0.3, 0.0, 0.0), 1e-9), "{lo}");
        assert!(hi.abs_diff_eq(DVec3::new(0.3, 1.0, 1.0), 1e-9), "{hi}");
        assert!(l[0].points.iter().all(|p| (p.x - 0.3).abs() < 1e-12));
        // a tilted plane through the centre: a closed loop, every point on the plane
        let n = DVec3::new(1.0, 2.0, 3.0).normalize();
        let l = cut(&cube(), Some(0.0), DVec3::splat(0.5), n);
        assert_eq!(l.len(), 1);
        assert!(l[0]
            .points
            .iter()
            .all(|p| n.dot(*p - DVec3::splat(0.5)).abs() < 1e-12));
        // a plane missing the cube
        assert!(cut(&cube(), Some(0.0), DVec3::splat(2.0), n).is_empty());
    }

    #[test]
    fn plane_through_vertices_and_edges_exactly() {
        // z = 0 holds the bottom face: its vertices count as below, so the cut runs along the
        // bottom rim (the side triangles cross at their bottom vertices), a unit square with
        // no zero-length or repeated points
        let l = cut(&cube(), Some(0.0), DVec3::ZERO, DVec3::Z);
        assert_eq!(l.len(), 1, "{l:?}");
        assert_eq!(l[0].points.len(), 4, "{:?}", l[0].points);
        assert!((l[0].length() - 4.0).abs() < 1e-12);
        // the diagonal plane x = y holds the edges (0,0,z) and (1,1,z) and cube diagonals
        let n = DVec3::new(1.0, -1.0, 0.0).normalize();
        let l = cut(&cube(), Some(0.0), DVec3::ZERO, n);
        assert_eq!(l.len(), 1, "{l:?}");
        let want = 2.0 + 2.0 * 2f64.sqrt();
        assert!((l[0].length() - want).abs() < 1e-9, "{}", l[0].length());
        for w in l[0].points.windows(2) {
            assert!(w[0].distance(w[1]) > 1e-6);
        }
        // the top face plane from below: z = 1 with normal -z gives the top rim
        let l = cut(&cube(), Some(0.0), DVec3::Z, -DVec3::Z);
        assert_eq!(l.len(), 1);
        assert!((l[0].length() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn duplicated_vertices_are_welded() {
        let m = cube_split();
        let pos: Vec<DVec3> = m
            .vertices
            .iter()
            .map(|v| DVec3::from(v.map(|x| x as f64)))
            .collect();
        let at = DVec3::splat(0.3);
        // unwelded (and no crack joining): every face is its own patch, four open chains
        let raw = Slicer::new(&pos, m.triangles.iter().copied(), 1e-9).cut(at, DVec3::X, -1.0);
        assert_eq!(raw.len(), 4, "{raw:?}");
        assert!(raw.iter().all(|l| !l.closed));
        // welded: one closed square, no crack joining needed
        let canon = weld(&m, 0.0);
        let tris = m.triangles.iter().map(|t| t.map(|i| canon[i as usize]));
        let welded = Slicer::new(&pos, tris, 1e-9).cut(at, DVec3::X, -1.0);
        assert_eq!(welded.len(), 1);
        assert!(welded[0].closed);
        assert!((welded[0].length() - 4.0).abs() < 1e-9);
        // welding with a tolerance catches copies moved by rounding
        let mut m2 = m.clone();
        for v in m2.vertices.iter_mut().step_by(3) {
            v[1] += 1e-6;
        }
        let l = cut(&m2, Some(1e-5), DVec3::splat(0.3), DVec3::X);
        assert_eq!(l.len(), 1, "{l:?}");
        assert!(l[0].closed);
        assert!((l[0].length() - 4.0).abs() < 1e-4);
        let canon = weld(&m2, 1e-5);
        let mut distinct = canon.clone();
        distinct.sort();
        distinct.dedup();
        assert_eq!(distinct.len(), 8);
    }

    #[test]
    fn torus_cut_through_its_axis_gives_two_circles() {
        let (big, small) = (2.0, 0.5);
        let l = cut(
            &torus(big, small, 48, 24),
            Some(0.0),
            DVec3::ZERO,
            DVec3::new(0.0, 1.0, 0.0),
        );
        assert_eq!(l.len(), 2, "{l:?}");
        for lp in &l {
            assert!(lp.closed);
            let (lo, hi) = extent(lp);
            let c = (lo + hi) / 2.0;
            assert!((c.x.abs() - big as f64).abs() < 0.01, "{c}");
            // the polygonal circle's perimeter is within 1% of 2 pi r
            let want = std::f64::consts::TAU * small as f64;
            assert!((lp.length() - want).abs() < 0.01 * want, "{}", lp.length());
        }
        // the two loops are on opposite sides
        let xs: Vec<f64> = l.iter().map(|lp| lp.points[0].x.signum()).collect();
        assert_eq!(xs[0], -xs[1]);
        // a horizontal plane above the equator cuts an inner and an outer ring
        let top = cut(
            &torus(big, small, 48, 24),
            Some(0.0),
            DVec3::new(0.0, 0.0, 0.2),
            DVec3::Z,
        );
        assert_eq!(top.len(), 2, "two rings around the axis");
        let radii: Vec<f64> = top.iter().map(|l| l.points[0].truncate().length()).collect();
        let off = (small as f64 * small as f64 - 0.04).sqrt();
        assert!(
            radii.iter().any(|r| (r - (big as f64 - off)).abs() < 0.02),
            "{radii:?}"
        );
        assert!(
            radii.iter().any(|r| (r - (big as f64 + off)).abs() < 0.02),
            "{radii:?}"
        );
    }

    #[test]
    fn open_cylinder_still_gives_a_closed_loop() {
        let m = tube(1.0, 0.0, 3.0, 32, 3);
        let l = cut(&m, Some(0.0), DVec3::new(0.0, 0.0, 1.5), DVec3::Z);
        assert_eq!(l.len(), 1);
        assert!(l[0].closed);
        // each quad's vertical edge and diagonal cross
        assert_eq!(l[0].points.len(), 64);
        assert!(l[0]
            .points
            .iter()
            .all(|p| (p.truncate().length() - 1.0).abs() < 0.01));
        // through a ring of vertices exactly
        let l = cut(&m, Some(0.0), DVec3::new(0.0, 0.0, 1.0), DVec3::Z);
        assert_eq!(l.len(), 1);
        assert!(l[0].closed);
        assert_eq!(l[0].points.len(), 32, "{:?}", l[0].points);
        // a plane along the axis cuts the open tube into two open chains (the sides)
        let l = cut(&m, Some(0.0), DVec3::ZERO, DVec3::X);
        assert_eq!(l.len(), 2, "{l:?}");
        assert!(l.iter().all(|c| !c.closed));
        for c in &l {
            assert!((c.length() - 3.0).abs() < 1e-6, "{}", c.length());
        }
    }

    #[test]
    fn cracks_within_the_gap_are_joined() {
        // a tube whose seam is not welded: vertex 0 of each ring duplicated at the end
        let n = 16u32;
        let mut v = Vec::new();
        for k in 0..=1 {
            for i in 0..=n {
                let a = (i % n) as f32 / n as f32 * std::f32::consts::TAU;
                let r = if i == n { 1.0 + 1e-4 } else { 1.0 };
                v.push([r * a.cos(), r * a.sin(), k as f32]);
            }
        }
        let id = |k: u32, i: u32| k * (n + 1) + i;
        let mut t = Vec::new();
        for i in 0..n {
            t.push([id(0, i), id(0, i + 1), id(1, i + 1)]);
            t.push([id(0, i), id(1, i + 1), id(1, i)]);
        }
        let m = mesh(v, t);
        let canon = weld(&m, 0.0);
        let pos: Vec<DVec3> = m
            .vertices
            .iter()
            .map(|v| DVec3::from(v.map(|x| x as f64)))
            .collect();
        let s = Slicer::new(
            &pos,
            m.triangles.iter().map(|t| t.map(|i| canon[i as usize])),
            1e-9,
        );
        let l = s.cut(DVec3::new(0.0, 0.0, 0.5), DVec3::Z, 1e-3);
        assert_eq!(l.len(), 1);
        assert!(l[0].closed);
        let l = s.cut(DVec3::new(0.0, 0.0, 0.5), DVec3::Z, 1e-6);
        assert_eq!(l.len(), 1);
        assert!(!l[0].closed, "a gap wider than allowed stays open");
    }
}

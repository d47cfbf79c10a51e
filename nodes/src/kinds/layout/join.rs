//! `layout`'s joining (`overlap = "join"`): every part placed at its joint along the part
//! tree, drawn in its parent's view where its own would lay it across the parent, moved by
//! the least distance only where neither reads.
//!
//! Per component, breadth first from its root (its largest part by surface, or the farthest
//! from the master, the thesis' start), each part is placed so that the connection point to
//! its parent lands where the parent's does (4.3.6's traversal: exact along the tree). Where
//! its own camera and its parent's see it differently and the two silhouettes, so placed,
//! overlap by more than the limit (a drawer seen from the front over a body seen from the
//! side, a mattress over a bed frame), the part takes its parent's view: it is then drawn
//! where the object has it, at the same joint, and keeps the arrangement of the parts on it
//! (a ring of slices stays a ring). Only where that view would hide more than half of it (a
//! part behind or edge-on to its parent there) does it keep its own view and move, unless at
//! least three quarters of its vertices lie inside its parent's box (a mattress in a bed frame, a far
//! wheel under a car): that part takes the parent's view all the same, hidden as the object
//! hides it, and the layout says so. Otherwise it keeps its own view and moves, with the
//! parts hanging from it, by the least distance that clears the overlap (16 directions, in
//! steps of a grid cell); the layout reports each such move, its reason and its length.
//! Connections that close a cycle are not fitted: their miss is reported as the cycle's
//! residual.

use std::collections::VecDeque;

use glam::DVec2;

use super::{away_from_parent, same_view, Scene};
use crate::api::*;
use crate::ortho::{self, Frame, View};
use crate::sheet::{Canvas, Window};

/// How a part came to be where it is.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum How {
    /// The root of its component.
    Root,
    /// At its joint with its parent, in its own view.
    AtJoint,
    /// At its joint, in its parent's view: in its own it lay across the parent by this
    /// share of the smaller silhouette.
    ParentView { overlap: f64 },
    /// At its joint, in its parent's view, though that view hides most of it: it lies inside
    /// its parent's box (a mattress in a bed frame, a far wheel under a car's body), where
    /// the object hides it too.
    Inside { overlap: f64 },
    /// In its own view, moved by `by` (mesh units, view plane) off its parent, which it
    /// overlapped by this share in its own view and would be hidden by in the parent's.
    Moved { by: DVec2, overlap: f64 },
}

/// The joined placement of every part.
pub(crate) struct Joined {
    pub views: Vec<View>,
    pub offset: Vec<DVec2>,
    pub parent: Vec<Option<usize>>,
    pub how: Vec<How>,
    /// Per connection, whether it is an edge of the part tree (exact) or closes a cycle.
    pub tree_edge: Vec<bool>,
}

/// A part's silhouette in `view` on a grid of `cell` (view-plane units) anchored at 0.
fn silhouette(mesh: &Mesh, tris: &[u32], view: &View, cell: f64) -> Canvas {
    let e = ortho::bounds(mesh, tris, view);
    if tris.is_empty() || !e.iter().all(|x| x.is_finite()) {
        return Canvas::new(1.0 / cell, Window::covering(1.0 / cell, [0.0; 4], 0));
    }
    let mut c = Canvas::covering(1.0 / cell, e, 1);
    for &t in tris {
        let tri = mesh.triangles[t as usize].map(|v| {
            let q = view.project(ortho::vertex(mesh, v));
            [q.x, q.y]
        });
        c.fill_triangle(tri, true);
    }
    c
}

/// The silhouette moved by `offset`, to the nearest cell.
fn shifted(c: &Canvas, offset: DVec2, cell: f64) -> Canvas {
    let mut out = c.clone();
    out.col0 += (offset.x / cell).round() as i64;
    out.row0 += (offset.y / cell).round() as i64;
    out
}

fn overlap(a: &Canvas, b: &Canvas) -> usize {
    let mut x = a.clone();
    x.keep_within(b);
    x.count()
}

/// The cells across the larger side of the frame in which [`seen_share`] renders.
const VISIBLE_PX: usize = 96;

/// How much of part `p` shows in `view` beside part `q` (both rendered there, where they
/// are in the object), as a share of its silhouette in `own`, its own view: what is left of
/// it where `q` is nearer, and how much smaller it looks from there (edge on).
fn seen_share(mesh: &Mesh, tris: &[Vec<u32>], p: usize, q: usize, view: &View, own: &View) -> f64 {
    let bp = ortho::bounds(mesh, &tris[p], view);
    let bq = ortho::bounds(mesh, &tris[q], view);
    let frame = Frame::fit(
        [
            bp[0].min(bq[0]),
            bp[1].min(bq[1]),
            bp[2].max(bq[2]),
            bp[3].max(bq[3]),
        ],
        VISIBLE_PX,
        1,
    );
    let rp = ortho::rasterize(mesh, &tris[p], view, &frame);
    let rq = ortho::rasterize(mesh, &tris[q], view, &frame);
    let seen = rp
        .depth
        .iter()
        .zip(rq.depth.iter())
        .filter(|(&dp, &dq)| dp.is_finite() && dq >= dp)
        .count() as f64;
    // its area in its own view, on a grid of the same pixel
    let own_area = silhouette(mesh, &tris[p], own, frame.pixel).count() as f64;
    if own_area <= 0.0 {
        return 0.0;
    }
    (seen / own_area).min(1.0)
}

/// The share of part `p`'s vertices inside part `q`'s bounding box (grown by a thousandth of
/// its diagonal).
fn inside_share(mesh: &Mesh, vertices: &[Vec<u32>], p: usize, q: usize) -> f64 {
    let (mut lo, mut hi) = (glam::DVec3::INFINITY, glam::DVec3::NEG_INFINITY);
    for &v in &vertices[q] {
        let x = ortho::vertex(mesh, v);
        lo = lo.min(x);
        hi = hi.max(x);
    }
    let pad = 1e-3 * lo.distance(hi);
    let (lo, hi) = (lo - pad, hi + pad);
    let n = vertices[p].len().max(1) as f64;
    vertices[p]
        .iter()
        .filter(|&&v| {
            let x = ortho::vertex(mesh, v);
            x.cmpge(lo).all() && x.cmple(hi).all()
        })
        .count() as f64
        / n
}

/// A part with at least this share of its vertices inside its parent's box is inside it (a
/// leg or a panel meeting its parent along a face has half its corners on the box: not inside).
const INSIDE: f64 = 0.75;

/// The directions a part may move in to clear an overlap.
const DIRECTIONS: usize = 16;

/// The least move of `own` (at `at`) off `parent` (at `parent_at`) after which they overlap
/// by at most `allowed` cells: per direction the first multiple of a cell that does, up to
/// `reach`; the shortest, ties by the direction nearest `away`.
#[allow(clippy::too_many_arguments)]
fn least_move(
    own: &Canvas,
    parent: &Canvas,
    at: DVec2,
    parent_at: DVec2,
    allowed: f64,
    cell: f64,
    reach: f64,
    away: DVec2,
) -> Option<DVec2> {
    let fixed = shifted(parent, parent_at, cell);
    let mut best: Option<(f64, f64, DVec2)> = None;
    for k in 0..DIRECTIONS {
        let angle = std::f64::consts::TAU * k as f64 / DIRECTIONS as f64;
        let dir = DVec2::new(angle.cos(), angle.sin());
        let mut d = cell;
        while d <= reach {
            if best.is_some_and(|b| d > b.0) {
                break;
            }
            if (overlap(&shifted(own, at + dir * d, cell), &fixed) as f64) <= allowed {
                let turn = -dir.dot(away);
                if best.is_none_or(|b| d < b.0 || (d == b.0 && turn < b.1)) {
                    best = Some((d, turn, dir * d));
                }
                break;
            }
            d += cell;
        }
    }
    best.map(|b| b.2)
}

/// Joins every component's parts along its tree from `roots` (one per component, in
/// `components`' order); `adj` lists each part's neighbours and connections in painting
/// order; `limit` is the share of the smaller silhouette two parts may overlap; `cell` the
/// grid, `reach` the farthest move.
#[allow(clippy::too_many_arguments)]
pub(crate) fn join(
    s: &Scene,
    mesh: &Mesh,
    components: &[Vec<usize>],
    roots: &[usize],
    adj: &[Vec<(usize, usize)>],
    limit: f64,
    cell: f64,
    reach: f64,
) -> Joined {
    let n = s.names.len();
    let tris = ortho::part_triangles(mesh);
    let mut views = s.views.clone();
    let mut offset = vec![DVec2::ZERO; n];
    let mut parent = vec![None; n];
    let mut how = vec![How::Root; n];
    let mut tree_edge = vec![false; s.connections.len()];
    let mut seen = vec![false; n];
    let mut placed_shape: Vec<Option<Canvas>> = vec![None; n];
    let proj = |v: &View, x| v.project(x).truncate();
    for (comp, &root) in components.iter().zip(roots) {
        debug_assert!(comp.contains(&root));
        seen[root] = true;
        let mut queue = VecDeque::from([root]);
        while let Some(q) = queue.pop_front() {
            for &(p, e) in &adj[q] {
                if seen[p] {
                    continue;
                }
                seen[p] = true;
                parent[p] = Some(q);
                tree_edge[e] = true;
                queue.push_back(p);
                let a = s.connections[e].point;
                let (vq, oq) = (views[q], offset[q]);
                let joint = |v: &View| oq + proj(&vq, a) - proj(v, a);
                offset[p] = joint(&views[p]);
                how[p] = How::AtJoint;
                if same_view(&views[p], &views[q]) {
                    continue;
                }
                let own = silhouette(mesh, &tris[p], &views[p], cell);
                // a parent's view is final once its children are reached: its silhouette is
                // made once for all of them
                let par = &*placed_shape[q].get_or_insert_with(|| silhouette(mesh, &tris[q], &vq, cell));
                let smaller = own.count().min(par.count());
                if smaller == 0 {
                    continue;
                }
                let covered = overlap(&shifted(&own, offset[p], cell), &shifted(par, offset[q], cell));
                if covered as f64 <= limit * smaller as f64 {
                    continue;
                }
                let share = covered as f64 / smaller as f64;
                if seen_share(mesh, &tris, p, q, &views[q], &views[p]) >= 0.5 {
                    views[p] = vq;
                    offset[p] = joint(&vq);
                    how[p] = How::ParentView { overlap: share };
                    continue;
                }
                if inside_share(mesh, &s.vertices, p, q) >= INSIDE {
                    views[p] = vq;
                    offset[p] = joint(&vq);
                    how[p] = How::Inside { overlap: share };
                    continue;
                }

                let away = away_from_parent(s, adj, &offset, p, q, 1e-12).unwrap_or(DVec2::Y);
                let allowed = limit * smaller as f64;
                if let Some(by) = least_move(&own, par, offset[p], offset[q], allowed, cell, reach, away) {
                    offset[p] += by;
                    how[p] = How::Moved { by, overlap: share };
                }
            }
        }
    }
    Joined {
        views,
        offset,
        parent,
        how,
        tree_edge,
    }
}

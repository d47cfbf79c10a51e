//! `sections`: flattened cross sections (thesis sec 4.3.4, algorithm 1), the texture lines of
//! the tactile illustration.
//!
//! Per part, each skeleton polyline is sampled by arc length every `spacing` mm on paper
//! (`spacing / layout.scale` mesh units), the samples centred on the polyline after skipping
//! `end_skip` of its length at each end (a closed loop, last point = first, is sampled all
//! round). Polylines are first turned to run from their far end to their near end (depth seen
//! by the part camera), so the thesis' layering by sampling order agrees with depth. At each
//! sample the part's own triangles are cut ([`crate::slice`]) by the plane through the sample
//! normal to the local tangent (the chord over one spacing either side). Of the loops of a
//! plane, specks under `min_loop` mm on paper are dropped; with `keep = "nearest"` the
//! outermost loop around the sample (else the loop nearest it) is kept with the loops inside
//! it (inner walls, holes), so a plane that also cuts another arm of a bent part draws only
//! the arm being sectioned. Open chains (a plane through a hole of an open mesh) are closed by
//! their implied straight segment. Each section is rotated about d_P × n_cs through its sample
//! point by angle(d_P, n_cs) (with n_cs signed toward d_P: the smaller turn) so it lies in the
//! view plane, offset by `small_step` · i · d_P toward the eye (i = sampling index in the part,
//! `small_step` a share of the part's bounding-box diagonal), and projected with the part
//! camera. Sections are listed in painting order: depth after the offset, farthest first
//! (ties by sampling order), so nearer sections, painted later, hide the lines behind them.
//!
//! With `alternatives = "axes"` (ours; `"none"` is the thesis) each part also gets two other
//! sets, cut the same way along a straight line through its surface's centroid: the long and
//! the short axis of its silhouette in its own view (the principal axes of the projected
//! surface, area-weighted), so the planes are parallel, across the part, and every loop is
//! the part's cross-section turned to face the camera; then both again 0.5 mm closer (2.5
//! mm at the default spacing: lines across a round part spread apart toward its sides). `composite` draws one of them, long
//! axis first, where the skeleton's sections cannot be read (they cross, crowd, thin out or
//! leave a face bare), before it falls back to a uniform texture.

use std::fmt::Write;

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::ortho::View;
use crate::sheet::{r6, xml_escape as escape};
use crate::slice::{weld, Slicer};

pub const KIND: NodeKind = NodeKind {
    name: "sections",
    version: 4,
    doc: "flattened cross sections (algorithm 1): cuts normal to each part's skeleton, turned to face its camera and layered by depth",
    inputs: &[
        PortSpec::new("mesh", PortType::Mesh, "the mesh with its named parts"),
        PortSpec::new("skeleton", PortType::Data, "per part: skeleton polylines"),
        PortSpec::new("cameras", PortType::Data, "the part cameras"),
        PortSpec::new("layout", PortType::Data, "the layout, for `scale` (mm on paper per mesh unit)"),
    ],
    outputs: &[
        PortSpec::new(
            "sections",
            PortType::Data,
            "per part: sections in painting order (sample point, normal, depth, loops in the camera plane), and how many cross another of the part's sections in space",
        ),
        PortSpec::new(
            "picture",
            PortType::Vector,
            "each part's sections in its camera plane, white-filled in painting order, a grid of parts",
        ),
    ],
    params: &[
        ParamSpec {
            name: "spacing",
            ty: ParamType::Float { min: 0.2, max: 100.0 },
            default: Default::Float(3.0),
            unit: "mm",
            doc: "distance between sections along the skeleton on paper: 3 mm less a 0.5 mm line leaves 2.5 mm of paper, the middle of BANA's 2-3 mm gaps (2.5 until version 1)",
        },
        ParamSpec {
            name: "small_step",
            ty: ParamType::Float { min: 0.0, max: 0.1 },
            default: Default::Float(0.001),
            unit: "",
            doc: "SmallStep of algorithm 1: the offset toward the eye per section, as a share of the part's bounding-box diagonal",
        },
        ParamSpec {
            name: "min_loop",
            ty: ParamType::Float { min: 0.0, max: 50.0 },
            default: Default::Float(1.0),
            unit: "mm",
            doc: "loops whose larger extent on paper is smaller than this are dropped (specks)",
        },
        ParamSpec {
            name: "end_skip",
            ty: ParamType::Float { min: 0.0, max: 0.45 },
            default: Default::Float(0.02),
            unit: "",
            doc: "share of each open skeleton polyline's length left unsampled at each end",
        },
        ParamSpec {
            name: "keep",
            ty: ParamType::Choice(&["nearest", "all"]),
            default: Default::Choice("nearest"),
            unit: "",
            doc: "nearest: the loop around (or nearest) the sample and the loops inside it; all: every loop of the plane",
        },
        ParamSpec {
            name: "alternatives",
            ty: ParamType::Choice(&["axes", "none"]),
            default: Default::Choice("axes"),
            unit: "",
            doc: "axes: each part also gets sections by parallel planes across the long and the short axis of its silhouette in its view, which composite draws where the skeleton's cannot be read; none: the skeleton's only (the thesis)",
        },
    ],
    run,
};

/// The settings of one run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Settings {
    pub spacing_mm: f64,
    pub small_step: f64,
    pub min_loop_mm: f64,
    pub end_skip: f64,
    pub keep_all: bool,
}

/// One flattened section.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Section {
    /// The skeleton sample point (before the offset).
    pub at: DVec3,
    /// The cut plane's normal: the skeleton's tangent there.
    pub normal: DVec3,
    /// Depth seen by the part camera after the SmallStep offset.
    pub depth: f64,
    /// Loops in the camera plane (mesh units), the closing segment implied.
    pub loops: Vec<Vec<DVec2>>,
    /// Sampling index within the part.
    pub index: usize,
    /// The kept loops as cut, in the cut plane (mesh units): to tell sections that cross.
    pub cut: Vec<Vec<DVec3>>,
}

/// A cut to make: where, which way, the sampling index.
#[derive(Clone, Copy, Debug)]
struct Sample {
    at: DVec3,
    normal: DVec3,
    index: usize,
}

/// The point at arc length `s` of a polyline with cumulative lengths `cum`.
fn point_at(pts: &[DVec3], cum: &[f64], s: f64) -> DVec3 {
    let s = s.clamp(0.0, cum[cum.len() - 1]);
    let k = cum.partition_point(|&c| c <= s).clamp(1, pts.len() - 1);
    let (a, b) = (cum[k - 1], cum[k]);
    let t = if b > a { (s - a) / (b - a) } else { 0.0 };
    pts[k - 1].lerp(pts[k], t)
}

/// Samples of one part's polylines, oriented far to near for `view`, every `step` mesh units.
fn samples(polylines: &[Vec<DVec3>], view: &View, step: f64, end_skip: f64) -> Vec<Sample> {
    let mut out = Vec::new();
    for line in polylines {
        if line.is_empty() {
            continue;
        }
        let mut pts: Vec<DVec3> = line.clone();
        let total: f64 = pts.windows(2).map(|w| w[0].distance(w[1])).sum();
        let closed = pts.len() > 3 && pts[0].distance(pts[pts.len() - 1]) <= 1e-9 * total.max(1e-300);
        if !closed && view.project(pts[pts.len() - 1]).z > view.project(pts[0]).z {
            pts.reverse();
        }
        let mut cum = Vec::with_capacity(pts.len());
        let mut acc = 0.0;
        cum.push(0.0);
        for w in pts.windows(2) {
            acc += w[0].distance(w[1]);
            cum.push(acc);
        }
        let len = acc;
        if len <= 0.0 || !len.is_finite() {
            // a point-like skeleton: one section already facing the camera
            out.push(Sample {
                at: pts[0],
                normal: view.direction,
                index: out.len(),
            });
            continue;
        }
        let (positions, wrap): (Vec<f64>, bool) = if closed {
            let n = ((len / step).floor() as usize).max(1);
            let h = len / n as f64;
            ((0..n).map(|k| k as f64 * h).collect(), true)
        } else {
            let margin = end_skip * len;
            let usable = (len - 2.0 * margin).max(0.0);
            let n = (usable / step + 1e-9).floor() as usize + 1;
            let s0 = margin + (usable - (n - 1) as f64 * step) / 2.0;
            ((0..n).map(|k| s0 + k as f64 * step).collect(), false)
        };
        for s in positions {
            let at = point_at(&pts, &cum, s);
            let h = step.min(len / 2.0);
            let (a, b) = if wrap {
                (
                    point_at(&pts, &cum, (s - h).rem_euclid(len)),
                    point_at(&pts, &cum, (s + h).rem_euclid(len)),
                )
            } else {
                (point_at(&pts, &cum, s - h), point_at(&pts, &cum, s + h))
            };
            let mut normal = (b - a).normalize_or_zero();
            if normal == DVec3::ZERO {
                let k = cum.partition_point(|&c| c <= s).clamp(1, pts.len() - 1);
                normal = (pts[k] - pts[k - 1]).normalize_or_zero();
            }
            if normal == DVec3::ZERO {
                normal = view.direction;
            }
            out.push(Sample {
                at,
                normal,
                index: out.len(),
            });
        }
    }
    out
}

/// Twice the signed area of a polygon.
fn area2(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| poly[i].perp_dot(poly[(i + 1) % n])).sum()
}

/// Whether `p` is inside the polygon (crossing rule; the closing segment implied).
fn inside(poly: &[DVec2], p: DVec2) -> bool {
    let n = poly.len();
    let mut c = false;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                c = !c;
            }
        }
    }
    c
}

/// Distance from `p` to the polygon's boundary.
fn boundary_distance(poly: &[DVec2], p: DVec2) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| segment_distance(p, poly[i], poly[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min)
}

/// The indices of the loops to keep (in-plane coordinates, sample at the origin): the
/// outermost loop containing the origin, else the one nearest it, and the loops inside it.
fn nearest_loops(loops: &[Vec<DVec2>]) -> Vec<usize> {
    let origin = DVec2::ZERO;
    let containing = (0..loops.len())
        .filter(|&i| inside(&loops[i], origin))
        .max_by(|&a, &b| {
            area2(&loops[a])
                .abs()
                .total_cmp(&area2(&loops[b]).abs())
                .then(b.cmp(&a))
        });
    let main = containing.or_else(|| {
        (0..loops.len()).min_by(|&a, &b| {
            boundary_distance(&loops[a], origin)
                .total_cmp(&boundary_distance(&loops[b], origin))
                .then(a.cmp(&b))
        })
    });
    let Some(main) = main else { return Vec::new() };
    (0..loops.len())
        .filter(|&i| i == main || inside(&loops[main], loops[i][0]))
        .collect()
}

/// A unit vector orthogonal to `n`.
fn any_orthogonal(n: DVec3) -> DVec3 {
    let a = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    (a - n * a.dot(n)).normalize()
}

/// Rotates `v` by the smallest turn that takes unit `from` to unit `to` (Rodrigues).
fn turn(v: DVec3, from: DVec3, to: DVec3) -> DVec3 {
    let axis = from.cross(to);
    let s = axis.length();
    let c = from.dot(to);
    if s < 1e-12 {
        return v;
    }
    let k = axis / s;
    v * c + k.cross(v) * s + k * k.dot(v) * (1.0 - c)
}

/// Loops are simplified (Douglas-Peucker) to this distance on paper: far below what a
/// 0.5 mm raised line can show, it drops the many collinear points of fine meshes.
pub(crate) const SIMPLIFY_MM: f64 = 0.01;

/// Distance from `p` to the segment a-b.
fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t).distance(p)
}

/// A closed polygon simplified by Douglas-Peucker within `eps`: split at the first point and
/// the point farthest from it; the polygon itself when fewer than 3 points would remain.
fn simplify(poly: &[DVec2], eps: f64) -> Vec<DVec2> {
    let n = poly.len();
    if n < 4 || eps <= 0.0 {
        return poly.to_vec();
    }
    let far = (1..n)
        .max_by(|&a, &b| {
            poly[a]
                .distance_squared(poly[0])
                .total_cmp(&poly[b].distance_squared(poly[0]))
                .then(b.cmp(&a))
        })
        .unwrap_or(n / 2);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[far] = true;
    // spans (i, j) of the ring, j possibly n meaning point 0 again
    let mut stack = vec![(0usize, far), (far, n)];
    while let Some((i, j)) = stack.pop() {
        let (a, b) = (poly[i], poly[j % n]);
        let mut best = (0.0, 0usize);
        for (k, &p) in poly.iter().enumerate().take(j).skip(i + 1) {
            let dist = segment_distance(p, a, b);
            if dist > best.0 {
                best = (dist, k);
            }
        }
        if best.0 > eps {
            keep[best.1] = true;
            stack.push((i, best.1));
            stack.push((best.1, j));
        }
    }
    let out: Vec<DVec2> = (0..n).filter(|&k| keep[k]).map(|k| poly[k]).collect();
    if out.len() >= 3 {
        out
    } else {
        poly.to_vec()
    }
}

/// The flattened section at one sample, if any loop survives.
fn section(
    slicer: &Slicer,
    sample: Sample,
    view: &View,
    scale: f64,
    set: &Settings,
    gap: f64,
    step_abs: f64,
) -> Option<Section> {
    let n = sample.normal;
    let b = sample.at;
    let cut = slicer.cut(b, n, gap);
    let u = any_orthogonal(n);
    let w = n.cross(u);
    let plane: Vec<Vec<DVec2>> = cut
        .iter()
        .map(|l| {
            l.points
                .iter()
                .map(|&p| DVec2::new((p - b).dot(u), (p - b).dot(w)))
                .collect()
        })
        .collect();
    // drop specks
    let big: Vec<usize> = (0..plane.len())
        .filter(|&i| {
            let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
            for &p in &plane[i] {
                lo = lo.min(p);
                hi = hi.max(p);
            }
            (hi - lo).max_element() * scale >= set.min_loop_mm
        })
        .collect();
    let kept: Vec<usize> = if set.keep_all {
        big
    } else {
        let candidates: Vec<Vec<DVec2>> = big.iter().map(|&i| plane[i].clone()).collect();
        nearest_loops(&candidates).into_iter().map(|k| big[k]).collect()
    };
    if kept.is_empty() {
        return None;
    }
    // flatten: the smaller turn taking the plane's normal to the view direction
    let d = view.direction;
    let from = if n.dot(d) < 0.0 { -n } else { n };
    let loops = kept
        .iter()
        .map(|&i| {
            let flat: Vec<DVec2> = cut[i]
                .points
                .iter()
                .map(|&p| {
                    let q = view.project(b + turn(p - b, from, d));
                    DVec2::new(q.x, q.y)
                })
                .collect();
            simplify(&flat, SIMPLIFY_MM / scale)
        })
        .collect();
    Some(Section {
        at: b,
        normal: n,
        depth: view.project(b).z - step_abs * sample.index as f64,
        loops,
        index: sample.index,
        cut: kept.iter().map(|&i| cut[i].points.clone()).collect(),
    })
}

/// Where the loops of `a` meet the line along `along` in which `a`'s plane meets the plane
/// through `at` with normal `n`: the stretches of that line inside `a`, as intervals of the
/// position along `along`. The loops are closed; a line crosses a simple loop an even number
/// of times, so the crossings pair up in order.
fn inside_along(a: &Section, at: DVec3, n: DVec3, along: DVec3) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for ring in &a.cut {
        let mut ts = Vec::new();
        for (k, &p) in ring.iter().enumerate() {
            let q = ring[(k + 1) % ring.len()];
            let (sp, sq) = ((p - at).dot(n), (q - at).dot(n));
            if (sp >= 0.0) != (sq >= 0.0) {
                let x = p + (q - p) * (sp / (sp - sq));
                ts.push(x.dot(along));
            }
        }
        ts.sort_by(f64::total_cmp);
        out.extend(ts.chunks_exact(2).map(|c| (c[0], c[1])));
    }
    out
}

/// Whether two sections of a part cross each other in space: their cut planes meet along a
/// line, and that line runs inside both for more than `tol`. Sections along one smooth
/// skeleton never do; cuts from different branches, or across a bend sharper than the part
/// is wide, do, and drawn they are lines that tangle.
fn sections_cross(a: &Section, b: &Section, tol: f64) -> bool {
    let along = a.normal.cross(b.normal);
    if along.length() < 1e-6 {
        return false;
    }
    let along = along.normalize();
    let ia = inside_along(a, b.at, b.normal, along);
    if ia.is_empty() {
        return false;
    }
    let ib = inside_along(b, a.at, a.normal, along);
    ia.iter()
        .any(|&(a0, a1)| ib.iter().any(|&(b0, b1)| a1.min(b1) - a0.max(b0) > tol))
}

/// How many of a part's sections cross the next one sampled along the skeleton
/// ([`sections_cross`]): a fan of cuts, where the skeleton turns faster than the part is
/// wide. Cuts of different branches that meet at a junction are not counted: the painter's
/// fills sort those out.
pub(crate) fn crossing_sections(list: &[Section], tol: f64) -> usize {
    let reach: Vec<f64> = list
        .iter()
        .map(|s| {
            s.cut
                .iter()
                .flatten()
                .map(|p| p.distance(s.at))
                .fold(0.0, f64::max)
        })
        .collect();
    // the list is in painting order: where each sampling index sits in it
    let at: std::collections::HashMap<usize, usize> =
        list.iter().enumerate().map(|(k, s)| (s.index, k)).collect();
    (0..list.len())
        .into_par_iter()
        .filter(|&i| {
            at.get(&(list[i].index + 1)).is_some_and(|&j| {
                list[i].at.distance(list[j].at) <= reach[i] + reach[j]
                    && sections_cross(&list[i], &list[j], tol)
            })
        })
        .count()
}

/// One part's input: its triangles and polylines, with its camera.
pub(crate) struct PartInput {
    pub triangles: Vec<u32>,
    pub polylines: Vec<Vec<DVec3>>,
    pub view: View,
}

/// The names of the alternative axes, in the order composite tries them.
pub(crate) const AXES: [&str; 2] = ["long", "short"];

/// The axes' cuts are also made this much closer than `spacing` (3 mm: 2.5 mm, BANA's 2 mm of
/// paper between 0.5 mm lines), tried after those at `spacing`.
pub(crate) const CLOSER_MM: f64 = 0.5;

/// The long and the short axis of a part's silhouette in its view, each as a straight
/// polyline through the surface's area-weighted centroid spanning the part: the principal
/// axes of the triangles' projected centroids weighted by their area. `None` for a part
/// without area.
pub(crate) fn axis_lines(mesh: &Mesh, triangles: &[u32], view: &View) -> Option<[Vec<DVec3>; 2]> {
    let pos = |v: u32| DVec3::from(mesh.vertices[v as usize].map(|x| x as f64));
    let (mut total, mut c3) = (0.0, DVec3::ZERO);
    let mut pts: Vec<(DVec2, f64)> = Vec::with_capacity(triangles.len());
    for &t in triangles {
        let [a, b, c] = mesh.triangles[t as usize].map(pos);
        let area = 0.5 * (b - a).cross(c - a).length();
        if !(area > 0.0 && area.is_finite()) {
            continue;
        }
        let m = (a + b + c) / 3.0;
        total += area;
        c3 += m * area;
        pts.push((DVec2::new(m.dot(view.right), m.dot(view.up)), area));
    }
    if total <= 0.0 {
        return None;
    }
    let c3 = c3 / total;
    let c2 = DVec2::new(c3.dot(view.right), c3.dot(view.up));
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for &(q, w) in &pts {
        let d = q - c2;
        sxx += w * d.x * d.x;
        sxy += w * d.x * d.y;
        syy += w * d.y * d.y;
    }
    // the major axis of [[sxx, sxy], [sxy, syy]]
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let major = DVec2::new(angle.cos(), angle.sin());
    let minor = major.perp();
    let mut verts: Vec<u32> = triangles
        .iter()
        .flat_map(|&t| mesh.triangles[t as usize])
        .collect();
    verts.sort_unstable();
    verts.dedup();
    let line = |e: DVec2| {
        let e3 = view.right * e.x + view.up * e.y;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in &verts {
            let t = (pos(v) - c3).dot(e3);
            lo = lo.min(t);
            hi = hi.max(t);
        }
        vec![c3 + e3 * lo, c3 + e3 * hi]
    };
    Some([line(major), line(minor)])
}

/// Sections of every part, each list in painting order.
pub(crate) fn all_sections(
    mesh: &Mesh,
    parts: &[PartInput],
    scale: f64,
    set: &Settings,
) -> Vec<Vec<Section>> {
    let pos: Vec<DVec3> = mesh
        .vertices
        .iter()
        .map(|v| DVec3::from(v.map(|x| x as f64)))
        .collect();
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for &p in &pos {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let diag = if pos.is_empty() {
        1.0
    } else {
        lo.distance(hi).max(1e-300)
    };
    let tol = 1e-6 * diag;
    let canon = weld(mesh, tol);
    let step = set.spacing_mm / scale;
    struct Prepared<'a> {
        slicer: Slicer<'a>,
        samples: Vec<Sample>,
        gap: f64,
        step_abs: f64,
    }
    let prepared: Vec<Prepared> = parts
        .par_iter()
        .map(|p| {
            let tris = p
                .triangles
                .iter()
                .map(|&t| mesh.triangles[t as usize].map(|v| canon[v as usize]));
            let slicer = Slicer::new(&pos, tris, tol);
            let (mut plo, mut phi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
            for &t in &p.triangles {
                for v in mesh.triangles[t as usize] {
                    plo = plo.min(pos[v as usize]);
                    phi = phi.max(pos[v as usize]);
                }
            }
            let pdiag = if p.triangles.is_empty() {
                0.0
            } else {
                plo.distance(phi)
            };
            let samples = if slicer.is_empty() {
                Vec::new()
            } else {
                samples(&p.polylines, &p.view, step, set.end_skip)
            };
            Prepared {
                slicer,
                samples,
                gap: 1e-3 * pdiag,
                step_abs: set.small_step * pdiag,
            }
        })
        .collect();
    let jobs: Vec<(usize, usize)> = prepared
        .iter()
        .enumerate()
        .flat_map(|(p, prep)| (0..prep.samples.len()).map(move |k| (p, k)))
        .collect();
    let done: Vec<Option<Section>> = jobs
        .par_iter()
        .map(|&(p, k)| {
            let prep = &prepared[p];
            section(
                &prep.slicer,
                prep.samples[k],
                &parts[p].view,
                scale,
                set,
                prep.gap,
                prep.step_abs,
            )
        })
        .collect();
    let mut out: Vec<Vec<Section>> = vec![Vec::new(); parts.len()];
    for (&(p, _), s) in jobs.iter().zip(done) {
        if let Some(s) = s {
            out[p].push(s);
        }
    }
    for list in &mut out {
        list.sort_by(|a, b| b.depth.total_cmp(&a.depth).then(a.index.cmp(&b.index)));
    }
    out
}

fn vec3(v: &Json, what: &str) -> Result<DVec3, NodeError> {
    let a = v
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| NodeError::new(format!("{what} is not a list of 3 numbers")))?;
    let mut out = [0.0; 3];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| NodeError::new(format!("{what} holds a value that is not a finite number")))?;
    }
    Ok(DVec3::from_array(out))
}

/// The entry named `name` of `data.parts`.
fn part_entry<'a>(data: &'a Json, input: &str, name: &str) -> Result<&'a Json, NodeError> {
    let list = data
        .get("parts")
        .and_then(Json::as_array)
        .ok_or_else(|| NodeError::new(format!("input {input:?} has no `parts` list")))?;
    list.iter()
        .find(|p| p.get("name").and_then(Json::as_str) == Some(name))
        .ok_or_else(|| NodeError::new(format!("input {input:?} has no entry for part {name:?}")))
}

fn run(inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let mesh = inputs.mesh("mesh")?;
    let skeleton = inputs.data("skeleton")?;
    let cameras = inputs.data("cameras")?;
    let layout = inputs.data("layout")?;
    let set = Settings {
        spacing_mm: params.float("spacing")?,
        small_step: params.float("small_step")?,
        min_loop_mm: params.float("min_loop")?,
        end_skip: params.float("end_skip")?,
        keep_all: params.choice("keep")? == "all",
    };
    crate::ortho::check_indices(mesh)?;
    let scale = layout
        .get("scale")
        .and_then(Json::as_f64)
        .filter(|s| s.is_finite() && *s > 0.0)
        .ok_or_else(|| {
            NodeError::new("input \"layout\" has no positive `scale` (mm on paper per mesh unit)")
        })?;
    let tris = crate::ortho::part_triangles(mesh);
    let mut parts = Vec::with_capacity(3 * mesh.part_names.len());
    for (name, triangles) in mesh.part_names.iter().zip(tris) {
        let sk = part_entry(skeleton, "skeleton", name)?;
        let lines = sk.get("polylines").and_then(Json::as_array).ok_or_else(|| {
            NodeError::new(format!("the skeleton of part {name:?} has no `polylines` list"))
        })?;
        let mut polylines = Vec::with_capacity(lines.len());
        for (k, line) in lines.iter().enumerate() {
            let pts = line.as_array().ok_or_else(|| {
                NodeError::new(format!(
                    "polyline {k} of the skeleton of part {name:?} is not a list"
                ))
            })?;
            let what = format!("a point of polyline {k} of the skeleton of part {name:?}");
            polylines.push(
                pts.iter()
                    .map(|p| vec3(p, &what))
                    .collect::<Result<Vec<_>, _>>()?,
            );
        }
        // the view the layout draws the part in, else its camera's
        let drawn_in = layout
            .get("parts")
            .and_then(Json::as_array)
            .and_then(|l| {
                l.iter()
                    .find(|p| p.get("name").and_then(Json::as_str) == Some(name))
            })
            .and_then(|p| p.get("view"));
        let cam = match drawn_in {
            Some(v) => v,
            None => part_entry(cameras, "cameras", name)?,
        };
        let view =
            View::from_json(cam).map_err(|e| NodeError::new(format!("the camera of part {name:?}: {e}")))?;
        parts.push(PartInput {
            triangles,
            polylines,
            view,
        });
    }
    let count = parts.len();
    if params.choice("alternatives")? == "axes" {
        // after the skeleton's: per part, the long axis's, then the short axis's
        for k in 0..count {
            let lines = axis_lines(mesh, &parts[k].triangles, &parts[k].view);
            for a in 0..AXES.len() {
                parts.push(PartInput {
                    triangles: parts[k].triangles.clone(),
                    polylines: lines.as_ref().map_or_else(Vec::new, |l| vec![l[a].clone()]),
                    view: parts[k].view,
                });
            }
        }
    }
    let mut sections = all_sections(mesh, &parts, scale, &set);
    // the axes' cuts once more, closer: where lines across a round part spread apart at its
    // sides, 2.5 mm centre to centre still leaves BANA's 2 mm of paper between them
    let closer = Settings {
        spacing_mm: (set.spacing_mm - CLOSER_MM).max(0.2),
        ..set
    };
    if parts.len() > count {
        sections.extend(all_sections(mesh, &parts[count..], scale, &closer));
    }
    let axis_count = parts.len() - count;
    // crossing by more than a loop too small to keep, on paper
    let crossing: Vec<usize> = sections
        .iter()
        .map(|list| crossing_sections(list, set.min_loop_mm / scale))
        .collect();
    let listed = |list: &[Section], crossing: usize| {
        json!({
            "crossing_sections": crossing,
            "sections": list.iter().map(|s| json!({
                "at": s.at.to_array().map(r6),
                "normal": s.normal.to_array().map(r6),
                "depth": r6(s.depth),
                "loops": s.loops.iter().map(|l| rounded_loop(l)).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        })
    };
    let data = json!({
        "spacing_mm": set.spacing_mm,
        "small_step": set.small_step,
        "parts": mesh.part_names.iter().enumerate().map(|(k, name)| {
            let mut j = listed(&sections[k], crossing[k]);
            j["name"] = json!(name);
            if axis_count > 0 {
                let spacings = [set.spacing_mm, closer.spacing_mm];
                j["alternatives"] = json!(spacings.iter().enumerate().flat_map(|(round, &spacing)| {
                    AXES.iter().enumerate().map(move |(a, axis)| (round, spacing, a, axis))
                }).map(|(round, spacing, a, axis)| {
                    let i = count + round * axis_count + AXES.len() * k + a;
                    let mut alt = listed(&sections[i], crossing[i]);
                    alt["axis"] = json!(axis);
                    alt["spacing_mm"] = json!(r6(spacing));
                    alt
                }).collect::<Vec<_>>());
            }
            j
        }).collect::<Vec<_>>(),
    });
    sections.truncate(count);
    let svg = picture(&mesh.part_names, &sections, scale);
    Ok(Outputs::from([
        ("sections", Value::Data(data)),
        ("picture", Value::Vector(svg)),
    ]))
}

/// A loop rounded for JSON, with points that became equal to their predecessor (or, at the
/// end, to the first point) left out.
fn rounded_loop(l: &[DVec2]) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(l.len());
    for p in l {
        let q = [r6(p.x), r6(p.y)];
        if out.last() != Some(&q) {
            out.push(q);
        }
    }
    while out.len() > 1 && out.first() == out.last() {
        out.pop();
    }
    out
}

/// Each part's sections at paper scale in its camera plane (y up), white-filled in painting
/// order with 0.5 mm lines; parts in a grid of rows, named above.
fn picture(names: &[String], sections: &[Vec<Section>], scale: f64) -> String {
    let (margin, gap, label) = (10.0, 10.0, 5.0);
    let cols = (names.len() as f64).sqrt().ceil().max(1.0) as usize;
    let bounds: Vec<[f64; 4]> = sections
        .iter()
        .map(|list| {
            let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
            for p in list.iter().flat_map(|s| s.loops.iter().flatten()) {
                b = [b[0].min(p.x), b[1].min(p.y), b[2].max(p.x), b[3].max(p.y)];
            }
            if b[0] > b[2] {
                [0.0; 4]
            } else {
                b.map(|v| v * scale)
            }
        })
        .collect();
    let mut body = String::new();
    let (mut y, mut width) = (margin, 0.0f64);
    for (row, chunk) in bounds.chunks(cols).enumerate() {
        let height = chunk.iter().map(|b| b[3] - b[1]).fold(0.0, f64::max) + label;
        let mut x = margin;
        for (c, b) in chunk.iter().enumerate() {
            let p = row * cols + c;
            let _ = writeln!(
                body,
                "<text x=\"{x:.2}\" y=\"{:.2}\" font-family=\"sans-serif\" font-size=\"3\">{}</text>",
                y + 3.0,
                escape(&names[p])
            );
            let (ox, oy) = (x - b[0], y + label + b[3]);
            for s in &sections[p] {
                let mut d = String::new();
                for l in &s.loops {
                    for (k, q) in l.iter().enumerate() {
                        let _ = write!(
                            d,
                            "{}{:.2},{:.2} ",
                            if k == 0 { "M" } else { "L" },
                            ox + q.x * scale,
                            oy - q.y * scale
                        );
                    }
                    d.push_str("Z ");
                }
                let _ = writeln!(
                    body,
                    "<path d=\"{}\" fill=\"#ffffff\" fill-rule=\"evenodd\" stroke=\"#000000\" stroke-width=\"0.5\"/>",
                    d.trim_end()
                );
            }
            x += (b[2] - b[0]).max(3.0 * names[p].chars().count() as f64 * 0.6) + gap;
        }
        width = width.max(x - gap + margin);
        y += height + gap;
    }
    let height = y - gap + margin;
    let width = width.max(2.0 * margin);
    format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.2}mm\" height=\"{height:.2}mm\" viewBox=\"0 0 {width:.2} {height:.2}\">\n<rect x=\"0\" y=\"0\" width=\"{width:.2}\" height=\"{height:.2}\" fill=\"#ffffff\"/>\n{body}</svg>\n"
    )
}

#[cfg(test)]
mod tests;

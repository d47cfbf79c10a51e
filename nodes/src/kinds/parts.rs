//! `parts`: the part graph of a mesh (thesis sec 4.3.5): which parts touch, where (the
//! connection point a_ij, centroid of their contact surface) and each part's centre c̄_j.
//!
//! Two parts are adjacent where their surfaces come within `tolerance` (a share of the mesh's
//! bounding-box diagonal) of each other. Candidate triangle pairs come from a uniform grid over
//! the triangles' bounding boxes grown by the tolerance (never all pairs; cells holding one
//! part only are dropped, and a sample is tested only against candidates whose grown box holds
//! it, which leaves the result unchanged). Each triangle near
//! another part is sampled on a regular barycentric grid (sub-triangles no larger than about
//! twice the tolerance, at most 48 x 48 per triangle); a sample whose distance to the other
//! part's nearby triangles is within the tolerance belongs to the contact surface, weighted by
//! its sub-triangle's area. The contact surface of i and j is the union of both sides' samples:
//! its area is the mean of the two sides' areas (samples count on a side only where the
//! other surface faces it straight across, normals more than 120 degrees apart, unless neither side has such
//! samples, as with interpenetrating parts) and a_ij the area-weighted centroid of all of
//! them. A part's centroid c_j is the area-weighted centroid of its surface; its centre c̄_j is
//! c_j when it has at most one connection, else the mean of its connection points.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write;

use rayon::prelude::*;
use serde_json::json;

use crate::api::*;
use crate::geom::{axpy, cross, dist2, dot, sub, V3};
use crate::sheet::{r6, xml_escape as escape};

pub const KIND: NodeKind = NodeKind {
    name: "parts",
    version: 1,
    doc: "the part graph: adjacent parts, connection points (contact centroids) and part centres",
    inputs: &[PortSpec::new(
        "mesh",
        PortType::Mesh,
        "the mesh with its named parts",
    )],
    outputs: &[
        PortSpec::new(
            "graph",
            PortType::Data,
            "parts (centroid, centre, area, neighbours) and edges (connection point, contact area)",
        ),
        PortSpec::new(
            "picture",
            PortType::Vector,
            "the part graph drawn in the front view (x right, z up)",
        ),
    ],
    params: &[ParamSpec {
        name: "tolerance",
        ty: ParamType::Float { min: 0.0, max: 0.1 },
        default: Default::Float(0.005),
        unit: "",
        doc: "contact distance as a share of the mesh's bounding-box diagonal",
    }],
    run,
};

/// The point of triangle (a, b, c) closest to p (Voronoi-region case analysis).
fn closest_on_triangle(p: V3, a: V3, b: V3, c: V3) -> V3 {
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let d3 = dot(ab, bp);
    let d4 = dot(ac, bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return axpy(d1 / (d1 - d3), ab, a);
    }
    let cp = sub(p, c);
    let d5 = dot(ab, cp);
    let d6 = dot(ac, cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return axpy(d2 / (d2 - d6), ac, a);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return axpy(w, sub(c, b), b);
    }
    let denom = va + vb + vc;
    if denom.abs() < 1e-300 {
        // degenerate triangle: nearest of its vertices
        return [a, b, c]
            .into_iter()
            .min_by(|x, y| dist2(p, *x).total_cmp(&dist2(p, *y)))
            .unwrap_or(a);
    }
    let v = vb / denom;
    let w = vc / denom;
    [
        a[0] + ab[0] * v + ac[0] * w,
        a[1] + ab[1] * v + ac[1] * w,
        a[2] + ab[2] * v + ac[2] * w,
    ]
}

/// What one side (a triangle of part p near part q) contributes: area and area-weighted sum.
#[derive(Clone, Copy, Default)]
struct Contact {
    area: f64,
    sum: V3,
}

/// The most sub-divisions of a triangle edge when sampling a contact.
const MAX_SUBDIV: usize = 48;

struct Grid {
    lo: V3,
    cell: f64,
    dims: [i64; 3],
    cells: HashMap<[i64; 3], Vec<u32>>,
}

impl Grid {
    fn key(&self, p: V3) -> [i64; 3] {
        let mut k = [0; 3];
        for a in 0..3 {
            k[a] = (((p[a] - self.lo[a]) / self.cell).floor() as i64).clamp(0, self.dims[a] - 1);
        }
        k
    }
    fn range(&self, lo: V3, hi: V3) -> impl Iterator<Item = [i64; 3]> {
        let (a, b) = (self.key(lo), self.key(hi));
        (a[0]..=b[0])
            .flat_map(move |x| (a[1]..=b[1]).flat_map(move |y| (a[2]..=b[2]).map(move |z| [x, y, z])))
    }
}

pub(crate) struct Graph {
    pub names: Vec<String>,
    pub centroid: Vec<V3>,
    pub area: Vec<f64>,
    pub center: Vec<V3>,
    /// (i, j, a_ij, contact area), i < j, sorted.
    pub edges: Vec<(usize, usize, V3, f64)>,
}

pub(crate) fn part_graph(mesh: &Mesh, tolerance: f64) -> Result<Graph, NodeError> {
    let nparts = mesh.part_names.len();
    if mesh.triangles.is_empty() {
        return Err(NodeError::new("the mesh has no triangles"));
    }
    crate::ortho::check_indices(mesh)?;
    let tri = |t: usize| mesh.triangles[t].map(|i| mesh.vertices[i as usize].map(|x| x as f64));
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for v in &mesh.vertices {
        for a in 0..3 {
            lo[a] = lo[a].min(v[a] as f64);
            hi[a] = hi[a].max(v[a] as f64);
        }
    }
    let diag = dist2(lo, hi).sqrt();
    let eps = tolerance * diag;

    // part centroids and areas
    let mut area = vec![0.0; nparts];
    let mut moment = vec![[0.0; 3]; nparts];
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = tri(t);
        let w = 0.5 * dot(cross(sub(b, a), sub(c, a)), cross(sub(b, a), sub(c, a))).sqrt();
        let p = mesh.triangle_parts[t] as usize;
        area[p] += w;
        for k in 0..3 {
            moment[p][k] += w * (a[k] + b[k] + c[k]) / 3.0;
        }
    }
    let centroid: Vec<V3> = (0..nparts)
        .map(|p| {
            if area[p] > 0.0 {
                moment[p].map(|m| m / area[p])
            } else {
                [0.0; 3]
            }
        })
        .collect();

    // uniform grid over the triangles' grown bounding boxes
    let ntri = mesh.triangles.len();
    let cell = (diag / (ntri as f64).cbrt().clamp(4.0, 96.0))
        .max(2.0 * eps)
        .max(1e-12);
    let dims = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / cell).floor() as i64 + 1).max(1));
    let mut grid = Grid {
        lo,
        cell,
        dims,
        cells: HashMap::new(),
    };
    let boxes: Vec<(V3, V3)> = (0..ntri)
        .map(|t| {
            let [a, b, c] = tri(t);
            let mut l = a;
            let mut h = a;
            for p in [b, c] {
                for k in 0..3 {
                    l[k] = l[k].min(p[k]);
                    h[k] = h[k].max(p[k]);
                }
            }
            (l.map(|x| x - eps), h.map(|x| x + eps))
        })
        .collect();
    if nparts > 1 {
        for (t, &(l, h)) in boxes.iter().enumerate() {
            for k in grid.range(l, h).collect::<Vec<_>>() {
                grid.cells.entry(k).or_default().push(t as u32);
            }
        }
        // a cell that holds one part's triangles only can give no contact: every triangle of
        // another part near one of them would be listed in it too
        let part_of = |u: &u32| mesh.triangle_parts[*u as usize];
        grid.cells.retain(|_, list| {
            let first = part_of(&list[0]);
            list.iter().any(|u| part_of(u) != first)
        });
    }

    // per triangle, its contact with each other part (computed in parallel, reduced in order)
    let per_triangle: Vec<Vec<(usize, Contact, Contact)>> = (0..ntri)
        .into_par_iter()
        .map(|t| {
            if nparts < 2 {
                return Vec::new();
            }
            let p = mesh.triangle_parts[t] as usize;
            let (l, h) = boxes[t];
            let mut near: BTreeMap<usize, Vec<u32>> = BTreeMap::new();
            for k in grid.range(l, h) {
                if let Some(list) = grid.cells.get(&k) {
                    for &u in list {
                        let q = mesh.triangle_parts[u as usize] as usize;
                        if q == p {
                            continue;
                        }
                        let (ul, uh) = boxes[u as usize];
                        // grown boxes overlap iff the triangles' boxes are within 2 eps; require eps
                        if (0..3).all(|a| ul[a] + eps <= h[a] && l[a] + eps <= uh[a]) {
                            near.entry(q).or_default().push(u);
                        }
                    }
                }
            }
            if near.is_empty() {
                return Vec::new();
            }
            let [a, b, c] = tri(t);
            let longest = dist2(a, b).max(dist2(b, c)).max(dist2(c, a)).sqrt();
            let n = ((longest / (2.0 * eps).max(1e-300)).ceil() as usize).clamp(1, MAX_SUBDIV);
            let tri_area = 0.5 * dot(cross(sub(b, a), sub(c, a)), cross(sub(b, a), sub(c, a))).sqrt();
            let w = tri_area / (n * n) as f64;
            let samples = sample_points(a, b, c, n);
            let normal = unit_normal([a, b, c]);
            near.into_iter()
                .map(|(q, mut us)| {
                    us.sort_unstable();
                    us.dedup();
                    let others: Vec<([V3; 3], bool, (V3, V3))> = us
                        .iter()
                        .map(|&u| {
                            let o = tri(u as usize);
                            (o, dot(normal, unit_normal(o)) < -0.5, boxes[u as usize])
                        })
                        .collect();
                    let (mut facing, mut any) = (Contact::default(), Contact::default());
                    for &s in &samples {
                        let mut hit = (false, false);
                        for (o, opposite, (ol, oh)) in &others {
                            // outside the other triangle's box grown by eps: farther than eps
                            if (0..3).any(|a| s[a] < ol[a] || s[a] > oh[a]) {
                                continue;
                            }
                            let v = sub(closest_on_triangle(s, o[0], o[1], o[2]), s);
                            let d2 = dot(v, v);
                            if d2 <= eps * eps {
                                // facing: the other surface lies straight across, not beside
                                let along = dot(v, normal);
                                let beside = (d2 - along * along).max(0.0) <= (0.01 * eps).powi(2);
                                hit = (true, hit.1 || (*opposite && beside));
                                if hit.1 {
                                    break;
                                }
                            }
                        }
                        for (c, on) in [(&mut any, hit.0), (&mut facing, hit.1)] {
                            if on {
                                c.area += w;
                                for (acc, x) in c.sum.iter_mut().zip(s) {
                                    *acc += w * x;
                                }
                            }
                        }
                    }
                    (q, facing, any)
                })
                .filter(|(_, _, c)| c.area > 0.0)
                .collect()
        })
        .collect();
    // directed contact (p's surface near q)
    let mut facing: BTreeMap<(usize, usize), Contact> = BTreeMap::new();
    let mut any: BTreeMap<(usize, usize), Contact> = BTreeMap::new();
    for (t, list) in per_triangle.iter().enumerate() {
        let p = mesh.triangle_parts[t] as usize;
        for &(q, f, c) in list {
            for (map, c) in [(&mut facing, f), (&mut any, c)] {
                let e = map.entry((p, q)).or_default();
                e.area += c.area;
                for k in 0..3 {
                    e.sum[k] += c.sum[k];
                }
            }
        }
    }
    // the contact surface is where the two surfaces face each other within the tolerance;
    // parts that only interpenetrate or meet at an angle fall back to all close samples
    let mut directed = BTreeMap::new();
    for (&(p, q), c) in &any {
        let f = facing[&(p, q)];
        let back_faces = facing.get(&(q, p)).is_some_and(|b| b.area > 0.0);
        directed.insert((p, q), if f.area > 0.0 || back_faces { f } else { *c });
    }
    directed.retain(|_, c: &mut Contact| c.area > 0.0);
    let mut edges = Vec::new();
    for (&(i, j), c) in &directed {
        if i > j {
            continue;
        }
        let back = directed.get(&(j, i)).copied().unwrap_or_default();
        let total = c.area + back.area;
        let point = [0, 1, 2].map(|k| (c.sum[k] + back.sum[k]) / total);
        let area = if back.area > 0.0 { total / 2.0 } else { c.area };
        edges.push((i, j, point, area));
    }
    for (&(i, j), c) in &directed {
        if i > j && !directed.contains_key(&(j, i)) {
            edges.push((j, i, c.sum.map(|s| s / c.area), c.area));
        }
    }
    edges.sort_by_key(|e| (e.0, e.1));
    let mut points: Vec<Vec<V3>> = vec![Vec::new(); nparts];
    for &(i, j, a, _) in &edges {
        points[i].push(a);
        points[j].push(a);
    }
    let center = (0..nparts)
        .map(|p| {
            if points[p].len() <= 1 {
                centroid[p]
            } else {
                let n = points[p].len() as f64;
                [0, 1, 2].map(|k| points[p].iter().map(|a| a[k]).sum::<f64>() / n)
            }
        })
        .collect();
    Ok(Graph {
        names: mesh.part_names.clone(),
        centroid,
        area,
        center,
        edges,
    })
}

/// The unit normal of a triangle by the right-hand rule (zero if degenerate).
fn unit_normal(t: [V3; 3]) -> V3 {
    let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
    let l = dot(n, n).sqrt();
    if l > 0.0 {
        n.map(|x| x / l)
    } else {
        [0.0; 3]
    }
}

/// Centroids of the n x n sub-triangles of a regular subdivision of (a, b, c).
fn sample_points(a: V3, b: V3, c: V3, n: usize) -> Vec<V3> {
    let at = |u: f64, v: f64| [0, 1, 2].map(|k| a[k] + u * (b[k] - a[k]) + v * (c[k] - a[k]));
    let nf = n as f64;
    let mut out = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n - i {
            // upward sub-triangle
            out.push(at((i as f64 + 1.0 / 3.0) / nf, (j as f64 + 1.0 / 3.0) / nf));
            if i + j + 1 < n {
                // downward sub-triangle
                out.push(at((i as f64 + 2.0 / 3.0) / nf, (j as f64 + 2.0 / 3.0) / nf));
            }
        }
    }
    out
}

fn run(inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let mesh = inputs.mesh("mesh")?;
    let tolerance = params.float("tolerance")?;
    let g = part_graph(mesh, tolerance)?;
    let neighbours = |p: usize| -> Vec<&str> {
        g.edges
            .iter()
            .filter_map(|&(i, j, _, _)| match (i == p, j == p) {
                (true, _) => Some(g.names[j].as_str()),
                (_, true) => Some(g.names[i].as_str()),
                _ => None,
            })
            .collect()
    };
    let parts: Vec<_> = (0..g.names.len())
        .map(|p| {
            json!({
                "name": g.names[p],
                "centroid": g.centroid[p].map(r6),
                "center": g.center[p].map(r6),
                "area": r6(g.area[p]),
                "neighbours": neighbours(p),
            })
        })
        .collect();
    let edges: Vec<_> = g
        .edges
        .iter()
        .map(|&(i, j, a, area)| {
            json!({ "parts": [g.names[i], g.names[j]], "point": a.map(r6), "area": r6(area) })
        })
        .collect();
    let graph = json!({ "tolerance": tolerance, "parts": parts, "edges": edges });
    let svg = picture(mesh, &g);
    Ok(Outputs::from([
        ("graph", Value::Data(graph)),
        ("picture", Value::Vector(svg)),
    ]))
}

/// The front view (x right, z up) of the graph, the mesh's extent fitted in 120 mm.
fn picture(mesh: &Mesh, g: &Graph) -> String {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for v in &mesh.vertices {
        for (k, a) in [0, 2].into_iter().enumerate() {
            lo[k] = lo[k].min(v[a] as f64);
            hi[k] = hi[k].max(v[a] as f64);
        }
    }
    let (margin, size) = (15.0, 120.0);
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12);
    let s = size / span;
    let (w, h) = (
        (hi[0] - lo[0]) * s + 2.0 * margin,
        (hi[1] - lo[1]) * s + 2.0 * margin,
    );
    let at = |p: V3| (margin + (p[0] - lo[0]) * s, margin + (hi[1] - p[2]) * s);
    let mut out = String::new();
    let _ = writeln!(out, "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"none\" stroke=\"#bbbbbb\" stroke-width=\"0.2\"/>", margin, margin, (hi[0] - lo[0]) * s, (hi[1] - lo[1]) * s);
    for &(i, j, a, _) in &g.edges {
        let (p, q, m) = (at(g.center[i]), at(g.center[j]), at(a));
        let _ = writeln!(
            out,
            "<polyline points=\"{:.2},{:.2} {:.2},{:.2} {:.2},{:.2}\" fill=\"none\" stroke=\"#000000\" stroke-width=\"0.4\"/>",
            p.0, p.1, m.0, m.1, q.0, q.1
        );
        let _ = writeln!(
            out,
            "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"0.9\" fill=\"#c03030\"/>",
            m.0, m.1
        );
    }
    // labels right of their circle; a label that would overlap an earlier one moves down
    let mut placed: Vec<(f64, f64, f64)> = Vec::new();
    let mut labels = String::new();
    let (mut right, mut bottom) = (w, h);
    for (p, name) in g.names.iter().enumerate() {
        let c = at(g.center[p]);
        let _ = writeln!(
            out,
            "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"2.5\" fill=\"#ffffff\" stroke=\"#000000\" stroke-width=\"0.4\"/>",
            c.0, c.1
        );
        let (x, len) = (c.0 + 3.2, 1.8 * name.chars().count() as f64);
        let mut y = c.1 - 1.0;
        while placed
            .iter()
            .any(|&(px, py, pl)| (py - y).abs() < 3.2 && x < px + pl && px < x + len)
        {
            y += 3.4;
        }
        placed.push((x, y, len));
        right = right.max(x + len + 3.0);
        bottom = bottom.max(y + 3.0);
        let _ = writeln!(
            labels,
            "<text x=\"{x:.2}\" y=\"{y:.2}\" font-family=\"sans-serif\" font-size=\"3\">{}</text>",
            escape(name)
        );
    }
    out.push_str(&labels);
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{right:.2}mm\" height=\"{bottom:.2}mm\" viewBox=\"0 0 {right:.2} {bottom:.2}\">\n"
    );
    svg.push_str(&out);
    let mut out = svg;
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::kinds::layout::tests::boxes;

    fn close(a: V3, b: V3, tol: f64) -> bool {
        dist2(a, b).sqrt() <= tol
    }

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = ([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        assert!(close(
            closest_on_triangle([0.2, 0.2, 5.0], a, b, c),
            [0.2, 0.2, 0.0],
            1e-12
        ));
        assert_eq!(closest_on_triangle([-1.0, -1.0, 0.0], a, b, c), a);
        assert!(close(
            closest_on_triangle([0.5, -2.0, 1.0], a, b, c),
            [0.5, 0.0, 0.0],
            1e-12
        ));
        let p = closest_on_triangle([1.0, 1.0, 0.0], a, b, c);
        assert!(close(p, [0.5, 0.5, 0.0], 1e-12));
    }

    #[test]
    fn touching_boxes_meet_at_the_shared_face() {
        // a 2x2x1 box under a 1x1x1 box standing off-centre on it: contact is the 1x1 square
        let m = boxes(&[
            ("base", [0.0, 0.0, 0.0], [2.0, 2.0, 1.0]),
            ("top", [1.0, 0.5, 1.0], [2.0, 1.5, 2.0]),
        ]);
        let g = part_graph(&m, 0.005).unwrap();
        assert_eq!(g.edges.len(), 1);
        let (i, j, a, area) = g.edges[0];
        assert_eq!((i, j), (0, 1));
        assert!(close(a, [1.5, 1.0, 1.0], 0.03), "{a:?}");
        assert!((area - 1.0).abs() < 0.1, "{area}");
        // one connection each: centres are the surface centroids
        assert!(close(g.center[1], [1.5, 1.0, 1.5], 1e-9), "{:?}", g.center[1]);
        assert!(close(g.center[0], [1.0, 1.0, 0.5], 1e-9));
    }

    #[test]
    fn separated_boxes_have_no_edge() {
        let m = boxes(&[
            ("a", [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
            ("b", [1.1, 0.0, 0.0], [2.0, 1.0, 1.0]),
        ]);
        let g = part_graph(&m, 0.005).unwrap();
        assert!(g.edges.is_empty());
        // a larger tolerance (5% of the diagonal, 0.11) bridges the 0.1 gap
        let g = part_graph(&m, 0.05).unwrap();
        assert_eq!(g.edges.len(), 1);
        assert!(close(g.edges[0].2, [1.05, 0.5, 0.5], 0.05), "{:?}", g.edges[0].2);
    }

    #[test]
    fn centre_is_mean_of_connections() {
        // a bar with a box at each end: the bar's centre is the mean of its two contacts
        let m = boxes(&[
            ("bar", [0.0, 0.0, 0.0], [4.0, 1.0, 1.0]),
            ("left", [0.0, 0.0, 1.0], [1.0, 1.0, 2.0]),
            ("right", [2.0, 0.0, 1.0], [4.0, 1.0, 3.0]),
        ]);
        let g = part_graph(&m, 0.002).unwrap();
        assert_eq!(
            g.edges.iter().map(|e| (e.0, e.1)).collect::<Vec<_>>(),
            [(0, 1), (0, 2)]
        );
        let want = [(0.5 + 3.0) / 2.0, 0.5, 1.0];
        assert!(close(g.center[0], want, 0.03), "{:?}", g.center[0]);
        let svg = picture(&m, &g);
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert!(svg.contains(">right</text>"));
    }
}

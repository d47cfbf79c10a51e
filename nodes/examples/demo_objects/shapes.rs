//! Shapes for the demo and study objects: named parts as welded, outward-wound triangle meshes,
//! and the primitives they are built from (boxes, surfaces of revolution, swept tubes).

use std::collections::HashMap;
use std::f64::consts::PI;

pub type P = [f64; 3];

pub fn add(a: P, b: P) -> P {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
pub fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub fn mul(s: f64, a: P) -> P {
    [s * a[0], s * a[1], s * a[2]]
}
pub fn dot(a: P, b: P) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub fn cross(a: P, b: P) -> P {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub fn unit(a: P) -> P {
    mul(1.0 / dot(a, a).sqrt(), a)
}

/// Coordinates are kept as integers of 1e-4 cm: equal points weld, output is exact.
pub const QUANTUM: f64 = 1e4;

/// One named part: welded vertices and triangles (counter-clockwise seen from outside).
#[derive(Clone)]
pub struct Part {
    pub name: String,
    pub vertices: Vec<[i64; 3]>,
    index: HashMap<[i64; 3], u32>,
    pub triangles: Vec<[u32; 3]>,
}

impl Part {
    pub fn new(name: &str) -> Part {
        Part {
            name: name.to_string(),
            vertices: Vec::new(),
            index: HashMap::new(),
            triangles: Vec::new(),
        }
    }

    pub fn vertex(&mut self, p: P) -> u32 {
        let q = p.map(|x| (x * QUANTUM).round() as i64);
        let next = self.vertices.len() as u32;
        *self.index.entry(q).or_insert_with(|| {
            self.vertices.push(q);
            next
        })
    }

    /// A triangle; dropped when two corners weld (the poles of revolved profiles).
    pub fn tri(&mut self, a: P, b: P, c: P) {
        let t = [self.vertex(a), self.vertex(b), self.vertex(c)];
        if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
            self.triangles.push(t);
        }
    }

    pub fn quad(&mut self, a: P, b: P, c: P, d: P) {
        self.tri(a, b, c);
        self.tri(a, c, d);
    }

    /// Quads between consecutive rows of a grid whose rows are closed rings; the outside is
    /// on the side of (along the ring) x (along the rows).
    pub fn rings(&mut self, rows: &[Vec<P>]) {
        for w in rows.windows(2) {
            let n = w[0].len();
            for j in 0..n {
                let k = (j + 1) % n;
                self.quad(w[0][j], w[0][k], w[1][k], w[1][j]);
            }
        }
    }

    /// Moves the part rigidly: `f` must be a rotation plus translation (keeps the winding).
    pub fn moved(&self, name: &str, f: impl Fn(P) -> P) -> Part {
        let mut out = Part::new(name);
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| f(self.vertices[i as usize].map(|q| q as f64 / QUANTUM)));
            out.tri(a, b, c);
        }
        out
    }

    /// Adds all of `other`'s triangles (a second component of the same part).
    pub fn absorb(&mut self, other: &Part) {
        for t in &other.triangles {
            let [a, b, c] = t.map(|i| other.vertices[i as usize].map(|q| q as f64 / QUANTUM));
            self.tri(a, b, c);
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }
}

/// An axis-aligned box from `lo` to `hi`, each face cut into cells no longer than `cell`.
pub fn cuboid(part: &mut Part, lo: P, hi: P, cell: f64) {
    let n = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / cell).ceil() as usize).max(1));
    let at = |a: usize, i: usize| lo[a] + (hi[a] - lo[a]) * (i as f64 / n[a] as f64);
    // each face: the fixed axis and its side, then axes (u, v) with u x v the outward normal
    for (fixed, high, u, v) in [
        (2, false, 1, 0),
        (2, true, 0, 1),
        (1, false, 0, 2),
        (1, true, 2, 0),
        (0, false, 2, 1),
        (0, true, 1, 2),
    ] {
        let f = if high { hi[fixed] } else { lo[fixed] };
        let point = |i: usize, j: usize| {
            let mut p = [0.0; 3];
            p[fixed] = f;
            p[u] = at(u, i);
            p[v] = at(v, j);
            p
        };
        for i in 0..n[u] {
            for j in 0..n[v] {
                part.quad(point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1));
            }
        }
    }
}

/// Splits each segment of a polyline into pieces no longer than `step`.
pub fn refine(points: &[[f64; 2]], step: f64) -> Vec<[f64; 2]> {
    let mut out = vec![points[0]];
    for w in points.windows(2) {
        let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
        let n = ((d / step).ceil() as usize).max(1);
        for k in 1..=n {
            let t = k as f64 / n as f64;
            out.push([
                w[0][0] + t * (w[1][0] - w[0][0]),
                w[0][1] + t * (w[1][1] - w[0][1]),
            ]);
        }
    }
    out
}

/// A surface of revolution: `profile` is (radius, height along `axis`) from a point on the
/// axis to another point on the axis, outside on the left of the profile's direction in the
/// (radius, height) plane (for a solid: bottom centre, outwards, up, back to the top centre).
pub fn revolve(part: &mut Part, origin: P, axis: P, reference: P, profile: &[[f64; 2]], segments: usize) {
    let w = unit(axis);
    let u = unit(sub(reference, mul(dot(reference, w), w)));
    let v = cross(w, u);
    let rows: Vec<Vec<P>> = profile
        .iter()
        .map(|&[r, h]| {
            (0..segments)
                .map(|j| {
                    let phi = 2.0 * PI * j as f64 / segments as f64;
                    add(
                        add(origin, mul(h, w)),
                        add(mul(r * phi.cos(), u), mul(r * phi.sin(), v)),
                    )
                })
                .collect()
        })
        .collect();
    part.rings(&rows);
}

/// A closed cylinder of radius `r` from `a` to `b`.
pub fn cylinder(part: &mut Part, a: P, b: P, r: f64, segments: usize, step: f64) {
    let axis = sub(b, a);
    let len = dot(axis, axis).sqrt();
    let reference = if axis[2].abs() < 0.9 * len {
        [0.0, 0.0, 1.0]
    } else {
        [1.0, 0.0, 0.0]
    };
    let profile = refine(&[[0.0, 0.0], [r, 0.0], [r, len], [0.0, len]], step);
    revolve(part, a, axis, reference, &profile, segments);
}

/// A UV sphere.
pub fn sphere(part: &mut Part, center: P, r: f64, segments: usize) {
    let rings = segments / 2;
    let profile: Vec<[f64; 2]> = (0..=rings)
        .map(|i| {
            let t = PI * i as f64 / rings as f64;
            [r * t.sin(), -r * t.cos()]
        })
        .collect();
    revolve(part, center, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], &profile, segments);
}

/// A path point with its unit tangent.
pub type Station = (P, P);

/// A straight piece from `a` to `b` in pieces no longer than `step` (without `a`).
pub fn line(a: P, b: P, step: f64) -> Vec<Station> {
    let d = sub(b, a);
    let n = ((dot(d, d).sqrt() / step).ceil() as usize).max(1);
    let t = unit(d);
    (1..=n)
        .map(|k| (add(a, mul(k as f64 / n as f64, d)), t))
        .collect()
}

/// An arc around `center` in the plane of unit vectors (e1, e2), angles `from` to `to`
/// (radians, either direction), in `n` pieces (with both ends).
pub fn arc(center: P, e1: P, e2: P, radius: f64, from: f64, to: f64, n: usize) -> Vec<Station> {
    let sign = if to >= from { 1.0 } else { -1.0 };
    (0..=n)
        .map(|k| {
            let a = from + (to - from) * k as f64 / n as f64;
            let p = add(center, add(mul(radius * a.cos(), e1), mul(radius * a.sin(), e2)));
            let t = mul(sign, add(mul(-a.sin(), e1), mul(a.cos(), e2)));
            (p, t)
        })
        .collect()
}

/// A tube swept along `path` with the counter-clockwise cross-section `section` (in the
/// (normal, binormal) plane, star-shaped around its origin), closed by flat caps. `normal`
/// starts the parallel-transported frame (it is made orthogonal to the first tangent).
pub fn sweep(part: &mut Part, path: &[Station], section: &[[f64; 2]], normal: P) {
    let mut n = unit(sub(normal, mul(dot(normal, path[0].1), path[0].1)));
    let mut rows = Vec::with_capacity(path.len());
    for &(p, t) in path {
        n = unit(sub(n, mul(dot(n, t), t)));
        let b = cross(t, n);
        rows.push(
            section
                .iter()
                .map(|&[x, y]| add(p, add(mul(x, n), mul(y, b))))
                .collect::<Vec<_>>(),
        );
    }
    part.rings(&rows);
    let (first, last) = (&rows[0], &rows[rows.len() - 1]);
    let (c0, c1) = (path[0].0, path[path.len() - 1].0);
    let m = section.len();
    for j in 0..m {
        let k = (j + 1) % m;
        part.tri(c0, first[k], first[j]);
        part.tri(c1, last[j], last[k]);
    }
}

pub fn circle(r: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|j| {
            let a = 2.0 * PI * j as f64 / n as f64;
            [r * a.cos(), r * a.sin()]
        })
        .collect()
}

/// A rectangle `w` x `h` with corners rounded by `r`, counter-clockwise.
pub fn rounded_rect(w: f64, h: f64, r: f64, per_corner: usize) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    for (k, (cx, cy)) in [
        (w / 2.0 - r, h / 2.0 - r),
        (-w / 2.0 + r, h / 2.0 - r),
        (-w / 2.0 + r, -h / 2.0 + r),
        (w / 2.0 - r, -h / 2.0 + r),
    ]
    .into_iter()
    .enumerate()
    {
        for i in 0..=per_corner {
            let a = PI / 2.0 * (k as f64 + i as f64 / per_corner as f64);
            out.push([cx + r * a.cos(), cy + r * a.sin()]);
        }
    }
    out
}

/// A headband: a flat strap bent in a half circle of radius `rb` over the origin (in the
/// x-z plane), with straight 2 cm ends hanging down, the arc in `pieces` pieces.
pub fn headband(rb: f64, pieces: usize) -> Part {
    let mut band = Part::new("headband");
    let mut path = vec![([-rb, 0.0, -2.0], [0.0, 0.0, 1.0])];
    path.extend(line([-rb, 0.0, -2.0], [-rb, 0.0, 0.0], 0.5));
    path.extend(
        arc([0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], rb, PI, 0.0, pieces)
            .into_iter()
            .skip(1),
    );
    path.extend(line([rb, 0.0, 0.0], [rb, 0.0, -2.0], 0.5));
    sweep(
        &mut band,
        &path,
        &rounded_rect(0.8, 3.0, 0.3, 3),
        [-1.0, 0.0, 0.0],
    );
    band
}

/// A faucet's base: a plate and a column of radius `rc` up to 13 cm, `segments` around.
pub fn faucet_base(rc: f64, segments: usize) -> Part {
    let mut base = Part::new("base");
    let profile = refine(
        &[
            [0.0, 0.0],
            [4.0, 0.0],
            [4.0, 0.8],
            [3.6, 1.2],
            [rc, 1.4],
            [rc, 13.0],
            [0.0, 13.0],
        ],
        1.0,
    );
    revolve(
        &mut base,
        [0.0; 3],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        &profile,
        segments,
    );
    base
}

/// A gooseneck spout on a faucet column's top (13 cm): up, a half circle towards +x in
/// `pieces` pieces, down; a tube of radius 0.9 with `segments` around.
pub fn gooseneck_spout(pieces: usize, segments: usize) -> Part {
    let mut spout = Part::new("spout");
    let mut path = vec![([0.0, 0.0, 13.0], [0.0, 0.0, 1.0])];
    path.extend(line([0.0, 0.0, 13.0], [0.0, 0.0, 16.0], 0.5));
    path.extend(
        arc(
            [4.5, 0.0, 16.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            4.5,
            PI,
            0.0,
            pieces,
        )
        .into_iter()
        .skip(1),
    );
    path.extend(line([9.0, 0.0, 16.0], [9.0, 0.0, 14.5], 0.5));
    sweep(&mut spout, &path, &circle(0.9, segments), [1.0, 0.0, 0.0]);
    spout
}

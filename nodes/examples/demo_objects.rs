//! Generates stylfab's demo objects for the tactile recipes: everyday objects built from named
//! primitive parts (boxes, surfaces of revolution, swept tubes), written as Wavefront OBJ with
//! one `o <part>` per part, y up (load-mesh's default `up = "y"` turns them z up), centimetres.
//!
//! `cargo run -p stylfab-nodes --example demo_objects -- recipes/objects` writes the committed
//! files; `tests/demo_objects.rs` regenerates them and compares bytes. Every part is a closed,
//! consistently wound (outward) triangle mesh; touching parts share contact surfaces, so the
//! `parts` node finds their graph. Coordinates are rounded to 1e-4 cm and printed with four
//! decimals, so the output is the same on every machine. [`chess_set`] is a larger object
//! (a board and 19 pieces, about 50k faces) built only by the benchmark and the tests.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::fmt::Write;

type P = [f64; 3];

fn add(a: P, b: P) -> P {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn mul(s: f64, a: P) -> P {
    [s * a[0], s * a[1], s * a[2]]
}
fn dot(a: P, b: P) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: P, b: P) -> P {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: P) -> P {
    mul(1.0 / dot(a, a).sqrt(), a)
}

/// Coordinates are kept as integers of 1e-4 cm: equal points weld, output is exact.
const QUANTUM: f64 = 1e4;

/// One named part: welded vertices and triangles (counter-clockwise seen from outside).
pub struct Part {
    pub name: String,
    vertices: Vec<[i64; 3]>,
    index: HashMap<[i64; 3], u32>,
    triangles: Vec<[u32; 3]>,
}

impl Part {
    fn new(name: &str) -> Part {
        Part {
            name: name.to_string(),
            vertices: Vec::new(),
            index: HashMap::new(),
            triangles: Vec::new(),
        }
    }

    fn vertex(&mut self, p: P) -> u32 {
        let q = p.map(|x| (x * QUANTUM).round() as i64);
        let next = self.vertices.len() as u32;
        *self.index.entry(q).or_insert_with(|| {
            self.vertices.push(q);
            next
        })
    }

    /// A triangle; dropped when two corners weld (the poles of revolved profiles).
    fn tri(&mut self, a: P, b: P, c: P) {
        let t = [self.vertex(a), self.vertex(b), self.vertex(c)];
        if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
            self.triangles.push(t);
        }
    }

    fn quad(&mut self, a: P, b: P, c: P, d: P) {
        self.tri(a, b, c);
        self.tri(a, c, d);
    }

    /// Quads between consecutive rows of a grid whose rows are closed rings; the outside is
    /// on the side of (along the ring) x (along the rows).
    fn rings(&mut self, rows: &[Vec<P>]) {
        for w in rows.windows(2) {
            let n = w[0].len();
            for j in 0..n {
                let k = (j + 1) % n;
                self.quad(w[0][j], w[0][k], w[1][k], w[1][j]);
            }
        }
    }

    /// Moves the part rigidly: `f` must be a rotation plus translation (keeps the winding).
    fn moved(&self, name: &str, f: impl Fn(P) -> P) -> Part {
        let mut out = Part::new(name);
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| f(self.vertices[i as usize].map(|q| q as f64 / QUANTUM)));
            out.tri(a, b, c);
        }
        out
    }

    /// Adds all of `other`'s triangles (a second component of the same part).
    fn absorb(&mut self, other: &Part) {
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
fn cuboid(part: &mut Part, lo: P, hi: P, cell: f64) {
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
fn refine(points: &[[f64; 2]], step: f64) -> Vec<[f64; 2]> {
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
fn revolve(part: &mut Part, origin: P, axis: P, reference: P, profile: &[[f64; 2]], segments: usize) {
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
fn cylinder(part: &mut Part, a: P, b: P, r: f64, segments: usize, step: f64) {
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
fn sphere(part: &mut Part, center: P, r: f64, segments: usize) {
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
type Station = (P, P);

/// A straight piece from `a` to `b` in pieces no longer than `step` (without `a`).
fn line(a: P, b: P, step: f64) -> Vec<Station> {
    let d = sub(b, a);
    let n = ((dot(d, d).sqrt() / step).ceil() as usize).max(1);
    let t = unit(d);
    (1..=n)
        .map(|k| (add(a, mul(k as f64 / n as f64, d)), t))
        .collect()
}

/// An arc around `center` in the plane of unit vectors (e1, e2), angles `from` to `to`
/// (radians, either direction), in `n` pieces (with both ends).
fn arc(center: P, e1: P, e2: P, radius: f64, from: f64, to: f64, n: usize) -> Vec<Station> {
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
fn sweep(part: &mut Part, path: &[Station], section: &[[f64; 2]], normal: P) {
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

fn circle(r: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|j| {
            let a = 2.0 * PI * j as f64 / n as f64;
            [r * a.cos(), r * a.sin()]
        })
        .collect()
}

/// A rectangle `w` x `h` with corners rounded by `r`, counter-clockwise.
fn rounded_rect(w: f64, h: f64, r: f64, per_corner: usize) -> Vec<[f64; 2]> {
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

/// Chair: seat and back boxes, four round legs under the seat's corners.
fn chair() -> Vec<Part> {
    let mut seat = Part::new("seat");
    cuboid(&mut seat, [-22.0, -22.0, 43.0], [22.0, 22.0, 47.0], 4.0);
    let mut back = Part::new("back");
    cuboid(&mut back, [-22.0, 19.0, 47.0], [22.0, 22.0, 85.0], 4.0);
    let mut parts = vec![seat, back];
    for (k, (x, y)) in [(-18.5, -18.5), (18.5, -18.5), (18.5, 18.5), (-18.5, 18.5)]
        .into_iter()
        .enumerate()
    {
        let mut leg = Part::new(&format!("leg-{}", k + 1));
        cylinder(&mut leg, [x, y, 0.0], [x, y, 43.0], 1.8, 20, 4.0);
        parts.push(leg);
    }
    parts
}

/// Table: a top and ONE part "legs" made of four separate tapered legs (load-mesh's `split`
/// turns it into legs-1..legs-4).
fn table() -> Vec<Part> {
    let mut top = Part::new("top");
    cuboid(&mut top, [-60.0, -40.0, 72.0], [60.0, 40.0, 75.0], 8.0);
    let mut legs = Part::new("legs");
    for (x, y) in [(-54.0, -34.0), (54.0, -34.0), (54.0, 34.0), (-54.0, 34.0)] {
        let mut leg = Part::new("leg");
        let profile = refine(&[[0.0, 0.0], [1.8, 0.0], [2.6, 72.0], [0.0, 72.0]], 6.0);
        revolve(
            &mut leg,
            [x, y, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            &profile,
            16,
        );
        legs.absorb(&leg);
    }
    vec![top, legs]
}

/// Mug: a cylinder shell with a floor, and a C-shaped tube handle whose ends meet its wall.
fn mug() -> Vec<Part> {
    let (r, h, wall) = (4.0, 10.0, 0.4);
    let mut body = Part::new("body");
    let profile = refine(
        &[
            [0.0, 0.0],
            [r, 0.0],
            [r, h],
            [r - wall, h],
            [r - wall, 0.6],
            [0.0, 0.6],
        ],
        1.0,
    );
    revolve(
        &mut body,
        [0.0; 3],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        &profile,
        48,
    );
    let mut handle = Part::new("handle");
    let x0 = r - 0.05; // just inside the wall: the end caps lie on the body's outer surface
    let mut path = vec![([x0, 0.0, 7.5], [1.0, 0.0, 0.0])];
    path.extend(line([x0, 0.0, 7.5], [r + 1.0, 0.0, 7.5], 0.5));
    path.extend(
        arc(
            [r + 1.0, 0.0, 5.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            2.5,
            PI / 2.0,
            -PI / 2.0,
            24,
        )
        .into_iter()
        .skip(1),
    );
    path.extend(line([r + 1.0, 0.0, 2.5], [x0, 0.0, 2.5], 0.5));
    sweep(&mut handle, &path, &circle(0.55, 16), [0.0, 0.0, 1.0]);
    vec![body, handle]
}

/// Headphones: a bent headband over two yokes, each holding an earpiece; the left earpiece
/// and yoke are the right ones turned 180 degrees about the vertical axis (same shape up to
/// a rigid motion).
fn headphones() -> Vec<Part> {
    let rb = 8.5;
    let mut band = Part::new("headband");
    let mut path = vec![([-rb, 0.0, -2.0], [0.0, 0.0, 1.0])];
    path.extend(line([-rb, 0.0, -2.0], [-rb, 0.0, 0.0], 0.5));
    path.extend(
        arc([0.0; 3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], rb, PI, 0.0, 48)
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
    // right earpiece: cup, band and cushion revolved about -x, back face at x = rb + 1.5
    let (centre_z, re) = (-7.0, 3.6);
    let mut ear = Part::new("earpiece-right");
    let profile = refine(
        &[
            [0.0, 0.0],
            [2.8, 0.0],
            [3.4, 0.3],
            [re, 0.8],
            [re, 2.2],
            [3.35, 2.45],
            [3.45, 2.85],
            [3.3, 3.3],
            [2.8, 3.45],
            [2.3, 3.3],
            [2.1, 2.95],
            [0.0, 2.95],
        ],
        0.6,
    );
    revolve(
        &mut ear,
        [rb + 1.5, 0.0, centre_z],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        &profile,
        40,
    );
    // right yoke: from the band's end down to the earpiece's rim (its cap's rim on the rim)
    let ry = 0.6;
    let mut yoke = Part::new("yoke-right");
    let bottom = centre_z + (re * re - ry * ry).sqrt();
    cylinder(&mut yoke, [rb, 0.0, bottom], [rb, 0.0, -2.0], ry, 16, 0.5);
    let turn = |p: P| [-p[0], -p[1], p[2]];
    let ear_left = ear.moved("earpiece-left", turn);
    let yoke_left = yoke.moved("yoke-left", turn);
    vec![band, yoke_left, yoke, ear_left, ear]
}

/// Faucet: a base (plate and column), a gooseneck spout tube on the column's top, a lever
/// handle on its side.
fn faucet() -> Vec<Part> {
    let rc = 1.8;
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
        40,
    );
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
            36,
        )
        .into_iter()
        .skip(1),
    );
    path.extend(line([9.0, 0.0, 16.0], [9.0, 0.0, 14.5], 0.5));
    sweep(&mut spout, &path, &circle(0.9, 20), [1.0, 0.0, 0.0]);
    let mut handle = Part::new("handle");
    let rh = 0.7;
    let x0 = -rc + 0.08; // the lever's base disk lies within 0.08 of the column's surface
    let profile = refine(
        &[
            [0.0, 0.0],
            [rh, 0.0],
            [rh, 1.2],
            [0.45, 1.8],
            [0.4, 5.5],
            [0.55, 5.8],
            [0.6, 6.2],
            [0.5, 6.6],
            [0.0, 6.8],
        ],
        0.6,
    );
    revolve(
        &mut handle,
        [x0, 0.0, 9.0],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        &profile,
        20,
    );
    vec![base, spout, handle]
}

/// Desk lamp: a base, three ball joints, lower and upper arm tubes between them, and a conical
/// shade hanging from the last joint.
fn desk_lamp() -> Vec<Part> {
    let (rs, ra) = (1.1, 0.45);
    let mut base = Part::new("base");
    let profile = refine(&[[0.0, 0.0], [7.0, 0.0], [7.0, 1.2], [6.5, 1.6], [0.0, 1.6]], 1.5);
    revolve(
        &mut base,
        [0.0; 3],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        &profile,
        48,
    );
    let j1 = [0.0, 0.0, 1.6 + rs - 0.15];
    let a1 = 20f64.to_radians();
    let j2 = add(j1, mul(18.0, [a1.sin(), 0.0, a1.cos()]));
    let a2 = 15f64.to_radians();
    let j3 = add(j2, mul(16.0, [a2.cos(), 0.0, a2.sin()]));
    let mut parts = vec![base];
    // an arm tube's end caps sit where their rims meet the joint spheres
    let inset = (rs * rs - ra * ra).sqrt();
    let arm = |name: &str, a: P, b: P| {
        let d = unit(sub(b, a));
        let (s, e) = (add(a, mul(inset, d)), sub(b, mul(inset, d)));
        let mut p = Part::new(name);
        let mut path = vec![(s, d)];
        path.extend(line(s, e, 1.5));
        sweep(&mut p, &path, &circle(ra, 16), [0.0, 1.0, 0.0]);
        p
    };
    for (k, j) in [j1, j2, j3].into_iter().enumerate() {
        let mut joint = Part::new(&format!("joint-{}", k + 1));
        sphere(&mut joint, j, rs, 20);
        parts.push(joint);
    }
    parts.insert(2, arm("lower-arm", j1, j2));
    parts.insert(4, arm("upper-arm", j2, j3));
    let a3 = 30f64.to_radians();
    let down = [a3.sin(), 0.0, -a3.cos()];
    let rn = 0.5;
    let top = add(j3, mul((rs * rs - rn * rn).sqrt(), down));
    let mut shade = Part::new("shade");
    let profile = refine(
        &[
            [0.0, 0.0],
            [rn, 0.0],
            [rn, 0.8],
            [1.5, 1.3],
            [4.5, 5.5],
            [4.3, 5.5],
            [1.35, 1.55],
            [0.0, 1.55],
        ],
        0.8,
    );
    revolve(&mut shade, top, down, [0.0, 1.0, 0.0], &profile, 40);
    parts.push(shade);
    parts
}

/// Profiles (radius, height) of chess-like pieces, in units of a 1 cm base radius.
fn piece_profile(kind: &str) -> Vec<[f64; 2]> {
    let base = [
        [0.0, 0.0],
        [1.6, 0.0],
        [1.6, 0.35],
        [1.35, 0.6],
        [1.35, 0.8],
        [1.0, 1.1],
    ];
    let mut p: Vec<[f64; 2]> = base.to_vec();
    let ball = |p: &mut Vec<[f64; 2]>, z: f64, r: f64, from_deg: f64| {
        for k in 0..=8 {
            let a = (from_deg + (90.0 - from_deg) * k as f64 / 8.0).to_radians();
            p.push([r * a.cos(), z + r * a.sin()]);
        }
    };
    match kind {
        "pawn" => {
            p.extend([[0.7, 2.4], [1.1, 2.6], [1.1, 2.8], [0.6, 3.0]]);
            ball(&mut p, 3.6, 0.8, -45.0);
        }
        "rook" => p.extend([
            [0.95, 3.6],
            [1.3, 3.8],
            [1.3, 4.8],
            [1.0, 4.8],
            [1.0, 4.4],
            [0.0, 4.4],
        ]),
        "knight" => {
            p.extend([[0.8, 2.8], [1.2, 3.0], [1.0, 3.6], [1.1, 4.4], [0.6, 5.0]]);
            ball(&mut p, 5.0, 0.5, 0.0);
        }
        "bishop" => {
            p.extend([
                [0.65, 3.4],
                [1.05, 3.6],
                [1.05, 3.8],
                [0.6, 4.0],
                [0.9, 4.8],
                [0.5, 5.6],
            ]);
            ball(&mut p, 5.85, 0.3, -30.0);
        }
        "queen" => {
            p.extend([
                [0.7, 4.2],
                [1.15, 4.4],
                [1.15, 4.6],
                [0.7, 4.8],
                [1.2, 5.8],
                [0.8, 6.0],
            ]);
            ball(&mut p, 6.3, 0.4, -40.0);
        }
        _ => {
            // king
            p.extend([
                [0.75, 4.5],
                [1.2, 4.7],
                [1.2, 4.9],
                [0.75, 5.1],
                [1.1, 6.2],
                [0.5, 6.4],
            ]);
            p.extend([[0.5, 7.0], [0.25, 7.0], [0.25, 7.6], [0.0, 7.6]]);
        }
    }
    p
}

/// A board with 19 chess-like pieces standing on distinct squares (20 parts, about 50k
/// faces): the benchmark object. Not committed; built in memory by the bench and tests.
pub fn chess_set() -> Vec<Part> {
    let sq = 5.0;
    let mut board = Part::new("board");
    cuboid(
        &mut board,
        [-4.0 * sq, -4.0 * sq, -2.0],
        [4.0 * sq, 4.0 * sq, 0.0],
        1.25,
    );
    let mut parts = vec![board];
    let setup: [(&str, usize, usize); 19] = [
        ("rook", 0, 0),
        ("knight", 1, 0),
        ("bishop", 2, 0),
        ("queen", 3, 0),
        ("king", 4, 0),
        ("bishop", 5, 0),
        ("knight", 6, 0),
        ("rook", 7, 0),
        ("pawn", 0, 1),
        ("pawn", 2, 1),
        ("pawn", 3, 3),
        ("pawn", 4, 3),
        ("pawn", 7, 1),
        ("rook", 0, 7),
        ("queen", 3, 7),
        ("king", 4, 7),
        ("pawn", 3, 6),
        ("pawn", 4, 4),
        ("knight", 5, 5),
    ];
    let mut count: HashMap<&str, usize> = HashMap::new();
    for (kind, col, row) in setup {
        let n = count.entry(kind).or_insert(0);
        *n += 1;
        let mut piece = Part::new(&format!("{kind}-{n}"));
        let profile: Vec<[f64; 2]> = refine(&piece_profile(kind), 0.6)
            .into_iter()
            .map(|[r, h]| [1.1 * r, 1.1 * h])
            .collect();
        let (x, y) = ((col as f64 - 3.5) * sq, (row as f64 - 3.5) * sq);
        revolve(
            &mut piece,
            [x, y, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            &profile,
            56,
        );
        parts.push(piece);
    }
    parts
}

/// The committed demo objects: file stem and parts.
pub fn objects() -> Vec<(&'static str, Vec<Part>)> {
    vec![
        ("chair", chair()),
        ("table", table()),
        ("mug", mug()),
        ("headphones", headphones()),
        ("faucet", faucet()),
        ("desk-lamp", desk_lamp()),
    ]
}

fn coord(q: i64, out: &mut String) {
    let sign = if q < 0 { "-" } else { "" };
    let a = q.unsigned_abs();
    let _ = write!(out, "{sign}{}.{:04}", a / 10000, a % 10000);
}

/// The OBJ text of an object: one `o` per part, y up: a z-up point (x, y, z) is written as
/// (x, z, -y), which load-mesh's default y-up turn maps back.
pub fn obj_text(stem: &str, parts: &[Part]) -> String {
    let mut out = format!(
        "# stylfab demo object \"{stem}\": generated by nodes/examples/demo_objects.rs (ours, CC0);\n\
         # y up, centimetres, one `o` per part, closed outward-wound triangle meshes\n"
    );
    let mut base = 1usize;
    for part in parts {
        let _ = writeln!(out, "o {}", part.name);
        for v in &part.vertices {
            out.push_str("v ");
            coord(v[0], &mut out);
            out.push(' ');
            coord(v[2], &mut out);
            out.push(' ');
            coord(-v[1], &mut out);
            out.push('\n');
        }
        for t in &part.triangles {
            let _ = writeln!(
                out,
                "f {} {} {}",
                t[0] as usize + base,
                t[1] as usize + base,
                t[2] as usize + base
            );
        }
        base += part.vertices.len();
    }
    out
}

/// Writes every demo object as `<dir>/<stem>.obj`; returns the file names.
pub fn write_all(dir: &std::path::Path) -> std::io::Result<Vec<String>> {
    std::fs::create_dir_all(dir)?;
    let mut names = Vec::new();
    for (stem, parts) in objects() {
        let name = format!("{stem}.obj");
        std::fs::write(dir.join(&name), obj_text(stem, &parts))?;
        names.push(name);
    }
    Ok(names)
}

/// `demo_objects [DIR] [--benchmark]`: writes the demo objects into DIR (default
/// `recipes/objects`); `--benchmark` also writes the chess set as `chess-set.obj`.
#[allow(dead_code)]
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .cloned()
        .unwrap_or_else(|| "recipes/objects".into());
    let mut all = objects();
    if args.iter().any(|a| a == "--benchmark") {
        all.push(("chess-set", chess_set()));
    }
    let dir_path = std::path::Path::new(&dir);
    if let Err(e) = std::fs::create_dir_all(dir_path) {
        eprintln!("cannot create {dir}: {e}");
        std::process::exit(1);
    }
    for (stem, parts) in &all {
        let path = dir_path.join(format!("{stem}.obj"));
        let text = obj_text(stem, parts);
        if let Err(e) = std::fs::write(&path, &text) {
            eprintln!("cannot write {}: {e}", path.display());
            std::process::exit(1);
        }
        let faces: usize = parts.iter().map(Part::triangle_count).sum();
        println!(
            "{}: {} parts, {faces} triangles, {} bytes",
            path.display(),
            parts.len(),
            text.len()
        );
    }
}

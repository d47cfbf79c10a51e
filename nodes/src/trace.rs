//! Tracing binary masks into smooth closed outlines: the potrace algorithm of Selinger,
//! "Potrace: a polygon-based tracing algorithm" (2003), written from the paper.
//!
//! Pixel `(x, y)` of a mask covers the square `[x, x+1] x [y, y+1]` (x right, y down); the
//! outlines live on that lattice and are returned in the same pixel coordinates.
//!
//! 1. **Path decomposition** ([`paths`]): every boundary between true ("black") and false
//!    pixels is walked as a closed lattice path with black on its right, the turn policy
//!    deciding where two black pixels touch only at a corner. After each path its inside is
//!    inverted, so holes become black and are found in turn (their sign tells which is
//!    which). Paths enclosing at most `turdsize` px² are dropped: speckles and pinholes.
//! 2. **Optimal polygon**: a path `v_i..v_j` is *straight* when it uses at most three of the
//!    four directions and some line passes within L∞ distance ½ of every vertex (tested
//!    as: a ray from `v_i` passes within 1 of every vertex beyond `v_i`'s neighbours);
//!    `(i, j)` is a *possible segment* when `v_{i-1}..v_{j+1}` is straight. Of all polygons
//!    made of possible segments the one with the fewest segments is taken, ties broken by
//!    the least penalty (segment length times the standard deviation of the path's
//!    distances from it), by dynamic programming.
//! 3. **Vertex adjustment**: every polygon vertex moves to the point of the unit square
//!    around its lattice vertex that is closest (least squares) to the two least-squares
//!    lines of the adjacent path pieces. Vertices on the bitmap's border stay on it.
//! 4. **Smoothing and corners** ([`smooth`]): between the midpoints of consecutive polygon
//!    edges a cubic Bézier with control points on the edges; its parameter α is the one
//!    that makes the curve touch the unit square around the vertex, `α = 4/3 (1 - s/h)`
//!    (`h` the vertex's distance from the chord, `s` the square's half-extent across it);
//!    `α >= alphamax` keeps the vertex as a corner, otherwise α is clamped to [0.55, 1].
//!
//! The paper's optional curve optimisation (joining consecutive Béziers) is not done: the
//! outlines have one Bézier per polygon vertex. [`smooth`] can also offset the adjusted
//! polygon (each edge moved along its normal, new vertices where the moved edges meet),
//! which grows or shrinks the black region by a fraction of a pixel before smoothing: laser
//! spot compensation and thickening of details use it.

use ndarray::Array2;

/// A point in pixel coordinates (x right, y down).
pub type Point = [f64; 2];

/// How the path decomposition resolves two black pixels that touch only at a corner.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TurnPolicy {
    /// Join the black pixels (black is 8-connected).
    Black,
    /// Join the white pixels (black is 4-connected).
    White,
    Left,
    Right,
    /// Join the colour that is locally in the minority (potrace's default).
    Minority,
    /// Join the colour that is locally in the majority.
    Majority,
}

impl TurnPolicy {
    /// The policy of that name: `black`, `white`, `left`, `right`, `minority`, `majority`.
    pub fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "black" => TurnPolicy::Black,
            "white" => TurnPolicy::White,
            "left" => TurnPolicy::Left,
            "right" => TurnPolicy::Right,
            "minority" => TurnPolicy::Minority,
            "majority" => TurnPolicy::Majority,
            _ => return None,
        })
    }
}

/// One closed lattice path of the decomposition.
#[derive(Clone, Debug, PartialEq)]
pub struct LatticePath {
    /// Unit steps between lattice points; the path closes from the last back to the first.
    pub points: Vec<[i64; 2]>,
    /// Whether it bounds a hole (white inside black) rather than a black region.
    pub hole: bool,
    /// The enclosed area in px².
    pub area: i64,
}

/// An adjusted polygon: the outline before smoothing. Black is on the right of travel for
/// every polygon (outer boundaries run clockwise on screen, holes counter-clockwise).
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    pub points: Vec<Point>,
    pub hole: bool,
}

/// One piece of a smooth outline, from the end of the previous piece to `end`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// Two straight lines meeting at a sharp corner.
    Corner { vertex: Point, end: Point },
    /// A cubic Bézier.
    Curve { c1: Point, c2: Point, end: Point },
}

impl Segment {
    pub fn end(&self) -> Point {
        match *self {
            Segment::Corner { end, .. } | Segment::Curve { end, .. } => end,
        }
    }
}

/// A closed smooth outline: starts at `start`, the last segment ends there again.
#[derive(Clone, Debug, PartialEq)]
pub struct Outline {
    pub start: Point,
    pub segments: Vec<Segment>,
    pub hole: bool,
}

impl Outline {
    /// The outline with `f` applied to every point and control point.
    pub fn map(&self, f: impl Fn(Point) -> Point) -> Outline {
        Outline {
            start: f(self.start),
            segments: self
                .segments
                .iter()
                .map(|s| match *s {
                    Segment::Corner { vertex, end } => Segment::Corner {
                        vertex: f(vertex),
                        end: f(end),
                    },
                    Segment::Curve { c1, c2, end } => Segment::Curve {
                        c1: f(c1),
                        c2: f(c2),
                        end: f(end),
                    },
                })
                .collect(),
            hole: self.hole,
        }
    }

    /// The outline as a closed polyline whose points are within about `tolerance` of the
    /// curves (the first point is not repeated at the end).
    pub fn flatten(&self, tolerance: f64) -> Vec<Point> {
        let mut out = vec![self.start];
        let mut from = self.start;
        for s in &self.segments {
            match *s {
                Segment::Corner { vertex, end } => {
                    out.push(vertex);
                    out.push(end);
                }
                Segment::Curve { c1, c2, end } => {
                    // the second differences bound how far the chords stray from the curve
                    let dd = |a: Point, b: Point, c: Point| {
                        ((a[0] - 2.0 * b[0] + c[0]).powi(2) + (a[1] - 2.0 * b[1] + c[1]).powi(2)).sqrt()
                    };
                    let m = dd(from, c1, c2).max(dd(c1, c2, end));
                    let n = ((0.75 * m / tolerance.max(1e-9)).sqrt().ceil() as usize).clamp(1, 256);
                    for k in 1..=n {
                        out.push(bezier(from, c1, c2, end, k as f64 / n as f64));
                    }
                }
            }
            from = s.end();
        }
        out.pop(); // the closing point equals the start
        out
    }
}

/// The point at `t` of the cubic Bézier `p0, p1, p2, p3`.
pub fn bezier(p0: Point, p1: Point, p2: Point, p3: Point, t: f64) -> Point {
    let u = 1.0 - t;
    let (a, b, c, d) = (u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t);
    [
        a * p0[0] + b * p1[0] + c * p2[0] + d * p3[0],
        a * p0[1] + b * p1[1] + c * p2[1] + d * p3[1],
    ]
}

/// The signed area of a closed polyline (positive when clockwise on screen, y down).
pub fn polyline_area(points: &[Point]) -> f64 {
    let n = points.len();
    (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        / 2.0
}

/// What [`trace`] needs besides the mask.
#[derive(Clone, Copy, Debug)]
pub struct TraceOptions {
    /// Paths enclosing at most this many px² are dropped (potrace's turdsize).
    pub turdsize: f64,
    pub turnpolicy: TurnPolicy,
    /// The corner threshold: 0 makes every vertex a corner, 4/3 none.
    pub alphamax: f64,
}

impl Default for TraceOptions {
    fn default() -> Self {
        TraceOptions {
            turdsize: 2.0,
            turnpolicy: TurnPolicy::Minority,
            alphamax: 1.0,
        }
    }
}

/// The smooth outlines of the true pixels of `mask`: outer boundaries and holes, in pixel
/// coordinates. Filled with the non-zero or the even-odd rule they give the same region.
pub fn trace(mask: &Array2<bool>, opts: &TraceOptions) -> Vec<Outline> {
    smooth(&polygons(mask, opts), 0.0, &Frozen::NONE, opts.alphamax)
}

/// The adjusted polygons of the true pixels of `mask` (steps 1 to 3).
pub fn polygons(mask: &Array2<bool>, opts: &TraceOptions) -> Vec<Polygon> {
    let (h, w) = mask.dim();
    paths(mask, opts.turnpolicy, opts.turdsize)
        .iter()
        .map(|p| {
            let idx = optimal_polygon(&p.points);
            let mut points = adjust_vertices(&p.points, &idx, w as i64, h as i64);
            if p.hole {
                // traced with the hole on the right: turn round so black is on the right
                points.reverse();
            }
            Polygon { points, hole: p.hole }
        })
        .collect()
}

/// The exact boundaries of the true pixels of `mask` (step 1 only): every corner where the
/// lattice path turns, so the polygons filled at pixel centres give back `mask` pixel for
/// pixel (less the paths `turdsize` drops). No straight run is fitted across a staircase,
/// so no line loses width and no gap narrows; the price is more vertices on slanted edges.
pub fn pixel_polygons(mask: &Array2<bool>, opts: &TraceOptions) -> Vec<Polygon> {
    paths(mask, opts.turnpolicy, opts.turdsize)
        .iter()
        .map(|p| {
            let n = p.points.len();
            let mut points: Vec<Point> = (0..n)
                .filter(|&i| {
                    let (a, b, c) = (p.points[(i + n - 1) % n], p.points[i], p.points[(i + 1) % n]);
                    (b[0] - a[0], b[1] - a[1]) != (c[0] - b[0], c[1] - b[1])
                })
                .map(|i| [p.points[i][0] as f64, p.points[i][1] as f64])
                .collect();
            if p.hole {
                points.reverse();
            }
            Polygon { points, hole: p.hole }
        })
        .collect()
}

/// Which lines `x = left`, `y = top`, `x = right`, `y = bottom` (pixel coordinates) an
/// offset leaves in place: polygon edges lying on them are not moved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frozen {
    pub left: Option<f64>,
    pub top: Option<f64>,
    pub right: Option<f64>,
    pub bottom: Option<f64>,
}

impl Frozen {
    pub const NONE: Frozen = Frozen {
        left: None,
        top: None,
        right: None,
        bottom: None,
    };

    fn holds(&self, a: Point, b: Point) -> bool {
        let on = |line: Option<f64>, u: f64, v: f64| line.is_some_and(|l| u == l && v == l);
        on(self.left, a[0], b[0])
            || on(self.right, a[0], b[0])
            || on(self.top, a[1], b[1])
            || on(self.bottom, a[1], b[1])
    }
}

/// Step 4: smooth outlines of adjusted polygons, after growing the black region by
/// `offset` px (negative shrinks it) except along `frozen` lines.
pub fn smooth(polygons: &[Polygon], offset: f64, frozen: &Frozen, alphamax: f64) -> Vec<Outline> {
    polygons
        .iter()
        .map(|p| {
            let points = if offset == 0.0 {
                p.points.clone()
            } else {
                offset_polygon(&p.points, offset, frozen)
            };
            smooth_polygon(&points, alphamax, p.hole)
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// 1. Path decomposition

/// The closed boundary paths of the true pixels of `mask`, outer boundaries and holes, in
/// the order they are found (raster order of their top-left pixel).
pub fn paths(mask: &Array2<bool>, policy: TurnPolicy, turdsize: f64) -> Vec<LatticePath> {
    let (h, w) = mask.dim();
    let mut bits: Vec<u8> = mask.iter().map(|&b| b as u8).collect();
    let original = mask;
    let mut out = Vec::new();
    let (mut sx, mut sy) = (0usize, 0usize);
    loop {
        // the next black pixel in raster order: everything before it is white
        let mut found = None;
        let mut i = sy * w + sx;
        while i < w * h {
            if bits[i] != 0 {
                found = Some(i);
                break;
            }
            i += 1;
        }
        let Some(i) = found else { break };
        let (x, y) = ((i % w) as i64, (i / w) as i64);
        let outer = original[[y as usize, x as usize]];
        let path = walk(&bits, original, w as i64, h as i64, x, y, policy, outer);
        xor_inside(&mut bits, w, &path);
        let area = lattice_area(&path);
        if (area as f64) > turdsize {
            out.push(LatticePath {
                points: path,
                hole: !outer,
                area,
            });
        }
        (sx, sy) = (x as usize, y as usize);
    }
    out
}

/// Walks the boundary starting at the top-left corner of black pixel `(x, y)`, black on
/// the right (y down: moving +x, the right is +y).
#[allow(clippy::too_many_arguments)]
fn walk(
    bits: &[u8],
    original: &Array2<bool>,
    w: i64,
    h: i64,
    x: i64,
    y: i64,
    policy: TurnPolicy,
    outer: bool,
) -> Vec<[i64; 2]> {
    let black =
        |px: i64, py: i64| px >= 0 && py >= 0 && px < w && py < h && bits[(py * w + px) as usize] != 0;
    let start = [x, y];
    let mut p = start;
    let mut d = [1i64, 0i64];
    let mut path = Vec::new();
    loop {
        path.push(p);
        p = [p[0] + d[0], p[1] + d[1]];
        if p == start {
            break;
        }
        let r = [-d[1], d[0]];
        let ahead_right = black(
            (2 * p[0] + d[0] + r[0]).div_euclid(2),
            (2 * p[1] + d[1] + r[1]).div_euclid(2),
        );
        let ahead_left = black(
            (2 * p[0] + d[0] - r[0]).div_euclid(2),
            (2 * p[1] + d[1] - r[1]).div_euclid(2),
        );
        let turn_left = match (ahead_right, ahead_left) {
            (true, false) => continue, // straight on
            (false, false) => false,
            (true, true) => true,
            // black behind on the right and ahead on the left, touching at p only
            (false, true) => match policy {
                TurnPolicy::Left => true,
                TurnPolicy::Right => false,
                _ => join_black(policy, original, p, w, h) == outer,
            },
        };
        d = if turn_left { [d[1], -d[0]] } else { r };
    }
    path
}

/// Whether the policy joins the black pixels at lattice point `p` (turning so that the
/// path's own colour is joined; for a hole the path's colour is white).
fn join_black(policy: TurnPolicy, original: &Array2<bool>, p: [i64; 2], w: i64, h: i64) -> bool {
    match policy {
        TurnPolicy::Black | TurnPolicy::Left | TurnPolicy::Right => true,
        TurnPolicy::White => false,
        TurnPolicy::Minority | TurnPolicy::Majority => {
            // the balance of black in growing squares around p; the first non-tie decides
            let mut majority_black = true;
            for r in 2..=4i64 {
                let mut balance = 0i64;
                for yy in p[1] - r..p[1] + r {
                    for xx in p[0] - r..p[0] + r {
                        let b =
                            xx >= 0 && yy >= 0 && xx < w && yy < h && original[[yy as usize, xx as usize]];
                        balance += if b { 1 } else { -1 };
                    }
                }
                if balance != 0 {
                    majority_black = balance > 0;
                    break;
                }
            }
            (policy == TurnPolicy::Majority) == majority_black
        }
    }
}

/// Inverts every pixel inside the closed lattice path: for each vertical edge, the pixels
/// of its row between it and the path's leftmost column.
fn xor_inside(bits: &mut [u8], w: usize, path: &[[i64; 2]]) {
    let xref = path.iter().map(|p| p[0]).min().unwrap_or(0) as usize;
    let n = path.len();
    for k in 0..n {
        let (a, b) = (path[k], path[(k + 1) % n]);
        if a[0] == b[0] {
            let row = a[1].min(b[1]) as usize;
            let x = a[0] as usize;
            for v in &mut bits[row * w + xref..row * w + x] {
                *v ^= 1;
            }
        }
    }
}

fn lattice_area(path: &[[i64; 2]]) -> i64 {
    let n = path.len();
    let twice: i64 = (0..n)
        .map(|i| {
            let (a, b) = (path[i], path[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    (twice / 2).abs()
}

// ---------------------------------------------------------------------------------------
// 2. Optimal polygon

fn cross(a: [i64; 2], b: [i64; 2]) -> i64 {
    a[0] * b[1] - a[1] * b[0]
}

/// For every `i`, the largest `k` (unwrapped, at most `i + n - 1`) such that `v_i..v_k` is
/// straight.
fn longest_straight(v: &[[i64; 2]]) -> Vec<usize> {
    let n = v.len();
    let at = |k: usize| v[k % n];
    (0..n)
        .map(|i| {
            let o = at(i);
            let mut dirs = 0u8;
            // the cone of admissible directions from v_i
            let mut cone: Option<([i64; 2], [i64; 2])> = None;
            let mut last = i + 1;
            for k in i + 1..i + n {
                let (a, b) = (at(k - 1), at(k));
                let step = [b[0] - a[0], b[1] - a[1]];
                dirs |= match step {
                    [1, 0] => 1,
                    [0, 1] => 2,
                    [-1, 0] => 4,
                    _ => 8,
                };
                if dirs == 15 {
                    break;
                }
                let c = [b[0] - o[0], b[1] - o[1]];
                if c == [0, 0] {
                    break;
                }
                if let Some((lo, hi)) = cone {
                    if cross(lo, c) < 0 || cross(c, hi) < 0 {
                        break;
                    }
                }
                last = k;
                // a line within 1/2 of v_i and of v_k leaves v_i in a direction within 1
                // (L∞) of v_k: the lattice neighbours of v_i constrain nothing, farther
                // vertices confine the directions to those through the square of
                // half-size 1 around them
                if c[0].abs() <= 1 && c[1].abs() <= 1 {
                    continue;
                }
                let corners = [
                    [c[0] - 1, c[1] - 1],
                    [c[0] + 1, c[1] - 1],
                    [c[0] + 1, c[1] + 1],
                    [c[0] - 1, c[1] + 1],
                ];
                let mut lo = corners[0];
                let mut hi = corners[0];
                for &q in &corners[1..] {
                    if cross(q, lo) > 0 {
                        lo = q;
                    }
                    if cross(hi, q) > 0 {
                        hi = q;
                    }
                }
                cone = Some(match cone {
                    None => (lo, hi),
                    Some((a0, b0)) => (
                        if cross(a0, lo) > 0 { lo } else { a0 },
                        if cross(hi, b0) > 0 { hi } else { b0 },
                    ),
                });
                let (a1, b1) = cone.expect("just set");
                if cross(a1, b1) < 0 {
                    break;
                }
            }
            last
        })
        .collect()
}

/// Prefix sums of x, y, x², xy, y² over the path (relative to its first vertex), for
/// `k = 0..=n` with `v_n = v_0`, so any stretch `i..=j` with `j <= 2n` can be summed.
struct Sums {
    s: Vec<[i64; 5]>,
    n: usize,
}

impl Sums {
    fn new(v: &[[i64; 2]]) -> Self {
        let n = v.len();
        let o = v[0];
        let mut s = vec![[0i64; 5]; 2 * n + 2];
        for k in 0..2 * n + 1 {
            let p = v[k % n];
            let (x, y) = (p[0] - o[0], p[1] - o[1]);
            let prev = s[k];
            s[k + 1] = [
                prev[0] + x,
                prev[1] + y,
                prev[2] + x * x,
                prev[3] + x * y,
                prev[4] + y * y,
            ];
        }
        Sums { s, n }
    }

    /// Count and sums over vertices `i..=j` (unwrapped indices, `i <= j`).
    fn range(&self, i: usize, j: usize) -> (f64, [f64; 5]) {
        debug_assert!(i <= j && j < 2 * self.n + 1);
        let (a, b) = (self.s[i], self.s[j + 1]);
        let d: [f64; 5] = std::array::from_fn(|t| (b[t] - a[t]) as f64);
        ((j + 1 - i) as f64, d)
    }
}

/// The penalty of the polygon segment `v_i v_j`: its length times the standard deviation
/// of the distances of `v_i..v_j` from it.
fn penalty(v: &[[i64; 2]], sums: &Sums, i: usize, j: usize) -> f64 {
    let n = v.len();
    let (o, a, b) = (v[0], v[i % n], v[j % n]);
    let (ax, ay) = ((a[0] - o[0]) as f64, (a[1] - o[1]) as f64);
    let (dx, dy) = ((b[0] - a[0]) as f64, (b[1] - a[1]) as f64);
    let (cnt, s) = sums.range(i, j);
    // sums of (x - ax)², (x - ax)(y - ay), (y - ay)²
    let sxx = s[2] - 2.0 * ax * s[0] + cnt * ax * ax;
    let sxy = s[3] - ax * s[1] - ay * s[0] + cnt * ax * ay;
    let syy = s[4] - 2.0 * ay * s[1] + cnt * ay * ay;
    let sum_cross2 = dy * dy * sxx - 2.0 * dx * dy * sxy + dx * dx * syy;
    (sum_cross2.max(0.0) / cnt).sqrt()
}

/// The indices (into the path) of the vertices of the optimal polygon, starting at 0.
fn optimal_polygon(v: &[[i64; 2]]) -> Vec<usize> {
    let n = v.len();
    let mut lon = longest_straight(v);
    // make lon non-decreasing around the cycle (a straight path's tail is straight)
    for _ in 0..2 {
        for i in (0..n).rev() {
            let next = if i + 1 < n { lon[i + 1] } else { lon[0] + n };
            lon[i] = lon[i].min(next);
        }
    }
    // the farthest j such that (i, j) is a possible segment: v_{i-1}..v_{j+1} straight
    let clip: Vec<usize> = (0..n)
        .map(|i| {
            let before = if i == 0 {
                lon[n - 1] as i64 - n as i64
            } else {
                lon[i - 1] as i64
            };
            let j = (before - 1).max(i as i64 + 1) as usize;
            j.min(n).min(i + n - 3)
        })
        .collect();
    let sums = Sums::new(v);
    // fewest segments, then least penalty, from vertex 0 to vertex n (= 0)
    let mut best: Vec<(usize, f64, usize)> = vec![(usize::MAX, 0.0, 0); n + 1];
    best[0] = (0, 0.0, 0);
    let mut lo = 0usize;
    for j in 1..=n {
        while clip[lo] < j {
            lo += 1;
        }
        let mut b = (usize::MAX, f64::INFINITY, 0usize);
        for (i, &(count, cost, _)) in best.iter().enumerate().take(j).skip(lo) {
            if count == usize::MAX {
                continue;
            }
            let cand = (count + 1, cost + penalty(v, &sums, i, j), i);
            if cand.0 < b.0 || (cand.0 == b.0 && cand.1 < b.1) {
                b = cand;
            }
        }
        best[j] = b;
    }
    let mut idx = Vec::new();
    let mut j = n;
    while j > 0 {
        j = best[j].2;
        idx.push(j);
    }
    idx.reverse();
    idx
}

// ---------------------------------------------------------------------------------------
// 3. Vertex adjustment

/// A quadratic form on homogeneous points `[x, y, 1]`.
type Quad = [[f64; 3]; 3];

fn quad_eval(q: &Quad, p: Point) -> f64 {
    let v = [p[0], p[1], 1.0];
    let mut s = 0.0;
    for (i, row) in q.iter().enumerate() {
        for (j, &c) in row.iter().enumerate() {
            s += v[i] * c * v[j];
        }
    }
    s
}

/// The least-squares line through `v_i..v_j` as the quadratic form of the squared
/// distance from it.
fn line_quad(v: &[[i64; 2]], sums: &Sums, i: usize, j: usize) -> Quad {
    let o = v[0];
    let (cnt, s) = sums.range(i, j);
    let (cx, cy) = (s[0] / cnt, s[1] / cnt);
    let a = s[2] / cnt - cx * cx;
    let b = s[3] / cnt - cx * cy;
    let c = s[4] / cnt - cy * cy;
    // the principal axis of the covariance
    let lambda = (a + c) / 2.0 + (((a - c) / 2.0).powi(2) + b * b).sqrt();
    let (e1, e2) = ([b, lambda - a], [lambda - c, b]);
    let dir = if e1[0].hypot(e1[1]) >= e2[0].hypot(e2[1]) {
        e1
    } else {
        e2
    };
    let len = dir[0].hypot(dir[1]);
    let dir = if len > 1e-12 {
        [dir[0] / len, dir[1] / len]
    } else {
        // degenerate: the chord's direction
        let (p, q) = (v[i % v.len()], v[j % v.len()]);
        let (dx, dy) = ((q[0] - p[0]) as f64, (q[1] - p[1]) as f64);
        let l = dx.hypot(dy).max(1e-12);
        [dx / l, dy / l]
    };
    let nx = -dir[1];
    let ny = dir[0];
    let cx = cx + o[0] as f64;
    let cy = cy + o[1] as f64;
    let w = [nx, ny, -(nx * cx + ny * cy)];
    std::array::from_fn(|r| std::array::from_fn(|t| w[r] * w[t]))
}

/// The polygon's vertices moved to the best point of the unit square around each.
fn adjust_vertices(v: &[[i64; 2]], idx: &[usize], w: i64, h: i64) -> Vec<Point> {
    let n = v.len();
    let m = idx.len();
    let sums = Sums::new(v);
    // the fitted line of each polygon segment idx[k] -> idx[k + 1]
    let lines: Vec<Quad> = (0..m)
        .map(|k| {
            let (i, j) = (idx[k], if k + 1 < m { idx[k + 1] } else { n });
            line_quad(v, &sums, i, j)
        })
        .collect();
    (0..m)
        .map(|k| {
            let s = v[idx[k]];
            let (q1, q2) = (&lines[(k + m - 1) % m], &lines[k]);
            let q: Quad = std::array::from_fn(|r| std::array::from_fn(|t| q1[r][t] + q2[r][t]));
            let mut p = best_in_square(&q, [s[0] as f64, s[1] as f64]);
            // outlines never leave the bitmap nor pull away from its border
            if s[0] == 0 || s[0] == w {
                p[0] = s[0] as f64;
            }
            if s[1] == 0 || s[1] == h {
                p[1] = s[1] as f64;
            }
            p
        })
        .collect()
}

/// The point of the square `[s - 1/2, s + 1/2]²` minimising the quadratic form.
fn best_in_square(q: &Quad, s: Point) -> Point {
    let inside = |p: Point| (p[0] - s[0]).abs() <= 0.5 && (p[1] - s[1]).abs() <= 0.5;
    let det = q[0][0] * q[1][1] - q[0][1] * q[0][1];
    let mut candidates: Vec<Point> = Vec::with_capacity(6);
    let scale = q[0][0] + q[1][1];
    if det.abs() > 1e-9 * scale * scale {
        let x = (-q[0][2] * q[1][1] + q[1][2] * q[0][1]) / det;
        let y = (-q[1][2] * q[0][0] + q[0][2] * q[0][1]) / det;
        candidates.push([x, y]);
    } else if scale > 0.0 {
        // (nearly) parallel lines: project s across them along the stiff direction
        let (a, b, c) = (q[0][0], q[0][1], q[1][1]);
        let lambda = (a + c) / 2.0 + (((a - c) / 2.0).powi(2) + b * b).sqrt();
        let (e1, e2) = ([b, lambda - a], [lambda - c, b]);
        let e = if e1[0].hypot(e1[1]) >= e2[0].hypot(e2[1]) {
            e1
        } else {
            e2
        };
        let l = e[0].hypot(e[1]);
        if l > 0.0 {
            let e = [e[0] / l, e[1] / l];
            // q(s + t e) = A t² + B t + C
            let qa = quad_eval(q, [s[0] + e[0], s[1] + e[1]]);
            let qb = quad_eval(q, [s[0] - e[0], s[1] - e[1]]);
            let qc = quad_eval(q, s);
            let aa = (qa + qb) / 2.0 - qc;
            let bb = (qa - qb) / 2.0;
            if aa > 0.0 {
                let t = -bb / (2.0 * aa);
                candidates.push([s[0] + t * e[0], s[1] + t * e[1]]);
            }
        }
    }
    if let Some(&p) = candidates.first() {
        if inside(p) {
            return p;
        }
    }
    // on the square's border: each side is a 1-D quadratic, minimised and clamped
    let mut best = s;
    let mut best_v = f64::INFINITY;
    for side in 0..4 {
        let p = if side < 2 {
            let x = s[0] + if side == 0 { -0.5 } else { 0.5 };
            // q(x, y) in y: q11 y² + 2 (q01 x + q12) y + ...
            let a = q[1][1];
            let b = q[0][1] * x + q[1][2];
            let y = if a > 1e-12 { -b / a } else { s[1] };
            [x, y.clamp(s[1] - 0.5, s[1] + 0.5)]
        } else {
            let y = s[1] + if side == 2 { -0.5 } else { 0.5 };
            let a = q[0][0];
            let b = q[0][1] * y + q[0][2];
            let x = if a > 1e-12 { -b / a } else { s[0] };
            [x.clamp(s[0] - 0.5, s[0] + 0.5), y]
        };
        let val = quad_eval(q, p);
        if val < best_v {
            best_v = val;
            best = p;
        }
    }
    best
}

// ---------------------------------------------------------------------------------------
// 4. Offset and smoothing

/// The polygon with every edge moved `d` px to its left (away from the black on its
/// right), except edges on frozen lines; mitres are limited to 4 |d|.
fn offset_polygon(points: &[Point], d: f64, frozen: &Frozen) -> Vec<Point> {
    let m = points.len();
    // per edge k (points[k] -> points[k+1]): unit direction and offset
    let edges: Vec<(Point, f64)> = (0..m)
        .map(|k| {
            let (a, b) = (points[k], points[(k + 1) % m]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let l = dx.hypot(dy);
            let t = if l > 1e-12 { [dx / l, dy / l] } else { [1.0, 0.0] };
            (t, if frozen.holds(a, b) { 0.0 } else { d })
        })
        .collect();
    let limit = 4.0 * d.abs();
    (0..m)
        .map(|k| {
            let p = points[k];
            let (t0, d0) = edges[(k + m - 1) % m];
            let (t1, d1) = edges[k];
            // left normals (y down): (ty, -tx)
            let (n0, n1) = ([t0[1], -t0[0]], [t1[1], -t1[0]]);
            let c = t0[0] * t1[1] - t0[1] * t1[0];
            let shift = if c.abs() < 1e-9 {
                let dd = (d0 + d1) / 2.0;
                [n1[0] * dd, n1[1] * dd]
            } else {
                // p + d0 n0 + s t0 = p + d1 n1 + u t1: solve for s
                let rx = d1 * n1[0] - d0 * n0[0];
                let ry = d1 * n1[1] - d0 * n0[1];
                let s = (rx * t1[1] - ry * t1[0]) / c;
                [d0 * n0[0] + s * t0[0], d0 * n0[1] + s * t0[1]]
            };
            let len = shift[0].hypot(shift[1]);
            let f = if len > limit && len > 0.0 {
                limit / len
            } else {
                1.0
            };
            [p[0] + shift[0] * f, p[1] + shift[1] * f]
        })
        .collect()
}

fn mid(a: Point, b: Point) -> Point {
    [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]
}

fn lerp(a: Point, b: Point, t: f64) -> Point {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

/// The smooth outline of an adjusted polygon: one corner or Bézier per vertex.
fn smooth_polygon(p: &[Point], alphamax: f64, hole: bool) -> Outline {
    let m = p.len();
    let segments = (0..m)
        .map(|i| {
            let (prev, a, next) = (p[(i + m - 1) % m], p[i], p[(i + 1) % m]);
            let (b0, b1) = (mid(prev, a), mid(a, next));
            let (cx, cy) = (b1[0] - b0[0], b1[1] - b0[1]);
            let chord = cx.hypot(cy);
            let alpha = if chord < 1e-12 {
                0.0
            } else {
                // the vertex's distance from the chord, and the unit square's half-extent
                // across the chord
                let h = ((a[0] - b0[0]) * cy - (a[1] - b0[1]) * cx).abs() / chord;
                let s = ((cx / chord).abs() + (cy / chord).abs()) / 2.0;
                if h > s {
                    4.0 / 3.0 * (1.0 - s / h)
                } else {
                    0.0
                }
            };
            if alpha >= alphamax {
                Segment::Corner { vertex: a, end: b1 }
            } else {
                let alpha = alpha.clamp(0.55, 1.0);
                Segment::Curve {
                    c1: lerp(b0, a, alpha),
                    c2: lerp(b1, a, alpha),
                    end: b1,
                }
            }
        })
        .collect();
    Outline {
        start: mid(p[m - 1], p[0]),
        segments,
        hole,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disk(size: usize, cx: f64, cy: f64, r: f64) -> Array2<bool> {
        Array2::from_shape_fn((size, size), |(y, x)| {
            (x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2) <= r * r
        })
    }

    fn area(outlines: &[Outline]) -> f64 {
        outlines.iter().map(|o| polyline_area(&o.flatten(0.001))).sum()
    }

    #[test]
    fn a_disk_becomes_a_few_curves_with_its_area() {
        // real potrace 1.16 (-a 1 -t 2 -n) loses 0.89% of this disk's area, 1.5% at r 30
        let r = 60.0;
        let mask = disk(140, 70.0, 70.0, r);
        let out = trace(&mask, &TraceOptions::default());
        assert_eq!(out.len(), 1);
        let o = &out[0];
        assert!(!o.hole);
        let curves = o
            .segments
            .iter()
            .filter(|s| matches!(s, Segment::Curve { .. }))
            .count();
        assert_eq!(curves, o.segments.len(), "a disk has no corners");
        let pixel_steps = paths(&mask, TurnPolicy::Minority, 2.0)[0].points.len();
        assert!(
            o.segments.len() <= 40 && o.segments.len() * 10 < pixel_steps,
            "{} curves for {} steps",
            o.segments.len(),
            pixel_steps
        );
        let exact = std::f64::consts::PI * r * r;
        let got = area(&out);
        assert!((got - exact).abs() / exact < 0.01, "area {got}, disk {exact}");
        // every point of the outline is near the circle
        for p in o.flatten(0.01) {
            let d = ((p[0] - 70.0).powi(2) + (p[1] - 70.0).powi(2)).sqrt();
            assert!((d - r).abs() < 0.6, "point {p:?} at radius {d}");
        }
    }

    #[test]
    fn a_square_keeps_its_four_corners() {
        let mask = Array2::from_shape_fn((40, 40), |(y, x)| (10..30).contains(&x) && (8..28).contains(&y));
        let out = trace(&mask, &TraceOptions::default());
        assert_eq!(out.len(), 1);
        let corners: Vec<Point> = out[0]
            .segments
            .iter()
            .filter_map(|s| match *s {
                Segment::Corner { vertex, .. } => Some(vertex),
                _ => None,
            })
            .collect();
        assert_eq!(
            corners,
            vec![[10.0, 8.0], [30.0, 8.0], [30.0, 28.0], [10.0, 28.0]]
        );
        assert!((area(&out) - 400.0).abs() < 1e-9);
        // alphamax 0 would make everything a corner, 4/3 nothing
        let round = trace(
            &mask,
            &TraceOptions {
                alphamax: 1.34,
                ..Default::default()
            },
        );
        assert!(round[0]
            .segments
            .iter()
            .all(|s| matches!(s, Segment::Curve { .. })));
    }

    #[test]
    fn holes_are_kept_and_run_the_other_way() {
        // a ring, and a square with a square hole holding an island
        let ring = Array2::from_shape_fn((60, 60), |(y, x)| {
            let d = ((x as f64 + 0.5 - 30.0).powi(2) + (y as f64 + 0.5 - 30.0).powi(2)).sqrt();
            (12.0..25.0).contains(&d)
        });
        let out = trace(&ring, &TraceOptions::default());
        assert_eq!(out.len(), 2);
        assert_eq!(out.iter().filter(|o| o.hole).count(), 1);
        for o in &out {
            let a = polyline_area(&o.flatten(0.01));
            assert_eq!(a < 0.0, o.hole, "holes counter-clockwise, outer clockwise: {a}");
        }
        let exact = std::f64::consts::PI * (25.0f64.powi(2) - 12.0f64.powi(2));
        assert!(
            (area(&out) - exact).abs() / exact < 0.015,
            "{} vs {exact}",
            area(&out)
        );

        let nested = Array2::from_shape_fn((50, 50), |(y, x)| {
            let outer = (5..45).contains(&x) && (5..45).contains(&y);
            let hole = (15..35).contains(&x) && (15..35).contains(&y);
            let island = (20..30).contains(&x) && (20..30).contains(&y);
            (outer && !hole) || island
        });
        let out = trace(&nested, &TraceOptions::default());
        assert_eq!(
            out.iter().map(|o| o.hole).collect::<Vec<_>>(),
            vec![false, true, false]
        );
        assert!((area(&out) - (1600.0 - 400.0 + 100.0)).abs() < 1e-9);
    }

    #[test]
    fn speckles_under_the_area_limit_go() {
        let mut mask = Array2::from_shape_fn((40, 40), |(y, x)| (5..35).contains(&x) && (5..35).contains(&y));
        mask[[1, 1]] = true; // a lone pixel
        mask[[1, 20]] = true;
        mask[[2, 20]] = true; // two pixels
        mask[[20, 20]] = false; // a pinhole
        let count = |turdsize| paths(&mask, TurnPolicy::Minority, turdsize).len();
        assert_eq!(count(0.0), 4);
        assert_eq!(count(1.0), 2, "the lone pixel and the pinhole go");
        assert_eq!(count(2.0), 1, "and the pair");
        let out = trace(
            &mask,
            &TraceOptions {
                turdsize: 2.0,
                ..Default::default()
            },
        );
        assert_eq!(out.len(), 1);
        assert!((area(&out) - 900.0).abs() < 1e-9);
    }

    #[test]
    fn turn_policy_decides_diagonal_joins() {
        // two pixels touching at a corner
        let mut mask = Array2::from_elem((6, 6), false);
        mask[[2, 2]] = true;
        mask[[3, 3]] = true;
        assert_eq!(paths(&mask, TurnPolicy::Black, 0.0).len(), 1);
        assert_eq!(paths(&mask, TurnPolicy::White, 0.0).len(), 2);
        // a white diagonal in black: black joins are holes
        let inv = mask.mapv(|b| !b);
        assert_eq!(paths(&inv, TurnPolicy::Black, 0.0).len(), 3);
        assert_eq!(paths(&inv, TurnPolicy::White, 0.0).len(), 2);
        // minority: the lone black pair in white is joined
        assert_eq!(paths(&mask, TurnPolicy::Minority, 0.0).len(), 1);
        assert_eq!(paths(&mask, TurnPolicy::Majority, 0.0).len(), 2);
    }

    #[test]
    fn offset_grows_and_shrinks_black_but_not_on_frozen_lines() {
        let mask = Array2::from_shape_fn((40, 40), |(y, x)| (10..30).contains(&x) && (8..28).contains(&y));
        let polys = polygons(&mask, &TraceOptions::default());
        let grown = smooth(&polys, 0.5, &Frozen::NONE, 1.0);
        assert!((area(&grown) - 21.0 * 21.0).abs() < 1e-9, "{}", area(&grown));
        let shrunk = smooth(&polys, -0.5, &Frozen::NONE, 1.0);
        assert!((area(&shrunk) - 19.0 * 19.0).abs() < 1e-9);
        let frozen = Frozen {
            left: Some(10.0),
            ..Frozen::NONE
        };
        let one_side = smooth(&polys, 0.5, &frozen, 1.0);
        assert!(
            (area(&one_side) - 20.5 * 21.0).abs() < 1e-9,
            "{}",
            area(&one_side)
        );
        // a hole shrinks when black grows
        let ring = Array2::from_shape_fn((40, 40), |(y, x)| {
            (5..35).contains(&x) && (5..35).contains(&y) && !((15..25).contains(&x) && (15..25).contains(&y))
        });
        let grown = smooth(
            &polygons(&ring, &TraceOptions::default()),
            1.0,
            &Frozen::NONE,
            1.0,
        );
        assert!(
            (area(&grown) - (32.0 * 32.0 - 8.0 * 8.0)).abs() < 1e-9,
            "{}",
            area(&grown)
        );
    }

    #[test]
    fn outlines_on_the_border_stay_on_it() {
        let mask = Array2::from_shape_fn((30, 40), |(y, x)| x < 12 || y + x < 20);
        for o in trace(&mask, &TraceOptions::default()) {
            for p in o.flatten(0.01) {
                assert!(
                    (0.0..=40.0).contains(&p[0]) && (0.0..=30.0).contains(&p[1]),
                    "{p:?}"
                );
            }
        }
    }
}

//! The part cameras of `cameras`: each part's PCA frame and box (B.4-B.5), the view axis
//! (sec 4.3.3, B.6), the up vector (B.7) and its turn about the view axis (sec 4.3.5).

use glam::DVec3;

use super::master::{triangle_area, triangle_points};
use crate::api::*;
use crate::ortho::{self, View};

/// The geometry of one part: area-weighted centroid and PCA frame, box extents along the
/// frame, and deterministic surface samples (for repeats).
pub(super) struct PartGeom {
    pub(super) tris: Vec<u32>,
    pub(super) area: f64,
    pub(super) centroid: DVec3,
    pub(super) axes: [DVec3; 3],
    /// Standard deviations of the surface along the axes (sqrt of the eigenvalues).
    pub(super) spread: [f64; 3],
    /// Length of the PCA-aligned bounding box along each axis.
    pub(super) extents: [f64; 3],
    pub(super) diagonal: f64,
    pub(super) samples: Vec<DVec3>,
}

pub(super) const SAMPLES: usize = 2048;
pub(super) const COARSE_STRIDE: usize = 4;

pub(super) fn part_geom(mesh: &Mesh, tris: Vec<u32>, want_samples: bool) -> PartGeom {
    let pts: Vec<[DVec3; 3]> = tris.iter().map(|&t| triangle_points(mesh, t as usize)).collect();
    let areas: Vec<f64> = pts.iter().map(|&p| triangle_area(p)).collect();
    let area: f64 = areas.iter().sum();
    let centroid = if area > 0.0 {
        pts.iter()
            .zip(&areas)
            .map(|(p, &a)| a * (p[0] + p[1] + p[2]) / 3.0)
            .sum::<DVec3>()
            / area
    } else if !pts.is_empty() {
        pts.iter().map(|p| (p[0] + p[1] + p[2]) / 3.0).sum::<DVec3>() / pts.len() as f64
    } else {
        DVec3::ZERO
    };
    // exact second moments of the triangles about the centroid: ∫ x xᵀ dA =
    // A/12 (Σ v vᵀ + s sᵀ), s = a + b + c; the vertices' covariance if there is no area
    let mut cov = [[0.0; 3]; 3];
    let add = |cov: &mut [[f64; 3]; 3], w: f64, v: DVec3| {
        let v = v.to_array();
        for i in 0..3 {
            for j in 0..3 {
                cov[i][j] += w * v[i] * v[j];
            }
        }
    };
    for (p, &a) in pts.iter().zip(&areas) {
        let q = p.map(|x| x - centroid);
        if area > 0.0 {
            let w = a / 12.0 / area;
            for x in q {
                add(&mut cov, w, x);
            }
            add(&mut cov, w, q[0] + q[1] + q[2]);
        } else {
            for x in q {
                add(&mut cov, 1.0 / (3.0 * pts.len() as f64), x);
            }
        }
    }
    let (vals, axes) = ortho::eigen_symmetric(cov);
    let spread = vals.map(|v| v.max(0.0).sqrt());
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in &pts {
        for &x in p {
            for k in 0..3 {
                let c = (x - centroid).dot(axes[k]);
                lo[k] = lo[k].min(c);
                hi[k] = hi[k].max(c);
            }
        }
    }
    let extents = [0, 1, 2].map(|k| if hi[k] >= lo[k] { hi[k] - lo[k] } else { 0.0 });
    let diagonal = extents.iter().map(|e| e * e).sum::<f64>().sqrt();
    let samples = if want_samples && area > 0.0 {
        surface_samples(&pts, &areas, area, SAMPLES)
    } else {
        Vec::new()
    };
    PartGeom {
        tris,
        area,
        centroid,
        axes,
        spread,
        extents,
        diagonal,
        samples,
    }
}

/// `n` points stratified by area over the triangles (sample k at cumulative area
/// (k + 1/2)/n of the total), spread inside each triangle by a Weyl sequence.
pub(super) fn surface_samples(pts: &[[DVec3; 3]], areas: &[f64], total: f64, n: usize) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(n);
    let mut t = 0;
    let mut before = 0.0;
    for k in 0..n {
        let target = (k as f64 + 0.5) / n as f64 * total;
        while t + 1 < pts.len() && before + areas[t] < target {
            before += areas[t];
            t += 1;
        }
        let f = if areas[t] > 0.0 {
            ((target - before) / areas[t]).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let g = (k as f64 * 0.618_033_988_749_894_9).fract();
        let s = f.sqrt();
        let [a, b, c] = pts[t];
        out.push(a * (1.0 - s) + b * (s * (1.0 - g)) + c * (s * g));
    }
    out
}

/// The index of the PCA axis the skeleton's segments align with most (least length-weighted
/// mean angle), or `None` when the skeleton has no length.
pub(super) fn dropped_axis(axes: &[DVec3; 3], polylines: &[Vec<DVec3>]) -> Option<usize> {
    let mut acc = [0.0; 3];
    let mut total = 0.0;
    for line in polylines {
        for w in line.windows(2) {
            let s = w[1] - w[0];
            let len = s.length();
            if len <= 0.0 || !len.is_finite() {
                continue;
            }
            total += len;
            for (k, a) in axes.iter().enumerate() {
                acc[k] += len * (s.dot(*a).abs() / len).clamp(0.0, 1.0).acos();
            }
        }
    }
    if total <= 0.0 {
        return None;
    }
    let mut best = 0;
    for k in 1..3 {
        if acc[k] < acc[best] - 1e-12 * total {
            best = k;
        }
    }
    Some(best)
}

/// B.7's up vector (Lopes et al.'s field) for a view direction, in the thesis' frame where
/// the master looks along +y from -y with z up: here (master right, master direction, z).
pub(super) fn field_up(d: DVec3, master: &View) -> DVec3 {
    let (xm, ym, zm) = (master.right, master.direction, DVec3::Z);
    let dl = DVec3::new(d.dot(xm), d.dot(ym), d.dot(zm));
    let h = DVec3::new((dl.y - 1.0).max(dl.y + 1.0), dl.x, dl.z);
    if h.length() < 1e-9 {
        return DVec3::Z;
    }
    let h = h.normalize();
    let u = DVec3::new(-(2.0 * h.y * h.z), -(-2.0 * h.x * h.z), 1.0 - 2.0 * h.z * h.z);
    xm * u.x + ym * u.y + zm * u.z
}

/// Wraps an angle into (-π, π].
pub(super) fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let mut x = a.rem_euclid(t);
    if x > std::f64::consts::PI {
        x -= t;
    }
    x
}

/// The rotation about the view axis (radians, right-handed about `direction`) that makes
/// the horizontal offsets of the connection points from `center` match the master's.
///
/// Each connection alone is matched by two angles (4.3.5's θ_ij); averaging one pick per
/// connection can land between the two families of solutions (a seat seen from above with
/// four legs at its corners came out turned 45°). So the angle minimises the squared
/// mismatch of all offsets together, Σ_i (v_i·x'(α) - w_i)², which is 4.3.5's condition
/// exactly when the connections agree and its least-squares compromise when they do not;
/// for one connection it is the thesis' θ_ij. The minimum is found on a 0.5° grid refined
/// by golden-section search; among equally good angles the smallest turn wins.
pub(super) fn up_rotation(
    view: &View,
    center: DVec3,
    connections: &[DVec3],
    master: &View,
    scale: f64,
) -> f64 {
    let terms = offsets(view, center, connections, master, scale);
    if terms.is_empty() {
        return 0.0;
    }
    let mismatch = |a: f64| -> f64 {
        terms
            .iter()
            .map(|&(r, p, w)| (r * (a + p).cos() - w).powi(2))
            .sum()
    };
    const STEPS: usize = 720;
    let h = std::f64::consts::TAU / STEPS as f64;
    let grid: Vec<f64> = (0..STEPS).map(|k| mismatch(k as f64 * h)).collect();
    let mut minima = Vec::new();
    for k in 0..STEPS {
        let (prev, next) = (grid[(k + STEPS - 1) % STEPS], grid[(k + 1) % STEPS]);
        if grid[k] <= prev && grid[k] <= next {
            // golden-section refinement inside the neighbouring grid cells
            let (mut lo, mut hi) = (k as f64 * h - h, k as f64 * h + h);
            let g = (5f64.sqrt() - 1.0) / 2.0;
            for _ in 0..48 {
                let (m1, m2) = (hi - g * (hi - lo), lo + g * (hi - lo));
                if mismatch(m1) <= mismatch(m2) {
                    hi = m2;
                } else {
                    lo = m1;
                }
            }
            let a = wrap(0.5 * (lo + hi));
            minima.push((mismatch(a), a));
        }
    }
    let least = minima.iter().map(|m| m.0).fold(f64::INFINITY, f64::min);
    let total: f64 = terms.iter().map(|&(r, _, w)| r * r + w * w).sum();
    let tie = 1e-9 * total.max(1e-300);
    minima
        .into_iter()
        .filter(|m| m.0 <= least + tie)
        .map(|m| m.1)
        .min_by(|a, b| a.abs().total_cmp(&b.abs()).then(a.total_cmp(b)))
        .unwrap_or(0.0)
}

/// A view turned by `alpha` about its direction.
pub(super) fn turned(view: &View, alpha: f64) -> View {
    let up = view.up * alpha.cos() + view.right * alpha.sin();
    View::new(view.direction, up, view.center)
}

/// The sign of a part's view axis that puts the eye on the master's side (B.6: the part
/// camera in the master's half-space); with `look_down`, a view from above or below
/// ([`is_steep`]) looks down, whatever the few degrees by which its axis leans toward or
/// away from the master (a drawer's lid or a board, not their undersides).
pub(super) fn master_side(e: DVec3, master: &View, look_down: bool) -> DVec3 {
    let order = if look_down && is_steep(e) {
        [(DVec3::Z, -1.0), (master.direction, 1.0), (master.right, 1.0)]
    } else {
        [(master.direction, 1.0), (DVec3::Z, -1.0), (master.right, 1.0)]
    };
    for (axis, want) in order {
        let d = e.dot(axis);
        if d.abs() > 1e-6 {
            return if d * want > 0.0 { e } else { -e };
        }
    }
    e
}

/// How a part camera's up vector is turned about its view axis (sec 4.3.5).
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Align {
    /// Keep the world vertical where the view shows it and the connections keep their
    /// left-right order; elsewhere [`Align::LeastSquares`].
    Upright,
    /// The least-squares match of every connection's horizontal offset ([`up_rotation`]).
    LeastSquares,
    /// The thesis' literal rule: the average of one θ_ij per connection ([`thesis_average`]).
    ThesisAverage,
    /// What `upright` does with a view from above or below, which shows no vertical: the
    /// least-squares turn, squared to the nearest turn that lays the part's box edges along
    /// the page ([`box_aligned_turns`]). Not a parameter value.
    BoxAligned,
}

impl Align {
    pub(super) const NAMES: &'static [&'static str] = &["upright", "least-squares", "thesis-average"];

    pub(super) fn parse(name: &str) -> Option<Align> {
        match name {
            "upright" => Some(Align::Upright),
            "least-squares" => Some(Align::LeastSquares),
            "thesis-average" => Some(Align::ThesisAverage),
            _ => None,
        }
    }

    pub(super) fn name(self) -> &'static str {
        match self {
            Align::Upright => "upright",
            Align::LeastSquares => "least-squares",
            Align::ThesisAverage => "thesis-average",
            Align::BoxAligned => "box-aligned",
        }
    }
}

/// Which face of its box a part camera looks at (sec 4.3.3).
#[derive(Clone, Copy, PartialEq, Debug)]
pub(super) enum FaceRule {
    /// The thesis' rule: the larger of the two faces the skeleton leaves.
    Largest,
    /// The larger face, unless it is seen from above or below and a face seen from the side
    /// has at least `share` of its area: then that side face (a drawer by its front).
    Front { share: f64 },
}

/// Views within this angle of the vertical are seen from above or below: the world's
/// vertical is no usable up in them, and a box face seen so is a top, not a front.
const STEEP_DEG: f64 = 30.0;

/// Connection points closer than this share of the part's box diagonal, horizontally, count
/// as level: their left-right order is not judged.
const ORDER_SLACK: f64 = 0.05;

/// Whether a view axis is within [`STEEP_DEG`] of the vertical.
fn is_steep(e: DVec3) -> bool {
    e.z.abs() >= STEEP_DEG.to_radians().cos()
}

/// Per connection, the polar form (ρ, φ) of its offset from `center` in the view's image
/// plane and the master's horizontal offset w (4.3.5's w = v·x_M); connections on the
/// centre are left out.
fn offsets(
    view: &View,
    center: DVec3,
    connections: &[DVec3],
    master: &View,
    scale: f64,
) -> Vec<(f64, f64, f64)> {
    let mut terms = Vec::new();
    for &a in connections {
        let v = a - center;
        let w = v.dot(master.right);
        let (x, y) = (v.dot(view.right), v.dot(view.up));
        let rho = x.hypot(y);
        if rho <= 1e-9 * scale.max(1e-300) {
            continue;
        }
        // after turning by α the right axis is cos α right - sin α up, so the offset is
        // x cos α - y sin α = ρ cos(α + φ)
        terms.push((rho, y.atan2(x), w));
    }
    terms
}

/// 4.3.5 as printed: per connection the turn θ_ij that makes its horizontal offset the
/// master's (of the two, the smaller turn; |w| beyond the projected |v| clamps to the
/// nearest), then their plain average.
pub(super) fn thesis_average(
    view: &View,
    center: DVec3,
    connections: &[DVec3],
    master: &View,
    scale: f64,
) -> f64 {
    let terms = offsets(view, center, connections, master, scale);
    if terms.is_empty() {
        return 0.0;
    }
    let roots: Vec<f64> = terms
        .iter()
        .map(|&(rho, phi, w)| {
            let c = (w / rho).clamp(-1.0, 1.0).acos();
            let (a, b) = (wrap(c - phi), wrap(-c - phi));
            if b.abs() < a.abs() || (b.abs() == a.abs() && b < a) {
                b
            } else {
                a
            }
        })
        .collect();
    roots.iter().sum::<f64>() / roots.len() as f64
}

/// The turn that brings the view's up onto the world vertical, if the view shows it (it is
/// not within [`STEEP_DEG`] of looking straight up or down).
fn upright_alpha(view: &View) -> Option<f64> {
    if is_steep(view.direction) {
        return None;
    }
    let vertical = DVec3::Z - view.direction * view.direction.z;
    let alpha = vertical.dot(view.right).atan2(vertical.dot(view.up));
    Some(if alpha.abs() < 1e-12 { 0.0 } else { alpha })
}

/// Whether `view` keeps the left-right order the master shows between the centre and the
/// connection points: no pair more than [`ORDER_SLACK`] of `scale` apart horizontally in
/// both pictures swaps sides; with `strict`, no pair apart in the master's picture comes
/// within the slack in the view's either (four legs at a seat's corners, which the master
/// sees side by side, must not pair up one behind the other).
fn keeps_order(
    view: &View,
    center: DVec3,
    connections: &[DVec3],
    master: &View,
    scale: f64,
    strict: bool,
) -> bool {
    let slack = ORDER_SLACK * scale;
    let points: Vec<DVec3> = std::iter::once(center)
        .chain(connections.iter().copied())
        .collect();
    for (i, &p) in points.iter().enumerate() {
        for &q in &points[i + 1..] {
            let v = q - p;
            let (w, x) = (v.dot(master.right), v.dot(view.right));
            if w.abs() > slack && (x.abs() > slack || strict) && w * x <= 0.0 {
                return false;
            }
            if strict && w.abs() > slack && x.abs() <= slack {
                return false;
            }
        }
    }
    true
}

/// For a view from above or below, the four turns about the view axis that lay one of the
/// part's in-plane box axes (`axes` less the view axis `s`) along the page's vertical, the
/// nearest to `alpha` first: a table top, a mattress or a drawer seen from above keeps its
/// edges square to the page (the least-squares turn alone leaves it at whatever angle the
/// connections' offsets give, 45° on a glass table's slabs). `upright` takes the nearest of
/// them that keeps the left-right order the master shows, none pairing up
/// ([`keeps_order`], strict): a slab whose nearest square turn would stand two legs one
/// above the other takes the quarter turn that lays them side by side.
pub(super) fn box_aligned_turns(view: &View, axes: &[DVec3; 3], s: usize, alpha: f64) -> Vec<f64> {
    let mut turns: Vec<(f64, f64)> = Vec::with_capacity(4);
    for (k, &a) in axes.iter().enumerate() {
        if k == s {
            continue;
        }
        for v in [a, -a] {
            let (x, y) = (v.dot(view.right), v.dot(view.up));
            if x.hypot(y) < 1e-9 {
                continue;
            }
            let t = wrap(x.atan2(y));
            turns.push((wrap(t - alpha).abs(), t));
        }
    }
    // nearest first (a stable sort: of equally near turns, the axes' order)
    turns.sort_by(|a, b| a.0.total_cmp(&b.0));
    turns.into_iter().map(|t| t.1).collect()
}

/// The index of the PCA axis the camera looks along, and whether the front rule chose it
/// over the larger face.
fn view_axis(g: &PartGeom, dropped: Option<usize>, rule: FaceRule, master: &View) -> (usize, bool) {
    let face = |k: usize| g.extents[(k + 1) % 3] * g.extents[(k + 2) % 3];
    let mut s = None;
    for k in 0..3 {
        if Some(k) == dropped {
            continue;
        }
        match s {
            Some(b) if face(k) <= face(b) * (1.0 + 1e-9) => {}
            _ => s = Some(k),
        }
    }
    let s = s.unwrap_or(0);
    let FaceRule::Front { share } = rule else {
        return (s, false);
    };
    if !is_steep(g.axes[s]) {
        return (s, false);
    }
    // of the side faces the skeleton leaves, the larger; on a tie the one facing the master
    let mut front: Option<usize> = None;
    for k in 0..3 {
        if Some(k) == dropped || k == s || is_steep(g.axes[k]) {
            continue;
        }
        let facing = |k: usize| g.axes[k].dot(master.direction).abs();
        front = match front {
            Some(b) if face(k) < face(b) * (1.0 - 1e-9) => Some(b),
            Some(b) if face(k) <= face(b) * (1.0 + 1e-9) && facing(k) <= facing(b) => Some(b),
            _ => Some(k),
        };
    }
    match front {
        Some(k) if face(k) >= share * face(s) => (k, true),
        _ => (s, false),
    }
}

pub(super) struct PartCamera {
    pub(super) view: View,
    pub(super) dropped: Option<DVec3>,
    pub(super) view_axis: usize,
    pub(super) rotation: f64,
    /// The rule that set the up vector (upright falls back to least squares).
    pub(super) align: Align,
    /// Whether the front rule chose the view over the larger face.
    pub(super) front: bool,
    pub(super) repeat_of: Option<usize>,
    pub(super) mirror_of: Option<usize>,
}

pub(super) fn part_camera(
    g: &PartGeom,
    center: DVec3,
    conns: &[DVec3],
    skeleton: &[Vec<DVec3>],
    master: &View,
    align: Align,
    face: FaceRule,
) -> PartCamera {
    if g.tris.is_empty() {
        return PartCamera {
            view: View::new(master.direction, master.up, center),
            dropped: None,
            view_axis: 0,
            rotation: 0.0,
            align,
            front: false,
            repeat_of: None,
            mirror_of: None,
        };
    }
    let dropped = dropped_axis(&g.axes, skeleton);
    let (s, front) = view_axis(g, dropped, face, master);
    // the thesis' face rule keeps B.6's half-space sign as printed, even for a top
    let d = master_side(g.axes[s], master, matches!(face, FaceRule::Front { .. }));
    let initial = View::new(d, field_up(d, master), center);
    let least_squares = || up_rotation(&initial, center, conns, master, g.diagonal);
    let (alpha, align) = match align {
        // BoxAligned is only ever reported, never asked for: it is upright's steep case
        Align::Upright | Align::BoxAligned => {
            let in_order = |t: f64, strict: bool| {
                keeps_order(&turned(&initial, t), center, conns, master, g.diagonal, strict)
            };
            match upright_alpha(&initial) {
                Some(up) if in_order(up, false) => (up, Align::Upright),
                // a view that shows the vertical is never drawn upside down: where least
                // squares would turn the world's up below the page's horizontal (a bed frame
                // seen end on, its connections one behind the other), the upright turn is the
                // lesser harm to the left-right order
                Some(up) => {
                    let ls = least_squares();
                    if turned(&initial, ls).up.z < 0.0 {
                        (up, Align::Upright)
                    } else {
                        (ls, Align::LeastSquares)
                    }
                }
                None => {
                    let ls = least_squares();
                    box_aligned_turns(&initial, &g.axes, s, ls)
                        .into_iter()
                        .find(|&t| in_order(t, true))
                        .map_or((ls, Align::LeastSquares), |t| (t, Align::BoxAligned))
                }
            }
        }
        Align::LeastSquares => (least_squares(), Align::LeastSquares),
        Align::ThesisAverage => (
            thesis_average(&initial, center, conns, master, g.diagonal),
            Align::ThesisAverage,
        ),
    };
    PartCamera {
        view: turned(&initial, alpha),
        dropped: dropped.map(|k| g.axes[k]),
        view_axis: s,
        rotation: alpha,
        align,
        front,
        repeat_of: None,
        mirror_of: None,
    }
}

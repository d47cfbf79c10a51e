//! `cameras`: the master camera (thesis sec 4.3.2, appendix A.1, B.2-B.3) and one orthographic
//! camera per part (sec 4.3.3, 4.3.5, B.4-B.7), with repeated and mirrored parts given
//! consistent cameras.
//!
//! **Master.** Up is the object's z axis; `candidates` eyes are spaced evenly on the ring
//! around the mesh's bounding-box centre at z = 0 (B.2), azimuth counted about z from the
//! thesis' final master position, eye at -y (azimuth 0), toward +x (azimuth 90). Each
//! candidate is rendered with [`crate::ortho`] into one fixed square frame, the bounding
//! sphere's diameter in `resolution` px (so pixel counts compare across views, as in
//! Secord et al. 2011, where the object fits a unit sphere), and scored by one viewpoint
//! attribute of appendix A.1; the largest score wins, the smallest azimuth on ties (scores
//! within 1e-9 relative). The thesis then turns object and camera so the master looks from
//! -y; we keep mesh coordinates and store the master's direction instead.
//!
//! Attributes (A.1; where it leaves a detail open we follow Secord et al. 2011, "Perceptual
//! models of viewpoint preference"). Depth is normalised over the bounding sphere,
//! `(depth + r) / 2r` in [0, 1].
//! - `projected-area` (a1): covered pixels / all pixels.
//! - `surface-visibility` (a2): area of the triangles whose centroid's depth is within 0.01
//!   (normalised; A.1 names no threshold) of the depth buffer at its pixel, / total area.
//! - `viewpoint-entropy` (a3): -Σ p log2 p over each visible triangle's share of the image's
//!   pixels and the background's share (A.1 prints the sum without the minus sign; Secord and
//!   Vázquez et al. define the entropy, which is positive).
//! - `silhouette-length` (a4, the default): A.1's pixel runs, see [`silhouette_length`].
//! - `silhouette-curvature` (a5) and `silhouette-curvature-extrema` (a6): over the contours
//!   of the coverage (A.1 uses OpenCV's findContours, with every angle made non-zero; we use
//!   the potrace optimal polygon of [`crate::trace`], whose vertices are exactly the turning
//!   points), Σ |turning angle| and Σ angle² / arc length (arc = mean of the two adjacent
//!   edges, px), Secord's ∫|κ| and ∫κ².
//! - `max-depth` (a7): the largest normalised depth of a covered pixel.
//! - `depth-distribution` (a8): `1 - Σ_i val_i² / |B|` over |B| = 32 bins (A.1 gives no
//!   count) of the covered pixels' normalised depths.
//! - `above-preference` (a12): `exp(-(φ - 67.5°)² / 45²)` with φ the eye's angle from the
//!   top pole (so the maximum is 22.5° above the equator, as A.1 says). Constant on the
//!   ring, so it always picks azimuth 0: it exists for comparison.
//!
//! **Parts.** Per part: a PCA frame of its surface (B.4). We take the covariance of the
//! area-weighted surface (exact second moments of the triangles) rather than of the raw
//! vertices: on meshes with uneven tessellation (a densely rounded rim on a coarse plank)
//! the vertex covariance follows the tessellation, the surface's does not, and it makes
//! repeated parts with different tessellations comparable. The PCA-aligned bounding box of
//! the vertices (B.5) gives the face areas. Of the three axes the one the skeleton's
//! segments align with most is dropped (sec 4.3.3: the least length-weighted mean angle
//! between segment and axis; B.6 prints an argmax of that angle, which contradicts 4.3.3
//! and its own "sides that align well with the skeleton", and cannot decide for a straight
//! skeleton, so we follow 4.3.3); a part without skeleton length drops none. Of the rest the
//! axis of the larger box face is the view axis, its sign chosen so the camera's eye is on
//! the master's side (direction·master.direction > 0; when perpendicular, looking down,
//! then along the master's right). The up vector starts from B.7's vector field (Lopes et
//! al.), evaluated in the thesis' frame (master's right, master's direction, z), then the
//! camera turns about its view axis so that for every connection point a_ij the horizontal
//! offset v·x'_j (v = a_ij - c̄_j) equals the master's w = v·x_M (4.3.5): per connection the
//! smaller of the two solving rotations (|w| larger than the projected |v| clamps to the
//! nearest); with several connections the angle is the least-squares fit of all offsets (see `up_rotation`).
//! The camera's centre is c̄_j from the parts graph.
//!
//! **Repeats** (beyond the thesis, whose failures include two identical earpieces drawn from
//! different views). Parts with the same area, PCA spreads and radial histogram of surface
//! samples (within `repeat_tolerance`) are compared by the rigid motions that map one PCA
//! frame onto the other (sign flips, and turns about the distinct axis when two spreads are
//! equal); a motion is accepted when the RMS nearest-sample distance both ways is within
//! `repeat_tolerance` of the part's box diagonal plus one sample spacing. A part matching an
//! earlier, non-repeated part gets `repeat_of` and that part's camera mapped through the
//! motion (so both render alike, up to translation); with `mirrors` on, a part matching only
//! by a reflection gets `mirror_of` and the mirrored camera (its picture is the mirror image
//! of the other's). Among matching motions one putting the eye on the master's side wins.

use glam::{DMat3, DVec3};
use ndarray::{Array2, Array3};
use rayon::prelude::*;
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::ortho::{self, Frame, View, NONE};
use crate::sheet::r6;
use crate::trace;

const ATTRIBUTES: &[&str] = &[
    "silhouette-length",
    "projected-area",
    "surface-visibility",
    "viewpoint-entropy",
    "silhouette-curvature",
    "silhouette-curvature-extrema",
    "max-depth",
    "depth-distribution",
    "above-preference",
];

pub const KIND: NodeKind = NodeKind {
    name: "cameras",
    version: 1,
    doc: "the master camera (longest silhouette on the ring) and a PCA camera per part, repeats alike",
    inputs: &[
        PortSpec::new("mesh", PortType::Mesh, "the mesh with its named parts"),
        PortSpec::new(
            "graph",
            PortType::Data,
            "the part graph (parts: centres; edges: connection points)",
        ),
        PortSpec::new("skeleton", PortType::Data, "per part, its skeleton polylines"),
    ],
    outputs: &[
        PortSpec::new(
            "cameras",
            PortType::Data,
            "master camera with every candidate's score, and per part its camera, dropped axis, repeat",
        ),
        PortSpec::new(
            "master-view",
            PortType::Image,
            "the mesh from the master camera, parts in distinct greys with outlines",
        ),
        PortSpec::new(
            "part-views",
            PortType::Image,
            "each part alone from its own camera, a grid in part order, numbered from 0",
        ),
    ],
    params: &[
        ParamSpec {
            name: "candidates",
            ty: ParamType::Int { min: 1, max: 720 },
            default: Default::Int(36),
            unit: "",
            doc: "master camera positions on the ring, evenly spaced from azimuth 0 (eye at -y)",
        },
        ParamSpec {
            name: "attribute",
            ty: ParamType::Choice(ATTRIBUTES),
            default: Default::Choice("silhouette-length"),
            unit: "",
            doc: "the viewpoint attribute (thesis appendix A.1) the master camera maximises",
        },
        ParamSpec {
            name: "resolution",
            ty: ParamType::Int { min: 16, max: 4096 },
            default: Default::Int(256),
            unit: "px",
            doc: "raster size of the bounding sphere when scoring, and of the master view",
        },
        ParamSpec {
            name: "view_size",
            ty: ParamType::Int { min: 16, max: 2048 },
            default: Default::Int(160),
            unit: "px",
            doc: "size of each part's cell in the part-views picture",
        },
        ParamSpec {
            name: "repeats",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "detect parts that are rigid copies of an earlier part and give them its camera",
        },
        ParamSpec {
            name: "mirrors",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "also detect mirror images of an earlier part and give them the mirrored camera",
        },
        ParamSpec {
            name: "repeat_tolerance",
            ty: ParamType::Float { min: 0.0, max: 0.25 },
            default: Default::Float(0.02),
            unit: "",
            doc: "how far repeated parts may differ, as a share of the part's box diagonal",
        },
    ],
    run,
};

/// A unit-scale vector for the JSON: components below 1e-9 (rounding noise of rotations)
/// written as 0, the rest to 6 digits.
fn j3(v: DVec3) -> Json {
    let c = |x: f64| if x.abs() < 1e-9 { 0.0 } else { r6(x) };
    json!([c(v.x), c(v.y), c(v.z)])
}

/// A camera as JSON like [`View::to_json`], with rounding noise of unit vectors dropped.
fn camera_json(v: &View) -> Json {
    let mut j = v.to_json();
    for (key, x) in [("direction", v.direction), ("up", v.up), ("right", v.right)] {
        j[key] = j3(x);
    }
    j
}

// ---------------------------------------------------------------------------------------
// Inputs

fn read_v3(v: &Json, what: &str) -> Result<DVec3, NodeError> {
    crate::ortho::vec3_from_json(v, what).map_err(NodeError::new)
}

/// Per part (mesh order): its centre c̄_j and its connection points a_ij.
struct GraphIn {
    center: Vec<DVec3>,
    connections: Vec<Vec<DVec3>>,
}

fn part_index(names: &[String], name: &str) -> Option<usize> {
    names.iter().position(|n| n == name)
}

fn read_graph(g: &Json, names: &[String]) -> Result<GraphIn, NodeError> {
    let pg = crate::part_graph::read(g, names, |name| part_index(names, name))?;
    let mut connections = vec![Vec::new(); names.len()];
    for (i, j, point) in pg.edges {
        connections[i].push(point);
        connections[j].push(point);
    }
    Ok(GraphIn {
        center: pg.centers,
        connections,
    })
}

/// Per part (mesh order): its skeleton polylines.
fn read_skeleton(s: &Json, names: &[String]) -> Result<Vec<Vec<Vec<DVec3>>>, NodeError> {
    let parts = s.get("parts").and_then(Json::as_array).ok_or_else(|| {
        NodeError::new("skeleton: no `parts` array (wire the `skeleton` output of a skeleton node)")
    })?;
    let mut out = vec![None; names.len()];
    for p in parts {
        let name = p
            .get("name")
            .and_then(Json::as_str)
            .ok_or_else(|| NodeError::new("skeleton: a part has no `name`"))?;
        let i = part_index(names, name)
            .ok_or_else(|| NodeError::new(format!("skeleton: part {name:?} is not a part of the mesh")))?;
        let mut lines = Vec::new();
        for (k, l) in p
            .get("polylines")
            .and_then(Json::as_array)
            .into_iter()
            .flatten()
            .enumerate()
        {
            let pts = l
                .as_array()
                .ok_or_else(|| {
                    NodeError::new(format!("skeleton: polyline {k} of part {name:?} is not an array"))
                })?
                .iter()
                .map(|q| read_v3(q, &format!("skeleton: a point of polyline {k} of part {name:?}")))
                .collect::<Result<Vec<_>, _>>()?;
            lines.push(pts);
        }
        out[i] = Some(lines);
    }
    out.into_iter()
        .zip(names)
        .map(|(l, n)| l.ok_or_else(|| NodeError::new(format!("skeleton: the mesh's part {n:?} is missing"))))
        .collect()
}

// ---------------------------------------------------------------------------------------
// Master camera

/// The whole mesh with what the attributes need per triangle.
struct Scene<'a> {
    mesh: &'a Mesh,
    tris: Vec<u32>,
    area: Vec<f64>,
    centroid: Vec<DVec3>,
    center: DVec3,
    radius: f64,
}

fn triangle_points(mesh: &Mesh, t: usize) -> [DVec3; 3] {
    mesh.triangles[t].map(|v| ortho::vertex(mesh, v))
}

fn triangle_area(p: [DVec3; 3]) -> f64 {
    0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length()
}

fn scene(mesh: &Mesh) -> Result<Scene<'_>, NodeError> {
    if mesh.triangles.is_empty() {
        return Err(NodeError::new("the mesh has no triangles"));
    }
    ortho::check_indices(mesh)?;
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for t in &mesh.triangles {
        for &v in t {
            let p = ortho::vertex(mesh, v);
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(NodeError::new("the mesh has a vertex that is not a finite point"));
    }
    let center = 0.5 * (lo + hi);
    let radius = mesh
        .triangles
        .iter()
        .flatten()
        .map(|&v| (ortho::vertex(mesh, v) - center).length())
        .fold(0.0, f64::max);
    if radius <= 0.0 {
        return Err(NodeError::new(
            "the mesh has no extent (all its vertices coincide)",
        ));
    }
    let (area, centroid) = (0..mesh.triangles.len())
        .map(|t| {
            let p = triangle_points(mesh, t);
            (triangle_area(p), (p[0] + p[1] + p[2]) / 3.0)
        })
        .unzip();
    Ok(Scene {
        mesh,
        tris: (0..mesh.triangles.len() as u32).collect(),
        area,
        centroid,
        center,
        radius,
    })
}

/// The candidate camera at an azimuth (degrees; 0 = eye at -y, 90 = eye at +x), up = z.
fn ring_view(center: DVec3, azimuth_deg: f64) -> View {
    let a = azimuth_deg.to_radians();
    let eye = DVec3::new(a.sin(), -a.cos(), 0.0);
    View::new(-eye, DVec3::Z, center)
}

/// A.1's silhouette length (a4) of a coverage mask, in pixels.
///
/// Limit pixels are object pixels with a background pixel among their 4 neighbours (outside
/// the mask is background). Row by row, each maximal run of l > 1 consecutive limit pixels
/// contributes sqrt(l² + 1) when exactly one of its two ends faces background along the row
/// (the outline leaves the row diagonally there: one step of a staircase), else l (a straight
/// stretch, both ends turning the same way); its pixels are then taken out. Column by column
/// the remaining limit pixels are counted the same way, runs of any length. This is our
/// reading of A.1's "if only the first or only the last sequence pixel has a b_pixel
/// neighbour": it measures straight edges as their length and 1:k staircases as their
/// hypotenuses (a disc of radius R gives about 2πR).
pub fn silhouette_length(cov: &Array2<bool>) -> f64 {
    let (h, w) = cov.dim();
    let obj = |r: isize, c: isize| {
        r >= 0 && c >= 0 && (r as usize) < h && (c as usize) < w && cov[[r as usize, c as usize]]
    };
    let mut limit = Array2::from_shape_fn((h, w), |(r, c)| {
        let (r, c) = (r as isize, c as isize);
        obj(r, c) && (!obj(r - 1, c) || !obj(r + 1, c) || !obj(r, c - 1) || !obj(r, c + 1))
    });
    let contribution = |l: usize, first_bg: bool, last_bg: bool| {
        let l = l as f64;
        if first_bg != last_bg {
            (l * l + 1.0).sqrt()
        } else {
            l
        }
    };
    let mut total = 0.0;
    for r in 0..h {
        let mut c = 0;
        while c < w {
            if !limit[[r, c]] {
                c += 1;
                continue;
            }
            let start = c;
            while c < w && limit[[r, c]] {
                c += 1;
            }
            let l = c - start;
            if l > 1 {
                let (ri, s, e) = (r as isize, start as isize, c as isize);
                total += contribution(l, !obj(ri, s - 1), !obj(ri, e));
                for k in start..c {
                    limit[[r, k]] = false;
                }
            }
        }
    }
    for c in 0..w {
        let mut r = 0;
        while r < h {
            if !limit[[r, c]] {
                r += 1;
                continue;
            }
            let start = r;
            while r < h && limit[[r, c]] {
                r += 1;
            }
            let (ci, s, e) = (c as isize, start as isize, r as isize);
            total += contribution(r - start, !obj(s - 1, ci), !obj(e, ci));
        }
    }
    total
}

/// Σ |turning angle| and Σ angle² / arc length over the contours of a coverage mask.
fn silhouette_curvature(cov: &Array2<bool>) -> (f64, f64) {
    let opts = trace::TraceOptions {
        turdsize: 0.0,
        ..trace::TraceOptions::default()
    };
    let (mut sum, mut extrema) = (0.0, 0.0);
    for poly in trace::polygons(cov, &opts) {
        let p = &poly.points;
        let n = p.len();
        if n < 3 {
            continue;
        }
        for i in 0..n {
            let (a, b, c) = (p[(i + n - 1) % n], p[i], p[(i + 1) % n]);
            let u = [b[0] - a[0], b[1] - a[1]];
            let v = [c[0] - b[0], c[1] - b[1]];
            let (lu, lv) = (u[0].hypot(u[1]), v[0].hypot(v[1]));
            if lu <= 0.0 || lv <= 0.0 {
                continue;
            }
            let angle = (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1]).abs();
            sum += angle;
            extrema += angle * angle / (0.5 * (lu + lv));
        }
    }
    (sum, extrema)
}

/// A.1's above preference (a12) of an eye direction (from the centre toward the eye).
fn above_preference(eye: DVec3) -> f64 {
    let elevation = (eye.z / eye.length()).clamp(-1.0, 1.0).asin().to_degrees();
    let from_pole = 90.0 - elevation;
    (-(from_pole - 67.5).powi(2) / (45.0f64 * 45.0)).exp()
}

const DEPTH_BINS: usize = 32;

/// The attribute's score of one view, rendered into the fixed frame of the bounding sphere.
fn score(scene: &Scene, view: &View, attribute: &str, resolution: usize) -> f64 {
    if attribute == "above-preference" {
        return above_preference(-view.direction);
    }
    let r = scene.radius;
    let frame = Frame::fit([-r, -r, r, r], resolution, 1);
    let raster = ortho::rasterize(scene.mesh, &scene.tris, view, &frame);
    let total = (frame.width * frame.height) as f64;
    let norm = |d: f32| ((d as f64 + r) / (2.0 * r)).clamp(0.0, 1.0);
    match attribute {
        "projected-area" => raster.triangle.iter().filter(|&&t| t != NONE).count() as f64 / total,
        "surface-visibility" => {
            let mut visible = 0.0;
            let mut all = 0.0;
            for &t in &scene.tris {
                let a = scene.area[t as usize];
                all += a;
                let p = view.project(scene.centroid[t as usize]);
                let (c, row) = frame.to_pixel(p.x, p.y);
                if c < 0.0 || row < 0.0 || c >= frame.width as f64 || row >= frame.height as f64 {
                    continue;
                }
                let d = raster.depth[[row as usize, c as usize]];
                if d.is_finite() && ((p.z - d as f64) / (2.0 * r)).abs() < 0.01 {
                    visible += a;
                }
            }
            if all > 0.0 {
                visible / all
            } else {
                0.0
            }
        }
        "viewpoint-entropy" => {
            let mut ids: Vec<u32> = raster.triangle.iter().copied().filter(|&t| t != NONE).collect();
            ids.sort_unstable();
            let background = total - ids.len() as f64;
            let mut h = 0.0;
            let mut i = 0;
            while i < ids.len() {
                let mut j = i;
                while j < ids.len() && ids[j] == ids[i] {
                    j += 1;
                }
                let p = (j - i) as f64 / total;
                h -= p * p.log2();
                i = j;
            }
            if background > 0.0 {
                let p = background / total;
                h -= p * p.log2();
            }
            h
        }
        "silhouette-length" => silhouette_length(&raster.coverage()),
        "silhouette-curvature" => silhouette_curvature(&raster.coverage()).0,
        "silhouette-curvature-extrema" => silhouette_curvature(&raster.coverage()).1,
        "max-depth" => raster
            .depth
            .iter()
            .filter(|d| d.is_finite())
            .map(|&d| norm(d))
            .fold(0.0, f64::max),
        "depth-distribution" => {
            let mut bins = [0usize; DEPTH_BINS];
            let mut n = 0usize;
            for &d in raster.depth.iter().filter(|d| d.is_finite()) {
                let b = ((norm(d) * DEPTH_BINS as f64) as usize).min(DEPTH_BINS - 1);
                bins[b] += 1;
                n += 1;
            }
            if n == 0 {
                return 0.0;
            }
            let sum: f64 = bins.iter().map(|&b| (b as f64 / n as f64).powi(2)).sum();
            1.0 - sum / DEPTH_BINS as f64
        }
        _ => unreachable!("attribute {attribute:?} is declared but not scored"),
    }
}

struct Master {
    view: View,
    azimuth: f64,
    score: f64,
    candidates: Vec<(f64, f64)>,
}

fn master_camera(scene: &Scene, attribute: &str, n: usize, resolution: usize) -> Master {
    let candidates: Vec<(f64, f64)> = (0..n)
        .into_par_iter()
        .map(|k| {
            let az = 360.0 * k as f64 / n as f64;
            (
                az,
                score(scene, &ring_view(scene.center, az), attribute, resolution),
            )
        })
        .collect();
    let mut best = 0;
    for (k, &(_, s)) in candidates.iter().enumerate() {
        let b = candidates[best].1;
        if s > b + 1e-9 * b.abs().max(1e-12) {
            best = k;
        }
    }
    let (azimuth, score) = candidates[best];
    Master {
        view: ring_view(scene.center, azimuth),
        azimuth,
        score,
        candidates,
    }
}

// ---------------------------------------------------------------------------------------
// Part frames

/// The geometry of one part: area-weighted centroid and PCA frame, box extents along the
/// frame, and deterministic surface samples (for repeats).
struct PartGeom {
    tris: Vec<u32>,
    area: f64,
    centroid: DVec3,
    axes: [DVec3; 3],
    /// Standard deviations of the surface along the axes (sqrt of the eigenvalues).
    spread: [f64; 3],
    /// Length of the PCA-aligned bounding box along each axis.
    extents: [f64; 3],
    diagonal: f64,
    samples: Vec<DVec3>,
}

const SAMPLES: usize = 2048;
const COARSE_STRIDE: usize = 4;

fn part_geom(mesh: &Mesh, tris: Vec<u32>, want_samples: bool) -> PartGeom {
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
fn surface_samples(pts: &[[DVec3; 3]], areas: &[f64], total: f64, n: usize) -> Vec<DVec3> {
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
fn dropped_axis(axes: &[DVec3; 3], polylines: &[Vec<DVec3>]) -> Option<usize> {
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
fn field_up(d: DVec3, master: &View) -> DVec3 {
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
fn wrap(a: f64) -> f64 {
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
fn up_rotation(view: &View, center: DVec3, connections: &[DVec3], master: &View, scale: f64) -> f64 {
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
fn turned(view: &View, alpha: f64) -> View {
    let up = view.up * alpha.cos() + view.right * alpha.sin();
    View::new(view.direction, up, view.center)
}

/// The sign of a part's view axis that puts the eye on the master's side.
fn master_side(e: DVec3, master: &View) -> DVec3 {
    for (axis, want) in [(master.direction, 1.0), (DVec3::Z, -1.0), (master.right, 1.0)] {
        let d = e.dot(axis);
        if d.abs() > 1e-6 {
            return if d * want > 0.0 { e } else { -e };
        }
    }
    e
}

struct PartCamera {
    view: View,
    dropped: Option<DVec3>,
    view_axis: usize,
    rotation: f64,
    repeat_of: Option<usize>,
    mirror_of: Option<usize>,
}

fn part_camera(
    g: &PartGeom,
    center: DVec3,
    conns: &[DVec3],
    skeleton: &[Vec<DVec3>],
    master: &View,
) -> PartCamera {
    if g.tris.is_empty() {
        return PartCamera {
            view: View::new(master.direction, master.up, center),
            dropped: None,
            view_axis: 0,
            rotation: 0.0,
            repeat_of: None,
            mirror_of: None,
        };
    }
    let dropped = dropped_axis(&g.axes, skeleton);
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
    let d = master_side(g.axes[s], master);
    let initial = View::new(d, field_up(d, master), center);
    let alpha = up_rotation(&initial, center, conns, master, g.diagonal);
    PartCamera {
        view: turned(&initial, alpha),
        dropped: dropped.map(|k| g.axes[k]),
        view_axis: s,
        rotation: alpha,
        repeat_of: None,
        mirror_of: None,
    }
}

// ---------------------------------------------------------------------------------------
// Repeated parts

const HIST_BINS: usize = 16;

fn radial_histogram(g: &PartGeom, rmax: f64) -> [f64; HIST_BINS] {
    let mut h = [0.0; HIST_BINS];
    if g.samples.is_empty() || rmax <= 0.0 {
        return h;
    }
    for p in &g.samples {
        let b = (((*p - g.centroid).length() / rmax) * HIST_BINS as f64) as usize;
        h[b.min(HIST_BINS - 1)] += 1.0;
    }
    let n = g.samples.len() as f64;
    h.map(|x| x / n)
}

/// Whether two parts may be copies: similar area, PCA spreads and radial histograms.
fn similar(a: &PartGeom, b: &PartGeom, tol: f64) -> bool {
    if a.samples.is_empty() || b.samples.is_empty() {
        return false;
    }
    let slack = 3.0 * tol.max(1e-3);
    if (a.area - b.area).abs() > slack * a.area.max(b.area) {
        return false;
    }
    let smax = a.spread[0].max(b.spread[0]);
    // each spread within the slack of itself (thin sides count), plus a little of the largest
    if (0..3)
        .any(|k| (a.spread[k] - b.spread[k]).abs() > slack * a.spread[k].max(b.spread[k]) + 0.01 * tol * smax)
    {
        return false;
    }
    let reach = |g: &PartGeom| {
        g.samples
            .iter()
            .map(|p| (*p - g.centroid).length())
            .fold(0.0, f64::max)
    };
    let rmax = reach(a).max(reach(b)) * 1.0001;
    let (ha, hb) = (radial_histogram(a, rmax), radial_histogram(b, rmax));
    let l1: f64 = ha.iter().zip(&hb).map(|(x, y)| (x - y).abs()).sum();
    l1 <= 0.25 + 5.0 * tol
}

/// RMS distance from each of `from` (mapped by `m`) to its nearest point of `to`.
fn rms_nearest(from: &[DVec3], to: &[DVec3], m: impl Fn(DVec3) -> DVec3) -> f64 {
    if from.is_empty() || to.is_empty() {
        return f64::INFINITY;
    }
    let mut sum = 0.0;
    for &p in from {
        let q = m(p);
        let d = to
            .iter()
            .map(|&t| (t - q).length_squared())
            .fold(f64::INFINITY, f64::min);
        sum += d;
    }
    (sum / from.len() as f64).sqrt()
}

/// A rigid or mirror motion p -> rot (p - ca) + cb mapping part a onto part b.
#[derive(Clone, Copy, Debug)]
struct Motion {
    rot: DMat3,
    error: f64,
}

/// Proper (rigid) and improper (mirror) motions.
type Motions = (Vec<Motion>, Vec<Motion>);

/// The motions that map part `a` onto part `b` within the tolerance, proper ones first, each
/// group by increasing error.
fn matching_motions(a: &PartGeom, b: &PartGeom, tol: f64) -> Motions {
    let ea = DMat3::from_cols(a.axes[0], a.axes[1], a.axes[2]);
    let eb = DMat3::from_cols(b.axes[0], b.axes[1], b.axes[2]);
    // when two spreads are equal the frame is free to turn about the third axis
    let s = a.spread;
    let close = |i: usize, j: usize| (s[i] - s[j]).abs() <= 0.05 * s[0].max(1e-300);
    let free = if close(0, 1) {
        Some(2)
    } else if close(1, 2) {
        Some(0)
    } else {
        None
    };
    let turns: Vec<DMat3> = match free {
        None => vec![DMat3::IDENTITY],
        Some(k) => {
            let axis = [DVec3::X, DVec3::Y, DVec3::Z][k];
            (0..36)
                .map(|i| DMat3::from_axis_angle(axis, (i as f64 * 10.0).to_radians()))
                .collect()
        }
    };
    let mut cands = Vec::new();
    for turn in &turns {
        for flips in 0..8u32 {
            let f = DVec3::new(
                if flips & 1 != 0 { -1.0 } else { 1.0 },
                if flips & 2 != 0 { -1.0 } else { 1.0 },
                if flips & 4 != 0 { -1.0 } else { 1.0 },
            );
            cands.push(eb * *turn * DMat3::from_diagonal(f) * ea.transpose());
        }
    }
    let coarse_a: Vec<DVec3> = a.samples.iter().step_by(COARSE_STRIDE * 4).copied().collect();
    let coarse_b: Vec<DVec3> = b.samples.iter().step_by(COARSE_STRIDE).copied().collect();
    let mut scored: Vec<(f64, usize)> = cands
        .iter()
        .enumerate()
        .map(|(i, r)| {
            (
                rms_nearest(&coarse_a, &coarse_b, |p| *r * (p - a.centroid) + b.centroid),
                i,
            )
        })
        .collect();
    scored.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let spacing = (a.area.max(b.area) / SAMPLES as f64).sqrt();
    let limit = tol * a.diagonal.max(b.diagonal) + spacing;
    let sub_a: Vec<DVec3> = a.samples.iter().step_by(COARSE_STRIDE).copied().collect();
    let sub_b: Vec<DVec3> = b.samples.iter().step_by(COARSE_STRIDE).copied().collect();
    let (mut proper, mut mirror) = (Vec::new(), Vec::new());
    let (mut np, mut nm) = (0, 0);
    for &(coarse, i) in &scored {
        if coarse > 3.0 * limit || (np >= 4 && nm >= 4) {
            break;
        }
        let r = cands[i];
        let is_proper = r.determinant() > 0.0;
        if (is_proper && np >= 4) || (!is_proper && nm >= 4) {
            continue;
        }
        let inv = r.transpose();
        let e1 = rms_nearest(&sub_a, &b.samples, |p| r * (p - a.centroid) + b.centroid);
        let e2 = rms_nearest(&sub_b, &a.samples, |p| inv * (p - b.centroid) + a.centroid);
        let error = e1.max(e2);
        if is_proper {
            np += 1;
        } else {
            nm += 1;
        }
        if error <= limit {
            let m = Motion { rot: r, error };
            if is_proper {
                proper.push(m);
            } else {
                mirror.push(m);
            }
        }
    }
    let by_error = |x: &Motion, y: &Motion| x.error.total_cmp(&y.error);
    proper.sort_by(by_error);
    mirror.sort_by(by_error);
    (proper, mirror)
}

/// Gives every part that repeats (or mirrors) an earlier, original part that part's camera
/// mapped through the motion.
fn assign_repeats(
    geoms: &[PartGeom],
    cams: &mut [PartCamera],
    centers: &[DVec3],
    master: &View,
    tol: f64,
    mirrors: bool,
) {
    let n = geoms.len();
    let pairs: Vec<(usize, usize)> = (0..n)
        .flat_map(|j| (0..j).map(move |i| (i, j)))
        .filter(|&(i, j)| similar(&geoms[i], &geoms[j], tol))
        .collect();
    let matches: Vec<((usize, usize), Motions)> = pairs
        .par_iter()
        .map(|&(i, j)| ((i, j), matching_motions(&geoms[i], &geoms[j], tol)))
        .collect();
    for j in 0..n {
        let mut found = None;
        for ((i, jj), (proper, mirror)) in &matches {
            if *jj != j || cams[*i].repeat_of.is_some() || cams[*i].mirror_of.is_some() {
                continue;
            }
            if !proper.is_empty() {
                found = Some((*i, proper, false));
                break;
            }
            if mirrors && !mirror.is_empty() && found.is_none() {
                found = Some((*i, mirror, true));
            }
        }
        let Some((i, motions, is_mirror)) = found else {
            continue;
        };
        let src = cams[i].view;
        let on_side = |m: &Motion| (m.rot * src.direction).dot(master.direction) > 1e-9;
        let m = motions.iter().find(|m| on_side(m)).unwrap_or(&motions[0]);
        let d = m.rot * src.direction;
        let u = m.rot * src.up;
        // View::new keeps right = direction × up: for a reflection that makes the picture
        // the mirror image of the original's
        let (dropped, axis, rotation) = (
            cams[i].dropped.map(|e| m.rot * e),
            cams[i].view_axis,
            cams[i].rotation,
        );
        let cam = &mut cams[j];
        cam.view = View::new(d, u, centers[j]);
        cam.dropped = dropped;
        cam.view_axis = axis;
        cam.rotation = rotation;
        if is_mirror {
            cam.mirror_of = Some(i);
        } else {
            cam.repeat_of = Some(i);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Pictures

/// A distinct grey for part p (golden-ratio spacing in [0.35, 0.9]).
fn part_grey(p: u32) -> f64 {
    0.35 + 0.55 * (p as f64 * 0.618_033_988_749_894_9).fract()
}

/// Renders triangles into an RGB picture: parts in their greys shaded by the facing of
/// their triangles, outlines (silhouette and part borders) black, background white.
fn shaded(mesh: &Mesh, tris: &[u32], view: &View, frame: &Frame) -> Array3<f32> {
    let raster = ortho::rasterize(mesh, tris, view, frame);
    let parts = raster.part_ids(mesh);
    let (h, w) = (frame.height, frame.width);
    let mut img = Array3::from_elem((h, w, 3), 1.0f32);
    for r in 0..h {
        for c in 0..w {
            let t = raster.triangle[[r, c]];
            if t == NONE {
                continue;
            }
            let p = triangle_points(mesh, t as usize);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            let g = part_grey(parts[[r, c]]) * (0.55 + 0.45 * n.dot(view.direction).abs());
            let here = parts[[r, c]];
            let border = [(0isize, 1isize), (1, 0), (0, -1), (-1, 0)]
                .iter()
                .any(|&(dr, dc)| {
                    let (rr, cc) = (r as isize + dr, c as isize + dc);
                    if rr < 0 || cc < 0 || rr >= h as isize || cc >= w as isize {
                        return true;
                    }
                    let other = parts[[rr as usize, cc as usize]];
                    // draw part borders once, on the lower id's side
                    other == NONE || (other != here && here < other)
                });
            let v = if border { 0.0 } else { g as f32 };
            for k in 0..3 {
                img[[r, c, k]] = v;
            }
        }
    }
    img
}

/// 3x5 digit glyphs, rows top to bottom, bit 2 = leftmost column.
fn digit(d: u32) -> [u8; 5] {
    match d {
        0 => [7, 5, 5, 5, 7],
        1 => [2, 6, 2, 2, 7],
        2 => [7, 1, 7, 4, 7],
        3 => [7, 1, 7, 1, 7],
        4 => [5, 5, 7, 1, 1],
        5 => [7, 4, 7, 1, 7],
        6 => [7, 4, 7, 5, 7],
        7 => [7, 1, 1, 1, 1],
        8 => [7, 5, 7, 5, 7],
        _ => [7, 5, 7, 1, 7],
    }
}

fn draw_number(img: &mut Array3<f32>, x0: usize, y0: usize, n: usize, scale: usize) {
    let (h, w, _) = img.dim();
    for (i, ch) in n.to_string().chars().enumerate() {
        let g = digit(ch.to_digit(10).unwrap_or(0));
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let (x, y) = (x0 + (i * 4 + col) * scale + dx, y0 + row * scale + dy);
                        if x < w && y < h {
                            for k in 0..3 {
                                img[[y, x, k]] = 0.0;
                            }
                        }
                    }
                }
            }
        }
    }
}

fn to_image(rgb: Array3<f32>) -> Image {
    Image { rgb, alpha: None }
}

fn part_views(mesh: &Mesh, geoms: &[PartGeom], cams: &[PartCamera], cell: usize) -> Array3<f32> {
    let n = geoms.len().max(1);
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    let (w, h) = (cols * cell + cols + 1, rows * cell + rows + 1);
    let mut img = Array3::from_elem((h, w, 3), 1.0f32);
    // thin grey grid
    for y in 0..h {
        for x in 0..w {
            if x % (cell + 1) == 0 || y % (cell + 1) == 0 {
                for k in 0..3 {
                    img[[y, x, k]] = 0.75;
                }
            }
        }
    }
    let margin = (cell / 16).max(2);
    let tiles: Vec<Option<Array3<f32>>> = geoms
        .par_iter()
        .zip(cams)
        .map(|(g, cam)| {
            if g.tris.is_empty() {
                return None;
            }
            let b = ortho::bounds(mesh, &g.tris, &cam.view);
            let frame = Frame::fit(b, cell.saturating_sub(2 * margin).max(1), margin);
            Some(shaded(mesh, &g.tris, &cam.view, &frame))
        })
        .collect();
    let scale = (cell / 64).max(1);
    for (p, tile) in tiles.iter().enumerate() {
        let (cx, cy) = ((p % cols) * (cell + 1) + 1, (p / cols) * (cell + 1) + 1);
        if let Some(t) = tile {
            let (th, tw, _) = t.dim();
            let (ox, oy) = (cx + cell.saturating_sub(tw) / 2, cy + cell.saturating_sub(th) / 2);
            for y in 0..th.min(cell) {
                for x in 0..tw.min(cell) {
                    for k in 0..3 {
                        img[[oy + y, ox + x, k]] = t[[y, x, k]];
                    }
                }
            }
        }
        draw_number(&mut img, cx + scale, cy + scale, p, scale);
    }
    img
}

// ---------------------------------------------------------------------------------------
// Node

struct Computed {
    master: Master,
    geoms: Vec<PartGeom>,
    cams: Vec<PartCamera>,
}

fn compute(mesh: &Mesh, graph: &Json, skeleton: &Json, params: &Params) -> Result<Computed, NodeError> {
    let n = params.int("candidates")?.max(1) as usize;
    let attribute = params.choice("attribute")?.to_string();
    if !ATTRIBUTES.contains(&attribute.as_str()) {
        return Err(NodeError::new(format!("unknown attribute {attribute:?}")));
    }
    let resolution = params.int("resolution")?.max(1) as usize;
    let repeats = params.bool("repeats")?;
    let mirrors = params.bool("mirrors")?;
    let tol = params.float("repeat_tolerance")?;
    let sc = scene(mesh)?;
    let g = read_graph(graph, &mesh.part_names)?;
    let sk = read_skeleton(skeleton, &mesh.part_names)?;
    let master = master_camera(&sc, &attribute, n, resolution);
    let tris = ortho::part_triangles(mesh);
    let geoms: Vec<PartGeom> = tris
        .into_par_iter()
        .map(|t| part_geom(mesh, t, repeats))
        .collect();
    let mut cams: Vec<PartCamera> = (0..geoms.len())
        .into_par_iter()
        .map(|p| part_camera(&geoms[p], g.center[p], &g.connections[p], &sk[p], &master.view))
        .collect();
    if repeats {
        assign_repeats(&geoms, &mut cams, &g.center, &master.view, tol, mirrors);
    }
    Ok(Computed { master, geoms, cams })
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let mesh = inputs.mesh("mesh")?;
    let res = params.int("resolution")?.max(1) as u64 + 2;
    // each candidate being scored holds a depth and a triangle buffer (and a mask)
    ctx.limits
        .check_raster("a master camera candidate's raster", res, res, 9 * 2)?;
    let c = compute(mesh, inputs.data("graph")?, inputs.data("skeleton")?, params)?;
    let names = &mesh.part_names;
    let mut master = camera_json(&c.master.view);
    master["attribute"] = json!(params.choice("attribute")?);
    master["score"] = json!(r6(c.master.score));
    master["azimuth_deg"] = json!(r6(c.master.azimuth));
    master["candidates"] = c
        .master
        .candidates
        .iter()
        .map(|&(a, s)| json!({ "azimuth_deg": r6(a), "score": r6(s) }))
        .collect();
    let parts: Vec<Json> = c
        .cams
        .iter()
        .zip(&c.geoms)
        .enumerate()
        .map(|(p, (cam, g))| {
            let mut j = camera_json(&cam.view);
            j["name"] = json!(names[p]);
            j["repeat_of"] = json!(cam.repeat_of.map(|i| names[i].clone()));
            j["mirror_of"] = json!(cam.mirror_of.map(|i| names[i].clone()));
            j["dropped_axis"] = json!(cam.dropped.map(j3));
            j["axes"] = json!(g.axes.map(j3));
            j["extents"] = json!(g.extents.map(r6));
            j["view_axis"] = json!(cam.view_axis);
            j["up_rotation_deg"] = json!(r6(cam.rotation.to_degrees()));
            j
        })
        .collect();
    let cameras = json!({ "master": master, "parts": parts });
    let resolution = params.int("resolution")?.max(1) as usize;
    let all: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
    let frame = Frame::fit(ortho::bounds(mesh, &all, &c.master.view), resolution, 4);
    let master_view = shaded(mesh, &all, &c.master.view, &frame);
    let cell = params.int("view_size")?.max(16) as usize;
    let cols = (mesh.part_names.len().max(1) as f64).sqrt().ceil() as u64;
    let rows = (mesh.part_names.len().max(1) as u64).div_ceil(cols);
    ctx.limits.check_raster(
        "the part-views picture",
        cols * (cell as u64 + 1),
        rows * (cell as u64 + 1),
        12,
    )?;
    let views = part_views(mesh, &c.geoms, &c.cams, cell);
    let mut out = Outputs::new();
    out.insert("cameras", Value::Data(cameras));
    out.insert("master-view", Value::Image(to_image(master_view)));
    out.insert("part-views", Value::Image(to_image(views)));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinds::layout::tests::boxes_in_parts as boxes;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    /// Applies p -> f(p) to the vertices of part `part`.
    fn transform_part(m: &mut Mesh, part: u32, f: impl Fn(DVec3) -> DVec3) {
        let mut moved = vec![false; m.vertices.len()];
        for (t, tri) in m.triangles.iter().enumerate() {
            if m.triangle_parts[t] != part {
                continue;
            }
            for &v in tri {
                if !moved[v as usize] {
                    moved[v as usize] = true;
                    let p = f(ortho::vertex(m, v));
                    m.vertices[v as usize] = [p.x as f32, p.y as f32, p.z as f32];
                }
            }
        }
    }

    /// Reverses the winding of part `part` (after a reflection).
    fn flip_part(m: &mut Mesh, part: u32) {
        for (t, tri) in m.triangles.iter_mut().enumerate() {
            if m.triangle_parts[t] == part {
                tri.swap(1, 2);
            }
        }
    }

    fn params(over: &[(&str, ParamValue)]) -> Params {
        let mut p = KIND.default_params();
        for (k, v) in over {
            p.insert(k.to_string(), v.clone());
        }
        Params::new(p)
    }

    fn run_kind(kind: &NodeKind, inputs: Vec<(&'static str, Value)>, over: &[(&str, ParamValue)]) -> Outputs {
        let mut p = kind.default_params();
        for (k, v) in over {
            p.insert(k.to_string(), v.clone());
        }
        let inputs = Inputs::new(
            inputs
                .into_iter()
                .map(|(k, v)| (k, Arc::new(v)))
                .collect::<BTreeMap<_, _>>(),
        );
        (kind.run)(&inputs, &Params::new(p), &Context::default()).unwrap()
    }

    /// The graph of a mesh from the parts node, and a skeleton of one straight segment per
    /// part along the given direction through its centroid (or none).
    fn graph_of(m: &Mesh) -> Json {
        let out = run_kind(
            &crate::kinds::parts::KIND,
            vec![("mesh", Value::Mesh(m.clone()))],
            &[],
        );
        match &out["graph"] {
            Value::Data(d) => d.clone(),
            _ => unreachable!(),
        }
    }

    fn line_skeleton(m: &Mesh, lines: &[Option<(DVec3, DVec3)>]) -> Json {
        let parts: Vec<Json> = m
            .part_names
            .iter()
            .zip(lines)
            .map(|(n, l)| {
                let polylines: Vec<Json> = l
                    .iter()
                    .map(|(a, b)| json!([a.to_array(), b.to_array()]))
                    .collect();
                json!({ "name": n, "polylines": polylines })
            })
            .collect();
        json!({ "parts": parts })
    }

    fn cams(m: &Mesh, skeleton: &Json, over: &[(&str, ParamValue)]) -> Computed {
        compute(m, &graph_of(m), skeleton, &params(over)).unwrap()
    }

    fn disc(r: f64, n: usize) -> Array2<bool> {
        let c = n as f64 / 2.0;
        Array2::from_shape_fn((n, n), |(y, x)| {
            ((x as f64 + 0.5 - c).powi(2) + (y as f64 + 0.5 - c).powi(2)).sqrt() <= r
        })
    }

    #[test]
    fn silhouette_length_measures_known_outlines() {
        // a square of side 50: four straight edges, corners counted once
        let sq = Array2::from_shape_fn((80, 80), |(y, x)| (10..60).contains(&x) && (20..70).contains(&y));
        let l = silhouette_length(&sq);
        assert!((l - 200.0).abs() <= 4.0, "square: {l}");
        // a disc of radius 40: about its perimeter
        let l = silhouette_length(&disc(40.0, 100));
        let want = std::f64::consts::TAU * 40.0;
        assert!((l - want).abs() < 0.04 * want, "disc: {l} vs {want}");
        // a diamond (square turned 45 degrees) of side 30·sqrt(2): diagonal steps count sqrt 2
        let d = Array2::from_shape_fn((80, 80), |(y, x)| {
            (x as f64 + 0.5 - 40.0).abs() + (y as f64 + 0.5 - 40.0).abs() <= 30.0
        });
        let l = silhouette_length(&d);
        let want = 4.0 * 30.0 * 2f64.sqrt();
        assert!((l - want).abs() < 0.05 * want, "diamond: {l} vs {want}");
        // a rectangle twice as long: twice the long edges
        let r = Array2::from_shape_fn((40, 120), |(y, x)| {
            (10..110).contains(&x) && (10..30).contains(&y)
        });
        assert!((silhouette_length(&r) - 240.0).abs() <= 4.0);
        assert_eq!(silhouette_length(&Array2::from_elem((5, 5), false)), 0.0);
    }

    #[test]
    fn master_looks_at_the_long_side_of_an_elongated_box() {
        let m = boxes(&[(0, [-2.0, -0.5, -0.5], [2.0, 0.5, 0.5])], &["bar"]);
        let sk = line_skeleton(
            &m,
            &[Some((DVec3::new(-2.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0)))],
        );
        let c = cams(&m, &sk, &[]);
        let cand = &c.master.candidates;
        assert_eq!(cand.len(), 36);
        // the silhouette is a rectangle 1 high and 4|cos a| + |sin a| wide: its length
        // peaks at a = atan(1/4) = 14 degrees, so of the 10-degree steps 10 wins (190 ties,
        // the smaller azimuth wins); every score matches that outline's length in pixels
        assert_eq!(c.master.azimuth, 10.0);
        let r = DVec3::new(2.0, 0.5, 0.5).length();
        let pixel = 2.0 * r / 256.0;
        for &(az, s) in cand {
            let a = az.to_radians();
            let want = 2.0 * (4.0 * a.cos().abs() + a.sin().abs() + 1.0) / pixel;
            assert!(
                (s - want).abs() < 0.02 * want + 4.0,
                "azimuth {az}: {s} vs {want}"
            );
        }
        assert!(
            (cand[19].1 - cand[1].1).abs() < 1e-9 * cand[1].1,
            "symmetric views score alike"
        );
        assert!(cand[0].1 > 2.0 * cand[9].1, "the long side beats the end");
        assert!((c.master.view.up - DVec3::Z).length() < 1e-9);
        let eye = -c.master.view.direction;
        assert!((eye - DVec3::new(10f64.to_radians().sin(), -10f64.to_radians().cos(), 0.0)).length() < 1e-9);
        // every attribute gives finite scores
        for a in ATTRIBUTES {
            let c = cams(
                &m,
                &sk,
                &[
                    ("attribute", ParamValue::Choice(a.to_string())),
                    ("candidates", ParamValue::Int(8)),
                ],
            );
            assert!(c.master.candidates.iter().all(|s| s.1.is_finite()), "{a}");
            // at 45-degree steps: the front is the widest and longest outline; from 45 the
            // eye sees the front and an end (5 of 18 area units) instead of the front alone;
            // above preference is constant on the ring
            let want = match *a {
                "projected-area" | "silhouette-length" | "above-preference" => Some(0.0),
                "surface-visibility" => Some(45.0),
                _ => None,
            };
            if let Some(w) = want {
                assert_eq!(c.master.azimuth, w, "{a}");
            }
            if *a == "surface-visibility" {
                assert!((c.master.score - 5.0 / 18.0).abs() < 0.02, "{}", c.master.score);
            }
        }
    }

    #[test]
    fn long_thin_parts_are_seen_across_their_length() {
        // a post along z and a rail along x, touching; skeletons along their lengths
        let m = boxes(
            &[
                (0, [-0.1, -0.1, 0.0], [0.1, 0.1, 3.0]),
                (1, [0.1, -0.05, 2.0], [2.1, 0.05, 2.3]),
            ],
            &["post", "rail"],
        );
        let sk = line_skeleton(
            &m,
            &[
                Some((DVec3::new(0.0, 0.0, 0.1), DVec3::new(0.0, 0.0, 2.9))),
                Some((DVec3::new(0.2, 0.0, 2.15), DVec3::new(2.0, 0.0, 2.15))),
            ],
        );
        let c = cams(&m, &sk, &[]);
        let post = &c.cams[0];
        assert!(
            post.view.direction.z.abs() < 1e-6,
            "post seen across: {:?}",
            post.view.direction
        );
        assert!(post.dropped.unwrap().z.abs() > 0.999);
        let rail = &c.cams[1];
        assert!(
            rail.view.direction.x.abs() < 1e-6,
            "rail seen across: {:?}",
            rail.view.direction
        );
        // the rail's largest face is its 2 x 0.3 side (normal y), not its 2 x 0.1 top
        assert!(rail.view.direction.y.abs() > 0.999, "{:?}", rail.view.direction);
        for cam in &c.cams {
            assert!(
                cam.view.direction.dot(c.master.view.direction) >= -1e-9,
                "eye on the master's side"
            );
        }
        // without a skeleton the larger face wins: the post's end is small, so still across
        let none = line_skeleton(&m, &[None, None]);
        let c = cams(&m, &none, &[]);
        assert!(c.cams[0].dropped.is_none());
        assert!(c.cams[0].view.direction.z.abs() < 1e-6);
    }

    /// A chiral part: arms of lengths 3, 2 and 1.5 from a corner along +x, +y, +z.
    fn tripod(part: usize) -> Vec<(usize, [f64; 3], [f64; 3])> {
        vec![
            (part, [0.0, 0.0, 0.0], [3.0, 0.4, 0.4]),
            (part, [0.0, 0.4, 0.0], [0.4, 2.0, 0.4]),
            (part, [0.0, 0.0, 0.4], [0.4, 0.4, 1.5]),
        ]
    }

    fn render_mask(m: &Mesh, p: usize, view: &View, size: [f64; 2], pixel: f64) -> Array2<bool> {
        let tris = &ortho::part_triangles(m)[p];
        let b = ortho::bounds(m, tris, view);
        let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
        let (w, h) = (
            (size[0] / pixel).ceil() as usize + 4,
            (size[1] / pixel).ceil() as usize + 4,
        );
        let frame = Frame {
            x0: cx - 0.5 * w as f64 * pixel,
            y_top: cy + 0.5 * h as f64 * pixel,
            pixel,
            width: w,
            height: h,
        };
        ortho::rasterize(m, tris, view, &frame).coverage()
    }

    #[test]
    fn a_rotated_copy_is_a_repeat_and_renders_alike() {
        let mut list = tripod(0);
        list.extend(tripod(1));
        let mut m = boxes(&list, &["a", "b"]);
        let rot = DMat3::from_rotation_z(90f64.to_radians());
        let shift = DVec3::new(6.0, 1.0, 0.5);
        transform_part(&mut m, 1, |p| rot * p + shift);
        let sk = line_skeleton(&m, &[None, None]);
        let c = cams(&m, &sk, &[]);
        assert_eq!(c.cams[1].repeat_of, Some(0));
        assert_eq!(c.cams[1].mirror_of, None);
        assert_eq!(c.cams[0].repeat_of, None);
        let (va, vb) = (c.cams[0].view, c.cams[1].view);
        let ba = ortho::bounds(&m, &ortho::part_triangles(&m)[0], &va);
        let size = [ba[2] - ba[0], ba[3] - ba[1]];
        let pixel = size[0].max(size[1]) / 128.0;
        let (ma, mb) = (
            render_mask(&m, 0, &va, size, pixel),
            render_mask(&m, 1, &vb, size, pixel),
        );
        assert_eq!(ma.dim(), mb.dim());
        let differ = ma.iter().zip(&mb).filter(|(a, b)| a != b).count();
        let area = ma.iter().filter(|&&a| a).count();
        assert!(area > 1000, "{area}");
        assert!(differ <= 20, "{differ} pixels differ of {area}");
        // with repeats off the copy gets its own camera and no repeat
        let c = cams(&m, &sk, &[("repeats", ParamValue::Bool(false))]);
        assert_eq!(c.cams[1].repeat_of, None);
        // a different part is not a repeat
        let mut other = tripod(0);
        other.push((1, [5.0, 0.0, 0.0], [8.0, 0.4, 0.4]));
        other.push((1, [5.0, 0.4, 0.0], [5.4, 2.0, 0.4]));
        other.push((1, [5.0, 0.0, 0.4], [5.4, 0.4, 2.5]));
        let m = boxes(&other, &["a", "b"]);
        let c = cams(&m, &line_skeleton(&m, &[None, None]), &[]);
        assert_eq!((c.cams[1].repeat_of, c.cams[1].mirror_of), (None, None));
    }

    #[test]
    fn a_mirror_image_is_not_a_repeat_but_a_mirror() {
        let mut list = tripod(0);
        list.extend(tripod(1));
        let mut m = boxes(&list, &["left", "right"]);
        transform_part(&mut m, 1, |p| DVec3::new(-p.x - 1.0, p.y, p.z));
        flip_part(&mut m, 1);
        let sk = line_skeleton(&m, &[None, None]);
        let c = cams(&m, &sk, &[]);
        assert_eq!(c.cams[1].repeat_of, None, "a reflection is not a rigid motion");
        assert_eq!(c.cams[1].mirror_of, Some(0));
        // the mirrored camera draws the mirror image: flip one mask left-right to compare
        let (va, vb) = (c.cams[0].view, c.cams[1].view);
        let ba = ortho::bounds(&m, &ortho::part_triangles(&m)[0], &va);
        let size = [ba[2] - ba[0], ba[3] - ba[1]];
        let pixel = size[0].max(size[1]) / 128.0;
        let ma = render_mask(&m, 0, &va, size, pixel);
        let mb = render_mask(&m, 1, &vb, size, pixel);
        let w = ma.dim().1;
        let differ = (0..ma.dim().0)
            .flat_map(|y| (0..w).map(move |x| (y, x)))
            .filter(|&(y, x)| ma[[y, x]] != mb[[y, w - 1 - x]])
            .count();
        assert!(differ <= 20, "{differ}");
        let c = cams(&m, &sk, &[("mirrors", ParamValue::Bool(false))]);
        assert_eq!((c.cams[1].repeat_of, c.cams[1].mirror_of), (None, None));
    }

    fn chair() -> Mesh {
        let mut list = vec![
            (0, [-0.5, -0.5, 0.0], [0.5, 0.5, 0.1]),
            (1, [-0.5, 0.4, 0.1], [0.5, 0.5, 1.0]),
        ];
        for (k, (x, y)) in [(-0.45, -0.45), (0.45, -0.45), (-0.45, 0.45), (0.45, 0.45)]
            .iter()
            .enumerate()
        {
            list.push((2 + k, [x - 0.04, y - 0.04, -0.9], [x + 0.04, y + 0.04, 0.0]));
        }
        boxes(&list, &["seat", "back", "leg0", "leg1", "leg2", "leg3"])
    }

    fn chair_skeleton(m: &Mesh) -> Json {
        let mut lines = vec![
            Some((DVec3::new(-0.45, 0.0, 0.05), DVec3::new(0.45, 0.0, 0.05))),
            Some((DVec3::new(-0.45, 0.45, 0.55), DVec3::new(0.45, 0.45, 0.55))),
        ];
        for (x, y) in [(-0.45, -0.45), (0.45, -0.45), (-0.45, 0.45), (0.45, 0.45)] {
            lines.push(Some((DVec3::new(x, y, -0.85), DVec3::new(x, y, -0.05))));
        }
        line_skeleton(m, &lines)
    }

    #[test]
    fn cameras_are_orthonormal_and_connections_line_up() {
        let m = chair();
        let graph = graph_of(&m);
        let c = compute(&m, &graph, &chair_skeleton(&m), &params(&[])).unwrap();
        let gi = read_graph(&graph, &m.part_names).unwrap();
        for cam in c.cams.iter().map(|c| c.view).chain([c.master.view]) {
            assert!((cam.direction.length() - 1.0).abs() < 1e-9);
            assert!((cam.up.length() - 1.0).abs() < 1e-9);
            assert!(cam.up.dot(cam.direction).abs() < 1e-9);
            assert!((cam.right - cam.direction.cross(cam.up)).length() < 1e-9);
        }
        // the legs repeat the first leg
        for k in 3..6 {
            assert_eq!(c.cams[k].repeat_of, Some(2), "{k}");
        }
        // a part with one connection: its horizontal offset to it is the master's
        for p in [1, 2] {
            let view = c.cams[p].view;
            assert_eq!(gi.connections[p].len(), 1);
            let v = gi.connections[p][0] - gi.center[p];
            let w = v.dot(c.master.view.right);
            let rho = v.dot(view.right).hypot(v.dot(view.up));
            if w.abs() <= rho {
                assert!((v.dot(view.right) - w).abs() < 1e-6 * rho.max(1e-9), "part {p}");
            }
        }
    }

    #[test]
    fn field_up_is_z_for_the_master_direction_and_horizontal_views() {
        let master = ring_view(DVec3::ZERO, 30.0);
        assert!((field_up(master.direction, &master) - DVec3::Z).length() < 1e-12);
        assert!((field_up(master.right, &master) - DVec3::Z).length() < 1e-12);
        let up = field_up(-DVec3::Z, &master);
        assert!(up.dot(DVec3::Z).abs() < 1e-12 && (up.length() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn output_is_the_same_on_any_thread_count() {
        let m = chair();
        let sk = chair_skeleton(&m);
        let inputs = vec![
            ("mesh", Value::Mesh(m.clone())),
            ("graph", Value::Data(graph_of(&m))),
            ("skeleton", Value::Data(sk)),
        ];
        let once = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| run_kind(&KIND, inputs.clone(), &[("candidates", ParamValue::Int(12))]))
        };
        let (a, b) = (once(1), once(3));
        assert_eq!(a, b);
        match (&a["master-view"], &a["part-views"]) {
            (Value::Image(mv), Value::Image(pv)) => {
                assert!(mv.width().max(mv.height()) >= 256 && pv.width() > 160);
                assert!(mv.rgb.iter().any(|&x| x == 0.0), "outlines drawn");
            }
            _ => panic!("images expected"),
        }
        let Value::Data(j) = &a["cameras"] else { panic!() };
        assert_eq!(j["master"]["candidates"].as_array().unwrap().len(), 12);
        assert_eq!(j["parts"][3]["repeat_of"], json!("leg0"));
        assert!(View::from_json(&j["parts"][0]).is_ok());
    }

    #[test]
    fn bad_inputs_say_what_is_wrong() {
        let m = chair();
        let graph = graph_of(&m);
        let e = compute(&m, &json!({}), &chair_skeleton(&m), &params(&[]))
            .err()
            .unwrap();
        assert!(e.message.contains("graph"), "{}", e.message);
        let e = compute(&m, &graph, &json!({"parts": []}), &params(&[]))
            .err()
            .unwrap();
        assert!(e.message.contains("\"seat\" is missing"), "{}", e.message);
    }

    // ------------------------------------------------------------------ real meshes

    fn load(file: &str) -> Option<Mesh> {
        let path = format!("/work/shared/data/meshes/{file}");
        let Ok(bytes) = std::fs::read(&path) else {
            eprintln!("skipping: {path} is not present");
            return None;
        };
        let file = ParamValue::File(FileInput {
            path: path.clone(),
            bytes: Arc::new(bytes),
            hash: String::new(),
        });
        let out = run_kind(&crate::kinds::load_mesh::KIND, vec![], &[("path", file)]);
        match out.get("mesh") {
            Some(Value::Mesh(m)) => Some(m.clone()),
            _ => None,
        }
    }

    fn skeleton_of(m: &Mesh) -> Json {
        let kind = crate::find("skeleton").expect("the skeleton kind is registered");
        let out = run_kind(kind, vec![("mesh", Value::Mesh(m.clone()))], &[]);
        match &out["skeleton"] {
            Value::Data(d) => d.clone(),
            _ => unreachable!(),
        }
    }

    #[test]
    fn sunglasses_temples_and_earhooks_are_mirror_pairs() {
        let Some(m) = load("khronos_SunglassesKhronos.glb") else {
            return;
        };
        let c = cams(&m, &skeleton_of(&m), &[]);
        let name = |i: Option<usize>| i.map(|i| m.part_names[i].as_str());
        let report: Vec<String> = (0..m.part_names.len())
            .map(|p| {
                format!(
                    "{}: repeat_of {:?} mirror_of {:?}",
                    m.part_names[p],
                    name(c.cams[p].repeat_of),
                    name(c.cams[p].mirror_of)
                )
            })
            .collect();
        eprintln!("{}", report.join("\n"));
        let find = |n: &str| m.part_names.iter().position(|x| x == n).unwrap();
        for (a, b) in [("EarhookRight", "EarhookLeft"), ("TempleRight", "TempleLeft")] {
            let cam = &c.cams[find(b)];
            assert!(
                cam.repeat_of == Some(find(a)) || cam.mirror_of == Some(find(a)),
                "{b} should repeat or mirror {a}"
            );
        }
    }

    /// `cargo test --release -p stylfab-nodes --lib kinds::cameras -- --ignored --nocapture`
    #[test]
    #[ignore]
    fn chess_board_timing() {
        let Some(m) = load("sketchfab_chess_board_179k.glb") else {
            return;
        };
        let t0 = std::time::Instant::now();
        let graph = graph_of(&m);
        let t1 = std::time::Instant::now();
        let sk = skeleton_of(&m);
        let t2 = std::time::Instant::now();
        let inputs = vec![
            ("mesh", Value::Mesh(m.clone())),
            ("graph", Value::Data(graph)),
            ("skeleton", Value::Data(sk)),
        ];
        let out = run_kind(&KIND, inputs, &[]);
        let t3 = std::time::Instant::now();
        eprintln!(
            "chess board, {} triangles, {} threads: parts {:.3} s, skeleton {:.3} s, cameras {:.3} s, total {:.3} s",
            m.triangles.len(),
            rayon::current_num_threads(),
            (t1 - t0).as_secs_f64(),
            (t2 - t1).as_secs_f64(),
            (t3 - t2).as_secs_f64(),
            (t3 - t0).as_secs_f64()
        );
        // where the time goes, and how close the look-alike parts come
        let t = std::time::Instant::now();
        let sc = scene(&m).unwrap();
        let master = master_camera(&sc, "silhouette-length", 36, 256);
        let t4 = std::time::Instant::now();
        let geoms: Vec<PartGeom> = ortho::part_triangles(&m)
            .into_par_iter()
            .map(|t| part_geom(&m, t, true))
            .collect();
        let t5 = std::time::Instant::now();
        let all: Vec<u32> = (0..m.triangles.len() as u32).collect();
        let frame = Frame::fit(ortho::bounds(&m, &all, &master.view), 256, 4);
        let _ = shaded(&m, &all, &master.view, &frame);
        let t6 = std::time::Instant::now();
        eprintln!(
            "master {:.3} s, part frames and samples {:.3} s, master view {:.3} s",
            (t4 - t).as_secs_f64(),
            (t5 - t4).as_secs_f64(),
            (t6 - t5).as_secs_f64()
        );
        for (p, g) in geoms.iter().enumerate() {
            eprintln!("{} area {:.4} spread {:?}", m.part_names[p], g.area, g.spread);
        }
        for i in 0..geoms.len() {
            for j in i + 1..geoms.len() {
                if similar(&geoms[i], &geoms[j], 0.02) {
                    let (pr, mi) = matching_motions(&geoms[i], &geoms[j], 0.02);
                    eprintln!(
                        "similar {} {}: proper {:?} mirror {:?}",
                        m.part_names[i],
                        m.part_names[j],
                        pr.first().map(|x| x.error),
                        mi.first().map(|x| x.error)
                    );
                }
            }
        }
        let Value::Data(j) = &out["cameras"] else { panic!() };
        for p in j["parts"].as_array().unwrap() {
            eprintln!(
                "{} repeat_of {} mirror_of {}",
                p["name"], p["repeat_of"], p["mirror_of"]
            );
        }
    }
}

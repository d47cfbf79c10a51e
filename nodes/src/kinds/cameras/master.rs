//! The master camera of `cameras`: the ring of candidate views and the viewpoint attributes of
//! thesis appendix A.1 that score them (sec 4.3.2, B.2-B.3).

use glam::DVec3;
use ndarray::Array2;
use rayon::prelude::*;

use crate::api::*;
use crate::ortho::{self, Frame, View, NONE};
use crate::trace;

/// The whole mesh with what the attributes need per triangle.
pub(super) struct Scene<'a> {
    pub(super) mesh: &'a Mesh,
    pub(super) tris: Vec<u32>,
    /// Per part, its triangles.
    pub(super) part_tris: Vec<Vec<u32>>,
    pub(super) area: Vec<f64>,
    pub(super) centroid: Vec<DVec3>,
    pub(super) center: DVec3,
    pub(super) radius: f64,
}

pub(super) fn triangle_points(mesh: &Mesh, t: usize) -> [DVec3; 3] {
    mesh.triangles[t].map(|v| ortho::vertex(mesh, v))
}

pub(super) fn triangle_area(p: [DVec3; 3]) -> f64 {
    0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length()
}

pub(super) fn scene(mesh: &Mesh) -> Result<Scene<'_>, NodeError> {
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
        part_tris: ortho::part_triangles(mesh),
        area,
        centroid,
        center,
        radius,
    })
}

/// The candidate camera at an azimuth (degrees; 0 = eye at -y, 90 = eye at +x), up = z.
pub(super) fn ring_view(center: DVec3, azimuth_deg: f64) -> View {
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
pub(super) fn silhouette_curvature(cov: &Array2<bool>) -> (f64, f64) {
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
pub(super) fn above_preference(eye: DVec3) -> f64 {
    let elevation = (eye.z / eye.length()).clamp(-1.0, 1.0).asin().to_degrees();
    let from_pole = 90.0 - elevation;
    (-(from_pole - 67.5).powi(2) / (45.0f64 * 45.0)).exp()
}

pub(super) const DEPTH_BINS: usize = 32;

/// A part is seen in a view when at least this share of it shows (`part-visibility`).
pub(super) const SEEN_SHARE: f64 = 0.5;

/// A part no candidate shows more of than this is inside another (a filament in a bulb).
pub(super) const INSIDE_SHARE: f64 = 0.05;

/// Per part, its pixels in `view` with the whole mesh drawn, and rendered alone, in the
/// bounding sphere's frame.
pub(super) fn part_pixels(scene: &Scene, view: &View, resolution: usize) -> Vec<(usize, usize)> {
    let r = scene.radius;
    let frame = Frame::fit([-r, -r, r, r], resolution, 1);
    let raster = ortho::rasterize(scene.mesh, &scene.tris, view, &frame);
    let n = scene.part_tris.len();
    let mut visible = vec![0usize; n];
    for &t in raster.triangle.iter().filter(|&&t| t != NONE) {
        if let Some(&p) = scene.mesh.triangle_parts.get(t as usize) {
            if (p as usize) < n {
                visible[p as usize] += 1;
            }
        }
    }
    scene
        .part_tris
        .iter()
        .zip(&visible)
        .map(|(tris, &seen)| {
            let alone = ortho::rasterize(scene.mesh, tris, view, &frame)
                .triangle
                .iter()
                .filter(|&&t| t != NONE)
                .count();
            (seen, alone)
        })
        .collect()
}

/// Per part, the share of it a view shows: its visible pixels there over the most pixels
/// it covers alone in any candidate (so a door seen edge on shows little of itself); `None`
/// for a part too small to cover a pixel anywhere.
pub(super) fn part_shares(pixels: &[(usize, usize)], most: &[usize]) -> Vec<Option<f64>> {
    pixels
        .iter()
        .zip(most)
        .map(|(&(seen, _), &most)| (most > 0).then(|| (seen as f64 / most as f64).min(1.0)))
        .collect()
}

/// `part-visibility` (ours): the mean over the parts not `inside` of how much of each
/// shows, counted up to [`SEEN_SHARE`] (a part half seen is seen), plus the silhouette length
/// as a share of a hundred times the frame (a tie-break, A.1's a4): the view that shows
/// every part, and among those the one with the longest outline.
pub(super) fn part_visibility_score(
    shares: &[Option<f64>],
    inside: &[bool],
    silhouette: f64,
    resolution: usize,
) -> f64 {
    let counted: Vec<f64> = shares
        .iter()
        .zip(inside)
        .filter(|(s, &i)| !i && s.is_some())
        .map(|(s, _)| (s.unwrap_or(0.0) / SEEN_SHARE).min(1.0))
        .collect();
    let mean = if counted.is_empty() {
        0.0
    } else {
        counted.iter().sum::<f64>() / counted.len() as f64
    };
    mean + silhouette / (100.0 * resolution as f64)
}

/// The attribute's score of one view, rendered into the fixed frame of the bounding sphere.
pub(super) fn score(scene: &Scene, view: &View, attribute: &str, resolution: usize) -> f64 {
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

/// One candidate: its azimuth, its attribute's score, and per part its pixels seen and
/// alone ([`part_pixels`]).
type Scored = (f64, f64, Vec<(usize, usize)>);

pub(super) struct Master {
    pub(super) view: View,
    pub(super) azimuth: f64,
    pub(super) score: f64,
    pub(super) candidates: Vec<(f64, f64)>,
    /// With `part-visibility`: per part, the share of it the master view shows, and whether
    /// no candidate shows it (inside another part).
    pub(super) parts: Option<Vec<(Option<f64>, bool)>>,
}

/// The master camera: the best scored of `n` candidates on the ring, or, `fixed`, the view at
/// that azimuth (degrees, scored too); every candidate's score is kept either way.
pub(super) fn master_camera(
    scene: &Scene,
    attribute: &str,
    n: usize,
    resolution: usize,
    fixed: Option<f64>,
) -> Master {
    let by_parts = attribute == "part-visibility";
    let score = |view: &View| {
        score(
            scene,
            view,
            if by_parts { "silhouette-length" } else { attribute },
            resolution,
        )
    };
    // per candidate: the attribute's score (the silhouette's, for part-visibility), and the
    // parts' pixels
    let scored: Vec<Scored> = (0..n)
        .into_par_iter()
        .map(|k| {
            let az = 360.0 * k as f64 / n as f64;
            let view = ring_view(scene.center, az);
            let pixels = if by_parts {
                part_pixels(scene, &view, resolution)
            } else {
                Vec::new()
            };
            (az, score(&view), pixels)
        })
        .collect();
    let parts = scene.part_tris.len();
    let most: Vec<usize> = (0..parts)
        .map(|p| {
            scored
                .iter()
                .map(|c| c.2.get(p).map_or(0, |x| x.1))
                .max()
                .unwrap_or(0)
        })
        .collect();
    let shares: Vec<Vec<Option<f64>>> = scored.iter().map(|c| part_shares(&c.2, &most)).collect();
    let inside: Vec<bool> = (0..parts)
        .map(|p| by_parts && most[p] > 0 && shares.iter().all(|s| s[p].unwrap_or(0.0) <= INSIDE_SHARE))
        .collect();
    let total = |silhouette: f64, shares: &[Option<f64>]| {
        if by_parts {
            part_visibility_score(shares, &inside, silhouette, resolution)
        } else {
            silhouette
        }
    };
    let candidates: Vec<(f64, f64)> = scored
        .iter()
        .zip(&shares)
        .map(|(c, s)| (c.0, total(c.1, s)))
        .collect();
    let mut best = 0;
    for (k, &(_, s)) in candidates.iter().enumerate() {
        let b = candidates[best].1;
        if s > b + 1e-9 * b.abs().max(1e-12) {
            best = k;
        }
    }
    let (azimuth, score, shares) = match fixed {
        Some(az) => {
            let az = az.rem_euclid(360.0);
            let view = ring_view(scene.center, az);
            let shares = if by_parts {
                part_shares(&part_pixels(scene, &view, resolution), &most)
            } else {
                Vec::new()
            };
            (az, total(score(&view), &shares), shares)
        }
        None => (candidates[best].0, candidates[best].1, shares[best].clone()),
    };
    Master {
        view: ring_view(scene.center, azimuth),
        azimuth,
        score,
        candidates,
        parts: by_parts.then(|| shares.into_iter().zip(inside).collect()),
    }
}

//! Repeated and mirrored parts for `cameras`: parts that are rigid (or mirror) copies of an
//! earlier part get that part's camera mapped through the motion.

use glam::{DMat3, DVec3};
use rayon::prelude::*;

use super::part::{wrap, PartCamera, PartGeom, COARSE_STRIDE, SAMPLES};
use crate::ortho::View;

pub(super) const HIST_BINS: usize = 16;

/// An up vector with at least this vertical component points up (within 60° of the world
/// vertical); a repeat whose mapped up points as far down is turned the right way up.
const UPRIGHT_Z: f64 = 0.5;

pub(super) fn radial_histogram(g: &PartGeom, rmax: f64) -> [f64; HIST_BINS] {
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
pub(super) fn similar(a: &PartGeom, b: &PartGeom, tol: f64) -> bool {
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
pub(super) fn rms_nearest(from: &[DVec3], to: &[DVec3], m: impl Fn(DVec3) -> DVec3) -> f64 {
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
pub(super) struct Motion {
    pub(super) rot: DMat3,
    pub(super) error: f64,
}

/// Proper (rigid) and improper (mirror) motions.
pub(super) type Motions = (Vec<Motion>, Vec<Motion>);

/// The motions that map part `a` onto part `b` within the tolerance, proper ones first, each
/// group by increasing error.
pub(super) fn matching_motions(a: &PartGeom, b: &PartGeom, tol: f64) -> Motions {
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
pub(super) fn assign_repeats(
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
        let (dropped, axis, rotation, align, front) = (
            cams[i].dropped.map(|e| m.rot * e),
            cams[i].view_axis,
            cams[i].rotation,
            cams[i].align,
            cams[i].front,
        );
        // a motion that turns the part over (a door that repeats its neighbour turned 180°
        // about its own normal) turns the camera over too: the copy is drawn the right way
        // up, its picture the original's turned a half turn, so the two sit side by side
        // on the sheet as in the object, not one on the other
        let upside_down = src.up.z > UPRIGHT_Z && u.z < -UPRIGHT_Z;
        let (u, rotation) = if upside_down {
            (-u, wrap(rotation + std::f64::consts::PI))
        } else {
            (u, rotation)
        };
        let cam = &mut cams[j];
        cam.view = View::new(d, u, centers[j]);
        cam.dropped = dropped;
        cam.view_axis = axis;
        cam.rotation = rotation;
        cam.align = align;
        cam.front = front;
        if is_mirror {
            cam.mirror_of = Some(i);
        } else {
            cam.repeat_of = Some(i);
        }
    }
}

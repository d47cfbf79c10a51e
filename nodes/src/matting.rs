//! KNN matting (Chen, Li & Tang, "KNN Matting", CVPR 2012 / TPAMI 2013): spreading sparse known
//! values to every pixel along a graph that links each pixel to its nearest neighbours in a
//! colour-and-position feature space.
//!
//! As in the authors' reference code (which the defocus map of Zhang et al. 2016 reuses):
//! - pixel `i` has the feature `f_i = [R, G, B, y s, x s]`, colours in [0, 1] and
//!   `s = level / sqrt(w² + h²)`, so a larger level keeps the links more local;
//! - each pixel is linked to its `neighbors` nearest pixels (Euclidean distance of the
//!   features) and then to its `weak_neighbors` nearest pixels in a second search whose spatial
//!   part is scaled by `weak_scale` (0.01): weak spatial coherence, links to far pixels of the
//!   same colour;
//! - a link weighs `max(1 - ‖f_i - f_j‖₁ / 5, 0)` (5 = 3 colour + 2 spatial dimensions), with
//!   the spatial part of the features scaled by `weak_scale` once more (the reference code
//!   divides the spatial columns by 100 after each search and weighs the links with the
//!   result, `level x 10⁻⁴`: the weights are essentially colour similarities);
//! - the affinity `A` is the sum of every link and its transpose, `D = diag(A 1)` and the
//!   Laplacian `L = D - A`; with the known values `v` and the confidence mask
//!   `m = diag(v > threshold)`, the result solves `(L + λ m) x = λ m v` by preconditioned
//!   conjugate gradient (see [`crate::sparse`]).
//!
//! Two deliberate differences from the reference code: the neighbour search is exact (the
//! reference's VLFeat kd-tree stops after `2 x neighbours` comparisons) and excludes the pixel
//! itself (the reference's search returns it as its own first neighbour, a self-link the
//! Laplacian cancels, so its 10 neighbours are 9 and its weak neighbour is the pixel itself).
//! Here `neighbors` and `weak_neighbors` are all other pixels (the `smoothness` kind's
//! `knn_counts = "with-self"`, its default, subtracts the self-link from the reference's
//! counts first, so 10 + 1 there is 9 + 0 here, as the reference computes). The reference also jitters the
//! positions by 10⁻⁶ random noise to break ties; here ties in (single precision) distance go
//! to the lower pixel index, so the neighbours are unique and the result reproducible. A pixel
//! whose graph component holds no known value gets 0.

use ndarray::{Array2, Array3};
use rayon::prelude::*;

use crate::api::Progress;
use crate::sparse::{pcg_reporting, Aggregates, Csr, Preconditioner, SolveReport};

/// The settings of a KNN matting solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KnnMatting {
    /// The spatial weight `l` of the features.
    pub level: f64,
    /// Neighbours per pixel in the first search.
    pub neighbors: usize,
    /// Neighbours per pixel in the second, weakly spatial search.
    pub weak_neighbors: usize,
    /// How much the second search scales the spatial features down.
    pub weak_scale: f64,
    /// The confidence `λ` in the known values.
    pub lambda: f64,
    /// Known values are those above this.
    pub threshold: f64,
    /// The conjugate gradient stops when `‖b - A x‖ <= tolerance ‖b‖`...
    pub tolerance: f64,
    /// ...or after this many iterations.
    pub max_iterations: usize,
    pub preconditioner: Preconditioner,
    /// The coarse space of the two-level preconditioner has about this many unknowns, square
    /// blocks of pixels (0: one level only).
    pub coarse_size: usize,
}

/// Square blocks of `b x b` pixels, `b` the smallest side that makes at most about `target`
/// blocks.
fn pixel_blocks(h: usize, w: usize, target: usize) -> Aggregates {
    let side = ((h * w) as f64 / target as f64).sqrt().ceil().max(1.0) as usize;
    let bw = w.div_ceil(side);
    let bh = h.div_ceil(side);
    Aggregates {
        of: (0..h * w)
            .map(|i| ((i / w / side) * bw + (i % w) / side) as u32)
            .collect(),
        count: bw * bh,
    }
}

/// Spreads `known` (the value at each pixel, meaningful where above `threshold`) to every pixel
/// of the `(h, w, 3)` colour image `rgb`; returns the dense map and how the solve went.
pub fn knn_matting(
    rgb: &Array3<f32>,
    known: &Array2<f64>,
    s: &KnnMatting,
) -> Result<(Array2<f64>, SolveReport), String> {
    knn_matting_reporting(rgb, known, s, Progress::none())
}

/// [`knn_matting`], reporting progress: the neighbour searches to a quarter, the matrix to
/// 0.3, then the solve.
pub fn knn_matting_reporting(
    rgb: &Array3<f32>,
    known: &Array2<f64>,
    s: &KnnMatting,
    progress: Progress,
) -> Result<(Array2<f64>, SolveReport), String> {
    let (h, w, c) = rgb.dim();
    assert_eq!(c, 3, "rgb needs three channels");
    assert_eq!(known.dim(), (h, w), "known values must match the image");
    let n = h * w;
    let empty = SolveReport {
        iterations: 0,
        relative_residual: 0.0,
        converged: true,
    };
    if n == 0 {
        return Ok((Array2::zeros((h, w)), empty));
    }
    let mask: Vec<bool> = known.iter().map(|&v| v > s.threshold).collect();
    if !mask.iter().any(|&m| m) {
        return Ok((Array2::zeros((h, w)), empty));
    }
    let scale = s.level / ((w * w + h * h) as f64).sqrt();
    let features = |spatial: f64| -> Vec<[f64; 5]> {
        (0..n)
            .map(|i| {
                let (y, x) = (i / w, i % w);
                [
                    rgb[[y, x, 0]] as f64,
                    rgb[[y, x, 1]] as f64,
                    rgb[[y, x, 2]] as f64,
                    y as f64 * spatial,
                    x as f64 * spatial,
                ]
            })
            .collect()
    };

    let mut links: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (count, spatial) in [(s.neighbors, scale), (s.weak_neighbors, scale * s.weak_scale)] {
        if count == 0 {
            continue;
        }
        let count = count.min(n - 1);
        if count == 0 {
            continue;
        }
        let f: Vec<[f32; 5]> = features(spatial).iter().map(|p| p.map(|v| v as f32)).collect();
        let found = nearest(&f, count)?;
        for (l, nb) in links.iter_mut().zip(found) {
            l.extend(nb);
        }
        progress.report(if spatial == scale { 0.15 } else { 0.25 });
    }

    // link weights on the features with the spatial part scaled once more (reference code)
    let fw = features(scale * s.weak_scale * s.weak_scale);
    let weight = |i: usize, j: usize| -> f64 {
        let d: f64 = fw[i].iter().zip(&fw[j]).map(|(a, b)| (a - b).abs()).sum();
        (1.0 - d / 5.0).max(0.0)
    };
    let weights: Vec<Vec<f64>> = links
        .par_iter()
        .enumerate()
        .map(|(i, l)| l.iter().map(|&j| weight(i, j as usize)).collect())
        .collect();

    let m = laplacian(&links, &weights, &mask, s.lambda);
    drop(links);
    drop(weights);
    let b: Vec<f64> = known
        .iter()
        .zip(&mask)
        .map(|(&v, &k)| if k { s.lambda * v } else { 0.0 })
        .collect();
    let mut x = vec![0.0; n];
    let coarse = (s.coarse_size > 0).then(|| pixel_blocks(h, w, s.coarse_size));
    progress.report(0.3);
    let report = pcg_reporting(
        &m,
        &b,
        &mut x,
        s.tolerance,
        s.max_iterations,
        s.preconditioner,
        coarse.as_ref(),
        progress.part(0.3, 1.0),
    );
    Ok((Array2::from_shape_vec((h, w), x).expect("shape matches"), report))
}

/// `L + λ m` for the links `links[i]` (out of pixel `i`) with weights `weights[i]`: every link
/// `(i, j)` of weight `a` adds `-a` at `(i, j)` and `(j, i)`; the diagonal is the sum of its
/// row's link weights (in column order) plus `λ` where `mask` holds. Rows are built in
/// parallel, each independently, from the out-links and the in-links (the transpose, filled
/// in increasing row order), so the matrix does not depend on scheduling.
fn laplacian(links: &[Vec<u32>], weights: &[Vec<f64>], mask: &[bool], lambda: f64) -> Csr {
    let n = links.len();
    let mut in_start = vec![0usize; n + 1];
    for l in links {
        for &j in l {
            in_start[j as usize + 1] += 1;
        }
    }
    for i in 0..n {
        in_start[i + 1] += in_start[i];
    }
    let mut fill = in_start.clone();
    let mut in_from = vec![0u32; in_start[n]];
    let mut in_weight = vec![0f64; in_start[n]];
    for (i, (l, ws)) in links.iter().zip(weights).enumerate() {
        for (&j, &a) in l.iter().zip(ws) {
            let k = &mut fill[j as usize];
            in_from[*k] = i as u32;
            in_weight[*k] = a;
            *k += 1;
        }
    }
    let rows: Vec<Vec<(u32, f64)>> = (0..n)
        .into_par_iter()
        .with_min_len(512)
        .map(|i| {
            let mut row: Vec<(u32, f64)> = links[i].iter().copied().zip(weights[i].iter().copied()).collect();
            let (s, e) = (in_start[i], in_start[i + 1]);
            row.extend(in_from[s..e].iter().copied().zip(in_weight[s..e].iter().copied()));
            row.sort_by_key(|e| e.0);
            let mut merged: Vec<(u32, f64)> = Vec::with_capacity(row.len() + 1);
            let mut degree = 0.0;
            for (c, a) in row {
                degree += a;
                match merged.last_mut() {
                    Some(last) if last.0 == c => last.1 -= a,
                    _ => merged.push((c, -a)),
                }
            }
            let diag = degree + if mask[i] { lambda } else { 0.0 };
            let at = merged.partition_point(|e| (e.0 as usize) < i);
            merged.insert(at, (i as u32, diag));
            merged
        })
        .collect();
    Csr::from_rows(rows)
}

/// For every point, the indices of its `count` nearest other points, nearest first, ties
/// broken by the lower index.
fn nearest(points: &[[f32; 5]], count: usize) -> Result<Vec<Vec<u32>>, String> {
    let tree = KdTree::new(points);
    // runs of consecutive points (pixels along a row) in parallel; within a run each search
    // starts from the previous point and its neighbours as candidates, which tightens the
    // bound early (the answer is exact either way)
    const RUN: usize = 256;
    let runs: Vec<Vec<Vec<u32>>> = points
        .par_chunks(RUN)
        .enumerate()
        .map(|(r, run)| {
            let mut out: Vec<Vec<u32>> = Vec::with_capacity(RUN);
            for (k, p) in run.iter().enumerate() {
                let i = (r * RUN + k) as u32;
                let hint: Vec<u32> = match out.last() {
                    Some(prev) => std::iter::once(i - 1).chain(prev.iter().copied()).collect(),
                    None => Vec::new(),
                };
                out.push(tree.nearest(p, count, i, &hint));
            }
            out
        })
        .collect();
    Ok(runs.into_iter().flatten().collect())
}

/// Points per leaf of the k-d tree.
const LEAF: usize = 8;

/// A static k-d tree over 5-D points (Friedman, Bentley & Finkel 1977): each node splits its
/// points at the median of the coordinate with the widest spread; queries descend the nearer
/// side first and skip a side whose box is farther than the current k-th neighbour, with the
/// incremental box distance of Arya & Mount (1993). Exact, with ties in distance broken by
/// the lower point index, so the answer is unique.
struct KdTree<'a> {
    points: &'a [[f32; 5]],
    /// The point indices, reordered so that every node owns a contiguous range.
    order: Vec<u32>,
    /// The points in that order, so a leaf's points are read from one stretch of memory.
    sorted: Vec<[f32; 5]>,
    nodes: Vec<Node>,
}

#[derive(Clone, Copy)]
struct Node {
    start: u32,
    end: u32,
    /// `usize::MAX` for a leaf.
    dim: usize,
    split: f32,
    /// The children's node indices (the lower side holds `start..mid`).
    lower: u32,
    upper: u32,
}

impl<'a> KdTree<'a> {
    fn new(points: &'a [[f32; 5]]) -> KdTree<'a> {
        let mut tree = KdTree {
            points,
            order: (0..points.len() as u32).collect(),
            sorted: Vec::new(),
            nodes: Vec::new(),
        };
        if !points.is_empty() {
            tree.build(0, points.len());
        }
        tree.sorted = tree.order.iter().map(|&i| points[i as usize]).collect();
        tree
    }

    fn build(&mut self, start: usize, end: usize) -> u32 {
        let id = self.nodes.len() as u32;
        self.nodes.push(Node {
            start: start as u32,
            end: end as u32,
            dim: usize::MAX,
            split: 0.0,
            lower: 0,
            upper: 0,
        });
        if end - start <= LEAF {
            return id;
        }
        let pts = self.points;
        let mut lo = [f32::INFINITY; 5];
        let mut hi = [f32::NEG_INFINITY; 5];
        for &i in &self.order[start..end] {
            for d in 0..5 {
                lo[d] = lo[d].min(pts[i as usize][d]);
                hi[d] = hi[d].max(pts[i as usize][d]);
            }
        }
        let dim = (0..5)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])).then(b.cmp(&a)))
            .expect("five dimensions");
        if hi[dim] <= lo[dim] {
            // all points equal: one leaf, however many
            return id;
        }
        let mid = (start + end) / 2;
        self.order[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
            pts[a as usize][dim]
                .total_cmp(&pts[b as usize][dim])
                .then(a.cmp(&b))
        });
        let split = pts[self.order[mid] as usize][dim];
        let lower = self.build(start, mid);
        let upper = self.build(mid, end);
        let node = &mut self.nodes[id as usize];
        node.dim = dim;
        node.split = split;
        node.lower = lower;
        node.upper = upper;
        id
    }

    /// The `k` nearest points to `q` other than point `skip`; `hint` are candidates tried
    /// first (any points: they only tighten the bound early).
    fn nearest(&self, q: &[f32; 5], k: usize, skip: u32, hint: &[u32]) -> Vec<u32> {
        let mut best: Vec<(f32, u32)> = Vec::with_capacity(k + 1);
        for &i in hint {
            self.offer(q, k, skip, i, &self.points[i as usize], &mut best);
        }
        if k > 0 && !self.nodes.is_empty() {
            let mut off = [0f32; 5];
            self.search(0, q, k, skip, 0.0, &mut off, &mut best);
        }
        best.into_iter().map(|(_, i)| i).collect()
    }

    /// Keeps point `i` among the `k` best by (distance, index) if it belongs there.
    fn offer(&self, q: &[f32; 5], k: usize, skip: u32, i: u32, p: &[f32; 5], best: &mut Vec<(f32, u32)>) {
        if i == skip || k == 0 {
            return;
        }
        let mut d = 0f32;
        for c in 0..5 {
            let t = p[c] - q[c];
            d += t * t;
        }
        let cand = (d, i);
        if best.len() == k && cand >= best[k - 1] {
            return;
        }
        let at = best.partition_point(|&e| e < cand);
        if best.get(at) == Some(&cand) {
            return; // already there (a hint found again in its leaf)
        }
        if best.len() == k {
            best.pop();
        }
        best.insert(at, cand);
    }

    #[allow(clippy::too_many_arguments)]
    fn search(
        &self,
        node: u32,
        q: &[f32; 5],
        k: usize,
        skip: u32,
        box_dist: f32,
        off: &mut [f32; 5],
        best: &mut Vec<(f32, u32)>,
    ) {
        let n = self.nodes[node as usize];
        if n.dim == usize::MAX {
            let range = n.start as usize..n.end as usize;
            for (&i, p) in self.order[range.clone()].iter().zip(&self.sorted[range]) {
                self.offer(q, k, skip, i, p, best);
            }
            return;
        }
        let diff = q[n.dim] - n.split;
        let (near, far) = if diff < 0.0 {
            (n.lower, n.upper)
        } else {
            (n.upper, n.lower)
        };
        self.search(near, q, k, skip, box_dist, off, best);
        let old = off[n.dim];
        let far_dist = box_dist - old * old + diff * diff;
        if best.len() < k || far_dist <= best[k - 1].0 {
            off[n.dim] = diff;
            self.search(far, q, k, skip, far_dist, off, best);
            off[n.dim] = old;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> KnnMatting {
        KnnMatting {
            level: 5.0,
            neighbors: 10,
            weak_neighbors: 1,
            weak_scale: 0.01,
            lambda: 0.2,
            threshold: 1e-5,
            tolerance: 1e-10,
            max_iterations: 2000,
            preconditioner: Preconditioner::IncompleteCholesky,
            coarse_size: 30,
        }
    }

    #[test]
    fn values_spread_within_colour_regions() {
        // left half red, right half blue; one known value in each half
        let (h, w) = (12, 20);
        let rgb = Array3::from_shape_fn((h, w, 3), |(_, x, c)| match (x < 10, c) {
            (true, 0) | (false, 2) => 0.9,
            _ => 0.1,
        });
        let mut known = Array2::zeros((h, w));
        known[[6, 2]] = 0.8;
        known[[3, 17]] = 0.3;
        let (x, rep) = knn_matting(&rgb, &known, &settings()).unwrap();
        assert!(rep.converged, "{rep:?}");
        for ((_, c), &v) in x.indexed_iter() {
            let want = if c < 10 { 0.8 } else { 0.3 };
            assert!((v - want).abs() < 0.05, "column {c}: {v}");
        }
    }

    #[test]
    fn constant_known_values_give_that_constant() {
        let (h, w) = (9, 11);
        let rgb = Array3::from_shape_fn((h, w, 3), |(y, x, c)| ((y * 7 + x * 3 + c) % 10) as f32 / 10.0);
        let known = Array2::from_shape_fn((h, w), |(y, x)| if (x + y) % 4 == 0 { 0.5 } else { 0.0 });
        let (x, rep) = knn_matting(&rgb, &known, &settings()).unwrap();
        assert!(rep.converged);
        assert!(x.iter().all(|v| (v - 0.5).abs() < 1e-6), "{x:?}");
    }

    #[test]
    fn nothing_known_gives_zero() {
        let rgb = Array3::from_elem((4, 5, 3), 0.5);
        let (x, _) = knn_matting(&rgb, &Array2::zeros((4, 5)), &settings()).unwrap();
        assert!(x.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn kd_tree_matches_brute_force() {
        let mut state = 11u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // coarse values: many exact ties in distance
            ((state >> 40) % 16) as f32 / 16.0
        };
        let pts: Vec<[f32; 5]> = (0..700).map(|_| [rnd(), rnd(), rnd(), rnd(), rnd()]).collect();
        for k in [1, 3, 11] {
            let got = nearest(&pts, k).unwrap();
            for (i, p) in pts.iter().enumerate() {
                let mut all: Vec<(f32, u32)> = pts
                    .iter()
                    .enumerate()
                    .filter(|&(j, _)| j != i)
                    .map(|(j, r)| {
                        let d: f32 = (0..5).map(|c| (r[c] - p[c]) * (r[c] - p[c])).sum();
                        (d, j as u32)
                    })
                    .collect();
                all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let want: Vec<u32> = all[..k].iter().map(|e| e.1).collect();
                assert_eq!(got[i], want, "point {i}, k {k}");
            }
        }
        // identical points all fall in one leaf
        let same = vec![[0.5f32; 5]; 40];
        assert_eq!(nearest(&same, 3).unwrap()[7], vec![0, 1, 2]);
    }

    #[test]
    fn neighbours_exclude_the_point_itself() {
        let pts: Vec<[f32; 5]> = (0..6).map(|i| [i as f32, 0.0, 0.0, 0.0, 0.0]).collect();
        let nb = nearest(&pts, 2).unwrap();
        assert_eq!(nb[0], vec![1, 2]);
        assert_eq!(nb[3], vec![2, 4]);
        assert_eq!(nb[5], vec![4, 3]);
    }
}

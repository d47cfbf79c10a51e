//! Shared raster helpers: the exact Euclidean distance transform, the nearest-feature
//! transform, 8-connected components, thin parts (an opening by a disk) and the mirrored
//! border.

use ndarray::Array2;
use rayon::prelude::*;

/// The squared distance [`squared_edt`] gives every pixel of a mask with no `true` pixel.
pub const NO_FEATURE: u64 = u64::MAX;

/// The exact squared Euclidean distance, in px², from every pixel to the nearest `true` pixel
/// of `features` (0 on the true pixels themselves); [`NO_FEATURE`] everywhere when there is
/// none. Only pixels inside the raster count: nothing outside it is a feature.
///
/// Felzenszwalb & Huttenlocher, "Distance Transforms of Sampled Functions" (2012): the 2-D
/// transform is separable, a 1-D lower envelope of parabolas down every column and then
/// along every row, O(width x height) whatever the distances. The envelope is built with
/// exact integer arithmetic, so the result is exact and independent of scheduling.
pub fn squared_edt(features: &Array2<bool>) -> Array2<u64> {
    let (h, w) = features.dim();
    if h == 0 || w == 0 {
        return Array2::zeros((h, w));
    }
    assert!(
        h < MAX_SIDE && w < MAX_SIDE,
        "a {w}x{h} raster is beyond the distance transform's {MAX_SIDE} px per side"
    );
    // columns first: on a 0 / infinity input the column envelope is the squared distance to
    // the nearest feature of the column
    let near = nearest_rows(features);
    let mut rows = vec![NO_FEATURE; w * h];
    rows.par_chunks_mut(w)
        .zip(near.par_chunks(w))
        .enumerate()
        .for_each(|(y, (row, near))| {
            for (d2, &r) in row.iter_mut().zip(near) {
                if r != NO_PIXEL {
                    let d = y.abs_diff(r as usize) as u64;
                    *d2 = d * d;
                }
            }
        });
    let mut out = vec![0u64; w * h];
    out.par_chunks_mut(w).zip(rows.par_chunks(w)).for_each_init(
        || Envelope::with_capacity(w),
        |env, (out, row)| env.transform(row, out),
    );
    Array2::from_shape_vec((h, w), out).expect("shape matches")
}

/// [`squared_edt`] where only distances up to a bound matter: the exact squared distance in
/// px² where it is at most `cap2`, and `cap2 + 1` wherever it is more (no feature within
/// reach, or none at all). What an opening, a dilation or a "nearer than" test needs, at a
/// cost that grows with the bound, not with the raster's emptiness.
///
/// The horizontal distance to the nearest feature of each row, clamped past the bound (two
/// linear scans), then down the columns the minimum over the rows within the bound of
/// `dy² + dx²`: whole rows at a time, so it runs in memory order and vectorizes. Exact
/// integer arithmetic, independent of scheduling. `cap2` must be below 2^30.
pub fn squared_edt_within(features: &Array2<bool>, cap2: u64) -> Array2<u32> {
    let (h, w) = features.dim();
    let beyond = cap2 as u32 + 1;
    if h == 0 || w == 0 {
        return Array2::zeros((h, w));
    }
    let reach = isqrt(cap2) as usize;
    if reach > MAX_ROW_REACH {
        // past this many rows each way the envelope of parabolas is the cheaper
        return squared_edt(features).mapv(|d| d.min(beyond as u64) as u32);
    }
    let feats = features.as_standard_layout();
    let feats = feats.as_slice().expect("standard layout");
    let across = row_distances(feats, w, cap2);
    // per row the columns its features reach (none: the row adds nothing), so sparse
    // features cost what they touch
    let spans: Vec<Option<(usize, usize)>> = feats
        .par_chunks(w)
        .map(|row| {
            let first = row.iter().position(|&f| f)?;
            let last = w - 1 - row.iter().rev().position(|&f| f).expect("a feature");
            Some((first.saturating_sub(reach), (last + reach + 1).min(w)))
        })
        .collect();
    let mut out = vec![beyond; w * h];
    out.par_chunks_mut(w * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(task, block)| {
            for (i, o) in block.chunks_exact_mut(w).enumerate() {
                let y = task * ROWS_PER_TASK + i;
                if let Some((a, b)) = spans[y] {
                    o[a..b].copy_from_slice(&across[y * w + a..y * w + b]);
                }
                for dy in 1..=reach.min(h) {
                    let add = (dy * dy) as u32;
                    for yy in [y.checked_sub(dy), Some(y + dy).filter(|&v| v < h)]
                        .into_iter()
                        .flatten()
                    {
                        let Some((a, b)) = spans[yy] else { continue };
                        for (o, &v) in o[a..b].iter_mut().zip(&across[yy * w + a..yy * w + b]) {
                            *o = (*o).min(v.saturating_add(add));
                        }
                    }
                }
                for o in o.iter_mut() {
                    *o = (*o).min(beyond);
                }
            }
        });
    Array2::from_shape_vec((h, w), out).expect("shape matches")
}

/// Per row, the squared distance to the row's nearest feature where that is within
/// `isqrt(cap2)` columns, else `cap2 + 1` (farther than that many columns is out of bounds
/// whatever the rows): two linear scans a row. `cap2` must be below 2^30.
fn row_distances(feats: &[bool], w: usize, cap2: u64) -> Vec<u32> {
    assert!(cap2 < 1 << 30, "a distance bound of {cap2} px² is beyond 2^30");
    let reach = isqrt(cap2) as usize;
    let beyond = cap2 as u32 + 1;
    let mut across = vec![beyond; feats.len()];
    across
        .par_chunks_mut(w)
        .zip(feats.par_chunks(w))
        .for_each(|(out, row)| {
            let far = reach + 1;
            let mut d = far;
            for (o, &f) in out.iter_mut().zip(row) {
                d = if f { 0 } else { (d + 1).min(far) };
                *o = d as u32;
            }
            d = far;
            for (o, &f) in out.iter_mut().zip(row).rev() {
                d = if f { 0 } else { (d + 1).min(far) };
                let m = (*o as usize).min(d);
                *o = if m > reach { beyond } else { (m * m) as u32 };
            }
        });
    across
}

/// [`squared_edt_within`] read a pixel at a time: the rows' distances are computed up front,
/// the minimum down the column only where asked (stopping where the rows left cannot come
/// nearer), so a few thousand readings over a large window cost far less than the window.
pub struct DistancesWithin {
    w: usize,
    h: usize,
    cap2: u64,
    /// The rows looked up and down: `isqrt(cap2)`.
    reach: usize,
    across: Vec<u32>,
    /// Whether each row holds a feature.
    any: Vec<bool>,
}

impl DistancesWithin {
    /// The distances to the `true` pixels of `features` up to `cap2` px² (below 2^30).
    pub fn new(features: &Array2<bool>, cap2: u64) -> DistancesWithin {
        let (h, w) = features.dim();
        let feats = features.as_standard_layout();
        let feats = feats.as_slice().expect("standard layout");
        let (across, any) = if w == 0 {
            (Vec::new(), vec![false; h])
        } else {
            (
                row_distances(feats, w, cap2),
                feats.chunks(w).map(|r| r.contains(&true)).collect(),
            )
        };
        DistancesWithin {
            w,
            h,
            cap2,
            reach: isqrt(cap2) as usize,
            across,
            any,
        }
    }

    /// The raster's (height, width).
    pub fn dim(&self) -> (usize, usize) {
        (self.h, self.w)
    }

    /// The bound in px² the distances are exact up to.
    pub fn bound(&self) -> u64 {
        self.cap2
    }

    /// What [`squared_edt_within`] gives at row `y`, column `x`: the exact squared distance
    /// where it is at most the bound, the bound + 1 where it is more.
    pub fn squared_at(&self, y: usize, x: usize) -> u32 {
        let beyond = self.cap2 as u32 + 1;
        let w = self.w;
        let mut best = if self.any[y] {
            self.across[y * w + x]
        } else {
            beyond
        };
        for dy in 1..=self.reach {
            let add = (dy * dy) as u64;
            if add >= best as u64 {
                break;
            }
            for yy in [y.checked_sub(dy), Some(y + dy).filter(|&v| v < self.h)]
                .into_iter()
                .flatten()
            {
                if self.any[yy] {
                    best = best.min(self.across[yy * w + x].saturating_add(add as u32));
                }
            }
        }
        best.min(beyond)
    }
}

/// The farthest [`squared_edt_within`] looks up and down the rows (px); a larger bound takes
/// the exact transform and clamps it.
const MAX_ROW_REACH: usize = 48;

/// The rows of a task in [`squared_edt_within`]'s column pass.
const ROWS_PER_TASK: usize = 16;

/// The pixels within squared distance `r2` px² of a `true` pixel of `features` (a dilation by
/// the disk of that radius).
pub fn within(features: &Array2<bool>, r2: u64) -> Array2<bool> {
    squared_edt_within(features, r2).mapv(|d| d as u64 <= r2)
}

/// The integer square root, rounded down.
fn isqrt(n: u64) -> u64 {
    let mut r = (n as f64).sqrt() as u64;
    while r * r > n {
        r -= 1;
    }
    while (r + 1) * (r + 1) <= n {
        r += 1;
    }
    r
}

/// The longest side [`squared_edt`] takes (its integer arithmetic is exact below it).
pub const MAX_SIDE: usize = 1 << 20;

/// Which of two equally near sites of a line the envelope's scan picks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ties {
    /// The smaller index (column).
    Left,
    /// The larger index (column).
    Right,
}

/// The lower envelope of the parabolas `y = (x - q)² + f(q)` of one line, reused between lines.
pub(crate) struct Envelope {
    /// The sites (indices) of the parabolas on the envelope, left to right.
    sites: Vec<usize>,
    /// Each site's height at 0, `f(q) + q²`.
    heights: Vec<i64>,
    /// Where each site's parabola starts to be lowest, a fraction `(numerator, denominator)`
    /// with a positive denominator; `None` for the first, lowest from minus infinity.
    starts: Vec<Option<(i64, i64)>>,
}

impl Envelope {
    pub(crate) fn with_capacity(n: usize) -> Self {
        Envelope {
            sites: Vec::with_capacity(n),
            heights: Vec::with_capacity(n),
            starts: Vec::with_capacity(n),
        }
    }

    /// Builds the envelope of the sites `q` in `0..n` that have an `f(q)` (`None`: no parabola
    /// there); false when none has. `f(q)` must be below 2^41 (a squared distance within a
    /// raster under [`MAX_SIDE`] px a side) so the arithmetic is exact in `i64`.
    pub(crate) fn build(&mut self, n: usize, f: impl Fn(usize) -> Option<i64>) -> bool {
        self.sites.clear();
        self.heights.clear();
        self.starts.clear();
        // exact in i64: lines are shorter than MAX_SIDE = 2^20 px, so f < 2^41, heights
        // < 2^42 and every product below < 2^63
        debug_assert!(n < MAX_SIDE);
        for q in 0..n {
            let Some(fq) = f(q) else { continue };
            let hq = fq + (q as i64) * (q as i64);
            let start = loop {
                let (Some(&p), Some(&hp)) = (self.sites.last(), self.heights.last()) else {
                    break None;
                };
                // where parabola q starts to be below parabola p (q > p)
                let s = (hq - hp, 2 * (q as i64 - p as i64));
                match self.starts.last().copied().flatten() {
                    // p is nowhere lowest: q overtakes it before p overtakes its predecessor
                    Some((n, d)) if s.0 * d <= n * s.1 => {
                        self.sites.pop();
                        self.heights.pop();
                        self.starts.pop();
                    }
                    _ => break Some(s),
                }
            };
            self.sites.push(q);
            self.heights.push(hq);
            self.starts.push(start);
        }
        !self.sites.is_empty()
    }

    /// Calls `visit(x, q)` for every `x` in `0..n`, left to right, with the site `q` whose
    /// parabola is lowest at `x` (`ties` says which of two equally low). The envelope must
    /// have been built with at least one site.
    pub(crate) fn for_each_lowest(&self, n: usize, ties: Ties, mut visit: impl FnMut(usize, usize)) {
        let mut k = 0;
        for x in 0..n {
            while let Some(Some((num, den))) = self.starts.get(k + 1) {
                let at = x as i64 * *den;
                let next = match ties {
                    Ties::Left => *num < at,
                    Ties::Right => *num <= at,
                };
                if next {
                    k += 1;
                } else {
                    break;
                }
            }
            visit(x, self.sites[k]);
        }
    }

    /// `out[x] = min over q of (x - q)² + f[q]`, skipping sites with `f[q] == NO_FEATURE`.
    fn transform(&mut self, f: &[u64], out: &mut [u64]) {
        if !self.build(f.len(), |q| (f[q] != NO_FEATURE).then(|| f[q] as i64)) {
            out.fill(NO_FEATURE);
            return;
        }
        self.for_each_lowest(out.len(), Ties::Left, |x, q| {
            let dx = x.abs_diff(q) as u64;
            out[x] = dx * dx + f[q];
        });
    }
}

/// No pixel: what [`nearest_feature`] gives where there is no feature and [`components`]
/// outside the mask.
pub const NO_PIXEL: u32 = u32::MAX;

/// For every pixel the flat index (`row * width + column`) of the nearest `true` pixel of
/// `features` (exact Euclidean distance between pixel centres; of two equally near columns
/// the one `ties` says, of two equally near rows in a column the upper), [`NO_PIXEL`]
/// everywhere when there is none.
///
/// Separable like [`squared_edt`]: the nearest feature row down every column (two linear
/// scans), then the lower [`Envelope`] of parabolas along every row, in exact integer
/// arithmetic.
pub fn nearest_feature(features: &Array2<bool>, ties: Ties) -> Array2<u32> {
    let (h, w) = features.dim();
    if h == 0 || w == 0 {
        return Array2::from_elem((h, w), NO_PIXEL);
    }
    let rows = nearest_rows(features);
    let mut out = vec![NO_PIXEL; w * h];
    out.par_chunks_mut(w)
        .zip(rows.par_chunks(w))
        .enumerate()
        .for_each_init(
            || Envelope::with_capacity(w),
            |env, (y, (out, nr))| {
                let f = |q: usize| {
                    (nr[q] != NO_PIXEL).then(|| {
                        let d = y as i64 - nr[q] as i64;
                        d * d
                    })
                };
                if env.build(w, f) {
                    env.for_each_lowest(w, ties, |x, q| out[x] = nr[q] * w as u32 + q as u32);
                }
            },
        );
    Array2::from_shape_vec((h, w), out).expect("shape matches")
}

/// For every pixel (row-major), the row of the nearest `true` pixel in its column, the upper
/// of two equally near ([`NO_PIXEL`] when the column has none): a scan down and one up the
/// rows, in memory order, a strip of columns per task (a transpose would stride).
fn nearest_rows(features: &Array2<bool>) -> Vec<u32> {
    const STRIP: usize = 256;
    let (h, w) = features.dim();
    let feats = features.as_standard_layout();
    let feats = feats.as_slice().expect("standard layout");
    let strips: Vec<Vec<u32>> = (0..w.div_ceil(STRIP))
        .into_par_iter()
        .map(|s| {
            let (x0, x1) = (s * STRIP, ((s + 1) * STRIP).min(w));
            let sw = x1 - x0;
            let mut out = vec![NO_PIXEL; sw * h];
            let mut last = vec![NO_PIXEL; sw];
            for (y, o) in out.chunks_exact_mut(sw).enumerate() {
                let row = &feats[y * w + x0..y * w + x1];
                for ((o, l), &f) in o.iter_mut().zip(&mut last).zip(row) {
                    if f {
                        *l = y as u32;
                    }
                    *o = *l;
                }
            }
            let mut next = vec![NO_PIXEL; sw];
            for (y, o) in out.chunks_exact_mut(sw).enumerate().rev() {
                let row = &feats[y * w + x0..y * w + x1];
                for ((o, n), &f) in o.iter_mut().zip(&mut next).zip(row) {
                    if f {
                        *n = y as u32;
                    }
                    if *n != NO_PIXEL && (*o == NO_PIXEL || (*n as usize - y) < (y - *o as usize)) {
                        *o = *n;
                    }
                }
            }
            out
        })
        .collect();
    let mut rows = vec![NO_PIXEL; w * h];
    rows.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (s, strip) in strips.iter().enumerate() {
            let sw = strip.len() / h;
            row[s * STRIP..s * STRIP + sw].copy_from_slice(&strip[y * sw..(y + 1) * sw]);
        }
    });
    rows
}

/// Where the nearest-feature regions of differently labelled features touch along row `y`:
/// for every pixel of the row and its right, then its lower neighbour whose nearest features
/// (`near`, from [`nearest_feature`] of the labelled pixels) carry different `labels`, calls
/// `visit(pa, pb, la, lb)` with the two features' (row, column) and labels, left to right.
pub fn for_each_touching(
    labels: &Array2<u32>,
    near: &Array2<u32>,
    y: usize,
    mut visit: impl FnMut((usize, usize), (usize, usize), u32, u32),
) {
    let (h, w) = labels.dim();
    let at = |i: u32| ((i as usize) / w, (i as usize) % w);
    for x in 0..w {
        let a = near[[y, x]];
        if a == NO_PIXEL {
            continue;
        }
        for (ny, nx) in [(y, x + 1), (y + 1, x)] {
            if ny >= h || nx >= w {
                continue;
            }
            let b = near[[ny, nx]];
            let (pa, pb) = (at(a), at(b));
            let (la, lb) = (labels[pa], labels[pb]);
            if la != lb {
                visit(pa, pb, la, lb);
            }
        }
    }
}

/// The bounding box `(y0, y1, x0, x1)`, inclusive, of the `true` pixels of a mask (`None`
/// when there is none).
pub fn true_bbox(mask: &Array2<bool>) -> Option<(usize, usize, usize, usize)> {
    // row by row, in memory order: a column scan strides across the whole mask
    let mut bbox: Option<(usize, usize, usize, usize)> = None;
    for (y, row) in mask.rows().into_iter().enumerate() {
        let Some(first) = row.iter().position(|&b| b) else {
            continue;
        };
        let last = row.len() - 1 - row.iter().rev().position(|&b| b).expect("a true pixel");
        bbox = Some(match bbox {
            None => (y, y, first, last),
            Some((y0, _, x0, x1)) => (y0, y, x0.min(first), x1.max(last)),
        });
    }
    bbox
}

/// 8-connected parts of a mask, numbered from 0 in raster order (of their first pixel), and
/// how many there are; [`NO_PIXEL`] outside the mask. Works on the rows' runs of true pixels:
/// a run joins the runs of the row above that it touches, diagonally included (union-find),
/// so a solid region costs its runs, not its pixels' neighbourhoods.
pub fn components(mask: &Array2<bool>) -> (Array2<u32>, u32) {
    let (h, w) = mask.dim();
    if h == 0 || w == 0 {
        return (Array2::from_elem((h, w), NO_PIXEL), 0);
    }
    let cells = mask.as_standard_layout();
    let m = cells.as_slice().expect("standard layout");
    // every run (row, first, past-last), in raster order; each row's runs from row_start[y]
    let mut runs: Vec<(usize, usize, usize)> = Vec::new();
    let mut row_start = Vec::with_capacity(h + 1);
    for (y, row) in m.chunks_exact(w).enumerate() {
        row_start.push(runs.len());
        let mut x = 0;
        while x < w {
            if row[x] {
                let a = x;
                while x < w && row[x] {
                    x += 1;
                }
                runs.push((y, a, x));
            } else {
                x += 1;
            }
        }
    }
    row_start.push(runs.len());
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    fn root(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            let up = parent[parent[i as usize] as usize];
            parent[i as usize] = up;
            i = up;
        }
        i
    }
    for y in 1..h {
        let (above, here) = (row_start[y - 1]..row_start[y], row_start[y]..row_start[y + 1]);
        let mut j = above.start;
        for i in here {
            let (_, a, b) = runs[i];
            // runs above touching [a - 1, b]: skip those ending before a - 1
            while j < above.end && runs[j].2 < a {
                j += 1;
            }
            let mut k = j;
            while k < above.end && runs[k].1 <= b {
                let (ri, rk) = (root(&mut parent, i as u32), root(&mut parent, k as u32));
                // the earlier run is the root, so a part's root is its first run
                let (lo, hi) = (ri.min(rk), ri.max(rk));
                parent[hi as usize] = lo;
                k += 1;
            }
        }
    }
    let mut number = vec![NO_PIXEL; runs.len()];
    let mut n = 0u32;
    let mut label = vec![NO_PIXEL; h * w];
    for (i, &(y, a, b)) in runs.iter().enumerate() {
        let r = root(&mut parent, i as u32) as usize;
        if number[r] == NO_PIXEL {
            number[r] = n;
            n += 1;
        }
        label[y * w + a..y * w + b].fill(number[r]);
    }
    (Array2::from_shape_vec((h, w), label).expect("shape matches"), n)
}

/// The up to 8 neighbours of pixel (y, x) inside an h x w raster, row by row.
pub fn neighbours8(y: usize, x: usize, h: usize, w: usize) -> impl Iterator<Item = (usize, usize)> {
    (-1i64..=1)
        .flat_map(|dy| (-1i64..=1).map(move |dx| (dy, dx)))
        .filter(|&d| d != (0, 0))
        .filter_map(move |(dy, dx)| {
            let (ny, nx) = (y as i64 + dy, x as i64 + dx);
            (ny >= 0 && nx >= 0 && ny < h as i64 && nx < w as i64).then_some((ny as usize, nx as usize))
        })
}

/// A part of a solid region thinner than a limit, in pixels: its centroid (x, y), its
/// bounding box (x0, y0, x1, y1, pixel edges) and its widest width between pixel centres.
pub struct Thin {
    pub centre: [f64; 2],
    pub bbox: [f64; 4],
    pub width: f64,
}

/// The parts of `solid` thinner than `2 r` px: removed by an opening with the disk of
/// radius `r` and farther than `reach` from what the opening keeps (`r` on woodblocks, where
/// any sliver can break off; `4 r` on tactile sheets, where the pointed end of a line cut
/// at a slant, down to about 30°, is the end of a line a finger reads, as `tactile-check`
/// treats tips). Outside the grid is empty. Works on the bounding box of the solid pixels
/// (all of it lies there), so a small element on a large sheet costs what its own box does.
pub fn thin_parts(solid: &Array2<bool>, r: f64, reach: f64) -> Vec<Thin> {
    let Some((y0, y1, x0, x1)) = true_bbox(solid) else {
        return Vec::new();
    };
    let boxed = solid.slice(ndarray::s![y0..=y1, x0..=x1]).to_owned();
    let (dx, dy) = (x0 as f64, y0 as f64);
    thin_parts_in(&boxed, r, reach)
        .into_iter()
        .map(|t| Thin {
            centre: [t.centre[0] + dx, t.centre[1] + dy],
            bbox: [t.bbox[0] + dx, t.bbox[1] + dy, t.bbox[2] + dx, t.bbox[3] + dy],
            width: t.width,
        })
        .collect()
}

/// [`thin_parts`] over the whole of `solid`.
fn thin_parts_in(solid: &Array2<bool>, r: f64, reach: f64) -> Vec<Thin> {
    let (h, w) = solid.dim();
    let pad = r.ceil() as usize + 2;
    let (ph, pw) = (h + 2 * pad, w + 2 * pad);
    debug_assert!(reach >= r);
    let mut p = Array2::from_elem((ph, pw), false);
    p.slice_mut(ndarray::s![pad..pad + h, pad..pad + w]).assign(solid);
    let r2 = (r * r).floor() as u64;
    let reach2 = (reach * reach).floor() as u64;
    // only distances up to the reach matter: within it they are exact, past it `cap + 1`
    let inner = squared_edt_within(&p.mapv(|b| !b), r2);
    let eroded = inner.mapv(|d| d as u64 > r2);
    let opened = within(&eroded, r2);
    let from_kept = squared_edt_within(&opened, reach2);
    let mut seen = Array2::from_elem((ph, pw), false);
    let mut out = Vec::new();
    for y in 0..ph {
        for x in 0..pw {
            if seen[[y, x]] || !p[[y, x]] || opened[[y, x]] {
                continue;
            }
            // one 8-connected part of the residue
            let mut stack = vec![(y, x)];
            seen[[y, x]] = true;
            let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
            let mut bbox = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
            let (mut significant, mut widest) = (false, 0u64);
            while let Some((cy, cx)) = stack.pop() {
                n += 1;
                let (fx, fy) = (cx as f64 - pad as f64 + 0.5, cy as f64 - pad as f64 + 0.5);
                sx += fx;
                sy += fy;
                bbox = [
                    bbox[0].min(fx - 0.5),
                    bbox[1].min(fy - 0.5),
                    bbox[2].max(fx + 0.5),
                    bbox[3].max(fy + 0.5),
                ];
                significant |= from_kept[[cy, cx]] as u64 > reach2;
                // a pixel the opening removes lies within r of the paper: its distance is exact
                widest = widest.max(inner[[cy, cx]] as u64);
                for (ny, nx) in neighbours8(cy, cx, ph, pw) {
                    if !seen[[ny, nx]] && p[[ny, nx]] && !opened[[ny, nx]] {
                        seen[[ny, nx]] = true;
                        stack.push((ny, nx));
                    }
                }
            }
            if significant {
                out.push(Thin {
                    centre: [sx / n as f64, sy / n as f64],
                    bbox,
                    width: (2.0 * (widest as f64).sqrt() - 1.0).max(1.0),
                });
            }
        }
    }
    out
}

/// The index `i`, which may lie outside `0..n`, mirrored into it about the edge pixels
/// without repeating them (OpenCV's `BORDER_REFLECT_101`: `2 1 | 0 1 2 .. n-1 | n-2 n-3`),
/// and repeating periodically (period `2n - 2`) for offsets farther than the raster is wide.
/// `n` must be at least 1.
pub fn reflect101(i: isize, n: usize) -> usize {
    debug_assert!(n >= 1);
    if n == 1 {
        return 0;
    }
    let period = 2 * (n as isize - 1);
    let m = i.rem_euclid(period) as usize;
    if m < n {
        m
    } else {
        period as usize - m
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn lcg(state: &mut u64) -> u64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *state >> 33
    }

    fn brute_force(m: &Array2<bool>) -> Array2<u64> {
        let (h, w) = m.dim();
        Array2::from_shape_fn((h, w), |(y, x)| {
            m.indexed_iter()
                .filter(|(_, &b)| b)
                .map(|((fy, fx), _)| {
                    let (dy, dx) = (y.abs_diff(fy) as u64, x.abs_diff(fx) as u64);
                    dy * dy + dx * dx
                })
                .min()
                .unwrap_or(NO_FEATURE)
        })
    }

    /// Pseudo-random masks from a fixed LCG started at `seed`: `reps` of each (height, width,
    /// density) in turn, a pixel set with probability about 1 / density (never for 0).
    pub(crate) fn random_masks(seed: u64, shapes: &[(usize, usize, u64)], reps: usize) -> Vec<Array2<bool>> {
        let mut state = seed;
        let mut out = Vec::new();
        for &(h, w, density) in shapes {
            for _ in 0..reps {
                out.push(Array2::from_shape_fn((h, w), |_| {
                    let r = lcg(&mut state);
                    density > 0 && r.is_multiple_of(density)
                }));
            }
        }
        out
    }

    #[test]
    fn nearest_feature_is_exact_and_breaks_ties_as_told() {
        let shapes = [
            (1, 1, 2),
            (9, 1, 3),
            (1, 11, 3),
            (17, 23, 9),
            (29, 31, 50),
            (12, 40, 2),
            // wider than one strip of the column scan
            (7, 600, 40),
        ];
        for m in random_masks(3, &shapes, 4) {
            let (h, w) = m.dim();
            let feats: Vec<(usize, usize)> = m.indexed_iter().filter(|(_, &b)| b).map(|(p, _)| p).collect();
            for ties in [Ties::Left, Ties::Right] {
                let near = nearest_feature(&m, ties);
                for ((y, x), &i) in near.indexed_iter() {
                    // brute force: the nearest features, then the column `ties` says and the
                    // upper row
                    let d2 = |(fy, fx): (usize, usize)| fy.abs_diff(y).pow(2) + fx.abs_diff(x).pow(2);
                    let Some(best) = feats.iter().map(|&p| d2(p)).min() else {
                        assert_eq!(i, NO_PIXEL);
                        continue;
                    };
                    let want = feats
                        .iter()
                        .filter(|&&p| d2(p) == best)
                        .min_by_key(|&&(fy, fx)| match ties {
                            Ties::Left => (fx as i64, fy),
                            Ties::Right => (-(fx as i64), fy),
                        })
                        .unwrap();
                    let got = (i as usize / w, i as usize % w);
                    assert_eq!(got, *want, "{h}x{w} at {y},{x}, {ties:?}");
                }
            }
        }
    }

    #[test]
    fn true_bbox_spans_the_true_pixels() {
        let mut m = Array2::from_elem((6, 7), false);
        assert_eq!(true_bbox(&m), None);
        m[[1, 5]] = true;
        assert_eq!(true_bbox(&m), Some((1, 1, 5, 5)));
        m[[4, 2]] = true;
        assert_eq!(true_bbox(&m), Some((1, 4, 2, 5)));
    }

    /// Components by flood fill, pixel by pixel: the reference for [`components`].
    fn flood_components(mask: &Array2<bool>) -> (Array2<u32>, u32) {
        let (h, w) = mask.dim();
        let mut label = Array2::from_elem((h, w), NO_PIXEL);
        let mut n = 0;
        for ((y, x), &b) in mask.indexed_iter() {
            if !b || label[[y, x]] != NO_PIXEL {
                continue;
            }
            label[[y, x]] = n;
            let mut stack = vec![(y, x)];
            while let Some((cy, cx)) = stack.pop() {
                for q in neighbours8(cy, cx, h, w) {
                    if mask[q] && label[q] == NO_PIXEL {
                        label[q] = n;
                        stack.push(q);
                    }
                }
            }
            n += 1;
        }
        (label, n)
    }

    #[test]
    fn components_by_runs_match_a_flood_fill() {
        // one in 1 to 4 pixels true: parts that wind and merge late, and a full raster
        let shapes = [
            (1, 1, 1),
            (1, 40, 2),
            (40, 1, 2),
            (17, 23, 2),
            (31, 29, 3),
            (60, 90, 2),
            (60, 90, 4),
            (20, 20, 0),
        ];
        for m in random_masks(11, &shapes, 6) {
            assert_eq!(components(&m), flood_components(&m), "mask {m:?}");
        }
        // a comb: one part, its teeth joined only along the bottom row
        let comb = Array2::from_shape_fn((6, 9), |(y, x)| y == 5 || x % 2 == 0);
        assert_eq!(components(&comb).1, 1);
        assert_eq!(components(&Array2::from_elem((0, 5), false)).1, 0);
        assert_eq!(components(&Array2::from_elem((5, 0), false)).1, 0);
    }

    #[test]
    fn components_are_8_connected_and_numbered_in_raster_order() {
        let m = Array2::from_shape_fn((5, 6), |(y, x)| {
            [(0, 4), (1, 5), (1, 0), (2, 1), (4, 0), (4, 1), (3, 3)].contains(&(y, x))
        });
        let (label, n) = components(&m);
        assert_eq!(n, 4);
        // (0,4)-(1,5) diagonal: 0; (1,0)-(2,1) diagonal: 1; (3,3): 2; (4,0)-(4,1): 3
        for ((y, x), &l) in label.indexed_iter() {
            let want = match (y, x) {
                (0, 4) | (1, 5) => 0,
                (1, 0) | (2, 1) => 1,
                (3, 3) => 2,
                (4, 0) | (4, 1) => 3,
                _ => NO_PIXEL,
            };
            assert_eq!(l, want, "at {y},{x}");
        }
    }

    #[test]
    fn edt_matches_brute_force_on_random_masks() {
        let shapes = [
            (1, 1, 2),
            (1, 9, 3),
            (13, 1, 4),
            (17, 23, 10),
            (31, 29, 60),
            (8, 40, 2),
            (6, 530, 30),
        ];
        for m in random_masks(7, &shapes, 5) {
            assert_eq!(squared_edt(&m), brute_force(&m), "mask {m:?}");
        }
    }

    #[test]
    fn bounded_edt_is_exact_within_its_bound_and_one_past_it_beyond() {
        let shapes = [
            (1, 1, 2),
            (1, 9, 3),
            (13, 1, 4),
            (17, 23, 10),
            (31, 29, 60),
            (40, 33, 0),
            (8, 40, 2),
            // more rows than one task of the column pass
            (70, 21, 90),
        ];
        for m in random_masks(11, &shapes, 4) {
            let exact = brute_force(&m);
            for cap2 in [0, 1, 2, 5, 9, 24, 25, 26, 200, 2600] {
                let got = squared_edt_within(&m, cap2);
                for ((y, x), &d) in exact.indexed_iter() {
                    let want = if d <= cap2 { d as u32 } else { cap2 as u32 + 1 };
                    assert_eq!(got[[y, x]], want, "{:?} at {y},{x}, bound {cap2}", m.dim());
                }
                assert_eq!(within(&m, cap2), exact.mapv(|d| d <= cap2));
            }
        }
    }

    #[test]
    fn distances_within_read_what_the_bounded_transform_gives() {
        let shapes = [
            (1, 1, 2),
            (13, 1, 4),
            (17, 23, 10),
            (40, 33, 0),
            (70, 21, 90),
            (30, 60, 300),
        ];
        for m in random_masks(13, &shapes, 3) {
            for cap2 in [0, 2, 25, 200, 2600] {
                let whole = squared_edt_within(&m, cap2);
                let lazy = DistancesWithin::new(&m, cap2);
                for ((y, x), &d) in whole.indexed_iter() {
                    assert_eq!(lazy.squared_at(y, x), d, "{:?} at {y},{x}, bound {cap2}", m.dim());
                }
            }
        }
    }

    #[test]
    fn edt_of_a_single_pixel_is_the_squared_distance() {
        let mut m = Array2::from_elem((5, 7), false);
        m[[1, 5]] = true;
        let d = squared_edt(&m);
        assert_eq!(d[[1, 5]], 0);
        assert_eq!(d[[4, 0]], 9 + 25);
        assert_eq!(d[[0, 6]], 2);
    }

    #[test]
    fn edt_without_features_is_no_feature() {
        let d = squared_edt(&Array2::from_elem((3, 4), false));
        assert!(d.iter().all(|&v| v == NO_FEATURE));
        assert_eq!(squared_edt(&Array2::from_elem((0, 4), false)).dim(), (0, 4));
    }

    #[test]
    fn reflect101_mirrors_without_repeating_the_edge() {
        let got: Vec<usize> = (-6..10).map(|i| reflect101(i, 4)).collect();
        assert_eq!(got, [0, 1, 2, 3, 2, 1, 0, 1, 2, 3, 2, 1, 0, 1, 2, 3]);
        assert_eq!(reflect101(-5, 1), 0);
        assert_eq!(reflect101(7, 2), 1);
    }
}

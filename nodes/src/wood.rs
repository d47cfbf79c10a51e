//! The wood rule at the print scale: woodblock masks whose raised wood and carved slits are at
//! least a square of `n` pixels wide everywhere and whose pieces are not specks, enforced on
//! one mask or on a whole partition (a label map) so that no pixel loses its label.
//!
//! A mask is *n-open* when every true pixel lies in an n x n square of true pixels (the
//! opening by that square keeps it). A disk of diameter up to `n` px fits in the square, so an
//! n-open mask loses nothing to `laser-export`'s and `woodblock-check`'s thin-feature rule (an
//! opening by such a disk) but the rounding of its corners, which those rules spare. The
//! square is chosen over a disk because at the recipes' 2-4 px/mm a disk of 0.6 mm is under
//! one pixel wide and opens nothing on the pixel grid.

use ndarray::Array2;
use rayon::prelude::*;

use crate::raster::{self, Ties, NO_PIXEL};

/// How many rounds of cleaning a mask or partition gets before it is left as it is (in
/// practice two or three suffice).
const MAX_ROUNDS: usize = 8;

/// The wood rule in pixels of the masks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WoodRule {
    /// Side of the square every raised pixel must lie in.
    pub relief: usize,
    /// Side of the square every carved pixel must lie in.
    pub slit: usize,
    /// Pieces of raised wood smaller than this many pixels are removed.
    pub min_area: usize,
}

impl WoodRule {
    /// The rule for masks at `px_per_mm` cut with a laser whose spot compensation widens the
    /// raised wood by `2 spot` and narrows the carving by as much: relief at least
    /// `min_relief` and slits at least `min_slit` after compensation, pieces of at least
    /// `min_area` mm².
    pub fn at_scale(px_per_mm: f64, min_relief: f64, min_slit: f64, spot: f64, min_area: f64) -> WoodRule {
        // a band of n x n squares stepped diagonally is only sqrt(2) (n - 1) px across, so
        // the side is the larger of what the axis and the diagonal need
        let side = |mm: f64| {
            let w = mm * px_per_mm;
            (w - 1e-9)
                .ceil()
                .max((1.0 + w / std::f64::consts::SQRT_2 - 1e-9).ceil())
                .max(1.0) as usize
        };
        WoodRule {
            relief: side(min_relief - 2.0 * spot),
            slit: side(min_slit + 2.0 * spot),
            min_area: (min_area * px_per_mm * px_per_mm).ceil().max(0.0) as usize,
        }
    }

    /// The square both a label and everything around it must fit: a partition's labels are
    /// each other's carving.
    fn partition_side(&self) -> usize {
        self.relief.max(self.slit)
    }
}

/// Whether the `n` pixels from each pixel rightwards (along `x`, `across`) or downwards (along
/// `y`) are all true; past the edge the mask is continued with `outside`.
fn erode_line(m: &Array2<bool>, n: usize, outside: bool, across: bool) -> Array2<bool> {
    let (h, w) = m.dim();
    let src = m.as_standard_layout();
    let src = src.as_slice().expect("standard layout");
    let mut out = vec![false; h * w];
    if across {
        for (o, row) in out.chunks_exact_mut(w).zip(src.chunks_exact(w)) {
            // run: how many true pixels start at x (the outside counting as `n` when true)
            let mut run = if outside { n } else { 0 };
            for (o, &v) in o.iter_mut().zip(row).rev() {
                run = if v { run + 1 } else { 0 };
                *o = run >= n;
            }
        }
    } else {
        // the same down every column, a row at a time from the bottom
        let mut run = vec![if outside { n } else { 0 }; w];
        for y in (0..h).rev() {
            let row = &src[y * w..(y + 1) * w];
            for ((o, r), &v) in out[y * w..(y + 1) * w].iter_mut().zip(&mut run).zip(row) {
                *r = if v { *r + 1 } else { 0 };
                *o = *r >= n;
            }
        }
    }
    Array2::from_shape_vec((h, w), out).expect("shape matches")
}

/// Whether any of the `n` pixels from each pixel leftwards (`across`) or upwards is true.
fn dilate_line(m: &Array2<bool>, n: usize, across: bool) -> Array2<bool> {
    let (h, w) = m.dim();
    let src = m.as_standard_layout();
    let src = src.as_slice().expect("standard layout");
    let mut out = vec![false; h * w];
    if across {
        for (o, row) in out.chunks_exact_mut(w).zip(src.chunks_exact(w)) {
            let mut since = usize::MAX;
            for (o, &v) in o.iter_mut().zip(row) {
                since = if v { 0 } else { since.saturating_add(1) };
                *o = since < n;
            }
        }
    } else {
        let mut since = vec![usize::MAX; w];
        for y in 0..h {
            let row = &src[y * w..(y + 1) * w];
            for ((o, s), &v) in out[y * w..(y + 1) * w].iter_mut().zip(&mut since).zip(row) {
                *s = if v { 0 } else { s.saturating_add(1) };
                *o = *s < n;
            }
        }
    }
    Array2::from_shape_vec((h, w), out).expect("shape matches")
}

/// The opening of `m` by the n x n square, the grid continued with `outside` (true: the
/// uncut margin of a block is wood, so a region at the edge of the print is not thin there).
pub fn open(m: &Array2<bool>, n: usize, outside: bool) -> Array2<bool> {
    if n <= 1 {
        return m.clone();
    }
    let (h, w) = m.dim();
    // pad by n - 1 so squares reaching over the edge count when the outside is true
    let p = n - 1;
    let mut padded = Array2::from_elem((h + 2 * p, w + 2 * p), outside);
    padded.slice_mut(ndarray::s![p..p + h, p..p + w]).assign(m);
    let eroded = erode_line(&erode_line(&padded, n, outside, true), n, outside, false);
    let opened = thicken(&eroded, n);
    let mut out = opened.slice(ndarray::s![p..p + h, p..p + w]).to_owned();
    out.zip_mut_with(m, |o, &v| *o &= v);
    out
}

/// `m` set false within `r` px (a (2r+1)-square) of every true pixel of `at`.
fn clear_around(m: &mut Array2<bool>, at: &Array2<bool>, r: usize) {
    let (h, w) = m.dim();
    for ((y, x), _) in at.indexed_iter().filter(|(_, &b)| b) {
        m.slice_mut(ndarray::s![
            y.saturating_sub(r)..(y + r + 1).min(h),
            x.saturating_sub(r)..(x + r + 1).min(w)
        ])
        .fill(false);
    }
}

/// `m` drawn with an n x n square brush: every true pixel the top-left of a true square.
pub fn thicken(m: &Array2<bool>, n: usize) -> Array2<bool> {
    if n <= 1 {
        return m.clone();
    }
    dilate_line(&dilate_line(m, n, true), n, false)
}

/// The pixels of `m` that touch another of `m` only at a corner: in a 2 x 2 window whose
/// true pixels are one diagonal, the upper one. A cut outline pinches to nothing there and a
/// smoothed one to a neck far under the rule, so one side of the contact is given up.
/// Each with the pixel beside it in the window (the other upper one).
fn pinches(m: &Array2<bool>) -> Vec<((usize, usize), (usize, usize))> {
    let (h, w) = m.dim();
    let mut out = Vec::new();
    if w < 2 {
        return out;
    }
    let cells = m.as_standard_layout();
    let cells = cells.as_slice().expect("standard layout");
    for y in 0..h.saturating_sub(1) {
        let (top, bottom) = (&cells[y * w..(y + 1) * w], &cells[(y + 1) * w..(y + 2) * w]);
        for x in 0..w - 1 {
            let (a, b, c, d) = (top[x], top[x + 1], bottom[x], bottom[x + 1]);
            // most windows are flat along their rows, so not one diagonal
            if a == b && c == d {
                continue;
            }
            if a && d && !b && !c {
                out.push(((y, x), (y, x + 1)));
            } else if b && c && !a && !d {
                out.push(((y, x + 1), (y, x)));
            }
        }
    }
    out
}

/// `m` opened by the n x n square and without corner-only contacts (the upper pixel of each
/// goes, and the opening is repeated so what is left of its square goes too).
fn open_unpinched(m: &Array2<bool>, n: usize, outside: bool) -> Array2<bool> {
    let mut o = open(m, n, outside);
    for _ in 0..MAX_ROUNDS {
        let p = pinches(&o);
        if p.is_empty() {
            break;
        }
        for (q, _) in p {
            o[q] = false;
        }
        o = open(&o, n, outside);
    }
    o
}

/// `m` without its relief thinner than the rule, corner-only contacts and specks (nothing is
/// added: for a label of a partition whose neighbours keep their pixels).
pub fn trim_mask(m: &Array2<bool>, rule: &WoodRule) -> Array2<bool> {
    without_specks(&open_unpinched(m, rule.relief, true), rule.min_area)
}

/// `m` without its 8-connected pieces of fewer than `min_area` pixels.
fn without_specks(m: &Array2<bool>, min_area: usize) -> Array2<bool> {
    if min_area <= 1 {
        return m.clone();
    }
    let (labels, count) = raster::components(m);
    let mut size = vec![0usize; count as usize];
    for &l in labels.iter() {
        if l != NO_PIXEL {
            size[l as usize] += 1;
        }
    }
    labels.mapv(|l| l != NO_PIXEL && size[l as usize] >= min_area)
}

/// One mask made cuttable: thin relief and specks removed, narrow slits filled, repeated until
/// nothing changes (at most [`MAX_ROUNDS`] times).
pub fn clean_mask(m: &Array2<bool>, rule: &WoodRule) -> Array2<bool> {
    clean_mask_with(m, rule, Slits::Fill)
}

/// What a narrow slit becomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slits {
    /// Raised wood (the block prints there): for blocks whose paint the pixel should keep.
    Fill,
    /// A wider carving (the relief beside it gives way): for blocks that add paint over
    /// others, such as shadows, where filling would darken more than the analysis asked.
    Widen,
}

/// [`clean_mask`] with the choice of what narrow slits become.
pub fn clean_mask_with(m: &Array2<bool>, rule: &WoodRule, slits_become: Slits) -> Array2<bool> {
    let mut m = m.clone();
    for _ in 0..MAX_ROUNDS {
        let relief = without_specks(&open_unpinched(&m, rule.relief, true), rule.min_area);
        // the carving, opened: outside the print is not carved
        let carved = relief.mapv(|b| !b);
        let wide = open_unpinched(&carved, rule.slit, false);
        if relief == m && wide == carved {
            return m;
        }
        // a narrow slit is filled with whole squares of relief, so the filling is wide
        // enough itself where it bridges a thin neck of carving
        let slits = Array2::from_shape_fn(m.dim(), |q| carved[q] && !wide[q]);
        m = match slits_become {
            Slits::Fill => {
                let mut next = thicken(&slits, rule.relief);
                next.zip_mut_with(&relief, |a, &b| *a |= b);
                next
            }
            Slits::Widen => {
                // carve a whole square around each narrow slit pixel
                let mut next = relief;
                clear_around(&mut next, &slits, rule.slit.saturating_sub(1));
                next
            }
        };
    }
    // not settled: the relief rule wins (thin relief breaks), then a slit too narrow fills
    // with ink by whole tiles if it should
    let relief = without_specks(&open_unpinched(&m, rule.relief, true), rule.min_area);
    match slits_become {
        Slits::Fill => fill_slits_by_tiles(relief, rule),
        Slits::Widen => relief,
    }
}

/// `m`'s narrow slits filled with raised wood by whole tiles: the print cut into a fixed grid
/// of tiles at least the rule's squares wide (see [`tile_span`]), every tile holding a pixel
/// of a narrow slit raised all over, until no slit is narrow. Only wood is added, each tile a
/// square of relief, so the relief stays wide enough; each round raises at least one more
/// tile, at most `4 MAX_ROUNDS` rounds.
fn fill_slits_by_tiles(mut m: Array2<bool>, rule: &WoodRule) -> Array2<bool> {
    let (h, w) = m.dim();
    let n = rule.partition_side();
    if n > h || n > w {
        return m;
    }
    for _ in 0..4 * MAX_ROUNDS {
        let carved = m.mapv(|b| !b);
        let wide = open(&carved, rule.slit, false);
        let tiles: std::collections::BTreeSet<((usize, usize), (usize, usize))> = carved
            .indexed_iter()
            .filter(|&(q, &c)| c && !wide[q])
            .map(|((y, x), _)| (tile_span(y, h, n), tile_span(x, w, n)))
            .collect();
        if tiles.is_empty() {
            break;
        }
        for ((y0, y1), (x0, x1)) in tiles {
            m.slice_mut(ndarray::s![y0..y1, x0..x1]).fill(true);
        }
    }
    m
}

/// Lines (`strokes`, drawn with the rule's brush) added to the raised wood of `solid` where
/// they leave room to cut: wherever a stroke comes closer to the rest than the narrowest
/// slit, the stroke gives way there (its pixels beside the slit are dropped, and what is
/// left too thin goes), so crowded lines such as fur or foliage edges thin out instead of
/// merging into a solid patch. `solid` must meet the rule itself.
pub fn add_strokes(solid: &Array2<bool>, strokes: &Array2<bool>, rule: &WoodRule) -> Array2<bool> {
    let mut strokes = Array2::from_shape_fn(solid.dim(), |q| strokes[q] && !solid[q]);
    for _ in 0..MAX_ROUNDS {
        let m = Array2::from_shape_fn(solid.dim(), |q| solid[q] || strokes[q]);
        let relief = open_unpinched(&m, rule.relief, true);
        let carved = relief.mapv(|b| !b);
        let wide = open(&carved, rule.slit, false);
        let slits = Array2::from_shape_fn(solid.dim(), |q| carved[q] && !wide[q]);
        let thin = Array2::from_shape_fn(solid.dim(), |q| m[q] && !relief[q]);
        if !slits.iter().any(|&b| b) && !thin.iter().any(|&b| b) {
            break;
        }
        strokes.zip_mut_with(&thin, |s, &t| *s &= !t);
        clear_around(&mut strokes, &slits, rule.slit);
    }
    let m = Array2::from_shape_fn(solid.dim(), |q| solid[q] || strokes[q]);
    clean_mask(&m, rule)
}

/// A label other than `own` that fills an n x n window around `q` but for `q` itself: given
/// it, `q` lies in a square of that label (the first such window in raster order).
fn fitting_label(labels: &Array2<u32>, q: (usize, usize), n: usize, own: u32) -> Option<u32> {
    let (h, w) = labels.dim();
    if n > h || n > w {
        return None;
    }
    let (y0, x0) = (q.0.saturating_sub(n - 1), q.1.saturating_sub(n - 1));
    for wy in y0..=q.0.min(h - n) {
        for wx in x0..=q.1.min(w - n) {
            let mut label = None;
            let fits = (wy..wy + n).all(|y| {
                (wx..wx + n).all(|x| {
                    if (y, x) == q {
                        return true;
                    }
                    let l = labels[[y, x]];
                    l != own && *label.get_or_insert(l) == l
                })
            });
            if fits {
                if let Some(l) = label {
                    return Some(l);
                }
            }
        }
    }
    None
}

/// Per pixel, whether its label keeps it: it lies in an n x n square of its label and not in
/// a speck. Each label is opened on its own bounding box (outside the print counts as no
/// label's, so nothing beyond the box can widen it).
fn kept_by_labels(labels: &Array2<u32>, count: usize, n: usize, min_area: usize) -> Array2<bool> {
    let (h, w) = labels.dim();
    // per label its bounding box (y0, y1, x0, x1), exclusive ends
    let mut boxes = vec![(usize::MAX, 0, usize::MAX, 0); count];
    for ((y, x), &l) in labels.indexed_iter() {
        if let Some(b) = boxes.get_mut(l as usize) {
            *b = (b.0.min(y), b.1.max(y + 1), b.2.min(x), b.3.max(x + 1));
        }
    }
    // each label's kept pixels within its box, and the box's corner
    let kept_by: Vec<_> = (0..count as u32)
        .into_par_iter()
        .map(|c| {
            let (y0, y1, x0, x1) = boxes[c as usize];
            (y0 < y1).then(|| {
                let window = labels.slice(ndarray::s![y0..y1, x0..x1]);
                let m = window.mapv(|l| l == c);
                ((y0, x0), without_specks(&open(&m, n, false), min_area))
            })
        })
        .collect();
    let mut kept = Array2::from_elem((h, w), false);
    for ((y0, x0), k) in kept_by.into_iter().flatten() {
        let (kh, kw) = k.dim();
        kept.slice_mut(ndarray::s![y0..y0 + kh, x0..x0 + kw])
            .zip_mut_with(&k, |a, &b| *a |= b);
    }
    kept
}

/// How far around a pixel [`nearest_of`] looks before it takes the whole raster (px).
const NEAREST_REACH: usize = 32;

/// For each pixel of `at`, the flat index of the nearest pixel where `feature` holds, exactly
/// as [`raster::nearest_feature`] with [`Ties::Right`] finds it on the whole raster of size
/// `dim` (`None` where there is none): of the nearest, the rightmost, then the upper. Looked
/// for ring by ring (the square rings of pixels `r` away along the larger axis) until no
/// farther ring can hold one as near; a pixel with nothing within [`NEAREST_REACH`] takes
/// the whole raster's transform, and so does every pixel after it, or after the rings have
/// read four times the raster's pixels (many lost pixels far from a feature, as on a fine
/// print raster): the transform is then the cheaper way to the same answer.
fn nearest_of(
    dim: (usize, usize),
    at: &[(usize, usize)],
    feature: impl Fn((usize, usize)) -> bool,
) -> Vec<Option<usize>> {
    let (h, w) = dim;
    let mut whole: Option<Array2<u32>> = None;
    let whole_of = |whole: &mut Option<Array2<u32>>, (y, x): (usize, usize)| {
        let whole = whole.get_or_insert_with(|| {
            raster::nearest_feature(&Array2::from_shape_fn(dim, &feature), Ties::Right)
        });
        let i = whole[[y, x]];
        (i != NO_PIXEL).then_some(i as usize)
    };
    let budget = 4 * h * w;
    let mut read = 0;
    at.iter()
        .map(|&(y, x)| {
            if whole.is_some() || read > budget {
                return whole_of(&mut whole, (y, x));
            }
            // (squared distance, the column reversed, the row): the smallest wins
            let mut best: Option<(usize, std::cmp::Reverse<usize>, usize)> = None;
            let consider = |best: &mut Option<_>, fy: usize, fx: usize| {
                if feature((fy, fx)) {
                    let key = (
                        fy.abs_diff(y).pow(2) + fx.abs_diff(x).pow(2),
                        std::cmp::Reverse(fx),
                        fy,
                    );
                    if best.is_none_or(|b| key < b) {
                        *best = Some(key);
                    }
                }
            };
            for r in 0..=NEAREST_REACH {
                // the ring r away: its top and bottom rows whole, the rows between at its two ends
                let (xa, xb) = (x.saturating_sub(r), (x + r).min(w - 1));
                read += 8 * r + 1;
                for fy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                    if fy.abs_diff(y) == r {
                        (xa..=xb).for_each(|fx| consider(&mut best, fy, fx));
                    } else {
                        for fx in [x.checked_sub(r), Some(x + r).filter(|&v| v < w)]
                            .into_iter()
                            .flatten()
                        {
                            consider(&mut best, fy, fx);
                        }
                    }
                }
                let covers = y <= r && y + r >= h - 1 && x <= r && x + r >= w - 1;
                match best {
                    // nothing on a farther ring is within (r + 1)²
                    Some((d2, std::cmp::Reverse(fx), fy)) if d2 < (r + 1) * (r + 1) => {
                        return Some(fy * w + fx)
                    }
                    None if covers => return None,
                    _ => {}
                }
            }
            whole_of(&mut whole, (y, x))
        })
        .collect()
}

/// The pixels of a partition that are not yet cuttable: those outside every n x n square of
/// their own label, those in specks, and the upper pixel of each corner-only contact of a
/// label with itself (see [`pinches`]).
fn unsettled(labels: &Array2<u32>, count: usize, n: usize, min_area: usize) -> Array2<bool> {
    let mut bad = kept_by_labels(labels, count, n, min_area);
    bad.mapv_inplace(|k| !k);
    let (h, w) = labels.dim();
    for y in 0..h.saturating_sub(1) {
        for x in 0..w.saturating_sub(1) {
            let (a, b, c, d) = (
                labels[[y, x]],
                labels[[y, x + 1]],
                labels[[y + 1, x]],
                labels[[y + 1, x + 1]],
            );
            if a == d && b != a && c != a {
                bad[[y, x]] = true;
            }
            if b == c && a != b && d != b {
                bad[[y, x + 1]] = true;
            }
        }
    }
    bad
}

/// The tile of the print that `v` lies in along an axis of `len` px cut into tiles of `n`
/// (the last tile takes the rest, so it is `n` to `2n - 1` px long): its first and past-last
/// pixel. Needs `n <= len`.
fn tile_span(v: usize, len: usize, n: usize) -> (usize, usize) {
    let last = len / n - 1;
    let i = (v / n).min(last);
    (i * n, if i == last { len } else { i * n + n })
}

/// The partition's unsettled pixels settled by whole tiles: the print is cut into a fixed grid
/// of tiles at least n x n, and every tile holding an unsettled pixel is painted all in one
/// label, the one most of the tile has (ties: the smaller label). A tile already all one
/// label and still unsettled (a speck, or a corner-only contact where four tiles meet) takes
/// the label most of the pixels around it have. A tile of one label lies in a square of it
/// whatever its neighbours become, so each round settles what it paints and the unsettled
/// pixels can only be beside it; at most `4 MAX_ROUNDS` rounds. Returns the number of pixels
/// relabelled.
fn settle_by_tiles(labels: &mut Array2<u32>, count: usize, n: usize, min_area: usize) -> usize {
    let (h, w) = labels.dim();
    if n > h || n > w {
        return 0;
    }
    let mut moved = 0;
    for _ in 0..4 * MAX_ROUNDS {
        let bad = unsettled(labels, count, n, min_area);
        let tiles: std::collections::BTreeSet<((usize, usize), (usize, usize))> = bad
            .indexed_iter()
            .filter(|&(_, &b)| b)
            .map(|((y, x), _)| (tile_span(y, h, n), tile_span(x, w, n)))
            .collect();
        if tiles.is_empty() {
            break;
        }
        for ((y0, y1), (x0, x1)) in tiles {
            let mut inside = std::collections::BTreeMap::new();
            for &l in labels.slice(ndarray::s![y0..y1, x0..x1]).iter() {
                *inside.entry(l).or_insert(0usize) += 1;
            }
            let most = |counts: &std::collections::BTreeMap<u32, usize>| {
                counts
                    .iter()
                    .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
                    .map(|(&l, _)| l)
            };
            let to = if inside.len() > 1 {
                most(&inside)
            } else {
                // the ring of pixels around the tile, but its own label
                let own = labels[[y0, x0]];
                let mut around = std::collections::BTreeMap::new();
                for y in y0.saturating_sub(1)..(y1 + 1).min(h) {
                    for x in x0.saturating_sub(1)..(x1 + 1).min(w) {
                        let l = labels[[y, x]];
                        if l != own {
                            *around.entry(l).or_insert(0usize) += 1;
                        }
                    }
                }
                most(&around)
            };
            if let Some(to) = to {
                for l in labels.slice_mut(ndarray::s![y0..y1, x0..x1]).iter_mut() {
                    if *l != to {
                        *l = to;
                        moved += 1;
                    }
                }
            }
        }
    }
    moved
}

/// A partition made cuttable in place: every label's pixels that are thinner than the rule or
/// in specks (the lost pixels) first take the label of the nearest pixel that keeps its own,
/// whatever its label (the Voronoi cells of the kept pixels: a texture of interleaved labels
/// goes to the regions around it at once: on a 12 MP photo's print raster, 24% of the
/// pixels lost at first, the trades alone left 2.4% after 16 rounds, this 0.04% after
/// five); then those still lost go to the nearest kept pixel of another label, repeated
/// while that leaves at least 3% fewer lost (at most `2 MAX_ROUNDS` rounds in all); what
/// that leaves unsettled (where three or
/// more labels meet in narrow places the moves hand each other the same pixels back and
/// forth) and the corner-only contacts are then settled by whole tiles ([`settle_by_tiles`]). Labels are `0..count`; since every label is each other's carving,
/// relief and slits share the larger square, and outside the print counts as no label's: a
/// label along the edge is a square wide inside the print, or the carving of the others
/// would be a narrow slit against the block's uncut margin. Returns the number of
/// relabellings (a pixel may be counted more than once).
pub fn clean_partition(labels: &mut Array2<u32>, count: usize, rule: &WoodRule) -> usize {
    let n = rule.partition_side();
    let mut moved = 0;
    let mut before = usize::MAX;
    for round in 0..2 * MAX_ROUNDS {
        let kept = kept_by_labels(labels, count, n, rule.min_area);
        let lost = kept.iter().filter(|&&b| !b).count();
        // done, nothing to grow from, or the moves hand pixels back and forth (under 3%
        // fewer lost than the round before)
        if lost == 0 || lost == kept.len() || lost > before - before / 32 {
            break;
        }
        before = lost;
        let flat: Vec<u32> = labels.iter().copied().collect();
        if round == 0 {
            // first the Voronoi cells of the kept pixels: a lost pixel nearest a kept pixel
            // of another label takes that label, so a texture of interleaved labels goes
            // whole to the regions around it in one step instead of trading pixels
            let near = raster::nearest_feature(&kept, Ties::Right);
            for ((q, l), &k) in labels.indexed_iter_mut().zip(kept.iter()) {
                let f = near[q];
                if !k && f != NO_PIXEL && flat[f as usize] != *l {
                    *l = flat[f as usize];
                    moved += 1;
                }
            }
            continue;
        }
        // each lost pixel goes to the nearest kept pixel of another label (its own label's
        // nearest kept pixel would hand it straight back)
        // each label's lost pixels in raster order
        let mut lost_by = vec![Vec::new(); count];
        for ((q, &l), &k) in labels.indexed_iter().zip(kept.iter()) {
            if !k {
                if let Some(v) = lost_by.get_mut(l as usize) {
                    v.push(q);
                }
            }
        }
        let moves: Vec<Vec<((usize, usize), u32)>> = lost_by
            .into_par_iter()
            .enumerate()
            .map(|(c, lost_here)| {
                let c = c as u32;
                if lost_here.is_empty() {
                    return Vec::new();
                }
                let others = |q: (usize, usize)| kept[q] && labels[q] != c;
                let nearest = nearest_of(labels.dim(), &lost_here, others);
                lost_here
                    .into_iter()
                    .zip(nearest)
                    .filter_map(|(q, near)| {
                        fitting_label(labels, q, n, c)
                            .or_else(|| near.map(|i| flat[i]))
                            .map(|to| (q, to))
                    })
                    .collect()
            })
            .collect();
        for (q, to) in moves.into_iter().flatten() {
            labels[q] = to;
            moved += 1;
        }
    }
    moved + settle_by_tiles(labels, count, n, rule.min_area)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_rows(rows: &[&str]) -> Array2<bool> {
        Array2::from_shape_fn((rows.len(), rows[0].len()), |(y, x)| {
            rows[y].as_bytes()[x] == b'#'
        })
    }

    #[test]
    fn nearest_of_finds_what_the_whole_transform_finds() {
        let shapes = [
            (9, 13, 3),
            (40, 70, 25),
            (60, 90, 400),
            (75, 80, 0),
            (30, 120, 2000),
            (60, 90, 3),
        ];
        for m in raster::tests::random_masks(5, &shapes, 3) {
            let whole = raster::nearest_feature(&m, Ties::Right);
            let (h, w) = m.dim();
            // a few scattered pixels, and a cluster (the window then misses far features)
            let at: Vec<(usize, usize)> = (0..h * w).step_by(7).map(|i| (i / w, i % w)).collect();
            let cluster: Vec<(usize, usize)> = vec![(h / 2, w / 2), (h / 2, w / 2 + 1)];
            // every pixel: with few features the rings pass their budget and the rest of the
            // pixels are read off the whole transform
            let every: Vec<(usize, usize)> = (0..h * w).map(|i| (i / w, i % w)).collect();
            for at in [at, cluster, every] {
                let got = nearest_of(m.dim(), &at, |q| m[q]);
                for (q, g) in at.iter().zip(got) {
                    let want = (whole[*q] != NO_PIXEL).then(|| whole[*q] as usize);
                    assert_eq!(g, want, "{h}x{w} at {q:?}");
                }
            }
        }
    }

    #[test]
    fn pinches_are_the_diagonal_only_windows() {
        let shapes = [(1, 7, 2), (7, 1, 2), (2, 2, 2), (13, 17, 2), (30, 40, 3)];
        for m in raster::tests::random_masks(9, &shapes, 4) {
            let (h, w) = m.dim();
            let mut want = Vec::new();
            for y in 0..h.saturating_sub(1) {
                for x in 0..w.saturating_sub(1) {
                    let (a, b, c, d) = (m[[y, x]], m[[y, x + 1]], m[[y + 1, x]], m[[y + 1, x + 1]]);
                    if a && d && !b && !c {
                        want.push(((y, x), (y, x + 1)));
                    } else if b && c && !a && !d {
                        want.push(((y, x + 1), (y, x)));
                    }
                }
            }
            assert_eq!(pinches(&m), want, "{m:?}");
        }
        assert!(pinches(&Array2::from_elem((4, 0), false)).is_empty());
    }

    #[test]
    fn the_rule_follows_the_print_scale() {
        // 2.255 px/mm: 0.6 mm of relief is 1.35 px, 2 px across the axis and 1.41 px on the
        // diagonal; 0.8 mm of slit is 1.8 px, 2 px on the axis but only 1.41 on the diagonal
        let r = WoodRule::at_scale(2.255, 0.7, 0.7, 0.05, 1.0);
        assert_eq!((r.relief, r.slit, r.min_area), (2, 3, 6));
        // 3.2 px/mm: 1.92 px of relief needs 2 on the axis, 3 on the diagonal
        let r = WoodRule::at_scale(3.2, 0.7, 0.7, 0.05, 1.0);
        assert_eq!((r.relief, r.slit), (3, 3));
        // the thesis' 4 px/mm: 2.4 -> 3 and 3.2 -> 4 (diagonal 2.7 and 3.26)
        let r = WoodRule::at_scale(4.0, 0.7, 0.7, 0.05, 1.0);
        assert_eq!((r.relief, r.slit, r.min_area), (3, 4, 16));
    }

    #[test]
    fn opening_drops_one_pixel_lines_and_keeps_two_pixel_ones() {
        let m = from_rows(&[
            "..........",
            ".#######..",
            "..........",
            ".######...",
            ".######...",
            "......#...",
        ]);
        let o = open(&m, 2, false);
        assert!(!o.row(1).iter().any(|&b| b), "the one-pixel line goes");
        assert_eq!(o.row(3), m.row(3));
        assert_eq!(o.row(4), m.row(4));
        assert!(!o[[5, 6]], "the one-pixel spur goes");
    }

    #[test]
    fn the_margin_is_wood_for_relief() {
        // a one-pixel strip along the top edge is not thin: it joins the uncut margin
        let m = from_rows(&["#####", ".....", "....."]);
        assert_eq!(open(&m, 2, true), m);
        assert!(!open(&m, 2, false).iter().any(|&b| b));
    }

    #[test]
    fn clean_mask_fills_slits_and_drops_specks() {
        let m = from_rows(&[
            "############",
            "############",
            "#####.######",
            "#####.######",
            "############",
            "............",
            "............",
            "..##........",
            "..##........",
        ]);
        let rule = WoodRule {
            relief: 2,
            slit: 2,
            min_area: 6,
        };
        let c = clean_mask(&m, &rule);
        assert!(c[[2, 5]] && c[[3, 5]], "the one-pixel slit is filled");
        assert!(!c[[7, 2]], "the 4-pixel speck goes");
        assert_eq!(open(&c, 2, true), c);
        assert_eq!(open(&c.mapv(|b| !b), 2, false), c.mapv(|b| !b));
    }

    #[test]
    fn clean_partition_gives_specks_to_the_colour_around_them() {
        // label 0 everywhere, a one-pixel line of 1 and a single pixel of 2 inside
        let mut l = Array2::from_elem((8, 10), 0u32);
        for x in 1..9 {
            l[[2, x]] = 1;
        }
        l[[5, 5]] = 2;
        // a proper 3x3 region of 2 survives
        for y in 5..8 {
            for x in 0..3 {
                l[[y, x]] = 2;
            }
        }
        let before = l.clone();
        let rule = WoodRule {
            relief: 2,
            slit: 2,
            min_area: 4,
        };
        let moved = clean_partition(&mut l, 3, &rule);
        let changed = l.iter().zip(before.iter()).filter(|(a, b)| a != b).count();
        assert_eq!(changed, 9);
        assert!(moved >= changed);
        assert!(l.row(2).iter().all(|&v| v == 0));
        assert_eq!(l[[5, 5]], 0);
        for y in 5..8 {
            for x in 0..3 {
                assert_eq!(l[[y, x]], before[[y, x]]);
            }
        }
        for c in 0..3 {
            let m = l.mapv(|v| v == c);
            assert_eq!(open(&m, 2, false), m, "label {c} is 2-open");
        }
    }

    /// A label map of `count` colours painted with small random rectangles (1 to 4 px a
    /// side) over each other: narrow places and three-colour junctions everywhere.
    fn speckled(h: usize, w: usize, count: u32, seed: u64) -> Array2<u32> {
        let mut state = seed;
        let mut next = move |m: usize| {
            // a linear congruential generator (Knuth's MMIX constants)
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % m as u64) as usize
        };
        let mut l = Array2::from_elem((h, w), 0u32);
        for _ in 0..h * w / 3 {
            let (y, x) = (next(h), next(w));
            let (dy, dx) = (1 + next(4), 1 + next(4));
            let c = next(count as usize) as u32;
            l.slice_mut(ndarray::s![y..(y + dy).min(h), x..(x + dx).min(w)])
                .fill(c);
        }
        l
    }

    #[test]
    fn a_cleaned_partition_leaves_its_dry_blocks_nothing_to_trim_and_no_narrow_slits() {
        // the rule at the cat recipe's 2.255 px/mm: relief 2, slit 3, pieces of 6 px
        let rule = WoodRule::at_scale(2.255, 0.7, 0.7, 0.05, 1.0);
        for seed in 1..4 {
            let count = 4;
            let mut l = speckled(40, 53, count, seed);
            clean_partition(&mut l, count as usize, &rule);
            for c in 0..count {
                let block = l.mapv(|v| v == c);
                let trimmed = trim_mask(&block, &rule);
                let lost = block
                    .iter()
                    .zip(trimmed.iter())
                    .filter(|(a, b)| **a && !**b)
                    .count();
                assert_eq!(
                    lost, 0,
                    "seed {seed}: the block of label {c} loses {lost} px to the trim"
                );
                let carved = block.mapv(|b| !b);
                let narrow = carved
                    .iter()
                    .zip(open(&carved, rule.slit, false).iter())
                    .filter(|(a, b)| **a && !**b)
                    .count();
                assert_eq!(
                    narrow, 0,
                    "seed {seed}: the block of label {c} has {narrow} px of narrow slits"
                );
            }
        }
    }

    #[test]
    fn a_cleaned_mask_keeps_no_narrow_slit_nor_thin_relief() {
        let rule = WoodRule::at_scale(3.2, 0.7, 0.7, 0.05, 1.0);
        for seed in 1..6 {
            let m = speckled(40, 53, 2, seed).mapv(|l| l == 0);
            let c = clean_mask(&m, &rule);
            assert_eq!(open(&c, rule.relief, true), c, "seed {seed}: thin relief");
            let carved = c.mapv(|b| !b);
            assert_eq!(
                open(&carved, rule.slit, false),
                carved,
                "seed {seed}: narrow slits"
            );
        }
    }

    #[test]
    fn thicken_makes_lines_the_brush_wide() {
        let m = from_rows(&["......", ".####.", "......"]);
        let t = thicken(&m, 2);
        assert_eq!(t.iter().filter(|&&b| b).count(), 10);
        assert_eq!(open(&t, 2, false), t);
    }
}

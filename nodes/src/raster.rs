//! Shared raster helpers: the exact Euclidean distance transform and the mirrored border.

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
    // Columns first: work on the transpose so every column is a contiguous slice.
    let columns = features.t().as_standard_layout().into_owned();
    let columns = columns.as_slice().expect("standard layout");
    let mut down = vec![0u64; w * h];
    down.par_chunks_mut(h).zip(columns.par_chunks(h)).for_each_init(
        || Envelope::with_capacity(h),
        |env, (out, col)| {
            let f: Vec<u64> = col.iter().map(|&b| if b { 0 } else { NO_FEATURE }).collect();
            env.transform(&f, out);
        },
    );
    let down = Array2::from_shape_vec((w, h), down).expect("shape matches");
    let rows = down.t().as_standard_layout().into_owned();
    let rows = rows.as_slice().expect("standard layout");
    let mut out = vec![0u64; w * h];
    out.par_chunks_mut(w).zip(rows.par_chunks(w)).for_each_init(
        || Envelope::with_capacity(w),
        |env, (out, row)| env.transform(row, out),
    );
    Array2::from_shape_vec((h, w), out).expect("shape matches")
}

/// The longest side [`squared_edt`] takes (its integer arithmetic is exact below it).
pub const MAX_SIDE: usize = 1 << 20;

/// The lower envelope of the parabolas `y = (x - q)² + f(q)` of one line, reused between lines.
struct Envelope {
    /// The sites (indices) of the parabolas on the envelope, left to right.
    sites: Vec<usize>,
    /// Where each site's parabola starts to be lowest, a fraction `(numerator, denominator)`
    /// with a positive denominator; `None` for the first, lowest from minus infinity.
    starts: Vec<Option<(i64, i64)>>,
}

impl Envelope {
    fn with_capacity(n: usize) -> Self {
        Envelope {
            sites: Vec::with_capacity(n),
            starts: Vec::with_capacity(n),
        }
    }

    /// `out[x] = min over q of (x - q)² + f[q]`, skipping sites with `f[q] == NO_FEATURE`.
    fn transform(&mut self, f: &[u64], out: &mut [u64]) {
        self.sites.clear();
        self.starts.clear();
        // exact in i64: lines are shorter than MAX_SIDE = 2^20 px, so f < 2^41 (a squared
        // distance within the raster), heights < 2^42 and every product below < 2^63
        debug_assert!(f.len() < MAX_SIDE);
        let height = |q: usize| f[q] as i64 + (q as i64) * (q as i64);
        for (q, &fq) in f.iter().enumerate() {
            if fq == NO_FEATURE {
                continue;
            }
            let start = loop {
                let Some(&p) = self.sites.last() else {
                    break None;
                };
                // where parabola q starts to be below parabola p (q > p)
                let s = (height(q) - height(p), 2 * (q as i64 - p as i64));
                match self.starts.last().copied().flatten() {
                    // p is nowhere lowest: q overtakes it before p overtakes its predecessor
                    Some((n, d)) if s.0 * d <= n * s.1 => {
                        self.sites.pop();
                        self.starts.pop();
                    }
                    _ => break Some(s),
                }
            };
            self.sites.push(q);
            self.starts.push(start);
        }
        if self.sites.is_empty() {
            out.fill(NO_FEATURE);
            return;
        }
        let mut k = 0;
        for (x, o) in out.iter_mut().enumerate() {
            while let Some(Some((n, d))) = self.starts.get(k + 1) {
                if *n < x as i64 * *d {
                    k += 1;
                } else {
                    break;
                }
            }
            let q = self.sites[k];
            let dx = x.abs_diff(q) as u64;
            *o = dx * dx + f[q];
        }
    }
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
mod tests {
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

    #[test]
    fn edt_matches_brute_force_on_random_masks() {
        let mut state = 7;
        for (h, w, density) in [
            (1, 1, 2),
            (1, 9, 3),
            (13, 1, 4),
            (17, 23, 10),
            (31, 29, 60),
            (8, 40, 2),
        ] {
            for _ in 0..5 {
                let m = Array2::from_shape_fn((h, w), |_| lcg(&mut state).is_multiple_of(density));
                assert_eq!(squared_edt(&m), brute_force(&m), "{h}x{w} mask {m:?}");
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

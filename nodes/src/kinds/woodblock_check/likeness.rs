//! Likeness of a print to its photo (issue 30): the SSIM of L*, the dark blotches the photo
//! does not have, and the mean colour of every named region, each on the print's raster.

use ndarray::{Array2, Array3};

use crate::api::UNLABELED;
use crate::color;
use crate::kinds::gaussian_blur;

use super::geometry::{pieces, Piece};

/// SSIM's stabilising constants for a data range of 100 (L*): `(0.01 L)²` and `(0.03 L)²`.
const C1: f64 = 1.0;
const C2: f64 = 9.0;

/// The mean structural similarity (Wang et al. 2004) of two L* maps: local means, variances
/// and covariance under a Gaussian window of `sigma` px (the `gaussian-blur` kind's kernel,
/// radius ⌈4σ⌉, mirrored borders; population moments), averaged over every pixel.
pub(super) fn ssim(a: &Array2<f32>, b: &Array2<f32>, sigma: f64) -> f64 {
    let g = |m: &Array2<f32>| gaussian_blur::blur(m, sigma);
    let (mu_a, mu_b) = (g(a), g(b));
    let (aa, bb, ab) = (g(&(a * a)), g(&(b * b)), g(&(a * b)));
    let (h, w) = a.dim();
    if h * w == 0 {
        return 1.0;
    }
    let mut sum = 0.0;
    for y in 0..h {
        let mut row = 0.0;
        for x in 0..w {
            let (ma, mb) = (mu_a[[y, x]] as f64, mu_b[[y, x]] as f64);
            let va = (aa[[y, x]] as f64 - ma * ma).max(0.0);
            let vb = (bb[[y, x]] as f64 - mb * mb).max(0.0);
            let cov = ab[[y, x]] as f64 - ma * mb;
            row += ((2.0 * ma * mb + C1) * (2.0 * cov + C2)) / ((ma * ma + mb * mb + C1) * (va + vb + C2));
        }
        sum += row;
    }
    sum / (h * w) as f64
}

/// The 8-connected pieces where the print's L* is more than `darker` below the photo's,
/// whose area is within `[min_px, max_px]` pixels: dark spots the photo does not have.
pub(super) fn blotches(
    print_l: &Array2<f32>,
    photo_l: &Array2<f32>,
    darker: f64,
    min_px: f64,
    max_px: f64,
) -> Vec<Piece> {
    let dark = Array2::from_shape_fn(print_l.dim(), |p| {
        (print_l[p] as f64) < photo_l[p] as f64 - darker
    });
    pieces(&dark)
        .into_iter()
        .filter(|p| (p.pixels as f64) >= min_px && (p.pixels as f64) <= max_px)
        .collect()
}

/// One named region's mean colour in the print and in the photo.
pub(super) struct RegionColour {
    pub(super) label: u32,
    pub(super) pixels: usize,
    pub(super) print: [f64; 3],
    pub(super) photo: [f64; 3],
    /// CIE76 between the two means.
    pub(super) delta_e: f64,
    pub(super) centre: [f64; 2],
}

/// Per label of `regions` that has pixels, the mean Lab of `print` and of `photo` over it
/// (sums in raster order) and their CIE76 difference.
pub(super) fn region_colours(
    regions: &Array2<u32>,
    print: &Array3<f32>,
    photo: &Array3<f32>,
) -> Vec<RegionColour> {
    let n = regions
        .iter()
        .filter(|&&l| l != UNLABELED)
        .map(|&l| l as usize + 1)
        .max()
        .unwrap_or(0);
    let mut acc = vec![([0.0f64; 3], [0.0f64; 3], 0usize, 0.0f64, 0.0f64); n];
    for ((y, x), &l) in regions.indexed_iter() {
        if l == UNLABELED {
            continue;
        }
        let a = &mut acc[l as usize];
        for k in 0..3 {
            a.0[k] += print[[y, x, k]] as f64;
            a.1[k] += photo[[y, x, k]] as f64;
        }
        a.2 += 1;
        a.3 += x as f64 + 0.5;
        a.4 += y as f64 + 0.5;
    }
    acc.into_iter()
        .enumerate()
        .filter(|(_, a)| a.2 > 0)
        .map(|(l, (p, q, n, sx, sy))| {
            let nf = n as f64;
            let print = p.map(|v| v / nf);
            let photo = q.map(|v| v / nf);
            RegionColour {
                label: l as u32,
                pixels: n,
                print,
                photo,
                delta_e: color::delta_e76(print, photo),
                centre: [sx / nf, sy / nf],
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(h: usize, w: usize) -> Array2<f32> {
        Array2::from_shape_fn((h, w), |(_, x)| 20.0 + 60.0 * x as f32 / w as f32)
    }

    #[test]
    fn ssim_is_one_for_the_same_map_and_low_for_noise() {
        let a = ramp(40, 60);
        assert!((ssim(&a, &a, 3.0) - 1.0).abs() < 1e-9);
        // a fixed pseudo-random field of the ramp's mean
        let mut s = 12345u64;
        let noise = Array2::from_shape_fn((40, 60), |_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            20.0 + 60.0 * ((s >> 33) as f32 / (1u64 << 31) as f32)
        });
        assert!(ssim(&noise, &a, 3.0) < 0.3, "{}", ssim(&noise, &a, 3.0));
        // a flat map of the ramp's mean keeps the luminance term only
        let flat = Array2::from_elem((40, 60), 50.0f32);
        let f = ssim(&flat, &a, 3.0);
        assert!(f < 0.9 && f > 0.0, "{f}");
    }

    #[test]
    fn blotches_are_dark_spots_within_the_size_range() {
        let photo = Array2::from_elem((50, 50), 60.0f32);
        let mut print = photo.clone();
        // a 3x3 spot 30 darker, a single pixel 30 darker, a 20x20 patch only 10 darker
        for y in 10..13 {
            for x in 10..13 {
                print[[y, x]] = 30.0;
            }
        }
        print[[40, 40]] = 30.0;
        for y in 20..40 {
            for x in 20..40 {
                print[[y, x]] -= 10.0;
            }
        }
        let b = blotches(&print, &photo, 20.0, 2.0, 100.0);
        assert_eq!(b.len(), 1);
        assert_eq!(b[0].pixels, 9);
    }

    #[test]
    fn a_region_keeps_its_mean_colour_difference() {
        let regions = Array2::from_shape_fn((4, 4), |(y, _)| if y < 2 { 0 } else { 2 });
        let photo = Array3::from_shape_fn((4, 4, 3), |(_, _, k)| [50.0, 10.0, 0.0][k]);
        let print = Array3::from_shape_fn((4, 4, 3), |(y, _, k)| {
            if y < 2 {
                [50.0, 10.0, 0.0][k]
            } else {
                [50.0, 10.0, 0.0][k] + [0.0, 3.0, 4.0][k]
            }
        });
        let r = region_colours(&regions, &print, &photo);
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].label, r[1].label), (0, 2));
        assert!(r[0].delta_e.abs() < 1e-9);
        assert!((r[1].delta_e - 5.0).abs() < 1e-6);
    }
}

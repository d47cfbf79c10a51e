//! Tonal shapes (issue 30): where a photo is darker, or lighter, than the paint its colour map
//! prints there, over an area a woodblock holds. The shading and detail kinds' default
//! placement: a block adds a tone only where the photo has it.
//!
//! The photo's lightness is CIE L* (D65) blurred by a Gaussian of σ px (the `gaussian-blur`
//! kind's kernel, mirrored borders), so a shape follows the photo's gradient at that scale
//! and not its grain (JPEG noise, fur). A pixel is taken where that lightness is at least
//! `contrast` L* beyond its colour's paint; the shapes are then opened by a disk of the
//! wood's narrowest feature (what the press holds) and pieces, and holes, of less than
//! `min_area` px are dropped and filled.

use ndarray::Array2;
use rayon::prelude::*;

use crate::api::{Image, LabelMap, UNLABELED};
use crate::color;
use crate::kinds::edges::{dilate_mask, erode_mask};
use crate::kinds::gaussian_blur;
use crate::raster;

/// The photo's L* blurred by a Gaussian of `sigma` px within each colour region of `colors`:
/// the normalised convolution `G * (L · M) / G * M` over the region's mask `M`, so a
/// region's tone near its border is its own and not its neighbour's (no halo of a dark
/// neighbour along a light region's edge). Unlabelled pixels are blurred among themselves.
pub fn lightness(image: &Image, colors: &LabelMap, sigma: f64) -> Array2<f32> {
    let l = color::lightness_of(&color::image_lab(image));
    if sigma <= 0.0 {
        return l;
    }
    let mut keys: Vec<u32> = colors.labels.iter().copied().collect();
    keys.sort_unstable();
    keys.dedup();
    let blurred: Vec<(Array2<f32>, Array2<f32>)> = keys
        .par_iter()
        .map(|&k| {
            let m = colors.labels.mapv(|v| if v == k { 1.0f32 } else { 0.0 });
            let lm = &l * &m;
            (gaussian_blur::blur(&lm, sigma), gaussian_blur::blur(&m, sigma))
        })
        .collect();
    let mut out = l;
    for ((p, o), v) in out.indexed_iter_mut().zip(colors.labels.iter()) {
        let (lm, m) = &blurred[keys.binary_search(v).expect("every label is a key")];
        if m[p] > 1e-6 {
            *o = lm[p] / m[p];
        }
    }
    out
}

/// The L* of the photo blurred by a Gaussian of `sigma` px in linear light, across regions:
/// the photo as it is seen at that scale (as `woodblock-check` compares a print).
pub fn seen_lightness(image: &Image, sigma: f64) -> Array2<f32> {
    let seen = if sigma > 0.0 {
        gaussian_blur::blur_linear(image, sigma)
    } else {
        image.clone()
    };
    color::lightness_of(&color::image_lab(&seen))
}

/// The pixels (of `within`, when given) whose `light` is at least `contrast` below the L*
/// of the paint the colour map has there.
pub fn darker_than_paint(
    light: &Array2<f32>,
    colors: &LabelMap,
    within: Option<&Array2<bool>>,
    contrast: f64,
) -> Array2<bool> {
    where_tone(light, colors, within, |l, paint| l - paint <= -contrast)
}

/// The pixels (of `within`, when given) where `take(light, paint L*)` holds for the colour
/// the colour map has there.
pub fn where_tone(
    light: &Array2<f32>,
    colors: &LabelMap,
    within: Option<&Array2<bool>>,
    take: impl Fn(f64, f64) -> bool,
) -> Array2<bool> {
    let paint_l: Vec<f64> = colors.colors.iter().map(|&c| color::srgb8_to_lab(c)[0]).collect();
    Array2::from_shape_fn(light.dim(), |p| {
        let l = colors.labels[p];
        if l == UNLABELED || (l as usize) >= paint_l.len() || within.is_some_and(|m| !m[p]) {
            return false;
        }
        take(light[p] as f64, paint_l[l as usize])
    })
}

/// `mask` as shapes a block holds: opened by a disk of radius `open_r` px (parts narrower
/// than its diameter go), closed by the same disk, then its 8-connected pieces under
/// `min_px` pixels dropped and its holes (4-connected) under `min_px` filled.
pub fn holdable(mask: &Array2<bool>, open_r: f64, min_px: f64) -> Array2<bool> {
    let mut m = mask.clone();
    if open_r >= 0.5 {
        m = dilate_mask(&erode_mask(&m, open_r), open_r);
        m = erode_mask(&dilate_mask(&m, open_r), open_r);
    }
    let m = drop_small(&m, min_px);
    let holes = drop_small(&m.mapv(|b| !b), min_px);
    holes.mapv(|b| !b)
}

/// `mask` without its 8-connected pieces of fewer than `min_px` pixels.
pub fn drop_small(mask: &Array2<bool>, min_px: f64) -> Array2<bool> {
    if min_px <= 1.0 {
        return mask.clone();
    }
    let (labels, n) = raster::components(mask);
    let mut size = vec![0usize; n as usize];
    for &l in labels.iter() {
        if l != raster::NO_PIXEL {
            size[l as usize] += 1;
        }
    }
    labels.mapv(|l| l != raster::NO_PIXEL && size[l as usize] as f64 >= min_px)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat_colors(h: usize, w: usize, rgb: [u8; 3]) -> LabelMap {
        LabelMap {
            labels: Array2::zeros((h, w)),
            colors: vec![rgb],
            names: vec![],
        }
    }

    #[test]
    fn only_a_tone_beyond_the_contrast_is_taken() {
        let colors = flat_colors(10, 20, [119, 119, 119]); // L* 50
        let light = Array2::from_shape_fn((10, 20), |(_, x)| 30.0 + 2.0 * x as f32);
        let dark = darker_than_paint(&light, &colors, None, 10.0);
        // L* <= 40: x <= 5
        assert!(dark[[3, 5]] && !dark[[3, 6]]);
        let lighter = where_tone(&light, &colors, None, |l, paint| l - paint >= 10.0);
        assert!(lighter[[3, 16]] && !lighter[[3, 14]]);
    }

    #[test]
    fn holdable_drops_specks_lines_and_fills_pinholes() {
        let mut m = Array2::from_elem((40, 40), false);
        for y in 5..25 {
            for x in 5..25 {
                m[[y, x]] = true;
            }
        }
        m[[15, 15]] = false; // a pinhole
        m[[35, 35]] = true; // a speck
        for x in 28..40 {
            m[[10, x]] = true; // a one-pixel line
        }
        let out = holdable(&m, 1.5, 10.0);
        assert!(out[[15, 15]], "pinhole filled");
        assert!(!out[[35, 35]], "speck dropped");
        assert!(!out[[10, 34]], "line opened away");
        assert!(out[[6, 6]] && out[[20, 20]]);
    }
}

//! Colour measures of a print: CIE Lab of the preview and of the photo blurred in linear light,
//! and masked means summed in a fixed order.

use ndarray::{Array2, Array3};
use rayon::prelude::*;

use crate::api::*;
use crate::color::{self, image_lab, lab_rows};
use crate::kinds::gaussian_blur;

/// The mean of `values` over the pixels where `keep`, summed row by row in a fixed order.
pub(super) fn mean_where(values: &Array2<f32>, keep: impl Fn(usize, usize) -> bool + Sync) -> Option<f64> {
    let rows: Vec<(f64, usize)> = (0..values.nrows())
        .into_par_iter()
        .map(|y| {
            let mut s = 0.0;
            let mut n = 0;
            for (x, &v) in values.row(y).iter().enumerate() {
                if keep(y, x) {
                    s += v as f64;
                    n += 1;
                }
            }
            (s, n)
        })
        .collect();
    let (s, n) = rows.iter().fold((0.0, 0), |(a, b), &(s, n)| (a + s, b + n));
    (n > 0).then(|| s / n as f64)
}

/// The photo blurred in linear light by a Gaussian of `sigma` px, in CIE Lab.
pub(super) fn blurred_lab(img: &Image, sigma: f64) -> Array3<f32> {
    if sigma <= 0.0 {
        return image_lab(img);
    }
    let (h, w) = (img.height(), img.width());
    let channels = gaussian_blur::blur_linear_channels(img, sigma);
    lab_rows(h, w, |y, x| {
        color::xyz_to_lab(color::linear_to_xyz(
            [0, 1, 2].map(|k| channels[k][[y, x]] as f64),
        ))
    })
}

pub(super) fn lab_at(lab: &Array3<f32>, y: usize, x: usize) -> [f64; 3] {
    [0, 1, 2].map(|k| lab[[y, x, k]] as f64)
}

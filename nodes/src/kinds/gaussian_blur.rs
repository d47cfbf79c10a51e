//! `gaussian-blur`: a separable Gaussian blur of a map.
//!
//! The kernel is `exp(-x² / 2σ²)` sampled at integer offsets, truncated at `r = ceil(4σ)`
//! pixels (the lost tails weigh under 1e-4) and normalised to sum to 1; rows are blurred first,
//! then columns. Borders are mirrored without repeating the edge pixel (OpenCV's
//! `BORDER_REFLECT_101`, its default), periodically when the kernel is wider than the map, so
//! a constant map stays constant. Every output pixel sums its taps in one fixed order, so the
//! result is the same bit for bit on any number of threads. The cost is
//! `width x height x min(2r + 1, 2 x side)` per pass: seconds for σ of tens of pixels on a
//! photo, minutes for σ of thousands.

use ndarray::Array2;
use rayon::prelude::*;

use crate::api::*;
use crate::raster::reflect101;

pub const KIND: NodeKind = NodeKind {
    name: "gaussian-blur",
    version: 1,
    doc: "blur a map with a Gaussian kernel (truncated at 4 sigma, mirrored borders)",
    inputs: &[PortSpec::new("map", PortType::Map, "the map to blur")],
    outputs: &[PortSpec::new(
        "blurred",
        PortType::Map,
        "the blurred map, same size",
    )],
    params: &[ParamSpec {
        name: "sigma",
        ty: ParamType::Length {
            min: 0.0,
            max: 1000.0,
        },
        default: Default::Length(Length::mm(1.0)),
        unit: "mm",
        doc: "the standard deviation of the Gaussian; 0 leaves the map unchanged",
    }],
    run,
};

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let map = inputs.map("map")?;
    let sigma = params.length("sigma")?;
    let (h, w) = map.dim();
    let sigma_px = sigma.to_px(ctx.scale_for(w, h));
    if !sigma_px.is_finite() || sigma_px < 0.0 {
        return Err(NodeError::new(format!(
            "parameter \"sigma\" ({sigma}) is {sigma_px} px, not a finite length of at least 0"
        )));
    }
    Ok(Outputs::from([("blurred", Value::Map(blur(map, sigma_px)))]))
}

/// `img` blurred by a Gaussian of `sigma` px in linear light (each sRGB channel linearised,
/// blurred, encoded again); the alpha is kept.
pub(crate) fn blur_linear(img: &Image, sigma: f64) -> Image {
    let (h, w) = (img.height(), img.width());
    let channels = blur_linear_channels(img, sigma);
    Image {
        rgb: ndarray::Array3::from_shape_fn((h, w, 3), |(y, x, k)| {
            crate::color::linear_to_srgb(channels[k][[y, x]] as f64) as f32
        }),
        alpha: img.alpha.clone(),
    }
}

/// The three linear-light channels of `img` (each sRGB channel linearised), each blurred by a
/// Gaussian of `sigma` px.
pub(crate) fn blur_linear_channels(img: &Image, sigma: f64) -> Vec<Array2<f32>> {
    let (h, w) = (img.height(), img.width());
    (0..3)
        .into_par_iter()
        .map(|k| {
            let lin = Array2::from_shape_fn((h, w), |(y, x)| {
                crate::color::srgb_to_linear(img.rgb[[y, x, k]] as f64) as f32
            });
            blur(&lin, sigma)
        })
        .collect()
}

/// The normalised kernel for `sigma` px, offsets `-r..=r`, `r = ceil(4 sigma)`.
fn kernel(sigma: f64) -> Vec<f32> {
    let r = (4.0 * sigma).ceil() as isize;
    let weights: Vec<f64> = (-r..=r)
        .map(|x| (-((x * x) as f64) / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f64 = weights.iter().sum();
    weights.iter().map(|&v| (v / sum) as f32).collect()
}

/// The taps `(offset, weight)` of `kernel` along a line of `n` pixels. When the kernel is
/// longer than the mirrored signal's period `2n - 2`, taps a whole period apart read the same
/// pixel and are summed into one (in increasing offset order), which keeps the cost bounded.
fn taps(kernel: &[f32], n: usize) -> Vec<(isize, f32)> {
    let r = (kernel.len() / 2) as isize;
    let period = 2 * (n.max(2) - 1);
    if kernel.len() <= period {
        return (-r..=r).zip(kernel.iter().copied()).collect();
    }
    let mut folded = vec![0f32; period];
    for (j, &k) in (-r..=r).zip(kernel) {
        folded[j.rem_euclid(period as isize) as usize] += k;
    }
    (0..period as isize).zip(folded).collect()
}

/// `map` blurred with a Gaussian of `sigma` px.
pub(crate) fn blur(map: &Array2<f32>, sigma: f64) -> Array2<f32> {
    let (h, w) = map.dim();
    if sigma <= 0.0 || h == 0 || w == 0 {
        return map.clone();
    }
    let k = kernel(sigma);
    let src = map.as_standard_layout();
    let src = src.as_slice().expect("standard layout");

    // rows: mirror each row into a padded line, then add the taps one after another
    let mut across = vec![0f32; h * w];
    if w == 1 {
        across.copy_from_slice(src);
    } else {
        let taps = taps(&k, w);
        let lo = taps.first().map_or(0, |t| t.0);
        let hi = taps.last().map_or(0, |t| t.0);
        across
            .par_chunks_mut(w)
            .zip(src.par_chunks(w))
            .for_each(|(out, row)| {
                let padded: Vec<f32> = (lo..hi + w as isize).map(|i| row[reflect101(i, w)]).collect();
                for &(off, weight) in &taps {
                    let start = (off - lo) as usize;
                    for (o, &v) in out.iter_mut().zip(&padded[start..start + w]) {
                        *o += weight * v;
                    }
                }
            });
    }

    // columns: each output row is a weighted sum of whole (mirrored) rows
    let mut down = vec![0f32; h * w];
    if h == 1 {
        down.copy_from_slice(&across);
    } else {
        let taps = taps(&k, h);
        down.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
            for &(off, weight) in &taps {
                let sy = reflect101(y as isize + off, h);
                for (o, &v) in out.iter_mut().zip(&across[sy * w..(sy + 1) * w]) {
                    *o += weight * v;
                }
            }
        });
    }
    Array2::from_shape_vec((h, w), down).expect("shape matches")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn lcg(state: &mut u64) -> f32 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 40) as f32 / (1u64 << 24) as f32
    }

    fn random_map(h: usize, w: usize, seed: u64) -> Array2<f32> {
        let mut state = seed;
        Array2::from_shape_fn((h, w), |_| lcg(&mut state))
    }

    fn run_blur(map: Array2<f32>, sigma: Length, print: Option<PrintSize>) -> Array2<f32> {
        let inputs = Inputs::new(BTreeMap::from([("map", Arc::new(Value::Map(map)))]));
        let params = Params::new(BTreeMap::from([("sigma".to_string(), ParamValue::Length(sigma))]));
        let ctx = Context {
            print,
            ..Context::default()
        };
        match (KIND.run)(&inputs, &params, &ctx).unwrap().remove("blurred") {
            Some(Value::Map(m)) => m,
            other => panic!("unexpected output {other:?}"),
        }
    }

    /// A direct 2-D evaluation in f64 of the documented definition.
    fn reference(map: &Array2<f32>, sigma: f64) -> Array2<f64> {
        let (h, w) = map.dim();
        let r = (4.0 * sigma).ceil() as isize;
        let g: Vec<f64> = (-r..=r)
            .map(|x| (-((x * x) as f64) / (2.0 * sigma * sigma)).exp())
            .collect();
        let s: f64 = g.iter().sum();
        Array2::from_shape_fn((h, w), |(y, x)| {
            let mut acc = 0.0;
            for (i, dy) in (-r..=r).enumerate() {
                for (j, dx) in (-r..=r).enumerate() {
                    let sy = reflect101(y as isize + dy, h);
                    let sx = reflect101(x as isize + dx, w);
                    acc += g[i] * g[j] / (s * s) * map[[sy, sx]] as f64;
                }
            }
            acc
        })
    }

    #[test]
    fn sigma_zero_is_the_identity() {
        let map = random_map(9, 11, 1);
        assert_eq!(run_blur(map.clone(), Length::mm(0.0), None), map);
        assert_eq!(run_blur(map.clone(), Length::px(0.0), None), map);
    }

    #[test]
    fn constant_map_stays_constant() {
        for (h, w, sigma) in [(10, 12, 1.5), (3, 40, 9.0), (1, 5, 2.0), (6, 1, 30.0)] {
            let out = run_blur(Array2::from_elem((h, w), 0.625), Length::px(sigma), None);
            for v in out.iter() {
                assert!((v - 0.625).abs() < 1e-5, "{h}x{w} sigma {sigma}: {v}");
            }
        }
    }

    #[test]
    fn sum_is_about_preserved() {
        let map = random_map(64, 48, 2);
        let out = run_blur(map.clone(), Length::px(2.5), None);
        let (a, b): (f64, f64) = (
            map.iter().map(|&v| v as f64).sum(),
            out.iter().map(|&v| v as f64).sum(),
        );
        // mirrored borders move a little mass; the interior dominates
        assert!((a - b).abs() / a < 2e-3, "sum {a} became {b}");
        assert!(out.iter().zip(map.iter()).any(|(o, m)| (o - m).abs() > 0.05));
    }

    #[test]
    fn impulse_gives_the_symmetric_gaussian() {
        let n = 41;
        let c = 20;
        let sigma = 3.0;
        let mut map = Array2::zeros((n, n));
        map[[c, c]] = 1.0;
        let out = run_blur(map, Length::px(sigma), None);
        let sum: f64 = out.iter().map(|&v| v as f64).sum();
        assert!((sum - 1.0).abs() < 1e-5, "impulse mass {sum}");
        let peak = out[[c, c]] as f64;
        let expected_peak = 1.0 / (2.0 * std::f64::consts::PI * sigma * sigma);
        assert!((peak - expected_peak).abs() / expected_peak < 1e-3, "{peak}");
        for dy in 0..=12usize {
            for dx in 0..=12usize {
                let v = out[[c + dy, c + dx]];
                // all eight symmetries hold exactly
                for (y, x) in [
                    (c - dy, c + dx),
                    (c + dy, c - dx),
                    (c - dy, c - dx),
                    (c + dx, c + dy),
                    (c - dx, c + dy),
                ] {
                    assert_eq!(out[[y, x]], v, "offset ({dy}, {dx})");
                }
                let d2 = (dy * dy + dx * dx) as f64;
                let expected = peak * (-d2 / (2.0 * sigma * sigma)).exp();
                assert!(
                    (v as f64 - expected).abs() < 1e-6,
                    "({dy}, {dx}): {v} vs {expected}"
                );
            }
        }
        // truncated at 4 sigma: nothing beyond 12 px along an axis
        assert_eq!(out[[c, c + 13]], 0.0);
        assert!(out[[c, c + 12]] > 0.0);
    }

    #[test]
    fn matches_a_direct_reference_with_mirrored_borders() {
        // the last two exercise kernels longer than the map (periodic mirroring)
        for (h, w, sigma, seed) in [(12, 15, 1.3, 3), (7, 5, 2.7, 4), (4, 9, 6.0, 5), (2, 3, 4.0, 6)] {
            let map = random_map(h, w, seed);
            let out = blur(&map, sigma);
            let want = reference(&map, sigma);
            for ((y, x), &v) in out.indexed_iter() {
                let e = want[[y, x]];
                assert!(
                    (v as f64 - e).abs() < 2e-6,
                    "{h}x{w} s{sigma} at ({y},{x}): {v} vs {e}"
                );
            }
        }
    }

    #[test]
    fn edge_pixel_is_not_repeated() {
        // reflect-101: the pixel left of x = 0 is x = 1, so an impulse at x = 0 is not doubled
        // and one at x = 1 reaches x = 0 from both sides
        let k = kernel(1.0);
        let mut map = Array2::zeros((1, 20));
        map[[0, 0]] = 1.0;
        let out = blur(&map, 1.0);
        assert_eq!((out[[0, 0]], out[[0, 1]]), (k[4], k[3]));
        let mut map = Array2::zeros((1, 20));
        map[[0, 1]] = 1.0;
        let out = blur(&map, 1.0);
        assert_eq!(out[[0, 0]], k[3] + k[5]);
    }

    #[test]
    fn millimetres_convert_with_the_print_scale() {
        let map = random_map(30, 40, 7);
        // no print size: 4 px per mm
        assert_eq!(
            run_blur(map.clone(), Length::mm(0.5), None),
            run_blur(map.clone(), Length::px(2.0), None)
        );
        // 40 px printed 10 mm wide (height free): 4 px per mm; 20 mm wide: 2 px per mm
        let print = |w| {
            Some(PrintSize {
                width_mm: Some(w),
                height_mm: None,
            })
        };
        assert_eq!(
            run_blur(map.clone(), Length::mm(1.5), print(20.0)),
            run_blur(map.clone(), Length::px(3.0), None)
        );
        assert_ne!(
            run_blur(map.clone(), Length::mm(1.5), print(20.0)),
            run_blur(map.clone(), Length::mm(1.5), print(10.0))
        );
        // pixels ignore the print size
        assert_eq!(
            run_blur(map.clone(), Length::px(3.0), print(20.0)),
            run_blur(map, Length::px(3.0), None)
        );
    }

    #[test]
    fn same_bits_on_any_number_of_threads() {
        let map = random_map(70, 50, 8);
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| blur(&map, 4.2))
        };
        let one = on(1);
        assert_eq!(one, on(3));
        assert_eq!(one, on(8));
    }

    #[test]
    fn default_sigma_is_one_millimetre() {
        let spec = KIND.param("sigma").unwrap();
        assert_eq!(spec.default_value(), Some(ParamValue::Length(Length::mm(1.0))));
    }
}

//! `smoothness`: the local smoothness map M_sm of the thesis (sec 3.2.3 and 3.4.1), the
//! defocus blur map of Zhang et al. 2016 ("Spatially variant defocus blur map estimation and
//! deblurring from a single image"), brighter where the photo is smoother.
//!
//! Steps, with the thesis' settings as defaults:
//! 1. `I` = max of R, G, B in [0, 1]; its Canny edges (OpenCV semantics, see
//!    [`crate::canny`]) on the 8-bit gray `round(255 I)`, thresholds 20 and 100.
//! 2. Re-blur: `I1` = `I` blurred with a Gaussian of σ0 = 10 px (truncated at 4σ0, mirrored
//!    border, as OpenCV's `GaussianBlur`).
//! 3. Gradient magnitudes `‖∇I‖`, `‖∇I1‖`: 3x3 Sobel (OpenCV's `Sobel`, mirrored border), L2.
//! 4. At every edge pixel the sharpness `S = (‖∇I‖ - ‖∇I1‖) / (‖∇I‖ + ε)`, ε = 1e-6, and for
//!    `0 < S < 2` the blur `σ = sqrt((1 - S)² σ0² / (2S - S²))` (for a step blurred by σ,
//!    `‖∇I‖ / ‖∇I1‖ = sqrt(σ² + σ0²) / σ`); elsewhere 0. σ is clamped to `max_blur`
//!    (default σ0: blur larger than the re-blur cannot be told apart reliably; Zhang et al.
//!    clamp at 3 px with σ0 = 3.5).
//! 5. The sparse map is filtered by a guided filter (He, Sun & Tang 2010) whose guide is the
//!    edge map (1 on edges, 0 elsewhere), r = 20 px, ε = 1e-9, as in Zhang et al.'s code. With
//!    a binary guide this averages the blur of the edge pixels in each window and leaves the
//!    other pixels at 0: it removes outliers along the edges.
//! 6. KNN matting (Chen et al. 2012, see [`crate::matting`]) spreads the filtered values `ŝ`
//!    to every pixel: features `[R, G, B, x l/√(w²+h²), y l/√(w²+h²)]`, level l = 5, 10
//!    neighbours plus 1 neighbour with weak spatial coherence (spatial part x 0.01), counted
//!    as the reference code counts them (`knn_counts = "with-self"`, the default): its search
//!    returns each pixel as its own first neighbour, so 10 links the pixel to 9 others and the
//!    1 weak neighbour is the pixel itself (no link); `"others"` (ours) links 10 other pixels
//!    plus 1 weak other, which on a landscape photo moves the map by a mean 0.23. Then solve
//!    `(L + λ D) x = λ D ŝ`, λ = 0.2, D = diag(ŝ > t), t = 1e-5, by conjugate gradient with a
//!    two-level preconditioner (block incomplete Cholesky plus an exact solve on blocks of
//!    pixels, see [`crate::sparse::pcg`]) to a relative residual of 1e-4. Zhang et al. ask
//!    1e-10 of MATLAB's `pcg`; on an 800 x 600 photo 1e-4 moves the map by under 5e-5
//!    against 1e-6, at two thirds of the iterations.
//! 7. `smoothness = x / max(x)` (`normalize = "image-max"`, what Zhang et al.'s code shows:
//!    the full range whatever the photo, so a water-map threshold reads "this share of the
//!    photo's blurriest") or `clamp(x / max_blur, 0, 1)` (`"max-blur"`: 1 means blurred by
//!    `max_blur` or more, comparable across photos).
//!
//! Outputs besides the map: `edges`, the Canny edges, and `defocus`, the guided-filtered sparse
//! blur `ŝ` with the same normalisation (0 off the edges). An image without an edge of
//! positive blur has no evidence anywhere and gives 0 everywhere.

use ndarray::Array2;
use rayon::prelude::*;

use crate::api::*;
use crate::canny::{canny, to_u8};
use crate::matting::{knn_matting_reporting, KnnMatting};
use crate::raster::reflect101;
use crate::sparse::Preconditioner;

pub const KIND: NodeKind = NodeKind {
    name: "smoothness",
    version: 2,
    doc: "local smoothness from defocus blur (Zhang et al. 2016): brighter = smoother",
    inputs: &[PortSpec::new("image", PortType::Image, "the photograph")],
    outputs: &[
        PortSpec::new(
            "smoothness",
            PortType::Map,
            "the blur per pixel, normalised to [0, 1]: 0 sharp, 1 smoothest",
        ),
        PortSpec::new(
            "edges",
            PortType::Mask,
            "the Canny edges where the blur was measured",
        ),
        PortSpec::new(
            "defocus",
            PortType::Map,
            "the sparse blur at the edges after the guided filter, normalised alike",
        ),
    ],
    params: &[
        ParamSpec {
            name: "canny_low",
            ty: ParamType::Float { min: 0.0, max: 2040.0 },
            default: Default::Float(20.0),
            unit: "0-255",
            doc: "Canny's low threshold on the L1 Sobel magnitude of the 8-bit gray",
        },
        ParamSpec {
            name: "canny_high",
            ty: ParamType::Float { min: 0.0, max: 2040.0 },
            default: Default::Float(100.0),
            unit: "0-255",
            doc: "Canny's high threshold: edges must reach it somewhere along their length",
        },
        ParamSpec {
            name: "reblur_sigma",
            ty: ParamType::Length { min: 0.0, max: 1000.0 },
            default: Default::Length(Length::px(10.0)),
            unit: "px",
            doc: "the Gaussian that re-blurs the photo (sigma 0); must be more than 0 px",
        },
        ParamSpec {
            name: "epsilon",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(1e-6),
            unit: "",
            doc: "added to the gradient magnitude (gray in [0, 1]) in the sharpness ratio",
        },
        ParamSpec {
            name: "max_blur",
            ty: ParamType::Length { min: 0.0, max: 1000.0 },
            default: Default::Length(Length::px(10.0)),
            unit: "px",
            doc: "blur estimates are clamped to this; more than 0 px",
        },
        ParamSpec {
            name: "normalize",
            ty: ParamType::Choice(&["image-max", "max-blur"]),
            default: Default::Choice("image-max"),
            unit: "",
            doc: "image-max: blur over the image's largest blur (Zhang et al.'s display, full range); max-blur: blur over max_blur (comparable across photos)",
        },
        ParamSpec {
            name: "guided_radius",
            ty: ParamType::Length { min: 0.0, max: 1000.0 },
            default: Default::Length(Length::px(20.0)),
            unit: "px",
            doc: "the guided filter's window radius (rounded to whole pixels)",
        },
        ParamSpec {
            name: "guided_eps",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(1e-9),
            unit: "",
            doc: "the guided filter's regularisation",
        },
        ParamSpec {
            name: "knn_level",
            ty: ParamType::Float { min: 0.0, max: 1000.0 },
            default: Default::Float(5.0),
            unit: "",
            doc: "KNN matting's spatial weight: larger keeps the propagation more local",
        },
        ParamSpec {
            name: "knn_neighbors",
            ty: ParamType::Int { min: 1, max: 100 },
            default: Default::Int(10),
            unit: "",
            doc: "neighbours per pixel in colour and position",
        },
        ParamSpec {
            name: "knn_weak_neighbors",
            ty: ParamType::Int { min: 0, max: 100 },
            default: Default::Int(1),
            unit: "",
            doc: "extra neighbours per pixel with weak spatial coherence",
        },
        ParamSpec {
            name: "knn_counts",
            ty: ParamType::Choice(&["with-self", "others"]),
            default: Default::Choice("with-self"),
            unit: "",
            doc: "how the neighbour counts read: with-self, as the reference KNN-matting code (each pixel is its own first neighbour: 10 + 1 links 9 others); others: every neighbour is another pixel (10 + 1 links 11)",
        },
        ParamSpec {
            name: "knn_weak_scale",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.01),
            unit: "",
            doc: "how much the weak neighbours' search scales the spatial weight down",
        },
        ParamSpec {
            name: "lambda",
            ty: ParamType::Float { min: 0.0, max: 1e6 },
            default: Default::Float(0.2),
            unit: "",
            doc: "confidence in the measured blur at the edges; more than 0",
        },
        ParamSpec {
            name: "known_threshold",
            ty: ParamType::Float { min: 0.0, max: 1000.0 },
            default: Default::Float(1e-5),
            unit: "px",
            doc: "filtered blur values above this are the known values KNN matting spreads",
        },
        ParamSpec {
            name: "preconditioner",
            ty: ParamType::Choice(&["ichol", "jacobi"]),
            default: Default::Choice("ichol"),
            unit: "",
            doc: "the conjugate gradient's preconditioner: incomplete Cholesky or the diagonal",
        },
        ParamSpec {
            name: "coarse_size",
            ty: ParamType::Int { min: 0, max: 4000 },
            default: Default::Int(1000),
            unit: "",
            doc: "unknowns of the solve's coarse level (pixel blocks); 0 solves on one level",
        },
        ParamSpec {
            name: "tolerance",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(1e-4),
            unit: "",
            doc: "the solve stops when the residual is this fraction of the right-hand side",
        },
        ParamSpec {
            name: "max_iterations",
            ty: ParamType::Int { min: 1, max: 100_000 },
            default: Default::Int(2000),
            unit: "",
            doc: "the solve stops after this many conjugate gradient iterations",
        },
    ],
    run,
};

fn positive_px(params: &Params, name: &str, ctx: &Context, w: usize, h: usize) -> Result<f64, NodeError> {
    let len = params.length(name)?;
    let px = len.to_px(ctx.scale_for(w, h));
    if !px.is_finite() || px <= 0.0 {
        return Err(NodeError::new(format!(
            "parameter {name:?} ({len}) is {px} px, not a finite length of more than 0 px"
        )));
    }
    Ok(px)
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let img = inputs.image("image")?;
    let (h, w) = (img.height(), img.width());
    let sigma0 = positive_px(params, "reblur_sigma", ctx, w, h)?;
    let max_blur = positive_px(params, "max_blur", ctx, w, h)?;
    let radius = params.length("guided_radius")?.to_px(ctx.scale_for(w, h));
    if !radius.is_finite() || radius < 0.0 {
        return Err(NodeError::new(format!(
            "parameter \"guided_radius\" is {radius} px, not a finite length of at least 0"
        )));
    }
    let radius = radius.round() as usize;
    let lambda = params.float("lambda")?;
    if lambda <= 0.0 {
        return Err(NodeError::new("parameter \"lambda\" must be more than 0"));
    }
    // the reference counts the pixel itself among its neighbours, in both searches
    let self_link = usize::from(params.choice("knn_counts")? == "with-self");
    let matting = KnnMatting {
        level: params.float("knn_level")?,
        neighbors: (params.int("knn_neighbors")? as usize).saturating_sub(self_link),
        weak_neighbors: (params.int("knn_weak_neighbors")? as usize).saturating_sub(self_link),
        weak_scale: params.float("knn_weak_scale")?,
        lambda,
        threshold: params.float("known_threshold")?,
        tolerance: params.float("tolerance")?,
        max_iterations: params.int("max_iterations")? as usize,
        preconditioner: match params.choice("preconditioner")? {
            "jacobi" => Preconditioner::Jacobi,
            _ => Preconditioner::IncompleteCholesky,
        },
        coarse_size: params.int("coarse_size")? as usize,
    };

    // 1. gray = max of R, G, B and its Canny edges on the 8-bit scale
    let rgb = &img.rgb;
    let gray = Array2::from_shape_fn((h, w), |(y, x)| {
        rgb[[y, x, 0]]
            .max(rgb[[y, x, 1]])
            .max(rgb[[y, x, 2]])
            .clamp(0.0, 1.0)
    });
    let edges = canny(
        &to_u8(&gray).mapv(f32::from),
        params.float("canny_low")?,
        params.float("canny_high")?,
    );

    // 2-4. sparse blur at the edges
    let gray64 = gray.mapv(f64::from);
    let reblurred = gaussian(&gray64, sigma0);
    let g = sobel_magnitude(&gray64);
    let g1 = sobel_magnitude(&reblurred);
    let eps = params.float("epsilon")?;
    let sparse = Array2::from_shape_fn((h, w), |p| {
        if !edges[p] {
            return 0.0;
        }
        blur_from_sharpness((g[p] - g1[p]) / (g[p] + eps), sigma0).min(max_blur)
    });

    // 5. guided filter with the edge map as guide
    let guide = edges.mapv(|e| if e { 1.0 } else { 0.0 });
    let filtered = guided_filter(&guide, &sparse, radius, params.float("guided_eps")?);

    // 6. KNN matting to every pixel
    ctx.progress.report(0.05);
    let (dense, report) = knn_matting_reporting(rgb, &filtered, &matting, ctx.progress.part(0.05, 1.0))
        .map_err(NodeError::new)?;
    if !dense.iter().all(|v| v.is_finite()) {
        return Err(NodeError::new(format!(
            "the smoothness solve diverged after {} iterations",
            report.iterations
        )));
    }

    // 7. normalise
    let divisor = match params.choice("normalize")? {
        "max-blur" => max_blur,
        _ => dense.iter().fold(0.0f64, |a, &b| a.max(b)),
    };
    let norm = |m: &Array2<f64>| {
        m.mapv(|v| {
            if divisor > 0.0 {
                (v / divisor).clamp(0.0, 1.0) as f32
            } else {
                0.0
            }
        })
    };
    Ok(Outputs::from([
        ("smoothness", Value::Map(norm(&dense))),
        ("edges", Value::Mask(edges)),
        ("defocus", Value::Map(norm(&filtered))),
    ]))
}

/// The blur σ of an edge of sharpness `s` after re-blurring by `sigma0` (Zhang et al. eq. 8),
/// 0 outside `0 < s < 2`.
fn blur_from_sharpness(s: f64, sigma0: f64) -> f64 {
    if s > 0.0 && s < 2.0 {
        ((1.0 - s) * (1.0 - s) * sigma0 * sigma0 / (2.0 * s - s * s)).sqrt()
    } else {
        0.0
    }
}

/// A separable Gaussian blur, truncated at `ceil(4 sigma)`, mirrored border (reflect-101),
/// each pixel's taps summed in a fixed order.
fn gaussian(map: &Array2<f64>, sigma: f64) -> Array2<f64> {
    let (h, w) = map.dim();
    let r = (4.0 * sigma).ceil() as isize;
    let k: Vec<f64> = (-r..=r)
        .map(|x| (-((x * x) as f64) / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f64 = k.iter().sum();
    let k: Vec<f64> = k.iter().map(|v| v / sum).collect();
    let src = map.as_standard_layout();
    let src = src.as_slice().expect("standard layout");
    let mut across = vec![0.0; h * w];
    across
        .par_chunks_mut(w)
        .zip(src.par_chunks(w))
        .for_each(|(out, row)| {
            let padded: Vec<f64> = (-r..w as isize + r).map(|i| row[reflect101(i, w)]).collect();
            for (x, o) in out.iter_mut().enumerate() {
                let mut s = 0.0;
                for (kv, v) in k.iter().zip(&padded[x..x + k.len()]) {
                    s += kv * v;
                }
                *o = s;
            }
        });
    let mut down = vec![0.0; h * w];
    down.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        for (t, kv) in k.iter().enumerate() {
            let sy = reflect101(y as isize + t as isize - r, h);
            for (o, v) in out.iter_mut().zip(&across[sy * w..(sy + 1) * w]) {
                *o += kv * v;
            }
        }
    });
    Array2::from_shape_vec((h, w), down).expect("shape matches")
}

/// `sqrt(gx² + gy²)` of the 3x3 Sobel derivatives with a mirrored border (reflect-101,
/// OpenCV's `Sobel` default).
fn sobel_magnitude(map: &Array2<f64>) -> Array2<f64> {
    let (h, w) = map.dim();
    Array2::from_shape_fn((h, w), |(y, x)| {
        let p = |dy: isize, dx: isize| map[[reflect101(y as isize + dy, h), reflect101(x as isize + dx, w)]];
        let gx = (p(-1, 1) + 2.0 * p(0, 1) + p(1, 1)) - (p(-1, -1) + 2.0 * p(0, -1) + p(1, -1));
        let gy = (p(1, -1) + 2.0 * p(1, 0) + p(1, 1)) - (p(-1, -1) + 2.0 * p(-1, 0) + p(-1, 1));
        (gx * gx + gy * gy).sqrt()
    })
}

/// The mean of `map` over the `(2r + 1)²` window around each pixel, the window clipped to the
/// raster (so a border pixel averages fewer pixels). Every sum is taken directly in a fixed
/// order, so a window of zeros gives exactly 0.
fn box_mean(map: &Array2<f64>, r: usize) -> Array2<f64> {
    let (h, w) = map.dim();
    let src = map.as_standard_layout();
    let src = src.as_slice().expect("standard layout");
    let mut across = vec![0.0; h * w];
    across
        .par_chunks_mut(w)
        .zip(src.par_chunks(w))
        .for_each(|(out, row)| {
            for (x, o) in out.iter_mut().enumerate() {
                *o = row[x.saturating_sub(r)..=(x + r).min(w - 1)].iter().sum::<f64>();
            }
        });
    let mut down = vec![0.0; h * w];
    down.par_chunks_mut(w).enumerate().for_each(|(y, out)| {
        let (a, b) = (y.saturating_sub(r), (y + r).min(h - 1));
        for sy in a..=b {
            for (o, v) in out.iter_mut().zip(&across[sy * w..(sy + 1) * w]) {
                *o += v;
            }
        }
        let ny = (b - a + 1) as f64;
        for (x, o) in out.iter_mut().enumerate() {
            let nx = ((x + r).min(w - 1) - x.saturating_sub(r) + 1) as f64;
            *o /= ny * nx;
        }
    });
    Array2::from_shape_vec((h, w), down).expect("shape matches")
}

/// He et al.'s guided filter of `p` with guide `i`: per window the linear model
/// `q = a I + b`, `a = cov(I, p) / (var(I) + eps)`, `b = mean(p) - a mean(I)`, then `a` and `b`
/// averaged over the windows covering each pixel.
fn guided_filter(i: &Array2<f64>, p: &Array2<f64>, r: usize, eps: f64) -> Array2<f64> {
    if i.is_empty() {
        return p.clone();
    }
    let mean_i = box_mean(i, r);
    let mean_p = box_mean(p, r);
    let corr_ip = box_mean(&(i * p), r);
    let corr_ii = box_mean(&(i * i), r);
    let mut a = Array2::zeros(i.dim());
    let mut b = Array2::zeros(i.dim());
    ndarray::Zip::from(&mut a)
        .and(&mut b)
        .and(&mean_i)
        .and(&mean_p)
        .and(&corr_ip)
        .and(&corr_ii)
        .for_each(|a, b, &mi, &mp, &cip, &cii| {
            let var = cii - mi * mi;
            let cov = cip - mi * mp;
            *a = cov / (var + eps);
            *b = mp - *a * mi;
        });
    let mean_a = box_mean(&a, r);
    let mean_b = box_mean(&b, r);
    &mean_a * i + &mean_b
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    fn defaults() -> Params {
        Params::new(
            KIND.params
                .iter()
                .map(|p| (p.name.to_string(), p.default_value().unwrap()))
                .collect(),
        )
    }

    fn run_on(rgb: ndarray::Array3<f32>, params: &Params) -> Outputs {
        let image = Image { rgb, alpha: None };
        let inputs = Inputs::new(BTreeMap::from([("image", Arc::new(Value::Image(image)))]));
        (KIND.run)(&inputs, params, &Context::default()).unwrap()
    }

    fn map(out: &Outputs, port: &str) -> Array2<f32> {
        match &out[port] {
            Value::Map(m) => m.clone(),
            other => panic!("{port}: {other:?}"),
        }
    }

    #[test]
    fn blur_formula_inverts_the_step_edge_ratio() {
        // a step blurred by σ has ‖∇I‖ / ‖∇I1‖ = sqrt(σ² + σ0²) / σ
        for (sigma, sigma0) in [(1.0, 10.0), (3.0, 10.0), (7.5, 3.5)] {
            let ratio = f64::sqrt(sigma * sigma + sigma0 * sigma0) / sigma;
            let s = 1.0 - 1.0 / ratio;
            assert!((blur_from_sharpness(s, sigma0) - sigma).abs() < 1e-9);
        }
        assert_eq!(blur_from_sharpness(0.0, 10.0), 0.0);
        assert_eq!(blur_from_sharpness(-0.5, 10.0), 0.0);
        assert_eq!(blur_from_sharpness(1.0, 10.0), 0.0);
    }

    #[test]
    fn guided_filter_keeps_constants_and_self_guided_images() {
        let mut s = 1;
        let guide = Array2::from_shape_fn((15, 17), |_| lcg(&mut s));
        // a constant input stays constant whatever the guide
        let out = guided_filter(&guide, &Array2::from_elem((15, 17), 0.7), 3, 1e-3);
        assert!(out.iter().all(|v| (v - 0.7).abs() < 1e-12));
        // guided by itself with a tiny eps it is the identity
        let out = guided_filter(&guide, &guide, 3, 1e-12);
        for (o, g) in out.iter().zip(&guide) {
            assert!((o - g).abs() < 1e-6, "{o} vs {g}");
        }
    }

    #[test]
    fn guided_filter_preserves_a_step_and_smooths_noise() {
        let mut s = 2;
        let step = Array2::from_shape_fn((20, 30), |(_, x)| if x < 15 { 0.2 } else { 0.8 });
        let noisy = step.mapv(|v| v + 0.05 * (lcg(&mut s) - 0.5));
        let out = guided_filter(&step, &noisy, 4, 1e-4);
        for ((y, x), &v) in out.indexed_iter() {
            // the step survives at full height right next to the boundary
            assert!((v - step[[y, x]]).abs() < 0.02, "({y}, {x}): {v}");
        }
        // a plain box mean would smear it
        let smeared = box_mean(&noisy, 4);
        assert!((smeared[[10, 14]] - 0.2).abs() > 0.1);
    }

    #[test]
    fn guided_filter_with_an_edge_guide_averages_along_the_edges() {
        // binary guide: at guide pixels the result is a window average of the values there,
        // off them 0 but for ε's bias (b = mean(p) ε / (var + ε) in mixed windows, ~1e-9)
        let mut guide = Array2::zeros((20, 20));
        let mut p = Array2::zeros((20, 20));
        for y in 0..20 {
            guide[[y, 10]] = 1.0;
            p[[y, 10]] = if y % 2 == 0 { 2.0 } else { 4.0 };
        }
        let out = guided_filter(&guide, &p, 5, 1e-9);
        for ((y, x), &v) in out.indexed_iter() {
            if x == 10 {
                assert!((v - 3.0).abs() < 0.35, "({y}, {x}): {v}");
            } else {
                assert!(v.abs() < 1e-8, "({y}, {x}): {v}");
            }
        }
        assert!((out[[10, 10]] - 3.0).abs() < 0.05);
    }

    #[test]
    fn box_mean_clips_the_window() {
        let m = Array2::from_shape_fn((3, 4), |(y, x)| (y * 4 + x) as f64);
        let b = box_mean(&m, 1);
        assert!((b[[0, 0]] - (0.0 + 1.0 + 4.0 + 5.0) / 4.0).abs() < 1e-12);
        assert!((b[[1, 1]] - (0.0 + 1.0 + 2.0 + 4.0 + 5.0 + 6.0 + 8.0 + 9.0 + 10.0) / 9.0).abs() < 1e-12);
    }

    /// A test card of 32 px squares of random colours, sharp on the left half and blurred by
    /// `sigma` on the right half. The squares are wide enough against the 10 px re-blur for the
    /// isolated-edge model to hold.
    fn half_blurred(h: usize, w: usize, sigma: f64) -> ndarray::Array3<f32> {
        let mut s = 7;
        // red always the largest channel, so the max-of-RGB gray blurs like the colours do;
        // dark and light squares alternate so that every edge is strong
        let cells: Vec<[f64; 3]> = (0..400)
            .map(|k| {
                let v = 0.25 * lcg(&mut s) + if (k + k / 20) % 2 == 0 { 0.0 } else { 0.75 };
                [v, v * (0.5 + 0.4 * lcg(&mut s)), v * (0.5 + 0.4 * lcg(&mut s))]
            })
            .collect();
        let sharp: Vec<Array2<f64>> = (0..3)
            .map(|c| Array2::from_shape_fn((h, w), |(y, x)| cells[(y / 32) * 20 + (x / 32) % 20][c]))
            .collect();
        let blurred: Vec<Array2<f64>> = sharp.iter().map(|m| gaussian(m, sigma)).collect();
        ndarray::Array3::from_shape_fn((h, w, 3), |(y, x, c)| {
            (if x < w / 2 {
                sharp[c][[y, x]]
            } else {
                blurred[c][[y, x]]
            }) as f32
        })
    }

    fn with(params: &Params, name: &str, value: ParamValue) -> Params {
        let mut values: BTreeMap<String, ParamValue> =
            params.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        values.insert(name.to_string(), value);
        Params::new(values)
    }

    #[test]
    fn blurred_half_reads_smoother() {
        let (h, w) = (64, 256);
        let rgb = half_blurred(h, w, 3.0);
        let params = with(&defaults(), "normalize", ParamValue::Choice("max-blur".into()));
        let out = run_on(rgb.clone(), &params);
        let sm = map(&out, "smoothness");
        let mean = |sm: &Array2<f32>, x0: usize, x1: usize| {
            let v: Vec<f32> = (0..h)
                .flat_map(|y| (x0..x1).map(move |x| (y, x)))
                .map(|p| sm[p])
                .collect();
            v.iter().sum::<f32>() / v.len() as f32
        };
        let (left, right) = (mean(&sm, 4, w / 2 - 8), mean(&sm, w / 2 + 8, w - 4));
        assert!(right > left + 0.1, "sharp half {left}, blurred half {right}");
        assert!(sm.iter().all(|&v| (0.0..=1.0).contains(&v)));
        // over max_blur = 10 px: the right half reads near the 3 px it was blurred with, the
        // left near the ~0.8 px a 3x3 Sobel sees on a perfect step
        assert!(
            (right * 10.0 - 3.0).abs() < 1.5,
            "blurred half reads {} px",
            right * 10.0
        );
        assert!(left * 10.0 < 1.5, "sharp half reads {} px", left * 10.0);
        match &out["edges"] {
            Value::Mask(e) => assert!(e.iter().filter(|&&v| v).count() > 100),
            other => panic!("{other:?}"),
        }
        // the default normalisation is the same map over its maximum
        let full = map(&run_on(rgb, &defaults()), "smoothness");
        let top = sm.iter().fold(0.0f32, |a, &b| a.max(b));
        assert_eq!(full.iter().fold(0.0f32, |a, &b| a.max(b)), 1.0);
        for (f, s) in full.iter().zip(&sm) {
            assert!((f - s / top).abs() < 1e-5);
        }
    }

    #[test]
    fn flat_image_has_no_evidence_and_gives_zero() {
        let out = run_on(ndarray::Array3::from_elem((10, 12, 3), 0.4), &defaults());
        assert!(map(&out, "smoothness").iter().all(|&v| v == 0.0));
    }

    #[test]
    fn same_bits_on_any_number_of_threads() {
        let rgb = half_blurred(48, 72, 2.0);
        let params = defaults();
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| run_on(rgb.clone(), &params))
        };
        let one = on(1);
        assert_eq!(one, on(2));
        assert_eq!(one, on(5));
    }

    #[test]
    fn reference_counts_include_the_pixel_itself() {
        // with-self (the default) 10 + 1 links 9 others and no weak one: the same bits as
        // others with 9 + 0; others with 10 + 1 is another map
        let rgb = half_blurred(48, 72, 2.0);
        let reference = run_on(rgb.clone(), &defaults());
        let others = with(&defaults(), "knn_counts", ParamValue::Choice("others".into()));
        let nine = with(
            &with(&others, "knn_neighbors", ParamValue::Int(9)),
            "knn_weak_neighbors",
            ParamValue::Int(0),
        );
        assert_eq!(reference, run_on(rgb.clone(), &nine));
        let eleven = run_on(rgb, &others);
        let diff = map(&reference, "smoothness")
            .iter()
            .zip(map(&eleven, "smoothness").iter())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(diff > 1e-3, "10 + 1 others moved the map by only {diff}");
    }

    #[test]
    fn zero_lengths_are_rejected() {
        let params = with(&defaults(), "reblur_sigma", ParamValue::Length(Length::px(0.0)));
        let image = Image {
            rgb: ndarray::Array3::from_elem((4, 4, 3), 0.5),
            alpha: None,
        };
        let inputs = Inputs::new(BTreeMap::from([("image", Arc::new(Value::Image(image)))]));
        let err = (KIND.run)(&inputs, &params, &Context::default()).unwrap_err();
        assert!(err.message.contains("reblur_sigma"), "{}", err.message);
    }
}

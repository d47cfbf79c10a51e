//! `crf`: the semantic map M_s (thesis sec. 3.2.1, parameters sec. 3.4.1): every pixel
//! assigned to one of the user's scribble regions by a fully connected conditional random
//! field with Gaussian edge potentials, Krähenbühl and Koltun, "Efficient Inference in Fully
//! Connected CRFs with Gaussian Edge Potentials" (NIPS 2011), as their densecrf v2 code and
//! its Python binding pydensecrf (which the thesis used) compute it.
//!
//! - **Unary** (pydensecrf's `unary_from_labels` with `zero_unsure`): a scribbled pixel costs
//!   `-ln p` for its region and `-ln((1 - p) / (M - 1))` for each of the other `M - 1`, with
//!   `p = gt_prob`; an unscribbled pixel costs `-ln(1 / M)` for every region.
//! - **Pairwise**: Potts compatibility over two Gaussian kernels of pixel positions `(x, y)`
//!   (x the column) and sRGB colours `I` on the 0-255 scale: the smoothness kernel
//!   `w_smooth exp(-|pi - pj|² / 2 θγ²)` and the appearance kernel
//!   `w_appearance exp(-|pi - pj|² / 2 θα² - |Ii - Ij|² / 2 θβ²)`.
//! - **Mean field** (densecrf v2's `inference`): `Q = softmax(-U)`; then `iterations` times,
//!   for every pixel and region `Q ← softmax(-U + Σk wk (K̃k Q))`, all pixels at once. With
//!   Potts the message `-Σ μ(l, l') K̃Q_l'` is `wk (K̃Q)_l` minus a per-pixel constant, which
//!   the softmax drops. `K̃k` is the kernel filtered on a permutohedral lattice
//!   ([`crate::permutohedral`]) and normalised symmetrically, `D^-½ K D^-½` with `D` the
//!   lattice-filtered ones (densecrf's `NORMALIZE_SYMMETRIC`, pydensecrf's default), or with
//!   `normalization = "after"` as `D^-1 K` (`NORMALIZE_AFTER`: each pixel's message is a
//!   weighted mean of the others' beliefs). The filter includes the pixel itself, as densecrf
//!   does. With the symmetric, positive semi-definite kernel the update is a concave-convex
//!   step, so the mean-field free energy never rises (Krähenbühl and Koltun 2013).
//!
//! `hard` (default, ours): the scribbled pixels are pinned to their region, their beliefs
//! one-hot at the start and after every iteration, so every scribbled pixel keeps the region
//! it was painted with (confidence 1) and speaks for it at full strength in the messages.
//! pydensecrf has no such constraint (`hard = false`, the thesis): its unary only favours the
//! scribbled region (p = 0.7), and with the thesis' kernel weights the pairwise terms outvote
//! it on many scribbled pixels (74% of a gull photo's scribbled pixels keep their label), so a
//! small region can vanish altogether.
//!
//! `labels` is the region of largest belief per pixel (ties: the lower region), with the
//! scribbles' colours and names; `confidence` is that belief. The image's alpha is ignored.
//! Every step is per pixel or per lattice vertex in a fixed order (see the lattice), so the
//! result is the same bit for bit on any number of threads. Cost: two lattices (2-D and 5-D)
//! built once, then per iteration two filterings of M channels, linear in the pixels.

use ndarray::Array2;
use rayon::prelude::*;

use crate::api::*;
use crate::permutohedral::Lattice;

pub const KIND: NodeKind = NodeKind {
    name: "crf",
    version: 2,
    doc: "the semantic map: every pixel assigned to a scribble region by a fully connected CRF (Krähenbühl & Koltun 2011), mean-field on a permutohedral lattice",
    inputs: &[
        PortSpec::new("image", PortType::Image, "the photo"),
        PortSpec::new(
            "scribbles",
            PortType::Labels,
            "the user's scribbles (the scribbles node): a few labelled pixels per region, the rest unlabeled",
        ),
    ],
    outputs: &[
        PortSpec::new(
            "labels",
            PortType::Labels,
            "every pixel's region, with the scribbles' colours and names",
        ),
        PortSpec::new(
            "confidence",
            PortType::Map,
            "the mean-field probability of each pixel's region, in (0, 1]",
        ),
    ],
    params: &[
        ParamSpec {
            name: "w_smooth",
            ty: ParamType::Float { min: 0.0, max: 1000.0 },
            default: Default::Float(3.0),
            unit: "",
            doc: "weight w2 of the smoothness kernel (position only): removes small isolated regions",
        },
        ParamSpec {
            name: "theta_gamma",
            ty: ParamType::Length { min: 0.0, max: 10000.0 },
            default: Default::Length(Length::px(3.0)),
            unit: "px",
            doc: "standard deviation θγ of the smoothness kernel's distance",
        },
        ParamSpec {
            name: "w_appearance",
            ty: ParamType::Float { min: 0.0, max: 1000.0 },
            default: Default::Float(10.0),
            unit: "",
            doc: "weight w1 of the appearance kernel (position and colour): nearby pixels of similar colour share a region",
        },
        ParamSpec {
            name: "theta_alpha",
            ty: ParamType::Length { min: 0.0, max: 10000.0 },
            default: Default::Length(Length::px(80.0)),
            unit: "px",
            doc: "standard deviation θα of the appearance kernel's distance",
        },
        ParamSpec {
            name: "theta_beta",
            ty: ParamType::Float { min: 0.01, max: 10000.0 },
            default: Default::Float(19.0),
            unit: "0-255",
            doc: "standard deviation θβ of the appearance kernel's colour difference, sRGB channels on 0-255",
        },
        ParamSpec {
            name: "iterations",
            ty: ParamType::Int { min: 0, max: 1000 },
            default: Default::Int(10),
            unit: "",
            doc: "mean-field iterations; 0 gives the scribbles alone",
        },
        ParamSpec {
            name: "gt_prob",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.7),
            unit: "",
            doc: "how sure a scribble is: the probability a scribbled pixel's region gets in the unary, strictly between 0 and 1",
        },
        ParamSpec {
            name: "normalization",
            ty: ParamType::Choice(&["symmetric", "after"]),
            default: Default::Choice("symmetric"),
            unit: "",
            doc: "kernel normalisation: symmetric D^-1/2 K D^-1/2 (pydensecrf's default) or after, D^-1 K",
        },
        ParamSpec {
            name: "hard",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "scribbled pixels keep the region they were painted with (pinned through the mean field); false: pydensecrf's soft unary only (the thesis)",
        },
    ],
    run,
};

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let image = inputs.image("image")?;
    let scribbles = inputs.labels("scribbles")?;
    let (w, h) = (image.width(), image.height());
    let (sh, sw) = scribbles.labels.dim();
    if (sw, sh) != (w, h) {
        return Err(NodeError::new(format!(
            "the scribbles are {sw} x {sh} px but the image is {w} x {h} px"
        )));
    }
    let m = scribbles.regions();
    if m < 2 {
        return Err(NodeError::new(format!(
            "the scribbles have {m} region{}, at least two are needed",
            if m == 1 { "" } else { "s" }
        )));
    }
    if let Some(&bad) = scribbles
        .labels
        .iter()
        .find(|&&l| l != UNLABELED && l as usize >= m)
    {
        return Err(NodeError::new(format!(
            "the scribbles carry label {bad} but have only {m} regions"
        )));
    }
    let scale = ctx.scale_for(w, h);
    let length = |name: &str| -> Result<f64, NodeError> {
        let len = params.length(name)?;
        let px = len.to_px(scale);
        if !(px.is_finite() && px > 0.0) {
            return Err(NodeError::new(format!(
                "parameter {name:?} ({len}) is {px} px, it must be more than 0"
            )));
        }
        Ok(px)
    };
    let gt_prob = params.float("gt_prob")?;
    if !(gt_prob > 0.0 && gt_prob < 1.0) {
        return Err(NodeError::new(format!(
            "parameter \"gt_prob\" is {gt_prob}, it must be strictly between 0 and 1"
        )));
    }
    let settings = Settings {
        w_smooth: params.float("w_smooth")? as f32,
        theta_gamma: length("theta_gamma")?,
        w_appearance: params.float("w_appearance")? as f32,
        theta_alpha: length("theta_alpha")?,
        theta_beta: params.float("theta_beta")?,
        iterations: params.int("iterations")?.max(0) as usize,
        gt_prob,
        symmetric: params.choice("normalization")? == "symmetric",
        hard: params.bool("hard")?,
    };
    let q = segment_reporting(image, &scribbles.labels, m, &settings, ctx.progress);
    let (labels, confidence) = decide(&q, m, w, h);
    Ok(Outputs::from([
        (
            "labels",
            Value::Labels(LabelMap {
                labels,
                colors: scribbles.colors.clone(),
                names: scribbles.names.clone(),
            }),
        ),
        ("confidence", Value::Map(confidence)),
    ]))
}

/// The CRF's parameters, lengths in pixels.
#[derive(Clone, Debug)]
struct Settings {
    w_smooth: f32,
    theta_gamma: f64,
    w_appearance: f32,
    theta_alpha: f64,
    theta_beta: f64,
    iterations: usize,
    gt_prob: f64,
    symmetric: bool,
    hard: bool,
}

/// Pixels per parallel task for the per-pixel steps.
const CHUNK: usize = 4096;

/// The unary energies, pixel-major (`m` per pixel), as pydensecrf's `unary_from_labels`.
fn unary(scribbles: &Array2<u32>, m: usize, gt_prob: f64) -> Vec<f32> {
    let sure = (-gt_prob.ln()) as f32;
    let other = (-((1.0 - gt_prob) / (m - 1) as f64).ln()) as f32;
    let unsure = (m as f64).ln() as f32;
    let mut u = Vec::with_capacity(scribbles.len() * m);
    for &l in scribbles.iter() {
        if l == UNLABELED {
            u.extend(std::iter::repeat_n(unsure, m));
        } else {
            u.extend((0..m).map(|k| if k == l as usize { sure } else { other }));
        }
    }
    u
}

/// One Gaussian kernel of the pairwise term: its lattice, its normalisation per pixel and
/// its weight.
struct Kernel {
    lattice: Lattice,
    norm: Vec<f32>,
    weight: f32,
    symmetric: bool,
}

impl Kernel {
    fn new(features: &[f32], dim: usize, weight: f32, symmetric: bool) -> Kernel {
        let lattice = Lattice::new(features, dim);
        let ones = vec![1f32; lattice.points()];
        let norm = lattice
            .filter(&ones, 1)
            .into_iter()
            .map(|d| {
                let d = d as f64 + 1e-20;
                (if symmetric { 1.0 / d.sqrt() } else { 1.0 / d }) as f32
            })
            .collect();
        Kernel {
            lattice,
            norm,
            weight,
            symmetric,
        }
    }

    /// Adds `weight K̃ q` to `acc` (both pixel-major, `m` per pixel).
    fn add_message(&self, q: &[f32], m: usize, acc: &mut [f32]) {
        let filtered = if self.symmetric {
            let mut scaled = q.to_vec();
            scaled
                .par_chunks_mut(m * CHUNK)
                .zip(self.norm.par_chunks(CHUNK))
                .for_each(|(q, n)| {
                    for (q, &n) in q.chunks_exact_mut(m).zip(n) {
                        q.iter_mut().for_each(|v| *v *= n);
                    }
                });
            self.lattice.filter(&scaled, m)
        } else {
            self.lattice.filter(q, m)
        };
        acc.par_chunks_mut(m * CHUNK)
            .zip(filtered.par_chunks(m * CHUNK))
            .zip(self.norm.par_chunks(CHUNK))
            .for_each(|((acc, f), n)| {
                for ((acc, f), &n) in acc.chunks_exact_mut(m).zip(f.chunks_exact(m)).zip(n) {
                    let wn = self.weight * n;
                    for (a, &v) in acc.iter_mut().zip(f) {
                        *a += wn * v;
                    }
                }
            });
    }
}

/// The pixel-major features of the two kernels: (x, y) / θγ and (x, y) / θα with the
/// 0-255 colour / θβ.
fn features(image: &Image, s: &Settings) -> (Vec<f32>, Vec<f32>) {
    let (h, w) = (image.height(), image.width());
    let mut smooth = Vec::with_capacity(h * w * 2);
    let mut appearance = Vec::with_capacity(h * w * 5);
    for y in 0..h {
        for x in 0..w {
            smooth.push((x as f64 / s.theta_gamma) as f32);
            smooth.push((y as f64 / s.theta_gamma) as f32);
            appearance.push((x as f64 / s.theta_alpha) as f32);
            appearance.push((y as f64 / s.theta_alpha) as f32);
            for c in 0..3 {
                appearance.push((image.rgb[[y, x, c]] as f64 * 255.0 / s.theta_beta) as f32);
            }
        }
    }
    (smooth, appearance)
}

/// The mean-field beliefs Q, pixel-major, `m` per pixel.
#[cfg(test)]
fn segment(image: &Image, scribbles: &Array2<u32>, m: usize, s: &Settings) -> Vec<f32> {
    segment_reporting(image, scribbles, m, s, Progress::none())
}

/// [`segment`], reporting progress: the lattices to a tenth, then each iteration.
fn segment_reporting(
    image: &Image,
    scribbles: &Array2<u32>,
    m: usize,
    s: &Settings,
    progress: Progress,
) -> Vec<f32> {
    let u = unary(scribbles, m, s.gt_prob);
    // the scribbled pixels and their regions, in raster order, when they are pinned
    let pinned: Vec<(usize, usize)> = if s.hard {
        scribbles
            .iter()
            .enumerate()
            .filter(|&(_, &l)| l != UNLABELED)
            .map(|(i, &l)| (i, l as usize))
            .collect()
    } else {
        Vec::new()
    };
    if s.iterations == 0 {
        return mean_field(&u, m, 0, &pinned, |_, _| {}, |_, _| {});
    }
    let (fs, fa) = features(image, s);
    let build =
        |f: &[f32], dim, weight: f32| (weight > 0.0).then(|| Kernel::new(f, dim, weight, s.symmetric));
    let (smooth, appearance) = rayon::join(|| build(&fs, 2, s.w_smooth), || build(&fa, 5, s.w_appearance));
    let kernels: Vec<Kernel> = [smooth, appearance].into_iter().flatten().collect();
    progress.report(0.1);
    let iterating = progress.part(0.1, 1.0);
    mean_field(
        &u,
        m,
        s.iterations,
        &pinned,
        |q, acc| {
            for k in &kernels {
                k.add_message(q, m, acc);
            }
        },
        |it, _| iterating.steps(it, s.iterations),
    )
}

/// Mean-field inference: `Q = softmax(-U)`, then `iterations` times
/// `Q = softmax(-U + message(Q))`, where `message(q, acc)` adds the pairwise messages to
/// `acc`; each `(pixel, region)` of `pinned` has its belief one-hot on that region from the
/// start and after every step. `observe(iteration, Q)` sees every Q (iteration 0 is the start).
fn mean_field(
    u: &[f32],
    m: usize,
    iterations: usize,
    pinned: &[(usize, usize)],
    message: impl Fn(&[f32], &mut [f32]),
    mut observe: impl FnMut(usize, &[f32]),
) -> Vec<f32> {
    let pin = |q: &mut [f32]| {
        for &(i, l) in pinned {
            let px = &mut q[i * m..(i + 1) * m];
            px.fill(0.0);
            px[l] = 1.0;
        }
    };
    let mut q: Vec<f32> = u.iter().map(|&v| -v).collect();
    softmax(&mut q, m);
    pin(&mut q);
    observe(0, &q);
    for it in 1..=iterations {
        let mut acc: Vec<f32> = u.iter().map(|&v| -v).collect();
        message(&q, &mut acc);
        softmax(&mut acc, m);
        pin(&mut acc);
        q = acc;
        observe(it, &q);
    }
    q
}

/// Each pixel's `m` values become `exp(v - max) / Σ exp(v - max)`.
fn softmax(values: &mut [f32], m: usize) {
    values.par_chunks_mut(m * CHUNK).for_each(|chunk| {
        for px in chunk.chunks_mut(m) {
            let top = px.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let mut sum = 0f32;
            for v in px.iter_mut() {
                *v = (*v - top).exp();
                sum += *v;
            }
            for v in px.iter_mut() {
                *v /= sum;
            }
        }
    });
}

/// The region of largest belief (ties: the lower) and that belief, per pixel.
fn decide(q: &[f32], m: usize, w: usize, h: usize) -> (Array2<u32>, Array2<f32>) {
    let mut labels = Vec::with_capacity(w * h);
    let mut confidence = Vec::with_capacity(w * h);
    for px in q.chunks(m) {
        let mut best = 0;
        for (k, &v) in px.iter().enumerate() {
            if v > px[best] {
                best = k;
            }
        }
        labels.push(best as u32);
        confidence.push(px[best]);
    }
    (
        Array2::from_shape_vec((h, w), labels).expect("shape matches"),
        Array2::from_shape_vec((h, w), confidence).expect("shape matches"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn lcg(state: &mut u64) -> f32 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 40) as f32 / (1u64 << 24) as f32
    }

    fn defaults() -> Settings {
        Settings {
            w_smooth: 3.0,
            theta_gamma: 3.0,
            w_appearance: 10.0,
            theta_alpha: 80.0,
            theta_beta: 19.0,
            iterations: 10,
            gt_prob: 0.7,
            symmetric: true,
            hard: false,
        }
    }

    /// An image painted by `f(x, y)` (0-255 colours) with a little noise.
    fn image(w: usize, h: usize, noise: f32, f: impl Fn(usize, usize) -> [f32; 3]) -> Image {
        let mut s = 11;
        let mut rgb = Array3::zeros((h, w, 3));
        for y in 0..h {
            for x in 0..w {
                let c = f(x, y);
                for k in 0..3 {
                    let v = c[k] + noise * (lcg(&mut s) - 0.5);
                    // to the nearest 8-bit level, as a decoded photo would be
                    rgb[[y, x, k]] = v.clamp(0.0, 255.0).round() / 255.0;
                }
            }
        }
        Image { rgb, alpha: None }
    }

    fn scribbled(w: usize, h: usize, marks: &[(usize, usize, usize, usize, u32)]) -> Array2<u32> {
        let mut l = Array2::from_elem((h, w), UNLABELED);
        for &(x0, y0, x1, y1, label) in marks {
            for y in y0..y1 {
                for x in x0..x1 {
                    l[[y, x]] = label;
                }
            }
        }
        l
    }

    fn run_node(
        image: Image,
        scribbles: LabelMap,
        extra: &[(&str, ParamValue)],
    ) -> Result<Outputs, NodeError> {
        let inputs = Inputs::new(BTreeMap::from([
            ("image", Arc::new(Value::Image(image))),
            ("scribbles", Arc::new(Value::Labels(scribbles))),
        ]));
        let mut values = KIND.default_params();
        for (k, v) in extra {
            values.insert(k.to_string(), v.clone());
        }
        (KIND.run)(&inputs, &Params::new(values), &Context::default())
    }

    fn labels_of(out: &Outputs) -> &LabelMap {
        match &out["labels"] {
            Value::Labels(l) => l,
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn unary_follows_unary_from_labels() {
        let l = scribbled(3, 1, &[(0, 0, 1, 1, 1), (2, 0, 3, 1, 0)]);
        let u = unary(&l, 3, 0.7);
        let (sure, other, unsure) = (
            -(0.7f64.ln()) as f32,
            -((0.3f64 / 2.0).ln()) as f32,
            3f64.ln() as f32,
        );
        assert_eq!(
            u,
            [other, sure, other, unsure, unsure, unsure, sure, other, other]
        );
    }

    /// The mean-field free energy (KL divergence up to a constant) of beliefs `q` for a
    /// symmetric message operator: Σ Q (U + ln Q) - ½ Σ Q · message(Q).
    fn free_energy(u: &[f32], q: &[f32], m: usize, message: &dyn Fn(&[f32], &mut [f32])) -> f64 {
        let mut msg = vec![0f32; q.len()];
        message(q, &mut msg);
        let mut f = 0f64;
        for i in 0..q.len() {
            let qi = q[i] as f64;
            if qi > 0.0 {
                f += qi * (u[i] as f64 + qi.ln());
            }
            f -= 0.5 * qi * msg[i] as f64;
        }
        let _ = m;
        f
    }

    #[test]
    fn free_energy_falls_over_the_iterations() {
        // a noisy three-region image, a few scribbles
        let (w, h, m) = (30, 20, 3);
        let img = image(w, h, 60.0, |x, y| {
            if x < 12 {
                [200.0, 80.0, 60.0]
            } else if y < 10 {
                [60.0, 90.0, 200.0]
            } else {
                [70.0, 170.0, 80.0]
            }
        });
        let l = scribbled(w, h, &[(3, 5, 6, 15, 0), (20, 3, 26, 5, 1), (20, 14, 24, 17, 2)]);
        let s = Settings {
            theta_alpha: 10.0,
            ..defaults()
        };
        let u = unary(&l, m, s.gt_prob);
        let (fs, fa) = features(&img, &s);

        // the exact kernels, symmetrically normalised: the energy must never rise
        let exact = |f: &[f32], dim: usize| -> Vec<f64> {
            let n = f.len() / dim;
            let mut k = vec![0f64; n * n];
            for i in 0..n {
                for j in 0..n {
                    let d2: f64 = (0..dim)
                        .map(|c| (f[i * dim + c] as f64 - f[j * dim + c] as f64).powi(2))
                        .sum();
                    k[i * n + j] = (-d2 / 2.0).exp();
                }
            }
            let d: Vec<f64> = (0..n)
                .map(|i| k[i * n..(i + 1) * n].iter().sum::<f64>().sqrt().recip())
                .collect();
            for i in 0..n {
                for j in 0..n {
                    k[i * n + j] *= d[i] * d[j];
                }
            }
            k
        };
        let (ks, ka) = (exact(&fs, 2), exact(&fa, 5));
        let n = w * h;
        let exact_message = |q: &[f32], acc: &mut [f32]| {
            for i in 0..n {
                for l in 0..m {
                    let mut sum = 0f64;
                    for j in 0..n {
                        sum += (3.0 * ks[i * n + j] + 10.0 * ka[i * n + j]) * q[j * m + l] as f64;
                    }
                    acc[i * m + l] += sum as f32;
                }
            }
        };
        let mut energies = Vec::new();
        mean_field(&u, m, 10, &[], exact_message, |_, q| {
            energies.push(free_energy(&u, q, m, &exact_message))
        });
        for k in 1..energies.len() {
            assert!(
                energies[k] <= energies[k - 1] + 1e-3,
                "exact kernels: {energies:?}"
            );
        }
        assert!(energies[10] < energies[0] - 50.0, "{energies:?}");

        // the lattice kernels, as the node runs them: falls as well
        let kernels = [Kernel::new(&fs, 2, 3.0, true), Kernel::new(&fa, 5, 10.0, true)];
        let lattice_message = |q: &[f32], acc: &mut [f32]| {
            for k in &kernels {
                k.add_message(q, m, acc);
            }
        };
        let mut energies = Vec::new();
        mean_field(&u, m, 10, &[], lattice_message, |_, q| {
            energies.push(free_energy(&u, q, m, &lattice_message))
        });
        for k in 1..energies.len() {
            assert!(
                energies[k] <= energies[k - 1] + 0.01 * energies[0].abs(),
                "lattice: {energies:?}"
            );
        }
        assert!(energies[10] < energies[0] - 50.0, "{energies:?}");
    }

    fn two_regions() -> (Image, Array2<u32>) {
        // left dark red, right light blue, a vertical border at x = 20
        let img = image(40, 24, 8.0, |x, _| {
            if x < 20 {
                [150.0, 40.0, 30.0]
            } else {
                [120.0, 180.0, 230.0]
            }
        });
        let l = scribbled(
            40,
            24,
            &[(4, 4, 16, 7, 0), (3, 15, 6, 20, 0), (26, 10, 36, 13, 1)],
        );
        (img, l)
    }

    #[test]
    fn scribbles_keep_their_label_and_colour_areas_fill() {
        let (img, l) = two_regions();
        let q = segment(&img, &l, 2, &defaults());
        let (labels, confidence) = decide(&q, 2, 40, 24);
        for ((y, x), &s) in l.indexed_iter() {
            if s != UNLABELED {
                assert_eq!(labels[[y, x]], s, "scribbled ({x}, {y})");
            }
        }
        for ((y, x), &v) in labels.indexed_iter() {
            assert_eq!(v, (x >= 20) as u32, "({x}, {y})");
            assert!(confidence[[y, x]] > 0.5 && confidence[[y, x]] <= 1.0);
        }
    }

    #[test]
    fn one_scribble_spreads_over_its_uniform_area() {
        // a green square in the middle of a gray field: one 2 x 2 scribble inside it claims
        // the whole square; the gray field is scribbled along two edges
        let (w, h) = (48, 36);
        let inside = |x: usize, y: usize| (14..34).contains(&x) && (10..26).contains(&y);
        let img = image(w, h, 6.0, |x, y| {
            if inside(x, y) {
                [60.0, 170.0, 70.0]
            } else {
                [128.0, 128.0, 128.0]
            }
        });
        let l = scribbled(w, h, &[(23, 17, 25, 19, 1), (0, 0, 48, 2, 0), (0, 34, 48, 36, 0)]);
        let q = segment(&img, &l, 2, &defaults());
        let (labels, _) = decide(&q, 2, w, h);
        for ((y, x), &v) in labels.indexed_iter() {
            assert_eq!(v, inside(x, y) as u32, "({x}, {y})");
        }
        // without the pairwise terms only the scribbled pixels would be green
        let s = Settings {
            iterations: 0,
            ..defaults()
        };
        let (labels, _) = decide(&segment(&img, &l, 2, &s), 2, w, h);
        assert_eq!(labels.iter().filter(|&&v| v == 1).count(), 4);
    }

    #[test]
    fn hard_scribbles_keep_their_region() {
        // a red field with a blue scribble inside it: the soft unary (the thesis) loses the
        // scribble to the red around it, the hard one keeps every scribbled pixel, and the
        // unscribbled red field stays red
        let (w, h) = (40, 24);
        let img = image(w, h, 8.0, |_, _| [150.0, 40.0, 30.0]);
        let l = scribbled(w, h, &[(4, 4, 36, 8, 0), (4, 16, 36, 20, 0), (18, 11, 22, 13, 1)]);
        let soft = decide(&segment(&img, &l, 2, &defaults()), 2, w, h).0;
        let lost = l.iter().zip(&soft).filter(|&(&s, &v)| s == 1 && v != 1).count();
        assert_eq!(lost, 8, "the soft CRF keeps the blue scribble");
        let s = Settings {
            hard: true,
            ..defaults()
        };
        let (labels, confidence) = decide(&segment(&img, &l, 2, &s), 2, w, h);
        for ((y, x), &v) in labels.indexed_iter() {
            if l[[y, x]] != UNLABELED {
                assert_eq!(v, l[[y, x]], "scribbled ({x}, {y})");
                assert_eq!(confidence[[y, x]], 1.0);
            } else if (x as i64 - 20).abs() > 6 || (y as i64 - 12).abs() > 6 {
                assert_eq!(v, 0, "({x}, {y}) far from the blue scribble");
            }
        }
        // the node's default is hard; hard = false is the soft CRF
        let map = LabelMap {
            labels: l,
            colors: vec![[200, 0, 0], [0, 0, 200]],
            names: vec!["red".into(), "blue".into()],
        };
        let out = run_node(img.clone(), map.clone(), &[]).unwrap();
        assert_eq!(labels_of(&out).labels, labels);
        let out = run_node(img, map, &[("hard", ParamValue::Bool(false))]).unwrap();
        assert_eq!(labels_of(&out).labels, soft);
    }

    #[test]
    fn after_normalisation_also_segments() {
        let (img, l) = two_regions();
        let s = Settings {
            symmetric: false,
            ..defaults()
        };
        let (labels, _) = decide(&segment(&img, &l, 2, &s), 2, 40, 24);
        let wrong = labels
            .indexed_iter()
            .filter(|((_, x), &v)| v != (*x >= 20) as u32)
            .count();
        assert_eq!(wrong, 0);
    }

    #[test]
    fn node_copies_colours_and_names_and_checks_inputs() {
        let (img, l) = two_regions();
        let map = LabelMap {
            labels: l.clone(),
            colors: vec![[200, 0, 0], [0, 0, 200]],
            names: vec!["roof".into(), "sky".into()],
        };
        let out = run_node(img.clone(), map.clone(), &[]).unwrap();
        let labels = labels_of(&out);
        assert_eq!(labels.colors, map.colors);
        assert_eq!(labels.names, map.names);
        assert!(labels.labels.iter().all(|&v| v < 2));
        match &out["confidence"] {
            Value::Map(c) => assert_eq!(c.dim(), (24, 40)),
            other => panic!("{other:?}"),
        }

        let small = LabelMap {
            labels: Array2::from_elem((24, 39), UNLABELED),
            ..map.clone()
        };
        let e = run_node(img.clone(), small, &[]).unwrap_err();
        assert_eq!(
            e.message,
            "the scribbles are 39 x 24 px but the image is 40 x 24 px"
        );
        let one = LabelMap {
            colors: vec![[1, 2, 3]],
            names: vec![],
            ..map.clone()
        };
        let e = run_node(img.clone(), one, &[]).unwrap_err();
        assert!(e.message.contains("1 region, at least two"), "{e}");
        let e = run_node(img.clone(), map.clone(), &[("gt_prob", ParamValue::Float(1.0))]).unwrap_err();
        assert!(e.message.contains("strictly between 0 and 1"), "{e}");
        let e = run_node(img, map, &[("theta_gamma", ParamValue::Length(Length::mm(0.0)))]).unwrap_err();
        assert!(e.message.contains("\"theta_gamma\" (0 mm) is 0 px"), "{e}");
    }

    #[test]
    fn millimetre_lengths_use_the_print_scale() {
        // 0.75 mm at the default 4 px/mm is the default 3 px
        let (img, l) = two_regions();
        let map = LabelMap {
            labels: l,
            colors: vec![[200, 0, 0], [0, 0, 200]],
            names: vec![],
        };
        let a = run_node(img.clone(), map.clone(), &[]).unwrap();
        let b = run_node(img, map, &[("theta_gamma", ParamValue::Length(Length::mm(0.75)))]).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn same_bits_on_any_number_of_threads() {
        let (w, h) = (120, 80);
        let img = image(w, h, 90.0, |x, y| [(x * 2) as f32, (y * 3) as f32, 128.0]);
        let l = scribbled(
            w,
            h,
            &[(5, 5, 30, 8, 0), (80, 60, 110, 63, 1), (60, 10, 62, 40, 2)],
        );
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| segment(&img, &l, 3, &defaults()))
        };
        let one = on(1);
        assert_eq!(one, on(2));
        assert_eq!(one, on(5));
    }
}

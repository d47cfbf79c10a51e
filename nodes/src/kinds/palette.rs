//! `palette`: the k paint colours of a photograph, by the histogram k-means of Chang et al.
//! 2015 ("Palette-based photo recoloring", sec. 3.1) as the thesis modified it (sec. 3.2.2).
//!
//! 1. An RGB histogram with `bins` bins per sRGB-encoded channel (the thesis uses 10, the
//!    paper 16): a channel value `c` in [0, 1] falls in bin `min(floor(c x bins), bins - 1)`;
//!    the bin index is `(r x bins + g) x bins + b`. Per non-empty bin i the mean CIE-Lab
//!    colour c_i of its pixels (D65, see [`crate::color`]) and their count n_i. Fully
//!    transparent pixels (alpha 0) are left out.
//! 2. Deterministic seeding: weights w_i = n_i; k times take the bin s with the largest weight
//!    (ties: the lowest bin index) as a centre, then attenuate every weight by
//!    `w_j *= 1 - exp(-|c_j - c_s|² / σa²)`, σa = 80, so the next centre is both frequent and
//!    far from the ones already taken.
//! 3. Weighted Lloyd k-means in Lab over the non-empty bins (weight n_i): assign every bin to
//!    its nearest centre (ties: the lowest centre), stop when no bin changes cluster, else
//!    move every centre to the weighted mean of its bins and repeat; at most
//!    `max_iterations` assignment steps (100), after which the palette is reported with
//!    `"converged": false`. A centre left with no bin keeps its place.
//!
//! With the `regions` input (ours, issue 30; unwired, the thesis' k colours), the palette is
//! extended by the regions the user named: a region of the semantic map whose mean colour
//! (the mean CIE Lab of its pixels) is farther than `region_delta_e` (10, CIE76) from every
//! paint, those already added included, in label order, gets that mean as a paint of its
//! own (`"region"` names it; its `share` is the region's share of the pixels). At k = 5 the
//! cat's green eyes and pink nose, or the blackbird's orange shoulder, are a few hundred
//! pixels the histogram k-means folds into a brown; a printmaker mixes a paint for them.
//!
//! The paper adds a fixed black centre that swallows the dark bins; the thesis removed it so
//! dark paints and shadows are kept, and so does this node. The palette is ordered brightest
//! to darkest by L* (the printing order; ties by larger a*, then larger b*). Each colour's
//! `share` is the fraction of counted pixels whose bin joined its cluster. Pixel sums are
//! accumulated over fixed row blocks in a fixed order, so the result is the same bit for bit
//! on any number of threads.

use ndarray::Array3;
use rayon::prelude::*;
use serde_json::json;

use crate::api::*;
use crate::color;

pub const KIND: NodeKind = NodeKind {
    name: "palette",
    version: 2,
    doc: "the k paint colours of a photo: Chang et al. 2015 histogram k-means in CIE-Lab, with no fixed black centre",
    inputs: &[
        PortSpec::new("image", PortType::Image, "the photograph"),
        PortSpec::optional(
            "regions",
            PortType::Labels,
            "the semantic map of the user's named regions; a region far from every paint gets one of its own (unwired: the k colours only, the thesis)",
        ),
    ],
    outputs: &[
        PortSpec::new(
            "palette",
            PortType::Data,
            "{\"colors\": [{\"hex\", \"rgb\" (0-255), \"lab\", \"share\"}, ...]} brightest to darkest, with \"iterations\" and \"converged\"",
        ),
        PortSpec::new(
            "swatches",
            PortType::Image,
            "the palette as squares side by side, brightest on the left",
        ),
    ],
    params: &[
        ParamSpec {
            name: "k",
            ty: ParamType::Int { min: 1, max: 16 },
            default: Default::Int(5),
            unit: "colours",
            doc: "the number of paint colours; fewer is more abstract (the thesis uses 3 to 5)",
        },
        ParamSpec {
            name: "bins",
            ty: ParamType::Int { min: 1, max: 32 },
            default: Default::Int(10),
            unit: "per channel",
            doc: "histogram bins per RGB channel (the thesis uses 10, Chang et al. 16)",
        },
        ParamSpec {
            name: "sigma_a",
            ty: ParamType::Float { min: 1e-3, max: 1000.0 },
            default: Default::Float(80.0),
            unit: "Lab units",
            doc: "seeding: how far (in CIE-Lab) a chosen centre lowers the weight of nearby bins",
        },
        ParamSpec {
            name: "max_iterations",
            ty: ParamType::Int { min: 1, max: 10000 },
            default: Default::Int(100),
            unit: "",
            doc: "the most k-means assignment steps before giving up on convergence",
        },
        ParamSpec {
            name: "region_delta_e",
            ty: ParamType::Float { min: 0.0, max: 1000.0 },
            default: Default::Float(10.0),
            unit: "ΔE",
            doc: "with regions: a named region whose mean colour is farther than this (CIE76) from every paint gets its mean as a paint of its own",
        },
        ParamSpec {
            name: "swatch_size",
            ty: ParamType::Int { min: 1, max: 1024 },
            default: Default::Int(64),
            unit: "px",
            doc: "the side of each square in the swatches image",
        },
    ],
    run,
};

/// Rows per accumulation block: fixed, so sums are added in the same order on any thread count.
const BLOCK_ROWS: usize = 16;
/// Blocks accumulated in parallel before they are folded in, bounding memory.
const BATCH_BLOCKS: usize = 32;

/// One non-empty histogram bin: its index, the mean Lab colour of its pixels and their count.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Bin {
    pub index: usize,
    pub lab: [f64; 3],
    pub count: u64,
}

/// The result of the weighted k-means.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Clusters {
    pub centres: Vec<[f64; 3]>,
    /// The cluster of every bin.
    pub assignment: Vec<usize>,
    pub iterations: usize,
    pub converged: bool,
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let image = inputs.image("image")?;
    let k = params.int("k")? as usize;
    let bins = params.int("bins")? as usize;
    let sigma_a = params.float("sigma_a")?;
    let max_iterations = params.int("max_iterations")? as usize;
    let swatch_size = params.int("swatch_size")? as usize;
    if !(sigma_a.is_finite() && sigma_a > 0.0) {
        return Err(NodeError::new(format!(
            "parameter \"sigma_a\" is {sigma_a}, not a positive number"
        )));
    }

    let side = swatch_size as u64;
    ctx.limits
        .check_raster("the swatches image", side * k as u64, side, 12)?;
    let hist = histogram(image, bins);
    let total: u64 = hist.iter().map(|b| b.count).sum();
    if total == 0 {
        return Err(NodeError::new(
            "the image has no opaque pixels to take colours from",
        ));
    }
    if hist.len() < k {
        return Err(NodeError::new(format!(
            "the image fills only {} of the {} colour bins ({bins} per channel), fewer than k = {k} colours; lower k or raise bins",
            hist.len(),
            bins * bins * bins
        )));
    }
    let seeds = seed(&hist, k, sigma_a);
    let initial: Vec<[f64; 3]> = seeds.iter().map(|&s| hist[s].lab).collect();
    let mut clusters = kmeans(&hist, initial, max_iterations);

    let mut shares = vec![0u64; k];
    for (bin, &c) in hist.iter().zip(&clusters.assignment) {
        shares[c] += bin.count;
    }
    let mut region_of: Vec<Option<String>> = vec![None; k];
    if inputs.get("regions").is_some() {
        let regions = inputs.labels("regions")?;
        if regions.labels.dim() != (image.height(), image.width()) {
            return Err(NodeError::new(format!(
                "input \"regions\" is {}x{} px, the photo {}x{} px: they must be the same size",
                regions.labels.dim().1,
                regions.labels.dim().0,
                image.width(),
                image.height()
            )));
        }
        let far = params.float("region_delta_e")?;
        for (l, lab, n) in region_means(image, &regions.labels) {
            let nearest = clusters
                .centres
                .iter()
                .map(|&c| color::delta_e76(c, lab))
                .fold(f64::INFINITY, f64::min);
            if nearest > far {
                clusters.centres.push(lab);
                shares.push(n);
                region_of.push(Some(
                    regions
                        .names
                        .get(l as usize)
                        .cloned()
                        .unwrap_or_else(|| format!("region {l}")),
                ));
            }
        }
    }
    let k = clusters.centres.len();
    ctx.limits
        .check_raster("the swatches image", side * k as u64, side, 12)?;
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&i, &j| {
        let (a, b) = (clusters.centres[i], clusters.centres[j]);
        b[0].total_cmp(&a[0])
            .then(b[1].total_cmp(&a[1]))
            .then(b[2].total_cmp(&a[2]))
            .then(i.cmp(&j))
    });

    let mut colors = Vec::with_capacity(k);
    let mut swatch_rgb = Vec::with_capacity(k);
    for &i in &order {
        let lab = clusters.centres[i];
        let rgb = color::lab_to_srgb8(lab);
        swatch_rgb.push(rgb);
        let mut entry = json!({
            "hex": color::to_hex(rgb),
            "rgb": rgb,
            "lab": lab.map(|v| round_to(v, 1e4)),
            "share": round_to(shares[i] as f64 / total as f64, 1e6),
        });
        if let Some(name) = &region_of[i] {
            entry["region"] = json!(name);
        }
        colors.push(entry);
    }
    let palette = json!({
        "colors": colors,
        "iterations": clusters.iterations,
        "converged": clusters.converged,
    });
    Ok(Outputs::from([
        ("palette", Value::Data(palette)),
        ("swatches", Value::Image(swatches(&swatch_rgb, swatch_size))),
    ]))
}

/// Per label of `labels` with opaque pixels (in label order), the mean CIE Lab of those
/// pixels and their count; sums in raster order.
fn region_means(image: &Image, labels: &ndarray::Array2<u32>) -> Vec<(u32, [f64; 3], u64)> {
    let mut acc: std::collections::BTreeMap<u32, ([f64; 3], u64)> = std::collections::BTreeMap::new();
    for ((y, x), &l) in labels.indexed_iter() {
        if l == UNLABELED || image.alpha.as_ref().is_some_and(|a| a[[y, x]] <= 0.0) {
            continue;
        }
        let lab = color::srgb_to_lab([0, 1, 2].map(|c| image.rgb[[y, x, c]] as f64));
        let e = acc.entry(l).or_insert(([0.0; 3], 0));
        for (sum, v) in e.0.iter_mut().zip(lab) {
            *sum += v;
        }
        e.1 += 1;
    }
    acc.into_iter()
        .map(|(l, (s, n))| (l, s.map(|v| v / n as f64), n))
        .collect()
}

/// `v` rounded to a multiple of `1 / scale` (JSON stays readable and stable).
fn round_to(v: f64, scale: f64) -> f64 {
    let r = (v * scale).round() / scale;
    if r == 0.0 {
        0.0 // no "-0.0" in the JSON
    } else {
        r
    }
}

/// The histogram bin of an sRGB-encoded channel value.
fn channel_bin(c: f32, bins: usize) -> usize {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) as f64 };
    ((c * bins as f64).floor() as usize).min(bins - 1)
}

/// Per-bin Lab sums and pixel counts over some rows.
struct Accumulator {
    sums: Vec<[f64; 3]>,
    counts: Vec<u64>,
}

impl Accumulator {
    fn new(n: usize) -> Self {
        Accumulator {
            sums: vec![[0.0; 3]; n],
            counts: vec![0; n],
        }
    }
    fn add(&mut self, other: &Accumulator) {
        let mine = self.counts.iter_mut().zip(self.sums.iter_mut());
        for ((count, sum), (&n, other_sum)) in mine.zip(other.counts.iter().zip(&other.sums)) {
            if n > 0 {
                *count += n;
                for (s, o) in sum.iter_mut().zip(other_sum) {
                    *s += o;
                }
            }
        }
    }
}

/// The non-empty bins of the image's RGB histogram, in bin-index order, with the mean Lab
/// colour and count of their (not fully transparent) pixels.
pub(crate) fn histogram(image: &Image, bins: usize) -> Vec<Bin> {
    let (h, w, _) = image.rgb.dim();
    let n = bins * bins * bins;
    let rgb: &Array3<f32> = &image.rgb;
    let block = |rows: std::ops::Range<usize>| {
        let mut acc = Accumulator::new(n);
        for y in rows {
            for x in 0..w {
                if image.alpha.as_ref().is_some_and(|a| a[[y, x]] <= 0.0) {
                    continue;
                }
                let px = [rgb[[y, x, 0]], rgb[[y, x, 1]], rgb[[y, x, 2]]];
                let i = (channel_bin(px[0], bins) * bins + channel_bin(px[1], bins)) * bins
                    + channel_bin(px[2], bins);
                let lab = color::srgb_to_lab(px.map(|c| c as f64));
                acc.counts[i] += 1;
                for (s, l) in acc.sums[i].iter_mut().zip(lab) {
                    *s += l;
                }
            }
        }
        acc
    };
    let blocks: Vec<std::ops::Range<usize>> = (0..h)
        .step_by(BLOCK_ROWS)
        .map(|y| y..(y + BLOCK_ROWS).min(h))
        .collect();
    let mut total = Accumulator::new(n);
    for batch in blocks.chunks(BATCH_BLOCKS) {
        let partial: Vec<Accumulator> = batch.par_iter().cloned().map(block).collect();
        for p in &partial {
            total.add(p);
        }
    }
    (0..n)
        .filter(|&i| total.counts[i] > 0)
        .map(|i| {
            let count = total.counts[i];
            Bin {
                index: i,
                lab: total.sums[i].map(|s| s / count as f64),
                count,
            }
        })
        .collect()
}

/// Chang et al.'s deterministic seeding: the positions in `bins` of the k initial centres.
/// Weights start at the bin counts; each pick takes the largest weight (the first on ties)
/// and multiplies every weight by `1 - exp(-d² / sigma_a²)`, `d` the Lab distance to it.
/// Needs `k <= bins.len()`.
pub(crate) fn seed(bins: &[Bin], k: usize, sigma_a: f64) -> Vec<usize> {
    let mut weights: Vec<f64> = bins.iter().map(|b| b.count as f64).collect();
    let mut taken = vec![false; bins.len()];
    let mut seeds = Vec::with_capacity(k);
    for _ in 0..k.min(bins.len()) {
        let mut best: Option<usize> = None;
        for (j, &w) in weights.iter().enumerate() {
            if !taken[j] && best.is_none_or(|b| w > weights[b]) {
                best = Some(j);
            }
        }
        let s = best.expect("fewer seeds than bins");
        taken[s] = true;
        seeds.push(s);
        let cs = bins[s].lab;
        for (w, b) in weights.iter_mut().zip(bins) {
            *w *= 1.0 - (-color::delta_e76_squared(b.lab, cs) / (sigma_a * sigma_a)).exp();
        }
    }
    seeds
}

/// The index of the centre nearest to `lab` (the first on ties).
fn nearest(centres: &[[f64; 3]], lab: [f64; 3]) -> usize {
    let mut best = 0;
    let mut best_d = f64::INFINITY;
    for (i, &c) in centres.iter().enumerate() {
        let d = color::delta_e76_squared(lab, c);
        if d < best_d {
            best = i;
            best_d = d;
        }
    }
    best
}

/// Weighted Lloyd k-means of the bins' Lab colours (weights the counts) from `centres`, until
/// no bin changes cluster or after `max_iterations` assignment steps.
pub(crate) fn kmeans(bins: &[Bin], mut centres: Vec<[f64; 3]>, max_iterations: usize) -> Clusters {
    let mut assignment = vec![usize::MAX; bins.len()];
    let mut iterations = 0;
    let mut converged = false;
    while iterations < max_iterations {
        iterations += 1;
        let mut changed = false;
        for (a, b) in assignment.iter_mut().zip(bins) {
            let c = nearest(&centres, b.lab);
            if *a != c {
                *a = c;
                changed = true;
            }
        }
        if !changed {
            converged = true;
            break;
        }
        let mut sums = vec![[0.0f64; 3]; centres.len()];
        let mut weights = vec![0.0f64; centres.len()];
        for (&a, b) in assignment.iter().zip(bins) {
            let w = b.count as f64;
            weights[a] += w;
            for (s, l) in sums[a].iter_mut().zip(b.lab) {
                *s += w * l;
            }
        }
        for ((centre, sum), &w) in centres.iter_mut().zip(&sums).zip(&weights) {
            if w > 0.0 {
                *centre = sum.map(|s| s / w);
            }
        }
    }
    Clusters {
        centres,
        assignment,
        iterations,
        converged,
    }
}

/// The colours as `size` px squares side by side.
fn swatches(colors: &[[u8; 3]], size: usize) -> Image {
    let rgb = Array3::from_shape_fn((size, size * colors.len(), 3), |(_, x, c)| {
        colors[x / size][c] as f32 / 255.0
    });
    Image { rgb, alpha: None }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn bin(index: usize, lab: [f64; 3], count: u64) -> Bin {
        Bin { index, lab, count }
    }

    /// An image made of horizontal stripes of 8-bit colours, `rows` rows each.
    fn stripes(colors: &[([u8; 3], usize)], w: usize) -> Image {
        let mut rows: Vec<[u8; 3]> = Vec::new();
        for &(c, n) in colors {
            rows.extend(std::iter::repeat_n(c, n));
        }
        let rgb = Array3::from_shape_fn((rows.len(), w, 3), |(y, _, c)| rows[y][c] as f32 / 255.0);
        Image { rgb, alpha: None }
    }

    fn params(k: i64) -> Params {
        Params::new(BTreeMap::from([
            ("k".to_string(), ParamValue::Int(k)),
            ("bins".to_string(), ParamValue::Int(10)),
            ("sigma_a".to_string(), ParamValue::Float(80.0)),
            ("max_iterations".to_string(), ParamValue::Int(100)),
            ("swatch_size".to_string(), ParamValue::Int(8)),
        ]))
    }

    fn run_palette(image: Image, k: i64) -> Result<(serde_json::Value, Image), NodeError> {
        let inputs = Inputs::new(BTreeMap::from([("image", Arc::new(Value::Image(image)))]));
        let ctx = Context::default();
        let mut out = (KIND.run)(&inputs, &params(k), &ctx)?;
        match (out.remove("palette"), out.remove("swatches")) {
            (Some(Value::Data(d)), Some(Value::Image(i))) => Ok((d, i)),
            other => panic!("unexpected outputs {other:?}"),
        }
    }

    fn hexes(palette: &serde_json::Value) -> Vec<String> {
        palette["colors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["hex"].as_str().unwrap().to_string())
            .collect()
    }

    fn labs(palette: &serde_json::Value) -> Vec<[f64; 3]> {
        palette["colors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                let l = c["lab"].as_array().unwrap();
                [0, 1, 2].map(|i| l[i].as_f64().unwrap())
            })
            .collect()
    }

    #[test]
    fn seeding_takes_the_heaviest_then_attenuates_near_it() {
        // 0 is the most frequent; 1 is nearly as frequent but 2 Lab units away, so its weight
        // collapses (x 6e-4); 2 is far (d = σa, weight x 0.63) and becomes the second seed;
        // 3 sits between 0 and 2
        let bins = vec![
            bin(0, [50.0, 0.0, 0.0], 100),
            bin(5, [52.0, 0.0, 0.0], 90),
            bin(9, [50.0, 80.0, 0.0], 30),
            bin(12, [50.0, 40.0, 0.0], 25),
        ];
        assert_eq!(seed(&bins, 1, 80.0), vec![0]);
        assert_eq!(seed(&bins, 2, 80.0), vec![0, 2]);
        // weights after two picks: 1: 90 x (1-e^-(4/6400)) x (1-e^-(6404/6400)) ≈ 0.036,
        // 3: 25 x (1-e^-0.25) x (1-e^-0.25) ≈ 1.22, so 3 is third
        assert_eq!(seed(&bins, 3, 80.0), vec![0, 2, 3]);
        assert_eq!(seed(&bins, 4, 80.0), vec![0, 2, 3, 1]);
        // with a tiny σa the attenuation vanishes, so the counts alone decide
        assert_eq!(seed(&bins, 2, 0.01), vec![0, 1]);
    }

    #[test]
    fn seeding_breaks_ties_by_lowest_bin() {
        let bins = vec![
            bin(3, [20.0, 0.0, 0.0], 10),
            bin(4, [60.0, 0.0, 0.0], 10),
            bin(7, [90.0, 0.0, 0.0], 10),
        ];
        assert_eq!(seed(&bins, 1, 80.0)[0], 0);
        // after taking 0, bin 2 is farther so it weighs more than bin 1
        assert_eq!(seed(&bins, 2, 80.0), vec![0, 2]);
    }

    #[test]
    fn kmeans_converges_to_weighted_means() {
        let bins = vec![
            bin(0, [10.0, 0.0, 0.0], 3),
            bin(1, [14.0, 0.0, 0.0], 1),
            bin(2, [30.0, 0.0, 0.0], 1),
            bin(3, [80.0, 10.0, 0.0], 2),
            bin(4, [90.0, 10.0, 0.0], 2),
        ];
        // a poor start: both centres at the dark end
        let out = kmeans(&bins, vec![[10.0, 0.0, 0.0], [14.0, 0.0, 0.0]], 100);
        assert!(out.converged);
        assert_eq!(out.assignment, vec![0, 0, 0, 1, 1]);
        // (3 x 10 + 14 + 30) / 5 and (80 + 90) / 2
        assert!((out.centres[0][0] - 14.8).abs() < 1e-12, "{:?}", out.centres);
        assert_eq!(out.centres[1], [85.0, 10.0, 0.0]);
        // a converged clustering: every bin is nearest its own centre, and one more step moves nothing
        for (b, &a) in bins.iter().zip(&out.assignment) {
            assert_eq!(nearest(&out.centres, b.lab), a);
        }
        // (one step to assign, one to see nothing change)
        let again = kmeans(&bins, out.centres.clone(), 100);
        assert_eq!((again.iterations, again.centres), (2, out.centres.clone()));
        // capped: one assignment step is not enough from that start
        let capped = kmeans(&bins, vec![[10.0, 0.0, 0.0], [14.0, 0.0, 0.0]], 1);
        assert!(!capped.converged);
        assert_eq!(capped.iterations, 1);
        assert!(out.iterations > 2, "{}", out.iterations);
    }

    #[test]
    fn empty_cluster_keeps_its_centre() {
        let bins = vec![bin(0, [10.0, 0.0, 0.0], 1), bin(1, [12.0, 0.0, 0.0], 1)];
        let out = kmeans(&bins, vec![[11.0, 0.0, 0.0], [90.0, 0.0, 0.0]], 100);
        assert!(out.converged);
        assert_eq!(out.assignment, vec![0, 0]);
        assert_eq!(out.centres[1], [90.0, 0.0, 0.0]);
    }

    #[test]
    fn histogram_bins_and_means() {
        // 0 and 25 (0.098) share bin 0; 255 falls in the last bin, 26/255 = 0.102 in bin 1
        let img = stripes(&[([0, 0, 0], 1), ([25, 0, 0], 1), ([26, 255, 0], 2)], 3);
        let hist = histogram(&img, 10);
        assert_eq!(hist.len(), 2);
        assert_eq!((hist[0].index, hist[0].count), (0, 6));
        assert_eq!((hist[1].index, hist[1].count), (190, 6));
        let mean_l = (color::srgb8_to_lab([0, 0, 0])[0] + color::srgb8_to_lab([25, 0, 0])[0]) / 2.0;
        assert!((hist[0].lab[0] - mean_l).abs() < 1e-5);
        assert!((hist[1].lab[1] - color::srgb8_to_lab([26, 255, 0])[1]).abs() < 1e-5);
    }

    #[test]
    fn dark_colours_are_kept_and_ordered_brightest_first() {
        // a small black area among large bright colours, two of them near whites: the
        // paper's extra black centre would swallow the black; here it is a paint of its own,
        // and the two whites merge instead
        let img = stripes(
            &[
                ([230, 200, 60], 30),
                ([70, 130, 220], 25),
                ([0, 0, 0], 6),
                ([200, 60, 50], 30),
                ([235, 235, 230], 20),
                ([225, 225, 220], 20),
            ],
            10,
        );
        let (palette, swatches) = run_palette(img, 5).unwrap();
        let hex = hexes(&palette);
        assert_eq!(hex, ["#e6e6e1", "#e6c83c", "#4682dc", "#c83c32", "#000000"]);
        let l = labs(&palette);
        assert!(l.windows(2).all(|p| p[0][0] >= p[1][0]), "{l:?}");
        assert_eq!(palette["converged"], true);
        let shares: Vec<f64> = palette["colors"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["share"].as_f64().unwrap())
            .collect();
        assert!((shares.iter().sum::<f64>() - 1.0).abs() < 1e-5);
        assert!((shares[4] - 6.0 / 131.0).abs() < 1e-6, "{shares:?}");
        assert_eq!(palette["colors"][4]["rgb"], json!([0, 0, 0]));
        // swatches: 5 squares of 8 px in the same order
        assert_eq!(swatches.rgb.dim(), (8, 40, 3));
        assert_eq!(swatches.rgb[[3, 4 * 8 + 2, 0]], 0.0);
        assert_eq!(swatches.rgb[[0, 8, 1]], 200.0 / 255.0);
    }

    #[test]
    fn few_colours_merge_into_k_clusters() {
        // two light blues and two dark reds become two paints
        let img = stripes(
            &[
                ([150, 190, 240], 20),
                ([140, 180, 235], 20),
                ([120, 20, 20], 10),
                ([110, 25, 30], 10),
            ],
            4,
        );
        let (palette, _) = run_palette(img, 2).unwrap();
        let l = labs(&palette);
        assert_eq!(l.len(), 2);
        let blue = (color::srgb8_to_lab([150, 190, 240])[0] + color::srgb8_to_lab([140, 180, 235])[0]) / 2.0;
        assert!((l[0][0] - blue).abs() < 1e-3, "{l:?} vs {blue}");
        assert!(l[1][1] > 30.0, "{l:?}");
        assert_eq!(palette["colors"][0]["share"], 0.666667);
    }

    #[test]
    fn transparent_pixels_are_ignored() {
        let mut img = stripes(&[([250, 0, 0], 5), ([0, 250, 0], 5), ([0, 0, 250], 5)], 6);
        let mut alpha = Array2::from_elem((15, 6), 1.0f32);
        alpha.slice_mut(ndarray::s![10.., ..]).fill(0.0);
        img.alpha = Some(alpha);
        let (palette, _) = run_palette(img.clone(), 2).unwrap();
        let mut hex = hexes(&palette);
        hex.sort();
        assert_eq!(hex, ["#00fa00", "#fa0000"]);
        let err = run_palette(img, 3).unwrap_err();
        assert_eq!(
            err.message,
            "the image fills only 2 of the 1000 colour bins (10 per channel), fewer than k = 3 colours; lower k or raise bins"
        );
        let clear = Image {
            rgb: Array3::zeros((2, 2, 3)),
            alpha: Some(Array2::zeros((2, 2))),
        };
        assert_eq!(
            run_palette(clear, 1).unwrap_err().message,
            "the image has no opaque pixels to take colours from"
        );
    }

    #[test]
    fn same_palette_every_time_and_on_any_thread_count() {
        // a noisy gradient over many bins and more rows than one accumulation batch
        let mut state = 7u64;
        let rgb = Array3::from_shape_fn((BLOCK_ROWS * BATCH_BLOCKS + 37, 23, 3), |(y, x, c)| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let noise = (state >> 40) as f32 / (1u64 << 24) as f32;
            ((y as f32 / 600.0 + x as f32 / 50.0 * (c as f32 + 1.0)) * 0.5 + noise * 0.3).fract()
        });
        let img = Image { rgb, alpha: None };
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| run_palette(img.clone(), 5).unwrap())
        };
        let one = on(1);
        assert_eq!(one, on(3));
        assert_eq!(one, on(8));
        assert_eq!(one, run_palette(img.clone(), 5).unwrap());
        assert_eq!(hexes(&one.0).len(), 5);
    }

    #[test]
    fn defaults_are_the_thesis_values() {
        let d = |n: &str| KIND.param(n).unwrap().default_value();
        assert_eq!(d("k"), Some(ParamValue::Int(5)));
        assert_eq!(d("bins"), Some(ParamValue::Int(10)));
        assert_eq!(d("sigma_a"), Some(ParamValue::Float(80.0)));
        assert_eq!(d("max_iterations"), Some(ParamValue::Int(100)));
    }

    #[test]
    fn a_named_region_far_from_every_paint_gets_its_own() {
        // k = 2 over wide brown and white stripes and a thin green one the k-means folds in
        let img = stripes(
            &[([120, 80, 50], 20), ([40, 200, 60], 2), ([250, 250, 250], 20)],
            10,
        );
        let labels = ndarray::Array2::from_shape_fn((42, 10), |(y, _)| match y {
            0..20 => 0,
            20..22 => 1,
            _ => 2,
        });
        let regions = LabelMap {
            labels,
            colors: vec![[0, 0, 0]; 3],
            names: vec!["wood".into(), "leaf".into(), "paper".into()],
        };
        let run = |far: f64, with: bool| {
            let mut map = BTreeMap::from([("image", Arc::new(Value::Image(img.clone())))]);
            if with {
                map.insert("regions", Arc::new(Value::Labels(regions.clone())));
            }
            let mut p = params(2);
            let mut values: BTreeMap<String, ParamValue> =
                p.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
            values.insert("region_delta_e".into(), ParamValue::Float(far));
            p = Params::new(values);
            let mut out = (KIND.run)(&Inputs::new(map), &p, &Context::default()).unwrap();
            match out.remove("palette") {
                Some(Value::Data(d)) => d,
                other => panic!("{other:?}"),
            }
        };
        assert_eq!(
            hexes(&run(10.0, false)).len(),
            2,
            "unwired: the k colours (the thesis)"
        );
        let extended = run(10.0, true);
        assert_eq!(hexes(&extended).len(), 3);
        let leaf: Vec<_> = extended["colors"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| c["region"] == "leaf")
            .collect();
        assert_eq!(leaf.len(), 1, "{extended}");
        assert_eq!(leaf[0]["hex"], "#28c83c");
        assert_eq!(hexes(&run(500.0, true)).len(), 2, "a far limit adds nothing");
    }
}

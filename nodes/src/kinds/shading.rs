//! `shading`: the shadow blocks B_m and the highlight holes B_d of the wet area (thesis 3.2.3
//! "Shading Woodblocks", appendix B.1 and B.1.1, as written there).
//!
//! `method = "tonal"` (the default, ours, issue 30): shadows and highlights go where the photo
//! has them, as a few smooth shapes a print holds (see [`crate::tone`]). The photo's L* is
//! blurred by σ = `tone_scale` (1 mm), so the shapes follow its gradient at the scale the
//! water spreads the paint, not its grain (fur, JPEG noise); within the wet area (eroded by
//! `water_erode`), a shadow goes where that L* is at least `shadow_contrast` (10 L*, half the
//! shadow paint's 20) darker than the colour's paint, a highlight where it is lighter by at
//! least `highlight_contrast` (15 L*) and by at least half the way from the paint to the
//! paper (the paper, not the paint, is then the nearer tone). Both are opened then closed by
//! a disk of radius `hold` (0.35 mm), and pieces and holes under `min_area` (4 mm²) dropped
//! and filled. The `minima` output is then the shadows' raw tone (before those steps).
//!
//! `method = "grown"`: appendix B.1 as written, below.
//!
//! Pre-smoothing (B.1.1): the 8-bit gray photo (OpenCV's RGB2GRAY) is opened then closed
//! with a disk of `smooth` (0.25 mm). Disks are `dx² + dy² <= r²` in pixels, as everywhere in
//! stylfab (at 4 px/mm the thesis' 0.25 mm, OpenCV's 3x3 ellipse, is the same cross). A
//! radius above 0 but under one pixel is one pixel (issue 15: at the recipes' 2.3-3.4 px/mm
//! the thesis' 0.25 mm steps were silently skipped), see [`Length::to_radius_px`].
//!
//! Shadows, per colour region (B.1):
//! 1. the gray k-means map with `k_shadow` = 30 levels (see [`crate::superpixels`]), opened
//!    then closed with a disk of `shadow_smooth` (0.5 mm); the water map eroded by
//!    `water_erode` (0.25 mm) and the dry area removed; every 4-connected region of one
//!    colour of the colour map inside that wet area is processed on its own, its superpixels
//!    being the 4-connected pixels of one gray level inside it;
//! 2. the shadow set starts with the local minima: superpixels all of whose neighbours are
//!    brighter (a superpixel without neighbours, a uniform region, is not a minimum). Not in
//!    the thesis: a minimum covering more than `seed_share` (0.25) of its colour region is
//!    that region's own tone, not a shadow (in a smooth sky the darkest plateau of the
//!    k-means map is most of the sky), and is left out; 1 keeps every minimum;
//! 3. candidates are the superpixels not selected whose gray is below `growth_ratio` (1.1)
//!    times the region's brightness (the mean gray of the map over the region);
//! 4. the graph: superpixels as nodes, an edge between superpixels sharing a pixel boundary,
//!    weighted by the difference of their grays;
//! 5. each shadow group grows into its closest candidate neighbour (smallest weight; all
//!    groups of the image best-first, ties by group then superpixel number), the two nodes
//!    merge and the group's gray, which sets its edge weights, becomes the brightest gray of
//!    its members;
//! 6. a group stops when it has no candidate neighbour left or has reached `stop_size`
//!    pixels (the thesis' 20 px at 800x600; by default `stop_area`, 1.25 mm² on the print,
//!    which is those 20 px at the thesis' 4 px/mm). Not in the thesis: a merge that would
//!    carry a group past `max_overshoot` (2) times the stop size is refused, so one large
//!    superpixel (a region's own tone) is not swallowed whole; 0 lifts the limit.
//!
//! With `minima = "whole-image"` (figure 3.28b) the minima are found once over the whole wet
//! area, like the maxima, and not grown.
//!
//! Highlights (B.1.1): the k-means map with `k_detail` = 50 levels, closed with a disk of
//! `highlight_smooth` (0.25 mm), over the whole image; its local maxima (superpixels brighter
//! than all their neighbours) whose gray is above `highlight_level` (220). The `blocks` kind
//! cuts them out of the wet colour blocks.
//!
//! Outputs: one shadow layer per colour (`shadow-<index>`, meta `{"role": "shadow", "color",
//! "paint"}` with the colour's own hex; `blocks` darkens it), the highlight mask and the
//! local minima the shadows grew from.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use ndarray::Array2;
use serde_json::json;

use crate::api::*;
use crate::kinds::dilate::{check_size, paint_hex};
use crate::kinds::edges::erode_mask;
use crate::superpixels::{self, Superpixels, NONE};
use crate::tone;

pub const KIND: NodeKind = NodeKind {
    name: "shading",
    version: 5,
    doc: "shadow blocks and highlight holes: where the photo is darker or lighter than the paint (tonal), or grown from gray local minima (appendix B.1)",
    inputs: &[
        PortSpec::new("image", PortType::Image, "the photograph"),
        PortSpec::new("colors", PortType::Labels, "the colour map (palette index per pixel)"),
        PortSpec::new("water", PortType::Mask, "the water map, true where wet"),
    ],
    outputs: &[
        PortSpec::new("shadows", PortType::Layers, "one shadow block per colour, printed wet with a darker paint"),
        PortSpec::new("highlights", PortType::Mask, "bright local maxima, cut out of the wet colour blocks"),
        PortSpec::new("minima", PortType::Mask, "the local minima the shadows grew from"),
        PortSpec::new(
            "summary",
            PortType::Data,
            "per colour region of the wet area: its pixels, the pixels its shadow block covers and that share",
        ),
    ],
    params: &[
        ParamSpec {
            name: "method",
            ty: ParamType::Choice(&["tonal", "grown"]),
            default: Default::Choice("tonal"),
            unit: "",
            doc: "tonal (ours): where the photo is darker or lighter than the paint, as holdable shapes; grown: appendix B.1's minima grown per colour region and B.1.1's maxima",
        },
        ParamSpec {
            name: "tone_scale",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(1.0)),
            unit: "mm",
            doc: "tonal: σ of the Gaussian the photo's L* is blurred by",
        },
        ParamSpec {
            name: "shadow_contrast",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(10.0),
            unit: "L*",
            doc: "tonal: a shadow goes where the photo is at least this much darker than the paint",
        },
        ParamSpec {
            name: "highlight_contrast",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(15.0),
            unit: "L*",
            doc: "tonal: a highlight goes where the photo is at least this much lighter than the paint (and nearer the paper)",
        },
        ParamSpec {
            name: "hold",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.35)),
            unit: "mm",
            doc: "tonal: radius of the disk the shapes are opened and closed by",
        },
        ParamSpec {
            name: "min_area",
            ty: ParamType::Float { min: 0.0, max: 1.0e6 },
            default: Default::Float(4.0),
            unit: "mm²",
            doc: "tonal: shadow and highlight pieces smaller than this are dropped, holes smaller filled",
        },
        ParamSpec {
            name: "k_shadow",
            ty: ParamType::Int { min: 2, max: 256 },
            default: Default::Int(30),
            unit: "",
            doc: "gray levels of the k-means map the shadows are found on",
        },
        ParamSpec {
            name: "k_detail",
            ty: ParamType::Int { min: 2, max: 256 },
            default: Default::Int(50),
            unit: "",
            doc: "gray levels of the k-means map the highlights are found on",
        },
        ParamSpec {
            name: "growth_ratio",
            ty: ParamType::Float { min: 0.0, max: 10.0 },
            default: Default::Float(1.1),
            unit: "",
            doc: "a superpixel may join a shadow when darker than this times its colour region's brightness",
        },
        ParamSpec {
            name: "stop_size",
            ty: ParamType::Int { min: 0, max: 100_000_000 },
            default: Default::Int(0),
            unit: "px",
            doc: "a shadow stops growing once it has this many pixels (the thesis: 20 px at 800x600); 0 = `stop_area` at the print scale",
        },
        ParamSpec {
            name: "stop_area",
            ty: ParamType::Float { min: 0.0, max: 1.0e6 },
            default: Default::Float(1.25),
            unit: "mm²",
            doc: "the stop size as an area on the print when `stop_size` is 0 (1.25 mm² is the thesis' 20 px at its 4 px/mm)",
        },
        ParamSpec {
            name: "max_overshoot",
            ty: ParamType::Float { min: 0.0, max: 1.0e6 },
            default: Default::Float(2.0),
            unit: "x",
            doc: "a merge that would carry a shadow past this many times the stop size is refused (a large superpixel is the region's own tone, not its shadow); 0 = no limit, as the thesis",
        },
        ParamSpec {
            name: "seed_share",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.25),
            unit: "0-1",
            doc: "a local minimum larger than this share of its colour region is not a shadow seed; 1 = all",
        },
        ParamSpec {
            name: "highlight_level",
            ty: ParamType::Int { min: 0, max: 255 },
            default: Default::Int(220),
            unit: "0-255",
            doc: "highlights are local maxima brighter than this gray",
        },
        ParamSpec {
            name: "smooth",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.25)),
            unit: "mm",
            doc: "radius of the gray opening then closing of the photo",
        },
        ParamSpec {
            name: "shadow_smooth",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "radius of the opening then closing of the shadows' gray map",
        },
        ParamSpec {
            name: "highlight_smooth",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.25)),
            unit: "mm",
            doc: "radius of the closing of the highlights' gray map",
        },
        ParamSpec {
            name: "water_erode",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.25)),
            unit: "mm",
            doc: "the wet area is shrunk by this before shadows are placed",
        },
        ParamSpec {
            name: "minima",
            ty: ParamType::Choice(&["per-color", "whole-image"]),
            default: Default::Choice("per-color"),
            unit: "",
            doc: "per-color grows minima in each colour region; whole-image takes the minima of the whole wet area, not grown (figure 3.28b)",
        },
    ],
    run,
};

/// The 8-bit gray photo, opened then closed with a disk of `smooth` px.
pub(crate) fn smoothed_gray(image: &Image, smooth: f64) -> Array2<u8> {
    let gray = superpixels::gray_u8(image);
    if smooth >= 1.0 {
        superpixels::close(&superpixels::open(&gray, smooth), smooth)
    } else {
        gray
    }
}

/// The k-means map of the detail scale: `k` levels, closed with a disk of `close` px.
pub(crate) fn detail_map(gray: &Array2<u8>, k: usize, close: f64) -> Array2<u8> {
    let q = superpixels::gray_kmeans(gray, k);
    if close >= 1.0 {
        superpixels::close(&q, close)
    } else {
        q
    }
}

struct Settings {
    k_shadow: usize,
    k_detail: usize,
    ratio: f64,
    seed_share: f64,
    stop: u64,
    /// Refuse merges past this many times `stop` (0: no limit).
    overshoot: f64,
    level: u8,
    smooth: f64,
    shadow_smooth: f64,
    highlight_smooth: f64,
    water_erode: f64,
    whole_image: bool,
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let image = inputs.image("image")?;
    let colors = inputs.labels("colors")?;
    let water = inputs.mask("water")?;
    let (h, w) = colors.labels.dim();
    check_size("photo", (image.height(), image.width()), (h, w))?;
    check_size("water map", water.dim(), (h, w))?;
    let scale = ctx.scale_for(w, h);
    let radius = |name: &str| -> Result<f64, NodeError> { Ok(params.length(name)?.to_radius_px(scale)) };
    let s = Settings {
        k_shadow: params.int("k_shadow")? as usize,
        k_detail: params.int("k_detail")? as usize,
        ratio: params.float("growth_ratio")?,
        seed_share: params.float("seed_share")?,
        stop: match params.int("stop_size")? {
            0 => (params.float("stop_area")? * scale.px_per_mm * scale.px_per_mm)
                .round()
                .max(1.0) as u64,
            n => n as u64,
        },
        overshoot: params.float("max_overshoot")?,
        level: params.int("highlight_level")? as u8,
        smooth: radius("smooth")?,
        shadow_smooth: radius("shadow_smooth")?,
        highlight_smooth: radius("highlight_smooth")?,
        water_erode: radius("water_erode")?,
        whole_image: params.choice("minima")? == "whole-image",
    };
    let (shadows, minima, highlights) = if params.choice("method")? == "tonal" {
        let t = Tonal {
            sigma: params.length("tone_scale")?.to_px(scale),
            shadow: params.float("shadow_contrast")?,
            highlight: params.float("highlight_contrast")?,
            hold: params.length("hold")?.to_px(scale),
            min_px: params.float("min_area")? * scale.px_per_mm * scale.px_per_mm,
            water_erode: s.water_erode,
        };
        tonal(image, colors, water, &t)
    } else {
        shading(image, colors, water, &s)
    };
    let summary = shadow_shares(colors, water, &shadows);
    let layers = shadows
        .into_iter()
        .map(|(c, mask)| Layer {
            name: format!("shadow-{c}"),
            meta: json!({"role": "shadow", "color": c, "paint": paint_hex(colors, c)}),
            mask,
        })
        .collect();
    Ok(Outputs::from([
        ("shadows", Value::Layers(layers)),
        ("highlights", Value::Mask(highlights)),
        ("minima", Value::Mask(minima)),
        ("summary", Value::Data(summary)),
    ]))
}

/// Per colour with wet pixels (issue 15 item 4): how much of its wet region its shadow block
/// covers, so a shadow that swallows a region's main tone shows.
fn shadow_shares(
    colors: &LabelMap,
    water: &Array2<bool>,
    shadows: &[(usize, Array2<bool>)],
) -> serde_json::Value {
    let n = colors.colors.len();
    let (mut wet, mut shaded) = (vec![0u64; n], vec![0u64; n]);
    let mut shadow_of: Vec<Option<&Array2<bool>>> = vec![None; n];
    for (c, m) in shadows {
        if *c < n {
            shadow_of[*c] = Some(m);
        }
    }
    for ((p, &l), &w) in colors.labels.indexed_iter().zip(water.iter()) {
        let c = l as usize;
        if w && c < n {
            wet[c] += 1;
            if shadow_of[c].is_some_and(|m| m[p]) {
                shaded[c] += 1;
            }
        }
    }
    let regions: Vec<_> = (0..n)
        .filter(|&c| wet[c] > 0)
        .map(|c| {
            json!({
                "color": c,
                "paint": paint_hex(colors, c),
                "wet_pixels": wet[c],
                "shadow_pixels": shaded[c],
                "share": (shaded[c] as f64 / wet[c] as f64 * 1e6).round() / 1e6,
            })
        })
        .collect();
    json!({ "regions": regions })
}

type Shading = (Vec<(usize, Array2<bool>)>, Array2<bool>, Array2<bool>);

/// `mask` split by the colour map: per colour with pixels in it, that colour's part.
fn split_by_colour(mask: &Array2<bool>, colors: &LabelMap) -> Vec<(usize, Array2<bool>)> {
    (0..colors.regions())
        .map(|c| {
            (
                c,
                Array2::from_shape_fn(mask.dim(), |p| mask[p] && colors.labels[p] == c as u32),
            )
        })
        .filter(|(_, m)| m.iter().any(|&b| b))
        .collect()
}

struct Tonal {
    sigma: f64,
    shadow: f64,
    highlight: f64,
    hold: f64,
    min_px: f64,
    water_erode: f64,
}

/// The tonal placement: shadows and highlights where the blurred photo is beyond the paint.
fn tonal(image: &Image, colors: &LabelMap, water: &Array2<bool>, t: &Tonal) -> Shading {
    let light = tone::lightness(image, colors, t.sigma);
    let wet = erode_mask(water, t.water_erode);
    let raw = tone::darker_than_paint(&light, colors, Some(&wet), t.shadow);
    let shadow = tone::holdable(&raw, t.hold, t.min_px);
    let per_colour = split_by_colour(&shadow, colors);
    let bright = tone::where_tone(&light, colors, Some(water), |l, paint| {
        l - paint >= t.highlight.max((100.0 - paint) / 2.0)
    });
    (per_colour, raw, tone::holdable(&bright, t.hold, t.min_px))
}

fn shading(image: &Image, colors: &LabelMap, water: &Array2<bool>, s: &Settings) -> Shading {
    let (h, w) = colors.labels.dim();
    let gray = smoothed_gray(image, s.smooth);

    // shadows
    let mut q30 = superpixels::gray_kmeans(&gray, s.k_shadow);
    if s.shadow_smooth >= 1.0 {
        q30 = superpixels::close(&superpixels::open(&q30, s.shadow_smooth), s.shadow_smooth);
    }
    let wet = erode_mask(water, s.water_erode);
    let keys = if s.whole_image {
        wet.mapv(|b| if b { 0 } else { NONE })
    } else {
        colour_components(&colors.labels, &wet)
    };
    let sp = superpixels::superpixels(&q30, &keys);
    let mut seeds = sp.local_minima();
    if s.seed_share < 1.0 {
        let mut area: std::collections::BTreeMap<u32, u64> = std::collections::BTreeMap::new();
        for (k, &n) in sp.key.iter().zip(&sp.size) {
            *area.entry(*k).or_insert(0) += n as u64;
        }
        for (i, seed) in seeds.iter_mut().enumerate() {
            *seed &= sp.size[i] as f64 <= s.seed_share * area[&sp.key[i]] as f64;
        }
    }
    let selected = if s.whole_image {
        seeds.clone()
    } else {
        let limit = if s.overshoot > 0.0 {
            (s.overshoot * s.stop as f64).ceil() as u64
        } else {
            u64::MAX
        };
        grow_shadows(&sp, &seeds, s.ratio, s.stop, limit)
    };
    let shadow = sp.mask(&selected);
    let minima = sp.mask(&seeds);
    let per_colour = split_by_colour(&shadow, colors);

    // highlights
    let q50 = detail_map(&gray, s.k_detail, s.highlight_smooth);
    let all = Array2::from_elem((h, w), 0u32);
    let sp50 = superpixels::superpixels(&q50, &all);
    let bright: Vec<bool> = sp50
        .local_maxima()
        .into_iter()
        .zip(&sp50.value)
        .map(|(m, &v)| m && v > s.level)
        .collect();
    (per_colour, minima, sp50.mask(&bright))
}

/// Per pixel the number of its 4-connected region of one colour inside `domain`, numbered in
/// raster order, or [`NONE`] outside the domain.
fn colour_components(labels: &Array2<u32>, domain: &Array2<bool>) -> Array2<u32> {
    let keys = Array2::from_shape_fn(labels.dim(), |p| if domain[p] { 0 } else { NONE });
    // superpixels of the label map itself are its 4-connected colour regions
    let as_u8 = labels.mapv(|l| (l % 256) as u8);
    let regions = superpixels::superpixels(&as_u8, &keys);
    // labels >= 256 colours would alias in u8; split again on the full label
    if labels.iter().all(|&l| l < 256) {
        regions.labels
    } else {
        let mut out = regions.labels.clone();
        let mut next = regions.len() as u32;
        let mut seen = std::collections::BTreeMap::new();
        for (p, v) in out.indexed_iter_mut() {
            if *v != NONE {
                let id = *seen.entry((*v, labels[p])).or_insert_with(|| {
                    next += 1;
                    next
                });
                *v = id;
            }
        }
        out
    }
}

/// Steps 3-6 of appendix B.1: the shadow superpixels after growing every minimum.
/// A merge that would take a group past `limit` pixels is refused.
fn grow_shadows(sp: &Superpixels, seeds: &[bool], ratio: f64, stop: u64, limit: u64) -> Vec<bool> {
    let n = sp.len();
    // region brightness: size-weighted mean gray per key
    let mut sums: std::collections::BTreeMap<u32, (f64, f64)> = std::collections::BTreeMap::new();
    for s in 0..n {
        let e = sums.entry(sp.key[s]).or_insert((0.0, 0.0));
        e.0 += sp.value[s] as f64 * sp.size[s] as f64;
        e.1 += sp.size[s] as f64;
    }
    let candidate: Vec<bool> = (0..n)
        .map(|s| {
            let (sum, count) = sums[&sp.key[s]];
            !seeds[s] && (sp.value[s] as f64) < ratio * sum / count
        })
        .collect();
    let mut owner = vec![u32::MAX; n];
    let mut bright: Vec<u8> = Vec::new();
    let mut size: Vec<u64> = Vec::new();
    let mut members: Vec<Vec<u32>> = Vec::new();
    for s in (0..n).filter(|&s| seeds[s]) {
        owner[s] = bright.len() as u32;
        bright.push(sp.value[s]);
        size.push(sp.size[s] as u64);
        members.push(vec![s as u32]);
    }
    let mut heap: BinaryHeap<Reverse<(u32, u32, u32)>> = BinaryHeap::new();
    let weight = |v: u8, b: u8| (v as i32 - b as i32).unsigned_abs();
    let push_frontier =
        |g: usize, heap: &mut BinaryHeap<Reverse<(u32, u32, u32)>>, owner: &[u32], from: &[u32], b: u8| {
            for &m in from {
                for &t in &sp.neighbours[m as usize] {
                    if candidate[t as usize] && owner[t as usize] == u32::MAX {
                        heap.push(Reverse((weight(sp.value[t as usize], b), g as u32, t)));
                    }
                }
            }
        };
    for g in 0..bright.len() {
        if size[g] < stop {
            push_frontier(g, &mut heap, &owner, &members[g], bright[g]);
        }
    }
    while let Some(Reverse((wgt, g, t))) = heap.pop() {
        let (g, t) = (g as usize, t as usize);
        if size[g] >= stop || owner[t] != u32::MAX || wgt != weight(sp.value[t], bright[g]) {
            continue;
        }
        if size[g].saturating_add(sp.size[t] as u64) > limit {
            continue;
        }
        owner[t] = g as u32;
        size[g] += sp.size[t] as u64;
        members[g].push(t as u32);
        if size[g] >= stop {
            continue;
        }
        if sp.value[t] > bright[g] {
            bright[g] = sp.value[t];
            push_frontier(g, &mut heap, &owner, &members[g], bright[g]);
        } else {
            push_frontier(g, &mut heap, &owner, &[t as u32], bright[g]);
        }
    }
    owner.iter().map(|&o| o != u32::MAX).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{arr2, Array3};

    fn settings() -> Settings {
        Settings {
            k_shadow: 30,
            k_detail: 50,
            ratio: 1.1,
            seed_share: 1.0,
            stop: 20,
            overshoot: 0.0,
            level: 220,
            smooth: 0.0,
            shadow_smooth: 0.0,
            highlight_smooth: 0.0,
            water_erode: 0.0,
            whole_image: false,
        }
    }

    #[test]
    fn a_minimum_grows_into_its_closest_candidates_until_the_stop_size() {
        // one region, a 1-px minimum (10) with neighbours 40 (closer) and 90 (farther)
        let m = arr2(&[
            [100u8, 100, 100, 100, 100, 100],
            [100, 90, 90, 40, 40, 100],
            [100, 90, 10, 40, 40, 100],
            [100, 90, 90, 40, 40, 100],
            [100, 100, 100, 100, 100, 100],
        ]);
        let keys = Array2::from_elem(m.dim(), 0u32);
        let sp = superpixels::superpixels(&m, &keys);
        let seeds = sp.local_minima();
        assert_eq!(seeds.iter().filter(|&&b| b).count(), 1);
        // stop at 2 px: the seed takes the 40 plateau (6 px) first and stops
        let got = sp.mask(&grow_shadows(&sp, &seeds, 1.1, 2, u64::MAX));
        assert!(got[[2, 2]] && got[[1, 3]] && !got[[1, 1]]);
        // the region's brightness is 2500 / 30 px = 83.3: with 1.1 the 90 plateau (< 91.7) is
        // a candidate and a large stop lets the shadow take it after the 40 one; 100 never
        let got = sp.mask(&grow_shadows(&sp, &seeds, 1.1, 1000, u64::MAX));
        assert!(got[[1, 1]] && got[[1, 4]] && !got[[0, 0]]);
        // with ratio 1.0 (83.3) the 90 plateau is no candidate
        let got = sp.mask(&grow_shadows(&sp, &seeds, 1.0, 1000, u64::MAX));
        assert!(!got[[1, 1]] && got[[1, 4]]);
        // stop 0: seeds only
        assert_eq!(grow_shadows(&sp, &seeds, 1.1, 0, u64::MAX), seeds);
        // a limit of 4 px: the 6-px 40 plateau would carry the 1-px seed past it, so that
        // merge is refused, and so is the 8-px 90 plateau's
        let got = sp.mask(&grow_shadows(&sp, &seeds, 1.1, 2, 4));
        assert_eq!(got, sp.mask(&seeds));
        // a limit of 7 px lets the 40 plateau in (1 + 6), then the seed has reached its stop
        let got = sp.mask(&grow_shadows(&sp, &seeds, 1.1, 2, 7));
        assert!(got[[1, 3]] && !got[[1, 1]]);
        // with a large stop and a limit of 7, the 90 plateau (8 px more) is refused
        let got = sp.mask(&grow_shadows(&sp, &seeds, 1.1, 1000, 7));
        assert!(got[[1, 4]] && !got[[1, 1]]);
    }

    /// One gray colour region over the whole `n` x `n` sheet, all of it in the wet area.
    fn one_wet_region(n: usize) -> (LabelMap, Array2<bool>) {
        let colors = LabelMap {
            labels: Array2::zeros((n, n)),
            colors: vec![[128, 128, 128]],
            names: vec![],
        };
        (colors, Array2::from_elem((n, n), true))
    }

    fn image_from_gray(g: &Array2<u8>) -> Image {
        Image {
            rgb: Array3::from_shape_fn((g.dim().0, g.dim().1, 3), |(y, x, _)| g[[y, x]] as f32 / 255.0),
            alpha: None,
        }
    }

    #[test]
    fn shadows_stay_in_their_colour_and_the_wet_area_and_highlights_are_bright_maxima() {
        // two colour halves, each a horizontal ramp with a dark dip and a bright bump
        let (h, w) = (24, 48);
        let g = Array2::from_shape_fn((h, w), |(y, x)| {
            let local = x % 24;
            let mut v = 120 + 2 * local as i32;
            if (8..11).contains(&local) && (9..12).contains(&y) {
                v = 30;
            }
            if (16..19).contains(&local) && (4..7).contains(&y) {
                v = 250;
            }
            v as u8
        });
        let colors = LabelMap {
            labels: Array2::from_shape_fn((h, w), |(_, x)| (x >= 24) as u32),
            colors: vec![[200, 180, 150], [120, 140, 200]],
            names: vec![],
        };
        let water = Array2::from_shape_fn((h, w), |(y, _)| y < 20);
        let (shadows, minima, highlights) = shading(&image_from_gray(&g), &colors, &water, &settings());
        assert_eq!(shadows.len(), 2);
        for (c, m) in &shadows {
            for ((y, x), &b) in m.indexed_iter() {
                if b {
                    assert_eq!(colors.labels[[y, x]], *c as u32);
                    assert!(water[[y, x]]);
                }
            }
            // the dip is in the shadow
            let x0 = 24 * c;
            assert!(m[[10, x0 + 9]], "colour {c}");
        }
        assert!(minima[[10, 9]] && minima[[10, 33]]);
        assert!(highlights[[5, 17]] && highlights[[5, 41]]);
        assert_eq!(highlights.iter().filter(|&&b| b).count(), 18);
        // whole-image minima: no growth, only the minima
        let mut s = settings();
        s.whole_image = true;
        let (whole, _, _) = shading(&image_from_gray(&g), &colors, &water, &s);
        let count = |l: &Vec<(usize, Array2<bool>)>| {
            l.iter()
                .map(|(_, m)| m.iter().filter(|&&b| b).count())
                .sum::<usize>()
        };
        assert!(count(&whole) <= count(&shadows));
        // the summary: per colour, its wet pixels (24 x 20) and what its shadow covers
        let summary = shadow_shares(&colors, &water, &shadows);
        let regions = summary["regions"].as_array().unwrap();
        assert_eq!(regions.len(), 2);
        for (r, (c, m)) in regions.iter().zip(&shadows) {
            let covered = m.iter().filter(|&&b| b).count() as u64;
            assert_eq!(r["color"], *c as u64);
            assert_eq!(r["wet_pixels"], 24 * 20);
            assert_eq!(r["shadow_pixels"], covered);
            assert!(covered > 0);
            let share = r["share"].as_f64().unwrap();
            assert!((share - covered as f64 / 480.0).abs() < 1e-6);
        }
        // a colour with no wet pixel is not listed
        let dry = Array2::from_shape_fn((h, w), |(_, x)| x < 24);
        assert_eq!(
            shadow_shares(&colors, &dry, &[])["regions"]
                .as_array()
                .unwrap()
                .len(),
            1
        );
    }

    #[test]
    fn a_minimum_covering_most_of_its_region_is_no_shadow() {
        // a region that is mostly one dark plateau with a small bright patch
        let g = Array2::from_shape_fn((10, 10), |(y, x)| if y < 2 && x < 2 { 200u8 } else { 100 });
        let (colors, water) = one_wet_region(10);
        let (all, _, _) = shading(&image_from_gray(&g), &colors, &water, &settings());
        assert_eq!(all.len(), 1);
        let mut s = settings();
        s.seed_share = 0.25;
        let (none, _, _) = shading(&image_from_gray(&g), &colors, &water, &s);
        assert!(none.is_empty());
    }

    #[test]
    fn a_uniform_region_has_no_shadow() {
        let g = Array2::from_elem((10, 10), 128u8);
        let (colors, water) = one_wet_region(10);
        let (shadows, _, highlights) = shading(&image_from_gray(&g), &colors, &water, &settings());
        assert!(shadows.is_empty());
        assert!(highlights.iter().all(|&b| !b));
    }

    fn tonal_settings() -> Tonal {
        Tonal {
            sigma: 2.0,
            shadow: 10.0,
            highlight: 15.0,
            hold: 1.0,
            min_px: 12.0,
            water_erode: 0.0,
        }
    }

    #[test]
    fn a_tonal_shadow_follows_a_dark_area_and_not_its_grain_nor_its_neighbours_edge() {
        // one wet colour (gray 128, L* ~54); its left part darker (gray 90), a checker of
        // +-30 grain on the right half, and a black colour region beside it at the bottom
        let (h, w) = (40, 60);
        let g = Array2::from_shape_fn((h, w), |(y, x)| {
            if y >= 30 {
                0u8
            } else if x < 20 {
                90
            } else if x >= 30 {
                if (x + y) % 2 == 0 {
                    158
                } else {
                    98
                }
            } else {
                128
            }
        });
        let colors = LabelMap {
            labels: Array2::from_shape_fn((h, w), |(y, _)| u32::from(y >= 30)),
            colors: vec![[128, 128, 128], [0, 0, 0]],
            names: vec![],
        };
        let water = Array2::from_elem((h, w), true);
        let (shadows, _, highlights) = tonal(&image_from_gray(&g), &colors, &water, &tonal_settings());
        assert_eq!(shadows.len(), 1, "only the gray colour has a shadow");
        let (c, m) = &shadows[0];
        assert_eq!(*c, 0);
        assert!(m[[10, 5]] && m[[10, 15]], "the dark area is shaded");
        assert!(!m[[10, 45]], "grain averages to the paint: no shadow");
        assert!(!m[[27, 45]], "no halo of the black region below along the border");
        assert!(
            !highlights.iter().any(|&b| b),
            "nothing is nearer the paper than the paint"
        );
    }
}

//! `blocks`: the whole set of woodblocks of a watercolor print and their printing order
//! (thesis 3.2.3 "Dry Woodblocks", "Wet Woodblocks", "Detail Woodblocks", 3.3, figure 3.16).
//!
//! The blocks, in printing order (`order` 1, 2, ...):
//! 1. `masking`: the inverse of the water map plus the edges (where masking fluid goes, so
//!    the dry area and the edge lines stay white while the paper is wet);
//! 2. `wet`: one per colour, the `wet` input (the `dilate` kind's overlapping blocks; unwired:
//!    the colour region ∩ water map) minus the `highlights`, brightest paint first (the last
//!    colour printed dominates, the thesis always went from brightest to darkest);
//! 3. `shadow`: one per colour, the `shadows` input within the wet area, brightest first,
//!    printed wet with a darker paint so it blends by diffusion;
//! 4. `dry`: one per colour, the colour region ∩ the dry area, brightest first;
//! 5. `detail`: one per colour, the `details` input, brightest first, printed dry with a darker
//!    paint once everything has dried.
//!
//! Small washes (ours, issue 30; `min_wet_piece` 0 is the thesis): a piece of one colour in
//! the wet area (8-connected) smaller than `min_wet_piece` (12 mm²) is printed dry, as the
//! dry area is: masked while the paper is wet, then its colour printed crisp. A wet spot that
//! small is gone once the water spreads it (the eyes and mouth of a wet face, a window in a
//! wet wall), so it is taken out of the water map before anything else.
//!
//! Unprinted regions (the `unprinted` input, from `water-map`'s list of regions that stay
//! paper): they are dry whatever the water map says, under the masking block, and no colour,
//! shadow or detail block prints there, so the paper stays white (the thesis' flower and
//! bird prints, figures 3.16-3.17). With `cuttable` they are one more label of the joint
//! partition, made cuttable with the rest, so the blocks around them still meet the rule.
//!
//! Paints: a colour block prints its palette colour; shadow and detail blocks print it
//! darkened, Lab L* lowered by `shadow_darken` (20) and `detail_darken` (30), a and b kept
//! (CIE Lab D65, [`crate::color`]), clamped to the sRGB gamut.
//!
//! Sharing (the thesis' future work, figure 5.1; figure 3.16 carved several colours in one
//! block): within one role, a block joins an earlier block of the same role when its mask
//! is at least `share_distance` (5 mm; 0 = never share) away from every mask of that block,
//! and from every mask printed between them in that role, so moving it earlier changes no
//! overlap and no order in which paints meet. Each part is inked with its own paint.
//!
//! Outputs: `blocks`, one layer per wood block (the cut pattern: the union of its parts),
//! named `<order>-<role>[-<hex>...]`, meta `{"role", "wet", "order", "paint" (the first
//! paint, or "masking fluid"), "paints": [{"paint", "color", "base", "lightness", "ink"}],
//! "pixels"}`; and `inks`, one layer per paint on a block, named `<order>-<role>-<hex>`,
//! meta `{"role", "wet", "order", "paint", "color", "base", "lightness", "block"}`, which
//! tells the printer (and `preview`) which part of a shared block takes which paint (the
//! masking block is there too, as one ink of paint "masking fluid").

use ndarray::Array2;
use serde_json::json;

use crate::api::*;
use crate::color;
use crate::kinds::dilate::{check_size, optional_mask};
use crate::raster::{self, squared_edt, Ties, NO_FEATURE};
use crate::wood::{
    add_strokes, clean_mask, clean_mask_with, clean_partition, thicken, trim_mask, Slits, WoodRule,
};

pub const KIND: NodeKind = NodeKind {
    name: "blocks",
    version: 6,
    doc: "the woodblock set: masking, wet colour, shadow, dry colour and detail blocks with paints and order",
    inputs: &[
        PortSpec::new("water", PortType::Mask, "the water map, true where wet"),
        PortSpec::new(
            "colors",
            PortType::Labels,
            "the colour map (palette index per pixel)",
        ),
        PortSpec::optional(
            "palette",
            PortType::Data,
            "the palette JSON; its hex codes name the paints (unwired: the colour map's colours)",
        ),
        PortSpec::optional("edges", PortType::Mask, "edges added to the masking block"),
        PortSpec::optional(
            "wet",
            PortType::Layers,
            "the wet colour blocks of `dilate` (meta color)",
        ),
        PortSpec::optional(
            "highlights",
            PortType::Mask,
            "highlights cut out of the wet colour blocks",
        ),
        PortSpec::optional(
            "shadows",
            PortType::Layers,
            "the shadow blocks of `shading` (meta color)",
        ),
        PortSpec::optional(
            "details",
            PortType::Layers,
            "the detail blocks of `details` (meta color)",
        ),
        PortSpec::optional(
            "unprinted",
            PortType::Mask,
            "where the paper stays white (water-map's unprinted regions): no block prints there",
        ),
    ],
    outputs: &[
        PortSpec::new(
            "blocks",
            PortType::Layers,
            "one layer per wood block, in printing order",
        ),
        PortSpec::new(
            "inks",
            PortType::Layers,
            "one layer per paint on a block: the part it inks",
        ),
    ],
    params: &[
        ParamSpec {
            name: "min_wet_piece",
            ty: ParamType::Float { min: 0.0, max: 1.0e6 },
            default: Default::Float(12.0),
            unit: "mm²",
            doc: "a piece of one colour in the wet area smaller than this is printed dry (ours; 0 = as the water map says, the thesis)",
        },
        ParamSpec {
            name: "share_distance",
            ty: ParamType::Length {
                min: 0.0,
                max: 1000.0,
            },
            default: Default::Length(Length::mm(5.0)),
            unit: "mm",
            doc: "colours of one role at least this far apart share a wood block; 0 = one block per colour",
        },
        ParamSpec {
            name: "shadow_darken",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(20.0),
            unit: "L*",
            doc: "how much darker (CIE L*) the shadow paint is than its colour",
        },
        ParamSpec {
            name: "detail_darken",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(30.0),
            unit: "L*",
            doc: "how much darker (CIE L*) the detail paint is than its colour",
        },
        ParamSpec {
            name: "mask_edges",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "whether the edges go on the masking block (off: the figure 3.7b ablation)",
        },
        ParamSpec {
            name: "use_highlights",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "whether the highlights are cut out of the wet colour blocks",
        },
        ParamSpec {
            name: "use_shadows",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "whether the shadow blocks are printed (off: the figure 3.7c ablation)",
        },
        ParamSpec {
            name: "use_details",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "whether the detail blocks are printed (figure 3.8)",
        },
        ParamSpec {
            name: "cuttable",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "make every block meet the wood rule at the print scale (thin relief, narrow slits and specks go to the colour around them; off: the thesis' blocks as analysed)",
        },
        ParamSpec {
            name: "min_relief",
            ty: ParamType::Length { min: 0.0, max: 10.0 },
            default: Default::Length(Length::mm(0.7)),
            unit: "mm",
            doc: "narrowest raised wood after spot compensation (thesis 3.6.2: plywood broke under 0.7 mm)",
        },
        ParamSpec {
            name: "min_slit",
            ty: ParamType::Length { min: 0.0, max: 10.0 },
            default: Default::Length(Length::mm(0.7)),
            unit: "mm",
            doc: "narrowest carved slit after spot compensation",
        },
        ParamSpec {
            name: "spot_compensation",
            ty: ParamType::Length { min: 0.0, max: 1.0 },
            default: Default::Length(Length::mm(0.05)),
            unit: "mm",
            doc: "the laser-export spot compensation the blocks will be cut with (raised wood widened, slits narrowed by twice it)",
        },
        ParamSpec {
            name: "min_piece",
            ty: ParamType::Float { min: 0.0, max: 1000.0 },
            default: Default::Float(1.0),
            unit: "mm²",
            doc: "pieces of raised wood smaller than this area on the print go to the colour around them",
        },
    ],
    run,
};

/// One paint application before blocks are grouped.
#[derive(Clone, Debug)]
struct Part {
    role: &'static str,
    color: Option<usize>,
    /// Palette colour.
    base: [u8; 3],
    paint: [u8; 3],
    lightness: f64,
    mask: Array2<bool>,
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let water = inputs.mask("water")?;
    let colors = inputs.labels("colors")?;
    let (h, w) = colors.labels.dim();
    check_size("water map", water.dim(), (h, w))?;
    let unprinted = optional_mask(inputs, "unprinted", "unprinted", (h, w))?.filter(|u| u.iter().any(|&b| b));
    // unprinted paper is dry (masked) whatever the water map says
    let dried;
    let water = match unprinted {
        Some(u) => {
            dried = Array2::from_shape_fn((h, w), |q| water[q] && !u[q]);
            &dried
        }
        None => water,
    };
    let scale = ctx.scale_for(w, h);
    let min_wet = params.float("min_wet_piece")? * scale.px_per_mm * scale.px_per_mm;
    let small_dried;
    let water = if min_wet > 1.0 {
        small_dried = dry_small_washes(water, &colors.labels, min_wet);
        &small_dried
    } else {
        water
    };
    let palette = match inputs.get("palette") {
        Some(_) => palette_colors(inputs.data("palette")?, colors.regions())?,
        None => colors.colors.clone(),
    };
    let layers_input = |port: &str, on: bool| -> Result<Vec<(usize, &Array2<bool>)>, NodeError> {
        if !on || inputs.get(port).is_none() {
            return Ok(Vec::new());
        }
        inputs
            .layers(port)?
            .iter()
            .map(|l| {
                let c = l.meta.get("color").and_then(|c| c.as_u64()).ok_or_else(|| {
                    NodeError::new(format!(
                        "input {port:?}: layer {:?} has no colour index in its meta",
                        l.name
                    ))
                })? as usize;
                if c >= palette.len() {
                    return Err(NodeError::new(format!(
                        "input {port:?}: layer {:?} has colour {c} but the palette has {}",
                        l.name,
                        palette.len()
                    )));
                }
                check_size(&format!("layer {:?} of {port:?}", l.name), l.mask.dim(), (h, w))?;
                Ok((c, &l.mask))
            })
            .collect()
    };
    let edges = if params.bool("mask_edges")? {
        optional_mask(inputs, "edges", "edges", (h, w))?
    } else {
        None
    };
    let highlights = if params.bool("use_highlights")? {
        optional_mask(inputs, "highlights", "highlights", (h, w))?
    } else {
        None
    };
    let wet = layers_input("wet", true)?;
    let wet = if inputs.get("wet").is_some() {
        Some(wet)
    } else {
        None
    };
    let shadows = layers_input("shadows", params.bool("use_shadows")?)?;
    let details = layers_input("details", params.bool("use_details")?)?;
    let darken = (params.float("shadow_darken")?, params.float("detail_darken")?);
    let rule = if params.bool("cuttable")? {
        let mm = |name: &str| -> Result<f64, NodeError> {
            Ok(params.length(name)?.to_px(scale) / scale.px_per_mm)
        };
        Some(WoodRule::at_scale(
            scale.px_per_mm,
            mm("min_relief")?,
            mm("min_slit")?,
            mm("spot_compensation")?,
            params.float("min_piece")?,
        ))
    } else {
        None
    };
    let parts = match &rule {
        None => parts(
            water, colors, &palette, edges, wet, highlights, &shadows, &details, darken, unprinted,
        ),
        Some(rule) => cuttable_set(
            water,
            colors,
            &palette,
            edges,
            wet,
            highlights,
            &shadows,
            &details,
            darken,
            unprinted,
            rule,
            ctx.progress.part(0.0, 0.95),
        ),
    };
    let d = params.length("share_distance")?.to_px(scale);
    let groups = share(&parts, d);
    let (blocks, inks) = layers(&parts, &groups);
    Ok(Outputs::from([
        ("blocks", Value::Layers(blocks)),
        ("inks", Value::Layers(inks)),
    ]))
}

/// `water` without its pieces of one colour (8-connected, within the water) of fewer than
/// `min_px` pixels.
fn dry_small_washes(water: &Array2<bool>, labels: &Array2<u32>, min_px: f64) -> Array2<bool> {
    let mut out = Array2::from_elem(water.dim(), false);
    let mut colours: Vec<u32> = labels.iter().copied().collect();
    colours.sort_unstable();
    colours.dedup();
    for c in colours {
        let wet_c = Array2::from_shape_fn(water.dim(), |p| water[p] && labels[p] == c);
        out.zip_mut_with(&crate::tone::drop_small(&wet_c, min_px), |o, &k| *o |= k);
    }
    out
}

/// The parts of [`parts`], cuttable: the partition into (colour, wet or dry) and unprinted
/// first (it fixes the water map, the dry blocks, the unprinted paper and the masking
/// block's dry part), edge and detail lines
/// drawn with the rule's square brush so they are wide enough to cut, then every part
/// cleaned ([`cuttable_parts`]).
#[allow(clippy::too_many_arguments)]
fn cuttable_set(
    water: &Array2<bool>,
    colors: &LabelMap,
    palette: &[[u8; 3]],
    edges: Option<&Array2<bool>>,
    wet: Option<Vec<(usize, &Array2<bool>)>>,
    highlights: Option<&Array2<bool>>,
    shadows: &[(usize, &Array2<bool>)],
    details: &[(usize, &Array2<bool>)],
    darken: (f64, f64),
    unprinted: Option<&Array2<bool>>,
    rule: &WoodRule,
    progress: Progress,
) -> Vec<Part> {
    let (water, colors, unprinted) = cuttable_partition(water, colors, unprinted, rule);
    // progress: the partition to a half, the parts to 0.55, then the parts cleaned
    progress.report(0.5);
    // strokes over the dry area give way to it (it is masked already)
    let edges = edges.map(|e| add_strokes(&water.mapv(|w| !w), &thicken(e, rule.relief), rule));
    let details: Vec<(usize, Array2<bool>)> = details
        .iter()
        .map(|&(c, m)| (c, thicken(m, rule.relief)))
        .collect();
    let details: Vec<(usize, &Array2<bool>)> = details.iter().map(|(c, m)| (*c, m)).collect();
    let ps = parts(
        &water,
        &colors,
        palette,
        edges.as_ref(),
        wet,
        highlights,
        shadows,
        &details,
        darken,
        unprinted.as_ref(),
    );
    progress.report(0.55);
    cuttable_parts(ps, &water, rule, progress.part(0.55, 1.0))
}

/// The water map, colour map and unprinted paper made cuttable together: their joint
/// partition into (colour, wet or dry) labels plus one unprinted label (`2k`, dry), every
/// label at least the rule's square wide and no speck, each removed pixel given to the label
/// around it. A pixel that ends up unprinted keeps its colour (nothing prints it).
fn cuttable_partition(
    water: &Array2<bool>,
    colors: &LabelMap,
    unprinted: Option<&Array2<bool>>,
    rule: &WoodRule,
) -> (Array2<bool>, LabelMap, Option<Array2<bool>>) {
    let k = colors.regions().max(1) as u32;
    let paper = 2 * k;
    let mut joint = Array2::from_shape_fn(water.dim(), |p| {
        if unprinted.is_some_and(|u| u[p]) {
            paper
        } else {
            colors.labels[p] * 2 + u32::from(water[p])
        }
    });
    let count = 2 * k as usize + usize::from(unprinted.is_some());
    clean_partition(&mut joint, count, rule);
    let water = joint.mapv(|j| j != paper && j % 2 == 1);
    let labels = Array2::from_shape_fn(water.dim(), |p| {
        let j = joint[p];
        if j == paper {
            colors.labels[p]
        } else {
            j / 2
        }
    });
    let unprinted = unprinted.map(|_| joint.mapv(|j| j == paper));
    let colors = LabelMap {
        labels,
        ..colors.clone()
    };
    (water, colors, unprinted)
}

/// The parts made cuttable one by one. Wet pixels a wet part loses and no other wet part prints go to the
/// nearest wet part, so the wet area keeps its paint; then that part is cleaned again.
fn cuttable_parts(
    mut parts: Vec<Part>,
    water: &Array2<bool>,
    rule: &WoodRule,
    progress: Progress,
) -> Vec<Part> {
    use rayon::prelude::*;
    let union = |parts: &[Part]| {
        let mut u = Array2::from_elem(water.dim(), false);
        for p in parts.iter().filter(|p| p.role == "wet") {
            u.zip_mut_with(&p.mask, |a, &b| *a |= b);
        }
        u
    };
    let painted = union(&parts);
    let (done, total) = (std::sync::atomic::AtomicUsize::new(0), parts.len());
    parts.par_iter_mut().for_each(|p| {
        // a dry part is a label of the cleaned partition, cuttable as it is: the trim is a
        // safeguard that adds nothing (the pixels around belong to other colours)
        // shadow and detail blocks add darker paint over the rest: a narrow gap in one is
        // widened, not filled
        p.mask = match p.role {
            "dry" => trim_mask(&p.mask, rule),
            "shadow" | "detail" => clean_mask_with(&p.mask, rule, Slits::Widen),
            _ => clean_mask(&p.mask, rule),
        };
        let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        progress.part(0.0, 0.8).steps(n, total);
    });
    let now = union(&parts);
    let lost = Array2::from_shape_fn(water.dim(), |q| painted[q] && !now[q]);
    if lost.iter().any(|&b| b) {
        // the wet part nearest each lost pixel, by the wet parts' own pixels
        let wet: Vec<usize> = (0..parts.len()).filter(|&i| parts[i].role == "wet").collect();
        let mut owner = Array2::from_elem(water.dim(), u32::MAX);
        for &i in wet.iter().rev() {
            owner.zip_mut_with(&parts[i].mask, |o, &b| {
                if b {
                    *o = i as u32
                }
            });
        }
        let nearest = raster::nearest_feature(&owner.mapv(|o| o != u32::MAX), Ties::Right);
        let flat = owner.as_slice().expect("a new array is in standard layout");
        let mut touched = std::collections::BTreeSet::new();
        for (q, &l) in lost.indexed_iter() {
            let f = nearest[q];
            if l && f != u32::MAX {
                let i = flat[f as usize] as usize;
                parts[i].mask[q] = true;
                touched.insert(i);
            }
        }
        parts
            .par_iter_mut()
            .enumerate()
            .filter(|(i, _)| touched.contains(i))
            .for_each(|(_, p)| p.mask = clean_mask(&p.mask, rule));
    }
    parts.retain(|p| p.mask.iter().any(|&b| b));
    parts
}

/// The palette's colours from its JSON (`colors[i].hex` or `.rgb`).
fn palette_colors(data: &serde_json::Value, regions: usize) -> Result<Vec<[u8; 3]>, NodeError> {
    let list = data
        .get("colors")
        .and_then(|c| c.as_array())
        .ok_or_else(|| NodeError::new("input \"palette\" has no \"colors\" list"))?;
    let out = list
        .iter()
        .enumerate()
        .map(|(i, c)| {
            c.get("hex")
                .and_then(|h| h.as_str())
                .and_then(color::parse_hex)
                .ok_or_else(|| NodeError::new(format!("input \"palette\": colour {i} has no \"hex\" code")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    if out.len() != regions {
        return Err(NodeError::new(format!(
            "the palette has {} colours but the colour map has {regions}",
            out.len()
        )));
    }
    Ok(out)
}

/// A paint `amount` L* darker than `rgb`, a* and b* kept.
pub fn darker(rgb: [u8; 3], amount: f64) -> [u8; 3] {
    let [l, a, b] = color::srgb8_to_lab(rgb);
    if amount <= 0.0 {
        return rgb;
    }
    color::lab_to_srgb8([(l - amount).max(0.0), a, b])
}

fn lightness(rgb: [u8; 3]) -> f64 {
    color::srgb8_to_lab(rgb)[0]
}

#[allow(clippy::too_many_arguments)]
fn parts(
    water: &Array2<bool>,
    colors: &LabelMap,
    palette: &[[u8; 3]],
    edges: Option<&Array2<bool>>,
    wet: Option<Vec<(usize, &Array2<bool>)>>,
    highlights: Option<&Array2<bool>>,
    shadows: &[(usize, &Array2<bool>)],
    details: &[(usize, &Array2<bool>)],
    (shadow_darken, detail_darken): (f64, f64),
    unprinted: Option<&Array2<bool>>,
) -> Vec<Part> {
    let dim = water.dim();
    let paper = |p: (usize, usize)| unprinted.is_some_and(|u| u[p]);
    let mut out = Vec::new();
    let masking = Array2::from_shape_fn(dim, |p| !water[p] || edges.is_some_and(|e| e[p]));
    if masking.iter().any(|&b| b) {
        out.push(Part {
            role: "masking",
            color: None,
            base: [255, 255, 255],
            paint: [255, 255, 255],
            lightness: 100.0,
            mask: masking,
        });
    }
    let region = |c: usize| colors.labels.mapv(|l| l == c as u32);
    let colour_part = |role: &'static str, c: usize, mask: Array2<bool>, darken: f64| {
        let paint = darker(palette[c], darken);
        Part {
            role,
            color: Some(c),
            base: palette[c],
            paint,
            lightness: lightness(paint),
            mask,
        }
    };
    let mut group: Vec<Part> = Vec::new();
    let wet: Vec<(usize, Array2<bool>)> = match wet {
        Some(list) => list.into_iter().map(|(c, m)| (c, m.clone())).collect(),
        None => (0..palette.len()).map(|c| (c, region(c))).collect(),
    };
    for (c, mut m) in wet {
        m.zip_mut_with(water, |b, &w| *b &= w);
        if let Some(hl) = highlights {
            m.zip_mut_with(hl, |b, &h| *b &= !h);
        }
        group.push(colour_part("wet", c, m, 0.0));
    }
    push_sorted(&mut out, &mut group);
    for &(c, m) in shadows {
        let m = Array2::from_shape_fn(dim, |p| m[p] && water[p]);
        group.push(colour_part("shadow", c, m, shadow_darken));
    }
    push_sorted(&mut out, &mut group);
    for c in 0..palette.len() {
        let m = Array2::from_shape_fn(dim, |p| colors.labels[p] == c as u32 && !water[p] && !paper(p));
        group.push(colour_part("dry", c, m, 0.0));
    }
    push_sorted(&mut out, &mut group);
    for &(c, m) in details {
        let m = Array2::from_shape_fn(dim, |p| m[p] && !paper(p));
        group.push(colour_part("detail", c, m, detail_darken));
    }
    push_sorted(&mut out, &mut group);
    out
}

/// Moves the non-empty parts of `group` to `out`, brightest paint first (ties: colour order),
/// merging parts of one colour.
fn push_sorted(out: &mut Vec<Part>, group: &mut Vec<Part>) {
    let mut list: Vec<Part> = Vec::new();
    for p in group.drain(..) {
        if let Some(q) = list.iter_mut().find(|q| q.color == p.color) {
            q.mask.zip_mut_with(&p.mask, |a, &b| *a |= b);
        } else {
            list.push(p);
        }
    }
    list.retain(|p| p.mask.iter().any(|&b| b));
    list.sort_by(|a, b| b.lightness.total_cmp(&a.lightness).then(a.color.cmp(&b.color)));
    out.extend(list);
}

/// Whether every true pixel of `b` is at least `d` px from every true pixel of `a`, given
/// the squared distance transform of `a`.
fn far(edt_a: &Array2<u64>, b: &Array2<bool>, d: f64) -> bool {
    let d2 = d * d;
    edt_a
        .iter()
        .zip(b.iter())
        .all(|(&e, &bb)| !bb || e == NO_FEATURE || e as f64 >= d2)
}

/// The wood blocks as lists of part indices, in printing order (see the module docs).
fn share(parts: &[Part], d: f64) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let edts: Vec<Option<Array2<u64>>> = parts
        .iter()
        .map(|p| (d > 0.0 && p.role != "masking").then(|| squared_edt(&p.mask)))
        .collect();
    for (i, p) in parts.iter().enumerate() {
        let mut joined = false;
        if d > 0.0 && p.role != "masking" {
            // the earliest block of this role that i may join: far from it and from every
            // later block of the role
            let same: Vec<usize> = (0..groups.len())
                .filter(|&g| parts[groups[g][0]].role == p.role)
                .collect();
            for (k, &g) in same.iter().enumerate() {
                let ok = same[k..]
                    .iter()
                    .flat_map(|&g2| groups[g2].iter())
                    .all(|&j| far(edts[j].as_ref().expect("computed"), &p.mask, d));
                if ok {
                    groups[g].push(i);
                    joined = true;
                    break;
                }
            }
        }
        if !joined {
            groups.push(vec![i]);
        }
    }
    groups
}

fn hex_code(rgb: [u8; 3]) -> String {
    color::to_hex(rgb)
}

fn layers(parts: &[Part], groups: &[Vec<usize>]) -> (Vec<Layer>, Vec<Layer>) {
    let mut blocks = Vec::new();
    let mut inks = Vec::new();
    let mut used = std::collections::BTreeSet::new();
    for (n, g) in groups.iter().enumerate() {
        let order = n + 1;
        let first = &parts[g[0]];
        let wet = matches!(first.role, "wet" | "shadow");
        let mut name = format!("{order:02}-{}", first.role);
        let mut mask = Array2::from_elem(first.mask.dim(), false);
        let mut paints = Vec::new();
        for &i in g {
            let p = &parts[i];
            mask.zip_mut_with(&p.mask, |a, &b| *a |= b);
            if p.role == "masking" {
                inks.push(Layer {
                    name: name.clone(),
                    mask: p.mask.clone(),
                    meta: json!({"role": "masking", "wet": false, "order": order, "paint": "masking fluid", "block": name.clone()}),
                });
                continue;
            }
            let hex = hex_code(p.paint);
            let mut ink = format!("{order:02}-{}-{}", p.role, &hex[1..]);
            if !used.insert(ink.clone()) {
                ink = format!("{ink}-c{}", p.color.unwrap_or(0));
                used.insert(ink.clone());
            }
            name.push('-');
            name.push_str(&hex[1..]);
            paints.push(json!({
                "paint": hex,
                "color": p.color,
                "base": hex_code(p.base),
                "lightness": (p.lightness * 100.0).round() / 100.0,
                "ink": ink,
            }));
            inks.push(Layer {
                name: ink,
                mask: p.mask.clone(),
                meta: json!({
                    "role": p.role,
                    "wet": wet,
                    "order": order,
                    "paint": hex,
                    "color": p.color,
                    "base": hex_code(p.base),
                    "lightness": (p.lightness * 100.0).round() / 100.0,
                    "block": name.clone(),
                }),
            });
        }
        let block_name = name.clone();
        // the ink layers were named before the block name was complete
        for ink in inks.iter_mut().filter(|l| l.meta["order"] == order) {
            ink.meta["block"] = json!(block_name);
        }
        let pixels = mask.iter().filter(|&&b| b).count();
        let paint = if first.role == "masking" {
            json!("masking fluid")
        } else {
            paints[0]["paint"].clone()
        };
        blocks.push(Layer {
            name: block_name,
            mask,
            meta: json!({
                "role": first.role,
                "wet": wet,
                "order": order,
                "paint": paint,
                "paints": paints,
                "pixels": pixels,
            }),
        });
    }
    (blocks, inks)
}

#[cfg(test)]
mod tests;

//! `tactile-check`: measures a finished tactile sheet against the BANA-derived rules the thesis
//! draws with (sec 4.3.4, 4.3.6, 4.5): the thinnest raised line, the smallest gap between
//! distinct elements and the spacing of texture lines, each with its worst place in mm.
//!
//! **Where the limits come from.** The thesis cites the BANA *Guidelines and Standards for
//! Tactile Graphics* (2010) [315] without quoting its numbers; the numbers are the ones it
//! says it followed. `min_line` 0.5 mm: the texture line thickness, the thinnest line the
//! thesis draws ("We set the texture line thickness at 0.5 mm", sec 4.5). `min_gap` 3 mm:
//! "enforce a 3 mm wide gap between each part ... following BANA guidelines" (sec 4.3.6, and
//! "3 mm wide gaps between different object parts", sec 4.5). Texture spacing 2-3 mm: "We
//! follow recommendations from the BANA guidelines [315] of 2 mm to 3 mm gaps between
//! elements to be distinguishable by hand" (sec 4.3.4, for the cross-section lines). The BANA
//! section numbers the thesis names (3.6.2, 7.1.1.5, 10.1.4 on multiple views, 6.11 on the
//! top-to-bottom layout) are about views, not sizes, and are not checked here.
//!
//! **How it measures.** Everything on the output raster, at the print scale from the
//! recipe's `[print]` (the px/mm `laser-export` maps the sheet with); the sheet is the
//! `sheet` mask, or the union of `layers` when only they are connected. Distances are between
//! pixel centres, so a straight line `n` px across is `n` px wide and `n` white pixels
//! between two regions are a gap of `n` px; slanted shapes are measured to within a pixel.
//! - *Line width*: the exact EDT of the background gives every raised pixel its distance `a`
//!   to the nearest background pixel and that pixel's direction (the line's normal). Ridge
//!   (skeleton) pixels are local maxima of `a` along the neighbour direction closest to the
//!   normal; a ridge pixel's width is `a(p) + max(a(p ± d)) + |d·n| - 1` (exact for straight
//!   lines on the pixel grid, both central pixels of an even width included). Each ridge
//!   pixel's disc of that width is spread over the pixels it covers (the *local thickness*:
//!   the widest disc that fits in the shape and covers a pixel), so the corners and ends of a
//!   line take the line's width. Ends are ignored: a ridge pixel within its own width plus
//!   2 px of a pixel at least half a pixel wider is the tapering tip of something wider (a
//!   rounded end, also of a slanted line, which the grid draws about 0.4 px narrower than a
//!   straight one; a corner of about 30 degrees or more) and does not count. The thinnest line is the least width over the
//!   ridge pixels that count; widths of `wide_cap` and more are areas and reported as such.
//! - *Gaps*: the distinct elements are the parts (layers grouped by `meta.part`), the layers,
//!   or the connected parts (8-connected) of the sheet. A nearest-element transform gives every
//!   pixel its nearest raised pixel; where two neighbouring pixels' nearest pixels belong to
//!   different elements, the two are a candidate closest pair (the closest pair of any two
//!   elements always shows up so). A gap is their centre distance minus one pixel (the white
//!   pixels between them); overlapping or touching elements have gap 0.
//! - *Texture spacing*: in each layer with `meta.role = "texture"`, from every ridge pixel of
//!   a line (crossings excluded: ridge widths above 1.25 times the layer's median, and ridge
//!   pixels whose neighbourhood's directions to the background disagree, beside a crossing or
//!   at a round end, where the march would cut across the other family at a slant) the line's
//!   own centre and the centre of the next line along the normal, both ways, are found by
//!   marching in quarter-pixel steps (up to twice `texture_spacing_max`); the centre distance
//!   is one sample. Components no longer than twice their width are dots: their sample is
//!   the distance to the nearest other dot's centroid. Each sample also has its *gap*, the
//!   paper between the two edge to edge (along the normal from this line's far edge to the
//!   next line's near edge; between dots, the centre distance less the dots' mean diameter
//!   of equal area). BANA's 2-3 mm is the space between lines (the thesis: "2 mm to 3 mm gaps
//!   between elements", sec 4.3.4), so with `texture_measure = "gap"` (the default) a layer
//!   passes when the 5th percentile of its gaps is at least the minimum (a reader feels the
//!   narrowest places, not the typical one) and their median at most the maximum;
//!   `"centre"` judges the median centre distance against both limits (version 2). The
//!   dominant line orientations are reported too.
//!
//! Every limit is applied with `tolerance` (half a pixel by default) in the sheet's favour:
//! a width, gap or spacing fails when it is beyond its limit by more than that.

use std::collections::BTreeMap;

use ndarray::{Array2, Array3};
use rayon::prelude::*;
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::raster::{self, neighbours8, Ties};
use crate::sheet::r6;

pub const KIND: NodeKind = NodeKind {
    name: "tactile-check",
    version: 4,
    doc: "measures a tactile sheet: thinnest raised line, smallest gap between elements, texture line spacing, against the BANA limits",
    inputs: &[
        PortSpec::optional("sheet", PortType::Mask, "the tactile sheet, true = raised"),
        PortSpec::optional(
            "layers",
            PortType::Layers,
            "its elements (meta part and role; role texture for textures); the sheet is their union when no sheet is connected",
        ),
    ],
    outputs: &[
        PortSpec::new(
            "report",
            PortType::Data,
            "per rule: limit, measured value, worst places in mm, pass; overall pass",
        ),
        PortSpec::new("picture", PortType::Image, "the sheet, black on white, with the violations in red"),
    ],
    params: &[
        ParamSpec {
            name: "min_line",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "raised lines thinner than this fail (the thesis' 0.5 mm texture lines, sec 4.5)",
        },
        ParamSpec {
            name: "min_gap",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(3.0)),
            unit: "mm",
            doc: "distinct elements closer than this fail (the thesis' 3 mm gap between parts, BANA, sec 4.3.6)",
        },
        ParamSpec {
            name: "texture_spacing_min",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(2.0)),
            unit: "mm",
            doc: "texture lines closer than this (centre to centre) fail (BANA 2-3 mm, sec 4.3.4)",
        },
        ParamSpec {
            name: "texture_spacing_max",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(3.0)),
            unit: "mm",
            doc: "texture lines farther apart than this fail (BANA 2-3 mm, sec 4.3.4)",
        },
        ParamSpec {
            name: "texture_measure",
            ty: ParamType::Choice(&["gap", "centre"]),
            default: Default::Choice("gap"),
            unit: "",
            doc: "gap: the paper between neighbouring texture lines (BANA's 2-3 mm, sec 4.3.4), its 5th percentile at least texture_spacing_min and its median at most texture_spacing_max; centre: the median centre-to-centre distance within the limits (version 2's reading)",
        },
        ParamSpec {
            name: "tolerance",
            ty: ParamType::Length { min: 0.0, max: 10.0 },
            default: Default::Length(Length::px(0.5)),
            unit: "mm",
            doc: "measurement slack in the sheet's favour (raster measures are good to about a pixel)",
        },
        ParamSpec {
            name: "wide_cap",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(2.0)),
            unit: "mm",
            doc: "raised regions at least this wide are areas, not lines (widths are measured up to it)",
        },
        ParamSpec {
            name: "elements",
            ty: ParamType::Choice(&["parts", "layers", "components"]),
            default: Default::Choice("parts"),
            unit: "",
            doc: "what counts as distinct for gaps: layers grouped by meta.part, each layer, or the sheet's connected parts",
        },
        ParamSpec {
            name: "max_listed",
            ty: ParamType::Int { min: 1, max: 100000 },
            default: Default::Int(50),
            unit: "",
            doc: "at most this many violations are listed per rule (all are counted)",
        },
    ],
    run,
};

const NONE: u32 = raster::NO_PIXEL;

/// Where the thesis takes each limit from, for the report.
const SOURCE_LINE: &str =
    "thesis sec 4.5: texture line thickness 0.5 mm, the thinnest line drawn (outlines are 1 mm)";
const SOURCE_GAP: &str = "thesis sec 4.3.6 and 4.5: 3 mm wide gap between parts, following BANA [315]";
const SOURCE_TEXTURE: &str =
    "thesis sec 4.3.4: BANA [315] recommends 2 mm to 3 mm between elements to be distinguishable by hand";

// ---------------------------------------------------------------------------------------
// Transforms

/// For every pixel the flat index of the nearest `true` pixel (ties to the smaller column,
/// then the upper row), [`NONE`] everywhere when there is none.
pub(crate) fn nearest_feature(features: &Array2<bool>) -> Array2<u32> {
    raster::nearest_feature(features, Ties::Left)
}

/// 8-connected parts of a mask, numbered from 0 in raster order, and how many; [`NONE`] outside.
fn components(mask: &Array2<bool>) -> (Array2<u32>, usize) {
    let (labels, n) = raster::components(mask);
    (labels, n as usize)
}

// ---------------------------------------------------------------------------------------
// Line widths

/// A skeleton pixel of the raised shape.
#[derive(Clone, Copy, Debug)]
struct Ridge {
    /// Row and column in the unpadded raster.
    y: usize,
    x: usize,
    /// The local width in px.
    width: f64,
    /// The unit normal (toward the nearest background pixel is minus it), x right, y down.
    normal: [f64; 2],
}

/// The ridge of a raised mask and its distance map.
struct Skeleton {
    ridge: Vec<Ridge>,
    /// Distance in px from every raised pixel to the nearest background pixel (0 outside).
    dist: Array2<f32>,
    /// The unit vector from that background pixel to the pixel (zero outside).
    dir: Array2<[f32; 2]>,
}

/// Ridge pixels of `raised` (pixels outside the raster count as background).
fn skeleton(raised: &Array2<bool>) -> Skeleton {
    let (h, w) = raised.dim();
    let (ph, pw) = (h + 2, w + 2);
    let mut bg = Array2::from_elem((ph, pw), true);
    bg.slice_mut(ndarray::s![1..h + 1, 1..w + 1])
        .zip_mut_with(raised, |b, &r| *b = !r);
    let near = nearest_feature(&bg);
    let at = |i: u32| ((i as usize) / pw, (i as usize) % pw);
    let mut dist_p = Array2::<f64>::zeros((ph, pw));
    ndarray::Zip::indexed(&mut dist_p)
        .and(&bg)
        .and(&near)
        .for_each(|(y, x), d, &b, &n| {
            if !b {
                let (by, bx) = at(n);
                let (dy, dx) = (y as f64 - by as f64, x as f64 - bx as f64);
                *d = (dy * dy + dx * dx).sqrt();
            }
        });
    const DIRS: [(i64, i64); 4] = [(0, 1), (1, 0), (1, 1), (1, -1)];
    let ridge: Vec<Ridge> = (1..ph - 1)
        .into_par_iter()
        .flat_map_iter(|y| {
            let (near, bg, dist_p) = (&near, &bg, &dist_p);
            (1..pw - 1).filter_map(move |x| {
                if bg[[y, x]] {
                    return None;
                }
                let a = dist_p[[y, x]];
                let (by, bx) = at(near[[y, x]]);
                // the normal: from the nearest background pixel through this one
                let n = [(x as f64 - bx as f64) / a, (y as f64 - by as f64) / a];
                let (mut best, mut best_dot) = (DIRS[0], -1.0);
                for d in DIRS {
                    let len = ((d.0 * d.0 + d.1 * d.1) as f64).sqrt();
                    let dot = (d.1 as f64 * n[0] + d.0 as f64 * n[1]).abs() / len;
                    if dot > best_dot + 1e-12 {
                        best = d;
                        best_dot = dot;
                    }
                }
                let (dy, dx) = best;
                let fwd = dist_p[[(y as i64 + dy) as usize, (x as i64 + dx) as usize]];
                let back = dist_p[[(y as i64 - dy) as usize, (x as i64 - dx) as usize]];
                if a < fwd || a < back {
                    return None;
                }
                let step = (dx as f64 * n[0] + dy as f64 * n[1]).abs();
                let width = (a + fwd.max(back) + step - 1.0).max(1.0);
                Some(Ridge {
                    y: y - 1,
                    x: x - 1,
                    width,
                    normal: n,
                })
            })
        })
        .collect();
    let dist = dist_p.slice(ndarray::s![1..h + 1, 1..w + 1]).mapv(|d| d as f32);
    let mut dir = Array2::from_elem((h, w), [0.0f32; 2]);
    ndarray::Zip::indexed(&mut dir)
        .and(dist_p.slice(ndarray::s![1..h + 1, 1..w + 1]))
        .and(near.slice(ndarray::s![1..h + 1, 1..w + 1]))
        .for_each(|(y, x), u, &a, &n| {
            if a != 0.0 {
                let (by, bx) = at(n);
                *u = [
                    ((x + 1) as f64 - bx as f64) as f32 / a as f32,
                    ((y + 1) as f64 - by as f64) as f32 / a as f32,
                ];
            }
        });
    Skeleton { ridge, dist, dir }
}

/// The local thickness of every raised pixel (the widest ridge disc covering it), capped at
/// `cap` px; 0 outside.
fn local_thickness(raised: &Array2<bool>, sk: &Skeleton, cap: f64) -> Array2<f32> {
    let (h, w) = raised.dim();
    let mut lt = Array2::<f32>::zeros((h, w));
    // pixels covered by a disc of diameter `cap` or more: an opening by radius cap / 2
    let rad = cap / 2.0;
    let centres = Array2::from_shape_fn((h, w), |(y, x)| {
        raised[[y, x]] && sk.dist[[y, x]] as f64 - 0.5 >= rad
    });
    if centres.iter().any(|&c| c) {
        let d = crate::raster::squared_edt(&centres);
        let lim = (rad - 0.5).max(0.0).powi(2);
        ndarray::Zip::from(&mut lt)
            .and(raised)
            .and(&d)
            .for_each(|l, &r, &d| {
                if r && d != crate::raster::NO_FEATURE && d as f64 <= lim + 1e-9 {
                    *l = cap as f32;
                }
            });
    }
    for r in &sk.ridge {
        if r.width >= cap {
            continue;
        }
        // pixel centres within half a pixel of the disc, inside the clear circle around it
        let a = sk.dist[[r.y, r.x]] as f64;
        let rr = (r.width / 2.0 + 0.5).min(a);
        let k = rr.floor() as i64;
        for dy in -k..=k {
            for dx in -k..=k {
                if ((dy * dy + dx * dx) as f64) > rr * rr + 1e-9 {
                    continue;
                }
                let (y, x) = (r.y as i64 + dy, r.x as i64 + dx);
                if y < 0 || x < 0 || y >= h as i64 || x >= w as i64 {
                    continue;
                }
                let (y, x) = (y as usize, x as usize);
                if raised[[y, x]] && lt[[y, x]] < r.width as f32 {
                    lt[[y, x]] = r.width as f32;
                }
            }
        }
    }
    // a pixel no disc reached (rare on the grid): its own distance
    ndarray::Zip::from(&mut lt)
        .and(raised)
        .and(&sk.dist)
        .for_each(|l, &r, &d| {
            if r && *l == 0.0 {
                *l = (2.0 * d - 1.0).max(1.0).min(cap as f32);
            }
        });
    lt
}

/// Ridge pixels (indices into `sk.ridge`) that measure a line: narrower than `cap` and not
/// within their own width plus 2 px of a pixel at least 0.5 px wider (the tips of wider
/// things; the 2 px take in the one-pixel spikes the grid makes of acute corners).
fn counted_ridge(raised: &Array2<bool>, sk: &Skeleton, lt: &Array2<f32>, cap: f64) -> Vec<usize> {
    let (h, w) = raised.dim();
    sk.ridge
        .par_iter()
        .enumerate()
        .filter_map(|(i, r)| {
            let wpx = lt[[r.y, r.x]] as f64;
            if wpx >= cap {
                return None;
            }
            let reach = wpx + 2.0;
            let k = reach.ceil() as i64;
            for dy in -k..=k {
                for dx in -k..=k {
                    if ((dy * dy + dx * dx) as f64) > reach * reach {
                        continue;
                    }
                    let (y, x) = (r.y as i64 + dy, r.x as i64 + dx);
                    if y < 0 || x < 0 || y >= h as i64 || x >= w as i64 {
                        continue;
                    }
                    if lt[[y as usize, x as usize]] as f64 >= wpx + 0.5 {
                        return None;
                    }
                }
            }
            Some(i)
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// The run

struct Scale {
    px_per_mm: f64,
}

impl Scale {
    fn mm(&self, px: f64) -> f64 {
        px / self.px_per_mm
    }
    fn at(&self, y: f64, x: f64) -> Json {
        json!([r6((x + 0.5) / self.px_per_mm), r6((y + 0.5) / self.px_per_mm)])
    }
}

/// A thin stretch of line.
struct Thin {
    width: f64,
    y: usize,
    x: usize,
    bbox: [usize; 4],
    pixels: usize,
    /// Ridge indices, for the picture.
    members: Vec<usize>,
}

/// A close pair of elements.
#[derive(Clone, Copy)]
struct Pair {
    a: u32,
    b: u32,
    /// Squared centre distance of the two closest pixels (0 when they overlap).
    d2: u64,
    pa: (usize, usize),
    pb: (usize, usize),
    overlap: bool,
}

impl Pair {
    fn gap(&self) -> f64 {
        if self.overlap {
            0.0
        } else {
            ((self.d2 as f64).sqrt() - 1.0).max(0.0)
        }
    }
    fn key(&self) -> (u64, bool, (usize, usize), (usize, usize)) {
        (self.d2, !self.overlap, self.pa, self.pb)
    }
}

/// One spacing sample of a texture: from `from` to the next line's (or dot's) centre.
#[derive(Clone, Copy)]
struct Sample {
    /// Centre to centre.
    value: f64,
    /// The paper between the two, edge to edge (white pixels along the normal).
    gap: f64,
    from: [f64; 2],
    to: [f64; 2],
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let layers: Option<&[Layer]> = match inputs.get("layers") {
        Some(_) => Some(inputs.layers("layers")?),
        None => None,
    };
    let sheet: Array2<bool> = match (inputs.get("sheet"), layers) {
        (Some(_), _) => inputs.mask("sheet")?.clone(),
        (None, Some(ls)) => {
            let first = ls.first().ok_or_else(|| {
                NodeError::new("input \"layers\" holds no layer and no \"sheet\" is connected")
            })?;
            let mut u = Array2::from_elem(first.mask.dim(), false);
            for l in ls {
                if l.mask.dim() != u.dim() {
                    return Err(size_error(l, u.dim(), "the first layer"));
                }
                u.zip_mut_with(&l.mask, |a, &b| *a |= b);
            }
            u
        }
        (None, None) => {
            return Err(NodeError::new(
                "neither \"sheet\" nor \"layers\" is connected: connect at least one of them",
            ))
        }
    };
    let (h, w) = sheet.dim();
    if h == 0 || w == 0 {
        return Err(NodeError::new("the sheet is empty (0 px wide or high)"));
    }
    if let Some(ls) = layers {
        for l in ls {
            if l.mask.dim() != (h, w) {
                return Err(size_error(l, (h, w), "the sheet"));
            }
        }
    }
    // about a dozen maps of 4 to 8 bytes per pixel
    ctx.limits.check_raster(
        "tactile-check's working maps for the sheet",
        w as u64,
        h as u64,
        64,
    )?;
    let scale = ctx.scale_for(w, h);
    let s = Scale {
        px_per_mm: scale.px_per_mm,
    };
    let px = |name: &str| crate::sheet::length_px(params, name, scale);
    let min_line = px("min_line")?;
    let min_gap = px("min_gap")?;
    let (spacing_lo, spacing_hi) = (px("texture_spacing_min")?, px("texture_spacing_max")?);
    let by_gap = params.choice("texture_measure")? == "gap";
    if spacing_lo > spacing_hi {
        return Err(NodeError::new(format!(
            "texture_spacing_min ({}) is more than texture_spacing_max ({})",
            params.length("texture_spacing_min")?,
            params.length("texture_spacing_max")?
        )));
    }
    let tol = px("tolerance")?;
    let cap = px("wide_cap")?.max(min_line + 2.0).max(2.0);
    let max_listed = params.int("max_listed")?.max(1) as usize;
    let mut notes: Vec<String> = Vec::new();

    // ---- line widths
    let sk = skeleton(&sheet);
    let lt = local_thickness(&sheet, &sk, cap);
    let counted = counted_ridge(&sheet, &sk, &lt, cap);
    let thinnest = counted
        .iter()
        .map(|&i| {
            (
                lt[[sk.ridge[i].y, sk.ridge[i].x]] as f64,
                sk.ridge[i].y,
                sk.ridge[i].x,
            )
        })
        .min_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
    let thin = thin_lines(&sk, &lt, &counted, min_line - tol, (h, w));
    let line_json = {
        let worst: Vec<Json> = thin
            .iter()
            .take(max_listed)
            .map(|t| {
                json!({
                    "width_mm": r6(s.mm(t.width)),
                    "at_mm": s.at(t.y as f64, t.x as f64),
                    "bbox_mm": [r6(s.mm(t.bbox[1] as f64)), r6(s.mm(t.bbox[0] as f64)),
                                r6(s.mm(t.bbox[3] as f64 + 1.0)), r6(s.mm(t.bbox[2] as f64 + 1.0))],
                    "length_mm": r6(s.mm(t.pixels as f64)),
                })
            })
            .collect();
        let mut j = json!({
            "rule": "min_line",
            "limit_mm": r6(s.mm(min_line)),
            "source": SOURCE_LINE,
            "wide_cap_mm": r6(s.mm(cap)),
            "pass": thin.is_empty(),
            "violations": thin.len(),
            "worst": worst,
        });
        match thinnest {
            Some((v, y, x)) => {
                j["measured_mm"] = json!(r6(s.mm(v)));
                j["at_mm"] = s.at(y as f64, x as f64);
            }
            None => {
                j["measured_mm"] = Json::Null;
                j["at_mm"] = Json::Null;
                if sheet.iter().any(|&b| b) {
                    notes.push(format!(
                        "no raised line narrower than wide_cap ({:.3} mm): the sheet is all areas",
                        s.mm(cap)
                    ));
                } else {
                    notes.push("the sheet has no raised pixel".into());
                }
            }
        }
        j
    };

    // ---- gaps between elements
    let mut mode = params.choice("elements")?;
    if layers.is_none() && mode != "components" {
        notes.push(format!(
            "elements = {mode:?} needs \"layers\": the sheet's connected parts are the elements"
        ));
        mode = "components";
    }
    let (labels, names, overlaps) = elements(&sheet, layers, mode);
    let mut pairs = close_pairs(&labels);
    for o in overlaps {
        pairs.insert((o.a, o.b), o);
    }
    let mut pair_list: Vec<Pair> = pairs.into_values().collect();
    pair_list.sort_by_key(|p| (p.key(), p.a, p.b));
    let gap_viol: Vec<&Pair> = pair_list.iter().filter(|p| p.gap() < min_gap - tol).collect();
    let pair_json = |p: &Pair| {
        json!({
            "between": [names[p.a as usize], names[p.b as usize]],
            "gap_mm": r6(s.mm(p.gap())),
            "overlap": p.overlap,
            "at_mm": s.at((p.pa.0 + p.pb.0) as f64 / 2.0, (p.pa.1 + p.pb.1) as f64 / 2.0),
            "from_mm": s.at(p.pa.0 as f64, p.pa.1 as f64),
            "to_mm": s.at(p.pb.0 as f64, p.pb.1 as f64),
        })
    };
    let gap_json = {
        let mut j = json!({
            "rule": "min_gap",
            "limit_mm": r6(s.mm(min_gap)),
            "source": SOURCE_GAP,
            "elements": mode,
            "element_count": names.len(),
            "pass": gap_viol.is_empty(),
            "violations": gap_viol.len(),
            "worst": gap_viol.iter().take(max_listed).map(|p| pair_json(p)).collect::<Vec<_>>(),
        });
        match pair_list.first() {
            Some(p) => {
                j["measured_mm"] = json!(r6(s.mm(p.gap())));
                j["closest"] = pair_json(p);
            }
            None => {
                j["measured_mm"] = Json::Null;
                j["closest"] = Json::Null;
            }
        }
        j
    };

    // ---- texture spacing
    let mut texture_layers = Vec::new();
    let mut failing_textures: Vec<usize> = Vec::new();
    let mut texture_bad: Vec<Sample> = Vec::new();
    if let Some(ls) = layers {
        for (li, l) in ls.iter().enumerate() {
            if l.role() != Some("texture") {
                continue;
            }
            let t = texture(&l.mask, spacing_hi);
            let mut samples = t.samples.clone();
            if by_gap {
                // judged on the paper between the lines
                for x in &mut samples {
                    x.value = x.gap;
                }
            }
            samples.sort_by(|a, b| {
                a.value
                    .total_cmp(&b.value)
                    .then(a.from[1].total_cmp(&b.from[1]))
                    .then(a.from[0].total_cmp(&b.from[0]))
            });
            let mut j = json!({
                "name": l.name,
                "part": l.meta.get("part").cloned().unwrap_or(Json::Null),
                "lines": t.lines,
                "dots": t.dots,
                "samples": samples.len(),
                "line_width_mm": t.line_width.map(|v| r6(s.mm(v))),
                "orientations_deg": t.orientations,
            });
            if samples.is_empty() {
                j["median_mm"] = Json::Null;
                j["pass"] = Json::Null;
                notes.push(format!(
                    "texture layer {:?}: no two neighbouring lines or dots to measure a spacing between",
                    l.name
                ));
            } else {
                let q = |f: f64| samples[((samples.len() - 1) as f64 * f).round() as usize];
                let med = samples[samples.len() / 2];
                let low = if by_gap { q(0.05) } else { med };
                let ok = low.value >= spacing_lo - tol && med.value <= spacing_hi + tol;
                if !ok {
                    failing_textures.push(li);
                }
                texture_bad.extend(
                    samples
                        .iter()
                        .filter(|x| x.value < spacing_lo - tol || x.value > spacing_hi + tol)
                        .copied(),
                );
                let (lo, hi) = (samples[0], samples[samples.len() - 1]);
                j["median_mm"] = json!(r6(s.mm(med.value)));
                j["at_mm"] = s.at(med.from[1], med.from[0]);
                j["p5_mm"] = json!(r6(s.mm(q(0.05).value)));
                j["p5_at_mm"] = s.at(q(0.05).from[1], q(0.05).from[0]);
                j["p10_mm"] = json!(r6(s.mm(q(0.1).value)));
                j["p90_mm"] = json!(r6(s.mm(q(0.9).value)));
                j["min_mm"] = json!(r6(s.mm(lo.value)));
                j["min_at_mm"] = s.at(lo.from[1], lo.from[0]);
                j["max_mm"] = json!(r6(s.mm(hi.value)));
                j["max_at_mm"] = s.at(hi.from[1], hi.from[0]);
                j["outside_share"] = json!(r6(samples
                    .iter()
                    .filter(|x| x.value < spacing_lo - tol || x.value > spacing_hi + tol)
                    .count() as f64
                    / samples.len() as f64));
                j["pass"] = json!(ok);
            }
            texture_layers.push(j);
        }
    }
    let measured_textures = texture_layers.iter().filter(|j| !j["pass"].is_null()).count();
    let texture_json = {
        let worst = texture_layers
            .iter()
            .filter(|j| j["pass"] == json!(false))
            .max_by(|a, b| {
                let off = |j: &Json| {
                    let m = j["median_mm"].as_f64().unwrap_or(0.0);
                    let low = if by_gap {
                        j["p5_mm"].as_f64().unwrap_or(0.0)
                    } else {
                        m
                    };
                    (s.mm(spacing_lo) - low).max(m - s.mm(spacing_hi))
                };
                off(a).total_cmp(&off(b))
            })
            .cloned();
        if texture_layers.is_empty() {
            notes.push("no layer with role texture: texture spacing not measured".into());
        }
        json!({
            "rule": "texture_spacing",
            "limits_mm": [r6(s.mm(spacing_lo)), r6(s.mm(spacing_hi))],
            "source": SOURCE_TEXTURE,
            "measured": if by_gap {
                "the paper between neighbouring lines, edge to edge: 5th percentile against the minimum, median against the maximum, per texture layer"
            } else {
                "centre to centre, median per texture layer"
            },
            "pass": if measured_textures == 0 { Json::Null } else { json!(failing_textures.is_empty()) },
            "violations": failing_textures.len(),
            "worst": worst,
            "layers": texture_layers,
        })
    };

    let ok = thin.is_empty() && gap_viol.is_empty() && failing_textures.is_empty();
    let report = json!({
        "size_px": [w, h],
        "px_per_mm": r6(s.px_per_mm),
        "size_mm": [r6(s.mm(w as f64)), r6(s.mm(h as f64))],
        "tolerance_mm": r6(s.mm(tol)),
        "min_line": line_json,
        "min_gap": gap_json,
        "texture_spacing": texture_json,
        "notes": notes,
        "pass": ok,
    });

    // ---- picture
    let mut rgb = Array3::<f32>::from_elem((h, w, 3), 1.0);
    for ((y, x), &r) in sheet.indexed_iter() {
        if r {
            for c in 0..3 {
                rgb[[y, x, c]] = 0.0;
            }
        }
    }
    // on the 8-bit levels the PNG shows, so the picture is stored run-length coded
    let [red, failing_texture, narrow_gap] =
        [[0.9, 0.05, 0.05], [0.75, 0.2, 0.2], [1.0, 0.45, 0.45]].map(crate::color::on_8bit_levels);
    let put = |rgb: &mut Array3<f32>, y: i64, x: i64, c: [f32; 3]| {
        if y >= 0 && x >= 0 && (y as usize) < h && (x as usize) < w {
            for k in 0..3 {
                rgb[[y as usize, x as usize, k]] = c[k];
            }
        }
    };
    if let Some(ls) = layers {
        for &li in &failing_textures {
            for ((y, x), &m) in ls[li].mask.indexed_iter() {
                if m {
                    put(&mut rgb, y as i64, x as i64, failing_texture);
                }
            }
        }
    }
    for b in &texture_bad {
        draw_segment(&mut rgb, b.from, b.to, 0.5, |rgb, y, x| {
            put(rgb, y, x, narrow_gap)
        });
    }
    for t in &thin {
        for &i in &t.members {
            let r = &sk.ridge[i];
            let rr = (r.width / 2.0).max(1.0) + 1.0;
            let k = rr.ceil() as i64;
            for dy in -k..=k {
                for dx in -k..=k {
                    if ((dy * dy + dx * dx) as f64) <= rr * rr {
                        put(&mut rgb, r.y as i64 + dy, r.x as i64 + dx, red);
                    }
                }
            }
        }
    }
    let thick = (0.3 * s.px_per_mm).max(1.0);
    for p in &gap_viol {
        let a = [p.pa.1 as f64, p.pa.0 as f64];
        let b = [p.pb.1 as f64, p.pb.0 as f64];
        draw_segment(&mut rgb, a, b, thick, |rgb, y, x| put(rgb, y, x, red));
        let m = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        let rad = p.gap() / 2.0 + 1.0 + 0.5 * s.px_per_mm;
        let n = (rad * 8.0).ceil().max(16.0) as usize;
        for i in 0..n {
            let t0 = i as f64 / n as f64 * std::f64::consts::TAU;
            let t1 = (i + 1) as f64 / n as f64 * std::f64::consts::TAU;
            draw_segment(
                &mut rgb,
                [m[0] + rad * t0.cos(), m[1] + rad * t0.sin()],
                [m[0] + rad * t1.cos(), m[1] + rad * t1.sin()],
                thick,
                |rgb, y, x| put(rgb, y, x, red),
            );
        }
    }
    Ok(Outputs::from([
        ("report", Value::Data(report)),
        ("picture", Value::Image(Image { rgb, alpha: None })),
    ]))
}

fn size_error(l: &Layer, want: (usize, usize), what: &str) -> NodeError {
    NodeError::new(format!(
        "layer {:?} is {}x{} px, {what} is {}x{} px: all must be the same size",
        l.name,
        l.mask.dim().1,
        l.mask.dim().0,
        want.1,
        want.0
    ))
}

/// Calls `put` on the pixels within `half_width` px of the segment from `a` to `b` (pixel
/// coordinates x, y of pixel centres).
fn draw_segment<F: FnMut(&mut Array3<f32>, i64, i64)>(
    rgb: &mut Array3<f32>,
    a: [f64; 2],
    b: [f64; 2],
    half_width: f64,
    mut put: F,
) {
    let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    let n = (len * 2.0).ceil().max(1.0) as usize;
    let k = half_width.ceil() as i64;
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        for dy in -k..=k {
            for dx in -k..=k {
                let (px, py) = ((cx + dx) as f64, (cy + dy) as f64);
                if (px - x).powi(2) + (py - y).powi(2) <= half_width * half_width + 0.25 {
                    put(rgb, cy + dy, cx + dx);
                }
            }
        }
    }
}

/// The stretches of counted ridge narrower than `limit` px, thinnest first.
fn thin_lines(
    sk: &Skeleton,
    lt: &Array2<f32>,
    counted: &[usize],
    limit: f64,
    dim: (usize, usize),
) -> Vec<Thin> {
    let (h, w) = dim;
    let mut index = Array2::from_elem((h, w), NONE);
    for &i in counted {
        let r = &sk.ridge[i];
        if (lt[[r.y, r.x]] as f64) < limit {
            index[[r.y, r.x]] = i as u32;
        }
    }
    let mut seen = Array2::from_elem((h, w), false);
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if index[[y, x]] == NONE || seen[[y, x]] {
                continue;
            }
            seen[[y, x]] = true;
            let mut stack = vec![(y, x)];
            let mut t = Thin {
                width: f64::INFINITY,
                y,
                x,
                bbox: [y, x, y, x],
                pixels: 0,
                members: Vec::new(),
            };
            while let Some((cy, cx)) = stack.pop() {
                let v = lt[[cy, cx]] as f64;
                if v < t.width || (v == t.width && (cy, cx) < (t.y, t.x)) {
                    (t.width, t.y, t.x) = (v, cy, cx);
                }
                t.bbox = [
                    t.bbox[0].min(cy),
                    t.bbox[1].min(cx),
                    t.bbox[2].max(cy),
                    t.bbox[3].max(cx),
                ];
                t.pixels += 1;
                t.members.push(index[[cy, cx]] as usize);
                for (ny, nx) in neighbours8(cy, cx, h, w) {
                    if index[[ny, nx]] != NONE && !seen[[ny, nx]] {
                        seen[[ny, nx]] = true;
                        stack.push((ny, nx));
                    }
                }
            }
            t.members.sort_unstable();
            out.push(t);
        }
    }
    out.sort_by(|a, b| a.width.total_cmp(&b.width).then((a.y, a.x).cmp(&(b.y, b.x))));
    out
}

/// The element label of every raised pixel, the elements' names and the pairs that overlap.
fn elements(
    sheet: &Array2<bool>,
    layers: Option<&[Layer]>,
    mode: &str,
) -> (Array2<u32>, Vec<String>, Vec<Pair>) {
    let (h, w) = sheet.dim();
    match (mode, layers) {
        ("components", _) | (_, None) => {
            let (labels, n) = components(sheet);
            (
                labels,
                (1..=n).map(|k| format!("component {k}")).collect(),
                Vec::new(),
            )
        }
        (_, Some(ls)) => {
            let mut names: Vec<String> = Vec::new();
            let mut of_layer = Vec::new();
            for l in ls {
                let name = match (mode, l.part()) {
                    ("parts", Some(p)) => p.to_string(),
                    _ => l.name.clone(),
                };
                let k = match names.iter().position(|n| *n == name) {
                    Some(k) => k,
                    None => {
                        names.push(name);
                        names.len() - 1
                    }
                };
                of_layer.push(k as u32);
            }
            let mut labels = Array2::from_elem((h, w), NONE);
            let mut overlaps: BTreeMap<(u32, u32), Pair> = BTreeMap::new();
            for (l, &k) in ls.iter().zip(&of_layer) {
                // within the layer's box, row by row (the same raster order as the sheet)
                let Some((y0, y1, x0, x1)) = raster::true_bbox(&l.mask) else {
                    continue;
                };
                for y in y0..=y1 {
                    let mask = l.mask.row(y);
                    let mut row = labels.row_mut(y);
                    for x in x0..=x1 {
                        if !mask[x] {
                            continue;
                        }
                        let old = row[x];
                        if old == NONE {
                            row[x] = k;
                            continue;
                        }
                        if old == k {
                            continue;
                        }
                        let key = (old.min(k), old.max(k));
                        overlaps.entry(key).or_insert(Pair {
                            a: key.0,
                            b: key.1,
                            d2: 0,
                            pa: (y, x),
                            pb: (y, x),
                            overlap: true,
                        });
                    }
                }
            }
            (labels, names, overlaps.into_values().collect())
        }
    }
}

/// The closest approach of every pair of elements whose nearest-pixel regions touch.
fn close_pairs(labels: &Array2<u32>) -> BTreeMap<(u32, u32), Pair> {
    let near = nearest_feature(&labels.mapv(|l| l != NONE));
    let per_row: Vec<BTreeMap<(u32, u32), Pair>> = (0..labels.nrows())
        .into_par_iter()
        .map(|y| {
            let mut best: BTreeMap<(u32, u32), Pair> = BTreeMap::new();
            raster::for_each_touching(labels, &near, y, |pa, pb, la, lb| {
                let (pa, pb, la, lb) = if la < lb {
                    (pa, pb, la, lb)
                } else {
                    (pb, pa, lb, la)
                };
                let dy = pa.0 as i64 - pb.0 as i64;
                let dx = pa.1 as i64 - pb.1 as i64;
                let p = Pair {
                    a: la,
                    b: lb,
                    d2: (dy * dy + dx * dx) as u64,
                    pa,
                    pb,
                    overlap: false,
                };
                let e = best.entry((la, lb)).or_insert(p);
                if p.key() < e.key() {
                    *e = p;
                }
            });
            best
        })
        .collect();
    let mut all: BTreeMap<(u32, u32), Pair> = BTreeMap::new();
    for m in per_row {
        for (k, p) in m {
            let e = all.entry(k).or_insert(p);
            if p.key() < e.key() {
                *e = p;
            }
        }
    }
    all
}

/// How much the directions to the background of the raised pixels around a ridge pixel must
/// agree (the length of their mean doubled-angle vector: 1 along a straight line, near 0
/// where two families cross) for its spacing to be sampled. The tests pass from 0.3 to 0.6:
/// without the rule the cross-hatched joint's p5 is 1.9 mm, at 0.7 the pixel grid's
/// directions along slanted lines already disagree too much.
const COHERENCE: f64 = 0.5;

/// What one texture layer measures (nothing, for a layer without a raised pixel).
#[derive(Default)]
struct Texture {
    samples: Vec<Sample>,
    lines: usize,
    dots: usize,
    line_width: Option<f64>,
    orientations: Vec<f64>,
}

/// The paper between a texture's neighbouring lines (or dots), edge to edge in px, as this
/// check's `texture_measure = "gap"` judges it: (5th percentile, median), `None` when there
/// are no two lines or dots to measure between. For nodes that draw textures and want to
/// know, before the check, whether a finger can tell the lines apart.
pub(crate) fn gap_quantiles(mask: &Array2<bool>, hi: f64) -> Option<(f64, f64)> {
    let mut gaps: Vec<f64> = texture(mask, hi).samples.iter().map(|s| s.gap).collect();
    if gaps.is_empty() {
        return None;
    }
    gaps.sort_by(f64::total_cmp);
    let q = |f: f64| gaps[((gaps.len() - 1) as f64 * f).round() as usize];
    Some((q(0.05), gaps[gaps.len() / 2]))
}

/// Spacing samples of a texture layer (see the module doc), marching up to `2 * hi` px.
/// Measured on the bounding box of the layer's raised pixels (everything outside it is
/// background, which the box's skeleton assumes too), in the layer's own coordinates.
fn texture(mask: &Array2<bool>, hi: f64) -> Texture {
    let Some((y0, y1, x0, x1)) = raster::true_bbox(mask) else {
        return Texture::default();
    };
    let boxed = mask.slice(ndarray::s![y0..=y1, x0..=x1]).to_owned();
    texture_in(&boxed, hi, (x0, y0), mask.dim())
}

/// [`texture`] on `mask`, the box of a layer `full` = (height, width) px at `origin` = (x, y).
fn texture_in(mask: &Array2<bool>, hi: f64, origin: (usize, usize), full: (usize, usize)) -> Texture {
    let (h, w) = mask.dim();
    let (ox, oy) = origin;
    let sk = skeleton(mask);
    let (labels, n) = components(mask);
    // per component: bbox and widest ridge
    let mut bbox = vec![[usize::MAX, usize::MAX, 0usize, 0usize]; n];
    let mut sum = vec![[0.0f64; 3]; n];
    for ((y, x), &l) in labels.indexed_iter() {
        if l == NONE {
            continue;
        }
        let b = &mut bbox[l as usize];
        *b = [b[0].min(y), b[1].min(x), b[2].max(y), b[3].max(x)];
        let s = &mut sum[l as usize];
        s[0] += 1.0;
        s[1] += (x + ox) as f64;
        s[2] += (y + oy) as f64;
    }
    let mut widest = vec![1.0f64; n];
    for r in &sk.ridge {
        let l = labels[[r.y, r.x]] as usize;
        widest[l] = widest[l].max(r.width);
    }
    let is_dot: Vec<bool> = (0..n)
        .map(|l| {
            let b = bbox[l];
            let extent = ((b[2] - b[0]).max(b[3] - b[1]) + 1) as f64;
            extent <= 2.0 * widest[l] + 1.0
        })
        .collect();
    let line_ridge: Vec<&Ridge> = sk
        .ridge
        .iter()
        .filter(|r| !is_dot[labels[[r.y, r.x]] as usize])
        .collect();
    let mut widths: Vec<f64> = line_ridge.iter().map(|r| r.width).collect();
    widths.sort_by(|a, b| a.total_cmp(b));
    let median_width = widths.get(widths.len() / 2).copied();
    let mut samples = Vec::new();
    let mut hist = [0usize; 12];
    if let Some(mw) = median_width {
        // crossings out; normals smoothed: the mean doubled angle of the directions to the
        // background over a disc as wide as the line (single nearest pixels are noisy on
        // slanted lines)
        let keep: Vec<Ridge> = line_ridge
            .into_par_iter()
            .filter(|r| r.width <= 1.25 * mw + 0.5)
            .filter_map(|r| {
                let rad = r.width.max(2.0);
                let k = rad.ceil() as i64;
                let (mut c2, mut s2, mut count) = (0.0f64, 0.0f64, 0usize);
                for dy in -k..=k {
                    for dx in -k..=k {
                        let (y, x) = (r.y as i64 + dy, r.x as i64 + dx);
                        if ((dy * dy + dx * dx) as f64) > rad * rad
                            || y < 0
                            || x < 0
                            || y >= h as i64
                            || x >= w as i64
                        {
                            continue;
                        }
                        let [ux, uy] = sk.dir[[y as usize, x as usize]];
                        if ux == 0.0 && uy == 0.0 {
                            continue;
                        }
                        c2 += (ux * ux - uy * uy) as f64;
                        s2 += (2.0 * ux * uy) as f64;
                        count += 1;
                    }
                }
                // where the directions around disagree (beside a crossing of two line
                // families, at a line's round end) there is no one normal to march along:
                // such a pixel's march would cut across the other family at a slant and
                // find a gap shorter than any between the lines
                if count > 0 && c2.hypot(s2) < COHERENCE * count as f64 {
                    return None;
                }
                let mut out = *r;
                if c2.hypot(s2) > 1e-6 {
                    let th = 0.5 * s2.atan2(c2);
                    out.normal = [th.cos(), th.sin()];
                }
                Some(out)
            })
            .collect();
        for r in &keep {
            // the line's direction, y up, in [0, 180)
            let t = [-r.normal[1], r.normal[0]];
            let ang = (-t[1]).atan2(t[0]).to_degrees().rem_euclid(180.0);
            hist[((ang + 7.5) / 15.0).floor() as usize % 12] += 1;
        }
        // in the layer's coordinates: off the layer is unknown, off the box background
        let inside = |x: f64, y: f64| -> Option<bool> {
            let (cx, cy) = (x.round(), y.round());
            if cx < 0.0 || cy < 0.0 || cx >= full.1 as f64 || cy >= full.0 as f64 {
                return None;
            }
            let (bx, by) = (cx as usize, cy as usize);
            if bx < ox || by < oy || bx >= ox + w || by >= oy + h {
                return Some(false);
            }
            Some(mask[[by - oy, bx - ox]])
        };
        let reach = 2.0 * hi + mw;
        let per: Vec<Vec<Sample>> = keep
            .par_iter()
            .map(|r| {
                let (x0, y0) = ((r.x + ox) as f64, (r.y + oy) as f64);
                let mut out = Vec::new();
                // the first sample after `from` (steps of 0.25 px) in state `want`
                let flip = |u: [f64; 2], from: f64, want: bool, max_t: f64| -> Option<f64> {
                    let mut t = from;
                    while t <= max_t {
                        t += 0.25;
                        if inside(x0 + t * u[0], y0 + t * u[1])? == want {
                            return Some(t);
                        }
                    }
                    None
                };
                for sign in [1.0, -1.0] {
                    let u = [sign * r.normal[0], sign * r.normal[1]];
                    let v = [-u[0], -u[1]];
                    let (Some(f_plus), Some(f_minus)) =
                        (flip(u, 0.0, false, reach), flip(v, 0.0, false, reach))
                    else {
                        continue;
                    };
                    // edges halfway between the last sample of one state and the first of the next
                    let own = ((f_plus - 0.125) - (f_minus - 0.125)) / 2.0;
                    let Some(t1) = flip(u, f_plus, true, 2.0 * hi + f_plus) else {
                        continue;
                    };
                    let Some(t2) = flip(u, t1, false, t1 + reach) else {
                        continue;
                    };
                    let next = ((t1 - 0.125) + (t2 - 0.125)) / 2.0;
                    out.push(Sample {
                        value: next - own,
                        gap: t1 - f_plus,
                        from: [x0 + own * u[0], y0 + own * u[1]],
                        to: [x0 + next * u[0], y0 + next * u[1]],
                    });
                }
                out
            })
            .collect();
        samples.extend(per.into_iter().flatten());
    }
    // dots: nearest other dot centroid, through a bucket grid
    let dots: Vec<[f64; 2]> = (0..n)
        .filter(|&l| is_dot[l])
        .map(|l| [sum[l][1] / sum[l][0], sum[l][2] / sum[l][0]])
        .collect();
    // a dot's diameter: that of the disc of its area
    let diameters: Vec<f64> = (0..n)
        .filter(|&l| is_dot[l])
        .map(|l| 2.0 * (sum[l][0] / std::f64::consts::PI).sqrt())
        .collect();
    if dots.len() > 1 {
        let cell = (2.0 * hi).max(1.0);
        let mut grid: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
        for (i, d) in dots.iter().enumerate() {
            grid.entry(((d[0] / cell).floor() as i64, (d[1] / cell).floor() as i64))
                .or_default()
                .push(i);
        }
        for (i, d) in dots.iter().enumerate() {
            let (gx, gy) = ((d[0] / cell).floor() as i64, (d[1] / cell).floor() as i64);
            let mut best: Option<(f64, usize)> = None;
            for cy in gy - 1..=gy + 1 {
                for cx in gx - 1..=gx + 1 {
                    for &j in grid.get(&(cx, cy)).map(|v| v.as_slice()).unwrap_or(&[]) {
                        if j == i {
                            continue;
                        }
                        let e = dots[j];
                        let dd = ((e[0] - d[0]).powi(2) + (e[1] - d[1]).powi(2)).sqrt();
                        if best.is_none_or(|(b, _)| dd < b) {
                            best = Some((dd, j));
                        }
                    }
                }
            }
            if let Some((dd, j)) = best {
                if dd <= 2.0 * hi {
                    samples.push(Sample {
                        value: dd,
                        gap: (dd - 0.5 * (diameters[i] + diameters[j])).max(0.0),
                        from: *d,
                        to: dots[j],
                    });
                }
            }
        }
    }
    let total: usize = hist.iter().sum();
    let mut orientations: Vec<(usize, f64)> = hist
        .iter()
        .enumerate()
        .filter(|(_, &c)| total > 0 && c as f64 >= 0.2 * total as f64)
        .map(|(i, &c)| (c, i as f64 * 15.0))
        .collect();
    orientations.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.total_cmp(&b.1)));
    Texture {
        samples,
        lines: is_dot.iter().filter(|&&d| !d).count(),
        dots: dots.len(),
        line_width: median_width,
        orientations: orientations.into_iter().map(|(_, a)| a).collect(),
    }
}

#[cfg(test)]
mod tests;

//! `woodblock-check`: measures a finished woodblock set against the wood rules and its preview
//! against the photograph (the counterpart of `tactile-check` for chapter 3's prints), each rule
//! with its value, limit, pass and the places in mm, and a picture marking the problems.
//!
//! **Geometry.** Every block's mask (true = raised wood, where the block prints) is measured at
//! the print scale of the recipe's `[print]`; positions `at_mm` are from the print's top-left
//! corner, unmirrored (as `laser-export`'s `at_mm`).
//! - *Relief and slits* (`min_relief`, `min_slit`, 0.7 mm): measured on the geometry of the cut
//!   files, whose carved (black) regions `laser-export` shrinks by `spot_compensation`
//!   (0.05 mm): raised wood is wider by twice it, carved slits narrower by twice it. Each mask
//!   is upsampled (every pixel a square of `k` x `k`, `k` the least integer making the step at
//!   most `check_step`, 0.15 mm: a third of a mask pixel at 2.25 px/mm, half at 4 px/mm) and
//!   `laser-export`'s thin-feature rule is applied ([`crate::raster::thin_parts`]: what an
//!   opening by a disk removes and lies farther than its radius from what the opening keeps),
//!   with the disk's diameter `min_relief - 2 spot` on the
//!   raised wood and `min_slit + 2 spot` on the carved wood. Outside the print is the block's
//!   uncut margin: wood, not carving. Widths are between pixel centres, to within a step, and
//!   reported after compensation. Set `spot_compensation` to 0 to measure the design as drawn.
//! - *Pieces and specks*: the 8-connected parts of every block's raised wood, counted over all
//!   blocks; a speck is a piece of less than `speck_area` (1 mm²) on the print. The rule: specks
//!   are at most `max_speck_share` (2%) of the pieces.
//! - *Shadow share*: per wet colour block (role `wet`), the share of its raised pixels that
//!   the shadow blocks (role `shadow`, all together) also print, at most `max_shadow_share`
//!   (30%), unless the photo is that dark there: the block also passes when the share is at
//!   most the share of its pixels where the blurred photo is `dark_margin` (10) L* darker than
//!   the colour map (than the block's lightest paint where the block reaches, by its overlap,
//!   over a colour not its own: a shadow of the neighbour's there is no shadow on this one's).
//!
//! **Colour.** The photo is blurred in linear sRGB by a Gaussian of σ = `blur_sigma` (1 mm on
//! the print; kernel as the `gaussian-blur` kind, mirrored borders) and converted to CIE Lab
//! (D65). *ΔE* is the mean CIE76 difference over all pixels between the preview and that
//! blurred photo; the *floor* is the same mean for the colour map itself (every labelled pixel
//! its region's colour): what a perfect k-colour print could reach. The rule: the preview's ΔE
//! is at most `max_delta_e_ratio` (1.5) times the floor; the places listed are the
//! `cell` x `cell` (5 mm) squares of the print where the preview's mean ΔE exceeds the floor's
//! most. *White loss*: the pixels the preview leaves paper-white (within `paper_tolerance` ΔE
//! of `paper`) where the blurred photo is darker than L* `dark_lightness` (80), as a share of
//! the print's pixels, under `max_white_loss` (2%); also given as a share of the photo's pixels
//! darker than that.
//!
//! **Likeness** (issue 30), on the same raster and the same blurred photo:
//! - *SSIM* of L* between the preview and the blurred photo (Wang et al. 2004: Gaussian window
//!   of σ = `ssim_sigma`, 1.5 mm, the `gaussian-blur` kind's kernel with mirrored borders,
//!   population moments, constants for a data range of 100, averaged over every pixel); the
//!   *floor* is the same SSIM for the colour map. The rule: the preview's SSIM is at least the
//!   floor plus `min_ssim_margin` (0): the blocks beyond the colour map must not make the print
//!   less like the photo than the flat colour map is;
//! - *blotches*: the 8-connected pieces where the preview is more than `blotch_darker` (20) L*
//!   darker than the blurred photo, of `blotch_min_area` to `blotch_max_area` (0.5-50 mm²), per
//!   100 cm² of print, at most `max_blotches` (15): dark spots the photo does not have;
//! - *region ΔE* (with the `regions` input, the semantic map on this raster): per named region,
//!   CIE76 between the preview's and the blurred photo's mean Lab over it; the worst at most
//!   `max_region_delta_e` (10).
//!
//! **Picture**: the preview, faded to half, with thin relief boxed in red, narrow slits in
//! blue, specks in orange, white loss filled cyan, the worst ΔE cells outlined yellow when the
//! ΔE rule fails and the shadow overlap of a failing wet block hatched magenta, blotches
//! outlined dark red, and a region over its ΔE limit dotted yellow.

mod colour;
mod geometry;
mod likeness;

use ndarray::{Array2, Array3};
use rayon::prelude::*;
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::color;
use crate::color::image_lab;
use crate::raster::Thin;
use crate::sheet::r6;
use colour::{blurred_lab, lab_at, mean_where};
use geometry::{pieces, wood_rules, Piece, Scale};

pub const KIND: NodeKind = NodeKind {
    name: "woodblock-check",
    version: 2,
    doc: "measures a woodblock set and its preview: thin relief and slits after spot compensation, specks, shadow share, ΔE against the photo and its floor, white loss, SSIM against its floor, blotches, region ΔE",
    inputs: &[
        PortSpec::new("blocks", PortType::Layers, "the `blocks` kind's wood blocks (meta role masking/wet/shadow/dry/detail)"),
        PortSpec::new(
            "preview",
            PortType::Image,
            "the `preview` kind's simulated print, its `unlabelled` output (the label is not on the print)",
        ),
        PortSpec::new("photo", PortType::Image, "the photograph the print reproduces"),
        PortSpec::new("color_map", PortType::Labels, "the colour map (palette index per pixel, with its colours)"),
        PortSpec::optional(
            "regions",
            PortType::Labels,
            "the semantic map on the blocks' raster (unwired: no region ΔE)",
        ),
    ],
    outputs: &[
        PortSpec::new("report", PortType::Data, "per rule value, limit, pass and places in mm; per block and in total"),
        PortSpec::new("picture", PortType::Image, "the preview, faded, with the problems marked"),
    ],
    params: &[
        ParamSpec {
            name: "min_relief",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(0.7)),
            unit: "mm",
            doc: "raised wood thinner than this (after spot compensation) breaks under the press",
        },
        ParamSpec {
            name: "min_slit",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(0.7)),
            unit: "mm",
            doc: "carved slits narrower than this (after spot compensation) fill with paint",
        },
        ParamSpec {
            name: "spot_compensation",
            ty: ParamType::Length { min: 0.0, max: 10.0 },
            default: Default::Length(Length::mm(0.05)),
            unit: "mm",
            doc: "as laser-export's: carved regions shrink by this much in the files (0: the design as drawn)",
        },
        ParamSpec {
            name: "check_step",
            ty: ParamType::Length { min: 0.01, max: 5.0 },
            default: Default::Length(Length::mm(0.15)),
            unit: "mm",
            doc: "the masks are upsampled by a whole factor to at most this step for the wood rules (the masks' own pixels are 0.25-0.45 mm at the thesis' scales)",
        },
        ParamSpec {
            name: "speck_area",
            ty: ParamType::Float { min: 0.0, max: 1.0e6 },
            default: Default::Float(1.0),
            unit: "mm²",
            doc: "a piece of raised wood smaller than this on the print is a speck",
        },
        ParamSpec {
            name: "max_speck_share",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.02),
            unit: "",
            doc: "the largest share of the pieces (over all blocks) that may be specks",
        },
        ParamSpec {
            name: "max_shadow_share",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.3),
            unit: "",
            doc: "the largest share of a wet colour block the shadow blocks may print over",
        },
        ParamSpec {
            name: "dark_margin",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(10.0),
            unit: "L*",
            doc: "the photo is dark (a shadow is due) where its blur is this much darker than the colour map",
        },
        ParamSpec {
            name: "blur_sigma",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(1.0)),
            unit: "mm",
            doc: "the Gaussian σ the photo is blurred by (in linear light) before it is compared",
        },
        ParamSpec {
            name: "max_delta_e_ratio",
            ty: ParamType::Float { min: 0.0, max: 1.0e3 },
            default: Default::Float(1.5),
            unit: "",
            doc: "the preview's mean ΔE may be at most this times the colour map's (the floor)",
        },
        ParamSpec {
            name: "cell",
            ty: ParamType::Length { min: 0.1, max: 1000.0 },
            default: Default::Length(Length::mm(5.0)),
            unit: "mm",
            doc: "the side of the squares the worst ΔE places are reported in",
        },
        ParamSpec {
            name: "dark_lightness",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(80.0),
            unit: "L*",
            doc: "paper left white where the blurred photo is darker than this is white loss",
        },
        ParamSpec {
            name: "max_white_loss",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.02),
            unit: "",
            doc: "the largest share of the print that may be white loss",
        },
        ParamSpec {
            name: "paper",
            ty: ParamType::Color,
            default: Default::Color([255, 255, 255]),
            unit: "",
            doc: "the paper's colour in the preview",
        },
        ParamSpec {
            name: "paper_tolerance",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(2.0),
            unit: "ΔE",
            doc: "a preview pixel this close (CIE76) to the paper is left paper-white",
        },
        ParamSpec {
            name: "ssim_sigma",
            ty: ParamType::Length { min: 0.01, max: 100.0 },
            default: Default::Length(Length::mm(1.5)),
            unit: "mm",
            doc: "σ of the SSIM's Gaussian window",
        },
        ParamSpec {
            name: "min_ssim_margin",
            ty: ParamType::Float { min: -1.0, max: 1.0 },
            default: Default::Float(0.0),
            unit: "",
            doc: "the preview's SSIM must be at least the colour map's plus this",
        },
        ParamSpec {
            name: "blotch_darker",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(20.0),
            unit: "L*",
            doc: "a blotch is where the preview is more than this darker than the blurred photo",
        },
        ParamSpec {
            name: "blotch_min_area",
            ty: ParamType::Float { min: 0.0, max: 1.0e6 },
            default: Default::Float(0.5),
            unit: "mm²",
            doc: "dark pieces smaller than this are not counted as blotches",
        },
        ParamSpec {
            name: "blotch_max_area",
            ty: ParamType::Float { min: 0.0, max: 1.0e6 },
            default: Default::Float(50.0),
            unit: "mm²",
            doc: "dark pieces larger than this are not counted as blotches",
        },
        ParamSpec {
            name: "max_blotches",
            ty: ParamType::Float { min: 0.0, max: 1.0e6 },
            default: Default::Float(15.0),
            unit: "per 100 cm²",
            doc: "the most blotches the print may have per 100 cm²",
        },
        ParamSpec {
            name: "max_region_delta_e",
            ty: ParamType::Float { min: 0.0, max: 1.0e3 },
            default: Default::Float(10.0),
            unit: "ΔE",
            doc: "every region's mean colour in the preview within this (CIE76) of the photo's",
        },
        ParamSpec {
            name: "max_places",
            ty: ParamType::Int { min: 0, max: 100_000 },
            default: Default::Int(20),
            unit: "",
            doc: "at most this many places are listed per rule (the counts are complete)",
        },
    ],
    run,
};

fn size_error(port: &str, what: &str, got: (usize, usize), want: (usize, usize)) -> NodeError {
    NodeError::new(format!(
        "{port} {what}is {}x{} px, the blocks are {}x{} px: all inputs must be the same size",
        got.1, got.0, want.1, want.0
    ))
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let blocks = inputs.layers("blocks")?;
    let preview = inputs.image("preview")?;
    let photo = inputs.image("photo")?;
    let cmap = inputs.labels("color_map")?;
    let first = blocks
        .first()
        .ok_or_else(|| NodeError::new("input \"blocks\" holds no block"))?;
    let (h, w) = first.mask.dim();
    if h == 0 || w == 0 {
        return Err(NodeError::new("the blocks are empty (0 px wide or high)"));
    }
    for l in blocks {
        if l.mask.dim() != (h, w) {
            return Err(size_error(
                "block",
                &format!("{:?} ", l.name),
                l.mask.dim(),
                (h, w),
            ));
        }
    }
    for (port, dim) in [
        ("preview", (preview.height(), preview.width())),
        ("photo", (photo.height(), photo.width())),
        ("color_map", cmap.labels.dim()),
    ] {
        if dim != (h, w) {
            return Err(size_error("input", &format!("{port:?} "), dim, (h, w)));
        }
    }
    if let Some(&bad) = cmap
        .labels
        .iter()
        .find(|&&l| l != UNLABELED && l as usize >= cmap.regions())
    {
        return Err(NodeError::new(format!(
            "input \"color_map\" has label {bad} but only {} colours",
            cmap.regions()
        )));
    }
    let regions = inputs
        .get("regions")
        .map(|_| inputs.labels("regions"))
        .transpose()?;
    if let Some(r) = regions.filter(|r| r.labels.dim() != (h, w)) {
        return Err(size_error("input", "\"regions\" ", r.labels.dim(), (h, w)));
    }
    let scale = ctx.scale_for(w, h);
    let s = Scale {
        px_per_mm: scale.px_per_mm,
    };
    let px = |name: &str| crate::sheet::length_px(params, name, scale);
    let (min_relief, min_slit, spot, step) = (
        px("min_relief")?,
        px("min_slit")?,
        px("spot_compensation")?,
        px("check_step")?,
    );
    if step <= 0.0 {
        return Err(NodeError::new("parameter \"check_step\" must be more than 0"));
    }
    let k = ((1.0 / step).ceil() as usize).max(1);
    // the colour maps (a few f32 per pixel) and, per block at a time, the fine rasters
    ctx.limits
        .check_raster("woodblock-check's colour maps", w as u64, h as u64, 64)?;
    ctx.limits.check_raster(
        "woodblock-check's upsampled blocks",
        (w * k) as u64,
        (h * k) as u64,
        32 * rayon::current_num_threads().min(blocks.len()) as u64,
    )?;
    let speck_px = params.float("speck_area")? * s.px_per_mm * s.px_per_mm;
    let max_places = params.int("max_places")? as usize;
    let kf = k as f64;
    // disk radii on the fine grid: the files widen raised wood and narrow slits by 2 spot
    let r_relief = (min_relief - 2.0 * spot) * kf / 2.0;
    let r_slit = if min_slit > 0.0 {
        (min_slit + 2.0 * spot) * kf / 2.0
    } else {
        0.0
    };
    let fine = Scale {
        px_per_mm: s.px_per_mm * kf,
    };
    let mut notes: Vec<String> = Vec::new();

    // ---- wood rules, pieces and specks, per block
    struct BlockResult {
        relief: Vec<Thin>,
        slits: Vec<Thin>,
        pieces: Vec<Piece>,
    }
    // progress: the blocks' wood rules to 0.8, the colour measures after
    let ruling = ctx.progress.part(0.0, 0.8);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<BlockResult> = blocks
        .par_iter()
        .map(|l| {
            let (relief, slits) = wood_rules(&l.mask, k, r_relief, r_slit);
            let result = BlockResult {
                relief,
                slits,
                pieces: pieces(&l.mask),
            };
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            ruling.steps(n, blocks.len());
            result
        })
        .collect();
    let place = |t: &Thin, block: &str, widen: f64, limit: f64| {
        json!({
            "block": block,
            "at_mm": fine.at(t.centre[0], t.centre[1]),
            "bbox_mm": [r6(fine.mm(t.bbox[0])), r6(fine.mm(t.bbox[1])), r6(fine.mm(t.bbox[2])), r6(fine.mm(t.bbox[3]))],
            "width_mm": r6((fine.mm(t.width) + widen).max(0.0)),
            "limit_mm": r6(s.mm(limit)),
        })
    };
    let wood_rule = |name: &str, limit: f64, widen: f64, pick: &dyn Fn(&BlockResult) -> &Vec<Thin>| {
        let mut places = Vec::new();
        let mut narrowest: Option<f64> = None;
        let mut per_block = Vec::new();
        for (l, r) in blocks.iter().zip(&results) {
            let thin = pick(r);
            per_block.push(thin.len());
            for t in thin {
                let wmm = (fine.mm(t.width) + widen).max(0.0);
                narrowest = Some(narrowest.map_or(wmm, |n: f64| n.min(wmm)));
                if places.len() < max_places {
                    places.push(place(t, &l.name, widen, limit));
                }
            }
        }
        let n: usize = per_block.iter().sum();
        (
            json!({
                "rule": name,
                "limit_mm": r6(s.mm(limit)),
                "spot_compensation_mm": r6(s.mm(spot)),
                "value": n,
                "narrowest_mm": narrowest.map(r6),
                "pass": n == 0,
                "places": places,
                "places_left_off": n.saturating_sub(max_places),
            }),
            per_block,
        )
    };
    let (relief_json, relief_counts) = wood_rule("min_relief", min_relief, s.mm(2.0 * spot), &|r| &r.relief);
    let (slit_json, slit_counts) = wood_rule("min_slit", min_slit, -s.mm(2.0 * spot), &|r| &r.slits);
    if r_relief <= 0.0 && min_relief > 0.0 {
        notes.push("min_relief is at most twice the spot compensation: raised wood not checked".into());
    }

    let total_pieces: usize = results.iter().map(|r| r.pieces.len()).sum();
    let is_speck = |p: &Piece| (p.pixels as f64) < speck_px;
    let total_specks: usize = results
        .iter()
        .map(|r| r.pieces.iter().filter(|p| is_speck(p)).count())
        .sum();
    let max_speck_share = params.float("max_speck_share")?;
    let speck_share = if total_pieces == 0 {
        0.0
    } else {
        total_specks as f64 / total_pieces as f64
    };
    let mut speck_places = Vec::new();
    for (l, r) in blocks.iter().zip(&results) {
        for p in r.pieces.iter().filter(|p| is_speck(p)) {
            if speck_places.len() < max_places {
                speck_places.push(json!({
                    "block": l.name,
                    "at_mm": s.at(p.centre[0], p.centre[1]),
                    "area_mm2": r6(p.pixels as f64 / (s.px_per_mm * s.px_per_mm)),
                }));
            }
        }
    }
    let speck_json = json!({
        "rule": "max_speck_share",
        "speck_area_mm2": r6(params.float("speck_area")?),
        "pieces": total_pieces,
        "specks": total_specks,
        "value": r6(speck_share),
        "limit": r6(max_speck_share),
        "pass": speck_share <= max_speck_share,
        "places": speck_places,
        "places_left_off": total_specks.saturating_sub(max_places),
    });

    // ---- colour: blurred photo, ΔE maps
    let sigma = px("blur_sigma")?;
    let target = blurred_lab(photo, sigma);
    let prev_lab = image_lab(preview);
    let region_lab: Vec<[f64; 3]> = cmap.colors.iter().map(|&c| color::srgb8_to_lab(c)).collect();
    let de_preview = Array2::from_shape_fn((h, w), |(y, x)| {
        color::delta_e76(lab_at(&prev_lab, y, x), lab_at(&target, y, x)) as f32
    });
    let de_floor = Array2::from_shape_fn((h, w), |(y, x)| match cmap.labels[[y, x]] {
        UNLABELED => 0.0,
        l => color::delta_e76(region_lab[l as usize], lab_at(&target, y, x)) as f32,
    });
    let labelled = |y: usize, x: usize| cmap.labels[[y, x]] != UNLABELED;
    let unlabelled = cmap.labels.iter().filter(|&&l| l == UNLABELED).count();
    if unlabelled > 0 {
        notes.push(format!(
            "{unlabelled} pixels of the colour map have no colour: the floor is over the others"
        ));
    }
    let mean_preview = mean_where(&de_preview, |_, _| true).unwrap_or(0.0);
    let mean_floor = mean_where(&de_floor, labelled).unwrap_or(0.0);
    let max_ratio = params.float("max_delta_e_ratio")?;
    let ratio = if mean_floor > 0.0 {
        Some(mean_preview / mean_floor)
    } else {
        None
    };
    let de_pass = match ratio {
        Some(r) => r <= max_ratio,
        None => mean_preview == 0.0,
    };
    // the worst cells: preview mean minus floor mean, largest first (ties in raster order)
    let cell = (px("cell")?.round() as usize).max(1);
    let (ny, nx) = (h.div_ceil(cell), w.div_ceil(cell));
    let mut cells: Vec<(f64, f64, f64, usize, usize)> = (0..ny * nx)
        .into_par_iter()
        .map(|i| {
            let (cy, cx) = (i / nx, i % nx);
            let (y0, x0) = (cy * cell, cx * cell);
            let (y1, x1) = ((y0 + cell).min(h), (x0 + cell).min(w));
            let (mut sp, mut sf, mut n) = (0.0, 0.0, 0usize);
            for y in y0..y1 {
                for x in x0..x1 {
                    sp += de_preview[[y, x]] as f64;
                    sf += de_floor[[y, x]] as f64;
                    n += 1;
                }
            }
            let n = n.max(1) as f64;
            (sp / n - sf / n, sp / n, sf / n, cy, cx)
        })
        .collect();
    cells.sort_by(|a, b| b.0.total_cmp(&a.0).then((a.3, a.4).cmp(&(b.3, b.4))));
    let worst_cells: Vec<_> = cells.iter().take(max_places).copied().collect();
    let de_json = json!({
        "rule": "max_delta_e_ratio",
        "blur_sigma_mm": r6(s.mm(sigma)),
        "preview_delta_e": r6(mean_preview),
        "floor_delta_e": r6(mean_floor),
        "value": ratio.map(r6),
        "limit": r6(max_ratio),
        "pass": de_pass,
        "cell_mm": r6(s.mm(cell as f64)),
        "places": worst_cells.iter().map(|&(_, p, f, cy, cx)| json!({
            "at_mm": s.at((cx * cell) as f64 + (cell.min(w - cx * cell)) as f64 / 2.0, (cy * cell) as f64 + (cell.min(h - cy * cell)) as f64 / 2.0),
            "preview_delta_e": r6(p),
            "floor_delta_e": r6(f),
        })).collect::<Vec<_>>(),
    });

    // ---- white loss
    let paper = color::srgb8_to_lab(params.color("paper")?);
    let tol = params.float("paper_tolerance")?;
    let dark_l = params.float("dark_lightness")?;
    let dark = Array2::from_shape_fn((h, w), |(y, x)| (target[[y, x, 0]] as f64) < dark_l);
    let loss = Array2::from_shape_fn((h, w), |(y, x)| {
        dark[[y, x]] && color::delta_e76(lab_at(&prev_lab, y, x), paper) <= tol
    });
    let loss_px = loss.iter().filter(|&&b| b).count();
    let dark_px = dark.iter().filter(|&&b| b).count();
    let max_loss = params.float("max_white_loss")?;
    let loss_share = loss_px as f64 / (w * h) as f64;
    let mut loss_pieces = pieces(&loss);
    loss_pieces.sort_by_key(|p| std::cmp::Reverse(p.pixels));
    let white_json = json!({
        "rule": "max_white_loss",
        "dark_lightness": r6(dark_l),
        "pixels": loss_px,
        "value": r6(loss_share),
        "share_of_dark": if dark_px == 0 { 0.0 } else { r6(loss_px as f64 / dark_px as f64) },
        "limit": r6(max_loss),
        "pass": loss_share <= max_loss,
        "places": loss_pieces.iter().take(max_places).map(|p| json!({
            "at_mm": s.at(p.centre[0], p.centre[1]),
            "area_mm2": r6(p.pixels as f64 / (s.px_per_mm * s.px_per_mm)),
        })).collect::<Vec<_>>(),
        "places_left_off": loss_pieces.len().saturating_sub(max_places),
    });

    // ---- likeness: SSIM of L* against the colour map's, blotches, region ΔE
    let target_l = color::lightness_of(&target);
    let preview_l = color::lightness_of(&prev_lab);
    let cmap_l = Array2::from_shape_fn((h, w), |(y, x)| match cmap.labels[[y, x]] {
        UNLABELED => target_l[[y, x]],
        l => region_lab[l as usize][0] as f32,
    });
    let ssim_sigma = px("ssim_sigma")?;
    let (ssim_preview, ssim_floor) = rayon::join(
        || likeness::ssim(&preview_l, &target_l, ssim_sigma),
        || likeness::ssim(&cmap_l, &target_l, ssim_sigma),
    );
    let ssim_margin = params.float("min_ssim_margin")?;
    let ssim_pass = ssim_preview >= ssim_floor + ssim_margin;
    let ssim_json = json!({
        "rule": "min_ssim_margin",
        "sigma_mm": r6(s.mm(ssim_sigma)),
        "value": r6(ssim_preview),
        "floor": r6(ssim_floor),
        "above_floor": r6(ssim_preview - ssim_floor),
        "limit": r6(ssim_margin),
        "pass": ssim_pass,
    });
    let mm2 = s.px_per_mm * s.px_per_mm;
    let blotch_list = likeness::blotches(
        &preview_l,
        &target_l,
        params.float("blotch_darker")?,
        params.float("blotch_min_area")? * mm2,
        params.float("blotch_max_area")? * mm2,
    );
    let print_cm2 = (w * h) as f64 / mm2 / 100.0;
    let blotch_density = blotch_list.len() as f64 * 100.0 / print_cm2;
    let max_blotches = params.float("max_blotches")?;
    let blotch_pass = blotch_density <= max_blotches;
    let mut by_size: Vec<&Piece> = blotch_list.iter().collect();
    by_size.sort_by_key(|p| std::cmp::Reverse(p.pixels));
    let blotch_json = json!({
        "rule": "max_blotches",
        "darker": r6(params.float("blotch_darker")?),
        "area_mm2": [r6(params.float("blotch_min_area")?), r6(params.float("blotch_max_area")?)],
        "count": blotch_list.len(),
        "value": r6(blotch_density),
        "limit": r6(max_blotches),
        "pass": blotch_pass,
        "places": by_size.iter().take(max_places).map(|p| json!({
            "at_mm": s.at(p.centre[0], p.centre[1]),
            "area_mm2": r6(p.pixels as f64 / mm2),
        })).collect::<Vec<_>>(),
        "places_left_off": blotch_list.len().saturating_sub(max_places),
    });
    let max_region_de = params.float("max_region_delta_e")?;
    let region_list = regions.map(|r| likeness::region_colours(&r.labels, &prev_lab, &target));
    let worst_region = region_list.as_ref().and_then(|l| {
        l.iter()
            .max_by(|a, b| a.delta_e.total_cmp(&b.delta_e).then(b.label.cmp(&a.label)))
    });
    let region_name = |l: u32| {
        regions
            .and_then(|r| r.names.get(l as usize).cloned())
            .unwrap_or_else(|| format!("region {l}"))
    };
    let failing_regions: Vec<u32> = region_list
        .iter()
        .flatten()
        .filter(|r| r.delta_e > max_region_de)
        .map(|r| r.label)
        .collect();
    let regions_pass = failing_regions.is_empty();
    let region_json = match &region_list {
        None => Json::Null,
        Some(list) => json!({
            "rule": "max_region_delta_e",
            "value": worst_region.map(|r| r6(r.delta_e)),
            "worst": worst_region.map(|r| region_name(r.label)),
            "limit": r6(max_region_de),
            "pass": regions_pass,
            "regions": list.iter().map(|r| json!({
                "region": region_name(r.label),
                "label": r.label,
                "area_mm2": r6(r.pixels as f64 / mm2),
                "at_mm": s.at(r.centre[0], r.centre[1]),
                "preview_lab": r.print.map(r6),
                "photo_lab": r.photo.map(r6),
                "delta_e": r6(r.delta_e),
                "pass": r.delta_e <= max_region_de,
            })).collect::<Vec<_>>(),
        }),
    };
    if region_list.is_none() {
        notes.push("no regions input: region ΔE not measured".into());
    }

    // ---- shadow share per wet colour block
    let mut shadow = Array2::from_elem((h, w), false);
    for l in blocks.iter().filter(|l| l.role() == Some("shadow")) {
        shadow.zip_mut_with(&l.mask, |a, &b| *a |= b);
    }
    let margin = params.float("dark_margin")?;
    let photo_dark = Array2::from_shape_fn((h, w), |(y, x)| match cmap.labels[[y, x]] {
        UNLABELED => false,
        l => (target[[y, x, 0]] as f64) < region_lab[l as usize][0] - margin,
    });
    let max_shadow = params.float("max_shadow_share")?;
    let mut shadow_blocks = Vec::new();
    let mut failing_wet = Vec::new();
    let mut worst_shadow: Option<(f64, String)> = None;
    for (i, l) in blocks.iter().enumerate().filter(|(_, l)| l.role() == Some("wet")) {
        // the block's own colours: a pixel of one of them is dark against that colour's
        // paint; one the block reaches by overlap (dilate), against the block's lightest
        let own: Vec<usize> = l
            .meta
            .get("paints")
            .and_then(|p| p.as_array())
            .map(|ps| {
                ps.iter()
                    .filter_map(|p| p.get("color").and_then(|c| c.as_u64()))
                    .map(|c| c as usize)
                    .filter(|&c| c < region_lab.len())
                    .collect()
            })
            .unwrap_or_default();
        let lightest = own
            .iter()
            .map(|&c| region_lab[c][0])
            .fold(f64::NEG_INFINITY, f64::max);
        let (mut n, mut under, mut darkn, mut sx, mut sy) = (0usize, 0usize, 0usize, 0.0, 0.0);
        for ((y, x), &m) in l.mask.indexed_iter() {
            if m {
                n += 1;
                if shadow[[y, x]] {
                    under += 1;
                    sx += x as f64 + 0.5;
                    sy += y as f64 + 0.5;
                }
                let label = cmap.labels[[y, x]];
                let dark = if own.is_empty() || own.contains(&(label as usize)) {
                    photo_dark[[y, x]]
                } else {
                    (target[[y, x, 0]] as f64) < lightest - margin
                };
                darkn += dark as usize;
            }
        }
        let share = if n == 0 { 0.0 } else { under as f64 / n as f64 };
        let dark_share = if n == 0 { 0.0 } else { darkn as f64 / n as f64 };
        let pass = share <= max_shadow || share <= dark_share;
        if !pass {
            failing_wet.push(i);
        }
        if worst_shadow.as_ref().is_none_or(|(v, _)| share > *v) {
            worst_shadow = Some((share, l.name.clone()));
        }
        shadow_blocks.push(json!({
            "block": l.name,
            "pixels": n,
            "under_shadow": under,
            "value": r6(share),
            "photo_dark_share": r6(dark_share),
            "at_mm": if under > 0 { s.at(sx / under as f64, sy / under as f64) } else { Json::Null },
            "pass": pass,
        }));
    }
    if shadow_blocks.is_empty() {
        notes.push("no block with role wet: shadow share not measured".into());
    }
    let shadow_json = json!({
        "rule": "max_shadow_share",
        "limit": r6(max_shadow),
        "dark_margin": r6(margin),
        "value": worst_shadow.as_ref().map(|(v, _)| r6(*v)),
        "worst": worst_shadow.as_ref().map(|(_, n)| n.clone()),
        "pass": failing_wet.is_empty(),
        "violations": failing_wet.len(),
        "blocks": shadow_blocks,
    });

    // ---- per block summary and totals
    let per_block: Vec<Json> = blocks
        .iter()
        .zip(&results)
        .enumerate()
        .map(|(i, (l, r))| {
            let specks = r.pieces.iter().filter(|p| is_speck(p)).count();
            json!({
                "name": l.name,
                "role": l.role().unwrap_or(""),
                "order": l.meta.get("order").cloned().unwrap_or(Json::Null),
                "area_mm2": r6(l.mask.iter().filter(|&&b| b).count() as f64 / (s.px_per_mm * s.px_per_mm)),
                "thin_relief": relief_counts[i],
                "narrow_slits": slit_counts[i],
                "pieces": r.pieces.len(),
                "specks": specks,
                "pass": relief_counts[i] == 0 && slit_counts[i] == 0,
            })
        })
        .collect();
    let wood_violations: usize = relief_counts.iter().sum::<usize>() + slit_counts.iter().sum::<usize>();
    let pass = wood_violations == 0
        && speck_json["pass"] == json!(true)
        && de_pass
        && white_json["pass"] == json!(true)
        && failing_wet.is_empty()
        && ssim_pass
        && blotch_pass
        && regions_pass;
    let report = json!({
        "size_px": [w, h],
        "px_per_mm": r6(s.px_per_mm),
        "size_mm": [r6(s.mm(w as f64)), r6(s.mm(h as f64))],
        "check_step_mm": r6(fine.mm(1.0)),
        "blocks": per_block,
        "min_relief": relief_json,
        "min_slit": slit_json,
        "specks": speck_json,
        "shadow_share": shadow_json,
        "delta_e": de_json,
        "white_loss": white_json,
        "ssim": ssim_json,
        "blotches": blotch_json,
        "region_delta_e": region_json,
        "total": {
            "blocks": blocks.len(),
            "wood_violations": wood_violations,
            "pieces": total_pieces,
            "specks": total_specks,
            "preview_delta_e": r6(mean_preview),
            "floor_delta_e": r6(mean_floor),
            "white_loss": r6(loss_share),
            "worst_shadow_share": worst_shadow.as_ref().map(|(v, _)| r6(*v)),
            "ssim": r6(ssim_preview),
            "ssim_floor": r6(ssim_floor),
            "blotches_per_100cm2": r6(blotch_density),
            "worst_region_delta_e": worst_region.map(|r| r6(r.delta_e)),
            "pass": pass,
        },
        "notes": notes,
        "pass": pass,
    });

    // ---- picture
    let mut rgb = preview.rgb.mapv(|v| 0.5 + 0.5 * v.clamp(0.0, 1.0));
    let put = |rgb: &mut Array3<f32>, y: usize, x: usize, c: [f32; 3]| {
        for k in 0..3 {
            rgb[[y, x, k]] = c[k];
        }
    };
    for &i in &failing_wet {
        for ((y, x), &m) in blocks[i].mask.indexed_iter() {
            if m && shadow[[y, x]] && (x + y) % 4 == 0 {
                put(&mut rgb, y, x, [0.85, 0.1, 0.75]);
            }
        }
    }
    for ((y, x), &b) in loss.indexed_iter() {
        if b {
            put(&mut rgb, y, x, [0.0, 0.75, 0.9]);
        }
    }
    let line = 1;
    // an outlined box, pixel edges (x0, y0, x1, y1), grown by `grow` px
    let outline = |rgb: &mut Array3<f32>, b: [f64; 4], grow: usize, c: [f32; 3]| {
        let g = grow as f64;
        let x0 = (b[0] - g).floor().max(0.0) as usize;
        let y0 = (b[1] - g).floor().max(0.0) as usize;
        let x1 = ((b[2] + g).ceil() as usize).min(w);
        let y1 = ((b[3] + g).ceil() as usize).min(h);
        for y in y0..y1 {
            for x in x0..x1 {
                if x < x0 + line || x + line >= x1 || y < y0 + line || y + line >= y1 {
                    put(rgb, y, x, c);
                }
            }
        }
    };
    if !de_pass {
        for &(_, _, _, cy, cx) in &worst_cells {
            let b = [
                (cx * cell) as f64,
                (cy * cell) as f64,
                ((cx + 1) * cell) as f64,
                ((cy + 1) * cell) as f64,
            ];
            outline(&mut rgb, b, 0, [0.95, 0.8, 0.0]);
        }
    }
    for r in &results {
        for p in r.pieces.iter().filter(|p| is_speck(p)) {
            let b = p.bbox.map(|v| v as f64);
            outline(&mut rgb, b, 1, [1.0, 0.5, 0.0]);
        }
    }
    if let (Some(r), false) = (regions, failing_regions.is_empty()) {
        for ((y, x), &l) in r.labels.indexed_iter() {
            if (x % 3 == 0 && y % 3 == 0) && failing_regions.contains(&l) {
                put(&mut rgb, y, x, [0.95, 0.85, 0.0]);
            }
        }
    }
    for p in &blotch_list {
        outline(&mut rgb, p.bbox.map(|v| v as f64), 1, [0.55, 0.0, 0.1]);
    }
    let to_mask = |b: [f64; 4]| b.map(|v| v / kf);
    for r in &results {
        for t in &r.slits {
            outline(&mut rgb, to_mask(t.bbox), 0, [0.1, 0.2, 0.95]);
        }
        for t in &r.relief {
            outline(&mut rgb, to_mask(t.bbox), 0, [0.9, 0.05, 0.05]);
        }
    }
    Ok(Outputs::from([
        ("report", Value::Data(report)),
        ("picture", Value::Image(Image { rgb, alpha: None })),
    ]))
}

#[cfg(test)]
mod tests;

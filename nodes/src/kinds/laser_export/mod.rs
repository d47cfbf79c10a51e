//! `laser-export`: turns woodblock masks and tactile drawings into the files a laser cutter,
//! its software or a swell-paper printer takes: SVG and PDF in millimetres at 1:1, and PNG
//! at the device resolution, with the fabrication rules checked (thesis 3.3, 3.4.3, 3.6.2,
//! 4.5).
//!
//! **Input.** Either `layers` (one layer per woodblock or per element of a tactile sheet,
//! `meta.role` optionally `masking`, `wet`, `dry`, `shadow` or `detail`) or a single `mask`.
//! A mask's true pixels are where the block prints (raised wood, the paint's region) or what
//! is raised on the tactile sheet. Its physical size comes from the recipe's `[print]`; the
//! print is centred on the block (or sheet) of `block_width_mm` x `block_height_mm`, the
//! same origin for every block, so blocks pushed into one corner jig print in register. By
//! default a woodblock is the print plus `margin_mm` (5 mm) on each side, rounded up to whole
//! millimetres: a square print 200 mm wide is a 210 x 210 mm block (the thesis' fixed
//! 200 x 150 mm blocks, 240 x 160 for Marilyn, 3.4.2, are values to set); a tactile sheet is
//! the print.
//!
//! **Conventions.** In woodblock files black is carved (removed) wood, as in the thesis'
//! cut patterns: the inside of the print where the mask is false. The margin outside the
//! print stays uncut wood (it bears the press evenly and is not painted). Woodblocks are
//! mirrored left to right by default (a stamp prints mirror-wise; `mirror = "no"` turns it
//! off). On tactile sheets black is raised, nothing is mirrored.
//!
//! **Outlines.** Masks are traced with potrace's algorithm ([`crate::trace`]): smooth
//! Béziers with corners kept and speckles of at most `speckle_area` removed. The black
//! regions are then shrunk by `spot_compensation` (the laser spot burns that much beyond
//! the pattern) by offsetting the traced polygon before smoothing; edges on the block's own
//! border are not moved. With `fix = true` detail lines are thickened by `thicken_details`
//! (the thesis' 0.2 mm offset path): on woodblocks the raised wood of layers whose role is
//! `detail` or unset, on tactile sheets every element.
//!
//! **Outputs.**
//! - `svg`: one document the size of the block (`width`/`height` in mm, `viewBox` in mm),
//!   one `<g id="...">` per layer (an Inkscape layer with the layer's name and role) filled
//!   black with the non-zero rule (holes run the other way), and a `registration` group.
//! - `pdf`: vector, 1:1, MediaBox the block size in points; woodblocks one page per block,
//!   a tactile sheet one page with every element.
//! - `png`: 1 bit per pixel at `dpcm` dots per cm with that resolution in its pHYs chunk:
//!   the first (or only) block for woodblocks, the whole sheet for tactile; `rasters`
//!   holds every layer's raster at the same resolution as masks true = white, so the PNGs
//!   `--out` writes (`<node>.rasters/<layer>.png`) are black where the PNG is.
//! - `checks`: the fabrication-rule report, JSON. Every violation has its position in mm:
//!   `at_mm` in the design (from the print's top-left corner, as in the mask, unmirrored)
//!   and `on_block_mm` in the file (from the block's top-left, mirrored as the file is).
//!   Rules: woodblocks, raised wood thinner than `min_wood_feature` (it breaks under the
//!   press); tactile sheets, raised lines thinner than `min_line` and gaps between distinct
//!   elements under `min_gap` (the parts: layers sharing `meta.part`, as `tactile-check`
//!   groups them, so a part's outline and its own texture are one element; layers without
//!   one each stand alone; the connected parts of a lone mask). The device's settings (laser,
//!   resolution, power and speed: the thesis' for each purpose unless set) are recorded
//!   under `device`. What was fixed
//!   is listed under `fixed` with where it was. The rules are checked on the traced
//!   outlines (before spot compensation, after any fix) rasterised every `check_step`:
//!   thin features are the parts that an opening with a disk of the limit's diameter
//!   removes and that lie farther than its radius (tactile sheets: twice its diameter) from
//!   what it keeps (so the rounded-off tips of convex corners down to 60° do not count, on a
//!   tactile sheet down to about 30°, as `tactile-check` spares tips), the limit less `check_tolerance`
//!   (on tactile sheets one step, in the design's favour: a 0.5 mm line slanted across the
//!   grid measures up to a step thinner than it is); widths and gaps are measured
//!   between pixel centres, to within a step. Woodblock layers give their `pdf_page`; the
//!   jig's geometry is under `jig`.
//! - `jig`: the registration corner as a cut file (`jig.rs`: an L-shaped fence whose inner
//!   edges are the block's sides, 25 mm wide arms, cut twice from the 13 mm plywood); for a
//!   tactile sheet an empty sheet. The names `--out` gives these files are in
//!   [`crate::cut_files`], which `print-plan` uses to name them.
//!
//! **Registration.** `corner-marks`: engraved L marks (5 mm arms, 0.5 mm wide, 1 mm outside
//! each corner of the print; they need 1.5 mm of margin, on woodblocks plus
//! `min_wood_feature` so the wood outside them holds). `frame`: the block's outline as a
//! red hairline (the vector-cut convention of laser drivers) so every block is cut to the
//! same size for the alignment corner; vector files only. `marks-and-frame`: both. `auto`:
//! on woodblocks marks and frame (the jig registers the blocks by their cut edges), the
//! frame alone when the marks do not fit; nothing on tactile sheets.

use ndarray::Array2;
use rayon::prelude::*;
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::raster::{self, components, thin_parts, Thin, Ties};
use crate::sheet::xml_escape;

mod checks;
mod jig;
mod pixels;
mod vector;

use crate::trace::{self, Frozen, Outline, Point, Segment, TurnPolicy};
use checks::check;
use pixels::write_rasters;
use vector::{write_pdf, write_svg};

pub const KIND: NodeKind = NodeKind {
    name: "laser-export",
    version: 5,
    doc: "cut, engrave and print files (SVG, PDF, PNG) of woodblocks or a tactile sheet, with the fabrication rules checked",
    inputs: &[
        PortSpec::optional("layers", PortType::Layers, "the woodblocks of a print, or the elements of a tactile sheet"),
        PortSpec::optional("mask", PortType::Mask, "a single block or sheet, instead of layers"),
    ],
    outputs: &[
        PortSpec::new("svg", PortType::Vector, "the outlines in mm, one group per layer"),
        PortSpec::new("pdf", PortType::Document, "vector PDF at 1:1, a page per block (one page for a sheet)"),
        PortSpec::new("png", PortType::Document, "raster at the device resolution: the first block, or the sheet"),
        PortSpec::new("rasters", PortType::Layers, "every layer at the device resolution, true = white (written black = carved or raised, as the png)"),
        PortSpec::new("checks", PortType::Data, "the fabrication-rule report: violations with positions in mm, fixes"),
        PortSpec::new("jig", PortType::Vector, "woodblocks: the registration corner (an L-shaped fence) as a cut file; tactile: an empty sheet"),
    ],
    params: &[
        ParamSpec {
            name: "purpose",
            ty: ParamType::Choice(&["woodblock", "tactile"]),
            default: Default::Choice("woodblock"),
            unit: "",
            doc: "woodblock: black is carved wood, mirrored; tactile: black is raised, not mirrored",
        },
        ParamSpec {
            name: "mirror",
            ty: ParamType::Choice(&["auto", "yes", "no"]),
            default: Default::Choice("auto"),
            unit: "",
            doc: "mirror left to right; auto mirrors woodblocks (a stamp prints mirror-wise) and not tactile sheets",
        },
        ParamSpec {
            name: "block_width_mm",
            ty: ParamType::Float { min: 1.0, max: 5000.0 },
            default: Default::Auto,
            unit: "mm",
            doc: "the width of the block (or sheet), the print centred on it; auto: a woodblock is the print plus margin_mm on each side, rounded up to whole mm (the thesis' blocks: 200 x 150 mm, Marilyn 240 x 160), a tactile sheet the print (1:1 on the paper)",
        },
        ParamSpec {
            name: "block_height_mm",
            ty: ParamType::Float { min: 1.0, max: 5000.0 },
            default: Default::Auto,
            unit: "mm",
            doc: "the height of the block (or sheet); auto as block_width_mm",
        },
        ParamSpec {
            name: "margin_mm",
            ty: ParamType::Length { min: 0.0, max: 500.0 },
            default: Default::Length(Length::mm(5.0)),
            unit: "mm",
            doc: "uncut wood around the print on an auto-sized woodblock: the corner marks need 1 + 0.5 + min_wood_feature (2.2) mm, the rest keeps the edges that bear against the jig and the press solid",
        },
        ParamSpec {
            name: "dpcm",
            ty: ParamType::Float { min: 1.0, max: 2000.0 },
            default: Default::Auto,
            unit: "dots/cm",
            doc: "the raster resolution of the device; auto: 170 for woodblocks (the thesis' Laser Pro Spirit GLS), 118.11 (300 dpi) for tactile sheets",
        },
        ParamSpec {
            name: "spot_compensation",
            ty: ParamType::Length { min: 0.0, max: 10.0 },
            default: Default::Auto,
            unit: "mm",
            doc: "black regions are shrunk by this much, the laser spot's radius; auto: 0.05 mm for woodblocks (thesis 3.3), 0 for tactile sheets (raised paper is not carved away)",
        },
        ParamSpec {
            name: "power_percent",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Auto,
            unit: "%",
            doc: "the laser power recorded in the checks; auto: the thesis' 90% (woodblocks, Laser Pro Spirit GLS, 100 W) or 12-15% of a 60 W Epilog (tactile), as 13.5",
        },
        ParamSpec {
            name: "speed_percent",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Auto,
            unit: "%",
            doc: "the laser speed recorded in the checks; auto: the thesis' 35% (woodblocks) or 100% (tactile)",
        },
        ParamSpec {
            name: "min_wood_feature",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(0.7)),
            unit: "mm",
            doc: "raised wood thinner than this breaks under the press (woodblocks)",
        },
        ParamSpec {
            name: "thicken_details",
            ty: ParamType::Length { min: 0.0, max: 10.0 },
            default: Default::Length(Length::mm(0.2)),
            unit: "mm",
            doc: "with fix, detail lines grow by this much on each side",
        },
        ParamSpec {
            name: "fix",
            ty: ParamType::Bool,
            default: Default::Bool(false),
            unit: "",
            doc: "thicken detail lines (woodblock layers with role detail or none, every tactile element)",
        },
        ParamSpec {
            name: "min_line",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "raised lines thinner than this are not felt (tactile sheets)",
        },
        ParamSpec {
            name: "min_gap",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(3.0)),
            unit: "mm",
            doc: "distinct elements closer than this feel like one (tactile sheets)",
        },
        ParamSpec {
            name: "vertices",
            ty: ParamType::Choice(&["auto", "adjusted", "on-pixels"]),
            default: Default::Choice("auto"),
            unit: "",
            doc: "the traced outline: adjusted (potrace: polygon vertices within half a pixel of the boundary, then curves; smoother, but a line a few pixels wide can lose a pixel of width and a gap a fraction of one) or on-pixels (the pixels' exact boundary, every turn a corner: filled again it is the mask); auto: on-pixels, so what the masks' makers measured is what is cut (the `blocks` kind meets the wood rule pixel for pixel, smoothing would cut a 2-px diagonal band under 0.7 mm; a tactile sheet's 0.5 mm lines and 3 mm gaps must survive exactly; the thesis too sent its pixel images to the laser)",
        },
        ParamSpec {
            name: "check_tolerance",
            ty: ParamType::Length { min: 0.0, max: 5.0 },
            default: Default::Auto,
            unit: "mm",
            doc: "measurement slack in the design's favour for the thin-feature rule (widths on the check grid are good to about a step); auto: one check step on tactile sheets (a 0.5 mm line slanted across the grid measures up to a step thinner, while a 0.4 mm line still fails), 0 on woodblocks",
        },
        ParamSpec {
            name: "speckle_area",
            ty: ParamType::Float { min: 0.0, max: 1.0e6 },
            default: Default::Float(0.125),
            unit: "mm²",
            doc: "specks and pinholes of at most this area are dropped (potrace's turdsize; 2 px at 4 px/mm)",
        },
        ParamSpec {
            name: "alphamax",
            ty: ParamType::Float { min: 0.0, max: 1.34 },
            default: Default::Float(1.0),
            unit: "",
            doc: "potrace's corner threshold: 0 keeps every vertex a corner, 1.34 smooths them all",
        },
        ParamSpec {
            name: "turnpolicy",
            ty: ParamType::Choice(&["minority", "majority", "black", "white", "left", "right"]),
            default: Default::Choice("minority"),
            unit: "",
            doc: "how pixels touching only at a corner are traced: joined if their colour is the local minority, ...",
        },
        ParamSpec {
            name: "registration",
            ty: ParamType::Choice(&["auto", "corner-marks", "frame", "marks-and-frame", "none"]),
            default: Default::Choice("auto"),
            unit: "",
            doc: "engraved corner marks, the block outline as a cut line, both, or nothing; auto: woodblocks marks and frame (the frame cuts every block to the size the jig holds), the frame alone when the marks do not fit; tactile sheets nothing",
        },
        ParamSpec {
            name: "check_step",
            ty: ParamType::Length { min: 0.01, max: 5.0 },
            default: Default::Length(Length::mm(0.1)),
            unit: "mm",
            doc: "the rules are checked on the outlines rasterised at this step",
        },
    ],
    run,
};

/// Corner marks: arm length, width and distance from the print, in mm.
const MARK_ARM: f64 = 5.0;
const MARK_WIDTH: f64 = 0.5;
const MARK_OFFSET: f64 = 1.0;
/// The Laser Pro Spirit GLS' 170 dots/cm and its 0.05 mm spot radius (thesis 3.3, 3.4.3).
const GLS_DPCM: f64 = 170.0;
const THESIS_SPOT_MM: f64 = 0.05;
/// Tactile sheets at 300 dpi, a usual engraving resolution (the thesis gives none): 0.085 mm
/// dots, six across a 0.5 mm line.
const TACTILE_DPCM: f64 = 300.0 / 2.54;
/// The frame's stroke width in mm: a hairline, cut rather than engraved.
const FRAME_STROKE: f64 = 0.01;
/// The registration jig: the width of the fence's two arms, in mm.
const JIG_ARM: f64 = 25.0;
/// The thickness of the plywood (blocks, board and jig), thesis 3.6.4.
const PLYWOOD_MM: f64 = 13.0;
/// How far flattened curves may stray from the true ones, in mm.
const FLATNESS: f64 = 0.002;

/// Everything fixed for the run, lengths in mm of the print.
struct Setup {
    woodblock: bool,
    mirror: bool,
    block: [f64; 2],
    print: [f64; 2],
    origin: [f64; 2],
    px_per_mm: f64,
    dpcm: f64,
    spot: f64,
    device: Device,
    thicken: f64,
    fix: bool,
    min_wood: f64,
    min_line: f64,
    min_gap: f64,
    step: f64,
    /// Slack in the design's favour on the thin-feature rule, mm.
    tolerance: f64,
    /// Outlines are the pixels' exact boundary (no potrace polygon or curves).
    lattice: bool,
    frozen: Frozen,
    marks: Vec<[f64; 4]>,
    frame: bool,
    registration: &'static str,
    notes: Vec<String>,
}

impl Setup {
    /// From mask pixels to block millimetres in the design (unmirrored) frame.
    fn to_block(&self, p: Point) -> Point {
        [
            self.origin[0] + p[0] / self.px_per_mm,
            self.origin[1] + p[1] / self.px_per_mm,
        ]
    }
    /// From the design frame to the file frame.
    fn to_file(&self, p: Point) -> Point {
        if self.mirror {
            [self.block[0] - p[0], p[1]]
        } else {
            p
        }
    }
    fn rect_to_file(&self, r: [f64; 4]) -> [f64; 4] {
        if self.mirror {
            [self.block[0] - r[2], r[1], self.block[0] - r[0], r[3]]
        } else {
            r
        }
    }
}

/// One traced layer.
struct Traced {
    name: String,
    id: String,
    meta: Json,
    role: Option<String>,
    /// The file's outlines: block mm, file frame, spot-compensated.
    fabricate: Vec<Outline>,
    /// The design after any fix, block mm, design frame: what the rules are checked on.
    design: Vec<Outline>,
    /// The design before the fix, when one was applied.
    unfixed: Option<Vec<Outline>>,
    thickened: f64,
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let layers: Vec<Layer> = match (inputs.get("layers"), inputs.get("mask")) {
        (Some(_), Some(_)) => {
            return Err(NodeError::new(
                "both \"layers\" and \"mask\" are connected: connect one of them",
            ))
        }
        (None, None) => {
            return Err(NodeError::new(
                "neither \"layers\" nor \"mask\" is connected: connect one of them",
            ))
        }
        (Some(_), None) => inputs.layers("layers")?.to_vec(),
        (None, Some(_)) => vec![Layer {
            name: String::new(),
            mask: inputs.mask("mask")?.clone(),
            meta: Json::Null,
        }],
    };
    let Some(first) = layers.first() else {
        return Err(NodeError::new("input \"layers\" holds no layer"));
    };
    let (h, w) = first.mask.dim();
    for l in &layers {
        if l.mask.dim() != (h, w) {
            return Err(NodeError::new(format!(
                "layer {:?} is {}x{} px, layer {:?} is {w}x{h} px: all layers must be the same size",
                l.name,
                l.mask.dim().1,
                l.mask.dim().0,
                first.name
            )));
        }
    }
    if w == 0 || h == 0 {
        return Err(NodeError::new("the mask is empty (0 px wide or high)"));
    }
    let setup = setup(params, ctx, w, h, inputs.get("mask").is_some())?;
    let turdsize = params.float("speckle_area")? * setup.px_per_mm * setup.px_per_mm;
    let alphamax = params.float("alphamax")?;
    let turnpolicy = TurnPolicy::from_name(params.choice("turnpolicy")?)
        .ok_or_else(|| NodeError::new("parameter \"turnpolicy\" is not a known policy"))?;
    let opts = trace::TraceOptions {
        turdsize,
        turnpolicy,
        alphamax,
    };
    let ids = layer_ids(&layers, setup.woodblock);
    // progress: the layers traced to 0.4, the files written after (the rasters longest)
    let tracing = ctx.progress.part(0.0, 0.4);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let traced: Vec<Traced> = layers
        .par_iter()
        .zip(ids.par_iter())
        .map(|(l, id)| {
            let t = trace_layer(l, id, &setup, &opts);
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            tracing.steps(n, layers.len());
            t
        })
        .collect();

    let svg = write_svg(&setup, &traced);
    ctx.progress.report(0.45);
    let pdf = write_pdf(&setup, &traced);
    ctx.progress.report(0.6);
    let (png, rasters) = write_rasters(&setup, &traced);
    ctx.progress.report(0.95);
    let mut checks = check(&setup, &traced, &layers);
    let (jig_svg, jig) = jig::write_jig(&setup);
    checks["jig"] = jig;
    if setup.woodblock {
        // the page of the PDF each block is on, as `print-plan` names it
        for (i, l) in checks["layers"].as_array_mut().into_iter().flatten().enumerate() {
            l["pdf_page"] = json!(i + 1);
        }
    }
    Ok(Outputs::from([
        ("svg", Value::Vector(svg)),
        (
            "pdf",
            Value::Document(Document {
                extension: "pdf".into(),
                bytes: pdf,
            }),
        ),
        (
            "png",
            Value::Document(Document {
                extension: "png".into(),
                bytes: png,
            }),
        ),
        ("rasters", Value::Layers(rasters)),
        ("checks", Value::Data(checks)),
        ("jig", Value::Vector(jig_svg)),
    ]))
}

fn setup(params: &Params, ctx: &Context, w: usize, h: usize, lone_mask: bool) -> Result<Setup, NodeError> {
    let _ = lone_mask;
    let scale = ctx.scale_for(w, h);
    let s = scale.px_per_mm;
    let mm = |name: &str| crate::sheet::length_px(params, name, scale).map(|v| v / s);
    let woodblock = params.choice("purpose")? == "woodblock";
    let mirror = match params.choice("mirror")? {
        "yes" => true,
        "no" => false,
        _ => woodblock,
    };
    let print = [w as f64 / s, h as f64 / s];
    // on a woodblock the wood left between the marks and the block's edge must hold too
    let min_wood = if woodblock { mm("min_wood_feature")? } else { 0.0 };
    let needed = MARK_OFFSET + MARK_WIDTH + min_wood;
    let block = block_size(params, woodblock, print, mm("margin_mm")?)?;
    let what = if woodblock { "block" } else { "sheet" };
    if print[0] > block[0] + 1e-6 || print[1] > block[1] + 1e-6 {
        return Err(NodeError::new(format!(
            "the print ({:.3} x {:.3} mm) does not fit on the {what} ({} x {} mm, block_width_mm x block_height_mm as set): make the {what} larger, leave both unset (the {what} then follows the print), or print smaller (the recipe's [print] size)",
            print[0], print[1], block[0], block[1]
        )));
    }
    let origin = [
        ((block[0] - print[0]) / 2.0).max(0.0),
        ((block[1] - print[1]) / 2.0).max(0.0),
    ];
    // mask edges lying on the block's own edges: the outline there is the block's edge
    let flush_x = block[0] - print[0] < 1e-6;
    let flush_y = block[1] - print[1] < 1e-6;
    let frozen = Frozen {
        left: flush_x.then_some(0.0),
        right: flush_x.then_some(w as f64),
        top: flush_y.then_some(0.0),
        bottom: flush_y.then_some(h as f64),
    };
    let step = mm("check_step")?;
    if step <= 0.0 {
        return Err(NodeError::new("parameter \"check_step\" must be more than 0"));
    }
    let mut notes = Vec::new();
    let margin = origin[0].min(origin[1]);
    let fits = margin + 1e-9 >= needed;
    let registration: &'static str = match params.choice("registration")? {
        "corner-marks" => "corner-marks",
        "frame" => "frame",
        "none" => "none",
        "marks-and-frame" => "marks-and-frame",
        _ if !woodblock => "none",
        _ if fits => "marks-and-frame",
        _ => "frame",
    };
    let mut marks = Vec::new();
    if registration == "corner-marks" || registration == "marks-and-frame" {
        if fits {
            marks = corner_marks(origin, print);
        } else {
            notes.push(format!(
                "corner marks need {needed:.3} mm of margin around the print, the {what} leaves {margin:.3} mm: no marks"
            ));
        }
    }
    Ok(Setup {
        woodblock,
        mirror,
        block,
        print,
        origin,
        px_per_mm: s,
        dpcm: match params.get("dpcm") {
            Some(_) => params.float("dpcm")?,
            None if woodblock => GLS_DPCM,
            None => TACTILE_DPCM,
        },
        spot: match params.get("spot_compensation") {
            Some(_) => mm("spot_compensation")?,
            None if woodblock => THESIS_SPOT_MM,
            None => 0.0,
        },
        device: Device::from_params(params, woodblock)?,
        thicken: mm("thicken_details")?,
        fix: params.bool("fix")?,
        min_wood: mm("min_wood_feature")?,
        min_line: mm("min_line")?,
        min_gap: mm("min_gap")?,
        step,
        lattice: params.choice("vertices")? != "adjusted",
        tolerance: match params.get("check_tolerance") {
            Some(_) => mm("check_tolerance")?,
            None if woodblock => 0.0,
            None => step,
        },
        frozen,
        marks,
        frame: registration == "frame" || registration == "marks-and-frame",
        registration,
        notes,
    })
}

/// The block (or sheet) size in mm: as set, or for `auto` a tactile sheet is the print
/// itself (the paper, 1:1) and a woodblock the print grown by `margin` on each side, rounded
/// up to whole millimetres (a square print 200 mm wide is a 210 x 210 mm block at the
/// default 5 mm; the thesis' 200 x 150 mm is a value to set).
fn block_size(params: &Params, woodblock: bool, print: [f64; 2], margin: f64) -> Result<[f64; 2], NodeError> {
    let set = |name: &str| -> Result<Option<f64>, NodeError> {
        Ok(match params.get(name) {
            Some(_) => Some(params.float(name)?),
            None => None,
        })
    };
    let (bw, bh) = (set("block_width_mm")?, set("block_height_mm")?);
    let auto = |given: Option<f64>, side: usize| -> f64 {
        given.unwrap_or_else(|| {
            if woodblock {
                (print[side] + 2.0 * margin - 1e-9).ceil()
            } else {
                print[side]
            }
        })
    };
    Ok([auto(bw, 0), auto(bh, 1)])
}

/// The device's settings, recorded in the checks so a print can be repeated (thesis 3.6,
/// l.679: Laser Pro Spirit GLS, 90% power, 35% speed; 4.5, l.1357: Epilog, 100% speed,
/// 12-15% of 60 W on microcapsule paper).
struct Device {
    laser: &'static str,
    power_percent: f64,
    speed_percent: f64,
    power_note: &'static str,
}

impl Device {
    fn from_params(params: &Params, woodblock: bool) -> Result<Device, NodeError> {
        let get = |name: &str, auto: f64| -> Result<f64, NodeError> {
            match params.get(name) {
                Some(_) => params.float(name),
                None => Ok(auto),
            }
        };
        Ok(if woodblock {
            Device {
                laser: "Laser Pro Spirit GLS (100 W), raster",
                power_percent: get("power_percent", 90.0)?,
                speed_percent: get("speed_percent", 35.0)?,
                power_note: "thesis 3.6: 90% power, 35% speed on 13 mm plywood",
            }
        } else {
            Device {
                laser: "Epilog (60 W), raster engraving on microcapsule paper",
                power_percent: get("power_percent", 13.5)?,
                speed_percent: get("speed_percent", 100.0)?,
                power_note: "thesis 4.5: 100% speed, 12-15% power of 60 W (16-20% of 40 W)",
            }
        })
    }
    fn to_json(&self, dpcm: f64) -> Json {
        json!({
            "laser": self.laser,
            "dpcm": dpcm,
            "power_percent": self.power_percent,
            "speed_percent": self.speed_percent,
            "settings_from": self.power_note,
        })
    }
}

/// L-shaped marks just outside the four corners of the print, as rectangles in block mm.
fn corner_marks(origin: [f64; 2], print: [f64; 2]) -> Vec<[f64; 4]> {
    let (g, t, a) = (MARK_OFFSET, MARK_WIDTH, MARK_ARM);
    let (x0, y0) = (origin[0], origin[1]);
    let (x1, y1) = (origin[0] + print[0], origin[1] + print[1]);
    let mut out = Vec::new();
    for (cx, sx) in [(x0, -1.0), (x1, 1.0)] {
        for (cy, sy) in [(y0, -1.0), (y1, 1.0)] {
            // the outer corner of the L, and its two arms running back along the print
            let (ox, oy) = (cx + sx * (g + t), cy + sy * (g + t));
            let (ix, iy) = (cx + sx * g, cy + sy * g);
            let (ex, ey) = (ox - sx * a, oy - sy * a);
            let rect = |xa: f64, ya: f64, xb: f64, yb: f64| [xa.min(xb), ya.min(yb), xa.max(xb), ya.max(yb)];
            out.push(rect(ox, oy, ex, iy)); // along x
            out.push(rect(ox, iy, ix, ey)); // along y
        }
    }
    out
}

/// Readable, unique SVG ids: the layer names as slugs ([`crate::cut_files::layer_ids`],
/// which `print-plan` uses to name the files).
fn layer_ids(layers: &[Layer], woodblock: bool) -> Vec<String> {
    let names: Vec<&str> = layers.iter().map(|l| l.name.as_str()).collect();
    crate::cut_files::layer_ids(&names, woodblock)
}

fn trace_layer(layer: &Layer, id: &str, setup: &Setup, opts: &trace::TraceOptions) -> Traced {
    let role = layer.role().map(str::to_string);
    // black: carved wood (where the block does not print) or raised paper
    let black = if setup.woodblock {
        layer.mask.mapv(|b| !b)
    } else {
        layer.mask.clone()
    };
    let polygons = if setup.lattice {
        trace::pixel_polygons(&black, opts)
    } else {
        trace::polygons(&black, opts)
    };
    let thickens = setup.fix
        && setup.thicken > 0.0
        && (!setup.woodblock || role.is_none() || role.as_deref() == Some("detail"));
    let thickened = if thickens { setup.thicken } else { 0.0 };
    // thickening grows what is raised: on woodblocks that shrinks the black (carved) part
    let fix_offset = if setup.woodblock { -thickened } else { thickened };
    let s = setup.px_per_mm;
    let outlines = |offset_mm: f64| -> Vec<Outline> {
        // on the pixels' boundary every vertex is a corner
        let alphamax = if setup.lattice { 0.0 } else { opts.alphamax };
        trace::smooth(&polygons, offset_mm * s, &setup.frozen, alphamax)
            .iter()
            .map(|o| o.map(|p| setup.to_block(p)))
            .collect()
    };
    let design = outlines(fix_offset);
    let fabricate = outlines(fix_offset - setup.spot)
        .iter()
        .map(|o| o.map(|p| setup.to_file(p)))
        .collect();
    Traced {
        name: layer.name.clone(),
        id: id.to_string(),
        meta: layer.meta.clone(),
        role,
        fabricate,
        design,
        unfixed: thickens.then(|| outlines(0.0)),
        thickened,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn params(extra: &[(&str, ParamValue)]) -> Params {
        KIND.params_with(extra)
    }

    fn ctx(width_mm: f64) -> Context<'static> {
        Context {
            print: Some(PrintSize {
                width_mm: Some(width_mm),
                height_mm: None,
            }),
            seed: 0,
            ..Context::default()
        }
    }

    fn export(input: Value, extra: &[(&str, ParamValue)], c: &Context) -> Result<Outputs, NodeError> {
        let port = if matches!(input, Value::Layers(_)) {
            "layers"
        } else {
            "mask"
        };
        let inputs = Inputs::new(BTreeMap::from([(port, Arc::new(input))]));
        (KIND.run)(&inputs, &params(extra), c)
    }

    fn choice(v: &str) -> ParamValue {
        ParamValue::Choice(v.into())
    }

    fn decode_png(bytes: &[u8]) -> (Array2<bool>, Option<png::PixelDimensions>) {
        let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
        dec.set_transformations(png::Transformations::EXPAND);
        let mut reader = dec.read_info().unwrap();
        let dims = reader.info().pixel_dims;
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        let (w, h) = (info.width as usize, info.height as usize);
        let stride = info.line_size;
        (
            Array2::from_shape_fn((h, w), |(y, x)| buf[y * stride + x] < 128),
            dims,
        )
    }

    #[test]
    fn needs_exactly_one_input() {
        let c = ctx(20.0);
        let none = (KIND.run)(&Inputs::default(), &params(&[]), &c).unwrap_err();
        assert!(none.message.contains("neither"), "{none}");
        let m = Arc::new(Value::Mask(Array2::from_elem((10, 10), true)));
        let l = Arc::new(Value::Layers(vec![]));
        let both = Inputs::new(BTreeMap::from([("mask", m), ("layers", l.clone())]));
        assert!((KIND.run)(&both, &params(&[]), &c)
            .unwrap_err()
            .message
            .contains("both"));
        let empty = Inputs::new(BTreeMap::from([("layers", l)]));
        assert!((KIND.run)(&empty, &params(&[]), &c)
            .unwrap_err()
            .message
            .contains("no layer"));
        // a print larger than the block
        let block = [
            ("block_width_mm", ParamValue::Float(200.0)),
            ("block_height_mm", ParamValue::Float(150.0)),
        ];
        let big = export(
            Value::Mask(Array2::from_elem((10, 10), true)),
            &block,
            &ctx(300.0),
        )
        .unwrap_err();
        assert!(big.message.contains("does not fit"), "{big}");
    }

    #[test]
    fn a_square_print_200_mm_wide_gets_a_block_with_its_margin() {
        // 200 x 200 mm at 0.5 px/mm: the thesis' 200 x 150 mm block would not hold it
        let mask = Array2::from_shape_fn((100, 100), |(y, x)| (x + y) % 40 < 20);
        let out = export(Value::Mask(mask.clone()), &[], &ctx(200.0)).unwrap();
        let Some(Value::Data(checks)) = out.get("checks") else {
            panic!()
        };
        assert_eq!(checks["block_mm"], json!([210.0, 210.0]));
        assert_eq!(checks["origin_mm"], json!([5.0, 5.0]));
        assert_eq!(checks["registration"], "marks-and-frame");
        // an odd size rounds up to whole mm, the print centred
        let out = export(Value::Mask(mask.clone()), &[], &ctx(150.3)).unwrap();
        let Some(Value::Data(checks)) = out.get("checks") else {
            panic!()
        };
        assert_eq!(checks["block_mm"], json!([161.0, 161.0]));
        assert_eq!(checks["origin_mm"], json!([5.35, 5.35]));
        // the thesis' block stays a value to set, and a print too large for it says so
        let thesis = [
            ("block_width_mm", ParamValue::Float(200.0)),
            ("block_height_mm", ParamValue::Float(150.0)),
        ];
        let e = export(Value::Mask(mask.clone()), &thesis, &ctx(200.0)).unwrap_err();
        assert!(
            e.message.contains("does not fit on the block (200 x 150 mm")
                && e.message.contains("leave both unset"),
            "{e}"
        );
        let out = export(Value::Mask(mask), &thesis, &ctx(140.0)).unwrap();
        let Some(Value::Data(checks)) = out.get("checks") else {
            panic!()
        };
        assert_eq!(checks["block_mm"], json!([200.0, 150.0]));
        assert_eq!(checks["origin_mm"], json!([30.0, 5.0]));
    }

    #[test]
    fn the_jig_is_an_l_fence_as_long_as_the_block_sides() {
        let mask = Array2::from_shape_fn((60, 80), |(y, x)| x > 10 && y > 10);
        let out = export(Value::Mask(mask.clone()), &[], &ctx(40.0)).unwrap();
        let (Some(Value::Vector(svg)), Some(Value::Data(checks))) = (out.get("jig"), out.get("checks"))
        else {
            panic!()
        };
        // print 40 x 30 mm, block 50 x 40 mm, arms 25 mm
        assert_eq!(checks["block_mm"], json!([50.0, 40.0]));
        let jig = &checks["jig"];
        assert_eq!(jig["outer_mm"], json!([75.0, 65.0]));
        assert_eq!(jig["inner_edges_mm"], json!([50.0, 40.0]));
        assert_eq!(jig["corner_mm"], json!([25.0, 25.0]));
        assert_eq!(jig["print_from_corner_mm"], json!([5.0, 5.0]));
        assert_eq!(jig["height_mm"], 26.0);
        assert!(
            svg.contains("width=\"75.000mm\" height=\"65.000mm\" viewBox=\"0 0 75.000 65.000\""),
            "{svg}"
        );
        assert!(
            svg.contains(
                "d=\"M0.000 0.000L75.000 0.000L75.000 25.000L25.000 25.000L25.000 65.000L0.000 65.000Z\""
            ),
            "{svg}"
        );
        assert!(svg.contains("stroke=\"#ff0000\""));
        // tactile sheets have none
        let out = export(Value::Mask(mask), &[("purpose", choice("tactile"))], &ctx(40.0)).unwrap();
        let (Some(Value::Vector(svg)), Some(Value::Data(checks))) = (out.get("jig"), out.get("checks"))
        else {
            panic!()
        };
        assert!(checks["jig"].is_null() && svg.contains("no registration jig"));
    }

    #[test]
    fn woodblocks_are_mirrored_and_black_is_carved() {
        // 40 x 20 mm at 1 px/mm... at 2 px/mm: raised wood is the left quarter
        let mask = Array2::from_shape_fn((40, 80), |(_, x)| x < 20);
        let c = ctx(40.0);
        let size = [
            ("block_width_mm", ParamValue::Float(40.0)),
            ("block_height_mm", ParamValue::Float(20.0)),
        ];
        let run = |mirror: &str| {
            let mut p = size.to_vec();
            p.push(("mirror", choice(mirror)));
            p.push(("spot_compensation", ParamValue::Length(Length::mm(0.0))));
            let out = export(Value::Mask(mask.clone()), &p, &c).unwrap();
            let Some(Value::Document(d)) = out.get("png") else {
                panic!()
            };
            decode_png(&d.bytes)
        };
        let (mirrored, dims) = run("auto");
        let dims = dims.expect("pHYs");
        assert_eq!(
            (dims.xppu, dims.yppu, dims.unit),
            (17000, 17000, png::Unit::Meter)
        );
        assert_eq!(mirrored.dim(), (340, 680));
        // raised wood (white) on the right quarter after mirroring, carved (black) elsewhere
        assert!(!mirrored[[170, 679]] && !mirrored[[170, 511]]);
        assert!(mirrored[[170, 508]] && mirrored[[170, 0]]);
        let (plain, _) = run("no");
        assert!(!plain[[170, 0]] && !plain[[170, 168]] && plain[[170, 171]] && plain[[170, 679]]);
        // tactile: black is raised and nothing is mirrored
        let mut p = size.to_vec();
        p.push(("purpose", choice("tactile")));
        p.push(("dpcm", ParamValue::Float(170.0)));
        let out = export(Value::Mask(mask.clone()), &p, &c).unwrap();
        let Some(Value::Document(d)) = out.get("png") else {
            panic!()
        };
        let (tactile, _) = decode_png(&d.bytes);
        assert!(tactile[[170, 0]] && tactile[[170, 168]] && !tactile[[170, 171]]);
    }

    #[test]
    fn spot_compensation_shrinks_carving_but_not_at_the_block_edge() {
        let mask = Array2::from_shape_fn((40, 80), |(_, x)| (20..60).contains(&x));
        let c = ctx(40.0);
        let p = [
            ("block_width_mm", ParamValue::Float(40.0)),
            ("block_height_mm", ParamValue::Float(20.0)),
            ("mirror", choice("no")),
            ("spot_compensation", ParamValue::Length(Length::mm(0.5))),
        ];
        let out = export(Value::Mask(mask), &p, &c).unwrap();
        let Some(Value::Vector(svg)) = out.get("svg") else {
            panic!()
        };
        // carved strips x 0..10 and 30..40 mm: their inner edges move 0.5 mm outwards
        assert!(svg.contains("M0.000 ") || svg.contains("L0.000 "), "{svg}");
        assert!(svg.contains("9.500"), "{svg}");
        assert!(svg.contains("30.500"), "{svg}");
        assert!(!svg.contains("10.000 ") && !svg.contains("-0.500"), "{svg}");
    }

    #[test]
    fn svg_has_a_group_per_layer_sized_in_mm() {
        let a = Array2::from_shape_fn((60, 80), |(y, x)| (x as f64 - 40.0).hypot(y as f64 - 30.0) < 20.0);
        let b = a.mapv(|v| !v);
        let layers = vec![
            Layer {
                name: "Wet blue".into(),
                mask: a,
                meta: json!({"role": "wet", "paint": "#2040a0"}),
            },
            Layer {
                name: "details".into(),
                mask: b,
                meta: json!({"role": "detail"}),
            },
        ];
        let out = export(
            Value::Layers(layers),
            &[
                ("block_width_mm", ParamValue::Float(240.0)),
                ("block_height_mm", ParamValue::Float(160.0)),
            ],
            &ctx(200.0),
        )
        .unwrap();
        let Some(Value::Vector(svg)) = out.get("svg") else {
            panic!()
        };
        assert!(svg.contains("width=\"240.000mm\" height=\"160.000mm\" viewBox=\"0 0 240.000 160.000\""));
        assert!(svg.contains("<g id=\"wet-blue\"") && svg.contains("inkscape:label=\"Wet blue (wet)\""));
        assert!(svg.contains("<g id=\"details\""));
        // 20 mm margin, so corner marks (8 bars) and the frame
        assert_eq!(svg.matches("<rect").count(), 9);
        assert_eq!(svg.matches("stroke=\"#ff0000\"").count(), 1);
        let Some(Value::Document(pdf)) = out.get("pdf") else {
            panic!()
        };
        let text = String::from_utf8_lossy(&pdf.bytes);
        assert_eq!(
            text.matches("/Type /Page\n").count() + text.matches("/Type /Page ").count(),
            2
        );
        let Some(Value::Layers(r)) = out.get("rasters") else {
            panic!()
        };
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].mask.dim(), (2720, 4080));
        let Some(Value::Data(checks)) = out.get("checks") else {
            panic!()
        };
        assert_eq!(checks["registration"], "marks-and-frame");
        assert_eq!(checks["layers"][1]["pdf_page"], 2);
        assert_eq!(checks["layers"][1]["id"], "details");
        assert_eq!(checks["origin_mm"], json!([20.0, 5.0]));
    }

    #[test]
    fn finds_a_thin_line_of_wood_where_it_is_and_fixes_it() {
        // 10 px/mm; a 40 x 30 mm block with a 0.3 mm wide raised line at x = 12.0..12.3 mm,
        // y 5..25 mm, and a broad raised square
        let mask = Array2::from_shape_fn((300, 400), |(y, x)| {
            ((120..123).contains(&x) && (50..250).contains(&y))
                || ((250..350).contains(&x) && (50..150).contains(&y))
        });
        let c = ctx(40.0);
        let base = [
            ("block_width_mm", ParamValue::Float(40.0)),
            ("block_height_mm", ParamValue::Float(30.0)),
            ("speckle_area", ParamValue::Float(0.0)),
        ];
        let out = export(Value::Mask(mask.clone()), &base, &c).unwrap();
        let Some(Value::Data(checks)) = out.get("checks") else {
            panic!()
        };
        let v = &checks["layers"][0]["violations"];
        assert_eq!(v.as_array().unwrap().len(), 1, "{checks:#}");
        let at = v[0]["at_mm"].as_array().unwrap();
        assert!((at[0].as_f64().unwrap() - 12.15).abs() < 0.1, "{at:?}");
        assert!((at[1].as_f64().unwrap() - 15.0).abs() < 0.2, "{at:?}");
        // mirrored in the file
        let on = v[0]["on_block_mm"].as_array().unwrap();
        assert!((on[0].as_f64().unwrap() - (40.0 - 12.15)).abs() < 0.1, "{on:?}");
        let width = v[0]["width_mm"].as_f64().unwrap();
        assert!((0.2..=0.4).contains(&width), "{width}");
        assert_eq!(checks["ok"], false);
        // thickened by 0.2 mm per side it is 0.7 mm: fixed
        let mut fix = base.to_vec();
        fix.push(("fix", ParamValue::Bool(true)));
        let out = export(Value::Mask(mask), &fix, &c).unwrap();
        let Some(Value::Data(checks)) = out.get("checks") else {
            panic!()
        };
        assert_eq!(
            checks["layers"][0]["violations"].as_array().unwrap().len(),
            0,
            "{checks:#}"
        );
        assert_eq!(checks["layers"][0]["fixed"].as_array().unwrap().len(), 1);
        assert_eq!(checks["layers"][0]["thickened_mm"], 0.2);
        assert_eq!(checks["ok"], true);
    }

    #[test]
    fn finds_a_thin_tactile_line_and_a_narrow_gap() {
        // 10 px/mm, 60 x 40 mm sheet: element a, a 0.3 mm line; element b, a 2 mm square
        // 1 mm to the right of element c, a 5 mm square
        let line = Array2::from_shape_fn((400, 600), |(y, x)| {
            (100..103).contains(&x) && (50..350).contains(&y)
        });
        let sq_b = Array2::from_shape_fn((400, 600), |(y, x)| {
            (300..320).contains(&x) && (200..220).contains(&y)
        });
        let sq_c = Array2::from_shape_fn((400, 600), |(y, x)| {
            (330..380).contains(&x) && (180..230).contains(&y)
        });
        let layer = |name: &str, mask| Layer {
            name: name.into(),
            mask,
            meta: Json::Null,
        };
        let out = export(
            Value::Layers(vec![layer("a", line), layer("b", sq_b), layer("c", sq_c)]),
            &[
                ("purpose", choice("tactile")),
                ("block_width_mm", ParamValue::Float(60.0)),
                ("block_height_mm", ParamValue::Float(40.0)),
            ],
            &ctx(60.0),
        )
        .unwrap();
        let Some(Value::Data(checks)) = out.get("checks") else {
            panic!()
        };
        let thin = checks["layers"][0]["violations"].as_array().unwrap();
        assert_eq!(thin.len(), 1, "{checks:#}");
        assert_eq!(thin[0]["rule"], "min_line");
        let at = thin[0]["at_mm"].as_array().unwrap();
        assert!(
            (at[0].as_f64().unwrap() - 10.15).abs() < 0.1 && (at[1].as_f64().unwrap() - 20.0).abs() < 0.2
        );
        assert!(checks["layers"][1]["violations"].as_array().unwrap().is_empty());
        let gaps = checks["gaps"].as_array().unwrap();
        assert_eq!(gaps.len(), 1, "{checks:#}");
        assert_eq!(gaps[0]["between"], json!(["b", "c"]));
        let g = gaps[0]["gap_mm"].as_f64().unwrap();
        // 1 mm less the 0.05 mm spot compensation is not applied to the design: 1 mm
        assert!((g - 1.0).abs() <= 0.11, "{g}");
        let at = gaps[0]["at_mm"].as_array().unwrap();
        assert!((at[0].as_f64().unwrap() - 32.5).abs() < 0.2, "{at:?}");
        assert!((20.0..=23.0).contains(&at[1].as_f64().unwrap()), "{at:?}");
        assert_eq!(checks["violations"], 2);
        // the line is 30 mm from b: no gap reported for it
    }

    #[test]
    fn tactile_lines_keep_their_width_and_gaps_their_3_mm() {
        // 10 px/mm, 60 x 40 mm: element a, 0.5 mm vertical lines 10 mm long with round caps
        // (as braille-labels' key swatches); element b, 0.5 mm lines at 30 degrees, whose
        // staircase edges a fitted polygon cuts across; b starts 3 mm (30 px) right of a
        let a = Array2::from_shape_fn((400, 600), |(y, x)| {
            let (xc, yc) = (x as f64 + 0.5, y as f64 + 0.5);
            (0..4).any(|k| {
                let cx = 52.5 + 30.0 * k as f64;
                let body = (cx - xc).abs() < 2.5 && (100.0..200.0).contains(&yc);
                body || (cx - xc).hypot(yc - 100.0) < 2.5
            })
        });
        let t = 30f64.to_radians();
        let b = Array2::from_shape_fn((400, 600), |(y, x)| {
            let (dx, dy) = (x as f64 + 0.5 - 340.0, y as f64 + 0.5 - 200.0);
            let along = dx * t.cos() + dy * t.sin();
            let across = -dx * t.sin() + dy * t.cos();
            along.abs() <= 120.0 && (0..6).any(|k| (0.0..5.0).contains(&(across + 90.0 - 30.0 * k as f64)))
        });
        let layer = |name: &str, mask: &Array2<bool>| Layer {
            name: name.into(),
            mask: mask.clone(),
            meta: json!({"part": name, "role": "texture"}),
        };
        let out = export(
            Value::Layers(vec![layer("a", &a), layer("b", &b)]),
            &[("purpose", choice("tactile")), ("dpcm", ParamValue::Float(100.0))],
            &ctx(60.0),
        )
        .unwrap();
        let Some(Value::Data(checks)) = out.get("checks") else {
            panic!()
        };
        assert_eq!(checks["violations"], 0, "{checks:#}");
        assert_eq!(checks["ok"], true);
        // at the design's own resolution the cut file is the design, pixel for pixel
        let Some(Value::Document(d)) = out.get("png") else {
            panic!()
        };
        let (got, _) = decode_png(&d.bytes);
        let want = Array2::from_shape_fn((400, 600), |i| a[i] || b[i]);
        let differ = got.iter().zip(want.iter()).filter(|(g, w)| g != w).count();
        assert_eq!(got.dim(), want.dim());
        assert_eq!(differ, 0);
        // fitted polygons (potrace's adjusted vertices) narrow the capped lines
        let adjusted = export(
            Value::Layers(vec![layer("a", &a), layer("b", &b)]),
            &[("purpose", choice("tactile")), ("vertices", choice("adjusted"))],
            &ctx(60.0),
        )
        .unwrap();
        let Some(Value::Data(checks)) = adjusted.get("checks") else {
            panic!()
        };
        assert!(checks["violations"].as_u64().unwrap() > 0, "{checks:#}");
    }

    #[test]
    fn same_bytes_on_any_number_of_threads() {
        let mask = Array2::from_shape_fn((90, 120), |(y, x)| {
            ((x * 7 + y * 3) % 23 < 9) || (x as f64 - 60.0).hypot(y as f64 - 45.0) < 30.0
        });
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    export(
                        Value::Mask(mask.clone()),
                        &[("purpose", choice("tactile"))],
                        &ctx(30.0),
                    )
                    .unwrap()
                })
        };
        assert_eq!(on(1), on(3));
    }
}

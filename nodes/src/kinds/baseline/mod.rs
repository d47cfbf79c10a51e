//! `baseline`: the BANA-style tactile drawing the thesis' user study 3 compared its
//! multi-projection sheets against (sec 4.4, 4.5): the object from a canonical view, every
//! part drawn as its visible region with a 1 mm outline and one of five clearly distinct
//! uniform textures, one texture per semantic part, parts 3 mm apart where a nearer one
//! covers a farther one, fitted to the paper.
//!
//! **Views.** BANA draws "a minimum number of images taken from canonical viewpoints"
//! (l.299; study 1's canonical style is "front or side", l.1049-1053). `view = "canonical"`
//! looks along the mesh's axes (z up): the front (along y), the side (along x), or the top
//! (down z), the one whose axis is nearest the master camera's direction (`pick =
//! "nearest-axis"`; a view from below is never chosen) or the one with the largest
//! projected area (`"area"`); horizontal views keep z up and the eye on the master's side.
//! `views = 2` draws the chosen horizontal view (front or side) and the top view, side by
//! side or stacked (top above, as in third-angle projection, x extents lined up), whichever
//! draws them larger (`arrangement`), `view_gap` apart. Each view's name and extent on the
//! paper are in the legend (a label goes beside them; the baseline leaves no room of its
//! own). `view = "master"` is the thesis' reading as we first had it: the master camera's
//! oblique view, `views = 2` adding it turned 90 degrees about z.
//!
//! **Scale.** Fitted to the paper's margins, or, with the optional `layout` input (the
//! layout node's output, whose `scale` is mm per mesh unit), the layout's scale, so the
//! object's two sheets share one scale; if the views do not fit at it, an error says so.
//!
//! **Regions.** Each view is rendered with the orthographic z-buffer of [`crate::ortho`] on
//! the sheet's own pixel grid, so the part seen at each pixel is a part's visible region.
//! For every two parts whose regions come within `gap` of each other, the nearer one (the
//! smaller mean depth of the two regions' pixels in that zone; ties to the earlier part)
//! keeps its region and the farther loses every pixel within `gap` (plus half a pixel, so
//! slanted gaps measure at least `gap` to within the half pixel tactile-check allows) of
//! the nearer region. What is left is opened by half the texture line width (slivers
//! thinner than a texture line go), outlined inside with `outline_width` and, inside the
//! outline, filled with the part's texture.
//!
//! **Textures.** The thesis used "five pre-made textures tested with a blind individual for
//! their identifiability" (sec 4.5) without describing them. Here: horizontal lines,
//! vertical lines, diagonal lines (45 degrees, rising to the right), cross-hatching
//! (horizontal and vertical) and dots, in that order; lines `texture_width` (0.5 mm) wide
//! every `texture_spacing` (3 mm: 2.5 mm of paper, the middle of BANA's 2-3 mm, sec 4.3.4) centre to
//! centre, dots `dot_diameter` (1 mm) across on a square lattice of the same spacing. They
//! differ in their sets of line orientations ({0}, {90}, {45}, {0, 90}, none), which is
//! what a hand tells apart; the patterns are anchored to the paper, so a part's texture
//! runs on across its pieces.
//!
//! **Texture groups** (BANA: "textures are used to indicate semantic areas", l.299).
//! With `texture_groups = "semantic"`, parts share a texture when the cameras node found
//! them to be rigid repeats or mirror images of each other (`repeat_of`, `mirror_of`) or
//! when their names share a stem ([`name_stem`]: "leg-1" ... "leg-4", "yoke-left" and
//! "yoke-right", "Desk_Drawer1" ... "Desk_Drawer4"), so four identical legs feel alike;
//! `"repeats"` groups only repeats and mirrors, `"per-part"` (the first version's) none. The
//! groups largest first (drawn area summed over the views and the group's parts) get the
//! textures; with more than five groups, `extra_parts = "reuse"` gives each further group,
//! largest first, the least used texture not used by a neighbouring group (a part adjacent
//! in the optional `graph` to one of its parts, or within three gaps of it on the sheet),
//! falling back to the least used one; `"empty"` leaves them outlined only. `texture =
//! "none"` draws outlines only.
//!
//! **Outputs** as `composite`'s: `sheet` (the paper at `resolution` px/mm, true = raised),
//! `layers` (per drawn part an outline layer and, when textured, a texture layer; meta
//! `part`, `role` and `texture`; sheet-sized), `picture` and `legend` (paper, scale and
//! where it came from, views, the textures, the groups and which part got which, with
//! visible areas).

use std::collections::{BTreeMap, BTreeSet};

use glam::DVec3;
use ndarray::Array2;
use rayon::prelude::*;
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::ortho::{self, Frame, View};
use crate::sheet::{
    self, mask_image, opened, without_nibs, without_stubs, Canvas, Paper, Window, MARGIN_PARAM,
    ORIENTATION_PARAM, PAPER_PARAM,
};
use crate::sheet::{without_partial_dots, KEY_SPACE_PARAM, TITLE_SPACE_PARAM};

pub const KIND: NodeKind = NodeKind {
    name: "baseline",
    version: 5,
    doc: "the BANA-style baseline of user study 3: canonical view(s), part outlines, five distinct uniform textures by semantic part, 3 mm gaps",
    inputs: &[
        PortSpec::new("mesh", PortType::Mesh, "the mesh with its named parts"),
        PortSpec::new(
            "cameras",
            PortType::Data,
            "the cameras node's output: the master camera picks the view; repeats and mirrors share a texture",
        ),
        PortSpec::optional(
            "graph",
            PortType::Data,
            "the part graph (parts node): adjacent parts do not share a reused texture",
        ),
        PortSpec::optional(
            "layout",
            PortType::Data,
            "the layout node's output: when connected, the baseline is drawn at its scale (one mm per unit for both sheets)",
        ),
    ],
    outputs: &[
        PortSpec::new("sheet", PortType::Mask, "the whole paper at `resolution`, true = raised (black)"),
        PortSpec::new(
            "layers",
            PortType::Layers,
            "per part its outline and texture (meta part, role outline or texture, texture name), sheet-sized",
        ),
        PortSpec::new("picture", PortType::Image, "the sheet, black on white"),
        PortSpec::new(
            "legend",
            PortType::Data,
            "paper, scale, views, the textures and which part got which",
        ),
    ],
    params: &[
        PAPER_PARAM,
        ORIENTATION_PARAM,
        MARGIN_PARAM,
        TITLE_SPACE_PARAM,
        KEY_SPACE_PARAM,
        ParamSpec {
            name: "resolution",
            ty: ParamType::Float { min: 1.0, max: 40.0 },
            default: Default::Float(10.0),
            unit: "px/mm",
            doc: "pixels per millimetre of paper",
        },
        ParamSpec {
            name: "view",
            ty: ParamType::Choice(&["canonical", "master"]),
            default: Default::Choice("canonical"),
            unit: "",
            doc: "canonical: the front, side or top view along the mesh's axes (see pick); master: the master camera's view",
        },
        ParamSpec {
            name: "pick",
            ty: ParamType::Choice(&["nearest-axis", "area"]),
            default: Default::Choice("nearest-axis"),
            unit: "",
            doc: "which canonical view: the axis nearest the master's direction, or the largest projected area",
        },
        ParamSpec {
            name: "views",
            ty: ParamType::Int { min: 1, max: 2 },
            default: Default::Int(1),
            unit: "",
            doc: "1: one view; 2: canonical: the front (or side) and the top view; master: also the master turned 90 degrees about z",
        },
        ParamSpec {
            name: "arrangement",
            ty: ParamType::Choice(&["auto", "side-by-side", "stacked"]),
            default: Default::Choice("auto"),
            unit: "",
            doc: "two views side by side or stacked (the second above); auto: whichever draws them larger",
        },
        ParamSpec {
            name: "texture_groups",
            ty: ParamType::Choice(&["semantic", "repeats", "per-part"]),
            default: Default::Choice("semantic"),
            unit: "",
            doc: "who shares a texture: repeats, mirrors and parts whose names share a stem; only repeats and mirrors; nobody",
        },
        ParamSpec {
            name: "texture",
            ty: ParamType::Choice(&["uniform", "none"]),
            default: Default::Choice("uniform"),
            unit: "",
            doc: "uniform: one of five distinct textures per part; none: outlines only",
        },
        ParamSpec {
            name: "extra_parts",
            ty: ParamType::Choice(&["reuse", "empty"]),
            default: Default::Choice("reuse"),
            unit: "",
            doc: "past five parts: reuse a texture no neighbour has, or leave the part untextured",
        },
        ParamSpec {
            name: "outline_width",
            ty: ParamType::Length { min: 0.0, max: 20.0 },
            default: Default::Length(Length::mm(1.0)),
            unit: "mm",
            doc: "width of each part's outline, inside its visible region (BANA: 1 mm)",
        },
        ParamSpec {
            name: "texture_width",
            ty: ParamType::Length { min: 0.0, max: 10.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "width of the texture lines (thesis: 0.5 mm)",
        },
        ParamSpec {
            name: "texture_spacing",
            ty: ParamType::Length { min: 0.1, max: 50.0 },
            default: Default::Length(Length::mm(3.0)),
            unit: "mm",
            doc: "texture lines (and dots) centre to centre: 3 mm leaves 2.5 mm of paper between 0.5 mm lines, the middle of BANA's 2-3 mm gaps (2.5 until version 2)",
        },
        ParamSpec {
            name: "dot_diameter",
            ty: ParamType::Length { min: 0.0, max: 20.0 },
            default: Default::Length(Length::mm(1.0)),
            unit: "mm",
            doc: "diameter of the dots of the dot texture",
        },
        ParamSpec {
            name: "gap",
            ty: ParamType::Length { min: 0.0, max: 30.0 },
            default: Default::Length(Length::mm(3.0)),
            unit: "mm",
            doc: "blank kept between a nearer part and the farther part it covers (BANA: 3 mm)",
        },
        ParamSpec {
            name: "view_gap",
            ty: ParamType::Length { min: 0.0, max: 200.0 },
            default: Default::Length(Length::mm(15.0)),
            unit: "mm",
            doc: "blank between the two views when views = 2 (BANA: at least the 3 mm between parts)",
        },
    ],
    run,
};

/// The five textures, in the order the largest parts get them.
/// A dot the clip leaves under this share of a whole one goes ([`without_partial_dots`]).
pub(crate) const PARTIAL_DOT: f64 = 0.8;

pub(crate) const TEXTURES: [&str; 5] = ["horizontal", "vertical", "diagonal", "cross", "dots"];

/// Line orientations of each texture (degrees, counter-clockwise from the paper's x axis).
fn orientations(t: usize) -> Vec<f64> {
    match TEXTURES[t] {
        "horizontal" => vec![0.0],
        "vertical" => vec![90.0],
        "diagonal" => vec![45.0],
        "cross" => vec![0.0, 90.0],
        _ => vec![],
    }
}

/// The sizes of a texture, in px.
#[derive(Clone, Copy)]
pub(crate) struct Pattern {
    pub pitch: f64,
    pub line: f64,
    pub dot: f64,
}

impl Pattern {
    /// Whether a point `u` px across a line family lies on one of its lines.
    pub fn on_line(&self, u: f64) -> bool {
        u.rem_euclid(self.pitch) < self.line
    }

    /// Whether texture `t` covers the centre of sheet pixel (col, row). Lines cover the
    /// pixels whose centres lie in `[k pitch, k pitch + line)` across them, so a line of an
    /// integer width in px is exactly that many pixels across.
    pub fn covers(&self, t: usize, col: i64, row: i64) -> bool {
        let (x, y) = (col as f64 + 0.5, row as f64 + 0.5);
        let band = |u: f64| self.on_line(u);
        match TEXTURES[t] {
            "horizontal" => band(y),
            "vertical" => band(x),
            // along (1, -1) in y-down pixels: rising to the right on the paper
            "diagonal" => band((x + y) / std::f64::consts::SQRT_2),
            "cross" => band(x) || band(y),
            _ => {
                let p = self.pitch;
                let cx = ((x - p / 2.0) / p).round() * p + p / 2.0;
                let cy = ((y - p / 2.0) / p).round() * p + p / 2.0;
                (x - cx).powi(2) + (y - cy).powi(2) <= (self.dot / 2.0).powi(2)
            }
        }
    }
}

/// Cross-hatching inside `region`: the horizontal lines only between the first and last
/// vertical line of their row and the vertical lines between the first and last horizontal
/// line of their column, so the grid ends on its own lines and no stub shorter than a cell
/// pokes out towards the outline (a narrow leg would otherwise carry 1 mm teeth beside its
/// outline, crowding the paper between them under BANA's 2 mm).
fn cross_grid(region: &Canvas, pattern: &Pattern) -> Canvas {
    let (h, w) = region.mask.dim();
    let (c0, r0) = (region.col0, region.row0);
    let band = |u: i64| pattern.on_line(u as f64 + 0.5);
    let vertical = |row: usize, col: usize| region.mask[[row, col]] && band(c0 + col as i64);
    let horizontal = |row: usize, col: usize| region.mask[[row, col]] && band(r0 + row as i64);
    // the first and last index a line family reaches, per row (or column)
    fn span(mut on: impl DoubleEndedIterator<Item = usize>) -> Option<(usize, usize)> {
        let first = on.next()?;
        Some((first, on.next_back().unwrap_or(first)))
    }
    let rows: Vec<_> = (0..h)
        .map(|row| span((0..w).filter(|&c| vertical(row, c))))
        .collect();
    let cols: Vec<_> = (0..w)
        .map(|col| span((0..h).filter(|&r| horizontal(r, col))))
        .collect();
    let mut out = region.clone();
    for ((row, col), m) in out.mask.indexed_iter_mut() {
        let on_h = horizontal(row, col) && rows[row].is_some_and(|(a, b)| (a..=b).contains(&col));
        let on_v = vertical(row, col) && cols[col].is_some_and(|(a, b)| (a..=b).contains(&row));
        *m = on_h || on_v;
    }
    out
}

/// A view to draw and its name in the legend.
#[derive(Clone)]
struct NamedView {
    name: String,
    view: View,
}

/// One view on the sheet.
struct Placed {
    name: String,
    view: View,
    bounds: [f64; 4],
    /// Sheet mm of view point (x, y): (x0 + scale x, y0 - scale y).
    x0: f64,
    y0: f64,
}

/// The views `view`, `pick` and `views` ask for. Canonical views look along the mesh's
/// axes (z up): the front (along y) or the side (along x) with z up and the eye on the
/// master's side (looking along +y or +x when the master is square to that axis), or the
/// top (down -z, up the chosen horizontal view's direction, so the front view's right is
/// the top view's right and its far side is at the top).
fn choose_views(mesh: &Mesh, master: &View, params: &Params) -> Result<Vec<NamedView>, NodeError> {
    let two = params.int("views")? == 2;
    if params.choice("view")? == "master" {
        let mut out = vec![NamedView {
            name: "master".into(),
            view: *master,
        }];
        if two {
            let rot = |v: DVec3| DVec3::new(-v.y, v.x, v.z);
            out.push(NamedView {
                name: "master turned 90 degrees about z".into(),
                view: View::new(rot(master.direction), rot(master.up), master.center),
            });
        }
        return Ok(out);
    }
    let (d, c) = (master.direction, master.center);
    let horizontal = |axis: DVec3, eye: &str| {
        let sign = if d.dot(axis) >= 0.0 { 1.0 } else { -1.0 };
        let side = if sign > 0.0 { "-" } else { "+" };
        NamedView {
            name: format!(
                "{} (eye at {side}{eye})",
                if eye == "y" { "front" } else { "side" }
            ),
            view: View::new(sign * axis, DVec3::Z, c),
        }
    };
    let top = |front: &NamedView| NamedView {
        name: "top".into(),
        view: View::new(-DVec3::Z, front.view.direction, c),
    };
    let (front, side) = (horizontal(DVec3::Y, "y"), horizontal(DVec3::X, "x"));
    let (horizontal, top_wins) = match params.choice("pick")? {
        "area" => {
            let areas = projected_areas(mesh, &[front.view, side.view, top(&front).view]);
            // ties go to the axis nearer the master
            let side_wins = areas[1] > areas[0] || (areas[1] == areas[0] && d.x.abs() > d.y.abs());
            let (h, a) = if side_wins {
                (side, areas[1])
            } else {
                (front, areas[0])
            };
            (h, areas[2] > a)
        }
        _ => {
            let h = if d.x.abs() > d.y.abs() { side } else { front };
            // looking down more than along either horizontal axis (never from below)
            (h, -d.z > d.x.abs().max(d.y.abs()))
        }
    };
    Ok(if two {
        let t = top(&horizontal);
        vec![horizontal, t]
    } else if top_wins {
        vec![top(&horizontal)]
    } else {
        vec![horizontal]
    })
}

/// Pixels covered by the mesh in each view, on one pixel size for all (the largest view
/// span in 256 px), so the counts compare.
fn projected_areas(mesh: &Mesh, views: &[View]) -> Vec<usize> {
    let all: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
    let bounds: Vec<[f64; 4]> = views.iter().map(|v| ortho::bounds(mesh, &all, v)).collect();
    let span = bounds
        .iter()
        .map(|b| (b[2] - b[0]).max(b[3] - b[1]))
        .fold(0.0, f64::max);
    let pixel = if span > 0.0 && span.is_finite() {
        span / 256.0
    } else {
        1.0
    };
    views
        .iter()
        .zip(&bounds)
        .map(|(v, b)| {
            let frame = Frame {
                x0: b[0] - pixel,
                y_top: b[3] + pixel,
                pixel,
                width: ((b[2] - b[0]) / pixel).ceil() as usize + 2,
                height: ((b[3] - b[1]) / pixel).ceil() as usize + 2,
            };
            ortho::rasterize(mesh, &all, v, &frame)
                .coverage()
                .iter()
                .filter(|&&m| m)
                .count()
        })
        .collect()
}

/// The largest scale (mm per unit) at which the views fit inside `inner`, `sep` mm apart,
/// side by side or stacked.
fn fit_scale(bounds: &[[f64; 4]], inner: [f64; 4], sep: f64, stacked: bool) -> Result<f64, NodeError> {
    let w = bounds.iter().map(|b| b[2] - b[0]);
    let h = bounds.iter().map(|b| b[3] - b[1]);
    let (aw, ah) = (inner[2] - inner[0], inner[3] - inner[1]);
    let (need_w, need_h, room_w, room_h) = if stacked {
        (w.fold(0.0, f64::max), h.sum::<f64>(), aw, ah - sep)
    } else {
        (w.sum::<f64>(), h.fold(0.0, f64::max), aw - sep, ah)
    };
    if room_w <= 0.0 || room_h <= 0.0 {
        return Err(NodeError::new(format!(
            "view_gap ({sep} mm) leaves no room for the views inside the paper's margins"
        )));
    }
    Ok(match (need_w > 0.0, need_h > 0.0) {
        (true, true) => (room_w / need_w).min(room_h / need_h),
        (true, false) => room_w / need_w,
        (false, true) => room_h / need_h,
        (false, false) => 1.0,
    })
}

/// The views at `scale`, centred inside `inner`: side by side left to right, each centred
/// vertically, or stacked, the second above the first (the top view above the front, as
/// in third-angle projection), each centred horizontally (a front and its top view share
/// their x extent, so they line up).
fn place(
    views: &[NamedView],
    bounds: &[[f64; 4]],
    inner: [f64; 4],
    sep: f64,
    stacked: bool,
    scale: f64,
) -> Vec<Placed> {
    let [ix0, iy0, ix1, iy1] = inner;
    let gaps = sep * (views.len().max(1) - 1) as f64;
    let mut out: Vec<Placed> = Vec::new();
    if stacked {
        let total: f64 = bounds.iter().map(|b| scale * (b[3] - b[1])).sum::<f64>() + gaps;
        let mut top = iy0 + 0.5 * (iy1 - iy0 - total);
        for (v, b) in views.iter().zip(bounds).rev() {
            out.push(Placed {
                name: v.name.clone(),
                view: v.view,
                bounds: *b,
                x0: 0.5 * (ix0 + ix1) - scale * 0.5 * (b[0] + b[2]),
                y0: top + scale * b[3],
            });
            top += scale * (b[3] - b[1]) + sep;
        }
        out.reverse();
    } else {
        let total: f64 = bounds.iter().map(|b| scale * (b[2] - b[0])).sum::<f64>() + gaps;
        let mut left = ix0 + 0.5 * (ix1 - ix0 - total);
        for (v, b) in views.iter().zip(bounds) {
            out.push(Placed {
                name: v.name.clone(),
                view: v.view,
                bounds: *b,
                x0: left - scale * b[0],
                y0: 0.5 * (iy0 + iy1) + scale * 0.5 * (b[1] + b[3]),
            });
            left += scale * (b[2] - b[0]) + sep;
        }
    }
    out
}

/// The layout's scale (mm per mesh unit) when the optional `layout` input is connected.
fn common_scale(inputs: &Inputs) -> Result<Option<f64>, NodeError> {
    if inputs.get("layout").is_none() {
        return Ok(None);
    }
    let l = inputs.data("layout")?;
    match l.get("scale").and_then(Json::as_f64) {
        Some(s) if s > 0.0 && s.is_finite() => Ok(Some(s)),
        _ => Err(NodeError::new(
            "input \"layout\" has no positive \"scale\" (mm per mesh unit): connect the layout node's output",
        )),
    }
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let mesh = inputs.mesh("mesh")?;
    let cameras = inputs.data("cameras")?;
    let master = cameras
        .get("master")
        .ok_or_else(|| NodeError::new("input \"cameras\" has no \"master\" camera"))?;
    let master = View::from_json(master).map_err(|e| NodeError::new(format!("the master {e}")))?;
    let n_parts = mesh.part_names.len();
    if n_parts == 0 || mesh.triangles.is_empty() {
        return Err(NodeError::new("the mesh has no triangles or no parts to draw"));
    }
    let paper = Paper::from_params(params)?;
    paper.check_print(ctx.print)?;
    let s = params.float("resolution")?;
    let scale_px = PixelScale { px_per_mm: s };
    let px = |name: &str| sheet::length_px(params, name, scale_px);
    let outline_px = px("outline_width")?;
    let line_px = px("texture_width")?;
    let pattern = Pattern {
        pitch: px("texture_spacing")?.max(1.0),
        line: line_px,
        dot: px("dot_diameter")?,
    };
    let gap_px = px("gap")?;
    let view_gap_mm = px("view_gap")? / s;
    let textured = params.choice("texture")? == "uniform";
    let reuse = params.choice("extra_parts")? == "reuse";
    let (sw, sh) = paper.pixels(s);
    ctx.limits.check_raster(
        "the baseline sheet and its layers",
        sw as u64,
        sh as u64,
        2 * n_parts as u64 + 8,
    )?;

    // ---- views, fitted with one scale (the layout's, or the largest that fits)
    let views = choose_views(mesh, &master, params)?;
    let all: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
    let bounds: Vec<[f64; 4]> = views.iter().map(|v| ortho::bounds(mesh, &all, &v.view)).collect();
    let inner = paper.inner();
    let sep = if views.len() > 1 { view_gap_mm } else { 0.0 };
    let arrangement = params.choice("arrangement")?;
    let fit_of = |stacked: bool| fit_scale(&bounds, inner, sep, stacked);
    let stacked = match arrangement {
        "side-by-side" => false,
        "stacked" => true,
        // the arrangement drawing the views larger; side by side on ties
        _ => views.len() > 1 && fit_of(true)? > fit_of(false)? * (1.0 + 1e-9),
    };
    let fitted = fit_of(stacked)?;
    let (scale, scale_source) = match common_scale(inputs)? {
        None => (fitted, "fitted to the paper"),
        Some(common) => {
            if common > fitted * (1.0 + 1e-3) {
                return Err(NodeError::new(format!(
                    "input \"layout\": at the layout's scale ({common} mm per unit) the {} do not fit inside the paper's margins (at most {} mm per unit here); give the baseline fewer views, a smaller view_gap or another arrangement, or leave \"layout\" unconnected to fit the baseline on its own",
                    if views.len() > 1 { "views" } else { "view" },
                    sheet::r6(fitted)
                )));
            }
            (common, "the layout's (one scale for both sheets)")
        }
    };
    let placed = place(&views, &bounds, inner, sep, stacked, scale);

    // ---- per view: visible regions, cut around nearer parts, outlined and textured
    let sheet_win = Window {
        col0: 0,
        row0: 0,
        col1: sw as i64,
        row1: sh as i64,
    };
    // pixel centres more than gap + 1 px apart leave the gap between the pixels' edges with
    // a pixel to spare (as composite): with only half a pixel, a gap of exactly 3 mm at the
    // sheet's 10 px/mm measured 2.95-2.98 mm once the export resampled it to 300 dpi
    let cut = gap_px + 1.0;
    let opening = line_px / 2.0;
    // per view, per part: the drawn region
    let mut regions: Vec<Vec<Option<Canvas>>> = Vec::new();
    let mut visible_px = vec![0usize; n_parts];
    for p in &placed {
        let b = p.bounds;
        let mm = [
            p.x0 + scale * b[0],
            p.y0 - scale * b[3],
            p.x0 + scale * b[2],
            p.y0 - scale * b[1],
        ];
        let win = Window::covering(s, mm, 2).intersect(&sheet_win);
        let frame = Frame {
            x0: (win.col0 as f64 / s - p.x0) / scale,
            y_top: (p.y0 - win.row0 as f64 / s) / scale,
            pixel: 1.0 / (s * scale),
            width: win.width(),
            height: win.height(),
        };
        let raster = ortho::rasterize(mesh, &all, &p.view, &frame);
        let ids = raster.part_ids(mesh);
        let visible: Vec<Option<Canvas>> = (0..n_parts)
            .into_par_iter()
            .map(|j| {
                let mut c = Canvas::new(s, win);
                ndarray::Zip::from(&mut c.mask)
                    .and(&ids)
                    .for_each(|m, &id| *m = id == j as u32);
                let content = c.content();
                (!content.is_empty()).then(|| c.reframed(content))
            })
            .collect();
        for (j, v) in visible.iter().enumerate() {
            visible_px[j] += v.as_ref().map_or(0, |c| c.count());
        }
        let grown: Vec<Option<Canvas>> = visible
            .par_iter()
            .map(|v| v.as_ref().map(|c| c.grown(cut)))
            .collect();
        // the farther of every close pair loses what lies within the cut of the nearer
        let depth_at = |c: &Canvas, zone: &Canvas| -> Option<f64> {
            let (mut sum, mut n) = (0.0f64, 0usize);
            for ((r, col), &m) in c.mask.indexed_iter() {
                let (sc, sr) = (c.col0 + col as i64, c.row0 + r as i64);
                if m && zone.get(sc, sr) {
                    sum += raster.depth[[(sr - win.row0) as usize, (sc - win.col0) as usize]] as f64;
                    n += 1;
                }
            }
            (n > 0).then(|| sum / n as f64)
        };
        let mut drawn: Vec<Option<Canvas>> = visible.clone();
        for i in 0..n_parts {
            for j in i + 1..n_parts {
                let (Some(vi), Some(vj), Some(gi), Some(gj)) =
                    (&visible[i], &visible[j], &grown[i], &grown[j])
                else {
                    continue;
                };
                if gi.window().intersect(&vj.window()).is_empty() {
                    continue;
                }
                let (Some(dj), Some(di)) = (depth_at(vj, gi), depth_at(vi, gj)) else {
                    continue;
                };
                let (far, near_grown) = if dj < di { (i, gj) } else { (j, gi) };
                if let Some(d) = drawn[far].as_mut() {
                    d.paint(near_grown, false);
                }
            }
        }
        let drawn: Vec<Option<Canvas>> = drawn
            .into_par_iter()
            .map(|d| {
                let d = d?;
                let opened = if opening > 0.0 {
                    let mut eroded = d.clone();
                    eroded.paint(&d.inner_outline(opening), false);
                    let mut o = eroded.grown(opening);
                    o.keep_within(&d);
                    o
                } else {
                    d
                };
                let content = opened.content();
                (!content.is_empty()).then(|| opened.reframed(content))
            })
            .collect();
        regions.push(drawn);
    }

    // ---- textures: largest drawn parts first
    let drawn_px: Vec<usize> = (0..n_parts)
        .map(|j| {
            regions
                .iter()
                .map(|v| v[j].as_ref().map_or(0, |c| c.count()))
                .sum()
        })
        .collect();
    let grouping = params.choice("texture_groups")?;
    let groups = texture_groups(mesh, cameras, grouping)?;
    let group_px: Vec<usize> = groups
        .iter()
        .map(|g| g.parts.iter().map(|&j| drawn_px[j]).sum())
        .collect();
    let mut by_size: Vec<usize> = (0..groups.len()).filter(|&g| group_px[g] > 0).collect();
    by_size.sort_by(|&a, &b| group_px[b].cmp(&group_px[a]).then(a.cmp(&b)));
    let mut texture_of: Vec<Option<usize>> = vec![None; n_parts];
    let mut group_texture: Vec<Option<usize>> = vec![None; groups.len()];
    if textured {
        let graph_nb = graph_neighbours(inputs, mesh)?;
        let near = (3.0 * cut).max(1.0);
        let parts_touch = |i: usize, j: usize| {
            graph_nb.contains(&(i.min(j), i.max(j)))
                || regions.iter().any(|v| match (&v[i], &v[j]) {
                    (Some(a), Some(b)) => close(a, b, near),
                    _ => false,
                })
        };
        let mut uses = [0usize; 5];
        for (rank, &g) in by_size.iter().enumerate() {
            let t = if rank < TEXTURES.len() {
                rank
            } else if reuse {
                let taken: BTreeSet<usize> = (0..groups.len())
                    .filter(|&h| h != g && group_texture[h].is_some())
                    .filter(|&h| {
                        groups[h]
                            .parts
                            .iter()
                            .any(|&i| groups[g].parts.iter().any(|&j| parts_touch(i, j)))
                    })
                    .filter_map(|h| group_texture[h])
                    .collect();
                let pick =
                    |free: &dyn Fn(usize) -> bool| (0..5).filter(|&t| free(t)).min_by_key(|&t| (uses[t], t));
                pick(&|t| !taken.contains(&t))
                    .or_else(|| pick(&|_| true))
                    .expect("five textures")
            } else {
                continue;
            };
            group_texture[g] = Some(t);
            for &j in groups[g].parts.iter().filter(|&&j| drawn_px[j] > 0) {
                texture_of[j] = Some(t);
            }
            uses[t] += 1;
        }
    }

    // ---- outlines and textures, as sheet layers
    let per_part: Vec<(Option<Canvas>, Option<Canvas>)> = (0..n_parts)
        .into_par_iter()
        .map(|j| {
            let mut outline: Option<Canvas> = None;
            let mut texture: Option<Canvas> = None;
            for v in &regions {
                let Some(r) = &v[j] else { continue };
                let o = r.inner_outline(outline_px);
                if let Some(t) = texture_of[j] {
                    let mut inside = r.clone();
                    inside.paint(&o, false);
                    let textured = if TEXTURES[t] == "cross" {
                        cross_grid(&inside, &pattern)
                    } else {
                        let mut c = inside;
                        let (c0, r0) = (c.col0, c.row0);
                        for ((row, col), m) in c.mask.indexed_iter_mut() {
                            if *m && !pattern.covers(t, c0 + col as i64, r0 + row as i64) {
                                *m = false;
                            }
                        }
                        c
                    };
                    // slivers thinner than a line, where a line runs along the clip, go
                    let textured = without_nibs(opened(textured, (pattern.line - 1.0) / 2.0));
                    // and of lines, the pieces the clip leaves shorter than the gap: a finger
                    // reads them as dots, and the laser's rules, as slivers (dots stay dots)
                    let textured = if TEXTURES[t] == "dots" {
                        without_partial_dots(textured, pattern.dot, PARTIAL_DOT)
                    } else {
                        without_stubs(textured, gap_px)
                    };
                    texture = Some(union(texture, textured));
                }
                outline = Some(union(outline, o));
            }
            (outline, texture)
        })
        .collect();
    let mut layers = Vec::new();
    let mut sheet = Canvas::new(s, sheet_win);
    for (j, (o, t)) in per_part.iter().enumerate() {
        let name = &mesh.part_names[j];
        if let Some(o) = o {
            sheet.paint(o, true);
            layers.push(Layer {
                name: format!("{name} outline"),
                mask: o.to_sheet(sw, sh),
                meta: json!({"part": name, "role": "outline"}),
            });
        }
        if let (Some(t), Some(k)) = (t, texture_of[j]) {
            if t.count() > 0 {
                sheet.paint(t, true);
                layers.push(Layer {
                    name: format!("{name} texture"),
                    mask: t.to_sheet(sw, sh),
                    meta: json!({"part": name, "role": "texture", "texture": TEXTURES[k]}),
                });
            }
        }
    }
    let sheet_mask: Array2<bool> = sheet.mask;
    let mm2 = |n: usize| sheet::r6(n as f64 / (s * s));
    let legend = json!({
        "paper": paper.to_json(),
        "resolution_px_per_mm": sheet::r6(s),
        "scale_mm_per_unit": sheet::r6(scale),
        "scale_from": scale_source,
        "texture": if textured { "uniform" } else { "none" },
        "texture_groups": grouping,
        "arrangement": if placed.len() < 2 { "single" } else if stacked { "stacked" } else { "side-by-side" },
        "views": placed.iter().map(|p| json!({
            "name": p.name,
            "camera": p.view.to_json(),
            "bounds_mm": [
                sheet::r6(p.x0 + scale * p.bounds[0]), sheet::r6(p.y0 - scale * p.bounds[3]),
                sheet::r6(p.x0 + scale * p.bounds[2]), sheet::r6(p.y0 - scale * p.bounds[1]),
            ],
        })).collect::<Vec<_>>(),
        "textures": (0..5).map(|t| json!({
            "name": TEXTURES[t],
            "spacing_mm": sheet::r6(pattern.pitch / s),
            "line_width_mm": if TEXTURES[t] == "dots" { Json::Null } else { json!(sheet::r6(line_px / s)) },
            "dot_diameter_mm": if TEXTURES[t] == "dots" { json!(sheet::r6(pattern.dot / s)) } else { Json::Null },
            "orientations_deg": orientations(t),
            "parts": (0..n_parts).filter(|&j| texture_of[j] == Some(t)).map(|j| mesh.part_names[j].as_str()).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "groups": groups.iter().enumerate().map(|(g, gr)| json!({
            "parts": gr.parts.iter().map(|&j| mesh.part_names[j].as_str()).collect::<Vec<_>>(),
            "stem": gr.stem,
            "texture": group_texture[g].map(|t| TEXTURES[t]),
            "drawn_mm2": mm2(group_px[g]),
        })).collect::<Vec<_>>(),
        "parts": (0..n_parts).map(|j| json!({
            "name": mesh.part_names[j],
            "texture": texture_of[j].map(|t| TEXTURES[t]),
            "visible_mm2": mm2(visible_px[j]),
            "drawn_mm2": mm2(drawn_px[j]),
            "drawn": drawn_px[j] > 0,
            "note": if visible_px[j] == 0 { "hidden in every view" }
                    else if drawn_px[j] == 0 { "too small to draw after the gaps" }
                    else { "" },
        })).collect::<Vec<_>>(),
    });
    let picture = mask_image(&sheet_mask);
    Ok(Outputs::from([
        ("sheet", Value::Mask(sheet_mask)),
        ("layers", Value::Layers(layers)),
        ("picture", Value::Image(picture)),
        ("legend", Value::Data(legend)),
    ]))
}

/// Parts that share one texture.
struct Group {
    parts: Vec<usize>,
    /// The name stem all its parts share, if they share one.
    stem: Option<String>,
}

/// The texture groups of `texture_groups`: `"per-part"` every part alone; `"repeats"` the
/// parts the cameras node found to be rigid repeats or mirror images of each other
/// (`repeat_of`, `mirror_of`) together; `"semantic"` also the parts whose names share a
/// stem ([`name_stem`]). Groups are in the order of their first part.
fn texture_groups(mesh: &Mesh, cameras: &Json, grouping: &str) -> Result<Vec<Group>, NodeError> {
    let names = &mesh.part_names;
    let n = names.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let join = |parent: &mut Vec<usize>, a: usize, b: usize| {
        let (ra, rb) = (root(parent, a), root(parent, b));
        parent[ra.max(rb)] = ra.min(rb);
    };
    if grouping != "per-part" {
        let index: BTreeMap<&str, usize> = names.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
        let find = |n: &str| {
            index.get(n).copied().ok_or_else(|| {
                NodeError::new(format!(
                    "input \"cameras\" names a part {n:?} the mesh does not have"
                ))
            })
        };
        for c in cameras
            .get("parts")
            .and_then(Json::as_array)
            .into_iter()
            .flatten()
        {
            let Some(name) = c.get("name").and_then(Json::as_str) else {
                continue;
            };
            let k = find(name)?;
            for key in ["repeat_of", "mirror_of"] {
                if let Some(other) = c.get(key).and_then(Json::as_str) {
                    join(&mut parent, k, find(other)?);
                }
            }
        }
    }
    let stems: Vec<Option<String>> = names.iter().map(|n| name_stem(n)).collect();
    if grouping == "semantic" {
        let mut first: BTreeMap<&str, usize> = BTreeMap::new();
        for (j, st) in stems.iter().enumerate() {
            if let Some(st) = st {
                let f = *first.entry(st.as_str()).or_insert(j);
                join(&mut parent, f, j);
            }
        }
    }
    let mut groups: Vec<Group> = Vec::new();
    let mut slot: BTreeMap<usize, usize> = BTreeMap::new();
    for (j, stem) in stems.iter().enumerate().take(n) {
        let r = root(&mut parent, j);
        let g = *slot.entry(r).or_insert_with(|| {
            groups.push(Group {
                parts: Vec::new(),
                stem: stem.clone(),
            });
            groups.len() - 1
        });
        if groups[g].stem != *stem {
            groups[g].stem = None;
        }
        groups[g].parts.push(j);
    }
    Ok(groups)
}

/// Words that say where a part sits, not what it is: "leg-front-left" and "LegBackRight"
/// are both legs.
const POSITION_WORDS: &[&str] = &[
    "left", "right", "front", "back", "rear", "top", "bottom", "upper", "lower", "inner", "outer", "middle",
    "mid", "center", "centre", "lt", "rt", "fl", "fr", "bl", "br", "rl", "rr", "lf", "rf", "lb", "rb",
];

/// Default object names of modelling tools and file formats, which say nothing of the part
/// ("Cube.001", "Object_12"): no stem.
const DEFAULT_NAMES: &[&str] = &[
    "object",
    "mesh",
    "cube",
    "cylinder",
    "sphere",
    "uvsphere",
    "icosphere",
    "plane",
    "circle",
    "cone",
    "torus",
    "part",
    "group",
    "node",
    "default",
    "shape",
    "geometry",
    "primitive",
    "polysurface",
    "model",
    "solid",
    "obj",
    "geo",
];

/// The semantic stem of a part name: its words (split at anything not a letter or digit, at
/// lower-to-upper case changes, before the last capital of a run of capitals followed by a
/// lower-case letter, and between letters and digits), in lower case, without numbers,
/// single letters (enumerations as in "leg-a", sides as in "arm.L") and position words
/// (left, right, front, back, top, bottom, upper, lower, fl, br, ...) unless nothing else
/// is left. "leg_1", "leg.001", "Leg2", "leg-a", "leg-fl" and "LegFrontLeft" are all "leg";
/// "ShortCloset_LeftDoor" is "short closet door"; "back" stays "back". `None` for a name
/// with no letters or a tool's default name.
pub(crate) fn name_stem(name: &str) -> Option<String> {
    let mut words: Vec<String> = Vec::new();
    let mut word = String::new();
    let mut prev: Option<char> = None;
    for ch in name.chars() {
        if !ch.is_alphanumeric() {
            if !word.is_empty() {
                words.push(std::mem::take(&mut word));
            }
            prev = None;
            continue;
        }
        if let Some(p) = prev {
            let letter_digit = p.is_numeric() != ch.is_numeric();
            let camel = p.is_lowercase() && ch.is_uppercase();
            if letter_digit || camel {
                words.push(std::mem::take(&mut word));
            } else if p.is_uppercase() && ch.is_lowercase() && word.chars().count() > 1 {
                // "HTTPServer": "HTTP", "Server"
                let last = word.pop().expect("a non-empty word");
                words.push(std::mem::take(&mut word));
                word.push(last);
            }
        }
        word.push(ch);
        prev = Some(ch);
    }
    if !word.is_empty() {
        words.push(word);
    }
    let words: Vec<String> = words
        .into_iter()
        .map(|w| w.to_lowercase())
        .filter(|w| !w.chars().all(char::is_numeric))
        .collect();
    let kept: Vec<&str> = words
        .iter()
        .map(String::as_str)
        .filter(|w| w.chars().count() > 1 && !POSITION_WORDS.contains(w))
        .collect();
    // a name of only position words or letters ("back", "top") is its own stem
    let kept = if kept.is_empty() {
        words.iter().map(String::as_str).collect()
    } else {
        kept
    };
    if kept.is_empty() || DEFAULT_NAMES.contains(&kept.concat().as_str()) {
        return None;
    }
    Some(kept.join(" "))
}

fn union(a: Option<Canvas>, b: Canvas) -> Canvas {
    match a {
        None => b,
        Some(a) => {
            let mut u = a.reframed(a.window().union(&b.window()));
            u.paint(&b, true);
            u
        }
    }
}

/// Whether two regions come within `d` px of each other.
fn close(a: &Canvas, b: &Canvas, d: f64) -> bool {
    if a.window()
        .grown(d.ceil() as i64 + 1)
        .intersect(&b.window())
        .is_empty()
    {
        return false;
    }
    a.min_distance(b).is_some_and(|m| m <= d)
}

/// Pairs (smaller, larger part index) adjacent in the optional part graph.
fn graph_neighbours(inputs: &Inputs, mesh: &Mesh) -> Result<BTreeSet<(usize, usize)>, NodeError> {
    let mut out = BTreeSet::new();
    if inputs.get("graph").is_none() {
        return Ok(out);
    }
    let g = inputs.data("graph")?;
    let index: BTreeMap<&str, usize> = mesh
        .part_names
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i))
        .collect();
    for e in g.get("edges").and_then(Json::as_array).into_iter().flatten() {
        let names: Vec<&str> = e
            .get("parts")
            .and_then(Json::as_array)
            .map(|a| a.iter().filter_map(Json::as_str).collect())
            .unwrap_or_default();
        let [a, b] = names.as_slice() else {
            return Err(NodeError::new(format!(
                "input \"graph\": an edge without two part names: {e}"
            )));
        };
        let find = |n: &str| {
            index.get(n).copied().ok_or_else(|| {
                NodeError::new(format!(
                    "input \"graph\" names a part {n:?} the mesh does not have"
                ))
            })
        };
        let (i, j) = (find(a)?, find(b)?);
        out.insert((i.min(j), i.max(j)));
    }
    Ok(out)
}

#[cfg(test)]
mod tests;

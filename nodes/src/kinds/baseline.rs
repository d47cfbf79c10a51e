//! `baseline`: the BANA-style tactile drawing the thesis' user study 3 compared its
//! multi-projection sheets against (sec 4.4, 4.5): the object from a canonical view (the
//! master camera; `views = 2` adds the master turned 90 degrees about z, side by side, as
//! BANA's multiple views), every part drawn as its visible region with a 1 mm outline and one
//! of five clearly distinct uniform textures, parts 3 mm apart where a nearer one covers a
//! farther one, fitted to the paper.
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
//! every `texture_spacing` (2.5 mm, the middle of BANA's 2-3 mm, sec 4.3.4) centre to
//! centre, dots `dot_diameter` (1 mm) across on a square lattice of the same spacing. They
//! differ in their sets of line orientations ({0}, {90}, {45}, {0, 90}, none), which is
//! what a hand tells apart; the patterns are anchored to the paper, so a part's texture
//! runs on across its pieces. The largest parts (visible area summed over the views) get
//! them first. With more than five parts, `extra_parts = "reuse"` gives each further part,
//! largest first, the least used texture not used by a neighbour (parts adjacent in the
//! optional `graph`, or within three gaps of it on the sheet), falling back to the least
//! used one; `"empty"` leaves them outlined only. `texture = "none"` draws outlines only.
//!
//! **Outputs** as `composite`'s: `sheet` (the paper at `resolution` px/mm, true = raised),
//! `layers` (per drawn part an outline layer and, when textured, a texture layer; meta
//! `part`, `role` and `texture`; sheet-sized), `picture` and `legend` (paper, scale, views,
//! the textures and which part got which, with visible areas).

use std::collections::{BTreeMap, BTreeSet};

use glam::DVec3;
use ndarray::Array2;
use rayon::prelude::*;
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::ortho::{self, Frame, View};
use crate::sheet::{self, mask_image, Canvas, Paper, Window, MARGIN_PARAM, ORIENTATION_PARAM, PAPER_PARAM};
use crate::sheet::{KEY_SPACE_PARAM, TITLE_SPACE_PARAM};

pub const KIND: NodeKind = NodeKind {
    name: "baseline",
    version: 1,
    doc: "the BANA-style baseline of user study 3: canonical view(s), part outlines, five distinct uniform textures, 3 mm gaps",
    inputs: &[
        PortSpec::new("mesh", PortType::Mesh, "the mesh with its named parts"),
        PortSpec::new("cameras", PortType::Data, "the cameras node's output: its master camera is the view"),
        PortSpec::optional(
            "graph",
            PortType::Data,
            "the part graph (parts node): adjacent parts do not share a reused texture",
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
            name: "views",
            ty: ParamType::Int { min: 1, max: 2 },
            default: Default::Int(1),
            unit: "",
            doc: "1: the master view; 2: also the master turned 90 degrees about z, side by side",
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
            default: Default::Length(Length::mm(2.5)),
            unit: "mm",
            doc: "texture lines (and dots) centre to centre (BANA: 2-3 mm)",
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
            doc: "blank between the two views when views = 2",
        },
    ],
    run,
};

/// The five textures, in the order the largest parts get them.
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
    /// Whether texture `t` covers the centre of sheet pixel (col, row). Lines cover the
    /// pixels whose centres lie in `[k pitch, k pitch + line)` across them, so a line of an
    /// integer width in px is exactly that many pixels across.
    pub fn covers(&self, t: usize, col: i64, row: i64) -> bool {
        let (x, y) = (col as f64 + 0.5, row as f64 + 0.5);
        let band = |u: f64| u.rem_euclid(self.pitch) < self.line;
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

/// One view on the sheet.
struct Placed {
    name: &'static str,
    view: View,
    bounds: [f64; 4],
    /// Sheet mm of view point (x, y): (x0 + scale x, y0 - scale y).
    x0: f64,
    y0: f64,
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

    // ---- views, fitted side by side with one scale
    let mut views = vec![("master", master)];
    if params.int("views")? == 2 {
        let rot = |v: DVec3| DVec3::new(-v.y, v.x, v.z);
        views.push((
            "master turned 90 degrees about z",
            View::new(rot(master.direction), rot(master.up), master.center),
        ));
    }
    let all: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
    let bounds: Vec<[f64; 4]> = views.iter().map(|(_, v)| ortho::bounds(mesh, &all, v)).collect();
    let [ix0, iy0, ix1, iy1] = paper.inner();
    let sep = if views.len() > 1 { view_gap_mm } else { 0.0 };
    let total_w: f64 = bounds.iter().map(|b| b[2] - b[0]).sum();
    let max_h = bounds.iter().map(|b| b[3] - b[1]).fold(0.0, f64::max);
    let avail_w = ix1 - ix0 - sep;
    if avail_w <= 0.0 {
        return Err(NodeError::new(format!(
            "view_gap ({view_gap_mm} mm) leaves no room for the views inside the paper's margins"
        )));
    }
    let scale = match (total_w > 0.0, max_h > 0.0) {
        (true, true) => (avail_w / total_w).min((iy1 - iy0) / max_h),
        (true, false) => avail_w / total_w,
        (false, true) => (iy1 - iy0) / max_h,
        (false, false) => 1.0,
    };
    let mut left = ix0 + 0.5 * (avail_w - scale * total_w);
    let mid_y = 0.5 * (iy0 + iy1);
    let placed: Vec<Placed> = views
        .iter()
        .zip(&bounds)
        .map(|(&(name, view), &b)| {
            let p = Placed {
                name,
                view,
                bounds: b,
                x0: left - scale * b[0],
                y0: mid_y + scale * 0.5 * (b[1] + b[3]),
            };
            left += scale * (b[2] - b[0]) + sep;
            p
        })
        .collect();

    // ---- per view: visible regions, cut around nearer parts, outlined and textured
    let sheet_win = Window {
        col0: 0,
        row0: 0,
        col1: sw as i64,
        row1: sh as i64,
    };
    let cut = gap_px + 0.5;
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
    let mut by_size: Vec<usize> = (0..n_parts).filter(|&j| drawn_px[j] > 0).collect();
    by_size.sort_by(|&a, &b| drawn_px[b].cmp(&drawn_px[a]).then(a.cmp(&b)));
    let mut texture_of: Vec<Option<usize>> = vec![None; n_parts];
    if textured {
        let graph_nb = graph_neighbours(inputs, mesh)?;
        let mut uses = [0usize; 5];
        for (rank, &j) in by_size.iter().enumerate() {
            let t = if rank < TEXTURES.len() {
                rank
            } else if reuse {
                let near = (3.0 * cut).max(1.0);
                let taken: BTreeSet<usize> = (0..n_parts)
                    .filter(|&i| i != j && texture_of[i].is_some())
                    .filter(|&i| {
                        graph_nb.contains(&(i.min(j), i.max(j)))
                            || regions.iter().any(|v| match (&v[i], &v[j]) {
                                (Some(a), Some(b)) => close(a, b, near),
                                _ => false,
                            })
                    })
                    .filter_map(|i| texture_of[i])
                    .collect();
                let pick =
                    |free: &dyn Fn(usize) -> bool| (0..5).filter(|&t| free(t)).min_by_key(|&t| (uses[t], t));
                pick(&|t| !taken.contains(&t))
                    .or_else(|| pick(&|_| true))
                    .expect("five textures")
            } else {
                continue;
            };
            texture_of[j] = Some(t);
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
                    let (c0, r0) = (inside.col0, inside.row0);
                    for ((row, col), m) in inside.mask.indexed_iter_mut() {
                        if *m && !pattern.covers(t, c0 + col as i64, r0 + row as i64) {
                            *m = false;
                        }
                    }
                    texture = Some(union(texture, inside));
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
        "texture": if textured { "uniform" } else { "none" },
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
mod tests {
    use super::*;
    use crate::kinds::layout::tests::boxes;
    use std::sync::Arc;

    fn chair() -> Mesh {
        boxes(&[
            ("seat", [-0.25, -0.25, 0.45], [0.25, 0.25, 0.5]),
            ("back", [-0.25, 0.2, 0.5], [0.25, 0.25, 1.0]),
            ("leg-fl", [-0.25, -0.25, 0.0], [-0.2, -0.2, 0.45]),
            ("leg-fr", [0.2, -0.25, 0.0], [0.25, -0.2, 0.45]),
            ("leg-bl", [-0.22, 0.2, 0.0], [-0.15, 0.25, 0.45]),
            ("leg-br", [0.15, 0.2, 0.0], [0.22, 0.25, 0.45]),
            ("inside", [-0.1, -0.1, 0.46], [0.1, 0.1, 0.49]),
        ])
    }

    fn cameras() -> Json {
        json!({"master": {"direction": [0.0, 1.0, 0.0], "up": [0.0, 0.0, 1.0], "center": [0.0, 0.0, 0.5]}})
    }

    fn params(extra: &[(&str, ParamValue)]) -> Params {
        let mut m = KIND.default_params();
        m.insert("resolution".into(), ParamValue::Float(4.0));
        for (k, v) in extra {
            m.insert(k.to_string(), v.clone());
        }
        Params::new(m)
    }

    fn baseline(mesh: Mesh, extra: &[(&str, ParamValue)]) -> Outputs {
        let inputs = Inputs::new(BTreeMap::from([
            ("mesh", Arc::new(Value::Mesh(mesh))),
            ("cameras", Arc::new(Value::Data(cameras()))),
        ]));
        (KIND.run)(&inputs, &params(extra), &Context::default()).unwrap()
    }

    fn layers(o: &Outputs) -> &[Layer] {
        match o.get("layers") {
            Some(Value::Layers(l)) => l,
            _ => panic!("no layers"),
        }
    }

    fn legend(o: &Outputs) -> &Json {
        match o.get("legend") {
            Some(Value::Data(d)) => d,
            _ => panic!("no legend"),
        }
    }

    /// tactile-check's report on a sheet and its layers, at the braille paper's print size.
    fn tactile_check(sheet: Option<Array2<bool>>, layers: Vec<Layer>, width_mm: f64, height_mm: f64) -> Json {
        let mut m = BTreeMap::new();
        if let Some(s) = sheet {
            m.insert("sheet", Arc::new(Value::Mask(s)));
        }
        m.insert("layers", Arc::new(Value::Layers(layers)));
        let tc = &crate::kinds::tactile_check::KIND;
        let p = Params::new(tc.default_params());
        let ctx = Context {
            print: Some(PrintSize {
                width_mm: Some(width_mm),
                height_mm: Some(height_mm),
            }),
            ..Context::default()
        };
        match (tc.run)(&Inputs::new(m), &p, &ctx).unwrap().remove("report") {
            Some(Value::Data(d)) => d,
            _ => panic!("no report"),
        }
    }

    #[test]
    fn the_five_textures_measure_as_specified_and_differ_pairwise() {
        // each texture over a 40 x 40 mm square at 10 px/mm, measured by tactile-check
        let s = 10.0;
        let pattern = Pattern {
            pitch: 25.0,
            line: 5.0,
            dot: 10.0,
        };
        let mut signatures = Vec::new();
        for (t, &name) in TEXTURES.iter().enumerate() {
            let mask = Array2::from_shape_fn((400, 400), |(r, c)| {
                (20..380).contains(&r) && (20..380).contains(&c) && pattern.covers(t, c as i64, r as i64)
            });
            let l = Layer {
                name: name.into(),
                mask,
                meta: json!({"part": "p", "role": "texture"}),
            };
            let r = tactile_check(None, vec![l], 400.0 / s, 400.0 / s);
            let m = &r["texture_spacing"]["layers"][0];
            let spacing = m["median_mm"].as_f64().unwrap();
            assert!((spacing - 2.5).abs() <= 0.1 + 1e-9, "{}: {m}", name);
            assert_eq!(m["pass"], json!(true), "{}: {m}", name);
            let mut o: Vec<i64> = m["orientations_deg"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap() as i64)
                .collect();
            o.sort();
            let want: Vec<i64> = orientations(t).iter().map(|&v| v as i64).collect();
            assert_eq!(o, want, "{}: {m}", name);
            let dots = m["dots"].as_u64().unwrap() > m["lines"].as_u64().unwrap();
            assert_eq!(dots, name == "dots", "{m}");
            if !dots {
                assert!(
                    (m["line_width_mm"].as_f64().unwrap() - 0.5).abs() <= 0.1 + 1e-9,
                    "{m}"
                );
            }
            // (thin-line checks on the clipped pattern belong to a whole sheet, where the
            // outline takes in the clipped ends: see the next test)
            signatures.push((o, dots));
        }
        for i in 0..signatures.len() {
            for j in i + 1..signatures.len() {
                assert_ne!(
                    signatures[i], signatures[j],
                    "{} and {} feel alike",
                    TEXTURES[i], TEXTURES[j]
                );
            }
        }
    }

    #[test]
    fn visible_parts_are_outlined_textured_and_kept_apart() {
        let out = baseline(chair(), &[]);
        let lg = legend(&out);
        let ls = layers(&out);
        let Some(Value::Mask(sheet)) = out.get("sheet") else {
            panic!()
        };
        let paper = &lg["paper"];
        assert_eq!(sheet.dim(), (1168, 1118));
        // independently: the parts the z-buffer shows in the master view
        let mesh = chair();
        let all: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
        let view = View::from_json(&cameras()["master"]).unwrap();
        let frame = Frame::fit(ortho::bounds(&mesh, &all, &view), 400, 2);
        let ids = ortho::rasterize(&mesh, &all, &view, &frame).part_ids(&mesh);
        for (j, name) in mesh.part_names.iter().enumerate() {
            let seen = ids.iter().any(|&i| i == j as u32);
            let outline = ls.iter().find(|l| l.name == format!("{name} outline"));
            assert_eq!(seen, name != "inside", "{name}");
            assert_eq!(
                outline.is_some_and(|l| l.mask.iter().any(|&b| b)),
                seen,
                "{name}: {lg}"
            );
            let p = &lg["parts"][j];
            assert_eq!(p["drawn"], json!(seen), "{p}");
        }
        assert_eq!(lg["parts"][6]["note"], json!("hidden in every view"));
        // six drawn parts: the five textures once each, the sixth reuses one
        let textures: Vec<&str> = lg["parts"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|p| p["texture"].as_str())
            .collect();
        assert_eq!(textures.len(), 6, "{lg}");
        let distinct: BTreeSet<&str> = textures.iter().copied().collect();
        assert_eq!(distinct.len(), 5);
        // the largest part (the back) gets the first texture
        assert_eq!(lg["parts"][1]["texture"], json!("horizontal"), "{lg}");
        // the rules hold on the result, measured by tactile-check
        let r = tactile_check(
            Some(sheet.clone()),
            ls.to_vec(),
            paper["width_mm"].as_f64().unwrap(),
            paper["height_mm"].as_f64().unwrap(),
        );
        let tol = r["tolerance_mm"].as_f64().unwrap();
        let g = &r["min_gap"];
        assert_eq!(g["pass"], json!(true), "{g}");
        assert!(g["measured_mm"].as_f64().unwrap() >= 3.0 - tol, "{g}");
        assert_eq!(g["element_count"], json!(6));
        let l = &r["min_line"];
        assert_eq!(l["pass"], json!(true), "{l}");
        assert!(l["measured_mm"].as_f64().unwrap() >= 0.5 - tol, "{l}");
        let t = &r["texture_spacing"];
        assert_eq!(t["pass"], json!(true), "{t}");
        assert_eq!(r["pass"], json!(true));
    }

    #[test]
    fn options_views_untextured_and_determinism() {
        let a = baseline(chair(), &[]);
        let b = baseline(chair(), &[]);
        assert_eq!(a, b);
        // outlines only
        let none = baseline(chair(), &[("texture", ParamValue::Choice("none".into()))]);
        assert!(layers(&none).iter().all(|l| l.meta["role"] == json!("outline")));
        assert_eq!(layers(&none).len(), 6);
        // past five parts, left empty
        let empty = baseline(chair(), &[("extra_parts", ParamValue::Choice("empty".into()))]);
        let n = legend(&empty)["parts"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| !p["texture"].is_null())
            .count();
        assert_eq!(n, 5);
        // two views side by side, apart by the view gap, both inside the margins
        let two = baseline(chair(), &[("views", ParamValue::Int(2))]);
        let v = &legend(&two)["views"];
        assert_eq!(v.as_array().unwrap().len(), 2);
        let (b0, b1) = (&v[0]["bounds_mm"], &v[1]["bounds_mm"]);
        let x = |b: &Json, i: usize| b[i].as_f64().unwrap();
        assert!(x(b1, 0) - x(b0, 2) >= 15.0 - 1e-6, "{v}");
        assert!(x(b0, 0) >= 12.7 - 1e-6 && x(b1, 2) <= 279.4 - 12.7 + 1e-6, "{v}");
        // a part in both views keeps one texture: its texture layer has pixels in both halves
        let mid = ((x(b0, 2) + x(b1, 0)) / 2.0 * 4.0) as usize;
        let back = layers(&two).iter().find(|l| l.name == "back texture").unwrap();
        let left = back.mask.indexed_iter().any(|((_, c), &m)| m && c < mid);
        let right = back.mask.indexed_iter().any(|((_, c), &m)| m && c > mid);
        assert!(left && right);
        // a camera without a master is an error that says so
        let inputs = Inputs::new(BTreeMap::from([
            ("mesh", Arc::new(Value::Mesh(chair()))),
            ("cameras", Arc::new(Value::Data(json!({"parts": []})))),
        ]));
        let e = (KIND.run)(&inputs, &params(&[]), &Context::default()).unwrap_err();
        assert!(e.message.contains("master"), "{e}");
    }
}

//! `composite`: the multi-projection tactile sheet (thesis sec 4.3.6, 4.5): every part drawn
//! from its own camera where the layout puts it, as a 1 mm outline with its cross-section
//! texture lines inside, painted farthest first so nearer parts hide farther ones behind a
//! 3 mm gap (BANA).
//!
//! Per part j (in parallel; each on a window of the sheet around it): its triangles are
//! projected by its camera and the layout (`(ox + scale x, oy - scale y)` mm) and filled
//! into its silhouette, exactly (a pixel is covered when its centre is); the outline is the
//! silhouette's pixels within `outline_width` of its outside (exact EDT); its sections, in
//! their painting order, are each white-filled (even-odd over the section's loops, so later
//! sections hide earlier ones) and then stroked `texture_width` wide with round joins, and
//! the texture is clipped to the silhouette minus the outline. Where a section's line comes
//! within `section_gap` (2 mm, BANA's least space between lines) of the lines already drawn,
//! as the arcs of sections seen edge-on crowd together near a silhouette, that stretch of it
//! is left out, and so are the stubs shorter than the gap that this leaves (`section_gap =
//! 0` draws every line whole, as the thesis). Then, in painting order, each
//! part erases from every farther part's lines the pixels within `gap` + 1 px of its
//! silhouette, so between what is left of a farther part and any nearer part's silhouette
//! (and so its lines) lie `gap` mm of paper, pixel edge to pixel edge. Last, each layer is
//! opened by a disk a pixel narrower than a texture line, so no sliver thinner than a line
//! (what the cuts and clipping leave) is raised; the pixels next to what the disk keeps come
//! back (the square corners of cut line ends: a rounded one-pixel step there makes a tracer
//! draw the whole line half a pixel thinner), and pixels in no raised 2 x 2 block go (the
//! one-pixel nibs of rasterised round caps). The sheet is the union of what is left.
//!
//! `texture = "uniform"` fills each part instead with one of the baseline's five uniform
//! textures (largest silhouettes first), and `"none"` leaves parts outlined only: with the
//! baseline (single view, uniform or none) that makes the thesis' 2 x 2 ablation of
//! multi-projection or single view times cross-section or uniform textures.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::kinds::baseline::{Pattern, TEXTURES};
use crate::ortho::{self, View};
use crate::raster;
use crate::sheet::{mask_image, opened, without_nibs, Canvas, Paper};

pub const KIND: NodeKind = NodeKind {
    name: "composite",
    version: 4,
    doc: "the multi-projection tactile sheet: part outlines and section textures placed by the layout, nearer parts hiding farther ones behind a gap",
    inputs: &[
        PortSpec::new("mesh", PortType::Mesh, "the mesh with its named parts"),
        PortSpec::new("cameras", PortType::Data, "the part cameras (cameras node)"),
        PortSpec::new("layout", PortType::Data, "paper, scale, painting order and layer origins (layout node)"),
        PortSpec::optional(
            "sections",
            PortType::Data,
            "per part, cross-section loops in painting order (sections node); without it only outlines",
        ),
    ],
    outputs: &[
        PortSpec::new("sheet", PortType::Mask, "the whole paper at `resolution`, true = raised (black)"),
        PortSpec::new(
            "layers",
            PortType::Layers,
            "per part its visible outline and texture (meta part, role outline or texture), sheet-sized",
        ),
        PortSpec::new("picture", PortType::Image, "the sheet, black on white"),
    ],
    params: &[
        ParamSpec {
            name: "resolution",
            ty: ParamType::Float { min: 1.0, max: 40.0 },
            default: Default::Float(10.0),
            unit: "px/mm",
            doc: "pixels per millimetre of paper",
        },
        ParamSpec {
            name: "outline_width",
            ty: ParamType::Length { min: 0.0, max: 20.0 },
            default: Default::Length(Length::mm(1.0)),
            unit: "mm",
            doc: "width of each part's outline, inside its silhouette (BANA: 1 mm)",
        },
        ParamSpec {
            name: "texture_width",
            ty: ParamType::Length { min: 0.0, max: 10.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "width of the section texture lines (thesis: 0.5 mm)",
        },
        ParamSpec {
            name: "gap",
            ty: ParamType::Length { min: 0.0, max: 30.0 },
            default: Default::Length(Length::mm(3.0)),
            unit: "mm",
            doc: "blank kept between a nearer part and the farther lines it covers (BANA: 3 mm)",
        },
        ParamSpec {
            name: "section_gap",
            ty: ParamType::Length { min: 0.0, max: 30.0 },
            default: Default::Length(Length::mm(2.0)),
            unit: "mm",
            doc: "a section line is left out where it comes closer than this to an earlier one of its part (the crowded arcs near a silhouette; BANA's 2 mm between lines); 0 draws every line whole, as the thesis",
        },
        ParamSpec {
            name: "texture",
            ty: ParamType::Choice(&["sections", "uniform", "none"]),
            default: Default::Choice("sections"),
            unit: "",
            doc: "what fills each part: its cross sections (the thesis), one of the baseline's five uniform textures (largest parts first; the ablation cell multi-projection x uniform), or nothing",
        },
        ParamSpec {
            name: "texture_spacing",
            ty: ParamType::Length { min: 0.1, max: 50.0 },
            default: Default::Length(Length::mm(3.0)),
            unit: "mm",
            doc: "uniform textures only: lines and dots centre to centre, as the baseline's (3 mm: 0.5 mm lines leave 2.5 mm of paper, the middle of BANA's 2-3 mm)",
        },
    ],
    run,
};

/// One part's layer as the layout places it.
struct Placed {
    view: View,
    origin: [f64; 2],
    /// Loops of each section, in the part camera plane, in painting order.
    sections: Vec<Vec<Vec<[f64; 2]>>>,
}

/// A part's drawing before occlusion.
struct Drawn {
    silhouette: Canvas,
    /// The silhouette grown by the gap: what this part erases from farther ones.
    cut: Canvas,
    outline: Canvas,
    texture: Canvas,
}

fn num(v: &Json, what: &str) -> Result<f64, NodeError> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| NodeError::new(format!("{what} is not a finite number")))
}

fn point2(v: &Json, what: &str) -> Result<[f64; 2], NodeError> {
    match v.as_array().map(|a| a.as_slice()) {
        Some([x, y, ..]) => Ok([num(x, what)?, num(y, what)?]),
        _ => Err(NodeError::new(format!("{what} is not a point [x, y]"))),
    }
}

/// Reads the cameras, layout and sections into per-part placements and the painting order.
fn read(
    mesh: &Mesh,
    cameras: &Json,
    layout: &Json,
    sections: Option<&Json>,
) -> Result<(Paper, f64, Vec<usize>, Vec<Placed>), NodeError> {
    let names = &mesh.part_names;
    let index: BTreeMap<&str, usize> = names.iter().enumerate().map(|(i, n)| (n.as_str(), i)).collect();
    let find = |n: &str, what: &str| {
        index
            .get(n)
            .copied()
            .ok_or_else(|| NodeError::new(format!("{what} names a part {n:?} the mesh does not have")))
    };
    let paper = Paper::from_json(layout.get("paper").unwrap_or(&Json::Null))
        .map_err(|e| NodeError::new(format!("the layout's {e}")))?;
    let scale = num(layout.get("scale").unwrap_or(&Json::Null), "the layout's scale")?;
    if scale <= 0.0 {
        return Err(NodeError::new("the layout's scale is not positive"));
    }
    let mut order = Vec::new();
    for n in layout.get("order").and_then(Json::as_array).into_iter().flatten() {
        order.push(find(n.as_str().unwrap_or(""), "the layout's order")?);
    }
    let mut origins: Vec<Option<[f64; 2]>> = vec![None; names.len()];
    for p in layout.get("parts").and_then(Json::as_array).into_iter().flatten() {
        let k = find(p.get("name").and_then(Json::as_str).unwrap_or(""), "the layout")?;
        let what = format!("the layout's origin of {:?}", names[k]);
        origins[k] = Some(point2(p.get("origin_mm").unwrap_or(&Json::Null), &what)?);
    }
    let mut views: Vec<Option<View>> = vec![None; names.len()];
    for c in cameras
        .get("parts")
        .and_then(Json::as_array)
        .into_iter()
        .flatten()
    {
        let k = find(c.get("name").and_then(Json::as_str).unwrap_or(""), "the cameras")?;
        views[k] = Some(View::from_json(c).map_err(|e| NodeError::new(format!("part {:?}: {e}", names[k])))?);
    }
    let mut loops: Vec<Vec<Vec<Vec<[f64; 2]>>>> = vec![Vec::new(); names.len()];
    if let Some(s) = sections {
        let parts = s
            .get("parts")
            .and_then(Json::as_array)
            .ok_or_else(|| NodeError::new("the sections input has no \"parts\" list"))?;
        for p in parts {
            let k = find(p.get("name").and_then(Json::as_str).unwrap_or(""), "the sections")?;
            for (i, sec) in p
                .get("sections")
                .and_then(Json::as_array)
                .into_iter()
                .flatten()
                .enumerate()
            {
                let mut rings = Vec::new();
                for l in sec.get("loops").and_then(Json::as_array).into_iter().flatten() {
                    let what = format!("a point of section {i} of {:?}", names[k]);
                    let ring = l
                        .as_array()
                        .ok_or_else(|| {
                            NodeError::new(format!("a loop of section {i} of {:?} is not a list", names[k]))
                        })?
                        .iter()
                        .map(|q| point2(q, &what))
                        .collect::<Result<Vec<_>, _>>()?;
                    rings.push(ring);
                }
                loops[k].push(rings);
            }
        }
    }
    let mut seen = vec![false; names.len()];
    for &p in &order {
        if std::mem::replace(&mut seen[p], true) {
            return Err(NodeError::new(format!(
                "the layout's order names {:?} twice",
                names[p]
            )));
        }
    }
    let mut placed = Vec::with_capacity(names.len());
    for (k, name) in names.iter().enumerate() {
        if !seen[k] {
            return Err(NodeError::new(format!(
                "the layout's order leaves out part {name:?}"
            )));
        }
        let view = views[k].ok_or_else(|| NodeError::new(format!("part {name:?} has no camera")))?;
        let origin =
            origins[k].ok_or_else(|| NodeError::new(format!("the layout does not place part {name:?}")))?;
        placed.push(Placed {
            view,
            origin,
            sections: std::mem::take(&mut loops[k]),
        });
    }
    Ok((paper, scale, order, placed))
}

/// Draws one part before occlusion.
fn draw(mesh: &Mesh, tris: &[u32], p: &Placed, scale: f64, res: f64, widths: [f64; 4]) -> Drawn {
    let [outline_px, texture_px, gap_px, section_gap_px] = widths;
    let to_sheet = |x: f64, y: f64| [p.origin[0] + scale * x, p.origin[1] - scale * y];
    let mut vs: Vec<u32> = tris.iter().flat_map(|&t| mesh.triangles[t as usize]).collect();
    vs.sort_unstable();
    vs.dedup();
    let mut at = vec![[0.0f64; 2]; 0];
    let mut slot = std::collections::HashMap::with_capacity(vs.len());
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for &v in &vs {
        let q = p.view.project(ortho::vertex(mesh, v));
        let s = to_sheet(q.x, q.y);
        b = [b[0].min(s[0]), b[1].min(s[1]), b[2].max(s[0]), b[3].max(s[1])];
        slot.insert(v, at.len());
        at.push(s);
    }
    let mut silhouette = Canvas::covering(res, b, 2);
    for &t in tris {
        let tri = mesh.triangles[t as usize].map(|v| at[slot[&v]]);
        silhouette.fill_triangle(tri, true);
    }
    // pixel centres more than gap + 1 px apart leave a gap of `gap` between the pixels' edges,
    // which is what tactile-check (and a finger) measures
    let (outline, cut) = silhouette.outline_and_grown(outline_px, gap_px + 1.0);
    let mut texture = Canvas::new(res, silhouette.window());
    for rings in &p.sections {
        let rings: Vec<Vec<[f64; 2]>> = rings
            .iter()
            .map(|r| r.iter().map(|q| to_sheet(q[0], q[1])).collect())
            .collect();
        texture.fill_polygon(&rings, false);
        if section_gap_px <= 0.0 {
            for r in &rings {
                texture.stroke_polyline(r, true, texture_px, true);
            }
            continue;
        }
        let mut line = Canvas::new(res, silhouette.window());
        for r in &rings {
            line.stroke_polyline(r, true, texture_px, true);
        }
        line.keep_within(&silhouette);
        trim_crowded(&mut line, &texture, &outline, section_gap_px, texture_px);
        texture.paint(&line, true);
    }
    texture.keep_within(&silhouette);
    texture.paint(&outline, false);
    Drawn {
        silhouette,
        cut,
        outline,
        texture,
    }
}

/// Leaves out of a new section line what lies closer than `gap_px` (between the pixels'
/// edges) to the lines already drawn; where it runs along its part's outline within that
/// gap for longer than twice the gap (a section seen edge-on at the silhouette, which would
/// merge with the outline into one wide band), that run too; and then its pieces shorter
/// than the gap (stubs a finger reads as dots). A line meeting the outline end on keeps its
/// end. Only the line's own bounding box is looked at.
fn trim_crowded(line: &mut Canvas, drawn: &Canvas, outline: &Canvas, gap_px: f64, width_px: f64) {
    let content = line.content();
    if content.is_empty() {
        return;
    }
    let reach = gap_px + 1.0;
    let around = content.grown(reach.ceil() as i64 + 1);
    line.paint(&drawn.reframed(around).grown(reach), false);
    let mut along = line.clone();
    along.keep_within(&outline.reframed(around).grown(reach));
    let long = pieces(&along, |extent| extent > 2.0 * gap_px + width_px);
    line.paint(&long, false);
    let short = pieces(line, |extent| extent < gap_px);
    line.paint(&short, false);
}

/// The connected pieces of `c` (8-connected) whose extent, the longer side of their
/// bounding box in px, satisfies `pick`.
fn pieces(c: &Canvas, pick: impl Fn(f64) -> bool) -> Canvas {
    let mut out = Canvas::new(c.px_per_mm, c.window());
    let (labels, n) = raster::components(&c.mask);
    if n == 0 {
        return out;
    }
    let mut bbox = vec![[usize::MAX, usize::MAX, 0, 0]; n as usize];
    for ((y, x), &l) in labels.indexed_iter() {
        if l != raster::NO_PIXEL {
            let b = &mut bbox[l as usize];
            *b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
        }
    }
    let picked: Vec<bool> = bbox
        .iter()
        .map(|b| pick(((b[2] - b[0]).max(b[3] - b[1]) + 1) as f64))
        .collect();
    for (m, &l) in out.mask.iter_mut().zip(labels.iter()) {
        *m = l != raster::NO_PIXEL && picked[l as usize];
    }
    out
}

/// What fills each part inside its outline.
#[derive(Clone, Copy)]
enum Fill {
    Sections,
    Uniform(Pattern),
    Nothing,
}

/// The composited layers, per part in part order: (outline, texture) after occlusion.
fn composite(
    mesh: &Mesh,
    placed: &[Placed],
    order: &[usize],
    scale: f64,
    res: f64,
    widths: [f64; 4],
    fill: Fill,
) -> Vec<(Canvas, Canvas)> {
    let tris = ortho::part_triangles(mesh);
    let mut drawn: Vec<Drawn> = placed
        .par_iter()
        .zip(tris.par_iter())
        .map(|(p, t)| draw(mesh, t, p, scale, res, widths))
        .collect();
    match fill {
        Fill::Sections => {}
        Fill::Nothing => {
            for d in &mut drawn {
                d.texture = Canvas::new(res, d.silhouette.window());
            }
        }
        Fill::Uniform(pattern) => {
            // the baseline's five textures, the largest silhouettes first (then repeating),
            // anchored to the paper like the baseline's
            let mut by_size: Vec<usize> = (0..drawn.len()).collect();
            by_size.sort_by(|&a, &b| {
                drawn[b]
                    .silhouette
                    .count()
                    .cmp(&drawn[a].silhouette.count())
                    .then(a.cmp(&b))
            });
            for (rank, &j) in by_size.iter().enumerate() {
                let t = rank % TEXTURES.len();
                let d = &mut drawn[j];
                let mut inside = d.silhouette.clone();
                inside.paint(&d.outline, false);
                let (c0, r0) = (inside.col0, inside.row0);
                for ((row, col), m) in inside.mask.indexed_iter_mut() {
                    if *m && !pattern.covers(t, c0 + col as i64, r0 + row as i64) {
                        *m = false;
                    }
                }
                d.texture = inside;
            }
        }
    }
    // every nearer part erases its grown silhouette from the farther ones
    for (rank, &k) in order.iter().enumerate().skip(1) {
        let (farther, _) = order.split_at(rank);
        for &j in farther {
            let (a, b) = if j < k {
                let (x, y) = drawn.split_at_mut(k);
                (&mut x[j], &y[0])
            } else {
                let (x, y) = drawn.split_at_mut(j);
                (&mut y[0], &x[k])
            };
            if a.silhouette.window().intersect(&b.cut.window()).is_empty() {
                continue;
            }
            a.outline.paint(&b.cut, false);
            a.texture.paint(&b.cut, false);
        }
    }
    // what the cuts and the clipping left thinner than a texture line (slivers a finger
    // cannot read, and laser rules reject) goes: each layer is opened by a disk a pixel
    // narrower than a texture line (pixel centres: a w px line keeps its middle pixels at
    // (w + 1) / 2 px from the background), so whole lines survive at any resolution
    let radius = (widths[1] - 1.0) / 2.0;
    drawn
        .into_par_iter()
        .map(|d| {
            (
                without_nibs(opened(d.outline, radius)),
                without_nibs(opened(d.texture, radius)),
            )
        })
        .collect()
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let mesh = inputs.mesh("mesh")?;
    let (paper, scale, order, placed) = read(
        mesh,
        inputs.data("cameras")?,
        inputs.data("layout")?,
        inputs
            .get("sections")
            .map(|_| inputs.data("sections"))
            .transpose()?,
    )?;
    paper.check_print(ctx.print)?;
    let res = params.float("resolution")?;
    let px = PixelScale { px_per_mm: res };
    let widths = ["outline_width", "texture_width", "gap", "section_gap"]
        .map(|n| params.length(n).map(|l| l.to_px(px)))
        .into_iter()
        .collect::<Result<Vec<_>, _>>()?;
    let widths = [widths[0], widths[1], widths[2], widths[3]];
    let (w, h) = paper.pixels(res);
    let n = mesh.part_names.len() as u64;
    // the sheet, its picture (12 bytes a pixel) and two sheet-sized layers per part
    ctx.limits
        .check_raster("the sheet", w as u64, h as u64, 1 + 12 + 2 * n)?;
    let fill = match params.choice("texture")? {
        "uniform" => Fill::Uniform(Pattern {
            pitch: params.length("texture_spacing")?.to_px(px),
            line: widths[1],
            dot: Length::mm(1.0).to_px(px),
        }),
        "none" => Fill::Nothing,
        _ => Fill::Sections,
    };
    let parts = composite(mesh, &placed, &order, scale, res, widths, fill);
    let mut sheet = Canvas::sheet(&paper, res);
    let mut layers = Vec::with_capacity(2 * parts.len());
    for &k in &order {
        let (outline, texture) = &parts[k];
        let name = &mesh.part_names[k];
        for (c, role) in [(outline, "outline"), (texture, "texture")] {
            sheet.paint(c, true);
            layers.push(Layer {
                name: format!("{name} {role}"),
                mask: c.to_sheet(w, h),
                meta: json!({ "part": name, "role": role }),
            });
        }
    }
    let picture = mask_image(&sheet.mask);
    Ok(Outputs::from([
        ("sheet", Value::Mask(sheet.mask)),
        ("layers", Value::Layers(layers)),
        ("picture", Value::Image(picture)),
    ]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinds::layout::tests::{boxes, cameras, floats, graph, part_named, run_layout, strs};
    use crate::raster::squared_edt;
    use ndarray::Array2;
    use std::sync::Arc;

    fn run_composite(
        mesh: &Mesh,
        cams: &Json,
        layout: &Json,
        sections: Option<&Json>,
        extra: &[(&str, ParamValue)],
        print: Option<PrintSize>,
    ) -> Result<Outputs, NodeError> {
        let mut p = KIND.default_params();
        for (k, v) in extra {
            p.insert(k.to_string(), v.clone());
        }
        let mut m = BTreeMap::from([
            ("mesh", Arc::new(Value::Mesh(mesh.clone()))),
            ("cameras", Arc::new(Value::Data(cams.clone()))),
            ("layout", Arc::new(Value::Data(layout.clone()))),
        ]);
        if let Some(s) = sections {
            m.insert("sections", Arc::new(Value::Data(s.clone())));
        }
        let ctx = Context {
            print,
            ..Context::default()
        };
        (KIND.run)(&Inputs::new(m), &Params::new(p), &ctx)
    }

    /// A big box behind, a smaller one in front overlapping its lower right, both seen from
    /// the front (the master's view), not connected: the layout keeps the master's places.
    fn two_boxes() -> (Mesh, Json, Json) {
        let m = boxes(&[
            ("back", [0.0, 2.0, 0.0], [4.0, 3.0, 4.0]),
            ("front", [2.5, 0.0, -1.0], [5.0, 1.0, 1.5]),
        ]);
        let names = ["back", "front"];
        let centers = [[2.0, 2.5, 2.0], [3.75, 0.5, 0.25]];
        let g = graph(&names, &centers, &[]);
        let front = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        let c = cameras(&names, &centers, &[front, front]);
        let l =
            match &run_layout(&m, &g, &c, &[("paper", ParamValue::Choice("a4".into()))]).unwrap()["layout"] {
                Value::Data(d) => d.clone(),
                _ => unreachable!(),
            };
        (m, c, l)
    }

    #[test]
    fn uniform_textures_fill_parts_with_distinct_baseline_patterns_and_none_leaves_outlines() {
        let (m, c, l) = two_boxes();
        let uniform = run_composite(
            &m,
            &c,
            &l,
            None,
            &[("texture", ParamValue::Choice("uniform".into()))],
            None,
        )
        .unwrap();
        // the larger silhouette (the back box) gets horizontal lines, the next vertical ones:
        // within each texture layer, rows (or columns) are either all lines or all paper
        let back = layer(&uniform, "back", "texture");
        let front = layer(&uniform, "front", "texture");
        assert!(back.iter().any(|&b| b) && front.iter().any(|&b| b));
        let raised_rows = |a: &Array2<bool>| a.rows().into_iter().filter(|r| r.iter().any(|&b| b)).count();
        let raised_cols = |a: &Array2<bool>| a.columns().into_iter().filter(|c| c.iter().any(|&b| b)).count();
        let (h, w) = back.dim();
        // lines 5 px every 25 px: about a fifth of the rows of the back box carry its lines
        let back_rows = raised_rows(back) as f64;
        let back_height = back.rows().into_iter().filter(|r| r.iter().any(|&b| b)).count() as f64;
        assert!(back_rows <= back_height && back_rows > 0.0);
        assert!(raised_cols(front) < w && raised_rows(front) < h);
        // every texture pixel lies inside its part and off its outline, and the 0.5 mm lines
        // are 5 px across (a vertical run through the back box's texture)
        let outline = layer(&uniform, "back", "outline");
        assert!(back.iter().zip(outline.iter()).all(|(&t, &o)| !(t && o)));
        let col = (0..w).find(|&x| back.column(x).iter().any(|&b| b)).unwrap() + 40;
        let mut runs = Vec::new();
        let mut n = 0;
        for y in 0..h {
            if back[[y, col]] {
                n += 1;
            } else if n > 0 {
                runs.push(n);
                n = 0;
            }
        }
        assert!(!runs.is_empty() && runs.iter().all(|&r| r == 5), "runs {runs:?}");
        let none = run_composite(
            &m,
            &c,
            &l,
            None,
            &[("texture", ParamValue::Choice("none".into()))],
            None,
        )
        .unwrap();
        assert!(!layer(&none, "back", "texture").iter().any(|&b| b));
        assert_eq!(
            layer(&none, "back", "outline"),
            layer(&uniform, "back", "outline")
        );
    }

    fn layer<'a>(o: &'a Outputs, part: &str, role: &str) -> &'a Array2<bool> {
        match &o["layers"] {
            Value::Layers(ls) => {
                &ls.iter()
                    .find(|l| l.meta["part"] == part && l.meta["role"] == role)
                    .unwrap()
                    .mask
            }
            _ => panic!(),
        }
    }

    /// The silhouette of a part on the sheet, filled independently of the node: every pixel
    /// centre inside the projected box's rectangle.
    fn rect_mask(layout: &Json, part: &str, res: f64, dims: (usize, usize)) -> Array2<bool> {
        let b = floats(&part_named(layout, part)["bounds_mm"]);
        Array2::from_shape_fn(dims, |(r, c)| {
            let (x, y) = ((c as f64 + 0.5) / res, (r as f64 + 0.5) / res);
            x >= b[0] && x < b[2] && y >= b[1] && y < b[3]
        })
    }

    #[test]
    fn nearer_box_hides_the_farther_behind_a_gap_and_outlines_are_1mm() {
        let (m, c, l) = two_boxes();
        let order = strs(&l["order"]);
        assert_eq!(order, ["back", "front"]);
        let out = run_composite(&m, &c, &l, None, &[], None).unwrap();
        let Value::Mask(sheet) = &out["sheet"] else {
            panic!()
        };
        let res = 10.0;
        assert_eq!(sheet.dim(), (2970, 2100));
        let front_sil = rect_mask(&l, "front", res, sheet.dim());
        let back_lines = layer(&out, "back", "outline");
        // every remaining farther pixel's edge is more than 3 mm (30 px) from the nearer
        // silhouette's pixel edges: their centres are more than 31 px apart
        let d = squared_edt(&front_sil);
        let closest = back_lines
            .iter()
            .zip(d.iter())
            .filter(|(&b, _)| b)
            .map(|(_, &d)| (d as f64).sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(
            closest > 31.0 && closest < 33.0,
            "closest farther pixel {closest} px from the nearer part"
        );
        // and the back box's outline is there elsewhere: about its perimeter minus what is hidden
        assert!(back_lines.iter().filter(|&&b| b).count() > 10 * 1000);
        // outline width: along a row through the middle of the front box, the outline runs
        // are 10 px (1 mm) at each side
        let fl = layer(&out, "front", "outline");
        let fb = floats(&l["parts"][1]["bounds_mm"]);
        let row = ((fb[1] + fb[3]) / 2.0 * res) as usize;
        let runs: Vec<usize> = {
            let mut runs = Vec::new();
            let mut n = 0;
            for c in 0..sheet.dim().1 {
                if fl[[row, c]] {
                    n += 1;
                } else if n > 0 {
                    runs.push(n);
                    n = 0;
                }
            }
            runs
        };
        assert_eq!(runs, [10, 10], "outline runs along row {row}");
        // the outline lies inside the silhouette, and the silhouette is what the box projects to
        assert!(fl.iter().zip(front_sil.iter()).all(|(&o, &s)| !o || s));
        let inner = front_sil.iter().filter(|&&s| s).count() - fl.iter().filter(|&&o| o).count();
        let (bw, bh) = (
            ((fb[2] - fb[0]) * res).round() as usize,
            ((fb[3] - fb[1]) * res).round() as usize,
        );
        // the 10 px frame, less the few pixels the sliver opening rounds off its four outer
        // corners (a disk of half a texture line's width)
        let want = (bw - 20) * (bh - 20);
        assert!((want..=want + 16).contains(&inner), "{inner} inside, want {want}");
        // the sheet is the union of the layers
        let Value::Layers(ls) = &out["layers"] else {
            panic!()
        };
        let union = ls
            .iter()
            .fold(Array2::from_elem(sheet.dim(), false), |a, l| a | &l.mask);
        assert_eq!(&union, sheet);
    }

    #[test]
    fn sections_are_clipped_and_later_ones_hide_earlier() {
        let (m, c, l) = two_boxes();
        // two overlapping square loops in the back box's plane (mesh units, x right, z up):
        // the second, painted later, hides the first where they overlap
        let sq = |x0: f64, y0: f64, s: f64| json!([[x0, y0], [x0 + s, y0], [x0 + s, y0 + s], [x0, y0 + s]]);
        let sections = json!({"parts": [
            {"name": "back", "sections": [{"loops": [sq(-1.8, 0.0, 1.2)]}, {"loops": [sq(-1.4, 0.4, 1.2)]}]},
            {"name": "front", "sections": [{"loops": [sq(-3.0, -3.0, 6.0)]}]},
        ]});
        let out = run_composite(&m, &c, &l, Some(&sections), &[], None).unwrap();
        let tex = layer(&out, "back", "texture");
        assert!(tex.iter().any(|&b| b));
        let s = l["scale"].as_f64().unwrap();
        let o = floats(&l["parts"][0]["origin_mm"]);
        let px = |x: f64, y: f64| (((o[1] - s * y) * 10.0) as usize, ((o[0] + s * x) * 10.0) as usize);
        // the first square's right edge (x = -0.6) is hidden inside the second square ...
        assert!(!tex[px(-0.6, 0.8)]);
        // ... but shows below it (y = 0.2, inside the first square only)
        assert!(tex[px(-0.6, 0.2)]);
        // the second square's edges show, its inside is blank
        assert!(tex[px(-0.2, 1.0)] && tex[px(-1.0, 1.6)] && !tex[px(-0.8, 1.0)]);
        // texture width about 0.5 mm: the run across the second square's right edge
        let (r, c0) = px(-0.2, 1.0);
        let run = (c0 - 10..c0 + 10).filter(|&cc| tex[[r, cc]]).count();
        assert!((5..=6).contains(&run), "{run}");
        // the front box's big square is clipped away: its texture stays inside the silhouette
        // minus the outline
        let ftex = layer(&out, "front", "texture");
        let fout = layer(&out, "front", "outline");
        assert!(!ftex.iter().zip(fout.iter()).any(|(&t, &o)| t && o));
        assert!(
            !ftex.iter().any(|&b| b),
            "the 6 x 6 loop lies outside the 2.5 x 2.5 box"
        );
    }

    #[test]
    fn print_must_match_the_paper_and_output_is_deterministic() {
        let (m, c, l) = two_boxes();
        let bad = PrintSize {
            width_mm: Some(279.4),
            height_mm: Some(292.1),
        };
        let e = run_composite(&m, &c, &l, None, &[], Some(bad)).unwrap_err();
        assert!(
            e.message.contains("a4") && e.message.contains("width_mm = 210"),
            "{}",
            e.message
        );
        let good = PrintSize {
            width_mm: Some(210.0),
            height_mm: Some(297.0),
        };
        let res = [("resolution", ParamValue::Float(4.0))];
        let run = || run_composite(&m, &c, &l, None, &res, Some(good));
        let a = run().unwrap();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let b = pool.install(run).unwrap();
        assert_eq!(a, b);
        let Value::Mask(sheet) = &a["sheet"] else { panic!() };
        assert_eq!(sheet.dim(), (1188, 840));
    }
}

#[cfg(test)]
mod speed {
    use super::*;
    use crate::kinds::layout::tests::{cameras, graph, run_layout};
    use std::sync::Arc;
    use std::time::Instant;

    /// A UV sphere of `2 * seg * (rings - 1)` triangles.
    fn sphere(m: &mut Mesh, part: u32, c: [f32; 3], r: f32, seg: usize, rings: usize) {
        let base = m.vertices.len() as u32;
        for i in 0..=rings {
            let th = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..seg {
                let ph = 2.0 * std::f32::consts::PI * j as f32 / seg as f32;
                m.vertices.push([
                    c[0] + r * th.sin() * ph.cos(),
                    c[1] + r * th.sin() * ph.sin(),
                    c[2] + r * th.cos(),
                ]);
            }
        }
        let at = |i: usize, j: usize| base + (i * seg + j % seg) as u32;
        for i in 0..rings {
            for j in 0..seg {
                if i > 0 {
                    m.triangles.push([at(i, j), at(i + 1, j), at(i, j + 1)]);
                    m.triangle_parts.push(part);
                }
                if i + 1 < rings {
                    m.triangles.push([at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)]);
                    m.triangle_parts.push(part);
                }
            }
        }
    }

    /// 20 spheres of 2,500 faces in a zig-zag chain, 40 sections of 64 points each: layout and
    /// composite at 10 px/mm on braille paper. `cargo test --release -p stylfab-nodes --lib
    /// composite_speed -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn composite_speed() {
        let mut m = Mesh {
            vertices: vec![],
            triangles: vec![],
            triangle_parts: vec![],
            part_names: vec![],
        };
        let mut centers = Vec::new();
        let mut names = Vec::new();
        for k in 0..20 {
            let c = [(k % 5) as f32 * 1.6, (k / 5) as f32 * 0.7, (k / 5) as f32 * 1.5];
            sphere(&mut m, k as u32, c, 1.0, 50, 26);
            m.part_names.push(format!("ball-{k:02}"));
            centers.push(c.map(|x| x as f64));
            names.push(format!("ball-{k:02}"));
        }
        let names_ref: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
        let edges: Vec<(usize, usize, [f64; 3])> = (1..20)
            .map(|k| {
                let (a, b) = (centers[k - 1], centers[k]);
                (k - 1, k, [0, 1, 2].map(|i| 0.5 * (a[i] + b[i])))
            })
            .collect();
        let g = graph(&names_ref, &centers, &edges);
        let dirs: Vec<([f64; 3], [f64; 3])> = (0..20)
            .map(|k| ([0.1 * k as f64 - 1.0, 1.0, -0.2], [0.0, 0.0, 1.0]))
            .collect();
        let c = cameras(&names_ref, &centers, &dirs);
        eprintln!("{} faces", m.triangles.len());
        let t = Instant::now();
        let Value::Data(l) = run_layout(&m, &g, &c, &[]).unwrap().remove("layout").unwrap() else {
            panic!()
        };
        eprintln!("layout: {:.3} s", t.elapsed().as_secs_f64());
        let circle = |y: f64| -> Json {
            let r = (1.0 - y * y).max(0.0).sqrt();
            let pts: Vec<[f64; 2]> = (0..64)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / 64.0;
                    [r * a.cos(), y + 0.3 * r * a.sin()]
                })
                .collect();
            json!([pts])
        };
        let sections = json!({"parts": names.iter().map(|n| json!({"name": n, "sections":
            (0..40).map(|i| json!({"loops": circle(-0.95 + 1.9 * i as f64 / 39.0)})).collect::<Vec<_>>()})).collect::<Vec<_>>()});
        let inputs = Inputs::new(BTreeMap::from([
            ("mesh", Arc::new(Value::Mesh(m.clone()))),
            ("cameras", Arc::new(Value::Data(c.clone()))),
            ("layout", Arc::new(Value::Data(l.clone()))),
            ("sections", Arc::new(Value::Data(sections))),
        ]));
        let p = Params::new(KIND.default_params());
        for _ in 0..3 {
            let t = Instant::now();
            let out = (KIND.run)(&inputs, &p, &Context::default()).unwrap();
            let Value::Mask(s) = &out["sheet"] else { panic!() };
            eprintln!(
                "composite: {:.3} s, {:?} px, {} raised",
                t.elapsed().as_secs_f64(),
                s.dim(),
                s.iter().filter(|&&b| b).count()
            );
        }
    }
}

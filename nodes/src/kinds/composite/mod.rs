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
//! 0` draws every line whole, as the thesis). What is left out is decided along the line's
//! centre, so every stretch drawn keeps the line's full width. Then, in painting order, each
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
use crate::kinds::baseline::{Pattern, PARTIAL_DOT, TEXTURES};
use crate::ortho::{self, View};
use crate::sheet::{
    mask_image, opened, without_nibs, without_partial_dots, without_stubs, Canvas, Distances, Paper, Window,
};

pub const KIND: NodeKind = NodeKind {
    name: "composite",
    version: 8,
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
        PortSpec::new(
            "report",
            PortType::Data,
            "per part: the texture drawn (sections, uniform or none), why a part fell back to a uniform texture, its section lines' gaps, the share of it nearer parts hide",
        ),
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
            doc: "uniform textures (texture = uniform, and a part that falls back): lines and dots centre to centre, as the baseline's (3 mm: 0.5 mm lines leave 2.5 mm of paper, the middle of BANA's 2-3 mm)",
        },
        ParamSpec {
            name: "fallback",
            ty: ParamType::Choice(&["uniform", "keep"]),
            default: Default::Choice("uniform"),
            unit: "",
            doc: "a part whose section lines, as drawn, a finger cannot read (the 5th percentile of the paper between them under section_gap, or its median over texture_gap_max, as tactile-check measures) is filled with a uniform texture instead, and the report says why; keep draws its sections whatever they look like (the thesis)",
        },
        ParamSpec {
            name: "texture_gap_max",
            ty: ParamType::Length { min: 0.1, max: 50.0 },
            default: Default::Length(Length::mm(3.0)),
            unit: "mm",
            doc: "the most paper between section lines in the median before the part falls back (BANA: 2-3 mm)",
        },
        ParamSpec {
            name: "texture_bare_max",
            ty: ParamType::Length { min: 0.1, max: 500.0 },
            default: Default::Length(Length::mm(16.0)),
            unit: "mm",
            doc: "the widest patch of a part's visible inside that its section lines may leave without a line (the diameter of the largest disc none touches) before the part falls back: sections fanned over one side of a cup or an earpiece leave the other side bare",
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
    /// How many of them cross another in space (the sections' `crossing_sections`).
    crossing: usize,
    /// The other sets the sections offer (its `alternatives`: cuts across the part's long
    /// and short axis), tried in order where the skeleton's cannot be read.
    alternatives: Vec<Alternative>,
    /// The part this one repeats or mirrors (the cameras' `repeat_of` / `mirror_of`): a
    /// uniform texture it is given is that part's, so two earpieces feel alike.
    copy_of: Option<usize>,
}

/// One other set of a part's sections: the axis it is cut across, its loops in painting
/// order and how many cross the next.
struct Alternative {
    axis: String,
    sections: Vec<Vec<Vec<[f64; 2]>>>,
    crossing: usize,
}

/// A part's drawing before occlusion.
struct Drawn {
    silhouette: Canvas,
    /// The silhouette grown by the gap: what this part erases from farther ones.
    cut: Canvas,
    outline: Canvas,
    /// Distances to the outline, up to the reach crowding needs: for drawing other sections.
    near_outline: Distances,
    /// Its sections as drawn, in painting order, to draw the texture again once nearer
    /// parts are known.
    strokes: Vec<Stroked>,
}

/// One section as [`draw`] drew it: its loops (sheet mm), white-filled first, and the
/// stretches of them stroked as (polyline, closed).
struct Stroked {
    rings: Vec<Vec<[f64; 2]>>,
    runs: Vec<(Vec<[f64; 2]>, bool)>,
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

/// The loops of each section of one list (`sections` of a part or of one of its
/// alternatives), in painting order.
fn read_sections(list: &Json, name: &str, which: &str) -> Result<Vec<Vec<Vec<[f64; 2]>>>, NodeError> {
    let mut out = Vec::new();
    for (i, sec) in list
        .get("sections")
        .and_then(Json::as_array)
        .into_iter()
        .flatten()
        .enumerate()
    {
        let mut rings = Vec::new();
        for l in sec.get("loops").and_then(Json::as_array).into_iter().flatten() {
            let what = format!("a point of section {i}{which} of {name:?}");
            let ring = l
                .as_array()
                .ok_or_else(|| {
                    NodeError::new(format!("a loop of section {i}{which} of {name:?} is not a list"))
                })?
                .iter()
                .map(|q| point2(q, &what))
                .collect::<Result<Vec<_>, _>>()?;
            rings.push(ring);
        }
        out.push(rings);
    }
    Ok(out)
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
    // the view the layout drew each part in (its camera's, or its parent's when joined so)
    let mut drawn_in: Vec<Option<View>> = vec![None; names.len()];
    for p in layout.get("parts").and_then(Json::as_array).into_iter().flatten() {
        let k = find(p.get("name").and_then(Json::as_str).unwrap_or(""), "the layout")?;
        let what = format!("the layout's origin of {:?}", names[k]);
        origins[k] = Some(point2(p.get("origin_mm").unwrap_or(&Json::Null), &what)?);
        if let Some(v) = p.get("view") {
            drawn_in[k] = Some(
                View::from_json(v)
                    .map_err(|e| NodeError::new(format!("the layout's view of {:?}: {e}", names[k])))?,
            );
        }
    }
    let mut views: Vec<Option<View>> = vec![None; names.len()];
    let mut copy_of: Vec<Option<usize>> = vec![None; names.len()];
    for c in cameras
        .get("parts")
        .and_then(Json::as_array)
        .into_iter()
        .flatten()
    {
        let k = find(c.get("name").and_then(Json::as_str).unwrap_or(""), "the cameras")?;
        views[k] = Some(View::from_json(c).map_err(|e| NodeError::new(format!("part {:?}: {e}", names[k])))?);
        for key in ["repeat_of", "mirror_of"] {
            if let Some(n) = c.get(key).and_then(Json::as_str) {
                copy_of[k] = Some(find(n, "the cameras' repeats")?);
            }
        }
    }
    let mut loops: Vec<Vec<Vec<Vec<[f64; 2]>>>> = vec![Vec::new(); names.len()];
    let mut crossing = vec![0usize; names.len()];
    let mut alternatives: Vec<Vec<Alternative>> = (0..names.len()).map(|_| Vec::new()).collect();
    if let Some(s) = sections {
        let parts = s
            .get("parts")
            .and_then(Json::as_array)
            .ok_or_else(|| NodeError::new("the sections input has no \"parts\" list"))?;
        for p in parts {
            let k = find(p.get("name").and_then(Json::as_str).unwrap_or(""), "the sections")?;
            crossing[k] = p.get("crossing_sections").and_then(Json::as_u64).unwrap_or(0) as usize;
            loops[k] = read_sections(p, &names[k], "")?;
            for alt in p
                .get("alternatives")
                .and_then(Json::as_array)
                .into_iter()
                .flatten()
            {
                let axis = alt.get("axis").and_then(Json::as_str).unwrap_or("other");
                let axis = match alt.get("spacing_mm").and_then(Json::as_f64) {
                    Some(mm) => format!("{axis} axis, {mm} mm apart"),
                    None => format!("{axis} axis"),
                };
                alternatives[k].push(Alternative {
                    sections: read_sections(alt, &names[k], &format!(" across its {axis}"))?,
                    crossing: alt.get("crossing_sections").and_then(Json::as_u64).unwrap_or(0) as usize,
                    axis,
                });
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
        let view = drawn_in[k]
            .or(views[k])
            .ok_or_else(|| NodeError::new(format!("part {name:?} has no camera")))?;
        let origin =
            origins[k].ok_or_else(|| NodeError::new(format!("the layout does not place part {name:?}")))?;
        placed.push(Placed {
            view,
            origin,
            sections: std::mem::take(&mut loops[k]),
            crossing: crossing[k],
            alternatives: std::mem::take(&mut alternatives[k]),
            copy_of: copy_of[k],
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
    let near_outline = outline.distances(silhouette.window(), section_gap_px + 1.0 + texture_px / 2.0);
    let strokes = section_strokes(&p.sections, &to_sheet, &silhouette, &near_outline, widths);
    Drawn {
        silhouette,
        cut,
        outline,
        near_outline,
        strokes,
    }
}

/// The strokes of one list of a part's sections (camera plane, painting order) on the
/// sheet: each section's rings, and the stretches of them a pen draws, those crowding the
/// lines drawn before or the outline (`near_outline`) left out.
fn section_strokes(
    sections: &[Vec<Vec<[f64; 2]>>],
    to_sheet: &dyn Fn(f64, f64) -> [f64; 2],
    silhouette: &Canvas,
    near_outline: &Distances,
    widths: [f64; 4],
) -> Vec<Stroked> {
    let [_, texture_px, _, section_gap_px] = widths;
    // the lines drawn so far, as later sections' fills leave them: what a new section's
    // lines are kept clear of (only needed when crowded stretches are left out)
    let mut drawn = Canvas::new(silhouette.px_per_mm, silhouette.window());
    let mut strokes = Vec::with_capacity(sections.len());
    for rings in sections {
        let rings: Vec<Vec<[f64; 2]>> = rings
            .iter()
            .map(|r| r.iter().map(|q| to_sheet(q[0], q[1])).collect())
            .collect();
        let runs = if section_gap_px <= 0.0 {
            rings.iter().map(|r| (r.clone(), true)).collect()
        } else {
            drawn.fill_polygon(&rings, false);
            let runs = uncrowded_runs(
                &rings,
                &drawn,
                silhouette,
                near_outline,
                section_gap_px,
                texture_px,
            );
            for (run, closed) in &runs {
                drawn.stroke_polyline(run, *closed, texture_px, true);
            }
            runs
        };
        strokes.push(Stroked { rings, runs });
    }
    strokes
}

/// A part's section lines as the sheet shows them, drawn from its sections' strokes: each
/// stretch stops, with its round cap, where its pen would touch what hides it, the white
/// fill of a later section of the part or what nearer parts hide (`hidden`, their
/// silhouettes grown by the gap), and the stubs shorter than `stub_px` this leaves go. The
/// sections are walked nearest first, each hidden by the fills of those after it. Erasing
/// the raster instead (as the thesis' painter's algorithm does) shaves a line that a later
/// fill meets at a slant into a long taper, thinner than a line.
fn visible_lines(
    d: &Drawn,
    strokes: &[Stroked],
    hidden: Option<&Canvas>,
    texture_px: f64,
    stub_px: f64,
) -> Canvas {
    let win = d.silhouette.window();
    let k = d.silhouette.px_per_mm;
    let mut covered = match hidden {
        Some(h) => h.reframed(win),
        None => Canvas::new(k, win),
    };
    let reach = texture_px / 2.0 + 1.0;
    let mut texture = Canvas::new(k, win);
    for s in strokes.iter().rev() {
        for (run, closed) in &s.runs {
            let pts = resampled(run, *closed, 0.5 / k);
            let keep: Vec<bool> = pts.iter().map(|&p| !touches(&covered, p, reach)).collect();
            if keep.iter().all(|&b| b) {
                texture.stroke_polyline(run, *closed, texture_px, true);
                continue;
            }
            let runs = if *closed {
                cyclic_runs(&keep)
            } else {
                straight_runs(&keep)
            };
            let n = pts.len();
            for (start, len) in runs {
                let piece: Vec<[f64; 2]> = (0..len).map(|i| pts[(start + i) % n]).collect();
                if extent_px(&piece, k) + texture_px >= stub_px {
                    texture.stroke_polyline(&piece, false, texture_px, true);
                }
            }
        }
        covered.fill_polygon(&s.rings, true);
    }
    texture.keep_within(&d.silhouette);
    texture.paint(&d.outline, false);
    if let Some(h) = hidden {
        texture.paint(h, false);
    }
    texture
}

/// Whether a `true` pixel of `c` has its centre within `r` px of `p` (sheet mm).
fn touches(c: &Canvas, p: [f64; 2], r: f64) -> bool {
    let k = c.px_per_mm;
    let (x, y) = (p[0] * k - 0.5, p[1] * k - 0.5);
    let (c0, c1) = ((x - r).ceil() as i64, (x + r).floor() as i64);
    let (r0, r1) = ((y - r).ceil() as i64, (y + r).floor() as i64);
    for row in r0..=r1 {
        for col in c0..=c1 {
            let (dx, dy) = (col as f64 - x, row as f64 - y);
            if dx * dx + dy * dy <= r * r && c.get(col, row) {
                return true;
            }
        }
    }
    false
}

/// The runs of `true` in a sequence as (start, length).
fn straight_runs(flags: &[bool]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < flags.len() {
        if flags[i] {
            let start = i;
            while i < flags.len() && flags[i] {
                i += 1;
            }
            runs.push((start, i - start));
        } else {
            i += 1;
        }
    }
    runs
}

/// The stretches of a new section's `rings` (sheet mm) to stroke: the ring is sampled every
/// half pixel and a sample is left out where the line drawn round it would come within
/// `gap_px` (between the pixels' edges) of the lines already `drawn`, where it lies outside
/// the part's `silhouette`, and where it runs along the part's outline within that gap for
/// longer than twice the gap (a section seen edge-on at the silhouette, which would merge
/// with the outline into one wide band); of what is left, stretches shorter than the gap
/// (stubs a finger reads as dots) go too. A line meeting the outline end on keeps its end.
/// Whole stretches of the centre line are kept or dropped, so every line drawn keeps its
/// full width (trimming the raster instead shaves lines that pass just outside the gap to
/// slivers thinner than a line). Returns (polyline, closed) pairs.
fn uncrowded_runs(
    rings: &[Vec<[f64; 2]>],
    drawn: &Canvas,
    silhouette: &Canvas,
    near_outline: &Distances,
    gap_px: f64,
    width_px: f64,
) -> Vec<(Vec<[f64; 2]>, bool)> {
    let k = drawn.px_per_mm;
    let step_mm = 0.5 / k;
    let samples: Vec<Vec<[f64; 2]>> = rings.iter().map(|r| resampled(r, true, step_mm)).collect();
    let Some(bounds) = samples.iter().flatten().fold(None, |b: Option<[f64; 4]>, p| {
        Some(match b {
            None => [p[0], p[1], p[0], p[1]],
            Some(b) => [b[0].min(p[0]), b[1].min(p[1]), b[2].max(p[0]), b[3].max(p[1])],
        })
    }) else {
        return Vec::new();
    };
    // centre lines this far from a drawn pixel centre leave `gap_px` between pixel edges
    let clear = gap_px + 1.0 + width_px / 2.0;
    let around = Window::covering(k, bounds, clear.ceil() as i64 + 2);
    let crowd = drawn.distances(around, clear);
    // the section's own lines crowd too: its two sides where it is seen nearly edge-on, its
    // inner and outer walls where they are thin; of two stretches closer than this centre to
    // centre the one met first along the rings is kept
    let mut own = SampleGrid::new(gap_px + 1.0 + width_px);
    let mut out = Vec::new();
    for (ri, ring) in samples.iter().enumerate() {
        let n = ring.len();
        if n < 2 {
            continue;
        }
        let mut keep: Vec<bool> = ring
            .iter()
            .map(|&p| {
                silhouette.get((p[0] * k).floor() as i64, (p[1] * k).floor() as i64) && crowd.at(p) >= clear
            })
            .collect();
        let mut arc = 0.0;
        let mut last_in = f64::NEG_INFINITY;
        let total = (0..n)
            .map(|i| dist_px(ring[i], ring[(i + 1) % n], k))
            .sum::<f64>();
        for i in 0..n {
            if i > 0 {
                arc += dist_px(ring[i - 1], ring[i], k);
            }
            if !keep[i] {
                continue;
            }
            let q = [ring[i][0] * k, ring[i][1] * k];
            if own.crowds(q, ri, arc, total) {
                keep[i] = false;
            } else if arc - last_in >= 1.0 {
                own.insert(q, ri, arc);
                last_in = arc;
            }
        }
        let near: Vec<bool> = ring.iter().map(|&p| near_outline.at(p) < clear).collect();
        let along: Vec<bool> = keep.iter().zip(&near).map(|(&a, &b)| a && b).collect();
        for (start, len) in cyclic_runs(&along) {
            if len as f64 * 0.5 > 2.0 * gap_px + width_px {
                for i in 0..len {
                    keep[(start + i) % n] = false;
                }
            }
        }
        let runs = cyclic_runs(&keep);
        if runs.len() == 1 && runs[0].1 == n {
            if extent_px(ring, k) + width_px >= gap_px {
                out.push((ring.clone(), true));
            }
            continue;
        }
        for (start, len) in runs {
            let run: Vec<[f64; 2]> = (0..len).map(|i| ring[(start + i) % n]).collect();
            if extent_px(&run, k) + width_px >= gap_px {
                out.push((run, false));
            }
        }
    }
    out
}

/// The distance in px between two points in sheet mm.
fn dist_px(a: [f64; 2], b: [f64; 2], px_per_mm: f64) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt() * px_per_mm
}

/// A kept sample: its place (px), its ring and its arc length along the ring (px).
type KeptSample = ([f64; 2], usize, f64);

/// The kept samples of a section's lines (px), bucketed by `reach`, to find where a line
/// comes back within `reach` of itself (or of another ring of its section).
struct SampleGrid {
    reach: f64,
    cells: std::collections::HashMap<(i64, i64), Vec<KeptSample>>,
}

impl SampleGrid {
    fn new(reach: f64) -> SampleGrid {
        SampleGrid {
            reach: reach.max(1.0),
            cells: std::collections::HashMap::new(),
        }
    }

    fn cell(&self, q: [f64; 2]) -> (i64, i64) {
        (
            (q[0] / self.reach).floor() as i64,
            (q[1] / self.reach).floor() as i64,
        )
    }

    fn insert(&mut self, q: [f64; 2], ring: usize, arc: f64) {
        let c = self.cell(q);
        self.cells.entry(c).or_default().push((q, ring, arc));
    }

    /// Whether `q`, at arc length `arc` along ring `ring` (of length `total`), lies within
    /// `reach` of a kept sample of another ring, or of its own ring farther along it than
    /// a half circle of that diameter (nearer ones are the line itself, round a bend).
    fn crowds(&self, q: [f64; 2], ring: usize, arc: f64, total: f64) -> bool {
        let (cx, cy) = self.cell(q);
        let r2 = self.reach * self.reach;
        let bend = std::f64::consts::FRAC_PI_2 * self.reach;
        for dy in -1..=1 {
            for dx in -1..=1 {
                let Some(v) = self.cells.get(&(cx + dx, cy + dy)) else {
                    continue;
                };
                for &(p, r, a) in v {
                    let d2 = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
                    if d2 >= r2 {
                        continue;
                    }
                    if r != ring {
                        return true;
                    }
                    let along = (arc - a).abs();
                    if along.min(total - along) > bend {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// A polyline's points every `step` mm or closer, its corners kept; a `closed` one runs back
/// to (not including) its first point, an open one ends with its last.
fn resampled(points: &[[f64; 2]], closed: bool, step: f64) -> Vec<[f64; 2]> {
    let n = points.len();
    let segments = if closed { n } else { n.saturating_sub(1) };
    let mut out = Vec::new();
    for i in 0..segments {
        let (a, b) = (points[i], points[(i + 1) % n]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        if !len.is_finite() {
            continue;
        }
        let pieces = (len / step).ceil().max(1.0) as usize;
        for j in 0..pieces {
            let t = j as f64 / pieces as f64;
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    if !closed {
        out.extend(points.last().copied());
    }
    out
}

/// The runs of `true` in a cyclic sequence as (start, length), starting after a `false`
/// (one run of the whole length when all are `true`).
fn cyclic_runs(flags: &[bool]) -> Vec<(usize, usize)> {
    let n = flags.len();
    let Some(first_off) = flags.iter().position(|&f| !f) else {
        return if n > 0 { vec![(0, n)] } else { Vec::new() };
    };
    let mut runs = Vec::new();
    let mut i = 0;
    while i < n {
        let at = (first_off + i) % n;
        if flags[at] {
            let mut len = 0;
            while i < n && flags[(first_off + i) % n] {
                len += 1;
                i += 1;
            }
            runs.push((at, len));
        } else {
            i += 1;
        }
    }
    runs
}

/// The longer side of a polyline's bounding box, in px.
fn extent_px(points: &[[f64; 2]], px_per_mm: f64) -> f64 {
    let (mut x0, mut y0, mut x1, mut y1) =
        (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in points {
        (x0, y0, x1, y1) = (x0.min(p[0]), y0.min(p[1]), x1.max(p[0]), y1.max(p[1]));
    }
    ((x1 - x0).max(y1 - y0)) * px_per_mm
}

/// What fills each part inside its outline.
#[derive(Clone, Copy)]
enum Fill {
    Sections,
    Uniform(Pattern),
    Nothing,
}

/// The share of a part's sections (numerator, denominator) that may cross the next one
/// along the skeleton before its texture falls back. Measured on the 17 objects: a curved
/// monitor screen, whose skeleton runs corner to corner, 30%; a desk body and a faucet base
/// 27-29%; cups, a chair back, headphone cups 6-19%, where the fills of nearer sections hide
/// most of it.
const CROSSING_SHARE: (usize, usize) = (1, 4);

/// When a part's section lines, as drawn, are too crowded or too sparse for a finger (the
/// paper between them, edge to edge in px, as tactile-check measures it), its texture falls
/// back to a uniform one.
#[derive(Clone, Copy)]
struct Fallback {
    /// The 5th percentile of the gaps must be at least this.
    min_gap: f64,
    /// Their median at most this.
    max_gap: f64,
    /// The widest disc of the part's visible inside that no line touches, at most this
    /// across (px).
    max_bare: f64,
    /// Half a pixel, as the check allows.
    tolerance: f64,
    pattern: Pattern,
}

/// What composite did with one part: the texture it drew and why, and how much of it nearer
/// parts hide.
struct PartReport {
    texture: &'static str,
    /// The uniform texture's index in [`TEXTURES`] (when `texture` is "uniform").
    pattern: usize,
    why: Option<String>,
    gaps: Option<(f64, f64)>,
    /// The largest bare disc's radius among the section lines, px ([`bare_radius`]).
    bare: Option<f64>,
    hidden_share: f64,
    /// The axis across which the drawn sections were cut, when not along the skeleton.
    axis: Option<String>,
    /// Why the skeleton's sections (and any axis tried before) were not drawn, when an
    /// axis's were.
    skeleton_why: Option<String>,
}

/// How one set of a part's section lines reads: the gaps between them, the widest bare
/// patch, and why a finger cannot read them, if so.
struct Judged {
    gaps: Option<(f64, f64)>,
    bare: Option<f64>,
    why: Option<String>,
}

/// Judges a part's section lines as drawn (`lines`) as the fallback rules measure them:
/// sections that cross each other in space (`crossing` of `count`), the paper between the
/// lines (5th percentile and median, as tactile-check measures) and the widest bare patch.
fn judge(
    f: &Fallback,
    lines: &Canvas,
    d: &Drawn,
    hidden: Option<&Canvas>,
    crossing: usize,
    count: usize,
    res: f64,
) -> Judged {
    let gaps = crate::kinds::tactile_check::gap_quantiles(&lines.mask, f.max_gap);
    let radius = bare_radius(d, hidden, lines, f.max_bare);
    let why = match gaps {
        // a fan of cuts: their lines cross each other however far apart they are
        _ if crossing * CROSSING_SHARE.1 > count * CROSSING_SHARE.0 => Some(format!(
            "the sections cross each other: {crossing} of {count} cross the next one in space, so their lines tangle"
        )),
        Some((p5, _)) if p5 < f.min_gap - f.tolerance => Some(format!(
            "the section lines crowd: the narrowest 5% of the paper between them is {:.2} mm or less, under {:.2} mm",
            (p5 / res * 100.0).round() / 100.0,
            f.min_gap / res
        )),
        Some((_, median)) if median > f.max_gap + f.tolerance => Some(format!(
            "the section lines are sparse: the paper between them is {:.2} mm in the median, over {:.2} mm",
            (median / res * 100.0).round() / 100.0,
            f.max_gap / res
        )),
        // a fan of sections over one side of a face leaves the rest bare
        _ if 2.0 * radius > f.max_bare + f.tolerance => {
            let r = radius;
            Some(format!(
                "the section lines leave part of it bare: a patch {:.1} mm across{} has no line, over {:.1} mm",
                (2.0 * r / res * 10.0).floor() / 10.0,
                if r > f.max_bare { " or more" } else { "" },
                f.max_bare / res
            ))
        }
        _ => None,
    };
    Judged {
        gaps,
        bare: Some(radius),
        why,
    }
}

/// The radius in px (to `cap` px, then `cap + 1`) of the largest disc inside a part's visible
/// inside (silhouette less its outline and what nearer parts hide) that no texture line
/// touches: the bare patch a finger finds where the sections leave part of a face without
/// lines (a cup seen from its side, its sections fanned over one half).
fn bare_radius(d: &Drawn, hidden: Option<&Canvas>, lines: &Canvas, cap: f64) -> f64 {
    let win = d.silhouette.window();
    let (c0, r0) = (win.col0 - 1, win.row0 - 1);
    let (w, h) = (
        (win.col1 - win.col0 + 2) as usize,
        (win.row1 - win.row0 + 2) as usize,
    );
    let features = ndarray::Array2::from_shape_fn((h, w), |(row, col)| {
        let (c, r) = (c0 + col as i64, r0 + row as i64);
        let inside = d.silhouette.get(c, r) && !d.outline.get(c, r) && !hidden.is_some_and(|x| x.get(c, r));
        !inside || lines.get(c, r)
    });
    let cap2 = ((cap + 1.0) * (cap + 1.0)).ceil() as u64;
    let d2 = crate::raster::squared_edt_within(&features, cap2);
    let most = d2
        .iter()
        .zip(features.iter())
        .filter(|(_, &f)| !f)
        .map(|(&x, _)| x)
        .max()
        .unwrap_or(0);
    (most as f64).sqrt().min(cap + 1.0)
}

/// Per part, the index of its uniform texture among `count`: the parts `takes` names, the
/// largest first (`by_size`), cycle through them, so neighbours differ where they can; a
/// repeat or mirror whose original takes one too gets the original's, so the two feel alike.
fn textures_by_size(
    by_size: &[usize],
    placed: &[Placed],
    takes: impl Fn(usize) -> bool,
    count: usize,
) -> Vec<usize> {
    let shares = |j: usize| placed[j].copy_of.filter(|&i| takes(i) && takes(j));
    let mut index = vec![0; placed.len()];
    let originals = by_size.iter().filter(|&&j| takes(j) && shares(j).is_none());
    for (rank, &j) in originals.enumerate() {
        index[j] = rank % count;
    }
    for j in 0..placed.len() {
        if let Some(i) = shares(j) {
            index[j] = index[i];
        }
    }
    index
}

/// The part's inside (silhouette less its outline) filled with the baseline's uniform
/// texture `t`, anchored to the paper like the baseline's.
fn uniform_texture(d: &Drawn, pattern: &Pattern, t: usize) -> Canvas {
    let mut inside = d.silhouette.clone();
    inside.paint(&d.outline, false);
    let (c0, r0) = (inside.col0, inside.row0);
    for ((row, col), m) in inside.mask.indexed_iter_mut() {
        if *m && !pattern.covers(t, c0 + col as i64, r0 + row as i64) {
            *m = false;
        }
    }
    inside
}

/// The composited layers, per part in part order: (outline, texture, report) after
/// occlusion.
#[allow(clippy::too_many_arguments)]
fn composite(
    mesh: &Mesh,
    placed: &[Placed],
    order: &[usize],
    scale: f64,
    res: f64,
    widths: [f64; 4],
    fill: Fill,
    fallback: Option<Fallback>,
) -> Vec<(Canvas, Canvas, PartReport)> {
    let tris = ortho::part_triangles(mesh);
    let drawn: Vec<Drawn> = placed
        .par_iter()
        .zip(tris.par_iter())
        .map(|(p, t)| draw(mesh, t, p, scale, res, widths))
        .collect();
    // the baseline's five textures, the largest silhouettes first (then repeating)
    let mut by_size: Vec<usize> = (0..drawn.len()).collect();
    by_size.sort_by(|&a, &b| {
        drawn[b]
            .silhouette
            .count()
            .cmp(&drawn[a].silhouette.count())
            .then(a.cmp(&b))
    });
    let texture_of = textures_by_size(&by_size, placed, |_| true, TEXTURES.len());
    // every nearer part hides its grown silhouette from the farther ones: their outlines
    // are erased there, their section lines drawn again stopping short of it
    let mut rank = vec![0; drawn.len()];
    for (r, &k) in order.iter().enumerate() {
        rank[k] = r;
    }
    let hidden: Vec<Option<Canvas>> = (0..drawn.len())
        .into_par_iter()
        .map(|j| {
            let win = drawn[j].silhouette.window();
            let mut h: Option<Canvas> = None;
            for (k, b) in drawn.iter().enumerate() {
                if rank[k] > rank[j] && !win.intersect(&b.cut.window()).is_empty() {
                    h.get_or_insert_with(|| Canvas::new(res, win)).paint(&b.cut, true);
                }
            }
            h.filter(|h| h.mask.iter().any(|&m| m))
        })
        .collect();
    let sections = matches!(fill, Fill::Sections);
    // what the cuts and the clipping left thinner than a texture line (slivers a finger
    // cannot read, and laser rules reject) goes: each layer is opened by a disk a pixel
    // narrower than a texture line (pixel centres: a w px line keeps its middle pixels at
    // (w + 1) / 2 px from the background), so whole lines survive at any resolution
    let radius = (widths[1] - 1.0) / 2.0;
    let finish = |c: Canvas| without_nibs(opened(c, radius));
    let mut parts: Vec<(Canvas, Canvas, PartReport)> = drawn
        .par_iter()
        .zip(hidden.par_iter())
        .enumerate()
        .map(|(j, (d, h))| {
            let silhouette_px = d.silhouette.count().max(1);
            let hidden_share = h.as_ref().map_or(0.0, |h| {
                let mut seen = d.silhouette.clone();
                seen.keep_within(h);
                seen.count() as f64 / silhouette_px as f64
            });
            let mut outline = d.outline.clone();
            let hide = |c: &mut Canvas| {
                if let Some(h) = h {
                    c.paint(h, false);
                }
            };
            hide(&mut outline);
            let mut report = PartReport {
                texture: match fill {
                    Fill::Sections => "sections",
                    Fill::Uniform(_) => "uniform",
                    Fill::Nothing => "none",
                },
                pattern: texture_of[j],
                why: None,
                gaps: None,
                bare: None,
                hidden_share,
                axis: None,
                skeleton_why: None,
            };
            let texture = if sections {
                // section lines only: the stubs go (uniform textures' dots are meant to be dots)
                let lines_of = |strokes: &[Stroked]| {
                    without_stubs(
                        finish(visible_lines(d, strokes, h.as_ref(), widths[1], widths[3])),
                        widths[3],
                    )
                };
                let lines = lines_of(&d.strokes);
                match fallback {
                    None => lines,
                    Some(f) => {
                        let place = &placed[j];
                        let judged = judge(
                            &f,
                            &lines,
                            d,
                            h.as_ref(),
                            place.crossing,
                            place.sections.len(),
                            res,
                        );
                        (report.gaps, report.bare) = (judged.gaps, judged.bare);
                        match judged.why {
                            None => lines,
                            Some(first) => {
                                // the skeleton's sections cannot be read: the cuts across the
                                // part's axes, in order, before a uniform texture
                                let to_sheet = |x: f64, y: f64| {
                                    [place.origin[0] + scale * x, place.origin[1] - scale * y]
                                };
                                let mut whys = vec![first];
                                let mut chosen = None;
                                for alt in place.alternatives.iter().filter(|a| !a.sections.is_empty()) {
                                    let strokes = section_strokes(
                                        &alt.sections,
                                        &to_sheet,
                                        &d.silhouette,
                                        &d.near_outline,
                                        widths,
                                    );
                                    let alt_lines = lines_of(&strokes);
                                    let t = judge(
                                        &f,
                                        &alt_lines,
                                        d,
                                        h.as_ref(),
                                        alt.crossing,
                                        alt.sections.len(),
                                        res,
                                    );
                                    match t.why {
                                        None => {
                                            chosen = Some((alt.axis.clone(), alt_lines, t));
                                            break;
                                        }
                                        Some(why) => whys.push(format!("across its {}, {why}", alt.axis)),
                                    }
                                }
                                match chosen {
                                    Some((axis, alt_lines, t)) => {
                                        (report.gaps, report.bare) = (t.gaps, t.bare);
                                        report.axis = Some(axis);
                                        report.skeleton_why = Some(whys.join("; "));
                                        alt_lines
                                    }
                                    None => {
                                        report.texture = "uniform";
                                        report.why = Some(whys.join("; "));
                                        lines
                                    }
                                }
                            }
                        }
                    }
                }
            } else {
                let mut t = match fill {
                    Fill::Uniform(pattern) => uniform_texture(d, &pattern, texture_of[j]),
                    _ => Canvas::new(res, d.silhouette.window()),
                };
                hide(&mut t);
                match fill {
                    Fill::Uniform(pattern) if TEXTURES[texture_of[j]] == "dots" => {
                        without_partial_dots(finish(t), pattern.dot, PARTIAL_DOT)
                    }
                    _ => finish(t),
                }
            };
            let outline = match h {
                // where a nearer part cuts an outline at a slant it tapers to a point over
                // a long stretch: there the outline is opened by a disk a pixel wider than
                // a texture line, so it ends blunt, at least a line wide
                Some(h) => {
                    let kept = finish(outline.clone());
                    let blunt = opened(outline, radius + 1.0);
                    let near = h.grown(radius + 3.0);
                    let mut out = kept.clone();
                    for ((row, col), m) in out.mask.indexed_iter_mut() {
                        let (c, r) = (kept.col0 + col as i64, kept.row0 + row as i64);
                        if *m && near.get(c, r) && !blunt.get(c, r) {
                            *m = false;
                        }
                    }
                    // what the cut leaves beside the blunt end, thinner than a disk, goes
                    finish(without_nibs(out))
                }
                None => finish(outline),
            };
            // pieces of outline shorter than the section gap (or than an outline is wide):
            // tiny islands of the silhouette, what a cut leaves of a corner. A finger traces
            // no outline in them, and a disk or two across measures thinner than a line
            let outline = without_stubs(outline, widths[0].max(widths[3]));
            (outline, texture, report)
        })
        .collect();
    // the parts that fall back take the baseline's line textures (dots and cross-hatching
    // read less surely in the small parts that fall back most), the largest first, so
    // neighbours differ where they can
    if let Some(f) = fallback {
        // a repeat or mirror whose original falls back (or an original whose repeat does)
        // takes a uniform texture too where it reads only across an axis, the second-best
        // way, so two earpieces feel alike (one read along its skeleton keeps its sections)
        for (j, place) in placed.iter().enumerate() {
            let Some(i) = place.copy_of.filter(|&i| i != j) else {
                continue;
            };
            for (k, other) in [(i, j), (j, i)] {
                if parts[k].2.axis.is_some() && parts[other].2.why.is_some() {
                    let name = &mesh.part_names[other];
                    parts[k].2.why = Some(format!(
                        "it reads only across an axis and its {} {name:?} falls back, so both take a uniform texture",
                        if k == i { "repeat" } else { "original" }
                    ));
                    parts[k].2.texture = "uniform";
                    parts[k].2.axis = None;
                }
            }
        }
        let falls: Vec<bool> = parts.iter().map(|p| p.2.why.is_some()).collect();
        let patterns = textures_by_size(&by_size, placed, |j| falls[j], FALLBACK_TEXTURES);
        for (j, part) in parts.iter_mut().enumerate().filter(|(j, _)| falls[*j]) {
            part.2.pattern = patterns[j];
        }
        parts
            .par_iter_mut()
            .enumerate()
            .filter(|(_, p)| p.2.why.is_some())
            .for_each(|(j, p)| {
                let mut t = uniform_texture(&drawn[j], &f.pattern, p.2.pattern);
                if let Some(h) = &hidden[j] {
                    t.paint(h, false);
                }
                // line textures: what the clipping leaves shorter than the gap goes, as of
                // section lines
                p.1 = without_stubs(finish(t), widths[3]);
            });
    }
    parts
}

/// How many of [`TEXTURES`] (its first ones, the line textures) a part that falls back may take.
const FALLBACK_TEXTURES: usize = 3;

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
    // the baseline's textures, for texture = uniform and for the parts that fall back
    let pattern = Pattern {
        pitch: params.length("texture_spacing")?.to_px(px),
        line: widths[1],
        dot: Length::mm(1.0).to_px(px),
    };
    let fill = match params.choice("texture")? {
        "uniform" => Fill::Uniform(pattern),
        "none" => Fill::Nothing,
        _ => Fill::Sections,
    };
    let fallback = match params.choice("fallback")? {
        "uniform" => Some(Fallback {
            min_gap: widths[3].max(0.0),
            max_gap: params.length("texture_gap_max")?.to_px(px),
            max_bare: params.length("texture_bare_max")?.to_px(px),
            tolerance: 0.5,
            pattern,
        }),
        _ => None,
    };
    let parts = composite(mesh, &placed, &order, scale, res, widths, fill, fallback);
    let mut sheet = Canvas::sheet(&paper, res);
    let mut layers = Vec::with_capacity(2 * parts.len());
    let mut reports = Vec::with_capacity(parts.len());
    for &k in &order {
        let (outline, texture, report) = &parts[k];
        let name = &mesh.part_names[k];
        for (c, role) in [(outline, "outline"), (texture, "texture")] {
            sheet.paint(c, true);
            let mut meta = json!({ "part": name, "role": role });
            if role == "texture" && report.texture == "uniform" {
                meta["texture"] = json!(TEXTURES[report.pattern]);
            }
            layers.push(Layer {
                name: format!("{name} {role}"),
                mask: c.to_sheet(w, h),
                meta,
            });
        }
        let mut j = json!({
            "name": name,
            "texture": report.texture,
            "hidden_share": crate::sheet::r6(report.hidden_share),
        });
        if report.texture == "uniform" {
            j["uniform_texture"] = json!(TEXTURES[report.pattern]);
        }
        if let Some(why) = &report.why {
            j["fallback"] = json!(why);
        }
        if let Some(axis) = &report.axis {
            j["sections_across"] = json!(axis);
        }
        if let Some(why) = &report.skeleton_why {
            j["skeleton_sections"] = json!(why);
        }
        if let Some(bare) = report.bare {
            j["section_bare_mm"] = json!(crate::sheet::r6(2.0 * bare / res));
        }
        if let Some((p5, median)) = report.gaps {
            j["section_gap_p5_mm"] = json!(crate::sheet::r6(p5 / res));
            j["section_gap_median_mm"] = json!(crate::sheet::r6(median / res));
        }
        reports.push(j);
    }
    let fallbacks = reports.iter().filter(|r| r.get("fallback").is_some()).count();
    let report = json!({
        "parts": reports,
        "fallbacks": fallbacks,
        "painting_order": order.iter().map(|&k| &mesh.part_names[k]).collect::<Vec<_>>(),
    });
    let picture = mask_image(&sheet.mask);
    Ok(Outputs::from([
        ("sheet", Value::Mask(sheet.mask)),
        ("layers", Value::Layers(layers)),
        ("picture", Value::Image(picture)),
        ("report", Value::Data(report)),
    ]))
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod speed;

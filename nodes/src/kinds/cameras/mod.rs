//! `cameras`: the master camera (thesis sec 4.3.2, appendix A.1, B.2-B.3) and one orthographic
//! camera per part (sec 4.3.3, 4.3.5, B.4-B.7), with repeated and mirrored parts given
//! consistent cameras.
//!
//! **Master.** Up is the object's z axis; `candidates` eyes are spaced evenly on the ring
//! around the mesh's bounding-box centre at z = 0 (B.2), azimuth counted about z from the
//! thesis' final master position, eye at -y (azimuth 0), toward +x (azimuth 90). Each
//! candidate is rendered with [`crate::ortho`] into one fixed square frame, the bounding
//! sphere's diameter in `resolution` px (so pixel counts compare across views, as in
//! Secord et al. 2011, where the object fits a unit sphere), and scored by one viewpoint
//! attribute of appendix A.1; the largest score wins, the smallest azimuth on ties (scores
//! within 1e-9 relative). The thesis then turns object and camera so the master looks from
//! -y; we keep mesh coordinates and store the master's direction instead.
//!
//! Attributes (A.1; where it leaves a detail open we follow Secord et al. 2011, "Perceptual
//! models of viewpoint preference"). Depth is normalised over the bounding sphere,
//! `(depth + r) / 2r` in [0, 1].
//! - `projected-area` (a1): covered pixels / all pixels.
//! - `surface-visibility` (a2): area of the triangles whose centroid's depth is within 0.01
//!   (normalised; A.1 names no threshold) of the depth buffer at its pixel, / total area.
//! - `viewpoint-entropy` (a3): -Σ p log2 p over each visible triangle's share of the image's
//!   pixels and the background's share (A.1 prints the sum without the minus sign; Secord and
//!   Vázquez et al. define the entropy, which is positive).
//! - `silhouette-length` (a4, the thesis' choice): A.1's pixel runs, see [`silhouette_length`].
//! - `silhouette-curvature` (a5) and `silhouette-curvature-extrema` (a6): over the contours
//!   of the coverage (A.1 uses OpenCV's findContours, with every angle made non-zero; we use
//!   the potrace optimal polygon of [`crate::trace`], whose vertices are exactly the turning
//!   points), Σ |turning angle| and Σ angle² / arc length (arc = mean of the two adjacent
//!   edges, px), Secord's ∫|κ| and ∫κ².
//! - `max-depth` (a7): the largest normalised depth of a covered pixel.
//! - `depth-distribution` (a8): `1 - Σ_i val_i² / |B|` over |B| = 32 bins (A.1 gives no
//!   count) of the covered pixels' normalised depths.
//! - `part-visibility` (ours, the default): per candidate, how much of each part shows with
//!   the whole mesh drawn (its pixels in the render over the most it covers alone in any
//!   candidate, so a door seen edge on shows little); the score is the mean over the parts
//!   of that share counted up to a half (a part half seen is seen), plus the silhouette
//!   length over a hundred frames (a tie-break): front and back are not alike when the
//!   doors are at the front. A part no candidate shows more than 5% of is inside another (a
//!   filament in a bulb), left out of the score and listed as `inside`.
//! - `above-preference` (a12): `exp(-(φ - 67.5°)² / 45²)` with φ the eye's angle from the
//!   top pole (so the maximum is 22.5° above the equator, as A.1 says). Constant on the
//!   ring, so it always picks azimuth 0: it exists for comparison.
//!
//! **Parts.** Per part: a PCA frame of its surface (B.4). We take the covariance of the
//! area-weighted surface (exact second moments of the triangles) rather than of the raw
//! vertices: on meshes with uneven tessellation (a densely rounded rim on a coarse plank)
//! the vertex covariance follows the tessellation, the surface's does not, and it makes
//! repeated parts with different tessellations comparable. The PCA-aligned bounding box of
//! the vertices (B.5) gives the face areas. Of the three axes the one the skeleton's
//! segments align with most is dropped (sec 4.3.3: the least length-weighted mean angle
//! between segment and axis; B.6 prints an argmax of that angle, which contradicts 4.3.3
//! and its own "sides that align well with the skeleton", and cannot decide for a straight
//! skeleton, so we follow 4.3.3); a part without skeleton length drops none. Of the rest the
//! axis of the larger box face is the view axis (`face = "largest"`, the thesis). With
//! `face = "front"` (the default) a reader's face wins where the thesis' rule looks at a top
//! or bottom (view axis within 30° of the vertical): a face seen from the side, among those
//! the skeleton leaves, whose area is at least `front_share` (0.14, a side at least a
//! seventh of the depth high) of the top's, becomes the view (a drawer, a lid or a mattress
//! is known by its front; a seat, a plate or a table top, whose edge is under a tenth of its
//! depth, keeps its top; 0.3 before 2026-12-22 left the furniture meshes' drawers, at 0.18,
//! seen from above). The sign is chosen so the camera's eye is on the master's side
//! (direction·master.direction > 0; when perpendicular, looking down, then along the
//! master's right); with `face = "front"` a view within 30° of the vertical looks down
//! whatever the sign of its small lean toward the master (B.6's half-space rule, which
//! `face = "largest"` keeps, had shown a board, a drawer or a label from below). The up vector starts from B.7's vector field (Lopes et al.), evaluated
//! in the thesis' frame (master's right, master's direction, z), then the camera turns
//! about its view axis (`align`):
//! - `least-squares`: so that for every connection point a_ij the horizontal offset v·x'_j
//!   (v = a_ij - c̄_j) equals the master's w = v·x_M (4.3.5): per connection the smaller of
//!   the two solving rotations (|w| larger than the projected |v| clamps to the nearest);
//!   with several connections the least-squares fit of all offsets (see `up_rotation`).
//! - `thesis-average`: 4.3.5 as printed, the plain average of one such angle per
//!   connection (the smaller turn of each); it can land between the two families of
//!   solutions (see `thesis_average`).
//! - `upright` (the default): 4.3.5 matches offsets an oblique master sees, which tilts
//!   upright and symmetric parts (a cabinet's doors, a headband whose earpieces then sit at
//!   different heights). Where the view is not within 30° of looking straight up or down,
//!   its up is the world vertical, unless that view would swap the left-right order the
//!   master shows between c̄_j and the connection points (any pair more than 5% of the
//!   part's box diagonal apart horizontally in both pictures): then least-squares, unless
//!   that turns the world's up below the page's horizontal (a bed frame seen end on came out
//!   at 163°): a part that shows the vertical is never drawn upside down, so it stays upright
//!   with its connections' order swapped. Steep
//!   views (tops, bottoms) have no vertical to keep: they take least-squares squared to the
//!   page, the nearest of the four turns that lay the part's box edges along the page's
//!   axes that keeps every pair of connections the master sees side by side apart and in
//!   order (reported as `box-aligned`; a slab whose nearest square turn would stand its two
//!   legs one above the other takes the quarter turn), so a table top or a drawer seen from
//!   above is not drawn at whatever angle the connections' offsets give (45° on the glass
//!   table's slabs); where none of the four does (a seat over four legs), least squares.
//!
//! The camera's centre is c̄_j from the parts graph.
//!
//! **Repeats** (beyond the thesis, whose failures include two identical earpieces drawn from
//! different views). Parts with the same area, PCA spreads and radial histogram of surface
//! samples (within `repeat_tolerance`) are compared by the rigid motions that map one PCA
//! frame onto the other (sign flips, and turns about the distinct axis when two spreads are
//! equal); a motion is accepted when the RMS nearest-sample distance both ways is within
//! `repeat_tolerance` of the part's box diagonal plus one sample spacing. A part matching an
//! earlier, non-repeated part gets `repeat_of` and that part's camera mapped through the
//! motion (so both render alike, up to translation); with `mirrors` on, a part matching only
//! by a reflection gets `mirror_of` and the mirrored camera (its picture is the mirror image
//! of the other's). Among matching motions one putting the eye on the master's side wins. A
//! motion that turns the part over (a door that repeats its neighbour turned a half turn
//! about its own normal, its stile on the other side) would turn the camera upside down;
//! such a camera is turned back a half turn, so the two doors are drawn side by side the
//! right way up, not one on the other.

mod master;
mod part;
mod pictures;
mod repeats;
#[cfg(test)]
mod tests;

use glam::DVec3;
use rayon::prelude::*;
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::ortho::{self, Frame, View};
use crate::sheet::r6;
use master::*;
use part::*;
use pictures::*;
use repeats::*;

const ATTRIBUTES: &[&str] = &[
    "part-visibility",
    "silhouette-length",
    "projected-area",
    "surface-visibility",
    "viewpoint-entropy",
    "silhouette-curvature",
    "silhouette-curvature-extrema",
    "max-depth",
    "depth-distribution",
    "above-preference",
];

pub const KIND: NodeKind = NodeKind {
    name: "cameras",
    version: 4,
    doc: "the master camera (the ring's view showing the most of every part) and a PCA camera per part, repeats alike",
    inputs: &[
        PortSpec::new("mesh", PortType::Mesh, "the mesh with its named parts"),
        PortSpec::new(
            "graph",
            PortType::Data,
            "the part graph (parts: centres; edges: connection points)",
        ),
        PortSpec::new("skeleton", PortType::Data, "per part, its skeleton polylines"),
    ],
    outputs: &[
        PortSpec::new(
            "cameras",
            PortType::Data,
            "master camera with every candidate's score, and per part its camera, dropped axis, repeat",
        ),
        PortSpec::new(
            "master-view",
            PortType::Image,
            "the mesh from the master camera, parts in distinct greys with outlines",
        ),
        PortSpec::new(
            "part-views",
            PortType::Image,
            "each part alone from its own camera, a grid in part order, numbered from 0",
        ),
    ],
    params: &[
        ParamSpec {
            name: "candidates",
            ty: ParamType::Int { min: 1, max: 720 },
            default: Default::Int(36),
            unit: "",
            doc: "master camera positions on the ring, evenly spaced from azimuth 0 (eye at -y)",
        },
        ParamSpec {
            name: "attribute",
            ty: ParamType::Choice(ATTRIBUTES),
            default: Default::Choice("part-visibility"),
            unit: "",
            doc: "the viewpoint attribute the master camera maximises: part-visibility (ours: the mean over the parts of how much of each shows, up to a half, then the silhouette's length), or one of thesis appendix A.1 (silhouette-length is the thesis' choice)",
        },
        ParamSpec {
            name: "azimuth",
            ty: ParamType::Turn {
                min: 0.0,
                max: 360.0,
                view: "master-view",
                // dragging the view to the right turns the object's front to the right: the eye
                // goes the other way round
                per_width: -180.0,
                chosen: ("cameras", "/master/azimuth_deg"),
            },
            default: Default::Auto,
            unit: "degrees",
            doc: "the master camera's azimuth, fixed (0 = eye at -y, 90 = eye at +x); unset (auto), the candidate the attribute scores highest",
        },
        ParamSpec {
            name: "resolution",
            ty: ParamType::Int { min: 16, max: 4096 },
            default: Default::Int(256),
            unit: "px",
            doc: "raster size of the bounding sphere when scoring, and of the master view",
        },
        ParamSpec {
            name: "view_size",
            ty: ParamType::Int { min: 16, max: 2048 },
            default: Default::Int(160),
            unit: "px",
            doc: "size of each part's cell in the part-views picture",
        },
        ParamSpec {
            name: "align",
            ty: ParamType::Choice(Align::NAMES),
            default: Default::Choice("upright"),
            unit: "",
            doc: "the part cameras' up: upright (world vertical where the view shows it and keeps the connections' left-right order; tops and bottoms squared to the page; else least-squares), least-squares (match all connections' horizontal offsets), thesis-average (4.3.5: average of one angle per connection)",
        },
        ParamSpec {
            name: "face",
            ty: ParamType::Choice(&["front", "largest"]),
            default: Default::Choice("front"),
            unit: "",
            doc: "the part cameras' view: largest (4.3.3: the larger box face the skeleton leaves), front (the same, but a face seen from the side beats a top or bottom when it has `front_share` of its area: a drawer by its front)",
        },
        ParamSpec {
            name: "front_share",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.14),
            unit: "",
            doc: "with face = front, the least area of the side face, as a share of the top or bottom face, for the side to be the view",
        },
        ParamSpec {
            name: "repeats",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "detect parts that are rigid copies of an earlier part and give them its camera",
        },
        ParamSpec {
            name: "mirrors",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "also detect mirror images of an earlier part and give them the mirrored camera",
        },
        ParamSpec {
            name: "repeat_tolerance",
            ty: ParamType::Float { min: 0.0, max: 0.25 },
            default: Default::Float(0.02),
            unit: "",
            doc: "how far repeated parts may differ, as a share of the part's box diagonal",
        },
    ],
    run,
};

/// A unit-scale vector for the JSON: components below 1e-9 (rounding noise of rotations)
/// written as 0, the rest to 6 digits.
fn j3(v: DVec3) -> Json {
    let c = |x: f64| if x.abs() < 1e-9 { 0.0 } else { r6(x) };
    json!([c(v.x), c(v.y), c(v.z)])
}

/// A camera as JSON like [`View::to_json`], with rounding noise of unit vectors dropped.
fn camera_json(v: &View) -> Json {
    let mut j = v.to_json();
    for (key, x) in [("direction", v.direction), ("up", v.up), ("right", v.right)] {
        j[key] = j3(x);
    }
    j
}

// ---------------------------------------------------------------------------------------
// Inputs

fn read_v3(v: &Json, what: &str) -> Result<DVec3, NodeError> {
    crate::ortho::vec3_from_json(v, what).map_err(NodeError::new)
}

/// Per part (mesh order): its centre c̄_j and its connection points a_ij.
struct GraphIn {
    center: Vec<DVec3>,
    connections: Vec<Vec<DVec3>>,
}

fn part_index(names: &[String], name: &str) -> Option<usize> {
    names.iter().position(|n| n == name)
}

fn read_graph(g: &Json, names: &[String]) -> Result<GraphIn, NodeError> {
    let pg = crate::part_graph::read(g, names, |name| part_index(names, name))?;
    let mut connections = vec![Vec::new(); names.len()];
    for (i, j, point) in pg.edges {
        connections[i].push(point);
        connections[j].push(point);
    }
    Ok(GraphIn {
        center: pg.centers,
        connections,
    })
}

/// Per part (mesh order): its skeleton polylines.
fn read_skeleton(s: &Json, names: &[String]) -> Result<Vec<Vec<Vec<DVec3>>>, NodeError> {
    let parts = s.get("parts").and_then(Json::as_array).ok_or_else(|| {
        NodeError::new("skeleton: no `parts` array (wire the `skeleton` output of a skeleton node)")
    })?;
    let mut out = vec![None; names.len()];
    for p in parts {
        let name = p
            .get("name")
            .and_then(Json::as_str)
            .ok_or_else(|| NodeError::new("skeleton: a part has no `name`"))?;
        let i = part_index(names, name)
            .ok_or_else(|| NodeError::new(format!("skeleton: part {name:?} is not a part of the mesh")))?;
        let mut lines = Vec::new();
        for (k, l) in p
            .get("polylines")
            .and_then(Json::as_array)
            .into_iter()
            .flatten()
            .enumerate()
        {
            let pts = l
                .as_array()
                .ok_or_else(|| {
                    NodeError::new(format!("skeleton: polyline {k} of part {name:?} is not an array"))
                })?
                .iter()
                .map(|q| read_v3(q, &format!("skeleton: a point of polyline {k} of part {name:?}")))
                .collect::<Result<Vec<_>, _>>()?;
            lines.push(pts);
        }
        out[i] = Some(lines);
    }
    out.into_iter()
        .zip(names)
        .map(|(l, n)| l.ok_or_else(|| NodeError::new(format!("skeleton: the mesh's part {n:?} is missing"))))
        .collect()
}

// ---------------------------------------------------------------------------------------
// Node

struct Computed {
    master: Master,
    geoms: Vec<PartGeom>,
    cams: Vec<PartCamera>,
}

fn compute(mesh: &Mesh, graph: &Json, skeleton: &Json, params: &Params) -> Result<Computed, NodeError> {
    let n = params.int("candidates")?.max(1) as usize;
    let attribute = params.choice("attribute")?.to_string();
    if !ATTRIBUTES.contains(&attribute.as_str()) {
        return Err(NodeError::new(format!("unknown attribute {attribute:?}")));
    }
    let resolution = params.int("resolution")?.max(1) as usize;
    let repeats = params.bool("repeats")?;
    let mirrors = params.bool("mirrors")?;
    let tol = params.float("repeat_tolerance")?;
    let align_name = params.choice("align")?;
    let align = Align::parse(align_name)
        .ok_or_else(|| NodeError::new(format!("cameras: unknown align {align_name:?}")))?;
    let face = match params.choice("face")? {
        "largest" => FaceRule::Largest,
        "front" => FaceRule::Front {
            share: params.float("front_share")?,
        },
        other => return Err(NodeError::new(format!("cameras: unknown face {other:?}"))),
    };
    let sc = scene(mesh)?;
    let g = read_graph(graph, &mesh.part_names)?;
    let sk = read_skeleton(skeleton, &mesh.part_names)?;
    let fixed = match params.get("azimuth") {
        Some(_) => Some(params.float("azimuth")?),
        None => None,
    };
    let master = master_camera(&sc, &attribute, n, resolution, fixed);
    let tris = ortho::part_triangles(mesh);
    let geoms: Vec<PartGeom> = tris
        .into_par_iter()
        .map(|t| part_geom(mesh, t, repeats))
        .collect();
    let mut cams: Vec<PartCamera> = (0..geoms.len())
        .into_par_iter()
        .map(|p| {
            part_camera(
                &geoms[p],
                g.center[p],
                &g.connections[p],
                &sk[p],
                &master.view,
                align,
                face,
            )
        })
        .collect();
    if repeats {
        assign_repeats(&geoms, &mut cams, &g.center, &master.view, tol, mirrors);
    }
    Ok(Computed { master, geoms, cams })
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let mesh = inputs.mesh("mesh")?;
    let res = params.int("resolution")?.max(1) as u64 + 2;
    // each candidate being scored holds a depth and a triangle buffer (and a mask)
    ctx.limits
        .check_raster("a master camera candidate's raster", res, res, 9 * 2)?;
    let c = compute(mesh, inputs.data("graph")?, inputs.data("skeleton")?, params)?;
    let names = &mesh.part_names;
    let mut master = camera_json(&c.master.view);
    master["attribute"] = json!(params.choice("attribute")?);
    master["score"] = json!(r6(c.master.score));
    master["azimuth_deg"] = json!(r6(c.master.azimuth));
    if params.get("azimuth").is_some() {
        master["fixed"] = json!(true);
    }
    if let Some(parts) = &c.master.parts {
        master["part_visibility"] = parts
            .iter()
            .zip(names)
            .map(|((share, inside), name)| {
                let mut j = json!({ "name": name, "share": share.map(r6) });
                if *inside {
                    j["inside"] = json!(true);
                }
                j
            })
            .collect();
        let inside: Vec<&String> = parts
            .iter()
            .zip(names)
            .filter(|(p, _)| p.1)
            .map(|(_, n)| n)
            .collect();
        if !inside.is_empty() {
            master["inside"] = json!(inside);
        }
    }
    master["candidates"] = c
        .master
        .candidates
        .iter()
        .map(|&(a, s)| json!({ "azimuth_deg": r6(a), "score": r6(s) }))
        .collect();
    let parts: Vec<Json> = c
        .cams
        .iter()
        .zip(&c.geoms)
        .enumerate()
        .map(|(p, (cam, g))| {
            let mut j = camera_json(&cam.view);
            j["name"] = json!(names[p]);
            j["repeat_of"] = json!(cam.repeat_of.map(|i| names[i].clone()));
            j["mirror_of"] = json!(cam.mirror_of.map(|i| names[i].clone()));
            j["dropped_axis"] = json!(cam.dropped.map(j3));
            j["axes"] = json!(g.axes.map(j3));
            j["extents"] = json!(g.extents.map(r6));
            j["view_axis"] = json!(cam.view_axis);
            j["up_rotation_deg"] = json!(r6(cam.rotation.to_degrees()));
            j["up_rule"] = json!(cam.align.name());
            j["face_rule"] = json!(if cam.front { "front" } else { "largest" });
            j
        })
        .collect();
    let cameras = json!({ "master": master, "parts": parts });
    let resolution = params.int("resolution")?.max(1) as usize;
    let all: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
    let frame = Frame::fit(ortho::bounds(mesh, &all, &c.master.view), resolution, 4);
    let master_view = shaded(mesh, &all, &c.master.view, &frame);
    let cell = params.int("view_size")?.max(16) as usize;
    let cols = (mesh.part_names.len().max(1) as f64).sqrt().ceil() as u64;
    let rows = (mesh.part_names.len().max(1) as u64).div_ceil(cols);
    ctx.limits.check_raster(
        "the part-views picture",
        cols * (cell as u64 + 1),
        rows * (cell as u64 + 1),
        12,
    )?;
    let views = part_views(mesh, &c.geoms, &c.cams, cell);
    let mut out = Outputs::new();
    out.insert("cameras", Value::Data(cameras));
    out.insert("master-view", Value::Image(to_image(master_view)));
    out.insert("part-views", Value::Image(to_image(views)));
    Ok(out)
}

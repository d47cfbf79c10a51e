//! `mesh-export`: a mesh as a binary STL for 3D printing, in millimetres, each part checked
//! to be a closed, consistently outward-wound shell.
//!
//! A study's printed references (thesis 4.4: the three variations of each object on the
//! table) must come out at the stated size and be printable as they are. The mesh's
//! coordinates are read in `unit` and written in mm (STL has no unit; slicers assume mm).
//! Every part (or those listed in `parts`) is one shell: welded by exact vertex position,
//! every edge must be shared by exactly two of its triangles, walked in opposite directions
//! (closed and consistently oriented), and its signed volume must be positive (outward
//! normals). With `closed = "require"` (the default) a part that fails is an error naming the
//! part and what is wrong; `report` writes it anyway and says so in the report. The facet
//! normals are the triangles' own (right-hand rule), the 80-byte header names stylfab and
//! the parts, and the attribute words are 0, so the bytes depend only on the mesh and
//! parameters. `scale` prints a model (a 75 cm table at 0.125 is a 1:8 reference, 94 mm
//! tall). Beside the file, `report` gives per part the triangles, open, over-shared and
//! misoriented edges, volume (mm³) and box size (mm), and the whole model's size.
//!
//! A printed reference is held as one object, so parts that touch must be one solid: with
//! `solid = "union"` the checked parts are unioned by Manifold's mesh boolean
//! (`manifold-rust`, its exact engine, sequential) into one closed manifold, then checked
//! again as one shell. Parts that share an edge (four triangles on it, which a slicer reads
//! as non-manifold) or a face come out merged; the report gives the parts' summed volume
//! beside the union's and the union's bodies (one when every part touches another). The
//! union's triangles are written in a canonical order (each from its least corner, sorted),
//! so the bytes do not depend on the boolean's internal numbering. `solid = "parts"` (the
//! default) writes every part's own shell as before.

use std::collections::HashMap;

use manifold_rust::manifold::Manifold;
use manifold_rust::types::{BooleanEngine, Error as ManifoldError, MeshGL64, OpType};
use serde_json::json;

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "mesh-export",
    version: 2,
    doc: "a binary STL in mm of the mesh (or some parts), each part checked closed and outward-wound, or all unioned into one solid",
    inputs: &[PortSpec::new("mesh", PortType::Mesh, "the mesh to print")],
    outputs: &[
        PortSpec::new("stl", PortType::Document, "binary STL, coordinates in mm"),
        PortSpec::new(
            "report",
            PortType::Data,
            "per part: triangles, open / over-shared / misoriented edges, volume in mm³, size in mm; with solid = union the union's too",
        ),
    ],
    params: &[
        ParamSpec {
            name: "unit",
            ty: ParamType::Choice(&["mm", "cm", "m", "in"]),
            default: Default::Choice("mm"),
            unit: "",
            doc: "the unit of the mesh's coordinates (the demo objects are in cm)",
        },
        ParamSpec {
            name: "scale",
            ty: ParamType::Float { min: 1e-4, max: 1e4 },
            default: Default::Float(1.0),
            unit: "",
            doc: "the printed size over the mesh's size in `unit`: 0.2 prints a 1:5 model (give an object's variations one scale, so they compare)",
        },
        ParamSpec {
            name: "parts",
            ty: ParamType::Names,
            default: Default::Empty,
            unit: "",
            doc: "the parts to write (empty: all)",
        },
        ParamSpec {
            name: "closed",
            ty: ParamType::Choice(&["require", "report"]),
            default: Default::Choice("require"),
            unit: "",
            doc: "require: a part that is not a closed, outward-wound shell is an error; report: write it and say so",
        },
        ParamSpec {
            name: "solid",
            ty: ParamType::Choice(&["parts", "union"]),
            default: Default::Choice("parts"),
            unit: "",
            doc: "parts: every part its own shell, as modelled; union: the parts unioned into one closed solid (touching parts merged), as a printed reference is held",
        },
    ],
    run,
};

/// Millimetres per unit.
fn mm_per(unit: &str) -> f64 {
    match unit {
        "cm" => 10.0,
        "m" => 1000.0,
        "in" => 25.4,
        _ => 1.0,
    }
}

/// What the edges of one part's shell say.
#[derive(Debug, Default, PartialEq)]
struct Shell {
    triangles: usize,
    /// Edges used by one triangle only.
    open: usize,
    /// Edges used by more than two triangles.
    over_shared: usize,
    /// Edges two triangles walk in the same direction (a flipped neighbour).
    misoriented: usize,
    /// Signed volume in the mesh's units³ (positive: outward).
    volume: f64,
}

impl Shell {
    fn closed(&self) -> bool {
        self.open == 0 && self.over_shared == 0 && self.misoriented == 0
    }
}

/// The shell of the triangles `tris` (corner positions), welded by exact position.
fn shell(tris: &[[[f32; 3]; 3]]) -> Shell {
    let mut id: HashMap<[u32; 3], u32> = HashMap::new();
    let mut key = |p: [f32; 3]| {
        let next = id.len() as u32;
        *id.entry(weld_key(p)).or_insert(next)
    };
    // per undirected edge (low, high): walked low -> high, and high -> low
    let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
    let mut volume = 0.0;
    for t in tris {
        let v = t.map(&mut key);
        for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
            let e = edges.entry((a.min(b), a.max(b))).or_insert((0, 0));
            if a < b {
                e.0 += 1;
            } else {
                e.1 += 1;
            }
        }
        let [p, q, r] = t.map(|c| c.map(f64::from));
        let cross = [
            q[1] * r[2] - q[2] * r[1],
            q[2] * r[0] - q[0] * r[2],
            q[0] * r[1] - q[1] * r[0],
        ];
        volume += (p[0] * cross[0] + p[1] * cross[1] + p[2] * cross[2]) / 6.0;
    }
    let mut s = Shell {
        triangles: tris.len(),
        volume,
        ..Shell::default()
    };
    for &(fwd, back) in edges.values() {
        match fwd + back {
            1 => s.open += 1,
            2 if fwd == 1 => {}
            2 => s.misoriented += 1,
            _ => s.over_shared += 1,
        }
    }
    s
}

/// The facet normal of a triangle (zero when degenerate).
fn normal(t: &[[f32; 3]; 3]) -> [f32; 3] {
    let [p, q, r] = t.map(|c| c.map(f64::from));
    let (u, v) = (
        [q[0] - p[0], q[1] - p[1], q[2] - p[2]],
        [r[0] - p[0], r[1] - p[1], r[2] - p[2]],
    );
    let n = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if len > 0.0 {
        n.map(|x| (x / len) as f32)
    } else {
        [0.0; 3]
    }
}

fn run(inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let mesh = inputs.mesh("mesh")?;
    let unit = params.choice("unit")?;
    let scale = params.float("scale")?;
    let k = mm_per(unit) * scale;
    let wanted = params.names("parts")?;
    for w in wanted {
        if !mesh.part_names.iter().any(|n| n == w) {
            return Err(NodeError::new(format!(
                "mesh-export: parts names {w:?}, which the mesh does not have (it has {})",
                mesh.part_names.join(", ")
            )));
        }
    }
    let require = params.choice("closed")? == "require";
    let union = params.choice("solid")? == "union";
    let chosen: Vec<usize> = (0..mesh.part_names.len())
        .filter(|&j| wanted.is_empty() || wanted.contains(&mesh.part_names[j]))
        .collect();
    // every chosen part's triangles in mm, in the mesh's order
    let mut per_part: Vec<Vec<[[f32; 3]; 3]>> = vec![Vec::new(); mesh.part_names.len()];
    for (t, &p) in mesh.triangles.iter().zip(&mesh.triangle_parts) {
        let tri = t.map(|v| mesh.vertices[v as usize].map(|x| (f64::from(x) * k) as f32));
        per_part[p as usize].push(tri);
    }
    let mut parts_json = Vec::new();
    let mut problems = Vec::new();
    let mut parts_volume = 0.0;
    for &j in &chosen {
        let tris = &per_part[j];
        let name = &mesh.part_names[j];
        let s = shell(tris);
        let what = shell_problems(&s);
        if !what.is_empty() {
            problems.push(format!("part {name:?}: {}", what.join("; ")));
        }
        parts_volume += s.volume;
        let (plo, phi) = bounds(tris);
        let size = |a: usize| {
            if tris.is_empty() {
                0.0
            } else {
                f64::from(phi[a] - plo[a])
            }
        };
        parts_json.push(json!({
            "name": name,
            "triangles": s.triangles,
            "closed": s.closed() && s.volume > 0.0,
            "open_edges": s.open,
            "over_shared_edges": s.over_shared,
            "misoriented_edges": s.misoriented,
            "volume_mm3": r3(s.volume),
            "size_mm": [r3(size(0)), r3(size(1)), r3(size(2))],
        }));
    }
    if require && !problems.is_empty() {
        return Err(NodeError::new(format!(
            "mesh-export: not a closed, outward-wound shell, so not printable as it is: {} (closed = \"report\" writes it anyway)",
            problems.join("; ")
        )));
    }
    let names: Vec<&str> = chosen.iter().map(|&j| mesh.part_names[j].as_str()).collect();
    // the facets to write: every part's own, in order, or their union's
    let mut union_json = None;
    let facets: Vec<[[f32; 3]; 3]> = if union {
        if !problems.is_empty() {
            return Err(NodeError::new(format!(
                "mesh-export: solid = \"union\" needs every part a closed, outward-wound shell: {} (solid = \"parts\" with closed = \"report\" writes them as they are)",
                problems.join("; ")
            )));
        }
        let shells: Vec<(&str, &[[[f32; 3]; 3]])> = chosen
            .iter()
            .map(|&j| (mesh.part_names[j].as_str(), per_part[j].as_slice()))
            .filter(|(_, t)| !t.is_empty())
            .collect();
        let tris = union_of(&shells).map_err(|e| NodeError::new(format!("mesh-export: {e}")))?;
        let s = shell(&tris);
        let what = shell_problems(&s);
        if !what.is_empty() {
            problems.push(format!("the union of the parts: {}", what.join("; ")));
            if require {
                return Err(NodeError::new(format!(
                    "mesh-export: the union is not a closed, outward-wound shell: {} (closed = \"report\" writes it anyway)",
                    problems.join("; ")
                )));
            }
        }
        union_json = Some(json!({
            "parts": names,
            "triangles": s.triangles,
            "bodies": bodies(&tris),
            "closed": s.closed() && s.volume > 0.0,
            "open_edges": s.open,
            "over_shared_edges": s.over_shared,
            "misoriented_edges": s.misoriented,
            "volume_mm3": r3(s.volume),
            "parts_volume_mm3": r3(parts_volume),
        }));
        tris
    } else {
        chosen.iter().flat_map(|&j| per_part[j].iter().copied()).collect()
    };
    let count = facets.len();
    if count == 0 {
        return Err(NodeError::new("mesh-export: no triangles to write"));
    }
    if count > u32::MAX as usize {
        return Err(NodeError::new(format!(
            "mesh-export: {count} triangles, more than a binary STL holds"
        )));
    }
    let what = if union { "mm, union" } else { "mm" };
    let mut header = format!("stylfab mesh-export, {what}: {}", names.join(" ")).into_bytes();
    header.truncate(80);
    header.resize(80, b' ');
    let mut bytes = Vec::with_capacity(84 + 50 * count);
    bytes.extend_from_slice(&header);
    bytes.extend_from_slice(&(count as u32).to_le_bytes());
    for t in &facets {
        for x in normal(t).iter().chain(t.iter().flatten()) {
            bytes.extend_from_slice(&x.to_le_bytes());
        }
        bytes.extend_from_slice(&0u16.to_le_bytes());
    }
    let (lo, hi) = bounds(&facets);
    let size: Vec<f64> = (0..3).map(|a| r3(f64::from(hi[a] - lo[a]))).collect();
    let mut report = json!({
        "unit": unit,
        "mm_per_unit": k,
        "scale": format!("1:{}", r3(1.0 / scale)),
        "triangles": count,
        "size_mm": size,
        "closed": problems.is_empty(),
        "problems": problems,
        "parts": parts_json,
    });
    if let Some(u) = union_json {
        report["solid"] = json!("union");
        report["union"] = u;
    }
    Ok(Outputs::from([
        (
            "stl",
            Value::Document(Document {
                extension: "stl".into(),
                bytes,
            }),
        ),
        ("report", Value::Data(report)),
    ]))
}

/// What is wrong with a shell, in words (empty: a closed, outward-wound shell).
fn shell_problems(s: &Shell) -> Vec<String> {
    let mut what = Vec::new();
    if s.triangles == 0 {
        what.push("it has no triangles".to_string());
    }
    if s.open > 0 {
        what.push(format!("{} open edges (used by one triangle)", s.open));
    }
    if s.over_shared > 0 {
        what.push(format!(
            "{} edges shared by more than two triangles",
            s.over_shared
        ));
    }
    if s.misoriented > 0 {
        what.push(format!(
            "{} edges walked the same way by both triangles (flipped neighbours)",
            s.misoriented
        ));
    }
    if s.closed() && s.triangles > 0 && s.volume <= 0.0 {
        what.push("its triangles face inward (negative volume)".to_string());
    }
    what
}

/// The bounding box of the triangles' corners (infinite and empty when there are none).
fn bounds(tris: &[[[f32; 3]; 3]]) -> ([f32; 3], [f32; 3]) {
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for c in tris.iter().flatten() {
        for a in 0..3 {
            lo[a] = lo[a].min(c[a]);
            hi[a] = hi[a].max(c[a]);
        }
    }
    (lo, hi)
}

/// A corner's key for welding by exact position (+0.0 and -0.0 are one point).
fn weld_key(p: [f32; 3]) -> [u32; 3] {
    p.map(|x| if x == 0.0 { 0 } else { x.to_bits() })
}

/// The union of closed, outward-wound shells (triangles in mm) by Manifold's exact boolean,
/// one part (and each of its connected pieces) after another in the given order, as triangles in a canonical order: each
/// triangle from its least corner (its winding kept), the triangles sorted. Manifold numbers
/// meshes from a process-wide counter and orders its output by it; the canonical order
/// makes the bytes depend only on the geometry.
fn union_of(shells: &[(&str, &[[[f32; 3]; 3]])]) -> Result<Vec<[[f32; 3]; 3]>, String> {
    let mut solid: Option<Manifold> = None;
    for &(name, tris) in shells {
        let mut id: HashMap<[u32; 3], u64> = HashMap::new();
        let mut mesh = MeshGL64 {
            num_prop: 3,
            ..MeshGL64::default()
        };
        for t in tris {
            for &c in t {
                let next = id.len() as u64;
                let v = *id.entry(weld_key(c)).or_insert_with(|| {
                    mesh.vert_properties.extend(c.map(f64::from));
                    next
                });
                mesh.tri_verts.push(v);
            }
        }
        let part = Manifold::from_mesh_gl64(&mesh);
        if part.status() != ManifoldError::NoError {
            return Err(format!(
                "the mesh boolean refused part {name:?} ({:?})",
                part.status()
            ));
        }
        // a part's own pieces too: Manifold takes one operand's pieces as apart, so two
        // boxes of one part that touch (the CRT's screen) would stay two bodies
        for piece in part.decompose() {
            solid = Some(match solid {
                None => piece,
                Some(s) => {
                    let u = s.boolean_with_engine(&piece, OpType::Add, BooleanEngine::Exact);
                    if u.status() != ManifoldError::NoError {
                        return Err(format!("the union failed at part {name:?} ({:?})", u.status()));
                    }
                    u
                }
            });
        }
    }
    let Some(solid) = solid else {
        return Ok(Vec::new());
    };
    let out = solid.get_mesh_gl64(-1);
    let stride = out.num_prop as usize;
    // f64 to f32, -0.0 as 0.0
    let corner = |v: u64| -> [f32; 3] {
        let at = v as usize * stride;
        [0, 1, 2].map(|a| out.vert_properties[at + a] as f32 + 0.0)
    };
    let less = |p: &[f32; 3], q: &[f32; 3]| {
        p[0].total_cmp(&q[0])
            .then(p[1].total_cmp(&q[1]))
            .then(p[2].total_cmp(&q[2]))
    };
    let mut tris: Vec<[[f32; 3]; 3]> = out
        .tri_verts
        .chunks_exact(3)
        .map(|t| {
            let c = [corner(t[0]), corner(t[1]), corner(t[2])];
            let first = (0..3).min_by(|&i, &j| less(&c[i], &c[j])).unwrap_or(0);
            [c[first], c[(first + 1) % 3], c[(first + 2) % 3]]
        })
        .collect();
    tris.sort_by(|a, b| {
        less(&a[0], &b[0])
            .then(less(&a[1], &b[1]))
            .then(less(&a[2], &b[2]))
    });
    Ok(tris)
}

/// How many bodies the triangles make: pieces joined where triangles share an edge (as a
/// slicer, trimesh and admesh count them; pieces that touch at a point are apart).
fn bodies(tris: &[[[f32; 3]; 3]]) -> usize {
    fn root(parent: &mut [usize], mut v: usize) -> usize {
        while parent[v] != v {
            parent[v] = parent[parent[v]];
            v = parent[v];
        }
        v
    }
    let mut id: HashMap<[u32; 3], u32> = HashMap::new();
    // per undirected edge, the first triangle on it
    let mut first: HashMap<(u32, u32), usize> = HashMap::new();
    let mut parent: Vec<usize> = (0..tris.len()).collect();
    for (i, t) in tris.iter().enumerate() {
        let v = t.map(|c| {
            let next = id.len() as u32;
            *id.entry(weld_key(c)).or_insert(next)
        });
        for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
            let j = *first.entry((a.min(b), a.max(b))).or_insert(i);
            let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
            parent[ri.max(rj)] = ri.min(rj);
        }
    }
    (0..tris.len()).filter(|&i| parent[i] == i).count()
}

/// Rounded to 0.001 (mm, mm³), so reports do not show float noise.
fn r3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinds::layout::tests::boxes_in_parts;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn export(mesh: &Mesh, set: &[(&str, ParamValue)]) -> Result<(Vec<u8>, serde_json::Value), NodeError> {
        let mut p = KIND.default_params();
        for (k, v) in set {
            p.insert(k.to_string(), v.clone());
        }
        let inputs = Inputs::new(BTreeMap::from([("mesh", Arc::new(Value::Mesh(mesh.clone())))]));
        let mut out = (KIND.run)(&inputs, &Params::new(p), &Context::default())?;
        let Some(Value::Document(d)) = out.remove("stl") else {
            panic!("no stl")
        };
        let Some(Value::Data(r)) = out.remove("report") else {
            panic!("no report")
        };
        assert_eq!(d.extension, "stl");
        Ok((d.bytes, r))
    }

    /// A binary STL read back independently: (normal, corners) per facet.
    fn read_stl(b: &[u8]) -> Vec<([f32; 3], [[f32; 3]; 3])> {
        assert!(b.len() >= 84 && !b.starts_with(b"solid"), "a binary STL header");
        let n = u32::from_le_bytes(b[80..84].try_into().unwrap()) as usize;
        assert_eq!(b.len(), 84 + 50 * n, "50 bytes a facet");
        let f = |at: usize| f32::from_le_bytes(b[at..at + 4].try_into().unwrap());
        (0..n)
            .map(|i| {
                let o = 84 + 50 * i;
                assert_eq!(&b[o + 48..o + 50], &[0, 0]);
                let v = |k: usize| [f(o + 12 * k), f(o + 12 * k + 4), f(o + 12 * k + 8)];
                (v(0), [v(1), v(2), v(3)])
            })
            .collect()
    }

    fn two_boxes() -> Mesh {
        boxes_in_parts(
            &[
                (0, [0.0, 0.0, 0.0], [4.0, 3.0, 2.0]),
                (1, [4.0, 0.0, 0.0], [5.0, 1.0, 7.5]),
            ],
            &["base", "post"],
        )
    }

    #[test]
    fn boxes_come_out_closed_outward_and_at_size_in_mm() {
        let (bytes, r) = export(&two_boxes(), &[("unit", ParamValue::Choice("cm".into()))]).unwrap();
        let facets = read_stl(&bytes);
        assert_eq!(facets.len(), 24);
        // size: 5 x 3 x 7.5 cm is 50 x 30 x 75 mm, to 0.01 mm
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for (_, t) in &facets {
            for c in t {
                for a in 0..3 {
                    lo[a] = lo[a].min(c[a]);
                    hi[a] = hi[a].max(c[a]);
                }
            }
        }
        for (a, want) in [50.0, 30.0, 75.0].into_iter().enumerate() {
            assert!((hi[a] - lo[a] - want).abs() < 0.01, "axis {a}: {}", hi[a] - lo[a]);
        }
        assert_eq!(r["size_mm"], json!([50.0, 30.0, 75.0]));
        // each facet's normal is unit and points away from its box's centre
        for (i, (n, t)) in facets.iter().enumerate() {
            let centre = if i < 12 {
                [20.0, 15.0, 10.0]
            } else {
                [45.0, 5.0, 37.5]
            };
            let c = [0, 1, 2].map(|a| (t[0][a] + t[1][a] + t[2][a]) / 3.0 - centre[a]);
            assert!((n[0] * n[0] + n[1] * n[1] + n[2] * n[2] - 1.0).abs() < 1e-6);
            assert!(n[0] * c[0] + n[1] * c[1] + n[2] * c[2] > 0.0, "facet {i}");
        }
        // the report: both shells closed, the volumes in mm³
        assert_eq!(r["closed"], json!(true));
        assert_eq!(r["parts"][0]["volume_mm3"], json!(40.0 * 30.0 * 20.0));
        assert_eq!(r["parts"][1]["volume_mm3"], json!(10.0 * 10.0 * 75.0));
        assert_eq!(r["parts"][1]["open_edges"], json!(0));
        // one part alone, and the same bytes again
        let (post, r) = export(&two_boxes(), &[("parts", ParamValue::Names(vec!["post".into()]))]).unwrap();
        assert_eq!(read_stl(&post).len(), 12);
        assert_eq!(r["size_mm"], json!([1.0, 1.0, 7.5]));
        assert_eq!(
            export(&two_boxes(), &[]).unwrap().0,
            export(&two_boxes(), &[]).unwrap().0
        );
    }

    #[test]
    fn scale_prints_a_model_in_proportion() {
        // 5 x 3 x 7.5 cm at 1:2.5: 20 x 12 x 30 mm
        let (bytes, r) = export(
            &two_boxes(),
            &[
                ("unit", ParamValue::Choice("cm".into())),
                ("scale", ParamValue::Float(0.4)),
            ],
        )
        .unwrap();
        assert_eq!(r["size_mm"], json!([20.0, 12.0, 30.0]));
        assert_eq!(r["scale"], json!("1:2.5"));
        let facets = read_stl(&bytes);
        let top = facets
            .iter()
            .flat_map(|f| f.1)
            .map(|c| c[2])
            .fold(f32::MIN, f32::max);
        assert!((top - 30.0).abs() < 0.01, "{top}");
        assert_eq!(r["parts"][1]["volume_mm3"], json!(4.0 * 4.0 * 30.0));
    }

    #[test]
    fn open_flipped_and_inward_shells_are_refused_with_the_part_named() {
        let mut open = two_boxes();
        open.triangles.remove(13);
        open.triangle_parts.remove(13);
        let e = export(&open, &[]).unwrap_err().to_string();
        assert!(e.contains("\"post\"") && e.contains("3 open edges"), "{e}");
        assert!(!e.contains("\"base\""), "{e}");
        // written anyway when asked, and reported
        let (bytes, r) = export(&open, &[("closed", ParamValue::Choice("report".into()))]).unwrap();
        assert_eq!(read_stl(&bytes).len(), 23);
        assert_eq!(r["parts"][1]["closed"], json!(false));
        assert_eq!(r["parts"][1]["open_edges"], json!(3));
        // one triangle flipped: its three edges are walked the same way twice
        let mut flipped = two_boxes();
        flipped.triangles[2].swap(0, 1);
        let e = export(&flipped, &[]).unwrap_err().to_string();
        assert!(
            e.contains("\"base\"") && e.contains("3 edges walked the same way"),
            "{e}"
        );
        // every triangle flipped: closed but inward
        let mut inward = two_boxes();
        for t in inward.triangles.iter_mut().take(12) {
            t.swap(0, 1);
        }
        let e = export(&inward, &[]).unwrap_err().to_string();
        assert!(e.contains("\"base\"") && e.contains("face inward"), "{e}");
        let e = export(&two_boxes(), &[("parts", ParamValue::Names(vec!["lid".into()]))])
            .unwrap_err()
            .to_string();
        assert!(e.contains("\"lid\"") && e.contains("base, post"), "{e}");
    }

    /// A seat and a back standing on it flush with its back and sides, as the study's
    /// flat-back chair is modelled: the seat's top back edge and the back's bottom back edge
    /// are one edge with four triangles on it.
    fn chair() -> Mesh {
        boxes_in_parts(
            &[
                (0, [0.0, 0.0, 0.0], [4.0, 1.0, 4.0]),
                (1, [0.0, 1.0, 3.0], [4.0, 5.0, 4.0]),
            ],
            &["seat", "back"],
        )
    }

    fn union() -> (&'static str, ParamValue) {
        ("solid", ParamValue::Choice("union".into()))
    }

    fn facets_of(bytes: &[u8]) -> Vec<[[f32; 3]; 3]> {
        read_stl(bytes).into_iter().map(|f| f.1).collect()
    }

    #[test]
    fn parts_that_share_an_edge_are_unioned_into_one_closed_solid() {
        let cm = ("unit", ParamValue::Choice("cm".into()));
        // as parts: each shell closed, but the written file has the seat-back edge on four
        // triangles (one edge: the seat's and the back's top and back faces meet on it)
        let (bytes, r) = export(&chair(), std::slice::from_ref(&cm)).unwrap();
        let parts = shell(&facets_of(&bytes));
        assert_eq!(parts.over_shared, 1, "{parts:?}");
        assert!(r.get("union").is_none() && r["closed"] == json!(true));
        // unioned: one closed, outward shell of the same volume and size
        let (bytes, r) = export(&chair(), &[cm.clone(), union()]).unwrap();
        let facets = facets_of(&bytes);
        let s = shell(&facets);
        assert!(s.closed() && s.over_shared == 0, "{s:?}");
        assert!((s.volume - 32_000.0).abs() < 1e-3, "{s:?}");
        assert_eq!(bodies(&facets), 1);
        assert_eq!(r["solid"], json!("union"));
        assert_eq!(r["union"]["bodies"], json!(1));
        assert_eq!(r["union"]["over_shared_edges"], json!(0));
        assert_eq!(r["union"]["volume_mm3"], json!(32_000.0));
        assert_eq!(r["union"]["parts_volume_mm3"], json!(32_000.0));
        assert_eq!(r["union"]["parts"], json!(["seat", "back"]));
        assert_eq!(r["size_mm"], json!([40.0, 50.0, 40.0]));
        // the per-part report is the same as without the union
        assert_eq!(r["parts"][1]["volume_mm3"], json!(16_000.0));
        // each facet's normal is unit and the facets wind outward (the volume above)
        for (n, t) in read_stl(&bytes) {
            assert!(
                (n[0] * n[0] + n[1] * n[1] + n[2] * n[2] - 1.0).abs() < 1e-6,
                "{t:?}"
            );
        }
        assert!(bytes[..80].starts_with(b"stylfab mesh-export, mm, union: seat back"));
    }

    #[test]
    fn overlapping_parts_count_once_and_a_part_s_touching_pieces_merge() {
        // two cubes of 2 cm overlapping by a 1 cm cube, and a part of two boxes that touch
        // face to face (as the CRT's screen): one body each, the overlap counted once
        let mesh = boxes_in_parts(
            &[
                (0, [0.0, 0.0, 0.0], [2.0, 2.0, 2.0]),
                (1, [1.0, 1.0, 1.0], [3.0, 3.0, 3.0]),
                (2, [3.0, 0.0, 0.0], [4.0, 1.0, 1.0]),
                (2, [4.0, 0.25, 0.25], [5.0, 0.75, 0.75]),
            ],
            &["a", "b", "c"],
        );
        let cm = ("unit", ParamValue::Choice("cm".into()));
        let (bytes, r) = export(&mesh, &[cm.clone(), union()]).unwrap();
        let facets = facets_of(&bytes);
        let s = shell(&facets);
        assert!(s.closed(), "{s:?}");
        assert!((s.volume - 16_250.0).abs() < 1e-3, "{s:?}");
        assert_eq!(r["union"]["parts_volume_mm3"], json!(17_250.0));
        assert_eq!(r["union"]["volume_mm3"], json!(16_250.0));
        // c touches b only at a corner: apart from a and b, but its two pieces are one
        assert_eq!(bodies(&facets), 2);
        assert_eq!(r["union"]["bodies"], json!(2));
    }

    #[test]
    fn the_union_s_bytes_depend_only_on_the_mesh() {
        // Manifold numbers meshes from one process-wide counter: exports on several threads
        // at once, and again after, give the same bytes
        let once = export(&chair(), &[union()]).unwrap().0;
        let again: Vec<Vec<u8>> = std::thread::scope(|s| {
            let runs: Vec<_> = (0..4)
                .map(|_| s.spawn(|| export(&chair(), &[union()]).unwrap().0))
                .collect();
            runs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        for b in again {
            assert!(b == once);
        }
        // the triangles come in their canonical order: each from its least corner, sorted
        let facets = facets_of(&once);
        let flat = |t: &[[f32; 3]; 3]| -> Vec<f32> { t.iter().flatten().copied().collect() };
        assert!(facets.windows(2).all(|w| flat(&w[0]) <= flat(&w[1])));
        assert!(facets.iter().all(|t| t[0] <= t[1] && t[0] <= t[2]));
    }

    #[test]
    fn a_union_needs_closed_parts_and_names_what_is_not() {
        let mut open = chair();
        open.triangles.remove(13);
        open.triangle_parts.remove(13);
        let e = export(&open, &[union()]).unwrap_err().to_string();
        assert!(e.contains("\"back\"") && e.contains("3 open edges"), "{e}");
        let e = export(&open, &[union(), ("closed", ParamValue::Choice("report".into()))])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("solid = \"union\" needs") && e.contains("solid = \"parts\""),
            "{e}"
        );
        // two boxes that meet only along an edge cannot be one manifold solid
        let edge = boxes_in_parts(
            &[
                (0, [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
                (1, [1.0, 1.0, 0.0], [2.0, 2.0, 1.0]),
            ],
            &["a", "b"],
        );
        let e = export(&edge, &[union()]).unwrap_err().to_string();
        assert!(
            e.contains("the union is not a closed") && e.contains("more than two"),
            "{e}"
        );
    }

    /// Debian's admesh, an independent reader, finds the exported demo-like shells closed
    /// with nothing to fix (skipped where admesh is not installed).
    #[test]
    fn admesh_finds_nothing_to_fix() {
        if std::process::Command::new("admesh")
            .arg("--help")
            .output()
            .is_err()
        {
            eprintln!("skipped: admesh is not installed (apt-get install admesh)");
            return;
        }
        let path = std::env::temp_dir().join(format!("stylfab-mesh-export-{}.stl", std::process::id()));
        let (bytes, _) = export(&two_boxes(), &[("unit", ParamValue::Choice("cm".into()))]).unwrap();
        std::fs::write(&path, bytes).unwrap();
        let out = std::process::Command::new("admesh").arg(&path).output().unwrap();
        let _ = std::fs::remove_file(&path);
        let text = String::from_utf8_lossy(&out.stdout);
        // "Name   :  value" anywhere on a line (admesh prints two columns)
        let field = |name: &str| -> f64 {
            let at = text
                .find(name)
                .unwrap_or_else(|| panic!("admesh printed no {name:?}:\n{text}"));
            let rest = &text[at + name.len()..];
            let v = rest.split(':').nth(1).unwrap().split_whitespace().next().unwrap();
            v.parse().unwrap_or_else(|_| panic!("{name}: {v}"))
        };
        assert!(
            text.contains("Max X =  50.000000") && text.contains("Max Z =  75.000000"),
            "{text}"
        );
        assert_eq!(field("Number of facets"), 24.0, "{text}");
        assert_eq!(field("Number of parts"), 2.0, "{text}");
        assert_eq!(field("Degenerate facets"), 0.0, "{text}");
        assert_eq!(field("Edges fixed"), 0.0, "{text}");
        assert_eq!(field("Facets reversed"), 0.0, "{text}");
        assert_eq!(field("Backwards edges"), 0.0, "{text}");
        assert!((field("Volume") - (24_000.0 + 7_500.0)).abs() < 0.1, "{text}");
    }
}

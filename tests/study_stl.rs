//! The User Study 3 references as a participant holds them: `recipes/study-3.toml`'s 24
//! `mesh-export` nodes (and the meshes they read) run alone through `stylfab run`, every STL
//! read back by our own edge count, by trimesh (watertight, winding-consistent, positive
//! volume, no edge on more than two faces, one body) and by admesh (nothing to fix, one
//! part). The same nodes with `solid = "parts"` show what the union removes: the chair's
//! flat back and the faucets' handles share edges with their neighbours (four faces on
//! them), which every check here must see. trimesh and admesh are skipped with a message
//! where missing (`.ci/run` installs them).

mod common;

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// The recipe's mesh-export nodes, each with the load-mesh node it reads, as a recipe of
/// their own in `dir` (paths made absolute); `solid` set on every export where given.
/// Returns the recipe's path and the export nodes' names.
fn exports_alone(dir: &Path, solid: Option<&str>) -> (PathBuf, Vec<String>) {
    let recipes = common::repo().join("recipes");
    let text = std::fs::read_to_string(recipes.join("study-3.toml")).unwrap();
    let recipe: toml::Table = toml::from_str(&text).unwrap();
    let nodes = recipe["nodes"].as_table().unwrap();
    let mut keep = toml::Table::new();
    let mut exports = Vec::new();
    for (name, node) in nodes {
        let node = node.as_table().unwrap();
        if node["kind"].as_str() != Some("mesh-export") {
            continue;
        }
        let mut export = node.clone();
        if let Some(s) = solid {
            export.insert("solid".into(), s.into());
        }
        keep.insert(name.clone(), export.into());
        let mesh = node["mesh"].as_str().unwrap();
        let mut load = nodes[mesh].as_table().unwrap().clone();
        assert_eq!(load["kind"].as_str(), Some("load-mesh"), "{mesh}");
        let path = recipes.join(load["path"].as_str().unwrap());
        load.insert("path".into(), path.to_str().unwrap().into());
        keep.insert(mesh.to_string(), load.into());
        exports.push(name.clone());
    }
    let mut out = toml::Table::new();
    out.insert("nodes".into(), keep.into());
    let path = dir.join("exports.toml");
    std::fs::write(&path, toml::to_string(&out).unwrap()).unwrap();
    (path, exports)
}

/// Runs the exports alone (with `solid` where given) into `dir/out`: per export node, its
/// STL's path and its report.
fn export_all(dir: &Path, solid: Option<&str>) -> BTreeMap<String, (PathBuf, Value)> {
    let (recipe, names) = exports_alone(dir, solid);
    assert_eq!(names.len(), 24, "the study's 24 reference STLs");
    let out = dir.join("out");
    let o = common::stylfab(
        &dir.join("cache"),
        &["run", recipe.to_str().unwrap(), "--out", out.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", common::output_text(&o));
    names
        .into_iter()
        .map(|n| {
            let stl = out.join(format!("{n}.stl"));
            let report = common::read_json(&out.join(format!("{n}.report.json")));
            (n, (stl, report))
        })
        .collect()
}

/// A binary STL's triangles.
fn read_stl(path: &Path) -> Vec<[[f32; 3]; 3]> {
    let b = std::fs::read(path).unwrap();
    let n = u32::from_le_bytes(b[80..84].try_into().unwrap()) as usize;
    assert_eq!(b.len(), 84 + 50 * n, "{}", path.display());
    let f = |at: usize| f32::from_le_bytes(b[at..at + 4].try_into().unwrap());
    (0..n)
        .map(|i| {
            let o = 84 + 50 * i + 12;
            [0, 1, 2].map(|k| [0, 1, 2].map(|a| f(o + 12 * k + 4 * a)))
        })
        .collect()
}

/// Our own count, independent of mesh-export's: corners welded by exact position, per
/// undirected edge the triangles on it. Returns (edges on one triangle, edges on more than
/// two, edges on exactly four).
fn edge_counts(tris: &[[[f32; 3]; 3]]) -> (usize, usize, usize) {
    let mut id: HashMap<[u32; 3], usize> = HashMap::new();
    let mut edges: HashMap<(usize, usize), usize> = HashMap::new();
    for t in tris {
        let v = t.map(|c| {
            let next = id.len();
            *id.entry(c.map(|x| (x + 0.0).to_bits())).or_insert(next)
        });
        for (a, b) in [(v[0], v[1]), (v[1], v[2]), (v[2], v[0])] {
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let count = |f: &dyn Fn(usize) -> bool| edges.values().filter(|&&c| f(c)).count();
    (count(&|c| c == 1), count(&|c| c > 2), count(&|c| c == 4))
}

/// The five references whose parts share edges (measured: trimesh finds 11-16 edges with
/// four faces on each, issue 31).
const SHARED_EDGES: [(&str, usize); 5] = [
    ("chair--flat-back", 11),
    ("chair--flat-back-with-cushion", 11),
    ("faucet--one-lever", 16),
    ("faucet--two-levers", 16),
    ("faucet--two-round-handles", 16),
];

/// A Python that imports trimesh: `python3`, else Debian's (where `python3-trimesh` goes).
fn trimesh_python() -> Option<&'static str> {
    ["python3", "/usr/bin/python3"].into_iter().find(|py| {
        Command::new(py)
            .args(["-c", "import trimesh"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

/// What trimesh finds in each STL, one JSON object per file.
fn trimesh_measures(py: &str, files: &[&Path]) -> Vec<Value> {
    const SCRIPT: &str = r#"
import json, sys
import numpy as np
import trimesh
for path in sys.argv[1:]:
    m = trimesh.load(path, process=True)
    _, faces_per_edge = np.unique(m.edges_sorted, axis=0, return_counts=True)
    print(json.dumps({
        "watertight": bool(m.is_watertight),
        "winding_consistent": bool(m.is_winding_consistent),
        "volume": float(m.volume),
        "max_faces_per_edge": int(faces_per_edge.max()),
        "four_face_edges": int((faces_per_edge == 4).sum()),
        "bodies": len(m.split(only_watertight=False)),
    }))
"#;
    let o = Command::new(py)
        .args(["-c", SCRIPT])
        .args(files)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", common::output_text(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let rows: Vec<Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(rows.len(), files.len(), "{text}");
    rows
}

/// admesh's numbers for one STL ("Name   :  value", two columns a line).
fn admesh_fields(path: &Path) -> HashMap<&'static str, f64> {
    let out = Command::new("admesh").arg(path).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let field = |name: &str| -> f64 {
        let at = text
            .find(name)
            .unwrap_or_else(|| panic!("admesh printed no {name:?}:\n{text}"));
        let rest = &text[at + name.len()..];
        let v = rest.split(':').nth(1).unwrap().split_whitespace().next().unwrap();
        v.parse().unwrap_or_else(|_| panic!("{name}: {v}"))
    };
    [
        "Number of parts",
        "Degenerate facets",
        "Edges fixed",
        "Facets removed",
        "Facets added",
        "Facets reversed",
        "Backwards edges",
        "Normals fixed",
        "Total disconnected facets",
        "Volume",
    ]
    .into_iter()
    .map(|n| (n, field(n)))
    .collect()
}

fn have_admesh() -> bool {
    Command::new("admesh").arg("--help").output().is_ok()
}

#[test]
fn the_study_references_are_each_one_closed_manifold_solid() {
    let dir = tempfile::tempdir().unwrap();
    let stls = export_all(dir.path(), None);
    // our own count and the node's report: closed, no edge on more than two triangles, one body
    for (name, (stl, report)) in &stls {
        assert_eq!(report["solid"], "union", "{name}: the recipe unions its parts");
        let tris = read_stl(stl);
        assert_eq!(
            edge_counts(&tris),
            (0, 0, 0),
            "{name}: open / over-shared / four-face edges"
        );
        let u = &report["union"];
        assert_eq!(u["closed"], true, "{name}: {u}");
        assert_eq!(u["bodies"], 1, "{name}: {u}");
        let (vol, parts) = (
            u["volume_mm3"].as_f64().unwrap(),
            u["parts_volume_mm3"].as_f64().unwrap(),
        );
        // overlaps count once: never more than the parts' sum, and never much less here
        assert!(
            vol > 0.0 && vol <= parts + 1e-3 && vol > 0.9 * parts,
            "{name}: {vol} of {parts}"
        );
    }
    let files: Vec<&Path> = stls.values().map(|(p, _)| p.as_path()).collect();
    match trimesh_python() {
        None => eprintln!("skipped the trimesh checks: trimesh is not installed (pip install trimesh)"),
        Some(py) => {
            for ((name, (_, report)), m) in stls.iter().zip(trimesh_measures(py, &files)) {
                assert_eq!(m["watertight"], true, "{name}: {m}");
                assert_eq!(m["winding_consistent"], true, "{name}: {m}");
                assert_eq!(m["max_faces_per_edge"], 2, "{name}: {m}");
                assert_eq!(m["bodies"], 1, "{name}: {m}");
                let vol = m["volume"].as_f64().unwrap();
                let ours = report["union"]["volume_mm3"].as_f64().unwrap();
                assert!(
                    vol > 0.0 && (vol - ours).abs() < 1e-4 * ours,
                    "{name}: {vol} vs {ours}"
                );
            }
        }
    }
    if !have_admesh() {
        eprintln!("skipped the admesh checks: admesh is not installed (apt-get install admesh)");
        return;
    }
    for (name, (stl, _)) in &stls {
        let f = admesh_fields(stl);
        assert_eq!(f["Number of parts"], 1.0, "{name}: {f:?}");
        for fix in [
            "Degenerate facets",
            "Edges fixed",
            "Facets removed",
            "Facets added",
            "Facets reversed",
            "Backwards edges",
            "Normals fixed",
            "Total disconnected facets",
        ] {
            assert_eq!(f[fix], 0.0, "{name}: {fix}: {f:?}");
        }
        assert!(f["Volume"] > 0.0, "{name}: {f:?}");
    }
}

/// Without the union the checks above fail where the parts share edges, so they can fail.
#[test]
fn without_the_union_five_references_have_edges_on_four_faces() {
    let dir = tempfile::tempdir().unwrap();
    let stls = export_all(dir.path(), Some("parts"));
    let shared: BTreeMap<&str, usize> = SHARED_EDGES.into_iter().collect();
    for (name, (stl, report)) in &stls {
        assert!(report.get("union").is_none(), "{name}");
        let (open, over, four) = edge_counts(&read_stl(stl));
        assert_eq!(open, 0, "{name}");
        let want = shared.get(name.as_str()).copied().unwrap_or(0);
        assert_eq!(
            (over, four),
            (want, want),
            "{name}: edges on more than two / four triangles"
        );
    }
    let Some(py) = trimesh_python() else {
        eprintln!("skipped the trimesh checks: trimesh is not installed (pip install trimesh)");
        return;
    };
    let files: Vec<&Path> = stls.values().map(|(p, _)| p.as_path()).collect();
    for (name, m) in stls.keys().zip(trimesh_measures(py, &files)) {
        let want = shared.get(name.as_str()).copied().unwrap_or(0);
        assert_eq!(m["four_face_edges"], want, "{name}: {m}");
        assert_eq!(m["watertight"], want == 0, "{name}: {m}");
        // every part its own body
        assert!(m["bodies"].as_u64().unwrap() > 1, "{name}: {m}");
    }
}

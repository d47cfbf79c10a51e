//! The demo objects (`nodes/examples/demo_objects.rs`): the committed `recipes/objects/*.obj`
//! are exactly what the generator writes now, every part is a closed outward-wound surface,
//! and load-mesh + parts (run through the node registry) find the expected part graphs.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;
use std::sync::Arc;

#[path = "../nodes/examples/demo_objects.rs"]
#[allow(dead_code)]
mod demo_objects;

use stylfab_nodes::api::{Context, FileInput, Inputs, Mesh, ParamValue, Params, Value};

fn run(
    kind: &str,
    inputs: &[(&'static str, Arc<Value>)],
    set: &[(&str, ParamValue)],
) -> BTreeMap<&'static str, Value> {
    let k = stylfab_nodes::find(kind).unwrap_or_else(|| panic!("no node kind {kind}"));
    let mut values = k.default_params();
    for (name, v) in set {
        values.insert(name.to_string(), v.clone());
    }
    let ins = Inputs::new(inputs.iter().cloned().collect());
    (k.run)(&ins, &Params::new(values), &Context::default()).unwrap_or_else(|e| panic!("{kind}: {e}"))
}

/// load-mesh on OBJ text (with `split` parts), then parts: the mesh and the graph's edges.
fn load_and_graph(name: &str, text: &str, split: &[&str]) -> (Mesh, BTreeSet<(String, String)>) {
    let bytes = text.as_bytes().to_vec();
    let file = FileInput {
        path: name.to_string(),
        hash: blake3::hash(&bytes).to_hex().to_string(),
        bytes: Arc::new(bytes),
    };
    let mut set = vec![("path", ParamValue::File(file))];
    if !split.is_empty() {
        set.push((
            "split",
            ParamValue::Names(split.iter().map(|s| s.to_string()).collect()),
        ));
    }
    let mut out = run("load-mesh", &[], &set);
    let mesh = Arc::new(out.remove("mesh").unwrap());
    let graph = run("parts", &[("mesh", mesh.clone())], &[]);
    let Some(Value::Data(g)) = graph.get("graph") else {
        panic!("parts gave no graph")
    };
    let edges = g["edges"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let p = e["parts"].as_array().unwrap();
            let (a, b) = (p[0].as_str().unwrap(), p[1].as_str().unwrap());
            (a.min(b).to_string(), a.max(b).to_string())
        })
        .collect();
    let Value::Mesh(mesh) = Arc::try_unwrap(mesh).unwrap() else {
        panic!("load-mesh gave no mesh")
    };
    (mesh, edges)
}

fn pairs(list: &[(&str, &str)]) -> BTreeSet<(String, String)> {
    list.iter()
        .map(|&(a, b)| (a.min(b).to_string(), a.max(b).to_string()))
        .collect()
}

/// Per part: every edge (between welded vertex positions) is used once in each direction, so
/// the surface is closed and consistently wound; and its signed volume is positive (outward).
fn check_closed(mesh: &Mesh) {
    for (p, name) in mesh.part_names.iter().enumerate() {
        let mut weld: HashMap<[u32; 3], usize> = HashMap::new();
        let mut id = |v: u32| {
            let key = mesh.vertices[v as usize].map(f32::to_bits);
            let n = weld.len();
            *weld.entry(key).or_insert(n)
        };
        let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
        let mut volume = 0.0f64;
        for (t, _) in mesh
            .triangles
            .iter()
            .zip(&mesh.triangle_parts)
            .filter(|(_, &q)| q as usize == p)
        {
            let ids = t.map(&mut id);
            for k in 0..3 {
                *directed.entry((ids[k], ids[(k + 1) % 3])).or_insert(0) += 1;
            }
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize].map(f64::from));
            volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0;
        }
        for (&(a, b), &n) in &directed {
            assert_eq!(n, 1, "part {name}: edge {a}-{b} used {n} times in one direction");
            assert_eq!(
                directed.get(&(b, a)),
                Some(&1),
                "part {name}: edge {a}-{b} has no opposite (a hole or a flipped triangle)"
            );
        }
        assert!(volume > 0.0, "part {name}: signed volume {volume} (inward wound)");
    }
}

#[test]
fn committed_objects_are_what_the_generator_writes() {
    let dir = tempfile::tempdir().unwrap();
    let names = demo_objects::write_all(dir.path()).unwrap();
    let committed_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("recipes/objects");
    let mut committed: Vec<String> = std::fs::read_dir(&committed_dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".obj"))
        .collect();
    committed.sort();
    let mut generated = names.clone();
    generated.sort();
    assert_eq!(
        committed, generated,
        "recipes/objects holds other .obj files than the generator writes"
    );
    let mut total = 0;
    for name in names {
        let fresh = std::fs::read(dir.path().join(&name)).unwrap();
        let old = std::fs::read(committed_dir.join(&name)).unwrap();
        total += old.len();
        assert!(
            fresh == old,
            "recipes/objects/{name} is stale: regenerate with \
             `cargo run -p stylfab-nodes --example demo_objects -- recipes/objects`"
        );
    }
    assert!(total < 1_500_000, "the committed objects take {total} bytes");
}

/// An object's file stem, the parts load-mesh splits, the part names and the graph's edges.
type Expected<'a> = (&'a str, &'a [&'a str], &'a [&'a str], &'a [(&'a str, &'a str)]);

#[test]
fn demo_objects_have_their_part_graphs() {
    let expected: &[Expected] = &[
        (
            "chair",
            &[],
            &["seat", "back", "leg-1", "leg-2", "leg-3", "leg-4"],
            &[
                ("seat", "back"),
                ("seat", "leg-1"),
                ("seat", "leg-2"),
                ("seat", "leg-3"),
                ("seat", "leg-4"),
            ],
        ),
        (
            "table",
            &["legs"],
            &["top", "legs-1", "legs-2", "legs-3", "legs-4"],
            &[
                ("top", "legs-1"),
                ("top", "legs-2"),
                ("top", "legs-3"),
                ("top", "legs-4"),
            ],
        ),
        ("mug", &[], &["body", "handle"], &[("body", "handle")]),
        (
            "headphones",
            &[],
            &[
                "headband",
                "yoke-left",
                "yoke-right",
                "earpiece-left",
                "earpiece-right",
            ],
            &[
                ("headband", "yoke-left"),
                ("headband", "yoke-right"),
                ("yoke-left", "earpiece-left"),
                ("yoke-right", "earpiece-right"),
            ],
        ),
        (
            "faucet",
            &[],
            &["base", "spout", "handle"],
            &[("base", "spout"), ("base", "handle")],
        ),
        (
            "desk-lamp",
            &[],
            &[
                "base",
                "joint-1",
                "lower-arm",
                "joint-2",
                "upper-arm",
                "joint-3",
                "shade",
            ],
            &[
                ("base", "joint-1"),
                ("joint-1", "lower-arm"),
                ("lower-arm", "joint-2"),
                ("joint-2", "upper-arm"),
                ("upper-arm", "joint-3"),
                ("joint-3", "shade"),
            ],
        ),
    ];
    let objects = demo_objects::objects();
    assert_eq!(
        objects.iter().map(|o| o.0).collect::<Vec<_>>(),
        expected.iter().map(|e| e.0).collect::<Vec<_>>()
    );
    for ((stem, parts), (_, split, names, edges)) in objects.iter().zip(expected) {
        let text = demo_objects::obj_text(stem, parts);
        let faces: usize = parts.iter().map(|p| p.triangle_count()).sum();
        assert!((300..=6000).contains(&faces), "{stem}: {faces} faces");
        let (mesh, found) = load_and_graph(stem, &text, split);
        assert_eq!(mesh.part_names, *names, "{stem}: part names");
        check_closed(&mesh);
        assert_eq!(found, pairs(edges), "{stem}: part graph");
    }
}

#[test]
fn earpieces_are_the_same_shape_turned() {
    let objects = demo_objects::objects();
    let (stem, parts) = objects.iter().find(|o| o.0 == "headphones").unwrap();
    let (mesh, _) = load_and_graph(stem, &demo_objects::obj_text(stem, parts), &[]);
    let points = |name: &str| -> Vec<[f32; 3]> {
        let p = mesh.part_names.iter().position(|n| n == name).unwrap() as u32;
        let used: BTreeSet<u32> = mesh
            .triangles
            .iter()
            .zip(&mesh.triangle_parts)
            .filter(|(_, &q)| q == p)
            .flat_map(|(t, _)| *t)
            .collect();
        used.into_iter().map(|v| mesh.vertices[v as usize]).collect()
    };
    let key = |v: &[f32; 3]| v.map(|x| (x * 1000.0).round() as i64);
    let right: BTreeSet<[i64; 3]> = points("earpiece-right").iter().map(key).collect();
    // turned 180 degrees about the vertical axis through the centre (the object is centred)
    let left: BTreeSet<[i64; 3]> = points("earpiece-left")
        .iter()
        .map(|v| key(&[-v[0], -v[1], v[2]]))
        .collect();
    assert!(right.len() > 100);
    assert_eq!(left, right);
}

#[test]
fn chess_set_is_the_benchmark_object() {
    let parts = demo_objects::chess_set();
    let faces: usize = parts.iter().map(|p| p.triangle_count()).sum();
    assert_eq!(parts.len(), 20);
    assert!((45_000..=55_000).contains(&faces), "{faces} faces");
    let (mesh, found) = load_and_graph("chess-set", &demo_objects::obj_text("chess-set", &parts), &[]);
    check_closed(&mesh);
    let star: Vec<(&str, &str)> = mesh.part_names[1..]
        .iter()
        .map(|n| ("board", n.as_str()))
        .collect();
    assert_eq!(found, pairs(&star));
}

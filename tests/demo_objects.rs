//! The demo objects (`nodes/examples/demo_objects/main.rs`): the committed `recipes/objects/*.obj`
//! are exactly what the generator writes now, every part is a closed outward-wound surface,
//! and load-mesh + parts (run through the node registry) find the expected part graphs; the
//! study objects' three variations each are closed, connected, of a real size, and differ in
//! the parts their headers name.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;
use std::sync::Arc;

#[path = "../nodes/examples/demo_objects/main.rs"]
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
        .chain(
            std::fs::read_dir(committed_dir.join(demo_objects::STUDY_DIR))
                .unwrap()
                .flatten()
                .map(|e| format!("{}/{}", demo_objects::STUDY_DIR, e.file_name().to_string_lossy()))
                .filter(|n| n.ends_with(".obj")),
        )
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
    assert!(total < 3_000_000, "the committed objects take {total} bytes");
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

/// Each study object (in the order presented, the jug last): its variations' labels and the
/// parts that differ in each.
type Variations<'a> = [(&'a str, &'a [&'a str]); 3];

const STUDY: &[(&str, Variations)] = &[
    (
        "monitor-1",
        [
            ("disc base", &["base"]),
            ("square base", &["base"]),
            ("two-foot base", &["foot-left", "foot-right"]),
        ],
    ),
    (
        "table-1",
        [
            ("rectangular legs", &["leg-1", "leg-2", "leg-3", "leg-4"]),
            ("cylindrical legs", &["leg-1", "leg-2", "leg-3", "leg-4"]),
            (
                "cylindrical legs with connectors",
                &[
                    "leg-1",
                    "leg-2",
                    "leg-3",
                    "leg-4",
                    "connector-1",
                    "connector-2",
                    "connector-3",
                    "connector-4",
                ],
            ),
        ],
    ),
    (
        "headphones",
        [
            (
                "small cushions",
                &["earpiece-left", "earpiece-right", "cushion-left", "cushion-right"],
            ),
            (
                "large cushions",
                &["earpiece-left", "earpiece-right", "cushion-left", "cushion-right"],
            ),
            (
                "large cushions with flat earpieces",
                &["earpiece-left", "earpiece-right", "cushion-left", "cushion-right"],
            ),
        ],
    ),
    (
        "chair",
        [
            ("curved back", &["back"]),
            ("flat back", &["back"]),
            ("flat back with cushion", &["back", "cushion"]),
        ],
    ),
    (
        "monitor-2",
        [
            ("flat screen", &["screen"]),
            ("curved screen", &["screen"]),
            ("CRT", &["screen"]),
        ],
    ),
    (
        "table-2",
        [
            ("three legs", &["leg-1", "leg-2", "leg-3"]),
            ("four legs", &["leg-1", "leg-2", "leg-3", "leg-4"]),
            ("four tilted legs", &["leg-1", "leg-2", "leg-3", "leg-4"]),
        ],
    ),
    (
        "faucet",
        [
            ("one lever", &["handle-right"]),
            ("two levers", &["handle-left", "handle-right"]),
            ("two round handles", &["handle-left", "handle-right"]),
        ],
    ),
    (
        "jug",
        [
            ("round container", &["container"]),
            ("square container", &["container"]),
            ("hexagonal container", &["container"]),
        ],
    ),
];

#[test]
fn study_objects_are_closed_connected_and_differ_where_they_say() {
    let objects = demo_objects::study::study_objects();
    assert_eq!(
        objects.iter().map(|o| o.stem).collect::<Vec<_>>(),
        STUDY.iter().map(|s| s.0).collect::<Vec<_>>()
    );
    for (object, (stem, expected)) in objects.iter().zip(STUDY) {
        for (v, (label, changed)) in expected.iter().enumerate() {
            let what = format!("{stem} ({label})");
            assert_eq!(object.variations[v].label, *label, "{what}");
            let mut found = demo_objects::study::changed_parts(object, v);
            let mut want: Vec<String> = changed.iter().map(|s| s.to_string()).collect();
            found.sort();
            want.sort();
            assert_eq!(found, want, "{what}: the parts that differ");
            let text = demo_objects::study_obj_text(object, v);
            let named = text.lines().nth(2).unwrap().split(": ").last().unwrap();
            let mut named: Vec<String> = named.split(", ").map(String::from).collect();
            named.sort();
            assert_eq!(named, want, "{what}: the header's parts");
            let (mesh, edges) = load_and_graph(stem, &text, &[]);
            check_closed(&mesh);
            // every part touches another: one connected graph
            let mut reached = BTreeSet::from([mesh.part_names[0].clone()]);
            loop {
                let before = reached.len();
                for (a, b) in &edges {
                    if reached.contains(a) || reached.contains(b) {
                        reached.insert(a.clone());
                        reached.insert(b.clone());
                    }
                }
                if reached.len() == before {
                    break;
                }
            }
            assert_eq!(
                reached.len(),
                mesh.part_names.len(),
                "{what}: parts not connected: {edges:?}"
            );
            // a real size: between a 20 cm jug and a 90 cm table (load-mesh turns y up to z up)
            let (lo, hi) = mesh
                .vertices
                .iter()
                .fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), v| {
                    (
                        [0, 1, 2].map(|k| lo[k].min(v[k])),
                        [0, 1, 2].map(|k| hi[k].max(v[k])),
                    )
                });
            let longest = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f32::max);
            assert!((19.0..=95.0).contains(&longest), "{what}: {longest} cm long");
            let floor = object.variations[v]
                .parts
                .iter()
                .flat_map(|p| &p.vertices)
                .map(|q| q[2])
                .min();
            // on the floor (the small cushions' headphones 0.8 cm above it, as the large ones stand)
            assert!(
                floor.is_some_and(|z| (0..=8000).contains(&z)),
                "{what}: lowest point {floor:?}"
            );
        }
    }
}

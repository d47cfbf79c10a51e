//! Meshes spread over several files, through the `stylfab` binary: a `.gltf` whose buffers
//! are `.bin` files beside it, and PartNet's folder layout. What the engine does for a file
//! that names other files: the same mesh as when embedded, a re-run (and a `plan` reason)
//! when a named file changes, `watch` following it, and clear errors for names that leave
//! the folder or files that are missing.

use std::collections::BTreeSet;
use std::path::Path;

use serde_json::Value;

mod common;

use common::{node_outputs, output_text, read_json, stylfab, Watch};

/// One triangle's positions, its first vertex at `x` along x, as a glTF buffer.
fn triangle_bin(x: f32) -> Vec<u8> {
    let mut bin = Vec::new();
    for v in [x, 0., 0., 1., 0., 0., 0., 1., 0.] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    bin
}

fn base64(bin: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bin.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..=c.len() {
            s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
        }
    }
    s
}

/// A glTF of one triangle in a node named "blade", its buffer at `uri`.
fn triangle_gltf(uri: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
        "nodes":[{{"name":"blade","mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}],
        "bufferViews":[{{"buffer":0,"byteLength":36}}],
        "buffers":[{{"byteLength":36,"uri":"{uri}"}}]}}"#
    )
}

fn write(path: &Path, bytes: impl AsRef<[u8]>) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, bytes).unwrap();
}

/// A recipe of one load-mesh node per `(name, path)`.
fn recipe(dir: &Path, nodes: &[(&str, &str)]) -> std::path::PathBuf {
    let text: String = nodes
        .iter()
        .map(|(name, path)| format!("[nodes.{name}]\nkind = \"load-mesh\"\npath = {path:?}\n\n"))
        .collect();
    let path = dir.join("recipe.toml");
    write(&path, text);
    path
}

/// Runs a recipe: whether it succeeded, what it printed and its report.
fn run(cache: &Path, recipe: &Path, extra: &[&str]) -> (bool, String, Value) {
    let report = cache.with_extension("report.json");
    let mut args = vec![
        "run",
        recipe.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let out = stylfab(cache, &args);
    let json = std::fs::read(&report)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(Value::Null);
    let _ = std::fs::remove_file(&report);
    (out.status.success(), output_text(&out), json)
}

/// The nodes a report says ran.
fn ran(report: &Value) -> BTreeSet<String> {
    report["nodes"]
        .as_array()
        .expect("a report with nodes")
        .iter()
        .filter(|n| n["status"] == "ran")
        .map(|n| n["name"].as_str().unwrap().to_string())
        .collect()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

#[test]
fn a_gltf_with_an_external_buffer_loads_as_embedded_and_reruns_when_the_buffer_changes() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let model = dir.path().join("model");
    write(&model.join("blade parts/tri.bin"), triangle_bin(0.0));
    write(&model.join("tri.gltf"), triangle_gltf("blade%20parts/tri.bin"));
    let embedded = format!(
        "data:application/octet-stream;base64,{}",
        base64(&triangle_bin(0.0))
    );
    write(&model.join("embedded.gltf"), triangle_gltf(&embedded));
    let recipe = recipe(
        dir.path(),
        &[
            ("external", "model/tri.gltf"),
            ("embedded", "model/embedded.gltf"),
        ],
    );
    let (ok, text, first) = run(&cache, &recipe, &[]);
    assert!(ok, "{text}");
    let outputs = node_outputs(&first);
    assert_eq!(
        outputs["external"], outputs["embedded"],
        "the same mesh and parts"
    );

    // the buffer's content is in the key: nothing re-runs until it changes
    let (ok, text, again) = run(&cache, &recipe, &[]);
    assert!(ok && ran(&again).is_empty(), "{text}");
    write(&model.join("blade parts/tri.bin"), triangle_bin(-2.0));
    let plan = stylfab(&cache, &["plan", recipe.to_str().unwrap()]);
    let plan = output_text(&plan);
    assert!(
        plan.contains("blade parts/tri.bin"),
        "plan names the changed buffer: {plan}"
    );
    let (ok, text, second) = run(&cache, &recipe, &[]);
    assert!(ok, "{text}");
    assert_eq!(ran(&second), set(&["external"]), "{text}");
    assert_ne!(node_outputs(&second)["external"], outputs["external"]);
}

#[test]
fn a_buffer_uri_that_leaves_the_folder_is_refused_naming_the_file_and_the_uri() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    write(&dir.path().join("secret.bin"), triangle_bin(0.0));
    for (uri, why) in [
        ("../secret.bin", "leaves the file's folder"),
        ("%2E%2E/secret.bin", "leaves the file's folder"),
        ("/etc/passwd", "absolute path"),
        ("https://example.com/tri.bin", "scheme https:"),
    ] {
        write(&dir.path().join("model/tri.gltf"), triangle_gltf(uri));
        let recipe = recipe(dir.path(), &[("blade", "model/tri.gltf")]);
        let (ok, text, _) = run(&cache, &recipe, &[]);
        assert!(!ok, "{uri}: {text}");
        assert!(
            text.contains("tri.gltf")
                && text.contains(&format!("buffer 0's URI {uri:?}"))
                && text.contains(why),
            "{uri}: {text}"
        );
    }
    // a symbolic link out of the folder is refused too
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(dir.path().join("secret.bin"), dir.path().join("model/link.bin")).unwrap();
        write(&dir.path().join("model/tri.gltf"), triangle_gltf("link.bin"));
        let recipe = recipe(dir.path(), &[("blade", "model/tri.gltf")]);
        let (ok, text, _) = run(&cache, &recipe, &[]);
        assert!(
            !ok && text.contains("\"link.bin\"") && text.contains("outside its folder"),
            "{text}"
        );
    }
    // a missing buffer names the file that names it
    write(&dir.path().join("model/tri.gltf"), triangle_gltf("gone.bin"));
    let recipe = recipe(dir.path(), &[("blade", "model/tri.gltf")]);
    let (ok, text, _) = run(&cache, &recipe, &[]);
    assert!(
        !ok && text.contains("gone.bin") && text.contains("no such file") && text.contains("tri.gltf"),
        "{text}"
    );
}

/// A PartNet-like folder (our own tiny data): a table whose top has one obj and whose base
/// has two legs of one obj each.
fn partnet_folder(dir: &Path) {
    write(
        &dir.join("result.json"),
        r#"[{"text": "Table", "id": 0, "children": [
            {"text": "Tabletop", "id": 1, "objs": ["original-1"]},
            {"text": "Table Base", "id": 2, "children": [
                {"text": "Leg", "id": 3, "objs": ["original-2"]},
                {"text": "Leg", "id": 4, "objs": ["new-3"]}]}]}]"#,
    );
    for (name, y) in [("original-1", 2), ("original-2", 0), ("new-3", 0)] {
        let x = if name == "new-3" { 3 } else { 0 };
        let obj = format!("v {x} {y} 0\nv {} {y} 0\nv {x} {} 0\nf 1 2 3\n", x + 1, y + 1);
        write(&dir.join(format!("objs/{name}.obj")), obj);
    }
}

#[test]
fn a_partnet_folder_loads_a_part_per_level() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    partnet_folder(&dir.path().join("table"));
    let path = dir.path().join("recipe.toml");
    write(
        &path,
        "[nodes.table]\nkind = \"load-mesh\"\npath = \"table\"\n\n\
         [nodes.legs]\nkind = \"load-mesh\"\npath = \"table/\"\npartnet_level = 2\n",
    );
    let out = dir.path().join("out");
    let (ok, text, _) = run(&cache, &path, &["--out", out.to_str().unwrap()]);
    assert!(ok, "{text}");
    let names = |node: &str| -> Vec<String> {
        let parts = read_json(&out.join(format!("{node}.parts.json")));
        parts["parts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["name"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(names("table"), ["Tabletop", "Table Base"]);
    assert_eq!(names("legs"), ["Tabletop", "Leg", "Leg.2"]);

    // an obj file is in the key
    write(
        &dir.path().join("table/objs/new-3.obj"),
        "v 9 0 0\nv 10 0 0\nv 9 1 0\nf 1 2 3\n",
    );
    let (ok, text, report) = run(&cache, &path, &[]);
    assert!(ok, "{text}");
    assert_eq!(ran(&report), set(&["legs", "table"]), "{text}");
}

#[test]
fn partnet_folder_errors_name_the_file_and_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let table = dir.path().join("table");
    std::fs::create_dir_all(&table).unwrap();
    let path = recipe(dir.path(), &[("table", "table")]);
    let (ok, text, _) = run(&cache, &path, &[]);
    assert!(
        !ok && text.contains("is a folder without a result.json in it"),
        "{text}"
    );

    partnet_folder(&table);
    std::fs::remove_file(table.join("objs/new-3.obj")).unwrap();
    let (ok, text, _) = run(&cache, &path, &[]);
    assert!(
        !ok && text.contains("objs/new-3.obj") && text.contains("no such file"),
        "{text}"
    );
    assert!(text.contains("result.json"), "the file naming it: {text}");

    let json = std::fs::read_to_string(table.join("result.json")).unwrap();
    write(
        &table.join("result.json"),
        json.replace("\"new-3\"", "\"../../secret\""),
    );
    let (ok, text, _) = run(&cache, &path, &[]);
    assert!(
        !ok && text.contains("\"../../secret\"") && text.contains("not a file name in objs/"),
        "{text}"
    );
}

#[test]
fn watch_reruns_when_a_buffer_file_changes() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("model");
    write(&model.join("bufs/tri.bin"), triangle_bin(0.0));
    write(&model.join("tri.gltf"), triangle_gltf("bufs/tri.bin"));
    let embedded = format!(
        "data:application/octet-stream;base64,{}",
        base64(&triangle_bin(0.0))
    );
    write(&model.join("embedded.gltf"), triangle_gltf(&embedded));
    let recipe = recipe(
        dir.path(),
        &[
            ("external", "model/tri.gltf"),
            ("embedded", "model/embedded.gltf"),
        ],
    );
    let mut w = Watch::start(&dir.path().join("cache"), &recipe, &[]);
    w.run_line(1);
    w.wait_for("the watching line", |l| l.starts_with("[watch] watching 4 files"));
    write(&model.join("bufs/tri.bin"), triangle_bin(-2.0));
    let line = w.run_line(2);
    assert!(line.contains("ran [external]"), "{line}");
}

/// A real GLB (Poly Haven's tea set, when `../shared/data/meshes` holds it) split into the
/// `.gltf` and `.bin` that Poly Haven also ships: both load to the same mesh.
#[test]
fn a_real_glb_split_into_gltf_and_bin_loads_the_same() {
    let glb_path = Path::new("/work/shared/data/meshes/polyhaven_tea_set_01.glb");
    let Ok(glb) = std::fs::read(glb_path) else {
        eprintln!("skipping: {} is absent", glb_path.display());
        return;
    };
    let chunk = |at: usize| {
        let len = u32::from_le_bytes(glb[at..at + 4].try_into().unwrap()) as usize;
        (&glb[at + 4..at + 8], &glb[at + 8..at + 8 + len])
    };
    let (kind, json) = chunk(12);
    assert_eq!(kind, b"JSON");
    let (kind, bin) = chunk(20 + json.len());
    assert_eq!(kind, b"BIN\0");
    let mut doc: Value = serde_json::from_slice(json).unwrap();
    doc["buffers"][0]["uri"] = "tea%20set.bin".into();
    let dir = tempfile::tempdir().unwrap();
    write(&dir.path().join("tea/tea set.bin"), bin);
    write(
        &dir.path().join("tea/tea_set.gltf"),
        serde_json::to_vec(&doc).unwrap(),
    );
    write(&dir.path().join("tea/tea_set.glb"), &glb);
    let recipe = recipe(
        dir.path(),
        &[("gltf", "tea/tea_set.gltf"), ("glb", "tea/tea_set.glb")],
    );
    let (ok, text, report) = run(&dir.path().join("cache"), &recipe, &[]);
    assert!(ok, "{text}");
    let outputs = node_outputs(&report);
    assert_eq!(outputs["gltf"], outputs["glb"]);
}

//! Bundles end to end through the `stylfab` binary: bundle, verify, tampered outputs and
//! inputs named, unsafe manifest paths refused, warm bundles copied from the store's exports
//! byte for byte (and made again when an export or a value in the store is damaged).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use stylfab::store::{Export, Store};

use serde_json::Value;

mod common;

use common::{demo, output_text, read_json, repo, stylfab};

/// Bundles the demo ablation (which extends demo.toml) with one override into `dir`.
fn make_bundle(cache: &Path, dir: &Path) -> Value {
    let recipe = repo().join("recipes/demo-no-blur.toml");
    let o = stylfab(
        cache,
        &[
            "bundle",
            recipe.to_str().unwrap(),
            "--set",
            "closed.radius=2",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", output_text(&o));
    read_json(&dir.join("manifest.json"))
}

fn verify(dir: &Path) -> (i32, String) {
    let o = Command::new(common::bin())
        .args(["verify", dir.to_str().unwrap()])
        .env_remove("STYLFAB_CACHE")
        .output()
        .unwrap();
    (o.status.code().unwrap_or(-1), output_text(&o))
}

#[test]
fn a_bundle_holds_its_recipes_inputs_and_final_outputs_and_verifies() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bundle");
    let m = make_bundle(&tmp.path().join("cache"), &dir);
    assert_eq!(m["stylfab"], env!("CARGO_PKG_VERSION"));
    assert_eq!(m["recipe"], "demo-no-blur.toml");
    assert_eq!(m["set"], serde_json::json!(["closed.radius=2"]));
    let recipes: Vec<&str> = m["recipes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["path"].as_str().unwrap())
        .collect();
    assert_eq!(recipes, vec!["demo-no-blur.toml", "demo.toml"]);
    let demo_text = std::fs::read_to_string(demo()).unwrap();
    assert_eq!(m["recipes"][1]["text"], demo_text.as_str());
    assert_eq!(
        m["recipes"][1]["blake3"],
        blake3::hash(demo_text.as_bytes()).to_hex().as_str()
    );
    assert_eq!(m["inputs"][0]["path"], "assets/skimage_chelsea_cat.png");
    let photo = std::fs::read(repo().join("recipes/assets/skimage_chelsea_cat.png")).unwrap();
    assert_eq!(
        std::fs::read(dir.join("inputs/assets/skimage_chelsea_cat.png")).unwrap(),
        photo
    );
    // final outputs: carve, and soft (left without dependents by the ablation)
    let outputs: Vec<String> = m["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| format!("{}.{}", o["node"].as_str().unwrap(), o["port"].as_str().unwrap()))
        .collect();
    assert_eq!(outputs, vec!["carve.mask", "soft.blurred"]);
    assert!(dir.join("outputs/carve.png").is_file());
    let nodes = m["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 6);
    let closed = nodes.iter().find(|n| n["name"] == "closed").unwrap();
    assert_eq!(closed["kind"], "morphology");
    assert_eq!(closed["key"].as_str().unwrap().len(), 64);
    assert!(
        closed["params"]["radius"].to_string().contains('2'),
        "{}",
        closed["params"]
    );
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(html.contains("outputs/carve.png") && html.contains("closed.radius=2"));
    // the bundled copy runs on its own
    let o = stylfab(
        &tmp.path().join("cache2"),
        &["check", dir.join("inputs/demo-no-blur.toml").to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", output_text(&o));
    let (code, out) = verify(&dir);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("all 2 outputs match"), "{out}");
    // --all bundles every node
    let all = tmp.path().join("all");
    let o = stylfab(
        &tmp.path().join("cache"),
        &[
            "bundle",
            demo().to_str().unwrap(),
            "--all",
            "--out",
            all.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", output_text(&o));
    let m = read_json(&all.join("manifest.json"));
    // the demo's six nodes have seven outputs: load-image gives image and print
    assert_eq!(m["outputs"].as_array().unwrap().len(), 7);
    let (code, out) = verify(&all);
    assert_eq!(code, 0, "{out}");
}

#[test]
fn verify_names_a_tampered_output_and_a_modified_input() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bundle");
    make_bundle(&tmp.path().join("cache"), &dir);
    // a changed output file
    let carve = dir.join("outputs/carve.png");
    let mut img = image::open(&carve).unwrap().to_luma8();
    let p = img.get_pixel(0, 0).0[0];
    img.put_pixel(0, 0, image::Luma([255 - p]));
    img.save(&carve).unwrap();
    let (code, out) = verify(&dir);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("outputs/carve.png (carve.mask): the file in the bundle differs"),
        "{out}"
    );
    assert!(!out.contains("soft"), "only the tampered file is named: {out}");
    assert!(!out.contains("re-computed"), "the re-run still matches: {out}");
    // a changed input: named, and so are the outputs it changes
    make_bundle(&tmp.path().join("cache"), &dir);
    let photo = dir.join("inputs/assets/skimage_chelsea_cat.png");
    let mut img = image::open(&photo).unwrap().to_rgb8();
    for x in 0..100 {
        for y in 0..100 {
            img.put_pixel(x, y, image::Rgb([0, 0, 0]));
        }
    }
    img.save(&photo).unwrap();
    let (code, out) = verify(&dir);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("input inputs/assets/skimage_chelsea_cat.png: differs from the manifest"),
        "{out}"
    );
    assert!(
        out.contains("output carve.mask: the re-computed content hash differs"),
        "{out}"
    );
    assert!(
        out.contains("output soft.blurred: the re-computed content hash differs"),
        "{out}"
    );
}

#[test]
fn verify_refuses_manifest_paths_that_leave_the_bundle() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bundle");
    let m = make_bundle(&tmp.path().join("cache"), &dir);
    for (field, bad) in [("recipes", "../escaped.toml"), ("inputs", "/tmp/escaped.png")] {
        let mut evil = m.clone();
        evil[field][0]["path"] = Value::from(bad);
        if field == "recipes" {
            evil["recipe"] = Value::from(bad);
        }
        std::fs::write(dir.join("manifest.json"), serde_json::to_vec(&evil).unwrap()).unwrap();
        let (code, out) = verify(&dir);
        assert_ne!(code, 0, "{out}");
        assert!(
            out.contains(&format!("manifest path {bad:?} is absolute or leaves the bundle")),
            "{out}"
        );
    }
    assert!(!tmp.path().join("escaped.toml").exists());
}

/// Every file under `dir` (relative path -> bytes).
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The store files under `cache/<sub>/<hash[..2]>/` whose names start with `hash`.
fn entries(cache: &Path, sub: &str, hash: &str) -> Vec<PathBuf> {
    let dir = cache.join(sub).join(&hash[..2]);
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(hash))
        .collect();
    out.sort();
    out
}

fn flip_last_byte(path: &Path) {
    let mut b = std::fs::read(path).unwrap();
    *b.last_mut().unwrap() ^= 1;
    std::fs::write(path, b).unwrap();
}

fn cache_verify(cache: &Path) -> (bool, String) {
    let o = stylfab(cache, &["cache", "verify"]);
    (o.status.success(), output_text(&o))
}

#[test]
fn a_warm_bundle_copies_the_stored_exports_and_is_byte_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let cold_dir = tmp.path().join("cold");
    let m = make_bundle(&cache, &cold_dir);
    let cold = tree(&cold_dir);
    assert!(cold.contains_key(Path::new("outputs/carve.png")));
    // one export entry per bundled output, named by its value's hash
    let hashes: Vec<String> = m["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["hash"].as_str().unwrap().to_string())
        .collect();
    for h in &hashes {
        assert_eq!(entries(&cache, "exports", h).len(), 1, "no export entry of {h}");
    }
    let (ok, text) = cache_verify(&cache);
    assert!(ok && text.contains(" 2 export entries"), "{text}");
    let stats = output_text(&stylfab(&cache, &["cache", "stats"]));
    assert!(stats.contains(" 2 export entries ("), "{stats}");

    // warm: the same bytes, manifest and page included
    let warm_dir = tmp.path().join("warm");
    make_bundle(&cache, &warm_dir);
    assert_eq!(tree(&warm_dir), cold, "a warm bundle differs from the cold one");

    // the warm bundle's files are the store's: an intact entry with other bytes is what it gets
    let store = Store::open(&cache).unwrap();
    let carve = &hashes[0];
    let ext = store.get_export(carve).unwrap().expect("carve's export").ext;
    let planted = Export::new(&ext, vec![(String::new(), b"planted".to_vec())]);
    store.put_export(carve, &planted).unwrap();
    let served = tmp.path().join("served");
    make_bundle(&cache, &served);
    assert_eq!(
        std::fs::read(served.join("outputs/carve.png")).unwrap(),
        b"planted"
    );
    // verify against that store goes the same way (it trusts the store's exports too)
    let o = Command::new(common::bin())
        .args([
            "--cache",
            cache.to_str().unwrap(),
            "verify",
            cold_dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let out = output_text(&o);
    assert!(
        out.contains("outputs/carve.png (carve.mask): the re-computed file differs"),
        "{out}"
    );

    // a damaged entry is not served: it is made again from the stored value
    let entry = &entries(&cache, "exports", carve)[0];
    flip_last_byte(entry);
    let again = tmp.path().join("again");
    make_bundle(&cache, &again);
    assert_eq!(tree(&again), cold, "a bundle after damaging an export differs");
    let (ok, text) = cache_verify(&cache);
    assert!(ok, "the damaged entry was replaced: {text}");

    // a value gone from the store (damaged object, no export) is computed again
    let soft = &hashes[1];
    for e in entries(&cache, "exports", soft) {
        std::fs::remove_file(e).unwrap();
    }
    let objects = entries(&cache, "objects", soft);
    assert_eq!(objects.len(), 1);
    flip_last_byte(&objects[0]);
    let remade = tmp.path().join("remade");
    make_bundle(&cache, &remade);
    assert_eq!(tree(&remade), cold, "a bundle after damaging a value differs");
    let (ok, text) = cache_verify(&cache);
    assert!(ok, "{text}");
    let (code, out) = verify(&remade);
    assert_eq!(code, 0, "{out}");
}

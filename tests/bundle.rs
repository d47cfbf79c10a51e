//! Bundles end to end through the `stylfab` binary: bundle, verify, tampered outputs and
//! inputs named, unsafe manifest paths refused.

use std::path::Path;
use std::process::Command;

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
    assert_eq!(m["outputs"].as_array().unwrap().len(), 6);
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

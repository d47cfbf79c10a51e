//! `stylfab schema` against real recipes: every recipe in `recipes/` (and every golden case's
//! recipe) validates against the schema, and typical mistakes do not.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn schema() -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_stylfab"))
        .arg("schema")
        .output()
        .expect("stylfab runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("the schema is JSON")
}

fn validator() -> jsonschema::Validator {
    let schema = schema();
    assert_eq!(schema["$schema"], "http://json-schema.org/draft-07/schema#");
    jsonschema::draft7::new(&schema).expect("a valid draft-7 schema")
}

/// A TOML document as the JSON an editor checks.
fn toml_to_json(text: &str) -> Value {
    let v: toml::Value = toml::from_str(text).expect("valid TOML");
    serde_json::to_value(v).expect("TOML converts to JSON")
}

fn errors(v: &jsonschema::Validator, text: &str) -> Vec<String> {
    let doc = toml_to_json(text);
    v.iter_errors(&doc)
        .map(|e| format!("{} at {}", e, e.instance_path()))
        .collect()
}

fn recipes_in(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            recipes_in(&p, out);
        } else if p.extension().is_some_and(|x| x == "toml")
            && p.file_name().is_some_and(|n| n != "case.toml")
        {
            out.push(p);
        }
    }
}

#[test]
fn every_recipe_validates() {
    let v = validator();
    let mut files = Vec::new();
    recipes_in(&repo().join("recipes"), &mut files);
    let demo_count = files.len();
    recipes_in(&repo().join("tests/golden"), &mut files);
    assert!(
        demo_count >= 2,
        "recipes/ holds the demo and its ablation at least"
    );
    let mut failures = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        let errs = errors(&v, &text);
        if !errs.is_empty() {
            failures.push(format!("{}:\n  {}", f.display(), errs.join("\n  ")));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn typical_mistakes_are_caught() {
    let v = validator();
    let node = |body: &str| format!("[nodes.n]\n{body}\n");
    let cases = [
        ("an unknown kind", node("kind = \"gausian-blur\"\nmap = \"x\"")),
        (
            "an unknown parameter",
            node("kind = \"threshold\"\nmap = \"x\"\nlevle = 0.5"),
        ),
        (
            "a level out of range",
            node("kind = \"threshold\"\nmap = \"x\"\nlevel = 1.5"),
        ),
        (
            "a wrong choice",
            node("kind = \"threshold\"\nmap = \"x\"\nkeep = \"over\""),
        ),
        (
            "a mistyped parameter",
            node("kind = \"threshold\"\nmap = \"x\"\nlevel = \"half\""),
        ),
        (
            "a length in centimetres",
            node("kind = \"gaussian-blur\"\nmap = \"x\"\nsigma = \"3 cm\""),
        ),
        (
            "a negative length",
            node("kind = \"gaussian-blur\"\nmap = \"x\"\nsigma = -1.0"),
        ),
        ("a missing input", node("kind = \"threshold\"")),
        ("a missing required parameter", node("kind = \"load-image\"")),
        ("a node without a kind", node("map = \"x\"")),
        (
            "an input that is no reference",
            node("kind = \"threshold\"\nmap = 3"),
        ),
        (
            "an unknown top-level key",
            format!("prnt = 1\n{}", node("kind = \"load-image\"\npath = \"a.png\"")),
        ),
        (
            "a print size of zero",
            format!(
                "[print]\nwidth_mm = 0\n{}",
                node("kind = \"load-image\"\npath = \"a.png\"")
            ),
        ),
        (
            "a misspelled [sweep] key",
            "[sweep]\nmesure = \"check.report\"\n".to_string(),
        ),
        (
            "a [sweep] measure that is no reference",
            "[sweep]\nmeasure = 3\n".to_string(),
        ),
        (
            "a bad node name",
            "[nodes.\"a b\"]\nkind = \"load-image\"\npath = \"a.png\"\n".to_string(),
        ),
    ];
    for (what, text) in &cases {
        assert!(!errors(&v, text).is_empty(), "{what} passed the schema:\n{text}");
    }
    // and what is right passes, including an override without a kind in a recipe that extends
    let fine = [
        node("kind = \"gaussian-blur\"\nmap = \"x\"\nsigma = \"3 px\""),
        node("kind = \"gaussian-blur\"\nmap = \"photo.image\"\nsigma = 2"),
        format!(
            "[print]\nheight_mm = 100\n{}",
            node("kind = \"load-image\"\npath = \"a.png\"")
        ),
        "extends = \"demo.toml\"\n[nodes.dark]\nmap = \"gray\"\n".to_string(),
        "extends = \"demo.toml\"\n[sweep]\nshow = \"dark\"\nmeasure = [\"check.report:total\", \"p.palette\"]\n\"dark.level\" = [0.4, 0.5]\n".to_string(),
    ];
    for text in &fine {
        let errs = errors(&v, text);
        assert!(errs.is_empty(), "{text}\n{}", errs.join("\n"));
    }
}

#[test]
fn the_schema_documents_parameters() {
    let s = schema();
    let sigma = &s["definitions"]["kind-gaussian-blur"]["properties"]["sigma"];
    assert_eq!(sigma["default"], 1.0);
    let doc = sigma["description"].as_str().unwrap();
    assert!(doc.contains("length") && doc.contains("default"), "{doc}");
    let level = &s["definitions"]["kind-threshold"]["properties"]["level"];
    assert_eq!(
        (level["minimum"].as_f64(), level["maximum"].as_f64()),
        (Some(0.0), Some(1.0))
    );
}

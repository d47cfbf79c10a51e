//! Every recipe in `recipes/` is a smoke test: it validates, it runs to the end, and a second
//! run is entirely cached. A recipe reading files outside the repository (the shared meshes
//! in `../shared/data/meshes`) is skipped, with a message, where those files are absent.

use std::path::{Path, PathBuf};
use std::process::Command;

fn recipes() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("recipes");
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    out.sort();
    out
}

/// `dir/rel` with `.` and `..` resolved lexically.
fn normalize(dir: &Path, rel: &str) -> PathBuf {
    let mut out = PathBuf::new();
    for c in dir.join(rel).components() {
        match c {
            std::path::Component::ParentDir => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            c => out.push(c),
        }
    }
    out
}

/// The files outside the repository that the recipe's nodes (after `extends`) name and that
/// are absent: every string value is tried as a path relative to its recipe file.
fn absent_outside_inputs(recipe: &Path) -> Vec<PathBuf> {
    fn collect(recipe: &Path, values: &mut std::collections::BTreeMap<(String, String), PathBuf>) {
        let Ok(doc) = std::fs::read_to_string(recipe)
            .unwrap_or_default()
            .parse::<toml::Table>()
        else {
            return;
        };
        let dir = recipe.parent().unwrap();
        if let Some(base) = doc.get("extends").and_then(|v| v.as_str()) {
            collect(&normalize(dir, base), values);
        }
        let nodes = doc.get("nodes").and_then(|n| n.as_table());
        for (node, table) in nodes.into_iter().flatten() {
            for (key, v) in table.as_table().into_iter().flatten() {
                if let Some(s) = v.as_str() {
                    values.insert((node.clone(), key.clone()), normalize(dir, s));
                }
            }
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut values = std::collections::BTreeMap::new();
    collect(recipe, &mut values);
    values
        .into_values()
        .filter(|p| !p.starts_with(root) && !p.exists())
        .collect()
}

/// Whether to skip the recipe (printing why): it needs shared files that are absent here.
fn skip(recipe: &Path) -> bool {
    let absent = absent_outside_inputs(recipe);
    for p in &absent {
        println!(
            "skipping {}: it reads {}, which is outside the repository and absent",
            recipe.display(),
            p.display()
        );
    }
    !absent.is_empty()
}

fn stylfab(cache: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_stylfab"))
        .arg("--cache")
        .arg(cache)
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn every_recipe_validates() {
    let all = recipes();
    assert!(all.len() >= 2, "recipes/ holds the demo and more");
    let dir = tempfile::tempdir().unwrap();
    for r in all {
        if skip(&r) {
            continue;
        }
        let out = stylfab(dir.path(), &["check", r.to_str().unwrap()]);
        assert!(
            out.status.success(),
            "{}: {}",
            r.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn every_recipe_runs_and_then_is_cached() {
    // one store for all: recipes extending others share their common nodes
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    for r in recipes() {
        if skip(&r) {
            continue;
        }
        let report = dir.path().join("report.json");
        let out = stylfab(
            &cache,
            &["run", r.to_str().unwrap(), "--report", report.to_str().unwrap()],
        );
        assert!(
            out.status.success(),
            "{}: {}",
            r.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let out = stylfab(
            &cache,
            &["run", r.to_str().unwrap(), "--report", report.to_str().unwrap()],
        );
        assert!(out.status.success());
        let rep: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        assert_eq!(rep["ran"], 0, "{}: second run re-ran nodes", r.display());
    }
}

//! Every recipe in `recipes/` is a smoke test: it validates, it runs to the end, and a second
//! run is entirely cached. A recipe reading files outside the repository (the shared meshes
//! in `../shared/data/meshes`) is skipped, with a message, where those files are absent.

use std::path::{Path, PathBuf};

mod common;

use common::{files_with_extension, repo, run_recipe, stylfab};

fn recipes() -> Vec<PathBuf> {
    files_with_extension(&repo().join("recipes"), "toml")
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
    let root = repo();
    let mut values = std::collections::BTreeMap::new();
    collect(recipe, &mut values);
    values
        .into_values()
        .filter(|p| !p.starts_with(&root) && !p.exists())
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
        run_recipe(common::bin(), &cache, &r, &report, &[]);
        let rep = run_recipe(common::bin(), &cache, &r, &report, &[]);
        assert_eq!(rep["ran"], 0, "{}: second run re-ran nodes", r.display());
    }
}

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

/// The fabrication checks of repository recipes that still fail at the recipe's settings,
/// as (recipe file, node). A `woodblock-check` passes only when its preview's SSIM is at
/// least its flat colour map's (the floor), so a woodblock recipe that falls below its floor
/// fails here. Issues 15 and 16 (woodblocks from any photo; tactile sheets on
/// real meshes) are open until this list is empty; a check that starts to pass must leave the list, so the
/// list stays what is true.
const KNOWN_FAILING: &[(&str, &str)] = &[
    // issue 15 ("Woodblocks from any photo"): every block set cuts cleanly (its laser-export
    // passes) and the measured print passes, but for the ablation of figure 3.10a, whose
    // shrunk wet blocks leave pale bands between the colours (white loss 3%, ΔE ratio 1.87)
    // (issue 30: its SSIM, 0.51, is also under its colour map's 0.69)
    ("ablation-gap.toml", "check"),
    // issue 30 ("Woodblock prints that look like their photo"): the astronaut's preview has
    // 21.8 dark blotches per 100 cm² (the limit is 15; the other photos 0.4-10.1), the
    // portrait's near-black paint under a mid-dark photo; the ablations built on the
    // portrait inherit it (and masking no edges lets the flag's red bleed: region ΔE 10.5)
    ("woodblocks-portrait.toml", "check"),
    ("ablation-edges-not-masked.toml", "check"),
    ("ablation-no-semantic.toml", "check"),
    ("ablation-no-shading.toml", "check"),
    // the thesis as published (issue 15 item 6): its blocks are the analysed ones
    // (cuttable = false), which the thesis thickened by hand, so neither the measured print
    // nor the cut files pass the wood rule
    ("thesis.toml", "check"),
    ("thesis.toml", "cut"),
    // the tactile pipeline as published (issue 31): without the section gap and the
    // fallback, the seat's and back's section arcs crowd under BANA's 2 mm of paper near
    // the silhouettes (tactile-check's texture spacing)
    ("tactile-thesis.toml", "check"),
];

/// What a failing check report says, briefly: the failing rules of a `tactile-check` (or
/// `woodblock-check`) report with their measure, or a `laser-export`'s violations by layer.
fn failing_rules(report: &serde_json::Value) -> String {
    let mut out = Vec::new();
    if let Some(layers) = report["layers"].as_array().filter(|_| report.get("ok").is_some()) {
        for l in layers {
            let n = l["violations"].as_array().map_or(0, |v| v.len());
            if n > 0 {
                out.push(format!(
                    "{} thin x{n} at {}",
                    l["name"], l["violations"][0]["at_mm"]
                ));
            }
        }
        if let Some(g) = report["gaps"].as_array().filter(|g| !g.is_empty()) {
            out.push(format!(
                "gaps x{} ({} at {})",
                g.len(),
                g[0]["between"],
                g[0]["at_mm"]
            ));
        }
    } else if let Some(rules) = report.as_object() {
        for (name, r) in rules {
            if r["pass"] == serde_json::json!(false) {
                // tactile-check: measured_mm and at_mm (or the closest place); woodblock-check:
                // value and its first place
                let at = [&r["at_mm"], &r["closest"]["at_mm"], &r["places"][0]["at_mm"]]
                    .into_iter()
                    .find(|a| !a.is_null())
                    .unwrap_or(&serde_json::Value::Null);
                let measured = if r["measured_mm"].is_null() {
                    &r["value"]
                } else {
                    &r["measured_mm"]
                };
                out.push(format!("{name} {measured} at {at}"));
            }
        }
    }
    out.join("; ")
}

/// Every recipe runs to the end and a second run is entirely cached (one store for all), and
/// every fabrication check in it passes at the recipe's settings (read from that store): each
/// `laser-export`'s `checks` reports no violation and each `tactile-check` (and
/// `woodblock-check`) report passes, so no shipped recipe makes a sheet or block set that
/// fails its own rules (less the checks listed in KNOWN_FAILING, which must still fail).
#[test]
fn every_recipe_runs_is_cached_and_passes_its_fabrication_checks() {
    use stylfab::exec;
    use stylfab::filehash::FileHasher;
    use stylfab::graph;
    use stylfab::store::Store;
    use stylfab_nodes::api::Value;

    // one store for all: recipes extending others share their common nodes, and the checks
    // below read what the command line stored
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let store = Store::open(&cache).unwrap();
    let hasher = FileHasher::new(None);
    let mut failures = Vec::new();
    let mut checked = 0;
    for r in recipes() {
        if skip(&r) {
            continue;
        }
        // the recipe runs to the end, and a second run is entirely cached
        let report = dir.path().join("report.json");
        run_recipe(common::bin(), &cache, &r, &report, &[]);
        let rep = run_recipe(common::bin(), &cache, &r, &report, &[]);
        assert_eq!(rep["ran"], 0, "{}: second run re-ran nodes", r.display());
        let g = graph::load(&r, &[], &hasher).unwrap_or_else(|d| panic!("{}: {d}", r.display()));
        let checks: Vec<(usize, &'static str, &'static str)> = g
            .nodes
            .iter()
            .enumerate()
            .filter_map(|(i, n)| match n.kind.name {
                "laser-export" => Some((i, "checks", "ok")),
                "tactile-check" | "woodblock-check" => Some((i, "report", "pass")),
                _ => None,
            })
            .collect();
        if checks.is_empty() {
            continue;
        }
        // only the checks' values are read back (a study's 16 sheets of layers would not fit)
        let mut marked = vec![false; g.nodes.len()];
        for &(i, _, _) in &checks {
            marked[i] = true;
        }
        let opts = exec::Options {
            keep_nodes: Some(marked),
            ..Default::default()
        };
        let result = exec::run(&g, &store, &opts, None).unwrap();
        for (i, port, verdict) in checks {
            checked += 1;
            let name = &g.nodes[i].name;
            let Some(values) = result.values[i].as_ref() else {
                failures.push(format!(
                    "{}: node {name} did not run: {:?}",
                    r.display(),
                    result.nodes[i].error
                ));
                continue;
            };
            let Value::Data(report) = &*values[port] else {
                panic!("{name}.{port} is not data")
            };
            let file = r.file_name().unwrap().to_string_lossy().to_string();
            let known = KNOWN_FAILING.contains(&(file.as_str(), name.as_str()));
            let passes = report[verdict] == serde_json::json!(true);
            if !passes {
                println!("{file}: {name} fails: {}", failing_rules(report));
            }
            match (passes, known) {
                (false, false) => failures.push(format!("{file}: {name} fails: {}", failing_rules(report))),
                (true, true) => failures.push(format!(
                    "{file}: {name} passes now: take it off KNOWN_FAILING in tests/recipes.rs"
                )),
                _ => {}
            }
        }
    }
    assert!(checked > 0, "no recipe has a fabrication check");
    assert!(
        failures.is_empty(),
        "{} failing checks:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

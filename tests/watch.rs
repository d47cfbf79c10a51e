//! `stylfab watch` for real: a process watching a copy of the demo recipe while the test
//! edits it on disk the way editors do, reading the one line each run prints.

use std::collections::BTreeSet;
use std::path::Path;
use std::time::{Duration, Instant};

mod common;

use common::{demo_copy, edit, read_json, repo, report_node, run_recipe, save, Watch};

/// The nodes a run line says ran: `... 2 ran [closed, carve], ...`.
fn ran(line: &str) -> BTreeSet<String> {
    let start = line.find(" ran [").expect("a run line") + " ran [".len();
    let end = start + line[start..].find(']').unwrap();
    line[start..end]
        .split(", ")
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .collect()
}

fn set(names: &[&str]) -> BTreeSet<String> {
    names.iter().map(|s| s.to_string()).collect()
}

#[test]
fn watch_reruns_exactly_the_nodes_whose_keys_changed() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = demo_copy(dir.path());
    let out = dir.path().join("out");
    let report = dir.path().join("report.json");
    let mut w = Watch::start(
        &dir.path().join("cache"),
        &recipe,
        &[
            "--out",
            out.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ],
    );
    let first = w.run_line(1);
    assert_eq!(ran(&first).len(), 6, "{first}");
    w.wait_for("the watching line", |l| l.starts_with("[watch] watching 2 files"));
    assert!(out.join("carve.png").exists());

    // a parameter: that node and what depends on it
    edit(&recipe, "radius = 1.0", "radius = 1.5");
    let second = w.run_line(2);
    assert_eq!(ran(&second), set(&["closed", "carve"]), "{second}");
    assert!(second.contains("first node started"), "{second}");
    let json = read_json(&report);
    assert_eq!(
        (json["ran"].as_u64(), json["watch"]["run"].as_u64()),
        (Some(2), Some(2))
    );

    // saves that change nothing, atomic or in place, run nothing
    let text = std::fs::read_to_string(&recipe).unwrap();
    save(&recipe, &text);
    std::fs::write(&recipe, &text).unwrap();
    let quiet = w.lines_during(Duration::from_millis(700));
    assert!(quiet.iter().all(|l| !l.starts_with("[watch] run")), "{quiet:?}");

    // a comment changes the text but no key
    save(&recipe, &format!("{text}\n# a note\n"));
    let third = w.run_line(3);
    assert!(ran(&third).is_empty(), "{third}");

    // a burst of saves: one run, of the last state
    let text = std::fs::read_to_string(&recipe).unwrap();
    for level in ["0.40", "0.41", "0.42", "0.43", "0.44", "0.42"] {
        save(
            &recipe,
            &text.replacen("level = 0.45", &format!("level = {level}"), 1),
        );
    }
    let fourth = w.run_line(4);
    assert!(ran(&fourth).contains("dark"), "{fourth}");
    assert!(
        ran(&fourth).is_subset(&set(&["dark", "closed", "carve"])),
        "{fourth}"
    );
    let after = w.lines_during(Duration::from_millis(800));
    assert!(after.iter().all(|l| !l.starts_with("[watch] run")), "{after:?}");
    let json = read_json(&report);
    assert_eq!(report_node(&json, "dark")["status"], "ran");

    // a file the recipe reads: everything downstream of it
    std::fs::copy(
        repo().join("tests/golden/inputs/cat-96x64.png"),
        dir.path().join("assets/.new.png"),
    )
    .unwrap();
    std::fs::rename(
        dir.path().join("assets/.new.png"),
        dir.path().join("assets/skimage_chelsea_cat.png"),
    )
    .unwrap();
    let line = w.run_line(5);
    assert_eq!(ran(&line).len(), 6, "{line}");
    let carve = std::fs::read(out.join("carve.png")).unwrap();

    // an invalid edit: the errors `check` prints, the watcher stays, the outputs stay
    edit(&recipe, "level = 0.42", "level = 2.5");
    let err = w.wait_for("the diagnostics", |l| l.contains("out of range"));
    assert!(
        err.contains("demo.toml:") && err.contains("node \"dark\""),
        "{err}"
    );
    w.wait_for("the still-watching line", |l| l.contains("still watching"));
    std::thread::sleep(Duration::from_millis(200));
    w.assert_alive();
    assert_eq!(std::fs::read(out.join("carve.png")).unwrap(), carve);

    // and the next good edit runs again
    edit(&recipe, "level = 2.5", "level = 0.3");
    let line = w.wait_for("a run after the fix", |l| l.starts_with("[watch] run"));
    assert!(ran(&line).contains("dark"), "{line}");
    assert_ne!(std::fs::read(out.join("carve.png")).unwrap(), carve);
}

#[test]
fn watch_follows_the_recipes_a_recipe_extends() {
    let dir = tempfile::tempdir().unwrap();
    let base = demo_copy(dir.path());
    let child = dir.path().join("ablation").join("no-blur.toml");
    std::fs::create_dir_all(child.parent().unwrap()).unwrap();
    std::fs::write(
        &child,
        "extends = \"../demo.toml\"\n[nodes.dark]\nmap = \"gray\"\n",
    )
    .unwrap();
    let mut w = Watch::start(&dir.path().join("cache"), &child, &[]);
    w.run_line(1);
    w.wait_for("the watching line", |l| l.starts_with("[watch] watching 3 files"));
    edit(&base, "operation = \"open\"", "operation = \"erode\"");
    let line = w.run_line(2);
    assert_eq!(ran(&line), set(&["carve"]), "{line}");
    // an extends chain that breaks and heals
    edit(&child, "../demo.toml", "../missing.toml");
    w.wait_for("the diagnostics", |l| l.contains("cannot read recipe"));
    edit(&child, "../missing.toml", "../demo.toml");
    let line = w.run_line(3);
    assert!(ran(&line).is_empty(), "{line}");
}

/// A change while a run is in progress: the run is cancelled (nodes not started yet are
/// skipped), the new state runs, and the store ends up holding exactly what a fresh run of
/// the final recipe computes.
/// Blurs chained after the demo's: a run of seconds.
const CHAIN: usize = 60;

#[test]
fn a_change_during_a_run_cancels_it_and_never_leaves_a_wrong_result() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = demo_copy(dir.path());
    // a long chain after the demo: a run of a few seconds in a debug build
    let mut text = std::fs::read_to_string(&recipe).unwrap();
    let mut prev = "soft".to_string();
    for i in 0..CHAIN {
        text += &format!("\n[nodes.b{i}]\nkind = \"gaussian-blur\"\nmap = \"{prev}\"\nsigma = \"25 px\"\n");
        prev = format!("b{i}");
    }
    std::fs::write(&recipe, &text).unwrap();
    let cache = dir.path().join("cache");
    let mut w = Watch::start(&cache, &recipe, &[]);
    w.run_line(1);
    w.wait_for("the watching line", |l| l.starts_with("[watch] watching"));
    let started = Instant::now();
    edit(&recipe, "sigma = 0.5", "sigma = 0.6");
    std::thread::sleep(Duration::from_millis(300));
    edit(&recipe, "sigma = 0.6", "sigma = 0.7");
    let next = w.wait_for("a cancel or a run", |l| l.starts_with("[watch] run"));
    let took = started.elapsed();
    if next.contains("cancelled") {
        let line = w.run_line(2);
        let last = format!("b{}", CHAIN - 1);
        assert!(
            ran(&line).contains("soft") && ran(&line).contains(&last),
            "{line}"
        );
    } else {
        // only when the whole chain ran in under 300 ms: nothing to cancel then
        assert!(took < Duration::from_millis(400), "{next} after {took:?}");
    }
    w.lines_during(Duration::from_millis(300));
    eprintln!("{}", w.log.join("\n"));
    drop(w);
    let report = |cache: &Path| -> serde_json::Value {
        run_recipe(common::bin(), cache, &recipe, &cache.with_extension("json"), &[])
    };
    let watched = report(&cache);
    assert_eq!(watched["ran"], 0, "watch left the final state computed");
    let fresh = report(&dir.path().join("fresh-cache"));
    let outputs = |r: &serde_json::Value| -> Vec<serde_json::Value> {
        r["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n["outputs"].clone())
            .collect()
    };
    assert_eq!(outputs(&watched), outputs(&fresh));
}

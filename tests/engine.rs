//! The engine end to end, through the `stylfab` binary: incremental re-runs, early cutoff,
//! the store's self-healing, failures, determinism and concurrent use of one store.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

mod common;

use common::{demo, find, node_outputs, read_json, repo, report_node, stylfab};

/// Runs a recipe and returns the exit code, stderr and the JSON report.
fn run(cache: &Path, recipe: &Path, extra: &[&str]) -> (i32, String, Value) {
    let report = cache.with_extension("report.json");
    let mut args = vec![
        "run",
        recipe.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let out = stylfab(cache, &args);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let json = std::fs::read(&report)
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(Value::Null);
    let _ = std::fs::remove_file(&report);
    (out.status.code().unwrap_or(-1), stderr, json)
}

/// Node name -> status in a report.
fn statuses(report: &Value) -> BTreeMap<String, String> {
    report["nodes"]
        .as_array()
        .expect("a report with nodes")
        .iter()
        .map(|n| {
            (
                n["name"].as_str().unwrap().to_string(),
                n["status"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn ran(report: &Value) -> Vec<String> {
    statuses(report)
        .into_iter()
        .filter(|(_, s)| s == "ran")
        .map(|(n, _)| n)
        .collect()
}

#[test]
fn only_what_changed_runs_again() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let (code, err, first) = run(&cache, &demo(), &[]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(first["ran"], 6);
    assert_eq!(first["cached"], 0);
    let (_, _, second) = run(&cache, &demo(), &[]);
    assert_eq!(second["ran"], 0);
    assert_eq!(second["cached"], 6);
    assert_eq!(node_outputs(&first), node_outputs(&second));
    // a parameter change re-runs that node and what depends on it, nothing else
    let (_, _, third) = run(&cache, &demo(), &["--set", "closed.radius=1.5"]);
    assert_eq!(ran(&third), vec!["carve", "closed"]);
    // and going back is entirely cached: every intermediate result was kept
    let (_, _, fourth) = run(&cache, &demo(), &[]);
    assert_eq!(fourth["ran"], 0);
    // --force NODE re-runs only that node; the rest is cut off by its unchanged output
    let (_, _, fifth) = run(&cache, &demo(), &["--force", "gray"]);
    assert_eq!(ran(&fifth), vec!["gray"]);
    let (_, _, sixth) = run(&cache, &demo(), &["--force"]);
    assert_eq!(sixth["ran"], 6);
}

#[test]
fn unchanged_output_stops_the_rerun_early() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    // 0.1 px and 0.3 px both round to the one-pixel disk: the output bytes are the same
    let (code, err, _) = run(&cache, &demo(), &["--set", "closed.radius=0.1 px"]);
    assert_eq!(code, 0, "{err}");
    let (_, _, second) = run(&cache, &demo(), &["--set", "closed.radius=0.3 px"]);
    assert_eq!(ran(&second), vec!["closed"], "carve must be cut off");
    assert_eq!(statuses(&second)["carve"], "cached");
}

#[test]
fn the_report_has_the_documented_shape() {
    let dir = tempfile::tempdir().unwrap();
    let (_, _, report) = run(&dir.path().join("cache"), &demo(), &[]);
    for field in ["recipe", "ran", "cached", "total_ms", "nodes"] {
        assert!(report.get(field).is_some(), "report lacks {field}");
    }
    let gray = report_node(&report, "gray");
    assert_eq!(gray["kind"], "grayscale");
    assert_eq!(gray["inputs"], serde_json::json!(["photo"]));
    assert_eq!(gray["key"].as_str().unwrap().len(), 64);
    assert_eq!(gray["outputs"]["gray"].as_str().unwrap().len(), 64);
    assert!(gray["ms"].as_f64().unwrap() >= 0.0);
}

fn store_files(cache: &Path, sub: &str) -> Vec<PathBuf> {
    fn walk(d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out);
            } else {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(&cache.join(sub), &mut out);
    out.sort();
    out
}

#[test]
fn damaged_store_entries_are_never_used() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let (_, _, clean) = run(&cache, &demo(), &[]);
    // flip one byte in every object: sizes match, so only hash verification can notice
    for obj in store_files(&cache, "objects") {
        let mut b = std::fs::read(&obj).unwrap();
        let mid = b.len() / 2;
        b[mid] ^= 0x55;
        std::fs::write(&obj, b).unwrap();
    }
    let out = dir.path().join("out");
    let (code, err, healed) = run(&cache, &demo(), &["--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(node_outputs(&clean), node_outputs(&healed));
    assert!(out.join("carve.png").exists());
    // after healing, the store verifies
    let (_, _, again) = run(&cache, &demo(), &["--out", out.to_str().unwrap()]);
    assert_eq!(again["ran"], 0);
    // truncated objects and records are caught before anything is read
    for f in store_files(&cache, "objects")
        .into_iter()
        .chain(store_files(&cache, "nodes"))
    {
        let b = std::fs::read(&f).unwrap();
        std::fs::write(&f, &b[..b.len() / 3]).unwrap();
    }
    let (code, err, truncated) = run(&cache, &demo(), &[]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(truncated["ran"], 6);
    assert_eq!(node_outputs(&clean), node_outputs(&truncated));
}

#[test]
fn a_failing_node_skips_its_dependents_and_spares_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("broken.png"),
        b"\x89PNG\r\n\x1a\nthis is not a png",
    )
    .unwrap();
    std::fs::copy(
        repo().join("tests/golden/inputs/cat-96x64.png"),
        dir.path().join("cat.png"),
    )
    .unwrap();
    let recipe = dir.path().join("r.toml");
    std::fs::write(
        &recipe,
        r#"
[nodes.bad]
kind = "load-image"
path = "broken.png"

[nodes.bad-gray]
kind = "grayscale"
image = "bad"

[nodes.good]
kind = "load-image"
path = "cat.png"

[nodes.good-gray]
kind = "grayscale"
image = "good"
"#,
    )
    .unwrap();
    let cache = dir.path().join("cache");
    let (code, err, report) = run(&cache, &recipe, &[]);
    assert_eq!(code, 1);
    assert!(err.contains("node \"bad\" (load-image) failed"), "{err}");
    assert!(err.contains("broken.png"), "the error names the file: {err}");
    let s = statuses(&report);
    assert_eq!((s["bad"].as_str(), s["bad-gray"].as_str()), ("failed", "skipped"));
    assert_eq!((s["good"].as_str(), s["good-gray"].as_str()), ("ran", "ran"));
    // the healthy branch was cached; the failure was not
    let (code, _, again) = run(&cache, &recipe, &[]);
    assert_eq!(code, 1);
    let s = statuses(&again);
    assert_eq!(
        (s["good"].as_str(), s["good-gray"].as_str()),
        ("cached", "cached")
    );
    assert_eq!(s["bad"], "failed");
}

#[test]
fn outputs_do_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let (_, _, one) = run(&dir.path().join("c1"), &demo(), &["--jobs", "1"]);
    let (_, _, two) = run(&dir.path().join("c2"), &demo(), &["--jobs", "2"]);
    assert_eq!(one["ran"], 6);
    assert_eq!(node_outputs(&one), node_outputs(&two));
}

#[test]
fn two_processes_share_one_store() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let spawn = |i: usize| {
        let report = dir.path().join(format!("r{i}.json"));
        let child = common::command(common::bin(), &cache)
            .args([
                "run",
                demo().to_str().unwrap(),
                "--report",
                report.to_str().unwrap(),
            ])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        (child, report)
    };
    let procs: Vec<_> = (0..4).map(spawn).collect();
    let mut reports = Vec::new();
    for (child, report) in procs {
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        reports.push(read_json(&report));
    }
    for r in &reports[1..] {
        assert_eq!(node_outputs(r), node_outputs(&reports[0]));
    }
    let (_, _, after) = run(&cache, &demo(), &[]);
    assert_eq!(after["ran"], 0, "the store holds every result intact");
}

#[test]
fn extends_writes_an_ablation_in_a_few_lines() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    run(&cache, &demo(), &[]);
    let (code, err, ablation) = run(&cache, &repo().join("recipes/demo-no-blur.toml"), &[]);
    assert_eq!(code, 0, "{err}");
    // photo, gray and the unused blur are shared; the rewired threshold and its chain run
    assert_eq!(ran(&ablation), vec!["carve", "closed", "dark"]);
}

#[test]
fn plan_says_why_a_node_will_run() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    run(&cache, &demo(), &[]);
    let out = stylfab(
        &cache,
        &["plan", demo().to_str().unwrap(), "--set", "closed.radius=1.5"],
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("run     closed (morphology): radius 1 mm -> 1.5 mm"),
        "{text}"
    );
    assert!(text.contains("run?    carve"), "{text}");
    assert!(text.contains("cached  gray"), "{text}");
}

#[test]
fn gc_keeps_exactly_what_a_recipe_uses() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    run(&cache, &demo(), &["--set", "closed.radius=2"]);
    run(&cache, &demo(), &[]);
    // gc spares what was written within its clock slack (20 ms) before it began, and the
    // second run (two small nodes) can take less than that
    std::thread::sleep(std::time::Duration::from_millis(100));
    let before = store_files(&cache, "nodes").len();
    let out = stylfab(&cache, &["cache", "gc", demo().to_str().unwrap()]);
    assert!(out.status.success());
    let after = store_files(&cache, "nodes").len();
    assert_eq!((before, after), (8, 6));
    let (_, _, report) = run(&cache, &demo(), &[]);
    assert_eq!(report["ran"], 0);
    let out = stylfab(&cache, &["cache", "clean"]);
    assert!(out.status.success());
    assert!(store_files(&cache, "objects").is_empty());
}

#[test]
fn out_writes_files_a_person_opens() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let (code, err, _) = run(
        &dir.path().join("cache"),
        &demo(),
        &["--out", out.to_str().unwrap()],
    );
    assert_eq!(code, 0, "{err}");
    let photo = image::open(out.join("photo.png")).unwrap();
    assert_eq!((photo.width(), photo.height()), (451, 300));
    let gray = image::open(out.join("gray.png")).unwrap();
    assert_eq!(gray.color(), image::ColorType::L16, "float maps are 16-bit gray");
    let mask = image::open(out.join("carve.png")).unwrap().into_luma8();
    assert!(
        mask.pixels().all(|p| p.0[0] == 0 || p.0[0] == 255),
        "masks are black and white"
    );
}

#[test]
fn nodes_and_graph_describe_the_recipe() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let out = stylfab(&cache, &["nodes", "--json"]);
    let kinds: Value = serde_json::from_slice(&out.stdout).unwrap();
    let sigma = find(&find(&kinds, "kind", "gaussian-blur")["params"], "name", "sigma");
    assert_eq!(sigma["type"], "length");
    assert!(!sigma["doc"].as_str().unwrap().is_empty());
    let out = stylfab(&cache, &["graph", demo().to_str().unwrap()]);
    let dot = String::from_utf8(out.stdout).unwrap();
    assert!(dot.starts_with("digraph"));
    assert!(dot.contains("\"closed\" -> \"carve\""), "{dot}");
    let out = stylfab(&cache, &["nodes", "gausian-blur"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("did you mean \"gaussian-blur\""));
}

#[test]
fn the_word_auto_gives_a_parameter_back_to_its_node() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let recipe = repo().join("recipes/watercolor-cat.toml");
    let check = |set: &str| {
        let out = stylfab(&cache, &["check", recipe.to_str().unwrap(), "--set", set]);
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    // water-map chooses its threshold when unset: "auto" is that, a number the override
    for set in ["water.threshold=auto", "water.threshold=0.6"] {
        let (ok, err) = check(set);
        assert!(ok, "{set}: {err}");
    }
    // elsewhere "auto" is no value: palette.k has a default of its own
    let (ok, err) = check("palette.k=auto");
    assert!(
        !ok && err.contains("k: expected an integer, found a string"),
        "{err}"
    );
    let (ok, err) = check("water.threshold=oops");
    assert!(!ok && err.contains("threshold: expected a number"), "{err}");
}

//! Concurrency: 8 processes run overlapping recipes on one store at once while `cache gc`
//! runs beside them again and again. None may fail; no key may be computed twice (per-key
//! locks make a process wait for another computing the same key, then read its result);
//! gc must spare what the live runs write and still remove what no recipe uses; afterwards
//! the store verifies, every output equals a sequential run's and a second round is all
//! cached. `STYLFAB_CONCURRENCY_ROUNDS=N` (default 2) repeats it with fresh parameters.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde_json::Value;

mod common;

use common::{command, node_outputs, private_bin, read_json, run_recipe, stylfab_private};

const PROCESSES: usize = 8;

/// A base recipe (a real photo, gray, a chain of wide blurs every variant shares) and
/// `PROCESSES` variants that extend it: pairs share a threshold, each has its own closing.
fn recipes(dir: &Path, round: usize) -> (Vec<PathBuf>, PathBuf) {
    let photo = Path::new(env!("CARGO_MANIFEST_DIR")).join("recipes/assets/sklearn_china_pagoda_lake.jpg");
    let mut base = format!(
        "[nodes.photo]\nkind = \"load-image\"\npath = {:?}\n\n[nodes.gray]\nkind = \"grayscale\"\nimage = \"photo\"\n",
        photo.to_str().unwrap()
    );
    let mut prev = "gray".to_string();
    for (i, sigma) in [60, 44, 72, 52].iter().enumerate() {
        let name = format!("blur{i}");
        // the round changes the first blur, so every key of a round is new
        let sigma = if i == 0 { sigma + round } else { *sigma };
        base += &format!(
            "\n[nodes.{name}]\nkind = \"gaussian-blur\"\nmap = \"{prev}\"\nsigma = \"{sigma} px\"\n"
        );
        prev = name;
    }
    base +=
        &format!("\n[nodes.dark]\nkind = \"threshold\"\nmap = \"{prev}\"\nlevel = 0.5\nkeep = \"below\"\n");
    base += "\n[nodes.closed]\nkind = \"morphology\"\nmask = \"dark\"\noperation = \"close\"\nradius = \"2 px\"\n";
    base += "\n[nodes.carved]\nkind = \"morphology\"\nmask = \"closed\"\noperation = \"open\"\nradius = \"3 px\"\n";
    let base_path = dir.join(format!("base-{round}.toml"));
    std::fs::write(&base_path, base).unwrap();
    let variant = |name: &str, level: f64, radius: usize, extra: &str| {
        let path = dir.join(format!("{name}-{round}.toml"));
        let text = format!(
            "extends = \"base-{round}.toml\"\n[nodes.dark]\nlevel = {level}\n[nodes.closed]\nradius = \"{radius} px\"\n{extra}"
        );
        std::fs::write(&path, text).unwrap();
        path
    };
    let variants = (0..PROCESSES)
        .map(|i| variant(&format!("v{i}"), 0.3 + 0.1 * (i / 2) as f64, 2 + i % 2 * 3, ""))
        .collect();
    // one that no gc keeps, sharing only the photo and gray: its own nodes must go
    (
        variants,
        variant("stale", 0.9, 9, "[nodes.blur0]\nsigma = \"7 px\"\n"),
    )
}

fn nodes(r: &Value) -> &Vec<Value> {
    r["nodes"].as_array().unwrap()
}

fn run(cache: &Path, recipe: &Path, report_path: &Path) -> Value {
    run_recipe(&private_bin(), cache, recipe, report_path, &[])
}

#[test]
fn eight_processes_and_gc_share_one_store() {
    let rounds = std::env::var("STYLFAB_CONCURRENCY_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2usize);
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let (mut total_ran, mut total_distinct, mut total_gcs, mut total_waits) = (0, 0, 0, 0usize);
    let started = Instant::now();
    for round in 0..rounds {
        let (variants, stale) = recipes(tmp.path(), round);
        // references, one after the other on a store of their own
        let reference = tmp.path().join(format!("reference-{round}"));
        let want: Vec<_> = variants
            .iter()
            .map(|v| node_outputs(&run(&reference, v, &tmp.path().join("ref.json"))))
            .collect();
        let stale_report = run(&cache, &stale, &tmp.path().join("stale.json"));
        let stale_keys: BTreeSet<String> = nodes(&stale_report)
            .iter()
            .map(|n| n["key"].as_str().unwrap().to_string())
            .collect();

        let done = AtomicBool::new(false);
        let mut gc_args: Vec<String> = ["cache", "gc", "--grace", "0"].map(String::from).to_vec();
        gc_args.extend(variants.iter().map(|v| v.to_str().unwrap().to_string()));
        let (reports, gcs) = std::thread::scope(|s| {
            let gc = s.spawn(|| {
                let mut n = 0;
                while !done.load(Ordering::SeqCst) || n == 0 {
                    let args: Vec<&str> = gc_args.iter().map(String::as_str).collect();
                    let out = stylfab_private(&cache, &args);
                    assert!(
                        out.status.success(),
                        "gc failed: {}",
                        String::from_utf8_lossy(&out.stderr)
                    );
                    n += 1;
                }
                n
            });
            let children: Vec<_> = variants
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let path = tmp.path().join(format!("r{round}-{i}.json"));
                    let child = command(&private_bin(), &cache)
                        .args(["run", v.to_str().unwrap(), "--report", path.to_str().unwrap()])
                        .stdout(Stdio::null())
                        .stderr(Stdio::piped())
                        .spawn()
                        .unwrap();
                    (child, path)
                })
                .collect();
            let reports: Vec<Value> = children
                .into_iter()
                .map(|(child, path)| {
                    let out = child.wait_with_output().unwrap();
                    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
                    read_json(&path)
                })
                .collect();
            done.store(true, Ordering::SeqCst);
            (reports, gc.join().unwrap())
        });

        // nothing computed twice: every node that ran, ran in one process only
        let ran: Vec<&str> = reports
            .iter()
            .flat_map(nodes)
            .filter(|n| n["status"] == "ran")
            .map(|n| n["key"].as_str().unwrap())
            .collect();
        let distinct: BTreeSet<&str> = ran.iter().copied().collect();
        let all_keys: BTreeSet<&str> = reports
            .iter()
            .flat_map(nodes)
            .map(|n| n["key"].as_str().unwrap())
            .collect();
        // nodes whose result another process of this round computed (waited for or found)
        let waits = reports
            .iter()
            .flat_map(nodes)
            .filter(|n| n["status"] == "cached" && !stale_keys.contains(n["key"].as_str().unwrap()))
            .count();
        for (i, r) in reports.iter().enumerate() {
            assert_eq!(
                node_outputs(r),
                want[i],
                "variant {i} differs from its sequential run"
            );
        }
        // every key but the photo and gray the stale run stored first
        let new_keys: BTreeSet<&str> = all_keys
            .iter()
            .copied()
            .filter(|k| !stale_keys.contains(*k))
            .collect();
        assert_eq!(distinct, new_keys, "every new key was computed by someone");
        assert_eq!(ran.len(), distinct.len(), "keys computed more than once");

        // gc spared everything in use and removed what only the stale recipe had
        let out = stylfab_private(&cache, &gc_args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(out.status.success());
        let v = stylfab_private(&cache, &["cache", "verify"]);
        assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stdout));
        let records = String::from_utf8_lossy(&v.stdout).to_string();
        let count: usize = records
            .split(" objects, ")
            .nth(1)
            .unwrap()
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        let kept_stale = stale_keys
            .iter()
            .filter(|k| !all_keys.contains(k.as_str()))
            .count();
        assert!(kept_stale > 0);
        assert_eq!(count, all_keys.len(), "records after gc: those in use, no others");
        for (i, v) in variants.iter().enumerate() {
            let again = run(&cache, v, &tmp.path().join("again.json"));
            assert_eq!(again["ran"], 0, "variant {i}: gc removed a result in use");
            assert_eq!(node_outputs(&again), want[i]);
        }
        let r = run(&cache, &stale, &tmp.path().join("stale.json"));
        assert_eq!(
            r["ran"].as_u64().unwrap() as usize,
            kept_stale,
            "gc removed the stale recipe's own nodes"
        );
        eprintln!(
            "round {round}: {PROCESSES} processes, {} node runs over {} distinct keys ({} duplicates), \
             {} results read from another process, {gcs} gc runs beside them",
            ran.len(),
            distinct.len(),
            ran.len() - distinct.len(),
            waits
        );
        total_ran += ran.len();
        total_distinct += distinct.len();
        total_gcs += gcs;
        total_waits += waits;
    }
    eprintln!(
        "concurrency: {rounds} rounds of {PROCESSES} processes in {:.1} s: {total_ran} nodes computed \
         for {total_distinct} distinct keys ({} duplicates), {total_waits} results read from another \
         process, {total_gcs} gc runs beside them, 0 failures, store verified",
        started.elapsed().as_secs_f64(),
        total_ran - total_distinct
    );
    let _ = std::fs::remove_dir_all(private_bin().parent().unwrap());
}

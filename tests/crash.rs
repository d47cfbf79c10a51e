//! Crash safety: a long recipe is killed with SIGKILL at seeded random moments, hundreds of
//! times, on one store; after every kill the whole store must verify (`cache verify`),
//! every run that finished must have produced the reference outputs, gc must clear what the
//! killed processes left, and the next run must write files byte-identical to an
//! uninterrupted run's. `STYLFAB_CRASH_KILLS=2000` (default 200) runs the long version;
//! `STYLFAB_CRASH_SEED` changes the schedule.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Instant;

use serde_json::Value;

mod common;

use common::{command, private_bin, run_recipe, stylfab_private, try_node_outputs};

/// splitmix64: a small seeded generator, so the schedule of kills is the same every time.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn env_num(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A real photo through two branches of Gaussian blurs (wide ones take a while), thresholds
/// and morphology: 13 nodes, each writing a map or a mask of 800x534 samples.
fn long_recipe(dir: &Path) -> PathBuf {
    let photo = Path::new(env!("CARGO_MANIFEST_DIR")).join("recipes/assets/sklearn_china_pagoda_lake.jpg");
    let mut r = format!(
        "[nodes.photo]\nkind = \"load-image\"\npath = {:?}\n\n[nodes.gray]\nkind = \"grayscale\"\nimage = \"photo\"\n",
        photo.to_str().unwrap()
    );
    let mut prev = "gray".to_string();
    for (i, sigma) in [32, 20, 40, 24, 36, 28].iter().enumerate() {
        let name = format!("blur{i}");
        r += &format!(
            "\n[nodes.{name}]\nkind = \"gaussian-blur\"\nmap = \"{prev}\"\nsigma = \"{sigma} px\"\n"
        );
        prev = name;
    }
    r += &format!("\n[nodes.dark]\nkind = \"threshold\"\nmap = \"{prev}\"\nlevel = 0.4\nkeep = \"below\"\n");
    r += "\n[nodes.closed]\nkind = \"morphology\"\nmask = \"dark\"\noperation = \"close\"\nradius = \"6 px\"\n";
    r += "\n[nodes.soft]\nkind = \"gaussian-blur\"\nmap = \"gray\"\nsigma = \"3 px\"\n";
    r += "\n[nodes.light]\nkind = \"threshold\"\nmap = \"soft\"\nlevel = 0.6\n";
    r += "\n[nodes.opened]\nkind = \"morphology\"\nmask = \"light\"\noperation = \"open\"\nradius = \"4 px\"\n";
    let path = dir.join("long.toml");
    std::fs::write(&path, r).unwrap();
    path
}

/// The output hashes in a report, if the file is there and is one.
fn report_hashes(path: &Path) -> Option<BTreeMap<String, Value>> {
    let v: Value = serde_json::from_slice(&std::fs::read(path).ok()?).ok()?;
    try_node_outputs(&v)
}

fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect()
}

/// A `cache stats` figure by its label ("temp files").
fn stat(cache: &Path, label: &str) -> u64 {
    let out = String::from_utf8(stylfab_private(cache, &["cache", "stats"]).stdout).unwrap();
    let at = out.find(label).unwrap_or_else(|| panic!("no {label:?} in {out}"));
    out[..at]
        .split([' ', ','])
        .rev()
        .find(|w| !w.is_empty())
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn sigkill_at_random_moments_never_corrupts_the_store() {
    let target = env_num("STYLFAB_CRASH_KILLS", 200);
    let mut rng = Rng(env_num("STYLFAB_CRASH_SEED", 20261213));
    let tmp = tempfile::tempdir().unwrap();
    let recipe = long_recipe(tmp.path());
    let recipe_s = recipe.to_str().unwrap();

    // the reference: one uninterrupted run on a store of its own
    let reference = tmp.path().join("reference");
    let ref_out = tmp.path().join("ref-out");
    let ref_report = tmp.path().join("ref.json");
    run_recipe(
        &private_bin(),
        &reference,
        &recipe,
        &ref_report,
        &["--out", ref_out.to_str().unwrap()],
    );
    // how long a whole run takes: the quickest of three on fresh stores (others load the machine)
    let run_time = (0..3)
        .map(|i| {
            let t0 = Instant::now();
            let fresh = tmp.path().join(format!("timing-{i}"));
            assert!(stylfab_private(&fresh, &["run", recipe_s, "--jobs", "2"])
                .status
                .success());
            t0.elapsed()
        })
        .min()
        .unwrap();
    let want = report_hashes(&ref_report).unwrap();

    let cache = tmp.path().join("cache");
    let report = tmp.path().join("run.json");
    let started = Instant::now();
    let (mut kills, mut finished, mut verified_entries) = (0u64, 0u64, 0u64);
    let mut corrupt_found = Vec::new();
    let mut corrupt_served = Vec::new();
    let mut attempts = 0u64;
    let (mut temp_seen, mut temp_left) = (0u64, 0u64);
    while kills < target {
        attempts += 1;
        assert!(attempts < target * 10, "the runs keep finishing before the kill");
        // kill moments spread over a whole uninterrupted run, start-up included
        let delay = run_time.mul_f64(rng.unit());
        let _ = std::fs::remove_file(&report);
        let mut child = command(&private_bin(), &cache)
            .args([
                "run",
                recipe_s,
                "--jobs",
                "2",
                "--report",
                report.to_str().unwrap(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(delay);
        let completed = match child.try_wait().unwrap() {
            Some(status) => {
                // it finished first: what it served must be the reference
                assert!(
                    status.success(),
                    "an uninterrupted run on the crashed store failed"
                );
                finished += 1;
                if report_hashes(&report).as_ref() != Some(&want) {
                    corrupt_served.push(format!("run {attempts}: outputs differ from the reference"));
                }
                true
            }
            None => {
                child.kill().unwrap(); // SIGKILL
                child.wait().unwrap();
                kills += 1;
                false
            }
        };
        let v = stylfab_private(&cache, &["cache", "verify"]);
        let text = String::from_utf8_lossy(&v.stdout).to_string();
        if !v.status.success() {
            corrupt_found.push(format!("after attempt {attempts} ({delay:?}):\n{text}"));
        }
        // temp files a kill left mid-write (they stay until a gc or clean)
        let temps: u64 = text
            .rsplit("; ")
            .next()
            .and_then(|t| t.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or(0);
        temp_left += temps.saturating_sub(temp_seen);
        temp_seen = temps;
        verified_entries += text
            .split(": ")
            .nth(1)
            .map(|t| {
                t.split(' ')
                    .step_by(2)
                    .take(2)
                    .filter_map(|n| n.parse::<u64>().ok())
                    .sum()
            })
            .unwrap_or(0);
        if completed {
            // start again from nothing, alternating the two ways of emptying a store
            let how: &[&str] = if finished % 2 == 1 {
                &["cache", "clean"]
            } else {
                &["cache", "gc", "--grace", "0"]
            };
            assert!(stylfab_private(&cache, how).status.success());
            if how[1] == "gc" {
                let left = (stat(&cache, "temp files"), stat(&cache, "stale leases"));
                assert_eq!(
                    left,
                    (0, 0),
                    "gc must remove the temp files and leases killed runs left"
                );
            }
            temp_seen = 0;
        }
    }
    let kill_time = started.elapsed();

    // what the killed processes left: temp files, leases and key locks nobody holds
    let left = (
        stat(&cache, "temp files"),
        stat(&cache, "stale leases"),
        stat(&cache, "key locks"),
    );
    let gc = stylfab_private(&cache, &["cache", "gc", recipe_s]);
    assert!(gc.status.success());
    let after_gc = (
        stat(&cache, "temp files"),
        stat(&cache, "stale leases"),
        stat(&cache, "key locks"),
    );
    assert_eq!(after_gc, (0, 0, 0), "gc must remove what killed processes left");
    let v = stylfab_private(&cache, &["cache", "verify"]);
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stdout));

    // the next run writes exactly the files of an uninterrupted run
    let out_dir = tmp.path().join("out");
    run_recipe(
        &private_bin(),
        &cache,
        &recipe,
        &report,
        &["--out", out_dir.to_str().unwrap()],
    );
    assert_eq!(report_hashes(&report).unwrap(), want);
    let (got, expected) = (files(&out_dir), files(&ref_out));
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        expected.keys().collect::<Vec<_>>()
    );
    for (name, bytes) in &expected {
        assert!(got[name] == *bytes, "{name} differs from the uninterrupted run's");
    }

    eprintln!(
        "crash safety: {kills} SIGKILLs survived ({finished} runs finished first) in {:.1} s, one \
         uninterrupted run {:.0} ms; {verified_entries} store entries verified after the kills; \
         corrupt entries found {}, served {}; {temp_left} temp files left mid-write by kills; at \
         the end {} temp files, {} leases and {} key locks of killed runs, all removed by gc",
        kill_time.as_secs_f64(),
        run_time.as_secs_f64() * 1000.0,
        corrupt_found.len(),
        corrupt_served.len(),
        left.0,
        left.1,
        left.2
    );
    assert!(
        corrupt_found.is_empty(),
        "corrupt store entries:\n{}",
        corrupt_found.join("\n")
    );
    assert!(corrupt_served.is_empty(), "{}", corrupt_served.join("\n"));
    let _ = std::fs::remove_dir_all(private_bin().parent().unwrap());
}

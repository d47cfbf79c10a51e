//! The woodblock job end to end (`cargo bench --bench photo_to_cut`): an 800x534 photo (the
//! Summer Palace pagoda upscaled to the thesis' 800 px width) and its scribbles to the block
//! set, the cut files, the printing plan, the preview and `woodblock-check`, with
//! `recipes/woodblocks-pagoda.toml` at its defaults, through the `stylfab` binary from an
//! empty cache (the whole process, as a user runs it). Prints the median wall time of three
//! runs and the slowest nodes of the last. Goal (issue 15): under 4 s on 2 cores.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use image::imageops::FilterType;

fn main() {
    if std::env::args().any(|a| a == "--list") {
        println!("photo_to_cut: bench");
        return;
    }
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().expect("a temp dir");
    let (w, h) = (800, 534);
    let resized = |from: &str, to: &str, filter: FilterType| {
        image::open(repo.join(from))
            .unwrap()
            .resize_exact(w, h, filter)
            .to_rgb8()
            .save(dir.path().join(to))
            .unwrap();
    };
    resized(
        "recipes/assets/sklearn_china_pagoda_lake.jpg",
        "pagoda-800.png",
        FilterType::Lanczos3,
    );
    // nearest keeps the scribbles' flat colours
    resized(
        "recipes/assets/pagoda-scribbles.png",
        "pagoda-800-scribbles.png",
        FilterType::Nearest,
    );
    let recipe = dir.path().join("pagoda-800.toml");
    let base = repo.join("recipes/woodblocks-pagoda.toml");
    std::fs::write(
        &recipe,
        format!(
            "extends = {:?}\n\n[nodes.photo]\npath = \"pagoda-800.png\"\n\n[nodes.scribbles]\npath = \"pagoda-800-scribbles.png\"\n",
            base.display().to_string()
        ),
    )
    .unwrap();
    let bin = env!("CARGO_BIN_EXE_stylfab");
    let mut times = Vec::new();
    let mut last = String::new();
    for i in 0..3 {
        let cache = dir.path().join(format!("cache-{i}"));
        let start = Instant::now();
        let out = Command::new(bin)
            .arg("--cache")
            .arg(&cache)
            .arg("run")
            .arg(&recipe)
            .output()
            .unwrap();
        times.push(start.elapsed());
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        last = String::from_utf8_lossy(&out.stderr).into_owned();
    }
    times.sort();
    let median: Duration = times[1];
    println!(
        "photo_to_cut: 800x534 photo to blocks, cut files, plan, preview and check, empty cache: {:.2} s (median of 3; goal 4 s)",
        median.as_secs_f64()
    );
    // "[i/n] ran <name> (<kind>) in <ms> ms"
    let mut nodes: Vec<(u64, String)> = last
        .lines()
        .filter_map(|l| {
            let rest = l.split_once("] ran ")?.1;
            let (name, ms) = rest.rsplit_once(" in ")?;
            Some((ms.trim_end_matches(" ms").parse().ok()?, name.to_string()))
        })
        .collect();
    nodes.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    for (ms, name) in nodes.iter().take(6) {
        println!("  {name}: {ms} ms");
    }
}

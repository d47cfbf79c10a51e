//! Watercolor analysis benchmarks (`cargo bench --bench watercolor`) on the thesis' photo
//! size: the Summer Palace photo upscaled to 800x534 with five scribbled regions. Each stage
//! runs in a fresh process (this binary re-invoked) so its peak memory can be read.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use stylfab_nodes::api::{ParamValue, Value};

#[path = "../tests/common/mod.rs"]
mod common;

use common::{file_param, print_width, repo};

const STAGES: [&str; 5] = ["palette", "color-map", "crf", "smoothness", "analysis"];

/// The photo and its scribbles at 800x534, PNG-encoded, and with a fifth region (the far shore).
fn inputs() -> (Vec<u8>, Vec<u8>) {
    let photo = image::open(repo().join("recipes/assets/sklearn_china_pagoda_lake.jpg")).unwrap();
    let photo = photo
        .resize_exact(800, 534, image::imageops::FilterType::Lanczos3)
        .to_rgb8();
    let scrib = image::open(repo().join("recipes/assets/pagoda-scribbles.png")).unwrap();
    let mut scrib = scrib
        .resize_exact(800, 534, image::imageops::FilterType::Nearest)
        .to_rgb8();
    for x in 420..620 {
        for y in 268..274 {
            scrib.put_pixel(x, y, image::Rgb([120, 120, 90]));
        }
    }
    let png = |img: &image::RgbImage| {
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    };
    (png(&photo), png(&scrib))
}

/// Runs a node kind with its default parameters and `set` on a print 200 mm wide (seed 1).
fn run(
    kind: &str,
    inputs: &[(&'static str, &Arc<Value>)],
    set: &[(&str, ParamValue)],
) -> BTreeMap<&'static str, Arc<Value>> {
    common::run_kind(kind, inputs, set, &print_width(200.0, 1))
}

fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Runs one stage after computing what it needs; prints its time and peak memory.
fn stage(name: &str) {
    let (photo_png, scrib_png) = inputs();
    let photo = run(
        "load-image",
        &[],
        &[("path", file_param(&photo_png, "photo.png"))],
    )["image"]
        .clone();
    let scribbles = || {
        run(
            "scribbles",
            &[("image", &photo)],
            &[("path", file_param(&scrib_png, "scribbles.png"))],
        )["scribbles"]
            .clone()
    };
    let timed = |f: &dyn Fn()| {
        reset_peak();
        let base = peak_rss_mb();
        let t = Instant::now();
        f();
        (t.elapsed().as_secs_f64(), peak_rss_mb() - base)
    };
    let (secs, mb) = match name {
        "palette" => timed(&|| {
            run("palette", &[("image", &photo)], &[("k", ParamValue::Int(5))]);
        }),
        "color-map" => {
            let palette = run("palette", &[("image", &photo)], &[])["palette"].clone();
            timed(&|| {
                run("color-map", &[("image", &photo), ("palette", &palette)], &[]);
            })
        }
        "crf" => {
            let s = scribbles();
            timed(&|| {
                run("crf", &[("image", &photo), ("scribbles", &s)], &[]);
            })
        }
        "smoothness" => timed(&|| {
            run("smoothness", &[("image", &photo)], &[]);
        }),
        _ => timed(&|| {
            let palette = run("palette", &[("image", &photo)], &[])["palette"].clone();
            run("color-map", &[("image", &photo), ("palette", &palette)], &[]);
            let s = scribbles();
            let semantic = run("crf", &[("image", &photo), ("scribbles", &s)], &[])["labels"].clone();
            let smooth = run("smoothness", &[("image", &photo)], &[])["smoothness"].clone();
            run(
                "water-map",
                &[("smoothness", &smooth), ("regions", &semantic)],
                &[],
            );
        }),
    };
    println!("{name:<11} {:>8.0} ms {:>8.0} MB", secs * 1e3, mb);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--stage") {
        stage(&args[i + 1]);
        return;
    }
    println!(
        "watercolor analysis, 800x534 photo, 5 regions ({} threads)",
        rayon::current_num_threads()
    );
    println!("{:<11} {:>11} {:>11}", "stage", "time", "peak extra");
    let exe = std::env::current_exe().unwrap();
    for s in STAGES {
        let out = std::process::Command::new(&exe)
            .args(["--stage", s])
            .output()
            .unwrap();
        print!("{}", String::from_utf8_lossy(&out.stdout));
        if !out.status.success() {
            eprintln!("{s} failed: {}", String::from_utf8_lossy(&out.stderr));
        }
    }
}

//! Woodblock benchmarks (`cargo bench --bench woodblocks`): the block set, the print plan and
//! the preview of the Summer Palace photo upscaled to the thesis' 800 px width (800x534),
//! printed 200 mm wide. The analysis upstream (palette, colour map) runs once and is not
//! timed; the water map is a stand-in (gray above 0.45: sky and lake wet), so the timing does
//! not depend on the smoothness and DenseCRF nodes. Goal: edges to preview under 1 s.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use stylfab_nodes::api::{ParamValue, Value};

#[path = "../tests/common/mod.rs"]
mod common;

use common::{file_param, print_width, repo};

/// Runs a node kind with its default parameters on a print 200 mm wide (seed 1).
fn run(kind: &str, inputs: &[(&'static str, &Arc<Value>)]) -> BTreeMap<&'static str, Arc<Value>> {
    common::run_kind(kind, inputs, &[], &print_width(200.0, 1))
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        println!("woodblocks: bench");
        return;
    }
    let photo = image::open(repo().join("recipes/assets/sklearn_china_pagoda_lake.jpg")).unwrap();
    let photo = photo
        .resize_exact(800, 534, image::imageops::FilterType::Lanczos3)
        .to_rgb8();
    let (w, h) = (photo.width(), photo.height());
    let mut png = std::io::Cursor::new(Vec::new());
    photo.write_to(&mut png, image::ImageFormat::Png).unwrap();
    let png = png.into_inner();
    let load = [("path", file_param(&png, "pagoda-800.png"))];
    let image = common::run_kind("load-image", &[], &load, &print_width(200.0, 1))["image"].clone();
    let palette = run("palette", &[("image", &image)])["palette"].clone();
    let colors = run("color-map", &[("image", &image), ("palette", &palette)])["labels"].clone();
    let gray = run("grayscale", &[("image", &image)])["gray"].clone();
    let level = [("level", ParamValue::Float(0.45))];
    let water =
        common::run_kind("threshold", &[("map", &gray)], &level, &print_width(200.0, 1))["mask"].clone();

    let mut totals = Vec::new();
    let mut per_stage: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let mut summary = String::new();
    for _ in 0..5 {
        let t0 = Instant::now();
        let mut time = |name: &'static str, t: Instant| {
            per_stage
                .entry(name)
                .or_default()
                .push(t.elapsed().as_secs_f64() * 1000.0);
        };
        let t = Instant::now();
        let edges = run("edges", &[("image", &image), ("water", &water)])["edges"].clone();
        time("edges", t);
        let t = Instant::now();
        let wet = run(
            "dilate",
            &[("colors", &colors), ("water", &water), ("edges", &edges)],
        )["blocks"]
            .clone();
        time("dilate", t);
        let t = Instant::now();
        let shading = run(
            "shading",
            &[("image", &image), ("colors", &colors), ("water", &water)],
        );
        time("shading", t);
        let t = Instant::now();
        let details = run(
            "details",
            &[
                ("image", &image),
                ("colors", &colors),
                ("water", &water),
                ("edges", &edges),
            ],
        )["details"]
            .clone();
        time("details", t);
        let t = Instant::now();
        let blocks = run(
            "blocks",
            &[
                ("water", &water),
                ("colors", &colors),
                ("palette", &palette),
                ("edges", &edges),
                ("wet", &wet),
                ("highlights", &shading["highlights"]),
                ("shadows", &shading["shadows"]),
                ("details", &details),
            ],
        );
        time("blocks", t);
        let t = Instant::now();
        let plan = run("print-plan", &[("blocks", &blocks["blocks"])])["plan"].clone();
        time("print-plan", t);
        let t = Instant::now();
        let _preview = run("preview", &[("inks", &blocks["inks"]), ("plan", &plan)]);
        time("preview", t);
        totals.push(t0.elapsed().as_secs_f64() * 1000.0);
        if let (Value::Layers(b), Value::Layers(i)) = (blocks["blocks"].as_ref(), blocks["inks"].as_ref()) {
            summary = format!("{} wood blocks, {} inks", b.len(), i.len());
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "woodblocks on {w}x{h} px ({summary}), median of 5, {} threads:",
        rayon::current_num_threads()
    );
    for (name, v) in per_stage.iter_mut() {
        println!("  {name:<11} {:8.1} ms", median(v));
    }
    println!("  total       {:8.1} ms (goal < 1000 ms)", median(&mut totals));
}

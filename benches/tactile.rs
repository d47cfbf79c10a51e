//! Tactile benchmarks (`cargo bench --bench tactile`): (1) parts + skeleton + cameras on the
//! 179k-triangle chess board from the shared meshes (goal < 2 s; skipped with a message when
//! `/work/shared/data/meshes` is absent), (2) layout + sections + composite (+ baseline) on the
//! generated chess set (20 parts, about 50k triangles, `chess_set` in
//! nodes/examples/demo_objects/main.rs, built in memory; goal < 1 s). The stages upstream of what
//! is timed run once, untimed. A node kind that is not registered yet is skipped, named.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use stylfab_nodes::api::{Context, FileInput, Inputs, ParamValue, Params, PrintSize, Value};

#[path = "../nodes/examples/demo_objects/main.rs"]
#[allow(dead_code)]
mod demo_objects;

/// The braille paper of the tactile recipes, so composite maps the sheet 1:1.
const PAPER_MM: (f64, f64) = (279.4, 292.1);

type Values = BTreeMap<String, Arc<Value>>;

/// Runs a kind with default parameters (plus `set`), feeding each input port the value of the
/// same name from `values`, and adds its outputs to `values` as `<port>` (the default output
/// also under the kind's name). `None` when the kind is not registered.
fn run(kind: &str, values: &mut Values, set: &[(&str, ParamValue)]) -> Option<f64> {
    let Some(k) = stylfab_nodes::find(kind) else {
        println!("  {kind:<13} skipped: no node kind {kind:?} registered yet");
        return None;
    };
    let mut params = k.default_params();
    for (name, v) in set {
        params.insert(name.to_string(), v.clone());
    }
    let mut ins = BTreeMap::new();
    for port in k.inputs {
        match values.get(port.name) {
            Some(v) => {
                ins.insert(port.name, v.clone());
            }
            None => {
                println!("  {kind:<13} skipped: no value for its input {:?}", port.name);
                return None;
            }
        }
    }
    let ctx = Context {
        print: Some(PrintSize {
            width_mm: Some(PAPER_MM.0),
            height_mm: Some(PAPER_MM.1),
        }),
        seed: 1,
        ..Context::default()
    };
    let t = Instant::now();
    let out =
        (k.run)(&Inputs::new(ins), &Params::new(params), &ctx).unwrap_or_else(|e| panic!("{kind}: {e}"));
    let ms = t.elapsed().as_secs_f64() * 1000.0;
    let default = k.outputs[0].name;
    for (port, v) in out {
        let v = Arc::new(v);
        if port == default {
            values.insert(kind.to_string(), v.clone());
        }
        values.insert(port.to_string(), v);
    }
    Some(ms)
}

fn load(values: &mut Values, name: &str, bytes: Vec<u8>) {
    let file = FileInput {
        path: name.to_string(),
        hash: blake3::hash(&bytes).to_hex().to_string(),
        bytes: Arc::new(bytes),
    };
    run("load-mesh", values, &[("path", ParamValue::File(file))]).expect("load-mesh is registered");
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs `stages` `rounds` times (each round from the same upstream values) and prints each
/// stage's median and the median total; stages that are not available are left out.
fn time_stages(upstream: &Values, stages: &[&str], rounds: usize, goal_ms: f64) {
    let mut per: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    let mut totals = Vec::new();
    let mut missing = Vec::new();
    for round in 0..rounds {
        let mut values = upstream.clone();
        let mut total = 0.0;
        for &stage in stages {
            if missing.contains(&stage) {
                continue;
            }
            match run(stage, &mut values, &[]) {
                Some(ms) => {
                    per.entry(stage).or_default().push(ms);
                    total += ms;
                }
                None => {
                    assert_eq!(round, 0, "{stage} vanished");
                    missing.push(stage);
                }
            }
        }
        totals.push(total);
    }
    for &stage in stages {
        if let Some(v) = per.remove(stage) {
            println!("  {stage:<13} {:8.1} ms", median(v));
        }
    }
    let done: Vec<&str> = stages.iter().copied().filter(|s| !missing.contains(s)).collect();
    println!(
        "  total         {:8.1} ms for {} (goal < {goal_ms:.0} ms)",
        median(totals),
        done.join(" + ")
    );
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        println!("tactile: bench");
        return;
    }
    let threads = rayon::current_num_threads();

    let board = std::path::Path::new("/work/shared/data/meshes/sketchfab_chess_board_179k.glb");
    match std::fs::read(board) {
        Err(_) => println!(
            "skipping the chess board: {} is absent (shared data outside the repository)",
            board.display()
        ),
        Ok(bytes) => {
            let mut values = Values::new();
            load(&mut values, "sketchfab_chess_board_179k.glb", bytes);
            if let Value::Mesh(m) = values["mesh"].as_ref() {
                println!(
                    "chess board (sketchfab, {} triangles, {} parts), median of 3, {threads} threads:",
                    m.triangles.len(),
                    m.part_names.len()
                );
            }
            time_stages(&values, &["parts", "skeleton", "cameras"], 3, 2000.0);
        }
    }

    let parts = demo_objects::chess_set();
    let text = demo_objects::obj_text("chess-set", &parts);
    let mut values = Values::new();
    load(&mut values, "chess-set.obj", text.into_bytes());
    let faces: usize = parts.iter().map(|p| p.triangle_count()).sum();
    println!(
        "generated chess set ({} parts, {faces} triangles), upstream once, untimed:",
        parts.len()
    );
    for stage in ["parts", "skeleton", "cameras"] {
        if let Some(ms) = run(stage, &mut values, &[]) {
            println!("  ({stage:<11} {ms:8.1} ms)");
        }
    }
    println!("median of 5, {threads} threads:");
    time_stages(&values, &["layout", "sections", "composite"], 5, 1000.0);
    println!("the baseline sheet (for comparison), median of 5:");
    time_stages(&values, &["baseline"], 5, 1000.0);
}

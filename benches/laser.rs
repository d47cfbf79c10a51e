//! Laser-export benchmarks (`cargo bench --bench laser`): (a) tracing a full-size woodblock
//! mask, 200 x 150 mm at 170 dots/cm (3400 x 2550 px), made by thresholding a real photo;
//! (b) exporting a whole print's block set (8 blocks of 800 x 600 px, the thesis' scale, a
//! 200 x 150 mm print on the default 210 x 160 mm blocks): SVG, PDF, 170 dots/cm rasters,
//! the jig and the rule checks.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ndarray::Array2;
use stylfab_nodes::api::{Context, Inputs, Layer, ParamValue, Params, PrintSize, Value};
use stylfab_nodes::trace::{self, TraceOptions};

/// The luminance of the photo resampled (bilinear) to `w` x `h`.
fn photo_gray(w: u32, h: u32) -> Array2<f32> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("recipes/assets/skimage_chelsea_cat.png");
    let img = image::open(&path).expect("the cat photo").to_luma8();
    let img = image::imageops::resize(&img, w, h, image::imageops::FilterType::Triangle);
    Array2::from_shape_fn((h as usize, w as usize), |(y, x)| {
        img.get_pixel(x as u32, y as u32)[0] as f32 / 255.0
    })
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    // (a) tracing a full-size block mask
    let gray = photo_gray(3400, 2550);
    let mask = gray.mapv(|v| v < 0.45);
    let opts = TraceOptions {
        turdsize: 0.125 * 17.0 * 17.0,
        ..TraceOptions::default()
    };
    let mut times = Vec::new();
    let mut outlines = 0;
    for _ in 0..3 {
        let t = Instant::now();
        let out = trace::trace(&mask, &opts);
        times.push(t.elapsed());
        outlines = out.len();
    }
    println!(
        "trace 3400x2550 px block mask: {:.0} ms median of 3 ({outlines} outlines)",
        median(times).as_secs_f64() * 1000.0
    );

    // (b) a whole print's block set: 8 layers at the thesis' 800 x 600 px
    let gray = photo_gray(800, 600);
    let layers: Vec<Layer> = (0..8)
        .map(|i| {
            let level = 0.2 + 0.08 * i as f32;
            Layer {
                name: format!("block {}", i + 1),
                mask: gray.mapv(|v| v < level),
                meta: serde_json::json!({"role": if i == 7 { "detail" } else { "wet" }}),
            }
        })
        .collect();
    let kind = stylfab_nodes::find("laser-export").expect("registered");
    let params = Params::new(
        kind.params
            .iter()
            .map(|p| (p.name.to_string(), p.default_value().expect("defaults")))
            .collect::<BTreeMap<String, ParamValue>>(),
    );
    let inputs = Inputs::new(BTreeMap::from([("layers", Arc::new(Value::Layers(layers)))]));
    let ctx = Context {
        print: Some(PrintSize {
            width_mm: Some(200.0),
            height_mm: Some(150.0),
        }),
        seed: 0,
        ..Context::default()
    };
    let mut times = Vec::new();
    let mut bytes = 0;
    for _ in 0..3 {
        let t = Instant::now();
        let out = (kind.run)(&inputs, &params, &ctx).expect("export runs");
        times.push(t.elapsed());
        bytes = match (&out["svg"], &out["pdf"]) {
            (Value::Vector(s), Value::Document(d)) => s.len() + d.bytes.len(),
            _ => 0,
        };
    }
    println!(
        "export 8 blocks (800x600 px, 200x150 mm, 170 dots/cm rasters, checks): {:.0} ms median of 3 ({} kB of SVG + PDF)",
        median(times).as_secs_f64() * 1000.0,
        bytes / 1000
    );
}

//! A timing probe of `composite` on a generated many-part object (ignored by default: run it by name).

use super::*;
use crate::kinds::layout::tests::{cameras, graph, run_layout};
use std::sync::Arc;
use std::time::Instant;

/// A UV sphere of `2 * seg * (rings - 1)` triangles.
fn sphere(m: &mut Mesh, part: u32, c: [f32; 3], r: f32, seg: usize, rings: usize) {
    let base = m.vertices.len() as u32;
    for i in 0..=rings {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        for j in 0..seg {
            let ph = 2.0 * std::f32::consts::PI * j as f32 / seg as f32;
            m.vertices.push([
                c[0] + r * th.sin() * ph.cos(),
                c[1] + r * th.sin() * ph.sin(),
                c[2] + r * th.cos(),
            ]);
        }
    }
    let at = |i: usize, j: usize| base + (i * seg + j % seg) as u32;
    for i in 0..rings {
        for j in 0..seg {
            if i > 0 {
                m.triangles.push([at(i, j), at(i + 1, j), at(i, j + 1)]);
                m.triangle_parts.push(part);
            }
            if i + 1 < rings {
                m.triangles.push([at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)]);
                m.triangle_parts.push(part);
            }
        }
    }
}

/// 20 spheres of 2,500 faces in a zig-zag chain, 40 sections of 64 points each: layout and
/// composite at 10 px/mm on braille paper. `cargo test --release -p stylfab-nodes --lib
/// composite_speed -- --ignored --nocapture`.
#[test]
#[ignore]
fn composite_speed() {
    let mut m = Mesh {
        vertices: vec![],
        triangles: vec![],
        triangle_parts: vec![],
        part_names: vec![],
    };
    let mut centers = Vec::new();
    let mut names = Vec::new();
    for k in 0..20 {
        let c = [(k % 5) as f32 * 1.6, (k / 5) as f32 * 0.7, (k / 5) as f32 * 1.5];
        sphere(&mut m, k as u32, c, 1.0, 50, 26);
        m.part_names.push(format!("ball-{k:02}"));
        centers.push(c.map(|x| x as f64));
        names.push(format!("ball-{k:02}"));
    }
    let names_ref: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    let edges: Vec<(usize, usize, [f64; 3])> = (1..20)
        .map(|k| {
            let (a, b) = (centers[k - 1], centers[k]);
            (k - 1, k, [0, 1, 2].map(|i| 0.5 * (a[i] + b[i])))
        })
        .collect();
    let g = graph(&names_ref, &centers, &edges);
    let dirs: Vec<([f64; 3], [f64; 3])> = (0..20)
        .map(|k| ([0.1 * k as f64 - 1.0, 1.0, -0.2], [0.0, 0.0, 1.0]))
        .collect();
    let c = cameras(&names_ref, &centers, &dirs);
    eprintln!("{} faces", m.triangles.len());
    let t = Instant::now();
    let Value::Data(l) = run_layout(&m, &g, &c, &[]).unwrap().remove("layout").unwrap() else {
        panic!()
    };
    eprintln!("layout: {:.3} s", t.elapsed().as_secs_f64());
    let circle = |y: f64| -> Json {
        let r = (1.0 - y * y).max(0.0).sqrt();
        let pts: Vec<[f64; 2]> = (0..64)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 64.0;
                [r * a.cos(), y + 0.3 * r * a.sin()]
            })
            .collect();
        json!([pts])
    };
    let sections = json!({"parts": names.iter().map(|n| json!({"name": n, "sections":
        (0..40).map(|i| json!({"loops": circle(-0.95 + 1.9 * i as f64 / 39.0)})).collect::<Vec<_>>()})).collect::<Vec<_>>()});
    let inputs = Inputs::new(BTreeMap::from([
        ("mesh", Arc::new(Value::Mesh(m.clone()))),
        ("cameras", Arc::new(Value::Data(c.clone()))),
        ("layout", Arc::new(Value::Data(l.clone()))),
        ("sections", Arc::new(Value::Data(sections))),
    ]));
    let p = Params::new(KIND.default_params());
    for _ in 0..3 {
        let t = Instant::now();
        let out = (KIND.run)(&inputs, &p, &Context::default()).unwrap();
        let Value::Mask(s) = &out["sheet"] else { panic!() };
        eprintln!(
            "composite: {:.3} s, {:?} px, {} raised",
            t.elapsed().as_secs_f64(),
            s.dim(),
            s.iter().filter(|&&b| b).count()
        );
    }
}

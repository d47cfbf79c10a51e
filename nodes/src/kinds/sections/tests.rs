//! Tests of `sections`: cuts along the skeleton, their flattening and the crossing count.

use super::*;
use std::collections::BTreeMap;
use std::sync::Arc;

/// A capped cylinder of radius `r` from `a` to `b` (n sides, `rings` rings) added to `m` as
/// part `part`.
fn cylinder(m: &mut Mesh, part: u32, a: DVec3, b: DVec3, r: f64, n: u32, rings: u32) {
    let axis = (b - a).normalize();
    let u = any_orthogonal(axis);
    let w = axis.cross(u);
    let base = m.vertices.len() as u32;
    let put = |m: &mut Mesh, p: DVec3| m.vertices.push(p.as_vec3().to_array());
    for k in 0..=rings {
        let c = a.lerp(b, k as f64 / rings as f64);
        for i in 0..n {
            let t = i as f64 / n as f64 * std::f64::consts::TAU;
            put(m, c + (u * t.cos() + w * t.sin()) * r);
        }
    }
    put(m, a);
    put(m, b);
    let id = |k: u32, i: u32| base + k * n + i % n;
    let (ca, cb) = (base + (rings + 1) * n, base + (rings + 1) * n + 1);
    let mut tris = Vec::new();
    for k in 0..rings {
        for i in 0..n {
            tris.push([id(k, i), id(k, i + 1), id(k + 1, i + 1)]);
            tris.push([id(k, i), id(k + 1, i + 1), id(k + 1, i)]);
        }
    }
    for i in 0..n {
        tris.push([ca, id(0, i + 1), id(0, i)]);
        tris.push([cb, id(rings, i), id(rings, i + 1)]);
    }
    for t in tris {
        m.triangles.push(t);
        m.triangle_parts.push(part);
    }
}

fn empty() -> Mesh {
    Mesh {
        vertices: vec![],
        triangles: vec![],
        triangle_parts: vec![],
        part_names: vec![],
    }
}

fn settings() -> Settings {
    Settings {
        spacing_mm: 2.5,
        small_step: 0.001,
        min_loop_mm: 1.0,
        end_skip: 0.02,
        keep_all: false,
    }
}

fn front() -> View {
    // from +y toward -y, z up
    View::new(DVec3::new(0.0, -1.0, 0.0), DVec3::Z, DVec3::ZERO)
}

fn run_one(m: &Mesh, polylines: Vec<Vec<DVec3>>, view: View, scale: f64, set: &Settings) -> Vec<Section> {
    let parts = vec![PartInput {
        triangles: (0..m.triangles.len() as u32).collect(),
        polylines,
        view,
    }];
    all_sections(m, &parts, scale, set).remove(0)
}

fn extent(loops: &[Vec<DVec2>]) -> [f64; 4] {
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for p in loops.iter().flatten() {
        b = [b[0].min(p.x), b[1].min(p.y), b[2].max(p.x), b[3].max(p.y)];
    }
    b
}

/// A section through `at` with normal `n`: one square loop of side `side` in its plane.
fn square_section(at: DVec3, n: DVec3, side: f64) -> Section {
    let n = n.normalize();
    let u = any_orthogonal(n);
    let w = n.cross(u);
    let h = side / 2.0;
    let ring = [(-h, -h), (h, -h), (h, h), (-h, h)]
        .iter()
        .map(|&(a, b)| at + u * a + w * b)
        .collect();
    Section {
        at,
        normal: n,
        depth: 0.0,
        loops: Vec::new(),
        index: 0,
        cut: vec![ring],
    }
}

#[test]
fn sections_cross_where_their_cuts_meet_inside_both() {
    let x = DVec3::X;
    // parallel cuts never cross
    let a = square_section(DVec3::ZERO, x, 2.0);
    let b = square_section(DVec3::new(0.5, 0.0, 0.0), x, 2.0);
    assert!(!sections_cross(&a, &b, 0.01));
    // cuts at 45° through one point cross
    let c = square_section(DVec3::ZERO, DVec3::new(1.0, 1.0, 0.0), 2.0);
    assert!(sections_cross(&a, &c, 0.01));
    assert!(sections_cross(&c, &a, 0.01));
    // the same cut moved beyond the first's edge: their planes meet outside it
    let d = square_section(DVec3::new(0.0, 3.0, 0.0), DVec3::new(1.0, 1.0, 0.0), 2.0);
    assert!(!sections_cross(&a, &d, 0.01));
    // a fan of cuts through one line, sampled one after another: each crosses the
    // next; a row of parallel cuts: none does
    let fan: Vec<Section> = (0..6)
        .map(|k| {
            let t = k as f64 * 0.3;
            let mut s = square_section(DVec3::ZERO, DVec3::new(t.cos(), t.sin(), 0.0), 2.0);
            s.index = k;
            s
        })
        .collect();
    // each but the last crosses the next
    assert_eq!(crossing_sections(&fan, 0.01), 5);
    let row: Vec<Section> = (0..6)
        .map(|k| {
            let mut s = square_section(DVec3::new(k as f64 * 0.3, 0.0, 0.0), x, 2.0);
            s.index = k;
            s
        })
        .collect();
    assert_eq!(crossing_sections(&row, 0.01), 0);
}

#[test]
fn cylinder_sections_face_the_camera_at_the_spacing() {
    let mut m = empty();
    m.part_names.push("c".into());
    let (a, b, r) = (DVec3::new(0.0, 0.0, -2.0), DVec3::new(0.0, 0.0, 2.0), 1.0);
    cylinder(&mut m, 0, a, b, r, 64, 8);
    let scale = 10.0; // 4 units = 40 mm: 16 spacings of 2.5 mm
    let set = settings();
    let s = run_one(&m, vec![vec![a, b]], front(), scale, &set);
    let want = 4.0 * scale / set.spacing_mm;
    assert!((s.len() as f64 - want).abs() <= 1.0, "{} sections", s.len());
    let mut by_index = s.clone();
    by_index.sort_by_key(|x| x.index);
    for w in by_index.windows(2) {
        let d = w[0].at.distance(w[1].at);
        assert!((d - set.spacing_mm / scale).abs() < 1e-9, "{d}");
    }
    let inscribed = r * (std::f64::consts::PI / 64.0).cos() - SIMPLIFY_MM / 10.0;
    for sec in &s {
        assert_eq!(sec.loops.len(), 1);
        assert!(sec.normal.abs().abs_diff_eq(DVec3::Z, 1e-12));
        // a circle of the cylinder's radius around the sample's projection
        let e = extent(&sec.loops);
        let c = front().project(sec.at);
        for (lo, hi, mid) in [(e[0], e[2], c.x), (e[1], e[3], c.y)] {
            assert!(
                (hi - lo) / 2.0 >= inscribed - 1e-6 && (hi - lo) / 2.0 <= r + 1e-6,
                "{e:?}"
            );
            assert!(((hi + lo) / 2.0 - mid).abs() < 1e-6, "{e:?} {c}");
        }
    }
    // the sample run is centred: equal margins at both ends
    let (first, last) = (by_index[0].at.z, by_index[by_index.len() - 1].at.z);
    assert!((first - a.z - (b.z - last)).abs() < 1e-9, "{first} {last}");
    // a wider spacing gives fewer sections
    let wide = run_one(
        &m,
        vec![vec![a, b]],
        front(),
        scale,
        &Settings {
            spacing_mm: 5.0,
            ..set
        },
    );
    assert!((wide.len() as f64 - want / 2.0).abs() <= 1.0, "{}", wide.len());
}

#[test]
fn tilted_part_is_flattened_and_layered_by_depth() {
    // a cylinder leaning toward the camera (its axis in the y-z plane): the cuts are circles
    // in 3D that a plain projection would flatten to ellipses; after the turn they are
    // circles again, and the nearer ones (smaller depth) come later
    let mut m = empty();
    m.part_names.push("c".into());
    let axis = DVec3::new(0.0, -1.0, 1.0).normalize();
    let (a, b, r) = (-axis * 2.0, axis * 2.0, 0.5);
    cylinder(&mut m, 0, a, b, r, 64, 8);
    let view = front();
    let s = run_one(&m, vec![vec![a, b]], view, 10.0, &settings());
    assert!(s.len() > 10);
    let inscribed = r * (std::f64::consts::PI / 64.0).cos() - SIMPLIFY_MM / 10.0;
    for sec in &s {
        let e = extent(&sec.loops);
        assert!((e[2] - e[0]) / 2.0 >= inscribed - 1e-6 && (e[2] - e[0]) / 2.0 <= r + 1e-6);
        assert!(
            (e[3] - e[1]) / 2.0 >= inscribed - 1e-6 && (e[3] - e[1]) / 2.0 <= r + 1e-6,
            "{e:?}"
        );
    }
    for w in s.windows(2) {
        assert!(w[0].depth >= w[1].depth, "painting order must go far to near");
    }
    // the skeleton was given near-to-far: it was turned so index order is far to near too
    assert!(s.windows(2).all(|w| w[0].index < w[1].index));
    assert!(view.project(s[0].at).z > view.project(s[s.len() - 1].at).z);
    // without the turn the loop would be squashed: check against a plain projection
    let sec = &s[s.len() / 2];
    let squashed = (axis.dot(DVec3::Z)).abs() * r; // the y-extent of the projected circle
    let e = extent(&sec.loops);
    assert!((e[3] - e[1]) / 2.0 > squashed * 1.3, "{e:?}");
}

#[test]
fn only_the_arm_being_cut_is_kept() {
    // two parallel bars of one part (a U without its bottom): planes normal to one arm's
    // skeleton also cut the other arm
    let mut m = empty();
    m.part_names.push("u".into());
    let (a, b) = (DVec3::new(-3.0, 0.0, -2.0), DVec3::new(-3.0, 0.0, 2.0));
    cylinder(&mut m, 0, a, b, 1.0, 32, 4);
    cylinder(
        &mut m,
        0,
        DVec3::new(3.0, 0.0, -2.0),
        DVec3::new(3.0, 0.0, 2.0),
        1.0,
        32,
        4,
    );
    let near = run_one(&m, vec![vec![a, b]], front(), 10.0, &settings());
    assert!(!near.is_empty());
    for sec in &near {
        assert_eq!(sec.loops.len(), 1);
        // the camera's right is -x: the arm at x = -3 is seen at +3
        let e = extent(&sec.loops);
        assert!(e[0] > 1.5 && e[2] < 4.5, "the loop is the skeleton's arm: {e:?}");
    }
    let all = run_one(
        &m,
        vec![vec![a, b]],
        front(),
        10.0,
        &Settings {
            keep_all: true,
            ..settings()
        },
    );
    assert!(all.iter().all(|s| s.loops.len() == 2));
    // a tube inside a tube (a cup wall): both walls are kept
    let mut cup = empty();
    cup.part_names.push("cup".into());
    cylinder(&mut cup, 0, a, b, 1.0, 32, 4);
    let inner_start = cup.triangles.len();
    cylinder(&mut cup, 0, a, b, 0.8, 32, 4);
    for t in &mut cup.triangles[inner_start..] {
        t.swap(1, 2);
    }
    let s = run_one(&cup, vec![vec![a, b]], front(), 10.0, &settings());
    assert!(s.iter().all(|x| x.loops.len() == 2));
    // specks smaller than min_loop on paper are dropped: at scale 0.3 the 1.6-unit inner
    // loop is 0.48 mm, the outer 0.6 mm
    let s = run_one(
        &cup,
        vec![vec![a, b]],
        front(),
        0.3,
        &Settings {
            spacing_mm: 0.3,
            ..settings()
        },
    );
    assert!(s.is_empty(), "{}", s.len());
}

#[test]
fn simplification_stays_within_its_distance() {
    // a square with 100 collinear points per side and a finely sampled circle
    let mut sq = Vec::new();
    for side in 0..4 {
        for k in 0..100 {
            let t = k as f64 / 100.0;
            let p = [
                DVec2::new(t, 0.0),
                DVec2::new(1.0, t),
                DVec2::new(1.0 - t, 1.0),
                DVec2::new(0.0, 1.0 - t),
            ];
            sq.push(p[side]);
        }
    }
    assert_eq!(simplify(&sq, 1e-6).len(), 4);
    let circle: Vec<DVec2> = (0..2000)
        .map(|k| {
            let t = k as f64 / 2000.0 * std::f64::consts::TAU;
            DVec2::new(t.cos(), t.sin())
        })
        .collect();
    let eps = 1e-3;
    let s = simplify(&circle, eps);
    assert!(s.len() < 200 && s.len() > 10, "{}", s.len());
    for p in &circle {
        assert!(boundary_distance(&s, *p) <= eps + 1e-12);
    }
}

fn data(v: Json) -> Arc<Value> {
    Arc::new(Value::Data(v))
}

fn inputs(m: &Mesh, skeleton: Json, cameras: Json, scale: f64) -> Inputs {
    Inputs::new(BTreeMap::from([
        ("mesh", Arc::new(Value::Mesh(m.clone()))),
        ("skeleton", data(skeleton)),
        ("cameras", data(cameras)),
        ("layout", data(json!({ "scale": scale, "parts": [] }))),
    ]))
}

fn two_parts() -> (Mesh, Json, Json) {
    let mut m = empty();
    m.part_names = vec!["body".into(), "arm".into()];
    cylinder(
        &mut m,
        0,
        DVec3::new(0.0, 0.0, -2.0),
        DVec3::new(0.0, 0.0, 2.0),
        1.0,
        48,
        6,
    );
    cylinder(
        &mut m,
        1,
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(3.0, 0.0, 1.0),
        0.3,
        24,
        4,
    );
    let skeleton = json!({ "parts": [
        { "name": "body", "polylines": [[[0, 0, -2], [0, 0, 0], [0, 0, 2]]], "length": 4.0 },
        { "name": "arm", "polylines": [[[1, 0, 0], [3, 0, 1]]], "length": 2.236 },
    ]});
    let cam = |name: &str, c: [f64; 3]| json!({ "name": name, "direction": [0, -1, 0], "up": [0, 0, 1], "right": [-1, 0, 0], "center": c });
    let cameras = json!({ "master": cam("master", [0.0, 0.0, 0.0]),
                          "parts": [cam("arm", [2.0, 0.0, 0.5]), cam("body", [0.0, 0.0, 0.0])] });
    (m, skeleton, cameras)
}

fn params() -> Params {
    Params::new(KIND.default_params())
}

#[test]
fn run_writes_the_interface_format_deterministically() {
    let (m, skeleton, cameras) = two_parts();
    let inp = inputs(&m, skeleton, cameras, 8.0);
    let out = run(&inp, &params(), &Context::default()).unwrap();
    let Value::Data(d) = &out["sections"] else {
        panic!()
    };
    assert_eq!(d["spacing_mm"], 3.0);
    let parts = d["parts"].as_array().unwrap();
    assert_eq!(parts[0]["name"], "body");
    assert_eq!(parts[1]["name"], "arm");
    for p in parts {
        let secs = p["sections"].as_array().unwrap();
        assert!(!secs.is_empty());
        let depths: Vec<f64> = secs.iter().map(|s| s["depth"].as_f64().unwrap()).collect();
        assert!(depths.windows(2).all(|w| w[0] >= w[1]));
        for s in secs {
            let l = &s["loops"][0];
            assert!(l.as_array().unwrap().len() >= 3);
            assert_ne!(
                l[0],
                l[l.as_array().unwrap().len() - 1],
                "closing point is implied"
            );
        }
    }
    // arm: length sqrt(5) at 8 mm per unit, 3 mm apart
    let want = 5f64.sqrt() * 8.0 / 3.0;
    let n = parts[1]["sections"].as_array().unwrap().len() as f64;
    assert!((n - want).abs() <= 1.0, "{n} vs {want}");
    let Value::Vector(svg) = &out["picture"] else {
        panic!()
    };
    let count: usize = parts
        .iter()
        .map(|p| p["sections"].as_array().unwrap().len())
        .sum();
    assert_eq!(svg.matches("<path").count(), count);
    assert!(svg.contains(">arm</text>"));
    // same bytes on one thread and on many
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let again = one.install(|| run(&inp, &params(), &Context::default()).unwrap());
    assert_eq!(again, out);
}

#[test]
fn clear_errors() {
    let (m, skeleton, cameras) = two_parts();
    let no_arm = json!({ "parts": [skeleton["parts"][0].clone()] });
    let e = run(
        &inputs(&m, no_arm, cameras.clone(), 8.0),
        &params(),
        &Context::default(),
    )
    .unwrap_err();
    assert!(
        e.message.contains("\"arm\"") && e.message.contains("skeleton"),
        "{e}"
    );
    let e = run(
        &inputs(&m, skeleton.clone(), json!({ "parts": [] }), 8.0),
        &params(),
        &Context::default(),
    )
    .unwrap_err();
    assert!(e.message.contains("cameras"), "{e}");
    let e = run(
        &inputs(&m, skeleton, cameras, 0.0),
        &params(),
        &Context::default(),
    )
    .unwrap_err();
    assert!(e.message.contains("scale"), "{e}");
}

#[test]
fn a_closed_skeleton_loop_is_sampled_all_round() {
    // a torus in the x-z plane (major radius 3, minor 0.4) with a closed skeleton: every
    // plane normal to the ring goes through its axis and cuts it twice; only the circle
    // around the sample is kept
    let mut m = empty();
    m.part_names.push("ring".into());
    let (big, small, nu, nw) = (3.0, 0.4, 64u32, 24u32);
    for i in 0..nu {
        let u = i as f64 / nu as f64 * std::f64::consts::TAU;
        for j in 0..nw {
            let w = j as f64 / nw as f64 * std::f64::consts::TAU;
            let p = DVec3::new(u.cos(), 0.0, u.sin()) * (big + small * w.cos()) + DVec3::Y * small * w.sin();
            m.vertices.push(p.as_vec3().to_array());
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nw + j % nw;
    for i in 0..nu {
        for j in 0..nw {
            for t in [
                [id(i, j), id(i + 1, j), id(i + 1, j + 1)],
                [id(i, j), id(i + 1, j + 1), id(i, j + 1)],
            ] {
                m.triangles.push(t);
                m.triangle_parts.push(0);
            }
        }
    }
    let k = 48;
    let line: Vec<DVec3> = (0..=k)
        .map(|i| {
            let t = i as f64 / k as f64 * std::f64::consts::TAU;
            DVec3::new(big * t.cos(), 0.0, big * t.sin())
        })
        .collect();
    let len: f64 = line.windows(2).map(|w| w[0].distance(w[1])).sum();
    let s = run_one(&m, vec![line], front(), 10.0, &settings());
    assert_eq!(s.len(), (len / 0.25).floor() as usize);
    for sec in &s {
        assert_eq!(sec.loops.len(), 1);
        let e = extent(&sec.loops);
        let c = front().project(sec.at);
        assert!(
            ((e[0] + e[2]) / 2.0 - c.x).abs() < 0.02 && ((e[1] + e[3]) / 2.0 - c.y).abs() < 0.02,
            "{e:?} {c}"
        );
        assert!(((e[2] - e[0]) / 2.0 - small).abs() < 0.02, "{e:?}");
    }
}

/// Runs `kind` (from the registry) with its defaults on `values`, adding its outputs.
fn chain(kind: &str, values: &mut BTreeMap<&'static str, Arc<Value>>, set: &[(&str, ParamValue)]) {
    let k = crate::find(kind).unwrap_or_else(|| panic!("no kind {kind}"));
    let mut p = k.default_params();
    for (n, v) in set {
        p.insert(n.to_string(), v.clone());
    }
    let ins: BTreeMap<&'static str, Arc<Value>> = k
        .inputs
        .iter()
        .filter_map(|port| Some((port.name, values.get(port.name)?.clone())))
        .collect();
    let out = (k.run)(&Inputs::new(ins), &Params::new(p), &Context::default())
        .unwrap_or_else(|e| panic!("{kind}: {e}"));
    for (port, v) in out {
        values.insert(port, Arc::new(v));
    }
}

#[test]
#[ignore = "real meshes from /work/shared/data/meshes: run with --ignored --nocapture"]
fn real_meshes() {
    let dir = std::path::Path::new("/work/shared/data/meshes");
    let Ok(list) = std::fs::read_dir(dir) else {
        println!("skipped: {} is absent", dir.display());
        return;
    };
    let mut files: Vec<_> = list
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "obj" || x == "glb"))
        .collect();
    files.sort();
    for f in files {
        let bytes = std::fs::read(&f).unwrap();
        let file = FileInput {
            path: f.display().to_string(),
            hash: String::new(),
            bytes: Arc::new(bytes),
        };
        let mut v = BTreeMap::new();
        chain("load-mesh", &mut v, &[("path", ParamValue::File(file))]);
        chain("parts", &mut v, &[]);
        chain("skeleton", &mut v, &[]);
        chain("cameras", &mut v, &[]);
        chain("layout", &mut v, &[]);
        v.remove("picture");
        let t = std::time::Instant::now();
        chain("sections", &mut v, &[]);
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let Value::Mesh(m) = v["mesh"].as_ref() else {
            panic!()
        };
        let Value::Data(d) = v["sections"].as_ref() else {
            panic!()
        };
        let (mut nsec, mut nloops, mut empty) = (0, 0, 0);
        for p in d["parts"].as_array().unwrap() {
            let secs = p["sections"].as_array().unwrap();
            empty += secs.is_empty() as usize;
            nsec += secs.len();
            let depths: Vec<f64> = secs.iter().map(|s| s["depth"].as_f64().unwrap()).collect();
            assert!(depths.windows(2).all(|w| w[0] >= w[1]));
            for s in secs {
                for l in s["loops"].as_array().unwrap() {
                    nloops += 1;
                    assert!(l.as_array().unwrap().len() >= 3);
                }
            }
        }
        println!(
            "{}: {} faces, {} parts ({} without sections), {} sections, {} loops, {:.1} ms",
            f.file_name().unwrap().to_string_lossy(),
            m.triangles.len(),
            m.part_names.len(),
            empty,
            nsec,
            nloops,
            ms
        );
    }
}

#[test]
#[ignore = "timing: run with --ignored --nocapture"]
fn timing_20_parts_50k_faces() {
    let mut m = empty();
    let mut parts = Vec::new();
    for p in 0..20u32 {
        m.part_names.push(format!("p{p}"));
        let x = p as f64 * 3.0;
        let (a, b) = (DVec3::new(x, 0.0, -5.0), DVec3::new(x + 1.0, 0.5, 5.0));
        let start = m.triangles.len() as u32;
        cylinder(&mut m, p, a, b, 1.0, 62, 20);
        parts.push(PartInput {
            triangles: (start..m.triangles.len() as u32).collect(),
            polylines: vec![vec![a, b]],
            view: front(),
        });
    }
    let t = std::time::Instant::now();
    let s = all_sections(&m, &parts, 10.0, &settings());
    let n: usize = s.iter().map(|x| x.len()).sum();
    println!("{} faces, {} sections in {:?}", m.triangles.len(), n, t.elapsed());
}

/// A bent tube (an L of two cylinders, its skeleton unknown here) seen from the front: the
/// long axis of its silhouette runs along the longer arm, the short one across it, and cut
/// along either the sections are parallel planes facing the camera at the spacing.
#[test]
fn axis_lines_follow_the_silhouettes_principal_axes() {
    let mut m = empty();
    m.part_names = vec!["tube".into()];
    cylinder(
        &mut m,
        0,
        DVec3::new(-3.0, 0.0, 0.0),
        DVec3::new(3.0, 0.0, 0.0),
        0.5,
        16,
        12,
    );
    cylinder(
        &mut m,
        0,
        DVec3::new(3.0, 0.0, 0.0),
        DVec3::new(3.0, 0.0, 1.5),
        0.5,
        16,
        4,
    );
    let tris: Vec<u32> = (0..m.triangles.len() as u32).collect();
    let [long, short] = axis_lines(&m, &tris, &front()).unwrap();
    let dir = |l: &[DVec3]| (l[1] - l[0]).normalize();
    assert!(dir(&long).dot(DVec3::X).abs() > 0.95, "{long:?}");
    assert!(dir(&short).dot(DVec3::Z).abs() > 0.95, "{short:?}");
    // the long line spans the tube from end to end (x from -3 to the arm's far side, 3.5)
    let (lo, hi) = (long[0].x.min(long[1].x), long[0].x.max(long[1].x));
    assert!((lo + 3.0).abs() < 0.2 && (hi - 3.5).abs() < 0.2, "{lo} {hi}");
    // cut along it: parallel planes (normals along x) a spacing apart, facing the camera
    let s = run_one(&m, vec![long.to_vec()], front(), 10.0, &settings());
    assert!(s.len() >= 20, "{} sections", s.len());
    for sec in &s {
        assert!(sec.normal.dot(dir(&long)).abs() > 0.999, "{:?}", sec.normal);
        assert!(sec.normal.dot(front().direction).abs() < 1e-9);
    }
    assert_eq!(crossing_sections(&s, 0.1), 0);
}

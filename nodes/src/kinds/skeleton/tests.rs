//! Tests of `skeleton`: curve skeletons of generated parts and their JSON.

use super::*;
use std::f64::consts::PI;
use std::sync::Arc;

type Part<'a> = (&'a str, Vec<V3>, Vec<[u32; 3]>);

fn mesh(parts: &[Part]) -> Mesh {
    let mut m = Mesh {
        vertices: vec![],
        triangles: vec![],
        triangle_parts: vec![],
        part_names: vec![],
    };
    for (p, (name, v, t)) in parts.iter().enumerate() {
        let base = m.vertices.len() as u32;
        m.vertices.extend(v.iter().map(|q| q.map(|x| x as f32)));
        m.triangles.extend(t.iter().map(|t| t.map(|i| i + base)));
        m.triangle_parts.extend(std::iter::repeat_n(p as u32, t.len()));
        m.part_names.push(name.to_string());
    }
    m
}

fn normalize(a: V3) -> V3 {
    let l = dot(a, a).sqrt();
    a.map(|x| x / l)
}

/// A tube of radius r around a path (k vertices per ring, frames by parallel transport);
/// a closed path joins its last ring to its first, an open one gets flat end caps.
fn tube(path: &[V3], r: f64, k: usize, closed: bool) -> (Vec<V3>, Vec<[u32; 3]>) {
    let n = path.len();
    let tangent = |i: usize| {
        let (a, b) = if closed {
            (path[(i + n - 1) % n], path[(i + 1) % n])
        } else {
            (path[i.saturating_sub(1)], path[(i + 1).min(n - 1)])
        };
        normalize(sub(b, a))
    };
    let t0 = tangent(0);
    let helper = if t0[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let mut normal = normalize(cross(cross(t0, helper), t0));
    let (mut v, mut t) = (Vec::new(), Vec::new());
    for (i, &c) in path.iter().enumerate() {
        let tg = tangent(i);
        normal = normalize(sub(normal, tg.map(|x| x * dot(normal, tg))));
        let b = cross(tg, normal);
        for j in 0..k {
            let a = 2.0 * PI * j as f64 / k as f64;
            v.push([0, 1, 2].map(|d| c[d] + r * (a.cos() * normal[d] + a.sin() * b[d])));
        }
    }
    let rings = if closed { n } else { n - 1 };
    for i in 0..rings {
        let i1 = (i + 1) % n;
        for j in 0..k {
            let j1 = (j + 1) % k;
            let (a, b, c, d) = (i * k + j, i * k + j1, i1 * k + j1, i1 * k + j);
            t.push([a, b, c].map(|x| x as u32));
            t.push([a, c, d].map(|x| x as u32));
        }
    }
    if !closed {
        for (ring, c) in [(0, path[0]), (n - 1, path[n - 1])] {
            let centre = v.len() as u32;
            v.push(c);
            for j in 0..k {
                let (a, b) = ((ring * k + j) as u32, (ring * k + (j + 1) % k) as u32);
                t.push(if ring == 0 { [centre, b, a] } else { [centre, a, b] });
            }
        }
    }
    (v, t)
}

fn line(a: V3, b: V3, n: usize) -> Vec<V3> {
    (0..=n).map(|i| lerp(a, b, i as f64 / n as f64)).collect()
}

fn arc(radius: f64, from: f64, to: f64, n: usize) -> Vec<V3> {
    (0..=n)
        .map(|i| {
            let a = from + (to - from) * i as f64 / n as f64;
            [radius * a.cos(), radius * a.sin(), 0.0]
        })
        .collect()
}

fn all_points(sk: &PartSkeleton) -> Vec<V3> {
    sk.polylines.iter().flatten().copied().collect()
}

fn one(m: &Mesh) -> PartSkeleton {
    skeletons(m, &Settings::default()).unwrap().remove(0)
}

#[test]
fn straight_cylinder_follows_its_axis() {
    let (r, len) = (0.1, 2.0);
    let (v, t) = tube(&line([0.0, 0.0, 0.0], [0.0, 0.0, len], 40), r, 24, false);
    let sk = one(&mesh(&[("rod", v, t)]));
    assert_eq!(sk.polylines.len(), 1, "{:?}", sk.polylines);
    for p in all_points(&sk) {
        let off = (p[0] * p[0] + p[1] * p[1]).sqrt();
        // Dijkstra distances along the edges of this mesh (one diagonal per quad) tilt the
        // level sets a little: within 10% of the radius up to the caps, 15% at them
        if p[2] > 2.0 * r && p[2] < len - 2.0 * r {
            assert!(off < 0.1 * r, "{p:?} is {off} off the axis");
        }
        assert!(off < 0.15 * r, "{p:?}");
    }
    assert!(sk.length > 0.9 * len && sk.length < 1.02 * len, "{}", sk.length);
}

#[test]
fn bent_tube_follows_its_centre_curve() {
    // a half torus (a handle): centre circle of radius 1 from 0 to 180 degrees
    let (big, r) = (1.0, 0.15);
    let (v, t) = tube(&arc(big, 0.0, PI, 60), r, 20, false);
    assert!(compact_axis(&v, &t).is_none(), "a handle taken for compact");
    let sk = one(&mesh(&[("handle", v, t)]));
    assert_eq!(sk.polylines.len(), 1);
    let off = |p: V3| ((p[0].hypot(p[1]) - big).powi(2) + p[2] * p[2]).sqrt();
    let mut worst: f64 = 0.0;
    for p in all_points(&sk) {
        let angle = p[1].atan2(p[0]);
        if angle > 0.3 && angle < PI - 0.3 {
            worst = worst.max(off(p));
        }
        assert!(off(p) < 0.6 * r, "{p:?}");
    }
    assert!(worst < 0.1 * r, "{worst}");
    // from one end to the other: the ends sit near (1, 0, 0) and (-1, 0, 0)
    let l = &sk.polylines[0];
    let ends = [l[0], l[l.len() - 1]];
    assert!(
        ends.iter().any(|e| dist(*e, [big, 0.0, 0.0]) < 2.0 * r),
        "{ends:?}"
    );
    assert!(
        ends.iter().any(|e| dist(*e, [-big, 0.0, 0.0]) < 2.0 * r),
        "{ends:?}"
    );
    assert!((sk.length - PI * big).abs() < 0.1 * PI * big, "{}", sk.length);
}

#[test]
fn ring_is_a_loop() {
    let (big, r) = (1.0, 0.12);
    let mut path = arc(big, 0.0, 2.0 * PI, 72);
    path.pop();
    let (v, t) = tube(&path, r, 16, true);
    let sk = one(&mesh(&[("ring", v, t)]));
    // one closed polyline, or two branches between the same two ends
    let closed = sk.polylines.len() == 1 && {
        let l = &sk.polylines[0];
        l[0] == l[l.len() - 1]
    };
    let two = sk.polylines.len() == 2 && {
        let (a, b) = (&sk.polylines[0], &sk.polylines[1]);
        let (a0, a1, b0, b1) = (a[0], a[a.len() - 1], b[0], b[b.len() - 1]);
        (a0 == b0 && a1 == b1) || (a0 == b1 && a1 == b0)
    };
    assert!(closed || two, "{} polylines", sk.polylines.len());
    for p in all_points(&sk) {
        let off = ((p[0].hypot(p[1]) - big).powi(2) + p[2] * p[2]).sqrt();
        assert!(off < r, "{p:?}");
    }
    assert!(
        (sk.length - 2.0 * PI * big).abs() < 0.1 * 2.0 * PI * big,
        "{}",
        sk.length
    );
}

fn box_mesh(lo: V3, hi: V3) -> (Vec<V3>, Vec<[u32; 3]>) {
    use crate::kinds::layout::tests::{box_corners, BOX_TRIANGLES};
    (box_corners(lo, hi).to_vec(), BOX_TRIANGLES.to_vec())
}

#[test]
fn thin_plate_skeleton_lies_in_its_mid_plane() {
    // 12 triangles only: the level sets cut across the big faces
    let (v, t) = box_mesh([0.0, 0.0, 0.0], [1.0, 0.6, 0.02]);
    let sk = one(&mesh(&[("plate", v, t)]));
    assert!(!sk.polylines.is_empty());
    for p in all_points(&sk) {
        assert!(
            (-1e-9..=1.0 + 1e-9).contains(&p[0]) && (-1e-9..=0.6 + 1e-9).contains(&p[1]),
            "{p:?}"
        );
        assert!((p[2] - 0.01).abs() < 0.005, "{p:?} off the mid-plane");
    }
    let diag = (1.0f64 + 0.36).sqrt();
    assert!(sk.length > 0.5 && sk.length < 1.3 * diag, "{}", sk.length);
}

/// The largest distance of a skeleton's points from the line through `a` along `d`.
fn off_line(sk: &PartSkeleton, a: V3, d: V3) -> f64 {
    all_points(sk)
        .iter()
        .map(|&p| {
            let v = sub(p, a);
            let along = dot(v, d);
            (dot(v, v) - along * along).max(0.0).sqrt()
        })
        .fold(0.0, f64::max)
}

#[test]
fn plate_skeleton_is_its_straight_centre_line() {
    // a 2 x 1 seat, 4 cm thick, turned 30 degrees about z so no axis is a coordinate axis
    let (v, t) = box_mesh([-1.0, -0.5, 0.0], [1.0, 0.5, 0.04]);
    let (c, s) = ((PI / 6.0).cos(), (PI / 6.0).sin());
    let v: Vec<V3> = v
        .iter()
        .map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]])
        .collect();
    let along = [c, s, 0.0];
    let axis = compact_axis(&v, &t).expect("a plate is compact");
    assert!(dot(axis, along).abs() > 0.9999, "{axis:?}");
    let m = mesh(&[("seat", v, t)]);
    let sk = one(&m);
    assert_eq!(sk.polylines.len(), 1);
    let off = off_line(&sk, [0.0, 0.0, 0.02], along);
    assert!(off < 0.02, "the centre line strays {off} from the long axis");
    // it runs most of the plate's length, end to end
    let l = &sk.polylines[0];
    let span = dot(sub(l[l.len() - 1], l[0]), along).abs();
    assert!(span > 1.6 && span <= 2.0 + 1e-9, "{span}");
    // the geodesic level sets run corner to corner instead
    let geodesic = Settings {
        compact_axis: false,
        ..Settings::default()
    };
    let sk = skeletons(&m, &geodesic).unwrap().remove(0);
    assert!(off_line(&sk, [0.0, 0.0, 0.02], along) > 0.1);
}

#[test]
fn open_box_is_compact_and_bent_parts_are_not() {
    // a drawer: a box without its top, 0.8 x 0.5 x 0.2
    let (v, t) = box_mesh([0.0, 0.0, 0.0], [0.8, 0.5, 0.2]);
    let t: Vec<[u32; 3]> = t
        .into_iter()
        .filter(|f| f.iter().any(|&i| v[i as usize][2] < 0.1))
        .collect();
    assert_eq!(t.len(), 10);
    let axis = compact_axis(&v, &t).expect("an open box is compact");
    assert!(axis[0].abs() > 0.9999, "{axis:?}");
    let sk = one(&mesh(&[("drawer", v, t)]));
    assert_eq!(sk.polylines.len(), 1);
    let l = &sk.polylines[0];
    let span = (l[l.len() - 1][0] - l[0][0]).abs();
    assert!(span > 0.6, "{span}");
    for p in l {
        assert!((p[1] - 0.25).abs() < 0.01, "{p:?} off the drawer's middle");
    }
    // a straight rod is compact; a ring and an elbow are not
    let (v, t) = tube(&line([0.0; 3], [0.0, 0.0, 1.0], 10), 0.05, 16, false);
    assert!(compact_axis(&v, &t).is_some_and(|a| a[2].abs() > 0.999));
    let mut path = arc(1.0, 0.0, 2.0 * PI, 72);
    path.pop();
    let (v, t) = tube(&path, 0.12, 16, true);
    assert!(compact_axis(&v, &t).is_none(), "a ring taken for compact");
    let mut elbow = line([0.0, 1.0, 0.0], [0.0, 0.0, 0.0], 10);
    elbow.extend(line([0.0; 3], [1.0, 0.0, 0.0], 10).into_iter().skip(1));
    let (v, t) = tube(&elbow, 0.1, 16, false);
    assert!(compact_axis(&v, &t).is_none(), "an elbow taken for compact");
}

#[test]
fn square_plate_skeleton_follows_a_side() {
    let (v, t) = box_mesh([0.0, 0.0, 0.0], [1.0, 1.0, 0.03]);
    let sk = one(&mesh(&[("top", v, t)]));
    let x = off_line(&sk, [0.5, 0.5, 0.015], [1.0, 0.0, 0.0]);
    let y = off_line(&sk, [0.5, 0.5, 0.015], [0.0, 1.0, 0.0]);
    assert!(x.min(y) < 0.02, "neither side: {x} {y}");
}

#[test]
fn thin_bent_strip_is_not_a_plate() {
    // a headband: a half-circle strip 0.2 wide and 0.02 thick follows its arc
    let big = 1.0;
    let path = arc(big, 0.0, PI, 60);
    let (mut v, mut t) = (Vec::new(), Vec::new());
    for (lo, hi) in path.iter().zip(&path[1..]) {
        let a = lo[1].atan2(lo[0]);
        let b = hi[1].atan2(hi[0]);
        // one segment of the strip as a small box-like ring sector
        let corners = |ang: f64| {
            let (c, s) = (ang.cos(), ang.sin());
            [
                [(big - 0.01) * c, (big - 0.01) * s, -0.1],
                [(big + 0.01) * c, (big + 0.01) * s, -0.1],
                [(big + 0.01) * c, (big + 0.01) * s, 0.1],
                [(big - 0.01) * c, (big - 0.01) * s, 0.1],
            ]
        };
        let base = v.len() as u32;
        v.extend(corners(a));
        v.extend(corners(b));
        for k in 0..4u32 {
            let k1 = (k + 1) % 4;
            t.push([base + k, base + 4 + k, base + 4 + k1]);
            t.push([base + k, base + 4 + k1, base + k1]);
        }
    }
    assert!(compact_axis(&v, &t).is_none(), "a bent strip taken for compact");
    let sk = one(&mesh(&[("band", v, t)]));
    for p in all_points(&sk) {
        let r = p[0].hypot(p[1]);
        assert!((r - big).abs() < 0.1, "{p:?} off the arc");
    }
    assert!(sk.length > 0.8 * PI * big, "{}", sk.length);
}

#[test]
fn each_component_gets_its_own_skeleton() {
    let (mut v, mut t) = tube(&line([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 20), 0.05, 12, false);
    let (v2, t2) = tube(&line([1.0, 0.0, 0.0], [1.0, 0.0, 0.6], 12), 0.05, 12, false);
    let base = v.len() as u32;
    v.extend(v2);
    t.extend(t2.iter().map(|x| x.map(|i| i + base)));
    let sk = one(&mesh(&[("pair", v, t)]));
    assert_eq!(sk.polylines.len(), 2);
    for (x, len) in [(0.0, 1.0), (1.0, 0.6)] {
        let l = sk
            .polylines
            .iter()
            .find(|l| l.iter().all(|p| (p[0] - x).abs() < 0.03 && p[1].abs() < 0.03))
            .unwrap_or_else(|| panic!("no polyline along x = {x}"));
        assert!(
            (polyline_length(l) - len).abs() < 0.1 * len,
            "{}",
            polyline_length(l)
        );
    }
}

#[test]
fn duplicated_vertices_are_welded() {
    // every triangle with its own three vertices, moved by up to 1e-5 of the size (as an
    // OBJ split per face normal, written with few digits)
    let (v, t) = tube(&arc(1.0, 0.0, PI, 40), 0.15, 16, false);
    let shared = one(&mesh(&[("h", v.clone(), t.clone())]));
    let mut v2 = Vec::new();
    let mut t2 = Vec::new();
    for (k, tri) in t.iter().enumerate() {
        let base = v2.len() as u32;
        for (j, &i) in tri.iter().enumerate() {
            let jitter = ((k * 7 + j * 3) % 11) as f64 / 11.0 - 0.5;
            v2.push(v[i as usize].map(|x| x + 2e-5 * jitter));
        }
        t2.push([base, base + 1, base + 2]);
    }
    let m = mesh(&[("h", v2, t2)]);
    let split = one(&m);
    assert_eq!(split.polylines.len(), shared.polylines.len());
    assert!((split.length - shared.length).abs() < 0.01 * shared.length);
    for p in all_points(&split) {
        let near = all_points(&shared)
            .into_iter()
            .map(|q| dist(p, q))
            .fold(f64::INFINITY, f64::min);
        assert!(near < 0.05, "{p:?}");
    }
    // without welding every triangle is its own component: the skeleton falls apart into
    // bits across single triangles
    let s = Settings {
        weld: 0.0,
        ..Settings::default()
    };
    let apart = skeletons(&m, &s).unwrap().remove(0);
    assert!(
        apart.polylines.len() > 20 * shared.polylines.len(),
        "{}",
        apart.polylines.len()
    );
}

#[test]
fn small_side_branches_are_pruned_and_loops_closed() {
    // a path graph with a short spur: the spur goes, the rest joins into one branch
    let pos: Vec<V3> = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [3.0, 0.0, 0.0],
        [2.0, 0.05, 0.0],
    ];
    let nbrs = vec![vec![1], vec![0, 2], vec![1, 3, 4], vec![2], vec![2]];
    let b = prune(extract_branches(&nbrs, &pos), &pos, 0.2);
    assert_eq!(b.len(), 1);
    assert_eq!(b[0].nodes.len(), 4);
    assert!((b[0].length - 3.0).abs() < 1e-12);
    // a square loop with a tail: two branches (tail, loop at the junction)
    let pos: Vec<V3> = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
    ];
    let nbrs = vec![vec![1, 3, 4], vec![0, 2], vec![1, 3], vec![2, 0], vec![0]];
    let b = prune(extract_branches(&nbrs, &pos), &pos, 0.2);
    assert_eq!(b.len(), 2);
    assert!(b.iter().any(|x| x.a() == x.b() && x.nodes.len() == 5));
    // a pure cycle
    let nbrs = vec![vec![1, 3], vec![0, 2], vec![1, 3], vec![2, 0]];
    let b = extract_branches(&nbrs, &pos[..4]);
    assert_eq!(b.len(), 1);
    assert!(b[0].cycle && b[0].nodes.len() == 5 && (b[0].length - 4.0).abs() < 1e-12);
}

#[test]
fn deterministic_and_every_part_listed() {
    let (v, t) = tube(&arc(1.0, 0.0, PI, 30), 0.15, 12, false);
    let (bv, bt) = box_mesh([-1.0, -1.0, -1.0], [1.0, 1.0, -0.8]);
    let m = mesh(&[("handle", v, t), ("base", bv, bt), ("empty", vec![], vec![])]);
    let params = Params::new(KIND.default_params());
    let inputs = Inputs::new([("mesh", Arc::new(Value::Mesh(m)))].into_iter().collect());
    let ctx: Context = std::default::Default::default();
    let a = run(&inputs, &params, &ctx).unwrap();
    let b = run(&inputs, &params, &ctx).unwrap();
    assert_eq!(a, b);
    let Value::Data(d) = &a["skeleton"] else { panic!() };
    let parts = d["parts"].as_array().unwrap();
    assert_eq!(parts.len(), 3);
    assert_eq!(parts[2]["polylines"].as_array().unwrap().len(), 0);
    assert!(parts[0]["length"].as_f64().unwrap() > 2.5);
    let Value::Vector(svg) = &a["picture"] else {
        panic!()
    };
    assert_eq!(
        svg.matches("<polyline").count(),
        2 + parts[1]["polylines"].as_array().unwrap().len() - 1
    );
    assert!(svg.contains("<title>handle</title>"));
}

#[test]
fn bad_meshes_are_reported() {
    let (v, mut t) = box_mesh([0.0; 3], [1.0; 3]);
    t[0][0] = 99;
    let e = skeletons(&mesh(&[("b", v, t)]), &Settings::default()).unwrap_err();
    assert!(e.message.contains("out of range"), "{}", e.message);
}

// real meshes, read through the load-mesh kind

fn load_real(name: &str) -> Option<Mesh> {
    let path = std::path::Path::new("/work/shared/data/meshes").join(name);
    let Ok(bytes) = std::fs::read(&path) else {
        eprintln!("skipping: {} is absent", path.display());
        return None;
    };
    let kind = crate::find("load-mesh").expect("load-mesh is registered");
    let mut values = kind.default_params();
    values.insert(
        "path".into(),
        ParamValue::File(FileInput {
            path: name.into(),
            bytes: Arc::new(bytes),
            hash: String::new(),
        }),
    );
    let ctx: Context = std::default::Default::default();
    let mut out = (kind.run)(&Inputs::default(), &Params::new(values), &ctx).unwrap();
    match out.remove("mesh") {
        Some(Value::Mesh(m)) => Some(m),
        _ => panic!("load-mesh gave no mesh"),
    }
}

fn check_real(file: &str) -> Option<(Mesh, Vec<PartSkeleton>)> {
    let m = load_real(file)?;
    let sk = skeletons(&m, &Settings::default()).unwrap();
    assert_eq!(sk.len(), m.part_names.len());
    for (p, s) in sk.iter().enumerate() {
        let name = &m.part_names[p];
        let verts: Vec<V3> = m
            .triangles
            .iter()
            .zip(&m.triangle_parts)
            .filter(|(_, &q)| q as usize == p)
            .flat_map(|(t, _)| t.map(|i| m.vertices[i as usize].map(|x| x as f64)))
            .collect();
        if verts.is_empty() {
            continue;
        }
        let (lo, hi) = bbox(verts.iter().copied());
        let diag = dist(lo, hi);
        assert!(!s.polylines.is_empty(), "{file}: part {name} has no skeleton");
        assert!(s.polylines.iter().all(|l| l.len() >= 2), "{file}: {name}");
        for q in s.polylines.iter().flatten() {
            for k in 0..3 {
                assert!(
                    q[k] >= lo[k] - 1e-6 * diag && q[k] <= hi[k] + 1e-6 * diag,
                    "{file}: {name}: {q:?} outside {lo:?} {hi:?}"
                );
            }
        }
        assert!(
            s.length > 0.2 * diag && s.length < 30.0 * diag,
            "{file}: {name}: length {} for diagonal {diag}",
            s.length
        );
        eprintln!(
            "{file}: {name}: {} polylines, length {:.4} (diagonal {:.4})",
            s.polylines.len(),
            s.length,
            diag
        );
    }
    Some((m, sk))
}

#[test]
fn real_kitchen_blender() {
    let Some((m, sk)) = check_real("kenney_kitchenBlender.obj") else {
        return;
    };
    // the jug (with its handle) is skeletonised over most of its height
    let p = m
        .part_names
        .iter()
        .position(|n| n == "blenderCup")
        .expect("blenderCup part");
    let zs: Vec<f64> = m
        .triangles
        .iter()
        .zip(&m.triangle_parts)
        .filter(|(_, &q)| q as usize == p)
        .flat_map(|(t, _)| t.map(|i| m.vertices[i as usize][2] as f64))
        .collect();
    let (lo, hi) = zs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
        (a.min(z), b.max(z))
    });
    let (slo, shi) = all_points(&sk[p])
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
            (a.min(q[2]), b.max(q[2]))
        });
    assert!(
        shi - slo > 0.6 * (hi - lo),
        "skeleton spans {slo}..{shi} of {lo}..{hi}"
    );
}

#[test]
fn real_tea_set() {
    let Some((m, _)) = check_real("polyhaven_tea_set_01.glb") else {
        return;
    };
    eprintln!("{:?}", m.part_names);
}

#[test]
fn real_sunglasses() {
    let Some((m, _)) = check_real("khronos_SunglassesKhronos.glb") else {
        return;
    };
    eprintln!("{:?}", m.part_names);
}

#[test]
#[ignore = "timing on a 179k-triangle mesh; run with --release -- --ignored"]
fn timing_chess_board() {
    let Some(m) = load_real("sketchfab_chess_board_179k.glb") else {
        return;
    };
    let t0 = std::time::Instant::now();
    let sk = skeletons(&m, &Settings::default()).unwrap();
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let t1 = std::time::Instant::now();
    let svg = picture(&m, &sk);
    eprintln!(
        "chess board: picture ({} bytes) in {:.0} ms",
        svg.len(),
        t1.elapsed().as_secs_f64() * 1e3
    );
    let lines: usize = sk.iter().map(|s| s.polylines.len()).sum();
    eprintln!(
        "chess board: {} triangles, {} parts, {lines} polylines, skeleton in {ms:.0} ms on {} threads",
        m.triangles.len(),
        m.part_names.len(),
        rayon::current_num_threads()
    );
    assert!(sk.iter().all(|s| !s.polylines.is_empty()));
}

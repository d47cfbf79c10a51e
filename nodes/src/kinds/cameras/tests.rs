//! Tests of `cameras`: the master's attributes, part frames, up turns and repeats, on
//! generated meshes and (where present) the shared real meshes.

use super::*;
use crate::kinds::layout::tests::boxes_in_parts as boxes;
use glam::DMat3;
use ndarray::Array2;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Applies p -> f(p) to the vertices of part `part`.
fn transform_part(m: &mut Mesh, part: u32, f: impl Fn(DVec3) -> DVec3) {
    let mut moved = vec![false; m.vertices.len()];
    for (t, tri) in m.triangles.iter().enumerate() {
        if m.triangle_parts[t] != part {
            continue;
        }
        for &v in tri {
            if !moved[v as usize] {
                moved[v as usize] = true;
                let p = f(ortho::vertex(m, v));
                m.vertices[v as usize] = [p.x as f32, p.y as f32, p.z as f32];
            }
        }
    }
}

/// Reverses the winding of part `part` (after a reflection).
fn flip_part(m: &mut Mesh, part: u32) {
    for (t, tri) in m.triangles.iter_mut().enumerate() {
        if m.triangle_parts[t] == part {
            tri.swap(1, 2);
        }
    }
}

fn params(over: &[(&str, ParamValue)]) -> Params {
    let mut p = KIND.default_params();
    for (k, v) in over {
        p.insert(k.to_string(), v.clone());
    }
    Params::new(p)
}

fn run_kind(kind: &NodeKind, inputs: Vec<(&'static str, Value)>, over: &[(&str, ParamValue)]) -> Outputs {
    let mut p = kind.default_params();
    for (k, v) in over {
        p.insert(k.to_string(), v.clone());
    }
    let inputs = Inputs::new(
        inputs
            .into_iter()
            .map(|(k, v)| (k, Arc::new(v)))
            .collect::<BTreeMap<_, _>>(),
    );
    (kind.run)(&inputs, &Params::new(p), &Context::default()).unwrap()
}

/// The graph of a mesh from the parts node, and a skeleton of one straight segment per
/// part along the given direction through its centroid (or none).
fn graph_of(m: &Mesh) -> Json {
    let out = run_kind(
        &crate::kinds::parts::KIND,
        vec![("mesh", Value::Mesh(m.clone()))],
        &[],
    );
    match &out["graph"] {
        Value::Data(d) => d.clone(),
        _ => unreachable!(),
    }
}

fn line_skeleton(m: &Mesh, lines: &[Option<(DVec3, DVec3)>]) -> Json {
    let parts: Vec<Json> = m
        .part_names
        .iter()
        .zip(lines)
        .map(|(n, l)| {
            let polylines: Vec<Json> = l
                .iter()
                .map(|(a, b)| json!([a.to_array(), b.to_array()]))
                .collect();
            json!({ "name": n, "polylines": polylines })
        })
        .collect();
    json!({ "parts": parts })
}

fn cams(m: &Mesh, skeleton: &Json, over: &[(&str, ParamValue)]) -> Computed {
    compute(m, &graph_of(m), skeleton, &params(over)).unwrap()
}

fn disc(r: f64, n: usize) -> Array2<bool> {
    let c = n as f64 / 2.0;
    Array2::from_shape_fn((n, n), |(y, x)| {
        ((x as f64 + 0.5 - c).powi(2) + (y as f64 + 0.5 - c).powi(2)).sqrt() <= r
    })
}

#[test]
fn silhouette_length_measures_known_outlines() {
    // a square of side 50: four straight edges, corners counted once
    let sq = Array2::from_shape_fn((80, 80), |(y, x)| (10..60).contains(&x) && (20..70).contains(&y));
    let l = silhouette_length(&sq);
    assert!((l - 200.0).abs() <= 4.0, "square: {l}");
    // a disc of radius 40: about its perimeter
    let l = silhouette_length(&disc(40.0, 100));
    let want = std::f64::consts::TAU * 40.0;
    assert!((l - want).abs() < 0.04 * want, "disc: {l} vs {want}");
    // a diamond (square turned 45 degrees) of side 30·sqrt(2): diagonal steps count sqrt 2
    let d = Array2::from_shape_fn((80, 80), |(y, x)| {
        (x as f64 + 0.5 - 40.0).abs() + (y as f64 + 0.5 - 40.0).abs() <= 30.0
    });
    let l = silhouette_length(&d);
    let want = 4.0 * 30.0 * 2f64.sqrt();
    assert!((l - want).abs() < 0.05 * want, "diamond: {l} vs {want}");
    // a rectangle twice as long: twice the long edges
    let r = Array2::from_shape_fn((40, 120), |(y, x)| {
        (10..110).contains(&x) && (10..30).contains(&y)
    });
    assert!((silhouette_length(&r) - 240.0).abs() <= 4.0);
    assert_eq!(silhouette_length(&Array2::from_elem((5, 5), false)), 0.0);
}

/// A cabinet with two doors on its back (+y): the thesis' silhouette length scores back
/// and front alike and takes the smaller azimuth, the front (eye at -y), where the doors are
/// hidden; part-visibility looks at the doors.
#[test]
fn master_sees_the_doors_of_a_cabinet() {
    let m = boxes(
        &[
            (0, [-2.0, -1.0, 0.0], [2.0, 1.0, 3.0]),
            (1, [-1.9, 1.0, 0.1], [-0.05, 1.1, 2.9]),
            (2, [0.05, 1.0, 0.1], [1.9, 1.1, 2.9]),
        ],
        &["body", "door-left", "door-right"],
    );
    let sk = line_skeleton(&m, &[None, None, None]);
    let seen = |c: &Computed| {
        let parts = c.master.parts.as_ref().unwrap();
        parts.iter().filter(|(s, _)| s.unwrap_or(0.0) >= 0.4).count()
    };
    let thesis = cams(
        &m,
        &sk,
        &[("attribute", ParamValue::Choice("silhouette-length".into()))],
    );
    let eye_y = |c: &Computed| -c.master.view.direction.y;
    assert!(
        eye_y(&thesis) < 0.0,
        "the thesis' rule looks from the front: {}",
        thesis.master.azimuth
    );
    let ours = cams(&m, &sk, &[]);
    assert!(
        eye_y(&ours) > 0.45,
        "the master looks at the doors: azimuth {}",
        ours.master.azimuth
    );
    let shares: Vec<f64> = ours
        .master
        .parts
        .as_ref()
        .unwrap()
        .iter()
        .map(|(s, _)| s.unwrap())
        .collect();
    assert!(
        shares.iter().all(|&s| s >= 0.4),
        "every part shows two fifths of itself or more: {shares:?}"
    );
    let from_front = cams(&m, &sk, &[("azimuth", ParamValue::Float(thesis.master.azimuth))]);
    assert!(
        seen(&from_front) < 3,
        "from the thesis' view the doors are hidden"
    );
    let parts = ours.master.parts.as_ref().unwrap();
    assert!(parts.iter().all(|(_, inside)| !inside));
}

#[test]
fn master_looks_at_the_long_side_of_an_elongated_box() {
    let m = boxes(&[(0, [-2.0, -0.5, -0.5], [2.0, 0.5, 0.5])], &["bar"]);
    let sk = line_skeleton(
        &m,
        &[Some((DVec3::new(-2.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0)))],
    );
    let thesis = [("attribute", ParamValue::Choice("silhouette-length".into()))];
    let c = cams(&m, &sk, &thesis);
    let cand = &c.master.candidates;
    assert_eq!(cand.len(), 36);
    // the silhouette is a rectangle 1 high and 4|cos a| + |sin a| wide: its length
    // peaks at a = atan(1/4) = 14 degrees, so of the 10-degree steps 10 wins (190 ties,
    // the smaller azimuth wins); every score matches that outline's length in pixels
    assert_eq!(c.master.azimuth, 10.0);
    let r = DVec3::new(2.0, 0.5, 0.5).length();
    let pixel = 2.0 * r / 256.0;
    for &(az, s) in cand {
        let a = az.to_radians();
        let want = 2.0 * (4.0 * a.cos().abs() + a.sin().abs() + 1.0) / pixel;
        assert!(
            (s - want).abs() < 0.02 * want + 4.0,
            "azimuth {az}: {s} vs {want}"
        );
    }
    assert!(
        (cand[19].1 - cand[1].1).abs() < 1e-9 * cand[1].1,
        "symmetric views score alike"
    );
    assert!(cand[0].1 > 2.0 * cand[9].1, "the long side beats the end");
    assert!((c.master.view.up - DVec3::Z).length() < 1e-9);
    let eye = -c.master.view.direction;
    assert!((eye - DVec3::new(10f64.to_radians().sin(), -10f64.to_radians().cos(), 0.0)).length() < 1e-9);
    // every attribute gives finite scores
    for a in ATTRIBUTES {
        let c = cams(
            &m,
            &sk,
            &[
                ("attribute", ParamValue::Choice(a.to_string())),
                ("candidates", ParamValue::Int(8)),
            ],
        );
        assert!(c.master.candidates.iter().all(|s| s.1.is_finite()), "{a}");
        // at 45-degree steps: the front is the widest and longest outline; from 45 the
        // eye sees the front and an end (5 of 18 area units) instead of the front alone;
        // above preference is constant on the ring
        let want = match *a {
            "projected-area" | "silhouette-length" | "above-preference" => Some(0.0),
            "surface-visibility" => Some(45.0),
            _ => None,
        };
        if let Some(w) = want {
            assert_eq!(c.master.azimuth, w, "{a}");
        }
        if *a == "surface-visibility" {
            assert!((c.master.score - 5.0 / 18.0).abs() < 0.02, "{}", c.master.score);
        }
    }
}

#[test]
fn a_fixed_azimuth_is_the_masters_and_unset_the_attribute_chooses() {
    let m = boxes(&[(0, [-2.0, -0.5, -0.5], [2.0, 0.5, 0.5])], &["bar"]);
    let sk = line_skeleton(
        &m,
        &[Some((DVec3::new(-2.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0)))],
    );
    assert!(!KIND.default_params().contains_key("azimuth"), "unset by default");
    let run = |over: &[(&str, ParamValue)]| {
        let out = run_kind(
            &KIND,
            vec![
                ("mesh", Value::Mesh(m.clone())),
                ("graph", Value::Data(graph_of(&m))),
                ("skeleton", Value::Data(sk.clone())),
            ],
            over,
        );
        match &out["cameras"] {
            Value::Data(d) => d.clone(),
            _ => unreachable!(),
        }
    };
    let auto = run(&[]);
    assert_eq!(auto["master"]["azimuth_deg"], json!(10.0));
    assert!(auto["master"].get("fixed").is_none());
    // an azimuth between the candidates, and one beyond a turn (wrapped)
    for (given, want) in [(123.0, 123.0), (360.0, 0.0)] {
        let fixed = run(&[("azimuth", ParamValue::Float(given))]);
        let master = &fixed["master"];
        assert_eq!(master["azimuth_deg"], json!(want), "{given}");
        assert_eq!(master["fixed"], json!(true));
        let a = f64::to_radians(want);
        let dir: Vec<f64> = master["direction"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        // the eye at azimuth a is (sin a, -cos a, 0): the camera looks the other way
        assert!(
            (dir[0] + a.sin()).abs() < 1e-6 && (dir[1] - a.cos()).abs() < 1e-6,
            "{dir:?}"
        );
        // the candidates are scored as before
        assert_eq!(master["candidates"], auto["master"]["candidates"]);
    }
    // the parts' cameras follow the master
    let c = cams(&m, &sk, &[("azimuth", ParamValue::Float(90.0))]);
    assert_eq!(c.master.azimuth, 90.0);
    assert!((c.master.view.direction - DVec3::new(-1.0, 0.0, 0.0)).length() < 1e-9);
}

#[test]
fn long_thin_parts_are_seen_across_their_length() {
    // a post along z and a rail along x, touching; skeletons along their lengths
    let m = boxes(
        &[
            (0, [-0.1, -0.1, 0.0], [0.1, 0.1, 3.0]),
            (1, [0.1, -0.05, 2.0], [2.1, 0.05, 2.3]),
        ],
        &["post", "rail"],
    );
    let sk = line_skeleton(
        &m,
        &[
            Some((DVec3::new(0.0, 0.0, 0.1), DVec3::new(0.0, 0.0, 2.9))),
            Some((DVec3::new(0.2, 0.0, 2.15), DVec3::new(2.0, 0.0, 2.15))),
        ],
    );
    let c = cams(&m, &sk, &[]);
    let post = &c.cams[0];
    assert!(
        post.view.direction.z.abs() < 1e-6,
        "post seen across: {:?}",
        post.view.direction
    );
    assert!(post.dropped.unwrap().z.abs() > 0.999);
    let rail = &c.cams[1];
    assert!(
        rail.view.direction.x.abs() < 1e-6,
        "rail seen across: {:?}",
        rail.view.direction
    );
    // the rail's largest face is its 2 x 0.3 side (normal y), not its 2 x 0.1 top
    assert!(rail.view.direction.y.abs() > 0.999, "{:?}", rail.view.direction);
    for cam in &c.cams {
        assert!(
            cam.view.direction.dot(c.master.view.direction) >= -1e-9,
            "eye on the master's side"
        );
    }
    // without a skeleton the larger face wins: the post's end is small, so still across
    let none = line_skeleton(&m, &[None, None]);
    let c = cams(&m, &none, &[]);
    assert!(c.cams[0].dropped.is_none());
    assert!(c.cams[0].view.direction.z.abs() < 1e-6);
}

/// A chiral part: arms of lengths 3, 2 and 1.5 from a corner along +x, +y, +z.
fn tripod(part: usize) -> Vec<(usize, [f64; 3], [f64; 3])> {
    vec![
        (part, [0.0, 0.0, 0.0], [3.0, 0.4, 0.4]),
        (part, [0.0, 0.4, 0.0], [0.4, 2.0, 0.4]),
        (part, [0.0, 0.0, 0.4], [0.4, 0.4, 1.5]),
    ]
}

fn render_mask(m: &Mesh, p: usize, view: &View, size: [f64; 2], pixel: f64) -> Array2<bool> {
    let tris = &ortho::part_triangles(m)[p];
    let b = ortho::bounds(m, tris, view);
    let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    let (w, h) = (
        (size[0] / pixel).ceil() as usize + 4,
        (size[1] / pixel).ceil() as usize + 4,
    );
    let frame = Frame {
        x0: cx - 0.5 * w as f64 * pixel,
        y_top: cy + 0.5 * h as f64 * pixel,
        pixel,
        width: w,
        height: h,
    };
    ortho::rasterize(m, tris, view, &frame).coverage()
}

#[test]
fn a_rotated_copy_is_a_repeat_and_renders_alike() {
    let mut list = tripod(0);
    list.extend(tripod(1));
    let mut m = boxes(&list, &["a", "b"]);
    let rot = DMat3::from_rotation_z(90f64.to_radians());
    let shift = DVec3::new(6.0, 1.0, 0.5);
    transform_part(&mut m, 1, |p| rot * p + shift);
    let sk = line_skeleton(&m, &[None, None]);
    let c = cams(&m, &sk, &[]);
    assert_eq!(c.cams[1].repeat_of, Some(0));
    assert_eq!(c.cams[1].mirror_of, None);
    assert_eq!(c.cams[0].repeat_of, None);
    let (va, vb) = (c.cams[0].view, c.cams[1].view);
    let ba = ortho::bounds(&m, &ortho::part_triangles(&m)[0], &va);
    let size = [ba[2] - ba[0], ba[3] - ba[1]];
    let pixel = size[0].max(size[1]) / 128.0;
    let (ma, mb) = (
        render_mask(&m, 0, &va, size, pixel),
        render_mask(&m, 1, &vb, size, pixel),
    );
    assert_eq!(ma.dim(), mb.dim());
    let differ = ma.iter().zip(&mb).filter(|(a, b)| a != b).count();
    let area = ma.iter().filter(|&&a| a).count();
    assert!(area > 1000, "{area}");
    assert!(differ <= 20, "{differ} pixels differ of {area}");
    // with repeats off the copy gets its own camera and no repeat
    let c = cams(&m, &sk, &[("repeats", ParamValue::Bool(false))]);
    assert_eq!(c.cams[1].repeat_of, None);
    // a different part is not a repeat
    let mut other = tripod(0);
    other.push((1, [5.0, 0.0, 0.0], [8.0, 0.4, 0.4]));
    other.push((1, [5.0, 0.4, 0.0], [5.4, 2.0, 0.4]));
    other.push((1, [5.0, 0.0, 0.4], [5.4, 0.4, 2.5]));
    let m = boxes(&other, &["a", "b"]);
    let c = cams(&m, &line_skeleton(&m, &[None, None]), &[]);
    assert_eq!((c.cams[1].repeat_of, c.cams[1].mirror_of), (None, None));
}

#[test]
fn a_mirror_image_is_not_a_repeat_but_a_mirror() {
    let mut list = tripod(0);
    list.extend(tripod(1));
    let mut m = boxes(&list, &["left", "right"]);
    transform_part(&mut m, 1, |p| DVec3::new(-p.x - 1.0, p.y, p.z));
    flip_part(&mut m, 1);
    let sk = line_skeleton(&m, &[None, None]);
    let c = cams(&m, &sk, &[]);
    assert_eq!(c.cams[1].repeat_of, None, "a reflection is not a rigid motion");
    assert_eq!(c.cams[1].mirror_of, Some(0));
    // the mirrored camera draws the mirror image: flip one mask left-right to compare
    let (va, vb) = (c.cams[0].view, c.cams[1].view);
    let ba = ortho::bounds(&m, &ortho::part_triangles(&m)[0], &va);
    let size = [ba[2] - ba[0], ba[3] - ba[1]];
    let pixel = size[0].max(size[1]) / 128.0;
    let ma = render_mask(&m, 0, &va, size, pixel);
    let mb = render_mask(&m, 1, &vb, size, pixel);
    let w = ma.dim().1;
    let differ = (0..ma.dim().0)
        .flat_map(|y| (0..w).map(move |x| (y, x)))
        .filter(|&(y, x)| ma[[y, x]] != mb[[y, w - 1 - x]])
        .count();
    assert!(differ <= 20, "{differ}");
    let c = cams(&m, &sk, &[("mirrors", ParamValue::Bool(false))]);
    assert_eq!((c.cams[1].repeat_of, c.cams[1].mirror_of), (None, None));
}

fn chair() -> Mesh {
    let mut list = vec![
        (0, [-0.5, -0.5, 0.0], [0.5, 0.5, 0.1]),
        (1, [-0.5, 0.4, 0.1], [0.5, 0.5, 1.0]),
    ];
    for (k, (x, y)) in [(-0.45, -0.45), (0.45, -0.45), (-0.45, 0.45), (0.45, 0.45)]
        .iter()
        .enumerate()
    {
        list.push((2 + k, [x - 0.04, y - 0.04, -0.9], [x + 0.04, y + 0.04, 0.0]));
    }
    boxes(&list, &["seat", "back", "leg0", "leg1", "leg2", "leg3"])
}

fn chair_skeleton(m: &Mesh) -> Json {
    let mut lines = vec![
        Some((DVec3::new(-0.45, 0.0, 0.05), DVec3::new(0.45, 0.0, 0.05))),
        Some((DVec3::new(-0.45, 0.45, 0.55), DVec3::new(0.45, 0.45, 0.55))),
    ];
    for (x, y) in [(-0.45, -0.45), (0.45, -0.45), (-0.45, 0.45), (0.45, 0.45)] {
        lines.push(Some((DVec3::new(x, y, -0.85), DVec3::new(x, y, -0.05))));
    }
    line_skeleton(m, &lines)
}

#[test]
fn cameras_are_orthonormal_and_connections_line_up() {
    let m = chair();
    let graph = graph_of(&m);
    let ls = [("align", ParamValue::Choice("least-squares".into()))];
    let c = compute(&m, &graph, &chair_skeleton(&m), &params(&ls)).unwrap();
    let gi = read_graph(&graph, &m.part_names).unwrap();
    for cam in c.cams.iter().map(|c| c.view).chain([c.master.view]) {
        assert!((cam.direction.length() - 1.0).abs() < 1e-9);
        assert!((cam.up.length() - 1.0).abs() < 1e-9);
        assert!(cam.up.dot(cam.direction).abs() < 1e-9);
        assert!((cam.right - cam.direction.cross(cam.up)).length() < 1e-9);
    }
    // the legs repeat the first leg
    for k in 3..6 {
        assert_eq!(c.cams[k].repeat_of, Some(2), "{k}");
    }
    // a part with one connection: its horizontal offset to it is the master's
    for p in [1, 2] {
        let view = c.cams[p].view;
        assert_eq!(gi.connections[p].len(), 1);
        let v = gi.connections[p][0] - gi.center[p];
        let w = v.dot(c.master.view.right);
        let rho = v.dot(view.right).hypot(v.dot(view.up));
        if w.abs() <= rho {
            assert!((v.dot(view.right) - w).abs() < 1e-6 * rho.max(1e-9), "part {p}");
        }
    }
}

#[test]
fn field_up_is_z_for_the_master_direction_and_horizontal_views() {
    let master = ring_view(DVec3::ZERO, 30.0);
    assert!((field_up(master.direction, &master) - DVec3::Z).length() < 1e-12);
    assert!((field_up(master.right, &master) - DVec3::Z).length() < 1e-12);
    let up = field_up(-DVec3::Z, &master);
    assert!(up.dot(DVec3::Z).abs() < 1e-12 && (up.length() - 1.0).abs() < 1e-12);
}

#[test]
fn output_is_the_same_on_any_thread_count() {
    let m = chair();
    let sk = chair_skeleton(&m);
    let inputs = vec![
        ("mesh", Value::Mesh(m.clone())),
        ("graph", Value::Data(graph_of(&m))),
        ("skeleton", Value::Data(sk)),
    ];
    let once = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| run_kind(&KIND, inputs.clone(), &[("candidates", ParamValue::Int(12))]))
    };
    let (a, b) = (once(1), once(3));
    assert_eq!(a, b);
    match (&a["master-view"], &a["part-views"]) {
        (Value::Image(mv), Value::Image(pv)) => {
            assert!(mv.width().max(mv.height()) >= 256 && pv.width() > 160);
            assert!(mv.rgb.iter().any(|&x| x == 0.0), "outlines drawn");
        }
        _ => panic!("images expected"),
    }
    let Value::Data(j) = &a["cameras"] else { panic!() };
    assert_eq!(j["master"]["candidates"].as_array().unwrap().len(), 12);
    assert_eq!(j["parts"][3]["repeat_of"], json!("leg0"));
    assert!(View::from_json(&j["parts"][0]).is_ok());
}

#[test]
fn bad_inputs_say_what_is_wrong() {
    let m = chair();
    let graph = graph_of(&m);
    let e = compute(&m, &json!({}), &chair_skeleton(&m), &params(&[]))
        .err()
        .unwrap();
    assert!(e.message.contains("graph"), "{}", e.message);
    let e = compute(&m, &graph, &json!({"parts": []}), &params(&[]))
        .err()
        .unwrap();
    assert!(e.message.contains("\"seat\" is missing"), "{}", e.message);
}

// ------------------------------------------------------------------ up and face rules

/// Each part's camera under a given master, as `compute` makes it (before repeats).
fn cameras_under(m: &Mesh, sk: &Json, master: &View, align: Align, face: FaceRule) -> Vec<PartCamera> {
    let gi = read_graph(&graph_of(m), &m.part_names).unwrap();
    let sk = read_skeleton(sk, &m.part_names).unwrap();
    ortho::part_triangles(m)
        .into_iter()
        .enumerate()
        .map(|(p, t)| {
            let g = part_geom(m, t, false);
            part_camera(&g, gi.center[p], &gi.connections[p], &sk[p], master, align, face)
        })
        .collect()
}

const FRONT: FaceRule = FaceRule::Front { share: 0.3 };

/// An open carcass (sides, top, bottom, back, a shelf), two doors on its lower front and a
/// drawer box (wider and deeper than high) in the bay above the shelf.
fn cabinet() -> (Mesh, Json) {
    cabinet_with(&[])
}

/// [`cabinet`] with `extra` boxes added to its parts.
fn cabinet_with(extra: &[(usize, [f64; 3], [f64; 3])]) -> (Mesh, Json) {
    let mut list = vec![
        (0, [-0.5, -0.25, 0.0], [-0.46, 0.25, 1.2]),
        (0, [0.46, -0.25, 0.0], [0.5, 0.25, 1.2]),
        (0, [-0.46, -0.25, 0.0], [0.46, 0.25, 0.04]),
        (0, [-0.46, -0.25, 1.16], [0.46, 0.25, 1.2]),
        (0, [-0.46, 0.21, 0.04], [0.46, 0.25, 1.16]),
        (0, [-0.46, -0.25, 0.8], [0.46, 0.21, 0.84]),
        (1, [-0.46, -0.27, 0.04], [-0.005, -0.25, 0.8]),
        (2, [0.005, -0.27, 0.04], [0.46, -0.25, 0.8]),
        (3, [-0.46, -0.25, 0.84], [0.46, 0.2, 1.04]),
    ];
    list.extend_from_slice(extra);
    let m = boxes(&list, &["carcass", "door-left", "door-right", "drawer"]);
    let z = |x: f64, y: f64, z0: f64, z1: f64| Some((DVec3::new(x, y, z0), DVec3::new(x, y, z1)));
    let sk = line_skeleton(
        &m,
        &[
            z(0.0, 0.0, 0.05, 1.15),
            z(-0.23, -0.26, 0.1, 0.75),
            z(0.23, -0.26, 0.1, 0.75),
            Some((DVec3::new(-0.4, -0.02, 0.94), DVec3::new(0.4, -0.02, 0.94))),
        ],
    );
    (m, sk)
}

/// Whether a view draws the world vertical upright: its right has no vertical part.
fn is_up(v: &View) -> bool {
    v.right.z.abs() < 1e-9 && v.up.z > 0.0
}

#[test]
fn a_cabinet_stays_upright_and_shows_its_drawer_front() {
    let (m, sk) = cabinet();
    let center = DVec3::new(0.0, 0.0, 0.6);
    let mut tilt = 0.0f64;
    for az in [0.0, 25.0, 330.0] {
        let master = ring_view(center, az);
        let c = cameras_under(&m, &sk, &master, Align::Upright, FRONT);
        for (p, cam) in c.iter().enumerate() {
            assert_eq!(cam.align, Align::Upright, "part {p} at azimuth {az}");
            assert!(cam.rotation.abs().to_degrees() < 1.0, "part {p} at azimuth {az}");
            assert!(is_up(&cam.view), "part {p} at azimuth {az}: up {:?}", cam.view.up);
            assert!(cam.view.direction.dot(master.direction) > 0.0);
        }
        for (p, cam) in c.iter().enumerate().take(3) {
            assert!(cam.view.direction.y > 0.999, "part {p} seen from the front");
            assert!(!cam.front, "part {p}: its largest face is its front already");
        }
        // the drawer's lid is its largest face; its front has 0.18/0.41 of that area
        let drawer = &c[3];
        assert!(drawer.front);
        assert!(drawer.view.direction.y > 0.999, "{:?}", drawer.view.direction);
        // the thesis' rules: the drawer from above, and the carcass and doors turned
        let thesis = cameras_under(&m, &sk, &master, Align::LeastSquares, FaceRule::Largest);
        assert!(
            thesis[3].view.direction.z.abs() > 0.999,
            "{:?}",
            thesis[3].view.direction
        );
        assert!(!thesis[3].front);
        for cam in &thesis[..3] {
            tilt = tilt.max(cam.rotation.abs().to_degrees());
        }
    }
    assert!(
        tilt > 1.0,
        "least squares tilts a door or the carcass under an oblique master: {tilt}"
    );
    // a drawer front below the share is no front: the lid stays
    let master = ring_view(center, 25.0);
    let c = cameras_under(&m, &sk, &master, Align::Upright, FaceRule::Front { share: 0.5 });
    assert!(!c[3].front && c[3].view.direction.z.abs() > 0.999);
    // and through the node with its defaults
    let c = cams(&m, &sk, &[]);
    assert!(is_up(&c.cams[0].view) && c.cams[0].align == Align::Upright);
    assert!(c.cams[3].front);
    let c = cams(
        &m,
        &sk,
        &[
            ("align", ParamValue::Choice("least-squares".into())),
            ("face", ParamValue::Choice("largest".into())),
        ],
    );
    assert!(c.cams[3].view.direction.z.abs() > 0.999);
}

/// A headband (a bar on two uprights) with an earpiece hanging off each end.
fn headphones() -> (Mesh, Json) {
    let m = boxes(
        &[
            (0, [-0.6, -0.1, 1.0], [0.6, 0.1, 1.1]),
            (0, [-0.7, -0.1, 0.3], [-0.6, 0.1, 1.1]),
            (0, [0.6, -0.1, 0.3], [0.7, 0.1, 1.1]),
            (1, [-0.9, -0.3, 0.0], [-0.7, 0.3, 0.6]),
            (2, [0.7, -0.3, 0.0], [0.9, 0.3, 0.6]),
        ],
        &["headband", "left", "right"],
    );
    let p = |x: f64, z: f64| DVec3::new(x, 0.0, z);
    let band = json!([
        p(-0.65, 0.3).to_array(),
        p(-0.65, 1.05).to_array(),
        p(0.65, 1.05).to_array(),
        p(0.65, 0.3).to_array()
    ]);
    let sk = json!({ "parts": [
        { "name": "headband", "polylines": [band] },
        { "name": "left", "polylines": [] },
        { "name": "right", "polylines": [] },
    ]});
    (m, sk)
}

#[test]
fn a_headband_keeps_its_earpieces_level() {
    let (m, sk) = headphones();
    let gi = read_graph(&graph_of(&m), &m.part_names).unwrap();
    let ends = &gi.connections[0];
    assert_eq!(ends.len(), 2);
    let center = DVec3::new(0.0, 0.0, 0.55);
    for az in [0.0, 25.0, 340.0] {
        let master = ring_view(center, az);
        let c = cameras_under(&m, &sk, &master, Align::Upright, FRONT);
        let band = &c[0].view;
        assert_eq!(c[0].align, Align::Upright);
        assert!(is_up(band));
        let dz = (ends[0] - ends[1]).dot(band.up);
        assert!(dz.abs() < 1e-9, "earpieces {dz} apart in height at azimuth {az}");
        // left stays left
        let left = if ends[0].x < ends[1].x { ends[0] } else { ends[1] };
        assert!((left - gi.center[0]).dot(band.right) < 0.0);
        for cam in &c[1..] {
            assert!(is_up(&cam.view) && cam.align == Align::Upright);
        }
        if az != 0.0 {
            // the 4.3.5 match turns the band by the master's obliquity
            let ls = cameras_under(&m, &sk, &master, Align::LeastSquares, FRONT);
            let dz = (ends[0] - ends[1]).dot(ls[0].view.up);
            assert!(dz.abs() > 0.1, "least squares at azimuth {az}: {dz}");
        }
    }
}

#[test]
fn upright_falls_back_where_the_vertical_would_swap_left_and_right() {
    // a tall block seen from its broad front (+y), with stubs on its right side at the
    // front and on its left side at the back
    let m = boxes(
        &[
            (0, [-0.5, -0.3, 0.0], [0.5, 0.3, 1.5]),
            (1, [0.5, -0.3, 0.6], [0.7, -0.2, 0.8]),
            (2, [-0.7, 0.2, 0.6], [-0.5, 0.3, 0.8]),
        ],
        &["block", "front-stub", "back-stub"],
    );
    let sk = line_skeleton(&m, &[None, None, None]);
    let center = DVec3::new(0.0, 0.0, 0.75);
    // from the front the master sees the stubs as the block's camera does
    let c = cameras_under(&m, &sk, &ring_view(center, 0.0), Align::Upright, FRONT);
    assert_eq!(c[0].align, Align::Upright);
    assert!(is_up(&c[0].view));
    // nearly from the side (+x) the master sees the back stub to the right of the front one;
    // least squares matches that by turning the block upside down, which upright does not
    // do: it keeps the block upright, the stubs' order swapped
    let master = ring_view(center, 80.0);
    let c = cameras_under(&m, &sk, &master, Align::Upright, FRONT);
    assert!(c[0].view.direction.y > 0.999, "{:?}", c[0].view.direction);
    let ls = cameras_under(&m, &sk, &master, Align::LeastSquares, FRONT);
    assert!(
        ls[0].view.up.z < 0.0,
        "least squares turns it over: {:?}",
        ls[0].view.up
    );
    assert_eq!(c[0].align, Align::Upright);
    assert!(is_up(&c[0].view));
    // a seat seen from above has no vertical to keep; squared to the page its four legs
    // would pair up one behind the other, which the master sees side by side, so it keeps
    // least squares
    let chair = chair();
    let c = cameras_under(
        &chair,
        &chair_skeleton(&chair),
        &ring_view(DVec3::ZERO, 20.0),
        Align::Upright,
        FRONT,
    );
    assert!(c[0].view.direction.z.abs() > 0.999);
    assert_eq!(c[0].align, Align::LeastSquares);
    assert!(c[2..]
        .iter()
        .all(|leg| leg.align == Align::Upright && is_up(&leg.view)));
}

#[test]
fn a_top_seen_from_above_is_squared_to_the_page_where_its_connections_allow() {
    // a 2 x 1 top on one post at its centre, the master 20° round from the front: the
    // top's camera looks down, and its edges lie along the page's axes
    let m = boxes(
        &[
            (0, [-1.0, -0.5, 1.0], [1.0, 0.5, 1.05]),
            (1, [-0.05, -0.05, 0.0], [0.05, 0.05, 1.0]),
        ],
        &["top", "post"],
    );
    let sk = line_skeleton(
        &m,
        &[
            Some((DVec3::new(-1.0, 0.0, 1.025), DVec3::new(1.0, 0.0, 1.025))),
            Some((DVec3::new(0.0, 0.0, 0.0), DVec3::new(0.0, 0.0, 1.0))),
        ],
    );
    let master = ring_view(DVec3::new(0.0, 0.0, 0.5), 20.0);
    let square = |v: &View| v.right.x.abs().max(v.right.y.abs()) > 1.0 - 1e-9;
    let c = cameras_under(&m, &sk, &master, Align::Upright, FRONT);
    assert!(c[0].view.direction.z.abs() > 0.999, "{:?}", c[0].view.direction);
    assert_eq!(c[0].align, Align::BoxAligned);
    assert!(square(&c[0].view), "{:?}", c[0].view.right);
    // within 45° of least squares' turn, which alone leaves the top at a slant
    let ls = cameras_under(&m, &sk, &master, Align::LeastSquares, FRONT);
    assert!(!square(&ls[0].view), "{:?}", ls[0].view.right);
    let turn = wrap(c[0].rotation - ls[0].rotation).abs();
    assert!(turn <= std::f64::consts::FRAC_PI_4 + 1e-9, "{turn}");
    // the post is upright
    assert_eq!(c[1].align, Align::Upright);
}

/// Per connection, the smaller turn that matches its horizontal offset (or, out of reach,
/// comes nearest), found by scanning the circle and refining.
fn scanned_roots(view: &View, center: DVec3, conns: &[DVec3], master: &View) -> Vec<f64> {
    use std::f64::consts::{PI, TAU};
    conns
        .iter()
        .map(|&a| {
            let v = a - center;
            let w = v.dot(master.right);
            let f = |t: f64| v.dot(turned(view, t).right) - w;
            let n = 3600;
            let ts: Vec<f64> = (0..=n).map(|k| -PI + TAU * k as f64 / n as f64).collect();
            let mut roots = Vec::new();
            for k in 0..n {
                let (mut lo, mut hi) = (ts[k], ts[k + 1]);
                if f(lo).signum() != f(hi).signum() {
                    for _ in 0..60 {
                        let mid = 0.5 * (lo + hi);
                        if f(mid).signum() == f(lo).signum() {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    roots.push(0.5 * (lo + hi));
                }
            }
            if roots.is_empty() {
                let k = (0..n)
                    .min_by(|&i, &j| f(ts[i]).abs().total_cmp(&f(ts[j]).abs()))
                    .unwrap();
                let (mut lo, mut hi) = (ts[k] - TAU / n as f64, ts[k] + TAU / n as f64);
                for _ in 0..100 {
                    let (m1, m2) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
                    if f(m1).abs() <= f(m2).abs() {
                        hi = m2;
                    } else {
                        lo = m1;
                    }
                }
                roots.push(0.5 * (lo + hi));
            }
            roots
                .into_iter()
                .min_by(|a, b| a.abs().total_cmp(&b.abs()))
                .unwrap()
        })
        .collect()
}

#[test]
fn thesis_average_is_the_mean_of_one_root_per_connection() {
    let m = chair();
    let gi = read_graph(&graph_of(&m), &m.part_names).unwrap();
    let sk = read_skeleton(&chair_skeleton(&m), &m.part_names).unwrap();
    let master = ring_view(DVec3::ZERO, 20.0);
    let tris = ortho::part_triangles(&m);
    for p in [0usize, 1, 2] {
        let g = part_geom(&m, tris[p].clone(), false);
        let ta = part_camera(
            &g,
            gi.center[p],
            &gi.connections[p],
            &sk[p],
            &master,
            Align::ThesisAverage,
            FaceRule::Largest,
        );
        let ls = part_camera(
            &g,
            gi.center[p],
            &gi.connections[p],
            &sk[p],
            &master,
            Align::LeastSquares,
            FaceRule::Largest,
        );
        assert_eq!(ta.view.direction, ls.view.direction);
        // the rotation is measured from the same B.7 start
        let initial = turned(&ta.view, -ta.rotation);
        let roots = scanned_roots(&initial, gi.center[p], &gi.connections[p], &master);
        let mean = roots.iter().sum::<f64>() / roots.len() as f64;
        assert!(
            (ta.rotation - mean).abs() < 1e-3,
            "part {p}: {} vs {mean}",
            ta.rotation
        );
        if gi.connections[p].len() == 1 {
            // one connection: the thesis' θ_ij, which least squares also finds
            assert!((ta.rotation - ls.rotation).abs() < 1e-6, "part {p}");
        }
    }
    // the seat's four legs: the average falls between the two families of solutions
    let g = part_geom(&m, tris[0].clone(), false);
    let ta = part_camera(
        &g,
        gi.center[0],
        &gi.connections[0],
        &sk[0],
        &master,
        Align::ThesisAverage,
        FaceRule::Largest,
    );
    let ls = part_camera(
        &g,
        gi.center[0],
        &gi.connections[0],
        &sk[0],
        &master,
        Align::LeastSquares,
        FaceRule::Largest,
    );
    assert!(
        (ta.rotation - ls.rotation).abs().to_degrees() > 5.0,
        "{} {}",
        ta.rotation,
        ls.rotation
    );
}

// ------------------------------------------------------------------ real meshes

fn load(file: &str) -> Option<Mesh> {
    let path = format!("/work/shared/data/meshes/{file}");
    let Ok(bytes) = std::fs::read(&path) else {
        eprintln!("skipping: {path} is not present");
        return None;
    };
    let file = ParamValue::File(FileInput {
        path: path.clone(),
        bytes: Arc::new(bytes),
        hash: String::new(),
    });
    let out = run_kind(&crate::kinds::load_mesh::KIND, vec![], &[("path", file)]);
    match out.get("mesh") {
        Some(Value::Mesh(m)) => Some(m.clone()),
        _ => None,
    }
}

fn skeleton_of(m: &Mesh) -> Json {
    let kind = crate::find("skeleton").expect("the skeleton kind is registered");
    let out = run_kind(kind, vec![("mesh", Value::Mesh(m.clone()))], &[]);
    match &out["skeleton"] {
        Value::Data(d) => d.clone(),
        _ => unreachable!(),
    }
}

#[test]
fn sunglasses_temples_and_earhooks_are_mirror_pairs() {
    let Some(m) = load("khronos_SunglassesKhronos.glb") else {
        return;
    };
    let c = cams(&m, &skeleton_of(&m), &[]);
    let name = |i: Option<usize>| i.map(|i| m.part_names[i].as_str());
    let report: Vec<String> = (0..m.part_names.len())
        .map(|p| {
            format!(
                "{}: repeat_of {:?} mirror_of {:?}",
                m.part_names[p],
                name(c.cams[p].repeat_of),
                name(c.cams[p].mirror_of)
            )
        })
        .collect();
    eprintln!("{}", report.join("\n"));
    let find = |n: &str| m.part_names.iter().position(|x| x == n).unwrap();
    for (a, b) in [("EarhookRight", "EarhookLeft"), ("TempleRight", "TempleLeft")] {
        let cam = &c.cams[find(b)];
        assert!(
            cam.repeat_of == Some(find(a)) || cam.mirror_of == Some(find(a)),
            "{b} should repeat or mirror {a}"
        );
    }
}

/// `cargo test --release -p stylfab-nodes --lib kinds::cameras -- --ignored --nocapture`
#[test]
#[ignore]
fn chess_board_timing() {
    let Some(m) = load("sketchfab_chess_board_179k.glb") else {
        return;
    };
    let t0 = std::time::Instant::now();
    let graph = graph_of(&m);
    let t1 = std::time::Instant::now();
    let sk = skeleton_of(&m);
    let t2 = std::time::Instant::now();
    let inputs = vec![
        ("mesh", Value::Mesh(m.clone())),
        ("graph", Value::Data(graph)),
        ("skeleton", Value::Data(sk)),
    ];
    let out = run_kind(&KIND, inputs, &[]);
    let t3 = std::time::Instant::now();
    eprintln!(
        "chess board, {} triangles, {} threads: parts {:.3} s, skeleton {:.3} s, cameras {:.3} s, total {:.3} s",
        m.triangles.len(),
        rayon::current_num_threads(),
        (t1 - t0).as_secs_f64(),
        (t2 - t1).as_secs_f64(),
        (t3 - t2).as_secs_f64(),
        (t3 - t0).as_secs_f64()
    );
    // where the time goes, and how close the look-alike parts come
    let t = std::time::Instant::now();
    let sc = scene(&m).unwrap();
    let master = master_camera(&sc, "silhouette-length", 36, 256, None);
    let t4 = std::time::Instant::now();
    let geoms: Vec<PartGeom> = ortho::part_triangles(&m)
        .into_par_iter()
        .map(|t| part_geom(&m, t, true))
        .collect();
    let t5 = std::time::Instant::now();
    let all: Vec<u32> = (0..m.triangles.len() as u32).collect();
    let frame = Frame::fit(ortho::bounds(&m, &all, &master.view), 256, 4);
    let _ = shaded(&m, &all, &master.view, &frame);
    let t6 = std::time::Instant::now();
    eprintln!(
        "master {:.3} s, part frames and samples {:.3} s, master view {:.3} s",
        (t4 - t).as_secs_f64(),
        (t5 - t4).as_secs_f64(),
        (t6 - t5).as_secs_f64()
    );
    for (p, g) in geoms.iter().enumerate() {
        eprintln!("{} area {:.4} spread {:?}", m.part_names[p], g.area, g.spread);
    }
    for i in 0..geoms.len() {
        for j in i + 1..geoms.len() {
            if similar(&geoms[i], &geoms[j], 0.02) {
                let (pr, mi) = matching_motions(&geoms[i], &geoms[j], 0.02);
                eprintln!(
                    "similar {} {}: proper {:?} mirror {:?}",
                    m.part_names[i],
                    m.part_names[j],
                    pr.first().map(|x| x.error),
                    mi.first().map(|x| x.error)
                );
            }
        }
    }
    let Value::Data(j) = &out["cameras"] else { panic!() };
    for p in j["parts"].as_array().unwrap() {
        eprintln!(
            "{} repeat_of {} mirror_of {}",
            p["name"], p["repeat_of"], p["mirror_of"]
        );
    }
}

// ------------------------------------------------------------------ turned-over repeats, tops

/// [`cabinet`] with a raised stile along each door's inner edge: the right door is the left
/// one turned a half turn about its own normal (and its mirror image), not a shifted copy.
fn cabinet_with_handles() -> (Mesh, Json) {
    cabinet_with(&[
        (1, [-0.085, -0.31, 0.04], [-0.005, -0.27, 0.8]),
        (2, [0.005, -0.31, 0.04], [0.085, -0.27, 0.8]),
    ])
}

#[test]
fn a_repeat_turned_over_is_drawn_the_right_way_up() {
    let (m, sk) = cabinet_with_handles();
    let c = cams(&m, &sk, &[]);
    assert_eq!(c.cams[2].repeat_of, Some(1), "the right door repeats the left");
    let (left, right) = (&c.cams[1].view, &c.cams[2].view);
    assert!(is_up(left), "{:?}", left.up);
    // the motion turns the door over about its normal; its camera is turned back
    assert!(
        is_up(right),
        "the right door is drawn upside down: {:?}",
        right.up
    );
    assert!(left.direction.dot(right.direction) > 0.99);
    // so the two doors' stiles, side by side in the object, meet in the middle on the sheet
    let stile = |v: &View, x: f64| {
        v.project(DVec3::new(x, -0.31, 0.42)).x - v.project(DVec3::new(x.signum() * 0.23, -0.25, 0.42)).x
    };
    assert!(stile(left, -0.045) > 0.0, "the left door's stile on its right");
    assert!(stile(right, 0.045) < 0.0, "the right door's stile on its left");
}

/// One flat box `w` x `d` x `h` about the origin, tilted by `tilt` degrees about x.
fn slab(w: f64, d: f64, h: f64, tilt: f64) -> Mesh {
    let mut m = boxes(
        &[(0, [-w / 2.0, -d / 2.0, -h / 2.0], [w / 2.0, d / 2.0, h / 2.0])],
        &["slab"],
    );
    let r = DMat3::from_rotation_x(tilt.to_radians());
    for v in &mut m.vertices {
        *v = (r * DVec3::from_array(v.map(f64::from)))
            .to_array()
            .map(|x| x as f32);
    }
    m
}

#[test]
fn a_top_is_seen_from_above_however_it_leans() {
    // a board leaning 2° toward or away from the master: its camera looks down on it, not up
    // at its underside because the axis leans a little toward the master's eye
    for tilt in [-2.0, 2.0] {
        let m = slab(1.0, 0.8, 0.03, tilt);
        let sk = line_skeleton(&m, &[None]);
        let c = cams(&m, &sk, &[("azimuth", ParamValue::Float(0.0))]);
        assert!(
            c.cams[0].view.direction.z < -0.99,
            "tilt {tilt}: {:?}",
            c.cams[0].view.direction
        );
        // B.6 as printed (the thesis' face rule) puts the eye in the master's half-space,
        // which for one of the two leans is below the board
        let thesis = cams(
            &m,
            &sk,
            &[
                ("azimuth", ParamValue::Float(0.0)),
                ("face", ParamValue::Choice("largest".into())),
            ],
        );
        let d = thesis.cams[0].view.direction;
        assert!(d.z.abs() > 0.99 && d.y > 0.0, "tilt {tilt}: {d:?}");
    }
}

#[test]
fn a_shallow_drawer_shows_its_front_a_plate_its_top() {
    // a tray 1 wide, 0.6 deep, 0.11 high: its front has 0.18 of its lid's area
    let tray = slab(1.0, 0.6, 0.11, 0.0);
    let sk = line_skeleton(&tray, &[None]);
    let c = cams(&tray, &sk, &[]);
    assert!(c.cams[0].front, "the default share (0.14) takes the front");
    assert!(
        c.cams[0].view.direction.y.abs() > 0.999,
        "{:?}",
        c.cams[0].view.direction
    );
    let thesis = cams(&tray, &sk, &[("face", ParamValue::Choice("largest".into()))]);
    assert!(thesis.cams[0].view.direction.z.abs() > 0.999);
    // a plate (rim 0.08 of its width) keeps its top
    let plate = slab(1.0, 1.0, 0.08, 0.0);
    let c = cams(&plate, &line_skeleton(&plate, &[None]), &[]);
    assert!(!c.cams[0].front && c.cams[0].view.direction.z.abs() > 0.999);
}

#[test]
fn a_slab_on_two_posts_is_squared_with_its_posts_side_by_side_from_every_side() {
    // a 2 x 1 slab on posts at its two ends: from every azimuth one of the four square turns
    // lays the posts side by side in the master's order, though the nearest to least
    // squares may stand them one above the other
    let m = boxes(
        &[
            (0, [-1.0, -0.5, 1.0], [1.0, 0.5, 1.05]),
            (1, [-0.95, -0.05, 0.0], [-0.85, 0.05, 1.0]),
            (2, [0.85, -0.05, 0.0], [0.95, 0.05, 1.0]),
        ],
        &["slab", "post-left", "post-right"],
    );
    let sk = line_skeleton(
        &m,
        &[
            Some((DVec3::new(-1.0, 0.0, 1.025), DVec3::new(1.0, 0.0, 1.025))),
            Some((DVec3::new(-0.9, 0.0, 0.0), DVec3::new(-0.9, 0.0, 1.0))),
            Some((DVec3::new(0.9, 0.0, 0.0), DVec3::new(0.9, 0.0, 1.0))),
        ],
    );
    let square = |v: &View| v.right.x.abs().max(v.right.y.abs()) > 1.0 - 1e-9;
    for az in (0..360).step_by(15) {
        let master = ring_view(DVec3::new(0.0, 0.0, 0.5), az as f64);
        let c = cameras_under(&m, &sk, &master, Align::Upright, FRONT);
        assert!(c[0].view.direction.z < -0.999, "azimuth {az}");
        assert_eq!(c[0].align, Align::BoxAligned, "azimuth {az}");
        assert!(square(&c[0].view), "azimuth {az}: {:?}", c[0].view.right);
        // where the master sees the posts apart, the slab's picture has them apart, in order
        let (l, r) = (DVec3::new(-0.9, 0.0, 1.0), DVec3::new(0.9, 0.0, 1.0));
        let w = (r - l).dot(master.right);
        if w.abs() > 0.2 {
            let x = (r - l).dot(c[0].view.right);
            assert!(
                x * w > 0.0 && x.abs() > 0.2,
                "azimuth {az}: {x} against the master's {w}"
            );
        }
    }
}

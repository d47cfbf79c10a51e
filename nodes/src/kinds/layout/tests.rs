//! Tests of `layout`, and the small meshes, graphs and cameras other kinds' tests build on.

use super::*;
use std::collections::BTreeMap;
use std::sync::Arc;

/// The 12 outward triangles of a box whose corners are numbered as [`box_corners`] does.
pub(crate) const BOX_TRIANGLES: [[u32; 3]; 12] = [
    [0, 3, 2],
    [0, 2, 1],
    [4, 5, 6],
    [4, 6, 7],
    [0, 1, 5],
    [0, 5, 4],
    [2, 3, 7],
    [2, 7, 6],
    [1, 2, 6],
    [1, 6, 5],
    [0, 4, 7],
    [0, 7, 3],
];

/// The 8 corners of the axis-aligned box `lo`..`hi`: the bottom face counter-clockwise
/// seen from above from `lo`, then the top face likewise.
pub(crate) fn box_corners<T: Copy>(lo: [T; 3], hi: [T; 3]) -> [[T; 3]; 8] {
    std::array::from_fn(|k| {
        [
            if [1, 2, 5, 6].contains(&k) { hi[0] } else { lo[0] },
            if [2, 3, 6, 7].contains(&k) { hi[1] } else { lo[1] },
            if k >= 4 { hi[2] } else { lo[2] },
        ]
    })
}

/// Axis-aligned boxes, 12 outward triangles each, box k in part `list[k].0` of `names`.
pub(crate) fn boxes_in_parts(list: &[(usize, [f64; 3], [f64; 3])], names: &[&str]) -> Mesh {
    let mut m = Mesh {
        vertices: vec![],
        triangles: vec![],
        triangle_parts: vec![],
        part_names: names.iter().map(|s| s.to_string()).collect(),
    };
    for &(p, lo, hi) in list {
        let base = m.vertices.len() as u32;
        m.vertices
            .extend(box_corners(lo, hi).map(|c| c.map(|x| x as f32)));
        for t in BOX_TRIANGLES {
            m.triangles.push(t.map(|i| base + i));
            m.triangle_parts.push(p as u32);
        }
    }
    m
}

/// Axis-aligned boxes, each its own part, 12 outward triangles each.
pub(crate) fn boxes(list: &[(&str, [f32; 3], [f32; 3])]) -> Mesh {
    let boxes: Vec<_> = list
        .iter()
        .enumerate()
        .map(|(p, (_, lo, hi))| (p, lo.map(f64::from), hi.map(f64::from)))
        .collect();
    let names: Vec<&str> = list.iter().map(|b| b.0).collect();
    boxes_in_parts(&boxes, &names)
}

pub(crate) fn cam(d: [f64; 3], up: [f64; 3], c: [f64; 3]) -> Json {
    View::new(DVec3::from_array(d), DVec3::from_array(up), DVec3::from_array(c)).to_json()
}

/// A graph (parts-node JSON) with the given centres and connections.
pub(crate) fn graph(names: &[&str], centers: &[[f64; 3]], edges: &[(usize, usize, [f64; 3])]) -> Json {
    json!({
        "parts": names.iter().zip(centers).map(|(n, c)| json!({"name": n, "center": c})).collect::<Vec<_>>(),
        "edges": edges.iter().map(|(i, j, a)| json!({"parts": [names[*i], names[*j]], "point": a})).collect::<Vec<_>>(),
    })
}

/// Cameras JSON: master from -y, part cameras from the given (direction, up) list.
pub(crate) fn cameras(names: &[&str], centers: &[[f64; 3]], dirs: &[([f64; 3], [f64; 3])]) -> Json {
    let mut parts = Vec::new();
    for ((n, c), (d, u)) in names.iter().zip(centers).zip(dirs) {
        let mut j = cam(*d, *u, *c);
        j["name"] = json!(n);
        parts.push(j);
    }
    json!({ "master": cam([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0; 3]), "parts": parts })
}

pub(crate) fn run_layout(
    mesh: &Mesh,
    g: &Json,
    c: &Json,
    extra: &[(&str, ParamValue)],
) -> Result<Outputs, NodeError> {
    let mut p = KIND.default_params();
    for (k, v) in extra {
        p.insert(k.to_string(), v.clone());
    }
    let inputs = Inputs::new(BTreeMap::from([
        ("mesh", Arc::new(Value::Mesh(mesh.clone()))),
        ("graph", Arc::new(Value::Data(g.clone()))),
        ("cameras", Arc::new(Value::Data(c.clone()))),
    ]));
    (KIND.run)(&inputs, &Params::new(p), &Context::default())
}

/// A little table: a top, four legs under its corners, each leg seen from its own side.
pub(crate) fn table() -> (Mesh, Json, Json) {
    let m = boxes(&[
        ("top", [-2.0, -1.0, 2.0], [2.0, 1.0, 2.3]),
        ("leg-a", [-2.0, -1.0, 0.0], [-1.7, -0.7, 2.0]),
        ("leg-b", [1.7, -1.0, 0.0], [2.0, -0.7, 2.0]),
        ("leg-c", [-2.0, 0.7, 0.0], [-1.7, 1.0, 2.0]),
        ("leg-d", [1.7, 0.7, 0.0], [2.0, 1.0, 2.0]),
    ]);
    let names = ["top", "leg-a", "leg-b", "leg-c", "leg-d"];
    let centers = [
        [0.0, 0.0, 2.15],
        [-1.85, -0.85, 1.0],
        [1.85, -0.85, 1.0],
        [-1.85, 0.85, 1.0],
        [1.85, 0.85, 1.0],
    ];
    let edges: Vec<(usize, usize, [f64; 3])> = (1..5)
        .map(|k| (0, k, [centers[k][0], centers[k][1], 2.0]))
        .collect();
    let g = graph(&names, &centers, &edges);
    // the top from above (tilted), legs from the front or the side
    let dirs = [
        ([0.0, 0.6, -0.8], [0.0, 0.8, 0.6]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([1.0, 0.3, 0.0], [0.0, 0.0, 1.0]),
    ];
    let c = cameras(&names, &centers, &dirs);
    (m, g, c)
}

fn layout_of(o: &Outputs) -> &Json {
    match &o["layout"] {
        Value::Data(d) => d,
        _ => panic!("layout is not data"),
    }
}

/// The entry named `name` of `doc["parts"]`.
pub(crate) fn part_named<'a>(doc: &'a Json, name: &str) -> &'a Json {
    doc["parts"]
        .as_array()
        .unwrap()
        .iter()
        .find(|q| q["name"] == name)
        .unwrap()
}

/// A JSON array of numbers.
pub(crate) fn floats(v: &Json) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// A JSON array of strings.
pub(crate) fn strs(v: &Json) -> Vec<&str> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect()
}

/// Sheet position of a 3D point of part `name` by the interfaces' formula.
pub(crate) fn on_sheet(layout: &Json, cams: &Json, name: &str, p: [f64; 3]) -> [f64; 2] {
    let part = part_named(layout, name);
    // the view the layout drew it in, else its camera's
    let v = View::from_json(part.get("view").unwrap_or_else(|| part_named(cams, name))).unwrap();
    let q = v.project(DVec3::from_array(p));
    let s = layout["scale"].as_f64().unwrap();
    let o = [
        part["origin_mm"][0].as_f64().unwrap(),
        part["origin_mm"][1].as_f64().unwrap(),
    ];
    [o[0] + s * q.x, o[1] - s * q.y]
}

#[test]
fn tree_connection_points_meet_on_the_sheet() {
    let (m, g, c) = table();
    // the thesis' placement (the top, seen from above, lies over the legs' tops, so the
    // default moves legs off it)
    let keep = ("overlap", ParamValue::Choice("keep".into()));
    let out = run_layout(&m, &g, &c, &[keep]).unwrap();
    let l = layout_of(&out);
    for e in g["edges"].as_array().unwrap() {
        let a = floats(&e["point"]);
        let (i, j) = (e["parts"][0].as_str().unwrap(), e["parts"][1].as_str().unwrap());
        let (u, v) = (
            on_sheet(l, &c, i, [a[0], a[1], a[2]]),
            on_sheet(l, &c, j, [a[0], a[1], a[2]]),
        );
        let d = ((u[0] - v[0]).powi(2) + (u[1] - v[1]).powi(2)).sqrt();
        // within a pixel at 10 px/mm
        assert!(d < 0.1, "{i}-{j}: {d} mm apart");
    }
    assert!(l["connections"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c["miss_mm"].as_f64().unwrap() < 1e-3));
    // the master looks along +y: the far legs (y = 0.7..1) come first, the top (y up to 1) too
    let order = strs(&l["order"]);
    assert_eq!(order, ["top", "leg-c", "leg-d", "leg-a", "leg-b"]);
    assert!(matches!(&out["picture"], Value::Vector(s) if s.contains(">leg-a</text>")));
}

#[test]
fn paper_fit_respects_margins_and_centres() {
    let (m, g, c) = table();
    for (paper, margin) in [("braille", 12.7), ("a4", 30.0), ("tabloid", 5.0)] {
        let out = run_layout(
            &m,
            &g,
            &c,
            &[
                ("paper", ParamValue::Choice(paper.into())),
                ("margin", ParamValue::Float(margin)),
                ("title_space", ParamValue::Float(0.0)),
                ("key_space", ParamValue::Float(0.0)),
            ],
        )
        .unwrap();
        let l = layout_of(&out);
        let (w, h) = (
            l["paper"]["width_mm"].as_f64().unwrap(),
            l["paper"]["height_mm"].as_f64().unwrap(),
        );
        // every vertex of every part inside the margins; the extent touches two opposite margins
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for (t, &part) in m.triangles.iter().zip(&m.triangle_parts) {
            for &v in t {
                let p = m.vertices[v as usize].map(|x| x as f64);
                let q = on_sheet(l, &c, &m.part_names[part as usize], p);
                for k in 0..2 {
                    lo[k] = lo[k].min(q[k]);
                    hi[k] = hi[k].max(q[k]);
                }
            }
        }
        let tol = 1e-3;
        assert!(lo[0] >= margin - tol && lo[1] >= margin - tol, "{paper}: {lo:?}");
        assert!(
            hi[0] <= w - margin + tol && hi[1] <= h - margin + tol,
            "{paper}: {hi:?}"
        );
        let touches_x = (lo[0] - margin).abs() < tol && (hi[0] - (w - margin)).abs() < tol;
        let touches_y = (lo[1] - margin).abs() < tol && (hi[1] - (h - margin)).abs() < tol;
        assert!(touches_x || touches_y, "{paper}: not as large as fits");
        assert!(
            ((lo[0] + hi[0]) / 2.0 - w / 2.0).abs() < tol && ((lo[1] + hi[1]) / 2.0 - h / 2.0).abs() < tol
        );
    }
}

#[test]
fn order_override_and_its_errors() {
    let (m, g, c) = table();
    let want = ["leg-a", "leg-b", "leg-c", "leg-d", "top"];
    let names = ParamValue::Names(want.iter().map(|s| s.to_string()).collect());
    let out = run_layout(&m, &g, &c, &[("order", names)]).unwrap();
    let order = strs(&layout_of(&out)["order"]);
    assert_eq!(order, want);
    let e = run_layout(
        &m,
        &g,
        &c,
        &[("order", ParamValue::Names(vec!["top".into(), "leg-a".into()]))],
    )
    .unwrap_err();
    assert!(
        e.message.contains("leaves out leg-b, leg-c, leg-d"),
        "{}",
        e.message
    );
    let e = run_layout(&m, &g, &c, &[("order", ParamValue::Names(vec!["seat".into()]))]).unwrap_err();
    assert!(e.message.contains("\"seat\""), "{}", e.message);
}

#[test]
fn least_squares_equals_traversal_on_a_tree_and_spreads_a_cycle() {
    let (m, g, c) = table();
    let s = Scene::read(&m, &g, &c).unwrap();
    let comp: Vec<usize> = (0..5).collect();
    let n = s.names.len();
    let mut adj = vec![Vec::new(); n];
    for (e, k) in s.connections.iter().enumerate() {
        adj[k.i].push((k.j, e));
        adj[k.j].push((k.i, e));
    }
    for root in 0..5 {
        let (t, _) = traverse(&s, &comp, root, &adj);
        let l = least_squares(&s, &comp, root).unwrap();
        for p in 0..5 {
            assert!(
                (t[p] - l[p]).length() < 1e-9,
                "root {root}, part {p}: {:?} vs {:?}",
                t[p],
                l[p]
            );
        }
    }
    // close a cycle: leg-a and leg-b joined by a rail at a point their cameras disagree on
    let mut g2 = g.clone();
    g2["edges"]
        .as_array_mut()
        .unwrap()
        .push(json!({"parts": ["leg-a", "leg-b"], "point": [0.0, -0.85, 0.5]}));
    let s2 = Scene::read(&m, &g2, &c).unwrap();
    let l = least_squares(&s2, &comp, 0).unwrap();
    let miss = |off: &[DVec2], k: &Connection| {
        (off[k.i] + s2.proj(k.i, k.point)) - (off[k.j] + s2.proj(k.j, k.point))
    };
    let total = |off: &[DVec2]| {
        s2.connections
            .iter()
            .map(|k| miss(off, k).length_squared())
            .sum::<f64>()
    };
    let mut adj2 = vec![Vec::new(); n];
    for (e, k) in s2.connections.iter().enumerate() {
        adj2[k.i].push((k.j, e));
        adj2[k.j].push((k.i, e));
    }
    let (t, _) = traverse(&s2, &comp, 0, &adj2);
    // the traversal leaves the whole miss on the closing edge; least squares does better
    assert!(total(&l) < total(&t) - 1e-6, "{} vs {}", total(&l), total(&t));
    // and is a minimum: any small change of one offset makes it worse
    for p in 1..5 {
        for d in [DVec2::X, DVec2::Y, -DVec2::X, -DVec2::Y] {
            let mut o = l.clone();
            o[p] += d * 1e-3;
            assert!(total(&o) > total(&l));
        }
    }
    // the node runs on it and reports the misses
    let out = run_layout(&m, &g2, &c, &[]).unwrap();
    let miss: f64 = layout_of(&out)["connections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["miss_mm"].as_f64().unwrap())
        .sum();
    assert!(miss > 0.0);
}

/// A cabinet seen from the front with a drawer seen from above (as the part camera's
/// larger-face rule drew the furniture meshes' drawers), connected at the drawer's front.
fn drawer_on_cabinet() -> (Mesh, Json, Json) {
    let m = boxes(&[
        ("cabinet", [0.0, 0.0, 0.0], [4.0, 1.0, 4.0]),
        ("drawer", [1.0, -0.5, 0.5], [3.0, 0.5, 1.5]),
    ]);
    let names = ["cabinet", "drawer"];
    let centers = [[2.0, 0.5, 2.0], [2.0, 0.0, 1.0]];
    let g = graph(&names, &centers, &[(0, 1, [2.0, 0.0, 1.0])]);
    let front = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let above = ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0]);
    let c = cameras(&names, &centers, &[front, above]);
    (m, g, c)
}

/// [`drawer_on_cabinet`] laid out: the drawer's layer lands on the cabinet's. Returns the
/// overlap of their bounds as a share of the drawer's.
fn drawer_overlap(extra: &[(&str, ParamValue)]) -> f64 {
    let (m, g, c) = drawer_on_cabinet();
    let out = run_layout(&m, &g, &c, extra).unwrap();
    let l = layout_of(&out);
    let a = floats(&part_named(l, "cabinet")["bounds_mm"]);
    let b = floats(&part_named(l, "drawer")["bounds_mm"]);
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    w * h / ((b[2] - b[0]) * (b[3] - b[1]))
}

#[test]
fn a_part_drawn_across_its_parent_moves_off_it_unless_kept() {
    let kept = drawer_overlap(&[("overlap", ParamValue::Choice("keep".into()))]);
    assert!(
        kept > 0.9,
        "the thesis' placement: the drawer lies on the cabinet ({kept})"
    );
    let separate = ("overlap", ParamValue::Choice("separate".into()));
    let moved = drawer_overlap(std::slice::from_ref(&separate));
    // boxes are their own silhouettes: at most the limit (0.3) and a grid cell's worth
    assert!(moved <= 0.32, "the drawer still lies {moved} on the cabinet");
    assert!(moved > 0.2, "moved farther than needed: {moved}");
    let looser = drawer_overlap(&[separate, ("overlap_limit", ParamValue::Float(0.6))]);
    assert!(looser > moved + 0.2 && looser <= 0.62, "{looser} against {moved}");
}

/// A low frame and a cushion on it, both seen from the front (the master's view): the
/// cushion covers the frame's front, yet its box reaches farther back than the frame's.
fn cushion_on_frame(extra: &[(&str, ParamValue)]) -> (Vec<String>, f64, f64) {
    let m = boxes(&[
        ("frame", [0.0, 0.0, 0.0], [4.0, 1.0, 1.0]),
        ("cushion", [0.5, -0.5, 0.5], [3.5, 1.5, 2.0]),
    ]);
    let names = ["frame", "cushion"];
    let centers = [[2.0, 0.5, 0.5], [2.0, 0.5, 1.25]];
    let g = graph(&names, &centers, &[(0, 1, [2.0, 0.5, 0.75])]);
    let front = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let c = cameras(&names, &centers, &[front, front]);
    let out = run_layout(&m, &g, &c, extra).unwrap();
    let l = layout_of(&out);
    let order = strs(&l["order"]).into_iter().map(String::from).collect();
    let a = floats(&part_named(l, "frame")["bounds_mm"]);
    let b = floats(&part_named(l, "cushion")["bounds_mm"]);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let miss = l["connections"][0]["miss_mm"].as_f64().unwrap();
    (order, h / (a[3] - a[1]), miss)
}

#[test]
fn parts_seen_alike_overlap_as_in_the_object_the_front_one_painted_last() {
    // the thesis: farthest box vertex first, so the cushion goes under the frame
    let (order, _, _) = cushion_on_frame(&[("overlap", ParamValue::Choice("keep".into()))]);
    assert_eq!(order, ["cushion", "frame"]);
    // by default the cushion, in front where the two cover the same place, is painted
    // after the frame, and neither moves: they overlap as the object shows them
    let (order, overlap, miss) = cushion_on_frame(&[]);
    assert_eq!(order, ["frame", "cushion"]);
    assert!(
        overlap > 0.4,
        "the cushion still covers half the frame's height: {overlap}"
    );
    assert!(miss < 1e-6, "the connection still meets: {miss} mm");
    // a listed order is the user's
    let listed = ParamValue::Names(vec!["cushion".into(), "frame".into()]);
    let (order, _, _) = cushion_on_frame(&[("order", listed)]);
    assert_eq!(order, ["cushion", "frame"]);
}

#[test]
fn components_and_explode() {
    let (m, mut g, c) = table();
    // cut leg-d loose: it keeps its master-view place
    g["edges"].as_array_mut().unwrap().pop();
    let out = run_layout(&m, &g, &c, &[]).unwrap();
    let l = layout_of(&out);
    assert_eq!(l["components"].as_array().unwrap().len(), 2);
    let d = on_sheet(l, &c, "leg-d", [1.85, 0.85, 1.0]);
    let a = on_sheet(l, &c, "leg-a", [-1.85, -0.85, 1.0]);
    assert!(d[0] > a[0], "leg-d right of leg-a as the master sees them");
    let side = run_layout(
        &m,
        &g,
        &c,
        &[("components", ParamValue::Choice("side-by-side".into()))],
    )
    .unwrap();
    let ls = layout_of(&side);
    let top = ls["parts"][0]["bounds_mm"].as_array().unwrap()[2]
        .as_f64()
        .unwrap();
    let leg = ls["parts"][4]["bounds_mm"].as_array().unwrap()[0]
        .as_f64()
        .unwrap();
    assert!(leg > top, "side by side: leg-d right of the table");
    // explode: connected points come apart, by about the share asked
    let (m, g, c) = table();
    let out = run_layout(&m, &g, &c, &[("explode", ParamValue::Float(0.1))]).unwrap();
    let l = layout_of(&out);
    for k in l["connections"].as_array().unwrap() {
        assert!(k["miss_mm"].as_f64().unwrap() > 5.0, "{k}");
    }
}

#[test]
fn explode_parts_moves_only_the_parts_named() {
    let (m, g, c) = table();
    // (parts kept where their connections put them, so only the explosion moves them)
    let miss = |over: &[(&str, ParamValue)]| -> BTreeMap<String, f64> {
        let mut over = over.to_vec();
        over.push(("overlap", ParamValue::Choice("keep".into())));
        let out = run_layout(&m, &g, &c, &over).unwrap();
        layout_of(&out)["connections"]
            .as_array()
            .unwrap()
            .iter()
            .map(|k| (strs(&k["parts"])[1].to_string(), k["miss_mm"].as_f64().unwrap()))
            .collect()
    };
    let names = |n: &[&str]| ParamValue::Names(n.iter().map(|s| s.to_string()).collect());
    // one leg: it alone comes off the top, by the default share when explode is 0
    let one = miss(&[("explode_parts", names(&["leg-b"]))]);
    assert!(one["leg-b"] > 5.0, "{one:?}");
    for leg in ["leg-a", "leg-c", "leg-d"] {
        assert!(one[leg] < 1e-6, "{leg}: {one:?}");
    }
    // a farther share moves it farther
    let far = miss(&[
        ("explode_parts", names(&["leg-b"])),
        ("explode", ParamValue::Float(0.4)),
    ]);
    assert!(far["leg-b"] > 1.5 * one["leg-b"], "{far:?} {one:?}");
    // the top has no parent: naming it pushes every leg off it
    let top = miss(&[("explode_parts", names(&["top"]))]);
    assert!(top.values().all(|&d| d > 5.0), "{top:?}");
    let e = run_layout(&m, &g, &c, &[("explode_parts", names(&["seat"]))]).unwrap_err();
    assert!(e.message.contains("\"seat\""), "{}", e.message);
}

#[test]
fn clear_errors() {
    let (m, g, c) = table();
    let mut c2 = c.clone();
    c2["parts"].as_array_mut().unwrap().remove(2);
    let e = run_layout(&m, &g, &c2, &[]).unwrap_err();
    assert!(e.message.contains("\"leg-b\" has no camera"), "{}", e.message);
    let e = run_layout(&m, &json!({}), &c, &[]).unwrap_err();
    assert!(e.message.contains("graph"), "{}", e.message);
}

/// With `overlap = "join"` (the default) the drawer, which its own camera sees from above
/// across the cabinet's front, is drawn in the cabinet's view at its joint: on the
/// cabinet's front, where the object has it, its connection met exactly.
#[test]
fn a_part_across_its_parent_is_drawn_in_the_parents_view_at_its_joint() {
    let (m, g, c) = drawer_on_cabinet();
    let out = run_layout(&m, &g, &c, &[]).unwrap();
    let l = layout_of(&out);
    let drawer = part_named(l, "drawer");
    let view = View::from_json(&drawer["view"]).unwrap();
    assert!(
        view.direction.dot(DVec3::Y) > 0.99,
        "drawn from the front: {:?}",
        view.direction
    );
    assert!(
        drawer["placed"].as_str().unwrap().contains("\"cabinet\"'s view"),
        "{drawer}"
    );
    assert_eq!(drawer["parent"], "cabinet");
    let conn = &l["connections"][0];
    assert!(conn["miss_mm"].as_f64().unwrap() < 1e-6, "{conn}");
    assert_eq!(conn["tree"], true);
    // its corners on the sheet are where the cabinet's view puts them: inside the cabinet
    let (a, b) = (
        floats(&part_named(l, "cabinet")["bounds_mm"]),
        floats(&drawer["bounds_mm"]),
    );
    assert!(b[0] >= a[0] - 1e-6 && b[2] <= a[2] + 1e-6 && b[1] >= a[1] - 1e-6 && b[3] <= a[3] + 1e-6);
    // the thesis' placement keeps its own view, seen from above
    let kept = run_layout(&m, &g, &c, &[("overlap", ParamValue::Choice("keep".into()))]).unwrap();
    let v = View::from_json(&part_named(layout_of(&kept), "drawer")["view"]).unwrap();
    assert!(v.direction.dot(DVec3::Z) < -0.99);
}

/// A prism standing on the plane z = z0..z1 over the triangle (0, 0), a, b.
fn wedge(list: &mut Mesh, part: u32, a: [f64; 2], b: [f64; 2], z: [f64; 2]) {
    let base = list.vertices.len() as u32;
    for h in z {
        for q in [[0.0, 0.0], a, b] {
            list.vertices.push([q[0] as f32, q[1] as f32, h as f32]);
        }
    }
    let (v0, v1, v2, v3, v4, v5) = (base, base + 1, base + 2, base + 3, base + 4, base + 5);
    for t in [
        [v0, v2, v1],
        [v3, v4, v5],
        [v0, v1, v4],
        [v0, v4, v3],
        [v1, v2, v5],
        [v1, v5, v4],
        [v2, v0, v3],
        [v2, v3, v5],
    ] {
        list.triangles.push(t);
        list.triangle_parts.push(part);
    }
}

/// Six like slices of a cake on a plate, each seen by its own camera from outside (its own
/// turn, as a repeat's camera is), each connected to the plate: joined, they are drawn in
/// the plate's view from above and keep their ring, each slice's centre at the same distance
/// from the plate's and 60 degrees from the next.
#[test]
fn six_slices_in_a_ring_keep_their_ring() {
    let mut m = boxes(&[("plate", [-1.2, -1.2, -0.1], [1.2, 1.2, 0.0])]);
    let mut names = vec!["plate".to_string()];
    let mut centers = vec![[0.0, 0.0, -0.05]];
    let mut dirs = vec![([0.0, 0.0, -1.0], [0.0, 1.0, 0.0])];
    let mut edges = Vec::new();
    for k in 0..6 {
        let (a0, a1) = (
            (k as f64 * 60.0).to_radians(),
            ((k + 1) as f64 * 60.0).to_radians(),
        );
        let mid = 0.5 * (a0 + a1);
        wedge(
            &mut m,
            k + 1,
            [a0.cos(), a0.sin()],
            [a1.cos(), a1.sin()],
            [0.0, 0.4],
        );
        names.push(format!("slice-{}", k + 1));
        let c = [0.6 * mid.cos(), 0.6 * mid.sin(), 0.2];
        centers.push(c);
        dirs.push(([-mid.cos(), -mid.sin(), 0.0], [0.0, 0.0, 1.0]));
        edges.push((0, k as usize + 1, [c[0], c[1], 0.0]));
    }
    m.part_names = names.clone();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let g = graph(&names, &centers, &edges);
    let c = cameras(&names, &centers, &dirs);
    let out = run_layout(&m, &g, &c, &[]).unwrap();
    let l = layout_of(&out);
    let hub = on_sheet(l, &c, "plate", [0.0, 0.0, 0.0]);
    let mut angles = Vec::new();
    for (k, name) in names.iter().enumerate().skip(1) {
        let at = on_sheet(l, &c, name, centers[k]);
        let (dx, dy) = (at[0] - hub[0], at[1] - hub[1]);
        let r = (dx * dx + dy * dy).sqrt();
        let want = 0.6 * l["scale"].as_f64().unwrap();
        assert!(
            (r - want).abs() < 0.05 * want,
            "{name} at {r} mm from the middle, not {want}"
        );
        angles.push(dy.atan2(dx).to_degrees());
    }
    for k in 0..6 {
        let step = (angles[(k + 1) % 6] - angles[k]).rem_euclid(360.0);
        assert!(
            (step - 60.0).abs() < 1.0 || (step - 300.0).abs() < 1.0,
            "{angles:?}"
        );
    }
    for conn in l["connections"].as_array().unwrap() {
        assert!(conn["miss_mm"].as_f64().unwrap() < 1e-6, "{conn}");
    }
}

/// A cycle (three parts each connected to the other two, seen from different sides): the
/// tree's two connections meet exactly, the third reports what is left as the cycle's
/// residual.
#[test]
fn a_cycle_meets_along_its_tree_and_reports_the_rest() {
    let (m, g, c) = table();
    // close a cycle between two legs through a stretcher point they do not share in view
    let mut g = g;
    let names: Vec<String> = g["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect();
    let (a, b) = (names[1].clone(), names[2].clone());
    g["edges"]
        .as_array_mut()
        .unwrap()
        .push(json!({"parts": [a, b], "point": [0.0, -0.85, 1.0]}));
    let out = run_layout(&m, &g, &c, &[]).unwrap();
    let l = layout_of(&out);
    let conns = l["connections"].as_array().unwrap();
    let cycle: Vec<&Json> = conns.iter().filter(|c| c["closes_cycle"] == true).collect();
    assert_eq!(cycle.len(), 1, "{conns:?}");
    for conn in conns
        .iter()
        .filter(|c| c["tree"] == true && c.get("moved").is_none())
    {
        assert!(conn["miss_mm"].as_f64().unwrap() < 1e-6, "{conn}");
    }
}

/// A part inside its parent (a core in a closed box), which its own camera sees from above
/// across the box's front, and which the box's view hides: it is drawn in the box's view at
/// its joint, hidden as the object hides it, and the layout says it is inside, instead of
/// moving off to where nothing of the object is.
#[test]
fn a_part_inside_its_parent_is_drawn_where_the_object_hides_it() {
    let m = boxes(&[
        ("box", [0.0, 0.0, 0.0], [4.0, 1.0, 4.0]),
        ("core", [1.0, 0.2, 1.0], [3.0, 0.8, 3.0]),
    ]);
    let names = ["box", "core"];
    let centers = [[2.0, 0.5, 2.0], [2.0, 0.5, 2.0]];
    let g = graph(&names, &centers, &[(0, 1, [2.0, 0.2, 2.0])]);
    let front = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let above = ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0]);
    let c = cameras(&names, &centers, &[front, above]);
    let out = run_layout(&m, &g, &c, &[]).unwrap();
    let l = layout_of(&out);
    let core = part_named(l, "core");
    assert!(
        core["placed"].as_str().unwrap().contains("inside \"box\"'s box"),
        "{core}"
    );
    assert!(core.get("moved_mm").is_none(), "{core}");
    let view = View::from_json(&core["view"]).unwrap();
    assert!(
        view.direction.dot(DVec3::Y) > 0.99,
        "in the box's view: {:?}",
        view.direction
    );
    assert!(l["connections"][0]["miss_mm"].as_f64().unwrap() < 1e-6);
}

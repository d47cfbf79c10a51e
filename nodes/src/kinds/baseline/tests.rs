//! Tests of `baseline`: the BANA-style single view, its textures by part, and its legend.

use super::*;
use crate::kinds::layout::tests::boxes;
use std::sync::Arc;

fn chair() -> Mesh {
    boxes(&[
        ("seat", [-0.25, -0.25, 0.45], [0.25, 0.25, 0.5]),
        ("back", [-0.25, 0.2, 0.5], [0.25, 0.25, 1.0]),
        ("leg-fl", [-0.25, -0.25, 0.0], [-0.2, -0.2, 0.45]),
        ("leg-fr", [0.2, -0.25, 0.0], [0.25, -0.2, 0.45]),
        ("leg-bl", [-0.22, 0.2, 0.0], [-0.15, 0.25, 0.45]),
        ("leg-br", [0.15, 0.2, 0.0], [0.22, 0.25, 0.45]),
        ("inside", [-0.1, -0.1, 0.46], [0.1, 0.1, 0.49]),
    ])
}

fn cameras() -> Json {
    json!({"master": {"direction": [0.0, 1.0, 0.0], "up": [0.0, 0.0, 1.0], "center": [0.0, 0.0, 0.5]}})
}

fn params(extra: &[(&str, ParamValue)]) -> Params {
    let mut all = vec![("resolution", ParamValue::Float(4.0))];
    all.extend_from_slice(extra);
    KIND.params_with(&all)
}

fn baseline(mesh: Mesh, extra: &[(&str, ParamValue)]) -> Outputs {
    baseline_with(mesh, cameras(), None, extra).unwrap()
}

fn baseline_with(
    mesh: Mesh,
    cameras: Json,
    layout: Option<Json>,
    extra: &[(&str, ParamValue)],
) -> Result<Outputs, NodeError> {
    let mut m = BTreeMap::from([
        ("mesh", Arc::new(Value::Mesh(mesh))),
        ("cameras", Arc::new(Value::Data(cameras))),
    ]);
    if let Some(l) = layout {
        m.insert("layout", Arc::new(Value::Data(l)));
    }
    (KIND.run)(&Inputs::new(m), &params(extra), &Context::default())
}

/// An oblique master camera, a little more along y than along x, looking slightly down.
fn oblique() -> Json {
    json!({"master": {"direction": [0.55, 0.8, -0.2], "up": [0.0, 0.0, 1.0], "center": [0.0, 0.0, 0.5]}})
}

fn sheet_of(o: &Outputs) -> &Array2<bool> {
    match o.get("sheet") {
        Some(Value::Mask(m)) => m,
        _ => panic!("no sheet"),
    }
}

/// (row0, col0, row1, col1), inclusive, of a mask's true pixels.
fn extent(m: &Array2<bool>) -> (usize, usize, usize, usize) {
    let mut e = (usize::MAX, usize::MAX, 0, 0);
    for ((r, c), &b) in m.indexed_iter() {
        if b {
            e = (e.0.min(r), e.1.min(c), e.2.max(r), e.3.max(c));
        }
    }
    e
}

fn texture_of<'a>(lg: &'a Json, part: &str) -> Option<&'a str> {
    lg["parts"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == json!(part))
        .and_then(|p| p["texture"].as_str())
}

fn layers(o: &Outputs) -> &[Layer] {
    match o.get("layers") {
        Some(Value::Layers(l)) => l,
        _ => panic!("no layers"),
    }
}

fn legend(o: &Outputs) -> &Json {
    match o.get("legend") {
        Some(Value::Data(d)) => d,
        _ => panic!("no legend"),
    }
}

/// tactile-check's report on a sheet and its layers, at the braille paper's print size.
fn tactile_check(sheet: Option<Array2<bool>>, layers: Vec<Layer>, width_mm: f64, height_mm: f64) -> Json {
    let mut m = BTreeMap::new();
    if let Some(s) = sheet {
        m.insert("sheet", Arc::new(Value::Mask(s)));
    }
    m.insert("layers", Arc::new(Value::Layers(layers)));
    let tc = &crate::kinds::tactile_check::KIND;
    let p = Params::new(tc.default_params());
    let ctx = Context {
        print: Some(PrintSize {
            width_mm: Some(width_mm),
            height_mm: Some(height_mm),
        }),
        ..Context::default()
    };
    match (tc.run)(&Inputs::new(m), &p, &ctx).unwrap().remove("report") {
        Some(Value::Data(d)) => d,
        _ => panic!("no report"),
    }
}

#[test]
fn the_five_textures_measure_as_specified_and_differ_pairwise() {
    // each texture over a 40 x 40 mm square at 10 px/mm, measured by tactile-check
    let s = 10.0;
    let pattern = Pattern {
        pitch: 30.0,
        line: 5.0,
        dot: 10.0,
    };
    let mut signatures = Vec::new();
    for (t, &name) in TEXTURES.iter().enumerate() {
        let mask = Array2::from_shape_fn((400, 400), |(r, c)| {
            (20..380).contains(&r) && (20..380).contains(&c) && pattern.covers(t, c as i64, r as i64)
        });
        let l = Layer {
            name: name.into(),
            mask,
            meta: json!({"part": "p", "role": "texture"}),
        };
        let r = tactile_check(None, vec![l], 400.0 / s, 400.0 / s);
        let m = &r["texture_spacing"]["layers"][0];
        // the paper between lines (or dots about 1 mm across) 3 mm apart
        let spacing = m["median_mm"].as_f64().unwrap();
        assert!(
            (spacing - 2.5).abs() <= 0.1 + 1e-9 || (name == "dots" && (spacing - 2.0).abs() <= 0.1),
            "{}: {m}",
            name
        );
        assert_eq!(m["pass"], json!(true), "{}: {m}", name);
        let mut o: Vec<i64> = m["orientations_deg"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap() as i64)
            .collect();
        o.sort();
        let want: Vec<i64> = orientations(t).iter().map(|&v| v as i64).collect();
        assert_eq!(o, want, "{}: {m}", name);
        let dots = m["dots"].as_u64().unwrap() > m["lines"].as_u64().unwrap();
        assert_eq!(dots, name == "dots", "{m}");
        if !dots {
            assert!(
                (m["line_width_mm"].as_f64().unwrap() - 0.5).abs() <= 0.1 + 1e-9,
                "{m}"
            );
        }
        // (thin-line checks on the clipped pattern belong to a whole sheet, where the
        // outline takes in the clipped ends: see the next test)
        signatures.push((o, dots));
    }
    for i in 0..signatures.len() {
        for j in i + 1..signatures.len() {
            assert_ne!(
                signatures[i], signatures[j],
                "{} and {} feel alike",
                TEXTURES[i], TEXTURES[j]
            );
        }
    }
}

/// The pieces of line textures shorter than the 3 mm gap, each layer taken alone as the
/// laser export sees it (what the clip leaves of a line's end at a slant).
fn short_line_pieces(out: &Outputs) -> Vec<String> {
    let paper = &legend(out)["paper"];
    let Some(Value::Mask(sheet)) = out.get("sheet") else {
        panic!()
    };
    let px_per_mm = sheet.dim().1 as f64 / paper["width_mm"].as_f64().unwrap();
    let mut short = Vec::new();
    for l in layers(out)
        .iter()
        .filter(|l| l.meta["role"] == "texture" && l.meta["texture"] != "dots")
    {
        let (labels, n) = crate::raster::components(&l.mask);
        let mut bbox = vec![[usize::MAX, usize::MAX, 0, 0]; n as usize];
        for ((y, x), &k) in labels.indexed_iter() {
            if k != crate::raster::NO_PIXEL {
                let b = &mut bbox[k as usize];
                *b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
            }
        }
        for b in bbox {
            let long = ((b[2] - b[0]).max(b[3] - b[1]) + 1) as f64 / px_per_mm;
            if long < 3.0 {
                short.push(format!("{}: a piece {long:.2} mm long at {b:?}", l.name));
            }
        }
    }
    short
}

#[test]
fn line_textures_leave_no_piece_shorter_than_the_gap() {
    for groups in ["per-part", "semantic"] {
        let out = baseline(chair(), &[("texture_groups", ParamValue::Choice(groups.into()))]);
        assert_eq!(short_line_pieces(&out), Vec::<String>::new(), "{groups}");
    }
}

#[test]
fn visible_parts_are_outlined_textured_and_kept_apart() {
    let out = baseline(
        chair(),
        &[("texture_groups", ParamValue::Choice("per-part".into()))],
    );
    let lg = legend(&out);
    let ls = layers(&out);
    let Some(Value::Mask(sheet)) = out.get("sheet") else {
        panic!()
    };
    let paper = &lg["paper"];
    assert_eq!(sheet.dim(), (1168, 1118));
    // independently: the parts the z-buffer shows in the master view
    let mesh = chair();
    let all: Vec<u32> = (0..mesh.triangles.len() as u32).collect();
    let view = View::from_json(&cameras()["master"]).unwrap();
    let frame = Frame::fit(ortho::bounds(&mesh, &all, &view), 400, 2);
    let ids = ortho::rasterize(&mesh, &all, &view, &frame).part_ids(&mesh);
    for (j, name) in mesh.part_names.iter().enumerate() {
        let seen = ids.iter().any(|&i| i == j as u32);
        let outline = ls.iter().find(|l| l.name == format!("{name} outline"));
        assert_eq!(seen, name != "inside", "{name}");
        assert_eq!(
            outline.is_some_and(|l| l.mask.iter().any(|&b| b)),
            seen,
            "{name}: {lg}"
        );
        let p = &lg["parts"][j];
        assert_eq!(p["drawn"], json!(seen), "{p}");
    }
    assert_eq!(lg["parts"][6]["note"], json!("hidden in every view"));
    // six drawn parts: the five textures once each, the sixth reuses one
    let textures: Vec<&str> = lg["parts"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|p| p["texture"].as_str())
        .collect();
    assert_eq!(textures.len(), 6, "{lg}");
    let distinct: BTreeSet<&str> = textures.iter().copied().collect();
    assert_eq!(distinct.len(), 5);
    // the largest part (the back) gets the first texture
    assert_eq!(lg["parts"][1]["texture"], json!("horizontal"), "{lg}");
    // the rules hold on the result, measured by tactile-check
    let r = tactile_check(
        Some(sheet.clone()),
        ls.to_vec(),
        paper["width_mm"].as_f64().unwrap(),
        paper["height_mm"].as_f64().unwrap(),
    );
    let tol = r["tolerance_mm"].as_f64().unwrap();
    let g = &r["min_gap"];
    assert_eq!(g["pass"], json!(true), "{g}");
    assert!(g["measured_mm"].as_f64().unwrap() >= 3.0 - tol, "{g}");
    assert_eq!(g["element_count"], json!(6));
    let l = &r["min_line"];
    assert_eq!(l["pass"], json!(true), "{l}");
    assert!(l["measured_mm"].as_f64().unwrap() >= 0.5 - tol, "{l}");
    let t = &r["texture_spacing"];
    assert_eq!(t["pass"], json!(true), "{t}");
    assert_eq!(r["pass"], json!(true));
    assert_eq!(short_line_pieces(&out), Vec::<String>::new());
}

#[test]
fn options_views_untextured_and_determinism() {
    let a = baseline(chair(), &[]);
    let b = baseline(chair(), &[]);
    assert_eq!(a, b);
    // outlines only
    let none = baseline(chair(), &[("texture", ParamValue::Choice("none".into()))]);
    assert!(layers(&none).iter().all(|l| l.meta["role"] == json!("outline")));
    assert_eq!(layers(&none).len(), 6);
    // past five parts, left empty
    let empty = baseline(
        chair(),
        &[
            ("extra_parts", ParamValue::Choice("empty".into())),
            ("texture_groups", ParamValue::Choice("per-part".into())),
        ],
    );
    let n = legend(&empty)["parts"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| !p["texture"].is_null())
        .count();
    assert_eq!(n, 5);
    // the master and the master turned, side by side, apart by the view gap, both inside
    // the margins
    let two = baseline(
        chair(),
        &[
            ("views", ParamValue::Int(2)),
            ("view", ParamValue::Choice("master".into())),
            ("arrangement", ParamValue::Choice("side-by-side".into())),
        ],
    );
    let v = &legend(&two)["views"];
    assert_eq!(v.as_array().unwrap().len(), 2);
    let (b0, b1) = (&v[0]["bounds_mm"], &v[1]["bounds_mm"]);
    let x = |b: &Json, i: usize| b[i].as_f64().unwrap();
    assert!(x(b1, 0) - x(b0, 2) >= 15.0 - 1e-6, "{v}");
    assert!(x(b0, 0) >= 12.7 - 1e-6 && x(b1, 2) <= 279.4 - 12.7 + 1e-6, "{v}");
    // a part in both views keeps one texture: its texture layer has pixels in both halves
    let mid = ((x(b0, 2) + x(b1, 0)) / 2.0 * 4.0) as usize;
    let back = layers(&two).iter().find(|l| l.name == "back texture").unwrap();
    let left = back.mask.indexed_iter().any(|((_, c), &m)| m && c < mid);
    let right = back.mask.indexed_iter().any(|((_, c), &m)| m && c > mid);
    assert!(left && right);
    // a camera without a master is an error that says so
    let inputs = Inputs::new(BTreeMap::from([
        ("mesh", Arc::new(Value::Mesh(chair()))),
        ("cameras", Arc::new(Value::Data(json!({"parts": []})))),
    ]));
    let e = (KIND.run)(&inputs, &params(&[]), &Context::default()).unwrap_err();
    assert!(e.message.contains("master"), "{e}");
}

#[test]
fn name_stems_drop_numbers_letters_and_sides() {
    for (name, stem) in [
        ("leg_1", Some("leg")),
        ("leg.001", Some("leg")),
        ("Leg2", Some("leg")),
        ("leg-a", Some("leg")),
        ("leg-fl", Some("leg")),
        ("LegFrontLeft", Some("leg")),
        ("back_right_leg", Some("leg")),
        ("arm.L", Some("arm")),
        ("lower-arm", Some("arm")),
        ("yoke-right", Some("yoke")),
        ("ShortCloset_LeftDoor", Some("short closet door")),
        ("ShortCloset", Some("short closet")),
        ("Desk_Drawer3", Some("desk drawer")),
        ("Pillow2", Some("pillow")),
        ("HTTPServer", Some("http server")),
        ("back", Some("back")),
        ("top", Some("top")),
        ("seat", Some("seat")),
        ("Cube.001", None),
        ("Object_12", None),
        ("42", None),
    ] {
        assert_eq!(name_stem(name).as_deref(), stem, "{name}");
    }
}

#[test]
fn four_legs_feel_alike() {
    // by name: the chair's legs are leg-fl, leg-fr, leg-bl, leg-br
    let out = baseline(chair(), &[]);
    let lg = legend(&out);
    let legs: BTreeSet<Option<&str>> = ["leg-fl", "leg-fr", "leg-bl", "leg-br"]
        .iter()
        .filter(|n| {
            lg["parts"]
                .as_array()
                .unwrap()
                .iter()
                .any(|p| p["name"] == json!(n) && p["drawn"] == json!(true))
        })
        .map(|n| texture_of(lg, n))
        .collect();
    assert_eq!(legs.len(), 1, "{lg}");
    let leg = *legs.iter().next().unwrap();
    assert!(leg.is_some(), "{lg}");
    // ... and no other group has it: seat, back and legs are three textures
    assert_ne!(texture_of(lg, "seat"), leg);
    assert_ne!(texture_of(lg, "back"), leg);
    assert_ne!(texture_of(lg, "seat"), texture_of(lg, "back"));
    // every texture layer of a leg is that texture
    for l in layers(&out) {
        if l.meta["role"] == json!("texture") && l.name.starts_with("leg") {
            assert_eq!(l.meta["texture"].as_str(), leg, "{}", l.name);
        }
    }
    // by repeats: legs with unrelated names, found alike by the cameras node
    let mut m = chair();
    let names = ["seat", "back", "post", "pillar", "strut", "prop", "inside"];
    m.part_names = names.iter().map(|s| s.to_string()).collect();
    let mut cams = cameras();
    cams["parts"] = json!(names
        .iter()
        .map(|n| {
            let of = if ["pillar", "strut"].contains(n) {
                json!("post")
            } else {
                Json::Null
            };
            let mirror = if *n == "prop" { json!("post") } else { Json::Null };
            json!({"name": n, "repeat_of": of, "mirror_of": mirror})
        })
        .collect::<Vec<_>>());
    let by_repeat = baseline_with(m.clone(), cams.clone(), None, &[]).unwrap();
    let lg = legend(&by_repeat);
    let t = texture_of(lg, "post");
    assert!(t.is_some());
    for n in ["pillar", "strut", "prop"] {
        if lg["parts"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p["name"] == json!(n) && p["drawn"] == json!(true))
        {
            assert_eq!(texture_of(lg, n), t, "{n}: {lg}");
        }
    }
    // the first version's per-part textures: the legs get different ones
    let per_part = baseline_with(
        m,
        cams,
        None,
        &[("texture_groups", ParamValue::Choice("per-part".into()))],
    )
    .unwrap();
    let lg = legend(&per_part);
    let drawn: BTreeSet<Option<&str>> = ["post", "pillar", "strut", "prop"]
        .iter()
        .filter(|n| {
            lg["parts"]
                .as_array()
                .unwrap()
                .iter()
                .any(|p| p["name"] == json!(n) && p["drawn"] == json!(true))
        })
        .map(|n| texture_of(lg, n))
        .collect();
    assert!(drawn.len() > 1, "{lg}");
}

/// Whether every pixel on the border of the mask's extent is set but for the corners
/// (rounded by a pixel where slivers are opened away): true of an upright rectangle's
/// outline, not of a slanted one's.
fn upright_rectangle(m: &Array2<bool>) -> bool {
    let (r0, c0, r1, c1) = extent(m);
    (c0 + 2..=c1 - 2).all(|c| m[[r0, c]] && m[[r1, c]]) && (r0 + 2..=r1 - 2).all(|r| m[[r, c0]] && m[[r, c1]])
}

#[test]
fn the_canonical_view_of_a_box_chair_is_axis_aligned() {
    let out = baseline_with(chair(), oblique(), None, &[]).unwrap();
    let lg = legend(&out);
    let v = &lg["views"][0];
    assert_eq!(lg["views"].as_array().unwrap().len(), 1);
    // the master looks mostly along +y: the front, eye at -y, z up
    assert_eq!(v["name"], json!("front (eye at -y)"), "{v}");
    assert_eq!(v["camera"]["direction"], json!([0.0, 1.0, 0.0]), "{v}");
    assert_eq!(v["camera"]["up"], json!([0.0, 0.0, 1.0]), "{v}");
    // the seat and the back, seen square on, are upright rectangles on the paper
    let seat = layers(&out).iter().find(|l| l.name == "seat outline").unwrap();
    let back = layers(&out).iter().find(|l| l.name == "back outline").unwrap();
    assert!(upright_rectangle(&seat.mask) && upright_rectangle(&back.mask));
    // from the master they are not
    let master = baseline_with(
        chair(),
        oblique(),
        None,
        &[("view", ParamValue::Choice("master".into()))],
    )
    .unwrap();
    let seat = layers(&master).iter().find(|l| l.name == "seat outline").unwrap();
    assert!(!upright_rectangle(&seat.mask));
    // a master nearer x gives the side view; pick = area gives the largest of front, side,
    // top: this chair's back makes the front (0.5 x 1.0) the largest
    let mut side = oblique();
    side["master"]["direction"] = json!([-0.9, 0.3, 0.0]);
    let o = baseline_with(chair(), side.clone(), None, &[]).unwrap();
    assert_eq!(legend(&o)["views"][0]["name"], json!("side (eye at +x)"));
    assert_eq!(
        legend(&o)["views"][0]["camera"]["direction"],
        json!([-1.0, 0.0, 0.0])
    );
    let o = baseline_with(
        chair(),
        side,
        None,
        &[("pick", ParamValue::Choice("area".into()))],
    )
    .unwrap();
    assert_eq!(legend(&o)["views"][0]["name"], json!("front (eye at -y)"));
    // a flat slab is largest from the top
    let slab = boxes(&[
        ("a", [-1.0, -1.0, 0.0], [0.0, 1.0, 0.1]),
        ("b", [0.0, -1.0, 0.0], [1.0, 1.0, 0.1]),
    ]);
    let o = baseline_with(
        slab,
        oblique(),
        None,
        &[("pick", ParamValue::Choice("area".into()))],
    )
    .unwrap();
    let v = &legend(&o)["views"][0];
    assert_eq!(v["name"], json!("top"));
    assert_eq!(v["camera"]["direction"], json!([0.0, 0.0, -1.0]), "{v}");
    assert_eq!(v["camera"]["up"], json!([0.0, 1.0, 0.0]), "{v}");
}

#[test]
fn two_views_are_a_front_and_a_top_apart() {
    let s = 4.0;
    for arrangement in ["side-by-side", "stacked", "auto"] {
        let out = baseline_with(
            chair(),
            oblique(),
            None,
            &[
                ("views", ParamValue::Int(2)),
                ("arrangement", ParamValue::Choice(arrangement.into())),
            ],
        )
        .unwrap();
        let lg = legend(&out);
        let v = lg["views"].as_array().unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[0]["name"], json!("front (eye at -y)"));
        assert_eq!(v[1]["name"], json!("top"));
        let b = |k: usize, i: usize| v[k]["bounds_mm"][i].as_f64().unwrap();
        if arrangement == "stacked" {
            // the top view above the front, their x extents lined up
            assert!(b(0, 1) - b(1, 3) >= 15.0 - 1e-6, "{arrangement}: {lg}");
            assert!((b(0, 0) - b(1, 0)).abs() < 1e-6 && (b(0, 2) - b(1, 2)).abs() < 1e-6);
        } else if arrangement == "side-by-side" {
            assert!(b(1, 0) - b(0, 2) >= 15.0 - 1e-6, "{arrangement}: {lg}");
        }
        // every raised pixel is in one of the views, and the two are 3 mm apart or more
        let sheet = sheet_of(&out);
        let inside = |k: usize, r: usize, c: usize| {
            let (x, y) = ((c as f64 + 0.5) / s, (r as f64 + 0.5) / s);
            x >= b(k, 0) - 0.5 && x <= b(k, 2) + 0.5 && y >= b(k, 1) - 0.5 && y <= b(k, 3) + 0.5
        };
        let mut halves = [sheet.clone(), sheet.clone()];
        for ((r, c), &m) in sheet.indexed_iter() {
            if m {
                let (a, bb) = (inside(0, r, c), inside(1, r, c));
                assert!(a != bb, "{arrangement}: pixel ({r}, {c}) in {a} {bb}");
                halves[0][[r, c]] = a;
                halves[1][[r, c]] = bb;
            }
        }
        let [h0, h1] = halves;
        assert!(h0.iter().any(|&m| m) && h1.iter().any(|&m| m));
        let d = Canvas::from_mask(s, h0)
            .min_distance(&Canvas::from_mask(s, h1))
            .unwrap();
        assert!(d / s >= 3.0, "{arrangement}: {} mm", d / s);
        // the braille paper is nearly square: the tall front and the square top draw larger
        // side by side
        if arrangement == "auto" {
            assert_eq!(lg["arrangement"], json!("side-by-side"), "{lg}");
        }
    }
}

#[test]
fn the_layout_scale_is_shared() {
    let (mesh, g, c) = crate::kinds::layout::tests::table();
    let layout = match crate::kinds::layout::tests::run_layout(&mesh, &g, &c, &[])
        .unwrap()
        .remove("layout")
    {
        Some(Value::Data(d)) => d,
        _ => panic!("no layout"),
    };
    let want = layout["scale"].as_f64().unwrap();
    let own = baseline_with(mesh.clone(), c.clone(), None, &[]).unwrap();
    let own_scale = legend(&own)["scale_mm_per_unit"].as_f64().unwrap();
    assert!(
        (own_scale - want).abs() > 0.1,
        "alone the baseline has a scale of its own: {own_scale} vs {want}"
    );
    let out = baseline_with(mesh, c.clone(), Some(layout), &[]).unwrap();
    let lg = legend(&out);
    assert_eq!(lg["scale_mm_per_unit"].as_f64().unwrap(), want);
    // measured: the table, 4 units wide in the front view, spans 4 x scale mm
    let (_, c0, _, c1) = extent(sheet_of(&out));
    let width_mm = (c1 - c0 + 1) as f64 / 4.0;
    assert!(
        (width_mm - 4.0 * want).abs() <= 0.5,
        "{width_mm} mm vs {}",
        4.0 * want
    );
    // a scale the views cannot fit at is an error naming the input
    let (mesh, _, _) = crate::kinds::layout::tests::table();
    let e = baseline_with(mesh, c, Some(json!({"scale": 1000.0})), &[]).unwrap_err();
    assert!(e.message.contains("layout") && e.message.contains("1000"), "{e}");
}

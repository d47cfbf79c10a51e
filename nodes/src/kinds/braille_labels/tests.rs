//! Tests of `braille-labels`: the UEB translation, cell dimensions and the key's placement.

use super::*;
use crate::raster::components;

/// An a4 sheet at `s` px/mm with a raised rectangle (sheet mm) and texture layers, each
/// (part, texture name, rectangle, horizontal lines?).
fn sheet(s: f64, drawing: [f64; 4], textures: &[(&str, Option<&str>, [f64; 4], bool)]) -> Inputs {
    let paper = Paper::named("a4", false, 12.7)
        .unwrap()
        .with_label_space(10.0, 26.0)
        .unwrap();
    let (w, h) = paper.pixels(s);
    let mut mask = Array2::from_elem((h, w), false);
    let rect = |m: &mut Array2<bool>, [x0, y0, x1, y1]: [f64; 4], f: &dyn Fn(usize, usize) -> bool| {
        for ((r, c), v) in m.indexed_iter_mut() {
            let (x, y) = ((c as f64 + 0.5) / s, (r as f64 + 0.5) / s);
            if x >= x0 && x < x1 && y >= y0 && y < y1 && f(r, c) {
                *v = true;
            }
        }
    };
    rect(&mut mask, drawing, &|_, _| true);
    let pitch = (2.5 * s).round() as usize;
    let line = (0.5 * s).round() as usize;
    let mut layers = Vec::new();
    for (part, tex, r, horizontal) in textures {
        let mut m = Array2::from_elem((h, w), false);
        rect(&mut m, *r, &|row, col| {
            if *horizontal {
                row % pitch < line
            } else {
                col % pitch < line
            }
        });
        mask.zip_mut_with(&m, |a, &b| *a |= b);
        let mut meta = json!({"part": part, "role": "texture"});
        if let Some(t) = tex {
            meta["texture"] = json!(t);
        }
        layers.push(Layer {
            name: format!("{part} texture"),
            mask: m,
            meta,
        });
    }
    let mut v = BTreeMap::new();
    v.insert("sheet", std::sync::Arc::new(Value::Mask(mask)));
    v.insert("layers", std::sync::Arc::new(Value::Layers(layers)));
    v.insert(
        "paper",
        std::sync::Arc::new(Value::Data(json!({"paper": paper.to_json()}))),
    );
    Inputs::new(v)
}

fn params(extra: &[(&str, ParamValue)]) -> Params {
    let mut all = vec![("title", ParamValue::Names(vec!["chair".into()]))];
    all.extend_from_slice(extra);
    KIND.params_with(&all)
}

fn outputs(o: &Outputs) -> (&Array2<bool>, &[Layer], &Json) {
    match (&o["sheet"], &o["layers"], &o["labels"]) {
        (Value::Mask(m), Value::Layers(l), Value::Data(d)) => (m, l, d),
        _ => panic!("wrong outputs"),
    }
}

/// Centroids (x, y in px) and widths (px) of the dots of a layer, in reading order.
fn dots(mask: &Array2<bool>) -> Vec<(f64, f64, usize)> {
    let (lab, n) = components(mask);
    let mut acc = vec![(0.0, 0.0, 0usize, usize::MAX, 0usize); n as usize];
    for ((r, c), &l) in lab.indexed_iter() {
        if l < n {
            let a = &mut acc[l as usize];
            a.0 += c as f64 + 0.5;
            a.1 += r as f64 + 0.5;
            a.2 += 1;
            a.3 = a.3.min(c);
            a.4 = a.4.max(c);
        }
    }
    let mut d: Vec<_> = acc
        .iter()
        .map(|a| (a.0 / a.2 as f64, a.1 / a.2 as f64, a.4 + 1 - a.3))
        .collect();
    d.sort_by_key(|a| (a.1.round() as i64, a.0.round() as i64));
    d
}

#[test]
fn cells_measured_on_the_raster_have_bana_dimensions() {
    for s in [4.0, 10.0] {
        let inputs = sheet(s, [60.0, 100.0, 150.0, 200.0], &[]);
        // grade 1 "abc" over "a": a = dot 1; b = dots 1 2; c = dots 1 4
        let p = params(&[
            ("title", ParamValue::Names(vec!["abc".into(), "a".into()])),
            ("grade", ParamValue::Int(1)),
        ]);
        let out = (KIND.run)(&inputs, &p, &Context::default()).unwrap();
        let (_, layers, labels) = outputs(&out);
        let title = layers.iter().find(|l| l.meta["part"] == "title").unwrap();
        let d = dots(&title.mask);
        assert_eq!(d.len(), 6, "{s} px/mm: {d:?}");
        // reading order: row 1: a1 b1 c1 c4; row 2: b2; line 2: a1
        let (a1, b1, c1, c4, b2, a1l2) = (d[0], d[1], d[2], d[3], d[4], d[5]);
        let near = |got_px: f64, want_mm: f64, what: &str| {
            assert!(
                (got_px - want_mm * s).abs() <= 1.0,
                "{s} px/mm: {what} {} mm, want {want_mm}",
                got_px / s
            );
        };
        for dot in &d {
            near(dot.2 as f64, 1.5, "dot diameter");
        }
        near(c4.0 - c1.0, 2.5, "dot spacing across");
        near(b2.1 - b1.1, 2.5, "dot spacing down");
        near(b1.0 - a1.0, 6.2, "cell spacing");
        near(c1.0 - b1.0, 6.2, "cell spacing");
        near(a1l2.1 - a1.1, 10.0, "line spacing");
        assert!((a1l2.0 - a1.0).abs() < 0.5);
        assert_eq!(labels["title"]["lines"], json!(["⠁⠃⠉", "⠁"]));
    }
}

#[test]
fn title_and_key_inside_the_margins_clear_of_the_drawing() {
    let s = 4.0;
    let inputs = sheet(
        s,
        [40.0, 60.0, 170.0, 230.0],
        &[
            ("seat", None, [50.0, 70.0, 100.0, 120.0], true),
            ("leg-1", Some("dots"), [110.0, 130.0, 160.0, 180.0], false),
            ("leg-2", Some("dots"), [50.0, 180.0, 100.0, 220.0], false),
        ],
    );
    let out = (KIND.run)(&inputs, &params(&[]), &Context::default()).unwrap();
    let (sheet_out, layers, labels) = outputs(&out);
    assert_eq!(labels["fits"], json!(true), "{labels}");
    let key: Vec<&str> = labels["key"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["label"].as_str().unwrap())
        .collect();
    assert_eq!(
        key,
        ["seat", "leg"],
        "parts sharing a texture share the key entry named by their stem"
    );
    assert_eq!(labels["key"][1]["parts"], json!(["leg-1", "leg-2"]));
    let Value::Mask(drawing) = inputs.get("sheet").unwrap() else {
        panic!()
    };
    let drawing = Canvas::from_mask(s, drawing.clone());
    let new: Vec<&Layer> = layers.iter().filter(|l| l.meta["role"] != "texture").collect();
    assert_eq!(new.len(), 1 + 2 * 2, "title, and a swatch and a label per entry");
    let (h, w) = sheet_out.dim();
    let m = 12.7 * s;
    for l in &new {
        let c = Canvas::from_mask(s, l.mask.clone());
        assert!(c.count() > 0, "{} is empty", l.name);
        // inside the margins
        for ((r, col), &v) in l.mask.indexed_iter() {
            if v {
                let (x, y) = (col as f64 + 0.5, r as f64 + 0.5);
                assert!(
                    x >= m && y >= m && x <= w as f64 - m && y <= h as f64 - m,
                    "{} at {x}, {y}",
                    l.name
                );
            }
        }
        // at least the gap of paper (centre distance - 1 px) from the drawing and each other
        let d = c.min_distance(&drawing).unwrap() - 1.0;
        assert!(d >= 3.0 * s, "{}: {} mm from the drawing", l.name, d / s);
        for o in &new {
            if o.name != l.name {
                let d = c.min_distance(&Canvas::from_mask(s, o.mask.clone())).unwrap() - 1.0;
                assert!(d >= 3.0 * s, "{} and {}: {} mm", l.name, o.name, d / s);
            }
        }
        // the output sheet holds it
        assert!(l.mask.iter().zip(sheet_out.iter()).all(|(&a, &b)| !a || b));
    }
    // the title is above the drawing, the key below
    let rows = |l: &Layer| crate::raster::true_bbox(&l.mask).map(|b| (b.0, b.1)).unwrap();
    let title = new.iter().find(|l| l.meta["part"] == "title").unwrap();
    assert!((rows(title).1 as f64) < 60.0 * s);
    for l in new.iter().filter(|l| l.meta["part"] != "title") {
        assert!(rows(l).0 as f64 > 230.0 * s, "{}", l.name);
    }
    // a swatch is the texture as drawn: the seat's horizontal lines 2.5 mm apart
    let sw = new.iter().find(|l| l.name == "key seat swatch").unwrap();
    let (r0, r1, c0, c1) = crate::raster::true_bbox(&sw.mask).unwrap();
    let mid = (c0 + c1) / 2;
    let starts: Vec<usize> = (r0..=r1)
        .filter(|&r| sw.mask[[r, mid]] && !sw.mask[[r - 1, mid]])
        .collect();
    assert!(starts.len() >= 3, "{starts:?}");
    assert!(starts.windows(2).all(|p| p[1] - p[0] == 10));
}

#[test]
fn what_does_not_fit_is_a_warning_or_an_error() {
    let s = 4.0;
    // the drawing fills the paper inside the margins
    let inputs = sheet(
        s,
        [12.7, 12.7, 197.3, 284.3],
        &[("seat", None, [20.0, 20.0, 100.0, 100.0], true)],
    );
    let out = (KIND.run)(&inputs, &params(&[]), &Context::default()).unwrap();
    let (_, layers, labels) = outputs(&out);
    assert_eq!(labels["fits"], json!(false));
    let warnings = labels["warnings"].to_string();
    assert!(
        warnings.contains("the title") && warnings.contains("\\\"seat\\\""),
        "{warnings}"
    );
    assert!(layers.iter().all(|l| l.meta["role"] == "texture"));
    let err = (KIND.run)(
        &inputs,
        &params(&[("on_overflow", ParamValue::Choice("error".into()))]),
        &Context::default(),
    )
    .unwrap_err();
    assert!(
        err.message.contains("on_overflow") && err.message.contains("title"),
        "{}",
        err.message
    );
}

#[test]
fn bad_inputs_are_named() {
    let inputs = sheet(4.0, [60.0, 100.0, 150.0, 200.0], &[]);
    let err = (KIND.run)(
        &inputs,
        &params(&[("title", ParamValue::Names(vec!["café".into()]))]),
        &Context::default(),
    )
    .unwrap_err();
    assert!(
        err.message.contains("\"title\"") && err.message.contains("'é'"),
        "{}",
        err.message
    );
    let mut v = BTreeMap::new();
    v.insert(
        "sheet",
        std::sync::Arc::new(Value::Mask(Array2::from_elem((10, 10), false))),
    );
    v.insert("layers", std::sync::Arc::new(Value::Layers(vec![])));
    v.insert(
        "paper",
        inputs.get("paper").cloned().map(std::sync::Arc::new).unwrap(),
    );
    let err = (KIND.run)(&Inputs::new(v), &params(&[]), &Context::default()).unwrap_err();
    assert!(err.message.contains("a4 paper"), "{}", err.message);
}

#[test]
fn wrapping_and_labels() {
    assert_eq!(
        wrap(&[1, 1, 0, 2, 0, 3, 3, 3], 4),
        vec![vec![1, 1, 0, 2], vec![3, 3, 3]]
    );
    assert_eq!(label_text("leg_front-left.001"), "leg front left 001");
    assert_eq!(
        group_label(&["earpiece-left".into(), "earpiece-right".into()]),
        "earpiece"
    );
    assert_eq!(group_label(&["seat".into(), "back".into()]), "seat, back");
    let s = |v: &[&str]| shortened(v.iter().map(|x| x.to_string()).collect());
    assert_eq!(
        s(&[
            "tea set 01 teapot 01",
            "tea set 01 teapot 01 lid",
            "tea set 01 cup small 01",
            "tea set 01 cup small 02"
        ]),
        ["teapot", "teapot lid", "cup small 01", "cup small 02"]
    );
    // the numbers stay where they tell two entries apart, a lone label keeps its words
    assert_eq!(
        s(&["cup 01", "cup 02", "plate 01"]),
        ["cup 01", "cup 02", "plate"]
    );
    assert_eq!(label_text("Desk_Drawer4"), "Desk Drawer 4");
    assert_eq!(
        group_label(&["Desk_Drawer1".into(), "Desk_Drawer2".into()]),
        "Desk Drawer"
    );
    assert_eq!(s(&["leg"]), ["leg"]);
    assert_eq!(s(&["Object 2", "Object 3"]), ["Object 2", "Object 3"]);
    assert_eq!(s(&["leg 2"]), ["leg"]);
    // a prefix that is a whole label stays
    assert_eq!(s(&["body", "body handle"]), ["body", "body handle"]);
}

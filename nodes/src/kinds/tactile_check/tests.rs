//! Tests of `tactile-check`: the BANA rules measured on drawn sheets and layers.

use super::*;
use std::sync::Arc;

/// px per mm of the test sheets.
const S: f64 = 10.0;

fn params(extra: &[(&str, ParamValue)]) -> Params {
    KIND.params_with(extra)
}

fn check(sheet: Option<Array2<bool>>, layers: Option<Vec<Layer>>) -> (Json, Image) {
    check_with(sheet, layers, &[])
}

fn check_with(
    sheet: Option<Array2<bool>>,
    layers: Option<Vec<Layer>>,
    extra: &[(&str, ParamValue)],
) -> (Json, Image) {
    let w = sheet
        .as_ref()
        .map(|s| s.dim().1)
        .or_else(|| layers.as_ref().map(|l| l[0].mask.dim().1))
        .unwrap();
    let ctx = Context {
        print: Some(PrintSize {
            width_mm: Some(w as f64 / S),
            height_mm: None,
        }),
        ..Context::default()
    };
    let mut m = BTreeMap::new();
    if let Some(s) = sheet {
        m.insert("sheet", Arc::new(Value::Mask(s)));
    }
    if let Some(l) = layers {
        m.insert("layers", Arc::new(Value::Layers(l)));
    }
    let out = (KIND.run)(&Inputs::new(m), &params(extra), &ctx).unwrap();
    let Some(Value::Data(r)) = out.get("report") else {
        panic!()
    };
    let Some(Value::Image(i)) = out.get("picture") else {
        panic!()
    };
    (r.clone(), i.clone())
}

fn layer(name: &str, part: &str, role: &str, mask: Array2<bool>) -> Layer {
    Layer {
        name: name.into(),
        mask,
        meta: json!({"part": part, "role": role}),
    }
}

fn f(j: &Json) -> f64 {
    j.as_f64().unwrap_or_else(|| panic!("not a number: {j}"))
}

fn red_pixels(i: &Image) -> usize {
    let (h, w) = (i.height(), i.width());
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (y, x)))
        .filter(|&(y, x)| i.rgb[[y, x, 0]] > 0.5 && i.rgb[[y, x, 1]] < 0.5)
        .count()
}

/// A horizontal bar `height` px high.
fn bar(h: usize, w: usize, y0: usize, height: usize, x0: usize, x1: usize) -> Array2<bool> {
    Array2::from_shape_fn((h, w), |(y, x)| y >= y0 && y < y0 + height && x >= x0 && x < x1)
}

#[test]
fn a_04_mm_line_fails_and_a_06_mm_line_passes() {
    // 30 x 10 mm at 10 px/mm, a 20 mm bar
    let (thin, _) = check(Some(bar(100, 300, 40, 4, 50, 250)), None);
    let l = &thin["min_line"];
    assert_eq!(l["pass"], json!(false), "{l}");
    assert!((f(&l["measured_mm"]) - 0.4).abs() < 1e-9, "{l}");
    assert_eq!(l["violations"], json!(1));
    let at = &l["worst"][0]["at_mm"];
    assert!(
        f(&at[0]) > 5.0 && f(&at[0]) < 25.0 && (f(&at[1]) - 4.2).abs() < 0.2,
        "{at}"
    );
    let (ok, pic) = check(Some(bar(100, 300, 40, 6, 50, 250)), None);
    let l = &ok["min_line"];
    assert_eq!(l["pass"], json!(true), "{l}");
    assert!((f(&l["measured_mm"]) - 0.6).abs() < 1e-9, "{l}");
    assert_eq!(red_pixels(&pic), 0);
    // odd and even widths alike, and the rounded-off ends of a 1 mm x 15 mm bar do not count
    for px in [1usize, 2, 3, 5, 7, 10] {
        let (r, _) = check(Some(bar(100, 300, 30, px, 50, 200)), None);
        assert!(
            (f(&r["min_line"]["measured_mm"]) - px as f64 / S).abs() < 1e-9,
            "{px} px: {r}"
        );
    }
}

#[test]
fn slanted_lines_and_rings_are_measured_within_a_pixel() {
    for (deg, width_mm) in [(30.0f64, 0.6), (45.0, 0.6), (60.0, 1.0), (12.0, 0.4)] {
        let (sn, cs) = deg.to_radians().sin_cos();
        let half = width_mm * S / 2.0;
        let m = Array2::from_shape_fn((200, 200), |(y, x)| {
            let (px, py) = (x as f64 - 100.0, y as f64 - 100.0);
            let across = -px * sn + py * cs;
            let along = px * cs + py * sn;
            across.abs() <= half && along.abs() <= 70.0
        });
        let (r, _) = check(Some(m), None);
        let got = f(&r["min_line"]["measured_mm"]);
        assert!(
            (got - width_mm).abs() <= 1.0 / S + 1e-9,
            "{deg} deg, {width_mm} mm: {got}"
        );
    }
    // a ring 0.8 mm wide
    let m = Array2::from_shape_fn((200, 200), |(y, x)| {
        let d = ((x as f64 - 99.5).powi(2) + (y as f64 - 99.5).powi(2)).sqrt();
        (60.0..68.0).contains(&d)
    });
    let (r, _) = check(Some(m), None);
    assert!(
        (f(&r["min_line"]["measured_mm"]) - 0.8).abs() <= 0.1 + 1e-9,
        "{r}"
    );
}

#[test]
fn corners_tips_and_areas_are_not_thin_lines() {
    // a filled square and a triangle with a 40 degree apex: areas with corners, no lines
    let m = Array2::from_shape_fn((200, 300), |(y, x)| {
        let square = (20..120).contains(&y) && (20..120).contains(&x);
        let (px, py) = (x as f64 - 220.0, y as f64 - 20.0);
        let tri = (0.0..=160.0).contains(&py) && px.abs() <= py * 20f64.to_radians().tan();
        square || tri
    });
    let (r, pic) = check(Some(m), None);
    assert_eq!(r["min_line"]["pass"], json!(true), "{}", r["min_line"]);
    assert_eq!(r["min_gap"]["pass"], json!(true), "{}", r["min_gap"]);
    assert_eq!(red_pixels(&pic), 0);
    // an L of 1 mm lines: its corner is as wide as the lines
    let l = Array2::from_shape_fn((200, 200), |(y, x)| {
        ((20..30).contains(&x) && (20..180).contains(&y))
            || ((170..180).contains(&y) && (20..180).contains(&x))
    });
    let (r, _) = check(Some(l), None);
    assert!(
        (f(&r["min_line"]["measured_mm"]) - 1.0).abs() < 1e-9,
        "{}",
        r["min_line"]
    );
}

#[test]
fn blobs_25_mm_apart_fail_the_3_mm_gap() {
    let blobs = |gap_px: usize| {
        Array2::from_shape_fn((100, 200), |(y, x)| {
            (20..70).contains(&y) && ((20..70).contains(&x) || (70 + gap_px..120 + gap_px).contains(&x))
        })
    };
    let (r, pic) = check(Some(blobs(25)), None);
    let g = &r["min_gap"];
    assert_eq!(g["pass"], json!(false), "{g}");
    assert!((f(&g["measured_mm"]) - 2.5).abs() < 1e-9, "{g}");
    assert_eq!(g["element_count"], json!(2));
    let at = &g["worst"][0]["at_mm"];
    assert!((f(&at[0]) - 8.25).abs() < 0.11, "{at}");
    assert!(red_pixels(&pic) > 0);
    let (r, pic) = check(Some(blobs(35)), None);
    assert_eq!(r["min_gap"]["pass"], json!(true), "{}", r["min_gap"]);
    assert!((f(&r["min_gap"]["measured_mm"]) - 3.5).abs() < 1e-9);
    assert_eq!(red_pixels(&pic), 0);
    // a slanted gap: two blobs offset diagonally, 3 mm between corners
    let d = (30.0 / 2f64.sqrt()).round() as usize + 1;
    let m = Array2::from_shape_fn((200, 200), |(y, x)| {
        ((10..60).contains(&y) && (10..60).contains(&x))
            || ((59 + d..120).contains(&y) && (59 + d..120).contains(&x))
    });
    let (r, _) = check(Some(m), None);
    let want = ((2 * d * d) as f64).sqrt() - 1.0;
    assert!(
        (f(&r["min_gap"]["measured_mm"]) - want / S).abs() < 1e-6,
        "{}",
        r["min_gap"]
    );
}

#[test]
fn gaps_are_between_parts_not_within_them() {
    // part "seat": outline and texture touching; part "back": 2 mm away; texture dots of
    // one part are 1.5 mm apart but belong to one element
    let (h, w) = (100, 200);
    let seat_outline = bar(h, w, 20, 10, 20, 100);
    let seat_texture = Array2::from_shape_fn((h, w), |(y, x)| {
        (30..34).contains(&y) && (20..100).contains(&x) && (x / 15) % 2 == 0
    });
    let back = bar(h, w, 20, 10, 120, 180);
    let layers = vec![
        layer("seat outline", "seat", "outline", seat_outline.clone()),
        layer("seat texture", "seat", "texture", seat_texture),
        layer("back outline", "back", "outline", back.clone()),
    ];
    let (r, _) = check(None, Some(layers.clone()));
    let g = &r["min_gap"];
    assert_eq!(g["element_count"], json!(2), "{g}");
    assert!((f(&g["measured_mm"]) - 2.0).abs() < 1e-9, "{g}");
    assert_eq!(g["worst"][0]["between"], json!(["seat", "back"]));
    // each layer its own element: the texture touches its outline
    let (r, _) = check_with(
        None,
        Some(layers.clone()),
        &[("elements", ParamValue::Choice("layers".into()))],
    );
    assert_eq!(f(&r["min_gap"]["measured_mm"]), 0.0, "{}", r["min_gap"]);
    // overlapping parts: gap 0, flagged as overlap
    let mut over = layers;
    over.push(layer("arm", "arm", "outline", bar(h, w, 25, 10, 90, 130)));
    let (r, _) = check(None, Some(over));
    let worst = &r["min_gap"]["worst"];
    assert!(
        worst
            .as_array()
            .unwrap()
            .iter()
            .any(|v| v["overlap"] == json!(true) && f(&v["gap_mm"]) == 0.0),
        "{worst}"
    );
}

fn hatching(h: usize, w: usize, deg: f64, pitch: f64, width: f64) -> Array2<bool> {
    let (sn, cs) = deg.to_radians().sin_cos();
    Array2::from_shape_fn((h, w), |(y, x)| {
        let (px, py) = (x as f64 - 20.0, y as f64 - 20.0);
        if px < 0.0 || py < 0.0 || x + 20 >= w || y + 20 >= h {
            return false;
        }
        let across = -px * sn - py * cs; // distance along the normal (y up)
        let m = across.rem_euclid(pitch);
        m < width || pitch - m < 0.0
    })
}

#[test]
fn hatching_gaps_are_measured_within_a_pixel() {
    // 0.5 mm lines: the paper between them is the pitch less 0.5 mm
    for (deg, pitch_mm) in [(0.0, 3.0), (90.0, 3.0), (45.0, 3.0), (30.0, 2.6), (0.0, 3.4)] {
        let m = hatching(300, 300, deg, pitch_mm * S, 5.0);
        let (r, _) = check(None, Some(vec![layer("t", "p", "texture", m)]));
        let t = &r["texture_spacing"];
        let l = &t["layers"][0];
        let gap = pitch_mm - 0.5;
        assert!(
            (f(&l["median_mm"]) - gap).abs() <= 0.1 + 1e-9,
            "{deg} deg {pitch_mm} mm: {l}"
        );
        assert!(
            (f(&l["p5_mm"]) - gap).abs() <= 0.15 + 1e-9,
            "{deg} deg {pitch_mm} mm: {l}"
        );
        assert_eq!(t["pass"], json!(true), "{t}");
        let o = f(&l["orientations_deg"][0]);
        assert!((o - deg).abs() < 1e-9, "{deg}: {l}");
        assert!((f(&l["line_width_mm"]) - 0.5).abs() <= 0.1 + 1e-9, "{l}");
    }
    // too dense (1.7 mm of paper) and too sparse (3.5 mm)
    for pitch_mm in [2.2, 4.0] {
        let m = hatching(300, 300, 0.0, pitch_mm * S, 5.0);
        let (r, pic) = check(None, Some(vec![layer("t", "p", "texture", m)]));
        assert_eq!(
            r["texture_spacing"]["pass"],
            json!(false),
            "{pitch_mm}: {}",
            r["texture_spacing"]
        );
        let median = f(&r["texture_spacing"]["layers"][0]["median_mm"]);
        assert!((median - (pitch_mm - 0.5)).abs() <= 0.1 + 1e-9);
        assert!(red_pixels(&pic) > 0);
        assert_eq!(r["pass"], json!(false));
    }
}

#[test]
fn cross_hatching_in_a_small_part_is_measured_between_its_lines_not_across_crossings() {
    // the baseline's cross texture in the desk lamp's joint (about 12 x 10 mm; 0.5 mm
    // lines 3 mm apart both ways, 2.5 mm of paper between them, a few stubs where the
    // grid meets the outline): beside each crossing the directions to the paper mix both
    // families, and a march from there cuts across the other family at a slant (p5 was
    // 1.9 mm, the texture failed)
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/testdata/baseline-cross-joint.png");
    let img = image::open(path).unwrap().to_luma8();
    let (w, h) = img.dimensions();
    let m = Array2::from_shape_fn((h as usize + 40, w as usize + 40), |(y, x)| {
        x >= 20
            && y >= 20
            && x < w as usize + 20
            && y < h as usize + 20
            && img.get_pixel(x as u32 - 20, y as u32 - 20)[0] > 127
    });
    let (r, _) = check(None, Some(vec![layer("t", "p", "texture", m)]));
    let l = &r["texture_spacing"]["layers"][0];
    assert!(f(&l["p5_mm"]) >= 2.2, "{l}");
    assert!((f(&l["median_mm"]) - 2.5).abs() <= 0.1 + 1e-9, "{l}");
    assert_eq!(
        r["texture_spacing"]["pass"],
        json!(true),
        "{}",
        r["texture_spacing"]
    );
}

#[test]
fn centre_measure_is_version_2s_reading() {
    // 2.3 mm centre to centre is within 2-3 mm as version 2 read it, but leaves 1.8 mm
    // of paper between 0.5 mm lines, under BANA's 2 mm
    let centre = [("texture_measure", ParamValue::Choice("centre".into()))];
    let m = hatching(300, 300, 0.0, 23.0, 5.0);
    let (r, _) = check_with(None, Some(vec![layer("t", "p", "texture", m.clone())]), &centre);
    let l = &r["texture_spacing"]["layers"][0];
    assert!((f(&l["median_mm"]) - 2.3).abs() <= 0.1 + 1e-9, "{l}");
    assert_eq!(r["texture_spacing"]["pass"], json!(true));
    let (r, _) = check(None, Some(vec![layer("t", "p", "texture", m)]));
    assert_eq!(
        r["texture_spacing"]["pass"],
        json!(false),
        "{}",
        r["texture_spacing"]
    );
}

#[test]
fn a_crowded_band_fails_on_the_low_percentile_though_the_median_passes() {
    // lines 3 mm apart, but one stretch at the bottom where four lines crowd 1.2 mm apart
    let mut ys: Vec<usize> = (0..10).map(|k| 10 + 30 * k).collect();
    ys.extend([310, 322, 334, 346]);
    let m = Array2::from_shape_fn((360, 300), |(y, x)| {
        (20..280).contains(&x) && ys.iter().any(|&c| y >= c && y < c + 5)
    });
    let (r, _) = check(None, Some(vec![layer("t", "p", "texture", m)]));
    let l = &r["texture_spacing"]["layers"][0];
    assert!((f(&l["median_mm"]) - 2.5).abs() <= 0.1 + 1e-9, "{l}");
    assert!(f(&l["p5_mm"]) < 1.0, "{l}");
    assert_eq!(l["pass"], json!(false), "{l}");
}

#[test]
fn cross_hatching_and_dots_are_measured() {
    let a = hatching(300, 300, 0.0, 30.0, 5.0);
    let b = hatching(300, 300, 90.0, 30.0, 5.0);
    let cross = Array2::from_shape_fn((300, 300), |i| a[i] || b[i]);
    let (r, _) = check(None, Some(vec![layer("t", "p", "texture", cross)]));
    let l = &r["texture_spacing"]["layers"][0];
    assert!((f(&l["median_mm"]) - 2.5).abs() <= 0.1 + 1e-9, "{l}");
    let mut o: Vec<f64> = l["orientations_deg"].as_array().unwrap().iter().map(f).collect();
    o.sort_by(|a, b| a.total_cmp(b));
    assert_eq!(o, vec![0.0, 90.0], "{l}");
    // dots 1 mm across on a 3 mm square lattice: about 2 mm of paper between them
    let dots = Array2::from_shape_fn((300, 300), |(y, x)| {
        let (cx, cy) = (
            ((x as f64 - 12.0) / 30.0).round() * 30.0 + 12.0,
            ((y as f64 - 12.0) / 30.0).round() * 30.0 + 12.0,
        );
        (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2) <= 25.0
    });
    let (r, _) = check(None, Some(vec![layer("d", "p", "texture", dots)]));
    let l = &r["texture_spacing"]["layers"][0];
    assert!(f(&l["dots"]) > 50.0 && f(&l["lines"]) == 0.0, "{l}");
    // 81 px of dot: the disc of that area is 1.016 mm across
    let want = 3.0 - 2.0 * (81.0 / std::f64::consts::PI).sqrt() / S;
    assert!((f(&l["median_mm"]) - want).abs() <= 0.05, "{l} vs {want}");
    assert_eq!(l["orientations_deg"], json!([]));
}

#[test]
fn reports_are_deterministic_and_need_an_input() {
    let m = hatching(200, 260, 45.0, 25.0, 5.0);
    let o = bar(200, 260, 5, 10, 5, 250);
    let ls = vec![layer("t", "p", "texture", m), layer("o", "q", "outline", o)];
    let a = check(None, Some(ls.clone()));
    let b = check(None, Some(ls));
    assert_eq!(a.0, b.0);
    assert_eq!(a.1, b.1);
    let ctx = Context::default();
    let e = (KIND.run)(&Inputs::default(), &params(&[]), &ctx).unwrap_err();
    assert!(e.message.contains("neither"), "{e}");
    let bad = Inputs::new(BTreeMap::from([
        ("sheet", Arc::new(Value::Mask(Array2::from_elem((10, 10), false)))),
        (
            "layers",
            Arc::new(Value::Layers(vec![layer(
                "x",
                "x",
                "outline",
                Array2::from_elem((5, 10), false),
            )])),
        ),
    ]));
    let e = (KIND.run)(&bad, &params(&[]), &ctx).unwrap_err();
    assert!(e.message.contains("same size"), "{e}");
}

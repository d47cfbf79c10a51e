//! Tests of `composite`: silhouettes, outlines and gaps, section lines and their trimming,
//! the fallbacks and the report.

use super::*;
use crate::kinds::layout::tests::{boxes, cameras, floats, graph, part_named, run_layout, strs};
use crate::raster::{self, squared_edt};
use ndarray::Array2;
use std::sync::Arc;

fn run_composite(
    mesh: &Mesh,
    cams: &Json,
    layout: &Json,
    sections: Option<&Json>,
    extra: &[(&str, ParamValue)],
    print: Option<PrintSize>,
) -> Result<Outputs, NodeError> {
    let mut p = KIND.default_params();
    for (k, v) in extra {
        p.insert(k.to_string(), v.clone());
    }
    let mut m = BTreeMap::from([
        ("mesh", Arc::new(Value::Mesh(mesh.clone()))),
        ("cameras", Arc::new(Value::Data(cams.clone()))),
        ("layout", Arc::new(Value::Data(layout.clone()))),
    ]);
    if let Some(s) = sections {
        m.insert("sections", Arc::new(Value::Data(s.clone())));
    }
    let ctx = Context {
        print,
        ..Context::default()
    };
    (KIND.run)(&Inputs::new(m), &Params::new(p), &ctx)
}

/// The bare-patch rule off: the tests' line sets cover a strip of a box, not all of it.
fn no_bare() -> (&'static str, ParamValue) {
    ("texture_bare_max", ParamValue::Length(Length::mm(500.0)))
}

/// A big box behind, a smaller one in front overlapping its lower right, both seen from
/// the front (the master's view), not connected: the layout keeps the master's places.
fn two_boxes() -> (Mesh, Json, Json) {
    let m = boxes(&[
        ("back", [0.0, 2.0, 0.0], [4.0, 3.0, 4.0]),
        ("front", [2.5, 0.0, -1.0], [5.0, 1.0, 1.5]),
    ]);
    let names = ["back", "front"];
    let centers = [[2.0, 2.5, 2.0], [3.75, 0.5, 0.25]];
    let g = graph(&names, &centers, &[]);
    let front = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let c = cameras(&names, &centers, &[front, front]);
    let l = match &run_layout(&m, &g, &c, &[("paper", ParamValue::Choice("a4".into()))]).unwrap()["layout"] {
        Value::Data(d) => d.clone(),
        _ => unreachable!(),
    };
    (m, c, l)
}

#[test]
fn uniform_textures_fill_parts_with_distinct_baseline_patterns_and_none_leaves_outlines() {
    let (m, c, l) = two_boxes();
    let uniform = run_composite(
        &m,
        &c,
        &l,
        None,
        &[("texture", ParamValue::Choice("uniform".into()))],
        None,
    )
    .unwrap();
    // the larger silhouette (the back box) gets horizontal lines, the next vertical ones:
    // within each texture layer, rows (or columns) are either all lines or all paper
    let back = layer(&uniform, "back", "texture");
    let front = layer(&uniform, "front", "texture");
    assert!(back.iter().any(|&b| b) && front.iter().any(|&b| b));
    let raised_rows = |a: &Array2<bool>| a.rows().into_iter().filter(|r| r.iter().any(|&b| b)).count();
    let raised_cols = |a: &Array2<bool>| a.columns().into_iter().filter(|c| c.iter().any(|&b| b)).count();
    let (h, w) = back.dim();
    // lines 5 px every 25 px: about a fifth of the rows of the back box carry its lines
    let back_rows = raised_rows(back) as f64;
    let back_height = back.rows().into_iter().filter(|r| r.iter().any(|&b| b)).count() as f64;
    assert!(back_rows <= back_height && back_rows > 0.0);
    assert!(raised_cols(front) < w && raised_rows(front) < h);
    // every texture pixel lies inside its part and off its outline, and the 0.5 mm lines
    // are 5 px across (a vertical run through the back box's texture)
    let outline = layer(&uniform, "back", "outline");
    assert!(back.iter().zip(outline.iter()).all(|(&t, &o)| !(t && o)));
    let col = (0..w).find(|&x| back.column(x).iter().any(|&b| b)).unwrap() + 40;
    let mut runs = Vec::new();
    let mut n = 0;
    for y in 0..h {
        if back[[y, col]] {
            n += 1;
        } else if n > 0 {
            runs.push(n);
            n = 0;
        }
    }
    assert!(!runs.is_empty() && runs.iter().all(|&r| r == 5), "runs {runs:?}");
    let none = run_composite(
        &m,
        &c,
        &l,
        None,
        &[("texture", ParamValue::Choice("none".into()))],
        None,
    )
    .unwrap();
    assert!(!layer(&none, "back", "texture").iter().any(|&b| b));
    assert_eq!(
        layer(&none, "back", "outline"),
        layer(&uniform, "back", "outline")
    );
}

fn layer<'a>(o: &'a Outputs, part: &str, role: &str) -> &'a Array2<bool> {
    match &o["layers"] {
        Value::Layers(ls) => {
            &ls.iter()
                .find(|l| l.meta["part"] == part && l.meta["role"] == role)
                .unwrap()
                .mask
        }
        _ => panic!(),
    }
}

/// The silhouette of a part on the sheet, filled independently of the node: every pixel
/// centre inside the projected box's rectangle.
fn rect_mask(layout: &Json, part: &str, res: f64, dims: (usize, usize)) -> Array2<bool> {
    let b = floats(&part_named(layout, part)["bounds_mm"]);
    Array2::from_shape_fn(dims, |(r, c)| {
        let (x, y) = ((c as f64 + 0.5) / res, (r as f64 + 0.5) / res);
        x >= b[0] && x < b[2] && y >= b[1] && y < b[3]
    })
}

#[test]
fn nearer_box_hides_the_farther_behind_a_gap_and_outlines_are_1mm() {
    let (m, c, l) = two_boxes();
    let order = strs(&l["order"]);
    assert_eq!(order, ["back", "front"]);
    let out = run_composite(&m, &c, &l, None, &[], None).unwrap();
    let Value::Mask(sheet) = &out["sheet"] else {
        panic!()
    };
    let res = 10.0;
    assert_eq!(sheet.dim(), (2970, 2100));
    let front_sil = rect_mask(&l, "front", res, sheet.dim());
    let back_lines = layer(&out, "back", "outline");
    // every remaining farther pixel's edge is more than 3 mm (30 px) from the nearer
    // silhouette's pixel edges: their centres are more than 31 px apart
    let d = squared_edt(&front_sil);
    let closest = back_lines
        .iter()
        .zip(d.iter())
        .filter(|(&b, _)| b)
        .map(|(_, &d)| (d as f64).sqrt())
        .fold(f64::INFINITY, f64::min);
    assert!(
        closest > 31.0 && closest < 33.0,
        "closest farther pixel {closest} px from the nearer part"
    );
    // and the back box's outline is there elsewhere: about its perimeter minus what is hidden
    assert!(back_lines.iter().filter(|&&b| b).count() > 10 * 1000);
    // outline width: along a row through the middle of the front box, the outline runs
    // are 10 px (1 mm) at each side
    let fl = layer(&out, "front", "outline");
    let fb = floats(&l["parts"][1]["bounds_mm"]);
    let row = ((fb[1] + fb[3]) / 2.0 * res) as usize;
    let runs: Vec<usize> = {
        let mut runs = Vec::new();
        let mut n = 0;
        for c in 0..sheet.dim().1 {
            if fl[[row, c]] {
                n += 1;
            } else if n > 0 {
                runs.push(n);
                n = 0;
            }
        }
        runs
    };
    assert_eq!(runs, [10, 10], "outline runs along row {row}");
    // the outline lies inside the silhouette, and the silhouette is what the box projects to
    assert!(fl.iter().zip(front_sil.iter()).all(|(&o, &s)| !o || s));
    let inner = front_sil.iter().filter(|&&s| s).count() - fl.iter().filter(|&&o| o).count();
    let (bw, bh) = (
        ((fb[2] - fb[0]) * res).round() as usize,
        ((fb[3] - fb[1]) * res).round() as usize,
    );
    // the 10 px frame, less the few pixels the sliver opening rounds off its four outer
    // corners (a disk of half a texture line's width)
    let want = (bw - 20) * (bh - 20);
    assert!((want..=want + 16).contains(&inner), "{inner} inside, want {want}");
    // the sheet is the union of the layers
    let Value::Layers(ls) = &out["layers"] else {
        panic!()
    };
    let union = ls
        .iter()
        .fold(Array2::from_elem(sheet.dim(), false), |a, l| a | &l.mask);
    assert_eq!(&union, sheet);
}

#[test]
fn sections_are_clipped_and_later_ones_hide_earlier() {
    let (m, c, l) = two_boxes();
    // two overlapping square loops in the back box's plane (mesh units, x right, z up):
    // the second, painted later, hides the first where they overlap
    let sq = |x0: f64, y0: f64, s: f64| json!([[x0, y0], [x0 + s, y0], [x0 + s, y0 + s], [x0, y0 + s]]);
    let sections = json!({"parts": [
        {"name": "back", "sections": [{"loops": [sq(-1.8, 0.0, 1.2)]}, {"loops": [sq(-1.4, 0.4, 1.2)]}]},
        {"name": "front", "sections": [{"loops": [sq(-3.0, -3.0, 6.0)]}]},
    ]});
    let out = run_composite(&m, &c, &l, Some(&sections), &[no_bare()], None).unwrap();
    let tex = layer(&out, "back", "texture");
    assert!(tex.iter().any(|&b| b));
    let s = l["scale"].as_f64().unwrap();
    let o = floats(&l["parts"][0]["origin_mm"]);
    let px = |x: f64, y: f64| (((o[1] - s * y) * 10.0) as usize, ((o[0] + s * x) * 10.0) as usize);
    // the first square's right edge (x = -0.6) is hidden inside the second square ...
    assert!(!tex[px(-0.6, 0.8)]);
    // ... but shows below it (y = 0.2, inside the first square only)
    assert!(tex[px(-0.6, 0.2)]);
    // the second square's edges show, its inside is blank
    assert!(tex[px(-0.2, 1.0)] && tex[px(-1.0, 1.6)] && !tex[px(-0.8, 1.0)]);
    // texture width about 0.5 mm: the run across the second square's right edge
    let (r, c0) = px(-0.2, 1.0);
    let run = (c0 - 10..c0 + 10).filter(|&cc| tex[[r, cc]]).count();
    assert!((5..=6).contains(&run), "{run}");
    // the front box's big square is clipped away: its texture stays inside the silhouette
    // minus the outline
    let ftex = layer(&out, "front", "texture");
    let fout = layer(&out, "front", "outline");
    assert!(!ftex.iter().zip(fout.iter()).any(|(&t, &o)| t && o));
    assert!(
        !ftex.iter().any(|&b| b),
        "the 6 x 6 loop lies outside the 2.5 x 2.5 box"
    );
}

/// Horizontal section lines across the back box (each a two-point loop: a line traced
/// there and back), `pitch_mm` apart on paper, and the rows they fall on at 10 px/mm.
fn line_sections(l: &Json, pitch_mm: f64) -> Json {
    let s = l["scale"].as_f64().unwrap();
    let lines: Vec<Json> = (0..12)
        .map(|i| {
            let y = -1.2 + i as f64 * pitch_mm / s;
            json!({"loops": [[[-1.6, y], [1.6, y]]]})
        })
        .collect();
    json!({"parts": [{"name": "back", "sections": lines}, {"name": "front", "sections": []}]})
}

/// The vertical runs of raised pixels down column `c` between rows `r0..r1`, as
/// (first row, length).
fn column_runs(m: &Array2<bool>, c: usize, r0: usize, r1: usize) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut r = r0;
    while r < r1 {
        if m[[r, c]] {
            let start = r;
            while r < r1 && m[[r, c]] {
                r += 1;
            }
            runs.push((start, r - start));
        } else {
            r += 1;
        }
    }
    runs
}

#[test]
fn crowded_section_lines_are_left_out_whole_never_shaved_thin() {
    let (m, c, l) = two_boxes();
    // 2.3 mm apart: 1.8 mm of paper between 0.5 mm lines, under the 2 mm section_gap, so
    // every other line goes; shaving the raster instead would leave each second line a
    // sliver 2-3 px wide (kept: the lines left, 4.6 mm apart, would fall back as sparse)
    let keep = ("fallback", ParamValue::Choice("keep".into()));
    let out = run_composite(
        &m,
        &c,
        &l,
        Some(&line_sections(&l, 2.3)),
        std::slice::from_ref(&keep),
        None,
    )
    .unwrap();
    let tex = layer(&out, "back", "texture");
    let b = floats(&part_named(&l, "back")["bounds_mm"]);
    let col = ((b[0] + 0.3 * (b[2] - b[0])) * 10.0) as usize;
    let runs = column_runs(tex, col, (b[1] * 10.0) as usize, (b[3] * 10.0) as usize);
    assert!(runs.len() >= 4, "{runs:?}");
    for r in &runs {
        assert!((5..=6).contains(&r.1), "a line {} px wide in {runs:?}", r.1);
    }
    for w in runs.windows(2) {
        let paper = w[1].0 - (w[0].0 + w[0].1);
        assert!(paper >= 20, "{paper} px of paper between lines in {runs:?}");
    }
    // with section_gap = 0 (the thesis) every line is drawn, whole
    let all = run_composite(
        &m,
        &c,
        &l,
        Some(&line_sections(&l, 2.3)),
        &[("section_gap", ParamValue::Length(Length::mm(0.0))), keep],
        None,
    )
    .unwrap();
    let every = column_runs(
        layer(&all, "back", "texture"),
        col,
        (b[1] * 10.0) as usize,
        (b[3] * 10.0) as usize,
    );
    assert_eq!(every.len(), 2 * runs.len(), "{every:?} against {runs:?}");
    assert!(every.iter().all(|r| r.1 == 5), "{every:?}");
    // at the defaults the lines left are too sparse: the part falls back
    let out = run_composite(&m, &c, &l, Some(&line_sections(&l, 2.3)), &[], None).unwrap();
    let Value::Data(r) = &out["report"] else { panic!() };
    assert_eq!(r["parts"][0]["texture"], json!("uniform"), "{r}");
}

#[test]
fn sparse_section_lines_fall_back_to_a_uniform_texture_and_the_report_says_why() {
    let (m, c, l) = two_boxes();
    // 4.5 mm apart: 4 mm of paper between lines, more than BANA's 3 mm
    let sections = line_sections(&l, 4.5);
    let out = run_composite(&m, &c, &l, Some(&sections), &[no_bare()], None).unwrap();
    let Value::Data(r) = &out["report"] else { panic!() };
    let back = &r["parts"][0];
    assert_eq!(back["name"], json!("back"));
    assert_eq!(back["texture"], json!("uniform"), "{r}");
    assert!(back["fallback"].as_str().unwrap().contains("sparse"), "{r}");
    assert!(
        (back["section_gap_median_mm"].as_f64().unwrap() - 4.0).abs() < 0.2,
        "{r}"
    );
    assert_eq!(r["fallbacks"], json!(1));
    // the layer names its texture, as the baseline's do, for the braille key
    let Value::Layers(ls) = &out["layers"] else {
        panic!()
    };
    let t = ls
        .iter()
        .find(|x| x.meta["part"] == "back" && x.meta["role"] == "texture")
        .unwrap();
    let name = t.meta["texture"].as_str().unwrap();
    assert!(TEXTURES.contains(&name), "{}", t.meta);
    // and the texture is the baseline's: its lines 2.5 mm apart, not the sections' 4.5
    let gaps = crate::kinds::tactile_check::gap_quantiles(&t.mask, 30.0).unwrap();
    assert!(gaps.0 >= 19.5 && gaps.1 <= 30.5, "{gaps:?}");
    // the thesis keeps its sections whatever they are
    let kept = run_composite(
        &m,
        &c,
        &l,
        Some(&sections),
        &[("fallback", ParamValue::Choice("keep".into()))],
        None,
    )
    .unwrap();
    let Value::Data(r) = &kept["report"] else { panic!() };
    assert_eq!(r["parts"][0]["texture"], json!("sections"), "{r}");
    assert!(r["parts"][0].get("fallback").is_none());
    assert_eq!(r["fallbacks"], json!(0));
}

/// Sparse skeleton sections, with an alternative set across the part's axis at 3 mm (as the
/// sections node offers): the alternative is drawn, the report says across what and why the
/// skeleton's were not; an alternative as sparse falls back with every reason listed.
#[test]
fn where_the_skeletons_sections_cannot_be_read_an_axiss_are_drawn() {
    let (m, c, l) = two_boxes();
    let mut sections = line_sections(&l, 4.5);
    let across = line_sections(&l, 3.0)["parts"][0]["sections"].clone();
    sections["parts"][0]["alternatives"] =
        json!([{"axis": "long", "spacing_mm": 3.0, "crossing_sections": 0, "sections": across}]);
    let out = run_composite(&m, &c, &l, Some(&sections), &[no_bare()], None).unwrap();
    let Value::Data(r) = &out["report"] else { panic!() };
    let back = &r["parts"][0];
    assert_eq!(back["texture"], json!("sections"), "{r}");
    assert_eq!(back["sections_across"], json!("long axis, 3 mm apart"), "{r}");
    assert!(
        back["skeleton_sections"].as_str().unwrap().contains("sparse"),
        "{r}"
    );
    assert!(
        (back["section_gap_median_mm"].as_f64().unwrap() - 2.5).abs() < 0.2,
        "{r}"
    );
    assert_eq!(r["fallbacks"], json!(0));
    // the lines drawn are the alternative's, 2.5 mm of paper apart
    let gaps = crate::kinds::tactile_check::gap_quantiles(layer(&out, "back", "texture"), 30.0).unwrap();
    assert!(gaps.1 >= 24.0 && gaps.1 <= 26.0, "{gaps:?}");
    // an alternative as sparse as the skeleton's: a uniform texture, both reasons given
    let sparse = line_sections(&l, 4.5)["parts"][0]["sections"].clone();
    sections["parts"][0]["alternatives"] =
        json!([{"axis": "short", "crossing_sections": 0, "sections": sparse}]);
    let out = run_composite(&m, &c, &l, Some(&sections), &[no_bare()], None).unwrap();
    let Value::Data(r) = &out["report"] else { panic!() };
    let why = r["parts"][0]["fallback"].as_str().unwrap();
    assert!(
        why.contains("; across its short axis, the section lines are sparse"),
        "{why}"
    );
    assert_eq!(r["fallbacks"], json!(1));
}

#[test]
fn section_lines_over_part_of_a_face_leave_it_bare_and_fall_back() {
    let (m, c, l) = two_boxes();
    let s = l["scale"].as_f64().unwrap();
    // lines 3 mm apart from y0 to y1 across the back box (mesh units about its centre)
    let lines = |y0: f64, y1: f64| {
        let n = ((y1 - y0) * s / 3.0).floor() as usize + 1;
        let v: Vec<Json> = (0..n)
            .map(|i| json!({"loops": [[[-2.2, y0 + i as f64 * 3.0 / s], [2.2, y0 + i as f64 * 3.0 / s]]]}))
            .collect();
        json!({"parts": [{"name": "back", "sections": v}, {"name": "front", "sections": []}]})
    };
    let back = |sections: &Json, extra: &[(&str, ParamValue)]| {
        let out = run_composite(&m, &c, &l, Some(sections), extra, None).unwrap();
        let Value::Data(r) = &out["report"] else { panic!() };
        r["parts"][0].clone()
    };
    // the whole face lined: nothing bare wider than the spacing
    let whole = back(&lines(-2.2, 2.2), &[]);
    assert_eq!(whole["texture"], json!("sections"), "{whole}");
    assert!(whole["section_bare_mm"].as_f64().unwrap() < 6.0, "{whole}");
    // the lower third lined, the rest bare: it falls back, and the report says why
    let third = back(&lines(-2.2, -0.9), &[]);
    assert_eq!(third["texture"], json!("uniform"), "{third}");
    assert!(third["fallback"].as_str().unwrap().contains("bare"), "{third}");
    assert!(third["section_bare_mm"].as_f64().unwrap() > 16.0, "{third}");
    // a wider allowance, or the thesis' keep, leaves the lines
    let wide = ParamValue::Length(Length::mm(4.0 * s));
    assert_eq!(
        back(&lines(-2.2, -0.9), &[("texture_bare_max", wide)])["texture"],
        json!("sections")
    );
    let keep = ("fallback", ParamValue::Choice("keep".into()));
    assert_eq!(back(&lines(-2.2, -0.9), &[keep])["texture"], json!("sections"));
}

#[test]
fn a_repeat_that_falls_back_takes_its_originals_texture() {
    let (m, mut c, l) = two_boxes();
    // no sections: both parts are bare, and fall back
    let none = json!({"parts": [{"name": "back", "sections": []}, {"name": "front", "sections": []}]});
    let textures = |c: &Json| {
        let out = run_composite(&m, c, &l, Some(&none), &[], None).unwrap();
        let Value::Data(r) = &out["report"] else { panic!() };
        let t: Vec<Json> = r["parts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["uniform_texture"].clone())
            .collect();
        (t[0].clone(), t[1].clone())
    };
    let (a, b) = textures(&c);
    assert!(
        a.is_string() && b.is_string() && a != b,
        "neighbours differ: {a} {b}"
    );
    c["parts"][1]["mirror_of"] = json!("back");
    let (a, b) = textures(&c);
    assert_eq!(a, b, "a mirror feels like its original");
}

#[test]
fn sections_that_cross_in_space_fall_back_however_well_spaced_their_lines() {
    let (m, c, l) = two_boxes();
    // lines 3 mm apart, which pass the gap rules, but most of them cross another
    let mut sections = line_sections(&l, 3.0);
    let n = sections["parts"][0]["sections"].as_array().unwrap().len();
    assert!(n >= 4, "{sections}");
    sections["parts"][0]["crossing_sections"] = json!(n / 2);
    let out = run_composite(&m, &c, &l, Some(&sections), &[no_bare()], None).unwrap();
    let Value::Data(r) = &out["report"] else { panic!() };
    let back = &r["parts"][0];
    assert_eq!(back["texture"], json!("uniform"), "{r}");
    assert!(back["fallback"].as_str().unwrap().contains("cross"), "{r}");
    // one crossing in ten sections is hidden by the fills: kept
    sections["parts"][0]["crossing_sections"] = json!(n / 10);
    let out = run_composite(&m, &c, &l, Some(&sections), &[no_bare()], None).unwrap();
    let Value::Data(r) = &out["report"] else { panic!() };
    assert_eq!(r["parts"][0]["texture"], json!("sections"), "{r}");
}

/// The pieces (8-connected) of a mask and the longer side of each one's bounding box.
fn piece_lengths(m: &Array2<bool>) -> Vec<usize> {
    let (labels, n) = raster::components(m);
    let mut bbox = vec![[usize::MAX, usize::MAX, 0, 0]; n as usize];
    for ((y, x), &k) in labels.indexed_iter() {
        if k != raster::NO_PIXEL {
            let b = &mut bbox[k as usize];
            *b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
        }
    }
    bbox.iter().map(|b| (b[2] - b[0]).max(b[3] - b[1]) + 1).collect()
}

#[test]
fn a_speck_of_a_part_gets_no_outline_a_small_piece_does() {
    // one part of a big box and a far island: a sliver (a thread of a low-poly mesh, a
    // chess piece's tip) or a small block; seen from the front
    let run = |island: f64| {
        let m = crate::kinds::layout::tests::boxes_in_parts(
            &[
                (0, [0.0, 0.0, 0.0], [4.0, 1.0, 4.0]),
                (0, [5.0, 0.0, 1.0], [5.0 + island, 1.0, 1.0 + island]),
            ],
            &["body"],
        );
        let centers = [[2.5, 0.5, 2.0]];
        let g = graph(&["body"], &centers, &[]);
        let front = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
        let c = cameras(&["body"], &centers, &[front]);
        let l =
            match &run_layout(&m, &g, &c, &[("paper", ParamValue::Choice("a4".into()))]).unwrap()["layout"] {
                Value::Data(d) => d.clone(),
                _ => unreachable!(),
            };
        let scale = l["scale"].as_f64().unwrap();
        let out = run_composite(&m, &c, &l, None, &[], None).unwrap();
        (island * scale, piece_lengths(layer(&out, "body", "outline")))
    };
    // under the 2 mm section gap: the island's outline would be a blob a few pixels
    // across, which tactile-check measures thinner than a line; it goes
    let (mm, pieces) = run(0.02);
    assert!(mm < 1.5, "{mm} mm");
    assert_eq!(pieces.len(), 1, "{mm} mm: {pieces:?}");
    assert!(pieces[0] > 1000, "{pieces:?}");
    // a 7 mm block keeps its outline
    let (mm, pieces) = run(0.2);
    assert!(mm > 5.0, "{mm} mm");
    assert_eq!(pieces.len(), 2, "{mm} mm: {pieces:?}");
}

#[test]
fn print_must_match_the_paper_and_output_is_deterministic() {
    let (m, c, l) = two_boxes();
    let bad = PrintSize {
        width_mm: Some(279.4),
        height_mm: Some(292.1),
    };
    let e = run_composite(&m, &c, &l, None, &[], Some(bad)).unwrap_err();
    assert!(
        e.message.contains("a4") && e.message.contains("width_mm = 210"),
        "{}",
        e.message
    );
    let good = PrintSize {
        width_mm: Some(210.0),
        height_mm: Some(297.0),
    };
    let res = [("resolution", ParamValue::Float(4.0))];
    let run = || run_composite(&m, &c, &l, None, &res, Some(good));
    let a = run().unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let b = pool.install(run).unwrap();
    assert_eq!(a, b);
    let Value::Mask(sheet) = &a["sheet"] else { panic!() };
    assert_eq!(sheet.dim(), (1188, 840));
}

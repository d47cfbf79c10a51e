//! Tests of `woodblock-check` on small synthetic block sets.

use super::*;
use std::collections::BTreeMap;
use std::sync::Arc;

/// px per mm of the test prints.
const S: f64 = 10.0;

fn params(extra: &[(&str, ParamValue)]) -> Params {
    KIND.params_with(extra)
}

fn layer(name: &str, role: &str, mask: Array2<bool>) -> Layer {
    Layer {
        name: name.into(),
        mask,
        meta: json!({"role": role}),
    }
}

fn flat(h: usize, w: usize, c: [f32; 3]) -> Image {
    Image {
        rgb: Array3::from_shape_fn((h, w, 3), |(_, _, k)| c[k]),
        alpha: None,
    }
}

/// A one-colour map of `c` (8 bit).
fn one_colour(h: usize, w: usize, c: [u8; 3]) -> LabelMap {
    LabelMap {
        labels: Array2::zeros((h, w)),
        colors: vec![c],
        names: vec![],
    }
}

fn check_with(
    blocks: Vec<Layer>,
    preview: Image,
    photo: Image,
    cmap: LabelMap,
    extra: &[(&str, ParamValue)],
) -> Result<(Json, Image), NodeError> {
    let w = blocks[0].mask.dim().1;
    let ctx = Context {
        print: Some(PrintSize {
            width_mm: Some(w as f64 / S),
            height_mm: None,
        }),
        ..Context::default()
    };
    let m = BTreeMap::from([
        ("blocks", Arc::new(Value::Layers(blocks))),
        ("preview", Arc::new(Value::Image(preview))),
        ("photo", Arc::new(Value::Image(photo))),
        ("color_map", Arc::new(Value::Labels(cmap))),
    ]);
    let out = (KIND.run)(&Inputs::new(m), &params(extra), &ctx)?;
    let Some(Value::Data(r)) = out.get("report") else {
        panic!()
    };
    let Some(Value::Image(i)) = out.get("picture") else {
        panic!()
    };
    Ok((r.clone(), i.clone()))
}

/// The check of blocks over a plain gray photo, its colour map and preview the same gray.
fn check_blocks(blocks: Vec<Layer>, extra: &[(&str, ParamValue)]) -> Json {
    let (h, w) = blocks[0].mask.dim();
    let g = 0.5f32;
    let gray8 = color::to_u8(g as f64);
    let img = flat(h, w, [g; 3]);
    check_with(blocks, img.clone(), img, one_colour(h, w, [gray8; 3]), extra)
        .unwrap()
        .0
}

/// Raised wood everywhere but a carved frame, plus a vertical bar `width` px wide.
fn bar_block(width: usize) -> Array2<bool> {
    Array2::from_shape_fn((200, 300), |(y, x)| {
        let bar = (100..100 + width).contains(&x) && (40..160).contains(&y);
        let square = (180..260).contains(&x) && (40..160).contains(&y);
        bar || square
    })
}

#[test]
fn a_half_mm_relief_line_fails_and_a_one_mm_line_passes() {
    let r = check_blocks(vec![layer("b", "dry", bar_block(5))], &[]);
    let v = &r["min_relief"];
    assert_eq!(v["value"], 1, "{r:#}");
    assert_eq!(v["pass"], false);
    let at = v["places"][0]["at_mm"].as_array().unwrap();
    assert!((at[0].as_f64().unwrap() - 10.25).abs() < 0.15, "{at:?}");
    assert!((at[1].as_f64().unwrap() - 10.0).abs() < 0.5, "{at:?}");
    // 0.5 mm drawn, 0.6 mm in the file (the carving around it shrinks by 0.05 mm a side)
    let width = v["places"][0]["width_mm"].as_f64().unwrap();
    assert!((width - 0.6).abs() <= 0.11, "{width}");
    assert_eq!(r["blocks"][0]["thin_relief"], 1);
    assert_eq!(r["pass"], false);
    let r = check_blocks(vec![layer("b", "dry", bar_block(10))], &[]);
    assert_eq!(r["min_relief"]["value"], 0, "{r:#}");
    assert_eq!(r["min_relief"]["pass"], true);
}

#[test]
fn slits_are_narrowed_by_the_spot_compensation() {
    // wood everywhere with a carved slit 0.7 mm wide: 0.6 mm in the file
    let mask = Array2::from_shape_fn((200, 300), |(y, x)| {
        !((100..107).contains(&x) && (40..160).contains(&y))
    });
    let spot = |mm| ("spot_compensation", ParamValue::Length(Length::mm(mm)));
    let r = check_blocks(vec![layer("b", "dry", mask.clone())], &[]);
    assert_eq!(r["min_slit"]["value"], 1, "{r:#}");
    assert_eq!(r["min_relief"]["value"], 0, "{r:#}");
    let width = r["min_slit"]["places"][0]["width_mm"].as_f64().unwrap();
    assert!((width - 0.6).abs() <= 0.11, "{width}");
    // the design as drawn: 0.7 mm, passes
    let r = check_blocks(vec![layer("b", "dry", mask)], &[spot(0.0)]);
    assert_eq!(r["min_slit"]["value"], 0, "{r:#}");
}

#[test]
fn relief_along_the_print_border_joins_the_margin() {
    // a 0.3 mm strip of wood along the left edge of the print, carving beside it: the
    // margin beyond the print is wood, so the strip is part of a wide edge
    let mask = Array2::from_shape_fn((200, 300), |(_, x)| !(3..150).contains(&x));
    let r = check_blocks(vec![layer("b", "dry", mask)], &[]);
    assert_eq!(r["min_relief"]["value"], 0, "{r:#}");
}

#[test]
fn specks_are_counted_per_block_and_in_total() {
    // block a: a big square and a 0.8 x 0.8 mm speck (0.64 mm²); block b: one square
    let a = Array2::from_shape_fn((200, 300), |(y, x)| {
        ((20..120).contains(&x) && (20..120).contains(&y))
            || ((200..208).contains(&x) && (150..158).contains(&y))
    });
    let b = Array2::from_shape_fn((200, 300), |(y, x)| {
        (150..250).contains(&x) && (20..80).contains(&y)
    });
    let a_block = a.clone();
    let r = check_blocks(vec![layer("a", "dry", a), layer("b", "dry", b)], &[]);
    let sp = &r["specks"];
    assert_eq!(sp["pieces"], 3, "{r:#}");
    assert_eq!(sp["specks"], 1);
    assert!((sp["value"].as_f64().unwrap() - 1.0 / 3.0).abs() < 1e-5);
    assert_eq!(sp["pass"], false);
    assert_eq!(sp["places"][0]["block"], "a");
    assert_eq!(sp["places"][0]["area_mm2"], 0.64);
    assert_eq!(sp["places"][0]["at_mm"], json!([20.4, 15.4]));
    assert_eq!(r["blocks"][0]["specks"], 1);
    assert_eq!(r["blocks"][1]["specks"], 0);
    // with a speck area of 0.5 mm² the 0.64 mm² piece is no speck
    let r2 = check_blocks(
        vec![layer("a", "dry", a_block)],
        &[("speck_area", ParamValue::Float(0.5))],
    );
    assert_eq!(r2["specks"]["specks"], 0, "{r2:#}");
    assert_eq!(r2["specks"]["pass"], true);
}

#[test]
fn shadow_share_is_exact() {
    // wet block: 100 x 100 px; shadow blocks cover 30 x 100 and 10 x 100 px of it (one
    // overlapping the other by 5 columns) and some of the outside
    let wet = Array2::from_shape_fn((200, 300), |(y, x)| {
        (50..150).contains(&x) && (50..150).contains(&y)
    });
    let s1 = Array2::from_shape_fn((200, 300), |(y, x)| {
        (20..80).contains(&x) && (50..150).contains(&y)
    });
    let s2 = Array2::from_shape_fn((200, 300), |(y, x)| {
        (75..85).contains(&x) && (50..150).contains(&y)
    });
    let r = check_blocks(
        vec![
            layer("w", "wet", wet),
            layer("s1", "shadow", s1),
            layer("s2", "shadow", s2),
        ],
        &[],
    );
    let b = &r["shadow_share"]["blocks"][0];
    // columns 50..85 of the wet block: 35 of 100
    assert_eq!(b["under_shadow"], 3500, "{r:#}");
    assert_eq!(b["value"], 0.35);
    assert_eq!(b["photo_dark_share"], 0.0);
    assert_eq!(b["pass"], false);
    assert_eq!(r["shadow_share"]["pass"], false);
    assert_eq!(r["shadow_share"]["worst"], "w");
    // allowed 40 %: passes
    let r = check_blocks(
        vec![
            layer("w", "wet", r_mask(50, 150)),
            layer("s1", "shadow", r_mask(50, 85)),
        ],
        &[("max_shadow_share", ParamValue::Float(0.4))],
    );
    assert_eq!(r["shadow_share"]["pass"], true, "{r:#}");
}

fn r_mask(x0: usize, x1: usize) -> Array2<bool> {
    Array2::from_shape_fn((200, 300), |(y, x)| {
        (x0..x1).contains(&x) && (50..150).contains(&y)
    })
}

#[test]
fn a_shadow_where_the_photo_is_dark_passes() {
    // the photo is much darker than the colour map over the left half of the wet block
    let (h, w) = (200, 300);
    let mut photo = flat(h, w, [0.7; 3]);
    for y in 0..h {
        for x in 0..100 {
            for k in 0..3 {
                photo.rgb[[y, x, k]] = 0.2;
            }
        }
    }
    let blocks = vec![
        layer("w", "wet", r_mask(50, 150)),
        layer("s", "shadow", r_mask(50, 90)),
    ];
    let (r, _) = check_with(
        blocks,
        photo.clone(),
        photo,
        one_colour(h, w, [178, 178, 178]),
        &[("blur_sigma", ParamValue::Length(Length::mm(0.0)))],
    )
    .unwrap();
    let b = &r["shadow_share"]["blocks"][0];
    assert_eq!(b["value"], 0.4, "{r:#}");
    assert_eq!(b["photo_dark_share"], 0.5);
    assert_eq!(b["pass"], true);
}

#[test]
fn delta_e_of_identical_images_is_zero_and_the_floor_is_measured() {
    let (h, w) = (60, 90);
    let img = Image {
        rgb: Array3::from_shape_fn((h, w, 3), |(y, x, k)| ((x + 2 * y + 7 * k) % 17) as f32 / 16.0),
        alpha: None,
    };
    let blocks = vec![layer("w", "wet", Array2::from_elem((h, w), true))];
    let no_blur = ("blur_sigma", ParamValue::Length(Length::mm(0.0)));
    let cmap = one_colour(h, w, [128, 128, 128]);
    let (r, _) = check_with(
        blocks.clone(),
        img.clone(),
        img.clone(),
        cmap.clone(),
        std::slice::from_ref(&no_blur),
    )
    .unwrap();
    assert_eq!(r["delta_e"]["preview_delta_e"], 0.0, "{r:#}");
    assert!(r["delta_e"]["floor_delta_e"].as_f64().unwrap() > 1.0);
    assert_eq!(r["delta_e"]["value"], 0.0);
    assert_eq!(r["delta_e"]["pass"], true);
    // a uniform photo: its blur is itself; a preview 10 L* off, a map exactly it
    let gray = flat(h, w, [0.5; 3]);
    let g = color::srgb_to_lab([0.5; 3]);
    let darker = color::lab_to_srgb([g[0] - 10.0, g[1], g[2]]).map(|v| v as f32);
    let g8 = color::to_u8(0.5);
    let map_lab = color::srgb8_to_lab([g8; 3]);
    let (r, _) = check_with(blocks, flat(h, w, darker), gray, one_colour(h, w, [g8; 3]), &[]).unwrap();
    let p = r["delta_e"]["preview_delta_e"].as_f64().unwrap();
    assert!((p - 10.0).abs() < 0.01, "{p}");
    let f = r["delta_e"]["floor_delta_e"].as_f64().unwrap();
    assert!((f - color::delta_e76(map_lab, g)).abs() < 1e-3, "{f}");
    assert_eq!(r["delta_e"]["pass"], false);
}

#[test]
fn white_loss_counts_paper_left_white_on_dark_photo() {
    let (h, w) = (100, 100);
    let photo = flat(h, w, [0.3; 3]);
    // the preview is white on its left quarter, the photo's gray elsewhere
    let mut preview = photo.clone();
    for y in 0..h {
        for x in 0..25 {
            for k in 0..3 {
                preview.rgb[[y, x, k]] = 1.0;
            }
        }
    }
    let blocks = vec![layer("w", "wet", Array2::from_elem((h, w), true))];
    let (r, pic) = check_with(blocks, preview, photo, one_colour(h, w, [77, 77, 77]), &[]).unwrap();
    let wl = &r["white_loss"];
    assert_eq!(wl["pixels"], 2500, "{r:#}");
    assert_eq!(wl["value"], 0.25);
    assert_eq!(wl["share_of_dark"], 0.25);
    assert_eq!(wl["pass"], false);
    assert_eq!(wl["places"][0]["at_mm"], json!([1.25, 5.0]));
    // marked cyan in the picture
    assert_eq!(pic.rgb[[30, 10, 0]], 0.0);
    assert_eq!(pic.rgb[[30, 10, 2]], 0.9);
    assert_ne!(pic.rgb[[30, 60, 2]], 0.9);
}

#[test]
fn bad_inputs_are_named() {
    let (h, w) = (20, 30);
    let img = flat(h, w, [0.5; 3]);
    let small = flat(h, w - 1, [0.5; 3]);
    let blocks = vec![layer("w", "wet", Array2::from_elem((h, w), true))];
    let e = check_with(
        blocks.clone(),
        small,
        img.clone(),
        one_colour(h, w, [1, 2, 3]),
        &[],
    )
    .unwrap_err();
    assert!(e.message.contains("\"preview\""), "{e}");
    let mut bad = one_colour(h, w, [1, 2, 3]);
    bad.labels[[3, 3]] = 5;
    let e = check_with(blocks, img.clone(), img, bad, &[]).unwrap_err();
    assert!(
        e.message.contains("color_map") && e.message.contains("label 5"),
        "{e}"
    );
}

#[test]
fn same_report_on_any_number_of_threads() {
    let mask = Array2::from_shape_fn((90, 120), |(y, x)| {
        ((x * 7 + y * 3) % 23 < 9) || (x + y) % 31 == 0
    });
    let blocks = vec![
        layer("a", "wet", mask.clone()),
        layer("b", "shadow", mask.mapv(|b| !b)),
    ];
    let photo = Image {
        rgb: Array3::from_shape_fn((90, 120, 3), |(y, x, k)| ((x * 3 + y * 5 + k) % 29) as f32 / 28.0),
        alpha: None,
    };
    let on = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                check_with(
                    blocks.clone(),
                    flat(90, 120, [0.9, 0.8, 0.7]),
                    photo.clone(),
                    one_colour(90, 120, [200, 100, 50]),
                    &[],
                )
                .unwrap()
            })
    };
    assert_eq!(on(1), on(3));
}

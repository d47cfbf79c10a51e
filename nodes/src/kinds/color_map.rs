//! `color-map`: the thesis' colour map M_c (sec. 3.2.2): every pixel labelled with its
//! nearest palette colour in CIE-Lab.
//!
//! Pixels are converted from sRGB to CIE-Lab (D65, linearised sRGB, see [`crate::color`]) and
//! given the index of the palette colour at the smallest Euclidean distance (CIE76 ΔE*ab;
//! ties go to the earlier colour). The palette is the `palette` node's JSON: a `colors` list
//! whose entries have a `hex` (`"#rrggbb"`, the label's name and, unless `rgb` is given, its
//! display colour) and optionally `lab` (the cluster centre to measure against; without it
//! the Lab of the display colour is used). Fully transparent pixels (alpha 0) are left
//! [`UNLABELED`]. Every pixel is independent, so the result does not depend on threads.
//!
//! `smooth` (ours, issue 30; 0 by default, the thesis' per-pixel map): the photo is first
//! blurred in linear light by a Gaussian of that σ (the `gaussian-blur` kind's kernel), so the
//! map is the photo's colours at the scale a print holds. The woodblock recipes build their
//! blocks on such a map at 1 mm (the scale `woodblock-check` compares the print at): a dark
//! thread of fur or a JPEG speck narrower than that is no region of its own and no dark spot
//! on the print; the detail blocks print the dark lines that matter. `metric = "cie94"` (ours;
//! the thesis: `cie76`) takes the nearest paint by CIE94: with CIE76 a dull dark colour went
//! to a near-black paint rather than a vivid one of its own lightness (a chroma gap counted
//! as much as a lightness gap), a dark spot on the print.
//!
//! `sharp_within` (L*, 0 by default: every pixel takes the paint of the smoothed photo):
//! with `smooth`, a pixel takes the paint nearest its own colour, as without smoothing,
//! unless that paint is more than `sharp_within` darker than the smoothed photo there, when
//! it takes the smoothed photo's paint. The map keeps the photo's crisp shapes (whiskers,
//! petals, the rims) and loses only the dark threads and specks the eye averages away.

use ndarray::Array2;
use rayon::prelude::*;

use crate::api::*;
use crate::color;
use crate::kinds::gaussian_blur;

pub const KIND: NodeKind = NodeKind {
    name: "color-map",
    version: 2,
    doc: "label every pixel with its nearest palette colour in CIE-Lab (the colour map)",
    inputs: &[
        PortSpec::new("image", PortType::Image, "the photograph"),
        PortSpec::new(
            "palette",
            PortType::Data,
            "the palette node's JSON: {\"colors\": [{\"hex\", \"lab\"?, \"rgb\"?}, ...]}",
        ),
    ],
    outputs: &[PortSpec::new(
        "labels",
        PortType::Labels,
        "per pixel the index of its palette colour, named by its hex code; transparent pixels unlabeled",
    )],
    params: &[
        ParamSpec {
            name: "smooth",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(0.0)),
            unit: "mm",
            doc: "σ of a Gaussian blur (in linear light) of the photo before its pixels take their paint; 0 = none, the thesis",
        },
        ParamSpec {
            name: "sharp_within",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(0.0),
            unit: "L*",
            doc: "with smooth: a pixel keeps its own nearest paint unless it is this much darker than the smoothed photo (0: every pixel takes the smoothed photo's paint)",
        },
        ParamSpec {
            name: "metric",
            ty: ParamType::Choice(&["cie76", "cie94"]),
            default: Default::Choice("cie76"),
            unit: "",
            doc: "the colour difference a pixel takes its nearest paint by: cie76 (the thesis) or cie94 (graphic arts; the pixel's chroma weighs chroma differences down)",
        },
    ],
    run,
};

/// One palette entry as the colour map uses it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Paint {
    pub name: String,
    pub display: [u8; 3],
    pub lab: [f64; 3],
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let image = inputs.image("image")?;
    let paints = parse_palette(inputs.data("palette")?)?;
    let sigma = params
        .length("smooth")?
        .to_px(ctx.scale_for(image.width(), image.height()));
    let metric = if params.choice("metric")? == "cie94" {
        color::delta_e94_squared
    } else {
        color::delta_e76_squared
    };
    let sharp_within = params.float("sharp_within")?;
    let labels = if sigma > 0.0 {
        let seen = gaussian_blur::blur_linear(image, sigma);
        let smooth = color_map_by(&seen, &paints, metric);
        if sharp_within > 0.0 {
            let sharp = color_map_by(image, &paints, metric);
            let seen_l = color::image_lab(&seen);
            let (h, w) = sharp.dim();
            Array2::from_shape_fn((h, w), |(y, x)| match sharp[[y, x]] {
                UNLABELED => UNLABELED,
                l if paints[l as usize].lab[0] < seen_l[[y, x, 0]] as f64 - sharp_within => smooth[[y, x]],
                l => l,
            })
        } else {
            smooth
        }
    } else {
        color_map_by(image, &paints, metric)
    };
    Ok(Outputs::from([(
        "labels",
        Value::Labels(LabelMap {
            labels,
            colors: paints.iter().map(|p| p.display).collect(),
            names: paints.into_iter().map(|p| p.name).collect(),
        }),
    )]))
}

/// The paints of a palette JSON, with a message naming what is missing or malformed.
pub(crate) fn parse_palette(data: &serde_json::Value) -> Result<Vec<Paint>, NodeError> {
    let bad = |what: String| NodeError::new(format!("input \"palette\": {what}"));
    let colors = data
        .get("colors")
        .ok_or_else(|| bad("no \"colors\" field".into()))?
        .as_array()
        .ok_or_else(|| bad("\"colors\" is not a list".into()))?;
    if colors.is_empty() {
        return Err(bad("the palette has no colours".into()));
    }
    colors
        .iter()
        .enumerate()
        .map(|(i, entry)| {
            let field = |name: &str| entry.get(name);
            let hex_value = field("hex").ok_or_else(|| bad(format!("colour {i} has no \"hex\" field")))?;
            let hex = hex_value.as_str().and_then(color::parse_hex).ok_or_else(|| {
                bad(format!(
                    "colour {i}: \"hex\" is {hex_value}, not a colour \"#rrggbb\""
                ))
            })?;
            let display = match field("rgb") {
                None => hex,
                Some(v) => numbers::<3>(v)
                    .filter(|c| c.iter().all(|&x| (0.0..=255.0).contains(&x) && x.fract() == 0.0))
                    .map(|c| c.map(|x| x as u8))
                    .ok_or_else(|| bad(format!("colour {i}: \"rgb\" is {v}, not three integers 0-255")))?,
            };
            let lab = match field("lab") {
                None => color::srgb8_to_lab(display),
                Some(v) => numbers::<3>(v)
                    .ok_or_else(|| bad(format!("colour {i}: \"lab\" is {v}, not three numbers")))?,
            };
            Ok(Paint {
                name: color::to_hex(hex),
                display,
                lab,
            })
        })
        .collect()
}

/// A JSON list of exactly `N` finite numbers.
fn numbers<const N: usize>(v: &serde_json::Value) -> Option<[f64; N]> {
    let list = v.as_array()?;
    if list.len() != N {
        return None;
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(list) {
        *o = x.as_f64().filter(|x| x.is_finite())?;
    }
    Some(out)
}

/// Per pixel the index of the nearest paint in Lab by the squared colour difference
/// `metric(pixel, paint)`; [`UNLABELED`] where fully transparent.
fn color_map_by(image: &Image, paints: &[Paint], metric: fn([f64; 3], [f64; 3]) -> f64) -> Array2<u32> {
    let (h, w, _) = image.rgb.dim();
    let labs: Vec<[f64; 3]> = paints.iter().map(|p| p.lab).collect();
    let mut labels = vec![0u32; h * w];
    if w > 0 {
        labels.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            for (x, out) in row.iter_mut().enumerate() {
                if image.alpha.as_ref().is_some_and(|a| a[[y, x]] <= 0.0) {
                    *out = UNLABELED;
                    continue;
                }
                let px = [0, 1, 2].map(|c| image.rgb[[y, x, c]] as f64);
                let lab = color::srgb_to_lab(px);
                let mut best = 0;
                let mut best_d = f64::INFINITY;
                for (i, &c) in labs.iter().enumerate() {
                    let d = metric(lab, c);
                    if d < best_d {
                        best = i;
                        best_d = d;
                    }
                }
                *out = best as u32;
            }
        });
    }
    Array2::from_shape_vec((h, w), labels).expect("shape matches")
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;
    use serde_json::json;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn image_of(pixels: &[[u8; 3]], w: usize) -> Image {
        let h = pixels.len() / w;
        Image {
            rgb: Array3::from_shape_fn((h, w, 3), |(y, x, c)| pixels[y * w + x][c] as f32 / 255.0),
            alpha: None,
        }
    }

    fn run_map(image: Image, palette: serde_json::Value) -> Result<LabelMap, NodeError> {
        run_map_with(image, palette, &[])
    }

    fn run_map_with(
        image: Image,
        palette: serde_json::Value,
        set: &[(&str, ParamValue)],
    ) -> Result<LabelMap, NodeError> {
        let inputs = Inputs::new(BTreeMap::from([
            ("image", Arc::new(Value::Image(image))),
            ("palette", Arc::new(Value::Data(palette))),
        ]));
        let ctx = Context::default();
        let params = Params::new(
            KIND.params
                .iter()
                .map(|p| (p.name.to_string(), p.default_value().unwrap()))
                .chain(set.iter().map(|(k, v)| (k.to_string(), v.clone())))
                .collect(),
        );
        match (KIND.run)(&inputs, &params, &ctx)?.remove("labels") {
            Some(Value::Labels(l)) => Ok(l),
            other => panic!("unexpected output {other:?}"),
        }
    }

    #[test]
    fn nearest_paint_in_lab() {
        let palette = json!({"colors": [
            {"hex": "#f0f0f0"},
            {"hex": "#c03020"},
            {"hex": "#000000"},
        ]});
        let img = image_of(
            &[
                [255, 255, 255],
                [200, 40, 40],
                [20, 20, 30],
                [240, 240, 240],
                [150, 40, 30],
                [90, 90, 90],
            ],
            3,
        );
        let out = run_map(img, palette).unwrap();
        assert_eq!(out.labels, ndarray::arr2(&[[0, 1, 2], [0, 1, 2]]));
        assert_eq!(out.colors, vec![[240, 240, 240], [192, 48, 32], [0, 0, 0]]);
        assert_eq!(out.names, vec!["#f0f0f0", "#c03020", "#000000"]);
    }

    #[test]
    fn lab_distance_not_rgb_distance() {
        // (0, 200, 0) is 50 from (0, 150, 0) in RGB and 131 from (90, 230, 90); in Lab the
        // lighter, paler green is nearer (ΔE ≈ 19.0 against ≈ 25.3)
        let palette = json!({"colors": [{"hex": "#009600"}, {"hex": "#5ae65a"}]});
        let green = color::srgb8_to_lab([0, 200, 0]);
        let d = |c| color::delta_e76(green, color::srgb8_to_lab(c));
        assert!((d([0, 150, 0]) - 25.30).abs() < 0.01 && (d([90, 230, 90]) - 19.02).abs() < 0.01);
        let out = run_map(image_of(&[[0, 200, 0]], 1), palette).unwrap();
        assert_eq!(out.labels[[0, 0]], 1);
    }

    #[test]
    fn lab_field_takes_precedence_and_rgb_sets_the_display_colour() {
        // the display colour says black, but the centre is white: white pixels go to it
        let palette = json!({"colors": [
            {"hex": "#000000", "rgb": [10, 20, 30], "lab": [100.0, 0.0, 0.0]},
            {"hex": "#808080", "lab": [0.0, 0.0, 0.0]},
        ]});
        let out = run_map(image_of(&[[255, 255, 255], [0, 0, 0]], 2), palette).unwrap();
        assert_eq!(out.labels, ndarray::arr2(&[[0, 1]]));
        assert_eq!(out.colors[0], [10, 20, 30]);
        assert_eq!(out.names[1], "#808080");
    }

    #[test]
    fn ties_go_to_the_first_colour_and_transparent_is_unlabeled() {
        // black is exactly (0, 0, 0) in Lab, so it is exactly 3 from both
        let mut img = image_of(&[[0, 0, 0], [0, 0, 0]], 2);
        let palette_tie = json!({"colors": [
            {"hex": "#000000", "lab": [0.0, 3.0, 0.0]},
            {"hex": "#ffffff", "lab": [0.0, 0.0, -3.0]},
        ]});
        img.alpha = Some(ndarray::arr2(&[[1.0, 0.0]]));
        let out = run_map(img.clone(), palette_tie).unwrap();
        assert_eq!(out.labels, ndarray::arr2(&[[0, UNLABELED]]));
        // in the other order the other colour is first, and wins
        let swapped = json!({"colors": [
            {"hex": "#ffffff", "lab": [0.0, 0.0, -3.0]},
            {"hex": "#000000", "lab": [0.0, 3.0, 0.0]},
        ]});
        let out = run_map(img, swapped).unwrap();
        assert_eq!((out.labels[[0, 0]], out.names[0].as_str()), (0, "#ffffff"));
    }

    #[test]
    fn reads_the_palette_nodes_output() {
        let img = image_of(
            &[
                [250, 250, 250],
                [250, 250, 250],
                [10, 10, 10],
                [200, 0, 0],
                [200, 0, 0],
                [0, 0, 200],
            ],
            3,
        );
        let inputs = Inputs::new(BTreeMap::from([("image", Arc::new(Value::Image(img.clone())))]));
        let params = Params::new(
            super::super::palette::KIND
                .params
                .iter()
                .map(|p| (p.name.to_string(), p.default_value().unwrap()))
                .chain([("k".to_string(), ParamValue::Int(4))])
                .collect(),
        );
        let ctx = Context::default();
        let palette = match (super::super::palette::KIND.run)(&inputs, &params, &ctx)
            .unwrap()
            .remove("palette")
        {
            Some(Value::Data(d)) => d,
            other => panic!("{other:?}"),
        };
        let out = run_map(img, palette.clone()).unwrap();
        // brightest first: white, red, blue, black
        assert_eq!(out.names, ["#fafafa", "#c80000", "#0000c8", "#0a0a0a"]);
        assert_eq!(out.labels, ndarray::arr2(&[[0, 0, 3], [1, 1, 2]]));
    }

    #[test]
    fn malformed_palettes_are_named() {
        let img = image_of(&[[0, 0, 0]], 1);
        let cases = [
            (json!({}), "input \"palette\": no \"colors\" field"),
            (
                json!({"colors": 3}),
                "input \"palette\": \"colors\" is not a list",
            ),
            (
                json!({"colors": []}),
                "input \"palette\": the palette has no colours",
            ),
            (
                json!({"colors": [{"hex": "#000000"}, {"lab": [1, 2, 3]}]}),
                "input \"palette\": colour 1 has no \"hex\" field",
            ),
            (
                json!({"colors": [{"hex": "red"}]}),
                "input \"palette\": colour 0: \"hex\" is \"red\", not a colour \"#rrggbb\"",
            ),
            (
                json!({"colors": [{"hex": "#000000", "lab": [1, 2]}]}),
                "input \"palette\": colour 0: \"lab\" is [1,2], not three numbers",
            ),
            (
                json!({"colors": [{"hex": "#000000", "rgb": [1, 2, 300]}]}),
                "input \"palette\": colour 0: \"rgb\" is [1,2,300], not three integers 0-255",
            ),
        ];
        for (palette, message) in cases {
            assert_eq!(run_map(img.clone(), palette).unwrap_err().message, message);
        }
    }

    #[test]
    fn same_labels_on_any_thread_count() {
        let mut state = 3u64;
        let rgb = Array3::from_shape_fn((57, 41, 3), |_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        });
        let img = Image { rgb, alpha: None };
        let paints = parse_palette(&json!({"colors": [
            {"hex": "#ff0000"}, {"hex": "#00ff00"}, {"hex": "#0000ff"}, {"hex": "#808080"}
        ]}))
        .unwrap();
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| color_map_by(&img, &paints, color::delta_e76_squared))
        };
        let one = on(1);
        assert_eq!(one, on(4));
        for l in 0..4 {
            assert!(one.iter().any(|&v| v == l), "label {l} unused");
        }
    }

    #[test]
    fn cie94_gives_a_dull_dark_orange_the_vivid_paint_of_its_lightness() {
        // a dull brown-orange (L* 33, C* 34) between a vivid red-orange of about its lightness
        // (L* 39, C* 77: CIE76 44, CIE94 18) and a near black (L* 16: CIE76 35, CIE94 21)
        let palette = json!({"colors": [{"hex": "#b41e00"}, {"hex": "#2d2624"}]});
        let gray = image_of(&[[120, 60, 40]], 1);
        assert_eq!(
            run_map(gray.clone(), palette.clone()).unwrap().labels[[0, 0]],
            1,
            "CIE76: the black"
        );
        let by94 = run_map_with(gray, palette, &[("metric", ParamValue::Choice("cie94".into()))]).unwrap();
        assert_eq!(by94.labels[[0, 0]], 0, "CIE94: the red-brown");
    }

    #[test]
    fn smoothing_takes_the_paint_of_the_photo_at_that_scale() {
        // a one-pixel dark line across a light field: its own paint, unless blurred away
        let mut px = vec![[230u8, 230, 230]; 15 * 15];
        for y in 0..15 {
            px[y * 15 + 7] = [20, 20, 20];
        }
        let palette = json!({"colors": [{"hex": "#e6e6e6"}, {"hex": "#141414"}]});
        let sharp = run_map(image_of(&px, 15), palette.clone()).unwrap();
        assert_eq!(sharp.labels[[5, 7]], 1);
        let smooth = run_map_with(
            image_of(&px, 15),
            palette,
            &[("smooth", ParamValue::Length(Length::px(1.5)))],
        )
        .unwrap();
        assert!(smooth.labels.iter().all(|&l| l == 0));
    }

    #[test]
    fn sharp_within_keeps_crisp_shapes_and_drops_dark_threads() {
        // a light field with a one-pixel dark line and a 5 px wide mid-tone band
        let mut px = vec![[230u8, 230, 230]; 15 * 15];
        for y in 0..15 {
            px[y * 15 + 3] = [20, 20, 20];
            for x in 8..13 {
                px[y * 15 + x] = [150, 150, 150];
            }
        }
        let palette = json!({"colors": [{"hex": "#e6e6e6"}, {"hex": "#969696"}, {"hex": "#141414"}]});
        let m = run_map_with(
            image_of(&px, 15),
            palette,
            &[
                ("smooth", ParamValue::Length(Length::px(1.5))),
                ("sharp_within", ParamValue::Float(15.0)),
            ],
        )
        .unwrap();
        assert_ne!(m.labels[[7, 3]], 2, "the dark thread is no spot of black");
        assert_eq!(m.labels[[7, 8]], 1, "the band keeps its crisp edge");
        assert_eq!(m.labels[[7, 7]], 0, "and the field beside it its paint");
    }
}

//! `scribbles`: the user's semantic scribbles (thesis sec. 3.2.1), a PNG drawn over the photo
//! with one flat colour per region, read as a sparse label map for the `crf` node.
//!
//! The PNG is drawn over the photo, at the photo's size or at the size of the file it was
//! loaded from (`load-image` reduces a camera photo to its working resolution, and the user
//! draws on the original). A file of another size but the same aspect (within the half pixel
//! that rounding the reduced size may cost) is labelled at its own size, then resampled to
//! the photo's raster keeping the exact region colours: each photo pixel takes the region
//! drawn on most of the file pixels under it (ties to the region ordered first) and is
//! unlabeled only when none of them is drawn, so a thin stroke is not thinned away; never a
//! blend. A file of another aspect is an error naming it and both sizes. Every distinct opaque colour is one region; pixels
//! of the `blank` colour (white by default, the paper) and transparent pixels (alpha below
//! 128 of 255, so a stroke's soft fringe on a transparent layer counts as not drawn) are
//! [`UNLABELED`]. 16-bit files are rounded to 8 bits per channel first; gray files are
//! gray colours. Colours are compared exactly, so the scribbles must be drawn with a hard
//! brush: an anti-aliased stroke blends its colour with the paper into hundreds of shades,
//! each a region of its own, which `max_regions` catches.
//!
//! Regions are ordered by name: first the colours named in `regions`, sorted by name (byte
//! order), then the unnamed colours sorted by their hex code; an unnamed region is named by
//! its hex code (`"#rrggbb"`). The label map's colours are the scribble colours. JPEG is not
//! accepted (its compression smears colours); the size is checked against the photo and the
//! memory decoding takes against `limits.max_node_memory_mb` (and at most 2 GiB for the
//! decoder) before any pixel is decoded.

use std::collections::{BTreeMap, HashMap};
use std::io::Cursor;

use image::{ImageDecoder, ImageFormat, ImageReader, Limits as DecoderLimits};
use ndarray::Array2;
use rayon::prelude::*;

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "scribbles",
    version: 1,
    doc: "the user's semantic scribbles: a PNG over the photo, one flat colour per region, white or transparent = unlabeled",
    inputs: &[PortSpec::new(
        "image",
        PortType::Image,
        "the photo the scribbles were drawn on (the scribbles are resampled to its size; the aspect is checked)",
    )],
    outputs: &[PortSpec::new(
        "scribbles",
        PortType::Labels,
        "a sparse label map: the scribbled pixels' regions, the rest unlabeled; named regions first (by name), then unnamed ones (by hex)",
    )],
    params: &[
        ParamSpec {
            name: "path",
            ty: ParamType::Painting {
                over: "image",
                colors: "regions",
                blank: "blank",
            },
            default: Default::Required,
            unit: "",
            doc: "a PNG over the photo (its size or the original file's, the same aspect), drawn with a hard brush, one colour per region on white or transparent",
        },
        ParamSpec {
            name: "regions",
            ty: ParamType::ColorTable,
            default: Default::Empty,
            unit: "",
            doc: "names for the scribble colours, e.g. { skin = \"#e0a080\", sky = \"#80c0ff\" }; every named colour must be in the file",
        },
        ParamSpec {
            name: "blank",
            ty: ParamType::Color,
            default: Default::Color([255, 255, 255]),
            unit: "",
            doc: "the colour of pixels that are not scribbled (the paper); transparent pixels are never scribbled",
        },
        ParamSpec {
            name: "max_regions",
            ty: ParamType::Int { min: 2, max: 1000 },
            default: Default::Int(32),
            unit: "regions",
            doc: "the most distinct colours accepted; more means soft (anti-aliased) strokes",
        },
    ],
    run,
};

/// The most memory the PNG decoder may allocate, in bytes.
const MAX_DECODER_BYTES: u64 = 2 << 30;
/// Alpha (0-255) below which a pixel counts as not drawn.
const OPAQUE_FROM: u8 = 128;

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let photo = inputs.image("image")?;
    let file = params.file("path")?;
    let named = params.color_table("regions")?;
    let blank = params.color("blank")?;
    let max_regions = params.int("max_regions")?.max(2) as usize;
    let size = (photo.width(), photo.height());
    let rgba = decode(&file.bytes, size, &ctx.limits)
        .map_err(|why| NodeError::new(format!("scribbles {:?}: {why}", file.path)))?;
    let mut labels = label(&rgba, named, blank, max_regions)
        .map_err(|why| NodeError::new(format!("scribbles {:?}: {why}", file.path)))?;
    if labels.labels.dim() != (size.1, size.0) {
        labels.labels = resample(&labels.labels, size);
    }
    Ok(Outputs::from([("scribbles", Value::Labels(labels))]))
}

/// Whether a `a` raster and a `b` raster (width, height) have the same aspect up to the
/// rounding of reducing the larger to the smaller: some scale `s` takes the larger's width and
/// height each within half a pixel of the smaller's.
fn same_aspect(a: (usize, usize), b: (usize, usize)) -> bool {
    let (small, large) = if a.0 * a.1 <= b.0 * b.1 { (a, b) } else { (b, a) };
    let range = |s: usize, l: usize| ((s as f64 - 0.5) / l as f64, (s as f64 + 0.5) / l as f64);
    let (x0, x1) = range(small.0, large.0);
    let (y0, y1) = range(small.1, large.1);
    x0.max(y0) <= x1.min(y1) + 1e-12
}

/// `labels` resampled to `width` x `height`: each pixel takes the label most of the source
/// pixels under it carry, the lowest on a tie, ignoring [`UNLABELED`] ones; unlabeled only
/// when all of them are. Source pixels partly under it count whole.
fn resample(labels: &Array2<u32>, (width, height): (usize, usize)) -> Array2<u32> {
    let (sh, sw) = labels.dim();
    // the source range [first, last) under target pixel i of n, from m source pixels
    let span = |i: usize, n: usize, m: usize| {
        let first = i * m / n;
        let last = ((i + 1) * m).div_ceil(n).clamp(first + 1, m);
        first..last
    };
    let mut out = vec![UNLABELED; width * height];
    out.par_chunks_mut(width).enumerate().for_each(|(y, row)| {
        let mut counts: Vec<(u32, usize)> = Vec::new();
        for (x, cell) in row.iter_mut().enumerate() {
            counts.clear();
            for sy in span(y, height, sh) {
                for sx in span(x, width, sw) {
                    let l = labels[[sy, sx]];
                    if l == UNLABELED {
                        continue;
                    }
                    match counts.iter_mut().find(|(c, _)| *c == l) {
                        Some((_, n)) => *n += 1,
                        None => counts.push((l, 1)),
                    }
                }
            }
            if let Some(&(l, _)) = counts.iter().max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0))) {
                *cell = l;
            }
        }
    });
    Array2::from_shape_vec((height, width), out).expect("shape matches")
}

/// The decoded scribbles as (height, width) RGBA, after checking the size against `photo`
/// (width, height); or why not (for after "scribbles \"file\": ").
fn decode(bytes: &[u8], photo: (usize, usize), limits: &Limits) -> Result<Array2<[u8; 4]>, String> {
    let mut reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("cannot read the data ({e})"))?;
    match reader.format() {
        Some(ImageFormat::Png) => {}
        Some(ImageFormat::Jpeg) => {
            return Err("it is a JPEG file; scribbles must be a PNG (JPEG smears the colours)".into())
        }
        None if bytes.is_empty() => return Err("the file is empty".into()),
        _ => return Err("it is not a PNG file".into()),
    }
    let max_decoder_bytes = MAX_DECODER_BYTES.min(limits.max_node_bytes());
    let mut decoder_limits = DecoderLimits::default();
    decoder_limits.max_alloc = Some(max_decoder_bytes);
    reader.limits(decoder_limits);
    let decoder = reader
        .into_decoder()
        .map_err(|e| format!("cannot decode the PNG ({e})"))?;
    let (w, h) = decoder.dimensions();
    let (w, h) = (w as usize, h as usize);
    if (w, h) != photo && !same_aspect((w, h), photo) {
        return Err(format!(
            "the scribbles are {w} x {h} px but the photo is {} x {} px, another aspect; draw them on \
             the photo, at its size or at the size of the file it was loaded from",
            photo.0, photo.1
        ));
    }
    // the decoded file, its RGBA copy, the pixel array and the label map
    let decoded_per_px = decoder.total_bytes() / (w as u64 * h as u64).max(1);
    limits
        .check_raster("the scribbles", w as u64, h as u64, decoded_per_px + 12)
        .map_err(|e| e.message)?;
    if decoder.total_bytes() > max_decoder_bytes {
        return Err(format!(
            "decoding would need more than {} MiB of memory",
            max_decoder_bytes >> 20
        ));
    }
    let img = image::DynamicImage::from_decoder(decoder)
        .map_err(|e| format!("cannot decode the PNG ({e})"))?
        .to_rgba8();
    let px: Vec<[u8; 4]> = img.pixels().map(|p| p.0).collect();
    Ok(Array2::from_shape_vec((h, w), px).expect("shape matches"))
}

fn hex([r, g, b]: [u8; 3]) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// The label map of decoded scribbles, or why not.
fn label(
    rgba: &Array2<[u8; 4]>,
    named: &BTreeMap<String, [u8; 3]>,
    blank: [u8; 3],
    max_regions: usize,
) -> Result<LabelMap, String> {
    let drawn = |p: &[u8; 4]| -> Option<[u8; 3]> {
        let c = [p[0], p[1], p[2]];
        (p[3] >= OPAQUE_FROM && c != blank).then_some(c)
    };
    let mut counts: HashMap<[u8; 3], usize> = HashMap::new();
    for p in rgba.iter() {
        if let Some(c) = drawn(p) {
            *counts.entry(c).or_default() += 1;
        }
    }
    if counts.len() > max_regions {
        return Err(format!(
            "they have {} distinct colours, more than max_regions ({max_regions}): soft \
             (anti-aliased) strokes blend each colour with the paper into hundreds of shades; \
             draw the scribbles with a hard brush (no anti-aliasing), one flat colour per region",
            counts.len()
        ));
    }
    // the named regions, by name; a colour named twice or blank is a mistake
    let mut order: Vec<([u8; 3], String)> = Vec::new();
    let mut by_color: BTreeMap<[u8; 3], &str> = BTreeMap::new();
    for (name, &c) in named {
        if c == blank {
            return Err(format!(
                "region {name:?} has the blank colour {}, which marks unscribbled pixels",
                hex(c)
            ));
        }
        if let Some(other) = by_color.insert(c, name) {
            return Err(format!(
                "regions {other:?} and {name:?} have the same colour {}",
                hex(c)
            ));
        }
        if !counts.contains_key(&c) {
            let mut present: Vec<String> = counts.keys().map(|&c| hex(c)).collect();
            present.sort();
            return Err(format!(
                "region {name:?} ({}) is not drawn in the file; its colours are {}",
                hex(c),
                if present.is_empty() {
                    "none".to_string()
                } else {
                    present.join(", ")
                }
            ));
        }
        order.push((c, name.clone()));
    }
    let mut unnamed: Vec<[u8; 3]> = counts
        .keys()
        .copied()
        .filter(|c| !by_color.contains_key(c))
        .collect();
    unnamed.sort();
    order.extend(unnamed.into_iter().map(|c| (c, hex(c))));
    if order.len() < 2 {
        return Err(format!(
            "they have {} region{} ({}), at least two are needed to divide the photo; draw one \
             colour per region on white or transparent",
            order.len(),
            if order.len() == 1 { "" } else { "s" },
            if order.is_empty() {
                "nothing is drawn".to_string()
            } else {
                order[0].1.clone()
            }
        ));
    }
    let index: HashMap<[u8; 3], u32> = order
        .iter()
        .enumerate()
        .map(|(i, (c, _))| (*c, i as u32))
        .collect();
    let labels = rgba.mapv(|p| drawn(&p).map_or(UNLABELED, |c| index[&c]));
    Ok(LabelMap {
        labels,
        colors: order.iter().map(|(c, _)| *c).collect(),
        names: order.into_iter().map(|(_, n)| n).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{ImageEncoder, Rgba};
    use ndarray::Array3;
    use std::sync::Arc;

    fn png(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 4]) -> Vec<u8> {
        let img = image::RgbaImage::from_fn(w, h, |x, y| Rgba(f(x, y)));
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(img.as_raw(), w, h, image::ExtendedColorType::Rgba8)
            .unwrap();
        out
    }

    fn photo(w: usize, h: usize) -> Image {
        Image {
            rgb: Array3::zeros((h, w, 3)),
            alpha: None,
        }
    }

    fn run_with(
        bytes: Vec<u8>,
        size: (usize, usize),
        named: &[(&str, [u8; 3])],
        extra: &[(&str, ParamValue)],
    ) -> Result<LabelMap, NodeError> {
        let inputs = Inputs::new(BTreeMap::from([(
            "image",
            Arc::new(Value::Image(photo(size.0, size.1))),
        )]));
        let mut values = KIND.default_params();
        values.insert(
            "path".into(),
            ParamValue::File(FileInput {
                path: "s.png".into(),
                bytes: Arc::new(bytes),
                hash: String::new(),
            }),
        );
        values.insert(
            "regions".into(),
            ParamValue::ColorTable(named.iter().map(|(n, c)| (n.to_string(), *c)).collect()),
        );
        for (k, v) in extra {
            values.insert(k.to_string(), v.clone());
        }
        let out = (KIND.run)(&inputs, &Params::new(values), &Context::default())?;
        match out.get("scribbles") {
            Some(Value::Labels(l)) => Ok(l.clone()),
            other => panic!("unexpected output {other:?}"),
        }
    }

    const RED: [u8; 4] = [200, 30, 30, 255];
    const SKY: [u8; 4] = [128, 192, 255, 255];
    const GREEN: [u8; 4] = [30, 160, 40, 255];
    const WHITE: [u8; 4] = [255, 255, 255, 255];

    /// Three vertical stripes of colour on white, one transparent row.
    fn three_stripes() -> Vec<u8> {
        png(9, 4, |x, y| match (x, y) {
            (_, 3) => [0, 0, 0, 40],
            (1, _) => RED,
            (4, _) => SKY,
            (7, _) => GREEN,
            _ => WHITE,
        })
    }

    #[test]
    fn named_regions_first_by_name_then_unnamed_by_hex() {
        let l = run_with(
            three_stripes(),
            (9, 4),
            &[("sky", [128, 192, 255]), ("roof", [200, 30, 30])],
            &[],
        )
        .unwrap();
        assert_eq!(l.names, ["roof", "sky", "#1ea028"]);
        assert_eq!(l.colors, [[200, 30, 30], [128, 192, 255], [30, 160, 40]]);
        assert_eq!(l.labels.dim(), (4, 9));
        for y in 0..3 {
            for x in 0..9 {
                let want = match x {
                    1 => 0,
                    4 => 1,
                    7 => 2,
                    _ => UNLABELED,
                };
                assert_eq!(l.labels[[y, x]], want, "({x}, {y})");
            }
        }
        // the transparent row is unlabeled although its colour is black
        assert!(l.labels.row(3).iter().all(|&v| v == UNLABELED));
        // with no names, all by hex: #1ea028 < #80c0ff < #c81e1e
        let l = run_with(three_stripes(), (9, 4), &[], &[]).unwrap();
        assert_eq!(l.names, ["#1ea028", "#80c0ff", "#c81e1e"]);
        assert_eq!(l.labels[[0, 7]], 0);
        assert_eq!(l.labels[[0, 1]], 2);
    }

    #[test]
    fn alpha_threshold_and_blank_colour() {
        // alpha 127 is not drawn, 128 is; a different blank colour frees white to be a region
        let bytes = png(4, 1, |x, _| match x {
            0 => [10, 10, 10, 127],
            1 => [10, 10, 10, 128],
            2 => WHITE,
            _ => [0, 0, 0, 255],
        });
        let l = run_with(bytes.clone(), (4, 1), &[], &[]).unwrap();
        assert_eq!(l.names, ["#000000", "#0a0a0a"]);
        assert_eq!(l.labels.row(0).to_vec(), [UNLABELED, 1, UNLABELED, 0]);
        let l = run_with(bytes, (4, 1), &[], &[("blank", ParamValue::Color([0, 0, 0]))]).unwrap();
        assert_eq!(l.names, ["#0a0a0a", "#ffffff"]);
        assert_eq!(l.labels.row(0).to_vec(), [UNLABELED, 0, 1, UNLABELED]);
    }

    #[test]
    fn another_aspect_names_both_sizes_and_the_file() {
        let e = run_with(three_stripes(), (9, 6), &[], &[]).unwrap_err();
        assert!(e.message.starts_with("scribbles \"s.png\": "), "{e}");
        assert!(
            e.message
                .contains("9 x 4 px but the photo is 9 x 6 px, another aspect"),
            "{e}"
        );
        let e = run_with(three_stripes(), (18, 4), &[], &[]).unwrap_err();
        assert!(e.message.contains("another aspect"), "{e}");
    }

    #[test]
    fn aspect_allows_the_rounding_of_the_working_size() {
        // load-image's 1800 x 1200 -> 800 x 533 and 4240 x 2827 -> 800 x 533, and portrait
        assert!(same_aspect((1800, 1200), (800, 533)));
        assert!(same_aspect((800, 533), (4240, 2827)));
        assert!(same_aspect((533, 800), (1200, 1800)));
        assert!(same_aspect((451, 300), (451, 300)));
        assert!(!same_aspect((1800, 1200), (800, 600)));
        assert!(!same_aspect((1800, 1200), (800, 531)));
        assert!(!same_aspect((1200, 1800), (800, 533)));
    }

    /// A 36 x 24 drawing: the left third red, a 1 px green line at x = 20, a sky block at
    /// the bottom right, the rest white; the top row transparent.
    fn drawing() -> Vec<u8> {
        png(36, 24, |x, y| match (x, y) {
            (_, 0) => [0, 0, 0, 0],
            (0..=11, _) => RED,
            (20, _) => GREEN,
            (24.., 12..) => SKY,
            _ => WHITE,
        })
    }

    #[test]
    fn scribbles_at_the_original_size_are_resampled_keeping_exact_colours() {
        let named = [("roof", [200, 30, 30]), ("sky", [128, 192, 255])];
        let full = run_with(drawing(), (36, 24), &named, &[]).unwrap();
        // the photo at a third of the size: 12 x 8, each pixel over 3 x 3 of the file's
        let l = run_with(drawing(), (12, 8), &named, &[]).unwrap();
        assert_eq!((l.names.clone(), l.colors.clone()), (full.names, full.colors));
        assert_eq!(l.labels.dim(), (8, 12));
        // only the drawing's own labels, none blended
        assert!(l.labels.iter().all(|&v| v == UNLABELED || v < 3));
        for y in 0..8 {
            for x in 0..12 {
                let want = match (x, y) {
                    // the top row covers the transparent row and two red ones
                    (0..=3, _) => 0,
                    // the 1 px line survives the reduction
                    (6, _) => 2,
                    (8.., 4..) => 1,
                    _ => UNLABELED,
                };
                assert_eq!(l.labels[[y, x]], want, "({x}, {y})");
            }
        }
        // a reduction that does not divide: 36 x 24 to 16 x 11 (aspect within the rounding)
        let l = run_with(drawing(), (16, 11), &named, &[]).unwrap();
        assert_eq!(l.labels.dim(), (11, 16));
        assert!(l.labels.iter().all(|&v| v == UNLABELED || v < 3));
        assert!(l.labels.column(0).iter().all(|&v| v == 0));
        assert_eq!(l.labels.column(15).iter().filter(|&&v| v == 1).count(), 6);
        // an enlargement: every pixel takes the one it lies on
        let l = run_with(drawing(), (72, 48), &named, &[]).unwrap();
        for ((y, x), &v) in l.labels.indexed_iter() {
            assert_eq!(v, full.labels[[y / 2, x / 2]], "({x}, {y})");
        }
    }

    #[test]
    fn a_tie_goes_to_the_region_ordered_first() {
        // 4 x 2 to 2 x 1: each cell two red and two sky pixels
        let bytes = png(4, 2, |x, y| if (x + y) % 2 == 0 { RED } else { SKY });
        let l = run_with(
            bytes,
            (2, 1),
            &[("a-sky", [128, 192, 255]), ("b-roof", [200, 30, 30])],
            &[],
        )
        .unwrap();
        assert_eq!(l.labels.row(0).to_vec(), [0, 0]);
    }

    #[test]
    fn fewer_than_two_regions_is_an_error() {
        let one = png(5, 5, |x, _| if x == 2 { RED } else { WHITE });
        let e = run_with(one, (5, 5), &[], &[]).unwrap_err();
        assert!(e.message.contains("1 region (#c81e1e), at least two"), "{e}");
        let none = png(5, 5, |_, _| WHITE);
        let e = run_with(none, (5, 5), &[], &[]).unwrap_err();
        assert!(e.message.contains("0 regions (nothing is drawn)"), "{e}");
    }

    #[test]
    fn a_named_colour_missing_from_the_file_is_named() {
        let e = run_with(three_stripes(), (9, 4), &[("lake", [60, 120, 200])], &[]).unwrap_err();
        assert!(
            e.message
                .contains("region \"lake\" (#3c78c8) is not drawn in the file"),
            "{e}"
        );
        assert!(e.message.contains("#1ea028, #80c0ff, #c81e1e"), "{e}");
        let e = run_with(
            three_stripes(),
            (9, 4),
            &[("a", [200, 30, 30]), ("b", [200, 30, 30])],
            &[],
        )
        .unwrap_err();
        assert!(
            e.message.contains("\"a\" and \"b\" have the same colour #c81e1e"),
            "{e}"
        );
        let e = run_with(three_stripes(), (9, 4), &[("paper", [255, 255, 255])], &[]).unwrap_err();
        assert!(e.message.contains("blank colour"), "{e}");
    }

    #[test]
    fn anti_aliased_strokes_are_caught() {
        // a soft stroke: its edge fades from red to white over many shades
        let soft = png(64, 8, |x, _| {
            let t = (x * 4).min(255) as u8;
            [
                200u8.saturating_add(t / 5),
                30u8.saturating_add(t),
                30u8.saturating_add(t),
                255,
            ]
        });
        let e = run_with(soft, (64, 8), &[], &[]).unwrap_err();
        assert!(e.message.contains("more than max_regions (32)"), "{e}");
        assert!(e.message.contains("hard brush"), "{e}");
    }

    #[test]
    fn jpeg_and_garbage_are_refused() {
        let img = image::RgbImage::from_pixel(8, 8, image::Rgb([200, 30, 30]));
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new(&mut jpeg)
            .write_image(img.as_raw(), 8, 8, image::ExtendedColorType::Rgb8)
            .unwrap();
        let e = run_with(jpeg, (8, 8), &[], &[]).unwrap_err();
        assert!(e.message.contains("JPEG file; scribbles must be a PNG"), "{e}");
        let e = run_with(b"not an image".to_vec(), (8, 8), &[], &[]).unwrap_err();
        assert!(e.message.contains("not a PNG"), "{e}");
    }

    #[test]
    fn sixteen_bit_and_gray_files_are_read() {
        let img = image::ImageBuffer::<image::Luma<u16>, _>::from_fn(6, 2, |x, _| {
            image::Luma([if x < 3 { 0 } else { 0x8080 }])
        });
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(
                native_bytes(img.as_raw()).as_slice(),
                6,
                2,
                image::ExtendedColorType::L16,
            )
            .unwrap();
        let l = run_with(out, (6, 2), &[], &[]).unwrap();
        assert_eq!(l.names, ["#000000", "#808080"]);
        assert_eq!(l.labels.row(1).to_vec(), [0, 0, 0, 1, 1, 1]);
    }

    /// u16 samples as the native-endian bytes the encoder takes.
    fn native_bytes(v: &[u16]) -> Vec<u8> {
        v.iter().flat_map(|s| s.to_ne_bytes()).collect()
    }
}

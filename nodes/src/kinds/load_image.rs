//! `load-image`: decode a PNG or JPEG photo into an sRGB image in [0, 1].
//!
//! 8-bit samples become `v / 255`, 16-bit ones `v / 65535` (every 16-bit level stays
//! distinct); gray is copied to R, G and B; the alpha plane is kept (straight, not
//! premultiplied) only when the file has one. The EXIF orientation, in a JPEG's APP1 segment
//! or a PNG's eXIf chunk, is applied so the image comes out upright. Embedded ICC profiles are
//! not applied: values are taken as sRGB. The header's size is checked against the run's
//! `limits.max_image_pixels` (100 megapixels by default) and the memory decoding and
//! converting would take against `limits.max_node_memory_mb` (and at most 2 GiB for the
//! decoder itself) before any pixel is decoded, so a decompression bomb cannot exhaust the
//! machine.
//!
//! The analysis (palette, DenseCRF, smoothness, shading) is the thesis' at 800 x 600 px, and
//! its cost grows faster than the pixel count (the smoothness solve took 29 s and 2.3 GB on a
//! 1800 x 1200 photo, and had not finished after 5 minutes on 10.7 MP). So the photo comes
//! out at a working resolution: fitted inside `working_width` x `working_height` (800 x 600,
//! the thesis'; the box turned upright for a portrait photo), keeping its aspect
//! (`round(width * s)` x `round(height * s)` for the largest `s <= 1` that fits), never
//! upscaled. `resolution = "full"` keeps the file's pixels. A 12-24 MP camera photo so gives
//! the design of its 800 x 533 version; lengths in mm follow the raster, so every node
//! downstream uses the right pixel lengths. A photo that already fits is passed through
//! unchanged, bit for bit.
//!
//! The blocks need not be that coarse: their edges are cut at the laser's resolution. So a
//! second output, `print`, is the photo at the print's resolution: fitted inside the recipe's
//! `[print]` size with pixels of `print_pitch` (0.14 mm, 7.1 px/mm, by default, ours: 1.8
//! times the thesis' 800 px over 200 mm, about the finest at which a 12 MP photo's whole
//! woodblock pipeline keeps within 10 s on 2 cores; 0.25 mm is the thesis'), by the same
//! area average, never upscaled and never smaller than `image`. The recipes analyse `image` and build the colour map, the edges,
//! shading, details and blocks on `print`, with the water map refined to it
//! (`joint-upsample`), so a camera photo gives the working raster's design with the
//! photo's own edges. Without a `[print]` size, or with `resolution = "full"`, `print` is
//! `image`; so it is for every photo that already fits the working box.
//!
//! Downsampling is an exact area average (a box filter: each output pixel is the mean of the
//! source area it covers, partial pixels weighted by the share covered), computed in linear
//! light (sRGB decoded, averaged, encoded again), as a camera with larger pixels would see the
//! scene: averaged in sRGB values a dark line on a light ground comes out too dark and
//! colour edges too dim. Alpha is averaged plainly and the colours weighted by it
//! (premultiplied), so fully transparent pixels do not tint their neighbours. Each output
//! row is summed in a fixed order, so the result does not depend on the thread count.

use std::io::Cursor;

use image::{DynamicImage, ImageDecoder, ImageError, ImageFormat, ImageReader, Limits as DecoderLimits};
use ndarray::{Array2, Array3};
use rayon::prelude::*;

use crate::api::*;
use crate::color::{linear_to_srgb, srgb_to_linear};

pub const KIND: NodeKind = NodeKind {
    name: "load-image",
    version: 3,
    doc: "decode a PNG or JPEG photo into an sRGB image, upright per its EXIF orientation, at the working resolution (800 x 600 by default)",
    inputs: &[],
    outputs: &[
        PortSpec::new(
            "image",
            PortType::Image,
            "the photo, sRGB values in [0, 1], at the working resolution",
        ),
        PortSpec::new(
            "print",
            PortType::Image,
            "the photo at the print's resolution (pixels of print_pitch on the [print] size, never upscaled, never smaller than image; image itself without a [print] size)",
        ),
    ],
    params: &[
        ParamSpec {
            name: "path",
            ty: ParamType::File,
            default: Default::Required,
            unit: "",
            doc: "the photo, PNG or JPEG, relative to the recipe",
        },
        ParamSpec {
            name: "resolution",
            ty: ParamType::Choice(&["working", "full"]),
            default: Default::Choice("working"),
            unit: "",
            doc: "\"working\": a photo larger than working_width x working_height is reduced to fit (area average in linear light); \"full\": the file's own pixels",
        },
        ParamSpec {
            name: "working_width",
            ty: ParamType::Int { min: 1, max: 100_000 },
            default: Default::Int(800),
            unit: "px",
            doc: "the box's width for a landscape photo (the thesis' 800); the box is turned to lie along the photo, its long side along the photo's long side",
        },
        ParamSpec {
            name: "working_height",
            ty: ParamType::Int { min: 1, max: 100_000 },
            default: Default::Int(600),
            unit: "px",
            doc: "the box's height for a landscape photo (the thesis' 600)",
        },
        ParamSpec {
            name: "print_pitch",
            ty: ParamType::Length { min: 0.01, max: 10.0 },
            default: Default::Length(Length::mm(0.14)),
            unit: "mm",
            doc: "the print output's pixel size on the [print] (ours 0.14 mm, 7.1 px/mm; the thesis' 800 px over 200 mm is 0.25 mm; \"0.5 px\" is half a working pixel); never finer than the file's own pixels",
        },
    ],
    run,
};

/// The most memory the decoder itself may allocate, in bytes, whatever the limits say.
const MAX_DECODER_BYTES: u64 = 2 << 30;

fn run(_inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let file = params.file("path")?;
    let box_size = match params.choice("resolution")? {
        "full" => None,
        _ => Some((
            params.int("working_width")?.max(1) as usize,
            params.int("working_height")?.max(1) as usize,
        )),
    };
    let pitch = params.length("print_pitch")?;
    // the print raster's size for the photo's and the working raster's sizes
    let print_box = |(w, h): (usize, usize), working: (usize, usize)| {
        let print = ctx.print?;
        // the pitch in working pixels, then in mm
        let scale = ctx.scale_for(working.0, working.1);
        let px_per_mm = scale.px_per_mm / pitch.to_px(scale);
        print_size(w, h, print, px_per_mm, working)
    };
    let (image, print) = decode(&file.bytes, &ctx.limits, box_size, print_box)
        .map_err(|why| NodeError::new(format!("cannot decode {:?}: {why}", file.path)))?;
    let print = print.unwrap_or_else(|| image.clone());
    Ok(Outputs::from([
        ("image", Value::Image(image)),
        ("print", Value::Image(print)),
    ]))
}

/// The size of the `print` output for a `width` x `height` photo: fitted inside the print
/// size at `px_per_mm` (`round(width * s)` x `round(height * s)` for the largest `s <= 1`
/// that fits the given sides), but never smaller than the working raster `working`; `None`
/// when that is the working raster itself.
pub fn print_size(
    width: usize,
    height: usize,
    print: PrintSize,
    px_per_mm: f64,
    working: (usize, usize),
) -> Option<(usize, usize)> {
    let sx = print.width_mm.map(|mm| mm * px_per_mm / width as f64);
    let sy = print.height_mm.map(|mm| mm * px_per_mm / height as f64);
    let s = match (sx, sy) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => return None,
    }
    .min(1.0);
    let fit = |n: usize| ((n as f64 * s).round() as usize).clamp(1, n);
    let size = (fit(width), fit(height));
    let larger = size.0 >= working.0 && size.1 >= working.1 && size != working;
    larger.then_some(size)
}

/// The size a `width` x `height` photo is reduced to so it fits inside the box
/// (`box_w` x `box_h`, turned when the photo is taller than wide): `round(width * s)` x
/// `round(height * s)` (at least 1) for the largest `s <= 1` that fits; the photo's own size
/// when it already fits.
pub fn working_size(width: usize, height: usize, (box_w, box_h): (usize, usize)) -> (usize, usize) {
    let (box_w, box_h) = if height > width {
        (box_w.min(box_h), box_w.max(box_h))
    } else {
        (box_w.max(box_h), box_w.min(box_h))
    };
    if width <= box_w && height <= box_h {
        return (width, height);
    }
    let s = (box_w as f64 / width as f64).min(box_h as f64 / height as f64);
    let fit = |n: usize, limit: usize| ((n as f64 * s).round() as usize).clamp(1, limit);
    (fit(width, box_w), fit(height, box_h))
}

fn format_name(format: ImageFormat) -> String {
    match format {
        ImageFormat::Png => "PNG".into(),
        ImageFormat::Jpeg => "JPEG".into(),
        ImageFormat::WebP => "WebP".into(),
        other => other
            .extensions_str()
            .first()
            .map_or_else(|| format!("{other:?}"), |e| e.to_uppercase()),
    }
}

/// The decoded, upright image, or why not (lower case, for after "cannot decode ...: ").
/// With it, when the photo is reduced to the working box, the image at the size `print_box`
/// gives for the upright photo's size and the working size, if any.
fn decode(
    bytes: &[u8],
    limits: &Limits,
    box_size: Option<(usize, usize)>,
    print_box: impl Fn((usize, usize), (usize, usize)) -> Option<(usize, usize)>,
) -> Result<(Image, Option<Image>), String> {
    const SUPPORTED: &str = "load-image reads PNG and JPEG only";
    let mut reader = ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("cannot read the data ({e})"))?;
    let format = match reader.format() {
        Some(f @ (ImageFormat::Png | ImageFormat::Jpeg)) => f,
        Some(other) => return Err(format!("it is a {} file; {SUPPORTED}", format_name(other))),
        None if bytes.is_empty() => return Err("the file is empty".into()),
        None => return Err(format!("it is not a PNG or JPEG file; {SUPPORTED}")),
    };
    let max_decoder_bytes = MAX_DECODER_BYTES.min(limits.max_node_bytes());
    let mut decoder_limits = DecoderLimits::default();
    decoder_limits.max_alloc = Some(max_decoder_bytes);
    // the widest a raster within max_image_pixels can be is max_image_pixels x 1
    let side = u32::try_from(limits.max_image_pixels).unwrap_or(u32::MAX);
    decoder_limits.max_image_width = Some(side);
    decoder_limits.max_image_height = Some(side);
    reader.limits(decoder_limits);
    if format == ImageFormat::Jpeg && !jpeg_is_complete(bytes) {
        // the JPEG decoder fills a cut-off scan with gray instead of failing
        return Err("the JPEG data is truncated (it ends before the end-of-image marker)".into());
    }
    let explain = |e: ImageError| explain(e, format, limits);
    let mut decoder = reader.into_decoder().map_err(explain)?;
    let (w, h) = decoder.dimensions();
    if w == 0 || h == 0 {
        return Err(format!("the image is {w} x {h} px, it has no pixels"));
    }
    // the decoded buffer, up to four f32 samples per pixel while converting, then the image
    // (three f32 planes and an f32 alpha)
    let decoded_per_px = decoder.total_bytes() / (u64::from(w) * u64::from(h)).max(1);
    limits
        .check_raster("the image", w.into(), h.into(), decoded_per_px + 16 + 16)
        .map_err(|e| e.message)?;
    if decoder.total_bytes() > max_decoder_bytes {
        return Err(too_much_memory(max_decoder_bytes));
    }
    let orientation = decoder.orientation().map_err(explain)?;
    let mut img = DynamicImage::from_decoder(decoder).map_err(explain)?;
    img.apply_orientation(orientation);
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (tw, th) = box_size.map_or((w, h), |b| working_size(w, h, b));
    if (tw, th) == (w, h) {
        return Ok((to_image(img), None));
    }
    let image = downsample(&img, tw, th);
    let print = match print_box((w, h), (tw, th)) {
        Some(size) if size == (w, h) => Some(to_image(img)),
        Some((pw, ph)) => Some(downsample(&img, pw, ph)),
        None => None,
    };
    Ok((image, print))
}

fn too_much_memory(max_decoder_bytes: u64) -> String {
    format!(
        "decoding would need more than {} MiB of memory, the limit against decompression bombs",
        max_decoder_bytes >> 20
    )
}

/// Whether the JPEG's first image runs to its end-of-image marker: walks the marker segments
/// by their lengths and each scan's entropy-coded data to the marker after it, so neither an
/// embedded thumbnail's marker nor data after the image (as some cameras append) misleads it.
fn jpeg_is_complete(b: &[u8]) -> bool {
    let mut i = 2; // after SOI
    loop {
        // the next marker: skip anything up to 0xff, then any 0xff fill bytes
        while i < b.len() && b[i] != 0xff {
            i += 1;
        }
        while i < b.len() && b[i] == 0xff {
            i += 1;
        }
        let Some(&marker) = b.get(i) else {
            return false;
        };
        i += 1;
        match marker {
            0xd9 => return true,
            0x00 | 0x01 | 0xd0..=0xd8 => continue,
            _ => {}
        }
        let Some(len) = b
            .get(i..i + 2)
            .map(|l| usize::from(u16::from_be_bytes([l[0], l[1]])))
        else {
            return false;
        };
        i += len.max(2);
        if i > b.len() {
            return false;
        }
        if marker == 0xda {
            // entropy-coded data: runs to a 0xff not followed by a stuffed 0 or a restart marker
            loop {
                match b.get(i..i + 2) {
                    None => return false,
                    Some([0xff, 0x00 | 0xd0..=0xd7]) => i += 2,
                    Some([0xff, 0xff]) => i += 1,
                    Some([0xff, _]) => break,
                    Some(_) => i += 1,
                }
            }
        }
    }
}

/// An `image` error in words, with the decoder's own detail in lower case.
fn explain(e: ImageError, format: ImageFormat, limits: &Limits) -> String {
    let name = format_name(format);
    // lower-case the first letter unless it starts an acronym ("I/O", "CRC")
    let detail = |d: String| {
        let d = d.trim().trim_matches('"').trim_end_matches('.').trim();
        let mut c = d.chars();
        match (c.next(), c.next()) {
            (Some(first), Some(second)) if second.is_lowercase() => first
                .to_lowercase()
                .chain(d[first.len_utf8()..].chars())
                .collect(),
            _ => d.to_string(),
        }
    };
    match e {
        ImageError::Decoding(d) => {
            let why = std::error::Error::source(&d).map_or_else(|| d.to_string(), |s| s.to_string());
            format!("the {name} data is corrupt or truncated ({})", detail(why))
        }
        ImageError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            format!("the {name} data is truncated")
        }
        ImageError::IoError(io) => {
            format!(
                "the {name} data is corrupt or truncated ({})",
                detail(io.to_string())
            )
        }
        ImageError::Limits(l) => match l.kind() {
            image::error::LimitErrorKind::DimensionError => {
                format!(
                    "the image is larger than limits.max_image_pixels ({}) allows",
                    limits.max_image_pixels
                )
            }
            _ => too_much_memory(MAX_DECODER_BYTES.min(limits.max_node_bytes())),
        },
        ImageError::Unsupported(u) => {
            format!("this kind of {name} is not supported ({})", detail(u.to_string()))
        }
        other => detail(other.to_string()),
    }
}

/// The decoded pixels as an [`Image`]: `v / 255` or `v / 65535`, alpha only if present.
fn to_image(img: DynamicImage) -> Image {
    use image::ColorType::*;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let color = img.color();
    let alpha = color.has_alpha();
    let channels = if alpha { 4 } else { 3 };
    let samples: Vec<f32> = match color {
        L8 | La8 | Rgb8 | Rgba8 => {
            let raw = if alpha {
                img.into_rgba8().into_raw()
            } else {
                img.into_rgb8().into_raw()
            };
            raw.into_iter().map(|v| f32::from(v) / 255.0).collect()
        }
        L16 | La16 | Rgb16 | Rgba16 => {
            let raw = if alpha {
                img.into_rgba16().into_raw()
            } else {
                img.into_rgb16().into_raw()
            };
            raw.into_iter().map(|v| f32::from(v) / 65535.0).collect()
        }
        _ => {
            let raw = if alpha {
                img.into_rgba32f().into_raw()
            } else {
                img.into_rgb32f().into_raw()
            };
            raw.into_iter()
                .map(|v| if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) })
                .collect()
        }
    };
    let rgb = Array3::from_shape_fn((h, w, 3), |(y, x, c)| samples[(y * w + x) * channels + c]);
    let alpha = alpha.then(|| Array2::from_shape_fn((h, w), |(y, x)| samples[(y * w + x) * 4 + 3]));
    Image { rgb, alpha }
}

/// Linear light `v` to sRGB-encoded, both kept in [0, 1].
fn to_srgb(v: f64) -> f64 {
    linear_to_srgb(v.clamp(0.0, 1.0)).clamp(0.0, 1.0)
}

/// The area-average taps of reducing `n` samples to `m`: per output sample, the source
/// indices it covers and the share of it each covers (summing to 1).
fn box_taps(n: usize, m: usize) -> Vec<Vec<(usize, f64)>> {
    let scale = n as f64 / m as f64;
    (0..m)
        .map(|i| {
            let (a, b) = (i as f64 * scale, ((i + 1) as f64 * scale).min(n as f64));
            let first = a.floor() as usize;
            let last = (b.ceil() as usize).clamp(first + 1, n);
            (first..last)
                .map(|j| {
                    let cover = b.min(j as f64 + 1.0) - a.max(j as f64);
                    (j, cover.max(0.0) / (b - a))
                })
                .filter(|&(_, wt)| wt > 0.0)
                .collect()
        })
        .collect()
}

/// The decoded samples, interleaved, 3 or 4 (with alpha) per pixel.
enum Samples {
    U8(Vec<u8>),
    U16(Vec<u16>),
    F32(Vec<f32>),
}

/// The photo reduced to `tw` x `th` px by an area average in linear light, colours weighted
/// by alpha when there is one.
fn downsample(img: &DynamicImage, tw: usize, th: usize) -> Image {
    use image::ColorType::*;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let alpha = img.color().has_alpha();
    let channels = if alpha { 4 } else { 3 };
    let samples = match (img.color(), alpha) {
        (L8 | La8 | Rgb8 | Rgba8, true) => Samples::U8(img.to_rgba8().into_raw()),
        (L8 | La8 | Rgb8 | Rgba8, false) => Samples::U8(img.to_rgb8().into_raw()),
        (L16 | La16 | Rgb16 | Rgba16, true) => Samples::U16(img.to_rgba16().into_raw()),
        (L16 | La16 | Rgb16 | Rgba16, false) => Samples::U16(img.to_rgb16().into_raw()),
        (_, true) => Samples::F32(img.to_rgba32f().into_raw()),
        (_, false) => Samples::F32(img.to_rgb32f().into_raw()),
    };
    // per encoded level, its linear light (colour) and its value (alpha)
    let lut = |levels: usize| -> (Vec<f64>, Vec<f64>) {
        let max = (levels - 1) as f64;
        let plain: Vec<f64> = (0..levels).map(|i| i as f64 / max).collect();
        (plain.iter().map(|&v| srgb_to_linear(v)).collect(), plain)
    };
    let (lin8, plain8) = lut(256);
    let (lin16, plain16) = match samples {
        Samples::U16(_) => lut(65536),
        _ => (Vec::new(), Vec::new()),
    };
    // sample `i` of the buffer, channel `c`: linear colour or plain alpha
    let value = |i: usize, c: usize| -> f64 {
        let colour = c < 3;
        match &samples {
            Samples::U8(s) => (if colour { &lin8 } else { &plain8 })[usize::from(s[i])],
            Samples::U16(s) => (if colour { &lin16 } else { &plain16 })[usize::from(s[i])],
            Samples::F32(s) => {
                let v = if s[i].is_nan() {
                    0.0
                } else {
                    f64::from(s[i]).clamp(0.0, 1.0)
                };
                if colour {
                    srgb_to_linear(v)
                } else {
                    v
                }
            }
        }
    };
    let (xs, ys) = (box_taps(w, tw), box_taps(h, th));
    // across: every source row to tw pixels; colours premultiplied by alpha
    let mut across = vec![0.0f64; h * tw * channels];
    across
        .par_chunks_mut(tw * channels)
        .enumerate()
        .for_each(|(y, out)| {
            for (x, taps) in xs.iter().enumerate() {
                let px = &mut out[x * channels..(x + 1) * channels];
                for &(sx, wt) in taps {
                    let base = (y * w + sx) * channels;
                    let a = if alpha { value(base + 3, 3) } else { 1.0 };
                    for (c, v) in px.iter_mut().enumerate().take(3) {
                        *v += wt * a * value(base + c, c);
                    }
                    if alpha {
                        px[3] += wt * a;
                    }
                }
            }
        });
    // down: the rows to th, then back to sRGB
    let mut out = vec![0.0f32; th * tw * channels];
    out.par_chunks_mut(tw * channels)
        .enumerate()
        .for_each(|(y, row)| {
            let mut sum = vec![0.0f64; tw * channels];
            for &(sy, wt) in &ys[y] {
                let src = &across[sy * tw * channels..(sy + 1) * tw * channels];
                for (s, v) in sum.iter_mut().zip(src) {
                    *s += wt * v;
                }
            }
            for (px, acc) in row.chunks_mut(channels).zip(sum.chunks(channels)) {
                let a = if alpha { acc[3] } else { 1.0 };
                for c in 0..3 {
                    // a fully transparent area has no colour to weigh; black, as decoders give
                    let linear = if a > 0.0 { acc[c] / a } else { 0.0 };
                    px[c] = to_srgb(linear) as f32;
                }
                if alpha {
                    px[3] = a.clamp(0.0, 1.0) as f32;
                }
            }
        });
    let rgb = Array3::from_shape_fn((th, tw, 3), |(y, x, c)| out[(y * tw + x) * channels + c]);
    let alpha = alpha.then(|| Array2::from_shape_fn((th, tw), |(y, x)| out[(y * tw + x) * 4 + 3]));
    Image { rgb, alpha }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::codecs::jpeg::JpegEncoder;
    use image::codecs::png::PngEncoder;
    use image::{ExtendedColorType, ImageEncoder};
    use std::sync::Arc;

    fn load(bytes: Vec<u8>) -> Result<Image, NodeError> {
        load_with(bytes, &[])
    }

    /// Loads with the default parameters and `extra` over them.
    fn load_with(bytes: Vec<u8>, extra: &[(&str, ParamValue)]) -> Result<Image, NodeError> {
        Ok(load_both(bytes, extra, None)?.0)
    }

    /// Both outputs, `image` and `print`, printed at `print` (if any).
    fn load_both(
        bytes: Vec<u8>,
        extra: &[(&str, ParamValue)],
        print: Option<PrintSize>,
    ) -> Result<(Image, Image), NodeError> {
        let file = ParamValue::File(FileInput {
            path: "photos/x.png".into(),
            bytes: Arc::new(bytes),
            hash: String::new(),
        });
        let mut set = vec![("path", file)];
        set.extend(extra.iter().cloned());
        let params = KIND.params_with(&set);
        let ctx = Context {
            print,
            ..Context::default()
        };
        let mut out = (KIND.run)(&Inputs::default(), &params, &ctx)?;
        match (out.remove("image"), out.remove("print")) {
            (Some(Value::Image(i)), Some(Value::Image(p))) => Ok((i, p)),
            other => panic!("unexpected outputs {other:?}"),
        }
    }

    fn png(raw: &[u8], w: u32, h: u32, color: ExtendedColorType) -> Vec<u8> {
        let mut out = Vec::new();
        PngEncoder::new(&mut out).write_image(raw, w, h, color).unwrap();
        out
    }

    #[test]
    fn eight_bit_rgb_png() {
        let raw: Vec<u8> = (0..2 * 3 * 3).map(|i| (i * 15) as u8).collect();
        let img = load(png(&raw, 3, 2, ExtendedColorType::Rgb8)).unwrap();
        assert_eq!(img.rgb.dim(), (2, 3, 3));
        assert!(img.alpha.is_none());
        for ((y, x, c), &v) in img.rgb.indexed_iter() {
            assert_eq!(v, raw[(y * 3 + x) * 3 + c] as f32 / 255.0);
        }
    }

    #[test]
    fn sixteen_bit_rgba_png_keeps_precision_and_alpha() {
        // the encoder takes native-endian samples and writes them big-endian
        let values: [u16; 8] = [0, 30000, 30001, 65535, 1, 257, 65534, 40000];
        let raw: Vec<u8> = values.iter().flat_map(|v| v.to_ne_bytes()).collect();
        let img = load(png(&raw, 2, 1, ExtendedColorType::Rgba16)).unwrap();
        assert_eq!(img.rgb.dim(), (1, 2, 3));
        let alpha = img.alpha.expect("rgba has alpha");
        assert_eq!(img.rgb[[0, 0, 1]], 30000.0 / 65535.0);
        assert_ne!(img.rgb[[0, 0, 1]], img.rgb[[0, 0, 2]]);
        assert_eq!(alpha[[0, 0]], 1.0);
        assert_eq!(img.rgb[[0, 1, 0]], 1.0 / 65535.0);
        assert_eq!(img.rgb[[0, 1, 2]], 65534.0 / 65535.0);
        assert_eq!(alpha[[0, 1]], 40000.0 / 65535.0);
    }

    #[test]
    fn gray_pngs_fill_all_three_channels() {
        let img = load(png(&[0, 51, 255, 128], 2, 2, ExtendedColorType::L8)).unwrap();
        assert!(img.alpha.is_none());
        assert_eq!(img.rgb[[0, 1, 0]], 0.2);
        for c in 0..3 {
            assert_eq!(img.rgb[[1, 1, c]], 128.0 / 255.0);
        }
        let raw: Vec<u8> = [1000u16, 65535, 7, 0]
            .iter()
            .flat_map(|v| v.to_ne_bytes())
            .collect();
        let img = load(png(&raw, 2, 1, ExtendedColorType::La16)).unwrap();
        let alpha = img.alpha.expect("gray-alpha has alpha");
        assert_eq!(img.rgb[[0, 0, 2]], 1000.0 / 65535.0);
        assert_eq!(img.rgb[[0, 1, 0]], 7.0 / 65535.0);
        assert_eq!((alpha[[0, 0]], alpha[[0, 1]]), (1.0, 0.0));
    }

    /// A 16 x 8 JPEG, left half red, right half blue.
    fn red_blue_jpeg() -> Vec<u8> {
        let raw: Vec<u8> = (0..8 * 16)
            .flat_map(|i| if i % 16 < 8 { [255, 0, 0] } else { [0, 0, 255] })
            .collect();
        let mut out = Vec::new();
        JpegEncoder::new_with_quality(&mut out, 95)
            .write_image(&raw, 16, 8, ExtendedColorType::Rgb8)
            .unwrap();
        out
    }

    /// A big-endian TIFF header with one IFD holding only the orientation tag.
    fn exif_orientation(orientation: u16) -> Vec<u8> {
        let mut tiff = b"MM\0\x2a\0\0\0\x08".to_vec();
        tiff.extend_from_slice(&1u16.to_be_bytes()); // one entry
        tiff.extend_from_slice(&0x0112u16.to_be_bytes()); // Orientation
        tiff.extend_from_slice(&3u16.to_be_bytes()); // SHORT
        tiff.extend_from_slice(&1u32.to_be_bytes()); // count
        tiff.extend_from_slice(&orientation.to_be_bytes());
        tiff.extend_from_slice(&[0, 0]); // value padding
        tiff.extend_from_slice(&0u32.to_be_bytes()); // no next IFD
        tiff
    }

    /// The JPEG with an APP1 Exif segment inserted right after SOI.
    fn with_exif(jpeg: &[u8], orientation: u16) -> Vec<u8> {
        assert_eq!(&jpeg[..2], &[0xff, 0xd8]);
        let mut payload = b"Exif\0\0".to_vec();
        payload.extend(exif_orientation(orientation));
        let mut out = jpeg[..2].to_vec();
        out.extend_from_slice(&[0xff, 0xe1]);
        out.extend_from_slice(&(payload.len() as u16 + 2).to_be_bytes());
        out.extend(payload);
        out.extend_from_slice(&jpeg[2..]);
        out
    }

    fn is_red(img: &Image, y: usize, x: usize) -> bool {
        img.rgb[[y, x, 0]] > 0.8 && img.rgb[[y, x, 2]] < 0.2
    }
    fn is_blue(img: &Image, y: usize, x: usize) -> bool {
        img.rgb[[y, x, 2]] > 0.8 && img.rgb[[y, x, 0]] < 0.2
    }

    #[test]
    fn jpeg_decodes_upright_per_exif_orientation() {
        let plain = load(red_blue_jpeg()).unwrap();
        assert_eq!(plain.rgb.dim(), (8, 16, 3));
        assert!(plain.alpha.is_none());
        assert!(is_red(&plain, 4, 1) && is_blue(&plain, 4, 14));

        // 6: the camera was turned clockwise; rotate 90 degrees clockwise, left becomes top
        let rotated = load(with_exif(&red_blue_jpeg(), 6)).unwrap();
        assert_eq!(rotated.rgb.dim(), (16, 8, 3));
        assert!(is_red(&rotated, 1, 4) && is_blue(&rotated, 14, 4));

        // 8: rotate 90 degrees counter-clockwise, left becomes bottom
        let rotated = load(with_exif(&red_blue_jpeg(), 8)).unwrap();
        assert_eq!(rotated.rgb.dim(), (16, 8, 3));
        assert!(is_blue(&rotated, 1, 4) && is_red(&rotated, 14, 4));

        // 2: mirrored left-right, same size
        let mirrored = load(with_exif(&red_blue_jpeg(), 2)).unwrap();
        assert_eq!(mirrored.rgb.dim(), (8, 16, 3));
        assert!(is_blue(&mirrored, 4, 1) && is_red(&mirrored, 4, 14));
    }

    #[test]
    fn png_exif_orientation_is_applied() {
        // 3 x 1 gray ramp, orientation 6 (90 degrees clockwise): becomes 1 x 3, top to bottom
        let mut out = Vec::new();
        let mut enc = PngEncoder::new(&mut out);
        enc.set_exif_metadata(exif_orientation(6)).unwrap();
        enc.write_image(&[0, 100, 200], 3, 1, ExtendedColorType::L8)
            .unwrap();
        let img = load(out).unwrap();
        assert_eq!(img.rgb.dim(), (3, 1, 3));
        let column: Vec<f32> = (0..3).map(|y| img.rgb[[y, 0, 0]]).collect();
        assert_eq!(column, [0.0, 100.0 / 255.0, 200.0 / 255.0]);
    }

    #[test]
    fn truncated_files_are_errors_naming_the_file() {
        let raw: Vec<u8> = (0..64 * 64 * 3).map(|i| (i * 7 % 251) as u8).collect();
        let full = png(&raw, 64, 64, ExtendedColorType::Rgb8);
        for cut in [full.len() / 2, full.len() - 20, 40] {
            let err = load(full[..cut].to_vec()).unwrap_err();
            assert!(
                err.message
                    .starts_with("cannot decode \"photos/x.png\": the PNG data"),
                "{}",
                err.message
            );
        }
        let jpeg = red_blue_jpeg();
        // cut in the headers, and in the scan data (which the decoder alone would accept)
        for cut in [jpeg.len() / 3, jpeg.len() - 10, jpeg.len() - 2, 3] {
            let err = load(jpeg[..cut].to_vec()).unwrap_err();
            assert!(
                err.message
                    .starts_with("cannot decode \"photos/x.png\": the JPEG data"),
                "{}",
                err.message
            );
        }
        // data after the end-of-image marker, as some cameras append, is fine
        let mut trailer = jpeg.clone();
        trailer.extend_from_slice(b"\xff\xd8 trailing metadata \xff\xda\x00");
        assert_eq!(load(trailer).unwrap(), load(jpeg.clone()).unwrap());
        // an embedded end-of-image marker (as in an EXIF thumbnail) does not hide a cut
        let mut app = vec![0xff, 0xd8, 0xff, 0xe1, 0x00, 0x06, 0xff, 0xd9, 0x00, 0x00];
        app.extend_from_slice(&jpeg[2..jpeg.len() - 2]);
        assert!(load(app.clone()).unwrap_err().message.contains("truncated"));
        app.extend_from_slice(&[0xff, 0xd9]);
        assert_eq!(load(app).unwrap(), load(jpeg).unwrap());
    }

    #[test]
    fn other_formats_are_refused_by_name() {
        let err = load(b"GIF89a\x01\0\x01\0\0\0\0;".to_vec()).unwrap_err();
        assert_eq!(
            err.message,
            "cannot decode \"photos/x.png\": it is a GIF file; load-image reads PNG and JPEG only"
        );
        let err = load(b"hello, this is text".to_vec()).unwrap_err();
        assert!(err.message.contains("not a PNG or JPEG file"), "{}", err.message);
        let err = load(Vec::new()).unwrap_err();
        assert!(err.message.ends_with("the file is empty"), "{}", err.message);
    }

    fn crc32(bytes: &[u8]) -> u32 {
        let mut crc = !0u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    (crc >> 1) ^ 0xedb8_8320
                } else {
                    crc >> 1
                };
            }
        }
        !crc
    }

    #[test]
    fn decompression_bombs_are_refused_before_decoding() {
        // a tiny PNG whose header claims 20000 x 20000 px
        let mut bomb = png(&[0; 3], 1, 1, ExtendedColorType::Rgb8);
        // signature (8), length (4), "IHDR" (4), then width and height
        bomb[16..20].copy_from_slice(&20000u32.to_be_bytes());
        bomb[20..24].copy_from_slice(&20000u32.to_be_bytes());
        let crc = crc32(&bomb[12..29]);
        bomb[29..33].copy_from_slice(&crc.to_be_bytes());
        let err = load(bomb).unwrap_err();
        assert_eq!(
            err.message,
            "cannot decode \"photos/x.png\": the image is 20000 x 20000 px (400000000 pixels), more than limits.max_image_pixels (100000000)"
        );
    }

    fn working_box(w: i64, h: i64) -> [(&'static str, ParamValue); 2] {
        [
            ("working_width", ParamValue::Int(w)),
            ("working_height", ParamValue::Int(h)),
        ]
    }

    #[test]
    fn working_size_fits_the_box_keeps_the_aspect_and_never_upscales() {
        let thesis = (800, 600);
        // the blackbird and its 12 MP upscale give the same working raster
        assert_eq!(working_size(1800, 1200, thesis), (800, 533));
        assert_eq!(working_size(4240, 2827, thesis), (800, 533));
        assert_eq!(working_size(4000, 3000, thesis), (800, 600));
        assert_eq!(working_size(6000, 3375, thesis), (800, 450));
        // the box is turned for a portrait photo, whichever way the recipe writes it
        assert_eq!(working_size(1200, 1800, thesis), (533, 800));
        assert_eq!(working_size(3000, 4000, (600, 800)), (600, 800));
        assert_eq!(working_size(4000, 3000, (600, 800)), (800, 600));
        // a square photo fits the short side
        assert_eq!(working_size(1000, 1000, thesis), (600, 600));
        // photos that fit are kept as they are: the repository's photos
        for size in [
            (451, 300),
            (640, 427),
            (512, 512),
            (600, 400),
            (800, 600),
            (300, 451),
        ] {
            assert_eq!(working_size(size.0, size.1, thesis), size);
        }
        // a panorama keeps at least a pixel
        assert_eq!(working_size(100_000, 10, thesis), (800, 1));
    }

    #[test]
    fn print_size_fits_the_print_at_the_pitch_never_above_the_photo() {
        let wide = |mm| PrintSize {
            width_mm: Some(mm),
            height_mm: None,
        };
        // a 12 MP photo printed 200 mm wide at 7 px/mm: 1400 px across
        assert_eq!(
            print_size(4240, 2829, wide(200.0), 7.0, (800, 534)),
            Some((1400, 934))
        );
        // both sides given: the tighter one decides
        let both = PrintSize {
            width_mm: Some(200.0),
            height_mm: Some(100.0),
        };
        assert_eq!(print_size(4000, 3000, both, 7.0, (800, 600)), Some((933, 700)));
        // never upscaled: a finer pitch than the photo's gives its own pixels
        assert_eq!(
            print_size(1800, 1200, wide(200.0), 20.0, (800, 533)),
            Some((1800, 1200))
        );
        // a photo that fits the working box: the working raster itself, so no print output
        assert_eq!(print_size(640, 427, wide(200.0), 7.0, (640, 427)), None);
        // a pitch coarser than the working raster's, or no print size: none either
        assert_eq!(print_size(4240, 2829, wide(200.0), 2.0, (800, 534)), None);
        let none = PrintSize {
            width_mm: None,
            height_mm: None,
        };
        assert_eq!(print_size(4240, 2829, none, 7.0, (800, 534)), None);
    }

    #[test]
    fn print_is_the_photo_at_the_pitch_as_a_working_box_of_its_size_would_give() {
        let big = blocky(96, 64);
        let small = working_box(24, 20);
        // 24 px of working raster over 12 mm (2 px/mm); pixels of 0.25 mm: 48 x 32
        let print = Some(PrintSize {
            width_mm: Some(12.0),
            height_mm: None,
        });
        let mut set = small.to_vec();
        set.push(("print_pitch", ParamValue::Length(Length::mm(0.25))));
        let (image, fine) = load_both(big.clone(), &set, print).unwrap();
        assert_eq!(image.rgb.dim(), (16, 24, 3));
        assert_eq!(fine.rgb.dim(), (32, 48, 3));
        // the same area average as a working box of that size, bit for bit
        assert_eq!(fine, load_with(big.clone(), &working_box(48, 32)).unwrap());
        // the pitch in working pixels: half a pixel is the same raster
        set.pop();
        set.push(("print_pitch", ParamValue::Length(Length::px(0.5))));
        assert_eq!(load_both(big.clone(), &set, print).unwrap().1, fine);
        // without a print size, or with resolution = "full", print is image
        let (image, same) = load_both(big.clone(), &set, None).unwrap();
        assert_eq!(image, same);
        set.push(("resolution", ParamValue::Choice("full".into())));
        let (image, same) = load_both(big, &set, print).unwrap();
        assert_eq!((image.rgb.dim(), &image), (same.rgb.dim(), &same));
    }

    /// A `w` x `h` RGB PNG, each 4 x 4 block one colour (from its position).
    fn blocky(w: u32, h: u32) -> Vec<u8> {
        let raw: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                let (x, y) = (i % w / 4, i / w / 4);
                [
                    (x * 37 % 256) as u8,
                    (y * 53 % 256) as u8,
                    ((x + y) * 29 % 256) as u8,
                ]
            })
            .collect();
        png(&raw, w, h, ExtendedColorType::Rgb8)
    }

    #[test]
    fn a_large_photo_is_reduced_to_the_working_box_full_keeps_it() {
        let big = blocky(64, 48);
        let small = load_with(big.clone(), &working_box(16, 12)).unwrap();
        assert_eq!(small.rgb.dim(), (12, 16, 3));
        // each output pixel covers one flat 4 x 4 block: its colour comes back
        let full = load_with(big.clone(), &[("resolution", ParamValue::Choice("full".into()))]).unwrap();
        assert_eq!(full.rgb.dim(), (48, 64, 3));
        for ((y, x, c), &v) in small.rgb.indexed_iter() {
            let want = full.rgb[[y * 4 + 1, x * 4 + 2, c]];
            assert!((v - want).abs() < 1e-5, "({x}, {y}, {c}): {v} vs {want}");
        }
        // the default box is larger than the photo: nothing changes, bit for bit
        assert_eq!(load(big.clone()).unwrap(), full);
        // full ignores the box
        let mut set = working_box(16, 12).to_vec();
        set.push(("resolution", ParamValue::Choice("full".into())));
        assert_eq!(load_with(big, &set).unwrap(), full);
        // a portrait photo goes in the turned box
        let tall = load_with(blocky(48, 64), &working_box(16, 12)).unwrap();
        assert_eq!(tall.rgb.dim(), (16, 12, 3));
    }

    #[test]
    fn downsampling_averages_area_in_linear_light() {
        // black and white halves: the mean light is 0.5, sRGB 0.735 (not 0.5)
        let img = load_with(
            png(&[0, 255, 0, 255], 2, 2, ExtendedColorType::L8),
            &working_box(1, 1),
        )
        .unwrap();
        assert_eq!(img.rgb.dim(), (1, 1, 3));
        assert!(
            (img.rgb[[0, 0, 0]] - 0.735_357).abs() < 1e-5,
            "{}",
            img.rgb[[0, 0, 0]]
        );
        // 3 px to 2: the middle pixel is split half and half
        let img = load_with(png(&[0, 255, 0], 3, 1, ExtendedColorType::L8), &working_box(2, 1)).unwrap();
        assert_eq!(img.rgb.dim(), (1, 2, 3));
        let third = to_srgb(1.0 / 3.0) as f32;
        assert!((img.rgb[[0, 0, 1]] - third).abs() < 1e-6 && (img.rgb[[0, 1, 2]] - third).abs() < 1e-6);
        // a transparent red pixel does not tint its opaque blue neighbour; alpha is the mean
        let raw = [255, 0, 0, 0, 0, 0, 255, 255];
        let img = load_with(png(&raw, 2, 1, ExtendedColorType::Rgba8), &working_box(1, 1)).unwrap();
        assert_eq!(img.rgb.iter().copied().collect::<Vec<_>>(), [0.0, 0.0, 1.0]);
        assert_eq!(img.alpha.unwrap()[[0, 0]], 0.5);
        // 16-bit samples keep their precision through the average
        let raw: Vec<u8> = (0..16u16).flat_map(|i| (30000 + i / 8).to_ne_bytes()).collect();
        let img = load_with(png(&raw, 4, 4, ExtendedColorType::L16), &working_box(2, 2)).unwrap();
        assert_eq!(img.rgb.dim(), (2, 2, 3));
        assert!(img.rgb[[0, 0, 0]] < img.rgb[[1, 0, 0]]);
        assert!((img.rgb[[0, 0, 0]] - 30000.0 / 65535.0).abs() < 1e-6);
    }

    #[test]
    fn downsampling_does_not_depend_on_the_thread_count() {
        let raw: Vec<u8> = (0..301 * 207 * 3).map(|i| (i * 7919 % 251) as u8).collect();
        let bytes = png(&raw, 301, 207, ExtendedColorType::Rgb8);
        let with = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| load_with(bytes.clone(), &working_box(97, 50)).unwrap())
        };
        let one = with(1);
        assert_eq!(one.rgb.dim(), (50, 73, 3));
        assert_eq!(one, with(3));
    }

    #[test]
    fn path_is_a_required_file() {
        let spec = KIND.param("path").unwrap();
        assert!(matches!(spec.ty, ParamType::File));
        assert!(spec.default_value().is_none());
    }
}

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

use std::io::Cursor;

use image::{DynamicImage, ImageDecoder, ImageError, ImageFormat, ImageReader, Limits as DecoderLimits};
use ndarray::{Array2, Array3};

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "load-image",
    version: 1,
    doc: "decode a PNG or JPEG photo into an sRGB image, upright per its EXIF orientation",
    inputs: &[],
    outputs: &[PortSpec::new(
        "image",
        PortType::Image,
        "the photo, sRGB values in [0, 1]",
    )],
    params: &[ParamSpec {
        name: "path",
        ty: ParamType::File,
        default: Default::Required,
        unit: "",
        doc: "the photo, PNG or JPEG, relative to the recipe",
    }],
    run,
};

/// The most memory the decoder itself may allocate, in bytes, whatever the limits say.
const MAX_DECODER_BYTES: u64 = 2 << 30;

fn run(_inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let file = params.file("path")?;
    let image = decode(&file.bytes, &ctx.limits)
        .map_err(|why| NodeError::new(format!("cannot decode {:?}: {why}", file.path)))?;
    Ok(Outputs::from([("image", Value::Image(image))]))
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
fn decode(bytes: &[u8], limits: &Limits) -> Result<Image, String> {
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
    Ok(to_image(img))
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

#[cfg(test)]
mod tests {
    use super::*;
    use image::codecs::jpeg::JpegEncoder;
    use image::codecs::png::PngEncoder;
    use image::{ExtendedColorType, ImageEncoder};
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn load(bytes: Vec<u8>) -> Result<Image, NodeError> {
        let params = Params::new(BTreeMap::from([(
            "path".to_string(),
            ParamValue::File(FileInput {
                path: "photos/x.png".into(),
                bytes: Arc::new(bytes),
                hash: String::new(),
            }),
        )]));
        let ctx = Context::default();
        match (KIND.run)(&Inputs::default(), &params, &ctx)?.remove("image") {
            Some(Value::Image(i)) => Ok(i),
            other => panic!("unexpected output {other:?}"),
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

    #[test]
    fn path_is_a_required_file() {
        let spec = KIND.param("path").unwrap();
        assert!(matches!(spec.ty, ParamType::File));
        assert!(spec.default_value().is_none());
    }
}

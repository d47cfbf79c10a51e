//! The canonical byte encoding of values: what the store keeps and what output hashes cover.
//! The same value always encodes to the same bytes, on every machine.

use ndarray::{Array2, Array3};

use crate::api::{Document, Image, LabelMap, Layer, Mesh, Value};

const MAGIC: &[u8; 4] = b"SFV2";

/// The largest mask the decoder accepts (pixels): a run-length header cannot make it
/// allocate more than this.
const MAX_MASK_PIXELS: u64 = 1 << 31;

/// The largest run-length coded image the decoder accepts (pixels; 12 bytes each decoded).
const MAX_IMAGE_PIXELS: u64 = 1 << 28;

/// A stored value that cannot be decoded.
#[derive(Debug, thiserror::Error)]
#[error("undecodable value: {0}")]
pub struct DecodeError(String);

fn err(msg: &str) -> DecodeError {
    DecodeError(msg.to_string())
}

/// Encodes a value canonically.
pub fn encode(value: &Value) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(MAGIC);
    match value {
        Value::Image(img) => {
            if !put_8bit_image(&mut out, img) {
                out.push(1);
                let (h, w, _) = img.rgb.dim();
                put_dims(&mut out, h, w);
                out.push(img.alpha.is_some() as u8);
                put_f32s(&mut out, img.rgb.iter());
                if let Some(a) = &img.alpha {
                    put_f32s(&mut out, a.iter());
                }
            }
        }
        Value::Map(m) => {
            out.push(2);
            put_dims(&mut out, m.dim().0, m.dim().1);
            put_f32s(&mut out, m.iter());
        }
        Value::Mask(m) => {
            out.push(3);
            put_mask(&mut out, m);
        }
        Value::Labels(l) => {
            out.push(4);
            put_dims(&mut out, l.labels.dim().0, l.labels.dim().1);
            out.extend_from_slice(&(l.colors.len() as u32).to_le_bytes());
            for c in &l.colors {
                out.extend_from_slice(c);
            }
            out.extend_from_slice(&(l.names.len() as u32).to_le_bytes());
            for name in &l.names {
                out.extend_from_slice(&(name.len() as u32).to_le_bytes());
                out.extend_from_slice(name.as_bytes());
            }
            for v in l.labels.iter() {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        Value::Data(d) => {
            out.push(5);
            out.extend(serde_json::to_vec(d).expect("json values always serialize"));
        }
        Value::Vector(s) => {
            out.push(6);
            out.extend_from_slice(s.as_bytes());
        }
        Value::Document(d) => {
            out.push(7);
            out.extend_from_slice(&(d.extension.len() as u32).to_le_bytes());
            out.extend_from_slice(d.extension.as_bytes());
            out.extend_from_slice(&d.bytes);
        }
        Value::Mesh(m) => {
            out.push(8);
            out.extend_from_slice(&(m.vertices.len() as u64).to_le_bytes());
            out.extend_from_slice(&(m.triangles.len() as u64).to_le_bytes());
            out.extend_from_slice(&(m.part_names.len() as u32).to_le_bytes());
            for name in &m.part_names {
                out.extend_from_slice(&(name.len() as u32).to_le_bytes());
                out.extend_from_slice(name.as_bytes());
            }
            put_f32s(&mut out, m.vertices.iter().flatten());
            for t in m.triangles.iter().flatten().chain(&m.triangle_parts) {
                out.extend_from_slice(&t.to_le_bytes());
            }
        }
        Value::Layers(layers) => {
            out.push(9);
            out.extend_from_slice(&(layers.len() as u32).to_le_bytes());
            for l in layers {
                out.extend_from_slice(&(l.name.len() as u32).to_le_bytes());
                out.extend_from_slice(l.name.as_bytes());
                let meta = serde_json::to_vec(&l.meta).expect("json values always serialize");
                out.extend_from_slice(&(meta.len() as u32).to_le_bytes());
                out.extend_from_slice(&meta);
                put_mask(&mut out, &l.mask);
            }
        }
    }
    out
}

fn put_dims(out: &mut Vec<u8>, h: usize, w: usize) {
    out.extend_from_slice(&(h as u64).to_le_bytes());
    out.extend_from_slice(&(w as u64).to_le_bytes());
}

/// The bits of `k / 255` as an `f32`, for every 8-bit level `k`: what tag 10 decodes to.
fn level_bits() -> &'static [u32; 256] {
    static LEVELS: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    LEVELS.get_or_init(|| std::array::from_fn(|k| (k as f32 / 255.0).to_bits()))
}

/// The 8-bit level whose `k / 255` is exactly `v`, bit for bit (`None` for any other value).
fn exact_level(v: f32, levels: &[u32; 256]) -> Option<u8> {
    let k = (v * 255.0).round();
    if !(0.0..=255.0).contains(&k) {
        return None;
    }
    (levels[k as usize] == v.to_bits()).then_some(k as u8)
}

/// An image whose every channel is exactly an 8-bit level `k / 255` (pictures, masks shown
/// black on white, decoded photos) as tag 10: its dimensions, whether it has alpha, and
/// runs of equal pixels as (LEB128 length, 3 or 4 levels). Lossless: `false`, with nothing
/// written, when any value is not such a level. A 300 dpi sheet picture is then some
/// kilobytes instead of 100 MB of `f32`.
fn put_8bit_image(out: &mut Vec<u8>, img: &Image) -> bool {
    let (h, w, c) = img.rgb.dim();
    if c != 3 || img.alpha.as_ref().is_some_and(|a| a.dim() != (h, w)) {
        return false;
    }
    let levels = level_bits();
    let rgb = img.rgb.as_standard_layout();
    let alpha = img.alpha.as_ref().map(|a| a.as_standard_layout());
    let rgb = rgb.as_slice().expect("standard layout");
    let alpha = alpha.as_ref().map(|a| a.as_slice().expect("standard layout"));
    let start = out.len();
    out.push(10);
    put_dims(out, h, w);
    out.push(alpha.is_some() as u8);
    // the current run: its pixel's bits and levels, and its length. A pixel bit-identical to
    // the one before continues it (most of a picture) without being converted
    let mut current: Option<([u32; 4], [u8; 4])> = None;
    let mut run = 0u64;
    for (i, p) in rgb.chunks_exact(3).enumerate() {
        let bits = [
            p[0].to_bits(),
            p[1].to_bits(),
            p[2].to_bits(),
            alpha.map_or(0, |a| a[i].to_bits()),
        ];
        if current.is_some_and(|(b, _)| b == bits) {
            run += 1;
            continue;
        }
        let mut px = [0u8; 4];
        for (slot, &v) in px.iter_mut().zip(p.iter().chain(alpha.map(|a| &a[i]))) {
            match exact_level(v, levels) {
                Some(k) => *slot = k,
                None => {
                    out.truncate(start);
                    return false;
                }
            }
        }
        // different bits are different levels: `k / 255` is one value per level
        if let Some((_, q)) = current {
            put_pixel_run(out, run, &q, alpha.is_some());
        }
        current = Some((bits, px));
        run = 1;
    }
    if let Some((_, q)) = current {
        put_pixel_run(out, run, &q, alpha.is_some());
    }
    true
}

fn put_pixel_run(out: &mut Vec<u8>, run: u64, px: &[u8; 4], alpha: bool) {
    put_varint(out, run);
    out.extend_from_slice(&px[..if alpha { 4 } else { 3 }]);
}

/// A mask as its dimensions and the lengths of its alternating runs in row-major order,
/// starting with a run of false (empty when the first pixel is true), as LEB128 varints.
/// Tactile sheets and woodblocks are mostly long runs, so this is tens to thousands of
/// times smaller than a byte per pixel.
fn put_mask(out: &mut Vec<u8>, m: &Array2<bool>) {
    put_dims(out, m.dim().0, m.dim().1);
    let m = m.as_standard_layout();
    let pixels = m.as_slice().expect("standard layout");
    let (mut current, mut at) = (false, 0usize);
    loop {
        let end = run_end(pixels, at, current);
        put_varint(out, (end - at) as u64);
        if end == pixels.len() {
            return;
        }
        current = !current;
        at = end;
    }
}

/// Where the run of `v` starting at `from` ends: compared 64 pixels at a time (a memcmp)
/// while the run lasts, since a sheet's runs are mostly thousands of pixels long.
fn run_end(pixels: &[bool], from: usize, v: bool) -> usize {
    const BLOCK: usize = 64;
    let same = [v; BLOCK];
    let mut i = from;
    while i + BLOCK <= pixels.len() && pixels[i..i + BLOCK] == same {
        i += BLOCK;
    }
    while i < pixels.len() && pixels[i] == v {
        i += 1;
    }
    i
}

fn put_varint(out: &mut Vec<u8>, mut v: u64) {
    loop {
        let byte = (v & 0x7f) as u8;
        v >>= 7;
        if v == 0 {
            out.push(byte);
            return;
        }
        out.push(byte | 0x80);
    }
}

fn put_f32s<'a>(out: &mut Vec<u8>, values: impl Iterator<Item = &'a f32>) {
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        if self.bytes.len() < n {
            return Err(err("truncated"));
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Ok(head)
    }
    fn u8(&mut self) -> Result<u8, DecodeError> {
        Ok(self.take(1)?[0])
    }
    fn u64(&mut self) -> Result<u64, DecodeError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn string(&mut self) -> Result<String, DecodeError> {
        let len = self.u32()? as usize;
        let s = std::str::from_utf8(self.take(len)?).map_err(|_| err("a name is not utf-8"))?;
        Ok(s.to_string())
    }
    fn u32s(&mut self, n: usize) -> Result<Vec<u32>, DecodeError> {
        self.words(n, u32::from_le_bytes)
    }
    fn u32(&mut self) -> Result<u32, DecodeError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn dims(&mut self) -> Result<(usize, usize), DecodeError> {
        let h = u64::from_le_bytes(self.take(8)?.try_into().unwrap());
        let w = u64::from_le_bytes(self.take(8)?.try_into().unwrap());
        let n = h.checked_mul(w).ok_or_else(|| err("dimensions overflow"))?;
        if n > self.bytes.len() as u64 {
            return Err(err("dimensions larger than the data"));
        }
        Ok((h as usize, w as usize))
    }
    fn varint(&mut self) -> Result<u64, DecodeError> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = self.u8()?;
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err(err("run length too long"))
    }
    /// A mask written by `put_mask`.
    fn mask(&mut self) -> Result<Array2<bool>, DecodeError> {
        let h = self.u64()?;
        let w = self.u64()?;
        let n = h.checked_mul(w).ok_or_else(|| err("dimensions overflow"))?;
        if n > MAX_MASK_PIXELS {
            return Err(err("mask larger than the decoder accepts"));
        }
        let mut pixels = Vec::with_capacity(n as usize);
        let (mut current, mut first) = (false, true);
        while first || (pixels.len() as u64) < n {
            let run = self.varint()?;
            if run == 0 && !first {
                return Err(err("empty run in a mask"));
            }
            if pixels.len() as u64 + run > n {
                return Err(err("mask runs longer than the mask"));
            }
            pixels.resize(pixels.len() + run as usize, current);
            current = !current;
            first = false;
        }
        Array2::from_shape_vec((h as usize, w as usize), pixels).map_err(|_| err("bad mask shape"))
    }
    fn f32s(&mut self, n: usize) -> Result<Vec<f32>, DecodeError> {
        self.words(n, f32::from_le_bytes)
    }
    /// `n` little-endian 4-byte words, each read by `from`.
    fn words<T>(&mut self, n: usize, from: fn([u8; 4]) -> T) -> Result<Vec<T>, DecodeError> {
        let raw = self.take(n.checked_mul(4).ok_or_else(|| err("size overflow"))?)?;
        Ok(raw.chunks_exact(4).map(|c| from(c.try_into().unwrap())).collect())
    }
    fn finish(&self) -> Result<(), DecodeError> {
        if self.bytes.is_empty() {
            Ok(())
        } else {
            Err(err("trailing bytes"))
        }
    }
}

/// Decodes bytes written by [`encode`].
pub fn decode(bytes: &[u8]) -> Result<Value, DecodeError> {
    let mut r = Reader { bytes };
    if r.take(4)? != MAGIC {
        return Err(err("not a stylfab value"));
    }
    let tag = r.u8()?;
    let value = match tag {
        1 => {
            let (h, w) = r.dims()?;
            let has_alpha = r.u8()? != 0;
            let rgb =
                Array3::from_shape_vec((h, w, 3), r.f32s(h * w * 3)?).map_err(|_| err("bad image shape"))?;
            let alpha = if has_alpha {
                Some(Array2::from_shape_vec((h, w), r.f32s(h * w)?).map_err(|_| err("bad alpha shape"))?)
            } else {
                None
            };
            Value::Image(Image { rgb, alpha })
        }
        2 => {
            let (h, w) = r.dims()?;
            Value::Map(Array2::from_shape_vec((h, w), r.f32s(h * w)?).map_err(|_| err("bad map shape"))?)
        }
        3 => Value::Mask(r.mask()?),
        4 => {
            let (h, w) = r.dims()?;
            let n = r.u32()? as usize;
            let mut colors = Vec::with_capacity(n.min(1 << 16));
            for _ in 0..n {
                let c = r.take(3)?;
                colors.push([c[0], c[1], c[2]]);
            }
            let names_len = r.u32()? as usize;
            let mut names = Vec::with_capacity(names_len.min(1 << 16));
            for _ in 0..names_len {
                let len = r.u32()? as usize;
                let name = std::str::from_utf8(r.take(len)?).map_err(|_| err("label name is not utf-8"))?;
                names.push(name.to_string());
            }
            let raw = r.take(
                h.checked_mul(w)
                    .and_then(|n| n.checked_mul(4))
                    .ok_or_else(|| err("size overflow"))?,
            )?;
            let labels = raw
                .chunks_exact(4)
                .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
                .collect();
            Value::Labels(LabelMap {
                labels: Array2::from_shape_vec((h, w), labels).map_err(|_| err("bad label shape"))?,
                colors,
                names,
            })
        }
        5 => {
            let d = serde_json::from_slice(r.take(r.bytes.len())?).map_err(|e| DecodeError(e.to_string()))?;
            Value::Data(d)
        }
        6 => {
            let s = std::str::from_utf8(r.take(r.bytes.len())?).map_err(|_| err("vector is not utf-8"))?;
            Value::Vector(s.to_string())
        }
        7 => {
            let extension = r.string()?;
            let bytes = r.take(r.bytes.len())?.to_vec();
            Value::Document(Document { extension, bytes })
        }
        8 => {
            let nv = r.u64()? as usize;
            let nt = r.u64()? as usize;
            if nv.saturating_mul(12).saturating_add(nt.saturating_mul(16)) > r.bytes.len() {
                return Err(err("mesh sizes larger than the data"));
            }
            let np = r.u32()? as usize;
            let mut part_names = Vec::with_capacity(np.min(1 << 16));
            for _ in 0..np {
                part_names.push(r.string()?);
            }
            let flat = r.f32s(nv * 3)?;
            let vertices = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
            let tri = r.u32s(nt * 3)?;
            let triangles = tri.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
            let triangle_parts = r.u32s(nt)?;
            Value::Mesh(Mesh {
                vertices,
                triangles,
                triangle_parts,
                part_names,
            })
        }
        9 => {
            let n = r.u32()? as usize;
            let mut layers = Vec::with_capacity(n.min(1 << 12));
            for _ in 0..n {
                let name = r.string()?;
                let meta_len = r.u32()? as usize;
                let meta =
                    serde_json::from_slice(r.take(meta_len)?).map_err(|e| DecodeError(e.to_string()))?;
                let mask = r.mask()?;
                layers.push(Layer { name, mask, meta });
            }
            Value::Layers(layers)
        }
        10 => {
            let h = r.u64()?;
            let w = r.u64()?;
            let n = h.checked_mul(w).ok_or_else(|| err("dimensions overflow"))?;
            if n > MAX_IMAGE_PIXELS {
                return Err(err("image larger than the decoder accepts"));
            }
            let has_alpha = r.u8()? != 0;
            let levels = level_bits();
            let (mut rgb, mut alpha) = (Vec::new(), Vec::new());
            let mut filled = 0u64;
            while filled < n {
                let run = r.varint()?;
                if run == 0 || filled + run > n {
                    return Err(err("image runs empty or longer than the image"));
                }
                let px = r.take(if has_alpha { 4 } else { 3 })?;
                let value = |k: u8| f32::from_bits(levels[k as usize]);
                let [cr, cg, cb] = [value(px[0]), value(px[1]), value(px[2])];
                for _ in 0..run {
                    rgb.extend_from_slice(&[cr, cg, cb]);
                }
                if has_alpha {
                    alpha.resize(alpha.len() + run as usize, value(px[3]));
                }
                filled += run;
            }
            let (h, w) = (h as usize, w as usize);
            let rgb = Array3::from_shape_vec((h, w, 3), rgb).map_err(|_| err("bad image shape"))?;
            let alpha = if has_alpha {
                Some(Array2::from_shape_vec((h, w), alpha).map_err(|_| err("bad alpha shape"))?)
            } else {
                None
            };
            Value::Image(Image { rgb, alpha })
        }
        _ => return Err(err("unknown value tag")),
    };
    r.finish()?;
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_value_type_round_trips() {
        let values = vec![
            Value::Image(Image {
                rgb: Array3::from_shape_fn((2, 3, 3), |(y, x, c)| (y * 9 + x * 3 + c) as f32 / 20.0),
                alpha: Some(Array2::from_elem((2, 3), 0.5)),
            }),
            Value::Image(Image {
                rgb: Array3::from_shape_fn((2, 3, 3), |(y, x, c)| ((y + x * c) % 2 * 51) as f32 / 255.0),
                alpha: None,
            }),
            Value::Map(Array2::from_shape_fn((3, 2), |(y, x)| y as f32 - x as f32)),
            Value::Mask(Array2::from_shape_fn((2, 2), |(y, x)| y == x)),
            Value::Labels(LabelMap {
                labels: Array2::from_shape_fn((2, 2), |(y, x)| (y + x) as u32),
                colors: vec![[1, 2, 3], [4, 5, 6], [7, 8, 9]],
                names: vec!["sky".into(), "skin".into(), "hair".into()],
            }),
            Value::Data(serde_json::json!({"b": 1, "a": [1.5, "x"]})),
            Value::Vector("<svg/>".into()),
            Value::Document(Document {
                extension: "pdf".into(),
                bytes: b"%PDF-1.7".to_vec(),
            }),
            Value::Mesh(Mesh {
                vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]],
                triangles: vec![[0, 1, 2], [0, 2, 3]],
                triangle_parts: vec![0, 1],
                part_names: vec!["lid".into(), "body".into()],
            }),
            Value::Layers(vec![
                Layer {
                    name: "mask".into(),
                    mask: Array2::from_shape_fn((2, 3), |(y, x)| x > y),
                    meta: serde_json::json!({"role": "masking"}),
                },
                Layer {
                    name: "wet-1".into(),
                    mask: Array2::from_elem((2, 3), true),
                    meta: serde_json::json!({}),
                },
            ]),
        ];
        for v in values {
            let bytes = encode(&v);
            assert_eq!(decode(&bytes).unwrap(), v);
            // every truncation is detected, never silently accepted as a different value
            for cut in 0..bytes.len() {
                if let Ok(d) = decode(&bytes[..cut]) {
                    assert_ne!(d, v, "truncated at {cut} decoded to the original");
                }
            }
        }
    }

    #[test]
    fn eight_bit_images_are_run_length_coded_and_exact() {
        let sheet = Array3::from_shape_fn((900, 800, 3), |(y, x, c)| {
            if y % 300 < 4 || (x + c) % 400 < 3 {
                (x % 256) as f32 / 255.0
            } else {
                1.0
            }
        });
        let mut with_alpha = Image {
            rgb: sheet.clone(),
            alpha: Some(Array2::from_shape_fn(
                (900, 800),
                |(y, _)| if y < 450 { 1.0 } else { 0.0 },
            )),
        };
        for img in [
            Image {
                rgb: sheet.clone(),
                alpha: None,
            },
            with_alpha.clone(),
        ] {
            let v = Value::Image(img);
            let bytes = encode(&v);
            assert_eq!(bytes[4], 10);
            // 2.9 MB of f32 before
            assert!(bytes.len() < 200_000, "{} bytes", bytes.len());
            let back = decode(&bytes).unwrap();
            assert_eq!(back, v);
            let (Value::Image(a), Value::Image(b)) = (&back, &v) else {
                unreachable!()
            };
            assert!(a
                .rgb
                .iter()
                .zip(b.rgb.iter())
                .all(|(p, q)| p.to_bits() == q.to_bits()));
        }
        // one value that is not an 8-bit level, or a -0.0, keeps the image in f32
        for odd in [0.5f32, -0.0] {
            with_alpha.rgb[[10, 10, 1]] = odd;
            let v = Value::Image(with_alpha.clone());
            let bytes = encode(&v);
            assert_eq!(bytes[4], 1);
            let Value::Image(back) = decode(&bytes).unwrap() else {
                panic!()
            };
            assert_eq!(back.rgb[[10, 10, 1]].to_bits(), odd.to_bits());
        }
        // a header claiming a huge image, or runs past its end, is refused
        let mut bomb = MAGIC.to_vec();
        bomb.push(10);
        bomb.extend_from_slice(&(1u64 << 20).to_le_bytes());
        bomb.extend_from_slice(&(1u64 << 20).to_le_bytes());
        bomb.extend_from_slice(&[0, 1, 0, 0, 0]);
        assert!(decode(&bomb).unwrap_err().to_string().contains("larger"));
        let mut long = MAGIC.to_vec();
        long.push(10);
        long.extend_from_slice(&1u64.to_le_bytes());
        long.extend_from_slice(&2u64.to_le_bytes());
        long.extend_from_slice(&[0, 3, 9, 9, 9]);
        assert!(decode(&long).is_err());
    }

    #[test]
    fn masks_are_run_length_coded_and_checked() {
        let cases = [
            Array2::from_elem((0, 5), false),
            Array2::from_elem((3, 4), true),
            Array2::from_elem((3, 4), false),
            Array2::from_shape_fn((7, 300), |(y, x)| (x * 7 + y * 13) % 97 < 40),
        ];
        for m in cases {
            let v = Value::Mask(m.clone());
            assert_eq!(decode(&encode(&v)).unwrap(), v);
        }
        // a 3000 x 3000 sheet with a few lines is a few kilobytes, not 9 MB
        let sheet = Array2::from_shape_fn((3000, 3000), |(y, x)| y % 500 < 5 || x % 700 < 5);
        let bytes = encode(&Value::Mask(sheet));
        assert!(bytes.len() < 60_000, "{} bytes", bytes.len());
        // a header claiming a huge mask is refused before allocating
        let mut bomb = MAGIC.to_vec();
        bomb.push(3);
        bomb.extend_from_slice(&(1u64 << 20).to_le_bytes());
        bomb.extend_from_slice(&(1u64 << 20).to_le_bytes());
        bomb.push(0);
        assert!(decode(&bomb).unwrap_err().to_string().contains("larger"));
        // runs that overshoot the mask, or empty runs after the first, are refused
        let mut long = MAGIC.to_vec();
        long.push(3);
        long.extend_from_slice(&2u64.to_le_bytes());
        long.extend_from_slice(&2u64.to_le_bytes());
        long.push(5);
        assert!(decode(&long).is_err());
        let mut empty = MAGIC.to_vec();
        empty.push(3);
        empty.extend_from_slice(&1u64.to_le_bytes());
        empty.extend_from_slice(&2u64.to_le_bytes());
        empty.extend_from_slice(&[1, 0, 1]);
        assert!(decode(&empty).is_err());
    }
}

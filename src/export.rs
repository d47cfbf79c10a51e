//! Values as files a person opens: PNG for maps, JSON for data, SVG for drawings. The files
//! of a stored value are kept in the store's exports (keyed by the value's hash and
//! [`FORMAT`]), so that writing it again copies them instead of encoding it again.

use std::path::{Path, PathBuf};

use image::{ImageBuffer, Luma, Rgb, Rgba};
use rayon::prelude::*;
use stylfab_nodes::api::{Value, UNLABELED};
use stylfab_nodes::codec;

use crate::store::{Export, Fetch, Store, StoreError};

/// The version of every encoder here, part of the name of each export entry the store
/// keeps (`Store::put_export`): bump it when any value's files change by one byte (an
/// encoder, a compression setting, a file name), so stored exports are never served stale.
pub const FORMAT: &str = "stylfab-export-1";

/// Why an output could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {reason}")]
pub struct ExportError {
    pub path: PathBuf,
    pub reason: String,
}

/// The file extension a value is written with.
pub fn extension(value: &Value) -> &str {
    match value {
        Value::Image(_) | Value::Map(_) | Value::Mask(_) | Value::Labels(_) => "png",
        Value::Data(_) => "json",
        Value::Vector(_) => "svg",
        Value::Document(d) => &d.extension,
        Value::Mesh(_) => "obj",
        Value::Layers(_) => "",
    }
}

/// The file name of a node's output: `<node>.<ext>` for the default (first) output,
/// `<node>.<port>.<ext>` for the others; a folder `<node>[.<port>]` for a layer set.
pub fn file_name(node: &str, port: &str, is_default: bool, value: &Value) -> String {
    file_name_ext(node, port, is_default, extension(value))
}

/// [`file_name`] with the value's [`extension`] given (a stored [`Export`]'s).
pub fn file_name_ext(node: &str, port: &str, is_default: bool, ext: &str) -> String {
    let stem = if is_default {
        node.to_string()
    } else {
        format!("{node}.{port}")
    };
    match ext {
        "" => stem,
        ext => format!("{stem}.{ext}"),
    }
}

/// A value's files ([`encode_files`]) and extension, each file hashed.
pub fn export_of(value: &Value) -> Export {
    Export::new(extension(value), encode_files(value))
}

/// The export of the value `hash`, whose value is `value`: the store's, else encoded and
/// stored for the next time.
pub fn memoized(store: &Store, hash: &str, value: &Value) -> Result<Export, StoreError> {
    match store.get_export(hash)? {
        Some(e) => Ok(e),
        None => encoded_and_kept(store, hash, value),
    }
}

/// The value's export, encoded now and stored under its hash for the next time.
fn encoded_and_kept(store: &Store, hash: &str, value: &Value) -> Result<Export, StoreError> {
    let e = export_of(value);
    store.put_export(hash, &e)?;
    Ok(e)
}

/// The export of the stored value `hash`: the store's, else encoded from the object and
/// stored for the next time. `None` when the object is missing, damaged or undecodable
/// (a damaged one is removed).
pub fn from_store(store: &Store, hash: &str) -> Result<Option<Export>, StoreError> {
    if let Some(e) = store.get_export(hash)? {
        return Ok(Some(e));
    }
    let value = match store.get_object(hash)? {
        Fetch::Found(bytes) => match codec::decode(&bytes) {
            Ok(v) => v,
            Err(_) => return Ok(None),
        },
        Fetch::Missing | Fetch::Corrupt(_) => return Ok(None),
    };
    encoded_and_kept(store, hash, &value).map(Some)
}

/// The files a value is written as: one file with an empty relative name, or for a layer
/// set a folder of `<layer>.png` masks, `layers.json` with their names and roles, and
/// `preview.png` with every layer in its own colour (none for an empty set).
pub fn encode_files(value: &Value) -> Vec<(String, Vec<u8>)> {
    match value {
        Value::Layers(layers) => {
            let mut files: Vec<(String, Vec<u8>)> = layers
                .par_iter()
                .map(|l| (format!("{}.png", l.name), mask_png(&l.mask)))
                .collect();
            let index: Vec<_> = layers
                .iter()
                .map(|l| serde_json::json!({"name": l.name, "file": format!("{}.png", l.name), "meta": l.meta}))
                .collect();
            let mut json = serde_json::to_vec_pretty(&index).expect("json serializes");
            json.push(b'\n');
            files.push(("layers.json".to_string(), json));
            if !layers.is_empty() {
                files.push(("preview.png".to_string(), encode_file(value)));
            }
            files
        }
        _ => vec![(String::new(), encode_file(value))],
    }
}

fn to_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn to_u16(v: f32) -> u16 {
    (v.clamp(0.0, 1.0) * 65535.0).round() as u16
}

/// Encodes a value in its file format: colour images as 8-bit sRGB PNG (with alpha when the
/// image has it), float maps as 16-bit gray PNG (values clamped to [0, 1]), masks as 8-bit
/// black (outside) and white (inside), label maps in their display colours (unlabeled pixels white), data as pretty
/// JSON, drawings as SVG.
pub fn encode_file(value: &Value) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    let png = image::ImageFormat::Png;
    match value {
        Value::Image(img) => {
            let (h, w) = (img.height() as u32, img.width() as u32);
            let rgb = &img.rgb;
            match &img.alpha {
                Some(a) => ImageBuffer::from_fn(w, h, |x, y| {
                    let (x, y) = (x as usize, y as usize);
                    Rgba([
                        to_u8(rgb[[y, x, 0]]),
                        to_u8(rgb[[y, x, 1]]),
                        to_u8(rgb[[y, x, 2]]),
                        to_u8(a[[y, x]]),
                    ])
                })
                .write_to(&mut out, png),
                None => ImageBuffer::from_fn(w, h, |x, y| {
                    let (x, y) = (x as usize, y as usize);
                    Rgb([
                        to_u8(rgb[[y, x, 0]]),
                        to_u8(rgb[[y, x, 1]]),
                        to_u8(rgb[[y, x, 2]]),
                    ])
                })
                .write_to(&mut out, png),
            }
        }
        Value::Map(m) => {
            let (h, w) = (m.dim().0 as u32, m.dim().1 as u32);
            ImageBuffer::from_fn(w, h, |x, y| Luma([to_u16(m[[y as usize, x as usize]])]))
                .write_to(&mut out, png)
        }
        Value::Mask(m) => return mask_png(m),
        Value::Labels(l) => {
            let (h, w) = (l.labels.dim().0 as u32, l.labels.dim().1 as u32);
            ImageBuffer::from_fn(w, h, |x, y| {
                let label = l.labels[[y as usize, x as usize]];
                if label == UNLABELED {
                    return Rgb([255, 255, 255]);
                }
                let color = l.colors.get(label as usize).copied();
                Rgb(color.unwrap_or_else(|| fallback_color(label as usize)))
            })
            .write_to(&mut out, png)
        }
        Value::Data(d) => {
            let mut text = serde_json::to_vec_pretty(d).expect("json serializes");
            text.push(b'\n');
            return text;
        }
        Value::Vector(svg) => return svg.clone().into_bytes(),
        Value::Document(d) => return d.bytes.clone(),
        Value::Mesh(m) => return mesh_obj(m).into_bytes(),
        Value::Layers(layers) => {
            // a preview: each pixel in the colour of the last layer covering it, else white
            // an empty set (a print without details, say) previews as one white pixel
            let (h, w) = layers.first().map_or((1, 1), |l| l.mask.dim());
            let mut top = vec![u32::MAX; w * h];
            for (i, l) in layers.iter().enumerate() {
                for ((y, x), &b) in l.mask.indexed_iter() {
                    if b && y < h && x < w {
                        top[y * w + x] = i as u32;
                    }
                }
            }
            let colors: Vec<[u8; 3]> = (0..layers.len()).map(fallback_color).collect();
            ImageBuffer::from_fn(w as u32, h as u32, |x, y| {
                let t = top[y as usize * w + x as usize];
                Rgb(if t == u32::MAX {
                    [255, 255, 255]
                } else {
                    colors[t as usize]
                })
            })
            .write_to(&mut out, png)
        }
    }
    .expect("encoding a png in memory cannot fail");
    out.into_inner()
}

/// A mask as a 1-bit gray PNG (white inside, black outside), fast compression: masks are
/// long runs of one value, which compress well at any level, and a sheet at the laser's
/// resolution has tens of millions of pixels. Decoders expand it to 8-bit 0 and 255.
fn mask_png(m: &ndarray::Array2<bool>) -> Vec<u8> {
    let (h, w) = m.dim();
    let mut out = Vec::new();
    let stride = w.div_ceil(8);
    let mut data = vec![0u8; stride * h];
    for (y, row) in m.rows().into_iter().enumerate() {
        let line = &mut data[y * stride..(y + 1) * stride];
        for (x, &b) in row.iter().enumerate() {
            if b {
                line[x / 8] |= 0x80 >> (x % 8);
            }
        }
    }
    let mut enc = png::Encoder::new(&mut out, w.max(1) as u32, h.max(1) as u32);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::One);
    enc.set_compression(png::Compression::Fast);
    if w == 0 || h == 0 {
        data = vec![0u8; 1];
    }
    enc.write_header()
        .and_then(|mut wr| wr.write_image_data(&data))
        .expect("encoding a png in memory cannot fail");
    out
}

/// A mesh as Wavefront OBJ, one `o` per part, z up as stored.
fn mesh_obj(m: &stylfab_nodes::api::Mesh) -> String {
    use std::fmt::Write;
    let mut s = String::from("# stylfab mesh, z up\n");
    for v in &m.vertices {
        let _ = writeln!(s, "v {} {} {}", v[0], v[1], v[2]);
    }
    for (p, name) in m.part_names.iter().enumerate() {
        let _ = writeln!(s, "o {name}");
        for (tri, _) in m
            .triangles
            .iter()
            .zip(&m.triangle_parts)
            .filter(|(_, &tp)| tp as usize == p)
        {
            let _ = writeln!(s, "f {} {} {}", tri[0] + 1, tri[1] + 1, tri[2] + 1);
        }
    }
    s
}

/// A distinct colour for a label that has none: golden-ratio hues.
pub fn fallback_color(label: usize) -> [u8; 3] {
    let h = (label as f64 * 0.618_033_988_75).fract() * 6.0;
    let x = (1.0 - (h % 2.0 - 1.0).abs()) * 200.0 + 40.0;
    let (r, g, b) = match h as u32 {
        0 => (240.0, x, 40.0),
        1 => (x, 240.0, 40.0),
        2 => (40.0, 240.0, x),
        3 => (40.0, x, 240.0),
        4 => (x, 40.0, 240.0),
        _ => (240.0, 40.0, x),
    };
    [r as u8, g as u8, b as u8]
}

/// Writes a value to `dir/name` atomically (a folder of files for a layer set).
pub fn write(dir: &Path, name: &str, value: &Value) -> Result<PathBuf, ExportError> {
    write_export(dir, name, &export_of(value))
}

/// Writes an export's files to `dir/name` atomically (a folder of files for a layer set).
pub fn write_export(dir: &Path, name: &str, export: &Export) -> Result<PathBuf, ExportError> {
    let path = dir.join(name);
    for f in &export.files {
        let file = if f.name.is_empty() {
            path.clone()
        } else {
            path.join(&f.name)
        };
        crate::store::write_atomic(&file, &f.bytes).map_err(|e| ExportError {
            path: file.clone(),
            reason: e.to_string().to_lowercase(),
        })?;
    }
    Ok(path)
}

/// Writes every output of every node that has values in the run's `values` into `dir`,
/// named by [`file_name`]. With the run's `store`, each value's files come from the
/// store's exports when it has them (else they are encoded and stored there).
pub fn write_all(
    dir: &Path,
    graph: &crate::graph::Graph,
    result: &crate::exec::RunResult,
    store: Option<&Store>,
) -> Result<(), ExportError> {
    std::fs::create_dir_all(dir).map_err(|e| ExportError {
        path: dir.to_path_buf(),
        reason: e.to_string().to_lowercase(),
    })?;
    let mut todo = Vec::new();
    for ((node, values), run) in graph.nodes.iter().zip(&result.values).zip(&result.nodes) {
        let Some(values) = values else { continue };
        for (i, spec) in node.kind.outputs.iter().enumerate() {
            if let Some(v) = values.get(spec.name) {
                todo.push((
                    file_name(&node.name, spec.name, i == 0, v),
                    v,
                    run.outputs.get(spec.name),
                ));
            }
        }
    }
    // encoded and written in parallel, each to its own path: a tactile print's sheet-sized
    // pictures and 300 dpi layers are most of `--out`
    todo.par_iter()
        .map(|(name, v, hash)| {
            let export = match (store, hash) {
                (Some(store), Some(hash)) => memoized(store, hash, v).map_err(|e| ExportError {
                    path: dir.join(name),
                    reason: e.to_string(),
                })?,
                _ => export_of(v),
            };
            write_export(dir, name, &export)
        })
        .collect::<Result<Vec<PathBuf>, ExportError>>()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;
    use stylfab_nodes::api::{LabelMap, Layer};

    #[test]
    fn empty_and_unlabeled_values_still_make_files() {
        let files = encode_files(&Value::Layers(vec![]));
        assert_eq!(files.len(), 1, "an empty set writes only its index");
        assert!(!encode_file(&Value::Layers(vec![])).is_empty());
        let labels = LabelMap {
            labels: Array2::from_shape_vec((1, 2), vec![0, UNLABELED]).unwrap(),
            colors: vec![[10, 20, 30]],
            names: vec![],
        };
        let png = image::load_from_memory(&encode_file(&Value::Labels(labels)))
            .unwrap()
            .to_rgb8();
        assert_eq!(png.get_pixel(0, 0).0, [10, 20, 30]);
        assert_eq!(
            png.get_pixel(1, 0).0,
            [255, 255, 255],
            "unlabeled pixels are white"
        );
        let layer = Layer {
            name: "wet-1".into(),
            mask: Array2::from_elem((2, 2), true),
            meta: serde_json::json!({}),
        };
        let names: Vec<String> = encode_files(&Value::Layers(vec![layer]))
            .into_iter()
            .map(|f| f.0)
            .collect();
        assert_eq!(names, vec!["wet-1.png", "layers.json", "preview.png"]);
    }
}

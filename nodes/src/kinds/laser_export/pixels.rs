//! `laser-export`'s rasters: scan conversion of the outlines on a grid over the block and the 1-bit PNG at the device resolution.

use super::*;

/// A raster grid over the block: `nx` x `ny` pixels of `step` mm from the top-left corner.
#[derive(Clone, Copy)]
pub(super) struct Grid {
    pub(super) nx: usize,
    pub(super) ny: usize,
    pub(super) step: f64,
}

impl Grid {
    pub(super) fn over_block(block: [f64; 2], step: f64) -> Grid {
        Grid {
            nx: ((block[0] / step).round() as usize).max(1),
            ny: ((block[1] / step).round() as usize).max(1),
            step,
        }
    }
}

/// The pixels whose centres the outlines (block mm) and rectangles cover, non-zero rule.
pub(super) fn rasterise(outlines: &[Outline], rects: &[[f64; 4]], grid: Grid) -> Array2<bool> {
    let mut rings: Vec<Vec<Point>> = outlines
        .iter()
        .map(|o| {
            o.flatten(FLATNESS)
                .into_iter()
                .map(|p| [p[0] / grid.step, p[1] / grid.step])
                .collect()
        })
        .collect();
    for r in rects {
        let [x0, y0, x1, y1] = r.map(|v| v / grid.step);
        rings.push(vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]);
    }
    fill_nonzero(&rings, grid.nx, grid.ny)
}

/// Scan conversion of closed polylines (pixel units) with the non-zero winding rule,
/// sampled at pixel centres.
pub(super) fn fill_nonzero(rings: &[Vec<Point>], w: usize, h: usize) -> Array2<bool> {
    let mut rows: Vec<Vec<(f64, i32)>> = vec![Vec::new(); h];
    for ring in rings {
        let n = ring.len();
        for k in 0..n {
            let (a, b) = (ring[k], ring[(k + 1) % n]);
            if a[1] == b[1] {
                continue;
            }
            let (lo, hi, wind) = if a[1] < b[1] { (a, b, 1) } else { (b, a, -1) };
            // rows whose centre y + 0.5 lies in [lo.y, hi.y)
            let r0 = ((lo[1] - 0.5).ceil().max(0.0)) as usize;
            let r1 = ((hi[1] - 0.5).ceil().min(h as f64)).max(0.0) as usize;
            for (r, row) in rows.iter_mut().enumerate().take(r1).skip(r0) {
                let yc = r as f64 + 0.5;
                let x = lo[0] + (yc - lo[1]) * (hi[0] - lo[0]) / (hi[1] - lo[1]);
                row.push((x, wind));
            }
        }
    }
    let mut out = vec![false; w * h];
    out.par_chunks_mut(w)
        .zip(rows.par_iter_mut())
        .for_each(|(line, xs)| {
            xs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut winding = 0;
            for k in 0..xs.len() {
                winding += xs[k].1;
                if winding != 0 && k + 1 < xs.len() {
                    let c0 = ((xs[k].0 - 0.5).ceil().max(0.0)) as usize;
                    let c1 = ((xs[k + 1].0 - 0.5).ceil().min(w as f64)).max(0.0) as usize;
                    for v in line.iter_mut().take(c1).skip(c0) {
                        *v = true;
                    }
                }
            }
        });
    Array2::from_shape_vec((h, w), out).expect("shape matches")
}

/// A 1-bit PNG (true = black) with its resolution in pixels per metre.
pub(super) fn encode_png(mask: &Array2<bool>, px_per_metre: u32) -> Vec<u8> {
    let (h, w) = mask.dim();
    let stride = w.div_ceil(8);
    let mut data = vec![0u8; stride * h];
    for ((y, x), &b) in mask.indexed_iter() {
        if !b {
            data[y * stride + x / 8] |= 0x80 >> (x % 8);
        }
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w as u32, h as u32);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::One);
        enc.set_pixel_dims(Some(png::PixelDimensions {
            xppu: px_per_metre,
            yppu: px_per_metre,
            unit: png::Unit::Meter,
        }));
        let mut writer = enc.write_header().expect("png header in memory");
        writer.write_image_data(&data).expect("png data in memory");
        writer.finish().expect("png in memory");
    }
    bytes
}

pub(super) fn write_rasters(setup: &Setup, traced: &[Traced]) -> (Vec<u8>, Vec<Layer>) {
    let grid = Grid::over_block(setup.block, 10.0 / setup.dpcm);
    let marks: Vec<[f64; 4]> = setup.marks.iter().map(|r| setup.rect_to_file(*r)).collect();
    let rasters: Vec<Array2<bool>> = traced
        .par_iter()
        .map(|t| rasterise(&t.fabricate, if setup.woodblock { &marks } else { &[] }, grid))
        .collect();
    let px_per_metre = (setup.dpcm * 100.0).round() as u32;
    let png = if setup.woodblock {
        encode_png(&rasters[0], px_per_metre)
    } else {
        let mut sheet = rasterise(&[], &marks, grid);
        for r in &rasters {
            sheet.zip_mut_with(r, |a, &b| *a |= b);
        }
        encode_png(&sheet, px_per_metre)
    };
    let layers = traced
        .iter()
        .zip(rasters)
        .map(|(t, mask)| {
            let mut meta = match &t.meta {
                Json::Object(m) => m.clone(),
                _ => serde_json::Map::new(),
            };
            meta.insert("dpcm".into(), json!(setup.dpcm));
            meta.insert(
                "black".into(),
                json!(if setup.woodblock { "carved" } else { "raised" }),
            );
            Layer {
                name: if t.name.is_empty() {
                    t.id.clone()
                } else {
                    t.name.clone()
                },
                // true = white, so the file --out writes is black where the png is
                mask: mask.mapv(|b| !b),
                meta: Json::Object(meta),
            }
        })
        .collect();
    (png, layers)
}

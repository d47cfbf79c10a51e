//! Geometry of a block set: pixel-to-mm scale, connected pieces and the wood rules (thin relief
//! and narrow slits after spot compensation) on an upsampled mask.

use ndarray::Array2;
use serde_json::{json, Value as Json};

use crate::raster::{self, thin_parts, Thin, NO_PIXEL};
use crate::sheet::r6;

/// Pixel to print millimetre conversion.
#[derive(Clone, Copy)]
pub(super) struct Scale {
    pub(super) px_per_mm: f64,
}

impl Scale {
    pub(super) fn mm(&self, px: f64) -> f64 {
        px / self.px_per_mm
    }
    /// A position (x, y in pixel-edge coordinates) in mm, rounded.
    pub(super) fn at(&self, x: f64, y: f64) -> Json {
        json!([r6(self.mm(x)), r6(self.mm(y))])
    }
}

/// One 8-connected part of a mask: pixel count, centroid (x, y), box (x0, y0, x1, y1) in
/// pixel edges.
#[derive(Clone, Debug)]
pub(super) struct Piece {
    pub(super) pixels: usize,
    pub(super) centre: [f64; 2],
    pub(super) bbox: [usize; 4],
}

/// The 8-connected parts of `mask` in raster order of their first pixel.
pub(super) fn pieces(mask: &Array2<bool>) -> Vec<Piece> {
    let (labels, n) = raster::components(mask);
    let mut acc = vec![(0usize, 0.0f64, 0.0f64, [usize::MAX, usize::MAX, 0, 0]); n as usize];
    for ((y, x), &l) in labels.indexed_iter() {
        if l == NO_PIXEL {
            continue;
        }
        let a = &mut acc[l as usize];
        a.0 += 1;
        a.1 += x as f64 + 0.5;
        a.2 += y as f64 + 0.5;
        a.3 = [a.3[0].min(x), a.3[1].min(y), a.3[2].max(x + 1), a.3[3].max(y + 1)];
    }
    acc.into_iter()
        .map(|(n, sx, sy, bbox)| Piece {
            pixels: n,
            centre: [sx / n as f64, sy / n as f64],
            bbox,
        })
        .collect()
}

/// `mask` with every pixel a `k` x `k` square, framed by `pad` pixels of `frame`.
pub(super) fn upsample(mask: &Array2<bool>, k: usize, pad: usize, frame: bool) -> Array2<bool> {
    let (h, w) = mask.dim();
    upsample_window(
        mask,
        k,
        frame,
        [-(pad as i64), -(pad as i64)],
        [(h * k + 2 * pad), (w * k + 2 * pad)],
    )
}

/// The window of `size` = (rows, columns) fine pixels at `origin` = (row, column), in fine
/// pixels of the print, of `mask` upsampled by `k`, `frame` outside the print: built a
/// row at a time, each fine row copied from the one above while the coarse row is the same.
fn upsample_window(
    mask: &Array2<bool>,
    k: usize,
    frame: bool,
    origin: [i64; 2],
    size: [usize; 2],
) -> Array2<bool> {
    let (h, w) = mask.dim();
    let (fh, fw) = ((h * k) as i64, (w * k) as i64);
    let mut out = Array2::from_elem((size[0], size[1]), frame);
    let mut previous: Option<(usize, usize)> = None;
    for r in 0..size[0] {
        let y = origin[0] + r as i64;
        if y < 0 || y >= fh {
            continue;
        }
        let cy = y as usize / k;
        if let Some((pr, pcy)) = previous {
            if pcy == cy {
                let (above, mut rest) = out.view_mut().split_at(ndarray::Axis(0), r);
                rest.row_mut(0).assign(&above.row(pr));
                continue;
            }
        }
        let coarse = mask.row(cy);
        let mut row = out.row_mut(r);
        for c in 0..size[1] {
            let x = origin[1] + c as i64;
            if x >= 0 && x < fw {
                row[c] = coarse[x as usize / k];
            }
        }
        previous = Some((r, cy));
    }
    out
}

/// The thin parts of one block's raised wood and of its carving, in fine pixels of the
/// print (the frame removed).
pub(super) fn wood_rules(
    mask: &Array2<bool>,
    k: usize,
    r_relief: f64,
    r_slit: f64,
) -> (Vec<Thin>, Vec<Thin>) {
    let relief = if r_relief > 0.0 {
        // the margin around the print is uncut wood: frame the relief with enough of it that
        // the frame itself survives the opening
        let pad = 2 * r_relief.ceil() as usize + 2;
        let framed = upsample(mask, k, pad, true);
        let shift = pad as f64;
        thin_parts(&framed, r_relief, r_relief)
            .into_iter()
            .map(|t| Thin {
                centre: [t.centre[0] - shift, t.centre[1] - shift],
                bbox: [
                    t.bbox[0] - shift,
                    t.bbox[1] - shift,
                    t.bbox[2] - shift,
                    t.bbox[3] - shift,
                ],
                width: t.width,
            })
            .collect()
    } else {
        Vec::new()
    };
    let slits = if r_slit > 0.0 {
        thin_parts(&upsample(&mask.mapv(|b| !b), k, 0, false), r_slit, r_slit)
    } else {
        Vec::new()
    };
    (relief, slits)
}

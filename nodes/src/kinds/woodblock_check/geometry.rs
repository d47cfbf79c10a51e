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

/// `mask` with every pixel a `k` x `k` square, framed by `pad` pixels of `frame`: each
/// coarse row written once, into the first of its `k` fine rows, and copied to the rest.
pub(super) fn upsample(mask: &Array2<bool>, k: usize, pad: usize, frame: bool) -> Array2<bool> {
    let (h, w) = mask.dim();
    let mut out = Array2::from_elem((h * k + 2 * pad, w * k + 2 * pad), frame);
    for (cy, coarse) in mask.rows().into_iter().enumerate() {
        let first = pad + cy * k;
        let mut row = out.row_mut(first);
        for x in 0..w * k {
            row[pad + x] = coarse[x / k];
        }
        for r in first + 1..first + k {
            let (above, mut below) = out.view_mut().split_at(ndarray::Axis(0), r);
            below.row_mut(0).assign(&above.row(first));
        }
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

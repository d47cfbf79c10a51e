//! The pictures of `cameras`: the master view and the grid of part views.

use ndarray::Array3;
use rayon::prelude::*;

use super::master::triangle_points;
use super::part::{PartCamera, PartGeom};
use crate::api::*;
use crate::ortho::{self, Frame, View, NONE};

/// A distinct grey for part p (golden-ratio spacing in [0.35, 0.9]).
pub(super) fn part_grey(p: u32) -> f64 {
    0.35 + 0.55 * (p as f64 * 0.618_033_988_749_894_9).fract()
}

/// Renders triangles into an RGB picture: parts in their greys shaded by the facing of
/// their triangles, outlines (silhouette and part borders) black, background white.
pub(super) fn shaded(mesh: &Mesh, tris: &[u32], view: &View, frame: &Frame) -> Array3<f32> {
    let raster = ortho::rasterize(mesh, tris, view, frame);
    let parts = raster.part_ids(mesh);
    let (h, w) = (frame.height, frame.width);
    let mut img = Array3::from_elem((h, w, 3), 1.0f32);
    for r in 0..h {
        for c in 0..w {
            let t = raster.triangle[[r, c]];
            if t == NONE {
                continue;
            }
            let p = triangle_points(mesh, t as usize);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            let g = part_grey(parts[[r, c]]) * (0.55 + 0.45 * n.dot(view.direction).abs());
            let here = parts[[r, c]];
            let border = [(0isize, 1isize), (1, 0), (0, -1), (-1, 0)]
                .iter()
                .any(|&(dr, dc)| {
                    let (rr, cc) = (r as isize + dr, c as isize + dc);
                    if rr < 0 || cc < 0 || rr >= h as isize || cc >= w as isize {
                        return true;
                    }
                    let other = parts[[rr as usize, cc as usize]];
                    // draw part borders once, on the lower id's side
                    other == NONE || (other != here && here < other)
                });
            let v = if border { 0.0 } else { g as f32 };
            for k in 0..3 {
                img[[r, c, k]] = v;
            }
        }
    }
    img
}

/// 3x5 digit glyphs, rows top to bottom, bit 2 = leftmost column.
pub(super) fn digit(d: u32) -> [u8; 5] {
    match d {
        0 => [7, 5, 5, 5, 7],
        1 => [2, 6, 2, 2, 7],
        2 => [7, 1, 7, 4, 7],
        3 => [7, 1, 7, 1, 7],
        4 => [5, 5, 7, 1, 1],
        5 => [7, 4, 7, 1, 7],
        6 => [7, 4, 7, 5, 7],
        7 => [7, 1, 1, 1, 1],
        8 => [7, 5, 7, 5, 7],
        _ => [7, 5, 7, 1, 7],
    }
}

pub(super) fn draw_number(img: &mut Array3<f32>, x0: usize, y0: usize, n: usize, scale: usize) {
    let (h, w, _) = img.dim();
    for (i, ch) in n.to_string().chars().enumerate() {
        let g = digit(ch.to_digit(10).unwrap_or(0));
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let (x, y) = (x0 + (i * 4 + col) * scale + dx, y0 + row * scale + dy);
                        if x < w && y < h {
                            for k in 0..3 {
                                img[[y, x, k]] = 0.0;
                            }
                        }
                    }
                }
            }
        }
    }
}

pub(super) fn to_image(rgb: Array3<f32>) -> Image {
    Image { rgb, alpha: None }
}

pub(super) fn part_views(mesh: &Mesh, geoms: &[PartGeom], cams: &[PartCamera], cell: usize) -> Array3<f32> {
    let n = geoms.len().max(1);
    let cols = (n as f64).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    let (w, h) = (cols * cell + cols + 1, rows * cell + rows + 1);
    let mut img = Array3::from_elem((h, w, 3), 1.0f32);
    // thin grey grid
    for y in 0..h {
        for x in 0..w {
            if x % (cell + 1) == 0 || y % (cell + 1) == 0 {
                for k in 0..3 {
                    img[[y, x, k]] = 0.75;
                }
            }
        }
    }
    let margin = (cell / 16).max(2);
    let tiles: Vec<Option<Array3<f32>>> = geoms
        .par_iter()
        .zip(cams)
        .map(|(g, cam)| {
            if g.tris.is_empty() {
                return None;
            }
            let b = ortho::bounds(mesh, &g.tris, &cam.view);
            let frame = Frame::fit(b, cell.saturating_sub(2 * margin).max(1), margin);
            Some(shaded(mesh, &g.tris, &cam.view, &frame))
        })
        .collect();
    let scale = (cell / 64).max(1);
    for (p, tile) in tiles.iter().enumerate() {
        let (cx, cy) = ((p % cols) * (cell + 1) + 1, (p / cols) * (cell + 1) + 1);
        if let Some(t) = tile {
            let (th, tw, _) = t.dim();
            let (ox, oy) = (cx + cell.saturating_sub(tw) / 2, cy + cell.saturating_sub(th) / 2);
            for y in 0..th.min(cell) {
                for x in 0..tw.min(cell) {
                    for k in 0..3 {
                        img[[oy + y, ox + x, k]] = t[[y, x, k]];
                    }
                }
            }
        }
        draw_number(&mut img, cx + scale, cy + scale, p, scale);
    }
    img
}

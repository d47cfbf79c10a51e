//! A picture of the study objects as figure 4.13 draws them: a row per object, its three
//! variations side by side, seen from the front right and above, parts that are the same in
//! all three beige, parts that differ green. A small z-buffer renderer (flat shading), for
//! looking at the objects, not for measuring them.

use image::{Rgb, RgbImage};

use super::shapes::*;
use super::study::{changed_parts, StudyObject};

const CELL: (u32, u32) = (300, 240);
const BEIGE: [f64; 3] = [226.0, 205.0, 160.0];
const GREEN: [f64; 3] = [70.0, 175.0, 80.0];

/// The view: from the front (-y) right (+x) and above, looking at the origin.
fn view_axes() -> (P, P, P) {
    let towards = unit([0.55, -1.0, 0.6]);
    let right = unit(cross([0.0, 0.0, 1.0], towards));
    let up = cross(towards, right);
    (right, up, towards)
}

fn world(q: &[i64; 3]) -> P {
    q.map(|x| x as f64 / QUANTUM)
}

/// Draws one variation into the cell at (`x0`, `y0`), with `scale` pixels per cm about the
/// projected centre `centre`.
fn draw(
    img: &mut RgbImage,
    parts: &[Part],
    changed: &[String],
    x0: u32,
    y0: u32,
    scale: f64,
    centre: [f64; 2],
) {
    let (right, up, towards) = view_axes();
    let light = unit(add(add(towards, mul(0.6, up)), mul(-0.4, right)));
    let (w, h) = CELL;
    let mut depth = vec![f64::NEG_INFINITY; (w * h) as usize];
    for part in parts {
        let base = if changed.contains(&part.name) {
            GREEN
        } else {
            BEIGE
        };
        for t in &part.triangles {
            let [a, b, c] = t.map(|i| world(&part.vertices[i as usize]));
            let n = cross(sub(b, a), sub(c, a));
            let len = dot(n, n).sqrt();
            if len == 0.0 || dot(n, towards) <= 0.0 {
                continue;
            }
            let shade = 0.35 + 0.65 * (dot(n, light) / len).max(0.0);
            let colour = Rgb(base.map(|x| (x * shade).round().clamp(0.0, 255.0) as u8));
            let screen = [a, b, c].map(|p| {
                [
                    f64::from(w) / 2.0 + scale * (dot(p, right) - centre[0]),
                    f64::from(h) / 2.0 - scale * (dot(p, up) - centre[1]),
                    dot(p, towards),
                ]
            });
            let area = (screen[1][0] - screen[0][0]) * (screen[2][1] - screen[0][1])
                - (screen[2][0] - screen[0][0]) * (screen[1][1] - screen[0][1]);
            if area.abs() < 1e-12 {
                continue;
            }
            let lo_x = screen
                .iter()
                .map(|s| s[0])
                .fold(f64::MAX, f64::min)
                .floor()
                .max(0.0) as u32;
            let hi_x = screen
                .iter()
                .map(|s| s[0])
                .fold(f64::MIN, f64::max)
                .ceil()
                .min(f64::from(w - 1)) as u32;
            let lo_y = screen
                .iter()
                .map(|s| s[1])
                .fold(f64::MAX, f64::min)
                .floor()
                .max(0.0) as u32;
            let hi_y = screen
                .iter()
                .map(|s| s[1])
                .fold(f64::MIN, f64::max)
                .ceil()
                .min(f64::from(h - 1)) as u32;
            for py in lo_y..=hi_y {
                for px in lo_x..=hi_x {
                    let (x, y) = (f64::from(px) + 0.5, f64::from(py) + 0.5);
                    let edge = |i: usize, j: usize| {
                        (screen[j][0] - screen[i][0]) * (y - screen[i][1])
                            - (screen[j][1] - screen[i][1]) * (x - screen[i][0])
                    };
                    let (e0, e1, e2) = (edge(1, 2) / area, edge(2, 0) / area, edge(0, 1) / area);
                    if e0 < 0.0 || e1 < 0.0 || e2 < 0.0 {
                        continue;
                    }
                    let z = e0 * screen[0][2] + e1 * screen[1][2] + e2 * screen[2][2];
                    let k = (py * w + px) as usize;
                    if z > depth[k] {
                        depth[k] = z;
                        img.put_pixel(x0 + px, y0 + py, colour);
                    }
                }
            }
        }
    }
}

/// The picture of every study object's three variations, a row per object.
pub fn study_picture(objects: &[StudyObject]) -> RgbImage {
    let (w, h) = CELL;
    let mut img = RgbImage::from_pixel(3 * w, h * objects.len() as u32, Rgb([255, 255, 255]));
    let (right, up, _) = view_axes();
    for (row, object) in objects.iter().enumerate() {
        // one scale and centre for the object's three variations, so sizes compare
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for v in &object.variations {
            for p in v.parts.iter().flat_map(|p| &p.vertices) {
                let s = [dot(world(p), right), dot(world(p), up)];
                for a in 0..2 {
                    lo[a] = lo[a].min(s[a]);
                    hi[a] = hi[a].max(s[a]);
                }
            }
        }
        let scale = (0.88 * f64::from(w) / (hi[0] - lo[0])).min(0.88 * f64::from(h) / (hi[1] - lo[1]));
        let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
        for (col, v) in object.variations.iter().enumerate() {
            let changed = changed_parts(object, col);
            draw(
                &mut img,
                &v.parts,
                &changed,
                col as u32 * w,
                row as u32 * h,
                scale,
                centre,
            );
        }
    }
    img
}

//! `preview`: a digital simulation of the finished print from its inks and its plan, so a
//! design can be judged in watch mode before any wood is cut. It is a simulation, and the
//! image says so in its corner (`label`). The `unlabelled` output is the same simulation
//! without the label, for `woodblock-check`: the label's white box is not on the print, and
//! measured as print it was 190 mm² of white loss in the astronaut's corner.
//!
//! The model, in the order of the print (thesis 3.3):
//! - the paper is white (optionally with a paper texture: a fixed value noise that varies
//!   the paper's reflectance and the pigment's thickness, like granulation);
//! - under the masking fluid block the paper stays white while it is wet;
//! - every wet ink (wet colour and shadow blocks) is deposited at full strength on its part
//!   and then diffuses within the wet, unmasked area: its concentration is the normalised
//!   convolution `G * (ink · D) / G * D` over the wet domain `D` (no pigment crosses into a
//!   masked or dry pixel), `G` a Gaussian of σ = `diffusion` x √n for the n sprays after the
//!   wet blocks (the plan's `sprays_after`, or `sprays` when no plan is wired): each spray
//!   lets the pigment spread once more by a Gaussian of σ = `diffusion`, and successive
//!   spreads add their variances (a random walk), so n of them are one Gaussian of σ√n
//!   (version 1 took σ x n, which at the plan's 4 sprays blurred the print twice as far);
//!   approximated by three box filters (Kovesi's widths);
//! - the wet paper holds one load of paint: where wet colour blocks overlap, their
//!   concentrations are scaled down so they sum to at most 1, so an overlap gets an
//!   intermediate colour rather than a double layer (shadow inks add on top, darkening);
//! - dry and detail inks are crisp, on top, in printing order;
//! - pigments combine as paint does: each ink is a Kubelka-Munk layer (Curtis et al. 1997,
//!   "Computer-generated watercolor") with scattering `scattering` per unit thickness and the
//!   absorption that makes a unit-thickness layer over white paper look like the paint's
//!   hex (solved per channel in linear sRGB by bisection); thickness is the concentration.
//!   Layers are composited bottom to top, `R = R₁ + T₁² R₀ / (1 - R₁ R₀)`, so mixing is
//!   subtractive and the last colour printed dominates, as the thesis observed.

use ndarray::{Array2, Array3};
use rayon::prelude::*;

use crate::api::*;
use crate::color;

pub const KIND: NodeKind = NodeKind {
    name: "preview",
    version: 2,
    doc: "a simulation of the finished watercolor print: masking, diffusing wet pigments, Kubelka-Munk mixing, dry colours",
    inputs: &[
        PortSpec::new("inks", PortType::Layers, "the `blocks` kind's inks output, in printing order"),
        PortSpec::optional("plan", PortType::Data, "the print plan; its sprays_after sets the diffusion"),
    ],
    outputs: &[
        PortSpec::new("preview", PortType::Image, "the simulated print (labelled SIMULATION)"),
        PortSpec::new(
            "unlabelled",
            PortType::Image,
            "the same simulation without the label, what `woodblock-check` measures (the label is not on the print)",
        ),
    ],
    params: &[
        ParamSpec {
            name: "diffusion",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "how far the wet pigments spread in one spray after printing (Gaussian σ; n sprays spread σ√n)",
        },
        ParamSpec {
            name: "sprays",
            ty: ParamType::Int { min: 0, max: 100 },
            default: Default::Int(4),
            unit: "sprays",
            doc: "sprays after the wet blocks when no plan is wired",
        },
        ParamSpec {
            name: "scattering",
            ty: ParamType::Float { min: 0.01, max: 100.0 },
            default: Default::Float(0.2),
            unit: "",
            doc: "Kubelka-Munk scattering of a unit layer; higher = more opaque paint, the last colour dominating more",
        },
        ParamSpec {
            name: "paper_texture",
            ty: ParamType::Bool,
            default: Default::Bool(false),
            unit: "",
            doc: "whether to simulate the paper's grain",
        },
        ParamSpec {
            name: "texture_strength",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.15),
            unit: "",
            doc: "how strongly the grain varies pigment thickness (a third of it, paper reflectance)",
        },
        ParamSpec {
            name: "label",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "whether to write SIMULATION in the bottom left corner",
        },
    ],
    run,
};

/// Entries of the thickness tables (thickness 0 to 1).
const STEPS: usize = 256;

struct Ink {
    wet: bool,
    /// A wet colour block (not a shadow): shares the paper's one load of paint.
    colour: bool,
    masking: bool,
    rgb: [u8; 3],
    mask: Array2<bool>,
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let layers = inputs.layers("inks")?;
    let Some(first) = layers.first() else {
        return Err(NodeError::new("input \"inks\" has no layers"));
    };
    let (h, w) = first.mask.dim();
    let mut inks = Vec::new();
    for l in layers {
        if l.mask.dim() != (h, w) {
            return Err(NodeError::new(format!(
                "ink {:?} is {}x{} px but the first ink is {w}x{h} px",
                l.name,
                l.mask.dim().1,
                l.mask.dim().0
            )));
        }
        let role = l.role().unwrap_or("");
        let masking = role == "masking";
        let rgb = if masking {
            [255, 255, 255]
        } else {
            l.meta
                .get("paint")
                .and_then(|p| p.as_str())
                .and_then(color::parse_hex)
                .ok_or_else(|| {
                    NodeError::new(format!("ink {:?} has no \"paint\" colour in its meta", l.name))
                })?
        };
        inks.push(Ink {
            wet: matches!(role, "wet" | "shadow"),
            colour: role == "wet",
            masking,
            rgb,
            mask: l.mask.clone(),
        });
    }
    let sprays = match inputs.get("plan") {
        Some(_) => inputs
            .data("plan")?
            .get("sprays_after")
            .and_then(|s| s.as_i64())
            .ok_or_else(|| NodeError::new("input \"plan\" has no \"sprays_after\""))?,
        None => params.int("sprays")?,
    };
    let sigma = spread(params.length("diffusion")?.to_px(ctx.scale_for(w, h)), sprays);
    let texture = params
        .bool("paper_texture")?
        .then(|| params.float("texture_strength"))
        .transpose()?;
    let print = simulate(&inks, (h, w), sigma, params.float("scattering")?, texture);
    let mut shown = print.clone();
    if params.bool("label")? {
        label(&mut shown);
    }
    let image = |rgb| Value::Image(Image { rgb, alpha: None });
    Ok(Outputs::from([
        ("preview", image(shown)),
        ("unlabelled", image(print)),
    ]))
}

/// The Gaussian σ of `sprays` successive spreads of σ `per_spray` each: variances add.
fn spread(per_spray: f64, sprays: i64) -> f64 {
    per_spray * (sprays.max(0) as f64).sqrt()
}

/// Reflectance and transmittance of a Kubelka-Munk layer of absorption `k`, scattering `s`
/// and thickness `x`.
fn km_layer(k: f64, s: f64, x: f64) -> (f64, f64) {
    if x <= 0.0 {
        return (0.0, 1.0);
    }
    let a = 1.0 + k / s;
    let b = (a * a - 1.0).max(1e-18).sqrt();
    let bsx = b * s * x;
    let (sh, ch) = (bsx.sinh(), bsx.cosh());
    let c = a * sh + b * ch;
    (sh / c, b / c)
}

/// `R₁ + T₁² R₀ / (1 - R₁ R₀)`: a layer over a background of reflectance `r0`.
fn over(r1: f64, t1: f64, r0: f64) -> f64 {
    r1 + t1 * t1 * r0 / (1.0 - r1 * r0)
}

/// The absorption making a unit layer over white reflect `target` (linear), by bisection.
fn absorption_for(target: f64, s: f64) -> f64 {
    let target = target.clamp(0.002, 0.998);
    let (mut lo, mut hi) = (1e-9f64.ln(), 1e5f64.ln());
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        let (r, t) = km_layer(mid.exp(), s, 1.0);
        if over(r, t, 1.0) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).exp()
}

/// Per channel, the (R, T) of the ink at thickness `i / (STEPS - 1)`.
fn ink_table(rgb: [u8; 3], s: f64) -> Vec<[(f32, f32); 3]> {
    let k: Vec<f64> = rgb
        .iter()
        .map(|&c| absorption_for(color::srgb_to_linear(c as f64 / 255.0), s))
        .collect();
    (0..STEPS)
        .map(|i| {
            let x = i as f64 / (STEPS - 1) as f64;
            let rt = |c: usize| {
                let (r, t) = km_layer(k[c], s, x);
                (r as f32, t as f32)
            };
            [rt(0), rt(1), rt(2)]
        })
        .collect()
}

/// Kovesi's box widths for approximating a Gaussian of σ with `n` box filters.
fn box_radii(sigma: f64, n: usize) -> Vec<usize> {
    let nf = n as f64;
    let ideal = (12.0 * sigma * sigma / nf + 1.0).sqrt();
    let mut wl = ideal.floor() as i64;
    if wl % 2 == 0 {
        wl -= 1;
    }
    let wl = wl.max(1);
    let wu = wl + 2;
    let m = ((12.0 * sigma * sigma - nf * (wl * wl) as f64 - 4.0 * nf * wl as f64 - 3.0 * nf)
        / (-4.0 * wl as f64 - 4.0))
        .round() as i64;
    (0..n as i64)
        .map(|i| (((if i < m { wl } else { wu }) - 1) / 2) as usize)
        .collect()
}

/// A box filter of radius `r` along every row (zero outside), in place.
fn box_rows(data: &mut [f32], w: usize, r: usize) {
    if r == 0 {
        return;
    }
    let norm = 1.0 / (2 * r + 1) as f64;
    data.par_chunks_mut(w).for_each(|row| {
        let src: Vec<f32> = row.to_vec();
        let mut acc: f64 = src[..r.min(w)].iter().map(|&v| v as f64).sum();
        for x in 0..w {
            if x + r < w {
                acc += src[x + r] as f64;
            }
            if x > r {
                acc -= src[x - r - 1] as f64;
            }
            row[x] = (acc * norm) as f32;
        }
    });
}

fn transpose(data: &[f32], h: usize, w: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; h * w];
    out.par_chunks_mut(h).enumerate().for_each(|(x, col)| {
        for (y, v) in col.iter_mut().enumerate() {
            *v = data[y * w + x];
        }
    });
    out
}

/// A Gaussian blur of σ px (three boxes each way, zero outside the raster).
fn blur(map: &[f32], h: usize, w: usize, sigma: f64) -> Vec<f32> {
    let radii = box_radii(sigma, 3);
    let mut a = map.to_vec();
    for &r in &radii {
        box_rows(&mut a, w, r);
    }
    let mut t = transpose(&a, h, w);
    for &r in &radii {
        box_rows(&mut t, h, r);
    }
    transpose(&t, w, h)
}

/// The grain: value noise at two scales in [-1, 1], a fixed function of the pixel position.
fn grain(h: usize, w: usize) -> Array2<f32> {
    let hash = |x: i64, y: i64, s: u64| -> f32 {
        let mut v = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
            ^ s;
        v ^= v >> 31;
        v = v.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        v ^= v >> 29;
        (v >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    };
    let noise = |x: usize, y: usize, cell: f32, s: u64| {
        let (fx, fy) = (x as f32 / cell, y as f32 / cell);
        let (x0, y0) = (fx.floor() as i64, fy.floor() as i64);
        let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
        let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
        let a = hash(x0, y0, s) * (1.0 - sx) + hash(x0 + 1, y0, s) * sx;
        let b = hash(x0, y0 + 1, s) * (1.0 - sx) + hash(x0 + 1, y0 + 1, s) * sx;
        a * (1.0 - sy) + b * sy
    };
    Array2::from_shape_fn((h, w), |(y, x)| {
        0.6 * noise(x, y, 2.0, 1) + 0.4 * noise(x, y, 7.0, 2)
    })
}

fn simulate(inks: &[Ink], (h, w): (usize, usize), sigma: f64, s: f64, texture: Option<f64>) -> Array3<f32> {
    let n = h * w;
    let masked: Vec<bool> = {
        let mut m = vec![false; n];
        for ink in inks.iter().filter(|i| i.masking) {
            for (o, &b) in m.iter_mut().zip(ink.mask.iter()) {
                *o |= b;
            }
        }
        m
    };
    let domain: Vec<f32> = masked.iter().map(|&m| if m { 0.0 } else { 1.0 }).collect();
    let spread = sigma >= 0.5;
    let domain_blur = spread.then(|| blur(&domain, h, w, sigma));
    let grain = texture.map(|t| (grain(h, w), t));
    // paper
    let mut refl: Vec<[f32; 3]> = (0..n)
        .map(|i| {
            let r = match &grain {
                Some((g, t)) => 1.0 - (*t as f32 / 3.0) * 0.5 * (1.0 + g.as_slice().expect("standard")[i]),
                None => 1.0,
            };
            [r; 3]
        })
        .collect();
    let concentration = |ink: &Ink| -> Vec<f32> {
        let mask = ink.mask.as_standard_layout();
        let mask = mask.as_slice().expect("standard layout");
        if !ink.wet {
            return mask.iter().map(|&b| b as u8 as f32).collect();
        }
        let dep: Vec<f32> = (0..n)
            .map(|i| if mask[i] && !masked[i] { 1.0 } else { 0.0 })
            .collect();
        match &domain_blur {
            Some(db) => {
                let num = blur(&dep, h, w, sigma);
                (0..n)
                    .map(|i| {
                        if masked[i] || db[i] <= 1e-6 {
                            0.0
                        } else {
                            (num[i] / db[i]).clamp(0.0, 1.0)
                        }
                    })
                    .collect()
            }
            None => dep,
        }
    };
    let mut concs: Vec<Vec<f32>> = inks
        .iter()
        .map(|i| if i.masking { Vec::new() } else { concentration(i) })
        .collect();
    // one load of paint: the wet colour inks sum to at most 1
    let mut load = vec![0.0f32; n];
    for (ink, c) in inks.iter().zip(&concs) {
        if ink.colour {
            load.iter_mut().zip(c).for_each(|(l, &v)| *l += v);
        }
    }
    for (ink, c) in inks.iter().zip(concs.iter_mut()) {
        if ink.colour {
            c.iter_mut().zip(&load).for_each(|(v, &l)| {
                if l > 1.0 {
                    *v /= l;
                }
            });
        }
    }
    for (ink, conc) in inks.iter().zip(&concs).filter(|(i, _)| !i.masking) {
        let table = ink_table(ink.rgb, s);
        refl.par_iter_mut().enumerate().for_each(|(i, r)| {
            let mut c = conc[i];
            if c <= 0.0 {
                return;
            }
            if let Some((g, t)) = &grain {
                c = (c * (1.0 + *t as f32 * g.as_slice().expect("standard")[i])).clamp(0.0, 1.0);
            }
            let entry = &table[(c * (STEPS - 1) as f32).round() as usize];
            for ch in 0..3 {
                let (r1, t1) = entry[ch];
                r[ch] = over(r1 as f64, t1 as f64, r[ch] as f64) as f32;
            }
        });
    }
    Array3::from_shape_fn((h, w, 3), |(y, x, c)| {
        color::linear_to_srgb(refl[y * w + x][c] as f64).clamp(0.0, 1.0) as f32
    })
}

/// 5x7 glyphs of the letters of SIMULATION, rows top to bottom, bit 4 = leftmost column.
fn glyph(c: char) -> [u8; 7] {
    match c {
        'S' => [0x0f, 0x10, 0x10, 0x0e, 0x01, 0x01, 0x1e],
        'I' => [0x0e, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0e],
        'M' => [0x11, 0x1b, 0x15, 0x15, 0x11, 0x11, 0x11],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1f],
        'A' => [0x0e, 0x11, 0x11, 0x1f, 0x11, 0x11, 0x11],
        'T' => [0x1f, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'O' => [0x0e, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e],
        'N' => [0x11, 0x19, 0x15, 0x13, 0x11, 0x11, 0x11],
        _ => [0; 7],
    }
}

/// Writes SIMULATION in dark gray on a white box in the bottom left corner.
fn label(img: &mut Array3<f32>) {
    let (h, w, _) = img.dim();
    let text = "SIMULATION";
    let scale = (h / 250).max(1);
    let (cw, ch) = (6 * scale, 7 * scale);
    let (bw, bh) = (text.len() * cw + 3 * scale, ch + 4 * scale);
    if bw > w || bh > h {
        return;
    }
    let (x0, y0) = (0, h - bh);
    for y in y0..h {
        for x in x0..x0 + bw {
            for c in 0..3 {
                img[[y, x, c]] = 1.0;
            }
        }
    }
    for (i, c) in text.chars().enumerate() {
        let g = glyph(c);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..5 {
                if bits & (0x10 >> col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let (x, y) = (
                            x0 + 2 * scale + i * cw + col * scale + dx,
                            y0 + 2 * scale + row * scale + dy,
                        );
                        for ch in 0..3 {
                            img[[y, x, ch]] = 0.25;
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ink(role: &str, rgb: [u8; 3], mask: Array2<bool>) -> Ink {
        Ink {
            wet: matches!(role, "wet" | "shadow"),
            colour: role == "wet",
            masking: role == "masking",
            rgb,
            mask,
        }
    }

    fn px(img: &Array3<f32>, y: usize, x: usize) -> [u8; 3] {
        [0, 1, 2].map(|c| (img[[y, x, c]] * 255.0).round() as u8)
    }

    /// `layers` (role, colour) each over the whole `n` x `n` sheet, no diffusion or texture,
    /// scattering `s`.
    fn everywhere(layers: &[(&str, [u8; 3])], n: usize, s: f64) -> Array3<f32> {
        let all = Array2::from_elem((n, n), true);
        let inks: Vec<Ink> = layers
            .iter()
            .map(|&(role, rgb)| ink(role, rgb, all.clone()))
            .collect();
        simulate(&inks, (n, n), 0.0, s, None)
    }

    #[test]
    fn a_unit_layer_over_white_is_the_paint() {
        for rgb in [[250, 210, 60], [40, 90, 160], [128, 128, 128]] {
            let img = everywhere(&[("dry", rgb)], 4, 1.0);
            let got = px(&img, 1, 1);
            for c in 0..3 {
                assert!((got[c] as i32 - rgb[c] as i32).abs() <= 1, "{got:?} vs {rgb:?}");
            }
        }
    }

    #[test]
    fn mixing_is_subtractive_and_the_last_colour_dominates() {
        let yellow = [245, 220, 40];
        let blue = [40, 120, 220];
        let yb = everywhere(&[("dry", yellow), ("dry", blue)], 2, 0.2);
        let by = everywhere(&[("dry", blue), ("dry", yellow)], 2, 0.2);
        let (yb, by) = (px(&yb, 0, 0), px(&by, 0, 0));
        // subtractive: greenish and much darker than the RGB average (142, 170, 130)
        for m in [yb, by] {
            assert!(m[1] as i32 >= m[0].min(m[2]) as i32 + 30, "{m:?}");
            assert!(
                m.iter().map(|&v| v as i32).sum::<i32>() < 142 + 170 + 130 - 100,
                "{m:?}"
            );
        }
        // blue last: bluer than yellow last
        assert!(yb[2] > by[2] && by[0] > yb[0], "{yb:?} {by:?}");
    }

    #[test]
    fn overlapping_wet_colours_share_one_load_of_paint() {
        let (a, b) = ([230, 200, 60], [200, 60, 60]);
        let wet = everywhere(&[("wet", a), ("wet", b)], 3, 0.2);
        let dry = everywhere(&[("dry", a), ("dry", b)], 3, 0.2);
        let (wet, dry) = (px(&wet, 1, 1), px(&dry, 1, 1));
        // an intermediate colour: between the two paints in green, lighter than the double layer
        assert!(wet[1] > b[1] && wet[1] < a[1], "{wet:?}");
        assert!(wet[1] > dry[1] && wet[0] >= dry[0], "{wet:?} {dry:?}");
        // a shadow adds on top and darkens
        let shaded = everywhere(&[("wet", a), ("shadow", [150, 120, 20])], 3, 0.2);
        assert!(px(&shaded, 1, 1)[1] < 200);
    }

    #[test]
    fn masked_paper_stays_white_and_wet_paint_diffuses_within_the_wet_area() {
        let (h, w) = (20, 60);
        let masking = Array2::from_shape_fn((h, w), |(_, x)| x >= 40);
        let paint = Array2::from_shape_fn((h, w), |(_, x)| !(20..45).contains(&x));
        let inks = [
            ink("masking", [255; 3], masking),
            ink("wet", [200, 40, 40], paint.clone()),
        ];
        let img = simulate(&inks, (h, w), 4.0, 1.0, None);
        assert_eq!(px(&img, 10, 50), [255, 255, 255]);
        assert_eq!(px(&img, 10, 41), [255, 255, 255]);
        // diffusion carries some pigment beyond the block, less with distance
        let (a, b, c) = (px(&img, 10, 21)[1], px(&img, 10, 26)[1], px(&img, 10, 36)[1]);
        assert!(a < b && b < c && a < 250, "{a} {b} {c}");
        // no diffusion: crisp
        let img = simulate(&inks, (h, w), 0.0, 1.0, None);
        assert_eq!(px(&img, 10, 21), [255, 255, 255]);
    }

    #[test]
    fn box_radii_match_the_variance() {
        for sigma in [1.0, 2.5, 8.0, 20.0] {
            let var: f64 = box_radii(sigma, 3)
                .iter()
                .map(|&r| {
                    let w = (2 * r + 1) as f64;
                    (w * w - 1.0) / 12.0
                })
                .sum();
            assert!(
                (var.sqrt() - sigma).abs() < 0.2 * sigma.max(1.0),
                "σ {sigma}: {}",
                var.sqrt()
            );
        }
    }

    #[test]
    fn sprays_add_variances_as_successive_spreads_do() {
        assert_eq!(spread(3.0, 4), 6.0);
        assert_eq!(spread(3.0, 0), 0.0);
        // a dot spread twice by σ = 4 px is one spread by spread(4, 2), not by 8 px (within
        // the three-box approximation's rounding of each σ)
        let (h, w) = (1, 201);
        let mut dot = vec![0f32; w];
        dot[100] = 1.0;
        let variance = |m: &[f32]| -> f64 {
            let total: f64 = m.iter().map(|&v| v as f64).sum();
            m.iter()
                .enumerate()
                .map(|(x, &v)| v as f64 * (x as f64 - 100.0).powi(2))
                .sum::<f64>()
                / total
        };
        let twice = blur(&blur(&dot, h, w, 4.0), h, w, 4.0);
        let once = blur(&dot, h, w, spread(4.0, 2));
        let (a, b) = (variance(&twice), variance(&once));
        assert!(
            (a.sqrt() - b.sqrt()).abs() < 0.6,
            "σ {} vs {}",
            a.sqrt(),
            b.sqrt()
        );
        assert!(
            (a.sqrt() - 8.0).abs() > 1.5,
            "two spreads are not one of 2σ: {}",
            a.sqrt()
        );
    }

    #[test]
    fn label_and_texture_are_deterministic() {
        let all = Array2::from_elem((60, 120), true);
        let inks = [ink("wet", [120, 160, 200], all)];
        let a = simulate(&inks, (60, 120), 2.0, 1.0, Some(0.2));
        let b = simulate(&inks, (60, 120), 2.0, 1.0, Some(0.2));
        assert_eq!(a, b);
        let mut l = a.clone();
        label(&mut l);
        assert_ne!(l, a);
        assert_eq!(px(&l, 59, 0), [255, 255, 255]);
    }
}

//! Shared colour science in f64: sRGB (encoded, in [0, 1]) to linear RGB to CIE XYZ (D65) to
//! CIE L*a*b* (1976), both ways, and the CIE76 colour difference.
//!
//! - sRGB transfer function of IEC 61966-2-1: `c / 12.92` up to 0.04045, else
//!   `((c + 0.055) / 1.055)^2.4`; the inverse `12.92 l` up to 0.0031308, else
//!   `1.055 l^(1/2.4) - 0.055`.
//! - Linear sRGB to XYZ with the matrix derived from the sRGB primaries and the D65 white
//!   (Lindbloom's 7-digit values, whose rows sum to the white below, so sRGB white is exactly
//!   neutral); the inverse is that matrix's exact inverse, computed at compile time.
//! - CIE 1976 L*a*b* relative to the D65 white (0.95047, 1.0, 1.08883), with the CIE's exact
//!   constants ε = 216/24389 and κ = 24389/27 for the linear segment near black.
//!
//! Values outside the sRGB gamut pass through unclamped; [`lab_to_srgb`] may return values
//! outside [0, 1], which [`to_u8`] clamps when quantising. [`image_lab`] converts a whole
//! image, rows in parallel.

use ndarray::{Array2, Array3};
use rayon::prelude::*;

use crate::api::Image;

/// The D65 reference white in XYZ, Y normalised to 1.
pub const D65: [f64; 3] = [0.95047, 1.0, 1.08883];

/// Linear sRGB to XYZ (D65), rows X, Y, Z.
pub const RGB_TO_XYZ: [[f64; 3]; 3] = [
    [0.4124564, 0.3575761, 0.1804375],
    [0.2126729, 0.7151522, 0.0721750],
    [0.0193339, 0.1191920, 0.9503041],
];

/// XYZ (D65) to linear sRGB: the inverse of [`RGB_TO_XYZ`].
pub const XYZ_TO_RGB: [[f64; 3]; 3] = invert(RGB_TO_XYZ);

/// CIE ε: the XYZ ratio below which L*a*b* uses its linear segment.
const EPSILON: f64 = 216.0 / 24389.0;
/// CIE κ: the slope of the linear segment.
const KAPPA: f64 = 24389.0 / 27.0;

/// The inverse of a 3x3 matrix by cofactors (the matrix must be invertible).
const fn invert(m: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    let c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
    let c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
    let det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
    [
        [
            c00 / det,
            (m[0][2] * m[2][1] - m[0][1] * m[2][2]) / det,
            (m[0][1] * m[1][2] - m[0][2] * m[1][1]) / det,
        ],
        [
            c01 / det,
            (m[0][0] * m[2][2] - m[0][2] * m[2][0]) / det,
            (m[0][2] * m[1][0] - m[0][0] * m[1][2]) / det,
        ],
        [
            c02 / det,
            (m[0][1] * m[2][0] - m[0][0] * m[2][1]) / det,
            (m[0][0] * m[1][1] - m[0][1] * m[1][0]) / det,
        ],
    ]
}

fn apply(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// An sRGB-encoded channel value to linear light.
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A linear-light channel value to sRGB encoding.
pub fn linear_to_srgb(l: f64) -> f64 {
    if l <= 0.0031308 {
        12.92 * l
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// Linear sRGB to XYZ (D65).
pub fn linear_to_xyz(rgb: [f64; 3]) -> [f64; 3] {
    apply(&RGB_TO_XYZ, rgb)
}

/// XYZ (D65) to linear sRGB.
pub fn xyz_to_linear(xyz: [f64; 3]) -> [f64; 3] {
    apply(&XYZ_TO_RGB, xyz)
}

fn lab_f(t: f64) -> f64 {
    if t > EPSILON {
        t.cbrt()
    } else {
        (KAPPA * t + 16.0) / 116.0
    }
}

fn lab_f_inv(f: f64) -> f64 {
    let t = f * f * f;
    if t > EPSILON {
        t
    } else {
        (116.0 * f - 16.0) / KAPPA
    }
}

/// XYZ (D65) to CIE L*a*b*.
pub fn xyz_to_lab(xyz: [f64; 3]) -> [f64; 3] {
    let fx = lab_f(xyz[0] / D65[0]);
    let fy = lab_f(xyz[1] / D65[1]);
    let fz = lab_f(xyz[2] / D65[2]);
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// CIE L*a*b* to XYZ (D65).
pub fn lab_to_xyz(lab: [f64; 3]) -> [f64; 3] {
    let fy = (lab[0] + 16.0) / 116.0;
    let fx = fy + lab[1] / 500.0;
    let fz = fy - lab[2] / 200.0;
    let y = if lab[0] > KAPPA * EPSILON {
        fy * fy * fy
    } else {
        lab[0] / KAPPA
    };
    [lab_f_inv(fx) * D65[0], y * D65[1], lab_f_inv(fz) * D65[2]]
}

/// An sRGB-encoded colour (channels in [0, 1]) to CIE L*a*b*.
pub fn srgb_to_lab(rgb: [f64; 3]) -> [f64; 3] {
    xyz_to_lab(linear_to_xyz(rgb.map(srgb_to_linear)))
}

/// CIE L*a*b* to sRGB encoding; out-of-gamut colours give channels outside [0, 1].
pub fn lab_to_srgb(lab: [f64; 3]) -> [f64; 3] {
    xyz_to_linear(lab_to_xyz(lab)).map(linear_to_srgb)
}

/// An 8-bit sRGB colour to CIE L*a*b*.
pub fn srgb8_to_lab(rgb: [u8; 3]) -> [f64; 3] {
    srgb_to_lab(rgb.map(|c| c as f64 / 255.0))
}

/// CIE L*a*b* to the nearest 8-bit sRGB colour, clamped to the gamut per channel.
pub fn lab_to_srgb8(lab: [f64; 3]) -> [u8; 3] {
    lab_to_srgb(lab).map(to_u8)
}

/// An sRGB channel in [0, 1] to 8 bits: clamped, then rounded to the nearest of 0..=255.
pub fn to_u8(c: f64) -> u8 {
    if c.is_nan() {
        return 0;
    }
    (c.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// A picture's colour moved to the 8-bit level a PNG of it shows (`k / 255`, with `k` as
/// the export rounds it), so the picture is stored run-length coded (see `codec`) and its
/// PNG is unchanged.
pub fn on_8bit_levels(c: [f32; 3]) -> [f32; 3] {
    c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() / 255.0)
}

/// The L* channel of a Lab raster (as [`image_lab`] gives).
pub fn lightness_of(lab: &Array3<f32>) -> Array2<f32> {
    lab.index_axis(ndarray::Axis(2), 0).to_owned()
}

/// The squared CIE76 colour difference (squared Euclidean distance in L*a*b*).
pub fn delta_e76_squared(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (dl, da, db) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    dl * dl + da * da + db * db
}

/// The squared CIE94 colour difference ΔE*94 of `a` (the reference, whose chroma sets the
/// weights) and `b`, with the graphic-arts weights.
pub fn delta_e94_squared(a: [f64; 3], b: [f64; 3]) -> f64 {
    // CIE94, graphic-arts weights (kL = 1, K1 = 0.045, K2 = 0.015), `a` the reference
    let dl = a[0] - b[0];
    let c1 = (a[1] * a[1] + a[2] * a[2]).sqrt();
    let c2 = (b[1] * b[1] + b[2] * b[2]).sqrt();
    let dc = c1 - c2;
    let (da, db) = (a[1] - b[1], a[2] - b[2]);
    let dh2 = (da * da + db * db - dc * dc).max(0.0);
    let (sc, sh) = (1.0 + 0.045 * c1, 1.0 + 0.015 * c1);
    dl * dl + (dc / sc) * (dc / sc) + dh2 / (sh * sh)
}

/// CIE76 ΔE*ab, the Euclidean distance in Lab.
pub fn delta_e76(a: [f64; 3], b: [f64; 3]) -> f64 {
    delta_e76_squared(a, b).sqrt()
}

/// `"#rrggbb"` for an 8-bit colour.
pub fn to_hex(rgb: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2])
}

/// The colour written `"#rrggbb"` (either case), or `None` when it is not of that form.
pub fn parse_hex(text: &str) -> Option<[u8; 3]> {
    let digits = text.strip_prefix('#')?;
    if digits.len() != 6 || !digits.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let channel = |i: usize| u8::from_str_radix(&digits[i..i + 2], 16).ok();
    Some([channel(0)?, channel(2)?, channel(4)?])
}

/// Per pixel CIE Lab of an sRGB image.
pub fn image_lab(img: &Image) -> Array3<f32> {
    let (h, w) = (img.height(), img.width());
    lab_rows(h, w, |y, x| {
        srgb_to_lab([0, 1, 2].map(|k| img.rgb[[y, x, k]] as f64))
    })
}

/// An (h, w, 3) array of `f(y, x)`, rows in parallel.
pub fn lab_rows(h: usize, w: usize, f: impl Fn(usize, usize) -> [f64; 3] + Sync) -> Array3<f32> {
    let mut data = vec![0f32; h * w * 3];
    data.par_chunks_mut((w * 3).max(1))
        .enumerate()
        .for_each(|(y, row)| {
            for x in 0..w {
                for (k, v) in f(y, x).into_iter().enumerate() {
                    row[3 * x + k] = v as f32;
                }
            }
        });
    Array3::from_shape_vec((h, w, 3), data).expect("shape matches")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= tol)
    }

    #[test]
    fn white_is_neutral_and_black_is_zero() {
        let white = srgb_to_lab([1.0, 1.0, 1.0]);
        assert!(close(white, [100.0, 0.0, 0.0], 1e-4), "{white:?}");
        let black = srgb_to_lab([0.0, 0.0, 0.0]);
        assert_eq!(black, [0.0, 0.0, 0.0]);
        // every gray is neutral
        for v in [0.01, 0.2, 0.5, 0.9] {
            let g = srgb_to_lab([v, v, v]);
            assert!(g[1].abs() < 1e-4 && g[2].abs() < 1e-4, "{v}: {g:?}");
        }
    }

    #[test]
    fn primaries_match_published_values() {
        // Lindbloom's calculator and colormine (D65, sRGB)
        let cases = [
            ([1.0, 0.0, 0.0], [53.2408, 80.0925, 67.2032]),
            ([0.0, 1.0, 0.0], [87.7347, -86.1827, 83.1793]),
            ([0.0, 0.0, 1.0], [32.2970, 79.1875, -107.8602]),
            ([0.5, 0.5, 0.5], [53.3889, 0.0, 0.0]),
        ];
        for (rgb, lab) in cases {
            let got = srgb_to_lab(rgb);
            assert!(close(got, lab, 2e-3), "{rgb:?}: {got:?} vs {lab:?}");
        }
        // the XYZ of red is the matrix's first column
        let xyz = linear_to_xyz([1.0, 0.0, 0.0]);
        assert!(close(xyz, [0.4124564, 0.2126729, 0.0193339], 1e-12));
    }

    #[test]
    fn transfer_function_is_continuous_and_inverts() {
        // both branches meet at the break point
        let lo = 0.04045 / 12.92;
        let hi = ((0.04045f64 + 0.055) / 1.055).powf(2.4);
        assert!((lo - hi).abs() < 1e-7);
        for i in 0..=1000 {
            let c = i as f64 / 1000.0;
            let back = linear_to_srgb(srgb_to_linear(c));
            assert!((back - c).abs() < 1e-12, "{c}: {back}");
        }
        assert_eq!(srgb_to_linear(1.0), 1.0);
    }

    #[test]
    fn matrices_are_inverse() {
        for (i, row) in RGB_TO_XYZ.iter().enumerate() {
            for j in 0..3 {
                let v: f64 = row.iter().zip(&XYZ_TO_RGB).map(|(a, col)| a * col[j]).sum();
                assert!((v - (i == j) as u8 as f64).abs() < 1e-14, "({i}, {j}): {v}");
            }
        }
    }

    #[test]
    fn lab_round_trips() {
        // a grid over the sRGB cube, including the dark linear segment
        for r in 0..=10 {
            for g in 0..=10 {
                for b in 0..=10 {
                    let rgb = [r as f64 / 10.0, g as f64 / 10.0, b as f64 * 0.003];
                    let back = lab_to_srgb(srgb_to_lab(rgb));
                    assert!(close(back, rgb, 1e-10), "{rgb:?} -> {back:?}");
                }
            }
        }
        // every 8-bit value of each channel survives quantisation
        for v in 0..=255u8 {
            for rgb in [[v, 0, 0], [0, v, 0], [0, 0, v], [v, v, v], [v, 255 - v, v / 2]] {
                assert_eq!(lab_to_srgb8(srgb8_to_lab(rgb)), rgb);
            }
        }
    }

    #[test]
    fn lab_segments_meet() {
        // L* = 8 is where the cube root meets the linear segment
        let y = EPSILON;
        assert!((xyz_to_lab([y * D65[0], y, y * D65[2]])[0] - 8.0).abs() < 1e-9);
        let xyz = lab_to_xyz([8.0, 0.0, 0.0]);
        assert!((xyz[1] - EPSILON).abs() < 1e-12);
        let xyz = lab_to_xyz([4.0, 10.0, -10.0]);
        assert!(close(xyz_to_lab(xyz), [4.0, 10.0, -10.0], 1e-10));
    }

    #[test]
    fn delta_e_is_euclidean() {
        assert_eq!(delta_e76([50.0, 10.0, 0.0], [50.0, 13.0, 4.0]), 5.0);
        assert_eq!(delta_e76_squared([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]), 0.0);
    }

    #[test]
    fn hex_round_trips() {
        assert_eq!(to_hex([255, 8, 170]), "#ff08aa");
        assert_eq!(parse_hex("#ff08aa"), Some([255, 8, 170]));
        assert_eq!(parse_hex("#FF08AA"), Some([255, 8, 170]));
        for bad in ["ff08aa", "#ff08a", "#ff08aag", "#gg08aa", "#ff08aa0", ""] {
            assert_eq!(parse_hex(bad), None, "{bad}");
        }
        assert_eq!(to_u8(1.2), 255);
        assert_eq!(to_u8(-0.1), 0);
        assert_eq!(to_u8(0.5), 128);
    }
}

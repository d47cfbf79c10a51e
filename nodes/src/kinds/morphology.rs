//! `morphology`: binary dilation, erosion, opening and closing of a mask with a disk.
//!
//! The disk of radius `r` px is every integer offset with `dx² + dy² <= r²` (so fractional
//! radii matter: 1.5 px includes the diagonals, 1 px does not); a radius above 0 but under one
//! pixel is one pixel, the 3x3 cross, so a radius in mm acts at every print scale. Both operations use the exact
//! Euclidean distance transform up to the radius ([`crate::raster::within`]; past 48 px the
//! full [`crate::raster::squared_edt`], so a large radius costs no more): dilation keeps the pixels within `r` of a true pixel, erosion keeps the true pixels
//! farther than `r` from every false one.
//!
//! Border: the disk is clipped to the image, so only pixels inside it count. For dilation the
//! outside is never true (nothing grows in from the edge); for erosion it is never false (a
//! region touching the edge is not eaten from that side). The two are then adjoint on the
//! image, so `open` (erode, then dilate) and `close` (dilate, then erode) are true openings
//! and closings: `open` never adds a pixel, `close` never removes one, both are idempotent,
//! and neither is biased by the border.

use ndarray::Array2;

use crate::api::*;
use crate::raster::within;

pub const KIND: NodeKind = NodeKind {
    name: "morphology",
    version: 2,
    doc: "dilate, erode, open or close a mask with a disk",
    inputs: &[PortSpec::new("mask", PortType::Mask, "the mask to transform")],
    outputs: &[PortSpec::new("mask", PortType::Mask, "the transformed mask, same size")],
    params: &[
        ParamSpec {
            name: "operation",
            ty: ParamType::Choice(&["dilate", "erode", "open", "close"]),
            default: Default::Choice("close"),
            unit: "",
            doc: "dilate grows the mask by the radius, erode shrinks it, open removes parts narrower than the disk, close fills gaps narrower than it",
        },
        ParamSpec {
            name: "radius",
            ty: ParamType::Length { min: 0.0, max: 1000.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "the radius of the disk; 0 leaves the mask unchanged",
        },
    ],
    run,
};

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let mask = inputs.mask("mask")?;
    let operation = params.choice("operation")?;
    let radius = params.length("radius")?;
    let (h, w) = mask.dim();
    let r = radius.to_radius_px(ctx.scale_for(w, h));
    if !r.is_finite() || r < 0.0 {
        return Err(NodeError::new(format!(
            "parameter \"radius\" ({radius}) is {r} px, not a finite length of at least 0"
        )));
    }
    // dx² + dy² <= r² for integers is dx² + dy² <= floor(r²); saturates for absurd radii
    let r2 = (r * r).floor() as u64;
    let out = match operation {
        "dilate" => dilate(mask, r2),
        "erode" => erode(mask, r2),
        "open" => dilate(&erode(mask, r2), r2),
        "close" => erode(&dilate(mask, r2), r2),
        other => {
            return Err(NodeError::new(format!(
                "parameter \"operation\" is {other:?}, not one of \"dilate\", \"erode\", \"open\", \"close\""
            )))
        }
    };
    Ok(Outputs::from([("mask", Value::Mask(out))]))
}

/// The pixels within squared distance `r2` of a true pixel of `mask`.
fn dilate(mask: &Array2<bool>, r2: u64) -> Array2<bool> {
    within(mask, r2)
}

/// The pixels farther than squared distance `r2` from every false pixel of `mask`.
fn erode(mask: &Array2<bool>, r2: u64) -> Array2<bool> {
    within(&mask.mapv(|b| !b), r2).mapv(|b| !b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn random_mask(h: usize, w: usize, one_in: u64, seed: u64) -> Array2<bool> {
        let mut state = seed;
        Array2::from_shape_fn((h, w), |_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33).is_multiple_of(one_in)
        })
    }

    fn morph(mask: &Array2<bool>, operation: &str, radius: Length) -> Array2<bool> {
        let inputs = Inputs::new(BTreeMap::from([("mask", Arc::new(Value::Mask(mask.clone())))]));
        let params = Params::new(BTreeMap::from([
            ("operation".to_string(), ParamValue::Choice(operation.to_string())),
            ("radius".to_string(), ParamValue::Length(radius)),
        ]));
        let ctx = Context::default();
        match (KIND.run)(&inputs, &params, &ctx).unwrap().remove("mask") {
            Some(Value::Mask(m)) => m,
            other => panic!("unexpected output {other:?}"),
        }
    }

    /// The disk offsets of radius `r`, straight from the definition; a radius under one
    /// pixel (but above 0) acts as one pixel, the 3x3 cross.
    fn disk(r: f64) -> Vec<(isize, isize)> {
        let r = if r > 0.0 && r < 1.0 { 1.0 } else { r };
        let n = r.ceil() as isize;
        let mut offsets = Vec::new();
        for dy in -n..=n {
            for dx in -n..=n {
                if ((dx * dx + dy * dy) as f64) <= r * r {
                    offsets.push((dy, dx));
                }
            }
        }
        offsets
    }

    /// Brute force: `any` (dilate) or `all` (erode) of the in-image pixels under the disk.
    fn brute(mask: &Array2<bool>, r: f64, dilate: bool) -> Array2<bool> {
        let (h, w) = mask.dim();
        let d = disk(r);
        Array2::from_shape_fn((h, w), |(y, x)| {
            let mut under = d.iter().filter_map(|&(dy, dx)| {
                let (sy, sx) = (y as isize + dy, x as isize + dx);
                let inside = sy >= 0 && sx >= 0 && (sy as usize) < h && (sx as usize) < w;
                inside.then(|| mask[[sy as usize, sx as usize]])
            });
            if dilate {
                under.any(|b| b)
            } else {
                under.all(|b| b)
            }
        })
    }

    const RADII: [f64; 9] = [0.0, 0.5, 1.0, 1.5, std::f64::consts::SQRT_2, 2.0, 2.9, 4.3, 25.0];

    #[test]
    fn matches_brute_force_disks_on_random_masks() {
        for (seed, (h, w, one_in)) in [(19, 23, 4), (16, 16, 2), (1, 30, 3), (25, 9, 12), (12, 14, 1)]
            .into_iter()
            .enumerate()
        {
            let m = random_mask(h, w, one_in, seed as u64 + 11);
            for r in RADII {
                let px = Length::px(r);
                let (bd, be) = (brute(&m, r, true), brute(&m, r, false));
                assert_eq!(morph(&m, "dilate", px), bd, "dilate r {r} on {m:?}");
                assert_eq!(morph(&m, "erode", px), be, "erode r {r} on {m:?}");
                assert_eq!(morph(&m, "open", px), brute(&be, r, true), "open r {r}");
                assert_eq!(morph(&m, "close", px), brute(&bd, r, false), "close r {r}");
            }
        }
    }

    #[test]
    fn radius_zero_is_the_identity_and_under_a_pixel_is_one_pixel() {
        let m = random_mask(20, 17, 3, 5);
        for op in ["dilate", "erode", "open", "close"] {
            assert_eq!(morph(&m, op, Length::mm(0.0)), m, "{op}");
            let below = morph(&m, op, Length::px(0.9));
            assert_ne!(below, m, "{op} below one pixel acts");
            assert_eq!(below, morph(&m, op, Length::px(1.0)), "{op} below one pixel");
        }
    }

    #[test]
    fn open_and_close_are_idempotent_and_ordered() {
        for seed in 0..4 {
            let m = random_mask(40, 33, 3, seed);
            for r in [1.0, 2.5, 4.0] {
                let px = Length::px(r);
                let opened = morph(&m, "open", px);
                let closed = morph(&m, "close", px);
                assert_eq!(morph(&opened, "open", px), opened, "open twice, r {r}");
                assert_eq!(morph(&closed, "close", px), closed, "close twice, r {r}");
                for ((o, c), v) in opened.iter().zip(&closed).zip(&m) {
                    assert!(!o || *v, "open added a pixel");
                    assert!(!v || *c, "close removed a pixel");
                }
                assert_ne!(opened, closed);
            }
        }
    }

    #[test]
    fn border_neither_grows_nor_eats() {
        // the left half of the image, touching three borders
        let m = Array2::from_shape_fn((12, 20), |(_, x)| x < 10);
        let eroded = morph(&m, "erode", Length::px(3.0));
        assert_eq!(eroded, Array2::from_shape_fn((12, 20), |(_, x)| x < 7));
        let full = Array2::from_elem((6, 6), true);
        assert_eq!(morph(&full, "erode", Length::px(50.0)), full);
        let empty = Array2::from_elem((6, 6), false);
        assert_eq!(morph(&empty, "dilate", Length::px(50.0)), empty);
        assert_eq!(morph(&empty, "close", Length::px(50.0)), empty);
    }

    #[test]
    fn close_fills_a_gap_and_open_removes_a_speck() {
        let mut m = Array2::from_shape_fn((15, 15), |(y, x)| (3..12).contains(&y) && (3..12).contains(&x));
        m[[7, 7]] = false; // a one-pixel hole
        let closed = morph(&m, "close", Length::px(1.0));
        assert!(closed[[7, 7]]);
        let mut m = Array2::from_elem((15, 15), false);
        m[[2, 2]] = true;
        m.slice_mut(ndarray::s![5..12, 5..12]).fill(true);
        let opened = morph(&m, "open", Length::px(2.0));
        assert!(!opened[[2, 2]]);
        assert!(opened[[8, 8]]);
    }

    #[test]
    fn radius_in_millimetres_uses_the_print_scale() {
        let m = random_mask(30, 30, 5, 9);
        // no print size: 4 px per mm
        assert_eq!(
            morph(&m, "dilate", Length::mm(0.5)),
            morph(&m, "dilate", Length::px(2.0))
        );
        assert_ne!(
            morph(&m, "dilate", Length::mm(0.5)),
            morph(&m, "dilate", Length::px(1.0))
        );
    }

    #[test]
    fn same_bits_on_any_number_of_threads() {
        let m = random_mask(90, 70, 7, 3);
        let on = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| morph(&m, "close", Length::px(3.5)))
        };
        assert_eq!(on(1), on(4));
    }
}

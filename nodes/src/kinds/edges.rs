//! `edges`: the Canny edges that the masking block keeps white and the wet colour blocks do
//! not grow across (thesis 3.2.3 "Detail Woodblocks", 3.4.1).
//!
//! Steps, as the thesis' implementation details give them:
//! 1. gray as OpenCV's `cvtColor(RGB2GRAY)` on the 8-bit photo;
//! 2. optional pre-smoothing, appendix B.1.1's first step: a gray opening then closing with a
//!    disk of `smooth` (0.25 mm; 0 skips it), which removes specks narrower than the disk;
//!    this and the closing's disk are at least one pixel (the 3x3 cross, OpenCV's smallest
//!    ellipse), so the thesis' steps act at every print scale, not only at its 4 px/mm;
//! 3. Canny with OpenCV's semantics (`cv::Canny(gray, 34, 45)`, see [`crate::canny`]);
//! 4. a closing (dilate, then erode) with a disk of `close_radius` (0.5 mm) to fill the small
//!    holes of the edges, by exact Euclidean distance transforms as the `morphology` kind;
//! 5. edges on the wet/dry boundary are dropped, being already visible: every edge pixel
//!    within `boundary_margin` of a pixel whose 4-neighbour has the other wetness;
//! 6. optionally (not in the thesis; 0 keeps everything) edge pieces shorter than
//!    `min_length` are dropped: 8-connected components whose bounding-box diagonal is
//!    shorter, the specks fur or paper texture leaves, which would print as masking-fluid
//!    dots;
//! 7. with the `colors` input (ours, issue 30; unwired, the thesis' edges), an edge pixel is
//!    kept only where it separates paints that would harm each other by bleeding: within
//!    `separation` (1 mm) of it lie pixels of two colours whose paints differ by at least
//!    `min_paint_contrast` (25 ΔE, CIE76). An edge inside one colour region (fur, rock
//!    texture, a reflection) is no masking line: it printed as white dashes. Step 6 then
//!    runs on what is left, so a kept edge is at least `min_length` long.

use ndarray::Array2;

use crate::api::*;
use crate::raster::within;
use crate::{canny, superpixels};

pub const KIND: NodeKind = NodeKind {
    name: "edges",
    version: 3,
    doc: "Canny edges (OpenCV semantics), closed with a disk, without those on the wet/dry boundary",
    inputs: &[
        PortSpec::new("image", PortType::Image, "the photograph"),
        PortSpec::optional(
            "water",
            PortType::Mask,
            "the water map; edges along its wet/dry boundary are dropped (unwired: all kept)",
        ),
        PortSpec::optional(
            "colors",
            PortType::Labels,
            "the colour map; edges are kept only between paints that differ (unwired: all kept)",
        ),
    ],
    outputs: &[PortSpec::new(
        "edges",
        PortType::Mask,
        "the edge pixels, same size as the photo",
    )],
    params: &[
        ParamSpec {
            name: "canny_low",
            ty: ParamType::Float {
                min: 0.0,
                max: 2040.0,
            },
            default: Default::Float(34.0),
            unit: "0-255",
            doc: "Canny's low hysteresis threshold on the L1 Sobel magnitude of the 0-255 gray",
        },
        ParamSpec {
            name: "canny_high",
            ty: ParamType::Float {
                min: 0.0,
                max: 2040.0,
            },
            default: Default::Float(45.0),
            unit: "0-255",
            doc: "Canny's high hysteresis threshold",
        },
        ParamSpec {
            name: "smooth",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "radius of the gray opening then closing before Canny (appendix B.1.1, where it is 0.25 mm; ours 0.5 mm keeps fur, ripples and JPEG noise from becoming masking-fluid dots); 0 = none",
        },
        ParamSpec {
            name: "close_radius",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "radius of the closing that fills small holes in the edges",
        },
        ParamSpec {
            name: "boundary_margin",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "edge pixels this close to the wet/dry boundary are dropped",
        },
        ParamSpec {
            name: "min_length",
            ty: ParamType::Length {
                min: 0.0,
                max: 1000.0,
            },
            default: Default::Length(Length::mm(2.0)),
            unit: "mm",
            doc: "edge pieces whose extent (bounding-box diagonal) is shorter are dropped (ours; the thesis keeps all: 0)",
        },
        ParamSpec {
            name: "separation",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(1.0)),
            unit: "mm",
            doc: "with colors: an edge is kept where two differing paints lie within this of it",
        },
        ParamSpec {
            name: "min_paint_contrast",
            ty: ParamType::Float { min: 0.0, max: 400.0 },
            default: Default::Float(25.0),
            unit: "ΔE",
            doc: "with colors: the least CIE76 difference of two paints an edge must separate",
        },
    ],
    run,
};

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let image = inputs.image("image")?;
    let (w, h) = (image.width(), image.height());
    let water = match inputs.get("water") {
        Some(_) => {
            let m = inputs.mask("water")?;
            if m.dim() != (h, w) {
                return Err(NodeError::new(format!(
                    "the water map is {}x{} px but the photo is {w}x{h} px",
                    m.dim().1,
                    m.dim().0
                )));
            }
            Some(m)
        }
        None => None,
    };
    let scale = ctx.scale_for(w, h);
    let px = |name: &str| -> Result<f64, NodeError> { Ok(params.length(name)?.to_px(scale)) };
    let radius = |name: &str| -> Result<f64, NodeError> { Ok(params.length(name)?.to_radius_px(scale)) };
    let colors = inputs
        .get("colors")
        .map(|_| inputs.labels("colors"))
        .transpose()?;
    if let Some(c) = colors.filter(|c| c.labels.dim() != (h, w)) {
        return Err(NodeError::new(format!(
            "the colour map is {}x{} px but the photo is {w}x{h} px",
            c.labels.dim().1,
            c.labels.dim().0
        )));
    }
    let min_length = px("min_length")?;
    let mut edges = edges(
        image,
        water,
        params.float("canny_low")?,
        params.float("canny_high")?,
        radius("smooth")?,
        radius("close_radius")?,
        px("boundary_margin")?,
        if colors.is_some() { 0.0 } else { min_length },
    );
    if let Some(c) = colors {
        let keep = separating(c, px("separation")?, params.float("min_paint_contrast")?);
        edges.zip_mut_with(&keep, |e, &k| *e &= k);
        if min_length > 0.0 {
            drop_short(&mut edges, min_length);
        }
    }
    Ok(Outputs::from([("edges", Value::Mask(edges))]))
}

/// The pixels within `r` px of a true pixel (the `morphology` kind's dilation).
pub(crate) fn dilate_mask(mask: &Array2<bool>, r: f64) -> Array2<bool> {
    let r2 = (r * r).floor() as u64;
    within(mask, r2)
}

/// The true pixels farther than `r` px from every false one (the `morphology` kind's erosion).
pub(crate) fn erode_mask(mask: &Array2<bool>, r: f64) -> Array2<bool> {
    let r2 = (r * r).floor() as u64;
    within(&mask.mapv(|b| !b), r2).mapv(|b| !b)
}

/// The pixels with a 4-neighbour of the other value.
pub(crate) fn boundary(mask: &Array2<bool>) -> Array2<bool> {
    let (h, w) = mask.dim();
    Array2::from_shape_fn((h, w), |(y, x)| {
        let v = mask[[y, x]];
        (y > 0 && mask[[y - 1, x]] != v)
            || (y + 1 < h && mask[[y + 1, x]] != v)
            || (x > 0 && mask[[y, x - 1]] != v)
            || (x + 1 < w && mask[[y, x + 1]] != v)
    })
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn edges(
    image: &Image,
    water: Option<&Array2<bool>>,
    low: f64,
    high: f64,
    smooth: f64,
    close: f64,
    margin: f64,
    min_length: f64,
) -> Array2<bool> {
    let mut gray = superpixels::gray_u8(image);
    if smooth >= 1.0 {
        gray = superpixels::close(&superpixels::open(&gray, smooth), smooth);
    }
    let raw = canny::canny_u8(&gray, low, high);
    let mut e = if close >= 1.0 {
        erode_mask(&dilate_mask(&raw, close), close)
    } else {
        raw
    };
    if let Some(water) = water {
        let near = dilate_mask(&boundary(water), margin);
        e.zip_mut_with(&near, |e, &n| *e &= !n);
    }
    if min_length > 0.0 {
        drop_short(&mut e, min_length);
    }
    e
}

/// The pixels within `r` px of two colours of `colors` whose paints differ by at least
/// `contrast` (CIE76).
fn separating(colors: &LabelMap, r: f64, contrast: f64) -> Array2<bool> {
    let (h, w) = colors.labels.dim();
    let lab: Vec<[f64; 3]> = colors
        .colors
        .iter()
        .map(|&c| crate::color::srgb8_to_lab(c))
        .collect();
    let near: Vec<Array2<bool>> = (0..colors.regions())
        .map(|c| dilate_mask(&colors.labels.mapv(|l| l == c as u32), r))
        .collect();
    let mut keep = Array2::from_elem((h, w), false);
    for a in 0..near.len() {
        for b in a + 1..near.len() {
            if crate::color::delta_e76(lab[a], lab[b]) < contrast {
                continue;
            }
            for ((k, &na), &nb) in keep.iter_mut().zip(near[a].iter()).zip(near[b].iter()) {
                *k |= na && nb;
            }
        }
    }
    keep
}

/// Clears the 8-connected components whose bounding-box diagonal is below `min_length` px.
fn drop_short(mask: &mut Array2<bool>, min_length: f64) {
    let (h, w) = mask.dim();
    let mut seen = Array2::from_elem((h, w), false);
    let mut stack = Vec::new();
    let mut members = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if !mask[[y, x]] || seen[[y, x]] {
                continue;
            }
            seen[[y, x]] = true;
            stack.push((y, x));
            members.clear();
            let (mut y0, mut y1, mut x0, mut x1) = (y, y, x, x);
            while let Some((cy, cx)) = stack.pop() {
                members.push((cy, cx));
                (y0, y1, x0, x1) = (y0.min(cy), y1.max(cy), x0.min(cx), x1.max(cx));
                for ny in cy.saturating_sub(1)..=(cy + 1).min(h - 1) {
                    for nx in cx.saturating_sub(1)..=(cx + 1).min(w - 1) {
                        if mask[[ny, nx]] && !seen[[ny, nx]] {
                            seen[[ny, nx]] = true;
                            stack.push((ny, nx));
                        }
                    }
                }
            }
            let (dy, dx) = ((y1 - y0 + 1) as f64, (x1 - x0 + 1) as f64);
            if (dy * dy + dx * dx).sqrt() < min_length {
                for &p in &members {
                    mask[p] = false;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    fn image(f: impl Fn(usize, usize) -> f32, h: usize, w: usize) -> Image {
        Image {
            rgb: Array3::from_shape_fn((h, w, 3), |(y, x, _)| f(y, x)),
            alpha: None,
        }
    }

    #[test]
    fn a_step_gives_a_line_and_a_flat_image_none() {
        let img = image(|_, x| if x < 20 { 0.2 } else { 0.8 }, 30, 40);
        let e = edges(&img, None, 34.0, 45.0, 1.0, 2.0, 2.0, 0.0);
        for y in 0..30 {
            let cols: Vec<usize> = (0..40).filter(|&x| e[[y, x]]).collect();
            assert!(
                !cols.is_empty() && cols.iter().all(|&x| (18..=21).contains(&x)),
                "row {y}: {cols:?}"
            );
        }
        let flat = image(|_, _| 0.5, 30, 40);
        assert!(edges(&flat, None, 34.0, 45.0, 1.0, 2.0, 2.0, 0.0)
            .iter()
            .all(|&b| !b));
    }

    #[test]
    fn edges_on_the_wet_dry_boundary_are_dropped_others_kept() {
        // two steps: one at x = 20 on the wet/dry boundary, one at x = 40 inside the wet area
        let img = image(|_, x| [0.2, 0.6, 0.9][(x / 20).min(2)], 30, 60);
        let water = Array2::from_shape_fn((30, 60), |(_, x)| x >= 20);
        let e = edges(&img, Some(&water), 34.0, 45.0, 0.0, 2.0, 2.0, 0.0);
        let kept = edges(&img, None, 34.0, 45.0, 0.0, 2.0, 2.0, 0.0);
        assert!((0..30).all(|y| !(15..25).any(|x| e[[y, x]])));
        assert!((0..30).any(|y| (15..25).any(|x| kept[[y, x]])));
        assert!((0..30).all(|y| (38..42).any(|x| e[[y, x]])));
    }

    #[test]
    fn short_pieces_are_dropped_long_ones_kept() {
        let mut m = Array2::from_elem((20, 30), false);
        m[[3, 3]] = true;
        m[[4, 4]] = true; // a diagonal speck, extent 2x2
        for x in 5..25 {
            m[[12, x]] = true;
        }
        let mut a = m.clone();
        drop_short(&mut a, 3.0);
        assert!(!a[[3, 3]] && !a[[4, 4]] && a[[12, 10]]);
        let mut b = m.clone();
        drop_short(&mut b, 2.5);
        assert_eq!(b, m);
    }

    #[test]
    fn the_thesis_smoothing_acts_below_its_4_px_per_mm() {
        // a 90 x 60 px photo printed 40 mm wide: 2.25 px/mm, so the default 0.25 mm smoothing
        // is 0.56 px; it must still act as the 3x3 cross and erase a one-pixel dark speck
        // (Canny finds the speck when the smoothing is off)
        let img = image(|y, x| if (y, x) == (30, 45) { 0.0 } else { 0.8 }, 60, 90);
        let ctx = Context {
            print: Some(PrintSize {
                width_mm: Some(40.0),
                height_mm: None,
            }),
            ..Context::default()
        };
        let inputs = Inputs::new(std::collections::BTreeMap::from([(
            "image",
            std::sync::Arc::new(Value::Image(img)),
        )]));
        let found = |extra: &[(&str, ParamValue)]| {
            let out = run(&inputs, &KIND.params_with(extra), &ctx).unwrap();
            match &out["edges"] {
                Value::Mask(m) => m.iter().filter(|&&b| b).count(),
                _ => unreachable!(),
            }
        };
        let none = || ParamValue::Length(Length::mm(0.0));
        // min_length off, so only the smoothing can drop the speck
        let thesis = || ParamValue::Length(Length::mm(0.25));
        let off = [("close_radius", none()), ("min_length", none())];
        assert!(found(&[&off[..], &[("smooth", none())]].concat()) > 0);
        assert_eq!(found(&[&off[..], &[("smooth", thesis())]].concat()), 0);
    }

    #[test]
    fn closing_fills_a_small_gap() {
        // a dark line with a one pixel break: closing with 2 px joins it
        let img = image(|y, x| if y == 15 && x != 20 { 0.0 } else { 1.0 }, 30, 40);
        let raw = edges(&img, None, 34.0, 45.0, 0.0, 0.0, 0.0, 0.0);
        let closed = edges(&img, None, 34.0, 45.0, 0.0, 2.0, 0.0, 0.0);
        assert!((0..30).any(|y| !raw[[y, 20]] && closed[[y, 20]]));
        assert!(
            raw.iter().zip(closed.iter()).all(|(r, c)| !r || *c),
            "closing removed a pixel"
        );
    }

    #[test]
    fn only_edges_between_differing_paints_are_kept() {
        // three columns of colour: two near paints, then a far one
        let colors = LabelMap {
            labels: Array2::from_shape_fn((20, 30), |(_, x)| (x / 10) as u32),
            colors: vec![[200, 200, 200], [190, 195, 200], [40, 30, 20]],
            names: vec![],
        };
        let keep = separating(&colors, 1.5, 25.0);
        assert!(
            !keep[[10, 10]] && !keep[[10, 9]],
            "the near paints need no mask between them"
        );
        assert!(keep[[10, 20]] && keep[[10, 19]], "the far ones do");
        assert!(!keep[[10, 5]] && !keep[[10, 25]], "nor inside a region");
    }
}

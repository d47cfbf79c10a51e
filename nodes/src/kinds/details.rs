//! `details`: the detail woodblocks (thesis 3.2.3 "Detail Woodblocks", appendix B.1.1),
//! printed last, once the water has dried, with a darker paint of each colour.
//!
//! `method = "tonal"` (the default, ours, issue 30): a detail goes where the photo is darker
//! than the paint its colour prints there by at least `contrast` (15 L*, half the darker
//! paint's 30), its L* blurred by σ = `scale` (0.3 mm) so the shapes follow the photo and not
//! its grain, and also (in linear light, across regions) blurred by σ = `print_scale` (1 mm,
//! the scale the print is seen and `woodblock-check` compares at) it is at least
//! `print_contrast` (20 L*) darker, so a thin dark thread that the eye averages away is no
//! hard dark line on the print (the detail paint is 30 darker: a dark spot the photo, seen at
//! that scale, does not have); the shapes are opened then closed by a disk of radius `hold` (0.35 mm, half the
//! narrowest relief the wood holds) and pieces and holes under `min_area` (1 mm²) are dropped
//! and filled (see [`crate::tone`]). A detail block then prints dark where the photo is dark,
//! at a scale the print holds: eyes, rims and stripes, never salt-and-pepper on fur. The edges
//! are not added (a Canny edge on texture is no darker tone of the photo).
//!
//! `method = "minima"` (the thesis, B.1.1), two kinds of detail, over the whole image:
//! - small dark regions: the 8-bit gray photo opened then closed with a disk of `smooth`
//!   (0.25 mm), its gray k-means map with `k` = 50 levels (see [`crate::superpixels`]) closed
//!   with a disk of `close` (0.25 mm), both disks at least one pixel (the 3x3 cross) at any
//!   print scale; the superpixels (4-connected pixels of one level) all of
//!   whose neighbours are brighter (non-minima suppression), kept when at most `max_area`
//!   and (not in the thesis; 0 keeps all) at least `min_contrast` gray levels darker than
//!   their darkest neighbour, so plateaus of JPEG noise in a smooth sky are not details;
//! - the edges of the dry area: the `edges` input where the water map is dry.
//!
//! Each detail pixel goes to the block of its colour in the colour map: one layer per
//! colour with details, `detail-<index>`, meta `{"role": "detail", "color", "paint"}` with
//! the colour's own hex (`blocks` darkens it).

use ndarray::Array2;
use serde_json::json;

use crate::api::*;
use crate::kinds::dilate::{check_size, optional_mask, paint_hex};
use crate::kinds::shading::{detail_map, smoothed_gray};
use crate::superpixels;
use crate::tone;

pub const KIND: NodeKind = NodeKind {
    name: "details",
    version: 3,
    doc: "detail blocks per colour: where the photo is darker than the paint (tonal), or small dark gray minima and the edges of the dry area (the thesis)",
    inputs: &[
        PortSpec::new("image", PortType::Image, "the photograph"),
        PortSpec::new(
            "colors",
            PortType::Labels,
            "the colour map (palette index per pixel)",
        ),
        PortSpec::optional(
            "water",
            PortType::Mask,
            "the water map; edges count only where it is dry",
        ),
        PortSpec::optional("edges", PortType::Mask, "the edges (unwired: minima only)"),
    ],
    outputs: &[PortSpec::new(
        "details",
        PortType::Layers,
        "one detail block per colour",
    )],
    params: &[
        ParamSpec {
            name: "method",
            ty: ParamType::Choice(&["tonal", "minima"]),
            default: Default::Choice("tonal"),
            unit: "",
            doc: "tonal (ours): where the photo is darker than the paint at a holdable scale; minima: the thesis' k-means minima and dry edges (B.1.1)",
        },
        ParamSpec {
            name: "scale",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.3)),
            unit: "mm",
            doc: "tonal: σ of the Gaussian the photo's L* is blurred by",
        },
        ParamSpec {
            name: "print_scale",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(1.0)),
            unit: "mm",
            doc: "tonal: the photo must also be `print_contrast` darker than the paint blurred by this σ (0: not checked)",
        },
        ParamSpec {
            name: "print_contrast",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(20.0),
            unit: "L*",
            doc: "tonal: how much darker than the paint the photo must be at `print_scale` (the detail paint is 30 darker: at 20 it is at most some 10 darker than the photo seen there)",
        },
        ParamSpec {
            name: "contrast",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(15.0),
            unit: "L*",
            doc: "tonal: a detail goes where the photo is at least this much darker than the paint",
        },
        ParamSpec {
            name: "hold",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.35)),
            unit: "mm",
            doc: "tonal: radius of the disk the shapes are opened and closed by (parts narrower than twice it go)",
        },
        ParamSpec {
            name: "min_area",
            ty: ParamType::Float { min: 0.0, max: 1e6 },
            default: Default::Float(1.0),
            unit: "mm²",
            doc: "tonal: pieces smaller than this are dropped, holes smaller than this filled",
        },
        ParamSpec {
            name: "k",
            ty: ParamType::Int { min: 2, max: 256 },
            default: Default::Int(50),
            unit: "",
            doc: "gray levels of the k-means map the dark regions are found on",
        },
        ParamSpec {
            name: "smooth",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.25)),
            unit: "mm",
            doc: "radius of the gray opening then closing of the photo",
        },
        ParamSpec {
            name: "close",
            ty: ParamType::Length { min: 0.0, max: 50.0 },
            default: Default::Length(Length::mm(0.25)),
            unit: "mm",
            doc: "radius of the closing of the gray map (removes specks narrower than it)",
        },
        ParamSpec {
            name: "max_area",
            ty: ParamType::Float { min: 0.0, max: 1e6 },
            default: Default::Float(2.0),
            unit: "mm²",
            doc: "dark regions larger than this are not details",
        },
        ParamSpec {
            name: "min_contrast",
            ty: ParamType::Int { min: 0, max: 255 },
            default: Default::Int(12),
            unit: "0-255",
            doc: "a dark region must be this many gray levels darker than all its neighbours (ours, so JPEG noise is no detail; the thesis: 0)",
        },
        ParamSpec {
            name: "dry_edges",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "whether the edges of the dry area are printed as details",
        },
    ],
    run,
};

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let image = inputs.image("image")?;
    let colors = inputs.labels("colors")?;
    let (h, w) = colors.labels.dim();
    check_size("photo", (image.height(), image.width()), (h, w))?;
    let water = optional_mask(inputs, "water", "water map", (h, w))?;
    let edges = if params.bool("dry_edges")? {
        optional_mask(inputs, "edges", "edge mask", (h, w))?
    } else {
        None
    };
    let scale = ctx.scale_for(w, h);
    let px_per_mm = scale.px_per_mm;
    let smooth = params.length("smooth")?.to_radius_px(scale);
    let close = params.length("close")?.to_radius_px(scale);
    let max_px = params.float("max_area")? * px_per_mm * px_per_mm;
    let k = params.int("k")? as usize;
    let contrast = params.int("min_contrast")? as u8;
    let mask = if params.choice("method")? == "tonal" {
        let t = Tonal {
            sigma: params.length("scale")?.to_px(scale),
            seen: params.length("print_scale")?.to_px(scale),
            contrast: params.float("contrast")?,
            print_contrast: params.float("print_contrast")?,
            hold: params.length("hold")?.to_px(scale),
            min_px: params.float("min_area")? * px_per_mm * px_per_mm,
        };
        tonal(image, colors, &t)
    } else {
        details(image, water, edges, k, smooth, close, max_px, contrast)
    };
    let mut layers = Vec::new();
    for c in 0..colors.regions() {
        let m = Array2::from_shape_fn((h, w), |p| mask[p] && colors.labels[p] == c as u32);
        if m.iter().any(|&b| b) {
            layers.push(Layer {
                name: format!("detail-{c}"),
                meta: json!({"role": "detail", "color": c, "paint": paint_hex(colors, c)}),
                mask: m,
            });
        }
    }
    Ok(Outputs::from([("details", Value::Layers(layers))]))
}

/// The tonal method's settings, in pixels.
struct Tonal {
    sigma: f64,
    seen: f64,
    contrast: f64,
    print_contrast: f64,
    hold: f64,
    min_px: f64,
}

/// Where the photo is darker than its paint at the detail's scale and the print's, as
/// holdable shapes.
fn tonal(image: &Image, colors: &LabelMap, t: &Tonal) -> Array2<bool> {
    let light = tone::lightness(image, colors, t.sigma);
    let mut dark = tone::darker_than_paint(&light, colors, None, t.contrast);
    if t.seen > 0.0 {
        let coarse = tone::seen_lightness(image, t.seen);
        let also = tone::darker_than_paint(&coarse, colors, None, t.print_contrast);
        dark.zip_mut_with(&also, |d, &a| *d &= a);
    }
    tone::holdable(&dark, t.hold, t.min_px)
}

#[allow(clippy::too_many_arguments)]
fn details(
    image: &Image,
    water: Option<&Array2<bool>>,
    edges: Option<&Array2<bool>>,
    k: usize,
    smooth: f64,
    close: f64,
    max_px: f64,
    min_contrast: u8,
) -> Array2<bool> {
    let gray = smoothed_gray(image, smooth);
    let map = detail_map(&gray, k, close);
    let all = Array2::from_elem(map.dim(), 0u32);
    let sp = superpixels::superpixels(&map, &all);
    let small: Vec<bool> = sp
        .local_minima()
        .into_iter()
        .zip(&sp.size)
        .enumerate()
        .map(|(i, (m, &n))| {
            let darkest = sp.neighbours[i]
                .iter()
                .map(|&t| sp.value[t as usize])
                .min()
                .unwrap_or(0);
            m && n as f64 <= max_px && darkest.saturating_sub(sp.value[i]) >= min_contrast
        })
        .collect();
    let mut mask = sp.mask(&small);
    if let Some(e) = edges {
        for ((p, m), &e) in mask.indexed_iter_mut().zip(e.iter()) {
            let dry = water.is_none_or(|w| !w[p]);
            *m |= e && dry;
        }
    }
    mask
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array3;

    #[test]
    fn small_dark_spots_and_dry_edges_only() {
        let (h, w) = (30, 40);
        let g = Array2::from_shape_fn((h, w), |(y, x)| {
            if (5..7).contains(&y) && (5..7).contains(&x) {
                20u8 // a 4 px dark spot
            } else if y >= 15 {
                10 // a large dark area: a minimum too, but not small
            } else {
                200
            }
        });
        let image = Image {
            rgb: Array3::from_shape_fn((h, w, 3), |(y, x, _)| g[[y, x]] as f32 / 255.0),
            alpha: None,
        };
        let m = details(&image, None, None, 50, 0.0, 0.0, 10.0, 0);
        assert_eq!(m.iter().filter(|&&b| b).count(), 4);
        assert!(m[[5, 5]] && m[[6, 6]]);
        let water = Array2::from_shape_fn((h, w), |(_, x)| x < 20);
        let edges = Array2::from_shape_fn((h, w), |(y, _)| y == 10);
        let m = details(&image, Some(&water), Some(&edges), 50, 0.0, 0.0, 10.0, 0);
        assert!(m[[10, 25]] && !m[[10, 15]]);
        // a closing of 1.5 px removes the 2x2 spot
        let m = details(&image, None, None, 50, 0.0, 1.5, 10.0, 0);
        assert!(!m[[5, 5]]);
        // the spot is 180 levels darker than its surround: a contrast of 200 drops it
        assert!(details(&image, None, None, 50, 0.0, 0.0, 10.0, 180)[[5, 5]]);
        assert!(!details(&image, None, None, 50, 0.0, 0.0, 10.0, 200)[[5, 5]]);
    }

    #[test]
    fn tonal_details_print_what_is_dark_at_both_scales_and_at_a_holdable_size() {
        // paint gray 160; a 10x10 dark square (gray 40), a 1 px dark line, 4 dark pixels
        let (h, w) = (40, 60);
        let g = Array2::from_shape_fn((h, w), |(y, x)| {
            let square = (10..20).contains(&y) && (10..20).contains(&x);
            let speck = (30..32).contains(&y) && (50..52).contains(&x);
            if square || x == 40 || speck {
                40u8
            } else {
                160
            }
        });
        let image = Image {
            rgb: Array3::from_shape_fn((h, w, 3), |(y, x, _)| g[[y, x]] as f32 / 255.0),
            alpha: None,
        };
        let colors = LabelMap {
            labels: Array2::zeros((h, w)),
            colors: vec![[160, 160, 160]],
            names: vec![],
        };
        let t = Tonal {
            sigma: 0.5,
            seen: 3.0,
            contrast: 15.0,
            print_contrast: 20.0,
            hold: 1.0,
            min_px: 8.0,
        };
        let m = tonal(&image, &colors, &t);
        assert!(m[[15, 15]], "the square is a detail");
        assert!(!m[[25, 40]], "a thin line the eye averages away is not");
        assert!(!m[[30, 50]], "nor a speck");
    }
}

//! `dilate`: the wet colour blocks B_wc (thesis 3.2.3 "Color Woodblocks", figure 3.10):
//! every colour region of the colour map grown by a disk of 1.75 mm, the growth stopping at
//! edges, then intersected with the water map. Where two colours overlap the print gets an
//! intermediate colour, which water diffusion turns into a long smooth gradient.
//!
//! - `mode = "overlap"` (the thesis' choice): a pixel joins colour `c`'s block when it lies
//!   within `radius` of a pixel of colour `c`. Without edges (or with `stop_at_edges` off)
//!   this is the exact disk dilation of the `morphology` kind. With edges, the distance is
//!   propagated from the region's border outwards through 8-connected non-edge pixels, each
//!   pixel keeping the source pixel it was reached from (vector propagation, Danielsson
//!   1980, by a Dijkstra front ordered by squared distance, ties by pixel index): so growth
//!   never crosses an edge line, while in open space the disk is kept (a pixel is only ever
//!   given a true Euclidean distance to some source, so the grown block never exceeds the
//!   plain dilation).
//! - `grow_from = "wet"` (default) grows only the wet part of each colour region, so a colour
//!   of the dry area (a dark roof beside a wet sky) does not bleed into the wet area across
//!   the wet/dry boundary; `"all"` grows the whole colour region before the intersection,
//!   the thesis' wording read literally.
//! - `mode = "abut"`: the colour regions themselves, side by side (figure 3.10b).
//! - `mode = "gap"`: the regions shrunk by `radius` (an erosion), leaving white gaps that
//!   diffusion has to bridge (figure 3.10a, the white band the thesis observed).
//!
//! One layer per colour with wet pixels, in palette order, named `wet-<index>`, with meta
//! `{"role": "wet", "color": index, "paint": "#rrggbb"}`; `overlap` marks pixels in two or
//! more blocks.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use ndarray::Array2;
use rayon::prelude::*;
use serde_json::json;

use crate::api::*;
use crate::kinds::edges::{dilate_mask, erode_mask};

pub const KIND: NodeKind = NodeKind {
    name: "dilate",
    version: 1,
    doc: "the overlapping wet colour blocks: colour regions grown by a disk up to the edges, within the water map",
    inputs: &[
        PortSpec::new("colors", PortType::Labels, "the colour map (palette index per pixel)"),
        PortSpec::new("water", PortType::Mask, "the water map, true where wet"),
        PortSpec::optional("edges", PortType::Mask, "edges the growth does not cross"),
    ],
    outputs: &[
        PortSpec::new("blocks", PortType::Layers, "one wet colour block per colour present in the wet area"),
        PortSpec::new("overlap", PortType::Mask, "pixels covered by two or more colour blocks"),
    ],
    params: &[
        ParamSpec {
            name: "radius",
            ty: ParamType::Length { min: 0.0, max: 100.0 },
            default: Default::Length(Length::mm(1.75)),
            unit: "mm",
            doc: "how far each colour grows (overlap) or shrinks (gap); larger = longer gradients",
        },
        ParamSpec {
            name: "mode",
            ty: ParamType::Choice(&["overlap", "abut", "gap"]),
            default: Default::Choice("overlap"),
            unit: "",
            doc: "overlap grows the colours into each other, abut keeps them side by side, gap shrinks them (figure 3.10)",
        },
        ParamSpec {
            name: "stop_at_edges",
            ty: ParamType::Bool,
            default: Default::Bool(true),
            unit: "",
            doc: "whether growth stops at the edges (off: edges are ignored, the figure 3.7b ablation)",
        },
        ParamSpec {
            name: "grow_from",
            ty: ParamType::Choice(&["wet", "all"]),
            default: Default::Choice("wet"),
            unit: "",
            doc: "grow only the wet part of each colour region, or the whole region (dry colours then bleed into the wet area)",
        },
    ],
    run,
};

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let colors = inputs.labels("colors")?;
    let water = inputs.mask("water")?;
    let (h, w) = colors.labels.dim();
    check_size("water map", water.dim(), (h, w))?;
    let edges = if params.bool("stop_at_edges")? {
        optional_mask(inputs, "edges", "edge mask", (h, w))?
    } else {
        None
    };
    let r = params.length("radius")?.to_px(ctx.scale_for(w, h));
    let mode = params.choice("mode")?;
    let from_wet = params.choice("grow_from")? == "wet";
    let blocks = wet_blocks(colors, water, edges, r, mode, from_wet)?;
    let mut count = Array2::<u8>::zeros((h, w));
    for (_, m) in &blocks {
        count.zip_mut_with(m, |c, &b| *c = c.saturating_add(b as u8));
    }
    let layers = blocks
        .into_iter()
        .map(|(c, mask)| Layer {
            name: format!("wet-{c}"),
            meta: json!({"role": "wet", "color": c, "paint": paint_hex(colors, c)}),
            mask,
        })
        .collect();
    Ok(Outputs::from([
        ("blocks", Value::Layers(layers)),
        ("overlap", Value::Mask(count.mapv(|c| c >= 2))),
    ]))
}

/// The mask on the optional input `port`, `None` when it is not wired; it must be `size`
/// (`what` names it in the error).
pub(crate) fn optional_mask<'a>(
    inputs: &'a Inputs,
    port: &str,
    what: &str,
    size: (usize, usize),
) -> Result<Option<&'a Array2<bool>>, NodeError> {
    match inputs.get(port) {
        Some(_) => {
            let m = inputs.mask(port)?;
            check_size(what, m.dim(), size)?;
            Ok(Some(m))
        }
        None => Ok(None),
    }
}

pub(crate) fn check_size(what: &str, got: (usize, usize), want: (usize, usize)) -> Result<(), NodeError> {
    if got != want {
        return Err(NodeError::new(format!(
            "the {what} is {}x{} px but the colour map is {}x{} px",
            got.1, got.0, want.1, want.0
        )));
    }
    Ok(())
}

/// The display colour of colour `c` as `#rrggbb`.
pub(crate) fn paint_hex(colors: &LabelMap, c: usize) -> String {
    let [r, g, b] = colors.colors[c];
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// The wet block of every colour with wet pixels: (colour index, mask), in colour order.
pub(crate) fn wet_blocks(
    colors: &LabelMap,
    water: &Array2<bool>,
    edges: Option<&Array2<bool>>,
    r: f64,
    mode: &str,
    from_wet: bool,
) -> Result<Vec<(usize, Array2<bool>)>, NodeError> {
    if !r.is_finite() || r < 0.0 {
        return Err(NodeError::new(format!(
            "parameter \"radius\" is {r} px, not a finite length of at least 0"
        )));
    }
    let n = colors.regions();
    let out: Vec<(usize, Array2<bool>)> = (0..n)
        .into_par_iter()
        .map(|c| {
            let mut region = colors.labels.mapv(|l| l == c as u32);
            if from_wet && mode == "overlap" {
                region.zip_mut_with(water, |r, &wet| *r &= wet);
            }
            let mut grown = match mode {
                "abut" => region,
                "gap" => erode_mask(&region, r),
                _ => match edges {
                    Some(e) => grow_to_edges(&region, e, r),
                    None => dilate_mask(&region, r),
                },
            };
            grown.zip_mut_with(water, |g, &wet| *g &= wet);
            (c, grown)
        })
        .filter(|(_, m)| m.iter().any(|&b| b))
        .collect();
    Ok(out)
}

/// The pixels within `r` px of `region` reached without crossing `blocked` pixels (see the
/// module docs): region pixels themselves always belong.
pub(crate) fn grow_to_edges(region: &Array2<bool>, blocked: &Array2<bool>, r: f64) -> Array2<bool> {
    let (h, w) = region.dim();
    let r2 = (r * r).floor() as u64;
    let idx = |y: usize, x: usize| y * w + x;
    let mut best = vec![u64::MAX; h * w];
    let mut src = vec![u32::MAX; h * w];
    let mut heap = BinaryHeap::new();
    const N8: [(isize, isize); 8] = [
        (-1, -1),
        (-1, 0),
        (-1, 1),
        (0, -1),
        (0, 1),
        (1, -1),
        (1, 0),
        (1, 1),
    ];
    for y in 0..h {
        for x in 0..w {
            if !region[[y, x]] {
                continue;
            }
            let i = idx(y, x);
            best[i] = 0;
            src[i] = i as u32;
            if blocked[[y, x]] {
                continue;
            }
            let border = N8.iter().any(|&(dy, dx)| {
                let (ny, nx) = (y as isize + dy, x as isize + dx);
                ny >= 0
                    && nx >= 0
                    && (ny as usize) < h
                    && (nx as usize) < w
                    && !region[[ny as usize, nx as usize]]
            });
            if border {
                heap.push(Reverse((0u64, i as u32)));
            }
        }
    }
    while let Some(Reverse((d, i))) = heap.pop() {
        let i = i as usize;
        if d > best[i] {
            continue;
        }
        let (y, x) = (i / w, i % w);
        let s = src[i] as usize;
        let (sy, sx) = ((s / w) as i64, (s % w) as i64);
        for &(dy, dx) in &N8 {
            let (ny, nx) = (y as isize + dy, x as isize + dx);
            if ny < 0 || nx < 0 || ny as usize >= h || nx as usize >= w {
                continue;
            }
            let (ny, nx) = (ny as usize, nx as usize);
            let j = idx(ny, nx);
            if blocked[[ny, nx]] || region[[ny, nx]] {
                continue;
            }
            let (ey, ex) = (ny as i64 - sy, nx as i64 - sx);
            let nd = (ey * ey + ex * ex) as u64;
            if nd <= r2 && (nd < best[j] || (nd == best[j] && (s as u32) < src[j])) {
                best[j] = nd;
                src[j] = s as u32;
                heap.push(Reverse((nd, j as u32)));
            }
        }
    }
    Array2::from_shape_vec((h, w), best.into_iter().map(|d| d <= r2).collect()).expect("shape matches")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(state: &mut u64) -> u64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *state >> 33
    }

    fn two_colours(h: usize, w: usize, split: usize) -> LabelMap {
        LabelMap {
            labels: Array2::from_shape_fn((h, w), |(_, x)| (x >= split) as u32),
            colors: vec![[250, 220, 120], [200, 60, 80]],
            names: vec!["#fadc78".into(), "#c83c50".into()],
        }
    }

    #[test]
    fn overlap_band_is_twice_the_radius_and_inside_water() {
        let c = two_colours(20, 40, 20);
        let water = Array2::from_shape_fn((20, 40), |(y, _)| y < 15);
        let b = wet_blocks(&c, &water, None, 3.0, "overlap", true).unwrap();
        assert_eq!(b.len(), 2);
        // colour 0 reaches x = 22, colour 1 starts at x = 17
        assert!(b[0].1[[5, 22]] && !b[0].1[[5, 23]]);
        assert!(b[1].1[[5, 17]] && !b[1].1[[5, 16]]);
        assert!(b
            .iter()
            .all(|(_, m)| (15..20).all(|y| (0..40).all(|x| !m[[y, x]]))));
        let abut = wet_blocks(&c, &water, None, 3.0, "abut", true).unwrap();
        assert!(abut[0].1[[5, 19]] && !abut[0].1[[5, 20]]);
        let gap = wet_blocks(&c, &water, None, 3.0, "gap", true).unwrap();
        assert!(gap[0].1[[5, 16]] && !gap[0].1[[5, 17]]);
        assert!(gap[1].1[[5, 23]] && !gap[1].1[[5, 22]]);
    }

    #[test]
    fn dry_colours_grow_into_the_wet_area_only_when_asked() {
        let c = two_colours(10, 40, 20);
        let water = Array2::from_shape_fn((10, 40), |(_, x)| x < 20);
        let wet = wet_blocks(&c, &water, None, 3.0, "overlap", true).unwrap();
        assert_eq!(wet.len(), 1);
        let all = wet_blocks(&c, &water, None, 3.0, "overlap", false).unwrap();
        assert_eq!(all.len(), 2);
        assert!(all[1].1[[5, 17]] && !all[1].1[[5, 16]]);
    }

    #[test]
    fn growth_stops_at_an_edge_line() {
        let region = Array2::from_shape_fn((30, 30), |(_, x)| x < 10);
        let mut blocked = Array2::from_elem((30, 30), false);
        for y in 0..30 {
            blocked[[y, 12]] = true;
        }
        let g = grow_to_edges(&region, &blocked, 6.0);
        assert!((0..30).all(|y| g[[y, 11]] && !g[[y, 12]] && !g[[y, 13]]));
        // a line with an opening: growth leaks through it only near the opening
        blocked[[15, 12]] = false;
        let g = grow_to_edges(&region, &blocked, 6.0);
        assert!(g[[15, 13]] && g[[15, 14]]);
        assert!(!g[[2, 13]] && !g[[28, 13]]);
    }

    #[test]
    fn without_obstacles_growth_is_within_and_nearly_the_disk() {
        let mut s = 5;
        for r in [1.0, 2.5, 4.0, 7.0] {
            let region = Array2::from_shape_fn((40, 50), |_| lcg(&mut s).is_multiple_of(40));
            let free = Array2::from_elem((40, 50), false);
            let g = grow_to_edges(&region, &free, r);
            let d = dilate_mask(&region, r);
            let mut missing = 0;
            for (a, b) in g.iter().zip(d.iter()) {
                assert!(!a || *b, "grew beyond the disk");
                missing += (*b && !a) as usize;
            }
            assert!(
                missing * 1000 <= d.iter().filter(|&&b| b).count(),
                "r {r}: {missing} missing"
            );
        }
    }

    #[test]
    fn same_bits_on_any_number_of_threads() {
        let mut s = 9;
        let labels = Array2::from_shape_fn((50, 60), |_| (lcg(&mut s) % 3) as u32);
        let c = LabelMap {
            labels,
            colors: vec![[1, 2, 3], [4, 5, 6], [7, 8, 9]],
            names: vec![],
        };
        let water = Array2::from_shape_fn((50, 60), |(y, x)| (x + y) % 7 != 0);
        let edges = Array2::from_shape_fn((50, 60), |(y, x)| x == 30 || y == 25);
        let on = |t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap()
                .install(|| wet_blocks(&c, &water, Some(&edges), 3.5, "overlap", true).unwrap())
        };
        assert_eq!(on(1), on(3));
    }
}

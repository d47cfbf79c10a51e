//! `laser-export`'s fabrication-rule report: thin wood or lines, gaps between tactile elements, with positions in mm.

use super::pixels::{rasterise, Grid};
use super::*;

pub(super) fn r3(v: f64) -> f64 {
    let r = (v * 1000.0).round() / 1000.0;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// For every pixel, the flat index of the nearest `true` pixel (`u32::MAX` if none; of two
/// equally near columns the right one, of two rows the upper).
pub(super) fn nearest_feature(features: &Array2<bool>) -> Array2<u32> {
    raster::nearest_feature(features, Ties::Right)
}

/// The closest approach of every pair of differently labelled regions, when closer than
/// `limit` px (gap measured between pixel centres, minus one pixel): (a, b, gap, midpoint).
pub(super) fn close_pairs(labels: &Array2<u32>, limit: f64) -> Vec<(u32, u32, f64, Point)> {
    let h = labels.nrows();
    let near = nearest_feature(&labels.mapv(|l| l != u32::MAX));
    let mut best: std::collections::BTreeMap<(u32, u32), (f64, Point)> = std::collections::BTreeMap::new();
    for y in 0..h {
        raster::for_each_touching(labels, &near, y, |pa, pb, la, lb| {
            let d = ((pa.0 as f64 - pb.0 as f64).powi(2) + (pa.1 as f64 - pb.1 as f64).powi(2)).sqrt();
            let gap = (d - 1.0).max(0.0);
            if gap >= limit {
                return;
            }
            let key = (la.min(lb), la.max(lb));
            let mid = [(pa.1 + pb.1) as f64 / 2.0 + 0.5, (pa.0 + pb.0) as f64 / 2.0 + 0.5];
            let e = best.entry(key).or_insert((f64::INFINITY, mid));
            if gap < e.0 {
                *e = (gap, mid);
            }
        });
    }
    best.into_iter().map(|((a, b), (g, m))| (a, b, g, m)).collect()
}

pub(super) fn check(setup: &Setup, traced: &[Traced], layers: &[Layer]) -> Json {
    let grid = Grid::over_block(setup.block, setup.step);
    let step = setup.step;
    let position = |p: Point| -> (Json, Json) {
        let block = [p[0] * step, p[1] * step];
        let design = [block[0] - setup.origin[0], block[1] - setup.origin[1]];
        let file = setup.to_file(block);
        (
            json!([r3(design[0]), r3(design[1])]),
            json!([r3(file[0]), r3(file[1])]),
        )
    };
    let (rule, limit) = if setup.woodblock {
        ("min_wood_feature", setup.min_wood)
    } else {
        ("min_line", setup.min_line)
    };
    // raised material on the check grid: uncut wood (margin included), or raised paper
    let solid = |outlines: &[Outline]| -> Array2<bool> {
        if setup.woodblock {
            rasterise(outlines, &setup.marks, grid).mapv(|b| !b)
        } else {
            rasterise(outlines, &[], grid)
        }
    };
    let report = |thin: Vec<Thin>| -> Vec<Json> {
        thin.into_iter()
            .map(|t| {
                let (at, on_block) = position(t.centre);
                let (b0, _) = position([t.bbox[0], t.bbox[1]]);
                let (b1, _) = position([t.bbox[2], t.bbox[3]]);
                json!({
                    "rule": rule,
                    "at_mm": at,
                    "on_block_mm": on_block,
                    "bbox_mm": [b0[0], b0[1], b1[0], b1[1]],
                    "width_mm": r3(t.width * step),
                    "limit_mm": r3(limit),
                })
            })
            .collect()
    };
    let r = ((limit - setup.tolerance) / 2.0 / step).max(0.0);
    // a wedge of angle θ narrows below 2 r within r / sin(θ/2) of its tip: 4 r spares the
    // tips of corners down to about 30° (tactile-check's reading of tips)
    let reach = if setup.woodblock { r } else { 4.0 * r };
    let per_layer: Vec<(Json, usize, Option<Array2<bool>>)> = traced
        .par_iter()
        .map(|t| {
            let now = solid(&t.design);
            let thin = if limit > 0.0 {
                report(thin_parts(&now, r, reach))
            } else {
                Vec::new()
            };
            let fixed = match &t.unfixed {
                Some(before) if limit > 0.0 => report(thin_parts(&solid(before), r, reach)),
                _ => Vec::new(),
            };
            let beziers = t
                .design
                .iter()
                .flat_map(|o| &o.segments)
                .filter(|s| matches!(s, Segment::Curve { .. }))
                .count();
            let corners = t.design.iter().map(|o| o.segments.len()).sum::<usize>() - beziers;
            let n = thin.len();
            let mut entry = json!({
                "name": t.name,
                "id": t.id,
                "role": t.role,
                "outlines": t.design.len(),
                "holes": t.design.iter().filter(|o| o.hole).count(),
                "curves": beziers,
                "corners": corners,
                "spot_compensation_mm": r3(setup.spot),
                "thickened_mm": r3(t.thickened),
                "violations": thin,
            });
            if t.unfixed.is_some() {
                entry["fixed"] = Json::Array(fixed);
            }
            (entry, n, (!setup.woodblock).then_some(now))
        })
        .collect();
    let mut violations: usize = per_layer.iter().map(|(_, n, _)| n).sum();
    let mut gaps = Vec::new();
    if !setup.woodblock && setup.min_gap > 0.0 {
        // elements: the parts (layers sharing `meta.part`, as tactile-check groups them: a
        // part's outline and its texture are one element), else the layers, or the connected
        // parts of a lone mask
        let (h, w) = (grid.ny, grid.nx);
        let mut names: Vec<String> = Vec::new();
        let element: Vec<u32> = layers
            .iter()
            .zip(traced)
            .map(|(l, t)| {
                let name = l.part().unwrap_or(&t.id).to_string();
                let at = names.iter().position(|n| *n == name).unwrap_or_else(|| {
                    names.push(name);
                    names.len() - 1
                });
                at as u32
            })
            .collect();
        let mut labels = Array2::from_elem((h, w), u32::MAX);
        for (i, (_, _, raised)) in per_layer.iter().enumerate().rev() {
            let raised = raised.as_ref().expect("tactile keeps its rasters");
            labels.zip_mut_with(raised, |l, &b| {
                if b {
                    *l = element[i];
                }
            });
        }
        let lone = layers.len() == 1 && layers[0].name.is_empty();
        if lone {
            let (parts, n) = components(&labels.mapv(|l| l != u32::MAX));
            labels = parts;
            names = (0..n).map(|k| format!("part {}", k + 1)).collect();
        }
        for (a, b, g, m) in close_pairs(&labels, setup.min_gap / step) {
            let (at, on_block) = position([m[0] / 1.0, m[1] / 1.0]);
            gaps.push(json!({
                "rule": "min_gap",
                "between": [names[a as usize], names[b as usize]],
                "gap_mm": r3(g * step),
                "at_mm": at,
                "on_block_mm": on_block,
                "limit_mm": r3(setup.min_gap),
            }));
        }
        violations += gaps.len();
    }
    let mut limits = serde_json::Map::new();
    if setup.woodblock {
        limits.insert("min_wood_feature_mm".into(), json!(r3(setup.min_wood)));
    } else {
        limits.insert("min_line_mm".into(), json!(r3(setup.min_line)));
        limits.insert("min_gap_mm".into(), json!(r3(setup.min_gap)));
    }
    limits.insert("spot_compensation_mm".into(), json!(r3(setup.spot)));
    limits.insert("thicken_details_mm".into(), json!(r3(setup.thicken)));
    limits.insert("check_tolerance_mm".into(), json!(r3(setup.tolerance)));
    json!({
        "purpose": if setup.woodblock { "woodblock" } else { "tactile" },
        "black": if setup.woodblock { "carved wood" } else { "raised" },
        "mirrored": setup.mirror,
        "block_mm": [r3(setup.block[0]), r3(setup.block[1])],
        "print_mm": [r3(setup.print[0]), r3(setup.print[1])],
        "origin_mm": [r3(setup.origin[0]), r3(setup.origin[1])],
        "mask_px_per_mm": r3(setup.px_per_mm),
        "dpcm": setup.dpcm,
        "device": setup.device.to_json(setup.dpcm),
        "check_step_mm": r3(setup.step),
        "registration": setup.registration,
        "fix": setup.fix,
        "limits": Json::Object(limits),
        "notes": setup.notes,
        "layers": per_layer.into_iter().map(|(j, _, _)| j).collect::<Vec<_>>(),
        "gaps": gaps,
        "violations": violations,
        "ok": violations == 0,
    })
}

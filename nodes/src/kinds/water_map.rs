//! `water-map`: where water goes, decided per semantic region so that wet/dry edges fall
//! only on region boundaries (thesis 3.2.3, "Water Map").
//!
//! Each region's mean smoothness (summed in f64 in raster order) is compared with a
//! threshold: a region is wet when its mean is at least the threshold. The thesis leaves the
//! threshold to the user; `threshold` set to a number is that. Unset (or `"auto"`, the
//! default, ours) the node chooses it (a fixed 0.5 left some photos with no wet region): the
//! means of the free regions (not forced wet, dry or unprinted, with at least one pixel) are
//! sorted and split in two where `auto_split` says, the threshold the middle of the gap
//! between the two means either side of the split:
//! - `balanced` (default): Otsu's rule over the regions, each weighted by its share of the
//!   photo, so the split maximises the between-class variance
//!   `w_dry * w_wet * (mean_wet - mean_dry)^2`. A small region far from the rest (the cup's
//!   dark corner, a bird's shoulder patch) does not take the split alone.
//! - `widest-gap`: the widest gap between two consecutive means, however small the regions
//!   either side; on a blackbird photo it wets only the 0.7% shoulder patch and leaves the
//!   out-of-focus background dry.
//!
//! Ties go to the lower split (more water). With one free region, or all free means equal
//! (no gap), the threshold is the lowest mean: every free region is wet. With no free region
//! the threshold decides nothing and is reported as `null`.
//!
//! `min_wet_area` (ours, issue 30; 0 = the thesis, every region by its smoothness): a region
//! not forced wet whose area on the print is under it (200 mm², a patch some 14 mm across)
//! is dry: a wash that small is mostly edge, and its neighbours' bleed takes its colour (the
//! blackbird's orange shoulder printed wet turned brown-black). The summary says `"small"`.
//!
//! `unprinted` regions stay paper: they are dry (under the masking fluid) and the `unprinted`
//! output marks them, for `blocks` to print no paint there (the thesis' flower and bird prints
//! leave the background unprinted, figures 3.16-3.17).
//!
//! The decision is made on the semantic map's raster (the working one). With
//! `print_regions` wired (the same regions carried to the print's raster by
//! `joint-upsample`), the `water` and `unprinted` masks are painted on that raster instead,
//! so the blocks built there keep the photo's own region edges.
//!
//! The `summary` output records the threshold used and how it was chosen (`"threshold_from"`:
//! `"auto"` or `"set"`), and per region its mean, share, and whether it is wet, forced or
//! unprinted.

use serde_json::json;

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "water-map",
    version: 5,
    doc: "mark whole semantic regions wet where their mean smoothness reaches a threshold (auto: the widest gap between the regions' means)",
    inputs: &[
        PortSpec::new(
            "smoothness",
            PortType::Map,
            "the smoothness map, brighter = smoother",
        ),
        PortSpec::new(
            "regions",
            PortType::Labels,
            "the semantic map (every pixel in one region)",
        ),
        PortSpec::optional(
            "print_regions",
            PortType::Labels,
            "the same regions on the print's raster (joint-upsample of the semantic map): the masks are painted on it (unwired: on the semantic map)",
        ),
    ],
    outputs: &[
        PortSpec::new(
            "water",
            PortType::Mask,
            "the water map: true where the paper is wet",
        ),
        PortSpec::new(
            "unprinted",
            PortType::Mask,
            "the regions that stay paper: true where no block prints",
        ),
        PortSpec::new(
            "summary",
            PortType::Data,
            "the threshold used and how it was chosen; per region: name, mean smoothness, share, wet, forced, unprinted",
        ),
    ],
    params: &[
        ParamSpec {
            name: "threshold",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Auto,
            unit: "0-1",
            doc: "a region is wet when its mean smoothness is at least this; lower = more watercolor; auto (default): the free regions' sorted means split as auto_split says, the threshold the middle of that gap",
        },
        ParamSpec {
            name: "auto_split",
            ty: ParamType::Choice(&["balanced", "widest-gap"]),
            default: Default::Choice("balanced"),
            unit: "",
            doc: "how an auto threshold splits the regions' means: balanced (Otsu's rule, regions weighted by their share of the photo) or widest-gap (the widest gap between consecutive means, however small the regions)",
        },
        ParamSpec {
            name: "wet",
            ty: ParamType::Names,
            default: Default::Empty,
            unit: "",
            doc: "regions forced wet whatever their smoothness",
        },
        ParamSpec {
            name: "dry",
            ty: ParamType::Names,
            default: Default::Empty,
            unit: "",
            doc: "regions forced dry whatever their smoothness",
        },
        ParamSpec {
            name: "min_wet_area",
            ty: ParamType::Float { min: 0.0, max: 1.0e7 },
            default: Default::Float(200.0),
            unit: "mm²",
            doc: "a region smaller than this on the print is dry unless forced wet (ours; 0 = by smoothness only, the thesis)",
        },
        ParamSpec {
            name: "unprinted",
            ty: ParamType::Names,
            default: Default::Empty,
            unit: "",
            doc: "regions that stay paper: dry, and no block prints there (wire the unprinted output to blocks)",
        },
    ],
    run,
};

fn region_index(labels: &LabelMap, name: &str) -> Result<usize, NodeError> {
    labels.names.iter().position(|n| n == name).ok_or_else(|| {
        NodeError::new(format!(
            "there is no region named {name:?}; the regions are {}",
            labels.names.join(", ")
        ))
    })
}

fn run(inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let smooth = inputs.map("smoothness")?;
    let regions = inputs.labels("regions")?;
    if smooth.dim() != regions.labels.dim() {
        let (sh, sw) = smooth.dim();
        let (rh, rw) = regions.labels.dim();
        return Err(NodeError::new(format!(
            "the smoothness map is {sw}x{sh} px but the semantic map is {rw}x{rh} px"
        )));
    }
    let n = regions.regions();
    let mut forced: Vec<Option<bool>> = vec![None; n];
    for (list, wet) in [(params.names("wet")?, true), (params.names("dry")?, false)] {
        for name in list {
            let i = region_index(regions, name)?;
            if forced[i] == Some(!wet) {
                return Err(NodeError::new(format!(
                    "region {name:?} is forced both wet and dry"
                )));
            }
            forced[i] = Some(wet);
        }
    }
    let mut unprinted = vec![false; n];
    for name in params.names("unprinted")? {
        let i = region_index(regions, name)?;
        if forced[i] == Some(true) {
            return Err(NodeError::new(format!(
                "region {name:?} is forced wet but also unprinted (unprinted regions stay dry paper)"
            )));
        }
        unprinted[i] = true;
        forced[i] = Some(false);
    }
    // mean smoothness per region, summed in f64 in raster order (deterministic)
    let mut sum = vec![0f64; n];
    let mut count = vec![0u64; n];
    for (&l, &s) in regions.labels.iter().zip(smooth.iter()) {
        if (l as usize) < n {
            sum[l as usize] += s as f64;
            count[l as usize] += 1;
        }
    }
    let (rh, rw) = regions.labels.dim();
    let px_mm = ctx.scale_for(rw, rh).px_per_mm;
    let min_wet_px = params.float("min_wet_area")? * px_mm * px_mm;
    let mut small = vec![false; n];
    for i in 0..n {
        if forced[i].is_none() && count[i] > 0 && (count[i] as f64) < min_wet_px {
            small[i] = true;
            forced[i] = Some(false);
        }
    }
    let mean: Vec<f64> = (0..n)
        .map(|i| {
            if count[i] > 0 {
                sum[i] / count[i] as f64
            } else {
                0.0
            }
        })
        .collect();
    let (threshold, from) = match params.get("threshold") {
        Some(_) => (Some(params.float("threshold")?), "set"),
        None => {
            let free: Vec<(f64, f64)> = (0..n)
                .filter(|&i| forced[i].is_none() && count[i] > 0)
                .map(|i| (mean[i], count[i] as f64))
                .collect();
            let split = match params.choice("auto_split")? {
                "widest-gap" => widest_gap(&free),
                _ => balanced_split(&free),
            };
            (split, "auto")
        }
    };
    let wet: Vec<bool> = (0..n)
        .map(|i| forced[i].unwrap_or(count[i] > 0 && threshold.is_some_and(|t| mean[i] >= t)))
        .collect();
    // the decision is the working raster's; the masks are painted where the recipe builds
    let painted = match inputs.get("print_regions") {
        None => regions,
        Some(_) => {
            let print = inputs.labels("print_regions")?;
            if print.names != regions.names {
                return Err(NodeError::new(format!(
                    "print_regions has the regions {} but the semantic map {}; wire joint-upsample of the same map",
                    print.names.join(", "),
                    regions.names.join(", ")
                )));
            }
            print
        }
    };
    let water = painted.labels.mapv(|l| (l as usize) < n && wet[l as usize]);
    let paper = painted.labels.mapv(|l| (l as usize) < n && unprinted[l as usize]);
    let total = regions.labels.len().max(1) as f64;
    let round = |v: f64| (v * 1e6).round() / 1e6;
    let summary: Vec<_> = (0..n)
        .map(|i| {
            let name = regions
                .names
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("region {i}"));
            json!({
                "name": name,
                "mean_smoothness": round(mean[i]),
                "share": round(count[i] as f64 / total),
                "wet": wet[i],
                "forced": forced[i].is_some() && !small[i],
                "small": small[i],
                "unprinted": unprinted[i],
            })
        })
        .collect();
    Ok(Outputs::from([
        ("water", Value::Mask(water)),
        ("unprinted", Value::Mask(paper)),
        (
            "summary",
            Value::Data(json!({
                "threshold": threshold.map(round),
                "threshold_from": from,
                "auto_split": (from == "auto").then(|| params.choice("auto_split")).transpose()?,
                "regions": summary,
            })),
        ),
    ]))
}

/// The free regions' (mean, weight) sorted by mean; the split after index `i` is scored by
/// `score(i)`, the highest score wins (ties: the lower split) and the threshold is the middle
/// of the gap there; the lowest mean when no split separates different means (one region, or
/// all means equal), so every region is wet; `None` without a region.
fn best_split(regions: &[(f64, f64)], score: impl Fn(&[(f64, f64)], usize) -> f64) -> Option<f64> {
    let mut sorted = regions.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let lowest = sorted.first()?.0;
    let mut best: Option<(f64, f64)> = None;
    for i in 0..sorted.len() - 1 {
        if sorted[i + 1].0 > sorted[i].0 {
            let s = score(&sorted, i);
            if best.is_none_or(|(b, _)| s > b) {
                best = Some((s, 0.5 * (sorted[i].0 + sorted[i + 1].0)));
            }
        }
    }
    Some(best.map_or(lowest, |(_, t)| t))
}

/// The middle of the widest gap between consecutive sorted means.
fn widest_gap(regions: &[(f64, f64)]) -> Option<f64> {
    best_split(regions, |s, i| s[i + 1].0 - s[i].0)
}

/// Otsu's rule over the regions: the split of the sorted means with the largest
/// between-class variance `w0 * w1 * (m1 - m0)^2`, the classes weighted by their pixels.
fn balanced_split(regions: &[(f64, f64)]) -> Option<f64> {
    best_split(regions, |s, i| {
        let class = |part: &[(f64, f64)]| {
            let w: f64 = part.iter().map(|r| r.1).sum();
            let m = part.iter().map(|r| r.0 * r.1).sum::<f64>() / w.max(f64::MIN_POSITIVE);
            (w, m)
        };
        let ((w0, m0), (w1, m1)) = (class(&s[..=i]), class(&s[i + 1..]));
        w0 * w1 * (m1 - m0) * (m1 - m0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn labels() -> LabelMap {
        // left half region 0 ("sky"), right half region 1 ("skin"), one pixel of region 2
        let mut l = Array2::from_shape_fn((4, 6), |(_, x)| if x < 3 { 0 } else { 1 });
        l[[3, 5]] = 2;
        LabelMap {
            labels: l,
            colors: vec![[0, 0, 255], [255, 200, 150], [0, 0, 0]],
            names: vec!["sky".into(), "skin".into(), "eye".into()],
        }
    }

    fn smoothness() -> Array2<f32> {
        // smooth on the left, sharp on the right, with a speck of noise
        let mut s = Array2::from_shape_fn((4, 6), |(_, x)| if x < 3 { 0.9 } else { 0.2 });
        s[[0, 0]] = 0.3;
        s
    }

    fn run_with(
        threshold: f64,
        wet: &[&str],
        dry: &[&str],
    ) -> Result<(Array2<bool>, serde_json::Value), NodeError> {
        let (water, _, summary) = run_full(smoothness(), Some(threshold), wet, dry, &[])?;
        Ok((water, summary))
    }

    type Run = Result<(Array2<bool>, Array2<bool>, serde_json::Value), NodeError>;

    /// The node on the test regions; `threshold` `None` is auto; every region wet or dry by
    /// its smoothness however small (`min_wet_area` 0).
    fn run_full(
        smooth: Array2<f32>,
        threshold: Option<f64>,
        wet: &[&str],
        dry: &[&str],
        unprinted: &[&str],
    ) -> Run {
        run_small(smooth, threshold, wet, dry, unprinted, 0.0)
    }

    /// [`run_full`] with `min_wet_area`.
    fn run_small(
        smooth: Array2<f32>,
        threshold: Option<f64>,
        wet: &[&str],
        dry: &[&str],
        unprinted: &[&str],
        min_wet_area: f64,
    ) -> Run {
        let inputs = Inputs::new(BTreeMap::from([
            ("smoothness", Arc::new(Value::Map(smooth))),
            ("regions", Arc::new(Value::Labels(labels()))),
        ]));
        let names = |v: &[&str]| ParamValue::Names(v.iter().map(|s| s.to_string()).collect());
        let mut values = BTreeMap::from([
            ("wet".to_string(), names(wet)),
            ("dry".to_string(), names(dry)),
            ("unprinted".to_string(), names(unprinted)),
        ]);
        if let Some(t) = threshold {
            values.insert("threshold".to_string(), ParamValue::Float(t));
        }
        values.insert("auto_split".to_string(), ParamValue::Choice("balanced".into()));
        values.insert("min_wet_area".to_string(), ParamValue::Float(min_wet_area));
        let ctx = Context::default();
        let mut out = run(&inputs, &Params::new(values), &ctx)?;
        let mask = |out: &mut Outputs, port: &str| match out.remove(port) {
            Some(Value::Mask(m)) => m,
            other => panic!("{port}: {other:?}"),
        };
        let water = mask(&mut out, "water");
        let paper = mask(&mut out, "unprinted");
        let Some(Value::Data(d)) = out.remove("summary") else {
            panic!("no summary")
        };
        Ok((water, paper, d))
    }

    /// Regions of equal weight.
    fn even(means: &[f64]) -> Vec<(f64, f64)> {
        means.iter().map(|&m| (m, 1.0)).collect()
    }

    #[test]
    fn the_widest_gap_split() {
        assert_eq!(widest_gap(&[]), None);
        assert_eq!(widest_gap(&even(&[0.3])), Some(0.3));
        assert_eq!(widest_gap(&even(&[0.4, 0.4, 0.4])), Some(0.4));
        // gaps 0.1 and 0.5: the middle of 0.3..0.8
        let near = |v: Option<f64>, t: f64| v.is_some_and(|v| (v - t).abs() < 1e-12);
        assert!(near(widest_gap(&even(&[0.8, 0.2, 0.3])), 0.55));
        // two gaps of 0.25: the lower one
        assert_eq!(widest_gap(&even(&[0.25, 0.5, 0.75])), Some(0.375));
        // equal means around a gap still split at the gap
        assert!(near(widest_gap(&even(&[0.2, 0.2, 0.6, 0.6])), 0.4));
    }

    #[test]
    fn the_balanced_split_is_not_taken_by_a_small_outlier() {
        assert_eq!(balanced_split(&[]), None);
        assert_eq!(balanced_split(&even(&[0.3])), Some(0.3));
        assert_eq!(balanced_split(&even(&[0.4, 0.4])), Some(0.4));
        let near = |v: Option<f64>, t: f64| v.is_some_and(|v| (v - t).abs() < 1e-12);
        // the blackbird: bird, branch | background, leaves, with a 0.7% shoulder patch far
        // above; the widest gap wets the patch alone, the balanced split the background too
        let bird = [
            (0.41, 9.3),
            (0.412, 29.6),
            (0.508, 48.2),
            (0.573, 12.2),
            (0.786, 0.7),
        ];
        assert!(near(widest_gap(&bird), 0.5 * (0.573 + 0.786)));
        assert!(near(balanced_split(&bird), 0.5 * (0.412 + 0.508)));
        // regions of equal weight: the split between the two tight groups
        assert!(near(balanced_split(&even(&[0.2, 0.25, 0.7, 0.75])), 0.475));
        // the weights matter: a heavy middle region sides with its nearer neighbour
        assert!(near(balanced_split(&[(0.2, 1.0), (0.4, 10.0), (0.7, 1.0)]), 0.55));
        assert!(near(balanced_split(&[(0.2, 1.0), (0.5, 10.0), (0.7, 1.0)]), 0.35));
    }

    #[test]
    fn auto_is_the_default_and_is_reported() {
        // sky 0.85, skin 0.2, eye 0.2: the gap 0.2..0.85, skin and eye dry
        let (water, _, summary) = run_full(smoothness(), None, &[], &[], &[]).unwrap();
        assert!(water[[0, 0]] && !water[[0, 3]] && !water[[3, 5]]);
        assert_eq!(summary["threshold_from"], "auto");
        let t = summary["threshold"].as_f64().unwrap();
        assert!((t - (0.2 + (0.9 * 11.0 + 0.3) / 12.0) / 2.0).abs() < 1e-6, "{t}");
        // a set number is the override, and is reported as set
        let (water, _, summary) = run_full(smoothness(), Some(0.1), &[], &[], &[]).unwrap();
        assert!(water.iter().all(|&w| w));
        assert_eq!(summary["threshold_from"], "set");
        assert_eq!(summary["threshold"], 0.1);
    }

    #[test]
    fn forced_regions_do_not_move_the_auto_threshold() {
        // the sky forced dry: skin and eye (both 0.2) are the free regions, no gap: both wet
        let (water, _, summary) = run_full(smoothness(), None, &[], &["sky"], &[]).unwrap();
        assert!(!water[[0, 0]] && water[[0, 3]] && water[[3, 5]]);
        assert!((summary["threshold"].as_f64().unwrap() - 0.2).abs() < 1e-6);
        // everything forced: no threshold
        let (water, _, summary) = run_full(smoothness(), None, &["skin", "eye"], &["sky"], &[]).unwrap();
        assert!(!water[[0, 0]] && water[[0, 3]]);
        assert!(summary["threshold"].is_null());
    }

    #[test]
    fn unprinted_regions_are_dry_paper() {
        // the sky would be wet; unprinted it is dry and marked, the rest as before
        let (water, paper, summary) = run_full(smoothness(), Some(0.5), &[], &[], &["sky"]).unwrap();
        assert!(!water[[0, 0]] && !water[[3, 2]]);
        assert!(paper[[0, 0]] && paper[[3, 2]] && !paper[[0, 3]] && !paper[[3, 5]]);
        assert_eq!(paper.iter().filter(|&&p| p).count(), 12);
        assert_eq!(summary["regions"][0]["unprinted"], true);
        assert_eq!(summary["regions"][1]["unprinted"], false);
        // unprinted and wet contradict; unknown names are named
        let e = run_full(smoothness(), None, &["sky"], &[], &["sky"]).unwrap_err();
        assert!(
            e.message.contains("forced wet but also unprinted"),
            "{}",
            e.message
        );
        let e = run_full(smoothness(), None, &[], &[], &["sea"]).unwrap_err();
        assert!(e.message.contains("no region named \"sea\""), "{}", e.message);
    }

    #[test]
    fn whole_regions_are_wet_or_dry() {
        let (water, summary) = run_with(0.5, &[], &[]).unwrap();
        // the noisy 0.3 pixel in the sky is wet with the rest of its region
        assert!(water[[0, 0]] && water[[3, 2]]);
        assert!(!water[[0, 3]] && !water[[3, 5]]);
        let sky = &summary["regions"][0];
        assert_eq!(sky["name"], "sky");
        assert!((sky["mean_smoothness"].as_f64().unwrap() - (0.9 * 11.0 + 0.3) / 12.0).abs() < 1e-6);
        assert_eq!(sky["wet"], true);
    }

    #[test]
    fn the_threshold_moves_regions_between_wet_and_dry() {
        let (all_wet, _) = run_with(0.0, &[], &[]).unwrap();
        assert!(all_wet.iter().all(|&w| w));
        let (none_wet, _) = run_with(1.0, &[], &[]).unwrap();
        assert!(none_wet.iter().all(|&w| !w));
    }

    #[test]
    fn named_regions_can_be_forced() {
        let (water, summary) = run_with(0.5, &["skin"], &["sky"]).unwrap();
        assert!(!water[[0, 0]] && water[[0, 3]]);
        assert_eq!(summary["regions"][1]["forced"], true);
        let err = run_with(0.5, &["hair"], &[]).unwrap_err();
        assert!(
            err.message.contains("no region named \"hair\""),
            "{}",
            err.message
        );
        assert!(err.message.contains("sky, skin, eye"));
        assert!(run_with(0.5, &["sky"], &["sky"]).is_err());
    }

    #[test]
    fn print_regions_carry_the_working_rasters_decision() {
        // the decision from the working raster: sky wet at 0.5, skin and eye dry; painted on
        // a finer raster whose boundary between sky and skin lies elsewhere
        let mut fine = Array2::from_shape_fn((8, 12), |(_, x)| if x < 5 { 0 } else { 1 });
        fine[[7, 11]] = 2;
        let run_on = |print: LabelMap| {
            let inputs = Inputs::new(BTreeMap::from([
                ("smoothness", Arc::new(Value::Map(smoothness()))),
                ("regions", Arc::new(Value::Labels(labels()))),
                ("print_regions", Arc::new(Value::Labels(print))),
            ]));
            let params = KIND.params_with(&[
                ("threshold", ParamValue::Float(0.5)),
                ("unprinted", ParamValue::Names(vec!["eye".into()])),
                ("min_wet_area", ParamValue::Float(0.0)),
            ]);
            run(&inputs, &params, &Context::default())
        };
        let mut out = run_on(LabelMap {
            labels: fine.clone(),
            ..labels()
        })
        .unwrap();
        let Some(Value::Mask(water)) = out.remove("water") else {
            panic!("no water")
        };
        let Some(Value::Mask(paper)) = out.remove("unprinted") else {
            panic!("no unprinted")
        };
        assert_eq!(water, fine.mapv(|l| l == 0));
        assert_eq!(paper, fine.mapv(|l| l == 2));
        // the same summary as without it: the means are the working raster's
        let Some(Value::Data(summary)) = out.remove("summary") else {
            panic!("no summary")
        };
        let (_, _, alone) = run_full(smoothness(), Some(0.5), &[], &[], &["eye"]).unwrap();
        assert_eq!(summary, alone);
        // another map's regions are refused by name
        let other = LabelMap {
            labels: fine,
            colors: vec![[0, 0, 0]; 3],
            names: vec!["sea".into(), "skin".into(), "eye".into()],
        };
        let err = run_on(other).unwrap_err().message;
        assert!(
            err.contains("print_regions has the regions sea, skin, eye"),
            "{err}"
        );
    }

    #[test]
    fn a_region_smaller_than_min_wet_area_is_dry_unless_forced_wet() {
        // threshold 0.1: every region is wet by its smoothness
        let (water, _, _) = run_full(smoothness(), Some(0.1), &[], &[], &[]).unwrap();
        assert!(water[[0, 1]] && water[[0, 4]] && water[[3, 5]]);
        let (water, _, summary) = run_small(smoothness(), Some(0.1), &["skin"], &[], &[], 1.0e6).unwrap();
        assert!(!water[[0, 1]] && !water[[3, 5]], "small free regions are dry");
        assert!(water[[0, 4]], "a region forced wet stays wet");
        let regions = summary["regions"].as_array().unwrap();
        assert_eq!(regions[0]["small"], true);
        assert_eq!(regions[1]["small"], false);
    }
}

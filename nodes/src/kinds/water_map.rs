//! `water-map`: where water goes, decided per semantic region so that wet/dry edges fall
//! only on region boundaries (thesis 3.2.3, "Water Map").

use ndarray::Array2;
use serde_json::json;

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "water-map",
    version: 1,
    doc: "mark whole semantic regions wet where their mean smoothness reaches a threshold",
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
    ],
    outputs: &[
        PortSpec::new(
            "water",
            PortType::Mask,
            "the water map: true where the paper is wet",
        ),
        PortSpec::new(
            "summary",
            PortType::Data,
            "per region: name, mean smoothness, share, wet, forced",
        ),
    ],
    params: &[
        ParamSpec {
            name: "threshold",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.5),
            unit: "0-1",
            doc: "a region is wet when its mean smoothness is at least this; lower = more watercolor",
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

fn run(inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let smooth = inputs.map("smoothness")?;
    let regions = inputs.labels("regions")?;
    if smooth.dim() != regions.labels.dim() {
        let (sh, sw) = smooth.dim();
        let (rh, rw) = regions.labels.dim();
        return Err(NodeError::new(format!(
            "the smoothness map is {sw}x{sh} px but the semantic map is {rw}x{rh} px"
        )));
    }
    let threshold = params.float("threshold")?;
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
    // mean smoothness per region, summed in f64 in raster order (deterministic)
    let mut sum = vec![0f64; n];
    let mut count = vec![0u64; n];
    for (&l, &s) in regions.labels.iter().zip(smooth.iter()) {
        if (l as usize) < n {
            sum[l as usize] += s as f64;
            count[l as usize] += 1;
        }
    }
    let total = regions.labels.len().max(1) as f64;
    let wet: Vec<bool> = (0..n)
        .map(|i| {
            let mean = if count[i] > 0 {
                sum[i] / count[i] as f64
            } else {
                0.0
            };
            forced[i].unwrap_or(count[i] > 0 && mean >= threshold)
        })
        .collect();
    let water = Array2::from_shape_fn(regions.labels.dim(), |p| {
        let l = regions.labels[p] as usize;
        l < n && wet[l]
    });
    let summary: Vec<_> = (0..n)
        .map(|i| {
            let name = regions
                .names
                .get(i)
                .cloned()
                .unwrap_or_else(|| format!("region {i}"));
            let mean = if count[i] > 0 {
                sum[i] / count[i] as f64
            } else {
                0.0
            };
            json!({
                "name": name,
                "mean_smoothness": (mean * 1e6).round() / 1e6,
                "share": (count[i] as f64 / total * 1e6).round() / 1e6,
                "wet": wet[i],
                "forced": forced[i].is_some(),
            })
        })
        .collect();
    Ok(Outputs::from([
        ("water", Value::Mask(water)),
        (
            "summary",
            Value::Data(json!({ "threshold": threshold, "regions": summary })),
        ),
    ]))
}

#[cfg(test)]
mod tests {
    use super::*;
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
        let inputs = Inputs::new(BTreeMap::from([
            ("smoothness", Arc::new(Value::Map(smoothness()))),
            ("regions", Arc::new(Value::Labels(labels()))),
        ]));
        let names = |v: &[&str]| ParamValue::Names(v.iter().map(|s| s.to_string()).collect());
        let params = Params::new(BTreeMap::from([
            ("threshold".to_string(), ParamValue::Float(threshold)),
            ("wet".to_string(), names(wet)),
            ("dry".to_string(), names(dry)),
        ]));
        let ctx = Context::default();
        let mut out = run(&inputs, &params, &ctx)?;
        let Some(Value::Mask(m)) = out.remove("water") else {
            panic!("no water")
        };
        let Some(Value::Data(d)) = out.remove("summary") else {
            panic!("no summary")
        };
        Ok((m, d))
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
}

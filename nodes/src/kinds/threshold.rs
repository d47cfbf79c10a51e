//! `threshold`: a map to a mask, keeping the pixels at or above (or below) a level.
//!
//! `above` keeps `value >= level`, `below` keeps `value < level`, so the two masks of one map
//! and level are exact complements except on NaN pixels, which are never kept. The map's f32
//! values are compared exactly with the level (no rounding of either).

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "threshold",
    version: 1,
    doc: "a mask of the pixels whose value is at or above (or below) a level",
    inputs: &[PortSpec::new("map", PortType::Map, "the values to threshold")],
    outputs: &[PortSpec::new("mask", PortType::Mask, "true where the pixel is kept")],
    params: &[
        ParamSpec {
            name: "level",
            ty: ParamType::Float { min: 0.0, max: 1.0 },
            default: Default::Float(0.5),
            unit: "",
            doc: "the dividing value; a pixel exactly at the level counts as above",
        },
        ParamSpec {
            name: "keep",
            ty: ParamType::Choice(&["above", "below"]),
            default: Default::Choice("above"),
            unit: "",
            doc: "above: keep pixels with value >= level; below: keep pixels with value < level (NaN is never kept)",
        },
    ],
    run,
};

fn run(inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let map = inputs.map("map")?;
    let level = params.float("level")?;
    if level.is_nan() {
        return Err(NodeError::new("parameter \"level\" is not a number"));
    }
    let mask = match params.choice("keep")? {
        "above" => map.mapv(|v| f64::from(v) >= level),
        "below" => map.mapv(|v| f64::from(v) < level),
        other => {
            return Err(NodeError::new(format!(
                "parameter \"keep\" is {other:?}, not \"above\" or \"below\""
            )))
        }
    };
    Ok(Outputs::from([("mask", Value::Mask(mask))]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, Array2};
    use std::collections::BTreeMap;
    use std::sync::Arc;

    fn threshold(map: Array2<f32>, level: f64, keep: &str) -> Result<Array2<bool>, NodeError> {
        let inputs = Inputs::new(BTreeMap::from([("map", Arc::new(Value::Map(map)))]));
        let params = Params::new(BTreeMap::from([
            ("level".to_string(), ParamValue::Float(level)),
            ("keep".to_string(), ParamValue::Choice(keep.to_string())),
        ]));
        let ctx = Context::default();
        match (KIND.run)(&inputs, &params, &ctx)?.remove("mask") {
            Some(Value::Mask(m)) => Ok(m),
            other => panic!("unexpected output {other:?}"),
        }
    }

    #[test]
    fn above_includes_the_level_and_below_excludes_it() {
        let map = array![[0.0, 0.25, 0.5], [0.5000001, 0.75, 1.0]];
        assert_eq!(
            threshold(map.clone(), 0.5, "above").unwrap(),
            array![[false, false, true], [true, true, true]]
        );
        assert_eq!(
            threshold(map, 0.5, "below").unwrap(),
            array![[true, true, false], [false, false, false]]
        );
    }

    #[test]
    fn level_is_compared_exactly_with_the_f32_value() {
        // 0.1f32 is slightly more than 0.1, 0.7f32 slightly less than 0.7
        let map = array![[0.1f32, 0.7f32]];
        assert_eq!(
            threshold(map.clone(), 0.1, "above").unwrap(),
            array![[true, true]]
        );
        assert_eq!(threshold(map, 0.7, "above").unwrap(), array![[false, false]]);
    }

    #[test]
    fn extreme_levels_and_nan() {
        let map = array![[0.0, 1.0, f32::NAN]];
        assert_eq!(
            threshold(map.clone(), 0.0, "above").unwrap(),
            array![[true, true, false]]
        );
        assert_eq!(
            threshold(map.clone(), 1.0, "below").unwrap(),
            array![[true, false, false]]
        );
        assert_eq!(
            threshold(map, 0.0, "below").unwrap(),
            array![[false, false, false]]
        );
    }

    #[test]
    fn unknown_keep_is_an_error() {
        let err = threshold(array![[0.5]], 0.5, "between").unwrap_err();
        assert!(err.message.contains("\"between\""), "{}", err.message);
    }

    #[test]
    fn declared_defaults() {
        let level = KIND.param("level").unwrap().default_value();
        assert_eq!(level, Some(ParamValue::Float(0.5)));
        let keep = KIND.param("keep").unwrap().default_value();
        assert_eq!(keep, Some(ParamValue::Choice("above".into())));
    }
}

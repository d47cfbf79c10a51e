//! `print-plan`: the printing protocol of a block set (thesis 3.3 "Creating the Print",
//! 3.4.3, 3.6.1, 3.6.3, 3.6.4), as JSON for a machine and Markdown for a person, complete
//! enough to be followed without judgement.
//!
//! The sequence: stretch and register the paper; mix the paints (paint to water from 1:4 for
//! the lightest to 1:1 for the darkest, linear in CIE L* between `lightness_dark` and
//! `lightness_light`, rounded to a half part); press the masking fluid block
//! `presses_masking` (3) times, re-brushing the fluid each time (wet-on-dry); let it dry;
//! spray `sprays_before` times, then until the sheet is evenly wet; print the wet colour
//! blocks brightest to darkest at low pressure, then the shadow blocks; spray again
//! `sprays_after` times (the number of sprays sets the width of the diffusion, figure 3.24);
//! let the sheet dry; remove the masking fluid with a rubber cement pickup; dampen the sheet
//! lightly with `sprays_dry` sprays (the dry area is printed moderately wet, as traditional
//! woodblock printing, 3.6.4); print the dry colour blocks at high pressure; let dry; print
//! the detail blocks at high pressure.
//!
//! Every step names its block (the layer name of the `blocks` output; its file is
//! `<name>.png` in the exported folder) and, for each paint, the ink layer marking the part
//! of the block that takes it.

use serde_json::{json, Value as Json};

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "print-plan",
    version: 1,
    doc: "the step-by-step printing protocol of a block set, as JSON and Markdown",
    inputs: &[PortSpec::new(
        "blocks",
        PortType::Layers,
        "the `blocks` kind's wood blocks, in printing order",
    )],
    outputs: &[
        PortSpec::new(
            "plan",
            PortType::Data,
            "the protocol: settings, paints, blocks and numbered steps",
        ),
        PortSpec::new(
            "markdown",
            PortType::Document,
            "the same protocol for a person, in Markdown",
        ),
    ],
    params: &[
        ParamSpec {
            name: "sprays_before",
            ty: ParamType::Int { min: 0, max: 100 },
            default: Default::Int(3),
            unit: "sprays",
            doc: "sprays of water before the wet blocks, continued until the sheet is evenly wet",
        },
        ParamSpec {
            name: "sprays_after",
            ty: ParamType::Int { min: 0, max: 100 },
            default: Default::Int(4),
            unit: "sprays",
            doc: "sprays after the wet blocks; more sprays = wider diffusion (the thesis shows 1, 4 and 7)",
        },
        ParamSpec {
            name: "sprays_dry",
            ty: ParamType::Int { min: 0, max: 100 },
            default: Default::Int(1),
            unit: "sprays",
            doc: "light sprays before the dry blocks, so the paper is moderately damp",
        },
        ParamSpec {
            name: "presses_masking",
            ty: ParamType::Int { min: 1, max: 20 },
            default: Default::Int(3),
            unit: "presses",
            doc: "presses of the masking fluid block, re-brushing the fluid each time",
        },
        ParamSpec {
            name: "mask_drying",
            ty: ParamType::Int { min: 0, max: 1440 },
            default: Default::Int(30),
            unit: "min",
            doc: "minutes to let the masking fluid dry",
        },
        ParamSpec {
            name: "drying",
            ty: ParamType::Int { min: 0, max: 1440 },
            default: Default::Int(60),
            unit: "min",
            doc: "minutes to let the sheet dry flat after the wet blocks and after the dry blocks",
        },
        ParamSpec {
            name: "dilution_light",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(4.0),
            unit: "parts water",
            doc: "parts of water per part of paint for the lightest paints",
        },
        ParamSpec {
            name: "dilution_dark",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(1.0),
            unit: "parts water",
            doc: "parts of water per part of paint for the darkest paints",
        },
        ParamSpec {
            name: "lightness_light",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(80.0),
            unit: "L*",
            doc: "paints at least this light (CIE L*) get the light dilution",
        },
        ParamSpec {
            name: "lightness_dark",
            ty: ParamType::Float { min: 0.0, max: 100.0 },
            default: Default::Float(30.0),
            unit: "L*",
            doc: "paints at most this light get the dark dilution",
        },
    ],
    run,
};

struct Settings {
    sprays_before: i64,
    sprays_after: i64,
    sprays_dry: i64,
    presses_masking: i64,
    mask_drying: i64,
    drying: i64,
    dilution: (f64, f64),
    lightness: (f64, f64),
}

fn run(inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let blocks = inputs.layers("blocks")?;
    let s = Settings {
        sprays_before: params.int("sprays_before")?,
        sprays_after: params.int("sprays_after")?,
        sprays_dry: params.int("sprays_dry")?,
        presses_masking: params.int("presses_masking")?,
        mask_drying: params.int("mask_drying")?,
        drying: params.int("drying")?,
        dilution: (params.float("dilution_light")?, params.float("dilution_dark")?),
        lightness: (params.float("lightness_light")?, params.float("lightness_dark")?),
    };
    let plan = plan(blocks, &s)?;
    let md = markdown(&plan);
    Ok(Outputs::from([
        ("plan", Value::Data(plan)),
        (
            "markdown",
            Value::Document(Document {
                extension: "md".into(),
                bytes: md.into_bytes(),
            }),
        ),
    ]))
}

/// Parts of water per part of paint for a paint of lightness `l`, to the nearest half.
fn dilution(l: f64, s: &Settings) -> f64 {
    let (light, dark) = s.dilution;
    let (l_light, l_dark) = s.lightness;
    let t = if l_light > l_dark {
        ((l - l_dark) / (l_light - l_dark)).clamp(0.0, 1.0)
    } else {
        (l >= l_light) as u8 as f64
    };
    ((dark + t * (light - dark)) * 2.0).round() / 2.0
}

/// The string at `key` of a plan object, empty when it is missing or not a string.
fn text<'a>(j: &'a Json, key: &str) -> &'a str {
    j[key].as_str().unwrap_or("")
}

fn ratio(n: f64) -> String {
    if n.fract() == 0.0 {
        format!("1:{}", n as i64)
    } else {
        format!("1:{n}")
    }
}

fn plan(blocks: &[Layer], s: &Settings) -> Result<Json, NodeError> {
    let mut paints: Vec<Json> = Vec::new();
    let mut listed = Vec::new();
    let mut by_role: std::collections::BTreeMap<&str, Vec<Json>> = std::collections::BTreeMap::new();
    for b in blocks {
        let role = b.role().ok_or_else(|| {
            NodeError::new(format!(
                "input \"blocks\": layer {:?} has no role in its meta",
                b.name
            ))
        })?;
        let role: &str = match role {
            "masking" => "masking",
            "wet" => "wet",
            "shadow" => "shadow",
            "dry" => "dry",
            "detail" => "detail",
            other => {
                return Err(NodeError::new(format!(
                "input \"blocks\": layer {:?} has role {other:?}, not masking, wet, shadow, dry or detail",
                b.name
            )))
            }
        };
        let mut inks = Vec::new();
        for p in b
            .meta
            .get("paints")
            .and_then(|p| p.as_array())
            .into_iter()
            .flatten()
        {
            let hex = p
                .get("paint")
                .and_then(|h| h.as_str())
                .unwrap_or("#000000")
                .to_string();
            let l = p.get("lightness").and_then(|l| l.as_f64()).unwrap_or(50.0);
            let d = dilution(l, s);
            if !paints.iter().any(|q| q["paint"] == json!(hex)) {
                paints.push(json!({"paint": hex, "dilution": ratio(d), "water_parts": d, "lightness": l}));
            }
            inks.push(json!({
                "paint": hex,
                "dilution": ratio(d),
                "ink": p.get("ink").cloned().unwrap_or(Json::Null),
                "color": p.get("color").cloned().unwrap_or(Json::Null),
            }));
        }
        listed.push(json!({"block": b.name, "file": format!("{}.png", b.name), "role": role, "inks": inks}));
        by_role
            .entry(role)
            .or_default()
            .push(json!({"block": b.name, "file": format!("{}.png", b.name), "inks": inks}));
    }
    let mut steps: Vec<Json> = Vec::new();
    let mut step = |action: &str, text: String, extra: Json| {
        let mut o = json!({"step": steps.len() + 1, "action": action, "instruction": text});
        if let (Json::Object(o), Json::Object(e)) = (&mut o, extra) {
            o.extend(e);
        }
        steps.push(o);
    };
    step(
        "prepare",
        "Staple a sheet of Arches hot pressed 300 g/m² watercolor paper, stretched flat, onto a 13 mm plywood board and slide the board into the registration corner of the press; every block is placed against the same corner.".into(),
        json!({}),
    );
    if !paints.is_empty() {
        let list: Vec<String> = paints
            .iter()
            .map(|p| format!("{} at {} (paint:water)", text(p, "paint"), text(p, "dilution")))
            .collect();
        step(
            "mix",
            format!("Mix each paint to its colour and dilute it: {}.", list.join("; ")),
            json!({"paints": paints}),
        );
    }
    let printing = |role: &str, pressure: &str, paper: &str, step: &mut dyn FnMut(&str, String, Json)| {
        for b in by_role.get(role).into_iter().flatten() {
            let inks = b["inks"].as_array().cloned().unwrap_or_default();
            let how: Vec<String> = inks
                .iter()
                .map(|i| {
                    let part = if inks.len() > 1 {
                        format!(" on the part shown in ink guide {}.png", text(i, "ink"))
                    } else {
                        String::new()
                    };
                    format!("{} diluted {}{part}", text(i, "paint"), text(i, "dilution"))
                })
                .collect();
            step(
                "print",
                format!(
                    "Ink the relief of block {} with {}; place it against the corner on the {paper} paper and press once at {pressure} pressure; lift it straight up.",
                    text(b, "file"),
                    how.join(" and ")
                ),
                json!({"role": role, "block": b["block"], "file": b["file"], "inks": inks, "pressure": pressure, "presses": 1, "paper": paper}),
            );
        }
    };
    let dry_sheet = |step: &mut dyn FnMut(&str, String, Json)| {
        step(
            "dry",
            format!("Let the sheet dry flat for {} minutes.", s.drying),
            json!({"minutes": s.drying}),
        )
    };
    if let Some(m) = by_role.get("masking").and_then(|m| m.first()) {
        step(
            "mask",
            format!(
                "Brush masking fluid over the relief of block {}, place it against the corner on the dry paper and press at low pressure; repeat brushing and pressing until it has been pressed {} times.",
                text(m, "file"),
                s.presses_masking
            ),
            json!({"role": "masking", "block": m["block"], "file": m["file"], "paint": "masking fluid", "pressure": "low", "presses": s.presses_masking, "paper": "dry"}),
        );
        step(
            "dry",
            format!("Let the masking fluid dry for {} minutes.", s.mask_drying),
            json!({"minutes": s.mask_drying}),
        );
    }
    let has = |r: &str| by_role.get(r).is_some_and(|v| !v.is_empty());
    if has("wet") || has("shadow") {
        step(
            "spray",
            format!(
                "Spray water over the whole sheet {} times, moving the sprayer across it; keep spraying one spray at a time until no dry patch is left.",
                s.sprays_before
            ),
            json!({"sprays": s.sprays_before, "until": "evenly wet"}),
        );
        printing("wet", "low", "wet", &mut step);
        printing("shadow", "low", "wet", &mut step);
        step(
            "spray",
            format!(
                "Spray water over the whole sheet exactly {} times, moving the sprayer across it, so the paints diffuse.",
                s.sprays_after
            ),
            json!({"sprays": s.sprays_after, "purpose": "diffusion"}),
        );
        dry_sheet(&mut step);
    }
    if has("masking") {
        step(
            "unmask",
            "Remove all the masking fluid by rubbing it off with a rubber cement pickup.".into(),
            json!({}),
        );
    }
    if has("dry") {
        step(
            "spray",
            format!(
                "Spray water lightly over the sheet {} times, so it is damp but not wet.",
                s.sprays_dry
            ),
            json!({"sprays": s.sprays_dry, "until": "damp"}),
        );
        printing("dry", "high", "damp", &mut step);
    }
    if has("detail") {
        if has("dry") {
            dry_sheet(&mut step);
        }
        printing("detail", "high", "dry", &mut step);
    }
    step(
        "dry",
        format!(
            "Let the print dry flat for {} minutes, then remove the staples.",
            s.drying
        ),
        json!({"minutes": s.drying}),
    );
    Ok(json!({
        "sprays_before": s.sprays_before,
        "sprays_after": s.sprays_after,
        "sprays_dry": s.sprays_dry,
        "presses_masking": s.presses_masking,
        "materials": [
            "Arches hot pressed watercolor paper, 300 g/m²",
            "13 mm plywood board and staples",
            "Winsor & Newton colorless masking fluid and a brush",
            "watercolor paints (Winsor & Newton Cotman) mixed to the listed colours",
            "a hand pump aerosol water sprayer",
            "a rubber cement pickup",
            "a relief press (the thesis used an Albion hand press)",
        ],
        "paints": paints,
        "blocks": listed,
        "steps": steps,
    }))
}

fn markdown(plan: &Json) -> String {
    let mut md = String::from("# Printing plan\n\n");
    md.push_str("Follow the steps in order. Block files are the PNGs of the block set; black is relief.\n\n");
    md.push_str("## Materials\n\n");
    for m in plan["materials"].as_array().into_iter().flatten() {
        md.push_str(&format!("- {}\n", m.as_str().unwrap_or("")));
    }
    md.push_str("\n## Paints\n\n| paint | paint:water | L* |\n|---|---|---|\n");
    for p in plan["paints"].as_array().into_iter().flatten() {
        md.push_str(&format!(
            "| {} | {} | {:.0} |\n",
            text(p, "paint"),
            text(p, "dilution"),
            p["lightness"].as_f64().unwrap_or(0.0)
        ));
    }
    md.push_str("\n## Blocks\n\n| block | role | paints |\n|---|---|---|\n");
    for b in plan["blocks"].as_array().into_iter().flatten() {
        let inks: Vec<String> = b["inks"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|i| text(i, "paint").to_string())
            .collect();
        let inks = if inks.is_empty() {
            "masking fluid".to_string()
        } else {
            inks.join(", ")
        };
        md.push_str(&format!(
            "| {} | {} | {} |\n",
            text(b, "file"),
            text(b, "role"),
            inks
        ));
    }
    md.push_str("\n## Steps\n\n");
    for s in plan["steps"].as_array().into_iter().flatten() {
        md.push_str(&format!(
            "{}. {}\n",
            s["step"].as_u64().unwrap_or(0),
            text(s, "instruction")
        ));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    fn settings() -> Settings {
        Settings {
            sprays_before: 3,
            sprays_after: 4,
            sprays_dry: 1,
            presses_masking: 3,
            mask_drying: 30,
            drying: 60,
            dilution: (4.0, 1.0),
            lightness: (80.0, 30.0),
        }
    }

    fn block(name: &str, role: &str, paints: &[(&str, f64)]) -> Layer {
        Layer {
            name: name.into(),
            mask: Array2::from_elem((2, 2), true),
            meta: json!({
                "role": role,
                "paints": paints.iter().map(|(p, l)| json!({"paint": p, "lightness": l, "ink": format!("{name}-ink")})).collect::<Vec<_>>(),
            }),
        }
    }

    fn actions(plan: &Json) -> Vec<&str> {
        plan["steps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["action"].as_str().unwrap())
            .collect()
    }

    #[test]
    fn steps_follow_the_thesis_sequence() {
        let blocks = vec![
            block("01-masking", "masking", &[]),
            block("02-wet-f0e0a0", "wet", &[("#f0e0a0", 88.0)]),
            block("03-wet-804020", "wet", &[("#804020", 35.0)]),
            block("04-shadow-502010", "shadow", &[("#502010", 20.0)]),
            block("05-dry-804020", "dry", &[("#804020", 35.0)]),
            block("06-detail-401008", "detail", &[("#401008", 10.0)]),
        ];
        let p = plan(&blocks, &settings()).unwrap();
        let actions = actions(&p);
        assert_eq!(
            actions,
            [
                "prepare", "mix", "mask", "dry", "spray", "print", "print", "print", "spray", "dry",
                "unmask", "spray", "print", "dry", "print", "dry"
            ]
        );
        let steps = p["steps"].as_array().unwrap();
        assert_eq!(steps[2]["presses"], 3);
        assert_eq!(steps[5]["file"], "02-wet-f0e0a0.png");
        assert_eq!(steps[5]["pressure"], "low");
        assert_eq!(steps[8]["sprays"], 4);
        assert_eq!(steps[12]["pressure"], "high");
        // dilutions: light 1:4, dark 1:1, between interpolated
        let paints = p["paints"].as_array().unwrap();
        assert_eq!(paints[0]["dilution"], "1:4");
        assert_eq!(paints[1]["dilution"], "1:1.5");
        assert_eq!(paints[2]["dilution"], "1:1");
        let md = markdown(&p);
        assert!(md.contains("1. Staple"));
        assert!(md.contains("exactly 4 times"));
        assert!(md.contains("| 02-wet-f0e0a0.png | wet | #f0e0a0 |"));
    }

    #[test]
    fn all_dry_needs_no_water_steps() {
        let blocks = vec![block("01-dry-808080", "dry", &[("#808080", 54.0)])];
        let p = plan(&blocks, &settings()).unwrap();
        let actions = actions(&p);
        assert_eq!(actions, ["prepare", "mix", "spray", "print", "dry"]);
        let bad = vec![block("x", "paint", &[])];
        assert!(plan(&bad, &settings())
            .unwrap_err()
            .message
            .contains("role \"paint\""));
    }
}

//! `print-plan`: the printing protocol of a block set (thesis 3.3 "Creating the Print",
//! 3.4.3, 3.6.1, 3.6.3, 3.6.4), as JSON for a machine and Markdown for a person, complete
//! enough to be followed without judgement.
//!
//! The sequence: carve the blocks from their cut files and cut them out along their frames
//! to one size; cut the registration corner (the jig, thesis 3.6.4: "to align the woodblocks
//! we designed and assembled a corner using the laser cutter") twice and glue it 26 mm high;
//! stretch the paper on a board and push it into the corner (every block goes face down into
//! the same corner); mix the paints (paint to water from 1:4 for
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
//! Every step names its block (the layer name of the `blocks` output; `--out` writes it as
//! `<name>.png` in the blocks' folder, unmirrored, white where the block prints: the relief),
//! its cut file as `laser-export` names it ([`crate::cut_files`]: page k of `<export>.pdf.pdf`,
//! layer `block-...` of `<export>.svg`, mirrored, black = carved wood, shrunk by the spot
//! compensation) and, for each paint, the ink layer marking the part of the block that
//! takes it. `<export>` is the recipe's name of the `laser-export` node (`export`, auto
//! `cut`). Connected to that export's `checks` (input `cut`), the plan also gives the block
//! size, the registration corner (the jig's cut file `<export>.jig.svg`, its geometry) and
//! where the print lands on the paper, and refuses an export of other blocks.

use serde_json::{json, Value as Json};

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "print-plan",
    version: 2,
    doc: "the step-by-step printing protocol of a block set, as JSON and Markdown",
    inputs: &[
        PortSpec::new(
            "blocks",
            PortType::Layers,
            "the `blocks` kind's wood blocks, in printing order",
        ),
        PortSpec::optional(
            "cut",
            PortType::Data,
            "the `checks` of the blocks' `laser-export`: block size, mirroring, jig",
        ),
    ],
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
            name: "export",
            ty: ParamType::Names,
            default: Default::Auto,
            unit: "",
            doc: "the recipe's name of the blocks' laser-export node, whose files (<export>.pdf.pdf, <export>.svg, <export>.jig.svg, as --out writes them) the steps name; auto: cut, as in every woodblocks recipe",
        },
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
    /// The recipe's name of the blocks' laser-export node.
    export: String,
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
    let export = match params.get("export") {
        None => "cut".to_string(),
        Some(_) => match params.names("export")? {
            [one]
                if !one.is_empty() && !one.contains(|c: char| c.is_whitespace() || c == '/' || c == '.') =>
            {
                one.clone()
            }
            other => {
                return Err(NodeError::new(format!(
                "parameter \"export\" must be one node name (the recipe's laser-export node), got {other:?}"
            )))
            }
        },
    };
    let cut = match inputs.get("cut") {
        Some(_) => Some(inputs.data("cut")?),
        None => None,
    };
    let s = Settings {
        export,
        sprays_before: params.int("sprays_before")?,
        sprays_after: params.int("sprays_after")?,
        sprays_dry: params.int("sprays_dry")?,
        presses_masking: params.int("presses_masking")?,
        mask_drying: params.int("mask_drying")?,
        drying: params.int("drying")?,
        dilution: (params.float("dilution_light")?, params.float("dilution_dark")?),
        lightness: (params.float("lightness_light")?, params.float("lightness_dark")?),
    };
    let plan = plan(blocks, cut, &s)?;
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

/// What the plan says about the cut files: their names, and from the export's checks when
/// connected, the block size, mirroring, spot compensation, frame and jig.
fn cut_files(blocks: &[Layer], cut: Option<&Json>, s: &Settings) -> Result<(Json, Vec<Json>), NodeError> {
    let names: Vec<&str> = blocks.iter().map(|b| b.name.as_str()).collect();
    let files: Vec<Json> = crate::cut_files::block_files(&s.export, &names)
        .into_iter()
        .map(|f| json!({"pdf": f.pdf, "pdf_page": f.pdf_page, "svg": f.svg, "svg_layer": f.svg_layer}))
        .collect();
    let mut about = json!({
        "export": s.export,
        "pdf": crate::cut_files::pdf_file(&s.export),
        "svg": crate::cut_files::svg_file(&s.export),
        "jig": crate::cut_files::jig_file(&s.export),
        "black": "carved wood",
        "mirrored": true,
    });
    if let Some(c) = cut {
        if c["purpose"] != "woodblock" {
            return Err(NodeError::new(format!(
                "input \"cut\": the export's purpose is {}, not woodblock: connect the checks of the blocks' laser-export",
                c["purpose"]
            )));
        }
        let theirs: Vec<&str> = c["layers"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|l| l["name"].as_str().unwrap_or(""))
            .collect();
        if theirs != names {
            return Err(NodeError::new(format!(
                "input \"cut\": the export's layers {theirs:?} are not the blocks {names:?}: connect the checks of the laser-export of these blocks"
            )));
        }
        for (k, v) in [
            ("mirrored", c["mirrored"].clone()),
            ("block_mm", c["block_mm"].clone()),
            ("print_mm", c["print_mm"].clone()),
            ("print_from_corner_mm", c["origin_mm"].clone()),
            (
                "spot_compensation_mm",
                c["limits"]["spot_compensation_mm"].clone(),
            ),
            ("registration", c["registration"].clone()),
            ("jig_geometry", c["jig"].clone()),
        ] {
            about[k] = v;
        }
    }
    Ok((about, files))
}

/// A length list `[a, b]` in mm as "a x b mm".
fn size(v: &Json) -> Option<String> {
    let a = v.as_array()?;
    Some(format!("{} x {} mm", a.first()?.as_f64()?, a.get(1)?.as_f64()?))
}

fn plan(blocks: &[Layer], cut: Option<&Json>, s: &Settings) -> Result<Json, NodeError> {
    let (about, files) = cut_files(blocks, cut, s)?;
    let mut paints: Vec<Json> = Vec::new();
    let mut listed = Vec::new();
    let mut by_role: std::collections::BTreeMap<&str, Vec<Json>> = std::collections::BTreeMap::new();
    for (b, file) in blocks.iter().zip(&files) {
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
        let cut_name = format!("page {} of {}", file["pdf_page"], text(file, "pdf"));
        listed.push(json!({"block": b.name, "file": format!("{}.png", b.name), "cut_file": file, "cut": cut_name, "role": role, "inks": inks}));
        by_role.entry(role).or_default().push(
            json!({"block": b.name, "file": format!("{}.png", b.name), "cut_file": file, "cut": cut_name, "inks": inks}),
        );
    }
    let mut steps: Vec<Json> = Vec::new();
    let mut step = |action: &str, text: String, extra: Json| {
        let mut o = json!({"step": steps.len() + 1, "action": action, "instruction": text});
        if let (Json::Object(o), Json::Object(e)) = (&mut o, extra) {
            o.extend(e);
        }
        steps.push(o);
    };
    let block = size(&about["block_mm"]);
    let framed = about["registration"]
        .as_str()
        .is_none_or(|r| r == "frame" || r == "marks-and-frame");
    let to_size = match (&block, framed) {
        (Some(b), true) => format!("cut each block out along its red frame, so every block is {b}"),
        (Some(b), false) => format!("saw each block to exactly {b} (these files have no frame to cut)"),
        (None, _) => "cut each block out along its red frame, so every block is the same size".into(),
    };
    let jig_size = match about["jig_geometry"].as_object() {
        Some(j) => format!(
            " (an L-shaped fence, arms {} mm wide, inner edges {} long, {} mm high)",
            j["arm_width_mm"].as_f64().unwrap_or(0.0),
            size(&j["inner_edges_mm"]).unwrap_or_default(),
            j["height_mm"].as_f64().unwrap_or(0.0)
        ),
        None => String::new(),
    };
    step(
        "cut",
        format!(
            "Carve the blocks from 13 mm plywood with the laser cutter from {pdf}, one page per block at 1:1 (the same blocks are the layers of {svg}): they are mirrored, black is wood carved away, already shrunk by the laser spot; {to_size}. Cut the registration corner {jig} twice from the same plywood and glue one on the other{jig_size}; fix it to the bed of the press.",
            pdf = text(&about, "pdf"),
            svg = text(&about, "svg"),
            jig = text(&about, "jig"),
        ),
        json!({"files": about["pdf"], "jig": about["jig"]}),
    );
    let lands = match (size(&about["print_mm"]), about["print_from_corner_mm"].as_array()) {
        (Some(p), Some(o)) => format!(
            "; the {p} print lands {} mm from the side arm and {} mm from the top arm, so the paper must cover that area",
            o[0].as_f64().unwrap_or(0.0),
            o[1].as_f64().unwrap_or(0.0)
        ),
        _ => String::new(),
    };
    let board = block.as_ref().map_or(String::new(), |b| format!(" at least {b}"));
    step(
        "prepare",
        format!("Staple a sheet of Arches hot pressed 300 g/m² watercolor paper, stretched flat, onto a 13 mm plywood board{board} and push the board into the registration corner{lands}. Every block goes face down into the same corner: the top edge of its file along the top arm, the right edge of its file (mirrored: the print's left) against the side arm."),
        json!({"jig": about["jig"]}),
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
                    "Ink the relief of block {} (cut file: {}) with {}; place it face down in the corner on the {paper} paper and press once at {pressure} pressure; lift it straight up.",
                    text(b, "block"),
                    text(b, "cut"),
                    how.join(" and ")
                ),
                json!({"role": role, "block": b["block"], "file": b["file"], "cut_file": b["cut_file"], "inks": inks, "pressure": pressure, "presses": 1, "paper": paper}),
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
                "Brush masking fluid over the relief of block {} (cut file: {}), place it face down in the corner on the dry paper and press at low pressure; repeat brushing and pressing until it has been pressed {} times.",
                text(m, "block"),
                text(m, "cut"),
                s.presses_masking
            ),
            json!({"role": "masking", "block": m["block"], "file": m["file"], "cut_file": m["cut_file"], "paint": "masking fluid", "pressure": "low", "presses": s.presses_masking, "paper": "dry"}),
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
        "cut_files": about,
        "blocks": listed,
        "steps": steps,
    }))
}

fn markdown(plan: &Json) -> String {
    let mut md = String::from("# Printing plan\n\n");
    let cut = &plan["cut_files"];
    md.push_str(&format!(
        "Follow the steps in order. The block images (`<block>.png` of the block set) show each block as it prints, unmirrored: white is relief, the wood that takes the paint; black is carved away. The laser cuts from the cut files, mirrored (a block prints mirror-wise) with black = carved wood and the carving shrunk by the laser spot: `{}` (one page per block), `{}` (one layer per block) and `{}` (the registration corner).\n\n",
        text(cut, "pdf"),
        text(cut, "svg"),
        text(cut, "jig")
    ));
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
    md.push_str("\n## Blocks\n\n| block | role | paints | cut file |\n|---|---|---|---|\n");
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
            "| {} | {} | {} | {} |\n",
            text(b, "file"),
            text(b, "role"),
            inks,
            text(b, "cut")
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
            export: "cut".into(),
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
        let p = plan(&blocks, None, &settings()).unwrap();
        let actions = actions(&p);
        assert_eq!(
            actions,
            [
                "cut", "prepare", "mix", "mask", "dry", "spray", "print", "print", "print", "spray", "dry",
                "unmask", "spray", "print", "dry", "print", "dry"
            ]
        );
        let steps = p["steps"].as_array().unwrap();
        assert_eq!(steps[3]["presses"], 3);
        assert_eq!(steps[6]["file"], "02-wet-f0e0a0.png");
        assert_eq!(steps[6]["pressure"], "low");
        assert_eq!(steps[9]["sprays"], 4);
        assert_eq!(steps[13]["pressure"], "high");
        // dilutions: light 1:4, dark 1:1, between interpolated
        let paints = p["paints"].as_array().unwrap();
        assert_eq!(paints[0]["dilution"], "1:4");
        assert_eq!(paints[1]["dilution"], "1:1.5");
        assert_eq!(paints[2]["dilution"], "1:1");
        let md = markdown(&p);
        assert!(md.contains("2. Staple"));
        assert!(md.contains("exactly 4 times"));
        assert!(md.contains("| 02-wet-f0e0a0.png | wet | #f0e0a0 | page 2 of cut.pdf.pdf |"));
        // the block images are white where they print; the cut files black where carved
        assert!(md.contains("white is relief") && !md.contains("black is relief"));
        assert!(md.contains("`cut.jig.svg` (the registration corner)"));
    }

    #[test]
    fn all_dry_needs_no_water_steps() {
        let blocks = vec![block("01-dry-808080", "dry", &[("#808080", 54.0)])];
        let p = plan(&blocks, None, &settings()).unwrap();
        let actions = actions(&p);
        assert_eq!(actions, ["cut", "prepare", "mix", "spray", "print", "dry"]);
        let bad = vec![block("x", "paint", &[])];
        assert!(plan(&bad, None, &settings())
            .unwrap_err()
            .message
            .contains("role \"paint\""));
    }

    #[test]
    fn steps_name_the_cut_files_of_the_export() {
        let blocks = vec![
            block("01-masking", "masking", &[]),
            block("02-wet-f0e0a0", "wet", &[("#f0e0a0", 88.0)]),
        ];
        let mut s = settings();
        s.export = "laser".into();
        // laser-export's checks, as far as the plan reads them
        let checks = json!({
            "purpose": "woodblock",
            "mirrored": true,
            "block_mm": [210.0, 143.0],
            "print_mm": [200.0, 133.0],
            "origin_mm": [5.0, 5.0],
            "registration": "marks-and-frame",
            "limits": {"spot_compensation_mm": 0.05},
            "layers": [{"name": "01-masking"}, {"name": "02-wet-f0e0a0"}],
            "jig": {"arm_width_mm": 25.0, "inner_edges_mm": [210.0, 143.0], "height_mm": 26.0},
        });
        let p = plan(&blocks, Some(&checks), &s).unwrap();
        let steps = p["steps"].as_array().unwrap();
        let cut = steps[0]["instruction"].as_str().unwrap();
        assert!(cut.contains("from laser.pdf.pdf, one page per block"), "{cut}");
        assert!(cut.contains("every block is 210 x 143 mm"), "{cut}");
        assert!(cut.contains("laser.jig.svg twice"), "{cut}");
        assert!(cut.contains("inner edges 210 x 143 mm long, 26 mm high"), "{cut}");
        let prepare = steps[1]["instruction"].as_str().unwrap();
        assert!(
            prepare.contains("lands 5 mm from the side arm and 5 mm from the top arm"),
            "{prepare}"
        );
        let mask = &steps[3];
        assert_eq!(mask["action"], "mask");
        assert_eq!(mask["cut_file"]["pdf_page"], 1);
        assert_eq!(mask["cut_file"]["svg_layer"], "block-01-masking");
        let wet = steps.iter().find(|s| s["action"] == "print").unwrap();
        assert!(wet["instruction"]
            .as_str()
            .unwrap()
            .contains("block 02-wet-f0e0a0 (cut file: page 2 of laser.pdf.pdf)"));
        assert_eq!(p["cut_files"]["block_mm"], json!([210.0, 143.0]));
        // the export of other blocks is refused, by name
        let other = vec![block("01-masking", "masking", &[])];
        let e = plan(&other, Some(&checks), &s).unwrap_err();
        assert!(
            e.message.contains("input \"cut\"") && e.message.contains("are not the blocks"),
            "{e}"
        );
        let mut tactile = checks.clone();
        tactile["purpose"] = json!("tactile");
        assert!(plan(&blocks, Some(&tactile), &s)
            .unwrap_err()
            .message
            .contains("not woodblock"));
        // a block set without a frame is sawn to size
        let mut framed = checks;
        framed["registration"] = json!("corner-marks");
        let p = plan(&blocks, Some(&framed), &s).unwrap();
        assert!(p["steps"][0]["instruction"]
            .as_str()
            .unwrap()
            .contains("saw each block to exactly 210 x 143 mm"));
    }
}

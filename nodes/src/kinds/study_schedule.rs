//! `study-schedule`: who feels which sheet of which object when, and what lies on the table,
//! for the tactile matching study (thesis 4.4, User Study 3), with the facilitator's sheet
//! and the answer form.
//!
//! The thesis' procedure: a participant gets one object at a time, its three printed
//! variations and one illustration of "type A", and picks the variation the illustration
//! shows; after all objects, the same again with "type B". For half of the participants
//! type A is the baseline (BANA) and type B ours, for the other half the reverse. The
//! illustrations show the middle variation. The training object (the jug) comes first and
//! is not scored.
//!
//! `objects` lists the objects in the order presented, each as `"name: a, b, c"`, its
//! variations in the order the designer made them; the middle one is the one drawn.
//! Which half sees the baseline first is `assignment`: `shuffled` (default) draws exactly
//! half (the extra one of an odd count sees the baseline first) at random, `alternate` gives
//! the baseline first to participants 1, 3, 5, ... The three variations lie on the table in
//! an order drawn per participant and trial (`table_order = shuffled`) or as listed
//! (`fixed`). Randomness is a SplitMix64 stream seeded from the node's key (change `seed` to
//! draw another schedule), so the same recipe gives the same schedule on every machine.
//!
//! Outputs: `schedule` (JSON, per participant the order of styles and every trial),
//! `facilitator` (Markdown, a section per participant: what to lay out left to right and
//! which sheet to hand over, with a blank for the answer), the same as `facilitator-pdf` (a
//! landscape A4 page per participant, to print) and `form` (CSV, a row per scored
//! trial with an empty `answer` column; `study-analysis` reads it back once filled in).

use serde_json::json;

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "study-schedule",
    version: 1,
    doc: "the counterbalanced schedule of the tactile matching study (4.4): per participant the sheets, objects and table order; the facilitator's sheet and the answer form",
    inputs: &[],
    outputs: &[
        PortSpec::new("schedule", PortType::Data, "per participant: the style order and every trial"),
        PortSpec::new(
            "facilitator",
            PortType::Document,
            "Markdown: per participant, what to lay out and hand over, trial by trial",
        ),
        PortSpec::new(
            "facilitator-pdf",
            PortType::Document,
            "the facilitator's sheet as PDF: a landscape A4 page per participant",
        ),
        PortSpec::new(
            "form",
            PortType::Document,
            "CSV answer form: a row per scored trial, `answer` left empty",
        ),
    ],
    params: &[
        ParamSpec {
            name: "participants",
            ty: ParamType::Int { min: 1, max: 10_000 },
            default: Default::Int(20),
            unit: "",
            doc: "how many take part (the thesis: 20)",
        },
        ParamSpec {
            name: "objects",
            ty: ParamType::Names,
            default: Default::Empty,
            unit: "",
            doc: "the objects in the order presented, each \"name: a, b, c\" (three variations; the middle one is drawn)",
        },
        ParamSpec {
            name: "training",
            ty: ParamType::Names,
            default: Default::Empty,
            unit: "",
            doc: "objects presented first to train, not scored, as in objects (the thesis: the jug)",
        },
        ParamSpec {
            name: "assignment",
            ty: ParamType::Choice(&["shuffled", "alternate"]),
            default: Default::Choice("shuffled"),
            unit: "",
            doc: "who sees the baseline first: exactly half drawn at random, or participants 1, 3, 5, ...",
        },
        ParamSpec {
            name: "table_order",
            ty: ParamType::Choice(&["shuffled", "fixed"]),
            default: Default::Choice("shuffled"),
            unit: "",
            doc: "the three variations' places on the table: drawn per participant and trial, or as listed",
        },
        ParamSpec {
            name: "seed",
            ty: ParamType::Int { min: 0, max: i64::MAX },
            default: Default::Int(1),
            unit: "",
            doc: "enters the node's key: another value draws another schedule",
        },
    ],
    run,
};

/// One object of the study: its name and three variations, the middle one drawn.
#[derive(Clone, Debug, PartialEq)]
struct Object {
    name: String,
    variations: [String; 3],
}

impl Object {
    fn drawn(&self) -> &str {
        &self.variations[1]
    }
}

/// Parses `"name: a, b, c"`.
fn object(param: &str, entry: &str) -> Result<Object, NodeError> {
    let bad = |what: &str| {
        NodeError::new(format!(
            "study-schedule: {param} entry {entry:?}: {what} (write \"name: a, b, c\", three variations, the middle one drawn)"
        ))
    };
    let (name, rest) = entry
        .split_once(':')
        .ok_or_else(|| bad("no ':' after the object's name"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(bad("the object has no name"));
    }
    let vs: Vec<String> = rest.split(',').map(|v| v.trim().to_string()).collect();
    if vs.len() != 3 {
        return Err(bad(&format!("{} variations, not 3", vs.len())));
    }
    if vs.iter().any(|v| v.is_empty()) {
        return Err(bad("a variation has no name"));
    }
    if vs[0] == vs[1] || vs[1] == vs[2] || vs[0] == vs[2] {
        return Err(bad("two variations share a name"));
    }
    for text in std::iter::once(name).chain(vs.iter().map(String::as_str)) {
        if text.contains(['"', '\n', '\r']) {
            return Err(bad("names may not hold quotes or line breaks"));
        }
    }
    Ok(Object {
        name: name.to_string(),
        variations: [vs[0].clone(), vs[1].clone(), vs[2].clone()],
    })
}

/// SplitMix64 (Steele, Lea and Flood 2014): a small, well-mixed stream from one seed.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in 0..n (n > 0), by rejection so no value is favoured.
    fn below(&mut self, n: u64) -> u64 {
        let zone = u64::MAX - u64::MAX % n;
        loop {
            let x = self.next();
            if x < zone {
                return x % n;
            }
        }
    }

    /// Fisher-Yates.
    fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = self.below(i as u64 + 1) as usize;
            v.swap(i, j);
        }
    }
}

/// One presentation: an object, a sheet style, and the variations left to right.
struct Trial<'a> {
    /// 0 for training, else 1, 2, ... in the participant's order.
    number: usize,
    block: &'static str,
    style: &'static str,
    object: &'a Object,
    table: [&'a str; 3],
}

fn run(_inputs: &Inputs, params: &Params, ctx: &Context) -> Result<Outputs, NodeError> {
    let n = params.int("participants")? as usize;
    let parse = |name: &str| -> Result<Vec<Object>, NodeError> {
        params.names(name)?.iter().map(|e| object(name, e)).collect()
    };
    let objects = parse("objects")?;
    let training = parse("training")?;
    if objects.is_empty() {
        return Err(NodeError::new(
            "study-schedule: objects is empty; list the objects in the order presented, each \"name: a, b, c\"",
        ));
    }
    for (i, o) in objects.iter().chain(&training).enumerate() {
        if objects.iter().chain(&training).take(i).any(|p| p.name == o.name) {
            return Err(NodeError::new(format!(
                "study-schedule: the object {:?} is listed twice",
                o.name
            )));
        }
    }
    let mut rng = SplitMix(ctx.seed);
    // who sees the baseline first: exactly half (the odd one out does too)
    let mut baseline_first: Vec<bool> = (0..n).map(|i| i < n.div_ceil(2)).collect();
    match params.choice("assignment")? {
        "alternate" => {
            for (i, b) in baseline_first.iter_mut().enumerate() {
                *b = i % 2 == 0;
            }
        }
        _ => rng.shuffle(&mut baseline_first),
    }
    let shuffled_table = params.choice("table_order")? == "shuffled";
    let width = n.to_string().len().max(2);
    let mut people = Vec::with_capacity(n);
    // per participant: the heading and the rows of the PDF sheet
    let mut pages: Vec<(String, Vec<[String; 6]>)> = Vec::with_capacity(n);
    let mut md = String::from("# Tactile matching study: the facilitator's sheet\n\n");
    md.push_str(&format!(
        "{n} participants, {} objects in this order: {}. Each participant matches every object \
         twice, first with one style of sheet (type A), then with the other (type B); half see \
         the baseline first. Lay the three printed variations out left to right as listed, hand \
         over the sheet named, and write the variation the participant picks in the answer \
         form (`form.csv`, column `answer`). Every sheet shows the middle variation.\n",
        objects.len(),
        objects
            .iter()
            .map(|o| o.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    ));
    let mut csv = String::from(
        "participant,trial,block,style,object,table_left,table_middle,table_right,drawn,answer\n",
    );
    for (p, &bf) in baseline_first.iter().enumerate() {
        let id = format!("P{:0width$}", p + 1);
        let styles: [&'static str; 2] = if bf {
            ["baseline", "ours"]
        } else {
            ["ours", "baseline"]
        };
        let mut trials: Vec<Trial> = Vec::new();
        let table = |rng: &mut SplitMix| -> [usize; 3] {
            let mut order = [0, 1, 2];
            if shuffled_table {
                rng.shuffle(&mut order);
            }
            order
        };
        for o in &training {
            for style in styles {
                let t = table(&mut rng);
                trials.push(Trial {
                    number: 0,
                    block: "training",
                    style,
                    object: o,
                    table: t.map(|k| o.variations[k].as_str()),
                });
            }
        }
        let mut number = 0;
        for (block, style) in ["A", "B"].into_iter().zip(styles) {
            for o in &objects {
                number += 1;
                let t = table(&mut rng);
                trials.push(Trial {
                    number,
                    block,
                    style,
                    object: o,
                    table: t.map(|k| o.variations[k].as_str()),
                });
            }
        }
        md.push_str(&format!(
            "\n## {id}: {} first\n\n| trial | sheet | object | left | middle | right | answer |\n|---|---|---|---|---|---|---|\n",
            styles[0]
        ));
        let mut rows = Vec::with_capacity(trials.len());
        for t in &trials {
            let label = if t.number == 0 {
                "training".to_string()
            } else {
                format!("{} ({})", t.number, t.block)
            };
            md.push_str(&format!(
                "| {label} | {} | {} | {} | {} | {} | |\n",
                t.style, t.object.name, t.table[0], t.table[1], t.table[2]
            ));
            rows.push([
                label,
                t.style.to_string(),
                t.object.name.clone(),
                t.table[0].to_string(),
                t.table[1].to_string(),
                t.table[2].to_string(),
            ]);
            if t.number > 0 {
                let cells = [
                    id.as_str(),
                    &t.number.to_string(),
                    t.block,
                    t.style,
                    &t.object.name,
                    t.table[0],
                    t.table[1],
                    t.table[2],
                    t.object.drawn(),
                    "",
                ];
                let row: Vec<String> = cells.iter().map(|c| csv_field(c)).collect();
                csv.push_str(&row.join(","));
                csv.push('\n');
            }
        }
        let trial_json: Vec<serde_json::Value> = trials
            .iter()
            .map(|t| {
                json!({
                    "trial": t.number,
                    "block": t.block,
                    "style": t.style,
                    "object": t.object.name,
                    "table": t.table,
                    "drawn": t.object.drawn(),
                })
            })
            .collect();
        pages.push((format!("{id}: {} first", styles[0]), rows));
        people.push(json!({"participant": id, "first": styles[0], "trials": trial_json}));
    }
    let first_count = baseline_first.iter().filter(|&&b| b).count();
    let schedule = json!({
        "participants": n,
        "baseline_first": first_count,
        "ours_first": n - first_count,
        "assignment": params.choice("assignment")?,
        "table_order": params.choice("table_order")?,
        "objects": objects.iter().map(|o| json!({"name": o.name, "variations": o.variations, "drawn": o.drawn()})).collect::<Vec<_>>(),
        "training": training.iter().map(|o| json!({"name": o.name, "variations": o.variations, "drawn": o.drawn()})).collect::<Vec<_>>(),
        "schedule": people,
    });
    let doc = |extension: &str, text: String| {
        Value::Document(Document {
            extension: extension.into(),
            bytes: text.into_bytes(),
        })
    };
    Ok(Outputs::from([
        ("schedule", Value::Data(schedule)),
        ("facilitator", doc("md", md)),
        (
            "facilitator-pdf",
            Value::Document(Document {
                extension: "pdf".into(),
                bytes: sheet_pdf(&pages),
            }),
        ),
        ("form", doc("csv", csv)),
    ]))
}

/// The facilitator's sheet as PDF (pdf-writer): a landscape A4 page per participant, the
/// heading and a line per trial in Helvetica (a standard font, not embedded: the bytes
/// depend only on the text), WinAnsi-encoded (characters outside Latin-1 print as "?").
fn sheet_pdf(pages: &[(String, Vec<[String; 6]>)]) -> Vec<u8> {
    use pdf_writer::{Content, Finish, Name, Pdf, Rect, Ref, Str};
    let encode = |t: &str| -> Vec<u8> {
        t.chars()
            .map(|c| match c as u32 {
                0x20..=0x7e | 0xa0..=0xff => c as u32 as u8,
                _ => b'?',
            })
            .collect()
    };
    let mut pdf = Pdf::new();
    let (catalog, tree, font) = (Ref::new(1), Ref::new(2), Ref::new(3));
    let ids: Vec<Ref> = (0..pages.len()).map(|i| Ref::new(4 + 2 * i as i32)).collect();
    pdf.catalog(catalog).pages(tree);
    pdf.pages(tree)
        .kids(ids.iter().copied())
        .count(pages.len() as i32);
    pdf.type1_font(font)
        .base_font(Name(b"Helvetica"))
        .encoding_predefined(Name(b"WinAnsiEncoding"));
    // columns: trial, sheet, object, left, middle, right (pt from the left edge)
    const X: [f32; 6] = [36.0, 96.0, 156.0, 296.0, 476.0, 656.0];
    for (i, (heading, rows)) in pages.iter().enumerate() {
        let content_id = Ref::new(5 + 2 * i as i32);
        let mut page = pdf.page(ids[i]);
        page.media_box(Rect::new(0.0, 0.0, 842.0, 595.0));
        page.parent(tree);
        page.contents(content_id);
        page.resources().fonts().pair(Name(b"F1"), font);
        page.finish();
        let mut c = Content::new();
        let line = |c: &mut Content, x: f32, y: f32, size: f32, text: &str| {
            let bytes = encode(text);
            c.begin_text();
            c.set_font(Name(b"F1"), size);
            c.next_line(x, y);
            c.show(Str(&bytes));
            c.end_text();
        };
        line(&mut c, X[0], 550.0, 16.0, heading);
        let head = ["trial", "sheet", "object", "left", "middle", "right"];
        for (x, h) in X.iter().zip(head) {
            line(&mut c, *x, 520.0, 10.0, h);
        }
        for (r, row) in rows.iter().enumerate() {
            let y = 500.0 - 22.0 * r as f32;
            for (x, cell) in X.iter().zip(row) {
                line(&mut c, *x, y, 10.0, cell);
            }
        }
        pdf.stream(content_id, &c.finish());
    }
    pdf.finish()
}

/// A CSV field, quoted when it holds a comma (RFC 4180; names hold no quotes or breaks).
fn csv_field(s: &str) -> String {
    if s.contains(',') {
        format!("\"{s}\"")
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::{BTreeMap, BTreeSet};

    const OBJECTS: [&str; 3] = [
        "monitor 1: flat base, round base, square base",
        "table 1, square: rectangular legs, cylindrical legs, legs with connectors",
        "chair: curved back, flat back, flat back with cushion",
    ];

    fn schedule(
        set: &[(&str, ParamValue)],
        seed: u64,
    ) -> Result<(serde_json::Value, String, String), NodeError> {
        let mut p = KIND.default_params();
        p.insert(
            "objects".into(),
            ParamValue::Names(OBJECTS.iter().map(|s| s.to_string()).collect()),
        );
        for (k, v) in set {
            p.insert(k.to_string(), v.clone());
        }
        let ctx = Context {
            seed,
            ..Context::default()
        };
        let mut out = (KIND.run)(&Inputs::new(BTreeMap::new()), &Params::new(p), &ctx)?;
        let text = |o: Option<Value>| match o {
            Some(Value::Document(d)) => String::from_utf8(d.bytes).unwrap(),
            _ => panic!(),
        };
        let Some(Value::Data(s)) = out.remove("schedule") else {
            panic!()
        };
        let md = text(out.remove("facilitator"));
        let csv = text(out.remove("form"));
        Ok((s, md, csv))
    }

    #[test]
    fn half_see_the_baseline_first_and_every_object_twice_in_order() {
        for (n, assignment) in [(20, "shuffled"), (7, "shuffled"), (6, "alternate")] {
            let (s, _, _) = schedule(
                &[
                    ("participants", ParamValue::Int(n)),
                    ("assignment", ParamValue::Choice(assignment.into())),
                ],
                42,
            )
            .unwrap();
            let people = s["schedule"].as_array().unwrap();
            assert_eq!(people.len(), n as usize);
            let first: Vec<&str> = people.iter().map(|p| p["first"].as_str().unwrap()).collect();
            let baseline = first.iter().filter(|&&f| f == "baseline").count();
            assert_eq!(baseline, (n as usize).div_ceil(2), "{assignment}: {first:?}");
            if assignment == "alternate" {
                assert!(first
                    .iter()
                    .enumerate()
                    .all(|(i, f)| (*f == "baseline") == (i % 2 == 0)));
            }
            for p in people {
                let trials = p["trials"].as_array().unwrap();
                assert_eq!(trials.len(), 6);
                let styles = [
                    p["first"].as_str().unwrap(),
                    if p["first"] == "ours" { "baseline" } else { "ours" },
                ];
                for (i, t) in trials.iter().enumerate() {
                    // block A: all objects in order with the first style, then block B
                    assert_eq!(t["trial"], json!(i + 1));
                    assert_eq!(t["style"], json!(styles[i / 3]));
                    assert_eq!(t["block"], json!(["A", "B"][i / 3]));
                    let o = object("objects", OBJECTS[i % 3]).unwrap();
                    assert_eq!(t["object"], json!(o.name));
                    assert_eq!(t["drawn"], json!(o.variations[1]));
                    // the table holds the three variations, each once
                    let table: BTreeSet<&str> = t["table"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|v| v.as_str().unwrap())
                        .collect();
                    assert_eq!(table, o.variations.iter().map(String::as_str).collect());
                }
            }
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_schedule_another_draws_another() {
        let a = schedule(&[], 7).unwrap();
        assert_eq!(a, schedule(&[], 7).unwrap());
        let b = schedule(&[], 8).unwrap();
        assert_ne!(a.0["schedule"], b.0["schedule"]);
        // shuffled tables: over 20 participants x 6 trials the drawn variation lies in every
        // place; fixed: always in the middle
        let places = |s: &serde_json::Value| -> BTreeSet<usize> {
            s["schedule"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|p| p["trials"].as_array().unwrap().clone())
                .map(|t| {
                    t["table"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .position(|v| *v == t["drawn"])
                        .unwrap()
                })
                .collect()
        };
        assert_eq!(places(&a.0), BTreeSet::from([0, 1, 2]));
        let fixed = schedule(&[("table_order", ParamValue::Choice("fixed".into()))], 7).unwrap();
        assert_eq!(places(&fixed.0), BTreeSet::from([1]));
    }

    #[test]
    fn the_form_and_the_sheet_list_every_scored_trial_and_training_comes_first() {
        let (s, md, csv) = schedule(
            &[
                ("participants", ParamValue::Int(4)),
                (
                    "training",
                    ParamValue::Names(vec!["jug: round, square, hexagonal".into()]),
                ),
            ],
            3,
        )
        .unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "participant,trial,block,style,object,table_left,table_middle,table_right,drawn,answer"
        );
        // 4 participants x 6 scored trials; training is not on the form
        assert_eq!(lines.len(), 1 + 24);
        assert!(!csv.contains("jug"));
        // the object with a comma in its name is quoted; every row has 10 fields and an
        // empty answer
        assert!(csv.contains("\"table 1, square\""));
        for l in &lines[1..] {
            let unquoted = l.replace("\"table 1, square\"", "table");
            assert_eq!(unquoted.split(',').count(), 10, "{l}");
            assert!(l.ends_with(','), "{l}");
        }
        // training: the jug in both styles, before trial 1, in the sheet and the schedule
        let p1 = &s["schedule"][0]["trials"];
        assert_eq!(p1[0]["trial"], json!(0));
        assert_eq!(p1[1]["trial"], json!(0));
        assert_eq!(p1[0]["object"], json!("jug"));
        assert_eq!(p1[2]["trial"], json!(1));
        assert!(md.contains("## P01:") && md.contains("## P04:"), "{md}");
        assert!(md.contains("| training |"), "{md}");
        assert_eq!(md.matches("| 1 (A) |").count(), 4);
    }

    #[test]
    fn the_filled_form_is_what_study_analysis_reads() {
        // every participant picks the drawn variation with our sheets and the left one with
        // the baseline's: ours 100%, the baseline's as often as the drawn one lay left
        let (s, _, csv) = schedule(&[("participants", ParamValue::Int(10))], 5).unwrap();
        let mut filled = String::new();
        let mut left_drawn = 0;
        for (i, line) in csv.lines().enumerate() {
            if i == 0 {
                filled.push_str(line);
                filled.push('\n');
                continue;
            }
            let t = &s["schedule"][(i - 1) / 6]["trials"][(i - 1) % 6];
            let answer = if t["style"] == "ours" {
                &t["drawn"]
            } else {
                &t["table"][0]
            };
            if t["style"] == "baseline" && t["table"][0] == t["drawn"] {
                left_drawn += 1;
            }
            filled.push_str(line);
            filled.push_str(answer.as_str().unwrap());
            filled.push('\n');
        }
        let file = FileInput {
            path: "form.csv".into(),
            bytes: std::sync::Arc::new(filled.into_bytes()),
            hash: String::new(),
        };
        let analysis = crate::kinds::study_analysis::KIND;
        let mut out = (analysis.run)(
            &Inputs::default(),
            &analysis.params_with(&[("answers", ParamValue::File(file))]),
            &Context::default(),
        )
        .unwrap();
        let Some(Value::Data(stats)) = out.remove("stats") else {
            panic!()
        };
        let pooled = &stats["pooled"];
        assert_eq!(
            (pooled["ours"]["n"].as_u64(), pooled["ours"]["k"].as_u64()),
            (Some(30), Some(30))
        );
        assert_eq!(pooled["baseline"]["n"], json!(30));
        assert_eq!(pooled["baseline"]["k"], json!(left_drawn), "{stats}");
        assert_eq!(pooled["paired"]["pairs"], json!(30));
    }

    /// The PDF sheet, read back by poppler's pdftotext (skipped where it is missing): a page
    /// per participant with its heading and every trial's object and table.
    #[test]
    fn the_pdf_sheet_has_a_page_per_participant_that_poppler_reads() {
        let mut p = KIND.default_params();
        p.insert(
            "objects".into(),
            ParamValue::Names(OBJECTS.iter().map(|s| s.to_string()).collect()),
        );
        p.insert("participants".into(), ParamValue::Int(3));
        let ctx = Context {
            seed: 9,
            ..Context::default()
        };
        let out = (KIND.run)(&Inputs::new(BTreeMap::new()), &Params::new(p), &ctx).unwrap();
        let Some(Value::Document(pdf)) = out.get("facilitator-pdf") else {
            panic!()
        };
        assert_eq!(pdf.extension, "pdf");
        assert!(pdf.bytes.starts_with(b"%PDF-"));
        if std::process::Command::new("pdftotext")
            .arg("-v")
            .output()
            .is_err()
        {
            eprintln!("skipped: pdftotext is not installed (apt-get install poppler-utils)");
            return;
        }
        let path = std::env::temp_dir().join(format!("stylfab-schedule-{}.pdf", std::process::id()));
        std::fs::write(&path, &pdf.bytes).unwrap();
        let run = std::process::Command::new("pdftotext")
            .args(["-layout".as_ref(), path.as_os_str(), "-".as_ref()])
            .output()
            .unwrap();
        let _ = std::fs::remove_file(&path);
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        let text = String::from_utf8(run.stdout).unwrap();
        let pages: Vec<&str> = text.split('\u{c}').filter(|p| !p.trim().is_empty()).collect();
        assert_eq!(pages.len(), 3, "{text}");
        let Some(Value::Data(s)) = out.get("schedule") else {
            panic!()
        };
        for (i, page) in pages.iter().enumerate() {
            let who = &s["schedule"][i];
            assert!(
                page.contains(&format!(
                    "P{:02}: {} first",
                    i + 1,
                    who["first"].as_str().unwrap()
                )),
                "{page}"
            );
            for t in who["trials"].as_array().unwrap() {
                let line = page
                    .lines()
                    .find(|l| {
                        l.trim_start().starts_with(&format!(
                            "{} ({})",
                            t["trial"],
                            t["block"].as_str().unwrap()
                        ))
                    })
                    .unwrap_or_else(|| panic!("trial {} missing: {page}", t["trial"]));
                for v in t["table"].as_array().unwrap() {
                    assert!(line.contains(v.as_str().unwrap()), "{line}");
                }
            }
        }
    }

    #[test]
    fn bad_object_lists_are_refused_with_the_entry_named() {
        let bad = |entries: &[&str]| {
            schedule(
                &[(
                    "objects",
                    ParamValue::Names(entries.iter().map(|s| s.to_string()).collect()),
                )],
                1,
            )
            .unwrap_err()
            .to_string()
        };
        let e = bad(&["chair curved, flat, cushion"]);
        assert!(
            e.contains("\"chair curved, flat, cushion\"") && e.contains("no ':'"),
            "{e}"
        );
        let e = bad(&["chair: curved, flat"]);
        assert!(e.contains("2 variations, not 3"), "{e}");
        let e = bad(&["chair: a, b, a"]);
        assert!(e.contains("share a name"), "{e}");
        let e = bad(&["chair: a, b, c", "chair: d, e, f"]);
        assert!(e.contains("listed twice"), "{e}");
        let e = bad(&[]);
        assert!(e.contains("objects is empty"), "{e}");
    }
}

//! Tests of `study-analysis`: the mixed-model fit and its reports.

use super::*;
use std::sync::Arc;

fn analyse(csv: impl AsRef<[u8]>, extra: &[(&str, ParamValue)]) -> Result<Outputs, NodeError> {
    let file = FileInput {
        path: "study/answers.csv".into(),
        bytes: Arc::new(csv.as_ref().to_vec()),
        hash: String::new(),
    };
    let mut set = vec![("answers", ParamValue::File(file))];
    set.extend(extra.iter().cloned());
    (KIND.run)(&Inputs::default(), &KIND.params_with(&set), &Context::default())
}

fn stats(csv: &str) -> serde_json::Value {
    match analyse(csv, &[]).unwrap().remove("stats") {
        Some(Value::Data(v)) => v,
        other => panic!("unexpected output {other:?}"),
    }
}

fn error(csv: &str) -> String {
    analyse(csv, &[]).unwrap_err().message
}

/// Per object, which of P1..P8 answer correctly with ours and with the baseline.
const DESIGN: [(&str, [bool; 8], [bool; 8]); 3] = {
    const T: bool = true;
    const F: bool = false;
    [
        // ours 8/8, baseline 1/8: b = 7, c = 0
        ("chair", [T; 8], [T, F, F, F, F, F, F, F]),
        // ours 6/8, baseline 3/8: b = 4 (P3-P6), c = 1 (P7), both 2, neither 1
        (
            "table, \"square\"",
            [T, T, T, T, T, T, F, F],
            [T, T, F, F, F, F, T, F],
        ),
        // ours 2/8, baseline 5/8: b = 0, c = 3, both 2, neither 3
        ("headphones", [T, T, F, F, F, F, F, F], [T, T, T, T, T, F, F, F]),
    ]
};

/// The design as the facilitator would write it: quoted fields, an extra notes column
/// with a comma and a line break, padding, styles alternating in the sheet's order.
fn design_csv() -> String {
    let mut s = String::from("Participant,object,notes,style,drawn,answer\n");
    for (object, ours, baseline) in DESIGN {
        let quoted = format!("\"{}\"", object.replace('"', "\"\""));
        for p in 0..8 {
            for (style, right) in [("ours", ours[p]), ("baseline", baseline[p])] {
                let answer = if right { " B " } else { ["A", "C"][p % 2] };
                let note = if p == 0 { "\"slow, then\nsure\"" } else { "" };
                s += &format!("P{},{quoted},{note},{style},B,{answer}\n", p + 1);
            }
        }
    }
    s
}

/// The Wilson interval in its count form, `(k + z²/2 ± z sqrt(k(n-k)/n + z²/4)) / (n + z²)`:
/// another arrangement of the formula than the node's.
fn wilson_reference(k: u64, n: u64) -> [f64; 2] {
    let (k, n, z2) = (k as f64, n as f64, Z * Z);
    let root = Z * (k * (n - k) / n + z2 / 4.0).sqrt();
    [(k + z2 / 2.0 - root) / (n + z2), (k + z2 / 2.0 + root) / (n + z2)]
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn check_tally(v: &serde_json::Value, n: u64, k: u64) {
    assert_eq!((v["n"].as_u64(), v["k"].as_u64()), (Some(n), Some(k)), "{v}");
    assert!(
        close(v["rate"].as_f64().unwrap(), k as f64 / n as f64, 1e-15),
        "{v}"
    );
    let [lo, hi] = wilson_reference(k, n);
    let got = &v["wilson"];
    assert!(close(got[0].as_f64().unwrap(), lo, 1e-12), "{v} vs {lo}");
    assert!(close(got[1].as_f64().unwrap(), hi, 1e-12), "{v} vs {hi}");
}

#[test]
fn rates_intervals_and_paired_counts_of_a_known_design() {
    let s = stats(&design_csv());
    assert_eq!(s["trials"], 48);
    assert_eq!(s["unanswered"], 0);
    let objects = s["objects"].as_array().unwrap();
    let names: Vec<&str> = objects.iter().map(|o| o["object"].as_str().unwrap()).collect();
    assert_eq!(names, ["chair", "table, \"square\"", "headphones"]);
    let want = [(8, 1, [7, 0, 1, 0]), (6, 3, [4, 1, 2, 1]), (2, 5, [0, 3, 2, 3])];
    for (o, (ours, baseline, [b, c, both, neither])) in objects.iter().zip(want) {
        check_tally(&o["ours"], 8, ours);
        check_tally(&o["baseline"], 8, baseline);
        let p = &o["paired"];
        let got: Vec<u64> = ["pairs", "b", "c", "both_correct", "both_wrong"]
            .iter()
            .map(|f| p[f].as_u64().unwrap())
            .collect();
        assert_eq!(got, [8, b, c, both, neither], "{}", o["object"]);
    }
    // chair: 2 P(X <= 0), X ~ Bin(7, 1/2); table: 2 * 6/32; headphones: 2 * 1/8
    let ps: Vec<f64> = objects
        .iter()
        .map(|o| o["paired"]["p"].as_f64().unwrap())
        .collect();
    assert_eq!(ps, [2.0 / 128.0, 0.375, 0.25]);
    let pooled = &s["pooled"];
    check_tally(&pooled["ours"], 24, 16);
    check_tally(&pooled["baseline"], 24, 9);
    assert_eq!(pooled["paired"]["b"], 11);
    assert_eq!(pooled["paired"]["c"], 4);
    assert_eq!(pooled["paired"]["both_correct"], 5);
    assert_eq!(pooled["paired"]["both_wrong"], 4);
    // 2 (1 + 15 + 105 + 455 + 1365) / 2^15
    assert_eq!(pooled["paired"]["p"], 2.0 * 1941.0 / 32768.0);
}

#[test]
fn wilson_matches_published_values() {
    let four = |k, n| wilson(k, n).unwrap().map(|v| (v * 1e4).round() / 1e4);
    assert_eq!(four(8, 10), [0.4902, 0.9433]);
    assert_eq!(four(0, 10), [0.0, 0.2775]);
    assert_eq!(four(10, 10), [0.7225, 1.0]);
    assert_eq!(four(1, 2), [0.0945, 0.9055]);
    assert_eq!(wilson(0, 0), None);
    const MORE: [(u64, u64); 7] = [
        (1, 1),
        (3, 7),
        (58, 140),
        (29, 140),
        (0, 20),
        (20, 20),
        (199, 400),
    ];
    for (k, n) in MORE {
        let [lo, hi] = wilson(k, n).unwrap();
        let [rlo, rhi] = wilson_reference(k, n);
        assert!(
            close(lo, rlo.max(0.0), 1e-12) && close(hi, rhi.min(1.0), 1e-12),
            "{k}/{n}"
        );
        assert!((0.0..=1.0).contains(&lo) && lo <= k as f64 / n as f64 && hi <= 1.0);
    }
}

#[test]
fn mcnemar_exact_matches_known_values() {
    assert_eq!(mcnemar_exact(1, 6), 0.125);
    assert_eq!(mcnemar_exact(6, 1), 0.125);
    assert_eq!(mcnemar_exact(0, 5), 0.0625);
    assert_eq!(mcnemar_exact(3, 3), 1.0);
    assert_eq!(mcnemar_exact(10, 2), 0.03857421875);
    assert_eq!(mcnemar_exact(0, 0), 1.0);
    assert_eq!(mcnemar_exact(2, 3), 1.0);
    // 2 P(X = 0) for 400 discordant pairs: 2^-399, far below where 2^-m underflows
    let tiny = mcnemar_exact(0, 400);
    assert!(close(tiny / 2f64.powi(-399), 1.0, 1e-12), "{tiny:e}");
    let tinier = mcnemar_exact(0, 1000);
    assert!(close(tinier / 2f64.powi(-999), 1.0, 1e-12), "{tinier:e}");
}

#[test]
fn the_log_space_tail_agrees_with_the_exact_integer_one() {
    for m in [20u64, 64, 100, 127] {
        for k in 0..m.div_ceil(2) {
            let exact = binomial_tail_exact(m, k);
            let log = binomial_tail_log(m, k);
            assert!(
                close(log / exact, 1.0, 1e-12),
                "m {m} k {k}: {log:e} vs {exact:e}"
            );
        }
    }
    // a few hundred pairs: the tail is still a probability, symmetric and monotone
    let p: Vec<f64> = (130..=150).map(|b| mcnemar_exact(b, 300 - b)).collect();
    assert!(p.windows(2).all(|w| w[0] < w[1]) && p[20] == 1.0, "{p:?}");
    assert_eq!(mcnemar_exact(120, 180), mcnemar_exact(180, 120));
}

#[test]
fn a_bad_style_names_its_line_and_column() {
    // the note's line break makes P2's row start on line 4
    let csv = "participant,object,style,drawn,answer,notes\nP1,chair,ours,B,B,\"two\nlines\"\n\
               P2,chair,Ours,B,B,\n";
    let want = "line 4, column \"style\": unknown style \"Ours\" (a style is \"ours\" or \"baseline\")";
    assert_eq!(error(csv), format!("\"study/answers.csv\" {want}"));
}

#[test]
fn a_missing_column_names_it_and_the_header_line() {
    let csv = "participant,object,style,drawn,choice\nP1,chair,ours,B,B\n";
    let want = "line 1, column \"answer\": the header row has no such column (it has \"participant\", \
                \"object\", \"style\", \"drawn\", \"choice\")";
    assert_eq!(error(csv), format!("\"study/answers.csv\" {want}"));
}

#[test]
fn other_sheet_errors_say_where_and_what() {
    const HEAD: &str = "participant,object,style,drawn,answer\n";
    let cases: [(&[u8], &str); 6] = [
        (
            b"P1,chair,ours,B,A\nP1,chair,baseline,B,A\nP1, chair ,ours,B,B\n",
            " line 4: a second trial of participant \"P1\" with object \"chair\" in style \"ours\" \
             (the first is on line 2)",
        ),
        (
            b"P1,chair,ours,B,\n",
            " line 2, column \"answer\": the answer is empty (set unanswered = \"skip\" to leave \
             such trials out)",
        ),
        (
            b"P1,,ours,B,B\n",
            " line 2, column \"object\": the field is empty",
        ),
        (
            b"P1,chair,ours,B,B\nP2,chair,ours,B\n",
            " line 3: the row has 4 fields where the header row has 5",
        ),
        (
            b"P1,ch\xe9ir,ours,B,B\n",
            " line 2: field 2 is not valid UTF-8 text",
        ),
        (b"", ": no trials, only the header row"),
    ];
    for (rows, want) in cases {
        let csv = [HEAD.as_bytes(), rows].concat();
        assert_eq!(
            analyse(csv, &[]).unwrap_err().message,
            format!("\"study/answers.csv\"{want}")
        );
    }
    let twice = error("participant,object,style,drawn,Style,answer\n");
    assert!(twice.ends_with("column \"style\": the header row has this column twice (columns 3 and 5)"));
    assert!(error("").contains("no header row"), "{}", error(""));
}

#[test]
fn unanswered_trials_are_skipped_on_request_and_answers_compare_exactly() {
    let skip = [("unanswered", ParamValue::Choice("skip".into()))];
    let csv = "\u{feff}participant,object,style,drawn,answer\nP1,chair,ours,B,\nP1,chair,baseline,B,b\n\
               P2,chair,ours,B,B\nP2,chair,baseline,B,B\n,,,,\n";
    let Some(Value::Data(s)) = analyse(csv, &skip).unwrap().remove("stats") else {
        panic!()
    };
    assert_eq!(
        (s["trials"].as_u64(), s["unanswered"].as_u64()),
        (Some(3), Some(1))
    );
    // "b" is not "B"; P1 has no ours answer, so only P2 is paired
    let chair = &s["objects"][0];
    assert_eq!(
        (chair["ours"]["n"].as_u64(), chair["ours"]["k"].as_u64()),
        (Some(1), Some(1))
    );
    assert_eq!(
        (chair["baseline"]["n"].as_u64(), chair["baseline"]["k"].as_u64()),
        (Some(2), Some(1))
    );
    assert_eq!(
        (
            chair["paired"]["pairs"].as_u64(),
            chair["paired"]["both_correct"].as_u64()
        ),
        (Some(1), Some(1))
    );
    let only_blank = "participant,object,style,drawn,answer\nP1,chair,ours,B,\n";
    let err = analyse(only_blank, &skip).unwrap_err().message;
    assert_eq!(
        err,
        "\"study/answers.csv\": no answered trials (1 rows have an empty answer)"
    );
}

fn plots(csv: &str) -> (String, Vec<u8>) {
    let mut out = analyse(csv, &[]).unwrap();
    let Some(Value::Vector(svg)) = out.remove("plot") else {
        panic!()
    };
    let Some(Value::Document(png)) = out.remove("plot-png") else {
        panic!()
    };
    assert_eq!(png.extension, "png");
    (svg, png.bytes)
}

/// The attributes of every `<rect .../>` in the SVG, by name.
fn rects(svg: &str) -> Vec<HashMap<String, String>> {
    svg.split("<rect ")
        .skip(1)
        .map(|r| {
            let r = &r[..r.find("/>").unwrap()];
            r.split('"')
                .collect::<Vec<_>>()
                .chunks(2)
                .filter(|c| c.len() == 2)
                .map(|c| (c[0].trim().trim_end_matches('=').to_string(), c[1].to_string()))
                .collect()
        })
        .collect()
}

#[test]
fn the_svg_is_well_formed_with_one_bar_per_object_and_style() {
    let (svg, _) = plots(&design_csv());
    // every tag closes, in order, under one <svg> root
    let mut stack = Vec::new();
    let mut roots = 0;
    for tag in svg.split('<').skip(1) {
        let tag = &tag[..tag.find('>').expect("tag closes")];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(stack.pop(), Some(name.trim()), "mismatched </{name}>");
        } else if !tag.ends_with('/') {
            let name = tag.split_whitespace().next().unwrap();
            if stack.is_empty() {
                roots += 1;
            }
            stack.push(name);
        }
    }
    assert!(stack.is_empty() && roots == 1, "{stack:?}");
    assert!(svg.starts_with("<svg width=\"160mm\" height=\"96mm\" viewBox=\"0 0 800 480\""));
    assert!(svg.contains(">\ntable, &quot;square&quot;\n</text>"));
    // per style a bar for "all objects" and each of the 3 objects, and the legend swatch
    let rects = rects(&svg);
    let expected = [
        [16.0 / 24.0, 8.0 / 8.0, 6.0 / 8.0, 2.0 / 8.0],
        [9.0 / 24.0, 1.0 / 8.0, 3.0 / 8.0, 5.0 / 8.0],
    ];
    for s in 0..2 {
        let fill = format!(
            "#{:02X}{:02X}{:02X}",
            STYLE_COLORS[s].0, STYLE_COLORS[s].1, STYLE_COLORS[s].2
        );
        let mine: Vec<_> = rects
            .iter()
            .filter(|r| r["fill"].eq_ignore_ascii_case(&fill))
            .collect();
        assert_eq!(mine.len(), 1 + 4, "style {s}: {mine:?}");
        // bars left to right; heights in proportion to the rates (100% = the tallest axis span)
        let mut bars: Vec<(i32, f64)> = mine[1..]
            .iter()
            .map(|r| (r["x"].parse().unwrap(), r["height"].parse().unwrap()))
            .collect();
        bars.sort_by_key(|b| b.0);
        let rates = expected[s];
        let full = bars[0].1 / rates[0];
        for (bar, rate) in bars.iter().zip(rates) {
            assert!(
                (bar.1 - rate * full).abs() <= 1.5,
                "style {s}: {bars:?} vs {rates:?}"
            );
        }
    }
}

#[test]
fn the_plots_are_the_same_bytes_every_run_and_the_png_has_text() {
    let (svg, png) = plots(&design_csv());
    let (svg2, png2) = plots(&design_csv());
    assert_eq!(svg, svg2);
    assert_eq!(png, png2);
    let mut dec = png::Decoder::new(std::io::Cursor::new(&png)).read_info().unwrap();
    let mut buf = vec![0; dec.output_buffer_size().unwrap()];
    let info = dec.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (2 * WIDTH, 2 * HEIGHT));
    // the legend's text: dark, antialiased pixels along the top
    let row = |y: usize| &buf[y * 2 * WIDTH as usize * 3..(y + 1) * 2 * WIDTH as usize * 3];
    let dark = (20..68).flat_map(|y| row(y).chunks(3).map(|p| p[0]).collect::<Vec<_>>());
    let levels: std::collections::BTreeSet<u8> = dark.collect();
    assert!(levels.iter().any(|&v| v < 60) && levels.len() > 10, "{levels:?}");
}

#[test]
fn declared_defaults() {
    assert!(KIND.param("answers").unwrap().default_value().is_none());
    let unanswered = KIND.param("unanswered").unwrap().default_value();
    assert_eq!(unanswered, Some(ParamValue::Choice("error".into())));
}

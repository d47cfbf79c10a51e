//! `study-analysis`: the success rates of the tactile matching study (thesis 4.4, User Study 3)
//! and its bar chart, figure 4.16.
//!
//! A participant feels a tactile sheet of an object, drawn in one of two styles (`ours`, the
//! multi-projection style, or `baseline`, the BANA guidelines), and picks which of three
//! printed variations on the table the sheet shows. The facilitator's answer sheet is a CSV
//! file (RFC 4180: quoted fields, doubled quotes, commas and line breaks inside quotes) with a
//! header row; columns are found by name (trimmed, any letter case), others are ignored:
//! `participant`, `object`, `style`, `drawn` (the variation the sheet shows) and `answer` (the
//! one the participant chose). A trial is correct when `answer == drawn`, both trimmed,
//! compared case-sensitively. Rows whose fields are all empty (as spreadsheets leave at the
//! end) are skipped; every other problem is an error naming the file, the line and the column.
//!
//! `stats` gives, per object in order of first appearance and per style, the trials `n`, the
//! successes `k`, the rate `k / n` and its 95% Wilson score interval (z = 1.959963984540054),
//! the same pooled over all objects, and the paired comparison of the styles over the
//! (participant, object) pairs answered in both: `b` (ours correct, baseline wrong), `c` (the
//! reverse), the concordant `both_correct` and `both_wrong`, and the exact two-sided McNemar
//! p, `min(1, 2 P(X <= min(b, c)))` for X ~ Bin(b + c, 1/2), 1 when b + c = 0. The thesis
//! itself fitted a mixed model over its 20 participants; these are the model-free summaries
//! beside it. `plot` and `plot-png` draw figure 4.16: a group of two bars (ours, baseline)
//! for all objects together and one per object, with the Wilson intervals as error bars. The
//! text is laid out (and in the PNG drawn) with DejaVu Sans embedded in the binary, so both
//! files are the same bytes on every machine.

use std::collections::{BTreeMap, HashMap};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};

use crate::api::*;

pub const KIND: NodeKind = NodeKind {
    name: "study-analysis",
    version: 1,
    doc: "success rates of the tactile matching study per object and style, Wilson intervals, exact McNemar tests and the bar chart of figure 4.16",
    inputs: &[],
    outputs: &[
        PortSpec::new(
            "stats",
            PortType::Data,
            "per object and pooled: trials, successes, rate and 95% Wilson interval per style; paired counts and exact McNemar p",
        ),
        PortSpec::new(
            "plot",
            PortType::Vector,
            "figure 4.16 as SVG: success rate per object and style with Wilson error bars",
        ),
        PortSpec::new("plot-png", PortType::Document, "the same chart as a PNG"),
    ],
    params: &[
        ParamSpec {
            name: "answers",
            ty: ParamType::File,
            default: Default::Required,
            unit: "",
            doc: "the facilitator's answer sheet, CSV with a header row naming participant, object, style (ours or baseline), drawn and answer",
        },
        ParamSpec {
            name: "unanswered",
            ty: ParamType::Choice(&["error", "skip"]),
            default: Default::Choice("error"),
            unit: "",
            doc: "a row with an empty answer: \"error\" stops with its line, \"skip\" leaves the trial out (and counts it as unanswered)",
        },
    ],
    run,
};

/// The two illustration styles, in the order of every per-style array here.
const STYLES: [&str; 2] = ["ours", "baseline"];
/// The columns the answer sheet must have, in the order of [`Sheet`]'s column indices.
const COLUMNS: [&str; 5] = ["participant", "object", "style", "drawn", "answer"];
/// The normal quantile of a 95% two-sided interval.
pub const Z: f64 = 1.959963984540054;

fn run(_inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let file = params.file("answers")?;
    let skip = match params.choice("unanswered")? {
        "error" => false,
        "skip" => true,
        other => {
            return Err(NodeError::new(format!(
                "parameter \"unanswered\" is {other:?}, not \"error\" or \"skip\""
            )))
        }
    };
    let sheet = read_sheet(&file.path, &file.bytes, skip)?;
    let study = Study::of(&sheet);
    let groups = study.groups(&sheet);
    let svg = render_svg(&groups)?;
    let png = render_png(&svg)?;
    Ok(Outputs::from([
        ("stats", Value::Data(study.json(&sheet))),
        ("plot", Value::Vector(svg)),
        (
            "plot-png",
            Value::Document(Document {
                extension: "png".into(),
                bytes: png,
            }),
        ),
    ]))
}

// ---------------------------------------------------------------------------------------
// the answer sheet

/// One answered trial.
#[derive(Clone, Debug, PartialEq)]
struct Trial {
    participant: String,
    /// Index into [`Sheet::objects`].
    object: usize,
    /// Index into [`STYLES`].
    style: usize,
    correct: bool,
}

/// The answered trials of a sheet, its objects in order of first appearance, and how many
/// rows were left out for an empty answer.
#[derive(Clone, Debug, PartialEq)]
struct Sheet {
    objects: Vec<String>,
    trials: Vec<Trial>,
    unanswered: usize,
}

/// An error at a line (and column) of the sheet.
fn at(path: &str, line: u64, column: Option<&str>, what: impl std::fmt::Display) -> NodeError {
    match column {
        Some(c) => NodeError::new(format!("{path:?} line {line}, column {c:?}: {what}")),
        None => NodeError::new(format!("{path:?} line {line}: {what}")),
    }
}

fn csv_error(path: &str, e: &csv::Error) -> NodeError {
    let line = |pos: &Option<csv::Position>| pos.as_ref().map_or(0, csv::Position::line);
    let (pos, what) = match e.kind() {
        csv::ErrorKind::Utf8 { pos, err } => {
            (pos, format!("field {} is not valid UTF-8 text", err.field() + 1))
        }
        csv::ErrorKind::UnequalLengths {
            pos,
            expected_len: want,
            len,
        } => (
            pos,
            format!("the row has {len} fields where the header row has {want}"),
        ),
        _ => return NodeError::new(format!("{path:?}: cannot read the CSV ({e})")),
    };
    at(path, line(pos), None, what)
}

/// Parses the answer sheet. The `csv` crate (BurntSushi's, the Rust ecosystem's standard
/// reader) does the RFC 4180 quoting, including line breaks inside quotes, and tells each
/// record's starting line, so the errors here point at the line a spreadsheet shows.
fn read_sheet(path: &str, bytes: &[u8], skip_unanswered: bool) -> Result<Sheet, NodeError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(false)
        .from_reader(bytes);
    let header = reader.headers().map_err(|e| csv_error(path, &e))?.clone();
    if header.iter().all(|h| h.trim().is_empty()) {
        return Err(NodeError::new(format!(
            "{path:?}: no header row; the first line names the columns {}",
            COLUMNS.join(", ")
        )));
    }
    let header_line = header.position().map_or(1, csv::Position::line);
    let mut index = [usize::MAX; COLUMNS.len()];
    for (i, name) in header.iter().enumerate() {
        let name = name.trim();
        if let Some(c) = COLUMNS.iter().position(|n| n.eq_ignore_ascii_case(name)) {
            if index[c] != usize::MAX {
                let what = format!(
                    "the header row has this column twice (columns {} and {})",
                    index[c] + 1,
                    i + 1
                );
                return Err(at(path, header_line, Some(COLUMNS[c]), what));
            }
            index[c] = i;
        }
    }
    if let Some(c) = index.iter().position(|&i| i == usize::MAX) {
        let names: Vec<String> = header.iter().map(|h| format!("{:?}", h.trim())).collect();
        let what = format!("the header row has no such column (it has {})", names.join(", "));
        return Err(at(path, header_line, Some(COLUMNS[c]), what));
    }

    let mut sheet = Sheet {
        objects: Vec::new(),
        trials: Vec::new(),
        unanswered: 0,
    };
    let mut object_index: HashMap<String, usize> = HashMap::new();
    let mut first_line: HashMap<(String, usize, usize), u64> = HashMap::new();
    let mut record = csv::StringRecord::new();
    while reader.read_record(&mut record).map_err(|e| csv_error(path, &e))? {
        if record.iter().all(|f| f.trim().is_empty()) {
            continue;
        }
        let line = record.position().map_or(0, csv::Position::line);
        let field = |c: usize| -> Result<&str, NodeError> {
            let v = record.get(index[c]).unwrap_or("").trim();
            match v.is_empty() && COLUMNS[c] != "answer" {
                true => Err(at(path, line, Some(COLUMNS[c]), "the field is empty")),
                false => Ok(v),
            }
        };
        let participant = field(0)?.to_string();
        let object_name = field(1)?;
        let style_name = field(2)?;
        let Some(style) = STYLES.iter().position(|&s| s == style_name) else {
            let what = format!("unknown style {style_name:?} (a style is \"ours\" or \"baseline\")");
            return Err(at(path, line, Some("style"), what));
        };
        let drawn = field(3)?;
        let answer = field(4)?;
        let object = match object_index.get(object_name) {
            Some(&o) => o,
            None => {
                sheet.objects.push(object_name.to_string());
                object_index.insert(object_name.to_string(), sheet.objects.len() - 1);
                sheet.objects.len() - 1
            }
        };
        if let Some(first) = first_line.insert((participant.clone(), object, style), line) {
            let what = format!(
                "a second trial of participant {participant:?} with object {object_name:?} in style \
                 {style_name:?} (the first is on line {first})"
            );
            return Err(at(path, line, None, what));
        }
        if answer.is_empty() {
            if skip_unanswered {
                sheet.unanswered += 1;
                continue;
            }
            let what = "the answer is empty (set unanswered = \"skip\" to leave such trials out)";
            return Err(at(path, line, Some("answer"), what));
        }
        let correct = answer == drawn;
        sheet.trials.push(Trial {
            participant,
            object,
            style,
            correct,
        });
    }
    if sheet.trials.is_empty() {
        return Err(NodeError::new(match sheet.unanswered {
            0 => format!("{path:?}: no trials, only the header row"),
            n => format!("{path:?}: no answered trials ({n} rows have an empty answer)"),
        }));
    }
    Ok(sheet)
}

// ---------------------------------------------------------------------------------------
// statistics

/// Trials and successes of one style (of one object, or pooled).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Tally {
    n: u64,
    k: u64,
}

impl Tally {
    fn add(&mut self, correct: bool) {
        self.n += 1;
        self.k += u64::from(correct);
    }
    fn rate(self) -> Option<f64> {
        (self.n > 0).then(|| self.k as f64 / self.n as f64)
    }
    fn json(self) -> serde_json::Value {
        serde_json::json!({
            "n": self.n,
            "k": self.k,
            "rate": self.rate(),
            "wilson": wilson(self.k, self.n),
        })
    }
}

/// The 95% Wilson score interval of `k` successes in `n` trials, `None` without trials:
/// `(p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n)`, exactly 0 (1) at its end when
/// `k = 0` (`k = n`).
pub fn wilson(k: u64, n: u64) -> Option<[f64; 2]> {
    if n == 0 {
        return None;
    }
    let (nf, p) = (n as f64, k as f64 / n as f64);
    let z2 = Z * Z;
    let denominator = 1.0 + z2 / nf;
    let centre = (p + z2 / (2.0 * nf)) / denominator;
    let half = Z / denominator * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    let lo = if k == 0 { 0.0 } else { (centre - half).max(0.0) };
    let hi = if k >= n { 1.0 } else { (centre + half).min(1.0) };
    Some([lo, hi])
}

/// The paired outcomes of the two styles over (participant, object) pairs with both.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct Paired {
    /// Ours correct, baseline wrong.
    b: u64,
    /// Baseline correct, ours wrong.
    c: u64,
    both_correct: u64,
    both_wrong: u64,
}

impl Paired {
    fn add(&mut self, ours: bool, baseline: bool) {
        match (ours, baseline) {
            (true, false) => self.b += 1,
            (false, true) => self.c += 1,
            (true, true) => self.both_correct += 1,
            (false, false) => self.both_wrong += 1,
        }
    }
    fn json(self) -> serde_json::Value {
        serde_json::json!({
            "pairs": self.b + self.c + self.both_correct + self.both_wrong,
            "b": self.b,
            "c": self.c,
            "both_correct": self.both_correct,
            "both_wrong": self.both_wrong,
            "p": mcnemar_exact(self.b, self.c),
        })
    }
}

/// The exact two-sided McNemar p of `b` against `c` discordant pairs: `min(1, 2 P(X <= min(b,
/// c)))` for X ~ Bin(b + c, 1/2), and 1 when `b + c = 0`. Up to 127 discordant pairs the
/// binomial coefficients are summed exactly in integers; beyond, in log space around the
/// largest term of the tail, so nothing overflows or underflows before the last step.
pub fn mcnemar_exact(b: u64, c: u64) -> f64 {
    let (m, k) = (b + c, b.min(c));
    if m == 0 || 2 * k >= m {
        return 1.0;
    }
    let tail = if m <= 127 {
        binomial_tail_exact(m, k)
    } else {
        binomial_tail_log(m, k)
    };
    (2.0 * tail).min(1.0)
}

/// `P(X <= k)` for X ~ Bin(m, 1/2), `m <= 127`: the row of Pascal's triangle in u128 (every
/// entry and the sum are below 2^127), divided by 2^m once at the end.
fn binomial_tail_exact(m: u64, k: u64) -> f64 {
    debug_assert!(m <= 127 && k <= m);
    let mut row = vec![0u128; m as usize + 1];
    row[0] = 1;
    for i in 1..=m as usize {
        for j in (1..=i).rev() {
            row[j] += row[j - 1];
        }
    }
    let sum: u128 = row[..=k as usize].iter().sum();
    sum as f64 * 0.5f64.powi(m as i32)
}

/// `P(X <= k)` for X ~ Bin(m, 1/2), `k < m / 2`: the largest term `C(m, k) / 2^m` in log
/// space times the sum of the terms relative to it (`C(m, i - 1) / C(m, i) = i / (m - i + 1)`,
/// each below one, so the sum is at most `m` and exact to rounding).
fn binomial_tail_log(m: u64, k: u64) -> f64 {
    let ln_choose: f64 = (0..k)
        .map(|i| ((m - i) as f64).ln() - ((i + 1) as f64).ln())
        .sum();
    let (mut term, mut sum) = (1.0f64, 1.0f64);
    for i in (1..=k).rev() {
        term *= i as f64 / (m - i + 1) as f64;
        sum += term;
    }
    (ln_choose - m as f64 * std::f64::consts::LN_2).exp() * sum
}

/// The tallies of a sheet.
struct Study {
    per_object: Vec<[Tally; 2]>,
    pooled: [Tally; 2],
    paired: Vec<Paired>,
    paired_pooled: Paired,
}

impl Study {
    fn of(sheet: &Sheet) -> Study {
        let mut per_object = vec![[Tally::default(); 2]; sheet.objects.len()];
        let mut pooled = [Tally::default(); 2];
        let mut pairs: BTreeMap<(&str, usize), [Option<bool>; 2]> = BTreeMap::new();
        for t in &sheet.trials {
            per_object[t.object][t.style].add(t.correct);
            pooled[t.style].add(t.correct);
            pairs.entry((&t.participant, t.object)).or_default()[t.style] = Some(t.correct);
        }
        let mut paired = vec![Paired::default(); sheet.objects.len()];
        let mut paired_pooled = Paired::default();
        for (&(_, object), both) in &pairs {
            if let [Some(ours), Some(baseline)] = *both {
                paired[object].add(ours, baseline);
                paired_pooled.add(ours, baseline);
            }
        }
        Study {
            per_object,
            pooled,
            paired,
            paired_pooled,
        }
    }

    fn json(&self, sheet: &Sheet) -> serde_json::Value {
        let styles = |t: &[Tally; 2], p: Paired| {
            serde_json::json!({
                STYLES[0]: t[0].json(),
                STYLES[1]: t[1].json(),
                "paired": p.json(),
            })
        };
        let objects: Vec<serde_json::Value> = sheet
            .objects
            .iter()
            .zip(self.per_object.iter().zip(&self.paired))
            .map(|(name, (t, &p))| {
                let mut v = styles(t, p);
                v["object"] = name.as_str().into();
                v
            })
            .collect();
        serde_json::json!({
            "styles": STYLES,
            "z": Z,
            "trials": sheet.trials.len(),
            "unanswered": sheet.unanswered,
            "objects": objects,
            "pooled": styles(&self.pooled, self.paired_pooled),
        })
    }

    /// The chart's groups: all objects together, then each object in order.
    fn groups(&self, sheet: &Sheet) -> Vec<Group> {
        let group = |name: &str, t: &[Tally; 2]| Group {
            name: name.to_string(),
            bars: t.map(|t| t.rate().zip(wilson(t.k, t.n))),
            n: t.map(|t| t.n),
        };
        std::iter::once(group("all objects", &self.pooled))
            .chain(
                sheet
                    .objects
                    .iter()
                    .zip(&self.per_object)
                    .map(|(o, t)| group(o, t)),
            )
            .collect()
    }
}

// ---------------------------------------------------------------------------------------
// the chart

/// One group of bars: per style the rate and its interval (`None` without trials).
struct Group {
    name: String,
    bars: [Option<(f64, [f64; 2])>; 2],
    n: [u64; 2],
}

const WIDTH: u32 = 800;
const HEIGHT: u32 = 480;
/// The SVG's size on paper: 0.2 mm a pixel, a figure 160 mm wide.
const MM_PER_PX: f64 = 0.2;
/// The PNG's pixels per SVG pixel: 1600 x 960 px, 254 dpi at the SVG's paper size.
const PNG_SCALE: u32 = 2;
/// The family the embedded font is registered as; the SVG names it for its viewer.
const FONT: &str = "sans-serif";
const STYLE_COLORS: [RGBColor; 2] = [RGBColor(0x1f, 0x5f, 0xa8), RGBColor(0xe0, 0x8e, 0x1b)];
const LEGEND: [&str; 2] = ["ours (multi-projection)", "baseline (BANA guidelines)"];

/// Registers DejaVu Sans (from the `dejavu` crate, compiled into the binary) as plotters'
/// `sans-serif`, once per process; false if the font would not load.
fn font_ready() -> bool {
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok())
}

fn draw_error(e: impl std::fmt::Display) -> NodeError {
    NodeError::new(format!("cannot draw the chart: {e}"))
}

/// Figure 4.16 on a drawing area of [`WIDTH`] x [`HEIGHT`] px: the legend along the top, the
/// success rate 0-100% up, per group two bars with the Wilson interval as an error bar, and
/// under each group its name and trial counts (`n = ours / baseline` when they differ).
fn draw_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    groups: &[Group],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let label = TextStyle::from((FONT, 15).into_font()).color(&BLACK);
    let small = TextStyle::from((FONT, 13).into_font()).color(&RGBColor(0x50, 0x50, 0x50));

    // the legend, centred along the top
    let swatch = 14;
    let widths: Vec<i32> = LEGEND
        .iter()
        .map(|t| root.estimate_text_size(t, &label).map(|(w, _)| w as i32))
        .collect::<Result<_, _>>()?;
    let total: i32 = widths.iter().map(|w| swatch + 6 + w).sum::<i32>() + 28;
    let mut x = (WIDTH as i32 - total) / 2;
    for s in 0..2 {
        root.draw(&Rectangle::new(
            [(x, 14), (x + swatch, 14 + swatch)],
            STYLE_COLORS[s].filled(),
        ))?;
        let text = label.pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(LEGEND[s], (x + swatch + 6, 14 + swatch / 2), text))?;
        x += swatch + 6 + widths[s] + 28;
    }

    let n = groups.len() as f64;
    let mut chart = ChartBuilder::on(root)
        .margin(16)
        .margin_top(44)
        .x_label_area_size(64)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..n, 0.0..100.0)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .y_labels(6)
        .y_label_formatter(&|v| format!("{v:.0}%"))
        .y_desc("success rate")
        .x_desc("object")
        .label_style(label.clone())
        .axis_desc_style(label.clone())
        .light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(0xd8, 0xd8, 0xd8))
        .draw()?;

    // bars at 0.18-0.48 and 0.52-0.82 of each group's width
    for (i, g) in groups.iter().enumerate() {
        for (s, bar) in g.bars.iter().enumerate() {
            let Some((rate, [lo, hi])) = *bar else { continue };
            let x0 = i as f64 + 0.18 + 0.34 * s as f64;
            let (x1, xm) = (x0 + 0.30, x0 + 0.15);
            let area = chart.plotting_area();
            area.draw(&Rectangle::new(
                [(x0, 0.0), (x1, rate * 100.0)],
                STYLE_COLORS[s].filled(),
            ))?;
            let whisker = BLACK.stroke_width(1);
            let cap = |y: f64| PathElement::new([(xm - 0.06, y), (xm + 0.06, y)], whisker);
            area.draw(&PathElement::new([(xm, lo * 100.0), (xm, hi * 100.0)], whisker))?;
            area.draw(&cap(lo * 100.0))?;
            area.draw(&cap(hi * 100.0))?;
        }
        let (cx, y) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
        let top = label.pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(g.name.as_str(), (cx, y + 8), top))?;
        let counts = if g.n[0] == g.n[1] {
            format!("n = {}", g.n[0])
        } else {
            format!("n = {} / {}", g.n[0], g.n[1])
        };
        let top = small.pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(counts, (cx, y + 27), top))?;
    }
    root.present()
}

fn render_svg(groups: &[Group]) -> Result<String, NodeError> {
    if !font_ready() {
        return Err(draw_error("the embedded font did not load"));
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        draw_chart(&root, groups).map_err(draw_error)?;
    }
    // the size on paper in millimetres, as every vector output; the pixels stay user units
    let px = format!("<svg width=\"{WIDTH}\" height=\"{HEIGHT}\"");
    let mm = format!(
        "<svg width=\"{}mm\" height=\"{}mm\"",
        f64::from(WIDTH) * MM_PER_PX,
        f64::from(HEIGHT) * MM_PER_PX
    );
    Ok(svg.replacen(&px, &mm, 1))
}

/// The PNG of the chart: the SVG rasterised by resvg at [`PNG_SCALE`] times its pixel size,
/// with DejaVu Sans as the only font it knows (standing in for `sans-serif`), so the text is
/// shaped and drawn the same on every machine whatever fonts it has installed.
fn render_png(svg: &str) -> Result<Vec<u8>, NodeError> {
    use resvg::{tiny_skia, usvg};
    let mut options = usvg::Options::default();
    let fonts = options.fontdb_mut();
    fonts.load_font_data(dejavu::sans::regular().to_vec());
    fonts.set_sans_serif_family("DejaVu Sans");
    options.font_family = "DejaVu Sans".into();
    let tree = usvg::Tree::from_str(svg, &options).map_err(draw_error)?;
    let (w, h) = (WIDTH * PNG_SCALE, HEIGHT * PNG_SCALE);
    let mut pixmap = tiny_skia::Pixmap::new(w, h).ok_or_else(|| draw_error("no pixels"))?;
    pixmap.fill(tiny_skia::Color::WHITE);
    let scale = w as f32 / tree.size().width();
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    // opaque everywhere (a white ground), so the premultiplied RGBA is plain RGB and alpha
    let rgb: Vec<u8> = pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(draw_error)?;
        writer.write_image_data(&rgb).map_err(draw_error)?;
        writer.finish().map_err(draw_error)?;
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests;

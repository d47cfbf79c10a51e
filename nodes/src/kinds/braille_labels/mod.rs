//! `braille-labels`: the braille title and key of a tactile sheet (BANA *Guidelines and
//! Standards for Tactile Graphics*, 2010): the title in Unified English Braille at the top,
//! and, where the sheet has textures, a key of one swatch per distinct texture with its label
//! in braille, placed inside the margins where the drawing leaves room, `gap` (3 mm) clear of
//! the drawing and of each other.
//!
//! **Braille.** Text is translated in process ([`crate::braille`], grade 2 by default,
//! capitals omitted as BANA does on tactile graphics) and written at BANA's standard
//! dimensions: dots `dot_diameter` (1.5 mm) across, `dot_spacing` (2.5 mm) apart in a cell,
//! cells `cell_spacing` (6.2 mm) and lines `line_spacing` (10 mm) apart, centre to centre.
//! Each dot is a filled disc on the sheet's pixel grid, its centre on the pixel centre
//! nearest its exact place, so every dot has the same shape and every distance is within a
//! pixel of the standard. A title wider than the margins is wrapped at spaces.
//!
//! **Key.** Texture layers (`meta.role = "texture"`) are grouped by `meta.texture` when they
//! carry it (the baseline's five named textures, shared by several parts) and by
//! `meta.part` otherwise (composite: each part's own section texture). Each group gets a
//! `swatch` x `swatch` square cut from its texture where the texture is densest (so the swatch
//! is the texture as drawn, at its own spacing and width), opened by a disc of just under
//! `min_line` (what is not more than half of `min_line` from the background somewhere goes) so
//! no sliver the cut leaves is raised, and a label: the part's name (`_`,
//! `-` and `.` read as spaces), or the words all its parts' names begin with ("leg" for
//! leg-1 ... leg-4), or the names joined with commas. With `key_names = "short"` (the
//! default) the labels then lose the words every one of them begins with (a file's prefix:
//! "tea set 01 teapot 01" and "tea set 01 cup small 02" are "teapot" and "cup small") and
//! their numbers, where every label keeps a word (not a number) and no two become alike,
//! since braille is long to read (a cell is 6.2 mm) and the prefix tells a reader nothing;
//! `full` keeps the names whole. The label stands `gap` to the right of its swatch, centred
//! on it.
//!
//! **Placement.** Inside the margins (the paper's `title_space` and `key_space`, which
//! `layout` and `baseline` leave free, are where they usually land), no element within
//! `gap` (plus a pixel: `gap` of paper from pixel edge to pixel edge, as tactile-check
//! measures) of the drawing or of another element. The title goes as high as it fits,
//! centred if it can be; the key as one block of rows as low as it fits, left-aligned, each
//! row as many entries as fit the width (entries two gaps apart); a block that fits nowhere
//! is tried at half and a third of the width, then entry by entry. What cannot be placed is
//! left out with a warning in `labels` (`fits` false), or fails the node with
//! `on_overflow = "error"`.
//!
//! **Outputs.** `sheet`: the input sheet with the braille and swatches raised; `layers`: the
//! input layers and, per element, one layer (meta `part` "title" or "key: <label>", `role`
//! "braille" with `text` and `braille` in Unicode, or "key" with the `parts` it stands for),
//! so tactile-check and laser-export take each label as one element and never measure the
//! dots of one label against each other; `picture`; `labels`, what was placed where in mm.

use std::collections::BTreeMap;

use ndarray::Array2;
use serde_json::{json, Value as Json};

use crate::api::*;
use crate::braille::{self, Capitals, Grade};
use crate::sheet::{self, mask_image, r6, Canvas, Paper, Window};

pub const KIND: NodeKind = NodeKind {
    name: "braille-labels",
    version: 1,
    doc: "the braille title and texture key of a tactile sheet (UEB grade 1 or 2, BANA cell dimensions), placed inside the margins 3 mm clear of the drawing",
    inputs: &[
        PortSpec::new("sheet", PortType::Mask, "the tactile sheet (composite or baseline), true = raised"),
        PortSpec::new(
            "layers",
            PortType::Layers,
            "its layers (meta part and role; role texture for the textures the key shows)",
        ),
        PortSpec::new(
            "paper",
            PortType::Data,
            "the sheet's paper: the layout (for composite) or the baseline's legend, anything with a \"paper\" object",
        ),
    ],
    outputs: &[
        PortSpec::new("sheet", PortType::Mask, "the sheet with the title and key raised"),
        PortSpec::new(
            "layers",
            PortType::Layers,
            "the input layers, then the title (role braille) and per key entry its swatch (role key) and label (role braille)",
        ),
        PortSpec::new("picture", PortType::Image, "the sheet, black on white"),
        PortSpec::new(
            "labels",
            PortType::Data,
            "the title and key: print text, braille (Unicode), where each element is in mm, warnings",
        ),
    ],
    params: &[
        ParamSpec {
            name: "title",
            ty: ParamType::Names,
            default: Default::Required,
            unit: "",
            doc: "the sheet's title in print (the object's name); a list is one line each, long lines wrap at spaces",
        },
        ParamSpec {
            name: "grade",
            ty: ParamType::Int { min: 1, max: 2 },
            default: Default::Int(2),
            unit: "",
            doc: "Unified English Braille grade: 2 contracted, 1 uncontracted",
        },
        ParamSpec {
            name: "capitals",
            ty: ParamType::Choice(&["omit", "mark"]),
            default: Default::Choice("omit"),
            unit: "",
            doc: "omit: no capital indicators (BANA's convention for tactile graphics labels); mark: UEB capital indicators",
        },
        ParamSpec {
            name: "key",
            ty: ParamType::Choice(&["textures", "none"]),
            default: Default::Choice("textures"),
            unit: "",
            doc: "textures: a key entry per distinct texture when the sheet has textures; none: the title only",
        },
        ParamSpec {
            name: "key_names",
            ty: ParamType::Choice(&["short", "full"]),
            default: Default::Choice("short"),
            unit: "",
            doc: "short: the key's labels without the words every label begins with and without the numbers that tell no two entries apart; full: the part names as they are",
        },
        ParamSpec {
            name: "dot_diameter",
            ty: ParamType::Length { min: 0.1, max: 10.0 },
            default: Default::Length(Length::mm(1.5)),
            unit: "mm",
            doc: "diameter of a braille dot at its base (BANA: about 1.5 mm)",
        },
        ParamSpec {
            name: "dot_spacing",
            ty: ParamType::Length { min: 0.1, max: 20.0 },
            default: Default::Length(Length::mm(2.5)),
            unit: "mm",
            doc: "dot centre to dot centre within a cell (BANA: 2.5 mm)",
        },
        ParamSpec {
            name: "cell_spacing",
            ty: ParamType::Length { min: 0.1, max: 50.0 },
            default: Default::Length(Length::mm(6.2)),
            unit: "mm",
            doc: "cell to cell along a line, corresponding dots (BANA: 6.2 mm)",
        },
        ParamSpec {
            name: "line_spacing",
            ty: ParamType::Length { min: 0.1, max: 100.0 },
            default: Default::Length(Length::mm(10.0)),
            unit: "mm",
            doc: "line to line, corresponding dots (BANA: 10 mm)",
        },
        ParamSpec {
            name: "swatch",
            ty: ParamType::Length { min: 1.0, max: 100.0 },
            default: Default::Length(Length::mm(10.0)),
            unit: "mm",
            doc: "side of each key swatch (four lines of a 2.5 mm texture)",
        },
        ParamSpec {
            name: "gap",
            ty: ParamType::Length { min: 0.0, max: 30.0 },
            default: Default::Length(Length::mm(3.0)),
            unit: "mm",
            doc: "blank kept between the title, each swatch and label, and the drawing (BANA: 3 mm)",
        },
        ParamSpec {
            name: "min_line",
            ty: ParamType::Length { min: 0.0, max: 10.0 },
            default: Default::Length(Length::mm(0.5)),
            unit: "mm",
            doc: "slivers a swatch's cut leaves narrower than this are removed (the thinnest line the sheet draws)",
        },
        ParamSpec {
            name: "on_overflow",
            ty: ParamType::Choice(&["warn", "error"]),
            default: Default::Choice("warn"),
            unit: "",
            doc: "what doesn't fit inside the margins: left out with a warning in labels, or an error",
        },
    ],
    run,
};

/// Braille cell geometry in pixels.
#[derive(Clone, Copy, Debug)]
pub struct CellGeometry {
    pub dot_radius: f64,
    pub dot_spacing: f64,
    pub cell_spacing: f64,
    pub line_spacing: f64,
}

/// A block of braille lines: the pixels of its dots relative to its top-left corner.
#[derive(Clone, Debug)]
struct Braille {
    /// Dot centres as pixel indices (column, row) from the block's top-left pixel.
    dots: Vec<(i64, i64)>,
    /// The block's size in pixels (every dot's disc inside).
    width: i64,
    height: i64,
    /// Integer disc radius offsets: the pixels (dc, dr) a dot covers around its centre pixel.
    disc: Vec<(i64, i64)>,
}

impl CellGeometry {
    /// The pixels a dot covers around its centre pixel: those whose centres lie within the
    /// dot's radius of the centre pixel's centre.
    fn disc(&self) -> Vec<(i64, i64)> {
        let r = self.dot_radius;
        let k = r.floor() as i64;
        let mut d = Vec::new();
        for dr in -k..=k {
            for dc in -k..=k {
                if ((dc * dc + dr * dr) as f64) <= r * r + 1e-9 {
                    d.push((dc, dr));
                }
            }
        }
        d
    }

    /// Lines of cells as a block of dots.
    fn block(&self, lines: &[Vec<u8>]) -> Braille {
        let k = self.dot_radius.floor() as i64;
        let mut dots = Vec::new();
        let mut cols = 0usize;
        for (l, cells) in lines.iter().enumerate() {
            cols = cols.max(cells.len());
            for (c, &cell) in cells.iter().enumerate() {
                for dot in 0..6 {
                    if cell & (1 << dot) == 0 {
                        continue;
                    }
                    let (j, r) = ((dot / 3) as f64, (dot % 3) as f64);
                    let x = c as f64 * self.cell_spacing + j * self.dot_spacing;
                    let y = l as f64 * self.line_spacing + r * self.dot_spacing;
                    dots.push((k + x.round() as i64, k + y.round() as i64));
                }
            }
        }
        let span = |n: usize, pitch: f64, last: f64| {
            if n == 0 {
                0
            } else {
                2 * k + 1 + ((n - 1) as f64 * pitch + last).round() as i64
            }
        };
        Braille {
            dots,
            width: span(cols, self.cell_spacing, self.dot_spacing),
            height: span(lines.len(), self.line_spacing, 2.0 * self.dot_spacing),
            disc: self.disc(),
        }
    }

    /// The width in pixels of `n` cells on a line.
    fn line_width(&self, n: usize) -> f64 {
        let k = self.dot_radius.floor();
        if n == 0 {
            0.0
        } else {
            2.0 * k + 1.0 + (n - 1) as f64 * self.cell_spacing + self.dot_spacing
        }
    }
}

/// Cells split into lines of at most `max` cells at blank cells (a word longer than a line
/// gets a line of its own).
fn wrap(cells: &[u8], max: usize) -> Vec<Vec<u8>> {
    let mut lines: Vec<Vec<u8>> = Vec::new();
    let mut line: Vec<u8> = Vec::new();
    for word in cells.split(|&c| c == 0).filter(|w| !w.is_empty()) {
        if !line.is_empty() && line.len() + 1 + word.len() > max {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(0);
        }
        line.extend_from_slice(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// A rectangle of pixels `[c0, c1) x [r0, r1)`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rect {
    c0: i64,
    r0: i64,
    c1: i64,
    r1: i64,
}

impl Rect {
    fn at(c: i64, r: i64, w: i64, h: i64) -> Rect {
        Rect {
            c0: c,
            r0: r,
            c1: c + w,
            r1: r + h,
        }
    }
    /// The distance between the nearest pixel centres of two rectangles.
    fn distance(&self, o: &Rect) -> f64 {
        let dx = (o.c0 - (self.c1 - 1)).max(self.c0 - (o.c1 - 1)).max(0) as f64;
        let dy = (o.r0 - (self.r1 - 1)).max(self.r0 - (o.r1 - 1)).max(0) as f64;
        (dx * dx + dy * dy).sqrt()
    }
    fn mm(&self, s: f64) -> Json {
        json!([
            r6(self.c0 as f64 / s),
            r6(self.r0 as f64 / s),
            r6(self.c1 as f64 / s),
            r6(self.r1 as f64 / s)
        ])
    }
}

/// Free space on the sheet: a summed-area table of the blocked pixels (outside the margins
/// or within the clearance of the drawing) and the rectangles placed so far.
struct Room {
    sat: Array2<u32>,
    placed: Vec<Rect>,
    clearance: f64,
    bounds: Rect,
}

impl Room {
    fn free(&self, r: &Rect) -> bool {
        let b = &self.bounds;
        if r.c0 < b.c0 || r.r0 < b.r0 || r.c1 > b.c1 || r.r1 > b.r1 || r.c1 <= r.c0 || r.r1 <= r.r0 {
            return false;
        }
        let (c0, r0, c1, r1) = (r.c0 as usize, r.r0 as usize, r.c1 as usize, r.r1 as usize);
        let sum = self.sat[[r1, c1]] + self.sat[[r0, c0]] - self.sat[[r0, c1]] - self.sat[[r1, c0]];
        sum == 0 && self.placed.iter().all(|p| p.distance(r) > self.clearance)
    }

    /// The first offset, rows in `rows` order and columns in `cols` order, where every
    /// rectangle of `shape` (relative to the offset) is free.
    fn find(&self, shape: &[Rect], rows: &[i64], cols: &[i64]) -> Option<(i64, i64)> {
        for &r in rows {
            for &c in cols {
                if shape
                    .iter()
                    .all(|q| self.free(&Rect::at(q.c0 + c, q.r0 + r, q.c1 - q.c0, q.r1 - q.r0)))
                {
                    return Some((c, r));
                }
            }
        }
        None
    }
}

/// `name` as label text: `_ - .` read as spaces, a number run into a word set apart,
/// characters braille has no sign for dropped.
fn label_text(name: &str) -> String {
    let mut spaced = String::new();
    let mut last: Option<char> = None;
    for c in name.chars() {
        let c = if matches!(c, '_' | '-' | '.') { ' ' } else { c };
        if !(c.is_ascii_alphanumeric() || c == ' ') {
            continue;
        }
        // a number run into a word is a word of its own ("Drawer4": "Drawer 4")
        if last.is_some_and(|l| l.is_ascii_alphabetic() != c.is_ascii_alphabetic() && l != ' ' && c != ' ') {
            spaced.push(' ');
        }
        spaced.push(c);
        last = Some(c);
    }
    spaced.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The label of a key entry standing for `parts`: the one name, the words every name begins
/// with, or the names joined with commas.
fn group_label(parts: &[String]) -> String {
    let names: Vec<String> = parts.iter().map(|p| label_text(p)).collect();
    if names.len() == 1 {
        return names[0].clone();
    }
    let words: Vec<Vec<&str>> = names.iter().map(|n| n.split(' ').collect()).collect();
    let mut common = Vec::new();
    for (k, w) in words[0].iter().enumerate() {
        if words.iter().all(|ws| ws.get(k) == Some(w)) {
            common.push(*w);
        } else {
            break;
        }
    }
    if !common.is_empty() && common.iter().any(|w| !w.is_empty()) {
        common.join(" ")
    } else {
        names.join(", ")
    }
}

/// Key labels made shorter: the words every label begins with dropped (where every label
/// keeps a word that is not a number and they stay as distinct as they were), then the
/// numbers of each label that stays apart from the others without them.
fn shortened(labels: Vec<String>) -> Vec<String> {
    let distinct = |ls: &[String]| ls.iter().collect::<std::collections::BTreeSet<_>>().len();
    let number = |w: &&str| w.chars().all(|c| c.is_ascii_digit());
    let want = distinct(&labels);
    let words: Vec<Vec<&str>> = labels
        .iter()
        .map(|l| l.split(' ').filter(|w| !w.is_empty()).collect())
        .collect();
    let mut out = labels.clone();
    if words.len() > 1 {
        let shared = (0..)
            .take_while(|&k| {
                words
                    .iter()
                    .all(|ws| ws.len() > k + 1 && ws.get(k) == words[0].get(k))
            })
            .count();
        if shared > 0 {
            let cut: Vec<String> = words.iter().map(|ws| ws[shared..].join(" ")).collect();
            // a label of numbers alone ("2" for "Object 2") says less than the prefix
            let worded = cut.iter().all(|l| !l.split(' ').all(|w| number(&w)));
            if worded && distinct(&cut) == want {
                out = cut;
            }
        }
    }
    // numbers go from each label that stays apart from the others without them
    let trimmed: Vec<String> = out
        .iter()
        .map(|l| {
            let ws: Vec<&str> = l.split(' ').collect();
            if ws.iter().all(number) {
                return l.clone();
            }
            ws.into_iter()
                .filter(|w| !number(w))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    out.into_iter()
        .zip(&trimmed)
        .map(|(l, t)| {
            if trimmed.iter().filter(|u| *u == t).count() == 1 {
                t.clone()
            } else {
                l
            }
        })
        .collect()
}

/// The densest `side` x `side` window of `mask` (most true pixels; the first in row-major
/// order of equals) as a canvas, with its count.
fn densest_window(mask: &Array2<bool>, side: usize, px_per_mm: f64) -> Option<(Canvas, usize)> {
    let (r0, r1, c0, c1) = crate::raster::true_bbox(mask)?;
    let (h, w) = (r1 - r0 + 1, c1 - c0 + 1);
    let (wh, ww) = (side.min(h), side.min(w));
    let mut sat = Array2::<u32>::zeros((h + 1, w + 1));
    for r in 0..h {
        let mut row = 0u32;
        for c in 0..w {
            row += mask[[r0 + r, c0 + c]] as u32;
            sat[[r + 1, c + 1]] = sat[[r, c + 1]] + row;
        }
    }
    let mut best = (0u32, 0usize, 0usize);
    for r in 0..=h - wh {
        for c in 0..=w - ww {
            let n = sat[[r + wh, c + ww]] + sat[[r, c]] - sat[[r, c + ww]] - sat[[r + wh, c]];
            if n > best.0 {
                best = (n, r, c);
            }
        }
    }
    let (n, r, c) = best;
    // centre the window of the swatch's size on what was found
    let (top, left) = (
        (r0 + r) as i64 - (side - wh) as i64 / 2,
        (c0 + c) as i64 - (side - ww) as i64 / 2,
    );
    let win = Window {
        col0: left,
        row0: top,
        col1: left + side as i64,
        row1: top + side as i64,
    };
    let mut out = Canvas::new(px_per_mm, win);
    let (mh, mw) = (mask.dim().0 as i64, mask.dim().1 as i64);
    for ((r, c), v) in out.mask.indexed_iter_mut() {
        let (y, x) = (top + r as i64, left + c as i64);
        *v = y >= 0 && x >= 0 && y < mh && x < mw && mask[[y as usize, x as usize]];
    }
    Some((out, n as usize))
}

/// Opening by a disc of radius `r` px: what is narrower than the disc goes; outside the
/// canvas counts as background.
fn opened(c: &Canvas, r: f64) -> Canvas {
    if r <= 0.0 {
        return c.clone();
    }
    let pad = r.ceil() as i64 + 1;
    let mut background = Canvas::new(c.px_per_mm, c.window().grown(pad));
    background.mask.fill(true);
    background.paint(c, false);
    let near_bg = background.grown(r).reframed(c.window());
    let mut core = c.clone();
    core.paint(&near_bg, false);
    let mut out = core.grown(r).reframed(c.window());
    out.keep_within(c);
    out
}

/// One key entry before placement.
struct Entry {
    label: String,
    parts: Vec<String>,
    cells: Vec<u8>,
    swatch: Canvas,
    text: Braille,
}

/// Key entries flowed into a block: each entry's offset inside it, the block's width and
/// height (px).
type Flowed = (Vec<(i64, i64)>, i64, i64);

fn run(inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let sheet_in = inputs.mask("sheet")?;
    let layers_in = inputs.layers("layers")?;
    let paper_json = inputs.data("paper")?;
    let paper = Paper::from_json(paper_json.get("paper").unwrap_or(&Json::Null)).map_err(|e| {
        NodeError::new(format!(
            "input \"paper\": {e} (connect the layout or the baseline's legend)"
        ))
    })?;
    let (h, w) = sheet_in.dim();
    let Some(s) = paper.resolution_of(w, h) else {
        return Err(NodeError::new(format!(
            "the sheet ({w} x {h} px) is not the {} x {} mm {} paper of input \"paper\" at any resolution",
            paper.width_mm, paper.height_mm, paper.name
        )));
    };
    if let Some(l) = layers_in.iter().find(|l| l.mask.dim() != (h, w)) {
        return Err(NodeError::new(format!(
            "layer {:?} is {} x {} px, not the sheet's {w} x {h}",
            l.name,
            l.mask.dim().1,
            l.mask.dim().0
        )));
    }
    let scale = PixelScale { px_per_mm: s };
    let px = |name: &str| sheet::length_px(params, name, scale);
    let geo = CellGeometry {
        dot_radius: px("dot_diameter")? / 2.0,
        dot_spacing: px("dot_spacing")?,
        cell_spacing: px("cell_spacing")?,
        line_spacing: px("line_spacing")?,
    };
    if geo.dot_spacing < 2.0 * geo.dot_radius || geo.cell_spacing < geo.dot_spacing + 2.0 * geo.dot_radius {
        return Err(NodeError::new(format!(
            "dot_diameter ({}) does not fit dot_spacing ({}) and cell_spacing ({}): dots would touch",
            params.length("dot_diameter")?,
            params.length("dot_spacing")?,
            params.length("cell_spacing")?
        )));
    }
    if geo.line_spacing < 2.0 * geo.dot_spacing + 2.0 * geo.dot_radius {
        return Err(NodeError::new(format!(
            "line_spacing ({}) is less than a cell's height: lines would touch",
            params.length("line_spacing")?
        )));
    }
    let gap_px = px("gap")?;
    let clearance = gap_px + 1.0;
    let swatch_px = px("swatch")?.round().max(1.0) as usize;
    // just under half the thinnest line: a line of min_line keeps its core pixel (more than
    // half its width from the background), a sliver the cut leaves does not
    let open_r = (px("min_line")? / 2.0 - 0.01).max(0.0);
    let grade = if params.int("grade")? == 1 {
        Grade::One
    } else {
        Grade::Two
    };
    let capitals = if params.choice("capitals")? == "mark" {
        Capitals::Mark
    } else {
        Capitals::Omit
    };
    let strict = params.choice("on_overflow")? == "error";
    let title_lines = params.names("title")?;
    let title_text = title_lines.join(" ");
    if title_text.trim().is_empty() {
        return Err(NodeError::new(
            "parameter \"title\" is empty: give the sheet a title",
        ));
    }
    let [mx0, my0, mx1, my1] = paper.inside_margins();
    let bounds = Rect {
        c0: (mx0 * s - 0.5).ceil().max(0.0) as i64,
        r0: (my0 * s - 0.5).ceil().max(0.0) as i64,
        c1: ((mx1 * s - 0.5).floor() as i64 + 1).min(w as i64),
        r1: ((my1 * s - 0.5).floor() as i64 + 1).min(h as i64),
    };
    let max_cells =
        (((bounds.c1 - bounds.c0) as f64 - geo.line_width(1)) / geo.cell_spacing).floor() as usize + 1;
    let mut warnings: Vec<String> = Vec::new();

    // ---- the title, line by line
    let mut title_cells = Vec::new();
    let mut title_braille = Vec::new();
    for line in title_lines {
        let cells = braille::translate(line, grade, capitals)
            .map_err(|e| NodeError::new(format!("parameter \"title\" ({line:?}): {e}")))?;
        title_braille.push(braille::to_unicode(&cells));
        title_cells.extend(wrap(&cells, max_cells));
    }
    let title = geo.block(&title_cells);

    // ---- the key: texture layers grouped by texture name, else by part
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    if params.choice("key")? == "textures" {
        for (i, l) in layers_in.iter().enumerate() {
            if l.role() != Some("texture") {
                continue;
            }
            let key = match (l.meta.get("texture").and_then(Json::as_str), l.part()) {
                (Some(t), _) => format!("texture {t}"),
                (None, Some(p)) => format!("part {p}"),
                (None, None) => format!("layer {}", l.name),
            };
            match groups.iter_mut().find(|(k, _)| *k == key) {
                Some((_, v)) => v.push(i),
                None => groups.push((key, vec![i])),
            }
        }
    }
    let group_parts: Vec<Vec<String>> = groups
        .iter()
        .map(|(_, members)| {
            let mut parts: Vec<String> = Vec::new();
            for &i in members {
                let l = &layers_in[i];
                let p = l.part().unwrap_or(&l.name).to_string();
                if !parts.contains(&p) {
                    parts.push(p);
                }
            }
            parts
        })
        .collect();
    let mut labels: Vec<String> = group_parts.iter().map(|p| group_label(p)).collect();
    if params.choice("key_names")? == "short" {
        labels = shortened(labels);
    }
    let mut entries = Vec::new();
    for (((_, members), parts), label) in groups.iter().zip(group_parts).zip(labels) {
        let label = if label.is_empty() {
            "part".to_string()
        } else {
            label
        };
        // the swatch from the member whose densest window holds the most texture
        let best = members
            .iter()
            .filter_map(|&i| densest_window(&layers_in[i].mask, swatch_px, s))
            .fold(None::<(Canvas, usize)>, |b, c| match b {
                Some(b) if b.1 >= c.1 => Some(b),
                _ => Some(c),
            });
        let Some((window, _)) = best else {
            warnings.push(format!("the texture of {label:?} is empty: no key entry"));
            continue;
        };
        let mut swatch = opened(&window, open_r);
        // move the swatch to the origin: its window is placed later
        swatch.col0 = 0;
        swatch.row0 = 0;
        if swatch.count() == 0 {
            warnings.push(format!(
                "the swatch of {label:?} is empty after removing slivers: no key entry"
            ));
            continue;
        }
        let cells = braille::translate(&label, grade, capitals)
            .map_err(|e| NodeError::new(format!("key label {label:?}: {e}")))?;
        let text = geo.block(std::slice::from_ref(&cells));
        entries.push(Entry {
            label,
            parts,
            cells,
            swatch,
            text,
        });
    }

    // ---- free room: the drawing grown by the clearance, and the margins
    let blocked = Canvas::from_mask(s, sheet_in.clone())
        .grown(clearance)
        .reframed(Window {
            col0: 0,
            row0: 0,
            col1: w as i64,
            row1: h as i64,
        });
    let mut sat = Array2::<u32>::zeros((h + 1, w + 1));
    for r in 0..h {
        let mut row = 0u32;
        for c in 0..w {
            row += blocked.mask[[r, c]] as u32;
            sat[[r + 1, c + 1]] = sat[[r, c + 1]] + row;
        }
    }
    let mut room = Room {
        sat,
        placed: Vec::new(),
        clearance,
        bounds,
    };
    let step = ((s / 4.0).floor() as i64).max(1);
    let range =
        |lo: i64, hi: i64| -> Vec<i64> { (0..).map(|k| lo + k * step).take_while(|&v| v <= hi).collect() };

    let mut title_layer = Array2::from_elem((h, w), false);
    let mut title_json = json!({
        "text": title_text,
        "braille": title_braille.join("\n"),
        "lines": title_cells.iter().map(|l| braille::to_unicode(l)).collect::<Vec<_>>(),
    });
    let title_shape = [Rect::at(0, 0, title.width, title.height)];
    let centre = (bounds.c0 + bounds.c1 - title.width) / 2;
    let mut cols: Vec<i64> = range(bounds.c0, bounds.c1 - title.width);
    cols.sort_by_key(|&c| ((c - centre).abs(), c));
    let rows = range(bounds.r0, bounds.r1 - title.height);
    match room.find(&title_shape, &rows, &cols) {
        Some((c, r)) => {
            stamp(&mut title_layer, &title, c, r);
            let rect = Rect::at(c, r, title.width, title.height);
            room.placed.push(rect);
            title_json["at_mm"] = rect.mm(s);
        }
        None => warnings.push(format!(
            "the title ({} cells on {} line(s)) does not fit inside the margins {} mm clear of the drawing",
            title_cells.iter().map(Vec::len).sum::<usize>(),
            title_cells.len(),
            r6(gap_px / s)
        )),
    }

    // ---- the key: one block of rows, as low as it fits
    let entry_size = |e: &Entry| {
        let (sw, sh) = (e.swatch.width() as i64, e.swatch.height() as i64);
        let sep = clearance.floor() as i64 + 1;
        let hgt = sh.max(e.text.height);
        (sw + sep + e.text.width, hgt)
    };
    // per entry: the swatch and label rectangles relative to the entry's top-left
    let shapes: Vec<[Rect; 2]> = entries
        .iter()
        .map(|e| {
            let (ew, eh) = entry_size(e);
            let (sw, sh) = (e.swatch.width() as i64, e.swatch.height() as i64);
            [
                Rect::at(0, (eh - sh) / 2, sw, sh),
                Rect::at(
                    ew - e.text.width,
                    (eh - e.text.height) / 2,
                    e.text.width,
                    e.text.height,
                ),
            ]
        })
        .collect();
    let between = 2 * (clearance.floor() as i64 + 1);
    let flow = |max_w: i64| -> Option<Flowed> {
        // entry offsets inside the block, the block's width and height
        let (mut x, mut y, mut row_h, mut bw) = (0i64, 0i64, 0i64, 0i64);
        let mut at = Vec::new();
        for e in &entries {
            let (ew, eh) = entry_size(e);
            if ew > max_w {
                return None;
            }
            if x > 0 && x + ew > max_w {
                y += row_h + clearance.floor() as i64 + 1;
                x = 0;
                row_h = 0;
            }
            at.push((x, y));
            x += ew + between;
            bw = bw.max(x - between);
            row_h = row_h.max(eh);
        }
        Some((at, bw, y + row_h))
    };
    let mut placed_at: Vec<Option<(i64, i64)>> = vec![None; entries.len()];
    if !entries.is_empty() {
        let full = bounds.c1 - bounds.c0;
        let mut done = false;
        for div in [1, 2, 3] {
            let Some((at, bw, bh)) = flow(full / div) else {
                continue;
            };
            let shape: Vec<Rect> = at
                .iter()
                .zip(&shapes)
                .flat_map(|(&(x, y), sh)| {
                    sh.iter()
                        .map(move |q| Rect::at(q.c0 + x, q.r0 + y, q.c1 - q.c0, q.r1 - q.r0))
                })
                .collect();
            let mut rows = range(bounds.r0, bounds.r1 - bh);
            rows.reverse();
            let cols = range(bounds.c0, bounds.c1 - bw);
            if let Some((c, r)) = room.find(&shape, &rows, &cols) {
                for (k, &(x, y)) in at.iter().enumerate() {
                    placed_at[k] = Some((c + x, r + y));
                }
                room.placed.extend(
                    shape
                        .iter()
                        .map(|q| Rect::at(q.c0 + c, q.r0 + r, q.c1 - q.c0, q.r1 - q.r0)),
                );
                done = true;
                break;
            }
        }
        if !done {
            warnings.push("the key does not fit as one block: its entries are placed one by one".into());
            for (k, sh) in shapes.iter().enumerate() {
                let (ew, eh) = entry_size(&entries[k]);
                let mut rows = range(bounds.r0, bounds.r1 - eh);
                rows.reverse();
                let cols = range(bounds.c0, bounds.c1 - ew);
                if let Some((c, r)) = room.find(sh, &rows, &cols) {
                    placed_at[k] = Some((c, r));
                    room.placed.extend(
                        sh.iter()
                            .map(|q| Rect::at(q.c0 + c, q.r0 + r, q.c1 - q.c0, q.r1 - q.r0)),
                    );
                } else {
                    warnings.push(format!(
                        "the key entry {:?} does not fit inside the margins {} mm clear of the drawing",
                        entries[k].label,
                        r6(gap_px / s)
                    ));
                }
            }
        }
    }

    // ---- draw
    let mut sheet_out = sheet_in.clone();
    let mut layers_out: Vec<Layer> = layers_in.to_vec();
    let full = Window {
        col0: 0,
        row0: 0,
        col1: w as i64,
        row1: h as i64,
    };
    if title_json.get("at_mm").is_some() {
        sheet_out.zip_mut_with(&title_layer, |a, &b| *a |= b);
        layers_out.push(Layer {
            name: "title braille".into(),
            mask: title_layer,
            meta: json!({"part": "title", "role": "braille", "text": title_text, "braille": title_json["braille"]}),
        });
    }
    let mut key_json = Vec::new();
    for ((e, sh), at) in entries.iter().zip(&shapes).zip(&placed_at) {
        let mut item = json!({
            "label": e.label,
            "parts": e.parts,
            "braille": braille::to_unicode(&e.cells),
        });
        if let Some((c, r)) = *at {
            let mut sw = e.swatch.clone();
            sw.col0 = c + sh[0].c0;
            sw.row0 = r + sh[0].r0;
            let swatch_mask = sw.reframed(full).mask;
            let mut label_mask = Array2::from_elem((h, w), false);
            stamp(&mut label_mask, &e.text, c + sh[1].c0, r + sh[1].r0);
            sheet_out.zip_mut_with(&swatch_mask, |a, &b| *a |= b);
            sheet_out.zip_mut_with(&label_mask, |a, &b| *a |= b);
            let part = format!("key: {}", e.label);
            layers_out.push(Layer {
                name: format!("key {} swatch", e.label),
                mask: swatch_mask,
                meta: json!({"part": part, "role": "key", "parts": e.parts}),
            });
            layers_out.push(Layer {
                name: format!("key {} braille", e.label),
                mask: label_mask,
                meta: json!({"part": part, "role": "braille", "text": e.label, "braille": item["braille"]}),
            });
            let sr = Rect::at(
                c + sh[0].c0,
                r + sh[0].r0,
                sh[0].c1 - sh[0].c0,
                sh[0].r1 - sh[0].r0,
            );
            let lr = Rect::at(
                c + sh[1].c0,
                r + sh[1].r0,
                sh[1].c1 - sh[1].c0,
                sh[1].r1 - sh[1].r0,
            );
            item["swatch_mm"] = sr.mm(s);
            item["label_mm"] = lr.mm(s);
        }
        key_json.push(item);
    }
    let fits = warnings.iter().all(|w| !w.contains("does not fit inside"));
    if strict && !fits {
        return Err(NodeError::new(format!(
            "on_overflow = \"error\": {}",
            warnings
                .iter()
                .filter(|w| w.contains("does not fit inside"))
                .cloned()
                .collect::<Vec<_>>()
                .join("; ")
        )));
    }
    let labels = json!({
        "grade": if grade == Grade::One { 1 } else { 2 },
        "capitals": params.choice("capitals")?,
        "px_per_mm": r6(s),
        "cell": {
            "dot_diameter_mm": r6(2.0 * geo.dot_radius / s),
            "dot_spacing_mm": r6(geo.dot_spacing / s),
            "cell_spacing_mm": r6(geo.cell_spacing / s),
            "line_spacing_mm": r6(geo.line_spacing / s),
        },
        "title": title_json,
        "key": key_json,
        "fits": fits,
        "warnings": warnings,
    });
    let picture = mask_image(&sheet_out);
    let mut out = BTreeMap::new();
    out.insert("sheet", Value::Mask(sheet_out));
    out.insert("layers", Value::Layers(layers_out));
    out.insert("picture", Value::Image(picture));
    out.insert("labels", Value::Data(labels));
    Ok(out)
}

/// Raises the dots of `b` with its top-left pixel at (column `c`, row `r`).
fn stamp(mask: &mut Array2<bool>, b: &Braille, c: i64, r: i64) {
    let (h, w) = mask.dim();
    for &(dc, dr) in &b.dots {
        for &(oc, or) in &b.disc {
            let (x, y) = (c + dc + oc, r + dr + or);
            if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                mask[[y as usize, x as usize]] = true;
            }
        }
    }
}

#[cfg(test)]
mod tests;

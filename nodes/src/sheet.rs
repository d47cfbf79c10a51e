//! Tactile sheets: paper sizes and margins, fitting a drawing inside them, and binary drawing
//! on the sheet's pixel grid (filled polygons, round-capped strokes, inner outlines, growing
//! and gap cutting with an exact EDT, equal to [`crate::raster::squared_edt`]).
//!
//! Conventions, shared by `layout`, `composite`, `baseline` and `tactile-check`:
//! - Sheet coordinates are millimetres from the paper's top-left corner, x right, y **down**.
//! - At `px_per_mm` the sheet is `round(width_mm * px_per_mm)` x `round(height_mm * px_per_mm)`
//!   pixels; pixel (row r, column c) covers `[c, c+1) x [r, r+1)` in pixel units, its centre
//!   at `((c + 0.5) / px_per_mm, (r + 0.5) / px_per_mm)` mm. A shape covers a pixel when it
//!   covers the pixel's centre (no anti-aliasing: masks are binary).
//! - A [`Canvas`] is a window of that grid (so a part's layer costs its own size, not the
//!   sheet's); pixels outside a canvas are `false`. Coordinates given to drawing functions are
//!   sheet millimetres; widths and radii are **pixels** (a recipe `Length` becomes pixels with
//!   `Length::to_px(PixelScale { px_per_mm })`).
//! - Distances between pixels are between their centres, so a pixel next to another is 1 px
//!   away: a straight [`Canvas::inner_outline`] of width `w` px is `floor(w)` px thick, and
//!   after [`Canvas::cut_around`] with radius `g` every kept pixel is more than `g` px from the
//!   cutting shape, which leaves at least `floor(g)` white pixels between them along a row or
//!   column.

use ndarray::{s, Array2, Array3};
use serde_json::json;

use crate::api::{Default, Image, NodeError, ParamSpec, ParamType, Params, PixelScale, PrintSize};

/// One paper size, portrait (width <= height).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperSize {
    pub name: &'static str,
    pub width_mm: f64,
    pub height_mm: f64,
}

/// The papers a tactile sheet is made on: braille paper (11 x 11.5 in, the default),
/// US letter, A4 and tabloid (11 x 17 in).
pub const PAPERS: &[PaperSize] = &[
    PaperSize {
        name: "a4",
        width_mm: 210.0,
        height_mm: 297.0,
    },
    PaperSize {
        name: "braille",
        width_mm: 279.4,
        height_mm: 292.1,
    },
    PaperSize {
        name: "letter",
        width_mm: 215.9,
        height_mm: 279.4,
    },
    PaperSize {
        name: "tabloid",
        width_mm: 279.4,
        height_mm: 431.8,
    },
];

/// The names of [`PAPERS`], for a `Choice` parameter.
pub const PAPER_NAMES: &[&str] = &["a4", "braille", "letter", "tabloid"];

/// The default paper: braille paper, 11 x 11.5 in.
pub const DEFAULT_PAPER: &str = "braille";

/// The default margin, half an inch.
pub const DEFAULT_MARGIN_MM: f64 = 12.7;

/// `paper`: which paper the sheet is (a node declaring it reads it with [`Paper::from_params`]).
pub const PAPER_PARAM: ParamSpec = ParamSpec {
    name: "paper",
    ty: ParamType::Choice(PAPER_NAMES),
    default: Default::Choice(DEFAULT_PAPER),
    unit: "",
    doc: "the paper: braille (11 x 11.5 in), letter, a4 or tabloid (11 x 17 in)",
};

/// `orientation`: portrait or landscape (width and height swapped).
pub const ORIENTATION_PARAM: ParamSpec = ParamSpec {
    name: "orientation",
    ty: ParamType::Choice(&["portrait", "landscape"]),
    default: Default::Choice("portrait"),
    unit: "",
    doc: "portrait, or landscape with the paper's width and height swapped",
};

/// `margin`: the blank border kept on every side, in mm.
pub const MARGIN_PARAM: ParamSpec = ParamSpec {
    name: "margin",
    ty: ParamType::Float { min: 0.0, max: 100.0 },
    default: Default::Float(DEFAULT_MARGIN_MM),
    unit: "mm",
    doc: "blank border kept on every side of the paper",
};

/// `title_space`: the band inside the top margin the drawing leaves for the braille title.
pub const TITLE_SPACE_PARAM: ParamSpec = ParamSpec {
    name: "title_space",
    ty: ParamType::Float { min: 0.0, max: 200.0 },
    default: Default::Float(10.0),
    unit: "mm",
    doc: "band inside the top margin the drawing leaves free for the braille title (braille-labels): one 10 mm braille line; 0 draws as the thesis, up to the margin",
};

/// `key_space`: the band inside the bottom margin the drawing leaves for the braille key.
pub const KEY_SPACE_PARAM: ParamSpec = ParamSpec {
    name: "key_space",
    ty: ParamType::Float { min: 0.0, max: 200.0 },
    default: Default::Float(26.0),
    unit: "mm",
    doc: "band inside the bottom margin the drawing leaves free for the braille key (braille-labels): two 10 mm rows of swatches and labels 3 mm apart and 3 mm from the drawing; 0 draws as the thesis",
};

/// A sheet of paper with its margin, in mm.
#[derive(Clone, Debug, PartialEq)]
pub struct Paper {
    /// The name in [`PAPER_NAMES`] (landscape papers keep their name).
    pub name: String,
    pub width_mm: f64,
    pub height_mm: f64,
    pub margin_mm: f64,
    /// Kept free for the braille title, inside the top margin ([`Paper::inner`] excludes it).
    pub title_space_mm: f64,
    /// Kept free for the braille key, inside the bottom margin.
    pub key_space_mm: f64,
}

/// How a drawing in a plane with y up lands on the sheet: the point (x, y) goes to
/// `(x0 + scale * x, y0 - scale * y)` mm (y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    /// Millimetres on paper per drawing unit.
    pub scale: f64,
    pub x0: f64,
    pub y0: f64,
}

impl Fit {
    /// Sheet position in mm (y down) of the drawing point (x, y up).
    pub fn apply(&self, x: f64, y: f64) -> [f64; 2] {
        [self.x0 + self.scale * x, self.y0 - self.scale * y]
    }
}

impl Paper {
    /// The paper of that name ([`PAPER_NAMES`]), turned when `landscape`, with a margin.
    pub fn named(name: &str, landscape: bool, margin_mm: f64) -> Result<Paper, NodeError> {
        let size = PAPERS.iter().find(|p| p.name == name).ok_or_else(|| {
            NodeError::new(format!(
                "unknown paper {name:?}: one of {}",
                PAPER_NAMES.join(", ")
            ))
        })?;
        let (w, h) = if landscape {
            (size.height_mm, size.width_mm)
        } else {
            (size.width_mm, size.height_mm)
        };
        if !(margin_mm >= 0.0 && 2.0 * margin_mm < w.min(h)) {
            return Err(NodeError::new(format!(
                "a margin of {margin_mm} mm leaves nothing of the {w} x {h} mm {name} paper"
            )));
        }
        Ok(Paper {
            name: name.to_string(),
            width_mm: w,
            height_mm: h,
            margin_mm,
            title_space_mm: 0.0,
            key_space_mm: 0.0,
        })
    }

    /// This paper with `title_mm` and `key_mm` kept free inside the top and bottom margins.
    pub fn with_label_space(mut self, title_mm: f64, key_mm: f64) -> Result<Paper, NodeError> {
        let free = self.height_mm - 2.0 * self.margin_mm - title_mm - key_mm;
        if !(title_mm >= 0.0 && key_mm >= 0.0 && free > 0.0) {
            return Err(NodeError::new(format!(
                "title_space ({title_mm} mm) and key_space ({key_mm} mm) leave no room for the drawing inside the margins of the {} x {} mm {} paper",
                self.width_mm, self.height_mm, self.name
            )));
        }
        self.title_space_mm = title_mm;
        self.key_space_mm = key_mm;
        Ok(self)
    }

    /// The paper from a node's [`PAPER_PARAM`], [`ORIENTATION_PARAM`] and [`MARGIN_PARAM`]
    /// (a node that declares only `paper` gets portrait and the default margin), and
    /// [`TITLE_SPACE_PARAM`] and [`KEY_SPACE_PARAM`] when it declares them (else none).
    pub fn from_params(params: &Params) -> Result<Paper, NodeError> {
        let name = params.choice(PAPER_PARAM.name)?;
        let landscape = match params.get(ORIENTATION_PARAM.name) {
            Some(_) => params.choice(ORIENTATION_PARAM.name)? == "landscape",
            None => false,
        };
        let margin = match params.get(MARGIN_PARAM.name) {
            Some(_) => params.float(MARGIN_PARAM.name)?,
            None => DEFAULT_MARGIN_MM,
        };
        let space = |p: &ParamSpec| match params.get(p.name) {
            Some(_) => params.float(p.name),
            None => Ok(0.0),
        };
        Paper::named(name, landscape, margin)?
            .with_label_space(space(&TITLE_SPACE_PARAM)?, space(&KEY_SPACE_PARAM)?)
    }

    /// `{ "name", "width_mm", "height_mm", "margin_mm" }`, as in the layout's `paper`, with
    /// `title_space_mm` and `key_space_mm` when they are not 0.
    pub fn to_json(&self) -> serde_json::Value {
        let mut v = json!({
            "name": self.name,
            "width_mm": r6(self.width_mm),
            "height_mm": r6(self.height_mm),
            "margin_mm": r6(self.margin_mm),
        });
        for (k, x) in [
            ("title_space_mm", self.title_space_mm),
            ("key_space_mm", self.key_space_mm),
        ] {
            if x != 0.0 {
                v[k] = json!(r6(x));
            }
        }
        v
    }

    /// Reads [`Paper::to_json`]'s form back; the message says which field is wrong.
    pub fn from_json(v: &serde_json::Value) -> Result<Paper, String> {
        let num = |k: &str| {
            v.get(k)
                .and_then(|x| x.as_f64())
                .filter(|x| x.is_finite() && *x >= 0.0)
                .ok_or_else(|| format!("paper: {k:?} is missing or not a non-negative number"))
        };
        let name = v
            .get("name")
            .and_then(|x| x.as_str())
            .ok_or("paper: \"name\" is missing")?;
        let (width_mm, height_mm, margin_mm) = (num("width_mm")?, num("height_mm")?, num("margin_mm")?);
        if width_mm <= 0.0 || height_mm <= 0.0 {
            return Err(format!("paper: {width_mm} x {height_mm} mm is empty"));
        }
        let space = |k: &str| match v.get(k) {
            None => Ok(0.0),
            Some(_) => num(k),
        };
        Ok(Paper {
            name: name.to_string(),
            width_mm,
            height_mm,
            margin_mm,
            title_space_mm: space("title_space_mm")?,
            key_space_mm: space("key_space_mm")?,
        })
    }

    /// Checks that the recipe's `[print]` (if any) is this paper, since laser-export maps the
    /// sheet's pixels onto `[print]`: each given side must match within 0.05 mm.
    pub fn check_print(&self, print: Option<PrintSize>) -> Result<(), NodeError> {
        let Some(p) = print else { return Ok(()) };
        let bad = |given: Option<f64>, want: f64| given.is_some_and(|g| (g - want).abs() > 0.05);
        if bad(p.width_mm, self.width_mm) || bad(p.height_mm, self.height_mm) {
            let show = |v: Option<f64>| v.map_or("unset".to_string(), |v| format!("{v}"));
            return Err(NodeError::new(format!(
                "the recipe's [print] (width_mm = {}, height_mm = {}) is not the {} paper of the \
                 sheet ({} x {} mm): set [print] width_mm = {}, height_mm = {} so laser-export \
                 maps the sheet 1:1, or choose that paper",
                show(p.width_mm),
                show(p.height_mm),
                self.name,
                self.width_mm,
                self.height_mm,
                self.width_mm,
                self.height_mm
            )));
        }
        Ok(())
    }

    /// The sheet's size in pixels (width, height) at `px_per_mm`.
    pub fn pixels(&self, px_per_mm: f64) -> (usize, usize) {
        (
            (self.width_mm * px_per_mm).round().max(1.0) as usize,
            (self.height_mm * px_per_mm).round().max(1.0) as usize,
        )
    }

    /// The resolution at which [`Paper::pixels`] gives `width` x `height` px, if any: from
    /// either side (each is rounded to whole pixels), or the round number both came from
    /// (4 px/mm on 279.4 x 292.1 mm paper gives 1118 x 1168 px, whose sides alone say
    /// 4.0014 and 3.9986).
    pub fn resolution_of(&self, width: usize, height: usize) -> Option<f64> {
        let (sw, sh) = (width as f64 / self.width_mm, height as f64 / self.height_mm);
        let round = |s: f64| (s * 1000.0).round() / 1000.0;
        [sw, sh, round(sw), round((sw + sh) / 2.0)]
            .into_iter()
            .find(|&s| self.pixels(s) == (width, height))
    }

    /// The drawable area inside the margins, less the title and key spaces: `[x0, y0, x1,
    /// y1]` in sheet mm.
    pub fn inner(&self) -> [f64; 4] {
        let [x0, y0, x1, y1] = self.inside_margins();
        [x0, y0 + self.title_space_mm, x1, y1 - self.key_space_mm]
    }

    /// The area inside the margins (drawing, title and key): `[x0, y0, x1, y1]` in sheet mm.
    pub fn inside_margins(&self) -> [f64; 4] {
        let m = self.margin_mm;
        [m, m, self.width_mm - m, self.height_mm - m]
    }

    /// One uniform scale and a translation putting a drawing whose extent is `bounds`
    /// (`[xmin, ymin, xmax, ymax]`, y up) as large as fits inside the margins, centred. An
    /// extent that is a point (or a line) is scaled by its other side (or by 1).
    pub fn fit(&self, bounds: [f64; 4]) -> Result<Fit, NodeError> {
        let [xmin, ymin, xmax, ymax] = bounds;
        if !bounds.iter().all(|v| v.is_finite()) || xmax < xmin || ymax < ymin {
            return Err(NodeError::new(format!(
                "cannot fit an empty or invalid extent {bounds:?} on the paper"
            )));
        }
        let [ix0, iy0, ix1, iy1] = self.inner();
        let (aw, ah) = (ix1 - ix0, iy1 - iy0);
        let (w, h) = (xmax - xmin, ymax - ymin);
        let scale = match (w > 0.0, h > 0.0) {
            (true, true) => (aw / w).min(ah / h),
            (true, false) => aw / w,
            (false, true) => ah / h,
            (false, false) => 1.0,
        };
        let (cx, cy) = (0.5 * (xmin + xmax), 0.5 * (ymin + ymax));
        Ok(Fit {
            scale,
            x0: 0.5 * (ix0 + ix1) - scale * cx,
            y0: 0.5 * (iy0 + iy1) + scale * cy,
        })
    }
}

/// Rounds to 6 significant digits for JSON output.
pub fn r6(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return 0.0;
    }
    let mag = 10f64.powi(5 - x.abs().log10().floor() as i32);
    (x * mag).round() / mag
}

/// The `Length` parameter `name` in pixels at `scale`, which must be finite and at least 0.
pub fn length_px(params: &Params, name: &str, scale: PixelScale) -> Result<f64, NodeError> {
    let l = params.length(name)?;
    let v = l.to_px(scale);
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(NodeError::new(format!(
            "parameter {name:?} ({l}) is not a finite length of at least 0"
        )))
    }
}

/// `s` with the characters XML gives a meaning to (`& < > "`) escaped, for SVG text and
/// attribute values.
pub fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A binary raster over a window of the sheet's pixel grid: `mask[[r, c]]` is sheet pixel
/// (row `row0 + r`, column `col0 + c`). The window may reach outside the paper.
#[derive(Clone, Debug, PartialEq)]
pub struct Canvas {
    pub px_per_mm: f64,
    pub col0: i64,
    pub row0: i64,
    pub mask: Array2<bool>,
}

/// A window of the pixel grid: columns `col0..col1`, rows `row0..row1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub col0: i64,
    pub row0: i64,
    pub col1: i64,
    pub row1: i64,
}

impl Window {
    pub fn width(&self) -> usize {
        (self.col1 - self.col0).max(0) as usize
    }
    pub fn height(&self) -> usize {
        (self.row1 - self.row0).max(0) as usize
    }
    pub fn is_empty(&self) -> bool {
        self.width() == 0 || self.height() == 0
    }
    /// The window grown by `pad` pixels on every side.
    pub fn grown(&self, pad: i64) -> Window {
        Window {
            col0: self.col0 - pad,
            row0: self.row0 - pad,
            col1: self.col1 + pad,
            row1: self.row1 + pad,
        }
    }
    /// The overlap of two windows (possibly empty).
    pub fn intersect(&self, o: &Window) -> Window {
        Window {
            col0: self.col0.max(o.col0),
            row0: self.row0.max(o.row0),
            col1: self.col1.min(o.col1).max(self.col0.max(o.col0)),
            row1: self.row1.min(o.row1).max(self.row0.max(o.row0)),
        }
    }
    /// The smallest window holding both.
    pub fn union(&self, o: &Window) -> Window {
        if self.is_empty() {
            return *o;
        }
        if o.is_empty() {
            return *self;
        }
        Window {
            col0: self.col0.min(o.col0),
            row0: self.row0.min(o.row0),
            col1: self.col1.max(o.col1),
            row1: self.row1.max(o.row1),
        }
    }
    /// The pixels whose centres may lie in `bounds_mm` (`[x0, y0, x1, y1]`, sheet mm), plus
    /// `pad` pixels on every side.
    pub fn covering(px_per_mm: f64, bounds_mm: [f64; 4], pad: i64) -> Window {
        let [x0, y0, x1, y1] = bounds_mm;
        Window {
            col0: (x0 * px_per_mm - 0.5).floor() as i64 - pad,
            row0: (y0 * px_per_mm - 0.5).floor() as i64 - pad,
            col1: (x1 * px_per_mm - 0.5).ceil() as i64 + 1 + pad,
            row1: (y1 * px_per_mm - 0.5).ceil() as i64 + 1 + pad,
        }
    }
}

/// A reusable buffer of edge crossings for [`Canvas::fill_polygon`].
type Edge = ([f64; 2], [f64; 2]);

impl Canvas {
    /// An empty (all `false`) canvas over `window`.
    pub fn new(px_per_mm: f64, window: Window) -> Canvas {
        Canvas {
            px_per_mm,
            col0: window.col0,
            row0: window.row0,
            mask: Array2::from_elem((window.height(), window.width()), false),
        }
    }

    /// An empty canvas over the whole paper.
    pub fn sheet(paper: &Paper, px_per_mm: f64) -> Canvas {
        let (w, h) = paper.pixels(px_per_mm);
        Canvas::new(
            px_per_mm,
            Window {
                col0: 0,
                row0: 0,
                col1: w as i64,
                row1: h as i64,
            },
        )
    }

    /// An empty canvas over the pixels that may cover `bounds_mm`, padded by `pad` px.
    pub fn covering(px_per_mm: f64, bounds_mm: [f64; 4], pad: i64) -> Canvas {
        Canvas::new(px_per_mm, Window::covering(px_per_mm, bounds_mm, pad))
    }

    pub fn width(&self) -> usize {
        self.mask.dim().1
    }
    pub fn height(&self) -> usize {
        self.mask.dim().0
    }
    pub fn window(&self) -> Window {
        Window {
            col0: self.col0,
            row0: self.row0,
            col1: self.col0 + self.width() as i64,
            row1: self.row0 + self.height() as i64,
        }
    }

    /// The sheet pixel (column, row), `false` outside the window.
    pub fn get(&self, col: i64, row: i64) -> bool {
        let (c, r) = (col - self.col0, row - self.row0);
        c >= 0
            && r >= 0
            && (c as usize) < self.width()
            && (r as usize) < self.height()
            && self.mask[[r as usize, c as usize]]
    }

    /// The number of `true` pixels.
    pub fn count(&self) -> usize {
        self.mask.iter().filter(|&&b| b).count()
    }

    /// The smallest window holding every `true` pixel (empty if none).
    pub fn content(&self) -> Window {
        let (mut c0, mut r0, mut c1, mut r1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for ((r, c), &b) in self.mask.indexed_iter() {
            if b {
                c0 = c0.min(c as i64);
                c1 = c1.max(c as i64 + 1);
                r0 = r0.min(r as i64);
                r1 = r1.max(r as i64 + 1);
            }
        }
        if c0 > c1 {
            return Window {
                col0: self.col0,
                row0: self.row0,
                col1: self.col0,
                row1: self.row0,
            };
        }
        Window {
            col0: self.col0 + c0,
            row0: self.row0 + r0,
            col1: self.col0 + c1,
            row1: self.row0 + r1,
        }
    }

    /// This canvas re-windowed (pixels outside the old window are `false`, outside the new
    /// one dropped).
    pub fn reframed(&self, window: Window) -> Canvas {
        let mut out = Canvas::new(self.px_per_mm, window);
        out.paint(self, true);
        out
    }

    /// The mask over the whole `width` x `height` sheet (this window pasted in).
    pub fn to_sheet(&self, width: usize, height: usize) -> Array2<bool> {
        self.reframed(Window {
            col0: 0,
            row0: 0,
            col1: width as i64,
            row1: height as i64,
        })
        .mask
    }

    /// A mask of the whole sheet as a canvas at the origin.
    pub fn from_mask(px_per_mm: f64, mask: Array2<bool>) -> Canvas {
        Canvas {
            px_per_mm,
            col0: 0,
            row0: 0,
            mask,
        }
    }

    /// The window-local slices of `self` and `other` over their overlap, as
    /// (self rows, self cols, other rows, other cols) ranges; `None` if they do not overlap.
    fn overlap(&self, other: &Canvas) -> Option<(Window, Window)> {
        let o = self.window().intersect(&other.window());
        if o.is_empty() {
            return None;
        }
        let local = |c: &Canvas| Window {
            col0: o.col0 - c.col0,
            row0: o.row0 - c.row0,
            col1: o.col1 - c.col0,
            row1: o.row1 - c.row0,
        };
        Some((local(self), local(other)))
    }

    /// Where `other` is true, sets this canvas to `value` (paint with `true`, erase with
    /// `false`); only the overlap of the two windows changes.
    pub fn paint(&mut self, other: &Canvas, value: bool) {
        let Some((a, b)) = self.overlap(other) else {
            return;
        };
        let src = other.mask.slice(s![
            b.row0 as usize..b.row1 as usize,
            b.col0 as usize..b.col1 as usize
        ]);
        let mut dst = self.mask.slice_mut(s![
            a.row0 as usize..a.row1 as usize,
            a.col0 as usize..a.col1 as usize
        ]);
        ndarray::Zip::from(&mut dst).and(&src).for_each(|d, &s| {
            if s {
                *d = value;
            }
        });
    }

    /// Keeps only the pixels where `other` is also true (outside `other`'s window: none).
    pub fn keep_within(&mut self, other: &Canvas) {
        let clipped = {
            let mut c = Canvas::new(self.px_per_mm, self.window());
            c.paint(other, true);
            c
        };
        ndarray::Zip::from(&mut self.mask)
            .and(&clipped.mask)
            .for_each(|d, &k| *d &= k);
    }

    /// Fills, with `value`, every pixel whose centre lies inside the polygon made of the
    /// closed `rings` (sheet mm; each ring's closing edge is implied) by the even-odd rule,
    /// so a ring inside another is a hole. Edges are half-open in y, so polygons sharing an
    /// edge cover each pixel on it once.
    pub fn fill_polygon(&mut self, rings: &[Vec<[f64; 2]>], value: bool) {
        let k = self.px_per_mm;
        let (cx, cy) = (self.col0 as f64, self.row0 as f64);
        let mut edges: Vec<Edge> = Vec::new();
        for ring in rings {
            let n = ring.len();
            if n < 3 {
                continue;
            }
            for i in 0..n {
                let (p, q) = (ring[i], ring[(i + 1) % n]);
                let a = [p[0] * k - cx, p[1] * k - cy];
                let b = [q[0] * k - cx, q[1] * k - cy];
                if a[1] != b[1] && a.iter().chain(&b).all(|v| v.is_finite()) {
                    edges.push(if a[1] < b[1] { (a, b) } else { (b, a) });
                }
            }
        }
        self.fill_edges(&mut edges, value);
    }

    /// Fills one triangle (sheet mm), as [`Canvas::fill_polygon`] does.
    pub fn fill_triangle(&mut self, t: [[f64; 2]; 3], value: bool) {
        let k = self.px_per_mm;
        let (cx, cy) = (self.col0 as f64, self.row0 as f64);
        let p = t.map(|v| [v[0] * k - cx, v[1] * k - cy]);
        if !p.iter().flatten().all(|v| v.is_finite()) {
            return;
        }
        let (h, w) = self.mask.dim();
        let ymin = p[0][1].min(p[1][1]).min(p[2][1]);
        let ymax = p[0][1].max(p[1][1]).max(p[2][1]);
        // rows whose centre r + 0.5 lies in [ymin, ymax)
        let r0 = ((ymin - 0.5).ceil().max(0.0)) as usize;
        let r1 = ((ymax - 0.5).ceil().min(h as f64)).max(0.0) as usize;
        for r in r0..r1 {
            let y = r as f64 + 0.5;
            let mut xs = [0.0f64; 3];
            let mut n = 0;
            for i in 0..3 {
                let (a, b) = (p[i], p[(i + 1) % 3]);
                let (a, b) = if a[1] < b[1] { (a, b) } else { (b, a) };
                if a[1] <= y && y < b[1] {
                    xs[n] = a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                    n += 1;
                }
            }
            if n < 2 {
                continue;
            }
            let (xa, xb) = (xs[0].min(xs[1]), xs[0].max(xs[1]));
            fill_span(&mut self.mask.row_mut(r), xa, xb, w, value);
        }
    }

    /// Scanline fill of edges given in window pixel units (y ascending within each edge).
    fn fill_edges(&mut self, edges: &mut [Edge], value: bool) {
        if edges.is_empty() {
            return;
        }
        let (h, w) = self.mask.dim();
        edges.sort_by(|a, b| a.0[1].total_cmp(&b.0[1]));
        let mut active: Vec<usize> = Vec::new();
        let mut next = 0;
        let mut xs: Vec<f64> = Vec::new();
        let ymin = edges[0].0[1];
        let r0 = ((ymin - 0.5).ceil().max(0.0)) as usize;
        for r in r0..h {
            let y = r as f64 + 0.5;
            while next < edges.len() && edges[next].0[1] <= y {
                active.push(next);
                next += 1;
            }
            active.retain(|&e| edges[e].1[1] > y);
            if active.is_empty() {
                if next >= edges.len() {
                    break;
                }
                continue;
            }
            xs.clear();
            for &e in &active {
                let (a, b) = edges[e];
                xs.push(a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
            }
            xs.sort_by(|a, b| a.total_cmp(b));
            let mut row = self.mask.row_mut(r);
            for pair in xs.chunks_exact(2) {
                fill_span(&mut row, pair[0], pair[1], w, value);
            }
        }
    }

    /// Sets to `value` every pixel whose centre lies within `width_px / 2` of the polyline
    /// through `points` (sheet mm), closed back to its first point when `closed`: round caps
    /// and joins, as a pen of that diameter draws.
    pub fn stroke_polyline(&mut self, points: &[[f64; 2]], closed: bool, width_px: f64, value: bool) {
        let k = self.px_per_mm;
        let (cx, cy) = (self.col0 as f64, self.row0 as f64);
        let px: Vec<[f64; 2]> = points.iter().map(|p| [p[0] * k - cx, p[1] * k - cy]).collect();
        let r = 0.5 * width_px;
        if px.is_empty() || r <= 0.0 || !px.iter().flatten().all(|v| v.is_finite()) {
            return;
        }
        if px.len() == 1 {
            self.capsule(px[0], px[0], r, value);
            return;
        }
        for i in 0..px.len() - 1 {
            self.capsule(px[i], px[i + 1], r, value);
        }
        if closed && px.len() > 2 {
            self.capsule(px[px.len() - 1], px[0], r, value);
        }
    }

    /// Pixels whose centre is within `r` of segment a-b (window pixel units).
    fn capsule(&mut self, a: [f64; 2], b: [f64; 2], r: f64, value: bool) {
        let (h, w) = self.mask.dim();
        let r0 = ((a[1].min(b[1]) - r - 0.5).ceil().max(0.0)) as usize;
        let r1 = ((a[1].max(b[1]) + r - 0.5).floor() + 1.0).clamp(0.0, h as f64) as usize;
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let r2 = r * r;
        for row in r0..r1 {
            let y = row as f64 + 0.5;
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            // the end discs
            for c in [a, b] {
                let e = r2 - (y - c[1]) * (y - c[1]);
                if e >= 0.0 {
                    let s = e.sqrt();
                    lo = lo.min(c[0] - s);
                    hi = hi.max(c[0] + s);
                }
            }
            // the slab between them: 0 <= (p - a).d <= len2 and |(p - a) x d| <= r |d|
            if len2 > 0.0 {
                let (mut s0, mut s1) = (f64::NEG_INFINITY, f64::INFINITY);
                let ey = y - a[1];
                // (x - a0) dx + ey dy in [0, len2]
                if dx != 0.0 {
                    let u = (-ey * dy) / dx;
                    let v = (len2 - ey * dy) / dx;
                    let (u, v) = if u < v { (u, v) } else { (v, u) };
                    s0 = s0.max(a[0] + u);
                    s1 = s1.min(a[0] + v);
                } else if !(0.0..=len2).contains(&(ey * dy)) {
                    s1 = f64::NEG_INFINITY;
                }
                // |(x - a0) dy - ey dx| <= r sqrt(len2)
                let m = r * len2.sqrt();
                if dy != 0.0 {
                    let u = (ey * dx - m) / dy;
                    let v = (ey * dx + m) / dy;
                    let (u, v) = if u < v { (u, v) } else { (v, u) };
                    s0 = s0.max(a[0] + u);
                    s1 = s1.min(a[0] + v);
                } else if (ey * dx).abs() > m {
                    s1 = f64::NEG_INFINITY;
                }
                if s0 <= s1 {
                    lo = lo.min(s0);
                    hi = hi.max(s1);
                }
            }
            if lo <= hi {
                // centres x + 0.5 in [lo, hi], inclusive
                let c0 = ((lo - 0.5).ceil().max(0.0)) as usize;
                let c1 = ((hi - 0.5).floor() + 1.0).clamp(0.0, w as f64) as usize;
                if c0 < c1 {
                    self.mask.slice_mut(s![row, c0..c1]).fill(value);
                }
            }
        }
    }

    /// The inner outline of width `width_px`: the `true` pixels within `width_px` of a
    /// `false` pixel (pixels outside the window count as `false`). Same window.
    pub fn inner_outline(&self, width_px: f64) -> Canvas {
        let (h, w) = self.mask.dim();
        let mut outside = Array2::from_elem((h + 2, w + 2), true);
        outside
            .slice_mut(s![1..h + 1, 1..w + 1])
            .zip_mut_with(&self.mask, |o, &m| *o = !m);
        let near = crate::raster::within(&outside, bound(width_px * width_px));
        let mut out = Canvas::new(self.px_per_mm, self.window());
        ndarray::Zip::from(&mut out.mask)
            .and(&self.mask)
            .and(&near.slice(s![1..h + 1, 1..w + 1]))
            .for_each(|o, &m, &n| *o = m && n);
        out
    }

    /// [`Canvas::inner_outline`] and [`Canvas::grown`] together from one EDT, for speed:
    /// the distances to the shape's 4-connected boundary pixels (`true` pixels with a `false`
    /// 4-neighbour) give, inside, the outline (the pixels within `width_px - 1` of a boundary
    /// pixel: `floor(width_px)` px thick along a straight edge, as `inner_outline` gives) and, outside, the exact distance to the shape (the
    /// nearest `true` pixel of an outside pixel is always a boundary pixel), so the second
    /// canvas is exactly `grown(radius_px)`. Returns (outline over this window, grown shape
    /// over this window grown by `ceil(radius_px)`).
    pub fn outline_and_grown(&self, width_px: f64, radius_px: f64) -> (Canvas, Canvas) {
        let pad = radius_px.max(0.0).ceil() as i64;
        let big = self.reframed(self.window().grown(pad));
        let (h, w) = big.mask.dim();
        let m = &big.mask;
        let boundary = Array2::from_shape_fn((h, w), |(r, c)| {
            m[[r, c]]
                && (r == 0
                    || c == 0
                    || r + 1 == h
                    || c + 1 == w
                    || !m[[r - 1, c]]
                    || !m[[r + 1, c]]
                    || !m[[r, c - 1]]
                    || !m[[r, c + 1]])
        });
        // both tests need the distance only up to their limits (in whole px²)
        let inner = (width_px >= 1.0).then(|| bound((width_px - 1.0) * (width_px - 1.0)));
        let lim = bound(radius_px * radius_px);
        let d = crate::raster::squared_edt_within(&boundary, lim.max(inner.unwrap_or(0)));
        let mut grown = Canvas::new(self.px_per_mm, big.window());
        ndarray::Zip::from(&mut grown.mask)
            .and(m)
            .and(&d)
            .for_each(|o, &s, &d| *o = s || d as u64 <= lim);
        let mut outline = Canvas::new(self.px_per_mm, self.window());
        let (p, q) = (pad as usize, pad as usize);
        let (sh, sw) = self.mask.dim();
        ndarray::Zip::from(&mut outline.mask)
            .and(&self.mask)
            .and(&d.slice(s![p..p + sh, q..q + sw]))
            .for_each(|o, &s, &d| *o = s && inner.is_some_and(|i| d as u64 <= i));
        (outline, grown)
    }

    /// The pixels within `radius_px` of a `true` pixel (a disc dilation), over this window
    /// grown by `ceil(radius_px)` so nothing is cut off.
    pub fn grown(&self, radius_px: f64) -> Canvas {
        let pad = radius_px.max(0.0).ceil() as i64;
        let big = self.reframed(self.window().grown(pad));
        let mut out = Canvas::new(self.px_per_mm, big.window());
        out.mask = crate::raster::within(&big.mask, bound(radius_px * radius_px));
        out
    }

    /// The distance from points of `window` to this canvas' nearest `true` pixel centre
    /// (pixels outside `window` are not seen), for sampling along a vector path and comparing
    /// with `limit_px`: pixel distances are exact up to `limit_px + 2` and read 1e9 past it,
    /// so a reading (interpolated between pixels at most √2 apart, the distance being
    /// 1-Lipschitz) falls on the same side of `limit_px` as the exact one would.
    pub fn distances(&self, window: Window, limit_px: f64) -> Distances {
        let framed = self.reframed(window);
        let reach = limit_px.max(0.0) + 2.0;
        let cap = (reach * reach).ceil() as u64;
        Distances {
            px_per_mm: self.px_per_mm,
            window,
            d: crate::raster::DistancesWithin::new(&framed.mask, cap),
        }
    }

    /// Gap cutting: erases every pixel of this canvas within `gap_px` of a `true` pixel of
    /// `shape` (including the pixels of `shape` itself), so every pixel left is more than
    /// `gap_px` from it. Use it to hide a farther part's lines behind a nearer part's
    /// silhouette and keep the BANA gap around it.
    pub fn cut_around(&mut self, shape: &Canvas, gap_px: f64) {
        if self
            .window()
            .intersect(&shape.window().grown(gap_px.ceil() as i64 + 1))
            .is_empty()
        {
            return;
        }
        let cut = shape.grown(gap_px);
        self.paint(&cut, false);
    }

    /// The smallest distance in px between a `true` pixel of `self` and one of `other`
    /// (pixel centres), `None` if either is empty. For tests and checks.
    pub fn min_distance(&self, other: &Canvas) -> Option<f64> {
        let win = self.window().union(&other.window());
        let b = other.reframed(win);
        if !b.mask.iter().any(|&x| x) {
            return None;
        }
        let d = edt(&b.mask);
        let a = self.reframed(win);
        a.mask
            .iter()
            .zip(d.iter())
            .filter(|(&m, _)| m)
            .map(|(_, &d)| d)
            .min()
            .map(|d| (d as f64).sqrt())
    }
}

/// A limit on a squared distance in px² as the whole px² a pixel distance can be and meet it
/// (distances between pixel centres are whole px²; a negative limit is met by nothing but 0).
fn bound(limit: f64) -> u64 {
    limit.max(0.0).floor() as u64
}

/// Sets pixels of a row whose centres c + 0.5 lie in [xa, xb).
fn fill_span(row: &mut ndarray::ArrayViewMut1<bool>, xa: f64, xb: f64, w: usize, value: bool) {
    let c0 = ((xa - 0.5).ceil().max(0.0)) as usize;
    let c1 = ((xb - 0.5).ceil().min(w as f64)).max(0.0) as usize;
    if c0 < c1 {
        row.slice_mut(s![c0..c1]).fill(value);
    }
}

/// Distances in px to a canvas' nearest `true` pixel centre over a window
/// ([`Canvas::distances`]), read at any point by bilinear interpolation between pixel centres
/// (the distance is 1-Lipschitz, so the reading is within half a pixel of the exact one).
pub struct Distances {
    px_per_mm: f64,
    window: Window,
    /// Past its bound a pixel reads 1e9.
    d: crate::raster::DistancesWithin,
}

impl Distances {
    /// The distance in px at `p` (sheet mm); points outside the window read its border.
    pub fn at(&self, p: [f64; 2]) -> f64 {
        let (h, w) = self.d.dim();
        if h == 0 || w == 0 {
            return 1e9;
        }
        let u = (p[0] * self.px_per_mm - 0.5 - self.window.col0 as f64).clamp(0.0, (w - 1) as f64);
        let v = (p[1] * self.px_per_mm - 0.5 - self.window.row0 as f64).clamp(0.0, (h - 1) as f64);
        let (c, r) = (u.floor() as usize, v.floor() as usize);
        let (c1, r1) = ((c + 1).min(w - 1), (r + 1).min(h - 1));
        let (fu, fv) = (u - c as f64, v - r as f64);
        let at = |r: usize, c: usize| {
            let d2 = self.d.squared_at(r, c);
            (if d2 as u64 > self.d.bound() {
                1e9
            } else {
                (d2 as f32).sqrt()
            }) as f64
        };
        (at(r, c) * (1.0 - fu) + at(r, c1) * fu) * (1.0 - fv)
            + (at(r1, c) * (1.0 - fu) + at(r1, c1) * fu) * fv
    }
}

/// The squared distance [`edt`] gives where there is no `true` pixel at all.
const FAR: u32 = u32::MAX;

/// The exact squared Euclidean distance in px² from every pixel to the nearest `true` pixel
/// ([`FAR`] when there is none): the same values as [`crate::raster::squared_edt`] (a test
/// checks it), computed faster for binary masks: the column pass is two linear scans (the
/// 1-D distance to the nearest feature), the row pass the lower [`crate::raster::Envelope`] of
/// parabolas with exact `i64` arithmetic (values stay below 2^62 for rasters under 2^20 px a side).
fn edt(features: &Array2<bool>) -> Array2<u32> {
    use crate::raster::{Envelope, Ties};
    use rayon::prelude::*;
    let (h, w) = features.dim();
    let mut out = Array2::from_elem((h, w), FAR);
    if h == 0 || w == 0 {
        return out;
    }
    // vertical distance to the nearest feature in the column, FAR if none
    let mut g = vec![FAR; h * w];
    let mut last = vec![i64::MIN; w];
    for r in 0..h {
        for c in 0..w {
            if features[[r, c]] {
                last[c] = r as i64;
            }
            if last[c] != i64::MIN {
                g[r * w + c] = (r as i64 - last[c]) as u32;
            }
        }
    }
    last.fill(i64::MIN);
    for r in (0..h).rev() {
        for c in 0..w {
            if features[[r, c]] {
                last[c] = r as i64;
            }
            if last[c] != i64::MIN {
                let d = (last[c] - r as i64) as u32;
                let e = &mut g[r * w + c];
                *e = (*e).min(d);
            }
        }
    }
    let slice = out.as_slice_mut().expect("standard layout");
    slice.par_chunks_mut(w).zip(g.par_chunks(w)).for_each_init(
        || Envelope::with_capacity(w),
        |env, (out, g)| {
            let f = |q: usize| (g[q] != FAR).then(|| (g[q] as i64) * (g[q] as i64));
            if !env.build(w, f) {
                return;
            }
            env.for_each_lowest(w, Ties::Left, |x, q| {
                let dx = x.abs_diff(q) as u64;
                let gq = g[q] as u64;
                out[x] = (dx * dx + gq * gq).min(FAR as u64 - 1) as u32;
            });
        },
    );
    out
}

/// A mask as an image: black (`true`, raised) on white.
pub fn mask_image(mask: &Array2<bool>) -> Image {
    let (h, w) = mask.dim();
    let mut flat = vec![1.0f32; h * w * 3];
    for (px, &m) in flat.chunks_exact_mut(3).zip(mask.iter()) {
        if m {
            px.fill(0.0);
        }
    }
    let rgb = Array3::from_shape_vec((h, w, 3), flat).expect("shape matches");
    Image { rgb, alpha: None }
}

/// A layer without its pieces (8-connected) shorter than `stub_px`, the longer side of
/// their bounding box: what fills and clipping leave of a line, which a finger reads as a
/// dot, not a line (and which, a disk or two across, measures thinner than the line).
pub fn without_stubs(mut c: Canvas, stub_px: f64) -> Canvas {
    let (labels, n) = crate::raster::components(&c.mask);
    if n == 0 {
        return c;
    }
    let mut bbox = vec![[usize::MAX, usize::MAX, 0, 0]; n as usize];
    for ((y, x), &l) in labels.indexed_iter() {
        if l != crate::raster::NO_PIXEL {
            let b = &mut bbox[l as usize];
            *b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
        }
    }
    let stub: Vec<bool> = bbox
        .iter()
        .map(|b| (((b[2] - b[0]).max(b[3] - b[1]) + 1) as f64) < stub_px)
        .collect();
    for (m, &l) in c.mask.iter_mut().zip(labels.iter()) {
        if l != crate::raster::NO_PIXEL && stub[l as usize] {
            *m = false;
        }
    }
    c
}

/// A dot texture without the dots the clip cut into (8-connected pieces under `share` of a
/// whole dot of `dot_px` across): a finger counts a piece of a dot as a dot out of place,
/// and its centre, pulled toward the next dot, measures a gap under the rule's.
pub fn without_partial_dots(mut c: Canvas, dot_px: f64, share: f64) -> Canvas {
    let (labels, n) = crate::raster::components(&c.mask);
    if n == 0 {
        return c;
    }
    let mut area = vec![0usize; n as usize];
    for &l in labels.iter() {
        if l != crate::raster::NO_PIXEL {
            area[l as usize] += 1;
        }
    }
    let whole = std::f64::consts::PI * (dot_px / 2.0).powi(2);
    for (m, &l) in c.mask.iter_mut().zip(labels.iter()) {
        if l != crate::raster::NO_PIXEL && (area[l as usize] as f64) < share * whole {
            *m = false;
        }
    }
    c
}

/// Keeps only the raised pixels that belong to a raised 2 x 2 block: the one-pixel nib a
/// round cap rasterises to where its end falls between pixel centres goes (a tracer turns
/// it into a long taper thinner than the line, which the laser's rules reject), and so do
/// one-pixel diagonal bridges; anything two pixels wide or more is unchanged.
pub fn without_nibs(mut c: Canvas) -> Canvas {
    let m = &c.mask;
    let (h, w) = m.dim();
    if h < 2 || w < 2 {
        c.mask.fill(false);
        return c;
    }
    // blocks[y][x]: the 2 x 2 block with top-left (y, x) is all raised
    let mut keep = Array2::from_elem((h, w), false);
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            if m[[y, x]] && m[[y, x + 1]] && m[[y + 1, x]] && m[[y + 1, x + 1]] {
                keep[[y, x]] = true;
                keep[[y, x + 1]] = true;
                keep[[y + 1, x]] = true;
                keep[[y + 1, x + 1]] = true;
            }
        }
    }
    c.mask = keep;
    c
}

/// A morphological opening by a disk of `radius` px (what a disk of that size cannot reach
/// inside the raised pixels is removed), after which the raised pixels next to what it kept
/// (8-neighbours) come back: the square corners of a line's cut end, which the disk rounds
/// off into a one-pixel step that a tracer reads as the line's edge and so draws the whole
/// line half a pixel thinner. Slivers the disk removed whole stay removed.
pub fn opened(c: Canvas, radius: f64) -> Canvas {
    if radius <= 0.0 {
        return c;
    }
    let mut eroded = c.clone();
    eroded.paint(&c.inner_outline(radius), false);
    let mut o = eroded.grown(radius);
    o.keep_within(&c);
    let kept = o.reframed(c.window());
    let (h, w) = kept.mask.dim();
    let mut out = c;
    for y in 0..h {
        for x in 0..w {
            if !out.mask[[y, x]] || kept.mask[[y, x]] {
                continue;
            }
            let near = (y.saturating_sub(1)..(y + 2).min(h))
                .any(|yy| (x.saturating_sub(1)..(x + 2).min(w)).any(|xx| kept.mask[[yy, xx]]));
            out.mask[[y, x]] = near;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::{squared_edt, NO_FEATURE};

    #[test]
    fn papers_and_fit_respect_margins() {
        let p = Paper::named("braille", false, 12.7).unwrap();
        assert_eq!((p.width_mm, p.height_mm), (279.4, 292.1));
        assert_eq!(p.pixels(10.0), (2794, 2921));
        let l = Paper::named("tabloid", true, 10.0).unwrap();
        assert_eq!((l.width_mm, l.height_mm), (431.8, 279.4));
        assert!(Paper::named("a3", false, 10.0).is_err());
        assert!(Paper::named("a4", false, 120.0).is_err());
        // a wide drawing: limited by the width, centred vertically
        let f = p.fit([-10.0, -1.0, 30.0, 3.0]).unwrap();
        let (a, b) = (f.apply(-10.0, 3.0), f.apply(30.0, -1.0));
        assert!((a[0] - 12.7).abs() < 1e-9 && (b[0] - (279.4 - 12.7)).abs() < 1e-9);
        assert!(a[1] > 12.7 && b[1] < 292.1 - 12.7);
        assert!(((a[1] + b[1]) / 2.0 - 292.1 / 2.0).abs() < 1e-9);
        // a tall one: limited by the height
        let f = p.fit([0.0, 0.0, 1.0, 10.0]).unwrap();
        assert!((f.apply(0.0, 10.0)[1] - 12.7).abs() < 1e-9);
        assert!((f.apply(0.0, 0.0)[1] - (292.1 - 12.7)).abs() < 1e-9);
        let back = Paper::from_json(&p.to_json()).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn print_size_must_be_the_paper() {
        let p = Paper::named("letter", false, 12.7).unwrap();
        assert!(p.check_print(None).is_ok());
        let ok = PrintSize {
            width_mm: Some(215.9),
            height_mm: Some(279.4),
        };
        assert!(p.check_print(Some(ok)).is_ok());
        let bad = PrintSize {
            width_mm: Some(200.0),
            height_mm: None,
        };
        let e = p.check_print(Some(bad)).unwrap_err().message;
        assert!(e.contains("width_mm = 215.9"), "{e}");
    }

    fn canvas(w: i64, h: i64) -> Canvas {
        Canvas::new(
            1.0,
            Window {
                col0: 0,
                row0: 0,
                col1: w,
                row1: h,
            },
        )
    }

    #[test]
    fn polygon_fill_is_exact_and_even_odd() {
        // a 10 x 6 rectangle from (2, 3): exactly its 60 pixel centres
        let mut c = canvas(20, 20);
        let rect = |x0: f64, y0: f64, x1: f64, y1: f64| vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
        c.fill_polygon(&[rect(2.0, 3.0, 12.0, 9.0)], true);
        assert_eq!(c.count(), 60);
        assert!(c.get(2, 3) && c.get(11, 8) && !c.get(12, 8) && !c.get(11, 9));
        // erasing a frame with a hole keeps only what lies in the hole
        c.fill_polygon(&[rect(0.0, 0.0, 20.0, 20.0), rect(5.0, 5.0, 15.0, 15.0)], false);
        assert_eq!(c.count(), (12 - 5) * (9 - 5));
        assert!(c.get(5, 5) && !c.get(4, 5));
        // two triangles of a square cover it once each, the union is the square
        let mut t = canvas(20, 20);
        t.fill_triangle([[1.0, 1.0], [9.0, 1.0], [9.0, 9.0]], true);
        let n1 = t.count();
        t.fill_triangle([[1.0, 1.0], [9.0, 9.0], [1.0, 9.0]], true);
        assert_eq!(t.count(), 64);
        let mut u = canvas(20, 20);
        u.fill_triangle([[1.0, 1.0], [9.0, 9.0], [1.0, 9.0]], true);
        assert_eq!(n1 + u.count(), 64, "shared diagonal covered once");
        // the triangle fill agrees with the polygon fill
        let mut p = canvas(20, 20);
        p.fill_polygon(&[vec![[1.3, 0.7], [17.2, 4.1], [6.6, 18.9]]], true);
        let mut q = canvas(20, 20);
        q.fill_triangle([[1.3, 0.7], [17.2, 4.1], [6.6, 18.9]], true);
        assert_eq!(p, q);
    }

    #[test]
    fn strokes_cover_centres_within_half_width() {
        let mut c = canvas(40, 40);
        let pts = [[3.3, 4.1], [30.2, 12.7], [8.9, 35.0]];
        c.stroke_polyline(&pts, true, 5.0, true);
        // brute force: distance from each pixel centre to each segment
        let seg = |p: [f64; 2], a: [f64; 2], b: [f64; 2]| {
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
        };
        let mut wrong = 0;
        for r in 0..40 {
            for col in 0..40 {
                let p = [col as f64 + 0.5, r as f64 + 0.5];
                let d = (0..3)
                    .map(|i| seg(p, pts[i], pts[(i + 1) % 3]))
                    .fold(f64::INFINITY, f64::min);
                if (d <= 2.5 - 1e-9 && !c.get(col, r)) || (d > 2.5 + 1e-9 && c.get(col, r)) {
                    wrong += 1;
                }
            }
        }
        assert_eq!(wrong, 0);
    }

    #[test]
    fn fast_edt_equals_the_raster_edt() {
        let shapes = [
            (1, 1, 2),
            (7, 1, 3),
            (1, 9, 3),
            (37, 53, 20),
            (64, 64, 200),
            (50, 80, 0),
        ];
        for m in crate::raster::tests::random_masks(12345, &shapes, 1) {
            let want = squared_edt(&m).mapv(|d| if d == NO_FEATURE { FAR } else { d as u32 });
            assert_eq!(edt(&m), want, "{:?}", m.dim());
        }
    }

    #[test]
    fn outline_grow_and_cut() {
        let mut c = canvas(60, 60);
        c.fill_polygon(
            &[vec![[10.0, 10.0], [50.0, 10.0], [50.0, 50.0], [10.0, 50.0]]],
            true,
        );
        let o = c.inner_outline(4.0);
        // a 40 x 40 square with a 4 px ring: 40² - 32²
        assert_eq!(o.count(), 40 * 40 - 32 * 32);
        let g = c.grown(3.0);
        assert!(g.get(7, 30) && !g.get(6, 30) && g.get(52, 30) && !g.get(53, 30));
        let mut lines = canvas(60, 60);
        lines.stroke_polyline(&[[0.0, 30.5], [60.0, 30.5]], false, 1.0, true);
        // the one-EDT version agrees
        let (o2, g2) = c.outline_and_grown(4.0, 3.0);
        assert_eq!(o2, o);
        assert_eq!(g2, g);
        let mut blob = canvas(60, 60);
        blob.fill_polygon(
            &[vec![
                [8.3, 11.0],
                [47.5, 5.2],
                [52.0, 44.4],
                [30.0, 20.0],
                [12.2, 50.1],
            ]],
            true,
        );
        let (o3, g3) = blob.outline_and_grown(2.5, 7.5);
        assert_eq!(g3, blob.grown(7.5), "outside the shape the distances are exact");
        let o4 = blob.inner_outline(2.5);
        let differ = o3.mask.iter().zip(o4.mask.iter()).filter(|(a, b)| a != b).count();
        assert!(
            differ * 20 < o4.count(),
            "{differ} of {} outline pixels differ",
            o4.count()
        );
        lines.cut_around(&c, 3.0);
        let d = lines.min_distance(&c).unwrap();
        assert!(d > 3.0 && d <= 4.0, "{d}");
        assert_eq!(lines.count(), 60 - 40 - 2 * 3);
    }
}

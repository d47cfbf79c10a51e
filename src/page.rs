//! The report page: one self-contained HTML file with the node graph drawn as SVG and, per
//! node, its kind, parameters, status, time and a view of every output, plus the image files
//! it shows beside it. `stylfab report` writes it to a directory; `stylfab watch --serve`
//! serves it from memory and pushes updates to the browser.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write;
use std::path::Path;
use std::sync::Arc;

use stylfab_nodes::api::{PixelScale, Value};

use crate::diag::Diagnostics;
use crate::exec::{NodeRun, RunResult, Status};
use crate::export;
use crate::graph::Graph;

/// The page's main file.
pub const INDEX: &str = "index.html";

/// Data values shown as text are cut after this many bytes.
const MAX_JSON_BYTES: usize = 200_000;

/// The files of a page: `index.html` and the images it shows, by file name.
#[derive(Clone, Debug, Default)]
pub struct Page {
    pub files: BTreeMap<String, Arc<Vec<u8>>>,
}

impl Page {
    /// Writes every file into `dir` atomically.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        for (name, bytes) in &self.files {
            crate::store::write_atomic(&dir.join(name), bytes)?;
        }
        Ok(())
    }
}

/// Encoded image files by content hash, so that a re-rendered page only encodes the
/// outputs that changed.
#[derive(Default)]
pub struct Encoder {
    done: HashMap<String, Arc<Vec<u8>>>,
}

impl Encoder {
    fn file(&mut self, key: &str, value: &Value) -> Arc<Vec<u8>> {
        self.done
            .entry(key.to_string())
            .or_insert_with(|| Arc::new(export::encode_file(value)))
            .clone()
    }
}

/// What a page shows.
pub struct PageInput<'a> {
    pub recipe: &'a Path,
    /// The last valid graph and its run, with values (`keep_values`).
    pub run: Option<(&'a Graph, &'a RunResult)>,
    /// Problems of the current recipe text, when it is invalid.
    pub problems: Option<&'a Diagnostics>,
    /// Another error that stopped the last run (the store, say).
    pub error: Option<String>,
    /// Counts the pages a session produced; the live page compares it to refresh.
    pub seq: u64,
    /// The number of the run shown (watch counts its runs).
    pub run_number: u64,
    /// Served by `watch --serve`: subscribe to `/events` and refresh in place.
    pub live: bool,
    /// What the page may edit (served by `watch --serve`): the scribble editor and the
    /// parameter controls.
    pub edit: Option<&'a crate::edit::Targets>,
}

/// Escapes text for HTML content and attribute values.
pub fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

fn status_word(s: &Status) -> &'static str {
    match s {
        Status::Ran => "ran",
        Status::Cached => "cached",
        Status::Failed => "failed",
        Status::Skipped => "skipped",
    }
}

/// The page title: the recipe's file name, the run number and its counts.
pub fn title(input: &PageInput<'_>) -> String {
    let name = input.recipe.file_name().map_or_else(
        || input.recipe.display().to_string(),
        |n| n.to_string_lossy().to_string(),
    );
    let state = if input.problems.is_some() {
        "invalid".to_string()
    } else if let Some((_, r)) = input.run {
        let failed = r.count(Status::Failed) + r.count(Status::Skipped);
        if failed > 0 {
            format!(
                "{} ran, {} cached, {failed} failed",
                r.count(Status::Ran),
                r.count(Status::Cached)
            )
        } else {
            format!("{} ran, {} cached", r.count(Status::Ran), r.count(Status::Cached))
        }
    } else {
        "running".to_string()
    };
    format!("{name} · run {} · {state} · stylfab", input.run_number)
}

/// Renders the page and the image files it refers to.
pub fn render(input: &PageInput<'_>, encoder: &mut Encoder) -> Page {
    let mut files = BTreeMap::new();
    let mut body = String::new();
    let _ = write!(
        body,
        "<header><h1>{}</h1>",
        esc(&input.recipe.display().to_string())
    );
    if let Some((_, r)) = input.run {
        let _ = write!(
            body,
            "<p class=\"summary\" id=\"summary\">run {}: {} nodes, {} ran, {} cached, {} failed, {} skipped in {:.0} ms</p>",
            input.run_number,
            r.nodes.len(),
            r.count(Status::Ran),
            r.count(Status::Cached),
            r.count(Status::Failed),
            r.count(Status::Skipped),
            r.total_ms
        );
    }
    body.push_str("</header>\n");
    if let Some(d) = input.problems {
        let _ = writeln!(
            body,
            "<section class=\"problems\" id=\"problems\"><h2>The recipe is invalid: {} problem{}</h2><pre>{}</pre>{}</section>",
            d.0.len(),
            if d.0.len() == 1 { "" } else { "s" },
            esc(&d.to_string()),
            if input.run.is_some() {
                "<p>Below: the last good run.</p>"
            } else {
                ""
            }
        );
    }
    if let Some(e) = &input.error {
        let _ = writeln!(
            body,
            "<section class=\"problems\" id=\"run-error\"><h2>The run stopped</h2><pre>{}</pre></section>",
            esc(e)
        );
    }
    if input.run.is_none() && input.problems.is_none() && input.error.is_none() {
        body.push_str("<p class=\"summary\" id=\"summary\">running…</p>\n");
    }
    if let Some((graph, result)) = input.run {
        let failures: Vec<&NodeRun> = result
            .nodes
            .iter()
            .filter(|n| n.status == Status::Failed)
            .collect();
        if !failures.is_empty() {
            body.push_str("<section class=\"problems\" id=\"failures\"><h2>Failed nodes</h2><ul>");
            for n in failures {
                let _ = write!(
                    body,
                    "<li><a href=\"#node-{0}\">{0}</a> ({1}): {2}</li>",
                    esc(&n.name),
                    esc(&n.kind),
                    esc(n.error.as_deref().unwrap_or(""))
                );
            }
            body.push_str("</ul></section>\n");
        }
        body.push_str("<section class=\"graph\">");
        body.push_str(&graph_svg(graph, result));
        body.push_str("</section>\n<section class=\"nodes\">\n");
        for i in 0..graph.nodes.len() {
            node_html(
                &mut body,
                &mut files,
                encoder,
                graph,
                result,
                i,
                input.live,
                input.edit.is_some(),
            );
        }
        body.push_str("</section>\n");
    }
    let title = title(input);
    // the editor is on every page of an editing session, from the first: a refresh
    // replaces only the root, so a script missing from the first page would never run
    let (editor, edit_style, edit_script) = match input.edit {
        Some(targets) => {
            let (shell, config) = crate::edit::ui::shell(input.run, targets);
            body.push_str(&config);
            (shell, crate::edit::ui::STYLE, crate::edit::ui::SCRIPT)
        }
        None => (String::new(), "", ""),
    };
    let script = if input.live { LIVE_SCRIPT } else { "" };
    let html = format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
<title>{}</title><style>{STYLE}{edit_style}</style></head>\n<body>\n{editor}<div id=\"root\" data-seq=\"{}\">\n{body}</div>\n\
<div id=\"lightbox\" hidden><img alt=\"\"></div>\n<script>{LIGHTBOX_SCRIPT}{edit_script}{script}</script>\n</body></html>\n",
        esc(&title),
        input.seq
    );
    files.insert(INDEX.to_string(), Arc::new(html.into_bytes()));
    // forget encodings the page no longer uses
    encoder
        .done
        .retain(|_, bytes| files.values().any(|f| Arc::ptr_eq(f, bytes)));
    Page { files }
}

#[allow(clippy::too_many_arguments)]
fn node_html(
    body: &mut String,
    files: &mut BTreeMap<String, Arc<Vec<u8>>>,
    encoder: &mut Encoder,
    graph: &Graph,
    result: &RunResult,
    i: usize,
    live: bool,
    edit: bool,
) {
    let node = &graph.nodes[i];
    let run = &result.nodes[i];
    let status = status_word(&run.status);
    let time = match run.status {
        Status::Ran => format!(" in {:.1} ms", run.ms),
        _ => String::new(),
    };
    let _ = write!(
        body,
        "<article class=\"node status-{status}\" id=\"node-{0}\" data-node=\"{0}\" data-status=\"{status}\">\n\
<h2>{0} <span class=\"kind\">{1}</span> <span class=\"status\">{status}{time}</span></h2>\n<p class=\"doc\">{2}</p>\n",
        esc(&node.name),
        esc(node.kind.name),
        esc(node.kind.doc)
    );
    if let Some(e) = &run.error {
        let _ = writeln!(body, "<p class=\"error\">{}</p>", esc(e));
    }
    for w in &run.warnings {
        let _ = writeln!(body, "<p class=\"warning\">{}</p>", esc(w));
    }
    if !node.inputs.is_empty() {
        body.push_str("<p class=\"inputs\">inputs: ");
        let parts: Vec<String> = node
            .inputs
            .iter()
            .map(|w| {
                let up = &graph.nodes[w.node];
                format!(
                    "{} ← <a href=\"#node-{}\">{}.{}</a>",
                    esc(w.port),
                    esc(&up.name),
                    esc(&up.name),
                    esc(w.output)
                )
            })
            .collect();
        body.push_str(&parts.join(", "));
        body.push_str("</p>\n");
    }
    if !node.kind.params.is_empty() {
        body.push_str("<table class=\"params\">\n");
        for spec in node.kind.params {
            let value = node.params.get(spec.name);
            let auto = matches!(spec.default, stylfab_nodes::api::Default::Auto);
            // an unset automatic parameter: shown only to be edited
            if value.is_none() && !(edit && auto && crate::edit::editable_type(&spec.ty)) {
                continue;
            }
            let default = spec.default_value();
            let changed = default.as_ref() != value;
            let default_text = match &default {
                Some(d) if changed => format!("default {d}"),
                Some(_) if node.explicit.contains(spec.name) => "set to the default".to_string(),
                Some(_) => "default".to_string(),
                None if matches!(spec.default, stylfab_nodes::api::Default::Auto) => {
                    "default auto".to_string()
                }
                None => "required".to_string(),
            };
            let unit = if spec.unit.is_empty() {
                String::new()
            } else {
                format!(" <span class=\"unit\">[{}]</span>", esc(spec.unit))
            };
            let control = if edit {
                crate::edit::ui::control(&node.name, spec, value, node.explicit.contains(spec.name))
                    .map(|c| format!("<td class=\"edit\">{c}</td>"))
                    .unwrap_or_default()
            } else {
                String::new()
            };
            let _ = writeln!(
                body,
                "<tr class=\"{}\" data-param=\"{}\" title=\"{}\"><th>{}{}</th><td class=\"value\">{}{unit}</td><td class=\"default\">{}</td>{control}</tr>",
                if changed { "changed" } else { "unchanged" },
                esc(spec.name),
                esc(spec.doc),
                if changed { "● " } else { "" },
                esc(spec.name),
                esc(&value.map_or_else(|| "auto".to_string(), |v| v.to_string())),
                esc(&default_text)
            );
        }
        body.push_str("</table>\n");
    }
    body.push_str("<div class=\"outputs\">\n");
    let values = result.values.get(i).and_then(|v| v.as_ref());
    for (p, spec) in node.kind.outputs.iter().enumerate() {
        let hash = run.outputs.get(spec.name);
        let value = values.and_then(|v| v.get(spec.name));
        let _ = write!(
            body,
            "<figure class=\"output\" data-port=\"{}\" data-type=\"{}\">",
            esc(spec.name),
            spec.ty
        );
        match (value, hash) {
            (Some(v), Some(hash)) => output_html(
                body,
                files,
                encoder,
                graph,
                &node.name,
                spec.name,
                p == 0,
                v,
                hash,
                live,
            ),
            _ => {
                let _ = write!(
                    body,
                    "<p class=\"missing\">no value ({})</p><figcaption>{} · {}</figcaption>",
                    status,
                    esc(spec.name),
                    spec.ty
                );
            }
        }
        body.push_str("</figure>\n");
    }
    body.push_str("</div>\n</article>\n");
}

/// A mask's area on the print: mm², share of the image in %, pixels and px/mm.
fn mask_area<'m>(dim: (usize, usize), cells: impl Iterator<Item = &'m bool>, graph: &Graph) -> String {
    let (h, w) = dim;
    let count = cells.filter(|&&b| b).count();
    let scale = PixelScale::for_raster(graph.print, w, h);
    let mm2 = count as f64 / (scale.px_per_mm * scale.px_per_mm);
    let share = 100.0 * count as f64 / (w * h).max(1) as f64;
    format!(
        "<span class=\"area\" data-mm2=\"{mm2:.3}\">{mm2:.1} mm²</span> ({share:.1}% of the image, {count} px at {:.2} px/mm)",
        scale.px_per_mm
    )
}

/// The `src` of a page file: the live page names the content so a browser never shows a
/// stale image.
pub(crate) fn src(name: &str, hash: &str, live: bool) -> String {
    if live {
        format!("{name}?v={}", &hash[..hash.len().min(16)])
    } else {
        name.to_string()
    }
}

fn img(body: &mut String, src: &str, alt: &str) {
    let _ = write!(
        body,
        "<img class=\"map\" src=\"{}\" alt=\"{}\" title=\"click to enlarge\">",
        esc(src),
        esc(alt)
    );
}

#[allow(clippy::too_many_arguments)]
fn output_html(
    body: &mut String,
    files: &mut BTreeMap<String, Arc<Vec<u8>>>,
    encoder: &mut Encoder,
    graph: &Graph,
    node: &str,
    port: &str,
    is_default: bool,
    value: &Value,
    hash: &str,
    live: bool,
) {
    let name = export::file_name(node, port, is_default, value);
    let alt = format!("{node}.{port}");
    let mut caption = format!("{} · {}", esc(port), value.port_type());
    if let Some((w, h)) = value.raster_size() {
        let _ = write!(caption, " · {w}×{h} px");
    }
    match value {
        Value::Image(_) | Value::Map(_) | Value::Mask(_) | Value::Labels(_) => {
            files.insert(name.clone(), encoder.file(hash, value));
            img(body, &src(&name, hash, live), &alt);
            if let Value::Mask(m) = value {
                let _ = write!(caption, " · {}", mask_area(m.dim(), m.iter(), graph));
            }
            if let Value::Labels(l) = value {
                let _ = write!(caption, " · {} regions", l.regions());
                if !l.names.is_empty() {
                    caption.push_str("<span class=\"legend\">");
                    for (k, n) in l.names.iter().enumerate() {
                        let [r, g, b] = l
                            .colors
                            .get(k)
                            .copied()
                            .unwrap_or_else(|| export::fallback_color(k));
                        let _ = write!(
                            caption,
                            " <span class=\"chip\" style=\"background:#{r:02x}{g:02x}{b:02x}\"></span>{}",
                            esc(n)
                        );
                    }
                    caption.push_str("</span>");
                }
            }
        }
        Value::Layers(layers) => {
            // the preview and one mask per layer, in the folder `--out` writes
            let preview = format!("{name}/preview.png");
            files.insert(preview.clone(), encoder.file(hash, value));
            img(body, &src(&preview, hash, live), &alt);
            let _ = write!(caption, " · {} layers", layers.len());
            body.push_str("<ol class=\"layers\">");
            for l in layers {
                let file = format!("{name}/{}.png", l.name);
                let key = format!("{hash}/{}", l.name);
                files.insert(file.clone(), encoder.file(&key, &Value::Mask(l.mask.clone())));
                let _ = write!(body, "<li class=\"layer\" data-layer=\"{}\">", esc(&l.name));
                img(body, &src(&file, hash, live), &format!("{alt} {}", l.name));
                let meta = if l.meta.is_null() {
                    String::new()
                } else {
                    format!(" <code>{}</code>", esc(&l.meta.to_string()))
                };
                let _ = write!(
                    body,
                    "<span><b>{}</b> · {}{meta}</span></li>",
                    esc(&l.name),
                    mask_area(l.mask.dim(), l.mask.iter(), graph)
                );
            }
            body.push_str("</ol>");
        }
        Value::Vector(svg) => {
            let _ = write!(body, "<div class=\"svg\">{}</div>", inline_svg(svg));
        }
        Value::Document(d) => {
            files.insert(name.clone(), encoder.file(hash, value));
            match d.extension.as_str() {
                "png" | "jpg" | "jpeg" | "gif" | "webp" => img(body, &src(&name, hash, live), &alt),
                "svg" => {
                    let _ = write!(
                        body,
                        "<div class=\"svg\">{}</div>",
                        inline_svg(&String::from_utf8_lossy(&d.bytes))
                    );
                }
                _ => {}
            }
            let _ = write!(
                caption,
                " · {} · {:.1} kB · <a href=\"{}\" download=\"{}\">{}</a>",
                esc(&d.extension),
                d.bytes.len() as f64 / 1000.0,
                esc(&src(&name, hash, live)),
                esc(&name),
                esc(&name)
            );
        }
        Value::Mesh(m) => {
            files.insert(name.clone(), encoder.file(hash, value));
            let _ = write!(
                caption,
                " · {} vertices, {} triangles, parts: {} · <a href=\"{}\" download=\"{}\">{}</a>",
                m.vertices.len(),
                m.triangles.len(),
                esc(&m.part_names.join(", ")),
                esc(&src(&name, hash, live)),
                esc(&name),
                esc(&name)
            );
        }
        Value::Data(d) => {
            let swatches = palette(d);
            if let Some(swatches) = &swatches {
                body.push_str("<div class=\"palette\">");
                for (hex, label) in swatches {
                    let _ = write!(
                        body,
                        "<div class=\"swatch\"><span class=\"chip\" style=\"background:{0}\"></span><code>{0}</code>{1}</div>",
                        esc(hex),
                        label.as_ref().map(|l| format!(" {}", esc(l))).unwrap_or_default()
                    );
                }
                body.push_str("</div><details><summary>JSON</summary>");
            }
            let mut text = serde_json::to_string_pretty(d).expect("json serializes");
            if text.len() > MAX_JSON_BYTES {
                let mut cut = MAX_JSON_BYTES;
                while !text.is_char_boundary(cut) {
                    cut -= 1;
                }
                text.truncate(cut);
                text.push_str("\n… (cut; the whole value is in the --out file)");
            }
            let _ = write!(body, "<pre class=\"json\">{}</pre>", esc(&text));
            if swatches.is_some() {
                body.push_str("</details>");
            }
        }
    }
    let _ = write!(body, "<figcaption>{caption}</figcaption>");
}

/// Swatches of a palette: a Data value with a `colors` array of `{"hex": ...}` objects,
/// each with an optional `name`.
fn palette(d: &serde_json::Value) -> Option<Vec<(String, Option<String>)>> {
    let colors = d.get("colors")?.as_array()?;
    if colors.is_empty() {
        return None;
    }
    colors
        .iter()
        .map(|c| {
            let hex = c.get("hex")?.as_str()?;
            let valid =
                hex.len() == 7 && hex.starts_with('#') && hex[1..].chars().all(|c| c.is_ascii_hexdigit());
            valid.then(|| {
                let name = c.get("name").and_then(|n| n.as_str()).map(str::to_string);
                (hex.to_string(), name)
            })
        })
        .collect()
}

/// An SVG document as an element to put inside HTML: without its XML declaration and
/// doctype, and without scripts.
fn inline_svg(svg: &str) -> String {
    let start = svg.find("<svg").unwrap_or(0);
    let svg = &svg[start..];
    if svg.contains("<script") {
        return format!("<pre>{}</pre>", esc("(an SVG with a script is not inlined)"));
    }
    svg.to_string()
}

/// The node graph as SVG: columns by topological depth (a node sits one column right of
/// its deepest input), rows within a column ordered by the mean row of the inputs.
pub fn graph_svg(graph: &Graph, result: &RunResult) -> String {
    const W: f64 = 160.0;
    const H: f64 = 44.0;
    const DX: f64 = 205.0;
    const DY: f64 = 64.0;
    const PAD: f64 = 12.0;
    let n = graph.nodes.len();
    let mut depth = vec![0usize; n];
    // nodes come after their inputs
    for (i, node) in graph.nodes.iter().enumerate() {
        depth[i] = node.inputs.iter().map(|w| depth[w.node] + 1).max().unwrap_or(0);
    }
    let layers = depth.iter().max().map_or(0, |d| d + 1);
    let mut row = vec![0.0f64; n];
    let mut columns: Vec<Vec<usize>> = vec![Vec::new(); layers];
    for (layer, column) in columns.iter_mut().enumerate() {
        let mut members: Vec<(f64, String, usize)> = (0..n)
            .filter(|&i| depth[i] == layer)
            .map(|i| {
                let ins = &graph.nodes[i].inputs;
                let bary = if ins.is_empty() {
                    f64::MAX
                } else {
                    ins.iter().map(|w| row[w.node]).sum::<f64>() / ins.len() as f64
                };
                (bary, graph.nodes[i].name.clone(), i)
            })
            .collect();
        members.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
        for (r, m) in members.iter().enumerate() {
            row[m.2] = r as f64;
            column.push(m.2);
        }
    }
    let rows = columns.iter().map(Vec::len).max().unwrap_or(1);
    let width = PAD * 2.0 + (layers.max(1) - 1) as f64 * DX + W;
    let height = PAD * 2.0 + (rows.max(1) - 1) as f64 * DY + H;
    let pos = |i: usize| (PAD + depth[i] as f64 * DX, PAD + row[i] * DY);
    let mut s = String::new();
    let _ = write!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"graph\" width=\"{width:.0}\" height=\"{height:.0}\" style=\"min-width:{:.0}px\" viewBox=\"0 0 {width:.0} {height:.0}\" role=\"img\" aria-label=\"the node graph\">\
<defs><marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"10\" refY=\"5\" markerWidth=\"7\" markerHeight=\"7\" orient=\"auto-start-reverse\"><path d=\"M0,0 L10,5 L0,10 z\" fill=\"#667\"/></marker></defs>",
        width * 0.6
    );
    for (i, node) in graph.nodes.iter().enumerate() {
        let mut seen = Vec::new();
        for w in &node.inputs {
            if seen.contains(&w.node) {
                continue;
            }
            seen.push(w.node);
            let (x0, y0) = pos(w.node);
            let (x1, y1) = pos(i);
            let (ax, ay) = (x0 + W, y0 + H / 2.0);
            let (bx, by) = (x1, y1 + H / 2.0);
            let mid = (ax + bx) / 2.0;
            let _ = write!(
                s,
                "<path class=\"edge\" d=\"M{ax:.1},{ay:.1} C{mid:.1},{ay:.1} {mid:.1},{by:.1} {bx:.1},{by:.1}\" fill=\"none\" stroke=\"#667\" stroke-width=\"1.3\" marker-end=\"url(#arrow)\"><title>{} → {}</title></path>",
                esc(&graph.nodes[w.node].name),
                esc(&node.name)
            );
        }
    }
    for (i, node) in graph.nodes.iter().enumerate() {
        let (x, y) = pos(i);
        let status = status_word(&result.nodes[i].status);
        let _ = write!(
            s,
            "<a href=\"#node-{0}\" class=\"gnode status-{status}\" data-node=\"{0}\"><rect x=\"{x:.1}\" y=\"{y:.1}\" width=\"{W}\" height=\"{H}\" rx=\"7\"/>\
<text x=\"{tx:.1}\" y=\"{ty1:.1}\" class=\"gname\">{0}</text><text x=\"{tx:.1}\" y=\"{ty2:.1}\" class=\"gkind\">{1} · {status}</text></a>",
            esc(&node.name),
            esc(node.kind.name),
            tx = x + W / 2.0,
            ty1 = y + 19.0,
            ty2 = y + 35.0,
        );
    }
    s.push_str("</svg>");
    s
}

const STYLE: &str = "
body{font:14px/1.4 system-ui,sans-serif;margin:0;background:#f6f5f2;color:#222}
#root{max-width:1200px;margin:0 auto;padding:12px 20px}
h1{font-size:20px;margin:8px 0}h2{font-size:16px;margin:4px 0}
.summary{color:#555;margin:0 0 8px}
.problems{background:#fde8e6;border:1px solid #e0a09a;border-radius:6px;padding:8px 12px;margin:10px 0}
.problems pre{white-space:pre-wrap;margin:4px 0}
svg.graph{max-width:100%;height:auto}
section.graph{overflow-x:auto;background:#fff;border:1px solid #ddd;border-radius:6px;padding:6px;margin:10px 0}
.gnode rect{fill:#eef1f6;stroke:#889;stroke-width:1.2}
.gnode.status-ran rect{fill:#dff3df;stroke:#4a9a4a}
.gnode.status-failed rect{fill:#f9d6d3;stroke:#c0392b}
.gnode.status-skipped rect{fill:#f6ecd5;stroke:#b08a30;stroke-dasharray:4 3}
.gname{font:600 13px system-ui,sans-serif;text-anchor:middle}
.gkind{font:11px system-ui,sans-serif;text-anchor:middle;fill:#555}
article.node{background:#fff;border:1px solid #ddd;border-left:5px solid #99a;border-radius:6px;padding:8px 12px;margin:10px 0}
article.status-ran{border-left-color:#4a9a4a}article.status-failed{border-left-color:#c0392b}
article.status-skipped{border-left-color:#b08a30}
.kind{font-weight:normal;color:#446;background:#eef;border-radius:4px;padding:0 5px}
.status{font-weight:normal;color:#666;font-size:13px}
.doc,.inputs{color:#555;margin:2px 0}
.error{color:#a02015;font-weight:600}.warning{color:#8a6500}
table.params{border-collapse:collapse;margin:6px 0}
table.params th{text-align:left;font-weight:normal;padding:1px 12px 1px 0}
table.params td{padding:1px 12px 1px 0}
tr.changed th,tr.changed td.value{font-weight:700;color:#1d4f91}
td.default{color:#888;font-size:12px}.unit{color:#888}
.outputs{display:flex;flex-wrap:wrap;gap:12px}
figure.output{margin:4px 0;max-width:100%}
figcaption{color:#555;font-size:12px}
img.map{max-width:320px;max-height:240px;border:1px solid #ccc;cursor:zoom-in;image-rendering:auto;background:#fff}
.layers{list-style:none;padding:0;display:flex;flex-wrap:wrap;gap:10px}
.layers img.map{max-width:160px;max-height:120px;display:block}
.svg{max-width:480px;border:1px solid #ccc;background:#fff}.svg svg{max-width:100%;height:auto}
pre.json{max-height:320px;overflow:auto;background:#f3f3f3;padding:6px;margin:0}
.palette{display:flex;flex-wrap:wrap;gap:8px}
.swatch{display:flex;align-items:center;gap:4px}
.chip{display:inline-block;width:22px;height:22px;border:1px solid #888;border-radius:3px;vertical-align:middle}
.legend .chip{width:12px;height:12px;margin-left:6px}
#lightbox{position:fixed;inset:0;background:rgba(0,0,0,.8);display:flex;align-items:center;justify-content:center;cursor:zoom-out}
#lightbox[hidden]{display:none}#lightbox img{max-width:96vw;max-height:96vh;background:#fff}
";

const LIGHTBOX_SCRIPT: &str = "
document.addEventListener('load',function(e){if(e.target.tagName==='IMG')e.target.dataset.loaded='1';},true);
document.addEventListener('click',function(e){
  var t=e.target,box=document.getElementById('lightbox');
  if(t.matches&&t.matches('img.map')){box.querySelector('img').src=t.src;box.hidden=false;}
  else if(box.contains(t)){box.hidden=true;}
});
";

/// Refreshes the page in place when the server says a new run is there.
const LIVE_SCRIPT: &str = "
(function(){
  var busy=false,want=0;
  function seq(){return +document.getElementById('root').dataset.seq;}
  function refresh(){
    if(busy||want<=seq())return;
    // a control being edited is not swept away: the refresh waits until it is left
    var a=document.activeElement;
    if(a&&a.closest&&a.closest('#root')&&/^(INPUT|SELECT|TEXTAREA)$/.test(a.tagName)){
      a.addEventListener('blur',function(){setTimeout(refresh,0);},{once:true});return;}
    busy=true;
    fetch('/?seq='+want,{cache:'no-store'}).then(function(r){return r.text();}).then(function(t){
      var doc=new DOMParser().parseFromString(t,'text/html');
      var root=doc.getElementById('root');
      if(root){document.getElementById('root').replaceWith(root);document.title=doc.title;
        document.dispatchEvent(new CustomEvent('stylfab:page'));}
    }).finally(function(){busy=false;if(want>seq())setTimeout(refresh,50);});
  }
  function connect(){
    var es=new EventSource('/events');
    document.dispatchEvent(new CustomEvent('stylfab:events',{detail:es}));
    es.onmessage=function(e){want=Math.max(want,+e.data);refresh();};
  }
  connect();
})();
";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup() {
        assert_eq!(esc("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
    }

    #[test]
    fn recognises_palettes() {
        let p = serde_json::json!({"colors": [{"hex": "#a0b0c0", "name": "sky"}, {"hex": "#000000"}]});
        assert_eq!(
            palette(&p),
            Some(vec![
                ("#a0b0c0".to_string(), Some("sky".to_string())),
                ("#000000".to_string(), None)
            ])
        );
        assert_eq!(palette(&serde_json::json!({"colors": [{"hex": "red"}]})), None);
        assert_eq!(palette(&serde_json::json!({"colors": []})), None);
        assert_eq!(palette(&serde_json::json!([1, 2])), None);
    }

    #[test]
    fn inlines_svg_without_prolog_or_scripts() {
        let svg = "<?xml version=\"1.0\"?>\n<!DOCTYPE svg>\n<svg xmlns=\"http://www.w3.org/2000/svg\"><path d=\"M0 0\"/></svg>";
        assert!(inline_svg(svg).starts_with("<svg"));
        assert!(!inline_svg("<svg><script>alert(1)</script></svg>").contains("<script"));
    }
}

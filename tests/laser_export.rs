//! `laser-export` checked with tools that are not ours: the SVG parsed and rendered by
//! resvg, the PDF rendered by poppler's `pdftoppm` (skipped with a message where it is not
//! installed; `.ci/run` installs it), both compared with the source mask at 0.1 mm
//! (intersection over union at least 0.99), and the physical sizes read back from the files
//! (SVG width/height in mm, PDF MediaBox in points, PNG pHYs in pixels per metre).
//!
//! The masks are real ones: Chelsea the cat (451 x 300 px) printed 150 mm wide on a
//! 200 x 150 mm block (the thesis' size, set: by default a block follows the print), (a) thresholded and cleaned through the engine at the photo's 3 px/mm
//! and (b) thresholded after a smooth 4x upsampling (12 px/mm). At 3 px/mm a smooth outline
//! and the mask's pixel staircase differ by 2-3% of the area (real potrace 1.16 scores the
//! same IoU as this tracer there, 0.973 and 0.979), so the 0.99 bound is checked on (b).

use std::process::Command;

use std::collections::BTreeMap;
use std::sync::Arc;

use ndarray::Array2;
use stylfab::exec;
use stylfab::filehash::FileHasher;
use stylfab::graph;
use stylfab::nodes::api::{Inputs, Length, ParamValue, Params, Value};
use stylfab::store::Store;

mod common;

use common::{files_with_extension, print_width, repo};

const BLOCK: [f64; 2] = [200.0, 150.0];
/// 0.1 mm per pixel.
const STEP: f64 = 0.1;

struct Export {
    mask: Array2<bool>,
    px_per_mm: f64,
    svg: String,
    pdf: Vec<u8>,
    png: Vec<u8>,
}

/// Runs the cat recipe with the given `laser-export` parameter lines.
fn export_recipe(extra: &str) -> Export {
    let dir = tempfile::tempdir().unwrap();
    let photo = repo().join("recipes/assets/skimage_chelsea_cat.png");
    let recipe = format!(
        r#"
[print]
width_mm = 150.0

[nodes.photo]
kind = "load-image"
path = {photo:?}

[nodes.gray]
kind = "grayscale"
image = "photo"

[nodes.soft]
kind = "gaussian-blur"
map = "gray"
sigma = 0.5

[nodes.dark]
kind = "threshold"
map = "soft"
level = 0.45
keep = "below"

[nodes.closed]
kind = "morphology"
mask = "dark"
operation = "close"
radius = 1.0

[nodes.carve]
kind = "morphology"
mask = "closed"
operation = "open"
radius = "2 px"

[nodes.cut]
kind = "laser-export"
mask = "carve"
registration = "none"
block_width_mm = 200.0
block_height_mm = 150.0
{extra}
"#
    );
    let path = dir.path().join("recipe.toml");
    std::fs::write(&path, recipe).unwrap();
    let g = graph::load(&path, &[], &FileHasher::new(None)).unwrap_or_else(|d| panic!("{d}"));
    let store = Store::open(&dir.path().join("cache")).unwrap();
    let opts = exec::Options {
        keep_values: true,
        ..Default::default()
    };
    let result = exec::run(&g, &store, &opts, None).unwrap();
    let value = |node: &str, port: &str| -> Value {
        let i = g.index(node).unwrap();
        assert!(
            result.nodes[i].error.is_none(),
            "{node}: {:?}",
            result.nodes[i].error
        );
        result.values[i].as_ref().expect("kept")[port].as_ref().clone()
    };
    let Value::Mask(mask) = value("carve", "mask") else {
        panic!("a mask")
    };
    let Value::Vector(svg) = value("cut", "svg") else {
        panic!("svg")
    };
    let Value::Document(pdf) = value("cut", "pdf") else {
        panic!("pdf")
    };
    let Value::Document(png) = value("cut", "png") else {
        panic!("png")
    };
    assert_eq!((pdf.extension.as_str(), png.extension.as_str()), ("pdf", "png"));
    let px_per_mm = mask.dim().1 as f64 / 150.0;
    assert!(px_per_mm > 2.9 && px_per_mm < 3.1);
    Export {
        mask,
        px_per_mm,
        svg,
        pdf: pdf.bytes,
        png: png.bytes,
    }
}

/// The cat upsampled 4x (bilinear), blurred (sigma 6 px) and thresholded, exported by the
/// node directly, 150 mm wide.
fn export_fine(extra: &[(&str, ParamValue)]) -> Export {
    let photo = repo().join("recipes/assets/skimage_chelsea_cat.png");
    let gray = image::open(photo).unwrap().to_luma8();
    let big = image::imageops::resize(&gray, 1804, 1200, image::imageops::FilterType::Triangle);
    let soft = image::imageops::blur(&big, 6.0);
    let mask = Array2::from_shape_fn((1200, 1804), |(y, x)| soft.get_pixel(x as u32, y as u32)[0] < 115);
    let kind = stylfab::nodes::find("laser-export").unwrap();
    let mut params: BTreeMap<String, ParamValue> = kind
        .params
        .iter()
        .filter_map(|p| Some((p.name.to_string(), p.default_value()?)))
        .collect();
    params.insert("spot_compensation".into(), ParamValue::Length(Length::mm(0.0)));
    params.insert("registration".into(), ParamValue::Choice("none".into()));
    params.insert("speckle_area".into(), ParamValue::Float(0.0));
    // the thesis' block (auto would be the print plus its margin)
    params.insert("block_width_mm".into(), ParamValue::Float(BLOCK[0]));
    params.insert("block_height_mm".into(), ParamValue::Float(BLOCK[1]));
    for (k, v) in extra {
        params.insert(k.to_string(), v.clone());
    }
    let inputs = Inputs::new(BTreeMap::from([("mask", Arc::new(Value::Mask(mask.clone())))]));
    let mut out = (kind.run)(&inputs, &Params::new(params), &print_width(150.0, 0)).unwrap();
    let (Some(Value::Vector(svg)), Some(Value::Document(pdf)), Some(Value::Document(png))) =
        (out.remove("svg"), out.remove("pdf"), out.remove("png"))
    else {
        panic!("outputs")
    };
    Export {
        mask,
        px_per_mm: 1804.0 / 150.0,
        svg,
        pdf: pdf.bytes,
        png: png.bytes,
    }
}

/// What should be black on the block at 0.1 mm: the print centred on the block, black where
/// the mask is (`black_is_mask`) or is not, mirrored left to right when asked.
fn expected(e: &Export, black_is_mask: bool, mirror: bool) -> Array2<bool> {
    let (h, w) = e.mask.dim();
    let print = [w as f64 / e.px_per_mm, h as f64 / e.px_per_mm];
    let origin = [(BLOCK[0] - print[0]) / 2.0, (BLOCK[1] - print[1]) / 2.0];
    let (nx, ny) = (
        (BLOCK[0] / STEP).round() as usize,
        (BLOCK[1] / STEP).round() as usize,
    );
    Array2::from_shape_fn((ny, nx), |(r, c)| {
        let mut x = (c as f64 + 0.5) * STEP;
        if mirror {
            x = BLOCK[0] - x;
        }
        let y = (r as f64 + 0.5) * STEP;
        let (px, py) = ((x - origin[0]) * e.px_per_mm, (y - origin[1]) * e.px_per_mm);
        if px < 0.0 || py < 0.0 || px >= w as f64 || py >= h as f64 {
            return false; // the margin: uncut wood, blank paper
        }
        e.mask[[py as usize, px as usize]] == black_is_mask
    })
}

fn iou(a: &Array2<bool>, b: &Array2<bool>) -> f64 {
    let (h, w) = (a.dim().0.min(b.dim().0), a.dim().1.min(b.dim().1));
    let (mut inter, mut union) = (0usize, 0usize);
    for y in 0..h {
        for x in 0..w {
            let (p, q) = (a[[y, x]], b[[y, x]]);
            inter += (p && q) as usize;
            union += (p || q) as usize;
        }
    }
    inter as f64 / union.max(1) as f64
}

/// The SVG rendered by resvg at 10 px per mm; black = more than half covered.
fn render_svg(svg: &str) -> Array2<bool> {
    let tree = resvg::usvg::Tree::from_str(svg, &resvg::usvg::Options::default()).expect("resvg parses it");
    let (nx, ny) = ((BLOCK[0] / STEP).round() as u32, (BLOCK[1] / STEP).round() as u32);
    let size = tree.size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(nx, ny).unwrap();
    let t = resvg::tiny_skia::Transform::from_scale(nx as f32 / size.width(), ny as f32 / size.height());
    resvg::render(&tree, t, &mut pixmap.as_mut());
    Array2::from_shape_fn((ny as usize, nx as usize), |(y, x)| {
        let p = pixmap.pixel(x as u32, y as u32).unwrap();
        p.alpha() > 127 && p.red() < 128
    })
}

/// The PDF's pages rendered by pdftoppm at 254 dpi (0.1 mm), or `None` without pdftoppm.
fn render_pdf(pdf: &[u8]) -> Option<Vec<Array2<bool>>> {
    if Command::new("pdftoppm").arg("-v").output().is_err() {
        eprintln!("pdftoppm not found (Debian package poppler-utils): PDF rendering check skipped");
        return None;
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cut.pdf");
    std::fs::write(&file, pdf).unwrap();
    let status = Command::new("pdftoppm")
        .args(["-r", "254", "-png", "-gray", "-aa", "yes", "-aaVector", "yes"])
        .arg(&file)
        .arg(dir.path().join("page"))
        .status()
        .unwrap();
    assert!(status.success());
    Some(
        files_with_extension(dir.path(), "png")
            .iter()
            .map(|p| {
                let img = image::open(p).unwrap().to_luma8();
                Array2::from_shape_fn((img.height() as usize, img.width() as usize), |(y, x)| {
                    img.get_pixel(x as u32, y as u32)[0] < 128
                })
            })
            .collect(),
    )
}

/// The numbers of the PDF's first MediaBox.
fn media_box(pdf: &[u8]) -> Vec<f64> {
    let text = String::from_utf8_lossy(pdf);
    let at = text.find("/MediaBox [").expect("a MediaBox") + "/MediaBox [".len();
    let end = at + text[at..].find(']').unwrap();
    text[at..end]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

/// The PNG's pHYs chunk: pixels per unit x, y and the unit (1 = metre).
fn phys(png: &[u8]) -> (u32, u32, u8) {
    let at = png.windows(4).position(|w| w == b"pHYs").expect("a pHYs chunk") + 4;
    let be = |i: usize| u32::from_be_bytes(png[i..i + 4].try_into().unwrap());
    (be(at), be(at + 4), png[at + 8])
}

/// The PNG sampled at 0.1 mm (nearest pixel).
fn png_at_step(png: &[u8]) -> Array2<bool> {
    let img = image::load_from_memory(png).unwrap().to_luma8();
    let (nx, ny) = (
        (BLOCK[0] / STEP).round() as usize,
        (BLOCK[1] / STEP).round() as usize,
    );
    let (sx, sy) = (img.width() as f64 / nx as f64, img.height() as f64 / ny as f64);
    Array2::from_shape_fn((ny, nx), |(r, c)| {
        let (x, y) = (((c as f64 + 0.5) * sx) as u32, ((r as f64 + 0.5) * sy) as u32);
        img.get_pixel(x, y)[0] < 128
    })
}

/// IoU of the SVG (resvg), the PNG and the PDF (pdftoppm, one page) with `want`.
fn ious(e: &Export, want: &Array2<bool>, what: &str) -> Vec<f64> {
    let mut out = vec![iou(&render_svg(&e.svg), want), iou(&png_at_step(&e.png), want)];
    if let Some(pages) = render_pdf(&e.pdf) {
        assert_eq!(pages.len(), 1);
        let d = pages[0].dim();
        assert!(
            (d.1 as i64 - 2000).abs() <= 1 && (d.0 as i64 - 1500).abs() <= 1,
            "{d:?}"
        );
        out.push(iou(&pages[0], want));
    }
    eprintln!("{what}: IoU at 0.1 mm, resvg / png / pdftoppm: {out:.4?}");
    out
}

#[test]
fn woodblock_files_match_the_mask_and_have_the_exact_size() {
    let e = export_fine(&[]);
    let want = expected(&e, false, true);
    assert!(
        want.iter().filter(|b| **b).count() > 100_000,
        "a real mask with carving in it"
    );

    // physical sizes
    assert!(
        e.svg
            .contains("width=\"200.000mm\" height=\"150.000mm\" viewBox=\"0 0 200.000 150.000\""),
        "{}",
        &e.svg[..400]
    );
    let mb = media_box(&e.pdf);
    assert_eq!(mb.len(), 4);
    assert_eq!(&mb[..2], &[0.0, 0.0]);
    assert!((mb[2] - 200.0 * 72.0 / 25.4).abs() < 1e-3, "{mb:?}");
    assert!((mb[3] - 150.0 * 72.0 / 25.4).abs() < 1e-3, "{mb:?}");
    assert_eq!(phys(&e.png), (17000, 17000, 1));
    let img = image::load_from_memory(&e.png).unwrap();
    assert_eq!((img.width(), img.height()), (3400, 2550));

    for v in ious(&e, &want, "woodblock, 12 px/mm") {
        assert!(v >= 0.99, "IoU {v}");
    }
    // unmirrored it would not match
    assert!(iou(&render_svg(&e.svg), &expected(&e, false, false)) < 0.9);
}

#[test]
fn tactile_files_match_the_mask_unmirrored() {
    // on the woodblock test's frame (tactile's own defaults are the print 1:1 at 300 dpi)
    let e = export_fine(&[
        ("purpose", ParamValue::Choice("tactile".into())),
        ("block_width_mm", ParamValue::Float(200.0)),
        ("block_height_mm", ParamValue::Float(150.0)),
        ("dpcm", ParamValue::Float(170.0)),
    ]);
    for v in ious(&e, &expected(&e, true, false), "tactile, 12 px/mm") {
        assert!(v >= 0.99, "IoU {v}");
    }
}

#[test]
fn a_pipeline_mask_at_the_photo_scale() {
    // through the engine at 3 px/mm: the staircase-versus-curve limit, as potrace's
    let e = export_recipe("spot_compensation = 0.0");
    for v in ious(&e, &expected(&e, false, true), "woodblock, 3 px/mm") {
        assert!(v >= 0.97, "IoU {v}");
    }
}

#[test]
fn spot_compensation_shrinks_the_carving_by_its_width() {
    // 0.05 mm less carving all round: the carved area drops by about perimeter x 0.05 mm
    let plain = export_recipe("spot_compensation = 0.0");
    let comp = export_recipe("spot_compensation = 0.05");
    let (a, b) = (render_svg(&plain.svg), render_svg(&comp.svg));
    let (na, nb) = (a.iter().filter(|v| **v).count(), b.iter().filter(|v| **v).count());
    assert!(nb < na, "{nb} vs {na}");
    // every pixel still carved was carved before (up to the renderer's edge pixels)
    let extra = b.iter().zip(a.iter()).filter(|(q, p)| **q && !**p).count();
    assert!(extra * 1000 < nb, "{extra} new carved pixels");
}

/// The printing plan of the golden cat chain, connected to the blocks' export, names files
/// that `--out` writes: every block's page of the PDF and layer of the SVG, and the jig.
#[test]
fn the_plan_names_the_files_the_export_writes() {
    let dir = tempfile::tempdir().unwrap();
    let chain = repo().join("tests/golden/blocks/chain.toml");
    let recipe = format!(
        r#"
extends = {chain:?}

[nodes.cut]
kind = "laser-export"
layers = "blocks"

[nodes.plan]
kind = "print-plan"
blocks = "blocks"
cut = "cut.checks"
"#
    );
    let path = dir.path().join("recipe.toml");
    std::fs::write(&path, recipe).unwrap();
    let g = graph::load(&path, &[], &FileHasher::new(None)).unwrap_or_else(|d| panic!("{d}"));
    let store = Store::open(&dir.path().join("cache")).unwrap();
    let opts = exec::Options {
        keep_values: true,
        ..Default::default()
    };
    let result = exec::run(&g, &store, &opts, None).unwrap();
    for (i, n) in result.nodes.iter().enumerate() {
        assert!(n.error.is_none(), "{}: {:?}", g.nodes[i].name, n.error);
    }
    let out = dir.path().join("out");
    stylfab::export::write_all(&out, &g, &result, None).unwrap();
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
    let checks: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("cut.checks.json")).unwrap()).unwrap();
    // 24 mm wide print, 5 mm margin: a 34 x 26 mm block, framed for the jig
    assert_eq!(checks["block_mm"], serde_json::json!([34.0, 26.0]));
    assert_eq!(checks["registration"], "marks-and-frame");
    assert_eq!(plan["cut_files"]["block_mm"], checks["block_mm"]);
    let pdf = std::fs::read(out.join(plan["cut_files"]["pdf"].as_str().unwrap())).unwrap();
    let pages = String::from_utf8_lossy(&pdf).matches("/Type /Page\n").count()
        + String::from_utf8_lossy(&pdf).matches("/Type /Page ").count();
    let svg = std::fs::read_to_string(out.join(plan["cut_files"]["svg"].as_str().unwrap())).unwrap();
    let blocks = plan["blocks"].as_array().unwrap();
    assert_eq!(pages, blocks.len());
    let mut named = 0;
    for step in plan["steps"].as_array().unwrap() {
        let Some(f) = step.get("cut_file") else { continue };
        named += 1;
        let page = f["pdf_page"].as_u64().unwrap() as usize;
        let at = blocks.iter().position(|b| b["block"] == step["block"]).unwrap();
        assert_eq!(page, at + 1, "{step}");
        assert!(
            svg.contains(&format!("<g id=\"{}\"", f["svg_layer"].as_str().unwrap())),
            "{f}"
        );
        assert!(
            out.join("blocks").join(step["file"].as_str().unwrap()).exists(),
            "{step}"
        );
        assert!(step["instruction"]
            .as_str()
            .unwrap()
            .contains(&format!("page {page} of cut.pdf.pdf")));
    }
    assert_eq!(named, blocks.len());
    let jig = std::fs::read_to_string(out.join(plan["cut_files"]["jig"].as_str().unwrap())).unwrap();
    assert!(jig.contains("width=\"59.000mm\" height=\"51.000mm\""), "{jig}");
    assert!(plan["steps"][0]["instruction"]
        .as_str()
        .unwrap()
        .contains("cut.jig.svg twice"));
    let md = std::fs::read_to_string(out.join("plan.markdown.md")).unwrap();
    assert!(md.contains("white is relief") && md.contains("| page 1 of cut.pdf.pdf |"));
}

//! `laser-export`'s vector files: the SVG (a group per layer) and the PDF (a page per block), in mm.

use super::*;

/// A number of millimetres in files: 3 decimals (1 µm), never "-0".
pub(super) fn num(v: f64) -> String {
    let s = format!("{v:.3}");
    if s == "-0.000" {
        "0.000".into()
    } else {
        s
    }
}

pub(super) fn svg_path(outlines: &[Outline]) -> String {
    let mut d = String::new();
    for o in outlines {
        let p = |q: Point| format!("{} {}", num(q[0]), num(q[1]));
        d += &format!("M{}", p(o.start));
        for s in &o.segments {
            match *s {
                Segment::Corner { vertex, end } => d += &format!("L{}L{}", p(vertex), p(end)),
                Segment::Curve { c1, c2, end } => d += &format!("C{} {} {}", p(c1), p(c2), p(end)),
            }
        }
        d += "Z";
    }
    d
}

pub(super) fn write_svg(setup: &Setup, traced: &[Traced]) -> String {
    let (bw, bh) = (setup.block[0], setup.block[1]);
    let mut out = String::new();
    out += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
    out += &format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:inkscape=\"http://www.inkscape.org/namespaces/inkscape\" width=\"{}mm\" height=\"{}mm\" viewBox=\"0 0 {} {}\">\n",
        num(bw),
        num(bh),
        num(bw),
        num(bh)
    );
    out += &format!(
        "<desc>stylfab laser-export: {}, 1 unit = 1 mm, black = {}{}</desc>\n",
        if setup.woodblock {
            "woodblocks"
        } else {
            "tactile sheet"
        },
        if setup.woodblock { "carved wood" } else { "raised" },
        if setup.mirror { ", mirrored" } else { "" }
    );
    for t in traced {
        let label = match &t.role {
            Some(r) if !t.name.is_empty() => format!("{} ({r})", t.name),
            _ if !t.name.is_empty() => t.name.clone(),
            _ => t.id.clone(),
        };
        out += &format!(
            "<g id=\"{}\" inkscape:groupmode=\"layer\" inkscape:label=\"{}\" fill=\"#000000\" fill-rule=\"nonzero\" stroke=\"none\">\n",
            xml_escape(&t.id),
            xml_escape(&label)
        );
        if !t.fabricate.is_empty() {
            out += &format!("<path d=\"{}\"/>\n", svg_path(&t.fabricate));
        }
        out += "</g>\n";
    }
    if !setup.marks.is_empty() || setup.frame {
        out += "<g id=\"registration\" inkscape:groupmode=\"layer\" inkscape:label=\"registration\">\n";
        for r in &setup.marks {
            let r = setup.rect_to_file(*r);
            out += &format!(
                "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#000000\"/>\n",
                num(r[0]),
                num(r[1]),
                num(r[2] - r[0]),
                num(r[3] - r[1])
            );
        }
        if setup.frame {
            out += &format!(
                "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#ff0000\" stroke-width=\"{}\"/>\n",
                num(bw),
                num(bh),
                num(FRAME_STROKE)
            );
        }
        out += "</g>\n";
    }
    out += "</svg>\n";
    out
}

pub(super) fn write_pdf(setup: &Setup, traced: &[Traced]) -> Vec<u8> {
    use pdf_writer::{Content, Finish, Pdf, Rect, Ref};
    let pt = 72.0 / 25.4;
    let (bw, bh) = (setup.block[0], setup.block[1]);
    // woodblocks: a page per block; a tactile sheet: one page
    let pages: Vec<Vec<&Traced>> = if setup.woodblock {
        traced.iter().map(|t| vec![t]).collect()
    } else {
        vec![traced.iter().collect()]
    };
    let mut pdf = Pdf::new();
    let catalog = Ref::new(1);
    let tree = Ref::new(2);
    let page_ids: Vec<Ref> = (0..pages.len()).map(|i| Ref::new(3 + 2 * i as i32)).collect();
    pdf.catalog(catalog).pages(tree);
    pdf.pages(tree)
        .kids(page_ids.iter().copied())
        .count(pages.len() as i32);
    for (i, content_layers) in pages.iter().enumerate() {
        let content_id = Ref::new(4 + 2 * i as i32);
        let mut page = pdf.page(page_ids[i]);
        page.media_box(Rect::new(0.0, 0.0, (bw * pt) as f32, (bh * pt) as f32));
        page.parent(tree);
        page.contents(content_id);
        page.finish();
        let mut c = Content::new();
        // millimetres, y down, origin at the top-left corner
        c.transform([pt as f32, 0.0, 0.0, -pt as f32, 0.0, (bh * pt) as f32]);
        c.set_fill_gray(0.0);
        for t in content_layers {
            if t.fabricate.is_empty() {
                continue;
            }
            for o in &t.fabricate {
                c.move_to(o.start[0] as f32, o.start[1] as f32);
                for s in &o.segments {
                    match *s {
                        Segment::Corner { vertex, end } => {
                            c.line_to(vertex[0] as f32, vertex[1] as f32);
                            c.line_to(end[0] as f32, end[1] as f32);
                        }
                        Segment::Curve { c1, c2, end } => {
                            c.cubic_to(
                                c1[0] as f32,
                                c1[1] as f32,
                                c2[0] as f32,
                                c2[1] as f32,
                                end[0] as f32,
                                end[1] as f32,
                            );
                        }
                    }
                }
                c.close_path();
            }
            c.fill_nonzero();
        }
        for r in &setup.marks {
            let r = setup.rect_to_file(*r);
            c.rect(
                r[0] as f32,
                r[1] as f32,
                (r[2] - r[0]) as f32,
                (r[3] - r[1]) as f32,
            );
            c.fill_nonzero();
        }
        if setup.frame {
            c.set_stroke_rgb(1.0, 0.0, 0.0);
            c.set_line_width(FRAME_STROKE as f32);
            c.rect(0.0, 0.0, bw as f32, bh as f32);
            c.stroke();
        }
        pdf.stream(content_id, &c.finish());
    }
    pdf.finish()
}

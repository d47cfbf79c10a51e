//! The names of the cut files `laser-export` writes for a block set, shared with
//! `print-plan` so the printing plan names the very files the export wrote.
//!
//! `stylfab run --out` writes a node's first output as `<node>.<ext>` and the others as
//! `<node>.<port>.<ext>` (the engine's rule, README "CLI"); for a `laser-export` node named
//! `cut` that is `cut.svg` (every block, one Inkscape layer each, with the SVG id of
//! [`layer_ids`]), `cut.pdf.pdf` (port `pdf`: one page per block, in the blocks' order),
//! `cut.png.png` (the first block only), `cut.rasters/<block>.png` and `cut.jig.svg` (the
//! registration corner).

/// The output port of `laser-export` holding the registration jig's cut file.
pub const JIG_PORT: &str = "jig";

/// A name as a lower-case slug: ASCII letters and digits kept, every other run of
/// characters one `-`, none at either end ("Key: seat swatch" -> "key-seat-swatch").
pub fn slug(name: &str) -> String {
    let dashed: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    dashed
        .split('-')
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("-")
}

/// Readable, unique SVG ids for layers named `names`: the names as lower-case slugs of
/// ASCII letters, digits and `-`, prefixed `block-` (woodblocks) or `element-` (tactile
/// sheets) when they would not start with a letter, numbered from 2 on a repeat, never
/// `registration`.
pub fn layer_ids(names: &[&str], woodblock: bool) -> Vec<String> {
    let what = if woodblock { "block" } else { "element" };
    let mut ids: Vec<String> = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let mut slug = slug(name);
        if slug.is_empty() {
            slug = format!("{what}-{}", i + 1);
        }
        if !slug.starts_with(|c: char| c.is_ascii_alphabetic()) {
            slug = format!("{what}-{slug}");
        }
        let mut id = slug.clone();
        let mut k = 2;
        while ids.contains(&id) || id == "registration" {
            id = format!("{slug}-{k}");
            k += 1;
        }
        ids.push(id);
    }
    ids
}

/// The export `node`'s SVG file (its first output, `svg`).
pub fn svg_file(node: &str) -> String {
    format!("{node}.svg")
}

/// The export `node`'s PDF file (its output `pdf`).
pub fn pdf_file(node: &str) -> String {
    format!("{node}.pdf.pdf")
}

/// Where block `index` (0-based, in the export's order) of a woodblock export named `node`
/// is: its page of [`pdf_file`] (1-based) and its layer of [`svg_file`].
#[derive(Clone, Debug, PartialEq)]
pub struct BlockFile {
    pub pdf: String,
    pub pdf_page: usize,
    pub svg: String,
    pub svg_layer: String,
}

/// The cut file of every block named `names` (in order) in the woodblock export `node`.
pub fn block_files(node: &str, names: &[&str]) -> Vec<BlockFile> {
    layer_ids(names, true)
        .into_iter()
        .enumerate()
        .map(|(i, id)| BlockFile {
            pdf: pdf_file(node),
            pdf_page: i + 1,
            svg: svg_file(node),
            svg_layer: id,
        })
        .collect()
}

/// The registration jig's cut file of the export `node`.
pub fn jig_file(node: &str) -> String {
    format!("{node}.{JIG_PORT}.svg")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_slugs_unique_and_start_with_a_letter() {
        let ids = layer_ids(&["01-masking", "Wet blue", "wet blue", "", "registration"], true);
        assert_eq!(
            ids,
            [
                "block-01-masking",
                "wet-blue",
                "wet-blue-2",
                "block-4",
                "registration-2"
            ]
        );
        assert_eq!(layer_ids(&["7"], false), ["element-7"]);
    }

    #[test]
    fn files_follow_the_out_naming() {
        let f = block_files("cut", &["01-masking", "02-wet-f0e0a0"]);
        assert_eq!(f[1].pdf, "cut.pdf.pdf");
        assert_eq!(f[1].svg, "cut.svg");
        assert_eq!(f[1].pdf_page, 2);
        assert_eq!(f[1].svg_layer, "block-02-wet-f0e0a0");
        assert_eq!(jig_file("cut"), "cut.jig.svg");
    }
}

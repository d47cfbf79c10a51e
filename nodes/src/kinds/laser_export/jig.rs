//! `laser-export`'s registration jig (thesis 3.6.4: "to align the woodblocks we designed and
//! assembled a corner using the laser cutter"): the corner every block and the paper board
//! are pushed into, as a cut file.
//!
//! **Geometry** (mm, seen from above on the press bed, as the print is seen): an L-shaped
//! fence of two arms `JIG_ARM` (25 mm) wide. Its inner corner is the registration corner;
//! the inner edge of the top arm is the block's width `W` long, that of the side arm the
//! block's height `H`, so the outline is the polygon (0, 0), (W + 25, 0), (W + 25, 25),
//! (25, 25), (25, H + 25), (0, H + 25): a document of (W + 25) x (H + 25) mm with one red
//! hairline (the vector-cut convention, as the blocks' frame). Cut it twice from the 13 mm
//! plywood and glue the two on top of each other: the lower one holds the board with the
//! stretched paper (13 mm), the upper one the block lying face down on it. Every block is
//! cut to `W` x `H` by its frame and centred on the print, so a block pushed into the corner
//! puts the print `origin` (the registration margin) from both inner edges on the paper,
//! every block at the same place; the paper must cover that rectangle.
//! Tactile sheets are not pressed: their `jig` output is an empty sheet saying so.

use super::vector::num;
use super::*;

/// The jig's cut file and its geometry for the checks (`null` for tactile sheets).
pub(super) fn write_jig(setup: &Setup) -> (String, Json) {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    if !setup.woodblock {
        out +=
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"1mm\" height=\"1mm\" viewBox=\"0 0 1 1\">\n";
        out += "<desc>stylfab laser-export: tactile sheets are printed, not pressed: no registration jig</desc>\n</svg>\n";
        return (out, Json::Null);
    }
    let [w, h] = setup.block;
    let a = JIG_ARM;
    let outer = [w + a, h + a];
    let corners = [
        [0.0, 0.0],
        [outer[0], 0.0],
        [outer[0], a],
        [a, a],
        [a, outer[1]],
        [0.0, outer[1]],
    ];
    let d: Vec<String> = corners
        .iter()
        .enumerate()
        .map(|(i, p)| format!("{}{} {}", if i == 0 { "M" } else { "L" }, num(p[0]), num(p[1])))
        .collect();
    out += &format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:inkscape=\"http://www.inkscape.org/namespaces/inkscape\" width=\"{}mm\" height=\"{}mm\" viewBox=\"0 0 {} {}\">\n",
        num(outer[0]),
        num(outer[1]),
        num(outer[0]),
        num(outer[1])
    );
    out += &format!(
        "<desc>stylfab laser-export: registration corner for {} x {} mm blocks, 1 unit = 1 mm. Cut twice from {PLYWOOD_MM} mm plywood and glue one on the other; the board with the paper and every block (face down) go into the inner corner at ({a}, {a}); the print lies {} mm right of the side arm and {} mm below the top arm.</desc>\n",
        num(w),
        num(h),
        num(setup.origin[0]),
        num(setup.origin[1])
    );
    out += "<g id=\"jig\" inkscape:groupmode=\"layer\" inkscape:label=\"registration corner (cut)\">\n";
    out += &format!(
        "<path d=\"{}Z\" fill=\"none\" stroke=\"#ff0000\" stroke-width=\"{}\"/>\n",
        d.join(""),
        num(FRAME_STROKE)
    );
    out += "</g>\n</svg>\n";
    let r = |v: f64| (v * 1000.0).round() / 1000.0;
    let geometry = json!({
        "shape": "L-shaped fence, two arms; cut twice and glue one on the other",
        "arm_width_mm": a,
        "outer_mm": [r(outer[0]), r(outer[1])],
        "inner_edges_mm": [r(w), r(h)],
        "corner_mm": [a, a],
        "plywood_mm": PLYWOOD_MM,
        "layers": 2,
        "height_mm": 2.0 * PLYWOOD_MM,
        "block_mm": [r(w), r(h)],
        "print_from_corner_mm": [r(setup.origin[0]), r(setup.origin[1])],
        "print_mm": [r(setup.print[0]), r(setup.print[1])],
        "outline_mm": corners.iter().map(|p| [r(p[0]), r(p[1])]).collect::<Vec<_>>(),
    });
    (out, geometry)
}

//! Generates stylfab's demo objects for the tactile recipes: everyday objects built from named
//! primitive parts (boxes, surfaces of revolution, swept tubes), written as Wavefront OBJ with
//! one `o <part>` per part, y up (load-mesh's default `up = "y"` turns them z up), centimetres.
//!
//! `cargo run -p stylfab-nodes --example demo_objects -- recipes/objects` writes the committed
//! files; `tests/demo_objects.rs` regenerates them and compares bytes. Every part is a closed,
//! consistently wound (outward) triangle mesh; touching parts share contact surfaces, so the
//! `parts` node finds their graph. Coordinates are rounded to 1e-4 cm and printed with four
//! decimals, so the output is the same on every machine. [`chess_set`] is a larger object
//! (a board and 19 pieces, about 50k faces) built only by the benchmark and the tests.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::fmt::Write;

#[path = "picture.rs"]
pub mod picture;
#[path = "shapes.rs"]
pub mod shapes;
#[path = "study.rs"]
pub mod study;

use shapes::*;

/// Chair: seat and back boxes, four round legs under the seat's corners.
fn chair() -> Vec<Part> {
    let mut seat = Part::new("seat");
    cuboid(&mut seat, [-22.0, -22.0, 43.0], [22.0, 22.0, 47.0], 4.0);
    let mut back = Part::new("back");
    cuboid(&mut back, [-22.0, 19.0, 47.0], [22.0, 22.0, 85.0], 4.0);
    let mut parts = vec![seat, back];
    for (k, (x, y)) in [(-18.5, -18.5), (18.5, -18.5), (18.5, 18.5), (-18.5, 18.5)]
        .into_iter()
        .enumerate()
    {
        let mut leg = Part::new(&format!("leg-{}", k + 1));
        cylinder(&mut leg, [x, y, 0.0], [x, y, 43.0], 1.8, 20, 4.0);
        parts.push(leg);
    }
    parts
}

/// Table: a top and ONE part "legs" made of four separate tapered legs (load-mesh's `split`
/// turns it into legs-1..legs-4).
fn table() -> Vec<Part> {
    let mut top = Part::new("top");
    cuboid(&mut top, [-60.0, -40.0, 72.0], [60.0, 40.0, 75.0], 8.0);
    let mut legs = Part::new("legs");
    for (x, y) in [(-54.0, -34.0), (54.0, -34.0), (54.0, 34.0), (-54.0, 34.0)] {
        let mut leg = Part::new("leg");
        let profile = refine(&[[0.0, 0.0], [1.8, 0.0], [2.6, 72.0], [0.0, 72.0]], 6.0);
        revolve(
            &mut leg,
            [x, y, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            &profile,
            16,
        );
        legs.absorb(&leg);
    }
    vec![top, legs]
}

/// Mug: a cylinder shell with a floor, and a C-shaped tube handle whose ends meet its wall.
fn mug() -> Vec<Part> {
    let (r, h, wall) = (4.0, 10.0, 0.4);
    let mut body = Part::new("body");
    let profile = refine(
        &[
            [0.0, 0.0],
            [r, 0.0],
            [r, h],
            [r - wall, h],
            [r - wall, 0.6],
            [0.0, 0.6],
        ],
        1.0,
    );
    revolve(
        &mut body,
        [0.0; 3],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        &profile,
        48,
    );
    let mut handle = Part::new("handle");
    let x0 = r - 0.05; // just inside the wall: the end caps lie on the body's outer surface
    let mut path = vec![([x0, 0.0, 7.5], [1.0, 0.0, 0.0])];
    path.extend(line([x0, 0.0, 7.5], [r + 1.0, 0.0, 7.5], 0.5));
    path.extend(
        arc(
            [r + 1.0, 0.0, 5.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            2.5,
            PI / 2.0,
            -PI / 2.0,
            24,
        )
        .into_iter()
        .skip(1),
    );
    path.extend(line([r + 1.0, 0.0, 2.5], [x0, 0.0, 2.5], 0.5));
    sweep(&mut handle, &path, &circle(0.55, 16), [0.0, 0.0, 1.0]);
    vec![body, handle]
}

/// Headphones: a bent headband over two yokes, each holding an earpiece; the left earpiece
/// and yoke are the right ones turned 180 degrees about the vertical axis (same shape up to
/// a rigid motion).
fn headphones() -> Vec<Part> {
    let rb = 8.5;
    let band = headband(rb, 48);
    // right earpiece: cup, band and cushion revolved about -x, back face at x = rb + 1.5
    let (centre_z, re) = (-7.0, 3.6);
    let mut ear = Part::new("earpiece-right");
    let profile = refine(
        &[
            [0.0, 0.0],
            [2.8, 0.0],
            [3.4, 0.3],
            [re, 0.8],
            [re, 2.2],
            [3.35, 2.45],
            [3.45, 2.85],
            [3.3, 3.3],
            [2.8, 3.45],
            [2.3, 3.3],
            [2.1, 2.95],
            [0.0, 2.95],
        ],
        0.6,
    );
    revolve(
        &mut ear,
        [rb + 1.5, 0.0, centre_z],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        &profile,
        40,
    );
    // right yoke: from the band's end down to the earpiece's rim (its cap's rim on the rim)
    let ry = 0.6;
    let mut yoke = Part::new("yoke-right");
    let bottom = centre_z + (re * re - ry * ry).sqrt();
    cylinder(&mut yoke, [rb, 0.0, bottom], [rb, 0.0, -2.0], ry, 16, 0.5);
    let turn = |p: P| [-p[0], -p[1], p[2]];
    let ear_left = ear.moved("earpiece-left", turn);
    let yoke_left = yoke.moved("yoke-left", turn);
    vec![band, yoke_left, yoke, ear_left, ear]
}

/// Faucet: a base (plate and column), a gooseneck spout tube on the column's top, a lever
/// handle on its side.
fn faucet() -> Vec<Part> {
    let rc = 1.8;
    let base = faucet_base(rc, 40);
    let spout = gooseneck_spout(36, 20);
    let mut handle = Part::new("handle");
    let rh = 0.7;
    let x0 = -rc + 0.08; // the lever's base disk lies within 0.08 of the column's surface
    let profile = refine(
        &[
            [0.0, 0.0],
            [rh, 0.0],
            [rh, 1.2],
            [0.45, 1.8],
            [0.4, 5.5],
            [0.55, 5.8],
            [0.6, 6.2],
            [0.5, 6.6],
            [0.0, 6.8],
        ],
        0.6,
    );
    revolve(
        &mut handle,
        [x0, 0.0, 9.0],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        &profile,
        20,
    );
    vec![base, spout, handle]
}

/// Desk lamp: a base, three ball joints, lower and upper arm tubes between them, and a conical
/// shade hanging from the last joint.
fn desk_lamp() -> Vec<Part> {
    let (rs, ra) = (1.1, 0.45);
    let mut base = Part::new("base");
    let profile = refine(&[[0.0, 0.0], [7.0, 0.0], [7.0, 1.2], [6.5, 1.6], [0.0, 1.6]], 1.5);
    revolve(
        &mut base,
        [0.0; 3],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 0.0],
        &profile,
        48,
    );
    let j1 = [0.0, 0.0, 1.6 + rs - 0.15];
    let a1 = 20f64.to_radians();
    let j2 = add(j1, mul(18.0, [a1.sin(), 0.0, a1.cos()]));
    let a2 = 15f64.to_radians();
    let j3 = add(j2, mul(16.0, [a2.cos(), 0.0, a2.sin()]));
    let mut parts = vec![base];
    // an arm tube's end caps sit where their rims meet the joint spheres
    let inset = (rs * rs - ra * ra).sqrt();
    let arm = |name: &str, a: P, b: P| {
        let d = unit(sub(b, a));
        let (s, e) = (add(a, mul(inset, d)), sub(b, mul(inset, d)));
        let mut p = Part::new(name);
        let mut path = vec![(s, d)];
        path.extend(line(s, e, 1.5));
        sweep(&mut p, &path, &circle(ra, 16), [0.0, 1.0, 0.0]);
        p
    };
    for (k, j) in [j1, j2, j3].into_iter().enumerate() {
        let mut joint = Part::new(&format!("joint-{}", k + 1));
        sphere(&mut joint, j, rs, 20);
        parts.push(joint);
    }
    parts.insert(2, arm("lower-arm", j1, j2));
    parts.insert(4, arm("upper-arm", j2, j3));
    let a3 = 30f64.to_radians();
    let down = [a3.sin(), 0.0, -a3.cos()];
    let rn = 0.5;
    let top = add(j3, mul((rs * rs - rn * rn).sqrt(), down));
    let mut shade = Part::new("shade");
    let profile = refine(
        &[
            [0.0, 0.0],
            [rn, 0.0],
            [rn, 0.8],
            [1.5, 1.3],
            [4.5, 5.5],
            [4.3, 5.5],
            [1.35, 1.55],
            [0.0, 1.55],
        ],
        0.8,
    );
    revolve(&mut shade, top, down, [0.0, 1.0, 0.0], &profile, 40);
    parts.push(shade);
    parts
}

/// Profiles (radius, height) of chess-like pieces, in units of a 1 cm base radius.
fn piece_profile(kind: &str) -> Vec<[f64; 2]> {
    let base = [
        [0.0, 0.0],
        [1.6, 0.0],
        [1.6, 0.35],
        [1.35, 0.6],
        [1.35, 0.8],
        [1.0, 1.1],
    ];
    let mut p: Vec<[f64; 2]> = base.to_vec();
    let ball = |p: &mut Vec<[f64; 2]>, z: f64, r: f64, from_deg: f64| {
        for k in 0..=8 {
            let a = (from_deg + (90.0 - from_deg) * k as f64 / 8.0).to_radians();
            p.push([r * a.cos(), z + r * a.sin()]);
        }
    };
    match kind {
        "pawn" => {
            p.extend([[0.7, 2.4], [1.1, 2.6], [1.1, 2.8], [0.6, 3.0]]);
            ball(&mut p, 3.6, 0.8, -45.0);
        }
        "rook" => p.extend([
            [0.95, 3.6],
            [1.3, 3.8],
            [1.3, 4.8],
            [1.0, 4.8],
            [1.0, 4.4],
            [0.0, 4.4],
        ]),
        "knight" => {
            p.extend([[0.8, 2.8], [1.2, 3.0], [1.0, 3.6], [1.1, 4.4], [0.6, 5.0]]);
            ball(&mut p, 5.0, 0.5, 0.0);
        }
        "bishop" => {
            p.extend([
                [0.65, 3.4],
                [1.05, 3.6],
                [1.05, 3.8],
                [0.6, 4.0],
                [0.9, 4.8],
                [0.5, 5.6],
            ]);
            ball(&mut p, 5.85, 0.3, -30.0);
        }
        "queen" => {
            p.extend([
                [0.7, 4.2],
                [1.15, 4.4],
                [1.15, 4.6],
                [0.7, 4.8],
                [1.2, 5.8],
                [0.8, 6.0],
            ]);
            ball(&mut p, 6.3, 0.4, -40.0);
        }
        _ => {
            // king
            p.extend([
                [0.75, 4.5],
                [1.2, 4.7],
                [1.2, 4.9],
                [0.75, 5.1],
                [1.1, 6.2],
                [0.5, 6.4],
            ]);
            p.extend([[0.5, 7.0], [0.25, 7.0], [0.25, 7.6], [0.0, 7.6]]);
        }
    }
    p
}

/// A board with 19 chess-like pieces standing on distinct squares (20 parts, about 50k
/// faces): the benchmark object. Not committed; built in memory by the bench and tests.
pub fn chess_set() -> Vec<Part> {
    let sq = 5.0;
    let mut board = Part::new("board");
    cuboid(
        &mut board,
        [-4.0 * sq, -4.0 * sq, -2.0],
        [4.0 * sq, 4.0 * sq, 0.0],
        1.25,
    );
    let mut parts = vec![board];
    let setup: [(&str, usize, usize); 19] = [
        ("rook", 0, 0),
        ("knight", 1, 0),
        ("bishop", 2, 0),
        ("queen", 3, 0),
        ("king", 4, 0),
        ("bishop", 5, 0),
        ("knight", 6, 0),
        ("rook", 7, 0),
        ("pawn", 0, 1),
        ("pawn", 2, 1),
        ("pawn", 3, 3),
        ("pawn", 4, 3),
        ("pawn", 7, 1),
        ("rook", 0, 7),
        ("queen", 3, 7),
        ("king", 4, 7),
        ("pawn", 3, 6),
        ("pawn", 4, 4),
        ("knight", 5, 5),
    ];
    let mut count: HashMap<&str, usize> = HashMap::new();
    for (kind, col, row) in setup {
        let n = count.entry(kind).or_insert(0);
        *n += 1;
        let mut piece = Part::new(&format!("{kind}-{n}"));
        let profile: Vec<[f64; 2]> = refine(&piece_profile(kind), 0.6)
            .into_iter()
            .map(|[r, h]| [1.1 * r, 1.1 * h])
            .collect();
        let (x, y) = ((col as f64 - 3.5) * sq, (row as f64 - 3.5) * sq);
        revolve(
            &mut piece,
            [x, y, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            &profile,
            56,
        );
        parts.push(piece);
    }
    parts
}

/// The committed demo objects: file stem and parts.
pub fn objects() -> Vec<(&'static str, Vec<Part>)> {
    vec![
        ("chair", chair()),
        ("table", table()),
        ("mug", mug()),
        ("headphones", headphones()),
        ("faucet", faucet()),
        ("desk-lamp", desk_lamp()),
    ]
}

fn coord(q: i64, out: &mut String) {
    let sign = if q < 0 { "-" } else { "" };
    let a = q.unsigned_abs();
    let _ = write!(out, "{sign}{}.{:04}", a / 10000, a % 10000);
}

/// The OBJ text of an object: one `o` per part, y up: a z-up point (x, y, z) is written as
/// (x, z, -y), which load-mesh's default y-up turn maps back.
pub fn obj_text(stem: &str, parts: &[Part]) -> String {
    let header = format!(
        "# stylfab demo object \"{stem}\": generated by nodes/examples/demo_objects.rs (ours, CC0);\n\
         # y up, centimetres, one `o` per part, closed outward-wound triangle meshes\n"
    );
    obj_body(header, parts)
}

/// The OBJ text of one variation of a study object, its header naming the variation and the
/// parts that differ from the other two.
pub fn study_obj_text(object: &study::StudyObject, v: usize) -> String {
    let changed = study::changed_parts(object, v);
    let header = format!(
        "# stylfab study object \"{}\", variation {} of 3: {} (thesis 4.4, User Study 3{});\n\
         # generated by nodes/examples/demo_objects (ours, CC0); y up, centimetres, one `o` per part,\n\
         # closed outward-wound triangle meshes; parts that differ from the other variations: {}\n",
        object.stem,
        v + 1,
        object.variations[v].label,
        if v == 1 { "; the one the sheets draw" } else { "" },
        if changed.is_empty() {
            "none".to_string()
        } else {
            changed.join(", ")
        },
    );
    obj_body(header, &object.variations[v].parts)
}

fn obj_body(mut out: String, parts: &[Part]) -> String {
    let mut base = 1usize;
    for part in parts {
        let _ = writeln!(out, "o {}", part.name);
        for v in &part.vertices {
            out.push_str("v ");
            coord(v[0], &mut out);
            out.push(' ');
            coord(v[2], &mut out);
            out.push(' ');
            coord(-v[1], &mut out);
            out.push('\n');
        }
        for t in &part.triangles {
            let _ = writeln!(
                out,
                "f {} {} {}",
                t[0] as usize + base,
                t[1] as usize + base,
                t[2] as usize + base
            );
        }
        base += part.vertices.len();
    }
    out
}

/// Writes every demo object as `<dir>/<stem>.obj` and every study object's variations as
/// `<dir>/study/<stem>--<variation>.obj`; returns the file names (relative to `dir`).
pub fn write_all(dir: &std::path::Path) -> std::io::Result<Vec<String>> {
    std::fs::create_dir_all(dir)?;
    let mut names = Vec::new();
    for (stem, parts) in objects() {
        let name = format!("{stem}.obj");
        std::fs::write(dir.join(&name), obj_text(stem, &parts))?;
        names.push(name);
    }
    let study_dir = dir.join(STUDY_DIR);
    std::fs::create_dir_all(&study_dir)?;
    for object in study::study_objects() {
        for v in 0..3 {
            let name = format!("{STUDY_DIR}/{}.obj", object.file_stem(v));
            std::fs::write(dir.join(&name), study_obj_text(&object, v))?;
            names.push(name);
        }
    }
    Ok(names)
}

/// The folder (under the demo objects' one) of the study objects' variations.
pub const STUDY_DIR: &str = "study";

/// `demo_objects [DIR] [--benchmark] [--picture=FILE]`: writes the demo objects into DIR
/// (default `recipes/objects`) and the study objects' variations into DIR/study;
/// `--benchmark` also writes the chess set as `chess-set.obj`, `--picture` a PNG of the study
/// objects as figure 4.13 draws them.
#[allow(dead_code)]
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = args
        .iter()
        .find(|a| !a.starts_with("--"))
        .cloned()
        .unwrap_or_else(|| "recipes/objects".into());
    let mut files: Vec<(String, String, usize, usize)> = objects()
        .iter()
        .map(|(stem, parts)| {
            let faces = parts.iter().map(Part::triangle_count).sum();
            (format!("{stem}.obj"), obj_text(stem, parts), parts.len(), faces)
        })
        .collect();
    if args.iter().any(|a| a == "--benchmark") {
        let parts = chess_set();
        let faces = parts.iter().map(Part::triangle_count).sum();
        files.push((
            "chess-set.obj".into(),
            obj_text("chess-set", &parts),
            parts.len(),
            faces,
        ));
    }
    for object in study::study_objects() {
        for v in 0..3 {
            let parts = &object.variations[v].parts;
            let faces = parts.iter().map(Part::triangle_count).sum();
            let name = format!("{STUDY_DIR}/{}.obj", object.file_stem(v));
            files.push((name, study_obj_text(&object, v), parts.len(), faces));
        }
    }
    if let Some(file) = args.iter().find_map(|a| a.strip_prefix("--picture=")) {
        if let Err(e) = picture::study_picture(&study::study_objects()).save(file) {
            eprintln!("cannot write {file}: {e}");
            std::process::exit(1);
        }
    }
    let dir_path = std::path::Path::new(&dir);
    for (name, text, parts, faces) in &files {
        let path = dir_path.join(name);
        let written = path
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|_| std::fs::write(&path, text));
        if let Err(e) = written {
            eprintln!("cannot write {}: {e}", path.display());
            std::process::exit(1);
        }
        println!(
            "{}: {parts} parts, {faces} triangles, {} bytes",
            path.display(),
            text.len()
        );
    }
}

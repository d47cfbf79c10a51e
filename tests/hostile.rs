//! Hostile input: every case generates its files in a temporary folder, runs the `stylfab`
//! binary on them under a watchdog and asserts a clean rejection: the expected exit code, an
//! error naming the file, node or limit, no panic, and an end within the watchdog's time.
//! A few cases are large but legal and must simply finish. The crashing inputs the fuzzers
//! found (`fuzz/regressions/<target>/`) are replayed here in-process, so CI runs them
//! without a nightly toolchain.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::PngEncoder;
use image::{ExtendedColorType, ImageEncoder};

/// Generous: a case that takes longer hangs (the cases take well under a second or two).
const WATCHDOG: Duration = Duration::from_secs(30);

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// What a run printed and how it ended.
struct Outcome {
    code: Option<i32>,
    stderr: String,
    elapsed: Duration,
}

/// Runs `stylfab --cache <dir>/cache <args>` in `dir`, killing it after [`WATCHDOG`].
fn stylfab(dir: &Path, args: &[&str]) -> Outcome {
    let err_path = dir.join("stderr.txt");
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_stylfab"))
        .current_dir(dir)
        .arg("--cache")
        .arg(dir.join("cache"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(dir.join("stdout.txt")).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("the stylfab binary runs");
    let code = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if start.elapsed() > WATCHDOG {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Outcome {
        code,
        // stdout (plan's table) after stderr: the messages asserted are in either
        stderr: std::fs::read_to_string(&err_path).unwrap_or_default()
            + &std::fs::read_to_string(dir.join("stdout.txt")).unwrap_or_default(),
        elapsed: start.elapsed(),
    }
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

fn png(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> Vec<u8> {
    let f = &f;
    let raw: Vec<u8> = (0..h).flat_map(|y| (0..w).flat_map(move |x| f(x, y))).collect();
    let mut out = Vec::new();
    PngEncoder::new(&mut out)
        .write_image(&raw, w, h, ExtendedColorType::Rgb8)
        .unwrap();
    out
}

/// A valid 1 x 1 PNG whose header (with a correct CRC) claims `w` x `h` px.
fn png_claiming(w: u32, h: u32) -> Vec<u8> {
    let mut b = png(1, 1, |_, _| [9, 9, 9]);
    // signature (8), length (4), "IHDR" (4), then width and height
    b[16..20].copy_from_slice(&w.to_be_bytes());
    b[20..24].copy_from_slice(&h.to_be_bytes());
    let crc = crc32(&b[12..29]);
    b[29..33].copy_from_slice(&crc.to_be_bytes());
    b
}

fn jpeg(w: u32, h: u32) -> Vec<u8> {
    let raw: Vec<u8> = (0..w * h)
        .flat_map(|i| [(i * 7) as u8, (i * 3) as u8, 99])
        .collect();
    let mut out = Vec::new();
    JpegEncoder::new_with_quality(&mut out, 90)
        .write_image(&raw, w, h, ExtendedColorType::Rgb8)
        .unwrap();
    out
}

/// A complete 16 x 8 JPEG whose frame header claims `w` x `h` px.
fn jpeg_claiming(w: u16, h: u16) -> Vec<u8> {
    let mut b = jpeg(16, 8);
    let sof = b
        .windows(2)
        .position(|m| m[0] == 0xff && matches!(m[1], 0xc0..=0xc2))
        .expect("a frame header");
    // marker (2), length (2), precision (1), height (2), width (2)
    b[sof + 5..sof + 7].copy_from_slice(&h.to_be_bytes());
    b[sof + 7..sof + 9].copy_from_slice(&w.to_be_bytes());
    b
}

const CAT: &str = "tests/golden/inputs/cat-96x64.png";

fn load_image_recipe(file: &str) -> String {
    format!("[nodes.photo]\nkind = \"load-image\"\npath = \"{file}\"\n")
}

fn load_mesh_recipe(file: &str, extra: &str) -> String {
    format!("[nodes.mesh]\nkind = \"load-mesh\"\npath = \"{file}\"\n{extra}")
}

/// An OBJ of `n` separate one-triangle objects.
fn many_parts_obj(n: usize) -> String {
    let mut s = String::with_capacity(n * 60);
    for i in 0..n {
        let x = i as f32;
        let v = 3 * i + 1;
        let _ = write!(
            s,
            "o p{i}\nv {x} 0 0\nv {} 0 0\nv {x} 1 0\nf {v} {} {}\n",
            x + 0.5,
            v + 1,
            v + 2
        );
    }
    s
}

/// A glTF with one triangle whose accessors and buffers the closure may spoil.
fn gltf(spoil: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
    let mut bin = Vec::new();
    for v in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    for i in [0u16, 1, 2, 0] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let b64 = base64(&bin);
    let mut doc = serde_json::json!({
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "tri", "mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}
        ],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 8}],
        "buffers": [{"byteLength": 44, "uri": format!("data:application/octet-stream;base64,{b64}")}]
    });
    spoil(&mut doc);
    serde_json::to_vec(&doc).unwrap()
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = u32::from(c[0]) << 16
            | u32::from(*c.get(1).unwrap_or(&0)) << 8
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// One hostile input: files to write, the recipe, and what the rejection must say.
struct Case {
    name: &'static str,
    files: Vec<(String, Vec<u8>)>,
    recipe: String,
    /// 2: the recipe is rejected by validation; 1: a node fails; 0: must simply finish.
    code: i32,
    /// Every one of these must appear in stderr (or stdout for `plan`).
    says: Vec<&'static str>,
    /// `plan` instead of `run`.
    plan: bool,
}

fn case(name: &'static str, recipe: String, code: i32, says: &[&'static str]) -> Case {
    Case {
        name,
        files: Vec::new(),
        recipe,
        code,
        says: says.to_vec(),
        plan: false,
    }
}

impl Case {
    fn plan(mut self) -> Self {
        self.plan = true;
        self
    }
    fn file(mut self, name: &str, bytes: impl Into<Vec<u8>>) -> Self {
        self.files.push((name.to_string(), bytes.into()));
        self
    }
}

fn cases() -> Vec<Case> {
    let cat = std::fs::read(repo().join(CAT)).unwrap();
    let full_png = png(64, 64, |x, y| [(x * 4) as u8, (y * 4) as u8, 7]);
    let full_jpeg = jpeg(64, 48);
    let mut corrupt_png = full_png.clone();
    let idat = corrupt_png.windows(4).position(|w| w == b"IDAT").unwrap();
    for b in &mut corrupt_png[idat + 8..idat + 40] {
        *b ^= 0x5a;
    }
    let mut corrupt_jpeg = full_jpeg.clone();
    let dqt = corrupt_jpeg.windows(2).position(|w| w == [0xff, 0xdb]).unwrap();
    corrupt_jpeg[dqt + 2..dqt + 4].copy_from_slice(&[0xff, 0xff]); // a segment longer than the file
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let photo_and = |node: &str| format!("{}\n{node}", load_image_recipe("cat.png"));
    let scribbles = |file: &str| {
        photo_and(&format!(
            "[nodes.s]\nkind = \"scribbles\"\nimage = \"photo\"\npath = \"{file}\"\n"
        ))
    };
    let deep_extends: Vec<(String, Vec<u8>)> = (0..40)
        .map(|i| {
            let text = if i == 39 {
                load_image_recipe("cat.png")
            } else {
                format!("extends = \"r{}.toml\"\n", i + 1)
            };
            (format!("r{i}.toml"), text.into_bytes())
        })
        .collect();
    // a chain 50,000 nodes deep, planned (running it would only repeat one blur)
    let mut huge_graph = String::from("[nodes.n0]\nkind = \"load-image\"\npath = \"cat.png\"\n");
    huge_graph.push_str("[nodes.n1]\nkind = \"grayscale\"\nimage = \"n0\"\n");
    for i in 2..50_000 {
        let _ = writeln!(
            huge_graph,
            "[nodes.n{i}]\nkind = \"gaussian-blur\"\nmap = \"n{}\"",
            i - 1
        );
    }
    // 20,000 nodes side by side, all wired to one
    let mut wide_graph = load_image_recipe("cat.png");
    for i in 0..20_000 {
        let _ = writeln!(
            wide_graph,
            "[nodes.g{i}]\nkind = \"grayscale\"\nimage = \"photo\""
        );
    }
    let nested = format!("x = {}1{}\n", "[".repeat(50_000), "]".repeat(50_000));
    let nested_tables = format!("x = {}1{}\n", "{a = ".repeat(50_000), "}".repeat(50_000));
    let dotted = format!("{} = 1\n", vec!["a"; 50_000].join("."));

    let mut all = vec![
        // --- images
        case("png-bomb", load_image_recipe("bomb.png"), 1, &["\"bomb.png\"", "100000 x 100000 px", "limits.max_image_pixels"])
            .file("bomb.png", png_claiming(100_000, 100_000)),
        case("png-bomb-widest", load_image_recipe("bomb.png"), 1, &["\"bomb.png\"", "limits.max_image_pixels"])
            .file("bomb.png", png_claiming(u32::MAX >> 1, 1)),
        case("jpeg-bomb", load_image_recipe("bomb.jpg"), 1, &["\"bomb.jpg\"", "65535 x 65535 px", "limits.max_image_pixels"])
            .file("bomb.jpg", jpeg_claiming(65535, 65535)),
        case(
            "image-over-lowered-pixel-limit",
            format!("[limits]\nmax_image_pixels = 1000\n{}", load_image_recipe("cat.png")),
            1,
            &["\"cat.png\"", "96 x 64 px", "limits.max_image_pixels (1000)"],
        )
        .file("cat.png", cat.clone()),
        case(
            "image-over-memory-limit",
            format!("[limits]\nmax_node_memory_mb = 1\n{}", load_image_recipe("big.png")),
            1,
            &["\"big.png\"", "limits.max_node_memory_mb (1)"],
        )
        .file("big.png", png(512, 512, |x, y| [x as u8, y as u8, 0])),
        case("png-truncated", load_image_recipe("cut.png"), 1, &["\"cut.png\"", "PNG data", "truncated"])
            .file("cut.png", full_png[..full_png.len() / 2].to_vec()),
        case("png-corrupt", load_image_recipe("bad.png"), 1, &["\"bad.png\"", "PNG data is corrupt"])
            .file("bad.png", corrupt_png),
        case("png-zero-size", load_image_recipe("zero.png"), 1, &["\"zero.png\""])
            .file("zero.png", png_claiming(0, 5)),
        case("jpeg-truncated", load_image_recipe("cut.jpg"), 1, &["\"cut.jpg\"", "JPEG data is truncated"])
            .file("cut.jpg", full_jpeg[..full_jpeg.len() * 2 / 3].to_vec()),
        case("jpeg-corrupt", load_image_recipe("bad.jpg"), 1, &["\"bad.jpg\"", "JPEG data"])
            .file("bad.jpg", corrupt_jpeg),
        case("image-empty", load_image_recipe("empty.png"), 1, &["\"empty.png\"", "the file is empty"])
            .file("empty.png", Vec::new()),
        case("image-not-an-image", load_image_recipe("text.png"), 1, &["\"text.png\"", "not a PNG or JPEG"])
            .file("text.png", "hello"),
        case("image-is-a-directory", load_image_recipe("folder.png"), 2, &["path", "folder.png", "not a file"])
            .file("folder.png/x", "x"),
        // --- scribbles
        case("scribbles-thousands-of-colours", scribbles("many.png"), 1, &["scribbles \"many.png\"", "6144 distinct colours", "max_regions (32)"])
            .file("cat.png", cat.clone())
            .file("many.png", png(96, 64, |x, y| [(x * 2) as u8, (y * 4) as u8, ((x + y) % 2 * 200) as u8])),
        case("scribbles-bomb", scribbles("bomb.png"), 1, &["scribbles \"bomb.png\"", "100000 x 100000 px"])
            .file("cat.png", cat.clone())
            .file("bomb.png", png_claiming(100_000, 100_000)),
        case("scribbles-truncated", scribbles("cut.png"), 1, &["scribbles \"cut.png\""])
            .file("cat.png", cat.clone())
            .file("cut.png", png(96, 64, |x, _| [x as u8, 0, 0])[..300].to_vec()),
        // --- meshes
        case("mesh-nan", load_mesh_recipe("nan.obj", ""), 1, &["\"nan.obj\"", "non-finite"])
            .file("nan.obj", "v 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        case("mesh-infinite", load_mesh_recipe("inf.obj", ""), 1, &["\"inf.obj\"", "non-finite"])
            .file("inf.obj", "v 0 0 1e39\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        case("mesh-overflows-when-scaled", load_mesh_recipe("huge.obj", "scale = 1e9\n"), 1, &["\"huge.obj\"", "not finite after centring and scaling"])
            .file("huge.obj", "v -3e38 0 0\nv 3e38 0 0\nv 0 1e38 0\nf 1 2 3\n"),
        case("mesh-index-out-of-range", load_mesh_recipe("range.obj", ""), 1, &["\"range.obj\""])
            .file("range.obj", format!("{tri}f 1 2 99\n")),
        case("mesh-negative-index-out-of-range", load_mesh_recipe("neg.obj", ""), 1, &["\"neg.obj\""])
            .file("neg.obj", format!("{tri}f -1 -2 -99\n")),
        case("mesh-zero-index", load_mesh_recipe("zero.obj", ""), 1, &["\"zero.obj\""])
            .file("zero.obj", format!("{tri}f 0 1 2\n")),
        case("mesh-degenerate-faces-only", load_mesh_recipe("flat.obj", ""), 1, &["\"flat.obj\"", "no faces with area"])
            .file("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 5 5 5\nf 1 2 3\nf 1 1 2\nf 4 4 4\nf 1 4 1 4\n"),
        case("mesh-no-faces", load_mesh_recipe("points.obj", ""), 1, &["\"points.obj\"", "no faces"])
            .file("points.obj", tri),
        case("mesh-empty", load_mesh_recipe("empty.obj", ""), 1, &["\"empty.obj\"", "the file is empty"])
            .file("empty.obj", ""),
        case("mesh-200k-parts", load_mesh_recipe("parts.obj", ""), 1, &["\"parts.obj\"", "limits.max_parts"])
            .file("parts.obj", many_parts_obj(200_000)),
        case(
            "mesh-over-lowered-face-limit",
            format!("[limits]\nmax_mesh_faces = 10\n{}", load_mesh_recipe("parts.obj", "")),
            1,
            &["\"parts.obj\"", "100 faces", "limits.max_mesh_faces (10)"],
        )
        .file("parts.obj", many_parts_obj(100)),
        case(
            "mesh-split-into-too-many-parts",
            format!("[limits]\nmax_parts = 50\n{}", load_mesh_recipe("soup.obj", "split = [\"soup\"]\n")),
            1,
            &["\"soup.obj\"", "after split", "limits.max_parts (50)"],
        )
        .file("soup.obj", format!("o soup\n{}", many_parts_obj(100).replace("o p", "# p"))),
        case("gltf-index-out-of-range", load_mesh_recipe("range.gltf", ""), 1, &["\"range.gltf\"", "out of range"])
            // two positions, indices 0, 1, 2
            .file("range.gltf", gltf(|d| d["accessors"][0]["count"] = 2.into())),
        // found by fuzzing: the gltf crate's own validation indexed past the accessors
        case("gltf-position-accessor-missing", load_mesh_recipe("pos.gltf", ""), 1, &["\"pos.gltf\"", "POSITION names accessor 5"])
            .file("pos.gltf", gltf(|d| d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 5.into())),
        case("gltf-accessor-past-its-buffer", load_mesh_recipe("short.gltf", ""), 1, &["\"short.gltf\""])
            .file("short.gltf", gltf(|d| d["accessors"][0]["count"] = 1_000_000_000u64.into())),
        case("gltf-buffer-shorter-than-declared", load_mesh_recipe("short.gltf", ""), 1, &["\"short.gltf\"", "bytes where"])
            .file("short.gltf", gltf(|d| d["buffers"][0]["byteLength"] = 4000.into())),
        case("gltf-buffer-outside-its-folder", load_mesh_recipe("ext.gltf", ""), 2, &["ext.gltf", "buffer 0's URI \"../../../../etc/passwd\"", "leaves the file's folder"])
            .file("ext.gltf", gltf(|d| d["buffers"][0]["uri"] = "../../../../etc/passwd".into())),
        case("gltf-node-cycle", load_mesh_recipe("cycle.gltf", ""), 1, &["\"cycle.gltf\""])
            .file("cycle.gltf", gltf(|d| d["nodes"][0]["children"] = serde_json::json!([0]))),
        case("gltf-nan", load_mesh_recipe("nan.gltf", ""), 1, &["\"nan.gltf\"", "non-finite"])
            // 1e30 x 1e30 overflows f32 to infinity
            .file("nan.gltf", gltf(|d| {
                d["nodes"] = serde_json::json!([
                    {"children": [1], "scale": [1e30, 1e30, 1e30]},
                    {"mesh": 0, "scale": [1e30, 1e30, 1e30]}
                ])
            })),
        case("glb-empty", load_mesh_recipe("empty.glb", "format = \"gltf\"\n"), 1, &["\"empty.glb\"", "glTF"])
            .file("empty.glb", "glTF"),
        // --- recipes
        case("extends-cycle", "extends = \"b.toml\"\n".into(), 2, &["extends cycle", "b.toml"])
            .file("b.toml", "extends = \"recipe.toml\"\n"),
        case("extends-deep-chain", "extends = \"r0.toml\"\n".into(), 2, &["extends chain deeper than 32 files"]),
        case("extends-a-device", "extends = \"/dev/zero\"\n".into(), 2, &["cannot read recipe /dev/zero: not a regular file"]),
        case("recipe-not-utf8", String::new(), 2, &["recipe.toml", "not utf-8"]),
        case("recipe-empty", String::new(), 2, &["recipe.toml", "no [nodes.<name>] tables"]),
        case("toml-nested-arrays", nested, 2, &["recipe.toml"]),
        case("toml-nested-tables", nested_tables, 2, &["recipe.toml"]),
        case("toml-deep-dotted-key", dotted, 2, &["recipe.toml"]),
        case("palette-k-1e9", photo_and("[nodes.p]\nkind = \"palette\"\nimage = \"photo\"\nk = 1000000000\n"), 2, &["node \"p\"", "k: 1000000000 is out of range 1..=16"]),
        case("negative-radius", photo_and("[nodes.gray]\nkind = \"grayscale\"\nimage = \"photo\"\n[nodes.g]\nkind = \"gaussian-blur\"\nmap = \"gray\"\nsigma = -3\n"), 2, &["node \"g\"", "sigma: -3 mm is out of range"]),
        case("nan-float", photo_and("[nodes.p]\nkind = \"palette\"\nimage = \"photo\"\nsigma_a = nan\n"), 2, &["node \"p\"", "sigma_a: NaN is not a finite number"]),
        case("inf-float", photo_and("[nodes.p]\nkind = \"palette\"\nimage = \"photo\"\nsigma_a = -inf\n"), 2, &["node \"p\"", "sigma_a: -inf is not a finite number"]),
        case("nan-length", photo_and("[nodes.gray]\nkind = \"grayscale\"\nimage = \"photo\"\n[nodes.m]\nkind = \"gaussian-blur\"\nmap = \"gray\"\nsigma = \"nan px\"\n"), 2, &["node \"m\"", "sigma: NaN is not a finite length"]),
        case("integer-overflow", photo_and("[nodes.p]\nkind = \"palette\"\nimage = \"photo\"\nk = 99999999999999999999999\n"), 2, &["node \"p\"", "k: expected an integer"]),
        case("bad-limits", "[limits]\nmax_parts = -1\nmax_image_pixels = 1.5\nmax_image_pixel = 3\n".to_string() + &load_image_recipe("cat.png"), 2, &["limits.max_parts must be a positive integer, not -1", "limits.max_image_pixels must be a positive integer, not 1.5", "unknown limit \"max_image_pixel\" (did you mean \"max_image_pixels\"?)"]),
        case(
            "palette-swatches-over-memory-limit",
            format!("[limits]\nmax_node_memory_mb = 10\n{}", photo_and("[nodes.p]\nkind = \"palette\"\nimage = \"photo\"\nk = 3\nswatch_size = 1024\n")),
            1,
            &["the swatches image", "limits.max_node_memory_mb (10)"],
        ),
        case(
            "node-output-over-pixel-limit",
            format!(
                "[limits]\nmax_image_pixels = 200000\n{}",
                photo_and("[nodes.g]\nkind = \"grayscale\"\nimage = \"photo\"\n[nodes.t]\nkind = \"threshold\"\nmap = \"g\"\n[nodes.cut]\nkind = \"laser-export\"\nmask = \"t\"\npurpose = \"tactile\"\nblock_width_mm = 200.0\nblock_height_mm = 150.0\n")
            ),
            1,
            &["cut", "output", "limits.max_image_pixels (200000)"],
        ),
        // --- large but legal: must finish within the watchdog
        case("graph-50k-deep", huge_graph, 0, &["n49999", "run"]).plan(),
        case("graph-20k-wide", wide_graph, 0, &["g19999", "run"]).plan(),
        case(
            "mesh-200k-parts-under-raised-limit",
            format!("[limits]\nmax_parts = 1000000\n{}", load_mesh_recipe("parts.obj", "")),
            0,
            &[],
        )
        .file("parts.obj", many_parts_obj(200_000)),
    ];
    for c in &mut all {
        if c.name == "extends-deep-chain" {
            c.files.extend(deep_extends.clone());
        }
        if c.name == "recipe-not-utf8" {
            c.files
                .push(("recipe.toml".into(), b"[nodes.a]\nkind = \"\xff\xfe\"\n".to_vec()));
        }
        let needs_cat = c.recipe.contains("\"cat.png\"") && !c.files.iter().any(|(n, _)| n == "cat.png");
        if needs_cat {
            c.files.push(("cat.png".into(), cat.clone()));
        }
    }
    all
}

#[test]
fn hostile_inputs_are_rejected_cleanly() {
    let mut failures = Vec::new();
    let (mut rejected, mut finished) = (0, 0);
    let cases = cases();
    let total = cases.len();
    for c in cases {
        let dir = tempfile::tempdir().unwrap();
        let recipe = dir.path().join("recipe.toml");
        std::fs::write(&recipe, &c.recipe).unwrap();
        for (name, bytes) in &c.files {
            let path = dir.path().join(name);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, bytes).unwrap();
        }
        let out = stylfab(dir.path(), &[if c.plan { "plan" } else { "run" }, "recipe.toml"]);
        let first_lines: String = out.stderr.lines().take(6).collect::<Vec<_>>().join("\n");
        eprintln!(
            "{:<36} exit {:?} in {:>6.0} ms: {}",
            c.name,
            out.code,
            out.elapsed.as_secs_f64() * 1000.0,
            first_lines.chars().take(400).collect::<String>()
        );
        let mut problems = Vec::new();
        if out.code.is_none() {
            problems.push(format!(
                "killed by the {} s watchdog (or a signal)",
                WATCHDOG.as_secs()
            ));
        } else if out.code != Some(c.code) {
            problems.push(format!("exit code {:?}, expected {}", out.code, c.code));
        }
        if out.stderr.contains("panicked") {
            problems.push("a panic".to_string());
        }
        for s in &c.says {
            if !out.stderr.to_lowercase().contains(&s.to_lowercase()) {
                problems.push(format!("stderr lacks {s:?}"));
            }
        }
        if problems.is_empty() {
            if c.code == 0 {
                finished += 1;
            } else {
                rejected += 1;
            }
        } else {
            failures.push(format!("{}: {}\n{}", c.name, problems.join("; "), out.stderr));
        }
    }
    eprintln!(
        "hostile inputs: {rejected} rejected cleanly, {finished} large legal inputs finished, of {total}"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[path = "../fuzz/support.rs"]
#[allow(dead_code)]
mod fuzz_support;

/// Every input the fuzzers found a problem with, replayed through the fuzz targets' code.
#[test]
fn fuzz_regressions_replay_without_a_panic() {
    let root = repo().join("fuzz/regressions");
    let mut replayed = 0;
    let mut failures = Vec::new();
    for target in ["recipe", "image", "obj", "gltf"] {
        let Ok(entries) = std::fs::read_dir(root.join(target)) else {
            continue;
        };
        let mut files: Vec<_> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        for file in files {
            if file.file_name().is_some_and(|n| n == "README.md") {
                continue;
            }
            let data = std::fs::read(&file).unwrap();
            let start = Instant::now();
            let result = std::panic::catch_unwind(|| match target {
                "recipe" => fuzz_support::recipe_input(&data),
                "image" => fuzz_support::node_on_file("load-image", &data, &[]),
                "obj" => fuzz_support::node_on_file("load-mesh", &data, &[("format", "obj")]),
                _ => fuzz_support::node_on_file("load-mesh", &data, &[("format", "gltf")]),
            });
            replayed += 1;
            if result.is_err() {
                failures.push(format!("{} panicked", file.display()));
            } else if start.elapsed() > WATCHDOG {
                failures.push(format!("{} took {:?}", file.display(), start.elapsed()));
            }
        }
    }
    eprintln!("fuzz regressions replayed: {replayed}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

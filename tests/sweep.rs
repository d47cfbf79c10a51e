//! Sweeps end to end through the `stylfab` binary: the product and zip of parameter lists,
//! shared upstream work, shards, `[sweep]` tables, and determinism across thread counts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

mod common;

use common::{node_outputs, repo, run_recipe, stylfab};

fn demo() -> String {
    common::demo().to_str().unwrap().to_string()
}

/// Runs `stylfab sweep` into `out` and returns the exit code, stderr and sweep.json.
fn sweep(cache: &Path, out: &Path, args: &[&str]) -> (i32, String, Value) {
    let _ = std::fs::remove_dir_all(out);
    let mut all = vec!["sweep"];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", out.to_str().unwrap()]);
    let o = stylfab(cache, &all);
    let json = std::fs::read(out.join("sweep.json"))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .unwrap_or(Value::Null);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).to_string(),
        json,
    )
}

const GRID: [&str; 4] = ["--set", "closed.radius=0.5,1,1.5", "--set", "dark.level=0.4,0.45"];

fn indices(json: &Value) -> Vec<u64> {
    json["variants"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["index"].as_u64().unwrap())
        .collect()
}

/// How many variants ran each node.
fn ran_counts(json: &Value) -> BTreeMap<String, usize> {
    let mut counts = BTreeMap::new();
    for v in json["variants"].as_array().unwrap() {
        for n in v["ran_nodes"].as_array().unwrap() {
            *counts.entry(n.as_str().unwrap().to_string()).or_insert(0) += 1;
        }
    }
    counts
}

#[test]
fn a_product_sweep_shares_upstream_work_and_writes_its_tables_and_sheet() {
    let tmp = tempfile::tempdir().unwrap();
    let (cache, out) = (tmp.path().join("cache"), tmp.path().join("out"));
    let mut args = vec![demo()];
    args.extend(GRID.iter().map(|s| s.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, err, json) = sweep(&cache, &out, &args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(indices(&json), vec![0, 1, 2, 3, 4, 5]);
    assert_eq!(json["axes"], serde_json::json!(["closed.radius", "dark.level"]));
    let v = &json["variants"].as_array().unwrap();
    assert_eq!(
        v[1]["params"],
        serde_json::json!([["closed.radius", "0.5"], ["dark.level", "0.45"]])
    );
    // photo, gray and soft do not depend on the swept parameters: one run for the sweep
    let counts = ran_counts(&json);
    for node in ["photo", "gray", "soft"] {
        assert_eq!(counts[node], 1, "{node} ran {} times: {counts:?}", counts[node]);
    }
    assert_eq!(counts["dark"], 2, "one per threshold level");
    assert_eq!(counts["closed"], 6);
    let ran: Vec<u64> = v.iter().map(|x| x["ran"].as_u64().unwrap()).collect();
    assert_eq!(ran, vec![6, 3, 2, 2, 2, 2]);
    // identical parameters give identical hashes; different radii differ
    let closed = |i: usize| v[i]["outputs"]["closed"]["mask"].as_str().unwrap().to_string();
    assert_ne!(closed(0), closed(2));
    assert_eq!(v[0]["outputs"]["gray"], v[5]["outputs"]["gray"]);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 7, "a header and six rows:\n{csv}");
    assert!(lines[0].starts_with("index,closed.radius,dark.level,status,"));
    assert!(lines[0].contains("carve.mask"));
    assert!(lines[4].starts_with("3,1,0.45,ok,"), "{}", lines[4]);
    assert!(lines[4].contains(&closed(3)));
    // the contact sheet: a 3x2 grid of the last raster node (carve), each cell its own file
    assert_eq!(json["show"], "carve.mask");
    let sheet = image::open(out.join("contact.png")).unwrap();
    let cell = image::open(out.join("contact/0.png")).unwrap();
    assert_eq!(
        (cell.width(), cell.height()),
        (451, 300),
        "each cell's file at full size"
    );
    // cells of 320x212 px (451x300 fitted to 320 wide), 8 px apart, each over a caption of
    // three 12 px lines (index and two parameters) and 2 px
    assert_eq!(
        (sheet.width(), sheet.height()),
        (3 * 328 + 8, 2 * (212 + 38 + 8) + 8)
    );
    let sheet = sheet.to_rgb8();
    let caption_ink = |x0: u32, y0: u32| {
        (x0..x0 + 320).any(|x| (y0..y0 + 36).any(|y| sheet.get_pixel(x, y).0 == [0, 0, 0]))
    };
    assert!(caption_ink(8, 8 + 212 + 2) && caption_ink(8 + 2 * 328, 8 + 258 + 212 + 2));
    let html = std::fs::read_to_string(out.join("contact.html")).unwrap();
    assert_eq!(html.matches("<img src=\"contact/").count(), 6);
    assert!(html.contains("#4 closed.radius=1.5 dark.level=0.4"));
    // again: everything cached
    let (code, _, again) = sweep(&cache, &out, &args);
    assert_eq!(code, 0);
    assert!(ran_counts(&again).is_empty());
}

#[test]
fn zip_pairs_lists_of_one_length_and_refuses_others() {
    let tmp = tempfile::tempdir().unwrap();
    let (cache, out) = (tmp.path().join("cache"), tmp.path().join("out"));
    let d = demo();
    let (code, err, json) = sweep(
        &cache,
        &out,
        &[
            &d,
            "--zip",
            "--set",
            "closed.radius=0.5,1,1.5",
            "--set",
            "dark.level=0.4,0.45,0.5",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(indices(&json), vec![0, 1, 2]);
    assert_eq!(
        json["variants"][2]["params"],
        serde_json::json!([["closed.radius", "1.5"], ["dark.level", "0.5"]])
    );
    let (code, err, _) = sweep(&cache, &out, &[&d, "--zip", GRID[0], GRID[1], GRID[2], GRID[3]]);
    assert_ne!(code, 0);
    assert!(
        err.contains("--zip needs lists of the same length")
            && err.contains("closed.radius has 3")
            && err.contains("dark.level has 2"),
        "{err}"
    );
    assert!(!out.join("sweep.csv").exists());
}

#[test]
fn shards_cover_every_variant_once() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let d = demo();
    let mut seen = Vec::new();
    for shard in ["1/2", "2/2"] {
        let out = tmp.path().join(shard.replace('/', "-"));
        let (code, err, json) = sweep(
            &cache,
            &out,
            &[&d, GRID[0], GRID[1], GRID[2], GRID[3], "--shard", shard],
        );
        assert_eq!(code, 0, "{err}");
        assert_eq!(json["total_variants"], 6);
        assert_eq!(json["shard"], shard);
        let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
        assert_eq!(csv.lines().count(), 4);
        seen.extend(indices(&json));
    }
    assert_eq!(seen, vec![0, 2, 4, 1, 3, 5]);
    let (code, err, _) = sweep(&cache, &tmp.path().join("x"), &[&d, "--shard", "3/2"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a shard I/N"), "{err}");
}

#[test]
fn a_sweep_table_in_the_recipe_adds_axes_and_quoted_values_stay_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let (cache, out) = (tmp.path().join("cache"), tmp.path().join("out"));
    let recipe = tmp.path().join("swept.toml");
    std::fs::write(
        &recipe,
        format!(
            "extends = {:?}\n\n[sweep]\n\"closed.radius\" = [0.5, \"3 px\"]\n",
            repo().join("recipes/demo.toml").to_str().unwrap()
        ),
    )
    .unwrap();
    let r = recipe.to_str().unwrap();
    // a plain run ignores the table
    let o = stylfab(&cache, &["check", r]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (code, err, json) = sweep(
        &cache,
        &out,
        &[
            r,
            "--set",
            "carve.radius='1 px',\"2 px\"",
            "--set",
            "soft.sigma=0.25",
            "--show",
            "dark",
        ],
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(json["axes"], serde_json::json!(["closed.radius", "carve.radius"]));
    assert_eq!(
        json["variants"][1]["params"],
        serde_json::json!([["closed.radius", "0.5"], ["carve.radius", "\"2 px\""]])
    );
    assert_eq!(indices(&json).len(), 4);
    assert_eq!(json["show"], "dark.mask");
    assert_eq!(
        ran_counts(&json)["dark"],
        1,
        "soft.sigma=0.25 is one override, not an axis"
    );
    // --set replaces a [sweep] axis of the same name
    let (code, err, json) = sweep(&cache, &out, &[r, "--set", "closed.radius=1,2,3"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(indices(&json).len(), 3);
    // a bad value makes the variant invalid, named with its error; exit code 2
    let (code, _, json) = sweep(&cache, &out, &[r, "--set", "dark.level=0.5,7"]);
    assert_eq!(code, 2);
    let v = &json["variants"][3];
    assert_eq!(v["status"], "invalid");
    assert!(v["error"].as_str().unwrap().contains("level"), "{v}");
    assert_eq!(json["variants"][0]["status"], "ok");
}

/// Output hashes of every node of a recipe run with `--jobs N` in a fresh store.
fn hashes(recipe: &Path, jobs: &str, tmp: &Path) -> BTreeMap<String, Value> {
    let cache = tmp.join(format!("cache-{jobs}"));
    let report = tmp.join(format!("report-{jobs}.json"));
    let json = run_recipe(common::bin(), &cache, recipe, &report, &["--jobs", jobs]);
    let _ = std::fs::remove_dir_all(&cache);
    node_outputs(&json)
}

#[test]
fn demo_and_watercolor_recipes_give_the_same_bytes_on_one_and_two_threads() {
    let mut recipes: Vec<PathBuf> = std::fs::read_dir(repo().join("recipes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_str().unwrap();
            p.extension().is_some_and(|e| e == "toml")
                && (name.starts_with("demo") || name.starts_with("watercolor"))
        })
        .collect();
    recipes.sort();
    assert!(recipes.len() >= 3, "{recipes:?}");
    for r in &recipes {
        let tmp = tempfile::tempdir().unwrap();
        let one = hashes(r, "1", tmp.path());
        let two = hashes(r, "2", tmp.path());
        assert!(!one.is_empty());
        for (node, h) in &one {
            assert!(h.as_object().is_some_and(|o| !o.is_empty()), "{node} has outputs");
            assert_eq!(Some(h), two.get(node), "{}: node {node}", r.display());
        }
        assert_eq!(one.len(), two.len());
    }
}

/// A recipe of the demo photo, its palette (`paint`, a Data output and the swatches image)
/// and its gray tones (`tone`, the last raster in order, so the default picture's node), with
/// `sweep` as its `[sweep]` table.
fn palette_recipe(dir: &Path, name: &str, sweep: &str) -> PathBuf {
    let photo = repo().join("recipes/assets/skimage_chelsea_cat.png");
    let text = format!(
        "[limits]\nmax_node_memory_mb = 10\n\n[nodes.photo]\nkind = \"load-image\"\npath = {:?}\n\n\
         [nodes.paint]\nkind = \"palette\"\nimage = \"photo\"\nk = 3\n\n\
         [nodes.tone]\nkind = \"grayscale\"\nimage = \"photo\"\n\n{sweep}",
        photo.to_str().unwrap()
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A recipe extending `base` with `rest` after it.
fn child_recipe(dir: &Path, name: &str, base: &Path, rest: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, format!("extends = {:?}\n\n{rest}", base.to_str().unwrap())).unwrap();
    path
}

const PALETTE_SWEEP: &str = "[sweep]\nshow = \"paint.swatches\"\nmeasure = \"paint.palette\"\n";

/// The rows of `sweep.csv` as column -> cell maps.
fn csv_rows(out: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = text.lines();
    let header = csv_cells(lines.next().unwrap());
    let rows = lines
        .map(|l| header.iter().cloned().zip(csv_cells(l)).collect())
        .collect();
    (header, rows)
}

/// The cells of one CSV line, quoted cells unquoted (no cell of these sweeps spans lines).
fn csv_cells(line: &str) -> Vec<String> {
    let (mut cells, mut cell, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                cell.push('"');
            }
            ('"', _) => quoted = !quoted,
            (',', false) => cells.push(std::mem::take(&mut cell)),
            _ => cell.push(c),
        }
    }
    cells.push(cell);
    cells
}

#[test]
fn a_sweep_table_shows_its_picture_and_tabulates_a_data_outputs_fields() {
    let tmp = tempfile::tempdir().unwrap();
    let (cache, out) = (tmp.path().join("cache"), tmp.path().join("out"));
    let recipe = palette_recipe(tmp.path(), "palette.toml", PALETTE_SWEEP);
    let r = recipe.to_str().unwrap();
    // k = 2 and 3 run; swatches of 1024 px break the memory limit; k = 99 is out of range
    let (code, err, json) = sweep(
        &cache,
        &out,
        &[
            r,
            "--zip",
            "--set",
            "paint.k=2,3,3,99",
            "--set",
            "paint.swatch_size=32,32,1024,32",
        ],
    );
    assert_eq!(code, 2, "{err}");
    let status: Vec<&str> = json["variants"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["status"].as_str().unwrap())
        .collect();
    assert_eq!(status, vec!["ok", "ok", "failed", "invalid"]);
    // the picture is the swatches (k squares of 32 px), not the last raster (tone, 451x300)
    assert_eq!(json["show"], "paint.swatches");
    for (i, k) in [(0, 2), (1, 3)] {
        let cell = image::open(out.join(format!("contact/{i}.png"))).unwrap();
        assert_eq!((cell.width(), cell.height()), (32 * k, 32), "variant {i}");
    }
    // the palette's numbers and booleans (iterations, converged) become columns, sorted,
    // after the error and before the output hashes; its colours (an array) do not
    assert_eq!(json["measure"], serde_json::json!(["paint.palette"]));
    let columns = serde_json::json!(["paint.palette.converged", "paint.palette.iterations"]);
    assert_eq!(json["columns"], columns);
    let (header, rows) = csv_rows(&out);
    let at = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(at("paint.palette.converged"), at("error") + 1);
    assert_eq!(at("paint.palette.iterations"), at("error") + 2);
    assert!(at("paint.palette") > at("paint.palette.iterations"), "{header:?}");
    assert!(!header.iter().any(|h| h.starts_with("paint.palette.colors")));
    // the values are the palette's own, as `stylfab run --out` writes it
    for (i, k) in [(0, "2"), (1, "3")] {
        let dir = tmp.path().join(format!("run-{i}"));
        let o = stylfab(
            &cache,
            &[
                "run",
                r,
                "--set",
                &format!("paint.k={k}"),
                "--set",
                "paint.swatch_size=32",
                "--out",
                dir.to_str().unwrap(),
            ],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let palette: Value = serde_json::from_slice(&std::fs::read(dir.join("paint.json")).unwrap()).unwrap();
        assert!(palette["iterations"].as_u64().is_some_and(|n| n > 0), "{palette}");
        assert_eq!(
            rows[i]["paint.palette.iterations"],
            palette["iterations"].to_string()
        );
        assert_eq!(
            rows[i]["paint.palette.converged"],
            palette["converged"].to_string()
        );
        assert_eq!(
            json["variants"][i]["measures"]["paint.palette.iterations"],
            palette["iterations"]
        );
    }
    // a variant that failed or was invalid has empty cells
    for i in [2, 3] {
        assert_eq!(rows[i]["paint.palette.iterations"], "", "variant {i}");
        assert_eq!(rows[i]["paint.palette.converged"], "", "variant {i}");
        assert_eq!(json["variants"][i]["measures"], serde_json::json!({}));
    }
    let html = std::fs::read_to_string(out.join("contact.html")).unwrap();
    assert!(
        html.contains("paint.palette.iterations="),
        "the captions carry the figures"
    );
}

#[test]
fn a_recipe_inherits_its_bases_sweep_table_and_the_child_or_the_command_line_overrides_it() {
    let tmp = tempfile::tempdir().unwrap();
    let (cache, out) = (tmp.path().join("cache"), tmp.path().join("out"));
    let base = palette_recipe(tmp.path(), "base.toml", PALETTE_SWEEP);
    let run = |recipe: &Path, extra: &[&str]| {
        let mut args = vec![recipe.to_str().unwrap()];
        args.extend_from_slice(extra);
        let (code, err, json) = sweep(&cache, &out, &args);
        assert_eq!(code, 0, "{err}");
        (json["show"].clone(), json["columns"].clone())
    };
    let both = serde_json::json!(["paint.palette.converged", "paint.palette.iterations"]);
    // without a table: the last raster, nothing measured
    let bare = palette_recipe(tmp.path(), "bare.toml", "");
    assert_eq!(run(&bare, &[]), (Value::from("tone.gray"), serde_json::json!([])));
    // a child without a table of its own inherits show and measure
    let child = child_recipe(tmp.path(), "child.toml", &base, "[nodes.paint]\nk = 2\n");
    assert_eq!(run(&child, &[]), (Value::from("paint.swatches"), both.clone()));
    // a child's entry replaces its base's, key by key; a path picks one field
    let picky = child_recipe(
        tmp.path(),
        "picky.toml",
        &base,
        "[sweep]\nmeasure = [\"paint.palette:converged\"]\n",
    );
    assert_eq!(
        run(&picky, &[]),
        (
            Value::from("paint.swatches"),
            serde_json::json!(["paint.palette.converged"])
        )
    );
    let quiet = child_recipe(
        tmp.path(),
        "quiet.toml",
        &base,
        "[sweep]\nmeasure = []\nshow = \"tone\"\n",
    );
    assert_eq!(
        run(&quiet, &[]),
        (Value::from("tone.gray"), serde_json::json!([]))
    );
    // --show and --measure override the recipe's
    assert_eq!(
        run(&picky, &["--show", "photo", "--measure", "paint"]),
        (Value::from("photo.image"), both)
    );
}

#[test]
fn a_bad_sweep_reference_names_the_file_and_the_key() {
    let tmp = tempfile::tempdir().unwrap();
    let (cache, out) = (tmp.path().join("cache"), tmp.path().join("out"));
    let cases: [(&str, &[&str]); 7] = [
        (
            "show = \"paint.palette\"",
            &["[sweep] show", "paint.palette is data, not an image"],
        ),
        (
            "show = \"pant\"",
            &["[sweep] show", "no node named \"pant\" (did you mean \"paint\"?)"],
        ),
        (
            "measure = \"paint.swatches\"",
            &["[sweep] measure", "paint.swatches is image, not data"],
        ),
        (
            "measure = [\"paint.palette\", \"tone.nope\"]",
            &[
                "[sweep] measure",
                "node \"tone\" has no output \"nope\"; its outputs are gray",
            ],
        ),
        ("measure = 3", &["[sweep] measure", "not an integer"]),
        (
            "measure = \"paint.palette:\"",
            &["[sweep] measure", "keys joined by dots"],
        ),
        (
            "mesure = \"paint.palette\"",
            &["[sweep] \"mesure\"", "(did you mean \"measure\"?)"],
        ),
    ];
    for (i, (entry, wanted)) in cases.iter().enumerate() {
        let name = format!("bad-{i}.toml");
        let recipe = palette_recipe(tmp.path(), &name, &format!("[sweep]\n{entry}\n"));
        let line = 1 + std::fs::read_to_string(&recipe)
            .unwrap()
            .lines()
            .position(|l| l == *entry)
            .unwrap();
        let (code, err, _) = sweep(&cache, &out, &[recipe.to_str().unwrap()]);
        assert_eq!(code, 2, "{entry}: {err}");
        assert!(err.contains(&format!("{name}:{line}:")), "{entry}: {err}");
        for w in *wanted {
            assert!(err.contains(w), "{entry}: {w:?} is not in {err}");
        }
        assert!(!out.join("sweep.csv").exists(), "{entry}: nothing ran");
    }
    // an inherited mistake names the file it is written in; an option names itself
    let base = palette_recipe(tmp.path(), "bad-base.toml", "[sweep]\nshow = \"pant\"\n");
    let child = child_recipe(tmp.path(), "child.toml", &base, "");
    let (code, err, _) = sweep(&cache, &out, &[child.to_str().unwrap()]);
    assert_eq!(code, 2);
    assert!(
        err.contains("bad-base.toml:18:") && err.contains("[sweep] show"),
        "{err}"
    );
    let (code, err, _) = sweep(
        &cache,
        &out,
        &[child.to_str().unwrap(), "--show", "tone", "--measure", "tone"],
    );
    assert_eq!(code, 2);
    assert!(
        err.contains("--measure: node \"tone\" has no data output"),
        "{err}"
    );
    // a [sweep] that is no table is a recipe error for every command
    let flat = child_recipe(tmp.path(), "flat.toml", &base, "sweep = 3\n");
    let o = stylfab(&cache, &["check", flat.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("flat.toml:3:1: sweep must be a table, not an integer"),
        "{err}"
    );
}

#[test]
fn the_recipes_sweep_tables_name_outputs_their_graphs_have() {
    use stylfab::{filehash::FileHasher, graph, sweep};
    let hasher = FileHasher::new(None);
    let mut woodblocks = 0;
    for recipe in common::files_with_extension(&repo().join("recipes"), "toml") {
        let table = sweep::recipe_sweep(&recipe).unwrap();
        if table.show.is_none() && table.measure.is_empty() {
            continue;
        }
        let g = graph::load(&recipe, &[], &hasher).unwrap_or_else(|d| panic!("{}: {d}", recipe.display()));
        let show = sweep::pick_show(&g, None, table.show.as_ref()).unwrap();
        let measured = sweep::pick_measures(&g, &[], &table.measure).unwrap();
        let name = recipe.file_name().unwrap().to_str().unwrap();
        if name.starts_with("woodblocks-") {
            woodblocks += 1;
            assert_eq!(show, Some(("preview".into(), "unlabelled".into())), "{name}");
            let m: Vec<String> = measured.iter().map(ToString::to_string).collect();
            assert_eq!(m, vec!["check.report:total"], "{name}");
        }
    }
    assert_eq!(woodblocks, 6, "every woodblock recipe has the table, inherited");
}

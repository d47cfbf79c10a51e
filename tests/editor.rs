//! Editing from the live page over HTTP (`stylfab watch --serve`): what the page may write
//! (the painted files the recipe names, the recipe's numeric, boolean and choice
//! parameters, new regions) and everything it may not: no token, a wrong token, a foreign
//! Host or Origin, a file the recipe does not name or that lies outside its folder, a PNG of
//! the wrong size or with soft colours, a body over the limit, a value out of range, a
//! parameter of another type, serving off loopback. Two writers at once never leave a
//! broken file. The browser side is in `editor_browser.rs`.

use std::io::Cursor;
use std::path::Path;

use serde_json::{json, Value};

mod common;

use common::{edit_copy, get_text, send, tactile_copy, Events, Served, EDIT_RECIPE, TACTILE_RECIPE};

fn png(img: &image::RgbImage) -> Vec<u8> {
    let mut out = Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// The scribbles with a `fur` square at (x, y), 6 px wide.
fn with_square(base: &image::RgbImage, x: u32, y: u32) -> image::RgbImage {
    let mut img = base.clone();
    for dy in 0..6 {
        for dx in 0..6 {
            img.put_pixel(x + dx, y + dy, image::Rgb([0xc8, 0x96, 0x5a]));
        }
    }
    img
}

/// The page's address and the session's token.
#[derive(Clone)]
struct Client {
    addr: String,
    token: String,
}

impl Client {
    fn of(served: &Served) -> Client {
        Client {
            addr: served.addr.clone(),
            token: served.token.clone().expect("an editing token"),
        }
    }
}

fn post(served: &Client, target: &str, headers: &[(&str, &str)], body: &[u8]) -> (u16, Value) {
    let mut h = vec![("X-Stylfab-Token", served.token.as_str())];
    h.extend_from_slice(headers);
    let (status, _, body) = send(&served.addr, "POST", target, &h, body);
    (status, serde_json::from_slice(&body).unwrap_or(Value::Null))
}

fn param(served: &Client, node: &str, name: &str, value: Value) -> (u16, Value) {
    let body = json!({"node": node, "param": name, "value": value}).to_string();
    post(served, "/edit/param", &[], body.as_bytes())
}

/// The files in a folder tree, with their contents.
fn tree(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.file_name().is_some_and(|n| n == "cache") {
            continue;
        }
        if p.is_dir() {
            out.extend(tree(&p));
        } else {
            out.push((p.display().to_string(), std::fs::read(&p).unwrap()));
        }
    }
    out.sort();
    out
}

#[test]
fn the_page_writes_only_the_named_files_and_parameters_with_the_token() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = edit_copy(dir.path());
    let mut served = Served::start(dir.path(), &recipe, "--serve", &[]);
    let token = served.token.clone().expect("watch prints an editing token");
    let client = Client::of(&served);
    assert_eq!(token.len(), 32);
    let addr = served.addr.clone();
    let scribbles = dir.path().join("assets/cat-scribbles.png");
    let base = image::open(&scribbles).unwrap().to_rgb8();

    // the page offers the painted file, its photo and the maps below it
    let page = get_text(&addr, "/");
    assert!(page.contains("id=\"editor\""));
    let at = page.find("id=\"edit-config\">").unwrap() + "id=\"edit-config\">".len();
    let cfg: Value = serde_json::from_str(&page[at..at + page[at..].find("</script>").unwrap()]).unwrap();
    let t = &cfg["paints"][0];
    assert_eq!(t["id"], "scribbles.path");
    assert_eq!(
        (t["width"].clone(), t["height"].clone()),
        (json!(451), json!(300))
    );
    assert_eq!(t["regions"]["fur"], "#c8965a");
    let overlays: Vec<&str> = t["overlays"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["name"].as_str().unwrap())
        .collect();
    assert_eq!(overlays, ["semantic.labels", "water.water", "water.unprinted"]);
    assert!(t["photo_src"].as_str().unwrap().starts_with("photo.png?v="));
    // and a control for each numeric, boolean and choice parameter, none for the others
    assert!(page.contains("class=\"pe\" data-type=\"float\" data-node=\"water\" data-param=\"threshold\""));
    assert!(page.contains("data-type=\"choice\" data-node=\"water\" data-param=\"auto_split\""));
    assert!(!page.contains("data-node=\"scribbles\" data-param=\"regions\""));

    // the painted file is read with the token only
    let (status, _, _) = send(&addr, "GET", "/edit/file?target=scribbles.path", &[], b"");
    assert_eq!(status, 403);
    let (status, _, body) = send(
        &addr,
        "GET",
        "/edit/file?target=scribbles.path",
        &[("X-Stylfab-Token", &token)],
        b"",
    );
    assert_eq!(status, 200);
    assert_eq!(body, std::fs::read(&scribbles).unwrap());

    // every refused write, and nothing on disk changes
    let before = tree(dir.path());
    let good = png(&with_square(&base, 10, 10));
    let paint = "/edit/paint?target=scribbles.path";
    for (headers, want) in [
        (vec![], 403),
        (vec![("X-Stylfab-Token", "0123456789abcdef0123456789abcdef")], 403),
        (
            vec![("X-Stylfab-Token", token.as_str()), ("Host", "evil.example")],
            403,
        ),
        (
            vec![
                ("X-Stylfab-Token", token.as_str()),
                ("Origin", "http://evil.example"),
            ],
            403,
        ),
        (vec![("X-Stylfab-Token", token.as_str()), ("Origin", "null")], 403),
    ] {
        let (status, _, body) = send(&addr, "POST", paint, &headers, &good);
        assert_eq!(status, want, "{headers:?}: {}", String::from_utf8_lossy(&body));
    }
    for target in [
        "photo.path",
        "../assets/cat-scribbles.png",
        "scribbles.regions",
        "nope.path",
    ] {
        let (status, reply) = post(&client, &format!("/edit/paint?target={target}"), &[], &good);
        assert_eq!(status, 404, "{target}: {reply}");
    }
    let mut soft = with_square(&base, 10, 10);
    soft.put_pixel(9, 10, image::Rgb([0xc9, 0x97, 0x5b]));
    let small = image::imageops::resize(&base, 450, 300, image::imageops::FilterType::Nearest);
    let mut jpeg = Cursor::new(Vec::new());
    base.write_to(&mut jpeg, image::ImageFormat::Jpeg).unwrap();
    for (body, want, says) in [
        (png(&soft), 400, "pixel (9, 10) is #c9975b"),
        (png(&small), 400, "450x300 px; it must be 451x300"),
        (jpeg.into_inner(), 400, "not a PNG"),
        (vec![0u8; common_limit() + 1], 413, "larger than"),
    ] {
        let (status, reply) = post(&client, paint, &[], &body);
        assert_eq!(status, want, "{reply}");
        assert!(reply["error"].as_str().unwrap().contains(says), "{reply}");
    }
    for (node, name, value, want) in [
        ("water", "threshold", json!(1.5), 400),
        ("water", "threshold", json!("high"), 400),
        ("water", "auto_split", json!("sideways"), 400),
        ("water", "bogus", json!(1), 404),
        ("photo", "path", json!("/etc/passwd"), 404),
        ("scribbles", "regions", json!("x"), 404),
        ("water", "dry", json!("x"), 404),
        ("nonode", "threshold", json!(0.5), 404),
    ] {
        let (status, reply) = param(&client, node, name, value.clone());
        assert_eq!(status, want, "{node}.{name} = {value}: {reply}");
    }
    let (status, _) = post(&client, "/edit/param", &[], b"{not json");
    assert_eq!(status, 400);
    let (status, _) = post(&client, "/edit/param", &[], &vec![b' '; 70 << 10]);
    assert_eq!(status, 413);
    let (status, _) = post(
        &client,
        "/edit/region",
        &[],
        json!({"target": "scribbles.path", "name": "a b", "color": "#123456"})
            .to_string()
            .as_bytes(),
    );
    assert_eq!(status, 400);
    let (status, _) = post(
        &client,
        "/edit/region",
        &[],
        json!({"target": "scribbles.path", "name": "sky", "color": "#c8965a"})
            .to_string()
            .as_bytes(),
    );
    assert_eq!(status, 400, "a colour already a region's");
    for (method, target) in [
        ("PUT", paint),
        ("DELETE", paint),
        ("POST", "/edit/recipe"),
        ("GET", paint),
    ] {
        let (status, _, _) = send(&addr, method, target, &[("X-Stylfab-Token", &token)], &good);
        assert!(status == 404 || status == 405, "{method} {target}: {status}");
    }
    for target in ["/", "/edit.toml", "/assets/cat-scribbles.png"] {
        let (status, _, _) = send(&addr, "POST", target, &[("X-Stylfab-Token", &token)], &good);
        assert_eq!(status, 405, "{target}");
    }
    assert!(tree(dir.path()) == before, "a refused write changed a file");
    let quiet = served.watch.lines_during(std::time::Duration::from_millis(300));
    assert!(!quiet.iter().any(|l| l.starts_with("[watch] run")), "{quiet:?}");

    // a good save: exactly those pixels, the old file kept, only what depends on it re-runs
    let mut events = Events::open(&addr);
    let first_page = events.next();
    let (status, reply) = post(&client, paint, &[], &good);
    assert_eq!(status, 200, "{reply}");
    let saved = image::open(&scribbles).unwrap();
    assert!(matches!(saved, image::DynamicImage::ImageRgb8(_)));
    assert_eq!(saved.to_rgb8(), with_square(&base, 10, 10));
    assert_eq!(
        image::open(dir.path().join("assets/cat-scribbles.bak.png"))
            .unwrap()
            .to_rgb8(),
        base
    );
    let line = served.watch.run_line(2);
    assert!(line.contains("3 ran [scribbles, semantic, water]"), "{line}");
    // the maps laid over the scribbles are pushed as they are computed, before the run's page
    let mut pushed = Vec::new();
    loop {
        let (name, data) = events.next_event();
        match name.as_str() {
            "output" => {
                let d: Value = serde_json::from_str(&data).unwrap();
                let src = d["src"].as_str().unwrap().to_string();
                assert!(
                    src.starts_with(&format!(
                        "live/{}.{}.png?v=",
                        d["node"].as_str().unwrap(),
                        d["port"].as_str().unwrap()
                    )),
                    "{d}"
                );
                pushed.push(format!(
                    "{}.{}",
                    d["node"].as_str().unwrap(),
                    d["port"].as_str().unwrap()
                ));
            }
            "message" if data.parse::<u64>().unwrap() > first_page => break,
            _ => {}
        }
    }
    // (a node's outputs by port name)
    assert_eq!(pushed, ["semantic.labels", "water.unprinted", "water.water"]);

    // a parameter: written with the comments kept, only its node re-runs
    let (status, reply) = param(&client, "water", "threshold", json!(0.4));
    assert_eq!(status, 200, "{reply}");
    let text = std::fs::read_to_string(&recipe).unwrap();
    let want = EDIT_RECIPE.replace(
        "dry = [\"eyes\", \"nose\"] # small and dark\n",
        "dry = [\"eyes\", \"nose\"] # small and dark\nthreshold = 0.4\n",
    );
    assert_eq!(text, want);
    let line = served.watch.run_line(3);
    assert!(line.contains("1 ran [water]"), "{line}");
    // reset: the entry goes and the recipe is as it was
    let (status, _) = param(&client, "water", "threshold", Value::Null);
    assert_eq!(status, 200);
    assert_eq!(std::fs::read_to_string(&recipe).unwrap(), EDIT_RECIPE);
    served.watch.run_line(4);
    // a new region goes into the recipe's table
    let (status, reply) = post(
        &client,
        "/edit/region",
        &[],
        json!({"target": "scribbles.path", "name": "sky", "color": "#80C0FF"})
            .to_string()
            .as_bytes(),
    );
    assert_eq!(status, 200, "{reply}");
    let text = std::fs::read_to_string(&recipe).unwrap();
    assert_eq!(
        text,
        EDIT_RECIPE.replace(
            "background = \"#ebe1d7\"\n",
            "background = \"#ebe1d7\"\nsky = \"#80c0ff\"\n"
        )
    );
}

fn common_limit() -> usize {
    stylfab::edit::MAX_PNG_BYTES
}

#[test]
fn two_writers_at_once_never_leave_a_broken_file_and_each_is_told() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = edit_copy(dir.path());
    let served = Served::start(dir.path(), &recipe, "--serve", &[]);
    let client = Client::of(&served);
    let scribbles = dir.path().join("assets/cat-scribbles.png");
    let base = image::open(&scribbles).unwrap().to_rgb8();
    let a = with_square(&base, 20, 20);
    let b = with_square(&base, 200, 100);
    let mut events = Events::open(&served.addr);
    const ROUNDS: usize = 8;
    std::thread::scope(|s| {
        for (tab, img) in [("taba", &a), ("tabb", &b)] {
            let client = &client;
            s.spawn(move || {
                let bytes = png(img);
                for _ in 0..ROUNDS {
                    let (status, reply) = post(
                        client,
                        "/edit/paint?target=scribbles.path",
                        &[("X-Stylfab-Tab", tab)],
                        &bytes,
                    );
                    assert_eq!(status, 200, "{reply}");
                }
            });
        }
        // meanwhile the file is always one whole version or the other
        s.spawn(|| {
            for _ in 0..40 {
                let now = image::open(&scribbles).unwrap().to_rgb8();
                assert!(now == base || now == a || now == b, "a mixed or broken file");
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
        });
    });
    let now = image::open(&scribbles).unwrap().to_rgb8();
    assert!(now == a || now == b);
    // every page hears of every write, with the writer's tab (the page ignores its own)
    let mut tabs = Vec::new();
    while tabs.len() < 2 * ROUNDS {
        let e = events.next_edit();
        assert_eq!(e["what"], "paint");
        tabs.push(e["tab"].as_str().unwrap().to_string());
    }
    assert_eq!(tabs.iter().filter(|t| *t == "taba").count(), ROUNDS);
    assert_eq!(tabs.iter().filter(|t| *t == "tabb").count(), ROUNDS);
}

#[test]
fn files_outside_the_recipe_folder_and_pages_off_loopback_are_read_only() {
    let dir = tempfile::tempdir().unwrap();
    let inner = dir.path().join("recipe");
    std::fs::create_dir_all(dir.path().join("assets")).unwrap();
    for f in ["skimage_chelsea_cat.png", "cat-scribbles.png"] {
        std::fs::copy(
            common::repo().join("recipes/assets").join(f),
            dir.path().join("assets").join(f),
        )
        .unwrap();
    }
    std::fs::create_dir_all(&inner).unwrap();
    let recipe = inner.join("outside.toml");
    std::fs::write(
        &recipe,
        "[nodes.photo]\nkind = \"load-image\"\npath = \"../assets/skimage_chelsea_cat.png\"\n\
         [nodes.scribbles]\nkind = \"scribbles\"\nimage = \"photo\"\npath = \"../assets/cat-scribbles.png\"\n",
    )
    .unwrap();
    let served = Served::start(&inner, &recipe, "--serve", &[]);
    let client = Client::of(&served);
    let base = image::open(dir.path().join("assets/cat-scribbles.png"))
        .unwrap()
        .to_rgb8();
    let (status, reply) = post(
        &client,
        "/edit/paint?target=scribbles.path",
        &[],
        &png(&with_square(&base, 10, 10)),
    );
    assert_eq!(status, 403, "{reply}");
    assert!(reply["error"]
        .as_str()
        .unwrap()
        .contains("outside the recipe's folder"));
    assert_eq!(
        image::open(dir.path().join("assets/cat-scribbles.png"))
            .unwrap()
            .to_rgb8(),
        base
    );
    drop(served);

    // served on every interface: no token, and every edit refused
    let demo_dir = dir.path().join("demo");
    let recipe = common::demo_copy(&demo_dir);
    let served = Served::start(&demo_dir, &recipe, "--serve=0.0.0.0:0", &[]);
    assert!(served.token.is_none());
    let port = served.addr.rsplit(':').next().unwrap();
    let local = format!("127.0.0.1:{port}");
    let (status, _, body) = send(
        &local,
        "POST",
        "/edit/param",
        &[("X-Stylfab-Token", "x")],
        json!({"node": "dark", "param": "level", "value": 0.5})
            .to_string()
            .as_bytes(),
    );
    assert_eq!(status, 403, "{}", String::from_utf8_lossy(&body));
    assert_eq!(
        std::fs::read_to_string(&recipe).unwrap(),
        std::fs::read_to_string(common::demo()).unwrap()
    );
}

fn page_config(addr: &str) -> Value {
    // (a page this large comes in chunks: their size lines are taken out)
    let raw = get_text(addr, "/");
    let mut page = String::new();
    for (k, piece) in raw.split("\r\n").enumerate() {
        let size_line = k > 0 && !piece.is_empty() && piece.chars().all(|c| c.is_ascii_hexdigit());
        if !size_line {
            page.push_str(piece);
        }
    }
    let at = page.find("id=\"edit-config\">").unwrap() + "id=\"edit-config\">".len();
    let text = &page[at..at + page[at..].find("</script>").unwrap()];
    serde_json::from_str(text).unwrap_or_else(|e| panic!("{e}: {}", &text[..text.len().min(3000)]))
}

#[test]
fn tactile_edits_turn_the_master_and_order_and_explode_parts() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = tactile_copy(dir.path());
    let mut served = Served::start(dir.path(), &recipe, "--serve", &[]);
    let client = Client::of(&served);

    // the page offers the master view to drag, from the azimuth the attribute chose, and
    // the sheet's parts to click
    let cfg = page_config(&served.addr);
    let turn = &cfg["turns"][0];
    assert_eq!(
        (&turn["node"], &turn["param"], &turn["view"]),
        (&json!("cameras"), &json!("azimuth"), &json!("master-view"))
    );
    assert_eq!(turn["set"], json!(false));
    let chosen = turn["value"].as_f64().expect("the chosen azimuth");
    assert_eq!(chosen % 45.0, 0.0, "one of the 8 candidates: {chosen}");
    let pickers = cfg["parts"]["pickers"].as_array().unwrap();
    assert_eq!(pickers.len(), 1);
    let picker = &pickers[0];
    assert_eq!(
        (&picker["node"], &picker["port"]),
        (&json!("sheet"), &json!("layers"))
    );
    assert!(picker["figures"].as_array().unwrap().contains(&json!("picture")));
    let parts: Vec<String> = picker["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    assert!(parts.len() >= 4, "{parts:?}");
    // the picture's cells pick parts (all but perhaps one a nearer part hides whole)
    let mut seen = std::collections::BTreeSet::new();
    for row in picker["rows"].as_array().unwrap() {
        let runs = row.as_array().unwrap();
        let total: i64 = runs.iter().skip(1).step_by(2).map(|n| n.as_i64().unwrap()).sum();
        assert_eq!(
            total as usize,
            picker["width"]
                .as_u64()
                .unwrap()
                .div_ceil(picker["cell"].as_u64().unwrap()) as usize
        );
        seen.extend(
            runs.iter()
                .step_by(2)
                .map(|p| p.as_i64().unwrap())
                .filter(|&p| p >= 0),
        );
    }
    assert!(seen.len() + 1 >= parts.len(), "{seen:?} of {parts:?}");
    assert!(seen.iter().all(|&p| (p as usize) < parts.len()));
    let lists: Vec<(&str, &str)> = cfg["parts"]["lists"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| (l["param"].as_str().unwrap(), l["edit"].as_str().unwrap()))
        .collect();
    assert_eq!(lists, [("order", "order"), ("explode_parts", "set")]);

    // a dragged azimuth: written with the comments kept; the graph and skeleton stay cached
    let (status, reply) = param(&client, "cameras", "azimuth", json!(100.5));
    assert_eq!(status, 200, "{reply}");
    let want = TACTILE_RECIPE.replace("resolution = 64\n", "resolution = 64\nazimuth = 100.5\n");
    assert_eq!(std::fs::read_to_string(&recipe).unwrap(), want);
    let line = served.watch.run_line(2);
    assert!(line.contains("3 ran [cameras, layout, sheet]"), "{line}");
    let cfg = page_config(&served.addr);
    assert_eq!(cfg["turns"][0]["value"], json!(100.5));
    assert_eq!(cfg["turns"][0]["set"], json!(true));
    let (status, _) = param(&client, "cameras", "azimuth", json!(400));
    assert_eq!(status, 400, "out of range");

    // a part sent to the back: the order names every part, it first; only what is placed
    // re-runs
    let parts: Vec<String> = cfg["parts"]["pickers"][0]["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap().to_string())
        .collect();
    let last = parts.last().unwrap().clone();
    let parts_edit = |param: &str, part: &str, what: &str| {
        let body = json!({"node": "layout", "param": param, "part": part, "do": what}).to_string();
        post(&client, "/edit/parts", &[], body.as_bytes())
    };
    let (status, reply) = parts_edit("order", &last, "back");
    assert_eq!(status, 200, "{reply}");
    let mut order = vec![last.clone()];
    order.extend(parts[..parts.len() - 1].iter().cloned());
    let written = format!(
        "paper = \"braille\"\norder = [{}]\n",
        order
            .iter()
            .map(|p| format!("\"{p}\""))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let want = want.replace("paper = \"braille\"\n", &written);
    assert_eq!(std::fs::read_to_string(&recipe).unwrap(), want);
    let line = served.watch.run_line(3);
    assert!(line.contains("2 ran [layout, sheet]"), "{line}");
    let cfg = page_config(&served.addr);
    let now: Vec<&str> = cfg["parts"]["pickers"][0]["parts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p.as_str().unwrap())
        .collect();
    assert_eq!(now, order, "the sheet paints in the new order");

    // explode one part, then take it back: the list goes and the recipe is as before
    let (status, reply) = parts_edit("explode_parts", &last, "toggle");
    assert_eq!(status, 200, "{reply}");
    let exploded = want.replace(&written, &format!("{written}explode_parts = [\"{last}\"]\n"));
    assert_eq!(std::fs::read_to_string(&recipe).unwrap(), exploded);
    let line = served.watch.run_line(4);
    assert!(line.contains("2 ran [layout, sheet]"), "{line}");
    let (status, _) = parts_edit("explode_parts", &last, "toggle");
    assert_eq!(status, 200);
    assert_eq!(std::fs::read_to_string(&recipe).unwrap(), want);
    served.watch.run_line(5);

    // refused: no part of the mesh, a wrong action, a list the page does not edit
    for (param, part, what) in [
        ("order", "wing", "front"),
        ("order", last.as_str(), "toggle"),
        ("explode_parts", last.as_str(), "front"),
    ] {
        let (status, reply) = parts_edit(param, part, what);
        assert_eq!(status, 400, "{param} {part} {what}: {reply}");
    }
    let body = json!({"node": "sheet", "param": "texture", "part": last, "do": "front"}).to_string();
    assert_eq!(post(&client, "/edit/parts", &[], body.as_bytes()).0, 404);
    let body = json!({"node": "layout", "param": "order", "part": last, "do": "front"}).to_string();
    let (status, _, _) = send(&served.addr, "POST", "/edit/parts", &[], body.as_bytes());
    assert_eq!(status, 403, "no token");
    assert_eq!(std::fs::read_to_string(&recipe).unwrap(), want);
}

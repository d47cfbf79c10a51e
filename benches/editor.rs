//! Editor latency (`cargo bench --bench editor`): `stylfab watch --serve` on the editor
//! tests' recipe (photo, scribbles, semantic map, smoothness, water map) with the cat
//! resized to 800x600 px. Measured: (a) in headless Chromium, a stroke's pointer release to
//! the new semantic map loaded on the page (the editor saves 150 ms after the last
//! change), with the release to the save's answer on its own; (b) a parameter change as the
//! page sends it (a POST to `/edit/param`) to the first re-run node starting (the `--report`
//! file's `watch.first_start_unix_ms`). Goals (issue 18): under 1.5 s and under 150 ms. A
//! measured run, not a timed assertion; figures go to the README.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use serde_json::json;

#[path = "../tests/common/mod.rs"]
mod common;

use common::{chromium, edit_copy, get_text, read_json, send, Browser, Devtools, Served};

const STROKES: usize = 10;
const PARAMS: usize = 20;

fn stats(name: &str, mut ms: Vec<f64>) {
    ms.sort_by(f64::total_cmp);
    println!(
        "{name:<52} median {:7.1} ms   min {:7.1}   max {:7.1}   (n = {})",
        ms[ms.len() / 2],
        ms[0],
        ms[ms.len() - 1],
        ms.len()
    );
}

fn unix_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
        * 1000.0
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = edit_copy(dir.path());
    // the photo and its scribbles at 800x600
    let assets = dir.path().join("assets");
    let photo = image::open(assets.join("skimage_chelsea_cat.png"))
        .unwrap()
        .to_rgb8();
    image::imageops::resize(&photo, 800, 600, image::imageops::FilterType::Triangle)
        .save(assets.join("skimage_chelsea_cat.png"))
        .unwrap();
    let scribbles = image::open(assets.join("cat-scribbles.png")).unwrap().to_rgb8();
    image::imageops::resize(&scribbles, 800, 600, image::imageops::FilterType::Nearest)
        .save(assets.join("cat-scribbles.png"))
        .unwrap();
    let report = dir.path().join("report.json");
    let mut served = Served::start(
        dir.path(),
        &recipe,
        "--serve",
        &["--report", report.to_str().unwrap()],
    );
    served
        .watch
        .wait_for("the watching line", |l| l.starts_with("[watch] watching"));
    let token = served.token.clone().unwrap();
    let mut run = 1;

    match chromium() {
        None => println!("(no chromium on PATH: the stroke figures are not measured)"),
        Some(bin) => {
            let url = format!("http://{}/#token={token}", served.addr);
            let browser = Browser::open(&bin, &dir.path().join("profile"), &url);
            let mut dt = Devtools::connect(&browser);
            dt.wait(
                "the editor",
                "document.getElementById('editor').dataset.state==='ready'",
            );
            dt.eval(
                "(function(){var z=document.getElementById('edit-zoom');z.value='1';z.dispatchEvent(new Event('change'));\
                 document.querySelector('#edit-regions [data-region=nose] input').click();})()",
            );
            let rect = dt.eval(
                "(function(){var r=document.getElementById('edit-canvas').getBoundingClientRect();return [r.left,r.top];})()",
            );
            let (left, top) = (rect[0].as_f64().unwrap(), rect[1].as_f64().unwrap());
            let (mut saved, mut shown) = (vec![], vec![]);
            for round in 0..STROKES {
                let before = dt.eval("document.querySelector('#node-semantic img.map').getAttribute('src')");
                let y = top + 560.5 - 8.0 * round as f64;
                dt.mouse("mousePressed", left + 600.5, y);
                dt.mouse("mouseMoved", left + 640.5, y);
                dt.mouse("mouseReleased", left + 640.5, y);
                let t0 = Instant::now();
                let s = dt.wait(
                    "the save",
                    "document.getElementById('editor').dataset.state==='saved'",
                );
                let seen = dt.wait(
                    "the new semantic map",
                    &format!(
                        "(function(){{var i=document.querySelector('#node-semantic img.map');\
                         return !!i&&i.getAttribute('src')!=={before}&&i.complete&&i.naturalWidth>0;}})()"
                    ),
                );
                saved.push((s - t0).as_secs_f64() * 1000.0);
                shown.push((seen - t0).as_secs_f64() * 1000.0);
                run += 1;
                let line = served.watch.run_line(run);
                if round == STROKES - 1 {
                    println!("(the last stroke's run: {line})");
                }
                // the next stroke starts from a settled page: the browser shows the served one
                let page = get_text(&served.addr, "/");
                let at = page.find("id=\"node-semantic\"").unwrap();
                let src = &page[at..];
                let src = &src[src.find("src=\"").unwrap() + 5..];
                let src = src[..src.find('"').unwrap()].replace("&amp;", "&");
                dt.wait(
                    "the served page",
                    &format!(
                        "(function(){{var i=document.querySelector('#node-semantic img.map');return !!i&&i.getAttribute('src')==={};}})()",
                        json!(src)
                    ),
                );
                dt.eval("document.getElementById('editor').dataset.state='ready'");
            }
            stats("stroke release -> saved (incl. 150 ms pause)", saved);
            stats("stroke release -> new semantic map shown", shown);
        }
    }

    let mut started = vec![];
    for round in 0..PARAMS {
        let value = 0.30 + 0.01 * round as f64;
        let body = json!({"node": "water", "param": "threshold", "value": value}).to_string();
        let wall = unix_ms();
        let (status, _, reply) = send(
            &served.addr,
            "POST",
            "/edit/param",
            &[("X-Stylfab-Token", token.as_str())],
            body.as_bytes(),
        );
        assert_eq!(status, 200, "{}", String::from_utf8_lossy(&reply));
        run += 1;
        served.watch.run_line(run);
        let deadline = Instant::now() + Duration::from_secs(30);
        let first = loop {
            let r = read_json(&report);
            if r["watch"]["run"] == run {
                break r["watch"]["first_start_unix_ms"].as_f64().unwrap();
            }
            assert!(Instant::now() < deadline, "no report of run {run}");
            std::thread::sleep(Duration::from_millis(10));
        };
        started.push(first - wall);
    }
    stats("parameter POST -> first node started", started);
}

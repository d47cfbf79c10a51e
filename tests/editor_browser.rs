//! The live page's editor in headless Chromium, driven through the DevTools protocol: a
//! stroke painted with synthetic pointer events lands in the scribble PNG as exactly the
//! brush's pixels, the run re-runs what depends on it and the page shows the new semantic
//! map; a parameter typed into its control lands in the recipe with the comments kept and
//! re-runs only its node. Skips, saying why, when Chromium is not installed (`.ci/run`
//! installs Debian's `chromium`). With `STYLFAB_SCREENSHOT=<file.png>` it also saves a
//! screenshot of the editor there (the README's `docs/editor.png`).

use std::time::Instant;

use serde_json::json;

mod common;

use common::{chromium, edit_copy, Browser, Devtools, Served, EDIT_RECIPE};

/// The `nose` region's colour.
const NOSE: [u8; 3] = [0xe6, 0x5a, 0x50];

#[test]
fn a_stroke_and_a_parameter_typed_in_the_browser_reach_the_files_and_the_run() {
    let Some(bin) = chromium() else {
        eprintln!(
            "skipped: no chromium on PATH (Debian: apt-get install chromium; .ci/run installs it), \
             so the editor cannot be driven in a browser"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let recipe = edit_copy(dir.path());
    let mut served = Served::start(dir.path(), &recipe, "--serve", &[]);
    let token = served.token.clone().unwrap();
    let scribbles = dir.path().join("assets/cat-scribbles.png");
    let base = image::open(&scribbles).unwrap().to_rgb8();
    let url = format!("http://{}/#token={token}", served.addr);
    let browser = Browser::open(&bin, &dir.path().join("profile"), &url);
    let mut dt = Devtools::connect(&browser);
    dt.wait(
        "the editor loaded",
        "document.getElementById('editor').dataset.state==='ready'",
    );
    assert_eq!(
        dt.eval("location.hash"),
        json!(""),
        "the token leaves the address bar"
    );

    // 1:1 zoom, a 2 mm brush (2.255 px/mm: a radius of 2.255 px), the nose region
    dt.eval(
        "(function(){var z=document.getElementById('edit-zoom');z.value='1';z.dispatchEvent(new Event('change'));\
         document.getElementById('edit-brush').value='2';\
         document.querySelector('#edit-regions [data-region=nose] input').click();})()",
    );
    let rect = dt.eval(
        "(function(){var r=document.getElementById('edit-canvas').getBoundingClientRect();return [r.left,r.top,r.width,r.height];})()",
    );
    let [left, top, width, height] = [0, 1, 2, 3].map(|i| rect[i].as_f64().unwrap());
    assert_eq!((width, height), (451.0, 300.0));
    let semantic_before = dt.eval("document.querySelector('#node-semantic img.map').getAttribute('src')");

    // a stroke along row 280 from x = 300 to 340
    let (y, x0, x1) = (280u32, 300u32, 340u32);
    let at = |x: u32| (left + x as f64 + 0.5, top + y as f64 + 0.5);
    let (px, py) = at(x0);
    dt.mouse("mousePressed", px, py);
    for x in (x0 + 10..=x1).step_by(10) {
        let (px, py) = at(x);
        dt.mouse("mouseMoved", px, py);
    }
    let (px, py) = at(x1);
    dt.mouse("mouseReleased", px, py);
    let released = Instant::now();

    // the file gains exactly the discs along the stroke, in the region's colour
    let r = 2.0 * (451.0 / 200.0) / 2.0;
    let mut want = base.clone();
    for cx in x0..=x1 {
        for dy in -3i32..=3 {
            for dx in -3i32..=3 {
                if (dx * dx + dy * dy) as f64 <= r * r {
                    want.put_pixel((cx as i32 + dx) as u32, (y as i32 + dy) as u32, image::Rgb(NOSE));
                }
            }
        }
    }
    assert_ne!(want, base);
    dt.wait(
        "the save",
        "document.getElementById('editor').dataset.state==='saved'",
    );
    assert_eq!(
        image::open(&scribbles).unwrap().to_rgb8(),
        want,
        "exactly the stroke's pixels"
    );
    let line = served.watch.run_line(2);
    assert!(line.contains("3 ran [scribbles, semantic, water]"), "{line}");
    let shown = dt.wait(
        "the new semantic map",
        &format!(
            "(function(){{var i=document.querySelector('#node-semantic img.map');\
             return !!i&&i.getAttribute('src')!=={semantic_before}&&i.complete&&i.naturalWidth>0;}})()"
        ),
    );
    eprintln!("stroke release -> new semantic map shown: {:?}", shown - released);

    // a parameter typed into its control
    dt.eval(
        "(function(){var e=document.querySelector('input.pe[data-node=water][data-param=threshold]');e.focus();e.select();})()",
    );
    dt.call("Input.insertText", json!({"text": "0.4"}));
    dt.eval("document.activeElement.blur()");
    let line = served.watch.run_line(3);
    assert!(line.contains("1 ran [water]"), "{line}");
    let text = std::fs::read_to_string(&recipe).unwrap();
    assert_eq!(
        text,
        EDIT_RECIPE.replace(
            "dry = [\"eyes\", \"nose\"] # small and dark\n",
            "dry = [\"eyes\", \"nose\"] # small and dark\nthreshold = 0.4\n"
        )
    );
    dt.wait(
        "the parameter marked as changed",
        "(function(){var r=document.querySelector('#node-water tr[data-param=threshold]');return !!r&&r.className==='changed';})()",
    );

    if let Some(path) = std::env::var_os("STYLFAB_SCREENSHOT") {
        dt.eval(
            "(function(){var c=document.querySelector('#edit-overlays input[data-overlay=\"semantic.labels\"]');c.click();})()",
        );
        dt.wait(
            "the overlay",
            "(function(){var i=document.querySelector('img.overlay[data-overlay=\"semantic.labels\"]');return !i.hidden&&i.complete;})()",
        );
        let shot = dt.screenshot(Some(
            json!({"x": 0, "y": 0, "width": 1280, "height": 560, "scale": 1}),
        ));
        std::fs::write(&path, shot).unwrap();
    }
}

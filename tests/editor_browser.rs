//! The live page's editor in headless Chromium, driven through the DevTools protocol: a
//! stroke painted with synthetic pointer events lands in the scribble PNG as exactly the
//! brush's pixels, the run re-runs what depends on it and the page shows the new semantic
//! map; a parameter typed into its control lands in the recipe with the comments kept and
//! re-runs only its node; undo, redo, fill and erase are saved exactly; another tab's save is
//! told and loaded; on a tactile sheet, a drag across the master view turns the master
//! camera's azimuth and a part clicked on the sheet is sent to the back. Skips, saying why, when Chromium is not installed (`.ci/run`
//! installs Debian's `chromium`). With `STYLFAB_SCREENSHOT=<file.png>` it also saves a
//! screenshot of the editor there (the README's `docs/editor.png`).

use std::time::Instant;

use serde_json::json;

mod common;

use common::{chromium, edit_copy, send, tactile_copy, Browser, Devtools, Served, EDIT_RECIPE};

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

    // a stroke along row 254 from x = 280 to 320, on the paper
    let (y, x0, x1) = (254u32, 280u32, 320u32);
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
    let stroke = |px: u32, py: u32| in_stroke(px, py, (x0, x1, y), r);
    assert!(
        base.enumerate_pixels()
            .all(|(px, py, p)| !stroke(px, py) || p.0 == [255; 3]),
        "the stroke is drawn on the paper"
    );
    let mut want = base.clone();
    for (px, py, p) in want.enumerate_pixels_mut() {
        if stroke(px, py) {
            *p = image::Rgb(NOSE);
        }
    }
    assert_ne!(want, base);
    let saved = dt.wait(
        "the save",
        "document.getElementById('editor').dataset.state==='saved'",
    );
    assert_eq!(
        image::open(&scribbles).unwrap().to_rgb8(),
        want,
        "exactly the stroke's pixels"
    );
    let line = served.watch.run_line(2);
    eprintln!(
        "stroke release -> saved: {:?}; in the page: {}; {line}",
        saved - released,
        dt.eval("JSON.stringify(stylfabEditor.times)")
    );
    assert!(line.contains("3 ran [scribbles, semantic, water]"), "{line}");
    let shown = dt.wait(
        "the new semantic map",
        &format!(
            "(function(){{var i=document.querySelector('#node-semantic img.map');\
             return !!i&&i.getAttribute('src')!=={semantic_before}&&i.complete&&i.naturalWidth>0;}})()"
        ),
    );
    eprintln!("stroke release -> new semantic map shown: {:?}", shown - released);

    // a parameter typed into its control, once the page of run 2 is in (the overlay shows
    // before it)
    dt.wait(
        "the page of run 2",
        "document.title.indexOf('run 2 ')>=0&&document.title.indexOf('running')<0",
    );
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

    // undo and redo, fill and erase: each saved, each exactly
    let saved_after = |dt: &mut Devtools, action: &str| {
        dt.eval(&format!(
            "(function(){{document.getElementById('editor').dataset.state='busy';{action}}})()"
        ));
        dt.wait(
            "the save",
            "document.getElementById('editor').dataset.state==='saved'",
        );
        image::open(&scribbles).unwrap().to_rgb8()
    };
    assert_eq!(
        saved_after(&mut dt, "document.getElementById('edit-undo').click();"),
        base
    );
    assert_eq!(
        saved_after(&mut dt, "document.getElementById('edit-redo').click();"),
        want
    );
    dt.eval(
        "(function(){document.querySelector('input[name=edit-tool][value=fill]').click();\
         document.querySelector('#edit-regions [data-region=fur] input').click();})()",
    );
    let (px, py) = at(300);
    dt.eval("document.getElementById('editor').dataset.state='busy'");
    dt.mouse("mousePressed", px, py);
    dt.mouse("mouseReleased", px, py);
    dt.wait(
        "the save",
        "document.getElementById('editor').dataset.state==='saved'",
    );
    // the stroke lies on the paper here, so the fill takes exactly its pixels
    let mut fur = want.clone();
    for (px, py, p) in fur.enumerate_pixels_mut() {
        if stroke(px, py) {
            *p = image::Rgb([0xc8, 0x96, 0x5a]);
        }
    }
    assert_eq!(
        image::open(&scribbles).unwrap().to_rgb8(),
        fur,
        "the stroke filled with fur"
    );
    dt.eval("document.querySelector('input[name=edit-tool][value=erase]').click()");
    dt.eval("document.getElementById('editor').dataset.state='busy'");
    let (px, py) = at(x0);
    dt.mouse("mousePressed", px, py);
    let (px, py) = at(x1);
    dt.mouse("mouseMoved", px, py);
    dt.mouse("mouseReleased", px, py);
    dt.wait(
        "the save",
        "document.getElementById('editor').dataset.state==='saved'",
    );
    assert_eq!(
        image::open(&scribbles).unwrap().to_rgb8(),
        base,
        "the stroke erased to paper"
    );
    dt.eval("document.querySelector('input[name=edit-tool][value=paint]').click()");

    // another tab saves: this one is told and, with nothing unsaved, loads that version
    let mut other = base.clone();
    for dx in 0..4 {
        other.put_pixel(100 + dx, 250, image::Rgb([0xc8, 0x96, 0x5a]));
    }
    let mut bytes = std::io::Cursor::new(Vec::new());
    other.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
    let (status, _, _) = send(
        &served.addr,
        "POST",
        "/edit/paint?target=scribbles.path",
        &[("X-Stylfab-Token", &token), ("X-Stylfab-Tab", "othertab")],
        bytes.get_ref(),
    );
    assert_eq!(status, 200);
    dt.wait(
        "the other tab's save told and loaded",
        "(function(){var E=stylfabEditor;return document.getElementById('edit-status').textContent.indexOf('another tab saved')===0\
         &&E.lab[250*E.w+101]===E.pal.findIndex(function(p){return p.name==='fur';});})()",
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

/// Whether pixel (x, y) is under a stroke along row `y0` from `x0` to `x1` with a brush of
/// radius `r` px: within `r` of a pixel of the row, as the editor stamps it.
fn in_stroke(x: u32, y: u32, (x0, x1, y0): (u32, u32, u32), r: f64) -> bool {
    let dy = y as f64 - y0 as f64;
    (x0..=x1).any(|cx| {
        let dx = x as f64 - cx as f64;
        dx * dx + dy * dy <= r * r
    })
}

#[test]
fn dragging_the_master_view_turns_it_and_a_clicked_part_goes_to_the_back() {
    let Some(bin) = chromium() else {
        eprintln!("skipped: no chromium on PATH (Debian: apt-get install chromium)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let recipe = tactile_copy(dir.path());
    let mut served = Served::start(dir.path(), &recipe, "--serve", &[]);
    let token = served.token.clone().unwrap();
    let url = format!("http://{}/#token={token}", served.addr);
    let browser = Browser::open(&bin, &dir.path().join("profile"), &url);
    let mut dt = Devtools::connect(&browser);
    let view = "#node-cameras figure[data-port=master-view] img.map";
    dt.wait(
        "the master view, draggable",
        &format!("(function(){{var i=document.querySelector('{view}');return !!i&&i.dataset.turn==='cameras.azimuth'&&i.complete&&i.naturalWidth>0;}})()"),
    );
    let chosen = dt.eval("JSON.parse(document.getElementById('edit-config').textContent).turns[0].value");
    let chosen = chosen.as_f64().unwrap();
    dt.eval(&format!(
        "document.querySelector('{view}').scrollIntoView({{block:'center'}})"
    ));
    let rect = dt.eval(&format!(
        "(function(){{var r=document.querySelector('{view}').getBoundingClientRect();return [r.left,r.top,r.width,r.height];}})()"
    ));
    let [left, top, width, height] = [0, 1, 2, 3].map(|i| rect[i].as_f64().unwrap());
    // half the image's width to the right: a quarter turn, the eye going the other way
    let y = top + height / 2.0;
    dt.mouse("mousePressed", left + width * 0.25, y);
    for k in 1..=5 {
        dt.mouse("mouseMoved", left + width * (0.25 + 0.1 * k as f64), y);
    }
    dt.mouse("mouseReleased", left + width * 0.75, y);
    let want = (chosen - 90.0).rem_euclid(360.0);
    let line = served.watch.run_line(2);
    assert!(line.contains("3 ran [cameras, layout, sheet]"), "{line}");
    let text = std::fs::read_to_string(&recipe).unwrap();
    assert!(
        text.contains(&format!("resolution = 64\nazimuth = {want:?}\n")),
        "{chosen} -> {want}: {text}"
    );
    assert!(
        text.contains("candidates = 8 # every 45 degrees\n"),
        "comments kept"
    );

    // the sheet's picture: click the front part, send it to the back
    let pic = "#node-sheet figure[data-port=picture] img.map";
    dt.wait(
        "the sheet, pickable, after the re-run",
        &format!("(function(){{var i=document.querySelector('{pic}');return !!i&&i.dataset.pick==='sheet.layers'&&i.complete&&i.naturalWidth>0&&JSON.parse(document.getElementById('edit-config').textContent).turns[0].set;}})()"),
    );
    // a cell of the front part (the last the layers name): the middle of its longest run, away
    // from the parts it meets at its joints
    let cell = dt.eval(
        "(function(){var p=JSON.parse(document.getElementById('edit-config').textContent).parts.pickers[0],k=p.parts.length-1,b=null;\
         for(var y=0;y<p.rows.length;y++){var r=p.rows[y];for(var i=0,x=0;i<r.length;i+=2){if(r[i]===k&&(!b||r[i+1]>b[6]))b=[x+r[i+1]/2,y+0.5,p.cell,p.width,p.height,p.parts[k],r[i+1]];x+=r[i+1];}}return b;})()",
    );
    let (cx, cy, size, w, h) = (
        cell[0].as_f64().unwrap(),
        cell[1].as_f64().unwrap(),
        cell[2].as_f64().unwrap(),
        cell[3].as_f64().unwrap(),
        cell[4].as_f64().unwrap(),
    );
    let part = cell[5].as_str().unwrap().to_string();
    dt.eval(&format!(
        "document.querySelector('{pic}').scrollIntoView({{block:'center'}})"
    ));
    let rect = dt.eval(&format!(
        "(function(){{var r=document.querySelector('{pic}').getBoundingClientRect();return [r.left,r.top,r.width,r.height];}})()"
    ));
    let [left, top, width, height] = [0, 1, 2, 3].map(|i| rect[i].as_f64().unwrap());
    let (x, y) = (left + cx * size * width / w, top + cy * size * height / h);
    dt.mouse("mousePressed", x, y);
    dt.mouse("mouseReleased", x, y);
    dt.wait(
        "the part's menu",
        &format!("(function(){{var m=document.getElementById('part-menu');return !!m&&m.dataset.part==={part:?};}})()"),
    );
    dt.eval("document.querySelector('#part-menu button[data-do=back]').click()");
    let line = served.watch.run_line(3);
    assert!(line.contains("ran [layout, sheet]"), "{line}");
    let text = std::fs::read_to_string(&recipe).unwrap();
    assert!(
        text.contains(&format!("paper = \"braille\"\norder = [\"{part}\", ")),
        "{part} first: {text}"
    );
}

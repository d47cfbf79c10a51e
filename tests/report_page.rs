//! The report page: `stylfab report` writes it, `stylfab watch --serve` serves it and keeps
//! it live. The last test loads it in headless Chromium, edits the recipe and sees the open
//! page change; it skips, saying why, when Chromium is not installed (`.ci/run` installs
//! Debian's `chromium`).

use std::collections::BTreeSet;
use std::io::Read;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

mod common;

use common::{chromium, chromium_command, edit, get_text, request, Browser, Events, Served};

/// The demo's nodes and the output ports each shows.
const DEMO: &[(&str, &[&str])] = &[
    ("photo", &["image"]),
    ("gray", &["gray"]),
    ("soft", &["blurred"]),
    ("dark", &["mask"]),
    ("closed", &["mask"]),
    ("carve", &["mask"]),
];

/// The `<tag ...>...` element (up to its closing tag) around the first `marker` in `html`;
/// `what` names it when it is missing.
fn element<'a>(html: &'a str, marker: &str, tag: &str, what: &str) -> &'a str {
    let at = html.find(marker).unwrap_or_else(|| panic!("no {what}"));
    let start = html[..at].rfind(&format!("<{tag}")).unwrap();
    let end = at + html[at..].find(&format!("</{tag}>")).unwrap();
    &html[start..end]
}

/// The text of one node's `<article>`.
fn article<'a>(html: &'a str, node: &str) -> &'a str {
    element(
        html,
        &format!("id=\"node-{node}\""),
        "article",
        &format!("article for node {node}"),
    )
}

/// Every `src="..."` in a piece of HTML.
fn sources(html: &str) -> Vec<String> {
    html.split("src=\"")
        .skip(1)
        .map(|s| s[..s.find('"').unwrap()].replace("&amp;", "&"))
        .collect()
}

/// The table row of one parameter in an article.
fn param_row<'a>(art: &'a str, param: &str) -> &'a str {
    element(
        art,
        &format!("data-param=\"{param}\""),
        "tr",
        &format!("row for {param}"),
    )
}

#[test]
fn report_writes_a_self_contained_page() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("page");
    let status = common::command(common::bin(), &dir.path().join("cache"))
        .args(["report", common::demo().to_str().unwrap(), "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    // nothing from elsewhere: every source is a file beside the page
    for src in sources(&html) {
        assert!(!src.contains(':') && !src.starts_with('/'), "{src}");
        let bytes = std::fs::read(out.join(&src)).unwrap_or_else(|_| panic!("{src} is missing"));
        assert!(bytes.starts_with(b"\x89PNG"), "{src} is not a PNG");
    }
    for (node, ports) in DEMO {
        let art = article(&html, node);
        assert!(art.contains("data-status=\"ran\""), "{node}");
        for port in *ports {
            let fig = &art[art.find(&format!("data-port=\"{port}\"")).unwrap()..];
            let fig = &fig[..fig.find("</figure>").unwrap()];
            assert_eq!(sources(fig).len(), 1, "{node}.{port}: {fig}");
        }
    }
    // parameters that differ from the defaults are marked, the others are not
    assert!(param_row(article(&html, "gray"), "method").contains("class=\"changed\""));
    assert!(param_row(article(&html, "soft"), "sigma").contains("default 1 mm"));
    let op = param_row(article(&html, "closed"), "operation");
    assert!(
        op.contains("class=\"unchanged\"") && op.contains("set to the default"),
        "{op}"
    );
    // the graph: one box per node, one edge per wire
    assert_eq!(html.matches("class=\"gnode status-ran\"").count(), 6);
    assert_eq!(html.matches("class=\"edge\"").count(), 5);
    // the mask area is the white pixels at the print's scale (451 px on 150 mm)
    let carve = image::open(out.join("carve.png")).unwrap().to_luma8();
    let white = carve.pixels().filter(|p| p.0[0] == 255).count() as f64;
    let px_per_mm = 451.0 / 150.0;
    let art = article(&html, "carve");
    let at = art.find("data-mm2=\"").unwrap() + "data-mm2=\"".len();
    let mm2: f64 = art[at..at + art[at..].find('"').unwrap()].parse().unwrap();
    assert!(
        (mm2 - white / (px_per_mm * px_per_mm)).abs() < 0.01,
        "{mm2} mm² vs {white} px"
    );
}

#[test]
fn the_served_page_updates_shows_errors_and_serves_only_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let served = Served::demo(dir.path(), "--serve", &[]);
    let (addr, recipe) = (served.addr.clone(), served.recipe.clone());
    let page = get_text(&addr, "/");
    assert!(page.contains("run 1"), "{page}");
    let (status, head, body) = request(&addr, "GET", "/carve.png");
    assert_eq!(status, 200);
    assert!(head.to_lowercase().contains("content-type: image/png"));
    assert!(body.starts_with(b"\x89PNG"));
    // only the page's own files
    for path in [
        "/../Cargo.toml",
        "/%2e%2e/Cargo.toml",
        "/..%2fCargo.toml",
        "//etc/passwd",
        "/demo.toml",
        "/assets/skimage_chelsea_cat.png",
        "/assets/",
        "/index.html/",
    ] {
        assert_eq!(request(&addr, "GET", path).0, 404, "{path}");
    }
    assert_eq!(request(&addr, "POST", "/").0, 405);

    let mut events = Events::open(&addr);
    let first = events.next();
    // a parameter edit: a new page number, the new value on the page
    let saved = Instant::now();
    edit(&recipe, "level = 0.45", "level = 0.5");
    assert!(events.next() > first);
    let latency = saved.elapsed();
    let page = get_text(&addr, "/");
    eprintln!(
        "save -> event: {latency:?}, -> page fetched: {:?}",
        saved.elapsed()
    );
    assert!(page.contains("run 2"));
    let dark = &page[page.find("id=\"node-dark\"").unwrap()..];
    assert!(dark[..dark.find("</table>").unwrap()].contains("<td class=\"value\">0.5</td>"));

    // an invalid edit: the diagnostics on the page, above the last good run
    edit(&recipe, "level = 0.5", "level = 7");
    events.next();
    let page = get_text(&addr, "/");
    assert!(
        page.contains("id=\"problems\"") && page.contains("7 is out of range 0..=1"),
        "{page}"
    );
    assert!(
        page.contains("id=\"node-carve\""),
        "the last good run stays shown"
    );

    // a node that fails: its error on the page
    std::fs::write(
        dir.path().join("assets/broken.png"),
        b"\x89PNG\r\n\x1a\nnot really",
    )
    .unwrap();
    edit(&recipe, "level = 7", "level = 0.5");
    events.next();
    edit(&recipe, "skimage_chelsea_cat.png", "broken.png");
    events.next();
    let page = get_text(&addr, "/");
    assert!(!page.contains("id=\"problems\""), "valid again");
    let failures = &page[page.find("id=\"failures\"").expect("failed nodes listed")..];
    assert!(failures[..failures.find("</section>").unwrap()].contains("photo"));
    assert!(page.contains("data-node=\"carve\" data-status=\"skipped\""));
}

/// The first output of the demo page that is missing or whose image has not loaded.
fn unshown_outputs(dom: &str) -> Option<String> {
    for (node, ports) in DEMO {
        let art = article(dom, node);
        for port in *ports {
            let Some(at) = art.find(&format!("data-port=\"{port}\"")) else {
                return Some(format!("{node}.{port} missing"));
            };
            let fig = &art[at..];
            let fig = &fig[..fig.find("</figure>").unwrap_or(fig.len())];
            if !(fig.contains("<img") && fig.contains("data-loaded=\"1\"")) {
                return Some(format!("{node}.{port} not shown: {fig}"));
            }
        }
    }
    None
}

/// The DOM of a page after its load event, as Chromium sees it. (No virtual time budget:
/// virtual time never advances while the page's event stream is open.)
fn dump_dom(bin: &Path, profile: &Path, url: &str) -> String {
    // --timeout stops loading after 10 s and dumps what is there: with the page's event stream
    // open, headless Chromium otherwise now and then never reports the load as finished
    let mut child = chromium_command(bin, profile)
        .arg("--timeout=10000")
        .arg("--dump-dom")
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        stdout.read_to_string(&mut s).map(|_| s)
    });
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "chromium --dump-dom failed: {status}");
            break;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium --dump-dom did not finish within 60 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    reader.join().unwrap().unwrap()
}

#[test]
fn the_page_in_a_browser_shows_every_output_and_follows_edits() {
    let Some(bin) = chromium() else {
        eprintln!(
            "skipped: no chromium on PATH (Debian: apt-get install chromium; .ci/run installs it), \
             so the page cannot be loaded in a browser"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let served = Served::demo(dir.path(), "--serve", &[]);
    let (recipe, url) = (served.recipe.clone(), format!("http://{}/", served.addr));

    // every node's outputs are there and every image has loaded. Headless Chromium now and
    // then leaves an image of this page unloaded within its 10 s budget (seen in about one
    // dump in four on this 2-core box, never in a real browser), so a dump is retried with a
    // fresh profile before the test gives up; every attempt's problem is reported.
    let mut problems = Vec::new();
    let mut dom = String::new();
    for attempt in 1..=4 {
        dom = dump_dom(&bin, &dir.path().join(format!("profile-1-{attempt}")), &url);
        match unshown_outputs(&dom) {
            None => break,
            Some(p) => problems.push(format!("attempt {attempt}: {p}")),
        }
    }
    assert!(unshown_outputs(&dom).is_none(), "{}", problems.join("\n"));
    let before: BTreeSet<String> = sources(article(&dom, "carve")).into_iter().collect();

    // an open page follows an edit by itself
    let browser = Browser::open(&bin, &dir.path().join("profile-2"), &url);
    let (first, _) = browser.wait_title(|t| t.contains("run 1"));
    let saved = Instant::now();
    edit(&recipe, "radius = 1.0", "radius = 1.5");
    let (second, at) = browser.wait_title(|t| t.contains("run 2"));
    eprintln!(
        "save -> the open page's title changed: {:?} ({first:?} -> {second:?})",
        at - saved
    );
    assert!(second.contains("2 ran"), "{second}");
    drop(browser);

    // and what it shows is the new result
    let dom = dump_dom(&bin, &dir.path().join("profile-3"), &url);
    let closed = article(&dom, "closed");
    assert!(param_row(closed, "radius").contains("1.5 mm"));
    let after: BTreeSet<String> = sources(article(&dom, "carve")).into_iter().collect();
    assert_ne!(before, after, "carve's image is the new one");
}

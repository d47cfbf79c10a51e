//! Watch-mode latency (`cargo bench --bench watch`): a copy of the demo recipe is edited
//! (an atomic save of a new threshold, so three nodes re-run) while `stylfab watch --serve`
//! runs; measured from just before the save to (a) the first re-run node starting (the
//! `--report` file's `watch.first_start_unix_ms`), (b) the page's server-sent event, (c) the
//! new page fetched and (d), when Chromium is installed, an open page's title showing the
//! new run. A measured run, not a timed assertion; figures go to the README.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

#[path = "../tests/common/mod.rs"]
mod common;

use common::{chromium, request, save, Browser, Events, Served};

const ROUNDS: usize = 20;

fn stats(name: &str, mut ms: Vec<f64>) {
    ms.sort_by(f64::total_cmp);
    println!(
        "{name:<44} median {:6.1} ms   min {:6.1}   max {:6.1}   (n = {})",
        ms[ms.len() / 2],
        ms[0],
        ms[ms.len() - 1],
        ms.len()
    );
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("report.json");
    let mut served = Served::demo(dir.path(), "--serve", &["--report", report.to_str().unwrap()]);
    served
        .watch
        .wait_for("the watching line", |l| l.starts_with("[watch] watching"));
    let (addr, recipe) = (served.addr.clone(), served.recipe.clone());
    let text = std::fs::read_to_string(&recipe).unwrap();

    let browser =
        chromium().map(|bin| Browser::open(&bin, &dir.path().join("profile"), &format!("http://{addr}/")));
    if browser.is_none() {
        println!("(no chromium on PATH: the in-browser figure is not measured)");
    }

    let mut events = Events::open(&addr);
    let mut seen = events.next();
    if let Some(b) = &browser {
        while !b.title().is_some_and(|t| t.contains("run 1")) {
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    let (mut start, mut event, mut fetched, mut shown) = (vec![], vec![], vec![], vec![]);
    for round in 0..ROUNDS {
        let level = format!("level = {:.3}", 0.40 + 0.004 * round as f64);
        let wall = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap()
            .as_secs_f64()
            * 1000.0;
        let t0 = Instant::now();
        save(&recipe, &text.replacen("level = 0.45", &level, 1));
        loop {
            let s = events.next();
            if s > seen {
                seen = s;
                break;
            }
        }
        event.push(t0.elapsed().as_secs_f64() * 1000.0);
        let (_, _, page) = request(&addr, "GET", "/");
        fetched.push(t0.elapsed().as_secs_f64() * 1000.0);
        assert!(String::from_utf8_lossy(&page).contains(&format!("run {}", round + 2)));
        if let Some(b) = &browser {
            let want = format!("run {}", round + 2);
            while !b.title().is_some_and(|t| t.contains(&want)) {
                std::thread::sleep(Duration::from_millis(2));
            }
            shown.push(t0.elapsed().as_secs_f64() * 1000.0);
        }
        let rep = common::read_json(&report);
        let first = rep["watch"]["first_start_unix_ms"].as_f64().expect("a node ran");
        start.push(first - wall);
        std::thread::sleep(Duration::from_millis(150));
    }
    stats("save -> first re-run node starts", start);
    stats("save -> server-sent event", event);
    stats("save -> new page fetched", fetched);
    if !shown.is_empty() {
        stats("save -> open page in Chromium shows the run", shown);
    }
}

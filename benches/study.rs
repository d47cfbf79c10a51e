//! The User Study 3 kit end to end (`cargo bench --bench study`): `stylfab bundle
//! recipes/study-3.toml` (eight objects: 24 STL, 16 labelled, checked and exported sheets, the
//! schedule, the facilitator's sheet and the form) from an empty store, then again into a
//! fresh folder from the warm store, then `stylfab verify` of the bundle against the warm
//! store; the whole `stylfab` process each time, as a user runs it. Goals (issue 17): the
//! cold bundle under 60 s on 2 cores, the warm rebuild under 2 s.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

fn main() {
    if std::env::args().any(|a| a == "--list") {
        println!("study: bench");
        return;
    }
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().expect("a temp dir");
    let cache = dir.path().join("cache");
    let bin = env!("CARGO_BIN_EXE_stylfab");
    let run = |args: &[&str], out: &str| {
        let start = Instant::now();
        let o = Command::new(bin)
            .arg("--cache")
            .arg(&cache)
            .args(args)
            .arg(dir.path().join(out))
            .current_dir(repo)
            .output()
            .unwrap();
        let took = start.elapsed().as_secs_f64();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (took, String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let bundle = ["bundle", "recipes/study-3.toml", "--out"];
    let (cold, log) = run(&bundle, "study-cold");
    println!("study: bundle of recipes/study-3.toml from an empty store: {cold:.1} s (goal 60 s)");
    // "[i/n] ran <name> (<kind>) in <ms> ms": the time per kind, summed over the nodes
    let mut kinds: std::collections::BTreeMap<String, u64> = Default::default();
    for l in log.lines() {
        let Some(rest) = l.split_once("] ran ").map(|x| x.1) else {
            continue;
        };
        let Some((name, ms)) = rest.rsplit_once(" in ") else {
            continue;
        };
        let kind = name.rsplit_once(" (").map_or(name, |k| k.1).trim_end_matches(')');
        *kinds.entry(kind.to_string()).or_default() += ms.trim_end_matches(" ms").parse::<u64>().unwrap_or(0);
    }
    let mut by_time: Vec<_> = kinds.into_iter().collect();
    by_time.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    for (kind, ms) in by_time.iter().take(8) {
        println!("  {kind}: {:.1} s in all", *ms as f64 / 1000.0);
    }
    let (warm, _) = run(&bundle, "study-warm");
    println!("study: the same bundle again from the warm store: {warm:.2} s (goal 2 s)");
    let (verify, _) = run(&["verify", "--cache", cache.to_str().unwrap()], "study-warm");
    println!("study: verify of that bundle against the warm store: {verify:.2} s");
}

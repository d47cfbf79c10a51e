//! A photo straight from a camera (`cargo bench --bench camera`): the Summer Palace photo
//! upscaled to 12 MP (4240 x 2829, Lanczos, saved as a JPEG of quality 92), run through
//! `recipes/woodblocks-pagoda.toml` from a cold store: load-image reduces it to the working
//! resolution (800 x 534) for the analysis and to the print raster (pixels of 0.14 mm on the
//! 200 mm print, 1429 x 953) for the colour map, edges, shading, details, the blocks, the
//! check and the cut files, then the print plan and the preview. The pagoda's scribbles
//! (640 x 427, drawn on the original) are resampled to the working raster. The run happens in a fresh process so its peak resident
//! memory is the pipeline's own. Goal (issue 15 item 9): under 10 s and 2 GB peak.

use std::path::Path;
use std::time::Instant;

use stylfab::exec::{self, Status};
use stylfab::filehash::FileHasher;
use stylfab::graph;
use stylfab::recipe::Override;
use stylfab::store::Store;

/// The 12 MP test photo's size: the pagoda's 640 x 427 times 6.625.
const SIZE: (u32, u32) = (4240, 2829);

/// The process's peak resident memory in MB, from /proc (0 where there is none).
fn peak_rss_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let line = s.lines().find(|l| l.starts_with("VmHWM:"))?.to_string();
            line.split_whitespace().nth(1)?.parse::<f64>().ok()
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Runs the pagoda's woodblock recipe on `photo` against a fresh store in `dir`, printing the
/// time, the slowest nodes and the peak memory.
fn pipeline(photo: &Path, dir: &Path) {
    let recipe = Path::new(env!("CARGO_MANIFEST_DIR")).join("recipes/woodblocks-pagoda.toml");
    let set: Vec<Override> = vec![format!("photo.path={:?}", photo.display().to_string())
        .parse()
        .expect("an override")];
    let store = Store::open(&dir.join("cache")).unwrap();
    let start = Instant::now();
    let graph = graph::load(&recipe, &set, &FileHasher::new(Some(store.memo_dir()))).unwrap();
    let result = exec::run(&graph, &store, &exec::Options::default(), None).unwrap();
    let secs = start.elapsed().as_secs_f64();
    for line in result.problems() {
        eprintln!("{line}");
    }
    assert!(!result.failed(), "the pipeline failed");
    assert_eq!(result.count(Status::Ran), graph.nodes.len());
    let mut nodes: Vec<_> = result.nodes.iter().map(|n| (n.ms, n.name.as_str())).collect();
    nodes.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!(
        "12 MP photo ({} x {}) to cut files, plan, preview and check, woodblocks-pagoda.toml, cold store, {} threads:",
        SIZE.0,
        SIZE.1,
        rayon::current_num_threads()
    );
    for (ms, name) in nodes.iter().take(8) {
        println!("  {name:<12} {ms:9.0} ms");
    }
    println!("  total        {:9.0} ms (goal < 10000 ms)", secs * 1000.0);
    println!("  peak memory  {:9.0} MB (goal < 2048 MB)", peak_rss_mb());
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--list") {
        println!("camera: bench");
        return;
    }
    if let Some(i) = args.iter().position(|a| a == "--pipeline") {
        pipeline(Path::new(&args[i + 1]), Path::new(&args[i + 2]));
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let photo = tmp.path().join("pagoda-12mp.jpg");
    let pagoda = Path::new(env!("CARGO_MANIFEST_DIR")).join("recipes/assets/sklearn_china_pagoda_lake.jpg");
    let big = image::open(pagoda)
        .unwrap()
        .resize_exact(SIZE.0, SIZE.1, image::imageops::FilterType::Lanczos3)
        .to_rgb8();
    let mut jpeg = std::io::BufWriter::new(std::fs::File::create(&photo).unwrap());
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 92)
        .encode_image(&big)
        .unwrap();
    drop(jpeg);
    drop(big);
    // the pipeline in a fresh process, so its peak memory is its own
    let status = std::process::Command::new(std::env::current_exe().unwrap())
        .arg("--pipeline")
        .arg(&photo)
        .arg(tmp.path())
        .status()
        .unwrap();
    assert!(status.success());
}

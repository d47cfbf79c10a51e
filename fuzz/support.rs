//! What the fuzz targets share: running a node kind on file bytes under tight limits, and
//! loading a recipe from bytes. `tests/hostile.rs` replays `fuzz/regressions/` the same way.

use std::path::PathBuf;
use std::sync::Arc;

use stylfab_nodes::api::{Context, FileInput, Inputs, Limits, ParamValue, Params};

/// Limits small enough that libFuzzer's 2 GiB RSS limit is never the first to trip.
pub const LIMITS: Limits = Limits {
    max_image_pixels: 16_000_000,
    max_mesh_faces: 2_000_000,
    max_mesh_vertices: 2_000_000,
    max_parts: 10_000,
    max_node_memory_mb: 512,
};

/// Runs node kind `kind` with its `path` parameter holding `data`; any error is fine, a
/// panic is a finding.
#[allow(dead_code)]
pub fn node_on_file(kind: &str, data: &[u8], choices: &[(&str, &str)]) {
    let kind = stylfab_nodes::find(kind).expect("a registered kind");
    let mut values = kind.default_params();
    values.insert(
        "path".into(),
        ParamValue::File(FileInput {
            path: "fuzz".into(),
            bytes: Arc::new(data.to_vec()),
            hash: String::new(),
        }),
    );
    for (k, v) in choices {
        values.insert(k.to_string(), ParamValue::Choice(v.to_string()));
    }
    let ctx = Context {
        limits: LIMITS,
        ..Context::default()
    };
    let _ = (kind.run)(&Inputs::default(), &Params::new(values), &ctx);
}

/// Loads and validates a recipe made of `data`: the text up to the first NUL byte, then
/// `--set` overrides, one per line.
#[allow(dead_code)]
pub fn recipe_input(data: &[u8]) {
    let (text, sets) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let overrides: Vec<stylfab::recipe::Override> = String::from_utf8_lossy(sets)
        .lines()
        .filter_map(|l| l.parse().ok())
        .collect();
    thread_local! {
        static DIR: PathBuf = {
            let dir = std::env::temp_dir().join(format!("stylfab-fuzz-{}", std::process::id()));
            std::fs::create_dir_all(&dir).expect("a temp dir");
            dir
        };
    }
    let path = DIR.with(|d| d.join("recipe.toml"));
    std::fs::write(&path, text).expect("writing the recipe");
    let hasher = stylfab::filehash::FileHasher::new(None);
    let _ = stylfab::graph::load(&path, &overrides, &hasher);
}

//! The stylfab engine: recipes, validation, cache keys, the store, the executor and exports.
//!
//! Code map: `recipe` parses TOML with positions and merges `extends`; `graph` validates it
//! against the node kinds into a typed, sorted graph; `key` derives cache keys; `store` keeps
//! values and records; `exec` runs the graph; `plan` explains what a run would do; `export`
//! writes values as files; `report` is the JSON scripts read; `page` renders the HTML report
//! page, `serve` serves it live, `watch` re-runs a recipe as its files change, `sweep` runs it
//! over parameter grids, `bundle` writes and verifies self-contained result bundles and `schema`
//! describes the recipe format as JSON Schema.
//!
//! Invariant: the engine never names a node kind. Kinds live in the `stylfab-nodes` crate
//! and reach the engine only through its registry, `stylfab_nodes::ALL`.

pub mod bundle;
pub mod diag;
pub mod edit;
pub mod exec;
pub mod export;
pub mod filehash;
pub mod graph;
pub mod key;
pub mod page;
pub mod plan;
pub mod recipe;
pub mod report;
pub mod schema;
pub mod serve;
pub mod store;
pub mod sweep;
pub mod watch;

pub use stylfab_nodes as nodes;

/// The environment variable that moves the store (`--cache` wins over it).
pub const CACHE_ENV: &str = "STYLFAB_CACHE";

//! The `stylfab` command line: run, watch, report, sweep, bundle, verify, check, plan, graph,
//! nodes, schema and cache.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};
use clap::{Parser, Subcommand};
use stylfab::diag::Diagnostics;
use stylfab::exec::{self, Event, Force, Status};
use stylfab::filehash::FileHasher;
use stylfab::graph::{self, Graph};
use stylfab::recipe::Override;
use stylfab::store::Store;
use stylfab::{bundle, export, page, plan, report, schema, sweep, watch};

/// mimalloc, told never to return freed memory to the kernel (see [`keep_freed_memory`]):
/// the tactile and laser kinds allocate and free many sheet-sized rasters (10-100 MB),
/// which glibc's allocator unmaps and the kernel then faults in and zeroes again, page by
/// page, every time (45,000 faults and a third of the time of a tactile print).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// `mi_option_purge_delay` in mimalloc's `mimalloc.h` (v3, which libmimalloc-sys builds).
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

/// Freed memory stays with the process for the next raster: a run's peak is what it holds
/// anyway, and in `watch` the next run needs the same again.
fn keep_freed_memory() {
    // SAFETY: mi_option_set only stores an integer option; called first thing in main,
    // before any other thread exists
    unsafe { libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, -1) };
}

#[derive(Parser)]
#[command(
    name = "stylfab",
    version,
    about = "Design fabricated non-photorealistic images: watercolor woodblocks and tactile illustrations"
)]
struct Cli {
    /// Store directory (default: $STYLFAB_CACHE, else ./cache)
    #[arg(long, global = true, value_name = "DIR")]
    cache: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(clap::Args)]
struct RecipeArgs {
    /// The recipe file
    recipe: PathBuf,
    /// Override a parameter or input: node.param=value (repeatable)
    #[arg(long = "set", value_name = "K=V")]
    set: Vec<Override>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a recipe, reusing every stored result that still matches
    Run {
        #[command(flatten)]
        recipe: RecipeArgs,
        /// Re-run every node, or only NODE, even when a stored result matches
        #[arg(long, value_name = "NODE", num_args = 0..=1, default_missing_value = "")]
        force: Option<String>,
        /// Write every node's outputs to DIR as PNG, JSON or SVG
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores)
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
        /// Write a JSON report of the run to FILE
        #[arg(long, value_name = "FILE")]
        report: Option<PathBuf>,
    },
    /// Run a recipe, then again whenever it or a file it reads changes
    Watch {
        #[command(flatten)]
        recipe: RecipeArgs,
        /// Write every node's outputs to DIR after each good run
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write the JSON report of each run to FILE
        #[arg(long, value_name = "FILE")]
        report: Option<PathBuf>,
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
        /// Serve the live report page (default 127.0.0.1 and a free port; ADDR or PORT)
        #[arg(
            long,
            value_name = "ADDR",
            num_args = 0..=1,
            require_equals = true,
            default_missing_value = "127.0.0.1:0"
        )]
        serve: Option<String>,
    },
    /// Run a recipe and write its report page (index.html and the images) to DIR
    Report {
        #[command(flatten)]
        recipe: RecipeArgs,
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
    },
    /// Run a recipe once per combination of parameter values, against one store
    Sweep {
        /// The recipe file (its [sweep] table adds axes, and may name what to show and measure)
        recipe: PathBuf,
        /// node.param=v1,v2,... : an axis (repeatable); a single value is a plain override
        #[arg(long = "set", value_name = "K=V[,V...]")]
        set: Vec<sweep::Axis>,
        /// Pair the lists element by element instead of taking their product
        #[arg(long)]
        zip: bool,
        /// Write sweep.csv, sweep.json, contact.png and contact.html to DIR
        #[arg(long, value_name = "DIR", default_value = "sweep")]
        out: PathBuf,
        /// Run only the variants whose index % N == I-1
        #[arg(long, value_name = "I/N")]
        shard: Option<sweep::Shard>,
        /// The output in the contact sheet: node or node.port (default: [sweep] show, else the last raster)
        #[arg(long, value_name = "NODE[.PORT]")]
        show: Option<String>,
        /// A Data output whose numbers and booleans become sweep.csv columns, optionally a
        /// field inside it after ':' (repeatable; replaces [sweep] measure)
        #[arg(long, value_name = "NODE[.PORT][:PATH]")]
        measure: Vec<sweep::Measure>,
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
    },
    /// Run a recipe and write its final outputs with a manifest to re-make them to DIR
    Bundle {
        #[command(flatten)]
        recipe: RecipeArgs,
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Bundle every node's outputs, not only those of nodes without dependents
        #[arg(long)]
        all: bool,
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
    },
    /// Re-run a bundle in a temporary folder and compare every output with its manifest
    Verify {
        /// The bundle folder
        dir: PathBuf,
        #[arg(long, short = 'j', value_name = "N")]
        jobs: Option<usize>,
    },
    /// Print a JSON Schema of the recipe format, for editors
    Schema,
    /// Validate a recipe without running it
    Check {
        #[command(flatten)]
        recipe: RecipeArgs,
    },
    /// Say per node whether it is cached or will run, and why
    Plan {
        #[command(flatten)]
        recipe: RecipeArgs,
        #[arg(long, value_name = "NODE", num_args = 0..=1, default_missing_value = "")]
        force: Option<String>,
        /// Print JSON instead of text
        #[arg(long)]
        json: bool,
    },
    /// Print the recipe's graph in Graphviz DOT
    Graph {
        #[command(flatten)]
        recipe: RecipeArgs,
    },
    /// List node kinds, or describe one
    Nodes {
        kind: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Inspect or tidy the store
    Cache {
        #[command(subcommand)]
        action: CacheAction,
    },
}

#[derive(Subcommand)]
enum CacheAction {
    /// Count objects, records and bytes
    Stats,
    /// Remove everything the given recipes no longer use (safe beside running processes)
    Gc {
        recipes: Vec<PathBuf>,
        #[arg(long = "set", value_name = "K=V")]
        set: Vec<Override>,
        /// Never remove objects younger than this many seconds
        #[arg(long, value_name = "SECS", default_value_t = stylfab::store::DEFAULT_GRACE.as_secs())]
        grace: u64,
    },
    /// Check every object against its hash and every record against its checksum and
    /// objects; exit 1 listing each corrupt entry
    Verify,
    /// Remove everything
    Clean,
}

/// Exit codes: 0 success, 1 a node failed, 2 the recipe is invalid.
const EXIT_NODE_FAILED: u8 = 1;
const EXIT_INVALID: u8 = 2;

fn main() -> ExitCode {
    keep_freed_memory();
    let cli = Cli::parse();
    match real_main(cli) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            if let Some(d) = e.downcast_ref::<Diagnostics>() {
                eprintln!("{d}");
                eprintln!(
                    "{} problem{} found",
                    d.0.len(),
                    if d.0.len() == 1 { "" } else { "s" }
                );
                return ExitCode::from(EXIT_INVALID);
            }
            if let Some(s) = e.downcast_ref::<sweep::SweepError>() {
                // what a sweep is told to show or measure is part of the recipe
                eprintln!("error: {s}");
                return ExitCode::from(EXIT_INVALID);
            }
            eprintln!("error: {e:#}");
            ExitCode::from(EXIT_NODE_FAILED)
        }
    }
}

fn store_dir(cli_cache: &Option<PathBuf>) -> PathBuf {
    cli_cache
        .clone()
        .or_else(|| std::env::var_os(stylfab::CACHE_ENV).map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("cache"))
}

fn open_store(dir: &Path) -> Result<Store> {
    Store::open(dir).with_context(|| format!("cannot open the store at {}", dir.display()))
}

fn load(args: &RecipeArgs, store: Option<&Store>) -> Result<Graph> {
    let hasher = FileHasher::new(store.map(Store::memo_dir));
    Ok(graph::load(&args.recipe, &args.set, &hasher)?)
}

fn parse_force(force: Option<String>, graph: &Graph) -> Result<Force> {
    Ok(match force {
        None => Force::Nothing,
        Some(n) if n.is_empty() => Force::All,
        Some(n) => {
            if graph.index(&n).is_none() {
                let hint = stylfab::diag::did_you_mean(&n, graph.nodes.iter().map(|n| n.name.as_str()));
                anyhow::bail!("--force: no node named {n:?}{hint}");
            }
            Force::Node(n)
        }
    })
}

fn real_main(cli: Cli) -> Result<u8> {
    let cache = store_dir(&cli.cache);
    match cli.command {
        Command::Run {
            recipe,
            force,
            out,
            jobs,
            report,
        } => {
            let store = open_store(&cache)?;
            let graph = load(&recipe, Some(&store))?;
            let opts = exec::Options {
                jobs,
                force: parse_force(force, &graph)?,
                keep_values: out.is_some(),
                keep_nodes: None,
                cancel: None,
            };
            let progress = Progress::new(graph.nodes.len());
            let observer = |e: Event<'_>| progress.event(e);
            let result = exec::run(&graph, &store, &opts, Some(&observer))?;
            progress.finish();
            for line in result.problems() {
                eprintln!("{line}");
            }
            if let Some(dir) = &out {
                export::write_all(dir, &graph, &result, Some(&store))?;
            }
            let rep = report::Report::new(&recipe.recipe, &result);
            if let Some(path) = &report {
                stylfab::store::write_atomic(path, rep.to_json().as_bytes())
                    .with_context(|| format!("cannot write the report {}", path.display()))?;
            }
            eprintln!(
                "{} nodes: {} ran, {} cached, {} failed, {} skipped in {:.0} ms",
                result.nodes.len(),
                rep.ran,
                rep.cached,
                rep.failed,
                rep.skipped,
                result.total_ms
            );
            Ok(if result.failed() { EXIT_NODE_FAILED } else { 0 })
        }
        Command::Watch {
            recipe,
            out,
            report,
            jobs,
            serve,
        } => {
            watch::watch(watch::WatchArgs {
                recipe: recipe.recipe,
                set: recipe.set,
                cache,
                out,
                report,
                jobs,
                serve,
            })?;
            Ok(0)
        }
        Command::Report { recipe, out, jobs } => {
            let store = open_store(&cache)?;
            let graph = load(&recipe, Some(&store))?;
            let opts = exec::Options {
                jobs,
                keep_values: true,
                ..Default::default()
            };
            let progress = Progress::new(graph.nodes.len());
            let observer = |e: Event<'_>| progress.event(e);
            let result = exec::run(&graph, &store, &opts, Some(&observer))?;
            progress.finish();
            let input = page::PageInput {
                edit: None,
                recipe: &recipe.recipe,
                run: Some((&graph, &result)),
                problems: None,
                error: None,
                seq: 1,
                run_number: 1,
                live: false,
            };
            let files = page::render(&input, &mut page::Encoder::default());
            files
                .write(&out)
                .with_context(|| format!("cannot write the page to {}", out.display()))?;
            eprintln!(
                "{} nodes: {} ran, {} cached, {} failed, {} skipped; wrote {}",
                result.nodes.len(),
                result.count(Status::Ran),
                result.count(Status::Cached),
                result.count(Status::Failed),
                result.count(Status::Skipped),
                out.join(page::INDEX).display()
            );
            Ok(if result.failed() { EXIT_NODE_FAILED } else { 0 })
        }
        Command::Sweep {
            recipe,
            set,
            zip,
            out,
            shard,
            show,
            measure,
            jobs,
        } => {
            let store = open_store(&cache)?;
            let (base, cli_axes): (Vec<_>, Vec<_>) = set.into_iter().partition(|a| a.values.len() == 1);
            let base: Vec<Override> = base
                .into_iter()
                .map(|a| Override {
                    node: a.node,
                    key: a.key,
                    value: a.values[0].clone(),
                })
                .collect();
            let mut table = sweep::recipe_sweep(&recipe)?;
            let axes = sweep::merge_axes(std::mem::take(&mut table.axes), cli_axes);
            let opts = sweep::Options {
                zip,
                shard,
                jobs,
                show,
                measure,
                table,
            };
            let result = sweep::run(&recipe, &base, &axes, &opts, &store, &out)?;
            for v in &result.variants {
                let params: Vec<String> = v.params.iter().map(|(k, x)| format!("{k}={x}")).collect();
                eprintln!(
                    "[{}] {}: {}, {} ran, {} cached in {:.0} ms",
                    v.index,
                    params.join(" "),
                    v.status,
                    v.ran,
                    v.cached,
                    v.ms
                );
                if let Some(e) = &v.error {
                    eprintln!("error: variant {}: {e}", v.index);
                }
                for w in &v.warnings {
                    eprintln!("warning: variant {}: {w}", v.index);
                }
            }
            eprintln!(
                "{} of {} variants in {:.0} ms; wrote {}",
                result.variants.len(),
                result.total_variants,
                result.total_ms,
                out.join("sweep.csv").display()
            );
            Ok(result.exit_code())
        }
        Command::Bundle {
            recipe,
            out,
            all,
            jobs,
        } => {
            let store = open_store(&cache)?;
            let b = bundle::bundle(&recipe.recipe, &recipe.set, &out, all, jobs, &store)?;
            eprintln!(
                "{} nodes: {} ran, {} cached; bundled {} outputs and {} input files in {}",
                b.manifest.nodes.len(),
                b.ran,
                b.cached,
                b.manifest.outputs.len(),
                b.manifest.inputs.len(),
                out.display()
            );
            Ok(0)
        }
        Command::Verify { dir, jobs } => {
            let v = bundle::verify(&dir, cli.cache.as_deref(), jobs)?;
            if v.problems.is_empty() {
                println!("all {} outputs match", v.outputs);
                Ok(0)
            } else {
                for p in &v.problems {
                    println!("differs: {p}");
                }
                println!("{} problem(s) in {} outputs", v.problems.len(), v.outputs);
                Ok(EXIT_NODE_FAILED)
            }
        }
        Command::Schema => {
            println!(
                "{}",
                serde_json::to_string_pretty(&schema::schema(stylfab::nodes::ALL))?
            );
            Ok(0)
        }
        Command::Check { recipe } => {
            let graph = load(&recipe, None)?;
            println!("{}: {} nodes, valid", recipe.recipe.display(), graph.nodes.len());
            Ok(0)
        }
        Command::Plan { recipe, force, json } => {
            let store = open_store(&cache)?;
            let graph = load(&recipe, Some(&store))?;
            let steps = plan::plan(&graph, &store, &parse_force(force, &graph)?)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&steps)?);
            } else {
                for s in &steps {
                    let action = match s.action {
                        plan::Action::Cached => "cached",
                        plan::Action::Run => "run",
                        plan::Action::RunUnlessCutoff => "run?",
                    };
                    let why = if s.why.is_empty() {
                        String::new()
                    } else {
                        format!(": {}", s.why.join("; "))
                    };
                    println!("{action:<7} {} ({}){why}", s.name, s.kind);
                }
            }
            Ok(0)
        }
        Command::Graph { recipe } => {
            let graph = load(&recipe, None)?;
            print!("{}", plan::dot(&graph));
            Ok(0)
        }
        Command::Nodes { kind, json } => {
            let kinds: Vec<_> = match &kind {
                Some(k) => match stylfab::nodes::find(k) {
                    Some(k) => vec![k],
                    None => {
                        let hint = stylfab::diag::did_you_mean(k, stylfab::nodes::ALL.iter().map(|k| k.name));
                        anyhow::bail!("unknown kind {k:?}{hint}");
                    }
                },
                None => stylfab::nodes::ALL.iter().collect(),
            };
            if json {
                let all: Vec<_> = kinds.iter().map(|k| plan::kind_json(k)).collect();
                let v = if kind.is_some() {
                    all[0].clone()
                } else {
                    serde_json::Value::Array(all)
                };
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else if kind.is_some() {
                print!("{}", plan::kind_text(kinds[0]));
            } else {
                for k in kinds {
                    println!("{:<16} {}", k.name, k.doc);
                }
            }
            Ok(0)
        }
        Command::Cache { action } => {
            let store = open_store(&cache)?;
            match action {
                CacheAction::Stats => {
                    let s = store.stats();
                    println!(
                        "{}: {} objects ({:.1} MB), {} node records, {} export entries ({:.1} MB), {} temp \
                         files, {} live runs, {} stale leases, {} key locks",
                        cache.display(),
                        s.objects,
                        s.object_bytes as f64 / 1e6,
                        s.records,
                        s.exports,
                        s.export_bytes as f64 / 1e6,
                        s.temp_files,
                        s.live_runs,
                        s.stale_leases,
                        s.locks
                    );
                }
                CacheAction::Gc { recipes, set, grace } => {
                    // before planning: what is written from here on is never removed
                    let begin = store.gc_begin();
                    let mut keep = std::collections::BTreeSet::new();
                    for r in &recipes {
                        let graph = load(
                            &RecipeArgs {
                                recipe: r.clone(),
                                set: set.clone(),
                            },
                            Some(&store),
                        )?;
                        for step in plan::plan(&graph, &store, &Force::Nothing)? {
                            if step.action == plan::Action::Cached {
                                keep.extend(step.key);
                            }
                        }
                    }
                    let g = store.gc(&keep, begin, Duration::from_secs(grace));
                    println!(
                        "removed {} node records, {} objects, {} export entries ({:.1} MB), {} stale temp \
                         files, {} stale leases and {} stale locks; kept {} records; spared {} entries of \
                         {} live runs or younger than {grace} s",
                        g.removed_records,
                        g.removed_objects,
                        g.removed_exports,
                        g.removed_bytes as f64 / 1e6,
                        g.removed_temp_files,
                        g.removed_stale_leases,
                        g.removed_stale_locks,
                        keep.len(),
                        g.spared,
                        g.live_runs
                    );
                }
                CacheAction::Verify => {
                    let v = store.verify();
                    for c in &v.corrupt {
                        println!("corrupt: {c}");
                    }
                    println!(
                        "{}: {} objects, {} records, {} file memos, {} export entries, {} run files checked; \
                         {} corrupt; {} temp files",
                        cache.display(),
                        v.objects,
                        v.records,
                        v.memos,
                        v.exports,
                        v.runs,
                        v.corrupt.len(),
                        v.temp_files
                    );
                    if !v.corrupt.is_empty() {
                        return Ok(EXIT_NODE_FAILED);
                    }
                }
                CacheAction::Clean => {
                    store.clean()?;
                    println!("emptied {}", cache.display());
                }
            }
            Ok(0)
        }
    }
}

/// Progress on stderr: a bar on a terminal, plain lines otherwise. The bar's message lists
/// the nodes computing, each with how far it is when it reports it (`smoothness 42%`); plain
/// lines say a node passed each quarter once it has run for a second.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
    /// The nodes computing, in the order they started: name, start, fraction reported.
    running: Mutex<Vec<(String, Instant, Option<f64>)>>,
}

impl Progress {
    fn new(total: usize) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{spinner} [{pos}/{len}] {elapsed} {wide_msg}")
                    .expect("a valid template"),
            );
            // a bar only appears for runs longer than a moment
            bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
            bar.enable_steady_tick(Duration::from_millis(120));
            bar
        });
        Progress {
            bar,
            running: Mutex::new(Vec::new()),
        }
    }

    fn show_bar(bar: &indicatif::ProgressBar) {
        if bar.is_hidden() && bar.elapsed() > Duration::from_millis(300) {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
    }

    fn event(&self, e: Event<'_>) {
        let mut running = self.running.lock().unwrap();
        match e {
            Event::Started { name, .. } => running.push((name.to_string(), Instant::now(), None)),
            Event::Progress { name, fraction } => {
                if let Some(r) = running.iter_mut().find(|r| r.0 == name) {
                    let quarter = |f: Option<f64>| f.map_or(0, |f| (f * 4.0) as u32);
                    let (before, now) = (quarter(r.2), quarter(Some(fraction)));
                    r.2 = Some(fraction);
                    match &self.bar {
                        Some(bar) => Self::show_bar(bar),
                        None if now > before && now < 4 && r.1.elapsed() >= Duration::from_secs(1) => {
                            eprintln!("       {name}: {:.0}%", fraction * 100.0);
                        }
                        None => {}
                    }
                }
            }
            Event::Finished {
                node, done, total, ..
            } => {
                running.retain(|r| r.0 != node.name);
                match &self.bar {
                    Some(bar) => {
                        Self::show_bar(bar);
                        bar.set_position(done as u64);
                    }
                    None if node.status == Status::Ran => {
                        eprintln!(
                            "[{done}/{total}] ran {} ({}) in {:.0} ms",
                            node.name, node.kind, node.ms
                        );
                    }
                    None => {}
                }
            }
        }
        if let Some(bar) = &self.bar {
            let names: Vec<String> = running
                .iter()
                .map(|(name, _, f)| match f {
                    Some(f) => format!("{name} {:.0}%", f * 100.0),
                    None => name.clone(),
                })
                .collect();
            bar.set_message(names.join(", "));
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

//! The content-addressed store: value objects named by their blake3 hash, and node records
//! named by cache key. Writes are atomic (temp file, then rename); every read is verified.
//!
//! Layout under the store root:
//! `objects/ab/<hash>` canonical value bytes; `nodes/ab/<key>` a record of a node's outputs;
//! `files/ab/<path hash>` the size/mtime memo of input files; `exports/ab/<hash>.<format tag>`
//! the encoded files of a value (a memo of `export::encode_files`, see [`Export`]);
//! `runs/<recipe hash>.json` the
//! keys of each recipe's last run, which `plan` compares against; `leases/` one locked file
//! per live run (gc spares what was written since the oldest began); `locks/<key>` the
//! lock of a key being computed, which other processes wait for. Temp files (`.tmp-*`) are
//! locked by their writer until renamed, so gc removes exactly those a killed process left.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// A store operation that failed.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("store: {op} {path}: {source}")]
    Io {
        op: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
}

fn io<'a>(op: &'static str, path: &'a Path) -> impl FnOnce(std::io::Error) -> StoreError + 'a {
    move |source| StoreError::Io {
        op,
        path: path.to_path_buf(),
        source,
    }
}

static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);
const TMP_PREFIX: &str = ".tmp-";
const LEASES: &str = "leases";
const LOCKS: &str = "locks";
const EXPORTS: &str = "exports";
const SUBDIRS: [&str; 7] = ["objects", "nodes", "files", EXPORTS, "runs", LEASES, LOCKS];

/// `cache gc` never removes objects younger than this unless told otherwise (`--grace`).
pub const DEFAULT_GRACE: Duration = Duration::from_secs(600);
/// File times come from a coarse kernel clock that may lag the real one by a tick.
const CLOCK_SLACK: Duration = Duration::from_millis(20);
/// Temp files and leases on a file system without locks are judged by age alone.
const UNLOCKABLE_MAX_AGE: Duration = Duration::from_secs(3600);

/// Set `STYLFAB_FSYNC=1` to flush objects and records to the disk before they are renamed
/// into place (survives power loss without recomputation, at a few ms per file).
pub const FSYNC_ENV: &str = "STYLFAB_FSYNC";

/// A name no other writer uses: pid, counter and clock (unique across processes, and across
/// machines sharing a store).
fn unique_name(prefix: &str) -> String {
    let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!("{prefix}{}-{n}-{nanos:09}", std::process::id())
}

/// Whether `path` still names the file `f` is open on (it may have been removed or replaced).
fn same_file(f: &File, path: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (f.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = f;
        path.exists()
    }
}

/// A new temp file in `dir`, exclusively locked for as long as it stays open, so that
/// `gc` can tell a writer's file in flight (locked) from one a killed process left
/// (unlocked; the kernel drops a dead process's locks). On a file system without locks
/// the file is returned unlocked.
fn create_locked_temp(dir: &Path) -> std::io::Result<(File, PathBuf)> {
    let mut last = None;
    for _ in 0..100 {
        let tmp = dir.join(unique_name(TMP_PREFIX));
        let f = match OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        };
        // an unsupported lock is no lock: gc then goes by the file's age
        let _ = f.lock();
        // gc may have removed the file in the moment before it was locked
        if same_file(&f, &tmp) {
            return Ok((f, tmp));
        }
        last = Some(tmp);
    }
    Err(std::io::Error::other(format!(
        "cannot create a temp file in {} (last tried {:?})",
        dir.display(),
        last
    )))
}

fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Writes `bytes` to `path` atomically: readers see the old file or the whole new one, and
/// a process killed at any moment leaves at most a locked-then-abandoned temp file, which
/// is never read as an entry (its name starts with `.tmp-`) and which `gc` removes.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, bytes, false)
}

fn write_atomic_with(path: &Path, bytes: &[u8], durable: bool) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut attempt = 0;
    loop {
        attempt += 1;
        std::fs::create_dir_all(dir)?;
        let (mut f, tmp) = create_locked_temp(dir)?;
        let result = (|| {
            f.write_all(bytes)?;
            f.flush()?;
            if durable {
                f.sync_data()?;
            }
            // renamed while still locked: an unlocked temp file is never one in flight
            std::fs::rename(&tmp, path)
        })();
        drop(f);
        match result {
            Ok(()) => {
                if durable {
                    sync_dir(dir);
                }
                return Ok(());
            }
            // the folder was emptied (`cache clean`) under the write: write again
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && attempt < 4 => {
                let _ = std::fs::remove_file(&tmp);
            }
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                return Err(e);
            }
        }
    }
}

/// Whether a file's exclusive lock could be taken: `Some(true)` nobody holds it (its
/// writer finished or died), `Some(false)` a live process holds it, `None` the file system
/// cannot tell. A taken lock is kept by the returned file until it is dropped.
fn probe_lock(path: &Path) -> (Option<bool>, Option<File>) {
    let Ok(f) = OpenOptions::new().read(true).open(path) else {
        return (None, None);
    };
    match f.try_lock() {
        Ok(()) => (Some(true), Some(f)),
        Err(std::fs::TryLockError::WouldBlock) => (Some(false), None),
        Err(std::fs::TryLockError::Error(_)) => (None, None),
    }
}

fn age(meta: &std::fs::Metadata, now: SystemTime) -> Duration {
    meta.modified()
        .ok()
        .and_then(|m| now.duration_since(m).ok())
        .unwrap_or_default()
}

fn unix_ms(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_millis() as u64)
}

/// Held by every run (`exec::run`) while it may write to the store: a locked file in
/// `leases/` that says since when. `gc` never removes what was written since the oldest
/// live lease began, so an object whose record has not landed yet survives. Dropping it
/// (or the process dying) ends the lease.
#[derive(Debug)]
pub struct Lease {
    path: PathBuf,
    _file: File,
}

impl Drop for Lease {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// The lock on one cache key while its node computes: other processes wanting the same key
/// wait for it and then read the stored result instead of computing it again. A process
/// that dies drops its locks; a left-over lock file is only a name.
#[derive(Debug)]
pub struct KeyLock {
    path: PathBuf,
    _file: File,
    /// Whether another process held the key when it was asked for.
    pub waited: bool,
}

impl Drop for KeyLock {
    fn drop(&mut self) {
        // removed while held: a waiter that then gets the lock finds the name gone or
        // replaced and locks afresh
        let _ = std::fs::remove_file(&self.path);
    }
}

/// When a gc began: nothing written after it (or after the start of any run live then)
/// is removed.
#[derive(Clone, Copy, Debug)]
pub struct GcBegin {
    since: SystemTime,
    /// Live runs seen at the start.
    pub live_runs: usize,
}

/// What `gc` removed and spared.
#[derive(Debug, Default, Serialize)]
pub struct GcReport {
    pub removed_records: u64,
    pub removed_objects: u64,
    pub removed_exports: u64,
    pub removed_bytes: u64,
    /// Records, objects and export entries not removed because a live run or the grace period protects them.
    pub spared: u64,
    pub removed_temp_files: u64,
    pub removed_stale_leases: u64,
    pub removed_stale_locks: u64,
    pub live_runs: usize,
}

/// What `verify` found.
#[derive(Debug, Default, Serialize)]
pub struct VerifyReport {
    pub objects: u64,
    pub records: u64,
    pub memos: u64,
    pub exports: u64,
    pub runs: u64,
    pub temp_files: u64,
    /// Every entry that does not verify, with the reason, sorted.
    pub corrupt: Vec<String>,
}

/// What the store keeps about one computed node.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub kind: String,
    pub version: u32,
    /// Output port -> content hash.
    pub outputs: BTreeMap<String, String>,
    /// Output port -> size in bytes, checked before a record is trusted.
    pub sizes: BTreeMap<String, u64>,
    /// How long the node took when it ran, in milliseconds.
    pub ms: f64,
}

/// Outcome of reading an object.
#[derive(Debug)]
pub enum Fetch {
    Found(Vec<u8>),
    Missing,
    /// The entry did not match its hash; it has been removed.
    Corrupt(PathBuf),
}

/// One file of an [`Export`].
#[derive(Clone, Debug, PartialEq)]
pub struct ExportFile {
    /// Its name inside the value's folder; empty for a value written as one file.
    pub name: String,
    /// The blake3 of `bytes`, in hex.
    pub blake3: String,
    pub bytes: Vec<u8>,
}

/// The files a value is written as (`export::encode_files`) and the extension its file or
/// folder is named with: kept in `exports/` so that a bundle or `--out` of a stored value
/// copies them instead of decoding and encoding the value again.
#[derive(Clone, Debug, PartialEq)]
pub struct Export {
    pub ext: String,
    pub files: Vec<ExportFile>,
}

impl Export {
    /// An export of `files` (name, bytes), each hashed.
    pub fn new(ext: &str, files: Vec<(String, Vec<u8>)>) -> Export {
        let files = files
            .into_iter()
            .map(|(name, bytes)| ExportFile {
                name,
                blake3: blake3::hash(&bytes).to_hex().to_string(),
                bytes,
            })
            .collect();
        Export {
            ext: ext.to_string(),
            files,
        }
    }
}

/// An export entry's header: what it is of, and its files in order with their sizes and
/// hashes. The entry is `<blake3 of the header line>\n<header JSON>\n` then the files'
/// bytes, one after another.
#[derive(Serialize, Deserialize)]
struct ExportHeader {
    format: String,
    value: String,
    ext: String,
    files: Vec<ExportHeaderFile>,
}

#[derive(Serialize, Deserialize)]
struct ExportHeaderFile {
    name: String,
    size: u64,
    blake3: String,
}

/// The part of an export entry's name that says which export format it holds.
fn format_tag(format: &str) -> String {
    blake3::hash(format.as_bytes()).to_hex()[..16].to_string()
}

/// Reads and checks an export entry: its header against its checksum, its length, each
/// file against its hash, and (when given) the value and format it must be of. Every
/// problem, I/O included, is the reason it cannot be used.
fn read_export(path: &Path, want: Option<(&str, &str)>) -> Result<(ExportHeader, Export), String> {
    use std::io::BufRead;
    let f = File::open(path).map_err(|e| format!("unreadable: {e}"))?;
    let len = f.metadata().map_err(|e| format!("unreadable: {e}"))?.len();
    let mut r = std::io::BufReader::new(f);
    let mut line = |what: &str| -> Result<Vec<u8>, String> {
        let mut l = Vec::new();
        r.read_until(b'\n', &mut l)
            .map_err(|e| format!("unreadable: {e}"))?;
        if l.pop() != Some(b'\n') {
            return Err(format!("no {what} line"));
        }
        Ok(l)
    };
    let sum = line("checksum")?;
    let head = line("header")?;
    if blake3::hash(&head).to_hex().as_bytes() != sum.as_slice() {
        return Err("header fails its checksum".to_string());
    }
    let header: ExportHeader =
        serde_json::from_slice(&head).map_err(|e| format!("not an export header: {e}"))?;
    if let Some((value, format)) = want {
        if header.value != value || header.format != format {
            return Err(format!(
                "holds value {} in format {:?}, not {value} in {format:?}",
                header.value, header.format
            ));
        }
    }
    let body: u64 = header.files.iter().map(|f| f.size).sum();
    if (sum.len() + head.len() + 2) as u64 + body != len {
        return Err(format!("{len} bytes, not the length its header says"));
    }
    let mut files = Vec::with_capacity(header.files.len());
    for h in &header.files {
        let mut bytes = vec![0; h.size as usize];
        r.read_exact(&mut bytes).map_err(|e| format!("unreadable: {e}"))?;
        let hash = blake3::hash(&bytes).to_hex().to_string();
        if hash != h.blake3 {
            return Err(format!(
                "file {:?} hashes to {hash}, not as its header says",
                h.name
            ));
        }
        files.push(ExportFile {
            name: h.name.clone(),
            blake3: hash,
            bytes,
        });
    }
    let ext = header.ext.clone();
    Ok((header, Export { ext, files }))
}

/// Totals for `cache stats`.
#[derive(Debug, Default, Serialize)]
pub struct Stats {
    pub objects: u64,
    pub object_bytes: u64,
    pub records: u64,
    pub exports: u64,
    pub export_bytes: u64,
    pub temp_files: u64,
    /// Lease files of runs: live ones and those left by killed processes.
    pub live_runs: u64,
    pub stale_leases: u64,
    /// Key lock files (held by computing processes, or left by killed ones).
    pub locks: u64,
}

/// A store directory.
#[derive(Clone, Debug)]
pub struct Store {
    root: PathBuf,
    durable: bool,
}

fn fan(dir: &Path, name: &str) -> PathBuf {
    dir.join(&name[..2.min(name.len())]).join(name)
}

fn is_hex_hash(s: &str) -> bool {
    s.len() == 64 && s.bytes().all(|b| b.is_ascii_hexdigit())
}

fn file_name(p: &Path) -> &str {
    p.file_name().and_then(|n| n.to_str()).unwrap_or("")
}

/// A record's bytes: its checksum line, then the JSON body the checksum covers.
fn parse_record(text: &[u8]) -> Option<Record> {
    let nl = text.iter().position(|&b| b == b'\n')?;
    let (sum, body) = (&text[..nl], &text[nl + 1..]);
    (blake3::hash(body).to_hex().as_bytes() == sum).then_some(())?;
    serde_json::from_slice::<Record>(body).ok()
}

impl Store {
    /// Opens (and creates) a store at `root`.
    pub fn open(root: &Path) -> Result<Store, StoreError> {
        for sub in SUBDIRS {
            let d = root.join(sub);
            std::fs::create_dir_all(&d).map_err(io("create", &d))?;
        }
        let durable = std::env::var_os(FSYNC_ENV).is_some_and(|v| !v.is_empty() && v != "0");
        Ok(Store {
            root: root.to_path_buf(),
            durable,
        })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    pub fn memo_dir(&self) -> PathBuf {
        self.root.join("files")
    }

    fn object_path(&self, hash: &str) -> PathBuf {
        fan(&self.root.join("objects"), hash)
    }

    fn record_path(&self, key: &str) -> PathBuf {
        fan(&self.root.join("nodes"), key)
    }

    /// Stores bytes under their hash and returns it. An object already present is touched
    /// instead, so that a running `gc` sees it as freshly used.
    pub fn put_object(&self, bytes: &[u8]) -> Result<String, StoreError> {
        let hash = blake3::hash(bytes).to_hex().to_string();
        let path = self.object_path(&hash);
        let present = std::fs::metadata(&path).is_ok_and(|m| m.len() == bytes.len() as u64);
        let touched = present
            && OpenOptions::new()
                .write(true)
                .open(&path)
                .and_then(|f| f.set_modified(SystemTime::now()))
                .is_ok();
        if !touched {
            write_atomic_with(&path, bytes, self.durable).map_err(io("write", &path))?;
        }
        Ok(hash)
    }

    /// Whether an object is present with the given size.
    pub fn has_object(&self, hash: &str, size: u64) -> bool {
        std::fs::metadata(self.object_path(hash)).is_ok_and(|m| m.len() == size)
    }

    /// Reads an object and checks it against its hash; a corrupt entry is removed.
    pub fn get_object(&self, hash: &str) -> Result<Fetch, StoreError> {
        let path = self.object_path(hash);
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Fetch::Missing),
            Err(e) => return Err(io("read", &path)(e)),
        };
        if blake3::hash(&bytes).to_hex().as_str() != hash {
            let _ = std::fs::remove_file(&path);
            return Ok(Fetch::Corrupt(path));
        }
        Ok(Fetch::Found(bytes))
    }

    fn export_path(&self, value_hash: &str) -> PathBuf {
        let tag = format_tag(crate::export::FORMAT);
        fan(&self.root.join(EXPORTS), &format!("{value_hash}.{tag}"))
    }

    /// Stores the export of the value whose hash is `value_hash`, in the current export
    /// format (`export::FORMAT`).
    pub fn put_export(&self, value_hash: &str, export: &Export) -> Result<(), StoreError> {
        let header = ExportHeader {
            format: crate::export::FORMAT.to_string(),
            value: value_hash.to_string(),
            ext: export.ext.clone(),
            files: export
                .files
                .iter()
                .map(|f| ExportHeaderFile {
                    name: f.name.clone(),
                    size: f.bytes.len() as u64,
                    blake3: f.blake3.clone(),
                })
                .collect(),
        };
        let head = serde_json::to_vec(&header).expect("export headers serialize");
        let body: usize = export.files.iter().map(|f| f.bytes.len()).sum();
        let mut text = Vec::with_capacity(head.len() + body + 66);
        text.extend_from_slice(blake3::hash(&head).to_hex().as_bytes());
        text.push(b'\n');
        text.extend(head);
        text.push(b'\n');
        for f in &export.files {
            text.extend_from_slice(&f.bytes);
        }
        let path = self.export_path(value_hash);
        write_atomic_with(&path, &text, self.durable).map_err(io("write", &path))
    }

    /// The export of the value whose hash is `value_hash` in the current format, if stored
    /// and intact. Each file is checked against its hash once (the hashes a bundle's
    /// manifest needs); a damaged entry is removed and is a miss.
    pub fn get_export(&self, value_hash: &str) -> Result<Option<Export>, StoreError> {
        let path = self.export_path(value_hash);
        match std::fs::metadata(&path) {
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io("read", &path)(e)),
        }
        match read_export(&path, Some((value_hash, crate::export::FORMAT))) {
            Ok((_, export)) => Ok(Some(export)),
            Err(_) => {
                let _ = std::fs::remove_file(&path);
                Ok(None)
            }
        }
    }

    /// Writes a node record, after its objects.
    pub fn put_record(&self, key: &str, record: &Record) -> Result<(), StoreError> {
        let body = serde_json::to_vec(record).expect("records serialize");
        let mut text = blake3::hash(&body).to_hex().to_string().into_bytes();
        text.push(b'\n');
        text.extend(body);
        let path = self.record_path(key);
        write_atomic_with(&path, &text, self.durable).map_err(io("write", &path))
    }

    /// The record for a key, if it is intact and all its objects are present with the right
    /// size. A damaged record is removed and reported as `Err(path)` in the inner result.
    pub fn get_record(&self, key: &str) -> Result<Result<Option<Record>, PathBuf>, StoreError> {
        let path = self.record_path(key);
        let text = match std::fs::read(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Ok(None)),
            Err(e) => return Err(io("read", &path)(e)),
        };
        let Some(record) = parse_record(&text) else {
            let _ = std::fs::remove_file(&path);
            return Ok(Err(path));
        };
        for (port, hash) in &record.outputs {
            let size = std::fs::metadata(self.object_path(hash)).map(|m| m.len()).ok();
            if size.is_none() || size != record.sizes.get(port).copied() {
                // an object went missing or was truncated: the record cannot be trusted
                let _ = std::fs::remove_file(&path);
                return Ok(Ok(None));
            }
        }
        Ok(Ok(Some(record)))
    }

    /// Removes a record (after one of its objects turned out corrupt).
    pub fn remove_record(&self, key: &str) {
        let _ = std::fs::remove_file(self.record_path(key));
    }

    fn run_path(&self, recipe: &Path) -> PathBuf {
        let canonical = recipe.canonicalize().unwrap_or_else(|_| recipe.to_path_buf());
        let name = blake3::hash(canonical.to_string_lossy().as_bytes()).to_hex();
        self.root.join("runs").join(format!("{}.json", &name[..32]))
    }

    /// Remembers, per node name, the key material of a recipe's last run.
    pub fn save_run(
        &self,
        recipe: &Path,
        materials: &BTreeMap<String, serde_json::Value>,
    ) -> Result<(), StoreError> {
        let path = self.run_path(recipe);
        let text = serde_json::to_vec(materials).expect("materials serialize");
        write_atomic(&path, &text).map_err(io("write", &path))
    }

    /// The key materials of a recipe's last run (empty if none or unreadable).
    pub fn last_run(&self, recipe: &Path) -> BTreeMap<String, serde_json::Value> {
        std::fs::read(self.run_path(recipe))
            .ok()
            .and_then(|t| serde_json::from_slice(&t).ok())
            .unwrap_or_default()
    }

    /// Starts a lease: until it is dropped, `gc` removes nothing written since now.
    pub fn lease(&self) -> Result<Lease, StoreError> {
        let dir = self.root.join(LEASES);
        std::fs::create_dir_all(&dir).map_err(io("create", &dir))?;
        let mut attempt = 0;
        loop {
            attempt += 1;
            let (mut f, tmp) = create_locked_temp(&dir).map_err(io("create a lease in", &dir))?;
            let started = unix_ms(SystemTime::now());
            writeln!(f, "{} {started}", std::process::id()).map_err(io("write", &tmp))?;
            let path = dir.join(format!("{}.lease", unique_name("")));
            // renamed while locked, so a lease under its final name is locked while it lives
            match std::fs::rename(&tmp, &path) {
                Ok(()) => return Ok(Lease { path, _file: f }),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound && attempt < 4 => continue,
                Err(e) => return Err(io("rename", &tmp)(e)),
            }
        }
    }

    /// Locks a cache key for computing it. With `wait`, blocks while another process (or
    /// thread) holds it; without, returns `None` when it is held.
    pub fn lock_key(&self, key: &str, wait: bool) -> Result<Option<KeyLock>, StoreError> {
        let dir = self.root.join(LOCKS);
        let path = dir.join(key);
        let mut waited = false;
        loop {
            let f = match OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
            {
                Ok(f) => f,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    std::fs::create_dir_all(&dir).map_err(io("create", &dir))?;
                    continue;
                }
                Err(e) => return Err(io("open", &path)(e)),
            };
            match f.try_lock() {
                Ok(()) => {}
                Err(std::fs::TryLockError::WouldBlock) if !wait => return Ok(None),
                Err(std::fs::TryLockError::WouldBlock) => {
                    waited = true;
                    f.lock().map_err(io("lock", &path))?;
                }
                // no locks on this file system: every process computes for itself
                Err(std::fs::TryLockError::Error(_)) => {}
            }
            if same_file(&f, &path) {
                let _ = f.set_len(0);
                let _ = (&f).write_all(format!("{}\n", std::process::id()).as_bytes());
                return Ok(Some(KeyLock {
                    path,
                    _file: f,
                    waited,
                }));
            }
            // the holder finished and removed the name: lock afresh
        }
    }

    /// Live runs and the start of the oldest; stale leases are removed if `tidy`.
    fn leases(&self, tidy: bool) -> (usize, Option<SystemTime>, u64) {
        let now = SystemTime::now();
        let (mut live, mut oldest, mut stale) = (0, None::<SystemTime>, 0);
        let Ok(entries) = std::fs::read_dir(self.root.join(LEASES)) else {
            return (0, None, 0);
        };
        for e in entries.flatten() {
            let p = e.path();
            if file_name(&p).starts_with(TMP_PREFIX) {
                // a lease being made: it is not live yet, its run writes nothing before
                continue;
            }
            let Ok(meta) = e.metadata() else { continue };
            let alive = match probe_lock(&p) {
                (Some(free), _held) => {
                    // a free lease's run is over (it died, or it is removing the file now)
                    if free && (!tidy || std::fs::remove_file(&p).is_ok()) {
                        stale += 1;
                    }
                    !free
                }
                (None, _) => age(&meta, now) < UNLOCKABLE_MAX_AGE * 24,
            };
            if alive {
                live += 1;
                let mut start = meta.modified().unwrap_or(now);
                let mut text = String::new();
                if File::open(&p)
                    .and_then(|mut f| f.read_to_string(&mut text))
                    .is_ok()
                {
                    if let Some(ms) = text.split_whitespace().nth(1).and_then(|m| m.parse::<u64>().ok()) {
                        start = start.min(UNIX_EPOCH + Duration::from_millis(ms));
                    }
                }
                oldest = Some(oldest.map_or(start, |o| o.min(start)));
            }
        }
        (live, oldest, stale)
    }

    fn walk(dir: &Path, f: &mut dyn FnMut(&Path, &std::fs::Metadata)) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            let Ok(meta) = e.metadata() else {
                continue;
            };
            if meta.is_dir() {
                Self::walk(&p, f);
            } else {
                f(&p, &meta);
            }
        }
    }

    /// Counts objects, records, export entries, stray temp files, leases and locks.
    pub fn stats(&self) -> Stats {
        let mut s = Stats::default();
        Self::walk(&self.root, &mut |p, meta| {
            if file_name(p).starts_with(TMP_PREFIX) {
                s.temp_files += 1;
            } else if p.starts_with(self.root.join("objects")) {
                s.objects += 1;
                s.object_bytes += meta.len();
            } else if p.starts_with(self.root.join("nodes")) {
                s.records += 1;
            } else if p.starts_with(self.root.join(EXPORTS)) {
                s.exports += 1;
                s.export_bytes += meta.len();
            } else if p.starts_with(self.root.join(LOCKS)) {
                s.locks += 1;
            }
        });
        let (live, _, stale) = self.leases(false);
        s.live_runs = live as u64;
        s.stale_leases = stale;
        s
    }

    /// Notes the start of a gc, before the recipes it keeps are planned: nothing written
    /// after this moment or since the start of any run live now is removed.
    pub fn gc_begin(&self) -> GcBegin {
        let now = SystemTime::now();
        let (live_runs, oldest, _) = self.leases(false);
        GcBegin {
            since: oldest.map_or(now, |o| o.min(now)),
            live_runs,
        }
    }

    /// Removes every record whose key is not in `keep_keys`, then every object no remaining
    /// record refers to and every export entry of such an object, and the temp files, leases and key locks that killed processes
    /// left (their locks are gone). Safe beside live runs: records, objects and export
    /// entries written since `begin` or since the oldest live run began are spared, and
    /// objects and export entries younger than `grace` too.
    pub fn gc(&self, keep_keys: &BTreeSet<String>, begin: GcBegin, grace: Duration) -> GcReport {
        let now = SystemTime::now();
        let (live, oldest, stale_leases) = self.leases(true);
        let since = oldest.map_or(begin.since, |o| o.min(begin.since)) - CLOCK_SLACK;
        let object_since = since.min(now.checked_sub(grace).unwrap_or(UNIX_EPOCH));
        let mut report = GcReport {
            removed_stale_leases: stale_leases,
            live_runs: live.max(begin.live_runs),
            ..Default::default()
        };
        let young = |p: &Path, cutoff: SystemTime| {
            std::fs::metadata(p)
                .ok()
                .and_then(|m| m.modified().ok())
                .is_none_or(|m| m >= cutoff)
        };
        let mut temps = Vec::new();
        let mut records = Vec::new();
        Self::walk(&self.root, &mut |p, meta| {
            if file_name(p).starts_with(TMP_PREFIX) {
                temps.push((p.to_path_buf(), meta.clone()));
            } else if p.starts_with(self.root.join("nodes")) {
                records.push((file_name(p).to_string(), p.to_path_buf(), meta.len()));
            }
        });
        let mut keep_objects = BTreeSet::new();
        for (key, path, len) in records {
            let spared = young(&path, since);
            if keep_keys.contains(&key) || spared {
                if let Ok(Ok(Some(r))) = self.get_record(&key) {
                    keep_objects.extend(r.outputs.into_values());
                }
                if spared && !keep_keys.contains(&key) {
                    report.spared += 1;
                }
            } else if std::fs::remove_file(&path).is_ok() {
                report.removed_records += 1;
                report.removed_bytes += len;
            }
        }
        // objects `<hash>`, then export entries `<value hash>.<format tag>` (kept while their
        // value is, in any format): what no kept record names goes, unless it is young
        // (removed, spared, bytes removed)
        let sweep = |dir: &str, value_of: fn(&str) -> &str| -> (u64, u64, u64) {
            let mut unkept = Vec::new();
            Self::walk(&self.root.join(dir), &mut |p, meta| {
                let name = file_name(p);
                let value = value_of(name);
                if !name.starts_with(TMP_PREFIX) && (!is_hex_hash(value) || !keep_objects.contains(value)) {
                    unkept.push((p.to_path_buf(), meta.len()));
                }
            });
            let (mut removed, mut spared, mut bytes) = (0, 0, 0);
            for (path, len) in unkept {
                // looked at again just before: a run may have touched it meanwhile
                if young(&path, object_since) {
                    spared += 1;
                } else if std::fs::remove_file(&path).is_ok() {
                    removed += 1;
                    bytes += len;
                }
            }
            (removed, spared, bytes)
        };
        let (objects, spared_objects, object_bytes) = sweep("objects", |name| name);
        let (exports, spared_exports, export_bytes) =
            sweep(EXPORTS, |name| name.split_once('.').map_or("", |(v, _)| v));
        report.removed_objects = objects;
        report.removed_exports = exports;
        report.spared += spared_objects + spared_exports;
        report.removed_bytes += object_bytes + export_bytes;
        for (path, meta) in temps {
            let stale = match probe_lock(&path) {
                (Some(free), _) => free,
                (None, _) => age(&meta, now) > UNLOCKABLE_MAX_AGE,
            };
            // removed while our probe holds the lock, so no writer can be using it
            if stale && std::fs::remove_file(&path).is_ok() {
                report.removed_temp_files += 1;
            }
        }
        if let Ok(entries) = std::fs::read_dir(self.root.join(LOCKS)) {
            for e in entries.flatten() {
                let p = e.path();
                if let (Some(true), _held) = probe_lock(&p) {
                    if std::fs::remove_file(&p).is_ok() {
                        report.removed_stale_locks += 1;
                    }
                }
            }
        }
        report
    }

    /// Checks every entry without changing any: each object against its hash, each record
    /// against its checksum and the objects it names (present, of the recorded size and
    /// intact), each export entry against its name, checksum and file hashes, each memo's
    /// and run file's format. Temp files are counted, not judged: they
    /// are never read as entries.
    pub fn verify(&self) -> VerifyReport {
        let mut r = VerifyReport::default();
        let mut objects = Vec::new();
        let mut records = Vec::new();
        let mut exports = Vec::new();
        let mut others = Vec::new();
        Self::walk(&self.root, &mut |p, _| {
            if file_name(p).starts_with(TMP_PREFIX) {
                r.temp_files += 1;
            } else if p.starts_with(self.root.join("objects")) {
                objects.push(p.to_path_buf());
            } else if p.starts_with(self.root.join("nodes")) {
                records.push(p.to_path_buf());
            } else if p.starts_with(self.root.join(EXPORTS)) {
                exports.push(p.to_path_buf());
            } else {
                others.push(p.to_path_buf());
            }
        });
        let rel = |p: &Path| p.strip_prefix(&self.root).unwrap_or(p).display().to_string();
        // objects, in parallel: hashing dominates
        let checked: Vec<(String, Option<u64>, Option<String>)> = objects
            .par_iter()
            .map(|p| {
                let name = file_name(p).to_string();
                let expected = is_hex_hash(&name) && *p == self.object_path(&name);
                match std::fs::read(p) {
                    Err(e) => (name, None, Some(format!("{}: unreadable: {e}", rel(p)))),
                    Ok(_) if !expected => (name, None, Some(format!("{}: not an object name", rel(p)))),
                    Ok(b) => {
                        let h = blake3::hash(&b).to_hex().to_string();
                        let problem =
                            (h != name).then(|| format!("{}: content hash is {h}, not its name", rel(p)));
                        (name, Some(b.len() as u64), problem)
                    }
                }
            })
            .collect();
        let mut intact: BTreeMap<String, u64> = BTreeMap::new();
        for (name, size, problem) in checked {
            r.objects += 1;
            match problem {
                Some(p) => r.corrupt.push(p),
                None => {
                    intact.insert(name, size.unwrap_or(0));
                }
            }
        }
        for p in records {
            r.records += 1;
            let key = file_name(&p).to_string();
            if !is_hex_hash(&key) || p != self.record_path(&key) {
                r.corrupt.push(format!("{}: not a record name", rel(&p)));
                continue;
            }
            let Some(record) = std::fs::read(&p).ok().and_then(|t| parse_record(&t)) else {
                r.corrupt.push(format!("{}: record fails its checksum", rel(&p)));
                continue;
            };
            for (port, hash) in &record.outputs {
                let want = record.sizes.get(port).copied();
                match intact.get(hash) {
                    Some(&size) if Some(size) == want => {}
                    Some(&size) => r.corrupt.push(format!(
                        "{}: output {port:?} object {hash} has {size} bytes, the record says {want:?}",
                        rel(&p)
                    )),
                    None => r.corrupt.push(format!(
                        "{}: output {port:?} names object {hash}, which is missing or corrupt",
                        rel(&p)
                    )),
                }
            }
        }
        // export entries, in parallel too: each file is hashed
        let mut bad_exports: Vec<String> = exports
            .par_iter()
            .filter_map(|p| {
                let name = file_name(p);
                let (value, tag) = name.split_once('.').unwrap_or((name, ""));
                if !is_hex_hash(value) || *p != fan(&self.root.join(EXPORTS), name) {
                    return Some(format!("{}: not an export entry name", rel(p)));
                }
                match read_export(p, None) {
                    Err(why) => Some(format!("{}: export entry {why}", rel(p))),
                    Ok((h, _)) if h.value != value || format_tag(&h.format) != tag => Some(format!(
                        "{}: export entry of value {} in format {:?} under another name",
                        rel(p),
                        h.value,
                        h.format
                    )),
                    Ok(_) => None,
                }
            })
            .collect();
        r.exports = exports.len() as u64;
        r.corrupt.append(&mut bad_exports);
        for p in others {
            let text = std::fs::read(&p).unwrap_or_default();
            if p.starts_with(self.root.join("files")) {
                r.memos += 1;
                let t = String::from_utf8_lossy(&text);
                let fields: Vec<&str> = t.split(' ').collect();
                let ok = fields.len() == 4
                    && fields[..3].iter().all(|f| f.parse::<u128>().is_ok())
                    && is_hex_hash(fields[3]);
                if !ok {
                    r.corrupt.push(format!("{}: not a file memo", rel(&p)));
                }
            } else if p.starts_with(self.root.join("runs")) {
                r.runs += 1;
                if serde_json::from_slice::<BTreeMap<String, serde_json::Value>>(&text).is_err() {
                    r.corrupt.push(format!("{}: not a run file", rel(&p)));
                }
            }
        }
        r.corrupt.sort();
        r
    }

    /// Removes everything the store holds (live runs' leases and locks stay).
    pub fn clean(&self) -> Result<(), StoreError> {
        for sub in ["objects", "nodes", "files", EXPORTS, "runs"] {
            let d = self.root.join(sub);
            if d.exists() {
                std::fs::remove_dir_all(&d).map_err(io("remove", &d))?;
            }
            std::fs::create_dir_all(&d).map_err(io("create", &d))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A record whose one output `out` is the 3-byte object `hash`.
    fn record_of(hash: &str) -> Record {
        Record {
            kind: "k".into(),
            version: 1,
            outputs: [("out".to_string(), hash.to_string())].into(),
            sizes: [("out".to_string(), 3)].into(),
            ms: 1.0,
        }
    }

    #[test]
    fn corrupt_objects_are_reported_and_removed() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let hash = store.put_object(b"hello woodblock").unwrap();
        assert!(matches!(store.get_object(&hash).unwrap(), Fetch::Found(b) if b == b"hello woodblock"));
        let path = store.object_path(&hash);
        std::fs::write(&path, b"hello w00dblock").unwrap();
        assert!(matches!(store.get_object(&hash).unwrap(), Fetch::Corrupt(_)));
        assert!(!path.exists());
        assert!(matches!(store.get_object(&hash).unwrap(), Fetch::Missing));
    }

    #[test]
    fn damaged_records_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let hash = store.put_object(b"abc").unwrap();
        let record = record_of(&hash);
        let key = "ab".repeat(32);
        store.put_record(&key, &record).unwrap();
        assert_eq!(store.get_record(&key).unwrap().unwrap(), Some(record.clone()));
        let path = store.record_path(&key);
        let text = std::fs::read(&path).unwrap();
        std::fs::write(&path, &text[..text.len() - 3]).unwrap();
        assert!(store.get_record(&key).unwrap().is_err());
        assert!(!path.exists());
        // a record whose object was truncated is not trusted
        store.put_record(&key, &record).unwrap();
        std::fs::write(store.object_path(&hash), b"ab").unwrap();
        assert_eq!(store.get_record(&key).unwrap().unwrap(), None);
    }

    #[test]
    fn gc_spares_what_a_live_run_writes_and_removes_what_dead_ones_left() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let old = store.put_object(b"no record refers to me").unwrap();
        std::thread::sleep(Duration::from_millis(60));
        // a live run writes an object whose record has not landed yet
        let lease = store.lease().unwrap();
        let fresh = store.put_object(b"my record comes later").unwrap();
        // a killed writer's temp file (unlocked) and one in flight (locked)
        let dead = dir.path().join("objects").join(format!("{TMP_PREFIX}dead"));
        std::fs::write(&dead, b"half").unwrap();
        let (_held, live_tmp) = create_locked_temp(&dir.path().join("objects")).unwrap();
        let begin = store.gc_begin();
        assert_eq!(begin.live_runs, 1);
        let g = store.gc(&BTreeSet::new(), begin, Duration::ZERO);
        assert_eq!((g.removed_objects, g.removed_temp_files, g.live_runs), (1, 1, 1));
        assert!(matches!(store.get_object(&old).unwrap(), Fetch::Missing));
        assert!(matches!(store.get_object(&fresh).unwrap(), Fetch::Found(_)));
        assert!(!dead.exists() && live_tmp.exists());
        // once the run is over (or dead), its lease no longer protects anything
        drop(lease);
        std::thread::sleep(Duration::from_millis(60));
        let g = store.gc(&BTreeSet::new(), store.gc_begin(), Duration::ZERO);
        assert_eq!(g.removed_objects, 1);
    }

    #[test]
    fn a_held_key_lock_is_waited_for_and_a_stale_one_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let key = "cd".repeat(32);
        let held = store.lock_key(&key, true).unwrap().unwrap();
        assert!(!held.waited);
        assert!(store.lock_key(&key, false).unwrap().is_none());
        let s2 = store.clone();
        let k2 = key.clone();
        let waiter = std::thread::spawn(move || s2.lock_key(&k2, true).unwrap().unwrap().waited);
        std::thread::sleep(Duration::from_millis(50));
        drop(held);
        assert!(waiter.join().unwrap());
        // a lock file nobody holds (its process died) is taken at once and tidied by gc
        std::fs::write(dir.path().join(LOCKS).join(&key), b"12345\n").unwrap();
        assert!(!store.lock_key(&key, true).unwrap().unwrap().waited);
        std::fs::write(dir.path().join(LOCKS).join(&key), b"12345\n").unwrap();
        let g = store.gc(&BTreeSet::new(), store.gc_begin(), Duration::ZERO);
        assert_eq!(g.removed_stale_locks, 1);
    }

    #[test]
    fn verify_names_every_corrupt_entry() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let hash = store.put_object(b"abc").unwrap();
        let record = record_of(&hash);
        let key = "ef".repeat(32);
        store.put_record(&key, &record).unwrap();
        assert!(store.verify().corrupt.is_empty());
        std::fs::write(store.object_path(&hash), b"abd").unwrap();
        let other = "01".repeat(32);
        let text = std::fs::read(store.record_path(&key)).unwrap();
        std::fs::create_dir_all(store.record_path(&other).parent().unwrap()).unwrap();
        std::fs::write(store.record_path(&other), &text[..text.len() - 1]).unwrap();
        let v = store.verify();
        assert_eq!(v.corrupt.len(), 3, "{:?}", v.corrupt);
        assert!(v.corrupt.iter().any(|c| c.contains("content hash is")));
        assert!(v.corrupt.iter().any(|c| c.contains("fails its checksum")));
        assert!(v.corrupt.iter().any(|c| c.contains("missing or corrupt")));
    }

    /// A two-file export (as a layer set's folder).
    fn two_files() -> Export {
        Export::new(
            "",
            vec![
                ("wet-1.png".into(), b"\x89PNG one".to_vec()),
                ("layers.json".into(), b"[{\"name\": \"wet-1\"}]\n".to_vec()),
            ],
        )
    }

    #[test]
    fn exports_round_trip_under_their_value_hash() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let value = store.put_object(b"a layer set").unwrap();
        assert_eq!(store.get_export(&value).unwrap(), None);
        let e = two_files();
        assert_eq!(e.files[0].blake3, blake3::hash(b"\x89PNG one").to_hex().as_str());
        store.put_export(&value, &e).unwrap();
        assert_eq!(store.get_export(&value).unwrap(), Some(e));
        let one = Export::new("png", vec![(String::new(), vec![])]);
        let other = "9a".repeat(32);
        store.put_export(&other, &one).unwrap();
        assert_eq!(store.get_export(&other).unwrap(), Some(one));
        let path = store.export_path(&value);
        assert!(path.starts_with(dir.path().join(EXPORTS).join(&value[..2])));
        assert!(file_name(&path).ends_with(&format!(".{}", format_tag(crate::export::FORMAT))));
        let s = store.stats();
        assert_eq!((s.exports, s.objects), (2, 1));
        assert!(s.export_bytes > 0);
        store.clean().unwrap();
        assert_eq!(store.get_export(&value).unwrap(), None);
        assert_eq!(store.stats().exports, 0);
    }

    #[test]
    fn a_damaged_export_is_removed_and_a_miss() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let value = "5e".repeat(32);
        let path = store.export_path(&value);
        type Damage = fn(&mut Vec<u8>);
        let damages: [(&str, Damage); 5] = [
            ("a file's byte", |t| *t.last_mut().unwrap() ^= 1),
            ("truncated", |t| t.truncate(t.len() - 1)),
            ("a byte more", |t| t.push(0)),
            ("the header", |t| t[70] ^= 1),
            ("the checksum", |t| t[0] = if t[0] == b'0' { b'1' } else { b'0' }),
        ];
        for (what, damage) in damages {
            store.put_export(&value, &two_files()).unwrap();
            let mut text = std::fs::read(&path).unwrap();
            damage(&mut text);
            std::fs::write(&path, &text).unwrap();
            assert_eq!(store.get_export(&value).unwrap(), None, "{what}");
            assert!(!path.exists(), "{what}: the damaged entry is removed");
        }
        // an intact entry of another value under this value's name is not served either
        let other = "6f".repeat(32);
        store.put_export(&other, &two_files()).unwrap();
        std::fs::rename(store.export_path(&other), &path).unwrap();
        assert_eq!(store.get_export(&value).unwrap(), None);
        assert!(!path.exists());
    }

    #[test]
    fn verify_names_a_damaged_export() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let (a, b) = ("a1".repeat(32), "b2".repeat(32));
        store.put_export(&a, &two_files()).unwrap();
        store.put_export(&b, &two_files()).unwrap();
        let v = store.verify();
        assert_eq!((v.exports, v.corrupt.len()), (2, 0), "{:?}", v.corrupt);
        let path = store.export_path(&b);
        let mut text = std::fs::read(&path).unwrap();
        *text.last_mut().unwrap() ^= 1;
        std::fs::write(&path, &text).unwrap();
        // and one under a name it does not hold
        let c = "c3".repeat(32);
        std::fs::create_dir_all(store.export_path(&c).parent().unwrap()).unwrap();
        std::fs::copy(store.export_path(&a), store.export_path(&c)).unwrap();
        let v = store.verify();
        assert_eq!(v.exports, 3);
        assert_eq!(v.corrupt.len(), 2, "{:?}", v.corrupt);
        assert!(
            v.corrupt
                .iter()
                .any(|c| c.contains(&b) && c.contains("hashes to")),
            "{:?}",
            v.corrupt
        );
        assert!(v
            .corrupt
            .iter()
            .any(|x| x.contains(&c) && x.contains("under another name")));
        assert!(path.exists(), "verify changes nothing");
    }

    #[test]
    fn gc_removes_the_exports_of_objects_it_removes() {
        let dir = tempfile::tempdir().unwrap();
        let store = Store::open(dir.path()).unwrap();
        let kept = store.put_object(b"abc").unwrap();
        let gone = store.put_object(b"xyz").unwrap();
        let key = "ef".repeat(32);
        store.put_record(&key, &record_of(&kept)).unwrap();
        store.put_export(&kept, &two_files()).unwrap();
        store.put_export(&gone, &two_files()).unwrap();
        // a stray entry in an older format of the kept value stays with it
        let old_format = store.export_path(&kept).with_extension("0123456789abcdef");
        std::fs::copy(store.export_path(&kept), &old_format).unwrap();
        // within the grace period nothing goes
        let g = store.gc(&[key.clone()].into(), store.gc_begin(), DEFAULT_GRACE);
        assert_eq!((g.removed_objects, g.removed_exports, g.spared), (0, 0, 2));
        std::thread::sleep(Duration::from_millis(60));
        let g = store.gc(&[key.clone()].into(), store.gc_begin(), Duration::ZERO);
        assert_eq!((g.removed_objects, g.removed_exports), (1, 1));
        assert_eq!(store.get_export(&kept).unwrap(), Some(two_files()));
        assert!(old_format.exists());
        assert!(!store.export_path(&gone).exists());
        assert_eq!(store.stats().exports, 2);
        // once no recipe keeps the value, its entries go in every format
        let g = store.gc(&BTreeSet::new(), store.gc_begin(), Duration::ZERO);
        assert_eq!((g.removed_objects, g.removed_exports), (1, 2));
        assert_eq!(store.stats().exports, 0);
    }
}

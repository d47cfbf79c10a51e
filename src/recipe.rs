//! Recipe files: TOML parsed with positions, `extends` chains merged, `--set` overrides
//! applied. The result is still untyped; `validate` checks it against the node kinds.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use toml::de::{DeTable, DeValue};

use crate::diag::{did_you_mean, Diagnostic, Loc, SourceMap};

/// How deep an `extends` chain may go before it is taken for a mistake.
pub const MAX_EXTENDS_DEPTH: usize = 32;
/// The largest recipe file read, in bytes (a 10,000-node recipe is about 1 MB).
pub const MAX_RECIPE_BYTES: u64 = 64 << 20;

/// A TOML value with the position it was written at.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub loc: Loc,
    pub value: Raw,
}

/// An untyped TOML value.
#[derive(Clone, Debug, PartialEq)]
pub enum Raw {
    Str(String),
    Int(i64),
    Float(f64),
    Bool(bool),
    Array(Vec<Item>),
    Table(BTreeMap<String, Item>),
    Datetime(String),
}

impl Raw {
    pub fn type_name(&self) -> &'static str {
        match self {
            Raw::Str(_) => "a string",
            Raw::Int(_) => "an integer",
            Raw::Float(_) => "a float",
            Raw::Bool(_) => "a boolean",
            Raw::Array(_) => "an array",
            Raw::Table(_) => "a table",
            Raw::Datetime(_) => "a date",
        }
    }
}

/// One `[nodes.<name>]` table: its kind and its other entries (inputs and parameters).
#[derive(Clone, Debug, PartialEq)]
pub struct RawNode {
    pub name: String,
    pub loc: Loc,
    pub kind: Option<(String, Loc)>,
    /// A `kind` entry was written but is not a string (already reported).
    pub kind_invalid: bool,
    /// Key -> (position of the key, value).
    pub entries: BTreeMap<String, (Loc, Item)>,
}

/// A table's entries: key -> (position of the key, value).
pub type Entries = BTreeMap<String, (Loc, Item)>;

/// A recipe after `extends` and `--set` are applied.
#[derive(Clone, Debug, Default)]
pub struct Recipe {
    /// The recipe file the user named.
    pub path: PathBuf,
    /// That file and every file it extends, nearest first.
    pub files: Vec<PathBuf>,
    pub print: BTreeMap<String, (Loc, Item)>,
    pub print_loc: Option<Loc>,
    /// The `[limits]` entries, merged over the chain (validated by `graph`).
    pub limits: Entries,
    pub limits_loc: Option<Loc>,
    /// The `[sweep]` entries (axes, `show`, `measure`), merged over the chain key by key
    /// (the nearest file wins); read by `sweep`, ignored by a plain run.
    pub sweep: Entries,
    pub nodes: BTreeMap<String, RawNode>,
    /// The text of every recipe file, for hashing and provenance.
    pub texts: Vec<(PathBuf, String)>,
}

/// A `--set node.param=value` override from the command line.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub node: String,
    pub key: String,
    pub value: String,
}

impl std::str::FromStr for Override {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (lhs, value) = s
            .split_once('=')
            .ok_or_else(|| format!("{s:?} is not of the form node.param=value"))?;
        let (node, key) = lhs
            .trim()
            .split_once('.')
            .ok_or_else(|| format!("{lhs:?} is not of the form node.param"))?;
        if node.is_empty() || key.is_empty() {
            return Err(format!("{lhs:?} is not of the form node.param"));
        }
        Ok(Override {
            node: node.to_string(),
            key: key.to_string(),
            value: value.trim().to_string(),
        })
    }
}

fn convert(sm: &SourceMap, v: &toml::Spanned<DeValue<'_>>) -> Item {
    let loc = sm.loc(v.span().start);
    let value = match v.get_ref() {
        DeValue::String(s) => Raw::Str(s.to_string()),
        DeValue::Integer(i) => {
            let digits = i.as_str().replace('_', "");
            match i64::from_str_radix(digits.trim_start_matches('+'), i.radix()) {
                Ok(n) => Raw::Int(n),
                Err(_) => Raw::Float(digits.parse().unwrap_or(f64::INFINITY)),
            }
        }
        DeValue::Float(f) => {
            let s = f.as_str().replace('_', "");
            let x = match s.trim_start_matches(['+', '-']) {
                "inf" => f64::INFINITY,
                "nan" => f64::NAN,
                _ => s.parse().unwrap_or(f64::NAN),
            };
            Raw::Float(if s.starts_with('-') && !x.is_sign_negative() {
                -x
            } else {
                x
            })
        }
        DeValue::Boolean(b) => Raw::Bool(*b),
        DeValue::Datetime(d) => Raw::Datetime(d.to_string()),
        DeValue::Array(a) => Raw::Array(a.iter().map(|e| convert(sm, e)).collect()),
        DeValue::Table(t) => Raw::Table(convert_table(sm, t)),
    };
    Item { loc, value }
}

fn convert_table(sm: &SourceMap, t: &DeTable<'_>) -> BTreeMap<String, Item> {
    t.iter()
        .map(|(k, v)| {
            let mut item = convert(sm, v);
            if !matches!(item.value, Raw::Table(_)) {
                // point at the key, where a reader looks first
                item.loc = sm.loc(k.span().start);
            }
            (k.get_ref().to_string(), item)
        })
        .collect()
}

/// Parses one recipe file into its top-level table.
fn parse_file(path: &Path, text: &str, diags: &mut Vec<Diagnostic>) -> Option<(SourceMap, Entries)> {
    let sm = SourceMap::new(path, text);
    let (table, errors) = DeTable::parse_recoverable(text);
    if !errors.is_empty() {
        for e in errors {
            let loc = e.span().map(|s| sm.loc(s.start));
            let msg = e.message().trim().trim_end_matches('.').to_string();
            diags.push(Diagnostic::new(loc, None, format!("malformed TOML: {msg}")));
        }
        return None;
    }
    let entries = table
        .get_ref()
        .iter()
        .map(|(k, v)| {
            let key_loc = sm.loc(k.span().start);
            (k.get_ref().to_string(), (key_loc, convert(&sm, v)))
        })
        .collect();
    Some((sm, entries))
}

/// `sweep` is read by `sweep::recipe_sweep`; a plain run ignores it.
const TOP_LEVEL: [&str; 5] = ["extends", "limits", "nodes", "print", "sweep"];

/// Loads a recipe file with its `extends` chain and applies `--set` overrides.
/// Problems are pushed to `diags`; the recipe returned is as complete as they allow.
pub fn load(path: &Path, overrides: &[Override], diags: &mut Vec<Diagnostic>) -> Recipe {
    let mut recipe = Recipe {
        path: path.to_path_buf(),
        ..Recipe::default()
    };
    let mut chain: Vec<BTreeMap<String, (Loc, Item)>> = Vec::new();
    let mut next = Some((path.to_path_buf(), None::<Loc>));
    while let Some((file, from)) = next.take() {
        let canonical = file.canonicalize().unwrap_or_else(|_| file.clone());
        if recipe
            .files
            .iter()
            .any(|f| f.canonicalize().unwrap_or_else(|_| f.clone()) == canonical)
        {
            let names: Vec<String> = recipe.files.iter().map(|f| f.display().to_string()).collect();
            diags.push(Diagnostic::new(
                from,
                None,
                format!("extends cycle: {} -> {}", names.join(" -> "), file.display()),
            ));
            break;
        }
        if recipe.files.len() >= MAX_EXTENDS_DEPTH {
            diags.push(Diagnostic::new(
                from,
                None,
                format!("extends chain deeper than {MAX_EXTENDS_DEPTH} files"),
            ));
            break;
        }
        let text = match read_recipe(&file) {
            Ok(t) => t,
            Err(e) => {
                let msg = format!("cannot read recipe {}: {}", file.display(), io_reason(&e));
                diags.push(Diagnostic::new(from, None, msg));
                break;
            }
        };
        recipe.files.push(file.clone());
        recipe.texts.push((file.clone(), text.clone()));
        let Some((_sm, top)) = parse_file(&file, &text, diags) else {
            break;
        };
        for (key, (loc, _)) in &top {
            if !TOP_LEVEL.contains(&key.as_str()) {
                let hint = did_you_mean(key, TOP_LEVEL);
                diags.push(Diagnostic::new(
                    Some(loc.clone()),
                    None,
                    format!("unknown top-level key {key:?}{hint}; a recipe has extends, [print], [limits], [sweep] and [nodes.<name>] tables"),
                ));
            }
        }
        if let Some((loc, item)) = top.get("extends") {
            match &item.value {
                Raw::Str(base) => {
                    let dir = file.parent().unwrap_or(Path::new(""));
                    next = Some((dir.join(base), Some(loc.clone())));
                }
                other => diags.push(Diagnostic::new(
                    Some(loc.clone()),
                    None,
                    format!("extends must be a file name, not {}", other.type_name()),
                )),
            }
        }
        chain.push(top);
    }
    // merge from the farthest base to the recipe itself
    for top in chain.into_iter().rev() {
        merge_file(&mut recipe, top, diags);
    }
    for o in overrides {
        apply_override(&mut recipe, o, diags);
    }
    recipe
}

/// A recipe file's text: only a regular file (not a device or pipe, which could be endless)
/// of at most [`MAX_RECIPE_BYTES`].
fn read_recipe(file: &Path) -> std::io::Result<String> {
    use std::io::{Error, ErrorKind, Read};
    let meta = std::fs::metadata(file)?;
    if !meta.is_file() {
        return Err(Error::other("not a regular file"));
    }
    if meta.len() > MAX_RECIPE_BYTES {
        return Err(Error::other(format!(
            "{} bytes, more than the {} MiB a recipe may have",
            meta.len(),
            MAX_RECIPE_BYTES >> 20
        )));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(file)?
        .take(MAX_RECIPE_BYTES + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_RECIPE_BYTES {
        return Err(Error::other(format!(
            "more than the {} MiB a recipe may have",
            MAX_RECIPE_BYTES >> 20
        )));
    }
    String::from_utf8(bytes).map_err(|_| Error::new(ErrorKind::InvalidData, "not UTF-8 text"))
}

fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".to_string(),
        std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        _ => e.to_string().to_lowercase(),
    }
}

fn merge_file(recipe: &mut Recipe, top: BTreeMap<String, (Loc, Item)>, diags: &mut Vec<Diagnostic>) {
    // [print], [limits] and [sweep]: a later file's entries replace an earlier one's key by key
    let mut table = |name: &str, into: &mut BTreeMap<String, (Loc, Item)>| -> Option<Loc> {
        let (loc, item) = top.get(name)?;
        match &item.value {
            Raw::Table(t) => {
                for (k, v) in t {
                    into.insert(k.clone(), (v.loc.clone(), v.clone()));
                }
                Some(loc.clone())
            }
            other => {
                diags.push(Diagnostic::new(
                    Some(loc.clone()),
                    None,
                    format!("{name} must be a table, not {}", other.type_name()),
                ));
                None
            }
        }
    };
    if let Some(loc) = table("print", &mut recipe.print) {
        recipe.print_loc = Some(loc);
    }
    if let Some(loc) = table("limits", &mut recipe.limits) {
        recipe.limits_loc = Some(loc);
    }
    table("sweep", &mut recipe.sweep);
    let Some((loc, nodes)) = top.get("nodes") else {
        return;
    };
    let Raw::Table(nodes) = &nodes.value else {
        diags.push(Diagnostic::new(
            Some(loc.clone()),
            None,
            "nodes must be a table of [nodes.<name>] tables",
        ));
        return;
    };
    for (name, item) in nodes {
        let Raw::Table(entries) = &item.value else {
            diags.push(Diagnostic::new(
                Some(item.loc.clone()),
                Some(name),
                format!("a node is a table with a kind, not {}", item.value.type_name()),
            ));
            continue;
        };
        let mut kind = None;
        let mut kind_invalid = false;
        let mut rest = BTreeMap::new();
        for (k, v) in entries {
            if k == "kind" {
                match &v.value {
                    Raw::Str(s) => kind = Some((s.clone(), v.loc.clone())),
                    other => {
                        kind_invalid = true;
                        diags.push(Diagnostic::new(
                            Some(v.loc.clone()),
                            Some(name),
                            format!("kind must be a string, not {}", other.type_name()),
                        ))
                    }
                }
            } else {
                rest.insert(k.clone(), (v.loc.clone(), v.clone()));
            }
        }
        let node = recipe.nodes.entry(name.clone()).or_insert_with(|| RawNode {
            name: name.clone(),
            loc: item.loc.clone(),
            kind: None,
            kind_invalid: false,
            entries: BTreeMap::new(),
        });
        node.kind_invalid |= kind_invalid;
        // a node whose kind changes is replaced, not merged
        if let (Some((new, _)), Some((old, _))) = (&kind, &node.kind) {
            if new != old {
                node.entries.clear();
            }
        }
        node.loc = item.loc.clone();
        if kind.is_some() {
            node.kind = kind;
        }
        node.entries.extend(rest);
    }
}

fn apply_override(recipe: &mut Recipe, o: &Override, diags: &mut Vec<Diagnostic>) {
    let file = std::sync::Arc::new(PathBuf::from(format!("--set {}.{}", o.node, o.key)));
    let loc = Loc {
        file,
        line: 1,
        col: 1,
    };
    let Some(node) = recipe.nodes.get_mut(&o.node) else {
        let hint = did_you_mean(&o.node, recipe.nodes.keys().map(String::as_str));
        diags.push(Diagnostic::new(
            Some(loc),
            None,
            format!("no node named {:?}{hint}", o.node),
        ));
        return;
    };
    // a value that is not valid TOML is taken as a bare string
    let value = match DeValue::parse(&o.value) {
        Ok(v) => {
            let sm = SourceMap::new(&loc.file, &o.value);
            let mut item = convert(&sm, &v);
            item.loc = loc.clone();
            item
        }
        Err(_) => Item {
            loc: loc.clone(),
            value: Raw::Str(o.value.clone()),
        },
    };
    if o.key == "kind" {
        if let Raw::Str(s) = &value.value {
            node.kind = Some((s.clone(), loc));
            return;
        }
    }
    node.entries.insert(o.key.clone(), (loc, value));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_parse() {
        let o: Override = "blur.sigma=2.5".parse().unwrap();
        assert_eq!(
            (o.node.as_str(), o.key.as_str(), o.value.as_str()),
            ("blur", "sigma", "2.5")
        );
        assert!("blur=2".parse::<Override>().is_err());
        assert!("blur.sigma".parse::<Override>().is_err());
    }
}

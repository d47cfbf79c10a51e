//! `stylfab schema`: a JSON Schema (draft 7) of the recipe format, generated from the node
//! registry, for editors that check TOML against a schema while it is typed.
//!
//! A node with a `kind` is checked against that kind: its inputs (references), its
//! parameters with their types, ranges, defaults, units and docs, and nothing else. A recipe
//! without `extends` must also give every node a kind and every required parameter and
//! input; a recipe that extends another may override single entries, so only what it
//! writes is checked. What a schema cannot see (references to nodes that exist, port
//! types, cycles, files) is left to `stylfab check`.

use serde_json::{json, Map, Value};
use stylfab_nodes::api::{Default as ParamDefault, NodeKind, ParamSpec, ParamType, PortSpec};

/// The schema's `$id`-less dialect: draft 7 is what TOML tooling (taplo, among others) reads.
pub const DIALECT: &str = "http://json-schema.org/draft-07/schema#";

/// A length as written: a bare number (mm) or a string like "0.5 mm" or "3 px".
const LENGTH_PATTERN: &str = r"^\s*[-+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?\s*(mm|px)?\s*$";
const COLOR_PATTERN: &str = "^#?[0-9a-fA-F]{6}$";
/// An input reference: "node" or "node.output".
const REFERENCE_PATTERN: &str = "^[A-Za-z0-9_-]+(\\.[A-Za-z0-9_-]+)?$";
/// A measured output: a reference, then optionally ':' and keys joined by dots.
const MEASURE_PATTERN: &str = "^[A-Za-z0-9_-]+(\\.[A-Za-z0-9_-]+)?(:[^.:]+(\\.[^.:]+)*)?$";

fn default_json(d: &ParamDefault) -> Option<Value> {
    Some(match d {
        ParamDefault::Required | ParamDefault::Auto => return None,
        ParamDefault::Int(v) => json!(v),
        ParamDefault::Float(v) => json!(v),
        ParamDefault::Bool(v) => json!(v),
        ParamDefault::Choice(v) => json!(v),
        // a bare number is read as mm; px defaults keep their unit
        ParamDefault::Length(l) => match l.unit {
            stylfab_nodes::api::LengthUnit::Mm => json!(l.value),
            stylfab_nodes::api::LengthUnit::Px => json!(l.to_string()),
        },
        ParamDefault::Color([r, g, b]) => json!(format!("#{r:02x}{g:02x}{b:02x}")),
        ParamDefault::Empty => json!([]),
    })
}

fn bounds(schema: &mut Map<String, Value>, min: f64, max: f64) {
    if min.is_finite() {
        schema.insert("minimum".into(), json!(min));
    }
    if max.is_finite() {
        schema.insert("maximum".into(), json!(max));
    }
}

fn param_schema(p: &ParamSpec) -> Value {
    let mut s = Map::new();
    match p.ty {
        ParamType::Int { min, max } => {
            s.insert("type".into(), json!("integer"));
            if min > i64::MIN {
                s.insert("minimum".into(), json!(min));
            }
            if max < i64::MAX {
                s.insert("maximum".into(), json!(max));
            }
        }
        ParamType::Float { min, max } | ParamType::Turn { min, max, .. } => {
            s.insert("type".into(), json!("number"));
            bounds(&mut s, min, max);
        }
        ParamType::Bool => {
            s.insert("type".into(), json!("boolean"));
        }
        ParamType::Choice(options) => {
            s.insert("type".into(), json!("string"));
            s.insert("enum".into(), json!(options));
        }
        ParamType::Length { min, max } => {
            let mut number = Map::new();
            number.insert("type".into(), json!("number"));
            bounds(&mut number, min, max);
            s.insert(
                "anyOf".into(),
                json!([number, {"type": "string", "pattern": LENGTH_PATTERN}]),
            );
        }
        ParamType::Color => {
            s.insert("type".into(), json!("string"));
            s.insert("pattern".into(), json!(COLOR_PATTERN));
        }
        ParamType::File | ParamType::Files { .. } | ParamType::Painting { .. } => {
            s.insert("type".into(), json!("string"));
            s.insert("minLength".into(), json!(1));
        }
        ParamType::Names | ParamType::Parts(_) => {
            s.insert(
                "anyOf".into(),
                json!([
                    {"type": "array", "items": {"type": "string", "minLength": 1}},
                    {"type": "string", "minLength": 1}
                ]),
            );
        }
        ParamType::ColorTable => {
            s.insert("type".into(), json!("object"));
            s.insert(
                "additionalProperties".into(),
                json!({"type": "string", "pattern": COLOR_PATTERN}),
            );
        }
    }
    let range = match p.ty {
        ParamType::Int { min, max } => format!(", {min}..={max}"),
        ParamType::Float { min, max } | ParamType::Turn { min, max, .. } => format!(", {min}..={max}"),
        ParamType::Length { min, max } => format!(", {min}..={max} (mm, or px when written \"N px\")"),
        _ => String::new(),
    };
    let unit = if p.unit.is_empty() {
        String::new()
    } else {
        format!(" [{}]", p.unit)
    };
    if matches!(p.default, ParamDefault::Auto) {
        // the word "auto" gives the choice back to the node (over an extended value)
        let typed = Value::Object(std::mem::take(&mut s));
        s.insert("anyOf".into(), json!([typed, {"const": "auto"}]));
    }
    let default = match default_json(&p.default) {
        Some(d) => {
            s.insert("default".into(), d.clone());
            format!("default {d}")
        }
        None if matches!(p.default, ParamDefault::Auto) => {
            "default auto: chosen by the node (or write \"auto\")".to_string()
        }
        None => "required".to_string(),
    };
    s.insert(
        "description".into(),
        json!(format!("{} ({}{range}{unit}; {default})", p.doc, p.ty.name())),
    );
    Value::Object(s)
}

fn input_schema(kind: &NodeKind, p: &PortSpec) -> Value {
    let optional = if p.optional { ", optional" } else { "" };
    json!({
        "type": "string",
        "pattern": REFERENCE_PATTERN,
        "description": format!(
            "input {} of {} ({}{optional}): {}; a node \"name\" or \"name.output\"",
            p.name, kind.name, p.ty, p.doc
        ),
    })
}

fn kind_schema(k: &NodeKind) -> Value {
    let mut props = Map::new();
    props.insert("kind".into(), json!({"const": k.name, "description": k.doc}));
    for p in k.inputs {
        props.insert(p.name.into(), input_schema(k, p));
    }
    for p in k.params {
        props.insert(p.name.into(), param_schema(p));
    }
    json!({
        "description": format!("{}: {}", k.name, k.doc),
        "properties": props,
        "additionalProperties": false,
    })
}

fn required_of(k: &NodeKind) -> Vec<&'static str> {
    let mut req = vec!["kind"];
    req.extend(k.inputs.iter().filter(|p| !p.optional).map(|p| p.name));
    req.extend(
        k.params
            .iter()
            .filter(|p| matches!(p.default, ParamDefault::Required))
            .map(|p| p.name),
    );
    req
}

/// The recipe schema for the given kinds (the registry: `stylfab_nodes::ALL`).
pub fn schema(kinds: &[NodeKind]) -> Value {
    let mut defs = Map::new();
    let mut by_kind = Vec::new();
    let mut complete = Vec::new();
    for k in kinds {
        defs.insert(format!("kind-{}", k.name), kind_schema(k));
        let is_kind = json!({"properties": {"kind": {"const": k.name}}, "required": ["kind"]});
        by_kind.push(json!({"if": is_kind, "then": {"$ref": format!("#/definitions/kind-{}", k.name)}}));
        complete.push(json!({"if": is_kind, "then": {"required": required_of(k)}}));
    }
    let names: Vec<&str> = kinds.iter().map(|k| k.name).collect();
    defs.insert(
        "node".into(),
        json!({
            "type": "object",
            "description": "a node: its kind, its inputs (references to other nodes' outputs) and its parameters",
            "properties": {"kind": {"type": "string", "enum": names, "description": "the node kind; `stylfab nodes` lists them"}},
            "propertyNames": {"pattern": "^[A-Za-z0-9_-]+$"},
            "allOf": by_kind,
        }),
    );
    defs.insert(
        "complete-node".into(),
        json!({"required": ["kind"], "allOf": complete}),
    );
    json!({
        "$schema": DIALECT,
        "title": "stylfab recipe",
        "description": "A stylfab recipe: a graph of nodes, each a table [nodes.<name>] with its kind, inputs and parameters. Generated by `stylfab schema`.",
        "type": "object",
        "properties": {
            "extends": {"type": "string", "minLength": 1, "description": "a recipe this one inherits, relative to this file; nodes here override its entries"},
            "sweep": {
                "type": "object",
                "description": "for `stylfab sweep`: axes \"node.param\" = [values], the picture its contact sheet shows and the data outputs it measures; run and check ignore it",
                "properties": {
                    "show": {"type": "string", "pattern": REFERENCE_PATTERN, "description": "the output the contact sheet shows: \"node\" or \"node.port\", an image, map, mask or label map (--show overrides it)"},
                    "measure": {
                        "description": "data outputs whose numbers and booleans become sweep.csv columns: \"node.port\", or \"node.port:path\" for a field inside (keys joined by dots); one or a list",
                        "anyOf": [
                            {"type": "string", "pattern": MEASURE_PATTERN},
                            {"type": "array", "items": {"type": "string", "pattern": MEASURE_PATTERN}}
                        ]
                    }
                },
                "patternProperties": {"^[A-Za-z0-9_-]+\\.[A-Za-z0-9_-]+$": {"type": "array", "minItems": 1}},
                "additionalProperties": false
            },
            "print": {
                "type": "object",
                "description": "the physical size of the result; the raster is fitted inside",
                "properties": {
                    "width_mm": {"type": "number", "exclusiveMinimum": 0, "description": "print width in millimetres"},
                    "height_mm": {"type": "number", "exclusiveMinimum": 0, "description": "print height in millimetres"}
                },
                "additionalProperties": false,
                "anyOf": [{"required": ["width_mm"]}, {"required": ["height_mm"]}]
            },
            "limits": limits_schema(),
            "nodes": {
                "type": "object",
                "description": "the nodes by name (letters, digits, '-' and '_')",
                "propertyNames": {"pattern": "^[A-Za-z0-9_-]+$"},
                "additionalProperties": {"$ref": "#/definitions/node"}
            }
        },
        "additionalProperties": false,
        "if": {"not": {"required": ["extends"]}},
        "then": {
            "required": ["nodes"],
            "properties": {"nodes": {"additionalProperties": {"$ref": "#/definitions/complete-node"}}}
        },
        "definitions": defs,
    })
}

/// The `[limits]` table: each setting a positive integer, its default in the description.
fn limits_schema() -> Value {
    let defaults = serde_json::to_value(stylfab_nodes::api::Limits::DEFAULT).unwrap_or_default();
    let properties: Map<String, Value> = crate::graph::LIMIT_SETTINGS
        .iter()
        .map(|(name, doc)| {
            let desc = format!("{doc} (default {})", defaults[*name]);
            (
                name.to_string(),
                json!({"type": "integer", "minimum": 1, "default": defaults[*name], "description": desc}),
            )
        })
        .collect();
    json!({
        "type": "object",
        "description": "resource limits: a node that would exceed one fails with the limit named; limits never change outputs",
        "properties": properties,
        "additionalProperties": false
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_has_a_definition_with_its_parameters() {
        let s = schema(stylfab_nodes::ALL);
        for k in stylfab_nodes::ALL {
            let def = &s["definitions"][format!("kind-{}", k.name)];
            for p in k.params {
                assert!(
                    def["properties"][p.name]["description"].is_string(),
                    "{}.{}",
                    k.name,
                    p.name
                );
            }
            for p in k.inputs {
                assert_eq!(def["properties"][p.name]["type"], "string");
            }
        }
    }
}

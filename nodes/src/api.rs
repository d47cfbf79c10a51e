//! The contract between the engine and every node kind: values on ports, parameter
//! declarations and values, the run context and the error a node returns.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use ndarray::{Array2, Array3};

/// The type of a port: what may be wired into what.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PortType {
    /// A colour photograph or drawing: sRGB-encoded RGB in [0, 1], optional alpha.
    Image,
    /// A scalar float map, one value per pixel (gray levels, smoothness, distances).
    Map,
    /// A binary mask: a region of the print.
    Mask,
    /// A label map: one region index per pixel, with a display colour per label.
    Labels,
    /// Small structured data (palettes, plans, statistics) as JSON.
    Data,
    /// A vector drawing as an SVG document in millimetres.
    Vector,
    /// A finished file for a machine or its software (PDF, PNG with its resolution, ...).
    Document,
    /// A triangle mesh split into named parts.
    Mesh,
    /// A set of named masks with what each is for (woodblocks of a print, elements of a
    /// tactile sheet).
    Layers,
}

impl PortType {
    pub fn name(self) -> &'static str {
        match self {
            PortType::Image => "image",
            PortType::Map => "map",
            PortType::Mask => "mask",
            PortType::Labels => "labels",
            PortType::Data => "data",
            PortType::Vector => "vector",
            PortType::Document => "document",
            PortType::Mesh => "mesh",
            PortType::Layers => "layers",
        }
    }
}

impl fmt::Display for PortType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A colour image: `rgb` is (height, width, 3) with sRGB-encoded values in [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub rgb: Array3<f32>,
    pub alpha: Option<Array2<f32>>,
}

impl Image {
    pub fn width(&self) -> usize {
        self.rgb.dim().1
    }
    pub fn height(&self) -> usize {
        self.rgb.dim().0
    }
}

/// The label of a pixel that belongs to no region (unlabeled scribble pixels).
pub const UNLABELED: u32 = u32::MAX;

/// A label map: per pixel a region index into `colors` (or [`UNLABELED`]), with a display
/// colour (sRGB 8 bit) per region and, when known, its name (`names` is empty or as long as
/// `colors`).
#[derive(Clone, Debug, PartialEq)]
pub struct LabelMap {
    pub labels: Array2<u32>,
    pub colors: Vec<[u8; 3]>,
    pub names: Vec<String>,
}

impl LabelMap {
    /// The number of regions.
    pub fn regions(&self) -> usize {
        self.colors.len()
    }
}

/// A finished file: its bytes and the extension it is written with (`"pdf"`, `"png"`).
#[derive(Clone, Debug, PartialEq)]
pub struct Document {
    pub extension: String,
    pub bytes: Vec<u8>,
}

/// A triangle mesh in a right-handed, z-up frame, split into named parts.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<[f32; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle, the index of its part in `part_names`.
    pub triangle_parts: Vec<u32>,
    pub part_names: Vec<String>,
}

/// One named mask of a set, with what it is for as JSON (role, paint, pressure, ...).
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    pub name: String,
    pub mask: Array2<bool>,
    pub meta: serde_json::Value,
}

impl Layer {
    /// The part the layer draws (`meta.part`), if it names one: the element the tactile
    /// rules group a part's outline and texture into.
    pub fn part(&self) -> Option<&str> {
        self.meta.get("part").and_then(serde_json::Value::as_str)
    }
    /// The layer's role (`meta.role`: a woodblock's masking/wet/shadow/dry/detail, a tactile
    /// layer's outline/texture/...), if it names one.
    pub fn role(&self) -> Option<&str> {
        self.meta.get("role").and_then(serde_json::Value::as_str)
    }
}

/// A value travelling along an edge of the graph.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Image(Image),
    Map(Array2<f32>),
    Mask(Array2<bool>),
    Labels(LabelMap),
    Data(serde_json::Value),
    Vector(String),
    Document(Document),
    Mesh(Mesh),
    Layers(Vec<Layer>),
}

impl Value {
    pub fn port_type(&self) -> PortType {
        match self {
            Value::Image(_) => PortType::Image,
            Value::Map(_) => PortType::Map,
            Value::Mask(_) => PortType::Mask,
            Value::Labels(_) => PortType::Labels,
            Value::Data(_) => PortType::Data,
            Value::Vector(_) => PortType::Vector,
            Value::Document(_) => PortType::Document,
            Value::Mesh(_) => PortType::Mesh,
            Value::Layers(_) => PortType::Layers,
        }
    }

    /// The approximate memory the value holds, in bytes.
    pub fn approx_bytes(&self) -> u64 {
        let n = match self {
            Value::Image(i) => i.rgb.len() * 4 + i.alpha.as_ref().map_or(0, |a| a.len() * 4),
            Value::Map(m) => m.len() * 4,
            Value::Mask(m) => m.len(),
            Value::Labels(l) => l.labels.len() * 4,
            Value::Data(_) => 0,
            Value::Vector(s) => s.len(),
            Value::Document(d) => d.bytes.len(),
            Value::Mesh(m) => m.vertices.len() * 12 + m.triangles.len() * 16,
            Value::Layers(l) => l.iter().map(|l| l.mask.len()).sum(),
        };
        n as u64
    }

    /// Width and height in pixels of a raster value.
    pub fn raster_size(&self) -> Option<(usize, usize)> {
        match self {
            Value::Image(i) => Some((i.width(), i.height())),
            Value::Map(m) => Some((m.dim().1, m.dim().0)),
            Value::Mask(m) => Some((m.dim().1, m.dim().0)),
            Value::Labels(l) => Some((l.labels.dim().1, l.labels.dim().0)),
            Value::Layers(l) => l.first().map(|l| (l.mask.dim().1, l.mask.dim().0)),
            Value::Data(_) | Value::Vector(_) | Value::Document(_) | Value::Mesh(_) => None,
        }
    }
}

/// One input or output port of a node kind.
#[derive(Clone, Copy, Debug)]
pub struct PortSpec {
    pub name: &'static str,
    pub ty: PortType,
    /// An optional input may be left unwired.
    pub optional: bool,
    pub doc: &'static str,
}

impl PortSpec {
    pub const fn new(name: &'static str, ty: PortType, doc: &'static str) -> Self {
        PortSpec {
            name,
            ty,
            optional: false,
            doc,
        }
    }
    pub const fn optional(name: &'static str, ty: PortType, doc: &'static str) -> Self {
        PortSpec {
            name,
            ty,
            optional: true,
            doc,
        }
    }
}

/// The unit a length is written in. Recipe lengths are millimetres of the final print unless
/// written with a `px` suffix.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    Mm,
    Px,
}

/// A length on the print, in millimetres or pixels.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Length {
    pub value: f64,
    pub unit: LengthUnit,
}

impl Length {
    pub const fn mm(value: f64) -> Self {
        Length {
            value,
            unit: LengthUnit::Mm,
        }
    }
    pub const fn px(value: f64) -> Self {
        Length {
            value,
            unit: LengthUnit::Px,
        }
    }
    /// This length in pixels at the given scale.
    pub fn to_px(self, scale: PixelScale) -> f64 {
        match self.unit {
            LengthUnit::Px => self.value,
            LengthUnit::Mm => self.value * scale.px_per_mm,
        }
    }
    /// This length in pixels as the radius of a structuring element (a disk): as
    /// [`Length::to_px`], except that a radius above 0 but under one pixel is one pixel, the
    /// 3x3 cross (OpenCV's smallest `2r + 1` ellipse, which is what the thesis' 0.25 mm is at
    /// its 4 px/mm). A smoothing step given in mm so acts at every print scale instead of
    /// silently doing nothing below 4 px/mm; 0 still means none.
    pub fn to_radius_px(self, scale: PixelScale) -> f64 {
        let r = self.to_px(scale);
        if r > 0.0 && r < 1.0 {
            1.0
        } else {
            r
        }
    }
}

impl fmt::Display for Length {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.unit {
            LengthUnit::Mm => write!(f, "{} mm", self.value),
            LengthUnit::Px => write!(f, "{} px", self.value),
        }
    }
}

/// The declared type of a parameter, with its allowed range.
#[derive(Clone, Copy, Debug)]
pub enum ParamType {
    Int {
        min: i64,
        max: i64,
    },
    Float {
        min: f64,
        max: f64,
    },
    Bool,
    /// One of a fixed set of words.
    Choice(&'static [&'static str]),
    /// A length in mm (a bare number) or px (`"3 px"`), between `min` and `max` in its unit.
    Length {
        min: f64,
        max: f64,
    },
    /// An sRGB colour written `"#rrggbb"`.
    Color,
    /// A file read by the engine, path relative to the recipe; the node sees its bytes.
    File,
    /// A file like [`ParamType::File`] that names other files it needs (a `.gltf` and its
    /// `.bin` buffers, a dataset's index and its meshes). The engine calls `companions` on
    /// the file's bytes for their paths, relative to the file's folder; it refuses any path
    /// that leaves that folder, reads and hashes each one into the node's key, watches them
    /// and hands their bytes to the node ([`Params::companion`]). When the path names a
    /// folder, the engine reads the file `in_folder` in it instead (when that is `Some`).
    Files {
        in_folder: Option<&'static str>,
        companions: CompanionsFn,
    },
    /// A file like [`ParamType::File`] that a person paints: a PNG over the image on the
    /// input `over`, drawn in flat colours that the colour-table parameter `colors` names,
    /// on the colour parameter `blank` (the paper). The engine lets the live page edit it
    /// (`watch --serve`) without knowing the kind.
    Painting {
        over: &'static str,
        colors: &'static str,
        blank: &'static str,
    },
    /// A list of names, written `["sky", "water"]`.
    Names,
    /// A float like [`ParamType::Float`]: an angle turning what the node's image output
    /// `view` shows, which the live page sets by dragging across that image (a drag across
    /// its whole width adds `per_width`; the value is wrapped into `[min, max)`). Unset
    /// ([`Default::Auto`]), the node chooses it and reports its choice at the JSON pointer
    /// `chosen.1` of its data output `chosen.0`, where the page's drag starts from.
    Turn {
        min: f64,
        max: f64,
        view: &'static str,
        per_width: f64,
        chosen: (&'static str, &'static str),
    },
    /// A list of names like [`ParamType::Names`] naming parts, as [`Layer::part`] does, which
    /// the live page edits by clicking a part on a picture of layers that name parts (an
    /// output downstream of the node).
    Parts(PartsEdit),
    /// A table of named colours, written `{ skin = "#e0a080", hair = "#402010" }` or as a
    /// `[nodes.<name>.<param>]` sub-table.
    ColorTable,
}

impl ParamType {
    pub fn name(&self) -> &'static str {
        match self {
            ParamType::Int { .. } => "integer",
            ParamType::Float { .. } => "float",
            ParamType::Bool => "boolean",
            ParamType::Choice(_) => "choice",
            ParamType::Length { .. } => "length",
            ParamType::Color => "color",
            ParamType::File => "file",
            ParamType::Files { .. } => "file (with the files it names)",
            ParamType::Painting { .. } => "painted file",
            ParamType::Names => "names",
            ParamType::Turn { .. } => "angle",
            ParamType::Parts(_) => "part names",
            ParamType::ColorTable => "colour table",
        }
    }
}

/// The files a [`ParamType::Files`] file names, from its bytes: paths relative to its
/// folder, `/`-separated. An error is a reason naming what is wrong ("buffer 0's URI
/// \"../a.bin\" leaves the file's folder"); the engine adds the file's path.
pub type CompanionsFn = fn(&[u8]) -> Result<Vec<String>, String>;

/// How the live page edits a [`ParamType::Parts`] list.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PartsEdit {
    /// Every part, the first painted first (the farthest): the page brings a clicked part
    /// to the front or sends it to the back. When the list is empty (the node's own order)
    /// the page starts from the order in which the clicked picture's layers name the parts.
    Order,
    /// Some parts: the page adds a clicked part or takes it away; `action` says what listing
    /// does to a part ("explode").
    Set { action: &'static str },
}

/// A parameter's default as written in a node kind's declaration.
#[derive(Clone, Copy, Debug)]
pub enum Default {
    /// The recipe must set this parameter.
    Required,
    Int(i64),
    Float(f64),
    Bool(bool),
    Choice(&'static str),
    Length(Length),
    Color([u8; 3]),
    /// An empty list or table.
    Empty,
    /// Optional: unset unless the recipe sets it, and the node then chooses the value from
    /// its other parameters and inputs (its doc says how). `Params::get` is `None` for it.
    Auto,
}

/// One parameter of a node kind.
#[derive(Clone, Copy, Debug)]
pub struct ParamSpec {
    pub name: &'static str,
    pub ty: ParamType,
    pub default: Default,
    /// The unit a user reads the value in ("mm", "px", "0-255", ""), for docs.
    pub unit: &'static str,
    pub doc: &'static str,
}

impl ParamSpec {
    /// The default as a value, or `None` when the parameter is required or chosen by the
    /// node when unset ([`Default::Auto`]).
    pub fn default_value(&self) -> Option<ParamValue> {
        Some(match self.default {
            Default::Required | Default::Auto => return None,
            Default::Int(v) => ParamValue::Int(v),
            Default::Float(v) => ParamValue::Float(v),
            Default::Bool(v) => ParamValue::Bool(v),
            Default::Choice(v) => ParamValue::Choice(v.to_string()),
            Default::Length(v) => ParamValue::Length(v),
            Default::Color(v) => ParamValue::Color(v),
            Default::Empty => match self.ty {
                ParamType::ColorTable => ParamValue::ColorTable(BTreeMap::new()),
                _ => ParamValue::Names(Vec::new()),
            },
        })
    }
}

/// The content of a file parameter, read and hashed by the engine.
#[derive(Clone, Debug, PartialEq)]
pub struct FileInput {
    /// The path as the recipe wrote it (for messages).
    pub path: String,
    pub bytes: Arc<Vec<u8>>,
    /// blake3 of the bytes, hex.
    pub hash: String,
}

/// A parameter's value after validation and defaults.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    Int(i64),
    Float(f64),
    Bool(bool),
    Choice(String),
    Length(Length),
    Color([u8; 3]),
    File(FileInput),
    Names(Vec<String>),
    ColorTable(BTreeMap<String, [u8; 3]>),
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Int(v) => write!(f, "{v}"),
            ParamValue::Float(v) => write!(f, "{v}"),
            ParamValue::Bool(v) => write!(f, "{v}"),
            ParamValue::Choice(v) => write!(f, "{v:?}"),
            ParamValue::Length(v) => write!(f, "{v}"),
            ParamValue::Color([r, g, b]) => write!(f, "#{r:02x}{g:02x}{b:02x}"),
            ParamValue::File(v) => write!(f, "{:?}", v.path),
            ParamValue::Names(v) => write!(f, "{v:?}"),
            ParamValue::ColorTable(t) => {
                let items: Vec<String> = t
                    .iter()
                    .map(|(k, [r, g, b])| format!("{k} = \"#{r:02x}{g:02x}{b:02x}\""))
                    .collect();
                write!(f, "{{ {} }}", items.join(", "))
            }
        }
    }
}

/// All parameters of one node, validated and with defaults filled in.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Params {
    values: BTreeMap<String, ParamValue>,
    /// Per [`ParamType::Files`] parameter, the files it names, by their relative path.
    companions: BTreeMap<String, BTreeMap<String, FileInput>>,
}

impl Params {
    pub fn new(values: BTreeMap<String, ParamValue>) -> Self {
        Params {
            values,
            companions: BTreeMap::new(),
        }
    }
    /// Sets a parameter's value.
    pub fn set(&mut self, name: &str, value: ParamValue) {
        self.values.insert(name.to_string(), value);
    }
    /// Gives file parameter `param` the file `rel` it names (relative to its folder).
    pub fn set_companion(&mut self, param: &str, rel: &str, file: FileInput) {
        self.companions
            .entry(param.to_string())
            .or_default()
            .insert(rel.to_string(), file);
    }
    /// The file `rel` that file parameter `param` names, as the engine read it.
    pub fn companion(&self, param: &str, rel: &str) -> Option<&FileInput> {
        self.companions.get(param)?.get(rel)
    }
    /// Every file that file parameter `param` names, by relative path.
    pub fn companions(&self, param: &str) -> impl Iterator<Item = (&String, &FileInput)> {
        self.companions.get(param).into_iter().flatten()
    }
    pub fn iter(&self) -> impl Iterator<Item = (&String, &ParamValue)> {
        self.values.iter()
    }
    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.values.get(name)
    }
    fn expect(&self, name: &str) -> Result<&ParamValue, NodeError> {
        self.values
            .get(name)
            .ok_or_else(|| NodeError::new(format!("parameter {name:?} is not set")))
    }
    fn mismatch(name: &str, want: &str) -> NodeError {
        NodeError::new(format!("parameter {name:?} is not a {want}"))
    }
    pub fn int(&self, name: &str) -> Result<i64, NodeError> {
        match self.expect(name)? {
            ParamValue::Int(v) => Ok(*v),
            _ => Err(Self::mismatch(name, "integer")),
        }
    }
    pub fn float(&self, name: &str) -> Result<f64, NodeError> {
        match self.expect(name)? {
            ParamValue::Float(v) => Ok(*v),
            ParamValue::Int(v) => Ok(*v as f64),
            _ => Err(Self::mismatch(name, "float")),
        }
    }
    pub fn bool(&self, name: &str) -> Result<bool, NodeError> {
        match self.expect(name)? {
            ParamValue::Bool(v) => Ok(*v),
            _ => Err(Self::mismatch(name, "boolean")),
        }
    }
    pub fn choice(&self, name: &str) -> Result<&str, NodeError> {
        match self.expect(name)? {
            ParamValue::Choice(v) => Ok(v),
            _ => Err(Self::mismatch(name, "choice")),
        }
    }
    pub fn length(&self, name: &str) -> Result<Length, NodeError> {
        match self.expect(name)? {
            ParamValue::Length(v) => Ok(*v),
            _ => Err(Self::mismatch(name, "length")),
        }
    }
    pub fn color(&self, name: &str) -> Result<[u8; 3], NodeError> {
        match self.expect(name)? {
            ParamValue::Color(v) => Ok(*v),
            _ => Err(Self::mismatch(name, "color")),
        }
    }
    pub fn names(&self, name: &str) -> Result<&[String], NodeError> {
        match self.expect(name)? {
            ParamValue::Names(v) => Ok(v),
            _ => Err(Self::mismatch(name, "list of names")),
        }
    }
    pub fn color_table(&self, name: &str) -> Result<&BTreeMap<String, [u8; 3]>, NodeError> {
        match self.expect(name)? {
            ParamValue::ColorTable(v) => Ok(v),
            _ => Err(Self::mismatch(name, "colour table")),
        }
    }
    pub fn file(&self, name: &str) -> Result<&FileInput, NodeError> {
        match self.expect(name)? {
            ParamValue::File(v) => Ok(v),
            _ => Err(Self::mismatch(name, "file")),
        }
    }
}

/// The physical size of the final print, from the recipe's `[print]` table.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PrintSize {
    pub width_mm: Option<f64>,
    pub height_mm: Option<f64>,
}

/// Pixels per millimetre of the print for a raster of a given size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelScale {
    pub px_per_mm: f64,
}

/// The thesis' scale when a recipe gives no print size: 800x600 px printed as 200x150 mm.
pub const DEFAULT_PX_PER_MM: f64 = 4.0;

impl PixelScale {
    /// The scale at which a `width` x `height` px raster fits inside the print size (the
    /// smaller of the two axis scales); the thesis' 4 px/mm when no print size is given.
    pub fn for_raster(print: Option<PrintSize>, width: usize, height: usize) -> Self {
        let mm_per_px = print.and_then(|p| {
            let sx = p.width_mm.map(|w| w / width.max(1) as f64);
            let sy = p.height_mm.map(|h| h / height.max(1) as f64);
            match (sx, sy) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            }
        });
        PixelScale {
            px_per_mm: mm_per_px.map_or(DEFAULT_PX_PER_MM, |s| 1.0 / s),
        }
    }
}

/// Resource limits of a run (the recipe's `[limits]` table): a node that would exceed one
/// fails with the limit named instead of exhausting the machine. Limits never change an
/// output, only whether it is computed, so they are not part of cache keys.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Limits {
    /// The most pixels (width x height) of any raster a node reads, makes or outputs.
    pub max_image_pixels: u64,
    /// The most triangles of a mesh.
    pub max_mesh_faces: u64,
    /// The most vertices of a mesh.
    pub max_mesh_vertices: u64,
    /// The most named parts of a mesh (or objects in a mesh file).
    pub max_parts: u64,
    /// The most memory, in MiB, a node may allocate for its large buffers (estimated before
    /// they are allocated).
    pub max_node_memory_mb: u64,
}

impl Limits {
    /// The defaults: 100 megapixels, 20 million faces and vertices, 10,000 parts, 4 GiB.
    pub const DEFAULT: Limits = Limits {
        max_image_pixels: 100_000_000,
        max_mesh_faces: 20_000_000,
        max_mesh_vertices: 20_000_000,
        max_parts: 10_000,
        max_node_memory_mb: 4096,
    };

    /// The memory limit in bytes.
    pub fn max_node_bytes(&self) -> u64 {
        self.max_node_memory_mb.saturating_mul(1 << 20)
    }

    /// Checks a `width` x `height` px raster about to be made (`what` names it) against
    /// `max_image_pixels`, and its `bytes_per_pixel` (all buffers together) against
    /// `max_node_memory_mb`.
    pub fn check_raster(
        &self,
        what: &str,
        width: u64,
        height: u64,
        bytes_per_pixel: u64,
    ) -> Result<(), NodeError> {
        let pixels = width.saturating_mul(height);
        if pixels > self.max_image_pixels {
            return Err(NodeError::new(format!(
                "{what} is {width} x {height} px ({pixels} pixels), more than limits.max_image_pixels ({})",
                self.max_image_pixels
            )));
        }
        self.check_memory(what, pixels.saturating_mul(bytes_per_pixel))
    }

    /// Checks an allocation of `bytes` (`what` names it) against `max_node_memory_mb`.
    pub fn check_memory(&self, what: &str, bytes: u64) -> Result<(), NodeError> {
        if bytes > self.max_node_bytes() {
            return Err(NodeError::new(format!(
                "{what} would need about {} MiB of memory, more than limits.max_node_memory_mb ({})",
                bytes.div_ceil(1 << 20),
                self.max_node_memory_mb
            )));
        }
        Ok(())
    }

    /// Checks a mesh's size (`what` names it) against the mesh limits.
    pub fn check_mesh(&self, what: &str, faces: u64, vertices: u64, parts: u64) -> Result<(), NodeError> {
        for (n, limit, name, unit) in [
            (faces, self.max_mesh_faces, "max_mesh_faces", "faces"),
            (vertices, self.max_mesh_vertices, "max_mesh_vertices", "vertices"),
            (parts, self.max_parts, "max_parts", "parts"),
        ] {
            if n > limit {
                return Err(NodeError::new(format!(
                    "{what} has {n} {unit}, more than limits.{name} ({limit})"
                )));
            }
        }
        Ok(())
    }

    /// Checks a value a node produced against the limits (`what` names it): raster sizes,
    /// mesh sizes and the value's approximate memory.
    pub fn check_value(&self, what: &str, value: &Value) -> Result<(), NodeError> {
        if let Some((w, h)) = value.raster_size() {
            self.check_raster(what, w as u64, h as u64, 0)?;
        }
        if let Value::Mesh(m) = value {
            let parts = m.part_names.len() as u64;
            self.check_mesh(what, m.triangles.len() as u64, m.vertices.len() as u64, parts)?;
        }
        self.check_memory(what, value.approx_bytes())
    }
}

impl std::default::Default for Limits {
    fn default() -> Self {
        Limits::DEFAULT
    }
}

/// Where a long node reports how far it is: a fraction in [0, 1] handed to whoever runs it
/// (the executor passes it on to the run's observer, the CLI shows it). Reporting never
/// changes an output and is not part of any cache key; a handle may be used from any thread.
/// [`Progress::part`] maps a stage of the work onto a sub-range, so a helper reports its own
/// 0 to 1 without knowing where it sits in the node.
#[derive(Clone, Copy)]
pub struct Progress<'a> {
    sink: Option<&'a (dyn Fn(f64) + Sync)>,
    /// The sub-range `[from, from + span]` of the node's progress this handle covers.
    from: f64,
    span: f64,
}

impl<'a> Progress<'a> {
    /// A handle reporting to `sink`.
    pub fn new(sink: &'a (dyn Fn(f64) + Sync)) -> Self {
        Progress {
            sink: Some(sink),
            from: 0.0,
            span: 1.0,
        }
    }
    /// A handle that reports nowhere.
    pub const fn none() -> Self {
        Progress {
            sink: None,
            from: 0.0,
            span: 1.0,
        }
    }
    /// Reports that `done` (0 to 1, clamped) of this handle's work is done.
    pub fn report(&self, done: f64) {
        if let Some(sink) = self.sink {
            let done = if done.is_nan() { 0.0 } else { done.clamp(0.0, 1.0) };
            sink(self.from + self.span * done);
        }
    }
    /// Reports `done` of `total` steps done.
    pub fn steps(&self, done: usize, total: usize) {
        self.report(if total == 0 {
            1.0
        } else {
            done as f64 / total as f64
        });
    }
    /// The handle of a stage that runs from `from` to `to` (fractions of this handle's work).
    pub fn part(&self, from: f64, to: f64) -> Progress<'a> {
        let (from, to) = (from.clamp(0.0, 1.0), to.clamp(0.0, 1.0));
        Progress {
            sink: self.sink,
            from: self.from + self.span * from,
            span: self.span * (to - from).max(0.0),
        }
    }
}

impl std::default::Default for Progress<'_> {
    fn default() -> Self {
        Progress::none()
    }
}

impl fmt::Debug for Progress<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Progress")
            .field("reports", &self.sink.is_some())
            .field("from", &self.from)
            .field("span", &self.span)
            .finish()
    }
}

/// What a node may know about the run besides its inputs and parameters.
#[derive(Clone, Copy, Debug)]
pub struct Context<'a> {
    /// The recipe's print size; only given to kinds with length parameters.
    pub print: Option<PrintSize>,
    /// A seed derived from the node's cache key, for any randomness the node needs.
    pub seed: u64,
    /// The run's resource limits; a node checks large allocations against them.
    pub limits: Limits,
    /// Where a node that takes long reports how far it is (no effect on its outputs).
    pub progress: Progress<'a>,
}

impl std::default::Default for Context<'_> {
    /// No print size, seed 0, the default limits, progress reported nowhere.
    fn default() -> Self {
        Context {
            print: None,
            seed: 0,
            limits: Limits::DEFAULT,
            progress: Progress::none(),
        }
    }
}

impl Context<'_> {
    pub fn scale_for(&self, width: usize, height: usize) -> PixelScale {
        PixelScale::for_raster(self.print, width, height)
    }
}

/// The values on a node's input ports.
#[derive(Clone, Debug, Default)]
pub struct Inputs {
    values: BTreeMap<&'static str, Arc<Value>>,
}

impl Inputs {
    pub fn new(values: BTreeMap<&'static str, Arc<Value>>) -> Self {
        Inputs { values }
    }
    pub fn get(&self, port: &str) -> Option<&Value> {
        self.values.get(port).map(|v| v.as_ref())
    }
    fn expect(&self, port: &str) -> Result<&Value, NodeError> {
        self.get(port)
            .ok_or_else(|| NodeError::new(format!("input {port:?} is not connected")))
    }
    fn mismatch(port: &str, want: PortType, got: &Value) -> NodeError {
        NodeError::new(format!(
            "input {port:?} carries {} where {want} was expected",
            got.port_type()
        ))
    }
    pub fn image(&self, port: &str) -> Result<&Image, NodeError> {
        match self.expect(port)? {
            Value::Image(v) => Ok(v),
            v => Err(Self::mismatch(port, PortType::Image, v)),
        }
    }
    pub fn map(&self, port: &str) -> Result<&Array2<f32>, NodeError> {
        match self.expect(port)? {
            Value::Map(v) => Ok(v),
            v => Err(Self::mismatch(port, PortType::Map, v)),
        }
    }
    pub fn mask(&self, port: &str) -> Result<&Array2<bool>, NodeError> {
        match self.expect(port)? {
            Value::Mask(v) => Ok(v),
            v => Err(Self::mismatch(port, PortType::Mask, v)),
        }
    }
    pub fn labels(&self, port: &str) -> Result<&LabelMap, NodeError> {
        match self.expect(port)? {
            Value::Labels(v) => Ok(v),
            v => Err(Self::mismatch(port, PortType::Labels, v)),
        }
    }
    pub fn mesh(&self, port: &str) -> Result<&Mesh, NodeError> {
        match self.expect(port)? {
            Value::Mesh(v) => Ok(v),
            v => Err(Self::mismatch(port, PortType::Mesh, v)),
        }
    }
    pub fn vector(&self, port: &str) -> Result<&str, NodeError> {
        match self.expect(port)? {
            Value::Vector(v) => Ok(v),
            v => Err(Self::mismatch(port, PortType::Vector, v)),
        }
    }
    pub fn layers(&self, port: &str) -> Result<&[Layer], NodeError> {
        match self.expect(port)? {
            Value::Layers(v) => Ok(v),
            v => Err(Self::mismatch(port, PortType::Layers, v)),
        }
    }
    pub fn data(&self, port: &str) -> Result<&serde_json::Value, NodeError> {
        match self.expect(port)? {
            Value::Data(v) => Ok(v),
            v => Err(Self::mismatch(port, PortType::Data, v)),
        }
    }
}

/// The values a node produced, by output port name.
pub type Outputs = BTreeMap<&'static str, Value>;

/// Why a node failed, in words a user can act on (lower case, no trailing period).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct NodeError {
    pub message: String,
}

impl NodeError {
    pub fn new(message: impl Into<String>) -> Self {
        NodeError {
            message: message.into(),
        }
    }
}

/// The signature every node kind implements: a pure function of inputs and parameters.
pub type RunFn = fn(&Inputs, &Params, &Context) -> Result<Outputs, NodeError>;

/// A node kind: its name, version, ports, parameters and the function that runs it.
#[derive(Clone, Copy, Debug)]
pub struct NodeKind {
    /// The name recipes use in `kind = "..."`, kebab-case.
    pub name: &'static str,
    /// Bumped whenever the algorithm's output changes, so cached results are not reused.
    pub version: u32,
    /// One line on what the node computes.
    pub doc: &'static str,
    pub inputs: &'static [PortSpec],
    /// The first output is the node's default output (`"blur"` means `"blur.<first>"`).
    pub outputs: &'static [PortSpec],
    pub params: &'static [ParamSpec],
    pub run: RunFn,
}

impl NodeKind {
    pub fn input(&self, name: &str) -> Option<&PortSpec> {
        self.inputs.iter().find(|p| p.name == name)
    }
    pub fn output(&self, name: &str) -> Option<&PortSpec> {
        self.outputs.iter().find(|p| p.name == name)
    }
    pub fn param(&self, name: &str) -> Option<&ParamSpec> {
        self.params.iter().find(|p| p.name == name)
    }
    /// Every parameter that has a default, at its default.
    pub fn default_params(&self) -> BTreeMap<String, ParamValue> {
        self.params
            .iter()
            .filter_map(|p| Some((p.name.to_string(), p.default_value()?)))
            .collect()
    }
    /// The defaults with `extra` set on top (for tests and tools that vary a few parameters).
    pub fn params_with(&self, extra: &[(&str, ParamValue)]) -> Params {
        let mut m = self.default_params();
        for (k, v) in extra {
            m.insert(k.to_string(), v.clone());
        }
        Params::new(m)
    }
    /// Whether the node converts millimetres to pixels, and so depends on the print size.
    pub fn uses_print_size(&self) -> bool {
        self.params
            .iter()
            .any(|p| matches!(p.ty, ParamType::Length { .. }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_parts_map_onto_their_range() {
        let seen = std::sync::Mutex::new(Vec::new());
        let sink = |f: f64| seen.lock().unwrap().push(f);
        let p = Progress::new(&sink);
        p.report(0.5);
        let second = p.part(0.5, 1.0);
        second.report(0.5);
        second.part(0.0, 0.5).steps(1, 2);
        second.report(7.0);
        p.steps(0, 0);
        Progress::none().report(0.3);
        assert_eq!(*seen.lock().unwrap(), [0.5, 0.75, 0.625, 1.0, 1.0]);
    }

    #[test]
    fn a_radius_under_a_pixel_is_one_pixel_and_zero_stays_none() {
        let at = |px_per_mm| PixelScale { px_per_mm };
        assert_eq!(Length::mm(0.25).to_radius_px(at(2.255)), 1.0);
        assert_eq!(Length::mm(0.25).to_radius_px(at(4.0)), 1.0);
        assert_eq!(Length::mm(0.5).to_radius_px(at(3.2)), 0.5 * 3.2);
        assert_eq!(Length::mm(0.0).to_radius_px(at(2.255)), 0.0);
        assert_eq!(Length::px(0.4).to_radius_px(at(2.255)), 1.0);
        assert!((Length::mm(0.25).to_px(at(2.255)) - 0.56375).abs() < 1e-9);
    }
}

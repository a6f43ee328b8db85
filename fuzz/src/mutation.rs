//! Structured inputs for `mutate_scene`: a valid seed scene, up to [`MAX_EDITS`] edits to its
//! JSON and its binary buffer, written out as a .gltf (buffer 0 a data URI) or a .glb (buffer 0
//! the BIN chunk). Random bytes rarely get past the JSON parser; edited scenes reach every
//! check of validation and the loader, one or two faults at a time.

use arbitrary::Arbitrary;
use base64::Engine as _;
use serde_json::{Map, Value};
use std::sync::OnceLock;

/// The valid scenes edits start from (relative to the repository): data-URI and external
/// buffers, textures, every light type, cameras, matrices, a deep node chain.
const SEEDS: &[&str] = &[
    "tests/data/data-uri.gltf",
    "tests/data/point-over-floor.gltf",
    "tests/data/emitter-over-floor.gltf",
    "tests/data/matrix-transform.gltf",
    "tests/data/clamped-factors.gltf",
    "tests/data/deep-chain.gltf",
    "tests/data/nan-positions.gltf",
    "scenes/cornell-box.gltf",
    "scenes/lights.gltf",
    "scenes/sun-room.gltf",
];

/// At most this many edits are applied, so that an input stays close to its seed.
const MAX_EDITS: usize = 8;

/// Stands for buffer 0's data URI while the JSON is edited; replaced (wherever edits copied it)
/// when the file is written.
const BIN_PLACEHOLDER: &str = "kiln-fuzz:bin";

/// One seed: its JSON and buffer 0's bytes.
struct Seed {
    json: Value,
    bin: Vec<u8>,
}

fn seeds() -> &'static [Seed] {
    static SEEDS_LOADED: OnceLock<Vec<Seed>> = OnceLock::new();
    SEEDS_LOADED.get_or_init(|| SEEDS.iter().map(|s| load_seed(s)).collect())
}

fn load_seed(relative: &str) -> Seed {
    let path = crate::repository().join(relative);
    let json: Value = serde_json::from_slice(&std::fs::read(&path).expect("read a seed"))
        .expect("a seed is JSON");
    let uri = json["buffers"][0]["uri"]
        .as_str()
        .expect("seed buffer 0 has a uri");
    let bin = match uri.split_once(";base64,") {
        Some((_, data)) => base64::engine::general_purpose::STANDARD
            .decode(data)
            .expect("a seed's data URI is base64"),
        None => std::fs::read(path.parent().unwrap().join(uri)).expect("read a seed's buffer"),
    };
    Seed { json, bin }
}

/// How the edited scene is written.
#[derive(Arbitrary, Debug, Clone, Copy)]
pub enum Container {
    /// JSON, buffer 0 as a base64 data URI.
    Gltf,
    /// GLB: JSON chunk, buffer 0 (no uri) as the BIN chunk.
    Glb,
    /// GLB whose header, chunk lengths or chunk types are off by the given amounts.
    BrokenGlb {
        length_delta: i8,
        json_length_delta: i8,
        bin_length_delta: i8,
        chunk_type_xor: u8,
    },
}

/// The fuzzer's input: a seed, edits, a container.
#[derive(Arbitrary, Debug)]
pub struct Mutation {
    seed: u8,
    container: Container,
    edits: Vec<Edit>,
}

/// One change. `at` picks a JSON value by its place in a pre-order walk of the document (modulo
/// the number of values); `offset` a byte of buffer 0 (modulo its length).
#[derive(Arbitrary, Debug)]
enum Edit {
    /// Replace a value.
    Set { at: u16, value: Scalar },
    /// Remove a value from its object or array.
    Remove { at: u16 },
    /// Replace a value by a copy of another (which may contain it).
    Copy { from: u16, to: u16 },
    /// Add a key to an object (or push onto an array).
    Insert { at: u16, key: Key, value: Scalar },
    /// Overwrite one byte of buffer 0.
    Byte { offset: u16, value: u8 },
    /// Overwrite four bytes of buffer 0, aligned, with a float or an integer.
    Word { offset: u16, value: Word },
    /// Cut buffer 0 short.
    Truncate { length: u16 },
}

/// A value to write into the JSON.
#[derive(Arbitrary, Debug)]
enum Scalar {
    Leaf(Leaf),
    Text(String),
    Bool(bool),
    Null,
    EmptyArray,
    EmptyObject,
    /// Up to 19 copies of a leaf (a matrix, a colour, a list of ids).
    ArrayOf(u8, Leaf),
}

/// A number or a name: glTF's numbers and names, and numbers at the edges of the types the
/// `gltf` crate and kiln read them into.
#[derive(Arbitrary, Debug, Clone, Copy)]
enum Leaf {
    Small(u8),
    Integer(i64),
    Edge(EdgeNumber),
    Float(f32),
    Name(Name),
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum EdgeNumber {
    MinusOne,
    I32Max,
    TwoTo31,
    U32Max,
    TwoTo32,
    TwoTo53,
    U64Max,
    I64Min,
    BeyondF32,
    MinusBeyondF32,
    F32Max,
    F64Max,
    Tiny,
    MinusZero,
    Half,
    Pi,
    Huge,
    ComponentByte,
    ComponentShort,
    ComponentFloat,
}

/// glTF's strings, and others a file may hold where they are expected.
#[derive(Arbitrary, Debug, Clone, Copy)]
enum Name {
    Scalar,
    Vec2,
    Vec3,
    Vec4,
    Mat2,
    Mat3,
    Mat4,
    Png,
    Jpeg,
    Gif,
    Opaque,
    Mask,
    Blend,
    Point,
    Spot,
    Directional,
    Perspective,
    Orthographic,
    Version,
    Version21,
    Bin,
    EmptyDataUri,
    DataUri,
    PngDataUri,
    Parent,
    DevZero,
    Folder,
    Http,
    Percent,
    LightsPunctual,
    EmissiveStrength,
    Transmission,
    Ior,
    Draco,
    Quantization,
    NewLine,
}

impl Name {
    fn text(self) -> &'static str {
        match self {
            Name::Scalar => "SCALAR",
            Name::Vec2 => "VEC2",
            Name::Vec3 => "VEC3",
            Name::Vec4 => "VEC4",
            Name::Mat2 => "MAT2",
            Name::Mat3 => "MAT3",
            Name::Mat4 => "MAT4",
            Name::Png => "image/png",
            Name::Jpeg => "image/jpeg",
            Name::Gif => "image/gif",
            Name::Opaque => "OPAQUE",
            Name::Mask => "MASK",
            Name::Blend => "BLEND",
            Name::Point => "point",
            Name::Spot => "spot",
            Name::Directional => "directional",
            Name::Perspective => "perspective",
            Name::Orthographic => "orthographic",
            Name::Version => "2.0",
            Name::Version21 => "2.1",
            Name::Bin => "cornell-box.bin",
            Name::EmptyDataUri => "data:application/octet-stream;base64,",
            Name::DataUri => "data:application/octet-stream;base64,AACAPwAAgD8AAIA/AAAAAA==",
            Name::PngDataUri => "data:image/png;base64,iVBORw0KGgo=",
            Name::Parent => "../lights-checker.png",
            Name::DevZero => "/dev/zero",
            Name::Folder => ".",
            Name::Http => "http://example.com/a.bin",
            Name::Percent => "%FF%FE.bin",
            Name::LightsPunctual => "KHR_lights_punctual",
            Name::EmissiveStrength => "KHR_materials_emissive_strength",
            Name::Transmission => "KHR_materials_transmission",
            Name::Ior => "KHR_materials_ior",
            Name::Draco => "KHR_draco_mesh_compression",
            Name::Quantization => "KHR_mesh_quantization",
            Name::NewLine => "two\nlines",
        }
    }
}

/// An object key: glTF's, or any text.
#[derive(Arbitrary, Debug)]
enum Key {
    Known(KnownKey),
    Text(String),
}

macro_rules! known_keys {
    ($($variant:ident = $text:literal),* $(,)?) => {
        #[derive(Arbitrary, Debug, Clone, Copy)]
        enum KnownKey { $($variant),* }
        impl KnownKey {
            fn text(self) -> &'static str {
                match self { $(KnownKey::$variant => $text),* }
            }
        }
    };
}

known_keys! {
    Uri = "uri", ByteLength = "byteLength", ByteOffset = "byteOffset",
    ByteStride = "byteStride", Buffer = "buffer", BufferView = "bufferView", Count = "count",
    ComponentType = "componentType", Type = "type", Normalized = "normalized",
    Sparse = "sparse", Indices = "indices", Values = "values", Min = "min", Max = "max",
    Attributes = "attributes", Position = "POSITION", Normal = "NORMAL",
    TexCoord0 = "TEXCOORD_0", TexCoord1 = "TEXCOORD_1", Color0 = "COLOR_0",
    Tangent = "TANGENT", Joints0 = "JOINTS_0", Weights0 = "WEIGHTS_0", Material = "material",
    Mode = "mode", Targets = "targets", Children = "children", Mesh = "mesh",
    Matrix = "matrix", Translation = "translation", Rotation = "rotation", Scale = "scale",
    Camera = "camera", Extensions = "extensions", LightsPunctual = "KHR_lights_punctual",
    Light = "light", Lights = "lights", Spot = "spot", InnerCone = "innerConeAngle",
    OuterCone = "outerConeAngle", Intensity = "intensity", Color = "color", Range = "range",
    ExtensionsRequired = "extensionsRequired", ExtensionsUsed = "extensionsUsed",
    Scene = "scene", Scenes = "scenes", Nodes = "nodes", Images = "images",
    MimeType = "mimeType", Source = "source", Sampler = "sampler", Samplers = "samplers",
    Textures = "textures", Index = "index", TexCoord = "texCoord",
    BaseColorTexture = "baseColorTexture", EmissiveTexture = "emissiveTexture",
    MetallicRoughnessTexture = "metallicRoughnessTexture", NormalTexture = "normalTexture",
    EmissiveFactor = "emissiveFactor", AlphaMode = "alphaMode", AlphaCutoff = "alphaCutoff",
    DoubleSided = "doubleSided", Pbr = "pbrMetallicRoughness",
    MetallicFactor = "metallicFactor", RoughnessFactor = "roughnessFactor",
    BaseColorFactor = "baseColorFactor", EmissiveStrength = "KHR_materials_emissive_strength",
    Strength = "emissiveStrength", Transmission = "KHR_materials_transmission",
    TransmissionFactor = "transmissionFactor", IorExtension = "KHR_materials_ior",
    Ior = "ior", Perspective = "perspective", Orthographic = "orthographic", Yfov = "yfov",
    AspectRatio = "aspectRatio", Znear = "znear", Zfar = "zfar", Asset = "asset",
    Version = "version", MinVersion = "minVersion", Skin = "skin", Skins = "skins",
    Weights = "weights", Name = "name", Extras = "extras", Accessors = "accessors",
    BufferViews = "bufferViews", Buffers = "buffers", Meshes = "meshes",
    Materials = "materials", Cameras = "cameras", Primitives = "primitives",
    Animations = "animations", Target = "target", Magfilter = "magFilter",
    WrapS = "wrapS", InverseBindMatrices = "inverseBindMatrices", Joints = "joints",
}

/// Four bytes for buffer 0: floats that break geometry, integers that break indices.
#[derive(Arbitrary, Debug, Clone, Copy)]
enum Word {
    Nan,
    Infinity,
    MinusInfinity,
    F32Max,
    Tiny,
    Float(f32),
    Integer(u32),
    SmallInteger(u8),
}

impl Word {
    fn bytes(self) -> [u8; 4] {
        match self {
            Word::Nan => f32::NAN.to_le_bytes(),
            Word::Infinity => f32::INFINITY.to_le_bytes(),
            Word::MinusInfinity => f32::NEG_INFINITY.to_le_bytes(),
            Word::F32Max => f32::MAX.to_le_bytes(),
            Word::Tiny => f32::from_bits(1).to_le_bytes(),
            Word::Float(f) => f.to_le_bytes(),
            Word::Integer(i) => i.to_le_bytes(),
            Word::SmallInteger(i) => u32::from(i).to_le_bytes(),
        }
    }
}

impl Scalar {
    fn value(&self) -> Value {
        match self {
            Scalar::Leaf(leaf) => leaf.value(),
            Scalar::Text(t) => Value::from(t.as_str()),
            Scalar::Bool(b) => Value::from(*b),
            Scalar::Null => Value::Null,
            Scalar::EmptyArray => Value::Array(Vec::new()),
            Scalar::EmptyObject => Value::Object(Map::new()),
            Scalar::ArrayOf(n, leaf) => Value::Array(vec![leaf.value(); usize::from(*n % 20)]),
        }
    }
}

impl Leaf {
    fn value(self) -> Value {
        match self {
            Leaf::Small(n) => Value::from(n),
            Leaf::Integer(n) => Value::from(n),
            Leaf::Edge(e) => edge_value(e),
            // JSON has no NaN or infinity: those become null.
            Leaf::Float(f) => Value::from(f64::from(f)),
            Leaf::Name(n) => Value::from(n.text()),
        }
    }
}

fn edge_value(e: EdgeNumber) -> Value {
    match e {
        EdgeNumber::MinusOne => Value::from(-1),
        EdgeNumber::I32Max => Value::from(i32::MAX),
        EdgeNumber::TwoTo31 => Value::from(1_u64 << 31),
        EdgeNumber::U32Max => Value::from(u32::MAX),
        EdgeNumber::TwoTo32 => Value::from(1_u64 << 32),
        EdgeNumber::TwoTo53 => Value::from(1_u64 << 53),
        EdgeNumber::U64Max => Value::from(u64::MAX),
        EdgeNumber::I64Min => Value::from(i64::MIN),
        EdgeNumber::BeyondF32 => Value::from(1e39),
        EdgeNumber::MinusBeyondF32 => Value::from(-1e39),
        EdgeNumber::F32Max => Value::from(f64::from(f32::MAX)),
        EdgeNumber::F64Max => Value::from(f64::MAX),
        EdgeNumber::Tiny => Value::from(1e-45),
        EdgeNumber::MinusZero => Value::from(-0.0),
        EdgeNumber::Half => Value::from(0.5),
        EdgeNumber::Pi => Value::from(std::f64::consts::PI),
        EdgeNumber::Huge => Value::from(1e30),
        EdgeNumber::ComponentByte => Value::from(5120),
        EdgeNumber::ComponentShort => Value::from(5122),
        EdgeNumber::ComponentFloat => Value::from(5126),
    }
}

/// The JSON pointers of every value in `root`, in pre-order (the root first).
fn pointers(root: &Value) -> Vec<String> {
    fn walk(value: &Value, at: &mut String, out: &mut Vec<String>) {
        out.push(at.clone());
        let mut child = |at: &mut String, token: &str, v: &Value| {
            let len = at.len();
            at.push('/');
            at.push_str(&token.replace('~', "~0").replace('/', "~1"));
            walk(v, at, out);
            at.truncate(len);
        };
        match value {
            Value::Array(items) => {
                for (i, v) in items.iter().enumerate() {
                    child(at, &i.to_string(), v);
                }
            }
            Value::Object(map) => {
                for (k, v) in map {
                    child(at, k, v);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk(root, &mut String::new(), &mut out);
    out
}

/// The pointer `at` picks (modulo the number of values).
fn pick(root: &Value, at: u16) -> String {
    let all = pointers(root);
    all[usize::from(at) % all.len()].clone()
}

fn unescape(token: &str) -> String {
    token.replace("~1", "/").replace("~0", "~")
}

impl Edit {
    fn apply(&self, json: &mut Value, bin: &mut Vec<u8>) {
        match self {
            Edit::Set { at, value } => {
                let p = pick(json, *at);
                *json.pointer_mut(&p).expect("a picked pointer") = value.value();
            }
            Edit::Remove { at } => {
                let p = pick(json, *at);
                let Some((parent, token)) = p.rsplit_once('/') else {
                    return;
                };
                match json.pointer_mut(parent).expect("a picked pointer's parent") {
                    Value::Object(map) => {
                        map.remove(&unescape(token));
                    }
                    Value::Array(items) => {
                        items.remove(token.parse::<usize>().expect("an array index"));
                    }
                    _ => unreachable!("a parent is an object or an array"),
                }
            }
            Edit::Copy { from, to } => {
                let copy = json
                    .pointer(&pick(json, *from))
                    .expect("a picked pointer")
                    .clone();
                let p = pick(json, *to);
                *json.pointer_mut(&p).expect("a picked pointer") = copy;
            }
            Edit::Insert { at, key, value } => {
                let p = pick(json, *at);
                match json.pointer_mut(&p).expect("a picked pointer") {
                    Value::Object(map) => {
                        let key = match key {
                            Key::Known(k) => k.text().to_string(),
                            Key::Text(t) => t.clone(),
                        };
                        map.insert(key, value.value());
                    }
                    Value::Array(items) => items.push(value.value()),
                    _ => {}
                }
            }
            Edit::Byte { offset, value } => {
                if !bin.is_empty() {
                    let len = bin.len();
                    bin[usize::from(*offset) % len] = *value;
                }
            }
            Edit::Word { offset, value } => {
                if bin.len() >= 4 {
                    let o = (usize::from(*offset) % (bin.len() / 4)) * 4;
                    bin[o..o + 4].copy_from_slice(&value.bytes());
                }
            }
            Edit::Truncate { length } => {
                let len = bin.len();
                bin.truncate(usize::from(*length) % (len + 1));
            }
        }
    }
}

/// Replaces every string [`BIN_PLACEHOLDER`] in `value` by `uri`.
fn replace_placeholder(value: &mut Value, uri: &str) {
    match value {
        Value::String(s) if s == BIN_PLACEHOLDER => *s = uri.to_string(),
        Value::Array(items) => items.iter_mut().for_each(|v| replace_placeholder(v, uri)),
        Value::Object(map) => map.values_mut().for_each(|v| replace_placeholder(v, uri)),
        _ => {}
    }
}

/// A GLB: header, JSON chunk, BIN chunk, with the given errors in its lengths and types.
fn glb(json: &[u8], bin: &[u8], broken: Option<(i8, i8, i8, u8)>) -> Vec<u8> {
    let (length_delta, json_delta, bin_delta, type_xor) = broken.unwrap_or_default();
    let mut json = json.to_vec();
    json.resize(json.len().next_multiple_of(4), b' ');
    let mut bin = bin.to_vec();
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let off = |n: usize, delta: i8| (n as i64 + i64::from(delta)).max(0) as u32;
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2_u32.to_le_bytes());
    out.extend_from_slice(&off(total, length_delta).to_le_bytes());
    out.extend_from_slice(&off(json.len(), json_delta).to_le_bytes());
    out.extend_from_slice(&(0x4E4F_534A_u32 ^ u32::from(type_xor)).to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&off(bin.len(), bin_delta).to_le_bytes());
    out.extend_from_slice(&(0x004E_4942_u32 ^ u32::from(type_xor >> 4)).to_le_bytes());
    out.extend_from_slice(&bin);
    out
}

impl Mutation {
    /// The file this mutation describes.
    pub fn file(&self) -> Vec<u8> {
        let seeds = seeds();
        let seed = &seeds[usize::from(self.seed) % seeds.len()];
        let mut json = seed.json.clone();
        let mut bin = seed.bin.clone();
        let is_glb = !matches!(self.container, Container::Gltf);
        let buffer = &mut json["buffers"][0];
        if is_glb {
            buffer.as_object_mut().expect("a seed buffer").remove("uri");
        } else {
            buffer["uri"] = Value::from(BIN_PLACEHOLDER);
        }
        for edit in self.edits.iter().take(MAX_EDITS) {
            edit.apply(&mut json, &mut bin);
        }
        match self.container {
            Container::Gltf => {
                let data = base64::engine::general_purpose::STANDARD.encode(&bin);
                replace_placeholder(
                    &mut json,
                    &format!("data:application/octet-stream;base64,{data}"),
                );
                serde_json::to_vec(&json).expect("JSON serialises")
            }
            Container::Glb => glb(&serde_json::to_vec(&json).unwrap(), &bin, None),
            Container::BrokenGlb {
                length_delta,
                json_length_delta,
                bin_length_delta,
                chunk_type_xor,
            } => glb(
                &serde_json::to_vec(&json).unwrap(),
                &bin,
                Some((
                    length_delta,
                    json_length_delta,
                    bin_length_delta,
                    chunk_type_xor,
                )),
            ),
        }
    }
}

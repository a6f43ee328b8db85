//! A small glTF 2.0 document builder: materials, meshes, nodes, cameras and
//! KHR_lights_punctual lights go in; a `.gltf` + `.bin`, a `.glb` or a `.gltf`
//! with an embedded base64 buffer comes out.
//!
//! Every attribute gets its own tightly packed buffer view, aligned to 4 bytes.
//! Indices are `u16` when the primitive has at most 65 535 vertices, else `u32`.
//! JSON numbers are written with the shortest decimal form that reads back as
//! the same `f32`, so `0.725` stays `0.725`.

use std::collections::BTreeSet;
use std::fs;
use std::path::Path;

use glam::{Mat4, Quat, Vec3};
use serde_json::{json, Map, Value};

use crate::mesh::MeshData;

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_SHORT: u32 = 5123;
const UNSIGNED_INT: u32 = 5125;

/// A finite `f32` as a JSON number in its shortest round-tripping decimal form.
///
/// # Panics
/// If `x` is NaN or infinite (JSON has no such numbers).
pub fn num(x: f32) -> Value {
    assert!(x.is_finite(), "JSON cannot hold {x}");
    let shortest: f64 = format!("{x}").parse().expect("f32 display parses as f64");
    Value::from(shortest)
}

fn nums(xs: &[f32]) -> Value {
    Value::Array(xs.iter().copied().map(num).collect())
}

/// A quaternion with components below 1e-7 snapped to zero, so a half turn about
/// Y is written as `[0, 1, 0, 0]` rather than with a `-4.37e-8` tail.
fn clean_quat(q: Quat) -> [f32; 4] {
    let snap = |x: f32| if x.abs() < 1e-7 { 0.0 } else { x };
    let q = q.normalize();
    [snap(q.x), snap(q.y), snap(q.z), snap(q.w)]
}

/// A pbrMetallicRoughness material with the extensions kiln reads.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    /// Linear RGBA albedo (or specular reflectance for metals).
    pub base_color: [f32; 4],
    /// Index into the document's textures, sampled through TEXCOORD_0.
    pub base_color_texture: Option<usize>,
    pub metallic: f32,
    pub roughness: f32,
    /// Emitted radiance divided by `emissive_strength`.
    pub emissive: [f32; 3],
    /// KHR_materials_emissive_strength; written only when not 1.
    pub emissive_strength: f32,
    /// KHR_materials_transmission transmissionFactor; written only when not 0.
    pub transmission: f32,
    /// KHR_materials_ior; written only when set.
    pub ior: Option<f32>,
    pub double_sided: bool,
}

impl Material {
    /// A Lambertian surface of linear albedo `rgb`.
    pub fn diffuse(name: &str, rgb: [f32; 3]) -> Self {
        Material {
            name: name.to_owned(),
            base_color: [rgb[0], rgb[1], rgb[2], 1.0],
            base_color_texture: None,
            metallic: 0.0,
            roughness: 1.0,
            emissive: [0.0; 3],
            emissive_strength: 1.0,
            transmission: 0.0,
            ior: None,
            double_sided: false,
        }
    }

    /// A perfect mirror (metallic 1, roughness 0) of reflectance `rgb`.
    pub fn mirror(name: &str, rgb: [f32; 3]) -> Self {
        Material {
            metallic: 1.0,
            roughness: 0.0,
            ..Material::diffuse(name, rgb)
        }
    }

    /// Smooth clear glass: transmission 1, ior 1.5.
    pub fn glass(name: &str) -> Self {
        Material {
            roughness: 0.0,
            transmission: 1.0,
            ior: Some(1.5),
            ..Material::diffuse(name, [1.0; 3])
        }
    }

    /// A black emitter of radiance `color * strength` (W/(m² sr) per channel).
    pub fn emitter(name: &str, color: [f32; 3], strength: f32, double_sided: bool) -> Self {
        Material {
            emissive: color,
            emissive_strength: strength,
            double_sided,
            ..Material::diffuse(name, [0.0; 3])
        }
    }

    fn to_json(&self, used: &mut BTreeSet<String>) -> Value {
        let mut pbr = Map::new();
        pbr.insert("baseColorFactor".into(), nums(&self.base_color));
        if let Some(texture) = self.base_color_texture {
            pbr.insert(
                "baseColorTexture".into(),
                json!({ "index": texture, "texCoord": 0 }),
            );
        }
        pbr.insert("metallicFactor".into(), num(self.metallic));
        pbr.insert("roughnessFactor".into(), num(self.roughness));
        let mut m = Map::new();
        m.insert("name".into(), json!(self.name));
        m.insert("pbrMetallicRoughness".into(), Value::Object(pbr));
        if self.emissive != [0.0; 3] {
            m.insert("emissiveFactor".into(), nums(&self.emissive));
        }
        m.insert("doubleSided".into(), json!(self.double_sided));
        let mut ext = Map::new();
        if self.emissive != [0.0; 3] && self.emissive_strength != 1.0 {
            ext.insert(
                "KHR_materials_emissive_strength".into(),
                json!({ "emissiveStrength": num(self.emissive_strength) }),
            );
        }
        if self.transmission != 0.0 {
            ext.insert(
                "KHR_materials_transmission".into(),
                json!({ "transmissionFactor": num(self.transmission) }),
            );
        }
        if let Some(ior) = self.ior {
            ext.insert("KHR_materials_ior".into(), json!({ "ior": num(ior) }));
        }
        if !ext.is_empty() {
            used.extend(ext.keys().cloned());
            m.insert("extensions".into(), Value::Object(ext));
        }
        Value::Object(m)
    }
}

/// A KHR_lights_punctual light. Colours are linear RGB multipliers of `intensity`.
#[derive(Clone, Debug)]
pub enum Light {
    /// Radiant intensity `intensity` in W/sr, emitted equally in all directions.
    Point {
        name: String,
        color: [f32; 3],
        intensity: f32,
    },
    /// Radiant intensity `intensity` in W/sr along the node's −Z, falling off
    /// between the inner and outer cone half-angles (radians).
    Spot {
        name: String,
        color: [f32; 3],
        intensity: f32,
        inner_cone_angle: f32,
        outer_cone_angle: f32,
    },
    /// Irradiance `intensity` in W/m² on a surface facing the light; it travels
    /// along the node's −Z.
    Directional {
        name: String,
        color: [f32; 3],
        intensity: f32,
    },
}

impl Light {
    fn to_json(&self) -> Value {
        match self {
            Light::Point {
                name,
                color,
                intensity,
            } => {
                json!({ "name": name, "type": "point", "color": nums(color), "intensity": num(*intensity) })
            }
            Light::Spot {
                name,
                color,
                intensity,
                inner_cone_angle,
                outer_cone_angle,
            } => json!({
                "name": name, "type": "spot", "color": nums(color), "intensity": num(*intensity),
                "spot": { "innerConeAngle": num(*inner_cone_angle), "outerConeAngle": num(*outer_cone_angle) }
            }),
            Light::Directional {
                name,
                color,
                intensity,
            } => {
                json!({ "name": name, "type": "directional", "color": nums(color), "intensity": num(*intensity) })
            }
        }
    }
}

/// A perspective camera; it looks down its node's −Z with +Y up.
#[derive(Clone, Debug)]
pub struct Camera {
    pub name: String,
    /// Vertical field of view in radians.
    pub yfov: f32,
    pub aspect_ratio: f32,
    pub znear: f32,
    pub zfar: Option<f32>,
}

/// A node's local transform.
#[derive(Clone, Debug)]
pub enum Transform {
    Trs {
        translation: Vec3,
        rotation: Quat,
        scale: Vec3,
    },
    Matrix(Mat4),
}

/// A scene-graph node; build it with [`Node::named`] and the `with_*` methods.
#[derive(Clone, Debug)]
pub struct Node {
    pub name: String,
    pub transform: Transform,
    pub mesh: Option<usize>,
    pub camera: Option<usize>,
    pub light: Option<usize>,
    pub children: Vec<usize>,
}

impl Node {
    pub fn named(name: &str) -> Self {
        Node {
            name: name.to_owned(),
            transform: Transform::Trs {
                translation: Vec3::ZERO,
                rotation: Quat::IDENTITY,
                scale: Vec3::ONE,
            },
            mesh: None,
            camera: None,
            light: None,
            children: Vec::new(),
        }
    }

    pub fn with_trs(mut self, translation: Vec3, rotation: Quat, scale: Vec3) -> Self {
        self.transform = Transform::Trs {
            translation,
            rotation,
            scale,
        };
        self
    }

    pub fn at(self, translation: Vec3) -> Self {
        self.with_trs(translation, Quat::IDENTITY, Vec3::ONE)
    }

    pub fn with_matrix(mut self, m: Mat4) -> Self {
        self.transform = Transform::Matrix(m);
        self
    }

    pub fn with_mesh(mut self, mesh: usize) -> Self {
        self.mesh = Some(mesh);
        self
    }

    pub fn with_camera(mut self, camera: usize) -> Self {
        self.camera = Some(camera);
        self
    }

    pub fn with_light(mut self, light: usize) -> Self {
        self.light = Some(light);
        self
    }

    pub fn with_children(mut self, children: Vec<usize>) -> Self {
        self.children = children;
        self
    }
}

/// How a primitive's vertices are assembled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// glTF mode 4: `indices` are triangles.
    Triangles,
    /// glTF mode 1: `indices` are line segments.
    Lines,
}

/// One primitive of a mesh.
#[derive(Clone, Debug)]
pub struct Primitive {
    pub data: MeshData,
    pub material: Option<usize>,
    pub mode: Mode,
    /// When false the vertices are expanded in index order and no indices are written.
    pub indexed: bool,
}

impl Primitive {
    pub fn triangles(data: MeshData, material: usize) -> Self {
        Primitive {
            data,
            material: Some(material),
            mode: Mode::Triangles,
            indexed: true,
        }
    }
}

/// Where the JSON says the single buffer lives.
pub enum BufferSource<'a> {
    /// An external file, relative to the `.gltf`.
    Uri(&'a str),
    /// The GLB binary chunk.
    Glb,
    /// A base64 `data:` URI holding the bytes.
    DataUri,
}

/// The document under construction.
#[derive(Default)]
pub struct Document {
    bin: Vec<u8>,
    buffer_views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    /// Triangles in each mesh (mode TRIANGLES primitives only).
    mesh_triangles: Vec<usize>,
    materials: Vec<Value>,
    nodes: Vec<Value>,
    node_meshes: Vec<Option<usize>>,
    node_children: Vec<Vec<usize>>,
    cameras: Vec<Value>,
    lights: Vec<Value>,
    images: Vec<Value>,
    textures: Vec<Value>,
    scene_nodes: Vec<usize>,
    extensions_used: BTreeSet<String>,
    /// Written verbatim to `extensionsRequired` (and added to `extensionsUsed`).
    pub extensions_required: Vec<String>,
}

impl Document {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn add_material(&mut self, material: Material) -> usize {
        let value = material.to_json(&mut self.extensions_used);
        self.materials.push(value);
        self.materials.len() - 1
    }

    /// Adds an sRGB PNG image stored beside the `.gltf` at `uri`, and a
    /// repeating, trilinear texture that samples it. Returns the texture index.
    pub fn add_png_texture(&mut self, name: &str, uri: &str) -> usize {
        self.images
            .push(json!({ "name": name, "uri": uri, "mimeType": "image/png" }));
        self.textures
            .push(json!({ "name": name, "source": self.images.len() - 1, "sampler": 0 }));
        self.textures.len() - 1
    }

    pub fn add_camera(&mut self, camera: Camera) -> usize {
        let mut perspective = Map::new();
        perspective.insert("yfov".into(), num(camera.yfov));
        perspective.insert("aspectRatio".into(), num(camera.aspect_ratio));
        perspective.insert("znear".into(), num(camera.znear));
        if let Some(zfar) = camera.zfar {
            perspective.insert("zfar".into(), num(zfar));
        }
        self.cameras.push(json!({
            "name": camera.name, "type": "perspective", "perspective": Value::Object(perspective)
        }));
        self.cameras.len() - 1
    }

    pub fn add_light(&mut self, light: Light) -> usize {
        self.extensions_used.insert("KHR_lights_punctual".into());
        self.lights.push(light.to_json());
        self.lights.len() - 1
    }

    /// Appends `bytes` as a new buffer view, 4-byte aligned.
    fn add_view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut view = Map::new();
        view.insert("buffer".into(), json!(0));
        view.insert("byteOffset".into(), json!(self.bin.len()));
        view.insert("byteLength".into(), json!(bytes.len()));
        if let Some(target) = target {
            view.insert("target".into(), json!(target));
        }
        self.bin.extend_from_slice(bytes);
        self.buffer_views.push(Value::Object(view));
        self.buffer_views.len() - 1
    }

    fn add_accessor(&mut self, accessor: Value) -> usize {
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    fn add_vec_attribute(&mut self, components: &[f32], kind: &str, bounds: bool) -> usize {
        let width = if kind == "VEC3" { 3 } else { 2 };
        let bytes: Vec<u8> = components.iter().flat_map(|x| x.to_le_bytes()).collect();
        let view = self.add_view(&bytes, Some(ARRAY_BUFFER));
        let mut accessor = Map::new();
        accessor.insert("bufferView".into(), json!(view));
        accessor.insert("componentType".into(), json!(FLOAT));
        accessor.insert("count".into(), json!(components.len() / width));
        accessor.insert("type".into(), json!(kind));
        if bounds {
            // min/max over the finite values only: JSON has no NaN or Inf, and
            // a file with bad positions must still parse.
            let mut min = vec![f32::INFINITY; width];
            let mut max = vec![f32::NEG_INFINITY; width];
            for vertex in components.chunks(width) {
                for (axis, &x) in vertex.iter().enumerate() {
                    if x.is_finite() {
                        min[axis] = min[axis].min(x);
                        max[axis] = max[axis].max(x);
                    }
                }
            }
            accessor.insert("min".into(), nums(&min));
            accessor.insert("max".into(), nums(&max));
        }
        self.add_accessor(Value::Object(accessor))
    }

    fn add_primitive(&mut self, primitive: &Primitive) -> Value {
        let data = if primitive.indexed {
            primitive.data.clone()
        } else {
            primitive.data.unindexed()
        };
        let positions: Vec<f32> = data.positions.iter().flat_map(|p| p.to_array()).collect();
        let normals: Vec<f32> = data.normals.iter().flat_map(|n| n.to_array()).collect();
        let uvs: Vec<f32> = data.uvs.iter().flat_map(|t| t.to_array()).collect();
        let position = self.add_vec_attribute(&positions, "VEC3", true);
        let normal = self.add_vec_attribute(&normals, "VEC3", false);
        let texcoord = self.add_vec_attribute(&uvs, "VEC2", false);
        let mut value = Map::new();
        value.insert(
            "attributes".into(),
            json!({ "POSITION": position, "NORMAL": normal, "TEXCOORD_0": texcoord }),
        );
        if primitive.indexed {
            let small = data.positions.len() <= u16::MAX as usize;
            let (bytes, component): (Vec<u8>, u32) = if small {
                let bytes = data
                    .indices
                    .iter()
                    .flat_map(|&i| u16::try_from(i).unwrap_or(u16::MAX).to_le_bytes())
                    .collect();
                (bytes, UNSIGNED_SHORT)
            } else {
                let bytes = data.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
                (bytes, UNSIGNED_INT)
            };
            let view = self.add_view(&bytes, Some(ELEMENT_ARRAY_BUFFER));
            let indices = self.add_accessor(json!({
                "bufferView": view, "componentType": component,
                "count": data.indices.len(), "type": "SCALAR"
            }));
            value.insert("indices".into(), json!(indices));
        }
        if let Some(material) = primitive.material {
            value.insert("material".into(), json!(material));
        }
        value.insert(
            "mode".into(),
            json!(match primitive.mode {
                Mode::Triangles => 4,
                Mode::Lines => 1,
            }),
        );
        Value::Object(value)
    }

    /// Adds a mesh of several primitives. Returns the mesh index.
    ///
    /// # Panics
    /// If a triangle primitive's winding disagrees with its vertex normals.
    pub fn add_mesh(&mut self, name: &str, primitives: &[Primitive]) -> usize {
        let mut values = Vec::new();
        let mut triangles = 0;
        for primitive in primitives {
            if primitive.mode == Mode::Triangles {
                primitive.data.check_winding(name);
                triangles += primitive.data.triangle_count();
            }
            values.push(self.add_primitive(primitive));
        }
        self.meshes
            .push(json!({ "name": name, "primitives": values }));
        self.mesh_triangles.push(triangles);
        self.meshes.len() - 1
    }

    /// Adds a mesh of one triangle primitive.
    pub fn add_simple_mesh(&mut self, name: &str, data: MeshData, material: usize) -> usize {
        self.add_mesh(name, &[Primitive::triangles(data, material)])
    }

    pub fn add_node(&mut self, node: Node) -> usize {
        let mut value = Map::new();
        value.insert("name".into(), json!(node.name));
        match &node.transform {
            Transform::Trs {
                translation,
                rotation,
                scale,
            } => {
                if *translation != Vec3::ZERO {
                    value.insert("translation".into(), nums(&translation.to_array()));
                }
                if *rotation != Quat::IDENTITY {
                    value.insert("rotation".into(), nums(&clean_quat(*rotation)));
                }
                if *scale != Vec3::ONE {
                    value.insert("scale".into(), nums(&scale.to_array()));
                }
            }
            Transform::Matrix(m) => {
                value.insert("matrix".into(), nums(&m.to_cols_array()));
            }
        }
        if let Some(mesh) = node.mesh {
            value.insert("mesh".into(), json!(mesh));
        }
        if let Some(camera) = node.camera {
            value.insert("camera".into(), json!(camera));
        }
        if let Some(light) = node.light {
            value.insert(
                "extensions".into(),
                json!({ "KHR_lights_punctual": { "light": light } }),
            );
        }
        if !node.children.is_empty() {
            value.insert("children".into(), json!(node.children));
        }
        self.nodes.push(Value::Object(value));
        self.node_meshes.push(node.mesh);
        self.node_children.push(node.children);
        self.nodes.len() - 1
    }

    /// Adds a node and lists it as a root of the scene.
    pub fn add_root(&mut self, node: Node) -> usize {
        let index = self.add_node(node);
        self.scene_nodes.push(index);
        index
    }

    /// Triangles drawn once every node's mesh is instanced (mode TRIANGLES only).
    pub fn expanded_triangle_count(&self) -> usize {
        let mut total = 0;
        let mut stack = self.scene_nodes.clone();
        while let Some(node) = stack.pop() {
            if let Some(mesh) = self.node_meshes[node] {
                total += self.mesh_triangles[mesh];
            }
            stack.extend(&self.node_children[node]);
        }
        total
    }

    /// Triangles stored in the meshes, each counted once.
    pub fn stored_triangle_count(&self) -> usize {
        self.mesh_triangles.iter().sum()
    }

    pub fn bin(&self) -> &[u8] {
        &self.bin
    }

    /// The glTF JSON, with the single buffer at `source`.
    pub fn to_json(&self, scene_name: &str, source: BufferSource) -> Value {
        let mut buffer = Map::new();
        buffer.insert("byteLength".into(), json!(self.bin.len()));
        match source {
            BufferSource::Uri(uri) => {
                buffer.insert("uri".into(), json!(uri));
            }
            BufferSource::Glb => {}
            BufferSource::DataUri => {
                let uri = format!(
                    "data:application/octet-stream;base64,{}",
                    base64::encode(&self.bin)
                );
                buffer.insert("uri".into(), json!(uri));
            }
        }
        let mut root = Map::new();
        root.insert(
            "asset".into(),
            json!({ "version": "2.0", "generator": "kiln make_scenes" }),
        );
        root.insert("scene".into(), json!(0));
        root.insert(
            "scenes".into(),
            json!([{ "name": scene_name, "nodes": self.scene_nodes }]),
        );
        let mut arrays = vec![
            ("nodes", &self.nodes),
            ("meshes", &self.meshes),
            ("materials", &self.materials),
            ("cameras", &self.cameras),
            ("accessors", &self.accessors),
            ("bufferViews", &self.buffer_views),
            ("images", &self.images),
            ("textures", &self.textures),
        ];
        arrays.retain(|(_, values)| !values.is_empty());
        for (key, values) in arrays {
            root.insert(key.into(), Value::Array(values.clone()));
        }
        if !self.textures.is_empty() {
            root.insert(
                "samplers".into(),
                json!([{ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }]),
            );
        }
        if !self.bin.is_empty() {
            root.insert("buffers".into(), json!([Value::Object(buffer)]));
        }
        if !self.lights.is_empty() {
            root.insert(
                "extensions".into(),
                json!({ "KHR_lights_punctual": { "lights": self.lights } }),
            );
        }
        let mut used = self.extensions_used.clone();
        used.extend(self.extensions_required.iter().cloned());
        if !used.is_empty() {
            root.insert("extensionsUsed".into(), json!(used));
        }
        if !self.extensions_required.is_empty() {
            root.insert("extensionsRequired".into(), json!(self.extensions_required));
        }
        Value::Object(root)
    }

    /// Writes `dir/stem.gltf` and its buffer `dir/stem.bin`.
    pub fn write_gltf(&self, dir: &Path, stem: &str) -> std::io::Result<()> {
        let bin_name = format!("{stem}.bin");
        let json = self.to_json(stem, BufferSource::Uri(&bin_name));
        write_json(&dir.join(format!("{stem}.gltf")), &json)?;
        fs::write(dir.join(bin_name), &self.bin)
    }

    /// Writes one self-contained `.gltf` whose buffer is a base64 data URI.
    pub fn write_gltf_embedded(&self, dir: &Path, stem: &str) -> std::io::Result<()> {
        let json = self.to_json(stem, BufferSource::DataUri);
        write_json(&dir.join(format!("{stem}.gltf")), &json)
    }

    /// Writes a binary glTF `dir/stem.glb`.
    pub fn write_glb(&self, dir: &Path, stem: &str) -> std::io::Result<()> {
        let mut json =
            serde_json::to_vec(&self.to_json(stem, BufferSource::Glb)).expect("JSON serialises");
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut glb = Vec::with_capacity(total);
        glb.extend_from_slice(b"glTF");
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&(total as u32).to_le_bytes());
        glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
        glb.extend_from_slice(b"JSON");
        glb.extend_from_slice(&json);
        glb.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        glb.extend_from_slice(b"BIN\0");
        glb.extend_from_slice(&bin);
        fs::write(dir.join(format!("{stem}.glb")), glb)
    }
}

/// Pretty-prints `json` to `path` with a trailing newline.
pub fn write_json(path: &Path, json: &Value) -> std::io::Result<()> {
    let mut text = serde_json::to_string_pretty(json).expect("JSON serialises");
    text.push('\n');
    fs::write(path, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_keep_their_short_form() {
        assert_eq!(num(0.725).to_string(), "0.725");
        assert_eq!(num(17.0).to_string(), "17.0");
    }
}

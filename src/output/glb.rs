//! The light-mapped glTF: the source asset rewritten as one self-contained .glb whose
//! light-mapped primitives carry TEXCOORD_1 and whose materials point at the baked light map
//! through `MOZ_lightmap`.
//!
//! The rewrite works on the source's JSON as a `serde_json::Value`, so everything it does not
//! touch (cameras, lights, scenes, skins, animations, unknown extensions and extras) passes
//! through as written. What changes:
//! - **meshes**: every node with light-mapped primitives gets a mesh of its own (a mesh drawn by
//!   several nodes is duplicated, since each instance has its own atlas region); its listed
//!   primitives are rebuilt, its others copied. Source meshes that no other node draws are
//!   dropped; the rest keep their order, followed by the per-node meshes.
//! - **rebuilt primitives**: every source attribute (and morph target) is re-gathered through
//!   `xref`, keeping its component type; TEXCOORD_1 is the light-map UV set (replacing any
//!   source TEXCOORD_1); a primitive without TEXCOORD_0 gets TEXCOORD_0 pointing at the same
//!   accessor, since the Khronos validator rejects TEXCOORD_1 without TEXCOORD_0; indices are
//!   u16 when fewer than 65 536 vertices, else u32; the mode is triangles. POSITION accessors
//!   get exact min/max.
//! - **materials**: a material drawn by light-mapped primitives gets `MOZ_lightmap`; if plain
//!   primitives draw it too, the light-mapped ones get a copy. Light-mapped primitives without a
//!   material get a new default material.
//! - **buffers**: one buffer, the GLB binary chunk, holding the source buffer views still used,
//!   the source images that were external files or data URIs, the new geometry and the light
//!   map. Accessors and buffer views only the replaced primitives used are dropped.
//!
//! ## Light-map encoding
//! An 8-bit PNG cannot hold HDR irradiance, so the light map is stored scaled and sRGB-encoded:
//! with k the 99.9th percentile of max(R, G, B) over the covered texels (alpha > 0),
//! PNG value = sRGB_OETF(clamp(E / k, 0, 1)) per channel, gutters included (they matter to
//! bilinear filtering), no alpha. `MOZ_lightmap.intensity` = k, so a loader that decodes the
//! texture as sRGB (three.js: `colorSpace = SRGBColorSpace`) and multiplies by the intensity
//! gets E in W/m² back, which is three.js's `lightMap` convention (outgoing radiance =
//! albedo · E / π). The 0.1 % brightest texels clip. The texture's `extras.kiln` repeats the
//! encoding: `{"transfer": "sRGB", "irradianceScale": k}`. Its sampler is bilinear without
//! mipmaps (mip levels would mix neighbouring charts) and clamps to the edge.
//!
//! Not supported: Draco- or meshopt-compressed sources (refused: decompress first); extensions
//! that reference accessors or buffer views, other than EXT_mesh_gpu_instancing; and references
//! to mesh or material indices inside extensions (KHR_materials_variants mappings,
//! KHR_animation_pointer paths), which keep their source indices.

use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::path::Path;

use image::ExtendedColorType;
use serde_json::{json, Map, Value};

use super::accessor::{primitive_accessors, read_dense, FLOAT, UNSIGNED_INT, UNSIGNED_SHORT};
use super::png::{encode_png, quantise_u8, srgb_oetf, write_file};
use super::source::{array, index, SourceGltf};
use super::{OutputError, RgbaImage};

/// How one drawn primitive (a node's mesh primitive) gets its light-map UVs. Atlas unwrapping
/// duplicates vertices on chart seams, so the primitive is rebuilt over new vertices.
#[derive(Clone, Debug, PartialEq)]
pub struct LightmappedPrimitive {
    /// Index of the node in the source asset; it must draw `mesh`.
    pub node: usize,
    /// Index of the node's mesh in the source asset.
    pub mesh: usize,
    /// Index of the primitive in the mesh.
    pub primitive: usize,
    /// For each new vertex, the index of the source vertex (in the primitive's own attribute
    /// accessors) it copies.
    pub xref: Vec<u32>,
    /// Light-map UV (TEXCOORD_1) per new vertex, in [0, 1], v = 0 at the image's top row.
    pub uv1: Vec<[f32; 2]>,
    /// Triangle list into the new vertices (same winding as the source primitive's).
    pub indices: Vec<u32>,
}

/// What [`write_lightmapped_glb`] wrote.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightmappedGlb {
    /// Irradiance in W/m² that a light-map PNG value of 1 (after sRGB decoding) stands for:
    /// the `MOZ_lightmap` intensity.
    pub lightmap_intensity: f32,
    /// Size of the .glb in bytes.
    pub byte_length: usize,
}

/// The extension that attaches the light map to a material.
const MOZ_LIGHTMAP: &str = "MOZ_lightmap";
/// Extensions whose data this rewrite cannot carry over.
const UNSUPPORTED_EXTENSIONS: [&str; 2] = ["KHR_draco_mesh_compression", "EXT_meshopt_compression"];
/// Fraction of covered texels whose brightest channel the PNG encodes without clipping.
const LIGHTMAP_PERCENTILE: f64 = 0.999;
/// `bufferView.target` codes.
const ARRAY_BUFFER: u64 = 34962;
const ELEMENT_ARRAY_BUFFER: u64 = 34963;
/// Sampler codes: LINEAR filtering, CLAMP_TO_EDGE wrapping.
const LINEAR: u64 = 9729;
const CLAMP_TO_EDGE: u64 = 33071;
/// The light-map UV set.
const LIGHTMAP_TEXCOORD: &str = "TEXCOORD_1";

/// Writes `source` (.gltf with external or data-URI buffers, or .glb) as a self-contained .glb
/// at `out` in which `primitives` are light-mapped with `lightmap` (see the module doc for what
/// changes and for the PNG encoding).
///
/// Fails with a typed error naming the input when the source cannot be read or is invalid, or
/// when an entry of `primitives` does not fit the source (wrong node, mesh or primitive,
/// `xref` / `uv1` length mismatch, out-of-range indices, the same primitive listed twice).
pub fn write_lightmapped_glb(
    source: &Path,
    primitives: &[LightmappedPrimitive],
    lightmap: &RgbaImage,
    out: &Path,
) -> Result<LightmappedGlb, OutputError> {
    lightmap.check_size()?;
    let source = SourceGltf::load(source)?;
    for name in UNSUPPORTED_EXTENSIONS {
        if array(&source.json, "extensionsUsed")
            .iter()
            .any(|e| e.as_str() == Some(name))
        {
            return Err(source.invalid(format!(
                "{name} is not supported: decompress the asset first"
            )));
        }
    }
    let plan = Plan::new(&source, primitives)?;
    let mut rewrite = Rewrite::new(&source, &plan);
    rewrite.copy_source_data()?;
    rewrite.write_meshes()?;
    let lightmap_intensity = rewrite.write_lightmap(lightmap, out)?;
    rewrite.write_materials();
    rewrite.remap_references();
    let glb = rewrite.into_glb()?;
    write_file(out, &glb)?;
    Ok(LightmappedGlb {
        lightmap_intensity,
        byte_length: glb.len(),
    })
}

/// What goes where, decided from the source and the primitive list before anything is written.
struct Plan<'a> {
    /// Light-mapped nodes → (primitive index → its entry).
    by_node: BTreeMap<usize, BTreeMap<usize, &'a LightmappedPrimitive>>,
    /// Source mesh index → output mesh index, for the source meshes kept as they are.
    kept_meshes: BTreeMap<usize, usize>,
    /// Light-mapped node → its own output mesh index.
    node_meshes: BTreeMap<usize, usize>,
    /// Source materials (None: the default material) drawn by plain primitives.
    plain_materials: HashSet<Option<usize>>,
    /// Source materials (None: the default material) drawn by light-mapped primitives.
    lightmapped_materials: BTreeSet<Option<usize>>,
    /// Source accessors the output still references.
    live_accessors: HashSet<usize>,
}

impl<'a> Plan<'a> {
    fn new(
        source: &SourceGltf,
        primitives: &'a [LightmappedPrimitive],
    ) -> Result<Self, OutputError> {
        let nodes = source.array("nodes");
        let meshes = source.array("meshes");
        let mut by_node: BTreeMap<usize, BTreeMap<usize, &LightmappedPrimitive>> = BTreeMap::new();
        for entry in primitives {
            let bad = |what: String| OutputError::InvalidPrimitive {
                path: source.path.clone(),
                node: entry.node,
                mesh: entry.mesh,
                primitive: entry.primitive,
                what,
            };
            let node = nodes
                .get(entry.node)
                .ok_or_else(|| bad("no such node".into()))?;
            if index(node, "mesh") != Some(entry.mesh) {
                return Err(bad(format!(
                    "the node draws mesh {:?}",
                    index(node, "mesh")
                )));
            }
            let primitive = meshes
                .get(entry.mesh)
                .map(|m| array(m, "primitives"))
                .and_then(|p| p.get(entry.primitive))
                .ok_or_else(|| bad("no such primitive".into()))?;
            check_entry(source, primitive, entry).map_err(bad)?;
            if by_node
                .entry(entry.node)
                .or_default()
                .insert(entry.primitive, entry)
                .is_some()
            {
                return Err(bad("listed twice".into()));
            }
        }

        let mut drawn_by_plain_node = vec![false; meshes.len()];
        let mut drawn = vec![false; meshes.len()];
        for (n, node) in nodes.iter().enumerate() {
            if let Some(m) = index(node, "mesh").filter(|&m| m < meshes.len()) {
                drawn[m] = true;
                drawn_by_plain_node[m] |= !by_node.contains_key(&n);
            }
        }
        let kept_meshes: BTreeMap<usize, usize> = (0..meshes.len())
            .filter(|&m| drawn_by_plain_node[m] || !drawn[m])
            .enumerate()
            .map(|(out, m)| (m, out))
            .collect();
        let node_meshes = by_node
            .keys()
            .enumerate()
            .map(|(k, &n)| (n, kept_meshes.len() + k))
            .collect();

        // Plain primitives: those of kept meshes and the unlisted ones of light-mapped nodes.
        let mut plain_materials = HashSet::new();
        let mut lightmapped_materials = BTreeSet::new();
        let mut live_accessors = HashSet::new();
        let mut plain = |primitive: &Value| {
            plain_materials.insert(index(primitive, "material"));
            live_accessors.extend(primitive_accessors(primitive));
        };
        for &m in kept_meshes.keys() {
            array(&meshes[m], "primitives").iter().for_each(&mut plain);
        }
        for (&n, listed) in &by_node {
            let mesh = &meshes[index(&nodes[n], "mesh").expect("checked above")];
            for (p, primitive) in array(mesh, "primitives").iter().enumerate() {
                if listed.contains_key(&p) {
                    lightmapped_materials.insert(index(primitive, "material"));
                } else {
                    plain(primitive);
                }
            }
        }
        for skin in source.array("skins") {
            live_accessors.extend(index(skin, "inverseBindMatrices"));
        }
        for sampler in source
            .array("animations")
            .iter()
            .flat_map(|a| array(a, "samplers"))
        {
            live_accessors.extend(index(sampler, "input"));
            live_accessors.extend(index(sampler, "output"));
        }
        for node in nodes {
            live_accessors.extend(
                instancing_accessors(node)
                    .into_iter()
                    .filter_map(|v| v.as_u64().map(|a| a as usize)),
            );
        }
        // Accessors no source primitive uses are kept: something unknown may reference them.
        let primitive_accessors_used: HashSet<usize> = meshes
            .iter()
            .flat_map(|m| array(m, "primitives"))
            .flat_map(primitive_accessors)
            .collect();
        live_accessors.extend(
            (0..source.array("accessors").len()).filter(|a| !primitive_accessors_used.contains(a)),
        );

        Ok(Self {
            by_node,
            kept_meshes,
            node_meshes,
            plain_materials,
            lightmapped_materials,
            live_accessors,
        })
    }
}

/// The accessor indices of a node's EXT_mesh_gpu_instancing attributes.
fn instancing_accessors(node: &Value) -> Vec<&Value> {
    node.pointer("/extensions/EXT_mesh_gpu_instancing/attributes")
        .and_then(Value::as_object)
        .map(|attributes| attributes.values().collect())
        .unwrap_or_default()
}

/// Checks one entry against its source primitive.
fn check_entry(
    source: &SourceGltf,
    primitive: &Value,
    entry: &LightmappedPrimitive,
) -> Result<(), String> {
    for name in UNSUPPORTED_EXTENSIONS {
        if primitive.pointer(&format!("/extensions/{name}")).is_some() {
            return Err(format!("{name} is not supported"));
        }
    }
    if entry.xref.len() != entry.uv1.len() {
        return Err(format!(
            "{} xref entries but {} uv1 entries",
            entry.xref.len(),
            entry.uv1.len()
        ));
    }
    if !entry.indices.len().is_multiple_of(3) {
        return Err(format!(
            "{} indices is not a triangle list",
            entry.indices.len()
        ));
    }
    if let Some(&i) = entry
        .indices
        .iter()
        .find(|&&i| i as usize >= entry.xref.len())
    {
        return Err(format!(
            "index {i} out of range for {} new vertices",
            entry.xref.len()
        ));
    }
    if entry.uv1.iter().flatten().any(|c| !c.is_finite()) {
        return Err("uv1 is not finite".into());
    }
    let accessors = source.array("accessors");
    let attributes = primitive.get("attributes").and_then(Value::as_object);
    let position = attributes
        .and_then(|a| a.get("POSITION"))
        .and_then(Value::as_u64)
        .ok_or("the source primitive has no POSITION")?;
    let vertex_count = accessors
        .get(position as usize)
        .and_then(|a| index(a, "count"))
        .unwrap_or(0);
    if let Some(&x) = entry.xref.iter().find(|&&x| x as usize >= vertex_count) {
        return Err(format!(
            "xref {x} out of range for {vertex_count} source vertices"
        ));
    }
    Ok(())
}

/// A vertex attribute to append: its elements and its accessor's fields.
struct NewAttribute {
    /// `count` elements, `stride` bytes apart.
    bytes: Vec<u8>,
    /// byteStride, when the elements are padded (it must then be given).
    stride: Option<usize>,
    /// The glTF `componentType` code.
    component_type: u64,
    /// The accessor `type` ("VEC3", …).
    type_name: String,
    /// Number of elements.
    count: usize,
    /// The accessor's `normalized`.
    normalized: bool,
    /// Component-wise (min, max), for POSITION.
    bounds: Option<(Vec<f64>, Vec<f64>)>,
}

/// The output being assembled: the source JSON, edited in place, and the new binary chunk.
struct Rewrite<'a> {
    source: &'a SourceGltf,
    plan: &'a Plan<'a>,
    /// The output JSON (starts as a copy of the source's).
    json: Value,
    /// The GLB binary chunk.
    bin: Vec<u8>,
    /// Output buffer views.
    views: Vec<Value>,
    /// Output accessors.
    accessors: Vec<Value>,
    /// Source accessor → output accessor, for those kept.
    accessor_map: Vec<Option<usize>>,
    /// Source buffer view → output buffer view, for those kept.
    view_map: Vec<Option<usize>>,
    /// The light map's texture index, once written.
    lightmap_texture: Option<usize>,
    /// `MOZ_lightmap.intensity`.
    lightmap_intensity: f32,
}

impl<'a> Rewrite<'a> {
    fn new(source: &'a SourceGltf, plan: &'a Plan<'a>) -> Self {
        Self {
            source,
            plan,
            json: source.json.clone(),
            bin: Vec::new(),
            views: Vec::new(),
            accessors: Vec::new(),
            accessor_map: vec![None; source.array("accessors").len()],
            view_map: vec![None; source.array("bufferViews").len()],
            lightmap_texture: None,
            lightmap_intensity: 1.0,
        }
    }

    /// Appends `data` to the binary chunk at an offset ≡ `phase` (mod 4) and returns its offset.
    fn append(&mut self, data: &[u8], phase: usize) -> usize {
        while self.bin.len() % 4 != phase % 4 {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(data);
        offset
    }

    /// Appends `data` as a new buffer view (with `extra` fields such as byteStride and target)
    /// and returns its index.
    fn push_view(&mut self, data: &[u8], extra: Map<String, Value>) -> usize {
        let offset = self.append(data, 0);
        let mut view = json!({ "buffer": 0, "byteOffset": offset, "byteLength": data.len() });
        view.as_object_mut().expect("object").extend(extra);
        self.views.push(view);
        self.views.len() - 1
    }

    /// Copies the source buffer views and accessors the output still uses, and embeds every
    /// source image that was a file or a data URI.
    fn copy_source_data(&mut self) -> Result<(), OutputError> {
        let source_accessors = self.source.array("accessors");
        let kept_accessors: Vec<usize> = (0..source_accessors.len())
            .filter(|a| self.plan.live_accessors.contains(a))
            .collect();
        let accessor_views = |accessor: &Value| -> Vec<usize> {
            let sparse = accessor.get("sparse");
            [
                index(accessor, "bufferView"),
                sparse
                    .and_then(|s| s.get("indices"))
                    .and_then(|i| index(i, "bufferView")),
                sparse
                    .and_then(|s| s.get("values"))
                    .and_then(|v| index(v, "bufferView")),
            ]
            .into_iter()
            .flatten()
            .collect()
        };
        let images = self.source.array("images");
        let image_views = images.iter().filter_map(|i| index(i, "bufferView"));
        let live_views: HashSet<usize> = kept_accessors
            .iter()
            .flat_map(|&a| accessor_views(&source_accessors[a]))
            .chain(image_views.clone())
            .collect();
        let referenced_views: HashSet<usize> = source_accessors
            .iter()
            .flat_map(accessor_views)
            .chain(image_views)
            .collect();

        for (v, view) in self.source.array("bufferViews").iter().enumerate() {
            if !live_views.contains(&v) && referenced_views.contains(&v) {
                continue;
            }
            let buffer = index(view, "buffer").unwrap_or(0);
            let offset = index(view, "byteOffset").unwrap_or(0);
            let length = index(view, "byteLength").unwrap_or(0);
            let data = self
                .source
                .buffers
                .get(buffer)
                .and_then(|b| b.get(offset..offset + length))
                .ok_or_else(|| {
                    self.source
                        .invalid(format!("buffer view {v} lies outside buffer {buffer}"))
                })?;
            let new_offset = self.append(data, offset);
            let mut view = view.clone();
            view["buffer"] = json!(0);
            view["byteOffset"] = json!(new_offset);
            self.view_map[v] = Some(self.views.len());
            self.views.push(view);
        }

        for &a in &kept_accessors {
            let mut accessor = source_accessors[a].clone();
            remap_index(&mut accessor, "bufferView", &self.view_map);
            if let Some(sparse) = accessor.get_mut("sparse") {
                for part in ["indices", "values"] {
                    if let Some(p) = sparse.get_mut(part) {
                        remap_index(p, "bufferView", &self.view_map);
                    }
                }
            }
            self.accessor_map[a] = Some(self.accessors.len());
            self.accessors.push(accessor);
        }

        let mut images = images.to_vec();
        for (i, image) in images.iter_mut().enumerate() {
            if let Some(uri) = image.get("uri").and_then(Value::as_str) {
                let (bytes, uri_mime) = self.source.fetch_uri(uri)?;
                let mime = image
                    .get("mimeType")
                    .and_then(Value::as_str)
                    .map(str::to_owned)
                    .or(uri_mime)
                    .or_else(|| sniff_mime(&bytes).map(str::to_owned))
                    .ok_or_else(|| {
                        self.source
                            .invalid(format!("image {i}: unknown image format"))
                    })?;
                let view = self.push_view(&bytes, Map::new());
                let object = image.as_object_mut().expect("images are objects");
                object.remove("uri");
                object.insert("bufferView".into(), json!(view));
                object.insert("mimeType".into(), json!(mime));
            } else {
                remap_index(image, "bufferView", &self.view_map);
            }
        }
        if !images.is_empty() {
            self.json["images"] = Value::Array(images);
        }
        Ok(())
    }

    /// Builds the output meshes: kept source meshes, then one per light-mapped node.
    fn write_meshes(&mut self) -> Result<(), OutputError> {
        let source_meshes = self.source.array("meshes");
        let nodes = self.source.array("nodes");
        let mut meshes: Vec<Value> = self
            .plan
            .kept_meshes
            .keys()
            .map(|&m| source_meshes[m].clone())
            .collect();
        for primitive in meshes.iter_mut().flat_map(primitives_mut) {
            remap_primitive(primitive, &self.accessor_map);
        }
        for (&n, listed) in &self.plan.by_node {
            let mut mesh =
                source_meshes[index(&nodes[n], "mesh").expect("checked in Plan")].clone();
            for (p, primitive) in primitives_mut(&mut mesh).enumerate() {
                match listed.get(&p) {
                    Some(entry) => *primitive = self.lightmapped_primitive(primitive, entry)?,
                    None => remap_primitive(primitive, &self.accessor_map),
                }
            }
            meshes.push(mesh);
        }
        self.json["meshes"] = Value::Array(meshes);
        Ok(())
    }

    /// Rebuilds one source primitive over the entry's new vertices (see the module doc).
    fn lightmapped_primitive(
        &mut self,
        source: &Value,
        entry: &LightmappedPrimitive,
    ) -> Result<Value, OutputError> {
        let mut primitive = source.clone();
        let object = primitive.as_object_mut().expect("primitives are objects");
        object.remove("mode");
        let mut attributes = Map::new();
        for (name, accessor) in source
            .get("attributes")
            .and_then(Value::as_object)
            .into_iter()
            .flatten()
        {
            if name != LIGHTMAP_TEXCOORD {
                attributes.insert(
                    name.clone(),
                    json!(self.gather_attribute(name, accessor, entry)?),
                );
            }
        }
        let uv1: Vec<u8> = entry
            .uv1
            .iter()
            .flatten()
            .flat_map(|c| c.to_le_bytes())
            .collect();
        let uv1 = self.push_attribute(NewAttribute {
            bytes: uv1,
            stride: None,
            component_type: FLOAT,
            type_name: "VEC2".into(),
            count: entry.uv1.len(),
            normalized: false,
            bounds: None,
        });
        attributes.insert(LIGHTMAP_TEXCOORD.into(), json!(uv1));
        attributes.entry("TEXCOORD_0").or_insert(json!(uv1));
        object.insert("attributes".into(), Value::Object(attributes));
        if let Some(targets) = source.get("targets").and_then(Value::as_array) {
            let mut new_targets = Vec::with_capacity(targets.len());
            for target in targets {
                let mut new_target = Map::new();
                for (name, accessor) in target.as_object().into_iter().flatten() {
                    new_target.insert(
                        name.clone(),
                        json!(self.gather_attribute(name, accessor, entry)?),
                    );
                }
                new_targets.push(Value::Object(new_target));
            }
            object.insert("targets".into(), Value::Array(new_targets));
        }
        let (index_bytes, component_type): (Vec<u8>, u64) =
            if entry.xref.len() <= usize::from(u16::MAX) {
                let bytes = entry
                    .indices
                    .iter()
                    .flat_map(|&i| (i as u16).to_le_bytes())
                    .collect();
                (bytes, UNSIGNED_SHORT)
            } else {
                (
                    entry.indices.iter().flat_map(|i| i.to_le_bytes()).collect(),
                    UNSIGNED_INT,
                )
            };
        let mut extra = Map::new();
        extra.insert("target".into(), json!(ELEMENT_ARRAY_BUFFER));
        let view = self.push_view(&index_bytes, extra);
        self.accessors.push(json!({
            "bufferView": view,
            "componentType": component_type,
            "count": entry.indices.len(),
            "type": "SCALAR",
        }));
        object.insert("indices".into(), json!(self.accessors.len() - 1));
        object.insert(
            "material".into(),
            json!(self.lightmapped_material(index(source, "material"))),
        );
        Ok(primitive)
    }

    /// Re-gathers source attribute `name` (accessor `accessor`) through the entry's xref into a
    /// new accessor, with min/max for POSITION; returns its index.
    fn gather_attribute(
        &mut self,
        name: &str,
        accessor: &Value,
        entry: &LightmappedPrimitive,
    ) -> Result<usize, OutputError> {
        let bad = |what: String| OutputError::InvalidPrimitive {
            path: self.source.path.clone(),
            node: entry.node,
            mesh: entry.mesh,
            primitive: entry.primitive,
            what: format!("attribute {name}: {what}"),
        };
        let a = accessor
            .as_u64()
            .ok_or_else(|| bad("not an accessor index".into()))? as usize;
        let dense = read_dense(self.source, a).map_err(|e| bad(format!("accessor {a}: {e}")))?;
        if let Some(&x) = entry.xref.iter().find(|&&x| x as usize >= dense.count) {
            return Err(bad(format!(
                "xref {x} out of range for {} elements",
                dense.count
            )));
        }
        let (bytes, stride) = dense.gather(&entry.xref);
        let bounds = (name == "POSITION").then(|| dense.bounds(&entry.xref));
        let source_accessor = &self.source.array("accessors")[a];
        let type_name = source_accessor
            .get("type")
            .and_then(Value::as_str)
            .unwrap_or("SCALAR")
            .to_owned();
        let normalized = source_accessor
            .get("normalized")
            .and_then(Value::as_bool)
            .unwrap_or(false);
        Ok(self.push_attribute(NewAttribute {
            bytes,
            stride: (stride != dense.element_size).then_some(stride),
            component_type: dense.component_type,
            type_name,
            count: entry.xref.len(),
            normalized,
            bounds,
        }))
    }

    /// Appends a vertex-attribute buffer view and its accessor; returns the accessor index.
    fn push_attribute(&mut self, attribute: NewAttribute) -> usize {
        let mut extra = Map::new();
        if let Some(stride) = attribute.stride {
            extra.insert("byteStride".into(), json!(stride));
        }
        extra.insert("target".into(), json!(ARRAY_BUFFER));
        let view = self.push_view(&attribute.bytes, extra);
        let mut accessor = json!({
            "bufferView": view,
            "componentType": attribute.component_type,
            "count": attribute.count,
            "type": attribute.type_name,
        });
        if attribute.normalized {
            accessor["normalized"] = json!(true);
        }
        if let Some((min, max)) = attribute.bounds.filter(|_| attribute.count > 0) {
            accessor["min"] = json!(min);
            accessor["max"] = json!(max);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// The output material for light-mapped primitives drawn with source material `material`
    /// (None: the default material), following the rules in the module doc.
    ///
    /// # Panics
    /// When `material` is not one of the plan's light-mapped materials.
    fn lightmapped_material(&self, material: Option<usize>) -> usize {
        let source_count = self.source.array("materials").len();
        let mut copies = self
            .plan
            .lightmapped_materials
            .iter()
            .filter(|m| m.is_none() || self.plan.plain_materials.contains(m));
        match material {
            Some(m) if !self.plan.plain_materials.contains(&Some(m)) => m,
            _ => {
                let k = copies
                    .position(|&m| m == material)
                    .expect("a light-mapped material of the plan");
                source_count + k
            }
        }
    }

    /// Encodes the light map as an embedded PNG with a texture and sampler; returns the
    /// intensity (see the module doc).
    fn write_lightmap(&mut self, lightmap: &RgbaImage, out: &Path) -> Result<f32, OutputError> {
        let scale = lightmap_scale(lightmap);
        let rgb8: Vec<u8> = lightmap
            .pixels
            .iter()
            .flat_map(|p| [p[0], p[1], p[2]].map(|c| quantise_u8(srgb_oetf(c / scale))))
            .collect();
        let png = encode_png(
            lightmap.width,
            lightmap.height,
            ExtendedColorType::Rgb8,
            &rgb8,
            out,
        )?;
        let view = self.push_view(&png, Map::new());
        let image = push(
            &mut self.json,
            "images",
            json!({ "name": "kiln light map", "bufferView": view, "mimeType": "image/png" }),
        );
        let sampler = push(
            &mut self.json,
            "samplers",
            json!({ "magFilter": LINEAR, "minFilter": LINEAR, "wrapS": CLAMP_TO_EDGE, "wrapT": CLAMP_TO_EDGE }),
        );
        let texture = push(
            &mut self.json,
            "textures",
            json!({
                "name": "kiln light map",
                "sampler": sampler,
                "source": image,
                "extras": { "kiln": { "transfer": "sRGB", "irradianceScale": scale } },
            }),
        );
        self.lightmap_texture = Some(texture);
        self.lightmap_intensity = scale;
        Ok(scale)
    }

    /// Adds `MOZ_lightmap` to the light-mapped materials, copying or creating them as
    /// [`Self::lightmapped_material`] decided.
    fn write_materials(&mut self) {
        let Some(texture) = self.lightmap_texture else {
            return;
        };
        let lightmap =
            json!({ "index": texture, "texCoord": 1, "intensity": self.lightmap_intensity });
        let mut materials = self.source.array("materials").to_vec();
        for &material in &self.plan.lightmapped_materials {
            let out = self.lightmapped_material(material);
            if out >= materials.len() {
                debug_assert_eq!(
                    out,
                    materials.len(),
                    "copies are appended in the plan's order"
                );
                let copy = match material {
                    Some(m) => {
                        let mut copy = materials[m].clone();
                        if let Some(name) = copy.get("name").and_then(Value::as_str) {
                            copy["name"] = json!(format!("{name} (light-mapped)"));
                        }
                        copy
                    }
                    None => json!({ "name": "kiln light-mapped default material" }),
                };
                materials.push(copy);
            }
            let extensions = materials[out]
                .as_object_mut()
                .expect("materials are objects")
                .entry("extensions")
                .or_insert_with(|| json!({}));
            extensions[MOZ_LIGHTMAP] = lightmap.clone();
        }
        if !materials.is_empty() {
            self.json["materials"] = Value::Array(materials);
        }
        let used = self
            .json
            .as_object_mut()
            .expect("the root is an object")
            .entry("extensionsUsed")
            .or_insert_with(|| json!([]));
        if let Some(list) = used
            .as_array_mut()
            .filter(|l| !l.iter().any(|e| e == MOZ_LIGHTMAP))
        {
            list.push(json!(MOZ_LIGHTMAP));
        }
    }

    /// Points nodes at their output meshes, and skins, animations and instancing at the output
    /// accessors.
    fn remap_references(&mut self) {
        let accessor_map = &self.accessor_map;
        if let Some(nodes) = self.json.get_mut("nodes").and_then(Value::as_array_mut) {
            for (n, node) in nodes.iter_mut().enumerate() {
                if let Some(m) = index(node, "mesh") {
                    let out = self
                        .plan
                        .node_meshes
                        .get(&n)
                        .or_else(|| self.plan.kept_meshes.get(&m));
                    node["mesh"] = json!(out.expect("every drawn mesh has an output"));
                }
                if let Some(attributes) = node
                    .pointer_mut("/extensions/EXT_mesh_gpu_instancing/attributes")
                    .and_then(Value::as_object_mut)
                {
                    attributes
                        .values_mut()
                        .for_each(|a| remap_value(a, accessor_map));
                }
            }
        }
        if let Some(skins) = self.json.get_mut("skins").and_then(Value::as_array_mut) {
            skins
                .iter_mut()
                .for_each(|s| remap_index(s, "inverseBindMatrices", accessor_map));
        }
        if let Some(animations) = self
            .json
            .get_mut("animations")
            .and_then(Value::as_array_mut)
        {
            for sampler in animations
                .iter_mut()
                .filter_map(|a| a.get_mut("samplers"))
                .filter_map(Value::as_array_mut)
                .flatten()
            {
                remap_index(sampler, "input", accessor_map);
                remap_index(sampler, "output", accessor_map);
            }
        }
    }

    /// Serialises the JSON and binary chunk as a GLB (version 2, chunks padded to 4 bytes).
    fn into_glb(mut self) -> Result<Vec<u8>, OutputError> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.json["accessors"] = Value::Array(std::mem::take(&mut self.accessors));
        self.json["bufferViews"] = Value::Array(std::mem::take(&mut self.views));
        self.json["buffers"] = json!([{ "byteLength": self.bin.len() }]);
        self.json["asset"]["generator"] = json!("kiln");
        let mut json_chunk =
            serde_json::to_vec(&self.json).map_err(|source| OutputError::Json {
                path: self.source.path.clone(),
                source,
            })?;
        while !json_chunk.len().is_multiple_of(4) {
            json_chunk.push(b' ');
        }
        let total = 12 + 8 + json_chunk.len() + 8 + self.bin.len();
        let too_big = || {
            self.source
                .invalid("the output exceeds the GLB's 4 GiB".into())
        };
        let total_u32 = u32::try_from(total).map_err(|_| too_big())?;
        let mut glb = Vec::with_capacity(total);
        glb.extend_from_slice(b"glTF");
        glb.extend_from_slice(&2_u32.to_le_bytes());
        glb.extend_from_slice(&total_u32.to_le_bytes());
        for (kind, chunk) in [(b"JSON", &json_chunk), (b"BIN\0", &self.bin)] {
            glb.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
            glb.extend_from_slice(kind);
            glb.extend_from_slice(chunk);
        }
        Ok(glb)
    }
}

/// k: the 99.9th percentile of max(R, G, B) over covered texels, or over all texels when none
/// is covered; 1 when that is not positive.
fn lightmap_scale(lightmap: &RgbaImage) -> f32 {
    let brightest = |p: &[f32; 4]| p[0].max(p[1]).max(p[2]);
    let mut values: Vec<f32> = lightmap
        .pixels
        .iter()
        .filter(|p| p[3] > 0.0)
        .map(brightest)
        .collect();
    if values.is_empty() {
        values = lightmap.pixels.iter().map(brightest).collect();
    }
    values.retain(|v| v.is_finite());
    if values.is_empty() {
        return 1.0;
    }
    let rank =
        ((LIGHTMAP_PERCENTILE * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1;
    let (_, &mut k, _) = values.select_nth_unstable_by(rank, f32::total_cmp);
    if k > 0.0 {
        k
    } else {
        1.0
    }
}

/// The primitives of a mesh, mutably.
fn primitives_mut(mesh: &mut Value) -> impl Iterator<Item = &mut Value> {
    mesh.get_mut("primitives")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
}

/// Rewrites the accessor indices of a copied primitive.
fn remap_primitive(primitive: &mut Value, accessor_map: &[Option<usize>]) {
    if let Some(attributes) = primitive
        .get_mut("attributes")
        .and_then(Value::as_object_mut)
    {
        attributes
            .values_mut()
            .for_each(|a| remap_value(a, accessor_map));
    }
    for target in primitive
        .get_mut("targets")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
    {
        target
            .as_object_mut()
            .into_iter()
            .flat_map(|t| t.values_mut())
            .for_each(|a| remap_value(a, accessor_map));
    }
    remap_index(primitive, "indices", accessor_map);
}

/// Rewrites `object[key]`, an index, through `map`, when present.
fn remap_index(object: &mut Value, key: &str, map: &[Option<usize>]) {
    if let Some(value) = object.get_mut(key) {
        remap_value(value, map);
    }
}

/// Rewrites an index value through `map`.
///
/// # Panics
/// When the index was dropped: the plan keeps everything the output references.
fn remap_value(value: &mut Value, map: &[Option<usize>]) {
    if let Some(i) = value.as_u64() {
        let out = map
            .get(i as usize)
            .copied()
            .flatten()
            .expect("a referenced index is kept");
        *value = json!(out);
    }
}

/// Appends `item` to the root array `key` (creating it) and returns its index.
fn push(json: &mut Value, key: &str, item: Value) -> usize {
    let list = json
        .as_object_mut()
        .expect("the root is an object")
        .entry(key)
        .or_insert_with(|| json!([]));
    let list = list.as_array_mut().expect("root arrays are arrays");
    list.push(item);
    list.len() - 1
}

/// The MIME type of an image from its first bytes: PNG, JPEG, WebP or KTX2.
fn sniff_mime(bytes: &[u8]) -> Option<&'static str> {
    if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        Some("image/png")
    } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
        Some("image/jpeg")
    } else if bytes.len() >= 12 && bytes.starts_with(b"RIFF") && &bytes[8..12] == b"WEBP" {
        Some("image/webp")
    } else if bytes.starts_with(b"\xABKTX 20\xBB\r\n\x1a\n") {
        Some("image/ktx2")
    } else {
        None
    }
}

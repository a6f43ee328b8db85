//! The output being assembled: the source JSON, edited in place, and the new binary chunk.
//! Copying the source buffer views and accessors still used into that chunk (the buffer
//! compaction), embedding source images, and pointing every index at its output place.

use std::collections::HashSet;

use serde_json::{json, Map, Value};

use super::plan::Plan;
use crate::output::source::{index, SourceGltf};
use crate::output::OutputError;

/// The output being assembled: the source JSON, edited in place, and the new binary chunk.
pub(super) struct Rewrite<'a> {
    pub(super) source: &'a SourceGltf,
    pub(super) plan: &'a Plan<'a>,
    /// The output JSON (starts as a copy of the source's).
    pub(super) json: Value,
    /// The GLB binary chunk.
    pub(super) bin: Vec<u8>,
    /// Output buffer views.
    pub(super) views: Vec<Value>,
    /// Output accessors.
    pub(super) accessors: Vec<Value>,
    /// Source accessor → output accessor, for those kept.
    pub(super) accessor_map: Vec<Option<usize>>,
    /// Source buffer view → output buffer view, for those kept.
    pub(super) view_map: Vec<Option<usize>>,
    /// The light-map texture index of each atlas page, once written.
    pub(super) lightmap_textures: Vec<usize>,
    /// `MOZ_lightmap.intensity`, common to all pages: W/m² per decoded PNG value of 1.
    pub(super) lightmap_intensity: f32,
}

impl<'a> Rewrite<'a> {
    pub(super) fn new(source: &'a SourceGltf, plan: &'a Plan<'a>) -> Self {
        Self {
            source,
            plan,
            json: source.json.clone(),
            bin: Vec::new(),
            views: Vec::new(),
            accessors: Vec::new(),
            accessor_map: vec![None; source.array("accessors").len()],
            view_map: vec![None; source.array("bufferViews").len()],
            lightmap_textures: Vec::new(),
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
    pub(super) fn push_view(&mut self, data: &[u8], extra: Map<String, Value>) -> usize {
        let offset = self.append(data, 0);
        let mut view = json!({ "buffer": 0, "byteOffset": offset, "byteLength": data.len() });
        view.as_object_mut().expect("object").extend(extra);
        self.views.push(view);
        self.views.len() - 1
    }

    /// Copies the source buffer views and accessors the output still uses, and embeds every
    /// source image that was a file or a data URI.
    pub(super) fn copy_source_data(&mut self) -> Result<(), OutputError> {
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
                let bytes = self.source.fetch_uri(uri)?;
                let mime = image
                    .get("mimeType")
                    .and_then(Value::as_str)
                    .map(str::to_owned)
                    .or_else(|| {
                        let format = image::guess_format(&bytes).ok()?;
                        Some(format.to_mime_type().to_owned())
                    })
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

    /// Points nodes at their output meshes, and skins, animations and instancing at the output
    /// accessors.
    pub(super) fn remap_references(&mut self) {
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
}

/// Rewrites the accessor indices of a copied primitive.
pub(super) fn remap_primitive(primitive: &mut Value, accessor_map: &[Option<usize>]) {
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
pub(super) fn push(json: &mut Value, key: &str, item: Value) -> usize {
    let list = json
        .as_object_mut()
        .expect("the root is an object")
        .entry(key)
        .or_insert_with(|| json!([]));
    let list = list.as_array_mut().expect("root arrays are arrays");
    list.push(item);
    list.len() - 1
}

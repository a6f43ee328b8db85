//! The output meshes: the kept source meshes, then one per light-mapped node, whose listed
//! primitives are rebuilt over the atlas unwrap's vertices with TEXCOORD_1.

use serde_json::{json, Map, Value};

use super::rewrite::{remap_primitive, Rewrite};
use super::LightmappedPrimitive;
use crate::output::accessor::{read_dense, FLOAT, UNSIGNED_INT, UNSIGNED_SHORT};
use crate::output::source::index;
use crate::output::OutputError;

/// `bufferView.target` codes.
const ARRAY_BUFFER: u64 = 34962;
const ELEMENT_ARRAY_BUFFER: u64 = 34963;
/// The light-map UV set.
const LIGHTMAP_TEXCOORD: &str = "TEXCOORD_1";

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

impl Rewrite<'_> {
    /// Builds the output meshes: kept source meshes, then one per light-mapped node.
    pub(super) fn write_meshes(&mut self) -> Result<(), OutputError> {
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
            json!(self.lightmapped_material(index(source, "material"), entry.page)),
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
}

/// The primitives of a mesh, mutably.
fn primitives_mut(mesh: &mut Value) -> impl Iterator<Item = &mut Value> {
    mesh.get_mut("primitives")
        .and_then(Value::as_array_mut)
        .into_iter()
        .flatten()
}

//! Reading glTF accessors as dense bytes (strides and sparse substitution resolved) and
//! re-gathering their elements through a vertex cross-reference.

use serde_json::Value;

use super::source::{array, index, SourceGltf};

/// glTF `componentType` codes.
pub(super) const UNSIGNED_SHORT: u64 = 5123;
pub(super) const UNSIGNED_INT: u64 = 5125;
pub(super) const FLOAT: u64 = 5126;

/// One accessor's elements, tightly packed, little-endian as in glTF.
pub(super) struct DenseAccessor {
    /// `count * element_size` bytes.
    pub bytes: Vec<u8>,
    /// Bytes per element (components × component size).
    pub element_size: usize,
    /// Number of elements.
    pub count: usize,
    /// The glTF `componentType` code.
    pub component_type: u64,
    /// Components per element.
    pub components: usize,
}

/// Size in bytes of one component of glTF type `component_type`.
fn component_size(component_type: u64) -> Option<usize> {
    match component_type {
        5120 | 5121 => Some(1),
        5122 | UNSIGNED_SHORT => Some(2),
        UNSIGNED_INT | FLOAT => Some(4),
        _ => None,
    }
}

/// Components per element of accessor type `type_name`.
fn component_count(type_name: &str) -> Option<usize> {
    match type_name {
        "SCALAR" => Some(1),
        "VEC2" => Some(2),
        "VEC3" => Some(3),
        "VEC4" | "MAT2" => Some(4),
        "MAT3" => Some(9),
        "MAT4" => Some(16),
        _ => None,
    }
}

/// Reads accessor `accessor` of `source` densely: follows its buffer view's stride, starts from
/// zeros when it has no buffer view, and applies its sparse substitution. The error says what is
/// wrong, without naming the accessor.
pub(super) fn read_dense(source: &SourceGltf, accessor: usize) -> Result<DenseAccessor, String> {
    let json = source
        .array("accessors")
        .get(accessor)
        .ok_or_else(|| "no such accessor".to_owned())?;
    let component_type = json
        .get("componentType")
        .and_then(Value::as_u64)
        .unwrap_or(0);
    let type_name = json.get("type").and_then(Value::as_str).unwrap_or("");
    let size =
        component_size(component_type).ok_or_else(|| format!("componentType {component_type}"))?;
    let components = component_count(type_name).ok_or_else(|| format!("type {type_name:?}"))?;
    if type_name.starts_with("MAT") && size < 4 {
        return Err(format!(
            "{type_name} of {size}-byte components (column padding) is not supported"
        ));
    }
    let element_size = size * components;
    let count = index(json, "count").unwrap_or(0);
    let mut bytes = vec![0_u8; count * element_size];
    if let Some(view) = index(json, "bufferView") {
        let (view_bytes, stride) = view_slice(source, view)?;
        let stride = stride.unwrap_or(element_size);
        let offset = index(json, "byteOffset").unwrap_or(0);
        for (i, element) in bytes.chunks_exact_mut(element_size).enumerate() {
            let start = offset + i * stride;
            let src = view_bytes
                .get(start..start + element_size)
                .ok_or_else(|| format!("element {i} lies outside buffer view {view}"))?;
            element.copy_from_slice(src);
        }
    }
    if let Some(sparse) = json.get("sparse") {
        apply_sparse(source, sparse, element_size, &mut bytes)?;
    }
    Ok(DenseAccessor {
        bytes,
        element_size,
        count,
        component_type,
        components,
    })
}

/// The bytes of buffer view `view` and its byteStride.
fn view_slice(source: &SourceGltf, view: usize) -> Result<(&[u8], Option<usize>), String> {
    let json = source
        .array("bufferViews")
        .get(view)
        .ok_or_else(|| format!("no buffer view {view}"))?;
    let buffer = index(json, "buffer").unwrap_or(0);
    let offset = index(json, "byteOffset").unwrap_or(0);
    let length = index(json, "byteLength").unwrap_or(0);
    let bytes = source
        .buffers
        .get(buffer)
        .and_then(|b| b.get(offset..offset + length))
        .ok_or_else(|| format!("buffer view {view} lies outside buffer {buffer}"))?;
    Ok((bytes, index(json, "byteStride")))
}

/// Overwrites the elements that `sparse` lists with its values.
fn apply_sparse(
    source: &SourceGltf,
    sparse: &Value,
    element_size: usize,
    bytes: &mut [u8],
) -> Result<(), String> {
    let count = index(sparse, "count").unwrap_or(0);
    let indices = sparse.get("indices").ok_or("sparse without indices")?;
    let values = sparse.get("values").ok_or("sparse without values")?;
    let (index_bytes, _) = view_slice(
        source,
        index(indices, "bufferView").ok_or("sparse indices without view")?,
    )?;
    let (value_bytes, _) = view_slice(
        source,
        index(values, "bufferView").ok_or("sparse values without view")?,
    )?;
    let index_bytes = &index_bytes[index(indices, "byteOffset")
        .unwrap_or(0)
        .min(index_bytes.len())..];
    let value_bytes = &value_bytes[index(values, "byteOffset")
        .unwrap_or(0)
        .min(value_bytes.len())..];
    let index_type = indices
        .get("componentType")
        .and_then(Value::as_u64)
        .unwrap_or(0);
    let index_size = component_size(index_type).ok_or("sparse index componentType")?;
    for k in 0..count {
        let raw = index_bytes
            .get(k * index_size..(k + 1) * index_size)
            .ok_or("sparse indices out of their view")?;
        let target = match raw {
            [a] => usize::from(*a),
            [a, b] => usize::from(u16::from_le_bytes([*a, *b])),
            [a, b, c, d] => u32::from_le_bytes([*a, *b, *c, *d]) as usize,
            _ => unreachable!("index sizes are 1, 2 or 4"),
        };
        let value = value_bytes
            .get(k * element_size..(k + 1) * element_size)
            .ok_or("sparse values out of their view")?;
        bytes
            .get_mut(target * element_size..(target + 1) * element_size)
            .ok_or_else(|| format!("sparse index {target} out of range"))?
            .copy_from_slice(value);
    }
    Ok(())
}

impl DenseAccessor {
    /// The elements `xref[0]`, `xref[1]`, … in that order, each padded to a multiple of 4 bytes
    /// as vertex attributes must be; returns the bytes and the stride.
    ///
    /// # Panics
    /// When an `xref` entry is `>= self.count` (callers check).
    pub fn gather(&self, xref: &[u32]) -> (Vec<u8>, usize) {
        let stride = self.element_size.next_multiple_of(4);
        let mut out = vec![0_u8; xref.len() * stride];
        for (dst, &i) in out.chunks_exact_mut(stride).zip(xref) {
            let start = i as usize * self.element_size;
            dst[..self.element_size].copy_from_slice(&self.bytes[start..start + self.element_size]);
        }
        (out, stride)
    }

    /// Component-wise minimum and maximum of the elements `xref` selects, as stored (raw
    /// integers for normalised types), for accessor `min` / `max`.
    pub fn bounds(&self, xref: &[u32]) -> (Vec<f64>, Vec<f64>) {
        let size = self.element_size / self.components;
        let mut min = vec![f64::INFINITY; self.components];
        let mut max = vec![f64::NEG_INFINITY; self.components];
        for &i in xref {
            let element = &self.bytes[i as usize * self.element_size..][..self.element_size];
            for (c, raw) in element.chunks_exact(size).enumerate() {
                let value = decode_component(self.component_type, raw);
                min[c] = min[c].min(value);
                max[c] = max[c].max(value);
            }
        }
        (min, max)
    }
}

/// One little-endian component of glTF type `component_type` as f64.
fn decode_component(component_type: u64, raw: &[u8]) -> f64 {
    match (component_type, raw) {
        (5120, [a]) => f64::from(*a as i8),
        (5121, [a]) => f64::from(*a),
        (5122, [a, b]) => f64::from(i16::from_le_bytes([*a, *b])),
        (UNSIGNED_SHORT, [a, b]) => f64::from(u16::from_le_bytes([*a, *b])),
        (UNSIGNED_INT, [a, b, c, d]) => f64::from(u32::from_le_bytes([*a, *b, *c, *d])),
        (FLOAT, [a, b, c, d]) => f64::from(f32::from_le_bytes([*a, *b, *c, *d])),
        _ => unreachable!("component type and size were checked in read_dense"),
    }
}

/// Every accessor index a primitive references: attributes, indices and morph targets.
pub(super) fn primitive_accessors(primitive: &Value) -> Vec<usize> {
    let mut accessors: Vec<usize> = primitive
        .get("attributes")
        .and_then(Value::as_object)
        .into_iter()
        .chain(
            array(primitive, "targets")
                .iter()
                .filter_map(Value::as_object),
        )
        .flat_map(|map| map.values().filter_map(Value::as_u64))
        .map(|a| a as usize)
        .collect();
    accessors.extend(index(primitive, "indices"));
    accessors
}

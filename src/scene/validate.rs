//! Validation of a glTF file before the `gltf` crate reads it, the way the Khronos glTF
//! Validator checks it, so that none of the crate's readers can panic or silently read garbage.
//!
//! The crate's own validation ([`gltf::Gltf::from_slice`]) checks that every index points at
//! an existing object and that enums hold known values. It does not check what its readers
//! assume: that a bufferView's stride holds an element, that an accessor lies inside its
//! bufferView and the bufferView inside its buffer, that index accessors are unsigned
//! integers, that an image has a source. Where these fail, its readers panic (`unreachable!`,
//! `Option::unwrap`, a slice index) or read bytes as the wrong type. Loading therefore runs in
//! five steps, each before the reads it protects:
//!
//! 0. [`glb_header`], [`id_sizes`] and [`attribute_references`], before the crate reads a
//!    GLB's header (it subtracts the header's size from the length it declares), parses ids
//!    (it keeps their low 32 bits) and validates (it indexes `accessors` with a primitive's
//!    POSITION index before checking it).
//! 1. [`document`]: the JSON alone: asset.version, buffers, bufferViews, accessors (count,
//!    alignment, stride, bounds, sparse layout), each mesh attribute's and index accessor's
//!    type, images, and the node graph (one parent per node, no cycle, scenes list roots).
//! 2. [`files`]: every URI, before anything is read: only data URIs and relative paths to
//!    regular files, no larger than the buffer's byteLength (or [`MAX_IMAGE_FILE_BYTES`] for
//!    an image), images sniffed as PNG or JPEG.
//! 3. [`contents`], once the buffers are loaded: their lengths, the sparse indices' values
//!    and the format of images stored in bufferViews.
//! 4. [`guarded`] wraps each call into the crate as a last guard: a panic there becomes a
//!    one-line error, and its message is kept off stderr.
//!
//! Every error names the file and the object as a JSON path (`accessors[3]`, `nodes[7]`).
//!
//! # Numbers
//! [`factor`] checks each number a material, light or camera gives, by one rule: a value that
//! is not finite (NaN, or beyond f32's ±3.4·10³⁸, as `1e39` is) is refused, since no value
//! can stand in for it; a finite value outside its range is clamped to the range, with a
//! warning naming the object. Colours and reflectances lie in [0, 1] (glTF's own ranges: a
//! negative light colour becomes 0, a base colour of 2 becomes 1); intensities and emissive
//! strengths in [0, [`MAX_RADIOMETRIC`]], so that powers, photon weights and their sums over a
//! scene stay finite.

use crate::error::{Error, Result};
use gltf::accessor::{DataType, Dimensions};
use gltf::Semantic;
use std::cell::Cell;
use std::io::Read;
use std::ops::RangeInclusive;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The largest image file kiln reads, in bytes (256 MiB): images have no declared length to
/// check a file against.
pub const MAX_IMAGE_FILE_BYTES: u64 = 256 << 20;

/// The most elements an accessor without a bufferView may have (2²⁴): its elements are zeros
/// (but for its sparse values) that take no bytes in the file, so nothing else bounds the memory
/// reading them takes (at 16 bytes an element, 256 MiB).
pub const MAX_UNBACKED_ELEMENTS: usize = 1 << 24;

/// The largest light intensity (W/sr), directional irradiance (W/m²) or emissive strength
/// (W/(m²·sr)) kiln takes; larger values are clamped. Far above any physical source (the
/// sun's radiance is about 2·10⁷ W/(m²·sr)) and far enough below f32's 3.4·10³⁸ that powers
/// and their sums stay finite.
pub const MAX_RADIOMETRIC: f32 = 1e12;

/// Bytes in a GLB's header: magic, version, length.
const GLB_HEADER_BYTES: u32 = 12;

/// Checks that a GLB (a file starting with the magic `glTF`) declares a length of at least its
/// own header (step 0 of the module doc): the crate subtracts the header's 12 bytes from it
/// unchecked, which overflows (a panic where overflow is checked) for a smaller one.
pub fn glb_header(path: &Path, bytes: &[u8]) -> Result<()> {
    let Some(length) = bytes.strip_prefix(b"glTF").and_then(|rest| rest.get(4..8)) else {
        return Ok(());
    };
    let length = u32::from_le_bytes(length.try_into().expect("4 bytes"));
    if length < GLB_HEADER_BYTES {
        return Err(Error::input(
            path,
            format!(
                "not a glTF file: its GLB header declares a length of {length} bytes, less than \
                 the header's own {GLB_HEADER_BYTES}"
            ),
        ));
    }
    Ok(())
}

/// The JSON keys whose values are glTF ids (indices into a top-level array), alone or in an
/// array; the values of `attributes` and of morph targets are ids too.
const ID_KEYS: &[&str] = &[
    "buffer",
    "bufferView",
    "camera",
    "children",
    "index",
    "indices",
    "input",
    "inverseBindMatrices",
    "joints",
    "light",
    "material",
    "mesh",
    "node",
    "nodes",
    "output",
    "sampler",
    "scene",
    "skeleton",
    "skin",
    "source",
];

/// Checks that no glTF id is 2³² or more (step 0 of the module doc): the crate reads ids as
/// `u32` and keeps the low 32 bits, so `2^32 + 1` would name object 1. `json` is the file's
/// JSON as written; `extras` are the user's and are not read.
pub fn id_sizes(path: &Path, json: &serde_json::Value) -> Result<()> {
    /// `id`: a number here is an id; `id_map`: this object's values (or, in an array, its
    /// objects' values) are ids.
    fn walk(value: &serde_json::Value, at: &mut String, id: bool, id_map: bool) -> Option<String> {
        let child = |at: &mut String, step: String, v, id, id_map| {
            let len = at.len();
            at.push_str(&step);
            let found = walk(v, at, id, id_map);
            at.truncate(len);
            found
        };
        match value {
            serde_json::Value::Number(n)
                if id && n.as_u64().is_some_and(|i| i > u32::MAX as u64) =>
            {
                Some(format!(
                    "{at} is {n}, beyond the largest glTF id ({})",
                    u32::MAX
                ))
            }
            serde_json::Value::Array(items) => items
                .iter()
                .enumerate()
                .find_map(|(i, v)| child(at, format!("[{i}]"), v, id, id_map)),
            serde_json::Value::Object(map) => {
                map.iter()
                    .filter(|(k, _)| *k != "extras")
                    .find_map(|(k, v)| {
                        let id = id_map || ID_KEYS.contains(&k.as_str());
                        child(
                            at,
                            format!(".{k}"),
                            v,
                            id,
                            k == "attributes" || k == "targets",
                        )
                    })
            }
            _ => None,
        }
    }
    match walk(json, &mut String::new(), false, false) {
        Some(m) => Err(Error::input(path, m.trim_start_matches('.').to_string())),
        None => Ok(()),
    }
}

/// Checks that every mesh attribute names an accessor that exists (step 0 of the module doc),
/// on the JSON as parsed, before [`gltf::Gltf::from_slice`] validates it.
pub fn attribute_references(path: &Path, json: &gltf::json::Root) -> Result<()> {
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            if let Some(index) = prim
                .attributes
                .values()
                .find(|i| i.value() >= json.accessors.len())
            {
                return Err(Error::input(
                    path,
                    format!(
                        "meshes[{m}].primitives[{p}].attributes: accessors[{}] does not exist \
                         (there are {})",
                        index.value(),
                        json.accessors.len()
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// Checks the document's JSON (step 1 of the module doc); `glb` says whether the file is a
/// GLB, whose first buffer may leave out its `uri`.
pub fn document(path: &Path, doc: &gltf::Document, glb: bool) -> Result<()> {
    let bad = |m: String| Err(Error::input(path, m));
    let json = doc.as_json();
    let version = &json.asset.version;
    if !is_version_2(version) {
        return bad(format!(
            "asset.version is \"{version}\"; kiln reads glTF 2.x"
        ));
    }
    if let Some(min) = &json.asset.min_version {
        if min != "2.0" {
            return bad(format!(
                "asset.minVersion is \"{min}\"; kiln reads glTF 2.0"
            ));
        }
    }
    for buffer in doc.buffers() {
        let i = buffer.index();
        if buffer.length() == 0 {
            return bad(format!(
                "buffers[{i}]: byteLength is missing or 0 (glTF requires at least 1)"
            ));
        }
        if matches!(buffer.source(), gltf::buffer::Source::Bin) && !(glb && i == 0) {
            return bad(format!(
                "buffers[{i}] has no uri (only a GLB's first buffer may leave it out)"
            ));
        }
    }
    for view in doc.views() {
        let i = view.index();
        let buffer = view.buffer();
        if view.length() == 0 {
            return bad(format!("bufferViews[{i}]: byteLength is 0"));
        }
        let end = view.offset().checked_add(view.length());
        if end.is_none_or(|end| end > buffer.length()) {
            return bad(format!(
                "bufferViews[{i}] spans bytes {}..{} but buffers[{}] has byteLength {}",
                view.offset(),
                view.offset() as u128 + view.length() as u128,
                buffer.index(),
                buffer.length()
            ));
        }
        // The crate checks the range, 4..=252; glTF also asks for a multiple of 4.
        if let Some(stride) = view.stride().filter(|s| !s.is_multiple_of(4)) {
            return bad(format!(
                "bufferViews[{i}]: byteStride {stride} is not a multiple of 4"
            ));
        }
    }
    for accessor in doc.accessors() {
        check_accessor(path, &accessor)?;
    }
    let quantized = json
        .extensions_used
        .iter()
        .any(|e| e == "KHR_mesh_quantization");
    for mesh in doc.meshes() {
        for prim in mesh.primitives() {
            let at = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
            check_primitive(path, &at, &prim, quantized)?;
        }
    }
    for (i, image) in json.images.iter().enumerate() {
        match (&image.uri, image.buffer_view, &image.mime_type) {
            (Some(_), Some(_), _) => {
                return bad(format!("images[{i}] has both a uri and a bufferView"))
            }
            (None, None, _) => {
                return bad(format!("images[{i}] has neither a uri nor a bufferView"))
            }
            (None, Some(_), None) => {
                return bad(format!("images[{i}] has a bufferView but no mimeType"))
            }
            _ => {}
        }
        if let Some(mime) = &image.mime_type {
            if mime_format(&mime.0).is_none() {
                return bad(format!(
                    "images[{i}]: mimeType \"{}\" is neither image/png nor image/jpeg",
                    mime.0
                ));
            }
        }
    }
    check_node_graph(path, doc)
}

/// "2.0", "2.1", …: major version 2, a numeric minor version.
fn is_version_2(version: &str) -> bool {
    version
        .strip_prefix("2.")
        .is_some_and(|minor| !minor.is_empty() && minor.bytes().all(|b| b.is_ascii_digit()))
}

/// glTF's name for an accessor type.
fn type_name(dimensions: Dimensions) -> &'static str {
    match dimensions {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

/// glTF's name for a component type.
fn component_name(data_type: DataType) -> &'static str {
    match data_type {
        DataType::I8 => "BYTE",
        DataType::U8 => "UNSIGNED_BYTE",
        DataType::I16 => "SHORT",
        DataType::U16 => "UNSIGNED_SHORT",
        DataType::U32 => "UNSIGNED_INT",
        DataType::F32 => "FLOAT",
    }
}

/// An accessor's format as glTF spells it: "normalized VEC2 of UNSIGNED_BYTE".
fn format_name(dimensions: Dimensions, data_type: DataType, normalized: bool) -> String {
    let normalized = if normalized { "normalized " } else { "" };
    format!(
        "{normalized}{} of {}",
        type_name(dimensions),
        component_name(data_type)
    )
}

/// Bytes one element of an accessor takes, with the padding glTF puts after each column of a
/// matrix of 1- and 2-byte components (each column starts on a 4-byte boundary).
fn element_size(data_type: DataType, dimensions: Dimensions) -> usize {
    let component = data_type.size();
    match (dimensions, component) {
        (Dimensions::Mat2, 1) => 8,
        (Dimensions::Mat3, 1) => 12,
        (Dimensions::Mat3, 2) => 24,
        _ => component * dimensions.multiplicity(),
    }
}

/// Bytes `count` elements of `element` bytes take at `stride` from `offset`, `None` when that
/// overflows.
fn span(offset: usize, stride: usize, element: usize, count: usize) -> Option<usize> {
    count
        .checked_sub(1)?
        .checked_mul(stride)?
        .checked_add(element)?
        .checked_add(offset)
}

fn check_accessor(path: &Path, accessor: &gltf::Accessor) -> Result<()> {
    let bad = |m: String| {
        Err(Error::input(
            path,
            format!("accessors[{}]{m}", accessor.index()),
        ))
    };
    let (data_type, dimensions) = (accessor.data_type(), accessor.dimensions());
    let component = data_type.size();
    let element = element_size(data_type, dimensions);
    let count = accessor.count();
    if count == 0 {
        return bad(": count is 0 (glTF requires at least 1)".into());
    }
    if accessor.normalized() && matches!(data_type, DataType::F32 | DataType::U32) {
        return bad(format!(
            ": normalized {} (only 8- and 16-bit integers can be)",
            component_name(data_type)
        ));
    }
    if accessor.view().is_none() && count > MAX_UNBACKED_ELEMENTS {
        return bad(format!(
            ": {count} elements without a bufferView (zeros that the file does not hold); \
             kiln reads at most {MAX_UNBACKED_ELEMENTS}"
        ));
    }
    if let Some(view) = accessor.view() {
        let v = view.index();
        let offset = accessor.offset();
        if !(view.offset() + offset).is_multiple_of(component) {
            return bad(format!(
                ": byteOffset {offset} in bufferViews[{v}] (at byte {}) is not a multiple of its \
                 component size {component}",
                view.offset()
            ));
        }
        let stride = match view.stride() {
            Some(stride) if stride < element => {
                return bad(format!(
                    ": bufferViews[{v}] has byteStride {stride}, less than the accessor's \
                     {element}-byte element ({})",
                    format_name(dimensions, data_type, false)
                ))
            }
            Some(stride) => stride,
            None => element,
        };
        if span(offset, stride, element, count).is_none_or(|end| end > view.length()) {
            return bad(format!(
                ": {count} elements of {element} bytes at stride {stride} from byte {offset} do \
                 not fit in bufferViews[{v}] ({} bytes)",
                view.length()
            ));
        }
    }
    if let Some(sparse) = accessor.sparse() {
        let sparse_count = sparse.count();
        if sparse_count == 0 || sparse_count > count {
            return bad(format!(
                ".sparse: count {sparse_count} is not in 1..={count} (the accessor's count)"
            ));
        }
        let indices = sparse.indices();
        let values = sparse.values();
        let parts = [
            (
                "indices",
                indices.view(),
                indices.offset(),
                indices.index_type().size(),
            ),
            ("values", values.view(), values.offset(), element),
        ];
        for (part, view, offset, size) in parts {
            if view.stride().is_some() {
                return bad(format!(
                    ".sparse.{part}: bufferViews[{}] has a byteStride, which sparse storage \
                     forbids",
                    view.index()
                ));
            }
            if span(offset, size, size, sparse_count).is_none_or(|end| end > view.length()) {
                return bad(format!(
                    ".sparse.{part}: {sparse_count} elements of {size} bytes from byte {offset} \
                     do not fit in bufferViews[{}] ({} bytes)",
                    view.index(),
                    view.length()
                ));
            }
        }
    }
    Ok(())
}

/// The formats glTF allows for an attribute: each entry is (dimensions, component type,
/// normalized).
fn attribute_formats(semantic: &Semantic) -> &'static [(Dimensions, DataType, bool)] {
    use DataType::{F32, U16, U8};
    use Dimensions::{Vec2, Vec3, Vec4};
    match semantic {
        Semantic::Positions | Semantic::Normals => &[(Vec3, F32, false)],
        Semantic::Tangents => &[(Vec4, F32, false)],
        Semantic::TexCoords(_) => &[(Vec2, F32, false), (Vec2, U8, true), (Vec2, U16, true)],
        Semantic::Colors(_) => &[
            (Vec3, F32, false),
            (Vec3, U8, true),
            (Vec3, U16, true),
            (Vec4, F32, false),
            (Vec4, U8, true),
            (Vec4, U16, true),
        ],
        Semantic::Joints(_) => &[(Vec4, U8, false), (Vec4, U16, false)],
        Semantic::Weights(_) => &[(Vec4, F32, false), (Vec4, U8, true), (Vec4, U16, true)],
    }
}

fn check_primitive(path: &Path, at: &str, prim: &gltf::Primitive, quantized: bool) -> Result<()> {
    let bad = |m: String| Err(Error::input(path, format!("{at}{m}")));
    let vertex_count = prim.get(&Semantic::Positions).map(|p| p.count());
    for (semantic, accessor) in prim.attributes() {
        let a = accessor.index();
        if let Some(n) = vertex_count.filter(|&n| n != accessor.count()) {
            return bad(format!(
                ": attribute {} (accessors[{a}]) has {} elements, POSITION {n}",
                semantic.to_string(),
                accessor.count()
            ));
        }
        let format = (
            accessor.dimensions(),
            accessor.data_type(),
            accessor.normalized(),
        );
        if !attribute_formats(&semantic).contains(&format) {
            let quantization = if quantized {
                " (KHR_mesh_quantization is used, but kiln does not support it)"
            } else {
                ""
            };
            return bad(format!(
                ": attribute {} is accessors[{a}], a {}, which glTF does not allow for \
                 it{quantization}",
                semantic.to_string(),
                format_name(format.0, format.1, format.2)
            ));
        }
    }
    if let Some(indices) = prim.indices() {
        let a = indices.index();
        let (dimensions, data_type) = (indices.dimensions(), indices.data_type());
        if dimensions != Dimensions::Scalar
            || !matches!(data_type, DataType::U8 | DataType::U16 | DataType::U32)
            || indices.normalized()
        {
            return bad(format!(
                ": indices are accessors[{a}], a {}; glTF requires a SCALAR of \
                 UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
                format_name(dimensions, data_type, indices.normalized())
            ));
        }
        if let Some(view) = indices.view() {
            if view.stride().is_some() {
                return bad(format!(
                    ": indices accessors[{a}] lie in bufferViews[{}], which has a byteStride \
                     (index data must be tightly packed)",
                    view.index()
                ));
            }
        }
    }
    Ok(())
}

/// One parent per node, no cycle, and scenes that list only roots, each once: then a walk
/// from the roots visits every node at most once.
fn check_node_graph(path: &Path, doc: &gltf::Document) -> Result<()> {
    let bad = |m: String| Err(Error::input(path, m));
    let mut parent: Vec<Option<usize>> = vec![None; doc.nodes().len()];
    for node in doc.nodes() {
        for child in node.children() {
            let c = child.index();
            match parent[c] {
                Some(p) if p == node.index() => {
                    return bad(format!("nodes[{p}] lists child nodes[{c}] twice"))
                }
                Some(p) => {
                    return bad(format!(
                        "nodes[{c}] has two parents, nodes[{p}] and nodes[{}]: a DAG, which \
                         glTF forbids (each node has at most one parent)",
                        node.index()
                    ))
                }
                None => parent[c] = Some(node.index()),
            }
        }
    }
    // With at most one parent each, a cycle is a chain of parents that comes back to itself.
    // Walk up from each node, marking the chain; stop at a node already cleared.
    const UNSEEN: u8 = 0;
    const ON_CHAIN: u8 = 1;
    const CLEARED: u8 = 2;
    let mut state = vec![UNSEEN; parent.len()];
    for start in 0..parent.len() {
        let mut chain = Vec::new();
        let mut at = Some(start);
        while let Some(n) = at {
            match state[n] {
                CLEARED => break,
                ON_CHAIN => {
                    return bad(format!(
                        "the node hierarchy has a cycle through nodes[{n}] (a node is its own \
                         ancestor)"
                    ))
                }
                _ => {
                    state[n] = ON_CHAIN;
                    chain.push(n);
                    at = parent[n];
                }
            }
        }
        for n in chain {
            state[n] = CLEARED;
        }
    }
    for scene in doc.scenes() {
        let mut listed = vec![false; parent.len()];
        for node in scene.nodes() {
            let n = node.index();
            if let Some(p) = parent[n] {
                return bad(format!(
                    "scenes[{}] lists nodes[{n}] as a root, but it is a child of nodes[{p}]",
                    scene.index()
                ));
            }
            if std::mem::replace(&mut listed[n], true) {
                return bad(format!("scenes[{}] lists nodes[{n}] twice", scene.index()));
            }
        }
    }
    Ok(())
}

/// The image format a glTF mimeType names.
fn mime_format(mime: &str) -> Option<image::ImageFormat> {
    match mime {
        "image/png" => Some(image::ImageFormat::Png),
        "image/jpeg" => Some(image::ImageFormat::Jpeg),
        _ => None,
    }
}

/// The format of an image's first bytes: PNG or JPEG, or an error naming `what`; when the
/// file declares a mimeType, the bytes must match it.
fn sniff_image(path: &Path, what: &str, bytes: &[u8], mime: Option<&str>) -> Result<()> {
    let bad = |m: String| Err(Error::input(path, format!("{what}{m}")));
    let format = match image::guess_format(bytes) {
        Ok(f @ (image::ImageFormat::Png | image::ImageFormat::Jpeg)) => f,
        Ok(other) => {
            return bad(format!(
                " holds {} data; glTF images are PNG or JPEG",
                other.to_mime_type()
            ))
        }
        Err(_) => return bad(" is not a PNG or JPEG image".into()),
    };
    match mime {
        Some(m) if mime_format(m).is_some_and(|declared| declared != format) => bad(format!(
            " holds {} data, but its mimeType says {m}",
            format.to_mime_type()
        )),
        _ => Ok(()),
    }
}

/// Where a URI points: a data URI (its bytes are in the file) or a local file.
enum Resource {
    Data,
    File(PathBuf),
}

/// Resolves `uri` as the `gltf` crate does: a data URI, or a percent-encoded path relative to
/// `path`'s folder. Other schemes are refused.
fn resolve(path: &Path, what: &str, uri: &str) -> Result<Resource> {
    if uri.starts_with("data:") {
        return Ok(Resource::Data);
    }
    if uri.contains(':') {
        return Err(Error::input(
            path,
            format!("{what}: uri \"{uri}\" is not a relative path or a data: URI"),
        ));
    }
    let decoded = urlencoding::decode(uri).map_err(|_| {
        Error::input(
            path,
            format!("{what}: uri \"{uri}\" percent-decodes to bytes that are not UTF-8"),
        )
    })?;
    let base = path.parent().unwrap_or(Path::new(""));
    Ok(Resource::File(base.join(&*decoded)))
}

/// Checks that `file` is a regular file (not a device, a pipe or a folder) whose length in
/// bytes lies in `allowed`.
fn check_file(path: &Path, what: &str, file: &Path, allowed: RangeInclusive<u64>) -> Result<()> {
    let bad = |m: String| Err(Error::input(path, format!("{what}: {}{m}", file.display())));
    let meta = match std::fs::metadata(file) {
        Ok(meta) => meta,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return bad(" does not exist".into()),
        Err(e) => return bad(format!(": cannot read: {e}")),
    };
    if !meta.is_file() {
        return bad(" is not a regular file".into());
    }
    let len = meta.len();
    if len < *allowed.start() {
        return bad(format!(
            " holds {len} bytes, fewer than the {} it must",
            allowed.start()
        ));
    }
    if len > *allowed.end() {
        return bad(format!(
            " holds {len} bytes, more than the {} it may",
            allowed.end()
        ));
    }
    Ok(())
}

/// Checks every buffer and image URI before anything is read (step 2 of the module doc).
pub fn files(path: &Path, doc: &gltf::Document) -> Result<()> {
    for buffer in doc.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source() {
            let what = format!("buffers[{}]", buffer.index());
            if let Resource::File(file) = resolve(path, &what, uri)? {
                // Its byteLength, and at most the padding to a multiple of 4 bytes.
                let length = buffer.length() as u64;
                check_file(path, &what, &file, length..=length.next_multiple_of(4))?;
            }
        }
    }
    for (i, image) in doc.as_json().images.iter().enumerate() {
        let Some(uri) = &image.uri else { continue };
        let what = format!("images[{i}]");
        if let Resource::File(file) = resolve(path, &what, uri)? {
            check_file(path, &what, &file, 1..=MAX_IMAGE_FILE_BYTES)?;
            let mut head = Vec::new();
            std::fs::File::open(&file)
                .and_then(|f| f.take(32).read_to_end(&mut head))
                .map_err(|e| Error::input(path, format!("{what}: {}: {e}", file.display())))?;
            let what = format!("{what} ({})", file.display());
            sniff_image(path, &what, &head, image.mime_type.as_ref().map(|m| &*m.0))?;
        }
    }
    Ok(())
}

/// Checks the loaded buffers (step 3 of the module doc): each holds its byteLength (data URIs
/// and a GLB's binary chunk are checked only here), each sparse
/// accessor's indices strictly increase below its count, and each image stored in a
/// bufferView is PNG or JPEG.
pub fn contents(path: &Path, doc: &gltf::Document, buffers: &[gltf::buffer::Data]) -> Result<()> {
    let bad = |m: String| Err(Error::input(path, m));
    for (buffer, data) in doc.buffers().zip(buffers) {
        if data.len() < buffer.length() {
            return bad(format!(
                "buffers[{}] holds {} bytes, fewer than its byteLength {}",
                buffer.index(),
                data.len(),
                buffer.length()
            ));
        }
    }
    for accessor in doc.accessors() {
        let Some(sparse) = accessor.sparse() else {
            continue;
        };
        let indices = sparse.indices();
        let size = indices.index_type().size();
        let bytes = &view_bytes(buffers, &indices.view())[indices.offset()..];
        let mut previous = None;
        for (k, b) in bytes.chunks_exact(size).take(sparse.count()).enumerate() {
            // A little-endian unsigned integer of 1, 2 or 4 bytes.
            let index = b
                .iter()
                .rev()
                .fold(0_usize, |v, &byte| v << 8 | byte as usize);
            if index >= accessor.count() || previous.is_some_and(|p| index <= p) {
                return bad(format!(
                    "accessors[{}].sparse: index {k} is {index}; sparse indices must increase \
                     strictly and stay below the accessor's count {}",
                    accessor.index(),
                    accessor.count()
                ));
            }
            previous = Some(index);
        }
    }
    for (i, image) in doc.as_json().images.iter().enumerate() {
        if let Some(view) = image.buffer_view {
            let view = doc
                .views()
                .nth(view.value())
                .expect("validated bufferView index");
            let mime = image.mime_type.as_ref().map(|m| &*m.0);
            sniff_image(
                path,
                &format!("images[{i}]"),
                view_bytes(buffers, &view),
                mime,
            )?;
        }
    }
    Ok(())
}

/// The bytes of a bufferView whose bounds [`document`] and [`contents`] have checked.
fn view_bytes<'a>(buffers: &'a [gltf::buffer::Data], view: &gltf::buffer::View) -> &'a [u8] {
    let start = view.offset();
    &buffers[view.buffer().index()].0[start..start + view.length()]
}

thread_local! {
    /// Set while this thread runs a [`guarded`] call, so that the panic hook stays quiet.
    static GUARDED: Cell<bool> = const { Cell::new(false) };
}

/// Runs `read`, a call into the `gltf` crate, turning a panic inside it into an error naming
/// `what` (on one line, with the panic's first line), and keeping the panic's message off
/// stderr. Validation should leave nothing for this to catch.
pub fn guarded<T>(path: &Path, what: &str, read: impl FnOnce() -> Result<T>) -> Result<T> {
    static QUIET_HOOK: Once = Once::new();
    QUIET_HOOK.call_once(|| {
        let default = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if !GUARDED.with(Cell::get) {
                default(info);
            }
        }));
    });
    let outer = GUARDED.with(|g| g.replace(true));
    let result = panic::catch_unwind(AssertUnwindSafe(read));
    GUARDED.with(|g| g.set(outer));
    result.unwrap_or_else(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .copied()
            .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
            .unwrap_or("no message");
        let first_line = message.lines().next().unwrap_or_default();
        Err(Error::input(
            path,
            format!("{what}: the gltf crate failed on this file ({first_line})"),
        ))
    })
}

/// A number the file gives for `what`, by the module doc's rule: refused when not finite,
/// clamped into `range` (with a warning pushed to `warnings`) when outside it.
pub fn factor(
    path: &Path,
    warnings: &mut Vec<String>,
    what: &dyn Fn() -> String,
    value: f32,
    range: RangeInclusive<f32>,
) -> Result<f32> {
    if !value.is_finite() {
        return Err(Error::input(
            path,
            format!(
                "{} is {value}, not a finite number (NaN, or beyond f32's ±3.4e38)",
                what()
            ),
        ));
    }
    let clamped = value.clamp(*range.start(), *range.end());
    if clamped != value {
        warnings.push(format!(
            "{} is {value}, outside {}..={}; clamped to {clamped}",
            what(),
            range.start(),
            range.end()
        ));
    }
    Ok(clamped)
}

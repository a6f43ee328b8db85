//! Reading a source glTF (.gltf with external or data-URI buffers, or .glb) as JSON plus the
//! bytes of its buffers, and fetching the bytes behind a URI: the `gltf` crate reads them, as
//! it does for the scene loader.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use serde_json::Value;

use super::OutputError;

/// A source asset: its JSON, untouched, and the bytes of each of its buffers.
pub(super) struct SourceGltf {
    /// The file it was read from, for errors and for resolving relative URIs.
    pub path: PathBuf,
    /// The glTF JSON as written, unknown extensions and extras included.
    pub json: Value,
    /// `buffers[i]` holds at least `json.buffers[i].byteLength` bytes.
    pub buffers: Vec<Vec<u8>>,
}

impl SourceGltf {
    /// Reads `path` (.gltf or .glb, told apart by the GLB magic), checks it with the `gltf`
    /// crate's validation, and loads every buffer: the GLB binary chunk, data URIs, and files
    /// relative to `path`'s folder.
    pub fn load(path: &Path) -> Result<Self, OutputError> {
        let bytes = std::fs::read(path).map_err(|source| OutputError::io(path, source))?;
        let gltf_error = |source| OutputError::Gltf {
            path: path.to_owned(),
            source,
        };
        let gltf::Gltf { document, mut blob } =
            gltf::Gltf::from_slice(&bytes).map_err(gltf_error)?;
        let json_bytes = if bytes.starts_with(b"glTF") {
            gltf::Glb::from_slice(&bytes).map_err(gltf_error)?.json
        } else {
            Cow::Borrowed(&bytes[..])
        };
        let json: Value =
            serde_json::from_slice(&json_bytes).map_err(|source| OutputError::Json {
                path: path.to_owned(),
                source,
            })?;
        let mut source = Self {
            path: path.to_owned(),
            json,
            buffers: Vec::new(),
        };
        for buffer in document.buffers() {
            let data = gltf::buffer::Data::from_source_and_blob(
                buffer.source(),
                Some(source.folder()),
                &mut blob,
            )
            .map_err(gltf_error)?;
            if data.len() < buffer.length() {
                return Err(source.invalid(format!(
                    "buffer {} has {} bytes, byteLength says {}",
                    buffer.index(),
                    data.len(),
                    buffer.length()
                )));
            }
            source.buffers.push(data.0);
        }
        Ok(source)
    }

    /// The folder relative URIs are resolved against.
    fn folder(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new(""))
    }

    /// The bytes behind `uri` (a `data:` URI, or a percent-encoded path relative to the
    /// source's folder), read as the `gltf` crate reads buffers: zero-padded to a multiple of
    /// 4 bytes, which image decoders ignore.
    pub fn fetch_uri(&self, uri: &str) -> Result<Vec<u8>, OutputError> {
        gltf::buffer::Data::from_source_and_blob(
            gltf::buffer::Source::Uri(uri),
            Some(self.folder()),
            &mut None,
        )
        .map(|data| data.0)
        .map_err(|source| OutputError::Gltf {
            path: self.path.clone(),
            source,
        })
    }

    /// An [`OutputError::InvalidGltf`] about this source.
    pub fn invalid(&self, what: String) -> OutputError {
        OutputError::InvalidGltf {
            path: self.path.clone(),
            what,
        }
    }

    /// The array `json[key]`, empty when absent.
    pub fn array(&self, key: &str) -> &[Value] {
        array(&self.json, key)
    }
}

/// `value[key]` as an array, empty when absent or not an array.
pub(super) fn array<'a>(value: &'a Value, key: &str) -> &'a [Value] {
    value
        .get(key)
        .and_then(Value::as_array)
        .map(Vec::as_slice)
        .unwrap_or_default()
}

/// `value[key]` as an index, `None` when absent or not a non-negative integer.
pub(super) fn index(value: &Value, key: &str) -> Option<usize> {
    value.get(key).and_then(Value::as_u64).map(|i| i as usize)
}

//! Reading a source glTF (.gltf with external or data-URI buffers, or .glb) as JSON plus the
//! bytes of its buffers, and fetching the bytes behind a URI.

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
        let bytes = std::fs::read(path).map_err(|source| OutputError::Io {
            path: path.to_owned(),
            source,
        })?;
        let gltf_error = |source| OutputError::Gltf {
            path: path.to_owned(),
            source,
        };
        gltf::Gltf::from_slice(&bytes).map_err(gltf_error)?;
        let (json_bytes, mut bin) = if bytes.starts_with(b"glTF") {
            let glb = gltf::Glb::from_slice(&bytes).map_err(gltf_error)?;
            (glb.json.into_owned(), glb.bin.map(Cow::into_owned))
        } else {
            (bytes, None)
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
        let buffers = source
            .json
            .get("buffers")
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default();
        for (i, buffer) in buffers.iter().enumerate() {
            let data = match buffer.get("uri").and_then(Value::as_str) {
                Some(uri) => source.fetch_uri(uri)?.0,
                None => bin.take().ok_or_else(|| {
                    source.invalid(format!(
                        "buffer {i} has no uri and there is no GLB binary chunk"
                    ))
                })?,
            };
            let byte_length = buffer
                .get("byteLength")
                .and_then(Value::as_u64)
                .unwrap_or(0) as usize;
            if data.len() < byte_length {
                return Err(source.invalid(format!(
                    "buffer {i} has {} bytes, byteLength says {byte_length}",
                    data.len()
                )));
            }
            source.buffers.push(data);
        }
        Ok(source)
    }

    /// The bytes behind `uri` and the MIME type a data URI declares: a `data:` URI (base64 or
    /// percent-encoded), or a percent-encoded path relative to the source's folder.
    pub fn fetch_uri(&self, uri: &str) -> Result<(Vec<u8>, Option<String>), OutputError> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (header, data) = rest
                .split_once(',')
                .ok_or_else(|| self.invalid("a data URI has no ','".to_owned()))?;
            let (mime, bytes) = match header.strip_suffix(";base64") {
                Some(mime) => (
                    mime,
                    base64::decode(data)
                        .map_err(|e| self.invalid(format!("a data URI has invalid base64: {e}")))?,
                ),
                None => (header, percent_decode(data)),
            };
            let mime = mime.split(';').next().unwrap_or_default();
            return Ok((bytes, (!mime.is_empty()).then(|| mime.to_owned())));
        }
        let relative = String::from_utf8_lossy(&percent_decode(uri)).into_owned();
        let file = self.path.parent().unwrap_or(Path::new("")).join(relative);
        let bytes =
            std::fs::read(&file).map_err(|source| OutputError::Io { path: file, source })?;
        Ok((bytes, None))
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

/// Decodes `%XX` escapes (RFC 3986); malformed escapes are kept as they are.
fn percent_decode(text: &str) -> Vec<u8> {
    let raw = text.as_bytes();
    let mut bytes = Vec::with_capacity(raw.len());
    let mut i = 0;
    while i < raw.len() {
        let escaped = (raw[i] == b'%')
            .then(|| raw.get(i + 1..i + 3))
            .flatten()
            .and_then(|hex| std::str::from_utf8(hex).ok())
            .and_then(|hex| u8::from_str_radix(hex, 16).ok());
        match escaped {
            Some(byte) => {
                bytes.push(byte);
                i += 3;
            }
            None => {
                bytes.push(raw[i]);
                i += 1;
            }
        }
    }
    bytes
}

//! The GLB container: the finished JSON and the binary chunk as one binary glTF file, written
//! by the `gltf` crate's [`gltf::Glb`] (version 2, the JSON chunk padded with spaces and the
//! binary chunk with zeros to 4 bytes).

use std::borrow::Cow;

use serde_json::{json, Value};

use super::rewrite::Rewrite;
use crate::output::OutputError;

/// Bytes of the GLB header (magic, version, length) and of each chunk header (length, type).
const GLB_HEADER: usize = 12;
const CHUNK_HEADER: usize = 8;

impl Rewrite<'_> {
    /// Completes the JSON (accessors, buffer views, the one buffer, the generator) and
    /// serialises it with the binary chunk as a GLB.
    ///
    /// Fails when the file would exceed the 4 GiB a GLB header can describe.
    pub(super) fn into_glb(mut self) -> Result<Vec<u8>, OutputError> {
        // Padded here, not by `Glb`, so that the buffer's byteLength is the chunk's length.
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.json["accessors"] = Value::Array(std::mem::take(&mut self.accessors));
        self.json["bufferViews"] = Value::Array(std::mem::take(&mut self.views));
        self.json["buffers"] = json!([{ "byteLength": self.bin.len() }]);
        self.json["asset"]["generator"] = json!("kiln");
        let json_chunk = serde_json::to_vec(&self.json).map_err(|source| OutputError::Json {
            path: self.source.path.clone(),
            source,
        })?;
        let total = GLB_HEADER
            + CHUNK_HEADER
            + json_chunk.len().next_multiple_of(4)
            + CHUNK_HEADER
            + self.bin.len();
        let length = u32::try_from(total).map_err(|_| {
            self.source
                .invalid("the output exceeds the GLB's 4 GiB".into())
        })?;
        let glb = gltf::Glb {
            header: gltf::binary::Header {
                magic: *b"glTF",
                version: 2,
                length,
            },
            json: Cow::Owned(json_chunk),
            bin: Some(Cow::Owned(self.bin)),
        };
        let bytes = glb.to_vec().expect("writing into a Vec cannot fail");
        debug_assert_eq!(bytes.len(), total);
        Ok(bytes)
    }
}

//! `report.json`: what a bake did, for people and for `compare`.

use std::path::Path;

use serde::Serialize;

use super::png::write_file;
use super::OutputError;

/// Writes `report` as pretty-printed JSON (two-space indent) with a trailing newline.
pub fn write_report<T: Serialize + ?Sized>(path: &Path, report: &T) -> Result<(), OutputError> {
    let mut text = serde_json::to_string_pretty(report).map_err(|source| OutputError::Json {
        path: path.to_owned(),
        source,
    })?;
    text.push('\n');
    write_file(path, text.as_bytes())
}

//! An output folder that appears whole or not at all.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::OutputError;

/// A temporary sibling of the final output folder, which the stages write into and which
/// [`OutputDir::commit`] renames into place.
///
/// For `baked/cornell-box` the temporary folder is `baked/.cornell-box.tmp-<pid>`. Dropping an
/// `OutputDir` without committing it removes the temporary folder, so an error (bad input, a
/// failed stage) leaves neither half-written output nor a changed old one. An interrupted
/// process removes its folders through [`remove_unfinished`] (the CLI calls it on Ctrl-C and
/// SIGTERM); one that was killed outright leaves its folder, which the next bake to the same
/// output removes once no process of that id is running.
#[derive(Debug)]
pub struct OutputDir {
    /// Where the folder ends up.
    final_path: PathBuf,
    /// Where the stages write until the commit.
    temporary_path: PathBuf,
    /// Set by `commit`, so that drop keeps the folder.
    committed: bool,
}

impl OutputDir {
    /// Creates the temporary folder beside `final_path` (creating `final_path`'s parent folders
    /// too), replacing a stale temporary folder of the same process id.
    ///
    /// Fails when `final_path` has no file name (`/`, `..`) or a folder cannot be created.
    pub fn create(final_path: &Path) -> Result<Self, OutputError> {
        let name = final_path
            .file_name()
            .ok_or_else(|| OutputError::Io {
                path: final_path.to_owned(),
                source: std::io::Error::new(
                    std::io::ErrorKind::InvalidInput,
                    "output folder has no name",
                ),
            })?
            .to_string_lossy()
            .into_owned();
        let parent = match final_path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_owned(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent).map_err(|source| io_error(&parent, source))?;
        remove_stale(&parent, &name);
        let temporary_path = parent.join(format!(".{name}.tmp-{}", std::process::id()));
        if temporary_path.exists() {
            fs::remove_dir_all(&temporary_path)
                .map_err(|source| io_error(&temporary_path, source))?;
        }
        fs::create_dir(&temporary_path).map_err(|source| io_error(&temporary_path, source))?;
        unfinished().push(temporary_path.clone());
        Ok(Self {
            final_path: final_path.to_owned(),
            temporary_path,
            committed: false,
        })
    }

    /// The temporary folder to write into until the commit.
    pub fn path(&self) -> &Path {
        &self.temporary_path
    }

    /// `self.path().join(name)`: where a stage writes its file `name`.
    pub fn join(&self, name: impl AsRef<Path>) -> PathBuf {
        self.temporary_path.join(name)
    }

    /// The final folder this one becomes on commit.
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// Moves the temporary folder to the final path and returns that path.
    ///
    /// An existing folder (or file) at the final path is first renamed aside to
    /// `.<name>.old-<pid>`, then removed once the new folder is in place; should the second
    /// rename fail, the old folder is put back.
    pub fn commit(mut self) -> Result<PathBuf, OutputError> {
        let aside = self.temporary_path.with_file_name(format!(
            ".{}.old-{}",
            self.final_path
                .file_name()
                .unwrap_or_default()
                .to_string_lossy(),
            std::process::id()
        ));
        let replacing = fs::symlink_metadata(&self.final_path).is_ok();
        if replacing {
            remove_any(&aside).map_err(|source| io_error(&aside, source))?;
            fs::rename(&self.final_path, &aside)
                .map_err(|source| io_error(&self.final_path, source))?;
        }
        if let Err(source) = fs::rename(&self.temporary_path, &self.final_path) {
            if replacing {
                // Best effort: put the old output back; the error reported is the first one.
                let _ = fs::rename(&aside, &self.final_path);
            }
            return Err(io_error(&self.final_path, source));
        }
        self.committed = true;
        unfinished().retain(|p| p != &self.temporary_path);
        if replacing {
            remove_any(&aside).map_err(|source| io_error(&aside, source))?;
        }
        Ok(self.final_path.clone())
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            // Nothing to report to from drop; a leftover folder is hidden and named by pid.
            let _ = fs::remove_dir_all(&self.temporary_path);
            unfinished().retain(|p| p != &self.temporary_path);
        }
    }
}

/// Temporary folders of this process not yet committed or dropped.
static UNFINISHED: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn unfinished() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    UNFINISHED
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Removes every temporary output folder of this process that is not yet committed: for an
/// interrupt handler, just before the process exits. Best effort, errors are ignored.
pub fn remove_unfinished() {
    for path in unfinished().drain(..) {
        let _ = fs::remove_dir_all(&path);
    }
}

/// Removes `parent/.<name>.tmp-<pid>` folders left by kiln processes that no longer run (a bake
/// killed outright). Only where the system lists its processes in `/proc`; best effort.
fn remove_stale(parent: &Path, name: &str) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let prefix = format!(".{name}.tmp-");
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(pid) = file_name
            .to_str()
            .and_then(|n| n.strip_prefix(&prefix))
            .and_then(|pid| pid.parse::<u32>().ok())
        else {
            continue;
        };
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if is_dir && pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists() {
            let _ = fs::remove_dir_all(entry.path());
        }
    }
}

/// What lies at the path an output folder is to replace.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Occupant {
    /// Nothing, or an empty folder: nothing to lose.
    Nothing,
    /// A folder that kiln baked: its `report.json` has kiln's `scene` and `atlas` fields.
    KilnBake,
    /// One shard of a bake (`kiln bake --shard`): its `shard.json` has kiln's `shard` and
    /// `key` fields.
    KilnShard,
    /// A folder with other content.
    ForeignFolder,
    /// A file (or a link, or anything else that is not a folder).
    File,
}

/// What [`OutputDir::commit`] would replace at `path`, so that a caller can refuse to replace
/// what kiln did not write.
pub fn occupant(path: &Path) -> std::io::Result<Occupant> {
    let meta = match fs::symlink_metadata(path) {
        Ok(meta) => meta,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Occupant::Nothing),
        Err(e) => return Err(e),
    };
    if !meta.is_dir() {
        return Ok(Occupant::File);
    }
    if fs::read_dir(path)?.next().is_none() {
        return Ok(Occupant::Nothing);
    }
    let json_of = |file: &str| {
        fs::read_to_string(path.join(file))
            .ok()
            .and_then(|text| serde_json::from_str::<serde_json::Value>(&text).ok())
    };
    if json_of("report.json").is_some_and(|r| r["scene"].is_string() && r["atlas"].is_object()) {
        return Ok(Occupant::KilnBake);
    }
    if json_of("shard.json").is_some_and(|m| m["shard"].is_object() && m["key"].is_string()) {
        return Ok(Occupant::KilnShard);
    }
    Ok(Occupant::ForeignFolder)
}

/// Removes a folder tree or a file at `path`; a missing path is fine.
fn remove_any(path: &Path) -> std::io::Result<()> {
    match fs::symlink_metadata(path) {
        Ok(meta) if meta.is_dir() => fs::remove_dir_all(path),
        Ok(_) => fs::remove_file(path),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

fn io_error(path: &Path, source: std::io::Error) -> OutputError {
    OutputError::Io {
        path: path.to_owned(),
        source,
    }
}

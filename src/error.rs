//! Typed errors. Bad input names the file and, where there is one, the node, mesh or accessor
//! that is wrong; the CLI prints it on one line and exits with [`Error::exit_code`].

use crate::output::OutputError;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input scene (or another file the user named) cannot be used.
    #[error("{}: {message}", file.display())]
    Input { file: PathBuf, message: String },
    /// A file the user named (an EXR, a bake's report) cannot be read: `source` keeps the
    /// cause's type; the message names the file once.
    #[error("{}: cannot read: {}", file.display(), source.reason())]
    Unreadable {
        file: PathBuf,
        #[source]
        source: Box<OutputError>,
    },
    /// A command-line setting is out of its range, or would overwrite what kiln did not
    /// write: `flag` is the flag as the CLI spells it (`--patch-size`), `message` says what
    /// it must be and what it got.
    #[error("{flag} {message}")]
    Setting { flag: &'static str, message: String },
    /// Writing an output file failed. `path` is the file or folder as the user will find it
    /// (not the temporary folder a bake writes into); the message says it once, then the
    /// cause ([`OutputError::reason`]). `source` keeps the cause's type.
    #[error("{}: cannot write: {}", path.display(), source.reason())]
    Output {
        path: PathBuf,
        #[source]
        source: Box<OutputError>,
    },
}

impl Error {
    /// The input `file` cannot be used, for `message`; its control characters (a newline in a
    /// name or a version the file gives) are escaped, so that the error stays on one line.
    pub fn input(file: &Path, message: impl Into<String>) -> Error {
        let message = one_line(message.into());
        Error::Input {
            file: file.to_path_buf(),
            message,
        }
    }

    /// Reading `file` failed for `source`.
    pub fn unreadable(file: &Path, source: OutputError) -> Error {
        Error::Unreadable {
            file: file.to_path_buf(),
            source: Box::new(source),
        }
    }

    /// Writing `path` failed for `source`.
    pub fn output(path: &Path, source: OutputError) -> Error {
        Error::Output {
            path: path.to_path_buf(),
            source: Box::new(source),
        }
    }

    /// A file or folder operation on `path` failed.
    pub fn io(path: &Path, source: std::io::Error) -> Error {
        Error::output(path, OutputError::io(path, source))
    }

    /// This error with every path inside `from` said as the same path inside `to`: a bake
    /// writes into a temporary folder, but the user knows only the folder it becomes.
    pub fn with_folder(self, from: &Path, to: &Path) -> Error {
        match self {
            Error::Output { path, source } => Error::Output {
                path: path
                    .strip_prefix(from)
                    .map_or_else(|_| path.clone(), |rest| to.join(rest)),
                source,
            },
            other => other,
        }
    }

    pub fn setting(flag: &'static str, message: impl Into<String>) -> Error {
        Error::Setting {
            flag,
            message: message.into(),
        }
    }

    /// The process exit code for this error: 2 for bad input or a bad setting, 1 for anything
    /// else.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::Unreadable { .. } | Error::Setting { .. } => 2,
            Error::Output { .. } => 1,
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;

/// `text` with its control characters escaped (`\n` for a newline): a message that holds
/// strings from a file (names, versions, URIs) stays on one line.
pub fn one_line(text: String) -> String {
    if !text.contains(char::is_control) {
        return text;
    }
    let mut escaped = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if c.is_control() {
            escaped.extend(c.escape_default());
        } else {
            escaped.push(c);
        }
    }
    escaped
}

//! Typed errors. Bad input names the file and, where there is one, the node, mesh or accessor
//! that is wrong; the CLI prints it on one line and exits with [`Error::exit_code`].

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The input scene (or another file the user named) cannot be used.
    #[error("{}: {message}", file.display())]
    Input { file: PathBuf, message: String },
    /// A command-line setting is out of its range, or would overwrite what kiln did not
    /// write: `flag` is the flag as the CLI spells it (`--patch-size`), `message` says what
    /// it must be and what it got.
    #[error("{flag} {message}")]
    Setting { flag: &'static str, message: String },
    /// Writing an output file failed.
    #[error("{}: cannot write: {message}", path.display())]
    Output { path: PathBuf, message: String },
}

impl Error {
    pub fn input(file: &Path, message: impl Into<String>) -> Error {
        Error::Input {
            file: file.to_path_buf(),
            message: message.into(),
        }
    }

    pub fn output(path: &Path, message: impl std::fmt::Display) -> Error {
        Error::Output {
            path: path.to_path_buf(),
            message: message.to_string(),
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
            Error::Input { .. } | Error::Setting { .. } => 2,
            Error::Output { .. } => 1,
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;

//! The output directory of a command: refused when it exists and is not empty (unless
//! forced), created when it does not exist.

use std::path::{Path, PathBuf};

/// Why an output directory cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    /// The output directory exists and is not empty.
    #[error(
        "{}: output directory exists and is not empty; choose another or pass --force",
        .0.display()
    )]
    NotEmpty(PathBuf),
    /// The output path exists and is not a directory.
    #[error("{}: output path exists and is not a directory", .0.display())]
    NotADirectory(PathBuf),
    /// The directory cannot be read or created.
    #[error("{}: {source}", path.display())]
    Io {
        /// The directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// Refuses a non-empty `out` unless `force`, without touching anything.
pub fn check(out: &Path, force: bool) -> Result<(), OutDirError> {
    if out.exists() {
        if !out.is_dir() {
            return Err(OutDirError::NotADirectory(out.to_path_buf()));
        }
        let mut entries = std::fs::read_dir(out).map_err(|source| OutDirError::Io {
            path: out.to_path_buf(),
            source,
        })?;
        if entries.next().is_some() && !force {
            return Err(OutDirError::NotEmpty(out.to_path_buf()));
        }
    }
    Ok(())
}

/// [`check`], then creates `out` if it does not exist.
pub fn prepare(out: &Path, force: bool) -> Result<(), OutDirError> {
    check(out, force)?;
    std::fs::create_dir_all(out).map_err(|source| OutDirError::Io {
        path: out.to_path_buf(),
        source,
    })
}

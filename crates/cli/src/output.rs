//! A command's outputs: the directory, refused when it exists and is not empty (unless
//! forced) and created when it does not exist, and the errors of writing files into it.
//! Files are written atomically through `carve-io` ([`write_file`], [`create_file`]): a
//! temporary name in the same directory, synced, renamed when complete, so a failed or
//! interrupted command never leaves a truncated file under its final name.

use std::path::{Path, PathBuf};

/// Why an output directory or file cannot be used or written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The output directory exists and is not empty.
    #[error(
        "{}: output directory exists and is not empty; choose another or pass --force",
        .0.display()
    )]
    NotEmpty(PathBuf),
    /// The output path exists and is not a directory.
    #[error("{}: output path exists and is not a directory", .0.display())]
    NotADirectory(PathBuf),
    /// A directory cannot be read or created, or a file cannot be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The directory or file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// An output file could not be written (the error names it, the step and the cause);
    /// nothing was left under its name.
    #[error(transparent)]
    Write(#[from] carve_io::WriteError),
}

/// Writes `bytes` to `path` atomically.
pub fn write_file(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), OutputError> {
    Ok(carve_io::write_atomic(path, bytes)?)
}

/// Opens `path` for a streaming writer; it appears under its name only on
/// [`carve_io::AtomicFile::commit`].
pub fn create_file(path: &Path) -> Result<carve_io::AtomicFile, OutputError> {
    Ok(carve_io::AtomicFile::create(path)?)
}

/// Refuses a non-empty `out` unless `force`, without touching anything.
pub fn check(out: &Path, force: bool) -> Result<(), OutputError> {
    if out.exists() {
        if !out.is_dir() {
            return Err(OutputError::NotADirectory(out.to_path_buf()));
        }
        let mut entries = std::fs::read_dir(out).map_err(io_err(out))?;
        if entries.next().is_some() && !force {
            return Err(OutputError::NotEmpty(out.to_path_buf()));
        }
    }
    Ok(())
}

/// [`check`], then creates `out` if it does not exist.
pub fn prepare(out: &Path, force: bool) -> Result<(), OutputError> {
    check(out, force)?;
    std::fs::create_dir_all(out).map_err(io_err(out))
}

/// Maps an I/O error on `path` to [`OutputError::Io`].
pub fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

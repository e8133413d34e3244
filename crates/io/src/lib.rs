//! Atomic file output: every file goes to a temporary name in its own directory
//! (`.NAME.tmp-PID-N`), is synced, and is renamed onto its final name only when complete.
//! A reader therefore sees the old file, no file, or the whole new one; never a
//! truncated one. A failed or abandoned write removes its temporary file.
//!
//! Errors are typed ([`WriteError`]) and name the final file, the step that failed and
//! the cause as the operating system gave it (disk full, permission denied, ...).
//!
//! The reading side ([`read`]): a file's text with an error that names the file, RON
//! parsed with the file, line and column of an error (feature `ron`), the line of a
//! field, and range checks that name the field, its value and the valid range.
//!
//! Without features this crate depends on `thiserror` alone so that every carve crate,
//! the standalone DEM solver included, can use it; the `ron` feature (which the readers
//! of carve's RON files enable) adds `ron` and `serde` for `read::parse_ron`.

use std::fmt;
use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

pub mod hash;
pub mod mutate;
pub mod read;
pub mod runcache;

pub use hash::{fnv1a64, fnv1a64_extend, FNV1A64_OFFSET};
#[cfg(feature = "ron")]
pub use read::parse_ron;
pub use read::{
    check, check_interval, locate_field, location, read_text, ParseError, ReadError, Violation,
};

/// The step of an atomic write that failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Creating the temporary file next to the final one.
    Create,
    /// Writing bytes into the temporary file.
    Write,
    /// Syncing the temporary file to the disk.
    Sync,
    /// Renaming the temporary file onto the final name.
    Rename,
    /// Creating the parent directory of the final file.
    CreateDir,
}

impl fmt::Display for Step {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Step::Create => "creating its temporary file",
            Step::Write => "writing",
            Step::Sync => "syncing it to disk",
            Step::Rename => "renaming its temporary file onto it",
            Step::CreateDir => "creating its directory",
        })
    }
}

/// An atomic write that failed; the final file was left as it was before.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {}: {step} failed ({}): {source}", path.display(), cause(source))]
pub struct WriteError {
    /// The final file that was being written (not the temporary one).
    pub path: PathBuf,
    /// The step that failed.
    pub step: Step,
    /// The operating system's error.
    #[source]
    pub source: io::Error,
}

impl WriteError {
    /// True where the disk (or the user's quota) is full.
    pub fn is_disk_full(&self) -> bool {
        is_disk_full(&self.source)
    }
}

fn is_disk_full(e: &io::Error) -> bool {
    // ENOSPC (28) and EDQUOT (122 on Linux) on Unix; ERROR_DISK_FULL (112) on Windows.
    e.kind() == io::ErrorKind::StorageFull
        || e.kind() == io::ErrorKind::QuotaExceeded
        || matches!(e.raw_os_error(), Some(28) if cfg!(unix))
}

/// A short plain word for the common causes, so a user need not decode the OS message.
fn cause(e: &io::Error) -> &'static str {
    if is_disk_full(e) {
        "disk full"
    } else {
        match e.kind() {
            io::ErrorKind::PermissionDenied => "permission denied",
            io::ErrorKind::NotFound => "directory not found",
            io::ErrorKind::ReadOnlyFilesystem => "read-only file system",
            io::ErrorKind::AlreadyExists => "already exists",
            io::ErrorKind::IsADirectory => "is a directory",
            io::ErrorKind::NotADirectory => "not a directory",
            _ => "i/o error",
        }
    }
}

/// A fresh temporary name for `path`: `.NAME.tmp-PID-N` in the same directory (so the
/// rename never crosses a file system), `N` counting this process's writes, so two
/// threads writing the same file at once (two sweep points settling one bed) never
/// share a temporary file; the last rename wins with a whole file either way.
fn temp_path(path: &Path) -> PathBuf {
    static WRITES: AtomicU64 = AtomicU64::new(0);
    let n = WRITES.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}-{n}", std::process::id()))
}

/// True for a name [`AtomicFile`] gives its temporary files (`.NAME.tmp-PID-N`): what a
/// killed process leaves behind, never a finished output.
pub fn is_temp_name(name: &str) -> bool {
    name.starts_with('.')
        && name.rsplit_once(".tmp-").is_some_and(|(_, tail)| {
            let mut parts = tail.split('-');
            let ok = |p: Option<&str>| {
                p.is_some_and(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
            };
            ok(parts.next()) && ok(parts.next()) && parts.next().is_none()
        })
}

/// Writes `bytes` to `path` atomically: temporary file, `fsync`, rename. On error the
/// temporary file is removed and `path` keeps whatever it held before (or stays absent).
pub fn write_atomic(path: impl AsRef<Path>, bytes: impl AsRef<[u8]>) -> Result<(), WriteError> {
    let mut w = AtomicFile::create(path)?;
    w.write_all(bytes.as_ref())
        .map_err(|source| w.error(Step::Write, source))?;
    w.commit()
}

/// Like [`write_atomic`], creating `path`'s parent directories first.
pub fn write_atomic_in_new_dir(
    path: impl AsRef<Path>,
    bytes: impl AsRef<[u8]>,
) -> Result<(), WriteError> {
    let path = path.as_ref();
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| WriteError {
            path: path.to_path_buf(),
            step: Step::CreateDir,
            source,
        })?;
    }
    write_atomic(path, bytes)
}

/// A file being written under a temporary name; it appears under its final name only
/// on [`AtomicFile::commit`]. Dropped without a commit (an error, a panic, an early
/// return), it removes its temporary file and leaves the final name untouched.
///
/// Writes are buffered; implement streaming writers (CSV rows, STL facets) on it
/// through [`std::io::Write`].
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    file: Option<io::BufWriter<File>>,
}

impl AtomicFile {
    /// Creates the temporary file for `path` (its directory must exist).
    pub fn create(path: impl AsRef<Path>) -> Result<AtomicFile, WriteError> {
        let path = path.as_ref().to_path_buf();
        let tmp = temp_path(&path);
        // create_new: never truncate a file this name already has.
        let file = File::options()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|source| WriteError {
                path: path.clone(),
                step: Step::Create,
                source,
            })?;
        Ok(AtomicFile {
            path,
            tmp,
            file: Some(io::BufWriter::new(file)),
        })
    }

    /// The final file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// A typed error for this file from an i/o error at `step` (for writers that stream
    /// through [`std::io::Write`] and map its errors themselves).
    pub fn error(&self, step: Step, source: io::Error) -> WriteError {
        WriteError {
            path: self.path.clone(),
            step,
            source,
        }
    }

    /// Flushes, syncs and renames the temporary file onto the final name. On error the
    /// temporary file is removed and the final name is left as it was.
    pub fn commit(mut self) -> Result<(), WriteError> {
        let result = self.finish();
        if result.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        result
    }

    fn finish(&mut self) -> Result<(), WriteError> {
        let Some(buf) = self.file.take() else {
            return Ok(());
        };
        let file = buf
            .into_inner()
            .map_err(|e| self.error(Step::Write, e.into_error()))?;
        file.sync_all().map_err(|e| self.error(Step::Sync, e))?;
        drop(file);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| self.error(Step::Rename, e))?;
        // The rename is durable once the directory is synced; not every platform can
        // open a directory, so a failure here is not an error of the write.
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self.file.as_mut() {
            Some(f) => f.write(buf),
            None => Err(io::Error::other("write after commit")),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match self.file.as_mut() {
            Some(f) => f.flush(),
            None => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(f) = self.file.take() {
            drop(f);
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

impl fmt::Debug for AtomicFile {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("AtomicFile")
            .field("path", &self.path)
            .field("tmp", &self.tmp)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("carve-io-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_whole_file_and_leaves_no_temporary() {
        let d = scratch("whole");
        let p = d.join("out.csv");
        write_atomic(&p, b"a,b\n1,2\n").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"a,b\n1,2\n");
        write_atomic(&p, b"new\n").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new\n");
        assert_eq!(entries(&d), vec!["out.csv"]);
    }

    #[test]
    fn failed_create_names_the_file_and_leaves_nothing() {
        let d = scratch("blocked");
        // The "directory" is a plain file: the temporary file cannot be created in it.
        std::fs::write(d.join("out"), b"not a dir").unwrap();
        let p = d.join("out").join("summary.json");
        let e = write_atomic(&p, b"{}").unwrap_err();
        assert_eq!(e.step, Step::Create);
        assert!(e.to_string().contains("out/summary.json"), "{e}");
        assert_eq!(entries(&d), vec!["out"]);
    }

    #[test]
    fn temporary_names_are_fresh_and_recognised() {
        let p = Path::new("/x/timeseries.csv");
        let (a, b) = (temp_path(p), temp_path(p));
        assert_ne!(a, b);
        let name = a.file_name().unwrap().to_str().unwrap();
        assert!(name.starts_with(".timeseries.csv.tmp-"), "{name}");
        assert!(is_temp_name(name), "{name}");
        assert!(!is_temp_name("timeseries.csv"));
        assert!(!is_temp_name(".timeseries.csv.tmp-12"));
        assert!(!is_temp_name(".a.tmp-1-x"));
    }

    #[test]
    fn concurrent_writers_of_one_file_each_leave_a_whole_file() {
        let d = scratch("threads");
        let p = d.join("bed.bin");
        std::thread::scope(|s| {
            for i in 0..8u8 {
                let p = &p;
                s.spawn(move || write_atomic(p, vec![i; 1 << 16]).unwrap());
            }
        });
        let got = std::fs::read(&p).unwrap();
        assert_eq!(got.len(), 1 << 16);
        assert!(got.iter().all(|&b| b == got[0]));
        assert_eq!(entries(&d), vec!["bed.bin"]);
    }

    #[test]
    fn failed_rename_keeps_the_old_file_and_removes_the_temporary() {
        let d = scratch("rename");
        // The final name is a non-empty directory: the rename fails after the write.
        let p = d.join("out.csv");
        std::fs::create_dir(&p).unwrap();
        std::fs::write(p.join("keep"), b"x").unwrap();
        let e = write_atomic(&p, b"data").unwrap_err();
        assert_eq!(e.step, Step::Rename);
        assert!(e.to_string().contains("out.csv"), "{e}");
        assert!(p.join("keep").is_file());
        assert_eq!(entries(&d), vec!["out.csv"]);
    }

    #[test]
    fn dropped_stream_leaves_no_file() {
        let d = scratch("drop");
        let p = d.join("timeseries.csv");
        {
            let mut w = AtomicFile::create(&p).unwrap();
            writeln!(w, "t,x").unwrap();
            writeln!(w, "0.0,1.").unwrap();
            // dropped without commit: an error part-way through the rows
        }
        assert!(!p.exists());
        assert!(entries(&d).is_empty(), "{:?}", entries(&d));
        let mut w = AtomicFile::create(&p).unwrap();
        writeln!(w, "t,x").unwrap();
        w.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,x\n");
    }

    #[test]
    fn missing_directory_is_named_and_new_dir_variant_creates_it() {
        let d = scratch("newdir");
        let p = d.join("a").join("b.json");
        let e = write_atomic(&p, b"1").unwrap_err();
        assert!(e.to_string().contains("b.json"), "{e}");
        assert!(e.to_string().contains("directory not found"), "{e}");
        write_atomic_in_new_dir(&p, b"1").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"1");
    }

    #[test]
    fn disk_full_is_said_plainly() {
        let e = WriteError {
            path: PathBuf::from("/x/out.bin"),
            step: Step::Write,
            source: io::Error::from_raw_os_error(28),
        };
        assert!(e.is_disk_full());
        assert!(e.to_string().contains("disk full"), "{e}");
        assert!(e.to_string().contains("/x/out.bin"), "{e}");
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn real_enospc_is_recognised() {
        // /dev/full fails every write with ENOSPC: the real error is recognised.
        if let Ok(mut f) = File::options().write(true).open("/dev/full") {
            let e = f.write_all(&[0u8; 1 << 16]).unwrap_err();
            assert!(is_disk_full(&e), "{e:?}");
        }
    }
}

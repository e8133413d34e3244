//! Finished forward runs on disk, so that a re-run of a diagnosis (another option, a
//! report rewritten, the same case after an interruption) does not simulate again
//! (`docs/diagnosis.md`, "Time").
//!
//! One file per run, `run-<hash>.bin` in the cache folder (by default `.carve/runs`,
//! relative to the working directory, next to the settled beds' `.carve/beds`). The
//! file is named by a 64-bit FNV-1a hash of the run's key and holds the key's whole
//! text, so a hash collision or a file of other inputs is detected and never used. The
//! key is everything that changes the observed channels:
//!
//! - [`FORMAT`], this file layout's and the observation code's version;
//! - the build: a hash of the running executable's bytes, so a rebuilt solver (or any
//!   other code change) never reads a run an older build made;
//! - the resolved scenario (every field, with the candidate's changes applied, its
//!   board path replaced by the board file's text and a DEM material file's path by
//!   its text);
//! - the measurement flaws, the rig's rates, the time grid and the observation options.
//!
//! The files' layout, the atomic write and the checks on reading are the shared run
//! cache's ([`carve_io::runcache`], also used by `carve validate` and `carve
//! calibrate`): a crash never leaves a half-written run under the real name; a
//! truncated or corrupt file (checksum) is ignored and rewritten. A failed candidate run is cached with its reason, so a re-run
//! reports the same failure without simulating it.

use std::path::{Path, PathBuf};

use carve_io::runcache::{Reader, Writer};

use crate::channels::{Series, N_CHANNELS};

/// Version of the cache files and of what a run's channels are made from: bump it when
/// the observation pipeline or the file layout changes.
pub const FORMAT: &str = "carve-diagnose-run/1";

/// The default cache folder, relative to the working directory.
pub const DEFAULT_DIR: &str = carve_io::runcache::DEFAULT_DIR;

/// A hash of the running executable's bytes ([`carve_io::runcache::build_id`]).
pub fn build_id() -> String {
    carve_io::runcache::build_id()
}

/// What a cache file holds: the run's channels, or the reason the run failed.
#[derive(Debug, Clone, PartialEq)]
pub enum Cached {
    /// The observed channels of a finished run.
    Run(Series),
    /// The candidate run failed; the words the report gives.
    Failed(String),
}

/// The diagnosis's run cache in one folder (files `run-<hash>.bin`, the layout of
/// [`carve_io::runcache`]).
#[derive(Debug, Clone)]
pub struct RunCache {
    inner: carve_io::runcache::RunCache,
}

impl RunCache {
    /// The cache in `dir` (created when the first run is stored).
    pub fn new(dir: &Path) -> Self {
        Self {
            inner: carve_io::runcache::RunCache::new(dir, "run"),
        }
    }

    /// The cache folder.
    pub fn dir(&self) -> &Path {
        self.inner.dir()
    }

    /// The file of a key.
    pub fn path_for(&self, key: &str) -> PathBuf {
        self.inner.path_for(key)
    }

    /// The cached entry of `key`, if a valid file for exactly this key exists.
    pub fn load(&self, key: &str) -> Option<Cached> {
        decode(&self.inner.load(key)?)
    }

    /// Stores an entry under `key`, atomically (`carve_io::write_atomic`: a temporary
    /// file, synced, then renamed), creating the folder. Failing to write is not an
    /// error of the diagnosis: the run is simply not cached.
    pub fn store(&self, key: &str, entry: &Cached) -> Result<(), carve_io::WriteError> {
        self.inner.store(key, &encode(entry))
    }
}

fn encode(entry: &Cached) -> Vec<u8> {
    let mut w = Writer::default();
    match entry {
        Cached::Run(s) => {
            w.u8(0);
            w.u64(s.grid.len() as u64);
            w.u64(s.values.len() as u64);
            for &x in s.grid.iter().chain(s.values.iter().flatten()) {
                w.f64(x);
            }
        }
        Cached::Failed(why) => {
            w.u8(1);
            w.str(why);
        }
    }
    w.0
}

fn decode(body: &[u8]) -> Option<Cached> {
    let mut r = Reader::new(body);
    let entry = match r.u8()? {
        0 => {
            let g = usize::try_from(r.u64()?).ok()?;
            let c = usize::try_from(r.u64()?).ok()?;
            if c != N_CHANNELS || r.rest().len() != 8usize.checked_mul(g)?.checked_mul(c + 1)? {
                return None;
            }
            let mut f = || r.f64();
            let grid = (0..g).map(|_| f()).collect::<Option<Vec<f64>>>()?;
            let values = (0..c)
                .map(|_| (0..g).map(|_| f()).collect::<Option<Vec<f64>>>())
                .collect::<Option<Vec<Vec<f64>>>>()?;
            Cached::Run(Series { grid, values })
        }
        1 => Cached::Failed(r.str()?),
        _ => return None,
    };
    r.is_empty().then_some(entry)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series() -> Series {
        let grid = vec![0.0, 0.01, 0.02];
        let mut values = vec![vec![f64::NAN; 3]; N_CHANNELS];
        values[0] = vec![0.0, 1e-3, -2.5e-3];
        values[4] = vec![1.0, f64::INFINITY, 3.0];
        Series { grid, values }
    }

    /// A stored run comes back bit for bit (NaN included), only for its own key; a
    /// corrupt or truncated file is not used; a failure keeps its words.
    #[test]
    fn a_run_round_trips_and_a_bad_file_is_never_used() {
        let dir = std::env::temp_dir().join(format!("carve-runcache-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let c = RunCache::new(&dir);
        assert_eq!(c.load("k1"), None);
        c.store("k1", &Cached::Run(series())).unwrap();
        let Some(Cached::Run(s)) = c.load("k1") else {
            panic!("stored run not loaded")
        };
        let bits = |s: &Series| -> Vec<u64> {
            s.grid
                .iter()
                .chain(s.values.iter().flatten())
                .map(|x| x.to_bits())
                .collect()
        };
        assert_eq!(bits(&s), bits(&series()));
        assert_eq!(c.load("k2"), None);
        // Another key's file under this key's name (a hash collision) is refused.
        std::fs::copy(c.path_for("k1"), c.path_for("k2")).unwrap();
        assert_eq!(c.load("k2"), None);
        // One flipped byte, or a cut file, is refused.
        let p = c.path_for("k1");
        let mut b = std::fs::read(&p).unwrap();
        let last = b.len() - 1;
        b[last] ^= 1;
        std::fs::write(&p, &b).unwrap();
        assert_eq!(c.load("k1"), None);
        std::fs::write(&p, &b[..b.len() / 2]).unwrap();
        assert_eq!(c.load("k1"), None);
        c.store("k3", &Cached::Failed("diverged".into())).unwrap();
        assert_eq!(c.load("k3"), Some(Cached::Failed("diverged".into())));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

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
//! A file is written atomically (`carve_io::write_atomic`: a temporary name, synced,
//! renamed), so a crash never leaves a half-written run under the real name; a truncated or corrupt file (checksum) is
//! ignored and rewritten. A failed candidate run is cached with its reason, so a re-run
//! reports the same failure without simulating it.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::channels::{Series, N_CHANNELS};

/// Version of the cache files and of what a run's channels are made from: bump it when
/// the observation pipeline or the file layout changes.
pub const FORMAT: &str = "carve-diagnose-run/1";

/// The default cache folder, relative to the working directory.
pub const DEFAULT_DIR: &str = ".carve/runs";

const MAGIC: &[u8; 8] = b"CARVERUN";

/// A hash of the running executable's bytes (0 when it cannot be read: the cache then
/// still separates formats, and the build is named "unknown" in the key).
pub fn build_id() -> String {
    static ID: OnceLock<String> = OnceLock::new();
    ID.get_or_init(|| {
        std::env::current_exe()
            .and_then(std::fs::read)
            .map(|b| format!("{:016x}-{}", carve_io::fnv1a64(&b), b.len()))
            .unwrap_or_else(|_| "unknown".into())
    })
    .clone()
}

/// What a cache file holds: the run's channels, or the reason the run failed.
#[derive(Debug, Clone, PartialEq)]
pub enum Cached {
    /// The observed channels of a finished run.
    Run(Series),
    /// The candidate run failed; the words the report gives.
    Failed(String),
}

/// The run cache in one folder.
#[derive(Debug, Clone)]
pub struct RunCache {
    dir: PathBuf,
}

impl RunCache {
    /// The cache in `dir` (created when the first run is stored).
    pub fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
        }
    }

    /// The cache folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file of a key.
    pub fn path_for(&self, key: &str) -> PathBuf {
        self.dir.join(format!(
            "run-{:016x}.bin",
            carve_io::fnv1a64(key.as_bytes())
        ))
    }

    /// The cached entry of `key`, if a valid file for exactly this key exists.
    pub fn load(&self, key: &str) -> Option<Cached> {
        let bytes = std::fs::read(self.path_for(key)).ok()?;
        decode(&bytes, key)
    }

    /// Stores an entry under `key`, atomically (`carve_io::write_atomic`: a temporary
    /// file, synced, then renamed), creating the folder. Failing to write is not an
    /// error of the diagnosis: the run is simply not cached.
    pub fn store(&self, key: &str, entry: &Cached) -> Result<(), carve_io::WriteError> {
        carve_io::write_atomic_in_new_dir(self.path_for(key), encode(key, entry))
    }
}

fn encode(key: &str, entry: &Cached) -> Vec<u8> {
    let mut payload = Vec::new();
    let put = |v: &mut Vec<u8>, x: u64| v.extend_from_slice(&x.to_le_bytes());
    put(&mut payload, key.len() as u64);
    payload.extend_from_slice(key.as_bytes());
    match entry {
        Cached::Run(s) => {
            payload.push(0);
            put(&mut payload, s.grid.len() as u64);
            put(&mut payload, s.values.len() as u64);
            for x in s.grid.iter().chain(s.values.iter().flatten()) {
                put(&mut payload, x.to_bits());
            }
        }
        Cached::Failed(why) => {
            payload.push(1);
            put(&mut payload, why.len() as u64);
            payload.extend_from_slice(why.as_bytes());
        }
    }
    let mut out = Vec::with_capacity(payload.len() + 24);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&carve_io::fnv1a64(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

struct Reader<'a> {
    b: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.b.len() < n {
            return None;
        }
        let (a, rest) = self.b.split_at(n);
        self.b = rest;
        Some(a)
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn len(&mut self) -> Option<usize> {
        usize::try_from(self.u64()?).ok()
    }
}

fn decode(bytes: &[u8], key: &str) -> Option<Cached> {
    let mut r = Reader { b: bytes };
    if r.take(8)? != MAGIC {
        return None;
    }
    let n = r.len()?;
    let sum = r.u64()?;
    let payload = r.take(n)?;
    if !r.b.is_empty() || carve_io::fnv1a64(payload) != sum {
        return None;
    }
    let mut r = Reader { b: payload };
    let k = r.len()?;
    if r.take(k)? != key.as_bytes() {
        return None;
    }
    let entry = match r.take(1)?[0] {
        0 => {
            let g = r.len()?;
            let c = r.len()?;
            if c != N_CHANNELS || r.b.len() != 8 * g * (c + 1) {
                return None;
            }
            let mut f = || r.u64().map(f64::from_bits);
            let grid = (0..g).map(|_| f()).collect::<Option<Vec<f64>>>()?;
            let values = (0..c)
                .map(|_| (0..g).map(|_| f()).collect::<Option<Vec<f64>>>())
                .collect::<Option<Vec<Vec<f64>>>>()?;
            Cached::Run(Series { grid, values })
        }
        1 => {
            let w = r.len()?;
            Cached::Failed(String::from_utf8(r.take(w)?.to_vec()).ok()?)
        }
        _ => return None,
    };
    Some(entry)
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

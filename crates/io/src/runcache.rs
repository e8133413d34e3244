//! Finished forward runs on disk, shared by the diagnosis, the validation and the
//! calibration (`docs/outputs.md`, "Run caches"): a re-run of the same job takes every
//! run it already made from the cache instead of simulating it again.
//!
//! One file per run, `<prefix>-<hash>.bin` in the cache folder (by default
//! [`DEFAULT_DIR`], `.carve/runs`, next to the settled beds' `.carve/beds`). The file is
//! named by a 64-bit FNV-1a hash of the run's key and holds the key's whole text, which
//! is compared on loading, so a hash collision or a file of other inputs is detected and
//! never used. What the key holds is the caller's: everything that changes the run's
//! result, with a format version and the build ([`build_id`]) first.
//!
//! Layout (little-endian): the magic `CARVERUN`, the payload's length (u64), its FNV-1a
//! 64 checksum (u64), then the payload: the key's length (u64) and text, and the body
//! (the caller's encoding of the result, for example with [`Writer`]). A file is written
//! atomically ([`crate::write_atomic_in_new_dir`]: a temporary name, synced, renamed),
//! so a crash never leaves a half-written run under its name; a truncated or altered
//! file (length, checksum) is ignored and written again after the run.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

use crate::{fnv1a64, WriteError};

/// The default cache folder (relative: the diagnosis takes it from the working
/// directory, `carve validate` and `carve calibrate` from the shipped data root).
pub const DEFAULT_DIR: &str = ".carve/runs";

const MAGIC: &[u8; 8] = b"CARVERUN";

/// A hash of the running executable's bytes and its length (`unknown` when it cannot
/// be read: the key then still separates formats). Put in every key, so that a rebuilt
/// solver (or any other code change) never reads a run an older build made.
pub fn build_id() -> String {
    static ID: OnceLock<String> = OnceLock::new();
    ID.get_or_init(|| {
        std::env::current_exe()
            .and_then(std::fs::read)
            .map(|b| format!("{:016x}-{}", fnv1a64(&b), b.len()))
            .unwrap_or_else(|_| "unknown".into())
    })
    .clone()
}

/// A run cache in one folder, its files named `<prefix>-<hash>.bin`.
#[derive(Debug, Clone)]
pub struct RunCache {
    dir: PathBuf,
    prefix: &'static str,
}

impl RunCache {
    /// The cache in `dir` (created when the first run is stored), files named
    /// `<prefix>-<hash>.bin`.
    pub fn new(dir: &Path, prefix: &'static str) -> Self {
        Self {
            dir: dir.to_path_buf(),
            prefix,
        }
    }

    /// The cache folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file of a key.
    pub fn path_for(&self, key: &str) -> PathBuf {
        self.dir.join(format!(
            "{}-{:016x}.bin",
            self.prefix,
            fnv1a64(key.as_bytes())
        ))
    }

    /// The body stored under `key`, if a whole file for exactly this key exists.
    pub fn load(&self, key: &str) -> Option<Vec<u8>> {
        let bytes = std::fs::read(self.path_for(key)).ok()?;
        decode(&bytes, key).map(<[u8]>::to_vec)
    }

    /// Stores `body` under `key`, atomically, creating the folder. A caller treats a
    /// failure as a run not cached (it costs a simulation later, nothing else).
    pub fn store(&self, key: &str, body: &[u8]) -> Result<(), WriteError> {
        crate::write_atomic_in_new_dir(self.path_for(key), encode(key, body))
    }
}

/// A job's run cache, or none, with the counts of its runs simulated and taken from the
/// cache; shared by the job's parallel runs. Each job (validation, calibration) keeps its
/// own keys and bodies; this holds what they do alike.
#[derive(Debug, Default)]
pub struct CountedRuns {
    cache: Option<RunCache>,
    simulated: AtomicUsize,
    from_cache: AtomicUsize,
}

impl CountedRuns {
    /// Runs with the cache in `dir`, files named `<prefix>-<hash>.bin` (`None`: every run
    /// simulated, nothing read or written).
    pub fn new(dir: Option<&Path>, prefix: &'static str) -> Self {
        Self {
            cache: dir.map(|d| RunCache::new(d, prefix)),
            ..Self::default()
        }
    }

    /// The cache, if there is one.
    pub fn cache(&self) -> Option<&RunCache> {
        self.cache.as_ref()
    }

    /// Runs simulated so far.
    pub fn simulated(&self) -> usize {
        self.simulated.load(Ordering::Relaxed)
    }

    /// Runs taken from the cache so far.
    pub fn from_cache(&self) -> usize {
        self.from_cache.load(Ordering::Relaxed)
    }

    /// The key `make` builds, when there is a cache to look it up in.
    pub fn key(&self, make: impl FnOnce() -> String) -> Option<String> {
        self.cache.as_ref().map(|_| make())
    }

    /// The run stored under `key`, as `decode` reads its body, counted as taken from the
    /// cache; `None` without a cache or a key, or when no whole file for the key decodes.
    pub fn cached<T>(
        &self,
        key: Option<&str>,
        decode: impl FnOnce(&[u8]) -> Option<T>,
    ) -> Option<T> {
        let found = self
            .cache
            .as_ref()?
            .load(key?)
            .as_deref()
            .and_then(decode)?;
        self.from_cache.fetch_add(1, Ordering::Relaxed);
        Some(found)
    }

    /// Counts a run just simulated and stores its body (made by `body`) under `key` when
    /// there is a cache. Not being able to write the cache costs a run later, nothing
    /// else, so a failure is not reported.
    pub fn simulated_now(&self, key: Option<&str>, body: impl FnOnce() -> Vec<u8>) {
        self.simulated.fetch_add(1, Ordering::Relaxed);
        if let (Some(c), Some(k)) = (&self.cache, key) {
            let _ = c.store(k, &body());
        }
    }
}

fn encode(key: &str, body: &[u8]) -> Vec<u8> {
    let mut payload = Writer::default();
    payload.bytes(key.as_bytes());
    payload.0.extend_from_slice(body);
    let payload = payload.0;
    let mut out = Vec::with_capacity(payload.len() + 24);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a64(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

fn decode<'a>(bytes: &'a [u8], key: &str) -> Option<&'a [u8]> {
    let mut r = Reader::new(bytes);
    if r.take(8)? != MAGIC {
        return None;
    }
    let n = r.len()?;
    let sum = r.u64()?;
    let payload = r.take(n)?;
    if !r.is_empty() || fnv1a64(payload) != sum {
        return None;
    }
    let mut r = Reader::new(payload);
    if r.bytes()? != key.as_bytes() {
        return None;
    }
    Some(r.rest())
}

/// Builds a body: little-endian integers, `f64`s by their bits (NaN and the sign of
/// zero kept), length-prefixed byte strings.
#[derive(Debug, Default, Clone)]
pub struct Writer(pub Vec<u8>);

impl Writer {
    /// One byte.
    pub fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    /// A `u64`, little-endian.
    pub fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    /// An `f64` by its bits.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// A length (u64) and the bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.0.extend_from_slice(b);
    }
    /// A string as [`Writer::bytes`].
    pub fn str(&mut self, s: &str) {
        self.bytes(s.as_bytes());
    }
}

/// Reads a body written by [`Writer`]; every read is `None` past the end, so a short
/// or malformed body is refused, never a panic.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    b: &'a [u8],
}

impl<'a> Reader<'a> {
    /// A reader of `b`.
    pub fn new(b: &'a [u8]) -> Self {
        Self { b }
    }
    /// The next `n` bytes.
    pub fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.b.len() < n {
            return None;
        }
        let (a, rest) = self.b.split_at(n);
        self.b = rest;
        Some(a)
    }
    /// One byte.
    pub fn u8(&mut self) -> Option<u8> {
        Some(self.take(1)?[0])
    }
    /// A `u64`.
    pub fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    /// An `f64` from its bits.
    pub fn f64(&mut self) -> Option<f64> {
        self.u64().map(f64::from_bits)
    }
    /// A `u64` that fits a `usize` and is no larger than the bytes left divided by
    /// `each` (a count of items of at least `each` bytes; 1 for a byte length).
    pub fn count(&mut self, each: usize) -> Option<usize> {
        let n = usize::try_from(self.u64()?).ok()?;
        (n <= self.b.len() / each.max(1)).then_some(n)
    }
    /// A length, as [`Reader::count`] of bytes.
    pub fn len(&mut self) -> Option<usize> {
        self.count(1)
    }
    /// Bytes written by [`Writer::bytes`].
    pub fn bytes(&mut self) -> Option<&'a [u8]> {
        let n = self.len()?;
        self.take(n)
    }
    /// A string written by [`Writer::str`].
    pub fn str(&mut self) -> Option<String> {
        String::from_utf8(self.bytes()?.to_vec()).ok()
    }
    /// Whether every byte was read.
    pub fn is_empty(&self) -> bool {
        self.b.is_empty()
    }
    /// The bytes not read yet.
    pub fn rest(&self) -> &'a [u8] {
        self.b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stored body comes back byte for byte, only for its own key; another key's file
    /// under this key's name, a flipped byte or a cut file is never used.
    #[test]
    fn a_body_round_trips_and_a_bad_file_is_never_used() {
        let dir = std::env::temp_dir().join(format!("carve-io-runcache-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let c = RunCache::new(&dir, "t");
        assert_eq!(c.load("k1"), None);
        let mut w = Writer::default();
        w.f64(f64::NAN);
        w.f64(-0.0);
        w.str("yes");
        c.store("k1", &w.0).unwrap();
        let body = c.load("k1").expect("stored body");
        assert_eq!(body, w.0);
        let mut r = Reader::new(&body);
        assert!(r.f64().unwrap().is_nan());
        assert_eq!(r.f64().unwrap().to_bits(), (-0.0f64).to_bits());
        assert_eq!(r.str().as_deref(), Some("yes"));
        assert!(r.is_empty() && r.u8().is_none());
        assert!(c
            .path_for("k1")
            .file_name()
            .unwrap()
            .to_str()
            .unwrap()
            .starts_with("t-"));
        assert_eq!(c.load("k2"), None);
        std::fs::copy(c.path_for("k1"), c.path_for("k2")).unwrap();
        assert_eq!(c.load("k2"), None, "another key's file");
        let p = c.path_for("k1");
        let mut b = std::fs::read(&p).unwrap();
        let last = b.len() - 1;
        b[last] ^= 1;
        std::fs::write(&p, &b).unwrap();
        assert_eq!(c.load("k1"), None, "a flipped byte");
        std::fs::write(&p, &b[..b.len() / 2]).unwrap();
        assert_eq!(c.load("k1"), None, "a cut file");
        // A count larger than the bytes left is refused before anything is allocated.
        let mut w = Writer::default();
        w.u64(u64::MAX);
        assert_eq!(Reader::new(&w.0).count(8), None);
        let _ = std::fs::remove_dir_all(&dir);
    }
}

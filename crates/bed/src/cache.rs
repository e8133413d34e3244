//! Settled beds on disk: a binary file named and keyed by a hash of everything that made
//! the bed, with a checksum. A file from other inputs, truncated or corrupt is detected
//! and reported, never used.

use std::path::{Path, PathBuf};

use carve_dem::{TangentialState, WorldState};
use glam::DVec3;

const MAGIC: &[u8; 8] = b"CARVEBED";
const VERSION: u32 = 1;

/// 64-bit FNV-1a: small, stable across platforms and Rust versions (unlike `Hash`).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Why a cache file was not used.
#[derive(Debug, Clone, PartialEq)]
pub enum CacheMiss {
    /// No file for this key.
    Absent,
    /// A file exists but cannot be used; the reason says why.
    Unusable(String),
}

/// The cache file for `key` in `dir`.
pub fn path_for(dir: &Path, key: u64) -> PathBuf {
    dir.join(format!("bed-{key:016x}.bin"))
}

/// Writes `state` under `key` (to a temporary file first, then renamed, so a crash never
/// leaves a half-written bed under the real name).
pub fn save(path: &Path, key: u64, state: &WorldState) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let payload = encode(state);
    let mut out = Vec::with_capacity(payload.len() + 40);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&key.to_le_bytes());
    out.extend_from_slice(&(state.position.len() as u64).to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    // A temporary name of this process and call: two runs (or two sweep points in one
    // process) settling the same bed at once each write their own file, and the rename
    // makes one of the identical results the cache.
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = path.with_extension(format!("tmp.{}.{call}", std::process::id()));
    let written = std::fs::write(&tmp, &out).and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Reads the bed stored under `key` for `particles` particles.
pub fn load(path: &Path, key: u64, particles: usize) -> Result<WorldState, CacheMiss> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(CacheMiss::Absent),
        Err(e) => {
            return Err(CacheMiss::Unusable(format!(
                "cannot read {}: {e}",
                path.display()
            )))
        }
    };
    let bad = |why: String| CacheMiss::Unusable(format!("{}: {why}", path.display()));
    if bytes.len() < 44 || &bytes[..8] != MAGIC {
        return Err(bad("not a carve bed file (bad magic or too short)".into()));
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap_or([0; 4]));
    let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or([0; 8]));
    let version = u32_at(8);
    if version != VERSION {
        return Err(bad(format!(
            "format version {version}, this carve reads {VERSION}"
        )));
    }
    let file_key = u64_at(12);
    if file_key != key {
        return Err(bad(format!(
            "made from other inputs (key {file_key:016x}, expected {key:016x})"
        )));
    }
    let n = u64_at(20) as usize;
    if n != particles {
        return Err(bad(format!("holds {n} particles, the bed has {particles}")));
    }
    let len = u64_at(28) as usize;
    let sum = u64_at(36);
    let payload = &bytes[44..];
    if payload.len() != len {
        return Err(bad(format!(
            "truncated: {} payload bytes of {len}",
            payload.len()
        )));
    }
    if fnv1a(payload) != sum {
        return Err(bad("checksum mismatch: the file is corrupt".into()));
    }
    decode(payload, n).ok_or_else(|| bad("payload does not decode".into()))
}

fn put_vec(out: &mut Vec<u8>, v: DVec3) {
    for c in v.to_array() {
        out.extend_from_slice(&c.to_le_bytes());
    }
}

fn put_state(out: &mut Vec<u8>, s: &TangentialState) {
    put_vec(out, s.xi);
    out.push(u8::from(s.sliding));
}

fn encode(s: &WorldState) -> Vec<u8> {
    let n = s.position.len();
    let mut out =
        Vec::with_capacity(16 + n * 73 + s.pair_history.len() * 33 + s.wall_history.len() * 31);
    out.extend_from_slice(&s.time.to_le_bytes());
    out.extend_from_slice(&s.steps.to_le_bytes());
    for v in [&s.position, &s.velocity, &s.angular_velocity] {
        for &x in v.iter() {
            put_vec(&mut out, x);
        }
    }
    out.extend(s.asleep.iter().map(|&a| u8::from(a)));
    out.extend_from_slice(&(s.pair_history.len() as u64).to_le_bytes());
    for (i, j, h) in &s.pair_history {
        out.extend_from_slice(&i.to_le_bytes());
        out.extend_from_slice(&j.to_le_bytes());
        put_state(&mut out, h);
    }
    out.extend_from_slice(&(s.wall_history.len() as u64).to_le_bytes());
    for (i, w, h) in &s.wall_history {
        out.extend_from_slice(&i.to_le_bytes());
        out.extend_from_slice(&w.to_le_bytes());
        put_state(&mut out, h);
    }
    out
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize) -> Option<&[u8]> {
        let s = self.b.get(self.at..self.at.checked_add(n)?)?;
        self.at += n;
        Some(s)
    }
    fn f64(&mut self) -> Option<f64> {
        Some(f64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn u64(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
    fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    fn u16(&mut self) -> Option<u16> {
        Some(u16::from_le_bytes(self.take(2)?.try_into().ok()?))
    }
    fn vec(&mut self) -> Option<DVec3> {
        Some(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    fn state(&mut self) -> Option<TangentialState> {
        let xi = self.vec()?;
        let sliding = self.take(1)?[0] != 0;
        Some(TangentialState { xi, sliding })
    }
}

fn decode(b: &[u8], n: usize) -> Option<WorldState> {
    let mut r = Reader { b, at: 0 };
    let time = r.f64()?;
    let steps = r.u64()?;
    let mut arrays = [Vec::new(), Vec::new(), Vec::new()];
    for a in arrays.iter_mut() {
        a.reserve(n);
        for _ in 0..n {
            a.push(r.vec()?);
        }
    }
    let asleep = r.take(n)?.iter().map(|&x| x != 0).collect();
    let np = r.u64()? as usize;
    let mut pair_history = Vec::with_capacity(np.min(b.len() / 33));
    for _ in 0..np {
        pair_history.push((r.u32()?, r.u32()?, r.state()?));
    }
    let nw = r.u64()? as usize;
    let mut wall_history = Vec::with_capacity(nw.min(b.len() / 31));
    for _ in 0..nw {
        wall_history.push((r.u32()?, r.u16()?, r.state()?));
    }
    if r.at != b.len() {
        return None;
    }
    let [position, velocity, angular_velocity] = arrays;
    Some(WorldState {
        time,
        steps,
        position,
        velocity,
        angular_velocity,
        pair_history,
        wall_history,
        asleep,
    })
}

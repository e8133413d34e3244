//! Settled beds on disk: a binary file named and keyed by a hash of everything that made
//! the bed, with a checksum. A file from other inputs, truncated or corrupt is detected
//! and reported, never used.

use std::path::{Path, PathBuf};

use carve_dem::{TangentialState, WorldState};
use glam::DVec3;

const MAGIC: &[u8; 8] = b"CARVEBED";
const VERSION: u32 = 1;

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

/// Writes `state` under `key` atomically ([`carve_io::write_atomic`]: a temporary file
/// of this process and write, synced, then renamed), so a crash never leaves a
/// half-written bed under the real name, and two runs (or two sweep points in one
/// process) settling the same bed at once each write their own file and the rename
/// makes one of the identical results the cache.
pub fn save(path: &Path, key: u64, state: &WorldState) -> Result<(), carve_io::WriteError> {
    let out = framed(key, state.position.len(), &encode(state));
    carve_io::write_atomic_in_new_dir(path, &out)
}

/// The file's bytes: the 44-byte header (magic, version, key, particle count, payload
/// length, payload checksum), then the payload.
fn framed(key: u64, particles: usize, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 44);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&key.to_le_bytes());
    out.extend_from_slice(&(particles as u64).to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&carve_io::fnv1a64(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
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
    if carve_io::fnv1a64(payload) != sum {
        return Err(bad("checksum mismatch: the file is corrupt".into()));
    }
    decode(payload, n)
        .ok_or_else(|| bad("payload does not decode (wrong length or a non-finite value)".into()))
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
        // Bounded by what the payload can hold: a wrong count never reserves memory.
        a.reserve(n.min(b.len() / 24));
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
    // A file that passed its checksum may still have been written from a blown-up
    // state: refuse non-finite values here rather than hand them to the solver.
    let finite = time.is_finite()
        && position
            .iter()
            .chain(&velocity)
            .chain(&angular_velocity)
            .all(|v| v.is_finite())
        && pair_history.iter().all(|(_, _, h)| h.xi.is_finite())
        && wall_history.iter().all(|(_, _, h)| h.xi.is_finite());
    if !finite {
        return None;
    }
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

#[cfg(test)]
mod tests {
    //! The bed-cache reader fuzzed (proptest): random bytes, truncations, single-byte
    //! changes, a framed payload of garbage, non-finite values and huge counts are all
    //! refused as unusable, never a panic or a huge allocation.

    use super::*;
    use proptest::prelude::*;

    const KEY: u64 = 0x1234_5678_9abc_def0;

    fn state() -> WorldState {
        let v = |a: f64| DVec3::new(a, -0.5 * a, 0.007 + a);
        let h = |a: f64| TangentialState {
            xi: v(a) * 1e-6,
            sliding: a > 0.1,
        };
        WorldState {
            time: 0.0,
            steps: 0,
            position: vec![v(0.01), v(0.02), v(0.03)],
            velocity: vec![v(0.0); 3],
            angular_velocity: vec![v(0.2), v(0.0), v(-0.1)],
            pair_history: vec![(0, 1, h(0.05)), (1, 0, h(-0.05)), (1, 2, h(0.2))],
            wall_history: vec![(2, 0, h(0.3))],
            asleep: vec![false, true, true],
        }
    }

    fn dir() -> PathBuf {
        let d = std::env::temp_dir().join(format!("carve-bed-cache-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// Loads `bytes` written to a scratch file named `name`.
    fn load_bytes(name: &str, bytes: &[u8], particles: usize) -> Result<WorldState, CacheMiss> {
        let p = dir().join(name);
        std::fs::write(&p, bytes).unwrap();
        load(&p, KEY, particles)
    }

    fn unusable_naming_file(r: Result<WorldState, CacheMiss>, name: &str) -> Result<(), String> {
        match r {
            Err(CacheMiss::Unusable(why)) if why.contains(name) => Ok(()),
            other => Err(format!(
                "expected an unusable file naming {name}, got {other:?}"
            )),
        }
    }

    #[test]
    fn round_trip_and_atomic_save() {
        let p = dir().join("round").join("bed.bin");
        save(&p, KEY, &state()).unwrap();
        assert_eq!(load(&p, KEY, 3).unwrap(), state());
        let names: Vec<_> = std::fs::read_dir(p.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["bed.bin"]);
    }

    #[test]
    fn failed_save_leaves_no_partial_file_and_names_it() {
        // A plain file where the cache folder should be.
        let block = dir().join("blocked");
        std::fs::write(&block, b"x").unwrap();
        let p = block.join("bed-00.bin");
        let e = save(&p, KEY, &state()).unwrap_err();
        assert!(e.to_string().contains("bed-00.bin"), "{e}");
        assert!(!p.exists());
    }

    #[test]
    fn non_finite_values_under_a_good_checksum_are_refused() {
        for k in 0..4 {
            let mut s = state();
            match k {
                0 => s.position[1].x = f64::NAN,
                1 => s.angular_velocity[2].z = f64::INFINITY,
                2 => s.pair_history[0].2.xi.y = f64::NEG_INFINITY,
                _ => s.time = f64::NAN,
            }
            let bytes = framed(KEY, 3, &encode(&s));
            unusable_naming_file(load_bytes("nonfinite.bin", &bytes, 3), "nonfinite.bin").unwrap();
        }
    }

    #[test]
    fn a_huge_particle_count_is_refused_without_allocating() {
        // Header and checksum agree, the count is absurd: the reader must not reserve it.
        let n = usize::MAX / 4;
        let bytes = framed(KEY, n, &encode(&state()));
        unusable_naming_file(load_bytes("huge.bin", &bytes, n), "huge.bin").unwrap();
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

        #[test]
        fn random_bytes_are_refused(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
            prop_assert!(unusable_naming_file(load_bytes("random.bin", &bytes, 3), "random.bin").is_ok());
        }

        #[test]
        fn a_truncated_file_is_refused(k in 0usize..1000) {
            let full = framed(KEY, 3, &encode(&state()));
            let cut = &full[..k.min(full.len() - 1)];
            prop_assert!(unusable_naming_file(load_bytes("cut.bin", cut, 3), "cut.bin").is_ok());
        }

        #[test]
        fn any_changed_byte_is_refused(at in 0usize..1000, xor in 1u8..=255) {
            let mut b = framed(KEY, 3, &encode(&state()));
            let at = at % b.len();
            b[at] ^= xor;
            prop_assert!(unusable_naming_file(load_bytes("flip.bin", &b, 3), "flip.bin").is_ok());
        }

        /// Garbage framed with a correct header and checksum reaches the decoder, which
        /// must refuse it without panicking (counts in it are arbitrary).
        #[test]
        fn framed_garbage_never_panics(
            payload in prop::collection::vec(any::<u8>(), 0..2000),
            n in prop::sample::select(vec![0usize, 1, 3, 20, 1 << 40]),
        ) {
            let _ = load_bytes("framed.bin", &framed(KEY, n, &payload), n);
        }
    }
}

//! The restart file of a [`DemState`]: a small, versioned, checksummed binary format.
//!
//! Layout (every number little-endian):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `CARVEDEM` |
//! | 4 | format version (u32, [`STATE_VERSION`]) |
//! | 8 | payload length (u64, bytes) |
//! | 8 | FNV-1a 64 of the payload (u64) |
//! | … | payload |
//!
//! The payload: time (f64, s), steps (u64); particle count n (u64), then the particles'
//! position, velocity, angular velocity, force, torque and list positions (n × 3 f64
//! each), the list's stale flag (u8); wall count, then per wall its point, normal and
//! velocity (3 f64 each); body count, then per body its position (3 f64), orientation
//! (x, y, z, w f64), velocity, angular velocity, contact force and contact torque (3 f64
//! each); pair history count, then per entry owner (u32), partner (u32), ξ (3 f64) and
//! sliding (u8); wall history count, then particle (u32), wall (u16), ξ, sliding; body
//! history count, then body (u32), particle (u32), normal (3 f64), ξ, sliding; then
//! asleep (n u8), quiet (n u32), wake (n u8), chunk count c (u64), chunk wake (c u8),
//! chunk dormant (c u8). Counts are u64; booleans are 0 or 1. Nothing follows.
//!
//! A reader checks the magic, the version, the length and the checksum before it
//! decodes, never reserves more than the payload can hold, refuses non-finite values,
//! and names the file and the field for every refusal.

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};
use thiserror::Error;

use crate::solver_state::{
    BodyHistory, BodyState, DemState, History, PairHistory, ParticleState, SleepFlags, WallHistory,
    WallState,
};

/// The format version this build writes and reads.
pub const STATE_VERSION: u32 = 1;

const MAGIC: &[u8; 8] = b"CARVEDEM";
const HEADER: usize = 28;

/// Why a state file could not be written or read. Every variant names the file.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StateFileError {
    /// Writing failed (the temporary file, its sync or the rename).
    #[error(transparent)]
    Write(#[from] carve_io::WriteError),
    /// The file could not be read.
    #[error("cannot read the state file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file does not start with the state file's magic bytes.
    #[error("{path} is not a carve-dem state file (it does not start with CARVEDEM)")]
    NotAStateFile {
        /// The file.
        path: PathBuf,
    },
    /// A format version this build does not read.
    #[error("{path}: state file format version {found}, this build reads version {supported}")]
    Version {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        supported: u32,
    },
    /// The file is shorter or longer than its header says.
    #[error("{path}: the header announces a payload of {expected} bytes, the file holds {found} (truncated or appended to)")]
    Length {
        /// The file.
        path: PathBuf,
        /// Payload bytes the header announces.
        expected: u64,
        /// Payload bytes present.
        found: u64,
    },
    /// The payload's checksum does not match the header's.
    #[error("{path}: checksum mismatch (header {stored:016x}, payload {computed:016x}): the file is corrupt")]
    Checksum {
        /// The file.
        path: PathBuf,
        /// The checksum in the header.
        stored: u64,
        /// The checksum of the payload read.
        computed: u64,
    },
    /// A field of the payload is missing, out of range or not finite.
    #[error("{path}: field {field} at payload byte {offset}: {reason}")]
    Field {
        /// The file.
        path: PathBuf,
        /// The field, e.g. `particles.velocity[12]`.
        field: String,
        /// Where in the payload it starts (bytes).
        offset: usize,
        /// What is wrong with it.
        reason: String,
    },
}

impl DemState {
    /// The state's file bytes: header and payload.
    pub fn to_bytes(&self) -> Vec<u8> {
        let payload = encode(self);
        let mut out = Vec::with_capacity(HEADER + payload.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&STATE_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&carve_io::fnv1a64(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Decodes file bytes; `path` names the file in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, StateFileError> {
        let path_buf = || path.to_path_buf();
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(StateFileError::NotAStateFile { path: path_buf() });
        }
        if bytes.len() < HEADER {
            return Err(StateFileError::Length {
                path: path_buf(),
                expected: HEADER as u64,
                found: bytes.len() as u64,
            });
        }
        let u64_at = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap_or([0; 8]));
        let version = u32::from_le_bytes(bytes[8..12].try_into().unwrap_or([0; 4]));
        if version != STATE_VERSION {
            return Err(StateFileError::Version {
                path: path_buf(),
                found: version,
                supported: STATE_VERSION,
            });
        }
        let expected = u64_at(12);
        let stored = u64_at(20);
        let payload = &bytes[HEADER..];
        if expected != payload.len() as u64 {
            return Err(StateFileError::Length {
                path: path_buf(),
                expected,
                found: payload.len() as u64,
            });
        }
        let computed = carve_io::fnv1a64(payload);
        if computed != stored {
            return Err(StateFileError::Checksum {
                path: path_buf(),
                stored,
                computed,
            });
        }
        let mut r = Reader {
            b: payload,
            at: 0,
            path,
        };
        let s = decode(&mut r)?;
        if r.at != payload.len() {
            return Err(r.err("end of payload", r.at, "bytes left after the last field"));
        }
        Ok(s)
    }

    /// Writes the state to `path` atomically (a temporary file, synced, then renamed:
    /// an interrupted write never leaves a partial file under `path`).
    pub fn write(&self, path: &Path) -> Result<(), StateFileError> {
        carve_io::write_atomic(path, self.to_bytes())?;
        Ok(())
    }

    /// Reads a state file written by [`DemState::write`].
    pub fn read(path: &Path) -> Result<Self, StateFileError> {
        let bytes = std::fs::read(path).map_err(|source| StateFileError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }
}

fn put_f64(o: &mut Vec<u8>, x: f64) {
    o.extend_from_slice(&x.to_le_bytes());
}
fn put_u64(o: &mut Vec<u8>, x: u64) {
    o.extend_from_slice(&x.to_le_bytes());
}
fn put_vec(o: &mut Vec<u8>, v: DVec3) {
    for c in v.to_array() {
        put_f64(o, c);
    }
}
fn put_hist(o: &mut Vec<u8>, h: &History) {
    put_vec(o, h.xi);
    o.push(u8::from(h.sliding));
}
fn put_vecs(o: &mut Vec<u8>, v: &[DVec3]) {
    for &x in v {
        put_vec(o, x);
    }
}

fn encode(s: &DemState) -> Vec<u8> {
    let p = &s.particles;
    let n = p.position.len();
    let mut o = Vec::with_capacity(
        64 + n * (6 * 24 + 6) + s.pair_history.len() * 33 + s.body_history.len() * 57,
    );
    put_f64(&mut o, s.time);
    put_u64(&mut o, s.steps);
    put_u64(&mut o, n as u64);
    for v in [
        &p.position,
        &p.velocity,
        &p.angular_velocity,
        &p.force,
        &p.torque,
        &p.list_reference,
    ] {
        put_vecs(&mut o, v);
    }
    o.push(u8::from(p.list_stale));
    put_u64(&mut o, s.walls.len() as u64);
    for w in &s.walls {
        put_vecs(&mut o, &[w.point, w.normal, w.velocity]);
    }
    put_u64(&mut o, s.bodies.len() as u64);
    for b in &s.bodies {
        put_vec(&mut o, b.position);
        for c in b.orientation.to_array() {
            put_f64(&mut o, c);
        }
        put_vecs(
            &mut o,
            &[
                b.velocity,
                b.angular_velocity,
                b.contact_force,
                b.contact_torque,
            ],
        );
    }
    put_u64(&mut o, s.pair_history.len() as u64);
    for h in &s.pair_history {
        o.extend_from_slice(&h.owner.to_le_bytes());
        o.extend_from_slice(&h.partner.to_le_bytes());
        put_hist(&mut o, &h.history);
    }
    put_u64(&mut o, s.wall_history.len() as u64);
    for h in &s.wall_history {
        o.extend_from_slice(&h.particle.to_le_bytes());
        o.extend_from_slice(&h.wall.to_le_bytes());
        put_hist(&mut o, &h.history);
    }
    put_u64(&mut o, s.body_history.len() as u64);
    for h in &s.body_history {
        o.extend_from_slice(&h.body.to_le_bytes());
        o.extend_from_slice(&h.particle.to_le_bytes());
        put_vec(&mut o, h.normal);
        put_hist(&mut o, &h.history);
    }
    let sl = &s.sleep;
    o.extend(sl.asleep.iter().map(|&a| u8::from(a)));
    for q in &sl.quiet {
        o.extend_from_slice(&q.to_le_bytes());
    }
    o.extend(sl.wake.iter().map(|&a| u8::from(a)));
    put_u64(&mut o, sl.chunk_wake.len() as u64);
    o.extend(sl.chunk_wake.iter().map(|&a| u8::from(a)));
    o.extend(sl.chunk_dormant.iter().map(|&a| u8::from(a)));
    o
}

/// A cursor over the payload that names the field it fails on.
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl Reader<'_> {
    fn err(&self, field: impl Into<String>, offset: usize, reason: &str) -> StateFileError {
        StateFileError::Field {
            path: self.path.to_path_buf(),
            field: field.into(),
            offset,
            reason: reason.into(),
        }
    }
    fn take(&mut self, n: usize, field: &dyn Fn() -> String) -> Result<&[u8], StateFileError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        match end {
            Some(e) => {
                let s = &self.b[self.at..e];
                self.at = e;
                Ok(s)
            }
            None => Err(self.err(field(), self.at, "the payload ends inside it")),
        }
    }
    fn f64(&mut self, field: &dyn Fn() -> String) -> Result<f64, StateFileError> {
        let at = self.at;
        let b = self.take(8, field)?;
        let x = f64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.err(field(), at, "not a finite number"))
        }
    }
    fn u64(&mut self, field: &dyn Fn() -> String) -> Result<u64, StateFileError> {
        let b = self.take(8, field)?;
        Ok(u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
    }
    fn u32(&mut self, field: &dyn Fn() -> String) -> Result<u32, StateFileError> {
        let b = self.take(4, field)?;
        Ok(u32::from_le_bytes(b.try_into().unwrap_or([0; 4])))
    }
    fn u16(&mut self, field: &dyn Fn() -> String) -> Result<u16, StateFileError> {
        let b = self.take(2, field)?;
        Ok(u16::from_le_bytes(b.try_into().unwrap_or([0; 2])))
    }
    fn bool(&mut self, field: &dyn Fn() -> String) -> Result<bool, StateFileError> {
        let at = self.at;
        match self.take(1, field)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(self.err(field(), at, "a flag must be 0 or 1")),
        }
    }
    fn vec(&mut self, field: &dyn Fn() -> String) -> Result<DVec3, StateFileError> {
        Ok(DVec3::new(
            self.f64(field)?,
            self.f64(field)?,
            self.f64(field)?,
        ))
    }
    fn hist(&mut self, field: &dyn Fn() -> String) -> Result<History, StateFileError> {
        Ok(History {
            xi: self.vec(field)?,
            sliding: self.bool(field)?,
        })
    }
    /// A count of items of at least `item` bytes each, refused when the rest of the
    /// payload cannot hold them (so a corrupt count never reserves memory).
    fn count(&mut self, field: &str, item: usize) -> Result<usize, StateFileError> {
        let at = self.at;
        let c = self.u64(&|| field.to_string())?;
        let room = (self.b.len() - self.at) / item.max(1);
        if c > room as u64 {
            return Err(self.err(
                field,
                at,
                &format!("{c} items announced, the rest of the payload holds at most {room}"),
            ));
        }
        Ok(c as usize)
    }
    fn vecs(&mut self, name: &str, n: usize) -> Result<Vec<DVec3>, StateFileError> {
        let mut v = Vec::with_capacity(n);
        for i in 0..n {
            v.push(self.vec(&|| format!("{name}[{i}]"))?);
        }
        Ok(v)
    }
    fn flags(&mut self, name: &str, n: usize) -> Result<Vec<bool>, StateFileError> {
        let mut v = Vec::with_capacity(n);
        for i in 0..n {
            v.push(self.bool(&|| format!("{name}[{i}]"))?);
        }
        Ok(v)
    }
}

fn decode(r: &mut Reader<'_>) -> Result<DemState, StateFileError> {
    let time = r.f64(&|| "time".into())?;
    let steps = r.u64(&|| "steps".into())?;
    // Per particle at least 6 vectors, 3 flags and a counter.
    let n = r.count("particle count", 6 * 24 + 3 + 4)?;
    let position = r.vecs("particles.position", n)?;
    let velocity = r.vecs("particles.velocity", n)?;
    let angular_velocity = r.vecs("particles.angular_velocity", n)?;
    let force = r.vecs("particles.force", n)?;
    let torque = r.vecs("particles.torque", n)?;
    let list_reference = r.vecs("particles.list_reference", n)?;
    let list_stale = r.bool(&|| "particles.list_stale".into())?;
    let nw = r.count("wall count", 72)?;
    let mut walls = Vec::with_capacity(nw);
    for w in 0..nw {
        let f = |what: &'static str| move || format!("walls[{w}].{what}");
        walls.push(WallState {
            point: r.vec(&f("point"))?,
            normal: r.vec(&f("normal"))?,
            velocity: r.vec(&f("velocity"))?,
        });
    }
    let nb = r.count("body count", 128)?;
    let mut bodies = Vec::with_capacity(nb);
    for b in 0..nb {
        let f = |what: &'static str| move || format!("bodies[{b}].{what}");
        let position = r.vec(&f("position"))?;
        let o = f("orientation");
        let orientation = DQuat::from_xyzw(r.f64(&o)?, r.f64(&o)?, r.f64(&o)?, r.f64(&o)?);
        bodies.push(BodyState {
            position,
            orientation,
            velocity: r.vec(&f("velocity"))?,
            angular_velocity: r.vec(&f("angular_velocity"))?,
            contact_force: r.vec(&f("contact_force"))?,
            contact_torque: r.vec(&f("contact_torque"))?,
        });
    }
    let np = r.count("pair history count", 33)?;
    let mut pair_history = Vec::with_capacity(np);
    for k in 0..np {
        let f = || format!("pair_history[{k}]");
        pair_history.push(PairHistory {
            owner: r.u32(&f)?,
            partner: r.u32(&f)?,
            history: r.hist(&f)?,
        });
    }
    let nwh = r.count("wall history count", 31)?;
    let mut wall_history = Vec::with_capacity(nwh);
    for k in 0..nwh {
        let f = || format!("wall_history[{k}]");
        wall_history.push(WallHistory {
            particle: r.u32(&f)?,
            wall: r.u16(&f)?,
            history: r.hist(&f)?,
        });
    }
    let nbh = r.count("body history count", 57)?;
    let mut body_history = Vec::with_capacity(nbh);
    for k in 0..nbh {
        let f = || format!("body_history[{k}]");
        body_history.push(BodyHistory {
            body: r.u32(&f)?,
            particle: r.u32(&f)?,
            normal: r.vec(&f)?,
            history: r.hist(&f)?,
        });
    }
    let asleep = r.flags("sleep.asleep", n)?;
    let mut quiet = Vec::with_capacity(n);
    for i in 0..n {
        quiet.push(r.u32(&|| format!("sleep.quiet[{i}]"))?);
    }
    let wake = r.flags("sleep.wake", n)?;
    let nc = r.count("chunk count", 2)?;
    let chunk_wake = r.flags("sleep.chunk_wake", nc)?;
    let chunk_dormant = r.flags("sleep.chunk_dormant", nc)?;
    Ok(DemState {
        time,
        steps,
        particles: ParticleState {
            position,
            velocity,
            angular_velocity,
            force,
            torque,
            list_reference,
            list_stale,
        },
        walls,
        bodies,
        pair_history,
        wall_history,
        body_history,
        sleep: SleepFlags {
            asleep,
            quiet,
            wake,
            chunk_wake,
            chunk_dormant,
        },
    })
}

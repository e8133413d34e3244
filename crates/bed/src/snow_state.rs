//! The saved state of a [`crate::DemSnow`] between two steps of a run: what a
//! checkpoint holds for the DEM bed ([`carve_ride::Snow::save_state`]).
//!
//! Layout (little-endian; every `f64` by its bits, so a continuation is bit for bit):
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `CARVEBED` |
//! | 4 | layout version (u32, [`DEM_SNOW_STATE_VERSION`]) |
//! | 8 + … | `dem_state`: length (u64), then [`carve_dem::DemState::to_bytes`] (its own versioned, checksummed format: particles, walls, bodies, contact histories, sleep flags, time, steps) |
//! | 8 + n × 24 | `released`: count n (u64), then n positions (x, y, z, m) |
//! | 8 | `placement_sink_m` (f64, m) |
//! | 1 (+ 8 + …) | `placement_note`: 0 (none) or 1, then its length (u64) and UTF-8 bytes |
//!
//! Nothing follows. The world's model (radii, masses, materials, the board's mesh) and
//! the placement settings are not saved: a resumed run builds them again from the same
//! scenario, and the checkpoint's scenario hash makes sure it is the same one.

use std::path::Path;

use carve_dem::DemState;
use glam::DVec3;

/// Version of the layout above.
pub const DEM_SNOW_STATE_VERSION: u32 = 1;

const MAGIC: &[u8; 8] = b"CARVEBED";

/// Largest placement note accepted, bytes (refuses absurd lengths before allocating).
const MAX_NOTE: u64 = 1 << 16;

/// Why saved bytes could not be restored into a [`crate::DemSnow`]: names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("DEM bed state, field `{field}` at byte {offset}: {message}")]
pub struct DemSnowStateError {
    /// The field, e.g. `released[12]` or `dem_state`.
    pub field: String,
    /// Byte offset of the field in the saved state.
    pub offset: usize,
    /// What is wrong with it.
    pub message: String,
}

/// The decoded contents (the layout above), before they are checked against the world.
pub(crate) struct Saved {
    pub dem: DemState,
    pub released: Vec<DVec3>,
    pub placement_sink_m: f64,
    pub placement_note: Option<String>,
}

/// Encodes the state (the layout above).
pub(crate) fn encode(
    dem: &DemState,
    released: &[DVec3],
    placement_sink_m: f64,
    placement_note: Option<&str>,
) -> Vec<u8> {
    let dem = dem.to_bytes();
    let mut b = Vec::with_capacity(64 + dem.len() + 24 * released.len());
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&DEM_SNOW_STATE_VERSION.to_le_bytes());
    b.extend_from_slice(&(dem.len() as u64).to_le_bytes());
    b.extend_from_slice(&dem);
    b.extend_from_slice(&(released.len() as u64).to_le_bytes());
    for p in released {
        for x in p.to_array() {
            b.extend_from_slice(&x.to_bits().to_le_bytes());
        }
    }
    b.extend_from_slice(&placement_sink_m.to_bits().to_le_bytes());
    match placement_note {
        Some(n) => {
            b.push(1);
            b.extend_from_slice(&(n.len() as u64).to_le_bytes());
            b.extend_from_slice(n.as_bytes());
        }
        None => b.push(0),
    }
    b
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn err(&self, field: impl Into<String>, message: impl Into<String>) -> DemSnowStateError {
        DemSnowStateError {
            field: field.into(),
            offset: self.at,
            message: message.into(),
        }
    }
    fn take(&mut self, field: &str, n: u64) -> Result<&'a [u8], DemSnowStateError> {
        let left = (self.bytes.len() - self.at) as u64;
        if n > left {
            return Err(self.err(
                field,
                format!("truncated: needs {n} bytes, {left} are left"),
            ));
        }
        let s = &self.bytes[self.at..self.at + n as usize];
        self.at += n as usize;
        Ok(s)
    }
    fn u64(&mut self, field: &str) -> Result<u64, DemSnowStateError> {
        let s = self.take(field, 8)?;
        Ok(u64::from_le_bytes(s.try_into().unwrap_or([0; 8])))
    }
    fn f64(&mut self, field: &str) -> Result<f64, DemSnowStateError> {
        let at = self.at;
        let x = f64::from_bits(self.u64(field)?);
        if !x.is_finite() {
            self.at = at;
            return Err(self.err(field, format!("{x} is not finite")));
        }
        Ok(x)
    }
}

/// Decodes bytes written by [`encode`]; every refusal names the field.
pub(crate) fn decode(bytes: &[u8]) -> Result<Saved, DemSnowStateError> {
    let mut r = Reader { bytes, at: 0 };
    if r.take("magic", 8).ok() != Some(&MAGIC[..]) {
        r.at = 0;
        return Err(r.err("magic", "not a saved DEM bed state (no CARVEBED)"));
    }
    let v = r.take("version", 4)?;
    let version = u32::from_le_bytes(v.try_into().unwrap_or([0; 4]));
    if version != DEM_SNOW_STATE_VERSION {
        r.at -= 4;
        return Err(r.err(
            "version",
            format!("layout {version}, this carve reads {DEM_SNOW_STATE_VERSION}"),
        ));
    }
    let n = r.u64("dem_state")?;
    let at = r.at;
    let dem_bytes = r.take("dem_state", n)?;
    // The solver state's reader names its own field; the "path" it puts first is where
    // these bytes sit, not a file of their own.
    let dem = DemState::from_bytes(dem_bytes, Path::new("the solver state")).map_err(|e| {
        DemSnowStateError {
            field: "dem_state".into(),
            offset: at,
            message: e.to_string(),
        }
    })?;
    let n = r.u64("released")?;
    // 24 bytes a position: a count the bytes cannot hold is refused before allocating.
    let left = (bytes.len() - r.at) as u64;
    if n > left / 24 {
        return Err(r.err(
            "released",
            format!("{n} positions announced, {left} bytes are left"),
        ));
    }
    let mut released = Vec::with_capacity(n as usize);
    for i in 0..n {
        let field = format!("released[{i}]");
        let (x, y, z) = (r.f64(&field)?, r.f64(&field)?, r.f64(&field)?);
        released.push(DVec3::new(x, y, z));
    }
    let placement_sink_m = r.f64("placement_sink_m")?;
    let placement_note = match r.take("placement_note", 1)?[0] {
        0 => None,
        1 => {
            let n = r.u64("placement_note")?;
            if n > MAX_NOTE {
                return Err(r.err(
                    "placement_note",
                    format!("{n} bytes, more than the {MAX_NOTE} accepted"),
                ));
            }
            let at = r.at;
            let s = r.take("placement_note", n)?;
            match std::str::from_utf8(s) {
                Ok(s) => Some(s.to_string()),
                Err(e) => {
                    r.at = at;
                    return Err(r.err("placement_note", format!("not UTF-8: {e}")));
                }
            }
        }
        k => {
            r.at -= 1;
            return Err(r.err("placement_note", format!("flag {k}, not 0 or 1")));
        }
    };
    if r.at != bytes.len() {
        return Err(r.err(
            "end",
            format!("{} bytes after the last field", bytes.len() - r.at),
        ));
    }
    Ok(Saved {
        dem,
        released,
        placement_sink_m,
        placement_note,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> (DemState, Vec<DVec3>) {
        let mut dem = DemState {
            time: 0.25,
            steps: 25_000,
            ..DemState::default()
        };
        dem.particles.position = vec![DVec3::new(0.1, -0.2, 0.003)];
        dem.particles.velocity = vec![DVec3::new(1e-3, 0.0, -2e-3)];
        dem.particles.angular_velocity = vec![DVec3::ZERO];
        dem.particles.force = vec![DVec3::new(0.0, 0.0, 1e-3)];
        dem.particles.torque = vec![DVec3::ZERO];
        dem.particles.list_reference = dem.particles.position.clone();
        dem.sleep.asleep = vec![false];
        dem.sleep.quiet = vec![3];
        dem.sleep.wake = vec![false];
        dem.sleep.chunk_wake = vec![false];
        dem.sleep.chunk_dormant = vec![false];
        (
            dem,
            vec![DVec3::new(0.1, -0.2, 0.0031), DVec3::new(0.5, 0.5, -1.0)],
        )
    }

    /// Every field comes back bit for bit, with and without a note.
    #[test]
    fn round_trip() {
        let (dem, released) = sample();
        for note in [None, Some("released after 0.5 s of lowering")] {
            let b = encode(&dem, &released, 1.25e-3, note);
            let s = decode(&b).unwrap();
            assert_eq!(s.dem, dem);
            assert_eq!(s.released, released);
            assert_eq!(s.placement_sink_m.to_bits(), 1.25e-3_f64.to_bits());
            assert_eq!(s.placement_note.as_deref(), note);
        }
    }

    /// Cut, extended, altered or non-finite bytes are refused, naming the field; no
    /// cut decodes.
    #[test]
    fn damaged_bytes_name_the_field() {
        let (dem, released) = sample();
        let b = encode(&dem, &released, 1e-3, Some("note"));
        for n in 0..b.len() {
            assert!(decode(&b[..n]).is_err(), "cut at {n}");
        }
        let field = |b: &[u8]| decode(b).err().map(|e| e.field);
        let mut long = b.clone();
        long.push(0);
        assert_eq!(field(&long).as_deref(), Some("end"));
        let mut v = b.clone();
        v[8] = 7;
        assert_eq!(field(&v).as_deref(), Some("version"));
        let mut m = b.clone();
        m[0] = b'X';
        assert_eq!(field(&m).as_deref(), Some("magic"));
        // A byte of the solver state: its own checksum refuses it.
        let mut d = b.clone();
        d[12 + 8 + 40] ^= 1;
        let e = decode(&d).err().unwrap();
        assert_eq!(e.field, "dem_state");
        assert!(e.message.contains("checksum"), "{e}");
        // A released position made NaN.
        let dem_len = dem.to_bytes().len();
        let at = 12 + 8 + dem_len + 8 + 24 + 8;
        let mut nan = b.clone();
        nan[at..at + 8].copy_from_slice(&f64::NAN.to_bits().to_le_bytes());
        let e = decode(&nan).err().unwrap();
        assert_eq!(e.field, "released[1]");
        assert_eq!(e.offset, at);
        // An absurd count is refused before allocating.
        let mut big = b.clone();
        let at = 12 + 8 + dem_len;
        big[at..at + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        assert_eq!(field(&big).as_deref(), Some("released"));
    }
}

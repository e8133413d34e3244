//! The linear spring model's saveable state with a hardness: its groove
//! ([`crate::LinearSpring`]'s plastic depth per cell), for checkpoints
//! (`carve run --checkpoint-every`, `docs/outputs.md`).
//!
//! Layout (little-endian, version [`GROOVE_STATE_VERSION`]): the magic `CARVEGRV`, the
//! version (u32), the cell side the groove was made with (f64 bits, m), the elements in
//! contact at the last step (u64), the cell count (u64), then each cell in increasing
//! (column, row) order: column (i64), row (i64), plastic depth (f64 bits, m). The order
//! makes the bytes a function of the groove alone (the map is a hash map); the map is
//! only ever looked up, so a restored groove steps bit for bit as the saved one.

use carve_ride::SnowError;

/// Version of the groove state's layout.
pub const GROOVE_STATE_VERSION: u32 = 1;

const MAGIC: &[u8; 8] = b"CARVEGRV";

/// The groove as bytes: `cells` are (column, row, depth) in any order.
pub(crate) fn encode(
    cell_m: f64,
    last_contacts: usize,
    cells: &mut [((i64, i64), f64)],
) -> Vec<u8> {
    cells.sort_by_key(|c| c.0);
    let mut b = Vec::with_capacity(40 + 24 * cells.len());
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&GROOVE_STATE_VERSION.to_le_bytes());
    b.extend_from_slice(&cell_m.to_bits().to_le_bytes());
    b.extend_from_slice(&(last_contacts as u64).to_le_bytes());
    b.extend_from_slice(&(cells.len() as u64).to_le_bytes());
    for ((x, y), d) in cells.iter() {
        b.extend_from_slice(&x.to_le_bytes());
        b.extend_from_slice(&y.to_le_bytes());
        b.extend_from_slice(&d.to_bits().to_le_bytes());
    }
    b
}

/// A decoded groove state.
pub(crate) struct Decoded {
    pub last_contacts: usize,
    pub cells: Vec<((i64, i64), f64)>,
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn err(&self, field: &str, message: impl std::fmt::Display) -> SnowError {
        SnowError(format!(
            "linear spring groove state, field `{field}` at byte {}: {message}",
            self.at
        ))
    }
    fn take<const N: usize>(&mut self, field: &str) -> Result<[u8; N], SnowError> {
        if self.b.len() - self.at < N {
            return Err(self.err(field, "truncated"));
        }
        let mut a = [0u8; N];
        a.copy_from_slice(&self.b[self.at..self.at + N]);
        self.at += N;
        Ok(a)
    }
    fn u64(&mut self, field: &str) -> Result<u64, SnowError> {
        Ok(u64::from_le_bytes(self.take(field)?))
    }
    fn i64(&mut self, field: &str) -> Result<i64, SnowError> {
        Ok(i64::from_le_bytes(self.take(field)?))
    }
    fn f64(&mut self, field: &str) -> Result<f64, SnowError> {
        Ok(f64::from_bits(self.u64(field)?))
    }
}

/// Decodes [`encode`]'s bytes for a model whose cells are `cell_m` wide; refuses, naming
/// the field, a truncated, trailing or foreign state, another cell size, cells out of
/// order or repeated, and a depth that is not finite and non-negative.
pub(crate) fn decode(bytes: &[u8], cell_m: f64) -> Result<Decoded, SnowError> {
    let mut r = Reader { b: bytes, at: 0 };
    if r.take::<8>("magic")? != *MAGIC {
        return Err(SnowError(
            "linear spring groove state, field `magic`: not a groove state".into(),
        ));
    }
    let version = u32::from_le_bytes(r.take("version")?);
    if version != GROOVE_STATE_VERSION {
        return Err(r.err(
            "version",
            format!("layout {version}, this carve reads {GROOVE_STATE_VERSION}"),
        ));
    }
    let saved = r.f64("groove_cell_m")?;
    if saved.to_bits() != cell_m.to_bits() {
        return Err(r.err(
            "groove_cell_m",
            format!("the groove was made with {saved} m cells, this model has {cell_m} m"),
        ));
    }
    let last_contacts = usize::try_from(r.u64("last_contacts")?)
        .map_err(|_| r.err("last_contacts", "too large"))?;
    let n = r.u64("cells")?;
    if n > ((bytes.len() - r.at) / 24) as u64 {
        return Err(r.err(
            "cells",
            format!("{n} cells do not fit in {} bytes", bytes.len() - r.at),
        ));
    }
    let mut cells: Vec<((i64, i64), f64)> = Vec::with_capacity(n as usize);
    for i in 0..n {
        let field = format!("cells[{i}]");
        let c = (r.i64(&field)?, r.i64(&field)?);
        let d = r.f64(&field)?;
        if !(d.is_finite() && d >= 0.0) {
            return Err(r.err(&field, format!("depth {d} is not finite and non-negative")));
        }
        if cells.last().is_some_and(|l| l.0 >= c) {
            return Err(r.err(&field, "cells out of order or repeated"));
        }
        cells.push((c, d));
    }
    if r.at != bytes.len() {
        return Err(r.err(
            "end",
            format!("{} bytes after the last cell", bytes.len() - r.at),
        ));
    }
    Ok(Decoded {
        last_contacts,
        cells,
    })
}

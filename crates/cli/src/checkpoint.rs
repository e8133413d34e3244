//! `DIR/checkpoint.bin`: what `carve run --resume` continues from (docs/outputs.md).
//!
//! Layout (little-endian): the magic `CARVECKP`, the format version (u32), the hash of
//! the resolved scenario (u64, [`scenario_hash`]), the wall time spent so far (f64
//! bits), the snow state's kind (u8, [`SnowStateKind`]) and length (u64) and bytes, the
//! run loop's state's length (u64) and bytes ([`carve_ride::LoopState::to_bytes`]), and
//! an FNV-1a 64 checksum (u64) of everything before it.

use std::path::{Path, PathBuf};

use carve_io::{fnv1a64_extend, FNV1A64_OFFSET};
use carve_ride::LoopState;

/// The checkpoint's file name inside the output directory.
pub const FILE_NAME: &str = "checkpoint.bin";

const MAGIC: &[u8; 8] = b"CARVECKP";
/// Still 1 with the DEM and groove kinds added: the layout did not change, and a carve
/// that predates a kind refuses it by name (field `snow_kind`) instead of misreading it.
const VERSION: u32 = 1;

/// What the snow part of a checkpoint holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SnowStateKind {
    /// The snow model keeps no state between steps (the linear spring model without a
    /// hardness): its wrench depends on the board's state alone, so nothing is saved.
    Stateless = 0,
    /// The DEM bed: the bytes of [`carve_ride::Snow::save_state`] of a
    /// [`carve_bed::DemSnow`] (its layout in `carve_bed::snow_state`: the solver's
    /// `DemState`, the released positions, the placement's sink and note).
    Dem = 1,
    /// The linear spring model with a hardness: the bytes of
    /// [`carve_ride::Snow::save_state`] of a `carve_terrain::LinearSpring`, its groove
    /// (layout in `carve_terrain`'s `groove_state`: the cell side, the elements in
    /// contact at the last step, every touched cell's plastic depth).
    Groove = 2,
}

/// A checkpoint's contents.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// Hash of the resolved scenario it was taken from ([`scenario_hash`]).
    pub scenario_hash: u64,
    /// Wall time the run spent before this checkpoint, s (all sessions together).
    pub wall_s: f64,
    /// The snow state's kind.
    pub snow_kind: SnowStateKind,
    /// The snow model's state (empty for [`SnowStateKind::Stateless`]; for
    /// [`SnowStateKind::Dem`], the bed's own layout, restored by
    /// [`carve_ride::Snow::restore_state`], which checks it field by field).
    pub snow: Vec<u8>,
    /// The run loop's state.
    pub run: LoopState,
}

/// Why a checkpoint could not be written, read or used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// Writing the checkpoint failed (the error names the file); the previous
    /// checkpoint, if any, is still whole under its name.
    #[error(transparent)]
    Write(#[from] carve_io::WriteError),
    /// `--resume` found no checkpoint.
    #[error("{}: cannot read the checkpoint to resume from: {source}", path.display())]
    Read {
        /// The checkpoint file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a whole checkpoint of this carve.
    #[error("{}: damaged checkpoint, field `{field}`: {message}", path.display())]
    Damaged {
        /// The checkpoint file.
        path: PathBuf,
        /// The field that could not be read.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// The checkpoint was taken from another scenario (or another board, or the same
    /// file since edited).
    #[error(
        "{}: the checkpoint was taken from a different scenario (hash {saved:016x}, \
         {} resolves to {now:016x}); run without --resume into a new directory",
        path.display(), scenario.display()
    )]
    ScenarioChanged {
        /// The checkpoint file.
        path: PathBuf,
        /// The scenario file given now.
        scenario: PathBuf,
        /// The hash in the checkpoint.
        saved: u64,
        /// The hash of the scenario given now.
        now: u64,
    },
    /// This run cannot be checkpointed.
    #[error("{}: checkpoints are not available for this run: {reason}", scenario.display())]
    Unsupported {
        /// The scenario file.
        scenario: PathBuf,
        /// Why.
        reason: String,
    },
}

/// Hash of the resolved scenario: the scenario as loaded (its JSON form, bed cache
/// folder anchored), the board file's bytes, a DEM material file's bytes (when the
/// scenario names one) and carve's version. Any change to a scenario field, the board,
/// the material file or the program changes it.
pub fn scenario_hash(prepared: &carve_scenario::Prepared) -> u64 {
    hash_of(
        &prepared.scenario,
        &prepared.scenario_path,
        &prepared.board_path,
    )
}

fn hash_of(scenario: &carve_scenario::Scenario, path: &Path, board_path: &Path) -> u64 {
    let json = serde_json::to_string(scenario).unwrap_or_default();
    let board = std::fs::read(board_path).unwrap_or_default();
    let mut h = fnv1a64_extend(FNV1A64_OFFSET, env!("CARGO_PKG_VERSION").as_bytes());
    h = fnv1a64_extend(h, &[0]);
    h = fnv1a64_extend(h, json.as_bytes());
    h = fnv1a64_extend(h, &[0]);
    h = fnv1a64_extend(h, &board);
    // The material file's values go into the bed and the solver's model, which a
    // resumed run builds again from the file: an edited file is another run. (Without
    // one the hash is what it always was.)
    if let carve_scenario::SnowModel::Dem {
        material: Some(m), ..
    } = &scenario.snow
    {
        let m = if m.is_absolute() {
            m.clone()
        } else {
            path.parent().unwrap_or(Path::new(".")).join(m)
        };
        h = fnv1a64_extend(h, &[0]);
        h = fnv1a64_extend(h, &std::fs::read(m).unwrap_or_default());
    }
    h
}

impl Checkpoint {
    /// The checkpoint as bytes (the layout in the module docs).
    pub fn to_bytes(&self) -> Vec<u8> {
        let run = self.run.to_bytes();
        let mut b = Vec::with_capacity(64 + self.snow.len() + run.len());
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&VERSION.to_le_bytes());
        b.extend_from_slice(&self.scenario_hash.to_le_bytes());
        b.extend_from_slice(&self.wall_s.to_bits().to_le_bytes());
        b.push(self.snow_kind as u8);
        b.extend_from_slice(&(self.snow.len() as u64).to_le_bytes());
        b.extend_from_slice(&self.snow);
        b.extend_from_slice(&(run.len() as u64).to_le_bytes());
        b.extend_from_slice(&run);
        let sum = fnv1a64_extend(FNV1A64_OFFSET, &b);
        b.extend_from_slice(&sum.to_le_bytes());
        b
    }

    /// Decodes a checkpoint read from `path` (named in errors).
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, CheckpointError> {
        let damaged = |field: &'static str, message: String| CheckpointError::Damaged {
            path: path.to_path_buf(),
            field,
            message,
        };
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(damaged("magic", "not a carve checkpoint".into()));
        }
        if bytes.len() < 8 + 8 {
            return Err(damaged(
                "checksum",
                format!("truncated at {} bytes", bytes.len()),
            ));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let saved = u64::from_le_bytes(tail.try_into().unwrap_or([0; 8]));
        let sum = fnv1a64_extend(FNV1A64_OFFSET, body);
        if saved != sum {
            return Err(damaged(
                "checksum",
                format!("stored {saved:016x}, contents give {sum:016x} (truncated or altered)"),
            ));
        }
        let mut at = MAGIC.len();
        let mut take = |field: &'static str, n: usize| -> Result<&[u8], CheckpointError> {
            if body.len() - at < n {
                return Err(damaged(field, "truncated".into()));
            }
            let s = &body[at..at + n];
            at += n;
            Ok(s)
        };
        let u64_of = |s: &[u8]| u64::from_le_bytes(s.try_into().unwrap_or([0; 8]));
        let version = u32::from_le_bytes(take("version", 4)?.try_into().unwrap_or([0; 4]));
        if version != VERSION {
            return Err(damaged(
                "version",
                format!("format {version}, this carve reads {VERSION}"),
            ));
        }
        let scenario_hash = u64_of(take("scenario_hash", 8)?);
        let wall_s = f64::from_bits(u64_of(take("wall_s", 8)?));
        let snow_kind = match take("snow_kind", 1)?[0] {
            0 => SnowStateKind::Stateless,
            1 => SnowStateKind::Dem,
            2 => SnowStateKind::Groove,
            k => return Err(damaged("snow_kind", format!("unknown kind {k}"))),
        };
        let n = u64_of(take("snow_len", 8)?);
        let snow = take("snow", usize::try_from(n).unwrap_or(usize::MAX))?.to_vec();
        let n = u64_of(take("run_len", 8)?);
        let run_bytes = take("run", usize::try_from(n).unwrap_or(usize::MAX))?;
        let run = LoopState::from_bytes(run_bytes).map_err(|e| damaged("run", e.to_string()))?;
        if at != body.len() {
            return Err(damaged(
                "end",
                format!("{} bytes after the run state", body.len() - at),
            ));
        }
        Ok(Self {
            scenario_hash,
            wall_s,
            snow_kind,
            snow,
            run,
        })
    }

    /// Reads the checkpoint at `path`.
    pub fn read(path: &Path) -> Result<Self, CheckpointError> {
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }
}

/// The kind of snow state this scenario's run would save, or why it cannot be
/// checkpointed.
pub fn snow_state_kind(scenario: &carve_scenario::Scenario) -> Result<SnowStateKind, String> {
    match &scenario.snow {
        carve_scenario::SnowModel::LinearSpring {
            hardness_pa: None, ..
        } => Ok(SnowStateKind::Stateless),
        carve_scenario::SnowModel::LinearSpring { .. } => Ok(SnowStateKind::Groove),
        carve_scenario::SnowModel::Dem { .. } => Ok(SnowStateKind::Dem),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A DEM scenario's material file is part of the hash: an edited file is another
    /// scenario; without a material file the hash is the old one (scenario and board).
    #[test]
    fn the_hash_holds_the_material_file() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let dir = std::env::temp_dir().join(format!("carve-ckpt-hash-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let snow = std::fs::read_to_string(root.join("scenarios/calibrated/snow.ron")).unwrap();
        std::fs::write(dir.join("snow.ron"), &snow).unwrap();
        let text = std::fs::read_to_string(root.join("scenarios/paper/r600-dem-quick.ron"))
            .unwrap()
            .replace(
                "contact_mesh_m: 0.01,",
                "contact_mesh_m: 0.01, material: Some(\"snow.ron\"),",
            );
        let p = dir.join("dem.ron");
        std::fs::write(&p, &text).unwrap();
        let s = carve_scenario::load(&p).unwrap();
        let board = root.join("scenarios/boards/r600.ron");
        let h = hash_of(&s, &p, &board);
        assert_eq!(h, hash_of(&s, &p, &board));
        std::fs::write(dir.join("snow.ron"), format!("// edited\n{snow}")).unwrap();
        assert_ne!(h, hash_of(&s, &p, &board), "an edited material file");
        let mut plain = s.clone();
        if let carve_scenario::SnowModel::Dem { material, .. } = &mut plain.snow {
            *material = None;
        }
        let json = serde_json::to_string(&plain).unwrap();
        let mut old = fnv1a64_extend(FNV1A64_OFFSET, env!("CARGO_PKG_VERSION").as_bytes());
        old = fnv1a64_extend(old, &[0]);
        old = fnv1a64_extend(old, json.as_bytes());
        old = fnv1a64_extend(old, &[0]);
        old = fnv1a64_extend(old, &std::fs::read(&board).unwrap());
        assert_eq!(
            hash_of(&plain, &p, &board),
            old,
            "no material file: as before"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

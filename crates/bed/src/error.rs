//! Errors of the bed: each says what is wrong and what would be valid.

use std::path::PathBuf;

/// What can go wrong building, loading or riding a bed.
#[derive(Debug, thiserror::Error)]
pub enum BedError {
    /// A field outside its valid range.
    #[error("bed field `{field}` = {value}: {valid}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// Its value.
        value: String,
        /// What would be valid.
        valid: String,
    },
    /// The particles do not fit on the slope in one layer.
    #[error("{count} particles of radius {radius} m do not fit in one layer on {width} m × {length} m (at most {fit} do); lower `particles` or enlarge the slope")]
    DoesNotFit {
        /// Particles asked for.
        count: usize,
        /// Their radius, m.
        radius: f64,
        /// Slope width, m.
        width: f64,
        /// Slope length, m.
        length: f64,
        /// How many fit.
        fit: usize,
    },
    /// The solver refused or failed.
    #[error("DEM solver: {0}")]
    Solver(#[from] carve_dem::DemError),
    /// The bed did not come to rest.
    #[error("the bed did not settle within {max_s} s of simulated time: the fastest particle still moves at {speed:.3e} m/s (threshold `settle_speed_m_s` = {threshold:.1e} m/s); raise settle_max_s or check that the base friction holds the layer")]
    NotSettled {
        /// The time limit, s.
        max_s: f64,
        /// Largest speed at the end, m/s.
        speed: f64,
        /// The threshold, m/s.
        threshold: f64,
    },
    /// A cache file could not be written.
    #[error("cannot write the bed cache {path}: {source}")]
    CacheWrite {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The board mesh could not be used.
    #[error("board mesh: {0}")]
    Board(String),
}

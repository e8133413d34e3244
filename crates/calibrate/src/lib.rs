//! # carve-calibrate
//!
//! The angle-of-repose identification test of Yoshida et al. (section 5, Figure 8),
//! simulated with carve-dem, and a search of the DEM contact parameters that makes the
//! simulated angle match a target (`cargo xtask calibrate`, docs/calibration.md).
//!
//! - [`AngleTest`]: the container, the fill behind a division plate, how the plate
//!   leaves, the rest criteria and the measurement, as a RON file.
//! - [`run_test`] / [`run_seeds`]: one test per seed of the initial packing.
//! - [`measure`]: the surface-profile line fit with its uncertainty.
//! - [`Calibration`] and [`calibrate`]: free parameters with bounds, a bracketing search.
//! - [`Runs`] ([`runcache`]): the seeds' runs kept on disk and taken from there on a
//!   re-run ([`calibrate_with`], [`run_seeds_with`]).
//! - [`SnowMaterial`]: the snow material file DEM scenarios name (carve-bed's type,
//!   re-exported).
//!
//! All quantities are SI (m, kg, s, N); angles are in degrees.

pub mod angle;
pub mod config;
pub mod error;
/// The snow material file, which lives with the bed (`carve_bed::SnowMaterial`);
/// re-exported here where the calibration writes it.
pub mod material {
    pub use carve_bed::SnowMaterial;
}
pub mod report;
pub mod runcache;
pub mod search;
pub mod sim;

pub use angle::{geometric_heap, inclined_heap, measure, AngleFit};
pub use config::{
    stable_step, AngleTest, Boundaries, Calibration, Container, Fill, FreeParam, Measure, Param,
    Plate, PlateRemoval, RestCriterion,
};
pub use error::CalibrateError;
pub use material::SnowMaterial;
pub use report::{draw_heap, write_outputs, Written};
pub use runcache::Runs;
pub use search::{calibrate, calibrate_with, search, CalibrationResult, Evaluation};
pub use sim::{build_world, fill_sites, run_seeds, run_seeds_with, run_test, HeapRun, SeedSpread};

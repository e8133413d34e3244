//! # carve-bed
//!
//! The DEM snow bed of the seed paper: a monolayer of Table 2 particles laid on the slope,
//! settled until it is at rest and cached on disk, and [`DemSnow`], which puts a board's
//! mesh on it as a kinematic body driven by the run loop of `carve-ride`. Sleeping
//! (carve-dem) keeps the cost to the board's wake.
//!
//! The snow material file ([`SnowMaterial`], Table 2 by default) describes the bed's
//! particles and is the source of the bed's default radius, mass and contact.
//!
//! Frame: the slope frame of `carve-ride` (X down the fall line, Y across, Z out of the
//! snow); the base plane lies at z = −2r so the top of the settled layer is at z ≈ 0.

mod build;
pub mod cache;
mod error;
pub mod groove;
mod material;
mod snow;
pub mod snow_state;
mod spec;

pub use build::{
    bed_counts, key, laid_world, materials, settled_state, total_particles, validate, BedCounts,
    Materials, Origin,
};
/// The slope (carve-ride's, re-exported: the bed's [`SlopeGeometry`] is this type).
pub use carve_ride::Slope;
pub use error::{BedError, MaterialError};
pub use material::SnowMaterial;
pub use snow::{DemSnow, Placement};
pub use snow_state::{DemSnowStateError, DEM_SNOW_STATE_VERSION};
pub use spec::{Base, BedSpec, ContactSpec, Layout, RideFriction, SlopeGeometry, PAPER_PARTICLES};

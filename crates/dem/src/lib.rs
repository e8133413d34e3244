//! # carve-dem
//!
//! A distinct element (DEM) solver for spheres, usable on its own: no boards in it.
//!
//! - [`Particles`]: one array per property, f64 (glam `DVec3`).
//! - [`MaterialTable`] and [`ContactParams`]: parameters per pair of materials (k_n,
//!   k_s, η_n, η_s, static and dynamic friction, rolling friction μ_r).
//! - [`ContactLaw`]: the paper's eq. (1)-(4) assembled from sub-models (normal spring,
//!   dashpot, tangential spring with history and Coulomb cap, rolling resistance).
//! - [`PlaneWall`] and [`RigidBody`] (triangle meshes, kinematic or free in 6 DOF).
//! - [`World`], built by [`World::builder`] ([`WorldBuilder`]): a model (configuration,
//!   materials, contact law, stable step), a state ([`DemState`]: saved and restored bit
//!   for bit, [`DemState::write`]) and a workspace; Verlet lists built from a cell grid,
//!   rayon parallelism with results independent of the thread count, the stable step
//!   computed and enforced, blow-up detection, per-step [`StepStats`], VTK snapshots
//!   ([`vtk`]).
//! - Editing a built world without losing a contact history: [`World::particles_mut`]
//!   ([`ParticlesMut`]: positions and velocities as slices, so the number of particles
//!   cannot change), [`World::remove_particles`], [`World::retain_particles`],
//!   [`World::reorder_particles`], [`World::sort_particles_spatially`] and
//!   [`World::remove_walls`], which say where each index went ([`Renumbering`]).
//! - The configuration structs ([`WorldConfig`], [`SleepConfig`], [`ContactLaw`],
//!   [`ContactParams`]) and the public enums are `#[non_exhaustive]`: a configuration is
//!   made from its `Default` and `with_<field>` setters
//!   (`WorldConfig::default().with_dt(5e-6)`), and a `match` needs a `_` arm.
//!
//! ```
//! use carve_dem::{ContactParams, MaterialTable, Particles, ParticleSpec, PlaneWall, World, WorldConfig};
//! use carve_dem::glam::DVec3;
//!
//! let mut materials = MaterialTable::new();
//! let snow = materials.add("snow");
//! let floor = materials.add("floor");
//! materials.set_pair(snow, snow, ContactParams::paper_particle())?;
//! materials.set_pair(snow, floor, ContactParams::paper_particle())?;
//! let mut particles = Particles::new();
//! particles.push(ParticleSpec::at_rest(DVec3::new(0.0, 0.0, 0.0071), 0.007, 1.1e-4, snow))?;
//! particles.push(ParticleSpec::at_rest(DVec3::new(0.05, 0.0, 0.0071), 0.007, 1.1e-4, snow))?;
//! let mut world = World::builder()
//!     .config(WorldConfig::default())
//!     .materials(materials)
//!     .particles(particles)
//!     .wall(PlaneWall::new(DVec3::ZERO, DVec3::Z, floor)?)
//!     .build()?;
//! world.run(20_000)?;
//! // At rest, the sphere sinks m g / k_n into the floor.
//! let sink = 0.007 - world.particles().position[0].z;
//! assert!((sink - 1.1e-4 * 9.81 / 8.91e3).abs() < 1e-9);
//! // Nudge one by hand: slices, so indices keep their particles.
//! world.particles_mut().velocity[1].x = 0.01;
//! // Remove the first; the second becomes particle 0, its wall history with it.
//! let renumbering = world.remove_particles(&[0])?;
//! assert_eq!(renumbering.new_of(1), Some(0));
//! assert_eq!(world.particles().len(), 1);
//! world.run(10)?;
//! # Ok::<(), carve_dem::DemError>(())
//! ```

/// One chainable `with_<field>` setter per field of a configuration struct: outside this
/// crate such a struct cannot be written as a literal (it is `#[non_exhaustive]`, so that
/// a field can be added without breaking callers), and is built from its `Default` or a
/// named constructor and these.
macro_rules! with_setters {
    ($ty:ident { $($name:ident => $field:ident : $t:ty),* $(,)? }) => {
        impl $ty {
            $(
                #[doc = concat!(
                    "This value with `", stringify!($field), "` set to `value` (see [`",
                    stringify!($ty), "::", stringify!($field), "`] for its meaning and unit)."
                )]
                #[must_use]
                pub fn $name(mut self, value: $t) -> Self {
                    self.$field = value;
                    self
                }
            )*
        }
    };
}

pub mod body;
mod builder;
pub mod contact;
mod edit;
pub mod error;
pub mod lammps;
pub mod lattice;
#[cfg(test)]
mod list_tests;
pub mod material;
pub mod mesh;
pub mod neighbor;
mod par;
pub mod particles;
pub mod scenes;
pub mod solver_state;
mod stage;
pub mod state;
pub mod state_file;
pub mod timestep;
pub mod vtk;
pub mod wall;
mod world;
pub mod writers;

/// The crate README's examples, compiled and run by `cargo test --doc` (the README is
/// what a newcomer copies first, so it must build).
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

/// The vector and quaternion types of the API (glam 0.33), re-exported so that a
/// downstream crate uses the very version carve-dem was built with.
pub use glam;
/// The geometry crate behind mesh bodies (parry3d-f64 0.31), re-exported likewise.
pub use parry3d_f64;

pub use body::{BodyMotion, RigidBody};
pub use builder::WorldBuilder;
pub use contact::{
    ContactLaw, DampingModel, FrictionCapNormal, NormalModel, RollingModel, TangentialModel,
    TangentialState,
};
pub use edit::Renumbering;
pub use error::DemError;
pub use material::{ContactParams, MaterialId, MaterialTable};
pub use mesh::MeshShape;
pub use particles::{Mobility, ParticleSpec, Particles, ParticlesMut};
pub use solver_state::{
    BodyHistory, BodyState, DemState, History, PairHistory, ParticleState, SleepFlags, WallHistory,
    WallState,
};
pub use stage::{StepStats, VectorCopy, VectorUnits};
pub use state::WorldState;
pub use state_file::{StateFileError, STATE_VERSION};
pub use timestep::StepLimit;
pub use wall::PlaneWall;
pub use world::{SleepConfig, World, WorldConfig};

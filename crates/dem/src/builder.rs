//! Building a world piece by piece ([`WorldBuilder`]), instead of [`World::new`]'s five
//! positional arguments.

use crate::body::RigidBody;
use crate::error::DemError;
use crate::material::MaterialTable;
use crate::particles::Particles;
use crate::wall::PlaneWall;
use crate::world::{World, WorldConfig};

/// The pieces of a [`World`], set by name and checked together by [`WorldBuilder::build`].
///
/// Every piece has a default: [`WorldConfig::default`], an empty material table, no
/// particles, walls or bodies, the global thread pool. A piece set twice keeps the
/// second value, except [`wall`](Self::wall) and [`body`](Self::body), which add one.
///
/// ```
/// use carve_dem::{ContactParams, MaterialTable, ParticleSpec, Particles, PlaneWall, World, WorldConfig};
/// use carve_dem::glam::DVec3;
///
/// let mut materials = MaterialTable::new();
/// let snow = materials.add("snow");
/// let floor = materials.add("floor");
/// materials.set_pair(snow, snow, ContactParams::paper_particle())?;
/// materials.set_pair(snow, floor, ContactParams::paper_particle())?;
/// let mut particles = Particles::new();
/// particles.push(ParticleSpec::at_rest(DVec3::new(0.0, 0.0, 0.0071), 0.007, 1.1e-4, snow))?;
/// let world = World::builder()
///     .config(WorldConfig::default())
///     .materials(materials)
///     .particles(particles)
///     .wall(PlaneWall::new(DVec3::ZERO, DVec3::Z, floor)?)
///     .threads(1)
///     .build()?;
/// assert_eq!(world.particles().len(), 1);
/// assert_eq!(world.threads(), 1);
/// # Ok::<(), carve_dem::DemError>(())
/// ```
#[derive(Clone, Debug, Default)]
#[must_use = "a builder does nothing until `build` is called"]
pub struct WorldBuilder {
    config: WorldConfig,
    materials: MaterialTable,
    particles: Particles,
    walls: Vec<PlaneWall>,
    bodies: Vec<RigidBody>,
    threads: Option<usize>,
}

impl WorldBuilder {
    /// The settings (default [`WorldConfig::default`]).
    pub fn config(mut self, config: WorldConfig) -> Self {
        self.config = config;
        self
    }

    /// The material table (default empty: a world with particles needs one).
    pub fn materials(mut self, materials: MaterialTable) -> Self {
        self.materials = materials;
        self
    }

    /// The particles (default none).
    pub fn particles(mut self, particles: Particles) -> Self {
        self.particles = particles;
        self
    }

    /// The plane walls, replacing any set before (default none; at most 64).
    pub fn walls(mut self, walls: impl IntoIterator<Item = PlaneWall>) -> Self {
        self.walls = walls.into_iter().collect();
        self
    }

    /// One more plane wall, after those set so far.
    pub fn wall(mut self, wall: PlaneWall) -> Self {
        self.walls.push(wall);
        self
    }

    /// The rigid bodies, replacing any set before (default none).
    pub fn bodies(mut self, bodies: impl IntoIterator<Item = RigidBody>) -> Self {
        self.bodies = bodies.into_iter().collect();
        self
    }

    /// One more rigid body, after those set so far.
    pub fn body(mut self, body: RigidBody) -> Self {
        self.bodies.push(body);
        self
    }

    /// Runs the world on a pool of `threads` worker threads of its own
    /// ([`World::set_threads`]; default: the global rayon pool). Checked by `build`.
    pub fn threads(mut self, threads: usize) -> Self {
        self.threads = Some(threads);
        self
    }

    /// Builds the world after checking everything: parameters, materials of every pair
    /// that can meet, the time step against its stable limit, initial overlaps, and the
    /// thread count when one was set. Errors are those of [`World::new`] and
    /// [`World::set_threads`].
    pub fn build(self) -> Result<World, DemError> {
        let mut world = World::assemble(
            self.config,
            self.materials,
            self.particles,
            self.walls,
            self.bodies,
        )?;
        world.check_initial_overlaps()?;
        if let Some(threads) = self.threads {
            world.set_threads(threads)?;
        }
        Ok(world)
    }
}

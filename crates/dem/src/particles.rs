//! Particle storage: one array per property (structure of arrays), f64 throughout.

use glam::DVec3;

use crate::error::{finite_vec, positive, DemError};
use crate::material::MaterialId;

/// How a particle moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Mobility {
    /// Integrated from the forces on it.
    #[default]
    Free,
    /// Held in place (e.g. a rough base layer); it still pushes on its neighbours.
    Fixed,
}

/// One particle to add, with every property explicit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleSpec {
    /// Centre position (m).
    pub position: DVec3,
    /// Velocity of the centre (m/s).
    pub velocity: DVec3,
    /// Angular velocity (rad/s).
    pub angular_velocity: DVec3,
    /// Radius (m).
    pub radius: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Material id in the world's material table.
    pub material: MaterialId,
    /// Free or fixed.
    pub mobility: Mobility,
}

impl ParticleSpec {
    /// A free particle at rest.
    pub fn at_rest(position: DVec3, radius: f64, mass: f64, material: MaterialId) -> Self {
        Self {
            position,
            velocity: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
            radius,
            mass,
            material,
            mobility: Mobility::Free,
        }
    }
}

/// All particles, one array per property. Index `i` is the same particle in every array.
///
/// A `Particles` is what a world is built from ([`crate::World::builder`]); once a world
/// owns it, it is read through [`crate::World::particles`] and changed through
/// [`crate::World::particles_mut`], a [`ParticlesMut`] view that cannot change the
/// number of particles (the world's contact histories are kept by index, so a filtered
/// array would attach them to the wrong particles). Particles are removed or reordered
/// by the world's own methods ([`crate::World::remove_particles`],
/// [`crate::World::reorder_particles`]), which carry the histories along.
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// Centre positions (m).
    pub position: Vec<DVec3>,
    /// Velocities (m/s).
    pub velocity: Vec<DVec3>,
    /// Angular velocities (rad/s).
    pub angular_velocity: Vec<DVec3>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Masses (kg).
    pub mass: Vec<f64>,
    /// Moments of inertia about the centre (kg·m²); 2/5 m r² for a solid sphere.
    pub inertia: Vec<f64>,
    /// Material ids.
    pub material: Vec<MaterialId>,
    /// Free or fixed.
    pub mobility: Vec<Mobility>,
    /// Total contact force of the last step, gravity excluded (N). With sleeping on, a
    /// sleeping particle's, and a fixed particle's whose chunk of 512 sleeps, is the one of
    /// the last step it was evaluated. A fixed particle's is computed only with
    /// `WorldConfig::fixed_forces` (zero otherwise).
    pub force: Vec<DVec3>,
    /// Total contact torque of the last step (N·m); for fixed particles as `force`.
    pub torque: Vec<DVec3>,
}

impl Particles {
    /// No particles.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Adds a solid sphere (inertia 2/5 m r²) after checking every field; returns its index.
    pub fn push(&mut self, spec: ParticleSpec) -> Result<usize, DemError> {
        let i = self.len();
        let inertia = 0.4 * spec.mass * spec.radius * spec.radius;
        self.push_with_inertia(spec, inertia)?;
        Ok(i)
    }

    /// Adds a particle with an explicit moment of inertia (kg·m²); returns its index.
    pub fn push_with_inertia(
        &mut self,
        spec: ParticleSpec,
        inertia: f64,
    ) -> Result<usize, DemError> {
        let i = self.len();
        positive(format!("radius of particle {i} (m)"), spec.radius)?;
        positive(format!("mass of particle {i} (kg)"), spec.mass)?;
        positive(
            format!("moment of inertia of particle {i} (kg m^2)"),
            inertia,
        )?;
        finite_vec(format!("position of particle {i}"), spec.position)?;
        finite_vec(format!("velocity of particle {i}"), spec.velocity)?;
        finite_vec(
            format!("angular velocity of particle {i}"),
            spec.angular_velocity,
        )?;
        self.position.push(spec.position);
        self.velocity.push(spec.velocity);
        self.angular_velocity.push(spec.angular_velocity);
        self.radius.push(spec.radius);
        self.mass.push(spec.mass);
        self.inertia.push(inertia);
        self.material.push(spec.material);
        self.mobility.push(spec.mobility);
        self.force.push(DVec3::ZERO);
        self.torque.push(DVec3::ZERO);
        Ok(i)
    }

    /// Largest radius (m), 0 when empty.
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().copied().fold(0.0, f64::max)
    }

    /// Total linear momentum Σ m v (kg·m/s), summed in index order.
    pub fn linear_momentum(&self) -> DVec3 {
        (0..self.len()).fold(DVec3::ZERO, |acc, i| acc + self.mass[i] * self.velocity[i])
    }

    /// Total angular momentum about the origin, Σ (x × m v + I ω) (kg·m²/s).
    pub fn angular_momentum(&self) -> DVec3 {
        (0..self.len()).fold(DVec3::ZERO, |acc, i| {
            acc + self.position[i].cross(self.mass[i] * self.velocity[i])
                + self.inertia[i] * self.angular_velocity[i]
        })
    }

    /// Kinetic energy, translational plus rotational (J).
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len()).fold(0.0, |acc, i| {
            acc + 0.5 * self.mass[i] * self.velocity[i].length_squared()
                + 0.5 * self.inertia[i] * self.angular_velocity[i].length_squared()
        })
    }
}

/// Mutable access to a world's particles that cannot change how many there are: the
/// kinematic state as mutable slices, the model properties (radius, mass, inertia,
/// material, mobility) read-only.
///
/// Why the split: the world keeps every contact history, sleep counter and wall slot by
/// particle index, and its stable step, pair table and listing reach were checked against
/// the radii, masses, materials and mobility it was built with. Slices can be written but
/// not resized, so an index keeps meaning the same particle; the model properties are
/// changed by building a world again (or removing particles,
/// [`crate::World::remove_particles`]).
///
/// Made by [`crate::World::particles_mut`], which marks the neighbour list for a full
/// rebuild and wakes every particle, since positions may have jumped.
#[derive(Debug)]
#[non_exhaustive]
pub struct ParticlesMut<'a> {
    /// Centre positions (m).
    pub position: &'a mut [DVec3],
    /// Velocities (m/s).
    pub velocity: &'a mut [DVec3],
    /// Angular velocities (rad/s).
    pub angular_velocity: &'a mut [DVec3],
    /// Radii (m), read-only.
    pub radius: &'a [f64],
    /// Masses (kg), read-only.
    pub mass: &'a [f64],
    /// Moments of inertia about the centre (kg·m²), read-only.
    pub inertia: &'a [f64],
    /// Material ids, read-only.
    pub material: &'a [MaterialId],
    /// Free or fixed, read-only.
    pub mobility: &'a [Mobility],
    /// Total contact force of the last step (N), read-only: the next step writes it.
    pub force: &'a [DVec3],
    /// Total contact torque of the last step (N·m), read-only likewise.
    pub torque: &'a [DVec3],
}

impl<'a> ParticlesMut<'a> {
    /// The view of `p`: its fields split into disjoint borrows.
    pub(crate) fn new(p: &'a mut Particles) -> Self {
        let Particles {
            position,
            velocity,
            angular_velocity,
            radius,
            mass,
            inertia,
            material,
            mobility,
            force,
            torque,
        } = p;
        Self {
            position,
            velocity,
            angular_velocity,
            radius,
            mass,
            inertia,
            material,
            mobility,
            force,
            torque,
        }
    }

    /// Number of particles (fixed for the life of the view).
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }
}

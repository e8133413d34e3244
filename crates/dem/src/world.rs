//! The world: particles, walls, bodies, materials and the settings of a run, checked
//! once when built.

use glam::DVec3;
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::body::{BodyMotion, RigidBody};
use crate::contact::{ContactLaw, TangentialModel, TangentialState};
use crate::error::{finite_vec, positive, DemError};
use crate::material::{ContactParams, MaterialId, MaterialTable};
use crate::neighbor::NeighborList;
use crate::particles::{Mobility, Particles, ParticlesMut};
use crate::timestep::{self, Candidate, StepLimit};
use crate::wall::PlaneWall;

use crate::builder::WorldBuilder;

/// Settings of a run. Every field has a documented default (`WorldConfig::default`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[non_exhaustive]
pub struct WorldConfig {
    /// Gravitational acceleration (m/s²). Default (0, 0, −9.81).
    pub gravity: DVec3,
    /// Time step (s). Default 1e-5 s (DESIGN §4). Refused above the stable limit.
    pub dt: f64,
    /// The contact law's sub-models. Default: Hooke, literal Voigt dashpot, tangential
    /// history with the cap on the spring (LIGGGHTS), the paper's rolling law.
    pub law: ContactLaw,
    /// Verlet skin (m): pairs within r_i + r_j + skin are listed; the list is rebuilt
    /// when a particle has moved more than half of it. Default 1 mm.
    pub skin: f64,
    /// Factor on the single-contact stable step, for particles in several contacts at
    /// once. Default 0.5.
    pub safety_factor: f64,
    /// A run stops with an error when an overlap exceeds this fraction of the smaller
    /// radius. Default 0.2.
    pub max_overlap_ratio: f64,
    /// At the start, overlaps larger than this fraction of the smaller radius are refused.
    /// Default 0.01.
    pub initial_overlap_ratio: f64,
    /// Sleeping of particles at rest. Default off (every particle integrated).
    pub sleep: SleepConfig,
    /// Whether the contact forces and torques on fixed particles are summed into
    /// `Particles::force` and `torque` every step. Default false: nothing in the dynamics
    /// reads them (a fixed particle does not move), and on a rough base of fixed particles
    /// they are half of a bed's particles; their entries then stay zero. Set it to
    /// measure what a bed's base carries.
    pub fixed_forces: bool,
}

/// Sleeping: a particle that has been quiet for a while stops being integrated (its
/// contacts are not evaluated from its side; it stays exactly where it is, velocity
/// zero) until something wakes it: a neighbour within its list that moves faster than
/// `speed`, or a rigid body whose bounds come within `body_margin`. Cost then follows the
/// moving part of a bed instead of its size.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[non_exhaustive]
pub struct SleepConfig {
    /// Whether particles may sleep. Default false.
    pub enabled: bool,
    /// A particle is quiet below this speed (m/s); a neighbour above it wakes sleepers.
    /// Default 1e-3 m/s.
    pub speed: f64,
    /// ... and below this angular speed (rad/s). Default 0.1 rad/s.
    pub angular_speed: f64,
    /// Consecutive quiet steps before a particle sleeps. Default 200.
    pub quiet_steps: u32,
    /// Particles this close (m) to a rigid body's bounds are kept awake. Default 0.02 m.
    pub body_margin: f64,
}

impl Default for SleepConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            speed: 1e-3,
            angular_speed: 0.1,
            quiet_steps: 200,
            body_margin: 0.02,
        }
    }
}

with_setters!(WorldConfig {
    with_gravity => gravity: DVec3,
    with_dt => dt: f64,
    with_law => law: ContactLaw,
    with_skin => skin: f64,
    with_safety_factor => safety_factor: f64,
    with_max_overlap_ratio => max_overlap_ratio: f64,
    with_initial_overlap_ratio => initial_overlap_ratio: f64,
    with_sleep => sleep: SleepConfig,
    with_fixed_forces => fixed_forces: bool,
});

with_setters!(SleepConfig {
    with_enabled => enabled: bool,
    with_speed => speed: f64,
    with_angular_speed => angular_speed: f64,
    with_quiet_steps => quiet_steps: u32,
    with_body_margin => body_margin: f64,
});

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            gravity: DVec3::new(0.0, 0.0, -9.81),
            dt: 1e-5,
            law: ContactLaw::default(),
            skin: 1e-3,
            safety_factor: 0.5,
            max_overlap_ratio: 0.2,
            initial_overlap_ratio: 0.01,
            sleep: SleepConfig::default(),
            fixed_forces: false,
        }
    }
}

/// Tangential history of one particle–body contact, matched from step to step by the
/// direction of its normal.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BodyContactHistory {
    pub body: u32,
    pub particle: u32,
    pub normal: DVec3,
    pub state: TangentialState,
}

/// Whether a particle sleeps, and for how long it has been quiet.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct SleepState {
    pub asleep: bool,
    pub quiet: u32,
}

/// The model: configuration, materials and their dense pair table, and the stable-step
/// limit; built and checked once by `World::new`, read by every stage.
#[derive(Clone, Debug)]
pub(crate) struct Model {
    /// The settings.
    pub config: WorldConfig,
    /// The material table.
    pub materials: MaterialTable,
    /// Dense pair table, `params[a * n + b]`.
    pub params: Vec<ContactParams>,
    /// Number of materials (the table's side).
    pub n_materials: usize,
    /// The stable step and what limits it.
    pub limit: StepLimit,
    /// Per material: rotation locked (`MaterialTable::lock_rotation`).
    pub locked: Vec<bool>,
}

/// The workspace: neighbour list, per-step scratch and flags, rebuilt from the model and
/// the state (`World::restore`), never saved.
#[derive(Debug)]
pub(crate) struct Workspace {
    /// The neighbour list. Its entries also carry the pair contact history (state,
    /// exported by `World::state`), kept per entry for the pair pass.
    pub list: NeighborList,
    /// Per list entry: the force and torques of the pair at this step (valid where the
    /// entry is touching), written by the pair pass and summed by the particle pass.
    pub pair_out: crate::stage::pairs::PairOut,
    /// The particles as the pair pass reads them, packed (kept by the particle pass).
    pub kin: crate::stage::kinematics::KinCopy,
    /// Set during the pair pass on both particles of every touching pair, for the
    /// particle pass to know whom to gather for; the batched pair pass
    /// (`stage::pair_batch`) sets it only in the chunks that gather particle by particle
    /// (a body touches them), since the others take the one-pass sums, which need none.
    pub pair_flag: Vec<std::sync::atomic::AtomicBool>,
    /// Per particle, with sleeping on, set at the start of the pair pass: whether it can
    /// move this step (free, and awake or woken) ...
    pub pair_active: Vec<bool>,
    /// ... and whether its own entries are scanned (it or a partner can move).
    pub pair_scan: Vec<bool>,
    /// Per chunk of owners: whether the pair pass skips it this step.
    pub pair_skip: Vec<bool>,
    /// Scan every owner's entries, checking each pair (tests compare it with the scan
    /// set). Always false outside the crate's tests.
    pub scan_all: bool,
    /// Gather the pair forces by branching on each entry's touching flag even where the
    /// masked gather applies (tests compare the two). Always false outside the crate's
    /// tests.
    pub branchy_gather: bool,
    /// Run the pair pass entry by entry even where it runs in batches
    /// (`stage::pair_batch`; tests compare the two). Always false outside the crate's
    /// tests.
    pub scalar_pairs: bool,
    /// Per chunk of owners, the smallest gap of the list (`NeighborList::min_gap`).
    pub chunk_gap: Vec<f64>,
    /// Bit w set when wall w was within reach of the particle at the last list build.
    pub wall_near: Vec<u64>,
    /// Per wall, the axis its normal lies along (two components exactly zero), if any;
    /// set at each list build (a wall's normal changes only through `walls_mut`, which
    /// forces one).
    pub wall_axis: Vec<Option<usize>>,
    /// Largest particle radius at the last list build (m).
    pub r_max: f64,
    /// Largest squared displacement of any particle since the last list build, as
    /// measured at the end of each step (m²): bounds how far every particle has moved.
    pub disp_bound2: f64,
    /// Buffers of the body pass, reused from step to step.
    pub body_scratch: crate::stage::bodies::BodyScratch,
    /// Per-particle force (N) and torque (N·m) from bodies, written by the body pass and
    /// consumed (and zeroed) by the particle pass.
    pub body_force: Vec<DVec3>,
    pub body_torque: Vec<DVec3>,
    /// Per chunk of the particle pass: whether any of its particles has a body force.
    pub body_chunks: Vec<bool>,
    /// Wake requests being read this step (made during the last one).
    pub wake_now: Vec<std::sync::atomic::AtomicBool>,
    /// The same per chunk of the particle pass.
    pub chunk_wake_now: Vec<std::sync::atomic::AtomicBool>,
}

/// Particles, walls and rigid bodies under one contact law: the model, the live state
/// (in the layouts the stages want; its saveable form is [`crate::DemState`]) and the
/// workspace.
#[derive(Debug)]
pub struct World {
    /// Built and checked once.
    pub(crate) model: Model,
    // The state, below, up to `work`.
    /// The particles (their radii, masses, inertias, materials and mobility are model).
    pub(crate) particles: Particles,
    /// The plane walls (their materials are model).
    pub(crate) walls: Vec<PlaneWall>,
    /// The rigid bodies (their shapes, materials and mass properties are model).
    pub(crate) bodies: Vec<RigidBody>,
    /// Simulated time (s).
    pub(crate) time: f64,
    /// Steps taken.
    pub(crate) steps: u64,
    /// `wall_stride` entries per particle, laid out by chunk of the particle pass, then
    /// by wall, then by particle (`wall_slot`), so that one wall's histories of
    /// consecutive particles are contiguous.
    pub(crate) wall_history: Vec<TangentialState>,
    /// Walls per particle in `wall_history` (at least 1).
    pub(crate) wall_stride: usize,
    /// Bit w set when the particle touched wall w at the last step.
    pub(crate) wall_touch: Vec<u64>,
    /// Particle–body contact history of the last step, sorted by body, then particle.
    pub(crate) body_history: Vec<BodyContactHistory>,
    /// Sleep state per particle.
    pub(crate) sleep: Vec<SleepState>,
    /// Wake requests made during this step (read at the next).
    pub(crate) wake_next: Vec<std::sync::atomic::AtomicBool>,
    /// The same per chunk of the particle pass.
    pub(crate) chunk_wake_next: Vec<std::sync::atomic::AtomicBool>,
    /// Per chunk of the particle pass: whether it is entirely asleep.
    pub(crate) chunk_dormant: Vec<bool>,
    /// Rebuilt from the state, never saved.
    pub(crate) work: Workspace,
    /// The last good checkpoint written of this world, named by blow-ups (neither model
    /// nor state: bookkeeping of the run).
    pub(crate) checkpoint: Option<std::path::PathBuf>,
    /// The worker threads the steps run on, when the world has its own
    /// (`World::set_threads`); the global rayon pool otherwise (bookkeeping too).
    pub(crate) pool: Option<std::sync::Arc<crate::par::Pool>>,
    /// Which vector instructions the passes use (`World::set_vector_units`; bookkeeping
    /// like the pool: the results do not depend on it).
    pub(crate) vector_units: crate::stage::VectorUnits,
    /// Which copy of the passes runs: `vector_units` resolved on this processor.
    pub(crate) copy: crate::stage::VectorCopy,
}

impl World {
    /// Builds a world after checking everything: parameters, materials of every pair
    /// that can meet, the time step against its stable limit, and initial overlaps.
    ///
    /// The positional form of [`World::builder`], kept for the callers that have every
    /// piece at hand: `World::new(c, m, p, w, b)` is
    /// `World::builder().config(c).materials(m).particles(p).walls(w).bodies(b).build()`.
    pub fn new(
        config: WorldConfig,
        materials: MaterialTable,
        particles: Particles,
        walls: Vec<PlaneWall>,
        bodies: Vec<RigidBody>,
    ) -> Result<Self, DemError> {
        Self::builder()
            .config(config)
            .materials(materials)
            .particles(particles)
            .walls(walls)
            .bodies(bodies)
            .build()
    }

    /// A builder with the default configuration and no materials, particles, walls or
    /// bodies ([`WorldBuilder`]).
    pub fn builder() -> WorldBuilder {
        WorldBuilder::default()
    }

    /// Everything [`World::new`] does but the check of initial overlaps, which a world
    /// rebuilt from a running one (removal, reordering) must not repeat: a loaded bed's
    /// overlaps are the contacts' own, not a placement error.
    pub(crate) fn assemble(
        config: WorldConfig,
        materials: MaterialTable,
        particles: Particles,
        walls: Vec<PlaneWall>,
        bodies: Vec<RigidBody>,
    ) -> Result<Self, DemError> {
        finite_vec("gravity", config.gravity)?;
        positive("time step dt (s)", config.dt)?;
        positive("skin (m)", config.skin)?;
        positive("safety_factor", config.safety_factor)?;
        if config.safety_factor > 1.0 {
            return Err(DemError::InvalidParameter {
                what: "safety_factor".into(),
                value: config.safety_factor,
                valid: "must be in (0, 1]",
            });
        }
        positive("max_overlap_ratio", config.max_overlap_ratio)?;
        positive("initial_overlap_ratio", config.initial_overlap_ratio)?;
        if config.sleep.enabled {
            positive("sleep.speed (m/s)", config.sleep.speed)?;
            positive("sleep.angular_speed (rad/s)", config.sleep.angular_speed)?;
            positive("sleep.body_margin (m)", config.sleep.body_margin)?;
        }
        let nm = materials.len();
        let n = particles.len();
        if particles.velocity.len() != n
            || particles.radius.len() != n
            || particles.mass.len() != n
            || particles.material.len() != n
        {
            return Err(DemError::InvalidParameter {
                what: "particle arrays".into(),
                value: n as f64,
                valid: "all per-particle arrays must have the same length (use Particles::push)",
            });
        }
        for i in 0..n {
            materials.check_id(particles.material[i], &format!("particle {i}"))?;
        }
        for (w, wall) in walls.iter().enumerate() {
            materials.check_id(wall.material, &format!("wall {w}"))?;
            finite_vec(format!("velocity of wall {w}"), wall.velocity)?;
        }
        for (b, body) in bodies.iter().enumerate() {
            materials.check_id(body.material, &format!("body {b}"))?;
            finite_vec(format!("position of body {b}"), body.position)?;
            finite_vec(format!("velocity of body {b}"), body.velocity)?;
            finite_vec(
                format!("angular velocity of body {b}"),
                body.angular_velocity,
            )?;
        }
        // Every pair that can meet must have parameters.
        let mut present = vec![false; nm];
        for &m in &particles.material {
            present[m as usize] = true;
        }
        let mut params = vec![ContactParams::paper_particle(); nm * nm];
        for a in 0..nm {
            for b in 0..nm {
                if let Some(p) = materials.pair(a as u16, b as u16) {
                    params[a * nm + b] = *p;
                }
            }
        }
        let mut candidates = Vec::new();
        let worst = worst_particles(&particles, nm);
        let law = config.law;
        let push = |cands: &mut Vec<Candidate>,
                    p: &ContactParams,
                    inv_m: f64,
                    inv_mt: f64,
                    label: String| {
            let eta_n = law.damping.effective_eta(p.eta_n);
            cands.push(Candidate {
                k: p.k_n,
                eta: eta_n,
                mass: 1.0 / inv_m,
                label: format!("normal {label}"),
            });
            if law.tangential != TangentialModel::None {
                cands.push(Candidate {
                    k: p.k_s,
                    eta: p.eta_s,
                    mass: 1.0 / inv_mt,
                    label: format!("tangential {label}"),
                });
            }
        };
        for a in 0..nm {
            for b in a..nm {
                if !(present[a] && present[b]) {
                    continue;
                }
                let (wa, wb) = (worst[a], worst[b]);
                if wa.inv_mass + wb.inv_mass == 0.0 {
                    continue; // fixed against fixed never interacts
                }
                let p = materials.require(a as u16, b as u16)?;
                let label = format!(
                    "particle-particle '{}'/'{}'",
                    materials.name(a as u16),
                    materials.name(b as u16)
                );
                push(
                    &mut candidates,
                    p,
                    wa.inv_mass + wb.inv_mass,
                    wa.inv_tangential + wb.inv_tangential,
                    label,
                );
            }
        }
        let mut other_sides: Vec<(u16, f64, String)> = walls
            .iter()
            .enumerate()
            .map(|(w, wall)| (wall.material, 0.0, format!("wall {w}")))
            .collect();
        for (b, body) in bodies.iter().enumerate() {
            let inv = if body.motion == BodyMotion::Free {
                1.0 / body.mass
            } else {
                0.0
            };
            other_sides.push((body.material, inv, format!("body {b}")));
        }
        for (mat, inv_other, name) in other_sides {
            for a in 0..nm {
                if !present[a] || worst[a].inv_mass == 0.0 {
                    continue;
                }
                let p = materials.require(a as u16, mat)?;
                let label = format!("particle '{}' with {name}", materials.name(a as u16));
                push(
                    &mut candidates,
                    p,
                    worst[a].inv_mass + inv_other,
                    worst[a].inv_tangential + inv_other,
                    label,
                );
            }
        }
        let limit = timestep::limit(&candidates, config.safety_factor);
        if config.dt > limit.dt {
            return Err(DemError::UnstableTimeStep {
                requested: config.dt,
                limit: limit.dt,
                reason: limit.reason.clone(),
            });
        }
        let bytes = estimate_bytes(n, walls.len());
        const LIMIT: u64 = 16 << 30;
        if bytes > LIMIT {
            return Err(DemError::TooLarge {
                what: format!("a world of {n} particles"),
                bytes,
                limit: LIMIT,
            });
        }
        if walls.len() > 64 {
            return Err(DemError::InvalidParameter {
                what: "number of plane walls".into(),
                value: walls.len() as f64,
                valid: "at most 64; model more complex boundaries as a mesh body",
            });
        }
        let wall_stride = walls.len().max(1);
        let locked: Vec<bool> = (0..nm)
            .map(|m| materials.rotation_locked(m as MaterialId))
            .collect();
        // A locked particle starts without spin, as it will go on.
        let mut particles = particles;
        for (w, &m) in particles
            .angular_velocity
            .iter_mut()
            .zip(&particles.material)
        {
            if locked[m as usize] {
                *w = DVec3::ZERO;
            }
        }
        let mut world = Self {
            model: Model {
                config,
                materials,
                params,
                n_materials: nm,
                limit,
                locked,
            },
            particles,
            walls,
            bodies,
            time: 0.0,
            steps: 0,
            wall_history: vec![
                TangentialState::default();
                n.div_ceil(crate::stage::CHUNK) * crate::stage::CHUNK * wall_stride
            ],
            wall_stride,
            wall_touch: vec![0; n],
            body_history: Vec::new(),
            sleep: vec![SleepState::default(); n],
            wake_next: (0..n)
                .map(|_| std::sync::atomic::AtomicBool::new(false))
                .collect(),
            chunk_wake_next: (0..n.div_ceil(crate::stage::CHUNK))
                .map(|_| std::sync::atomic::AtomicBool::new(false))
                .collect(),
            chunk_dormant: vec![false; n.div_ceil(crate::stage::CHUNK)],
            work: Workspace {
                list: NeighborList::new(config.skin),
                pair_out: Default::default(),
                kin: crate::stage::kinematics::KinCopy::stale(n),
                pair_flag: (0..n)
                    .map(|_| std::sync::atomic::AtomicBool::new(false))
                    .collect(),
                pair_active: Vec::new(),
                pair_scan: Vec::new(),
                pair_skip: Vec::new(),
                scan_all: false,
                branchy_gather: false,
                scalar_pairs: false,
                chunk_gap: Vec::new(),
                wall_near: vec![0; n],
                wall_axis: Vec::new(),
                r_max: 0.0,
                disp_bound2: 0.0,
                body_scratch: Default::default(),
                body_force: vec![DVec3::ZERO; n],
                body_torque: vec![DVec3::ZERO; n],
                body_chunks: vec![false; n.div_ceil(crate::stage::CHUNK)],
                wake_now: (0..n)
                    .map(|_| std::sync::atomic::AtomicBool::new(false))
                    .collect(),
                chunk_wake_now: (0..n.div_ceil(crate::stage::CHUNK))
                    .map(|_| std::sync::atomic::AtomicBool::new(false))
                    .collect(),
            },
            checkpoint: None,
            pool: None,
            vector_units: crate::stage::VectorUnits::process_default(),
            copy: crate::stage::VectorUnits::process_default().copy(),
        };
        world.rebuild_list();
        Ok(world)
    }

    /// The settings.
    pub fn config(&self) -> &WorldConfig {
        &self.model.config
    }

    /// The stable step and what limits it.
    pub fn step_limit(&self) -> &StepLimit {
        &self.model.limit
    }

    /// The particles.
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// A 64-bit hash (FNV-1a over 64-bit words) of the bits of every particle's position,
    /// velocity and angular velocity, in that order: two runs (builds, thread counts,
    /// versions of the solver) with the same hash ended, but for a collision of odds
    /// 2⁻⁶⁴, in the same bits. Benchmarks print it so that a faster variant can be shown
    /// to change no result.
    pub fn motion_checksum(&self) -> u64 {
        let mut h: u64 = 0xcbf29ce484222325;
        let p = &self.particles;
        for v in p
            .position
            .iter()
            .chain(&p.velocity)
            .chain(&p.angular_velocity)
        {
            for c in v.to_array() {
                h ^= c.to_bits();
                h = h.wrapping_mul(0x100000001b3);
            }
        }
        h
    }

    /// Mutable access to the particles' positions, velocities and angular velocities
    /// ([`ParticlesMut`]: slices, so the number of particles cannot change, and the
    /// model properties read-only). The neighbour list is rebuilt in full before the
    /// next step (history of pairs that stay within reach is kept) and every particle is
    /// woken. To remove or reorder particles, with their histories, see
    /// [`World::remove_particles`] and [`World::reorder_particles`].
    pub fn particles_mut(&mut self) -> ParticlesMut<'_> {
        self.work.list.stale = true;
        self.work.kin.fresh = false;
        // Positions may jump anywhere: every particle is searched again.
        self.work.list.full_next = true;
        self.wake_all();
        ParticlesMut::new(&mut self.particles)
    }

    /// The walls.
    pub fn walls(&self) -> &[PlaneWall] {
        &self.walls
    }

    /// Mutable walls (e.g. to move one).
    pub fn walls_mut(&mut self) -> &mut [PlaneWall] {
        // A wall moved by hand may come within reach of other particles.
        self.work.list.stale = true;
        self.work.list.full_next = true;
        &mut self.walls
    }

    /// The rigid bodies.
    pub fn bodies(&self) -> &[RigidBody] {
        &self.bodies
    }

    /// One body, mutable (e.g. to set a kinematic body's pose and velocity).
    pub fn body_mut(&mut self, index: usize) -> Result<&mut RigidBody, DemError> {
        let count = self.bodies.len();
        self.bodies.get_mut(index).ok_or(DemError::NoSuchIndex {
            what: "body",
            index,
            count,
        })
    }

    /// The material table.
    pub fn materials(&self) -> &MaterialTable {
        &self.model.materials
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Neighbour-list builds so far.
    pub fn list_builds(&self) -> u64 {
        self.work.list.builds
    }

    /// Changes the time step, checked against the stable limit.
    pub fn set_dt(&mut self, dt: f64) -> Result<(), DemError> {
        positive("time step dt (s)", dt)?;
        if dt > self.model.limit.dt {
            return Err(DemError::UnstableTimeStep {
                requested: dt,
                limit: self.model.limit.dt,
                reason: self.model.limit.reason.clone(),
            });
        }
        self.model.config.dt = dt;
        Ok(())
    }

    pub(crate) fn check_initial_overlaps(&self) -> Result<(), DemError> {
        let p = &self.particles;
        let ratio = self.model.config.initial_overlap_ratio;
        for (i, k) in self.list_pairs() {
            let j = self.work.list.partner[k] as usize;
            let overlap = p.radius[i] + p.radius[j] - (p.position[i] - p.position[j]).length();
            let tol = ratio * p.radius[i].min(p.radius[j]);
            if overlap > tol {
                return Err(DemError::InitialOverlap {
                    what: format!("particles {i} and {j}"),
                    overlap,
                    tolerance: tol,
                    ratio,
                });
            }
        }
        for (w, wall) in self.walls.iter().enumerate() {
            for i in 0..p.len() {
                let overlap = p.radius[i] - wall.distance(p.position[i]);
                let tol = ratio * p.radius[i];
                if overlap > tol {
                    return Err(DemError::InitialOverlap {
                        what: format!("particle {i} and wall {w}"),
                        overlap,
                        tolerance: tol,
                        ratio,
                    });
                }
            }
        }
        Ok(())
    }

    /// Each listed pair once: (owner, entry).
    fn list_pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.particles.len()).flat_map(move |i| self.work.list.range(i).map(move |k| (i, k)))
    }

    /// Index of the history of particle `i` against wall `w` in `wall_history`.
    #[inline]
    pub(crate) fn wall_slot(&self, i: usize, w: usize) -> usize {
        use crate::stage::CHUNK;
        (i / CHUNK) * CHUNK * self.wall_stride + w * CHUNK + i % CHUNK
    }

    /// Whether particle `i` sleeps (false when out of range).
    pub fn is_asleep(&self, i: usize) -> bool {
        self.sleep.get(i).is_some_and(|s| s.asleep)
    }

    /// Number of free particles that are awake.
    pub fn awake_count(&self) -> usize {
        (0..self.particles.len())
            .filter(|&i| self.particles.mobility[i] == Mobility::Free && !self.sleep[i].asleep)
            .count()
    }

    /// Wakes every particle (e.g. after moving them by hand).
    pub fn wake_all(&mut self) {
        for s in &mut self.sleep {
            s.asleep = false;
            s.quiet = 0;
        }
        self.chunk_dormant.iter_mut().for_each(|d| *d = false);
    }

    /// Elastic energy stored in the normal and tangential springs of all contacts (J).
    pub fn elastic_energy(&self) -> f64 {
        let p = &self.particles;
        let law = &self.model.config.law;
        let nm = self.model.n_materials;
        let mut e = 0.0;
        for (i, k) in self.list_pairs() {
            let j = self.work.list.partner[k] as usize;
            let delta = p.radius[i] + p.radius[j] - (p.position[i] - p.position[j]).length();
            if delta > 0.0 {
                let c = &self.model.params[p.material[i] as usize * nm + p.material[j] as usize];
                e += law.normal_energy(c, delta);
                if law.tangential != TangentialModel::None {
                    e += 0.5 * c.k_s * self.work.list.history[k].xi.length_squared();
                }
            }
        }
        for (w, wall) in self.walls.iter().enumerate() {
            for i in 0..p.len() {
                let delta = p.radius[i] - wall.distance(p.position[i]);
                if delta > 0.0 {
                    let c =
                        &self.model.params[p.material[i] as usize * nm + wall.material as usize];
                    e += law.normal_energy(c, delta);
                    if law.tangential != TangentialModel::None {
                        e += 0.5
                            * c.k_s
                            * self.wall_history[self.wall_slot(i, w)].xi.length_squared();
                    }
                }
            }
        }
        e
    }

    /// Runs this world's steps on `threads` worker threads of its own, instead of the
    /// global rayon pool (which `RAYON_NUM_THREADS` sizes). Results do not depend on it:
    /// every sum is taken in an order fixed by indices and chunks, never by threads.
    /// Refused for zero threads or when the pool cannot be started.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), DemError> {
        let refuse = |valid| DemError::InvalidParameter {
            what: "threads".into(),
            value: threads as f64,
            valid,
        };
        if threads == 0 {
            return Err(refuse("at least 1"));
        }
        let pool = crate::par::build_pool(threads).map_err(refuse)?;
        self.pool = Some(std::sync::Arc::new(pool));
        Ok(())
    }

    /// The worker threads this world's steps run on: its own pool's
    /// ([`World::set_threads`]), else the global pool's.
    pub fn threads(&self) -> usize {
        self.pool
            .as_ref()
            .map_or_else(crate::par::current_num_threads, |p| p.current_num_threads())
    }

    /// Which vector instructions the hot passes of a step run with (default
    /// [`VectorUnits::process_default`](crate::VectorUnits::process_default), itself
    /// [`VectorUnits::Detect`](crate::VectorUnits) unless set: the widest the processor
    /// has, AVX-512 or AVX2).
    /// Results do not depend on it, bit for bit; only the speed does.
    pub fn set_vector_units(&mut self, units: crate::stage::VectorUnits) {
        self.vector_units = units;
        self.copy = units.copy();
    }

    /// The vector instructions asked for ([`World::set_vector_units`]) and the copy of
    /// the passes in use on this processor.
    pub fn vector_units(&self) -> (crate::stage::VectorUnits, crate::stage::VectorCopy) {
        (self.vector_units, self.copy)
    }

    /// Runs `f` on this world's pool, if it has one.
    pub(crate) fn on_pool<R: Send>(&mut self, f: impl FnOnce(&mut Self) -> R + Send) -> R {
        match self.pool.clone() {
            Some(pool) => pool.install(|| f(self)),
            None => f(self),
        }
    }

    /// Gravitational potential energy −Σ m g·x of the free particles (J).
    pub fn potential_energy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .filter(|&i| p.mobility[i] == Mobility::Free)
            .map(|i| -p.mass[i] * self.model.config.gravity.dot(p.position[i]))
            .sum()
    }
}

impl Clone for World {
    fn clone(&self) -> Self {
        use std::sync::atomic::{AtomicBool, Ordering};
        let copy = |v: &Vec<AtomicBool>| {
            v.iter()
                .map(|a| AtomicBool::new(a.load(Ordering::Relaxed)))
                .collect()
        };
        Self {
            model: self.model.clone(),
            particles: self.particles.clone(),
            walls: self.walls.clone(),
            bodies: self.bodies.clone(),
            time: self.time,
            steps: self.steps,
            wall_history: self.wall_history.clone(),
            wall_stride: self.wall_stride,
            wall_touch: self.wall_touch.clone(),
            body_history: self.body_history.clone(),
            sleep: self.sleep.clone(),
            wake_next: copy(&self.wake_next),
            chunk_wake_next: copy(&self.chunk_wake_next),
            chunk_dormant: self.chunk_dormant.clone(),
            work: Workspace {
                list: self.work.list.clone(),
                pair_out: self.work.pair_out.clone(),
                kin: self.work.kin.clone(),
                pair_flag: copy(&self.work.pair_flag),
                pair_active: self.work.pair_active.clone(),
                pair_scan: self.work.pair_scan.clone(),
                pair_skip: self.work.pair_skip.clone(),
                scan_all: self.work.scan_all,
                branchy_gather: self.work.branchy_gather,
                scalar_pairs: self.work.scalar_pairs,
                chunk_gap: self.work.chunk_gap.clone(),
                wall_near: self.work.wall_near.clone(),
                wall_axis: self.work.wall_axis.clone(),
                r_max: self.work.r_max,
                disp_bound2: self.work.disp_bound2,
                body_scratch: Default::default(),
                body_force: self.work.body_force.clone(),
                body_torque: self.work.body_torque.clone(),
                body_chunks: self.work.body_chunks.clone(),
                wake_now: copy(&self.work.wake_now),
                chunk_wake_now: copy(&self.work.chunk_wake_now),
            },
            checkpoint: self.checkpoint.clone(),
            pool: self.pool.clone(),
            vector_units: self.vector_units,
            copy: self.copy,
        }
    }
}

#[derive(Clone, Copy, Default)]
struct Worst {
    inv_mass: f64,
    inv_tangential: f64,
}

/// Per material, the largest 1/m and 1/m + r²/I among its free particles (the lightest
/// contact partners limit the step).
fn worst_particles(p: &Particles, nm: usize) -> Vec<Worst> {
    let mut w = vec![Worst::default(); nm];
    for i in 0..p.len() {
        if p.mobility[i] == Mobility::Fixed {
            continue;
        }
        let m = p.material[i] as usize;
        let inv = 1.0 / p.mass[i];
        let inv_t = inv + p.radius[i] * p.radius[i] / p.inertia[i];
        w[m].inv_mass = w[m].inv_mass.max(inv);
        w[m].inv_tangential = w[m].inv_tangential.max(inv_t);
    }
    w
}

/// Rough memory need (bytes): per-particle arrays plus ~8 listed pairs per particle.
fn estimate_bytes(n: usize, walls: usize) -> u64 {
    let per_particle = 10 * 24 + 4 * 8 + 32 * walls.max(1) + 8 * (4 + 4 + 4 + 32 + 72);
    (n as u64) * per_particle as u64
}

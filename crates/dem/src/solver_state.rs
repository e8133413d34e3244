//! The solver's state: everything a run needs to continue bit for bit, and nothing else.
//!
//! A [`World`] is three parts:
//!
//! - the *model*: the configuration, the material pair table, the contact law, the
//!   particles' radii, masses, inertias, materials and mobility, the walls' and bodies'
//!   materials and shapes, and the stable-step limit; built and checked once, by
//!   [`World::builder`] (or [`World::new`]);
//! - the *state* ([`DemState`]): what changes as the run goes on (below); it is what a
//!   restart file holds ([`DemState::write`], [`DemState::read`]);
//! - the *workspace*: the neighbour list and its transposed index, the cell grid, the
//!   pair results, the body pass's buffers, per-chunk flags; rebuilt from the model and
//!   the state ([`World::restore`]), never saved.
//!
//! One thing the workspace derives needs a field of the state: the neighbour list is a
//! function of the positions at its last build (a partial build gives the list a full
//! one would, entry for entry), and with sleeping on, who wakes whom follows the list.
//! The state therefore keeps those positions ([`ParticleState::list_reference`]), and a
//! restored world builds its list from them.

use glam::{DQuat, DVec3};
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::contact::TangentialState;
use crate::error::DemError;
use crate::particles::Mobility;
use crate::stage::CHUNK;
use crate::world::{BodyContactHistory, SleepState, World};

/// The state of a [`World`]: particles, walls, bodies, every contact history, sleep and
/// wake flags, time and step count. Restoring it into a world built from the same model
/// ([`World::restore`]) continues the run bit for bit, on any number of threads.
#[derive(Clone, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub struct DemState {
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// The particles' kinematics and last contact forces.
    pub particles: ParticleState,
    /// The plane walls, in the world's order.
    pub walls: Vec<WallState>,
    /// The rigid bodies, in the world's order.
    pub bodies: Vec<BodyState>,
    /// Live particle–particle contact history, one entry per touching pair, from the
    /// owner's side (`owner < partner`), ascending by (owner, partner).
    pub pair_history: Vec<PairHistory>,
    /// Live particle–wall contact history, ascending by (particle, wall).
    pub wall_history: Vec<WallHistory>,
    /// Live particle–body contact history, ascending by (body, particle), several
    /// entries per pair when a particle touches the mesh at several features.
    pub body_history: Vec<BodyHistory>,
    /// Sleep counters and wake flags.
    pub sleep: SleepFlags,
}

/// Per particle, what changes during a run. Index `i` is particle `i` of the world.
#[derive(Clone, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub struct ParticleState {
    /// Centre positions (m).
    pub position: Vec<DVec3>,
    /// Velocities (m/s).
    pub velocity: Vec<DVec3>,
    /// Angular velocities (rad/s).
    pub angular_velocity: Vec<DVec3>,
    /// Contact force of the last step it was evaluated (N).
    pub force: Vec<DVec3>,
    /// Contact torque of the last step it was evaluated (N·m).
    pub torque: Vec<DVec3>,
    /// Positions at the neighbour list's last build (m); the restored world builds its
    /// list there.
    pub list_reference: Vec<DVec3>,
    /// Whether the list is to be rebuilt before the next step.
    pub list_stale: bool,
}

/// A plane wall's pose and motion.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub struct WallState {
    /// A point on the plane (m).
    pub point: DVec3,
    /// Unit normal.
    pub normal: DVec3,
    /// Velocity of the wall's translation (m/s).
    pub velocity: DVec3,
}

/// A rigid body's pose, velocities and last contact wrench.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub struct BodyState {
    /// World position of the body frame's origin (m).
    pub position: DVec3,
    /// Orientation, body frame to world (unit quaternion).
    pub orientation: DQuat,
    /// Velocity of the centre of mass (m/s).
    pub velocity: DVec3,
    /// Angular velocity, world axes (rad/s).
    pub angular_velocity: DVec3,
    /// Contact force of the last step (N).
    pub contact_force: DVec3,
    /// Contact torque of the last step about the centre of mass (N·m).
    pub contact_torque: DVec3,
}

/// The tangential history of one contact.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub struct History {
    /// Tangential spring displacement ξ (m).
    pub xi: DVec3,
    /// Whether the contact slides.
    pub sliding: bool,
}

/// A touching particle pair's history, as seen from the owner (the lower index).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub struct PairHistory {
    /// The lower particle index.
    pub owner: u32,
    /// The higher particle index.
    pub partner: u32,
    /// Its history.
    pub history: History,
}

/// A particle–wall contact's history.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub struct WallHistory {
    /// The particle.
    pub particle: u32,
    /// The wall's index.
    pub wall: u16,
    /// Its history.
    pub history: History,
}

/// A particle–body contact's history, matched at the next step by its normal.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub struct BodyHistory {
    /// The body's index.
    pub body: u32,
    /// The particle.
    pub particle: u32,
    /// The contact normal, world axes (unit).
    pub normal: DVec3,
    /// Its history.
    pub history: History,
}

/// Sleep counters and wake flags. Per particle, and per chunk of [`DemState::CHUNK`]
/// particles (the particle pass's work unit).
#[derive(Clone, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
pub struct SleepFlags {
    /// Per particle: whether it sleeps.
    pub asleep: Vec<bool>,
    /// Per particle: consecutive quiet steps so far.
    pub quiet: Vec<u32>,
    /// Per particle: woken by a moving neighbour during the last step (read at the next).
    pub wake: Vec<bool>,
    /// Per chunk: the same, for the chunk.
    pub chunk_wake: Vec<bool>,
    /// Per chunk: whether all its particles sleep (or are fixed).
    pub chunk_dormant: Vec<bool>,
}

impl DemState {
    /// Particles per chunk in [`SleepFlags`]' per-chunk arrays.
    pub const CHUNK: usize = CHUNK;
}

impl From<TangentialState> for History {
    fn from(h: TangentialState) -> Self {
        Self {
            xi: h.xi,
            sliding: h.sliding,
        }
    }
}

impl From<History> for TangentialState {
    fn from(h: History) -> Self {
        Self {
            xi: h.xi,
            sliding: h.sliding,
        }
    }
}

impl World {
    /// The state: everything a continuation needs ([`DemState`]).
    pub fn state(&self) -> DemState {
        use std::sync::atomic::Ordering::Relaxed;
        let n = self.particles.len();
        let p = &self.particles;
        let l = &self.work.list;
        let mut pair_history = Vec::new();
        for i in 0..n.min(l.offsets.len().saturating_sub(1)) {
            for k in l.range(i) {
                if l.touching[k] {
                    pair_history.push(PairHistory {
                        owner: i as u32,
                        partner: l.partner[k],
                        history: l.history[k].into(),
                    });
                }
            }
        }
        let mut wall_history = Vec::new();
        for i in 0..n {
            for w in 0..self.walls.len() {
                if self.wall_touch[i] & (1u64 << w) != 0 {
                    wall_history.push(WallHistory {
                        particle: i as u32,
                        wall: w as u16,
                        history: self.wall_history[self.wall_slot(i, w)].into(),
                    });
                }
            }
        }
        let reference = if l.reference.len() == n {
            l.reference.clone()
        } else {
            p.position.clone()
        };
        DemState {
            time: self.time,
            steps: self.steps,
            particles: ParticleState {
                position: p.position.clone(),
                velocity: p.velocity.clone(),
                angular_velocity: p.angular_velocity.clone(),
                force: p.force.clone(),
                torque: p.torque.clone(),
                list_reference: reference,
                list_stale: l.stale,
            },
            walls: self
                .walls
                .iter()
                .map(|w| WallState {
                    point: w.point,
                    normal: w.normal,
                    velocity: w.velocity,
                })
                .collect(),
            bodies: self
                .bodies
                .iter()
                .map(|b| BodyState {
                    position: b.position,
                    orientation: b.orientation,
                    velocity: b.velocity,
                    angular_velocity: b.angular_velocity,
                    contact_force: b.contact_force,
                    contact_torque: b.contact_torque,
                })
                .collect(),
            pair_history,
            wall_history,
            body_history: self
                .body_history
                .iter()
                .map(|h| BodyHistory {
                    body: h.body,
                    particle: h.particle,
                    normal: h.normal,
                    history: h.state.into(),
                })
                .collect(),
            sleep: SleepFlags {
                asleep: self.sleep.iter().map(|s| s.asleep).collect(),
                quiet: self.sleep.iter().map(|s| s.quiet).collect(),
                wake: self.wake_next.iter().map(|a| a.load(Relaxed)).collect(),
                chunk_wake: self
                    .chunk_wake_next
                    .iter()
                    .map(|a| a.load(Relaxed))
                    .collect(),
                chunk_dormant: self.chunk_dormant.clone(),
            },
        }
    }

    /// Writes the state to `path` ([`DemState::write`]: temporary file, synced, renamed)
    /// and remembers `path` as the last good checkpoint, which a later blow-up names.
    pub fn save_state(&mut self, path: &std::path::Path) -> Result<(), crate::StateFileError> {
        self.state().write(path)?;
        self.checkpoint = Some(path.to_path_buf());
        Ok(())
    }

    /// Sets the last good checkpoint that blow-ups name, for a run loop that writes the
    /// state into a checkpoint of its own (with the board's and recorders' state); `None`
    /// forgets it.
    pub fn set_last_checkpoint(&mut self, path: Option<std::path::PathBuf>) {
        self.checkpoint = path;
    }

    /// The last good checkpoint, if one was written or set.
    pub fn last_checkpoint(&self) -> Option<&std::path::Path> {
        self.checkpoint.as_deref()
    }

    /// Restores a state taken ([`World::state`]) from a world built from the same model:
    /// the same particles (radii, masses, materials, mobility), walls and bodies. Checks
    /// every size, index, order and value first and leaves the world unchanged when one
    /// is wrong; then rebuilds the workspace (the neighbour list at the state's list
    /// positions, wall reach, per-chunk gaps and flags).
    pub fn restore(&mut self, s: &DemState) -> Result<(), DemError> {
        self.check_state(s)?;
        use std::sync::atomic::Ordering::Relaxed;
        let n = self.particles.len();
        self.time = s.time;
        self.steps = s.steps;
        let ps = &s.particles;
        self.work.kin.fresh = false;
        {
            let p = &mut self.particles;
            p.position.clone_from(&ps.position);
            p.velocity.clone_from(&ps.velocity);
            p.angular_velocity.clone_from(&ps.angular_velocity);
            p.force.clone_from(&ps.force);
            p.torque.clone_from(&ps.torque);
        }
        for (w, ws) in self.walls.iter_mut().zip(&s.walls) {
            w.point = ws.point;
            w.normal = ws.normal;
            w.velocity = ws.velocity;
        }
        for (b, bs) in self.bodies.iter_mut().zip(&s.bodies) {
            b.position = bs.position;
            b.orientation = bs.orientation;
            b.velocity = bs.velocity;
            b.angular_velocity = bs.angular_velocity;
            b.contact_force = bs.contact_force;
            b.contact_torque = bs.contact_torque;
        }
        // The list as it was: built (in full) at the positions of its last build.
        let (builds, partial) = (self.work.list.builds, self.work.list.partial_builds);
        self.particles.position.clone_from(&ps.list_reference);
        self.work.list = crate::neighbor::NeighborList::new(self.model.config.skin);
        self.work.wall_near.clear();
        self.rebuild_list();
        self.work.list.builds = builds + 1;
        self.work.list.partial_builds = partial;
        self.particles.position.clone_from(&ps.position);
        let reference = &ps.list_reference;
        // `reference` now holds the list positions again; displacements since them bound
        // how far gaps have closed.
        self.work.disp_bound2 = self
            .particles
            .position
            .iter()
            .zip(reference)
            .map(|(x, r)| (*x - *r).length_squared())
            .fold(0.0, f64::max);
        for h in &s.pair_history {
            let (i, j) = (h.owner as usize, h.partner as usize);
            // check_state made sure it is listed (the list's own test, at the list
            // positions).
            let Some(k) = self.work.list.entry(i, j) else {
                continue;
            };
            self.work.list.history[k] = h.history.into();
            self.work.list.touching[k] = true;
            self.work.list.min_gap[i] = f64::NEG_INFINITY;
        }
        self.work.chunk_gap = self.work.list.chunk_min_gap(CHUNK);
        self.work.list.stale = ps.list_stale;
        self.wall_touch.iter_mut().for_each(|t| *t = 0);
        self.wall_history
            .iter_mut()
            .for_each(|h| *h = TangentialState::default());
        for h in &s.wall_history {
            let (i, w) = (h.particle as usize, h.wall as usize);
            self.wall_touch[i] |= 1u64 << w;
            let slot = self.wall_slot(i, w);
            self.wall_history[slot] = h.history.into();
        }
        self.body_history = s
            .body_history
            .iter()
            .map(|h| BodyContactHistory {
                body: h.body,
                particle: h.particle,
                normal: h.normal,
                state: h.history.into(),
            })
            .collect();
        self.work.body_scratch = Default::default();
        self.work
            .body_force
            .iter_mut()
            .for_each(|f| *f = DVec3::ZERO);
        self.work
            .body_torque
            .iter_mut()
            .for_each(|f| *f = DVec3::ZERO);
        self.work.body_chunks.iter_mut().for_each(|f| *f = false);
        let sl = &s.sleep;
        for i in 0..n {
            self.sleep[i] = SleepState {
                asleep: sl.asleep[i],
                quiet: sl.quiet[i],
            };
            self.wake_next[i].store(sl.wake[i], Relaxed);
            self.work.wake_now[i].store(false, Relaxed);
            self.work.pair_flag[i].store(false, Relaxed);
        }
        for c in 0..self.chunk_dormant.len() {
            self.chunk_wake_next[c].store(sl.chunk_wake[c], Relaxed);
            self.work.chunk_wake_now[c].store(false, Relaxed);
            self.chunk_dormant[c] = sl.chunk_dormant[c];
        }
        self.work.pair_out = Default::default();
        Ok(())
    }

    /// Every check [`World::restore`] makes before it changes anything.
    fn check_state(&self, s: &DemState) -> Result<(), DemError> {
        let n = self.particles.len();
        let chunks = n.div_ceil(CHUNK);
        let bad = |what: String, value: f64, valid: &'static str| DemError::InvalidParameter {
            what: format!("{what} in the restored state"),
            value,
            valid,
        };
        let same = "must match the world it is restored into (same particles, walls, bodies)";
        let ps = &s.particles;
        let sl = &s.sleep;
        for (name, len, want) in [
            ("number of particle positions", ps.position.len(), n),
            ("number of particle velocities", ps.velocity.len(), n),
            ("number of angular velocities", ps.angular_velocity.len(), n),
            ("number of particle forces", ps.force.len(), n),
            ("number of particle torques", ps.torque.len(), n),
            ("number of list positions", ps.list_reference.len(), n),
            ("number of sleep flags", sl.asleep.len(), n),
            ("number of quiet counters", sl.quiet.len(), n),
            ("number of wake flags", sl.wake.len(), n),
            ("number of chunk wake flags", sl.chunk_wake.len(), chunks),
            (
                "number of chunk dormant flags",
                sl.chunk_dormant.len(),
                chunks,
            ),
            ("number of walls", s.walls.len(), self.walls.len()),
            ("number of bodies", s.bodies.len(), self.bodies.len()),
        ] {
            if len != want {
                return Err(bad(name.into(), len as f64, same));
            }
        }
        if !s.time.is_finite() {
            return Err(bad("time (s)".into(), s.time, "must be finite"));
        }
        let arrays = [
            ("position", &ps.position),
            ("velocity", &ps.velocity),
            ("angular velocity", &ps.angular_velocity),
            ("force", &ps.force),
            ("torque", &ps.torque),
            ("list position", &ps.list_reference),
        ];
        for (name, v) in arrays {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(bad(
                    format!("{name} of particle {i}"),
                    f64::NAN,
                    "must be finite",
                ));
            }
        }
        // Positions far beyond any bed: the cell grid of the list could not hold them.
        const FAR: f64 = 1e6;
        for (name, v) in [
            ("position", &ps.position),
            ("list position", &ps.list_reference),
        ] {
            if let Some(i) = v.iter().position(|x| x.abs().max_element() > FAR) {
                return Err(bad(
                    format!("{name} of particle {i} (m)"),
                    v[i].abs().max_element(),
                    "must be within 1e6 m of the origin",
                ));
            }
        }
        for (w, ws) in s.walls.iter().enumerate() {
            let ok = ws.point.is_finite()
                && ws.velocity.is_finite()
                && (ws.normal.length() - 1.0).abs() < 1e-9;
            if !ok {
                return Err(bad(
                    format!("pose of wall {w}"),
                    ws.normal.length(),
                    "point and velocity finite, normal of unit length",
                ));
            }
        }
        for (b, bs) in s.bodies.iter().enumerate() {
            let ok = bs.position.is_finite()
                && bs.velocity.is_finite()
                && bs.angular_velocity.is_finite()
                && bs.contact_force.is_finite()
                && bs.contact_torque.is_finite()
                && bs.orientation.is_finite()
                && (bs.orientation.length() - 1.0).abs() < 1e-9;
            if !ok {
                return Err(bad(
                    format!("pose or velocity of body {b}"),
                    bs.orientation.length(),
                    "finite, with a unit orientation quaternion",
                ));
            }
        }
        // The list the state's pairs must be found in: built at the list positions.
        let allowed = |i: usize, j: usize| {
            let m = &self.particles.mobility;
            !(m[i] == Mobility::Fixed && m[j] == Mobility::Fixed)
        };
        let mut prev: Option<(u32, u32)> = None;
        for h in &s.pair_history {
            let (i, j) = (h.owner, h.partner);
            if i >= j || j as usize >= n || prev.is_some_and(|p| p >= (i, j)) {
                return Err(bad(
                    format!("pair history entry ({i}, {j})"),
                    j as f64,
                    "owner below partner, both particles of the world, ascending, once each",
                ));
            }
            prev = Some((i, j));
            let (iu, ju) = (i as usize, j as usize);
            // The list's own test (neighbor.rs), bit for bit (the positions are finite).
            let reach =
                self.particles.radius[iu] + self.particles.radius[ju] + self.model.config.skin;
            let d2 = (ps.list_reference[ju] - ps.list_reference[iu]).length_squared();
            if !allowed(iu, ju) || d2 >= reach * reach || !h.history.xi.is_finite() {
                return Err(bad(
                    format!("pair history entry ({i}, {j})"),
                    d2.sqrt(),
                    "a pair within listing reach at the list positions, finite history",
                ));
            }
        }
        let mut prev: Option<(u32, u16)> = None;
        for h in &s.wall_history {
            let key = (h.particle, h.wall);
            if h.particle as usize >= n
                || h.wall as usize >= self.walls.len()
                || prev.is_some_and(|p| p >= key)
                || !h.history.xi.is_finite()
            {
                return Err(bad(
                    format!("wall history entry ({}, {})", h.particle, h.wall),
                    h.wall as f64,
                    "a particle and a wall of the world, ascending, once each, finite history",
                ));
            }
            prev = Some(key);
        }
        let mut prev: Option<(u32, u32)> = None;
        for h in &s.body_history {
            let key = (h.body, h.particle);
            if h.body as usize >= self.bodies.len()
                || h.particle as usize >= n
                || prev.is_some_and(|p| p > key)
                || !h.history.xi.is_finite()
                || !h.normal.is_finite()
            {
                return Err(bad(
                    format!("body history entry ({}, {})", h.body, h.particle),
                    h.particle as f64,
                    "a body and a particle of the world, ascending, finite history and normal",
                ));
            }
            prev = Some(key);
        }
        Ok(())
    }
}

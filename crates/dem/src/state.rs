//! The particles' part of a world's state, for the bed cache (crates/bed/src/cache.rs):
//! positions, velocities, pair and wall contact history and sleep flags. It leaves out
//! the bodies, their contact history, the walls' poses, the sleep counters and wake
//! flags and the neighbour list's positions, so it does not continue a run bit for bit:
//! a restart uses the complete state, [`crate::DemState`] ([`World::state`],
//! [`World::restore`]). A [`WorldState`] may be imported into a world with other bodies
//! (a settled bed under a board that was not there when it settled).

use glam::DVec3;

use crate::contact::TangentialState;
use crate::error::DemError;
use crate::world::World;

/// The particles' part of a world's state (see the module's documentation for what it
/// leaves out). Particles keep their indices; contact history is stored by the pair's
/// indices, so a restored world rebuilds its lists and finds it again.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct WorldState {
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// Particle positions (m).
    pub position: Vec<DVec3>,
    /// Particle velocities (m/s).
    pub velocity: Vec<DVec3>,
    /// Particle angular velocities (rad/s).
    pub angular_velocity: Vec<DVec3>,
    /// Live particle–particle history: (particle, partner, state), each direction.
    pub pair_history: Vec<(u32, u32, TangentialState)>,
    /// Live particle–wall history: (particle, wall, state).
    pub wall_history: Vec<(u32, u16, TangentialState)>,
    /// Which particles sleep.
    pub asleep: Vec<bool>,
}

impl World {
    /// The current dynamic state.
    pub fn export_state(&self) -> WorldState {
        let n = self.particles.len();
        // Each direction, by particle then partner: the partner's history is the
        // negation of the owner's.
        let l = &self.work.list;
        let mut pair_history = Vec::new();
        for i in 0..n {
            for r in l.rev_range(i) {
                let k = l.rev_entry[r] as usize;
                if l.touching[k] {
                    let h = l.history[k];
                    let mirrored = TangentialState { xi: -h.xi, ..h };
                    pair_history.push((i as u32, l.rev_owner[r], mirrored));
                }
            }
            for k in l.range(i) {
                if l.touching[k] {
                    pair_history.push((i as u32, l.partner[k], l.history[k]));
                }
            }
        }
        let mut wall_history = Vec::new();
        for i in 0..n {
            for w in 0..self.walls.len() {
                if self.wall_touch[i] & (1u64 << w) != 0 {
                    wall_history.push((
                        i as u32,
                        w as u16,
                        self.wall_history[self.wall_slot(i, w)],
                    ));
                }
            }
        }
        WorldState {
            time: self.time,
            steps: self.steps,
            position: self.particles.position.clone(),
            velocity: self.particles.velocity.clone(),
            angular_velocity: self.particles.angular_velocity.clone(),
            pair_history,
            wall_history,
            asleep: self.sleep.iter().map(|s| s.asleep).collect(),
        }
    }

    /// Restores a state exported from a world with the same particles, walls and
    /// materials. Checks sizes and indices; the neighbour list is rebuilt.
    pub fn import_state(&mut self, s: &WorldState) -> Result<(), DemError> {
        let n = self.particles.len();
        let bad = |what: &str, value: usize| DemError::InvalidParameter {
            what: format!("{what} in the imported state"),
            value: value as f64,
            valid: "must match the world (same particles and walls)",
        };
        if s.position.len() != n
            || s.velocity.len() != n
            || s.angular_velocity.len() != n
            || s.asleep.len() != n
        {
            return Err(bad("particle count", s.position.len()));
        }
        for (i, x) in s.position.iter().enumerate() {
            if !x.is_finite() || !s.velocity[i].is_finite() || !s.angular_velocity[i].is_finite() {
                return Err(bad("non-finite state of particle", i));
            }
        }
        for &(i, j, _) in &s.pair_history {
            if i as usize >= n || j as usize >= n {
                return Err(bad("pair history index", i.max(j) as usize));
            }
        }
        for &(i, w, _) in &s.wall_history {
            if i as usize >= n || w as usize >= self.walls.len() {
                return Err(bad("wall history index", i as usize));
            }
        }
        self.time = s.time;
        self.steps = s.steps;
        self.work.kin.fresh = false;
        self.particles.position.clone_from(&s.position);
        self.particles.velocity.clone_from(&s.velocity);
        self.particles
            .angular_velocity
            .clone_from(&s.angular_velocity);
        self.work.list.full_next = true;
        self.rebuild_list();
        self.work
            .list
            .history
            .iter_mut()
            .for_each(|h| *h = TangentialState::default());
        self.work.list.touching.iter_mut().for_each(|t| *t = false);
        // The owner's direction first; the other one only where the owner's is missing.
        for owner_side in [true, false] {
            for &(i, j, h) in &s.pair_history {
                if (i < j) != owner_side {
                    continue;
                }
                if let Some(k) = self.work.list.entry(i as usize, j as usize) {
                    if owner_side {
                        self.work.list.history[k] = h;
                    } else if !self.work.list.touching[k] {
                        self.work.list.history[k] = TangentialState { xi: -h.xi, ..h };
                    } else {
                        continue;
                    }
                    self.work.list.touching[k] = true;
                    // Live history: the owner's scan may not be skipped.
                    self.work.list.min_gap[i.min(j) as usize] = f64::NEG_INFINITY;
                }
            }
        }
        self.work.chunk_gap = self.work.list.chunk_min_gap(crate::stage::CHUNK);
        self.wall_touch.iter_mut().for_each(|t| *t = 0);
        self.wall_history
            .iter_mut()
            .for_each(|h| *h = TangentialState::default());
        for &(i, w, h) in &s.wall_history {
            self.wall_touch[i as usize] |= 1u64 << w;
            let slot = self.wall_slot(i as usize, w as usize);
            self.wall_history[slot] = h;
        }
        for (st, &a) in self.sleep.iter_mut().zip(&s.asleep) {
            st.asleep = a;
            st.quiet = 0;
        }
        self.chunk_dormant.iter_mut().for_each(|d| *d = false);
        Ok(())
    }
}

//! The dynamic state of a world, for restart files and caches: positions, velocities,
//! contact history and sleep, everything a run needs to continue bit for bit.

use glam::DVec3;

use crate::contact::TangentialState;
use crate::error::DemError;
use crate::world::World;

/// A world's dynamic state. Particles keep their indices; contact history is stored by
/// the pair's indices, so a restored world rebuilds its lists and finds it again.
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
        let mut pair_history = Vec::new();
        for i in 0..n {
            for k in self.list.range(i) {
                if self.list.touching[k] {
                    pair_history.push((i as u32, self.list.partner[k], self.list.history[k]));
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
                        self.wall_history[i * self.wall_stride + w],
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
        self.particles.position.clone_from(&s.position);
        self.particles.velocity.clone_from(&s.velocity);
        self.particles
            .angular_velocity
            .clone_from(&s.angular_velocity);
        self.rebuild_list();
        self.list
            .history
            .iter_mut()
            .for_each(|h| *h = TangentialState::default());
        self.list.touching.iter_mut().for_each(|t| *t = false);
        for &(i, j, h) in &s.pair_history {
            let r = self.list.range(i as usize);
            let partners = &self.list.partner[r.clone()];
            if let Ok(pos) = partners.binary_search(&j) {
                self.list.history[r.start + pos] = h;
                self.list.touching[r.start + pos] = true;
            }
        }
        self.wall_touch.iter_mut().for_each(|t| *t = 0);
        self.wall_history
            .iter_mut()
            .for_each(|h| *h = TangentialState::default());
        for &(i, w, h) in &s.wall_history {
            self.wall_touch[i as usize] |= 1u64 << w;
            self.wall_history[i as usize * self.wall_stride + w as usize] = h;
        }
        for (st, &a) in self.sleep.iter_mut().zip(&s.asleep) {
            st.asleep = a;
            st.quiet = 0;
            // Both halves of the double buffer must hold the restored state.
            st.copies_owed = u8::from(a);
        }
        self.chunk_dormant.iter_mut().for_each(|d| *d = false);
        Ok(())
    }
}

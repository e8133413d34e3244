//! Stage 1, refresh neighbours: the Verlet list rebuilt when it is stale (partially,
//! from the particles that moved, where the list allows it), the walls within reach
//! found again, and the wake requests of the last step made this step's.

use glam::DVec3;

use super::CHUNK;
use crate::particles::Mobility;
use crate::world::World;

impl World {
    /// Stage 1: rebuilds the list if it is stale and reads (and clears) the wake requests
    /// made during the last step. Returns whether the list was rebuilt.
    pub(crate) fn refresh_neighbours(&mut self) -> bool {
        let rebuilt = self.work.list.stale;
        if rebuilt {
            self.rebuild_list();
        }
        // Wake requests made during the last step are read (and cleared) now.
        std::mem::swap(&mut self.work.wake_now, &mut self.wake_next);
        std::mem::swap(&mut self.work.chunk_wake_now, &mut self.chunk_wake_next);
        rebuilt
    }

    /// Rebuilds the neighbour list from the particles' positions, and what derives from
    /// it: the chunks' smallest gaps and the walls within reach of each particle.
    pub(crate) fn rebuild_list(&mut self) {
        // The entries are laid out anew: the pair results no longer match them.
        self.work.pair_out.clean = false;
        let mobility = &self.particles.mobility;
        self.work
            .list
            .update(&self.particles.position, &self.particles.radius, |i, j| {
                !(mobility[i] == Mobility::Fixed && mobility[j] == Mobility::Fixed)
            });
        self.work.r_max = self.particles.max_radius();
        self.work.disp_bound2 = 0.0;
        self.work.chunk_gap = self.work.list.chunk_min_gap(CHUNK);
        self.work.wall_axis = self
            .walls
            .iter()
            .map(|w| {
                let n = w.normal.to_array();
                let zeros = n.iter().filter(|c| **c == 0.0).count();
                (zeros == 2)
                    .then(|| n.iter().position(|c| *c != 0.0))
                    .flatten()
            })
            .collect();
        // Walls a particle can reach before the next build (it moves less than half the
        // skin meanwhile); moving walls are always checked.
        let skin = self.model.config.skin;
        let p = &self.particles;
        let walls = &self.walls;
        let near = |i: usize| {
            let mut m = 0u64;
            for (w, wall) in walls.iter().enumerate() {
                if wall.velocity != DVec3::ZERO || wall.distance(p.position[i]) < p.radius[i] + skin
                {
                    m |= 1 << w;
                }
            }
            m
        };
        match &self.work.list.last_moved {
            // After a partial build only the particles that moved can have come nearer a
            // wall (walls changed by hand force a full one).
            Some(moved) if self.work.wall_near.len() == p.len() => {
                for &i in moved {
                    self.work.wall_near[i as usize] = near(i as usize);
                }
            }
            _ => {
                self.work.wall_near.resize(p.len(), 0);
                for (i, m) in self.work.wall_near.iter_mut().enumerate() {
                    *m = near(i);
                }
            }
        }
    }
}

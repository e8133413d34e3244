//! Removing and reordering particles, and removing walls, with every record kept per
//! particle following its particle: pair histories (the neighbour list's entries), wall
//! histories, body contact histories, sleep flags and quiet counters, wake requests, the
//! list's build positions.
//!
//! One route serves every edit, through the saved state: the world's [`DemState`] is
//! taken, its indices are renumbered (a pair whose owner and partner swap order has its
//! tangential spring negated, since a pair's history is kept as its owner sees it), a
//! world is assembled from the model with the particles and walls in their new order,
//! and the renumbered state is restored into it. The restore is the one a restart uses,
//! which continues a run bit for bit; so does an edit whose renumbering is the identity
//! (tests/edit.rs takes a reordering and its inverse and continues to the bit).

use crate::error::DemError;
use crate::neighbor::CellGrid;
use crate::particles::Particles;
use crate::solver_state::{DemState, History, PairHistory, ParticleState, SleepFlags};
use crate::stage::CHUNK;
use crate::world::World;

/// Marks an index that an edit removed.
const GONE: usize = usize::MAX;

/// How the indices of a world's particles (or walls) changed in an edit: new index `k`
/// holds the thing that was [`old_of`](Self::old_of)`(k)`; an old index maps to its new
/// one, or to `None` when it was removed. Callers keep their own per-particle data in
/// step with it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Renumbering {
    /// The old index of each new one.
    old: Vec<usize>,
    /// The new index of each old one, `GONE` where removed.
    new: Vec<usize>,
}

impl Renumbering {
    /// From the old index of each new one (distinct, each below `before`).
    fn from_old(old: Vec<usize>, before: usize) -> Self {
        let mut new = vec![GONE; before];
        for (k, &o) in old.iter().enumerate() {
            new[o] = k;
        }
        Self { old, new }
    }

    /// Nothing changed, for `count` indices.
    fn identity(count: usize) -> Self {
        Self::from_old((0..count).collect(), count)
    }

    /// The old index of new index `new` (`None` past the end).
    pub fn old_of(&self, new: usize) -> Option<usize> {
        self.old.get(new).copied()
    }

    /// The new index of old index `old` (`None` when it was removed or past the end).
    pub fn new_of(&self, old: usize) -> Option<usize> {
        self.new.get(old).copied().filter(|&k| k != GONE)
    }

    /// The old index of every new one, in new order: for a reordering, the permutation
    /// itself (passing it to [`World::reorder_particles`] on a world in the old order
    /// makes the same one); for a removal, the kept indices, ascending.
    pub fn old_indices(&self) -> &[usize] {
        &self.old
    }

    /// The same, by value.
    pub fn into_old_indices(self) -> Vec<usize> {
        self.old
    }

    /// How many there were before the edit.
    pub fn len_before(&self) -> usize {
        self.new.len()
    }

    /// How many there are after it.
    pub fn len_after(&self) -> usize {
        self.old.len()
    }

    /// Whether the edit left every index as it was.
    pub fn is_identity(&self) -> bool {
        self.old.len() == self.new.len() && self.old.iter().enumerate().all(|(k, &o)| k == o)
    }
}

/// Per index below `count`, whether `indices` names it; refuses an index out of range or
/// named twice.
fn mark(what: &'static str, indices: &[usize], count: usize) -> Result<Vec<bool>, DemError> {
    let mut named = vec![false; count];
    for &index in indices {
        if index >= count {
            return Err(DemError::NoSuchIndex { what, index, count });
        }
        if std::mem::replace(&mut named[index], true) {
            return Err(DemError::DuplicateIndex { what, index });
        }
    }
    Ok(named)
}

/// The kept indices (not named by `removed`), ascending.
fn kept(removed: &[bool]) -> Vec<usize> {
    (0..removed.len()).filter(|&i| !removed[i]).collect()
}

/// `v` in the order `old`: entry `k` is `v[old[k]]`.
fn gather<T: Copy>(old: &[usize], v: &[T]) -> Vec<T> {
    old.iter().map(|&o| v[o]).collect()
}

/// Spreads the low 42 bits of `v` to every third bit of the result (bits 0, 3, 6, …).
fn spread3(v: u64) -> u128 {
    (0..42).fold(0u128, |acc, b| acc | ((((v >> b) & 1) as u128) << (3 * b)))
}

/// The Morton (Z-order) key of a cell: its coordinates' bits interleaved, x lowest.
/// Coordinates are below 2^42 (a grid has at most 8 cells per particle plus 64, and
/// particle indices are 32-bit).
fn morton(c: [usize; 3]) -> u128 {
    spread3(c[0] as u64) | spread3(c[1] as u64) << 1 | spread3(c[2] as u64) << 2
}

impl World {
    /// Removes the particles at `indices` (any order, each at most once) with everything
    /// kept for them: their pair, wall and body contact histories go, and every other
    /// particle keeps its own, under its new index. The particles left keep their order;
    /// the returned [`Renumbering`] says where each went.
    ///
    /// The particles that were listed as neighbours of a removed one are woken (with
    /// sleeping on, a sleeper resting on a removed particle must fall). The stable step is
    /// computed again for the particles left (it can only grow; the configured `dt`
    /// stays). The last checkpoint ([`World::last_checkpoint`]) is forgotten: it holds
    /// the old numbering. Refused, with the world unchanged, for an index out of range
    /// ([`DemError::NoSuchIndex`]) or named twice ([`DemError::DuplicateIndex`]).
    pub fn remove_particles(&mut self, indices: &[usize]) -> Result<Renumbering, DemError> {
        let n = self.particles.len();
        let removed = mark("particle", indices, n)?;
        self.remove_marked(&removed)
    }

    /// Keeps the particles for which `keep(index, particles)` is true and removes the
    /// others, as [`World::remove_particles`] does (histories follow, neighbours of
    /// removed particles are woken). `keep` reads any property of particle `index` from
    /// `particles`, e.g. `|i, p| p.position[i].z < 0.1`.
    pub fn retain_particles(
        &mut self,
        mut keep: impl FnMut(usize, &Particles) -> bool,
    ) -> Result<Renumbering, DemError> {
        let removed: Vec<bool> = (0..self.particles.len())
            .map(|i| !keep(i, &self.particles))
            .collect();
        self.remove_marked(&removed)
    }

    /// Removal of the particles marked in `removed` (one flag per particle).
    fn remove_marked(&mut self, removed: &[bool]) -> Result<Renumbering, DemError> {
        let n = self.particles.len();
        if !removed.contains(&true) {
            return Ok(Renumbering::identity(n));
        }
        let map = Renumbering::from_old(kept(removed), n);
        // Wake what a removed particle may have held up: its listed neighbours.
        let l = &self.work.list;
        let mut wake = vec![false; n];
        if l.offsets.len() == n + 1 && l.rev_offsets.len() == n + 1 {
            for i in (0..n).filter(|&i| removed[i]) {
                for &j in &l.partner[l.range(i)] {
                    wake[j as usize] = true;
                }
                for &o in &l.rev_owner[l.rev_range(i)] {
                    wake[o as usize] = true;
                }
            }
        }
        let walls = Renumbering::identity(self.walls.len());
        self.renumber(&map, &walls, &wake)?;
        Ok(map)
    }

    /// Puts the particles in a new order: new particle `k` is the one that was
    /// `order[k]`. `order` must name every particle exactly once. Every history, flag
    /// and counter follows its particle, so the run goes on with the same physics; only
    /// the order of summation changes where a particle's pairs are summed in partner
    /// order, which moves results by round-off (a few ulps a step), not bit for bit. A
    /// sleeping particle stays asleep. The last checkpoint is forgotten (it holds the
    /// old numbering). Refused, with the world unchanged, for a list of the wrong length
    /// ([`DemError::WrongCount`]), an index out of range or named twice.
    pub fn reorder_particles(&mut self, order: &[usize]) -> Result<Renumbering, DemError> {
        let n = self.particles.len();
        if order.len() != n {
            return Err(DemError::WrongCount {
                what: "particle order",
                len: order.len(),
                expected: n,
            });
        }
        mark("particle", order, n)?;
        let map = Renumbering::from_old(order.to_vec(), n);
        if map.is_identity() {
            return Ok(map);
        }
        let walls = Renumbering::identity(self.walls.len());
        self.renumber(&map, &walls, &vec![false; n])?;
        Ok(map)
    }

    /// Reorders the particles along a Morton (Z-order) curve through the cells of a grid
    /// like the neighbour list's (cells of the largest diameter plus the skin), at the
    /// current positions, by index within a cell; returns the permutation used
    /// ([`Renumbering::old_indices`]), so callers can map their own indices.
    ///
    /// Why: a particle's neighbours then mostly have nearby indices, so the arrays a step
    /// reads for a pair are close in memory. A bed laid or poured in an order unrelated to
    /// space gains most; Morton order keeps neighbours close in all three directions,
    /// where rows of cells would do so along one. Same physics as
    /// [`World::reorder_particles`]; an order that is already sorted changes nothing.
    pub fn sort_particles_spatially(&mut self) -> Result<Renumbering, DemError> {
        let p = &self.particles;
        let grid = CellGrid::build(&p.position, 2.0 * p.max_radius() + self.model.config.skin);
        let mut keyed: Vec<(u128, usize)> = p
            .position
            .iter()
            .enumerate()
            .map(|(i, &x)| (morton(grid.coords(x)), i))
            .collect();
        keyed.sort_unstable();
        let order: Vec<usize> = keyed.into_iter().map(|(_, i)| i).collect();
        self.reorder_particles(&order)
    }

    /// Removes plane wall `index`; the walls after it move down by one, and every
    /// particle keeps its histories with the walls left. See [`World::remove_walls`].
    pub fn remove_wall(&mut self, index: usize) -> Result<Renumbering, DemError> {
        self.remove_walls(&[index])
    }

    /// Removes the plane walls at `indices` (any order, each at most once): their contact
    /// histories go, the walls left keep their order (the returned [`Renumbering`] is of
    /// wall indices) and every particle keeps its histories with them. The particles
    /// that touched a removed wall are woken. The stable step is computed again, the last
    /// checkpoint forgotten. Refused, with the world unchanged, for an index out of range
    /// or named twice.
    pub fn remove_walls(&mut self, indices: &[usize]) -> Result<Renumbering, DemError> {
        let count = self.walls.len();
        let removed = mark("wall", indices, count)?;
        if indices.is_empty() {
            return Ok(Renumbering::identity(count));
        }
        let walls = Renumbering::from_old(kept(&removed), count);
        let gone_bits = (0..count)
            .filter(|&w| removed[w])
            .fold(0u64, |m, w| m | 1u64 << w);
        let wake: Vec<bool> = self.wall_touch.iter().map(|t| t & gone_bits != 0).collect();
        let particles = Renumbering::identity(self.particles.len());
        self.renumber(&particles, &walls, &wake)?;
        Ok(walls)
    }

    /// The edit: this world's state renumbered by `map` (particles) and `walls`, restored
    /// into a world assembled from the same model with its particles and walls so
    /// ordered; the particles with `wake` set (by old index) are woken. The world is
    /// replaced only when all of it succeeded.
    fn renumber(
        &mut self,
        map: &Renumbering,
        walls: &Renumbering,
        wake: &[bool],
    ) -> Result<(), DemError> {
        let s = self.state();
        let old = &map.old;
        let p = &self.particles;
        let particles = Particles {
            position: gather(old, &p.position),
            velocity: gather(old, &p.velocity),
            angular_velocity: gather(old, &p.angular_velocity),
            radius: gather(old, &p.radius),
            mass: gather(old, &p.mass),
            inertia: gather(old, &p.inertia),
            material: gather(old, &p.material),
            mobility: gather(old, &p.mobility),
            force: gather(old, &p.force),
            torque: gather(old, &p.torque),
        };
        let wall_list = walls.old.iter().map(|&w| self.walls[w].clone()).collect();
        // The model as built, with the particles and walls renumbered: the stable step
        // is computed again (equal for a reordering, no smaller after a removal), the
        // configured step kept. No overlap check: the overlaps are the contacts'.
        let mut world = World::assemble(
            self.model.config,
            self.model.materials.clone(),
            particles,
            wall_list,
            self.bodies.clone(),
        )?;
        let state = renumber_state(&s, map, walls, wake);
        world.restore(&state)?;
        // Bookkeeping that is neither model nor state: the counters go on, the pool and
        // the vector units stay;
        // the last checkpoint holds the old numbering and would restore wrongly.
        world.work.list.builds = self.work.list.builds + 1;
        world.work.list.partial_builds = self.work.list.partial_builds;
        world.work.scan_all = self.work.scan_all;
        world.work.branchy_gather = self.work.branchy_gather;
        world.work.scalar_pairs = self.work.scalar_pairs;
        world.pool = self.pool.clone();
        world.set_vector_units(self.vector_units);
        world.checkpoint = None;
        *self = world;
        Ok(())
    }
}

/// `s` with its particles renumbered by `map` and its walls by `walls`; records of
/// removed particles and walls dropped; the particles with `wake` (by old index) awake.
fn renumber_state(s: &DemState, map: &Renumbering, walls: &Renumbering, wake: &[bool]) -> DemState {
    let old = &map.old;
    let ps = &s.particles;
    // A pair's history is its owner's (the lower index) view; when the renumbering puts
    // the partner first, the other side's view is the negation (a pair's forces and
    // springs are equal and opposite).
    let mut pair_history: Vec<PairHistory> = s
        .pair_history
        .iter()
        .filter_map(|h| {
            let a = map.new_of(h.owner as usize)? as u32;
            let b = map.new_of(h.partner as usize)? as u32;
            Some(if a < b {
                PairHistory {
                    owner: a,
                    partner: b,
                    history: h.history,
                }
            } else {
                PairHistory {
                    owner: b,
                    partner: a,
                    history: History {
                        xi: -h.history.xi,
                        ..h.history
                    },
                }
            })
        })
        .collect();
    pair_history.sort_unstable_by_key(|h| (h.owner, h.partner));
    let mut wall_history: Vec<_> = s
        .wall_history
        .iter()
        .filter_map(|h| {
            let mut h = *h;
            h.particle = map.new_of(h.particle as usize)? as u32;
            h.wall = walls.new_of(h.wall as usize)? as u16;
            Some(h)
        })
        .collect();
    wall_history.sort_unstable_by_key(|h| (h.particle, h.wall));
    let mut body_history: Vec<_> = s
        .body_history
        .iter()
        .filter_map(|h| {
            let mut h = *h;
            h.particle = map.new_of(h.particle as usize)? as u32;
            Some(h)
        })
        .collect();
    // Stable: a particle's several contacts with one body keep their order (the step
    // matches them by normal, first best first).
    body_history.sort_by_key(|h| (h.body, h.particle));
    let sl = &s.sleep;
    let woken: Vec<bool> = gather(old, wake);
    let mut asleep = gather(old, &sl.asleep);
    let mut quiet = gather(old, &sl.quiet);
    for k in (0..old.len()).filter(|&k| woken[k]) {
        asleep[k] = false;
        quiet[k] = 0;
    }
    let wake_request = gather(old, &sl.wake);
    // Per new chunk: woken when one of its particles carries a request its old chunk
    // carried too (as the step sets the two together); dormant only when every particle
    // in it comes from a dormant chunk and was not woken here. A chunk that is not
    // dormant is scanned particle by particle, which gives the same motion; a dormant
    // one is skipped, which a chunk with an awake particle must not be.
    let chunks = old.len().div_ceil(CHUNK);
    let members = |c: usize| c * CHUNK..((c + 1) * CHUNK).min(old.len());
    let chunk_wake = (0..chunks)
        .map(|c| members(c).any(|k| wake_request[k] && sl.chunk_wake[old[k] / CHUNK]))
        .collect();
    let chunk_dormant = (0..chunks)
        .map(|c| members(c).all(|k| sl.chunk_dormant[old[k] / CHUNK] && !woken[k]))
        .collect();
    DemState {
        time: s.time,
        steps: s.steps,
        particles: ParticleState {
            position: gather(old, &ps.position),
            velocity: gather(old, &ps.velocity),
            angular_velocity: gather(old, &ps.angular_velocity),
            force: gather(old, &ps.force),
            torque: gather(old, &ps.torque),
            list_reference: gather(old, &ps.list_reference),
            list_stale: ps.list_stale,
        },
        walls: walls.old.iter().map(|&w| s.walls[w]).collect(),
        bodies: s.bodies.clone(),
        pair_history,
        wall_history,
        body_history,
        sleep: SleepFlags {
            asleep,
            quiet,
            wake: wake_request,
            chunk_wake,
            chunk_dormant,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves_x_lowest() {
        assert_eq!(morton([0, 0, 0]), 0);
        assert_eq!(morton([1, 0, 0]), 1);
        assert_eq!(morton([0, 1, 0]), 2);
        assert_eq!(morton([0, 0, 1]), 4);
        assert_eq!(morton([3, 0, 0]), 0b1001);
        let big = (1usize << 42) - 1;
        assert_eq!(morton([big, big, big]), (1u128 << 126) - 1);
    }

    #[test]
    fn renumbering_maps_both_ways() {
        let r = Renumbering::from_old(vec![2, 0], 4);
        assert_eq!(r.old_of(0), Some(2));
        assert_eq!(r.old_of(2), None);
        assert_eq!(r.new_of(0), Some(1));
        assert_eq!(r.new_of(1), None);
        assert_eq!(r.new_of(9), None);
        assert_eq!((r.len_before(), r.len_after()), (4, 2));
        assert!(!r.is_identity());
        assert!(Renumbering::identity(3).is_identity());
    }

    #[test]
    fn marks_refuse_out_of_range_and_repeats() {
        assert_eq!(mark("particle", &[2, 0], 3).unwrap(), [true, false, true]);
        assert_eq!(
            mark("particle", &[3], 3),
            Err(DemError::NoSuchIndex {
                what: "particle",
                index: 3,
                count: 3
            })
        );
        assert_eq!(
            mark("wall", &[1, 1], 3),
            Err(DemError::DuplicateIndex {
                what: "wall",
                index: 1
            })
        );
    }
}

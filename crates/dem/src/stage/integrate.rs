//! Stage 4, integrate: each particle sums its pair forces (in ascending partner order),
//! adds its walls, the body forces and gravity, and integrates (semi-implicit Euler),
//! in chunks of [`CHUNK`] particles.

use std::sync::atomic::AtomicBool;
use std::sync::atomic::Ordering::Relaxed;

use crate::par::*;
use glam::DVec3;

use super::pairs::{PairOut, PairStats};
use super::{
    torque_free, vector_copies, AnyLaw, ChunkStats, DefaultLaw, LawOf, LawSel, TotalCapLaw, CHUNK,
};
use crate::contact::TangentialState;
use crate::particles::Mobility;
use crate::world::World;

impl World {
    /// Stage 4: each particle sums its pair forces (in ascending partner order), adds its
    /// walls, the body forces and gravity, and integrates in place.
    pub(crate) fn pass_particles(&mut self, pairs: Vec<PairStats>) -> Vec<ChunkStats> {
        match LawSel::of(self.model.config.law) {
            LawSel::Default => self.pass_particles_on(DefaultLaw, pairs),
            LawSel::TotalCap => self.pass_particles_on(TotalCapLaw, pairs),
            LawSel::Any => self.pass_particles_on(AnyLaw(self.model.config.law), pairs),
        }
    }

    vector_copies! {
    fn pass_particles_on / pass_particles_base / pass_particles_avx2 / pass_particles_avx512 <L: LawOf>(
        &mut self,
        lw: L,
        pairs: Vec<PairStats>,
    ) -> Vec<ChunkStats> {
        let n = self.particles.len();
        let stride = self.wall_stride;
        let p = &mut self.particles;
        let ctx = ParticleCtx {
            dt: self.model.config.dt,
            g: self.model.config.gravity,
            nm: self.model.n_materials,
            params: &self.model.params,
            walls: &self.walls,
            list: &self.work.list,
            pair_out: &self.work.pair_out,
            pair_flag: &self.work.pair_flag,
            sleep_cfg: self.model.config.sleep,
            fixed_forces: self.model.config.fixed_forces,
            wake_now: &self.work.wake_now,
            wake_next: &self.wake_next,
            chunk_wake_now: &self.work.chunk_wake_now,
            chunk_wake_next: &self.chunk_wake_next,
            wall_near: &self.work.wall_near,
            wall_axis: &self.work.wall_axis,
            radius: &p.radius,
            mass: &p.mass,
            inertia: &p.inertia,
            material: &p.material,
            mobility: &p.mobility,
            locked: &self.model.locked,
            keep_kin: self.work.kin.fresh,
            pairs_touch: pairs.iter().any(|ps| ps.pair_contacts > 0),
            masked_gather: !self.work.branchy_gather && torque_free(lw.law(), &self.model.params),
            forces_clean: self.work.pair_out.clean,
            n,
        };
        p.position
            .par_chunks_mut(CHUNK)
            .zip(p.velocity.par_chunks_mut(CHUNK))
            .zip(p.angular_velocity.par_chunks_mut(CHUNK))
            .zip(p.force.par_chunks_mut(CHUNK))
            .zip(p.torque.par_chunks_mut(CHUNK))
            .zip(self.wall_history.par_chunks_mut(CHUNK * stride))
            .zip(self.wall_touch.par_chunks_mut(CHUNK))
            .zip(self.work.body_force.par_chunks_mut(CHUNK))
            .zip(self.work.body_torque.par_chunks_mut(CHUNK))
            .zip(self.work.body_chunks.par_iter_mut())
            .zip(
                self.sleep
                    .par_chunks_mut(CHUNK)
                    .zip(self.chunk_dormant.par_iter_mut())
                    .zip(self.work.kin.items.par_chunks_mut(CHUNK)),
            )
            .zip(pairs.into_par_iter())
            .with_max_len(1)
            .enumerate()
            .map(
                |(
                    c,
                    (
                        (
                            (((((((((xs, vs), ws), fs), ts), whs), wts), bfs), bts), has_body),
                            ((sls, dormant), ks),
                        ),
                        ps,
                    ),
                )| {
                    let chunk = ChunkMut {
                        xs,
                        vs,
                        ws,
                        fs,
                        ts,
                        whs,
                        wts,
                        bfs,
                        bts,
                        has_body,
                        sls,
                        dormant,
                        ks,
                    };
                    ctx.chunk(lw, c, chunk, ps)
                },
            )
            .collect()
    }
    }
}

/// An entry's force where it touches, else +0 (every bit cleared): the masked gathers'
/// term, chosen without a branch, since which entries touch follows no pattern a branch
/// predictor learns. Their sums start at +0, and x + y is −0 only when both are, so a
/// sum is never −0 and adding +0 leaves every bit as skipping the entry would.
#[inline(always)]
fn masked(force: DVec3, touching: bool) -> DVec3 {
    let keep = (touching as u64).wrapping_neg();
    DVec3::new(
        f64::from_bits(force.x.to_bits() & keep),
        f64::from_bits(force.y.to_bits() & keep),
        f64::from_bits(force.z.to_bits() & keep),
    )
}

/// How many transposed items ahead the one-pass gather asks for an entry's force.
const PREFETCH_AHEAD: usize = 8;

/// What every chunk of the particle pass reads.
struct ParticleCtx<'a> {
    dt: f64,
    g: DVec3,
    nm: usize,
    params: &'a [crate::material::ContactParams],
    walls: &'a [crate::wall::PlaneWall],
    list: &'a crate::neighbor::NeighborList,
    pair_out: &'a PairOut,
    pair_flag: &'a [AtomicBool],
    sleep_cfg: crate::world::SleepConfig,
    fixed_forces: bool,
    wake_now: &'a [AtomicBool],
    wake_next: &'a [AtomicBool],
    chunk_wake_now: &'a [AtomicBool],
    chunk_wake_next: &'a [AtomicBool],
    wall_near: &'a [u64],
    /// Per wall, the axis its normal lies along (two components exactly zero), if any.
    wall_axis: &'a [Option<usize>],
    radius: &'a [f64],
    mass: &'a [f64],
    inertia: &'a [f64],
    material: &'a [crate::material::MaterialId],
    /// Per material: rotation locked.
    locked: &'a [bool],
    mobility: &'a [Mobility],
    /// Whether the pair pass packed the copy this step, which the pass then keeps.
    keep_kin: bool,
    /// Whether the gather reads forces only, each masked by its touching flag instead of
    /// branched over: the law exerts no pair torque for any pair of materials
    /// ([`crate::contact::ContactLaw::never_torques`]), and tests have not asked for the
    /// branching gather (`Workspace::branchy_gather`).
    masked_gather: bool,
    /// Whether every entry that does not touch holds a force of +0 (`PairOut::clean`):
    /// the one-pass gather then sums the forces as they are, without the touching flags.
    forces_clean: bool,
    /// Whether any pair touched at this step: the pair pass then ran, and its results
    /// cover every entry of the current list (stale where the entry does not touch, and
    /// masked there).
    pairs_touch: bool,
    n: usize,
}

/// What one chunk of the particle pass writes.
struct ChunkMut<'a> {
    xs: &'a mut [DVec3],
    vs: &'a mut [DVec3],
    ws: &'a mut [DVec3],
    fs: &'a mut [DVec3],
    ts: &'a mut [DVec3],
    whs: &'a mut [TangentialState],
    wts: &'a mut [u64],
    bfs: &'a mut [DVec3],
    bts: &'a mut [DVec3],
    has_body: &'a mut bool,
    sls: &'a mut [crate::world::SleepState],
    dormant: &'a mut bool,
    /// The packed copy the pair pass reads ([`super::kinematics`]).
    ks: &'a mut [super::kinematics::Kin],
}

impl ParticleCtx<'_> {
    /// Adds particle `i`'s pair forces and torques to `f` and `t`, in ascending partner
    /// order: lower partners (the transposed items, owners ascending), then its own
    /// entries `own`, each only where the entry touches.
    #[inline(always)]
    fn gather_pairs(&self, i: usize, own: std::ops::Range<usize>, f: &mut DVec3, t: &mut DVec3) {
        let (list, out) = (self.list, self.pair_out);
        for q in list.rev_range(i) {
            let k = list.rev_entry[q] as usize;
            if list.touching[k] {
                *f -= out.force[k];
                if out.torqued[k] {
                    *t += out.torque[k][1];
                }
            }
        }
        for k in own {
            if list.touching[k] {
                *f += out.force[k];
                if out.torqued[k] {
                    *t += out.torque[k][0];
                }
            }
        }
    }

    /// Particle `i`'s pair forces in the order of [`Self::gather_pairs`], every entry's
    /// force [`masked`] by its touching flag; for a law without pair torques and a
    /// particle no body touches (the sum starts at +0).
    #[inline(always)]
    fn gather_masked(&self, i: usize, own: std::ops::Range<usize>) -> DVec3 {
        let (list, out) = (self.list, self.pair_out);
        let mut f = DVec3::ZERO;
        for &k in &list.rev_entry[list.rev_range(i)] {
            let k = k as usize;
            f -= masked(out.force[k], list.touching[k]);
        }
        for (&fk, &touching) in out.force[own.clone()].iter().zip(&list.touching[own]) {
            f += masked(fk, touching);
        }
        f
    }

    /// [`Self::gather_masked`] for the `len` particles of the chunk from `first` at once,
    /// added to `sums` (zeros): the chunk's transposed items and then its entries, each
    /// in one pass, into a sum per particle. Each sum still takes its lower partners (owners ascending) and then its
    /// own entries, so it has the same bits, without a short loop of each particle's own
    /// length to leave at every particle. For a chunk whose particles are all awake (the
    /// sums of particles that are not integrated are made for nothing).
    /// `CLEAN`: every entry that does not touch holds +0 (`PairOut::clean`), so the
    /// forces are summed as they are, the same bits without reading the touching flags.
    #[inline(always)]
    fn chunk_sums<const CLEAN: bool>(&self, first: usize, len: usize, sums: &mut [DVec3; CHUNK]) {
        let (list, out) = (self.list, self.pair_out);
        let (q0, q1) = (
            list.rev_offsets[first] as usize,
            list.rev_offsets[first + len] as usize,
        );
        let items = &list.rev_entry[q0..q1];
        for (q, (&k, &j)) in items.iter().zip(&list.rev_particle[q0..q1]).enumerate() {
            if let Some(&ahead) = items.get(q + PREFETCH_AHEAD) {
                super::kinematics::prefetch(&out.force[ahead as usize]);
            }
            let k = k as usize;
            sums[j as usize - first] -= if CLEAN {
                out.force[k]
            } else {
                masked(out.force[k], list.touching[k])
            };
        }
        let (k0, k1) = (
            list.offsets[first] as usize,
            list.offsets[first + len] as usize,
        );
        for ((&fk, &touching), &o) in out.force[k0..k1]
            .iter()
            .zip(&list.touching[k0..k1])
            .zip(&list.entry_owner[k0..k1])
        {
            sums[o as usize - first] += if CLEAN { fk } else { masked(fk, touching) };
        }
    }

    /// Chunk `c` of the particle pass.
    #[inline(always)]
    fn chunk<L: LawOf>(&self, lw: L, c: usize, m: ChunkMut<'_>, ps: PairStats) -> ChunkStats {
        let law = lw.law();
        let sleep_cfg = self.sleep_cfg;
        let (dt, g, nm) = (self.dt, self.g, self.nm);
        let mut st = ChunkStats {
            pair_contacts: ps.pair_contacts,
            overlap: ps.overlap,
            ..ChunkStats::default()
        };
        // Only chunks with a particle touching a body read the body forces.
        let with_body = std::mem::take(m.has_body);
        // A chunk whose particles all sleep, that nobody woke, costs nothing.
        if sleep_cfg.enabled {
            let woken = self.chunk_wake_now[c].load(Relaxed);
            if woken {
                self.chunk_wake_now[c].store(false, Relaxed);
            }
            if *m.dormant && !woken && !with_body {
                return st;
            }
        }
        // This chunk's slices of every per-particle array, all of length `len`.
        let first = c * CHUNK;
        let len = m.xs.len();
        let range = first..first + len;
        let (xs, vs, ws, fs, ts, wts) = (
            &mut m.xs[..len],
            &mut m.vs[..len],
            &mut m.ws[..len],
            &mut m.fs[..len],
            &mut m.ts[..len],
            &mut m.wts[..len],
        );
        let radius = &self.radius[range.clone()];
        let mass = &self.mass[range.clone()];
        let inertia = &self.inertia[range.clone()];
        let material = &self.material[range.clone()];
        let mobility = &self.mobility[range.clone()];
        let wall_near = &self.wall_near[range.clone()];
        let pair_flag = &self.pair_flag[range.clone()];
        let reference = &self.list.reference[range.clone()];
        let offsets = &self.list.offsets[first..=first + len];
        let list = self.list;
        let whs = &mut *m.whs;
        // Which particles the second loop integrates (awake and free).
        let mut moving = [false; CHUNK];
        let fixed_forces = self.fixed_forces;
        if !fixed_forces && mobility.iter().all(|&mob| mob == Mobility::Fixed) {
            // A chunk of the fixed base: nothing in it is summed or integrated (the loops
            // below would pass over every particle), and it counts as dormant.
            if sleep_cfg.enabled {
                *m.dormant = true;
            }
            return st;
        }
        // With every particle awake, the masked gather of the whole chunk in one pass (the
        // sums are made in place, and only then: 12 KiB a chunk).
        let mut chunk_sums;
        let sums = if self.masked_gather && self.pairs_touch && !with_body && !sleep_cfg.enabled {
            chunk_sums = [DVec3::ZERO; CHUNK];
            if self.forces_clean {
                self.chunk_sums::<true>(first, len, &mut chunk_sums);
            } else {
                self.chunk_sums::<false>(first, len, &mut chunk_sums);
            }
            Some(&chunk_sums)
        } else {
            None
        };
        for l in 0..len {
            let i = first + l;
            if !fixed_forces && mobility[l] == Mobility::Fixed {
                continue; // nothing reads its force (it is never woken either)
            }
            if sleep_cfg.enabled {
                let sl = &mut m.sls[l];
                let woken = self.wake_now[i].load(Relaxed);
                if woken {
                    self.wake_now[i].store(false, Relaxed);
                }
                if sl.asleep && !woken {
                    continue;
                }
                if sl.asleep {
                    sl.asleep = false;
                    sl.quiet = 0;
                }
            }
            let x = xs[l];
            let v = vs[l];
            let w = ws[l];
            let r = radius[l];
            let (mut f, mut t) = if with_body {
                (std::mem::take(&mut m.bfs[l]), std::mem::take(&mut m.bts[l]))
            } else {
                (DVec3::ZERO, DVec3::ZERO)
            };
            let own = || offsets[l] as usize..offsets[l + 1] as usize;
            // The lower pairs' forces of the particle after next are scattered over the
            // owners' entries: asked for now, they arrive by the time they are summed.
            if sums.is_none() && l + 2 < len && pair_flag[l + 2].load(Relaxed) {
                for q in list.rev_range(i + 2) {
                    super::kinematics::prefetch(&self.pair_out.force[list.rev_entry[q] as usize]);
                }
            }
            let flagged = pair_flag[l].load(Relaxed);
            if flagged {
                pair_flag[l].store(false, Relaxed);
            }
            // The one-pass sums are taken whatever the flag: the batched pair pass
            // (`pair_batch`) sets flags only where a chunk's particle pass reads them (a
            // body touches it), and a particle without touching pairs sums to +0, as ZERO.
            if let Some(sums) = sums {
                f = sums[l];
            } else if flagged {
                if self.masked_gather && !with_body {
                    f = self.gather_masked(i, own());
                } else {
                    self.gather_pairs(i, own(), &mut f, &mut t);
                }
            }
            let touch = &mut wts[l];
            // Only walls within reach at the last list build (or moving).
            let mut near = wall_near[l] | *touch;
            while near != 0 {
                let wi = near.trailing_zeros() as usize;
                near &= near - 1;
                let wall = &self.walls[wi];
                let dist = wall.distance(x);
                let delta = r - dist;
                let bit = 1u64 << wi;
                let h = &mut whs[wi * CHUNK + l];
                if delta <= 0.0 {
                    if *touch & bit != 0 {
                        *touch &= !bit;
                        *h = TangentialState::default();
                    }
                    continue;
                }
                *touch |= bit;
                let nrm = wall.normal;
                // A particle that does not turn, against a wall at rest: the relative
                // velocity is v (the terms dropped are zeros).
                let v_rel = if w == DVec3::ZERO && wall.velocity == DVec3::ZERO {
                    v
                } else {
                    v - dist * w.cross(nrm) - wall.velocity
                };
                let cp = &self.params[material[l] as usize * nm + wall.material as usize];
                // Against a wall along an axis, ξ stays in the plane exactly (its normal
                // component is n·ξ, a single product): nothing to project.
                let in_plane = match self.wall_axis[wi] {
                    Some(a) => h.xi[a] == 0.0,
                    None => false,
                };
                let cf = law.force_with(cp, h, nrm, delta, v_rel, dt, in_plane);
                f += cf.force;
                t += law.torque(&cf, nrm, dist, cp.mu_roll);
                st.wall_contacts += 1;
                st.overlap.take(delta / r, i);
            }
            fs[l] = f;
            ts[l] = t;
            moving[l] = mobility[l] == Mobility::Free;
        }
        // Second loop: integration and statistics, from the forces just stored (a short
        // loop body lets the processor overlap particles).
        for l in 0..len {
            if !moving[l] {
                continue;
            }
            let i = first + l;
            let (x, v, w, f, t) = (xs[l], vs[l], ws[l], fs[l], ts[l]);
            let own = || offsets[l] as usize..offsets[l + 1] as usize;
            let mut v_new = v + (f / mass[l] + g) * dt;
            let x_new = x + v_new * dt;
            // A zero torque (every particle under the paper's rolling law) changes ω by
            // exactly ±0: adding t itself gives the same bits without the division.
            let mut w_new = if self.locked[material[l] as usize] {
                DVec3::ZERO
            } else if t == DVec3::ZERO {
                w + t
            } else {
                w + t / inertia[l] * dt
            };
            if sleep_cfg.enabled {
                let sl = &mut m.sls[l];
                let quiet = v_new.length_squared() < sleep_cfg.speed * sleep_cfg.speed
                    && w_new.length_squared() < sleep_cfg.angular_speed * sleep_cfg.angular_speed;
                if quiet {
                    sl.quiet = sl.quiet.saturating_add(1);
                    if sl.quiet >= sleep_cfg.quiet_steps {
                        sl.asleep = true;
                        v_new = DVec3::ZERO;
                        w_new = DVec3::ZERO;
                    }
                } else {
                    sl.quiet = 0;
                    // A moving particle wakes its listed free neighbours next step (a
                    // fixed one has nothing to do when woken).
                    let lower = &list.rev_owner[list.rev_range(i)];
                    for &j in lower.iter().chain(&list.partner[own()]) {
                        if self.mobility[j as usize] == Mobility::Free {
                            self.wake_next[j as usize].store(true, Relaxed);
                            self.chunk_wake_next[j as usize / CHUNK].store(true, Relaxed);
                        }
                    }
                }
            }
            vs[l] = v_new;
            xs[l] = x_new;
            ws[l] = w_new;
            if self.keep_kin {
                m.ks[l] = super::kinematics::Kin::of(x_new, radius[l], v_new, w_new, material[l]);
            }
            let v2 = v_new.length_squared();
            let kinetic = 0.5 * mass[l] * v2 + 0.5 * inertia[l] * w_new.length_squared();
            let disp2 = (x_new - reference[l]).length_squared();
            // A non-finite component of v or ω makes the energy non-finite, and one of x
            // (x was finite) the displacement: the full test runs only then.
            if !(kinetic + disp2).is_finite() {
                let finite = x_new.is_finite() && v_new.is_finite() && w_new.is_finite();
                if !finite && st.non_finite.is_none() {
                    st.non_finite = Some(i);
                }
            }
            st.kinetic += kinetic;
            st.max_speed2 = st.max_speed2.max(v2);
            st.max_disp2 = st.max_disp2.max(disp2);
        }
        if sleep_cfg.enabled {
            *m.dormant = m
                .sls
                .iter()
                .zip(mobility)
                .all(|(sl, &mob)| sl.asleep || mob == Mobility::Fixed);
        }
        debug_assert!(self.n >= first + len);
        st
    }
}

#[cfg(test)]
mod tests {
    use super::super::kinematics::tests::{bits, carving_law, pile_under, slump_side_by_side};
    use crate::SleepConfig;

    /// Under a law without pair torques (the shipped carving bed's: the cap on spring and
    /// dashpot, the paper's rolling threshold with μ_r far above μ), the masked gathers
    /// give the same run, bit for bit, as the one that branches on every entry's
    /// touching flag, through a slump in which contacts are made and broken (so entries
    /// that stopped touching still hold their last force when they are masked): the
    /// one-pass gather with sleeping off, the particle-by-particle one with it on.
    #[test]
    fn masked_gathers_run_as_the_branching_one() {
        let law = carving_law();
        for enabled in [false, true] {
            let sleep = SleepConfig {
                enabled,
                ..SleepConfig::default()
            };
            let (mut masked, mut branchy) =
                (pile_under(law, 0.285, sleep), pile_under(law, 0.285, sleep));
            branchy.work.branchy_gather = true;
            assert!(masked.model.params.iter().all(|cp| law.never_torques(cp)));
            let seen = slump_side_by_side(&mut masked, &mut branchy, 1500);
            let broke = seen.broke;
            assert!(
                broke > 20,
                "sleeping {enabled}: entries that stopped touching: {broke}"
            );
            let most = seen.most;
            assert!(most > 50, "sleeping {enabled}: most pairs touching: {most}");
            assert_eq!(bits(&masked), bits(&branchy), "sleeping {enabled}");
        }
    }
}

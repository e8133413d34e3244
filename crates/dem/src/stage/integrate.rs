//! Stage 4, integrate: each particle sums its pair forces (in ascending partner order),
//! adds its walls, the body forces and gravity, and integrates (semi-implicit Euler),
//! in chunks of [`CHUNK`] particles.

use std::sync::atomic::AtomicBool;
use std::sync::atomic::Ordering::Relaxed;

use crate::par::*;
use glam::DVec3;

use super::pairs::{PairOut, PairStats};
use super::{baseline_and_avx2, AnyLaw, ChunkStats, DefaultLaw, LawOf, LawSel, TotalCapLaw, CHUNK};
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

    baseline_and_avx2! {
    fn pass_particles_on / pass_particles_base / pass_particles_avx2 <L: LawOf>(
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
            if l + 2 < len && pair_flag[l + 2].load(Relaxed) {
                for q in list.rev_range(i + 2) {
                    super::kinematics::prefetch(&self.pair_out.force[list.rev_entry[q] as usize]);
                }
            }
            if pair_flag[l].load(Relaxed) {
                pair_flag[l].store(false, Relaxed);
                // Ascending partner order: lower partners (the transposed items, owners
                // ascending), then the own entries.
                // (Adding a zero torque changes no bit of a sum that is not −0, and no
                // sum here starts at −0.)
                let out = self.pair_out;
                for q in list.rev_range(i) {
                    let k = list.rev_entry[q] as usize;
                    if list.touching[k] {
                        f -= out.force[k];
                        if out.torqued[k] {
                            t += out.torque[k][1];
                        }
                    }
                }
                for k in own() {
                    if list.touching[k] {
                        f += out.force[k];
                        if out.torqued[k] {
                            t += out.torque[k][0];
                        }
                    }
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

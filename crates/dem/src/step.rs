//! One time step, as a pipeline of named passes:
//!
//! 1. `bodies`: particle–mesh contacts of the particles near each body (parallel over
//!    candidates, summed onto each body in particle-index order);
//! 2. `particles`: each particle computes its own pair contacts from its full neighbour
//!    list, its walls, the body forces and gravity, and integrates (semi-implicit Euler),
//!    reading the current state and writing the next one (parallel over fixed-size
//!    chunks; statistics reduced in chunk order);
//! 3. the new state replaces the old; bodies and walls advance; the list is marked stale
//!    when any particle has moved more than half the skin.
//!
//! No force is scattered and every sum is taken in an order fixed by indices and chunk
//! boundaries, never by threads, so results are bit-identical whatever the thread count.

use std::sync::atomic::AtomicBool;
use std::sync::atomic::Ordering::Relaxed;

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::contact::{
    ContactLaw, DampingModel, NormalModel, RollingModel, TangentialModel, TangentialState,
};
use crate::error::DemError;
use crate::particles::Mobility;
use crate::world::{BodyContactHistory, World};

/// Particles per work unit in the particle pass; fixed so that reductions do not depend
/// on the thread count.
pub(crate) const CHUNK: usize = 512;

/// Measurements of one step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StepStats {
    /// Time at the end of the step (s).
    pub time: f64,
    /// Steps taken so far.
    pub step: u64,
    /// Kinetic energy of the free particles, translational and rotational (J).
    pub kinetic_energy: f64,
    /// Largest particle speed (m/s).
    pub max_speed: f64,
    /// Particle–particle contacts.
    pub pair_contacts: usize,
    /// Particle–wall contacts.
    pub wall_contacts: usize,
    /// Particle–body contacts.
    pub body_contacts: usize,
    /// Largest overlap as a fraction of the (smaller) radius.
    pub max_overlap_ratio: f64,
    /// Whether the neighbour list was rebuilt before this step.
    pub rebuilt: bool,
}

#[derive(Clone, Copy, Debug, Default)]
struct Worst {
    ratio: f64,
    particle: usize,
}

impl Worst {
    fn take(&mut self, ratio: f64, particle: usize) {
        if ratio > self.ratio || (ratio == self.ratio && particle < self.particle) {
            self.ratio = ratio;
            self.particle = particle;
        }
    }
    fn merge(mut self, o: Worst) -> Worst {
        self.take(o.ratio, o.particle);
        self
    }
}

#[derive(Clone, Copy, Default)]
struct ChunkStats {
    kinetic: f64,
    max_speed2: f64,
    max_disp2: f64,
    wall_contacts: usize,
    pair_contacts: usize,
    overlap: Worst,
    non_finite: Option<usize>,
}

impl World {
    /// Advances the world by one step of `config().dt`.
    pub fn step(&mut self) -> Result<StepStats, DemError> {
        let rebuilt = self.list.stale;
        if rebuilt {
            self.rebuild_list();
        }
        // Wake requests made during the last step are read (and cleared) now.
        std::mem::swap(&mut self.wake_now, &mut self.wake_next);
        std::mem::swap(&mut self.chunk_wake_now, &mut self.chunk_wake_next);
        let (body_contacts, body_worst) = self.pass_bodies();
        let chunks = self.pass_particles();
        let dt = self.config.dt;
        let g = self.config.gravity;
        for b in &mut self.bodies {
            b.advance(g, dt);
        }
        for w in &mut self.walls {
            w.point += w.velocity * dt;
        }
        self.time += dt;
        self.steps += 1;

        let mut s = ChunkStats::default();
        for c in &chunks {
            s.kinetic += c.kinetic;
            s.max_speed2 = s.max_speed2.max(c.max_speed2);
            s.max_disp2 = s.max_disp2.max(c.max_disp2);
            s.wall_contacts += c.wall_contacts;
            s.pair_contacts += c.pair_contacts;
            s.overlap = s.overlap.merge(c.overlap);
            if s.non_finite.is_none() {
                s.non_finite = c.non_finite;
            }
        }
        if let Some(i) = s.non_finite {
            return Err(DemError::BlowUp {
                time: self.time,
                step: self.steps,
                particle: i,
                cause: "position or velocity became non-finite".into(),
            });
        }
        let worst = s.overlap.merge(body_worst);
        if worst.ratio > self.config.max_overlap_ratio {
            return Err(DemError::BlowUp {
                time: self.time,
                step: self.steps,
                particle: worst.particle,
                cause: format!(
                    "overlap reached {:.3} of the radius, beyond max_overlap_ratio {} (time step too large, or too fast an impact)",
                    worst.ratio, self.config.max_overlap_ratio
                ),
            });
        }
        // A sleeping particle does not move, so its displacement is the one measured when
        // it last moved: the running maximum bounds every particle's.
        self.disp_bound2 = self.disp_bound2.max(s.max_disp2);
        let half_skin = 0.5 * self.config.skin;
        if s.max_disp2 > half_skin * half_skin {
            self.list.stale = true;
        }
        Ok(StepStats {
            time: self.time,
            step: self.steps,
            kinetic_energy: s.kinetic,
            max_speed: s.max_speed2.sqrt(),
            pair_contacts: s.pair_contacts,
            wall_contacts: s.wall_contacts,
            body_contacts,
            max_overlap_ratio: worst.ratio,
            rebuilt,
        })
    }

    /// Takes `n` steps and returns the statistics of the last one.
    pub fn run(&mut self, n: u64) -> Result<StepStats, DemError> {
        let mut last = StepStats::default();
        for _ in 0..n {
            last = self.step()?;
        }
        Ok(last)
    }

    fn pass_bodies(&mut self) -> (usize, Worst) {
        if self.bodies.is_empty() {
            return (0, Worst::default());
        }
        let dt = self.config.dt;
        let law = self.config.law;
        let nm = self.n_materials;
        let r_max = self.r_max;
        let skin = self.config.skin;
        let params = &self.params;
        // Scratch kept across steps, so the body pass allocates nothing in steady state.
        let scratch = &mut self.body_scratch;
        let mut new_history = std::mem::take(&mut scratch.history);
        new_history.clear();
        let mut count = 0;
        let mut worst = Worst::default();
        for (b_idx, body) in self.bodies.iter_mut().enumerate() {
            body.contact_force = DVec3::ZERO;
            body.contact_torque = DVec3::ZERO;
            let (lo, hi) = body.world_aabb();
            let sleep = self.config.sleep;
            let margin = if sleep.enabled {
                sleep.body_margin.max(r_max)
            } else {
                r_max
            };
            let reach = DVec3::splat(margin + skin);
            let cands = &mut scratch.candidates;
            cands.clear();
            self.list
                .grid
                .for_each_in_box(lo - reach, hi + reach, |i| cands.push(i));
            let p = &self.particles;
            if sleep.enabled {
                // Particles near a body are kept awake.
                let m = DVec3::splat(margin);
                for &i in cands.iter() {
                    let x = p.position[i as usize];
                    if x.cmpge(lo - m).all() && x.cmple(hi + m).all() {
                        self.wake_now[i as usize].store(true, Relaxed);
                        self.chunk_wake_now[i as usize / CHUNK].store(true, Relaxed);
                    }
                }
            }
            let near = DVec3::splat(r_max);
            cands.retain(|&i| {
                let x = p.position[i as usize];
                x.cmpge(lo - near).all() && x.cmple(hi + near).all()
            });
            cands.sort_unstable();
            let old = &self.body_history;
            let body_ref = &*body;
            let com = body_ref.com();
            if scratch.slots.len() < cands.len() {
                scratch.slots.resize_with(cands.len(), Default::default);
            }
            cands
                .par_iter()
                .zip(scratch.slots.par_iter_mut())
                .map(|(&i, slot)| {
                    let (buf, hist) = (&mut slot.mesh, &mut slot.history);
                    let iu = i as usize;
                    let x = p.position[iu];
                    let r = p.radius[iu];
                    body_ref.shape.sphere_contacts(body_ref.to_local(x), r, buf);
                    let prev = history_of(old, b_idx as u32, i);
                    let c = &params[p.material[iu] as usize * nm + body_ref.material as usize];
                    let mut f_p = DVec3::ZERO;
                    let mut t_p = DVec3::ZERO;
                    let mut t_b = DVec3::ZERO;
                    hist.clear();
                    let mut w = Worst::default();
                    for mc in buf.iter() {
                        let n = body_ref.orientation * mc.normal;
                        let delta = r - mc.distance;
                        let point = body_ref.to_world(mc.point);
                        let lever = mc.distance;
                        let v_rel = p.velocity[iu]
                            - lever * p.angular_velocity[iu].cross(n)
                            - body_ref.velocity_at(point);
                        let mut state = match_history(prev, n);
                        let f = law.force(c, &mut state, n, delta, v_rel, dt);
                        f_p += f.force;
                        t_p += law.torque(&f, n, lever, c.mu_roll);
                        t_b += (point - com).cross(-f.force);
                        hist.push(BodyContactHistory {
                            body: b_idx as u32,
                            particle: i,
                            normal: n,
                            state,
                        });
                        w.take(delta / r, iu);
                    }
                    (i, f_p, t_p, t_b, w)
                })
                .collect_into_vec(&mut scratch.results);
            for (&(i, f_p, t_p, t_b, w), slot) in scratch.results.iter().zip(&scratch.slots) {
                let hist = &slot.history;
                if hist.is_empty() {
                    continue;
                }
                self.body_force[i as usize] += f_p;
                self.body_torque[i as usize] += t_p;
                self.body_chunks[i as usize / CHUNK] = true;
                body.contact_force -= f_p;
                body.contact_torque += t_b;
                count += hist.len();
                worst = worst.merge(w);
                new_history.extend_from_slice(hist);
            }
        }
        scratch.history = std::mem::replace(&mut self.body_history, new_history);
        (count, worst)
    }

    /// Whether chunk `c` is asleep and nobody woke it (nor touches a body): it then
    /// costs nothing.
    #[inline]
    fn chunk_idle(&self, c: usize) -> bool {
        self.chunk_dormant[c] && !self.chunk_wake_now[c].load(Relaxed) && !self.body_chunks[c]
    }

    /// Pass 2: every touching pair once, from its owner's side (the lower index), with
    /// the history of the pair. A pair is skipped only when both its particles sleep.
    fn pass_pairs(&mut self) -> Vec<PairStats> {
        match LawSel::of(self.config.law) {
            LawSel::Default => self.pass_pairs_with(DefaultLaw),
            LawSel::TotalCap => self.pass_pairs_with(TotalCapLaw),
            LawSel::Any => self.pass_pairs_with(AnyLaw(self.config.law)),
        }
    }

    /// Which owners and chunks the pair pass scans this step, into the reused buffers
    /// `pair_active`, `pair_scan` and `pair_skip`. With sleeping, an owner is scanned only
    /// when it or one of its partners can move (free, and awake or woken): the rest of its
    /// pairs are frozen. The owners to scan are the movers and their lower partners (the
    /// transposed index), found from the chunks that are not idle. A chunk of owners is
    /// skipped when none of its gaps can have closed (`closing`), or when none of its
    /// owners is to be scanned.
    fn mark_pair_scan(&mut self, closing: f64) {
        let n = self.particles.len();
        let n_chunks = n.div_ceil(CHUNK);
        let sleep_on = self.config.sleep.enabled;
        let mut active = std::mem::take(&mut self.pair_active);
        let mut scan = std::mem::take(&mut self.pair_scan);
        // Whether a chunk has an owner to scan, then (below) whether it is skipped.
        let mut chunk = std::mem::take(&mut self.pair_skip);
        chunk.clear();
        chunk.resize(n_chunks, !sleep_on);
        if sleep_on {
            active.clear();
            active.resize(n, false);
            scan.clear();
            scan.resize(n, false);
            let (p, list) = (&self.particles, &self.list);
            for c in 0..n_chunks {
                // (Tests set `scan_all` to check the scan set against scanning all.)
                if self.chunk_idle(c) && !self.scan_all {
                    continue; // nothing in it can move
                }
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let moves = p.mobility[i] == Mobility::Free
                        && (!self.sleep[i].asleep || self.wake_now[i].load(Relaxed));
                    if moves {
                        active[i] = true;
                    }
                    if moves || self.scan_all {
                        scan[i] = true;
                        chunk[c] = true;
                        for &o in &list.rev_owner[list.rev_range(i)] {
                            scan[o as usize] = true;
                            chunk[o as usize / CHUNK] = true;
                        }
                    }
                }
            }
        }
        for (c, flag) in chunk.iter_mut().enumerate() {
            *flag = self.chunk_gap[c] > closing || !*flag;
        }
        self.pair_active = active;
        self.pair_scan = scan;
        self.pair_skip = chunk;
    }

    fn pass_pairs_with<L: LawOf>(&mut self, lw: L) -> Vec<PairStats> {
        let n = self.particles.len();
        let n_chunks = n.div_ceil(CHUNK);
        let sleep_on = self.config.sleep.enabled;
        // Two particles have closed their gap by at most twice the largest displacement
        // since the build: an owner whose smallest gap is wider has nothing touching.
        let closing = 2.0 * self.disp_bound2.sqrt() * (1.0 + 1e-9) + self.list.gap_margin;
        self.mark_pair_scan(closing);
        let skip = &self.pair_skip[..];
        if skip.iter().all(|&s| s) {
            // Nothing to compute (a bed at rest): no parallel pass at all.
            return vec![PairStats::default(); n_chunks];
        }
        let dt = self.config.dt;
        let nm = self.n_materials;
        let params = &self.params;
        let list = &mut self.list;
        let min_gap = &list.min_gap[..];
        self.pair_out.resize(list.partner.len());
        let (offsets, partner) = (&list.offsets, &list.partner);
        // Each chunk of owners owns the contiguous run of list entries of its particles.
        let mut parts = Vec::with_capacity(n_chunks);
        {
            let mut hist: &mut [TangentialState] = &mut list.history;
            let mut touch: &mut [bool] = &mut list.touching;
            let mut force: &mut [DVec3] = &mut self.pair_out.force;
            let mut torque: &mut [[DVec3; 2]] = &mut self.pair_out.torque;
            let mut torqued: &mut [bool] = &mut self.pair_out.torqued;
            for c in 0..n_chunks {
                let lo = offsets[c * CHUNK] as usize;
                let hi = offsets[((c + 1) * CHUNK).min(n)] as usize;
                let (h, rest_h) = std::mem::take(&mut hist).split_at_mut(hi - lo);
                let (t, rest_t) = std::mem::take(&mut touch).split_at_mut(hi - lo);
                let (f, rest_f) = std::mem::take(&mut force).split_at_mut(hi - lo);
                let (q, rest_q) = std::mem::take(&mut torque).split_at_mut(hi - lo);
                let (qd, rest_qd) = std::mem::take(&mut torqued).split_at_mut(hi - lo);
                parts.push((
                    h,
                    t,
                    PairOutMut {
                        force: f,
                        torque: q,
                        torqued: qd,
                    },
                ));
                hist = rest_h;
                touch = rest_t;
                force = rest_f;
                torque = rest_q;
                torqued = rest_qd;
            }
        }
        let p = &self.particles;
        let (pos, vel, omega, radius, mat) = (
            &p.position[..],
            &p.velocity[..],
            &p.angular_velocity[..],
            &p.radius[..],
            &p.material[..],
        );
        let pair_flag = &self.pair_flag;
        let (active, scan) = (&self.pair_active[..], &self.pair_scan[..]);
        parts
            .into_par_iter()
            .enumerate()
            .map(|(c, (hs, tch, outs))| {
                let PairOutMut {
                    force: out_f,
                    torque: out_t,
                    torqued: out_q,
                } = outs;
                let law = lw.law();
                let mut st = PairStats::default();
                if skip[c] {
                    return st;
                }
                let entry0 = offsets[c * CHUNK] as usize;
                let (first, last) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
                let offs = &offsets[first..=last];
                for ((i, o), &gap) in (first..last)
                    .zip(offs.windows(2))
                    .zip(&min_gap[first..last])
                {
                    let (k0, k1) = (o[0] as usize, o[1] as usize);
                    if gap > closing {
                        continue; // nothing can touch yet (and nothing touched: gap < 0)
                    }
                    if sleep_on && !scan[i] {
                        continue; // neither it nor a partner moves
                    }
                    let x = pos[i];
                    let r = radius[i];
                    let awake_i = !sleep_on || active[i];
                    for (k, &j) in (k0..k1).zip(&partner[k0..k1]) {
                        let kl = k - entry0;
                        let j = j as usize;
                        if !awake_i && !active[j] {
                            continue; // neither moves: the pair is frozen
                        }
                        let d = x - pos[j];
                        let rsum = r + radius[j];
                        let d2 = d.length_squared();
                        if d2 >= rsum * rsum {
                            if tch[kl] {
                                tch[kl] = false;
                                hs[kl] = TangentialState::default();
                            }
                            continue;
                        }
                        tch[kl] = true;
                        let dist = d2.sqrt();
                        let nrm = d / dist;
                        let delta = rsum - dist;
                        // Lever arms to the middle of the overlap: they add up to the
                        // distance, so contact torques conserve angular momentum. The sums
                        // are written symmetrically in i and j: computed from j's side, every
                        // vector would come out exactly negated, so the partner's force is the
                        // negation of the owner's and its torque uses the same n × F_t.
                        let li = r - 0.5 * delta;
                        let lj = radius[j] - 0.5 * delta;
                        let v_rel = (vel[i] - vel[j]) - (li * omega[i] + lj * omega[j]).cross(nrm);
                        let cp = &params[mat[i] as usize * nm + mat[j] as usize];
                        let cf = law.force(cp, &mut hs[kl], nrm, delta, v_rel, dt);
                        out_f[kl] = cf.force;
                        let t_owner = law.torque(&cf, nrm, li, cp.mu_roll);
                        let t_partner = law.torque(&cf, nrm, lj, cp.mu_roll);
                        // Under the paper's rolling law every torque is zero: the particle
                        // pass then reads only the force.
                        out_q[kl] = t_owner != DVec3::ZERO || t_partner != DVec3::ZERO;
                        if out_q[kl] {
                            out_t[kl] = [t_owner, t_partner];
                        }
                        pair_flag[i].store(true, Relaxed);
                        pair_flag[j].store(true, Relaxed);
                        st.pair_contacts += 1;
                        st.overlap.take(delta / r.min(radius[j]), i);
                    }
                }
                st
            })
            .collect()
    }

    /// Pass 3: each particle sums its pair forces (in ascending partner order), adds its
    /// walls, the body forces and gravity, and integrates in place.
    fn pass_particles(&mut self) -> Vec<ChunkStats> {
        let pairs = self.pass_pairs();
        match LawSel::of(self.config.law) {
            LawSel::Default => self.pass_particles_with(DefaultLaw, pairs),
            LawSel::TotalCap => self.pass_particles_with(TotalCapLaw, pairs),
            LawSel::Any => self.pass_particles_with(AnyLaw(self.config.law), pairs),
        }
    }

    fn pass_particles_with<L: LawOf>(&mut self, lw: L, pairs: Vec<PairStats>) -> Vec<ChunkStats> {
        let n = self.particles.len();
        let stride = self.wall_stride;
        let p = &mut self.particles;
        let ctx = ParticleCtx {
            dt: self.config.dt,
            g: self.config.gravity,
            nm: self.n_materials,
            params: &self.params,
            walls: &self.walls,
            list: &self.list,
            pair_out: &self.pair_out,
            pair_flag: &self.pair_flag,
            sleep_cfg: self.config.sleep,
            fixed_forces: self.config.fixed_forces,
            wake_now: &self.wake_now,
            wake_next: &self.wake_next,
            chunk_wake_now: &self.chunk_wake_now,
            chunk_wake_next: &self.chunk_wake_next,
            wall_near: &self.wall_near,
            wall_axis: self
                .walls
                .iter()
                .map(|w| {
                    let n = w.normal.to_array();
                    let zeros = n.iter().filter(|c| **c == 0.0).count();
                    (zeros == 2)
                        .then(|| n.iter().position(|c| *c != 0.0))
                        .flatten()
                })
                .collect(),
            radius: &p.radius,
            mass: &p.mass,
            inertia: &p.inertia,
            material: &p.material,
            mobility: &p.mobility,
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
            .zip(self.body_force.par_chunks_mut(CHUNK))
            .zip(self.body_torque.par_chunks_mut(CHUNK))
            .zip(self.body_chunks.par_iter_mut())
            .zip(
                self.sleep
                    .par_chunks_mut(CHUNK)
                    .zip(self.chunk_dormant.par_iter_mut()),
            )
            .zip(pairs.into_par_iter())
            .enumerate()
            .map(
                |(
                    c,
                    (
                        (
                            (((((((((xs, vs), ws), fs), ts), whs), wts), bfs), bts), has_body),
                            (sls, dormant),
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
                    };
                    ctx.chunk(lw, c, chunk, ps)
                },
            )
            .collect()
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
    wall_axis: Vec<Option<usize>>,
    radius: &'a [f64],
    mass: &'a [f64],
    inertia: &'a [f64],
    material: &'a [crate::material::MaterialId],
    mobility: &'a [Mobility],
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
            let mut w_new = if t == DVec3::ZERO {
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

/// Which contact law a pass is compiled for: the common ones are constants, so their
/// sub-model choices fold away; any other is read at run time.
#[derive(Clone, Copy)]
enum LawSel {
    Default,
    TotalCap,
    Any,
}

impl LawSel {
    fn of(law: ContactLaw) -> Self {
        if law == DefaultLaw.law() {
            LawSel::Default
        } else if law == TotalCapLaw.law() {
            LawSel::TotalCap
        } else {
            LawSel::Any
        }
    }
}

/// A contact law known at compile time (or not).
trait LawOf: Copy + Send + Sync {
    fn law(self) -> ContactLaw;
}

/// `ContactLaw::default()`: Hooke, literal Voigt dashpot, cap on the spring, the paper's
/// rolling law.
#[derive(Clone, Copy)]
struct DefaultLaw;

impl LawOf for DefaultLaw {
    #[inline(always)]
    fn law(self) -> ContactLaw {
        ContactLaw {
            normal: NormalModel::Hooke,
            damping: DampingModel::Viscous,
            tangential: TangentialModel::HistorySpringCap,
            rolling: RollingModel::PaperThreshold,
        }
    }
}

/// The default law with the cap on spring + dashpot (LAMMPS `gran/hooke/history`).
#[derive(Clone, Copy)]
struct TotalCapLaw;

impl LawOf for TotalCapLaw {
    #[inline(always)]
    fn law(self) -> ContactLaw {
        ContactLaw {
            tangential: TangentialModel::HistoryTotalCap,
            ..DefaultLaw.law()
        }
    }
}

/// Any other law, read at run time.
#[derive(Clone, Copy)]
struct AnyLaw(ContactLaw);

impl LawOf for AnyLaw {
    #[inline(always)]
    fn law(self) -> ContactLaw {
        self.0
    }
}

/// The results of the touching pairs at this step, from their owners' side, per list
/// entry (valid where the entry is touching). Kept apart so that the particle pass, which
/// gathers them through the transposed index, reads 24 bytes per pair when no torque is
/// exerted (the paper's rolling law) instead of 72.
#[derive(Clone, Debug, Default)]
pub(crate) struct PairOut {
    /// Force on the owner (N); the partner gets its negation.
    pub force: Vec<DVec3>,
    /// Torques on the owner and on the partner (N·m), valid where `torqued`.
    pub torque: Vec<[DVec3; 2]>,
    /// Whether either torque of the entry is non-zero.
    pub torqued: Vec<bool>,
}

impl PairOut {
    fn resize(&mut self, entries: usize) {
        self.force.resize(entries, DVec3::ZERO);
        self.torque.resize(entries, [DVec3::ZERO; 2]);
        self.torqued.resize(entries, false);
    }
}

/// One chunk's slices of [`PairOut`].
struct PairOutMut<'a> {
    force: &'a mut [DVec3],
    torque: &'a mut [[DVec3; 2]],
    torqued: &'a mut [bool],
}

/// What the pair pass measures per chunk of owners.
#[derive(Clone, Copy, Default)]
struct PairStats {
    pair_contacts: usize,
    overlap: Worst,
}

/// Buffers of the body pass, reused from step to step.
#[derive(Clone, Debug, Default)]
pub(crate) struct BodyScratch {
    candidates: Vec<u32>,
    slots: Vec<CandidateSlot>,
    results: Vec<(u32, DVec3, DVec3, DVec3, Worst)>,
    /// The history vector of two steps ago, recycled as the next one.
    history: Vec<BodyContactHistory>,
}

/// Per candidate particle: its mesh contacts and their new history.
#[derive(Clone, Debug, Default)]
struct CandidateSlot {
    mesh: Vec<crate::mesh::MeshContact>,
    history: Vec<BodyContactHistory>,
}

/// The previous step's contacts of `particle` with `body` (history is sorted by body,
/// then particle).
fn history_of(h: &[BodyContactHistory], body: u32, particle: u32) -> &[BodyContactHistory] {
    let start = h.partition_point(|e| (e.body, e.particle) < (body, particle));
    let end = h[start..].partition_point(|e| (e.body, e.particle) == (body, particle)) + start;
    &h[start..end]
}

/// History of the previous contact whose normal is closest to `n` (within ~25°), or a
/// fresh one: a contact sliding across triangles of one surface keeps its spring.
fn match_history(prev: &[BodyContactHistory], n: DVec3) -> TangentialState {
    let mut best: Option<(f64, TangentialState)> = None;
    for e in prev {
        let c = e.normal.dot(n);
        if c > 0.9 && best.is_none_or(|(bc, _)| c > bc) {
            best = Some((c, e.state));
        }
    }
    best.map(|b| b.1).unwrap_or_default()
}

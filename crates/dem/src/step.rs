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

use std::sync::atomic::Ordering::Relaxed;

use glam::DVec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::contact::TangentialState;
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
        let p = &mut self.particles;
        std::mem::swap(&mut p.position, &mut self.next_position);
        std::mem::swap(&mut p.velocity, &mut self.next_velocity);
        std::mem::swap(&mut p.angular_velocity, &mut self.next_angular_velocity);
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

    fn pass_particles(&mut self) -> Vec<ChunkStats> {
        let n = self.particles.len();
        let dt = self.config.dt;
        let g = self.config.gravity;
        let law = self.config.law;
        let nm = self.n_materials;
        let params = &self.params;
        let walls = &self.walls;
        let stride = self.wall_stride;
        self.next_position.resize(n, DVec3::ZERO);
        self.next_velocity.resize(n, DVec3::ZERO);
        self.next_angular_velocity.resize(n, DVec3::ZERO);
        let list = &mut self.list;
        let (offsets, partner, reference) = (&list.offsets, &list.partner, &list.reference);
        // Each chunk of particles owns the contiguous run of list entries of its particles.
        let mut hist_chunks = Vec::with_capacity(n.div_ceil(CHUNK));
        let mut touch_chunks = Vec::with_capacity(n.div_ceil(CHUNK));
        {
            let mut hist: &mut [TangentialState] = &mut list.history;
            let mut touch: &mut [bool] = &mut list.touching;
            for c in 0..n.div_ceil(CHUNK) {
                let lo = offsets[c * CHUNK] as usize;
                let hi = offsets[((c + 1) * CHUNK).min(n)] as usize;
                let (h, rest_h) = std::mem::take(&mut hist).split_at_mut(hi - lo);
                let (t, rest_t) = std::mem::take(&mut touch).split_at_mut(hi - lo);
                hist_chunks.push(h);
                touch_chunks.push(t);
                hist = rest_h;
                touch = rest_t;
            }
        }
        let sleep_cfg = self.config.sleep;
        let (wake_now, wake_next) = (&self.wake_now, &self.wake_next);
        let wall_near = &self.wall_near;
        let (chunk_wake_now, chunk_wake_next) = (&self.chunk_wake_now, &self.chunk_wake_next);
        let p = &mut self.particles;
        let (pos, vel, omega) = (&p.position, &p.velocity, &p.angular_velocity);
        let (radius, mass, inertia, mat, mobility) =
            (&p.radius, &p.mass, &p.inertia, &p.material, &p.mobility);
        self.next_position
            .par_chunks_mut(CHUNK)
            .zip(self.next_velocity.par_chunks_mut(CHUNK))
            .zip(self.next_angular_velocity.par_chunks_mut(CHUNK))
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
            .zip(
                hist_chunks
                    .into_par_iter()
                    .zip(touch_chunks.into_par_iter()),
            )
            .enumerate()
            .map(
                |(
                    c,
                    (
                        (
                            (((((((((xs, vs), ws), fs), ts), whs), wts), bfs), bts), has_body),
                            (sls, dormant),
                        ),
                        (hs, tch),
                    ),
                )| {
                    let mut st = ChunkStats::default();
                    // Only chunks with a particle touching a body read the body forces.
                    let with_body = std::mem::take(has_body);
                    // A chunk whose particles all sleep, that nobody woke, costs nothing.
                    if sleep_cfg.enabled {
                        let woken = chunk_wake_now[c].load(Relaxed);
                        if woken {
                            chunk_wake_now[c].store(false, Relaxed);
                        }
                        if *dormant && !woken && !with_body {
                            return st;
                        }
                    }
                    let entry0 = offsets[c * CHUNK] as usize;
                    for l in 0..xs.len() {
                        let i = c * CHUNK + l;
                        let x = pos[i];
                        let v = vel[i];
                        let w = omega[i];
                        let r = radius[i];
                        if sleep_cfg.enabled {
                            let sl = &mut sls[l];
                            let woken = wake_now[i].load(Relaxed);
                            if woken {
                                wake_now[i].store(false, Relaxed);
                            }
                            if sl.asleep && !woken {
                                if sl.copies_owed > 0 {
                                    // The other half of the double buffer still holds an
                                    // older state: give it this one, once.
                                    sl.copies_owed -= 1;
                                    xs[l] = x;
                                    vs[l] = v;
                                    ws[l] = w;
                                }
                                continue;
                            }
                            if sl.asleep {
                                sl.asleep = false;
                                sl.quiet = 0;
                            }
                        }
                        let (mut f, mut t) = if with_body {
                            (std::mem::take(&mut bfs[l]), std::mem::take(&mut bts[l]))
                        } else {
                            (DVec3::ZERO, DVec3::ZERO)
                        };
                        let (k0, k1) = (offsets[i] as usize, offsets[i + 1] as usize);
                        for (kl, &j) in (k0 - entry0..k1 - entry0).zip(&partner[k0..k1]) {
                            let j = j as usize;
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
                            // distance, so contact torques conserve angular momentum. The
                            // sums below are written symmetrically in i and j, so the copy
                            // of this pair under j computes exactly the opposite force.
                            let li = r - 0.5 * delta;
                            let lj = radius[j] - 0.5 * delta;
                            let v_rel = (v - vel[j]) - (li * w + lj * omega[j]).cross(nrm);
                            let cp = &params[mat[i] as usize * nm + mat[j] as usize];
                            let cf = law.force(cp, &mut hs[kl], nrm, delta, v_rel, dt);
                            f += cf.force;
                            t += law.torque(&cf, nrm, li, cp.mu_roll);
                            if i < j {
                                st.pair_contacts += 1;
                            }
                            st.overlap.take(delta / r.min(radius[j]), i);
                        }
                        let touch = &mut wts[l];
                        // Only walls within reach at the last list build (or moving).
                        let mut near = wall_near[i] | *touch;
                        while near != 0 {
                            let wi = near.trailing_zeros() as usize;
                            near &= near - 1;
                            let wall = &walls[wi];
                            let dist = wall.distance(x);
                            let delta = r - dist;
                            let bit = 1u64 << wi;
                            if delta <= 0.0 {
                                if *touch & bit != 0 {
                                    *touch &= !bit;
                                    whs[l * stride + wi] = TangentialState::default();
                                }
                                continue;
                            }
                            *touch |= bit;
                            let h = &mut whs[l * stride + wi];
                            let nrm = wall.normal;
                            let v_rel = v - dist * w.cross(nrm) - wall.velocity;
                            let cp = &params[mat[i] as usize * nm + wall.material as usize];
                            let cf = law.force(cp, h, nrm, delta, v_rel, dt);
                            f += cf.force;
                            t += law.torque(&cf, nrm, dist, cp.mu_roll);
                            st.wall_contacts += 1;
                            st.overlap.take(delta / r, i);
                        }
                        fs[l] = f;
                        ts[l] = t;
                        if mobility[i] == Mobility::Fixed {
                            xs[l] = x;
                            vs[l] = v;
                            ws[l] = w;
                            continue;
                        }
                        let mut v_new = v + (f / mass[i] + g) * dt;
                        let x_new = x + v_new * dt;
                        let mut w_new = w + t / inertia[i] * dt;
                        if sleep_cfg.enabled {
                            let sl = &mut sls[l];
                            let quiet = v_new.length_squared() < sleep_cfg.speed * sleep_cfg.speed
                                && w_new.length_squared()
                                    < sleep_cfg.angular_speed * sleep_cfg.angular_speed;
                            if quiet {
                                sl.quiet = sl.quiet.saturating_add(1);
                                if sl.quiet >= sleep_cfg.quiet_steps {
                                    sl.asleep = true;
                                    sl.copies_owed = 1;
                                    v_new = DVec3::ZERO;
                                    w_new = DVec3::ZERO;
                                }
                            } else {
                                sl.quiet = 0;
                                // A moving particle wakes its listed neighbours next step.
                                for &j in &partner[k0..k1] {
                                    wake_next[j as usize].store(true, Relaxed);
                                    chunk_wake_next[j as usize / CHUNK].store(true, Relaxed);
                                }
                            }
                        }
                        vs[l] = v_new;
                        xs[l] = x_new;
                        ws[l] = w_new;
                        if !(x_new.is_finite() && v_new.is_finite() && w_new.is_finite())
                            && st.non_finite.is_none()
                        {
                            st.non_finite = Some(i);
                        }
                        st.kinetic += 0.5 * mass[i] * v_new.length_squared()
                            + 0.5 * inertia[i] * w_new.length_squared();
                        st.max_speed2 = st.max_speed2.max(v_new.length_squared());
                        st.max_disp2 = st.max_disp2.max((x_new - reference[i]).length_squared());
                    }
                    if sleep_cfg.enabled {
                        *dormant = sls.iter().enumerate().all(|(l, sl)| {
                            (sl.asleep && sl.copies_owed == 0)
                                || mobility[c * CHUNK + l] == Mobility::Fixed
                        });
                    }
                    st
                },
            )
            .collect()
    }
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

//! Stage 2, body contacts: the particles near each rigid body against its mesh, with the
//! contacts' tangential history matched from step to step by the normal's direction.

use std::sync::atomic::Ordering::Relaxed;

use crate::par::*;
use glam::DVec3;

use super::{Worst, CHUNK};
use crate::contact::TangentialState;
use crate::world::{BodyContactHistory, World};

impl World {
    /// Stage 2: the particle–body contacts, their forces on the particles (kept in
    /// `body_force`, `body_torque` for the particle pass) and the wrench on each body.
    pub(crate) fn pass_bodies(&mut self) -> (usize, Worst) {
        if self.bodies.is_empty() {
            return (0, Worst::default());
        }
        let dt = self.model.config.dt;
        let law = self.model.config.law;
        let nm = self.model.n_materials;
        let r_max = self.work.r_max;
        let skin = self.model.config.skin;
        let params = &self.model.params;
        // Scratch kept across steps, so the body pass allocates nothing in steady state.
        let scratch = &mut self.work.body_scratch;
        let mut new_history = std::mem::take(&mut scratch.history);
        new_history.clear();
        let mut count = 0;
        let mut worst = Worst::default();
        for (b_idx, body) in self.bodies.iter_mut().enumerate() {
            body.contact_force = DVec3::ZERO;
            body.contact_torque = DVec3::ZERO;
            let (lo, hi) = body.world_aabb();
            let sleep = self.model.config.sleep;
            let margin = if sleep.enabled {
                sleep.body_margin.max(r_max)
            } else {
                r_max
            };
            let reach = DVec3::splat(margin + skin);
            let cands = &mut scratch.candidates;
            cands.clear();
            self.work
                .list
                .grid
                .for_each_in_box(lo - reach, hi + reach, |i| cands.push(i));
            let p = &self.particles;
            if sleep.enabled {
                // Particles near a body are kept awake.
                let m = DVec3::splat(margin);
                for &i in cands.iter() {
                    let x = p.position[i as usize];
                    if x.cmpge(lo - m).all() && x.cmple(hi + m).all() {
                        self.work.wake_now[i as usize].store(true, Relaxed);
                        self.work.chunk_wake_now[i as usize / CHUNK].store(true, Relaxed);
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
                self.work.body_force[i as usize] += f_p;
                self.work.body_torque[i as usize] += t_p;
                self.work.body_chunks[i as usize / CHUNK] = true;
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
pub(crate) struct CandidateSlot {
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

//! Stage 3, pair contacts: every touching particle pair once, from its owner's side (the
//! lower index), with the pair's history; the results are kept per list entry
//! ([`PairOut`]) for the particle pass to gather.

use std::sync::atomic::Ordering::Relaxed;

use crate::par::*;
use glam::DVec3;

use super::kinematics::prefetch;
use super::pair_batch::{pairs_in_batches, BatchChunk, BatchInputs};
use super::{
    torque_free, vector_copies, AnyLaw, DefaultLaw, LawOf, LawSel, TotalCapLaw, Worst, CHUNK,
};
use crate::contact::{TangentialModel, TangentialState};
use crate::particles::Mobility;
use crate::world::World;

impl World {
    /// Whether chunk `c` is asleep and nobody woke it (nor touches a body): it then
    /// costs nothing.
    #[inline]
    pub(crate) fn chunk_idle(&self, c: usize) -> bool {
        self.chunk_dormant[c]
            && !self.work.chunk_wake_now[c].load(Relaxed)
            && !self.work.body_chunks[c]
    }

    /// Pass 2: every touching pair once, from its owner's side (the lower index), with
    /// the history of the pair. A pair is skipped only when both its particles sleep.
    pub(crate) fn pass_pairs(&mut self) -> Vec<PairStats> {
        match LawSel::of(self.model.config.law) {
            LawSel::Default => self.pass_pairs_on(DefaultLaw),
            LawSel::TotalCap => self.pass_pairs_on(TotalCapLaw),
            LawSel::Any => self.pass_pairs_on(AnyLaw(self.model.config.law)),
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
        let sleep_on = self.model.config.sleep.enabled;
        let mut active = std::mem::take(&mut self.work.pair_active);
        let mut scan = std::mem::take(&mut self.work.pair_scan);
        // Whether a chunk has an owner to scan, then (below) whether it is skipped.
        let mut chunk = std::mem::take(&mut self.work.pair_skip);
        chunk.clear();
        chunk.resize(n_chunks, !sleep_on);
        if sleep_on {
            active.clear();
            active.resize(n, false);
            scan.clear();
            scan.resize(n, false);
            let (p, list) = (&self.particles, &self.work.list);
            for c in 0..n_chunks {
                // (Tests set `scan_all` to check the scan set against scanning all.)
                if self.chunk_idle(c) && !self.work.scan_all {
                    continue; // nothing in it can move
                }
                for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let moves = p.mobility[i] == Mobility::Free
                        && (!self.sleep[i].asleep || self.work.wake_now[i].load(Relaxed));
                    if moves {
                        active[i] = true;
                    }
                    if moves || self.work.scan_all {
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
            *flag = self.work.chunk_gap[c] > closing || !*flag;
        }
        self.work.pair_active = active;
        self.work.pair_scan = scan;
        self.work.pair_skip = chunk;
    }

    vector_copies! {
    fn pass_pairs_on / pass_pairs_base / pass_pairs_avx2 / pass_pairs_avx512 <L: LawOf>(&mut self, lw: L) -> Vec<PairStats> {
        let n = self.particles.len();
        let n_chunks = n.div_ceil(CHUNK);
        let sleep_on = self.model.config.sleep.enabled;
        // Two particles have closed their gap by at most twice the largest displacement
        // since the build: an owner whose smallest gap is wider has nothing touching.
        let closing = 2.0 * self.work.disp_bound2.sqrt() * (1.0 + 1e-9) + self.work.list.gap_margin;
        self.mark_pair_scan(closing);
        if self.work.pair_skip.iter().all(|&s| s) {
            // Nothing to compute (a bed at rest): no parallel pass at all, and the packed
            // copy is left to go stale rather than kept for nothing (every particle
            // written, every step of a bed whose gaps stay open).
            self.work.kin.fresh = false;
            return vec![PairStats::default(); n_chunks];
        }
        // From here the particle pass keeps the copy.
        self.refresh_kinematics();
        let skip = &self.work.pair_skip[..];
        let dt = self.model.config.dt;
        let nm = self.model.n_materials;
        let params = &self.model.params;
        let list = &mut self.work.list;
        let min_gap = &list.min_gap[..];
        self.work.pair_out.resize(list.partner.len());
        let (offsets, partner, entry_owner) = (&list.offsets, &list.partner, &list.entry_owner);
        // Each chunk of owners owns the contiguous run of list entries of its particles.
        let mut parts = Vec::with_capacity(n_chunks);
        {
            let mut hist: &mut [TangentialState] = &mut list.history;
            let mut touch: &mut [bool] = &mut list.touching;
            let mut force: &mut [DVec3] = &mut self.work.pair_out.force;
            let mut torque: &mut [[DVec3; 2]] = &mut self.work.pair_out.torque;
            let mut torqued: &mut [bool] = &mut self.work.pair_out.torqued;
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
        let omega = &self.particles.angular_velocity[..];
        let kin = &self.work.kin.items[..];
        let pair_flag = &self.work.pair_flag;
        let (active, scan) = (&self.work.pair_active[..], &self.work.pair_scan[..]);
        // No pair torque for any pair of materials: the law's test need not run per pair.
        let torque_free = torque_free(lw.law(), params);
        // The shipped carving bed's law with every particle awake: in batches laid out by
        // quantity, which the compiler turns into vector code (`pair_batch`). Tests ask
        // for the entry-by-entry pass (`scalar_pairs`), and the branching gather, which
        // reads every chunk's pair flags, gets it too.
        let batches = !sleep_on
            && torque_free
            && lw.law().tangential == TangentialModel::HistoryTotalCap
            && !self.work.scalar_pairs
            && !self.work.branchy_gather;
        // The batches' forces are +0 wherever no contact is: made so once after a list
        // build, then kept by each pass (`PairOut::clean`).
        let zero_first = batches && !self.work.pair_out.clean;
        self.work.pair_out.clean = batches;
        let batch_inputs = BatchInputs {
            kin,
            omega,
            params,
            nm,
            dt,
            pair_flag,
            flag_chunks: &self.work.body_chunks,
            any_flags: self.work.body_chunks.iter().any(|&f| f),
        };
        parts
            .into_par_iter()
            .with_max_len(1)
            .enumerate()
            .map(|(c, (hs, tch, outs))| {
                let PairOutMut {
                    force: out_f,
                    torque: out_t,
                    torqued: out_q,
                } = outs;
                let law = lw.law();
                let mut st = PairStats::default();
                if zero_first {
                    out_f.fill(DVec3::ZERO);
                }
                if skip[c] {
                    return st;
                }
                let entry0 = offsets[c * CHUNK] as usize;
                let (first, last) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
                let offs = &offsets[first..=last];
                let entry_end = offs[last - first] as usize;
                if batches {
                    let chunk = BatchChunk {
                        partner: &partner[entry0..entry_end],
                        owner: &entry_owner[entry0..entry_end],
                        history: hs,
                        touching: tch,
                        force: out_f,
                    };
                    return pairs_in_batches(lw, &batch_inputs, chunk);
                }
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
                    let ki = &kin[i];
                    let (x, r) = (ki.x, ki.r);
                    let awake_i = !sleep_on || active[i];
                    // The owner's largest overlap ratio: every pair of the owner names the
                    // same particle, so one `take` per owner keeps the statistic exact.
                    let mut worst = f64::NEG_INFINITY;
                    for (k, &j) in (k0..k1).zip(&partner[k0..k1]) {
                        let kl = k - entry0;
                        if k + PREFETCH_AHEAD < entry_end {
                            prefetch(&kin[partner[k + PREFETCH_AHEAD] as usize]);
                        }
                        let j = j as usize;
                        if !awake_i && !active[j] {
                            continue; // neither moves: the pair is frozen
                        }
                        let kj = &kin[j];
                        let d = x - kj.x;
                        let rsum = r + kj.r;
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
                        let lj = kj.r - 0.5 * delta;
                        // Two particles that do not turn (angular velocities +0): the
                        // spin term from zeros, without reading them.
                        let spin = if ki.still && kj.still {
                            DVec3::ZERO.cross(nrm)
                        } else {
                            (li * omega[i] + lj * omega[j]).cross(nrm)
                        };
                        let v_rel = (ki.v - kj.v) - spin;
                        let cp = &params[ki.mat as usize * nm + kj.mat as usize];
                        let cf = law.force(cp, &mut hs[kl], nrm, delta, v_rel, dt);
                        out_f[kl] = cf.force;
                        // Under the paper's rolling law every torque is zero: the particle
                        // pass then reads only the force.
                        out_q[kl] = false;
                        if !torque_free && !law.never_torques(cp) {
                            let t_owner = law.torque(&cf, nrm, li, cp.mu_roll);
                            let t_partner = law.torque(&cf, nrm, lj, cp.mu_roll);
                            out_q[kl] = t_owner != DVec3::ZERO || t_partner != DVec3::ZERO;
                            if out_q[kl] {
                                out_t[kl] = [t_owner, t_partner];
                            }
                        }
                        pair_flag[i].store(true, Relaxed);
                        pair_flag[j].store(true, Relaxed);
                        st.pair_contacts += 1;
                        worst = worst.max(delta / r.min(kj.r));
                    }
                    if worst > f64::NEG_INFINITY {
                        st.overlap.take(worst, i);
                    }
                }
                st
            })
            .collect()
    }
    }
}

/// How many list entries ahead the pair pass asks for a partner's line: enough to cover
/// the time to the third-level cache with the work of the entries between.
const PREFETCH_AHEAD: usize = 8;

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
    /// Whether `force` is +0 (every bit clear) at every entry that is not touching, so
    /// that the one-pass gather sums forces without reading the touching flags. The
    /// batched pair pass keeps it: it clears the whole array once after each list build
    /// (which lays the entries out anew; `World::rebuild_list` clears the flag) and an
    /// entry's force when the entry stops touching. Any other pair pass clears the flag.
    pub clean: bool,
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
pub(crate) struct PairStats {
    pub pair_contacts: usize,
    pub overlap: Worst,
}

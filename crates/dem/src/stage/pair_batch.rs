//! The pair pass in batches laid out by quantity, for the shipped carving bed's kind of
//! law: the Coulomb cap on spring and dashpot (`TangentialModel::HistoryTotalCap`) with
//! no pair torque for any pair of materials, every particle awake (sleeping off).
//!
//! A chunk's entries are taken [`BATCH`] consecutive at a time, whatever owner each
//! belongs to (`NeighborList::entry_owner`), in four loops:
//!
//! 1. *test*: every entry's distance test; its touching flag is written (its history
//!    reset where it has just stopped touching), and a touching entry is appended to the
//!    batch, which is written at its end whatever the test says and grows only when the
//!    entry touches, so the loop has no branch on which entries touch (about 43 % of a
//!    settled bed's entries do not, in no pattern a predictor learns:
//!    `docs/bench/README.md`); the entries that have just stopped touching are gathered
//!    the same way and reset after the loop;
//! 2. *read*: for the touching entries, what the law needs (velocity difference, radii,
//!    history) into the batch, an array per quantity;
//! 3. *law*: the contact law itself (`ContactLaw::keep_in_plane` and
//!    `ContactLaw::force_with`, the ones every contact uses) on each touching entry,
//!    read from and written to the batch's arrays, in three loops (geometry, ξ turned,
//!    the rest). The compiler turns the law's branches into choices between values and
//!    the loops into vector code (four entries to a register in the AVX2 copy of the
//!    pass, eight in the AVX-512 copy), so no branch depends on which contacts slide or
//!    which histories turn;
//! 4. *write*: history and force back to the list's entries, and the statistics.
//!
//! Each entry takes the entry-by-entry pass's operations (`pass_pairs` in
//! [`super::pairs`]) in their order (Rust never fuses a multiply and an add, nor reorders
//! a sum, vector code or not), so every entry ends with the bits that pass gives it;
//! `tests::batches_run_as_the_entry_by_entry_pass` holds them to that.

use std::sync::atomic::{AtomicBool, Ordering::Relaxed};

use glam::DVec3;

use super::kinematics::{prefetch, Kin};
use super::pairs::PairStats;
use super::{LawOf, CHUNK};
use crate::contact::TangentialState;
use crate::material::ContactParams;

/// Entries per batch: its arrays (about 17 KiB) stay in the first-level cache.
const BATCH: usize = 64;

/// Entries ahead whose partners are asked for (as the entry-by-entry pass).
const PREFETCH_AHEAD: usize = 32;

/// What the batches read that is the same for every chunk.
pub(super) struct BatchInputs<'a> {
    /// The packed particles.
    pub kin: &'a [Kin],
    /// Angular velocities (rad/s), read only for particles that turn.
    pub omega: &'a [DVec3],
    /// Pair parameters, `nm` × `nm`.
    pub params: &'a [ContactParams],
    pub nm: usize,
    /// Time step (s).
    pub dt: f64,
    /// Per particle: set where the particle has a touching pair, for the chunks whose
    /// particle pass reads it (`flag_chunks`).
    pub pair_flag: &'a [AtomicBool],
    /// Per chunk of the particle pass: whether it reads `pair_flag` (a body touches it,
    /// so it gathers particle by particle); the others take the one-pass sums, which
    /// need no flag.
    pub flag_chunks: &'a [bool],
    /// Whether any chunk reads them.
    pub any_flags: bool,
}

/// One chunk's entries: what is read, and what is written, per entry. The torque flags
/// are not among them: under a law without pair torques no pass ever sets one (the
/// entry-by-entry pass writes false, new entries start false), and a world's law and
/// parameters never change, so the flags the gather of a chunk a body touches reads stay
/// false.
pub(super) struct BatchChunk<'a> {
    pub partner: &'a [u32],
    pub owner: &'a [u32],
    pub history: &'a mut [TangentialState],
    pub touching: &'a mut [bool],
    pub force: &'a mut [DVec3],
}

/// One batch of touching entries, an array per quantity: the law's inputs, then (some
/// in place) its outputs. Flags are words, 1 for true (the compiler makes vector code of
/// the law's loop only with flags as wide as its numbers).
struct Batch {
    /// The entry, as an index into the chunk's entries.
    entry: [u32; BATCH],
    /// Owner minus partner position (m).
    dx: [f64; BATCH],
    dy: [f64; BATCH],
    dz: [f64; BATCH],
    /// Summed radii (m), and each.
    rsum: [f64; BATCH],
    ro: [f64; BATCH],
    rj: [f64; BATCH],
    /// Owner minus partner velocity (m/s), then (in the law's loops) the relative
    /// velocity of the contact points.
    vx: [f64; BATCH],
    vy: [f64; BATCH],
    vz: [f64; BATCH],
    /// Both particles do not turn (angular velocities +0).
    still: [u64; BATCH],
    /// Angular velocities of owner and partner (rad/s), filled only when some pair of
    /// the batch turns.
    wo: [[f64; BATCH]; 3],
    wj: [[f64; BATCH]; 3],
    /// The history ξ (m): read, then replaced by the new one.
    xi: [[f64; BATCH]; 3],
    /// Sliding: read, then replaced.
    sliding: [u64; BATCH],
    /// Pair parameters per entry, filled only when the batch holds more than one pair
    /// of materials.
    p: [ContactParams; BATCH],
    /// The unit contact normal, from partner to owner.
    n: [[f64; BATCH]; 3],
    /// Outputs: force on the owner (N), overlap (m).
    f: [[f64; BATCH]; 3],
    delta: [f64; BATCH],
}

/// The pair parameters the law reads, for entry `k` of a batch.
trait PairParams {
    fn at<'a>(&'a self, b: &'a Batch, k: usize) -> &'a ContactParams;
}

/// Every entry of the batch has the same pair of materials.
struct Uniform<'a>(&'a ContactParams);

impl PairParams for Uniform<'_> {
    #[inline(always)]
    fn at<'a>(&'a self, _: &'a Batch, _: usize) -> &'a ContactParams {
        self.0
    }
}

/// Per entry, from the batch's array.
struct PerEntry;

impl PairParams for PerEntry {
    #[inline(always)]
    fn at<'a>(&'a self, b: &'a Batch, k: usize) -> &'a ContactParams {
        &b.p[k]
    }
}

/// The pair pass over one chunk's entries, a batch at a time.
#[inline(always)]
pub(super) fn pairs_in_batches<L: LawOf>(
    lw: L,
    inp: &BatchInputs<'_>,
    mut ch: BatchChunk<'_>,
) -> PairStats {
    // On the stack, 17 KiB, filled once a chunk: every loop reads only what the loops
    // before it wrote for the batch at hand, but for the law's last vector, whose lanes
    // past the batch's end compute on what is there (ones at first: normal numbers,
    // which cost the law no more than any).
    let mut b = Batch {
        entry: [0; BATCH],
        dx: [1.0; BATCH],
        dy: [1.0; BATCH],
        dz: [1.0; BATCH],
        rsum: [1.0; BATCH],
        ro: [1.0; BATCH],
        rj: [1.0; BATCH],
        vx: [1.0; BATCH],
        vy: [1.0; BATCH],
        vz: [1.0; BATCH],
        still: [1; BATCH],
        wo: [[1.0; BATCH]; 3],
        wj: [[1.0; BATCH]; 3],
        xi: [[1.0; BATCH]; 3],
        sliding: [0; BATCH],
        p: [ContactParams::default(); BATCH],
        f: [[1.0; BATCH]; 3],
        n: [[1.0; BATCH]; 3],
        delta: [1.0; BATCH],
    };
    batches(lw, inp, &mut ch, &mut b)
}

/// The batches of one chunk, in the batch `b`.
#[inline(always)]
fn batches<L: LawOf>(
    lw: L,
    inp: &BatchInputs<'_>,
    ch: &mut BatchChunk<'_>,
    b: &mut Batch,
) -> PairStats {
    let len = ch.partner.len();
    let mut st = PairStats::default();
    let (mut best, mut best_owner) = (f64::NEG_INFINITY, 0usize);
    for start in (0..len).step_by(BATCH) {
        let m = test(inp, ch, start, (len - start).min(BATCH), b);
        if m == 0 {
            continue;
        }
        let (uniform, turning) = read(inp, ch, m, b);
        match (uniform, turning) {
            (Some(p), false) => law_loop::<L, _, false>(lw, b, m, inp.dt, &Uniform(p)),
            (Some(p), true) => law_loop::<L, _, true>(lw, b, m, inp.dt, &Uniform(p)),
            (None, false) => law_loop::<L, _, false>(lw, b, m, inp.dt, &PerEntry),
            (None, true) => law_loop::<L, _, true>(lw, b, m, inp.dt, &PerEntry),
        }
        st.pair_contacts += m;
        for s in 0..m {
            let k = b.entry[s] as usize;
            ch.history[k] = TangentialState {
                xi: DVec3::new(b.xi[0][s], b.xi[1][s], b.xi[2][s]),
                sliding: b.sliding[s] != 0,
            };
            ch.force[k] = DVec3::new(b.f[0][s], b.f[1][s], b.f[2][s]);
            // The largest overlap ratio, on the lowest owner among ties, as the scalar
            // pass finds it (owners ascend along the entries). The division is made only
            // where the ratio can exceed the largest so far: fl(δ/r) > best needs
            // δ > best·r·(1 − 2⁻⁵²), which the test's margin of 1e-15 (well above its
            // own two roundings) never refuses.
            let (delta, r) = (b.delta[s], b.ro[s].min(b.rj[s]));
            if delta > best * r * (1.0 - 1e-15) {
                let ratio = delta / r;
                if ratio > best {
                    best = ratio;
                    best_owner = ch.owner[k] as usize;
                }
            }
        }
        if inp.any_flags {
            for &k in &b.entry[..m] {
                let (o, j) = (
                    ch.owner[k as usize] as usize,
                    ch.partner[k as usize] as usize,
                );
                if inp.flag_chunks[o / CHUNK] {
                    inp.pair_flag[o].store(true, Relaxed);
                }
                if inp.flag_chunks[j / CHUNK] {
                    inp.pair_flag[j].store(true, Relaxed);
                }
            }
        }
    }
    if best > f64::NEG_INFINITY {
        st.overlap.take(best, best_owner);
    }
    st
}

/// Loop 1: the distance test of entries `start..start + n` of the chunk (`n` ≤
/// [`BATCH`]); the touching ones are appended to the batch (entry and separation), and
/// their count is returned.
#[inline(always)]
fn test(
    inp: &BatchInputs<'_>,
    ch: &mut BatchChunk<'_>,
    start: usize,
    n: usize,
    b: &mut Batch,
) -> usize {
    let kin = inp.kin;
    let mut m = 0;
    // Entries that have just stopped touching, which lose their history after the loop
    // (rare; gathered as the touching ones, since a branch on the test inside the loop
    // would be mispredicted as often as the test goes either way).
    let mut resets = [0u32; BATCH];
    let mut r = 0;
    let end = start + n;
    let ahead = ch.partner.get(start + PREFETCH_AHEAD..).unwrap_or(&[]);
    let entries = ch.owner[start..end].iter().zip(&ch.partner[start..end]);
    for (l, ((&o, &j), t)) in entries.zip(&mut ch.touching[start..end]).enumerate() {
        if let Some(&p) = ahead.get(l) {
            prefetch(&kin[p as usize]);
        }
        let (a, c) = (&kin[o as usize], &kin[j as usize]);
        let (dx, dy, dz) = (a.x.x - c.x.x, a.x.y - c.x.y, a.x.z - c.x.z);
        let rsum = a.r + c.r;
        let d2 = dx * dx + dy * dy + dz * dz;
        // The complement of the scalar test `d2 >= rsum²` (a NaN distance touches).
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let touch = !(d2 >= rsum * rsum);
        // Written at the batch's end either way; kept only where the entry touches (the
        // slot is below `BATCH`: at most one per entry tested).
        let (k, slot) = ((start + l) as u32, m % BATCH);
        b.entry[slot] = k;
        (b.dx[slot], b.dy[slot], b.dz[slot], b.rsum[slot]) = (dx, dy, dz, rsum);
        m += touch as usize;
        let was = std::mem::replace(t, touch);
        resets[r % BATCH] = k;
        r += (was as usize) & !(touch as usize) & 1;
    }
    // Their force becomes +0, which the one-pass gather sums without a mask
    // (`PairOut::clean`).
    for &k in &resets[..r] {
        ch.history[k as usize] = TangentialState::default();
        ch.force[k as usize] = DVec3::ZERO;
    }
    m
}

/// Loop 2: what the law reads of the batch's `m` touching entries. Returns the pair
/// parameters when every entry has the same pair of materials (else they are in `b.p`),
/// and whether some pair turns (its angular velocities are then in `b.wo`, `b.wj`).
/// (Indexed loops: one index into a dozen of the batch's arrays at once.)
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn read<'a>(
    inp: &BatchInputs<'a>,
    ch: &BatchChunk<'_>,
    m: usize,
    b: &mut Batch,
) -> (Option<&'a ContactParams>, bool) {
    let (kin, nm) = (inp.kin, inp.nm);
    let mut pairs = [0u32; BATCH];
    for s in 0..m.min(BATCH) {
        let k = b.entry[s] as usize;
        let (o, j) = (ch.owner[k] as usize, ch.partner[k] as usize);
        let (a, c) = (&kin[o], &kin[j]);
        (b.ro[s], b.rj[s]) = (a.r, c.r);
        (b.vx[s], b.vy[s], b.vz[s]) = (a.v.x - c.v.x, a.v.y - c.v.y, a.v.z - c.v.z);
        b.still[s] = (a.still && c.still) as u64;
        pairs[s] = (a.mat as usize * nm + c.mat as usize) as u32;
        let h = &ch.history[k];
        (b.xi[0][s], b.xi[1][s], b.xi[2][s]) = (h.xi.x, h.xi.y, h.xi.z);
        b.sliding[s] = h.sliding as u64;
    }
    let turning = b.still[..m].contains(&0);
    if turning {
        for s in 0..m {
            let k = b.entry[s] as usize;
            let (a, c) = (
                inp.omega[ch.owner[k] as usize],
                inp.omega[ch.partner[k] as usize],
            );
            (b.wo[0][s], b.wo[1][s], b.wo[2][s]) = (a.x, a.y, a.z);
            (b.wj[0][s], b.wj[1][s], b.wj[2][s]) = (c.x, c.y, c.z);
        }
    }
    let first = pairs[0];
    if pairs[..m].iter().all(|&p| p == first) {
        return (Some(&inp.params[first as usize]), turning);
    }
    for s in 0..m {
        b.p[s] = inp.params[pairs[s] as usize];
    }
    (None, turning)
}

/// Loop 3: the law for the batch's first `n` entries, in three loops over them: the
/// geometry (normal, overlap, relative velocity), ξ turned into the tangent plane
/// (`ContactLaw::keep_in_plane`), and the rest of the law (`ContactLaw::force_with`
/// with `in_plane`). The same operations as one loop, in the same order for each entry,
/// but each loop's chain of dependent operations (a square root and divisions each) is
/// a third as long, so the processor overlaps more entries: the law's time per step
/// fell by a tenth with four-wide vectors and by a fifth with eight-wide
/// (`docs/bench/README.md`). `TURN`: some pair of the batch turns, so the spin term is
/// made from the angular velocities where the pair is not still.
#[inline(always)]
fn law_loop<L: LawOf, P: PairParams, const TURN: bool>(
    lw: L,
    b: &mut Batch,
    n: usize,
    dt: f64,
    params: &P,
) {
    let law = lw.law();
    // Rounded up to whole vectors of eight (AVX-512; two of the AVX2 copy's): the
    // entries past `n` hold what earlier batches (or the ones at the start) left,
    // numbers on which the law does no harm, and nothing reads their results; so no
    // entry is left to a scalar loop after the vector one.
    let n = ((n + 7) & !7).min(BATCH);
    for k in 0..n {
        // The entry-by-entry pass's geometry, in its operations.
        let d = DVec3::new(b.dx[k], b.dy[k], b.dz[k]);
        let dist = d.length_squared().sqrt();
        let nrm = d / dist;
        let delta = b.rsum[k] - dist;
        // Two particles that do not turn: the spin term from zeros.
        let spin = if TURN && b.still[k] == 0 {
            let li = b.ro[k] - 0.5 * delta;
            let lj = b.rj[k] - 0.5 * delta;
            let wo = DVec3::new(b.wo[0][k], b.wo[1][k], b.wo[2][k]);
            let wj = DVec3::new(b.wj[0][k], b.wj[1][k], b.wj[2][k]);
            (li * wo + lj * wj).cross(nrm)
        } else {
            DVec3::ZERO.cross(nrm)
        };
        let v_rel = DVec3::new(b.vx[k], b.vy[k], b.vz[k]) - spin;
        // The velocity difference is replaced by the relative velocity.
        (b.vx[k], b.vy[k], b.vz[k]) = (v_rel.x, v_rel.y, v_rel.z);
        (b.n[0][k], b.n[1][k], b.n[2][k]) = (nrm.x, nrm.y, nrm.z);
        b.delta[k] = delta;
    }
    for k in 0..n {
        let nrm = DVec3::new(b.n[0][k], b.n[1][k], b.n[2][k]);
        let mut state = TangentialState {
            xi: DVec3::new(b.xi[0][k], b.xi[1][k], b.xi[2][k]),
            sliding: false,
        };
        law.keep_in_plane(&mut state, nrm);
        (b.xi[0][k], b.xi[1][k], b.xi[2][k]) = (state.xi.x, state.xi.y, state.xi.z);
    }
    for k in 0..n {
        let nrm = DVec3::new(b.n[0][k], b.n[1][k], b.n[2][k]);
        let v_rel = DVec3::new(b.vx[k], b.vy[k], b.vz[k]);
        let mut state = TangentialState {
            xi: DVec3::new(b.xi[0][k], b.xi[1][k], b.xi[2][k]),
            sliding: b.sliding[k] != 0,
        };
        let cf = law.force_with(
            params.at(b, k),
            &mut state,
            nrm,
            b.delta[k],
            v_rel,
            dt,
            true,
        );
        b.f[0][k] = cf.force.x;
        b.f[1][k] = cf.force.y;
        b.f[2][k] = cf.force.z;
        b.xi[0][k] = state.xi.x;
        b.xi[1][k] = state.xi.y;
        b.xi[2][k] = state.xi.z;
        b.sliding[k] = state.sliding as u64;
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::super::kinematics::tests::{bits, carving_law, pile_in, slump_side_by_side};
    use crate::{SleepConfig, VectorUnits, World};

    /// The batches give the same run, bit for bit, as the entry-by-entry pass, under the
    /// shipped carving bed's kind of law (the cap on spring and dashpot, the paper's
    /// rolling threshold with μ_r far above μ), through a slump in which contacts are
    /// made, slide and break: with one material and with two (pairs whose parameters
    /// differ within a batch), and with particles that do not turn and with every third
    /// one spinning (the spin term from angular velocities); in the baseline copy of the
    /// pass, the AVX2 copy and the widest this processor has (AVX-512 where present).
    #[test]
    fn batches_run_as_the_entry_by_entry_pass() {
        let law = carving_law();
        let cfg = crate::WorldConfig {
            law,
            sleep: SleepConfig {
                enabled: false,
                ..SleepConfig::default()
            },
            ..crate::WorldConfig::default()
        };
        let cases = [(false, false), (true, false), (false, true), (true, true)];
        for ((mixed, spinning), units) in cases.into_iter().flat_map(|c| {
            [
                VectorUnits::Baseline,
                VectorUnits::Avx2,
                VectorUnits::Detect,
            ]
            .map(|u| (c, u))
        }) {
            let build = || {
                let mut w = pile_in(cfg, 0.285, mixed);
                if spinning {
                    let p = w.particles_mut();
                    for (i, om) in p.angular_velocity.iter_mut().enumerate() {
                        if i % 3 == 0 {
                            *om = DVec3::new(3.0, -2.0, 5.0) * (1.0 + i as f64 / 80.0);
                        }
                    }
                }
                w
            };
            let (mut batched, mut scalar) = (build(), build());
            batched.set_vector_units(units);
            scalar.work.scalar_pairs = true;
            assert!(batched.model.params.iter().all(|cp| law.never_torques(cp)));
            let seen = slump_side_by_side(&mut batched, &mut scalar, 1500);
            let what = format!("two materials {mixed}, spinning {spinning}, {units:?}");
            let broke = seen.broke;
            assert!(broke > 20, "{what}: entries that stopped touching: {broke}");
            assert!(seen.most > 50, "{what}: most pairs touching: {}", seen.most);
            assert!(
                seen.slid > 5,
                "{what}: most contacts sliding at once: {}",
                seen.slid
            );
            assert_eq!(bits(&batched), bits(&scalar), "{what}");
            let xi_bits = |w: &World| -> Vec<u64> {
                let h = &w.work.list.history;
                h.iter()
                    .flat_map(|h| h.xi.to_array().map(f64::to_bits))
                    .collect()
            };
            assert_eq!(xi_bits(&batched), xi_bits(&scalar), "{what}");
            assert_eq!(
                batched.work.list.touching, scalar.work.list.touching,
                "{what}"
            );
        }
    }

    /// Every entry that does not touch holds a force of +0 whenever the batches say so
    /// (`PairOut::clean`), which lets the one-pass gather sum without the touching
    /// flags: checked after every step of a slump whose list, with a skin of a
    /// thousandth of a radius, is built again and again with its entries laid out anew
    /// (so that a force left from the last layout would sit at an entry that does not
    /// touch), and the run is the entry-by-entry pass's, bit for bit.
    #[test]
    fn forces_of_entries_not_touching_stay_zero_through_list_builds() {
        let cfg = crate::WorldConfig {
            law: carving_law(),
            sleep: SleepConfig {
                enabled: false,
                ..SleepConfig::default()
            },
            skin: 7e-6,
            ..crate::WorldConfig::default()
        };
        // Stirred: every particle thrown its own way, so pairs keep forming and parting.
        let stirred = || {
            let mut w = pile_in(cfg, 0.285, false);
            for (i, v) in w.particles_mut().velocity.iter_mut().enumerate() {
                let a = i as f64;
                *v = 0.3 * DVec3::new(a.sin(), (2.0 * a).cos(), -0.5);
            }
            w
        };
        let (mut batched, mut scalar) = (stirred(), stirred());
        scalar.work.scalar_pairs = true;
        let (mut clean_steps, mut relaid) = (0, 0);
        for _ in 0..1500 {
            let layout = batched.work.list.partner.clone();
            let (sa, sb) = (batched.step().unwrap(), scalar.step().unwrap());
            assert_eq!(sa.pair_contacts, sb.pair_contacts);
            if batched.work.list.partner != layout {
                relaid += 1;
            }
            let out = &batched.work.pair_out;
            if out.clean {
                clean_steps += 1;
                for (k, (f, &t)) in out
                    .force
                    .iter()
                    .zip(&batched.work.list.touching)
                    .enumerate()
                {
                    if !t {
                        assert_eq!(f.to_array().map(f64::to_bits), [0; 3], "entry {k}");
                    }
                }
            }
        }
        assert!(relaid > 20, "list builds with a new layout: {relaid}");
        assert!(clean_steps > 1400, "steps with clean forces: {clean_steps}");
        assert!(
            !scalar.work.pair_out.clean,
            "the entry-by-entry pass keeps no promise"
        );
        assert_eq!(bits(&batched), bits(&scalar));
    }
}

//! Neighbour search: a cell grid builds Verlet lists with a skin; a list is rebuilt
//! only when some particle has moved more than half the skin since the last build, so
//! the cost per step is O(N) and the build is amortised. Tangential history lives with
//! the list entries and is carried over at each rebuild.

use crate::par::*;
use glam::DVec3;

use crate::contact::TangentialState;

/// Cap on grid cells per particle, so a few particles flung far away cannot make the
/// dense grid huge: past it the cells grow.
const MAX_CELLS_PER_PARTICLE: usize = 8;

/// A uniform grid of cells over the particles' bounding box, with particle indices
/// sorted by cell (and by index within a cell).
#[derive(Clone, Debug, Default)]
pub struct CellGrid {
    /// Lower corner (m).
    pub origin: DVec3,
    /// Cell edge (m).
    pub cell: f64,
    /// Cells along x, y, z.
    pub dims: [usize; 3],
    /// `start[c]..start[c+1]` indexes `sorted` for cell c.
    pub start: Vec<u32>,
    /// Particle indices sorted by cell.
    pub sorted: Vec<u32>,
}

/// The smallest and largest coordinates of `pos` (min and max are exact, so the order of
/// the reduction does not matter).
#[cfg(feature = "rayon")]
fn bounds(pos: &[DVec3]) -> (DVec3, DVec3) {
    let empty = || (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    pos.par_iter()
        .fold(empty, |(lo, hi), &p| (lo.min(p), hi.max(p)))
        .reduce(empty, |a, b| (a.0.min(b.0), a.1.max(b.1)))
}

#[cfg(not(feature = "rayon"))]
fn bounds(pos: &[DVec3]) -> (DVec3, DVec3) {
    let empty = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    pos.iter()
        .fold(empty, |(lo, hi), &p| (lo.min(p), hi.max(p)))
}

impl CellGrid {
    /// Builds the grid for `pos` with cells of at least `min_cell` (m).
    pub fn build(pos: &[DVec3], min_cell: f64) -> Self {
        let n = pos.len();
        if n == 0 {
            return Self::default();
        }
        let (lo, hi) = bounds(pos);
        let extent = (hi - lo).max(DVec3::splat(0.0));
        let mut cell = min_cell;
        let dims_for = |cell: f64| {
            [
                (extent.x / cell).floor() as usize + 1,
                (extent.y / cell).floor() as usize + 1,
                (extent.z / cell).floor() as usize + 1,
            ]
        };
        let mut dims = dims_for(cell);
        let cap = MAX_CELLS_PER_PARTICLE * n + 64;
        while dims[0].saturating_mul(dims[1]).saturating_mul(dims[2]) > cap {
            cell *= 1.5;
            dims = dims_for(cell);
        }
        let ncell = dims[0] * dims[1] * dims[2];
        let mut grid = Self {
            origin: lo,
            cell,
            dims,
            start: vec![0; ncell + 1],
            sorted: vec![0; n],
        };
        let cell_of: Vec<u32> = pos.par_iter().map(|&p| grid.cell_index(p) as u32).collect();
        for &c in &cell_of {
            grid.start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            grid.start[c + 1] += grid.start[c];
        }
        let mut fill = grid.start.clone();
        for (i, &c) in cell_of.iter().enumerate() {
            grid.sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        grid
    }

    /// Integer cell coordinates of `p`, clamped into the grid.
    #[inline]
    pub fn coords(&self, p: DVec3) -> [usize; 3] {
        let r = (p - self.origin) / self.cell;
        [
            (r.x.max(0.0) as usize).min(self.dims[0] - 1),
            (r.y.max(0.0) as usize).min(self.dims[1] - 1),
            (r.z.max(0.0) as usize).min(self.dims[2] - 1),
        ]
    }

    #[inline]
    fn cell_index(&self, p: DVec3) -> usize {
        let c = self.coords(p);
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Calls `f` for every particle in the cells that overlap the box [lo, hi].
    pub fn for_each_in_box(&self, lo: DVec3, hi: DVec3, mut f: impl FnMut(u32)) {
        if self.sorted.is_empty() {
            return;
        }
        let a = self.coords(lo);
        let b = self.coords(hi);
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let s = self.start[row + a[0]] as usize;
                let e = self.start[row + b[0] + 1] as usize;
                for &i in &self.sorted[s..e] {
                    f(i);
                }
            }
        }
    }
}

/// One owner's entries while a list is built: partners, history, touching, smallest gap.
type OwnerList = (Vec<u32>, Vec<TangentialState>, Vec<bool>, f64);

/// A list's CSR arrays while a build assembles them, owner after owner.
struct Assembly {
    offsets: Vec<u32>,
    partner: Vec<u32>,
    history: Vec<TangentialState>,
    touching: Vec<bool>,
    min_gap: Vec<f64>,
}

impl Assembly {
    fn with_capacity(owners: usize, entries: usize) -> Self {
        let mut offsets = Vec::with_capacity(owners + 1);
        offsets.push(0);
        Self {
            offsets,
            partner: Vec::with_capacity(entries),
            history: Vec::with_capacity(entries),
            touching: Vec::with_capacity(entries),
            min_gap: Vec::with_capacity(owners),
        }
    }

    /// The next owner's entries.
    fn push(&mut self, (js, hist, touch, gap): OwnerList) {
        self.partner.extend_from_slice(&js);
        self.history.extend_from_slice(&hist);
        self.touching.extend_from_slice(&touch);
        self.min_gap.push(gap);
        self.offsets.push(self.partner.len() as u32);
    }

    /// Owners `from..to` of `old`, unchanged: copied as one run, offsets shifted.
    fn copy_run(&mut self, old: &NeighborList, from: usize, to: usize) {
        if from == to {
            return;
        }
        let (s, e) = (old.offsets[from] as usize, old.offsets[to] as usize);
        let base = self.partner.len() as u32;
        self.offsets.extend(
            old.offsets[from + 1..=to]
                .iter()
                .map(|&o| o - s as u32 + base),
        );
        self.partner.extend_from_slice(&old.partner[s..e]);
        self.history.extend_from_slice(&old.history[s..e]);
        self.touching.extend_from_slice(&old.touching[s..e]);
        self.min_gap.extend_from_slice(&old.min_gap[from..to]);
    }
}

/// Half Verlet list in CSR form: each pair appears once, under its lower-indexed particle
/// (the *owner*), partners ascending, with a transposed index (`rev_*`) that gives every
/// particle the entries in which it is the partner, owners ascending. A step computes
/// each touching pair once, from the owner's side, and each particle then sums the
/// forces of its pairs in ascending partner order (transposed entries first, since their
/// owners are lower, then its own), which is the order a full list would give. The force
/// on the partner is the exact negation of the owner's (negation is exact in IEEE
/// arithmetic), so Newton's third law holds to the bit.
#[derive(Clone, Debug, Default)]
pub struct NeighborList {
    /// Skin distance (m): pairs closer than r_i + r_j + skin are listed.
    pub skin: f64,
    /// `offsets[i]..offsets[i+1]` are the entries owned by particle i.
    pub offsets: Vec<u32>,
    /// Partner of each entry (always above its owner), ascending within an owner.
    pub partner: Vec<u32>,
    /// Tangential history of each entry, as seen from its owner (the partner's is its
    /// negation).
    pub history: Vec<TangentialState>,
    /// Whether each entry was in contact at the last step (its history is live).
    pub touching: Vec<bool>,
    /// `rev_offsets[i]..rev_offsets[i+1]` index `rev_entry`/`rev_owner` for the entries
    /// whose partner is particle i, owners ascending.
    pub rev_offsets: Vec<u32>,
    /// The entry (index into `partner`) of each transposed item.
    pub rev_entry: Vec<u32>,
    /// The owner of each transposed item.
    pub rev_owner: Vec<u32>,
    /// The particle of each transposed item, so that a chunk's transposed items can be
    /// read in one pass (it is `partner[rev_entry[q]]`, kept to spare the pass that read
    /// at a scattered entry).
    pub rev_particle: Vec<u32>,
    /// The owner of each entry, so that a chunk's entries can be read in one pass (it
    /// follows from `offsets`, but only by walking them owner by owner).
    pub entry_owner: Vec<u32>,
    /// Positions at the last build (m).
    pub reference: Vec<DVec3>,
    /// Per owner, the smallest gap |x_i − x_j| − r_i − r_j over its entries at the last
    /// build (m; +∞ without entries, −∞ when an entry carries live history): while the
    /// particles have moved less than half of it since, none of its pairs can touch and
    /// the owner's scan is skipped.
    pub min_gap: Vec<f64>,
    /// Allowance for round-off in that test (m), from the size of the coordinates.
    pub gap_margin: f64,
    /// The grid of the last build, reused to find particles near bodies.
    pub grid: CellGrid,
    /// Number of builds so far.
    pub builds: u64,
    /// Set when the list must be rebuilt before the next force evaluation.
    pub stale: bool,
    /// Set when the next build must search every particle again (radii, mobility or
    /// walls changed by hand, a state imported), not only those that moved.
    pub full_next: bool,
    /// Builds so far that searched only the particles that had moved.
    pub partial_builds: u64,
    /// The particles that had moved, when the last build was partial (`None` after a
    /// full one): what else was computed per particle at a build needs redoing only
    /// for them.
    pub last_moved: Option<Vec<u32>>,
}

/// A partial build searches only the particles that moved since the last build; past
/// this fraction of moved particles a full build is cheaper.
const PARTIAL_MAX_MOVED: f64 = 0.125;

impl NeighborList {
    /// An empty list that will be built on first use.
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            stale: true,
            full_next: true,
            ..Self::default()
        }
    }

    /// Number of entries (listed pairs, each once).
    pub fn len(&self) -> usize {
        self.partner.len()
    }

    /// Whether no pairs are listed.
    pub fn is_empty(&self) -> bool {
        self.partner.is_empty()
    }

    /// The entries owned by particle `i` (partners above `i`).
    #[inline]
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i] as usize..self.offsets[i + 1] as usize
    }

    /// The transposed items of particle `i` (entries whose partner is `i`).
    #[inline]
    pub fn rev_range(&self, i: usize) -> std::ops::Range<usize> {
        self.rev_offsets[i] as usize..self.rev_offsets[i + 1] as usize
    }

    /// The entry of the pair (i, j) in either order, if listed.
    pub fn entry(&self, i: usize, j: usize) -> Option<usize> {
        let (a, b) = if i < j { (i, j) } else { (j, i) };
        if a == b || b >= self.offsets.len().saturating_sub(1) {
            return None;
        }
        let r = self.range(a);
        self.partner[r.clone()]
            .binary_search(&(b as u32))
            .ok()
            .map(|p| r.start + p)
    }

    /// The particles within listing reach of particle `i` (centres closer than
    /// r_i + r_j + skin), on one side (`above`: j > i only) or both, in grid order.
    #[allow(clippy::too_many_arguments)]
    fn search(
        grid: &CellGrid,
        pos: &[DVec3],
        radius: &[f64],
        skin: f64,
        i: usize,
        above: bool,
        pair_allowed: &(impl Fn(usize, usize) -> bool + Sync),
        out: &mut Vec<u32>,
    ) {
        let xi = pos[i];
        let ri = radius[i];
        let c = grid.coords(xi);
        let lo = [
            c[0].saturating_sub(1),
            c[1].saturating_sub(1),
            c[2].saturating_sub(1),
        ];
        let hi = [
            (c[0] + 1).min(grid.dims[0] - 1),
            (c[1] + 1).min(grid.dims[1] - 1),
            (c[2] + 1).min(grid.dims[2] - 1),
        ];
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = (z * grid.dims[1] + y) * grid.dims[0];
                let s = grid.start[row + lo[0]] as usize;
                let e = grid.start[row + hi[0] + 1] as usize;
                for &j in &grid.sorted[s..e] {
                    let j_us = j as usize;
                    if j_us == i || above && j_us < i {
                        continue;
                    }
                    let reach = ri + radius[j_us] + skin;
                    let d2 = (pos[j_us] - xi).length_squared();
                    if d2 < reach * reach && pair_allowed(i, j_us) {
                        out.push(j);
                    }
                }
            }
        }
    }

    /// Brings the list up to date for `pos`, searching again only around the particles
    /// that moved since the last build (a bed that mostly sleeps moves a few hundred of
    /// tens of thousands). The result has the partners, histories and transposed index a
    /// full [`rebuild`](Self::rebuild) would give, entry for entry: an owner none of whose
    /// pairs involves a moved particle keeps the partners of its last search, made at the
    /// same positions. Its smallest gap is kept too; it may be the −∞ of a contact that
    /// has since opened, which only means the owner is scanned, never skipped wrongly.
    /// Falls back to the full build when `full_next` is set or more than an eighth of
    /// the particles moved.
    pub fn update(
        &mut self,
        pos: &[DVec3],
        radius: &[f64],
        pair_allowed: impl Fn(usize, usize) -> bool + Sync,
    ) {
        let n = pos.len();
        if self.full_next || self.reference.len() != n || self.offsets.len() != n + 1 {
            return self.rebuild(pos, radius, pair_allowed);
        }
        let reference = &self.reference;
        let moved: Vec<u32> = (0..n as u32)
            .into_par_iter()
            .filter(|&i| pos[i as usize] != reference[i as usize])
            .collect();
        if moved.len() as f64 > PARTIAL_MAX_MOVED * n as f64 {
            return self.rebuild(pos, radius, pair_allowed);
        }
        let r_max = radius.iter().copied().fold(0.0, f64::max);
        let grid = CellGrid::build(pos, 2.0 * r_max + self.skin);
        let skin = self.skin;
        let mut is_moved = vec![false; n];
        for &i in &moved {
            is_moved[i as usize] = true;
        }
        // Pairs with a moved particle, as (owner, partner), from a search on both sides.
        let mut fresh: Vec<(u32, u32)> = moved
            .par_iter()
            .with_min_len(16)
            .flat_map_iter(|&i| {
                let mut js = Vec::new();
                Self::search(
                    &grid,
                    pos,
                    radius,
                    skin,
                    i as usize,
                    false,
                    &pair_allowed,
                    &mut js,
                );
                js.into_iter().map(move |j| (i.min(j), i.max(j)))
            })
            .collect();
        fresh.sort_unstable();
        fresh.dedup();
        // Owners whose entries change: the moved ones, and every owner of a pair with a
        // moved partner, before (the transposed index) or now (the fresh pairs).
        let mut affected = is_moved.clone();
        for &j in &moved {
            for &o in &self.rev_owner[self.rev_range(j as usize)] {
                affected[o as usize] = true;
            }
        }
        for &(o, _) in &fresh {
            affected[o as usize] = true;
        }
        let owners: Vec<u32> = (0..n as u32).filter(|&i| affected[i as usize]).collect();
        let old = &*self;
        let lists: Vec<OwnerList> = owners
            .par_iter()
            .with_min_len(64)
            .map(|&i| {
                let i = i as usize;
                let old_range = old.range(i);
                let old_partner = &old.partner[old_range.clone()];
                // Pairs of two particles that kept still stay as they were; the others
                // come from the search.
                let kept = old_partner
                    .iter()
                    .copied()
                    .filter(|&j| !is_moved[i] && !is_moved[j as usize]);
                let start = fresh.partition_point(|&(o, _)| (o as usize) < i);
                let end = start + fresh[start..].partition_point(|&(o, _)| o as usize == i);
                let mut js: Vec<u32> = kept.chain(fresh[start..end].iter().map(|p| p.1)).collect();
                js.sort_unstable();
                Self::owner_entries(
                    i,
                    js,
                    pos,
                    radius,
                    Some((
                        old_partner,
                        &old.history[old_range.clone()],
                        &old.touching[old_range],
                    )),
                )
            })
            .collect();
        let total: usize = self.partner.len() + lists.iter().map(|l| l.0.len()).sum::<usize>()
            - owners
                .iter()
                .map(|&i| self.range(i as usize).len())
                .sum::<usize>();
        let mut out = Assembly::with_capacity(n, total);
        let mut done = 0;
        for (&o, owned) in owners.iter().zip(lists) {
            let o = o as usize;
            out.copy_run(self, done, o);
            out.push(owned);
            done = o + 1;
        }
        out.copy_run(self, done, n);
        self.finish(pos, r_max, grid, out);
        self.partial_builds += 1;
        self.last_moved = Some(moved);
    }

    /// One owner's entries for its sorted partners `js`: the history of the pairs that
    /// were listed before (`old`: the owner's previous partners, history and touching),
    /// and the smallest gap at `pos`.
    fn owner_entries(
        i: usize,
        js: Vec<u32>,
        pos: &[DVec3],
        radius: &[f64],
        old: Option<(&[u32], &[TangentialState], &[bool])>,
    ) -> OwnerList {
        let xi = pos[i];
        let ri = radius[i];
        let mut gap = js.iter().fold(f64::INFINITY, |g, &j| {
            let j = j as usize;
            g.min((pos[j] - xi).length_squared().sqrt() - (ri + radius[j]))
        });
        let mut hist = vec![TangentialState::default(); js.len()];
        let mut touch = vec![false; js.len()];
        if let Some((old, old_history, old_touching)) = old {
            // Both lists ascending: carry the history of pairs that stay listed.
            let mut a = 0;
            for (b, &j) in js.iter().enumerate() {
                while a < old.len() && old[a] < j {
                    a += 1;
                }
                if a < old.len() && old[a] == j {
                    hist[b] = old_history[a];
                    touch[b] = old_touching[a];
                    if touch[b] {
                        // Its history must be dropped at the first step it is found
                        // apart: the scan may not be skipped.
                        gap = f64::NEG_INFINITY;
                    }
                }
            }
        }
        (js, hist, touch, gap)
    }

    /// Rebuilds the list for `pos`/`radius`, keeping the history of pairs listed before.
    /// `pair_allowed(i, j)` may exclude pairs (e.g. two fixed particles); it must be
    /// symmetric.
    pub fn rebuild(
        &mut self,
        pos: &[DVec3],
        radius: &[f64],
        pair_allowed: impl Fn(usize, usize) -> bool + Sync,
    ) {
        let n = pos.len();
        let r_max = radius.iter().copied().fold(0.0, f64::max);
        let grid = CellGrid::build(pos, 2.0 * r_max + self.skin);
        let skin = self.skin;
        let have_old = self.offsets.len() == n + 1;
        let old = &*self;
        let lists: Vec<OwnerList> = (0..n)
            .into_par_iter()
            .with_min_len(256)
            .map(|i| {
                let mut js: Vec<u32> = Vec::new();
                Self::search(&grid, pos, radius, skin, i, true, &pair_allowed, &mut js);
                js.sort_unstable();
                let prev = have_old.then(|| {
                    let r = old.range(i);
                    (
                        &old.partner[r.clone()],
                        &old.history[r.clone()],
                        &old.touching[r],
                    )
                });
                Self::owner_entries(i, js, pos, radius, prev)
            })
            .collect();
        let total: usize = lists.iter().map(|l| l.0.len()).sum();
        let mut out = Assembly::with_capacity(n, total);
        for owned in lists {
            out.push(owned);
        }
        self.finish(pos, r_max, grid, out);
        self.full_next = false;
        self.last_moved = None;
    }

    /// Installs a new list and builds what derives from it: the transposed index, the
    /// reference positions, the round-off allowance.
    fn finish(&mut self, pos: &[DVec3], r_max: f64, grid: CellGrid, out: Assembly) {
        let Assembly {
            offsets,
            partner,
            history,
            touching,
            min_gap,
        } = out;
        let n = pos.len();
        let total = partner.len();
        // The transposed index: counting sort by partner, filled in owner order.
        let mut rev_offsets = vec![0u32; n + 1];
        for &j in &partner {
            rev_offsets[j as usize + 1] += 1;
        }
        for i in 0..n {
            rev_offsets[i + 1] += rev_offsets[i];
        }
        let mut fill = rev_offsets.clone();
        let mut rev_entry = vec![0u32; total];
        let mut rev_owner = vec![0u32; total];
        let mut rev_particle = vec![0u32; total];
        let mut entry_owner = vec![0u32; total];
        for i in 0..n {
            let (k0, k1) = (offsets[i] as usize, offsets[i + 1] as usize);
            for (k, &j) in (k0..k1).zip(&partner[k0..k1]) {
                let j = j as usize;
                let slot = fill[j] as usize;
                rev_entry[slot] = k as u32;
                rev_owner[slot] = i as u32;
                rev_particle[slot] = j as u32;
                entry_owner[k] = i as u32;
                fill[j] += 1;
            }
        }
        self.offsets = offsets;
        self.partner = partner;
        self.history = history;
        self.touching = touching;
        self.rev_offsets = rev_offsets;
        self.rev_entry = rev_entry;
        self.rev_owner = rev_owner;
        self.rev_particle = rev_particle;
        self.entry_owner = entry_owner;
        self.reference.clear();
        self.reference.extend_from_slice(pos);
        self.min_gap = min_gap;
        // Coordinates carry a relative round-off of ~1e-16 and so do the distances made
        // from them: 1e-12 of the largest coordinate (plus 1e-9 of the radius) is far
        // above it and far below any gap that matters.
        let scale = pos.iter().fold(0.0f64, |m, x| m.max(x.abs().max_element()));
        self.gap_margin = 1e-12 * scale + 1e-9 * r_max + 1e-15;
        self.grid = grid;
        self.builds += 1;
        self.stale = false;
    }

    /// For each chunk of `chunk` owners, the smallest of their `min_gap`.
    pub fn chunk_min_gap(&self, chunk: usize) -> Vec<f64> {
        self.min_gap
            .chunks(chunk)
            .map(|g| g.iter().copied().fold(f64::INFINITY, f64::min))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator for the test's positions.
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The one-pass indices agree with the nested ones: an entry's owner, a transposed
    /// item's particle, entry and owner.
    fn indices_agree(l: &NeighborList) {
        let n = l.offsets.len() - 1;
        for i in 0..n {
            assert!(l.range(i).all(|k| l.entry_owner[k] as usize == i));
            for q in l.rev_range(i) {
                let k = l.rev_entry[q] as usize;
                assert_eq!(l.rev_particle[q] as usize, i);
                assert_eq!(l.partner[k] as usize, i);
                assert_eq!(l.rev_owner[q], l.entry_owner[k]);
            }
        }
        assert_eq!(l.entry_owner.len(), l.partner.len());
        assert_eq!(l.rev_particle.len(), l.rev_entry.len());
    }

    fn same_list(a: &NeighborList, b: &NeighborList) {
        indices_agree(a);
        assert_eq!(a.offsets, b.offsets);
        assert_eq!(a.partner, b.partner);
        assert_eq!(a.history, b.history);
        assert_eq!(a.touching, b.touching);
        assert_eq!(a.rev_offsets, b.rev_offsets);
        assert_eq!(a.rev_entry, b.rev_entry);
        assert_eq!(a.rev_owner, b.rev_owner);
        assert_eq!(a.rev_particle, b.rev_particle);
        assert_eq!(a.entry_owner, b.entry_owner);
        assert_eq!(a.reference, b.reference);
        // The gaps may differ only where the update keeps the −∞ of an entry that
        // touched just before an earlier search (it then never skips that owner, as a
        // touching entry makes both do), or where both are ≤ 0: the owner is never
        // skipped by either. An update never skips what the full build scans.
        let (mut open, mut kept_closed) = (0, 0);
        for (i, (&ga, &gb)) in a.min_gap.iter().zip(&b.min_gap).enumerate() {
            assert!(
                ga == gb || ga == f64::NEG_INFINITY || ga <= 0.0 && gb <= 0.0,
                "owner {i}: gap {ga} against {gb}"
            );
            if gb > 0.0 {
                open += 1;
                kept_closed += usize::from(ga != gb);
            }
        }
        // ... and that conservative −∞ stays rare: of the owners the full build could
        // skip, the update scans needlessly at most 5 % (here up to 24 of about 1,720).
        assert!(
            kept_closed * 20 <= open,
            "{kept_closed} of {open} skippable owners kept as never skipped"
        );
    }

    /// A partial update gives the list a full rebuild gives, history included, over
    /// several rounds of a few particles moving (some of them far, past the skin), with
    /// fixed-fixed pairs excluded.
    #[test]
    fn partial_update_equals_full_rebuild() {
        let n = 3000;
        let r = 0.5e-3;
        let mut seed = 7u64;
        let mut pos: Vec<DVec3> = (0..n)
            .map(|_| {
                DVec3::new(
                    lcg(&mut seed) * 0.03,
                    lcg(&mut seed) * 0.03,
                    lcg(&mut seed) * 0.01,
                )
            })
            .collect();
        let radius = vec![r; n];
        let fixed: Vec<bool> = (0..n).map(|i| i >= n - 400).collect();
        let allowed = |i: usize, j: usize| !(fixed[i] && fixed[j]);
        let mut list = NeighborList::new(0.2e-3);
        list.update(&pos, &radius, allowed);
        assert_eq!((list.builds, list.partial_builds), (1, 0));
        let mut partial_rounds = 0;
        for round in 0..12 {
            // Live history on the entries that touch, as the pair pass leaves it.
            for i in 0..n {
                for k in list.range(i) {
                    let j = list.partner[k] as usize;
                    list.touching[k] = (pos[i] - pos[j]).length() < 2.0 * r;
                    list.history[k].xi = if list.touching[k] {
                        DVec3::new(k as f64, round as f64, 1.0)
                    } else {
                        DVec3::ZERO
                    };
                }
            }
            // A few particles move (none in round 5: an update with nothing moved).
            let movers = if round == 5 { 0 } else { 40 + round * 7 };
            for _ in 0..movers {
                let i = (lcg(&mut seed) * n as f64) as usize;
                let far = if lcg(&mut seed) < 0.2 { 5e-3 } else { 0.3e-3 };
                pos[i] += DVec3::new(
                    (lcg(&mut seed) - 0.5) * far,
                    (lcg(&mut seed) - 0.5) * far,
                    (lcg(&mut seed) - 0.5) * far,
                );
            }
            let mut full = list.clone();
            full.rebuild(&pos, &radius, allowed);
            list.update(&pos, &radius, allowed);
            same_list(&list, &full);
            partial_rounds += 1;
        }
        assert_eq!(list.partial_builds, partial_rounds);
        // Many movers: the update falls back to the full build.
        for p in pos.iter_mut() {
            p.x += 1e-5;
        }
        let before = list.partial_builds;
        let mut full = list.clone();
        full.rebuild(&pos, &radius, allowed);
        list.update(&pos, &radius, allowed);
        same_list(&list, &full);
        assert_eq!(list.partial_builds, before);
    }
}

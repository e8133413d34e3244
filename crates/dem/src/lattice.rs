//! Particle arrangements used to start beds: a hexagonal monolayer, a touching hexagonal
//! layer that covers a rectangle (a rough base of fixed particles), and a seeded random
//! cloud to pour from.

use glam::DVec3;

/// A hexagonal monolayer of `count` sites at height `z` inside [r, lx − r] × [r, ly − r]:
/// rows along y spaced s √3/2 in x, sites in a row spaced s, odd rows shifted by s/2.
/// The spacing s is the largest (in 1 µm steps, from 1.1 × 2r down to 2r) for which the
/// lattice holds `count` sites; sites fill row by row from x = r, y = r.
/// Returns the sites and the spacing, or `None` when even touching spheres do not fit.
pub fn hex_monolayer(count: usize, r: f64, lx: f64, ly: f64, z: f64) -> Option<(Vec<DVec3>, f64)> {
    let capacity = |s: f64| -> (usize, usize) {
        let row = s * 3f64.sqrt() / 2.0;
        let rows = ((lx - 2.0 * r) / row).floor() as usize + 1;
        // odd rows are shifted by s/2 and must still fit
        let per_row = ((ly - 2.0 * r - 0.5 * s) / s).floor() as usize + 1;
        (rows, per_row)
    };
    let step = 1e-6;
    let mut s = 2.2 * r;
    while s >= 2.0 * r - 1e-12 {
        let (rows, per_row) = capacity(s);
        if rows * per_row >= count {
            let row = s * 3f64.sqrt() / 2.0;
            let mut sites = Vec::with_capacity(count);
            'fill: for i in 0..rows {
                let shift = if i % 2 == 1 { 0.5 * s } else { 0.0 };
                for j in 0..per_row {
                    if sites.len() == count {
                        break 'fill;
                    }
                    sites.push(DVec3::new(r + i as f64 * row, r + shift + j as f64 * s, z));
                }
            }
            return Some((sites, s));
        }
        s -= step;
    }
    None
}

/// A hexagonal layer of touching spheres (spacing 2r) covering the rectangle
/// [x0, x1] × [y0, y1] at height `z`: every site lies inside it, and no point of it is
/// farther than about r from a site. Rows run along y, spaced r √3 in x.
pub fn hex_cover(r: f64, x0: f64, x1: f64, y0: f64, y1: f64, z: f64) -> Vec<DVec3> {
    let s = 2.0 * r;
    let row = s * 3f64.sqrt() / 2.0;
    let mut sites = Vec::new();
    let mut i = 0usize;
    loop {
        let x = x0 + r + i as f64 * row;
        if x > x1 - r + 1e-12 {
            break;
        }
        let mut y = y0 + r + if i % 2 == 1 { r } else { 0.0 };
        while y <= y1 - r + 1e-12 {
            sites.push(DVec3::new(x, y, z));
            y += s;
        }
        i += 1;
    }
    sites
}

/// Where a poured bed starts: `count` sphere centres of radius `r` scattered at random
/// (deterministic from `seed`) over the box [x0, x1] × [y0, y1] from height `z0` upward,
/// one sphere in each of `count` cells of a cubic grid of side 2.4 r chosen at random,
/// jittered inside its cell. No two spheres overlap, whatever the seed. The cloud fills
/// every cell layer it starts but the top one at `fill` (0 < fill ≤ 1) of its cells.
/// Returns the centres and the cloud's top (m), or `None` when the box is narrower than
/// one cell.
pub fn pour_cloud(
    count: usize,
    r: f64,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    z0: f64,
    fill: f64,
    seed: u64,
) -> Option<(Vec<DVec3>, f64)> {
    let a = 2.4 * r;
    let nx = ((x1 - x0) / a).floor() as usize;
    let ny = ((y1 - y0) / a).floor() as usize;
    if nx == 0 || ny == 0 || !(fill > 0.0 && fill <= 1.0) {
        return None;
    }
    let per_layer = nx * ny;
    let cells_needed = (count as f64 / fill).ceil() as usize;
    let layers = cells_needed.div_ceil(per_layer).max(1);
    let mut rng = SplitMix64(seed ^ 0x9e37_79b9_7f4a_7c15);
    // A partial Fisher-Yates shuffle picks `count` distinct cells.
    let total = layers * per_layer;
    let mut cells: Vec<u32> = (0..total as u32).collect();
    let count = count.min(total);
    for k in 0..count {
        let j = k + (rng.next_u64() % (total - k) as u64) as usize;
        cells.swap(k, j);
    }
    let mut chosen = cells[..count].to_vec();
    // Cells in index order, so the particle order is spatial (better memory locality),
    // and deterministic.
    chosen.sort_unstable();
    let room = (a - 2.0 * r) / 2.0;
    let sites = chosen
        .iter()
        .map(|&c| {
            let c = c as usize;
            let (k, rest) = (c / per_layer, c % per_layer);
            let (i, j) = (rest / ny, rest % ny);
            let mut jitter = || (rng.next_f64() * 2.0 - 1.0) * room;
            DVec3::new(
                x0 + (i as f64 + 0.5) * a + jitter(),
                y0 + (j as f64 + 0.5) * a + jitter(),
                z0 + (k as f64 + 0.5) * a + jitter(),
            )
        })
        .collect();
    Some((sites, z0 + layers as f64 * a))
}

/// SplitMix64: a small deterministic generator, enough for seeded packings.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_bed_fits_with_a_small_gap() {
        let (sites, s) = hex_monolayer(22_821, 7e-3, 2.7, 1.5, 7e-3).unwrap();
        assert_eq!(sites.len(), 22_821);
        assert!(s > 2.0 * 7e-3 && s < 2.1 * 7e-3, "spacing {s}");
        for p in &sites {
            assert!(p.x >= 7e-3 - 1e-12 && p.x <= 2.7 - 7e-3 + 1e-12);
            assert!(p.y >= 7e-3 - 1e-12 && p.y <= 1.5 - 7e-3 + 1e-12);
        }
        // Nearest neighbours are exactly s apart (the second site of row 0, the first of row 1).
        assert!(((sites[1] - sites[0]).length() - s).abs() < 1e-12);
        let per_row = sites.iter().take_while(|p| p.x == sites[0].x).count();
        assert!(((sites[per_row] - sites[0]).length() - s).abs() < 1e-12);
    }

    #[test]
    fn too_many_sites_do_not_fit() {
        assert!(hex_monolayer(1_000_000, 7e-3, 2.7, 1.5, 0.0).is_none());
    }

    #[test]
    fn hex_cover_stays_inside_and_touches() {
        let r = 7e-3;
        let sites = hex_cover(r, -0.1, 0.2, -0.05, 0.05, -r);
        assert!(sites.len() > 100);
        for p in &sites {
            assert!(p.x >= -0.1 + r - 1e-12 && p.x <= 0.2 - r + 1e-12);
            assert!(p.y >= -0.05 + r - 1e-12 && p.y <= 0.05 - r + 1e-12);
        }
        // Neighbours touch (2r) and none overlap.
        let mut nearest = f64::INFINITY;
        for (i, a) in sites.iter().enumerate() {
            for b in &sites[i + 1..] {
                nearest = nearest.min((*a - *b).length());
            }
        }
        assert!((nearest - 2.0 * r).abs() < 1e-12, "{nearest}");
        // Area per site of a touching hexagonal layer: 2 sqrt(3) r^2 (edges aside).
        let per_site = 0.3 * 0.1 / sites.len() as f64;
        assert!(per_site > 2.0 * 3f64.sqrt() * r * r && per_site < 1.4 * 2.0 * 3f64.sqrt() * r * r);
    }

    #[test]
    fn pour_cloud_is_seeded_inside_and_never_overlaps() {
        let r = 7e-3;
        let (a, top) = pour_cloud(2_000, r, (0.0, 0.4), (-0.2, 0.2), 0.0, 0.5, 7).unwrap();
        let (b, _) = pour_cloud(2_000, r, (0.0, 0.4), (-0.2, 0.2), 0.0, 0.5, 7).unwrap();
        let (c, _) = pour_cloud(2_000, r, (0.0, 0.4), (-0.2, 0.2), 0.0, 0.5, 8).unwrap();
        assert_eq!(a.len(), 2_000);
        assert_eq!(a, b);
        assert_ne!(a, c);
        for p in &a {
            assert!(p.x >= r && p.x <= 0.4 - r && p.y >= -0.2 + r && p.y <= 0.2 - r);
            assert!(p.z >= r && p.z <= top - r, "{p} top {top}");
        }
        for (i, p) in a.iter().enumerate() {
            for q in &a[i + 1..] {
                assert!((*p - *q).length() >= 2.0 * r, "overlap {p} {q}");
            }
        }
        // Cells of 16.8 mm: 23 x 23 per layer; 2,000 spheres in half the cells need
        // 4,000 cells, 8 layers.
        assert!((top - 8.0 * 2.4 * r).abs() < 1e-12, "{top}");
        assert!(pour_cloud(10, r, (0.0, 0.01), (0.0, 1.0), 0.0, 0.5, 1).is_none());
    }
}

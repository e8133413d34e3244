//! Particle arrangements used to start beds: a hexagonal monolayer.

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
}

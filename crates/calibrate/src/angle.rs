//! The angle of repose from a heap's free surface: a column profile of the surface
//! particles and a robust line fit between stated fractions of the heap's height.

use glam::DVec3;
use serde::Serialize;

use crate::config::Measure;
use crate::error::CalibrateError;

/// The measured angle and what it was measured from.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AngleFit {
    /// Angle of repose (degrees): atan of minus the fitted slope dz/dx (the heap falls
    /// away from the back wall at x = 0).
    pub angle_deg: f64,
    /// One standard error of the angle from the fit's residuals (degrees).
    pub uncertainty_deg: f64,
    /// Fitted slope dz/dx (dimensionless).
    pub slope: f64,
    /// Fitted height at x = 0 (m).
    pub intercept_m: f64,
    /// Which profile was fitted: "columns" (the top of each column's highest particle,
    /// for slopes up to 45°) or "rows" (the outer edge of each row's outermost
    /// particle, for steeper faces).
    pub method: &'static str,
    /// Height of the heap: the highest surface point above the floor (m).
    pub heap_height_m: f64,
    /// The fitted band of heights (m): [lo_fraction, hi_fraction] × heap height.
    pub band_m: [f64; 2],
    /// Surface points (x, z) in the band that the final fit used (m).
    pub used: Vec<[f64; 2]>,
    /// Surface points in the band dropped as outliers (m).
    pub dropped: Vec<[f64; 2]>,
    /// The whole surface profile (x, z of the top of each column's highest particle), m.
    pub profile: Vec<[f64; 2]>,
    /// Particles left out as strays (fewer contacts than `min_contacts`).
    pub strays: usize,
}

/// Measures the angle of repose of a heap of spheres (centres `positions`, radii `radii`,
/// m) resting on a floor at z = 0 against a back wall at x = 0. Only x and z matter (the
/// heap is viewed from the side, along y).
///
/// 1. A particle counts only if it touches (within 2% of its radius) at least
///    `min_contacts` other particles, the floor or the back wall: strays are left out.
/// 2. The counted particles are binned in x into columns `bin_diameters` diameters wide;
///    each column's surface point is the top (x, z + r) of its highest particle.
/// 3. From the highest column toward +x, columns are followed while their surface stays
///    at or above `lo_fraction` × heap height (the run-out and anything beyond a gap
///    are left out); those with surface heights in [lo, hi] × heap height are fitted.
/// 4. Least squares z = a + b x; points with residuals beyond `outlier_sigmas` robust
///    standard deviations (1.4826 × median |residual|) are dropped and the line refitted.
/// 5. A face steeper than 45° crosses fewer columns than rows of the band: each row
///    (`bin_diameters` high) in the band gives the outer edge (x + r, z) of its
///    outermost particle short of the toe, and when there are more rows than columns,
///    x is fitted against z the same way instead.
pub fn measure(
    positions: &[DVec3],
    radii: &[f64],
    m: &Measure,
) -> Result<AngleFit, CalibrateError> {
    let n = positions.len();
    if n == 0 || radii.len() != n {
        return Err(CalibrateError::Unmeasurable {
            reason: format!("{n} positions and {} radii", radii.len()),
        });
    }
    let r_max = radii.iter().copied().fold(0.0, f64::max);
    // Contacts, with a cell grid in (x, z) so large heaps stay cheap.
    let cell = 2.0 * r_max * 1.05;
    let key = |p: DVec3| ((p.x / cell).floor() as i64, (p.z / cell).floor() as i64);
    let mut grid: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
    for (i, p) in positions.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(i);
    }
    let mut counted = vec![false; n];
    let mut strays = 0;
    for i in 0..n {
        let (p, r) = (positions[i], radii[i]);
        let tol = 0.02 * r;
        let mut contacts = usize::from(p.z - r <= tol) + usize::from(p.x - r <= tol);
        let (cx, cz) = key(p);
        for dx in -1..=1 {
            for dz in -1..=1 {
                if let Some(list) = grid.get(&(cx + dx, cz + dz)) {
                    for &j in list {
                        if j != i && (positions[j] - p).length() <= r + radii[j] + tol {
                            contacts += 1;
                        }
                    }
                }
            }
        }
        if contacts >= m.min_contacts {
            counted[i] = true;
        } else {
            strays += 1;
        }
    }
    let width = m.bin_diameters * 2.0 * r_max;
    let x_max = (0..n)
        .filter(|&i| counted[i])
        .map(|i| positions[i].x)
        .fold(0.0, f64::max);
    let bins = ((x_max / width).floor() as usize + 1).min(1_000_000);
    let mut top: Vec<Option<[f64; 2]>> = vec![None; bins];
    for i in (0..n).filter(|&i| counted[i]) {
        let b = ((positions[i].x.max(0.0) / width).floor() as usize).min(bins - 1);
        let t = [positions[i].x, positions[i].z + radii[i]];
        if top[b].is_none_or(|o| t[1] > o[1]) {
            top[b] = Some(t);
        }
    }
    let profile: Vec<[f64; 2]> = top.iter().flatten().copied().collect();
    let (i_max, height) = top
        .iter()
        .enumerate()
        .filter_map(|(i, t)| t.map(|t| (i, t[1])))
        .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
    if !height.is_finite() || height <= 0.0 {
        return Err(CalibrateError::Unmeasurable {
            reason: "no particle touches enough others to form a heap".into(),
        });
    }
    let band = [m.lo_fraction * height, m.hi_fraction * height];
    // Columns from the highest toward +x while the surface stays at or above the band.
    let mut cols = Vec::new();
    let mut x_toe = top[i_max].map_or(0.0, |t| t[0]);
    for t in &top[i_max..] {
        match t {
            Some(t) if t[1] >= band[0] => {
                x_toe = x_toe.max(t[0]);
                if t[1] <= band[1] {
                    cols.push(*t);
                }
            }
            _ => break,
        }
    }
    // Rows: the outer edge (x + r, z) of the outermost particle at each height in the
    // band, among those not beyond the toe's column.
    let x_limit = x_toe + width;
    let n_rows = (((band[1] - band[0]) / width).floor() as usize + 1).min(1_000_000);
    let mut ends: Vec<Option<[f64; 2]>> = vec![None; n_rows];
    for i in (0..n).filter(|&i| counted[i] && positions[i].x <= x_limit) {
        let z = positions[i].z;
        if z < band[0] || z > band[1] {
            continue;
        }
        let k = (((z - band[0]) / width).floor() as usize).min(n_rows - 1);
        let e = [positions[i].x + radii[i], z];
        if ends[k].is_none_or(|o| e[0] > o[0]) {
            ends[k] = Some(e);
        }
    }
    let rows: Vec<[f64; 2]> = ends.into_iter().flatten().collect();
    // A slope below 45° crosses more columns than rows of the band, a steeper face more
    // rows: fit the profile that samples it more densely.
    let (f, used, dropped, method) = if cols.len() >= 4 && cols.len() >= rows.len() {
        let (f, u, d) = robust_fit(&cols, m.outlier_sigmas, false);
        (f, u, d, "columns")
    } else if rows.len() >= 4 {
        let (f, u, d) = robust_fit(&rows, m.outlier_sigmas, true);
        (f, u, d, "rows")
    } else {
        return Err(CalibrateError::Unmeasurable {
            reason: format!(
                "only {} surface columns and {} rows between {:.3} and {:.3} m (fractions {} to {} of the heap's height {:.3} m); a heap needs at least 4: widen the band or the container, or narrow measure.bin_diameters",
                cols.len(), rows.len(), band[0], band[1], m.lo_fraction, m.hi_fraction, height
            ),
        });
    };
    let angle = (-f.b).atan();
    Ok(AngleFit {
        angle_deg: angle.to_degrees(),
        uncertainty_deg: (f.se_b / (1.0 + f.b * f.b)).to_degrees(),
        slope: f.b,
        intercept_m: f.a,
        method,
        heap_height_m: height,
        band_m: band,
        used,
        dropped,
        profile,
        strays,
    })
}

/// Least squares with one round of outlier rejection, on points (x, z). With
/// `transposed`, x is fitted as a function of z (a steep face) and the line is returned
/// as z = a + b x.
fn robust_fit(pts: &[[f64; 2]], k: f64, transposed: bool) -> (Line, Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let uv: Vec<[f64; 2]> = if transposed {
        pts.iter().map(|p| [p[1], p[0]]).collect()
    } else {
        pts.to_vec()
    };
    let first = fit(&uv);
    let resid = |p: &[f64; 2], l: &Line| (p[1] - l.a - l.b * p[0]).abs();
    let mut res: Vec<f64> = uv.iter().map(|p| resid(p, &first)).collect();
    res.sort_by(f64::total_cmp);
    let sigma = 1.4826 * res[res.len() / 2];
    let (mut used, mut dropped) = (Vec::new(), Vec::new());
    for (p, q) in uv.iter().zip(pts) {
        if sigma > 0.0 && resid(p, &first) > k * sigma {
            dropped.push(*q);
        } else {
            used.push(*q);
        }
    }
    let line = if used.len() >= 4 && !dropped.is_empty() {
        let uv: Vec<[f64; 2]> = if transposed {
            used.iter().map(|p| [p[1], p[0]]).collect()
        } else {
            used.clone()
        };
        fit(&uv)
    } else {
        used.append(&mut dropped);
        first
    };
    if transposed {
        // x = a' + b' z  ->  z = -a'/b' + x/b'. With se_b = se_b' / b'², the angle's
        // error se_b / (1 + b²) equals d atan(-1/b') = se_b' / (1 + b'²).
        let b = if line.b != 0.0 {
            1.0 / line.b
        } else {
            f64::NEG_INFINITY
        };
        let se = line.se_b / (line.b * line.b).max(1e-300);
        (
            Line {
                a: -line.a * b,
                b,
                se_b: se,
            },
            used,
            dropped,
        )
    } else {
        (line, used, dropped)
    }
}

struct Line {
    a: f64,
    b: f64,
    se_b: f64,
}

/// Ordinary least squares z = a + b x with the standard error of b.
fn fit(p: &[[f64; 2]]) -> Line {
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q[0]).sum::<f64>() / n;
    let mz = p.iter().map(|q| q[1]).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|q| (q[0] - mx).powi(2)).sum();
    let sxz: f64 = p.iter().map(|q| (q[0] - mx) * (q[1] - mz)).sum();
    let b = if sxx > 0.0 { sxz / sxx } else { 0.0 };
    let a = mz - b * mx;
    let ssr: f64 = p.iter().map(|q| (q[1] - a - b * q[0]).powi(2)).sum();
    let se_b = if p.len() > 2 && sxx > 0.0 {
        (ssr / (n - 2.0) / sxx).sqrt()
    } else {
        f64::INFINITY
    };
    Line { a, b, se_b }
}

/// A heap resting on a plane at a known angle: hexagonal rows of touching spheres of
/// radius `r` parallel to the plane z = tan(`angle_deg`) × (`base_m` − x) (the top
/// row's spheres touch it from below, the rows stacked into the heap), every site with
/// x ≥ r and z ≥ r kept, at y = `y`. [`measure`] must return `angle_deg`.
pub fn inclined_heap(angle_deg: f64, base_m: f64, r: f64, y: f64) -> Vec<DVec3> {
    let th = angle_deg.to_radians();
    let u = DVec3::new(th.cos(), 0.0, -th.sin()); // down the slope
    let n = DVec3::new(th.sin(), 0.0, th.cos()); // out of it
                                                 // The top row's first sphere touches the back wall and the plane.
    let top = th.tan() * base_m;
    let first = DVec3::new(r, y, top - th.tan() * r - r / th.cos());
    let row = 2.0 * r * 3f64.sqrt() / 2.0;
    let mut out = Vec::new();
    for k in 0..10_000 {
        let start = first - n * (k as f64 * row) + u * (if k % 2 == 1 { r } else { 0.0 });
        let mut any = false;
        // walk the row both ways from its start, keeping the sites inside the container
        for j in -20_000i64..20_000 {
            let p = start + u * (2.0 * r * j as f64);
            if p.x >= r - 1e-12 && p.z >= r - 1e-12 {
                out.push(p);
                any = true;
            }
        }
        if !any {
            break;
        }
    }
    out
}

/// A heap with a known surface slope, built as a staircase: spheres of radius `r` on a hexagonal lattice in
/// the (x, z) plane (rows touching, at y = `y`), every site whose sphere lies wholly
/// under the plane z = tan(`angle_deg`) × (`base_m` − x) kept. Its free surface is a
/// staircase of spheres that follows that plane; [`measure`] must return `angle_deg`.
pub fn geometric_heap(angle_deg: f64, base_m: f64, r: f64, y: f64) -> Vec<DVec3> {
    let t = angle_deg.to_radians().tan();
    let (s, row) = (2.0 * r, 2.0 * r * 3f64.sqrt() / 2.0);
    let mut out = Vec::new();
    let mut k = 0;
    loop {
        let z = r + k as f64 * row;
        let shift = if k % 2 == 1 { r } else { 0.0 };
        let mut any = false;
        let mut j = 0;
        loop {
            let x = r + shift + j as f64 * s;
            // the sphere is under the plane when its centre is r / cos below it
            if z + r * (1.0 + t * t).sqrt() > t * (base_m - x) {
                break;
            }
            out.push(DVec3::new(x, y, z));
            any = true;
            j += 1;
        }
        if !any {
            break;
        }
        k += 1;
    }
    out
}

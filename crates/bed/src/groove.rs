//! The groove a board leaves: particle displacements since release, the snow surface's
//! height along a path, and a VTK file of the displacement field.

use std::fmt::Write as _;
use std::path::Path;

use glam::DVec3;

/// Height (m) of the snow surface at the horizontal point (x, y): the top of the highest
/// sphere cap above it, or `floor` where no particle covers the point.
pub fn surface_height(positions: &[DVec3], radius: &[f64], x: f64, y: f64, floor: f64) -> f64 {
    let mut h = floor;
    for (p, &r) in positions.iter().zip(radius) {
        let d2 = (p.x - x).powi(2) + (p.y - y).powi(2);
        if d2 < r * r {
            h = h.max(p.z + (r * r - d2).sqrt());
        }
    }
    h
}

/// Depth of the groove along a path: for each path point, how much lower the surface is
/// now than at release (m; positive where particles were pushed away). Points outside the
/// bed are skipped.
pub fn depth_along(
    released: &[DVec3],
    now: &[DVec3],
    radius: &[f64],
    path: &[(f64, f64)],
    floor: f64,
) -> Vec<f64> {
    // Only the particles near the path matter: gather them once.
    let reach = radius.iter().copied().fold(0.0, f64::max) * 2.0;
    let near = |set: &[DVec3]| -> Vec<usize> {
        (0..set.len())
            .filter(|&i| {
                path.iter()
                    .any(|&(x, y)| (set[i].x - x).abs() < reach && (set[i].y - y).abs() < reach)
            })
            .collect()
    };
    let pick = |idx: &[usize], set: &[DVec3]| -> (Vec<DVec3>, Vec<f64>) {
        (
            idx.iter().map(|&i| set[i]).collect(),
            idx.iter().map(|&i| radius[i]).collect(),
        )
    };
    let (p0, r0) = pick(&near(released), released);
    let (p1, r1) = pick(&near(now), now);
    path.iter()
        .map(|&(x, y)| {
            surface_height(&p0, &r0, x, y, floor) - surface_height(&p1, &r1, x, y, floor)
        })
        .collect()
}

/// Writes the particles with their displacement since release as VTK polydata
/// (vectors `displacement`, scalars `displacement_m`).
pub fn write_displacement_vtk(
    path: &Path,
    released: &[DVec3],
    now: &[DVec3],
    radius: &[f64],
) -> std::io::Result<()> {
    let n = now.len().min(released.len());
    let mut s = String::with_capacity(n * 120 + 256);
    s.push_str("# vtk DataFile Version 3.0\ncarve bed displacement since release\nASCII\nDATASET POLYDATA\n");
    let _ = writeln!(s, "POINTS {n} double");
    for x in &now[..n] {
        let _ = writeln!(s, "{:e} {:e} {:e}", x.x, x.y, x.z);
    }
    let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
    for i in 0..n {
        let _ = writeln!(s, "1 {i}");
    }
    let _ = writeln!(s, "POINT_DATA {n}");
    s.push_str("SCALARS radius double 1\nLOOKUP_TABLE default\n");
    for r in &radius[..n] {
        let _ = writeln!(s, "{r:e}");
    }
    s.push_str("SCALARS displacement_m double 1\nLOOKUP_TABLE default\n");
    for i in 0..n {
        let _ = writeln!(s, "{:e}", (now[i] - released[i]).length());
    }
    s.push_str("VECTORS displacement double\n");
    for i in 0..n {
        let d = now[i] - released[i];
        let _ = writeln!(s, "{:e} {:e} {:e}", d.x, d.y, d.z);
    }
    std::fs::write(path, s)
}

/// Largest displacement per cell of a regular grid over [x0, x1] × [y0, y1] (m), row
/// by row from y0: the data of the top-view heat map.
pub fn displacement_grid(
    released: &[DVec3],
    now: &[DVec3],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    cell: f64,
) -> (usize, usize, Vec<f64>) {
    let nx = (((x1 - x0) / cell).ceil() as usize).max(1);
    let ny = (((y1 - y0) / cell).ceil() as usize).max(1);
    let mut g = vec![0.0; nx * ny];
    for (a, b) in released.iter().zip(now) {
        let (cx, cy) = ((a.x - x0) / cell, (a.y - y0) / cell);
        if cx < 0.0 || cy < 0.0 || cx >= nx as f64 || cy >= ny as f64 {
            continue;
        }
        let k = cy as usize * nx + cx as usize;
        g[k] = f64::max(g[k], (*b - *a).length());
    }
    (nx, ny, g)
}

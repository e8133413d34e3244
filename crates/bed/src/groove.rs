//! The groove a board leaves: particle displacements since release, the snow surface's
//! height along a path, and a VTK file of the displacement field.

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
    // The path's bounds reject most of the bed before the point-by-point test.
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for &(x, y) in path {
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    let near = |set: &[DVec3]| -> Vec<usize> {
        (0..set.len())
            .filter(|&i| {
                let p = set[i];
                p.x > lo.0 - reach
                    && p.x < hi.0 + reach
                    && p.y > lo.1 - reach
                    && p.y < hi.1 + reach
                    && path
                        .iter()
                        .any(|&(x, y)| (p.x - x).abs() < reach && (p.y - y).abs() < reach)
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
/// (vectors `displacement`, scalars `displacement_m` and `radius`).
pub fn write_displacement_vtk(
    path: &Path,
    released: &[DVec3],
    now: &[DVec3],
    radius: &[f64],
) -> std::io::Result<()> {
    let n = now.len().min(released.len());
    let d: Vec<DVec3> = (0..n).map(|i| now[i] - released[i]).collect();
    let mag: Vec<f64> = d.iter().map(|v| v.length()).collect();
    carve_dem::vtk::write_points(
        path,
        "carve bed displacement since release",
        &now[..n],
        &[("radius", radius), ("displacement_m", &mag)],
        &[("displacement", &d)],
    )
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

/// What the groove measurements found, written as `groove.json`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GrooveSummary {
    /// Particles displaced by more than 1 mm since the board's release.
    pub moved_particles: usize,
    /// Largest displacement of any particle, m.
    pub max_displacement_m: f64,
    /// Mean groove depth along lines parallel to the board centre's path, by lateral
    /// offset (m, left of the direction of travel positive): (offset, mean depth), m.
    pub depth_by_offset_m: Vec<(f64, f64)>,
    /// The deepest of those means, m.
    pub groove_depth_m: f64,
}

/// Drop of the snow surface (m, positive where it is lower now than at release) at the
/// centre of each cell of a regular grid over [x0, x1] × [y0, y1], row by row from y0:
/// the groove's depth in top view. Particles are binned by cell first, so each cell
/// looks only at its neighbourhood.
pub fn depth_grid(
    released: &[DVec3],
    now: &[DVec3],
    radius: &[f64],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    cell: f64,
    floor: f64,
) -> (usize, usize, Vec<f64>) {
    let nx = (((x1 - x0) / cell).ceil() as usize).max(1);
    let ny = (((y1 - y0) / cell).ceil() as usize).max(1);
    let r_max = radius.iter().copied().fold(0.0, f64::max);
    let reach = (r_max / cell).ceil() as isize;
    let surface = |set: &[DVec3]| -> Vec<f64> {
        let mut bins: Vec<Vec<usize>> = vec![Vec::new(); nx * ny];
        for (i, p) in set.iter().enumerate() {
            let (cx, cy) = ((p.x - x0) / cell, (p.y - y0) / cell);
            if cx >= 0.0 && cy >= 0.0 && cx < nx as f64 && cy < ny as f64 {
                bins[cy as usize * nx + cx as usize].push(i);
            }
        }
        let mut h = vec![floor; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                let (x, y) = (x0 + (i as f64 + 0.5) * cell, y0 + (j as f64 + 0.5) * cell);
                let mut top = floor;
                for dj in -reach..=reach {
                    for di in -reach..=reach {
                        let (bi, bj) = (i as isize + di, j as isize + dj);
                        if bi < 0 || bj < 0 || bi >= nx as isize || bj >= ny as isize {
                            continue;
                        }
                        for &k in &bins[bj as usize * nx + bi as usize] {
                            let (p, r) = (set[k], radius[k]);
                            let d2 = (p.x - x).powi(2) + (p.y - y).powi(2);
                            if d2 < r * r {
                                top = top.max(p.z + (r * r - d2).sqrt());
                            }
                        }
                    }
                }
                h[j * nx + i] = top;
            }
        }
        h
    };
    let (before, after) = (surface(released), surface(now));
    let depth = before.iter().zip(&after).map(|(b, a)| b - a).collect();
    (nx, ny, depth)
}

/// The `q` quantile (0..1) of the nonzero values, 0 when there are none.
fn percentile(values: impl Iterator<Item = f64>, q: f64) -> f64 {
    let mut v: Vec<f64> = values.filter(|x| *x > 0.0 && x.is_finite()).collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Lines parallel to `path` at lateral `offset` (m), left of the direction of travel.
pub fn offset_path(path: &[(f64, f64)], offset: f64) -> Vec<(f64, f64)> {
    (0..path.len())
        .map(|k| {
            let (a, b) = (path[k.saturating_sub(1)], path[(k + 1).min(path.len() - 1)]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len = (dx * dx + dy * dy).sqrt();
            if len < 1e-12 {
                path[k]
            } else {
                (path[k].0 - dy / len * offset, path[k].1 + dx / len * offset)
            }
        })
        .collect()
}

/// Measures the groove of a finished run.
pub fn summarize(
    released: &[DVec3],
    now: &[DVec3],
    radius: &[f64],
    path: &[(f64, f64)],
    floor: f64,
) -> GrooveSummary {
    let moved = released
        .iter()
        .zip(now)
        .filter(|(a, b)| (**b - **a).length() > 1e-3)
        .count();
    let max_d = released
        .iter()
        .zip(now)
        .map(|(a, b)| (*b - *a).length())
        .fold(0.0, f64::max);
    // Resample the path every 5 mm so the depth is an average along its length.
    let mut fine = Vec::new();
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let n = (len / 5e-3).ceil().max(1.0) as usize;
        for k in 0..n {
            let t = k as f64 / n as f64;
            fine.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
        }
    }
    let mut by_offset = Vec::new();
    if fine.len() >= 2 {
        for k in -8..=8 {
            let off = k as f64 * 0.01;
            let d = depth_along(released, now, radius, &offset_path(&fine, off), floor);
            let mean = d.iter().sum::<f64>() / d.len() as f64;
            by_offset.push((off, mean));
        }
    }
    let groove = by_offset.iter().map(|p| p.1).fold(0.0, f64::max);
    GrooveSummary {
        moved_particles: moved,
        max_displacement_m: max_d,
        depth_by_offset_m: by_offset,
        groove_depth_m: groove,
    }
}

/// Writes `groove.vtk`, `groove.json` and the top-view heat map `groove.png` of a
/// finished DEM run into `dir`.
pub fn write_outputs(
    snow: &crate::DemSnow,
    dir: &Path,
    path: &[(f64, f64)],
) -> Result<Vec<std::path::PathBuf>, Box<dyn std::error::Error>> {
    let w = snow.world();
    let p = w.particles();
    let released = snow.released_positions();
    let mut files = Vec::new();
    let vtk = dir.join("groove.vtk");
    write_displacement_vtk(&vtk, released, &p.position, &p.radius)?;
    files.push(vtk);
    // The board's contact mesh at its final pose, to open beside groove.vtk.
    if let Some(board) = w.bodies().first() {
        let mesh = dir.join("board.vtk");
        carve_dem::vtk::write_body(&mesh, board)?;
        files.push(mesh);
    }
    let floor = w.walls().first().map_or(-0.014, |b| b.point.z);
    let summary = summarize(released, &p.position, &p.radius, path, floor);
    let json = dir.join("groove.json");
    let mut value = serde_json::to_value(&summary)?;
    value["placement_sink_m"] = snow.placement_sink_m().into();
    value["placement_note"] = snow.placement_note().into();
    carve_io::write_atomic(&json, serde_json::to_string_pretty(&value)? + "\n")?;
    files.push(json);
    if path.len() >= 2 {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(x, y) in path {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let m = 0.3;
        let (x0, x1, y0, y1) = (x0 - m, x1 + m, y0 - m, y1 + m);
        let cell = 0.01;
        let (nx, ny, g) = displacement_grid(released, &p.position, (x0, x1), (y0, y1), cell);
        let mm: Vec<f64> = g.iter().map(|v| v * 1e3).collect();
        let (_, _, depth) = depth_grid(
            released,
            &p.position,
            &p.radius,
            (x0, x1),
            (y0, y1),
            cell,
            floor,
        );
        let depth_mm: Vec<f64> = depth.iter().map(|v| v * 1e3).collect();
        // Colour ranges from the 99th percentile: a few particles flung far (or still in
        // the air) would otherwise wash the groove out.
        let span = percentile(depth_mm.iter().map(|d| d.abs()), 0.99).max(0.1);
        let top_mm = percentile(mm.iter().copied(), 0.99).max(0.1);
        let xr = (x0, x0 + nx as f64 * cell);
        let yr = (y0, y0 + ny as f64 * cell);
        let white = carve_plot::Rgb(255, 255, 255);
        let png = dir.join("groove.png");
        carve_plot::Figure::grid(
            vec![
                carve_plot::HeatMap::new(
                    "Groove depth: drop of the snow surface since release (top view)",
                    xr,
                    yr,
                    nx,
                    ny,
                    depth_mm,
                )
                .labels("x down the fall line (m)", "y across the slope (m)")
                .value_label("surface drop at the 10 mm cell's centre (mm; < 0: heaped)")
                .value_range(-span, span)
                .polyline("board centre", path.to_vec(), white)
                .into(),
                carve_plot::HeatMap::new(
                    "Particle displacement since release (top view)",
                    xr,
                    yr,
                    nx,
                    ny,
                    mm,
                )
                .labels("x down the fall line (m)", "y across the slope (m)")
                .value_label("largest displacement in 10 mm cell (mm)")
                .value_range(0.0, top_mm)
                .polyline("board centre", path.to_vec(), white)
                .into(),
            ],
            1,
        )
        .save_png(&png)?;
        files.push(png);
    }
    Ok(files)
}

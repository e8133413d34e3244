//! The calibration's outputs: the snow material file, `report.json`, `report.md`, a PNG
//! of angle against the free parameters and a side view of the final heap.

use std::path::{Path, PathBuf};

use carve_plot::{Chart, ErrorPoint, Figure, Layer, Marker, Rgb};
use serde_json::json;

use crate::config::{tangential_name, Calibration};
use crate::error::CalibrateError;
use crate::search::CalibrationResult;
use crate::sim::HeapRun;

/// Paths written by [`write_outputs`].
#[derive(Clone, Debug)]
pub struct Written {
    /// The snow material file.
    pub material: PathBuf,
    /// `report.json`, `report.md`, `angle.png`, `heap.png` in the report folder.
    pub report: Vec<PathBuf>,
}

fn write(path: &Path, text: &str) -> Result<(), CalibrateError> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| CalibrateError::Io {
            path: dir.to_path_buf(),
            action: "cannot create folder",
            source,
        })?;
    }
    // Atomic: a failed write (disk full, permission) leaves no partial file.
    carve_io::write_atomic(path, text).map_err(|e| CalibrateError::Io {
        path: e.path,
        action: match e.step {
            carve_io::Step::Create => "cannot create a temporary file next to",
            carve_io::Step::Rename => "cannot rename the finished temporary file onto",
            _ => "cannot write",
        },
        source: e.source,
    })
}

fn plot_err(path: &Path, e: carve_plot::PlotError) -> CalibrateError {
    CalibrateError::Io {
        path: path.to_path_buf(),
        action: "cannot draw",
        source: std::io::Error::other(e.to_string()),
    }
}

/// Writes the material to `material_path` and the report into `report_dir`.
/// `config_name` names the calibration file in the report; `wall_s` is the run's
/// wall-clock time (s).
pub fn write_outputs(
    cal: &Calibration,
    config_name: &str,
    res: &CalibrationResult,
    material_path: &Path,
    report_dir: &Path,
    wall_s: f64,
) -> Result<Written, CalibrateError> {
    let best = &res.evaluations[res.best];
    let m = &res.material;
    let header = vec![
        "Snow material calibrated by `cargo xtask calibrate` (docs/calibration.md).".to_string(),
        format!(
            "Target angle of repose {:.2} deg; reached {:.2} +- {:.2} deg (mean +- sd over {} seeds),",
            res.target_deg,
            best.mean_deg,
            best.std_deg,
            best.seed_angles_deg.len()
        ),
        format!(
            "with {config_name}, tangential law {}; {} ({}).",
            tangential_name(m),
            if res.converged { "converged" } else { "NOT converged" },
            res.stop_reason
        ),
        "Fields: crates/bed/src/material.rs (SnowMaterial), SI units.".to_string(),
    ];
    write(material_path, &m.to_ron(&header))?;

    let json = json!({
        "config": config_name,
        "target_deg": res.target_deg,
        "converged": res.converged,
        "stop_reason": res.stop_reason,
        "tangential_law": tangential_name(m),
        "free": cal.free,
        "start": cal.start,
        "calibrated": m,
        "final": {
            "evaluation": res.best,
            "mean_deg": best.mean_deg,
            "std_deg": best.std_deg,
            "seed_angles_deg": best.seed_angles_deg,
            "fit_uncertainty_deg": best.fit_uncertainty_deg,
            "runs": res.best_spread.as_ref().map(|s| &s.runs),
        },
        "evaluations": res.evaluations,
        "test": cal.test,
        "wall_s": wall_s,
    });
    let json_path = report_dir.join("report.json");
    write(
        &json_path,
        &serde_json::to_string_pretty(&json).unwrap_or_default(),
    )?;

    let mut md = String::new();
    md.push_str("# Calibration report\n\n");
    md.push_str(&format!(
        "Config `{config_name}`, target angle of repose **{:.2}°**, tangential law {}.\n\n",
        res.target_deg,
        tangential_name(m)
    ));
    md.push_str(&format!(
        "Result: **{:.2}° ± {:.2}°** (mean ± sample sd over seeds {:?}; per seed {}), {} after {} evaluations ({}); wall time {:.0} s.\n\n",
        best.mean_deg,
        best.std_deg,
        cal.test.seeds,
        best.seed_angles_deg
            .iter()
            .zip(&best.fit_uncertainty_deg)
            .map(|(a, u)| format!("{a:.2}° ± {u:.2}° fit"))
            .collect::<Vec<_>>()
            .join(", "),
        if res.converged { "converged" } else { "not converged" },
        res.evaluations.len(),
        res.stop_reason,
        wall_s
    ));
    md.push_str(&format!(
        "Calibrated material (`{}`): μ_t = {:.4}, k_n = {} N/m, k_s = {} N/m, η_n = {:.4} N·s/m, η_s = {:.4} N·s/m, μ_r = {}.\n\n",
        material_path.display(),
        m.mu_static,
        m.k_n,
        m.k_s,
        m.eta_n,
        m.eta_s,
        m.mu_roll
    ));
    md.push_str("| # | varied | ");
    for f in &cal.free {
        md.push_str(&format!("{} {} | ", f.param.name(), f.param.unit()));
    }
    md.push_str("mean angle (°) | seed sd (°) | seed angles (°) | wall (s) |\n|---|---|");
    for _ in &cal.free {
        md.push_str("---|");
    }
    md.push_str("---|---|---|---|\n");
    for e in &res.evaluations {
        md.push_str(&format!(
            "| {}{} | {} | ",
            e.index,
            if e.index == res.best { " (best)" } else { "" },
            e.varied
        ));
        for v in &e.values {
            md.push_str(&format!("{v:.4} | "));
        }
        md.push_str(&format!(
            "{:.2} | {:.2} | {} | {:.1} |\n",
            e.mean_deg,
            e.std_deg,
            e.seed_angles_deg
                .iter()
                .map(|a| format!("{a:.2}"))
                .collect::<Vec<_>>()
                .join(", "),
            e.wall_s
        ));
    }
    md.push_str("\n![angle against the free parameters](angle.png)\n\n![side view of the final heap](heap.png)\n");
    let md_path = report_dir.join("report.md");
    write(&md_path, &md)?;

    // Angle against each free parameter that was varied.
    let mut panels = Vec::new();
    for (k, f) in cal.free.iter().enumerate() {
        let evs: Vec<_> = res
            .evaluations
            .iter()
            .filter(|e| e.varied == f.param.name())
            .collect();
        if evs.is_empty() {
            continue;
        }
        let unit = if f.param.unit().is_empty() {
            String::new()
        } else {
            format!(" ({})", f.param.unit())
        };
        let pts: Vec<ErrorPoint> = evs
            .iter()
            .map(|e| ErrorPoint {
                x: e.values[k],
                y: e.mean_deg,
                lo: e.mean_deg - e.std_deg,
                hi: e.mean_deg + e.std_deg,
            })
            .collect();
        let seeds: Vec<(f64, f64)> = evs
            .iter()
            .flat_map(|e| e.seed_angles_deg.iter().map(|&a| (e.values[k], a)))
            .collect();
        let chart = Chart::new(format!("angle of repose against {}", f.param.name()))
            .x_label(format!("{}{unit}", f.param.name()))
            .y_label("angle of repose (deg)")
            .scatter("each seed", seeds, Rgb::GREY, Marker::Cross)
            .error_bars("mean ± sd over seeds", pts, Rgb::BLUE)
            .dashed(
                "target",
                vec![(f.lo, res.target_deg), (f.hi, res.target_deg)],
                Rgb::RED,
            );
        panels.push(chart.into());
    }
    let angle_path = report_dir.join("angle.png");
    let n = panels.len().max(1);
    Figure::grid(panels, n)
        .panel_size(640, 420)
        .save(&angle_path)
        .map_err(|e| plot_err(&angle_path, e))?;

    // Side view of the final heap of the first seed, with the fitted line and band.
    let heap_path = report_dir.join("heap.png");
    if let Some(run) = res.best_spread.as_ref().and_then(|s| s.runs.first()) {
        draw_heap(run, &heap_path)?;
    }
    Ok(Written {
        material: material_path.to_path_buf(),
        report: vec![md_path, json_path, angle_path, heap_path],
    })
}

/// Draws the side view (x, z) of a final heap to a PNG or SVG (by `path`'s extension):
/// the particles as discs, the surface points the fit used and the fitted line across
/// the band; equal scales on both axes.
pub fn draw_heap(run: &HeapRun, path: &Path) -> Result<(), CalibrateError> {
    let r_max = run.radii.iter().copied().fold(0.0, f64::max);
    let x_max = run.positions.iter().map(|p| p.x).fold(0.0, f64::max) + 3.0 * r_max;
    let z_max = run.fit.heap_height_m.max(1e-3) * 1.15;
    let mut chart = Chart::new(format!(
        "final heap, seed {}: {:.2}° ± {:.2}° (fit)",
        run.seed, run.fit.angle_deg, run.fit.uncertainty_deg
    ))
    .x_label("x from the back wall (m)")
    .y_label("z (m)")
    .x_range(0.0, x_max)
    .y_range(0.0, z_max);
    for (p, &r) in run.positions.iter().zip(&run.radii) {
        let poly: Vec<(f64, f64)> = (0..16)
            .map(|i| {
                let a = i as f64 / 16.0 * std::f64::consts::TAU;
                (p.x + r * a.cos(), p.z + r * a.sin())
            })
            .collect();
        chart = chart.layer(Layer::Polygon {
            name: String::new(),
            points: poly,
            color: Rgb::BLUE,
            opacity: 0.6,
        });
    }
    let f = &run.fit;
    let line: Vec<(f64, f64)> = [f.band_m[0], f.band_m[1]]
        .iter()
        .map(|&z| ((z - f.intercept_m) / f.slope, z))
        .collect();
    chart = chart
        .scatter(
            "surface points fitted",
            f.used.iter().map(|p| (p[0], p[1])).collect(),
            Rgb::ORANGE,
            Marker::Circle,
        )
        .scatter(
            "dropped as outliers",
            f.dropped.iter().map(|p| (p[0], p[1])).collect(),
            Rgb::RED,
            Marker::Cross,
        )
        .line("fitted surface", line, Rgb::RED);
    // Roughly equal scales: the plotting area is the panel less about 90 px across and
    // 110 px down for the labels and the title.
    let w = 1000u32;
    let h = (((w - 90) as f64 * z_max / x_max) as u32 + 110).clamp(240, 1400);
    Figure::single(chart)
        .panel_size(w, h)
        .save(path)
        .map_err(|e| plot_err(path, e))
}

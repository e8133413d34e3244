//! Gathering a sweep directory's points into `results.csv` and plots.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use carve_plot::{Chart, Figure, LegendPos, Marker, Panel, Rgb};

use crate::error::SweepError;
use crate::resolve::Plan;
use crate::run::{point_dir, read_plan, write_atomic, PointStatus, SUMMARY_FILE};
use crate::spec::Value;

/// The `summary.json` keys copied into `results.csv`, in column order
/// (`docs/outputs.md`): position (m), speed (m/s) and posture (degrees) at 0.8 s, the
/// run's largest edge and attack angles (degrees), where and why it ended, its steps,
/// the board's mass (kg) and settled sinkage (m). The wall time is left out, so that
/// the same points give the same file wherever they ran.
pub const METRICS: &[&str] = &[
    "x_at_0_8_m",
    "y_at_0_8_m",
    "speed_at_0_8_m_s",
    "heading_at_0_8_deg",
    "edge_at_0_8_deg",
    "attack_at_0_8_deg",
    "max_abs_edge_deg",
    "max_abs_attack_deg",
    "t_end_s",
    "end_reason",
    "steps",
    "mass_kg",
    "start_sinkage_m",
];

/// The metrics drawn against each axis, with their axis labels.
pub const PLOTTED_METRICS: &[(&str, &str)] = &[
    ("x_at_0_8_m", "x at 0.8 s (m)"),
    ("y_at_0_8_m", "y at 0.8 s (m)"),
    ("speed_at_0_8_m_s", "speed at 0.8 s (m/s)"),
    ("heading_at_0_8_deg", "heading at 0.8 s (deg)"),
    ("edge_at_0_8_deg", "edge at 0.8 s (deg)"),
    ("attack_at_0_8_deg", "attack at 0.8 s (deg)"),
    ("max_abs_edge_deg", "max |edge| (deg)"),
    ("max_abs_attack_deg", "max |attack| (deg)"),
];

/// What [`gather`] found and wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Gathered {
    /// Points with a summary.
    pub finished: usize,
    /// Failed points: index, id, error.
    pub failed: Vec<(usize, String, String)>,
    /// Points with neither summary nor error: index, id.
    pub pending: Vec<(usize, String)>,
    /// `results.csv`.
    pub csv: PathBuf,
    /// The figures written.
    pub plots: Vec<PathBuf>,
}

/// Quotes a CSV field where it needs it.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn json_cell(v: Option<&serde_json::Value>) -> String {
    match v {
        None | Some(serde_json::Value::Null) => String::new(),
        Some(serde_json::Value::String(s)) => csv_field(s),
        Some(other) => csv_field(&other.to_string()),
    }
}

/// Reads the summaries of every point of the plan in sweep directory `out` and writes
/// `results.csv` (one row per point, by index: `index`, `id`, one column per axis named
/// by its field, `status` (`ok`, `failed`, `pending`), then [`METRICS`]) and, for each
/// axis, `plots/<axis>.png` and `.svg` with each of [`PLOTTED_METRICS`] against it.
pub fn gather(out: &Path) -> Result<Gathered, SweepError> {
    let plan = read_plan(out)?;
    let mut rows = String::new();
    let mut header: Vec<String> = vec!["index".into(), "id".into()];
    header.extend(plan.axes.iter().map(|a| csv_field(&a.field)));
    header.push("status".into());
    header.extend(METRICS.iter().map(|m| m.to_string()));
    rows.push_str(&header.join(","));
    rows.push('\n');
    let mut finished = 0;
    let mut failed = Vec::new();
    let mut pending = Vec::new();
    let mut summaries: Vec<Option<serde_json::Value>> = Vec::new();
    for p in &plan.points {
        let status = PointStatus::of(out, &p.id);
        let summary = match &status {
            PointStatus::Finished => {
                let path = point_dir(out, &p.id).join(SUMMARY_FILE);
                let text = std::fs::read_to_string(&path).map_err(|source| SweepError::Io {
                    path: path.clone(),
                    source,
                })?;
                let v: serde_json::Value =
                    serde_json::from_str(&text).map_err(|e| SweepError::Manifest {
                        path,
                        message: e.to_string(),
                    })?;
                finished += 1;
                Some(v)
            }
            PointStatus::Failed(e) => {
                failed.push((p.index, p.id.clone(), e.clone()));
                None
            }
            PointStatus::Pending => {
                pending.push((p.index, p.id.clone()));
                None
            }
        };
        let mut cells: Vec<String> = vec![p.index.to_string(), p.id.clone()];
        cells.extend(p.values.iter().map(|v| csv_field(&v.to_string())));
        cells.push(
            match status {
                PointStatus::Finished => "ok",
                PointStatus::Failed(_) => "failed",
                PointStatus::Pending => "pending",
            }
            .into(),
        );
        cells.extend(
            METRICS
                .iter()
                .map(|m| json_cell(summary.as_ref().and_then(|s| s.get(*m)))),
        );
        rows.push_str(&cells.join(","));
        rows.push('\n');
        summaries.push(summary);
    }
    let csv = out.join("results.csv");
    write_atomic(&csv, rows.as_bytes())?;
    let plots = plot(&plan, &summaries, &out.join("plots"))?;
    Ok(Gathered {
        finished,
        failed,
        pending,
        csv,
        plots,
    })
}

/// A file-name-safe form of a field path.
fn slug(field: &str) -> String {
    field
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// One figure per axis, a panel per plotted metric; points that differ only in that
/// axis are joined by a line (one series per combination of the other axes).
fn plot(
    plan: &Plan,
    summaries: &[Option<serde_json::Value>],
    dir: &Path,
) -> Result<Vec<PathBuf>, SweepError> {
    std::fs::create_dir_all(dir).map_err(|source| SweepError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    for (k, axis) in plan.axes.iter().enumerate() {
        // Numeric axes are drawn at their values, others at their position in the axis.
        let numeric = axis.values.iter().all(|v| v.as_f64().is_some());
        let x_of = |v: &Value| -> f64 {
            if numeric {
                v.as_f64().unwrap_or(f64::NAN)
            } else {
                axis.values
                    .iter()
                    .position(|a| a == v)
                    .map_or(f64::NAN, |i| i as f64)
            }
        };
        let mut groups: BTreeMap<String, Vec<usize>> = BTreeMap::new();
        for (i, p) in plan.points.iter().enumerate() {
            let key = plan
                .axes
                .iter()
                .zip(&p.values)
                .enumerate()
                .filter(|(j, _)| *j != k)
                .map(|(_, (a, v))| format!("{} = {v}", a.field))
                .collect::<Vec<_>>()
                .join(", ");
            groups.entry(key).or_default().push(i);
        }
        let mut panels = Vec::new();
        for (metric, label) in PLOTTED_METRICS {
            let mut chart = Chart::new(*label)
                .x_label(axis.field.clone())
                .y_label(*label);
            if !numeric {
                chart = chart.x_ticks(
                    axis.values
                        .iter()
                        .enumerate()
                        .map(|(i, v)| (i as f64, v.to_string()))
                        .collect(),
                );
            }
            if groups.len() == 1 || groups.len() > 7 {
                chart = chart.legend(LegendPos::None);
            }
            for (g, (name, members)) in groups.iter().enumerate() {
                let mut pts: Vec<(f64, f64)> = members
                    .iter()
                    .filter_map(|&i| {
                        let y = summaries[i].as_ref()?.get(*metric)?.as_f64()?;
                        Some((x_of(&plan.points[i].values[k]), y))
                    })
                    .collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                let color = Rgb::palette(g);
                chart = chart.line(name.clone(), pts.clone(), color).scatter(
                    String::new(),
                    pts,
                    color,
                    Marker::Circle,
                );
            }
            panels.push(Panel::Chart(chart));
        }
        let figure =
            Figure::grid(panels, 4).title(format!("{}: metrics against {}", plan.name, axis.field));
        for ext in ["png", "svg"] {
            let path = dir.join(format!("{}.{ext}", slug(&axis.field)));
            figure.save(&path)?;
            written.push(path);
        }
    }
    Ok(written)
}

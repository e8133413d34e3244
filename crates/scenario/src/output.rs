//! A run's outputs: `timeseries.csv` and `summary.json` (`docs/outputs.md`).

use std::io::Write;

use serde_json::{json, Value};

use carve_ride::{RunResult, Sample};

use crate::prepare::{Prepared, REPORT_TIME_S};

/// Header of `timeseries.csv`; every column name ends in its unit (`deg` for angles,
/// `n` for newtons, `n_m` for newton metres, `1` for the unitless quaternion). Position
/// and velocity are those of the board centre (board-frame origin), slope frame; the
/// quaternion (w, x, y, z) rotates board-frame vectors into the slope frame; force and
/// moment are the total non-gravity wrench on the board (the snow's, plus the scenario's
/// body effects' force when `effects` is set, `docs/effects.md`), the moment about the
/// centre of mass, slope frame.
/// The attack angle is empty while the centre moves slower than `attack_min_speed_m_s`.
pub const CSV_HEADER: &str = "t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,qw_1,qx_1,qy_1,qz_1,\
edge_deg,attack_deg,heading_deg,pitch_deg,fx_n,fy_n,fz_n,mx_n_m,my_n_m,mz_n_m";

/// One CSV row for `s` (no newline).
pub fn csv_row(s: &Sample) -> String {
    let p = s.state.origin;
    let v = s.centre_velocity;
    let q = s.state.orientation;
    let f = s.wrench.force;
    let m = s.wrench.moment;
    let attack = s
        .posture
        .attack
        .map_or(String::new(), |a| format!("{:.9e}", a.to_degrees()));
    format!(
        "{:.6},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.12},{:.12},{:.12},{:.12},{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
        s.t,
        p.x,
        p.y,
        p.z,
        v.x,
        v.y,
        v.z,
        q.w,
        q.x,
        q.y,
        q.z,
        s.posture.edge.to_degrees(),
        attack,
        s.posture.heading.to_degrees(),
        s.posture.pitch.to_degrees(),
        f.x,
        f.y,
        f.z,
        m.x,
        m.y,
        m.z
    )
}

/// Writes the whole time series as CSV (header, then one row per sample).
pub fn write_timeseries<W: Write>(out: &mut W, result: &RunResult) -> std::io::Result<()> {
    writeln!(out, "{CSV_HEADER}")?;
    for s in &result.samples {
        writeln!(out, "{}", csv_row(s))?;
    }
    Ok(())
}

/// The run's summary (`summary.json`): the keys of `docs/outputs.md`, documented in
/// `docs/outputs.md`. Values at 0.8 s are `null` when the run ended before.
pub fn summary(prepared: &Prepared, result: &RunResult, wall_s: f64) -> Value {
    let at = result.at_report.as_ref();
    let start = &result.start_pose;
    let start_posture = carve_ride::Posture::new(start.orientation, glam::DVec3::ZERO, 1.0);
    let name = if prepared.scenario.name.is_empty() {
        prepared
            .scenario_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    } else {
        prepared.scenario.name.clone()
    };
    let reaction = match &prepared.scenario.snow {
        crate::SnowModel::LinearSpring { reaction, .. } => Some(reaction.as_str()),
        crate::SnowModel::Dem { .. } => None,
    };
    let fx = prepared.config.effects;
    let spring = match &prepared.scenario.snow {
        crate::SnowModel::LinearSpring {
            damping_n_s_per_m3,
            hardness_pa,
            groove_cell_m,
            ..
        } => json!({
            "damping_n_s_per_m3": damping_n_s_per_m3,
            "hardness_pa": hardness_pa,
            "groove_cell_m": groove_cell_m,
        }),
        crate::SnowModel::Dem { .. } => Value::Null,
    };
    let effects = json!({
        "section": serde_json::to_value(&prepared.scenario.effects).unwrap_or(Value::Null),
        "drag_kg_per_m": fx.drag_kg_per_m,
        "speed_friction_s_per_m": fx.speed_friction_s_per_m,
        "cog_shift_m": prepared.scenario.effects.cog_shift_m,
        "spring": spring,
    });
    json!({
        "scenario": name,
        "scenario_file": prepared.scenario_path.display().to_string(),
        "model": prepared.snow.name(),
        "reaction": reaction,
        "board": prepared.board.name,
        "board_file": prepared.board_path.display().to_string(),
        "mass_kg": prepared.body.mass,
        "cog_m": prepared.body.cog.to_array(),
        "effects": effects,
        "t_end_s": result.t_end,
        "end_reason": result.end_reason.as_str(),
        "steps": result.steps,
        "time_step_s": prepared.config.dt,
        "stable_step_limit_s": result.dt_max,
        "report_time_s": REPORT_TIME_S,
        "x_at_0_8_m": at.map(|s| s.state.origin.x),
        "y_at_0_8_m": at.map(|s| s.state.origin.y),
        "speed_at_0_8_m_s": at.map(|s| s.centre_velocity.length()),
        "heading_at_0_8_deg": at.map(|s| s.posture.heading.to_degrees()),
        "edge_at_0_8_deg": at.map(|s| s.posture.edge.to_degrees()),
        "attack_at_0_8_deg": at.and_then(|s| s.posture.attack.map(f64::to_degrees)),
        "max_abs_edge_deg": result.max_abs_edge.to_degrees(),
        "max_abs_attack_deg": result.max_abs_attack.to_degrees(),
        "start_sinkage_m": -start.origin.z,
        "start_edge_deg": start_posture.edge.to_degrees(),
        "start_pitch_deg": start_posture.pitch.to_degrees(),
        "end_position_m": result.samples.last().map(|s| s.state.origin.to_array()),
        "wall_s": wall_s,
    })
}

//! `carve run`: outputs, keys, and refusal of a non-empty output directory.

mod common;

use common::{shipped_copy, temp};

use std::path::PathBuf;
use std::process::Command;

/// A short copy of the R600 scenario (0.9 s, so the 0.8 s values exist).
fn short_scenario(dir: &std::path::Path) -> PathBuf {
    shipped_copy(dir, "r600-spring.ron", "1.2", "0.9", "short.ron")
}

#[test]
fn run_writes_timeseries_and_summary_and_refuses_overwrite() {
    let dir = temp("ok");
    let scenario = short_scenario(&dir);
    let out = dir.join("out");
    let status = Command::new(env!("CARGO_BIN_EXE_carve"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );

    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("t_s,x_m,y_m,z_m,vx_m_s"), "{header}");
    for col in [
        "qw_1",
        "edge_deg",
        "attack_deg",
        "heading_deg",
        "fx_n",
        "mz_n_m",
    ] {
        assert!(header.split(',').any(|c| c == col), "missing {col}");
    }
    assert_eq!(lines.count(), 901, "rows at 1 ms over 0.9 s");

    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "model",
        "board",
        "t_end_s",
        "end_reason",
        "x_at_0_8_m",
        "y_at_0_8_m",
        "speed_at_0_8_m_s",
        "max_abs_edge_deg",
        "max_abs_attack_deg",
        "wall_s",
    ] {
        assert!(summary.get(key).is_some(), "missing key {key}");
    }
    assert_eq!(summary["model"], "linear-spring");
    assert_eq!(summary["board"], "R600");
    assert_eq!(summary["end_reason"], "duration_reached");
    assert!(summary["y_at_0_8_m"].as_f64().unwrap() > 0.0);

    // An existing non-empty output directory is not overwritten without --force.
    let again = Command::new(env!("CARGO_BIN_EXE_carve"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("not empty"));
    let forced = Command::new(env!("CARGO_BIN_EXE_carve"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--force",
        ])
        .output()
        .unwrap();
    assert!(forced.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_reports_bad_scenario_with_file_and_line() {
    let dir = temp("bad");
    let scenario = short_scenario(&dir);
    let text = std::fs::read_to_string(&scenario)
        .unwrap()
        .replace("angle_deg: 23.0", "angle_deg: 95.0");
    std::fs::write(&scenario, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_carve"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            dir.join("o").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("short.ron:") && err.contains("slope.angle_deg"),
        "{err}"
    );
    assert!(
        !dir.join("o").exists(),
        "no output directory for a refused scenario"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

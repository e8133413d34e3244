//! Self-consistency: a set synthesised from scenario X, scored against X, lies inside
//! its bands; against another board it does not; a board mismatch is an error.

mod common;

use carve_harness::metrics::{band, score};
use carve_harness::validate::{run_against, score_scenario, set_tracks};
use carve_harness::{read_set, HarnessError, Kind, TrackOptions};

/// Stated level: at least this fraction of the run inside the trials' band. A 95 %
/// CI of a five-trial mean covers the truth at 95 % of times on average, but the
/// misses are correlated in time (one unlucky draw of the ballast angle shifts the
/// whole mean), so a single seed can fall short; seed 1 is the one tested, and the
/// shipped R600 set (seed 600) is a set where it does (docs/recordings.md). Measured
/// with seed 1: 1.00 inside, RMSE 0.6 mm in X and 0.25 mm in Y.
const LEVEL: f64 = 0.8;

#[test]
fn synthesised_from_x_scored_against_x_is_inside() {
    let (set, dir) = common::r600_set();
    let opts = TrackOptions::default();
    let s = score_scenario(set, &dir.join("r600-spring.ron"), &opts, 0.01).unwrap();
    println!(
        "R600 vs R600: inside X and Y {:.2}, path {:.2}, RMSE x {:.2} mm y {:.2} mm, 0.8 s {:?}",
        s.fraction_xy,
        s.fraction_path,
        s.rmse_x_m * 1e3,
        s.rmse_y_m * 1e3,
        s.at_0_8.map(|r| r.distance_ci)
    );
    assert!(s.fraction_path >= LEVEL, "{}", s.fraction_path);
    assert!(s.fraction_xy >= LEVEL, "{}", s.fraction_xy);
    assert!(s.rmse_y_m < 2e-3 && s.rmse_x_m < 2e-3);
    let r = s.at_0_8.unwrap();
    assert!(r.inside_x && r.inside_y, "{r:?}");
}

#[test]
fn against_a_different_board_it_is_not() {
    let (set, dir) = common::r600_set();
    let opts = TrackOptions::default();
    let rs = read_set(set).unwrap();
    assert_eq!(rs.meta.kind, Kind::Synthetic);
    let trials = set_tracks(&rs, &opts);
    let b = band(&trials, 0.01).unwrap();
    // Run Rst and score its track against R600's band (the board check is for files;
    // here the comparison is made on purpose).
    let mut prepared = carve_scenario::prepare_file(&dir.join("rst-spring.ron")).unwrap();
    let result = carve_harness::synth::run_prepared(&mut prepared).unwrap();
    let track = carve_harness::track::run_track("rst", &result, &opts);
    let s = score(&b, &trials, &track).unwrap();
    println!(
        "Rst vs R600: inside X and Y {:.2}, path {:.2}, RMSE y {:.2} mm",
        s.fraction_xy,
        s.fraction_path,
        s.rmse_y_m * 1e3
    );
    // For the first ~0.35 s every board is within a few millimetres of the fall line,
    // inside any board's band; after that Rst (8.6 mm at 0.8 s) leaves R600's (25.7 mm).
    // Measured: 0.42 (against 1.00 for R600 itself).
    assert!(s.fraction_path < 0.6, "{}", s.fraction_path);
    assert!(s.fraction_xy < 0.6, "{}", s.fraction_xy);
    assert!(!s.at_0_8.unwrap().inside_y);
}

#[test]
fn board_mismatch_is_an_error() {
    let (set, dir) = common::r600_set();
    let rs = read_set(set).unwrap();
    let e = run_against(&rs, &dir.join("r1000-spring.ron"), &TrackOptions::default()).unwrap_err();
    assert!(
        matches!(&e, HarnessError::BoardMismatch { recorded, simulated, .. }
            if recorded == "R600" && simulated == "R1000"),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("R600") && msg.contains("R1000") && msg.contains("refusing"),
        "{msg}"
    );
}

#[test]
fn validate_writes_report_summary_and_figures() {
    let (set, dir) = common::r600_set();
    let opts = carve_harness::validate::Options {
        recordings: set.parent().unwrap().to_path_buf(),
        scenarios: dir.clone(),
        out: dir.join("validate"),
        boards: vec!["r600".into()],
        ..Default::default()
    };
    let v = carve_harness::validate::validate(&opts).unwrap();
    let files = carve_harness::validate::write_outputs(&v, &opts.out).unwrap();
    assert_eq!(files.len(), 6);
    let report = std::fs::read_to_string(opts.out.join("report.md")).unwrap();
    assert!(report.contains("SYNTHETIC"), "{report}");
    assert!(report.contains("favours that model"));
    // No DEM scenario in this folder: the DEM row says why it was not run.
    assert!(report.contains("**not run**"), "{report}");
    assert!(report.contains("r600-dem.ron does not exist"), "{report}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(opts.out.join("summary.json")).unwrap())
            .unwrap();
    let models = &summary["boards"][0]["models"];
    assert_eq!(models[0][0], "dem");
    assert_eq!(models[0][1]["status"], "not_run");
    assert_eq!(models[1][0], "linear-spring");
    assert!(models[1][1]["score"]["fraction_path"].as_f64().unwrap() >= LEVEL);
    let png = std::fs::read(opts.out.join("trajectories.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    let svg = std::fs::read_to_string(opts.out.join("postures.svg")).unwrap();
    assert!(svg.contains("max |edge angle| (deg)") && svg.contains("R600"));
    // A missing recording set is an error naming the folder.
    let bad = carve_harness::validate::Options {
        boards: vec!["r1000".into()],
        ..opts.clone()
    };
    let e = carve_harness::validate::validate(&bad)
        .unwrap_err()
        .to_string();
    assert!(e.contains("r1000") && e.contains("metadata.json"), "{e}");
}

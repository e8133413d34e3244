//! The recording reader: round trip through `carve synth`, and every malformed input
//! rejected with the right file, line and column.

mod common;

use std::path::Path;

use carve_harness::recording::{parse_metadata, parse_trial, read_set, Metadata};
use carve_harness::track::{run_track, trial_track};
use carve_harness::{CsvProblem, RecordingError, TrackOptions};

const META: &str = r#"{
  "format": "carve-recording/1",
  "kind": "measured",
  "board": "R600",
  "trials": [{"id": "1", "file": "trial-1.csv"}],
  "marker_offset_m": [0.0, 0.0, 0.04],
  "camera_rate_hz": 100.0,
  "imu_rate_hz": 100.0,
  "max_gap_s": 0.025
}"#;

fn meta() -> Metadata {
    parse_metadata(META, Path::new("metadata.json")).unwrap()
}

/// A valid trial: 5 rows at 100 Hz; row 4 (line 5) has only a sensor sample.
const GOOD: &str = "t_s,marker_x_m,marker_y_m,marker_z_m,q_w_1,q_x_1,q_y_1,q_z_1
0.00,0.000,0.000,0.040,1,0,0,0
0.01,0.001,0.000,0.040,1,0,0,0
0.02,0.004,0.000,0.040,1,0,0,0
0.03,,,,1,0,0,0
0.04,0.016,0.001,0.040,1,0,0,0
";

fn parse(text: &str) -> Result<carve_harness::recording::TrialData, RecordingError> {
    parse_trial(text, Path::new("t.csv"), "1", &meta())
}

/// Replaces line `n` (1-based) of GOOD.
fn with_line(n: usize, line: &str) -> String {
    GOOD.lines()
        .enumerate()
        .map(|(i, l)| if i + 1 == n { line } else { l })
        .collect::<Vec<_>>()
        .join("\n")
        + "\n"
}

#[track_caller]
fn expect(text: &str, line: usize, column: usize, check: impl Fn(&CsvProblem) -> bool) {
    match parse(text) {
        Err(RecordingError::Csv {
            path,
            line: l,
            column: c,
            problem,
        }) => {
            assert_eq!(path, Path::new("t.csv"));
            assert_eq!((l, c), (line, column), "{problem}");
            assert!(check(&problem), "unexpected problem: {problem}");
            let msg = RecordingError::Csv {
                path,
                line: l,
                column: c,
                problem,
            }
            .to_string();
            assert!(
                msg.starts_with(&format!("t.csv:{line}:{column}: ")),
                "{msg}"
            );
        }
        other => panic!("expected a CSV error at {line}:{column}, got {other:?}"),
    }
}

#[test]
fn good_trial_reads() {
    let t = parse(GOOD).unwrap();
    assert_eq!(t.camera.len(), 4);
    assert_eq!(t.imu.len(), 5);
    assert_eq!(t.camera[3].line, 6);
    // Angle columns instead of the quaternion; unknown extra columns are ignored.
    let angles = "t_s,marker_x_m,marker_y_m,marker_z_m,roll_deg,pitch_deg,yaw_deg,temperature_c
0.00,0,0,0.04,-0.7,0,0,21
0.01,0.001,0,0.04,-0.7,0,0,21
";
    let t = parse(angles).unwrap();
    let track = trial_track(&t, &meta(), &TrackOptions::default());
    assert!((track.max_abs_edge_deg - 0.7).abs() < 1e-9);
}

#[test]
fn missing_columns() {
    let no_t = GOOD.replacen("t_s,", "time,", 1);
    expect(
        &no_t,
        1,
        0,
        |p| matches!(p, CsvProblem::MissingColumn(c) if c == "t_s"),
    );
    let no_y = GOOD.replacen("marker_y_m", "my", 1);
    expect(
        &no_y,
        1,
        0,
        |p| matches!(p, CsvProblem::MissingColumn(c) if c == "marker_y_m"),
    );
    let no_q = GOOD.replacen("q_w_1", "w", 1);
    expect(
        &no_q,
        1,
        0,
        |p| matches!(p, CsvProblem::MissingColumn(c) if c.starts_with("q_w_1")),
    );
}

#[test]
fn wrong_units() {
    let mm = GOOD.replacen("marker_x_m", "marker_x_mm", 1);
    expect(
        &mm,
        1,
        2,
        |p| matches!(p, CsvProblem::WrongUnit { column, expected } if column == "marker_x_mm" && expected == "marker_x_m"),
    );
    let ms = GOOD.replacen("t_s", "t_ms", 1);
    expect(&ms, 1, 1, |p| matches!(p, CsvProblem::WrongUnit { .. }));
    let rad = "t_s,marker_x_m,marker_y_m,marker_z_m,roll_rad,pitch_deg,yaw_deg\n";
    expect(
        rad,
        1,
        5,
        |p| matches!(p, CsvProblem::WrongUnit { expected, .. } if expected == "roll_deg"),
    );
}

#[test]
fn times_must_increase() {
    expect(
        &with_line(4, "0.01,0.004,0.000,0.040,1,0,0,0"),
        4,
        1,
        |p| matches!(p, CsvProblem::DuplicateTime(t) if *t == 0.01),
    );
    expect(
        &with_line(4, "0.005,0.004,0.000,0.040,1,0,0,0"),
        4,
        1,
        |p| matches!(p, CsvProblem::TimeGoesBack { .. }),
    );
}

#[test]
fn gaps_beyond_the_limit() {
    // Camera frames at 0.02 and 0.06 (line 6): 0.04 s > 0.025 s.
    let text = with_line(6, "0.06,0.016,0.001,0.040,1,0,0,0");
    let text = text.replace("0.03,,,,1,0,0,0", "0.04,,,,1,0,0,0");
    expect(&text, 6, 1, |p| {
        matches!(
            p,
            CsvProblem::Gap {
                stream: "camera",
                ..
            }
        )
    });
    // Sensor samples at 0.04 and 0.07 (line 7 appended).
    let text = format!("{GOOD}0.07,0.020,0.001,0.040,1,0,0,0\n");
    expect(&text, 7, 1, |p| matches!(p, CsvProblem::Gap { .. }));
}

#[test]
fn non_finite_and_bad_numbers() {
    expect(
        &with_line(3, "0.01,NaN,0.000,0.040,1,0,0,0"),
        3,
        2,
        |p| matches!(p, CsvProblem::NonFinite(s) if s == "NaN"),
    );
    expect(&with_line(3, "0.01,0.001,inf,0.040,1,0,0,0"), 3, 3, |p| {
        matches!(p, CsvProblem::NonFinite(_))
    });
    expect(
        &with_line(5, "0.03,,,,1,0,x,0"),
        5,
        7,
        |p| matches!(p, CsvProblem::NotANumber(s) if s == "x"),
    );
    expect(&with_line(2, "inf,0,0,0.04,1,0,0,0"), 2, 1, |p| {
        matches!(p, CsvProblem::NonFinite(_))
    });
}

#[test]
fn structural_problems() {
    expect(&with_line(3, "0.01,0.001,0.000,0.040,1,0,0"), 3, 8, |p| {
        matches!(
            p,
            CsvProblem::FieldCount {
                expected: 8,
                found: 7
            }
        )
    });
    expect(&with_line(3, "0.01,0.001,,0.040,1,0,0,0"), 3, 3, |p| {
        matches!(p, CsvProblem::EmptyCell)
    });
    expect(
        &with_line(4, "0.02,0.004,0.000,0.040,0.9,0,0,0"),
        4,
        5,
        |p| matches!(p, CsvProblem::NotUnit(_)),
    );
    expect(&with_line(4, ",0.004,0.000,0.040,1,0,0,0"), 4, 1, |p| {
        matches!(p, CsvProblem::EmptyCell)
    });
    let dup = GOOD.replacen("q_z_1", "q_w_1", 1);
    expect(&dup, 1, 8, |p| matches!(p, CsvProblem::DuplicateColumn(_)));
    let short = "t_s,marker_x_m,marker_y_m,marker_z_m,q_w_1,q_x_1,q_y_1,q_z_1\n0,0,0,0,1,0,0,0\n";
    expect(short, 2, 0, |p| matches!(p, CsvProblem::TooShort(_)));
    expect("", 1, 0, |p| matches!(p, CsvProblem::Other(_)));
}

#[test]
fn bad_metadata() {
    let p = Path::new("metadata.json");
    // Syntax error on line 3.
    let broken = META.replacen("\"kind\": \"measured\",", "\"kind\": measured,", 1);
    match parse_metadata(&broken, p) {
        Err(RecordingError::Metadata { line, .. }) => assert_eq!(line, 3),
        other => panic!("{other:?}"),
    }
    // Unknown key.
    let unknown = META.replacen("\"board\"", "\"bord\"", 1);
    assert!(matches!(
        parse_metadata(&unknown, p),
        Err(RecordingError::Metadata { line: 4, .. })
    ));
    // Synthetic without provenance; bad rate; wrong format.
    let synth = META.replacen("measured", "synthetic", 1);
    assert!(matches!(
        parse_metadata(&synth, p),
        Err(RecordingError::MetadataField { line: Some(3), .. })
    ));
    let rate = META.replacen("\"camera_rate_hz\": 100.0", "\"camera_rate_hz\": -1", 1);
    assert!(matches!(
        parse_metadata(&rate, p),
        Err(RecordingError::MetadataField { line: Some(7), .. })
    ));
    let fmt = META.replacen("carve-recording/1", "other/2", 1);
    assert!(matches!(
        parse_metadata(&fmt, p),
        Err(RecordingError::MetadataField { line: Some(2), .. })
    ));
}

#[test]
fn round_trip_through_synth() {
    let (set, dir) = common::r600_set();
    let rs = read_set(set).unwrap();
    assert_eq!(rs.trials.len(), 5);
    let prov = rs.meta.synthetic.as_ref().unwrap();
    assert_eq!(
        (prov.seed, prov.model.as_str()),
        (common::SEED, "linear-spring")
    );
    // Trial 1 again, with the same draws: read back, its board-centre track matches the
    // run within the camera noise (0.3 mm per axis: 4 sigma after the offset removal).
    let truth = common::short_copy(
        &common::root().join("scenarios/truth/r600-spring-truth.ron"),
        dir,
    );
    let mut rng = carve_harness::stats::Rng::new(common::SEED);
    let mut prepared = carve_scenario::prepare_file(&truth).unwrap();
    let sensor = prepared.scenario.sensor.clone().unwrap();
    let scatter = prepared.scenario.scatter.clone().unwrap();
    let d = carve_harness::synth::Draw::new(&mut rng, &scatter, &sensor);
    carve_harness::synth::apply_draw(&mut prepared, &d).unwrap();
    let result = carve_harness::synth::run_prepared(&mut prepared).unwrap();
    let opts = TrackOptions::default();
    let sim = run_track("sim", &result, &opts);
    let rec = trial_track(&rs.trials[0], &rs.meta, &opts);
    assert_eq!(rec.t.len(), 86); // 0 to 0.85 s at 100 Hz
    let mut worst: f64 = 0.0;
    for (t, p) in rec.t.iter().zip(&rec.centre) {
        let s = sim.position_at(*t).unwrap();
        worst = worst.max((p.x - s.x).abs()).max((p.y - s.y).abs());
    }
    println!(
        "round trip: worst in-plane difference {:.3} mm",
        worst * 1e3
    );
    assert!(worst < 4.0 * 3e-4, "{worst}");
    assert!((rec.max_abs_edge_deg - sim.max_abs_edge_deg).abs() < 0.1);
    // Determinism: the same seed writes the same files.
    let again = common::temp("again");
    carve_harness::synthesise(&truth, 5, common::SEED, &again).unwrap();
    for f in ["metadata.json", "trial-1.csv", "trial-5.csv"] {
        let a = std::fs::read(set.join(f)).unwrap();
        let b = std::fs::read(again.join(f)).unwrap();
        assert!(a == b, "{f} differs between two runs with the same seed");
    }
    let _ = std::fs::remove_dir_all(&again);
}

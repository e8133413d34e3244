//! Bad scenario input: errors name the file, the line and the field.

use std::path::{Path, PathBuf};

use carve_scenario::{parse, prepare_file, ScenarioError};

const GOOD: &str = r#"(
    name: "test",
    board: "BOARD",
    slope: (angle_deg: 23.0, width_m: 1.5, length_m: 2.7),
    snow: LinearSpring(k_n_per_m3: 1.67e5, mu_b: 0.122),
    duration_s: 0.5,
    time_step_s: 1e-4,
)"#;

fn boards() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/boards")
}

fn text(board: &str) -> String {
    GOOD.replace("BOARD", board)
}

fn write(dir: &Path, name: &str, body: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

fn tmp(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("carve-scenario-test-{}-{tag}", std::process::id()))
}

#[test]
fn good_scenario_loads_with_defaults() {
    let board = boards().join("r600.ron");
    let s = parse(&text(board.to_str().unwrap()), Path::new("x.ron")).unwrap();
    assert_eq!(s.slope.start_from_top_m, 0.25);
    assert_eq!(s.output_interval_s, 1e-3);
    assert!(s.start.settle);
}

fn invalid(body: &str) -> (Option<usize>, String, String) {
    match parse(body, Path::new("bad.ron")) {
        Err(e @ ScenarioError::Invalid { .. }) => {
            let msg = e.to_string();
            let ScenarioError::Invalid { line, field, .. } = e else {
                unreachable!()
            };
            (line, field, msg)
        }
        other => panic!("expected Invalid, got {other:?}"),
    }
}

#[test]
fn slope_angle_out_of_range() {
    for a in ["0.0", "90.0", "-5.0", "120.0"] {
        let (line, field, msg) =
            invalid(&text("b.ron").replace("angle_deg: 23.0", &format!("angle_deg: {a}")));
        assert_eq!(field, "slope.angle_deg");
        assert_eq!(line, Some(4));
        assert!(
            msg.starts_with("bad.ron:4:") && msg.contains("(0, 90)"),
            "{msg}"
        );
    }
}

#[test]
fn negative_duration_and_step() {
    let (line, field, _) = invalid(&text("b.ron").replace("duration_s: 0.5", "duration_s: -1.0"));
    assert_eq!((line, field.as_str()), (Some(6), "duration_s"));
    let (line, field, _) =
        invalid(&text("b.ron").replace("time_step_s: 1e-4", "time_step_s: -1e-4"));
    assert_eq!((line, field.as_str()), (Some(7), "time_step_s"));
}

#[test]
fn holding_level_without_settling_is_refused() {
    let body = text("b.ron").replace(
        "    duration_s: 0.5,",
        "    start: (settle: false, hold_level: true),\n    duration_s: 0.5,",
    );
    let (line, field, msg) = invalid(&body);
    assert_eq!(field, "start.hold_level");
    assert_eq!(line, Some(6));
    assert!(msg.contains("needs start.settle: true"), "{msg}");
    // With settling it loads.
    parse(
        &body.replace("settle: false", "settle: true"),
        Path::new("ok.ron"),
    )
    .unwrap();
}

#[test]
fn unknown_fields_named_with_line() {
    for (from, to, line, word) in [
        ("duration_s: 0.5", "duration_s: 0.5, speed: 3.0", 6, "speed"),
        ("width_m: 1.5", "width_m: 1.5, wdth_m: 1.0", 4, "wdth_m"),
        ("mu_b: 0.122", "mu_b: 0.122, mu_s: 0.2", 5, "mu_s"),
    ] {
        match parse(&text("b.ron").replace(from, to), Path::new("bad.ron")) {
            Err(e @ ScenarioError::Parse { .. }) => {
                let msg = e.to_string();
                assert!(msg.starts_with(&format!("bad.ron:{line}:")), "{msg}");
                assert!(msg.contains(word), "{msg}");
            }
            other => panic!("expected Parse error, got {other:?}"),
        }
    }
}

#[test]
fn missing_board_file() {
    let dir = tmp("missing");
    let p = write(&dir, "s.ron", &text("no-such-board.ron"));
    let e = prepare_file(&p).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, ScenarioError::Board { line: Some(3), .. }),
        "{e:?}"
    );
    assert!(
        msg.contains("s.ron:3: field `board`") && msg.contains("no-such-board.ron"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unstable_step_refused_with_numbers() {
    let dir = tmp("unstable");
    let board = boards().join("r600.ron");
    let p = write(
        &dir,
        "s.ron",
        &text(board.to_str().unwrap()).replace(
            "time_step_s: 1e-4",
            "time_step_s: 0.02, output_interval_s: 0.05",
        ),
    );
    let e = prepare_file(&p).unwrap_err();
    let msg = e.to_string();
    match e {
        ScenarioError::Invalid { line, field, .. } => {
            assert_eq!((line, field.as_str()), (Some(7), "time_step_s"));
        }
        other => panic!("expected Invalid, got {other:?}"),
    }
    assert!(msg.contains("stable limit"), "{msg}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every truncation and a few corruptions of a good scenario are errors, never panics.
#[test]
fn truncated_and_corrupt_text_never_panics() {
    let full = std::fs::read_to_string(
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper/r600-spring.ron"),
    )
    .unwrap();
    let mut cut = 0;
    for (i, _) in full.char_indices() {
        if parse(&full[..i], Path::new("t.ron")).is_err() {
            cut += 1;
        }
    }
    assert!(cut > 0);
    for (from, to) in [
        ("k_n_per_m3: 1.67e5", "k_n_per_m3: NaN"),
        ("k_n_per_m3: 1.67e5", "k_n_per_m3: inf"),
        ("mu_b: 0.122", "mu_b: -0.122"),
        ("time_step_s: 1e-4", "time_step_s: \"fast\""),
        ("angle_deg: 23.0", "angle_deg: 23.0.0"),
        ("reaction: ElementNormal", "reaction: Sideways"),
        ("snow: LinearSpring", "snow: Dem"),
    ] {
        let r = parse(&full.replacen(from, to, 1), Path::new("t.ron"));
        assert!(r.is_err(), "{from} -> {to}");
    }
}

//! Files cut short and failed writes: a trial CSV cut inside its last number (every
//! field still there, no final newline) or at a line end, an oversized trial, and a set
//! whose writing fails part-way.

mod common;

use std::path::{Path, PathBuf};

use carve_harness::recording::{self, read_set, write_set, MAX_TRIAL_BYTES};
use carve_harness::{CsvProblem, RecordingError};

/// A copy of the shipped synthetic R600 set (five 1.2 s trials) in a fresh folder.
fn set_copy(name: &str) -> PathBuf {
    let src = common::root().join("scenarios/recordings/synthetic-paper/r600");
    let dir = common::temp(name);
    for e in std::fs::read_dir(&src).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), dir.join(e.file_name())).unwrap();
    }
    dir
}

/// The first `n` lines of trial 3 (line `n` is the row at t = 0.56 s).
fn first_lines(dir: &Path, n: usize) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("trial-3.csv")).unwrap();
    let lines: Vec<String> = text.lines().take(n).map(String::from).collect();
    assert!(
        lines[n - 1].starts_with("0.560000000,4."),
        "{}",
        lines[n - 1]
    );
    lines
}

#[test]
fn the_copied_set_reads() {
    let dir = set_copy("whole");
    let set = read_set(&dir).unwrap();
    assert_eq!(set.trials.len(), 5);
}

#[test]
fn a_trial_cut_inside_its_last_number_is_refused_naming_file_and_line() {
    let dir = set_copy("cut-number");
    let mut lines = first_lines(&dir, 114);
    // Cut inside the last number: the row keeps every field and still parses.
    let last = lines.last_mut().unwrap();
    last.truncate(last.len() - 4);
    assert_eq!(last.split(',').count(), 14);
    std::fs::write(dir.join("trial-3.csv"), lines.join("\n")).unwrap();
    let e = read_set(&dir).unwrap_err();
    match &e {
        RecordingError::Csv {
            path,
            line,
            problem: CsvProblem::NoFinalNewline,
            ..
        } => {
            assert!(path.ends_with("trial-3.csv"), "{e}");
            assert_eq!(*line, 114, "{e}");
        }
        other => panic!("expected a missing final newline, got {other}"),
    }
    let msg = e.to_string();
    assert!(msg.contains("trial-3.csv:114:"), "{msg}");
    assert!(msg.contains("no final newline"), "{msg}");
}

#[test]
fn a_trial_cut_at_a_line_end_is_refused_as_much_shorter_than_its_set() {
    let dir = set_copy("cut-line");
    let lines = first_lines(&dir, 114);
    std::fs::write(dir.join("trial-3.csv"), lines.join("\n") + "\n").unwrap();
    let e = read_set(&dir).unwrap_err();
    match &e {
        RecordingError::ShortTrial {
            path,
            line,
            id,
            span_s,
            median_s,
            ..
        } => {
            assert!(path.ends_with("trial-3.csv"), "{e}");
            assert_eq!((id.as_str(), *line), ("3", 114));
            assert!((span_s - 0.56).abs() < 0.011, "{e}");
            assert!((median_s - 1.2).abs() < 0.011, "{e}");
        }
        other => panic!("expected a short trial, got {other}"),
    }
    let msg = e.to_string();
    assert!(msg.contains("trial-3.csv:114: trial `3`"), "{msg}");
    assert!(msg.contains("metadata.json"), "{msg}");
}

#[test]
fn a_trial_a_little_shorter_than_its_set_is_accepted() {
    // Cut at 1.0 s of 1.2 s: above the ratio, a trial that is merely shorter reads.
    let dir = set_copy("cut-late");
    let text = std::fs::read_to_string(dir.join("trial-3.csv")).unwrap();
    let keep: Vec<&str> = text
        .lines()
        .take_while(|l| !l.starts_with("1.005"))
        .collect();
    std::fs::write(dir.join("trial-3.csv"), keep.join("\n") + "\n").unwrap();
    let set = read_set(&dir).unwrap();
    let c = &set.trials[2].camera;
    assert!((c.last().unwrap().t - c[0].t - 1.0).abs() < 0.011);
}

#[test]
fn an_oversized_trial_is_refused_before_it_is_read_with_the_estimate() {
    let dir = set_copy("huge");
    // A sparse file: no disk is used, and reading it would take 300 MiB of memory.
    let f = std::fs::File::options()
        .write(true)
        .open(dir.join("trial-2.csv"))
        .unwrap();
    f.set_len(MAX_TRIAL_BYTES + (44 << 20)).unwrap();
    drop(f);
    let e = read_set(&dir).unwrap_err();
    assert!(matches!(e, RecordingError::TooLarge { .. }), "{e}");
    let msg = e.to_string();
    assert!(msg.contains("trial-2.csv"), "{msg}");
    assert!(msg.contains("rows of ~130 bytes"), "{msg}");
}

#[test]
fn a_failed_set_write_leaves_no_partial_file_and_names_it() {
    let src = set_copy("write-src");
    let set = read_set(&src).unwrap();
    let trials: Vec<_> = set
        .trials
        .iter()
        .map(|t| (t.camera.clone(), t.imu.clone()))
        .collect();
    let out = common::temp("write-out");
    // metadata.json's name is taken by a non-empty folder: its rename fails after the
    // trials were written.
    std::fs::create_dir(out.join(recording::METADATA_FILE)).unwrap();
    std::fs::write(out.join(recording::METADATA_FILE).join("x"), "x").unwrap();
    let e = write_set(&out, &set.meta, &trials, true).unwrap_err();
    assert!(matches!(e, RecordingError::Write(_)), "{e}");
    assert!(e.to_string().contains("metadata.json"), "{e}");
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "metadata.json",
            "trial-1.csv",
            "trial-2.csv",
            "trial-3.csv",
            "trial-4.csv",
            "trial-5.csv"
        ],
        "no temporary file is left"
    );
    // Each trial written is whole: it ends with its newline and reads back.
    let text = std::fs::read_to_string(out.join("trial-5.csv")).unwrap();
    assert!(text.ends_with('\n'));
    recording::parse_trial(&text, &out.join("trial-5.csv"), "5", &set.meta).unwrap();
}

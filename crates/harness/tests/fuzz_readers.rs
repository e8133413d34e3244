//! Proptest-driven fuzzing of the recording readers (trial CSV and `metadata.json`):
//! garbage, truncated, huge and non-finite input always gives an error naming the
//! file, never a panic. Case counts are bounded so the file runs in seconds.

mod common;

use std::path::Path;

use carve_harness::recording::{parse_metadata, parse_trial, Metadata};
use carve_harness::{CsvProblem, RecordingError};
use proptest::prelude::*;

fn shipped(name: &str) -> String {
    std::fs::read_to_string(
        common::root()
            .join("scenarios/recordings/synthetic-paper/r600")
            .join(name),
    )
    .unwrap()
}

fn meta() -> Metadata {
    parse_metadata(&shipped("metadata.json"), Path::new("metadata.json")).unwrap()
}

fn trial(text: &str, m: &Metadata) -> Result<carve_harness::recording::TrialData, RecordingError> {
    parse_trial(text, Path::new("fuzz.csv"), "f", m)
}

/// The largest index at or below `k` that is a char boundary of `s`.
fn floor_boundary(s: &str, mut k: usize) -> usize {
    k = k.min(s.len());
    while !s.is_char_boundary(k) {
        k -= 1;
    }
    k
}

/// Cells that are never a finite number.
const NON_FINITE: [&str; 8] = [
    "NaN", "nan", "inf", "-inf", "infinity", "1e999", "-1e400", "+inf",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, ..ProptestConfig::default() })]

    /// Any text: an error naming the file, or a trial; never a panic.
    #[test]
    fn trial_garbage_never_panics(text in "[-+0-9a-z_.,eE\n\r \u{feff}]{0,600}") {
        if let Err(e) = trial(&text, &meta()) {
            prop_assert!(e.to_string().starts_with("fuzz.csv"), "{}", e);
        }
    }

    /// Arbitrary Unicode, control characters included.
    #[test]
    fn trial_any_text_never_panics(text in any::<String>()) {
        if let Err(e) = trial(&text, &meta()) {
            prop_assert!(e.to_string().starts_with("fuzz.csv"), "{}", e);
        }
    }

    /// A shipped trial cut at any byte: refused unless the cut falls just after a
    /// newline (a shorter, whole file; the set check catches that one).
    #[test]
    fn trial_truncated_anywhere_is_refused(k in 0usize..43_000) {
        let full = shipped("trial-1.csv");
        let cut = &full[..floor_boundary(&full, k)];
        let r = trial(cut, &meta());
        if !cut.ends_with('\n') {
            prop_assert!(r.is_err(), "a file cut at byte {} was accepted", cut.len());
        }
    }

    /// A non-finite number in any cell of any row is refused at its line and column.
    #[test]
    fn trial_non_finite_cell_is_refused_at_its_place(
        row in 1usize..241,
        col in 0usize..14,
        bad in prop::sample::select(NON_FINITE.to_vec()),
    ) {
        let full = shipped("trial-1.csv");
        let mut lines: Vec<String> = full.lines().map(String::from).collect();
        let mut cells: Vec<String> = lines[row].split(',').map(String::from).collect();
        prop_assume!(!cells[col].is_empty());
        cells[col] = bad.to_string();
        lines[row] = cells.join(",");
        let text = lines.join("\n") + "\n";
        match trial(&text, &meta()) {
            Err(RecordingError::Csv { line, column, problem, .. }) => {
                prop_assert_eq!((line, column), (row + 1, col + 1));
                prop_assert!(matches!(problem, CsvProblem::NonFinite(_)), "{}", problem);
            }
            other => prop_assert!(false, "expected a non-finite cell error, got {:?}", other.map(|_| ())),
        }
    }

    /// Garbage spliced into a shipped trial never panics.
    #[test]
    fn trial_spliced_garbage_never_panics(
        at in 0usize..43_000,
        junk in "[-+0-9a-zA-Z_.,\n\"\u{0}\u{7f}é]{1,40}",
    ) {
        let full = shipped("trial-1.csv");
        let k = floor_boundary(&full, at);
        let text = format!("{}{}{}", &full[..k], junk, &full[k..]);
        let _ = trial(&text, &meta());
    }

    /// Huge numbers of fields, huge cells and huge times never panic.
    #[test]
    fn trial_huge_cells_never_panic(
        width in 0usize..2000,
        cell in prop::sample::select(vec!["1e308", "-1e308", "1e-320", "99999999999999999999999", "0"]),
    ) {
        let full = shipped("trial-1.csv");
        let mut lines: Vec<String> = full.lines().map(String::from).collect();
        lines[5] = vec![cell; width].join(",");
        let _ = trial(&(lines.join("\n") + "\n"), &meta());
        let mut huge_t = full.clone();
        huge_t.push_str(&format!("{cell},1,1,1,1,0,0,0,0,0,0,0,0,0\n"));
        let _ = trial(&huge_t, &meta());
    }

    /// Metadata: any text gives an error naming the file, never a panic.
    #[test]
    fn metadata_garbage_never_panics(text in any::<String>()) {
        if let Err(e) = parse_metadata(&text, Path::new("metadata.json")) {
            prop_assert!(e.to_string().starts_with("metadata.json"), "{}", e);
        }
    }

    /// Metadata cut anywhere before its closing brace is refused.
    #[test]
    fn metadata_truncated_is_refused(k in 0usize..5000) {
        let full = shipped("metadata.json");
        let end = full.trim_end().len() - 1;
        let cut = &full[..floor_boundary(&full, k.min(end))];
        prop_assert!(parse_metadata(cut, Path::new("metadata.json")).is_err());
    }

    /// A rate, gap or offset replaced by a non-finite, zero, negative or huge value is
    /// refused naming the field (JSON has no NaN: those are syntax errors, also refused).
    #[test]
    fn metadata_bad_numbers_are_refused(
        field in prop::sample::select(vec!["camera_rate_hz", "imu_rate_hz"]),
        bad in prop::sample::select(vec!["0", "-100", "1e999", "NaN", "Infinity", "-0.0", "\"100\"", "null"]),
    ) {
        let full = shipped("metadata.json");
        let pat = format!("\"{field}\": ");
        let at = full.find(&pat).unwrap() + pat.len();
        let end = at + full[at..].find([',', '\n']).unwrap();
        let text = format!("{}{}{}", &full[..at], bad, &full[end..]);
        let e = parse_metadata(&text, Path::new("metadata.json")).unwrap_err();
        let msg = e.to_string();
        prop_assert!(msg.starts_with("metadata.json:"), "{}", msg);
        if matches!(e, RecordingError::MetadataField { .. }) {
            prop_assert!(msg.contains(field), "{}", msg);
        }
    }
}

//! Proptest-driven fuzzing of the calibration-config and material readers: garbage,
//! truncated, huge and non-finite input gives an error naming the file, never a panic;
//! a fill too large for memory is refused up front with the estimate. Case counts are
//! bounded so the file runs in seconds.

use std::path::{Path, PathBuf};

use carve_calibrate::{Calibration, SnowMaterial};
use proptest::prelude::*;

const PATH: &str = "fuzz-cal.ron";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The shipped calibrations (index 0, 1) and the calibrated material (index 2).
fn seeds() -> Vec<String> {
    [
        "scenarios/calibration/default.ron",
        "scenarios/calibration/quick.ron",
        "scenarios/calibrated/snow.ron",
    ]
    .iter()
    .map(|p| std::fs::read_to_string(root().join(p)).unwrap())
    .collect()
}

/// Reads `text` as seed `seed`'s kind; the error's text.
fn read(seed: usize, text: &str) -> Result<(), String> {
    let p = Path::new(PATH);
    if seed < 2 {
        Calibration::parse(text, p)
            .map(|_| ())
            .map_err(|e| e.to_string())
    } else {
        SnowMaterial::parse(text, p)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }
}

use carve_io::mutate::{floor_char_boundary as floor_boundary, number_spans as numbers};

#[test]
fn every_seed_reads_and_has_numbers() {
    for (k, s) in seeds().iter().enumerate() {
        read(k, s).unwrap();
        assert!(numbers(s).len() > 8);
    }
}

#[test]
fn a_fill_too_large_for_memory_is_refused_with_the_estimate() {
    let s = &seeds()[1];
    let s = s
        .replace(
            "fill: (width_m: 0.15, height_m: 0.20,",
            "fill: (width_m: 150.0, height_m: 200.0,",
        )
        .replace(
            "container: (length_m: 0.45,",
            "container: (length_m: 451.0,",
        );
    assert!(s.contains("width_m: 150.0") && s.contains("length_m: 451.0"));
    let e = read(1, &s).unwrap_err();
    assert!(e.starts_with(PATH), "{e}");
    assert!(
        e.contains("fill.width_m") && e.contains("particles") && e.contains("GB"),
        "{e}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, ..ProptestConfig::default() })]

    #[test]
    fn garbage_never_panics(seed in 0usize..3, text in any::<String>()) {
        if let Err(e) = read(seed, &text) {
            prop_assert!(e.starts_with(PATH), "{}", e);
        }
    }

    #[test]
    fn truncated_is_refused(seed in 0usize..3, k in 0usize..6000) {
        let s = &seeds()[seed];
        let end = s.trim_end().len() - 1;
        let cut = &s[..floor_boundary(s, k.min(end))];
        match read(seed, cut) {
            Err(e) => prop_assert!(e.starts_with(PATH), "{}", e),
            Ok(()) => prop_assert!(false, "accepted a file cut at byte {}", cut.len()),
        }
    }

    #[test]
    fn non_finite_numbers_are_refused(
        seed in 0usize..3,
        which in 0usize..1000,
        bad in prop::sample::select(vec!["NaN", "inf", "-inf", "1e999", "-1e999"]),
    ) {
        let s = &seeds()[seed];
        let nums = numbers(s);
        let (a, b) = nums[which % nums.len()];
        let text = format!("{}{}{}", &s[..a], bad, &s[b..]);
        match read(seed, &text) {
            Err(e) => prop_assert!(e.starts_with(PATH), "{}", e),
            Ok(()) => prop_assert!(false, "accepted {} for `{}` at byte {}", bad, &s[a..b], a),
        }
    }

    #[test]
    fn extreme_numbers_never_panic(
        seed in 0usize..3,
        which in 0usize..1000,
        bad in prop::sample::select(vec!["1e308", "-1e308", "1e-320", "0", "-0.0", "-1", "18446744073709551615", "1e9"]),
    ) {
        let s = &seeds()[seed];
        let nums = numbers(s);
        let (a, b) = nums[which % nums.len()];
        let text = format!("{}{}{}", &s[..a], bad, &s[b..]);
        if let Err(e) = read(seed, &text) {
            prop_assert!(e.starts_with(PATH), "{}", e);
        }
    }
}

//! Proptest-driven fuzzing of the scenario reader: garbage, truncated, huge and
//! non-finite input gives an error naming the file, never a panic; sizes that would
//! exhaust memory or disk are refused up front with the estimate. Case counts are
//! bounded so the file runs in seconds.

use std::path::{Path, PathBuf};

use carve_scenario::{parse, ScenarioError};
use proptest::prelude::*;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every shipped scenario (paper runs and truth scenarios).
fn seeds() -> Vec<String> {
    let mut v = Vec::new();
    for d in [
        "scenarios/paper",
        "scenarios/truth",
        "scenarios/across-models",
    ] {
        let mut files: Vec<_> = std::fs::read_dir(root().join(d))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "ron"))
            .collect();
        files.sort();
        v.extend(files.iter().map(|p| std::fs::read_to_string(p).unwrap()));
    }
    assert!(v.len() >= 10);
    v
}

const PATH: &str = "fuzz.ron";

fn parse_it(text: &str) -> Result<carve_scenario::Scenario, ScenarioError> {
    parse(text, Path::new(PATH))
}

use carve_io::mutate::{floor_char_boundary as floor_boundary, number_spans as numbers};

#[test]
fn every_seed_parses_and_has_numbers() {
    for s in seeds() {
        parse_it(&s).unwrap();
        assert!(numbers(&s).len() > 5);
    }
}

#[test]
fn a_run_recording_too_many_samples_is_refused_with_the_estimate() {
    let s = std::fs::read_to_string(root().join("scenarios/paper/r600-spring.ron")).unwrap();
    let s = s
        .replace("duration_s: 1.2,", "duration_s: 3600.0,")
        .replace("output_interval_s: 1e-3,", "output_interval_s: 1e-4,");
    assert!(s.contains("output_interval_s: 1e-4,") && s.contains("duration_s: 3600.0,"));
    let e = parse_it(&s).unwrap_err().to_string();
    assert!(e.starts_with("fuzz.ron:"), "{e}");
    assert!(e.contains("output_interval_s"), "{e}");
    assert!(
        e.contains("36000000 samples") && e.contains("GB of timeseries.csv"),
        "{e}"
    );
}

#[test]
fn a_truth_scenario_whose_trials_would_be_too_large_is_refused_with_the_estimate() {
    let s = std::fs::read_to_string(root().join("scenarios/truth/r600-spring-truth.ron")).unwrap();
    let s = s.replace("duration_s: 1.2,", "duration_s: 3600.0,");
    assert!(s.contains("duration_s: 3600.0,"));
    let s = s.replace("imu_rate_hz: 200.0", "imu_rate_hz: 10000.0");
    assert!(s.contains("imu_rate_hz: 10000.0"));
    let e = parse_it(&s).unwrap_err().to_string();
    assert!(e.contains("sensor.imu_rate_hz"), "{e}");
    assert!(e.contains("MB") && e.contains("recording reader"), "{e}");
}

/// Found by `non_finite_numbers_are_refused`: the DEM bed's fields were checked only
/// when the run was prepared, so reading the file accepted `radius_m: NaN`.
#[test]
fn a_non_finite_bed_field_is_refused_when_read_naming_it() {
    let s = std::fs::read_to_string(root().join("scenarios/paper/r1000-dem-quick.ron")).unwrap();
    let s = s.replacen("radius_m: 0.007,", "radius_m: NaN,", 1);
    assert!(s.contains("radius_m: NaN,"));
    let e = parse_it(&s).unwrap_err().to_string();
    assert!(e.starts_with("fuzz.ron:"), "{e}");
    assert!(e.contains("snow.bed.radius_m"), "{e}");
}

/// Found by `extreme_numbers_never_panic`: a DEM slope 1e308 m wide overflowed the pour
/// grid's cell count (a panic); a merely huge one would have exhausted memory. Now
/// refused up front with the estimate.
#[test]
fn a_dem_slope_too_large_to_grid_is_refused_with_the_estimate() {
    let s = std::fs::read_to_string(root().join("scenarios/paper/r1000-dem-quick.ron")).unwrap();
    for w in ["1e308", "100000.0"] {
        let t = s.replacen("width_m: 0.4,", &format!("width_m: {w},"), 1);
        assert!(t.contains(&format!("width_m: {w},")));
        let e = parse_it(&t).unwrap_err().to_string();
        assert!(
            e.contains("snow.bed.radius_m") && e.contains("cells of 2.4 radii"),
            "{e}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, ..ProptestConfig::default() })]

    /// Any text: an error naming the file, never a panic.
    #[test]
    fn garbage_never_panics(text in any::<String>()) {
        if let Err(e) = parse_it(&text) {
            prop_assert!(e.to_string().starts_with(PATH), "{}", e);
        }
    }

    /// RON-looking garbage (brackets, names, numbers) gets past the first character.
    #[test]
    fn ron_like_garbage_never_panics(text in "[()\\[\\],:a-z_0-9.eE+\\- \n\"]{0,300}") {
        if let Err(e) = parse_it(&text) {
            prop_assert!(e.to_string().starts_with(PATH), "{}", e);
        }
    }

    /// A shipped scenario cut anywhere before its closing parenthesis is refused.
    #[test]
    fn truncated_is_refused(seed in 0usize..64, k in 0usize..10_000) {
        let seeds = seeds();
        let s = &seeds[seed % seeds.len()];
        let end = s.trim_end().len() - 1;
        let cut = &s[..floor_boundary(s, k.min(end))];
        let e = parse_it(cut);
        prop_assert!(e.is_err(), "accepted a file cut at byte {}", cut.len());
        prop_assert!(e.unwrap_err().to_string().starts_with(PATH));
    }

    /// Any number replaced by a non-finite value is refused, naming the file.
    #[test]
    fn non_finite_numbers_are_refused(
        seed in 0usize..64,
        which in 0usize..1000,
        bad in prop::sample::select(vec!["NaN", "inf", "-inf", "1e999", "-1e999"]),
    ) {
        let seeds = seeds();
        let s = &seeds[seed % seeds.len()];
        let nums = numbers(s);
        let (a, b) = nums[which % nums.len()];
        let text = format!("{}{}{}", &s[..a], bad, &s[b..]);
        match parse_it(&text) {
            Err(e) => prop_assert!(e.to_string().starts_with(PATH), "{}", e),
            Ok(_) => prop_assert!(false, "accepted {} for `{}` at byte {}", bad, &s[a..b], a),
        }
    }

    /// Any number replaced by a huge, tiny, zero or negative value: an error naming
    /// the file, or a scenario whose values passed their ranges; never a panic.
    #[test]
    fn extreme_numbers_never_panic(
        seed in 0usize..64,
        which in 0usize..1000,
        bad in prop::sample::select(vec!["1e308", "-1e308", "1e-320", "0", "-0.0", "-1", "18446744073709551616", "18446744073709551615", "4294967296", "1e15"]),
    ) {
        let seeds = seeds();
        let s = &seeds[seed % seeds.len()];
        let nums = numbers(s);
        let (a, b) = nums[which % nums.len()];
        let text = format!("{}{}{}", &s[..a], bad, &s[b..]);
        if let Err(e) = parse_it(&text) {
            prop_assert!(e.to_string().starts_with(PATH), "{}", e);
        }
    }
}

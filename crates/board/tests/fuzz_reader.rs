//! Proptest-driven fuzzing of the board reader: garbage, truncated, huge and non-finite
//! input gives an error naming the file, never a panic (and never a mesh too large to
//! build: the spec's size estimate refuses it first). Case counts are bounded.

use std::path::{Path, PathBuf};

use carve_board::{Board, BoardError};
use proptest::prelude::*;

const PATH: &str = "fuzz-board.ron";

fn seeds() -> Vec<String> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/boards");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

fn build(text: &str) -> Result<Board, BoardError> {
    Board::from_str_at(text, Path::new(PATH))
}

use carve_io::mutate::{floor_char_boundary as floor_boundary, number_spans as numbers};

#[test]
fn every_seed_builds_and_has_numbers() {
    let seeds = seeds();
    assert_eq!(seeds.len(), 3);
    for s in seeds {
        build(&s).unwrap();
        assert!(numbers(&s).len() > 10);
    }
}

/// Found by `extreme_numbers_never_panic`: `Radius(1e308)` overflowed R² on the way to
/// the sidecut depth and gave a NaN mesh volume; now refused naming the field.
#[test]
fn a_huge_sidecut_radius_is_refused_naming_the_field() {
    let s = seeds()[1].replace("sidecut: Radius(0.6)", "sidecut: Radius(1e308)");
    assert!(s.contains("Radius(1e308)"));
    match build(&s) {
        Err(BoardError::Invalid(f)) => {
            assert_eq!(f.field, "sidecut");
            assert_eq!(f.path.as_deref(), Some(Path::new(PATH)));
            assert!(f.line.is_some());
        }
        other => panic!("expected the sidecut refused, got {other:?}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1024, ..ProptestConfig::default() })]

    #[test]
    fn garbage_never_panics(text in any::<String>()) {
        if let Err(e) = build(&text) {
            prop_assert!(e.to_string().contains(PATH), "{}", e);
        }
    }

    #[test]
    fn truncated_is_refused(seed in 0usize..3, k in 0usize..4000) {
        let s = &seeds()[seed];
        let end = s.trim_end().len() - 1;
        let cut = &s[..floor_boundary(s, k.min(end))];
        match build(cut) {
            Err(e) => prop_assert!(e.to_string().contains(PATH), "{}", e),
            Ok(_) => prop_assert!(false, "accepted a file cut at byte {}", cut.len()),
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
        match build(&text) {
            Err(e) => prop_assert!(e.to_string().contains(PATH), "{}", e),
            Ok(_) => prop_assert!(false, "accepted {} for `{}` at byte {}", bad, &s[a..b], a),
        }
    }

    /// Huge, tiny, zero and negative numbers: an error naming the file or a board, never
    /// a panic or a mesh that exhausts memory.
    #[test]
    fn extreme_numbers_never_panic(
        seed in 0usize..3,
        which in 0usize..1000,
        bad in prop::sample::select(vec!["1e308", "-1e308", "1e-320", "0", "-0.0", "-1", "1e-6", "1e6"]),
    ) {
        let s = &seeds()[seed];
        let nums = numbers(s);
        let (a, b) = nums[which % nums.len()];
        let text = format!("{}{}{}", &s[..a], bad, &s[b..]);
        if let Err(e) = build(&text) {
            prop_assert!(e.to_string().contains(PATH), "{}", e);
        }
    }
}

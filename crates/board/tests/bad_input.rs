//! Bad board files: every error names the file, the line and the field, and the valid
//! range; nothing panics.

use std::path::{Path, PathBuf};

use carve_board::{Board, BoardError};

fn paper_text() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/boards/r600.ron");
    std::fs::read_to_string(p).unwrap()
}

/// Replaces exactly one occurrence of `from` in the paper board's text.
fn edit(from: &str, to: &str) -> String {
    let text = paper_text();
    assert_eq!(
        text.matches(from).count(),
        1,
        "`{from}` not unique in r600.ron"
    );
    text.replacen(from, to, 1)
}

/// 1-based line of the first occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str) -> usize {
    let p = text.find(needle).unwrap();
    text[..p].matches('\n').count() + 1
}

fn load(text: &str) -> BoardError {
    match Board::from_str_at(text, Path::new("boards/bad.ron")) {
        Ok(b) => panic!("accepted a bad board: {:?}", b.spec),
        Err(e) => e,
    }
}

/// Asserts a semantic error on `field`, located at the line holding `needle`, whose
/// message carries the file, line, field, `reason_part` and a valid range.
fn assert_invalid(text: &str, field: &str, needle: &str, reason_part: &str) {
    let e = load(text);
    let msg = e.to_string();
    let BoardError::Invalid(f) = &e else {
        panic!("expected an Invalid error, got {e:?}");
    };
    assert_eq!(f.field, field, "{msg}");
    let line = line_of(text, needle);
    assert_eq!(f.line, Some(line), "{msg}");
    assert_eq!(f.path.as_deref(), Some(Path::new("boards/bad.ron")));
    assert!(
        msg.starts_with(&format!("boards/bad.ron:{line}: ")),
        "message lacks file:line: {msg}"
    );
    assert!(msg.contains(&format!("`{field}`")), "no field in: {msg}");
    assert!(msg.contains(reason_part), "no `{reason_part}` in: {msg}");
    assert!(msg.contains("valid range: "), "no range in: {msg}");
    assert!(!f.range.is_empty());
}

#[test]
fn the_paper_board_text_is_valid() {
    Board::from_str_at(&paper_text(), Path::new("r600.ron")).unwrap();
}

#[test]
fn sidecut_radius_too_small_for_the_edge() {
    let text = edit("sidecut: Radius(0.6)", "sidecut: Radius(0.15)");
    assert_invalid(&text, "sidecut", "sidecut:", "no circular arc");
    let msg = load(&text).to_string();
    // The valid range names the smallest radius with a positive waist:
    // ((0.2)² + (0.0665)²) / 0.133 = 0.334 m.
    assert!(msg.contains("R > 0.334"), "{msg}");
}

#[test]
fn waist_of_zero_or_less() {
    // 0.3 m spans the 0.4 m edge (> 0.2 m) but cuts 0.0764 m from each side of 0.133.
    let text = edit("sidecut: Radius(0.6)", "sidecut: Radius(0.3)");
    assert_invalid(&text, "sidecut", "sidecut:", "waist width");
    let text = edit("width_m: 0.133", "width_m: 0.0");
    assert_invalid(&text, "width_m", "width_m:", "out of range");
}

#[test]
fn kicks_that_meet() {
    let text = paper_text().replace("length_m: 0.05", "length_m: 0.25");
    assert_invalid(&text, "nose.length_m", "nose:", "kicks meet");
}

#[test]
fn bend_longer_than_the_kick_or_tighter_than_the_plate() {
    let text = edit(
        "nose: (angle_deg: 15.0, length_m: 0.05, bend_radius_m: 0.01)",
        "nose: (angle_deg: 15.0, length_m: 0.05, bend_radius_m: 0.5)",
    );
    assert_invalid(&text, "nose.bend_radius_m", "nose:", "longer than the kick");
    let text = edit(
        "tail: (angle_deg: 15.0, length_m: 0.05, bend_radius_m: 0.01)",
        "tail: (angle_deg: 15.0, length_m: 0.05, bend_radius_m: 0.0005)",
    );
    assert_invalid(
        &text,
        "tail.bend_radius_m",
        "tail:",
        "smaller than the thickness",
    );
    let text = edit(
        "tail: (angle_deg: 15.0, length_m: 0.05, bend_radius_m: 0.01)",
        "tail: (angle_deg: 95.0, length_m: 0.05, bend_radius_m: 0.01)",
    );
    assert_invalid(&text, "tail.angle_deg", "tail:", "out of range");
}

#[test]
fn non_finite_and_negative_sizes() {
    let text = edit("thickness_m: 0.0012", "thickness_m: NaN");
    assert_invalid(&text, "thickness_m", "thickness_m:", "not a finite number");
    let text = edit("length_m: 0.5", "length_m: inf");
    assert_invalid(&text, "length_m", "    length_m:", "not a finite number");
    let text = edit("width_m: 0.133", "width_m: -0.133");
    assert_invalid(&text, "width_m", "width_m:", "negative");
    let text = edit("effective_edge_m: 0.4", "effective_edge_m: 0.6");
    assert_invalid(
        &text,
        "effective_edge_m",
        "effective_edge_m:",
        "out of range",
    );
    let text = edit("mass_kg: 0.154", "mass_kg: -0.154");
    assert_invalid(&text, "ballast.mass_kg", "mass_kg:", "negative");
    let text = edit(
        "size_m: (0.027, 0.027, 0.027)",
        "size_m: (0.027, 0.0, 0.027)",
    );
    assert_invalid(&text, "ballast.size_m", "size_m:", "out of range");
    let text = edit("Mass(0.419)", "Mass(-1.0)");
    assert_invalid(&text, "material", "material:", "negative");
    let text = edit("resolution_m: 0.0035", "resolution_m: 0.00001");
    assert_invalid(&text, "resolution_m", "resolution_m:", "out of range");
    let text = edit("Cog((0.0002, 0.011, 0.019))", "Cog((0.0002, inf, 0.019))");
    assert_invalid(&text, "ballast.placement", "placement:", "not a finite");
}

/// Parse errors carry the file and ron's line and column; the message names the field.
fn assert_parse(text: &str, needle: &str, words: &[&str]) {
    let e = load(text);
    let msg = e.to_string();
    let BoardError::Parse { path, line, .. } = &e else {
        panic!("expected a Parse error, got {e:?}");
    };
    assert_eq!(path, &PathBuf::from("boards/bad.ron"));
    assert_eq!(*line, line_of(text, needle), "{msg}");
    assert!(msg.starts_with(&format!("boards/bad.ron:{line}:")), "{msg}");
    for w in words {
        assert!(msg.contains(w), "no `{w}` in: {msg}");
    }
}

#[test]
fn unknown_fields_are_refused() {
    let text = edit(
        "    width_m: 0.133,\n",
        "    width_m: 0.133,\n    colour: \"red\",\n",
    );
    assert_parse(&text, "colour", &["colour"]);
    let text = edit(
        "nose: (angle_deg: 15.0, length_m: 0.05, bend_radius_m: 0.01)",
        "nose: (angle_deg: 15.0, length_m: 0.05, bend_radius_m: 0.01, rocker: 1.0)",
    );
    assert_parse(&text, "rocker", &["rocker"]);
}

#[test]
fn missing_fields_and_syntax_errors() {
    let text = edit("    thickness_m: 0.0012,\n", "");
    let msg = load(&text).to_string();
    assert!(msg.starts_with("boards/bad.ron:"), "{msg}");
    assert!(msg.contains("thickness_m"), "{msg}");
    let text = edit("width_m: 0.133,", "width_m: 0.133 0.2,");
    assert_parse(&text, "width_m", &[]);
    let text = edit("sidecut: Radius(0.6)", "sidecut: Elliptic(0.6)");
    assert_parse(&text, "Elliptic", &["Elliptic"]);
}

#[test]
fn a_missing_file_names_the_file() {
    let e = Board::from_file(Path::new("/nonexistent/dir/board.ron")).unwrap_err();
    assert!(matches!(e, BoardError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/dir/board.ron"), "{e}");
}

#[test]
fn garbage_never_panics() {
    let base = paper_text();
    // Truncations and byte edits of a valid file: always Ok or Err, never a panic.
    for cut in (0..base.len()).step_by(7) {
        let _ = Board::from_str_at(&base[..cut], Path::new("cut.ron"));
    }
    let digits = ["0", "-1", "1e308", "-0.0", "1e-300"];
    for (i, d) in digits.iter().enumerate() {
        for field in [
            "0.5", "0.133", "0.4", "15.0", "0.05", "0.01", "0.0012", "0.154",
        ] {
            let text = base.replace(field, d);
            let r = Board::from_str_at(&text, Path::new("x.ron"));
            if let Ok(b) = r {
                assert!(
                    b.mass.mass.is_finite() && b.volume_m3 > 0.0,
                    "case {i} {field}"
                );
            }
        }
    }
}

#[test]
fn a_mesh_too_fine_for_memory_is_refused() {
    let text = edit("length_m: 0.5", "length_m: 8.0")
        .replace("width_m: 0.133", "width_m: 1.5")
        .replace("resolution_m: 0.0035", "resolution_m: 0.0005");
    assert_invalid(&text, "resolution_m", "resolution_m:", "base cells");
}

#[test]
fn a_nearly_semicircular_sidecut_still_builds_a_bounded_mesh() {
    // Width close to the effective edge: the smallest valid radius is just above L_e/2,
    // the arc meets the contact points almost at right angles.
    let text = edit("sidecut: Radius(0.6)", "sidecut: Radius(0.2001)")
        .replace("width_m: 0.133", "width_m: 0.41");
    let b = Board::from_str_at(&text, Path::new("steep.ron")).unwrap();
    assert!(b.waist_width_m > 0.0);
    assert!(
        b.mesh.triangles.len() < 200_000,
        "{}",
        b.mesh.triangles.len()
    );
    for e in &b.edges {
        for w in e.windows(2) {
            assert!(w[0].distance(w[1]) <= 0.0035 * (1.0 + 1e-9));
        }
    }
}

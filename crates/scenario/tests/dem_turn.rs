//! On the reduced carving DEM bed (`scenarios/paper/*-dem-quick.ron`: the calibrated
//! poured bed on a rough base, 3,155 particles of Table 2's size), R600 turns toward its
//! loaded side more than the straight Rst.
//!
//! A single run's lateral offset cannot show it: the packing under the path pushes a
//! board sideways by tens of millimetres either way (docs/bed-study.md, "Why the turn can
//! drown in the packing"). So each board runs twice on the same bed, as built and with
//! its ballast mirrored across the centre line: the packing pushes both runs alike, the
//! turn that the loaded side causes changes sign, and half the difference of the two
//! offsets is that turn ("The turn toward the loaded side").

use std::path::{Path, PathBuf};

use carve_ride::{run, EndReason};
use carve_scenario::SnowModel;

/// The turn must exceed Rst's by more than the shipped recordings' largest 95 %
/// half-width of y at 0.8 s (1.9 mm, Rst's), so that it would show in a measurement.
const SMALLEST_GAP_M: f64 = 1.9e-3;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// y at 0.8 s (m) of `board`'s reduced DEM scenario, with its ballast as built or
/// mirrored; the bed is settled once into `cache` and shared by every run.
fn offset_at_report(board: &str, mirrored: bool, dir: &Path, cache: &Path) -> f64 {
    let path = root().join(format!("scenarios/paper/{board}-dem-quick.ron"));
    let mut s = carve_scenario::load(&path).unwrap();
    let file = path.parent().unwrap().join(&s.board);
    let mut spec = carve_board::Board::from_file(&file).unwrap().spec;
    if mirrored {
        spec = spec.with_ballast_mirrored();
    }
    let board_file = dir.join(format!("{board}-{mirrored}.ron"));
    std::fs::write(
        &board_file,
        ron::ser::to_string_pretty(&spec, Default::default()).unwrap(),
    )
    .unwrap();
    s.board = board_file;
    s.duration_s = 0.801;
    let SnowModel::Dem { bed, .. } = &mut s.snow else {
        panic!("{}: not a DEM scenario", path.display())
    };
    bed.cache_dir = cache.to_string_lossy().into_owned();
    let mut p = s.prepare(&path).unwrap();
    let r = run(&p.body, p.snow.as_mut(), &p.start, &p.config, &mut |_| {}).unwrap();
    assert_eq!(r.end_reason, EndReason::DurationReached, "{board}");
    let y = r.at_report.unwrap().state.origin.y;
    eprintln!(
        "{board}{}: y(0.8 s) = {:+.1} mm, max |edge| {:.2} deg",
        if mirrored { " mirrored" } else { "" },
        y * 1e3,
        r.max_abs_edge.to_degrees()
    );
    y
}

/// (turn toward the loaded side, packing's push), m.
fn turn(board: &str, dir: &Path, cache: &Path) -> (f64, f64) {
    let built = offset_at_report(board, false, dir, cache);
    let mirrored = offset_at_report(board, true, dir, cache);
    (0.5 * (built - mirrored), 0.5 * (built + mirrored))
}

/// Measured on this bed (seed 1): R600 +56.5 mm, Rst +7.5 mm. Over six pours
/// (`cargo xtask bed-study --quick --readings poured-rough-calibrated --seeds 1,2,3,4,5,6
/// --mirror`) R600 turns more than Rst on five: docs/bed-study.md gives the table.
#[test]
#[ignore = "over a minute on 2 cores (a bed settled, four runs of 0.8 s): in the long suite, cargo test -p carve-scenario --test dem_turn -- --ignored (tests/README.md)"]
fn on_the_reduced_carving_bed_r600_turns_toward_its_loaded_side_more_than_rst() {
    let dir = std::env::temp_dir().join(format!("carve-dem-turn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Under the build's own scratch folder, so that a developer's reruns reuse the bed.
    let cache = Path::new(env!("CARGO_TARGET_TMPDIR")).join("dem-turn-beds");
    let (r600, r600_push) = turn("r600", &dir, &cache);
    let (rst, rst_push) = turn("rst", &dir, &cache);
    eprintln!(
        "turn toward the loaded side at 0.8 s: R600 {:+.1} mm (packing's push {:+.1}), \
         Rst {:+.1} mm (push {:+.1})",
        r600 * 1e3,
        r600_push * 1e3,
        rst * 1e3,
        rst_push * 1e3
    );
    // R600 turns to the side its ballast loads, as it does on the spring model.
    assert!(r600 > SMALLEST_GAP_M, "R600 turns {r600:e} m");
    assert!(
        r600 - rst > SMALLEST_GAP_M,
        "R600 turns {r600:e} m, Rst {rst:e} m: the tighter sidecut must turn more"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

//! What the bed's test files share: a scratch folder and R600 on a bed.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use carve_bed::{BedSpec, DemSnow, SlopeGeometry};
use carve_board::Board;
use carve_dem::ContactParams;
use carve_ride::{RigidBody, RunConfig, SlopeBounds};

/// A fresh scratch folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("carve-bed-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Progress lines nobody reads.
pub fn quiet(_: &str) {}

/// The shipped R600 board (its contact mesh at 10 mm) on the bed of `spec`, cached in a
/// scratch folder named after `name`, and the board's rigid body.
pub fn r600_on(spec: &BedSpec, geom: &SlopeGeometry, name: &str) -> (DemSnow, RigidBody) {
    let dir = temp_dir(name);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/boards/r600.ron");
    let board = Board::from_file(&root).unwrap();
    let mut coarse = board.spec.clone();
    coarse.resolution_m = 0.01;
    let contact = Board::from_spec(coarse).unwrap();
    let snow = DemSnow::new(
        spec,
        geom,
        geom.gravity(),
        1e-5,
        &board,
        &contact,
        ContactParams::paper_board(),
        &dir,
        &mut quiet,
    )
    .unwrap();
    let body = RigidBody::new(board.mass.mass, board.mass.cog, board.mass.inertia).unwrap();
    (snow, body)
}

/// The run loop's settings for a board on `geom`: 10 µs steps, a sample every ms, the
/// slope's edges as bounds, the report at `report_time`.
pub fn run_config(geom: &SlopeGeometry, duration: f64, report_time: f64) -> RunConfig {
    RunConfig {
        dt: 1e-5,
        duration,
        output_interval: 1e-3,
        gravity: geom.gravity(),
        bounds: SlopeBounds {
            x_min: -geom.start_from_top_m,
            x_max: geom.length_m - geom.start_from_top_m,
            y_min: -geom.width_m / 2.0,
            y_max: geom.width_m / 2.0,
        },
        report_time,
        attack_min_speed: 0.01,
        progress_every: 1_000,
        effects: Default::default(),
    }
}

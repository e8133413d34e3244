//! What the bed's test files share: a scratch folder and R600 on a bed.

use std::path::{Path, PathBuf};

use carve_bed::{BedSpec, DemSnow, SlopeGeometry};
use carve_board::Board;
use carve_dem::ContactParams;
use carve_ride::RigidBody;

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

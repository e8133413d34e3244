//! No false alarm from a model-form difference of the size of a real measurement's:
//! the truth rides a board meshed at 8 mm instead of the base scenario's 10 mm (the
//! same board file otherwise), nothing concealed. The verdict must not be missing
//! physics, over two seeds.

mod common;

use carve_diagnose::Verdict;
use common::*;

#[test]
fn a_slightly_different_board_mesh_is_no_missing_physics() {
    let dir = temp("geometry");
    let base = truth_template(&dir, 1.0);
    let mut truth = base.clone();
    let text = std::fs::read_to_string(&base.board)
        .unwrap()
        .replace("resolution_m: 0.01", "resolution_m: 0.008");
    assert!(text.contains("resolution_m: 0.008"));
    let fine = dir.join("board-8mm.ron");
    std::fs::write(&fine, text).unwrap();
    truth.board = fine;
    for seed in [4, 5] {
        let (b, set) = case(&format!("geometry-{seed}"), &dir, &truth, &base, 5, seed);
        let d = diagnose(&b, &set, None);
        show(&d);
        assert_ne!(
            d.verdict,
            Verdict::MissingPhysics,
            "seed {seed}: {}",
            d.verdict_text
        );
    }
}

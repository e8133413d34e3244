//! Several boards at once on a chaotic DEM bed, with ensemble runs (`docs/diagnosis.md`,
//! "Several boards" and "Ensemble runs"): R600 and the straight Rst (10 mm meshes) on
//! the reduced poured bed of `tests/dem_ensemble.rs` (660 particles of 10 mm poured on
//! a friction plane, Table 2's μ_t; runs of 0.2 s), one packing for both boards.
//!
//! Recordings of a truth whose board–particle friction is 0.04 higher, four trials a
//! board, diagnosed from the base scenarios with the board friction as the one shared
//! candidate, every setting the mean of four seeded release draws per board. The
//! friction must be found as one value for both boards, within the stated tolerance,
//! carry over from one board to the other (held out by board), and its uncertainty must
//! hold both boards' ensemble noise. Measured: +0.04006 ± 0.00073 (the ensembles'
//! part 0.00038), held-out loss 39.03 -> 2.61 by trial and 3.38 by board, 64 runs,
//! 66 s on the 2-core machine; with three runs per board instead of four, +0.0346 ±
//! 0.0016 in 60 runs (the fit took more steps), and with one Gauss–Newton iteration the
//! first step fell short and the friction did not carry over between the boards.

mod common;

use std::path::Path;

use carve_diagnose::{Effect, Options, Verdict};
use carve_scenario::{Scenario, SnowModel};
use common::*;

/// Runs per setting and board.
const BOARD_MEMBERS: usize = 4;
/// Stated tolerance, a share of the truth: wider than the one-board case's 15 %
/// because each board averages four runs, not six.
const TOLERANCE: f64 = 0.2;

/// The poured base scenario on `board`'s coarse mesh (the bed is the same for both
/// boards: one settle, cached in `dir`).
fn base_for(dir: &Path, board: &str) -> Scenario {
    let mut s = poured_dem(dir, 0.2);
    s.board = coarse_mesh(dir, board, &format!("{board}-board.ron"));
    s
}

#[test]
#[ignore = "over a minute on 2 cores (64 runs): in the long suite, cargo test -p carve-diagnose --test dem_boards -- --ignored (tests/README.md)"]
fn a_shared_board_friction_is_found_over_two_boards_on_a_poured_bed() {
    let t0 = std::time::Instant::now();
    let dir = temp("dem-boards");
    let cases = board_cases(
        &dir,
        &["r600", "rst"],
        |board| base_for(&dir, board),
        |_, truth| {
            let SnowModel::Dem { board_contact, .. } = &mut truth.snow else {
                unreachable!()
            };
            board_contact.mu_static += BOARD_MU_TRUTH;
            board_contact.mu_dynamic += BOARD_MU_TRUTH;
        },
        4,
        5,
    );
    let mut opts = Options::new(&cases[0].scenario, &cases[0].recordings);
    opts.effects = vec![Effect::Friction];
    opts.max_effects = 1;
    opts.max_iterations = 2;
    opts.ensemble_runs = BOARD_MEMBERS;
    let d = carve_diagnose::diagnose_boards(&cases, &opts, &mut |l| eprintln!("{l}"))
        .expect("diagnose boards");
    assert_eq!(d.verdict, Verdict::MissingPhysics, "{}", d.verdict_text);
    let best = d.found().unwrap();
    let p = &best.parameters[0];
    eprintln!(
        "two boards on a poured bed: {:+.5} ± {:.5} (ensembles {:.5}), loss {:.3} -> {:.3}, \
         by board {:.3} (p {:.1e}); {} runs, {:.1} s",
        p.change,
        p.change_se,
        p.change_se_ensemble,
        d.baseline_loss,
        best.heldout_loss,
        best.heldout_loss_by_board,
        best.p_value_by_board,
        d.simulations,
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(p.effect, Effect::Friction);
    assert!(p.board.is_none(), "the friction is shared: {p:?}");
    assert!(
        (p.change - BOARD_MU_TRUTH).abs() <= TOLERANCE * BOARD_MU_TRUTH,
        "shared friction {} for {BOARD_MU_TRUTH} (tolerance {:.0} %)",
        p.change,
        TOLERANCE * 100.0
    );
    // Fitted on one board, it predicts the other.
    assert!(
        best.p_value_by_board < opts.alpha,
        "{}",
        best.p_value_by_board
    );
    assert!(p.change_se_ensemble > 0.0 && p.change_se >= p.change_se_ensemble);
    assert_eq!(d.simulations % BOARD_MEMBERS, 0, "{}", d.simulations);
}

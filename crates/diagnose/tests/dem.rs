//! The proof on a reduced DEM bed: a board–particle friction set wrong is concealed in
//! the truth; diagnose, given the base DEM scenario and the recordings, must find it
//! against drag, recover it and shrink the error.
//!
//! What a DEM run costs is its steps times the awake particles near the board (the
//! others sleep): a shorter run alone barely helps. So the bed is the reduced one of
//! `common::reduced_dem` (a monolayer of 660 particles of 10 mm radius, about half as
//! many under the board as of 7 mm, on a 0.3 × 0.85 m strip, which allows a step of
//! 2e-5 s instead of 1e-5 s; the board meets the bed through a 20 mm contact mesh) and
//! the runs last 0.3 s. A run takes about 3 s instead of 8–19 s. Forward selection is
//! off (one effect at most) and two candidates compete: 16 DEM runs in all (4
//! synthesised trials, the base, 11 of the diagnosis).

mod common;

use carve_diagnose::{Effect, Options};
use carve_scenario::SnowModel;
use common::*;

/// The concealed change of the board–particle friction (static and dynamic).
const TRUTH_DELTA_MU: f64 = 0.03;
/// Stated tolerance: the recovered change within 10 % of the truth.
const REL_TOL: f64 = 0.10;
/// Stated tolerance: the board-centre RMSE falls at least this many times.
const RMSE_FACTOR: f64 = 3.0;

#[test]
fn friction_set_wrong_is_found_on_a_reduced_dem_bed() {
    let t0 = std::time::Instant::now();
    let dir = temp("dem");
    let base = reduced_dem(&dir, 0.3);
    let mut truth = base.clone();
    let SnowModel::Dem { board_contact, .. } = &mut truth.snow else {
        unreachable!()
    };
    board_contact.mu_static += TRUTH_DELTA_MU;
    board_contact.mu_dynamic += TRUTH_DELTA_MU;
    let (b, set) = case("dem", &dir, &truth, &base, 4, 5);
    let mut opts = Options::new(&b, &set);
    opts.effects = vec![Effect::Friction, Effect::Drag];
    opts.pairs_from_top = 0;
    opts.max_effects = 1;
    opts.max_iterations = 3;
    let d = carve_diagnose::diagnose(&opts, &mut |l| eprintln!("{l}")).expect("diagnose");
    assert_eq!(d.model, "dem");
    assert_found(&d, Effect::Friction, TRUTH_DELTA_MU, REL_TOL, RMSE_FACTOR);
    // Drag competed and lost: a friction change is not taken for drag.
    let drag = d
        .candidates
        .iter()
        .find(|c| c.effects == [Effect::Drag])
        .expect("drag was refined");
    assert!(!drag.significant || drag.score > d.candidates[0].score);
    eprintln!(
        "dem proof: {} diagnosis simulations, {:.1} s in all",
        d.simulations,
        t0.elapsed().as_secs_f64()
    );
}

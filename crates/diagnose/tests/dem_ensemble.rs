//! A diagnosis of a chaotic DEM bed with ensemble runs (`Options::ensemble_runs`;
//! `docs/diagnosis.md`, "Ensemble runs"), on the reduced poured bed of
//! `tests/dem_friction.rs` (660 particles of 10 mm poured on a friction plane, Table
//! 2's μ_t; runs of 0.2 s).
//!
//! Recordings of a truth whose board–particle friction is 0.04 higher, on the base's
//! packing, diagnosed from the base scenario with the board friction as the
//! candidate:
//!
//! - with one nominal run per setting, the fit lands far from the truth (measured
//!   +0.0063 ± 0.0008 against +0.04, a residual held-out loss of 22): one run's
//!   response jumps with every change of the friction, so the diagnosis must say that
//!   the value is not to be trusted and point to the ensemble;
//! - with the mean of eight runs from the same seeded release draws for every setting,
//!   whose response falls steadily with the friction (the board centre's X at 0.2 s
//!   moved by +5.5, +1.7, 0, −4.9, −5.7 mm for −0.04, −0.02, 0, +0.02, +0.04, each mean
//!   ± 0.6–0.9 mm), the friction is found and recovered within the stated tolerance
//!   (measured +0.0376).
//!
//! The nominal leg is `tests/dem_nominal.rs` (its own binary, so that the two never
//! share the cores). About 35–45 s on the 2-core machine.

mod common;

use carve_diagnose::{Effect, Verdict};
use common::*;

#[test]
fn an_ensemble_recovers_the_board_friction_on_a_poured_bed() {
    let dir = temp("dem-ensemble");
    let (base, set) = board_friction_case(&dir);
    let runs = dir.join("runs");
    let d = diagnose_friction(&base, &set, MEMBERS, 2, Some(&runs));
    assert_eq!(d.verdict, Verdict::MissingPhysics, "{}", d.verdict_text);
    let best = d.found().unwrap();
    assert_eq!(best.effects, vec![Effect::Friction]);
    let got = best.parameters[0].change;
    assert!(
        (got - BOARD_MU_TRUTH).abs() <= BOARD_MU_TOLERANCE * BOARD_MU_TRUTH,
        "recovered {got}, truth {BOARD_MU_TRUTH}"
    );
    // Measured: 51.6 -> 3.2 (the base's board runs 4.9 mm ahead at 0.2 s).
    assert!(best.improvement > 0.8, "{}", best.improvement);
    // Every setting ran the whole ensemble.
    assert_eq!(d.simulations % MEMBERS, 0, "{}", d.simulations);
    // A residual loss is not called physics outside the catalogue with an ensemble,
    // and the uncertainty holds the ensemble's own noise.
    assert!(
        !d.verdict_text.contains("outside the catalogue"),
        "{}",
        d.verdict_text
    );
    assert!(
        d.verdict_text
            .contains("the ensemble's own noise (a jackknife over its 6 runs"),
        "{}",
        d.verdict_text
    );
    let p = &best.parameters[0];
    eprintln!(
        "s.e.: trials {:.5}, ensemble {:.5}, reported {:.5}; the truth {:.2} s.e. away",
        p.change_se_jackknife,
        p.change_se_ensemble,
        p.change_se,
        (got - BOARD_MU_TRUTH).abs() / p.change_se
    );
    assert!(p.change_se_ensemble > 0.0, "{p:?}");
    // The truth within 2 s.e. (measured 1.4; 4.6 with the trials' scatter alone).
    assert!(
        (got - BOARD_MU_TRUTH).abs() <= 2.0 * p.change_se,
        "{got} ± {}",
        p.change_se
    );
    // Each member is a run of the run cache: a re-run simulates nothing and reads the
    // same diagnosis back, its ensemble uncertainty included.
    let again = diagnose_friction(&base, &set, MEMBERS, 2, Some(&runs));
    assert_eq!((again.simulated, again.simulations), (0, d.simulations));
    assert_eq!(again.verdict_text, d.verdict_text);
    let md = carve_diagnose::report::markdown(&d);
    assert!(md.contains("the mean of 6 runs"), "{md}");
    let json = serde_json::to_value(&d).unwrap();
    assert_eq!(json["options"]["ensemble_runs"], MEMBERS);
}

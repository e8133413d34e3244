//! The ensemble proof case of `tests/dem_ensemble.rs` diagnosed with one nominal run
//! per setting, as a user would without `--ensemble`: a board friction 0.04 higher
//! than the base's, on a reduced poured bed. Measured: the fit lands at +0.0063 ±
//! 0.0008 with a residual held-out loss of 22 (30.5 before), because one run's
//! response jumps with every change of the friction (its departure from the
//! sensitivity's straight line is 1.99). The diagnosis must not pass that residual off
//! as physics outside the catalogue: it says the value is not to be trusted, names the
//! chaos and points to the ensemble. About 40 s.

mod common;

use carve_diagnose::Effect;
use common::*;

#[test]
fn one_nominal_run_per_setting_is_said_not_to_be_trusted_on_a_poured_bed() {
    let dir = temp("dem-ensemble-nominal");
    let (base, set) = board_friction_case(&dir);
    let d = diagnose_friction(&base, &set, 0, 1, None);
    // The case's premise, measured: the nominal fit names the friction but lands far
    // from the truth. Should it ever land close, the case no longer shows a fit that
    // cannot follow a chaotic bed, and must be rebuilt rather than pass unchecked.
    let best = d
        .found()
        .unwrap_or_else(|| panic!("the nominal fit names the friction: {}", d.verdict_text));
    let got = best.parameters[0].change;
    assert!(
        (got - BOARD_MU_TRUTH).abs() > BOARD_MU_TOLERANCE * BOARD_MU_TRUTH,
        "the nominal fit landed at {got}, within {} of the truth {BOARD_MU_TRUTH}",
        BOARD_MU_TOLERANCE * BOARD_MU_TRUTH
    );
    // It must not pass that value off, with its residual, as physics outside the
    // catalogue: the chaos is named and the ensemble advised.
    assert!(d.residual_mismatch, "{}", d.verdict_text);
    let friction = d
        .smoothness
        .iter()
        .find(|m| m.effect == Effect::Friction)
        .expect("the board friction's smoothness checked");
    assert!(!friction.smooth, "{friction:?}");
    assert!(
        d.verdict_text.contains("not to be trusted") && d.verdict_text.contains("--ensemble"),
        "{}",
        d.verdict_text
    );
    assert!(
        !d.verdict_text.contains("more physics is missing"),
        "{}",
        d.verdict_text
    );
}

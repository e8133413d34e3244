//! The search finds effects that show in different channel groups: a friction set
//! wrong (X and speed) and a plastic snow (sinkage, edge angle and Y), concealed
//! together, are found as the top pair, although the plastic term alone ranks far
//! below the X-like singles that pairs of the best three would be built from.

mod common;

use carve_diagnose::Effect;
use carve_scenario::SnowModel;
use common::*;

/// Tolerances: 15 % on each parameter; RMSE at least halved.
#[test]
fn a_pair_in_different_channel_groups_is_found_as_the_top_pair() {
    let dir = temp("pair-groups");
    let base = truth_template(&dir, 1.0);
    let mut truth = base.clone();
    if let SnowModel::LinearSpring {
        mu_b, hardness_pa, ..
    } = &mut truth.snow
    {
        *mu_b = 0.142;
        *hardness_pa = Some(1000.0);
    }
    let (b, set) = case("pair-groups", &dir, &truth, &base, 5, 11);
    let d = diagnose(&b, &set, None);
    show(&d);
    let best = found_set(&d, &[Effect::Friction, Effect::Plastic]);
    for p in &best.parameters {
        let truth = match p.effect {
            Effect::Friction => 0.02,
            _ => 1.0 / 1000.0,
        };
        assert!(
            (p.change - truth).abs() <= 0.15 * truth,
            "{}: {} against {truth}",
            p.effect.key(),
            p.change
        );
    }
    assert!(best.rmse_after * 2.0 <= best.rmse_before);
    // The plastic term alone is not among the three best singles: pairs of those would
    // have missed it.
    let singles: Vec<Effect> = d
        .candidates
        .iter()
        .filter(|c| c.effects.len() == 1)
        .map(|c| c.effects[0])
        .collect();
    let rank = singles.iter().position(|e| *e == Effect::Plastic).unwrap();
    eprintln!("plastic alone ranks {} among the singles", rank + 1);
    assert!(rank >= 3, "plastic alone ranks {}", rank + 1);
}

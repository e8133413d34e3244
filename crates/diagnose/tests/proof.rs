//! The proof of `carve diagnose` on the linear spring model: for each effect
//! of the catalogue, recordings synthesised with that effect concealed in the truth
//! scenario; diagnose sees only the base scenario and the recordings. It must rank the
//! effect first, recover its parameter and shrink the trajectory error. Without a
//! concealed effect it must find nothing, over several seeds; with two, both.

mod common;

use carve_diagnose::{Effect, Verdict};
use carve_scenario::{Drag, SnowModel, SpeedFriction};
use common::*;

const DURATION: f64 = 1.0;

fn spring(s: &mut carve_scenario::Scenario) -> (&mut f64, &mut f64, &mut Option<f64>) {
    match &mut s.snow {
        SnowModel::LinearSpring {
            mu_b,
            damping_n_s_per_m3,
            hardness_pa,
            ..
        } => (mu_b, damping_n_s_per_m3, hardness_pa),
        _ => panic!("the proof cases use the linear spring model"),
    }
}

/// Runs one case: `conceal` switches the effect on in the truth.
fn found(
    name: &str,
    effect: Effect,
    change: f64,
    tol: f64,
    factor: f64,
    conceal: impl Fn(&mut carve_scenario::Scenario),
) {
    let dir = temp(name);
    let base = truth_template(&dir, DURATION);
    let mut truth = base.clone();
    conceal(&mut truth);
    let (b, set) = case(name, &dir, &truth, &base, 5, 11);
    let d = diagnose(&b, &set, None);
    assert_found(&d, effect, change, tol, factor);
}

#[test]
fn drag_is_found() {
    found("drag", Effect::Drag, 0.02, 0.1, 5.0, |t| {
        t.effects.drag = Some(Drag {
            air_density_kg_m3: 1.2,
            cd_area_m2: 0.02,
        })
    });
}

#[test]
#[ignore = "over a minute on 2 cores beside the other proofs: in the long suite, cargo test -p carve-diagnose --test proof -- --ignored (tests/README.md)"]
fn speed_dependent_friction_is_found() {
    found(
        "speed-friction",
        Effect::SpeedFriction,
        0.03,
        0.1,
        5.0,
        |t| t.effects.speed_friction = Some(SpeedFriction { mu_per_m_s: 0.03 }),
    );
}

#[test]
fn friction_set_wrong_is_found() {
    found("friction", Effect::Friction, 0.02, 0.1, 5.0, |t| {
        *spring(t).0 = 0.142;
    });
}

#[test]
fn slope_angle_off_is_found() {
    found("slope", Effect::SlopeAngle, 0.5, 0.15, 5.0, |t| {
        t.slope.angle_deg = 23.5;
    });
}

#[test]
fn cog_offset_across_is_found() {
    found("cog-y", Effect::CogY, 0.003, 0.15, 2.0, |t| {
        t.effects.cog_shift_m[1] = 0.003;
    });
}

#[test]
fn cog_offset_along_is_found() {
    found("cog-x", Effect::CogX, 0.01, 0.15, 1.0, |t| {
        t.effects.cog_shift_m[0] = 0.01;
    });
}

#[test]
fn camera_time_offset_is_found() {
    found("time-offset", Effect::TimeOffset, 0.015, 0.1, 5.0, |t| {
        if let Some(s) = &mut t.sensor {
            s.camera_time_offset_s = 0.015;
        }
    });
}

#[test]
fn plastic_sinkage_is_found() {
    found("plastic", Effect::Plastic, 1.0 / 1000.0, 0.15, 2.0, |t| {
        *spring(t).2 = Some(1000.0);
    });
}

#[test]
fn snow_stiffness_is_found() {
    // Table 3's K is one value for one snow: a snow 30 % softer sinks the board deeper
    // and tilts it further under the ballast's offset.
    found("stiffness", Effect::Stiffness, -0.3, 0.15, 2.0, |t| {
        if let SnowModel::LinearSpring { k_n_per_m3, .. } = &mut t.snow {
            *k_n_per_m3 *= 0.7;
        }
    });
}

#[test]
fn snow_damping_is_found_on_a_dropped_board() {
    // A settled board slides without any bounce for damping to act on: drop it.
    let name = "damping";
    let dir = temp(name);
    let mut base = truth_template(&dir, DURATION);
    base.start.settle = false;
    let mut truth = base.clone();
    *spring(&mut truth).1 = 600.0;
    let (b, set) = case(name, &dir, &truth, &base, 5, 11);
    let d = diagnose(&b, &set, None);
    assert_found(&d, Effect::Damping, 600.0, 0.15, 1.0);
}

/// Nothing concealed: the recordings of seed `seed` get no verdict and no refit.
fn no_verdict_on_seed(seed: u64) {
    let dir = temp(&format!("none-{seed}"));
    let base = truth_template(&dir, DURATION);
    let (b, set) = case(&format!("none-{seed}"), &dir, &base, &base, 5, seed);
    let d = diagnose(&b, &set, None);
    show(&d);
    assert_eq!(d.verdict, Verdict::None, "seed {seed}: {}", d.verdict_text);
    assert!(d.refitted.is_none());
}

// One test per seed, so that none runs over a minute; the three together are the proof
// that a set with nothing concealed is not given a verdict by chance.
#[test]
#[ignore = "three seeds, 20-30 s each beside the other proofs: in the long suite, cargo test -p carve-diagnose --test proof -- --ignored (tests/README.md)"]
fn no_concealed_effect_gives_no_verdict_seed_1() {
    no_verdict_on_seed(1);
}

#[test]
#[ignore = "three seeds, 20-30 s each beside the other proofs: in the long suite (tests/README.md)"]
fn no_concealed_effect_gives_no_verdict_seed_2() {
    no_verdict_on_seed(2);
}

#[test]
#[ignore = "three seeds, 20-30 s each beside the other proofs: in the long suite (tests/README.md)"]
fn no_concealed_effect_gives_no_verdict_seed_3() {
    no_verdict_on_seed(3);
}

#[test]
fn two_concealed_effects_are_both_found() {
    let name = "two";
    let dir = temp(name);
    let base = truth_template(&dir, DURATION);
    let mut truth = base.clone();
    truth.effects.drag = Some(Drag {
        air_density_kg_m3: 1.2,
        cd_area_m2: 0.02,
    });
    truth.effects.cog_shift_m[1] = 0.003;
    let (b, set) = case(name, &dir, &truth, &base, 5, 11);
    let d = diagnose(&b, &set, None);
    show(&d);
    let best = d.found().expect("missing physics found");
    let mut e = best.effects.clone();
    e.sort();
    assert_eq!(
        e,
        vec![Effect::Drag, Effect::CogY],
        "ranked first: {}",
        best.name()
    );
    for p in &best.parameters {
        let truth = if p.effect == Effect::Drag {
            0.02
        } else {
            0.003
        };
        assert!(
            (p.change - truth).abs() < 0.15 * truth,
            "{}: {}",
            p.name,
            p.change
        );
    }
    assert!(best.rmse_after * 5.0 < best.rmse_before);
}

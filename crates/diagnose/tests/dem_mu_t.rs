//! The diagnosis of a chaotic bed on nominal runs, the particles' friction: recordings
//! from the reduced poured bed of `tests/dem_friction.rs` with μ_t concealed 0.08
//! lower, on the same packing. The runs are chaotic at the fit's step, so a fit to one
//! nominal run cannot follow μ_t; the diagnosis must then say so (the candidates' runs
//! are not smooth, the physics is not shown to lie outside the catalogue), and never
//! name a wrong value. (An ensemble does not help here: μ_t's response on this bed is
//! a threshold, `docs/diagnosis.md`, "Ensemble runs".) About 30–45 s; its own binary,
//! so that it never shares the cores with the friction tests' bed counts.

mod common;

use carve_diagnose::channels::Channel;
use carve_diagnose::{Effect, Options, Verdict};
use carve_scenario::SnowModel;
use common::*;

/// The concealed change of μ_t (0.12 → 0.04), on the base's packing.
const TRUTH_MU_T_CHANGE: f64 = -0.08;

#[test]
fn a_chaotic_bed_is_said_to_be_beyond_the_fit_not_outside_the_catalogue() {
    let dir = temp("dem-friction-diagnose");
    let base = poured_dem(&dir, 0.2);
    let mut truth = base.clone();
    let SnowModel::Dem { bed, .. } = &mut truth.snow else {
        unreachable!()
    };
    // Set here rather than through the catalogue, so that a catalogue writing the
    // wrong field fits a model the truth is not.
    bed.ride_friction = Some(carve_bed::RideFriction {
        mu_static: Some(bed.particle_contact.mu_static + TRUTH_MU_T_CHANGE),
        mu_dynamic: Some(bed.particle_contact.mu_dynamic + TRUTH_MU_T_CHANGE),
        ..Default::default()
    });
    let (b, set) = case("mu-t", &dir, &truth, &base, 4, 5);
    let mut opts = Options::new(&b, &set);
    // One candidate, one Gauss–Newton iteration and 0.2 s runs, to keep the test near
    // 30 s (at 0.3 s with the board–particle friction beside it and the default
    // search, 40 runs and 92 s, both departed by about 2: 2.10 and 1.87).
    opts.effects = vec![Effect::ParticleFriction];
    opts.pairs_from_top = 0;
    opts.max_effects = 1;
    opts.max_iterations = 1;
    let d = carve_diagnose::diagnose(&opts, &mut |l| eprintln!("{l}")).expect("diagnose");
    show(&d);
    // The location reads the truth's direction right: a bed that slides more easily
    // lets the board sink deeper, so the base's board sits higher.
    let z = d.located.iter().find(|l| l.channel == Channel::Z).unwrap();
    assert!(z.first_exit_s.is_some(), "{}", z.words);
    assert!(z.words.contains("higher"), "{}", z.words);
    match d.verdict {
        // A fit that could follow it must find the truth (stated tolerance 30 %).
        Verdict::MissingPhysics => {
            let best = d.found().unwrap();
            assert_eq!(best.effects, vec![Effect::ParticleFriction]);
            let got = best.parameters[0].change;
            assert!(
                (got - TRUTH_MU_T_CHANGE).abs() <= 0.3 * TRUTH_MU_T_CHANGE.abs(),
                "recovered {got}, truth {TRUTH_MU_T_CHANGE}"
            );
        }
        Verdict::Unexplained => {
            // Measured: departures of about 1 for both candidates.
            let mu_t = d
                .smoothness
                .iter()
                .find(|m| m.effect == Effect::ParticleFriction)
                .expect("particle_friction checked");
            assert!(!mu_t.smooth, "{mu_t:?}");
            assert!(d.verdict_text.contains("chaotic"), "{}", d.verdict_text);
            assert!(
                !d.verdict_text.contains("lies outside the catalogue"),
                "{}",
                d.verdict_text
            );
            // report.md carries the check as a table, report.json as `smoothness`.
            let md = carve_diagnose::report::markdown(&d);
            assert!(md.contains("## Are the candidates' runs smooth?"), "{md}");
            assert!(
                md.contains("| particle_friction |") && md.contains("| no |"),
                "{md}"
            );
            let json = serde_json::to_value(&d).unwrap();
            assert_eq!(json["smoothness"][0]["effect"], "particle_friction");
            assert_eq!(json["smoothness"][0]["smooth"], false);
        }
        v => panic!("verdict {v:?}: {}", d.verdict_text),
    }
}

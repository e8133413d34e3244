//! The DEM bed's frictions as diagnosis candidates ride the base's settled packing
//! (`carve_bed::RideFriction`; `docs/diagnosis.md`, "The DEM bed's own physics"), on a
//! reduced *poured* bed, where the board moves particles (on the monolayer of
//! `tests/dem_bed.rs` nothing moves and the frictions act on nothing).
//!
//! What the test shows: every friction value rides the one settled bed (settled once,
//! read back from the cache for each run); the particles' friction has the trend the
//! physics gives, beyond the runs' chaos (a bed whose particles slide more easily lets
//! the board sink deeper); and under the paper's literal rolling law the rolling
//! resistance changes no bit of a run, for any factor the catalogue allows, because
//! the threshold μ_r r F_n stays above the largest tangential torque μ_t r F_n.
//! About 11 s on the 2-core machine.
//!
//! And what the diagnosis makes of it: recordings from the same packing with μ_t
//! concealed 0.08 lower. The runs are chaotic at the fit's step, so a fit to one
//! nominal run cannot follow μ_t; the diagnosis must then say so (the candidates'
//! runs are not smooth, the physics is not shown to lie outside the catalogue), and
//! never name a wrong value. About 30 s.

mod common;

use std::sync::Mutex;

use carve_diagnose::channels::{Channel, ObserveOptions, Series};
use carve_diagnose::sim::Simulator;
use carve_diagnose::{Effect, Options, Verdict};
use carve_scenario::SnowModel;
use common::*;

/// The tests here count the beds this process settles (`carve_bed::bed_counts`, which
/// is process-wide): they take `SERIAL` so that they never run at the same time.
static SERIAL: Mutex<()> = Mutex::new(());

/// The run's length, s: long enough for the board to settle into the poured bed and
/// plough (its sinkage at 0.3 s differs by 14 mm between the two frictions below).
const DURATION: f64 = 0.3;
/// The particle-friction change tried each way (μ_t = 0.12 ± 0.1).
const CHANGE: f64 = 0.1;
/// Stated margin: at μ_t − 0.1 the board's sinkage and its path down the slope at
/// 0.3 s are at least this much below those at μ_t + 0.1, m. Measured: 14.4 mm (Z) and
/// 18.9 mm (X); the runs' chaos (the spread of runs with changes of ±0.01 to ±0.04)
/// is about 2 mm in Z and 3 mm in X.
const MARGIN_M: f64 = 0.005;

/// The reduced bed of `tests/dem.rs` poured instead of laid as a crystal: about two
/// thirds of the slope covered by the first layer, a second layer over its voids.
fn poured(dir: &std::path::Path, duration: f64) -> carve_scenario::Scenario {
    let mut base = reduced_dem(dir, duration);
    let SnowModel::Dem { bed, .. } = &mut base.snow else {
        unreachable!()
    };
    bed.layout = carve_bed::Layout::Poured { seed: 1 };
    bed.settle_max_s = 2.0;
    base
}

#[test]
fn bed_frictions_ride_one_settled_bed_with_the_physics_trend() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp("dem-friction");
    let base = poured(&dir, DURATION);
    let path = dir.join("base.ron");
    write(&base, &path);
    let rig = proof_rig();
    let grid = carve_diagnose::channels::grid(0.05, DURATION);
    let sim = Simulator::new(base, &path, grid, ObserveOptions::default(), rig);
    let c0 = carve_bed::bed_counts();
    let b = sim.eval(&[]).expect("the base run");
    let settings = [
        vec![(Effect::ParticleFriction, -CHANGE)],
        vec![(Effect::ParticleFriction, CHANGE)],
        vec![(Effect::BaseFriction, 0.1)],
        vec![(Effect::RollingResistance, -0.9)],
        vec![(Effect::RollingResistance, 1.0)],
    ];
    let runs: Vec<Series> = sim
        .eval_many(&settings)
        .unwrap()
        .into_iter()
        .map(|s| (*s.expect("every run of the test finishes")).clone())
        .collect();
    let c1 = carve_bed::bed_counts();
    // One settle, the base run's; each of the five friction runs read it back.
    assert_eq!(c1.settled - c0.settled, 1);
    assert_eq!(c1.from_cache - c0.from_cache, settings.len());

    let end = |s: &Series, c: Channel| s.channel(c)[s.grid.len() - 1];
    let (low, high) = (&runs[0], &runs[1]);
    for c in [Channel::X, Channel::Y, Channel::Z, Channel::Edge] {
        eprintln!(
            "{c:?} at {DURATION} s: base {:+.5e}, mu_t -{CHANGE} {:+.5e}, mu_t +{CHANGE} {:+.5e}, base mu +0.1 {:+.5e}",
            end(&b, c),
            end(low, c),
            end(high, c),
            end(&runs[2], c)
        );
    }
    assert!(
        end(low, Channel::Z) < end(high, Channel::Z) - MARGIN_M,
        "a bed of lower friction lets the board sink deeper"
    );
    assert!(
        end(low, Channel::X) < end(high, Channel::X) - MARGIN_M,
        "and holds it back more as it ploughs"
    );
    // Under eq. (3)-(4) with mu_r = 28.6 x (0.1 .. 2) > mu_t: not one particle turns,
    // whatever the factor, so every channel is the base run's to the bit.
    // (Compared as bits: a channel with no value at a time, such as the speed before
    // the camera has frames to fit, is NaN.)
    let bits = |s: &Series| -> Vec<Vec<u64>> {
        s.values
            .iter()
            .map(|v| v.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    for r in &runs[3..] {
        assert_eq!(bits(r), bits(&b), "rolling resistance changed a run");
    }
}

/// The concealed change of μ_t (0.12 → 0.04), on the base's packing.
const TRUTH_MU_T_CHANGE: f64 = -0.08;

#[test]
fn a_chaotic_bed_is_said_to_be_beyond_the_fit_not_outside_the_catalogue() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp("dem-friction-diagnose");
    let base = poured(&dir, 0.2);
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
    for m in &d.smoothness {
        eprintln!(
            "smoothness {}: departure {:.3}",
            m.effect.key(),
            m.departure
        );
    }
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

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
//! What the diagnosis makes of it is in `tests/dem_mu_t.rs`.

mod common;

use carve_diagnose::channels::{Channel, ObserveOptions, Series};
use carve_diagnose::sim::Simulator;
use carve_diagnose::Effect;
use common::*;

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

#[test]
fn bed_frictions_ride_one_settled_bed_with_the_physics_trend() {
    let dir = temp("dem-friction");
    let base = poured_dem(&dir, DURATION);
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

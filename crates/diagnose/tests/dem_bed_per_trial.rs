//! A DEM truth whose trials each pour their own bed (`scatter.bed_per_trial`): what
//! `carve synth` records and what a run with such a trial's draw rides, on the reduced
//! poured bed of `tests/dem_friction.rs` (660 particles of 10 mm), runs of 0.05 s.
//!
//! With no start, heading or ballast scatter, two trials on one bed are the same run bit
//! for bit, so any difference between two trials on their own beds is the bed's. Trial 1
//! rides the scenario's own pour: its file is the same bytes either way.
//!
//! About 15 s on the 2-core machine (two beds settled, six short runs).

mod common;

use carve_harness::runcache::run_key;
use carve_harness::stats::Rng;
use carve_harness::synth::{prepare_for_draw, run_prepared, synthesise, Draw};
use carve_scenario::Scenario;
use common::*;

const DURATION: f64 = 0.05;

/// The reduced poured truth with the start, heading and ballast scatter off.
fn still_truth(dir: &std::path::Path, per_trial: bool) -> Scenario {
    let mut s = poured_dem(dir, DURATION);
    let scatter = s.scatter.as_mut().expect("the proof rig's scatter");
    scatter.position_m = 0.0;
    scatter.heading_deg = 0.0;
    scatter.ballast_angle_deg = 0.0;
    scatter.bed_per_trial = per_trial;
    s
}

fn trial_bytes(set: &std::path::Path, k: usize) -> Vec<u8> {
    std::fs::read(set.join(format!("trial-{k}.csv"))).unwrap()
}

#[test]
fn each_trial_rides_its_own_pour_and_trial_one_the_scenarios() {
    let dir = temp("dem-bed-per-trial");
    let mut paths = Vec::new();
    for (name, per_trial) in [("one-bed", false), ("own-beds", true)] {
        let truth = still_truth(&dir, per_trial);
        assert_eq!(truth.bed_seed(), Some(1));
        let path = dir.join(format!("{name}.ron"));
        write(&truth, &path);
        let out = dir.join(name);
        std::fs::create_dir_all(&out).unwrap();
        let summary = synthesise(&path, 2, 3, &out).unwrap();
        let seeds: Vec<Option<u64>> = summary
            .meta
            .synthetic
            .as_ref()
            .unwrap()
            .draws
            .iter()
            .map(|v| Draw::from_json(v).unwrap().bed_seed)
            .collect();
        let expected = if per_trial {
            vec![Some(1), Some(2)]
        } else {
            vec![None, None]
        };
        assert_eq!(seeds, expected, "{name}");
        let (a, b) = (summary.end_positions[0], summary.end_positions[1]);
        if per_trial {
            assert!(
                (a - b).length() > 1e-7,
                "{name}: {a} and {b}: the beds differ"
            );
        } else {
            assert_eq!(a, b, "{name}: one bed, one start: the same run");
        }
        paths.push((path, out));
    }
    // Trial 1 rides the scenario's own pour either way: the same draw, the same bytes.
    assert_eq!(trial_bytes(&paths[0].1, 1), trial_bytes(&paths[1].1, 1));
    assert_ne!(trial_bytes(&paths[1].1, 1), trial_bytes(&paths[1].1, 2));

    // A run with a trial's draw rides that trial's bed, and the run cache keys it so: the
    // scenario's own seed is the scenario's run, another seed another run.
    let path = &paths[0].0;
    let mut rng = Rng::new(9);
    let still = carve_scenario::load(path).unwrap().scatter.unwrap();
    let plain = Draw::new(&mut rng, &still, &Default::default());
    let own_bed = Draw {
        bed_seed: Some(1),
        ..plain
    };
    let other_bed = Draw {
        bed_seed: Some(2),
        ..plain
    };
    assert_eq!(run_key(path, Some(&plain)), run_key(path, Some(&own_bed)));
    assert_ne!(
        run_key(path, Some(&own_bed)),
        run_key(path, Some(&other_bed))
    );
    let end = |d: &Draw| {
        let mut p = prepare_for_draw(path, Some(d)).unwrap();
        run_prepared(&mut p)
            .unwrap()
            .samples
            .last()
            .unwrap()
            .state
            .origin
    };
    assert_eq!(end(&plain), end(&own_bed));
    assert_ne!(end(&own_bed), end(&other_bed));
    // On the spring snow a bed seed has nothing to change: the same key.
    let spring = root().join("scenarios/paper/r600-spring.ron");
    assert_eq!(
        run_key(&spring, Some(&plain)),
        run_key(&spring, Some(&other_bed))
    );
}

//! The run cache on disk: a second diagnosis of the same case takes every forward run
//! from the cache (none simulated) and gives the identical report; a run without the
//! cache, on one thread instead of the default pool's, gives it too; a base scenario
//! changed in one field misses the cache.

mod common;

use carve_diagnose::{Effect, Options};
use carve_scenario::{Drag, SnowModel};
use common::*;

#[test]
fn a_second_diagnosis_reuses_every_run_and_reports_the_same() {
    let dir = temp("runcache");
    let base = truth_template(&dir, 0.6);
    let mut truth = base.clone();
    truth.effects.drag = Some(Drag {
        air_density_kg_m3: 1.2,
        cd_area_m2: 0.02,
    });
    let (b, set) = case("runcache", &dir, &truth, &base, 4, 3);
    let mut opts = Options::new(&b, &set);
    opts.effects = vec![Effect::Drag, Effect::Friction, Effect::CogY];
    opts.run_cache = Some(dir.join("runs"));
    let report = |o: &Options| {
        let t0 = std::time::Instant::now();
        let d = carve_diagnose::diagnose(o, &mut |_| {}).expect("diagnose");
        let s = t0.elapsed().as_secs_f64();
        eprintln!(
            "{} runs, {} simulated, {s:.2} s: {}",
            d.simulations, d.simulated, d.verdict_text
        );
        (
            d.simulated,
            d.simulations,
            serde_json::to_string(&d).unwrap(),
            d.failed_runs.len(),
        )
    };
    let (sim1, runs1, first, failed) = report(&opts);
    assert!(
        sim1 > 10 && sim1 == runs1,
        "first: {sim1} of {runs1} simulated"
    );
    let files = std::fs::read_dir(dir.join("runs")).unwrap().count();
    assert_eq!(files, runs1 + failed, "one cache file per run");
    let (sim2, runs2, second, _) = report(&opts);
    assert_eq!(sim2, 0, "the second diagnosis simulated {sim2} runs");
    assert_eq!(runs2, runs1);
    assert_eq!(first, second, "report.json differs on the cached re-run");
    let mut off = opts.clone();
    off.run_cache = None;
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    assert!(rayon::current_num_threads() >= 2 || std::env::var("RAYON_NUM_THREADS").is_ok());
    let (sim3, _, third, _) = one.install(|| report(&off));
    assert_eq!(sim3, runs1);
    // The options (and so report.json) name the cache folder; otherwise the same.
    let strip = |s: &str| {
        let mut v: serde_json::Value = serde_json::from_str(s).unwrap();
        v["options"]["run_cache"] = serde_json::Value::Null;
        v
    };
    assert_eq!(
        strip(&first),
        strip(&third),
        "the cache or the thread count changed a result"
    );

    // One field of the base scenario changed: its runs are other runs.
    let mut other = base.clone();
    other.sensor = None;
    other.scatter = None;
    if let SnowModel::LinearSpring { mu_b, .. } = &mut other.snow {
        *mu_b += 0.001;
    }
    let p = dir.join("other-base.ron");
    write(&other, &p);
    let mut o = opts.clone();
    o.scenario = p;
    let (sim4, runs4, _, _) = report(&o);
    assert_eq!(sim4, runs4, "a changed scenario was served from the cache");
}

/// A failed candidate run is cached with its reason: a second simulator reports the same
/// failure without simulating, and neither counts it as a run (the report's
/// `simulations` is then the same cold and warm).
#[test]
fn a_failed_run_is_cached_with_its_reason() {
    use carve_diagnose::channels::{grid, ObserveOptions, Rig};
    use carve_diagnose::sim::Simulator;
    let dir = temp("runcache-failed");
    let s = truth_template(&dir, 0.3);
    let path = dir.join("base.ron");
    write(&s, &path);
    let sim = || {
        Simulator::new(
            s.clone(),
            &path,
            grid(0.01, 0.3),
            ObserveOptions::default(),
            Rig {
                camera_rate_hz: 100.0,
                imu_rate_hz: 200.0,
                accelerometer: true,
            },
        )
        .with_run_cache(&dir.join("runs"))
    };
    // Damping at its upper bound takes the spring model past the scenario's step.
    let setting = [(Effect::Damping, 2.0e4)];
    let cold = sim();
    assert!(
        cold.try_eval(&setting).unwrap().is_none(),
        "the run should fail"
    );
    assert_eq!((cold.simulated(), cold.runs()), (0, 0));
    let why = cold.failures();
    assert_eq!(why.len(), 1);
    assert!(why[0].contains("stable step"), "{why:?}");
    let warm = sim();
    assert!(warm.try_eval(&setting).unwrap().is_none());
    assert_eq!((warm.simulated(), warm.runs()), (0, 0));
    assert_eq!(warm.failures(), why);
    // A run that works is counted once, and taken from the disk the second time.
    assert!(cold.try_eval(&[(Effect::Drag, 0.01)]).unwrap().is_some());
    assert_eq!((cold.simulated(), cold.runs()), (1, 1));
    assert!(warm.try_eval(&[(Effect::Drag, 0.01)]).unwrap().is_some());
    assert_eq!((warm.simulated(), warm.runs()), (0, 1));
}

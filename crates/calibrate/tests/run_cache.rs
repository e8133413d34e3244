//! The calibration's run cache on disk, on the quick container
//! (`scenarios/calibration/quick.ron`): a second calibration takes every seed's pile
//! from the cache (none simulated) and finds the same material with the same
//! evaluations; a changed material or test field misses the cache, a changed
//! measurement does not (the angle is measured again from the cached pile).

use std::path::{Path, PathBuf};

use carve_calibrate::runcache::run_key;
use carve_calibrate::{
    calibrate_with, run_seeds_with, write_outputs, Calibration, FreeParam, Param, Runs,
};

fn quick() -> Calibration {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/calibration/quick.ron");
    Calibration::load(&p).expect("quick.ron loads")
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("carve-calibrate-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `v` with every `wall_s` key removed (the times of this calibration's evaluations).
fn without_walls(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.remove("wall_s");
            m.values_mut().for_each(without_walls);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(without_walls),
        _ => {}
    }
}

#[test]
fn a_second_calibration_simulates_nothing_and_finds_the_same() {
    let dir = temp("runcache");
    let cache = dir.join("runs");
    let mut cal = quick();
    cal.free = vec![FreeParam {
        param: Param::MuT,
        lo: 0.1,
        hi: 0.6,
    }];
    // Both bounds and one bisection point: three evaluations of quick.ron's two seeds.
    cal.tolerance_deg = 1e-3;
    cal.max_evaluations = 3;
    let calibrate = |out: &str| {
        let runs = Runs::new(Some(&cache));
        let t0 = std::time::Instant::now();
        let res = calibrate_with(&cal, 25.0, &runs, |_, _| {}).unwrap();
        let wall = t0.elapsed().as_secs_f64();
        eprintln!(
            "{} simulated, {} from the cache, {wall:.2} s: {}",
            runs.simulated(),
            runs.from_cache(),
            res.stop_reason
        );
        let out = dir.join(out);
        write_outputs(&cal, "quick.ron", &res, &out.join("snow.ron"), &out, wall).unwrap();
        let mut json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
        without_walls(&mut json);
        let material = std::fs::read(out.join("snow.ron")).unwrap();
        (runs.simulated(), runs.from_cache(), json, material)
    };
    let (sim1, hit1, cold, m1) = calibrate("cold");
    assert_eq!((sim1, hit1), (6, 0), "three evaluations of two seeds");
    assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 6);
    let (sim2, hit2, warm, m2) = calibrate("warm");
    assert_eq!((sim2, hit2), (0, 6), "the second calibration simulated");
    assert_eq!(
        cold, warm,
        "report.json differs on the cached re-run (wall times aside)"
    );
    assert_eq!(m1, m2, "the material file differs");

    // A fixed material field changed: other piles.
    let test = {
        let mut t = cal.test.clone();
        t.seeds = vec![1];
        t
    };
    let mut stiffer = cal.start;
    stiffer.k_n += 1.0;
    let runs = Runs::new(Some(&cache));
    run_seeds_with(&test, &stiffer, &runs).unwrap();
    assert_eq!((runs.simulated(), runs.from_cache()), (1, 0), "material");
    // A geometry field of the test changed: another pile.
    let mut wider = test.clone();
    wider.fill.gap += 0.01;
    let runs = Runs::new(Some(&cache));
    run_seeds_with(&wider, &stiffer, &runs).unwrap();
    assert_eq!((runs.simulated(), runs.from_cache()), (1, 0), "geometry");
    // The measurement changed: the same pile, measured again.
    let mut banded = test.clone();
    banded.measure.hi_fraction = 0.7;
    let runs = Runs::new(Some(&cache));
    let a = run_seeds_with(&test, &stiffer, &runs).unwrap();
    let b = run_seeds_with(&banded, &stiffer, &runs).unwrap();
    assert_eq!((runs.simulated(), runs.from_cache()), (0, 2), "measure");
    assert_eq!(a.runs[0].positions, b.runs[0].positions);
    assert_ne!(a.runs[0].fit.band_m, b.runs[0].fit.band_m);
    let _ = std::fs::remove_dir_all(&dir);
}

/// What the key holds, without a run.
#[test]
fn the_key_holds_the_seed_the_material_and_the_pile_s_test() {
    let cal = quick();
    let (t, m) = (&cal.test, &cal.start);
    let k = run_key(t, m, 1);
    assert_ne!(k, run_key(t, m, 2), "seed");
    let mut m2 = *m;
    m2.mu_roll += 1e-9;
    assert_ne!(k, run_key(t, &m2, 1), "material");
    let mut m3 = *m;
    m3.law.tangential = match m.law.tangential {
        carve_dem::TangentialModel::HistorySpringCap => carve_dem::TangentialModel::HistoryTotalCap,
        _ => carve_dem::TangentialModel::HistorySpringCap,
    };
    assert_ne!(k, run_key(t, &m3, 1), "the contact law");
    let changes: [fn(&mut carve_calibrate::AngleTest); 7] = [
        |t| t.container.depth_m += 1e-6,
        |t| t.plate.speed_m_s *= 2.0,
        |t| t.boundaries.wall_mu = Some(0.1),
        |t| t.settle.rest_time_s += 0.01,
        |t| t.flow.max_time_s += 1.0,
        |t| t.dt_s *= 0.5,
        |t| t.sleep = !t.sleep,
    ];
    for change in changes {
        let mut t2 = t.clone();
        change(&mut t2);
        assert_ne!(k, run_key(&t2, m, 1), "{t2:?}");
    }
    let mut t3 = t.clone();
    t3.seeds = vec![9, 1];
    t3.measure.min_contacts += 1;
    assert_eq!(k, run_key(&t3, m, 1), "the seed list and the measurement");
}

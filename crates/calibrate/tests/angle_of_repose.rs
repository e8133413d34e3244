//! The angle-of-repose test and the calibration on the quick container
//! (`scenarios/calibration/quick.ron`, about 120 particles), the angle measurement on
//! heaps of known slope, and bad input. Measured figures are printed (`--nocapture`).

use std::path::{Path, PathBuf};

use carve_calibrate::{
    geometric_heap, inclined_heap, measure, run_seeds, search, AngleTest, CalibrateError,
    Calibration, FreeParam, Measure, Param, SeedSpread, SnowMaterial,
};
use glam::DVec3;

fn quick_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/calibration/quick.ron")
}

fn quick() -> Calibration {
    Calibration::load(&quick_path()).expect("quick.ron loads")
}

fn with_mu(m: &SnowMaterial, mu: f64) -> SnowMaterial {
    Param::MuT.set(m, m, mu)
}

/// Bound on the measured angle of a heap resting on a plane at a known angle (degrees).
const INCLINED_BOUND_DEG: f64 = 0.2;
/// Bound for the staircase heap (a hexagonal lattice cut by the plane), whose surface
/// is jagged on the scale of a particle (degrees).
const STAIRCASE_BOUND_DEG: f64 = 1.5;

#[test]
fn measured_angle_of_a_heap_of_known_slope_is_its_slope() {
    let r = 7e-3;
    for angle in [10.0, 20.0, 30.0, 40.0, 50.0] {
        let pos = inclined_heap(angle, 0.4, r, 0.01);
        let fit = measure(&pos, &vec![r; pos.len()], &Measure::default()).unwrap();
        let stair = geometric_heap(angle, 0.4, r, 0.01);
        let sfit = measure(&stair, &vec![r; stair.len()], &Measure::default()).unwrap();
        println!(
            "known slope {angle}°: rows on the plane {:.3}° ± {:.3}° (fit, {} particles, {} points); staircase {:.3}° ± {:.3}° ({} particles)",
            fit.angle_deg,
            fit.uncertainty_deg,
            pos.len(),
            fit.used.len(),
            sfit.angle_deg,
            sfit.uncertainty_deg,
            stair.len()
        );
        assert!(
            (fit.angle_deg - angle).abs() <= INCLINED_BOUND_DEG,
            "{angle}° measured as {:.3}°",
            fit.angle_deg
        );
        assert!(
            (sfit.angle_deg - angle).abs() <= STAIRCASE_BOUND_DEG,
            "{angle}° staircase measured as {:.3}°",
            sfit.angle_deg
        );
    }
}

#[test]
fn a_face_steeper_than_45_degrees_is_measured_along_its_rows() {
    let r = 7e-3;
    for angle in [45.0, 60.0, 75.0] {
        let pos = inclined_heap(angle, 0.1, r, 0.01);
        let fit = measure(&pos, &vec![r; pos.len()], &Measure::default()).unwrap();
        println!(
            "known slope {angle}°: {:.3}° ± {:.3}° by {} ({} points)",
            fit.angle_deg,
            fit.uncertainty_deg,
            fit.method,
            fit.used.len()
        );
        assert!(
            (fit.angle_deg - angle).abs() <= INCLINED_BOUND_DEG,
            "{angle}° measured as {:.3}°",
            fit.angle_deg
        );
        if angle > 50.0 {
            assert_eq!(fit.method, "rows");
        }
    }
}

#[test]
fn strays_and_outliers_do_not_move_the_angle() {
    let r = 7e-3;
    let mut pos = geometric_heap(30.0, 0.4, r, 0.01);
    let clean = measure(&pos, &vec![r; pos.len()], &Measure::default()).unwrap();
    // A lone particle floating over the slope and one lying on the floor beyond the toe.
    pos.push(DVec3::new(0.2, 0.01, 0.2));
    pos.push(DVec3::new(0.6, 0.01, r));
    let fit = measure(&pos, &vec![r; pos.len()], &Measure::default()).unwrap();
    println!(
        "30° heap with strays: {:.3}° (clean {:.3}°), strays {}",
        fit.angle_deg, clean.angle_deg, fit.strays
    );
    assert_eq!(fit.strays, 2);
    assert!((fit.angle_deg - clean.angle_deg).abs() < 1e-9);
}

#[test]
fn a_flat_layer_is_not_a_heap() {
    let r = 7e-3;
    let pos: Vec<DVec3> = (0..10)
        .map(|i| DVec3::new(r + 2.0 * r * i as f64, 0.01, r))
        .collect();
    let e = measure(&pos, &vec![r; pos.len()], &Measure::default()).unwrap_err();
    assert!(matches!(e, CalibrateError::Unmeasurable { .. }), "{e}");
}

fn spread(test: &AngleTest, m: &SnowMaterial) -> SeedSpread {
    let t = std::time::Instant::now();
    let s = run_seeds(test, m).unwrap();
    println!(
        "mu_t {:.2}: {:.2}° ± {:.2}° over seeds {:?} (range {:.2}..{:.2}), {} particles, fit ±{:.2}°, {:.1} s",
        m.mu_static,
        s.mean_deg,
        s.std_deg,
        test.seeds,
        s.range_deg[0],
        s.range_deg[1],
        s.runs[0].particles,
        s.runs[0].fit.uncertainty_deg,
        t.elapsed().as_secs_f64()
    );
    s
}

#[test]
fn angle_of_repose_rises_with_friction() {
    let cal = quick();
    let spreads: Vec<SeedSpread> = [0.1, 0.3, 0.6]
        .iter()
        .map(|&mu| spread(&cal.test, &with_mu(&cal.start, mu)))
        .collect();
    for w in spreads.windows(2) {
        // strictly increasing beyond the seed spread: every seed of the higher friction
        // above every seed of the lower one
        assert!(
            w[1].range_deg[0] > w[0].range_deg[1],
            "{:?} then {:?}",
            w[0].range_deg,
            w[1].range_deg
        );
    }
}

/// How close the calibration must come to the friction that made the target (μ_t).
const RECOVERY_TOLERANCE_MU: f64 = 0.05;

#[test]
fn calibration_recovers_a_known_friction() {
    // Both of quick.ron's seeds: a single seed's angle jumps by several degrees
    // between close frictions (avalanches of a ~120-particle heap).
    let mut cal = quick();
    let truth = 0.3;
    let target = run_seeds(&cal.test, &with_mu(&cal.start, truth))
        .unwrap()
        .mean_deg;
    cal.free = vec![FreeParam {
        param: Param::MuT,
        // bounds whose bisection points never land on the truth
        lo: 0.12,
        hi: 0.5,
    }];
    cal.tolerance_deg = 0.5;
    cal.bracket_fraction = 0.04;
    cal.max_evaluations = 10;
    let test = cal.test.clone();
    let res = search(
        &cal,
        target,
        |m| run_seeds(&test, m),
        |e, best| {
            println!(
                "  eval {}: mu_t {:.4} -> {:.2}° (best {:.4} -> {:.2}°)",
                e.index, e.values[0], e.mean_deg, best.values[0], best.mean_deg
            )
        },
    )
    .unwrap();
    let found = res.material.mu_static;
    println!(
        "target {target:.2}° from mu_t {truth}: found mu_t {found:.4} ({:.2}°) in {} evaluations, {}",
        res.evaluations[res.best].mean_deg,
        res.evaluations.len(),
        res.stop_reason
    );
    assert!(res.converged);
    assert!(
        (found - truth).abs() <= RECOVERY_TOLERANCE_MU,
        "found {found}, truth {truth}"
    );
}

#[test]
fn a_target_out_of_reach_states_the_range_found() {
    let mut cal = quick();
    cal.test.seeds = vec![1];
    cal.free = vec![FreeParam {
        param: Param::MuT,
        lo: 0.1,
        hi: 0.3,
    }];
    let test = cal.test.clone();
    let e = search(&cal, 80.0, |m| run_seeds(&test, m), |_, _| {}).unwrap_err();
    println!("{e}");
    match &e {
        CalibrateError::OutOfReach {
            lo_deg,
            hi_deg,
            evaluations,
            ..
        } => {
            assert_eq!(*evaluations, 2);
            assert!(lo_deg < hi_deg && *hi_deg < 80.0);
        }
        other => panic!("expected OutOfReach, got {other}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("mu_t in [0.1, 0.3]") && msg.contains("gave angles from"),
        "{msg}"
    );
}

/// A formula standing in for the simulation: angle = 100 μ_t + 5 η_n (degrees).
fn formula(m: &SnowMaterial) -> Result<SeedSpread, CalibrateError> {
    Ok(SeedSpread {
        mean_deg: 100.0 * m.mu_static + 5.0 * m.eta_n,
        std_deg: 0.0,
        range_deg: [0.0; 2],
        runs: vec![],
    })
}

#[test]
fn search_bisects_and_moves_to_the_next_parameter() {
    let mut cal = quick();
    cal.free = vec![
        FreeParam {
            param: Param::MuT,
            lo: 0.1,
            hi: 0.3,
        },
        FreeParam {
            param: Param::EtaN,
            lo: 0.5,
            hi: 4.0,
        },
    ];
    cal.tolerance_deg = 0.01;
    cal.bracket_fraction = 1e-5;
    cal.max_evaluations = 60;
    // Reachable with mu_t alone: 25° at mu_t = 0.25 - 5 * 1.9 / 100 = 0.155.
    let r = search(&cal, 25.0, formula, |_, _| {}).unwrap();
    assert!(r.converged);
    assert!(
        (r.material.mu_static - 0.155).abs() < 1e-3,
        "{}",
        r.material.mu_static
    );
    assert_eq!(r.material.eta_n, cal.start.eta_n);
    // 45° needs mu_t at its upper bound (30 + 5 eta_n) and eta_n = 3.
    let r = search(&cal, 45.0, formula, |_, _| {}).unwrap();
    assert!(r.converged);
    assert_eq!(r.material.mu_static, 0.3);
    assert!(
        (r.material.eta_n - 3.0).abs() < 1e-2,
        "{}",
        r.material.eta_n
    );
    // Out of reach: 30 + 5 * 4 = 50° at most.
    let e = search(&cal, 60.0, formula, |_, _| {}).unwrap_err();
    assert!(e.to_string().contains("to 50.00 deg"), "{e}");
}

fn invalid_field(e: &CalibrateError) -> String {
    match e {
        CalibrateError::Invalid { field, .. } => field.clone(),
        other => panic!("expected a field error, got {other}"),
    }
}

#[test]
fn container_too_small_for_the_particles_names_the_field() {
    let cal = quick();
    type Edit = Box<dyn Fn(&mut Calibration)>;
    let cases: [(&str, Edit); 4] = [
        (
            "test.container.depth_m",
            Box::new(|c| c.test.container.depth_m = 0.012),
        ),
        (
            "test.fill.width_m",
            Box::new(|c| c.test.fill.width_m = 0.03),
        ),
        (
            "test.fill.height_m",
            Box::new(|c| c.test.fill.height_m = 0.02),
        ),
        (
            "test.container.length_m",
            Box::new(|c| c.test.container.length_m = 0.16),
        ),
    ];
    for (field, edit) in cases {
        let mut c = cal.clone();
        edit(&mut c);
        let e = c.validate().unwrap_err();
        println!("{e}");
        assert_eq!(invalid_field(&e), field);
        // and the simulation refuses it too, before building anything
        let e = run_seeds(&c.test, &c.start).unwrap_err();
        assert!(
            invalid_field(&e).ends_with(field.trim_start_matches("test.")),
            "{e}"
        );
    }
}

#[test]
fn inverted_or_non_physical_bounds_name_the_field() {
    let cal = quick();
    let cases = [
        (Param::MuT, 0.5, 0.2, "free[0].hi"),
        (Param::MuT, 0.3, 0.3, "free[0].hi"),
        (Param::MuT, -0.1, 0.5, "free[0].lo"),
        (Param::EtaN, f64::NAN, 1.0, "free[0].lo"),
        (Param::KN, 0.0, 1e4, "free[0].lo"),
        (Param::EtaScale, 0.0, 2.0, "free[0].lo"),
        (Param::MuT, 0.1, f64::INFINITY, "free[0].hi"),
        // a dashpot the time step cannot integrate (stable step 5.2e-6 s at 3 N·s/m)
        (Param::EtaS, 0.1, 3.0, "free[0].hi"),
        (Param::KN, 1e3, 1e6, "free[0].hi"),
    ];
    for (param, lo, hi, field) in cases {
        let mut c = cal.clone();
        c.free = vec![FreeParam { param, lo, hi }];
        let e = search(&c, 30.0, formula, |_, _| {}).unwrap_err();
        println!("{e}");
        assert_eq!(invalid_field(&e), field, "{param:?} [{lo}, {hi}]");
    }
    let e = search(&cal, 95.0, formula, |_, _| {}).unwrap_err();
    assert_eq!(invalid_field(&e), "--target-angle");
}

#[test]
fn bad_files_are_located_errors() {
    let path = Path::new("bad.ron");
    let text = "Calibration(\n    free: [\n        (param: MuT, lo: 0.6, hi: 0.2),\n    ],\n)\n";
    let e = Calibration::parse(text, path).unwrap_err();
    println!("{e}");
    assert!(
        e.to_string().starts_with("bad.ron:3: field `free[0].hi`"),
        "{e}"
    );
    let text = "Calibration(\n    test: (\n        container: (depth_m: 0.01),\n    ),\n)\n";
    let e = Calibration::parse(text, path).unwrap_err();
    println!("{e}");
    assert!(
        e.to_string()
            .starts_with("bad.ron:3: field `test.container.depth_m`"),
        "{e}"
    );
    let e = Calibration::parse("Calibration(\n  tolerance: 1.0,\n)", path).unwrap_err();
    println!("{e}");
    assert!(matches!(e, CalibrateError::Parse { line: 2, .. }), "{e}");
    let e = SnowMaterial::parse("SnowMaterial(\n  k_n: 8910.0,\n  mu_dynamic: 0.5,\n)", path)
        .unwrap_err();
    println!("{e}");
    assert!(
        e.to_string().starts_with("bad.ron:3: field `mu_dynamic`"),
        "{e}"
    );
    let e = SnowMaterial::parse("SnowMaterial(k_n: 8910.0, colour: 1)", path).unwrap_err();
    assert!(e.to_string().contains("colour"), "{e}");
    // The material file is carve-bed's; its errors become the calibration's variants.
    let e =
        CalibrateError::from(SnowMaterial::load(Path::new("/nonexistent/snow.ron")).unwrap_err());
    assert!(matches!(e, CalibrateError::Io { .. }), "{e}");
}

#[test]
fn material_files_round_trip_and_the_shipped_files_load() {
    let m = with_mu(&SnowMaterial::table2(), 0.2345);
    let text = m.to_ron(&["a comment".into()]);
    assert_eq!(SnowMaterial::parse(&text, Path::new("x.ron")).unwrap(), m);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios");
    Calibration::load(&root.join("calibration/default.ron")).unwrap();
    Calibration::load(&root.join("calibration/quick.ron")).unwrap();
    assert_eq!(
        Calibration::load(&root.join("calibration/default.ron")).unwrap(),
        Calibration::default(),
        "default.ron shows the defaults"
    );
    let calibrated = root.join("calibrated/snow.ron");
    if calibrated.exists() {
        SnowMaterial::load(&calibrated).unwrap();
    }
}

//! The DEM bed's own physics as diagnosis candidates (`docs/diagnosis.md`, "The DEM
//! bed's own physics"), on the reduced bed of `tests/dem.rs` (`common::reduced_dem`)
//! with softer particles.
//!
//! The full proof (recordings from a truth whose particles are 40 % softer, diagnosed
//! from the base bed: ranked first, recovered within 10 %) takes 25 DEM runs (4 trials,
//! 21 of the diagnosis), 65 s on the 2-core machine at a load average of 4.7, so it is
//! ignored by default:
//!
//! ```sh
//! cargo test -p carve-diagnose --test dem_bed -- --ignored --nocapture
//! ```
//!
//! The test that always runs is its first stage on the same recordings: every bed
//! candidate's value settles a bed of its own once, the stiffness moves the channels
//! by more than the trials' scatter and the board–particle damping does not, the
//! sensitivity stage reads the shared base bed from the cache, and a re-run takes
//! everything from the run cache (8 DEM runs).
//!
//! The tests here count the beds this process settles (`carve_bed::bed_counts`, which
//! is process-wide): they take `SERIAL` so that they never run at the same time.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use carve_diagnose::{Effect, Options};
use carve_scenario::{Scenario, SnowModel};
use common::*;

static SERIAL: Mutex<()> = Mutex::new(());

/// The proof bed's springs, as a share of Table 2's.
const SOFT: f64 = 0.02;
/// The concealed change: the truth's particle springs at (1 + θ) of the base's.
const TRUTH_K_FACTOR_CHANGE: f64 = -0.4;
/// Stated tolerance: the recovered factor change within this share of the truth's
/// (measured: −0.413 ± 0.014 with the proof's 3 iterations, −0.422 ± 0.014 with 2).
const REL_TOL: f64 = 0.10;
/// Stated tolerance: the refit's mean held-out loss at most this (a correct model
/// scores about 1: a trial scatters about the truth as much as about the trials'
/// mean; measured 0.99 from the base's 4.26).
const MAX_REFIT_LOSS: f64 = 1.5;
/// Run length, s (the shortest a diagnosis judges).
const DURATION: f64 = 0.2;
/// Trials synthesised.
const TRIALS: usize = 4;

/// The proof bed: the reduced bed of `tests/dem.rs` with the particles' contact springs
/// at `SOFT` of Table 2's (k_n 178 N/m, k_s 64 N/m), so the monolayer gives under the
/// board by a fraction of a millimetre and its stiffness shows in the posture; the
/// blow-up guard is raised to 0.6 of the radius for the deeper overlaps. On Table 2's
/// springs the monolayer is a rigid floor and none of the bed's own parameters moves
/// the board beyond a quarter of the trials' scatter (`table2_monolayer_is_a_rigid_floor`).
fn soft_bed(dir: &Path) -> Scenario {
    let mut base = reduced_dem(dir, DURATION);
    let SnowModel::Dem { bed, .. } = &mut base.snow else {
        unreachable!()
    };
    bed.particle_contact.k_n *= SOFT;
    bed.particle_contact.k_s *= SOFT;
    bed.max_overlap_ratio = 0.6;
    base
}

/// The recordings of the soft truth in a fresh folder `name`: (folder, base scenario,
/// base path, set). Asserts that the truth's trials share one bed.
fn stiffness_case(name: &str) -> (PathBuf, Scenario, PathBuf, PathBuf) {
    let dir = temp(name);
    let base = soft_bed(&dir);
    // The truth's springs, set here rather than through the catalogue's own mapping,
    // so that a catalogue writing the wrong field fits a model the truth is not.
    let mut truth = base.clone();
    let SnowModel::Dem { bed, .. } = &mut truth.snow else {
        unreachable!()
    };
    bed.particle_contact.k_n *= 1.0 + TRUTH_K_FACTOR_CHANGE;
    bed.particle_contact.k_s *= 1.0 + TRUTH_K_FACTOR_CHANGE;
    let c0 = carve_bed::bed_counts();
    let (b, set) = case("stiff", &dir, &truth, &base, TRIALS, 5);
    let c1 = carve_bed::bed_counts();
    // Settled once (when synthesis first prepares the truth), read back for each trial.
    assert_eq!(c1.settled - c0.settled, 1);
    assert_eq!(c1.from_cache - c0.from_cache, TRIALS);
    (dir, base, b, set)
}

/// The candidates: the bed's stiffness and damping, and the board–particle damping
/// (which leaves the bed as it is).
fn options(b: &Path, set: &Path, dir: &Path) -> Options {
    let mut opts = Options::new(b, set);
    opts.effects = vec![
        Effect::ParticleStiffness,
        Effect::ParticleDamping,
        Effect::Damping,
    ];
    opts.pairs_from_top = 0;
    opts.max_effects = 1;
    opts.run_cache = Some(dir.join("runs"));
    opts
}

fn bed_files(dir: &Path) -> usize {
    std::fs::read_dir(dir.join("beds")).unwrap().count()
}

/// The first stage of the proof: sensitivities only (nothing is identifiable at an
/// identifiability threshold of 1e9, so nothing is refined).
#[test]
fn each_bed_value_is_settled_once_and_moves_the_board() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let t0 = std::time::Instant::now();
    let (dir, _, b, set) = stiffness_case("dem-bed-sens");
    let mut opts = options(&b, &set, &dir);
    opts.identifiability = 1e9;
    let c1 = carve_bed::bed_counts();
    let d = carve_diagnose::diagnose(&opts, &mut |l| eprintln!("{l}")).expect("diagnose");
    let c2 = carve_bed::bed_counts();
    let sens = |e: Effect| {
        d.sensitivities
            .iter()
            .find(|s| s.effect == e)
            .map(|s| s.typical_change)
            .unwrap()
    };
    for s in &d.sensitivities {
        eprintln!(
            "sensitivity {}: {:.3} of the scatter per {}",
            s.effect.key(),
            s.typical_change,
            s.typical_size
        );
    }
    // Measured: 1.93, 0.82, 0.029 of the scatter per typical size.
    assert!(sens(Effect::ParticleStiffness) > 1.0);
    assert!(sens(Effect::ParticleDamping) > 0.3);
    assert!(sens(Effect::Damping) < 0.05);
    // The base run and the two bed steps each settled a bed of their own; the
    // board–particle damping's step ran on the base bed, read from the cache.
    assert_eq!(d.simulated, 4);
    assert_eq!(c2.settled - c1.settled, 3);
    assert_eq!(c2.from_cache - c1.from_cache, 1);
    assert_eq!(
        bed_files(&dir),
        4,
        "the truth's bed and three of the diagnosis"
    );
    // A re-run: every run from the run cache, no bed prepared at all.
    let again = carve_diagnose::diagnose(&opts, &mut |_| {}).expect("diagnose again");
    let c3 = carve_bed::bed_counts();
    assert_eq!(again.simulated, 0);
    assert_eq!(c3, c2);
    assert_eq!(
        serde_json::to_string(&again.sensitivities).unwrap(),
        serde_json::to_string(&d.sensitivities).unwrap()
    );
    eprintln!(
        "dem bed sensitivities: {} runs, {:.1} s in all",
        d.simulations,
        t0.elapsed().as_secs_f64()
    );
}

/// The proof: recordings from a DEM truth whose particles are 40 % softer, diagnosed
/// from the base bed with the bed's stiffness and damping and the board–particle
/// damping as candidates: the stiffness is ranked first, recovered within 10 %, every
/// bed the diagnosis tried was settled once (the others read from the bed cache), and
/// a re-run simulates and settles nothing.
#[test]
#[ignore = "25 DEM runs, about 75 s on 2 idle cores: in the long suite, cargo test -p carve-diagnose --test dem_bed -- --ignored (tests/README.md)"]
fn particle_stiffness_set_wrong_is_found_and_beds_are_settled_once() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let t0 = std::time::Instant::now();
    let (dir, base, b, set) = stiffness_case("dem-bed-proof");
    let mut opts = options(&b, &set, &dir);
    opts.max_iterations = 3;
    let c1 = carve_bed::bed_counts();
    let d = carve_diagnose::diagnose(&opts, &mut |l| eprintln!("{l}")).expect("diagnose");
    let c2 = carve_bed::bed_counts();
    for s in &d.sensitivities {
        eprintln!(
            "sensitivity {}: {:.3} of the scatter per {}",
            s.effect.key(),
            s.typical_change,
            s.typical_size
        );
    }
    show(&d);
    let best = d
        .found()
        .unwrap_or_else(|| panic!("no missing physics found: {}", d.verdict_text));
    assert_eq!(
        best.effects,
        vec![Effect::ParticleStiffness],
        "{}",
        best.name()
    );
    let got = best.parameters[0].change;
    assert!(
        (got - TRUTH_K_FACTOR_CHANGE).abs() <= REL_TOL * TRUTH_K_FACTOR_CHANGE.abs(),
        "recovered {got}, truth {TRUTH_K_FACTOR_CHANGE} (tolerance {:.0} %)",
        REL_TOL * 100.0
    );
    // The stiffness shows in the posture (the edge angle departs first), not in the
    // board centre's path, whose RMSE it leaves at the camera's 0.3 mm: the headline is
    // the held-out loss, which the refit brings to the scatter's.
    let base_loss = d.baseline.as_ref().unwrap().heldout_loss;
    assert!(
        best.heldout_loss <= MAX_REFIT_LOSS && best.heldout_loss < base_loss / 2.0,
        "held-out loss {base_loss} -> {}",
        best.heldout_loss
    );
    let refitted = d.refitted.as_ref().expect("a refitted scenario");
    let carve_scenario::SnowModel::Dem { bed, .. } = &refitted.snow else {
        panic!("a DEM refit")
    };
    let carve_scenario::SnowModel::Dem { bed: bed0, .. } = &base.snow else {
        unreachable!()
    };
    // The refit writes the bed's springs, both of them, and nothing else of the bed.
    let f = 1.0 + got;
    assert!((bed.particle_contact.k_n - bed0.particle_contact.k_n * f).abs() < 1e-9);
    assert!((bed.particle_contact.k_s - bed0.particle_contact.k_s * f).abs() < 1e-9);
    assert_eq!(bed.particle_contact.eta_n, bed0.particle_contact.eta_n);
    assert_eq!(bed.base, bed0.base);
    let (field, value, unit) = (
        best.parameters[0].field,
        best.parameters[0].value,
        best.parameters[0].field_unit,
    );
    eprintln!(
        "recovered {field} = {value} {unit}; iterations {}",
        best.iterations
    );
    // Every bed the diagnosis tried was settled exactly once: one cache file per
    // settle (the truth's was there before), and every other run read its bed from
    // the cache (the board–particle damping's sensitivity run, on the base bed).
    let settled = c2.settled - c1.settled;
    let files = bed_files(&dir);
    eprintln!(
        "beds: {settled} settled by the diagnosis, {} read from the cache; {} runs; {files} bed files",
        c2.from_cache - c1.from_cache,
        d.simulated
    );
    assert!(
        settled >= 3,
        "each stiffness value tried is a bed of its own"
    );
    assert_eq!(files, settled + 1, "no bed settled twice");
    assert_eq!(c2.from_cache - c1.from_cache + settled, d.simulated);
    // A re-run takes every run from the run cache: nothing simulated, nothing settled,
    // the same report.
    let again = carve_diagnose::diagnose(&opts, &mut |_| {}).expect("diagnose again");
    let c3 = carve_bed::bed_counts();
    assert_eq!(again.simulated, 0);
    assert_eq!(c3.settled, c2.settled);
    assert_eq!(
        serde_json::to_string(&again.candidates).unwrap(),
        serde_json::to_string(&d.candidates).unwrap()
    );
    eprintln!(
        "dem bed proof: {} diagnosis runs, {:.1} s in all",
        d.simulations,
        t0.elapsed().as_secs_f64()
    );
}

/// On Table 2's springs the reduced monolayer is a rigid floor: the particles'
/// friction and rolling resistance move nothing at all (no particle slides on another
/// or turns), the base friction, stiffness and damping less than a quarter of the
/// trials' scatter, while the board–particle friction moves it by more than ten times
/// the scatter (recordings of the base itself, sensitivities only).
#[test]
#[ignore = "12 DEM runs, about 90 s on 2 idle cores: in the long suite, cargo test -p carve-diagnose --test dem_bed -- --ignored (tests/README.md)"]
fn table2_monolayer_is_a_rigid_floor() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = temp("dem-bed-table2");
    let base = reduced_dem(&dir, 0.3);
    let (b, set) = case("table2", &dir, &base, &base, TRIALS, 5);
    let mut opts = Options::new(&b, &set);
    opts.effects = Effect::ALL.into_iter().filter(|e| e.is_bed()).collect();
    opts.effects.push(Effect::Friction);
    opts.effects.push(Effect::Damping);
    opts.identifiability = 1e9;
    let d = carve_diagnose::diagnose(&opts, &mut |l| eprintln!("{l}")).expect("diagnose");
    let sens = |e: Effect| {
        let s = d.sensitivities.iter().find(|s| s.effect == e).unwrap();
        eprintln!(
            "sensitivity {}: {:.4} of the scatter per {}",
            e.key(),
            s.typical_change,
            s.typical_size
        );
        s.typical_change
    };
    // Measured (0.3 s, seed 5): 0, 0.124, 0.229, 0.241, 0; friction 16.7, damping 0.319.
    assert_eq!(sens(Effect::ParticleFriction), 0.0);
    assert_eq!(sens(Effect::RollingResistance), 0.0);
    for e in [
        Effect::BaseFriction,
        Effect::ParticleStiffness,
        Effect::ParticleDamping,
    ] {
        assert!(sens(e) < 0.25, "{}", e.key());
    }
    assert!(sens(Effect::Friction) > 10.0);
    sens(Effect::Damping);
}

/// A bed whose particles come from a material file keeps a bed candidate's change: the
/// simulator folds the file into the bed (preparing the scenario would replace the
/// bed's particle fields with the file's), and the folded bed is the file's bed, key
/// for key. A friction change rides that bed (same key); a spring change settles
/// another. No run.
#[test]
fn a_material_file_is_folded_into_the_bed_so_a_change_holds() {
    use carve_diagnose::channels::ObserveOptions;
    use carve_diagnose::sim::Simulator;
    let dir = temp("dem-bed-material");
    let mut base = reduced_dem(&dir, DURATION);
    let file = root().join("scenarios/calibrated/snow.ron");
    let snow = carve_bed::SnowMaterial::load(&file).unwrap();
    let SnowModel::Dem { material: m, .. } = &mut base.snow else {
        unreachable!()
    };
    *m = Some(file.clone());
    let path = dir.join("base.ron");
    write(&base, &path);
    let rig = proof_rig();
    let sim = Simulator::new(
        base.clone(),
        &path,
        vec![0.0],
        ObserveOptions::default(),
        rig,
    );
    let changed = sim.scenario(&[(Effect::ParticleFriction, 0.05)]);
    let SnowModel::Dem { bed, material, .. } = &changed.snow else {
        unreachable!()
    };
    assert_eq!(*material, None);
    // The change rides the file's settled bed: the bed's own friction stays the file's
    // (so does its key), the ride's is the file's plus the change.
    assert_eq!(bed.particle_contact.mu_dynamic, snow.mu_dynamic);
    let ride = bed.ride_spec().particle_contact;
    assert_eq!(ride.mu_dynamic, snow.mu_dynamic + 0.05);
    assert_eq!(ride.mu_static, snow.mu_static + 0.05);
    assert_eq!(bed.law, snow.law);
    let geom = base.slope.geometry();
    let g = base.gravity();
    let SnowModel::Dem { bed: folded, .. } = &sim.base().snow else {
        unreachable!()
    };
    assert_eq!(
        carve_bed::key(bed, &geom, g),
        carve_bed::key(folded, &geom, g)
    );
    // A spring change settles a bed of its own.
    let stiffer = sim.scenario(&[(Effect::ParticleStiffness, 0.1)]);
    let SnowModel::Dem { bed: stiffer, .. } = &stiffer.snow else {
        unreachable!()
    };
    assert_ne!(
        carve_bed::key(stiffer, &geom, g),
        carve_bed::key(folded, &geom, g)
    );
    assert!(Effect::ParticleStiffness.settles_anew() && !Effect::ParticleFriction.settles_anew());
    // Unchanged, the folded bed is the bed preparing the file's scenario settles.
    let SnowModel::Dem { bed: raw, .. } = &base.snow else {
        unreachable!()
    };
    let mut prepared = (**raw).clone();
    carve_scenario::apply_material(&mut prepared, &file).unwrap();
    assert_eq!(
        carve_bed::key(folded, &geom, g),
        carve_bed::key(&prepared, &geom, g)
    );
}

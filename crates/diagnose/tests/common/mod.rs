//! Proof cases: a truth scenario with a concealed effect switched on is synthesised into
//! recordings by `carve synth`'s library function; diagnose gets the base scenario
//! (the same without the effect, and without the rig's sensor and scatter sections) and
//! the recordings only.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use carve_diagnose::{Diagnosis, Effect, Options};
use carve_scenario::Scenario;

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh folder for one case.
pub fn temp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("diagnose-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The R600 board at 10 mm mesh resolution (the spring model then has about 700
/// elements instead of 5,900: the proof runs take 0.1 s each), written into `dir`.
pub fn coarse_board(dir: &Path) -> PathBuf {
    coarse_mesh(dir, "r600", "board.ron")
}

/// The shipped board file `scenarios/boards/<board>.ron` with its mesh at 10 mm,
/// written as `dir/<file>`.
pub fn coarse_mesh(dir: &Path, board: &str, file: &str) -> PathBuf {
    let text = std::fs::read_to_string(root().join(format!("scenarios/boards/{board}.ron")))
        .unwrap()
        .replace("resolution_m: 0.0035", "resolution_m: 0.01");
    assert!(text.contains("resolution_m: 0.01"));
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    p
}

/// The shipped R600 linear spring truth scenario (Table 3, the rig and scatter of
/// `scenarios/truth/`) on the coarse board, `duration` s long.
pub fn truth_template(dir: &Path, duration: f64) -> Scenario {
    let mut s = carve_scenario::load(&root().join("scenarios/truth/r600-spring-truth.ron"))
        .expect("shipped truth scenario");
    s.board = coarse_board(dir);
    s.duration_s = duration;
    s
}

/// Writes a scenario as RON.
pub fn write(s: &Scenario, path: &Path) {
    let text = ron::ser::to_string_pretty(s, ron::ser::PrettyConfig::default()).unwrap();
    std::fs::write(path, text).unwrap();
}

/// A proof case: synthesises `trials` trials of `truth` (seed `seed`) and writes the
/// base scenario `base` (its sensor and scatter removed); returns (base path, set dir).
pub fn case(
    name: &str,
    dir: &Path,
    truth: &Scenario,
    base: &Scenario,
    trials: usize,
    seed: u64,
) -> (PathBuf, PathBuf) {
    let truth_path = dir.join(format!("{name}-truth.ron"));
    write(truth, &truth_path);
    let mut b = base.clone();
    b.sensor = None;
    b.scatter = None;
    let base_path = dir.join(format!("{name}-base.ron"));
    write(&b, &base_path);
    let set = dir.join(format!("{name}-recordings"));
    std::fs::create_dir_all(&set).unwrap();
    carve_harness::synthesise(&truth_path, trials, seed, &set).expect("synthesise");
    (base_path, set)
}

/// One case per board for a several-board diagnosis: `base(board)` is the board's base
/// scenario, `conceal(board, truth)` writes the concealed effects into its truth, and
/// `trials` trials are synthesised per board with seeds `seed0`, `seed0 + 1`, ….
pub fn board_cases(
    dir: &Path,
    boards: &[&str],
    base: impl Fn(&str) -> Scenario,
    conceal: impl Fn(&str, &mut Scenario),
    trials: usize,
    seed0: u64,
) -> Vec<carve_diagnose::BoardCase> {
    boards
        .iter()
        .enumerate()
        .map(|(i, board)| {
            let b = base(board);
            let mut t = b.clone();
            conceal(board, &mut t);
            let (scenario, recordings) = case(board, dir, &t, &b, trials, seed0 + i as u64);
            carve_diagnose::BoardCase {
                scenario,
                recordings,
            }
        })
        .collect()
}

/// The rig of the proof sets: the camera at 100 Hz, the motion sensor at 200 Hz with
/// its accelerometer.
pub fn proof_rig() -> carve_diagnose::channels::Rig {
    carve_diagnose::channels::Rig {
        camera_rate_hz: 100.0,
        imu_rate_hz: 200.0,
        accelerometer: true,
    }
}

/// Runs diagnose with default options (or the given effects).
pub fn diagnose(base: &Path, set: &Path, effects: Option<&[Effect]>) -> Diagnosis {
    let mut opts = Options::new(base, set);
    if let Some(e) = effects {
        opts.effects = e.to_vec();
    }
    carve_diagnose::diagnose(&opts, &mut |l| eprintln!("{l}")).expect("diagnose")
}

/// Prints the ranking (visible with --nocapture, and in a failing test's output).
pub fn show(d: &Diagnosis) {
    eprintln!("verdict {:?}: {}", d.verdict, d.verdict_text);
    eprintln!("located: {}", d.located_summary);
    if let Some(b) = &d.baseline {
        eprintln!("baseline score {:.1} loss {:.3}", b.score, b.heldout_loss);
    }
    for c in &d.candidates {
        let p: Vec<String> = c
            .parameters
            .iter()
            .map(|p| format!("{} {:+.5} ± {:.5}", p.name, p.change, p.change_se))
            .collect();
        eprintln!(
            "  {:<28} score {:>10.1} loss {:>8.3} p {:.1e} sig {} rmse {:.2} -> {:.2} mm [{}]",
            c.name(),
            c.score,
            c.heldout_loss,
            c.p_value,
            c.significant,
            c.rmse_before * 1e3,
            c.rmse_after * 1e3,
            p.join(", ")
        );
    }
    for n in &d.not_judged {
        eprintln!("  not judged {:?}: {}", n.effect, n.reason);
    }
    for m in &d.smoothness {
        eprintln!(
            "  smoothness {}: departure {:.3}",
            m.effect.key(),
            m.departure
        );
    }
}

/// The concealed effect is ranked first and significant, its parameter change is
/// recovered within `rel_tol` of `truth_change`, and the trajectory RMSE drops by at
/// least `rmse_factor`.
pub fn assert_found(
    d: &Diagnosis,
    effect: Effect,
    truth_change: f64,
    rel_tol: f64,
    rmse_factor: f64,
) {
    show(d);
    assert_no_bed_effects_on_spring(d);
    let best = d
        .found()
        .unwrap_or_else(|| panic!("no missing physics found: {}", d.verdict_text));
    assert_eq!(best.effects, vec![effect], "ranked first: {}", best.name());
    let got = best.parameters[0].change;
    assert!(
        (got - truth_change).abs() <= rel_tol * truth_change.abs(),
        "{}: recovered {got}, truth {truth_change} (tolerance {:.0}%)",
        effect.key(),
        rel_tol * 100.0
    );
    assert!(
        best.rmse_after * rmse_factor <= best.rmse_before,
        "RMSE {} -> {} m: not a {rmse_factor}x drop",
        best.rmse_before,
        best.rmse_after
    );
    assert!(d.refitted.is_some());
}

/// The verdict's candidate, asserted to be exactly the effects `want` (in any order).
pub fn found_set<'a>(d: &'a Diagnosis, want: &[Effect]) -> &'a carve_diagnose::Candidate {
    let best = d
        .found()
        .unwrap_or_else(|| panic!("no missing physics found: {}", d.verdict_text));
    let mut got = best.effects.clone();
    got.sort();
    let mut want = want.to_vec();
    want.sort();
    assert_eq!(got, want, "ranked first: {}", best.name());
    best
}

/// A spring scenario diagnosed with the default catalogue lists none of the DEM bed's
/// own parameters: not among the sensitivities, the candidates, the not-judged, nor in
/// report.md's catalogue table.
pub fn assert_no_bed_effects_on_spring(d: &Diagnosis) {
    if d.model != "linear-spring" || d.options.effects != Effect::ALL {
        return;
    }
    assert!(d.sensitivities.iter().all(|s| !s.effect.is_bed()));
    assert!(d
        .candidates
        .iter()
        .all(|c| c.effects.iter().all(|e| !e.is_bed())));
    assert!(d
        .not_judged
        .iter()
        .all(|n| n.effect.is_none_or(|e| !e.is_bed())));
    let md = carve_diagnose::report::markdown(d);
    for e in Effect::ALL.iter().filter(|e| e.is_bed()) {
        assert!(!md.contains(e.key()), "report.md lists {}", e.key());
    }
}

/// The reduced DEM case of `tests/dem.rs`, `duration` s long: R600 (coarse board, 20 mm
/// contact mesh) on a monolayer of 660 particles of 10 mm radius (mass scaled with r³
/// from Table 2's 7 mm, 1.1e-4 kg) on a friction plane (μ 0.5), a 0.3 × 0.85 m strip of
/// the slope, step 2e-5 s (the particle–particle limit grows with √m), with the rig and
/// scatter of the shipped spring truth. Its settled beds are cached in `dir/beds`,
/// outside the source tree. A run of 0.3 s takes about 3 s.
///
/// What a DEM run costs is its steps times the awake particles near the board (the
/// others sleep): a shorter run alone barely helps, larger particles halve both.
pub fn reduced_dem(dir: &Path, duration: f64) -> Scenario {
    let mut base =
        carve_scenario::load(&root().join("scenarios/paper/r600-dem-quick.ron")).unwrap();
    let truth_rig =
        carve_scenario::load(&root().join("scenarios/truth/r600-spring-truth.ron")).unwrap();
    base.board = coarse_board(dir);
    base.slope.width_m = 0.3;
    base.slope.length_m = 0.85;
    base.slope.start_from_top_m = 0.27;
    base.duration_s = duration;
    base.time_step_s = 2e-5;
    base.sensor = truth_rig.sensor.clone();
    base.scatter = truth_rig.scatter.clone();
    let carve_scenario::SnowModel::Dem {
        bed,
        contact_mesh_m,
        ..
    } = &mut base.snow
    else {
        panic!("a DEM scenario")
    };
    *contact_mesh_m = 0.02;
    bed.radius_m = 0.01;
    bed.mass_kg = 1.1e-4 * (0.01f64 / 0.007).powi(3);
    bed.particles = 660;
    // The monolayer on a friction plane: a DEM bed whose response is smooth in its
    // parameters (the settle of a crystal does not depend chaotically on them); the
    // shipped carving reading is a random poured bed whose runs depend on the packing
    // (docs/bed-study.md).
    bed.layout = carve_bed::Layout::HexMonolayer;
    bed.base = carve_bed::Base::FrictionPlane { mu: 0.5 };
    bed.settle_max_s = 0.5;
    bed.max_overlap_ratio = 0.2;
    bed.cache_dir = dir.join("beds").display().to_string();
    base
}

/// The reduced bed of [`reduced_dem`] poured instead of laid as a crystal (seed 1): about
/// two thirds of the slope covered by the first layer, a second layer over its voids. A
/// yielding bed, whose runs are chaotic in its parameters (`tests/dem_friction.rs`).
pub fn poured_dem(dir: &Path, duration: f64) -> Scenario {
    let mut base = reduced_dem(dir, duration);
    let carve_scenario::SnowModel::Dem { bed, .. } = &mut base.snow else {
        unreachable!()
    };
    bed.layout = carve_bed::Layout::Poured { seed: 1 };
    bed.settle_max_s = 2.0;
    base
}

/// The ensemble proof case (`tests/dem_ensemble.rs`, `tests/dem_nominal.rs`): the
/// reduced poured bed of `tests/dem_friction.rs` (660 particles of 10 mm poured on a
/// friction plane, Table 2's μ_t; runs of 0.2 s). The concealed change of the board–particle friction (μ_s and μ_d both).
pub const BOARD_MU_TRUTH: f64 = 0.04;
/// Stated tolerance of the ensemble's recovery, a share of the truth (measured 6 %).
pub const BOARD_MU_TOLERANCE: f64 = 0.15;
/// Runs per setting of the ensemble.
pub const MEMBERS: usize = 6;

/// The base and the recordings of the truth, 5 trials (seed 5).
pub fn board_friction_case(dir: &Path) -> (PathBuf, PathBuf) {
    let base = poured_dem(dir, 0.2);
    let mut truth = base.clone();
    let carve_scenario::SnowModel::Dem { board_contact, .. } = &mut truth.snow else {
        unreachable!()
    };
    // Written here rather than through the catalogue, so that a catalogue writing the
    // wrong field fits a model the truth is not.
    board_contact.mu_static += BOARD_MU_TRUTH;
    board_contact.mu_dynamic += BOARD_MU_TRUTH;
    case("board-mu", dir, &truth, &base, 5, 5)
}

/// The diagnosis with the board friction alone, `iterations` Gauss–Newton iterations,
/// with finished runs kept in `run_cache` when given.
pub fn diagnose_friction(
    base: &Path,
    set: &Path,
    ensemble_runs: usize,
    iterations: usize,
    run_cache: Option<&Path>,
) -> carve_diagnose::Diagnosis {
    let mut opts = carve_diagnose::Options::new(base, set);
    opts.run_cache = run_cache.map(Path::to_path_buf);
    opts.effects = vec![carve_diagnose::Effect::Friction];
    opts.pairs_from_top = 0;
    opts.max_effects = 1;
    opts.max_iterations = iterations;
    opts.ensemble_runs = ensemble_runs;
    let t0 = std::time::Instant::now();
    let d = carve_diagnose::diagnose(&opts, &mut |l| eprintln!("{l}")).expect("diagnose");
    eprintln!(
        "ensemble {ensemble_runs}: diagnosis {:.1} s, {} runs",
        t0.elapsed().as_secs_f64(),
        d.simulations
    );
    show(&d);
    d
}

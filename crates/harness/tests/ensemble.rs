//! The validation passes its own check: sets the linear spring model made, compared
//! like with like (an ensemble of seeded runs with the same scatter, read through the
//! same rig), pass for all three boards; a set made with other physics fails.
//!
//! Boards at 10 mm mesh (about 700 spring elements instead of 5,900) and 0.85 s runs,
//! so that the 42 runs of the three-board case take a few seconds.

mod common;

use std::path::{Path, PathBuf};

use carve_harness::ensemble::{
    check, check_scenario, rig_for, run_ensemble, DrawSource, EnsembleOptions, RigSource,
};
use carve_harness::metrics::{band, score};
use carve_harness::validate::{run_against, set_tracks, validate, Check, ModelRun, Options};
use carve_harness::{read_set, TrackOptions};

const BOARDS: [&str; 3] = ["r600", "r1000", "rst"];

/// `src` (a shipped scenario) with its board at 10 mm mesh, 0.85 s long, and `mu_b`
/// replaced by `mu`, written as `dir/name`.
fn coarse_copy(src: &Path, dir: &Path, name: &str, mu: f64) -> PathBuf {
    let text = std::fs::read_to_string(src).unwrap();
    let key = BOARDS
        .iter()
        .find(|b| text.contains(&format!("\"../boards/{b}.ron\"")))
        .expect("a paper board");
    let board = std::fs::read_to_string(common::root().join(format!("scenarios/boards/{key}.ron")))
        .unwrap()
        .replace("resolution_m: 0.0035", "resolution_m: 0.01");
    assert!(board.contains("resolution_m: 0.01"));
    let board_path = dir.join(format!("{key}-coarse-board.ron"));
    std::fs::write(&board_path, board).unwrap();
    let text = text
        .replace("duration_s: 1.2,", "duration_s: 0.85,")
        .replace("mu_b: 0.122,", &format!("mu_b: {mu},"))
        .replace(
            &format!("\"../boards/{key}.ron\""),
            &format!("\"{}\"", board_path.display()),
        );
    assert!(text.contains("duration_s: 0.85,") && text.contains(&format!("mu_b: {mu},")));
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Synthesises a five-trial set of board `key` from its truth scenario with friction
/// `mu` (seed `seed`) into `dir/recordings/key`, and writes the paper scenario (Table
/// 3's friction) as `dir/scenarios/key-spring.ron`.
fn board_case(dir: &Path, key: &str, mu: f64, seed: u64) {
    let rec = dir.join("recordings").join(key);
    let scen = dir.join("scenarios");
    std::fs::create_dir_all(&rec).unwrap();
    std::fs::create_dir_all(&scen).unwrap();
    let truth = coarse_copy(
        &common::root().join(format!("scenarios/truth/{key}-spring-truth.ron")),
        dir,
        &format!("{key}-truth.ron"),
        mu,
    );
    carve_harness::synthesise(&truth, 5, seed, &rec).unwrap();
    coarse_copy(
        &common::root().join(format!("scenarios/paper/{key}-spring.ron")),
        &scen,
        &format!("{key}-spring.ron"),
        0.122,
    );
}

/// The check of `scenario` against `set` with 8 seeded draws instead of the set's own
/// (what a measured set gets).
fn seeded_check(
    set: &carve_harness::RecordingSet,
    trials: &[carve_harness::Track],
    scenario: &Path,
) -> carve_harness::ensemble::EnsembleCheck {
    let opts = EnsembleOptions {
        recorded_draws: false,
        ..EnsembleOptions::default()
    };
    check_scenario(set, trials, scenario, &opts, &TrackOptions::default(), 0.01).unwrap()
}

#[test]
fn spring_made_sets_pass_the_spring_model_for_all_three_boards() {
    let dir = common::temp("ensemble-pass");
    // The shipped sets' seeds: 600 is the unlucky R600 draw (four of five ballast
    // angles negative) on which the full-mesh nominal run is inside the band only 12 %
    // of the time (docs/recordings.md).
    for (key, seed) in BOARDS.iter().zip([600u64, 1000, 7]) {
        board_case(&dir, key, 0.122, seed);
    }
    let opts = Options {
        recordings: dir.join("recordings"),
        scenarios: dir.join("scenarios"),
        out: dir.join("out"),
        ..Options::default()
    };
    let started = std::time::Instant::now();
    let v = validate(&opts).unwrap();
    eprintln!("validate: {:.1} s", started.elapsed().as_secs_f64());
    for b in &v.boards {
        let (_, run) = b
            .models
            .iter()
            .find(|(m, _)| m.name() == "linear-spring")
            .unwrap();
        let ModelRun::Ran { score, check, .. } = run else {
            panic!("{}: the spring model did not run", b.board)
        };
        let Check::Checked(c) = check else {
            panic!("{}: not checked: {check:?}", b.board)
        };
        eprintln!(
            "{}: nominal run inside the band {:.2}, max attack inside {:?}; ensemble inside \
             {:.2}, edge {:?}, attack {:?}, {:.1} s",
            b.board,
            score.fraction_xy,
            score.max_attack.map(|a| a.inside),
            c.fraction_xy,
            c.max_edge.map(|d| (d.diff, d.half_width)),
            c.max_attack.map(|d| (d.diff, d.half_width)),
            c.wall_s
        );
        // The sets document their draws: one run per trial with the trial's own.
        assert_eq!((c.runs, c.draws), (5, DrawSource::Recorded));
        assert!(c.passes, "{}: {:?}", b.board, c.failures);
        assert!(c.fraction_xy >= 0.9, "{}", c.fraction_xy);
        // Seeded draws of the same scatter (what a measured set gets) pass as well.
        let set = read_set(&b.recordings).unwrap();
        let seeded = seeded_check(
            &set,
            &set_tracks(&set, &TrackOptions::default()),
            &opts.scenarios.join(format!("{}-spring.ron", b.key)),
        );
        eprintln!(
            "{}: seeded ensemble inside {:.2}, Y at 0.8 s {:?}",
            b.board,
            seeded.fraction_xy,
            seeded.y_at_0_8.map(|d| (d.diff, d.half_width))
        );
        assert_eq!((seeded.runs, seeded.draws), (8, DrawSource::Seeded));
        assert!(seeded.passes, "{}: {:?}", b.board, seeded.failures);
        // The maxima are compared on observed, noise-carrying series on both sides:
        // both exist, and the ensemble's attack maximum carries the camera-velocity
        // noise (its mean is above the noise-free nominal run's).
        let (edge, attack) = (c.max_edge.unwrap(), c.max_attack.unwrap());
        assert!(edge.inside && attack.inside);
        let nominal_attack = score.max_attack.unwrap().sim_deg;
        assert!(
            attack.ensemble_mean > nominal_attack,
            "{} > {nominal_attack}",
            attack.ensemble_mean
        );
        // The seed of the set is never the ensemble's.
        assert_ne!(c.seed, b.provenance.as_ref().unwrap().seed);
        // DEM scenarios are absent here: not run, never faked.
        assert!(b
            .models
            .iter()
            .any(|(m, r)| m.name() == "dem" && matches!(r, ModelRun::NotRun { .. })));
    }
    let report = carve_harness::validate::report(&v);
    assert!(report.contains("## The check: like with like"));
    assert_eq!(report.matches("| **yes** |").count(), 3, "{report}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_set_made_with_other_friction_fails() {
    let dir = common::temp("ensemble-fail");
    // Truth μ_b 0.135 against the model's 0.122: about 10 % more friction.
    board_case(&dir, "r600", 0.135, 11);
    let set = read_set(&dir.join("recordings/r600")).unwrap();
    let track = TrackOptions::default();
    let trials = set_tracks(&set, &track);
    let scenario = dir.join("scenarios/r600-spring.ron");
    let c = check_scenario(
        &set,
        &trials,
        &scenario,
        &EnsembleOptions::default(),
        &track,
        0.01,
    )
    .unwrap();
    assert_eq!(c.draws, DrawSource::Recorded);
    let seeded = seeded_check(&set, &trials, &scenario);
    eprintln!(
        "seeded: inside {:.2}, {:?}",
        seeded.fraction_xy, seeded.failures
    );
    assert!(!seeded.passes && seeded.fraction_xy < 0.9);
    let b = band(&trials, 0.01).unwrap();
    let (nominal, _, _) = run_against(&set, &scenario, &track).unwrap();
    let s = score(&b, &trials, &nominal).unwrap();
    eprintln!(
        "mu 0.135 vs 0.122: ensemble inside {:.2} (X {:.2}, Y {:.2}), X at 0.8 s {:?}; \
         nominal inside {:.2}; failures {:?}",
        c.fraction_xy,
        c.fraction_x,
        c.fraction_y,
        c.x_at_0_8.map(|d| (d.diff, d.half_width)),
        s.fraction_xy,
        c.failures
    );
    assert!(!c.passes);
    assert!(c.fraction_xy < 0.9, "{}", c.fraction_xy);
    assert!(
        c.failures[0].contains("mean trajectory"),
        "{:?}",
        c.failures
    );
    // The model runs ahead: more friction in the truth slows the trials.
    let x = c.x_at_0_8.unwrap();
    assert!(x.diff > x.half_width, "{x:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped sets against the shipped spring scenarios at full mesh (27 runs of
/// 1.2 s; over a minute here, so in the long suite:
/// `cargo test -p carve-harness --test ensemble -- --ignored`; with
/// `CARVE_ENSEMBLE_SEEDED=1` it also prints the seeded ensembles of 8 and 16 runs).
#[test]
#[ignore]
fn shipped_sets_pass_the_shipped_spring_scenarios() {
    let dir = common::temp("ensemble-shipped");
    common::spring_scenarios(&dir, &BOARDS);
    let opts = Options {
        scenarios: dir.clone(),
        recordings: common::root().join("scenarios/recordings/synthetic-paper"),
        ..Options::default()
    };
    let v = validate(&opts).unwrap();
    eprintln!("{}", carve_harness::validate::report(&v));
    // The same with seeded draws (what a measured set would get), for the record
    // (docs/recordings.md): 72 more runs that assert nothing, so only when asked for.
    let seeded_runs: &[usize] = if std::env::var_os("CARVE_ENSEMBLE_SEEDED").is_some() {
        &[8, 16]
    } else {
        &[]
    };
    for &runs in seeded_runs {
        let seeded = validate(&Options {
            ensemble: EnsembleOptions {
                recorded_draws: false,
                runs,
                ..EnsembleOptions::default()
            },
            ..opts.clone()
        })
        .unwrap();
        for b in &seeded.boards {
            for (m, r) in &b.models {
                if let ModelRun::Ran {
                    check: Check::Checked(c),
                    ..
                } = r
                {
                    eprintln!(
                        "seeded {runs}: {} {}: inside {:.2} (outside at {:?}), passes {}, {:?}, {:.1} s",
                        b.board,
                        m.label(),
                        c.fraction_xy,
                        c.outside_s,
                        c.passes,
                        c.failures,
                        c.wall_s
                    );
                }
            }
        }
    }
    for b in &v.boards {
        for (m, r) in &b.models {
            if let ModelRun::Ran { check, .. } = r {
                assert_eq!(check.passes(), Some(true), "{} {}", b.board, m.label());
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The check's calibration: "trials" and ensembles both drawn from the spring model
/// itself (five and eight seeded runs through the rig, independent seeds), twelve
/// times. The family-wise level is 0.95, so about one failure in twenty is expected;
/// the stated limit is at most 2 of 12 (a check that fails its own model more often is
/// miscalibrated). R600 at 10 mm, 0.85 s.
#[test]
fn the_check_fails_its_own_model_rarely() {
    let dir = common::temp("ensemble-calibration");
    board_case(&dir, "r600", 0.122, 3);
    let set = read_set(&dir.join("recordings/r600")).unwrap();
    let scenario = dir.join("scenarios/r600-spring.ron");
    let rig = rig_for(&set).unwrap();
    let track = TrackOptions::default();
    let seeded = |runs: usize, seed: u64| {
        let opts = EnsembleOptions {
            recorded_draws: false,
            runs,
            seed,
            ..EnsembleOptions::default()
        };
        run_ensemble(&set, &scenario, &rig, &opts, &track).unwrap()
    };
    let mut failed = Vec::new();
    for k in 0..12u64 {
        let trials = seeded(5, 1000 + k);
        let ensemble = seeded(8, 2000 + k);
        let c = check(
            &trials,
            &ensemble,
            0.01,
            &EnsembleOptions::default(),
            RigSource::Provenance,
            DrawSource::Seeded,
            2000 + k,
        )
        .unwrap();
        eprintln!("pair {k}: inside {:.2}, passes {}", c.fraction_xy, c.passes);
        if !c.passes {
            failed.push((k, c.failures));
        }
    }
    eprintln!("failed {} of 12: {failed:?}", failed.len());
    assert!(failed.len() <= 2, "{failed:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The report says what a set's maker means for its rows: spring-made sets are the
/// harness checking itself (a fairer test: the DEM-made sets), DEM-made sets make the
/// spring rows the paper's own comparison (`docs/diagnosis.md`, "Across models").
#[test]
fn the_report_reads_dem_made_sets_as_the_papers_comparison() {
    let dir = common::temp("dem-made-words");
    common::spring_scenarios(&dir, &BOARDS);
    let opts = |set: &str| Options {
        scenarios: dir.clone(),
        recordings: common::root().join(format!("scenarios/recordings/{set}")),
        out: dir.join("out"),
        ensemble: EnsembleOptions {
            runs: 0,
            ..EnsembleOptions::default()
        },
        ..Options::default()
    };
    let dem = validate(&opts("dem-made")).unwrap();
    let text = carve_harness::validate::report(&dem);
    assert!(text.contains("come from the `dem` model"), "{text}");
    assert!(text.contains("the paper's own comparison"), "{text}");
    assert!(!text.contains("A fairer test"), "{text}");
    let spring = validate(&opts("synthetic-paper")).unwrap();
    let text = carve_harness::validate::report(&spring);
    assert!(
        text.contains("come from the `linear-spring` model"),
        "{text}"
    );
    assert!(text.contains("scenarios/recordings/dem-made"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

//! Bad input: recordings too short, too few trials for an
//! interval, a channel missing that a candidate needs. Each gives a clear statement of
//! what could not be judged and why, never a guessed verdict; a board mismatch and bad
//! options are refused with a typed error. Short spring runs on the coarse R600 board.

mod common;

use std::path::Path;
use std::time::Instant;

use carve_diagnose::{Channel, DiagnoseError, Effect, ModelKind, Options, Verdict};
use common::*;

/// The whole-verdict (effect: None) reasons of a diagnosis.
fn whole_reasons(d: &carve_diagnose::Diagnosis) -> Vec<&str> {
    d.not_judged
        .iter()
        .filter(|n| n.effect.is_none())
        .map(|n| n.reason.as_str())
        .collect()
}

/// Rewrites every trial CSV of a set without the columns named in `drop` (header and
/// rows); returns how many files were rewritten.
fn drop_columns(set: &Path, drop: &[&str]) -> usize {
    let mut files = 0;
    for entry in std::fs::read_dir(set).unwrap() {
        let p = entry.unwrap().path();
        if p.extension().and_then(|e| e.to_str()) != Some("csv") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let keep: Vec<bool> = header.iter().map(|h| !drop.contains(&h.trim())).collect();
        assert_eq!(
            keep.iter().filter(|k| !**k).count(),
            drop.len(),
            "{}: header {header:?} lacks some of {drop:?}",
            p.display()
        );
        let filter = |line: &str| -> String {
            line.split(',')
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(f, _)| f)
                .collect::<Vec<_>>()
                .join(",")
        };
        let mut out = filter(&header.join(","));
        out.push('\n');
        for line in lines {
            let fields = line.split(',').count();
            assert_eq!(fields, header.len(), "{}: {line}", p.display());
            out.push_str(&filter(line));
            out.push('\n');
        }
        std::fs::write(&p, out).unwrap();
        files += 1;
    }
    files
}

#[test]
fn recordings_too_short_are_not_judged() {
    let t0 = Instant::now();
    let dir = temp("bad-short");
    let base = truth_template(&dir, 0.12);
    let (b, set) = case("short", &dir, &base, &base, 3, 5);
    let d = diagnose(&b, &set, None);
    show(&d);
    assert_eq!(d.verdict, Verdict::NotJudged, "{}", d.verdict_text);
    assert!(
        (d.duration_s - 0.12).abs() < 1e-6,
        "covered span {} s",
        d.duration_s
    );
    assert_eq!(d.not_judged.len(), 1, "{:?}", d.not_judged);
    let nj = &d.not_judged[0];
    assert_eq!(nj.effect, None);
    assert!(
        nj.reason.contains("0.120 s") && nj.reason.contains("0.200 s"),
        "the reason names the covered span and the minimum: {}",
        nj.reason
    );
    assert!(d.verdict_text.contains("too short"), "{}", d.verdict_text);
    assert!(d.candidates.is_empty());
    assert!(d.found().is_none());
    assert!(d.refitted.is_none());
    assert!(d.baseline.is_none());
    assert!(d.simulations <= 1, "{} simulations", d.simulations);
    eprintln!("too short: {:.2} s", t0.elapsed().as_secs_f64());
}

#[test]
fn two_trials_give_an_interval_but_no_verdict() {
    let t0 = Instant::now();
    let dir = temp("bad-two");
    let base = truth_template(&dir, 0.4);
    let (b, set) = case("two", &dir, &base, &base, 2, 5);
    let d = diagnose(&b, &set, None);
    show(&d);
    assert_eq!(d.verdict, Verdict::NotJudged, "{}", d.verdict_text);
    assert_eq!(d.trials.len(), 2);
    assert!(!d.located.is_empty(), "2 trials give a 95% interval");
    assert_eq!(d.located.len(), d.channels.len());
    let reasons = whole_reasons(&d);
    assert_eq!(reasons.len(), 1, "{reasons:?}");
    assert!(
        reasons[0].starts_with("2 trials") && reasons[0].contains("at least 3"),
        "{}",
        reasons[0]
    );
    assert!(
        d.verdict_text.contains("at least 3"),
        "verdict text: {}",
        d.verdict_text
    );
    assert!(d.candidates.is_empty());
    assert!(d.refitted.is_none());
    assert!(d.baseline.is_none());
    assert_eq!(d.simulations, 1, "only the base scenario is run");
    eprintln!("two trials: {:.2} s", t0.elapsed().as_secs_f64());
}

#[test]
fn one_trial_gives_no_interval_and_no_verdict() {
    let t0 = Instant::now();
    let dir = temp("bad-one");
    let base = truth_template(&dir, 0.4);
    let (b, set) = case("one", &dir, &base, &base, 1, 5);
    let d = diagnose(&b, &set, None);
    show(&d);
    assert_eq!(d.verdict, Verdict::NotJudged, "{}", d.verdict_text);
    assert_eq!(d.trials.len(), 1);
    assert!(d.located.is_empty(), "1 trial gives no interval");
    assert!(d.first_departure.is_none());
    let reasons = whole_reasons(&d);
    assert!(
        reasons
            .iter()
            .any(|r| r.contains("confidence interval") && r.contains("at least 2 trials")),
        "a reason says an interval needs 2 trials: {reasons:?}"
    );
    assert!(
        reasons.iter().any(|r| r.contains("at least 3")),
        "a reason says a verdict needs 3 trials: {reasons:?}"
    );
    assert!(d.candidates.is_empty());
    assert!(d.refitted.is_none());
    eprintln!("one trial: {:.2} s", t0.elapsed().as_secs_f64());
}

#[test]
fn missing_accelerometer_leaves_the_slope_angle_unjudged() {
    let t0 = Instant::now();
    let dir = temp("bad-noacc");
    let base = truth_template(&dir, 1.0);
    let mut truth = base.clone();
    truth.slope.angle_deg = 23.5;
    let (b, set) = case("noacc", &dir, &truth, &base, 5, 11);
    let n = drop_columns(&set, &carve_harness::recording::ACCEL_COLUMNS);
    assert_eq!(n, 5);
    let effects = [Effect::Drag, Effect::Friction, Effect::SlopeAngle];
    let d = diagnose(&b, &set, Some(&effects));
    show(&d);
    for c in [Channel::AccX, Channel::AccZ] {
        assert!(!d.channels.contains(&c), "{c:?} compared: {:?}", d.channels);
    }
    assert!(d.channels.contains(&Channel::X));
    let slope: Vec<_> = d
        .not_judged
        .iter()
        .filter(|n| n.effect == Some(Effect::SlopeAngle))
        .collect();
    assert_eq!(slope.len(), 1, "{:?}", d.not_judged);
    assert!(slope[0].reason.contains("acc_x"), "{}", slope[0].reason);
    assert!(
        whole_reasons(&d)
            .iter()
            .any(|r| r.contains("no accelerometer columns")),
        "{:?}",
        d.not_judged
    );
    assert!(
        d.candidates
            .iter()
            .all(|c| !c.effects.contains(&Effect::SlopeAngle)),
        "slope_angle was fitted: {:?}",
        d.candidates.iter().map(|c| c.name()).collect::<Vec<_>>()
    );
    assert!(
        !d.attribution.iter().any(|t| t.effect == Effect::SlopeAngle),
        "slope_angle in the sparse regression"
    );
    // A steeper slope looks like a lower friction without the accelerometer: whatever
    // the verdict names, it must warn that the slope angle could not be judged.
    let best = d
        .found()
        .unwrap_or_else(|| panic!("a 0.5 deg steeper slope is explained: {}", d.verdict_text));
    assert_eq!(best.effects, vec![Effect::Friction], "{}", best.name());
    assert!(
        d.verdict_text.contains("Caution") && d.verdict_text.contains(Effect::SlopeAngle.label()),
        "the verdict names the unjudged slope angle: {}",
        d.verdict_text
    );
    eprintln!("no accelerometer: {:.2} s", t0.elapsed().as_secs_f64());
}

#[test]
fn recordings_of_another_board_are_refused() {
    let t0 = Instant::now();
    let dir = temp("bad-board");
    let truth = truth_template(&dir, 0.3);
    let (_, set) = case("board", &dir, &truth, &truth, 2, 5);
    let board = std::fs::read_to_string(dir.join("board.ron"))
        .unwrap()
        .replace("name: \"R600\"", "name: \"R999\"");
    assert!(board.contains("name: \"R999\""));
    let other = dir.join("r999.ron");
    std::fs::write(&other, board).unwrap();
    let mut base = truth.clone();
    base.board = other;
    base.sensor = None;
    base.scatter = None;
    let b = dir.join("r999-base.ron");
    write(&base, &b);
    let e = carve_diagnose::diagnose(&Options::new(&b, &set), &mut |_| {})
        .expect_err("another board is refused");
    match &e {
        DiagnoseError::BoardMismatch {
            recordings,
            scenario,
            recorded,
            simulated,
        } => {
            assert_eq!(recorded, "R600");
            assert_eq!(simulated, "R999");
            assert_eq!(recordings, &set);
            assert_eq!(scenario, &b);
        }
        other => panic!("not a board mismatch: {other:?}"),
    }
    let msg = e.to_string();
    assert!(msg.contains("R600") && msg.contains("R999"), "{msg}");
    eprintln!("board mismatch: {:.2} s", t0.elapsed().as_secs_f64());
}

#[test]
fn bad_options_are_refused_before_anything_is_read() {
    let missing = Path::new("/nonexistent/carve/base.ron");
    let set = Path::new("/nonexistent/carve/set");
    let mut opts = Options::new(missing, set);
    opts.effects.clear();
    match carve_diagnose::diagnose(&opts, &mut |_| {}) {
        Err(DiagnoseError::Option { name, valid, .. }) => {
            assert_eq!(name, "effects");
            assert!(
                valid.contains("drag") && valid.contains("plastic"),
                "{valid}"
            );
        }
        other => panic!("empty effects: {other:?}"),
    }
    let mut opts = Options::new(missing, set);
    opts.observe.grid_step_s = 0.0;
    match carve_diagnose::diagnose(&opts, &mut |_| {}) {
        Err(e @ DiagnoseError::Option { name, .. }) => {
            assert_eq!(name, "grid_step_s");
            assert!(e.to_string().contains("grid_step_s"), "{e}");
        }
        other => panic!("grid step 0: {other:?}"),
    }
    // An ensemble of one run is no average; one beyond the limit is refused too.
    for runs in [1, Options::MAX_ENSEMBLE + 1] {
        let mut opts = Options::new(missing, set);
        opts.ensemble_runs = runs;
        match carve_diagnose::diagnose(&opts, &mut |_| {}) {
            Err(e @ DiagnoseError::Option { name, .. }) => {
                assert_eq!(name, "ensemble_runs");
                assert!(
                    e.to_string()
                        .contains("0 (one nominal run per setting) or 2 to 256"),
                    "{e}"
                );
            }
            other => panic!("ensemble of {runs}: {other:?}"),
        }
    }
}

#[test]
fn plastic_sinkage_is_not_a_dem_term() {
    let why = Effect::Plastic
        .unsupported(ModelKind::Dem)
        .expect("plastic is unsupported on DEM");
    assert!(why.contains("DEM"), "{why}");
    assert_eq!(Effect::Plastic.unsupported(ModelKind::Spring), None);
    assert_eq!(Effect::Drag.unsupported(ModelKind::Dem), None);
    for e in Effect::ALL {
        if e.is_bed() {
            // The DEM bed's own parameters: not on the spring model, and not in a spring
            // scenario's catalogue at all.
            let why = e.unsupported(ModelKind::Spring).expect("a bed parameter");
            assert!(why.contains("DEM bed"), "{why}");
            assert_eq!(e.unsupported(ModelKind::Dem), None, "{e:?} on DEM");
        } else {
            assert_eq!(e.unsupported(ModelKind::Spring), None, "{e:?} on spring");
        }
    }
    let spring = Effect::catalogue(&Effect::ALL, ModelKind::Spring);
    let dem = Effect::catalogue(&Effect::ALL, ModelKind::Dem);
    assert!(spring.iter().all(|e| !e.is_bed()));
    assert_eq!(dem, Effect::ALL.to_vec());
    let bed: Vec<&str> = dem.iter().filter(|e| e.is_bed()).map(|e| e.key()).collect();
    assert_eq!(
        bed,
        [
            "particle_friction",
            "base_friction",
            "particle_stiffness",
            "particle_damping",
            "rolling_resistance"
        ]
    );
}

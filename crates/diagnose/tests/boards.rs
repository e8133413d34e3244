//! Several boards at once: the three boards' spring-model sets, one shared concealed
//! effect (board–snow friction Δμ, the snow's) and one board's own (R1000's centre of
//! gravity across). One diagnosis over the three scenarios and sets must find both,
//! the friction as one value for every board and the cog shift as R1000's alone, and
//! the friction must carry over to a board it was not fitted on (held out by board).

mod common;

use std::path::Path;

use carve_diagnose::boards::BoardTerm;
use carve_diagnose::{Effect, Options, Verdict};
use carve_scenario::{Scenario, SnowModel};
use common::*;

/// The concealed shared friction change.
const DELTA_MU: f64 = 0.02;
/// R1000's concealed cog shift across, m.
const COG_Y: f64 = 0.003;
/// Stated tolerances: the shared friction within 10 %, the cog shift within 20 %.
const MU_TOL: f64 = 0.10;
const COG_TOL: f64 = 0.20;

/// A board's shipped spring truth scenario on its 10 mm mesh, `duration` s long.
fn truth(dir: &Path, board: &str, duration: f64) -> Scenario {
    let bp = coarse_mesh(dir, board, &format!("{board}-board.ron"));
    let mut s =
        carve_scenario::load(&root().join(format!("scenarios/truth/{board}-spring-truth.ron")))
            .unwrap();
    s.board = bp;
    s.duration_s = duration;
    s
}

#[test]
fn a_shared_friction_and_one_boards_cog_are_told_apart() {
    let t0 = std::time::Instant::now();
    let dir = temp("boards");
    let cases = board_cases(
        &dir,
        &["r600", "r1000", "rst"],
        |board| truth(&dir, board, 0.8),
        |board, t| {
            if let SnowModel::LinearSpring { mu_b, .. } = &mut t.snow {
                *mu_b += DELTA_MU;
            }
            if board == "r1000" {
                t.effects.cog_shift_m[1] += COG_Y;
            }
        },
        4,
        40,
    );
    let mut opts = Options::new(&cases[0].scenario, &cases[0].recordings);
    opts.effects = vec![Effect::Friction, Effect::Drag, Effect::CogY];
    let d = carve_diagnose::diagnose_boards(&cases, &opts, &mut |l| eprintln!("{l}"))
        .expect("diagnose boards");
    for c in &d.candidates {
        let p: Vec<String> = c
            .parameters
            .iter()
            .map(|p| format!("{} {:+.5} ± {:.5}", p.name, p.change, p.change_se))
            .collect();
        eprintln!(
            "  {:<28} score {:>9.1} loss {:.3} (p {:.1e}) by board {:.3} (p {:.1e}) sig {} [{}]",
            c.name,
            c.score,
            c.heldout_loss,
            c.p_value,
            c.heldout_loss_by_board,
            c.p_value_by_board,
            c.significant,
            p.join(", ")
        );
    }
    assert_eq!(d.verdict, Verdict::MissingPhysics, "{}", d.verdict_text);
    let best = d.found().unwrap();
    let mut terms = best.terms.clone();
    terms.sort();
    let want = vec![
        BoardTerm {
            effect: Effect::Friction,
            board: None,
        },
        BoardTerm {
            effect: Effect::CogY,
            board: Some(1),
        },
    ];
    assert_eq!(terms, want, "found {}", best.name);
    let value = |e: Effect| {
        best.parameters
            .iter()
            .find(|p| p.effect == e)
            .map(|p| p.change)
            .unwrap()
    };
    let mu = value(Effect::Friction);
    assert!(
        (mu - DELTA_MU).abs() <= MU_TOL * DELTA_MU,
        "shared friction {mu} for {DELTA_MU} (tolerance {:.0} %)",
        MU_TOL * 100.0
    );
    let cog = value(Effect::CogY);
    assert!(
        (cog - COG_Y).abs() <= COG_TOL * COG_Y,
        "R1000 cog shift {cog} for {COG_Y} (tolerance {:.0} %)",
        COG_TOL * 100.0
    );
    let cog_board = best
        .parameters
        .iter()
        .find(|p| p.effect == Effect::CogY)
        .and_then(|p| p.board.clone());
    assert_eq!(cog_board.as_deref(), Some("R1000"));
    // Fitted on two boards, the friction predicts the third.
    assert!(
        best.p_value_by_board < opts.alpha && best.heldout_loss_by_board < 0.5 * d.baseline_loss,
        "held out by board: {} (p {}) against the base's {}",
        best.heldout_loss_by_board,
        best.p_value_by_board,
        d.baseline_loss
    );
    assert_eq!(d.refitted.len(), 3);
    // Nominal runs: no ensemble noise in the uncertainty.
    assert!(best.parameters.iter().all(|p| p.change_se_ensemble == 0.0));
    eprintln!(
        "boards: {} simulations, {:.1} s",
        d.simulations,
        t0.elapsed().as_secs_f64()
    );
}

/// With an ensemble (`Options::ensemble_runs`) the several-board diagnosis runs every
/// board's settings as the mean of its own seeded release draws, and its uncertainty
/// holds each board's ensemble noise: the spring model is smooth, so the shared
/// friction is still found, and the members (started apart by the draws) give a noise
/// term above zero.
#[test]
fn an_ensemble_over_several_boards_holds_its_own_noise_in_the_uncertainty() {
    let dir = temp("boards-ensemble");
    let cases = board_cases(
        &dir,
        &["r600", "rst"],
        |board| truth(&dir, board, 0.4),
        |_, t| {
            if let SnowModel::LinearSpring { mu_b, .. } = &mut t.snow {
                *mu_b += DELTA_MU;
            }
        },
        4,
        60,
    );
    let mut opts = Options::new(&cases[0].scenario, &cases[0].recordings);
    opts.effects = vec![Effect::Friction];
    opts.ensemble_runs = 3;
    let d = carve_diagnose::diagnose_boards(&cases, &opts, &mut |l| eprintln!("{l}"))
        .expect("diagnose boards");
    assert_eq!(d.verdict, Verdict::MissingPhysics, "{}", d.verdict_text);
    let best = d.found().unwrap();
    let p = &best.parameters[0];
    eprintln!(
        "ensemble over boards: {:+.5} ± {:.5} (the ensembles' part {:.6}), {} simulations",
        p.change, p.change_se, p.change_se_ensemble, d.simulations
    );
    assert_eq!(p.effect, Effect::Friction);
    assert!(
        (p.change - DELTA_MU).abs() <= MU_TOL * DELTA_MU,
        "shared friction {} for {DELTA_MU}",
        p.change
    );
    assert!(p.change_se_ensemble > 0.0, "{p:?}");
    assert!(p.change_se >= p.change_se_ensemble, "{p:?}");
    assert_eq!(d.simulations % 3, 0, "{}", d.simulations);
}

/// The evidence case: a shared friction change small enough that R1000's own cog shift
/// dominates the pooled loss, yet large enough that R600's X and speed leave their band
/// (band RMS 6.6 and 2.3 in the base).
const SMALL_MU: f64 = 0.003;
/// R1000's concealed cog shift across in the evidence case, m.
const COG_Y_LARGE: f64 = 0.005;

/// R600 and R1000 with a small shared friction change and R1000's cog shifted across
/// concealed, judged with the cog terms alone (friction left out of the catalogue).
/// `cog_y@R1000` passes the paired test (alpha 0.05: eight trials, four of them
/// unchanged by it) and the materiality with no parameter flagged, but its fit leaves
/// R600's X outside the band, which no term of it acts on: it must not be the answer,
/// and the verdict and report.md must say why.
#[test]
fn a_boards_own_term_that_leaves_another_board_outside_its_band_is_not_the_answer() {
    let t0 = std::time::Instant::now();
    let dir = temp("boards-evidence");
    let cases = board_cases(
        &dir,
        &["r600", "r1000"],
        |board| truth(&dir, board, 0.8),
        |board, t| {
            if let SnowModel::LinearSpring { mu_b, .. } = &mut t.snow {
                *mu_b += SMALL_MU;
            }
            if board == "r1000" {
                t.effects.cog_shift_m[1] += COG_Y_LARGE;
            }
        },
        4,
        60,
    );
    let mut opts = Options::new(&cases[0].scenario, &cases[0].recordings);
    opts.effects = vec![Effect::CogY];
    opts.alpha = 0.05;
    let d = carve_diagnose::diagnose_boards(&cases, &opts, &mut |l| eprintln!("{l}"))
        .expect("diagnose boards");
    for c in &d.candidates {
        eprintln!(
            "  {:<24} score {:>8.1} loss {:.3} (p {:.1e}) improvement {:.2} sig {} \
             flags {:?} ruled out {:?}",
            c.name,
            c.score,
            c.heldout_loss,
            c.p_value,
            c.improvement,
            c.significant,
            c.flags,
            c.ruled_out
        );
    }
    eprintln!("verdict {:?}: {}", d.verdict, d.verdict_text);
    let own = d
        .candidates
        .iter()
        .find(|c| c.name == "cog_y@R1000")
        .expect("cog_y@R1000 refined");
    // Everything but the evidence would make it the answer.
    assert!(
        own.p_value < opts.alpha && own.improvement >= opts.materiality && own.flags.is_empty(),
        "cog_y@R1000 is not a candidate the evidence alone sets aside: p {}, improvement \
         {}, flags {:?}",
        own.p_value,
        own.improvement,
        own.flags
    );
    let why = own.ruled_out.as_deref().expect("cog_y@R1000 ruled out");
    assert!(
        why.contains("on R600") && why.contains("X (") && !why.contains("on R1000"),
        "{why}"
    );
    assert!(!own.significant);
    assert!(
        d.found().is_none_or(|f| f.ruled_out.is_none()),
        "{}",
        d.verdict_text
    );
    assert_eq!(d.verdict, Verdict::Unexplained, "{}", d.verdict_text);
    assert!(
        d.verdict_text.contains("cog_y@R1000 is ruled out: on R600"),
        "{}",
        d.verdict_text
    );
    let files = carve_diagnose::boards::write_boards_outputs(&d, &dir.join("out")).unwrap();
    let md =
        std::fs::read_to_string(files.iter().find(|p| p.ends_with("report.md")).unwrap()).unwrap();
    assert!(md.contains("Ruled out: cog_y@R1000: on R600"), "{md}");
    eprintln!(
        "boards evidence: {} simulations, {:.1} s",
        d.simulations,
        t0.elapsed().as_secs_f64()
    );
}

/// A shared term that explains part of the gap is not read as the whole story: the
/// truth has a friction 0.02 higher and a snow that pushes along the slope's normal
/// (`reaction: SurfaceNormal`, no board turns), which no term models. The verdict may
/// name the friction, but it must say that more is missing and name the channels the
/// refit leaves outside a board's band, as a single-board verdict does.
#[test]
fn a_partial_answer_over_several_boards_names_what_it_leaves() {
    let dir = temp("boards-partial");
    let cases = board_cases(
        &dir,
        &["r600", "rst"],
        |board| truth(&dir, board, 0.8),
        |_, t| {
            if let SnowModel::LinearSpring { mu_b, reaction, .. } = &mut t.snow {
                *mu_b += DELTA_MU;
                *reaction = carve_terrain::ReactionDirection::SurfaceNormal;
            }
        },
        4,
        60,
    );
    let mut opts = Options::new(&cases[0].scenario, &cases[0].recordings);
    opts.effects = vec![Effect::Friction, Effect::Drag, Effect::CogY];
    let d = carve_diagnose::diagnose_boards(&cases, &opts, &mut |l| eprintln!("{l}"))
        .expect("diagnose boards");
    eprintln!("{}", d.verdict_text);
    assert_eq!(d.verdict, Verdict::MissingPhysics, "{}", d.verdict_text);
    let best = d.found().unwrap();
    assert!(
        best.heldout_loss > opts.mismatch_loss,
        "{}",
        best.heldout_loss
    );
    assert!(d.residual_mismatch);
    let text = &d.verdict_text;
    assert!(text.contains("more physics is missing"), "{text}");
    // The channels named are those the refit leaves outside a board's band.
    assert!(text.contains("Outside the band after the refit"), "{text}");
    for (bi, b) in d.boards.iter().enumerate() {
        for (key, &v) in &best.band_rms[bi] {
            let label = carve_diagnose::Channel::ALL
                .into_iter()
                .find(|c| c.key() == key)
                .unwrap()
                .label();
            let named = format!("{} {v:.2}", b.name);
            assert_eq!(
                text.contains(&named) && text.contains(label),
                v > 1.0,
                "{label} on {}: band RMS {v}: {text}",
                b.name
            );
        }
    }
}

//! Several boards at once: the three boards' spring-model sets, one shared concealed
//! effect (board–snow friction Δμ, the snow's) and one board's own (R1000's centre of
//! gravity across). One diagnosis over the three scenarios and sets must find both,
//! the friction as one value for every board and the cog shift as R1000's alone, and
//! the friction must carry over to a board it was not fitted on (held out by board).

mod common;

use std::path::Path;

use carve_diagnose::boards::BoardTerm;
use carve_diagnose::{BoardCase, Effect, Options, Verdict};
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
    let text = std::fs::read_to_string(root().join(format!("scenarios/boards/{board}.ron")))
        .unwrap()
        .replace("resolution_m: 0.0035", "resolution_m: 0.01");
    assert!(text.contains("resolution_m: 0.01"));
    let bp = dir.join(format!("{board}-board.ron"));
    std::fs::write(&bp, text).unwrap();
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
    let mut cases = Vec::new();
    for (i, board) in ["r600", "r1000", "rst"].iter().enumerate() {
        let base = truth(&dir, board, 0.8);
        let mut t = base.clone();
        if let SnowModel::LinearSpring { mu_b, .. } = &mut t.snow {
            *mu_b += DELTA_MU;
        }
        if *board == "r1000" {
            t.effects.cog_shift_m[1] += COG_Y;
        }
        let (b, set) = case(board, &dir, &t, &base, 4, 40 + i as u64);
        cases.push(BoardCase {
            scenario: b,
            recordings: set,
        });
    }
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
    eprintln!(
        "boards: {} simulations, {:.1} s",
        d.simulations,
        t0.elapsed().as_secs_f64()
    );
}

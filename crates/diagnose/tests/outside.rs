//! Physics outside the catalogue: the truth's snow pushes along the slope's normal
//! instead of the base element's (`reaction: SurfaceNormal`), which no candidate
//! models. diagnose must never call the gap explained: either no candidate explains it
//! (verdict "unexplained"), or the nearest proxy is named with the remaining mismatch
//! stated.

mod common;

use carve_diagnose::{Channel, Effect, Verdict};
use carve_scenario::SnowModel;
use carve_terrain::ReactionDirection;
use common::*;

fn surface_normal_case(name: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = temp(name);
    let base = truth_template(&dir, 1.0);
    let mut truth = base.clone();
    if let SnowModel::LinearSpring { reaction, .. } = &mut truth.snow {
        *reaction = ReactionDirection::SurfaceNormal;
    }
    case(name, &dir, &truth, &base, 5, 11)
}

#[test]
fn a_proxy_is_named_with_the_mismatch_it_leaves() {
    let (b, set) = surface_normal_case("outside-proxy");
    let d = diagnose(&b, &set, None);
    show(&d);
    let best = &d.candidates[0];
    assert!(
        best.heldout_loss > d.options.mismatch_loss,
        "the proxy fits too well: {}",
        best.heldout_loss
    );
    match d.verdict {
        Verdict::MissingPhysics => {
            assert!(d.residual_mismatch);
            assert!(
                d.verdict_text.contains("outside the catalogue"),
                "{}",
                d.verdict_text
            );
        }
        Verdict::Unexplained => {}
        v => panic!("verdict {v:?}: {}", d.verdict_text),
    }
}

#[test]
fn no_candidate_explaining_it_gives_unexplained() {
    let (b, set) = surface_normal_case("outside-none");
    // Effects that act down the fall line cannot make a board stop turning.
    let d = diagnose(
        &b,
        &set,
        Some(&[Effect::Drag, Effect::Friction, Effect::SlopeAngle]),
    );
    show(&d);
    assert_eq!(d.verdict, Verdict::Unexplained, "{}", d.verdict_text);
    assert!(d.refitted.is_none());
    assert!(d.first_departure.is_some());
    let y = d.located.iter().find(|l| l.channel == Channel::Y).unwrap();
    assert!(y.first_exit_s.is_some(), "Y must depart: {}", y.words);
    assert!(d.verdict_text.contains("outside the catalogue"));
    // The spring model's runs are smooth in every candidate, so the verdict may say the
    // physics lies outside the catalogue: each candidate was checked (one more run).
    for m in &d.smoothness {
        eprintln!(
            "smoothness {}: departure {:.4}",
            m.effect.key(),
            m.departure
        );
    }
    assert_eq!(d.smoothness.len(), 3, "{:?}", d.smoothness);
    assert!(
        d.smoothness.iter().all(|m| m.smooth && m.departure < 0.1),
        "{:?}",
        d.smoothness
    );
    assert!(!d.verdict_text.contains("chaotic"));
}

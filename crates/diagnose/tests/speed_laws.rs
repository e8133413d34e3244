//! The catalogue's friction laws and the marker term, each concealed alone in the
//! truth: ranked first, its parameter within the stated tolerance, the trajectory error
//! reduced. And the evidence rule: a friction falling with speed is never explained by
//! a camera time offset, even when the catalogue has no friction law to offer.

mod common;

use carve_diagnose::{Effect, Verdict};
use carve_scenario::FrictionLaw;
use common::*;

const DURATION: f64 = 1.0;

fn law(slope: f64, excess: f64) -> Option<FrictionLaw> {
    Some(FrictionLaw {
        slope_per_m_s: slope,
        static_excess: excess,
        decay_speed_m_s: 0.2,
    })
}

/// A case (5 trials, seed 11) whose truth has the friction law `l`; returns the base
/// scenario and the set.
fn law_case(name: &str, l: Option<FrictionLaw>) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = temp(name);
    let base = truth_template(&dir, DURATION);
    let mut truth = base.clone();
    truth.effects.friction_law = l;
    case(name, &dir, &truth, &base, 5, 11)
}

/// Tolerance 15 % of the truth; RMSE at least halved.
#[test]
fn friction_falling_linearly_with_speed_is_found() {
    let (b, set) = law_case("falling-slope", law(-0.02, 0.0));
    let d = diagnose(&b, &set, None);
    assert_found(&d, Effect::SpeedFriction, -0.02, 0.15, 2.0);
    let best = d.found().unwrap();
    assert_eq!(best.parameters[0].field, "slope_per_m_s");
    let law = d.refitted.as_ref().unwrap().effects.friction_law.unwrap();
    assert!((law.slope_per_m_s + 0.02).abs() < 0.003, "{law:?}");
}

/// Static-to-dynamic decay μ_s − μ_d = 0.05 over v_s = 0.2 m/s. Tolerance 15 %; RMSE
/// at least halved; never a time offset.
#[test]
fn static_to_dynamic_friction_is_found() {
    let (b, set) = law_case("static", law(0.0, 0.05));
    let d = diagnose(&b, &set, None);
    assert_found(&d, Effect::StaticFriction, 0.05, 0.15, 2.0);
    assert!(
        !d.verdict_text.contains("camera times"),
        "{}",
        d.verdict_text
    );
    assert!(d.verdict_text.contains("Caveat"), "{}", d.verdict_text);
}

/// The failure this guards against: a friction falling with speed (static-to-dynamic), diagnosed
/// with a catalogue that has no friction law to offer (drag, friction, slope, cog,
/// time offset). Whatever wins, no candidate with the camera time offset may be
/// significant: the accelerometer's specific force, which no camera clock moves,
/// disagrees with every such fit.
#[test]
fn falling_friction_is_never_explained_by_a_time_offset() {
    let (b, set) = law_case("static-no-law", law(0.0, 0.05));
    let effects = [
        Effect::Drag,
        Effect::Friction,
        Effect::SlopeAngle,
        Effect::CogY,
        Effect::TimeOffset,
    ];
    let d = diagnose(&b, &set, Some(&effects));
    show(&d);
    for c in &d.candidates {
        if c.effects.contains(&Effect::TimeOffset) {
            assert!(!c.significant, "{} is significant", c.name());
        }
    }
    assert!(
        !d.verdict_text.contains("camera times"),
        "{}",
        d.verdict_text
    );
    // Some time-offset candidate must have been considered and set aside by the
    // evidence (not merely out-scored), naming the channel it cannot move.
    let ruled: Vec<&str> = d
        .candidates
        .iter()
        .filter(|c| c.effects.contains(&Effect::TimeOffset))
        .filter_map(|c| c.ruled_out.as_deref())
        .collect();
    assert!(!ruled.is_empty(), "no time-offset candidate ruled out");
    assert!(
        ruled.iter().any(|w| w.contains("specific force")),
        "{ruled:?}"
    );
}

/// The marker sits 5 mm higher than the metadata says. Tolerance 10 %; the verdict is
/// the measurement term and advises correcting `marker_offset_m`, and the refitted
/// scenario carries no physics change.
#[test]
fn wrong_marker_offset_is_found_as_the_marker_term() {
    let dir = temp("marker");
    let base = truth_template(&dir, DURATION);
    let mut truth = base.clone();
    if let Some(s) = &mut truth.sensor {
        s.marker_offset_m = [0.0, 0.0, 0.045];
    }
    let (b, set) = case("marker", &dir, &truth, &base, 5, 11);
    // The rig's documented offset is the nominal 40 mm.
    let meta = set.join("metadata.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&meta).unwrap()).unwrap();
    m["marker_offset_m"] = serde_json::json!([0.0, 0.0, 0.04]);
    std::fs::write(&meta, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let d = diagnose(&b, &set, None);
    show(&d);
    assert_eq!(d.verdict, Verdict::MissingPhysics, "{}", d.verdict_text);
    let best = d.found().unwrap();
    assert_eq!(best.effects, vec![Effect::MarkerZ], "{}", best.name());
    let got = best.parameters[0].change;
    assert!(
        (got - 0.005).abs() <= 0.1 * 0.005,
        "recovered {got} m, truth 0.005 m"
    );
    assert!(
        d.verdict_text.contains("marker_offset_m"),
        "{}",
        d.verdict_text
    );
    let refit = d.refitted.as_ref().unwrap();
    let mut plain = carve_scenario::load(&b).unwrap();
    plain.name = refit.name.clone();
    plain.board = refit.board.clone();
    assert_eq!(refit, &plain, "a measurement term changes no physics");
}

/// Static-to-dynamic friction with a decay speed other than the default: μ_s − μ_d =
/// 0.05 over v_s = 0.4 m/s (the base's law would hold 0.2). Forward selection adds the
/// decay speed to the static excess. Tolerances: 15 % on the excess, 20 % on v_s.
#[test]
fn static_friction_with_its_decay_speed_is_found() {
    let (b, set) = law_case(
        "static-decay",
        Some(FrictionLaw {
            decay_speed_m_s: 0.4,
            ..law(0.0, 0.05).unwrap()
        }),
    );
    let d = diagnose(&b, &set, None);
    show(&d);
    let best = found_set(&d, &[Effect::StaticFriction, Effect::StaticDecay]);
    for p in &best.parameters {
        let (truth, tol) = match p.effect {
            Effect::StaticFriction => (0.05, 0.15),
            _ => (0.4, 0.2),
        };
        assert!(
            (p.value - truth).abs() <= tol * truth,
            "{}: {} against {truth}",
            p.field,
            p.value
        );
    }
    assert!(!d.verdict_text.contains("is held at"), "{}", d.verdict_text);
    let law = d.refitted.as_ref().unwrap().effects.friction_law.unwrap();
    assert!((law.decay_speed_m_s - 0.4).abs() <= 0.08, "{law:?}");
}

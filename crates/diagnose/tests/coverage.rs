//! Honest uncertainties: over concealed cases of three effects and three seeds each,
//! the fraction of recovered parameters within 2 s.e. of the truth. With five trials
//! the jackknife s.e. is a 4-degree-of-freedom estimate: P(|t₄| ≤ 2) = 0.884, so about
//! 8 of 9 are expected within; the stated level is at least 6 of 9 (a miss beyond 3 s.e.
//! in more than a third of the cases would mean the s.e. understate the error).

mod common;

use carve_diagnose::Effect;
use carve_scenario::Drag;
use common::*;

type Conceal = fn(&mut carve_scenario::Scenario);

#[test]
fn recovered_parameters_lie_within_two_standard_errors() {
    let cases: [(Effect, f64, Conceal); 3] = [
        (Effect::Drag, 0.02, |t| {
            t.effects.drag = Some(Drag {
                air_density_kg_m3: 1.2,
                cd_area_m2: 0.02,
            })
        }),
        (Effect::CogY, 0.003, |t| t.effects.cog_shift_m[1] = 0.003),
        (Effect::TimeOffset, 0.015, |t| {
            if let Some(s) = &mut t.sensor {
                s.camera_time_offset_s = 0.015;
            }
        }),
    ];
    let dir = temp("coverage");
    let base = truth_template(&dir, 0.8);
    let (mut within, mut n) = (0, 0);
    for (effect, truth_change, conceal) in cases {
        let mut truth = base.clone();
        conceal(&mut truth);
        for seed in [21, 22, 23] {
            let name = format!("{}-{seed}", effect.key());
            let (b, set) = case(&name, &dir, &truth, &base, 5, seed);
            let d = diagnose(&b, &set, Some(&[effect]));
            let best = d
                .found()
                .unwrap_or_else(|| panic!("{name}: {}", d.verdict_text));
            let p = &best.parameters[0];
            let z = (p.change - truth_change) / p.change_se;
            eprintln!(
                "{name}: {:.6} ± {:.6} (truth {truth_change}): {z:+.2} s.e.",
                p.change, p.change_se
            );
            n += 1;
            within += usize::from(z.abs() <= 2.0);
        }
    }
    eprintln!("coverage: {within} of {n} within 2 s.e.");
    assert!(within * 3 >= n * 2, "{within} of {n} within 2 s.e.");
}

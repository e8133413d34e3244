//! The same scenario and recordings give the same diagnosis whatever the thread count:
//! the forward runs are deterministic and their results are collected in a fixed order.

mod common;

use carve_diagnose::{Effect, Options};
use carve_scenario::Drag;
use common::*;

#[test]
fn one_and_two_threads_give_the_same_diagnosis() {
    let dir = temp("threads");
    let base = truth_template(&dir, 0.6);
    let mut truth = base.clone();
    truth.effects.drag = Some(Drag {
        air_density_kg_m3: 1.2,
        cd_area_m2: 0.05,
    });
    let (b, set) = case("threads", &dir, &truth, &base, 4, 2);
    let mut opts = Options::new(&b, &set);
    opts.effects = vec![Effect::Drag, Effect::Friction, Effect::CogY];
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let d = pool.install(|| carve_diagnose::diagnose(&opts, &mut |_| {}).unwrap());
        serde_json::to_string(&d).unwrap()
    };
    let (one, two) = (run(1), run(2));
    let v: serde_json::Value = serde_json::from_str(&one).unwrap();
    assert_eq!(v["verdict"], "missing_physics", "{}", v["verdict_text"]);
    assert_eq!(v["candidates"][0]["effect"], "drag");
    assert_eq!(one, two, "report.json differs between 1 and 2 threads");
}

//! The spring scenarios of the comparison across models (`scenarios/across-models/`,
//! `docs/diagnosis.md`, "Across models") are the paper's spring scenarios with the board
//! held level at the start, as the DEM placement holds it, and nothing else changed.

use std::path::Path;

fn root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn across_models_spring_scenarios_are_the_paper_ones_held_level() {
    for b in ["r600", "r1000", "rst"] {
        let level = carve_scenario::load(
            &root().join(format!("scenarios/across-models/{b}-spring-level.ron")),
        )
        .unwrap();
        let paper =
            carve_scenario::load(&root().join(format!("scenarios/paper/{b}-spring.ron"))).unwrap();
        assert!(level.start.hold_level && level.start.settle, "{b}");
        assert!(!paper.start.hold_level, "{b}");
        let mut back = level.clone();
        back.start.hold_level = false;
        back.name = paper.name.clone();
        assert_eq!(back, paper, "{b}");
    }
}

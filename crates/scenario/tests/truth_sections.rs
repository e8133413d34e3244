//! The optional truth sections (`sensor`, `scatter`) of a scenario: absent in ordinary
//! scenarios, parsed and range-checked with the field's line in truth scenarios.

use std::path::Path;

fn root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

#[test]
fn ordinary_scenarios_have_no_truth_sections() {
    for b in ["r600", "r1000", "rst"] {
        let s =
            carve_scenario::load(&root().join(format!("scenarios/paper/{b}-spring.ron"))).unwrap();
        assert!(s.sensor.is_none() && s.scatter.is_none());
    }
}

#[test]
fn truth_scenarios_parse() {
    for b in ["r600", "r1000", "rst"] {
        let p = root().join(format!("scenarios/truth/{b}-spring-truth.ron"));
        let s = carve_scenario::load(&p).unwrap();
        let sensor = s.sensor.unwrap();
        assert_eq!(sensor.camera_rate_hz, 100.0);
        assert_eq!(sensor.marker_offset_m, [0.0, 0.0, 0.04]);
        assert_eq!(s.scatter.unwrap().ballast_angle_deg, 1.0);
        // The truth scenario is the paper scenario plus the two sections.
        let paper =
            carve_scenario::load(&root().join(format!("scenarios/paper/{b}-spring.ron"))).unwrap();
        assert_eq!(s.snow, paper.snow);
        assert_eq!(s.start, paper.start);
        assert_eq!(s.duration_s, paper.duration_s);
    }
}

#[test]
fn bad_truth_fields_name_their_line() {
    let p = root().join("scenarios/truth/r600-spring-truth.ron");
    let text = std::fs::read_to_string(&p).unwrap();
    let line_of = |needle: &str| {
        text.lines()
            .position(|l| l.contains(needle))
            .map(|i| i + 1)
            .unwrap()
    };
    let bad = text.replace("camera_rate_hz: 100.0", "camera_rate_hz: -5.0");
    let e = carve_scenario::parse(&bad, &p).unwrap_err().to_string();
    assert!(
        e.contains(&format!(
            ":{}: field `sensor.camera_rate_hz`",
            line_of("camera_rate_hz")
        )),
        "{e}"
    );
    let bad = text.replace("heading_deg: 0.2", "heading_deg: 99.0");
    let e = carve_scenario::parse(&bad, &p).unwrap_err().to_string();
    assert!(e.contains("scatter.heading_deg"), "{e}");
    // A bed per trial needs a poured DEM bed: refused on the spring snow, naming the
    // field, its line and what would be valid.
    let bad = text.replace(
        "ballast_angle_deg: 1.0)",
        "ballast_angle_deg: 1.0,\n    bed_per_trial: true)",
    );
    assert_ne!(bad, text);
    let e = carve_scenario::parse(&bad, &p).unwrap_err().to_string();
    assert!(
        e.contains(&format!(
            ":{}: field `scatter.bed_per_trial`",
            line_of("ballast_angle_deg") + 1
        )) && e.contains("Poured or Strip"),
        "{e}"
    );
    let bad = text.replace("camera_noise_m: 3e-4,", "camera_noise_m: 3e-4, lens: 2,");
    let e = carve_scenario::parse(&bad, &p).unwrap_err().to_string();
    assert!(e.contains("lens"), "{e}");
}

#[test]
fn dem_truth_scenarios_are_the_paper_dem_scenarios() {
    // The DEM-made recordings (scenarios/recordings/dem-made) stand for the paper's DEM
    // runs only if their truth is the shipped DEM scenario, field for field, plus the
    // spring truths' rig and scatter (docs/diagnosis.md, "Across models").
    for b in ["r600", "r1000", "rst"] {
        let truth =
            carve_scenario::load(&root().join(format!("scenarios/truth/{b}-dem-truth.ron")))
                .unwrap();
        let paper =
            carve_scenario::load(&root().join(format!("scenarios/paper/{b}-dem.ron"))).unwrap();
        let spring =
            carve_scenario::load(&root().join(format!("scenarios/truth/{b}-spring-truth.ron")))
                .unwrap();
        assert_eq!(truth.sensor, spring.sensor, "{b}");
        // Every trial pours its own bed, as every real trial rides snow made afresh; the
        // rest of the scatter is the spring truths'.
        let mut scatter = truth.scatter.clone().unwrap();
        assert!(scatter.bed_per_trial, "{b}");
        assert!(!spring.scatter.as_ref().unwrap().bed_per_trial, "{b}");
        scatter.bed_per_trial = false;
        assert_eq!(Some(scatter), spring.scatter, "{b}");
        let mut bare = truth.clone();
        bare.sensor = None;
        bare.scatter = None;
        bare.name = paper.name.clone();
        assert_eq!(bare, paper, "{b}");
    }
}

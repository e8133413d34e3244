//! The `effects` section (`docs/effects.md`): parsed with defaults, range-checked with
//! the field's line, round-tripped through `ron::ser`, applied by `prepare` and recorded
//! in `summary.json`.

use std::path::{Path, PathBuf};

use carve_scenario::{parse, Drag, Effects, ScenarioError, SnowModel, SpeedFriction};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn paper_text() -> String {
    std::fs::read_to_string(root().join("scenarios/paper/r600-spring.ron")).unwrap()
}

/// The paper scenario with an `effects` section inserted before `duration_s`.
fn with_effects(section: &str) -> String {
    let text = paper_text();
    assert!(text.contains("    duration_s:"));
    text.replacen(
        "    duration_s:",
        &format!("    effects: {section},\n    duration_s:"),
        1,
    )
}

fn paper_path() -> PathBuf {
    root().join("scenarios/paper/r600-spring.ron")
}

#[test]
fn section_parses_with_defaults() {
    let s = parse(&paper_text(), &paper_path()).unwrap();
    assert_eq!(s.effects, Effects::default());
    assert!(s.effects.is_off());
    let s = parse(
        &with_effects(
            "(drag: Some((cd_area_m2: 0.01)), speed_friction: Some((mu_per_m_s: 0.02)), \
             cog_shift_m: (0.0, 0.003, 0.0))",
        ),
        &paper_path(),
    )
    .unwrap();
    assert_eq!(
        s.effects,
        Effects {
            drag: Some(Drag {
                air_density_kg_m3: 1.2,
                cd_area_m2: 0.01
            }),
            speed_friction: Some(SpeedFriction { mu_per_m_s: 0.02 }),
            friction_law: None,
            cog_shift_m: [0.0, 0.003, 0.0],
        }
    );
    let fx = s.effects.body_effects();
    assert_eq!(fx.drag_kg_per_m, 0.5 * 1.2 * 0.01);
    assert_eq!(fx.speed_friction_s_per_m, 0.02);
}

#[test]
fn bad_effects_name_field_and_line() {
    let line_of = |text: &str, needle: &str| {
        text.lines()
            .position(|l| l.contains(needle))
            .map(|i| i + 1)
            .unwrap()
    };
    for (section, field) in [
        (
            "(drag: Some((cd_area_m2: -0.01)))",
            "effects.drag.cd_area_m2",
        ),
        (
            "(drag: Some((air_density_kg_m3: 0.0, cd_area_m2: 0.01)))",
            "effects.drag.air_density_kg_m3",
        ),
        (
            "(speed_friction: Some((mu_per_m_s: 2.0)))",
            "effects.speed_friction.mu_per_m_s",
        ),
        ("(cog_shift_m: (0.0, 0.06, 0.0))", "effects.cog_shift_m"),
    ] {
        let text = with_effects(section);
        match parse(&text, Path::new("bad.ron")) {
            Err(e @ ScenarioError::Invalid { .. }) => {
                let msg = e.to_string();
                let want = format!("bad.ron:{}: field `{field}`", line_of(&text, "effects:"));
                assert!(msg.starts_with(&want), "{msg} (want {want})");
            }
            other => panic!("{section}: expected Invalid, got {other:?}"),
        }
    }
    // Unknown fields and a drag without its area are parse errors naming them.
    for (section, word) in [
        ("(drag: Some((cd_area_m2: 0.01, cd: 1.0)))", "cd"),
        ("(lift: None)", "lift"),
        ("(drag: Some((air_density_kg_m3: 1.2)))", "cd_area_m2"),
    ] {
        let e = parse(&with_effects(section), Path::new("bad.ron")).unwrap_err();
        assert!(
            matches!(e, ScenarioError::Parse { .. }) && e.to_string().contains(word),
            "{e}"
        );
    }
}

/// The paper scenario's spring section with the new terms added.
fn with_spring_terms(text: &str, terms: &str) -> String {
    assert!(text.contains("reaction: ElementNormal,"));
    text.replacen(
        "reaction: ElementNormal,",
        &format!("reaction: ElementNormal,\n        {terms}"),
        1,
    )
}

/// A scenario with every new field set serialises with `ron::ser` and parses back equal.
#[test]
fn round_trip_with_every_new_field() {
    let text = with_spring_terms(
        &with_effects(
            "(drag: Some((air_density_kg_m3: 1.1, cd_area_m2: 0.012)), \
             speed_friction: Some((mu_per_m_s: 0.03)), cog_shift_m: (0.001, -0.002, 0.0005))",
        ),
        "damping_n_s_per_m3: 150.0, hardness_pa: Some(2500.0), groove_cell_m: 0.004,",
    );
    let mut s = parse(&text, &paper_path()).unwrap();
    assert!(!s.effects.is_off());
    match &s.snow {
        SnowModel::LinearSpring {
            damping_n_s_per_m3,
            hardness_pa,
            groove_cell_m,
            ..
        } => assert_eq!(
            (*damping_n_s_per_m3, *hardness_pa, *groove_cell_m),
            (150.0, Some(2500.0), 0.004)
        ),
        other => panic!("{other:?}"),
    }
    s.sensor = Some(carve_scenario::Sensor {
        camera_time_offset_s: -0.015,
        ..Default::default()
    });
    let out = ron::ser::to_string(&s).unwrap();
    assert!(out.contains("camera_time_offset_s"), "{out}");
    let back = parse(&out, Path::new("roundtrip.ron")).unwrap();
    assert_eq!(back, s, "{out}");
    // The default section is left out when written, and still round-trips.
    let plain = parse(&paper_text(), &paper_path()).unwrap();
    let out = ron::ser::to_string(&plain).unwrap();
    assert!(!out.contains("effects"), "{out}");
    assert_eq!(parse(&out, Path::new("plain.ron")).unwrap(), plain);
}

/// `prepare` shifts the centre of mass, keeps mass and inertia, and hands the drag
/// (½ ρ C_d A) and the speed friction to the run loop; `summary.json` records them.
#[test]
fn prepare_applies_effects_and_summary_records_them() {
    let dir = std::env::temp_dir().join(format!("carve-scenario-effects-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = with_effects(
        "(drag: Some((air_density_kg_m3: 1.0, cd_area_m2: 0.02)), \
         speed_friction: Some((mu_per_m_s: 0.05)), cog_shift_m: (0.001, 0.003, -0.002))",
    )
    .replace(
        "\"../boards/",
        &format!("\"{}/", root().join("scenarios/boards").display()),
    );
    let p = dir.join("fx.ron");
    std::fs::write(&p, &text).unwrap();
    let plain = carve_scenario::prepare_file(&paper_path()).unwrap();
    let fx = carve_scenario::prepare_file(&p).unwrap();
    let shift = glam::DVec3::new(0.001, 0.003, -0.002);
    assert!((fx.body.cog - plain.body.cog - shift).length() < 1e-15);
    assert_eq!(fx.body.mass, plain.body.mass);
    assert_eq!(fx.body.inertia, plain.body.inertia);
    assert_eq!(fx.config.effects.drag_kg_per_m, 0.5 * 1.0 * 0.02);
    assert_eq!(fx.config.effects.speed_friction_s_per_m, 0.05);
    assert!(plain.config.effects.is_off());
    // A short run: the summary records the effects used.
    let mut fx = fx;
    fx.config.duration = 0.01;
    let res = fx.run_quiet().unwrap();
    let sum = carve_scenario::output::summary(&fx, &res, 0.0);
    assert_eq!(sum["effects"]["drag_kg_per_m"], 0.01);
    assert_eq!(sum["effects"]["speed_friction_s_per_m"], 0.05);
    assert_eq!(sum["effects"]["cog_shift_m"][1], 0.003);
    assert_eq!(sum["effects"]["section"]["drag"]["cd_area_m2"], 0.02);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The spring terms: defaults (eq. (5) as written), located range errors, and `prepare`
/// hands them to the snow model (a hardness sinks the settled board deeper); the summary
/// records them.
#[test]
fn spring_terms_default_validate_and_apply() {
    let s = parse(&paper_text(), &paper_path()).unwrap();
    match s.snow {
        SnowModel::LinearSpring {
            damping_n_s_per_m3,
            hardness_pa,
            groove_cell_m,
            ..
        } => assert_eq!(
            (damping_n_s_per_m3, hardness_pa, groove_cell_m),
            (0.0, None, 0.005)
        ),
        other => panic!("{other:?}"),
    }
    for (terms, field) in [
        ("damping_n_s_per_m3: -1.0,", "snow.damping_n_s_per_m3"),
        ("hardness_pa: Some(0.0),", "snow.hardness_pa"),
        ("groove_cell_m: 0.1,", "snow.groove_cell_m"),
    ] {
        let text = with_spring_terms(&paper_text(), terms);
        let line = text
            .lines()
            .position(|l| l.contains(terms))
            .map(|i| i + 1)
            .unwrap();
        let e = parse(&text, Path::new("bad.ron")).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("bad.ron:{line}: field `{field}`")),
            "{e}"
        );
    }
    let dir = std::env::temp_dir().join(format!(
        "carve-scenario-spring-terms-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let text = with_spring_terms(
        &paper_text(),
        "damping_n_s_per_m3: 100.0, hardness_pa: Some(300.0),",
    )
    .replace(
        "\"../boards/",
        &format!("\"{}/", root().join("scenarios/boards").display()),
    );
    let p = dir.join("terms.ron");
    std::fs::write(&p, &text).unwrap();
    let sink = |path: &Path| {
        let mut prep = carve_scenario::prepare_file(path).unwrap();
        prep.config.duration = 0.01;
        let res = prep.run_quiet().unwrap();
        let sum = carve_scenario::output::summary(&prep, &res, 0.0);
        (-res.start_pose.origin.z, sum)
    };
    let (plain, _) = sink(&paper_path());
    let (soft, sum) = sink(&p);
    eprintln!("R600 settled sinkage: {plain:.4e} m elastic, {soft:.4e} m with H = 300 Pa");
    assert!(soft > 1.5 * plain, "{soft} vs {plain}");
    assert_eq!(sum["effects"]["spring"]["hardness_pa"], 300.0);
    assert_eq!(sum["effects"]["spring"]["damping_n_s_per_m3"], 100.0);
    assert_eq!(sum["effects"]["spring"]["groove_cell_m"], 0.005);
    let _ = std::fs::remove_dir_all(&dir);
}

//! `effects.friction_law` (`docs/effects.md`): parsed with defaults and range-checked
//! with the field's line; the force is the law's; off it leaves a run bit for bit as
//! without the section; on, a static excess slows the start and a negative slope
//! speeds the board up later.

use std::path::{Path, PathBuf};

use glam::DVec3;

use carve_scenario::{parse, FrictionLaw, FrictionLawSnow, ScenarioError};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn paper_path() -> PathBuf {
    root().join("scenarios/paper/r600-spring.ron")
}

/// The R600 paper scenario, 0.5 s long, board path absolute, with `effects` inserted.
fn scenario_text(effects: Option<&str>) -> String {
    let text = std::fs::read_to_string(paper_path())
        .unwrap()
        .replace("duration_s: 1.2,", "duration_s: 0.5,")
        .replace(
            "\"../boards/",
            &format!("\"{}/", root().join("scenarios/boards").display()),
        );
    match effects {
        Some(e) => text.replacen(
            "    duration_s:",
            &format!("    effects: {e},\n    duration_s:"),
            1,
        ),
        None => text,
    }
}

/// Runs the text; returns the final centre position and velocity, and the centre's X at
/// 0.1 s.
fn run(text: &str) -> (DVec3, DVec3, f64) {
    let dir = std::env::temp_dir().join(format!("carve-friction-law-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("s{}.ron", text.len()));
    std::fs::write(&p, text).unwrap();
    let s = parse(text, &p).unwrap();
    let mut prep = s.prepare(&p).unwrap();
    let r = prep.run_quiet().unwrap();
    let last = r.samples.last().unwrap();
    let at = r.samples.iter().find(|s| s.t >= 0.1 - 1e-9).unwrap();
    (last.state.origin, last.centre_velocity, at.state.origin.x)
}

#[test]
fn parses_with_defaults_and_refuses_bad_values_with_their_line() {
    let s = parse(
        &scenario_text(Some("(friction_law: Some((static_excess: 0.05)))")),
        &paper_path(),
    )
    .unwrap();
    let l = s.effects.friction_law.unwrap();
    assert_eq!(
        l,
        FrictionLaw {
            slope_per_m_s: 0.0,
            static_excess: 0.05,
            decay_speed_m_s: 0.2
        }
    );
    assert!(!s.effects.is_off());
    for (bad, field) in [
        (
            "(static_excess: -0.01)",
            "effects.friction_law.static_excess",
        ),
        (
            "(slope_per_m_s: -1.5)",
            "effects.friction_law.slope_per_m_s",
        ),
        (
            "(decay_speed_m_s: 0.0)",
            "effects.friction_law.decay_speed_m_s",
        ),
    ] {
        let text = scenario_text(Some(&format!("(friction_law: Some({bad}))")));
        let e = parse(&text, &paper_path()).unwrap_err();
        match &e {
            ScenarioError::Invalid { field: f, line, .. } => {
                assert_eq!(f, field, "{e}");
                let want = text.lines().position(|l| l.contains("effects:")).unwrap() + 1;
                assert_eq!(*line, Some(want), "{e}");
            }
            other => panic!("{other}"),
        }
    }
}

#[test]
fn the_force_is_the_law() {
    let law = FrictionLaw {
        slope_per_m_s: -0.01,
        static_excess: 0.05,
        decay_speed_m_s: 0.2,
    };
    // Δμ(v) = −0.01 v + 0.05 e^(−v/0.2).
    for v in [0.0, 0.1, 0.5, 2.0] {
        let want = -0.01 * v + 0.05 * (-v / 0.2f64).exp();
        assert!((law.delta_mu(v, 0.122) - want).abs() < 1e-15, "{v}");
    }
    // The floor: a steep negative slope never makes the total friction negative.
    let steep = FrictionLaw {
        slope_per_m_s: -1.0,
        ..FrictionLaw::default()
    };
    assert_eq!(steep.delta_mu(1.0, 0.122), -0.122);
    struct Flat;
    impl carve_ride::Snow for Flat {
        fn name(&self) -> &str {
            "flat"
        }
        fn max_stable_step(&self, _: &carve_ride::RigidBody, _: DVec3) -> carve_ride::StableStep {
            carve_ride::StableStep {
                dt_max: f64::INFINITY,
                reason: String::new(),
            }
        }
        fn step(
            &mut self,
            _: &carve_ride::BoardState,
            _: f64,
        ) -> Result<carve_ride::Wrench, carve_ride::SnowError> {
            Ok(carve_ride::Wrench::default())
        }
    }
    let snow = FrictionLawSnow::new(Box::new(Flat), law, 0.122);
    // Opposes the in-plane velocity, ignores the normal component, scales with F_n.
    let f = snow.force(DVec3::new(0.3, 0.0, 5.0), DVec3::new(1.0, 0.0, 0.4));
    let dmu = law.delta_mu(1.0, 0.122);
    let reg = 1.0 / (1.0f64 + 1e-6).sqrt();
    assert!(
        (f - DVec3::new(-dmu * 5.0 * reg, 0.0, 0.0)).length() < 1e-12,
        "{f}"
    );
    // A snow pulling the board (F_n < 0) gives no friction.
    assert_eq!(
        snow.force(DVec3::new(0.0, 0.0, -1.0), DVec3::X),
        DVec3::ZERO
    );
}

#[test]
fn off_is_bit_identical_and_on_moves_the_run_as_the_law_says() {
    let (p0, v0, x0) = run(&scenario_text(None));
    let (p1, v1, x1) = run(&scenario_text(Some(
        "(friction_law: Some((slope_per_m_s: 0.0, static_excess: 0.0)))",
    )));
    assert_eq!(
        (p0.to_array(), v0.to_array(), x0),
        (p1.to_array(), v1.to_array(), x1)
    );
    // A static excess of 0.05 decaying over 0.2 m/s: slower from the start (at 0.1 s
    // the board is under 0.3 m/s, where Δμ > 0.03).
    let (ps, vs, xs) = run(&scenario_text(Some(
        "(friction_law: Some((static_excess: 0.05, decay_speed_m_s: 0.2)))",
    )));
    eprintln!(
        "x(0.1): {:.5} vs {:.5} m; x(0.5): {:.5} vs {:.5} m; v {:.4} vs {:.4} m/s",
        xs, x0, ps.x, p0.x, vs.x, v0.x
    );
    assert!(xs < x0 - 1e-4, "{xs} {x0}");
    assert!(ps.x < p0.x);
    // A negative slope of 0.02 s/m: faster once the board slides.
    let (pn, _, _) = run(&scenario_text(Some(
        "(friction_law: Some((slope_per_m_s: -0.02)))",
    )));
    assert!(pn.x > p0.x + 1e-3, "{} {}", pn.x, p0.x);
    // The down-slope acceleration at rest is lower by about g cos θ Δμ(0): with the
    // static excess the board covers less distance at 0.1 s by about ½ g cos θ 0.05 t²
    // (less, since Δμ decays as it speeds up): between 10 % and 100 % of that.
    let bound = 0.5 * 9.81 * 23f64.to_radians().cos() * 0.05 * 0.01;
    let lost = x0 - xs;
    assert!(lost > 0.1 * bound && lost < bound, "{lost} vs {bound}");
}

/// The law keeps no state of its own: saving, restoring and the checkpoint notice go
/// to the wrapped model (the DEM bed's state must reach a checkpoint through it).
#[test]
fn the_wrapper_forwards_the_inner_state() {
    use carve_ride::Snow;
    use std::sync::{Arc, Mutex};
    #[derive(Default)]
    struct Seen {
        restored: Vec<u8>,
        checkpoint: Option<PathBuf>,
    }
    struct Memory(Arc<Mutex<Seen>>);
    impl Snow for Memory {
        fn name(&self) -> &str {
            "memory"
        }
        fn max_stable_step(&self, _: &carve_ride::RigidBody, _: DVec3) -> carve_ride::StableStep {
            carve_ride::StableStep {
                dt_max: f64::INFINITY,
                reason: String::new(),
            }
        }
        fn step(
            &mut self,
            _: &carve_ride::BoardState,
            _: f64,
        ) -> Result<carve_ride::Wrench, carve_ride::SnowError> {
            Ok(carve_ride::Wrench::default())
        }
        fn save_state(&self) -> Option<Vec<u8>> {
            Some(vec![1, 2, 3])
        }
        fn restore_state(&mut self, bytes: &[u8]) -> Result<(), carve_ride::SnowError> {
            if bytes.len() != 3 {
                return Err(carve_ride::SnowError("field `all`: not 3 bytes".into()));
            }
            self.0.lock().unwrap().restored = bytes.to_vec();
            Ok(())
        }
        fn checkpoint_written(&mut self, path: &Path) {
            self.0.lock().unwrap().checkpoint = Some(path.to_path_buf());
        }
    }
    let seen = Arc::new(Mutex::new(Seen::default()));
    let law = FrictionLaw {
        static_excess: 0.05,
        ..FrictionLaw::default()
    };
    let mut snow = FrictionLawSnow::new(Box::new(Memory(seen.clone())), law, 0.122);
    assert_eq!(snow.save_state(), Some(vec![1, 2, 3]));
    snow.restore_state(&[4, 5, 6]).unwrap();
    let e = snow.restore_state(&[4]).unwrap_err();
    assert!(e.to_string().contains("field `all`"), "{e}");
    snow.checkpoint_written(Path::new("out/checkpoint.bin"));
    let seen = seen.lock().unwrap();
    assert_eq!(seen.restored, vec![4, 5, 6]);
    assert_eq!(
        seen.checkpoint.as_deref(),
        Some(Path::new("out/checkpoint.bin"))
    );
}

//! The paper's three boards on the linear spring slope (Figure 9 trend).

use std::path::PathBuf;

use carve_ride::{run, EndReason, RunResult};
use carve_scenario::{prepare_file, Prepared};

fn scenario(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../../scenarios/paper/{name}-spring.ron"))
}

fn ride(p: &mut Prepared, duration: f64, dt: f64) -> RunResult {
    p.config.duration = duration;
    p.config.dt = dt;
    run(&p.body, p.snow.as_mut(), &p.start, &p.config, &mut |_| {}).unwrap()
}

/// Each paper board turns toward its centre-of-gravity side (+Y in Table 1), and the
/// lateral displacement at 0.8 s orders R600 > R1000 > Rst.
#[test]
fn paper_boards_follow_figure_9_trend() {
    let mut ys = Vec::new();
    for name in ["r600", "r1000", "rst"] {
        let mut p = prepare_file(&scenario(name)).unwrap();
        assert!(p.body.cog.y > 0.0);
        let dt = p.scenario.time_step_s;
        let res = ride(&mut p, 0.8, dt);
        assert_eq!(res.end_reason, EndReason::DurationReached);
        let s = res.at_report.unwrap();
        eprintln!(
            "{name}: x(0.8) = {:.4} m, y(0.8) = {:.2} mm, speed {:.3} m/s, max |edge| {:.3} deg, \
             max |attack| {:.3} deg, sinkage {:.4} mm, start edge {:.4} deg",
            s.state.origin.x,
            s.state.origin.y * 1e3,
            s.centre_velocity.length(),
            res.max_abs_edge.to_degrees(),
            res.max_abs_attack.to_degrees(),
            -res.start_pose.origin.z * 1e3,
            carve_ride::Posture::new(res.start_pose.orientation, glam::DVec3::ZERO, 1.0)
                .edge
                .to_degrees(),
        );
        assert!(
            s.state.origin.y > 0.0,
            "{name} turns toward +Y (its cog side)"
        );
        assert!(
            s.state.origin.x > 0.5 && s.state.origin.x < 1.2,
            "{name}: x {}",
            s.state.origin.x
        );
        ys.push(s.state.origin.y);
    }
    assert!(ys[0] > ys[1] && ys[1] > ys[2], "R600 > R1000 > Rst: {ys:?}");
}

/// Halving the step changes the R600's 0.8 s position by less than 0.5 mm.
#[test]
fn paper_step_halving() {
    let mut p = prepare_file(&scenario("r600")).unwrap();
    let a = ride(&mut p, 0.8, 1e-4).at_report.unwrap().state.origin;
    let mut p = prepare_file(&scenario("r600")).unwrap();
    let b = ride(&mut p, 0.8, 5e-5).at_report.unwrap().state.origin;
    let d = (a - b).length();
    eprintln!(
        "R600 step halving 1e-4 -> 5e-5 s: |Δp(0.8 s)| = {:.3e} m (Δy = {:.3e} m)",
        d,
        (a - b).y
    );
    assert!(d < 5e-4, "{d}");
}

/// A DEM scenario can name the calibrated snow material: its parameters replace the bed's.
#[test]
fn calibrated_material_replaces_the_bed_parameters() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut bed = carve_bed::BedSpec::default();
    carve_scenario::apply_material(&mut bed, &root.join("scenarios/calibrated/snow.ron")).unwrap();
    let m = carve_bed::SnowMaterial::load(&root.join("scenarios/calibrated/snow.ron")).unwrap();
    assert_eq!(bed.particle_contact, m.contact());
    assert!(
        bed.particle_contact.mu_static != 0.12,
        "the calibrated friction differs from Table 2's"
    );
    let err =
        carve_scenario::apply_material(&mut bed, &root.join("scenarios/calibrated/missing.ron"))
            .unwrap_err();
    assert!(err.contains("missing.ron"), "{err}");
}

/// `start.hold_level` reaches the run: R600 held level starts untilted at its level
/// sinkage and, released, tips past the tilt its full equilibrium starts with (the
/// ballast sits 11 mm off the centre line).
#[test]
fn held_level_the_paper_r600_starts_untilted_and_tips() {
    let path = scenario("r600");
    let text = std::fs::read_to_string(&path).unwrap();
    let held = text.replace("settle: true", "settle: true, hold_level: true");
    assert_ne!(held, text);
    let s = carve_scenario::parse(&held, &path).unwrap();
    assert!(s.start.hold_level);
    let mut level = s.prepare(&path).unwrap();
    assert_eq!(level.start.hold, carve_ride::Hold::Level);
    let mut full = prepare_file(&path).unwrap();
    assert_eq!(full.start.hold, carve_ride::Hold::Free);
    let edge = |q| carve_ride::Posture::new(q, glam::DVec3::ZERO, 1.0).edge;
    let dt = full.scenario.time_step_s;
    let a = ride(&mut level, 0.3, dt);
    let b = ride(&mut full, 0.3, dt);
    assert_eq!(edge(a.start_pose.orientation), 0.0);
    let start_tilt = edge(b.start_pose.orientation).abs();
    eprintln!(
        "held level: start edge 0, largest {:.3} deg; full equilibrium: start {:.3} deg, \
         largest {:.3} deg",
        a.max_abs_edge.to_degrees(),
        start_tilt.to_degrees(),
        b.max_abs_edge.to_degrees()
    );
    assert!(start_tilt > 0.005, "{start_tilt}");
    assert!(a.max_abs_edge > 1.5 * start_tilt, "{}", a.max_abs_edge);
}

//! Physics tests of the linear spring model driven by the run loop.

use approx::assert_relative_eq;
use carve_ride::{
    orientation_from_angles, run, BoardState, EndReason, Pose, RideError, RigidBody, RunResult,
    StartState,
};
use carve_terrain::{LinearSpring, ReactionDirection, SpringElement, SpringParams};
use glam::{DQuat, DVec3};

mod common;

use common::{base, config, paper_like, slope_gravity, G};

fn start() -> StartState {
    StartState {
        pose: Pose {
            origin: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
        },
        velocity: DVec3::ZERO,
        angular_velocity: DVec3::ZERO,
        settle: true,
        hold: carve_ride::Hold::Free,
    }
}

fn ride(
    elements: Vec<SpringElement>,
    body: &RigidBody,
    reaction: ReactionDirection,
    dt: f64,
    duration: f64,
    gravity: DVec3,
) -> Result<RunResult, RideError> {
    let params = SpringParams {
        reaction,
        ..SpringParams::default()
    };
    let mut snow = LinearSpring::on_plane(params, elements).unwrap();
    run(
        body,
        &mut snow,
        &start(),
        &config(dt, duration, gravity),
        &mut |_| {},
    )
}

/// A board at rest on a level spring slope sinks m g / (K A), and stays there.
#[test]
fn level_slope_sinkage() {
    let elements = base(0.5, 0.133, None, 50, 14);
    let b = paper_like(DVec3::new(0.0, 0.0, 0.019));
    let area: f64 = elements.iter().map(|e| e.area).sum();
    let want = b.mass * G / (1.67e5 * area);
    let res = ride(
        elements,
        &b,
        ReactionDirection::ElementNormal,
        1e-4,
        0.2,
        DVec3::new(0.0, 0.0, -G),
    )
    .unwrap();
    eprintln!(
        "level sinkage: settled {:.6e} m, m g/(K A) = {want:.6e} m",
        -res.start_pose.origin.z
    );
    assert_relative_eq!(-res.start_pose.origin.z, want, max_relative = 1e-9);
    assert!(want > 4e-4 && want < 6e-4, "sinkage {want} m");
    let last = res.samples.last().unwrap();
    assert_relative_eq!(-last.state.origin.z, want, max_relative = 1e-6);
    assert!(
        last.state.velocity.length() < 1e-9,
        "{}",
        last.state.velocity
    );
    assert!(last.posture.edge.abs() < 1e-9 && last.posture.pitch.abs() < 1e-9);
}

/// An off-centre centre of mass settles with the centre of pressure under it.
#[test]
fn level_slope_offset_cog_tilts_toward_it() {
    let elements = base(0.5, 0.133, None, 50, 14);
    let b = paper_like(DVec3::new(0.0, 0.011, 0.019));
    let params = SpringParams::default();
    let snow = LinearSpring::on_plane(params, elements).unwrap();
    let pose = snow
        .equilibrium(&b, DVec3::new(0.0, 0.0, -G), start().pose)
        .unwrap();
    let yb = pose.orientation * DVec3::Y;
    assert!(yb.z < 0.0, "the +Y edge (cog side) must be lower: {yb}");
}

/// Held level (`StartState::hold`, `Hold::Level`), a board whose centre of mass sits 11 mm off
/// its centre line rests at the level plate's sinkage m g / (K A), untilted; released
/// there, it tips onto the side of its centre of mass and, eq. (5) having no damping,
/// swings through its full equilibrium's tilt to about twice it (an undamped
/// oscillator released from rest at zero reaches twice its equilibrium; measured
/// 1.89).
#[test]
fn held_level_the_board_rests_untilted_and_tips_after_release() {
    let elements = base(0.5, 0.133, None, 50, 14);
    let area: f64 = elements.iter().map(|e| e.area).sum();
    let b = paper_like(DVec3::new(0.0, 0.011, 0.019));
    let g = DVec3::new(0.0, 0.0, -G);
    let mut snow = LinearSpring::on_plane(SpringParams::default(), elements).unwrap();
    let level = snow.equilibrium_level(&b, g, start().pose).unwrap();
    assert_eq!(level.orientation, DQuat::IDENTITY);
    assert_relative_eq!(
        -level.origin.z,
        b.mass * G / (1.67e5 * area),
        max_relative = 1e-9
    );
    let (w, _) = snow.wrench(&BoardState::at_rest(level, b.cog));
    assert_relative_eq!(w.force.z, b.mass * G, max_relative = 1e-9);
    assert!(
        w.moment.x.abs() > 1e-3,
        "held level, the cog's moment acts: {}",
        w.moment
    );
    let full = snow.equilibrium(&b, g, start().pose).unwrap();
    let full_edge = (full.orientation * DVec3::Y).z;
    assert!(
        full_edge < 0.0,
        "the full equilibrium tilts to the cog: {full_edge}"
    );

    let held = StartState {
        hold: carve_ride::Hold::Level,
        ..start()
    };
    let res = run(&b, &mut snow, &held, &config(1e-4, 0.1, g), &mut |_| {}).unwrap();
    assert_eq!(res.start_pose, level);
    let lowest = res
        .samples
        .iter()
        .map(|s| (s.state.orientation * DVec3::Y).z)
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "held level: full equilibrium's +Y edge {full_edge:.3e}, lowest after release {lowest:.3e}"
    );
    let swing = lowest / full_edge;
    assert!((1.7..2.2).contains(&swing), "{lowest} against {full_edge}");
}

/// A flat plate released on the 23° slope accelerates at g (sin θ − μ_b cos θ).
#[test]
fn flat_plate_slides_at_coulomb_acceleration() {
    let elements = base(0.5, 0.133, None, 50, 14);
    let b = paper_like(DVec3::ZERO);
    let g = slope_gravity(23.0);
    let res = ride(elements, &b, ReactionDirection::ElementNormal, 1e-4, 0.5, g).unwrap();
    let at = |t: f64| {
        res.samples
            .iter()
            .find(|s| (s.t - t).abs() < 1e-9)
            .unwrap()
            .state
            .velocity
    };
    let a = (at(0.4).x - at(0.1).x) / 0.3;
    let th = 23f64.to_radians();
    let want = G * (th.sin() - 0.122 * th.cos());
    eprintln!("flat plate: a = {a:.6} m/s², g (sin θ − μ_b cos θ) = {want:.6} m/s²");
    assert_relative_eq!(a, want, max_relative = 1e-3);
    assert!(at(0.4).y.abs() < 1e-12);
}

/// A symmetric board with a centred centre of gravity runs straight.
#[test]
fn symmetric_board_runs_straight() {
    let elements = base(0.5, 0.133, Some(0.6), 50, 14);
    let b = paper_like(DVec3::new(0.0, 0.0, 0.019));
    let res = ride(
        elements,
        &b,
        ReactionDirection::ElementNormal,
        1e-4,
        0.8,
        slope_gravity(23.0),
    )
    .unwrap();
    let s = res.at_report.unwrap();
    eprintln!("symmetric board: y(0.8 s) = {:e} m", s.state.origin.y);
    assert!(
        s.state.origin.y.abs() < 1e-9,
        "drift {} m",
        s.state.origin.y
    );
    assert!(s.posture.heading.abs() < 1e-9);
    assert!(s.state.origin.x > 0.5, "it slid: x = {}", s.state.origin.x);
}

/// With the reaction along the element normal an off-centre board turns toward its
/// centre of mass; along the slope normal it does not turn at all.
#[test]
fn offset_board_turns_toward_cog_only_with_element_normal() {
    let g = slope_gravity(23.0);
    for side in [1.0, -1.0] {
        let b = paper_like(DVec3::new(0.0002, side * 0.011, 0.019));
        let elements = base(0.5, 0.133, Some(0.6), 50, 14);
        let res = ride(
            elements.clone(),
            &b,
            ReactionDirection::ElementNormal,
            1e-4,
            0.8,
            g,
        )
        .unwrap();
        let y = res.at_report.unwrap().state.origin.y;
        eprintln!("fixture R600-like, cog side {side}: y(0.8 s) = {y:e} m (element normal)");
        assert!(side * y > 1e-3, "side {side}: y(0.8 s) = {y} m");
        let res = ride(elements, &b, ReactionDirection::SurfaceNormal, 1e-4, 0.8, g).unwrap();
        let y = res.at_report.unwrap().state.origin.y;
        eprintln!("fixture R600-like, cog side {side}: y(0.8 s) = {y:e} m (surface normal)");
        assert!(y.abs() < 1e-6, "surface normal: y(0.8 s) = {y} m");
    }
}

/// Halving the step changes the 0.8 s position by less than 1 mm.
#[test]
fn step_halving_converges() {
    let g = slope_gravity(23.0);
    let b = paper_like(DVec3::new(0.0002, 0.011, 0.019));
    let elements = base(0.5, 0.133, Some(0.6), 50, 14);
    let p1 = ride(
        elements.clone(),
        &b,
        ReactionDirection::ElementNormal,
        1e-4,
        0.8,
        g,
    )
    .unwrap()
    .at_report
    .unwrap()
    .state
    .origin;
    let p2 = ride(elements, &b, ReactionDirection::ElementNormal, 5e-5, 0.8, g)
        .unwrap()
        .at_report
        .unwrap()
        .state
        .origin;
    let d = (p1 - p2).length();
    eprintln!("step halving: |Δp(0.8 s)| = {d:e} m, p = {p1}");
    assert!(d < 1e-3, "{d}");
}

/// A step above the stable limit is refused with the numbers; a stable one runs.
#[test]
fn unstable_step_refused() {
    let g = slope_gravity(23.0);
    let b = paper_like(DVec3::new(0.0, 0.0, 0.019));
    let elements = base(0.5, 0.133, None, 50, 14);
    let snow = LinearSpring::on_plane(SpringParams::default(), elements.clone()).unwrap();
    let lim = snow.stable_step(&b, g).dt_max;
    assert!(lim > 1e-4 && lim < 1e-2, "limit {lim}");
    match ride(
        elements.clone(),
        &b,
        ReactionDirection::ElementNormal,
        1.01 * lim,
        0.1,
        g,
    ) {
        Err(RideError::UnstableStep { dt_max_s, .. }) => assert_eq!(dt_max_s, lim),
        other => panic!("expected UnstableStep, got {other:?}"),
    }
    // Just below the limit the run stays bounded.
    let res = ride(
        elements,
        &b,
        ReactionDirection::ElementNormal,
        0.99 * lim,
        0.3,
        g,
    )
    .unwrap();
    assert_eq!(res.end_reason, EndReason::DurationReached);
    assert!(res.samples.last().unwrap().state.origin.z.abs() < 0.01);
}

/// A board that leaves the slope's rectangle ends the run with that reason.
#[test]
fn leaving_the_slope_ends_the_run() {
    let g = slope_gravity(23.0);
    let b = paper_like(DVec3::ZERO);
    let elements = base(0.5, 0.133, None, 20, 6);
    let mut snow = LinearSpring::on_plane(SpringParams::default(), elements).unwrap();
    let mut cfg = config(1e-4, 5.0, g);
    cfg.bounds.x_max = 0.1;
    let res = run(&b, &mut snow, &start(), &cfg, &mut |_| {}).unwrap();
    assert_eq!(res.end_reason, EndReason::LeftSlope);
    assert!(res.t_end < 1.0);
    assert!(res.samples.last().unwrap().state.origin.x > 0.1);
}

/// Bad parameters are refused, never panic.
#[test]
fn bad_parameters_refused() {
    let elements = base(0.5, 0.133, None, 4, 2);
    for params in [
        SpringParams {
            k: -1.0,
            ..SpringParams::default()
        },
        SpringParams {
            mu: f64::NAN,
            ..SpringParams::default()
        },
        SpringParams {
            slip_speed: 0.0,
            ..SpringParams::default()
        },
    ] {
        assert!(LinearSpring::on_plane(params, elements.clone()).is_err());
    }
    assert!(LinearSpring::on_plane(SpringParams::default(), vec![]).is_err());
    let mut bad = elements.clone();
    bad[0].area = -1.0;
    assert!(LinearSpring::on_plane(SpringParams::default(), bad).is_err());
    let _ = orientation_from_angles(0.0, 0.0, 0.0);
}

/// A centre of mass far outside the base has no resting pose: an error, not a panic.
#[test]
fn no_equilibrium_is_an_error() {
    let elements = base(0.5, 0.133, None, 20, 6);
    let snow = LinearSpring::on_plane(SpringParams::default(), elements).unwrap();
    let b = paper_like(DVec3::new(0.0, 0.5, 0.019));
    let r = snow.equilibrium(&b, DVec3::new(0.0, 0.0, -G), start().pose);
    assert!(r.is_err(), "{r:?}");
    let r = snow.equilibrium(&b, DVec3::new(0.0, 0.0, 1.0), start().pose);
    assert!(r.is_err());
}

/// Eq. (5)–(6) for the elastic model with optional damping, written as the plain loop
/// over elements the model's staged, blocked loop must reproduce to the bit.
fn reference_wrench(
    p: &SpringParams,
    elements: &[SpringElement],
    s: &BoardState,
) -> (DVec3, DVec3, usize) {
    let rot = glam::DMat3::from_quat(s.orientation);
    let cog = s.cog();
    let vs2 = p.slip_speed * p.slip_speed;
    let (mut force, mut moment, mut contacts) = (DVec3::ZERO, DVec3::ZERO, 0);
    for e in elements {
        let pos = s.origin + rot * e.centre;
        let depth = 0.0 - pos.z;
        if depth <= 0.0 {
            continue;
        }
        let n = rot * (e.normal / e.normal.length());
        if n.dot(DVec3::Z) >= 0.0 {
            continue;
        }
        let dir = match p.reaction {
            ReactionDirection::ElementNormal => -n,
            _ => DVec3::Z,
        };
        let arm = pos - cog;
        let v = s.velocity + s.angular_velocity.cross(arm);
        let f_r = if p.damping_n_s_per_m3 == 0.0 && p.hardness_pa.is_none() {
            p.k * e.area * depth
        } else {
            // On virgin snow (no groove yet): the plastic depth is 0.
            let pressure = match p.hardness_pa {
                None => p.k * depth,
                Some(_) => {
                    let (p_e, p_v) = (p.k * (depth - 0.0), p.virgin_pressure(depth));
                    if p_e > p_v {
                        p_v
                    } else {
                        p_e.max(0.0)
                    }
                }
            };
            let rate = -v.dot(DVec3::Z) / 1.0;
            (e.area * (pressure + p.damping_n_s_per_m3 * rate)).max(0.0)
        };
        if f_r <= 0.0 {
            continue;
        }
        let v_t = v - dir * v.dot(dir);
        let f = dir * f_r + v_t * (-p.mu * f_r / (v_t.length_squared() + vs2).sqrt());
        force += f;
        moment += arm.cross(f);
        contacts += 1;
    }
    (force, moment, contacts)
}

/// The model's wrench is the reference loop's, bit for bit, for a board whose base
/// spans several of the model's blocks (437 elements, not a multiple of the block),
/// part of it out of the snow, tilted at the tips, moving and turning; with either
/// reaction direction, with and without damping, with a hardness (on virgin snow).
#[test]
fn wrench_is_the_plain_loop_to_the_bit() {
    let mut elements = base(0.5, 0.133, Some(0.6), 23, 19);
    // Tilted normals at the tips (kicks), so that the elements' normals differ.
    for e in elements.iter_mut() {
        if e.centre.x.abs() > 0.2 {
            e.normal = DVec3::new(0.3 * e.centre.x.signum(), 0.05, -1.0);
        }
    }
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut unit = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for (reaction, damping, hardness) in [
        (ReactionDirection::ElementNormal, 0.0, None),
        (ReactionDirection::SurfaceNormal, 0.0, None),
        (ReactionDirection::ElementNormal, 2400.0, None),
        (ReactionDirection::ElementNormal, 0.0, Some(150.0)),
        (ReactionDirection::SurfaceNormal, 2400.0, Some(150.0)),
    ] {
        let params = SpringParams {
            reaction,
            damping_n_s_per_m3: damping,
            hardness_pa: hardness,
            ..SpringParams::default()
        };
        let snow = LinearSpring::on_plane(params, elements.clone()).unwrap();
        let mut partial = 0;
        for _ in 0..200 {
            let s = BoardState {
                origin: DVec3::new(unit(), unit(), -0.002 + 0.004 * unit()),
                orientation: orientation_from_angles(unit(), 0.05 * unit(), 0.05 * unit()),
                velocity: DVec3::new(2.0 * unit(), 0.3 * unit(), 0.1 * unit()),
                angular_velocity: DVec3::new(unit(), unit(), unit()),
                cog_offset: DVec3::new(0.0, 0.01, 0.019),
            };
            let (w, n) = snow.wrench(&s);
            let (f, m, k) = reference_wrench(&params, &elements, &s);
            assert_eq!(n, k, "contacts");
            assert_eq!(
                w.force.to_array().map(f64::to_bits),
                f.to_array().map(f64::to_bits)
            );
            assert_eq!(
                w.moment.to_array().map(f64::to_bits),
                m.to_array().map(f64::to_bits)
            );
            if k > 64 && k < elements.len() {
                partial += 1;
            }
        }
        // The poses put part of the base in the snow, over more than one block.
        assert!(
            partial > 20,
            "{partial} poses with a partial contact over blocks"
        );
    }
}

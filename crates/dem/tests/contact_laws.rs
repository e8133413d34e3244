//! The contact law against answers known in advance.

mod common;

use approx::assert_relative_eq;
use carve_dem::{
    ContactParams, DampingModel, PlaneWall, RollingModel, TangentialModel, WorldConfig,
};
use common::*;
use glam::DVec3;

/// A resting sphere sinks m g / k_n into a floor (eq. (1) at equilibrium).
#[test]
fn resting_overlap_is_weight_over_stiffness() {
    let p = ContactParams::paper_particle();
    let mut w = world(
        WorldConfig::default(),
        p,
        one(DVec3::new(0.0, 0.0, R)),
        floor(),
    );
    w.run(30_000).unwrap();
    let sink = R - w.particles().position[0].z;
    assert_relative_eq!(sink, M * 9.81 / p.k_n, max_relative = 1e-6);
    assert!(w.particles().velocity[0].length() < 1e-9);
}

/// Resting on another (fixed) sphere, the overlap is again m g / k_n.
#[test]
fn resting_on_a_fixed_sphere() {
    let p = ContactParams::paper_particle();
    let mut ps = carve_dem::Particles::new();
    let mut base = carve_dem::ParticleSpec::at_rest(DVec3::ZERO, R, M, 0);
    base.mobility = carve_dem::Mobility::Fixed;
    ps.push(base).unwrap();
    ps.push(carve_dem::ParticleSpec::at_rest(
        DVec3::new(0.0, 0.0, 2.0 * R),
        R,
        M,
        0,
    ))
    .unwrap();
    let mut w = world(WorldConfig::default(), p, ps, vec![]);
    w.run(30_000).unwrap();
    let overlap = 2.0 * R - w.particles().position[1].z;
    assert_relative_eq!(overlap, M * 9.81 / p.k_n, max_relative = 1e-6);
    assert_eq!(
        w.particles().position[0],
        DVec3::ZERO,
        "a fixed particle must not move"
    );
}

/// Two spheres 0.2 mm apart closing head-on at `v0` each.
fn head_on(v0: f64) -> carve_dem::Particles {
    let mut ps = carve_dem::Particles::new();
    for (x, v) in [(-R - 1e-4, v0), (R + 1e-4, -v0)] {
        let mut s = carve_dem::ParticleSpec::at_rest(DVec3::new(x, 0.0, 0.0), R, M, 0);
        s.velocity = DVec3::new(v, 0.0, 0.0);
        ps.push(s).unwrap();
    }
    ps
}

/// Head-on impact of two spheres without gravity: restitution equals the damped
/// oscillator's exp(−ζ π / √(1−ζ²)) when under-damped.
#[test]
fn restitution_matches_damped_oscillator() {
    let mut p = ContactParams::paper_particle();
    p.eta_n = 0.2; // ζ ≈ 0.14 for the pair
    let m_eff = M / 2.0;
    let zeta = p.eta_n / (2.0 * (p.k_n * m_eff).sqrt());
    let expected = (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
    let v0 = 0.5;
    let ps = head_on(v0);
    let cfg = WorldConfig::default()
        .with_gravity(DVec3::ZERO)
        .with_dt(1e-7);
    let mut w = world(cfg, p, ps, vec![]);
    w.run(20_000).unwrap();
    let v_after = w.particles().velocity[1].x;
    // Step error of the contact duration is O(dt / t_c) with t_c ≈ 1.7e-4 s.
    assert_relative_eq!(v_after / v0, expected, max_relative = 2e-3);
    assert!(v_after > 0.0);
}

/// With Table 2's damping (ζ ≈ 1.36 for a pair), an impact has zero restitution: the
/// spheres end at rest relative to each other, never separating.
#[test]
fn over_damped_impact_does_not_bounce() {
    let p = ContactParams::paper_particle();
    let v0 = 0.5;
    let ps = head_on(v0);
    let cfg = WorldConfig::default()
        .with_gravity(DVec3::ZERO)
        .with_dt(1e-6);
    let mut w = world(cfg, p, ps, vec![]);
    w.run(20_000).unwrap();
    let rel = w.particles().velocity[1].x - w.particles().velocity[0].x;
    assert!(
        rel.abs() < 1e-3 * v0,
        "relative velocity after 20 ms: {rel}"
    );
    // Clamping tension (LAMMPS limit_damping) lets them part with a small velocity: the
    // literal Voigt model is what gives zero.
    let cfg2 =
        cfg.with_law(carve_dem::ContactLaw::default().with_damping(DampingModel::ViscousNoTension));
    let ps2 = head_on(v0);
    let mut w2 = world(cfg2, p, ps2, vec![]);
    w2.run(20_000).unwrap();
    let rel2 = w2.particles().velocity[1].x - w2.particles().velocity[0].x;
    assert!(
        rel2 > 1e-3 * v0,
        "clamped damping should let them part: {rel2}"
    );
}

/// Gravity tilted by θ against a floor: a sphere that cannot roll (the paper's μ_r)
/// sticks when tan θ < μ and slides at g (sin θ − μ cos θ) when tan θ > μ.
#[test]
fn incline_sticks_below_and_slides_above_the_friction_angle() {
    let mu = 0.3;
    let p = ContactParams::paper_particle().with_friction(mu);
    for (theta_deg, slides) in [(14.0_f64, false), (25.0, true), (40.0, true)] {
        let th = theta_deg.to_radians();
        let g = 9.81;
        let cfg = WorldConfig::default().with_gravity(DVec3::new(g * th.sin(), 0.0, -g * th.cos()));
        let mut w = world(
            cfg,
            p,
            one(DVec3::new(0.0, 0.0, R - M * g * th.cos() / p.k_n)),
            floor(),
        );
        w.run(5_000).unwrap(); // 50 ms to settle the contact
        let x0 = w.particles().position[0].x;
        let v0 = w.particles().velocity[0].x;
        let t = 0.1;
        w.run((t / 1e-5) as u64).unwrap();
        let x1 = w.particles().position[0].x;
        assert!(
            w.particles().angular_velocity[0].length() == 0.0,
            "must not turn"
        );
        if slides {
            let a = g * (th.sin() - mu * th.cos());
            let expected = v0 * t + 0.5 * a * t * t;
            assert_relative_eq!(x1 - x0, expected, max_relative = 1e-3);
        } else {
            assert!(
                (x1 - x0).abs() < 1e-9,
                "θ = {theta_deg}°: crept {:e} m",
                x1 - x0
            );
        }
    }
}

/// Static above dynamic friction: a sphere at rest holds at an angle between atan μ_d
/// and atan μ_s; once pushed into sliding it slides at the dynamic rate.
#[test]
fn static_friction_holds_dynamic_friction_slides() {
    let p = ContactParams::paper_particle()
        .with_mu_static(0.167)
        .with_mu_dynamic(0.122);
    let th = 8.0_f64.to_radians(); // tan = 0.1405: between 0.122 and 0.167
    let g = 9.81;
    let cfg = WorldConfig::default().with_gravity(DVec3::new(g * th.sin(), 0.0, -g * th.cos()));
    let start = DVec3::new(0.0, 0.0, R - M * g * th.cos() / p.k_n);
    let mut w = world(cfg, p, one(start), floor());
    w.run(5_000).unwrap();
    let held = w.particles().position[0].x;
    w.run(15_000).unwrap();
    assert_eq!(
        w.particles().position[0].x,
        held,
        "static friction must hold"
    );
    // It has moved only by the stretch of the tangential spring, m g sin θ / k_s.
    assert_relative_eq!(held, M * g * th.sin() / p.k_s, max_relative = 1e-6);
    // The same, launched down the slope: it keeps sliding, accelerating at the dynamic rate.
    let mut ps = one(start);
    ps.velocity[0] = DVec3::new(0.2, 0.0, 0.0);
    let mut w = world(cfg, p, ps, floor());
    w.run(1_000).unwrap();
    let (x0, v0) = (w.particles().position[0].x, w.particles().velocity[0].x);
    w.run(10_000).unwrap();
    let a = g * (th.sin() - p.mu_dynamic * th.cos());
    assert_relative_eq!(
        w.particles().velocity[0].x - v0,
        a * 0.1,
        max_relative = 1e-3
    );
    assert!(w.particles().position[0].x > x0);
}

/// Eq. (3)-(4) on the sub-model: below the threshold no torque, above it r F_s − M_t.
#[test]
fn rolling_threshold_sub_model() {
    let law = RollingModel::PaperThreshold;
    let r = R;
    let f_n = 1e-3;
    let mu_r = 28.6;
    // Table 2: |r F_s| ≤ μ_t r F_n is far below M_t: never a torque.
    let t_s = DVec3::new(0.0, 0.12 * r * f_n, 0.0);
    assert_eq!(law.torque(t_s, r, f_n, mu_r), DVec3::ZERO);
    // A small μ_r: the torque is reduced by M_t, in its own direction.
    let mu_r = 0.05;
    let t_s = DVec3::new(0.0, -0.12 * r * f_n, 0.0);
    let t = law.torque(t_s, r, f_n, mu_r);
    assert_relative_eq!(t.y, -(0.12 - 0.05) * r * f_n, max_relative = 1e-12);
    assert_eq!(t.x, 0.0);
    assert_eq!(RollingModel::None.torque(t_s, r, f_n, mu_r), t_s);
}

/// Eq. (3)-(4) in a world: a sphere sliding on a floor under a tilted gravity spins up
/// at (μ − μ_r) r F_n / I with a small μ_r, and not at all with Table 2's μ_r.
#[test]
fn sliding_sphere_spins_up_at_the_rolling_threshold_rate() {
    let mu = 0.3;
    let th = 50.0_f64.to_radians();
    let g = 9.81;
    for (mu_r, spins) in [(0.05, true), (28.6, false)] {
        let p = ContactParams::paper_particle()
            .with_friction(mu)
            .with_mu_roll(mu_r);
        let cfg = WorldConfig::default()
            .with_gravity(DVec3::new(g * th.sin(), 0.0, -g * th.cos()))
            .with_dt(2e-6);
        let mut w = world(
            cfg,
            p,
            one(DVec3::new(0.0, 0.0, R - M * g * th.cos() / p.k_n)),
            floor(),
        );
        w.run(2_000).unwrap();
        let w0 = w.particles().angular_velocity[0].y;
        w.run(2_500).unwrap(); // 5 ms
        let dw = w.particles().angular_velocity[0].y - w0;
        let f_n = M * g * th.cos();
        let inertia = 0.4 * M * R * R;
        let lever = R - f_n / p.k_n;
        if spins {
            let expected = (mu - mu_r) * lever * f_n / inertia * 5e-3;
            // Rolling down +x about +y is positive.
            assert_relative_eq!(dw, expected, max_relative = 1e-3);
        } else {
            assert_eq!(dw, 0.0);
        }
    }
}

/// The two readings of the Coulomb cap agree while sliding steadily (the cap is μ F_n
/// either way) and differ while sticking under a dashpot transient.
#[test]
fn both_cap_readings_slide_at_coulomb() {
    for model in [
        TangentialModel::HistorySpringCap,
        TangentialModel::HistoryTotalCap,
    ] {
        let mu = 0.3;
        let p = ContactParams::paper_particle().with_friction(mu);
        let th = 30.0_f64.to_radians();
        let g = 9.81;
        let cfg = WorldConfig::default()
            .with_gravity(DVec3::new(g * th.sin(), 0.0, -g * th.cos()))
            .with_law(carve_dem::ContactLaw::default().with_tangential(model));
        let mut w = world(
            cfg,
            p,
            one(DVec3::new(0.0, 0.0, R - M * g * th.cos() / p.k_n)),
            floor(),
        );
        w.run(3_000).unwrap();
        let v0 = w.particles().velocity[0].x;
        w.run(5_000).unwrap();
        let a = (w.particles().velocity[0].x - v0) / 0.05;
        assert_relative_eq!(a, g * (th.sin() - mu * th.cos()), max_relative = 1e-6);
    }
}

/// A wall moving at constant speed drags a resting sphere by friction until it moves
/// with the wall.
#[test]
fn moving_wall_drags_by_friction() {
    let p = ContactParams::paper_particle().with_friction(0.5);
    let mut walls = floor();
    walls[0].velocity = DVec3::new(0.05, 0.0, 0.0);
    let cfg = WorldConfig::default()
        .with_law(carve_dem::ContactLaw::default().with_rolling(RollingModel::PaperThreshold));
    let mut w = world(
        cfg,
        p,
        one(DVec3::new(0.0, 0.0, R - M * 9.81 / p.k_n)),
        walls,
    );
    w.run(20_000).unwrap();
    assert_relative_eq!(w.particles().velocity[0].x, 0.05, max_relative = 1e-6);
    let _ = PlaneWall::new(DVec3::ZERO, DVec3::X, 1).unwrap();
}

/// While the dashpot pulls harder than the spring pushes (a pair parting fast), the
/// normal force is negative: the compressive cap gives no friction, the absolute one
/// (LAMMPS, LIGGGHTS) slides at μ_d |F_n|, under both tangential readings.
#[test]
fn cap_normal_readings_differ_only_for_a_pulling_contact() {
    use carve_dem::{ContactLaw, FrictionCapNormal, TangentialState};
    let p = ContactParams::paper_particle();
    let n = DVec3::Z;
    let delta = 1e-5;
    for tangential in [
        TangentialModel::HistorySpringCap,
        TangentialModel::HistoryTotalCap,
    ] {
        let law = |cap_normal| {
            ContactLaw::default()
                .with_tangential(tangential)
                .with_cap_normal(cap_normal)
        };
        let (compressive, absolute) = (
            law(FrictionCapNormal::Compressive),
            law(FrictionCapNormal::Absolute),
        );
        // Parting at 1 m/s along n and sliding at 1 m/s across it: the elastic
        // 8910 × 1e-5 = 0.0891 N against 1.90 N of dashpot, F_n = −1.8109 N. The spring
        // is already stretched 1 mm along the sliding (3.18 N), past either cap.
        let v = DVec3::new(1.0, 0.0, 1.0);
        let f_n = p.k_n * delta - p.eta_n * 1.0;
        assert!(f_n < 0.0);
        let stretched = TangentialState {
            xi: DVec3::new(1e-3, 0.0, 0.0),
            sliding: true,
        };
        let (mut s1, mut s2) = (stretched, stretched);
        let c1 = compressive.force(&p, &mut s1, n, delta, v, 1e-5);
        let c2 = absolute.force(&p, &mut s2, n, delta, v, 1e-5);
        assert_relative_eq!(c1.normal, f_n, max_relative = 1e-12);
        assert_eq!(c1.tangential, DVec3::ZERO, "{tangential:?}");
        assert_relative_eq!(
            c2.tangential.length(),
            p.mu_dynamic * f_n.abs(),
            max_relative = 1e-12
        );
        assert!(c2.tangential.x < 0.0, "friction opposes the sliding");
        // Pushing (approaching): both give the same bits.
        let v_in = DVec3::new(1.0, 0.0, -0.01);
        let (mut s1, mut s2) = (TangentialState::default(), TangentialState::default());
        let a = compressive.force(&p, &mut s1, n, delta, v_in, 1e-5);
        let b = absolute.force(&p, &mut s2, n, delta, v_in, 1e-5);
        assert!(a.normal > 0.0);
        assert_eq!(a, b);
        assert_eq!(s1, s2);
    }
}

/// Under either cap reading the paper's μ_r = 28.6 keeps a sliding contact from
/// turning its particle, also while the contact pulls: the rolling threshold reads the
/// same normal force as the cap.
#[test]
fn paper_rolling_threshold_reads_the_caps_normal_force() {
    use carve_dem::{ContactLaw, FrictionCapNormal, TangentialState};
    let p = ContactParams::paper_particle();
    let n = DVec3::Z;
    for cap_normal in [FrictionCapNormal::Compressive, FrictionCapNormal::Absolute] {
        let law = ContactLaw::default()
            .with_tangential(TangentialModel::HistoryTotalCap)
            .with_cap_normal(cap_normal);
        for v_n in [1.0, -0.01] {
            let mut s = TangentialState {
                xi: DVec3::new(1e-3, 0.0, 0.0),
                sliding: true,
            };
            let c = law.force(&p, &mut s, n, 1e-5, DVec3::new(1.0, 0.0, v_n), 1e-5);
            let t = law.torque(&c, n, R, p.mu_roll);
            assert_eq!(t, DVec3::ZERO, "{cap_normal:?}, v_n {v_n}: {t}");
        }
        // Without rolling resistance the same contact does turn it (where it has friction).
        let free = law.with_rolling(RollingModel::None);
        let mut s = TangentialState {
            xi: DVec3::new(1e-3, 0.0, 0.0),
            sliding: true,
        };
        let c = free.force(&p, &mut s, n, 1e-5, DVec3::new(1.0, 0.0, -0.01), 1e-5);
        assert!(free.torque(&c, n, R, p.mu_roll).length() > 0.0);
    }
}

/// A material whose rotation is locked slides like a block down an incline steep enough
/// to slip, where the same sphere free to turn (no rolling resistance) spins up; a spin
/// it was given at the start is taken away when the world is built.
#[test]
fn a_locked_material_slides_without_turning() {
    let mu = 0.3;
    let th = 50.0_f64.to_radians();
    let g = 9.81;
    let p = ContactParams::paper_particle().with_friction(mu);
    let cfg = WorldConfig::default()
        .with_gravity(DVec3::new(g * th.sin(), 0.0, -g * th.cos()))
        .with_dt(2e-6)
        .with_law(carve_dem::ContactLaw::default().with_rolling(RollingModel::None));
    for locked in [false, true] {
        let mut table = materials(p);
        table.lock_rotation(0, locked).unwrap();
        assert_eq!(table.rotation_locked(0), locked);
        let mut ps = one(DVec3::new(0.0, 0.0, R - M * g * th.cos() / p.k_n));
        ps.angular_velocity[0] = DVec3::new(0.0, 3.0, 0.0);
        let mut w = carve_dem::World::new(cfg, table, ps, floor(), vec![]).unwrap();
        assert_eq!(
            w.particles().angular_velocity[0] == DVec3::ZERO,
            locked,
            "a locked particle starts without spin"
        );
        w.run(2_000).unwrap();
        let (v0, w0) = (
            w.particles().velocity[0].x,
            w.particles().angular_velocity[0],
        );
        w.run(2_500).unwrap(); // 5 ms
        let (v1, w1) = (
            w.particles().velocity[0].x,
            w.particles().angular_velocity[0],
        );
        if locked {
            assert_eq!((w0, w1), (DVec3::ZERO, DVec3::ZERO));
            // A sliding block: a = g (sin θ − μ cos θ).
            let a = g * (th.sin() - mu * th.cos());
            assert_relative_eq!((v1 - v0) / 5e-3, a, max_relative = 1e-3);
        } else {
            assert!(w1.y > w0.y + 1.0, "free to turn, it spins up: {w0} -> {w1}");
        }
    }
    let mut table = materials(p);
    assert!(
        table.lock_rotation(7, true).is_err(),
        "an unknown material is refused"
    );
}

//! The linear spring model's optional terms (`docs/effects.md`): Voigt damping of the
//! normal springs and plastic sinkage with a penetration hardness, checked against their
//! analytic answers; with both off the model is unchanged bit for bit.

use carve_ride::{run, Pose, RigidBody, RunResult, StartState};
use carve_terrain::{LinearSpring, SpringElement, SpringParams};
use glam::{DQuat, DVec3};

mod common;

use common::{base, config, paper_like, slope_gravity, G};

fn start(settle: bool) -> StartState {
    StartState {
        pose: Pose {
            origin: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
        },
        velocity: DVec3::ZERO,
        angular_velocity: DVec3::ZERO,
        settle,
        hold: carve_ride::Hold::Free,
    }
}

fn ride(
    params: SpringParams,
    elements: Vec<SpringElement>,
    b: &RigidBody,
    settle: bool,
    dur: f64,
) -> RunResult {
    let mut snow = LinearSpring::on_plane(params, elements).unwrap();
    run(
        b,
        &mut snow,
        &start(settle),
        &config(1e-4, dur, slope_gravity(23.0)),
        &mut |_| {},
    )
    .unwrap()
}

/// The bits of the run's last sample.
fn bits(r: &RunResult) -> Vec<u64> {
    r.samples.last().expect("a run has samples").bits()
}

/// With no damping and no hardness the model is eq. (5) as before: the final state of
/// a settled and an unsettled 0.3 s run of the R600-like fixture, recorded with the model
/// before the terms were added (commit df7ab35, x86_64 Linux), bit for bit.
#[test]
fn terms_off_is_bit_identical_to_before() {
    let before_settled: [u64; 19] = [
        0x3fbf8726adce879d,
        0x3f77b6ea403b2170,
        0xbf5107181dda3240,
        0x3fea40b4875a163b,
        0x3fa3bc00b587b874,
        0xbf222483e3d6d896,
        0xbf629ca1522bd557,
        0x3f8085b5e62f934f,
        0xbf20ac3715f09105,
        0xbfe428ec692485a5,
        0x3fb309c437b4c70e,
        0x4014b293ee1a7eef,
        0x3f3bf2b3a2144cec,
        0xbf755dba1cfc679c,
        0x3f20863be31ef3e2,
        0x3fefff96301fa6ba,
        0xbf849285d8ce85e7,
        0x3f0ffb08b977c05e,
        0x3e9e4a9bd267a146,
    ];
    let before_dropped: [u64; 19] = [
        0x3fbfa5317baf62d7,
        0x3f85b5fa7ba7623b,
        0xbf3627c5aff76c40,
        0x3fea76c68532cd5d,
        0x3fae64b4876a3931,
        0xbfa1b067b6cc0f65,
        0x3fb51e7371394769,
        0x3f91660b49f1185e,
        0x3f626364674dbec5,
        0xbfcaf8c4b4743f83,
        0xbfa10c2394304b89,
        0x3ffbbc0ffc4d7707,
        0xbfa7e40bdd092cef,
        0xbf864cba143e610c,
        0xbf7828921ec3a520,
        0x3fefffe3f69d0151,
        0x3f75127b200ec528,
        0x3f1004d7c57f5b03,
        0x3f40f0a067519a21,
    ];
    let b = paper_like(DVec3::new(0.0002, 0.011, 0.019));
    for (settle, before) in [(true, before_settled), (false, before_dropped)] {
        let r = ride(
            SpringParams::default(),
            base(0.5, 0.133, Some(0.6), 50, 14),
            &b,
            settle,
            0.3,
        );
        assert_eq!(bits(&r), before.to_vec(), "settle {settle}");
    }
}

/// Runs a level (gravity along −Z) flat plate from its equilibrium with an initial
/// normal velocity `vz`, recording every step.
fn level_drop(params: SpringParams, vz: f64, duration: f64) -> (RunResult, f64) {
    let elements = base(0.5, 0.133, None, 50, 14);
    let area: f64 = elements.iter().map(|e| e.area).sum();
    let b = paper_like(DVec3::new(0.0, 0.0, 0.019));
    let mut snow = LinearSpring::on_plane(params, elements).unwrap();
    let mut cfg = config(1e-4, duration, DVec3::new(0.0, 0.0, -G));
    cfg.output_interval = 1e-4;
    let mut st = start(true);
    st.velocity = DVec3::new(0.0, 0.0, vz);
    (run(&b, &mut snow, &st, &cfg, &mut |_| {}).unwrap(), area)
}

/// A flat plate pushed down from its equilibrium rings at ω = √(K A/m) and its swing
/// decays as exp(−ζ ω t) with ζ = C A / (2 √(K A m)).
#[test]
fn damped_plate_rings_and_decays_at_the_analytic_rates() {
    let c = 120.0;
    let params = SpringParams {
        damping_n_s_per_m3: c,
        ..SpringParams::default()
    };
    let (res, area) = level_drop(params, -0.01, 0.6);
    let (k, m) = (params.k, 0.573);
    let omega = (k * area / m).sqrt();
    let zeta = c * area / (2.0 * (k * area * m).sqrt());
    let z_eq = res.start_pose.origin.z;
    let ts: Vec<f64> = res.samples.iter().map(|s| s.t).collect();
    let us: Vec<f64> = res
        .samples
        .iter()
        .map(|s| s.state.origin.z - z_eq)
        .collect();
    // Zero crossings (linear interpolation) and the largest swing between each pair.
    let mut zeros = Vec::new();
    for i in 1..us.len() {
        if us[i - 1] != 0.0 && us[i - 1].signum() != us[i].signum() {
            zeros.push(ts[i - 1] + (ts[i] - ts[i - 1]) * us[i - 1] / (us[i - 1] - us[i]));
        }
    }
    assert!(zeros.len() > 10, "{}", zeros.len());
    let half_period = (zeros[zeros.len() - 1] - zeros[0]) / (zeros.len() - 1) as f64;
    let omega_d = std::f64::consts::PI / half_period;
    let mut peaks = Vec::new();
    for w in zeros.windows(2) {
        let (i0, i1) = (
            ts.partition_point(|&t| t < w[0]),
            ts.partition_point(|&t| t < w[1]),
        );
        let j = (i0..i1)
            .max_by(|&a, &b| us[a].abs().total_cmp(&us[b].abs()))
            .unwrap();
        peaks.push((ts[j], us[j].abs().ln()));
    }
    // Least-squares slope of ln |peak| against time: −ζ ω.
    let n = peaks.len() as f64;
    let (st, sl) = peaks
        .iter()
        .fold((0.0, 0.0), |(a, b), &(t, l)| (a + t, b + l));
    let (mt, ml) = (st / n, sl / n);
    let (num, den) = peaks.iter().fold((0.0, 0.0), |(a, b), &(t, l)| {
        (a + (t - mt) * (l - ml), b + (t - mt) * (t - mt))
    });
    let decay = -num / den;
    let omega_n = (omega_d * omega_d + decay * decay).sqrt();
    eprintln!(
        "damped plate: ω = {omega:.3} rad/s, ringing at ω_d = {omega_d:.3} (undamped {omega_n:.3}); \
         ζω = {:.4} 1/s, decay {decay:.4} 1/s (ζ = {zeta:.4})",
        zeta * omega
    );
    assert!((omega_d / omega - 1.0).abs() < 0.02, "{omega_d} vs {omega}");
    assert!((omega_n / omega - 1.0).abs() < 0.02, "{omega_n} vs {omega}");
    assert!((decay / (zeta * omega) - 1.0).abs() < 0.02, "{decay}");
    // Without damping the swing keeps its size.
    let (res, _) = level_drop(SpringParams::default(), -0.01, 0.6);
    let swing = |r: &RunResult, from: f64| {
        r.samples
            .iter()
            .filter(|s| s.t >= from)
            .map(|s| (s.state.origin.z - r.start_pose.origin.z).abs())
            .fold(0.0, f64::max)
    };
    assert!(swing(&res, 0.5) > 0.98 * swing(&res, 0.0));
}

/// Damping lowers the stable step; the bound holds just below it and names the term.
#[test]
fn damping_enters_the_stable_step() {
    let b = paper_like(DVec3::new(0.0, 0.0, 0.019));
    let g = slope_gravity(23.0);
    let elements = base(0.5, 0.133, None, 50, 14);
    let plain = LinearSpring::on_plane(SpringParams::default(), elements.clone()).unwrap();
    let params = SpringParams {
        damping_n_s_per_m3: 2000.0,
        ..SpringParams::default()
    };
    let damped = LinearSpring::on_plane(params, elements.clone()).unwrap();
    let (l0, l1) = (plain.stable_step(&b, g), damped.stable_step(&b, g));
    eprintln!(
        "stable step: {:.4e} s undamped, {:.4e} s with C = 2000",
        l0.dt_max, l1.dt_max
    );
    assert!(l1.dt_max < l0.dt_max);
    assert!(l1.reason.contains("Voigt damping") && !l0.reason.contains("Voigt"));
    let mut snow = LinearSpring::on_plane(params, elements).unwrap();
    let mut st = start(true);
    st.velocity = DVec3::new(0.0, 0.0, -0.05);
    let r = run(
        &b,
        &mut snow,
        &st,
        &config(0.99 * l1.dt_max, 0.2, g),
        &mut |_| {},
    )
    .unwrap();
    assert!(r.samples.last().unwrap().state.origin.z.abs() < 0.01);
}

/// Static sinkage of a level flat plate of area A under weight W on the virgin curve:
/// δ = (W/A) / (K (1 − W/(A H))); the run from there stays put.
#[test]
fn hardness_static_sinkage_is_the_hyperbola() {
    for h in [100.0, 200.0, 1000.0] {
        let params = SpringParams {
            hardness_pa: Some(h),
            ..SpringParams::default()
        };
        let (res, area) = level_drop(params, 0.0, 0.1);
        let w = 0.573 * G;
        let want = (w / area) / (params.k * (1.0 - w / (area * h)));
        let got = -res.start_pose.origin.z;
        let end = -res.samples.last().unwrap().state.origin.z;
        eprintln!(
            "H = {h} Pa: sinkage {got:.6e} m, hyperbola {want:.6e} m, elastic {:.6e} m, after 0.1 s {end:.6e} m",
            w / (area * params.k)
        );
        assert!((got / want - 1.0).abs() < 1e-6, "{got} vs {want}");
        assert!((end / want - 1.0).abs() < 1e-6, "{end} vs {want}");
    }
    // Softer than the weight's pressure: no equilibrium, an error naming the hardness.
    let params = SpringParams {
        hardness_pa: Some(50.0),
        ..SpringParams::default()
    };
    let snow = LinearSpring::on_plane(params, base(0.5, 0.133, None, 50, 14)).unwrap();
    let e = snow
        .equilibrium(
            &paper_like(DVec3::new(0.0, 0.0, 0.019)),
            DVec3::new(0.0, 0.0, -G),
            start(true).pose,
        )
        .unwrap_err();
    assert!(e.to_string().contains("hardness"), "{e}");
}

/// A very large hardness reproduces the elastic model.
#[test]
fn very_hard_snow_is_elastic() {
    let b = paper_like(DVec3::new(0.0002, 0.011, 0.019));
    let elastic = ride(
        SpringParams::default(),
        base(0.5, 0.133, Some(0.6), 50, 14),
        &b,
        true,
        0.3,
    );
    let hard = ride(
        SpringParams {
            hardness_pa: Some(1e10),
            ..SpringParams::default()
        },
        base(0.5, 0.133, Some(0.6), 50, 14),
        &b,
        true,
        0.3,
    );
    let (a, c) = (
        elastic.samples.last().unwrap().state,
        hard.samples.last().unwrap().state,
    );
    let d = (a.origin - c.origin).length();
    eprintln!(
        "H = 1e10 Pa vs elastic after 0.3 s: |Δp| = {d:.3e} m at |p| = {:.4} m, Δy = {:.3e} m",
        a.origin.length(),
        (a.origin - c.origin).y
    );
    assert!(d < 1e-6 * a.origin.length(), "{d}");
    assert!(
        (a.origin.y - c.origin.y).abs() < 1e-6 * a.origin.y.abs(),
        "lateral"
    );
    assert!((a.origin.z / c.origin.z - 1.0).abs() < 1e-6, "sinkage");
}

/// A board slides over a region and leaves it: the cells keep their plastic depth, and
/// a second pass at the same height meets less snow. The groove is deterministic.
#[test]
fn groove_stays_and_is_deterministic() {
    let params = SpringParams {
        hardness_pa: Some(300.0),
        ..SpringParams::default()
    };
    let b = paper_like(DVec3::new(0.0, 0.005, 0.019));
    let go = || {
        let mut snow = LinearSpring::on_plane(params, base(0.5, 0.133, Some(0.6), 50, 14)).unwrap();
        let r = run(
            &b,
            &mut snow,
            &start(true),
            &config(1e-4, 0.5, slope_gravity(23.0)),
            &mut |_| {},
        )
        .unwrap();
        (snow, r)
    };
    let (snow, r) = go();
    let start_pose = r.start_pose;
    let tail = r.samples.last().unwrap().state.origin.x - 0.25;
    assert!(
        tail > 0.05,
        "the board has left the start region: tail at {tail} m"
    );
    // Behind the tail, where the board started and has left: the groove remains.
    let left_behind = snow.groove_depth(-0.1, 0.0);
    let settle_depth = -start_pose.origin.z;
    eprintln!(
        "groove: max {:.4e} m over {} cells, at (−0.1, 0) {left_behind:.4e} m; start sinkage {settle_depth:.4e} m; tail at {tail:.3} m",
        snow.groove_depth_max(),
        snow.groove_cells()
    );
    assert!(left_behind > 0.0 && snow.groove_depth_max() >= left_behind);
    assert_eq!(snow.groove_depth(5.0, 0.0), 0.0, "untouched snow");
    // A second pass: the board at its settled start pose meets less snow than on
    // virgin snow at the same height.
    let probe = carve_ride::BoardState::at_rest(start_pose, b.cog);
    let fresh = LinearSpring::on_plane(params, base(0.5, 0.133, Some(0.6), 50, 14)).unwrap();
    let (f_groove, f_virgin) = (
        snow.wrench(&probe).0.force.z,
        fresh.wrench(&probe).0.force.z,
    );
    eprintln!("second pass at the start pose: F_z {f_groove:.4} N grooved, {f_virgin:.4} N virgin");
    assert!(f_groove < f_virgin, "{f_groove} vs {f_virgin}");
    // Deterministic: the same run again gives the same bits and the same groove.
    let (snow2, r2) = go();
    assert_eq!(bits(&r), bits(&r2));
    assert_eq!(
        snow.groove_depth_max().to_bits(),
        snow2.groove_depth_max().to_bits()
    );
    assert_eq!(snow.groove_cells(), snow2.groove_cells());
}

/// Bad values of the new parameters are refused.
#[test]
fn bad_term_parameters_refused() {
    let elements = base(0.5, 0.133, None, 4, 2);
    for params in [
        SpringParams {
            damping_n_s_per_m3: -1.0,
            ..SpringParams::default()
        },
        SpringParams {
            hardness_pa: Some(0.0),
            ..SpringParams::default()
        },
        SpringParams {
            hardness_pa: Some(f64::NAN),
            ..SpringParams::default()
        },
        SpringParams {
            groove_cell_m: 0.0,
            ..SpringParams::default()
        },
    ] {
        assert!(LinearSpring::on_plane(params, elements.clone()).is_err());
    }
}

//! Body effects in the run loop (`docs/effects.md`): aerodynamic drag and the
//! speed-dependent friction, checked against their analytic solutions on a frictionless
//! flat "snow" made up for the test; with both off the loop is unchanged bit for bit.

use carve_ride::{
    run, stable_step_limit, BoardState, BodyEffects, Hold, Pose, RideError, RigidBody, RunConfig,
    RunResult, SlopeBounds, Snow, SnowError, StableStep, StartState, Wrench,
};
use glam::{DMat3, DQuat, DVec3};

const G: f64 = 9.81;

/// Frictionless flat snow: a normal spring of stiffness `k` (N/m) on the board origin's
/// depth below z = 0, acting along +Z at the centre of mass (no moment, no friction).
struct Flat {
    k: f64,
}

impl Snow for Flat {
    fn name(&self) -> &str {
        "flat"
    }
    fn settle(
        &mut self,
        body: &RigidBody,
        g: DVec3,
        requested: Pose,
        _: Hold,
    ) -> Result<Pose, SnowError> {
        let mut p = requested;
        p.origin.z = body.mass * g.z / self.k;
        Ok(p)
    }
    fn max_stable_step(&self, body: &RigidBody, _: DVec3) -> StableStep {
        StableStep {
            dt_max: stable_step_limit(self.k / body.mass, 0.0),
            reason: "normal spring".into(),
        }
    }
    fn step(&mut self, s: &BoardState, _: f64) -> Result<Wrench, SnowError> {
        Ok(Wrench {
            force: DVec3::new(0.0, 0.0, self.k * (-s.origin.z).max(0.0)),
            moment: DVec3::ZERO,
        })
    }
}

fn body() -> RigidBody {
    RigidBody::new(
        0.5,
        DVec3::new(0.0, 0.0, 0.02),
        DMat3::from_diagonal(DVec3::new(1e-3, 4e-3, 5e-3)),
    )
    .unwrap()
}

fn theta() -> f64 {
    23f64.to_radians()
}

fn config(duration: f64, effects: BodyEffects) -> RunConfig {
    let th = theta();
    RunConfig {
        dt: 1e-4,
        duration,
        output_interval: 1e-3,
        gravity: G * DVec3::new(th.sin(), 0.0, -th.cos()),
        bounds: SlopeBounds {
            x_min: -1e3,
            x_max: 1e3,
            y_min: -1e3,
            y_max: 1e3,
        },
        report_time: 0.8,
        attack_min_speed: 0.01,
        progress_every: 1000,
        effects,
    }
}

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

fn slide(duration: f64, effects: BodyEffects) -> RunResult {
    run(
        &body(),
        &mut Flat { k: 1e4 },
        &start(),
        &config(duration, effects),
        &mut |_| {},
    )
    .unwrap()
}

/// Largest relative error of the down-slope speed against `exact(t)` over the samples
/// from 0.01 s on.
fn worst(res: &RunResult, exact: impl Fn(f64) -> f64) -> f64 {
    res.samples
        .iter()
        .filter(|s| s.t >= 0.01)
        .map(|s| (s.state.velocity.x - exact(s.t)).abs() / exact(s.t))
        .fold(0.0, f64::max)
}

/// Drag −c |v| v: v(t) = v_t tanh(g sin θ t / v_t), terminal speed v_t = √(m g sin θ / c).
#[test]
fn drag_terminal_speed_and_tanh_law() {
    let c = 0.5;
    let res = slide(
        3.0,
        BodyEffects {
            drag_kg_per_m: c,
            ..Default::default()
        },
    );
    let a = G * theta().sin();
    let vt = (body().mass * a / c).sqrt();
    let err = worst(&res, |t| vt * (a * t / vt).tanh());
    let last = res.samples.last().unwrap();
    let v_end = last.state.velocity.length();
    eprintln!(
        "drag c = {c} kg/m: v_t = {vt:.6} m/s, v(3 s) = {v_end:.6} m/s, worst rel. error of v(t) {err:.2e}"
    );
    assert!(err < 1e-3, "{err}");
    assert!((v_end / vt - 1.0).abs() < 1e-3, "{v_end} vs {vt}");
    // The total wrench of a sample holds the drag: F_x = −c v².
    let vx = last.state.velocity.x;
    assert!((last.wrench.force.x + c * vx * vx).abs() < 1e-9 * c * vx * vx + 1e-12);
    assert!(last.state.velocity.y.abs() < 1e-12);
}

/// Speed friction Δμ = k_v |v_t|: m v' = m g sin θ − k_v v m g cos θ, so
/// v(t) = v∞ (1 − exp(−t/τ)) with v∞ = tan θ / k_v and τ = 1/(k_v g cos θ).
#[test]
fn speed_friction_exponential_approach() {
    let kv = 0.25;
    let res = slide(
        3.0,
        BodyEffects {
            speed_friction_s_per_m: kv,
            ..Default::default()
        },
    );
    let th = theta();
    let v_inf = th.tan() / kv;
    let tau = 1.0 / (kv * G * th.cos());
    let err = worst(&res, |t| v_inf * (1.0 - (-t / tau).exp()));
    let v_end = res.samples.last().unwrap().state.velocity.x;
    eprintln!(
        "speed friction k_v = {kv} s/m: v∞ = {v_inf:.6} m/s, τ = {tau:.4} s, v(3 s) = {v_end:.6} m/s, worst rel. error {err:.2e}"
    );
    assert!(err < 1e-3, "{err}");
    // After 3 s = 6.8 τ the speed is within 0.2 % of v∞.
    assert!((v_end / v_inf - 1.0).abs() < 2e-3);
}

/// The force itself: drag against the full velocity, friction in the slope plane only,
/// proportional to the snow's normal force and zero when the snow pulls.
#[test]
fn force_directions() {
    let mut s = BoardState::at_rest(
        Pose {
            origin: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
        },
        DVec3::ZERO,
    );
    s.velocity = DVec3::new(3.0, 4.0, 12.0);
    let d = BodyEffects {
        drag_kg_per_m: 0.1,
        ..Default::default()
    };
    let f = d.force(&s, DVec3::new(0.0, 0.0, 5.0));
    assert!((f - (-0.1 * 13.0 * s.velocity)).length() < 1e-12);
    let k = BodyEffects {
        speed_friction_s_per_m: 0.02,
        ..Default::default()
    };
    let f = k.force(&s, DVec3::new(1.0, 2.0, 5.0));
    let want = -0.02 * 5.0 * 5.0 * DVec3::new(3.0, 4.0, 0.0) / (25.0f64 + 1e-6).sqrt();
    assert!((f - want).length() < 1e-12, "{f} {want}");
    assert_eq!(k.force(&s, DVec3::new(0.0, 0.0, -5.0)), DVec3::ZERO);
    assert_eq!(BodyEffects::default().force(&s, DVec3::Z), DVec3::ZERO);
}

/// Negative or non-finite coefficients are refused.
#[test]
fn bad_effects_refused() {
    for e in [
        BodyEffects {
            drag_kg_per_m: -1.0,
            ..Default::default()
        },
        BodyEffects {
            speed_friction_s_per_m: f64::NAN,
            ..Default::default()
        },
        BodyEffects {
            drag_kg_per_m: f64::INFINITY,
            ..Default::default()
        },
    ] {
        let r = run(
            &body(),
            &mut Flat { k: 1e4 },
            &start(),
            &config(0.1, e),
            &mut |_| {},
        );
        assert!(
            matches!(r, Err(RideError::InvalidConfig { field, .. }) if field.starts_with("effects.")),
        );
    }
}

/// Four springs on Z under the corners of a 0.4 × 0.1 m rectangle, with a little viscous
/// in-plane drag: exercises force, moment and rotation.
struct Corners;

impl Snow for Corners {
    fn name(&self) -> &str {
        "corners"
    }
    fn max_stable_step(&self, _: &RigidBody, _: DVec3) -> StableStep {
        StableStep {
            dt_max: 1.0,
            reason: "made up".into(),
        }
    }
    fn step(&mut self, s: &BoardState, _: f64) -> Result<Wrench, SnowError> {
        let mut w = Wrench::default();
        let cog = s.cog();
        for c in [
            DVec3::new(0.2, 0.05, 0.0),
            DVec3::new(0.2, -0.05, 0.0),
            DVec3::new(-0.2, 0.05, 0.0),
            DVec3::new(-0.2, -0.05, 0.0),
        ] {
            let p = s.to_slope(c);
            if p.z < 0.0 {
                let v = s.point_velocity(p);
                let f = DVec3::new(-0.3 * v.x, -0.3 * v.y, -2.0e4 * p.z - 5.0 * v.z);
                w.force += f;
                w.moment += (p - cog).cross(f);
            }
        }
        Ok(w)
    }
}

fn corners_run(effects: BodyEffects) -> RunResult {
    let body = RigidBody::new(
        0.5,
        DVec3::new(0.01, 0.02, 0.03),
        DMat3::from_diagonal(DVec3::new(1e-3, 4e-3, 5e-3)),
    )
    .unwrap();
    let mut cfg = config(0.3, effects);
    cfg.output_interval = 0.01;
    cfg.progress_every = 100;
    let start = StartState {
        pose: Pose {
            origin: DVec3::new(0.0, 0.0, 0.001),
            orientation: DQuat::from_rotation_z(0.1),
        },
        velocity: DVec3::new(0.2, 0.05, 0.0),
        angular_velocity: DVec3::new(0.3, -0.2, 0.5),
        settle: false,
        hold: carve_ride::Hold::Free,
    };
    run(&body, &mut Corners, &start, &cfg, &mut |_| {}).unwrap()
}

/// The bits of the run's last sample.
fn last_bits(r: &RunResult) -> Vec<u64> {
    r.samples.last().expect("a run has samples").bits()
}

/// With both effects zero the run is bit-identical to the loop before the effects were
/// added: the final state of this run, recorded with that loop (commit df7ab35) on
/// x86_64 Linux, bit for bit.
#[test]
fn effects_off_is_bit_identical_to_before() {
    let before: [u64; 19] = [
        0x3fc8229381ad1cbb,
        0x3f8659542605a1cc,
        0xbf0d55d129300800,
        0x3fee8ef6322c1abb,
        0x3f9a5cb6704a70af,
        0x3f74303615ae98dd,
        0x3fb12e723d149c6b,
        0x3f77c417f48dfb8a,
        0xbfd6b3262a920b56,
        0xbff230721c4e0335,
        0xbfa2c7c6b3c05d0e,
        0x40119e812527bb5f,
        0xbf6912cddd2b65b0,
        0xbf209fdd04a07c00,
        0xbf76250514682570,
        0x3feff575b0d52b07,
        0xbf2c427f92e09419,
        0x3eb6f3ef34fd8c4a,
        0x3fa9f6cb0bbf8f6a,
    ];
    let got = last_bits(&corners_run(BodyEffects::default()));
    assert_eq!(got, before.to_vec());
    // And an effect, once on, does change it.
    let on = last_bits(&corners_run(BodyEffects {
        drag_kg_per_m: 1e-3,
        ..Default::default()
    }));
    assert_ne!(on, before.to_vec());
}

//! The run loop's rigid-body integration, with snow models made up for the test.

use approx::assert_relative_eq;
use carve_ride::{
    run, BoardState, EndReason, Pose, RideError, RigidBody, RunConfig, SlopeBounds, Snow,
    SnowError, StableStep, StartState, Wrench,
};
use glam::{DMat3, DQuat, DVec3};

/// No snow at all: the board flies.
struct Air;

impl Snow for Air {
    fn name(&self) -> &str {
        "air"
    }
    fn max_stable_step(&self, _: &RigidBody, _: DVec3) -> StableStep {
        StableStep {
            dt_max: f64::INFINITY,
            reason: "no forces".into(),
        }
    }
    fn step(&mut self, _: &BoardState, _: f64) -> Result<Wrench, SnowError> {
        Ok(Wrench::default())
    }
}

/// A snow model that fails after a number of steps.
struct Failing(u32);

impl Snow for Failing {
    fn name(&self) -> &str {
        "failing"
    }
    fn max_stable_step(&self, _: &RigidBody, _: DVec3) -> StableStep {
        StableStep {
            dt_max: 1.0,
            reason: "made up".into(),
        }
    }
    fn step(&mut self, _: &BoardState, _: f64) -> Result<Wrench, SnowError> {
        if self.0 == 0 {
            return Err(SnowError("out of snow".into()));
        }
        self.0 -= 1;
        Ok(Wrench::default())
    }
}

fn body() -> RigidBody {
    RigidBody::new(
        0.5,
        DVec3::new(0.01, 0.02, 0.03),
        DMat3::from_diagonal(DVec3::new(1e-3, 4e-3, 5e-3)),
    )
    .unwrap()
}

fn config(dt: f64, duration: f64, g: DVec3) -> RunConfig {
    RunConfig {
        dt,
        duration,
        output_interval: 0.01,
        gravity: g,
        bounds: SlopeBounds {
            x_min: -100.0,
            x_max: 100.0,
            y_min: -100.0,
            y_max: 100.0,
        },
        report_time: 0.8,
        attack_min_speed: 0.01,
        progress_every: 100,
        effects: Default::default(),
    }
}

fn start(w: DVec3) -> StartState {
    StartState {
        pose: Pose {
            origin: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
        },
        velocity: DVec3::ZERO,
        angular_velocity: w,
        settle: true,
        hold: carve_ride::Hold::Free,
    }
}

/// Free fall: the centre of mass follows x = ½ g t² up to the scheme's first-order
/// error ½ g t dt.
#[test]
fn free_fall() {
    let g = DVec3::new(3.0, 0.0, -9.0);
    let dt = 1e-4;
    let res = run(
        &body(),
        &mut Air,
        &start(DVec3::ZERO),
        &config(dt, 1.0, g),
        &mut |_| {},
    )
    .unwrap();
    let s = res.samples.last().unwrap();
    assert_eq!(res.end_reason, EndReason::DurationReached);
    assert_relative_eq!(s.t, 1.0, epsilon = 1e-12);
    let exact = 0.5 * g;
    let err = (s.state.cog() - body().cog - exact).length();
    assert!(err <= 0.5 * g.length() * dt * 1.01, "err {err}");
    let at = res.at_report.unwrap();
    assert_relative_eq!(at.t, 0.8, epsilon = 1e-12);
    assert_relative_eq!(at.state.velocity.x, 3.0 * 0.8, epsilon = 1e-9);
}

/// Torque-free rotation conserves angular momentum and kinetic energy (up to the step).
#[test]
fn torque_free_rotation_conserves_momentum() {
    let b = body();
    let w0 = DVec3::new(3.0, 0.1, 0.2);
    let res = run(
        &b,
        &mut Air,
        &start(w0),
        &config(1e-5, 0.5, DVec3::ZERO),
        &mut |_| {},
    )
    .unwrap();
    let l = |s: &BoardState| {
        let q = s.orientation;
        q * (b.inertia * (q.inverse() * s.angular_velocity))
    };
    let e = |s: &BoardState| {
        let wb = s.orientation.inverse() * s.angular_velocity;
        0.5 * wb.dot(b.inertia * wb)
    };
    let first = res.samples.first().unwrap().state;
    let last = res.samples.last().unwrap().state;
    assert!((l(&last) - l(&first)).length() < 1e-3 * l(&first).length());
    assert_relative_eq!(e(&last), e(&first), max_relative = 1e-3);
    // The start velocity is the board centre's (zero), so the centre of mass moves
    // uniformly at ω₀ × (cog − origin) while the body spins about it.
    let drift = first.velocity * 0.5;
    assert!(first.velocity.length() > 0.01);
    assert!((last.cog() - first.cog() - drift).length() < 1e-12);
    assert!((last.orientation.length() - 1.0).abs() < 1e-12);
}

/// Bad configurations and failing snow are errors, not panics.
#[test]
fn errors_not_panics() {
    let b = body();
    let g = DVec3::new(0.0, 0.0, -9.81);
    for (dt, dur) in [(-1e-4, 1.0), (0.0, 1.0), (1e-4, -1.0), (f64::NAN, 1.0)] {
        let r = run(
            &b,
            &mut Air,
            &start(DVec3::ZERO),
            &config(dt, dur, g),
            &mut |_| {},
        );
        assert!(matches!(r, Err(RideError::InvalidConfig { .. })), "{r:?}");
    }
    let r = run(
        &b,
        &mut Failing(0),
        &start(DVec3::ZERO),
        &config(2.0, 4.0, g),
        &mut |_| {},
    );
    assert!(matches!(r, Err(RideError::UnstableStep { .. })), "{r:?}");
    let r = run(
        &b,
        &mut Failing(5),
        &start(DVec3::ZERO),
        &config(1e-3, 1.0, g),
        &mut |_| {},
    );
    match r {
        Err(e @ RideError::Snow { .. }) => assert!(e.to_string().contains("out of snow")),
        other => panic!("{other:?}"),
    }
    for (m, i) in [
        (0.0, DMat3::IDENTITY),
        (f64::NAN, DMat3::IDENTITY),
        (1.0, DMat3::from_diagonal(DVec3::new(1.0, -1.0, 1.0))),
        (
            1.0,
            DMat3::from_cols_array(&[1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
        ),
        (1.0, DMat3::ZERO),
    ] {
        assert!(RigidBody::new(m, DVec3::ZERO, i).is_err(), "{m} {i}");
    }
}

/// Progress is reported with the step count and the simulated time.
#[test]
fn progress_reported() {
    let mut calls = Vec::new();
    run(
        &body(),
        &mut Air,
        &start(DVec3::ZERO),
        &config(1e-3, 1.0, DVec3::ZERO),
        &mut |p| calls.push(p.clone()),
    )
    .unwrap();
    assert_eq!(calls.first().unwrap().step, 0);
    let last = calls.last().unwrap();
    assert_eq!((last.step, last.total_steps), (1000, 1000));
    assert_relative_eq!(last.t, 1.0, epsilon = 1e-12);
    assert_eq!(calls.len(), 11);
}

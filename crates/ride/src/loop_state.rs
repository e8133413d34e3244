//! The run loop's saveable state between two steps ([`LoopState`]), and its byte
//! encoding for checkpoints (every `f64` by its bits, so a continuation is bit for bit).

use glam::{DQuat, DVec3};

use crate::body::{BoardState, Pose, Wrench};
use crate::posture::Posture;
use crate::run::{EndReason, RunResult, Sample};

/// Everything the run loop carries from one step to the next: with the snow model's own
/// state it is all a continuation needs ([`crate::run_controlled`]).
///
/// Taken between two steps: the board is at step [`LoopState::step`] (time
/// `step · dt`), the samples of steps `0..step` are recorded, and the snow model has
/// advanced to the same step.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopState {
    /// Steps integrated so far (the next step to take).
    pub step: u64,
    /// The board's state at `step`.
    pub state: BoardState,
    /// Samples recorded so far (the rows of `timeseries.csv` so far).
    pub samples: Vec<Sample>,
    /// The state at the report time, if the run got there.
    pub at_report: Option<Sample>,
    /// Largest |edge angle| over the steps so far, rad.
    pub max_abs_edge: f64,
    /// Largest |attack angle| over the steps so far, rad.
    pub max_abs_attack: f64,
    /// The pose the run started from (after settling).
    pub start_pose: Pose,
}

/// Why bytes could not be decoded as a [`LoopState`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("run loop state, field `{field}` at byte {offset}: {message}")]
pub struct LoopStateError {
    /// The field being read.
    pub field: &'static str,
    /// Byte offset into the encoded state.
    pub offset: usize,
    /// What is wrong.
    pub message: String,
}

/// Version of [`LoopState::to_bytes`]'s layout.
pub const LOOP_STATE_VERSION: u32 = 1;

/// Largest sample count [`LoopState::from_bytes`] accepts (refuses absurd lengths
/// before allocating).
const MAX_SAMPLES: u64 = 1 << 28;

struct Writer(Vec<u8>);

impl Writer {
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn vec3(&mut self, v: DVec3) {
        for x in v.to_array() {
            self.f64(x);
        }
    }
    fn quat(&mut self, q: DQuat) {
        for x in [q.x, q.y, q.z, q.w] {
            self.f64(x);
        }
    }
    fn board(&mut self, s: &BoardState) {
        self.vec3(s.origin);
        self.quat(s.orientation);
        self.vec3(s.velocity);
        self.vec3(s.angular_velocity);
        self.vec3(s.cog_offset);
    }
    fn sample(&mut self, s: &Sample) {
        self.f64(s.t);
        self.board(&s.state);
        self.vec3(s.centre_velocity);
        self.f64(s.posture.heading);
        self.f64(s.posture.pitch);
        self.f64(s.posture.edge);
        match s.posture.attack {
            Some(a) => {
                self.0.push(1);
                self.f64(a);
            }
            None => self.0.push(0),
        }
        self.vec3(s.wrench.force);
        self.vec3(s.wrench.moment);
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn err(&self, field: &'static str, message: impl Into<String>) -> LoopStateError {
        LoopStateError {
            field,
            offset: self.at,
            message: message.into(),
        }
    }
    fn take(&mut self, field: &'static str, n: usize) -> Result<&[u8], LoopStateError> {
        if self.bytes.len() - self.at < n {
            return Err(self.err(field, "truncated"));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u8(&mut self, field: &'static str) -> Result<u8, LoopStateError> {
        Ok(self.take(field, 1)?[0])
    }
    fn u64(&mut self, field: &'static str) -> Result<u64, LoopStateError> {
        let b = self.take(field, 8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }
    fn f64(&mut self, field: &'static str) -> Result<f64, LoopStateError> {
        Ok(f64::from_bits(self.u64(field)?))
    }
    fn vec3(&mut self, field: &'static str) -> Result<DVec3, LoopStateError> {
        Ok(DVec3::new(
            self.f64(field)?,
            self.f64(field)?,
            self.f64(field)?,
        ))
    }
    fn quat(&mut self, field: &'static str) -> Result<DQuat, LoopStateError> {
        let (x, y, z, w) = (
            self.f64(field)?,
            self.f64(field)?,
            self.f64(field)?,
            self.f64(field)?,
        );
        Ok(DQuat::from_xyzw(x, y, z, w))
    }
    fn board(&mut self, field: &'static str) -> Result<BoardState, LoopStateError> {
        Ok(BoardState {
            origin: self.vec3(field)?,
            orientation: self.quat(field)?,
            velocity: self.vec3(field)?,
            angular_velocity: self.vec3(field)?,
            cog_offset: self.vec3(field)?,
        })
    }
    fn flag(&mut self, field: &'static str) -> Result<bool, LoopStateError> {
        match self.u8(field)? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(self.err(field, format!("flag must be 0 or 1, got {v}"))),
        }
    }
    fn sample(&mut self, field: &'static str) -> Result<Sample, LoopStateError> {
        let t = self.f64(field)?;
        let state = self.board(field)?;
        let centre_velocity = self.vec3(field)?;
        let heading = self.f64(field)?;
        let pitch = self.f64(field)?;
        let edge = self.f64(field)?;
        let attack = if self.flag(field)? {
            Some(self.f64(field)?)
        } else {
            None
        };
        let force = self.vec3(field)?;
        let moment = self.vec3(field)?;
        Ok(Sample {
            t,
            state,
            centre_velocity,
            posture: Posture {
                heading,
                pitch,
                edge,
                attack,
            },
            wrench: Wrench { force, moment },
        })
    }
}

impl LoopState {
    /// The state as bytes (layout version [`LOOP_STATE_VERSION`], little-endian, every
    /// `f64` by its bits): version, step, board state, the two maxima, the start pose,
    /// the report sample (flag, sample), the sample count and the samples.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer(Vec::with_capacity(64 + self.samples.len() * 260));
        w.u64(u64::from(LOOP_STATE_VERSION));
        w.u64(self.step);
        w.board(&self.state);
        w.f64(self.max_abs_edge);
        w.f64(self.max_abs_attack);
        w.vec3(self.start_pose.origin);
        w.quat(self.start_pose.orientation);
        match &self.at_report {
            Some(s) => {
                w.0.push(1);
                w.sample(s);
            }
            None => w.0.push(0),
        }
        w.u64(self.samples.len() as u64);
        for s in &self.samples {
            w.sample(s);
        }
        w.0
    }

    /// Decodes [`LoopState::to_bytes`]' output; truncated, trailing or malformed bytes
    /// are refused naming the field.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, LoopStateError> {
        let mut r = Reader { bytes, at: 0 };
        let version = r.u64("version")?;
        if version != u64::from(LOOP_STATE_VERSION) {
            return Err(LoopStateError {
                field: "version",
                offset: 0,
                message: format!("layout {version}, this carve reads {LOOP_STATE_VERSION}"),
            });
        }
        let step = r.u64("step")?;
        let state = r.board("state")?;
        let max_abs_edge = r.f64("max_abs_edge")?;
        let max_abs_attack = r.f64("max_abs_attack")?;
        let start_pose = Pose {
            origin: r.vec3("start_pose")?,
            orientation: r.quat("start_pose")?,
        };
        let at_report = if r.flag("at_report")? {
            Some(r.sample("at_report")?)
        } else {
            None
        };
        let n = r.u64("samples")?;
        if n > MAX_SAMPLES || n > step + 1 {
            return Err(r.err(
                "samples",
                format!("{n} samples for {step} steps is not a run's count"),
            ));
        }
        let mut samples = Vec::with_capacity(n as usize);
        for _ in 0..n {
            samples.push(r.sample("samples")?);
        }
        if r.at != bytes.len() {
            return Err(r.err(
                "end",
                format!("{} bytes after the last sample", bytes.len() - r.at),
            ));
        }
        Ok(Self {
            step,
            state,
            samples,
            at_report,
            max_abs_edge,
            max_abs_attack,
            start_pose,
        })
    }
}

/// Version of [`RunResult::to_bytes`]'s layout.
pub const RUN_RESULT_VERSION: u32 = 1;

impl RunResult {
    /// The finished run as bytes (for the run caches of validation and diagnosis; every
    /// `f64` by its bits, so a run read back is the run bit for bit): the layout version
    /// [`RUN_RESULT_VERSION`], the end reason (0 duration reached, 1 left the slope),
    /// `t_end`, `dt_max`, then a [`LoopState`] of the whole run ([`LoopState::to_bytes`]:
    /// step = `steps`, the board's state at the last sample, the samples, the report
    /// sample, the maxima, the start pose).
    pub fn to_bytes(&self) -> Vec<u8> {
        let state = self.samples.last().map_or(
            BoardState {
                origin: self.start_pose.origin,
                orientation: self.start_pose.orientation,
                velocity: DVec3::ZERO,
                angular_velocity: DVec3::ZERO,
                cog_offset: DVec3::ZERO,
            },
            |s| s.state,
        );
        let loop_state = LoopState {
            step: self.steps,
            state,
            samples: self.samples.clone(),
            at_report: self.at_report,
            max_abs_edge: self.max_abs_edge,
            max_abs_attack: self.max_abs_attack,
            start_pose: self.start_pose,
        };
        let mut w = Writer(Vec::new());
        w.u64(u64::from(RUN_RESULT_VERSION));
        w.0.push(match self.end_reason {
            EndReason::DurationReached => 0,
            EndReason::LeftSlope => 1,
        });
        w.f64(self.t_end);
        w.f64(self.dt_max);
        w.0.extend_from_slice(&loop_state.to_bytes());
        w.0
    }

    /// Decodes [`RunResult::to_bytes`]' output; truncated, trailing or malformed bytes
    /// are refused naming the field.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, LoopStateError> {
        let mut r = Reader { bytes, at: 0 };
        let version = r.u64("result_version")?;
        if version != u64::from(RUN_RESULT_VERSION) {
            return Err(r.err(
                "result_version",
                format!("layout {version}, this carve reads {RUN_RESULT_VERSION}"),
            ));
        }
        let end_reason = match r.u8("end_reason")? {
            0 => EndReason::DurationReached,
            1 => EndReason::LeftSlope,
            v => return Err(r.err("end_reason", format!("must be 0 or 1, got {v}"))),
        };
        let t_end = r.f64("t_end")?;
        let dt_max = r.f64("dt_max")?;
        let at = r.at;
        let l = LoopState::from_bytes(&bytes[at..]).map_err(|e| LoopStateError {
            offset: e.offset + at,
            ..e
        })?;
        Ok(Self {
            samples: l.samples,
            end_reason,
            t_end,
            steps: l.step,
            at_report: l.at_report,
            max_abs_edge: l.max_abs_edge,
            max_abs_attack: l.max_abs_attack,
            start_pose: l.start_pose,
            dt_max,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        run, run_controlled, BodyEffects, Control, RigidBody, RunConfig, RunOutcome, SlopeBounds,
        Snow, SnowError, StableStep, StartState,
    };
    use glam::DMat3;

    /// A stateless snow: a damped restoring torque about the board's X axis and a
    /// vertical spring, so the edge angle is largest at the start and then decays.
    struct Rocker;

    impl Snow for Rocker {
        fn name(&self) -> &str {
            "rocker"
        }
        fn max_stable_step(&self, _: &RigidBody, _: DVec3) -> StableStep {
            StableStep {
                dt_max: 1.0,
                reason: String::new(),
            }
        }
        fn step(&mut self, s: &BoardState, _: f64) -> Result<Wrench, SnowError> {
            let (axis, angle) = s.orientation.to_axis_angle();
            Ok(Wrench {
                force: DVec3::new(0.0, 0.0, -2000.0 * s.origin.z - 5.0 * s.velocity.z),
                moment: -axis * angle * 40.0 - 0.5 * s.angular_velocity,
            })
        }
    }

    fn setup() -> (RigidBody, StartState, RunConfig) {
        let body =
            RigidBody::new(1.0, DVec3::ZERO, DMat3::from_diagonal(DVec3::splat(0.1))).unwrap();
        let start = StartState {
            pose: Pose {
                origin: DVec3::ZERO,
                orientation: DQuat::from_rotation_x(0.2),
            },
            velocity: DVec3::new(1.0, 0.2, 0.0),
            angular_velocity: DVec3::ZERO,
            settle: false,
            hold: crate::snow::Hold::Free,
        };
        let cfg = RunConfig {
            dt: 1e-3,
            duration: 0.5,
            output_interval: 7e-3,
            gravity: DVec3::new(3.0, 0.0, -9.0),
            bounds: SlopeBounds {
                x_min: -10.0,
                x_max: 10.0,
                y_min: -10.0,
                y_max: 10.0,
            },
            report_time: 0.3,
            attack_min_speed: 0.1,
            progress_every: 100,
            effects: BodyEffects::default(),
        };
        (body, start, cfg)
    }

    /// Stopped at several steps (each state sent through its bytes) and resumed, the
    /// run gives the uninterrupted run's result exactly, maxima and report included.
    #[test]
    fn stopped_and_resumed_run_is_bit_identical() {
        let (body, start, cfg) = setup();
        let whole = run(&body, &mut Rocker, &start, &cfg, &mut |_| {}).unwrap();
        let mut resume = None;
        for stop in [3_u64, 150, 301, 499] {
            let out = run_controlled(
                &body,
                &mut Rocker,
                &start,
                &cfg,
                resume.take(),
                &mut |_| {},
                &mut |k, _, _| {
                    if k == stop {
                        Control::Stop
                    } else {
                        Control::Continue
                    }
                },
            )
            .unwrap();
            let RunOutcome::Stopped(s) = out else {
                panic!("did not stop at {stop}")
            };
            assert_eq!(s.step, stop);
            let bytes = s.to_bytes();
            let back = LoopState::from_bytes(&bytes).unwrap();
            assert_eq!(back, s);
            resume = Some(back);
        }
        let rest = run_controlled(
            &body,
            &mut Rocker,
            &start,
            &cfg,
            resume,
            &mut |_| {},
            &mut |_, _, _| Control::Continue,
        )
        .unwrap();
        let RunOutcome::Finished(r) = rest else {
            panic!("did not finish")
        };
        assert!(whole.max_abs_edge > 0.19, "largest edge at the start");
        assert_eq!(r, whole);
        let bits = |r: &crate::RunResult| r.samples.iter().map(|s| s.bits()).collect::<Vec<_>>();
        assert_eq!(bits(&r), bits(&whole));
    }

    /// A snow with memory: the vertical spring's rest height creeps down with the load
    /// (a plastic sinkage integrated each step), so a continuation needs its state.
    #[derive(Default)]
    struct Creep {
        sunk_m: f64,
    }

    impl Snow for Creep {
        fn name(&self) -> &str {
            "creep"
        }
        fn max_stable_step(&self, _: &RigidBody, _: DVec3) -> StableStep {
            StableStep {
                dt_max: 1.0,
                reason: String::new(),
            }
        }
        fn step(&mut self, s: &BoardState, dt: f64) -> Result<Wrench, SnowError> {
            let f = (-2000.0 * (s.origin.z + self.sunk_m) - 5.0 * s.velocity.z).max(0.0);
            self.sunk_m += dt * 1e-4 * f;
            Ok(Wrench {
                force: DVec3::new(0.0, 0.0, f),
                moment: -0.5 * s.angular_velocity,
            })
        }
        fn save_state(&self) -> Option<Vec<u8>> {
            Some(self.sunk_m.to_bits().to_le_bytes().to_vec())
        }
        fn restore_state(&mut self, bytes: &[u8]) -> Result<(), SnowError> {
            let b: [u8; 8] = bytes
                .try_into()
                .map_err(|_| SnowError("field `sunk_m`: not 8 bytes".into()))?;
            self.sunk_m = f64::from_bits(u64::from_le_bytes(b));
            Ok(())
        }
    }

    /// A stateful snow saved through [`Snow::save_state`] at the stop and restored into
    /// a fresh model continues bit for bit; a fresh model without its state does not
    /// (so the test sees a missing restore).
    #[test]
    fn stateful_snow_continues_through_its_saved_state() {
        let (body, start, cfg) = setup();
        let whole = run(&body, &mut Creep::default(), &start, &cfg, &mut |_| {}).unwrap();
        let mut saved = None;
        let out = run_controlled(
            &body,
            &mut Creep::default(),
            &start,
            &cfg,
            None,
            &mut |_| {},
            &mut |k, _, snow| {
                if k == 220 {
                    saved = snow.save_state();
                    Control::Stop
                } else {
                    Control::Continue
                }
            },
        )
        .unwrap();
        let RunOutcome::Stopped(s) = out else {
            panic!("did not stop")
        };
        let saved = saved.expect("a stateful snow saves its state");
        let finish = |snow: &mut Creep| match run_controlled(
            &body,
            snow,
            &start,
            &cfg,
            Some(s.clone()),
            &mut |_| {},
            &mut |_, _, _| Control::Continue,
        )
        .unwrap()
        {
            RunOutcome::Finished(r) => r,
            RunOutcome::Stopped(_) => panic!("did not finish"),
        };
        let mut restored = Creep::default();
        restored.restore_state(&saved).unwrap();
        assert_eq!(finish(&mut restored), whole);
        assert_ne!(finish(&mut Creep::default()), whole, "the state matters");
        assert!(Creep::default().restore_state(&saved[..5]).is_err());
        // A stateless model accepts only the empty state.
        assert!(Rocker.save_state().is_none());
        assert!(Rocker.restore_state(&[]).is_ok());
        assert!(Rocker.restore_state(&saved).is_err());
    }

    /// Truncated, extended or altered bytes are refused, naming the field.
    #[test]
    fn damaged_bytes_are_refused() {
        let (body, start, cfg) = setup();
        let out = run_controlled(
            &body,
            &mut Rocker,
            &start,
            &cfg,
            None,
            &mut |_| {},
            &mut |k, _, _| {
                if k == 40 {
                    Control::Stop
                } else {
                    Control::Continue
                }
            },
        )
        .unwrap();
        let RunOutcome::Stopped(s) = out else {
            panic!("did not stop")
        };
        let bytes = s.to_bytes();
        for n in [0, 7, 8, 100, bytes.len() - 1] {
            assert!(LoopState::from_bytes(&bytes[..n]).is_err(), "cut at {n}");
        }
        let mut long = bytes.clone();
        long.push(0);
        assert_eq!(LoopState::from_bytes(&long).unwrap_err().field, "end");
        let mut v = bytes.clone();
        v[0] = 9;
        assert_eq!(LoopState::from_bytes(&v).unwrap_err().field, "version");
    }

    /// A finished run read back from its bytes is the run bit for bit; a cut or
    /// lengthened encoding is refused.
    #[test]
    fn a_run_result_round_trips_through_its_bytes() {
        let (body, start, cfg) = setup();
        let whole = run(&body, &mut Rocker, &start, &cfg, &mut |_| {}).unwrap();
        let b = whole.to_bytes();
        let back = crate::RunResult::from_bytes(&b).unwrap();
        assert_eq!(back.to_bytes(), b);
        assert_eq!(format!("{back:?}"), format!("{whole:?}"));
        assert!(crate::RunResult::from_bytes(&b[..b.len() - 1]).is_err());
        let mut long = b.clone();
        long.push(0);
        assert!(crate::RunResult::from_bytes(&long).is_err());
    }
}

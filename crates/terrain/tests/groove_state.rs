//! The plastic linear spring model's groove saved and restored (`Snow::save_state`,
//! the checkpoints of `carve run`): a run stopped mid-way, its groove restored into a
//! fresh model, continues bit for bit; a fresh model without it does not; a damaged
//! state is refused naming its field, leaving the model unchanged.

use carve_ride::{run, run_controlled, Control, LoopState, Pose, RunOutcome, Snow, StartState};
use carve_terrain::{LinearSpring, SpringParams};
use glam::{DQuat, DVec3};

mod common;

use common::{base, config, paper_like, slope_gravity};

fn model() -> LinearSpring {
    let params = SpringParams {
        hardness_pa: Some(300.0),
        ..SpringParams::default()
    };
    LinearSpring::on_plane(params, base(0.5, 0.133, Some(0.6), 50, 14)).unwrap()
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

fn sample_bits(s: &[carve_ride::Sample]) -> Vec<Vec<u64>> {
    s.iter().map(|s| s.bits()).collect()
}

#[test]
fn a_restored_groove_continues_bit_for_bit() {
    let b = paper_like(DVec3::new(0.0, 0.005, 0.019));
    let cfg = config(1e-4, 0.3, slope_gravity(23.0));
    let mut whole_snow = model();
    let whole = run(&b, &mut whole_snow, &start(), &cfg, &mut |_| {}).unwrap();
    // Stop at a fixed step, keep the loop's state and the groove.
    let stop_at = 1234;
    let mut first = model();
    let mut saved: Option<Vec<u8>> = None;
    let out = run_controlled(
        &b,
        &mut first,
        &start(),
        &cfg,
        None,
        &mut |_| {},
        &mut |k, _snap, snow| {
            if k == stop_at {
                saved = snow.save_state();
                Control::Stop
            } else {
                Control::Continue
            }
        },
    )
    .unwrap();
    let RunOutcome::Stopped(state) = out else {
        panic!("the run did not stop")
    };
    let groove = saved.expect("a plastic model saves its groove");
    assert!(groove.len() > 100, "{} bytes", groove.len());
    let go_on = |snow: &mut LinearSpring, state: LoopState| match run_controlled(
        &b,
        snow,
        &start(),
        &cfg,
        Some(state),
        &mut |_| {},
        &mut |_, _, _| Control::Continue,
    )
    .unwrap()
    {
        RunOutcome::Finished(r) => r,
        RunOutcome::Stopped(_) => panic!("stopped"),
    };
    let mut restored = model();
    restored.restore_state(&groove).unwrap();
    let resumed = go_on(&mut restored, state.clone());
    assert_eq!(sample_bits(&resumed.samples), sample_bits(&whole.samples));
    assert_eq!(
        restored.save_state(),
        whole_snow.save_state(),
        "the final groove"
    );
    // Without the groove the continuation is another run.
    let mut virgin = model();
    let other = go_on(&mut virgin, state);
    assert_ne!(sample_bits(&other.samples), sample_bits(&whole.samples));
}

#[test]
fn a_damaged_groove_state_is_refused_naming_its_field() {
    let b = paper_like(DVec3::new(0.0, 0.005, 0.019));
    let mut snow = model();
    run(
        &b,
        &mut snow,
        &start(),
        &config(1e-4, 0.05, slope_gravity(23.0)),
        &mut |_| {},
    )
    .unwrap();
    let good = snow.save_state().unwrap();
    let mut fresh = model();
    let before = fresh.save_state();
    let err = |bytes: &[u8]| {
        let mut m = model();
        let e = m.restore_state(bytes).unwrap_err().to_string();
        assert_eq!(m.save_state(), before, "a refused state changed the model");
        e
    };
    assert!(err(&good[..good.len() - 3]).contains("`cells`"));
    assert!(err(&good[..30]).contains("truncated"));
    assert!(err(b"CARVEBED........").contains("`magic`"));
    let mut long = good.clone();
    long.push(0);
    assert!(err(&long).contains("`end`"));
    // The first cell's depth (after the 36-byte header and its two indices): NaN.
    let mut nan = good.clone();
    nan[36 + 16..36 + 24].copy_from_slice(&f64::NAN.to_bits().to_le_bytes());
    assert!(err(&nan).contains("`cells[0]`"), "{}", err(&nan));
    let mut coarse = SpringParams {
        hardness_pa: Some(300.0),
        ..SpringParams::default()
    };
    coarse.groove_cell_m *= 2.0;
    let mut other = LinearSpring::on_plane(coarse, base(0.5, 0.133, Some(0.6), 50, 14)).unwrap();
    let e = other.restore_state(&good).unwrap_err().to_string();
    assert!(e.contains("`groove_cell_m`"), "{e}");
    // The elastic model keeps no state and takes none.
    let mut elastic =
        LinearSpring::on_plane(SpringParams::default(), base(0.5, 0.133, Some(0.6), 50, 14))
            .unwrap();
    assert_eq!(elastic.save_state(), None);
    assert!(elastic.restore_state(&good).is_err());
    assert!(elastic.restore_state(&[]).is_ok());
    fresh.restore_state(&good).unwrap();
    assert_eq!(fresh.save_state(), Some(good));
}

//! The solver's state saved mid-run and restored into a freshly built world continues
//! bit for bit (with a free body sliding on a bed, particles asleep, walls touching), on
//! one thread or two; a damaged state file is an error naming the file, never a panic.

mod common;

use std::path::Path;

use carve_dem::lattice::hex_monolayer;
use carve_dem::{
    ContactParams, DemState, ParticleSpec, Particles, PlaneWall, StateFileError, World, WorldConfig,
};
use common::*;
use glam::{DQuat, DVec3};
use proptest::prelude::*;

/// A monolayer on a 23° slope, a side wall across its lower end, sleeping on, and a free
/// block held above it (dropped by `drop_block`).
fn bed() -> World {
    let cfg = slope_config(true);
    let m = snow_base_steel();
    let (snow, base, steel) = (0, 1, 2);
    let (sites, _) = hex_monolayer(800, R, 0.6, 0.3, R).unwrap();
    let mut ps = Particles::new();
    for x in sites {
        ps.push(ParticleSpec::at_rest(x, R, M, snow)).unwrap();
    }
    // A second, sparser layer that settles into the first one's hollows: pair contacts.
    let (upper, s) = hex_monolayer(300, R, 0.3, 0.3, 3.0 * R + 1e-3).unwrap();
    for x in upper {
        let x = x + DVec3::new(0.5 * s, 0.29 * s, 0.0);
        ps.push(ParticleSpec::at_rest(x, R, M, snow)).unwrap();
    }
    let x_max = ps.position.iter().map(|x| x.x).fold(f64::MIN, f64::max);
    let walls = vec![
        PlaneWall::new(DVec3::ZERO, DVec3::Z, base).unwrap(),
        // The lower end: the bed leans on it.
        PlaneWall::new(DVec3::new(x_max + R, 0.0, 0.0), -DVec3::X, base).unwrap(),
    ];
    let block = sliding_block(steel, DVec3::new(0.1, 0.15, 0.5));
    World::new(cfg, m, ps, walls, vec![block]).unwrap()
}

/// The bed settled (mostly asleep), then the block set down on it, sliding down the
/// slope and turning: run until the state is taken.
fn mid_run() -> World {
    let mut w = bed();
    w.run(2_000).unwrap();
    let top = w
        .particles()
        .position
        .iter()
        .filter(|x| (x.x - 0.05).abs() < 0.02 + R && (x.y - 0.15).abs() < 0.02 + R)
        .map(|x| x.z)
        .fold(0.0, f64::max)
        + R;
    {
        let b = w.body_mut(0).unwrap();
        b.position = DVec3::new(0.05, 0.15, top + 0.01 + 5e-5);
        b.velocity = DVec3::new(0.2, 0.0, -0.1);
        b.angular_velocity = DVec3::new(0.0, 0.0, 2.0);
    }
    w.run(1_000).unwrap();
    // On to a step where a moving particle has just asked a sleeping one to wake and
    // others are settling (quiet, not yet asleep).
    for _ in 0..3_000 {
        let s = w.state();
        let sleeper_woken = (0..s.sleep.wake.len()).any(|i| s.sleep.wake[i] && s.sleep.asleep[i]);
        let settling = s.sleep.quiet.iter().any(|&q| q > 0 && q < 200);
        if sleeper_woken && settling && s.body_history.len() >= 4 {
            return w;
        }
        w.step().unwrap();
    }
    panic!("no step with a sleeper being woken under the block");
}

/// The bits of everything a continuation carries (the state file's bytes).
fn bits(w: &World) -> Vec<u8> {
    w.state().to_bytes()
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn a_restored_state_continues_bit_for_bit_on_one_thread_and_two() {
    let mut original = mid_run();
    let state = original.state();
    // The state has everything this test is about.
    assert!(!state.body_history.is_empty(), "the block touches the bed");
    assert!(!state.wall_history.is_empty(), "particles touch the walls");
    assert!(!state.pair_history.is_empty(), "particles touch each other");
    let asleep = state.sleep.asleep.iter().filter(|&&a| a).count();
    assert!(
        asleep > 100 && asleep < state.sleep.asleep.len(),
        "some particles asleep, some awake ({asleep})"
    );
    assert!(state.sleep.quiet.iter().any(|&q| q > 0 && q < 200));
    assert!(state
        .body_history
        .iter()
        .all(|h| h.history.xi != DVec3::ZERO));
    // Through the file.
    let dir = std::env::temp_dir().join(format!("carve-dem-restart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("state.bin");
    state.write(&path).unwrap();
    let read = DemState::read(&path).unwrap();
    assert_eq!(read.to_bytes(), state.to_bytes(), "the file round-trips");
    std::fs::remove_dir_all(&dir).ok();

    original.run(600).unwrap();
    let expected = bits(&original);
    let expected_body = original.bodies()[0].clone();
    for threads in [1, 2] {
        let got = in_pool(threads, || {
            let mut w = bed();
            w.restore(&read).unwrap();
            assert_eq!(bits(&w), state.to_bytes(), "restore gives back the state");
            w.run(600).unwrap();
            w
        });
        assert_eq!(got.bodies()[0].position, expected_body.position);
        assert_eq!(got.bodies()[0].orientation, expected_body.orientation);
        assert_eq!(
            got.bodies()[0].angular_velocity,
            expected_body.angular_velocity
        );
        let (a, b) = (got.particles(), original.particles());
        for i in 0..a.len() {
            assert_eq!(
                (a.position[i], a.velocity[i], a.angular_velocity[i]),
                (b.position[i], b.velocity[i], b.angular_velocity[i]),
                "particle {i} on {threads} thread(s)"
            );
        }
        assert!(
            bits(&got) == expected,
            "the whole state on {threads} thread(s)"
        );
    }
}

#[test]
fn a_state_from_another_world_is_refused_and_leaves_the_world_unchanged() {
    let w = mid_run();
    let mut s = w.state();
    let mut fresh = bed();
    let before = bits(&fresh);
    s.sleep.quiet.pop();
    let e = fresh.restore(&s).unwrap_err().to_string();
    assert!(e.contains("quiet counters"), "{e}");
    let mut s = w.state();
    s.pair_history[0].partner = s.pair_history[0].owner;
    let e = fresh.restore(&s).unwrap_err().to_string();
    assert!(e.contains("pair history entry"), "{e}");
    let mut s = w.state();
    s.bodies[0].orientation = DQuat::from_xyzw(0.0, 0.0, 0.0, 2.0);
    let e = fresh.restore(&s).unwrap_err().to_string();
    assert!(e.contains("body 0"), "{e}");
    assert_eq!(bits(&fresh), before);
}

fn small_state() -> Vec<u8> {
    let mut w = bed();
    w.run(50).unwrap();
    // A smaller payload: keep 40 particles' worth by truncating nothing; the file of the
    // 800-particle bed is ~130 kB, fine for a few hundred cases.
    w.state().to_bytes()
}

fn read_bytes(bytes: &[u8]) -> Result<DemState, StateFileError> {
    DemState::from_bytes(bytes, Path::new("run/checkpoint.bin"))
}

#[test]
fn damaged_files_name_the_file_and_what_is_wrong() {
    let good = small_state();
    assert!(read_bytes(&good).is_ok());
    let cut = &good[..good.len() - 5];
    let e = read_bytes(cut).unwrap_err().to_string();
    assert!(
        e.contains("run/checkpoint.bin") && e.contains("truncated"),
        "{e}"
    );
    let mut flipped = good.clone();
    let k = flipped.len() / 2;
    flipped[k] ^= 0x10;
    let e = read_bytes(&flipped).unwrap_err().to_string();
    assert!(e.contains("checksum"), "{e}");
    let mut version = good.clone();
    version[8] = 9;
    let e = read_bytes(&version).unwrap_err().to_string();
    assert!(e.contains("version 9"), "{e}");
    let e = read_bytes(b"hello, world").unwrap_err().to_string();
    assert!(e.contains("not a carve-dem state file"), "{e}");
    // A good checksum over a bad field: a NaN velocity.
    let mut s = read_bytes(&good).unwrap();
    s.particles.velocity[3].y = f64::NAN;
    let e = read_bytes(&s.to_bytes()).unwrap_err().to_string();
    assert!(
        e.contains("particles.velocity[3]") && e.contains("finite"),
        "{e}"
    );
    let e = DemState::read(Path::new("/nonexistent/state.bin"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/state.bin"), "{e}");
}

/// A framed file (header with the right length and checksum) around `payload`.
fn framed(payload: &[u8]) -> Vec<u8> {
    let h = carve_io::fnv1a64(payload);
    let mut out = b"CARVEDEM".to_vec();
    out.extend_from_slice(&1u32.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&h.to_le_bytes());
    out.extend_from_slice(payload);
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Truncated, changed or garbage files: an error, never a panic; and a state that
    /// decodes from a re-framed damaged payload is refused or restored, never a panic.
    #[test]
    fn damaged_state_files_never_panic(
        cut in 0usize..4096,
        flips in proptest::collection::vec((0usize..1 << 20, any::<u8>()), 1..8),
        garbage in proptest::collection::vec(any::<u8>(), 0..512),
    ) {
        thread_local! {
            static GOOD: Vec<u8> = small_state();
        }
        GOOD.with(|good| {
            let n = good.len();
            prop_assert!(read_bytes(&good[..n.saturating_sub(cut + 1)]).is_err());
            let mut bad = good.clone();
            for &(at, x) in &flips {
                let at = at % n;
                bad[at] ^= x | 1;
            }
            prop_assert!(read_bytes(&bad).is_err());
            // Past the checksum: the decoder and the restore's checks.
            if let Ok(s) = read_bytes(&framed(&bad[28..])) {
                let mut w = bed();
                let _ = w.restore(&s);
            }
            prop_assert!(read_bytes(&framed(&garbage)).is_err() || garbage.len() >= 16);
            let mut head = good[..28.min(n)].to_vec();
            head.extend_from_slice(&garbage);
            prop_assert!(read_bytes(&head).is_err());
            Ok(())
        })?;
    }
}

/// Two particles over a floor, one shot into it at 400 m/s: it blows up within 100 steps.
fn doomed() -> World {
    let mut ps = one(DVec3::new(0.0, 0.0, R + 1e-4));
    ps.push(ParticleSpec::at_rest(
        DVec3::new(0.5, 0.0, R + 1e-3),
        R,
        M,
        0,
    ))
    .unwrap();
    ps.velocity[1] = DVec3::new(0.0, 0.0, -400.0);
    world(
        WorldConfig::default(),
        ContactParams::paper_particle(),
        ps,
        floor(),
    )
}

/// Steps until the blow-up; its message and the step it happened at.
fn blow_up(w: &mut World) -> (String, u64) {
    for _ in 0..200 {
        if let Err(e) = w.step() {
            assert!(matches!(e, carve_dem::DemError::BlowUp { .. }), "{e}");
            return (e.to_string(), w.steps());
        }
    }
    panic!("no blow-up");
}

#[test]
fn a_blow_up_names_the_last_good_checkpoint_which_reproduces_it() {
    let (msg, _) = blow_up(&mut doomed());
    assert!(msg.contains("no checkpoint was written"), "{msg}");
    let dir = std::env::temp_dir().join(format!("carve-dem-blowup-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.bin");
    let mut w = doomed();
    w.save_state(&path).unwrap();
    assert_eq!(w.last_checkpoint(), Some(path.as_path()));
    let (msg, step) = blow_up(&mut w);
    assert!(
        msg.contains(&format!("last good checkpoint: {}", path.display())),
        "{msg}"
    );
    assert!(
        msg.contains("particle 1") && msg.contains("overlap"),
        "{msg}"
    );
    // Resuming from it blows up at the same step, with the same message but for the
    // checkpoint, which the fresh world was not told of.
    let mut again = doomed();
    again.restore(&DemState::read(&path).unwrap()).unwrap();
    let (msg2, step2) = blow_up(&mut again);
    assert_eq!(step2, step);
    assert_eq!(
        msg2.replace("no checkpoint was written", ""),
        msg.replace(&format!("last good checkpoint: {}", path.display()), "")
    );
    std::fs::remove_dir_all(&dir).ok();
}

//! Results do not depend on the thread count nor on how often the neighbour list is
//! rebuilt.

mod common;

use carve_dem::{ContactParams, Particles, World, WorldConfig};
use common::*;
use glam::DVec3;

/// A box of particles falling onto a floor: thousands of contacts, rebuilds, sliding.
fn pour(skin: f64) -> World {
    pour_with(WorldConfig::default().with_skin(skin))
}

fn pour_with(cfg: WorldConfig) -> World {
    let mut ps: Particles = cloud(14, 2.1 * R, 0.3, 42);
    for x in ps.position.iter_mut() {
        *x += DVec3::new(0.0, 0.0, 2.0 * R);
    }
    let mut walls = floor();
    walls.push(carve_dem::PlaneWall::new(DVec3::new(-R, 0.0, 0.0), DVec3::X, 1).unwrap());
    world(cfg, ContactParams::paper_particle(), ps, walls)
}

fn run_with_threads(
    threads: usize,
    skin: f64,
    steps: u64,
) -> (Vec<DVec3>, Vec<DVec3>, Vec<DVec3>, u64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut w = pour(skin);
        let mut contacts = 0u64;
        for _ in 0..steps {
            contacts += w.step().unwrap().pair_contacts as u64;
        }
        assert!(contacts > 10_000, "the pour must collide: {contacts}");
        let p = w.particles();
        (
            p.position.clone(),
            p.velocity.clone(),
            p.angular_velocity.clone(),
            w.list_builds(),
        )
    })
}

#[test]
fn one_and_two_threads_are_bit_identical() {
    let a = run_with_threads(1, 1e-3, 1_500);
    let b = run_with_threads(2, 1e-3, 1_500);
    assert!(a.3 > 1, "the list must have been rebuilt during the run");
    assert_eq!(a.0, b.0, "positions differ between 1 and 2 threads");
    assert_eq!(a.1, b.1, "velocities differ");
    assert_eq!(a.2, b.2, "angular velocities differ");
    let c = run_with_threads(3, 1e-3, 1_500);
    assert_eq!(a.0, c.0, "positions differ between 1 and 3 threads");
}

/// The motion checksum the benchmarks print: equal for a world and its copy, changed by
/// one step and by the last bit of one velocity component.
#[test]
fn motion_checksum_tells_one_bit_apart() {
    let w = pour(1e-3);
    let h = w.motion_checksum();
    assert_eq!(w.clone().motion_checksum(), h);
    let mut stepped = w.clone();
    stepped.step().unwrap();
    assert_ne!(stepped.motion_checksum(), h);
    let mut flipped = w.clone();
    let v = &mut flipped.particles_mut().velocity[7];
    v.y = f64::from_bits(v.y.to_bits() ^ 1);
    assert_ne!(flipped.motion_checksum(), h);
}

/// History is carried across list rebuilds: a small skin (many rebuilds) and a large one
/// (few) give the same motion.
#[test]
fn rebuild_frequency_does_not_change_the_result() {
    let a = run_with_threads(2, 2e-4, 1_500);
    let b = run_with_threads(2, 4e-3, 1_500);
    assert!(a.3 > 3 * b.3, "builds: {} vs {}", a.3, b.3);
    let worst =
        a.0.iter()
            .zip(&b.0)
            .map(|(x, y)| (*x - *y).length())
            .fold(0.0, f64::max);
    assert!(worst < 1e-12, "positions differ by {worst:e} m");
}

/// A state exported mid-run and imported into a fresh world continues bit for bit:
/// tangential history and sleep survive the round trip.
#[test]
fn exported_state_continues_bit_for_bit() {
    let mut a = pour(1e-3);
    a.run(800).unwrap();
    let saved = a.export_state();
    assert!(
        saved.pair_history.len() > 100,
        "history to carry: {}",
        saved.pair_history.len()
    );
    a.run(400).unwrap();
    let mut b = pour(1e-3);
    b.import_state(&saved).unwrap();
    b.run(400).unwrap();
    assert_eq!(a.particles().position, b.particles().position);
    assert_eq!(a.particles().velocity, b.particles().velocity);
    assert_eq!(a.time(), b.time());
    // A state of another world is refused.
    let mut c = world(
        WorldConfig::default(),
        ContactParams::paper_particle(),
        one(DVec3::new(0.0, 0.0, R)),
        floor(),
    );
    assert!(c.import_state(&saved).is_err());
}

/// The AVX2 and AVX-512 copies of the pair and particle passes (used where the
/// processor has them) compute the same bits as the baseline copies, under each of the
/// three compiled laws (the default, the total cap, and a law read at run time: free
/// rotation, so torques are exerted), with sleeping on and off.
#[test]
fn vector_units_do_not_change_the_result() {
    use carve_dem::{
        ContactLaw, RollingModel, SleepConfig, TangentialModel, VectorCopy, VectorUnits,
    };
    let laws = [
        ContactLaw::default(),
        ContactLaw::default().with_tangential(TangentialModel::HistoryTotalCap),
        ContactLaw::default().with_rolling(RollingModel::None),
    ];
    let mut compared = Vec::new();
    let mut omegas = Vec::new();
    for (k, law) in laws.into_iter().enumerate() {
        let sleep = SleepConfig::default().with_enabled(k == 0);
        let run = |units: VectorUnits| {
            let mut w = pour_with(WorldConfig::default().with_law(law).with_sleep(sleep));
            w.set_vector_units(units);
            let mut contacts = 0u64;
            for _ in 0..900 {
                contacts += w.step().unwrap().pair_contacts as u64;
            }
            assert!(contacts > 5_000, "the pour must collide: {contacts}");
            (w.export_state(), w.vector_units().1)
        };
        let (base, base_copy) = run(VectorUnits::Baseline);
        assert_eq!(
            base_copy,
            VectorCopy::Baseline,
            "Baseline must use the baseline copies"
        );
        for units in [VectorUnits::Avx2, VectorUnits::Detect] {
            let (wide, copy) = run(units);
            compared.push(copy);
            let what = format!("law {k}, {units:?} ({})", copy.name());
            same(&what, "position", &base.position, &wide.position);
            same(&what, "velocity", &base.velocity, &wide.velocity);
            same(
                &what,
                "angular velocity",
                &base.angular_velocity,
                &wide.angular_velocity,
            );
            same(
                &what,
                "pair history",
                &base.pair_history,
                &wide.pair_history,
            );
            same(
                &what,
                "wall history",
                &base.wall_history,
                &wide.wall_history,
            );
            same(&what, "sleep", &base.asleep, &wide.asleep);
            if units == VectorUnits::Detect {
                omegas.push(wide.angular_velocity);
            }
        }
    }
    // Free rotation exerts torques (the torque path was compared too); the paper's law
    // does not.
    assert_ne!(
        omegas[0], omegas[2],
        "free rotation must turn the particles"
    );
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        let avx512 = avx2
            && std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl");
        if avx2 {
            assert!(
                compared.contains(&VectorCopy::Avx2),
                "AVX2 is present, so VectorUnits::Avx2 must have used it"
            );
        }
        if avx512 {
            assert!(
                compared.contains(&VectorCopy::Avx512),
                "AVX-512 is present, so Detect must have used it"
            );
        }
    }
    for copy in [VectorCopy::Avx2, VectorCopy::Avx512] {
        if !compared.contains(&copy) {
            eprintln!(
                "no {} on this processor: its copy was not compared",
                copy.name()
            );
        }
    }
}

/// Fails, naming the first differing entry, unless `a` and `b` are equal.
fn same<T: PartialEq + std::fmt::Debug>(run: &str, what: &str, a: &[T], b: &[T]) {
    assert_eq!(a.len(), b.len(), "{run}: {what}: lengths differ");
    if let Some(i) = (0..a.len()).find(|&i| a[i] != b[i]) {
        panic!(
            "{run}: {what} differs from the baseline copies' run, first at {i}: {:?} against {:?}",
            a[i], b[i]
        );
    }
}

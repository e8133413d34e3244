//! Results do not depend on the thread count nor on how often the neighbour list is
//! rebuilt.

mod common;

use carve_dem::{ContactParams, Particles, World, WorldConfig};
use common::*;
use glam::DVec3;

/// A box of particles falling onto a floor: thousands of contacts, rebuilds, sliding.
fn pour(skin: f64) -> World {
    let cfg = WorldConfig::default().with_skin(skin);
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

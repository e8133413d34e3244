//! A world's own thread count (`World::set_threads`): the same bits on one thread as on
//! two, without `RAYON_NUM_THREADS`.

mod common;

use carve_dem::{ContactParams, PlaneWall, World, WorldConfig};
use common::*;
use glam::DVec3;

/// 1,000 spheres (two chunks of the particle pass) colliding as they fall onto a floor.
fn heap(threads: usize) -> World {
    let p = ContactParams::paper_particle().with_friction(0.3);
    // The cloud's lowest centres sit at z = 0 (within its jitter): the floor below them.
    let floor = vec![PlaneWall::new(DVec3::new(0.0, 0.0, -1.5 * R), DVec3::Z, 1).unwrap()];
    let mut w = world(
        WorldConfig::default(),
        p,
        cloud(10, 2.05 * R, 0.2, 3),
        floor,
    );
    w.set_threads(threads).unwrap();
    w
}

#[cfg(feature = "rayon")]
#[test]
fn one_and_two_threads_of_the_worlds_own_pool_give_the_same_bits() {
    let (mut a, mut b) = (heap(1), heap(2));
    assert_eq!((a.threads(), b.threads()), (1, 2));
    a.run(1_500).unwrap();
    for _ in 0..1_500 {
        b.step().unwrap();
    }
    let (pa, pb) = (a.particles(), b.particles());
    assert!(
        pa.velocity.iter().any(|v| v.length() > 0.1),
        "the heap moves"
    );
    assert_eq!(pa.position, pb.position);
    assert_eq!(pa.velocity, pb.velocity);
    assert_eq!(pa.angular_velocity, pb.angular_velocity);
    assert_eq!(pa.force, pb.force);
    // A clone keeps its pool.
    assert_eq!(b.clone().threads(), 2);
}

#[test]
fn zero_threads_are_refused() {
    let mut w = heap(1);
    let e = w.set_threads(0).unwrap_err().to_string();
    assert!(e.contains("threads") && e.contains("at least 1"), "{e}");
    assert_eq!(w.threads(), 1, "the old pool is kept");
}

/// Built without the `rayon` feature (`cargo test -p carve-dem --no-default-features`), a
/// world runs on the calling thread: one thread is accepted, more are refused naming the
/// feature.
#[cfg(not(feature = "rayon"))]
#[test]
fn without_rayon_a_world_has_one_thread() {
    let mut w = heap(1);
    assert_eq!(w.threads(), 1);
    let e = w.set_threads(2).unwrap_err().to_string();
    assert!(e.contains("rayon"), "{e}");
    w.run(100).unwrap();
}

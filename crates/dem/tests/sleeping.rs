//! Sleeping: a bed at rest stops costing work, wakes where something moves, and the
//! result agrees with the run where every particle is integrated.

mod common;

use std::sync::Arc;

use carve_dem::lattice::hex_monolayer;
use carve_dem::mesh::box_mesh;
use carve_dem::{MeshShape, ParticleSpec, Particles, PlaneWall, RigidBody, World};
use common::*;
use glam::{DQuat, DVec3};

/// A monolayer on a 23° slope with a kinematic block that will plough a furrow.
fn bed(sleep: bool) -> World {
    let cfg = slope_config(sleep);
    let m = snow_base_steel();
    let (snow, base, steel) = (0, 1, 2);
    let (sites, _) = hex_monolayer(800, R, 0.6, 0.3, R).unwrap();
    let mut ps = Particles::new();
    for x in sites {
        ps.push(ParticleSpec::at_rest(x, R, M, snow)).unwrap();
    }
    let walls = vec![PlaneWall::new(DVec3::ZERO, DVec3::Z, base).unwrap()];
    let (v, t) = box_mesh(DVec3::new(0.02, 0.02, 0.01));
    let shape = Arc::new(MeshShape::new(v, t, "block").unwrap());
    // Far above the bed for now: it is lowered into it after the bed settles.
    let block = RigidBody::kinematic(shape, steel, DVec3::new(0.1, 0.15, 0.5), DQuat::IDENTITY);
    World::new(cfg, m, ps, walls, vec![block]).unwrap()
}

fn plough(sleep: bool) -> (World, usize, usize) {
    let mut w = bed(sleep);
    w.run(2_000).unwrap();
    let asleep_before = w.awake_count();
    // Bring the block in from above the bed's upper edge so it presses 1 mm into the layer,
    // and drag it down the slope at 0.3 m/s.
    {
        let b = w.body_mut(0).unwrap();
        b.position = DVec3::new(-0.03, 0.15, 0.01 + 2.0 * R - 1e-3);
        b.velocity = DVec3::new(0.3, 0.0, 0.0);
    }
    let mut least_awake = usize::MAX;
    for _ in 0..20 {
        w.run(400).unwrap();
        least_awake = least_awake.min(w.awake_count());
    }
    (w, asleep_before, least_awake)
}

#[test]
fn settled_bed_sleeps_and_ploughing_matches_the_awake_run() {
    let (awake, _, _) = plough(false);
    let (sleepy, awake_after_settling, least_awake) = plough(true);
    let n = awake.particles().len();
    assert_eq!(
        awake_after_settling, 0,
        "a settled bed falls asleep entirely"
    );
    assert!(
        least_awake < n / 2,
        "only the furrow's neighbourhood stays awake: {least_awake} of {n}"
    );
    // The furrow: particles in the block's path moved, in both runs alike.
    let moved = |w: &World| {
        (0..n)
            .filter(|&i| {
                (w.particles().position[i] - bed(false).particles().position[i]).length() > 1e-3
            })
            .count()
    };
    let (m_awake, m_sleepy) = (moved(&awake), moved(&sleepy));
    assert!(m_awake > 20, "the block must push particles: {m_awake}");
    let worst = (0..n)
        .map(|i| (awake.particles().position[i] - sleepy.particles().position[i]).length())
        .fold(0.0, f64::max);
    // Sleeping freezes particles slower than 1 mm/s; here the difference stays at round-off.
    assert!(
        worst < 1e-6,
        "sleeping changed a particle's end position by {worst:e} m"
    );
    let (fa, fs) = (
        awake.bodies()[0].contact_force,
        sleepy.bodies()[0].contact_force,
    );
    assert!(
        (fa - fs).length() <= 0.05 * fa.length().max(1e-3),
        "block force {fa} vs {fs}"
    );
    assert!((m_awake as i64 - m_sleepy as i64).abs() <= 2 + m_awake as i64 / 20);
}

/// A sleeping particle stays exactly where it is; a moving neighbour keeps its
/// neighbourhood awake while the rest of the bed goes back to sleep.
#[test]
fn neighbours_wake_sleepers() {
    let mut w = bed(true);
    w.run(2_000).unwrap();
    assert_eq!(w.awake_count(), 0);
    let x0 = w.particles().position.clone();
    w.run(500).unwrap();
    assert_eq!(w.particles().position, x0, "sleepers do not move");
    // Kick one particle by hand (which wakes everything once): after 300 steps the bed is
    // asleep again except around the moving particle.
    let i = 400;
    w.particles_mut().velocity[i] = DVec3::new(0.0, 0.3, 0.0);
    w.run(300).unwrap();
    let awake = w.awake_count();
    assert!(awake > 1 && awake < 40, "awake: {awake}");
    assert!(!w.is_asleep(i));
    let neighbours_awake = (0..w.particles().len())
        .filter(|&j| j != i && (x0[j] - x0[i]).length() < 2.3 * R && !w.is_asleep(j))
        .count();
    assert!(
        neighbours_awake >= 1,
        "neighbours awake: {neighbours_awake}"
    );
    // Friction stops it within 0.1 s, then everything sleeps again.
    w.run(20_000).unwrap();
    assert_eq!(w.awake_count(), 0);
}

//! The neighbour list's partial builds inside a running world: a sleeping bed on a rough
//! base of fixed particles, ploughed by a block, gives the same bits whether each build
//! searches only the particles that moved or every particle.

use std::sync::Arc;

use glam::{DQuat, DVec3};

use crate::lattice::{hex_cover, pour_cloud};
use crate::mesh::box_mesh;
use crate::{
    ContactParams, MaterialTable, MeshShape, Mobility, ParticleSpec, Particles, PlaneWall,
    RigidBody, SleepConfig, World, WorldConfig,
};

const R: f64 = 7e-3;
const M: f64 = 1.1e-4;
const MOBILE: usize = 500;
const SETTLE: usize = 20_000;

fn rough_bed(sleep: bool) -> World {
    let cfg = WorldConfig {
        gravity: DVec3::new(0.0, 0.0, -9.81),
        sleep: SleepConfig {
            enabled: sleep,
            ..SleepConfig::default()
        },
        ..WorldConfig::default()
    };
    let mut m = MaterialTable::new();
    let snow = m.add("snow");
    let steel = m.add("steel");
    m.set_pair(
        snow,
        snow,
        ContactParams::paper_particle().with_friction(0.5),
    )
    .unwrap();
    m.set_pair(snow, steel, ContactParams::paper_board())
        .unwrap();
    let (lx, ly) = (0.3, 0.3);
    let mut ps = Particles::new();
    let (cloud, _) = pour_cloud(MOBILE, R, (0.0, lx), (R, ly), 2.2 * R, 0.5, 3).unwrap();
    for x in cloud {
        ps.push(ParticleSpec::at_rest(x, R, M, snow)).unwrap();
    }
    for x in hex_cover(R, 0.0, lx, 0.0, ly, 0.0) {
        let mut s = ParticleSpec::at_rest(x, R, M, snow);
        s.mobility = Mobility::Fixed;
        ps.push(s).unwrap();
    }
    let (v, t) = box_mesh(DVec3::new(0.02, 0.012, 0.01));
    let shape = Arc::new(MeshShape::new(v, t, "block").unwrap());
    let block = RigidBody::kinematic(shape, steel, DVec3::new(0.1, 0.1, 0.5), DQuat::IDENTITY);
    // A side wall beside the block's path: particles it pushes sideways come within the
    // wall's reach between builds.
    let wall = PlaneWall::new(DVec3::ZERO, DVec3::Y, snow).unwrap();
    World::new(cfg, m, ps, vec![wall], vec![block]).unwrap()
}

/// Settles, then drags the block through the bed; `full` forces a full search at every
/// build.
fn plough(sleep: bool, full: bool) -> World {
    plough_world(rough_bed(sleep), full)
}

fn plough_world(mut w: World, full: bool) -> World {
    let step = |w: &mut World| {
        if full {
            w.work.list.full_next = true;
        }
        w.step().unwrap();
    };
    for _ in 0..SETTLE {
        step(&mut w);
    }
    {
        let b = w.body_mut(0).unwrap();
        // From upstream of the bed, its base 1 mm below the first mobile layer's top
        // (centres about 1.63 R above the base's).
        b.position = DVec3::new(-0.025, 0.022, 2.63 * R - 1e-3 + 0.01);
        b.velocity = DVec3::new(0.4, 0.0, 0.0);
    }
    for _ in 0..3_000 {
        step(&mut w);
    }
    w
}

#[test]
fn partial_builds_give_the_bits_of_full_builds() {
    let (partial, full) = (plough(true, false), plough(true, true));
    assert!(
        partial.work.list.partial_builds > 5,
        "the test must exercise partial builds: {} of {}",
        partial.work.list.partial_builds,
        partial.work.list.builds
    );
    assert_eq!(full.work.list.partial_builds, 0);
    assert_eq!(partial.work.list.builds, full.work.list.builds);
    let (a, b) = (partial.particles(), full.particles());
    assert_eq!(a.position, b.position);
    assert_eq!(a.velocity, b.velocity);
    assert_eq!(a.angular_velocity, b.angular_velocity);
    // The block moved particles: the comparison is not of a bed at rest.
    let moved = (0..MOBILE)
        .filter(|&i| (a.position[i] - rough_bed(true).particles().position[i]).length() > 2e-3)
        .count();
    assert!(moved > 10, "particles moved by the block: {moved}");
    assert_eq!(partial.work.list.history, full.work.list.history);
}

/// With sleeping, the pair pass scans only the owners near movers: the bits are those of
/// scanning every owner and testing each pair (a pair is frozen when neither particle can
/// move: both sleep, or one sleeps and the other is fixed).
#[test]
fn the_scan_set_gives_the_bits_of_scanning_every_owner() {
    let scanned = plough(true, false);
    let mut all = rough_bed(true);
    all.work.scan_all = true;
    let all = plough_world(all, false);
    assert!(
        scanned.awake_count() < MOBILE / 4,
        "most of the bed sleeps: {} awake",
        scanned.awake_count()
    );
    assert_eq!(scanned.particles().position, all.particles().position);
    assert_eq!(scanned.particles().velocity, all.particles().velocity);
    assert_eq!(scanned.work.list.history, all.work.list.history);
}

/// A particle crossing a still field of particles towards a wall, without gravity: every
/// build is partial (one particle moves), and the wall it comes within reach of after
/// the first build still stops it, as with full builds.
#[test]
fn a_partial_build_finds_the_walls_a_moved_particle_reaches() {
    let run = |full: bool| {
        let mut m = MaterialTable::new();
        let snow = m.add("snow");
        m.set_pair(snow, snow, ContactParams::paper_particle())
            .unwrap();
        let mut ps = Particles::new();
        for a in 0..10 {
            for b in 0..10 {
                let x = DVec3::new(0.1 + 3.0 * R * a as f64, 0.05 + 3.0 * R * b as f64, 0.0);
                ps.push(ParticleSpec::at_rest(x, R, M, snow)).unwrap();
            }
        }
        let mut mover = ParticleSpec::at_rest(DVec3::new(0.0, 0.2, 0.0), R, M, snow);
        mover.velocity = DVec3::new(0.0, -1.0, 0.0);
        ps.push(mover).unwrap();
        let wall = PlaneWall::new(DVec3::ZERO, DVec3::Y, snow).unwrap();
        let cfg = WorldConfig {
            gravity: DVec3::ZERO,
            ..WorldConfig::default()
        };
        let mut w = World::new(cfg, m, ps, vec![wall], vec![]).unwrap();
        for _ in 0..25_000 {
            if full {
                w.work.list.full_next = true;
            }
            w.step().unwrap();
        }
        w
    };
    let (partial, full) = (run(false), run(true));
    assert!(
        partial.work.list.partial_builds > 100,
        "{}",
        partial.work.list.partial_builds
    );
    // It ends at the wall (the dashpot takes most of its energy), not through it.
    let y = partial.particles().position[100].y;
    assert!(
        y > 0.9 * R && y < 0.05,
        "the wall stopped the mover: y = {y}"
    );
    assert_eq!(partial.particles().position, full.particles().position);
    assert_eq!(partial.particles().velocity, full.particles().velocity);
}

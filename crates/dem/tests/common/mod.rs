//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::sync::Arc;

use carve_dem::mesh::box_mesh;
use carve_dem::{
    ContactParams, MaterialId, MaterialTable, MeshShape, ParticleSpec, Particles, PlaneWall,
    RigidBody, World, WorldConfig,
};
use glam::{DMat3, DQuat, DVec3};

/// Table 2 particle radius (m) and mass (kg).
pub const R: f64 = 7e-3;
pub const M: f64 = 1.1e-4;

/// A table with "snow" (0) and "wall" (1), both pairs set to `p`.
pub fn materials(p: ContactParams) -> MaterialTable {
    let mut m = MaterialTable::new();
    let snow = m.add("snow");
    let wall = m.add("wall");
    m.set_pair(snow, snow, p).unwrap();
    m.set_pair(snow, wall, p).unwrap();
    m
}

/// One particle at rest at `x`.
pub fn one(x: DVec3) -> Particles {
    let mut p = Particles::new();
    p.push(ParticleSpec::at_rest(x, R, M, 0)).unwrap();
    p
}

/// A floor at z = 0.
pub fn floor() -> Vec<PlaneWall> {
    vec![PlaneWall::new(DVec3::ZERO, DVec3::Z, 1).unwrap()]
}

/// World with the given pieces and config.
pub fn world(
    config: WorldConfig,
    p: ContactParams,
    particles: Particles,
    walls: Vec<PlaneWall>,
) -> World {
    World::new(config, materials(p), particles, walls, vec![]).unwrap()
}

/// A deterministic pseudo-random sequence in [0, 1) (xorshift64*).
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn in_range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// Particles on a jittered cubic lattice inside a box of `n` per side, spacing `s`
/// (m), with random velocities of size up to `v` (m/s).
pub fn cloud(n: usize, s: f64, v: f64, seed: u64) -> Particles {
    let mut rng = Rng(seed);
    let mut p = Particles::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let x = DVec3::new(i as f64, j as f64, k as f64) * s
                    + DVec3::new(
                        rng.in_range(-0.1, 0.1),
                        rng.in_range(-0.1, 0.1),
                        rng.in_range(-0.1, 0.1),
                    ) * (s - 2.0 * R);
                let vel = DVec3::new(
                    rng.in_range(-1.0, 1.0),
                    rng.in_range(-1.0, 1.0),
                    rng.in_range(-1.0, 1.0),
                ) * v;
                let mut spec = ParticleSpec::at_rest(x, R * rng.in_range(0.8, 1.0), M, 0);
                spec.velocity = vel;
                spec.angular_velocity =
                    DVec3::new(rng.in_range(-1.0, 1.0), rng.in_range(-1.0, 1.0), 0.0) * 50.0;
                p.push(spec).unwrap();
            }
        }
    }
    p
}

/// A 23° slope's gravity (slope frame) with sleeping on or off.
pub fn slope_config(sleep: bool) -> WorldConfig {
    let th = 23f64.to_radians();
    WorldConfig::default()
        .with_gravity(DVec3::new(9.81 * th.sin(), 0.0, -9.81 * th.cos()))
        .with_sleep(carve_dem::SleepConfig::default().with_enabled(sleep))
}

/// Materials "snow" (0), "base" (1) and "steel" (2): Table 2 between particles, base
/// friction 0.5, the paper's board contact against steel.
pub fn snow_base_steel() -> MaterialTable {
    let mut m = MaterialTable::new();
    let snow = m.add("snow");
    let base = m.add("base");
    let steel = m.add("steel");
    let p = ContactParams::paper_particle();
    m.set_pair(snow, snow, p).unwrap();
    m.set_pair(snow, base, p.with_friction(0.5)).unwrap();
    m.set_pair(snow, steel, ContactParams::paper_board())
        .unwrap();
    m
}

/// A free steel block (40 × 40 × 20 mm, 50 g, the box's own inertia) of material
/// `material`, at rest at `at` (m), unrotated: the body the restart and edit tests slide
/// down a bed.
pub fn sliding_block(material: MaterialId, at: DVec3) -> RigidBody {
    let h = DVec3::new(0.02, 0.02, 0.01);
    let (v, t) = box_mesh(h);
    let shape = Arc::new(MeshShape::new(v, t, "block").unwrap());
    let mass = 0.05;
    let inertia = DMat3::from_diagonal(
        DVec3::new(
            h.y * h.y + h.z * h.z,
            h.x * h.x + h.z * h.z,
            h.x * h.x + h.y * h.y,
        ) * (4.0 * mass / 3.0),
    );
    RigidBody::free(
        shape,
        material,
        mass,
        DVec3::ZERO,
        inertia,
        at,
        DQuat::IDENTITY,
    )
    .unwrap()
}

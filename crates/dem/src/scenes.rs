//! Ready-made worlds: the benchmark scenes of `cargo xtask bench` and of
//! `examples/paper_bed.rs`, in one place so that every timing runs the same bed
//! (`docs/bench/README.md`).

use glam::DVec3;

use crate::error::DemError;
use crate::lattice::hex_monolayer;
use crate::material::{ContactParams, MaterialTable};
use crate::particles::{ParticleSpec, Particles};
use crate::wall::PlaneWall;
use crate::world::{World, WorldConfig};

/// Particle radius of Table 2, m.
pub const PAPER_RADIUS_M: f64 = 7e-3;
/// Particle mass of Table 2, kg.
pub const PAPER_MASS_KG: f64 = 1.1e-4;
/// The paper's slope angle, degrees.
pub const PAPER_SLOPE_DEG: f64 = 23.0;
/// The paper's slope, down the fall line (m) and across (m).
pub const PAPER_SLOPE_M: (f64, f64) = (2.7, 1.5);
/// Friction of the bed's base plane (tan 23° = 0.424 would let the layer slide).
pub const PAPER_BASE_MU: f64 = 0.5;

/// The `paper-bed` scene: `count` spheres of Table 2 (22,821 in the paper) as a
/// hexagonal monolayer on the 23° slope, in the slope frame (X down the fall line, Z out
/// of the base): base plane z = 0 with μ = 0.5, walls at the four edges, dt = 1e-5 s.
/// Not settled: step it (3,000 steps bring it to rest).
pub fn paper_bed(count: usize) -> Result<World, DemError> {
    let (r, m_p) = (PAPER_RADIUS_M, PAPER_MASS_KG);
    let (lx, ly) = PAPER_SLOPE_M;
    let th = PAPER_SLOPE_DEG.to_radians();
    let g = 9.81;
    let cfg = WorldConfig {
        gravity: DVec3::new(g * th.sin(), 0.0, -g * th.cos()),
        dt: 1e-5,
        ..WorldConfig::default()
    };
    let mut m = MaterialTable::new();
    let snow = m.add("snow");
    let base = m.add("base");
    let wall = m.add("wall");
    let p = ContactParams::paper_particle();
    m.set_pair(snow, snow, p)?;
    m.set_pair(snow, base, p.with_friction(PAPER_BASE_MU))?;
    m.set_pair(snow, wall, p)?;
    let (sites, _) =
        hex_monolayer(count, r, lx, ly, r).ok_or_else(|| DemError::InvalidParameter {
            what: format!("sphere count (radius {r} m on {lx} × {ly} m)"),
            value: count as f64,
            valid: "the spheres must fit on the slope as a monolayer",
        })?;
    let mut ps = Particles::new();
    for x in sites {
        ps.push(ParticleSpec::at_rest(x, r, m_p, snow))?;
    }
    let walls = vec![
        PlaneWall::new(DVec3::ZERO, DVec3::Z, base)?,
        PlaneWall::new(DVec3::ZERO, DVec3::X, wall)?,
        PlaneWall::new(DVec3::new(lx, 0.0, 0.0), -DVec3::X, wall)?,
        PlaneWall::new(DVec3::ZERO, DVec3::Y, wall)?,
        PlaneWall::new(DVec3::new(0.0, ly, 0.0), -DVec3::Y, wall)?,
    ];
    World::new(cfg, m, ps, walls, vec![])
}

/// The `pour` scene: a `side`³ block of Table 2 spheres, 0.02 m above the floor of an
/// open box that just holds it (dense 3D contacts, neighbour-list rebuilds).
pub fn pour(side: usize) -> Result<World, DemError> {
    let (r, m_p) = (PAPER_RADIUS_M, PAPER_MASS_KG);
    let mut m = MaterialTable::new();
    let snow = m.add("snow");
    let wall = m.add("wall");
    let p = ContactParams::paper_particle();
    m.set_pair(snow, snow, p)?;
    m.set_pair(snow, wall, p)?;
    let s = 2.05 * r;
    let mut ps = Particles::new();
    for k in 0..side {
        for j in 0..side {
            for i in 0..side {
                let x = DVec3::new(
                    r + i as f64 * s,
                    r + j as f64 * s + 0.3 * r * (k % 2) as f64,
                    r + 0.02 + k as f64 * s,
                );
                ps.push(ParticleSpec::at_rest(x, r, m_p, snow))?;
            }
        }
    }
    let l = side as f64 * s + r;
    let walls = vec![
        PlaneWall::new(DVec3::ZERO, DVec3::Z, wall)?,
        PlaneWall::new(DVec3::ZERO, DVec3::X, wall)?,
        PlaneWall::new(DVec3::new(l, 0.0, 0.0), -DVec3::X, wall)?,
        PlaneWall::new(DVec3::ZERO, DVec3::Y, wall)?,
        PlaneWall::new(DVec3::new(0.0, l, 0.0), -DVec3::Y, wall)?,
    ];
    World::new(WorldConfig::default(), m, ps, walls, vec![])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_have_what_they_promise_and_refuse_an_overfull_slope() {
        let w = paper_bed(500).unwrap();
        assert_eq!(w.particles().len(), 500);
        assert_eq!(w.walls().len(), 5);
        // Every sphere rests on the base, inside the slope.
        let (lx, ly) = PAPER_SLOPE_M;
        for x in &w.particles().position {
            assert!((x.z - PAPER_RADIUS_M).abs() < 1e-12);
            assert!(x.x >= PAPER_RADIUS_M && x.x <= lx - PAPER_RADIUS_M);
            assert!(x.y >= PAPER_RADIUS_M && x.y <= ly - PAPER_RADIUS_M);
        }
        assert!(matches!(
            paper_bed(100_000),
            Err(DemError::InvalidParameter { .. })
        ));
        assert_eq!(pour(4).unwrap().particles().len(), 64);
    }
}

//! Scenes a downstream program builds with `carve-dem` alone: a column of spheres on a
//! floor, a dam of spheres behind a gate, a box-shaped mesh body on a bed of fixed
//! spheres. The tests in `tests/` run them and compare with what mechanics says.
//!
//! Everything here goes through the solver's public API: `World::builder`, the
//! configuration setters, `MaterialTable`, `ParticleSpec`, `PlaneWall`, `RigidBody` and
//! `MeshShape`, and the re-exported `carve_dem::glam` and `carve_dem::parry3d_f64`.

use std::sync::Arc;

use carve_dem::glam::{DMat3, DQuat, DVec3};
use carve_dem::parry3d_f64::mass_properties::MassProperties;
use carve_dem::{
    ContactParams, DemError, MaterialId, MaterialTable, MeshShape, Mobility, ParticleSpec,
    Particles, PlaneWall, RigidBody, World, WorldConfig,
};

/// Sphere radius of the seed paper's snow particles (m).
pub const RADIUS: f64 = 0.007;
/// Their mass (kg).
pub const MASS: f64 = 1.1e-4;
/// Gravity's magnitude (m/s²), along −z in every scene.
pub const G: f64 = 9.81;

/// The materials of every scene: snow spheres, the floor and walls, a board.
pub struct Materials {
    /// The table, with every pair that can meet set to the paper's Table 2.
    pub table: MaterialTable,
    /// Snow spheres.
    pub snow: MaterialId,
    /// Floor, gate and side walls.
    pub wall: MaterialId,
    /// A rigid body's surface.
    pub board: MaterialId,
}

/// Table 2's parameters for every pair: snow–snow and snow–wall as particles, snow–board
/// as the board.
pub fn materials() -> Result<Materials, DemError> {
    let mut table = MaterialTable::new();
    let snow = table.add("snow");
    let wall = table.add("wall");
    let board = table.add("board");
    table.set_pair(snow, snow, ContactParams::paper_particle())?;
    table.set_pair(snow, wall, ContactParams::paper_particle())?;
    table.set_pair(snow, board, ContactParams::paper_board())?;
    Ok(Materials {
        table,
        snow,
        wall,
        board,
    })
}

fn config() -> WorldConfig {
    WorldConfig::default().with_gravity(DVec3::new(0.0, 0.0, -G))
}

/// `n` spheres stacked on the z axis, each touching the one below, the lowest touching a
/// floor at z = 0; on `threads` threads.
pub fn column(n: usize, threads: usize) -> Result<World, DemError> {
    let m = materials()?;
    let mut particles = Particles::new();
    for i in 0..n {
        let z = RADIUS * (1.0 + 2.0 * i as f64);
        particles.push(ParticleSpec::at_rest(
            DVec3::new(0.0, 0.0, z),
            RADIUS,
            MASS,
            m.snow,
        ))?;
    }
    World::builder()
        .config(config())
        .materials(m.table)
        .particles(particles)
        .wall(PlaneWall::new(DVec3::ZERO, DVec3::Z, m.wall)?)
        .threads(threads)
        .build()
}

/// The dam: `nz` layers of spheres in a channel along x with a floor, two side walls, a
/// back wall and a gate at the front (wall index 4), on `threads` threads. Even layers
/// hold `nx` spheres along x (spacing 2.05 radii), odd ones `nx − 1` in the hollows
/// between them (a hexagonal stacking in the x–z plane, so the front leans on the
/// gate); `ny` rows across. Each sphere is nudged across by a seeded offset so that the
/// dam collapses unevenly, as a poured one would.
pub fn dam(nx: usize, ny: usize, nz: usize, seed: u64, threads: usize) -> Result<World, DemError> {
    let m = materials()?;
    let spacing = 2.05 * RADIUS;
    // Touching in the x–z plane would be sqrt(4 − 1.025²) = 1.717 radii apart; a little
    // more leaves the layers a gap to fall through at the start.
    let rise = 1.75 * RADIUS;
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut nudge = || {
        // xorshift64*: a few bits of jitter, well inside the rows' gap.
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        let u = (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        (u - 0.5) * 0.04 * RADIUS
    };
    let mut particles = Particles::new();
    for k in 0..nz {
        let (count, first) = if k % 2 == 0 { (nx, 0.5) } else { (nx - 1, 1.0) };
        for j in 0..ny {
            for i in 0..count {
                let p = DVec3::new(
                    spacing * (i as f64 + first),
                    spacing * (j as f64 + 0.5) + nudge(),
                    1.025 * RADIUS + rise * k as f64,
                );
                particles.push(ParticleSpec::at_rest(p, RADIUS, MASS, m.snow))?;
            }
        }
    }
    let width = spacing * ny as f64;
    let length = spacing * nx as f64;
    World::builder()
        .config(config())
        .materials(m.table)
        .particles(particles)
        .wall(PlaneWall::new(DVec3::ZERO, DVec3::Z, m.wall)?)
        .wall(PlaneWall::new(DVec3::ZERO, DVec3::Y, m.wall)?)
        .wall(PlaneWall::new(
            DVec3::new(0.0, width, 0.0),
            -DVec3::Y,
            m.wall,
        )?)
        .wall(PlaneWall::new(DVec3::ZERO, DVec3::X, m.wall)?)
        .wall(PlaneWall::new(
            DVec3::new(length, 0.0, 0.0),
            -DVec3::X,
            m.wall,
        )?)
        .threads(threads)
        .build()
}

/// A solid box of half-extents `half` (m) and `density` (kg/m³), free, its base `gap`
/// (m) above a square bed of `n × n` fixed spheres that touch their neighbours. Its mass
/// properties come from parry (through `carve_dem::parry3d_f64`), as a downstream program
/// would get them for a mesh of its own.
pub fn box_on_fixed_bed(half: DVec3, density: f64, n: usize, gap: f64) -> Result<World, DemError> {
    let m = materials()?;
    let mut particles = Particles::new();
    let side = 2.0 * RADIUS * n as f64;
    for j in 0..n {
        for i in 0..n {
            let p = DVec3::new(
                2.0 * RADIUS * (i as f64 + 0.5) - side / 2.0,
                2.0 * RADIUS * (j as f64 + 0.5) - side / 2.0,
                0.0,
            );
            let mut spec = ParticleSpec::at_rest(p, RADIUS, MASS, m.snow);
            spec.mobility = Mobility::Fixed;
            particles.push(spec)?;
        }
    }
    let (vertices, triangles) = carve_dem::mesh::box_mesh(half);
    let props = MassProperties::from_trimesh(density, &vertices, &triangles);
    let inertia: DMat3 = props.reconstruct_inertia_matrix();
    let shape = Arc::new(MeshShape::new(vertices, triangles, "box")?);
    let body = RigidBody::free(
        shape,
        m.board,
        props.mass(),
        props.local_com,
        inertia,
        DVec3::new(0.0, 0.0, RADIUS + gap + half.z),
        DQuat::IDENTITY,
    )?;
    World::builder()
        .config(config())
        .materials(m.table)
        .particles(particles)
        .body(body)
        .build()
}

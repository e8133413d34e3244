//! Pour spheres into a box and watch them settle: the smallest complete use of carve-dem.
//!
//! ```text
//! cargo run --release -p carve-dem --example pour_box -- [OUT_DIR]
//! ```
//! Prints a line of statistics every 0.05 s of simulated time and, when OUT_DIR is
//! given, writes VTK snapshots there (open `particles_*.vtk` in ParaView).

use carve_dem::vtk::Snapshots;
use carve_dem::{
    ContactParams, MaterialTable, ParticleSpec, Particles, PlaneWall, World, WorldConfig,
};
use glam::DVec3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Materials: the parameters are per pair (Table 2 of the seed paper for snow on snow).
    let mut materials = MaterialTable::new();
    let snow = materials.add("snow");
    let steel = materials.add("steel");
    materials.set_pair(snow, snow, ContactParams::paper_particle())?;
    materials.set_pair(
        snow,
        steel,
        ContactParams::paper_particle().with_friction(0.3),
    )?;

    // A loose 10 × 10 × 10 block of 7 mm spheres, jittered so they do not stack in
    // columns, above a 0.2 m square box.
    let (r, m) = (7e-3, 1.1e-4);
    let mut particles = Particles::new();
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut jitter = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 4e-3 - 2e-3
    };
    for k in 0..10 {
        for j in 0..10 {
            for i in 0..10 {
                let x = DVec3::new(
                    0.015 + i as f64 * 0.018,
                    0.015 + j as f64 * 0.018,
                    0.05 + k as f64 * 0.018,
                ) + DVec3::new(jitter(), jitter(), jitter());
                particles.push(ParticleSpec::at_rest(x, r, m, snow))?;
            }
        }
    }
    let side = 0.2;
    let walls = vec![
        PlaneWall::new(DVec3::ZERO, DVec3::Z, steel)?,
        PlaneWall::new(DVec3::ZERO, DVec3::X, steel)?,
        PlaneWall::new(DVec3::new(side, 0.0, 0.0), -DVec3::X, steel)?,
        PlaneWall::new(DVec3::ZERO, DVec3::Y, steel)?,
        PlaneWall::new(DVec3::new(0.0, side, 0.0), -DVec3::Y, steel)?,
    ];

    // The world checks the step against its stable limit and refuses one above it.
    let mut world = World::builder()
        .config(WorldConfig::default())
        .materials(materials)
        .particles(particles)
        .walls(walls)
        .build()?;
    println!(
        "stable step {:.3e} s ({})",
        world.step_limit().dt,
        world.step_limit().reason
    );

    let snapshots = std::env::args()
        .nth(1)
        .map(|dir| Snapshots::new(dir, 5_000));
    let steps_per_report = (0.05 / world.config().dt).round() as u64;
    for _ in 0..10 {
        for _ in 0..steps_per_report {
            let stats = world.step()?;
            if let Some(s) = &snapshots {
                s.maybe_write(&world)?;
            }
            if stats.step % steps_per_report == 0 {
                println!(
                    "t = {:.2} s  kinetic {:.3e} J  max speed {:.3} m/s  contacts {}  max overlap {:.2e} r",
                    stats.time,
                    stats.kinetic_energy,
                    stats.max_speed,
                    stats.pair_contacts + stats.wall_contacts,
                    stats.max_overlap_ratio
                );
            }
        }
    }
    Ok(())
}

//! One simulated angle-of-repose test: fill, settle behind the plate, remove the plate,
//! run the flow until the heap is at rest, measure.

use std::sync::Arc;

use carve_dem::mesh::box_mesh;
use carve_dem::{
    ContactParams, MaterialTable, MeshShape, ParticleSpec, Particles, PlaneWall, RigidBody,
    SleepConfig, World, WorldConfig,
};
use glam::{DQuat, DVec3};
use rayon::prelude::*;
use serde::Serialize;

use crate::angle::{measure, AngleFit};
use crate::config::{AngleTest, PlateRemoval, RestCriterion};
use crate::error::CalibrateError;
use crate::material::SnowMaterial;
use crate::runcache::Runs;

/// The outcome of one test with one seed.
#[derive(Clone, Debug, Serialize)]
pub struct HeapRun {
    /// Seed of the packing.
    pub seed: u64,
    /// Number of particles.
    pub particles: usize,
    /// Simulated time of the settling behind the plate (s).
    pub settle_time_s: f64,
    /// Simulated time from the plate starting to move to the heap at rest (s).
    pub flow_time_s: f64,
    /// Steps taken in all.
    pub steps: u64,
    /// Wall-clock time of the run (s).
    pub wall_s: f64,
    /// The measured angle.
    pub fit: AngleFit,
    /// Final particle centres, (x, z) (m), for the side view.
    #[serde(skip)]
    pub positions: Vec<DVec3>,
    /// Particle radii (m).
    #[serde(skip)]
    pub radii: Vec<f64>,
}

/// The angle of one material over every seed of a test.
#[derive(Clone, Debug, Serialize)]
pub struct SeedSpread {
    /// Mean angle over the seeds (degrees).
    pub mean_deg: f64,
    /// Sample standard deviation over the seeds (degrees; 0 for one seed).
    pub std_deg: f64,
    /// Smallest and largest seed angle (degrees).
    pub range_deg: [f64; 2],
    /// Each seed's run.
    pub runs: Vec<HeapRun>,
}

/// Deterministic uniform numbers in [−1, 1) from a seed (splitmix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// The lattice sites of the fill for `seed` (m): staggered rows in (x, z) (odd rows
/// offset by half a spacing, so every particle starts over a pocket of the row below),
/// spacing at least 2r(1 + gap) and stretched in x so each row spans the back wall to
/// the plate; as many layers across the slot as fit (in a slot narrower than two
/// layers, each site anywhere across it); each site moved by up to ±jitter × gap / 2
/// in x and z. The particles fall, nest into a disordered packing and lean on the plate.
pub fn fill_sites(test: &AngleTest, mat: &SnowMaterial, seed: u64) -> Vec<DVec3> {
    let r = mat.radius_m;
    let f = &test.fill;
    let s = 2.0 * r * (1.0 + f.gap);
    let margin = (s - 2.0 * r) / 2.0;
    let slack = f.jitter * margin;
    let depth = test.container.depth_m;
    let layers = ((depth - 2.0 * r) / s).floor() as usize + 1;
    let y_step = if layers > 1 {
        (depth - 2.0 * r) / (layers - 1) as f64
    } else {
        0.0
    };
    // Rows span [x0, x1]; keep a margin to the walls and the plate so the jitter never
    // overlaps them.
    let (x0, x1) = (r + margin, f.width_m - r - margin);
    let per_row = (((x1 - x0) / s).floor() as usize).max(1);
    let sx = (x1 - x0) / per_row as f64;
    let mut rng = Rng(seed.wrapping_mul(0x2545_f491_4f6c_dd1d) ^ 0x5851_f42d_4c95_7f2d);
    let mut out = Vec::new();
    let row_h = s * 3f64.sqrt() / 2.0;
    let mut k = 0;
    while r + margin + k as f64 * row_h <= f.height_m - r {
        let z = r + margin + k as f64 * row_h;
        for l in 0..layers {
            let y = if layers > 1 {
                r + l as f64 * y_step
            } else {
                depth / 2.0
            };
            let shift = if (k + l) % 2 == 1 { sx / 2.0 } else { 0.0 };
            let count = if shift > 0.0 { per_row } else { per_row + 1 };
            for j in 0..count {
                let x = x0 + shift + j as f64 * sx;
                let ys = if layers > 1 {
                    slack
                } else {
                    (depth - 2.0 * r) / 2.0 * 0.98
                };
                out.push(DVec3::new(
                    x + slack * rng.next(),
                    (y + ys * rng.next()).clamp(r * 1.0001, depth - r * 1.0001),
                    z + slack * rng.next(),
                ));
            }
        }
        k += 1;
    }
    out
}

fn dem(context: &str) -> impl Fn(carve_dem::DemError) -> CalibrateError + '_ {
    move |source| CalibrateError::Dem {
        context: context.to_string(),
        source,
    }
}

/// Builds the world of the test for `seed`: particles on the lattice, the container's
/// walls, the plate in place (body 0).
pub fn build_world(
    test: &AngleTest,
    mat: &SnowMaterial,
    seed: u64,
) -> Result<World, CalibrateError> {
    test.validate(mat)?;
    let ctx = format!("angle test, seed {seed}");
    let err = dem(&ctx);
    let snow_p = mat.contact();
    let with = |mu: Option<f64>| -> ContactParams {
        match mu {
            Some(mu) => snow_p.with_friction(mu),
            None => snow_p,
        }
    };
    let mut table = MaterialTable::new();
    let snow = table.add("snow");
    let floor = table.add("floor");
    let wall = table.add("wall");
    let plate = table.add("plate");
    let b = &test.boundaries;
    table.set_pair(snow, snow, snow_p).map_err(&err)?;
    table
        .set_pair(snow, floor, with(b.floor_mu))
        .map_err(&err)?;
    table.set_pair(snow, wall, with(b.wall_mu)).map_err(&err)?;
    table
        .set_pair(snow, plate, with(b.plate_mu))
        .map_err(&err)?;
    let mut particles = Particles::new();
    for x in fill_sites(test, mat, seed) {
        particles
            .push(ParticleSpec::at_rest(x, mat.radius_m, mat.mass_kg, snow))
            .map_err(&err)?;
    }
    let c = &test.container;
    let walls = vec![
        PlaneWall::new(DVec3::ZERO, DVec3::Z, floor).map_err(&err)?,
        PlaneWall::new(DVec3::ZERO, DVec3::X, wall).map_err(&err)?,
        PlaneWall::new(DVec3::new(c.length_m, 0.0, 0.0), -DVec3::X, wall).map_err(&err)?,
        PlaneWall::new(DVec3::ZERO, DVec3::Y, wall).map_err(&err)?,
        PlaneWall::new(DVec3::new(0.0, c.depth_m, 0.0), -DVec3::Y, wall).map_err(&err)?,
    ];
    let (h, centre) = plate_box(test, mat);
    let (v, t) = box_mesh(h);
    let shape = Arc::new(MeshShape::new(v, t, "division plate").map_err(&err)?);
    let body = RigidBody::kinematic(shape, plate, centre, DQuat::IDENTITY);
    let config = WorldConfig::default()
        .with_dt(test.dt_s)
        .with_law(mat.law)
        .with_sleep(SleepConfig::default().with_enabled(test.sleep));
    World::new(config, table, particles, walls, vec![body]).map_err(&err)
}

/// Half extents and centre of the plate (m): it spans the slot with a particle radius
/// to spare on each side, and stands from the floor to the fill's height plus two
/// diameters.
fn plate_box(test: &AngleTest, mat: &SnowMaterial) -> (DVec3, DVec3) {
    let r = mat.radius_m;
    let t = test.plate.thickness_m;
    let depth = test.container.depth_m;
    let height = test.fill.height_m + 4.0 * r;
    (
        DVec3::new(t / 2.0, depth / 2.0 + r, height / 2.0),
        DVec3::new(test.fill.width_m + t / 2.0, depth / 2.0, height / 2.0),
    )
}

/// Runs `world` until the rest criterion holds; returns the phase's time (s).
fn run_to_rest(
    world: &mut World,
    rest: &RestCriterion,
    phase: &'static str,
    field: &'static str,
    seed: u64,
    mut each: impl FnMut(&mut World, f64),
) -> Result<f64, CalibrateError> {
    let dt = world.config().dt;
    let t0 = world.time();
    let mut quiet_since: Option<f64> = None;
    let ctx = format!("{phase}, seed {seed}");
    loop {
        let t = world.time() - t0;
        each(world, t);
        let s = world.step().map_err(dem(&ctx))?;
        let t = world.time() - t0;
        let quiet = s.max_speed < rest.rest_speed_m_s || {
            let v2 = rest.rest_speed_m_s * rest.rest_speed_m_s;
            let p = world.particles();
            let moving = p
                .velocity
                .iter()
                .filter(|v| v.length_squared() >= v2)
                .count();
            (moving as f64) <= rest.moving_fraction * p.len() as f64
        };
        if quiet {
            let since = *quiet_since.get_or_insert(t);
            if t >= rest.min_time_s && t - since >= rest.rest_time_s {
                return Ok(t);
            }
        } else {
            quiet_since = None;
        }
        if t >= rest.max_time_s - 0.5 * dt {
            return Err(CalibrateError::NotAtRest {
                phase,
                seed,
                max_time_s: rest.max_time_s,
                max_speed: s.max_speed,
                rest_speed: rest.rest_speed_m_s,
                rest_time_s: rest.rest_time_s,
                field,
            });
        }
    }
}

/// Runs the whole test for one seed and measures the heap.
pub fn run_test(
    test: &AngleTest,
    mat: &SnowMaterial,
    seed: u64,
) -> Result<HeapRun, CalibrateError> {
    let clock = std::time::Instant::now();
    let mut world = build_world(test, mat, seed)?;
    let settle_time_s = run_to_rest(
        &mut world,
        &test.settle,
        "settling behind the plate",
        "settle.max_time_s",
        seed,
        |_, _| {},
    )?;
    // The plate leaves at its speed until it has travelled its own height (lift) or the
    // slot's depth plus its margins (withdraw), then stops where it is: clear of the heap.
    let (h, _) = plate_box(test, mat);
    let (dir, travel) = match test.plate.removal {
        PlateRemoval::Lift => (DVec3::Z, 2.0 * h.z),
        PlateRemoval::Withdraw => (DVec3::Y, 2.0 * h.y + 2.0 * mat.radius_m),
    };
    let speed = test.plate.speed_m_s;
    let clear_after = travel / speed;
    let mut flow = test.flow.clone();
    flow.min_time_s = flow.min_time_s.max(clear_after);
    flow.max_time_s += clear_after;
    let flow_time_s = run_to_rest(
        &mut world,
        &flow,
        "the flow after the plate",
        "flow.max_time_s",
        seed,
        |w, t| {
            if let Ok(b) = w.body_mut(0) {
                b.velocity = if t < clear_after {
                    dir * speed
                } else {
                    DVec3::ZERO
                };
            }
        },
    )?;
    let p = world.particles();
    let fit = measure(&p.position, &p.radius, &test.measure)?;
    Ok(HeapRun {
        seed,
        particles: p.len(),
        settle_time_s,
        flow_time_s,
        steps: world.steps(),
        wall_s: clock.elapsed().as_secs_f64(),
        fit,
        positions: p.position.clone(),
        radii: p.radius.clone(),
    })
}

/// Runs the test for every seed of `test` (in parallel) and gathers the spread.
pub fn run_seeds(test: &AngleTest, mat: &SnowMaterial) -> Result<SeedSpread, CalibrateError> {
    run_seeds_with(test, mat, &Runs::new(None))
}

/// [`run_seeds`] with each seed's run simulated or taken from `runs`' cache
/// ([`crate::runcache`]).
pub fn run_seeds_with(
    test: &AngleTest,
    mat: &SnowMaterial,
    runs: &Runs,
) -> Result<SeedSpread, CalibrateError> {
    test.validate(mat)?;
    let runs: Vec<HeapRun> = test
        .seeds
        .par_iter()
        .map(|&s| runs.run_test(test, mat, s))
        .collect::<Result<_, _>>()?;
    let a: Vec<f64> = runs.iter().map(|r| r.fit.angle_deg).collect();
    let n = a.len() as f64;
    let mean = a.iter().sum::<f64>() / n;
    let std = if a.len() > 1 {
        (a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    Ok(SeedSpread {
        mean_deg: mean,
        std_deg: std,
        range_deg: [
            a.iter().copied().fold(f64::INFINITY, f64::min),
            a.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ],
        runs,
    })
}

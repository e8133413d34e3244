//! `cargo xtask bench`: solver throughput on fixed cases, one JSON object per line.

use std::time::Instant;

use carve_dem::World;
use serde::Serialize;

/// One line of output.
#[derive(Serialize)]
pub struct Record {
    pub case: String,
    pub particles: usize,
    pub steps: u64,
    pub threads: usize,
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
    pub dt_s: f64,
    pub list_builds: u64,
    pub contacts_last_step: usize,
    pub max_speed_m_s: f64,
}

/// The `paper-bed` case: Table 2's 22,821 spheres as a hexagonal monolayer on the 23°
/// slope (`carve_dem::scenes::paper_bed`), not yet settled. See docs/bench/README.md.
pub fn paper_bed(count: usize) -> Result<World, String> {
    carve_dem::scenes::paper_bed(count).map_err(|e| e.to_string())
}

/// A 3D pour: a block of spheres dropped into a box (`carve_dem::scenes::pour`).
pub fn pour(side: usize) -> Result<World, String> {
    carve_dem::scenes::pour(side).map_err(|e| e.to_string())
}

/// Times `steps` steps of a copy of `world` on `threads` threads.
pub fn time(case: &str, world: &World, steps: u64, threads: usize) -> Result<Record, String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        let mut w = world.clone();
        let builds0 = w.list_builds();
        let t0 = Instant::now();
        let last = w.run(steps).map_err(|e| e.to_string())?;
        let wall_s = t0.elapsed().as_secs_f64();
        let n = w.particles().len();
        Ok(Record {
            case: case.to_string(),
            particles: n,
            steps,
            threads,
            wall_s,
            particle_steps_per_s: n as f64 * steps as f64 / wall_s,
            dt_s: w.config().dt,
            list_builds: w.list_builds() - builds0,
            contacts_last_step: last.pair_contacts + last.wall_contacts + last.body_contacts,
            max_speed_m_s: last.max_speed,
        })
    })
}

/// One line of the `paper-run` case.
#[derive(Serialize)]
pub struct RunRecord {
    pub case: String,
    pub scenario: String,
    pub particles: usize,
    pub steps: u64,
    pub simulated_s: f64,
    pub threads: usize,
    pub sleeping: bool,
    pub wall_s: f64,
    pub mean_awake_fraction: f64,
    pub x_at_end_m: f64,
    pub y_at_end_m: f64,
}

/// The `paper-run` case: one full DEM board run of a paper scenario (bed from the cache
/// when present; building it is not timed). `duration` overrides the scenario's; with
/// `sleeping` false every particle is integrated.
pub fn paper_run(
    scenario: &std::path::Path,
    duration: Option<f64>,
    sleeping: bool,
    threads: usize,
) -> Result<RunRecord, String> {
    let text =
        std::fs::read_to_string(scenario).map_err(|e| format!("{}: {e}", scenario.display()))?;
    let mut sc = carve_scenario::parse(&text, scenario).map_err(|e| e.to_string())?;
    let particles = if let carve_scenario::SnowModel::Dem { bed, .. } = &mut sc.snow {
        bed.sleep.enabled = sleeping;
        bed.particles
    } else {
        return Err(format!("{} is not a DEM scenario", scenario.display()));
    };
    if let Some(d) = duration {
        sc.duration_s = d;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        let mut prepared = sc.prepare(scenario).map_err(|e| e.to_string())?;
        // The awake fraction is read from the DEM bed's progress note, "A of N particles awake".
        let mut fractions = Vec::new();
        let t0 = Instant::now();
        let result = carve_ride::run(
            &prepared.body,
            prepared.snow.as_mut(),
            &prepared.start,
            &prepared.config,
            &mut |p| {
                if let Some(f) = p.note.as_deref().and_then(crate::bed_study::awake_fraction) {
                    fractions.push(f);
                }
            },
        )
        .map_err(|e| e.to_string())?;
        let wall_s = t0.elapsed().as_secs_f64();
        let last = result
            .samples
            .last()
            .map(|s| s.state.origin)
            .unwrap_or_default();
        Ok(RunRecord {
            case: if sleeping {
                "paper-run"
            } else {
                "paper-run-awake"
            }
            .into(),
            scenario: scenario.display().to_string(),
            particles,
            steps: result.steps,
            simulated_s: result.t_end,
            threads,
            sleeping,
            wall_s,
            mean_awake_fraction: if fractions.is_empty() {
                1.0
            } else {
                fractions.iter().sum::<f64>() / fractions.len() as f64
            },
            x_at_end_m: last.x,
            y_at_end_m: last.y,
        })
    })
}

/// The `carving-bed` case: the settled bed of a DEM scenario (the shipped default
/// reading, `scenarios/paper/r600-dem.ron`), from the cache or built first (untimed),
/// every particle integrated (sleeping off) so the pair pass runs on all its touching
/// contacts. With `export`,
/// the settled bed is also written as a LAMMPS data file for the peers
/// (`docs/bench/peers/README.md`).
pub fn carving_bed(
    scenario: &std::path::Path,
    export: Option<&std::path::Path>,
) -> Result<World, String> {
    let sc = carve_scenario::load(scenario).map_err(|e| e.to_string())?;
    let carve_scenario::SnowModel::Dem { bed, .. } = &sc.snow else {
        return Err(format!("{} is not a DEM scenario", scenario.display()));
    };
    let geom = sc.slope.geometry();
    let g = geom.gravity();
    let (state, _) = carve_bed::settled_state(bed, &geom, g, std::path::Path::new("."), &mut |s| {
        eprintln!("{s}")
    })
    .map_err(|e| e.to_string())?;
    // Every particle integrated every step: the settled bed with sleeping off.
    let mut awake = (**bed).clone();
    awake.sleep.enabled = false;
    let (mut world, _) = carve_bed::laid_world(
        &awake,
        &geom,
        g,
        sc.time_step_s,
        carve_dem::ContactParams::paper_board(),
        vec![],
    )
    .map_err(|e| e.to_string())?;
    world.import_state(&state).map_err(|e| e.to_string())?;
    world.wake_all();
    if let Some(path) = export {
        carve_dem::lammps::write_data(path, world.particles(), 3, 0.05)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        eprintln!(
            "carving-bed: wrote {} ({} particles)",
            path.display(),
            world.particles().len()
        );
    }
    Ok(world)
}

//! `carve bench` and `cargo xtask bench`: solver throughput on fixed cases, one JSON
//! object per line on stdout (`docs/bench/README.md`).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use carve_dem::World;
use serde::Serialize;

use crate::{paths, JobError};

/// The fixed cases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Case {
    /// Table 2's 22,821 spheres settled on the 23 degree slope.
    PaperBed,
    /// A block of spheres poured into a box (dense 3D contacts).
    Pour,
    /// The settled bed of the scenario (default scenarios/paper/r600-dem.ron), every
    /// particle awake (built and cached on first use, untimed).
    CarvingBed,
    /// One full DEM board run of the scenario, sleeping on (the bed is built and cached
    /// on first use, untimed).
    PaperRun,
    /// The same with every particle integrated (long: use --duration).
    PaperRunAwake,
    /// paper-bed, pour, carving-bed and paper-run.
    All,
}

impl Case {
    /// The name on the command line and in the records.
    pub fn name(self) -> &'static str {
        match self {
            Case::PaperBed => "paper-bed",
            Case::Pour => "pour",
            Case::CarvingBed => "carving-bed",
            Case::PaperRun => "paper-run",
            Case::PaperRunAwake => "paper-run-awake",
            Case::All => "all",
        }
    }
}

/// Arguments of `carve bench` (and `cargo xtask bench`).
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct BenchArgs {
    /// Which case to time.
    #[arg(long, value_enum, default_value = "all")]
    pub case: Case,
    /// Timed steps (default 2000; a tenth with --quick).
    #[arg(long, value_name = "N")]
    pub steps: Option<u64>,
    /// Thread counts to time, comma separated; each gets its own pool. Results do not
    /// depend on it.
    #[arg(long, value_name = "N[,N...]", value_delimiter = ',', default_value = "1,2",
          value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: Vec<u16>,
    /// A tenth of the particles and steps (a smoke test).
    #[arg(long)]
    pub quick: bool,
    /// Simulated seconds of the paper-run cases (default the scenario's duration).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// carving-bed: also write the settled bed as a LAMMPS data file for
    /// docs/bench/peers.
    #[arg(long, value_name = "FILE")]
    pub export_lammps: Option<PathBuf>,
    /// The DEM scenario of carving-bed and paper-run (default scenarios/paper/r600-dem.ron
    /// under the data root).
    #[arg(long, value_name = "FILE.ron")]
    pub scenario: Option<PathBuf>,
    /// Vector instructions of the solver's hot passes: `detect` (the widest the processor
    /// has: AVX-512, else AVX2), `avx2` (AVX2 at most) or `baseline` (the target's
    /// baseline only). Results are the same bits; the records say which copy ran
    /// (`vector_copy`, and `avx2`: AVX2 or wider).
    #[arg(long, value_enum, default_value = "detect")]
    pub vector_units: Units,
}

/// The `--vector-units` choices (`carve_dem::VectorUnits`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Units {
    /// The widest the processor has: AVX-512 (F, DQ, VL), else AVX2.
    Detect,
    /// AVX2 at most, even where AVX-512 is present.
    Avx2,
    /// The target's baseline instructions only.
    Baseline,
}

impl Units {
    fn solver(self) -> carve_dem::VectorUnits {
        match self {
            Units::Detect => carve_dem::VectorUnits::Detect,
            Units::Avx2 => carve_dem::VectorUnits::Avx2,
            Units::Baseline => carve_dem::VectorUnits::Baseline,
        }
    }
}

/// One line of output of the solver cases.
#[derive(Debug, Serialize)]
pub struct Record {
    /// The case's name.
    pub case: String,
    /// Particles in the world.
    pub particles: usize,
    /// Timed steps.
    pub steps: u64,
    /// Worker threads.
    pub threads: usize,
    /// Wall time of the timed steps, s.
    pub wall_s: f64,
    /// Particles × steps per wall second.
    pub particle_steps_per_s: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// Neighbour list builds during the timed steps.
    pub list_builds: u64,
    /// Contacts (pairs, walls, bodies) of the last step.
    pub contacts_last_step: usize,
    /// Largest particle speed at the end, m/s.
    pub max_speed_m_s: f64,
    /// Whether a copy of the solver's passes compiled with AVX2 or wider ran
    /// (`--vector-units`).
    pub avx2: bool,
    /// Which copy ran: `baseline`, `avx2` or `avx512`.
    pub vector_copy: &'static str,
    /// The bits of the final motion ([`World::motion_checksum`], hexadecimal): equal
    /// between builds, thread counts and vector units that compute the same results.
    pub checksum: String,
}

/// The `paper-bed` case: Table 2's spheres as a hexagonal monolayer on the 23° slope
/// (`carve_dem::scenes::paper_bed`), not yet settled.
pub fn paper_bed(count: usize) -> Result<World, JobError> {
    Ok(carve_dem::scenes::paper_bed(count)?)
}

/// A 3D pour: a block of spheres dropped into a box (`carve_dem::scenes::pour`).
pub fn pour(side: usize) -> Result<World, JobError> {
    Ok(carve_dem::scenes::pour(side)?)
}

fn pool(threads: usize) -> Result<rayon::ThreadPool, JobError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|source| JobError::Threads { threads, source })
}

/// Times `steps` steps of a copy of `world` on `threads` threads.
pub fn time(case: &str, world: &World, steps: u64, threads: usize) -> Result<Record, JobError> {
    pool(threads)?.install(|| {
        let mut w = world.clone();
        let builds0 = w.list_builds();
        let t0 = Instant::now();
        let last = w.run(steps)?;
        let wall_s = t0.elapsed().as_secs_f64();
        let n = w.particles().len();
        let copy = w.vector_units().1;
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
            avx2: copy.wide(),
            vector_copy: copy.name(),
            checksum: format!("{:016x}", w.motion_checksum()),
        })
    })
}

/// One line of the `paper-run` cases.
#[derive(Debug, Serialize)]
pub struct RunRecord {
    /// `paper-run` or `paper-run-awake`.
    pub case: String,
    /// The scenario file.
    pub scenario: String,
    /// Particles of the bed.
    pub particles: usize,
    /// Steps of the run.
    pub steps: u64,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Worker threads.
    pub threads: usize,
    /// Whether particles at rest slept.
    pub sleeping: bool,
    /// Wall time of the run (bed load included, settling of an uncached bed not), s.
    pub wall_s: f64,
    /// Mean fraction of the particles awake over the progress notes.
    pub mean_awake_fraction: f64,
    /// Board origin's x at the end, m.
    pub x_at_end_m: f64,
    /// Board origin's y at the end, m.
    pub y_at_end_m: f64,
    /// Whether a copy of the solver's passes compiled with AVX2 or wider ran
    /// (`--vector-units`).
    pub avx2: bool,
    /// Which copy ran: `baseline`, `avx2` or `avx512`.
    pub vector_copy: &'static str,
}

/// The fraction awake in the DEM bed's progress note, "A of N particles awake".
pub fn awake_fraction(note: &str) -> Option<f64> {
    let mut w = note.split_whitespace();
    let n: f64 = w.next()?.parse().ok()?;
    if w.next()? != "of" {
        return None;
    }
    let m: f64 = w.next()?.parse().ok()?;
    (m > 0.0).then(|| n / m)
}

/// The `paper-run` case: one full DEM board run of a scenario (bed from the cache when
/// present; building it is not timed). `duration` overrides the scenario's; with
/// `sleeping` false every particle is integrated.
pub fn paper_run(
    scenario: &Path,
    duration: Option<f64>,
    sleeping: bool,
    threads: usize,
) -> Result<RunRecord, JobError> {
    let mut sc = carve_scenario::load(scenario)?;
    paths::anchor_cache(&mut sc);
    let particles = if let carve_scenario::SnowModel::Dem { bed, .. } = &mut sc.snow {
        bed.sleep.enabled = sleeping;
        bed.particles
    } else {
        return Err(JobError::WrongScenario {
            path: scenario.to_path_buf(),
            reason: "not a DEM scenario".into(),
        });
    };
    if let Some(d) = duration {
        sc.duration_s = d;
    }
    pool(threads)?.install(|| {
        let mut prepared = sc.prepare(scenario)?;
        let mut fractions = Vec::new();
        let t0 = Instant::now();
        let result = carve_ride::run(
            &prepared.body,
            prepared.snow.as_mut(),
            &prepared.start,
            &prepared.config,
            &mut |p| {
                if let Some(f) = p.note.as_deref().and_then(awake_fraction) {
                    fractions.push(f);
                }
            },
        )
        .map_err(|source| JobError::Ride {
            path: scenario.to_path_buf(),
            source,
        })?;
        let wall_s = t0.elapsed().as_secs_f64();
        let last = result
            .samples
            .last()
            .map(|s| s.state.origin)
            .unwrap_or_default();
        // The run's worlds start from the process default (`--vector-units`).
        let copy = carve_dem::VectorUnits::process_default().copy();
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
            avx2: copy.wide(),
            vector_copy: copy.name(),
        })
    })
}

/// The `carving-bed` case: the settled bed of a DEM scenario, from the cache or built
/// first (untimed), every particle integrated (sleeping off) so the pair pass runs on all
/// its touching contacts. With `export`, the settled bed is also written as a LAMMPS
/// data file for the peers (`docs/bench/peers/README.md`).
pub fn carving_bed(scenario: &Path, export: Option<&Path>) -> Result<World, JobError> {
    let mut sc = carve_scenario::load(scenario)?;
    paths::anchor_cache(&mut sc);
    let carve_scenario::SnowModel::Dem { bed, .. } = &sc.snow else {
        return Err(JobError::WrongScenario {
            path: scenario.to_path_buf(),
            reason: "not a DEM scenario".into(),
        });
    };
    let geom = sc.slope.geometry();
    let g = geom.gravity();
    let (state, _) =
        carve_bed::settled_state(bed, &geom, g, Path::new("."), &mut |s| eprintln!("{s}"))?;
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
    )?;
    world.import_state(&state)?;
    world.wake_all();
    if let Some(path) = export {
        carve_dem::lammps::write_data(path, world.particles(), 3, 0.05).map_err(|e| {
            JobError::Write {
                path: path.to_path_buf(),
                message: e.to_string(),
            }
        })?;
        eprintln!(
            "carving-bed: wrote {} ({} particles)",
            path.display(),
            world.particles().len()
        );
    }
    Ok(world)
}

/// Runs the chosen cases, a JSON object per timed thread count on stdout.
pub fn run(args: &BenchArgs) -> Result<(), JobError> {
    // Every world the cases build, in the board runs too, starts with this.
    carve_dem::VectorUnits::set_process_default(args.vector_units.solver());
    let scale = if args.quick { 10 } else { 1 };
    let scenario = args
        .scenario
        .clone()
        .unwrap_or_else(|| paths::shipped("scenarios/paper/r600-dem.ron"));
    let cases: Vec<Case> = match args.case {
        Case::All => vec![Case::PaperBed, Case::Pour, Case::CarvingBed, Case::PaperRun],
        c => vec![c],
    };
    let emit = |line: String| {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{line}");
    };
    for c in cases {
        if matches!(c, Case::PaperRun | Case::PaperRunAwake) {
            for &t in &args.threads {
                let rec = paper_run(&scenario, args.duration, c == Case::PaperRun, t as usize)?;
                emit(serde_json::to_string(&rec)?);
            }
            continue;
        }
        let (world, settle, default_steps) = match c {
            Case::PaperBed => (paper_bed(22_821 / scale)?, 3_000u64, 2_000u64),
            Case::CarvingBed => (
                carving_bed(&scenario, args.export_lammps.as_deref())?,
                100,
                2_000,
            ),
            _ => (pour(if args.quick { 10 } else { 20 })?, 20_000, 2_000),
        };
        let mut world = world;
        eprintln!(
            "{}: settling {} particles for {settle} steps ...",
            c.name(),
            world.particles().len()
        );
        let s = world.run(settle / scale as u64)?;
        eprintln!(
            "{}: settled, largest speed {:.3e} m/s, {} contacts",
            c.name(),
            s.max_speed,
            s.pair_contacts + s.wall_contacts
        );
        for &t in &args.threads {
            let steps = args.steps.unwrap_or(default_steps / scale as u64);
            let rec = time(c.name(), &world, steps, t as usize)?;
            emit(serde_json::to_string(&rec)?);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: BenchArgs,
    }

    #[test]
    fn flags_parse_as_the_old_task_did() {
        let a = Cli::try_parse_from(["b"]).unwrap().args;
        assert_eq!(
            (a.case, a.threads.clone(), a.quick),
            (Case::All, vec![1, 2], false)
        );
        let a = Cli::try_parse_from([
            "b",
            "--case",
            "paper-run-awake",
            "--threads",
            "2",
            "--duration",
            "0.1",
        ])
        .unwrap()
        .args;
        assert_eq!(
            (a.case, a.threads.clone(), a.duration),
            (Case::PaperRunAwake, vec![2], Some(0.1))
        );
        assert!(Cli::try_parse_from(["b", "--threads", "1,0"]).is_err());
        assert!(Cli::try_parse_from(["b", "--case", "nope"]).is_err());
    }

    #[test]
    fn awake_fraction_reads_the_note() {
        assert_eq!(awake_fraction("3 of 4 particles awake"), Some(0.75));
        assert_eq!(awake_fraction("3 in 4"), None);
        assert_eq!(awake_fraction("3 of 0"), None);
    }

    #[test]
    fn a_quick_pour_times_the_same_steps_on_one_and_two_threads() {
        let mut w = pour(4).unwrap();
        // Until the block has landed: the timed steps then have contacts to sum.
        w.run(20_000).unwrap();
        let one = time("pour", &w, 200, 1).unwrap();
        let two = time("pour", &w, 200, 2).unwrap();
        assert!(one.contacts_last_step > 0, "the timed steps have contacts");
        assert_eq!((one.steps, one.threads, two.threads), (200, 1, 2));
        assert_eq!(one.particles, w.particles().len());
        assert_eq!(
            one.max_speed_m_s.to_bits(),
            two.max_speed_m_s.to_bits(),
            "results do not depend on the thread count"
        );
        assert_eq!(one.contacts_last_step, two.contacts_last_step);
    }
}

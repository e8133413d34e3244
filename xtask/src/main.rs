//! Project tasks: `cargo xtask bench`, `bed-study`, `calibrate`, `validate` and `diagnose`.

mod bed_study;
mod bench;
mod calibrate;
mod diagnose;
mod validate;

use std::process::ExitCode;

const USAGE: &str =
    "usage: cargo xtask bench [--case paper-bed|pour|carving-bed|paper-run|paper-run-awake|all] [--steps N] [--threads 1,2] [--quick] [--duration S] [--export-lammps FILE]

  bench   solver throughput, one JSON object per line on stdout:
          paper-bed  Table 2's 22,821 spheres settled on the 23 degree slope (DESIGN sections 3-4)
          pour       a block of spheres poured into a box (dense 3D contacts)
          carving-bed  the settled bed of scenarios/paper/r600-dem.ron (the default, carving
                     reading: touching pairs, a fixed rough base), every particle awake
                     (built and cached on first use, untimed); --export-lammps FILE also
                     writes it as a LAMMPS data file for docs/bench/peers
          paper-run  one full DEM board run, scenarios/paper/r600-dem.ron, sleeping on (the bed is
                     built and cached on first use, untimed); paper-run-awake: the same with every
                     particle integrated (long: use --duration to time part of it)
          --quick    a tenth of the particles and steps (a smoke test)";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("bench") => match run_bench(&args[1..]) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("xtask bench: {e}");
                ExitCode::FAILURE
            }
        },
        Some("bed-study") => match bed_study::run(&args[1..]) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("xtask bed-study: {e}");
                ExitCode::FAILURE
            }
        },
        Some("calibrate") => match calibrate::run(&args[1..]) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("xtask calibrate: {e}");
                ExitCode::FAILURE
            }
        },
        Some("diagnose") => match diagnose::run(&args[1..]) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("xtask diagnose: {e}");
                ExitCode::FAILURE
            }
        },
        Some("validate") => match validate::run(&args[1..]) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("xtask validate: {e}");
                ExitCode::FAILURE
            }
        },
        Some("-h") | Some("--help") | None => {
            println!(
                "{USAGE}\n\n{}\n\n{}\n\n{}\n\n{}",
                bed_study::USAGE,
                calibrate::USAGE,
                validate::USAGE,
                diagnose::USAGE
            );
            ExitCode::SUCCESS
        }
        Some(other) => {
            eprintln!("xtask: unknown task '{other}'\n{USAGE}");
            ExitCode::FAILURE
        }
    }
}

fn run_bench(args: &[String]) -> Result<(), String> {
    let mut case = "all".to_string();
    let mut steps: Option<u64> = None;
    let mut threads = vec![1usize, 2];
    let mut quick = false;
    let mut duration: Option<f64> = None;
    let mut export: Option<std::path::PathBuf> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().cloned().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--case" => case = value("--case")?,
            "--steps" => {
                let v = value("--steps")?;
                steps = Some(
                    v.parse()
                        .map_err(|_| format!("--steps: '{v}' is not a whole number"))?,
                );
            }
            "--threads" => {
                let v = value("--threads")?;
                threads = v
                    .split(',')
                    .map(|t| t.trim().parse::<usize>().ok().filter(|&n| n > 0))
                    .collect::<Option<Vec<_>>>()
                    .ok_or(format!(
                        "--threads: '{v}' is not a list of positive whole numbers like 1,2"
                    ))?;
            }
            "--quick" => quick = true,
            "--export-lammps" => export = Some(value("--export-lammps")?.into()),
            "--duration" => {
                let v = value("--duration")?;
                duration = Some(v.parse().ok().filter(|d: &f64| *d > 0.0).ok_or(format!(
                    "--duration: '{v}' is not a positive number of seconds"
                ))?);
            }
            other => return Err(format!("unknown option '{other}'\n{USAGE}")),
        }
    }
    let scale = if quick { 10 } else { 1 };
    let cases: Vec<&str> = match case.as_str() {
        "all" => vec!["paper-bed", "pour", "carving-bed", "paper-run"],
        "paper-bed" | "pour" | "carving-bed" | "paper-run" | "paper-run-awake" => {
            vec![case.as_str()]
        }
        other => {
            return Err(format!(
                "unknown case '{other}' (valid: paper-bed, pour, carving-bed, paper-run, paper-run-awake, all)"
            ))
        }
    };
    for c in cases {
        if c.starts_with("paper-run") {
            let scenario = std::path::Path::new("scenarios/paper/r600-dem.ron");
            for &t in &threads {
                let rec = bench::paper_run(scenario, duration, c == "paper-run", t)?;
                println!(
                    "{}",
                    serde_json::to_string(&rec).map_err(|e| e.to_string())?
                );
            }
            continue;
        }
        let (mut world, settle, default_steps) = match c {
            "paper-bed" => (bench::paper_bed(22_821 / scale)?, 3_000, 2_000),
            "carving-bed" => {
                let scenario = std::path::Path::new("scenarios/paper/r600-dem.ron");
                (bench::carving_bed(scenario, export.as_deref())?, 100, 2_000)
            }
            _ => (bench::pour(if quick { 10 } else { 20 })?, 20_000, 2_000),
        };
        eprintln!(
            "{c}: settling {} particles for {settle} steps ...",
            world.particles().len()
        );
        let s = world
            .run(settle / scale as u64)
            .map_err(|e| e.to_string())?;
        eprintln!(
            "{c}: settled, largest speed {:.3e} m/s, {} contacts",
            s.max_speed,
            s.pair_contacts + s.wall_contacts
        );
        for &t in &threads {
            let rec = bench::time(c, &world, steps.unwrap_or(default_steps / scale as u64), t)?;
            println!(
                "{}",
                serde_json::to_string(&rec).map_err(|e| e.to_string())?
            );
        }
    }
    Ok(())
}

//! `cargo xtask validate`: the three-board comparison against recorded runs
//! (`docs/recordings.md`); the work is `carve_harness::validate`.

use std::path::PathBuf;
use std::time::Instant;

use carve_harness::validate::{validate, write_outputs, Check, ModelRun, Options};

/// Usage of `cargo xtask validate`.
pub const USAGE: &str = "usage: cargo xtask validate [--recordings DIR] [--quick] [--out DIR]

  validate  the three paper boards on both snow models against recorded runs: writes
            report.md, summary.json, trajectories.png/.svg (Figure 9 style) and
            postures.png/.svg (Figure 10 style) into --out (default out/validate)
          --recordings DIR  one recording set per board in DIR/r600, DIR/r1000, DIR/rst
                            (default scenarios/recordings/synthetic-paper: SYNTHETIC)
          --scenarios DIR   model scenarios <board>-spring.ron, <board>-dem.ron
                            (default scenarios/paper)
          --quick           reduced DEM beds (<board>-dem-quick.ron) so CI can afford it
          --ensemble N      seeded runs per model for the like-with-like check
                            (default 8; 0 = off)
          --ensemble-seed S seed of the ensemble's draws and noise
          --ensemble-dem    run the check on the DEM model too (about a minute a run)";

/// Parses the arguments and runs the comparison.
pub fn run(args: &[String]) -> Result<(), String> {
    let mut opts = Options::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| {
            it.next()
                .map(PathBuf::from)
                .ok_or(format!("{name} needs a value"))
        };
        match a.as_str() {
            "--recordings" => opts.recordings = value("--recordings")?,
            "--scenarios" => opts.scenarios = value("--scenarios")?,
            "--out" => opts.out = value("--out")?,
            "--quick" => opts.quick = true,
            "--ensemble" | "--ensemble-seed" => {
                let v = it.next().ok_or(format!("{a} needs a value"))?;
                let n: u64 = v
                    .parse()
                    .map_err(|_| format!("{a}: `{v}` is not a non-negative integer"))?;
                if a == "--ensemble" {
                    opts.ensemble.runs = n as usize;
                } else {
                    opts.ensemble.seed = n;
                }
            }
            "--ensemble-dem" => opts.ensemble_dem = true,
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(());
            }
            other => return Err(format!("unknown option '{other}'\n{USAGE}")),
        }
    }
    let started = Instant::now();
    let v = validate(&opts).map_err(|e| e.to_string())?;
    let files = write_outputs(&v, &opts.out).map_err(|e| e.to_string())?;
    for b in &v.boards {
        for (m, r) in &b.models {
            match r {
                ModelRun::Ran {
                    score,
                    wall_s,
                    check,
                    ..
                } => eprintln!(
                    "{} {}: inside band {:.2} (X and Y), {:.2} (path); RMSE x {:.1} mm, y {:.1} mm; run {:.2} s; check: {}",
                    b.board,
                    m.label(),
                    score.fraction_xy,
                    score.fraction_path,
                    score.rmse_x_m * 1e3,
                    score.rmse_y_m * 1e3,
                    wall_s,
                    match check {
                        Check::Checked(c) if c.passes => "passes".to_string(),
                        Check::Checked(c) => format!("FAILS ({})", c.failures.join("; ")),
                        Check::Skipped { reason } => format!("not made ({reason})"),
                    }
                ),
                ModelRun::NotRun { reason, .. } => {
                    eprintln!("{} {}: not run: {reason}", b.board, m.label())
                }
            }
        }
    }
    eprintln!(
        "validate: {:.1} s; wrote {}",
        started.elapsed().as_secs_f64(),
        files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

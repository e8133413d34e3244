//! `carve calibrate` and `cargo xtask calibrate`: fit the DEM snow to an angle-of-repose
//! test (`docs/calibration.md`); the work is [`carve_calibrate::calibrate`].

use std::path::PathBuf;
use std::time::Instant;

use carve_calibrate::{calibrate_with, write_outputs, Calibration, Runs};
use carve_dem::TangentialModel;

use crate::{paths, JobError, Threads};

/// The tangential cap reading `--law` selects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Law {
    /// The cap on the spring alone (LIGGGHTS, carve-dem's default).
    SpringCap,
    /// The cap on spring and dashpot together (LAMMPS).
    TotalCap,
}

impl Law {
    /// The solver's tangential model.
    pub fn model(self) -> TangentialModel {
        match self {
            Law::SpringCap => TangentialModel::HistorySpringCap,
            Law::TotalCap => TangentialModel::HistoryTotalCap,
        }
    }
}

/// Arguments of `carve calibrate` (and `cargo xtask calibrate`).
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct CalibrateArgs {
    /// The angle of repose to reach, degrees.
    #[arg(long, value_name = "DEG")]
    pub target_angle: f64,
    /// Calibration file (default scenarios/calibration/default.ron under the data root;
    /// with --quick scenarios/calibration/quick.ron).
    #[arg(long, value_name = "FILE.ron")]
    pub config: Option<PathBuf>,
    /// A small container CI can afford (scenarios/calibration/quick.ron, about 20 s).
    #[arg(long)]
    pub quick: bool,
    /// Report folder (default out/calibration; with --quick out/calibration-quick).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Material file written (default scenarios/calibrated/snow.ron under the data
    /// root; with --quick snow.ron in the report folder).
    #[arg(long, value_name = "FILE.ron")]
    pub material: Option<PathBuf>,
    /// The tangential cap reading, overriding the file's start.law.
    #[arg(long, value_enum)]
    pub law: Option<Law>,
    /// Folder of the run cache: every seed's pile already simulated is taken from it
    /// on a re-run and new ones stored there (default .carve/runs under the data root;
    /// keyed by the test, the material, the seed and the build, docs/outputs.md).
    #[arg(long, value_name = "DIR")]
    pub run_cache: Option<PathBuf>,
    /// Simulate every pile, reading and writing no run cache.
    #[arg(long)]
    pub no_run_cache: bool,
    /// Worker threads.
    #[command(flatten)]
    pub threads: Threads,
}

impl CalibrateArgs {
    /// The calibration file, report folder and material file these arguments name
    /// (defaults resolved as their help says).
    pub fn resolved(&self) -> (PathBuf, PathBuf, PathBuf) {
        let config = self.config.clone().unwrap_or_else(|| {
            paths::shipped(if self.quick {
                "scenarios/calibration/quick.ron"
            } else {
                "scenarios/calibration/default.ron"
            })
        });
        let out = self.out.clone().unwrap_or_else(|| {
            if self.quick {
                "out/calibration-quick".into()
            } else {
                "out/calibration".into()
            }
        });
        let material = self.material.clone().unwrap_or_else(|| {
            if self.quick {
                out.join("snow.ron")
            } else {
                paths::shipped("scenarios/calibrated/snow.ron")
            }
        });
        (config, out, material)
    }

    /// The run cache's folder (`None` with `--no-run-cache`).
    pub fn run_cache_dir(&self) -> Option<PathBuf> {
        (!self.no_run_cache).then(|| {
            self.run_cache
                .clone()
                .unwrap_or_else(|| paths::shipped(carve_harness::runcache::DEFAULT_DIR))
        })
    }
}

/// Runs the calibration and writes the report and the material file; a line per
/// evaluation on stderr. Fails (after writing the best found) when the search spent its
/// evaluations before reaching the target.
pub fn run(args: &CalibrateArgs) -> Result<(), JobError> {
    let target = args.target_angle;
    let (config, out, material) = args.resolved();
    let mut cal = Calibration::load(&config)?;
    if let Some(law) = args.law {
        cal.start.law.tangential = law.model();
    }
    let names: Vec<&str> = cal.free.iter().map(|f| f.param.name()).collect();
    eprintln!(
        "calibrate: {} -> target {target:.2} deg, free {}, seeds {:?}",
        config.display(),
        cal.free
            .iter()
            .map(|f| format!("{} in [{}, {}]", f.param.name(), f.lo, f.hi))
            .collect::<Vec<_>>()
            .join(", "),
        cal.test.seeds
    );
    let cache = args.run_cache_dir();
    let runs = Runs::new(cache.as_deref());
    let clock = Instant::now();
    let res = args.threads.install(|| {
        calibrate_with(&cal, target, &runs, |e, best| {
            let vals = |v: &[f64]| {
                names
                    .iter()
                    .zip(v)
                    .map(|(n, x)| format!("{n}={x:.4}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            eprintln!(
                "[{:>2}] {:>6.0} s  {}  angle {:6.2} ± {:4.2} deg  | best [{}] {} angle {:.2} deg (target {target:.2})",
                e.index,
                clock.elapsed().as_secs_f64(),
                vals(&e.values),
                e.mean_deg,
                e.std_deg,
                best.index,
                vals(&best.values),
                best.mean_deg
            );
        })
        .map_err(JobError::from)
    })?;
    let wall = clock.elapsed().as_secs_f64();
    eprintln!(
        "calibrate: {} runs simulated, {} from the run cache{}",
        runs.simulated(),
        runs.from_cache(),
        cache
            .as_ref()
            .map_or(" (off)".to_string(), |d| format!(" {}", d.display()))
    );
    let written = write_outputs(
        &cal,
        &config.display().to_string(),
        &res,
        &material,
        &out,
        wall,
    )?;
    let best = &res.evaluations[res.best];
    eprintln!(
        "calibrate: {} after {} evaluations in {wall:.0} s ({}): angle {:.2} ± {:.2} deg; wrote {} and {}",
        if res.converged { "converged" } else { "NOT converged" },
        res.evaluations.len(),
        res.stop_reason,
        best.mean_deg,
        best.std_deg,
        written.material.display(),
        out.display()
    );
    if res.converged {
        Ok(())
    } else {
        Err(JobError::NotReached(
            "max_evaluations spent before the target was reached (outputs hold the best found)"
                .into(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: CalibrateArgs,
    }

    #[test]
    fn quick_defaults_and_law() {
        let a = Cli::try_parse_from(["c", "--target-angle", "25", "--quick", "--law", "total-cap"])
            .unwrap()
            .args;
        let (config, out, material) = a.resolved();
        assert_eq!(config, paths::shipped("scenarios/calibration/quick.ron"));
        assert!(config.is_file(), "{} is shipped", config.display());
        assert_eq!(out, PathBuf::from("out/calibration-quick"));
        assert_eq!(material, out.join("snow.ron"));
        assert_eq!(
            a.law.map(Law::model),
            Some(TangentialModel::HistoryTotalCap)
        );
        let full = Cli::try_parse_from(["c", "--target-angle", "25"])
            .unwrap()
            .args;
        assert_eq!(
            full.resolved().2,
            paths::shipped("scenarios/calibrated/snow.ron")
        );
        assert!(
            Cli::try_parse_from(["c"]).is_err(),
            "--target-angle is required"
        );
        assert!(Cli::try_parse_from(["c", "--target-angle", "25", "--law", "x"]).is_err());
        assert_eq!(full.run_cache_dir(), Some(paths::shipped(".carve/runs")));
        let off = Cli::try_parse_from(["c", "--target-angle", "25", "--no-run-cache"])
            .unwrap()
            .args;
        assert_eq!(off.run_cache_dir(), None);
    }
}

//! `carve validate` and `cargo xtask validate`: the three paper boards on both snow
//! models against recorded runs (`docs/recordings.md`); the work is
//! [`carve_harness::validate`].

use std::path::PathBuf;
use std::time::Instant;

use carve_harness::validate::{validate, write_outputs, Check, ModelRun, Options};

use crate::{paths, JobError, Threads};

/// Arguments of `carve validate` (and `cargo xtask validate`).
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct ValidateArgs {
    /// One recording set per board in DIR/r600, DIR/r1000, DIR/rst (default the shipped
    /// SYNTHETIC set, scenarios/recordings/synthetic-paper under the data root).
    #[arg(long, value_name = "DIR")]
    pub recordings: Option<PathBuf>,
    /// Model scenarios `<board>-spring.ron`, `<board>-dem.ron` (default scenarios/paper under
    /// the data root).
    #[arg(long, value_name = "DIR")]
    pub scenarios: Option<PathBuf>,
    /// Output folder for report.md, summary.json, trajectories.png/.svg (Figure 9
    /// style) and postures.png/.svg (Figure 10 style).
    #[arg(long, value_name = "DIR", default_value = "out/validate")]
    pub out: PathBuf,
    /// Reduced DEM beds (`<board>-dem-quick.ron`) so CI can afford it (about 4 minutes for
    /// the three boards on 2 cores).
    #[arg(long)]
    pub quick: bool,
    /// The boards compared, comma separated (a subset of r600, r1000, rst).
    #[arg(
        long,
        value_name = "KEYS",
        value_delimiter = ',',
        default_value = "r600,r1000,rst"
    )]
    pub boards: Vec<String>,
    /// Seeded runs per model for the like-with-like check (0 = off).
    #[arg(long, value_name = "N", default_value_t = carve_harness::ensemble::EnsembleOptions::default().runs)]
    pub ensemble: usize,
    /// Seed of the ensemble's draws and noise.
    #[arg(long, value_name = "S", default_value_t = carve_harness::ensemble::EnsembleOptions::default().seed)]
    pub ensemble_seed: u64,
    /// Run the check on the DEM model too (about a minute a run).
    #[arg(long)]
    pub ensemble_dem: bool,
    /// Folder of the run cache: finished forward runs are taken from it on a re-run and
    /// new ones stored there (default .carve/runs under the data root; keyed by the
    /// resolved scenario, the trial's draw and the build, docs/outputs.md).
    #[arg(long, value_name = "DIR")]
    pub run_cache: Option<PathBuf>,
    /// Simulate every forward run, reading and writing no run cache.
    #[arg(long)]
    pub no_run_cache: bool,
    /// Worker threads.
    #[command(flatten)]
    pub threads: Threads,
}

impl ValidateArgs {
    /// The harness's options these arguments ask for (defaults resolved from the shipped
    /// data root, [`paths`]).
    pub fn options(&self) -> Options {
        let mut opts = Options {
            recordings: self
                .recordings
                .clone()
                .unwrap_or_else(|| paths::shipped("scenarios/recordings/synthetic-paper")),
            scenarios: self
                .scenarios
                .clone()
                .unwrap_or_else(|| paths::shipped("scenarios/paper")),
            out: self.out.clone(),
            quick: self.quick,
            boards: self.boards.clone(),
            ensemble_dem: self.ensemble_dem,
            ..Options::default()
        };
        opts.ensemble.runs = self.ensemble;
        opts.ensemble.seed = self.ensemble_seed;
        opts.run_cache = (!self.no_run_cache).then(|| {
            self.run_cache
                .clone()
                .unwrap_or_else(|| paths::shipped(carve_harness::runcache::DEFAULT_DIR))
        });
        opts
    }
}

/// Runs the comparison and writes its outputs; a line per board and model on stderr.
pub fn run(args: &ValidateArgs) -> Result<(), JobError> {
    let opts = args.options();
    let started = Instant::now();
    let v = args
        .threads
        .install(|| validate(&opts).map_err(JobError::from))?;
    let files = write_outputs(&v, &opts.out)?;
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
        "validate: {:.1} s, {} runs simulated, {} from the run cache{}; wrote {}",
        started.elapsed().as_secs_f64(),
        v.simulated,
        v.from_cache,
        opts.run_cache
            .as_ref()
            .map_or(" (off)".to_string(), |d| format!(" {}", d.display())),
        files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;
    use std::path::Path;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: ValidateArgs,
    }

    #[test]
    fn defaults_are_the_harness_defaults_from_the_data_root() {
        let a = Cli::try_parse_from(["validate"]).unwrap().args;
        let o = a.options();
        let d = Options::default();
        assert_eq!(o.recordings, paths::shipped(&d.recordings));
        assert_eq!(o.scenarios, paths::shipped(&d.scenarios));
        assert_eq!(o.out, d.out);
        assert_eq!(o.boards, d.boards);
        assert_eq!(o.ensemble, d.ensemble);
        assert!(!o.quick && !o.ensemble_dem);
        assert_eq!(
            o.run_cache,
            Some(paths::shipped(".carve/runs")),
            "the run cache is on, under the data root"
        );
        assert!(o.recordings.is_absolute() || paths::root() == Path::new("."));
    }

    #[test]
    fn flags_reach_the_options() {
        let a = Cli::try_parse_from([
            "validate",
            "--quick",
            "--boards",
            "r600,rst",
            "--ensemble",
            "0",
            "--ensemble-seed",
            "7",
            "--threads",
            "2",
            "--out",
            "x",
        ])
        .unwrap()
        .args;
        let o = a.options();
        assert!(o.quick);
        assert_eq!(o.boards, ["r600", "rst"]);
        assert_eq!((o.ensemble.runs, o.ensemble.seed), (0, 7));
        assert_eq!(o.out, PathBuf::from("x"));
        assert_eq!(a.threads.threads, Some(2));
        assert!(Cli::try_parse_from(["validate", "--threads", "0"]).is_err());
        let off = Cli::try_parse_from(["validate", "--no-run-cache"])
            .unwrap()
            .args;
        assert_eq!(off.options().run_cache, None);
        let dir = Cli::try_parse_from(["validate", "--run-cache", "c"])
            .unwrap()
            .args;
        assert_eq!(dir.options().run_cache, Some(PathBuf::from("c")));
    }
}

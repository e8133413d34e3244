//! `cargo xtask calibrate`: fit the DEM snow to an angle-of-repose test
//! (docs/calibration.md).

use std::path::PathBuf;
use std::time::Instant;

use carve_calibrate::{calibrate, write_outputs, Calibration};
use carve_dem::TangentialModel;

/// Usage of the task.
pub const USAGE: &str =
    "usage: cargo xtask calibrate --target-angle DEG [--config FILE.ron] [--quick]
                        [--out DIR] [--material FILE.ron] [--law spring-cap|total-cap]

  calibrate  search the free DEM contact parameters (default mu_t, then eta_n, eta_s) so
             that the simulated angle-of-repose test gives DEG degrees
             --config    calibration file (default scenarios/calibration/default.ron)
             --quick     scenarios/calibration/quick.ron: a small container CI can afford
             --out       report folder (default out/calibration, out/calibration-quick)
             --material  material file written (default scenarios/calibrated/snow.ron,
                         with --quick out/calibration-quick/snow.ron)
             --law       the tangential cap reading, overriding the file's start.law:
                         spring-cap (LIGGGHTS, carve-dem's default) or total-cap (LAMMPS)";

/// Runs the task with its arguments (after `calibrate`).
pub fn run(args: &[String]) -> Result<(), String> {
    let mut target: Option<f64> = None;
    let mut config: Option<PathBuf> = None;
    let mut quick = false;
    let mut out: Option<PathBuf> = None;
    let mut material: Option<PathBuf> = None;
    let mut law: Option<TangentialModel> = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().cloned().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--target-angle" => {
                let v = value("--target-angle")?;
                target =
                    Some(v.parse().map_err(|_| {
                        format!("--target-angle: '{v}' is not a number of degrees")
                    })?);
            }
            "--config" => config = Some(value("--config")?.into()),
            "--quick" => quick = true,
            "--out" => out = Some(value("--out")?.into()),
            "--material" => material = Some(value("--material")?.into()),
            "--law" => {
                law = Some(match value("--law")?.as_str() {
                    "spring-cap" => TangentialModel::HistorySpringCap,
                    "total-cap" => TangentialModel::HistoryTotalCap,
                    other => {
                        return Err(format!(
                            "--law: '{other}' is not spring-cap (LIGGGHTS) or total-cap (LAMMPS)"
                        ))
                    }
                })
            }
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(());
            }
            other => return Err(format!("unknown option '{other}'\n{USAGE}")),
        }
    }
    let target = target.ok_or(format!("--target-angle DEG is required\n{USAGE}"))?;
    let config = config.unwrap_or_else(|| {
        if quick {
            "scenarios/calibration/quick.ron".into()
        } else {
            "scenarios/calibration/default.ron".into()
        }
    });
    let out = out.unwrap_or_else(|| {
        if quick {
            "out/calibration-quick".into()
        } else {
            "out/calibration".into()
        }
    });
    let material = material.unwrap_or_else(|| {
        if quick {
            out.join("snow.ron")
        } else {
            "scenarios/calibrated/snow.ron".into()
        }
    });
    let mut cal = Calibration::load(&config).map_err(|e| e.to_string())?;
    if let Some(law) = law {
        cal.start.law.tangential = law;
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
    let clock = Instant::now();
    let res = calibrate(&cal, target, |e, best| {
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
    .map_err(|e| e.to_string())?;
    let wall = clock.elapsed().as_secs_f64();
    let written = write_outputs(
        &cal,
        &config.display().to_string(),
        &res,
        &material,
        &out,
        wall,
    )
    .map_err(|e| e.to_string())?;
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
        Err(
            "max_evaluations spent before the target was reached (outputs hold the best found)"
                .into(),
        )
    }
}

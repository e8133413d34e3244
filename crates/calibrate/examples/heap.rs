//! Runs the angle-of-repose test for a few frictions and prints the angles.
//!
//! ```text
//! cargo run --release -p carve-calibrate --example heap -- [CONFIG.ron|-] [MU ...]
//! ```
//! `-` takes the default calibration's test. `LAW=total` switches the tangential cap to
//! `HistoryTotalCap` (LAMMPS); `ETA=F` scales both dashpots by F; `PROFILE=1` also prints seed 1's surface profile;
//! `PLOT=DIR` draws each seed's final heap to DIR/heap-mu{MU}-seed{SEED}.png.

use carve_calibrate::{run_seeds, Calibration};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cal = match args.first().filter(|a| a.as_str() != "-") {
        Some(p) => Calibration::load(std::path::Path::new(p))?,
        None => Calibration::default(),
    };
    let mus: Vec<f64> = args.iter().skip(1).filter_map(|a| a.parse().ok()).collect();
    let mus = if mus.is_empty() { vec![0.12] } else { mus };
    for mu in mus {
        let mat = cal.start;
        let mut mat = carve_calibrate::Param::MuT.set(&mat, &mat, mu);
        if let Some(f) = std::env::var("ETA")
            .ok()
            .and_then(|v| v.parse::<f64>().ok())
        {
            mat.eta_n *= f;
            mat.eta_s *= f;
        }
        if std::env::var("LAW").is_ok_and(|l| l == "total") {
            mat.law.tangential = carve_dem::TangentialModel::HistoryTotalCap;
        }
        let t = std::time::Instant::now();
        if std::env::var("PROFILE").is_ok() {
            let mut t = cal.test.clone();
            t.measure.lo_fraction = 0.0;
            t.measure.hi_fraction = 1.0;
            t.seeds = vec![1];
            match run_seeds(&t, &mat) {
                Ok(s) => {
                    for p in &s.runs[0].fit.profile {
                        println!("  {:.3} {:.3}", p[0], p[1]);
                    }
                }
                Err(e) => println!("{e}"),
            }
        }
        let s = match run_seeds(&cal.test, &mat) {
            Ok(s) => s,
            Err(e) => {
                println!("mu {mu:.3}: {e}");
                continue;
            }
        };
        if let Ok(dir) = std::env::var("PLOT") {
            for run in &s.runs {
                let path =
                    std::path::Path::new(&dir).join(format!("heap-mu{mu}-seed{}.png", run.seed));
                carve_calibrate::draw_heap(run, &path)?;
            }
        }
        println!(
            "mu {mu:.3}: angle {:.2} ± {:.2} deg (range {:.2}..{:.2}), {} particles, fits ±{:.2} deg, flow {:.2} s, {:.1} s wall",
            s.mean_deg,
            s.std_deg,
            s.range_deg[0],
            s.range_deg[1],
            s.runs[0].particles,
            s.runs[0].fit.uncertainty_deg,
            s.runs[0].flow_time_s,
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

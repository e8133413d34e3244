//! `cargo xtask diagnose`: `carve diagnose` on the shipped cases (`docs/diagnosis.md`):
//! the paper's R600 linear spring scenario against the shipped synthetic recordings
//! (made from that model: the verdict should be none) and against the set with concealed
//! drag (the verdict should name drag and recover C_d A = 0.008 m²).

use std::path::{Path, PathBuf};
use std::time::Instant;

use carve_diagnose::{report::write_outputs, Options};

/// Usage of `cargo xtask diagnose`.
pub const USAGE: &str =
    "usage: cargo xtask diagnose [--case synthetic-paper|concealed-drag|all] [--out DIR] [--no-run-cache]

  diagnose  carve diagnose on the shipped cases: scenarios/paper/r600-spring.ron against
            scenarios/recordings/synthetic-paper/r600 (no effect concealed) and against
            scenarios/recordings/concealed-drag/r600 (drag concealed, C_d A 0.008 m^2);
            writes report.json, report.md, before_after.png/.svg (and refitted.ron) per
            case into --out (default out/diagnose); about 2 minutes a case. Finished
            forward runs are kept in the run cache .carve/runs (at the repository root)
            and reused on a re-run; --no-run-cache simulates every run";

const CASES: [(&str, &str, &str); 2] = [
    (
        "synthetic-paper",
        "scenarios/paper/r600-spring.ron",
        "scenarios/recordings/synthetic-paper/r600",
    ),
    (
        "concealed-drag",
        "scenarios/paper/r600-spring.ron",
        "scenarios/recordings/concealed-drag/r600",
    ),
];

/// Parses the arguments and runs the cases.
pub fn run(args: &[String]) -> Result<(), String> {
    let mut case = "all".to_string();
    let mut out = PathBuf::from("out/diagnose");
    let mut cache = true;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().cloned().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--case" => case = value("--case")?,
            "--out" => out = PathBuf::from(value("--out")?),
            "--no-run-cache" => cache = false,
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(());
            }
            other => return Err(format!("unknown option '{other}'\n{USAGE}")),
        }
    }
    let chosen: Vec<_> = CASES
        .iter()
        .filter(|(name, _, _)| case == "all" || case == *name)
        .collect();
    if chosen.is_empty() {
        return Err(format!("unknown case '{case}'\n{USAGE}"));
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let root = std::fs::canonicalize(&root).unwrap_or(root);
    for (name, scenario, recordings) in chosen {
        let started = Instant::now();
        let mut opts = Options::new(&root.join(scenario), &root.join(recordings));
        opts.run_cache = cache.then(|| root.join(carve_diagnose::runcache::DEFAULT_DIR));
        let d = carve_diagnose::diagnose(&opts, &mut |l| eprintln!("{l}"))
            .map_err(|e| format!("{name}: {e}"))?;
        let dir = out.join(name);
        let files = write_outputs(&d, &dir).map_err(|e| format!("{name}: {e}"))?;
        eprintln!(
            "{name}: {:?} in {:.1} s ({} simulations, {} from the run cache); wrote {}",
            d.verdict,
            started.elapsed().as_secs_f64(),
            d.simulations,
            d.simulations - d.simulated,
            files
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!("{name}: {}", d.verdict_text);
    }
    Ok(())
}

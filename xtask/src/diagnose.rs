//! `cargo xtask diagnose`: `carve diagnose` on the shipped cases (`docs/diagnosis.md`):
//! the paper's R600 linear spring scenario against the shipped synthetic recordings
//! (made from that model: the verdict should be none) and against the set with concealed
//! drag (the verdict should name drag and recover C_d A = 0.008 m²); and the three
//! boards' linear spring scenarios at once against the sets made on the carving DEM bed
//! (`dem-made`: the paper's own comparison of its two snow models).

use std::path::{Path, PathBuf};
use std::time::Instant;

use carve_diagnose::boards::write_boards_outputs;
use carve_diagnose::{report::write_outputs, BoardCase, Options};

/// Usage of `cargo xtask diagnose`.
pub const USAGE: &str =
    "usage: cargo xtask diagnose [--case synthetic-paper|concealed-drag|dem-made|all] [--out DIR]
                             [--no-run-cache] [--check]

  diagnose  carve diagnose on the shipped cases: scenarios/paper/r600-spring.ron against
            scenarios/recordings/synthetic-paper/r600 (no effect concealed) and against
            scenarios/recordings/concealed-drag/r600 (drag concealed, C_d A 0.008 m^2),
            about 2 minutes a case; dem-made: the three boards' linear spring scenarios
            held level at the start (scenarios/across-models) at once against
            scenarios/recordings/dem-made/{r600,r1000,rst} (made by carve synth on the
            carving DEM bed, each trial on its own pour), about 4 minutes. Writes report.json,
            report.md (and, one board, before_after.png/.svg and refitted.ron; several,
            refitted-<board>.ron) per case into --out (default out/diagnose). Finished
            forward runs are kept in the run cache .carve/runs (at the repository root)
            and reused on a re-run; --no-run-cache simulates every run. --check reads
            every chosen case's scenarios and recording sets and runs nothing";

/// A shipped case: its name and its boards' (scenario, recording set) pairs, paths
/// relative to the repository root. One pair is a single diagnosis; several are
/// diagnosed at once (`carve_diagnose::diagnose_boards`).
struct Case {
    name: &'static str,
    boards: &'static [(&'static str, &'static str)],
    /// Sinkage measured from the height at rest (`ObserveOptions::align_z`): for
    /// recordings whose snow surface is not the base scenario's z = 0.
    align_z: bool,
}

const CASES: [Case; 3] = [
    Case {
        name: "synthetic-paper",
        boards: &[(
            "scenarios/paper/r600-spring.ron",
            "scenarios/recordings/synthetic-paper/r600",
        )],
        align_z: false,
    },
    Case {
        name: "concealed-drag",
        boards: &[(
            "scenarios/paper/r600-spring.ron",
            "scenarios/recordings/concealed-drag/r600",
        )],
        align_z: false,
    },
    // The paper's comparison across its two snow models: the linear spring scenarios,
    // their board held level at the start as the DEM placement holds it, against
    // recordings the carving DEM bed made (docs/diagnosis.md, "Across models").
    Case {
        name: "dem-made",
        boards: &[
            (
                "scenarios/across-models/r600-spring-level.ron",
                "scenarios/recordings/dem-made/r600",
            ),
            (
                "scenarios/across-models/r1000-spring-level.ron",
                "scenarios/recordings/dem-made/r1000",
            ),
            (
                "scenarios/across-models/rst-spring-level.ron",
                "scenarios/recordings/dem-made/rst",
            ),
        ],
        // The bed's settled top lies about 25 mm above the spring model's surface
        // (z = 0): only the sinkage after release is comparable across the models.
        align_z: true,
    },
];

/// Reads a case's scenarios and recording sets and checks that each set is of its
/// scenario's board, running nothing: what `--check` does.
fn check_case(case: &Case, root: &Path) -> Result<String, String> {
    let mut words = Vec::new();
    for (scenario, recordings) in case.boards {
        let s = carve_scenario::load(&root.join(scenario)).map_err(|e| e.to_string())?;
        let set = carve_harness::read_set(&root.join(recordings)).map_err(|e| e.to_string())?;
        let board = carve_scenario::prepare_file(&root.join(scenario))
            .map_err(|e| e.to_string())?
            .board
            .name;
        if board != set.meta.board {
            return Err(format!(
                "{recordings} is a set of {}, {scenario} simulates {board}",
                set.meta.board
            ));
        }
        words.push(format!(
            "{board}: {} ({} snow), {} trials of {recordings}",
            scenario,
            s.snow.name(),
            set.trials.len()
        ));
    }
    Ok(words.join("; "))
}

/// Parses the arguments and runs the cases.
pub fn run(args: &[String]) -> Result<(), String> {
    let mut case = "all".to_string();
    let mut out = PathBuf::from("out/diagnose");
    let mut cache = true;
    let mut check = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().cloned().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--case" => case = value("--case")?,
            "--out" => out = PathBuf::from(value("--out")?),
            "--no-run-cache" => cache = false,
            "--check" => check = true,
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(());
            }
            other => return Err(format!("unknown option '{other}'\n{USAGE}")),
        }
    }
    let chosen: Vec<&Case> = CASES
        .iter()
        .filter(|c| case == "all" || case == c.name)
        .collect();
    if chosen.is_empty() {
        return Err(format!("unknown case '{case}'\n{USAGE}"));
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let root = std::fs::canonicalize(&root).unwrap_or(root);
    for c in chosen {
        let name = c.name;
        if check {
            let words = check_case(c, &root).map_err(|e| format!("{name}: {e}"))?;
            println!("{name}: files read: {words}");
            continue;
        }
        let started = Instant::now();
        let (scenario, recordings) = c.boards[0];
        let mut opts = Options::new(&root.join(scenario), &root.join(recordings));
        opts.run_cache = cache.then(|| root.join(carve_diagnose::runcache::DEFAULT_DIR));
        opts.observe.align_z = c.align_z;
        let dir = out.join(name);
        let (verdict, text, simulations, simulated, files) = if c.boards.len() == 1 {
            let d = carve_diagnose::diagnose(&opts, &mut |l| eprintln!("{l}"))
                .map_err(|e| format!("{name}: {e}"))?;
            let files = write_outputs(&d, &dir).map_err(|e| format!("{name}: {e}"))?;
            (d.verdict, d.verdict_text, d.simulations, d.simulated, files)
        } else {
            let cases: Vec<BoardCase> = c
                .boards
                .iter()
                .map(|(s, r)| BoardCase {
                    scenario: root.join(s),
                    recordings: root.join(r),
                })
                .collect();
            let d = carve_diagnose::diagnose_boards(&cases, &opts, &mut |l| eprintln!("{l}"))
                .map_err(|e| format!("{name}: {e}"))?;
            let files = write_boards_outputs(&d, &dir).map_err(|e| format!("{name}: {e}"))?;
            (d.verdict, d.verdict_text, d.simulations, d.simulated, files)
        };
        eprintln!(
            "{name}: {verdict:?} in {:.1} s ({simulations} simulations, {} from the run \
             cache); wrote {}",
            started.elapsed().as_secs_f64(),
            simulations - simulated,
            files
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!("{name}: {text}");
    }
    Ok(())
}

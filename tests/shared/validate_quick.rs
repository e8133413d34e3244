//! The comparison that `tests/cli/jobs_cmd.rs` and `tests/xtask/validate.rs` both make: a
//! binary's `validate --quick` on the R600 spring scenario writes the summary.json that
//! the library job (`carve_jobs::validate::run`) writes with the same flags. Included by
//! path, because the two tests belong to different packages.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::Parser;

#[derive(Parser)]
struct Job {
    #[command(flatten)]
    args: carve_jobs::validate::ValidateArgs,
}

/// What one comparison produced. Each including test reads the fields it checks (the
/// xtask test has no use for the binary's stderr or folder).
#[allow(dead_code)]
pub struct Compared {
    /// The binary's output folder.
    pub out: PathBuf,
    /// The binary's stderr.
    pub stderr: String,
    /// The binary's summary.json, with run-dependent fields taken out.
    pub binary: serde_json::Value,
    /// The library job's, likewise.
    pub library: serde_json::Value,
}

/// Runs `binary validate --quick --boards r600 --ensemble 2` on spring-only copies of the
/// shipped scenarios in `dir` with `--threads threads`, then the library job with the
/// same flags; both use a run cache of `dir`'s own. Panics (failing the test) if the
/// binary fails.
pub fn against_the_library(binary: &Path, dir: &Path, threads: &str) -> Compared {
    let scenarios = carve_jobs::fixtures::spring_only_scenarios(dir).unwrap();
    let runs = dir.join("runs");
    let flags = |out: &Path| -> Vec<String> {
        [
            "--quick",
            "--boards",
            "r600",
            "--ensemble",
            "2",
            "--scenarios",
            &scenarios.display().to_string(),
            "--out",
            &out.display().to_string(),
            // A cache of this test's own, not the data root's.
            "--run-cache",
            &runs.display().to_string(),
        ]
        .map(String::from)
        .to_vec()
    };
    let out = dir.join("binary");
    let o = Command::new(binary)
        .arg("validate")
        .args(flags(&out))
        .args(["--threads", threads])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{stderr}");
    let lib = dir.join("library");
    let args = Job::try_parse_from(std::iter::once("validate".to_string()).chain(flags(&lib)))
        .unwrap()
        .args;
    carve_jobs::validate::run(&args).unwrap();
    let summary =
        |d: &Path| carve_jobs::fixtures::comparable_summary(&d.join("summary.json")).unwrap();
    Compared {
        binary: summary(&out),
        library: summary(&lib),
        out,
        stderr,
    }
}

//! `carve validate`, `carve calibrate` and `carve bench`: each one's `--help`, and
//! `carve validate --quick` writes the same summary.json as the library job that
//! `cargo xtask validate --quick` calls with the same arguments (tests/xtask/validate.rs
//! checks the xtask binary against the same call).

mod common;

use common::temp;

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::Parser;

fn carve() -> Command {
    Command::new(env!("CARGO_BIN_EXE_carve"))
}

fn spring_only(dir: &Path) -> PathBuf {
    carve_jobs::fixtures::spring_only_scenarios(dir).unwrap()
}

fn normalised(path: &Path) -> serde_json::Value {
    carve_jobs::fixtures::comparable_summary(path).unwrap()
}

#[derive(Parser)]
struct Xtask {
    #[command(flatten)]
    args: carve_jobs::validate::ValidateArgs,
}

#[test]
fn validate_quick_is_the_library_job() {
    let dir = temp("validate");
    let sc = spring_only(&dir);
    let runs = dir.join("runs");
    let flags = |out: &Path| -> Vec<String> {
        [
            "--quick",
            "--boards",
            "r600",
            "--ensemble",
            "2",
            "--scenarios",
            &sc.display().to_string(),
            "--out",
            &out.display().to_string(),
            // A cache of this test's own, not the data root's.
            "--run-cache",
            &runs.display().to_string(),
        ]
        .map(String::from)
        .to_vec()
    };
    let a = dir.join("carve");
    let o = carve()
        .arg("validate")
        .args(flags(&a))
        .args(["--threads", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("R600 linear spring: inside band"),
        "{stderr}"
    );

    let b = dir.join("library");
    let args = Xtask::try_parse_from(std::iter::once("validate".to_string()).chain(flags(&b)))
        .unwrap()
        .args;
    carve_jobs::validate::run(&args).unwrap();

    let (va, vb) = (
        normalised(&a.join("summary.json")),
        normalised(&b.join("summary.json")),
    );
    assert_eq!(va["boards"][0]["key"], "r600");
    assert_eq!(va["options"]["quick"], true);
    assert!(
        va["boards"][0]["models"].to_string().contains("not run")
            || va["boards"][0]["models"].to_string().contains("not_run"),
        "the DEM model has no scenario here"
    );
    assert!(
        va == vb,
        "carve validate and the library job wrote different summaries"
    );
    for f in ["report.md", "trajectories.png", "postures.svg"] {
        assert!(a.join(f).is_file(), "{f} written");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn each_job_has_help_with_its_flags_and_threads() {
    for (cmd, flags) in [
        (
            "validate",
            &[
                "--quick",
                "--recordings",
                "--scenarios",
                "--boards",
                "--ensemble",
                "--run-cache",
                "--no-run-cache",
            ][..],
        ),
        (
            "calibrate",
            &[
                "--target-angle",
                "--config",
                "--quick",
                "--material",
                "--law",
                "--run-cache",
                "--no-run-cache",
            ][..],
        ),
        (
            "bench",
            &[
                "--case",
                "--steps",
                "--quick",
                "--duration",
                "--export-lammps",
            ][..],
        ),
        ("run", &["--out", "--force", "--vtk-every"][..]),
        ("diagnose", &["--recordings"][..]),
        ("board", &["--out"][..]),
        ("synth", &["--out"][..]),
        ("sweep", &["--out"][..]),
    ] {
        let o = carve().args([cmd, "--help"]).output().unwrap();
        assert!(
            o.status.success(),
            "carve {cmd} --help: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let help = String::from_utf8_lossy(&o.stdout);
        for f in flags.iter().chain(&["--threads"]) {
            assert!(help.contains(f), "carve {cmd} --help lacks {f}:\n{help}");
        }
    }
}

#[test]
fn a_bad_thread_count_is_refused_before_any_work() {
    let dir = temp("threads");
    let o = carve()
        .args(["validate", "--threads", "0", "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--threads"));
    assert!(!dir.join("out").exists(), "nothing written");
    let o = carve()
        .args(["calibrate", "--target-angle", "25", "--config"])
        .arg(dir.join("missing.ron"))
        .arg("--out")
        .arg(dir.join("cal"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("missing.ron"),
        "the error names the file: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

//! `carve validate`, `carve calibrate` and `carve bench`: each one's `--help`, and
//! `carve validate --quick` writes the same summary.json as the library job that
//! `cargo xtask validate --quick` calls with the same arguments (tests/xtask/validate.rs
//! checks the xtask binary against the same call).

mod common;
#[path = "../shared/validate_quick.rs"]
mod validate_quick;

use common::temp;

use std::path::Path;
use std::process::Command;

fn carve() -> Command {
    Command::new(env!("CARGO_BIN_EXE_carve"))
}

#[test]
fn validate_quick_is_the_library_job() {
    let dir = temp("validate");
    let c = validate_quick::against_the_library(Path::new(env!("CARGO_BIN_EXE_carve")), &dir, "1");
    assert!(
        c.stderr.contains("R600 linear spring: inside band"),
        "{}",
        c.stderr
    );
    let va = &c.binary;
    assert_eq!(va["boards"][0]["key"], "r600");
    assert_eq!(va["options"]["quick"], true);
    assert!(
        va["boards"][0]["models"].to_string().contains("not run")
            || va["boards"][0]["models"].to_string().contains("not_run"),
        "the DEM model has no scenario here"
    );
    assert!(
        c.binary == c.library,
        "carve validate and the library job wrote different summaries"
    );
    for f in ["report.md", "trajectories.png", "postures.svg"] {
        assert!(c.out.join(f).is_file(), "{f} written");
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

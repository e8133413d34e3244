//! `cargo xtask validate --quick` writes the same summary.json as the library job that
//! `carve validate --quick` calls with the same arguments (tests/cli/jobs_cmd.rs
//! checks the carve binary against the same call); each task's `--help` works.

use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "../shared/validate_quick.rs"]
mod validate_quick;

fn xtask() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("xtask-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn validate_quick_is_the_library_job() {
    let dir = temp("validate");
    let c = validate_quick::against_the_library(Path::new(env!("CARGO_BIN_EXE_xtask")), &dir, "2");
    assert_eq!(c.binary["boards"][0]["key"], "r600");
    assert_eq!(c.binary["options"]["ensemble"]["runs"], 2);
    assert!(
        c.binary == c.library,
        "cargo xtask validate and the library job wrote different summaries"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn each_task_has_help() {
    for (task, needle) in [
        ("validate", "--ensemble-dem"),
        ("calibrate", "--target-angle"),
        ("bench", "--export-lammps"),
        ("diagnose", "dem-made"),
        ("bed-study", "--readings"),
    ] {
        let o = xtask().args([task, "--help"]).output().unwrap();
        assert!(
            o.status.success(),
            "xtask {task} --help: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let help = String::from_utf8_lossy(&o.stdout);
        assert!(
            help.contains(needle),
            "xtask {task} --help lacks {needle}:\n{help}"
        );
    }
    let o = xtask()
        .args(["diagnose", "--threads", "0"])
        .output()
        .unwrap();
    assert!(!o.status.success(), "a zero thread count is refused");
    assert!(String::from_utf8_lossy(&o.stderr).contains("--threads"));
}

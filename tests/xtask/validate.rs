//! `cargo xtask validate --quick` writes the same summary.json as the library job that
//! `carve validate --quick` calls with the same arguments (tests/cli/jobs_cmd.rs
//! checks the carve binary against the same call); each task's `--help` works.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::Parser;

fn xtask() -> Command {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("xtask-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn spring_only(dir: &Path) -> PathBuf {
    carve_jobs::fixtures::spring_only_scenarios(dir).unwrap()
}

fn normalised(path: &Path) -> serde_json::Value {
    carve_jobs::fixtures::comparable_summary(path).unwrap()
}

#[derive(Parser)]
struct Carve {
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
    let a = dir.join("xtask");
    let o = xtask()
        .arg("validate")
        .args(flags(&a))
        .args(["--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let b = dir.join("library");
    let args = Carve::try_parse_from(std::iter::once("validate".to_string()).chain(flags(&b)))
        .unwrap()
        .args;
    carve_jobs::validate::run(&args).unwrap();
    let (va, vb) = (
        normalised(&a.join("summary.json")),
        normalised(&b.join("summary.json")),
    );
    assert_eq!(va["boards"][0]["key"], "r600");
    assert_eq!(va["options"]["ensemble"]["runs"], 2);
    assert!(
        va == vb,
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

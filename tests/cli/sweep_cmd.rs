//! `carve sweep` end to end: bad input refused before anything is written or
//! submitted, and the same four-point sweep run locally and through a real Slurm
//! (`scripts/slurm-local.sh start`) giving identical `results.csv`. The Slurm test is
//! skipped with a message where `sbatch` is not on the PATH, and fails instead when
//! CARVE_REQUIRE_SLURM=1 (as `.ci/run` sets it after starting the cluster).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Instant;

const CARVE: &str = env!("CARGO_BIN_EXE_carve");

/// A scratch directory for one test, removed when the test passes (kept for a look
/// when it fails).
struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn scratch(name: &str) -> Scratch {
    let d = std::env::temp_dir().join(format!("carve-sweep-cmd-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    Scratch(d)
}

/// Writes a short R600 spring base (0.85 s) and a sweep over `axes` into `dir`.
fn write_sweep(dir: &Path, axes: &str) -> PathBuf {
    let board = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/boards/r600.ron");
    std::fs::write(
        dir.join("base.ron"),
        format!(
            "(\n    board: {:?},\n    snow: LinearSpring(),\n    duration_s: 0.85,\n    \
             output_interval_s: 1e-2,\n)\n",
            board.display().to_string()
        ),
    )
    .unwrap();
    let sweep = dir.join("sweep.ron");
    std::fs::write(
        &sweep,
        format!("(\n    name: \"test\",\n    base: \"base.ron\",\n    axes: [\n{axes}    ],\n)\n"),
    )
    .unwrap();
    sweep
}

fn carve(args: &[&str], path_env: Option<&str>) -> Output {
    let mut c = Command::new(CARVE);
    c.args(args);
    if let Some(p) = path_env {
        c.env("PATH", p);
    }
    c.output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn slurm_without_sbatch_is_refused_before_anything_is_written() {
    let d = scratch("no-sbatch");
    let sweep = write_sweep(&d, "        (field: \"seed\", values: [0, 1]),\n");
    let out = d.join("out");
    let empty = d.join("empty-path");
    std::fs::create_dir_all(&empty).unwrap();
    let o = carve(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--slurm",
        ],
        Some(empty.to_str().unwrap()),
    );
    let e = stderr(&o);
    assert!(!o.status.success(), "{e}");
    assert!(e.contains("`sbatch` not found on the PATH"), "{e}");
    assert!(e.contains("nothing was written or submitted"), "{e}");
    assert!(!out.exists(), "the sweep directory was created");
}

#[test]
fn bad_sweeps_are_refused_naming_file_line_and_field() {
    let d = scratch("bad");
    let out = d.join("out");
    let cases = [
        (
            "        (field: \"slope.angle_degrees\", values: [20.0]),\n",
            "sweep.ron:5: axis `slope.angle_degrees`: the scenario's `slope` has no field \
             `angle_degrees`; it has",
        ),
        (
            "        (field: \"board.sidecut.Radius\", values: []),\n",
            "sweep.ron:5: axis `board.sidecut.Radius` has no values",
        ),
        (
            "        (field: \"seed\", values: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10]),\n        \
             (field: \"slope.angle_deg\", values: [15.0, 16.0, 17.0, 18.0, 19.0, 20.0, 21.0, 22.0, 23.0, 24.0]),\n        \
             (field: \"snow.LinearSpring.mu_b\", values: [0.1, 0.11, 0.12, 0.13, 0.14, 0.15, 0.16, 0.17, 0.18, 0.19]),\n",
            "sweep.ron: 1100 points, more than the limit of 1000; pass --force",
        ),
    ];
    for (axes, expected) in cases {
        let sweep = write_sweep(&d, axes);
        // Locally and for Slurm alike: refused before anything is written or submitted.
        for slurm in [false, true] {
            let mut args = vec![
                "sweep",
                sweep.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ];
            if slurm {
                args.push("--slurm");
            }
            let o = carve(&args, None);
            let e = stderr(&o);
            assert!(!o.status.success(), "{e}");
            assert!(e.contains(expected), "expected {expected:?} in {e}");
            assert!(!out.exists(), "the sweep directory was created for {axes}");
        }
    }
    // A --time Slurm would not take: refused before sbatch is looked for.
    let sweep = write_sweep(&d, "        (field: \"seed\", values: [0]),\n");
    let o = carve(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--slurm",
            "--time",
            "1h",
        ],
        None,
    );
    assert!(
        stderr(&o).contains("--time 1h: Slurm takes"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

/// Whether the Slurm test can run here: `sbatch` on the PATH and a controller that
/// answers.
fn slurm_ready() -> Result<(), String> {
    let on_path = std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).any(|d| d.join("sbatch").is_file()))
        .unwrap_or(false);
    if !on_path {
        return Err("sbatch is not on the PATH".into());
    }
    match Command::new("sinfo").args(["-h", "-o", "%T"]).output() {
        Ok(o) if o.status.success() && !o.stdout.is_empty() => Ok(()),
        Ok(o) => Err(format!(
            "sinfo found no cluster: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        )),
        Err(e) => Err(format!("sinfo: {e}")),
    }
}

#[test]
fn local_and_slurm_sweeps_give_identical_results() {
    if let Err(why) = slurm_ready() {
        if std::env::var("CARVE_REQUIRE_SLURM").as_deref() == Ok("1") {
            panic!("CARVE_REQUIRE_SLURM=1 but Slurm is not usable: {why}");
        }
        // Straight to stderr, past the test harness's capture, so that the skip shows.
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "SKIPPED local_and_slurm_sweeps_give_identical_results: {why} (install slurm-wlm \
             and munge and run scripts/slurm-local.sh start; docs/cluster.md)"
        );
        return;
    }
    let d = scratch("slurm");
    let sweep = write_sweep(
        &d,
        "        (field: \"board.sidecut.Radius\", values: [0.6, 0.8]),\n        \
         (field: \"slope.angle_deg\", values: [20.0, 23.0]),\n",
    );
    let local = d.join("local");
    let cluster = d.join("slurm");
    let t = Instant::now();
    let o = carve(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            local.to_str().unwrap(),
        ],
        None,
    );
    let local_s = t.elapsed().as_secs_f64();
    assert!(o.status.success(), "{}", stderr(&o));
    let t = Instant::now();
    let o = carve(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            cluster.to_str().unwrap(),
            "--slurm",
            "--wait",
            "--wait-timeout",
            "240",
        ],
        None,
    );
    let slurm_s = t.elapsed().as_secs_f64();
    assert!(o.status.success(), "{}", stderr(&o));
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "four points: local {local_s:.1} s, through Slurm {slurm_s:.1} s"
    );
    let script = std::fs::read_to_string(cluster.join("sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-3"), "{script}");
    assert!(script.contains("sweep-point"), "{script}");
    let a = std::fs::read_to_string(local.join("results.csv")).unwrap();
    let b = std::fs::read_to_string(cluster.join("results.csv")).unwrap();
    assert_eq!(a.lines().count(), 5, "{a}");
    assert!(a.lines().skip(1).all(|l| l.contains(",ok,")), "{a}");
    assert_eq!(a, b, "local and Slurm results differ");
    assert!(cluster
        .join("plots")
        .join("board_sidecut_Radius.svg")
        .is_file());

    // Gathering again changes nothing; a second --slurm submits nothing.
    let o = carve(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            cluster.to_str().unwrap(),
            "--gather",
        ],
        None,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(cluster.join("results.csv")).unwrap(),
        a
    );
    let o = carve(
        &[
            "sweep",
            sweep.to_str().unwrap(),
            "--out",
            cluster.to_str().unwrap(),
            "--slurm",
        ],
        None,
    );
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("all 4 points are finished"), "{e}");
}

//! `carve synth` end to end: a short truth scenario gives a readable synthetic set; a
//! scenario without a sensor section, zero trials and a non-empty folder are refused
//! before anything is written.

mod common;

use common::{root, temp};

use std::path::{Path, PathBuf};
use std::process::Command;

/// The shipped R1000 truth scenario shortened to 0.3 s (board path made absolute).
fn short_truth(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/truth/r1000-spring-truth.ron"))
        .unwrap()
        .replace("duration_s: 1.2,", "duration_s: 0.3,")
        .replace(
            "\"../boards/",
            &format!("\"{}/", root().join("scenarios/boards").display()),
        );
    let p = dir.join("truth.ron");
    std::fs::write(&p, text).unwrap();
    p
}

fn synth(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_carve"))
        .arg("synth")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn writes_a_synthetic_set() {
    let d = temp("ok");
    let truth = short_truth(&d);
    let out = d.join("set");
    let o = synth(&[
        truth.to_str().unwrap(),
        "--trials",
        "3",
        "--seed",
        "42",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("SYNTHETIC"), "{err}");
    // A line per trial as it ends: a DEM trial takes minutes.
    for k in 1..=3 {
        assert!(err.contains(&format!("synth: trial {k}/3: ")), "{err}");
    }
    let set = carve_harness::read_set(&out).unwrap();
    assert_eq!(set.trials.len(), 3);
    assert_eq!(set.meta.kind, carve_harness::Kind::Synthetic);
    assert_eq!(set.meta.board, "R1000");
    assert_eq!(set.meta.synthetic.as_ref().unwrap().seed, 42);
    assert_eq!(set.trials[0].camera.len(), 31); // 0 to 0.3 s at 100 Hz
                                                // A second run into the same folder needs --force.
    let o = synth(&[truth.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn refuses_bad_requests_before_writing() {
    let d = temp("bad");
    let out = d.join("never");
    let paper = root().join("scenarios/paper/r600-spring.ron");
    let o = synth(&[paper.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("not a truth scenario"), "{err}");
    let truth = short_truth(&d);
    let o = synth(&[
        truth.to_str().unwrap(),
        "--trials",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}

//! `carve diagnose` over two boards at once, run from a fresh working directory: it
//! finds a friction change shared by both boards, writes the several-board report, and
//! a second call takes every forward run from the default run cache (`.carve/runs`
//! under the working directory) with the identical report.json; `--no-run-cache`
//! simulates them all again; scenarios and recording sets that do not pair up are
//! refused before any work.

mod common;

use common::{root, temp};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn carve(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_carve"))
        .current_dir(cwd)
        .args(args)
        .output()
        .unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A board's truth (friction +0.02) synthesised into 4 trials and its base scenario,
/// on the 10 mm board mesh, 0.6 s. Returns (base, set).
fn case(dir: &Path, board: &str, seed: u64) -> (PathBuf, PathBuf) {
    let text = std::fs::read_to_string(root().join(format!("scenarios/boards/{board}.ron")))
        .unwrap()
        .replace("resolution_m: 0.0035", "resolution_m: 0.01");
    let bp = dir.join(format!("{board}-board.ron"));
    std::fs::write(&bp, text).unwrap();
    let text =
        std::fs::read_to_string(root().join(format!("scenarios/truth/{board}-spring-truth.ron")))
            .unwrap()
            .replace(
                &format!("\"../boards/{board}.ron\""),
                &format!("{:?}", s(&bp)),
            )
            .replace("duration_s: 1.2,", "duration_s: 0.6,");
    assert!(text.contains("duration_s: 0.6,") && text.contains(s(&bp)));
    let rig = text
        .find("    // The rig of section 4")
        .expect("rig comment");
    let base = format!("{})\n", &text[..rig]);
    let truth = text.replace("mu_b: 0.122,", "mu_b: 0.142,");
    assert!(truth.contains("mu_b: 0.142,"));
    let t = dir.join(format!("{board}-truth.ron"));
    std::fs::write(&t, truth).unwrap();
    let b = dir.join(format!("{board}-base.ron"));
    std::fs::write(&b, base).unwrap();
    let set = dir.join(format!("{board}-set"));
    std::fs::create_dir_all(&set).unwrap();
    carve_harness::synthesise(&t, 4, seed, &set).expect("synthesise");
    (b, set)
}

fn from_cache(stdout: &str) -> (usize, usize) {
    // "... (N simulations, M of them from the run cache; ...)"
    let a = stdout.find(" simulations, ").expect("simulations count");
    let n: usize = stdout[..a]
        .rsplit('(')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    let rest = &stdout[a + " simulations, ".len()..];
    let m: usize = rest.split(' ').next().unwrap().parse().unwrap();
    (n, m)
}

#[test]
fn two_boards_at_once_and_the_second_call_reuses_every_run() {
    let d = temp("boards-cli");
    let (b1, s1) = case(&d, "r600", 51);
    let (b2, s2) = case(&d, "r1000", 52);
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec![
            "diagnose",
            s(&b1),
            s(&b2),
            "--recordings",
            s(&s1),
            "--recordings",
            s(&s2),
            "--out",
            out,
            "--effects",
            "friction,cog_y",
        ];
        args.extend_from_slice(extra);
        let o = carve(&d, &args);
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(
            o.status.success(),
            "{}\n{stdout}",
            String::from_utf8_lossy(&o.stderr)
        );
        let json = std::fs::read_to_string(d.join(out).join("report.json")).unwrap();
        (stdout, json)
    };
    let (first, json1) = run("out1", &[]);
    // The headline reads as a single diagnosis's does: a full answer, no residual.
    assert!(
        first
            .lines()
            .next()
            .unwrap()
            .contains(": missing physics found ("),
        "{first}"
    );
    let v: serde_json::Value = serde_json::from_str(&json1).unwrap();
    assert_eq!(
        v["candidates"][0]["name"], "friction",
        "{}",
        v["verdict_text"]
    );
    let mu = v["candidates"][0]["parameters"][0]["change"]
        .as_f64()
        .unwrap();
    assert!(
        (mu - 0.02).abs() <= 0.002,
        "shared friction {mu} for 0.02 (10 %)"
    );
    assert!(d.join("out1/refitted-R1000.ron").is_file());
    let (n1, c1) = from_cache(&first);
    assert!(n1 > 10 && c1 == 0, "{first}");
    assert!(d.join(".carve/runs").is_dir(), "the default cache folder");

    let (second, json2) = run("out2", &[]);
    assert_eq!(from_cache(&second), (n1, n1), "{second}");
    assert_eq!(json1, json2, "report.json differs on the cached re-run");
    let (third, _) = run("out3", &["--no-run-cache"]);
    assert_eq!(from_cache(&third), (n1, 0), "{third}");
}

#[test]
fn scenarios_and_sets_that_do_not_pair_up_are_refused() {
    let d = temp("boards-pairs");
    let o = carve(
        &d,
        &[
            "diagnose",
            "a.ron",
            "b.ron",
            "--recordings",
            "set",
            "--out",
            "out",
        ],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("2 scenarios and 1 --recordings"), "{err}");
    assert!(!d.join("out").exists(), "work started");
}

//! `carve diagnose` end to end: recordings synthesised by `carve synth` from a truth
//! scenario with concealed drag; the command finds it, writes report.json, report.md,
//! the before/after figure and the refitted scenario, and `carve run` of the refitted
//! scenario carries the drag. A non-empty output folder, an unknown effect and a missing
//! recordings folder are refused before any work.

mod common;

use common::{root, temp};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn carve(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_carve"))
        .args(args)
        .output()
        .unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The files (not folders) under `dir`, recursively.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd {
            let p = e.unwrap().path();
            if p.is_dir() {
                out.extend(files_under(&p));
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The R600 board at 10 mm mesh resolution (fast spring runs), in `dir`.
fn coarse_board(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/boards/r600.ron"))
        .unwrap()
        .replace("resolution_m: 0.0035", "resolution_m: 0.01");
    assert!(text.contains("resolution_m: 0.01"));
    let p = dir.join("board.ron");
    std::fs::write(&p, text).unwrap();
    p
}

/// A case: the shipped R600 spring truth scenario on the coarse board (absolute path),
/// 1.0 s; the truth with drag C_d A = 0.02 m², synthesised into 5 trials (seed 3); the
/// base scenario the same without drag, sensor and scatter. Returns (base, set).
fn drag_case(dir: &Path) -> (PathBuf, PathBuf) {
    let board = coarse_board(dir);
    let text = std::fs::read_to_string(root().join("scenarios/truth/r600-spring-truth.ron"))
        .unwrap()
        .replace("\"../boards/r600.ron\"", &format!("{:?}", s(&board)))
        .replace("duration_s: 1.2,", "duration_s: 1.0,");
    assert!(text.contains("duration_s: 1.0,") && text.contains(s(&board)));
    let rig = text
        .find("    // The rig of section 4")
        .expect("rig comment");
    let base = format!("{})\n", &text[..rig]);
    assert!(!base.contains("sensor:") && !base.contains("scatter:"));
    let truth = format!(
        "{}    effects: (drag: Some((cd_area_m2: 0.02))),\n{}",
        &text[..rig],
        &text[rig..]
    );
    let truth_path = dir.join("truth.ron");
    std::fs::write(&truth_path, truth).unwrap();
    let base_path = dir.join("base.ron");
    std::fs::write(&base_path, base).unwrap();
    let set = dir.join("set");
    let o = carve(&[
        "synth",
        s(&truth_path),
        "--trials",
        "5",
        "--seed",
        "3",
        "--out",
        s(&set),
    ]);
    assert!(o.status.success(), "synth: {}", stderr(&o));
    (base_path, set)
}

#[test]
fn finds_concealed_drag_and_the_refit_runs() {
    let t0 = std::time::Instant::now();
    let d = temp("drag");
    let (base, set) = drag_case(&d);
    let out = d.join("out");
    let o = carve(&[
        "diagnose",
        s(&base),
        "--recordings",
        s(&set),
        "--out",
        s(&out),
        "--effects",
        "drag,friction,cog_y",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}\n{stdout}", stderr(&o));
    assert!(stdout.contains("missing physics found"), "{stdout}");

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(
        json["verdict"], "missing_physics",
        "{}",
        json["verdict_text"]
    );
    assert!(json["located"].as_array().is_some_and(|l| !l.is_empty()));
    let best = &json["candidates"][0];
    assert_eq!(best["effects"], serde_json::json!(["drag"]), "{best}");
    assert_eq!(best["effect"], "drag", "{best}");
    for key in [
        "effect",
        "params",
        "uncertainty",
        "score",
        "rmse_before",
        "rmse_after",
        "p_value",
    ] {
        assert!(
            best.get(key).is_some(),
            "candidates[0] has no `{key}`: {best}"
        );
    }
    let value = best["params"]["cd_area_m2"].as_f64().unwrap();
    assert!((value - 0.02).abs() <= 0.1 * 0.02, "C_d A = {value} m^2");
    let se = best["uncertainty"]["cd_area_m2"].as_f64().unwrap();
    assert!(se.is_finite() && se > 0.0, "uncertainty {se}");
    let p = &best["parameters"][0];
    assert_eq!(p["effect"], "drag");
    assert_eq!(p["field"], "cd_area_m2");
    assert_eq!(p["value"].as_f64(), Some(value));
    let (before, after) = (
        best["rmse_before"].as_f64().unwrap(),
        best["rmse_after"].as_f64().unwrap(),
    );
    assert!(after < before, "RMSE {before} -> {after} m");

    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Verdict"), "{md}");
    assert!(md.contains("SYNTHETIC"));
    for f in ["before_after.png", "before_after.svg", "refitted.ron"] {
        let len = std::fs::metadata(out.join(f))
            .unwrap_or_else(|e| panic!("{f}: {e}"))
            .len();
        assert!(len > 0, "{f} is empty");
    }

    // `carve run` of the refitted scenario reproduces the refit: the drag is in it.
    let run = d.join("run");
    let o = carve(&["run", s(&out.join("refitted.ron")), "--out", s(&run)]);
    assert!(o.status.success(), "carve run refitted.ron: {}", stderr(&o));
    let sum: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    let k = sum["effects"]["drag_kg_per_m"].as_f64().unwrap();
    let want = 0.5 * 1.2 * 0.02;
    assert!(
        (k - want).abs() <= 0.1 * want,
        "drag_kg_per_m = {k}, truth {want}"
    );
    assert!(
        (k - 0.5 * 1.2 * value).abs() < 1e-12,
        "{k} vs refit {value}"
    );
    eprintln!("diagnose end to end: {:.1} s", t0.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn refuses_bad_requests_before_any_work() {
    let d = temp("bad");
    let board = coarse_board(&d);
    let base_text = std::fs::read_to_string(root().join("scenarios/paper/r600-spring.ron"))
        .unwrap()
        .replace("\"../boards/r600.ron\"", &format!("{:?}", s(&board)));
    let base = d.join("base.ron");
    std::fs::write(&base, base_text).unwrap();
    // A recordings folder that exists is not needed for the first two refusals.
    let set = d.join("no-such-set");

    // A non-empty output folder without --force: refused, named, nothing written.
    let out = d.join("full");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "mine").unwrap();
    let o = carve(&[
        "diagnose",
        s(&base),
        "--recordings",
        s(&set),
        "--out",
        s(&out),
    ]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains(s(&out)) && err.contains("--force"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.contains("diagnose:"), "work started: {err}");
    assert_eq!(files_under(&out), vec![out.join("keep.txt")]);

    // `carve diagnose` of the base against `set` into `out` with `extra` arguments:
    // refused, without a panic and without the output folder; its error.
    let refused = |out: &Path, extra: &[&str]| -> String {
        let mut args = vec![
            "diagnose",
            s(&base),
            "--recordings",
            s(&set),
            "--out",
            s(out),
        ];
        args.extend_from_slice(extra);
        let o = carve(&args);
        assert!(!o.status.success(), "{extra:?} was accepted");
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists(), "{extra:?} wrote {}", out.display());
        err
    };

    // An unknown effect: refused with the catalogue.
    let err = refused(&d.join("out-warp"), &["--effects", "drag,warp"]);
    assert!(err.contains("warp"), "{err}");
    for key in carve_diagnose::Effect::ALL.map(|e| e.key()) {
        assert!(err.contains(key), "catalogue lacks {key}: {err}");
    }

    // A missing recordings folder: named, no panic, nothing written.
    let err = refused(&d.join("out-missing"), &[]);
    assert!(err.contains(s(&set)), "{err}");

    // An ensemble of one run: refused before anything is read, with what is valid.
    let err = refused(&d.join("out-ensemble"), &["--ensemble", "1"]);
    assert!(
        err.contains("ensemble_runs") && err.contains("or 2 to 256"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

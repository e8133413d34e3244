//! `carve run --checkpoint-every / --resume`: a run stopped at a chosen step and resumed
//! writes the same bytes as one that was not (summary.json's `wall_s` aside); a
//! checkpoint from another scenario, or a damaged one, is refused naming the file.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("carve-resume-test-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A short copy of the R600 spring scenario (0.9 s at 0.1 ms: 9000 steps).
fn short_spring(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/paper/r600-spring.ron")).unwrap();
    let board = root().join("scenarios/boards/r600.ron");
    let text = text
        .replace(
            "\"../boards/r600.ron\"",
            &format!("{:?}", board.to_str().unwrap()),
        )
        .replace("duration_s: 1.2", "duration_s: 0.9");
    assert!(text.contains("duration_s: 0.9"));
    let p = dir.join("short.ron");
    std::fs::write(&p, text).unwrap();
    p
}

fn carve(scenario: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run".to_string(),
        scenario.display().to_string(),
        "--out".to_string(),
        out.display().to_string(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    Command::new(env!("CARGO_BIN_EXE_carve"))
        .args(&args)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    err
}

/// summary.json without its `wall_s` line (the only field that may differ).
fn summary_without_wall(out: &Path) -> String {
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(text.contains("\"wall_s\""), "{text}");
    text.lines()
        .filter(|l| !l.trim_start().starts_with("\"wall_s\""))
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn spring_run_stopped_and_resumed_twice_is_byte_identical() {
    let dir = tmp("spring");
    let scenario = short_spring(&dir);
    let whole = dir.join("whole");
    ok(&carve(&scenario, &whole, &["--checkpoint-every", "0"]));
    assert!(!whole.join("checkpoint.bin").exists());

    let parts = dir.join("parts");
    let err = ok(&carve(&scenario, &parts, &["--stop-after-steps", "3371"]));
    assert!(err.contains("--resume"), "says how to resume: {err}");
    assert!(parts.join("checkpoint.bin").exists());
    assert!(!parts.join("timeseries.csv").exists());
    assert!(!parts.join("summary.json").exists());
    // Resumed, stopped again (past the 0.8 s report step), resumed to the end.
    ok(&carve(
        &scenario,
        &parts,
        &["--resume", "--stop-after-steps", "8500"],
    ));
    assert!(!parts.join("timeseries.csv").exists());
    let err = ok(&carve(&scenario, &parts, &["--resume"]));
    assert!(err.contains("resuming"), "{err}");

    let a = std::fs::read(whole.join("timeseries.csv")).unwrap();
    let b = std::fs::read(parts.join("timeseries.csv")).unwrap();
    assert_eq!(a.len(), b.len(), "timeseries.csv lengths");
    assert!(a == b, "timeseries.csv differs");
    assert_eq!(summary_without_wall(&whole), summary_without_wall(&parts));
    assert!(
        !parts.join("checkpoint.bin").exists(),
        "a completed run removes its checkpoint"
    );

    // Checkpoints on the wall clock (here at nearly every step) leave the run unchanged.
    let often = dir.join("often");
    let err = ok(&carve(&scenario, &often, &["--checkpoint-every", "0.0001"]));
    assert!(err.contains("last checkpoint at step"), "{err}");
    assert!(a == std::fs::read(often.join("timeseries.csv")).unwrap());
    assert_eq!(summary_without_wall(&whole), summary_without_wall(&often));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resume_refuses_a_changed_scenario_and_a_damaged_checkpoint() {
    let dir = tmp("refuse");
    let scenario = short_spring(&dir);
    let out = dir.join("out");
    ok(&carve(&scenario, &out, &["--stop-after-steps", "1000"]));
    let ckpt = out.join("checkpoint.bin");
    let good = std::fs::read(&ckpt).unwrap();

    // Another scenario (a different duration) is refused, naming the checkpoint.
    let text = std::fs::read_to_string(&scenario).unwrap();
    let changed = dir.join("changed.ron");
    std::fs::write(
        &changed,
        text.replace("duration_s: 0.9", "duration_s: 0.95"),
    )
    .unwrap();
    let o = carve(&changed, &out, &["--resume"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("checkpoint.bin") && err.contains("different scenario"),
        "{err}"
    );
    assert!(!out.join("timeseries.csv").exists());

    // One flipped byte, a truncated file, and a missing file: refused, naming it.
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    for (bytes, want) in [
        (flipped, "damaged checkpoint, field `checksum`"),
        (good[..good.len() - 5].to_vec(), "damaged checkpoint"),
        (b"not a checkpoint".to_vec(), "field `magic`"),
    ] {
        std::fs::write(&ckpt, &bytes).unwrap();
        let o = carve(&scenario, &out, &["--resume"]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("checkpoint.bin") && err.contains(want),
            "{err}"
        );
    }
    std::fs::remove_file(&ckpt).unwrap();
    let o = carve(&scenario, &out, &["--resume"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("checkpoint.bin"));

    // The good checkpoint still resumes.
    std::fs::write(&ckpt, &good).unwrap();
    ok(&carve(&scenario, &out, &["--resume"]));
    assert!(out.join("timeseries.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The DEM bed cannot be checkpointed through carve-bed's API yet: asking for a
/// stop/resume is refused up front, naming the scenario and the reason.
#[test]
fn dem_checkpoint_is_refused_with_the_reason() {
    let dir = tmp("dem");
    let board = std::fs::canonicalize(root().join("scenarios/boards/r600.ron")).unwrap();
    let text = std::fs::read_to_string(root().join("scenarios/paper/r600-dem-quick.ron"))
        .unwrap()
        .replace(
            "\"../boards/r600.ron\"",
            &format!("{:?}", board.display().to_string()),
        );
    let scenario = dir.join("dem.ron");
    std::fs::write(&scenario, text).unwrap();
    for extra in [&["--resume"][..], &["--stop-after-steps", "10"][..]] {
        let o = carve(&scenario, &dir.join("out"), extra);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("dem.ron") && err.contains("checkpoints are not available"),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Measurement, run by hand (`cargo test -p carve --test run_resume -- --ignored
/// --nocapture`): the size and write time of the DEM quick bed's solver state
/// (`carve_dem::DemState`, what a DEM checkpoint would hold besides the run loop's
/// state) after 20 ms of riding, with the board's contact histories in it.
#[test]
#[ignore]
fn dem_quick_state_size_and_write_time() {
    let dir = tmp("dem-cost");
    let board = std::fs::canonicalize(root().join("scenarios/boards/r600.ron")).unwrap();
    let text = std::fs::read_to_string(root().join("scenarios/paper/r600-dem-quick.ron"))
        .unwrap()
        .replace(
            "\"../boards/r600.ron\"",
            &format!("{:?}", board.display().to_string()),
        )
        .replace("duration_s: 0.85", "duration_s: 0.02");
    let path = dir.join("dem.ron");
    std::fs::write(&path, text).unwrap();
    let mut scenario = carve_scenario::load(&path).unwrap();
    carve_jobs::paths::anchor_cache(&mut scenario);
    let prepared = scenario.prepare(&path).unwrap();
    let carve_scenario::SnowModel::Dem {
        bed,
        board_contact,
        contact_mesh_m,
        ..
    } = &scenario.snow
    else {
        panic!("not a DEM scenario")
    };
    let mut coarse = prepared.board.spec.clone();
    coarse.resolution_m = *contact_mesh_m;
    let contact = carve_board::Board::from_spec(coarse).unwrap();
    let mut massive = prepared.board.clone();
    massive.mass.cog = prepared.body.cog;
    let mut dem = carve_bed::DemSnow::new(
        bed,
        &scenario.slope.geometry(),
        scenario.gravity(),
        scenario.time_step_s,
        &massive,
        &contact,
        *board_contact,
        std::path::Path::new("."),
        &mut |_| {},
    )
    .unwrap();
    let r = carve_ride::run(
        &prepared.body,
        &mut dem,
        &prepared.start,
        &prepared.config,
        &mut |_| {},
    )
    .unwrap();
    let t0 = std::time::Instant::now();
    let state = dem.world().state();
    let snap_s = t0.elapsed().as_secs_f64();
    let file = dir.join("dem-state.bin");
    let t1 = std::time::Instant::now();
    state.write(&file).unwrap();
    let write_s = t1.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&file).unwrap().len();
    eprintln!(
        "DEM quick bed after {} steps: {} particles, state {bytes} bytes, taken in \
         {snap_s:.4} s, written (atomic, synced) in {write_s:.4} s",
        r.steps,
        dem.world().particles().len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

//! `carve run --checkpoint-every / --resume`: a run stopped at a chosen step (or by
//! Ctrl-C) and resumed writes the same bytes as one that was not (summary.json's
//! `wall_s` aside), on the spring model and on the DEM bed; a checkpoint from another
//! scenario, or a damaged one, is refused naming the file and the field.

mod common;

use common::{shipped_copy, temp};

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A short copy of the R600 spring scenario (0.9 s at 0.1 ms: 9000 steps).
fn short_spring(dir: &Path) -> PathBuf {
    shipped_copy(dir, "r600-spring.ron", "1.2", "0.9", "short.ron")
}

/// [`short_spring`] with a penetration hardness: the plastic spring model, which keeps
/// a groove (its state in the checkpoint, kind 2).
fn short_plastic(dir: &Path) -> PathBuf {
    let p = short_spring(dir);
    let text = std::fs::read_to_string(&p).unwrap();
    let plastic = text.replace(
        "reaction: ElementNormal,",
        "reaction: ElementNormal, hardness_pa: Some(2500.0),",
    );
    assert_ne!(plastic, text);
    let q = dir.join("plastic.ron");
    std::fs::write(&q, plastic).unwrap();
    q
}

/// Offset of the snow state's kind in a checkpoint: magic, version, hash, wall time.
const SNOW_KIND_AT: usize = 8 + 4 + 8 + 8;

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
    let dir = temp("spring");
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

/// The plastic spring model: stopped at fixed steps and resumed twice, its groove
/// restored from the checkpoint, it writes the uninterrupted run's bytes; the same run
/// resumed without its groove (the state cut out of the checkpoint) is refused.
#[test]
fn plastic_spring_run_stopped_and_resumed_twice_is_byte_identical() {
    let dir = temp("plastic");
    let scenario = short_plastic(&dir);
    let whole = dir.join("whole");
    let err = ok(&carve(&scenario, &whole, &["--checkpoint-every", "0"]));
    assert!(!err.contains("no checkpoints"), "{err}");
    let parts = dir.join("parts");
    ok(&carve(&scenario, &parts, &["--stop-after-steps", "3371"]));
    let ckpt = std::fs::read(parts.join("checkpoint.bin")).unwrap();
    assert_eq!(ckpt[SNOW_KIND_AT], 2, "the groove's kind");
    let groove_len = u64_at(&ckpt, SNOW_KIND_AT + 1);
    assert!(groove_len > 1000, "the groove holds {groove_len} bytes");
    ok(&carve(
        &scenario,
        &parts,
        &["--resume", "--stop-after-steps", "8500"],
    ));
    let good = std::fs::read(parts.join("checkpoint.bin")).unwrap();
    // The checkpoint as a stateless model's (kind 0, no bytes), resealed: refused.
    let mut stateless = good[..SNOW_KIND_AT].to_vec();
    stateless.push(0);
    stateless.extend_from_slice(&0u64.to_le_bytes());
    let n = u64_at(&good, SNOW_KIND_AT + 1);
    stateless.extend_from_slice(&good[SNOW_KIND_AT + 9 + n..good.len() - 8]);
    stateless.extend_from_slice(&[0; 8]);
    std::fs::write(parts.join("checkpoint.bin"), resealed(stateless)).unwrap();
    let o = carve(&scenario, &parts, &["--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("field `snow_kind`"),
        "{err}"
    );
    std::fs::write(parts.join("checkpoint.bin"), &good).unwrap();
    ok(&carve(&scenario, &parts, &["--resume"]));
    assert_same_outputs(&whole, &parts, "plastic spring, stopped twice and resumed");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plastic_spring_run_killed_at_random_instants_and_resumed_is_byte_identical() {
    kill_case("plastic-kill", short_plastic, "0.02", 4, 16);
}

/// `--vtk-every` is neither checkpointed nor resumed: stopping or resuming such a run is
/// refused up front with the reason, a run with it writes no checkpoint and says so, and
/// the refusal leaves a checkpoint of the same run without the series resumable.
#[test]
fn a_vtk_series_is_refused_with_resume_and_writes_no_checkpoint() {
    let dir = temp("vtk");
    let scenario = short_spring(&dir);
    let why = "--vtk-every's series";
    let o = carve(
        &scenario,
        &dir.join("stop"),
        &["--vtk-every", "0.1", "--stop-after-steps", "100"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains(why), "{err}");
    let series = dir.join("series");
    let err = ok(&carve(
        &scenario,
        &series,
        &["--vtk-every", "0.3", "--checkpoint-every", "0.0001"],
    ));
    assert!(
        err.contains("no checkpoints for this run") && err.contains(why),
        "{err}"
    );
    assert!(!series.join("checkpoint.bin").exists());
    let parts = dir.join("parts");
    ok(&carve(&scenario, &parts, &["--stop-after-steps", "1000"]));
    let o = carve(&scenario, &parts, &["--resume", "--vtk-every", "0.1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains(why), "{err}");
    assert!(!parts.join("board.pvd").exists() && parts.join("checkpoint.bin").exists());
    ok(&carve(&scenario, &parts, &["--resume"]));
    assert!(parts.join("timeseries.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn resume_refuses_a_changed_scenario_and_a_damaged_checkpoint() {
    let dir = temp("refuse");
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

/// A short copy of the reduced DEM scenario (R600 on the 0.4 m strip bed, whose settled
/// bed the shared cache holds), run for `duration` seconds.
fn short_dem(dir: &Path, duration: &str) -> PathBuf {
    shipped_copy(dir, "r600-dem-quick.ron", "0.85", duration, "dem.ron")
}

/// Every output file of a finished run, by name, with summary.json's `wall_s` line
/// taken out (the only field that may differ between a whole and a resumed run).
fn outputs(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().to_string();
            let bytes = if name == "summary.json" {
                summary_without_wall(out).into_bytes()
            } else {
                std::fs::read(e.path()).unwrap()
            };
            (name, bytes)
        })
        .collect();
    files.sort();
    files
}

/// Asserts that two finished runs wrote the same files with the same bytes.
fn assert_same_outputs(whole: &Path, other: &Path, what: &str) {
    let (a, b) = (outputs(whole), outputs(other));
    let names = |f: &[(String, Vec<u8>)]| f.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b), "{what}: the files written");
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert_eq!(x.len(), y.len(), "{what}: {name} lengths");
        assert!(x == y, "{what}: {name} differs");
    }
}

/// `ckpt` with its trailing checksum made to fit its contents again, so that a change
/// inside reaches the reader of the field it is in.
fn resealed(mut ckpt: Vec<u8>) -> Vec<u8> {
    let n = ckpt.len() - 8;
    let sum = carve_io::fnv1a64(&ckpt[..n]);
    ckpt[n..].copy_from_slice(&sum.to_le_bytes());
    ckpt
}

fn u64_at(b: &[u8], at: usize) -> usize {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize
}

/// A DEM run stopped twice and resumed, and one stopped by Ctrl-C (SIGINT to the child
/// process) and resumed, write the uninterrupted run's files byte for byte (summary.json's
/// `wall_s` aside): timeseries.csv, summary.json and the groove outputs, which read the
/// bed's released positions and placement. A damaged DEM checkpoint is refused, naming
/// the file and the field; a blow-up after a resume names the checkpoint.
#[test]
fn dem_run_stopped_interrupted_and_resumed_is_byte_identical() {
    let dir = temp("dem");
    // 1,500 steps of riding at 10 us after the board is put down on the bed.
    let scenario = short_dem(&dir, "0.015");
    let whole = dir.join("whole");
    ok(&carve(&scenario, &whole, &["--checkpoint-every", "0"]));
    assert!(whole.join("groove.json").exists());

    let parts = dir.join("parts");
    let err = ok(&carve(&scenario, &parts, &["--stop-after-steps", "400"]));
    assert!(err.contains("--resume"), "says how to resume: {err}");
    let ckpt = parts.join("checkpoint.bin");
    let good = std::fs::read(&ckpt).unwrap();
    assert!(!parts.join("timeseries.csv").exists());
    assert!(!parts.join("groove.json").exists());
    ok(&carve(
        &scenario,
        &parts,
        &["--resume", "--stop-after-steps", "1100"],
    ));
    let err = ok(&carve(&scenario, &parts, &["--resume"]));
    assert!(err.contains("resuming"), "{err}");
    assert!(!ckpt.exists(), "a completed run removes its checkpoint");
    assert_same_outputs(&whole, &parts, "stopped twice and resumed");

    // Damaged DEM checkpoints (the step-400 one), each refused naming the file and the
    // field; nothing is written. The snow section starts after the magic, version,
    // scenario hash, wall time, kind and length (37 bytes); in it the bed's magic and
    // version (12), the solver state's length (8) and bytes, then the released positions.
    let snow = 37;
    assert_eq!(good[snow - 9], 1, "snow kind DEM");
    let dem_len = u64_at(&good, snow + 12);
    let released = snow + 20 + dem_len;
    let mut in_solver = good.clone();
    in_solver[snow + 20 + 28 + 100] ^= 0x04;
    let mut nan = good.clone();
    let at = released + 8 + 24 * 5 + 16;
    nan[at..at + 8].copy_from_slice(&f64::NAN.to_bits().to_le_bytes());
    let mut flipped = good.clone();
    flipped[released + 50] ^= 0x01;
    for (bytes, want) in [
        (
            resealed(in_solver),
            &["field `snow`", "field `dem_state`", "checksum"][..],
        ),
        (
            resealed(nan),
            &["field `snow`", "field `released[5]`", "not finite"][..],
        ),
        (flipped, &["field `checksum`"][..]),
    ] {
        std::fs::write(&ckpt, &bytes).unwrap();
        let o = carve(&scenario, &parts, &["--resume"]);
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("checkpoint.bin: damaged checkpoint"), "{err}");
        for w in want {
            assert!(err.contains(w), "wants {w}: {err}");
        }
    }
    // A checkpoint that reads well but puts the board 10 mm into the bed (the run loop's
    // board state, after the snow section: its version, step, then the origin's x, y,
    // z): the bed blows up on the first step, and the error names the checkpoint it
    // resumed from as the last good one.
    let run = snow + u64_at(&good, snow - 8) + 8;
    let z_at = run + 8 + 8 + 16;
    let z = f64::from_le_bytes(good[z_at..z_at + 8].try_into().unwrap());
    let mut sunk = good.clone();
    sunk[z_at..z_at + 8].copy_from_slice(&(z - 0.01).to_le_bytes());
    std::fs::write(&ckpt, resealed(sunk)).unwrap();
    let o = carve(&scenario, &parts, &["--resume"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("blew up")
            && err.contains(&format!("last good checkpoint: {}", ckpt.display())),
        "{err}"
    );
    std::fs::remove_file(&ckpt).unwrap();

    // Ctrl-C: once the run says Ctrl-C writes a checkpoint, SIGINT stops it after the
    // current step with one, and it exits with 130 and the command that resumes it.
    let int = dir.join("interrupted");
    let mut child = Command::new(env!("CARGO_BIN_EXE_carve"))
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            int.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        let n = std::io::BufRead::read_line(&mut stderr, &mut line).unwrap();
        assert!(
            n > 0,
            "the run ended before it said Ctrl-C would stop it: {seen}"
        );
        seen += &line;
        if line.contains("Ctrl-C stops after the current step") {
            break;
        }
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    std::io::Read::read_to_string(&mut stderr, &mut seen).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{seen}");
    assert!(seen.contains("interrupted after step"), "{seen}");
    let resume = format!(
        "continue with: carve run {} --out {} --resume",
        scenario.display(),
        int.display()
    );
    assert!(seen.contains(&resume), "{seen}");
    assert!(int.join("checkpoint.bin").exists(), "{seen}");
    assert!(!int.join("timeseries.csv").exists(), "{seen}");
    ok(&carve(&scenario, &int, &["--resume"]));
    assert_same_outputs(&whole, &int, "interrupted by Ctrl-C and resumed");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Measurement, in the long suite (`cargo test -p carve --test run_resume -- --ignored
/// --nocapture` prints it): the size and write time of the DEM quick bed's solver state
/// (`carve_dem::DemState`) and of the whole bed state a DEM checkpoint holds besides the
/// run loop's (`carve_bed::DemSnow::save`: the solver state, the released positions, the
/// placement) after 20 ms of riding, with the board's contact histories in it.
#[test]
#[ignore]
fn dem_quick_state_size_and_write_time() {
    let dir = temp("dem-cost");
    let path = short_dem(&dir, "0.02");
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
    let particles = dem.world().particles().len();
    // What the figures are of: the file holds the whole state (a position, a velocity and
    // an angular velocity of 24 bytes each per particle at least) and reads back as it was.
    assert!(
        bytes as usize > 72 * particles,
        "a state file of {bytes} bytes for {particles} particles"
    );
    assert!(
        carve_dem::DemState::read(&file).unwrap() == state,
        "the state file does not read back as the state it was written from"
    );
    let t2 = std::time::Instant::now();
    let saved = dem.save();
    let save_s = t2.elapsed().as_secs_f64();
    let t3 = std::time::Instant::now();
    carve_io::write_atomic(dir.join("bed-state.bin"), &saved).unwrap();
    let save_write_s = t3.elapsed().as_secs_f64();
    eprintln!(
        "DEM quick bed after {} steps: {} particles, solver state {bytes} bytes, taken in \
         {snap_s:.4} s, written (atomic, synced) in {write_s:.4} s; bed state {} bytes, \
         taken and encoded in {save_s:.4} s, written in {save_write_s:.4} s",
        r.steps,
        particles,
        saved.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The reduced DEM scenario on a coarser bed for a run past the 0.8 s report step: the
/// same 0.4 × 1.4 m slope with 10 mm particles instead of 7 mm (1,550 instead of 3,155,
/// the same cover), a 20 mm contact mesh and a step of 2e-5 s (the particle–particle
/// limit grows with √m): a 0.805 s run in a third of the time. Its bed is settled in
/// `dir`.
fn coarse_dem(dir: &Path, duration: &str) -> PathBuf {
    let p = short_dem(dir, duration);
    let mut text = std::fs::read_to_string(&p).unwrap();
    for (from, to) in [
        ("particles: 3155", "particles: 1550"),
        ("radius_m: 0.007", "radius_m: 0.01"),
        ("mass_kg: 0.00011", "mass_kg: 0.000321"),
        ("contact_mesh_m: 0.01", "contact_mesh_m: 0.02"),
        ("time_step_s: 1e-5", "time_step_s: 2e-5"),
    ] {
        assert!(text.contains(from), "{from} not in the quick DEM scenario");
        text = text.replace(from, to);
    }
    let beds = dir.join("beds");
    text = text.replace(
        "settle_max_s: 4.0,",
        &format!(
            "settle_max_s: 4.0,\n            cache_dir: {:?},",
            beds.display().to_string()
        ),
    );
    std::fs::write(&p, text).unwrap();
    p
}

/// Run by hand (`cargo test -p carve --test run_resume -- --ignored --nocapture`; two
/// DEM runs of 0.805 s on the coarser reduced bed): the DEM bed run past the 0.8 s
/// report step, stopped before it and after it and resumed each time, writes the
/// uninterrupted run's files byte for byte (the `*_at_0_8` values of summary.json come
/// from the sample saved in the checkpoint).
#[test]
#[ignore]
fn dem_run_resumed_past_the_report_step_is_byte_identical() {
    let dir = temp("dem-report");
    let scenario = coarse_dem(&dir, "0.805");
    let whole = dir.join("whole");
    ok(&carve(&scenario, &whole, &["--checkpoint-every", "0"]));
    let text = std::fs::read_to_string(whole.join("summary.json")).unwrap();
    assert!(!text.contains("\"x_at_0_8_m\": null"), "{text}");
    let parts = dir.join("parts");
    // Steps of 2e-5 s: stopped at 0.4 s, then at 0.802 s.
    ok(&carve(&scenario, &parts, &["--stop-after-steps", "20000"]));
    ok(&carve(
        &scenario,
        &parts,
        &["--resume", "--stop-after-steps", "40100"],
    ));
    ok(&carve(&scenario, &parts, &["--resume"]));
    assert_same_outputs(&whole, &parts, "stopped before and after 0.8 s, resumed");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Kill times drawn from a seed: the instants differ from step to step of a run (and from
/// machine to machine, since they are wall time), the schedule itself is reproducible.
struct Lcg(u64);

impl Lcg {
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn modified(p: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(p).ok()?.modified().ok()
}

/// Runs `scenario` into `out` with a checkpoint every `every` seconds of wall time,
/// `kills` times killed outright (SIGKILL: no handler runs, a checkpoint may be cut in
/// the middle of its write) and started again with `--resume`, then lets the last start
/// finish. Each kill comes a random time (up to `2 × every`, from `rng`) after the
/// process has written a checkpoint of its own, so every start makes progress. After
/// every kill, each file under a final name must be whole: byte for byte the
/// uninterrupted run's (`whole`), or absent. Returns the steps the runs were resumed at
/// (from the resume line), which differ from kill to kill.
fn killed_and_resumed(
    scenario: &Path,
    out: &Path,
    whole: &Path,
    every: &str,
    kills: usize,
    rng: &mut Lcg,
) -> Vec<String> {
    let ckpt = out.join("checkpoint.bin");
    let finals = outputs(whole);
    let mut resumed_at = Vec::new();
    let start = |resume: bool| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_carve"));
        cmd.arg("run")
            .arg(scenario)
            .arg("--out")
            .arg(out)
            .args(["--checkpoint-every", every])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped());
        if resume {
            cmd.arg("--resume");
        }
        cmd.spawn().unwrap()
    };
    let every_s: f64 = every.parse().unwrap();
    for k in 0..kills {
        if k > 0 && !ckpt.exists() {
            break; // killed after it finished and removed its checkpoint
        }
        let before = modified(&ckpt);
        let mut child = start(k > 0);
        // Wait for a checkpoint written by this process, then a random while longer.
        let t0 = std::time::Instant::now();
        while modified(&ckpt) == before {
            assert!(
                child.try_wait().unwrap().is_none(),
                "kill {k}: the run ended before it wrote a checkpoint"
            );
            assert!(
                t0.elapsed().as_secs() < 50,
                "kill {k}: no checkpoint in 50 s"
            );
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        std::thread::sleep(std::time::Duration::from_secs_f64(
            2.0 * every_s * rng.unit(),
        ));
        if child.try_wait().unwrap().is_some() {
            break; // it finished first: nothing left to kill
        }
        child.kill().unwrap(); // SIGKILL
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        if let Some(line) = err.lines().find(|l| l.contains("resuming")) {
            resumed_at.push(line.to_string());
        }
        // Whole or absent, never cut: final names only ever receive complete files.
        for (name, bytes) in outputs(out) {
            if carve_io::is_temp_name(&name) || name == "checkpoint.bin" {
                continue;
            }
            let want = finals.iter().find(|f| f.0 == name);
            assert!(
                want.is_some_and(|w| w.1 == bytes),
                "kill {k}: {name} under its final name is not the finished file"
            );
        }
    }
    if ckpt.exists() {
        let o = start(true).wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(o.status.success(), "{err}");
        if let Some(line) = err.lines().find(|l| l.contains("resuming")) {
            resumed_at.push(line.to_string());
        }
    }
    // A killed write can leave its hidden temporary file; it is never an output.
    for e in std::fs::read_dir(out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        if carve_io::is_temp_name(&name) {
            std::fs::remove_file(out.join(&name)).unwrap();
        }
    }
    resumed_at
}

/// An uninterrupted run of the scenario `make` writes into `dir`, then the same run
/// killed `kills` times (checkpoints every `every` s, kill times from `seed`) and
/// resumed: it must be resumed at least twice and end with the same files.
fn kill_case(tag: &str, make: impl Fn(&Path) -> PathBuf, every: &str, kills: usize, seed: u64) {
    let dir = temp(tag);
    let scenario = make(&dir);
    let whole = dir.join("whole");
    ok(&carve(&scenario, &whole, &["--checkpoint-every", "0"]));
    let out = dir.join("killed");
    let resumed = killed_and_resumed(&scenario, &out, &whole, every, kills, &mut Lcg(seed));
    eprintln!("{tag}, resumed: {resumed:#?}");
    assert!(resumed.len() >= 2, "resumed {resumed:?}");
    assert_same_outputs(
        &whole,
        &out,
        &format!("{tag}: killed {kills} times and resumed"),
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn spring_run_killed_at_random_instants_and_resumed_is_byte_identical() {
    kill_case("spring-kill", short_spring, "0.02", 4, 14);
}

#[test]
fn dem_run_killed_at_random_instants_and_resumed_is_byte_identical() {
    // 1,500 steps of riding on the reduced bed after the board is put down on it.
    kill_case("dem-kill", |d| short_dem(d, "0.015"), "0.05", 3, 15);
}

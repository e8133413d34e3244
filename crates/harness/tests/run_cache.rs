//! The validation's run cache on disk: a second validation of the same board takes
//! every forward run from the cache (none simulated) and writes a byte-identical
//! report.md, the same figures, and the same summary.json but for this comparison's
//! own wall time; a scenario changed in one field misses the cache; the key changes
//! with the board file's text and the trial's draw, not with the bed cache folder.

mod common;

use std::path::Path;

use carve_harness::runcache::{run_key, Runs};
use carve_harness::synth::Draw;
use carve_harness::validate::{validate, write_outputs, Options};

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    v.sort();
    v
}

fn without_wall(json: &[u8]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_slice(json).unwrap();
    v.as_object_mut().unwrap().remove("wall_s");
    v
}

#[test]
fn a_second_validation_simulates_nothing_and_writes_the_same_report() {
    let (set, scenarios) = common::r600_set();
    let dir = common::temp("runcache");
    let cache = dir.join("runs");
    let opts = Options {
        recordings: set.parent().unwrap().to_path_buf(),
        scenarios: scenarios.clone(),
        out: dir.join("out"),
        boards: vec!["r600".into()],
        run_cache: Some(cache.clone()),
        ..Options::default()
    };
    let timed = |o: &Options, out: &Path| {
        let t0 = std::time::Instant::now();
        let v = validate(o).unwrap();
        write_outputs(&v, out).unwrap();
        eprintln!(
            "{} simulated, {} from the cache, {:.2} s",
            v.simulated,
            v.from_cache,
            t0.elapsed().as_secs_f64()
        );
        v
    };
    let cold = timed(&opts, &dir.join("cold"));
    // The nominal run and one ensemble run per trial (the set documents its draws).
    assert_eq!((cold.simulated, cold.from_cache), (6, 0));
    let stored = std::fs::read_dir(&cache).unwrap().count();
    assert_eq!(stored, 6, "one cache file per run");
    let warm = timed(&opts, &dir.join("warm"));
    assert_eq!((warm.simulated, warm.from_cache), (0, 6));
    let (a, b) = (files(&dir.join("cold")), files(&dir.join("warm")));
    assert_eq!(
        a.iter().map(|f| &f.0).collect::<Vec<_>>(),
        b.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        if name == "summary.json" {
            assert_eq!(without_wall(x), without_wall(y), "summary.json differs");
        } else {
            assert!(x == y, "{name} differs on the cached re-run");
        }
    }

    // One field of the scenario changed: its runs are other runs.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let text = std::fs::read_to_string(scenarios.join("r600-spring.ron")).unwrap();
    let changed = text.replace("mu_b: 0.122,", "mu_b: 0.123,");
    assert_ne!(changed, text);
    std::fs::write(other.join("r600-spring.ron"), changed).unwrap();
    let moved = Options {
        scenarios: other,
        ..opts.clone()
    };
    let v = timed(&moved, &dir.join("changed"));
    assert_eq!(
        (v.simulated, v.from_cache),
        (6, 0),
        "a changed scenario hit the cache"
    );
    assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 12);
    let _ = std::fs::remove_dir_all(&dir);
}

/// What the key holds, without a run: the board file's text, the draw and every field
/// of the scenario change it; the bed cache folder and the scenario's own file name do
/// not.
#[test]
fn the_key_holds_the_resolved_scenario_and_the_draw() {
    let dir = common::temp("runcache-key");
    let root = common::root();
    let board = root.join("scenarios/boards/r600.ron");
    let board_text = std::fs::read_to_string(&board).unwrap();
    std::fs::write(dir.join("board.ron"), &board_text).unwrap();
    let text = std::fs::read_to_string(root.join("scenarios/paper/r600-spring.ron"))
        .unwrap()
        .replace("\"../boards/r600.ron\"", "\"board.ron\"");
    assert!(text.contains("\"board.ron\""));
    let a = dir.join("a.ron");
    std::fs::write(&a, &text).unwrap();
    let b = dir.join("b.ron");
    std::fs::write(&b, &text).unwrap();
    let k = run_key(&a, None);
    assert_eq!(k, run_key(&b, None), "the file's name is not the run");
    assert!(k.contains("mu_b") && k.contains(board_text.lines().next().unwrap().trim_end()));
    std::fs::write(&b, text.replace("mu_b: 0.122,", "mu_b: 0.1220001,")).unwrap();
    assert_ne!(k, run_key(&b, None), "a scenario field");
    std::fs::write(
        dir.join("board.ron"),
        board_text.replacen("name", "name ", 1),
    )
    .unwrap();
    assert_ne!(k, run_key(&a, None), "the board file's text");
    std::fs::write(dir.join("board.ron"), &board_text).unwrap();
    assert_eq!(k, run_key(&a, None));
    let mut rng = carve_harness::stats::Rng::new(3);
    let d = Draw::new(&mut rng, &Default::default(), &Default::default());
    let mut e = d;
    e.ballast_deg += 1e-12;
    assert_ne!(run_key(&a, Some(&d)), k);
    assert_ne!(run_key(&a, Some(&d)), run_key(&a, Some(&e)), "the draw");

    // A DEM scenario: the bed cache folder changes where the bed is found, not which;
    // the material file's text is in the key.
    let dem = std::fs::read_to_string(root.join("scenarios/paper/r600-dem-quick.ron"))
        .unwrap()
        .replace("\"../boards/r600.ron\"", "\"board.ron\"")
        .replace(
            "contact_mesh_m: 0.01,",
            "contact_mesh_m: 0.01, material: Some(\"snow.ron\"),",
        );
    let snow = std::fs::read_to_string(root.join("scenarios/calibrated/snow.ron")).unwrap();
    std::fs::write(dir.join("snow.ron"), &snow).unwrap();
    let p = dir.join("dem.ron");
    std::fs::write(&p, &dem).unwrap();
    let kd = run_key(&p, None);
    carve_scenario::load(&p).unwrap();
    let q = dir.join("dem2.ron");
    let elsewhere = dem.replace(
        "max_overlap_ratio: 0.6,",
        "max_overlap_ratio: 0.6, cache_dir: \"/elsewhere\",",
    );
    assert_ne!(elsewhere, dem);
    std::fs::write(&q, elsewhere).unwrap();
    carve_scenario::load(&q).unwrap();
    assert_eq!(kd, run_key(&q, None), "the bed cache folder");
    std::fs::write(dir.join("snow.ron"), format!("// edited\n{snow}")).unwrap();
    assert_ne!(kd, run_key(&p, None), "the material file's text");
    assert!(Runs::new(None).path_for(&p, None).is_none());
    let _ = std::fs::remove_dir_all(&dir);
}

//! Shared test fixtures: short (0.85 s) copies of the shipped truth and paper
//! scenarios, and one synthetic R600 set made once per test binary.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The repository root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh temporary folder.
pub fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("carve-harness-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `src` with the run shortened to 0.85 s and the board path made absolute, written
/// into `dir`.
pub fn short_copy(src: &Path, dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(src).unwrap();
    let boards = root().join("scenarios/boards");
    let text = text
        .replace("duration_s: 1.2,", "duration_s: 0.85,")
        .replace("\"../boards/", &format!("\"{}/", boards.display()));
    assert!(text.contains("duration_s: 0.85,"));
    let p = dir.join(src.file_name().unwrap());
    std::fs::write(&p, text).unwrap();
    p
}

/// Seed of the shared synthetic set.
pub const SEED: u64 = 1;

/// The shared five-trial R600 set (short truth scenario, seed [`SEED`]) and the folder
/// holding the short scenarios.
pub fn r600_set() -> &'static (PathBuf, PathBuf) {
    static SET: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    SET.get_or_init(|| {
        let dir = temp("fixture");
        let truth = short_copy(&root().join("scenarios/truth/r600-spring-truth.ron"), &dir);
        for b in ["r600", "r1000", "rst"] {
            short_copy(
                &root().join(format!("scenarios/paper/{b}-spring.ron")),
                &dir,
            );
        }
        let set = dir.join("recordings").join("r600");
        std::fs::create_dir_all(&set).unwrap();
        carve_harness::synthesise(&truth, 5, SEED, &set).unwrap();
        (set, dir)
    })
}

/// The shipped linear spring scenarios of `keys`, copied into `dir` with their board
/// paths made absolute (a scenarios folder without DEM scenarios: validation then runs
/// the spring model alone).
pub fn spring_scenarios(dir: &Path, keys: &[&str]) {
    for key in keys {
        let src = root().join(format!("scenarios/paper/{key}-spring.ron"));
        let text = std::fs::read_to_string(&src).unwrap().replace(
            "\"../boards/",
            &format!("\"{}/", root().join("scenarios/boards").display()),
        );
        std::fs::write(dir.join(format!("{key}-spring.ron")), text).unwrap();
    }
}

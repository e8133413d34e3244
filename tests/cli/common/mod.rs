//! Helpers shared by the command tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The checkout (the shipped scenarios, boards and recordings).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh, empty temporary folder for the test named `name` (the process id keeps
/// test binaries running at once apart).
pub fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("carve-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A copy of the shipped scenario `scenarios/paper/<name>`, written to `dir/<file>`, that
/// runs `duration` seconds instead of its shipped `shipped_duration` (both as written in
/// the file), with its board path made absolute so that the copy runs from `dir`.
pub fn shipped_copy(
    dir: &Path,
    name: &str,
    shipped_duration: &str,
    duration: &str,
    file: &str,
) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenarios/paper").join(name)).unwrap();
    let boards = std::fs::canonicalize(root().join("scenarios/boards")).unwrap();
    let (from, to) = (
        format!("duration_s: {shipped_duration}"),
        format!("duration_s: {duration}"),
    );
    assert!(
        text.contains("\"../boards/") && text.contains(&from),
        "{name}: board path or {from} not found"
    );
    let text = text
        .replace("\"../boards/", &format!("\"{}/", boards.display()))
        .replace(&from, &to);
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    p
}

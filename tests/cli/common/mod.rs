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

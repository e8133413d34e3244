//! Where a job finds what carve ships (scenarios, recordings, calibration files) and
//! where the settled DEM beds are cached, when the command line does not say.
//!
//! - The shipped data root is `$CARVE_HOME` when that is set, else the source checkout
//!   this binary was built from (the folder holding `scenarios/`), else the working
//!   directory. Every default path of `carve validate`, `carve calibrate` and
//!   `carve bench` (`scenarios/paper`, `scenarios/recordings/synthetic-paper`,
//!   `scenarios/calibration/default.ron`, ...) is taken relative to it, so the commands
//!   work from any folder.
//! - The DEM bed cache: a scenario's `cache_dir` (default `.carve/beds`) is taken
//!   relative to the shipped data root when it is relative, so every run of a bed shares
//!   one cache wherever it is started: [`install_cache_root`] makes it the root of every
//!   scenario the process prepares (the `carve` binary and `cargo xtask` call it first),
//!   [`anchor_cache`] does it for a scenario a job reads itself.

use std::path::{Path, PathBuf};

/// The environment variable that overrides the shipped data root.
pub const HOME_VAR: &str = "CARVE_HOME";

/// The shipped data root (see the module's documentation).
pub fn root() -> PathBuf {
    if let Some(home) = std::env::var_os(HOME_VAR).filter(|h| !h.is_empty()) {
        return PathBuf::from(home);
    }
    // crates/jobs -> the workspace root.
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    if built.join("scenarios").is_dir() {
        return std::fs::canonicalize(&built).unwrap_or(built);
    }
    PathBuf::from(".")
}

/// A shipped file or folder, `rel` relative to the shipped data root.
pub fn shipped(rel: impl AsRef<Path>) -> PathBuf {
    root().join(rel)
}

/// Makes the data root the folder that every DEM scenario this process prepares takes a
/// relative bed cache folder from ([`carve_scenario::set_bed_cache_root`]), so that
/// `carve validate`, `calibrate`, `diagnose`, `synth` and `sweep` find the beds `carve
/// run` finds, from any working directory.
pub fn install_cache_root() {
    carve_scenario::set_bed_cache_root(root());
}

/// Makes a DEM scenario's relative bed cache folder relative to the shipped data root
/// (an absolute one is kept; a linear spring scenario is left alone). The cache key
/// does not include the folder, so this changes where the bed is found, never which.
pub fn anchor_cache(scenario: &mut carve_scenario::Scenario) {
    if let carve_scenario::SnowModel::Dem { bed, .. } = &mut scenario.snow {
        if Path::new(&bed.cache_dir).is_relative() {
            bed.cache_dir = root().join(&bed.cache_dir).display().to_string();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_root_holds_the_shipped_scenarios() {
        // Run from the crate's folder (cargo test's working directory), the root is
        // still the checkout, not crates/jobs.
        assert!(shipped("scenarios/paper/r600-spring.ron").is_file());
        assert!(!root().ends_with("jobs"));
    }

    #[test]
    fn a_relative_cache_is_anchored_and_an_absolute_one_kept() {
        let path = shipped("scenarios/paper/r600-dem-quick.ron");
        let mut sc = carve_scenario::load(&path).unwrap();
        anchor_cache(&mut sc);
        let carve_scenario::SnowModel::Dem { bed, .. } = &sc.snow else {
            panic!("not a DEM scenario");
        };
        assert_eq!(
            PathBuf::from(&bed.cache_dir),
            root().join(".carve/beds"),
            "a relative cache folder is taken from the data root"
        );
        let mut sc2 = sc.clone();
        anchor_cache(&mut sc2);
        let carve_scenario::SnowModel::Dem { bed: bed2, .. } = &sc2.snow else {
            panic!("not a DEM scenario");
        };
        assert_eq!(bed2.cache_dir, bed.cache_dir, "an absolute folder is kept");
    }
}

//! What `carve` and `cargo xtask` do first: the data root becomes the folder every
//! prepared DEM scenario takes a relative bed cache folder from. (Its own test binary:
//! the root is set once per process.)

#[test]
fn the_binaries_make_the_data_root_the_bed_cache_root() {
    carve_jobs::paths::install_cache_root();
    assert_eq!(
        carve_scenario::bed_cache_root(),
        carve_jobs::paths::root(),
        "validate, calibrate, diagnose and synth find the beds `carve run` finds"
    );
    assert!(carve_jobs::paths::root().join("scenarios/paper").is_dir());
}

//! The bed cache root of a process that never sets it (a library user). (Its own test
//! binary: the root is set once per process.)

use std::path::Path;

#[test]
fn without_a_root_the_working_directory_and_it_is_set_at_most_once() {
    assert_eq!(carve_scenario::bed_cache_root(), Path::new("."));
    // Once read, it cannot change: a process never prepares under two roots.
    assert!(!carve_scenario::set_bed_cache_root("/elsewhere".into()));
    assert_eq!(carve_scenario::bed_cache_root(), Path::new("."));
}

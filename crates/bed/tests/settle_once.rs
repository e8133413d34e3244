//! Two threads that need the same bed at once settle it once: the second waits for the
//! first's cache file and reads it (`carve_bed::bed_counts`). Alone in its test binary,
//! because the counts are process-wide.

mod common;

use carve_bed::{bed_counts, settled_state, BedSpec, Layout, SlopeGeometry};
use common::{quiet, temp_dir};

#[test]
fn parallel_requests_for_one_bed_settle_it_once() {
    // A small monolayer: 300 particles on a 0.2 × 0.4 m slope.
    let spec = BedSpec {
        particles: 300,
        layout: Layout::HexMonolayer,
        ..BedSpec::default()
    };
    let geom = SlopeGeometry {
        angle_deg: 23.0,
        width_m: 0.2,
        length_m: 0.4,
        start_from_top_m: 0.1,
    };
    let dir = temp_dir("settle-once");
    let g = geom.gravity();
    let before = bed_counts();
    let states: Vec<_> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..3)
            .map(|_| s.spawn(|| settled_state(&spec, &geom, g, &dir, &mut quiet).unwrap().0))
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let after = bed_counts();
    assert_eq!(after.settled - before.settled, 1, "settled once");
    assert_eq!(
        after.from_cache - before.from_cache,
        2,
        "the others read it"
    );
    assert!(states.windows(2).all(|w| w[0] == w[1]));
    // Another bed (other particle friction) is its own settle.
    let c = spec.particle_contact;
    let other = BedSpec {
        particle_contact: c
            .with_mu_static(c.mu_static + 0.05)
            .with_mu_dynamic(c.mu_dynamic + 0.05),
        ..spec.clone()
    };
    settled_state(&other, &geom, g, &dir, &mut quiet).unwrap();
    assert_eq!(bed_counts().settled - before.settled, 2);
    let files = std::fs::read_dir(dir.join(&spec.cache_dir))
        .unwrap()
        .count();
    assert_eq!(files, 2, "one file per bed");
}

//! Runs on rayon's workers that need the same uncached bed at once (the parallel
//! candidates of a diagnosis, the points of a sweep) settle it once, and all finish. The
//! settle runs off the callers' pool (`off_the_pools` in `src/build.rs`), so a worker
//! holding the bed's lock never takes up, while it waits inside the settle's parallel
//! loops, another run that needs the same lock; that interleaving needs an idle worker at
//! the right instant and is not reproduced on demand here, so the timeout below guards
//! rather than proves it. Alone in its test binary, because the bed counts are
//! process-wide.

mod common;

use std::sync::mpsc;
use std::time::Duration;

use carve_bed::{bed_counts, settled_state, BedSpec, Layout, SlopeGeometry};
use common::{quiet, temp_dir};
use rayon::prelude::*;

#[test]
fn parallel_runs_on_one_pool_settle_a_bed_once() {
    let spec = BedSpec {
        particles: 3000,
        layout: Layout::HexMonolayer,
        // Every particle integrated at every step: the settle's parallel loops split
        // into many jobs for idle workers to steal.
        sleep: carve_bed::BedSpec::default().sleep.with_enabled(false),
        ..BedSpec::default()
    };
    let geom = SlopeGeometry {
        angle_deg: 23.0,
        width_m: 0.5,
        length_m: 1.15,
        start_from_top_m: 0.1,
    };
    let dir = temp_dir("settle-on-rayon");
    let g = geom.gravity();
    let before = bed_counts();
    let (tx, rx) = mpsc::channel();
    let (spec2, geom2, dir2) = (spec.clone(), geom.clone(), dir.clone());
    std::thread::spawn(move || {
        // More workers than the two cores, so that idle ones steal the settle's work and
        // the lock holder goes looking for more.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap();
        let states: Vec<_> = pool.install(|| {
            (0..12)
                .into_par_iter()
                .map(|_| {
                    settled_state(&spec2, &geom2, g, &dir2, &mut quiet)
                        .unwrap()
                        .0
                })
                .collect()
        });
        let _ = tx.send(states);
    });
    let states = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("twelve runs needing one bed did not finish within 120 s: deadlocked");
    let after = bed_counts();
    assert_eq!(after.settled - before.settled, 1, "settled once");
    assert_eq!(
        after.from_cache - before.from_cache,
        11,
        "the others read it"
    );
    assert!(states.windows(2).all(|w| w[0] == w[1]));
}

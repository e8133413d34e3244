//! The proof on a reduced DEM bed: a
//! board–particle friction set wrong is concealed in the truth; diagnose, given the base
//! DEM scenario and the recordings, must find it, recover it and shrink the error. The
//! bed is 2,000 Table 2 particles on a 0.4 × 0.9 m strip and the runs last 0.4 s (each
//! about 10 s on this machine), so the candidates are limited to two.

mod common;

use carve_diagnose::{Effect, Options};
use carve_scenario::SnowModel;
use common::*;

#[test]
fn friction_set_wrong_is_found_on_a_reduced_dem_bed() {
    let dir = temp("dem");
    let mut base =
        carve_scenario::load(&root().join("scenarios/paper/r600-dem-quick.ron")).unwrap();
    let truth_rig =
        carve_scenario::load(&root().join("scenarios/truth/r600-spring-truth.ron")).unwrap();
    base.board = coarse_board(&dir);
    base.slope.width_m = 0.4;
    base.slope.length_m = 0.9;
    base.slope.start_from_top_m = 0.27;
    base.duration_s = 0.4;
    base.sensor = truth_rig.sensor.clone();
    base.scatter = truth_rig.scatter.clone();
    let SnowModel::Dem { bed, .. } = &mut base.snow else {
        panic!("a DEM scenario")
    };
    bed.particles = 2_000;
    // The monolayer on a friction plane: this proves the diagnosis machinery on a DEM
    // bed whose response is smooth in the friction; the shipped carving reading is a
    // random poured bed whose runs depend on the packing (docs/bed-study.md).
    bed.layout = carve_bed::Layout::HexMonolayer;
    bed.base = carve_bed::Base::FrictionPlane { mu: 0.5 };
    bed.settle_max_s = 0.5;
    bed.max_overlap_ratio = 0.2;
    // One settled bed for every run of the test, outside the source tree.
    bed.cache_dir = dir.join("beds").display().to_string();
    let mut truth = base.clone();
    let SnowModel::Dem { board_contact, .. } = &mut truth.snow else {
        unreachable!()
    };
    board_contact.mu_static += 0.03;
    board_contact.mu_dynamic += 0.03;
    let (b, set) = case("dem", &dir, &truth, &base, 4, 5);
    let mut opts = Options::new(&b, &set);
    opts.effects = vec![Effect::Friction, Effect::Drag];
    opts.pairs_from_top = 1;
    opts.max_iterations = 3;
    let d = carve_diagnose::diagnose(&opts, &mut |l| eprintln!("{l}")).expect("diagnose");
    assert_eq!(d.model, "dem");
    assert_found(&d, Effect::Friction, 0.03, 0.2, 3.0);
}

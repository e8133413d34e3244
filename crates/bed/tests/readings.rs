//! The bed's readings on small slopes (so CI stays fast): each builds, settles and is
//! cached under its own key; a poured bed is the same bits from its seed whatever the
//! thread count; a poured bed yields under a pressed board where the monolayer does not;
//! what cannot hold or fit is refused before any work.

mod common;

use carve_bed::{settled_state, Base, BedSpec, Layout, Origin, SlopeGeometry};
use carve_dem::{ContactParams, Mobility};
use carve_ride::{Hold, Pose, Snow};
use common::{quiet, r600_on, run_config, temp_dir};
use glam::{DQuat, DVec3};

/// A 0.2 m × 0.6 m piece of the paper's slope (room for the 0.5 m board) at the paper's
/// density (22,821 particles on 1.5 m × 2.7 m): 676 particles.
fn small(layout: Layout, base: Base) -> (BedSpec, SlopeGeometry) {
    let spec = BedSpec {
        particles: 676,
        layout,
        base,
        settle_max_s: 4.0,
        ..BedSpec::default()
    };
    let geom = SlopeGeometry {
        angle_deg: 23.0,
        width_m: 0.2,
        length_m: 0.6,
        start_from_top_m: 0.3,
    };
    (spec, geom)
}

/// A 0.2 m × 0.3 m piece at the paper's density, for tests without a board: 338 particles.
fn tiny(layout: Layout, base: Base) -> (BedSpec, SlopeGeometry) {
    let (mut spec, mut geom) = small(layout, base);
    spec.particles = 338;
    geom.length_m = 0.3;
    geom.start_from_top_m = 0.15;
    (spec, geom)
}

const PLANE: Base = Base::FrictionPlane { mu: 0.5 };
const ROUGH: Base = Base::RoughParticles { mu: 0.5 };

/// Highest particle centre above the lowest mobile layer, in radii: 0 for one layer.
fn layers_above_first(z: &[f64], r: f64) -> f64 {
    let lo = z.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (hi - lo) / r
}

#[test]
fn every_reading_settles_is_cached_under_its_own_key_and_reloads_the_same() {
    let dir = temp_dir("cache");
    let readings = [
        (Layout::Poured { seed: 3 }, ROUGH),
        (
            Layout::Strip {
                width_m: 0.1,
                seed: 3,
            },
            PLANE,
        ),
    ];
    let mut keys = Vec::new();
    for (layout, base) in readings {
        let (spec, geom) = tiny(layout, base);
        let g = geom.gravity();
        let (state, origin) = settled_state(&spec, &geom, g, &dir, &mut quiet).unwrap();
        assert!(matches!(origin, Origin::Built { .. }), "{origin:?}");
        let total = carve_bed::total_particles(&spec, &geom);
        assert_eq!(state.position.len(), total);
        let mobile = &state.position[..spec.particles];
        // At rest on the slope, within its walls, nothing below the base.
        let hw = layout.half_width(geom.width_m);
        for p in mobile {
            assert!(p.y.abs() <= hw, "{layout:?}: particle at y = {}", p.y);
            assert!(p.z > -2.0 * spec.radius_m, "{layout:?}: below the base");
        }
        assert!(state.asleep[..spec.particles].iter().all(|&s| s));
        // Poured beds are not a single layer: some particles lie on others.
        let z: Vec<f64> = mobile.iter().map(|p| p.z).collect();
        assert!(
            layers_above_first(&z, spec.radius_m) > 1.0,
            "{layout:?} {base:?}: a second layer"
        );
        let (again, origin) = settled_state(&spec, &geom, g, &dir, &mut quiet).unwrap();
        assert!(matches!(origin, Origin::Cached { .. }), "{origin:?}");
        assert_eq!(again, state);
        keys.push(carve_bed::key(&spec, &geom, g));
    }
    keys.sort_unstable();
    keys.dedup();
    assert_eq!(keys.len(), readings.len(), "one cache key per reading");
}

#[test]
fn a_rough_base_is_fixed_particles_under_the_whole_bed() {
    let (spec, geom) = small(Layout::Poured { seed: 1 }, ROUGH);
    let (world, _) = carve_bed::laid_world(
        &spec,
        &geom,
        geom.gravity(),
        1e-5,
        ContactParams::paper_board(),
        vec![],
    )
    .unwrap();
    let p = world.particles();
    let fixed: Vec<usize> = (0..p.len())
        .filter(|&i| p.mobility[i] == Mobility::Fixed)
        .collect();
    assert_eq!(fixed.len(), p.len() - spec.particles);
    // Mobile particles first (their indices do not depend on the base), fixed after.
    assert!(fixed.iter().all(|&i| i >= spec.particles));
    // A touching layer: about one sphere per 2√3 r² of the slope.
    let cell = 2.0 * 3f64.sqrt() * spec.radius_m.powi(2);
    let expect = geom.width_m * geom.length_m / cell;
    let n = fixed.len() as f64;
    assert!(
        n > 0.85 * expect && n <= expect,
        "{n} fixed for {expect:.0}"
    );
}

#[test]
fn a_poured_bed_is_the_same_bits_from_its_seed_whatever_the_thread_count() {
    let (spec, geom) = tiny(Layout::Poured { seed: 9 }, ROUGH);
    let g = geom.gravity();
    let build = |threads: usize, spec: &BedSpec, name: &str| {
        let dir = temp_dir(name);
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| settled_state(spec, &geom, g, &dir, &mut quiet).unwrap().0)
    };
    let one = build(1, &spec, "seed-1t");
    let two = build(2, &spec, "seed-2t");
    let bits = |s: &carve_dem::WorldState| -> Vec<u64> {
        s.position
            .iter()
            .flat_map(|p| p.to_array())
            .map(f64::to_bits)
            .collect()
    };
    assert_eq!(bits(&one), bits(&two), "1 and 2 threads");
    let other = BedSpec {
        layout: Layout::Poured { seed: 10 },
        ..spec.clone()
    };
    assert_ne!(bits(&build(2, &other, "seed-other")), bits(&one));
}

/// Lowers R600 onto the bed and returns how far it sank (m) after first touching it.
fn sink_under_board(layout: Layout, base: Base, name: &str) -> f64 {
    let (mut spec, geom) = small(layout, base);
    if layout == Layout::HexMonolayer {
        // 636 fit in one layer on this piece of slope (the edges cost a row).
        spec.particles = 620;
    }
    let (mut snow, body) = r600_on(&spec, &geom, name);
    let g = geom.gravity();
    let requested = Pose {
        origin: DVec3::new(0.0, 0.0, 0.0),
        orientation: DQuat::IDENTITY,
    };
    snow.settle(&body, g, requested, Hold::Free).unwrap();
    snow.placement_sink_m()
}

#[test]
fn a_poured_bed_yields_under_the_board_where_the_monolayer_does_not() {
    let mono = sink_under_board(Layout::HexMonolayer, PLANE, "sink-mono");
    let poured = sink_under_board(Layout::Poured { seed: 1 }, ROUGH, "sink-poured");
    eprintln!("sinkage under R600: monolayer {mono:e} m, poured on a rough base {poured:e} m");
    // The monolayer only compresses its contacts (a few µm); the poured bed's particles
    // above the voids give way (millimetres).
    assert!(mono < 2e-5, "monolayer sinks {mono:e} m");
    assert!(
        poured > 50.0 * mono.max(1e-6),
        "poured {poured:e} m vs monolayer {mono:e} m"
    );
    assert!(poured > 5e-4, "poured sinks {poured:e} m");
}

#[test]
fn beds_that_cannot_hold_or_fit_are_refused_before_any_work() {
    let dir = temp_dir("refuse");
    let (spec, geom) = small(Layout::Poured { seed: 1 }, Base::FrictionPlane { mu: 0.3 });
    let g = geom.gravity();
    let e = settled_state(&spec, &geom, g, &dir, &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(e.contains("base.mu") && e.contains("0.424"), "{e}");
    assert!(e.contains("RoughParticles"), "names the alternative: {e}");
    let (spec, geom) = small(
        Layout::Strip {
            width_m: 0.02,
            seed: 1,
        },
        PLANE,
    );
    let e = settled_state(&spec, &geom, g, &dir, &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("layout.width_m") && e.contains("at least"),
        "{e}"
    );
    let (mut spec, geom) = small(
        Layout::Strip {
            width_m: 0.05,
            seed: 1,
        },
        PLANE,
    );
    spec.particles = 20_000;
    spec.settle_max_s = 1.0;
    let e = settled_state(&spec, &geom, g, &dir, &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("pour from a cloud") && e.contains("settle_max_s"),
        "{e}"
    );
    assert!(
        std::fs::read_dir(&dir).unwrap().next().is_none(),
        "nothing written"
    );
}

/// R600 released on the bed for `duration` s: (distance down the fall line, m; groove
/// depth, m; particles moved by more than 1 mm).
fn slide(layout: Layout, base: Base, duration: f64, name: &str) -> (f64, f64, usize) {
    let (mut spec, geom) = small(layout, base);
    if layout == Layout::HexMonolayer {
        spec.particles = 620;
    }
    spec.max_overlap_ratio = 0.6;
    let (mut snow, body) = r600_on(&spec, &geom, name);
    let start = carve_ride::StartState {
        pose: Pose {
            origin: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
        },
        velocity: DVec3::ZERO,
        angular_velocity: DVec3::ZERO,
        settle: true,
        hold: carve_ride::Hold::Free,
    };
    let cfg = run_config(&geom, duration, duration);
    let r = carve_ride::run(&body, &mut snow, &start, &cfg, &mut |_| {}).unwrap();
    let path: Vec<(f64, f64)> = r
        .samples
        .iter()
        .map(|s| (s.state.origin.x, s.state.origin.y))
        .collect();
    let p = snow.world().particles();
    let s = carve_bed::groove::summarize(
        snow.released_positions(),
        &p.position,
        &p.radius,
        &path,
        -0.014,
    );
    let x = r.samples.last().unwrap().state.origin.x - r.samples[0].state.origin.x;
    (x, s.groove_depth_m, s.moved_particles)
}

#[test]
fn on_a_poured_rough_bed_the_board_ploughs_a_groove_where_it_glides_on_the_monolayer() {
    let t = 0.2;
    let (x_mono, d_mono, moved_mono) = slide(Layout::HexMonolayer, PLANE, t, "slide-mono");
    let (x_poured, d_poured, moved_poured) =
        slide(Layout::Poured { seed: 1 }, ROUGH, t, "slide-poured");
    eprintln!(
        "after {t} s: monolayer x = {x_mono:.4} m, groove {d_mono:e} m, {moved_mono} moved; poured x = {x_poured:.4} m, groove {d_poured:e} m, {moved_poured} moved"
    );
    // On the monolayer the board glides at the Coulomb bound of its dynamic friction,
    // g (sin θ − μ_bd cos θ) t²/2, and nothing moves by a millimetre.
    let th = 23f64.to_radians();
    let coulomb = 9.81 * (th.sin() - 0.122 * th.cos()) * t * t / 2.0;
    assert!(
        (x_mono - coulomb).abs() < 0.05 * coulomb,
        "monolayer {x_mono} vs Coulomb {coulomb}"
    );
    assert_eq!(moved_mono, 0);
    // On the poured bed it pushes particles aside and cuts a groove over a millimetre
    // deep (that it then runs slower shows over 0.8 s: docs/bed-study.md).
    assert!(moved_poured > 20, "{moved_poured} moved");
    assert!(d_poured > 1e-3, "groove {d_poured:e} m");
    assert!(
        d_poured > 100.0 * d_mono,
        "groove {d_poured:e} vs {d_mono:e} m"
    );
}

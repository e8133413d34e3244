//! The bed on a reduced slope (so CI stays fast): it settles and stays at rest, is cached
//! and rebuilt when its inputs change, and a board on it sinks, slides and cuts a groove.

mod common;

use carve_bed::{cache, settled_state, BedSpec, DemSnow, Origin, SlopeGeometry};
use carve_dem::ContactParams;
use carve_ride::{run, Hold, Pose, Snow, StartState};
use common::{quiet, r600_on, run_config, temp_dir};
use glam::{DQuat, DVec3};

/// A 0.4 m × 0.9 m strip of the paper's slope with about 2,000 particles.
fn small() -> (BedSpec, SlopeGeometry) {
    let spec = BedSpec {
        particles: 2_000,
        ..BedSpec::default()
    };
    let geom = SlopeGeometry {
        angle_deg: 23.0,
        width_m: 0.4,
        length_m: 0.9,
        start_from_top_m: 0.27,
    };
    (spec, geom)
}

#[test]
fn bed_settles_caches_and_rebuilds_on_changed_inputs() {
    let (spec, geom) = small();
    let dir = temp_dir("cache");
    let g = geom.gravity();
    let (a, origin) = settled_state(&spec, &geom, g, &dir, &mut quiet).unwrap();
    assert!(matches!(origin, Origin::Built { .. }), "{origin:?}");
    assert!(a.asleep.iter().all(|&s| s), "a settled bed sleeps");
    // Same inputs: read back, identical.
    let (b, origin) = settled_state(&spec, &geom, g, &dir, &mut quiet).unwrap();
    assert!(matches!(origin, Origin::Cached { .. }), "{origin:?}");
    assert_eq!(a, b);
    // A changed input builds another bed (a different key and file).
    let other = BedSpec {
        wall_mu: 0.2,
        ..spec.clone()
    };
    assert_ne!(
        carve_bed::key(&spec, &geom, g),
        carve_bed::key(&other, &geom, g)
    );
    let (_, origin) = settled_state(&other, &geom, g, &dir, &mut quiet).unwrap();
    assert!(matches!(origin, Origin::Built { .. }));
    // The cache folder is not part of the key.
    let moved = BedSpec {
        cache_dir: "elsewhere".into(),
        ..spec.clone()
    };
    assert_eq!(
        carve_bed::key(&spec, &geom, g),
        carve_bed::key(&moved, &geom, g)
    );
}

/// Every parameter of the particles, the base and the contact law changes the settled
/// bed, so each must change the key (the diagnosis fits the springs and dashpots each
/// value on its own bed: `docs/diagnosis.md`; frictions that only the ride should see
/// go into `ride_friction`, which the next test covers).
#[test]
fn the_key_changes_with_every_particle_base_and_law_parameter() {
    let (spec, geom) = small();
    let g = geom.gravity();
    let k0 = carve_bed::key(&spec, &geom, g);
    let c = spec.particle_contact;
    let contacts = [
        c.with_k_n(c.k_n * 1.01),
        c.with_k_s(c.k_s * 1.01),
        c.with_eta_n(c.eta_n * 1.01),
        c.with_eta_s(c.eta_s * 1.01),
        c.with_mu_static(c.mu_static + 0.01),
        c.with_mu_dynamic(c.mu_dynamic + 0.01),
        c.with_mu_roll(c.mu_roll * 1.01),
    ];
    for (i, pc) in contacts.into_iter().enumerate() {
        let other = BedSpec {
            particle_contact: pc,
            ..spec.clone()
        };
        assert_ne!(carve_bed::key(&other, &geom, g), k0, "contact field {i}");
    }
    for base in [
        carve_bed::Base::FrictionPlane { mu: 0.51 },
        carve_bed::Base::RoughParticles { mu: 0.5 },
    ] {
        let other = BedSpec {
            base,
            ..spec.clone()
        };
        assert_ne!(carve_bed::key(&other, &geom, g), k0, "{base:?}");
    }
    let mut law = spec.law;
    law.rolling = carve_dem::RollingModel::None;
    let other = BedSpec {
        law,
        ..spec.clone()
    };
    assert_ne!(carve_bed::key(&other, &geom, g), k0, "rolling law");
}

/// Ride frictions act on the bed settled without them: the key, and so the cached bed,
/// is the one of the spec's own frictions; the board's world takes the ride's values
/// for the particles and the base (the walls keep their friction); bad values are refused
/// naming the field.
#[test]
fn ride_frictions_ride_the_settled_bed_and_are_checked() {
    let (mut spec, geom) = small();
    spec.particles = 600;
    let g = geom.gravity();
    let ride = carve_bed::RideFriction {
        mu_static: Some(0.31),
        mu_dynamic: Some(0.3),
        mu_roll: Some(0.5),
        base_mu: Some(0.6),
    };
    let riding = BedSpec {
        ride_friction: Some(ride),
        ..spec.clone()
    };
    assert_eq!(
        carve_bed::key(&spec, &geom, g),
        carve_bed::key(&riding, &geom, g)
    );
    let r = riding.ride_spec();
    assert_eq!(r.ride_friction, None);
    assert_eq!(
        (r.particle_contact.mu_static, r.particle_contact.mu_dynamic),
        (0.31, 0.3)
    );
    assert_eq!(r.particle_contact.mu_roll, 0.5);
    assert_eq!(r.base, carve_bed::Base::FrictionPlane { mu: 0.6 });
    assert_eq!(r.particle_contact.k_n, spec.particle_contact.k_n);
    assert_eq!(riding.settled_spec(), spec);
    // A field left out keeps the bed's own value.
    let partial = BedSpec {
        ride_friction: Some(carve_bed::RideFriction {
            mu_dynamic: Some(0.05),
            ..Default::default()
        }),
        ..spec.clone()
    };
    let p = partial.ride_spec();
    assert_eq!(
        p.particle_contact.mu_static,
        spec.particle_contact.mu_static
    );
    assert_eq!(p.particle_contact.mu_dynamic, 0.05);
    assert_eq!(p.base, spec.base);

    // The board's world: the ride's frictions, on the bed the spec's own settled.
    let (plain, _) = r600_on(&spec, &geom, "ride-plain");
    let (snow, _) = r600_on(&riding, &geom, "ride-riding");
    let ids = carve_bed::laid_world(&spec, &geom, g, 1e-5, ContactParams::paper_board(), vec![])
        .unwrap()
        .1;
    let pair = |s: &DemSnow, a, b| *s.world().materials().pair(a, b).unwrap();
    let snow_snow = pair(&snow, ids.snow, ids.snow);
    assert_eq!((snow_snow.mu_static, snow_snow.mu_dynamic), (0.31, 0.3));
    assert_eq!(snow_snow.mu_roll, 0.5);
    assert_eq!(pair(&snow, ids.snow, ids.base).mu_dynamic, 0.6);
    // The walls keep their friction (they take the particles' rolling, as they take
    // their springs).
    let (wall, wall0) = (
        pair(&snow, ids.snow, ids.wall),
        pair(&plain, ids.snow, ids.wall),
    );
    assert_eq!(
        (wall.mu_static, wall.mu_dynamic),
        (wall0.mu_static, wall0.mu_dynamic)
    );
    assert_eq!(wall.mu_roll, 0.5);
    assert_eq!(pair(&plain, ids.snow, ids.snow), spec.particle_contact);
    assert_eq!(
        plain.world().particles().position,
        snow.world().particles().position,
        "the same settled bed"
    );

    // Refused, naming the field.
    let refused = |ride: carve_bed::RideFriction| {
        let bad = BedSpec {
            ride_friction: Some(ride),
            ..spec.clone()
        };
        carve_bed::validate(&bad, &geom).unwrap_err().to_string()
    };
    let e = refused(carve_bed::RideFriction {
        base_mu: Some(0.4),
        ..Default::default()
    });
    assert!(
        e.contains("ride_friction.base_mu") && e.contains("0.424"),
        "{e}"
    );
    let e = refused(carve_bed::RideFriction {
        mu_roll: Some(-1.0),
        ..Default::default()
    });
    assert!(e.contains("ride_friction.mu_roll"), "{e}");
    let e = refused(carve_bed::RideFriction {
        mu_dynamic: Some(f64::NAN),
        ..Default::default()
    });
    assert!(e.contains("ride_friction.mu_dynamic"), "{e}");
    let e = refused(carve_bed::RideFriction {
        mu_static: Some(0.1),
        mu_dynamic: Some(0.2),
        ..Default::default()
    });
    assert!(e.contains("ride_friction.mu_static"), "{e}");
    // On a rough base the plane under it only needs to be a friction.
    let rough = BedSpec {
        base: carve_bed::Base::RoughParticles { mu: 0.5 },
        ride_friction: Some(carve_bed::RideFriction {
            base_mu: Some(0.2),
            ..Default::default()
        }),
        ..spec.clone()
    };
    carve_bed::validate(&rough, &geom).unwrap();
}

#[test]
fn corrupt_truncated_or_foreign_cache_files_are_never_used() {
    let (spec, geom) = small();
    let dir = temp_dir("corrupt");
    let g = geom.gravity();
    let key = carve_bed::key(&spec, &geom, g);
    let (state, _) = settled_state(&spec, &geom, g, &dir, &mut quiet).unwrap();
    let path = cache::path_for(&dir.join(&spec.cache_dir), key);
    let good = std::fs::read(&path).unwrap();
    let check = |bytes: &[u8], needle: &str| {
        std::fs::write(&path, bytes).unwrap();
        match cache::load(&path, key, spec.particles) {
            Err(cache::CacheMiss::Unusable(why)) => assert!(why.contains(needle), "{why}"),
            other => panic!(
                "expected an unusable file ({needle}), got {:?}",
                other.map(|_| ())
            ),
        }
        let mut lines = Vec::new();
        let (rebuilt, origin) = settled_state(&spec, &geom, g, &dir, &mut |l: &str| {
            lines.push(l.to_string())
        })
        .unwrap();
        assert!(matches!(origin, Origin::Built { .. }));
        assert!(
            lines.iter().any(|l| l.contains("ignoring the cached bed")),
            "{lines:?}"
        );
        assert_eq!(rebuilt, state, "a rebuilt bed is the same bed");
    };
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x40;
    check(&flipped, "checksum");
    check(&good[..good.len() - 100], "truncated");
    let mut foreign = good.clone();
    foreign[12] ^= 1; // the key stored in the header
    check(&foreign, "other inputs");
    check(
        b"not a bed at all, just some text that is long enough to pass the size check",
        "magic",
    );
}

#[test]
fn settled_bed_stays_at_rest_without_a_board() {
    let (mut spec, geom) = small();
    spec.sleep.enabled = false; // every particle integrated: no sleeping to hide drift
    let dir = temp_dir("rest");
    let g = geom.gravity();
    let (state, _) = settled_state(&spec, &geom, g, &dir, &mut quiet).unwrap();
    let (mut w, _) =
        carve_bed::laid_world(&spec, &geom, g, 1e-5, ContactParams::paper_board(), vec![]).unwrap();
    w.import_state(&state).unwrap();
    w.run(50_000).unwrap(); // 0.5 s
    let drift = state
        .position
        .iter()
        .zip(&w.particles().position)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f64::max);
    assert!(drift < 1e-6, "largest drift over 0.5 s: {drift:e} m");
}

/// The R600 board of the paper on the reduced bed, for 0.15 s.
fn ride(sleep: bool, name: &str) -> (DemSnow, carve_ride::RunResult, Pose) {
    let (mut spec, geom) = small();
    spec.sleep.enabled = sleep;
    let (mut snow, body) = r600_on(&spec, &geom, name);
    let g = geom.gravity();
    let requested = Pose {
        origin: DVec3::ZERO,
        orientation: DQuat::IDENTITY,
    };
    let placed = snow.settle(&body, g, requested, Hold::Free).unwrap();
    let start = StartState {
        pose: placed,
        velocity: DVec3::ZERO,
        angular_velocity: DVec3::ZERO,
        settle: false,
        hold: carve_ride::Hold::Free,
    };
    let cfg = run_config(&geom, 0.15, 0.1);
    let result = run(&body, &mut snow, &start, &cfg, &mut |_| {}).unwrap();
    (snow, result, placed)
}

#[test]
fn board_sinks_slides_and_cuts_a_groove_and_sleeping_does_not_change_it() {
    let (snow, result, placed) = ride(true, "ride-sleep");
    // Placed on the layer's top (z ≈ 0), a little into it.
    assert!(
        placed.origin.z < 1e-3 && placed.origin.z > -3e-3,
        "placed at z = {}",
        placed.origin.z
    );
    let first = result.samples.first().unwrap().state.origin;
    let last = result.samples.last().unwrap().state.origin;
    // It sinks a little after release, then slides down the fall line.
    let lowest = result
        .samples
        .iter()
        .map(|s| s.state.origin.z)
        .fold(f64::INFINITY, f64::min);
    assert!(
        lowest < first.z,
        "it sinks after release: {lowest} vs {}",
        first.z
    );
    assert!(last.x - first.x > 0.01, "it slides: {} m", last.x - first.x);
    // Where the board passed, particles moved and the surface dropped; far away, nothing.
    let path: Vec<(f64, f64)> = result
        .samples
        .iter()
        .map(|s| (s.state.origin.x, s.state.origin.y))
        .collect();
    let p = snow.world().particles();
    let released = snow.released_positions();
    let s = carve_bed::groove::summarize(released, &p.position, &p.radius, &path, -0.014);
    // With Table 2 and the literal μ_r the monolayer yields elastically under the board
    // (µm, a handful of particles by more than 1 µm in 0.15 s) and the board glides: see
    // docs/dem-bed.md.
    let under = (0..p.len())
        .filter(|&i| {
            let x = released[i];
            x.y.abs() < 0.03 && x.x > first.x && x.x < last.x && (p.position[i] - x).length() > 1e-6
        })
        .count();
    assert!(
        under > 0,
        "particles displaced where the board passed: {under}"
    );
    assert!(
        s.groove_depth_m > 0.0,
        "groove depth {:e}",
        s.groove_depth_m
    );
    let far_moved = (0..p.len())
        .filter(|&i| {
            let x = released[i];
            (x.y.abs() > 0.15 || x.x > last.x + 0.35) && (p.position[i] - x).length() > 1e-9
        })
        .count();
    assert_eq!(far_moved, 0, "particles far from the path must not move");
    // Sleeping on versus off: the board ends within 1 mm.
    let (_, awake, _) = ride(false, "ride-awake");
    let a = awake.samples.last().unwrap().state.origin;
    assert!(
        (a - last).length() < 1e-3,
        "board end differs by {:e} m",
        (a - last).length()
    );
}

/// What cannot be built is refused up front, with the numbers.
#[test]
fn impossible_beds_are_refused_before_any_work() {
    let (spec, geom) = small();
    let g = geom.gravity();
    let dir = temp_dir("refuse");
    let huge = BedSpec {
        particles: 20_000_000_000,
        ..spec.clone()
    };
    let e = settled_state(&huge, &geom, g, &dir, &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(e.contains("particles") && e.contains("needs about"), "{e}");
    let crowded = BedSpec {
        particles: 5_000,
        ..spec.clone()
    };
    let e = settled_state(&crowded, &geom, g, &dir, &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("do not fit in one layer") && e.contains("at most"),
        "{e}"
    );
    let bad_base = BedSpec {
        base: carve_bed::Base::FrictionPlane { mu: f64::NAN },
        ..spec
    };
    let e = settled_state(&bad_base, &geom, g, &dir, &mut quiet)
        .unwrap_err()
        .to_string();
    assert!(e.contains("base.mu"), "{e}");
    assert!(
        std::fs::read_dir(&dir).unwrap().next().is_none(),
        "nothing written"
    );
}

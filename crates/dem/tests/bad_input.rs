//! Bad input gets a typed error that says what is wrong and what would be valid.

mod common;

use carve_dem::{
    ContactParams, DemError, MaterialTable, MeshShape, ParticleSpec, Particles, PlaneWall, World,
    WorldConfig,
};
use common::*;
use glam::DVec3;

#[test]
fn invalid_particles_are_refused() {
    let mut p = Particles::new();
    let good = ParticleSpec::at_rest(DVec3::ZERO, R, M, 0);
    for (spec, needle) in [
        (
            ParticleSpec {
                radius: -1.0,
                ..good
            },
            "radius of particle 0",
        ),
        (
            ParticleSpec {
                radius: 0.0,
                ..good
            },
            "radius of particle 0",
        ),
        (ParticleSpec { mass: 0.0, ..good }, "mass of particle 0"),
        (
            ParticleSpec {
                mass: f64::NAN,
                ..good
            },
            "mass of particle 0",
        ),
        (
            ParticleSpec {
                position: DVec3::new(0.0, f64::INFINITY, 0.0),
                ..good
            },
            "position of particle 0",
        ),
        (
            ParticleSpec {
                velocity: DVec3::new(f64::NAN, 0.0, 0.0),
                ..good
            },
            "velocity of particle 0",
        ),
    ] {
        let e = p.push(spec).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(needle), "{msg}");
        assert!(
            msg.contains("must be") || msg.contains("finite"),
            "says what is valid: {msg}"
        );
    }
    assert!(p.is_empty(), "nothing half-added");
}

#[test]
fn invalid_contact_parameters_are_refused() {
    let mut m = MaterialTable::new();
    let a = m.add("snow");
    for (params, needle) in [
        (ContactParams::paper_particle().with_k_n(0.0), "k_n"),
        (ContactParams::paper_particle().with_k_s(-3.0), "k_s"),
        (ContactParams::paper_particle().with_eta_n(-1.0), "eta_n"),
        (
            ContactParams::paper_particle()
                .with_mu_static(-0.1)
                .with_mu_dynamic(-0.1),
            "mu_",
        ),
        (
            ContactParams::paper_particle().with_mu_dynamic(0.3),
            "mu_dynamic",
        ),
        (
            ContactParams::paper_particle().with_mu_roll(f64::NAN),
            "mu_roll",
        ),
    ] {
        let msg = m.set_pair(a, a, params).unwrap_err().to_string();
        assert!(msg.contains(needle) && msg.contains("'snow'"), "{msg}");
    }
    assert!(matches!(
        m.set_pair(a, 7, ContactParams::paper_particle()),
        Err(DemError::UnknownMaterial { .. })
    ));
}

#[test]
fn unstable_step_is_refused_with_both_numbers() {
    let cfg = WorldConfig::default().with_dt(1e-4);
    let e = World::new(
        cfg,
        materials(ContactParams::paper_particle()),
        one(DVec3::new(0.0, 0.0, R)),
        floor(),
        vec![],
    )
    .unwrap_err();
    match &e {
        DemError::UnstableTimeStep {
            requested,
            limit,
            reason,
        } => {
            assert_eq!(*requested, 1e-4);
            assert!(*limit < 1e-4 && *limit > 1e-6, "limit {limit}");
            assert!(reason.contains("k ="), "{reason}");
        }
        other => panic!("wrong error {other}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("1.000e-4") && msg.contains("stable limit"),
        "{msg}"
    );
    // Table 2 at the design's step of 1e-5 s is accepted.
    let ok = World::new(
        WorldConfig::default(),
        materials(ContactParams::paper_particle()),
        one(DVec3::new(0.0, 0.0, R)),
        floor(),
        vec![],
    );
    assert!(ok.is_ok());
    assert!(ok.unwrap().step_limit().dt >= 1e-5);
}

#[test]
fn initial_overlaps_are_refused() {
    let mut ps = one(DVec3::ZERO);
    ps.push(ParticleSpec::at_rest(
        DVec3::new(1.5 * R, 0.0, 0.0),
        R,
        M,
        0,
    ))
    .unwrap();
    let e = World::new(
        WorldConfig::default().with_gravity(DVec3::ZERO),
        materials(ContactParams::paper_particle()),
        ps,
        vec![],
        vec![],
    )
    .unwrap_err();
    assert!(matches!(e, DemError::InitialOverlap { .. }), "{e}");
    assert!(e.to_string().contains("particles 0 and 1"), "{e}");
    // Into a wall.
    let e = World::new(
        WorldConfig::default(),
        materials(ContactParams::paper_particle()),
        one(DVec3::new(0.0, 0.0, 0.5 * R)),
        floor(),
        vec![],
    )
    .unwrap_err();
    assert!(e.to_string().contains("wall 0"), "{e}");
}

#[test]
fn missing_pair_parameters_are_named() {
    let mut m = MaterialTable::new();
    let snow = m.add("snow");
    let steel = m.add("steel");
    m.set_pair(snow, snow, ContactParams::paper_particle())
        .unwrap();
    let walls = vec![PlaneWall::new(DVec3::ZERO, DVec3::Z, steel).unwrap()];
    let e = World::new(
        WorldConfig::default(),
        m,
        one(DVec3::new(0.0, 0.0, R)),
        walls,
        vec![],
    )
    .unwrap_err();
    assert!(e.to_string().contains("'snow' / 'steel'"), "{e}");
}

#[test]
fn bad_walls_and_meshes_are_refused() {
    assert!(PlaneWall::new(DVec3::ZERO, DVec3::ZERO, 0).is_err());
    assert!(PlaneWall::new(DVec3::new(f64::NAN, 0.0, 0.0), DVec3::Z, 0).is_err());
    let v = vec![DVec3::ZERO, DVec3::X, DVec3::Y];
    assert!(MeshShape::new(v.clone(), vec![], "b").is_err());
    assert!(MeshShape::new(v.clone(), vec![[0, 1, 5]], "b")
        .unwrap_err()
        .to_string()
        .contains("vertex 5"));
    assert!(MeshShape::new(
        vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0],
        vec![[0, 1, 2]],
        "b"
    )
    .unwrap_err()
    .to_string()
    .contains("degenerate"));
}

/// A blow-up is stopped with the particle, the time and the cause.
#[test]
fn blow_up_is_detected_and_named() {
    let mut ps = one(DVec3::new(0.0, 0.0, R + 1e-4));
    ps.push(ParticleSpec::at_rest(
        DVec3::new(0.5, 0.0, R + 1e-3),
        R,
        M,
        0,
    ))
    .unwrap();
    ps.velocity[1] = DVec3::new(0.0, 0.0, -400.0); // 400 m/s into the floor
    let mut w = world(
        WorldConfig::default(),
        ContactParams::paper_particle(),
        ps,
        floor(),
    );
    let mut err = None;
    for _ in 0..100 {
        if let Err(e) = w.step() {
            err = Some(e);
            break;
        }
    }
    match err {
        Some(DemError::BlowUp {
            particle,
            time,
            cause,
            ..
        }) => {
            assert_eq!(particle, 1);
            assert!(time > 0.0);
            assert!(cause.contains("overlap"), "{cause}");
        }
        other => panic!("expected a blow-up, got {other:?}"),
    }
}

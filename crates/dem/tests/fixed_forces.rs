//! Forces on fixed particles: summed only when `WorldConfig::fixed_forces` asks for them,
//! and either way the free particles move exactly alike.

mod common;

use carve_dem::{ContactParams, Mobility, ParticleSpec, Particles, World, WorldConfig};
use common::*;
use glam::DVec3;

/// A 6 × 6 square grid of fixed spheres (spacing 2R) with a free sphere above each of its
/// 25 hollows, a hair above where it would rest on four, each with a small seeded
/// horizontal velocity; no walls, gravity straight down.
fn pile(fixed_forces: bool) -> World {
    let cfg = WorldConfig::default().with_fixed_forces(fixed_forces);
    let mut ps = Particles::new();
    for i in 0..6 {
        for j in 0..6 {
            let x = DVec3::new(2.0 * R * i as f64, 2.0 * R * j as f64, 0.0);
            let mut p = ParticleSpec::at_rest(x, R, M, 0);
            p.mobility = Mobility::Fixed;
            ps.push(p).unwrap();
        }
    }
    let mut rng = Rng(7);
    for i in 0..5 {
        for j in 0..5 {
            let x = DVec3::new(
                2.0 * R * i as f64 + R,
                2.0 * R * j as f64 + R,
                (2f64.sqrt() + 0.005) * R,
            );
            let mut p = ParticleSpec::at_rest(x, R, M, 0);
            p.velocity = DVec3::new(rng.in_range(-1e-3, 1e-3), rng.in_range(-1e-3, 1e-3), 0.0);
            ps.push(p).unwrap();
        }
    }
    world(cfg, ContactParams::paper_particle(), ps, vec![])
}

#[test]
fn fixed_forces_are_summed_only_on_request_and_change_no_motion() {
    let (mut off, mut on) = (pile(false), pile(true));
    off.run(4_000).unwrap();
    on.run(4_000).unwrap();
    let (po, pn) = (off.particles(), on.particles());
    let free: Vec<usize> = (0..po.len())
        .filter(|&i| po.mobility[i] == Mobility::Free)
        .collect();
    let fixed: Vec<usize> = (0..po.len())
        .filter(|&i| po.mobility[i] == Mobility::Fixed)
        .collect();
    for &i in &free {
        assert_eq!(
            po.position[i], pn.position[i],
            "particle {i} moved differently"
        );
        assert_eq!(po.velocity[i], pn.velocity[i], "particle {i}");
        assert_eq!(po.force[i], pn.force[i], "particle {i}");
    }
    // Off: nothing is summed on the base.
    for &i in &fixed {
        assert_eq!(po.force[i], DVec3::ZERO, "fixed particle {i}");
    }
    // On: every contact is between two particles (no walls), so the forces add up to
    // zero (Newton's third law, up to round-off); the base carries the pile's weight once
    // it has come to rest.
    let sum = |set: &[usize]| set.iter().map(|&i| pn.force[i]).sum::<DVec3>();
    let magnitude: f64 = (0..pn.len()).map(|i| pn.force[i].length()).sum();
    let (on_free, on_fixed) = (sum(&free), sum(&fixed));
    assert!(magnitude > 0.0);
    assert!(
        (on_free + on_fixed).length() < 1e-12 * magnitude,
        "forces do not cancel: {on_free} + {on_fixed}"
    );
    let weight = free.len() as f64 * M * 9.81;
    let max_speed = free
        .iter()
        .map(|&i| pn.velocity[i].length())
        .fold(0.0, f64::max);
    assert!(
        max_speed < 1e-3,
        "the pile has not come to rest: {max_speed} m/s"
    );
    assert!(
        (-on_fixed.z - weight).abs() < 0.01 * weight,
        "the base carries {} N of a {weight} N pile",
        -on_fixed.z
    );
}

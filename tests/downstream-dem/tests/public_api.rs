//! The solver driven from outside, through its public API alone: this crate depends on
//! `carve-dem` and nothing else. Each test compares with mechanics (statics, Newton's
//! third law, energy) or with the same scene run another way.

use carve_dem::glam::DVec3;
use carve_dem::{ContactParams, DemError, World};
use carve_dem_downstream::{box_on_fixed_bed, column, dam, G, MASS, RADIUS};

fn run(world: &mut World, seconds: f64) -> Result<(), DemError> {
    let steps = (seconds / world.config().dt).round() as u64;
    for _ in 0..steps {
        world.step()?;
    }
    Ok(())
}

fn close(what: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{what}: {got:e}, expected {want:e} within {rel:e} relative"
    );
}

/// At rest, every contact of a column carries the weight above it: the floor's overlap
/// is n·m·g/k_n and the one between spheres i and i + 1 is (n − 1 − i)·m·g/k_n.
fn assert_column_at_rest(world: &World, n: usize) {
    let k = ContactParams::paper_particle().k_n;
    let weight = MASS * G;
    let z: Vec<f64> = world.particles().position.iter().map(|p| p.z).collect();
    assert_eq!(z.len(), n);
    close(
        "floor overlap (m)",
        RADIUS - z[0],
        n as f64 * weight / k,
        1e-6,
    );
    for i in 0..n - 1 {
        let overlap = 2.0 * RADIUS - (z[i + 1] - z[i]);
        let want = (n - 1 - i) as f64 * weight / k;
        close(
            &format!("overlap of spheres {i} and {}", i + 1),
            overlap,
            want,
            1e-6,
        );
    }
    for p in &world.particles().position {
        assert_eq!(
            (p.x, p.y),
            (0.0, 0.0),
            "a column pressed straight down stays on its axis"
        );
    }
}

#[test]
fn a_column_rests_on_the_overlaps_its_weight_gives() -> Result<(), DemError> {
    let mut world = column(8, 1)?;
    run(&mut world, 0.15)?;
    assert_column_at_rest(&world, 8);
    Ok(())
}

#[test]
fn a_sphere_taken_from_the_middle_of_a_column_lets_the_rest_fall_onto_the_one_below(
) -> Result<(), DemError> {
    let n = 8;
    let mut world = column(n, 1)?;
    run(&mut world, 0.1)?;
    let above = world.particles().position[n / 2 + 1];
    let map = world.remove_particles(&[n / 2])?;
    assert_eq!((map.len_before(), map.len_after()), (n, n - 1));
    assert_eq!(
        map.old_of(n / 2),
        Some(n / 2 + 1),
        "the sphere above takes the gap's index"
    );
    assert_eq!(map.new_of(n / 2), None);
    assert_eq!(
        world.particles().position[n / 2],
        above,
        "it is where it was"
    );

    // The spheres above drop by a diameter and come to rest as a column of n − 1, the
    // same as one built with n − 1 spheres from the start.
    run(&mut world, 0.25)?;
    assert_column_at_rest(&world, n - 1);
    let mut fresh = column(n - 1, 1)?;
    run(&mut fresh, 0.25)?;
    for (i, (a, b)) in world
        .particles()
        .position
        .iter()
        .zip(&fresh.particles().position)
        .enumerate()
    {
        assert!(
            (*a - *b).length() < 1e-12,
            "sphere {i}: {a} against {b} in a fresh column"
        );
    }
    Ok(())
}

/// A dam collapses when its gate (wall 4) is taken away mid-run; the state at the end,
/// bit for bit, on `threads` threads.
fn dam_break(threads: usize) -> Result<(World, usize, f64), DemError> {
    let mut world = dam(6, 3, 4, 7, threads)?;
    let count = world.particles().len();
    run(&mut world, 0.05)?;
    let energy_before =
        world.particles().kinetic_energy() + world.potential_energy() + world.elastic_energy();
    let map = world.remove_wall(4)?;
    assert_eq!((map.len_before(), map.len_after()), (5, 4));
    assert_eq!(world.walls().len(), 4);
    run(&mut world, 0.25)?;
    Ok((world, count, energy_before))
}

#[test]
fn a_dam_breaks_when_its_gate_is_removed_and_loses_energy() -> Result<(), DemError> {
    let (world, count, energy_before) = dam_break(2)?;
    let p = world.particles();
    assert_eq!(
        (count, p.len()),
        ((6 + 5 + 6 + 5) * 3, count),
        "no particle is lost"
    );
    let gate_x = 2.05 * RADIUS * 6.0;
    let front = p.position.iter().map(|x| x.x).fold(f64::MIN, f64::max);
    assert!(
        front > gate_x + 2.0 * RADIUS,
        "the front reached {front} m, the gate was at {gate_x} m"
    );
    let width = 2.05 * RADIUS * 3.0;
    for (i, x) in p.position.iter().enumerate() {
        assert!(
            x.z > 0.9 * RADIUS,
            "particle {i} sank into the floor: z = {} m",
            x.z
        );
        assert!(
            x.y > 0.9 * RADIUS && x.y < width - 0.9 * RADIUS,
            "particle {i} left the channel: y = {} m",
            x.y
        );
    }
    let energy_after = p.kinetic_energy() + world.potential_energy() + world.elastic_energy();
    assert!(
        energy_after < energy_before,
        "a dissipative collapse lost no energy: {energy_before} J before, {energy_after} J after"
    );
    Ok(())
}

#[test]
fn one_and_two_threads_break_the_dam_alike_to_the_bit() -> Result<(), DemError> {
    let (one, ..) = dam_break(1)?;
    let (two, ..) = dam_break(2)?;
    assert_eq!((one.threads(), two.threads()), (1, 2));
    let bits = |w: &World| -> Vec<u64> {
        let p = w.particles();
        p.position
            .iter()
            .chain(&p.velocity)
            .chain(&p.angular_velocity)
            .flat_map(|v| v.to_array())
            .map(f64::to_bits)
            .collect()
    };
    assert!(
        bits(&one) == bits(&two),
        "the thread count changed the result"
    );
    Ok(())
}

#[test]
fn a_mesh_box_with_parry_s_mass_rests_level_on_fixed_spheres_and_they_carry_its_weight(
) -> Result<(), DemError> {
    let half = DVec3::new(0.03, 0.03, 0.01);
    let density = 500.0;
    let mut world = box_on_fixed_bed(half, density, 6, 5e-4)?;
    let body = &world.bodies()[0];
    close(
        "box mass from parry (kg)",
        body.mass,
        density * 8.0 * half.x * half.y * half.z,
        1e-12,
    );
    let weight = body.mass * G;
    run(&mut world, 0.15)?;
    let body = &world.bodies()[0];
    close(
        "vertical contact force on the box (N)",
        body.contact_force.z,
        weight,
        1e-3,
    );
    let lateral = body.contact_force.truncate().length();
    assert!(
        lateral < 1e-9 * weight,
        "a symmetric bed pushes the box sideways: {lateral} N"
    );
    assert!(
        body.velocity.length() < 1e-5,
        "the box still moves at {} m/s",
        body.velocity
    );
    let tilt = body
        .orientation
        .angle_between(carve_dem::glam::DQuat::IDENTITY);
    assert!(
        tilt < 1e-9,
        "the box tilted by {tilt} rad on a symmetric bed"
    );
    for (i, p) in world.particles().position.iter().enumerate() {
        assert_eq!(p.z, 0.0, "fixed sphere {i} moved");
    }
    Ok(())
}

//! Editing a running world: removing and reordering particles and removing walls keeps
//! every contact history on its own physical contact, and a reordered world goes on with
//! the same physics.

mod common;

use carve_dem::lattice::hex_monolayer;
use carve_dem::{
    DemError, DemState, ParticleSpec, Particles, PlaneWall, Renumbering, World, WorldConfig,
};
use common::*;
use glam::DVec3;

/// Two layers on a 23° slope leaning on a wall across its lower end, and a free block
/// sliding and turning on them: pair, wall and body contacts with sheared springs. With
/// `sleep`, part of the bed sleeps.
fn sheared_bed(sleep: bool) -> World {
    let cfg = slope_config(sleep);
    let (snow, base, steel) = (0, 1, 2);
    let (sites, _) = hex_monolayer(400, R, 0.4, 0.2, R).unwrap();
    let mut ps = Particles::new();
    for x in sites {
        ps.push(ParticleSpec::at_rest(x, R, M, snow)).unwrap();
    }
    // A sparser second layer settles into the first one's hollows.
    let (upper, s) = hex_monolayer(120, R, 0.2, 0.2, 3.0 * R + 1e-3).unwrap();
    for x in upper {
        ps.push(ParticleSpec::at_rest(
            x + DVec3::new(0.5 * s, 0.29 * s, 0.0),
            R,
            M,
            snow,
        ))
        .unwrap();
    }
    let x_max = ps.position.iter().map(|x| x.x).fold(f64::MIN, f64::max);
    let block = sliding_block(steel, DVec3::new(0.1, 0.1, 0.5));
    let mut w = World::builder()
        .config(cfg)
        .materials(snow_base_steel())
        .particles(ps)
        .wall(PlaneWall::new(DVec3::ZERO, DVec3::Z, base).unwrap())
        .wall(PlaneWall::new(DVec3::new(x_max + R, 0.0, 0.0), -DVec3::X, base).unwrap())
        .body(block)
        .build()
        .unwrap();
    w.run(2_000).unwrap();
    // The block set down on the bed, sliding down the slope and turning.
    let top = w
        .particles()
        .position
        .iter()
        .filter(|x| (x.x - 0.05).abs() < 0.02 + R && (x.y - 0.1).abs() < 0.02 + R)
        .map(|x| x.z)
        .fold(0.0, f64::max)
        + R;
    {
        let b = w.body_mut(0).unwrap();
        b.position = DVec3::new(0.05, 0.1, top + 0.01 + 5e-5);
        b.velocity = DVec3::new(0.2, 0.0, 0.0);
        b.angular_velocity = DVec3::new(0.0, 0.0, 2.0);
    }
    w.run(600).unwrap();
    // On until the block presses on the bed with sheared contacts.
    for _ in 0..3_000 {
        let s = w.state();
        if s.body_history
            .iter()
            .filter(|h| h.history.xi.length() > 1e-9)
            .count()
            >= 3
        {
            break;
        }
        w.step().unwrap();
    }
    let s = w.state();
    let sheared = |xi: DVec3| xi.length() > 1e-9;
    assert!(
        s.pair_history
            .iter()
            .filter(|h| sheared(h.history.xi))
            .count()
            > 50
    );
    assert!(
        s.wall_history
            .iter()
            .filter(|h| sheared(h.history.xi))
            .count()
            > 50
    );
    assert!(s.body_history.iter().any(|h| sheared(h.history.xi)));
    w
}

/// A random permutation of `0..n` (Fisher–Yates).
fn shuffled(n: usize, seed: u64) -> Vec<usize> {
    let mut rng = Rng(seed);
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = ((rng.next() * (i + 1) as f64) as usize).min(i);
        order.swap(i, j);
    }
    order
}

/// The inverse permutation.
fn inverse(order: &[usize]) -> Vec<usize> {
    let mut inv = vec![0; order.len()];
    for (k, &o) in order.iter().enumerate() {
        inv[o] = k;
    }
    inv
}

/// Every pair history of `s` keyed by its particles' indices under `map` (old to new),
/// as seen from the new owner: the spring is negated where owner and partner swap.
/// Pairs with a removed particle are left out.
fn mapped_pairs(s: &DemState, map: &Renumbering) -> Vec<((u32, u32), DVec3, bool)> {
    let mut v: Vec<_> = s
        .pair_history
        .iter()
        .filter_map(|h| {
            let a = map.new_of(h.owner as usize)? as u32;
            let b = map.new_of(h.partner as usize)? as u32;
            let xi = if a < b { h.history.xi } else { -h.history.xi };
            Some(((a.min(b), a.max(b)), xi, h.history.sliding))
        })
        .collect();
    v.sort_by_key(|e| e.0);
    v
}

fn pairs(s: &DemState) -> Vec<((u32, u32), DVec3, bool)> {
    s.pair_history
        .iter()
        .map(|h| ((h.owner, h.partner), h.history.xi, h.history.sliding))
        .collect()
}

/// Largest difference between `b[k]` and `a[old_of(k)]` over all particles, relative to
/// the largest magnitude in `a` (the field's scale).
fn mapped_diff(a: &[DVec3], b: &[DVec3], map: &Renumbering) -> f64 {
    let scale = a.iter().map(|x| x.abs().max_element()).fold(0.0, f64::max);
    let worst = (0..b.len())
        .map(|k| (b[k] - a[map.old_of(k).unwrap()]).abs().max_element())
        .fold(0.0, f64::max);
    if scale == 0.0 {
        worst
    } else {
        worst / scale
    }
}

/// A settled, sheared bed reordered at random, then stepped, ends where the bed left in
/// its order ends, particle for particle, and so do its contact springs.
///
/// Not bit for bit: each particle sums its pair forces in ascending partner order, and a
/// pair is evaluated from its lower-indexed particle's side, so new indices add the same
/// forces in another order (and the block's wrench is summed over its particles in index
/// order); floating-point addition is not associative, which moves the last bits. Hence a
/// tolerance of 1e-12 of each field's scale, far above that round-off after a thousand
/// steps and far below any physical change (the test prints what it measured: the
/// velocities and springs within 3e-16 of their scale, the positions to the bit).
#[test]
fn a_reordered_bed_steps_as_the_original_within_round_off() {
    let mut original = sheared_bed(false);
    let mut reordered = original.clone();
    let order = shuffled(original.particles().len(), 15);
    let map = reordered.reorder_particles(&order).unwrap();
    assert_eq!(map.old_indices(), &order[..]);
    // Nothing moved; every history is on its own contact.
    let (a, b) = (original.state(), reordered.state());
    assert_eq!(
        mapped_diff(&a.particles.position, &b.particles.position, &map),
        0.0
    );
    assert_eq!(
        mapped_pairs(&a, &map),
        pairs(&b),
        "pair springs follow their pairs"
    );
    assert_eq!(a.wall_history.len(), b.wall_history.len());
    for h in &a.wall_history {
        let k = map.new_of(h.particle as usize).unwrap() as u32;
        let e = b
            .wall_history
            .iter()
            .find(|e| e.particle == k && e.wall == h.wall);
        assert_eq!(e.map(|e| e.history), Some(h.history));
    }
    assert_eq!(a.body_history.len(), b.body_history.len());
    for h in &a.body_history {
        let k = map.new_of(h.particle as usize).unwrap() as u32;
        assert!(b
            .body_history
            .iter()
            .any(|e| e.particle == k && e.normal == h.normal && e.history == h.history));
    }

    let steps = 1_000;
    original.run(steps).unwrap();
    reordered.run(steps).unwrap();
    let (pa, pb) = (original.particles(), reordered.particles());
    let dx = mapped_diff(&pa.position, &pb.position, &map);
    let dv = mapped_diff(&pa.velocity, &pb.velocity, &map);
    let dw = mapped_diff(&pa.angular_velocity, &pb.angular_velocity, &map);
    eprintln!("after {steps} steps, relative differences: x {dx:e}, v {dv:e}, omega {dw:e}");
    for (what, d) in [("position", dx), ("velocity", dv), ("angular velocity", dw)] {
        assert!(d <= 1e-12, "{what} differs by {d:e} of its scale");
    }
    let (a, b) = (original.state(), reordered.state());
    let (ea, eb) = (mapped_pairs(&a, &map), pairs(&b));
    assert_eq!(
        ea.iter().map(|e| e.0).collect::<Vec<_>>(),
        eb.iter().map(|e| e.0).collect::<Vec<_>>(),
        "the same contacts"
    );
    let xi_scale = ea.iter().map(|e| e.1.length()).fold(0.0, f64::max);
    let dxi = ea
        .iter()
        .zip(&eb)
        .map(|(p, q)| (p.1 - q.1).length())
        .fold(0.0, f64::max);
    eprintln!("tangential springs: scale {xi_scale:e} m, largest difference {dxi:e} m");
    assert!(dxi <= 1e-12 * xi_scale, "springs differ by {dxi:e} m");
    let (ba, bb) = (&original.bodies()[0], &reordered.bodies()[0]);
    assert!((ba.position - bb.position).abs().max_element() <= 1e-12 * ba.position.length());
    assert_eq!(original.time(), reordered.time());
    assert_eq!(original.steps(), reordered.steps());
}

/// A reordering and its inverse give back the very world: the next steps are bit for bit
/// those of the world never reordered, with sleeping on (sleepers, wake requests and
/// quiet counters carried), a body's contacts and wall contacts.
#[test]
fn a_reordering_and_its_inverse_continue_bit_for_bit() {
    let mut original = sheared_bed(true);
    let s = original.state();
    let asleep = s.sleep.asleep.iter().filter(|&&a| a).count();
    assert!(
        asleep > 50 && asleep < s.sleep.asleep.len(),
        "{asleep} asleep"
    );
    let mut edited = original.clone();
    let order = shuffled(original.particles().len(), 7);
    let map = edited.reorder_particles(&order).unwrap();
    // Sleep follows the particle.
    for k in 0..order.len() {
        assert_eq!(
            edited.is_asleep(k),
            original.is_asleep(map.old_of(k).unwrap())
        );
    }
    assert_eq!(edited.awake_count(), original.awake_count());
    edited.reorder_particles(&inverse(&order)).unwrap();
    assert_eq!(edited.state(), original.state(), "the state round-trips");
    original.run(300).unwrap();
    edited.run(300).unwrap();
    assert!(
        edited.state() == original.state(),
        "bit for bit after 300 steps"
    );
}

/// A row of spheres held between two end walls, each sliding across at its own speed:
/// every contact in the row, and both end walls', has a spring of its own size.
fn sheared_row(n: usize) -> World {
    let gap = 2.0 * R - 0.005 * R;
    let mut ps = Particles::new();
    for i in 0..n {
        let mut spec = ParticleSpec::at_rest(DVec3::new(i as f64 * gap, 0.0, 0.0), R, M, 0);
        spec.velocity.y = 0.0005 * ((i + 1) * (i + 1)) as f64;
        ps.push(spec).unwrap();
    }
    let end = (n - 1) as f64 * gap;
    let mut w = World::builder()
        .config(WorldConfig::default().with_gravity(DVec3::ZERO))
        .materials(materials(carve_dem::ContactParams::paper_particle()))
        .particles(ps)
        .wall(PlaneWall::new(DVec3::new(-R + 0.005 * R, 0.0, 0.0), DVec3::X, 1).unwrap())
        .wall(PlaneWall::new(DVec3::new(end + R - 0.005 * R, 0.0, 0.0), -DVec3::X, 1).unwrap())
        .build()
        .unwrap();
    w.run(40).unwrap();
    w
}

/// Deleting particle k from the middle of a sheared row: the contacts k had with k − 1
/// and k + 1 go, every other contact keeps the spring it had, under its particles' new
/// indices, and the next step carries it on rather than starting from zero.
#[test]
fn removing_a_middle_particle_keeps_every_other_spring_on_its_pair() {
    let n = 7;
    let k = 3;
    let mut w = sheared_row(n);
    let before = w.state();
    let spring = |s: &DemState, i: u32, j: u32| {
        s.pair_history
            .iter()
            .find(|h| (h.owner, h.partner) == (i, j))
            .map(|h| h.history.xi)
    };
    // Every neighbouring pair touches, with springs all different.
    let xis: Vec<DVec3> = (0..n as u32 - 1)
        .map(|i| spring(&before, i, i + 1).expect("neighbours touch"))
        .collect();
    for (i, a) in xis.iter().enumerate() {
        assert!(a.length() > 1e-9, "pair {i} sheared: {a}");
        for b in &xis[i + 1..] {
            assert_ne!(a, b);
        }
    }
    let wall_spring = |s: &DemState, i: u32, wall: u16| {
        s.wall_history
            .iter()
            .find(|h| (h.particle, h.wall) == (i, wall))
            .map(|h| h.history.xi)
    };
    let left = wall_spring(&before, 0, 0).expect("the first sphere touches wall 0");
    let right = wall_spring(&before, n as u32 - 1, 1).expect("the last touches wall 1");

    let map = w.remove_particles(&[k]).unwrap();
    assert_eq!(w.particles().len(), n - 1);
    assert_eq!(map.new_of(k), None);
    assert_eq!(map.new_of(k + 1), Some(k));
    let after = w.state();
    // The same physical pairs, their springs to the bit (a removal keeps the order, so no
    // owner changes side).
    assert_eq!(mapped_pairs(&before, &map), pairs(&after));
    assert_eq!(after.pair_history.len(), n - 3);
    assert_eq!(
        spring(&after, 1, 2),
        Some(xis[1]),
        "pair (1, 2) is still (1, 2)"
    );
    assert_eq!(
        spring(&after, 3, 4),
        Some(xis[4]),
        "pair (4, 5) is now (3, 4)"
    );
    assert_eq!(
        spring(&after, 4, 5),
        Some(xis[5]),
        "pair (5, 6) is now (4, 5)"
    );
    assert_eq!(spring(&after, 2, 3), None, "2 and old 4 do not touch");
    assert_eq!(wall_spring(&after, 0, 0), Some(left));
    assert_eq!(wall_spring(&after, n as u32 - 2, 1), Some(right));
    for i in 0..n - 1 {
        let o = map.old_of(i).unwrap();
        assert_eq!(w.particles().position[i], before.particles.position[o]);
        assert_eq!(w.particles().velocity[i], before.particles.velocity[o]);
    }
    // The next step goes on from the carried spring.
    w.step().unwrap();
    let next = spring(&w.state(), 3, 4).unwrap();
    assert!(
        (next - xis[4]).length() < 0.2 * xis[4].length(),
        "{next} carries on from {}",
        xis[4]
    );
}

/// Removing a wall: its contacts go; the other walls move down an index with their
/// contacts' springs.
#[test]
fn removing_a_wall_keeps_the_other_walls_springs() {
    let n = 5;
    let mut w = sheared_row(n);
    let before = w.state();
    let right = before
        .wall_history
        .iter()
        .find(|h| h.wall == 1)
        .copied()
        .unwrap();
    let map = w.remove_wall(0).unwrap();
    assert_eq!(map.new_of(1), Some(0));
    assert_eq!(w.walls().len(), 1);
    let after = w.state();
    assert_eq!(after.wall_history.len(), 1);
    assert_eq!(after.wall_history[0].particle, right.particle);
    assert_eq!(after.wall_history[0].wall, 0);
    assert_eq!(after.wall_history[0].history, right.history);
    assert_eq!(pairs(&before), pairs(&after), "pairs untouched");
    w.run(10).unwrap();
    assert_eq!(w.remove_walls(&[]).unwrap().len_after(), 1);
}

/// Removal by predicate, in a bed: every contact between two kept particles keeps its
/// spring; the removed particles' neighbours are woken; removing everything leaves a
/// world that still steps.
#[test]
fn retain_keeps_the_springs_of_the_pairs_left() {
    let mut w = sheared_bed(true);
    let before = w.state();
    let x_cut = 0.2;
    let map = w.retain_particles(|i, p| p.position[i].x < x_cut).unwrap();
    let kept = before
        .particles
        .position
        .iter()
        .filter(|x| x.x < x_cut)
        .count();
    assert_eq!(w.particles().len(), kept);
    assert_eq!(map.len_before(), before.particles.position.len());
    assert!(w.particles().position.iter().all(|x| x.x < x_cut));
    let after = w.state();
    assert_eq!(mapped_pairs(&before, &map), pairs(&after));
    // The sleepers listed with a removed particle (within r_i + r_j + skin at the list's
    // positions) are woken: one of them may have rested on it.
    let reference = &before.particles.list_reference;
    let reach = 2.0 * R + WorldConfig::default().skin;
    let woken: Vec<usize> = (0..reference.len())
        .filter(|&i| map.new_of(i).is_some() && before.sleep.asleep[i])
        .filter(|&i| {
            (0..reference.len()).any(|j| {
                map.new_of(j).is_none()
                    && (reference[j] - reference[i]).length_squared() < reach * reach
            })
        })
        .collect();
    assert!(!woken.is_empty(), "sleepers beside the cut");
    for &i in &woken {
        assert!(
            !w.is_asleep(map.new_of(i).unwrap()),
            "old particle {i} woken"
        );
    }
    let asleep_after = (0..w.particles().len()).filter(|&k| w.is_asleep(k)).count();
    assert!(asleep_after > 0, "the rest sleeps on");
    w.run(50).unwrap();
    w.retain_particles(|_, _| false).unwrap();
    assert_eq!(w.particles().len(), 0);
    w.run(5).unwrap();
}

/// A bed laid in an order unrelated to space, sorted: the permutation is returned, the
/// particles are where they were, neighbours have nearer indices, and sorting again
/// changes nothing.
#[test]
fn a_spatial_sort_brings_neighbours_together() {
    let mut w = sheared_bed(false);
    let order = shuffled(w.particles().len(), 3);
    w.reorder_particles(&order).unwrap();
    let spread = |w: &World| {
        let s = w.state();
        s.pair_history
            .iter()
            .map(|h| (h.partner - h.owner) as f64)
            .sum::<f64>()
            / s.pair_history.len() as f64
    };
    let before = w.state();
    let shuffled_spread = spread(&w);
    let map = w.sort_particles_spatially().unwrap();
    let sorted_spread = spread(&w);
    eprintln!(
        "mean index distance of touching pairs: {shuffled_spread} shuffled, {sorted_spread} sorted"
    );
    assert!(sorted_spread < 0.2 * shuffled_spread);
    let mut seen = map.old_indices().to_vec();
    seen.sort_unstable();
    assert_eq!(seen, (0..w.particles().len()).collect::<Vec<_>>());
    assert_eq!(mapped_pairs(&before, &map), pairs(&w.state()));
    for k in 0..w.particles().len() {
        assert_eq!(
            w.particles().position[k],
            before.particles.position[map.old_of(k).unwrap()]
        );
    }
    assert!(w.sort_particles_spatially().unwrap().is_identity());
    w.run(20).unwrap();
}

/// Bad index lists are typed errors and leave the world as it was.
#[test]
fn bad_edits_are_refused_and_change_nothing() {
    let mut w = sheared_row(5);
    let before = w.state();
    assert_eq!(
        w.remove_particles(&[5]),
        Err(DemError::NoSuchIndex {
            what: "particle",
            index: 5,
            count: 5
        })
    );
    assert_eq!(
        w.remove_particles(&[1, 3, 1]),
        Err(DemError::DuplicateIndex {
            what: "particle",
            index: 1
        })
    );
    assert_eq!(
        w.reorder_particles(&[0, 1, 2]),
        Err(DemError::WrongCount {
            what: "particle order",
            len: 3,
            expected: 5
        })
    );
    assert!(matches!(
        w.reorder_particles(&[0, 1, 2, 2, 4]),
        Err(DemError::DuplicateIndex { index: 2, .. })
    ));
    assert!(matches!(
        w.reorder_particles(&[0, 1, 2, 3, 7]),
        Err(DemError::NoSuchIndex { index: 7, .. })
    ));
    assert!(matches!(
        w.remove_wall(2),
        Err(DemError::NoSuchIndex {
            what: "wall",
            index: 2,
            count: 2
        })
    ));
    assert!(matches!(
        w.remove_walls(&[0, 0]),
        Err(DemError::DuplicateIndex { what: "wall", .. })
    ));
    let e = w.remove_particles(&[9]).unwrap_err().to_string();
    assert!(e.contains("particle 9 does not exist"), "{e}");
    assert_eq!(w.state(), before);
    // Removing nothing, or reordering to the same order, is no edit at all.
    assert!(w.remove_particles(&[]).unwrap().is_identity());
    assert!(w.reorder_particles(&[0, 1, 2, 3, 4]).unwrap().is_identity());
    assert_eq!(w.state(), before);
}

/// The mutable view cannot change lengths; what it changes is seen by the next step.
#[test]
fn the_mutable_view_writes_slices() {
    let mut w = sheared_row(3);
    let view = w.particles_mut();
    assert_eq!(view.len(), 3);
    view.velocity[1] = DVec3::ZERO;
    view.position[2].z += 1.0;
    assert_eq!(view.radius[0], R);
    assert_eq!(w.particles().velocity[1], DVec3::ZERO);
    w.step().unwrap();
    assert_eq!(w.particles().len(), 3);
}

//! Rigid triangle-mesh bodies: one contact per local minimum, the same physics as an
//! analytic wall, momentum exchange with free bodies.

mod common;

use std::sync::Arc;

use approx::assert_relative_eq;
use carve_dem::mesh::{box_mesh, MeshContact};
use carve_dem::{
    ContactParams, MaterialTable, MeshShape, Mobility, ParticleSpec, Particles, RigidBody, World,
    WorldConfig,
};
use common::*;
use glam::{DMat3, DQuat, DVec3};

/// A flat square of side `a` in z = 0, normal +z, split into n × n quads (2 triangles each).
fn grid_plane(a: f64, n: usize) -> MeshShape {
    let mut v = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            v.push(DVec3::new(
                -a / 2.0 + a * i as f64 / n as f64,
                -a / 2.0 + a * j as f64 / n as f64,
                0.0,
            ));
        }
    }
    let mut t = Vec::new();
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    MeshShape::new(v, t, "grid plane").unwrap()
}

fn contacts(shape: &MeshShape, p: DVec3, r: f64) -> Vec<MeshContact> {
    let mut out = Vec::new();
    shape.sphere_contacts(p, r, &mut out);
    out
}

#[test]
fn one_contact_on_a_flat_face_edge_or_vertex() {
    let plane = grid_plane(0.2, 10); // 20 mm cells, triangles smaller than the contact disc
    let r = R;
    let h = r - 1e-5;
    // Above a triangle's interior, a shared edge, and a vertex shared by six triangles.
    for p in [
        DVec3::new(0.003, -0.004, h),
        DVec3::new(0.01, 0.005, h),
        DVec3::new(0.0, 0.0, h),
        DVec3::new(0.02, 0.02, h),
    ] {
        let c = contacts(&plane, p, r);
        assert_eq!(c.len(), 1, "at {p}: {c:?}");
        assert_relative_eq!(c[0].normal.z, 1.0, epsilon = 1e-12);
        assert_relative_eq!(c[0].distance, h, epsilon = 1e-15);
    }
    // Below the plane (behind its face): no contact from a one-sided surface.
    assert!(contacts(&plane, DVec3::new(0.003, 0.004, -h), r).is_empty());
}

#[test]
fn convex_edge_and_corner_of_a_box_give_one_contact() {
    let (v, t) = box_mesh(DVec3::new(0.05, 0.05, 0.01));
    let b = MeshShape::new(v, t, "box").unwrap();
    // Off the +x/+z edge, along the diagonal.
    let d = DVec3::new(1.0, 0.0, 1.0).normalize();
    let p = DVec3::new(0.05, 0.01, 0.01) + d * (R - 1e-4);
    let c = contacts(&b, p, R);
    assert_eq!(c.len(), 1, "{c:?}");
    assert_relative_eq!(c[0].normal, d, epsilon = 1e-9);
    // Off the corner.
    let d = DVec3::ONE.normalize();
    let c = contacts(&b, DVec3::new(0.05, 0.05, 0.01) + d * (R - 1e-4), R);
    assert_eq!(c.len(), 1, "{c:?}");
    assert_relative_eq!(c[0].normal, d, epsilon = 1e-9);
    // Resting on the top face near, but not over, the edge: only the face.
    let c = contacts(&b, DVec3::new(0.049, 0.0, 0.01 + R - 1e-4), R);
    assert_eq!(c.len(), 1);
    assert_relative_eq!(c[0].normal.z, 1.0, epsilon = 1e-12);
}

#[test]
fn concave_corner_gives_one_contact_per_face() {
    // Floor z = 0 (x > 0) and wall x = 0 (z > 0), facing into the corner.
    let v = vec![
        DVec3::new(0.0, -0.1, 0.0),
        DVec3::new(0.1, -0.1, 0.0),
        DVec3::new(0.1, 0.1, 0.0),
        DVec3::new(0.0, 0.1, 0.0),
        DVec3::new(0.0, -0.1, 0.1),
        DVec3::new(0.0, 0.1, 0.1),
    ];
    let t = vec![[0, 1, 2], [0, 2, 3], [0, 3, 5], [0, 5, 4]];
    let shape = MeshShape::new(v, t, "corner").unwrap();
    let c = contacts(&shape, DVec3::new(R - 1e-4, 0.0, R - 1e-4), R);
    assert_eq!(c.len(), 2, "{c:?}");
    let mut normals: Vec<DVec3> = c.iter().map(|c| c.normal).collect();
    normals.sort_by(|a, b| a.x.partial_cmp(&b.x).unwrap());
    assert_relative_eq!(normals[0], DVec3::Z, epsilon = 1e-12);
    assert_relative_eq!(normals[1], DVec3::X, epsilon = 1e-12);
}

/// A sphere on a tilted, finely triangulated mesh plane behaves as on the analytic plane
/// wall: the same resting overlap, the same sliding acceleration while it crosses many
/// triangle edges and vertices.
#[test]
fn mesh_plane_matches_plane_wall() {
    let mu = 0.2;
    let p = ContactParams::paper_particle().with_friction(mu);
    let th = 30.0_f64.to_radians();
    let g = 9.81;
    let cfg = WorldConfig::default().with_gravity(DVec3::new(g * th.sin(), 0.0, -g * th.cos()));
    let start = DVec3::new(-0.09, 0.013, R - M * g * th.cos() / p.k_n);
    // Analytic wall.
    let mut wall_world = world(cfg, p, one(start), floor());
    // Mesh plane (kinematic body, material 1).
    let plane = Arc::new(grid_plane(0.4, 40));
    let body = RigidBody::kinematic(plane, 1, DVec3::ZERO, DQuat::IDENTITY);
    let mut mesh_world = World::new(cfg, materials(p), one(start), vec![], vec![body]).unwrap();
    for _ in 0..10_000 {
        let a = wall_world.step().unwrap();
        let b = mesh_world.step().unwrap();
        assert_eq!(a.wall_contacts, 1);
        assert_eq!(
            b.body_contacts, 1,
            "exactly one mesh contact at t = {}",
            b.time
        );
    }
    let (pw, pm) = (wall_world.particles(), mesh_world.particles());
    assert_relative_eq!(pw.position[0].z, pm.position[0].z, epsilon = 1e-12);
    assert_relative_eq!(pw.position[0].x, pm.position[0].x, max_relative = 1e-9);
    assert_relative_eq!(pw.velocity[0].x, pm.velocity[0].x, max_relative = 1e-9);
    // And both slide at g (sin θ − μ cos θ) (0.1 s; the first steps build the spring).
    let a = g * (th.sin() - mu * th.cos());
    assert_relative_eq!(pm.velocity[0].x, a * 0.1, max_relative = 2e-3);
    // The body felt the opposite force.
    let f = mesh_world.bodies()[0].contact_force;
    assert_relative_eq!(f.z, -M * g * th.cos(), max_relative = 1e-6);
    // Friction drags the plane down the slope, as the plane holds the sphere back.
    assert_relative_eq!(f.x, mu * M * g * th.cos(), max_relative = 1e-6);
}

/// A free box resting on four fixed spheres: at rest the contact force carries its weight
/// and its pose settles.
#[test]
fn free_box_rests_on_fixed_spheres() {
    let p = ContactParams::paper_particle();
    let mut mats = MaterialTable::new();
    let snow = mats.add("snow");
    let board = mats.add("board");
    mats.set_pair(snow, snow, p).unwrap();
    mats.set_pair(snow, board, p).unwrap();
    let mut ps = Particles::new();
    for (x, y) in [(-0.03, -0.03), (0.03, -0.03), (0.03, 0.03), (-0.03, 0.03)] {
        let mut s = ParticleSpec::at_rest(DVec3::new(x, y, 0.0), R, M, snow);
        s.mobility = Mobility::Fixed;
        ps.push(s).unwrap();
    }
    let h = DVec3::new(0.05, 0.05, 0.005);
    let (v, t) = box_mesh(h);
    let mass = 0.05;
    let inertia = DMat3::from_diagonal(DVec3::new(
        mass * (4.0 * h.y * h.y + 4.0 * h.z * h.z) / 12.0,
        mass * (4.0 * h.x * h.x + 4.0 * h.z * h.z) / 12.0,
        mass * (4.0 * h.x * h.x + 4.0 * h.y * h.y) / 12.0,
    ));
    let shape = Arc::new(MeshShape::new(v, t, "box").unwrap());
    let body = RigidBody::free(
        shape,
        board,
        mass,
        DVec3::ZERO,
        inertia,
        DVec3::new(0.0, 0.0, R + h.z + 1e-5),
        DQuat::IDENTITY,
    )
    .unwrap();
    let mut w = World::new(WorldConfig::default(), mats, ps, vec![], vec![body]).unwrap();
    w.run(50_000).unwrap();
    let b = &w.bodies()[0];
    assert_relative_eq!(b.contact_force.z, mass * 9.81, max_relative = 1e-6);
    assert!(b.velocity.length() < 1e-8);
    // Each sphere carries a quarter of the weight: overlap m g / (4 k_n).
    assert_relative_eq!(
        R + h.z - b.position.z,
        mass * 9.81 / (4.0 * p.k_n),
        max_relative = 1e-4
    );
}

/// A particle hitting a free body without gravity: the total linear momentum of particle
/// plus body is conserved, and the body turns when hit off-centre.
#[test]
fn particle_body_collision_conserves_momentum() {
    let p = ContactParams::paper_particle().with_friction(0.3);
    let h = DVec3::new(0.03, 0.03, 0.03);
    let (v, t) = box_mesh(h);
    let mass = 2e-3;
    let inertia = DMat3::from_diagonal(DVec3::splat(mass * 8.0 * h.x * h.x / 12.0));
    let shape = Arc::new(MeshShape::new(v, t, "cube").unwrap());
    let body = RigidBody::free(
        shape,
        1,
        mass,
        DVec3::ZERO,
        inertia,
        DVec3::ZERO,
        DQuat::IDENTITY,
    )
    .unwrap();
    let mut ps = Particles::new();
    let mut s = ParticleSpec::at_rest(DVec3::new(-h.x - R - 1e-4, 0.01, 0.0), R, M, 0);
    s.velocity = DVec3::new(1.0, 0.2, 0.0);
    ps.push(s).unwrap();
    let cfg = WorldConfig::default().with_gravity(DVec3::ZERO);
    let mut w = World::new(cfg, materials(p), ps, vec![], vec![body]).unwrap();
    let before = M * w.particles().velocity[0] + mass * w.bodies()[0].velocity;
    let mut touched = 0;
    for _ in 0..3_000 {
        touched += w.step().unwrap().body_contacts;
    }
    assert!(touched > 0);
    let after = M * w.particles().velocity[0] + mass * w.bodies()[0].velocity;
    assert!(
        (after - before).length() < 1e-15,
        "momentum changed by {:e}",
        (after - before).length()
    );
    assert!(
        w.bodies()[0].angular_velocity.z.abs() > 1e-3,
        "an off-centre hit must turn the body"
    );
}

//! Criterion benches of the solver on small beds (the paper-scale case is
//! `cargo xtask bench`).

use carve_dem::lattice::hex_monolayer;
use carve_dem::{
    ContactParams, MaterialTable, ParticleSpec, Particles, PlaneWall, World, WorldConfig,
};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::DVec3;

fn slope_bed(count: usize) -> World {
    let th = 23f64.to_radians();
    let cfg =
        WorldConfig::default().with_gravity(DVec3::new(9.81 * th.sin(), 0.0, -9.81 * th.cos()));
    let mut m = MaterialTable::new();
    let snow = m.add("snow");
    let base = m.add("base");
    m.set_pair(snow, snow, ContactParams::paper_particle())
        .unwrap();
    m.set_pair(
        snow,
        base,
        ContactParams::paper_particle().with_friction(0.5),
    )
    .unwrap();
    let (sites, _) = hex_monolayer(count, 7e-3, 0.6, 0.4, 7e-3).unwrap();
    let mut ps = Particles::new();
    for x in sites {
        ps.push(ParticleSpec::at_rest(x, 7e-3, 1.1e-4, snow))
            .unwrap();
    }
    let walls = vec![PlaneWall::new(DVec3::ZERO, DVec3::Z, base).unwrap()];
    let mut w = World::new(cfg, m, ps, walls, vec![]).unwrap();
    w.run(500).unwrap();
    w
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    let world = slope_bed(1_000);
    g.throughput(Throughput::Elements(world.particles().len() as u64 * 10));
    g.bench_function("slope-monolayer-1000x10", |b| {
        let mut w = world.clone();
        b.iter(|| w.run(10).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

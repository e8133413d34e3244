//! The `paper-bed` benchmark case built from this crate alone, so that the solver can be
//! timed (and profiled) without building the rest of the workspace. Same bed as
//! `cargo xtask bench --case paper-bed` (crates/jobs/src/bench.rs): Table 2's 22,821 spheres
//! as a hexagonal monolayer on the 23° slope, base μ = 0.5, four side walls, settled
//! 3,000 steps, then `STEPS` steps timed per thread count.
//!
//! `cargo run --release -p carve-dem --example paper_bed -- [STEPS] [THREADS,..] [SETTLE] [bed|pour] [COUNT]`
//!
//! Prints one JSON object per thread count, with a checksum of the final state (the bits
//! of every position and velocity) so that two builds can be compared for identical
//! results.

use std::time::Instant;

use carve_dem::scenes;

/// User + system CPU time of this process (s), from /proc (Linux); NaN elsewhere. On a
/// loaded machine it moves far less than the wall time.
fn cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the command name (which ends with ')'): utime and stime are 14 and 15.
    let rest = &stat[stat.rfind(')').map_or(0, |p| p + 2)..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |k: usize| {
        f.get(k)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (ticks(11) + ticks(12)) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: u64 = args.first().map_or(2_000, |s| s.parse().expect("STEPS"));
    let threads: Vec<usize> = args.get(1).map_or(vec![1, 2], |s| {
        s.split(',').map(|t| t.parse().expect("THREADS")).collect()
    });
    let settle: u64 = args.get(2).map_or(3_000, |s| s.parse().expect("SETTLE"));
    let case = args.get(3).map_or("bed", String::as_str);
    let count: usize = args.get(4).map_or(22_821, |s| s.parse().expect("COUNT"));
    let mut world = if case == "pour" {
        scenes::pour(20)
    } else {
        scenes::paper_bed(count)
    }
    .expect("the scene builds");
    world.run(settle).unwrap();
    for t in threads {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap();
        pool.install(|| {
            let mut w = world.clone();
            let (t0, c0) = (Instant::now(), cpu_s());
            let last = w.run(steps).unwrap();
            let wall_s = t0.elapsed().as_secs_f64();
            let cpu = cpu_s() - c0;
            let n = w.particles().len();
            println!(
                "{{\"case\":\"{case}\",\"particles\":{n},\"steps\":{steps},\"threads\":{t},\"wall_s\":{wall_s:.4},\"cpu_s\":{cpu:.2},\"particle_steps_per_s\":{:.4e},\"contacts\":{},\"max_speed\":{:e},\"checksum\":\"{:016x}\"}}",
                n as f64 * steps as f64 / wall_s,
                last.pair_contacts + last.wall_contacts,
                last.max_speed,
                w.motion_checksum()
            );
        });
    }
}

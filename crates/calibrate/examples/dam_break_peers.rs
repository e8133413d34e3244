//! The dam-break angle-of-repose test of `scenarios/calibration/default.ron` (a
//! quasi-2D slot, Table 2 spheres behind a division plate that is lifted) run from the
//! same settled packings by carve under several contact-law readings, by LAMMPS
//! `gran/hooke/history` and by LIGGGHTS 3.8 `tangential history`, so that each reading
//! can be checked against the code it is named after (`docs/bench/peers/README.md`, "dam-break"; driver
//! `docs/bench/peers/run_dambreak.sh`).
//!
//!   cargo run --release -p carve-calibrate --example dam_break_peers -- export DIR [SEEDS] [FLOW_S] [SNOW.ron]
//!   (LAMMPS runs each DIR/seed-N.data with docs/bench/peers/in.dambreak.lmp, LIGGGHTS
//!   each DIR/seed-N.lig.data with docs/bench/peers/in.dambreak.lig)
//!   cargo run --release -p carve-calibrate --example dam_break_peers -- measure DIR
//!
//! `export` settles each seed's fill with every particle integrated (no sleeping, as
//! LAMMPS has none) under the LAMMPS reading, writes the settled packing as a LAMMPS data
//! file and the plate's box and motion as `DIR/seed-N.vars` (LAMMPS `-var` arguments);
//! for LIGGGHTS the same packing with four atom types (`seed-N.lig.data`), the plate as
//! a box mesh (`seed-N.plate.stl`) and `seed-N.lig.vars`;
//! then runs carve's flow of `FLOW_S` seconds (default 1.5) from that packing under each
//! reading and writes the measured angles to `DIR/carve.json`. `SNOW.ron` replaces the
//! calibration file's Table 2 material (e.g. `scenarios/calibrated/snow.ron`). `measure` reads the
//! peers' final dumps (LAMMPS `DIR/seed-N.dump`, LIGGGHTS `DIR/seed-N.lig.dump`, each
//! where present), measures them with the same `measure` function and prints one table
//! per peer.

use std::path::{Path, PathBuf};

use carve_calibrate::{build_world, measure, Calibration, PlateRemoval, SnowMaterial};
use carve_dem::{ContactLaw, FrictionCapNormal, RollingModel, TangentialModel, World};
use glam::DVec3;
use rayon::prelude::*;

/// A contact-law reading of the comparison.
struct Reading {
    name: &'static str,
    law: ContactLaw,
}

fn readings() -> Vec<Reading> {
    let law = |tangential, cap_normal| {
        ContactLaw::default()
            .with_tangential(tangential)
            .with_cap_normal(cap_normal)
            .with_rolling(RollingModel::PaperThreshold)
    };
    vec![
        // What LAMMPS gran/hooke/history + fix nve computes: the cap on spring + dashpot,
        // mu |F_n|; no rotation (the paper's mu_r never lets a particle turn under this
        // cap, and fix nve does not integrate rotation).
        Reading {
            name: "HistoryTotalCap, abs(F_n) (LAMMPS reading)",
            law: law(
                TangentialModel::HistoryTotalCap,
                FrictionCapNormal::Absolute,
            ),
        },
        Reading {
            name: "HistoryTotalCap, max(F_n, 0)",
            law: law(
                TangentialModel::HistoryTotalCap,
                FrictionCapNormal::Compressive,
            ),
        },
        Reading {
            name: "HistorySpringCap, max(F_n, 0) (carve default)",
            law: law(
                TangentialModel::HistorySpringCap,
                FrictionCapNormal::Compressive,
            ),
        },
        // What LIGGGHTS 3.8 `tangential history` + fix nve computes: the cap on the
        // spring alone (dashpot only while sticking), xmu * fabs(Fn).
        Reading {
            name: "HistorySpringCap, abs(F_n) (LIGGGHTS reading)",
            law: law(
                TangentialModel::HistorySpringCap,
                FrictionCapNormal::Absolute,
            ),
        },
    ]
}

/// The longest settling behind the plate (s).
const SETTLE_MAX_S: f64 = 1.0;

fn config_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/calibration/default.ron")
}

fn material(start: &SnowMaterial, law: ContactLaw) -> SnowMaterial {
    SnowMaterial { law, ..*start }
}

/// The plate's box and lift: (lower corner, upper corner, speed m/s, time it moves s).
fn plate_motion(world: &World, cal: &Calibration) -> Result<(DVec3, DVec3, f64, f64), String> {
    let (lo, hi) = world.bodies()[0].world_aabb();
    let p = &cal.test.plate;
    if p.removal != PlateRemoval::Lift {
        return Err("only the Lift plate removal is exported to LAMMPS".into());
    }
    // As carve's calibration: the plate rises its own height, then stops.
    Ok((lo, hi, p.speed_m_s, (hi.z - lo.z) / p.speed_m_s))
}

/// Settles seed `seed` behind the plate: until every particle is slower than the settle
/// rest speed for its rest time, or for `SETTLE_MAX_S` (without sleeping, a rattler in
/// the packing may never fall below 5 mm/s; what LAMMPS starts from is this state either
/// way).
fn settle(cal: &Calibration, mat: &SnowMaterial, seed: u64) -> Result<World, String> {
    let mut w = build_world(&cal.test, mat, seed).map_err(|e| e.to_string())?;
    let rest = &cal.test.settle;
    let mut quiet_since = None;
    loop {
        let s = w.step().map_err(|e| e.to_string())?;
        let t = w.time();
        if s.max_speed < rest.rest_speed_m_s {
            let since = *quiet_since.get_or_insert(t);
            if t >= rest.min_time_s && t - since >= rest.rest_time_s {
                return Ok(w);
            }
        } else {
            quiet_since = None;
        }
        if t >= SETTLE_MAX_S {
            eprintln!(
                "seed {seed}: settled for {t:.2} s, max speed {:.2e} m/s",
                s.max_speed
            );
            return Ok(w);
        }
    }
}

/// Lifts the plate and runs `flow_s` seconds; returns the heap's angle (degrees) and the
/// largest speed at the end (m/s).
fn flow(w: &mut World, cal: &Calibration, flow_s: f64) -> Result<(f64, f64), String> {
    let (_, _, speed, t_clear) = plate_motion(w, cal)?;
    let dt = w.config().dt;
    let steps = (flow_s / dt).round() as u64;
    let mut max_speed = 0.0;
    for k in 0..steps {
        let t = k as f64 * dt;
        w.body_mut(0).map_err(|e| e.to_string())?.velocity = if t < t_clear {
            DVec3::Z * speed
        } else {
            DVec3::ZERO
        };
        max_speed = w.step().map_err(|e| e.to_string())?.max_speed;
    }
    let p = w.particles();
    let fit = measure(&p.position, &p.radius, &cal.test.measure).map_err(|e| e.to_string())?;
    Ok((fit.angle_deg, max_speed))
}

fn export(dir: &Path, seeds: u64, flow_s: f64, snow: Option<&Path>) -> Result<(), String> {
    let mut cal = Calibration::load(&config_path()).map_err(|e| e.to_string())?;
    if let Some(path) = snow {
        cal.start = SnowMaterial::load(path).map_err(|e| e.to_string())?;
    }
    cal.test.sleep = false;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let rs = readings();
    let rows: Vec<Result<serde_json::Value, String>> = (1..=seeds)
        .into_par_iter()
        .map(|seed| {
            let packing = settle(&cal, &material(&cal.start, rs[0].law), seed)?;
            let data = dir.join(format!("seed-{seed}.data"));
            carve_dem::lammps::write_data(&data, packing.particles(), 2, 0.05)
                .map_err(|e| e.to_string())?;
            let (lo, hi, speed, t_clear) = plate_motion(&packing, &cal)?;
            let m = &cal.start;
            // What both peers' inputs take alike: springs, friction, container, plate
            // motion, step.
            let shared = format!(
                "-var kn {kn} -var kt {kt} -var mu {mu} \
                 -var mu_floor {floor_mu} -var mu_wall {mu_wall} -var mu_plate {mu_plate} \
                 -var length {len} -var depth {depth} \
                 -var speed {speed} -var tclear {t_clear} -var dt {dt} -var nsteps {n}",
                kn = m.k_n,
                kt = m.k_s,
                mu = m.mu_dynamic,
                floor_mu = cal.test.boundaries.floor_mu.unwrap_or(m.mu_dynamic),
                mu_wall = cal.test.boundaries.wall_mu.unwrap_or(m.mu_dynamic),
                mu_plate = cal.test.boundaries.plate_mu.unwrap_or(m.mu_dynamic),
                len = cal.test.container.length_m,
                depth = cal.test.container.depth_m,
                dt = cal.test.dt_s,
                n = (flow_s / cal.test.dt_s).round() as u64,
            );
            let vars = format!(
                "-var data {data} -var out {out} \
                 -var gn {gn} -var gt {gt} -var gnw {gnw} -var gtw {gtw} \
                 -var pxlo {} -var pxhi {} -var pylo {} -var pyhi {} -var pzlo {} -var pzhi {} \
                 {shared}",
                lo.x,
                hi.x,
                lo.y,
                hi.y,
                lo.z,
                hi.z,
                data = data.display(),
                out = dir.join(format!("seed-{seed}.dump")).display(),
                // LAMMPS's dashpots are m_eff * gamma: m/2 for a pair, m against a wall.
                gn = m.eta_n / (m.mass_kg / 2.0),
                gt = m.eta_s / (m.mass_kg / 2.0),
                gnw = m.eta_n / m.mass_kg,
                gtw = m.eta_s / m.mass_kg,
            );
            std::fs::write(dir.join(format!("seed-{seed}.vars")), vars + "\n")
                .map_err(|e| e.to_string())?;
            // LIGGGHTS (in.dambreak.lig): the same packing with four atom types (1
            // particles, 2 floor, 3 end and side walls, 4 plate), the plate as a closed
            // box mesh, dashpots in N*s/m (absolute_damping: eta for pairs and walls alike).
            let lig_data = dir.join(format!("seed-{seed}.lig.data"));
            carve_dem::lammps::write_data(&lig_data, packing.particles(), 4, 0.05)
                .map_err(|e| e.to_string())?;
            let stl = dir.join(format!("seed-{seed}.plate.stl"));
            std::fs::write(&stl, box_stl(lo, hi))
                .map_err(|e| format!("{}: {e}", stl.display()))?;
            let lig_vars = format!(
                "-var data {data} -var out {out} -var plate {stl} \
                 -var gn {gn} -var gt {gt} {shared}",
                data = lig_data.display(),
                out = dir.join(format!("seed-{seed}.lig.dump")).display(),
                stl = stl.display(),
                gn = m.eta_n,
                gt = m.eta_s,
            );
            std::fs::write(dir.join(format!("seed-{seed}.lig.vars")), lig_vars + "\n")
                .map_err(|e| e.to_string())?;
            let state = packing.export_state();
            let mut angles = Vec::new();
            for r in &rs {
                let mut w = build_world(&cal.test, &material(&cal.start, r.law), seed)
                    .map_err(|e| e.to_string())?;
                w.import_state(&state).map_err(|e| e.to_string())?;
                let (angle, v_end) = flow(&mut w, &cal, flow_s)?;
                eprintln!("seed {seed}: {}: {angle:.2} deg (max speed at the end {v_end:.2e} m/s)", r.name);
                angles.push(serde_json::json!({"reading": r.name, "angle_deg": angle, "max_speed_end_m_s": v_end}));
            }
            Ok(serde_json::json!({"seed": seed, "particles": packing.particles().len(), "carve": angles}))
        })
        .collect();
    let rows: Vec<serde_json::Value> = rows.into_iter().collect::<Result<_, _>>()?;
    let out = serde_json::json!({
        "flow_s": flow_s,
        "material": snow.map_or("Table 2 (scenarios/calibration/default.ron)".to_string(), |p| p.display().to_string()),
        "seeds": rows,
    });
    std::fs::write(
        dir.join("carve.json"),
        serde_json::to_string_pretty(&out).unwrap(),
    )
    .map_err(|e| e.to_string())?;
    Ok(())
}

/// The box `lo`..`hi` as an ASCII STL of twelve triangles, normals outward (the
/// LIGGGHTS plate, `fix mesh/surface`).
fn box_stl(lo: DVec3, hi: DVec3) -> String {
    let c = |i: usize| {
        DVec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        )
    };
    // Each face as four corner indices, counter-clockwise seen from outside.
    let faces = [
        [0, 2, 3, 1], // z = lo
        [4, 5, 7, 6], // z = hi
        [0, 1, 5, 4], // y = lo
        [2, 6, 7, 3], // y = hi
        [0, 4, 6, 2], // x = lo
        [1, 3, 7, 5], // x = hi
    ];
    let mut s = String::from("solid plate\n");
    for f in faces {
        for t in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
            let (a, b, d) = (c(t[0]), c(t[1]), c(t[2]));
            let n = (b - a).cross(d - a).normalize();
            s += &format!(
                "  facet normal {:e} {:e} {:e}\n    outer loop\n",
                n.x, n.y, n.z
            );
            for v in [a, b, d] {
                s += &format!("      vertex {:.17e} {:.17e} {:.17e}\n", v.x, v.y, v.z);
            }
            s += "    endloop\n  endfacet\n";
        }
    }
    s + "endsolid plate\n"
}

/// Positions and radii of a LAMMPS `write_dump ... custom id x y z radius` file.
fn read_dump(path: &Path) -> Result<(Vec<DVec3>, Vec<f64>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let mut pos = Vec::new();
    let mut rad = Vec::new();
    for l in lines.by_ref() {
        if l.starts_with("ITEM: ATOMS") {
            break;
        }
    }
    for (k, l) in lines.enumerate() {
        let v: Vec<f64> = l
            .split_whitespace()
            .map(|s| s.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{} atom line {}: {e}", path.display(), k + 1))?;
        if v.len() < 5 {
            return Err(format!(
                "{} atom line {}: {} fields, want id x y z radius",
                path.display(),
                k + 1,
                v.len()
            ));
        }
        pos.push(DVec3::new(v[1], v[2], v[3]));
        rad.push(v[4]);
    }
    Ok((pos, rad))
}

/// Mean, sample sd and 95 % half-width (Student t) of `a`.
fn mean_ci95(a: &[f64]) -> Result<carve_harness::stats::MeanCi, String> {
    carve_harness::stats::mean_ci95(a).ok_or_else(|| "at least two seeds are needed".into())
}

/// A peer code whose final dumps `measure` reads: `seed-N.{suffix}`.
struct Peer {
    /// The label of the paired-difference row ("minus NAME").
    name: &'static str,
    /// The peer's column header.
    column: &'static str,
    suffix: &'static str,
}

const PEERS: [Peer; 2] = [
    Peer {
        name: "LAMMPS",
        column: "LAMMPS gran/hooke/history",
        suffix: "dump",
    },
    Peer {
        name: "LIGGGHTS",
        column: "LIGGGHTS 3.8 tangential history",
        suffix: "lig.dump",
    },
];

fn measure_dir(dir: &Path) -> Result<(), String> {
    let path = dir.join("carve.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let carve: serde_json::Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let seeds = carve["seeds"].as_array().ok_or("carve.json: no seeds")?;
    let first = seeds.first().ok_or("carve.json: no seeds")?["seed"]
        .as_u64()
        .ok_or("carve.json: seed")?;
    let mut printed = 0;
    for peer in &PEERS {
        if !dir.join(format!("seed-{first}.{}", peer.suffix)).exists() {
            continue;
        }
        if printed > 0 {
            println!();
        }
        peer_table(seeds, dir, peer)?;
        printed += 1;
    }
    if printed == 0 {
        return Err(format!(
            "{}: no peer dumps (seed-{first}.dump or seed-{first}.lig.dump)",
            dir.display()
        ));
    }
    Ok(())
}

/// The table of one peer code against carve's readings, paired by packing.
fn peer_table(seeds: &[serde_json::Value], dir: &Path, peer: &Peer) -> Result<(), String> {
    let cal = Calibration::load(&config_path()).map_err(|e| e.to_string())?;
    let names: Vec<String> = seeds[0]["carve"]
        .as_array()
        .ok_or("carve.json: no readings")?
        .iter()
        .map(|r| r["reading"].as_str().unwrap_or("?").to_string())
        .collect();
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len() + 1];
    println!("| seed | {} | {} |", peer.column, names.join(" | "));
    println!("|---:|---:|{}", "---:|".repeat(names.len()));
    for s in seeds {
        let seed = s["seed"].as_u64().ok_or("carve.json: seed")?;
        let (pos, rad) = read_dump(&dir.join(format!("seed-{seed}.{}", peer.suffix)))?;
        let fit = measure(&pos, &rad, &cal.test.measure).map_err(|e| e.to_string())?;
        columns[0].push(fit.angle_deg);
        let mut row = format!("| {seed} | {:.2} |", fit.angle_deg);
        for (k, r) in s["carve"]
            .as_array()
            .ok_or("carve.json: readings")?
            .iter()
            .enumerate()
        {
            let a = r["angle_deg"].as_f64().ok_or("carve.json: angle")?;
            columns[k + 1].push(a);
            row += &format!(" {a:.2} |");
        }
        println!("{row}");
    }
    let mut row = "| mean ± sd |".to_string();
    for c in &columns {
        let ci = mean_ci95(c)?;
        row += &format!(" {:.2} ± {:.2} |", ci.mean, ci.sd);
    }
    println!("{row}");
    // Paired by packing: each reading minus the peer, mean and its 95 % interval.
    print!("| minus {}, paired (95 %) | – |", peer.name);
    for c in &columns[1..] {
        let d: Vec<f64> = c.iter().zip(&columns[0]).map(|(a, b)| a - b).collect();
        let ci = mean_ci95(&d)?;
        print!(" {:+.2} ± {:.2} |", ci.mean, ci.half_width);
    }
    println!();
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: dam_break_peers export DIR [SEEDS] [FLOW_S] [SNOW.ron] | measure DIR";
    let result = match args.first().map(String::as_str) {
        Some("export") if args.len() >= 2 => {
            let seeds = args
                .get(2)
                .map_or(Ok(10), |s| s.parse())
                .map_err(|e| format!("SEEDS: {e}"));
            let flow_s = args
                .get(3)
                .map_or(Ok(1.5), |s| s.parse())
                .map_err(|e| format!("FLOW_S: {e}"));
            let snow = args.get(4).map(Path::new);
            seeds.and_then(|n| flow_s.and_then(|f| export(Path::new(&args[1]), n, f, snow)))
        }
        Some("measure") if args.len() >= 2 => measure_dir(Path::new(&args[1])),
        _ => Err(usage.to_string()),
    };
    if let Err(e) = result {
        eprintln!("dam_break_peers: {e}");
        std::process::exit(1);
    }
}

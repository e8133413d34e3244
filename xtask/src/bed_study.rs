//! `cargo xtask bed-study`: the three paper boards on each reading of the DEM bed that
//! the paper leaves open (how the bed is made, its base, the rolling law, the particle
//! friction), side by side (`docs/bed-study.md`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use carve_bed::{Base, Layout};
use carve_dem::RollingModel;
use carve_plot::{Chart, Figure, Panel, Rgb};
use carve_scenario::{Scenario, SnowModel};
use serde::Serialize;

/// Usage of `cargo xtask bed-study`.
pub const USAGE: &str = "usage: cargo xtask bed-study [--quick] [--readings A,B,..] [--boards r600,r1000,rst] [--seeds 1,2,..] [--mirror] [--out DIR]

  bed-study  the three paper boards on each reading of the DEM bed (docs/bed-study.md):
             writes study.md, study.csv, study.json, trajectories.png/.svg and
             grooves.png/.svg into --out (default out/bed-study, or out/bed-study-quick),
             and each run's scenario, timeseries and groove under DIR/<reading>/<board>/
          --quick     reduced beds (the <board>-dem-quick.ron slopes, the particle count
                      scaled with the bed's area)
          --readings  a comma-separated subset of the readings (default all):
                      monolayer, poured, poured-rough, strip, strip-rough,
                      poured-rough-roll-milli, poured-rough-roll-free, poured-rough-calibrated,
                      strip-rough-calibrated, poured-rough-calibrated-ride-table2 (the
                      calibrated packing ridden with Table 2's friction)
          --packing   only settle (or load) each reading's bed and print its first-layer
                      cover, share above the first layer and depth; no board runs
          --seeds     the pour's seeds (default 1): each poured or strip reading is run on a
                      bed poured from each seed, so the table shows the packing's scatter
          --mirror    also run each board with its ballast mirrored across the centre line,
                      on the same bed: half the difference of the two lateral offsets is the
                      turn toward the loaded side, half their sum the packing's push
                      (study.md's turn table, turns.png/.svg)";

/// How the rolling law is read.
#[derive(Clone, Copy, Debug, Serialize)]
enum Rolling {
    /// Eq. (3)-(4) with Table 2's μ_r = 28.6: the particles never turn.
    Literal,
    /// Eq. (3)-(4) with μ_r × 10⁻³ = 0.0286.
    Milli,
    /// No rolling resistance.
    Free,
}

/// Which particle friction.
#[derive(Clone, Copy, Debug, Serialize)]
enum Friction {
    /// Table 2's μ_t = 0.12.
    Table2,
    /// The friction of the material `cargo xtask calibrate` wrote
    /// (scenarios/calibrated/snow.ron), with the bed's law.
    Calibrated,
    /// Settled with the calibrated friction, ridden with Table 2's (the bed's
    /// `ride_friction`): the calibrated packing, Table 2's friction under the board,
    /// so that the friction's share of the difference between the two readings shows
    /// apart from the packing's.
    CalibratedRideTable2,
}

/// One reading of the bed.
#[derive(Clone, Copy, Debug, Serialize)]
struct Reading {
    name: &'static str,
    layout: Layout,
    base: Base,
    rolling: Rolling,
    friction: Friction,
}

/// Width of the strip readings, m: the spring model's boards stay within 30 mm of the
/// axis at 0.8 s, so ±0.2 m holds every path with the board's half-width and a margin.
const STRIP_WIDTH_M: f64 = 0.4;

impl Reading {
    /// The pour's seed (0 for the monolayer).
    fn seed(&self) -> u64 {
        match self.layout {
            Layout::Poured { seed } | Layout::Strip { seed, .. } => seed,
            Layout::HexMonolayer => 0,
        }
    }

    /// The same reading poured from `seed`.
    fn with_seed(mut self, seed: u64) -> Self {
        match &mut self.layout {
            Layout::Poured { seed: s } | Layout::Strip { seed: s, .. } => *s = seed,
            Layout::HexMonolayer => {}
        }
        self
    }
}

fn readings() -> Vec<Reading> {
    let plane = Base::FrictionPlane { mu: 0.5 };
    let rough = Base::RoughParticles { mu: 0.5 };
    let poured = Layout::Poured { seed: 1 };
    let strip = Layout::Strip {
        width_m: STRIP_WIDTH_M,
        seed: 1,
    };
    let r = |name, layout, base, rolling, friction| Reading {
        name,
        layout,
        base,
        rolling,
        friction,
    };
    use Friction::*;
    use Rolling::*;
    vec![
        r("monolayer", Layout::HexMonolayer, plane, Literal, Table2),
        r("poured", poured, plane, Literal, Table2),
        r("poured-rough", poured, rough, Literal, Table2),
        r("strip", strip, plane, Literal, Table2),
        r("strip-rough", strip, rough, Literal, Table2),
        r("poured-rough-roll-milli", poured, rough, Milli, Table2),
        r("poured-rough-roll-free", poured, rough, Free, Table2),
        r(
            "poured-rough-calibrated",
            poured,
            rough,
            Literal,
            Calibrated,
        ),
        r("strip-rough-calibrated", strip, rough, Literal, Calibrated),
        r(
            "poured-rough-calibrated-ride-table2",
            poured,
            rough,
            Literal,
            CalibratedRideTable2,
        ),
    ]
}

/// What one board did on one reading.
#[derive(Clone, Debug, Default, Serialize)]
struct Row {
    reading: String,
    board: String,
    /// Whether the board ran with its ballast mirrored across the centre line
    /// (`--mirror`).
    mirrored: bool,
    /// The pour's seed (0 for the monolayer, which has none).
    seed: u64,
    /// Why the run did not finish, if it did not.
    error: Option<String>,
    particles: usize,
    /// Board centre at 0.8 s, m, and its speed, m/s.
    x_m: f64,
    y_m: f64,
    speed_m_s: f64,
    /// Largest |edge| and |attack| angle, degrees.
    max_edge_deg: f64,
    max_attack_deg: f64,
    /// Groove: deepest mean depth along a line parallel to the path, and the width (m)
    /// over which the mean depth is at least half of it; particles moved > 1 mm.
    groove_depth_m: f64,
    groove_width_m: f64,
    moved: usize,
    /// Mean fraction of the mobile particles awake during the run.
    awake_fraction: f64,
    /// The settled bed: the first layer's cover of the bed's area (projected discs),
    /// the share of the particles above the first layer, and the bed's depth in
    /// particle diameters (lowest to highest centre, plus one).
    cover: f64,
    upper_share: f64,
    layers: f64,
    /// Wall time of preparing the run (settling or loading the bed), and of the run, s.
    bed_wall_s: f64,
    run_wall_s: f64,
    /// The board centre's path (x, y), m, every 10 ms.
    #[serde(skip)]
    path: Vec<(f64, f64)>,
    /// Groove depth by lateral offset from the path, (m, m).
    #[serde(skip)]
    depth_by_offset: Vec<(f64, f64)>,
}

impl Row {
    /// The board's name in the tables, "(mirrored)" added for a mirrored ballast.
    fn label(&self) -> String {
        if self.mirrored {
            format!("{} (mirrored)", self.board)
        } else {
            self.board.clone()
        }
    }
}

/// Parses the arguments and runs the study.
pub fn run(args: &[String]) -> Result<(), String> {
    let mut quick = false;
    let mut out: Option<PathBuf> = None;
    let mut only: Option<Vec<String>> = None;
    let mut boards = vec!["r600".to_string(), "r1000".into(), "rst".into()];
    let mut seeds = vec![1u64];
    let mut packing_only = false;
    let mut mirror = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().cloned().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--quick" => quick = true,
            "--packing" => packing_only = true,
            "--mirror" => mirror = true,
            "--out" => out = Some(PathBuf::from(value("--out")?)),
            "--readings" => only = Some(list(&value("--readings")?)),
            "--boards" => boards = list(&value("--boards")?),
            "--seeds" => {
                let v = value("--seeds")?;
                seeds = list(&v)
                    .iter()
                    .map(|s| s.parse::<u64>().ok())
                    .collect::<Option<Vec<_>>>()
                    .filter(|s| !s.is_empty())
                    .ok_or(format!(
                        "--seeds: '{v}' is not a list of whole numbers like 1,2,3"
                    ))?;
            }
            "-h" | "--help" => {
                println!("{USAGE}");
                return Ok(());
            }
            other => return Err(format!("unknown option '{other}'\n{USAGE}")),
        }
    }
    let all = readings();
    let chosen: Vec<Reading> = match &only {
        None => all.clone(),
        Some(names) => names
            .iter()
            .map(|n| {
                all.iter().find(|r| r.name == n).copied().ok_or(format!(
                    "--readings: unknown reading '{n}' (valid: {})",
                    all.iter().map(|r| r.name).collect::<Vec<_>>().join(", ")
                ))
            })
            .collect::<Result<_, _>>()?,
    };
    for b in &boards {
        if !["r600", "r1000", "rst"].contains(&b.as_str()) {
            return Err(format!(
                "--boards: unknown board '{b}' (valid: r600, r1000, rst)"
            ));
        }
    }
    let out = out.unwrap_or_else(|| {
        PathBuf::from(if quick {
            "out/bed-study-quick"
        } else {
            "out/bed-study"
        })
    });
    std::fs::create_dir_all(&out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let started = Instant::now();
    let mut rows = Vec::new();
    // Each poured reading once per seed; the monolayer has no seed.
    let mut runs: Vec<Reading> = Vec::new();
    for r in &chosen {
        match r.layout {
            Layout::HexMonolayer => runs.push(*r),
            _ => runs.extend(seeds.iter().map(|&s| r.with_seed(s))),
        }
    }
    if packing_only {
        for r in &runs {
            let (sc, path) = scenario_for(r, "r600", quick)?;
            match packing(&sc, &path) {
                Ok((cover, upper, layers)) => println!(
                    "{} (seed {}): first-layer cover {:.1} %, {:.1} % of the particles above it, {layers:.1} diameters deep",
                    r.name,
                    r.seed(),
                    cover * 100.0,
                    upper * 100.0
                ),
                Err(e) => println!("{} (seed {}): {e}", r.name, r.seed()),
            }
        }
        return Ok(());
    }
    for r in &runs {
        let mut bed_failed: Option<String> = None;
        let sides: &[bool] = if mirror { &[false, true] } else { &[false] };
        for (b, &mirrored) in boards
            .iter()
            .flat_map(|b| sides.iter().map(move |m| (b, m)))
        {
            // The three boards share one bed: a bed that cannot settle fails them all.
            let row = match &bed_failed {
                Some(e) => Row {
                    reading: r.name.into(),
                    board: b.clone(),
                    mirrored,
                    seed: r.seed(),
                    error: Some(e.clone()),
                    ..Row::default()
                },
                None => run_one(r, b, mirrored, quick, &out),
            };
            if let Some(e) = &row.error {
                if e.contains("did not settle") {
                    bed_failed = Some(e.clone());
                }
            }
            match &row.error {
                None => eprintln!(
                    "bed-study {} (seed {}) {}{}: at 0.8 s x = {:.4} m, y = {:+.4} m, {:.3} m/s; max edge {:.2} deg, attack {:.2} deg; groove {:.2} mm deep, {:.0} mm wide; {} moved; {:.0} % awake; bed {:.1} s, run {:.1} s",
                    r.name,
                    r.seed(),
                    b,
                    if mirrored { " (ballast mirrored)" } else { "" },
                    row.x_m,
                    row.y_m,
                    row.speed_m_s,
                    row.max_edge_deg,
                    row.max_attack_deg,
                    row.groove_depth_m * 1e3,
                    row.groove_width_m * 1e3,
                    row.moved,
                    row.awake_fraction * 100.0,
                    row.bed_wall_s,
                    row.run_wall_s
                ),
                Some(e) => eprintln!("bed-study {} (seed {}) {}: failed: {e}", r.name, r.seed(), b),
            }
            rows.push(row);
            // Written after every run, so an interrupted study keeps what it measured.
            write_tables(&out, &chosen, &rows, quick)?;
        }
    }
    write_figures(&out, &chosen, &rows)?;
    eprintln!(
        "bed-study: {} runs in {:.0} s; wrote {}",
        rows.len(),
        started.elapsed().as_secs_f64(),
        out.join("study.md").display()
    );
    Ok(())
}

fn list(v: &str) -> Vec<String> {
    v.split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

/// The scenario of `board` on `reading`: the shipped paper DEM scenario (or its reduced
/// bed) with the reading's bed fields.
fn scenario_for(
    reading: &Reading,
    board: &str,
    quick: bool,
) -> Result<(Scenario, PathBuf), String> {
    let full = PathBuf::from(format!("scenarios/paper/{board}-dem.ron"));
    let path = if quick {
        PathBuf::from(format!("scenarios/paper/{board}-dem-quick.ron"))
    } else {
        full.clone()
    };
    let mut sc = carve_scenario::load(&path).map_err(|e| e.to_string())?;
    let paper = carve_scenario::load(&full).map_err(|e| e.to_string())?;
    let SnowModel::Dem { bed: paper_bed, .. } = &paper.snow else {
        return Err(format!("{}: not a DEM scenario", full.display()));
    };
    let (paper_count, paper_slope) = (paper_bed.particles, paper.slope.clone());
    let slope = sc.slope.clone();
    let SnowModel::Dem { bed, material, .. } = &mut sc.snow else {
        return Err(format!("{}: not a DEM scenario", path.display()));
    };
    bed.layout = reading.layout;
    bed.base = reading.base;
    // The paper's count over the paper's bed area; a reduced slope keeps its density.
    let area = |width: f64, length: f64| reading.layout.half_width(width) * 2.0 * length;
    bed.particles = (paper_count as f64 * area(slope.width_m, slope.length_m)
        / area(paper_slope.width_m, paper_slope.length_m))
    .round() as usize;
    match reading.rolling {
        Rolling::Literal => {}
        Rolling::Milli => bed.particle_contact.mu_roll *= 1e-3,
        Rolling::Free => bed.law.rolling = RollingModel::None,
    }
    let table2 = carve_bed::SnowMaterial::table2();
    if let Friction::Table2 = reading.friction {
        bed.particle_contact.mu_static = table2.mu_static;
        bed.particle_contact.mu_dynamic = table2.mu_dynamic;
    }
    if let Friction::Calibrated | Friction::CalibratedRideTable2 = reading.friction {
        // The calibrated friction with the bed's own law: the material file's law (the
        // spring-only cap) would let particles spin up (docs/dem-bed.md), and its angle
        // of repose under the total cap is within the seed spread (docs/calibration.md).
        let file = Path::new("scenarios/calibrated/snow.ron");
        let m = carve_calibrate::SnowMaterial::load(file).map_err(|e| e.to_string())?;
        bed.particle_contact.mu_static = m.mu_static;
        bed.particle_contact.mu_dynamic = m.mu_dynamic;
        *material = None;
    }
    if let Friction::CalibratedRideTable2 = reading.friction {
        bed.ride_friction = Some(carve_bed::RideFriction {
            mu_static: Some(table2.mu_static),
            mu_dynamic: Some(table2.mu_dynamic),
            ..Default::default()
        });
    }
    if !matches!(reading.layout, Layout::HexMonolayer) {
        // A poured bed compacts for a second or two (particles above the first layer's
        // voids wedge it apart and drop); deeper strips take longer.
        bed.settle_max_s = 4.0;
    }
    if !matches!(reading.rolling, Rolling::Literal) {
        // Spheres that roll do not come to rest on a slope; 2 s shows it at half the cost.
        bed.settle_max_s = 2.0;
    }
    // A board ploughing a loose bed squeezes particles harder than the monolayer does:
    // overlaps near 0.2 r are physical here, not a blow-up (docs/bed-study.md).
    bed.max_overlap_ratio = 0.6;
    Ok((sc, path))
}

fn run_one(reading: &Reading, board: &str, mirrored: bool, quick: bool, out: &Path) -> Row {
    let mut row = Row {
        reading: reading.name.into(),
        board: board.into(),
        mirrored,
        seed: reading.seed(),
        ..Row::default()
    };
    if let Err(e) = run_into(reading, board, quick, out, &mut row) {
        row.error = Some(e);
    }
    row
}

fn run_into(
    reading: &Reading,
    board: &str,
    quick: bool,
    out: &Path,
    row: &mut Row,
) -> Result<(), String> {
    let dir = out
        .join(format!("{}-seed{}", reading.name, reading.seed()))
        .join(if row.mirrored {
            format!("{board}-mirrored")
        } else {
            board.to_string()
        });
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let (mut sc, path) = scenario_for(reading, board, quick)?;
    if row.mirrored {
        sc.board = mirrored_board(&path, &sc, &dir)?;
    }
    if let SnowModel::Dem { bed, .. } = &sc.snow {
        row.particles = bed.particles;
    }
    // The resolved scenario, runnable with `carve run` from the repository's root.
    let mut written = sc.clone();
    let folder = path.parent().unwrap_or(Path::new("."));
    let absolute = |p: &Path| std::fs::canonicalize(folder.join(p)).unwrap_or(folder.join(p));
    written.board = absolute(&sc.board);
    if let SnowModel::Dem {
        material: Some(m), ..
    } = &mut written.snow
    {
        *m = absolute(m);
    }
    let text = ron::ser::to_string_pretty(&written, ron::ser::PrettyConfig::default())
        .map_err(|e| e.to_string())?;
    carve_io::write_atomic(dir.join("scenario.ron"), text + "\n").map_err(|e| e.to_string())?;

    let t0 = Instant::now();
    let mut prepared = sc.prepare(&path).map_err(|e| e.to_string())?;
    row.bed_wall_s = t0.elapsed().as_secs_f64();
    (row.cover, row.upper_share, row.layers) = packing(&sc, &path)?;
    let (mut awake_sum, mut awake_n) = (0.0, 0usize);
    let t1 = Instant::now();
    let result = carve_ride::run(
        &prepared.body,
        prepared.snow.as_mut(),
        &prepared.start,
        &prepared.config,
        &mut |p: &carve_ride::Progress| {
            if let Some(f) = p.note.as_deref().and_then(awake_fraction) {
                awake_sum += f;
                awake_n += 1;
            }
        },
    )
    .map_err(|e| e.to_string())?;
    row.run_wall_s = t1.elapsed().as_secs_f64();
    row.awake_fraction = awake_sum / awake_n.max(1) as f64;
    let at = result
        .at_report
        .ok_or("the run ended before 0.8 s".to_string())?;
    row.x_m = at.state.origin.x;
    row.y_m = at.state.origin.y;
    row.speed_m_s = at.centre_velocity.length();
    row.max_edge_deg = result.max_abs_edge.to_degrees();
    row.max_attack_deg = result.max_abs_attack.to_degrees();
    row.path = result
        .samples
        .iter()
        .step_by(10)
        .map(|s| (s.state.origin.x, s.state.origin.y))
        .collect();
    let path_xy: Vec<(f64, f64)> = result
        .samples
        .iter()
        .map(|s| (s.state.origin.x, s.state.origin.y))
        .collect();
    let csv = dir.join("timeseries.csv");
    let mut f = carve_io::AtomicFile::create(&csv).map_err(|e| e.to_string())?;
    carve_scenario::output::write_timeseries(&mut f, &result)
        .map_err(|e| format!("cannot write {}: {e}", csv.display()))?;
    f.commit().map_err(|e| e.to_string())?;
    prepared
        .snow
        .write_outputs(&dir, &path_xy)
        .map_err(|e| e.to_string())?;
    let groove: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("groove.json")).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    row.moved = groove["moved_particles"].as_u64().unwrap_or(0) as usize;
    row.groove_depth_m = groove["groove_depth_m"].as_f64().unwrap_or(0.0);
    row.depth_by_offset = groove["depth_by_offset_m"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|p| Some((p[0].as_f64()?, p[1].as_f64()?)))
                .collect()
        })
        .unwrap_or_default();
    row.groove_width_m = half_depth_width(&row.depth_by_offset);
    let summary = carve_scenario::output::summary(&prepared, &result, row.run_wall_s);
    carve_io::write_atomic(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())? + "\n",
    )
    .map_err(|e| e.to_string())?;
    Ok(())
}

/// Writes the board of `sc` (a scenario read from `path`) with its ballast mirrored
/// across the centre line into `dir/board.ron`, and returns that file's path.
fn mirrored_board(path: &Path, sc: &Scenario, dir: &Path) -> Result<PathBuf, String> {
    let file = path.parent().unwrap_or(Path::new(".")).join(&sc.board);
    let board = carve_board::Board::from_file(&file).map_err(|e| e.to_string())?;
    let spec = board.spec.with_ballast_mirrored();
    let text = ron::ser::to_string_pretty(&spec, ron::ser::PrettyConfig::default())
        .map_err(|e| e.to_string())?;
    let out = dir.join("board.ron");
    carve_io::write_atomic(
        &out,
        format!(
            "// {} with its ballast mirrored across the centre line (cargo xtask bed-study --mirror).\n{text}\n",
            file.display()
        ),
    )
    .map_err(|e| e.to_string())?;
    Ok(std::fs::canonicalize(&out).unwrap_or(out))
}

/// Cover, share above the first layer and depth in diameters of the settled bed of `sc`
/// (read back from the cache that preparing the run filled).
fn packing(sc: &Scenario, path: &Path) -> Result<(f64, f64, f64), String> {
    let SnowModel::Dem { bed, material, .. } = &sc.snow else {
        return Err("not a DEM scenario".into());
    };
    let mut bed = (**bed).clone();
    let folder = path.parent().unwrap_or(Path::new("."));
    if let Some(m) = material {
        carve_scenario::apply_material(&mut bed, &folder.join(m))?;
    }
    let geom = sc.slope.geometry();
    let (state, _) = carve_bed::settled_state(
        &bed,
        &geom,
        geom.gravity(),
        carve_scenario::bed_cache_root(),
        &mut |_| {},
    )
    .map_err(|e| e.to_string())?;
    let r = bed.radius_m;
    let z: Vec<f64> = state.position[..bed.particles]
        .iter()
        .map(|p| p.z)
        .collect();
    let lo = z.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = z.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // A particle resting on others sits at least ~1.15 r higher than one beside them.
    let first = z.iter().filter(|&&z| z < lo + r).count();
    let area = bed.layout.half_width(geom.width_m) * 2.0 * geom.length_m;
    Ok((
        first as f64 * std::f64::consts::PI * r * r / area,
        1.0 - first as f64 / bed.particles as f64,
        (hi - lo) / (2.0 * r) + 1.0,
    ))
}

/// The fraction in a DEM bed's progress note ("N of M particles awake").
pub fn awake_fraction(note: &str) -> Option<f64> {
    let mut w = note.split_whitespace();
    let n: f64 = w.next()?.parse().ok()?;
    if w.next()? != "of" {
        return None;
    }
    let m: f64 = w.next()?.parse().ok()?;
    (m > 0.0).then(|| n / m)
}

/// Width (m) of the band of lateral offsets whose mean depth is at least half the
/// deepest, around the deepest offset; 0 when nothing sank.
fn half_depth_width(by_offset: &[(f64, f64)]) -> f64 {
    let Some((k, &(_, deepest))) = by_offset
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
    else {
        return 0.0;
    };
    if deepest <= 0.0 {
        return 0.0;
    }
    let half = deepest / 2.0;
    let mut lo = k;
    while lo > 0 && by_offset[lo - 1].1 >= half {
        lo -= 1;
    }
    let mut hi = k;
    while hi + 1 < by_offset.len() && by_offset[hi + 1].1 >= half {
        hi += 1;
    }
    // Each sampled offset stands for its share of the spacing.
    let step = if by_offset.len() > 1 {
        by_offset[1].0 - by_offset[0].0
    } else {
        0.0
    };
    (by_offset[hi].0 - by_offset[lo].0) + step
}

fn write_tables(out: &Path, readings: &[Reading], rows: &[Row], quick: bool) -> Result<(), String> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# The DEM bed's readings, three boards each{}\n\nWritten by `cargo xtask bed-study{}` (docs/bed-study.md). Board centre at 0.8 s; angles are the largest magnitudes over the run; the groove is the deepest mean drop of the snow surface along a line parallel to the path (offsets −80..80 mm in 10 mm steps) and the width over which the mean drop is at least half of that; awake is the mean fraction of mobile particles integrated.\n",
        if quick { " (reduced beds)" } else { "" },
        if quick { " --quick" } else { "" }
    );
    let _ = writeln!(
        md,
        "| reading | layout | base | rolling | friction |\n| --- | --- | --- | --- | --- |"
    );
    for r in readings {
        let _ = writeln!(
            md,
            "| {} | {:?} | {:?} | {:?} | {:?} |",
            r.name, r.layout, r.base, r.rolling, r.friction
        );
    }
    let _ = writeln!(
        md,
        "\n| reading | seed | board | particles | x (m) | y (mm) | speed (m/s) | max edge (°) | max attack (°) | groove depth (mm) | groove width (mm) | moved | awake | first-layer cover | above it | depth (diameters) | bed (s) | run (s) |\n| --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    let mut csv = String::from("reading,seed,board,mirrored,particles,error,x_m,y_m,speed_m_s,max_edge_deg,max_attack_deg,groove_depth_m,groove_width_m,moved,awake_fraction,cover,upper_share,layers,bed_wall_s,run_wall_s\n");
    for r in rows {
        if let Some(e) = &r.error {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | failed: {} |||||||||||",
                r.reading,
                r.seed,
                r.label(),
                r.particles,
                e.replace('|', "/")
            );
        } else {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {:.4} | {:+.1} | {:.3} | {:.2} | {:.2} | {:.2} | {:.0} | {} | {:.0} % | {:.0} % | {:.0} % | {:.1} | {:.1} | {:.1} |",
                r.reading,
                r.seed,
                r.label(),
                r.particles,
                r.x_m,
                r.y_m * 1e3,
                r.speed_m_s,
                r.max_edge_deg,
                r.max_attack_deg,
                r.groove_depth_m * 1e3,
                r.groove_width_m * 1e3,
                r.moved,
                r.awake_fraction * 100.0,
                r.cover * 100.0,
                r.upper_share * 100.0,
                r.layers,
                r.bed_wall_s,
                r.run_wall_s
            );
        }
        let _ = writeln!(
            csv,
            "{},{},{},{},{},\"{}\",{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.reading,
            r.seed,
            r.board,
            r.mirrored,
            r.particles,
            r.error.clone().unwrap_or_default().replace('"', "'"),
            r.x_m,
            r.y_m,
            r.speed_m_s,
            r.max_edge_deg,
            r.max_attack_deg,
            r.groove_depth_m,
            r.groove_width_m,
            r.moved,
            r.awake_fraction,
            r.cover,
            r.upper_share,
            r.layers,
            r.bed_wall_s,
            r.run_wall_s
        );
    }
    // Over the seeds: mean and sample standard deviation of each reading and board.
    let mut groups: Vec<(&str, &str, bool)> = Vec::new();
    for r in rows.iter().filter(|r| r.error.is_none()) {
        let key = (r.reading.as_str(), r.board.as_str(), r.mirrored);
        if !groups.contains(&key) {
            groups.push(key);
        }
    }
    let _ = writeln!(
        md,
        "\nOver the pour's seeds (mean ± sample standard deviation):\n\n| reading | board | seeds | x (m) | y (mm) | max edge (°) | max attack (°) | groove depth (mm) |\n| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |"
    );
    for (reading, board, mirrored) in groups {
        let g: Vec<&Row> = rows
            .iter()
            .filter(|r| {
                r.error.is_none()
                    && r.reading == reading
                    && r.board == board
                    && r.mirrored == mirrored
            })
            .collect();
        let board = g[0].label();
        let stat = |f: &dyn Fn(&Row) -> f64, scale: f64| -> String {
            let v: Vec<f64> = g.iter().map(|r| f(r) * scale).collect();
            match mean_and_sd(&v) {
                (m, Some(sd)) => format!("{m:.3} ± {sd:.3}"),
                (m, None) => format!("{m:.3}"),
            }
        };
        let _ = writeln!(
            md,
            "| {reading} | {board} | {} | {} | {} | {} | {} | {} |",
            g.len(),
            stat(&|r| r.x_m, 1.0),
            stat(&|r| r.y_m, 1e3),
            stat(&|r| r.max_edge_deg, 1.0),
            stat(&|r| r.max_attack_deg, 1.0),
            stat(&|r| r.groove_depth_m, 1e3)
        );
    }
    write_pour_orders(&mut md, rows);
    let turns = turns(rows);
    write_turn_tables(&mut md, &turns);
    let write = |name: &str, text: String| {
        carve_io::write_atomic(out.join(name), text).map_err(|e| e.to_string())
    };
    write("study.md", md)?;
    write("study.csv", csv)?;
    write(
        "study.json",
        serde_json::to_string_pretty(&serde_json::json!({
            "quick": quick, "readings": readings, "rows": rows, "turns": turns
        }))
        .map_err(|e| e.to_string())?
            + "\n",
    )
}

/// The boards in the order of their sidecut radius, tightest first: the order in which
/// the paper's DEM boards turn.
const TURN_ORDER: [&str; 3] = ["r600", "r1000", "rst"];

/// One board on one pour, run as built and with its ballast mirrored (`--mirror`).
#[derive(Clone, Debug, Serialize)]
struct Turn {
    reading: String,
    seed: u64,
    board: String,
    /// Lateral offset at 0.8 s as built (the ballast toward +Y) and mirrored, m.
    y_m: f64,
    y_mirrored_m: f64,
    /// The turn toward the loaded side, (y − y_mirrored) / 2, m: the part of the offset
    /// that follows the ballast's side.
    turn_m: f64,
    /// The packing's push, (y + y_mirrored) / 2, m: the part both runs share.
    packing_m: f64,
}

/// Pairs each board's run with its mirrored run on the same reading and pour.
fn turns(rows: &[Row]) -> Vec<Turn> {
    let ok = |r: &&Row| r.error.is_none();
    rows.iter()
        .filter(ok)
        .filter(|r| !r.mirrored)
        .filter_map(|a| {
            let b = rows.iter().filter(ok).find(|b| {
                b.mirrored && b.reading == a.reading && b.seed == a.seed && b.board == a.board
            })?;
            Some(Turn {
                reading: a.reading.clone(),
                seed: a.seed,
                board: a.board.clone(),
                y_m: a.y_m,
                y_mirrored_m: b.y_m,
                turn_m: 0.5 * (a.y_m - b.y_m),
                packing_m: 0.5 * (a.y_m + b.y_m),
            })
        })
        .collect()
}

/// The turn table of study.md: each pair of runs, then per board the mean ± standard
/// deviation over the pours and on how many pours the turns keep the sidecut's order.
fn write_turn_tables(md: &mut String, turns: &[Turn]) {
    if turns.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "\n## The turn toward the loaded side\n\nEach board ran twice on the same bed: as built (its ballast toward +Y) and with its ballast mirrored across the centre line. Half the difference of the two lateral offsets at 0.8 s is the turn toward the loaded side; half their sum is the push the packing under the path gives both runs alike (docs/bed-study.md).\n\n| reading | seed | board | y as built (mm) | y mirrored (mm) | turn toward the loaded side (mm) | packing's push (mm) |\n| --- | ---: | --- | ---: | ---: | ---: | ---: |"
    );
    for t in turns {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:+.1} | {:+.1} | {:+.1} | {:+.1} |",
            t.reading,
            t.seed,
            t.board,
            t.y_m * 1e3,
            t.y_mirrored_m * 1e3,
            t.turn_m * 1e3,
            t.packing_m * 1e3
        );
    }
    let _ = writeln!(
        md,
        "\nOver the pours (mean ± sample standard deviation, smallest and largest):\n\n| reading | board | pours | turn (mm) | smallest, largest (mm) | packing's push (mm) |\n| --- | --- | ---: | ---: | ---: | ---: |"
    );
    for reading in distinct(turns.iter().map(|t| t.reading.as_str())) {
        let of = |board: &str, seed: u64| {
            turns
                .iter()
                .find(|t| t.reading == reading && t.seed == seed && t.board == board)
                .map(|t| t.turn_m)
        };
        let boards: Vec<&str> = TURN_ORDER
            .iter()
            .copied()
            .filter(|b| turns.iter().any(|t| t.reading == reading && t.board == *b))
            .collect();
        for &board in &boards {
            let here = |f: fn(&Turn) -> f64| -> Vec<f64> {
                turns
                    .iter()
                    .filter(|t| t.reading == reading && t.board == board)
                    .map(f)
                    .collect()
            };
            let turn = here(|t| t.turn_m * 1e3);
            let push = here(|t| t.packing_m * 1e3);
            let lo = turn.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = turn.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let _ = writeln!(
                md,
                "| {reading} | {board} | {} | {} | {lo:+.1}, {hi:+.1} | {} |",
                turn.len(),
                mean_sd_text(&turn),
                mean_sd_text(&push)
            );
        }
        // On how many pours the turns keep the sidecut's order, for the boards run there.
        let seeds = distinct(
            turns
                .iter()
                .filter(|t| t.reading == reading)
                .map(|t| t.seed),
        );
        let (mut kept, mut complete) = (0, 0);
        let mut boards_run: Vec<&str> = Vec::new();
        for &seed in &seeds {
            let on: Vec<(&str, f64)> = boards
                .iter()
                .filter_map(|&b| Some((b, of(b, seed)?)))
                .collect();
            if on.len() < 2 {
                continue;
            }
            boards_run = on.iter().map(|(b, _)| *b).collect();
            complete += 1;
            if on.windows(2).all(|w| w[0].1 > w[1].1) {
                kept += 1;
            }
        }
        if complete > 0 {
            let _ = writeln!(
                md,
                "\n{reading}: the turn orders {} on {kept} of {complete} pours.",
                boards_run.join(" > ")
            );
        }
        for (a, b) in sidecut_pairs(&boards) {
            if let Some((more, n)) = pours_where_more(&seeds, |s| of(a, s), |s| of(b, s)) {
                let _ = writeln!(
                    md,
                    "{reading}: {a} turns more than {b} on {more} of {n} pours."
                );
            }
        }
    }
}

/// A number read off one run, larger where the paper's trend puts the tighter sidecut.
type Metric = fn(&Row) -> f64;

/// On how many pours each trend of the paper's DEM runs holds for every pair of boards
/// (a board's value on a pour: the mean of its runs there, as built and mirrored): a
/// deeper groove, a slower run (smaller x at 0.8 s), larger edge and attack angles for
/// the tighter sidecut.
fn write_pour_orders(md: &mut String, rows: &[Row]) {
    let ok: Vec<&Row> = rows.iter().filter(|r| r.error.is_none()).collect();
    let metrics: [(&str, Metric); 4] = [
        ("cuts a deeper groove", |r| r.groove_depth_m),
        ("runs slower", |r| -r.x_m),
        ("tilts further (max edge)", |r| r.max_edge_deg),
        ("yaws further (max attack)", |r| r.max_attack_deg),
    ];
    let mut lines = Vec::new();
    for reading in distinct(ok.iter().map(|r| r.reading.as_str())) {
        let seeds = distinct(ok.iter().filter(|r| r.reading == reading).map(|r| r.seed));
        let mean = |board: &str, seed: u64, f: Metric| {
            let v: Vec<f64> = ok
                .iter()
                .filter(|r| r.reading == reading && r.seed == seed && r.board == board)
                .map(|r| f(r))
                .collect();
            (!v.is_empty()).then(|| mean_and_sd(&v).0)
        };
        let present: Vec<&str> = TURN_ORDER
            .iter()
            .copied()
            .filter(|b| ok.iter().any(|r| r.reading == reading && r.board == *b))
            .collect();
        for (what, f) in metrics {
            let parts: Vec<String> = sidecut_pairs(&present)
                .into_iter()
                .filter_map(|(a, b)| {
                    let (more, n) = pours_where_more(&seeds, |s| mean(a, s, f), |s| mean(b, s, f))?;
                    Some(format!("{a} than {b} on {more} of {n}"))
                })
                .collect();
            if !parts.is_empty() {
                lines.push(format!("- {reading}: {what}: {}", parts.join("; ")));
            }
        }
    }
    if !lines.is_empty() {
        let _ = writeln!(
            md,
            "\nThe tighter sidecut, pour by pour (a board's value on a pour: the mean of its runs there):\n\n{}",
            lines.join("\n")
        );
    }
}

/// The distinct items of `items`, in the order they first come.
fn distinct<T: PartialEq>(items: impl IntoIterator<Item = T>) -> Vec<T> {
    let mut out = Vec::new();
    for x in items {
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out
}

/// Every pair of `boards` (given tightest sidecut first), the tighter first.
fn sidecut_pairs<'a>(boards: &[&'a str]) -> Vec<(&'a str, &'a str)> {
    let mut out = Vec::new();
    for (k, a) in boards.iter().enumerate() {
        out.extend(boards[k + 1..].iter().map(|b| (*a, *b)));
    }
    out
}

/// On how many of `seeds` `a`'s value exceeds `b`'s, of the pours that have both:
/// (more, pours), or `None` when no pour has both.
fn pours_where_more(
    seeds: &[u64],
    a: impl Fn(u64) -> Option<f64>,
    b: impl Fn(u64) -> Option<f64>,
) -> Option<(usize, usize)> {
    let both: Vec<bool> = seeds.iter().filter_map(|&s| Some(a(s)? > b(s)?)).collect();
    (!both.is_empty()).then(|| (both.iter().filter(|&&m| m).count(), both.len()))
}

/// Mean and sample standard deviation of `v` (no deviation for a single value).
fn mean_and_sd(v: &[f64]) -> (f64, Option<f64>) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd =
        (v.len() > 1).then(|| (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt());
    (m, sd)
}

/// "mean ± sd" of `v`, signed, to one decimal (the mean alone for one value).
fn mean_sd_text(v: &[f64]) -> String {
    match mean_and_sd(v) {
        (m, Some(sd)) => format!("{m:+.1} ± {sd:.1}"),
        (m, None) => format!("{m:+.1}"),
    }
}

fn write_figures(out: &Path, readings: &[Reading], rows: &[Row]) -> Result<(), String> {
    let colors = [Rgb(31, 119, 180), Rgb(214, 39, 40), Rgb(44, 160, 44)];
    let boards: Vec<String> = {
        let mut b: Vec<String> = rows.iter().map(|r| r.board.clone()).collect();
        b.dedup();
        b.sort();
        b.dedup();
        b
    };
    let color = |board: &str| colors[boards.iter().position(|b| b == board).unwrap_or(0) % 3];
    let mut traj = Vec::new();
    let mut grooves = Vec::new();
    for r in readings {
        let mut p = Chart::new(r.name)
            .x_label("x down the fall line (m)")
            .y_label("y across (mm)");
        let mut g = Chart::new(r.name)
            .x_label("offset from the path (mm)")
            .y_label("mean groove depth (mm)");
        for row in rows
            .iter()
            .filter(|x| x.reading == r.name && x.error.is_none())
        {
            let c = color(&row.board);
            let mut label = match row.seed {
                0 => row.board.to_uppercase(),
                s => format!("{} seed {s}", row.board.to_uppercase()),
            };
            if row.mirrored {
                label.push_str(" mirrored");
            }
            let path = row.path.iter().map(|&(x, y)| (x, y * 1e3)).collect();
            p = if row.mirrored {
                p.dashed(label.clone(), path, c)
            } else {
                p.line(label.clone(), path, c)
            };
            g = g.line(
                label,
                row.depth_by_offset
                    .iter()
                    .map(|&(o, d)| (o * 1e3, d * 1e3))
                    .collect(),
                c,
            );
        }
        traj.push(Panel::from(p));
        grooves.push(Panel::from(g));
    }
    let cols = readings.len().clamp(1, 4);
    let turns = turns(rows);
    if !turns.is_empty() {
        write_turn_figure(out, readings, &turns, &color)?;
    }
    for (name, panels, title) in [
        (
            "trajectories",
            traj,
            "Board centre paths on each bed reading",
        ),
        (
            "grooves",
            grooves,
            "Groove depth across the path on each bed reading",
        ),
    ] {
        let fig = Figure::grid(panels, cols).title(title);
        for ext in ["png", "svg"] {
            let p = out.join(format!("{name}.{ext}"));
            fig.save(&p)
                .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
        }
    }
    Ok(())
}

/// turns.png/.svg: each board's turn toward the loaded side on every pour (markers) and
/// their mean ± standard deviation (bars), one panel per reading.
fn write_turn_figure(
    out: &Path,
    readings: &[Reading],
    turns: &[Turn],
    color: &dyn Fn(&str) -> Rgb,
) -> Result<(), String> {
    let mut panels = Vec::new();
    for r in readings {
        let of: Vec<&Turn> = turns.iter().filter(|t| t.reading == r.name).collect();
        if of.is_empty() {
            continue;
        }
        let boards: Vec<&str> = TURN_ORDER
            .iter()
            .copied()
            .filter(|b| of.iter().any(|t| t.board == *b))
            .collect();
        let mut c = Chart::new(r.name)
            .x_label("board (dots: pours; bars: mean ± sd)")
            .y_label("turn toward the loaded side at 0.8 s (mm)")
            .legend(carve_plot::LegendPos::None)
            .x_range(-0.5, boards.len() as f64 - 0.5)
            .x_ticks(
                boards
                    .iter()
                    .enumerate()
                    .map(|(k, b)| (k as f64, b.to_uppercase()))
                    .collect(),
            );
        for (k, b) in boards.iter().enumerate() {
            let v: Vec<f64> = of
                .iter()
                .filter(|t| t.board == *b)
                .map(|t| t.turn_m * 1e3)
                .collect();
            let (m, sd) = mean_and_sd(&v);
            let sd = sd.unwrap_or(0.0);
            let x = k as f64;
            c = c
                .scatter(
                    format!("{} pours", b.to_uppercase()),
                    v.iter().map(|&y| (x + 0.15, y)).collect(),
                    color(b),
                    carve_plot::Marker::Circle,
                )
                .error_bars(
                    format!("{} mean ± sd", b.to_uppercase()),
                    vec![carve_plot::ErrorPoint {
                        x,
                        y: m,
                        lo: m - sd,
                        hi: m + sd,
                    }],
                    color(b),
                );
        }
        panels.push(Panel::from(c));
    }
    let cols = panels.len().clamp(1, 4);
    let fig = Figure::grid(panels, cols).title("Turn toward the loaded side");
    for ext in ["png", "svg"] {
        let p = out.join(format!("turns.{ext}"));
        fig.save(&p)
            .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(board: &str, seed: u64, mirrored: bool, y_mm: f64) -> Row {
        Row {
            reading: "poured".into(),
            board: board.into(),
            mirrored,
            seed,
            y_m: y_mm * 1e-3,
            ..Row::default()
        }
    }

    /// The turn is half the difference of the paired runs and the packing's push half
    /// their sum; a run without its mirror, or a failed one, pairs with nothing; the
    /// order counts follow the turns, not the raw offsets.
    #[test]
    fn mirrored_runs_split_the_offset_into_turn_and_push() {
        let mut failed = row("rst", 2, true, 0.0);
        failed.error = Some("did not settle".into());
        let rows = vec![
            row("r600", 1, false, 22.0),
            row("r600", 1, true, -91.0),
            row("rst", 1, false, -1.9),
            row("rst", 1, true, -16.9),
            row("r600", 2, false, 7.8),
            row("r600", 2, true, -23.7),
            row("rst", 2, false, 30.0),
            failed,
            row("r1000", 3, false, 5.0),
        ];
        let t = turns(&rows);
        assert_eq!(t.len(), 3, "{t:?}");
        let r600 = &t[0];
        assert_eq!((r600.board.as_str(), r600.seed), ("r600", 1));
        assert!((r600.turn_m - 56.5e-3).abs() < 1e-12);
        assert!((r600.packing_m + 34.5e-3).abs() < 1e-12);
        let mut md = String::new();
        write_turn_tables(&mut md, &t);
        // Seed 1 has both boards; seed 2 only R600 (Rst's mirror failed).
        assert!(md.contains("r600 > rst on 1 of 1 pours"), "{md}");
        assert!(
            md.contains("r600 turns more than rst on 1 of 1 pours"),
            "{md}"
        );
        assert!(md.contains("| poured | r600 | 2 | +36.1 ± 28.8 |"), "{md}");
        assert!(!md.contains("r1000"), "{md}");
        let mut orders = String::new();
        let mut deep: Vec<Row> = rows
            .iter()
            .filter(|r| r.board != "r1000")
            .cloned()
            .collect();
        for r in &mut deep {
            r.groove_depth_m = if r.board == "r600" { 2e-3 } else { 1e-3 };
            r.x_m = if r.board == "r600" { 0.8 } else { 0.85 };
            r.max_edge_deg = if r.seed == 1 { 1.0 } else { 0.0 };
        }
        write_pour_orders(&mut orders, &deep);
        // R600 and Rst share seeds 1 and 2 (seed 2's Rst from its one good run).
        for line in [
            "- poured: cuts a deeper groove: r600 than rst on 2 of 2",
            "- poured: runs slower: r600 than rst on 2 of 2",
            "- poured: tilts further (max edge): r600 than rst on 0 of 2",
        ] {
            assert!(orders.contains(line), "{line}: {orders}");
        }
        // Three boards on one pour: the full order and every pair, tighter first.
        let three = vec![
            row("r600", 1, false, 22.0),
            row("r600", 1, true, -91.0),
            row("r1000", 1, false, 1.2),
            row("r1000", 1, true, -54.9),
            row("rst", 1, false, -1.9),
            row("rst", 1, true, -16.9),
        ];
        let mut md3 = String::new();
        write_turn_tables(&mut md3, &turns(&three));
        for line in [
            "r600 > r1000 > rst on 1 of 1 pours",
            "r600 turns more than r1000 on 1 of 1",
            "r600 turns more than rst on 1 of 1",
            "r1000 turns more than rst on 1 of 1",
        ] {
            assert!(md3.contains(line), "{line}: {md3}");
        }
        let mut none = String::new();
        write_turn_tables(&mut none, &turns(&rows[..1]));
        assert!(none.is_empty());
    }
}

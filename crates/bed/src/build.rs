//! Laying and settling the bed, and keeping it in the cache.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};
use std::time::Instant;

use carve_dem::lattice::{hex_cover, hex_monolayer, pour_cloud};
use carve_dem::{
    ContactParams, MaterialId, MaterialTable, Mobility, ParticleSpec, Particles, PlaneWall,
    RigidBody, World, WorldConfig, WorldState,
};
use glam::DVec3;

use crate::cache::{self, CacheMiss};
use crate::error::BedError;
use crate::spec::{Base, BedSpec, Layout, RideFriction, SlopeGeometry};

/// Bumped whenever the meaning of a cached bed changes.
const BED_FORMAT: &str = "carve-bed v4 / carve-dem 0.1";

/// Material ids of a bed world.
#[derive(Clone, Copy, Debug)]
pub struct Materials {
    /// The particles.
    pub snow: MaterialId,
    /// The base plane.
    pub base: MaterialId,
    /// The containing walls.
    pub wall: MaterialId,
    /// The board.
    pub board: MaterialId,
}

/// Where a settled bed came from.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// Built now; a cache file was written (or could not be, with the reason).
    Built {
        /// Wall-clock seconds spent settling.
        wall_s: f64,
        /// Simulated seconds of settling.
        settle_s: f64,
        /// Why no cached bed was used (absent, or the reason it was unusable).
        cache: String,
    },
    /// Read from the cache file.
    Cached {
        /// The file.
        path: std::path::PathBuf,
    },
}

/// The most grid cells of 2.4 particle radii a bed's slope may have (the layouts lay the
/// slope out in such cells; the paper's slope has about 14,000).
pub const MAX_SLOPE_CELLS: f64 = 1e8;

/// Checks the spec's fields.
pub fn validate(spec: &BedSpec, geom: &SlopeGeometry) -> Result<(), BedError> {
    let pos = |field: &'static str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(BedError::Invalid {
                field,
                value: v.to_string(),
                valid: "must be finite and > 0".into(),
            })
        }
    };
    if !(geom.angle_deg > 0.0 && geom.angle_deg < 90.0) {
        return Err(BedError::Invalid {
            field: "slope.angle_deg",
            value: geom.angle_deg.to_string(),
            valid: "must be in (0, 90) degrees".into(),
        });
    }
    pos("slope.width_m", geom.width_m)?;
    pos("slope.length_m", geom.length_m)?;
    pos("radius_m", spec.radius_m)?;
    pos("mass_kg", spec.mass_kg)?;
    pos("settle_speed_m_s", spec.settle_speed_m_s)?;
    pos("settle_max_s", spec.settle_max_s)?;
    pos("settle_dt_s", spec.settle_dt_s)?;
    pos("skin_m", spec.skin_m)?;
    pos("max_overlap_ratio", spec.max_overlap_ratio)?;
    if spec.particles == 0 {
        return Err(BedError::Invalid {
            field: "particles",
            value: "0".into(),
            valid: "must be at least 1".into(),
        });
    }
    // Refuse up front what cannot fit in memory, before the layout's checks, which lay
    // the particles out. The layouts grid the slope in cells of 2.4 radii (the pour) or
    // of a particle (the hexagonal layers): a slope of too many such cells is refused.
    let cell = 2.4 * spec.radius_m;
    let cells = (geom.length_m / cell) * (geom.width_m / cell);
    if cells.is_nan() || cells > MAX_SLOPE_CELLS {
        return Err(BedError::Invalid {
            field: "radius_m",
            value: spec.radius_m.to_string(),
            valid: format!(
                "the {} m × {} m slope is about {cells:.3e} cells of 2.4 radii, more than the \
                 {MAX_SLOPE_CELLS:.0e} the bed's layouts may grid (about {:.1} GB): a smaller \
                 slope or larger particles",
                geom.length_m,
                geom.width_m,
                cells * 4.0 / 1e9
            ),
        });
    }
    // ~1 KB per particle in the solver, the rough base's fixed particles included.
    let base = match spec.base {
        Base::RoughParticles { .. } => {
            geom.length_m * geom.width_m / (2.0 * 3f64.sqrt() * spec.radius_m * spec.radius_m)
        }
        Base::FrictionPlane { .. } => 0.0,
    };
    let total = spec.particles as f64 + base;
    let bytes = total * 1024.0;
    let limit = 8u64 << 30;
    if bytes > limit as f64 {
        return Err(BedError::Invalid {
            field: "particles",
            value: spec.particles.to_string(),
            valid: format!(
                "needs about {bytes:.0} bytes for {total:.0} particles ({base:.0} of them the \
                 rough base's), more than the {limit} bytes this machine class allows"
            ),
        });
    }
    if !(spec.wall_mu.is_finite() && spec.wall_mu >= 0.0) {
        return Err(BedError::Invalid {
            field: "wall_mu",
            value: spec.wall_mu.to_string(),
            valid: "must be finite and >= 0".into(),
        });
    }
    let tan = geom.angle_deg.to_radians().tan();
    match spec.base {
        Base::FrictionPlane { mu } if !(mu.is_finite() && mu > tan) => {
            return Err(BedError::Invalid {
                field: "base.mu",
                value: mu.to_string(),
                valid: format!(
                    "must be finite and above tan(slope angle) = {tan:.3}: particles that cannot roll slide down a plane with less friction, and the whole bed ends piled on the bottom wall; use `base: RoughParticles(..)` for a base that holds the bed by interlocking"
                ),
            });
        }
        Base::RoughParticles { mu } if !(mu.is_finite() && mu >= 0.0) => {
            return Err(BedError::Invalid {
                field: "base.mu",
                value: mu.to_string(),
                valid: "must be finite and >= 0".into(),
            });
        }
        _ => {}
    }
    if let Some(r) = spec.ride_friction {
        validate_ride(&r, spec.base, tan)?;
    }
    if let Layout::Strip { width_m, .. } = spec.layout {
        let min = 6.0 * spec.radius_m;
        if !(width_m.is_finite() && width_m >= min && width_m <= geom.width_m) {
            return Err(BedError::Invalid {
                field: "layout.width_m",
                value: width_m.to_string(),
                valid: format!(
                    "must be at least three particle diameters ({min} m) and at most the slope's width ({} m)",
                    geom.width_m
                ),
            });
        }
    }
    if !matches!(spec.layout, Layout::HexMonolayer) {
        let (_, top) = pour_cloud_of(spec, geom)?;
        let floor = floor_z(spec);
        let fall_s = (2.0 * (top - floor) / 9.81).sqrt();
        if 2.0 * fall_s > spec.settle_max_s {
            return Err(BedError::Invalid {
                field: "layout",
                value: format!("{:?}", spec.layout),
                valid: format!(
                    "{} particles pour from a cloud {:.3} m deep here, which takes {fall_s:.2} s to fall: more than half of `settle_max_s` = {} s; widen the strip, pour fewer particles or raise settle_max_s",
                    spec.particles,
                    top - floor,
                    spec.settle_max_s
                ),
            });
        }
    }
    Ok(())
}

/// The ride frictions' checks, each naming its field: coefficients finite and ≥ 0, a
/// static one not below the dynamic one it pairs with where both are given, and a
/// friction plane's still above tan(slope angle) (`tan`), which the bed needs during the
/// run as much as while it settles.
fn validate_ride(r: &RideFriction, base: Base, tan: f64) -> Result<(), BedError> {
    let fields = [
        ("ride_friction.mu_static", r.mu_static),
        ("ride_friction.mu_dynamic", r.mu_dynamic),
        ("ride_friction.mu_roll", r.mu_roll),
        ("ride_friction.base_mu", r.base_mu),
    ];
    for (field, v) in fields {
        if let Some(v) = v {
            if !(v.is_finite() && v >= 0.0) {
                return Err(BedError::Invalid {
                    field,
                    value: v.to_string(),
                    valid: "must be finite and >= 0 (or left out: the bed's own)".into(),
                });
            }
        }
    }
    if let (Some(st), Some(dy)) = (r.mu_static, r.mu_dynamic) {
        if st < dy {
            return Err(BedError::Invalid {
                field: "ride_friction.mu_static",
                value: st.to_string(),
                valid: format!("must be at least ride_friction.mu_dynamic = {dy}"),
            });
        }
    }
    if let (Base::FrictionPlane { .. }, Some(mu)) = (base, r.base_mu) {
        if mu <= tan {
            return Err(BedError::Invalid {
                field: "ride_friction.base_mu",
                value: mu.to_string(),
                valid: format!(
                    "must be above tan(slope angle) = {tan:.3} on a friction plane: the bed would slide off its base during the run"
                ),
            });
        }
    }
    Ok(())
}

/// The materials of a bed world; `board` gives the board–particle contact.
pub fn materials(
    spec: &BedSpec,
    board: ContactParams,
) -> Result<(MaterialTable, Materials), BedError> {
    let mut t = MaterialTable::new();
    let snow = t.add("snow");
    let base = t.add("base");
    let wall = t.add("wall");
    let board_id = t.add("board");
    let p = spec.particle_contact;
    t.set_pair(snow, snow, p)?;
    t.set_pair(snow, base, p.with_friction(spec.base.plane_mu()))?;
    t.set_pair(snow, wall, p.with_friction(spec.wall_mu))?;
    t.set_pair(snow, board_id, board)?;
    Ok((
        t,
        Materials {
            snow,
            base,
            wall,
            board: board_id,
        },
    ))
}

/// Height of the base plane (m): the centres of a monolayer resting on it are at z = −r,
/// its top at z = 0.
fn plane_z(spec: &BedSpec) -> f64 {
    -2.0 * spec.radius_m
}

/// Height (m) on which the mobile particles are laid: the base plane, or the top of the
/// fixed layer of a rough base.
fn floor_z(spec: &BedSpec) -> f64 {
    match spec.base {
        Base::FrictionPlane { .. } => plane_z(spec),
        Base::RoughParticles { .. } => plane_z(spec) + 2.0 * spec.radius_m,
    }
}

/// The slope's extent along the fall line, (top edge, bottom edge), m.
fn x_range(geom: &SlopeGeometry) -> (f64, f64) {
    (
        -geom.start_from_top_m,
        geom.length_m - geom.start_from_top_m,
    )
}

/// The starting cloud of a poured bed and its top (m).
fn pour_cloud_of(spec: &BedSpec, geom: &SlopeGeometry) -> Result<(Vec<DVec3>, f64), BedError> {
    let seed = spec.layout.pour_seed().unwrap_or(0);
    let hw = spec.layout.half_width(geom.width_m);
    pour_cloud(
        spec.particles,
        spec.radius_m,
        x_range(geom),
        (-hw, hw),
        floor_z(spec),
        POUR_FILL,
        seed,
    )
    .ok_or_else(|| BedError::Invalid {
        field: "layout",
        value: format!("{:?}", spec.layout),
        valid: format!(
            "the bed must be at least {} m wide to pour into",
            2.4 * spec.radius_m
        ),
    })
}

/// Fraction of the pouring cloud's grid cells that hold a particle: loose enough that
/// the particles fall nearly freely, dense enough that the cloud stays a few diameters
/// deep (about 0.3 solid fraction).
const POUR_FILL: f64 = 0.5;

/// The bed as laid, before settling: the mobile particles (a hexagonal monolayer resting
/// on the base, or a poured bed's starting cloud above it), the fixed layer of a rough
/// base (after the mobile particles, so mobile indices do not depend on the base), the
/// base plane at z = −2r, four walls at the slope's (or the strip's) edges, and the
/// given bodies.
pub fn laid_world(
    spec: &BedSpec,
    geom: &SlopeGeometry,
    gravity: DVec3,
    dt: f64,
    board: ContactParams,
    bodies: Vec<RigidBody>,
) -> Result<(World, Materials), BedError> {
    validate(spec, geom)?;
    let r = spec.radius_m;
    let (l, w) = (geom.length_m, geom.width_m);
    let (x0, x1) = x_range(geom);
    let hw = spec.layout.half_width(w);
    let floor = floor_z(spec);
    let mobile = match spec.layout {
        Layout::HexMonolayer => {
            let Some((sites, _spacing)) = hex_monolayer(spec.particles, r, l, w, floor + r) else {
                let fit = (1..=spec.particles)
                    .rev()
                    .step_by((spec.particles / 64).max(1))
                    .find(|&n| hex_monolayer(n, r, l, w, 0.0).is_some())
                    .unwrap_or(0);
                return Err(BedError::DoesNotFit {
                    count: spec.particles,
                    radius: r,
                    width: w,
                    length: l,
                    fit,
                });
            };
            let shift = DVec3::new(x0, -w / 2.0, 0.0);
            sites.into_iter().map(|x| x + shift).collect()
        }
        Layout::Poured { .. } | Layout::Strip { .. } => pour_cloud_of(spec, geom)?.0,
    };
    let (table, ids) = materials(spec, board)?;
    let mut ps = Particles::new();
    for x in mobile {
        ps.push(ParticleSpec::at_rest(x, r, spec.mass_kg, ids.snow))?;
    }
    if let Base::RoughParticles { .. } = spec.base {
        for x in hex_cover(r, x0, x1, -hw, hw, plane_z(spec) + r) {
            let mut p = ParticleSpec::at_rest(x, r, spec.mass_kg, ids.snow);
            p.mobility = Mobility::Fixed;
            ps.push(p)?;
        }
    }
    let walls = vec![
        PlaneWall::new(DVec3::new(0.0, 0.0, plane_z(spec)), DVec3::Z, ids.base)?,
        PlaneWall::new(DVec3::new(x0, 0.0, 0.0), DVec3::X, ids.wall)?,
        PlaneWall::new(DVec3::new(x1, 0.0, 0.0), -DVec3::X, ids.wall)?,
        PlaneWall::new(DVec3::new(0.0, -hw, 0.0), DVec3::Y, ids.wall)?,
        PlaneWall::new(DVec3::new(0.0, hw, 0.0), -DVec3::Y, ids.wall)?,
    ];
    let config = WorldConfig::default()
        .with_gravity(gravity)
        .with_dt(dt)
        .with_law(spec.law)
        .with_skin(spec.skin_m)
        .with_sleep(spec.sleep)
        .with_max_overlap_ratio(spec.max_overlap_ratio);
    Ok((World::new(config, table, ps, walls, bodies)?, ids))
}

/// Every particle of the bed's world: the mobile ones and a rough base's fixed layer.
pub fn total_particles(spec: &BedSpec, geom: &SlopeGeometry) -> usize {
    let fixed = match spec.base {
        Base::FrictionPlane { .. } => 0,
        Base::RoughParticles { .. } => {
            let (x0, x1) = x_range(geom);
            let hw = spec.layout.half_width(geom.width_m);
            hex_cover(spec.radius_m, x0, x1, -hw, hw, 0.0).len()
        }
    };
    spec.particles + fixed
}

/// Runs `world` until it is at rest: every particle slower than `settle_speed_m_s` and,
/// with sleeping, every mobile particle asleep; at most `settle_max_s` of simulated time.
fn settle(
    world: &mut World,
    spec: &BedSpec,
    phase: &'static str,
    progress: &mut dyn FnMut(&str),
) -> Result<(), BedError> {
    let block = 500;
    let start = world.steps();
    let max_steps = (spec.settle_max_s / spec.settle_dt_s).ceil() as u64;
    loop {
        let stats = world.run(block)?;
        let awake = if spec.sleep.enabled {
            world.awake_count()
        } else {
            world.particles().len()
        };
        let done = world.steps() - start;
        if done.is_multiple_of(5_000) {
            progress(&format!(
                "bed ({phase}): t = {:.3} s, fastest particle {:.2e} m/s, {awake} awake",
                world.time(),
                stats.max_speed
            ));
        }
        let slow = stats.max_speed < spec.settle_speed_m_s;
        let settled = slow && (!spec.sleep.enabled || awake == 0);
        if settled && done >= 2 * block {
            return Ok(());
        }
        if done >= max_steps {
            let p = world.particles();
            let spin = (0..p.len())
                .filter(|&i| !world.is_asleep(i))
                .map(|i| p.angular_velocity[i].length())
                .fold(0.0, f64::max);
            return Err(BedError::NotSettled {
                phase,
                spin,
                angular_threshold: spec.sleep.angular_speed,
                max_s: spec.settle_max_s,
                speed: stats.max_speed,
                threshold: spec.settle_speed_m_s,
                awake: if spec.sleep.enabled { awake } else { 0 },
                quiet_steps: spec.sleep.quiet_steps,
                sleep_speed: spec.sleep.speed,
            });
        }
    }
}

/// The cache key: a hash of everything that makes the settled bed.
pub fn key(spec: &BedSpec, geom: &SlopeGeometry, gravity: DVec3) -> u64 {
    // The ride frictions act after the settle: the same bed serves every value of them.
    let mut s = spec.settled_spec();
    s.cache_dir = String::new();
    carve_io::fnv1a64(format!("{BED_FORMAT}|{s:?}|{geom:?}|{gravity:?}").as_bytes())
}

/// Lays the bed's particles and settles them (poured beds first under gravity normal to
/// the slope, then tilted), reporting each stage to `progress`.
fn lay_and_settle(
    spec: &BedSpec,
    geom: &SlopeGeometry,
    gravity: DVec3,
    progress: &mut dyn FnMut(&str),
) -> Result<World, BedError> {
    let laid = |g: DVec3| -> Result<World, BedError> {
        let board = ContactParams::paper_board();
        Ok(laid_world(spec, geom, g, spec.settle_dt_s, board, vec![])?.0)
    };
    progress(&format!(
        "bed: settling {} particles (r = {} m, {:?}) on {}° ...",
        spec.particles, spec.radius_m, spec.layout, geom.angle_deg
    ));
    let mut world = match spec.layout {
        Layout::HexMonolayer => laid(gravity)?,
        Layout::Poured { .. } | Layout::Strip { .. } => {
            // Poured with gravity normal to the slope, then tilted: raining the cloud onto
            // the inclined slope would carry every particle ~0.5 m downhill before it lands.
            // The pour only prepares the packing: a pile still creeping when the time is
            // up goes on to the tilt, which alone must come to rest.
            let mut flat = laid(DVec3::new(0.0, 0.0, -gravity.length()))?;
            let phase = "poured, gravity normal to the slope";
            match settle(&mut flat, spec, phase, progress) {
                Ok(()) | Err(BedError::NotSettled { .. }) => {}
                Err(e) => return Err(e),
            }
            let poured = flat.export_state();
            let mut tilted = laid(gravity)?;
            tilted.import_state(&poured)?;
            // Sleeping particles would not feel the tilt.
            tilted.wake_all();
            tilted
        }
    };
    settle(&mut world, spec, "on the slope", progress)?;
    Ok(world)
}

/// Runs `work` on a thread of its own with a rayon pool of its own, as wide as the
/// caller's, forwarding its progress lines to `progress` meanwhile. A bed is settled while
/// its cache file's lock is held ([`bed_lock`]); settled on the caller's own rayon worker,
/// the worker would, while waiting inside the settle's parallel loops, take up other queued
/// work of its pool, such as another run that needs the same bed, and block on the lock it
/// holds itself. The caller here waits in a plain thread join, which takes up nothing, and
/// the settle's parallel work runs on a pool no waiting run belongs to. Results do not
/// depend on the pool (the solver's sums are ordered by index, never by thread).
fn off_the_pools<T: Send>(
    progress: &mut dyn FnMut(&str),
    work: impl FnOnce(&mut dyn FnMut(&str)) -> Result<T, BedError> + Send,
) -> Result<T, BedError> {
    let threads = rayon::current_num_threads();
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    std::thread::scope(|scope| {
        let worker = scope.spawn(move || {
            let mut send = |line: &str| {
                // The receiver lives until this thread ends.
                let _ = tx.send(line.to_string());
            };
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .thread_name(|i| format!("carve-bed-settle-{i}"))
                .build()
                .map_err(|e| BedError::Threads {
                    threads,
                    reason: e.to_string(),
                })?;
            pool.install(|| work(&mut send))
        });
        // Ends when the worker drops its sender, i.e. when it is done.
        for line in rx {
            progress(&line);
        }
        worker
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
    })
}

/// How many settled beds this process has built (laid and settled) and how many it has
/// read from the cache ([`settled_state`]), since it started.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BedCounts {
    /// Beds laid and settled now (each then written to the cache).
    pub settled: usize,
    /// Beds read from a valid cache file.
    pub from_cache: usize,
}

static SETTLED: AtomicUsize = AtomicUsize::new(0);
static FROM_CACHE: AtomicUsize = AtomicUsize::new(0);

/// The beds this process has settled and read from the cache so far (process-wide: a
/// caller that wants its own share takes the difference of two readings while nothing
/// else prepares beds).
pub fn bed_counts() -> BedCounts {
    BedCounts {
        settled: SETTLED.load(Ordering::Relaxed),
        from_cache: FROM_CACHE.load(Ordering::Relaxed),
    }
}

/// One lock per cache file (folder and key) being read or settled in this process: two
/// runs that need the same bed at once (parallel runs of a sweep or a diagnosis) settle
/// it once, the second waiting and then reading the first's file.
fn bed_lock(path: &Path) -> Arc<Mutex<()>> {
    static LOCKS: OnceLock<Mutex<HashMap<PathBuf, Arc<Mutex<()>>>>> = OnceLock::new();
    let locks = LOCKS.get_or_init(|| Mutex::new(HashMap::new()));
    let mut map = locks.lock().unwrap_or_else(PoisonError::into_inner);
    map.entry(path.to_path_buf()).or_default().clone()
}

/// The settled bed's state: from the cache when a valid file exists, else laid and
/// settled now (and cached). `progress` receives one line per stage. Within one process
/// a bed is settled once however many threads ask for it at the same time
/// ([`bed_counts`] counts both outcomes).
pub fn settled_state(
    spec: &BedSpec,
    geom: &SlopeGeometry,
    gravity: DVec3,
    base_dir: &Path,
    progress: &mut dyn FnMut(&str),
) -> Result<(WorldState, Origin), BedError> {
    validate(spec, geom)?;
    let key = key(spec, geom, gravity);
    let dir = base_dir.join(&spec.cache_dir);
    let path = cache::path_for(&dir, key);
    let lock = bed_lock(&path);
    // A thread that panicked while settling left no file: the next one settles again.
    let _held = lock.lock().unwrap_or_else(PoisonError::into_inner);
    let miss = match cache::load(&path, key, total_particles(spec, geom)) {
        Ok(state) => {
            FROM_CACHE.fetch_add(1, Ordering::Relaxed);
            progress(&format!(
                "bed: using the settled bed cached in {}",
                path.display()
            ));
            return Ok((state, Origin::Cached { path }));
        }
        Err(CacheMiss::Absent) => "no cached bed for these inputs".to_string(),
        Err(CacheMiss::Unusable(why)) => {
            progress(&format!("bed: ignoring the cached bed ({why}); rebuilding"));
            why
        }
    };
    let t0 = Instant::now();
    let world = off_the_pools(progress, |progress| {
        lay_and_settle(spec, geom, gravity, progress)
    })?;
    let settle_s = world.time();
    let wall_s = t0.elapsed().as_secs_f64();
    let mut state = world.export_state();
    state.time = 0.0;
    state.steps = 0;
    SETTLED.fetch_add(1, Ordering::Relaxed);
    let cache_note = match cache::save(&path, key, &state) {
        Ok(()) => format!("{miss}; cached in {}", path.display()),
        Err(e) => format!("{miss}; could not cache it: {e}"),
    };
    progress(&format!(
        "bed: settled after {settle_s:.3} s simulated ({wall_s:.1} s wall); {cache_note}"
    ));
    Ok((
        state,
        Origin::Built {
            wall_s,
            settle_s,
            cache: cache_note,
        },
    ))
}

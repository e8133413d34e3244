//! Laying and settling the bed, and keeping it in the cache.

use std::path::Path;
use std::time::Instant;

use carve_dem::lattice::hex_monolayer;
use carve_dem::{
    ContactParams, MaterialId, MaterialTable, ParticleSpec, Particles, PlaneWall, RigidBody, World,
    WorldConfig, WorldState,
};
use glam::DVec3;

use crate::cache::{self, CacheMiss};
use crate::error::BedError;
use crate::spec::{Base, BedSpec, SlopeGeometry};

/// Bumped whenever the meaning of a cached bed changes.
const BED_FORMAT: &str = "carve-bed v1 / carve-dem 0.1";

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
    if spec.particles == 0 {
        return Err(BedError::Invalid {
            field: "particles",
            value: "0".into(),
            valid: "must be at least 1".into(),
        });
    }
    if !(spec.wall_mu.is_finite() && spec.wall_mu >= 0.0) {
        return Err(BedError::Invalid {
            field: "wall_mu",
            value: spec.wall_mu.to_string(),
            valid: "must be finite and >= 0".into(),
        });
    }
    let Base::FrictionPlane { mu } = spec.base;
    if !(mu.is_finite() && mu >= 0.0) {
        return Err(BedError::Invalid {
            field: "base.mu",
            value: mu.to_string(),
            valid: "must be finite and >= 0 (at or below tan(slope angle) the layer slides down and is held by the bottom wall)".into(),
        });
    }
    // Refuse up front what cannot fit in memory: ~1 KB per particle in the solver.
    let bytes = spec.particles as u64 * 1024;
    let limit = 8u64 << 30;
    if bytes > limit {
        return Err(BedError::Invalid {
            field: "particles",
            value: spec.particles.to_string(),
            valid: format!(
                "needs about {bytes} bytes, more than the {limit} bytes this machine class allows"
            ),
        });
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
    let Base::FrictionPlane { mu } = spec.base;
    t.set_pair(snow, snow, p)?;
    t.set_pair(snow, base, p.with_friction(mu))?;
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

/// The bed as laid, before settling: a hexagonal monolayer resting on the base plane
/// z = −2r (so the layer's top is at z = 0), four walls at the slope's edges, and the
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
    let Some((sites, _spacing)) = hex_monolayer(spec.particles, r, l, w, -r) else {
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
    let shift = DVec3::new(-geom.start_from_top_m, -w / 2.0, 0.0);
    let (table, ids) = materials(spec, board)?;
    let mut ps = Particles::new();
    for x in sites {
        ps.push(ParticleSpec::at_rest(x + shift, r, spec.mass_kg, ids.snow))?;
    }
    let x0 = -geom.start_from_top_m;
    let x1 = l - geom.start_from_top_m;
    let walls = vec![
        PlaneWall::new(DVec3::new(0.0, 0.0, -2.0 * r), DVec3::Z, ids.base)?,
        PlaneWall::new(DVec3::new(x0, 0.0, 0.0), DVec3::X, ids.wall)?,
        PlaneWall::new(DVec3::new(x1, 0.0, 0.0), -DVec3::X, ids.wall)?,
        PlaneWall::new(DVec3::new(0.0, -w / 2.0, 0.0), DVec3::Y, ids.wall)?,
        PlaneWall::new(DVec3::new(0.0, w / 2.0, 0.0), -DVec3::Y, ids.wall)?,
    ];
    let config = WorldConfig {
        gravity,
        dt,
        law: spec.law,
        skin: spec.skin_m,
        sleep: spec.sleep,
        ..WorldConfig::default()
    };
    Ok((World::new(config, table, ps, walls, bodies)?, ids))
}

/// The cache key: a hash of everything that makes the settled bed.
pub fn key(spec: &BedSpec, geom: &SlopeGeometry, gravity: DVec3) -> u64 {
    let mut s = spec.clone();
    s.cache_dir = String::new();
    cache::fnv1a(format!("{BED_FORMAT}|{s:?}|{geom:?}|{gravity:?}").as_bytes())
}

/// The settled bed's state: from the cache when a valid file exists, else laid and
/// settled now (and cached). `progress` receives one line per stage.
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
    let miss = match cache::load(&path, key, spec.particles) {
        Ok(state) => {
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
    let (mut world, _) = laid_world(
        spec,
        geom,
        gravity,
        spec.settle_dt_s,
        ContactParams::paper_board(),
        vec![],
    )?;
    progress(&format!(
        "bed: settling {} particles (r = {} m) on {}° ...",
        spec.particles, spec.radius_m, geom.angle_deg
    ));
    let t0 = Instant::now();
    let block = 500;
    let max_steps = (spec.settle_max_s / spec.settle_dt_s).ceil() as u64;
    loop {
        let stats = world.run(block)?;
        let awake = if spec.sleep.enabled {
            world.awake_count()
        } else {
            world.particles().len()
        };
        if world.steps() % 5_000 == 0 {
            progress(&format!(
                "bed: t = {:.3} s, fastest particle {:.2e} m/s, {awake} awake",
                world.time(),
                stats.max_speed
            ));
        }
        let settled =
            stats.max_speed < spec.settle_speed_m_s && (!spec.sleep.enabled || awake == 0);
        if settled && world.steps() >= 2 * block {
            break;
        }
        if world.steps() >= max_steps {
            return Err(BedError::NotSettled {
                max_s: spec.settle_max_s,
                speed: stats.max_speed,
                threshold: spec.settle_speed_m_s,
            });
        }
    }
    let settle_s = world.time();
    let wall_s = t0.elapsed().as_secs_f64();
    let mut state = world.export_state();
    state.time = 0.0;
    state.steps = 0;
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

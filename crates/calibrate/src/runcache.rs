//! The calibration's angle-of-repose runs, taken from the run cache on disk when it
//! holds them ([`carve_io::runcache`], `docs/outputs.md` "Run caches"): a second
//! `carve calibrate` of the same file simulates no pile it already made.
//!
//! A run is one seed's test ([`crate::run_test`]): the pile filled, settled behind the
//! plate, the plate removed, the flow run to rest. What is cached is what the
//! simulation made: the final particle centres and radii (every `f64` by its bits), the
//! particle count, the two phases' simulated times, the steps and the wall time it took.
//! The angle is measured again from the centres on every calibration
//! ([`crate::measure`], cheap), so the measurement's settings are not in the key and a
//! changed `measure` section reuses the piles.
//!
//! The key ([`run_key`]) holds [`FORMAT`], the build ([`carve_io::runcache::build_id`]),
//! the seed, the whole material tried (every field of [`SnowMaterial`], the contact law
//! included) and the whole test but its `measure` section and its list of seeds (the
//! container, the fill, the plate, the boundaries' friction, both rest criteria, the
//! time step, sleeping): everything that determines the pile.

use std::path::{Path, PathBuf};

use glam::DVec3;

use carve_io::runcache::{CountedRuns, Reader, Writer};

use crate::angle::measure;
use crate::config::{AngleTest, Measure};
use crate::error::CalibrateError;
use crate::material::SnowMaterial;
use crate::sim::{run_test, HeapRun};

/// Version of the calibration's cache entries: bump it when what is stored, or how a
/// pile is made from its test, material and seed, changes.
pub const FORMAT: &str = "carve-calibrate-run/1";

/// The prefix of the calibration's files in the cache folder (`calibrate-<hash>.bin`).
pub const PREFIX: &str = "calibrate";

/// The angle-of-repose runs of one calibration: simulated, or taken from the run cache
/// when one is given; counts both. Shared by the seeds' parallel runs.
#[derive(Debug, Default)]
pub struct Runs {
    runs: CountedRuns,
}

/// The counts (`simulated`, `from_cache`) and the cache itself are the shared
/// [`CountedRuns`]'s.
impl std::ops::Deref for Runs {
    type Target = CountedRuns;
    fn deref(&self) -> &CountedRuns {
        &self.runs
    }
}

impl Runs {
    /// Runs with the cache in `dir` (`None`: every run simulated, nothing read or
    /// written).
    pub fn new(dir: Option<&Path>) -> Self {
        Self {
            runs: CountedRuns::new(dir, PREFIX),
        }
    }

    /// The cache file of one seed's run (`None` without a cache).
    pub fn path_for(&self, test: &AngleTest, mat: &SnowMaterial, seed: u64) -> Option<PathBuf> {
        let c = self.runs.cache()?;
        Some(c.path_for(&run_key(test, mat, seed)))
    }

    /// [`run_test`], or its pile from the cache (measured again with `test.measure`).
    /// A failed run is not cached.
    pub fn run_test(
        &self,
        test: &AngleTest,
        mat: &SnowMaterial,
        seed: u64,
    ) -> Result<HeapRun, CalibrateError> {
        let key = self.runs.key(|| run_key(test, mat, seed));
        if let Some(p) = self.runs.cached(key.as_deref(), decode) {
            let fit = measure(&p.positions, &p.radii, &test.measure)?;
            return Ok(HeapRun {
                seed,
                particles: p.particles,
                settle_time_s: p.settle_time_s,
                flow_time_s: p.flow_time_s,
                steps: p.steps,
                wall_s: p.wall_s,
                fit,
                positions: p.positions,
                radii: p.radii,
            });
        }
        let run = run_test(test, mat, seed)?;
        self.runs.simulated_now(key.as_deref(), || encode(&run));
        Ok(run)
    }
}

/// The cache key of one seed's run of `test` with `mat` (module docs).
pub fn run_key(test: &AngleTest, mat: &SnowMaterial, seed: u64) -> String {
    let mut t = test.clone();
    t.seeds = Vec::new();
    t.measure = Measure::default();
    format!(
        "{FORMAT}|build {}|seed {seed}|material {mat:?}|test {t:?}",
        carve_io::runcache::build_id()
    )
}

struct Pile {
    particles: usize,
    settle_time_s: f64,
    flow_time_s: f64,
    steps: u64,
    wall_s: f64,
    positions: Vec<DVec3>,
    radii: Vec<f64>,
}

fn encode(r: &HeapRun) -> Vec<u8> {
    let mut w = Writer::default();
    w.u64(r.particles as u64);
    w.f64(r.settle_time_s);
    w.f64(r.flow_time_s);
    w.u64(r.steps);
    w.f64(r.wall_s);
    w.u64(r.positions.len() as u64);
    for p in &r.positions {
        for x in p.to_array() {
            w.f64(x);
        }
    }
    w.u64(r.radii.len() as u64);
    for &x in &r.radii {
        w.f64(x);
    }
    w.0
}

fn decode(body: &[u8]) -> Option<Pile> {
    let mut r = Reader::new(body);
    let particles = usize::try_from(r.u64()?).ok()?;
    let settle_time_s = r.f64()?;
    let flow_time_s = r.f64()?;
    let steps = r.u64()?;
    let wall_s = r.f64()?;
    let n = r.count(24)?;
    let positions = (0..n)
        .map(|_| Some(DVec3::new(r.f64()?, r.f64()?, r.f64()?)))
        .collect::<Option<Vec<_>>>()?;
    let m = r.count(8)?;
    let radii = (0..m).map(|_| r.f64()).collect::<Option<Vec<_>>>()?;
    (r.is_empty() && n == m && n == particles).then_some(Pile {
        particles,
        settle_time_s,
        flow_time_s,
        steps,
        wall_s,
        positions,
        radii,
    })
}

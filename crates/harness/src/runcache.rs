//! The validation's forward runs, taken from the run cache on disk when it holds them
//! ([`carve_io::runcache`], `docs/outputs.md` "Run caches"): a second `carve validate`
//! of the same boards simulates nothing and writes the same report.
//!
//! What is cached is the run itself ([`carve_ride::RunResult`], every sample bit for
//! bit) with what the comparison reads of its scenario (the board's name, the snow
//! model's name, gravity) and the wall time it took when it was simulated. Everything
//! made from it (the track, the rig's noisy view with the ensemble's random stream, the
//! scores) is made again on every validation, so the report is the same as with the
//! runs simulated anew.
//!
//! The key ([`run_key`]) holds [`FORMAT`], the build ([`carve_io::runcache::build_id`]),
//! the resolved scenario (as loaded, in its JSON form, with its board path replaced by
//! the board file's text, a DEM material file's path by that file's text, and the bed
//! cache folder left out, which changes where a bed is found, never which) and the
//! trial's draw for an ensemble run (start offsets, heading, ballast angle, sensor
//! biases, by their bits) or `nominal`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;

use carve_io::runcache::{CountedRuns, Reader, Writer};
use carve_ride::RunResult;

use crate::error::HarnessError;
use crate::synth::{prepare_for_draw, run_prepared, Draw};

/// Version of the validation's cache entries: bump it when what is stored, or how a
/// run is made from its scenario and draw, changes.
pub const FORMAT: &str = "carve-validate-run/1";

/// The default cache folder ([`carve_io::runcache::DEFAULT_DIR`]), taken from the
/// shipped data root by `carve validate` and `carve calibrate`.
pub use carve_io::runcache::DEFAULT_DIR;

/// The prefix of the validation's files in the cache folder (`validate-<hash>.bin`).
pub const PREFIX: &str = "validate";

/// A finished forward run and what the comparison reads of its scenario.
#[derive(Debug, Clone)]
pub struct Finished {
    /// The run.
    pub result: RunResult,
    /// The board's name (the board file's).
    pub board: String,
    /// The snow model's name (`linear-spring`, `dem`).
    pub model: String,
    /// Gravity in the slope frame, m/s².
    pub gravity: DVec3,
    /// Wall-clock seconds the run took when it was simulated (loading and settling
    /// included), s; a run from the cache keeps its time.
    pub wall_s: f64,
}

/// The forward runs of one validation: simulated, or taken from the run cache when one
/// is given; counts both.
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

    /// The cache file a run of `scenario` with `draw` is kept in (`None` without a
    /// cache).
    pub fn path_for(&self, scenario: &Path, draw: Option<&Draw>) -> Option<PathBuf> {
        let c = self.runs.cache()?;
        Some(c.path_for(&run_key(scenario, draw)))
    }

    /// Runs `scenario` (with `draw` applied to its start and ballast when given), or
    /// takes the run from the cache. A failed run is not cached: it fails again, with
    /// the same error, on the next validation.
    pub fn run(&self, scenario: &Path, draw: Option<&Draw>) -> Result<Finished, HarnessError> {
        let key = self.runs.key(|| run_key(scenario, draw));
        if let Some(f) = self.runs.cached(key.as_deref(), decode) {
            return Ok(f);
        }
        let started = Instant::now();
        let mut prepared = prepare_for_draw(scenario, draw)?;
        let result = run_prepared(&mut prepared)?;
        let f = Finished {
            result,
            board: prepared.board.name.clone(),
            model: prepared.snow.name().to_string(),
            gravity: prepared.config.gravity,
            wall_s: started.elapsed().as_secs_f64(),
        };
        self.runs.simulated_now(key.as_deref(), || encode(&f));
        Ok(f)
    }
}

/// The cache key of a run of the scenario file `path` with `draw` (module docs). A file
/// that cannot be read stands as its error's words (the run then fails and is not
/// stored).
pub fn run_key(path: &Path, draw: Option<&Draw>) -> String {
    let folder = path.parent().unwrap_or(Path::new("."));
    let resolve = |p: &Path| {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            folder.join(p)
        }
    };
    let text =
        |p: &Path| std::fs::read_to_string(p).unwrap_or_else(|e| format!("<unreadable: {e}>"));
    let (scenario, board, material) = match carve_scenario::load(path) {
        Ok(mut s) => {
            // The bed the run rides is part of the scenario it runs (a pour seed per
            // trial); on a snow without a pour the draw's bed seed changes nothing.
            if let Some(d) = draw {
                d.pour_into(&mut s);
            }
            let board = text(&resolve(&s.board));
            s.board = PathBuf::new();
            let mut material = String::new();
            if let carve_scenario::SnowModel::Dem {
                bed, material: m, ..
            } = &mut s.snow
            {
                if let Some(m) = m.take() {
                    material = text(&resolve(&m));
                }
                bed.cache_dir = String::new();
            }
            let json = serde_json::to_string(&s).unwrap_or_else(|e| format!("<{e}>"));
            (json, board, material)
        }
        Err(e) => (format!("<unreadable: {e}>"), String::new(), String::new()),
    };
    let draw = match draw {
        Some(d) => {
            let v = [d.dx_m, d.dy_m, d.dheading_deg, d.ballast_deg]
                .into_iter()
                .chain(d.angle_bias_rad.to_array())
                .chain(d.gyro_bias.to_array())
                .chain(d.accel_bias.to_array())
                .map(|x| format!("{:016x}", x.to_bits()))
                .collect::<Vec<_>>()
                .join(",");
            format!("draw {v}")
        }
        None => "nominal".into(),
    };
    format!(
        "{FORMAT}|build {}|scenario {scenario}|board {board:?}|material {material:?}|{draw}",
        carve_io::runcache::build_id()
    )
}

fn encode(f: &Finished) -> Vec<u8> {
    let mut w = Writer::default();
    w.str(&f.board);
    w.str(&f.model);
    for x in f.gravity.to_array() {
        w.f64(x);
    }
    w.f64(f.wall_s);
    w.bytes(&f.result.to_bytes());
    w.0
}

fn decode(body: &[u8]) -> Option<Finished> {
    let mut r = Reader::new(body);
    let board = r.str()?;
    let model = r.str()?;
    let gravity = DVec3::new(r.f64()?, r.f64()?, r.f64()?);
    let wall_s = r.f64()?;
    let result = RunResult::from_bytes(r.bytes()?).ok()?;
    r.is_empty().then_some(Finished {
        result,
        board,
        model,
        gravity,
        wall_s,
    })
}

//! `carve run --vtk-every S`: a ParaView time series of the run (`docs/outputs.md`).
//!
//! Every S seconds of simulated time (t = 0, S, 2S, ... up to the last step before the
//! run's end) the run writes, under `OUT/vtk/`:
//!
//! - `board_NNNNNN.vtp`: the board's mesh at its pose (slope frame), as polygons;
//! - for a DEM bed, `particles_NNNNNN.vtp`: every particle that can move as a point with
//!   point data `velocity` (m/s), `force` (N, the contact force of the last step),
//!   `displacement` (m, from where it was when the board was released at t = 0),
//!   `awake` (1 when integrated, 0 asleep), `radius` (m) and `id` (its index in the
//!   solver's world); the fixed base particles, which never move, once in `base.vtp`
//!   with the same arrays;
//!
//! and rewrites `OUT/board.pvd` and `OUT/particles.pvd`, the collections with each
//! frame's time, after every frame, so a run stopped early still opens.
//!
//! The snow model is wrapped by a tap that writes the frame before each step it is
//! asked for; everything else is passed through, so the run is bit for bit the run
//! without the series. For a DEM scenario the bed is built here from the prepared
//! scenario (as `carve_scenario::Prepared` builds it) so that its particles can be read.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use carve_bed::DemSnow;
use carve_dem::vtk::{pvd, vtp_mesh, vtp_points, PointData};
use carve_dem::Mobility;
use carve_ride::{BoardState, Hold, Pose, RigidBody, Snow, SnowError, StableStep, Wrench};
use carve_scenario::{Prepared, SnowModel};
use glam::DVec3;

/// The frames written so far and where they go.
#[derive(Debug)]
pub struct Series {
    out: PathBuf,
    every_s: f64,
    /// Index of the next frame on the grid (its time is `next * every_s`).
    next: u64,
    board_vertices: Vec<DVec3>,
    board_triangles: Vec<[u32; 3]>,
    board_frames: Vec<(f64, String)>,
    particle_frames: Vec<(f64, String)>,
    /// Size of the last particle frame, bytes.
    particle_bytes: u64,
    /// Wall seconds spent building and writing particle frames.
    particle_write_s: f64,
}

impl Series {
    /// A series into `out` every `every_s` seconds of the board `mesh` (board frame).
    pub fn new(out: &Path, every_s: f64, vertices: Vec<DVec3>, triangles: Vec<[u32; 3]>) -> Self {
        Self {
            out: out.to_path_buf(),
            every_s,
            next: 0,
            board_vertices: vertices,
            board_triangles: triangles,
            board_frames: Vec::new(),
            particle_frames: Vec::new(),
            particle_bytes: 0,
            particle_write_s: 0.0,
        }
    }

    /// Whether a frame is due at time `t` for steps of `dt` (the grid time nearest the
    /// step counts as reached within half a step).
    fn due(&self, t: f64, dt: f64) -> bool {
        t + 0.5 * dt >= self.next as f64 * self.every_s
    }

    /// Writes the frame of time `t`: the board at `pose` and, when given, the bed.
    fn write(&mut self, t: f64, pose: Pose, bed: Option<&DemSnow>) -> Result<(), String> {
        let k = self.next;
        let dir = self.out.join("vtk");
        let world: Vec<DVec3> = self
            .board_vertices
            .iter()
            .map(|&v| pose.origin + pose.orientation * v)
            .collect();
        let name = format!("vtk/board_{k:06}.vtp");
        let bytes = vtp_mesh(&world, &self.board_triangles).map_err(|e| format!("{name}: {e}"))?;
        write_new(&dir, &self.out.join(&name), &bytes)?;
        self.board_frames.push((t, name));
        write_new(
            &dir,
            &self.out.join("board.pvd"),
            pvd_of(&self.board_frames).as_bytes(),
        )?;
        if let Some(bed) = bed {
            let started = std::time::Instant::now();
            let name = format!("vtk/particles_{k:06}.vtp");
            if k == 0 && bed.world().particles().mobility.contains(&Mobility::Fixed) {
                let base = "vtk/base.vtp";
                let bytes = particles_frame(bed, true).map_err(|e| format!("{base}: {e}"))?;
                write_new(&dir, &self.out.join(base), &bytes)?;
            }
            let bytes = particles_frame(bed, false).map_err(|e| format!("{name}: {e}"))?;
            write_new(&dir, &self.out.join(&name), &bytes)?;
            self.particle_bytes = bytes.len() as u64;
            self.particle_frames.push((t, name));
            write_new(
                &dir,
                &self.out.join("particles.pvd"),
                pvd_of(&self.particle_frames).as_bytes(),
            )?;
            self.particle_write_s += started.elapsed().as_secs_f64();
        }
        self.next += 1;
        Ok(())
    }

    /// Frames written (board frames; the particle series has as many for a DEM bed).
    pub fn frames(&self) -> usize {
        self.board_frames.len()
    }

    /// Whether the series has particle frames.
    pub fn has_particles(&self) -> bool {
        !self.particle_frames.is_empty()
    }
}

fn pvd_of(frames: &[(f64, String)]) -> String {
    let list: Vec<(f64, &str)> = frames.iter().map(|(t, f)| (*t, f.as_str())).collect();
    pvd(&list)
}

fn write_new(dir: &Path, path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    carve_io::write_atomic(path, bytes).map_err(|e| e.to_string())
}

/// The particles of a DEM bed that move (`fixed` false) or the fixed base (`fixed`
/// true) as a `.vtp` file: velocity, force, displacement from the release, awake,
/// radius and `id`, the particle's index in the solver's world.
fn particles_frame(bed: &DemSnow, fixed: bool) -> std::io::Result<Vec<u8>> {
    let w = bed.world();
    let p = w.particles();
    let released = bed.released_positions();
    let pick: Vec<usize> = (0..p.len())
        .filter(|&i| (p.mobility[i] == Mobility::Fixed) == fixed)
        .collect();
    let take = |v: &[DVec3]| -> Vec<DVec3> { pick.iter().map(|&i| v[i]).collect() };
    let displacement: Vec<DVec3> = pick
        .iter()
        .map(|&i| match released.get(i) {
            Some(x0) if released.len() == p.len() => p.position[i] - *x0,
            _ => DVec3::ZERO,
        })
        .collect();
    let awake: Vec<u8> = pick.iter().map(|&i| u8::from(!w.is_asleep(i))).collect();
    let radius: Vec<f64> = pick.iter().map(|&i| p.radius[i]).collect();
    let ids: Vec<u32> = pick.iter().map(|&i| i as u32).collect();
    vtp_points(
        &take(&p.position),
        &[
            ("velocity", PointData::Vectors(&take(&p.velocity))),
            ("force", PointData::Vectors(&take(&p.force))),
            ("displacement", PointData::Vectors(&displacement)),
            ("awake", PointData::Flags(&awake)),
            ("radius", PointData::Scalars(&radius)),
            ("id", PointData::Ids(&ids)),
        ],
    )
}

/// The snow model under the tap: the DEM bed (whose particles are written) or any other
/// model (only the board is written).
enum Inner {
    Dem(Box<DemSnow>),
    Other(Box<dyn Snow>),
}

/// A snow model that writes the series' frames as the run steps it.
pub struct Tap {
    inner: Inner,
    series: Arc<Mutex<Series>>,
    /// Steps taken (the time is `steps · dt`, as the run loop counts it).
    steps: u64,
}

impl Tap {
    fn snow(&self) -> &dyn Snow {
        match &self.inner {
            Inner::Dem(d) => d.as_ref(),
            Inner::Other(s) => s.as_ref(),
        }
    }

    fn snow_mut(&mut self) -> &mut dyn Snow {
        match &mut self.inner {
            Inner::Dem(d) => d.as_mut(),
            Inner::Other(s) => s.as_mut(),
        }
    }

    fn frame(&mut self, t: f64, dt: f64, state: &BoardState) -> Result<(), SnowError> {
        let mut s = self
            .series
            .lock()
            .map_err(|_| SnowError("series lock".into()))?;
        while s.due(t, dt) {
            let bed = match &self.inner {
                Inner::Dem(d) => Some(d.as_ref()),
                Inner::Other(_) => None,
            };
            s.write(t, state.pose(), bed).map_err(SnowError)?;
        }
        Ok(())
    }
}

impl Snow for Tap {
    fn name(&self) -> &str {
        self.snow().name()
    }

    fn settle(
        &mut self,
        body: &RigidBody,
        gravity: DVec3,
        requested: Pose,
        hold: Hold,
    ) -> Result<Pose, SnowError> {
        self.snow_mut().settle(body, gravity, requested, hold)
    }

    fn max_stable_step(&self, body: &RigidBody, gravity: DVec3) -> StableStep {
        self.snow().max_stable_step(body, gravity)
    }

    fn step(&mut self, state: &BoardState, dt: f64) -> Result<Wrench, SnowError> {
        self.frame(self.steps as f64 * dt, dt, state)?;
        self.steps += 1;
        self.snow_mut().step(state, dt)
    }

    fn progress_note(&self) -> Option<String> {
        self.snow().progress_note()
    }

    fn write_outputs(&self, dir: &Path, path_xy: &[(f64, f64)]) -> Result<Vec<PathBuf>, SnowError> {
        self.snow().write_outputs(dir, path_xy)
    }
}

/// The handle kept by `carve run` to read the series after the run.
pub struct Handle {
    series: Arc<Mutex<Series>>,
}

impl Handle {
    /// Frames written, whether they include particles, the size of the last particle
    /// frame (bytes) and the wall seconds spent on particle frames.
    pub fn summary(&self) -> (usize, bool, u64, f64) {
        match self.series.lock() {
            Ok(s) => (
                s.frames(),
                s.has_particles(),
                s.particle_bytes,
                s.particle_write_s,
            ),
            Err(_) => (0, false, 0, 0.0),
        }
    }
}

/// Replaces the prepared scenario's snow model with the tap writing a series into `out`
/// every `every_s` seconds; for a DEM bed the bed is rebuilt here (from the cache) so its
/// particles can be read, with the same inputs as the scenario's.
pub fn install(prepared: &mut Prepared, out: &Path, every_s: f64) -> Result<Handle, String> {
    let series = Arc::new(Mutex::new(Series::new(
        out,
        every_s,
        prepared.board.mesh.vertices.clone(),
        prepared.board.mesh.triangles.clone(),
    )));
    let tap = |inner| Tap {
        inner,
        series: Arc::clone(&series),
        steps: 0,
    };
    let sc = &prepared.scenario;
    let snow: Box<dyn Snow> = match &sc.snow {
        SnowModel::Dem {
            bed,
            board_contact,
            contact_mesh_m,
            material,
        } => {
            let path = &prepared.scenario_path;
            let mut bed = (**bed).clone();
            if let Some(m) = material {
                let m = if m.is_absolute() {
                    m.clone()
                } else {
                    path.parent().unwrap_or(Path::new(".")).join(m)
                };
                carve_scenario::apply_material(&mut bed, &m)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
            }
            let geom = sc.slope.geometry();
            let mut coarse = prepared.board.spec.clone();
            coarse.resolution_m = *contact_mesh_m;
            let contact = carve_board::Board::from_spec(coarse)
                .map_err(|e| format!("{}: contact_mesh_m: {e}", path.display()))?;
            let mut massive = prepared.board.clone();
            massive.mass.cog = prepared.body.cog;
            let dem = DemSnow::new(
                &bed,
                &geom,
                sc.gravity(),
                sc.time_step_s,
                &massive,
                &contact,
                *board_contact,
                carve_scenario::bed_cache_root(),
                &mut |line| eprintln!("{line}"),
            )
            .map_err(|e| format!("{}: {e}", path.display()))?;
            let tapped: Box<dyn Snow> = Box::new(tap(Inner::Dem(Box::new(dem))));
            match sc.effects.friction_law.filter(|l| !l.is_off()) {
                Some(law) => Box::new(carve_scenario::FrictionLawSnow::new(
                    tapped,
                    law,
                    board_contact.mu_dynamic,
                )),
                None => tapped,
            }
        }
        SnowModel::LinearSpring { .. } => {
            let placeholder: Box<dyn Snow> = Box::new(Unused);
            let inner = std::mem::replace(&mut prepared.snow, placeholder);
            Box::new(tap(Inner::Other(inner)))
        }
    };
    prepared.snow = snow;
    Ok(Handle { series })
}

/// Stands in for the snow model while it is moved into the tap (never run).
struct Unused;

impl Snow for Unused {
    fn name(&self) -> &str {
        "unused"
    }
    fn max_stable_step(&self, _: &RigidBody, _: DVec3) -> StableStep {
        StableStep {
            dt_max: 0.0,
            reason: "placeholder".into(),
        }
    }
    fn step(&mut self, _: &BoardState, _: f64) -> Result<Wrench, SnowError> {
        Err(SnowError("placeholder snow model".into()))
    }
}

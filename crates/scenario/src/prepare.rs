//! Assembling a validated scenario into a run: board, snow model, configuration.

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};

use carve_board::Board;
use carve_ride::{orientation_from_angles, Hold, Pose, RigidBody, RunConfig, Snow, StartState};
use carve_terrain::{LinearSpring, SpringElement};

use crate::error::ScenarioError;
use crate::spec::{Scenario, SnowModel};

/// The time at which runs report the board's position, speed and posture separately:
/// the paper's 0.8 s mark (Figure 9), s.
pub const REPORT_TIME_S: f64 = 0.8;

/// A scenario made ready to run.
pub struct Prepared {
    /// The scenario as loaded.
    pub scenario: Scenario,
    /// The scenario file.
    pub scenario_path: PathBuf,
    /// The board file, resolved against the scenario's folder.
    pub board_path: PathBuf,
    /// The board.
    pub board: Board,
    /// The board as a rigid body.
    pub body: RigidBody,
    /// The snow model.
    pub snow: Box<dyn Snow>,
    /// The run loop's configuration.
    pub config: RunConfig,
    /// The start.
    pub start: StartState,
}

impl Prepared {
    /// Runs the prepared scenario to its end without progress output.
    pub fn run_quiet(&mut self) -> Result<carve_ride::RunResult, carve_ride::RideError> {
        carve_ride::run(
            &self.body,
            self.snow.as_mut(),
            &self.start,
            &self.config,
            &mut |_| {},
        )
    }
}

impl std::fmt::Debug for Prepared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Prepared")
            .field("scenario_path", &self.scenario_path)
            .field("board", &self.board.name)
            .field("snow", &self.snow.name())
            .field("config", &self.config)
            .finish()
    }
}

/// The folder that a DEM bed's relative `cache_dir` is taken from, set once per process
/// ([`set_bed_cache_root`]).
static BED_CACHE_ROOT: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();

/// Sets, for the whole process, the folder that a DEM bed's relative `cache_dir` is
/// taken from when a scenario is prepared. The `carve` binary and `cargo xtask` set it
/// to the data root (`$CARVE_HOME`, else the checkout), so that every command finds the
/// same settled beds from any working directory. Only the first call takes effect; it
/// returns whether this one did. Without a call, the working directory.
pub fn set_bed_cache_root(root: PathBuf) -> bool {
    BED_CACHE_ROOT.set(root).is_ok()
}

/// The folder a relative bed `cache_dir` is taken from ([`set_bed_cache_root`]; the
/// working directory when it was never set).
pub fn bed_cache_root() -> &'static Path {
    BED_CACHE_ROOT.get_or_init(|| PathBuf::from("."))
}

/// Loads a scenario file and prepares it ([`crate::load`] then [`Scenario::prepare`]).
pub fn prepare_file(path: &Path) -> Result<Prepared, ScenarioError> {
    let text = carve_io::read_text(path)?;
    let scenario = crate::parse(&text, path)?;
    scenario.prepare_with_text(path, &text)
}

impl Scenario {
    /// Gravity in the slope frame, m/s²: g (sin θ, 0, −cos θ).
    pub fn gravity(&self) -> DVec3 {
        let th = self.slope.angle_deg.to_radians();
        self.gravity_m_s2 * DVec3::new(th.sin(), 0.0, -th.cos())
    }

    /// Builds the board, the snow model and the run configuration; `path` is the
    /// scenario file (board paths are relative to its folder). Refuses a time step above
    /// the snow model's stable limit.
    pub fn prepare(&self, path: &Path) -> Result<Prepared, ScenarioError> {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        self.prepare_with_text(path, &text)
    }

    fn prepare_with_text(&self, path: &Path, text: &str) -> Result<Prepared, ScenarioError> {
        let locate = |field: &str| carve_io::locate_field(text, field);
        let board_path = if self.board.is_absolute() {
            self.board.clone()
        } else {
            path.parent().unwrap_or(Path::new(".")).join(&self.board)
        };
        let board = Board::from_file(&board_path).map_err(|source| ScenarioError::Board {
            path: path.to_path_buf(),
            line: locate("board"),
            source,
        })?;
        // A cog shift (effects.cog_shift_m) moves the centre of mass; the inertia tensor
        // stays the board file's, taken about the shifted centre (docs/effects.md).
        let cog = board.mass.cog + DVec3::from_array(self.effects.cog_shift_m);
        let body = RigidBody::new(board.mass.mass, cog, board.mass.inertia).map_err(|e| {
            ScenarioError::Snow {
                path: path.to_path_buf(),
                message: format!("board {}: {e}", board_path.display()),
            }
        })?;
        let gravity = self.gravity();
        let snow: Box<dyn Snow> = match &self.snow {
            SnowModel::LinearSpring { .. } => {
                let params = self.snow.spring_params().unwrap_or_default();
                let elements = board
                    .base
                    .iter()
                    .map(|e| SpringElement {
                        centre: e.centre,
                        normal: e.normal,
                        area: e.area,
                    })
                    .collect();
                Box::new(LinearSpring::on_plane(params, elements).map_err(|e| {
                    ScenarioError::Snow {
                        path: path.to_path_buf(),
                        message: e.to_string(),
                    }
                })?)
            }
            SnowModel::Dem {
                bed,
                board_contact,
                contact_mesh_m,
                material,
            } => {
                let mut bed = bed.clone();
                if let Some(m) = material {
                    let m = if m.is_absolute() {
                        m.clone()
                    } else {
                        path.parent().unwrap_or(Path::new(".")).join(m)
                    };
                    apply_material(&mut bed, &m).map_err(|message| ScenarioError::Snow {
                        path: path.to_path_buf(),
                        message,
                    })?;
                }
                let bed = &*bed;
                let geom = self.slope.geometry();
                let bed_err = |e: carve_bed::BedError| match e {
                    carve_bed::BedError::Invalid {
                        field,
                        value,
                        valid,
                    } => ScenarioError::Invalid {
                        path: path.to_path_buf(),
                        line: locate(field.split('.').next().unwrap_or(field)),
                        field: format!("snow.bed.{field}"),
                        value,
                        reason: valid,
                    },
                    other => ScenarioError::Snow {
                        path: path.to_path_buf(),
                        message: other.to_string(),
                    },
                };
                carve_bed::validate(bed, &geom).map_err(bed_err)?;
                let mut coarse = board.spec.clone();
                coarse.resolution_m = *contact_mesh_m;
                let contact = Board::from_spec(coarse).map_err(|source| ScenarioError::Board {
                    path: path.to_path_buf(),
                    line: locate("contact_mesh_m"),
                    source,
                })?;
                // The DEM bed takes the mass properties from the board: give it the
                // shifted centre of mass, about which it reports the contact moment.
                let mut massive = board.clone();
                massive.mass.cog = body.cog;
                let mut progress = |line: &str| eprintln!("{line}");
                Box::new(
                    carve_bed::DemSnow::new(
                        bed,
                        &geom,
                        gravity,
                        self.time_step_s,
                        &massive,
                        &contact,
                        *board_contact,
                        bed_cache_root(),
                        &mut progress,
                    )
                    .map_err(bed_err)?,
                )
            }
        };
        // The friction law wraps the snow model only when it adds something, so a run
        // without it is bit for bit the unwrapped model's.
        let snow: Box<dyn Snow> = match self.effects.friction_law.filter(|l| !l.is_off()) {
            Some(law) => {
                let mu_base = match &self.snow {
                    SnowModel::LinearSpring { mu_b, .. } => *mu_b,
                    SnowModel::Dem { board_contact, .. } => board_contact.mu_dynamic,
                };
                Box::new(crate::FrictionLawSnow::new(snow, law, mu_base))
            }
            None => snow,
        };
        let stable = snow.max_stable_step(&body, gravity);
        if self.time_step_s > stable.dt_max {
            return Err(ScenarioError::Invalid {
                path: path.to_path_buf(),
                line: locate("time_step_s"),
                field: "time_step_s".into(),
                value: format!("{}", self.time_step_s),
                reason: format!(
                    "above the stable limit {:.4e} s for board {} (mass {} kg) on the {} \
                     snow model: {}",
                    stable.dt_max,
                    board.name,
                    body.mass,
                    snow.name(),
                    stable.reason
                ),
            });
        }
        let s = &self.slope;
        let config = RunConfig {
            dt: self.time_step_s,
            duration: self.duration_s,
            output_interval: self.output_interval_s,
            gravity,
            bounds: s.bounds(),
            report_time: REPORT_TIME_S,
            attack_min_speed: self.attack_min_speed_m_s,
            progress_every: ((0.01 / self.time_step_s).round() as u64).max(1),
            effects: self.effects.body_effects(),
        };
        let st = &self.start;
        let orientation: DQuat = orientation_from_angles(st.heading_deg.to_radians(), 0.0, 0.0);
        let start = StartState {
            pose: Pose {
                origin: DVec3::new(st.x_m, st.y_m, 0.0),
                orientation,
            },
            velocity: DVec3::from_array(st.velocity_m_s),
            angular_velocity: DVec3::from_array(st.angular_velocity_rad_s),
            settle: st.settle,
            hold: if st.hold_level {
                Hold::Level
            } else {
                Hold::Free
            },
        };
        Ok(Prepared {
            scenario: self.clone(),
            scenario_path: path.to_path_buf(),
            board_path,
            board,
            body,
            snow,
            config,
            start,
        })
    }
}

/// Replaces a bed's particle radius, mass, contact parameters and law with those of a
/// snow material file (`carve_bed::SnowMaterial`, [`carve_bed::BedSpec::use_material`]);
/// the error names the file.
pub fn apply_material(bed: &mut carve_bed::BedSpec, path: &Path) -> Result<(), String> {
    let m = carve_bed::SnowMaterial::load(path).map_err(|e| e.to_string())?;
    bed.use_material(&m);
    Ok(())
}

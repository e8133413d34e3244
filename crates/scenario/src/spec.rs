//! The scenario file format and its validation.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use carve_io::{check, Violation};
use carve_terrain::{ReactionDirection, SpringParams};

use crate::error::ScenarioError;

/// The slope: carve-ride's [`carve_ride::Slope`], the one slope type of the run, the
/// DEM bed and this file (same fields, defaults and serialised form as before).
pub use carve_ride::Slope;

/// One simulated run, as written in a scenario file (RON).
///
/// Frames: the slope frame has its origin at the board's initial centre, X down the fall
/// line, Y across the slope, Z out of the snow (`docs/frames.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name used in reports. Default: empty (the file stem is used).
    #[serde(default)]
    pub name: String,
    /// The board file (RON, `carve-board` format), relative to the scenario file's
    /// folder (or absolute). Required.
    pub board: PathBuf,
    /// The slope. Default: the paper's, see [`Slope`].
    #[serde(default)]
    pub slope: Slope,
    /// The snow model. Required.
    pub snow: SnowModel,
    /// How the board starts. Default: at rest at the origin, nose down the fall line,
    /// settled onto the snow.
    #[serde(default)]
    pub start: Start,
    /// Simulated duration, s. Default 1.2 (the board passes the paper's 0.8 s mark and
    /// stays on the 2.7 m slope). Range (0, 3600].
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// Time step, s. Default 1e-4. Positive, at most the duration, and at most the snow
    /// model's stable limit (checked when the run is prepared).
    #[serde(default = "default_dt")]
    pub time_step_s: f64,
    /// Interval between rows of `timeseries.csv`, s (rounded to whole steps). Default
    /// 1e-3. Range [time_step_s, duration_s].
    #[serde(default = "default_output_interval")]
    pub output_interval_s: f64,
    /// Seed of any random choice (the DEM bed's deposition; unused by the linear spring
    /// model, which is deterministic). Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Magnitude of gravitational acceleration, m/s². Default 9.81 (the paper gives
    /// none). Range (0, 100].
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: f64,
    /// In-plane speed of the board centre below which the attack angle is undefined and
    /// left out of its maximum, m/s. Default 0.01. Range [0, 10].
    #[serde(default = "default_attack_min_speed")]
    pub attack_min_speed_m_s: f64,
    /// Candidate effects no paper model has (drag, speed-dependent friction, a shift of
    /// the centre of gravity; `docs/effects.md`), for both snow models:
    /// `effects: (drag: Some((cd_area_m2: 0.01)), cog_shift_m: (0.0, 0.003, 0.0))`.
    /// Default: all off.
    #[serde(default, skip_serializing_if = "crate::effects::Effects::is_default")]
    pub effects: crate::effects::Effects,
    /// Sensor model of a truth scenario (`carve synth`, `docs/recordings.md`):
    /// `Some((camera_rate_hz: 100.0, ..))`. Default `None`; ignored by `carve run`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<crate::truth::Sensor>,
    /// Trial-to-trial scatter of a truth scenario (`carve synth`): `Some((position_m:
    /// 0.002, ..))`. Default `None`; ignored by `carve run`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scatter: Option<crate::truth::Scatter>,
}

/// The snow model the board rides on: the linear spring model or the DEM particle bed.
///
/// Defaults and ranges are defined once, on the types the models use: the linear
/// spring's on carve-terrain's `SpringParams` (`default`, `check`), the board–particle
/// contact on carve-dem's `ContactParams::paper_board`, the bed's on carve-bed's
/// `BedSpec` and `SnowMaterial`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SnowModel {
    /// The conventional linear spring model, eq. (5)–(6) with Table 3. Every default and
    /// range is `SpringParams`' (carve-terrain).
    LinearSpring {
        /// Spring constant per unit area K, (N/m)/m² (= N/m³). Default 1.67e5
        /// (Table 3). Positive.
        #[serde(default = "default_k")]
        k_n_per_m3: f64,
        /// Board–slope friction coefficient μ_b. Default 0.122 (Table 3). Range [0, 10].
        #[serde(default = "default_mu")]
        mu_b: f64,
        /// Friction regularisation speed v_s, m/s: an element sliding at u gets
        /// μ_b F_R u / √(u² + v_s²) (`docs/spring-model.md`). Default 0.001. Range
        /// (0, 1].
        #[serde(default = "default_slip_speed")]
        slip_speed_m_s: f64,
        /// Direction of the reaction F_Rp: `ElementNormal` (along the penetrated base
        /// element's normal; the paper's turning trend) or `SurfaceNormal` (along the
        /// slope's normal; no board turns). Default `ElementNormal`
        /// (`docs/spring-model.md`).
        #[serde(default)]
        reaction: ReactionDirection,
        /// Voigt damping per unit area C, N s/m³: an element's normal force is
        /// max(0, ΔA (p + C δ̇)) with δ̇ its penetration rate, while it penetrates (no
        /// tension). Default 0 (eq. (5) has no damping). Range [0, 1e5] (R600's heave
        /// is critically damped at about 3,300).
        #[serde(default)]
        damping_n_s_per_m3: f64,
        /// Penetration hardness H, Pa (Mössner et al.): `Some(H)` makes the snow plastic,
        /// virgin snow following p_v(δ) = K δ / (1 + K δ / H) and keeping a groove that
        /// unloads and reloads elastically (`docs/spring-model.md`). Default `None`:
        /// purely elastic. Range (0, ∞), finite (a very large H is elastic).
        #[serde(default)]
        hardness_pa: Option<f64>,
        /// Side of the groove's square cells, m (used only with `hardness_pa`). Default
        /// 0.005. Range [0.001, 0.05].
        #[serde(default = "default_groove_cell")]
        groove_cell_m: f64,
    },
    /// The DEM particle bed of the paper (section 3.1, Table 2): a settled monolayer of
    /// particles the board's mesh rides on (`docs/dem-bed.md`).
    Dem {
        /// The bed: particles, base, walls, settling, sleeping, cache. Default: the
        /// paper's 22,821 particles of Table 2 on a friction plane with μ = 0.5.
        #[serde(default)]
        bed: Box<carve_bed::BedSpec>,
        /// Board–particle contact. Default Table 2: the particles' springs and dashpots,
        /// static friction 0.167, dynamic friction 0.122.
        #[serde(default = "default_board_contact")]
        board_contact: carve_bed::ContactSpec,
        /// Largest edge of the board's contact mesh, m: the mesh the particles touch is
        /// made at this resolution (a 7 mm particle needs no finer; the mass properties
        /// come from the board file as given). Default 0.01. Range [0.001, 0.05].
        #[serde(default = "default_contact_mesh")]
        contact_mesh_m: f64,
        /// A snow material file (`carve_bed::SnowMaterial`, as written by `carve
        /// calibrate`, e.g. `scenarios/calibrated/snow.ron`), relative to the
        /// scenario file. When given, its particle radius, mass, contact parameters and
        /// contact law replace the bed's. Default none.
        #[serde(default)]
        material: Option<PathBuf>,
    },
}

fn default_board_contact() -> carve_bed::ContactSpec {
    carve_bed::ContactSpec::paper_board()
}

fn default_contact_mesh() -> f64 {
    0.01
}

impl SnowModel {
    /// The linear spring model with every field at its default (`SpringParams`').
    pub fn linear_spring_default() -> SnowModel {
        let p = SpringParams::default();
        SnowModel::LinearSpring {
            k_n_per_m3: p.k,
            mu_b: p.mu,
            slip_speed_m_s: p.slip_speed,
            reaction: p.reaction,
            damping_n_s_per_m3: p.damping_n_s_per_m3,
            hardness_pa: p.hardness_pa,
            groove_cell_m: p.groove_cell_m,
        }
    }

    /// The linear spring model's parameters (`None` for the DEM bed).
    pub fn spring_params(&self) -> Option<SpringParams> {
        match self {
            SnowModel::LinearSpring {
                k_n_per_m3,
                mu_b,
                slip_speed_m_s,
                reaction,
                damping_n_s_per_m3,
                hardness_pa,
                groove_cell_m,
            } => Some(SpringParams {
                k: *k_n_per_m3,
                mu: *mu_b,
                slip_speed: *slip_speed_m_s,
                reaction: *reaction,
                damping_n_s_per_m3: *damping_n_s_per_m3,
                hardness_pa: *hardness_pa,
                groove_cell_m: *groove_cell_m,
            }),
            SnowModel::Dem { .. } => None,
        }
    }

    /// The model's name in reports.
    pub fn name(&self) -> &'static str {
        match self {
            SnowModel::LinearSpring { .. } => "linear-spring",
            SnowModel::Dem { .. } => "dem",
        }
    }
}

/// How the board starts, slope frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    /// Board centre's X (down the fall line), m. Default 0 (the slope frame's origin is
    /// the board's initial centre).
    #[serde(default)]
    pub x_m: f64,
    /// Board centre's Y (across), m. Default 0.
    #[serde(default)]
    pub y_m: f64,
    /// Heading: angle from the fall line to the nose in the slope plane, positive toward
    /// +Y, degrees. Default 0 (nose down the fall line). Range [−180, 180].
    #[serde(default)]
    pub heading_deg: f64,
    /// Initial velocity of the board centre, slope frame, m/s. Default (0, 0, 0) (the
    /// paper's release at rest).
    #[serde(default)]
    pub velocity_m_s: [f64; 3],
    /// Initial angular velocity, slope frame, rad/s. Default (0, 0, 0).
    #[serde(default)]
    pub angular_velocity_rad_s: [f64; 3],
    /// Place the board at its equilibrium on the snow (sinkage, pitch, edge angle) before
    /// the run. Default true: eq. (5) has no damping, so a board dropped onto the surface
    /// bounces and its edge angle rings. When false, the board starts with its base
    /// touching the undisturbed surface, level.
    #[serde(default = "default_true")]
    pub settle: bool,
    /// With `settle`, hold the board level while it comes to rest (only its sinkage
    /// solved, its pitch and edge angle zero) and release it there, so that it tips onto
    /// its loaded edge after the release: what the DEM bed's placement does
    /// (`docs/dem-bed.md`, "Placement") and a hand that puts a board down level and lets
    /// go. Default false: the linear spring model starts at its full equilibrium, tilted
    /// by the ballast's offset. The paper says only that the board starts at rest
    /// (section 5). The DEM bed always holds the board level, so it ignores the field.
    #[serde(default)]
    pub hold_level: bool,
}

impl Default for Start {
    fn default() -> Self {
        Self {
            x_m: 0.0,
            y_m: 0.0,
            heading_deg: 0.0,
            velocity_m_s: [0.0; 3],
            angular_velocity_rad_s: [0.0; 3],
            settle: true,
            hold_level: false,
        }
    }
}

fn default_duration() -> f64 {
    1.2
}
fn default_dt() -> f64 {
    1e-4
}
fn default_output_interval() -> f64 {
    1e-3
}
fn default_gravity() -> f64 {
    carve_ride::STANDARD_GRAVITY_M_S2
}
fn default_attack_min_speed() -> f64 {
    0.01
}
fn default_k() -> f64 {
    SpringParams::default().k
}
fn default_mu() -> f64 {
    SpringParams::default().mu
}
fn default_slip_speed() -> f64 {
    SpringParams::default().slip_speed
}
fn default_groove_cell() -> f64 {
    SpringParams::default().groove_cell_m
}
fn default_true() -> bool {
    true
}

/// Reads, parses and validates a scenario file.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    let text = carve_io::read_text(path)?;
    parse(&text, path)
}

/// Parses and validates the text of a scenario file; `path` names it in errors.
pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
    let scenario: Scenario = carve_io::parse_ron(text, path)?;
    scenario.validate().map_err(|v| ScenarioError::Invalid {
        path: path.to_path_buf(),
        line: v.line_in(text),
        field: v.field,
        value: v.value,
        reason: v.reason,
    })?;
    Ok(scenario)
}

/// The most samples a run may record (`duration_s / output_interval_s`).
pub const MAX_OUTPUT_ROWS: f64 = 5e6;
/// About the bytes of one `timeseries.csv` row (21 numbers).
const CSV_ROW_BYTES: usize = 320;
/// About the bytes of one row of a recording trial's CSV (carve-harness's format).
const TRIAL_ROW_BYTES: f64 = 130.0;
/// The largest trial CSV the recording reader accepts, bytes (carve-harness's
/// `recording::MAX_TRIAL_BYTES`; this crate cannot depend on it).
const MAX_TRIAL_BYTES: f64 = (256u64 << 20) as f64;

impl Scenario {
    /// Checks every field's range; on failure names the field, its value and the valid
    /// range.
    pub fn validate(&self) -> Result<(), Violation> {
        let s = &self.slope;
        check(
            "slope.angle_deg",
            s.angle_deg,
            s.angle_deg > 0.0 && s.angle_deg < 90.0,
            "(0, 90) degrees, exclusive",
        )?;
        check("slope.width_m", s.width_m, s.width_m > 0.0, "(0, ∞) m")?;
        check("slope.length_m", s.length_m, s.length_m > 0.0, "(0, ∞) m")?;
        check(
            "slope.start_from_top_m",
            s.start_from_top_m,
            s.start_from_top_m >= 0.0 && s.start_from_top_m < s.length_m,
            "[0, slope.length_m) m",
        )?;
        match &self.snow {
            SnowModel::LinearSpring { .. } => {
                // The ranges are SpringParams' own (carve-terrain), checked once there.
                if let Some(p) = self.snow.spring_params() {
                    p.check().map_err(|v| v.prefixed("snow."))?;
                }
            }
            SnowModel::Dem {
                bed,
                board_contact,
                contact_mesh_m,
                ..
            } => {
                // The bed's own checks (ranges, the particle count's memory estimate),
                // here so that reading the file refuses what preparing it would.
                carve_bed::validate(bed, &self.slope.geometry()).map_err(|e| match e {
                    carve_bed::BedError::Invalid {
                        field,
                        value,
                        valid,
                    } => Violation::new(format!("snow.bed.{field}"), value, valid),
                    other => Violation::new("snow.bed".into(), String::new(), other.to_string()),
                })?;
                bed.particle_contact
                    .validate("snow.bed.particle_contact")
                    .map_err(|e| {
                        Violation::new(
                            "snow.bed.particle_contact".into(),
                            String::new(),
                            e.to_string(),
                        )
                    })?;
                let sl = &bed.sleep;
                for (name, v) in [
                    ("snow.bed.sleep.speed", sl.speed),
                    ("snow.bed.sleep.angular_speed", sl.angular_speed),
                    ("snow.bed.sleep.body_margin", sl.body_margin),
                ] {
                    check(name, v, v >= 0.0, "[0, ∞), finite")?;
                }
                check(
                    "snow.contact_mesh_m",
                    *contact_mesh_m,
                    (0.001..=0.05).contains(contact_mesh_m),
                    "[0.001, 0.05] m",
                )?;
                let c = board_contact;
                for (name, v, ok) in [
                    ("snow.board_contact.k_n", c.k_n, c.k_n > 0.0),
                    ("snow.board_contact.k_s", c.k_s, c.k_s > 0.0),
                    ("snow.board_contact.eta_n", c.eta_n, c.eta_n >= 0.0),
                    ("snow.board_contact.eta_s", c.eta_s, c.eta_s >= 0.0),
                    (
                        "snow.board_contact.mu_static",
                        c.mu_static,
                        c.mu_static >= c.mu_dynamic,
                    ),
                    (
                        "snow.board_contact.mu_dynamic",
                        c.mu_dynamic,
                        c.mu_dynamic >= 0.0,
                    ),
                    ("snow.board_contact.mu_roll", c.mu_roll, c.mu_roll >= 0.0),
                ] {
                    check(name, v, v.is_finite() && ok, "finite, positive springs, non-negative dashpots and friction, mu_static >= mu_dynamic")?;
                }
            }
        }
        let st = &self.start;
        let half = s.width_m / 2.0;
        check(
            "start.x_m",
            st.x_m,
            st.x_m >= -s.start_from_top_m && st.x_m <= s.length_m - s.start_from_top_m,
            "on the slope: [−slope.start_from_top_m, slope.length_m − slope.start_from_top_m] m",
        )?;
        check(
            "start.y_m",
            st.y_m,
            st.y_m.abs() <= half,
            "on the slope: [−slope.width_m/2, slope.width_m/2] m",
        )?;
        check(
            "start.heading_deg",
            st.heading_deg,
            st.heading_deg.abs() <= 180.0,
            "[−180, 180] degrees",
        )?;
        if st.hold_level && !st.settle {
            return Err(Violation::new(
                "start.hold_level".to_string(),
                "true".to_string(),
                "needs start.settle: true (the board is held level while it settles; with \
                 settle: false it starts level on the surface and drops)"
                    .into(),
            ));
        }
        for (name, v) in [
            ("start.velocity_m_s", st.velocity_m_s),
            ("start.angular_velocity_rad_s", st.angular_velocity_rad_s),
        ] {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(Violation::new(
                    name.to_string(),
                    format!("{v:?}"),
                    "every component must be finite".into(),
                ));
            }
        }
        check(
            "duration_s",
            self.duration_s,
            self.duration_s > 0.0 && self.duration_s <= 3600.0,
            "(0, 3600] s",
        )?;
        check(
            "time_step_s",
            self.time_step_s,
            self.time_step_s > 0.0 && self.time_step_s <= self.duration_s,
            "(0, duration_s] s, and at most the snow model's stable limit",
        )?;
        check(
            "output_interval_s",
            self.output_interval_s,
            self.output_interval_s >= self.time_step_s && self.output_interval_s <= self.duration_s,
            "[time_step_s, duration_s] s",
        )?;
        // Refused up front, with the estimate: a run whose recorded samples would not
        // fit in memory (they are kept for the summary) or on a disk.
        let rows = self.duration_s / self.output_interval_s;
        if rows > MAX_OUTPUT_ROWS {
            return Err(Violation::new(
                "output_interval_s".into(),
                self.output_interval_s.to_string(),
                format!(
                    "would record {rows:.0} samples over duration_s = {} s, about {:.1} GB of \
                     timeseries.csv ({CSV_ROW_BYTES} bytes a row); at most {MAX_OUTPUT_ROWS:.0} \
                     samples: raise output_interval_s or shorten the run",
                    self.duration_s,
                    rows * CSV_ROW_BYTES as f64 / 1e9
                ),
            ));
        }
        if let Some(sensor) = &self.sensor {
            let bytes =
                self.duration_s * (sensor.camera_rate_hz + sensor.imu_rate_hz) * TRIAL_ROW_BYTES;
            if bytes > MAX_TRIAL_BYTES {
                return Err(Violation::new(
                    "sensor.imu_rate_hz".into(),
                    sensor.imu_rate_hz.to_string(),
                    format!(
                        "with sensor.camera_rate_hz = {} Hz over duration_s = {} s each \
                         synthetic trial's CSV would be about {:.0} MB ({TRIAL_ROW_BYTES} bytes \
                         a row), more than the {:.0} MB the recording reader accepts: lower \
                         the rates or shorten the run",
                        sensor.camera_rate_hz,
                        self.duration_s,
                        bytes / 1e6,
                        MAX_TRIAL_BYTES / 1e6
                    ),
                ));
            }
        }
        check(
            "gravity_m_s2",
            self.gravity_m_s2,
            self.gravity_m_s2 > 0.0 && self.gravity_m_s2 <= 100.0,
            "(0, 100] m/s²",
        )?;
        check(
            "attack_min_speed_m_s",
            self.attack_min_speed_m_s,
            (0.0..=10.0).contains(&self.attack_min_speed_m_s),
            "[0, 10] m/s",
        )?;
        self.effects.validate()?;
        if let Some(sensor) = &self.sensor {
            sensor.validate()?;
        }
        if let Some(scatter) = &self.scatter {
            scatter.validate()?;
            if scatter.bed_per_trial && self.bed_seed().is_none() {
                return Err(Violation::new(
                    "scatter.bed_per_trial".to_string(),
                    "true".to_string(),
                    "true only for a DEM snow whose bed is poured (snow.bed.layout \
                     Poured or Strip, whose seed each trial changes); this scenario's \
                     bed has no pour seed"
                        .into(),
                ));
            }
        }
        Ok(())
    }

    /// The seed of the DEM bed's pour (layout `Poured` or `Strip`); `None` for any other
    /// snow or layout.
    pub fn bed_seed(&self) -> Option<u64> {
        match &self.snow {
            SnowModel::Dem { bed, .. } => bed.layout.pour_seed(),
            SnowModel::LinearSpring { .. } => None,
        }
    }

    /// Replaces the seed of the DEM bed's pour, so that the scenario rides another pour
    /// of the same bed; a scenario without one ([`Scenario::bed_seed`]) is left as it is.
    pub fn set_bed_seed(&mut self, new: u64) {
        if let SnowModel::Dem { bed, .. } = &mut self.snow {
            if let Some(seed) = bed.layout.pour_seed_mut() {
                *seed = new;
            }
        }
    }
}

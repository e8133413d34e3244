//! The angle-of-repose test and the calibration, as RON files
//! (`scenarios/calibration/*.ron`). Every field has a documented default.

use std::path::Path;

use carve_dem::TangentialModel;
use serde::{Deserialize, Serialize};

use carve_io::{check, Violation};

use crate::error::{locate, CalibrateError};
use crate::material::SnowMaterial;

/// The most particles a calibration's fill may hold (refused up front beyond).
pub const MAX_FILL_PARTICLES: f64 = 2e6;

/// The simulated identification test of the seed paper's Figure 8: a quasi-2D container
/// (a slot between two walls), filled behind a division plate, the plate removed, the
/// flow run until the heap is at rest, the angle of its free surface measured.
///
/// Frame: x along the container from its back wall (x = 0) toward the plate and the end
/// wall, y across the slot (walls at y = 0 and y = `container.depth_m`), z up from the
/// floor (z = 0); gravity (0, 0, −9.81) m/s².
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AngleTest {
    /// The container.
    pub container: Container,
    /// The particles behind the plate.
    pub fill: Fill,
    /// The division plate and how it leaves.
    pub plate: Plate,
    /// Friction of the container's surfaces against the particles.
    pub boundaries: Boundaries,
    /// When the fill behind the plate counts as settled.
    pub settle: RestCriterion,
    /// When the heap after the plate counts as at rest.
    pub flow: RestCriterion,
    /// How the angle is measured.
    pub measure: Measure,
    /// Time step (s). Default 1e-5 s (Table 2's stable limit is 1.33e-5 s).
    pub dt_s: f64,
    /// Let quiet particles sleep (carve-dem `SleepConfig` defaults). Default true: the
    /// settled part of the heap then costs nothing.
    pub sleep: bool,
    /// Seeds of the initial packing (the lattice jitter); the angle is reported as the
    /// mean over them with their spread. Default [1, 2, 3, 4].
    pub seeds: Vec<u64>,
}

/// The container: floor, back wall, end wall and the two walls of the slot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Container {
    /// Length along x from the back wall to the end wall (m). Default 1.0 m.
    pub length_m: f64,
    /// Depth of the slot, along y (m): at least one particle diameter. Default 0.021 m
    /// (1.5 diameters of Table 2's 7 mm particles: one layer whose spheres zig-zag
    /// across the slot, so the packing seen from the side is disordered).
    pub depth_m: f64,
}

/// The fill behind the plate: particles on a loose square lattice with seeded jitter,
/// dropped and settled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Fill {
    /// Width along x from the back wall to the plate's face (m). Default 0.3 m.
    pub width_m: f64,
    /// Height of the lattice before settling (m). Default 0.3 m.
    pub height_m: f64,
    /// Lattice gap between neighbouring particles, as a fraction of the diameter.
    /// Default 0.1.
    pub gap: f64,
    /// Random displacement of each site, as a fraction of the gap (0 to 1: never an
    /// overlap). Default 0.9.
    pub jitter: f64,
}

/// How the division plate leaves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlateRemoval {
    /// Lifted straight up (+z).
    Lift,
    /// Pulled out sideways across the slot (+y).
    Withdraw,
}

/// The division plate: a kinematic box across the slot at x = `fill.width_m`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Plate {
    /// Thickness along x (m). Default 5 mm.
    pub thickness_m: f64,
    /// How it leaves. Default `Lift`.
    pub removal: PlateRemoval,
    /// Speed at which it leaves (m/s). Default 1.0 m/s (a plate pulled by hand).
    pub speed_m_s: f64,
}

/// Friction of the container against the particles. The surfaces take the snow's
/// springs and dashpots; `None` takes the snow's own friction too (so a calibration
/// changes it along with the particles').
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Boundaries {
    /// Floor friction (dimensionless). Default `None` (the snow's μ): the bottom layer
    /// grips as well as the pile does.
    pub floor_mu: Option<f64>,
    /// Friction of the back, end and slot walls. Default `Some(0.0)`: smooth walls, so
    /// the slot's faces do not hold the heap up.
    pub wall_mu: Option<f64>,
    /// Friction of the division plate. Default `Some(0.0)`: the plate does not drag
    /// particles up as it lifts.
    pub plate_mu: Option<f64>,
}

/// A phase ends when all particles but `moving_fraction` of them are slower than
/// `rest_speed_m_s`, for `rest_time_s` on end (after at least `min_time_s`); it fails
/// when that has not happened by `max_time_s`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RestCriterion {
    /// Rest speed (m/s). Default 5e-3 m/s.
    pub rest_speed_m_s: f64,
    /// How long every speed must stay below it (s). Default 0.05 s.
    pub rest_time_s: f64,
    /// Shortest phase (s). Default 0.05 s.
    pub min_time_s: f64,
    /// Longest phase (s). Default 8 s.
    pub max_time_s: f64,
    /// Fraction of the particles that may still move faster than `rest_speed_m_s`, for
    /// a heap with a particle that never settles (a rattler). Default 0: every particle
    /// (a lone mover is often the start of an avalanche: with 1% allowed, a quick-test
    /// heap stopped early at 39° instead of 31°).
    pub moving_fraction: f64,
}

/// The surface-profile line fit (docs/calibration.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Measure {
    /// Lower end of the fitted band, as a fraction of the heap's height. Default 0.2
    /// (leaves out the run-out at the toe).
    pub lo_fraction: f64,
    /// Upper end of the fitted band, as a fraction of the heap's height. Default 0.8
    /// (leaves out the rounded crest and any plateau left against the back wall).
    pub hi_fraction: f64,
    /// Width of the columns of the surface profile, in particle diameters. Default 1.0.
    pub bin_diameters: f64,
    /// A particle counts only if it touches at least this many particles or walls
    /// (strays and lone rollers do not). Default 2.
    pub min_contacts: usize,
    /// Points farther from the first fit than this many robust standard deviations
    /// (1.4826 × median absolute residual) are dropped before the final fit. Default 3.
    pub outlier_sigmas: f64,
}

impl Default for AngleTest {
    fn default() -> Self {
        Self {
            container: Container::default(),
            fill: Fill::default(),
            plate: Plate::default(),
            boundaries: Boundaries::default(),
            settle: RestCriterion::default(),
            flow: RestCriterion::default(),
            measure: Measure::default(),
            dt_s: 1e-5,
            sleep: true,
            seeds: vec![1, 2, 3, 4],
        }
    }
}
impl Default for Container {
    fn default() -> Self {
        Self {
            length_m: 1.0,
            depth_m: 0.021,
        }
    }
}
impl Default for Fill {
    fn default() -> Self {
        Self {
            width_m: 0.3,
            height_m: 0.3,
            gap: 0.1,
            jitter: 0.9,
        }
    }
}
impl Default for Plate {
    fn default() -> Self {
        Self {
            thickness_m: 5e-3,
            removal: PlateRemoval::Lift,
            speed_m_s: 1.0,
        }
    }
}
impl Default for Boundaries {
    fn default() -> Self {
        Self {
            floor_mu: None,
            wall_mu: Some(0.0),
            plate_mu: Some(0.0),
        }
    }
}
impl Default for RestCriterion {
    fn default() -> Self {
        Self {
            rest_speed_m_s: 5e-3,
            rest_time_s: 0.05,
            min_time_s: 0.05,
            max_time_s: 8.0,
            moving_fraction: 0.0,
        }
    }
}
impl Default for Measure {
    fn default() -> Self {
        Self {
            lo_fraction: 0.2,
            hi_fraction: 0.8,
            bin_diameters: 1.0,
            min_contacts: 2,
            outlier_sigmas: 3.0,
        }
    }
}

impl RestCriterion {
    fn check(&self, p: &str) -> Result<(), Violation> {
        check(
            &format!("{p}.rest_speed_m_s"),
            self.rest_speed_m_s,
            self.rest_speed_m_s > 0.0,
            "(0, ∞) m/s",
        )?;
        check(
            &format!("{p}.rest_time_s"),
            self.rest_time_s,
            self.rest_time_s >= 0.0,
            "[0, ∞) s",
        )?;
        check(
            &format!("{p}.min_time_s"),
            self.min_time_s,
            self.min_time_s >= 0.0,
            "[0, ∞) s",
        )?;
        check(
            &format!("{p}.max_time_s"),
            self.max_time_s,
            self.max_time_s > self.min_time_s + self.rest_time_s && self.max_time_s <= 1e3,
            "(min_time_s + rest_time_s, 1000] s",
        )?;
        check(
            &format!("{p}.moving_fraction"),
            self.moving_fraction,
            (0.0..0.5).contains(&self.moving_fraction),
            "[0, 0.5)",
        )
    }
}

impl AngleTest {
    /// Checks every field against `material` (the container must hold its particles);
    /// field names are prefixed with `prefix` (e.g. `test.`).
    pub(crate) fn check(&self, material: &SnowMaterial, prefix: &str) -> Result<(), Violation> {
        let f = |name: &str| format!("{prefix}{name}");
        let d = 2.0 * material.radius_m;
        let c = &self.container;
        check(
            &f("container.depth_m"),
            c.depth_m,
            c.depth_m >= d * 1.001 && c.depth_m <= 50.0 * d,
            &format!(
                "[{:.4}, {:.4}] m: at least one particle diameter ({:.4} m, plus 0.1%) and at most 50",
                d * 1.001,
                50.0 * d,
                d
            ),
        )?;
        let fl = &self.fill;
        check(
            &f("fill.width_m"),
            fl.width_m,
            fl.width_m >= 3.0 * d * (1.0 + fl.gap.max(0.0)),
            &format!(
                "at least three lattice sites, {:.4} m",
                3.0 * d * (1.0 + fl.gap.max(0.0))
            ),
        )?;
        check(
            &f("fill.height_m"),
            fl.height_m,
            fl.height_m >= 3.0 * d * (1.0 + fl.gap.max(0.0)),
            &format!(
                "at least three lattice rows, {:.4} m",
                3.0 * d * (1.0 + fl.gap.max(0.0))
            ),
        )?;
        check(
            &f("fill.gap"),
            fl.gap,
            fl.gap > 0.0 && fl.gap <= 1.0,
            "(0, 1]",
        )?;
        check(
            &f("fill.jitter"),
            fl.jitter,
            (0.0..=1.0).contains(&fl.jitter),
            "[0, 1]",
        )?;
        // Refused up front, with the estimate: a fill the solver's memory cannot hold
        // (about 1 KB a particle, as for the DEM bed).
        let site = d * (1.0 + fl.gap);
        let layers = ((c.depth_m - d) / site).floor() + 1.0;
        let rows = fl.height_m / (site * 3f64.sqrt() / 2.0);
        let count = (fl.width_m / site) * rows * layers;
        if count > MAX_FILL_PARTICLES {
            return Err(Violation::new(
                f("fill.width_m"),
                format!("{}", fl.width_m),
                format!(
                    "with fill.height_m = {} m the fill would hold about {count:.0} particles \
                     (about {:.1} GB of solver memory at 1 KB each), more than the \
                     {MAX_FILL_PARTICLES:.0} a calibration may have",
                    fl.height_m,
                    count * 1024.0 / 1e9
                ),
            ));
        }
        let p = &self.plate;
        check(
            &f("plate.thickness_m"),
            p.thickness_m,
            p.thickness_m > 0.0 && p.thickness_m <= fl.width_m,
            "(0, fill.width_m] m",
        )?;
        check(
            &f("plate.speed_m_s"),
            p.speed_m_s,
            p.speed_m_s > 0.0 && p.speed_m_s <= 100.0,
            "(0, 100] m/s",
        )?;
        let room = fl.width_m + p.thickness_m + 4.0 * d;
        check(
            &f("container.length_m"),
            c.length_m,
            c.length_m >= room,
            &format!(
                "at least fill.width_m + plate.thickness_m + 4 diameters = {room:.4} m (room for the heap beyond the plate)"
            ),
        )?;
        let b = &self.boundaries;
        for (name, mu) in [
            ("boundaries.floor_mu", b.floor_mu),
            ("boundaries.wall_mu", b.wall_mu),
            ("boundaries.plate_mu", b.plate_mu),
        ] {
            if let Some(mu) = mu {
                check(&f(name), mu, mu >= 0.0, "[0, ∞) or None")?;
            }
        }
        self.settle.check(&f("settle"))?;
        self.flow.check(&f("flow"))?;
        let m = &self.measure;
        check(
            &f("measure.lo_fraction"),
            m.lo_fraction,
            m.lo_fraction >= 0.0 && m.lo_fraction < m.hi_fraction,
            "[0, measure.hi_fraction)",
        )?;
        check(
            &f("measure.hi_fraction"),
            m.hi_fraction,
            m.hi_fraction > m.lo_fraction && m.hi_fraction <= 1.0,
            "(measure.lo_fraction, 1]",
        )?;
        check(
            &f("measure.bin_diameters"),
            m.bin_diameters,
            m.bin_diameters > 0.0 && m.bin_diameters <= 10.0,
            "(0, 10]",
        )?;
        check(
            &f("measure.outlier_sigmas"),
            m.outlier_sigmas,
            m.outlier_sigmas > 0.0,
            "(0, ∞)",
        )?;
        check(
            &f("dt_s"),
            self.dt_s,
            self.dt_s > 0.0,
            "(0, stable limit] s",
        )?;
        if self.seeds.is_empty() {
            return Err(Violation::new(
                f("seeds"),
                "[]".into(),
                "give at least one seed".into(),
            ));
        }
        Ok(())
    }

    /// Checks every field of a test built in code against `material`.
    pub fn validate(&self, material: &SnowMaterial) -> Result<(), CalibrateError> {
        material
            .check("material.")
            .map_err(CalibrateError::from_violation)?;
        self.check(material, "")
            .map_err(CalibrateError::from_violation)
    }
}

/// A contact parameter the calibration may vary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Param {
    /// Particle–particle friction μ_t: sets `mu_static` and `mu_dynamic` together.
    MuT,
    /// Normal dashpot η_n (N·s/m).
    EtaN,
    /// Tangential dashpot η_s (N·s/m).
    EtaS,
    /// Both dashpots scaled together by a dimensionless factor on the start values.
    EtaScale,
    /// Normal stiffness k_n (N/m).
    KN,
    /// Tangential stiffness k_s (N/m).
    KS,
}

impl Param {
    /// Short name, as in the report.
    pub fn name(self) -> &'static str {
        match self {
            Param::MuT => "mu_t",
            Param::EtaN => "eta_n",
            Param::EtaS => "eta_s",
            Param::EtaScale => "eta_scale",
            Param::KN => "k_n",
            Param::KS => "k_s",
        }
    }

    /// Unit of the value.
    pub fn unit(self) -> &'static str {
        match self {
            Param::MuT | Param::EtaScale => "",
            Param::EtaN | Param::EtaS => "N·s/m",
            Param::KN | Param::KS => "N/m",
        }
    }

    /// The value of this parameter in `m` (relative to `start` for `EtaScale`).
    pub fn get(self, m: &SnowMaterial, start: &SnowMaterial) -> f64 {
        match self {
            Param::MuT => m.mu_static,
            Param::EtaN => m.eta_n,
            Param::EtaS => m.eta_s,
            Param::EtaScale => {
                if start.eta_n > 0.0 {
                    m.eta_n / start.eta_n
                } else if start.eta_s > 0.0 {
                    m.eta_s / start.eta_s
                } else {
                    1.0
                }
            }
            Param::KN => m.k_n,
            Param::KS => m.k_s,
        }
    }

    /// `m` with this parameter set to `v` (dashpots scaled from `start` for `EtaScale`).
    pub fn set(self, m: &SnowMaterial, start: &SnowMaterial, v: f64) -> SnowMaterial {
        let mut out = *m;
        match self {
            Param::MuT => {
                out.mu_static = v;
                out.mu_dynamic = v;
            }
            Param::EtaN => out.eta_n = v,
            Param::EtaS => out.eta_s = v,
            Param::EtaScale => {
                out.eta_n = start.eta_n * v;
                out.eta_s = start.eta_s * v;
            }
            Param::KN => out.k_n = v,
            Param::KS => out.k_s = v,
        }
        out
    }

    /// Whether `lo` is a physical lower bound (friction and dashpots may be 0,
    /// stiffnesses and the dashpot scale may not).
    fn lower_ok(self, lo: f64) -> bool {
        match self {
            Param::MuT | Param::EtaN | Param::EtaS => lo >= 0.0,
            Param::EtaScale | Param::KN | Param::KS => lo > 0.0,
        }
    }
}

/// One free parameter and its search interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FreeParam {
    /// Which parameter.
    pub param: Param,
    /// Lower bound (in the parameter's unit).
    pub lo: f64,
    /// Upper bound (in the parameter's unit), > `lo`.
    pub hi: f64,
}

/// A calibration: the test, the starting material (fixed parameters keep its values),
/// the free parameters with bounds, and when to stop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Calibration {
    /// The angle-of-repose test. Default `AngleTest::default()`.
    pub test: AngleTest,
    /// The starting material; every parameter not in `free` keeps its value. Default
    /// Table 2.
    pub start: SnowMaterial,
    /// The free parameters, searched one after another (docs/calibration.md). Default:
    /// μ_t in [0.02, 0.8], then η_n in [0.2, 4.0] N·s/m, then η_s in [0.1, 1.5] N·s/m
    /// (1.5 keeps the stable step above 1e-5 s);
    /// stiffness fixed at Table 2.
    pub free: Vec<FreeParam>,
    /// Stop when the mean angle is within this of the target (degrees). Default 0.3°.
    pub tolerance_deg: f64,
    /// Stop when the bracket on the parameter is narrower than this fraction of its
    /// bounds' width. Default 0.005.
    pub bracket_fraction: f64,
    /// Most evaluations (each a test over every seed). Default 24.
    pub max_evaluations: usize,
}

impl Default for Calibration {
    fn default() -> Self {
        Self {
            test: AngleTest::default(),
            start: SnowMaterial::table2(),
            free: vec![
                FreeParam {
                    param: Param::MuT,
                    lo: 0.02,
                    hi: 0.8,
                },
                FreeParam {
                    param: Param::EtaN,
                    lo: 0.2,
                    hi: 4.0,
                },
                FreeParam {
                    param: Param::EtaS,
                    lo: 0.1,
                    hi: 1.5,
                },
            ],
            tolerance_deg: 0.3,
            bracket_fraction: 0.005,
            max_evaluations: 24,
        }
    }
}

impl Calibration {
    pub(crate) fn check(&self) -> Result<(), Violation> {
        self.start.check("start.")?;
        self.test.check(&self.start, "test.")?;
        if self.free.is_empty() {
            return Err(Violation::new(
                "free".into(),
                "[]".into(),
                "name at least one free parameter".into(),
            ));
        }
        for (i, fp) in self.free.iter().enumerate() {
            let name = fp.param.name();
            if self.free[..i].iter().any(|o| o.param == fp.param) {
                return Err(Violation::new(
                    format!("free[{i}].param"),
                    name.into(),
                    "each parameter may be free only once".into(),
                ));
            }
            check(
                &format!("free[{i}].lo"),
                fp.lo,
                fp.param.lower_ok(fp.lo),
                &format!(
                    "{} for {name}: a physical value",
                    if fp.param.lower_ok(0.0) {
                        "[0, ∞)"
                    } else {
                        "(0, ∞)"
                    }
                ),
            )?;
            check(
                &format!("free[{i}].hi"),
                fp.hi,
                fp.hi > fp.lo,
                &format!(
                    "(lo = {}, ∞): the bounds of {name} are inverted or empty",
                    fp.lo
                ),
            )?;
            // Stiffer springs and heavier dashpots lower the stable step: a bound the
            // test's time step cannot integrate is refused here, not mid-search.
            for (end, v) in [("lo", fp.lo), ("hi", fp.hi)] {
                let m = fp.param.set(&self.start, &self.start, v);
                let limit = stable_step(&m);
                if self.test.dt_s > limit {
                    return Err(Violation::new(
                        format!("free[{i}].{end}"),
                        format!("{v}"),
                        format!(
                            "at {name} = {v} the stable time step is {limit:.3e} s, below test.dt_s = {:.3e} s (docs/dem-integration.md): narrow the bound or lower test.dt_s",
                            self.test.dt_s
                        ),
                    ));
                }
            }
            if fp.param == Param::MuT && fp.hi > 10.0 {
                return Err(Violation::new(
                    format!("free[{i}].hi"),
                    format!("{}", fp.hi),
                    "valid range for mu_t: (lo, 10]".into(),
                ));
            }
        }
        check(
            "tolerance_deg",
            self.tolerance_deg,
            self.tolerance_deg > 0.0 && self.tolerance_deg < 45.0,
            "(0, 45) degrees",
        )?;
        check(
            "bracket_fraction",
            self.bracket_fraction,
            self.bracket_fraction > 0.0 && self.bracket_fraction < 1.0,
            "(0, 1)",
        )?;
        if self.max_evaluations < 2 {
            return Err(Violation::new(
                "max_evaluations".into(),
                format!("{}", self.max_evaluations),
                "at least 2 (both bounds of the first free parameter)".into(),
            ));
        }
        Ok(())
    }

    /// Checks every field of a calibration built in code; errors name the field.
    pub fn validate(&self) -> Result<(), CalibrateError> {
        self.check().map_err(CalibrateError::from_violation)
    }

    /// Parses and checks the text of a calibration file; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, CalibrateError> {
        let c: Calibration = carve_io::parse_ron(text, path)?;
        c.check().map_err(|v| locate(v, text, path))?;
        Ok(c)
    }

    /// Reads, parses and checks a calibration file (errors name the file, line and
    /// field).
    pub fn load(path: &Path) -> Result<Self, CalibrateError> {
        let text = carve_io::read_text(path)?;
        Self::parse(&text, path)
    }
}

/// The stable time step (s) of two particles of `m` in contact, as carve-dem computes
/// it (normal: half the mass; tangential: a seventh, for the spheres' rotational
/// inertia) with its default safety factor 0.5.
pub fn stable_step(m: &SnowMaterial) -> f64 {
    let normal = carve_dem::timestep::oscillator_limit(m.k_n, m.eta_n, m.mass_kg / 2.0);
    let tangential = carve_dem::timestep::oscillator_limit(m.k_s, m.eta_s, m.mass_kg / 7.0);
    0.5 * normal.min(tangential)
}

/// The contact law's tangential reading of `m`, for reports.
pub fn tangential_name(m: &SnowMaterial) -> &'static str {
    match m.law.tangential {
        TangentialModel::HistorySpringCap => "HistorySpringCap (LIGGGHTS)",
        TangentialModel::HistoryTotalCap => "HistoryTotalCap (LAMMPS)",
        TangentialModel::None => "None",
        // The enum is non-exhaustive: a model carve-dem adds later is named by its file.
        _ => "another model (see the material file)",
    }
}

//! The linear spring model: per-element reaction and friction, settling, stable step.

use std::collections::HashMap;

use glam::{DMat3, DVec3};

use carve_ride::{
    orientation_from_angles, stable_step_limit, BoardState, Hold, Pose, Posture, RigidBody, Snow,
    SnowError, StableStep, Wrench,
};

use carve_io::{check, Violation};

use crate::surface::{PlaneSurface, Surface};
use crate::wrench::{elastic_wrench, general_wrench, ElementColumns};

/// Multiple of the static load per element assumed by the friction part of the stable
/// step bound (dynamic loads while the board rocks and edges exceed the static one).
pub const LOAD_FACTOR: f64 = 2.0;

/// Direction of the reaction F_Rp of eq. (5); see `docs/spring-model.md`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub enum ReactionDirection {
    /// Along the penetrated element's own inward normal (−n_p, into the board): a base
    /// tilted by the edge angle gets a reaction component across the slope, and the
    /// boards turn as in the paper's Figure 9. The default.
    #[default]
    ElementNormal,
    /// Along the undisturbed surface's normal (+Z of the slope frame): with isotropic
    /// friction nothing pushes a tilted board sideways, and no board turns.
    SurfaceNormal,
}

impl ReactionDirection {
    /// The name as written in scenario files and reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            ReactionDirection::ElementNormal => "ElementNormal",
            ReactionDirection::SurfaceNormal => "SurfaceNormal",
        }
    }
}

/// Parameters of the linear spring model (Table 3 for K and μ_b). The defaults
/// ([`SpringParams::default`]) and the valid ranges ([`SpringParams::check`]) are defined
/// here only; a scenario's `snow: LinearSpring(..)` takes both from this type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringParams {
    /// Spring constant per unit area K, (N/m)/m² (Table 3: 1.67e5). Range (0, ∞).
    pub k: f64,
    /// Board–slope friction coefficient μ_b (Table 3: 0.122). Range [0, 10].
    pub mu: f64,
    /// Regularisation speed v_s of the friction, m/s: the friction of an element sliding
    /// at tangential speed u is μ_b F_R u / √(u² + v_s²) against its sliding velocity,
    /// so it vanishes smoothly at rest instead of flipping sign every step. Default
    /// 0.001. Range (0, 1].
    pub slip_speed: f64,
    /// Direction of the reaction.
    pub reaction: ReactionDirection,
    /// Voigt damping per unit area C, N s/m³ (= (N/m)/m² per m/s): an element's normal
    /// force is max(0, ΔA (p + C δ̇)) with δ̇ its penetration rate, only while δ > 0 (no
    /// tension). Default 0: eq. (5), which has no damping. Range [0, 1e5].
    pub damping_n_s_per_m3: f64,
    /// Penetration hardness H, Pa (Mössner et al.): `None` (default) keeps the snow
    /// purely elastic; `Some(H)` makes it plastic: virgin snow follows
    /// p_v(δ) = K δ / (1 + K δ / H) and keeps a groove (`docs/spring-model.md`).
    pub hardness_pa: Option<f64>,
    /// Side of the square cells of the groove's height field, m (used only with a
    /// hardness). Default 0.005. Range [0.001, 0.05].
    pub groove_cell_m: f64,
}

/// Default side of the groove's cells, m.
pub const DEFAULT_GROOVE_CELL_M: f64 = 0.005;

impl Default for SpringParams {
    /// Table 3 with v_s = 1 mm/s, the reaction along the element normal, no damping and
    /// no hardness (eq. (5) as written).
    fn default() -> Self {
        Self {
            k: 1.67e5,
            mu: 0.122,
            slip_speed: 1e-3,
            reaction: ReactionDirection::ElementNormal,
            damping_n_s_per_m3: 0.0,
            hardness_pa: None,
            groove_cell_m: DEFAULT_GROOVE_CELL_M,
        }
    }
}

impl SpringParams {
    /// Largest board–slope friction coefficient μ_b accepted.
    pub const MAX_MU: f64 = 10.0;
    /// Largest friction regularisation speed v_s accepted, m/s.
    pub const MAX_SLIP_SPEED_M_S: f64 = 1.0;
    /// Largest damping per unit area C accepted, N s/m³ (R600's heave is critically
    /// damped at about 3,300).
    pub const MAX_DAMPING_N_S_PER_M3: f64 = 1e5;
    /// Smallest groove cell side accepted, m.
    pub const MIN_GROOVE_CELL_M: f64 = 0.001;
    /// Largest groove cell side accepted, m.
    pub const MAX_GROOVE_CELL_M: f64 = 0.05;

    /// Checks every parameter against its valid range, the one place these ranges are
    /// defined: [`LinearSpring::new`] and the scenario file (`snow: LinearSpring(..)`)
    /// both refuse what this refuses. The violation names the field as a scenario file
    /// writes it (`k_n_per_m3`, `mu_b`, `slip_speed_m_s`, `damping_n_s_per_m3`,
    /// `hardness_pa`, `groove_cell_m`).
    pub fn check(&self) -> Result<(), Violation> {
        check("k_n_per_m3", self.k, self.k > 0.0, "(0, ∞) N/m³")?;
        check(
            "mu_b",
            self.mu,
            (0.0..=Self::MAX_MU).contains(&self.mu),
            &format!("[0, {}]", Self::MAX_MU),
        )?;
        check(
            "slip_speed_m_s",
            self.slip_speed,
            self.slip_speed > 0.0 && self.slip_speed <= Self::MAX_SLIP_SPEED_M_S,
            &format!("(0, {}] m/s", Self::MAX_SLIP_SPEED_M_S),
        )?;
        check(
            "damping_n_s_per_m3",
            self.damping_n_s_per_m3,
            (0.0..=Self::MAX_DAMPING_N_S_PER_M3).contains(&self.damping_n_s_per_m3),
            &format!("[0, {:e}] N s/m³", Self::MAX_DAMPING_N_S_PER_M3),
        )?;
        if let Some(h) = self.hardness_pa {
            check("hardness_pa", h, h > 0.0, "(0, ∞) Pa, finite")?;
        }
        check(
            "groove_cell_m",
            self.groove_cell_m,
            (Self::MIN_GROOVE_CELL_M..=Self::MAX_GROOVE_CELL_M).contains(&self.groove_cell_m),
            &format!(
                "[{}, {}] m",
                Self::MIN_GROOVE_CELL_M,
                Self::MAX_GROOVE_CELL_M
            ),
        )
    }

    /// The virgin loading curve p_v(δ) = K δ / (1 + K δ / H), Pa, for a penetration
    /// δ ≥ 0 (m); K δ without a hardness.
    pub fn virgin_pressure(&self, depth: f64) -> f64 {
        match self.hardness_pa {
            None => self.k * depth,
            Some(h) => {
                let kd = self.k * depth;
                kd / (1.0 + kd / h)
            }
        }
    }
}

/// One small element p of the board's base, board frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringElement {
    /// Centre of the element on the base surface, board frame, m.
    pub centre: DVec3,
    /// Unit normal pointing out of the board into the snow (−Z on the flat base).
    pub normal: DVec3,
    /// Area ΔA_p, m².
    pub area: f64,
}

/// Why a linear spring model could not be built or settled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TerrainError {
    /// A parameter is out of range ([`SpringParams::check`]).
    #[error("linear spring parameter `{field}` = {value}: {reason}")]
    InvalidParam {
        /// The parameter, named as a scenario file writes it (`k_n_per_m3`, `mu_b`, ...).
        field: String,
        /// Its value.
        value: String,
        /// What is wrong, with the valid range.
        reason: String,
    },
    /// A base element is invalid.
    #[error("base element {index}: {message}")]
    InvalidElement {
        /// Its index.
        index: usize,
        /// What is wrong.
        message: String,
    },
}

/// A groove cell index (column along X, row along Y of the slope frame).
type Cell = (i64, i64);

/// FxHash-style hasher for cell indices: cheap, and deterministic (no random seed; the
/// map is only looked up, never iterated in an order that matters).
#[derive(Default, Clone, Copy)]
struct CellHasher(u64);

impl std::hash::Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_i64(&mut self, x: i64) {
        self.write_u64(x as u64);
    }
}

type CellMap = HashMap<Cell, f64, std::hash::BuildHasherDefault<CellHasher>>;

/// The linear spring snow model over a surface `S` (the slope plane by default).
pub struct LinearSpring<S: Surface = PlaneSurface> {
    params: SpringParams,
    surface: S,
    elements: Vec<SpringElement>,
    /// The same elements as columns, which the wrench reads (`crate::wrench`).
    columns: ElementColumns,
    total_area: f64,
    /// Elements in contact at the last evaluation.
    last_contacts: usize,
    /// The groove (with a hardness): plastic depth d_p ≥ 0 below the undisturbed surface
    /// of every touched cell, m. Lookups only; never iterated in an order that matters.
    groove: CellMap,
    /// Scratch: the yields found by the last evaluation, (cell, new d_p).
    yields: Vec<(Cell, f64)>,
}

impl<S: Surface> std::fmt::Debug for LinearSpring<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LinearSpring")
            .field("params", &self.params)
            .field("elements", &self.elements.len())
            .field("total_area", &self.total_area)
            .finish()
    }
}

impl LinearSpring<PlaneSurface> {
    /// A linear spring model on the slope plane.
    pub fn on_plane(
        params: SpringParams,
        elements: Vec<SpringElement>,
    ) -> Result<Self, TerrainError> {
        Self::new(params, PlaneSurface, elements)
    }
}

impl<S: Surface> LinearSpring<S> {
    /// A linear spring model over `surface` reacting on the board's base `elements`.
    pub fn new(
        params: SpringParams,
        surface: S,
        elements: Vec<SpringElement>,
    ) -> Result<Self, TerrainError> {
        params.check().map_err(|v| TerrainError::InvalidParam {
            field: v.field,
            value: v.value,
            reason: v.reason,
        })?;
        if elements.is_empty() {
            return Err(TerrainError::InvalidElement {
                index: 0,
                message: "the board has no base elements".into(),
            });
        }
        let mut out = Vec::with_capacity(elements.len());
        for (index, e) in elements.into_iter().enumerate() {
            let err = |message: String| Err(TerrainError::InvalidElement { index, message });
            if !e.centre.is_finite() {
                return err(format!("centre must be finite, got {}", e.centre));
            }
            if !(e.area.is_finite() && e.area > 0.0) {
                return err(format!("area must be positive and finite, got {}", e.area));
            }
            let len = e.normal.length();
            if !(len.is_finite() && len > 1e-12) {
                return err(format!(
                    "normal must be a non-zero vector, got {}",
                    e.normal
                ));
            }
            out.push(SpringElement {
                normal: e.normal / len,
                ..e
            });
        }
        let total_area = out.iter().map(|e| e.area).sum();
        Ok(Self {
            params,
            surface,
            columns: ElementColumns::new(&out),
            elements: out,
            total_area,
            last_contacts: 0,
            groove: CellMap::default(),
            yields: Vec::new(),
        })
    }

    /// The model's parameters.
    pub fn params(&self) -> &SpringParams {
        &self.params
    }

    /// The base elements, board frame.
    pub fn elements(&self) -> &[SpringElement] {
        &self.elements
    }

    /// Total base area Σ ΔA_p, m².
    pub fn total_area(&self) -> f64 {
        self.total_area
    }

    /// Number of elements in contact at the last [`Snow::step`].
    pub fn last_contacts(&self) -> usize {
        self.last_contacts
    }

    /// The groove cell holding the slope-frame point (x, y).
    fn cell_of(&self, x: f64, y: f64) -> Cell {
        let c = self.params.groove_cell_m;
        (floor_index(x / c), floor_index(y / c))
    }

    /// Plastic depth of the groove at the slope-frame point (x, y), m (0 where the snow
    /// is untouched or without a hardness).
    pub fn groove_depth(&self, x: f64, y: f64) -> f64 {
        self.groove.get(&self.cell_of(x, y)).copied().unwrap_or(0.0)
    }

    /// Deepest plastic depth of the groove, m (0 without a hardness).
    pub fn groove_depth_max(&self) -> f64 {
        self.groove.values().fold(0.0, |m, &d| m.max(d))
    }

    /// Number of groove cells touched so far.
    pub fn groove_cells(&self) -> usize {
        self.groove.len()
    }

    /// Forgets the groove: the snow is virgin again.
    pub fn clear_groove(&mut self) {
        self.groove.clear();
    }

    /// Contact wrench on the board at `state` (force, moment about the centre of mass,
    /// slope frame) and the number of elements in contact, on the snow as it is now (with
    /// a hardness: the current groove). Pure: the groove is not changed (see
    /// [`Snow::step`]).
    #[inline]
    pub fn wrench(&self, state: &BoardState) -> (Wrench, usize) {
        self.evaluate(state, None)
    }

    /// The wrench of [`Self::wrench`]; with `yields`, each yielding element's (cell, new
    /// plastic depth) is pushed onto it.
    fn evaluate(
        &self,
        state: &BoardState,
        mut yields: Option<&mut Vec<(Cell, f64)>>,
    ) -> (Wrench, usize) {
        let p = &self.params;
        // Eq. (5)–(6) alone (the paper's, and Table 3's snow) reads no groove.
        if p.damping_n_s_per_m3 == 0.0 && p.hardness_pa.is_none() {
            return elastic_wrench(&self.columns, &self.surface, p, state);
        }
        let pressure = |x: f64, y: f64, depth: f64| match p.hardness_pa {
            None => p.k * depth,
            Some(_) => {
                let cell = self.cell_of(x, y);
                let d_p = self.groove.get(&cell).copied().unwrap_or(0.0);
                let p_e = p.k * (depth - d_p);
                let p_v = p.virgin_pressure(depth);
                if p_e > p_v {
                    if let Some(y) = yields.as_deref_mut() {
                        y.push((cell, depth - p_v / p.k));
                    }
                    p_v
                } else {
                    p_e.max(0.0)
                }
            }
        };
        general_wrench(&self.columns, &self.surface, p, state, pressure)
    }

    /// The wrench at `state` on the current groove, then the groove deepened where the
    /// elements yielded (with a hardness; without one, the wrench only).
    pub fn press(&mut self, state: &BoardState) -> (Wrench, usize) {
        let mut yields = std::mem::take(&mut self.yields);
        yields.clear();
        let out = self.evaluate(state, Some(&mut yields));
        for &(cell, d) in &yields {
            let slot = self.groove.entry(cell).or_insert(0.0);
            if d > *slot {
                *slot = d;
            }
        }
        self.yields = yields;
        out
    }

    /// The board's weight normal to the slope, N, if the snow can carry it at rest: gravity
    /// must press the board into the snow, and a plastic snow must hold the weight on the
    /// base's area below its hardness.
    fn settle_weight(&self, body: &RigidBody, gravity: DVec3) -> Result<f64, SnowError> {
        let g_n = -gravity.z;
        if !(g_n.is_finite() && g_n > 0.0) {
            return Err(SnowError(format!(
                "cannot settle: gravity {gravity} m/s² does not press the board into the snow"
            )));
        }
        let weight = body.mass * g_n;
        if let Some(h) = self.params.hardness_pa {
            if weight >= h * self.total_area {
                return Err(SnowError(format!(
                    "cannot settle: the snow's hardness {h} Pa carries at most H A = {:.4} N \
                     on the base area {:.4e} m², less than the board's weight normal to the \
                     slope, {weight:.4} N (the board would sink without end)",
                    h * self.total_area,
                    self.total_area
                )));
            }
        }
        Ok(weight)
    }

    /// The sinkage of the whole base pressed uniformly by `weight` (N), m: the settles'
    /// first guess. With a hardness, on the virgin curve p_v(δ) = W/A.
    fn plate_sinkage(&self, weight: f64) -> f64 {
        let sink = weight / (self.params.k * self.total_area);
        match self.params.hardness_pa {
            Some(h) => sink / (1.0 - weight / (self.total_area * h)),
            None => sink,
        }
    }

    /// The pose in which the board rests on the snow at zero velocity: the board centre
    /// keeps `requested`'s in-plane position and heading; its height, pitch and edge
    /// angle are solved (Newton's method) so that the reaction balances gravity's normal
    /// component and has no moment about the centre of mass in the slope plane.
    pub fn equilibrium(
        &self,
        body: &RigidBody,
        gravity: DVec3,
        requested: Pose,
    ) -> Result<Pose, SnowError> {
        let weight = self.settle_weight(body, gravity)?;
        let heading = Posture::new(requested.orientation, DVec3::ZERO, f64::INFINITY).heading;
        let (x0, y0) = (requested.origin.x, requested.origin.y);
        let pose_of = |u: [f64; 3]| Pose {
            origin: DVec3::new(x0, y0, u[0]),
            orientation: orientation_from_angles(heading, u[1], u[2]),
        };
        let residual = |u: [f64; 3]| {
            let state = BoardState::at_rest(pose_of(u), body.cog);
            let (w, _) = self.wrench(&state);
            DVec3::new(w.force.z - weight, w.moment.x, w.moment.y)
        };
        // Start: uniform sinkage of the whole base, level board, surface height at the
        // centre.
        let sink = self.plate_sinkage(weight);
        let h0 = self.surface.height(x0, y0);
        let mut u = [h0 - sink, 0.0, 0.0];
        let length_scale = self
            .elements
            .iter()
            .map(|e| e.centre.length())
            .fold(1e-3, f64::max);
        let tol_f = 1e-11 * weight;
        let tol_m = 1e-11 * weight * length_scale;
        for _ in 0..100 {
            let r = residual(u);
            if r.x.abs() < tol_f && r.y.abs() < tol_m && r.z.abs() < tol_m {
                return Ok(pose_of(u));
            }
            let steps = [1e-4 * sink.max(1e-9), 1e-7, 1e-7];
            let mut cols = [DVec3::ZERO; 3];
            for j in 0..3 {
                let mut up = u;
                up[j] += steps[j];
                let mut dn = u;
                dn[j] -= steps[j];
                cols[j] = (residual(up) - residual(dn)) / (2.0 * steps[j]);
            }
            let jac = DMat3::from_cols(cols[0], cols[1], cols[2]);
            let det = jac.determinant();
            if !(det.is_finite() && det.abs() > 0.0) {
                break;
            }
            let mut du = jac.inverse() * (-r);
            // Keep each Newton step modest so a poor start cannot throw the board off.
            let lim_z = 5.0 * sink.max(1e-4);
            let scale = (du.x.abs() / lim_z)
                .max(du.y.abs() / 0.05)
                .max(du.z.abs() / 0.05)
                .max(1.0);
            du /= scale;
            u = [u[0] + du.x, u[1] + du.y, u[2] + du.z];
            if !(u[0].is_finite() && u[1].is_finite() && u[2].is_finite()) {
                break;
            }
        }
        Err(SnowError(format!(
            "could not find the board's resting pose on the linear spring snow (mass {} kg, \
             centre of mass {} m): is the centre of mass above the base?",
            body.mass, body.cog
        )))
    }

    /// The pose in which the board, held at `requested`'s attitude (its pitch and edge
    /// angle kept), rests on the snow at zero velocity: only the height of the board
    /// centre is solved, so that the reaction's component normal to the slope balances
    /// gravity's; the moments are left to act at the release. Newton's method on the
    /// height, its derivative by a central difference.
    pub fn equilibrium_level(
        &self,
        body: &RigidBody,
        gravity: DVec3,
        requested: Pose,
    ) -> Result<Pose, SnowError> {
        let weight = self.settle_weight(body, gravity)?;
        let pose_at = |z: f64| Pose {
            origin: DVec3::new(requested.origin.x, requested.origin.y, z),
            orientation: requested.orientation,
        };
        let residual = |z: f64| {
            let (w, _) = self.wrench(&BoardState::at_rest(pose_at(z), body.cog));
            w.force.z - weight
        };
        let sink = self.plate_sinkage(weight);
        let (x0, y0) = (requested.origin.x, requested.origin.y);
        let mut z = self.surface.height(x0, y0) - sink;
        let tol = 1e-11 * weight;
        for _ in 0..100 {
            let r = residual(z);
            if r.abs() < tol {
                return Ok(pose_at(z));
            }
            let h = 1e-4 * sink.max(1e-9);
            let slope = (residual(z + h) - residual(z - h)) / (2.0 * h);
            if !(slope.is_finite() && slope.abs() > 0.0) {
                break;
            }
            // Keep each step modest so a poor start cannot throw the board off.
            let lim = 5.0 * sink.max(1e-4);
            z -= (r / slope).clamp(-lim, lim);
            if !z.is_finite() {
                break;
            }
        }
        Err(SnowError(format!(
            "could not find the level board's resting height on the linear spring snow \
             (mass {} kg, weight normal to the slope {weight:.4} N)",
            body.mass
        )))
    }

    /// The stable step bound of [`Snow::max_stable_step`], s, with its derivation.
    pub fn stable_step(&self, body: &RigidBody, gravity: DVec3) -> StableStep {
        let p = &self.params;
        let m = body.mass;
        let i_inv = body.inertia_inv();
        // Mobility of a unit force along `t` at the element centre (relative to the cog).
        let mobility = |r: DVec3, t: DVec3| {
            let a = r.cross(t);
            1.0 / m + a.dot(i_inv * a)
        };
        let mut omega2 = 0.0;
        let mut gamma = 0.0;
        // Load per unit area if the whole base carried the full weight, times a margin.
        let pressure = LOAD_FACTOR * m * gravity.length() / self.total_area;
        for e in &self.elements {
            let r = e.centre - body.cog;
            omega2 += p.k * e.area * mobility(r, e.normal);
            let c = p.mu * pressure * e.area / p.slip_speed;
            gamma += c * (mobility(r, DVec3::X) + mobility(r, DVec3::Y) + mobility(r, DVec3::Z));
        }
        // The friction's dependence on depth adds up to μ_b times the spring stiffness.
        omega2 *= 1.0 + p.mu;
        // Voigt damping: the normal dashpots' rate, bounded like the springs' stiffness
        // (and, through the friction's dependence on the normal force, 1 + μ_b of it).
        let gamma_f = gamma;
        let mut gamma_c = 0.0;
        if p.damping_n_s_per_m3 > 0.0 {
            for e in &self.elements {
                let r = e.centre - body.cog;
                gamma_c += p.damping_n_s_per_m3 * e.area * mobility(r, e.normal);
            }
            gamma_c *= 1.0 + p.mu;
            gamma += gamma_c;
        }
        let dt_max = stable_step_limit(omega2, gamma);
        let mut reason = format!(
            "semi-implicit Euler needs ω² dt² + 2 γ dt < 4; bounds for K = {:e} (N/m)/m², \
             base area {:.4e} m², mass {} kg: ω² ≤ {:.3e} rad²/s², friction damping \
             γ ≤ {:.3e} 1/s (μ_b = {}, slip speed {} m/s, {}× static load)",
            p.k, self.total_area, m, omega2, gamma_f, p.mu, p.slip_speed, LOAD_FACTOR
        );
        if gamma_c > 0.0 {
            reason.push_str(&format!(
                ", plus Voigt damping γ ≤ {gamma_c:.3e} 1/s (C = {:e} N s/m³)",
                p.damping_n_s_per_m3
            ));
        }
        StableStep { dt_max, reason }
    }
}

/// `t.floor() as i64`, without the library call that `floor` is on processors without
/// SSE4.1 (the x86-64 baseline; it was 6 % of a run with a hardness): truncate, then step
/// down where truncation went up. The same for every `t`, NaN (0) and the saturated ends
/// included.
#[inline]
fn floor_index(t: f64) -> i64 {
    let i = t as i64;
    if (i as f64) > t {
        i.saturating_sub(1)
    } else {
        i
    }
}

impl<S: Surface> Snow for LinearSpring<S> {
    fn name(&self) -> &str {
        "linear-spring"
    }

    fn settle(
        &mut self,
        body: &RigidBody,
        gravity: DVec3,
        requested: Pose,
        hold: Hold,
    ) -> Result<Pose, SnowError> {
        let pose = match hold {
            Hold::Free => self.equilibrium(body, gravity, requested)?,
            Hold::Level => self.equilibrium_level(body, gravity, requested)?,
        };
        if self.params.hardness_pa.is_some() {
            // The board was pressed into virgin snow: the cells under it keep the
            // plastic depth of their loading to that pose on the virgin curve.
            self.press(&BoardState::at_rest(pose, body.cog));
        }
        Ok(pose)
    }

    fn max_stable_step(&self, body: &RigidBody, gravity: DVec3) -> StableStep {
        self.stable_step(body, gravity)
    }

    /// The wrench at `state` on the groove as it is; then (with a hardness) every cell
    /// an element yielded keeps its new plastic depth for the next step (the largest of
    /// the elements' when several read one cell).
    fn step(&mut self, state: &BoardState, _dt: f64) -> Result<Wrench, SnowError> {
        let (w, n) = if self.params.hardness_pa.is_some() {
            self.press(state)
        } else {
            self.wrench(state)
        };
        self.last_contacts = n;
        Ok(w)
    }

    /// With a hardness, the groove (`crate::groove_state`'s layout); without one the
    /// model keeps no state between steps (`None`).
    fn save_state(&self) -> Option<Vec<u8>> {
        self.params.hardness_pa?;
        let mut cells: Vec<(Cell, f64)> = self.groove.iter().map(|(c, d)| (*c, *d)).collect();
        Some(crate::groove_state::encode(
            self.params.groove_cell_m,
            self.last_contacts,
            &mut cells,
        ))
    }

    /// Restores a groove saved by [`Snow::save_state`] (with a hardness; without one
    /// only the empty state is accepted). On an error the model is unchanged.
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), SnowError> {
        if self.params.hardness_pa.is_none() {
            return if bytes.is_empty() {
                Ok(())
            } else {
                Err(SnowError(format!(
                    "the linear spring model without a hardness keeps no state, but {} \
                     bytes of it were given",
                    bytes.len()
                )))
            };
        }
        let d = crate::groove_state::decode(bytes, self.params.groove_cell_m)?;
        self.groove = d.cells.into_iter().collect();
        self.last_contacts = d.last_contacts;
        self.yields.clear();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::floor_index;

    /// `floor_index` is `floor` then the cast, for cells either side of zero, at and
    /// between integers, at the ends of the range and beyond, and for NaN.
    #[test]
    fn floor_index_is_floor_then_cast() {
        let mut t = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            -1.0 - f64::EPSILON,
            1e-300,
            -1e-300,
            4.5e15,
            -4.5e15 - 0.5,
            9.3e18,
            -9.3e18,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        // A sweep across cells of 5 mm, in metres divided by the cell.
        t.extend((-4000..4000).map(|k| f64::from(k) * 0.0137 / 0.005));
        for x in t {
            assert_eq!(floor_index(x), x.floor() as i64, "{x:e}");
        }
    }
}

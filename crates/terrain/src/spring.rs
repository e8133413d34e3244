//! The linear spring model: per-element reaction and friction, settling, stable step.

use glam::{DMat3, DVec3};

use carve_ride::{
    orientation_from_angles, stable_step_limit, BoardState, Pose, Posture, RigidBody, Snow,
    SnowError, StableStep, Wrench,
};

use crate::surface::{PlaneSurface, Surface};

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

/// Parameters of the linear spring model (Table 3 for K and μ_b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpringParams {
    /// Spring constant per unit area K, (N/m)/m² (Table 3: 1.67e5).
    pub k: f64,
    /// Board–slope friction coefficient μ_b (Table 3: 0.122).
    pub mu: f64,
    /// Regularisation speed v_s of the friction, m/s: the friction of an element sliding
    /// at tangential speed u is μ_b F_R u / √(u² + v_s²) against its sliding velocity,
    /// so it vanishes smoothly at rest instead of flipping sign every step.
    pub slip_speed: f64,
    /// Direction of the reaction.
    pub reaction: ReactionDirection,
}

impl Default for SpringParams {
    /// Table 3 with v_s = 1 mm/s and the reaction along the element normal.
    fn default() -> Self {
        Self {
            k: 1.67e5,
            mu: 0.122,
            slip_speed: 1e-3,
            reaction: ReactionDirection::ElementNormal,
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
    /// A parameter is out of range.
    #[error("linear spring parameter `{field}`: {message}")]
    InvalidParam {
        /// The parameter.
        field: &'static str,
        /// What is wrong.
        message: String,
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

/// The linear spring snow model over a surface `S` (the slope plane by default).
pub struct LinearSpring<S: Surface = PlaneSurface> {
    params: SpringParams,
    surface: S,
    elements: Vec<SpringElement>,
    total_area: f64,
    /// Elements in contact at the last evaluation.
    last_contacts: usize,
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
        let bad = |field, message: String| Err(TerrainError::InvalidParam { field, message });
        if !(params.k.is_finite() && params.k > 0.0) {
            return bad(
                "k",
                format!("must be positive and finite, got {}", params.k),
            );
        }
        if !(params.mu.is_finite() && params.mu >= 0.0) {
            return bad(
                "mu",
                format!("must be finite and not negative, got {}", params.mu),
            );
        }
        if !(params.slip_speed.is_finite() && params.slip_speed > 0.0) {
            return bad(
                "slip_speed",
                format!("must be positive and finite, got {}", params.slip_speed),
            );
        }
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
            elements: out,
            total_area,
            last_contacts: 0,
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

    /// Contact wrench on the board at `state` (force, moment about the centre of mass,
    /// slope frame) and the number of elements in contact. Pure: the spring model has no
    /// state of its own.
    #[inline]
    pub fn wrench(&self, state: &BoardState) -> (Wrench, usize) {
        let p = &self.params;
        let cog = state.cog();
        let rot = DMat3::from_quat(state.orientation);
        let row_z = rot.row(2);
        let z_cut = self.surface.max_height();
        let (v0, w) = (state.velocity, state.angular_velocity);
        let mut force = DVec3::ZERO;
        let mut moment = DVec3::ZERO;
        let mut contacts = 0;
        let vs2 = p.slip_speed * p.slip_speed;
        for e in &self.elements {
            // Cheap cull: above the highest point of the surface, no contact.
            if state.origin.z + row_z.dot(e.centre) >= z_cut {
                continue;
            }
            let pos = state.origin + rot * e.centre;
            let depth = self.surface.height(pos.x, pos.y) - pos.z;
            if depth <= 0.0 {
                continue;
            }
            let n = rot * e.normal;
            let ns = self.surface.normal(pos.x, pos.y);
            // An element that faces away from the snow (board upside down) gets nothing.
            if n.dot(ns) >= 0.0 {
                continue;
            }
            let dir = match p.reaction {
                ReactionDirection::ElementNormal => -n,
                ReactionDirection::SurfaceNormal => ns,
            };
            let f_r = p.k * e.area * depth;
            let arm = pos - cog;
            let v = v0 + w.cross(arm);
            let v_t = v - dir * v.dot(dir);
            let f_f = v_t * (-p.mu * f_r / (v_t.length_squared() + vs2).sqrt());
            let f = dir * f_r + f_f;
            force += f;
            moment += arm.cross(f);
            contacts += 1;
        }
        (Wrench { force, moment }, contacts)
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
        let g_n = -gravity.z;
        if !(g_n.is_finite() && g_n > 0.0) {
            return Err(SnowError(format!(
                "cannot settle: gravity {gravity} m/s² does not press the board into the snow"
            )));
        }
        let heading = Posture::new(requested.orientation, DVec3::ZERO, f64::INFINITY).heading;
        let (x0, y0) = (requested.origin.x, requested.origin.y);
        let weight = body.mass * g_n;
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
        let sink = weight / (self.params.k * self.total_area);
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
        let dt_max = stable_step_limit(omega2, gamma);
        StableStep {
            dt_max,
            reason: format!(
                "semi-implicit Euler needs ω² dt² + 2 γ dt < 4; bounds for K = {:e} (N/m)/m², \
                 base area {:.4e} m², mass {} kg: ω² ≤ {:.3e} rad²/s², friction damping \
                 γ ≤ {:.3e} 1/s (μ_b = {}, slip speed {} m/s, {}× static load)",
                p.k, self.total_area, m, omega2, gamma, p.mu, p.slip_speed, LOAD_FACTOR
            ),
        }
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
    ) -> Result<Pose, SnowError> {
        self.equilibrium(body, gravity, requested)
    }

    fn max_stable_step(&self, body: &RigidBody, gravity: DVec3) -> StableStep {
        self.stable_step(body, gravity)
    }

    fn step(&mut self, state: &BoardState, _dt: f64) -> Result<Wrench, SnowError> {
        let (w, n) = self.wrench(state);
        self.last_contacts = n;
        Ok(w)
    }
}

//! The contact law, assembled from small sub-models as LAMMPS `pair granular` does:
//! a normal spring ([`NormalModel`]), a normal dashpot ([`DampingModel`]), a tangential
//! spring with history capped by Coulomb friction ([`TangentialModel`]) and rolling
//! resistance ([`RollingModel`]). The same law serves particle–particle,
//! particle–wall and particle–mesh contacts.

mod damping;
mod normal;
mod rolling;
mod tangential;

pub use damping::DampingModel;
pub use normal::NormalModel;
pub use rolling::RollingModel;
pub use tangential::{FrictionCapNormal, TangentialModel, TangentialParams, TangentialState};

use glam::DVec3;
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::material::ContactParams;

/// Which sub-model serves each part of the contact force.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[non_exhaustive]
pub struct ContactLaw {
    /// Normal spring.
    #[cfg_attr(feature = "serde", serde(default))]
    pub normal: NormalModel,
    /// Normal dashpot.
    #[cfg_attr(feature = "serde", serde(default))]
    pub damping: DampingModel,
    /// Tangential spring, dashpot and friction cap.
    #[cfg_attr(feature = "serde", serde(default))]
    pub tangential: TangentialModel,
    /// Rolling resistance.
    #[cfg_attr(feature = "serde", serde(default))]
    pub rolling: RollingModel,
    /// Which normal force the Coulomb cap multiplies.
    #[cfg_attr(feature = "serde", serde(default))]
    pub cap_normal: FrictionCapNormal,
}

with_setters!(ContactLaw {
    with_normal => normal: NormalModel,
    with_damping => damping: DampingModel,
    with_tangential => tangential: TangentialModel,
    with_rolling => rolling: RollingModel,
    with_cap_normal => cap_normal: FrictionCapNormal,
});

/// The force of one contact on the particle it belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    /// Total force on the particle (N).
    pub force: DVec3,
    /// Its tangential part (N).
    pub tangential: DVec3,
    /// Normal force magnitude (N, repulsive when positive).
    pub normal: f64,
}

impl ContactLaw {
    /// The force on a particle from one contact. `n` is the unit normal pointing from the
    /// other body toward the particle, `delta` the overlap (m, > 0), `v_rel` the velocity
    /// of the particle's contact point relative to the other body's (m/s), `dt` the step
    /// (s); `state` carries the tangential history and is advanced.
    #[inline(always)]
    pub fn force(
        &self,
        p: &ContactParams,
        state: &mut TangentialState,
        n: DVec3,
        delta: f64,
        v_rel: DVec3,
        dt: f64,
    ) -> ContactForce {
        self.force_with(p, state, n, delta, v_rel, dt, false)
    }

    /// The first part of [`ContactLaw::force`]: the history ξ turned into the tangent
    /// plane of the normal `n`, keeping its length (nothing for a law without tangential
    /// force). For a caller that makes it in a loop of its own and then calls
    /// [`ContactLaw::force_with`] with `in_plane`.
    #[inline(always)]
    pub(crate) fn keep_in_plane(&self, state: &mut TangentialState, n: DVec3) {
        if self.tangential != TangentialModel::None {
            TangentialModel::keep_in_plane(state, n);
        }
    }

    /// [`ContactLaw::force`], told by the caller when ξ needs no turning into the tangent
    /// plane (`in_plane`): n·ξ is known to be exactly zero (a plane wall along an axis,
    /// whose ξ never leaves the plane), or the caller has just made
    /// [`ContactLaw::keep_in_plane`].
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn force_with(
        &self,
        p: &ContactParams,
        state: &mut TangentialState,
        n: DVec3,
        delta: f64,
        v_rel: DVec3,
        dt: f64,
        in_plane: bool,
    ) -> ContactForce {
        let v_n = v_rel.dot(n);
        let elastic = self.normal.force(p.k_n, delta);
        let f_n = self.damping.total(elastic, p.eta_n, v_n);
        let v_t = v_rel - v_n * n;
        let tp = TangentialParams {
            k_s: p.k_s,
            eta_s: p.eta_s,
            mu_static: p.mu_static,
            mu_dynamic: p.mu_dynamic,
        };
        let f_t =
            self.tangential
                .force_with(state, &tp, n, v_t, self.cap_normal.of(f_n), dt, in_plane);
        ContactForce {
            force: f_n * n + f_t,
            tangential: f_t,
            normal: f_n,
        }
    }

    /// The torque (N·m) that a contact applies to a particle whose contact point lies a
    /// distance `lever` (m) from its centre, against the normal `n`, given the tangential
    /// force `f_t` on the particle of [`ContactLaw::force`] (N) — eq. (3)-(4) when the
    /// rolling model is the paper's. For the other particle of a pair pass its own lever
    /// and the same `n` and `f_t`: the sign works out.
    #[inline(always)]
    pub fn torque(&self, c: &ContactForce, n: DVec3, lever: f64, mu_roll: f64) -> DVec3 {
        // The rolling threshold M_t = μ_r r F_n reads the same normal force as the
        // Coulomb cap: with |F_n| for both, |r F_s| ≤ μ r |F_n| < M_t still holds, so the
        // paper's μ_r keeps a particle from turning under either reading.
        let f_n = self.cap_normal.of(c.normal);
        if self.rolling == RollingModel::PaperThreshold {
            // |lever n × F_t|² ≤ lever² |n|² |F_t|²: when that bound is well inside M_t²
            // (by far more than round-off), the law's answer is zero, and the cross
            // product need not be made. Same result, bit for bit.
            let m_t = mu_roll * lever * f_n.max(0.0);
            let bound = lever * lever * n.length_squared() * c.tangential.length_squared();
            if bound * (1.0 + 1e-6) < m_t * m_t {
                return DVec3::ZERO;
            }
        }
        let from_tangential = -lever * n.cross(c.tangential);
        self.rolling.torque(from_tangential, lever, f_n, mu_roll)
    }

    /// Whether [`ContactLaw::torque`] is zero for every contact of the pair parameters
    /// `p`, whatever its state, so that it need not be called. Two cases: no tangential
    /// force at all; and the paper's rolling threshold over a cap on spring + dashpot,
    /// with μ_r at least twice the friction coefficients. There the tangential force is
    /// at most μ F_n (to round-off), so the torque's bound |l| |F_t| stays under
    /// M_t = μ_r l F_n by a factor of two, far beyond round-off, and the threshold
    /// gives zero (Table 2's μ_r = 28.6 against the calibrated μ = 0.285). With the cap
    /// on the spring alone the dashpot may exceed μ F_n, so nothing is assumed.
    #[inline(always)]
    pub fn never_torques(&self, p: &ContactParams) -> bool {
        match (self.tangential, self.rolling) {
            (TangentialModel::None, _) => true,
            (TangentialModel::HistoryTotalCap, RollingModel::PaperThreshold) => {
                p.mu_roll >= 2.0 * p.mu_static.max(p.mu_dynamic)
            }
            _ => false,
        }
    }

    /// Elastic energy of the normal spring at overlap `delta` (J).
    pub fn normal_energy(&self, p: &ContactParams, delta: f64) -> f64 {
        self.normal.energy(p.k_n, delta)
    }
}

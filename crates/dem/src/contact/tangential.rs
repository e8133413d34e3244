//! Tangential force sub-models: spring with history, dashpot, Coulomb cap with separate
//! static and dynamic coefficients.

use glam::DVec3;
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// Where the Coulomb cap applies (DESIGN §3: the paper leaves it open; the two readings
/// give visibly different angles of repose with Table 2's values).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[non_exhaustive]
pub enum TangentialModel {
    /// Spring with history; the cap applies to the spring alone and the dashpot is added
    /// only while the contact sticks (LIGGGHTS 3.8 `tangential history`).
    #[default]
    HistorySpringCap,
    /// Spring with history plus dashpot; the cap applies to their sum
    /// (LAMMPS `gran/hooke/history`, which also takes the cap from |F_n|:
    /// [`FrictionCapNormal::Absolute`]).
    HistoryTotalCap,
    /// No tangential force at all.
    None,
}

/// Which normal force the Coulomb cap μ·F multiplies. The two differ only while a
/// contact's dashpot pulls harder than its spring pushes (F_n < 0: the particles are
/// parting fast), which is where the readings of the codes part ways.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[non_exhaustive]
pub enum FrictionCapNormal {
    /// μ·max(F_n, 0): a pulling contact has no friction (friction needs compression).
    /// carve's default, kept so that results of earlier versions stand.
    #[default]
    Compressive,
    /// μ·|F_n|: what LAMMPS `gran/hooke/history` (`fn = xmu * fabs(ccel*r)`) and
    /// LIGGGHTS 3.8 `tangential history` (`Ft_friction = xmu * fabs(Fn)`) compute.
    Absolute,
}

impl FrictionCapNormal {
    /// The normal force the cap is taken from, for the contact's normal force `f_n` (N;
    /// the tangential law clamps it at zero, so `Compressive` passes it on as it is).
    #[inline(always)]
    pub fn of(self, f_n: f64) -> f64 {
        match self {
            FrictionCapNormal::Compressive => f_n,
            FrictionCapNormal::Absolute => f_n.abs(),
        }
    }
}

/// What a contact remembers between steps: the tangential spring's stretch and whether
/// it is sliding.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TangentialState {
    /// Tangential spring displacement ξ (m), kept in the tangent plane.
    pub xi: DVec3,
    /// True while the contact slides (dynamic friction applies).
    pub sliding: bool,
}

/// Parameters the tangential law needs from a pair.
#[derive(Clone, Copy, Debug)]
pub struct TangentialParams {
    /// Spring stiffness (N/m).
    pub k_s: f64,
    /// Dashpot (N·s/m).
    pub eta_s: f64,
    /// Static friction coefficient.
    pub mu_static: f64,
    /// Dynamic friction coefficient.
    pub mu_dynamic: f64,
}

impl TangentialModel {
    /// Advances the history by one step and returns the tangential force on the particle
    /// (N). `n` is the unit contact normal, `v_t` the tangential relative velocity of the
    /// particle's contact point (m/s), `f_n` the normal force (N; a pulling contact has no
    /// friction), `dt` the step (s).
    #[inline(always)]
    pub fn force(
        self,
        state: &mut TangentialState,
        p: &TangentialParams,
        n: DVec3,
        v_t: DVec3,
        f_n: f64,
        dt: f64,
    ) -> DVec3 {
        self.force_with(state, p, n, v_t, f_n, dt, false)
    }

    /// Turns the history ξ into the current tangent plane (normal `n`), keeping its
    /// length: the first part of [`TangentialModel::force`], for a caller that makes it
    /// in a loop of its own (the batched pair pass, whose loops are shorter chains of
    /// dependent operations that way) and then calls [`TangentialModel::force_with`]
    /// with `in_plane`. When the normal has barely turned (|n·ξ| < 1e-8 |ξ|) the length
    /// changes by less than 1e-16 relative, below round-off, and the square root is
    /// skipped.
    #[inline(always)]
    pub(crate) fn keep_in_plane(state: &mut TangentialState, n: DVec3) {
        let old_len2 = state.xi.length_squared();
        if old_len2 > 0.0 {
            let dn = n.dot(state.xi);
            let projected = state.xi - n * dn;
            if dn * dn > 1e-16 * old_len2 {
                let new_len2 = projected.length_squared();
                state.xi = if new_len2 > 0.0 {
                    projected * (old_len2 / new_len2).sqrt()
                } else {
                    DVec3::ZERO
                };
            } else {
                state.xi = projected;
            }
        }
    }

    /// [`TangentialModel::force`], told by the caller when ξ needs no turning into the
    /// tangent plane (`in_plane`): n·ξ is known to be exactly zero, or the caller has
    /// just made [`TangentialModel::keep_in_plane`] itself.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn force_with(
        self,
        state: &mut TangentialState,
        p: &TangentialParams,
        n: DVec3,
        v_t: DVec3,
        f_n: f64,
        dt: f64,
        in_plane: bool,
    ) -> DVec3 {
        if self == TangentialModel::None {
            return DVec3::ZERO;
        }
        // Keep ξ in the current tangent plane, with its length, as the contact turns.
        if !in_plane {
            Self::keep_in_plane(state, n);
        }
        state.xi += v_t * dt;
        let cap_normal = f_n.max(0.0);
        let spring = -p.k_s * state.xi;
        let damper = -p.eta_s * v_t;
        let mu = if state.sliding {
            p.mu_dynamic
        } else {
            p.mu_static
        };
        let limit = mu * cap_normal;
        // The two readings differ only in what the cap applies to, and so in what the
        // spring keeps when the contact slips.
        let dashpot_in_cap = self == TangentialModel::HistoryTotalCap;
        let capped = if dashpot_in_cap {
            spring + damper
        } else {
            spring
        };
        let mag2 = capped.length_squared();
        if mag2 > limit * limit {
            // Slips at the dynamic limit (the spring-only reading drops the dashpot).
            state.sliding = true;
            let mag = mag2.sqrt();
            let slide = p.mu_dynamic * cap_normal;
            let f = if mag > 0.0 {
                capped * (slide / mag)
            } else {
                DVec3::ZERO
            };
            // The spring holds the capped force, less what the dashpot supplies in it.
            let held = if dashpot_in_cap { f - damper } else { f };
            state.xi = -held / p.k_s;
            f
        } else {
            state.sliding = false;
            spring + damper
        }
    }
}

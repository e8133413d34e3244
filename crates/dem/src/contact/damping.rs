//! Normal dashpot sub-models.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// The viscous part of the normal force, and whether the total may pull.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[non_exhaustive]
pub enum DampingModel {
    /// Linear dashpot −η_n v_n added to the spring, the total allowed to pull while the
    /// particles separate: the Voigt model taken literally. With it, an over-damped impact
    /// (ζ ≥ 1, as Table 2's values are) has zero restitution.
    #[default]
    Viscous,
    /// Linear dashpot, but the total normal force is clamped at zero so a contact never
    /// pulls (LAMMPS `limit_damping`). An over-damped impact then keeps a little restitution.
    ViscousNoTension,
    /// No normal damping.
    None,
}

impl DampingModel {
    /// Total normal force (N, repulsive when positive) from the elastic part `elastic` (N)
    /// and the normal relative velocity `v_n` (m/s, negative while approaching).
    #[inline]
    pub fn total(self, elastic: f64, eta_n: f64, v_n: f64) -> f64 {
        match self {
            DampingModel::Viscous => elastic - eta_n * v_n,
            DampingModel::ViscousNoTension => (elastic - eta_n * v_n).max(0.0),
            DampingModel::None => elastic,
        }
    }

    /// The dashpot coefficient actually applied (N·s/m), for the stable step.
    pub fn effective_eta(self, eta_n: f64) -> f64 {
        match self {
            DampingModel::None => 0.0,
            _ => eta_n,
        }
    }
}

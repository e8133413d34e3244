//! Normal spring sub-models.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// The elastic part of the normal force.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[non_exhaustive]
pub enum NormalModel {
    /// Linear (Hooke) spring, F = k_n δ: the Voigt model's spring (paper, Figure 3).
    #[default]
    Hooke,
}

impl NormalModel {
    /// Elastic normal force (N, repulsive when positive) for overlap `delta` (m).
    #[inline]
    pub fn force(self, k_n: f64, delta: f64) -> f64 {
        match self {
            NormalModel::Hooke => k_n * delta,
        }
    }

    /// Elastic energy stored at overlap `delta` (J).
    #[inline]
    pub fn energy(self, k_n: f64, delta: f64) -> f64 {
        match self {
            NormalModel::Hooke => 0.5 * k_n * delta * delta,
        }
    }
}

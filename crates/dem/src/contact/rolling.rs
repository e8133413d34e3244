//! Rolling resistance sub-models: what torque a contact's tangential force may exert.

use glam::DVec3;
#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

/// How the torque of the tangential force is resisted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[non_exhaustive]
pub enum RollingModel {
    /// The paper's eq. (3)-(4), literally: with M_t = μ_r r F_n, the torque is
    /// r F_s − M_t (in the direction of r F_s) when |r F_s| > M_t, else zero.
    /// With Table 2's μ_r = 28.6 and μ_t = 0.12, |r F_s| ≤ 0.12 r F_n < M_t always, so
    /// particles never turn: see `docs/dem-contact.md`.
    #[default]
    PaperThreshold,
    /// No rolling resistance: the full torque r × F_s.
    None,
}

impl RollingModel {
    /// The torque a contact applies to a particle (N·m), given the torque of its
    /// tangential force `tangential_torque` (N·m), the lever arm `r` (m), the normal force
    /// `f_n` (N) and μ_r.
    #[inline(always)]
    pub fn torque(self, tangential_torque: DVec3, r: f64, f_n: f64, mu_r: f64) -> DVec3 {
        match self {
            RollingModel::None => tangential_torque,
            RollingModel::PaperThreshold => {
                let m_t = mu_r * r * f_n.max(0.0);
                let mag2 = tangential_torque.length_squared();
                if mag2 > m_t * m_t {
                    let mag = mag2.sqrt();
                    tangential_torque * ((mag - m_t) / mag)
                } else {
                    DVec3::ZERO
                }
            }
        }
    }
}

//! Materials and the contact parameters of each pair of them.
//!
//! The paper gives its parameters per pair (particle–particle, board–particle), not per
//! material, so the table is indexed by pairs: a material is only a name and an id.

#[cfg(feature = "serde")]
use serde::{Deserialize, Serialize};

use crate::error::{non_negative, positive, DemError};

/// Index of a material in a [`MaterialTable`].
pub type MaterialId = u16;

/// Contact parameters between two materials (the Voigt model of the paper, Table 2).
/// In files, omitted fields take Table 2's particle–particle values
/// ([`ContactParams::paper_particle`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize, Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
#[non_exhaustive]
pub struct ContactParams {
    /// Normal spring stiffness k_n (N/m).
    pub k_n: f64,
    /// Tangential spring stiffness k_s (N/m).
    pub k_s: f64,
    /// Normal dashpot coefficient η_n (N·s/m).
    pub eta_n: f64,
    /// Tangential dashpot coefficient η_s (N·s/m).
    pub eta_s: f64,
    /// Static friction coefficient: a sticking contact slips when the tangential force
    /// would exceed `mu_static` × normal force (dimensionless).
    pub mu_static: f64,
    /// Dynamic friction coefficient: the tangential force while sliding (dimensionless).
    pub mu_dynamic: f64,
    /// Rolling friction coefficient μ_r of eq. (3)-(4) (dimensionless).
    pub mu_roll: f64,
}

with_setters!(ContactParams {
    with_k_n => k_n: f64,
    with_k_s => k_s: f64,
    with_eta_n => eta_n: f64,
    with_eta_s => eta_s: f64,
    with_mu_static => mu_static: f64,
    with_mu_dynamic => mu_dynamic: f64,
    with_mu_roll => mu_roll: f64,
});

impl Default for ContactParams {
    fn default() -> Self {
        Self::paper_particle()
    }
}

impl ContactParams {
    /// Particle–particle parameters of the paper's Table 2, in SI units:
    /// k_n = 8.91 N/mm, k_s = 3.18 N/mm, η_n = 1.90e-3 N·s/mm, η_s = 1.14e-3 N·s/mm,
    /// μ_t = 0.12, μ_r = 28.6.
    pub fn paper_particle() -> Self {
        Self {
            k_n: 8.91e3,
            k_s: 3.18e3,
            eta_n: 1.90,
            eta_s: 1.14,
            mu_static: 0.12,
            mu_dynamic: 0.12,
            mu_roll: 28.6,
        }
    }

    /// Board–particle parameters of the paper's Table 2: the particle springs and
    /// dashpots with static friction 0.167 and dynamic friction 0.122.
    pub fn paper_board() -> Self {
        Self {
            mu_static: 0.167,
            mu_dynamic: 0.122,
            ..Self::paper_particle()
        }
    }

    /// The same parameters with one friction coefficient for sticking and sliding.
    pub fn with_friction(self, mu: f64) -> Self {
        Self {
            mu_static: mu,
            mu_dynamic: mu,
            ..self
        }
    }

    /// Checks every field; `what` names the pair in the message.
    pub fn validate(&self, what: &str) -> Result<(), DemError> {
        positive(format!("k_n of {what}"), self.k_n)?;
        positive(format!("k_s of {what}"), self.k_s)?;
        non_negative(format!("eta_n of {what}"), self.eta_n)?;
        non_negative(format!("eta_s of {what}"), self.eta_s)?;
        non_negative(format!("mu_static of {what}"), self.mu_static)?;
        non_negative(format!("mu_dynamic of {what}"), self.mu_dynamic)?;
        non_negative(format!("mu_roll of {what}"), self.mu_roll)?;
        if self.mu_dynamic > self.mu_static {
            return Err(DemError::InvalidParameter {
                what: format!("mu_dynamic of {what} (mu_static is {})", self.mu_static),
                value: self.mu_dynamic,
                valid: "must not exceed mu_static",
            });
        }
        Ok(())
    }
}

/// Named materials and the contact parameters of every pair that can meet.
#[derive(Clone, Debug, Default)]
pub struct MaterialTable {
    names: Vec<String>,
    /// Upper-triangular table, `pairs[index(a, b)]`.
    pairs: Vec<Option<ContactParams>>,
    /// Per material: whether its particles' rotation is locked.
    locked: Vec<bool>,
}

impl MaterialTable {
    /// An empty table.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a material and returns its id.
    pub fn add(&mut self, name: impl Into<String>) -> MaterialId {
        let old = self.names.len();
        self.names.push(name.into());
        let n = self.names.len();
        // Re-lay the triangular table for the new size.
        let mut pairs = vec![None; n * (n + 1) / 2];
        for a in 0..old {
            for b in a..old {
                pairs[tri_index(a, b, n)] = self.pairs[tri_index(a, b, old)];
            }
        }
        self.pairs = pairs;
        self.locked.push(false);
        (n - 1) as MaterialId
    }

    /// Locks (or frees) the rotation of every particle of material `id`: its angular
    /// velocity is held at zero whatever torque its contacts exert, so it only slides.
    /// Under the paper's rolling law with μ_r = 28.6 particles never turn anyway with
    /// the total-cap reading; with the spring-cap reading a sticking contact's dashpot
    /// can exceed the threshold and turn them (`docs/dem-contact.md`). Locking makes "never
    /// rotates" hold under any law, as LAMMPS's `fix nve` does.
    pub fn lock_rotation(&mut self, id: MaterialId, locked: bool) -> Result<(), DemError> {
        self.check_id(id, "lock_rotation")?;
        self.locked[id as usize] = locked;
        Ok(())
    }

    /// Whether the rotation of material `id`'s particles is locked (false when out of
    /// range).
    pub fn rotation_locked(&self, id: MaterialId) -> bool {
        self.locked.get(id as usize).copied().unwrap_or(false)
    }

    /// Sets the contact parameters of the pair (a, b), in either order.
    pub fn set_pair(
        &mut self,
        a: MaterialId,
        b: MaterialId,
        params: ContactParams,
    ) -> Result<(), DemError> {
        self.check_id(a, "set_pair")?;
        self.check_id(b, "set_pair")?;
        params.validate(&format!(
            "pair '{}'/'{}'",
            self.names[a as usize], self.names[b as usize]
        ))?;
        let n = self.names.len();
        self.pairs[tri_index(a as usize, b as usize, n)] = Some(params);
        Ok(())
    }

    /// The parameters of the pair, if set.
    pub fn pair(&self, a: MaterialId, b: MaterialId) -> Option<&ContactParams> {
        let n = self.names.len();
        if (a as usize) >= n || (b as usize) >= n {
            return None;
        }
        self.pairs[tri_index(a as usize, b as usize, n)].as_ref()
    }

    /// The parameters of the pair, or an error naming both materials.
    pub fn require(&self, a: MaterialId, b: MaterialId) -> Result<&ContactParams, DemError> {
        self.pair(a, b).ok_or_else(|| DemError::MissingPair {
            a: self.name(a).to_string(),
            b: self.name(b).to_string(),
        })
    }

    /// The name of a material ("?" when out of range).
    pub fn name(&self, id: MaterialId) -> &str {
        self.names
            .get(id as usize)
            .map(String::as_str)
            .unwrap_or("?")
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether the table has no materials.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Errors unless `id` names a material.
    pub fn check_id(&self, id: MaterialId, what: &str) -> Result<(), DemError> {
        if (id as usize) < self.names.len() {
            Ok(())
        } else {
            Err(DemError::UnknownMaterial {
                what: what.to_string(),
                id,
                count: self.names.len(),
            })
        }
    }
}

fn tri_index(a: usize, b: usize, n: usize) -> usize {
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    // Row a of the upper triangle starts after rows 0..a, which hold n, n-1, ... entries.
    a * n - a * a.saturating_sub(1) / 2 + (b - a)
}

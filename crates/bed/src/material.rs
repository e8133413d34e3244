//! The snow material file: the particles and their contact parameters, as a DEM scenario
//! names it (`scenarios/calibrated/snow.ron` is written by `cargo xtask calibrate`).
//! It lives with the bed, whose particles it describes; the calibration (carve-calibrate)
//! searches its parameters and writes it.

use std::path::Path;

use carve_dem::{ContactLaw, ContactParams};
use carve_io::{check, Violation};
use serde::{Deserialize, Serialize};

use crate::error::MaterialError;

/// Snow particles and their contact law, in SI units. Every field defaults to the
/// seed paper's Table 2 (and carve-dem's default contact law), so an empty `(  )` is
/// Table 2 snow.
///
/// ```ron
/// SnowMaterial(
///     radius_m: 0.007, mass_kg: 1.1e-4,
///     k_n: 8910.0, k_s: 3180.0, eta_n: 1.90, eta_s: 1.14,
///     mu_static: 0.12, mu_dynamic: 0.12, mu_roll: 28.6,
///     law: (tangential: HistorySpringCap),
/// )
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SnowMaterial {
    /// Particle radius (m). Table 2: 7 mm.
    pub radius_m: f64,
    /// Particle mass (kg). Table 2: 0.11 g.
    pub mass_kg: f64,
    /// Normal spring stiffness k_n (N/m). Table 2: 8.91 N/mm.
    pub k_n: f64,
    /// Tangential spring stiffness k_s (N/m). Table 2: 3.18 N/mm.
    pub k_s: f64,
    /// Normal dashpot η_n (N·s/m). Table 2: 1.90e-3 N·s/mm.
    pub eta_n: f64,
    /// Tangential dashpot η_s (N·s/m). Table 2: 1.14e-3 N·s/mm.
    pub eta_s: f64,
    /// Static particle–particle friction (dimensionless). Table 2: μ_t = 0.12.
    pub mu_static: f64,
    /// Dynamic particle–particle friction (dimensionless), ≤ `mu_static`. Table 2: 0.12.
    pub mu_dynamic: f64,
    /// Rolling friction μ_r of eq. (3)-(4) (dimensionless). Table 2: 28.6 (taken
    /// literally, particles never rotate: docs/dem-contact.md).
    pub mu_roll: f64,
    /// The contact law these parameters were fitted with (the tangential cap reading
    /// changes the angle of repose: docs/calibration.md). Default: carve-dem's default.
    pub law: ContactLaw,
}

impl Default for SnowMaterial {
    fn default() -> Self {
        Self::table2()
    }
}

impl SnowMaterial {
    /// The seed paper's Table 2 particle–particle snow with carve-dem's default law.
    pub fn table2() -> Self {
        let p = ContactParams::paper_particle();
        Self {
            radius_m: 7e-3,
            mass_kg: 1.1e-4,
            k_n: p.k_n,
            k_s: p.k_s,
            eta_n: p.eta_n,
            eta_s: p.eta_s,
            mu_static: p.mu_static,
            mu_dynamic: p.mu_dynamic,
            mu_roll: p.mu_roll,
            law: ContactLaw::default(),
        }
    }

    /// The particle–particle contact parameters for carve-dem.
    pub fn contact(&self) -> ContactParams {
        // Every field carve-dem has today is set; one it may add keeps its default.
        ContactParams::default()
            .with_k_n(self.k_n)
            .with_k_s(self.k_s)
            .with_eta_n(self.eta_n)
            .with_eta_s(self.eta_s)
            .with_mu_static(self.mu_static)
            .with_mu_dynamic(self.mu_dynamic)
            .with_mu_roll(self.mu_roll)
    }

    /// Checks every field; field names are prefixed with `prefix` (e.g. `start.`).
    pub fn check(&self, prefix: &str) -> Result<(), Violation> {
        let f = |name: &str| format!("{prefix}{name}");
        check(
            &f("radius_m"),
            self.radius_m,
            self.radius_m > 0.0,
            "(0, ∞) m",
        )?;
        check(&f("mass_kg"), self.mass_kg, self.mass_kg > 0.0, "(0, ∞) kg")?;
        check(&f("k_n"), self.k_n, self.k_n > 0.0, "(0, ∞) N/m")?;
        check(&f("k_s"), self.k_s, self.k_s > 0.0, "(0, ∞) N/m")?;
        check(&f("eta_n"), self.eta_n, self.eta_n >= 0.0, "[0, ∞) N·s/m")?;
        check(&f("eta_s"), self.eta_s, self.eta_s >= 0.0, "[0, ∞) N·s/m")?;
        check(
            &f("mu_static"),
            self.mu_static,
            self.mu_static >= 0.0,
            "[0, ∞)",
        )?;
        check(
            &f("mu_dynamic"),
            self.mu_dynamic,
            self.mu_dynamic >= 0.0 && self.mu_dynamic <= self.mu_static,
            "[0, mu_static]",
        )?;
        check(&f("mu_roll"), self.mu_roll, self.mu_roll >= 0.0, "[0, ∞)")?;
        Ok(())
    }

    /// Checks every field of a material built in code; errors name the field.
    pub fn validate(&self) -> Result<(), MaterialError> {
        self.check("").map_err(|v| MaterialError::invalid(v, None))
    }

    /// Parses and checks the text of a material file; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, MaterialError> {
        let m: SnowMaterial = carve_io::parse_ron(text, path)?;
        m.check("")
            .map_err(|v| MaterialError::invalid(v, Some((text, path))))?;
        Ok(m)
    }

    /// Reads, parses and checks a material file (errors name the file, line and field).
    pub fn load(path: &Path) -> Result<Self, MaterialError> {
        let text = carve_io::read_text(path)?;
        Self::parse(&text, path)
    }

    /// The material as RON text, preceded by `header` lines written as `//` comments.
    pub fn to_ron(&self, header: &[String]) -> String {
        let mut s = String::new();
        for h in header {
            s.push_str("// ");
            s.push_str(h);
            s.push('\n');
        }
        let pretty = ron::ser::PrettyConfig::new().struct_names(true);
        // Serialising plain numbers and enums cannot fail.
        s.push_str(&ron::ser::to_string_pretty(self, pretty).unwrap_or_default());
        s.push('\n');
        s
    }
}

//! What makes a bed: every choice the paper leaves open is a field with a default
//! (`docs/dem-bed.md` gives the reasons).

use carve_dem::{ContactLaw, ContactParams, SleepConfig};
use serde::{Deserialize, Serialize};

use crate::material::SnowMaterial;

/// Contact parameters in a scenario file: carve-dem's, whose omitted fields take
/// Table 2's particle values (SI units; `ContactParams` documents each field).
pub type ContactSpec = ContactParams;

/// The slope's base under the particles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Base {
    /// A plane with its own friction against the particles (springs and dashpots as
    /// particle–particle). The friction must exceed tan(slope angle) for the bed to hold.
    FrictionPlane {
        /// Particle–base friction coefficient. Default 0.5 (tan 23° = 0.424); values at
        /// or below tan(slope angle) are refused.
        mu: f64,
    },
    /// A layer of fixed particles (`Mobility::Fixed`, the particles' radius and contact)
    /// in a touching hexagonal lattice under the whole bed, resting on a friction plane:
    /// the mobile particles sit in its pockets and interlock with it, as pipes on a
    /// slope roughened by glued pipes would.
    RoughParticles {
        /// Friction of the plane under the fixed layer, which only a particle that falls
        /// through a gap of the layer can reach. Default 0.5.
        mu: f64,
    },
}

impl Base {
    /// The friction of the plane under the bed.
    pub fn plane_mu(&self) -> f64 {
        match *self {
            Base::FrictionPlane { mu } | Base::RoughParticles { mu } => mu,
        }
    }
}

/// How the bed's particles are laid before settling (`docs/dem-bed.md`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Layout {
    /// A hexagonal monolayer over the whole slope at the widest spacing that holds the
    /// count: a near-crystal (87 % cover for the paper's count).
    #[default]
    HexMonolayer,
    /// The particles rained onto the whole slope from seeded random positions (a loose
    /// cloud a few particle diameters deep), settled under gravity normal to the slope,
    /// then under the slope's gravity: an incomplete first layer with particles above
    /// its voids.
    Poured {
        /// Seed of the random starting positions.
        seed: u64,
    },
    /// The same pour over a strip of the slope centred on its axis (walls at its long
    /// edges), so the count lies several layers deep.
    Strip {
        /// Width of the strip across the fall line, m.
        width_m: f64,
        /// Seed of the random starting positions.
        seed: u64,
    },
}

impl Layout {
    /// The seed of the pour (`Poured`, `Strip`); `None` for the monolayer, which has none.
    pub fn pour_seed(&self) -> Option<u64> {
        match *self {
            Layout::Poured { seed } | Layout::Strip { seed, .. } => Some(seed),
            Layout::HexMonolayer => None,
        }
    }

    /// The pour's seed to change, as [`Layout::pour_seed`].
    pub fn pour_seed_mut(&mut self) -> Option<&mut u64> {
        match self {
            Layout::Poured { seed } | Layout::Strip { seed, .. } => Some(seed),
            Layout::HexMonolayer => None,
        }
    }

    /// The strip's half-width (m), or the slope's when the bed covers the whole slope.
    pub fn half_width(&self, slope_width_m: f64) -> f64 {
        match *self {
            Layout::Strip { width_m, .. } => width_m / 2.0,
            _ => slope_width_m / 2.0,
        }
    }
}

impl Default for Base {
    fn default() -> Self {
        Base::FrictionPlane { mu: 0.5 }
    }
}

/// The bed: particles, how they are laid and settled, walls, solver settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BedSpec {
    /// Number of particles. Default 22,821 (Table 2).
    pub particles: usize,
    /// Particle radius, m. Default 0.007 (Table 2).
    pub radius_m: f64,
    /// Particle mass, kg. Default 1.1e-4 (Table 2: 0.11 g).
    pub mass_kg: f64,
    /// Particle–particle contact. Default Table 2.
    pub particle_contact: ContactSpec,
    /// How the particles are laid before settling. Default the hexagonal monolayer.
    pub layout: Layout,
    /// The base under the bed. Default a friction plane with μ = 0.5.
    pub base: Base,
    /// Friction of the four containing walls at the slope's edges (springs and dashpots as
    /// particle–particle). Default 0.12.
    pub wall_mu: f64,
    /// Contact sub-models. Default: literal Voigt dashpot, tangential cap on the spring
    /// (LIGGGHTS reading), the paper's rolling law.
    pub law: ContactLaw,
    /// The bed counts as settled when no particle moves faster than this, m/s.
    /// Default 1e-4.
    pub settle_speed_m_s: f64,
    /// Give up settling after this much simulated time, s. Default 0.5.
    pub settle_max_s: f64,
    /// Time step used to settle the bed, s. Default 1e-5.
    pub settle_dt_s: f64,
    /// Verlet skin, m. Default 1e-3.
    pub skin_m: f64,
    /// The solver reports a blow-up when any contact's overlap exceeds this fraction of
    /// the particle's radius. Default 0.2 (carve-dem's).
    pub max_overlap_ratio: f64,
    /// Sleeping of particles at rest during the board's run. Default on, 1 mm/s,
    /// 200 quiet steps, kept awake within 20 mm of the board's bounds.
    pub sleep: SleepConfig,
    /// Where settled beds are cached. A relative folder is taken from the bed cache
    /// root: the data root for every `carve` command and `cargo xtask` task
    /// (`$CARVE_HOME`, else the checkout), the working directory for a program that
    /// prepares scenarios through the library without setting one
    /// (`carve_scenario::set_bed_cache_root`). Not part of the cache key. Default
    /// `.carve/beds`.
    pub cache_dir: String,
    /// Frictions that take effect when the board is released, on the bed settled (and
    /// cached) with the fields above; `None` (the default): the ride keeps the bed's own.
    /// Not part of the bed's cache key. (Left out of a written scenario when `None`, so
    /// that scenarios written before it read and write the same.)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ride_friction: Option<RideFriction>,
}

/// The bed's frictions during the board's run, where they differ from those it was
/// settled with. A settled packing is one random realisation of the bed; its friction
/// is the material's. Changing a friction here rides the same packing with the other
/// friction, so that a run is smooth in the friction (a study or a fit of it compares
/// runs on one bed), where changing the spec's own friction settles a new packing whose
/// randomness swamps the friction's effect (`docs/dem-bed.md`, "Ride frictions").
/// Springs and dashpots have no such field: the settled overlaps are their balance, and a
/// spring changed at release would set the bed jumping.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RideFriction {
    /// Particle–particle static friction coefficient during the run (–); `None`: the
    /// bed's `particle_contact.mu_static`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mu_static: Option<f64>,
    /// Particle–particle dynamic friction coefficient during the run (–); `None`: the
    /// bed's `particle_contact.mu_dynamic`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mu_dynamic: Option<f64>,
    /// Rolling resistance coefficient μ_r during the run (–); `None`: the bed's
    /// `particle_contact.mu_roll`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mu_roll: Option<f64>,
    /// Friction of the plane under the bed during the run (–); `None`: the base's `mu`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_mu: Option<f64>,
}

/// The paper's particle count (Table 2).
pub const PAPER_PARTICLES: usize = 22_821;

impl Default for BedSpec {
    /// The paper's bed: [`PAPER_PARTICLES`] particles of [`SnowMaterial::table2`] (its
    /// radius, mass and contact; the law stays carve-dem's default) on a friction plane.
    fn default() -> Self {
        let table2 = SnowMaterial::table2();
        Self {
            particles: PAPER_PARTICLES,
            radius_m: table2.radius_m,
            mass_kg: table2.mass_kg,
            particle_contact: table2.contact(),
            layout: Layout::default(),
            base: Base::default(),
            wall_mu: 0.12,
            law: ContactLaw::default(),
            settle_speed_m_s: 1e-4,
            settle_max_s: 0.5,
            settle_dt_s: 1e-5,
            skin_m: 1e-3,
            max_overlap_ratio: 0.2,
            sleep: SleepConfig::default().with_enabled(true),
            cache_dir: ".carve/beds".into(),
            ride_friction: None,
        }
    }
}

/// The slope the bed covers: carve-ride's [`carve_ride::Slope`], the one slope type of
/// the run, the scenario file and the bed (slope frame: X down the fall line from the
/// board's start, Y across, Z out of the snow surface; the settled bed's top is at
/// z ≈ 0). The alias keeps the callers written against the bed's own slope type.
pub type SlopeGeometry = carve_ride::Slope;

impl BedSpec {
    /// Replaces the particles' radius, mass, contact parameters and law with those of a
    /// snow material (a calibrated one, `scenarios/calibrated/snow.ron`).
    pub fn use_material(&mut self, m: &SnowMaterial) {
        self.radius_m = m.radius_m;
        self.mass_kg = m.mass_kg;
        self.particle_contact = m.contact();
        self.law = m.law;
    }

    /// The spec the bed is settled and cached from: this one without its ride frictions.
    pub fn settled_spec(&self) -> BedSpec {
        BedSpec {
            ride_friction: None,
            ..self.clone()
        }
    }

    /// The spec of the board's run: the ride frictions written into the particles'
    /// contact and the base, no ride frictions left.
    pub fn ride_spec(&self) -> BedSpec {
        let mut s = self.settled_spec();
        if let Some(r) = self.ride_friction {
            let c = &mut s.particle_contact;
            c.mu_static = r.mu_static.unwrap_or(c.mu_static);
            c.mu_dynamic = r.mu_dynamic.unwrap_or(c.mu_dynamic);
            c.mu_roll = r.mu_roll.unwrap_or(c.mu_roll);
            if let Some(mu) = r.base_mu {
                s.base = match s.base {
                    Base::FrictionPlane { .. } => Base::FrictionPlane { mu },
                    Base::RoughParticles { .. } => Base::RoughParticles { mu },
                };
            }
        }
        s
    }
}

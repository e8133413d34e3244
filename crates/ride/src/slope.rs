//! The slope: one type for the run, the linear spring model, the DEM bed and the
//! scenario file (`slope: (angle_deg: 23.0, width_m: 1.5, ..)`).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::run::SlopeBounds;

/// Standard gravity, m/s²: the magnitude used where a scenario gives none (the paper
/// gives none).
pub const STANDARD_GRAVITY_M_S2: f64 = 9.81;

/// The slope: a rectangle of snow on a plane inclined at `angle_deg`.
///
/// Slope frame (`docs/frames.md`): origin at the board's initial centre, X down the fall
/// line, Y across, Z out of the snow surface. Every field has a default (the paper's
/// slope, section 4), so a scenario file may leave any of them out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Slope {
    /// Inclination of the slope to the horizontal, degrees. Default 23 (section 4).
    /// Range (0, 90) exclusive.
    #[serde(default = "default_angle")]
    pub angle_deg: f64,
    /// Width across the slope (Y), m, centred on the board's start line. Default 1.5.
    /// Positive.
    #[serde(default = "default_width")]
    pub width_m: f64,
    /// Length down the fall line (X), m. Default 2.7. Positive.
    #[serde(default = "default_length")]
    pub length_m: f64,
    /// Distance from the slope's top edge down to the board's initial centre (the slope
    /// frame's origin), m. Default 0.25 (the tail of the 500 mm board at the top edge;
    /// the paper does not say). Range [0, length_m).
    #[serde(default = "default_start_from_top")]
    pub start_from_top_m: f64,
}

fn default_angle() -> f64 {
    Slope::PAPER_ANGLE_DEG
}
fn default_width() -> f64 {
    Slope::PAPER_WIDTH_M
}
fn default_length() -> f64 {
    Slope::PAPER_LENGTH_M
}
fn default_start_from_top() -> f64 {
    Slope::PAPER_START_FROM_TOP_M
}

impl Default for Slope {
    /// The paper's slope ([`Slope::paper`]).
    fn default() -> Self {
        Self::paper()
    }
}

impl Slope {
    /// The paper's slope angle, degrees (section 4).
    pub const PAPER_ANGLE_DEG: f64 = 23.0;
    /// The paper's slope width, m.
    pub const PAPER_WIDTH_M: f64 = 1.5;
    /// The paper's slope length, m.
    pub const PAPER_LENGTH_M: f64 = 2.7;
    /// The default distance from the top edge to the board's start, m.
    pub const PAPER_START_FROM_TOP_M: f64 = 0.25;

    /// The paper's slope: 23°, 1.5 m × 2.7 m, origin 0.25 m below the top edge.
    pub fn paper() -> Self {
        Self {
            angle_deg: Self::PAPER_ANGLE_DEG,
            width_m: Self::PAPER_WIDTH_M,
            length_m: Self::PAPER_LENGTH_M,
            start_from_top_m: Self::PAPER_START_FROM_TOP_M,
        }
    }

    /// The slope itself. Kept for the callers written when the DEM bed had its own slope
    /// type (`carve_bed::SlopeGeometry` is now this type).
    pub fn geometry(&self) -> Slope {
        self.clone()
    }

    /// Gravity of magnitude `g` (m/s²) in the slope frame, m/s²: g (sin θ, 0, −cos θ).
    pub fn gravity_of(&self, g: f64) -> DVec3 {
        let th = self.angle_deg.to_radians();
        g * DVec3::new(th.sin(), 0.0, -th.cos())
    }

    /// Standard gravity ([`STANDARD_GRAVITY_M_S2`]) in the slope frame, m/s².
    pub fn gravity(&self) -> DVec3 {
        self.gravity_of(STANDARD_GRAVITY_M_S2)
    }

    /// The slope's rectangle in the slope frame, m: X from −`start_from_top_m` to
    /// `length_m − start_from_top_m`, Y ± `width_m`/2.
    pub fn bounds(&self) -> SlopeBounds {
        SlopeBounds {
            x_min: -self.start_from_top_m,
            x_max: self.length_m - self.start_from_top_m,
            y_min: -self.width_m / 2.0,
            y_max: self.width_m / 2.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_the_papers_slope_and_its_rectangle() {
        let s = Slope::default();
        assert_eq!(
            (s.angle_deg, s.width_m, s.length_m, s.start_from_top_m),
            (23.0, 1.5, 2.7, 0.25)
        );
        let b = s.bounds();
        assert_eq!(
            (b.x_min, b.x_max, b.y_min, b.y_max),
            (-0.25, 2.45, -0.75, 0.75)
        );
        let g = s.gravity();
        let th = 23f64.to_radians();
        assert!((g - 9.81 * DVec3::new(th.sin(), 0.0, -th.cos())).length() < 1e-12);
        assert!((s.gravity_of(1.0).length() - 1.0).abs() < 1e-12);
    }
}
